//! # `roughconductor`: rough conductor (microfacet metal)
//!
//! ```xml
//! <bsdf type="roughconductor">
//!     <string name="distribution" value="ggx"/>
//!     <float name="alpha_u" value="0.05"/>
//!     <float name="alpha_v" value="0.3"/>
//!     <rgb name="eta" value="1.66, 0.88, 0.52"/>
//!     <rgb name="k" value="9.22, 6.27, 4.84"/>
//! </bsdf>
//! ```
//!
//! | Parameter | Type | Default |
//! |---|---|---|
//! | `distribution` | string: `beckmann` or `ggx` (any letter case) | `beckmann`, as in Mitsuba 3 |
//! | `alpha` | float >= 0, or texture | 0.1 |
//! | `alpha_u`, `alpha_v` | float >= 0 or texture, both or neither, not with `alpha` | `alpha` |
//! | `sample_visible` | boolean | true |
//! | `material`, `eta`, `k`, `specular_reflectance` | as for [`conductor`](super::conductor) | mirror, reflectance 1 |
//!
//! The rough counterpart of `conductor`: the surface is a random arrangement
//! of mirror-like microfacets whose normals follow a Beckmann or GGX
//! distribution of roughness `alpha` (the RMS slope for Beckmann); `alpha_u`
//! and `alpha_v` give different roughness along the shading frame's tangent
//! and bitangent (brushed metal). Mitsuba's default, with no parameters, is
//! a 100% reflecting mirror of Beckmann roughness 0.1. Roughness below
//! `1e-4` is clamped to `1e-4`. One-sided: black from the back.
//!
//! A textured roughness is looked up per point with Mitsuba's `eval_1`
//! ([`crate::scene::texture::Texture::eval_1`]) and clamped the same way
//! ([`super::microfacet::AlphaTexture`]); `roughdielectric` takes the same.
//!
//! # Maths
//!
//! The Cook-Torrance / Walter et al. (2007, "Microfacet Models for
//! Refraction through Rough Surfaces", EGSR, eq. 20) reflection term
//!
//! `f(wo, wi) = R F(wo . h) D(h) G1(wo, h) G1(wi, h) / (4 cos theta_o cos theta_i)`
//!
//! with the half vector `h = normalize(wo + wi)`, the distribution `D` and
//! the uncorrelated Smith masking `G1` of [`super::microfacet`], and the
//! conductor Fresnel term `F` ([`super::fresnel::conductor`]) per RGB
//! channel. `eval` returns `f cos theta_i = R F D G / (4 cos theta_o)`
//! (Mitsuba 3 `src/bsdfs/roughconductor.cpp`).
//!
//! Sampling draws a microfacet normal `m` and reflects: `wi = 2 (wo . m) m -
//! wo`, with the Jacobian `dm / dwi = 1 / (4 |wi . m|)` (Walter et al.
//! eq. 14):
//!
//! - `sample_visible = true` (Heitz 2018, JCGT 7(4), for GGX; Jakob 2014 for
//!   Beckmann): `m ~ D_wo(m) = G1(wo, m) (wo . m) D(m) / cos theta_o`, so
//!   `pdf(wi) = D(h) G1(wo, h) / (4 cos theta_o)` and the weight is
//!   `R F G1(wi, h)` (Heitz 2018 eq. 17-19);
//! - `sample_visible = false`: `m ~ D(m) cos theta_m`, so
//!   `pdf(wi) = D(h) cos theta_h / (4 (wi . h))`.
//!
//! Samples below the horizon (`cos theta_i <= 0`) are rejected (`None`), so
//! `pdf` integrates to less than 1 where some are. The directional albedo
//! `∫ f cos dwi` is below `R F` because single-scattering microfacet models
//! lose the energy of multiply-scattered light (Heitz et al. 2016,
//! "Multiple-Scattering Microfacet BSDFs with the Smith Model"): for a white
//! GGX mirror about 1% at alpha 0.1 and 20-40% at alpha 1.

use crate::scene::texture::TexPoint;
use glam::{Vec2, Vec3};

use super::microfacet::{AlphaTexture, Microfacet};
use super::{fresnel, BsdfSample, Lobe};
use crate::scene::texture::Texture;
use crate::scene::Spectrum;

/// Microfacet conductor.
#[derive(Clone, Debug, PartialEq)]
pub struct RoughConductor {
    /// `distribution`, `alpha` (or `alpha_u`, `alpha_v`) and `sample_visible`.
    pub distribution: Microfacet,
    /// Textured roughness (`alpha`/`alpha_u`/`alpha_v` given as
    /// `<texture>`s): replaces `distribution`'s roughness at each point.
    pub alpha_texture: Option<AlphaTexture>,
    /// Real part of the relative index of refraction, per RGB channel.
    pub eta: Spectrum,
    /// Extinction coefficient (imaginary part of the index), per RGB channel.
    pub k: Spectrum,
    /// `specular_reflectance`: factor on the Fresnel reflectance.
    pub specular_reflectance: Texture,
}

impl RoughConductor {
    /// The distribution at texture coordinates `uv` (`distribution` itself
    /// unless the roughness is textured).
    #[inline]
    pub fn distribution_at(&self, uv: TexPoint) -> Microfacet {
        match &self.alpha_texture {
            None => self.distribution,
            Some(t) => t.at(&self.distribution, uv),
        }
    }

    fn half(wo: Vec3, wi: Vec3) -> Option<Vec3> {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return None;
        }
        let h = (wo + wi).normalize_or_zero();
        // Micro- and macro-surface must agree on the side (Mitsuba's pdf()).
        (h != Vec3::ZERO && wo.dot(h) > 0.0 && wi.dot(h) > 0.0).then_some(h)
    }

    pub(super) fn eval(&self, wo: Vec3, wi: Vec3, uv: TexPoint) -> Spectrum {
        let Some(h) = Self::half(wo, wi) else {
            return Vec3::ZERO;
        };
        let md = &self.distribution_at(uv);
        let d = md.d(h);
        if d == 0.0 {
            return Vec3::ZERO;
        }
        let g = md.g(wo, wi, h);
        let f = fresnel::conductor_rgb(wo.dot(h), self.eta, self.k);
        let v = self.specular_reflectance.eval(uv) * f * (d * g / (4.0 * wo.z));
        if v.is_finite() {
            v
        } else {
            Vec3::ZERO
        }
    }

    pub(super) fn pdf(&self, wo: Vec3, wi: Vec3, uv: TexPoint) -> f32 {
        let Some(h) = Self::half(wo, wi) else {
            return 0.0;
        };
        let md = &self.distribution_at(uv);
        let p = md.reflection_pdf(wo, wi, h);
        if p.is_finite() {
            p
        } else {
            0.0
        }
    }

    pub(super) fn sample(&self, wo: Vec3, uv: TexPoint, u: Vec2) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let m = self.distribution_at(uv).sample(wo, u);
        if m == Vec3::ZERO || wo.dot(m) <= 0.0 {
            return None;
        }
        let wi = fresnel::reflect_about(wo, m).normalize_or_zero();
        if wi.z <= 0.0 {
            return None;
        }
        // Weight and density from the same expressions as eval() and pdf()
        // (the caller recomputes both for the world-space direction).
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
            lobe: Lobe::GlossyReflection,
            eta: 1.0,
            null: false,
        })
    }

    /// `R F(cos theta_o)`: the albedo without the microfacet energy loss
    /// (an upper bound, exact as alpha -> 0).
    pub(super) fn albedo(&self, wo: Vec3, uv: TexPoint) -> Spectrum {
        if wo.z <= 0.0 {
            return Vec3::ZERO;
        }
        self.specular_reflectance.eval(uv) * fresnel::conductor_rgb(wo.z, self.eta, self.k)
    }
}
