//! The render driver's options end to end: samplers feeding an integrator,
//! AOVs, adaptive sampling, time budgets and cancellation.

mod common;

use std::sync::atomic::AtomicBool;
use std::time::Duration;

use common::*;
use glam::Vec3;

use caustica::accel::Backend;
use caustica::film::Aov;
use caustica::integrators::{self, Context};
use caustica::render::{render_with, Adaptive, RenderResult, RenderSettings};
use caustica::sampling::{SamplerConfig, SamplerKind};
use caustica::scene::light::Lights;
use caustica::scene::{Bsdf, Emitter, Scene};

/// A diffuse plane (reflectance 0.5) filling the view of a camera 2 units
/// above it, looking straight down, under a uniform environment of radiance
/// 1: every pixel's exact value is 0.5.
fn plane_scene(w: u32, h: u32) -> Scene {
    let cam = camera(Vec3::new(0.0, 0.0, 2.0), Vec3::ZERO, Vec3::Y, 10.0, w, h);
    scene(
        vec![shape(square(0.0, 0.0, 0.0, 50.0, false), 0, None)],
        vec![Bsdf::diffuse(Vec3::splat(0.5))],
        vec![Emitter::Constant {
            radiance: Vec3::ONE,
        }],
        cam,
        w,
        h,
    )
}

fn run(sc: &Scene, s: &RenderSettings, cancel: bool) -> RenderResult {
    let acc = build(sc, Backend::Bvh);
    let lights = Lights::new(sc);
    let ctx = Context {
        scene: sc,
        accel: acc.as_ref(),
        lights: &lights,
    };
    let integ = integrators::create(&sc.integrator).unwrap();
    render_with(&ctx, integ.as_ref(), s, &AtomicBool::new(cancel))
}

fn rmse_to(img: &caustica::film::Image, v: f32) -> f64 {
    let se: f64 = img
        .pixels
        .iter()
        .flat_map(|p| p.iter())
        .map(|&c| ((c - v) as f64).powi(2))
        .sum();
    (se / (img.pixels.len() * 3) as f64).sqrt()
}

/// The samplers reach the integrator's light sampling: on the environment-
/// lit plane the stratified and quasi-random kinds have a much lower error
/// than independent samples at the same 64 spp. The environment is sampled
/// uniformly on the sphere, so the integrand is `max(0, cos theta)`, a
/// function of one sample coordinate with a kink: the 1D-stratified kinds
/// (lhs, multijitter: 64 strata along it) gain most (measured 0.19 and 0.17
/// of the independent RMSE), sobol 0.15, halton 0.37 (its bases 7 and 11
/// are only partly balanced at 64 samples), stratified 0.53 (an 8 x 8 grid:
/// 8 strata along that axis). Each RMSE is over 1600 pixels, so its own
/// sampling error is about 2%; the bound of 0.6 leaves room for that.
#[test]
fn better_samplers_lower_the_error_of_an_integrator() {
    let sc = plane_scene(40, 40);
    let err = |kind| {
        let s = RenderSettings::new(SamplerConfig::new(kind, 1, 64), 64);
        let r = with_threads(2, || run(&sc, &s, false));
        assert_eq!(r.stats.nonfinite, 0);
        rmse_to(&r.film.image(), 0.5)
    };
    let ind = err(SamplerKind::Independent);
    assert!(ind > 1e-3, "the independent estimate must be noisy ({ind})");
    for kind in [
        SamplerKind::Stratified,
        SamplerKind::Lhs,
        SamplerKind::Multijitter,
        SamplerKind::Halton,
        SamplerKind::Sobol,
    ] {
        let e = err(kind);
        println!("{kind:?}: rmse {e:.3e}, {:.3} of independent", e / ind);
        assert!(e < 0.6 * ind, "{kind:?}: rmse {e} vs independent {ind}");
    }
}

#[test]
fn aovs_of_the_first_hit() {
    let (w, h) = (9, 9);
    let sc = plane_scene(w, h);
    let mut s = RenderSettings::new(SamplerConfig::new(SamplerKind::Sobol, 0, 16), 16);
    s.aovs = vec![Aov::Spp, Aov::Depth, Aov::Albedo, Aov::Normal];
    let r = run(&sc, &s, false);
    let names: Vec<Aov> = r.aovs.iter().map(|(a, _)| *a).collect();
    assert_eq!(names, s.aovs);
    let get = |a: Aov| &r.aovs.iter().find(|(k, _)| *k == a).unwrap().1;
    let (depth, albedo, normal, spp) = (
        get(Aov::Depth),
        get(Aov::Albedo),
        get(Aov::Normal),
        get(Aov::Spp),
    );
    let c = (h / 2 * w + w / 2) as usize;
    // The centre pixel looks (almost) straight down: distance 2, and at most
    // 2 / cos(half the 10 degree field of view) at the corners.
    assert!(
        (depth.pixels[c][0] - 2.0).abs() < 1e-3,
        "{:?}",
        depth.pixels[c]
    );
    for p in &depth.pixels {
        assert!(p[0] >= 2.0 - 1e-4 && p[0] < 2.0 / (5f32.to_radians().cos().powi(2)));
    }
    for p in &albedo.pixels {
        assert!(p.iter().all(|&v| (v - 0.5).abs() < 1e-6), "{p:?}");
    }
    for p in &normal.pixels {
        assert_eq!(*p, [0.0, 0.0, 1.0]);
    }
    for p in &spp.pixels {
        assert_eq!(*p, [16.0; 3]);
    }
    // A miss is 0 in every hit AOV: look away from the plane.
    let mut up = plane_scene(4, 4);
    up.emitters.clear();
    up.camera = camera(
        Vec3::new(0.0, 0.0, 2.0),
        Vec3::new(0.0, 0.0, 5.0),
        Vec3::Y,
        10.0,
        4,
        4,
    );
    let r = run(&up, &s, false);
    for (a, img) in &r.aovs {
        if *a != Aov::Spp {
            assert!(img.pixels.iter().all(|p| *p == [0.0; 3]), "{a:?}");
        }
    }
    // Without AOVs nothing is accumulated.
    let r = run(
        &sc,
        &RenderSettings::new(SamplerConfig::independent(0), 2),
        false,
    );
    assert!(r.aovs.is_empty());
}

/// Adaptive sampling spends the samples where the noise is: half the image
/// sees the lit plane (noisy), half the black sky (noise-free).
#[test]
fn adaptive_sampling_puts_samples_where_the_noise_is() {
    let (w, h) = (16, 16);
    let mut sc = plane_scene(w, h);
    // Tilt the camera so the horizon crosses the image, and light the
    // plane with a small area light instead of the environment, so the
    // sky is black.
    sc.camera = camera(
        Vec3::new(0.0, -4.0, 1.0),
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::Z,
        60.0,
        w,
        h,
    );
    sc.shapes
        .push(shape(square(0.0, 0.0, 3.0, 0.2, true), 0, Some(0)));
    sc.emitters = vec![Emitter::Area {
        shape: 1,
        radiance: Vec3::splat(50.0),
        texture: None,
    }];
    let spp = 256;
    let mut s = RenderSettings::new(SamplerConfig::new(SamplerKind::Independent, 2, spp), spp);
    s.adaptive = Some(Adaptive::new(0.02, spp));
    let r = run(&sc, &s, false);
    let img = r.film.image();
    let counts = r.film.counts();
    let (mut dark, mut lit) = (vec![], vec![]);
    for (p, &n) in img.pixels.iter().zip(counts) {
        if p[0] == 0.0 {
            dark.push(n);
        } else {
            lit.push(n);
        }
    }
    assert!(!dark.is_empty() && !lit.is_empty());
    assert!(
        dark.iter().all(|&n| n == 16),
        "black pixels stop at the minimum"
    );
    let mean_lit = lit.iter().sum::<u32>() as f64 / lit.len() as f64;
    assert!(mean_lit > 64.0, "lit pixels keep sampling: {mean_lit}");
    // Every pixel that stopped before the end converged (and some may have
    // converged at the very last pass).
    let stopped = counts.iter().filter(|&&n| n < spp).count() as u64;
    assert!(r.converged >= stopped && r.converged <= (w * h) as u64);
    assert!(r.samples < (spp as u64) * (w * h) as u64);
}

#[test]
fn a_time_budget_keeps_whole_passes() {
    let sc = plane_scene(24, 16);
    let mut s = RenderSettings::new(SamplerConfig::new(SamplerKind::Sobol, 4, 64), u32::MAX);
    s.time_limit = Some(Duration::from_millis(150));
    let r = run(&sc, &s, false);
    assert!(r.timed_out);
    assert!(!r.cancelled);
    assert!(r.spp_done >= 1);
    assert!(r.film.counts().iter().all(|&n| n == r.spp_done));
    assert!(r.elapsed_completed <= r.elapsed);
    // The image is the render of spp_done samples: the pass in flight at
    // the deadline was dropped, not half-added. The budget sizes its passes
    // from the measured rate, so the f64 sums are grouped differently from a
    // fixed render's: equal to float rounding (1e-5 relative; a half-added
    // pass would differ by whole samples).
    let f = RenderSettings::new(SamplerConfig::new(SamplerKind::Sobol, 4, 64), r.spp_done);
    let fixed = run(&sc, &f, false);
    for (a, b) in fixed.film.image().pixels.iter().zip(&r.film.image().pixels) {
        for c in 0..3 {
            assert!(
                (a[c] - b[c]).abs() <= 1e-5 * a[c].abs().max(1e-3),
                "{a:?} vs {b:?}"
            );
        }
    }
    // A budget too short for anything still completes the first pass.
    s.time_limit = Some(Duration::from_nanos(1));
    let r = run(&sc, &s, false);
    assert!(r.timed_out);
    assert_eq!(r.spp_done, 1);
    // With an upper bound that is reached first, the budget does not end it.
    s.spp = 4;
    s.time_limit = Some(Duration::from_secs(600));
    let r = run(&sc, &s, false);
    assert!(!r.timed_out);
    assert_eq!(r.spp_done, 4);
}

#[test]
fn a_cancelled_render_keeps_the_completed_passes() {
    let sc = plane_scene(8, 8);
    let s = RenderSettings::new(SamplerConfig::independent(0), 16);
    // Cancelled before the first pass: nothing completed, a black image and
    // no panic.
    let r = run(&sc, &s, true);
    assert!(r.cancelled);
    assert_eq!(r.spp_done, 0);
    assert_eq!(r.samples, 0);
    assert!(r.film.image().pixels.iter().all(|p| *p == [0.0; 3]));
}
