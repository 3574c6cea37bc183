//! Mitsuba 3 plugins and parameters added for issue 9 (one small scene
//! each under tests/plugins/NAME/), path-traced against Mitsuba 3's
//! rendering of the same file: `mitsuba-64.exr` (scalar_rgb `path`,
//! 4096 spp, 64x64), made by `make_reference.py` beside it.
//!
//! The comparison is the one of tests/bsdfs_mitsuba.rs, by 8x8-pixel tiles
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

const TILE: u32 = 8;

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

fn tile_sums(img: &Image, f: &dyn Fn(u32, u32, usize) -> f64) -> Vec<[f64; 3]> {
    let tw = img.width / TILE;
    let mut out = vec![[0.0f64; 3]; (tw * (img.height / TILE)) as usize];
    for y in 0..img.height {
        for x in 0..img.width {
            let t = &mut out[((y / TILE) * tw + x / TILE) as usize];
            for (c, v) in t.iter_mut().enumerate() {
                *v += f(x, y, c);
            }
        }
    }
    out
}

/// The tile test of the module documentation for `tests/plugins/NAME/`.
fn matches_mitsuba(name: &str) {
    let dir = format!("tests/plugins/{name}");
    let reference = read_image(Path::new(&format!("{dir}/mitsuba-64.exr"))).unwrap();
    let scene = format!("{dir}/scene.xml");
    let a = render(&scene, 256, 1);
    let b = render(&scene, 256, 2);
    assert_eq!((a.width, a.height), (reference.width, reference.height));
    let n = (TILE * TILE) as f64;
    let mean = |img: &Image| tile_sums(img, &|x, y, c| img.get(x, y)[c] as f64 / n);
    let (ta, tb, tr) = (mean(&a), mean(&b), mean(&reference));
    let tv = tile_sums(&a, &|x, y, c| {
        let d = (a.get(x, y)[c] - b.get(x, y)[c]) as f64;
        d * d / (4.0 * n * n)
    });
    let mut worst = (0.0f64, 0usize, 0usize);
    for t in 0..tr.len() {
        for c in 0..3 {
            let m = 0.5 * (ta[t][c] + tb[t][c]);
            let var = tv[t][c] * (1.0 + 1.0 / 8.0);
            let tol = 5.0 * var.sqrt() + 0.01 * tr[t][c].abs();
            let err = (m - tr[t][c]).abs();
            if err / tol > worst.0 {
                worst = (err / tol, t, c);
            }
            assert!(
                err <= tol,
                "{name}: tile {t} ({}, {}) channel {c}: caustica {m} (renders {} and {}) vs Mitsuba {}; tolerance {tol}",
                (t as u32 % (64 / TILE)) * TILE,
                (t as u32 / (64 / TILE)) * TILE,
                ta[t][c],
                tb[t][c],
                tr[t][c]
            );
        }
    }
    eprintln!("{name}: worst tile error / tolerance: {worst:?}");
    let (ma, mb, mr) = (a.mean(), b.mean(), reference.mean());
    for c in 0..3 {
        let m = 0.5 * (ma[c] + mb[c]);
        assert!(
            ((m - mr[c]) / mr[c]).abs() < 0.01,
            "{name}: channel {c}: mean {m} vs Mitsuba {}",
            mr[c]
        );
    }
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
