//! The `disk`'s texture coordinates are Mitsuba 3's: `(r, phi / 2 pi)` in
//! its local frame (`disk.cpp`), so a texture on a disk (an emitter's
//! radiance, a BSDF's reflectance) lands where Mitsuba puts it.

use std::path::Path;

use caustica::accel::{self, Backend};
use caustica::geometry::Ray;
use caustica::scene::load_scene_str;
use caustica::scene::shape::surface_interaction;
use glam::{Vec2, Vec3};

/// Mitsuba 3.9.1: `mi.load_dict({"type": "scene", "d": {"type":
/// "disk"}}).ray_intersect(ray)` for rays along -z onto the unit disk: the
/// hit point's (x, y) and its uv. Tolerance 2e-3: caustica's disk is a fan
/// of triangles whose rim chords lie inside the circle by at most
/// 1 - cos(pi / segments) in r, and the uv of a point is read at the point
/// the ray hits, so only the f32 rounding of r and phi adds to that.
#[test]
fn disk_uvs_are_mitsubas() {
    let mitsuba = [
        ([0.5, 0.0], [0.5, 0.0]),
        ([0.0, 0.5], [0.5, 0.25]),
        ([-0.3, -0.4], [0.5, 0.647584]),
        ([0.2, 0.1], [0.223607, 0.0737918]),
        ([0.7, -0.1], [std::f32::consts::FRAC_1_SQRT_2, 0.977416]),
    ];
    let sc = load_scene_str(
        r#"<scene version="3.0.0"><shape type="disk"/></scene>"#,
        Path::new("."),
        &[],
    )
    .unwrap();
    let geoms: Vec<_> = sc.shapes.iter().map(|s| &s.geometry).collect();
    let acc = accel::build(Backend::default_available(), &geoms).unwrap();
    for (p, uv) in mitsuba {
        let ray = Ray::new(Vec3::new(p[0], p[1], 1.0), -Vec3::Z);
        let hit = acc.intersect(&ray).expect("the ray hits the disk");
        let it = surface_interaction(&sc.shapes[0], 0, &ray, &hit);
        let want = Vec2::from(uv);
        // v = phi / 2 pi is periodic: on the seam phi = 0 (the first point)
        // the ray lands on the edge the fan's first and last triangles
        // share, and which of the two the accelerator reports (v = 0 or
        // v = 1, the same point of the parameter, the same texel of a
        // wrapped texture) depends on its BVH. So v is compared modulo 1.
        let dv = (it.uv.y - want.y).rem_euclid(1.0);
        let err = (it.uv.x - want.x).abs().max(dv.min(1.0 - dv));
        assert!(
            err < 2e-3,
            "at {p:?}: uv {} against Mitsuba's {want}",
            it.uv
        );
    }
}

/// The same for a placed disk (scaled, turned over, rotated, moved: the
/// uv is the local point's) and for the analytic cylinder given by `p0`,
/// `p1`, `radius` or placed by `to_world` (uv `(phi / 2 pi, z)` in the
/// frame Mitsuba builds from the axis), from Mitsuba 3.9.1's `ray_intersect` on the same rays.
/// Tolerance 2e-3 as above (the cylinder is analytic: f32 rounding only).
/// A shape, a ray's origin and direction, and Mitsuba's uv where it hits.
type Case = (&'static str, [f32; 3], [f32; 3], [f32; 2]);

#[test]
fn placed_disk_and_cylinder_uvs_are_mitsubas() {
    let cases: [Case; 10] = {
        let disk = r#"<shape type="disk"><transform name="to_world"><scale value="1.5"/><rotate y="1" angle="160"/><rotate z="1" angle="35"/><translate value="0, 0, 2"/></transform></shape>"#;
        let placed = r#"<shape type="cylinder"><transform name="to_world"><scale value="0.7"/><rotate y="1" angle="50"/><translate value="0.2, 0, -0.5"/></transform></shape>"#;
        let cyl = r#"<shape type="cylinder"><point name="p0" value="0, 0, -1"/><point name="p1" value="0.2, 0.1, 1"/><float name="radius" value="0.5"/></shape>"#;
        [
            (
                cyl,
                [2.0, 0.3, 0.2],
                [-1.0, 0.0, 0.0],
                [0.0791769, 0.627762],
            ),
            (cyl, [-2.0, 0.1, -0.5], [1.0, 0.0, 0.0], [0.47567, 0.227336]),
            (cyl, [0.1, 2.0, 0.6], [0.0, -1.0, 0.0], [0.269444, 0.809302]),
            (
                cyl,
                [0.05, -2.0, -0.8],
                [0.0, 1.0, 0.0],
                [0.759902, 0.0891462],
            ),
            (
                placed,
                [0.468, -2.0, -0.275],
                [0.0, 1.0, 0.0],
                [0.749979, 0.499896],
            ),
            (
                placed,
                [0.3, 2.0, -0.1],
                [0.0, -1.0, 0.0],
                [0.306215, 0.476742],
            ),
            (
                placed,
                [0.6, -2.0, -0.4],
                [0.0, 1.0, 0.0],
                [0.791511, 0.529566],
            ),
            (
                disk,
                [0.4, -0.3, 0.0],
                [0.0, 0.0, 1.0],
                [0.335464, 0.696637],
            ),
            (
                disk,
                [-0.5, 0.6, 0.0],
                [0.0, 0.0, 1.0],
                [0.520925, 0.235799],
            ),
            (disk, [1.0, 0.2, 0.0], [0.0, 0.0, 1.0], [0.716638, 0.56224]),
        ]
    };
    for (shape, o, d, uv) in cases {
        let xml = format!(r#"<scene version="3.0.0">{shape}</scene>"#);
        let sc = load_scene_str(&xml, Path::new("."), &[]).unwrap();
        let geoms: Vec<_> = sc.shapes.iter().map(|s| &s.geometry).collect();
        let acc = accel::build(Backend::default_available(), &geoms).unwrap();
        let ray = Ray::new(Vec3::from(o), Vec3::from(d));
        let hit = acc.intersect(&ray).expect("the ray hits the shape");
        let it = surface_interaction(&sc.shapes[0], 0, &ray, &hit);
        let want = Vec2::from(uv);
        assert!(
            (it.uv - want).abs().max_element() < 2e-3,
            "ray from {o:?}: uv {} against Mitsuba's {want}",
            it.uv
        );
    }
}
