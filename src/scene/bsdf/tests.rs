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
pub(super) fn normal() -> Vec3 {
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
        // Along the frame's tangent: tangent_frame() == shading.
        dp_du: shading.s * 2.0,
        dp_dv: shading.t * 3.0,
        wo: shading.to_world(wo_local.normalize()),
        shape: 0,
        prim: 0,
        bary: Vec2::ZERO,
    }
}

/// Local direction at polar angle `theta_deg` (degrees) and azimuth `phi`.
pub(super) fn dir(theta_deg: f32, phi: f32) -> Vec3 {
    let t = theta_deg.to_radians();
    Vec3::new(t.sin() * phi.cos(), t.sin() * phi.sin(), t.cos())
}

pub(super) fn rough(kind: MicrofacetType, au: f32, av: f32, visible: bool) -> Bsdf {
    Bsdf::RoughConductor(RoughConductor {
        distribution: Microfacet::new(kind, au, av, visible),
        alpha_texture: None,
        eta: Vec3::ZERO,
        k: Vec3::ONE,
        specular_reflectance: Texture::Constant(Vec3::ONE),
    })
}

pub(super) fn gold_like(kind: MicrofacetType, alpha: f32) -> Bsdf {
    Bsdf::RoughConductor(RoughConductor {
        distribution: Microfacet::new(kind, alpha, alpha, true),
        alpha_texture: None,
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

pub(super) fn twosided(b: Bsdf) -> Bsdf {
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
