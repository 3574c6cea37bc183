//! # `roughdielectric`: rough dielectric interface (frosted glass)
//!
//! ```xml
//! <bsdf type="roughdielectric">
//!     <string name="distribution" value="ggx"/>
//!     <float name="alpha" value="0.2"/>
//!     <string name="int_ior" value="bk7"/>
//!     <string name="ext_ior" value="air"/>
//! </bsdf>
//! ```
//!
//! | Parameter | Type | Default |
//! |---|---|---|
//! | `distribution` | string: `beckmann` or `ggx` (any letter case) | `beckmann`, as in Mitsuba 3 |
//! | `alpha` | float >= 0 | 0.1 |
//! | `alpha_u`, `alpha_v` | float >= 0, both or neither, not with `alpha` | `alpha` |
//! | `sample_visible` | boolean | true |
//! | `int_ior` | float > 0, or a name (see [`dielectric`](super::dielectric)) | `bk7` (1.5046) |
//! | `ext_ior` | float > 0, or a name | `air` (1.000277) |
//! | `specular_reflectance` | `rgb`/`float`/`spectrum` in [0, 1], or a `bitmap` texture | 1 |
//! | `specular_transmittance` | `rgb`/`float`/`spectrum` in [0, 1], or a `bitmap` texture | 1 |
//!
//! The rough counterpart of `dielectric` (Mitsuba 3
//! `src/bsdfs/roughdielectric.cpp`): the interface is made of smooth
//! dielectric microfacets whose normals follow a Beckmann or GGX
//! distribution ([`super::microfacet`]); light is reflected or refracted
//! about each microfacet with the Fresnel proportions. Two-sided: seen from
//! inside, the relative index is inverted. `alpha` values are numbers here
//! (Mitsuba also accepts textures).
//!
//! # Maths
//!
//! Walter, Marschner, Li and Torrance 2007, "Microfacet Models for
//! Refraction through Rough Surfaces" (EGSR), eq. 20-21, with `wo` toward
//! the viewer and `wi` toward the light, `eta` the index on the side of `wi`
//! over the index on the side of `wo` for transmission:
//!
//! - half vector `m = normalize(wo + wi)` (reflection) or
//!   `m = normalize(wo + eta wi)` (transmission, eq. 16), turned to the
//!   macro-normal's side; both directions must see the microfacet from the
//!   same side as the macro-surface (`(w . m) cos theta_w > 0`);
//! - reflection: `f cos theta_i = R_s F D G / (4 |cos theta_o|)`;
//! - transmission:
//!   `f cos theta_i = T_s (1 - F) D G |wo . m| |wi . m| / (|cos theta_o| (wo . m + eta wi . m)^2)`.
//!   Walter's eq. 21 carries `eta^2` in the numerator; the radiance scaling
//!   `1 / eta^2` (see [`dielectric`](super::dielectric)) cancels it, as in
//!   Mitsuba's `TransportMode::Radiance`.
//!
//! `F = F(wo . m, eta)` ([`super::fresnel::dielectric`]), `D` and the
//! separable Smith `G = G1(wo, m) G1(wi, m)` from [`super::microfacet`].
//! Reciprocity holds in the generalised form `f(wo, wi) / n_o^2 =
//! f(wi, wo) / n_i^2`.
//!
//! **Sampling**: a normal `m` from the visible normals of `wo` turned into
//! the upper hemisphere (or, with `sample_visible = false`, from `D cos`
//! with Walter et al.'s widened roughness `alpha (1.2 - 0.2 sqrt|cos
//! theta_o|)`, sec. 5.3); reflection with probability `F`, else refraction
//! about `m`. `pdf = p(m) (F or 1 - F) |dm/dwi|` with the Jacobians
//! `1 / (4 |wi . m|)` (reflection, eq. 14) and
//! `eta^2 |wi . m| / (wo . m + eta wi . m)^2` (refraction, eq. 17).

use crate::scene::texture::TexPoint;
use glam::{Vec2, Vec3};

use super::microfacet::{AlphaTexture, Microfacet};
use super::{fresnel, BsdfSample, Lobe};
use crate::scene::texture::Texture;
use crate::scene::Spectrum;

/// Microfacet dielectric interface.
#[derive(Clone, Debug, PartialEq)]
pub struct RoughDielectric {
    /// `distribution`, `alpha` (or `alpha_u`, `alpha_v`) and `sample_visible`.
    pub distribution: Microfacet,
    /// Textured roughness (`alpha`/`alpha_u`/`alpha_v` given as
    /// `<texture>`s): replaces `distribution`'s roughness at each point.
    pub alpha_texture: Option<AlphaTexture>,
    /// `int_ior / ext_ior`.
    pub eta: f32,
    /// `specular_reflectance`: factor on the reflected part.
    pub specular_reflectance: Texture,
    /// `specular_transmittance`: factor on the transmitted part.
    pub specular_transmittance: Texture,
}

/// The half vector of a pair, on the macro-normal's side, with the side
/// checks; `(m, reflect, eta)`.
fn half(wo: Vec3, wi: Vec3, eta_int: f32) -> Option<(Vec3, bool, f32)> {
    let (co, ci) = (wo.z, wi.z);
    if co == 0.0 || ci == 0.0 {
        return None;
    }
    let reflect = co * ci > 0.0;
    let eta = if co > 0.0 { eta_int } else { 1.0 / eta_int };
    let m = (wo + wi * if reflect { 1.0 } else { eta }).normalize_or_zero();
    if m == Vec3::ZERO {
        return None;
    }
    let m = if m.z < 0.0 { -m } else { m };
    (wo.dot(m) * co > 0.0 && wi.dot(m) * ci > 0.0).then_some((m, reflect, eta))
}

impl RoughDielectric {
    /// The distribution at texture coordinates `uv` (`distribution` itself
    /// unless the roughness is textured).
    #[inline]
    pub fn distribution_at(&self, uv: TexPoint) -> Microfacet {
        match &self.alpha_texture {
            None => self.distribution,
            Some(t) => t.at(&self.distribution, uv),
        }
    }

    /// The distribution normals are drawn from (Walter's widening when not
    /// sampling visible normals).
    fn sample_distribution(&self, cos_o: f32, uv: TexPoint) -> Microfacet {
        let md = self.distribution_at(uv);
        if md.sample_visible {
            md
        } else {
            let s = 1.2 - 0.2 * cos_o.abs().sqrt();
            Microfacet::new(md.kind, md.alpha_u * s, md.alpha_v * s, false)
        }
    }

    pub(super) fn eval(&self, wo: Vec3, wi: Vec3, uv: TexPoint) -> Spectrum {
        let Some((m, reflect, eta)) = half(wo, wi, self.eta) else {
            return Vec3::ZERO;
        };
        let md = &self.distribution_at(uv);
        let d = md.d(m);
        if d == 0.0 {
            return Vec3::ZERO;
        }
        let g = md.g(wo, wi, m);
        let f = fresnel::dielectric(wo.dot(m), self.eta).0;
        let v = if reflect {
            self.specular_reflectance.eval(uv) * (f * d * g / (4.0 * wo.z.abs()))
        } else {
            let (om, im) = (wo.dot(m), wi.dot(m));
            let den = om + eta * im;
            self.specular_transmittance.eval(uv)
                * ((1.0 - f) * d * g * (om * im).abs() / (wo.z.abs() * den * den))
        };
        if v.is_finite() {
            v
        } else {
            Vec3::ZERO
        }
    }

    pub(super) fn pdf(&self, wo: Vec3, wi: Vec3, uv: TexPoint) -> f32 {
        let Some((m, reflect, eta)) = half(wo, wi, self.eta) else {
            return 0.0;
        };
        let im = wi.dot(m);
        let jac = if reflect {
            1.0 / (4.0 * im.abs())
        } else {
            let den = wo.dot(m) + eta * im;
            eta * eta * im.abs() / (den * den)
        };
        let sd = self.sample_distribution(wo.z, uv);
        let wo_up = wo * wo.z.signum();
        let f = fresnel::dielectric(wo.dot(m), self.eta).0;
        let p = sd.pdf(wo_up, m) * if reflect { f } else { 1.0 - f } * jac;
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
        if wo.z == 0.0 {
            return None;
        }
        let sd = self.sample_distribution(wo.z, uv);
        let wo_up = wo * wo.z.signum();
        let m = sd.sample(wo_up, u);
        if m == Vec3::ZERO || wo_up.dot(m) <= 0.0 {
            return None;
        }
        let om = wo.dot(m);
        let (f, cos_t, eta_it, eta_ti) = fresnel::dielectric(om, self.eta);
        let (wi, lobe, eta) = if u_lobe < f {
            (
                fresnel::reflect_about(wo, m).normalize_or_zero(),
                Lobe::GlossyReflection,
                1.0,
            )
        } else {
            // Refraction about m (Snell's law in vector form).
            let wt = m * (om * eta_ti + cos_t) - wo * eta_ti;
            (wt.normalize_or_zero(), Lobe::GlossyTransmission, eta_it)
        };
        let transmitted = wi.z * wo.z < 0.0;
        if wi == Vec3::ZERO || wi.z == 0.0 || transmitted != lobe.is_transmission() {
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
            eta,
            null: false,
        })
    }

    /// `F R_s + (1 - F) T_s` of the smooth interface: an estimate (rough
    /// surfaces lose some energy to masking).
    pub(super) fn albedo(&self, wo: Vec3, uv: TexPoint) -> Spectrum {
        let r = fresnel::dielectric(wo.z, self.eta).0;
        self.specular_reflectance.eval(uv) * r + self.specular_transmittance.eval(uv) * (1.0 - r)
    }
}
