//! # `plastic`: smooth plastic (dielectric coating over a diffuse base)
//!
//! ```xml
//! <bsdf type="plastic">
//!     <rgb name="diffuse_reflectance" value="0.1, 0.27, 0.36"/>
//!     <float name="int_ior" value="1.9"/>
//! </bsdf>
//! ```
//!
//! | Parameter | Type | Default |
//! |---|---|---|
//! | `diffuse_reflectance` | `rgb`/`float`/`spectrum` in [0, 1], or a `bitmap` texture | 0.5 |
//! | `specular_reflectance` | `rgb`/`float`/`spectrum` in [0, 1], or a `bitmap` texture | 1 |
//! | `int_ior` | float > 0, or a name (see [`dielectric`](super::dielectric)) | `polypropylene` (1.49) |
//! | `ext_ior` | float > 0, or a name | `air` (1.000277) |
//! | `nonlinear` | boolean | false |
//!
//! A diffuse base under a smooth dielectric coat (Mitsuba 3
//! `src/bsdfs/plastic.cpp`; Weidlich and Wilkie 2007): light is reflected
//! specularly at the coat with the Fresnel reflectance, or enters it, scatters
//! diffusely at the base, possibly many times between base and coat, and
//! leaves through the coat. The internal scattering is accounted for in closed
//! form. By default the diffuse colour is kept as given (`nonlinear = false`);
//! `nonlinear = true` lets internal scattering darken and saturate it, as
//! varnish does to wood. One-sided: black from the back.
//!
//! # Maths
//!
//! With `eta = int_ior / ext_ior`, `F(c) = F(c, eta)` the dielectric Fresnel
//! reflectance ([`super::fresnel::dielectric`]), `rho` the diffuse
//! reflectance, and the hemispherical Fresnel reflectance of the coat seen
//! from inside `F_dr,int = F_dr(1/eta)` ([`super::fresnel::diffuse_reflectance`]):
//!
//! - specular coat (a Dirac delta): `R_s F(cos theta_o)` in the mirror
//!   direction;
//! - diffuse part:
//!   `f(wo, wi) = rho' (1 - F(cos theta_o)) (1 - F(cos theta_i)) / (pi eta^2)`
//!   with `rho' = rho / (1 - F_dr,int)` (linear) or
//!   `rho' = rho / (1 - rho F_dr,int)` (`nonlinear`): light transmitted into
//!   the coat (`1 - F_i`), radiance compressed by `1/eta^2` on the way in and
//!   out, the geometric series of internal bounces `sum (rho F_dr,int)^n`, and
//!   transmission out (`1 - F_o`) (Mitsuba's `eval()`, Jensen et al. 2001 for
//!   `F_dr`). The diffuse part is symmetric in `wo` and `wi`: reciprocal.
//!
//! **Lobe choice** (Mitsuba's `sample()`): with the sampling weight
//! `w_s = mean(R_s) / (mean(rho) + mean(R_s))` (texture means,
//! [`crate::scene::texture::Texture::mean`]), the coat is chosen with
//! probability `P_s = F_o w_s / (F_o w_s + (1 - F_o)(1 - w_s))` and the base
//! with `P_d = 1 - P_s` (the seed's `w1 f_d + w2 f_s` component choice). The
//! coat's weight is `R_s F_o / P_s`; the base samples the cosine-weighted
//! hemisphere, `pdf = P_d cos theta_i / pi`, weight `f cos / pdf`.
//!
//! The albedo estimate is `R_s F_o + rho' (1 - F_o)(1 - F_dr,ext) / eta^2`
//! with `F_dr,ext = F_dr(eta)`: the exact integral of the model over `wi`.

use crate::scene::texture::TexPoint;
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

use super::{fresnel, BsdfSample, Lobe};
use crate::sampling::warp;
use crate::scene::texture::Texture;
use crate::scene::Spectrum;

/// Smooth plastic.
#[derive(Clone, Debug, PartialEq)]
pub struct Plastic {
    /// `diffuse_reflectance`: albedo of the base.
    pub diffuse_reflectance: Texture,
    /// `specular_reflectance`: factor on the coating's reflection.
    pub specular_reflectance: Texture,
    /// `int_ior / ext_ior`.
    pub eta: f32,
    /// `nonlinear`: let internal scattering darken and saturate the base colour.
    pub nonlinear: bool,
    /// `F_dr(1 / eta)`.
    pub fdr_int: f32,
    /// `F_dr(eta)`.
    pub fdr_ext: f32,
    /// `mean(R_s) / (mean(rho) + mean(R_s))`.
    pub specular_sampling_weight: f32,
}

impl Plastic {
    /// Build from Mitsuba's parameters, precomputing the diffuse Fresnel
    /// reflectances and the specular sampling weight (Mitsuba's `plastic.cpp`).
    pub fn new(
        diffuse_reflectance: Texture,
        specular_reflectance: Texture,
        eta: f32,
        nonlinear: bool,
    ) -> Plastic {
        let d = diffuse_reflectance.mean();
        let s = specular_reflectance.mean();
        let w = if d + s > 0.0 { s / (d + s) } else { 0.5 };
        Plastic {
            diffuse_reflectance,
            specular_reflectance,
            eta,
            nonlinear,
            fdr_int: fresnel::diffuse_reflectance(1.0 / eta),
            fdr_ext: fresnel::diffuse_reflectance(eta),
            specular_sampling_weight: w,
        }
    }

    /// `rho'`: the base reflectance with the internal bounces.
    fn base(&self, uv: TexPoint) -> Spectrum {
        let rho = self.diffuse_reflectance.eval(uv);
        let denom = if self.nonlinear {
            Vec3::ONE - rho * self.fdr_int
        } else {
            Vec3::splat(1.0 - self.fdr_int)
        };
        rho / denom.max(Vec3::splat(1e-6))
    }

    /// Probability of sampling the specular coat given `F_o`.
    fn prob_specular(&self, f_o: f32) -> f32 {
        let w = self.specular_sampling_weight;
        let ps = f_o * w;
        let pd = (1.0 - f_o) * (1.0 - w);
        if ps + pd > 0.0 {
            ps / (ps + pd)
        } else {
            0.0
        }
    }

    pub(super) fn eval(&self, wo: Vec3, wi: Vec3, uv: TexPoint) -> Spectrum {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Vec3::ZERO;
        }
        let f_o = fresnel::dielectric(wo.z, self.eta).0;
        let f_i = fresnel::dielectric(wi.z, self.eta).0;
        self.base(uv) * (FRAC_1_PI * wi.z * (1.0 - f_o) * (1.0 - f_i) / (self.eta * self.eta))
    }

    pub(super) fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        let f_o = fresnel::dielectric(wo.z, self.eta).0;
        (1.0 - self.prob_specular(f_o)) * warp::cosine_hemisphere_pdf(wi.z)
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
        let f_o = fresnel::dielectric(wo.z, self.eta).0;
        let ps = self.prob_specular(f_o);
        if u_lobe < ps {
            return Some(BsdfSample {
                wi: fresnel::reflect(wo),
                weight: self.specular_reflectance.eval(uv) * (f_o / ps),
                pdf: ps,
                delta: true,
                lobe: Lobe::SpecularReflection,
                eta: 1.0,
                null: false,
            });
        }
        let wi = warp::square_to_cosine_hemisphere(u);
        let pdf = (1.0 - ps) * warp::cosine_hemisphere_pdf(wi.z);
        if !(pdf > 0.0) {
            return None;
        }
        let weight = self.eval(wo, wi, uv) / pdf;
        weight.is_finite().then_some(BsdfSample {
            wi,
            weight,
            pdf,
            delta: false,
            lobe: Lobe::DiffuseReflection,
            eta: 1.0,
            null: false,
        })
    }

    pub(super) fn albedo(&self, wo: Vec3, uv: TexPoint) -> Spectrum {
        if wo.z <= 0.0 {
            return Vec3::ZERO;
        }
        let f_o = fresnel::dielectric(wo.z, self.eta).0;
        self.specular_reflectance.eval(uv) * f_o
            + self.base(uv) * ((1.0 - f_o) * (1.0 - self.fdr_ext) / (self.eta * self.eta))
    }
}
