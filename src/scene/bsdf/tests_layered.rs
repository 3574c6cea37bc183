//! Tests of `roughdielectric`, `thindielectric`, `roughplastic`, `null`,
//! `mask` and `blendbsdf`, with the fixtures and the chi-square test of
//! [`super::tests`] (its module documentation describes them). The
//! chi-square runs here form their own suite of [`CHI2_RUNS`] tests for the
//! Sidak correction.

use glam::{Vec2, Vec3};

use super::tests::{
    checked_sample, chi2_sidak, dir, interaction, plastic, rel_close, vec_rel_close,
};
use super::tests_energy::{furnace_sampled, furnace_uniform};
use super::tests_xml::{load, only_bsdf};
use super::*;
use crate::sampling::{warp, Sampler};
use crate::scene::texture::Texture;

const CHI2_RUNS: usize = 31;
const N: u64 = 100_000;

fn glass(kind: MicrofacetType, alpha: f32, eta: f32, visible: bool) -> Bsdf {
    Bsdf::RoughDielectric(RoughDielectric {
        distribution: Microfacet::new(kind, alpha, alpha, visible),
        alpha_texture: None,
        eta,
        specular_reflectance: Texture::Constant(Vec3::ONE),
        specular_transmittance: Texture::Constant(Vec3::ONE),
    })
}

fn rplastic(kind: MicrofacetType, alpha: f32, rho: f32, eta: f32, nonlinear: bool) -> Bsdf {
    rplastic_v(kind, alpha, rho, eta, nonlinear, true)
}

fn rplastic_v(
    kind: MicrofacetType,
    alpha: f32,
    rho: f32,
    eta: f32,
    nonlinear: bool,
    visible: bool,
) -> Bsdf {
    Bsdf::RoughPlastic(RoughPlastic::new(
        kind,
        alpha,
        visible,
        Texture::Constant(Vec3::new(rho, rho * 0.7, rho * 0.4)),
        Texture::Constant(Vec3::ONE),
        eta,
        nonlinear,
    ))
}

fn blend(w: f32, a: Bsdf, b: Bsdf) -> Bsdf {
    Bsdf::Blend(BlendBsdf {
        weight: Texture::Constant(Vec3::splat(w)),
        a: Box::new(a),
        b: Box::new(b),
    })
}

fn rough_metal(alpha: f32) -> Bsdf {
    Bsdf::RoughConductor(RoughConductor {
        distribution: Microfacet::new(MicrofacetType::Ggx, alpha, alpha, true),
        alpha_texture: None,
        eta: Vec3::new(0.2, 0.42, 1.37),
        k: Vec3::new(3.6, 2.3, 1.8),
        specular_reflectance: Texture::Constant(Vec3::ONE),
    })
}

fn run(name: &str, b: &Bsdf, angles: &[f32], seed: u64) -> usize {
    for (k, th) in angles.iter().enumerate() {
        chi2_sidak(
            &format!("{name} wo {th}"),
            b,
            &interaction(dir(*th, 0.6)),
            N,
            seed * 16 + k as u64,
            CHI2_RUNS,
        );
    }
    angles.len()
}

// ---------------------------------------------------------------------------
// Chi-square
// ---------------------------------------------------------------------------

#[test]
fn chi2_roughdielectric() {
    use MicrofacetType::*;
    let mut runs = 0;
    runs += run(
        "glass ggx 0.1",
        &glass(Ggx, 0.1, 1.5, true),
        &[0.0, 45.0, 80.0, 150.0],
        1,
    );
    runs += run(
        "glass ggx 0.5",
        &glass(Ggx, 0.5, 1.5, true),
        &[0.0, 45.0, 80.0, 150.0],
        2,
    );
    runs += run(
        "glass beckmann 0.3",
        &glass(Beckmann, 0.3, 1.5, true),
        &[10.0, 60.0, 85.0, 130.0],
        3,
    );
    runs += run(
        "glass ggx all normals",
        // Not at 45-50 degrees: there the edge of the transmission lobe's
        // support (wo . m = 0 for wi = -n, at cos theta_o = 1/eta) passes
        // through the pole, a sliver the bin cubature cannot resolve.
        &glass(Ggx, 0.3, 1.5, false),
        &[5.0, 30.0, 120.0],
        4,
    );
    runs += run(
        "glass inverted",
        &glass(Ggx, 0.2, 1.0 / 1.33, true),
        &[30.0, 100.0],
        5,
    );
    assert_eq!(runs, 17);
}

#[test]
fn chi2_roughplastic() {
    use MicrofacetType::*;
    let mut runs = 0;
    runs += run(
        "roughplastic ggx 0.1",
        &rplastic(Ggx, 0.1, 0.5, 1.49, false),
        &[0.0, 60.0, 85.0],
        6,
    );
    runs += run(
        "roughplastic beckmann 0.3 nl",
        &rplastic(Beckmann, 0.3, 0.9, 1.9, true),
        &[0.0, 60.0, 85.0],
        7,
    );
    runs += run(
        "roughplastic ggx 0.5 all normals",
        &rplastic_v(Ggx, 0.5, 0.3, 1.5, false, false),
        &[0.0, 60.0, 85.0],
        8,
    );
    assert_eq!(runs, 9);
}

#[test]
fn chi2_blend_and_mask() {
    let mut runs = 0;
    runs += run(
        "blend diffuse/metal",
        &blend(0.3, Bsdf::diffuse(Vec3::splat(0.7)), rough_metal(0.2)),
        &[20.0, 70.0],
        9,
    );
    // A delta component (plastic's coat) and a transmitting one.
    runs += run(
        "blend plastic/glass",
        &blend(
            0.5,
            plastic(0.5, 1.5, false),
            glass(MicrofacetType::Ggx, 0.3, 1.5, true),
        ),
        &[30.0, 140.0],
        10,
    );
    let m = Bsdf::Mask(Mask {
        opacity: Texture::Constant(Vec3::splat(0.3)),
        nested: Box::new(rplastic(MicrofacetType::Ggx, 0.2, 0.5, 1.5, false)),
    });
    runs += run("mask roughplastic", &m, &[40.0], 11);
    assert_eq!(runs, 5);
    // 17 + 9 + 5 runs in this file.
    const _: () = assert!(CHI2_RUNS == 17 + 9 + 5);
}

// ---------------------------------------------------------------------------
// Consistency
// ---------------------------------------------------------------------------

fn new_bsdfs() -> Vec<(&'static str, Bsdf)> {
    use MicrofacetType::*;
    vec![
        ("glass ggx 1e-4", glass(Ggx, 1e-4, 1.5, true)),
        ("glass ggx 0.05", glass(Ggx, 0.05, 1.5, true)),
        ("glass ggx 1", glass(Ggx, 1.0, 1.5, true)),
        ("glass beckmann 0.3", glass(Beckmann, 0.3, 1.33, true)),
        ("glass all", glass(Beckmann, 0.4, 1.5, false)),
        ("glass inv", glass(Ggx, 0.3, 1.0 / 1.5, true)),
        ("glass aniso", {
            let mut g = glass(Ggx, 0.1, 1.5, true);
            if let Bsdf::RoughDielectric(r) = &mut g {
                r.distribution = Microfacet::new(Ggx, 0.05, 0.5, true);
            }
            g
        }),
        ("thin", Bsdf::ThinDielectric(ThinDielectric::new(1.5))),
        ("roughplastic", rplastic(Ggx, 0.2, 0.5, 1.49, false)),
        ("roughplastic nl", rplastic(Beckmann, 0.05, 0.9, 1.9, true)),
        ("roughplastic 1e-4", rplastic(Ggx, 1e-4, 0.5, 1.49, false)),
        (
            "blend",
            blend(0.4, Bsdf::diffuse(Vec3::splat(0.5)), rough_metal(0.3)),
        ),
        (
            "blend glass",
            blend(
                0.7,
                Bsdf::Dielectric(Dielectric::new(1.5)),
                glass(Ggx, 0.2, 1.5, true),
            ),
        ),
        (
            "mask",
            Bsdf::Mask(Mask {
                opacity: Texture::Constant(Vec3::splat(0.5)),
                nested: Box::new(Bsdf::diffuse(Vec3::splat(0.5))),
            }),
        ),
        ("null", Bsdf::Null(Null)),
    ]
}

#[test]
fn samples_agree_with_eval_and_pdf() {
    for (name, b) in new_bsdfs() {
        let one_sided = matches!(b, Bsdf::RoughPlastic(_) | Bsdf::Blend(_) | Bsdf::Mask(_))
            && !name.contains("glass");
        for (k, th) in [0.0f32, 20.0, 50.0, 75.0, 89.0, 120.0, 175.0]
            .iter()
            .enumerate()
        {
            let it = interaction(dir(*th, 0.7));
            let mut some = 0;
            for i in 0..3000 {
                let mut s = Sampler::new(300 + k as u64, i, 0);
                let (ul, u) = (s.next_1d(), s.next_2d());
                if let Some(bs) = checked_sample(name, &b, &it, ul, u) {
                    some += 1;
                    let refl = bs.wi.dot(it.point.n) * it.wo.dot(it.point.n) > 0.0;
                    assert_eq!(refl, !bs.lobe.is_transmission(), "{name}: {:?}", bs.lobe);
                    if !bs.lobe.is_transmission() {
                        assert_eq!(bs.eta, 1.0, "{name}");
                    }
                }
                // Values stay finite and non-negative anywhere on the sphere.
                let wi = it.shading.to_world(warp::square_to_uniform_sphere(u));
                let f = eval(&b, &it, wi);
                let p = pdf(&b, &it, wi);
                assert!(f.is_finite() && f.min_element() >= 0.0, "{name}: {f}");
                assert!(p.is_finite() && p >= 0.0, "{name}: {p}");
            }
            if one_sided && *th > 90.0 {
                assert_eq!(some, 0, "{name} at {th}: samples from the back");
            } else if *th < 89.0 || !one_sided {
                assert!(some > 0, "{name} at {th}: no samples");
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Energy
// ---------------------------------------------------------------------------

/// Rough glass: the sampled albedo with the radiance scaling divided out is
/// at most 1 (5 sigma), above 0.95 where the surface is smooth enough for
/// the single-scattering loss to be small (alpha 0.1: < 2% for GGX, Heitz et
/// al. 2016 fig. 11), and equal to the uniform quadrature of `eval` in
/// radiance units (5 sigma plus the stratification error).
#[test]
fn roughdielectric_white_furnace() {
    use MicrofacetType::*;
    for kind in [Ggx, Beckmann] {
        for th in [0.0f32, 45.0, 70.0, 160.0] {
            let it = interaction(dir(th, 0.3));
            let b = glass(kind, 0.1, 1.5, true);
            let (m, se) = furnace_sampled(&b, &it, 40_000, true);
            assert!(m <= 1.0 + 5.0 * se && m > 0.95, "{kind:?} {th}: {m} ± {se}");
            let b5 = glass(kind, 0.5, 1.5, true);
            let (m5, se5) = furnace_sampled(&b5, &it, 40_000, false);
            let u5 = furnace_uniform(&b5, &it, 300);
            assert!(
                (m5 - u5).abs() < 5.0 * se5 + 5e-3 * m5.max(1.0),
                "{kind:?} 0.5 {th}: sampled {m5} vs quadrature {u5}"
            );
        }
    }
    // Nearly smooth: the same reflection frequency as the smooth
    // dielectric's Fresnel F (binomial 5 sigma, plus 0.5% for the roughness).
    let b = glass(Ggx, 1e-3, 1.5, true);
    for th in [0.0f32, 60.0, 135.0] {
        let it = interaction(dir(th, 0.3));
        let n = 20_000u64;
        let f = fresnel::dielectric(dir(th, 0.3).z, 1.5).0 as f64;
        let refl = (0..n)
            .filter(|&i| {
                let mut r = Sampler::new(77, i, 0);
                sample(&b, &it, r.next_1d(), r.next_2d()).is_some_and(|s| !s.lobe.is_transmission())
            })
            .count() as f64
            / n as f64;
        let sigma = (f * (1.0 - f) / n as f64).sqrt();
        assert!(
            (refl - f).abs() <= 5.0 * sigma + 5e-3,
            "{th}: {refl} vs {f}"
        );
    }
}

/// Thin glass: `R' = 2R / (1 + R)` equals the summed series of internal
/// reflections `R + (1-R)^2 R sum R^(2k)`, the reflection frequency is `R'`
/// (binomial 5 sigma), transmission is straight through, and a white sheet
/// carries exactly 1 per sample.
#[test]
fn thindielectric_behaviour() {
    let t = ThinDielectric::new(1.5);
    for th in [0.0f32, 40.0, 80.0, 89.0, 130.0] {
        let c = dir(th, 0.0).z;
        let r = fresnel::dielectric(c.abs(), 1.5).0 as f64;
        let mut series = r;
        let mut term = (1.0 - r) * (1.0 - r) * r;
        for _ in 0..200 {
            series += term;
            term *= r * r;
        }
        assert!((t.reflectance(c) as f64 - series).abs() < 1e-6, "{th}");
        let b = Bsdf::ThinDielectric(t.clone());
        let it = interaction(dir(th, 0.5));
        let n = 20_000u64;
        let mut refl = 0u64;
        for i in 0..n {
            let mut s = Sampler::new(55, i, 0);
            let bs = sample(&b, &it, s.next_1d(), s.next_2d()).unwrap();
            assert_eq!(bs.weight, Vec3::ONE);
            assert!(bs.delta && bs.eta == 1.0);
            if bs.lobe.is_transmission() {
                assert!((bs.wi + it.wo).length() < 1e-6);
            } else {
                refl += 1;
            }
        }
        let p = series;
        let f = refl as f64 / n as f64;
        assert!((f - p).abs() <= 5.0 * (p * (1.0 - p) / n as f64).sqrt() + 1e-9);
        assert!(!has_smooth(&b) && has_delta(&b));
    }
}

/// Rough plastic: the sampled albedo equals the quadrature of `eval` (5
/// sigma plus stratification error), and is at most 1 for a white base.
#[test]
fn roughplastic_white_furnace() {
    use MicrofacetType::*;
    for b in [
        rplastic(Ggx, 0.3, 1.0, 1.49, false),
        rplastic(Beckmann, 0.5, 1.0, 1.9, true),
        rplastic(Ggx, 0.8, 0.4, 1.3, false),
    ] {
        for th in [0.0f32, 50.0, 80.0] {
            let it = interaction(dir(th, 0.4));
            let (m, se) = furnace_sampled(&b, &it, 40_000, false);
            let u = furnace_uniform(&b, &it, 300);
            assert!(m <= 1.0 + 5.0 * se, "{th}: {m}");
            assert!(
                (m - u).abs() < 5.0 * se + 5e-3,
                "{th}: sampled {m} vs quadrature {u}"
            );
        }
    }
}

/// The tables against the smooth limit: as alpha -> 0 the rough interface
/// transmits `1 - F(mu)` (to 1e-3, the width of the remaining lobe) and the
/// internal reflectance tends to `F_dr(1/eta)`. Mitsuba's `F_int` is the
/// mean of 64 equally spaced samples of `2 mu R(mu)` (endpoints included),
/// whose error against the integral is a few 1e-3 at the total-reflection
/// kink; the fit itself is within 0.6% (see `fresnel`), so 1% in all.
/// And the diffuse part of roughplastic then equals plastic's diffuse part
/// within the same 1% (carried through `1 / (1 - F_int)`, about 2.5x).
#[test]
fn roughplastic_smooth_limit() {
    let eta = 1.5f32;
    let Bsdf::RoughPlastic(r) = rplastic(MicrofacetType::Ggx, 1e-3, 0.6, eta, false) else {
        unreachable!()
    };
    for i in 6..roughplastic::TRANSMITTANCE_RES {
        let mu = i as f32 / (roughplastic::TRANSMITTANCE_RES - 1) as f32;
        let t = r.transmittance(mu);
        let smooth = 1.0 - fresnel::dielectric(mu, eta).0;
        assert!((t - smooth).abs() < 1e-3, "mu {mu}: {t} vs {smooth}");
    }
    let fdr = fresnel::diffuse_reflectance(1.0 / eta);
    assert!(
        (r.internal_reflectance - fdr).abs() < 0.01,
        "{} vs {fdr}",
        r.internal_reflectance
    );
    let rb = Bsdf::RoughPlastic(r);
    let pb = plastic(0.6, eta, false);
    for (a, c) in [(20.0f32, 40.0f32), (50.0, 10.0), (60.0, 60.0)] {
        let it = interaction(dir(a, 0.0));
        // Away from the mirror direction, where the coat lobe is zero.
        let wi = it.shading.to_world(dir(c, 2.0));
        let fr = eval(&rb, &it, wi);
        let fp = eval(&pb, &it, wi);
        // The first channel: both fixtures have reflectance 0.6 there.
        assert!(rel_close(fr.x, fp.x, 0.025), "{a} {c}: {fr} vs {fp}");
    }
}

#[test]
fn gauss_legendre_is_exact_for_polynomials() {
    for n in [2usize, 5, 32, 128] {
        let gl = roughplastic::gauss_legendre(n);
        let w: f64 = gl.iter().map(|p| p.1).sum();
        assert!((w - 2.0).abs() < 1e-12, "{n}: {w}");
        // ∫ x^k over [-1, 1] for k < 2n.
        for k in 0..(2 * n).min(20) {
            let s: f64 = gl.iter().map(|&(x, w)| w * x.powi(k as i32)).sum();
            let e = if k % 2 == 1 {
                0.0
            } else {
                2.0 / (k as f64 + 1.0)
            };
            assert!((s - e).abs() < 1e-12, "{n} {k}: {s} vs {e}");
        }
    }
}

// ---------------------------------------------------------------------------
// Reciprocity
// ---------------------------------------------------------------------------

/// `f(a, c) / n_a^2 = f(c, a) / n_c^2` (`n` the index on each direction's
/// side; plain reciprocity for reflection), to 2e-4 relative.
#[test]
fn reciprocity() {
    use MicrofacetType::*;
    let cases = [
        ("roughplastic", rplastic(Ggx, 0.3, 0.7, 1.6, false), 1.0),
        (
            "roughplastic nl",
            rplastic(Beckmann, 0.2, 0.7, 1.6, true),
            1.0,
        ),
        ("glass ggx", glass(Ggx, 0.3, 1.5, true), 1.5),
        ("glass beckmann", glass(Beckmann, 0.6, 1.33, false), 1.33),
        (
            "blend",
            blend(0.4, Bsdf::diffuse(Vec3::splat(0.5)), rough_metal(0.3)),
            1.0,
        ),
    ];
    for (name, b, eta) in &cases {
        let mut checked = 0;
        for i in 0..2000 {
            let mut s = Sampler::new(6, i, 0);
            let a = warp::square_to_cosine_hemisphere(s.next_2d());
            let mut c = warp::square_to_cosine_hemisphere(s.next_2d());
            if a.z < 1e-2 || c.z < 1e-2 {
                continue;
            }
            let transmit = *eta != 1.0 && i % 2 == 1;
            if transmit {
                c.z = -c.z;
                // Skip pairs that graze the microfacet: there the f32
                // Fresnel term of the inside direction, near total
                // internal reflection, loses digits (cos_t from 1 - x with
                // x -> 1: a 1e-2 relative error at cos 2e-3).
                let m = (a + c * *eta).normalize();
                if a.dot(m).abs() < 0.05 || c.dot(m).abs() < 0.05 {
                    continue;
                }
            }
            let it_a = interaction(a);
            let it_c = interaction(c);
            let f_ac = eval(b, &it_a, it_c.wo) / c.z.abs();
            let f_ca = eval(b, &it_c, it_a.wo) / a.z;
            let scale = if transmit { eta * eta } else { 1.0 };
            assert!(
                vec_rel_close(f_ac * scale, f_ca, 2e-4),
                "{name}: {f_ac} * {scale} vs {f_ca} for {a} {c}"
            );
            checked += 1;
        }
        assert!(checked > 1200, "{name}: {checked}");
    }
}

// ---------------------------------------------------------------------------
// Composites
// ---------------------------------------------------------------------------

#[test]
fn blend_is_the_linear_mix() {
    let a = Bsdf::diffuse(Vec3::new(0.6, 0.3, 0.1));
    let c = rough_metal(0.25);
    for w in [0.0f32, 0.25, 1.0] {
        let b = blend(w, a.clone(), c.clone());
        for th in [10.0f32, 50.0] {
            let it = interaction(dir(th, 0.2));
            for i in 0..200 {
                let mut s = Sampler::new(9, i, 0);
                let wi = it
                    .shading
                    .to_world(warp::square_to_cosine_hemisphere(s.next_2d()));
                let e = eval(&a, &it, wi) * (1.0 - w) + eval(&c, &it, wi) * w;
                assert!(vec_rel_close(eval(&b, &it, wi), e, 1e-6));
                let p = pdf(&a, &it, wi) * (1.0 - w) + pdf(&c, &it, wi) * w;
                assert!(rel_close(pdf(&b, &it, wi), p, 1e-6));
            }
            let al = albedo(&a, &it) * (1.0 - w) + albedo(&c, &it) * w;
            assert!(vec_rel_close(albedo(&b, &it), al, 1e-6));
        }
    }
    // A delta component keeps its weight and gets probability w_k p_k.
    let b = blend(0.5, Bsdf::Conductor(Conductor::mirror()), a.clone());
    let it = interaction(dir(30.0, 0.0));
    let s = sample(&b, &it, 0.8, Vec2::splat(0.5)).unwrap();
    assert!(s.delta && (s.pdf - 0.5).abs() < 1e-6 && s.weight == Vec3::ONE);
    assert!(has_delta(&b) && has_smooth(&b));
}

#[test]
fn null_and_mask() {
    let n = Bsdf::Null(Null);
    let it = interaction(dir(35.0, 1.0));
    let s = sample(&n, &it, 0.3, Vec2::splat(0.2)).unwrap();
    assert!(s.delta && s.weight == Vec3::ONE && (s.wi + it.wo).length() < 1e-6);
    // Flagged as a null interaction (volpath steps through it).
    assert!(s.null);
    assert_eq!(eval(&n, &it, -it.wo), Vec3::ZERO);
    assert!(!has_delta(&n) && !has_smooth(&n));
    assert_eq!(
        opacity(&n, crate::scene::texture::TexPoint::at_uv(Vec2::ZERO)),
        0.0
    );
    assert!(can_pass_through(&n));

    let inner = Bsdf::diffuse(Vec3::splat(0.4));
    let m = Bsdf::Mask(Mask {
        opacity: Texture::Constant(Vec3::new(0.2, 0.5, 0.9)),
        nested: Box::new(inner.clone()),
    });
    // Opacity: luminance of the RGB value, as Mitsuba's eval_1.
    let lum = crate::scene::texture::luminance(Vec3::new(0.2, 0.5, 0.9));
    assert!((opacity(&m, crate::scene::texture::TexPoint::at_uv(Vec2::ZERO)) - lum).abs() < 1e-6);
    assert!(can_pass_through(&m) && !can_pass_through(&inner));
    assert_eq!(
        opacity(&inner, crate::scene::texture::TexPoint::at_uv(Vec2::ZERO)),
        1.0
    );
    // Met surfaces scatter with the nested BSDF alone.
    let wi = it.shading.to_world(dir(20.0, 0.0));
    assert_eq!(eval(&m, &it, wi), eval(&inner, &it, wi));
    assert_eq!(pdf(&m, &it, wi), pdf(&inner, &it, wi));
    // The pass-through is decided at the intersection
    // (`crate::accel::passthrough`), never sampled here: a met mask samples
    // as its nested BSDF, sample for sample, and no sample is a null one
    // (flagging it would step volpath through a surface the ray has met).
    for k in 0..16 {
        let u = Vec2::new(
            (k as f32 + 0.5) / 16.0,
            (k as f32 * 7.0 + 0.5) % 16.0 / 16.0,
        );
        let s = sample(&m, &it, u.y, u);
        assert_eq!(s, sample(&inner, &it, u.y, u));
        assert!(s.is_some_and(|s| !s.null));
    }
    assert_eq!(
        lambertian_reflectance(&m, &it),
        lambertian_reflectance(&inner, &it)
    );
    // twosided passes the question on.
    let ts = Bsdf::TwoSided(TwoSided {
        front: Box::new(m.clone()),
        back: None,
    });
    assert!(can_pass_through(&ts));
    assert!((opacity(&ts, crate::scene::texture::TexPoint::at_uv(Vec2::ZERO)) - lum).abs() < 1e-6);
}

// ---------------------------------------------------------------------------
// XML
// ---------------------------------------------------------------------------

#[test]
fn xml_defaults_and_parameters() {
    use MicrofacetType::*;
    // Mitsuba 3's defaults: Beckmann, alpha 0.1, visible normals, bk7/air.
    let Bsdf::RoughDielectric(r) = only_bsdf(r#"<bsdf type="roughdielectric"/>"#) else {
        panic!()
    };
    assert_eq!(r.distribution, Microfacet::new(Beckmann, 0.1, 0.1, true));
    assert!((r.eta - 1.5046 / 1.000277).abs() < 1e-6);
    let Bsdf::ThinDielectric(t) =
        only_bsdf(r#"<bsdf type="thindielectric"><float name="int_ior" value="1.7"/></bsdf>"#)
    else {
        panic!()
    };
    assert!((t.eta - 1.7 / 1.000277).abs() < 1e-6);
    // roughplastic: polypropylene/air, diffuse 0.5, specular 1, linear.
    let Bsdf::RoughPlastic(p) = only_bsdf(r#"<bsdf type="roughplastic"/>"#) else {
        panic!()
    };
    assert_eq!(p.distribution, Microfacet::new(Beckmann, 0.1, 0.1, true));
    assert!((p.eta - 1.49 / 1.000277).abs() < 1e-6 && !p.nonlinear);
    assert_eq!(p.diffuse_reflectance, Texture::Constant(Vec3::splat(0.5)));
    assert!((p.specular_sampling_weight - 1.0 / 1.5).abs() < 1e-6);
    let Bsdf::RoughPlastic(p) = only_bsdf(
        r#"<bsdf type="roughplastic"><string name="distribution" value="GGX"/>
           <float name="alpha" value="0.3"/><boolean name="nonlinear" value="true"/>
           <rgb name="diffuse_reflectance" value="0.1, 0.2, 0.3"/></bsdf>"#,
    ) else {
        panic!()
    };
    assert_eq!(p.distribution, Microfacet::new(Ggx, 0.3, 0.3, true));
    assert!(p.nonlinear);
    assert_eq!(only_bsdf(r#"<bsdf type="null"/>"#), Bsdf::Null(Null));
    // mask: opacity 0.5 by default; blendbsdf: weight and two BSDFs.
    let s = load(r#"<bsdf type="mask"><bsdf type="diffuse"/></bsdf>"#).unwrap();
    let Bsdf::Mask(m) = &s.bsdfs[0] else { panic!() };
    assert_eq!(m.opacity, Texture::Constant(Vec3::splat(0.5)));
    assert_eq!(*m.nested, Bsdf::diffuse(Vec3::splat(0.5)));
    let s = load(
        r#"<bsdf type="diffuse" id="d"/>
           <bsdf type="blendbsdf"><float name="weight" value="0.25"/>
           <ref id="d"/><bsdf type="conductor"/></bsdf>"#,
    )
    .unwrap();
    let Bsdf::Blend(b) = &s.bsdfs[1] else {
        panic!()
    };
    assert_eq!(b.weight, Texture::Constant(Vec3::splat(0.25)));
    assert_eq!(*b.a, Bsdf::diffuse(Vec3::splat(0.5)));
    assert_eq!(*b.b, Bsdf::Conductor(Conductor::mirror()));
}

#[test]
fn xml_errors() {
    for (body, expect) in [
        (
            r#"<bsdf type="blendbsdf"><bsdf type="diffuse"/><bsdf type="diffuse"/></bsdf>"#,
            "needs a 'weight'",
        ),
        (
            r#"<bsdf type="blendbsdf"><float name="weight" value="0.5"/><bsdf type="diffuse"/></bsdf>"#,
            "exactly 2 nested BSDFs, found 1",
        ),
        (
            r#"<bsdf type="blendbsdf"><float name="weight" value="0.5"/><bsdf type="diffuse"/><bsdf type="null"/></bsdf>"#,
            "a nested 'null' is not supported",
        ),
        (r#"<bsdf type="mask"/>"#, "exactly 1 nested BSDF, found 0"),
        (
            r#"<bsdf type="mask"><float name="opacity" value="1.5"/><bsdf type="diffuse"/></bsdf>"#,
            "opacity",
        ),
        (
            r#"<bsdf type="roughplastic"><float name="alpha_u" value="0.1"/><float name="alpha_v" value="0.3"/></bsdf>"#,
            "anisotropic",
        ),
        (
            r#"<bsdf type="roughplastic"><float name="int_ior" value="1.000277"/></bsdf>"#,
            "must differ",
        ),
        (
            r#"<bsdf type="roughdielectric"><string name="distribution" value="phong"/></bsdf>"#,
            "invalid distribution",
        ),
        (
            r#"<bsdf type="twosided"><bsdf type="roughdielectric"/></bsdf>"#,
            "without a transmission component",
        ),
        (
            r#"<bsdf type="thindielectric"><float name="alpha" value="0.1"/></bsdf>"#,
            "unknown parameter 'alpha'",
        ),
        (r#"<bsdf type="hair"/>"#, "unsupported bsdf type 'hair'"),
    ] {
        let e = load(body).unwrap_err().to_string();
        assert!(e.contains(expect), "{body}: {e}");
        assert!(
            e.contains(":1") || e.contains(":2"),
            "{body}: no line in {e}"
        );
    }
}
