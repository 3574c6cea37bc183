//! # `diffuse`: smooth diffuse (Lambertian) material
//!
//! ```xml
//! <bsdf type="diffuse">
//!     <rgb name="reflectance" value="0.2, 0.25, 0.7"/>
//! </bsdf>
//! ```
//!
//! | Parameter | Type | Default |
//! |---|---|---|
//! | `reflectance` | `rgb`, `float`, uniform `spectrum` (in [0, 1]), or a `bitmap` texture | 0.5 |
//!
//! An ideally diffuse surface: received light is scattered so that the surface
//! looks the same from every direction. The material is **one-sided**: seen
//! from the back (the side opposite the shading normal, or the geometric
//! normal) it is black; wrap it in `twosided` for a surface that reflects on
//! both sides.
//!
//! # Maths
//!
//! `f(wo, wi) = rho / pi` for `cos theta_o > 0` and `cos theta_i > 0`, else 0
//! (Lambert 1760; pbrt-v4 §9.2). `wi` is sampled from the cosine-weighted
//! hemisphere (Malley's method: the concentric disk lifted to the
//! hemisphere), density `cos theta_i / pi`, so the sample weight
//! `f cos / pdf = rho` (Mitsuba 3's `src/bsdfs/diffuse.cpp`).

use crate::scene::texture::TexPoint;
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

use super::{BsdfSample, Lobe};
use crate::sampling::warp;
use crate::scene::texture::Texture;
use crate::scene::Spectrum;

/// Lambertian reflection.
#[derive(Clone, Debug, PartialEq)]
pub struct Diffuse {
    /// `reflectance`: the albedo `rho` in `f = rho / pi`.
    pub reflectance: Texture,
}

impl Diffuse {
    /// A Lambertian BSDF of albedo `reflectance`.
    pub fn new(reflectance: impl Into<Texture>) -> Diffuse {
        Diffuse {
            reflectance: reflectance.into(),
        }
    }

    #[inline]
    pub(super) fn eval(&self, wo: Vec3, wi: Vec3, uv: TexPoint) -> Spectrum {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Vec3::ZERO;
        }
        self.reflectance.eval(uv) * (FRAC_1_PI * wi.z)
    }

    #[inline]
    pub(super) fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        warp::cosine_hemisphere_pdf(wi.z)
    }

    #[inline]
    pub(super) fn sample(&self, wo: Vec3, uv: TexPoint, u: Vec2) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let wi = warp::square_to_cosine_hemisphere(u);
        let pdf = warp::cosine_hemisphere_pdf(wi.z);
        if pdf <= 0.0 {
            return None;
        }
        Some(BsdfSample {
            wi,
            weight: self.reflectance.eval(uv),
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
        self.reflectance.eval(uv)
    }
}
