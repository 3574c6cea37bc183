//! A textured area emitter's radiance where it is light-sampled
//! (`Lights::sample`, through `light::texture_at`) is the radiance a ray
//! that hits the same point sees (`light::area_emission_at` at the hit's
//! interaction): the same uv on every shape a textured emitter may sit on,
//! transformed or flipped. `coverage_loader5` checks the rectangle and the
//! sphere seen from outside in expectation; this checks each sample point
//! by point, on the cylinder, disk, cube, a flipped rectangle and a sphere
//! seen from inside too.

use std::path::Path;

use caustica::accel::{self, Backend};
use caustica::geometry::{Frame, Ray, SurfacePoint};
use caustica::sampling::Sampler;
use caustica::scene::light::{area_emission_at, Lights};
use caustica::scene::load_scene_str;
use caustica::scene::shape::{surface_interaction, Interaction};
use glam::{Vec2, Vec3};

fn receiver(p: Vec3, n: Vec3) -> Interaction {
    Interaction {
        point: SurfacePoint {
            p,
            p_error: Vec3::ZERO,
            n,
        },
        shading: Frame::from_normal(n),
        uv: Vec2::ZERO,
        dp_du: Vec3::X,
        dp_dv: Vec3::Y,
        wo: n,
        shape: 0,
        prim: 0,
        bary: Vec2::ZERO,
    }
}

/// The emitter `shape` (its XML body before `<emitter>`) with an 8 x 8
/// checkerboard radiance, sampled 4000 times from `at`: every sample whose
/// point the ray toward it reaches first must carry, as `weight * pdf`,
/// the radiance `area_emission_at` gives at that hit. Relative 1e-4 (the
/// product of `le / pdf` and `pdf` rounds twice in f32, 1e-7); at most 1%
/// of the samples may differ (a point within f32 rounding of a checker
/// edge, where the sampled and the hit uv fall on its two sides; the
/// squares' edges are far from 1% of the area at these sizes), and at
/// least 1000 must be checked.
fn check(name: &str, shape: &str, at: Vec3) {
    let xml = format!(
        r#"<scene version="3.0.0"><shape {shape}<emitter type="area">
            <texture type="checkerboard" name="radiance">
            <rgb name="color0" value="1, 0.6, 0.15"/><rgb name="color1" value="0.05, 0.2, 0.9"/>
            <transform name="to_uv"><scale x="4" y="4"/></transform></texture></emitter></shape></scene>"#
    );
    let sc = load_scene_str(&xml, Path::new("."), &[]).unwrap_or_else(|e| panic!("{name}: {e}"));
    let lights = Lights::new(&sc);
    let geoms: Vec<_> = sc.shapes.iter().map(|s| &s.geometry).collect();
    let acc = accel::build(Backend::default_available(), &geoms).unwrap();
    let it = receiver(at, Vec3::new(0.3, -0.2, 1.0).normalize());
    let (mut checked, mut differ) = (0u32, 0u32);
    for i in 0..4000u64 {
        let mut s = Sampler::new(3, i, 0);
        let (c, u, e) = (s.next_1d(), s.next_2d(), s.next_1d());
        let Ok(ls) = lights.sample(&sc, &it, c, u, e) else {
            continue;
        };
        let le = ls.weight * ls.pdf;
        let ray = Ray::new(at, ls.wi);
        let Some(hit) = acc.intersect(&ray) else {
            continue;
        };
        // Only where the ray reaches the sampled point first.
        let target = ls.shadow.at(ls.shadow.tmax);
        let g = hit.geom_id as usize;
        let hi = surface_interaction(&sc.shapes[g], g, &ray, &hit);
        if (hi.point.p - target).length() > 1e-3 {
            continue;
        }
        let seen = area_emission_at(&sc.emitters[0], &hi);
        checked += 1;
        if (seen - le).abs().max_element() > 1e-4 * le.max_element() {
            differ += 1;
            if differ <= 3 {
                eprintln!(
                    "{name}: sample {i}: sampled {le} seen {seen} at uv {}",
                    hi.uv
                );
            }
        }
    }
    assert!(checked >= 1000, "{name}: only {checked} samples checked");
    assert!(
        differ * 100 <= checked,
        "{name}: {differ} of {checked} samples differ from the radiance seen at their point"
    );
}

#[test]
fn cylinder() {
    check(
        "cylinder",
        r#"type="cylinder"><point name="p0" value="0, 0, -1"/><point name="p1" value="0.2, 0.1, 1"/>
           <float name="radius" value="0.5"/>"#,
        Vec3::new(2.0, 0.3, 0.2),
    );
}

#[test]
fn cylinder_flipped_seen_from_inside() {
    check(
        "flipped cylinder",
        r#"type="cylinder"><boolean name="flip_normals" value="true"/>
           <point name="p0" value="0.1, 0, -1"/><point name="p1" value="0.1, 0.8, 1"/><float name="radius" value="0.5"/>"#,
        Vec3::new(0.1, 0.05, 0.0),
    );
}

#[test]
fn disk() {
    check(
        "disk",
        r#"type="disk"><transform name="to_world"><scale value="1.5"/><rotate y="1" angle="160"/><rotate z="1" angle="35"/><translate value="0, 0, 2"/></transform>"#,
        Vec3::new(0.4, -0.3, 0.0),
    );
}

#[test]
fn cube() {
    check(
        "cube",
        r#"type="cube"><transform name="to_world"><scale x="0.6" y="0.8" z="0.5"/><rotate x="1" y="1" angle="40"/><translate value="0, 0, 2"/></transform>"#,
        Vec3::new(1.2, -0.9, 0.3),
    );
}

#[test]
fn rectangle_flipped() {
    check(
        "flipped rectangle",
        r#"type="rectangle"><boolean name="flip_normals" value="true"/>
           <transform name="to_world"><rotate z="1" angle="25"/><translate value="0, 0, -1"/></transform>"#,
        Vec3::new(0.3, 0.2, -2.0),
    );
}

#[test]
fn sphere_seen_from_outside_and_inside() {
    check(
        "sphere (cone)",
        r#"type="sphere"><point name="center" value="0.3, -0.2, 2"/><float name="radius" value="0.6"/>"#,
        Vec3::new(0.0, 0.0, 0.0),
    );
    check(
        "flipped sphere from inside",
        r#"type="sphere"><point name="center" value="0.3, -0.2, 0.1"/><float name="radius" value="0.6"/><boolean name="flip_normals" value="true"/>"#,
        Vec3::new(0.2, -0.1, 0.2),
    );
}
