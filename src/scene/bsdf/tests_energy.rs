//! Consistency, energy, reciprocity and side tests of the BSDFs in
//! [`super::tests`]' fixtures: `weight == eval / pdf`, white furnace,
//! reciprocity, one-sidedness, `twosided`, dielectric limits, flags and
//! albedos.

use std::f64::consts::PI;

use glam::{Vec2, Vec3};

use super::tests::*;
use super::*;
use crate::sampling::Sampler;
use crate::scene::texture::Texture;

// ---------------------------------------------------------------------------
// Consistency, energy, reciprocity
// ---------------------------------------------------------------------------

/// Every BSDF configuration used below, with a name.
fn all_bsdfs() -> Vec<(&'static str, Bsdf)> {
    vec![
        ("diffuse", Bsdf::diffuse(Vec3::new(0.8, 0.4, 0.2))),
        ("mirror", Bsdf::Conductor(Conductor::mirror())),
        (
            "conductor",
            Bsdf::Conductor(Conductor {
                eta: Vec3::new(0.2, 0.42, 1.37),
                k: Vec3::new(3.6, 2.3, 1.8),
                specular_reflectance: Texture::Constant(Vec3::ONE),
            }),
        ),
        ("ggx 1e-4", rough(MicrofacetType::Ggx, 1e-4, 1e-4, true)),
        ("ggx 0.05", rough(MicrofacetType::Ggx, 0.05, 0.05, true)),
        ("ggx 1", rough(MicrofacetType::Ggx, 1.0, 1.0, true)),
        ("ggx aniso", rough(MicrofacetType::Ggx, 0.02, 0.6, true)),
        ("ggx all", rough(MicrofacetType::Ggx, 0.4, 0.4, false)),
        (
            "beckmann 1e-4",
            rough(MicrofacetType::Beckmann, 1e-4, 1e-4, true),
        ),
        (
            "beckmann 0.3",
            rough(MicrofacetType::Beckmann, 0.3, 0.3, true),
        ),
        (
            "beckmann 1",
            rough(MicrofacetType::Beckmann, 1.0, 1.0, true),
        ),
        (
            "beckmann all",
            rough(MicrofacetType::Beckmann, 0.5, 0.5, false),
        ),
        ("gold ggx", gold_like(MicrofacetType::Ggx, 0.2)),
        ("glass", Bsdf::Dielectric(Dielectric::new(1.5))),
        ("glass 1", Bsdf::Dielectric(Dielectric::new(1.0))),
        ("glass 10", Bsdf::Dielectric(Dielectric::new(10.0))),
        ("glass inv", Bsdf::Dielectric(Dielectric::new(1.0 / 1.33))),
        ("plastic", plastic(0.5, 1.49, false)),
        ("plastic nl", plastic(0.9, 1.9, true)),
        (
            "twosided diffuse",
            twosided(Bsdf::diffuse(Vec3::splat(0.5))),
        ),
        (
            "twosided front/back",
            Bsdf::TwoSided(TwoSided {
                front: Box::new(Bsdf::diffuse(Vec3::splat(0.5))),
                back: Some(Box::new(plastic(0.3, 1.5, false))),
            }),
        ),
    ]
}

#[test]
fn samples_agree_with_eval_and_pdf() {
    for (name, b) in all_bsdfs() {
        for (k, th) in [0.0f32, 20.0, 50.0, 75.0, 89.0, 120.0, 175.0]
            .iter()
            .enumerate()
        {
            let it = interaction(dir(*th, 0.7));
            let mut some = 0;
            for i in 0..3000 {
                let mut s = Sampler::new(200 + k as u64, i, 0);
                let (ul, u) = (s.next_1d(), s.next_2d());
                if let Some(bs) = checked_sample(name, &b, &it, ul, u) {
                    some += 1;
                    if bs.delta && !has_smooth(&b) {
                        assert_eq!(eval(&b, &it, bs.wi), Vec3::ZERO, "{name}");
                        assert_eq!(pdf(&b, &it, bs.wi), 0.0, "{name}");
                    }
                    let refl = bs.wi.dot(it.point.n) * it.wo.dot(it.point.n) > 0.0;
                    assert_eq!(
                        refl,
                        !bs.lobe.is_transmission(),
                        "{name}: lobe {:?}",
                        bs.lobe
                    );
                    if !bs.lobe.is_transmission() {
                        assert_eq!(bs.eta, 1.0, "{name}");
                    }
                }
            }
            let front = *th < 90.0;
            let one_sided = !matches!(b, Bsdf::Dielectric(_) | Bsdf::TwoSided(_));
            if one_sided && !front {
                assert_eq!(some, 0, "{name} at {th}: samples from the back");
            } else if *th < 89.0 || !one_sided {
                assert!(some > 0, "{name} at {th}: no samples");
            }
        }
    }
}

#[test]
fn values_stay_finite_over_roughness_range() {
    for kind in [MicrofacetType::Ggx, MicrofacetType::Beckmann] {
        for alpha in [0.0f32, 1e-5, 1e-4, 1e-3, 0.01, 0.1, 0.5, 1.0] {
            let b = gold_like(kind, alpha);
            for th in [0.0f32, 30.0, 60.0, 85.0, 89.9] {
                let it = interaction(dir(th, 0.1));
                for i in 0..500 {
                    let mut s = Sampler::new(7, i, th as u64);
                    let (ul, u) = (s.next_1d(), s.next_2d());
                    let wi = it
                        .shading
                        .to_world(crate::sampling::warp::square_to_uniform_sphere(u));
                    let f = eval(&b, &it, wi);
                    let p = pdf(&b, &it, wi);
                    assert!(
                        f.is_finite() && f.min_element() >= 0.0,
                        "{kind:?} {alpha}: {f}"
                    );
                    assert!(p.is_finite() && p >= 0.0, "{kind:?} {alpha}: {p}");
                    if let Some(bs) = checked_sample("rough", &b, &it, ul, u) {
                        assert!(
                            bs.weight.max_element() <= 1.0 + 1e-3,
                            "{kind:?} {alpha}: {}",
                            bs.weight
                        );
                    }
                }
            }
        }
    }
    // alpha -> 0 tends to the mirror: samples at reflect(wo), weight F.
    let it = interaction(dir(40.0, 0.3));
    let b = gold_like(MicrofacetType::Ggx, 1e-4);
    let mirror = Bsdf::Conductor(Conductor {
        eta: Vec3::new(0.2, 0.42, 1.37),
        k: Vec3::new(3.6, 2.3, 1.8),
        specular_reflectance: Texture::Constant(Vec3::ONE),
    });
    let m = sample(&mirror, &it, 0.5, Vec2::splat(0.5)).unwrap();
    for i in 0..100 {
        let mut s = Sampler::new(8, i, 0);
        let bs = sample(&b, &it, s.next_1d(), s.next_2d()).unwrap();
        assert!(bs.wi.dot(m.wi) > 0.9999, "{} vs {}", bs.wi, m.wi);
        assert!(
            vec_rel_close(bs.weight, m.weight, 2e-3),
            "{} vs {}",
            bs.weight,
            m.weight
        );
    }
}

/// `∫ eval dwi` over the sphere, by jittered stratified sampling of
/// (cos theta, phi) with `n x n` strata: the white-furnace albedo.
pub(super) fn furnace_uniform(b: &Bsdf, it: &Interaction, n: u64) -> f64 {
    let mut s = 0.0f64;
    for i in 0..n {
        for j in 0..n {
            let mut r = Sampler::new(99, i * n + j, 0);
            let c = -1.0 + 2.0 * (i as f64 + r.next_1d() as f64) / n as f64;
            let phi = 2.0 * PI * (j as f64 + r.next_1d() as f64) / n as f64;
            let st = (1.0 - c * c).max(0.0).sqrt();
            let l = Vec3::new((st * phi.cos()) as f32, (st * phi.sin()) as f32, c as f32);
            s += eval(b, it, it.shading.to_world(l)).x as f64;
        }
    }
    s * 4.0 * PI / (n * n) as f64
}

/// `E[weight]` over `sample` (delta lobes included), first channel, with the
/// standard error.
pub(super) fn furnace_sampled(b: &Bsdf, it: &Interaction, n: u64, undo_eta: bool) -> (f64, f64) {
    let (mut s, mut s2) = (0.0f64, 0.0f64);
    for i in 0..n {
        let mut r = Sampler::new(123, i, 0);
        if let Some(bs) = sample(b, it, r.next_1d(), r.next_2d()) {
            let mut w = bs.weight.x as f64;
            if undo_eta && bs.lobe.is_transmission() {
                w *= (bs.eta as f64).powi(2);
            }
            s += w;
            s2 += w * w;
        }
    }
    let m = s / n as f64;
    (m, ((s2 / n as f64 - m * m).max(0.0) / n as f64).sqrt())
}

#[test]
fn white_furnace() {
    // Diffuse with reflectance 1: exactly 1 (stratified error ~1e-4 here).
    let b = Bsdf::diffuse(Vec3::ONE);
    for th in [0.0f32, 60.0, 85.0] {
        let it = interaction(dir(th, 0.2));
        let u = furnace_uniform(&b, &it, 256);
        assert!((u - 1.0).abs() < 2e-3, "diffuse {th}: {u}");
        let (m, _) = furnace_sampled(&b, &it, 20_000, false);
        assert!((m - 1.0).abs() < 1e-5, "diffuse {th}: {m}");
    }
    // Ideal mirror: every sample carries exactly 1.
    let b = Bsdf::Conductor(Conductor::mirror());
    for th in [0.0f32, 45.0, 89.0] {
        let (m, _) = furnace_sampled(&b, &interaction(dir(th, 0.2)), 1000, false);
        assert_eq!(m, 1.0, "mirror {th}");
    }
    // White dielectric: R + T = 1 once the radiance scaling is divided out;
    // the reflection frequency is F (binomial, 5 sigma).
    for eta in [1.0f32, 1.5, 1.0 / 1.5, 10.0] {
        let b = Bsdf::Dielectric(Dielectric::new(eta));
        for th in [0.0f32, 30.0, 60.0, 89.0, 120.0, 150.0, 179.0] {
            let it = interaction(dir(th, 0.2));
            let n = 20_000u64;
            let (m, _) = furnace_sampled(&b, &it, n, true);
            assert!((m - 1.0).abs() < 1e-5, "glass {eta} {th}: {m}");
            let f = fresnel::dielectric(dir(th, 0.2).z, eta).0 as f64;
            let refl = (0..n)
                .filter(|&i| {
                    let mut r = Sampler::new(123, i, 0);
                    sample(&b, &it, r.next_1d(), r.next_2d())
                        .is_some_and(|s| s.lobe == Lobe::SpecularReflection)
                })
                .count() as f64
                / n as f64;
            let sigma = (f * (1.0 - f) / n as f64).sqrt();
            assert!(
                (refl - f).abs() <= 5.0 * sigma + 1e-9,
                "glass {eta} {th}: {refl} vs F {f}"
            );
        }
    }
    // GGX and Beckmann mirrors: below 1 always; within 1.5% of 1 at alpha
    // 0.05 (single-scattering loss is tiny when smooth); at alpha 1 the known
    // loss of the single-scattering model (Heitz et al. 2016): at normal
    // incidence GGX with alpha 1 has D = 1/pi, so the visible normals are
    // cosine-distributed, half of them reflect below the horizon, and the
    // rest carry G1(wi) = 2 cos_i / (1 + cos_i): the albedo is exactly
    // ∫_0^1/2 (1 - 2u)/(1 - u) du = 1 - ln 2 = 0.3069.
    for kind in [MicrofacetType::Ggx, MicrofacetType::Beckmann] {
        for th in [0.0f32, 45.0, 70.0] {
            let it = interaction(dir(th, 0.9));
            let smooth = rough(kind, 0.05, 0.05, true);
            let (m, se) = furnace_sampled(&smooth, &it, 40_000, false);
            assert!(
                m <= 1.0 + 5.0 * se && m > 0.985,
                "{kind:?} 0.05 {th}: {m} ± {se}"
            );
            let r1 = rough(kind, 1.0, 1.0, true);
            let (m1, se1) = furnace_sampled(&r1, &it, 40_000, false);
            let u1 = furnace_uniform(&r1, &it, 200);
            assert!(m1 < 0.9 && m1 > 0.2, "{kind:?} 1.0 {th}: {m1}");
            if kind == MicrofacetType::Ggx && th == 0.0 {
                let exact = 1.0 - 2f64.ln();
                assert!(
                    (m1 - exact).abs() < 5.0 * se1,
                    "GGX alpha 1 normal: {m1} vs {exact}"
                );
            }
            // The uniform and the importance-sampled estimates agree
            // (5 sigma plus the stratification error, ~3e-3).
            assert!(
                (m1 - u1).abs() < 5.0 * se1 + 5e-3,
                "{kind:?} 1.0 {th}: {m1} vs {u1}"
            );
            let r3 = rough(kind, 0.3, 0.3, false);
            let (m3, se3) = furnace_sampled(&r3, &it, 40_000, false);
            let u3 = furnace_uniform(&r3, &it, 256);
            assert!(m3 <= 1.0 + 5.0 * se3, "{kind:?} 0.3 {th}: {m3}");
            assert!(
                (m3 - u3).abs() < 5.0 * se3 + 5e-3,
                "{kind:?} 0.3 {th}: {m3} vs {u3}"
            );
        }
    }
    // Plastic: at most 1, and equal to the closed-form albedo() (5 sigma).
    for b in [
        plastic(1.0, 1.49, false),
        plastic(1.0, 1.9, true),
        plastic(0.4, 1.3, false),
    ] {
        for th in [0.0f32, 50.0, 80.0] {
            let it = interaction(dir(th, 0.4));
            let (m, se) = furnace_sampled(&b, &it, 40_000, false);
            let a = albedo(&b, &it).x as f64;
            assert!(m <= 1.0 + 5.0 * se, "plastic {th}: {m}");
            // The F_dr fits are good to ~0.2%: allow that on top of 5 sigma.
            assert!(
                (m - a).abs() < 5.0 * se + 3e-3,
                "plastic {th}: sampled {m} vs albedo {a}"
            );
            // The diffuse part by uniform integration of eval agrees too:
            // albedo = R_s F_o (the coat, R_s = 1 here) + ∫ eval.
            let u = furnace_uniform(&b, &it, 200);
            let Bsdf::Plastic(pl) = &b else {
                unreachable!()
            };
            let coat = fresnel::dielectric(dir(th, 0.4).z, pl.eta).0 as f64;
            assert!(
                (u + coat - a).abs() < 5e-3,
                "plastic {th}: {u} + {coat} vs {a}"
            );
        }
    }
}

#[test]
fn reciprocity() {
    let cases = [
        ("diffuse", Bsdf::diffuse(Vec3::new(0.8, 0.4, 0.2))),
        ("ggx", rough(MicrofacetType::Ggx, 0.3, 0.3, true)),
        ("ggx aniso", rough(MicrofacetType::Ggx, 0.1, 0.7, true)),
        ("beckmann", rough(MicrofacetType::Beckmann, 0.4, 0.2, false)),
        ("gold", gold_like(MicrofacetType::Ggx, 0.5)),
        ("plastic", plastic(0.7, 1.6, false)),
        ("plastic nl", plastic(0.7, 1.6, true)),
    ];
    for (name, b) in &cases {
        let mut checked = 0;
        for i in 0..2000 {
            let mut s = Sampler::new(5, i, 0);
            let a = crate::sampling::warp::square_to_cosine_hemisphere(s.next_2d());
            let c = crate::sampling::warp::square_to_cosine_hemisphere(s.next_2d());
            if a.z < 1e-3 || c.z < 1e-3 {
                continue;
            }
            let it_a = interaction(a);
            let it_c = interaction(c);
            let wa = it_a.wo;
            let wc = it_c.wo;
            // f(a -> c) / cos_c and f(c -> a) / cos_a.
            let f_ac = eval(b, &it_a, wc) / c.z;
            let f_ca = eval(b, &it_c, wa) / a.z;
            assert!(
                vec_rel_close(f_ac, f_ca, 2e-4),
                "{name}: {f_ac} vs {f_ca} for {a} {c}"
            );
            checked += 1;
        }
        assert!(checked > 1500);
    }
}

// ---------------------------------------------------------------------------
// Sides
// ---------------------------------------------------------------------------

#[test]
fn one_sided_from_the_back() {
    let one_sided = [
        Bsdf::diffuse(Vec3::splat(0.5)),
        Bsdf::Conductor(Conductor::mirror()),
        rough(MicrofacetType::Ggx, 0.3, 0.3, true),
        plastic(0.5, 1.5, false),
    ];
    for b in &one_sided {
        for th in [95.0f32, 135.0, 180.0] {
            let it = interaction(dir(th, 0.3));
            for i in 0..200 {
                let mut s = Sampler::new(3, i, 0);
                let (ul, u) = (s.next_1d(), s.next_2d());
                let w = crate::sampling::warp::square_to_uniform_sphere(s.next_2d());
                let wi = it.shading.to_world(w);
                assert_eq!(eval(b, &it, wi), Vec3::ZERO, "{b:?}");
                assert_eq!(pdf(b, &it, wi), 0.0, "{b:?}");
                assert!(sample(b, &it, ul, u).is_none(), "{b:?}");
            }
            assert_eq!(albedo(b, &it), Vec3::ZERO);
        }
        // Shading front but geometric back (a bent interpolated normal).
        // Until parity18 this was black too; now, as in Mitsuba 3, the
        // sides are the shading frame's alone (module documentation,
        // "Sides"): the values are those with the geometric normal along
        // the shading one, exactly. The particle tracers' entry points
        // keep the old geometric test: black.
        let mut it = interaction(dir(30.0, 0.0));
        it.point.n = (it.shading.n - 2.0 * it.wo).normalize();
        assert!(it.wo.dot(it.point.n) < 0.0 && it.wo.dot(it.shading.n) > 0.0);
        let mut flat = it;
        flat.point.n = flat.shading.n;
        let wi = it.shading.to_world(dir(10.0, 2.0));
        let u = Vec2::new(0.4, 0.6);
        assert_eq!(eval(b, &it, wi), eval(b, &flat, wi));
        assert_eq!(pdf(b, &it, wi), pdf(b, &flat, wi));
        assert!(!has_smooth(b) || eval(b, &it, wi).max_element() > 0.0);
        assert_eq!(sample(b, &it, 0.3, u), sample(b, &flat, 0.3, u));
        assert!(sample(b, &it, 0.3, u).is_some());
        assert_eq!(eval_geometric(b, &it, wi), Vec3::ZERO);
        assert!(sample_geometric(b, &it, 0.3, u).is_none());
        assert_eq!(sample_geometric(b, &flat, 0.3, u), sample(b, &flat, 0.3, u));
        // And a direction below the geometric surface (wi on the shading
        // front but the geometric back): kept (the ray then enters the
        // object, as Mitsuba's does), refused by the geometric entry points.
        let mut it = interaction(dir(0.0, 0.0));
        it.point.n = (it.shading.n + 0.9 * it.shading.s).normalize();
        let mut flat = it;
        flat.point.n = flat.shading.n;
        let wi = it.shading.to_world(dir(80.0, std::f32::consts::PI));
        assert!(wi.dot(it.point.n) < 0.0 && it.wo.dot(it.point.n) > 0.0);
        assert_eq!(eval(b, &it, wi), eval(b, &flat, wi));
        assert_eq!(pdf(b, &it, wi), pdf(b, &flat, wi));
        assert!(!has_smooth(b) || pdf(b, &it, wi) > 0.0);
        assert_eq!(eval_geometric(b, &it, wi), Vec3::ZERO);
        assert_eq!(pdf_g::<true>(b, &it, wi), 0.0);
    }
}

#[test]
fn twosided_mirrors_the_front() {
    let inner = [
        Bsdf::diffuse(Vec3::new(0.6, 0.3, 0.1)),
        rough(MicrofacetType::Ggx, 0.2, 0.5, true),
        plastic(0.5, 1.5, false),
        Bsdf::Conductor(Conductor::mirror()),
    ];
    for b in inner {
        let ts = twosided(b.clone());
        // Not exactly at normal incidence: there the GGX sampler's basis is
        // set by rounding noise (any basis gives the same distribution, but
        // not the same sample on both sides).
        for th in [5.0f32, 40.0, 80.0] {
            let wo = dir(th, 0.8);
            let front = interaction(wo);
            let back = interaction(Vec3::new(wo.x, wo.y, -wo.z));
            // The same values with directions mirrored through the tangent plane.
            for i in 0..100 {
                let mut s = Sampler::new(17, i, 0);
                let w = crate::sampling::warp::square_to_cosine_hemisphere(s.next_2d());
                let wf = front.shading.to_world(w);
                let wb = back.shading.to_world(Vec3::new(w.x, w.y, -w.z));
                assert!(vec_rel_close(
                    eval(&ts, &front, wf),
                    eval(&b, &front, wf),
                    1e-6
                ));
                assert!(vec_rel_close(
                    eval(&ts, &back, wb),
                    eval(&b, &front, wf),
                    1e-4
                ));
                assert!(rel_close(pdf(&ts, &back, wb), pdf(&b, &front, wf), 1e-4));
                let (ul, u) = (s.next_1d(), s.next_2d());
                let sf = sample(&b, &front, ul, u);
                let sb = sample(&ts, &back, ul, u);
                assert_eq!(sf.is_some(), sb.is_some());
                if let (Some(sf), Some(sb)) = (sf, sb) {
                    let lf = front.shading.to_local(sf.wi);
                    let lb = back.shading.to_local(sb.wi);
                    assert!(
                        lf.abs_diff_eq(Vec3::new(lb.x, lb.y, -lb.z), 1e-4),
                        "{b:?} at {th}: {lf} vs {lb}"
                    );
                    assert!(vec_rel_close(sf.weight, sb.weight, 1e-4), "{b:?} at {th}");
                }
            }
            assert!(vec_rel_close(albedo(&ts, &back), albedo(&b, &front), 1e-5));
            // The one-sided original is black from the back.
            assert_eq!(albedo(&b, &back), Vec3::ZERO);
        }
    }
    // Two nested: front and back differ.
    let ts = Bsdf::TwoSided(TwoSided {
        front: Box::new(Bsdf::diffuse(Vec3::splat(0.2))),
        back: Some(Box::new(Bsdf::diffuse(Vec3::splat(0.8)))),
    });
    assert!(albedo(&ts, &interaction(dir(30.0, 0.0))).abs_diff_eq(Vec3::splat(0.2), 1e-6));
    assert!(albedo(&ts, &interaction(dir(150.0, 0.0))).abs_diff_eq(Vec3::splat(0.8), 1e-6));
    assert!(has_smooth(&ts) && !has_delta(&ts));
}

#[test]
fn dielectric_behaviour() {
    // IOR 1: invisible, every path goes straight through with weight 1.
    let b = Bsdf::Dielectric(Dielectric::new(1.0));
    for th in [0.0f32, 45.0, 89.0, 135.0] {
        let it = interaction(dir(th, 0.3));
        for u in [0.0f32, 0.5, 0.999] {
            let s = sample(&b, &it, u, Vec2::ZERO).unwrap();
            assert_eq!(s.lobe, Lobe::SpecularTransmission);
            assert!(s.wi.abs_diff_eq(-it.wo, 1e-5), "{} vs {}", s.wi, -it.wo);
            assert!(s.weight.abs_diff_eq(Vec3::ONE, 1e-6) && s.pdf == 1.0 && s.eta == 1.0);
        }
    }
    // Entering glass of 1.5: the reflection probability is F; refraction
    // carries 1/eta^2 and reports eta = 1.5; leaving, eta = 1/1.5.
    let b = Bsdf::Dielectric(Dielectric::new(1.5));
    let it = interaction(dir(0.0, 0.0));
    let r = sample(&b, &it, 0.01, Vec2::ZERO).unwrap();
    assert_eq!(r.lobe, Lobe::SpecularReflection);
    assert!((r.pdf - 0.04).abs() < 1e-6 && r.weight.abs_diff_eq(Vec3::ONE, 1e-6));
    let t = sample(&b, &it, 0.5, Vec2::ZERO).unwrap();
    assert_eq!(t.lobe, Lobe::SpecularTransmission);
    assert!((t.pdf - 0.96).abs() < 1e-6 && (t.eta - 1.5).abs() < 1e-6);
    assert!(t.weight.abs_diff_eq(Vec3::splat(1.0 / 2.25), 1e-6));
    let it_in = interaction(dir(180.0, 0.0));
    let t = sample(&b, &it_in, 0.5, Vec2::ZERO).unwrap();
    assert!((t.eta - 1.0 / 1.5).abs() < 1e-6 && t.weight.abs_diff_eq(Vec3::splat(2.25), 1e-5));
    // Snell's law in world space: sin_t = sin_i / 1.5.
    let it = interaction(dir(50.0, 0.7));
    let t = sample(&b, &it, 0.99, Vec2::ZERO).unwrap();
    let lt = it.shading.to_local(t.wi);
    let sin_t = (1.0 - lt.z * lt.z).sqrt();
    assert!((sin_t - 50f32.to_radians().sin() / 1.5).abs() < 1e-5 && lt.z < 0.0);
    // Total internal reflection from inside beyond the critical angle.
    let crit = (1.0f32 / 1.5).asin().to_degrees();
    for th in [crit + 1.0, 70.0, 89.0] {
        let it = interaction(dir(180.0 - th, 0.2));
        for u in [0.0f32, 0.5, 0.999] {
            let s = sample(&b, &it, u, Vec2::ZERO).unwrap();
            assert_eq!(s.lobe, Lobe::SpecularReflection, "theta {th}");
            assert_eq!(s.pdf, 1.0);
        }
    }
    // IOR 10 at normal incidence: F = (9/11)^2.
    let b = Bsdf::Dielectric(Dielectric::new(10.0));
    let it = interaction(dir(0.0, 0.0));
    let r = sample(&b, &it, 0.0, Vec2::ZERO).unwrap();
    assert!((r.pdf - (9.0f32 / 11.0).powi(2)).abs() < 1e-5);
    assert!(has_delta(&b) && !has_smooth(&b));
    // Albedo without radiance scaling: F R + (1 - F) T.
    let b = Bsdf::Dielectric(Dielectric {
        eta: 1.5,
        specular_reflectance: Texture::Constant(Vec3::splat(0.5)),
        specular_transmittance: Texture::Constant(Vec3::splat(0.25)),
    });
    let a = albedo(&b, &interaction(dir(0.0, 0.0)));
    assert!(a.abs_diff_eq(Vec3::splat(0.04 * 0.5 + 0.96 * 0.25), 1e-6));
}

#[test]
fn flags_and_albedos() {
    let d = Bsdf::diffuse(Vec3::new(0.1, 0.2, 0.3));
    assert!(!has_delta(&d) && has_smooth(&d));
    let it = interaction(dir(30.0, 0.0));
    assert_eq!(albedo(&d, &it), Vec3::new(0.1, 0.2, 0.3));
    let m = Bsdf::Conductor(Conductor::mirror());
    assert!(has_delta(&m) && !has_smooth(&m));
    assert_eq!(albedo(&m, &it), Vec3::ONE);
    assert_eq!(
        eval(
            &m,
            &it,
            it.shading.to_world(fresnel::reflect(dir(30.0, 0.0)))
        ),
        Vec3::ZERO
    );
    let r = rough(MicrofacetType::Ggx, 0.2, 0.2, true);
    assert!(!has_delta(&r) && has_smooth(&r));
    let p = plastic(0.5, 1.5, false);
    assert!(has_delta(&p) && has_smooth(&p));
    // Plastic's coat is sampled with the probability of Mitsuba's formula.
    if let Bsdf::Plastic(pl) = &p {
        let mean_d = (0.5 + 0.3 + 0.15) / 3.0;
        assert!((pl.specular_sampling_weight - 1.0 / (1.0 + mean_d)).abs() < 1e-6);
        let f = fresnel::dielectric(1.0, 1.5).0;
        let w = pl.specular_sampling_weight;
        let ps = f * w / (f * w + (1.0 - f) * (1.0 - w));
        let it0 = interaction(dir(0.0, 0.0));
        let s = sample(&p, &it0, ps * 0.99, Vec2::splat(0.5)).unwrap();
        assert!(s.delta && rel_close(s.pdf, ps, 1e-5));
        assert!(vec_rel_close(s.weight, Vec3::splat(f / ps), 1e-5));
        let s = sample(&p, &it0, ps * 1.01, Vec2::splat(0.5)).unwrap();
        assert!(!s.delta && s.lobe == Lobe::DiffuseReflection);
    }
}
