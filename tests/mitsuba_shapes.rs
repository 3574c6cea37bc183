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
