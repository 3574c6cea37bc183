//! Mitsuba's `mesh_attribute` texture (`src/scene/mesh_attribute.rs`):
//! vertex colours and face weights read from a PLY file reach the BSDF at
//! the hit's triangle and barycentrics, exactly, and a render of
//! `tests/mesh_attribute/scene.xml` matches Mitsuba 3.9.1's
//! (`tests/mesh_attribute/ref.exr`, made by `make_reference.py` there).

mod common;

use std::path::{Path, PathBuf};

use caustica::geometry::{Hit, Ray};
use caustica::scene::shape::surface_interaction;
use caustica::scene::{bsdf, load_scene, load_scene_str};
use glam::Vec3;

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/mesh_attribute")
}

/// The vertex colours and face weights `make_reference.py` wrote.
const COLS: [[f32; 3]; 6] = [
    [0.9, 0.1, 0.1],
    [0.1, 0.9, 0.1],
    [0.1, 0.1, 0.9],
    [0.8, 0.8, 0.2],
    [0.5, 0.5, 0.5],
    [0.2, 0.7, 0.9],
];
const FACES: [[usize; 3]; 4] = [[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]];
const WEIGHTS: [f32; 4] = [0.0, 0.25, 0.75, 1.0];

/// At every triangle and a few barycentrics, the diffuse BSDF of shape 0
/// reflects the interpolated vertex colour and the blend of shape 1 the
/// face's weight: `f cos = rho cos / pi` with `rho` computed here the way
/// Mitsuba interpolates (`b0 c0 + b1 c1 + b2 c2`), to 1e-6 relative (f32
/// rounding of the interpolation and of the frame's cosine).
#[test]
fn the_bsdf_reads_the_attribute_of_the_hit_triangle() {
    let scene = load_scene(&dir().join("scene.xml"), &[]).unwrap();
    let wi = Vec3::new(0.0, 0.6, 0.8);
    for (si, shape) in scene.shapes.iter().enumerate() {
        for (prim, f) in FACES.iter().enumerate() {
            for (b1, b2) in [
                (0.25f32, 0.5f32),
                (0.0, 0.0),
                (0.125, 0.75),
                (1.0 / 3.0, 1.0 / 3.0),
            ] {
                let hit = Hit {
                    t: 6.0,
                    geom_id: si as u32,
                    prim_id: prim as u32,
                    u: b1,
                    v: b2,
                    ng: Vec3::Z,
                };
                let ray = Ray::new(Vec3::new(0.0, 0.0, 6.0), -Vec3::Z);
                let it = surface_interaction(shape, si, &ray, &hit);
                let got = bsdf::eval(&scene.bsdfs[shape.bsdf], &it, wi);
                let b0 = 1.0 - b1 - b2;
                let rho = if si == 0 {
                    let c = |k: usize| Vec3::from(COLS[f[k]]);
                    c(0) * b0 + c(1) * b1 + c(2) * b2
                } else {
                    let w = WEIGHTS[prim];
                    Vec3::new(0.8, 0.1, 0.1) * (1.0 - w) + Vec3::new(0.1, 0.2, 0.8) * w
                };
                let want = rho * (0.8 / std::f32::consts::PI);
                assert!(
                    (got - want).abs().max_element() <= 1e-6 * want.max_element(),
                    "shape {si} triangle {prim} at ({b1}, {b2}): {got} != {want}"
                );
            }
        }
    }
}

/// caustica's `direct` render of scene.xml at 64 spp against Mitsuba's at
/// 4096 spp. The scene is lit by a directional light only, so the noise is
/// that of the pixel filter over the squares' edges: measured relMSE
/// 1.3e-3 and channel means within 0.3% at 64 spp. Tolerances: relMSE
/// 5e-3 and means within 1%; a wrong attribute (colours or weights on the
/// wrong triangles, no interpolation, the 0 of an unbound texture) moves
/// the mean of a channel by more than 10% and the relMSE past 0.05.
#[test]
fn render_matches_mitsuba() {
    let scene = load_scene(&dir().join("scene.xml"), &[]).unwrap();
    let reference = caustica::film::input::read_image(&dir().join("ref.exr")).unwrap();
    let (img, _) = common::render_image(&scene, common::backends()[0], 64, 1);
    assert_eq!((img.width, img.height), (reference.width, reference.height));
    let (mut num, mut den) = (0.0f64, 0.0f64);
    let (mut ma, mut mr) = ([0.0f64; 3], [0.0f64; 3]);
    for (a, r) in img.pixels.iter().zip(&reference.pixels) {
        for c in 0..3 {
            num += (a[c] as f64 - r[c] as f64).powi(2);
            den += (r[c] as f64).powi(2);
            ma[c] += a[c] as f64;
            mr[c] += r[c] as f64;
        }
    }
    let rel = num / den;
    assert!(rel < 5e-3, "relMSE {rel}");
    for c in 0..3 {
        let d = (ma[c] / mr[c] - 1.0).abs();
        assert!(
            d < 0.01,
            "channel {c}: mean {} vs Mitsuba's {}",
            ma[c],
            mr[c]
        );
    }
}

fn load_err(xml: &str) -> String {
    match load_scene_str(xml, &dir(), &[]) {
        Ok(_) => panic!("the scene should be refused:\n{xml}"),
        Err(e) => e.to_string(),
    }
}

fn on(shape: &str, attr: &str) -> String {
    format!(
        r#"<scene version="3.0.0">
  {shape_open}
    <bsdf type="diffuse">
      <texture type="mesh_attribute" name="reflectance"><string name="name" value="{attr}"/></texture>
    </bsdf>
  </shape>
</scene>"#,
        shape_open = shape
    )
}

/// What cannot be read stops at load time with the file, line and the one
/// missing thing (Mitsuba throws only when such a shape is hit).
#[test]
fn missing_attributes_are_refused_clearly() {
    let e = load_err(&on(
        r#"<shape type="ply"><string name="filename" value="grid.ply"/>"#,
        "vertex_normal",
    ));
    assert!(
        e.contains(":2:")
            && e.contains("\"vertex_normal\"")
            && e.contains("it has: vertex_color, face_weight"),
        "{e}"
    );
    let e = load_err(&on(r#"<shape type="sphere">"#, "vertex_color"));
    assert!(e.contains(":4:") && e.contains("is not a mesh"), "{e}");
    let e = load_err(&on(r#"<shape type="rectangle">"#, "face_color"));
    assert!(e.contains("a mesh without attributes"), "{e}");
    let e = load_err(&on(
        r#"<shape type="ply"><string name="filename" value="grid.ply"/>"#,
        "color",
    ));
    assert!(
        e.contains("must start with \"vertex_\" or \"face_\""),
        "{e}"
    );
}

/// A BSDF declared once and shared by two meshes reads each mesh's own
/// attribute (the data is bound per shape, not per BSDF).
#[test]
fn a_shared_bsdf_reads_each_shapes_own_attribute() {
    let xml = r#"<scene version="3.0.0">
  <bsdf type="diffuse" id="b">
    <texture type="mesh_attribute" name="reflectance"><string name="name" value="face_weight"/><float name="scale" value="0.5"/></texture>
  </bsdf>
  <shape type="ply"><string name="filename" value="grid.ply"/><ref id="b"/></shape>
  <shape type="ply"><string name="filename" value="grid.ply"/><ref id="b"/>
    <transform name="to_world"><translate z="1"/></transform></shape>
</scene>"#;
    let scene = load_scene_str(xml, &dir(), &[]).unwrap();
    assert_eq!(scene.shapes[0].bsdf, scene.shapes[1].bsdf);
    let wi = Vec3::Z;
    for si in 0..2 {
        for prim in 0..4 {
            let hit = Hit {
                t: 1.0,
                geom_id: si as u32,
                prim_id: prim,
                u: 0.2,
                v: 0.3,
                ng: Vec3::Z,
            };
            let ray = Ray::new(Vec3::new(0.0, 0.0, 5.0), -Vec3::Z);
            let it = surface_interaction(&scene.shapes[si], si, &ray, &hit);
            let got = bsdf::eval(&scene.bsdfs[0], &it, wi);
            let want = 0.5 * WEIGHTS[prim as usize] / std::f32::consts::PI;
            assert!(
                (got - Vec3::splat(want)).abs().max_element() < 1e-7,
                "{si} {prim}: {got}"
            );
        }
    }
}
