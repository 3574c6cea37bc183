//! One image against Mitsuba 3.9.1 for the plugins of issue 9 items 4 and 5:
//! `tests/mitsuba_shapes/scene.xml` has an analytic cylinder with a bitmap
//! (`filter_type` nearest, `wrap_mode` mirror, `to_uv`), a shapegroup of a
//! sphere (bitmap, clamp, `raw`) and a cylinder placed by two instances (one
//! rotated and scaled), and a floor with a checkerboard (`to_uv` scale,
//! rotate, translate), lit by a constant environment (`path`, max_depth 2).
//! `reference.exr` is Mitsuba's render at 4096 spp (`make_reference.py`).
//!
//! Tolerances, at 256 spp per backend: the image mean within 0.5%, and every
//! 8 x 8 block's mean within 2.5%. Measured at 1024 spp (this machine): mean
//! +0.003%, worst block 0.41%, so noise at 256 spp is about 0.8% per block
//! and the bound leaves 3x. A uv convention off (u mirrored on the cylinder,
//! a missing `to_uv` translation, a half-texel shift with `nearest`) moves
//! the affected blocks by 10% or more.

mod common;

use std::path::Path;

use caustica::film::output::read_image;
use caustica::scene::load_scene;
use common::*;

#[test]
fn cylinder_instances_and_textures_match_mitsuba() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/mitsuba_shapes");
    let scene = load_scene(&dir.join("scene.xml"), &[]).unwrap();
    let reference = read_image(&dir.join("reference.exr")).unwrap();
    let (w, h) = (reference.width as usize, reference.height as usize);
    assert_eq!(
        (scene.film.width as usize, scene.film.height as usize),
        (w, h)
    );
    let sum = |px: &[[f32; 3]], x0: usize, y0: usize, n: usize| -> f64 {
        let mut s = 0.0;
        for y in y0..y0 + n {
            for x in x0..x0 + n {
                s += px[y * w + x].iter().map(|&v| v as f64).sum::<f64>();
            }
        }
        s
    };
    for backend in backends() {
        let (img, _) = render_image(&scene, backend, 256, 3);
        let (mr, mc) = (sum(&reference.pixels, 0, 0, w), sum(&img.pixels, 0, 0, w));
        assert!(
            ((mc - mr) / mr).abs() < 0.005,
            "{backend:?}: mean {mc} vs Mitsuba {mr}"
        );
        for by in (0..h).step_by(8) {
            for bx in (0..w).step_by(8) {
                let r = sum(&reference.pixels, bx, by, 8);
                let c = sum(&img.pixels, bx, by, 8);
                assert!(
                    ((c - r) / r).abs() < 0.025,
                    "{backend:?}: block at ({bx}, {by}): {c} vs Mitsuba {r}"
                );
            }
        }
    }
}

/// `<shape type="merge">` (Mitsuba 3's `merge.cpp`, which collapses its
/// meshes into one per BSDF for its BVH) renders as its child shapes placed
/// at the top level: the same image bit for bit, nested merges and
/// referenced BSDFs included. Its errors name their line: a non-shape child,
/// and a property (Mitsuba's merge takes none).
#[test]
fn a_merge_shape_is_its_child_shapes() {
    let shapes = r#"<shape type="rectangle"><transform name="to_world"><rotate x="1" angle="180"/><translate z="2"/></transform><ref id="red"/></shape>
        <shape type="sphere"><point name="center" x="0.3" y="0" z="1.5"/><float name="radius" value="0.2"/><bsdf type="diffuse"/></shape>
        <shape type="cube"><transform name="to_world"><scale value="0.1"/><translate x="-0.3" z="1.5"/></transform><ref id="red"/></shape>"#;
    let scene = |body: &str| {
        format!(
            r#"<scene version="3.0.0">
        <bsdf type="diffuse" id="red"><rgb name="reflectance" value="0.8, 0.2, 0.1"/></bsdf>
        {body}
        <emitter type="constant"/>
        <integrator type="path"><integer name="max_depth" value="3"/></integrator>
        <sensor type="perspective"><film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="16"/></film></sensor>
        </scene>"#
        )
    };
    let flat = load_xml(&scene(shapes), Path::new("."));
    let (a, b) = shapes.split_at(shapes.find("<shape type=\"cube\"").unwrap());
    let merged = load_xml(
        &scene(&format!(
            r#"<shape type="merge">{a}<shape type="merge">{b}</shape></shape>"#
        )),
        Path::new("."),
    );
    assert_eq!(merged.shapes.len(), 3);
    for backend in backends() {
        let (x, _) = render_image(&flat, backend, 4, 7);
        let (y, _) = render_image(&merged, backend, 4, 7);
        assert!(
            x.pixels == y.pixels,
            "{backend:?}: the merge's image differs"
        );
    }
    for (body, what) in [
        (
            "<shape type=\"merge\">\n<bsdf type=\"diffuse\"/></shape>",
            "holds only <shape>s",
        ),
        (
            "<shape type=\"merge\">\n<transform name=\"to_world\"><translate x=\"1\"/></transform></shape>",
            "to_world",
        ),
    ] {
        let xml = format!("<scene version=\"3.0.0\">\n{body}</scene>");
        let e = caustica::scene::load_scene_str(&xml, Path::new("."), &[]).unwrap_err();
        assert!(e.message.contains(what), "{e}");
        assert!(e.line.is_some(), "{e}");
    }
}
