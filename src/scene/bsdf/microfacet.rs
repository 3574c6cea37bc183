//! Microfacet distributions (Beckmann and GGX / Trowbridge-Reitz), Smith's
//! masking function, and sampling of normals, as Mitsuba 3's
//! `include/mitsuba/render/microfacet.h` defines them.
//!
//! All vectors are in the local shading frame; `wo` is the direction toward
//! the viewer (Mitsuba's `si.wi`).
//!
//! # Equations
//!
//! With `x_a = m.x / alpha_u`, `y_a = m.y / alpha_v` (anisotropic roughness
//! along the tangent `s` and bitangent `t`):
//!
//! - **Beckmann** (Walter et al. 2007, "Microfacet Models for Refraction
//!   through Rough Surfaces", eq. 25, anisotropic form):
//!   `D(m) = exp(-(x_a^2 + y_a^2) / cos^2) / (pi alpha_u alpha_v cos^4)`.
//! - **GGX** (Walter et al. 2007, eq. 33; Heitz 2014 eq. 85 anisotropic):
//!   `D(m) = 1 / (pi alpha_u alpha_v (x_a^2 + y_a^2 + m.z^2)^2)`.
//! - **Smith masking** `G1(v, m)` for the uncorrelated (separable) model
//!   `G = G1(wo, m) G1(wi, m)` (Walter et al. eq. 23), with
//!   `a^2 = 1 / (alpha_v(v)^2 tan^2 theta_v)` where
//!   `alpha_v(v)^2 tan^2 = (alpha_u^2 v.x^2 + alpha_v^2 v.y^2) / v.z^2`:
//!   GGX `G1 = 2 / (1 + sqrt(1 + alpha^2 tan^2))` (Walter eq. 34); Beckmann
//!   `G1 = 1 / (1 + Lambda(a))`, `Lambda(a) = (erf(a) - 1)/2 +
//!   exp(-a^2) / (2 a sqrt(pi))` (Walter eq. 27's exact form; Heitz 2014,
//!   "Understanding the Masking-Shadowing Function", eq. 72). `G1 = 0` where
//!   `v` sees the back of the microfacet (`(v . m) v.z <= 0`).
//!
//!   **Difference from Mitsuba**: Mitsuba 3 evaluates the Beckmann `G1` with
//!   the rational fit `(3.535 a + 2.181 a^2) / (1 + 2.276 a + 2.577 a^2)`
//!   (1 for `a >= 1.6`, < 0.35% relative error). Its visible-normal sampler
//!   draws from the exact distribution, so with the fit `pdf` no longer
//!   matches the samples (a chi-square test with 10^5 samples at grazing
//!   incidence detects the 0.3% gap); caustica uses the exact form for both,
//!   which changes Beckmann values by at most 0.35%.
//! - **Visible normals** (Heitz and d'Eon 2014): density
//!   `D_wo(m) = G1(wo, m) max(0, wo . m) D(m) / cos theta_o`, sampled by
//!   - GGX: Heitz 2018, "Sampling the GGX Distribution of Visible Normals",
//!     JCGT 7(4): stretch `wo` to the unit-roughness configuration, sample a
//!     point on the projected hemisphere (a disk split in two halves, the far
//!     half squashed by `(1 + cos theta)/2`), lift it to the hemisphere and
//!     unstretch. Exact.
//!   - Beckmann: Jakob 2014, "An Improved Visible Normal Sampling Routine for
//!     the Beckmann Distribution" (Mitsuba's `sample_visible_11`): invert the
//!     slope CDF in the erf domain with three Newton steps, then
//!     `slope_y = erfinv(2 u_2 - 1)`.
//! - **All normals** (`sample_visible = false`): density `D(m) cos theta_m`
//!   (Walter et al. eq. 28, 35-36).
//!
//! Roughness is clamped below at `1e-4`, as in Mitsuba (`configure()`), so
//! the model stays finite as `alpha -> 0`.

use crate::scene::texture::TexPoint;
use glam::{Vec2, Vec3};

use crate::scene::texture::Texture;
use std::f32::consts::PI;

/// Microfacet normal distribution.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MicrofacetType {
    /// Beckmann (Walter et al. 2007, eq. 25).
    Beckmann,
    /// GGX / Trowbridge-Reitz (Walter et al. 2007, eq. 33).
    Ggx,
}

/// The smallest roughness used (Mitsuba's clamp).
pub const MIN_ALPHA: f32 = 1e-4;

/// A distribution with its roughness.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Microfacet {
    /// Which normal distribution.
    pub kind: MicrofacetType,
    /// Roughness along the tangent `s`.
    pub alpha_u: f32,
    /// Roughness along the bitangent `t`.
    pub alpha_v: f32,
    /// Sample visible normals (Heitz and d'Eon 2014) instead of `D(m) cos theta_m`.
    pub sample_visible: bool,
}

/// Roughness given as textures (Mitsuba 3's `roughconductor` and
/// `roughdielectric` read `alpha`, `alpha_u` and `alpha_v` with
/// `get_unbounded_texture` and evaluate them with `eval_1` at each
/// interaction ([`Texture::eval_1`]: the value of a grey texture, the
/// luminance of an RGB one).
/// The distribution at `uv` is [`Microfacet::new`] of those values, so
/// Mitsuba's clamp to [`MIN_ALPHA`] applies per point.
#[derive(Clone, Debug, PartialEq)]
pub struct AlphaTexture {
    /// `alpha_u` (or `alpha`) as a texture.
    pub u: Texture,
    /// `alpha_v` (or `alpha`) as a texture.
    pub v: Texture,
}

impl AlphaTexture {
    /// `base` (kind, `sample_visible`) with the roughness looked up at `uv`.
    #[inline]
    pub fn at(&self, base: &Microfacet, uv: TexPoint) -> Microfacet {
        Microfacet::new(
            base.kind,
            self.u.eval_1(uv),
            self.v.eval_1(uv),
            base.sample_visible,
        )
    }
}

const INV_SQRT_PI: f32 = 0.564_189_6;

/// `erf(x)` (Abramowitz and Stegun 7.1.26, absolute error below 1.5e-7).
pub fn erf(x: f32) -> f32 {
    let t = 1.0 / (1.0 + 0.327_591_1 * x.abs());
    let y = 1.0
        - (((((1.061_405_4 * t - 1.453_152_1) * t) + 1.421_413_7) * t - 0.284_496_74) * t
            + 0.254_829_6)
            * t
            * (-x * x).exp();
    y.copysign(x)
}

/// Inverse of `erf` on (-1, 1) (Giles 2010, "Approximating the erfinv
/// function", single-precision version; relative error about 1e-7 before
/// rounding). Arguments outside (-1, 1) are clamped just inside.
#[allow(clippy::excessive_precision)] // Giles' published coefficients
pub fn erfinv(x: f32) -> f32 {
    let x = x.clamp(-1.0 + 1e-7, 1.0 - 1e-7);
    let mut w = -((1.0 - x) * (1.0 + x)).ln();
    let p;
    if w < 5.0 {
        w -= 2.5;
        let mut q = 2.810_226_4e-8;
        q = 3.432_739_4e-7 + q * w;
        q = -3.523_387_7e-6 + q * w;
        q = -4.391_506_5e-6 + q * w;
        q = 0.000_218_580_87 + q * w;
        q = -0.001_253_725 + q * w;
        q = -0.004_177_681_6 + q * w;
        q = 0.246_640_73 + q * w;
        q = 1.501_409_4 + q * w;
        p = q;
    } else {
        w = w.sqrt() - 3.0;
        let mut q = -0.000_200_214_26;
        q = 0.000_100_950_56 + q * w;
        q = 0.001_349_343_2 + q * w;
        q = -0.003_673_428_4 + q * w;
        q = 0.005_739_507_7 + q * w;
        q = -0.007_622_461 + q * w;
        q = 0.009_438_870_5 + q * w;
        q = 1.001_674_1 + q * w;
        q = 2.832_976_8 + q * w;
        p = q;
    }
    p * x
}

impl Microfacet {
    /// A distribution with both roughnesses clamped to at least [`MIN_ALPHA`].
    pub fn new(kind: MicrofacetType, alpha_u: f32, alpha_v: f32, sample_visible: bool) -> Self {
        Microfacet {
            kind,
            alpha_u: alpha_u.max(MIN_ALPHA),
            alpha_v: alpha_v.max(MIN_ALPHA),
            sample_visible,
        }
    }

    /// `D(m)`; 0 where `D cos theta_m <= 1e-20` (Mitsuba's guard).
    pub fn d(&self, m: Vec3) -> f32 {
        let (au, av) = (self.alpha_u, self.alpha_v);
        let c = m.z;
        let c2 = c * c;
        let r = match self.kind {
            MicrofacetType::Beckmann => {
                let e = ((m.x / au).powi(2) + (m.y / av).powi(2)) / c2;
                (-e).exp() / (PI * au * av * c2 * c2)
            }
            MicrofacetType::Ggx => {
                let s = (m.x / au).powi(2) + (m.y / av).powi(2) + c2;
                1.0 / (PI * au * av * s * s)
            }
        };
        if r * c > 1e-20 && r.is_finite() {
            r
        } else {
            0.0
        }
    }

    /// Smith's masking function for one direction.
    pub fn smith_g1(&self, v: Vec3, m: Vec3) -> f32 {
        if v.dot(m) * v.z <= 0.0 {
            return 0.0;
        }
        let xy = (self.alpha_u * v.x).powi(2) + (self.alpha_v * v.y).powi(2);
        if xy == 0.0 {
            return 1.0;
        }
        let t2 = xy / (v.z * v.z);
        match self.kind {
            MicrofacetType::Beckmann => {
                // Lambda(a) = (erf(a) - 1)/2 + exp(-a^2) / (2 a sqrt(pi)).
                let a = 1.0 / t2.sqrt();
                let lambda = 0.5 * (erf(a) - 1.0) + (-a * a).exp() * (0.5 * INV_SQRT_PI) / a;
                1.0 / (1.0 + lambda.max(0.0))
            }
            MicrofacetType::Ggx => 2.0 / (1.0 + (1.0 + t2).sqrt()),
        }
    }

    /// Separable shadowing-masking `G1(wo, m) G1(wi, m)`.
    pub fn g(&self, wo: Vec3, wi: Vec3, m: Vec3) -> f32 {
        self.smith_g1(wo, m) * self.smith_g1(wi, m)
    }

    /// Density of [`Microfacet::sample`] over normals (per steradian of `m`).
    pub fn pdf(&self, wo: Vec3, m: Vec3) -> f32 {
        let d = self.d(m);
        if self.sample_visible {
            if wo.z <= 0.0 {
                return 0.0;
            }
            d * self.smith_g1(wo, m) * wo.dot(m).abs() / wo.z
        } else {
            d * m.z
        }
    }

    /// Density of the reflected direction `wi = reflect(wo, h)` per steradian
    /// of `wi` (Walter et al. 2007, eq. 14: `p(m) / (4 |wi . h|)`); with
    /// visible normals `p(m) = D G1(wo) (wo . h) / cos theta_o` and the `wo . h`
    /// cancels (`wi . h = wo . h` for a reflection), leaving `D G1 / (4 cos theta_o)`.
    pub fn reflection_pdf(&self, wo: Vec3, wi: Vec3, h: Vec3) -> f32 {
        if self.sample_visible {
            self.d(h) * self.smith_g1(wo, h) / (4.0 * wo.z)
        } else {
            self.pdf(wo, h) / (4.0 * wi.dot(h))
        }
    }

    /// A microfacet normal for viewing direction `wo` (`wo.z > 0`).
    pub fn sample(&self, wo: Vec3, u: Vec2) -> Vec3 {
        if !self.sample_visible {
            return self.sample_all(u);
        }
        match self.kind {
            MicrofacetType::Ggx => self.sample_ggx_vndf(wo, u),
            MicrofacetType::Beckmann => self.sample_beckmann_vndf(wo, u),
        }
    }

    /// Heitz 2018 (JCGT 7(4)), listing 1.
    fn sample_ggx_vndf(&self, wo: Vec3, u: Vec2) -> Vec3 {
        let (au, av) = (self.alpha_u, self.alpha_v);
        // Section 3.2: the view direction in the hemisphere configuration.
        let vh = Vec3::new(au * wo.x, av * wo.y, wo.z).normalize();
        // Section 4.1: orthonormal basis around vh.
        let lensq = vh.x * vh.x + vh.y * vh.y;
        let t1 = if lensq > 0.0 {
            Vec3::new(-vh.y, vh.x, 0.0) / lensq.sqrt()
        } else {
            Vec3::X
        };
        let t2 = vh.cross(t1);
        // Section 4.2: parameterisation of the projected area.
        let r = u.x.sqrt();
        let phi = 2.0 * PI * u.y;
        let p1 = r * phi.cos();
        let s = 0.5 * (1.0 + vh.z);
        let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * (r * phi.sin());
        // Section 4.3: reprojection onto the hemisphere.
        let nh = p1 * t1 + p2 * t2 + (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt() * vh;
        // Section 3.4: back to the ellipsoid configuration.
        Vec3::new(au * nh.x, av * nh.y, nh.z.max(0.0)).normalize_or_zero()
    }

    /// Jakob 2014 / Mitsuba 3 `sample_visible_11` for Beckmann, with
    /// Mitsuba's stretch-rotate-unstretch around it (Heitz and d'Eon 2014,
    /// algorithm 1).
    fn sample_beckmann_vndf(&self, wo: Vec3, u: Vec2) -> Vec3 {
        let (au, av) = (self.alpha_u, self.alpha_v);
        let wp = Vec3::new(au * wo.x, av * wo.y, wo.z).normalize();
        let sin2 = 1.0 - wp.z * wp.z;
        let (sin_phi, cos_phi) = if sin2 <= 4.0 * f32::EPSILON {
            (0.0, 1.0)
        } else {
            let inv = 1.0 / sin2.sqrt();
            ((wp.y * inv).clamp(-1.0, 1.0), (wp.x * inv).clamp(-1.0, 1.0))
        };
        let cos_i = wp.z;
        let tan_i = (1.0 - cos_i * cos_i).max(0.0).sqrt() / cos_i;
        let cot_i = 1.0 / tan_i;
        let maxval = erf(cot_i);
        let ux = u.x.clamp(1e-6, 1.0 - 1e-6);
        let uy = u.y.clamp(1e-6, 1.0 - 1e-6);
        // Initial guess: the analytic solution for theta_i = pi/2.
        let mut x = maxval - (maxval + 1.0) * erf((-ux.ln()).sqrt());
        // The CDF of the slope x (in the erf domain), normalised.
        let target = ux * (1.0 + maxval + INV_SQRT_PI * tan_i * (-cot_i * cot_i).exp());
        for _ in 0..3 {
            let slope = erfinv(x);
            let value = 1.0 + x + INV_SQRT_PI * tan_i * (-slope * slope).exp() - target;
            let deriv = 1.0 - slope * tan_i;
            let step = value / deriv;
            if step.is_finite() {
                x -= step;
            }
            x = x.clamp(-1.0 + 1e-7, 1.0 - 1e-7);
        }
        let sx = erfinv(x);
        let sy = erfinv(2.0 * uy - 1.0);
        // Rotate and unstretch the slopes.
        let mx = (cos_phi * sx - sin_phi * sy) * au;
        let my = (sin_phi * sx + cos_phi * sy) * av;
        Vec3::new(-mx, -my, 1.0).normalize_or_zero()
    }

    /// Sampling `D(m) cos theta_m` (Walter et al. 2007, eq. 28 and 35-36;
    /// Mitsuba's anisotropic azimuth).
    fn sample_all(&self, u: Vec2) -> Vec3 {
        let (au, av) = (self.alpha_u, self.alpha_v);
        let (sin_phi, cos_phi, alpha2) = if au == av {
            let phi = 2.0 * PI * u.y;
            (phi.sin(), phi.cos(), au * au)
        } else {
            let tmp = (av / au) * (2.0 * PI * u.y).tan();
            let c = (1.0 / (tmp * tmp + 1.0).sqrt()).copysign((u.y - 0.5).abs() - 0.25);
            let s = c * tmp;
            (s, c, 1.0 / ((c / au).powi(2) + (s / av).powi(2)))
        };
        let cos_theta = match self.kind {
            MicrofacetType::Beckmann => 1.0 / (1.0 - alpha2 * (1.0 - u.x).ln()).sqrt(),
            MicrofacetType::Ggx => {
                let t2 = alpha2 * u.x / (1.0 - u.x);
                1.0 / (1.0 + t2).sqrt()
            }
        };
        let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
        Vec3::new(cos_phi * sin_theta, sin_phi * sin_theta, cos_theta)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Sampler;

    #[test]
    fn erf_and_erfinv() {
        // erf(0.5) = 0.5204998778, erf(1) = 0.8427007929, erf(2) = 0.995322265.
        for (x, e) in [
            (0.5f32, 0.520_499_9f32),
            (1.0, 0.842_700_8),
            (2.0, 0.995_322_3),
            (-1.0, -0.842_700_8),
        ] {
            assert!((erf(x) - e).abs() < 3e-7, "erf({x}) = {}", erf(x));
        }
        for i in -99..100 {
            let y = i as f32 / 100.0;
            let x = erfinv(y);
            assert!((erf(x) - y).abs() < 2e-6, "erf(erfinv({y})) = {}", erf(x));
        }
        assert!(erfinv(1.0).is_finite() && erfinv(-2.0).is_finite());
    }

    /// `∫ D(m) cos theta_m dm = 1` (projected area normalisation), and
    /// `∫ D_wo(m) dm = 1` for visible normals, by stratified quadrature over
    /// the hemisphere in (cos theta, phi) with the peak resolved by a
    /// cos-theta substitution.
    #[test]
    fn distributions_are_normalised() {
        for kind in [MicrofacetType::Ggx, MicrofacetType::Beckmann] {
            for (au, av) in [(0.1f32, 0.1f32), (0.5, 0.5), (1.0, 1.0), (0.2, 0.6)] {
                let mf = Microfacet::new(kind, au, av, true);
                let wo = Vec3::new(0.5, 0.2, 0.7).normalize();
                let (n_t, n_p) = (2000, 256);
                let (mut s_proj, mut s_vis) = (0.0f64, 0.0f64);
                for i in 0..n_t {
                    // theta = (pi/2) t^2 concentrates nodes near the pole.
                    let t = (i as f64 + 0.5) / n_t as f64;
                    let theta = std::f64::consts::FRAC_PI_2 * t * t;
                    let dtheta = std::f64::consts::PI * t / n_t as f64;
                    for j in 0..n_p {
                        let phi = 2.0 * std::f64::consts::PI * (j as f64 + 0.5) / n_p as f64;
                        let m = Vec3::new(
                            (theta.sin() * phi.cos()) as f32,
                            (theta.sin() * phi.sin()) as f32,
                            theta.cos() as f32,
                        );
                        let dw = theta.sin() * dtheta * 2.0 * std::f64::consts::PI / n_p as f64;
                        s_proj += (mf.d(m) * m.z) as f64 * dw;
                        s_vis += mf.pdf(wo, m) as f64 * dw;
                    }
                }
                assert!((s_proj - 1.0).abs() < 2e-3, "{kind:?} {au},{av}: {s_proj}");
                assert!((s_vis - 1.0).abs() < 2e-3, "{kind:?} {au},{av}: {s_vis}");
            }
        }
    }

    #[test]
    fn samples_are_finite_for_all_roughness() {
        for kind in [MicrofacetType::Ggx, MicrofacetType::Beckmann] {
            for alpha in [1e-6f32, 1e-4, 1e-3, 0.05, 0.5, 1.0] {
                for visible in [true, false] {
                    let mf = Microfacet::new(kind, alpha, alpha * 0.7, visible);
                    for (k, cz) in [1.0f32, 0.5, 1e-3].iter().enumerate() {
                        let wo = Vec3::new((1.0 - cz * cz).sqrt(), 0.0, *cz);
                        for i in 0..2000 {
                            let mut s = Sampler::new(11, i, k as u64);
                            let m = mf.sample(wo, s.next_2d());
                            assert!(m.is_finite(), "{kind:?} {alpha} {wo} {m}");
                            let p = mf.pdf(wo, m);
                            assert!(p.is_finite() && p >= 0.0);
                        }
                    }
                }
            }
        }
    }
}
