//! The BSDFs of issue 9 (roughplastic, roughdielectric, blendbsdf,
//! thindielectric, null, mask) in one small scene, path-traced, against
//! Mitsuba 3's rendering of the same file: tests/reference/bsdfs/bsdfs.xml,
//! reference bsdfs-mitsuba-64.exr (scalar_rgb `path`, 4096 spp, 64x64; the
//! script beside it made it).
//!
//! The comparison is by 8x8-pixel tiles (64 tiles): each tile's mean over
//! two caustica renders (256 spp each, seeds 1 and 2) must match the
//! reference's within 5 standard errors plus 1% of the value. The standard
//! error is estimated from the data: the two renders differ by noise alone,
//! so per tile of `N` pixels `sum_p (a_p - b_p)^2 / (4 N^2)` estimates the
//! variance of the average's tile mean (64 degrees of freedom); the
//! reference's own noise (16x the samples per render) adds 1/8 of that. 5 sigma over 64 tiles x 3 channels leaves a false alarm
//! probability near 1e-4 for a correct renderer, and the seeds are fixed,
//! so the test is deterministic. The 1% covers the documented model
//! differences: Mitsuba's rational fit of the Beckmann masking term (0.35%,
//! see src/scene/bsdf/microfacet.rs) and its f32 quadrature tables of
//! roughplastic. A null sphere drawn in front of the backdrop must leave
//! no trace, and the mask's stochastic pass-through must match Mitsuba's
//! lobe sampling in the mean.

mod common;

use std::path::Path;

use caustica::film::{read_image, Image};
use caustica::scene::load_scene;

fn render(spp: u32, seed: u64) -> Image {
    let defines = [("res".to_string(), "64".to_string())];
    let sc = load_scene(Path::new("tests/reference/bsdfs/bsdfs.xml"), &defines).unwrap();
    common::render_image(
        &sc,
        caustica::accel::Backend::default_available(),
        spp,
        seed,
    )
    .0
}

#[test]
fn new_bsdfs_match_mitsuba_by_tile() {
    let reference = read_image(Path::new("tests/reference/bsdfs/bsdfs-mitsuba-64.exr")).unwrap();
    let a = render(256, 1);
    let b = render(256, 2);
    let worst = common::assert_tiles_match("bsdfs", &a, &b, &reference);
    eprintln!("worst tile error / tolerance: {worst}");
}
