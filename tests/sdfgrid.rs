//! Mitsuba 3's `sdfgrid` through the loader and both backends: a sphere's
//! distance grid as a plain shape and in a shapegroup placed by an
//! instance, hit where the sphere is by Embree and the Rust BVH alike
//! (`crosscheck`), and the loader's refusals with their file and line.

mod common;

use caustica::geometry::Ray;
use caustica::media::grid::vol_bytes;
use caustica::scene::shape::surface_interaction;
use caustica::scene::{load_scene_str, Geometry, Scene};
use glam::Vec3;

/// `n^3` samples of the distance to the sphere of centre (0.5, 0.5, 0.5)
/// and radius 0.3 at the grid's corners, `(i / (n - 1), ...)`.
fn sphere_samples(n: u32) -> Vec<f32> {
    let h = 1.0 / (n - 1) as f32;
    let mut v = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                v.push(
                    (Vec3::new(i as f32, j as f32, k as f32) * h - Vec3::splat(0.5)).length() - 0.3,
                );
            }
        }
    }
    v
}

fn dir_with_grids(test: &str) -> common::TempDir {
    let dir = common::TempDir::new("sdfgrid", test);
    let unit = (Vec3::ZERO, Vec3::ONE);
    std::fs::write(
        dir.join("sphere.vol"),
        vol_bytes([20, 20, 20], 1, unit, &sphere_samples(20)),
    )
    .unwrap();
    std::fs::write(
        dir.join("rgb.vol"),
        vol_bytes([2, 2, 2], 3, unit, &[0.5; 24]),
    )
    .unwrap();
    std::fs::write(
        dir.join("flat.vol"),
        vol_bytes([4, 4, 1], 1, unit, &[-1.0; 16]),
    )
    .unwrap();
    let mut short = vol_bytes([8, 8, 8], 1, unit, &[1.0; 512]);
    short.truncate(300);
    std::fs::write(dir.join("short.vol"), short).unwrap();
    dir
}

/// Two copies of the grid sphere: one placed by its own `to_world`
/// (scale 2, at x = -3), one in a group placed by an instance (scale 2,
/// rotated, at x = +3), both of world radius 0.6 around (-2, 1, 1) and
/// (4, 1, 1).
const TWO_SPHERES: &str = r#"<scene version="3.0.0">
  <bsdf type="diffuse" id="d"/>
  <shape type="sdfgrid" id="own">
    <string name="filename" value="sphere.vol"/>
    <string name="normals" value="analytic"/>
    <transform name="to_world"><scale value="2"/><translate x="-3"/></transform>
    <ref id="d"/>
  </shape>
  <shape type="shapegroup" id="g">
    <shape type="sdfgrid">
      <string name="filename" value="sphere.vol"/>
      <ref id="d"/>
    </shape>
  </shape>
  <shape type="instance">
    <ref id="g"/>
    <transform name="to_world">
      <translate value="-0.5 -0.5 -0.5"/><scale value="2"/><rotate z="1" angle="30"/>
      <translate value="4 1 1"/>
    </transform>
  </shape>
</scene>"#;

fn load(dir: &std::path::Path) -> Scene {
    common::load_xml(TWO_SPHERES, dir)
}

/// Rays at both spheres' centres from 2 away (400 directions each) hit each at distance 0.6
/// (within twice the grid's interpolation error, 1.1e-3 at 20 samples:
/// `(h^2 / 8)(2 / rho)` for the unit cube, times the scale 2), with the
/// outward normal, on both backends; the plain shape's name and the
/// instance's kind are the loader's.
#[test]
fn both_backends_hit_the_grid_spheres() {
    let dir = dir_with_grids("hit");
    let scene = load(&dir);
    assert_eq!(scene.shapes.len(), 2);
    assert!(matches!(scene.shapes[0].geometry, Geometry::SdfGrid(_)));
    assert!(matches!(scene.shapes[1].geometry, Geometry::Instance(_)));
    let centres = [Vec3::new(-2.0, 1.0, 1.0), Vec3::new(4.0, 1.0, 1.0)];
    let h = 1.0 / 19.0f32;
    let bound = 2.0 * (h * h / 8.0 * 2.0 / (0.3 - 3f32.sqrt() * h)) + 1e-4;
    for backend in common::backends() {
        let acc = common::build(&scene, backend);
        for (k, c) in centres.iter().enumerate() {
            for i in 0..400 {
                // Directions on a spiral over the sphere.
                let z = 1.0 - 2.0 * (i as f32 + 0.5) / 400.0;
                let phi = i as f32 * 2.399_963;
                let r = (1.0 - z * z).sqrt();
                let d = Vec3::new(r * phi.cos(), r * phi.sin(), z);
                let o = *c - d * 2.0;
                let ray = Ray::new(o, d);
                let hit = acc
                    .intersect(&ray)
                    .unwrap_or_else(|| panic!("{backend:?} missed {k}"));
                assert_eq!(hit.geom_id as usize, k);
                let p = ray.at(hit.t);
                assert!(
                    ((p - *c).length() - 0.6).abs() <= bound,
                    "{backend:?}: {}",
                    (p - *c).length()
                );
                let si = surface_interaction(&scene.shapes[k], k, &ray, &hit);
                assert!(
                    si.point.n.dot((p - *c).normalize()) > 0.99,
                    "{backend:?} {}",
                    si.point.n
                );
                assert!(si.shading.n.dot((p - *c).normalize()) > 0.99);
                assert_eq!(si.uv, glam::Vec2::ZERO);
                // A ray leaving the hit by the crate's offset rule does not
                // hit the same surface again on the near side.
                let out = si.point.spawn_ray(si.point.n);
                if let Some(h2) = acc.intersect(&out) {
                    assert!(
                        h2.geom_id as usize != k,
                        "{backend:?}: self-hit at t = {}",
                        h2.t
                    );
                }
                assert!(acc.occluded(&Ray { tmax: 2.0, ..ray }));
            }
        }
    }
}

/// `crosscheck`'s rays (camera, random, from surfaces, grazing) give the
/// same hits on Embree and the BVH: no hit or id mismatch beyond those it
/// explains as a boundary graze, no self-hit.
#[cfg(feature = "embree")]
#[test]
fn crosscheck_agrees_on_the_grid() {
    use caustica::accel::crosscheck::{crosscheck, generate_rays};
    use caustica::accel::Backend;
    let dir = dir_with_grids("crosscheck");
    let scene = load(&dir);
    let a = common::build(&scene, Backend::Embree);
    let b = common::build(&scene, Backend::Bvh);
    let rays = generate_rays(&scene, 20_000, 3);
    let rep = crosscheck(&*a, &*b, &rays, &scene);
    assert_eq!(rep.hit_mismatches, 0, "{:?}", rep.examples);
    assert_eq!(rep.id_mismatches, 0, "{:?}", rep.examples);
    assert!(
        rep.max_rel_distance_diff <= 1e-4,
        "{}",
        rep.max_rel_distance_diff
    );
    assert_eq!(rep.self_hits_a + rep.self_hits_b, 0, "{:?}", rep.examples);
    assert_eq!(rep.batch_mismatches_a + rep.batch_mismatches_b, 0);
    assert_eq!(rep.occluded_mismatches_a + rep.occluded_mismatches_b, 0);
}

fn refusal(xml: &str, dir: &std::path::Path) -> String {
    match load_scene_str(xml, dir, &[]) {
        Ok(_) => panic!("should be refused:\n{xml}"),
        Err(e) => e.to_string(),
    }
}

fn one(inner: &str) -> String {
    format!(
        "<scene version=\"3.0.0\">\n  <shape type=\"sdfgrid\">\n    {inner}\n  </shape>\n</scene>"
    )
}

/// The loader's refusals, each at its line: a missing file, a grid of one
/// sample along an axis, three channels, a file shorter than its header
/// says, no filename, an unknown `normals`, an area emitter.
#[test]
fn bad_sdfgrids_are_refused_with_their_line() {
    let dir = dir_with_grids("refusals");
    let cases = [
        (
            r#"<string name="filename" value="nowhere.vol"/>"#,
            "nowhere.vol",
            ":3:",
        ),
        (
            r#"<string name="filename" value="flat.vol"/>"#,
            "at least 2 samples",
            ":3:",
        ),
        (
            r#"<string name="filename" value="rgb.vol"/>"#,
            "3 channels",
            ":3:",
        ),
        (
            r#"<string name="filename" value="short.vol"/>"#,
            "needs 2096 bytes, but the file has 300",
            ":3:",
        ),
        (
            r#"<string name="normals" value="smooth"/>"#,
            "needs <string name=\"filename\"",
            ":2:",
        ),
        (
            r#"<string name="filename" value="sphere.vol"/><string name="normals" value="falcao"/>"#,
            "normals must be 'analytic' or 'smooth'",
            ":3:",
        ),
        (
            r#"<string name="filename" value="sphere.vol"/><emitter type="area"/>"#,
            "cannot carry an area emitter",
            ":2:",
        ),
    ];
    for (inner, what, line) in cases {
        let e = refusal(&one(inner), &dir);
        assert!(e.contains(what), "expected '{what}' in: {e}");
        assert!(e.contains(line), "expected line '{line}' in: {e}");
    }
}

/// `flip_normals` is read and, as in Mitsuba's `sdfgrid`, not applied.
#[test]
fn flip_normals_is_ignored_as_in_mitsuba() {
    let dir = dir_with_grids("flip");
    let scene = common::load_xml(
        &one(
            r#"<string name="filename" value="sphere.vol"/><boolean name="flip_normals" value="true"/>"#,
        ),
        &dir,
    );
    assert!(!scene.shapes[0].flip_normals);
}
