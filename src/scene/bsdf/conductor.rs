//! # `conductor`: smooth conductor (ideal metal mirror)
//!
//! ```xml
//! <bsdf type="conductor">
//!     <rgb name="eta" value="0.2, 0.92, 1.1"/>
//!     <rgb name="k" value="3.9, 2.45, 2.14"/>
//! </bsdf>
//! ```
//!
//! | Parameter | Type | Default |
//! |---|---|---|
//! | `material` | string | `none`: Mitsuba's 100% reflecting mirror (`eta = 0`, `k = 1`, for which the Fresnel reflectance is exactly 1) |
//! | `eta`, `k` | `rgb`, `float` or uniform `spectrum`, finite, `eta >= 0`, `k >= 0`, unbounded | `eta` 0, `k` 1 (with `material` `none`) |
//! | `specular_reflectance` | `rgb`/`float`/`spectrum` in [0, 1], or a `bitmap` texture | 1 |
//!
//! A perfectly smooth interface to a conducting material, described by a
//! Dirac delta: light is reflected in the mirror direction only, with the
//! Fresnel reflectance of the complex index `eta + i k` (per RGB channel, as
//! Mitsuba's RGB mode does). Giving `eta` or `k` together with a `material`
//! other than `none` is an error (Mitsuba: "Should specify either (eta, k) or
//! material, not both"). Measured materials (`Au`, `Cu`, ...) are not
//! supported: Mitsuba derives their RGB values from spectral data files, and
//! caustica names the supported choices in the error. One-sided: black from
//! the back.
//!
//! # Maths
//!
//! `f(wo, wi) = R F(cos theta_o) delta(wi - reflect(wo)) / |cos theta_i|`,
//! with `R` the specular reflectance and `F` the conductor Fresnel
//! reflectance ([`super::fresnel::conductor`]). Sampling picks the mirror
//! direction with discrete probability 1 and weight `R F(cos theta_o)`
//! (Mitsuba 3 `src/bsdfs/conductor.cpp`; pbrt-v4 §9.3). `eval` and `pdf`
//! are 0: nothing but the delta can find the mirror direction.

use crate::scene::texture::TexPoint;
use glam::Vec3;

use super::{fresnel, BsdfSample, Lobe};
use crate::scene::texture::Texture;
use crate::scene::Spectrum;

/// Ideal conductor mirror.
#[derive(Clone, Debug, PartialEq)]
pub struct Conductor {
    /// Real part of the relative index of refraction, per RGB channel.
    pub eta: Spectrum,
    /// Extinction coefficient (imaginary part of the index), per RGB channel.
    pub k: Spectrum,
    /// `specular_reflectance`: factor on the Fresnel reflectance.
    pub specular_reflectance: Texture,
}

impl Conductor {
    /// Mitsuba's default (`material = "none"`): a 100% mirror.
    pub fn mirror() -> Conductor {
        Conductor {
            eta: Vec3::ZERO,
            k: Vec3::ONE,
            specular_reflectance: Texture::Constant(Vec3::ONE),
        }
    }

    fn reflectance(&self, cos_o: f32, uv: TexPoint) -> Spectrum {
        self.specular_reflectance.eval(uv) * fresnel::conductor_rgb(cos_o, self.eta, self.k)
    }

    pub(super) fn sample(&self, wo: Vec3, uv: TexPoint) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        Some(BsdfSample {
            wi: fresnel::reflect(wo),
            weight: self.reflectance(wo.z, uv),
            pdf: 1.0,
            delta: true,
            lobe: Lobe::SpecularReflection,
            eta: 1.0,
            null: false,
        })
    }

    pub(super) fn albedo(&self, wo: Vec3, uv: TexPoint) -> Spectrum {
        if wo.z <= 0.0 {
            return Vec3::ZERO;
        }
        self.reflectance(wo.z, uv)
    }
}
