//! # `pplastic`: polarized plastic, evaluated without polarization
//!
//! ```xml
//! <bsdf type="pplastic">
//!     <rgb name="diffuse_reflectance" value="0.05, 0.03, 0.1"/>
//!     <float name="alpha" value="0.06"/>
//! </bsdf>
//! ```
//!
//! | Parameter | Type | Default |
//! |---|---|---|
//! | `diffuse_reflectance` | `rgb`/`float`/`spectrum` in [0, 1], or a texture | 0.5 |
//! | `specular_reflectance` | `rgb`/`float`/`spectrum` in [0, 1], or a texture | 1 |
//! | `int_ior` | float > 0, or a name (see [`dielectric`](super::dielectric)) | `polypropylene` (1.49) |
//! | `ext_ior` | float > 0, or a name | `air` (1.000277) |
//! | `eta` | float > 0: `int_ior / ext_ior` directly (not with `int_ior`) | |
//! | `distribution` | string: `beckmann` or `ggx` (any letter case) | `beckmann`, as in Mitsuba 3 |
//! | `alpha` | float >= 0, or texture | 0.1 |
//! | `alpha_u`, `alpha_v` | float >= 0 or texture, both or neither, not with `alpha` | `alpha` |
//! | `sample_visible` | boolean | true |
//!
//! Mitsuba 3's `src/bsdfs/pplastic.cpp` (after Baek et al. 2018,
//! "Simultaneous Acquisition of Polarimetric SVBRDF and Normals", ACM TOG
//! 37(6)) in its non-polarized variants, which is all caustica renders: an
//! ad-hoc sum of a rough microfacet reflection and a Lambertian base
//! attenuated by two smooth refractions. Unlike `roughplastic` there is no
//! internal scattering and no rough transmittance table; the model is not
//! energy conserving (it loses energy) but never creates any. One-sided:
//! black from the back. Mitsuba's `eta` may be a texture; here it is a
//! float. `int_ior == ext_ior` is refused, as in Mitsuba.
//!
//! # Maths
//!
//! With `eta = int_ior / ext_ior`, `F(cos, eta)` the unpolarized dielectric
//! Fresnel reflectance ([`super::fresnel::dielectric`]), `h =
//! normalize(wo + wi)`, `D` and `G = G1(wo, h) G1(wi, h)` of
//! [`super::microfacet`]:
//!
//! `f cos theta_i = R_s F(wo . h) D(h) G / (4 cos theta_o)
//!                + rho (1 - F(cos theta_o)) (1 - F(cos theta_i)) cos theta_i / pi`
//!
//! (`wo` toward the viewer, Mitsuba's `si.wi`). Both terms are symmetric in
//! `wo`, `wi` once divided by `cos theta_i`: the BSDF is reciprocal.
//!
//! **Sampling** (Mitsuba's `sample()`): with the constant
//! `w_s = mean(R_s) / (mean(rho) + mean(R_s))` (`mean(R_s) = 1` when
//! `specular_reflectance` is absent), the specular lobe is chosen with
//! probability `w_s` (a microfacet normal, visible normals by default, and
//! a reflection), the cosine-weighted base otherwise;
//! `pdf = w_s p_spec + (1 - w_s) cos theta_i / pi` with
//! `p_spec = D(h) G1(wo, h) / (4 cos theta_o)` (visible normals) or
//! `D(h) cos theta_h / (4 wi . h)`, zero unless `wo . h > 0` and `wi . h > 0`.

use crate::scene::texture::TexPoint;
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

use super::microfacet::{AlphaTexture, Microfacet};
use super::{fresnel, BsdfSample, Lobe};
use crate::sampling::warp;
use crate::scene::texture::Texture;
use crate::scene::Spectrum;

/// Polarized plastic (unpolarized evaluation).
#[derive(Clone, Debug, PartialEq)]
pub struct PPlastic {
    /// `distribution`, `alpha` (or `alpha_u`, `alpha_v`) and `sample_visible` of the coating.
    pub distribution: Microfacet,
    /// Textured roughness: replaces `distribution`'s roughness per point.
    pub alpha_texture: Option<AlphaTexture>,
    /// `diffuse_reflectance`: albedo of the base.
    pub diffuse_reflectance: Texture,
    /// `specular_reflectance`: factor on the coating's reflection.
    pub specular_reflectance: Texture,
    /// `int_ior / ext_ior`.
    pub eta: f32,
    /// `mean(R_s) / (mean(rho) + mean(R_s))`.
    pub specular_sampling_weight: f32,
}

impl PPlastic {
    /// Build from Mitsuba's parameters, precomputing the specular sampling weight.
    pub fn new(
        distribution: Microfacet,
        alpha_texture: Option<AlphaTexture>,
        diffuse_reflectance: Texture,
        specular_reflectance: Texture,
        eta: f32,
    ) -> PPlastic {
        let d = diffuse_reflectance.mean();
        let s = specular_reflectance.mean();
        let w = if d + s > 0.0 { s / (d + s) } else { 0.5 };
        PPlastic {
            distribution,
            alpha_texture,
            diffuse_reflectance,
            specular_reflectance,
            eta,
            specular_sampling_weight: w,
        }
    }

    /// Whether the roughness differs along tangent and bitangent.
    pub fn is_anisotropic(&self) -> bool {
        self.distribution.alpha_u != self.distribution.alpha_v
            || self.alpha_texture.as_ref().is_some_and(|t| t.u != t.v)
    }

    /// The distribution at `uv`.
    #[inline]
    pub fn distribution_at(&self, uv: TexPoint) -> Microfacet {
        match &self.alpha_texture {
            None => self.distribution,
            Some(t) => t.at(&self.distribution, uv),
        }
    }

    pub(super) fn eval(&self, wo: Vec3, wi: Vec3, uv: TexPoint) -> Spectrum {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Vec3::ZERO;
        }
        let md = self.distribution_at(uv);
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
        let to = 1.0 - fresnel::dielectric(wo.z, self.eta).0;
        let ti = 1.0 - fresnel::dielectric(wi.z, self.eta).0;
        v += self.diffuse_reflectance.eval(uv) * (to * ti * wi.z * FRAC_1_PI);
        if v.is_finite() {
            v
        } else {
            Vec3::ZERO
        }
    }

    pub(super) fn pdf(&self, wo: Vec3, wi: Vec3, uv: TexPoint) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        let ps = self.specular_sampling_weight;
        let md = self.distribution_at(uv);
        let h = (wo + wi).normalize_or_zero();
        let spec = if h == Vec3::ZERO || wo.dot(h) <= 0.0 || wi.dot(h) <= 0.0 {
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
        let (wi, lobe) = if u_lobe < self.specular_sampling_weight {
            let m = self.distribution_at(uv).sample(wo, u);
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
        let pdf = self.pdf(wo, wi, uv);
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

    /// `R_s F(cos theta_o) + rho (1 - F(cos theta_o)) (1 - F_dr(eta))`:
    /// the smooth-surface reflectance of the coat (an estimate; the rough
    /// lobe loses some to masking) plus the base's exact directional albedo
    /// (`F_dr` the external hemispherical Fresnel reflectance).
    pub(super) fn albedo(&self, wo: Vec3, uv: TexPoint) -> Spectrum {
        if wo.z <= 0.0 {
            return Vec3::ZERO;
        }
        let fo = fresnel::dielectric(wo.z, self.eta).0;
        let fdr = fresnel::diffuse_reflectance(self.eta);
        self.specular_reflectance.eval(uv) * fo
            + self.diffuse_reflectance.eval(uv) * ((1.0 - fo) * (1.0 - fdr))
    }
}
