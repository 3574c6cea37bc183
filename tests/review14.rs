//! Findings and checks of the review of the fourteenth session's changes
//! (branch `review`): the camera-sample allocation (`render/allocate.rs`)
//! and the XML prolog (`scene/xml/parse/prolog.rs`).

mod common;

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use common::*;
use glam::Vec3;

use caustica::geometry::Ray;
use caustica::integrators::{Context, Integrator, Stats};
use caustica::render::{Allocation, RenderSettings};
use caustica::sampling::{Sampler, SamplerConfig};
use caustica::scene::{Bsdf, Scene};

/// A `w` x `h` view of nothing in particular: the test integrators below
/// read only the camera ray's direction and the sampler.
fn view(w: u32, h: u32) -> Scene {
    let cam = camera(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y, 60.0, w, h);
    scene(
        vec![shape(square(0.0, 0.0, 0.0, 1.0, false), 0, None)],
        vec![Bsdf::diffuse(Vec3::splat(0.5))],
        Vec::new(),
        cam,
        w,
        h,
    )
}

/// Left of the image's centre (the camera's +x is its left: the sign only
/// has to split the image in two).
fn left(ray: &Ray) -> bool {
    ray.d.x > 0.0
}

/// A heavy-tailed pixel integrand with a known mean: on the image's left
/// half each sample is `TAIL / P` with probability `P` and 0 otherwise
/// (a rare bright path, the case the allocation's neighbour score is for),
/// on the right half it is the constant `TAIL` (zero variance: the floor).
/// Every pixel's expectation is `TAIL` exactly.
struct RarePaths;

const TAIL: f64 = 10.0;
const P: f64 = 0.01;

impl Integrator for RarePaths {
    fn name(&self) -> &'static str {
        "rare"
    }

    fn li(&self, _: &Context, ray: &Ray, s: &mut Sampler, _: &mut Stats) -> Vec3 {
        if !left(ray) {
            return Vec3::splat(TAIL as f32);
        }
        let hit = (s.next_1d() as f64) < P;
        Vec3::splat(if hit { (TAIL / P) as f32 } else { 0.0 })
    }
}

fn settings(seed: u64, spp: u32, allocation: Allocation) -> RenderSettings {
    RenderSettings {
        allocation,
        ..RenderSettings::new(SamplerConfig::independent(seed), spp)
    }
}

/// Exact unbiasedness of the allocated image on a heavy-tailed integrand:
/// the mean over the left half's pixels of each pixel's mean (red, in f64
/// from the film's sums) must be `TAIL` within 4.5 standard errors, the
/// standard error computed, not measured: a pixel with `N` samples has
/// variance `TAIL^2 (1 - P) / (P N)` of its mean if `N` does not depend on
/// its samples, and the pixels are independent, so the left half's mean
/// over `L` pixels and 8 seeds has variance `sum 1 / N` of the above over
/// `(8 L)^2` (about 0.3% of `TAIL` here; 4.5 standard errors fail a
/// correct allocation once in 150,000 runs). An allocation that reads a
/// pixel's own samples fails by far: a pixel whose 16 uniform samples
/// missed the tail (85% of them) reads a zero variance and keeps the miss
/// at the floor's share, one that caught it takes the cap and dilutes it
/// (checked by swapping `ring_scores` for the own score: 1.77, -82%). So
/// does the neighbour score read from every completed pass, as merged
/// (8.88, -11%, 14 standard errors): a pixel that caught the tail gives
/// its neighbours more samples, and their `v / m^2`, read from their own
/// mean, grows with their count (one hit in `N` samples reads `~N`), so
/// the pixel's next count rises with its own hit. Read from the uniform
/// phase only, no pixel's count depends on its samples (but through the
/// image-wide floor and water level).
#[test]
fn allocation_is_unbiased_on_a_heavy_tailed_integrand() {
    let (w, h) = (96, 64);
    let sc = view(w, h);
    let (mut sum, mut var, mut npix) = (0.0f64, 0.0f64, 0u64);
    let seeds = 8;
    for seed in 0..seeds {
        let r = render_settings_with(
            &sc,
            &RarePaths,
            &settings(seed, 64, Allocation::Variance),
            &AtomicBool::new(false),
        );
        let rep = r.allocation.as_ref().unwrap();
        assert!(rep.used && rep.max > 4 * rep.min, "{}", rep.line());
        let (sums, weights, counts) = (r.film.weighted_sums(), r.film.weights(), r.film.counts());
        let c = r.film.channels();
        for (p, &n) in counts.iter().enumerate() {
            if !heavy(&sc, p as u32) {
                continue;
            }
            sum += sums[p * c] / weights[p];
            var += TAIL * TAIL * (1.0 - P) / (P * n as f64);
            npix += 1;
        }
    }
    let n = npix as f64;
    let mean = sum / n;
    let se = (var / (n * n)).sqrt();
    assert!(
        (mean - TAIL).abs() < 4.5 * se,
        "heavy-tailed half's mean {mean}, expected {TAIL} (standard error {se})"
    );
    eprintln!("heavy-tailed half's mean {mean}, expected {TAIL}, standard error {se}");
}

/// Whether pixel `p` of `sc`'s film is on [`RarePaths`]'s heavy-tailed
/// side (by its centre's ray: with an even width no pixel straddles the
/// split).
fn heavy(sc: &Scene, p: u32) -> bool {
    let (w, h) = (sc.film.width, sc.film.height);
    let (x, y) = (p % w, p / w);
    left(
        &sc.camera
            .generate_ray((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32),
    )
}

/// [`RarePaths`] that sets `cancel` after `after` samples, as Ctrl-C or a
/// deadline would in the middle of a pass.
struct Stopping {
    n: AtomicU64,
    after: u64,
    cancel: &'static AtomicBool,
}

impl Integrator for Stopping {
    fn name(&self) -> &'static str {
        "stopping"
    }

    fn li(&self, ctx: &Context, ray: &Ray, s: &mut Sampler, st: &mut Stats) -> Vec3 {
        if self.n.fetch_add(1, Ordering::Relaxed) + 1 >= self.after {
            self.cancel.store(true, Ordering::Relaxed);
        }
        RarePaths.li(ctx, ray, s, st)
    }
}

/// The report's "last pass" numbers are those of a pass in the image: a
/// render stopped in its first allocated pass (after the uniform phase's
/// 16 x 1024 samples and 100 more) reports no allocated pass and no pixel
/// at the floor or the cap; they were the dropped pass's (the right half
/// of [`RarePaths`] is constant, so ~half the pixels sit at the floor).
/// One stopped in its second reports the first's numbers, as a render of
/// that many passes does.
#[test]
fn a_dropped_pass_is_not_in_the_allocation_report() {
    static STOP1: AtomicBool = AtomicBool::new(false);
    static STOP2: AtomicBool = AtomicBool::new(false);
    let sc = view(32, 32);
    let npix = 32 * 32;
    let s = settings(3, 64, Allocation::Variance);
    let integ = Stopping {
        n: AtomicU64::new(0),
        after: 16 * npix + 100,
        cancel: &STOP1,
    };
    let r = render_settings_with(&sc, &integ, &s, &STOP1);
    assert!(r.cancelled);
    let rep = r.allocation.as_ref().unwrap();
    assert_eq!(r.samples, 16 * npix, "{}", rep.line());
    assert!(!rep.used && rep.passes == 0, "{}", rep.line());
    assert_eq!((rep.at_cap, rep.at_floor), (0, 0), "{}", rep.line());
    // Stopped in the second allocated pass (16-32 took 16 x 1024, to the
    // rounding): the first's numbers, as a render of 32 spp reports them.
    let integ = Stopping {
        n: AtomicU64::new(0),
        after: 32 * npix + npix / 2 + 100,
        cancel: &STOP2,
    };
    let r = render_settings_with(&sc, &integ, &s, &STOP2);
    let whole = render_settings_with(
        &sc,
        &RarePaths,
        &settings(3, 32, Allocation::Variance),
        &AtomicBool::new(false),
    );
    let (a, b) = (r.allocation.unwrap(), whole.allocation.unwrap());
    assert!(r.cancelled && a.passes == 1, "{}", a.line());
    assert!(b.at_floor > 0, "{}", b.line());
    assert_eq!(
        (a.at_cap, a.at_floor),
        (b.at_cap, b.at_floor),
        "{}",
        a.line()
    );
}
