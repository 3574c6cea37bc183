//! # `dielectric`: smooth dielectric (glass, water, ...)
//!
//! ```xml
//! <bsdf type="dielectric">
//!     <string name="int_ior" value="water"/>
//!     <string name="ext_ior" value="air"/>
//! </bsdf>
//! ```
//!
//! | Parameter | Type | Default |
//! |---|---|---|
//! | `int_ior` | float > 0, or a name from Mitsuba's table (below) | `bk7` (1.5046) |
//! | `ext_ior` | float > 0, or a name | `air` (1.000277) |
//! | `specular_reflectance` | `rgb`/`float`/`spectrum` in [0, 1], or a `bitmap` texture | 1 |
//! | `specular_transmittance` | `rgb`/`float`/`spectrum` in [0, 1], or a `bitmap` texture | 1 |
//!
//! Names (case-insensitive; Mitsuba 3 `ior.h`): vacuum 1.0, helium 1.000036,
//! hydrogen 1.000132, air 1.000277, carbon dioxide 1.00045, water 1.3330,
//! acetone 1.36, ethanol 1.361, carbon tetrachloride 1.461, glycerol 1.4729,
//! benzene 1.501, silicone oil 1.52045, bromine 1.661, water ice 1.31, fused
//! quartz 1.458, pyrex 1.470, acrylic glass 1.49, polypropylene 1.49, bk7
//! 1.5046, sodium chloride 1.544, amber 1.55, pet 1.5750, diamond 2.419.
//!
//! An ideally smooth interface between two dielectrics: light is reflected in
//! the mirror direction and refracted by Snell's law, in proportions given by
//! the exact unpolarised Fresnel equations. The interior is the side opposite
//! the (shading) normal. Two-sided by nature: seen from inside, the relative
//! index is inverted, and beyond the critical angle all light is reflected
//! (total internal reflection). `int_ior == ext_ior` makes the surface
//! invisible (no reflection). The parameter names follow Mitsuba 3
//! (`specular_transmittance`, not `specular_transmission`).
//!
//! # Maths
//!
//! With `eta = int_ior / ext_ior` and `F = F(cos theta_o, eta)`
//! ([`super::fresnel::dielectric`], Hecht eq. 4.42-4.43):
//!
//! - reflection `wi = (-wo.x, -wo.y, wo.z)`, chosen with probability `F`,
//!   weight `R_s` (`= R_s F / F`);
//! - refraction `wi = (-wo.x / eta_it, -wo.y / eta_it, cos theta_t)` (Snell),
//!   chosen with probability `1 - F`, weight `T_s / eta_it^2`.
//!
//! `eta_it` is the index ratio across the interface in the direction the
//! path travels, from the side of `wo` into the side of `wi`: `eta` entering
//! (`cos theta_o > 0`), `1/eta` leaving. It is returned as
//! [`super::BsdfSample::eta`] for refraction (1 for reflection).
//! **Radiance scaling**: the integrators trace radiance from the camera, and
//! radiance crossing an interface is scaled by `(n_wo_side / n_wi_side)^2 =
//! 1 / eta_it^2` (Veach 1997, §5.2; pbrt-v4 §9.5.2; Mitsuba's
//! `TransportMode::Radiance` factor `eta_ti^2`), which the weight includes.
//! A camera path entering glass of index 1.5 from air gets `T / 2.25`;
//! leaving it, `2.25 T`. Photon (importance) transport must divide the
//! factor out again: multiply the weight by `eta^2`.
//!
//! Both lobes are Dirac deltas: `eval` and `pdf` are 0 and `sample` reports
//! `delta = true` with `pdf` the discrete probability of the chosen lobe
//! (Mitsuba 3 `src/bsdfs/dielectric.cpp`).

use crate::scene::texture::TexPoint;
use glam::Vec3;

use super::{fresnel, BsdfSample, Lobe};
use crate::scene::texture::Texture;
use crate::scene::Spectrum;

/// Smooth dielectric interface.
#[derive(Clone, Debug, PartialEq)]
pub struct Dielectric {
    /// `int_ior / ext_ior`.
    pub eta: f32,
    /// `specular_reflectance`: factor on the reflected part.
    pub specular_reflectance: Texture,
    /// `specular_transmittance`: factor on the transmitted part.
    pub specular_transmittance: Texture,
}

impl Dielectric {
    /// A white dielectric with relative index `eta`.
    pub fn new(eta: f32) -> Dielectric {
        Dielectric {
            eta,
            specular_reflectance: Texture::Constant(Vec3::ONE),
            specular_transmittance: Texture::Constant(Vec3::ONE),
        }
    }

    pub(super) fn sample(&self, wo: Vec3, uv: TexPoint, u_lobe: f32) -> Option<BsdfSample> {
        let (r, cos_t, eta_it, eta_ti) = fresnel::dielectric(wo.z, self.eta);
        let t = 1.0 - r;
        // u < r has probability exactly r for u uniform in [0, 1), so a lobe
        // of probability 0 is never chosen.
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
            let wi = fresnel::refract(wo, cos_t, eta_ti);
            Some(BsdfSample {
                wi,
                weight: self.specular_transmittance.eval(uv) * (eta_ti * eta_ti),
                pdf: t,
                delta: true,
                lobe: Lobe::SpecularTransmission,
                eta: eta_it,
                null: false,
            })
        } else {
            None
        }
    }

    /// `F R_s + (1 - F) T_s`: the fraction of light scattered, without the
    /// radiance scaling of refraction.
    pub(super) fn albedo(&self, wo: Vec3, uv: TexPoint) -> Spectrum {
        let (r, _, _, _) = fresnel::dielectric(wo.z, self.eta);
        self.specular_reflectance.eval(uv) * r + self.specular_transmittance.eval(uv) * (1.0 - r)
    }
}
