//! Statistical and consistency tests of the BSDFs through the public
//! interface (`eval`, `pdf`, `sample`, `albedo`), plus loading from XML.
//!
//! - **Chi-square goodness of fit** of `sample` against `pdf` (the approach of
//!   pbrt-v3's `bsdftest` and Mitsuba 3's `mitsuba.chi2`): directions are
//!   binned over (cos theta, phi) of the local frame, 20 x 20 bins on the
//!   sphere (10 x 20 per hemisphere); the expected count of a bin is `N` times
//!   the integral of `pdf` over it, by adaptive Gauss-Legendre cubature;
//!   bins expecting fewer than 5 samples are pooled; samples that fall where
//!   the integrated density is 0 fail at once; `None` and delta samples form
//!   one more cell expecting `N (1 - ∫ pdf)`. The statistic is compared with
//!   the chi-square distribution at significance 0.01, Sidak-corrected over
//!   all [`CHI2_TESTS`] runs (each run at `1 - 0.99^(1/CHI2_TESTS)`).
//! - Sample consistency: `weight == eval / pdf` and `pdf == pdf(wi)` for every
//!   non-delta sample, to relative 1e-4 (f32 rounding of independently
//!   evaluated expressions, with margin).
//! - White furnace, reciprocity, Fresnel limits, one-sidedness, `twosided`.
//!
//! Every random number comes from [`Sampler`] with fixed keys, so each test
//! is deterministic: a failure is reproducible, not flaky.

use std::f64::consts::PI;

use glam::{Vec2, Vec3};

use super::*;
use crate::geometry::{Frame, SurfacePoint};
use crate::sampling::Sampler;
use crate::scene::shape::Interaction;
use crate::scene::texture::Texture;

// ---------------------------------------------------------------------------
// Fixtures
// ---------------------------------------------------------------------------

/// A tilted normal, so that the tests go through the frame transforms.
fn normal() -> Vec3 {
    Vec3::new(0.3, -0.2, 0.9).normalize()
}

/// An interaction with shading normal = geometric normal = [`normal`] and
/// `wo` given in the local frame.
pub(super) fn interaction(wo_local: Vec3) -> Interaction {
    let n = normal();
    let shading = Frame::from_normal(n);
    Interaction {
        point: SurfacePoint {
            p: Vec3::ZERO,
            p_error: Vec3::ZERO,
            n,
        },
        shading,
        uv: Vec2::new(0.25, 0.75),
        wo: shading.to_world(wo_local.normalize()),
        shape: 0,
    }
}

/// Local direction at polar angle `theta_deg` (degrees) and azimuth `phi`.
pub(super) fn dir(theta_deg: f32, phi: f32) -> Vec3 {
    let t = theta_deg.to_radians();
    Vec3::new(t.sin() * phi.cos(), t.sin() * phi.sin(), t.cos())
}

fn rough(kind: MicrofacetType, au: f32, av: f32, visible: bool) -> Bsdf {
    Bsdf::RoughConductor(RoughConductor {
        distribution: Microfacet::new(kind, au, av, visible),
        eta: Vec3::ZERO,
        k: Vec3::ONE,
        specular_reflectance: Texture::Constant(Vec3::ONE),
    })
}

fn gold_like(kind: MicrofacetType, alpha: f32) -> Bsdf {
    Bsdf::RoughConductor(RoughConductor {
        distribution: Microfacet::new(kind, alpha, alpha, true),
        eta: Vec3::new(0.2, 0.42, 1.37),
        k: Vec3::new(3.6, 2.3, 1.8),
        specular_reflectance: Texture::Constant(Vec3::ONE),
    })
}

pub(super) fn plastic(rho: f32, eta: f32, nonlinear: bool) -> Bsdf {
    Bsdf::Plastic(Plastic::new(
        Texture::Constant(Vec3::new(rho, rho * 0.6, rho * 0.3)),
        Texture::Constant(Vec3::ONE),
        eta,
        nonlinear,
    ))
}

fn twosided(b: Bsdf) -> Bsdf {
    Bsdf::TwoSided(TwoSided {
        front: Box::new(b),
        back: None,
    })
}

pub(super) fn rel_close(a: f32, b: f32, tol: f32) -> bool {
    (a - b).abs() <= tol * a.abs().max(b.abs()).max(1e-30)
}

pub(super) fn vec_rel_close(a: Vec3, b: Vec3, tol: f32) -> bool {
    (0..3).all(|i| rel_close(a[i], b[i], tol) || (a[i] - b[i]).abs() < 1e-6)
}

// ---------------------------------------------------------------------------
// Chi-square machinery
// ---------------------------------------------------------------------------

/// `ln Gamma(x)` for `x > 0` (Lanczos, g = 7, n = 9; about 1e-15 relative).
fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection formula.
        return (PI / (PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = G[0];
    let t = x + 7.5;
    for (i, g) in G.iter().enumerate().skip(1) {
        a += g / (x + i as f64);
    }
    0.5 * (2.0 * PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularised upper incomplete gamma `Q(a, x)` (series for `x < a + 1`,
/// Lentz's continued fraction otherwise; Numerical Recipes §6.2).
fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let lg = ln_gamma(a);
    if x < a + 1.0 {
        let mut sum = 1.0 / a;
        let mut del = sum;
        let mut ap = a;
        for _ in 0..10_000 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        1.0 - sum * (-x + a * x.ln() - lg).exp()
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-15 {
                break;
            }
        }
        (-x + a * x.ln() - lg).exp() * h
    }
}

#[test]
fn chi2_distribution_reference_values() {
    // P(chi2_k > x): k = 1, x = 3.841 -> 0.05; k = 10, x = 23.209 -> 0.01;
    // k = 199, x = 247.0 -> ~0.0114 (R: pchisq(247, 199, lower=FALSE)).
    assert!((gamma_q(0.5, 3.841_459 / 2.0) - 0.05).abs() < 1e-5);
    assert!((gamma_q(5.0, 23.209_25 / 2.0) - 0.01).abs() < 1e-5);
    assert!((gamma_q(2.0, 1.0) - 2.0 * (-1.0f64).exp()).abs() < 1e-12);
    assert!((ln_gamma(10.0) - 362_880f64.ln()).abs() < 1e-10);
    assert!((ln_gamma(0.5) - PI.sqrt().ln()).abs() < 1e-10);
}

/// Number of chi-square runs in this module (for the Sidak correction).
const CHI2_TESTS: usize = 49;

const THETA_BINS: usize = 20;
const PHI_BINS: usize = 20;

/// 4-point Gauss-Legendre nodes and weights on [-1, 1].
const GL_X: [f64; 4] = [
    -0.861_136_311_594_052_6,
    -0.339_981_043_584_856_3,
    0.339_981_043_584_856_3,
    0.861_136_311_594_052_6,
];
const GL_W: [f64; 4] = [
    0.347_854_845_137_453_8,
    0.652_145_154_862_546_1,
    0.652_145_154_862_546_1,
    0.347_854_845_137_453_8,
];

fn gl_cell(f: &dyn Fn(f64, f64) -> f64, x0: f64, x1: f64, y0: f64, y1: f64) -> f64 {
    let (hx, hy) = (0.5 * (x1 - x0), 0.5 * (y1 - y0));
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let mut s = 0.0;
    for (xi, wx) in GL_X.iter().zip(GL_W) {
        for (yi, wy) in GL_X.iter().zip(GL_W) {
            s += wx * wy * f(cx + hx * xi, cy + hy * yi);
        }
    }
    s * hx * hy
}

/// Adaptive cubature: split in four until the split changes the estimate by
/// less than `tol` (absolute), to depth `depth`.
fn integrate(
    f: &dyn Fn(f64, f64) -> f64,
    (x0, x1, y0, y1): (f64, f64, f64, f64),
    coarse: f64,
    tol: f64,
    depth: u32,
) -> f64 {
    let (xm, ym) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let q = [
        (x0, xm, y0, ym),
        (xm, x1, y0, ym),
        (x0, xm, ym, y1),
        (xm, x1, ym, y1),
    ];
    let parts: Vec<f64> = q
        .iter()
        .map(|&(a, b, c, d)| gl_cell(f, a, b, c, d))
        .collect();
    let fine: f64 = parts.iter().sum();
    if depth == 0 || (fine - coarse).abs() <= tol {
        return fine;
    }
    q.iter()
        .zip(parts)
        .map(|(&(a, b, c, d), p)| integrate(f, (a, b, c, d), p, tol / 4.0, depth - 1))
        .sum()
}

/// Integrated `pdf` per (cos theta, phi) bin of the local frame of `it`.
fn bin_probabilities(b: &Bsdf, it: &Interaction) -> Vec<f64> {
    let f = |c: f64, phi: f64| {
        let s = (1.0 - c * c).max(0.0).sqrt();
        let l = Vec3::new((s * phi.cos()) as f32, (s * phi.sin()) as f32, c as f32);
        pdf(b, it, it.shading.to_world(l)) as f64
    };
    let mut out = Vec::with_capacity(THETA_BINS * PHI_BINS);
    for i in 0..THETA_BINS {
        let c0 = -1.0 + 2.0 * i as f64 / THETA_BINS as f64;
        let c1 = -1.0 + 2.0 * (i + 1) as f64 / THETA_BINS as f64;
        for j in 0..PHI_BINS {
            let p0 = 2.0 * PI * j as f64 / PHI_BINS as f64;
            let p1 = 2.0 * PI * (j + 1) as f64 / PHI_BINS as f64;
            let coarse = gl_cell(&f, c0, c1, p0, p1);
            out.push(integrate(&f, (c0, c1, p0, p1), coarse, 1e-7, 9));
        }
    }
    out
}

fn bin_of(local: Vec3) -> usize {
    let c = local.z.clamp(-1.0, 1.0) as f64;
    let i = (((c + 1.0) / 2.0 * THETA_BINS as f64) as usize).min(THETA_BINS - 1);
    let phi = (local.y as f64).atan2(local.x as f64).rem_euclid(2.0 * PI);
    let j = ((phi / (2.0 * PI) * PHI_BINS as f64) as usize).min(PHI_BINS - 1);
    i * PHI_BINS + j
}

/// Check every non-delta sample for `weight == eval / pdf` and
/// `pdf == pdf(wi)`; return the sample.
pub(super) fn checked_sample(
    name: &str,
    b: &Bsdf,
    it: &Interaction,
    u_lobe: f32,
    u: Vec2,
) -> Option<BsdfSample> {
    let s = sample(b, it, u_lobe, u)?;
    assert!(
        (s.wi.length() - 1.0).abs() < 1e-5,
        "{name}: |wi| = {}",
        s.wi.length()
    );
    assert!(
        s.weight.is_finite() && s.weight.min_element() >= 0.0,
        "{name}: weight {}",
        s.weight
    );
    assert!(s.pdf > 0.0 && s.pdf.is_finite(), "{name}: pdf {}", s.pdf);
    if s.delta {
        assert!(
            s.pdf <= 1.0 + 1e-6,
            "{name}: delta pdf {} is a probability",
            s.pdf
        );
    } else {
        let p = pdf(b, it, s.wi);
        let f = eval(b, it, s.wi);
        assert!(
            rel_close(s.pdf, p, 1e-4),
            "{name}: sample pdf {} vs pdf() {p} at {}",
            s.pdf,
            s.wi
        );
        assert!(
            vec_rel_close(s.weight, f / p, 1e-4),
            "{name}: weight {} vs eval/pdf {} at {}",
            s.weight,
            f / p,
            s.wi
        );
    }
    Some(s)
}

/// The chi-square test of the module documentation; panics on failure.
fn chi2(name: &str, b: &Bsdf, it: &Interaction, n: u64, seed: u64) {
    chi2_sidak(name, b, it, n, seed, CHI2_TESTS)
}

/// [`chi2`] for a suite of `runs` tests (the Sidak correction's count).
pub(super) fn chi2_sidak(name: &str, b: &Bsdf, it: &Interaction, n: u64, seed: u64, runs: usize) {
    let probs = bin_probabilities(b, it);
    let mut counts = vec![0u64; probs.len()];
    let mut other = 0u64;
    for i in 0..n {
        let mut s = Sampler::new(seed, i, 0);
        let u_lobe = s.next_1d();
        let u = s.next_2d();
        match checked_sample(name, b, it, u_lobe, u) {
            Some(bs) if !bs.delta => counts[bin_of(it.shading.to_local(bs.wi))] += 1,
            _ => other += 1,
        }
    }
    let total: f64 = probs.iter().sum();
    assert!(total < 1.0 + 5e-3, "{name}: pdf integrates to {total} > 1");
    let nf = n as f64;
    // (observed, expected) cells.
    let mut cells: Vec<(f64, f64)> = Vec::new();
    let mut pooled = (0.0, 0.0);
    for (k, (&c, &p)) in counts.iter().zip(&probs).enumerate() {
        let e = p * nf;
        if e < 1e-9 * nf && c > 0 {
            panic!("{name}: {c} samples in bin {k} where the density integrates to {p:e}");
        }
        if e < 5.0 {
            pooled.0 += c as f64;
            pooled.1 += e;
        } else {
            cells.push((c as f64, e));
        }
    }
    let e_other = ((1.0 - total) * nf).max(0.0);
    if e_other >= 5.0 {
        cells.push((other as f64, e_other));
    } else {
        pooled.0 += other as f64;
        pooled.1 += e_other;
    }
    if pooled.1 >= 5.0 {
        cells.push(pooled);
    } else if pooled.0 > 0.0 || pooled.1 > 0.0 {
        // Too small to stand alone: merge into the smallest cell.
        let k = (0..cells.len())
            .min_by(|&a, &b| cells[a].1.total_cmp(&cells[b].1))
            .expect("at least one cell");
        cells[k].0 += pooled.0;
        cells[k].1 += pooled.1;
    }
    assert!(cells.len() >= 2, "{name}: too few cells ({})", cells.len());
    let stat: f64 = cells.iter().map(|&(o, e)| (o - e) * (o - e) / e).sum();
    let dof = (cells.len() - 1) as f64;
    let p_value = gamma_q(dof / 2.0, stat / 2.0);
    let alpha = 1.0 - (1.0 - 0.01f64).powf(1.0 / runs as f64);
    assert!(
        p_value > alpha,
        "{name}: chi-square {stat:.1} with {dof} dof, p = {p_value:e} < {alpha:e} (the sampled distribution does not match pdf()); (observed, expected) cells: {cells:?}"
    );
}

const N_CHI2: u64 = 100_000;

#[test]
fn chi2_diffuse() {
    let b = Bsdf::diffuse(Vec3::new(0.9, 0.5, 0.1));
    for (k, th) in [0.0f32, 45.0, 80.0, 89.0].iter().enumerate() {
        chi2(
            &format!("diffuse wo {th}"),
            &b,
            &interaction(dir(*th, 0.4)),
            N_CHI2,
            k as u64,
        );
    }
}

/// GGX or Beckmann at one roughness, at normal, oblique, and two grazing
/// `wo` (12 runs per distribution in all).
fn chi2_rough(kind: MicrofacetType, ka: usize, alpha: f32) {
    let b = rough(kind, alpha, alpha, true);
    let base = if kind == MicrofacetType::Beckmann {
        30
    } else {
        10
    };
    for (kt, th) in [0.0f32, 45.0, 80.0, 88.0].iter().enumerate() {
        chi2(
            &format!("{kind:?} alpha {alpha} wo {th}"),
            &b,
            &interaction(dir(*th, 1.1)),
            N_CHI2,
            (base + ka * 4 + kt) as u64,
        );
    }
}

#[test]
fn chi2_ggx_alpha_0_05() {
    chi2_rough(MicrofacetType::Ggx, 0, 0.05);
}

#[test]
fn chi2_ggx_alpha_0_3() {
    chi2_rough(MicrofacetType::Ggx, 1, 0.3);
}

#[test]
fn chi2_ggx_alpha_1() {
    chi2_rough(MicrofacetType::Ggx, 2, 1.0);
}

#[test]
fn chi2_beckmann_alpha_0_05() {
    chi2_rough(MicrofacetType::Beckmann, 0, 0.05);
}

#[test]
fn chi2_beckmann_alpha_0_3() {
    chi2_rough(MicrofacetType::Beckmann, 1, 0.3);
}

#[test]
fn chi2_beckmann_alpha_1() {
    chi2_rough(MicrofacetType::Beckmann, 2, 1.0);
}

/// Each case at an oblique and a grazing `wo`.
fn chi2_cases(cases: &[(&str, Bsdf)], seed: usize) {
    for (k, (name, b)) in cases.iter().enumerate() {
        for (kt, th) in [30.0f32, 75.0].iter().enumerate() {
            chi2(
                &format!("{name} wo {th}"),
                b,
                &interaction(dir(*th, 2.0)),
                N_CHI2,
                (seed + k * 2 + kt) as u64,
            );
        }
    }
}

#[test]
fn chi2_roughconductor_anisotropic() {
    chi2_cases(
        &[
            ("ggx aniso", rough(MicrofacetType::Ggx, 0.1, 0.5, true)),
            (
                "beckmann aniso",
                rough(MicrofacetType::Beckmann, 0.5, 0.1, true),
            ),
            ("gold-like ggx", gold_like(MicrofacetType::Ggx, 0.2)),
        ],
        50,
    );
}

#[test]
fn chi2_roughconductor_all_normals() {
    chi2_cases(
        &[
            (
                "ggx all normals",
                rough(MicrofacetType::Ggx, 0.3, 0.3, false),
            ),
            (
                "beckmann all normals",
                rough(MicrofacetType::Beckmann, 0.2, 0.4, false),
            ),
        ],
        60,
    );
}

#[test]
fn chi2_plastic_and_twosided() {
    let cases = [
        ("plastic", plastic(0.5, 1.49, false)),
        ("plastic nonlinear", plastic(0.9, 1.9, true)),
        ("plastic dark", plastic(0.05, 1.3, false)),
    ];
    for (k, (name, b)) in cases.iter().enumerate() {
        for (kt, th) in [0.0f32, 60.0, 85.0].iter().enumerate() {
            chi2(
                &format!("{name} wo {th}"),
                b,
                &interaction(dir(*th, 0.3)),
                N_CHI2,
                (70 + k * 3 + kt) as u64,
            );
        }
    }
    // From the back: the mirrored frame, samples on the back hemisphere.
    let b = twosided(Bsdf::diffuse(Vec3::splat(0.7)));
    chi2(
        "twosided diffuse from the back",
        &b,
        &interaction(-dir(30.0, 0.5)),
        N_CHI2,
        90,
    );
    let b = twosided(rough(MicrofacetType::Ggx, 0.3, 0.3, true));
    chi2(
        "twosided ggx from the back",
        &b,
        &interaction(-dir(60.0, 0.5)),
        N_CHI2,
        91,
    );
}

// Runs: diffuse 4 + ggx 12 + beckmann 12 + aniso 10 + plastic 9 + twosided 2.
const _: () = assert!(CHI2_TESTS == 4 + 12 + 12 + 10 + 9 + 2);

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
        // Shading front but geometric back (a bent interpolated normal):
        // black as well.
        let mut it = interaction(dir(30.0, 0.0));
        it.point.n = (it.shading.n - 2.0 * it.wo).normalize();
        assert!(it.wo.dot(it.point.n) < 0.0 && it.wo.dot(it.shading.n) > 0.0);
        let wi = it.shading.to_world(dir(10.0, 2.0));
        assert_eq!(eval(b, &it, wi), Vec3::ZERO);
        assert!(sample(b, &it, 0.3, Vec2::new(0.4, 0.6)).is_none());
        // And a sample that would leave below the geometric surface is
        // refused: wi on the shading front but the geometric back.
        let mut it = interaction(dir(0.0, 0.0));
        it.point.n = (it.shading.n + 0.9 * it.shading.s).normalize();
        let wi = it.shading.to_world(dir(80.0, std::f32::consts::PI));
        assert!(wi.dot(it.point.n) < 0.0 && it.wo.dot(it.point.n) > 0.0);
        assert_eq!(eval(b, &it, wi), Vec3::ZERO);
        assert_eq!(pdf(b, &it, wi), 0.0);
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

// ---------------------------------------------------------------------------
// Loading from XML
// ---------------------------------------------------------------------------

pub(super) fn load(body: &str) -> Result<crate::scene::Scene, crate::scene::SceneError> {
    crate::scene::load_scene_str(
        &format!("<scene version=\"3.0.0\">\n{body}\n</scene>"),
        std::path::Path::new("."),
        &[],
    )
}

fn load_dir(
    body: &str,
    dir: &std::path::Path,
) -> Result<crate::scene::Scene, crate::scene::SceneError> {
    crate::scene::load_scene_str(
        &format!("<scene version=\"3.0.0\">\n{body}\n</scene>"),
        dir,
        &[],
    )
}

pub(super) fn only_bsdf(body: &str) -> Bsdf {
    let s = load(body).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.bsdfs.len(), 1, "{:?}", s.bsdfs);
    s.bsdfs[0].clone()
}

#[test]
fn xml_defaults() {
    assert_eq!(
        only_bsdf(r#"<bsdf type="diffuse"/>"#),
        Bsdf::diffuse(Vec3::splat(0.5))
    );
    assert_eq!(
        only_bsdf(r#"<bsdf type="conductor"/>"#),
        Bsdf::Conductor(Conductor::mirror())
    );
    match only_bsdf(r#"<bsdf type="roughconductor"/>"#) {
        Bsdf::RoughConductor(r) => {
            // Mitsuba 3's default distribution is Beckmann, alpha 0.1.
            assert_eq!(
                r.distribution,
                Microfacet::new(MicrofacetType::Beckmann, 0.1, 0.1, true)
            );
            assert_eq!((r.eta, r.k), (Vec3::ZERO, Vec3::ONE));
            assert_eq!(r.specular_reflectance, Texture::Constant(Vec3::ONE));
        }
        b => panic!("{b:?}"),
    }
    match only_bsdf(r#"<bsdf type="dielectric"/>"#) {
        Bsdf::Dielectric(d) => {
            assert!((d.eta - 1.5046 / 1.000277).abs() < 1e-6);
            assert_eq!(d.specular_reflectance, Texture::Constant(Vec3::ONE));
            assert_eq!(d.specular_transmittance, Texture::Constant(Vec3::ONE));
        }
        b => panic!("{b:?}"),
    }
    match only_bsdf(r#"<bsdf type="plastic"/>"#) {
        Bsdf::Plastic(p) => {
            assert!((p.eta - 1.49 / 1.000277).abs() < 1e-6);
            assert_eq!(p.diffuse_reflectance, Texture::Constant(Vec3::splat(0.5)));
            assert_eq!(p.specular_reflectance, Texture::Constant(Vec3::ONE));
            assert!(!p.nonlinear);
            assert!((p.specular_sampling_weight - 1.0 / 1.5).abs() < 1e-6);
        }
        b => panic!("{b:?}"),
    }
}

#[test]
fn xml_parameters() {
    let b = only_bsdf(
        r#"<bsdf type="conductor"><rgb name="eta" value="0.2, 0.9, 1.1"/><rgb name="k" value="3.9 2.4 2.1"/>
           <spectrum name="specular_reflectance" value="0.8"/></bsdf>"#,
    );
    assert_eq!(
        b,
        Bsdf::Conductor(Conductor {
            eta: Vec3::new(0.2, 0.9, 1.1),
            k: Vec3::new(3.9, 2.4, 2.1),
            specular_reflectance: Texture::Constant(Vec3::splat(0.8)),
        })
    );
    match only_bsdf(
        r#"<bsdf type="roughconductor"><string name="distribution" value="GGX"/><float name="alpha_u" value="0.05"/>
           <float name="alpha_v" value="0.3"/><boolean name="sample_visible" value="false"/><string name="material" value="none"/></bsdf>"#,
    ) {
        Bsdf::RoughConductor(r) => {
            assert_eq!(
                r.distribution,
                Microfacet::new(MicrofacetType::Ggx, 0.05, 0.3, false)
            );
        }
        b => panic!("{b:?}"),
    }
    match only_bsdf(r#"<bsdf type="roughconductor"><float name="alpha" value="0"/></bsdf>"#) {
        Bsdf::RoughConductor(r) => assert_eq!(r.distribution.alpha_u, microfacet::MIN_ALPHA),
        b => panic!("{b:?}"),
    }
    match only_bsdf(
        r#"<bsdf type="dielectric"><string name="int_ior" value="water"/><float name="ext_ior" value="1"/>
           <rgb name="specular_transmittance" value="0.9, 0.8, 0.7"/></bsdf>"#,
    ) {
        Bsdf::Dielectric(d) => {
            assert!((d.eta - 1.333).abs() < 1e-6);
            assert_eq!(
                d.specular_transmittance,
                Texture::Constant(Vec3::new(0.9, 0.8, 0.7))
            );
        }
        b => panic!("{b:?}"),
    }
    match only_bsdf(
        r#"<bsdf type="dielectric"><string name="int_ior" value="diamond"/><string name="ext_ior" value="vacuum"/></bsdf>"#,
    ) {
        Bsdf::Dielectric(d) => assert!((d.eta - 2.419).abs() < 1e-6),
        b => panic!("{b:?}"),
    }
    match only_bsdf(
        r#"<bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.1, 0.27, 0.36"/><float name="int_ior" value="1.9"/>
           <boolean name="nonlinear" value="true"/><string name="ext_ior" value="acrylic glass"/></bsdf>"#,
    ) {
        Bsdf::Plastic(p) => {
            assert!((p.eta - 1.9 / 1.49).abs() < 1e-6 && p.nonlinear);
            assert_eq!(
                p.diffuse_reflectance,
                Texture::Constant(Vec3::new(0.1, 0.27, 0.36))
            );
        }
        b => panic!("{b:?}"),
    }
    // twosided: one nested, two nested, and a referenced one.
    let s = load(
        r#"<bsdf type="diffuse" id="red"><rgb name="reflectance" value="0.8, 0.1, 0.1"/></bsdf>
           <bsdf type="twosided" id="a"><bsdf type="plastic"/></bsdf>
           <bsdf type="twosided" id="b"><ref id="red"/><bsdf type="conductor"/></bsdf>
           <shape type="cube"><ref id="b"/></shape>"#,
    )
    .unwrap();
    assert_eq!(s.bsdfs.len(), 3);
    match &s.bsdfs[1] {
        Bsdf::TwoSided(t) => {
            assert!(matches!(*t.front, Bsdf::Plastic(_)) && t.back.is_none());
        }
        b => panic!("{b:?}"),
    }
    match &s.bsdfs[s.shapes[0].bsdf] {
        Bsdf::TwoSided(t) => {
            assert_eq!(*t.front, Bsdf::diffuse(Vec3::new(0.8, 0.1, 0.1)));
            assert_eq!(
                t.back.as_deref(),
                Some(&Bsdf::Conductor(Conductor::mirror()))
            );
        }
        b => panic!("{b:?}"),
    }
}

#[test]
fn xml_errors_name_the_position() {
    let cases: &[(&str, u32, &[&str])] = &[
        (
            "<bsdf type=\"diffuse\">\n  <float name=\"reflectanc\" value=\"0.3\"/>\n</bsdf>",
            3,
            &["unknown parameter 'reflectanc'", "parameters of bsdf type 'diffuse': reflectance"],
        ),
        (
            "<bsdf type=\"plastic\">\n<float name=\"alpha\" value=\"0.3\"/>\n</bsdf>",
            3,
            &["unknown parameter 'alpha'", "diffuse_reflectance", "int_ior", "nonlinear"],
        ),
        (
            "<bsdf type=\"conductor\">\n<string name=\"material\" value=\"Unobtainium\"/>\n</bsdf>",
            3,
            &["unknown conductor material 'Unobtainium'", "none", "Au, Be", "eta"],
        ),
        (
            "<bsdf type=\"roughconductor\">\n<string name=\"material\" value=\"Cu\"/>\n<rgb name=\"eta\" value=\"1\"/>\n</bsdf>",
            3,
            &["either (eta, k) or material"],
        ),
        (
            "<bsdf type=\"dielectric\">\n<string name=\"int_ior\" value=\"glasss\"/>\n</bsdf>",
            3,
            &["unknown index of refraction \"glasss\"", "bk7"],
        ),
        (
            "<bsdf type=\"dielectric\">\n<float name=\"int_ior\" value=\"-1\"/>\n</bsdf>",
            3,
            &["must be positive"],
        ),
        (
            "<bsdf type=\"dielectric\">\n<rgb name=\"specular_transmission\" value=\"1\"/>\n</bsdf>",
            3,
            &["unknown parameter 'specular_transmission'", "specular_transmittance"],
        ),
        (
            "<bsdf type=\"roughconductor\">\n<string name=\"distribution\" value=\"phong\"/>\n</bsdf>",
            3,
            &["invalid distribution \"phong\""],
        ),
        (
            "<bsdf type=\"roughconductor\">\n<float name=\"alpha_u\" value=\"0.1\"/>\n</bsdf>",
            3,
            &["both 'alpha_u' and 'alpha_v'"],
        ),
        (
            "<bsdf type=\"roughconductor\">\n<float name=\"alpha\" value=\"0.1\"/>\n<float name=\"alpha_u\" value=\"0.1\"/><float name=\"alpha_v\" value=\"0.1\"/>\n</bsdf>",
            3,
            &["either 'alpha' or 'alpha_u'/'alpha_v'"],
        ),
        (
            "<bsdf type=\"roughconductor\">\n<float name=\"alpha\" value=\"-0.1\"/>\n</bsdf>",
            3,
            &["non-negative"],
        ),
        (
            "<bsdf type=\"twosided\">\n<bsdf type=\"dielectric\"/>\n</bsdf>",
            3,
            &["without a transmission component", "dielectric"],
        ),
        (
            "<bsdf type=\"twosided\">\n</bsdf>",
            2,
            &["needs a nested one-sided BSDF"],
        ),
        (
            "<bsdf type=\"twosided\">\n<bsdf type=\"diffuse\"/><bsdf type=\"diffuse\"/>\n<bsdf type=\"diffuse\"/>\n</bsdf>",
            4,
            &["at most two nested BSDFs"],
        ),
        (
            "<bsdf type=\"diffuse\">\n<bsdf type=\"diffuse\"/>\n</bsdf>",
            3,
            &["does not take the nested <bsdf type=\"diffuse\">"],
        ),
        (
            "<bsdf type=\"diffuse\">\n<rgb name=\"reflectance\" value=\"1.2, 0, 0\"/>\n</bsdf>",
            3,
            &["[0, 1]"],
        ),
        (
            "<bsdf type=\"conductor\">\n<rgb name=\"eta\" value=\"-1\"/>\n</bsdf>",
            3,
            &["non-negative"],
        ),
        (
            "<bsdf type=\"diffuse\">\n<texture type=\"bitmap\" name=\"reflectance\"><string name=\"filename\" value=\"/nonexistent/wood.png\"/></texture>\n</bsdf>",
            3,
            &["cannot load image '/nonexistent/wood.png'"],
        ),
        (
            "<bsdf type=\"diffuse\">\n<rgb name=\"reflectance\" value=\"0.5\"/>\n<texture type=\"bitmap\" name=\"reflectance\"/>\n</bsdf>",
            4,
            &["\"reflectance\" is specified twice"],
        ),
        (
            "<bsdf type=\"diffuse\">\n<texture type=\"bitmap\" name=\"reflectance\">\n<string name=\"filename\" value=\"x.png\"/><string name=\"wrap_mode\" value=\"wrap\"/></texture>\n</bsdf>",
            4,
            &["invalid wrap_mode \"wrap\""],
        ),
        (
            "<bsdf type=\"diffuse\">\n<texture type=\"bitmap\" name=\"reflectance\">\n<string name=\"filename\" value=\"x.png\"/><string name=\"filter_type\" value=\"cubic\"/></texture>\n</bsdf>",
            4,
            &["invalid filter_type \"cubic\""],
        ),
        (
            "<bsdf type=\"diffuse\">\n<texture type=\"bitmap\" name=\"reflectance\">\n<string name=\"filename\" value=\"x.png\"/>\n<string name=\"format\" value=\"fp16\"/></texture>\n</bsdf>",
            5,
            &["unknown parameter 'format'"],
        ),
    ];
    for (body, line, needles) in cases {
        let e = load(body).expect_err(body);
        assert_eq!(e.line, Some(*line), "{e}\n{body}");
        assert!(e.column.is_some(), "{e}");
        for n in *needles {
            assert!(e.message.contains(n), "{e}\nshould mention: {n}");
        }
    }
}

#[test]
fn xml_bitmap_textures() {
    let tmp = std::env::temp_dir().join(format!("caustica-bsdf-xml-{}", std::process::id()));
    std::fs::create_dir_all(tmp.join("tex")).unwrap();
    // 2 x 2: top row red, white; bottom row black, sRGB 188 grey.
    let img =
        image::RgbImage::from_raw(2, 2, vec![255, 0, 0, 255, 255, 255, 0, 0, 0, 188, 188, 188])
            .unwrap();
    img.save(tmp.join("tex/checker.png")).unwrap();
    std::fs::write(
        tmp.join("tex/broken.png"),
        b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR garbage",
    )
    .unwrap();
    let s = load_dir(
        r#"<texture type="bitmap" id="chk"><string name="filename" value="tex/checker.png"/>
             <string name="filter_type" value="nearest"/><string name="wrap_mode" value="clamp"/></texture>
           <bsdf type="diffuse" id="d"><ref name="reflectance" id="chk"/></bsdf>
           <bsdf type="plastic" id="p"><texture type="bitmap" name="diffuse_reflectance">
             <string name="filename" value="tex/checker.png"/><boolean name="raw" value="true"/></texture></bsdf>
           <bsdf type="conductor" id="c"><ref id="chk" name="specular_reflectance"/></bsdf>"#,
        &tmp,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.bsdfs.len(), 3);
    let Bsdf::Diffuse(d) = &s.bsdfs[0] else {
        panic!()
    };
    let Texture::Bitmap(bm) = &d.reflectance else {
        panic!()
    };
    assert_eq!(
        (bm.width, bm.height, bm.filter, bm.wrap),
        (
            2,
            2,
            crate::scene::texture::FilterType::Nearest,
            crate::scene::texture::WrapMode::Clamp
        )
    );
    // Row 0 (top of the file) at small v, sRGB decoded.
    assert_eq!(
        d.reflectance.eval(Vec2::new(0.2, 0.2)),
        Vec3::new(1.0, 0.0, 0.0)
    );
    assert!(d
        .reflectance
        .eval(Vec2::new(0.8, 0.8))
        .abs_diff_eq(Vec3::splat(0.502_886), 1e-5));
    // The referenced texture is decoded once and shared.
    let Bsdf::Conductor(c) = &s.bsdfs[2] else {
        panic!()
    };
    let Texture::Bitmap(bm2) = &c.specular_reflectance else {
        panic!()
    };
    assert!(std::sync::Arc::ptr_eq(bm, bm2));
    // Nested, raw, bilinear by default: the plastic's sampling weight uses
    // the texture's mean luminance.
    let Bsdf::Plastic(p) = &s.bsdfs[1] else {
        panic!()
    };
    let Texture::Bitmap(pb) = &p.diffuse_reflectance else {
        panic!()
    };
    assert_eq!(pb.filter, crate::scene::texture::FilterType::Bilinear);
    assert!(pb.texels[3].abs_diff_eq(Vec3::splat(188.0 / 255.0), 1e-6));
    let mean = (0.212_671 + 1.0 + 188.0 / 255.0) / 4.0;
    assert!((pb.mean - mean).abs() < 1e-5);
    assert!((p.specular_sampling_weight - 1.0 / (1.0 + mean)).abs() < 1e-5);
    // Used by a BSDF: eval follows uv.
    let mut it = interaction(dir(0.0, 0.0));
    it.uv = Vec2::new(0.25, 0.25);
    let f = eval(&s.bsdfs[0], &it, it.shading.to_world(Vec3::Z));
    assert!(f.abs_diff_eq(Vec3::new(std::f32::consts::FRAC_1_PI, 0.0, 0.0), 1e-6));
    // A corrupt file: an error naming the file and the line.
    let e = load_dir(
        "<bsdf type=\"diffuse\">\n<texture type=\"bitmap\" name=\"reflectance\">\n  <string name=\"filename\" value=\"tex/broken.png\"/>\n</texture>\n</bsdf>",
        &tmp,
    )
    .unwrap_err();
    assert_eq!(e.line, Some(4), "{e}");
    assert!(
        e.message.contains("broken.png") && e.message.contains("cannot load image"),
        "{e}"
    );
    // A texture where a BSDF belongs, and a BSDF where a texture belongs.
    let e = load_dir(
        "<texture type=\"bitmap\" id=\"t\"><string name=\"filename\" value=\"tex/checker.png\"/></texture>\n<bsdf type=\"twosided\">\n<bsdf type=\"diffuse\"/><ref id=\"t\"/>\n</bsdf>",
        &tmp,
    )
    .unwrap_err();
    assert!(
        e.message.contains("does not take the nested <texture"),
        "{e}"
    );
    let e = load_dir(
        "<bsdf type=\"diffuse\" id=\"x\"/>\n<bsdf type=\"diffuse\">\n<ref name=\"reflectance\" id=\"x\"/>\n</bsdf>",
        &tmp,
    )
    .unwrap_err();
    assert_eq!(e.line, Some(4));
    assert!(e.message.contains("must be a colour or a <texture>"), "{e}");
    let _ = std::fs::remove_dir_all(&tmp);
}
