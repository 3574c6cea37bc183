//! `pplastic` (Mitsuba 3's polarized plastic, evaluated unpolarized) on two
//! spheres, path-traced, against Mitsuba 3's rendering of the same file:
//! tests/reference/pplastic/pplastic.xml, reference
//! pplastic-mitsuba-48.exr (scalar_rgb `path`, 4096 spp, 48x48; the script
//! beside it made it).
//!
//! The comparison is `common::assert_tiles_match` (as tests/bsdfs_mitsuba.rs):
//! each 8x8 tile's mean over two caustica renders (256 spp each, seeds 1
//! and 2) must match the reference's within 5 standard errors (estimated
//! from the two renders' difference) plus 1% of the value. The 1% covers
//! Mitsuba's rational fit of the Beckmann masking term (0.35%, see
//! src/scene/bsdf/microfacet.rs), used by the right sphere.
//! Measured: worst tile at 0.31 of its tolerance; dropping one of the
//! diffuse term's two `(1 - F)` factors (about 6% brighter) fails it
//! (tile 13, red: 0.4545 against 0.4293, tolerance 0.0132).

mod common;

use std::path::Path;

use caustica::film::{read_image, Image};
use caustica::scene::load_scene;

fn render(spp: u32, seed: u64) -> Image {
    let defines = [("res".to_string(), "48".to_string())];
    let sc = load_scene(Path::new("tests/reference/pplastic/pplastic.xml"), &defines).unwrap();
    common::render_image(
        &sc,
        caustica::accel::Backend::default_available(),
        spp,
        seed,
    )
    .0
}

#[test]
fn pplastic_matches_mitsuba_by_tile() {
    let reference = read_image(Path::new(
        "tests/reference/pplastic/pplastic-mitsuba-48.exr",
    ))
    .unwrap();
    let a = render(256, 1);
    let b = render(256, 2);
    let worst = common::assert_tiles_match("pplastic", &a, &b, &reference);
    eprintln!("worst tile error / tolerance: {worst}");
}
