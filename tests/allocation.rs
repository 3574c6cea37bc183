//! Budget-driven allocation of camera samples (`--allocation variance`,
//! `caustica::render::allocate`): exact where the radiance is constant,
//! the same bits for 1 and 2 threads, the uniform phase the usual passes,
//! and no bias beyond the noise against a converged image.

mod common;

use common::*;
use glam::Vec3;

use caustica::film::{Image, RFilter};
use caustica::render::{Allocation, RenderSettings};
use caustica::sampling::SamplerConfig;
use caustica::scene::{Bsdf, Emitter, Scene};

/// Looking down at a diffuse floor lit by an area light outside the view
/// (direct lighting: noisy, more so in the penumbra), with a black emitting
/// square of radiance 3 filling part of the view: every camera sample that
/// hits the square is exactly 3 (its BSDF is black, so the direct term is 0).
fn test_scene() -> Scene {
    let (w, h) = (32, 24);
    let cam = camera(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y, 60.0, w, h);
    let mut sc = scene(
        vec![
            shape(square(0.0, 0.0, 0.0, 4.0, false), 0, None),
            shape(square(0.8, 0.0, 1.0, 0.9, false), 1, Some(0)),
            shape(square(-2.6, 0.0, 3.0, 0.4, true), 1, Some(1)),
        ],
        vec![
            Bsdf::diffuse(Vec3::new(0.7, 0.5, 0.3)),
            Bsdf::diffuse(Vec3::ZERO),
        ],
        vec![
            Emitter::Area {
                shape: 1,
                radiance: Vec3::splat(3.0),
                texture: None,
            },
            Emitter::Area {
                shape: 2,
                radiance: Vec3::splat(20.0),
                texture: None,
            },
        ],
        cam,
        w,
        h,
    );
    sc.integrator.kind = "direct".into();
    sc
}

fn settings(seed: u64, spp: u32, allocation: Allocation) -> RenderSettings {
    RenderSettings {
        allocation,
        ..RenderSettings::new(SamplerConfig::independent(seed), spp)
    }
}

fn bits(i: &Image) -> Vec<u32> {
    i.pixels.iter().flat_map(|p| p.map(f32::to_bits)).collect()
}

fn mean_red(i: &Image) -> f64 {
    i.pixels.iter().map(|p| p[0] as f64).sum::<f64>() / i.pixels.len() as f64
}

fn relmse(i: &Image, r: &Image) -> f64 {
    i.pixels
        .iter()
        .zip(&r.pixels)
        .map(|(a, b)| {
            (0..3)
                .map(|c| (a[c] as f64 - b[c] as f64).powi(2) / (b[c] as f64 * b[c] as f64 + 0.01))
                .sum::<f64>()
        })
        .sum::<f64>()
        / (3 * i.pixels.len()) as f64
}

#[test]
fn counts_follow_the_noise_and_constant_pixels_stay_exact() {
    let sc = test_scene();
    let r = render_settings(&sc, &settings(3, 64, Allocation::Variance));
    let rep = r.allocation.clone().expect("asked for");
    assert!(rep.used, "{}", rep.line());
    let counts = r.film.counts();
    let total: u64 = counts.iter().map(|&c| c as u64).sum();
    // The passes' nominal 64 spp, to the per-pixel rounding (half a sample
    // per pixel per allocated pass).
    let npix = counts.len() as f64;
    let mean = total as f64 / npix;
    assert!(
        (mean - 64.0).abs() <= 0.5 * rep.passes as f64,
        "mean {mean}"
    );
    let img = r.film.image();
    let (mut exact, mut noisy, mut noisy_counts, mut exact_counts) = (0, 0, 0u64, 0u64);
    let u = render_settings(&sc, &settings(3, 64, Allocation::Uniform))
        .film
        .image();
    for (k, (p, q)) in img.pixels.iter().zip(&u.pixels).enumerate() {
        if q.iter().all(|&v| v == 3.0) {
            // Every sample of this pixel saw the square: the mean of any
            // number of them is exactly 3 (the box filter's weight sum is
            // the count).
            assert_eq!(*p, [3.0; 3], "pixel {k} with {} samples", counts[k]);
            exact += 1;
            exact_counts += counts[k] as u64;
        } else if q[0] > 0.05 && q[0] != 3.0 {
            noisy += 1;
            noisy_counts += counts[k] as u64;
        }
    }
    assert!(exact > 50, "the square covers {exact} pixels");
    // The zero-variance pixels take less than the lit floor: the square's
    // inside sits at the uniform phase (16) plus the floor's share, its rim
    // reads the noisy floor around it (the score is the neighbours').
    let exact_mean = exact_counts as f64 / exact as f64;
    let noisy_mean = noisy_counts as f64 / noisy.max(1) as f64;
    assert!(
        exact_mean < 0.75 * noisy_mean,
        "constant pixels took {exact_mean} spp, the lit floor {noisy_mean}"
    );
    assert!(rep.max > 2 * rep.min, "{}", rep.line());
}

#[test]
fn same_bits_for_one_and_two_threads() {
    let sc = test_scene();
    let s = settings(5, 48, Allocation::Variance);
    let a = with_threads(1, || render_settings(&sc, &s));
    let b = with_threads(2, || render_settings(&sc, &s));
    assert!(a.allocation.as_ref().unwrap().used);
    assert_eq!(bits(&a.film.image()), bits(&b.film.image()));
    assert_eq!(a.film.counts(), b.film.counts());
    assert_eq!(a.stats, b.stats);
    assert_eq!(a.allocation, b.allocation);
}

#[test]
fn uniform_phase_and_other_filters_are_the_uniform_render() {
    let sc = test_scene();
    // Up to the uniform phase's 16 spp the passes are the usual ones
    // (1, 1, 2, 4, 8): the same bits as a uniform render.
    let a = render_settings(&sc, &settings(7, 16, Allocation::Variance));
    let b = render_settings(&sc, &settings(7, 16, Allocation::Uniform));
    assert!(!a.allocation.as_ref().unwrap().used);
    assert!(b.allocation.is_none());
    assert_eq!(bits(&a.film.image()), bits(&b.film.image()));
    // A filter wider than the box stays uniform (and says why).
    let mut g = test_scene();
    g.film.rfilter = RFilter::Gaussian { stddev: 0.5 };
    let a = render_settings(&g, &settings(7, 40, Allocation::Variance));
    let b = render_settings(&g, &settings(7, 40, Allocation::Uniform));
    let rep = a.allocation.as_ref().unwrap();
    assert!(!rep.used && rep.note.contains("gaussian"), "{}", rep.line());
    assert_eq!(bits(&a.film.image()), bits(&b.film.image()));
}

/// A self-driven integrator (`sppm`: one sample of every pixel per photon
/// pass) cannot allocate: asked to, it reports that it stayed uniform and
/// why, with its counts (main returned no report, as if not asked), and
/// renders the uniform image.
#[test]
fn self_driven_integrators_say_they_stay_uniform() {
    let mut sc = test_scene();
    sc.integrator.kind = "sppm".into();
    let a = render_settings(&sc, &settings(7, 4, Allocation::Variance));
    let b = render_settings(&sc, &settings(7, 4, Allocation::Uniform));
    let rep = a.allocation.as_ref().expect("asked for, so reported");
    assert!(
        !rep.used && rep.note.contains("own passes"),
        "{}",
        rep.line()
    );
    assert!(
        rep.line().starts_with("allocation: uniform"),
        "{}",
        rep.line()
    );
    assert_eq!((rep.min, rep.max, rep.mean), (4, 4, 4.0), "{}", rep.line());
    assert!(b.allocation.is_none());
    assert_eq!(bits(&a.film.image()), bits(&b.film.image()));
}

/// Against a converged uniform image (2048 spp): eight seeds of 64 spp,
/// allocated and uniform. The image mean of the allocated renders must
/// agree with the reference's within 5 standard errors, the standard error
/// measured from the spread of the seeds' means (the allocated ones' over
/// 8, the reference's as the uniform ones' over 32 = 2048 / 64). This
/// scene's direct lighting has no heavy tail, so a count decided from the
/// pixel's own samples passes here too (0.7054 against 0.7035, 2.9
/// standard errors, checked by swapping the rule): the bias test is
/// `tests/review14.rs`'s heavy-tailed integrand. And the allocation must
/// lower the relMSE against the reference at equal samples (the
/// constant square's pixels need none beyond the floor).
#[test]
fn unbiased_against_a_converged_image() {
    let sc = test_scene();
    let reference = render_settings(&sc, &settings(1000, 2048, Allocation::Uniform))
        .film
        .image();
    let (mut ma, mut mu, mut ea, mut eu) = (Vec::new(), Vec::new(), 0.0, 0.0);
    for seed in 0..8 {
        let a = render_settings(&sc, &settings(seed, 64, Allocation::Variance))
            .film
            .image();
        let u = render_settings(&sc, &settings(seed, 64, Allocation::Uniform))
            .film
            .image();
        ma.push(mean_red(&a));
        mu.push(mean_red(&u));
        ea += relmse(&a, &reference) / 8.0;
        eu += relmse(&u, &reference) / 8.0;
    }
    let stats = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64;
        (m, var)
    };
    let (m_a, var_a) = stats(&ma);
    let (_, var_u) = stats(&mu);
    let se = (var_a / 8.0 + var_u / 32.0).sqrt();
    let m_r = mean_red(&reference);
    assert!(
        (m_a - m_r).abs() < 5.0 * se,
        "allocated mean {m_a}, reference {m_r}, standard error {se}"
    );
    eprintln!("allocated mean {m_a}, reference {m_r}, standard error {se}; relMSE {ea} against uniform {eu}");
    assert!(ea < eu, "relMSE allocated {ea} against uniform {eu}");
}
