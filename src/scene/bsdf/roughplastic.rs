//! # `roughplastic`: rough plastic (rough dielectric coating over a diffuse base)
//!
//! ```xml
//! <bsdf type="roughplastic">
//!     <string name="distribution" value="ggx"/>
//!     <float name="alpha" value="0.1"/>
//!     <rgb name="diffuse_reflectance" value="0.1, 0.27, 0.36"/>
//!     <float name="int_ior" value="1.61"/>
//! </bsdf>
//! ```
//!
//! | Parameter | Type | Default |
//! |---|---|---|
//! | `distribution` | string: `beckmann` or `ggx` (any letter case) | `beckmann`, as in Mitsuba 3 |
//! | `alpha` | float >= 0 (isotropic only, as in Mitsuba) | 0.1 |
//! | `sample_visible` | boolean | true |
//! | `diffuse_reflectance` | `rgb`/`float`/`spectrum` in [0, 1], or a `bitmap` texture | 0.5 |
//! | `specular_reflectance` | `rgb`/`float`/`spectrum` in [0, 1], or a `bitmap` texture | 1 |
//! | `int_ior` | float > 0, or a name (see [`dielectric`](super::dielectric)) | `polypropylene` (1.49) |
//! | `ext_ior` | float > 0, or a name | `air` (1.000277) |
//! | `nonlinear` | boolean | false |
//!
//! Mitsuba 3's `src/bsdfs/roughplastic.cpp`: the `plastic` model with a
//! rough coat. A microfacet reflection lobe (the coat) plus a diffuse base
//! seen through the rough interface, with the internal scattering between
//! base and coat in closed form. One-sided: black from the back.
//! `alpha_u`/`alpha_v` are refused, as Mitsuba refuses them.
//!
//! # Maths
//!
//! With `eta = int_ior / ext_ior`, `rho` the diffuse reflectance and
//! `h = normalize(wo + wi)`:
//!
//! - coat: `f cos theta_i = R_s F(wo . h, eta) D(h) G(wo, wi, h) / (4 cos theta_o)`
//!   (Walter et al. 2007 eq. 20, [`super::microfacet`]);
//! - base: `f cos theta_i = rho' T(cos theta_o) T(cos theta_i) cos theta_i / (pi eta^2)`
//!   with `rho' = rho / (1 - F_int)` (linear) or `rho / (1 - rho F_int)`
//!   (`nonlinear`).
//!
//! `T(mu)` is the fraction of light arriving at angle `acos mu` that the
//! rough interface transmits, `E_{m ~ D_wo}[(1 - F(wo . m)) G1(wt, m)]`
//! over the visible normals (`wt` refracted about `m`), and
//! `F_int = 2 ∫ R(mu, 1/eta) mu dmu` the hemispherical reflectance of the
//! interface seen from inside, with `R(mu, 1/eta) =
//! E_{m ~ D_wo}[F(wo . m, 1/eta) G1(wr, m)]`. As in Mitsuba, `T` is
//! tabulated at 64 values `mu = 0 .. 1` (clamped at 1e-6) and interpolated
//! linearly; both expectations are Gauss-Legendre quadratures over the
//! visible-normal sampler's unit square (32² nodes for `eta > 1`, 128²
//! otherwise), and `F_int` is the mean over the same 64 `mu` of `2 mu R`.
//! Mitsuba evaluates Beckmann's `G1` with a rational fit; caustica with the
//! exact expression (see [`super::microfacet`]): tables differ by < 0.35%.
//!
//! **Lobe choice** (Mitsuba's `sample()`): with `w_s = mean(R_s) /
//! (mean(rho) + mean(R_s))` and `t = T(cos theta_o)`, the coat is sampled
//! (visible normals, reflected) with probability
//! `P_s = (1 - t) w_s / ((1 - t) w_s + t (1 - w_s))`, the base
//! (cosine-weighted) otherwise; `pdf = P_s p_coat + (1 - P_s) cos theta_i / pi`.

use crate::scene::texture::TexPoint;
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::collections::HashMap;
use std::f32::consts::FRAC_1_PI;
use std::sync::{Mutex, OnceLock};

use super::microfacet::{Microfacet, MicrofacetType};
use super::{fresnel, BsdfSample, Lobe};
use crate::sampling::warp;
use crate::scene::texture::Texture;
use crate::scene::Spectrum;

/// Table size of `T(mu)` (Mitsuba's `MI_ROUGH_TRANSMITTANCE_RES`).
pub const TRANSMITTANCE_RES: usize = 64;

/// Rough plastic.
#[derive(Clone, Debug, PartialEq)]
pub struct RoughPlastic {
    /// `distribution`, `alpha` and `sample_visible` of the coating.
    pub distribution: Microfacet,
    /// `diffuse_reflectance`: albedo of the base.
    pub diffuse_reflectance: Texture,
    /// `specular_reflectance`: factor on the coating's reflection.
    pub specular_reflectance: Texture,
    /// `int_ior / ext_ior`.
    pub eta: f32,
    /// `nonlinear`: let internal scattering darken and saturate the base colour.
    pub nonlinear: bool,
    /// `mean(R_s) / (mean(rho) + mean(R_s))`.
    pub specular_sampling_weight: f32,
    /// `T(mu)` at `mu = i / (RES - 1)`.
    pub external_transmittance: Vec<f32>,
    /// `F_int`.
    pub internal_reflectance: f32,
}

/// `n` Gauss-Legendre nodes and weights on [-1, 1] (Newton iteration on
/// the Legendre recurrence, f64).
pub fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0f64, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            let pn = if n == 0 { 1.0 } else { p1 };
            let pn1 = if n == 0 { 0.0 } else { p0 };
            dp = n as f64 * (x * pn - pn1) / (x * x - 1.0);
            let dx = pn / dp;
            x -= dx;
            if dx.abs() < 1e-15 {
                break;
            }
        }
        out.push((x, 2.0 / ((1.0 - x * x) * dp * dp)));
    }
    out
}

/// Gauss-Legendre rules of [`interface_albedo`], computed once per process.
static GL32: OnceLock<Vec<(f64, f64)>> = OnceLock::new();
static GL128: OnceLock<Vec<(f64, f64)>> = OnceLock::new();

/// The tables `(T(mu), F_int)` already computed, by (distribution, alpha
/// bits, eta bits): scenes repeat the same coat on many BSDFs (the kitchen's
/// 22 `roughplastic`s), and each table costs 1.1M microfacet samples.
type TableKey = (u8, u32, u32);
/// A coat's `(T(mu), F_int)`.
type CoatTable = (Vec<f32>, f32);
static TABLES: OnceLock<Mutex<HashMap<TableKey, CoatTable>>> = OnceLock::new();

/// `T(mu)` at `mu = i / (RES - 1)` and `F_int` for a coat (see the module):
/// rows computed in parallel and summed in order, so the result is the same
/// bits whatever the thread count; memoised in [`TABLES`].
fn coat_tables(kind: MicrofacetType, alpha: f32, eta: f32) -> (Vec<f32>, f32) {
    let key = (kind as u8, alpha.to_bits(), eta.to_bits());
    let tables = TABLES.get_or_init(|| Mutex::new(HashMap::new()));
    if let Some(t) = tables.lock().unwrap_or_else(|e| e.into_inner()).get(&key) {
        return t.clone();
    }
    // The tables always use visible normals (Mitsuba's precomputation).
    let table_md = Microfacet::new(kind, alpha, alpha, true);
    let rows: Vec<(f32, f64)> = (0..TRANSMITTANCE_RES)
        .into_par_iter()
        .map(|i| {
            let mu = (i as f32 / (TRANSMITTANCE_RES - 1) as f32).max(1e-6);
            let wi = Vec3::new((1.0 - mu * mu).max(0.0).sqrt(), 0.0, mu);
            (
                interface_albedo(&table_md, wi, eta, true) as f32,
                interface_albedo(&table_md, wi, 1.0 / eta, false) * mu as f64,
            )
        })
        .collect();
    let ext: Vec<f32> = rows.iter().map(|r| r.0).collect();
    let mut int_sum = 0.0f64;
    for r in &rows {
        int_sum += r.1;
    }
    let t = (ext, (2.0 * int_sum / TRANSMITTANCE_RES as f64) as f32);
    tables
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .insert(key, t.clone());
    t
}

/// `E_{m ~ D_wi}[...]` over the visible-normal sampler's unit square for
/// direction `wi` (`wi.z > 0`): reflection (`transmit = false`, returns
/// `R`) or transmission (`T`) through an interface of relative index `eta`.
pub fn interface_albedo(md: &Microfacet, wi: Vec3, eta: f32, transmit: bool) -> f64 {
    let gl = if eta > 1.0 { &GL32 } else { &GL128 };
    let gl: &[(f64, f64)] = gl.get_or_init(|| gauss_legendre(if eta > 1.0 { 32 } else { 128 }));
    let mut s = 0.0f64;
    for &(x, wx) in gl {
        for &(y, wy) in gl {
            let u = Vec2::new((0.5 * x + 0.5) as f32, (0.5 * y + 0.5) as f32);
            let m = md.sample(wi, u);
            if m == Vec3::ZERO {
                continue;
            }
            let (f, cos_t, _, eta_ti) = fresnel::dielectric(wi.dot(m), eta);
            let v = if transmit {
                let wt = m * (wi.dot(m) * eta_ti + cos_t) - wi * eta_ti;
                if wt.z * wi.z >= 0.0 {
                    0.0
                } else {
                    md.smith_g1(wt, m) * (1.0 - f)
                }
            } else {
                let wr = fresnel::reflect_about(wi, m);
                if wr.z <= 0.0 {
                    0.0
                } else {
                    md.smith_g1(wr, m) * f
                }
            };
            s += v as f64 * wx * wy;
        }
    }
    0.25 * s
}

impl RoughPlastic {
    /// Build from Mitsuba's parameters, precomputing the sampling weight and the
    /// transmittance table `T(mu)` and `F_int` (Mitsuba's `roughplastic.cpp`).
    pub fn new(
        kind: MicrofacetType,
        alpha: f32,
        sample_visible: bool,
        diffuse_reflectance: Texture,
        specular_reflectance: Texture,
        eta: f32,
        nonlinear: bool,
    ) -> RoughPlastic {
        let d = diffuse_reflectance.mean();
        let s = specular_reflectance.mean();
        let w = if d + s > 0.0 { s / (d + s) } else { 0.5 };
        let (ext, internal_reflectance) = coat_tables(kind, alpha, eta);
        RoughPlastic {
            distribution: Microfacet::new(kind, alpha, alpha, sample_visible),
            diffuse_reflectance,
            specular_reflectance,
            eta,
            nonlinear,
            specular_sampling_weight: w,
            external_transmittance: ext,
            internal_reflectance,
        }
    }

    /// `T(mu)` interpolated from the table.
    pub fn transmittance(&self, mu: f32) -> f32 {
        let n = self.external_transmittance.len();
        let x = mu.clamp(0.0, 1.0) * (n - 1) as f32;
        let i = (x as usize).min(n - 2);
        let w = x - i as f32;
        let t = &self.external_transmittance;
        (1.0 - w) * t[i] + w * t[i + 1]
    }

    fn prob_specular(&self, cos_o: f32) -> f32 {
        let t = self.transmittance(cos_o);
        let w = self.specular_sampling_weight;
        let ps = (1.0 - t) * w;
        let pd = t * (1.0 - w);
        if ps + pd > 0.0 {
            ps / (ps + pd)
        } else {
            0.0
        }
    }

    /// `rho'`.
    fn base(&self, uv: TexPoint) -> Spectrum {
        let rho = self.diffuse_reflectance.eval(uv);
        let denom = if self.nonlinear {
            Vec3::ONE - rho * self.internal_reflectance
        } else {
            Vec3::splat(1.0 - self.internal_reflectance)
        };
        rho / denom.max(Vec3::splat(1e-6))
    }

    pub(super) fn eval(&self, wo: Vec3, wi: Vec3, uv: TexPoint) -> Spectrum {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Vec3::ZERO;
        }
        let md = &self.distribution;
        let h = (wo + wi).normalize_or_zero();
        let mut v = Vec3::ZERO;
        if h != Vec3::ZERO {
            let d = md.d(h);
            if d > 0.0 {
                let f = fresnel::dielectric(wo.dot(h), self.eta).0;
                let g = md.g(wo, wi, h);
                v += self.specular_reflectance.eval(uv) * (f * d * g / (4.0 * wo.z));
            }
        }
        let t = self.transmittance(wo.z) * self.transmittance(wi.z);
        v += self.base(uv) * (FRAC_1_PI * wi.z * t / (self.eta * self.eta));
        if v.is_finite() {
            v
        } else {
            Vec3::ZERO
        }
    }

    pub(super) fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        let ps = self.prob_specular(wo.z);
        let md = &self.distribution;
        let h = (wo + wi).normalize_or_zero();
        let spec = if h == Vec3::ZERO {
            0.0
        } else {
            md.reflection_pdf(wo, wi, h)
        };
        let p = ps * spec + (1.0 - ps) * warp::cosine_hemisphere_pdf(wi.z);
        if p.is_finite() {
            p
        } else {
            0.0
        }
    }

    pub(super) fn sample(
        &self,
        wo: Vec3,
        uv: TexPoint,
        u_lobe: f32,
        u: Vec2,
    ) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let ps = self.prob_specular(wo.z);
        let (wi, lobe) = if u_lobe < ps {
            let m = self.distribution.sample(wo, u);
            if m == Vec3::ZERO {
                return None;
            }
            (
                fresnel::reflect_about(wo, m).normalize_or_zero(),
                Lobe::GlossyReflection,
            )
        } else {
            (
                warp::square_to_cosine_hemisphere(u),
                Lobe::DiffuseReflection,
            )
        };
        if wi.z <= 0.0 {
            return None;
        }
        let pdf = self.pdf(wo, wi);
        if !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        let weight = self.eval(wo, wi, uv) / pdf;
        weight.is_finite().then_some(BsdfSample {
            wi,
            weight,
            pdf,
            delta: false,
            lobe,
            eta: 1.0,
            null: false,
        })
    }

    /// `R_s (1 - T(cos theta_o)) + rho' T(cos theta_o) (1 - F_dr(eta)) /
    /// eta^2`: the coat's reflectance and the base seen through it (an
    /// estimate, exact as alpha -> 0).
    pub(super) fn albedo(&self, wo: Vec3, uv: TexPoint) -> Spectrum {
        if wo.z <= 0.0 {
            return Vec3::ZERO;
        }
        let t = self.transmittance(wo.z);
        let fdr_ext = fresnel::diffuse_reflectance(self.eta);
        self.specular_reflectance.eval(uv) * (1.0 - t)
            + self.base(uv) * (t * (1.0 - fdr_ext) / (self.eta * self.eta))
    }
}
