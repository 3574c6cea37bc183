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

const TILE: u32 = 8;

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

/// Per tile and channel, `sum_p (a_p - b_p)^2 / (4 N^2)`.
fn tile_vars(a: &Image, b: &Image) -> Vec<[f64; 3]> {
    let tw = a.width / TILE;
    let n = (TILE * TILE) as f64;
    let mut out = vec![[0.0f64; 3]; (tw * (a.height / TILE)) as usize];
    for y in 0..a.height {
        for x in 0..a.width {
            let (p, q) = (a.get(x, y), b.get(x, y));
            let t = &mut out[((y / TILE) * tw + x / TILE) as usize];
            for c in 0..3 {
                let d = (p[c] - q[c]) as f64;
                t[c] += d * d / (4.0 * n * n);
            }
        }
    }
    out
}

fn tile_means(img: &Image) -> Vec<[f64; 3]> {
    let (tw, th) = (img.width / TILE, img.height / TILE);
    let mut out = vec![[0.0f64; 3]; (tw * th) as usize];
    for y in 0..img.height {
        for x in 0..img.width {
            let p = img.get(x, y);
            let t = &mut out[((y / TILE) * tw + x / TILE) as usize];
            for c in 0..3 {
                t[c] += p[c] as f64 / (TILE * TILE) as f64;
            }
        }
    }
    out
}

#[test]
fn new_bsdfs_match_mitsuba_by_tile() {
    let reference = read_image(Path::new("tests/reference/bsdfs/bsdfs-mitsuba-64.exr")).unwrap();
    let a = render(256, 1);
    let b = render(256, 2);
    assert_eq!((a.width, a.height), (reference.width, reference.height));
    let (ta, tb, tr) = (tile_means(&a), tile_means(&b), tile_means(&reference));
    let tv = tile_vars(&a, &b);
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
                "tile {t} ({}, {}) channel {c}: caustica {m} (renders {} and {}) vs Mitsuba {}; tolerance {tol}",
                (t as u32 % (64 / TILE)) * TILE,
                (t as u32 / (64 / TILE)) * TILE,
                ta[t][c],
                tb[t][c],
                tr[t][c]
            );
        }
    }
    eprintln!("worst tile error / tolerance: {worst:?}");
    // And the whole image's mean within 1%.
    let (ma, mb, mr) = (a.mean(), b.mean(), reference.mean());
    for c in 0..3 {
        let m = 0.5 * (ma[c] + mb[c]);
        assert!(
            ((m - mr[c]) / mr[c]).abs() < 0.01,
            "channel {c}: {m} vs {}",
            mr[c]
        );
    }
}
