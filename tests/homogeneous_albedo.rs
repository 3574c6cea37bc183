//! Mitsuba 3's `homogeneous` medium with a `gridvolume` albedo (its
//! `docs/scenes/medium_homogeneous_sss_textured.xml`): loaded as a
//! heterogeneous medium whose constant sigma_t spans all of space
//! (`src/scene/xml/build/medium.rs`), against Mitsuba 3.9.1 at 4096 spp
//! (`tests/reference/homogeneous_albedo/`).

mod common;

use std::path::Path;

/// A checker albedo (0.2 / 0.95, repeated) in a cube of sigma_t 3 under a
/// constant environment and an area light, `volpath`: per 8x8 tile
/// (tolerance 5 SE of two 256-spp seeds + 1% of the tile,
/// `common::assert_tiles_match`; the image mean within 1%), both backends.
#[test]
fn homogeneous_medium_with_an_albedo_grid_matches_mitsuba() {
    let dir = Path::new("tests/reference/homogeneous_albedo");
    let reference =
        caustica::film::read_image(&dir.join("homogeneous-albedo-mitsuba-48.exr")).unwrap();
    let sc = caustica::scene::load_scene(&dir.join("scene.xml"), &[]).unwrap();
    for backend in common::backends() {
        let render = |seed| common::render_image(&sc, backend, 256, seed).0;
        let (a, b) = (render(1), render(2));
        let worst = common::assert_tiles_match(
            &format!("homogeneous albedo {backend:?}"),
            &a,
            &b,
            &reference,
        );
        eprintln!("homogeneous albedo {backend:?}: worst tile error / tolerance: {worst}");
    }
}
