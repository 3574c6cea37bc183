//! The `principledthin` BSDF against Mitsuba 3's rendering of the same file.
//!
//! Scene: tests/reference/principledthin/thin.xml (an upright sheet with
//! every lobe on, anisotropic along its u, between an area light behind it
//! and one in front, over a grey floor; `path`, max_depth 6). Reference:
//! thin-mitsuba-48.exr, Mitsuba 3.9.1 scalar_rgb `path`, 4096 spp
//! (make_reference.py beside it).
//!
//! `common::assert_tiles_match`: each 8x8 tile's mean over two 256-spp
//! renders within 5 standard errors (estimated from their difference) plus
//! 1% of the value; whole-image means within 1%. The sheet covers about a
//! third of the image and carries light both ways (the light behind is seen
//! through it by specular and diffuse transmission, the one in front by
//! reflection and sheen), so a lobe off by a few percent of its weight, a
//! transmission sent back to the wrong side or a mirrored anisotropy moves
//! its tiles outside the tolerance. Measured when written (64 spp, one
//! seed): image mean within 0.7% of Mitsuba's in each channel.

mod common;

use std::path::Path;

use caustica::film::{read_image, Image};
use caustica::scene::load_scene;

fn render(spp: u32, seed: u64) -> Image {
    let defines = [("res".to_string(), "48".to_string())];
    let sc = load_scene(
        Path::new("tests/reference/principledthin/thin.xml"),
        &defines,
    )
    .unwrap();
    common::render_image(
        &sc,
        caustica::accel::Backend::default_available(),
        spp,
        seed,
    )
    .0
}

#[test]
fn principledthin_matches_mitsuba_by_tile() {
    let reference = read_image(Path::new(
        "tests/reference/principledthin/thin-mitsuba-48.exr",
    ))
    .unwrap();
    let a = render(256, 1);
    let b = render(256, 2);
    let worst = common::assert_tiles_match("principledthin", &a, &b, &reference);
    eprintln!("principledthin: worst tile error / tolerance: {worst}");
}
