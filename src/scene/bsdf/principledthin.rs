//! # `principledthin`: Disney's thin-surface principled BSDF
//!
//! ```xml
//! <bsdf type="principledthin">
//!     <rgb name="base_color" value="0.7, 0.1, 0.1"/>
//!     <float name="roughness" value="0.15"/>
//!     <float name="spec_tint" value="0.1"/>
//!     <float name="anisotropic" value="0.5"/>
//!     <float name="spec_trans" value="0.8"/>
//!     <float name="diff_trans" value="0.3"/>
//!     <float name="eta" value="1.33"/>
//! </bsdf>
//! ```
//!
//! | Parameter | Type | Default |
//! |---|---|---|
//! | `base_color` | `rgb`/`float`/`spectrum`, or a texture | 0.5 |
//! | `roughness` | float or texture | 0.5 |
//! | `anisotropic` | float or texture | 0 |
//! | `spec_trans` | float or texture | 0 |
//! | `eta` | float or texture (interior / exterior IOR) | 1.5 |
//! | `spec_tint` | float or texture | 0 |
//! | `sheen` | float or texture | 0 |
//! | `sheen_tint` | float or texture | 0 |
//! | `flatness` | float or texture | 0 |
//! | `diff_trans` | float or texture, in [0, 2] | 0 |
//! | `diffuse_reflectance_sampling_rate` | float | 1 |
//! | `specular_reflectance_sampling_rate` | float | 1 |
//! | `specular_transmittance_sampling_rate` | float | 1 |
//! | `diffuse_transmittance_sampling_rate` | float | 1 |
//!
//! Mitsuba 3.9.1's `src/bsdfs/principledthin.cpp` (Burley 2015, "Extending
//! the Disney BRDF to a BSDF with Integrated Subsurface Scattering",
//! section 5.2 and figure 15: a thin sheet, so light leaves on either side
//! without bending and both sides look the same). As for [`super::principled`],
//! a lobe parameter that is absent or the float 0 switches its lobe off
//! (Mitsuba's `get_flag`), and scalar parameters given as colours are
//! reduced to their luminance.
//!
//! # Maths (Mitsuba's names: `wi` toward the viewer, here `wo`)
//!
//! Both directions are first mirrored so that `wo` is on the front. With
//! `s_t` spec_trans, `d_t` diff_trans / 2, `w_r` the direction `wi` mirrored
//! to the front (`z -> |z|`) and `h = normalize(wo + w_r)`:
//!
//! - specular reflection: `s_t F_thin D G / (4 cos theta_o)`, GGX with
//!   `alpha = max(1e-3, r^2)` (anisotropic as in `principled`) and
//!   `F_thin = lerp(F(wo.h), Schlick(tint R0(eta)), spec_tint)`;
//! - specular transmission: `s_t base (1 - F) D' G' / (4 cos theta_o)`,
//!   GGX of the scaled roughness `(0.65 eta - 0.35) r` (Burley 2015, fig. 15):
//!   a reflection about the microfacet mirrored through the sheet;
//! - diffuse reflection: `(1 - s_t)(1 - d_t) cos theta_i base / pi` times
//!   Burley's diffuse and retro-reflection (blended with the
//!   Hanrahan-Krueger fake subsurface term by `flatness`), plus the sheen
//!   `sheen (1 - s_t)(1 - d_t) F_d c_sheen |cos theta_i|`;
//! - diffuse transmission: `(1 - s_t) d_t base |cos theta_i| / pi`.
//!
//! **Sampling**: one lobe with probabilities `s_t rate / 2` (each specular
//! lobe), `(1 - s_t)(1 - d_t) rate` (cosine reflection) and
//! `(1 - s_t) d_t rate` (cosine transmission), normalised; the visible GGX
//! normals of `wo` for the specular lobes. `pdf` is that mixture's density
//! (the half-vector Jacobian `1 / (4 |w_r . h|)` for both specular lobes).
//!
//! Reflection is reciprocal; transmission is where both directions pass
//! the microfacet side tests, which Mitsuba applies to `wi . h` one way and
//! to the half-turned `h` the other (kept, for parity). No refraction, so no
//! radiance scaling (`eta` of every sample is 1).

use crate::scene::texture::TexPoint;
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

use super::microfacet::{Microfacet, MicrofacetType};
use super::principled::{compatible, mulsign, opt, r0_of, scalar, schlick, schlick_weight};
use super::{fresnel, BsdfSample, Lobe};
use crate::sampling::warp;
use crate::scene::texture::{luminance, Texture};
use crate::scene::Spectrum;

/// The thin principled BSDF. `None` for a lobe parameter not given
/// (Mitsuba's `m_has_*` flags off: the value is 0).
#[derive(Clone, Debug, PartialEq)]
pub struct PrincipledThin {
    /// `base_color`: colour of the diffuse lobes and of the specular transmission.
    pub base_color: Texture,
    /// `roughness`: GGX `alpha = max(1e-3, r^2)`; transmission scales `r` by `0.65 eta - 0.35`.
    pub roughness: Texture,
    /// `anisotropic`: stretches the GGX `alpha` along `dp/du`.
    pub anisotropic: Option<Texture>,
    /// `spec_trans`: weight of the specular transmission through the sheet.
    pub spec_trans: Option<Texture>,
    /// `spec_tint`: tints the specular reflection toward `base_color`.
    pub spec_tint: Option<Texture>,
    /// `sheen`: weight of the grazing sheen lobe.
    pub sheen: Option<Texture>,
    /// `sheen_tint`: tints the sheen toward `base_color`.
    pub sheen_tint: Option<Texture>,
    /// `flatness`: blend of the diffuse lobe toward the Hanrahan-Krueger fake subsurface term.
    pub flatness: Option<Texture>,
    /// In [0, 2] as given (Mitsuba halves it).
    pub diff_trans: Option<Texture>,
    /// Interior over exterior index (an unbounded scalar texture).
    pub eta: Texture,
    /// `diffuse_reflectance_sampling_rate`: relative probability of the diffuse reflection lobe.
    pub diffuse_reflectance_sampling_rate: f32,
    /// `specular_reflectance_sampling_rate`: relative probability of the specular reflection lobe.
    pub specular_reflectance_sampling_rate: f32,
    /// `specular_transmittance_sampling_rate`: relative probability of the specular transmission
    /// lobe.
    pub specular_transmittance_sampling_rate: f32,
    /// `diffuse_transmittance_sampling_rate`: relative probability of the diffuse transmission
    /// lobe.
    pub diffuse_transmittance_sampling_rate: f32,
}

/// The parameters at one point.
struct At {
    roughness: f32,
    spec_trans: f32,
    /// `diff_trans / 2`.
    diff_trans: f32,
    eta: f32,
    /// GGX of the reflection lobe and of the (scaled) transmission lobe.
    reflect: Microfacet,
    transmit: Microfacet,
}

/// Mitsuba's `calc_dist_params`.
fn ggx(roughness: f32, anisotropic: Option<f32>) -> Microfacet {
    let r2 = roughness * roughness;
    let (ax, ay) = match anisotropic {
        None => (r2.max(1e-3), r2.max(1e-3)),
        Some(a) => {
            let aspect = (1.0 - 0.9 * a).sqrt();
            ((r2 / aspect).max(1e-3), (r2 * aspect).max(1e-3))
        }
    };
    Microfacet::new(MicrofacetType::Ggx, ax, ay, true)
}

impl PrincipledThin {
    /// Whether the anisotropic lobe is on (then the tangent frame matters).
    pub fn is_anisotropic(&self) -> bool {
        self.anisotropic.is_some()
    }

    /// Whether any lobe sends light through the sheet.
    pub fn transmits(&self) -> bool {
        self.spec_trans.is_some() || self.diff_trans.is_some()
    }

    fn at(&self, uv: TexPoint) -> At {
        let roughness = scalar(&self.roughness, uv);
        let aniso = self.anisotropic.as_ref().map(|t| scalar(t, uv));
        let eta = scalar(&self.eta, uv);
        At {
            roughness,
            spec_trans: opt(&self.spec_trans, uv),
            diff_trans: opt(&self.diff_trans, uv) / 2.0,
            eta,
            reflect: ggx(roughness, aniso),
            transmit: ggx((0.65 * eta - 0.35) * roughness, aniso),
        }
    }

    /// Normalised lobe probabilities (specular reflection, specular
    /// transmission, cosine reflection, cosine transmission).
    fn probabilities(&self, a: &At) -> Option<[f32; 4]> {
        let st = self.spec_trans.is_some();
        let psr = if st {
            a.spec_trans * self.specular_reflectance_sampling_rate / 2.0
        } else {
            0.0
        };
        let pst = if st {
            a.spec_trans * self.specular_transmittance_sampling_rate / 2.0
        } else {
            0.0
        };
        let pcr =
            self.diffuse_reflectance_sampling_rate * (1.0 - a.spec_trans) * (1.0 - a.diff_trans);
        let pct = if self.diff_trans.is_some() {
            self.diffuse_transmittance_sampling_rate * (1.0 - a.spec_trans) * a.diff_trans
        } else {
            0.0
        };
        let total = psr + pst + pcr + pct;
        (total > 0.0 && total.is_finite())
            .then(|| [psr / total, pst / total, pcr / total, pct / total])
    }

    /// `wo` mirrored to the front, `wi` mirrored with it, and the half
    /// vector of `wo` and `wi` mirrored to the front; `None` at grazing `wo`.
    fn frame(wo: Vec3, wi: Vec3) -> Option<(Vec3, Vec3, Vec3)> {
        if wo.z == 0.0 {
            return None;
        }
        let wo_f = mulsign(wo, wo.z);
        let wi_t = mulsign(wi, wo.z);
        let wi_r = Vec3::new(wi_t.x, wi_t.y, wi_t.z.abs());
        let h = (wo_f + wi_r).normalize_or_zero();
        Some((wo_f, wi_t, h))
    }

    pub(super) fn eval(&self, wo: Vec3, wi: Vec3, uv: TexPoint) -> Spectrum {
        let Some((wo_f, wi_t, h)) = Self::frame(wo, wi) else {
            return Vec3::ZERO;
        };
        let a = self.at(uv);
        let base = self.base_color.eval(uv);
        let ci = wo_f.z;
        let co = wi_t.z;
        let (reflect, refract) = (co > 0.0, co < 0.0);
        let mut v = Vec3::ZERO;
        if self.spec_trans.is_some() && a.spec_trans > 0.0 && h != Vec3::ZERO {
            let oh = wo_f.dot(h);
            let f = fresnel::dielectric(oh, a.eta).0;
            if reflect && compatible(h, wo_f, wi_t, ci, true) {
                let tint = opt(&self.spec_tint, uv);
                let f_schlick = if self.spec_tint.is_some() {
                    let lum = luminance(base);
                    let c = if lum > 0.0 { base / lum } else { Vec3::ONE };
                    schlick(c * r0_of(a.eta), oh, a.eta)
                } else {
                    Vec3::ZERO
                };
                let f_thin = Vec3::splat(f) * (1.0 - tint) + f_schlick * tint;
                let md = &a.reflect;
                v += f_thin * (a.spec_trans * md.d(h) * md.g(wo_f, wi_t, h) / (4.0 * ci));
            }
            if refract && compatible(h, wo_f, wi_t, ci, false) {
                let md = &a.transmit;
                v += base * (a.spec_trans * (1.0 - f) * md.d(h) * md.g(wo_f, wi_t, h) / (4.0 * ci));
            }
        }
        if reflect && a.spec_trans < 1.0 && a.diff_trans < 1.0 {
            let fo = schlick_weight(co.abs());
            let fi = schlick_weight(ci);
            let f_diff = (1.0 - 0.5 * fi) * (1.0 - 0.5 * fo);
            let cos_d = h.dot(wi_t);
            let rr = 2.0 * a.roughness * cos_d * cos_d;
            let f_retro = rr * (fo + fi + fo * fi * (rr - 1.0));
            let lobe = match &self.flatness {
                Some(t) => {
                    let flat = scalar(t, uv);
                    let fss90 = rr / 2.0;
                    let fss = (1.0 - fo + fss90 * fo) * (1.0 - fi + fss90 * fi);
                    let f_ss = 1.25 * (fss * (1.0 / (co.abs() + ci) - 0.5) + 0.5);
                    (f_diff + f_retro) * (1.0 - flat) + f_ss * flat
                }
                None => f_diff + f_retro,
            };
            let w = (1.0 - a.spec_trans) * (1.0 - a.diff_trans);
            v += base * (w * co * FRAC_1_PI * lobe);
            let sheen = opt(&self.sheen, uv);
            if self.sheen.is_some() && sheen > 0.0 {
                let fd = schlick_weight(cos_d.abs());
                let c_sheen = match &self.sheen_tint {
                    Some(t) => {
                        let st = scalar(t, uv);
                        let lum = luminance(base);
                        let c = if lum > 0.0 { base / lum } else { Vec3::ONE };
                        Vec3::ONE * (1.0 - st) + c * st
                    }
                    None => Vec3::ONE,
                };
                v += c_sheen * (sheen * w * fd * co.abs());
            }
        }
        if self.diff_trans.is_some() && refract && a.spec_trans < 1.0 && a.diff_trans > 0.0 {
            v += base * ((1.0 - a.spec_trans) * a.diff_trans * FRAC_1_PI * co.abs());
        }
        if v.is_finite() {
            v
        } else {
            Vec3::ZERO
        }
    }

    pub(super) fn pdf(&self, wo: Vec3, wi: Vec3, uv: TexPoint) -> f32 {
        let Some((wo_f, wi_t, h)) = Self::frame(wo, wi) else {
            return 0.0;
        };
        let a = self.at(uv);
        let Some([psr, pst, pcr, pct]) = self.probabilities(&a) else {
            return 0.0;
        };
        let co = wi_t.z;
        let (reflect, refract) = (co > 0.0, co < 0.0);
        let mut p = 0.0;
        if self.spec_trans.is_some() && h != Vec3::ZERO {
            let wi_r = Vec3::new(wi_t.x, wi_t.y, co.abs());
            let jac = (1.0 / (4.0 * wi_r.dot(h))).abs();
            if reflect && compatible(h, wo_f, wi_t, wo_f.z, true) {
                p += psr * a.reflect.pdf(wo_f, h) * jac;
            }
            if refract && compatible(h, wo_f, wi_t, wo_f.z, false) {
                p += pst * a.transmit.pdf(wo_f, h) * jac;
            }
        }
        if reflect {
            p += pcr * warp::cosine_hemisphere_pdf(co);
        }
        if self.diff_trans.is_some() && refract {
            p += pct * warp::cosine_hemisphere_pdf(-co);
        }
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
        let ci = wo.z;
        if ci == 0.0 {
            return None;
        }
        let a = self.at(uv);
        let [psr, pst, pcr, _] = self.probabilities(&a)?;
        let wo_f = mulsign(wo, ci);
        let (wi_f, lobe) = if self.spec_trans.is_some() && u_lobe < psr {
            let m = a.reflect.sample(wo_f, u);
            let wi = fresnel::reflect_about(wo_f, m);
            if !(compatible(m, wo_f, wi, wo_f.z, true) && wi.z > 0.0) {
                return None;
            }
            (wi, Lobe::GlossyReflection)
        } else if self.spec_trans.is_some() && u_lobe < psr + pst {
            let m = a.transmit.sample(wo_f, u);
            let r = fresnel::reflect_about(wo_f, m);
            let wi = Vec3::new(r.x, r.y, -r.z);
            if !(compatible(m, wo_f, wi, wo_f.z, false) && wi.z < 0.0) {
                return None;
            }
            (wi, Lobe::GlossyTransmission)
        } else if u_lobe < psr + pst + pcr {
            (
                warp::square_to_cosine_hemisphere(u),
                Lobe::DiffuseReflection,
            )
        } else if self.diff_trans.is_some() {
            (
                -warp::square_to_cosine_hemisphere(u),
                Lobe::DiffuseTransmission,
            )
        } else {
            return None;
        };
        let wi = mulsign(wi_f, ci).normalize_or_zero();
        if wi.z == 0.0 || !wi.is_finite() {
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

    /// Mitsuba's albedo for AOVs (`eval_diffuse_reflectance`): the base
    /// colour, on both sides.
    pub(super) fn albedo(&self, _wo: Vec3, uv: TexPoint) -> Spectrum {
        self.base_color.eval(uv)
    }
}
