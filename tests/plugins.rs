//! Mitsuba 3 plugins and parameters added for issue 9 (one small scene
//! each under tests/plugins/NAME/), path-traced against Mitsuba 3's
//! rendering of the same file: `mitsuba-64.exr` (scalar_rgb `path`,
//! 4096 spp, 64x64, seed 7), made by `tests/plugins/make_reference.py NAME`.
//!
//! The comparison (`common::assert_tiles_match`, shared with
//! tests/bsdfs_mitsuba.rs) is by 8x8-pixel tiles
//! (64 tiles): each tile's mean over two caustica renders (256 spp each,
//! seeds 1 and 2) must match the reference's within 5 standard errors plus
//! 1% of the value. The standard error comes from the data: the two renders
//! differ by noise alone, so per tile of `N` pixels `sum_p (a_p - b_p)^2 /
//! (4 N^2)` estimates the variance of the average's tile mean; the
//! reference's own noise (8x the samples of the average) adds 1/8 of that.
//! 5 sigma over 64 tiles x 3 channels leaves a false-alarm probability near
//! 1e-4 for a correct renderer, and the seeds are fixed, so the test is
//! deterministic. The 1% covers documented model differences (Mitsuba's
//! rational fit of the Beckmann masking term, 0.35%; half-precision
//! texels). The whole image's mean must agree within 1%.

mod common;

use std::path::Path;

use caustica::film::{read_image, Image};
use caustica::scene::load_scene;

fn render(scene: &str, spp: u32, seed: u64) -> Image {
    let defines = [("res".to_string(), "64".to_string())];
    let sc = load_scene(Path::new(scene), &defines).unwrap_or_else(|e| panic!("{e}"));
    common::render_image(
        &sc,
        caustica::accel::Backend::default_available(),
        spp,
        seed,
    )
    .0
}

/// The tile test of the module documentation for `tests/plugins/NAME/`.
fn matches_mitsuba(name: &str) {
    let dir = format!("tests/plugins/{name}");
    let reference = read_image(Path::new(&format!("{dir}/mitsuba-64.exr"))).unwrap();
    let scene = format!("{dir}/scene.xml");
    let a = render(&scene, 256, 1);
    let b = render(&scene, 256, 2);
    let worst = common::assert_tiles_match(name, &a, &b, &reference);
    eprintln!("{name}: worst tile error / tolerance: {worst}");
}

/// `roughconductor` with `alpha_u`/`alpha_v` checkerboards and
/// `roughdielectric` with a checkerboard `alpha`.
#[test]
fn textured_roughness_matches_mitsuba() {
    matches_mitsuba("textured_roughness");
}

/// `normalmap` (tangent-space map from a raw bitmap) and `bumpmap` (a raw
/// bitmap height field, `scale` 0.3), each over a diffuse BSDF.
#[test]
fn normalmap_and_bumpmap_match_mitsuba() {
    matches_mitsuba("normalmap_bumpmap");
}

/// `principled`: a metallic square with a clearcoat and a dielectric one
/// at a grazing angle with sheen and partial specular transmission. The
/// clearcoat is resolved (clearcoat 0 fails by 2.7% in a tile, 1.4x its
/// tolerance); the sheen is not (sheen 0 still passes): its lobe is a few
/// tenths of a percent here. The per-direction BSDF values against
/// Mitsuba's, sheen included, are checked in `tests/principled/`.
#[test]
fn principled_matches_mitsuba() {
    matches_mitsuba("principled");
}
