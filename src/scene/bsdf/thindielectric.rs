//! # `thindielectric`: thin dielectric sheet (window pane, soap film)
//!
//! ```xml
//! <bsdf type="thindielectric">
//!     <string name="int_ior" value="bk7"/>
//!     <string name="ext_ior" value="air"/>
//! </bsdf>
//! ```
//!
//! | Parameter | Type | Default |
//! |---|---|---|
//! | `int_ior` | float > 0, or a name (see [`dielectric`](super::dielectric)) | `bk7` (1.5046) |
//! | `ext_ior` | float > 0, or a name | `air` (1.000277) |
//! | `specular_reflectance` | `rgb`/`float`/`spectrum` in [0, 1], or a `bitmap` texture | 1 |
//! | `specular_transmittance` | `rgb`/`float`/`spectrum` in [0, 1], or a `bitmap` texture | 1 |
//!
//! An infinitesimally thin slab of dielectric between two parallel smooth
//! interfaces (Mitsuba 3 `src/bsdfs/thindielectric.cpp`): light is either
//! reflected in the mirror direction or passes straight through, undeflected
//! (the two refractions cancel), so a single surface models a window pane
//! without modelling its thickness. Two-sided; no radiance scaling (the path
//! ends in the medium it started in).
//!
//! # Maths
//!
//! With `R = F(|cos theta_o|, eta)` the Fresnel reflectance of one interface
//! ([`super::fresnel::dielectric`]), the infinite series of internal
//! reflections between the two interfaces sums to
//! `R' = R + (1 - R)^2 R / (1 - R^2) = 2 R / (1 + R)` (no absorption inside),
//! and `T' = 1 - R'`. Reflection `(-wo.x, -wo.y, wo.z)` is chosen with
//! probability `R'` (weight `R_s`), transmission `wi = -wo` with probability
//! `T'` (weight `T_s`). Both lobes are Dirac deltas.

use crate::scene::texture::TexPoint;
use glam::Vec3;

use super::{fresnel, BsdfSample, Lobe};
use crate::scene::texture::Texture;
use crate::scene::Spectrum;

/// Thin dielectric sheet.
#[derive(Clone, Debug, PartialEq)]
pub struct ThinDielectric {
    /// `int_ior / ext_ior`.
    pub eta: f32,
    /// `specular_reflectance`: factor on the reflected part.
    pub specular_reflectance: Texture,
    /// `specular_transmittance`: factor on the transmitted part.
    pub specular_transmittance: Texture,
}

impl ThinDielectric {
    /// A white sheet of relative index `eta`.
    pub fn new(eta: f32) -> ThinDielectric {
        ThinDielectric {
            eta,
            specular_reflectance: Texture::Constant(Vec3::ONE),
            specular_transmittance: Texture::Constant(Vec3::ONE),
        }
    }

    /// `R'`: the reflectance of the sheet with its internal reflections.
    pub fn reflectance(&self, cos_o: f32) -> f32 {
        let r = fresnel::dielectric(cos_o.abs(), self.eta).0;
        if r < 1.0 {
            2.0 * r / (1.0 + r)
        } else {
            1.0
        }
    }

    pub(super) fn sample(&self, wo: Vec3, uv: TexPoint, u_lobe: f32) -> Option<BsdfSample> {
        if wo.z == 0.0 {
            return None;
        }
        let r = self.reflectance(wo.z);
        let t = 1.0 - r;
        if u_lobe < r {
            Some(BsdfSample {
                wi: fresnel::reflect(wo),
                weight: self.specular_reflectance.eval(uv),
                pdf: r,
                delta: true,
                lobe: Lobe::SpecularReflection,
                eta: 1.0,
                null: false,
            })
        } else if t > 0.0 {
            Some(BsdfSample {
                wi: -wo,
                weight: self.specular_transmittance.eval(uv),
                pdf: t,
                delta: true,
                lobe: Lobe::SpecularTransmission,
                eta: 1.0,
                null: true,
            })
        } else {
            None
        }
    }

    /// `(1 - R') T_s`: what passes straight through, Mitsuba 3's
    /// `eval_null_transmission` (its transmission lobe is a null
    /// interaction, which `volpath` steps through like a medium boundary).
    pub(super) fn null_transmission(&self, wo: Vec3, uv: TexPoint) -> Spectrum {
        self.specular_transmittance.eval(uv) * (1.0 - self.reflectance(wo.z))
    }

    /// `R' R_s + (1 - R') T_s`.
    pub(super) fn albedo(&self, wo: Vec3, uv: TexPoint) -> Spectrum {
        let r = self.reflectance(wo.z);
        self.specular_reflectance.eval(uv) * r + self.specular_transmittance.eval(uv) * (1.0 - r)
    }
}
