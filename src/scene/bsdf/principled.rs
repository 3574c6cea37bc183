//! # `principled`: Disney's principled BSDF (what Blender's exporter writes)
//!
//! ```xml
//! <bsdf type="principled">
//!     <rgb name="base_color" value="0.8, 0.3, 0.2"/>
//!     <float name="metallic" value="0.3"/>
//!     <float name="roughness" value="0.4"/>
//!     <float name="clearcoat" value="0.5"/>
//!     <float name="spec_trans" value="0.2"/>
//! </bsdf>
//! ```
//!
//! | Parameter | Type | Default |
//! |---|---|---|
//! | `base_color` | `rgb`/`float`/`spectrum`, or a texture | 0.5 |
//! | `roughness` | float or texture | 0.5 |
//! | `anisotropic` | float or texture | 0 |
//! | `metallic` | float or texture | 0 |
//! | `spec_trans` | float or texture | 0 |
//! | `eta` | float (interior / exterior IOR; not with `specular`) | from `specular` |
//! | `specular` | float (not with `eta`) | 0.5 (`eta` 1.5) |
//! | `spec_tint` | float or texture | 0 |
//! | `sheen` | float or texture | 0 |
//! | `sheen_tint` | float or texture | 0 |
//! | `flatness` | float or texture | 0 |
//! | `clearcoat` | float or texture | 0 |
//! | `clearcoat_gloss` | float or texture | 0 |
//! | `diffuse_reflectance_sampling_rate` | float | 1 |
//! | `main_specular_sampling_rate` | float | 1 |
//! | `clearcoat_sampling_rate` | float | 1 (Mitsuba's code; its docs say 0) |
//!
//! Mitsuba 3.9.1's `src/bsdfs/principled.cpp` and `principledhelpers.h`
//! (Burley 2012, "Physically Based Shading at Disney"; Burley 2015,
//! "Extending the Disney BRDF to a BSDF with Integrated Subsurface
//! Scattering"). Scalar parameters given as RGB textures are reduced to
//! their luminance (Mitsuba's `eval_1`). A lobe whose parameter is not given
//! (or given as the float 0) is switched off entirely, as Mitsuba's
//! `get_flag` does: that changes the sampling weights and the Fresnel term.
//!
//! # Maths (Mitsuba's names: `wi` toward the viewer, here `wo`)
//!
//! With `m` metallic, `s_t` spec_trans: `w_brdf = (1 - m)(1 - s_t)`,
//! `w_bsdf = (1 - m) s_t`; GGX with `alpha = max(1e-3, r^2)` (anisotropic:
//! `r^2 / a`, `r^2 a` with `a = sqrt(1 - 0.9 anisotropic)`, along the
//! tangent `dp/du`); `h` the (generalised, upward) half vector; `F` the
//! dielectric Fresnel term at `wo . h`; `G` the separable Smith term.
//!
//! - main specular reflection: `F_p D G / (4 |cos theta_o|)` with
//!   `F_p = (1 - m)(1 - spec_tint) F + m Schlick(base_color)
//!   + (1 - m) spec_tint Schlick(tint R0(eta))` on the front and
//!   `w_bsdf F` from inside;
//! - transmission: `sqrt(base_color) w_bsdf |(1 - F) D G (wo.h)(wi.h) /
//!   (cos theta_o (wo.h + eta_path wi.h)^2)|` (radiance mode);
//! - clearcoat (front only): `clearcoat/4 Schlick(0.04) D_GTR1 G_GGX(0.25)
//!   |cos theta_i|` with GTR1 `alpha = lerp(0.1, 0.001, clearcoat_gloss)`;
//! - diffuse (front only): `w_brdf |cos theta_i| base_color / pi` times
//!   Burley's `(1 - F_i/2)(1 - F_o/2)` plus retro-reflection `R_r (F_o + F_i
//!   + F_o F_i (R_r - 1))`, `R_r = 2 r cos^2 theta_d`, blended with the
//!   Hanrahan-Krueger fake subsurface term by `flatness`;
//! - sheen (front only): `sheen (1 - m) F_d c_sheen |cos theta_i|`.
//!
//! **Sampling** (one lobe, then the full mixture density, as Mitsuba): the
//! visible GGX normals of `wo` give the main lobe, reflected with weight
//! `s(1 - w_bsdf (1 - F))` and refracted with `s w_bsdf (1 - F)` (inside:
//! `F` and `1 - F`); GTR1 normals the clearcoat, `clearcoat/4` times its
//! rate; cosine-weighted directions the diffuse lobe, `w_brdf` times its
//! rate. `pdf` is the normalised mixture over the same probabilities
//! evaluated at the direction's half vector (equal to the sampled normal for
//! the lobes whose choice depends on it), so `weight = eval / pdf`.
//!
//! # Differences from Mitsuba 3
//!
//! Mitsuba adds the sheen lobe inside the diffuse branch in its scalar
//! variants and outside it in its vectorised ones when some other lane has a
//! diffuse part; caustica follows the scalar variant (sheen needs `w_brdf >
//! 0`). From inside a material whose transmission weight is 0 at that point
//! Mitsuba's `pdf()` reports a reflection density that its `sample()` never
//! produces (and `eval()` is 0 there); caustica's `pdf` is 0 there too.
//! Radiance-mode transmission only (photon tracing undoes the `1 /
//! eta^2` with [`super::BsdfSample::eta`], as for `roughdielectric`).

use crate::scene::texture::TexPoint;
use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, PI};

use super::microfacet::{Microfacet, MicrofacetType};
use super::{fresnel, BsdfSample, Lobe};
use crate::sampling::warp;
use crate::scene::texture::{luminance, Texture};
use crate::scene::Spectrum;

/// The principled BSDF. `None` for a lobe parameter not given (Mitsuba's
/// `m_has_*` flags off: the value is 0 and the lobe is skipped).
#[derive(Clone, Debug, PartialEq)]
pub struct Principled {
    /// `base_color`: colour of the diffuse, metallic and transmission lobes.
    pub base_color: Texture,
    /// `roughness`: GGX `alpha = max(1e-3, roughness^2)`.
    pub roughness: Texture,
    /// `anisotropic`: stretches `alpha` along `dp/du` (`a = sqrt(1 - 0.9 anisotropic)`).
    pub anisotropic: Option<Texture>,
    /// `metallic`: blend toward a Schlick conductor of `base_color`.
    pub metallic: Option<Texture>,
    /// `spec_trans`: weight of the dielectric transmission lobe.
    pub spec_trans: Option<Texture>,
    /// `spec_tint`: tints the dielectric specular toward `base_color`.
    pub spec_tint: Option<Texture>,
    /// `sheen`: weight of the grazing sheen lobe.
    pub sheen: Option<Texture>,
    /// `sheen_tint`: tints the sheen toward `base_color`.
    pub sheen_tint: Option<Texture>,
    /// `flatness`: blend of the diffuse lobe toward the Hanrahan-Krueger fake subsurface term.
    pub flatness: Option<Texture>,
    /// `clearcoat`: weight of the GTR1 clearcoat lobe.
    pub clearcoat: Option<Texture>,
    /// `clearcoat_gloss`: GTR1 `alpha = lerp(0.1, 0.001, clearcoat_gloss)`.
    pub clearcoat_gloss: Texture,
    /// Interior over exterior index (from `eta`, or from `specular` as
    /// `2 / (1 - sqrt(0.08 specular)) - 1`).
    pub eta: f32,
    /// `diffuse_reflectance_sampling_rate`: relative probability of sampling the diffuse lobe.
    pub diffuse_sampling_rate: f32,
    /// `main_specular_sampling_rate`: relative probability of sampling the main specular lobe.
    pub specular_sampling_rate: f32,
    /// `clearcoat_sampling_rate`: relative probability of sampling the clearcoat lobe.
    pub clearcoat_sampling_rate: f32,
}

/// A texture's scalar value: Mitsuba's `eval_1` ([`Texture::eval_1`]: the
/// float of a grey colour, else the luminance; a checkerboard's squares
/// swapped as Mitsuba's `checkerboard::eval_1` has them).
pub(super) fn scalar(t: &Texture, uv: TexPoint) -> f32 {
    t.eval_1(uv)
}

pub(super) fn opt(t: &Option<Texture>, uv: TexPoint) -> f32 {
    t.as_ref().map_or(0.0, |t| scalar(t, uv))
}

/// `clip(1 - c, 0, 1)^5`.
pub(super) fn schlick_weight(c: f32) -> f32 {
    let m = (1.0 - c).clamp(0.0, 1.0);
    let m2 = m * m;
    m2 * m2 * m
}

/// Mitsuba's `calc_schlick`: `R0 + (1 - R0) w`, with `w` at the
/// transmitted angle when the ray goes into the lower index.
pub(super) fn schlick<T>(r0: T, cos_i: f32, eta: f32) -> T
where
    T: std::ops::Mul<f32, Output = T> + std::ops::Add<f32, Output = T> + Copy,
{
    let outside = cos_i >= 0.0;
    let (eta_it, eta_ti) = if outside {
        (eta, 1.0 / eta)
    } else {
        (1.0 / eta, eta)
    };
    let ct2 = 1.0 - (1.0 - cos_i * cos_i) * eta_ti * eta_ti;
    let ct = ct2.max(0.0).sqrt();
    let w = if eta_it > 1.0 {
        schlick_weight(cos_i.abs())
    } else {
        schlick_weight(ct)
    };
    r0 * (1.0 - w) + w
}

/// `((eta - 1) / (eta + 1))^2`.
pub(super) fn r0_of(eta: f32) -> f32 {
    ((eta - 1.0) / (eta + 1.0)).powi(2)
}

/// `m` with the sign of `c` (drjit's `mulsign`, by the sign bit).
pub(super) fn mulsign(m: Vec3, c: f32) -> Vec3 {
    if c.is_sign_negative() {
        -m
    } else {
        m
    }
}

/// Mitsuba's `mac_mic_compatibility`: both directions on the sides of the
/// microfacet that the lobe needs.
pub(super) fn compatible(m: Vec3, wo: Vec3, wi: Vec3, cos_o: f32, reflection: bool) -> bool {
    let ms = mulsign(m, cos_o);
    if reflection {
        wo.dot(ms) > 0.0 && wi.dot(ms) > 0.0
    } else {
        wo.dot(ms) > 0.0 && wi.dot(-ms) > 0.0
    }
}

/// Burley's GTR1 distribution (clearcoat), `alpha < 1`.
fn gtr1_d(alpha: f32, m: Vec3) -> f32 {
    let a2 = alpha * alpha;
    let c = m.z;
    let r = (a2 - 1.0) / (PI * a2.ln() * (1.0 + (a2 - 1.0) * c * c));
    if r * c > 1e-20 {
        r
    } else {
        0.0
    }
}

fn gtr1_pdf(alpha: f32, m: Vec3) -> f32 {
    if m.z < 0.0 {
        0.0
    } else {
        m.z * gtr1_d(alpha, m)
    }
}

fn gtr1_sample(alpha: f32, u: Vec2) -> Vec3 {
    let (sin_phi, cos_phi) = (2.0 * PI * u.x).sin_cos();
    let a2 = alpha * alpha;
    let c2 = (1.0 - a2.powf(1.0 - u.y)) / (1.0 - a2);
    let s = (1.0 - c2).max(0.0).sqrt();
    let c = c2.max(0.0).sqrt();
    Vec3::new(cos_phi * s, sin_phi * s, c)
}

/// The separable GGX masking of the clearcoat (`smith_ggx1`).
fn ggx1(v: Vec3, m: Vec3, alpha: f32) -> f32 {
    if v.dot(m) * v.z <= 0.0 {
        return 0.0;
    }
    if v.z == 1.0 {
        return 1.0;
    }
    let c2 = v.z * v.z;
    let t2 = (1.0 - c2) / c2;
    2.0 / (1.0 + (1.0 + alpha * alpha * t2).sqrt())
}

/// The parameters at one point, and the quantities every call needs.
struct At {
    roughness: f32,
    metallic: f32,
    clearcoat: f32,
    brdf: f32,
    bsdf: f32,
    md: Microfacet,
}

impl Principled {
    /// `eta` from Mitsuba's `specular`.
    pub fn eta_from_specular(specular: f32) -> f32 {
        2.0 / (1.0 - (0.08 * specular).sqrt()) - 1.0
    }

    /// Whether the material is black from the back (no transmission lobe).
    pub fn one_sided(&self) -> bool {
        self.spec_trans.is_none()
    }

    fn at(&self, uv: TexPoint) -> At {
        let roughness = scalar(&self.roughness, uv);
        let metallic = opt(&self.metallic, uv);
        let spec_trans = opt(&self.spec_trans, uv);
        let r2 = roughness * roughness;
        let (ax, ay) = match &self.anisotropic {
            None => (r2.max(1e-3), r2.max(1e-3)),
            Some(t) => {
                let a = (1.0 - 0.9 * scalar(t, uv)).sqrt();
                ((r2 / a).max(1e-3), (r2 * a).max(1e-3))
            }
        };
        At {
            roughness,
            metallic,
            clearcoat: opt(&self.clearcoat, uv),
            brdf: (1.0 - metallic) * (1.0 - spec_trans),
            bsdf: if self.spec_trans.is_some() {
                (1.0 - metallic) * spec_trans
            } else {
                0.0
            },
            md: Microfacet::new(MicrofacetType::Ggx, ax, ay, true),
        }
    }

    /// Whether the anisotropic lobe is on (then the tangent frame matters).
    pub fn is_anisotropic(&self) -> bool {
        self.anisotropic.is_some()
    }

    fn clearcoat_alpha(&self, uv: TexPoint) -> f32 {
        let g = scalar(&self.clearcoat_gloss, uv);
        0.1 * (1.0 - g) + 0.001 * g
    }

    /// Lobe probabilities (diffuse, clearcoat, transmission, reflection),
    /// normalised, for Fresnel reflectance `f`; `None` if all vanish.
    fn probabilities(&self, a: &At, front: bool, f: f32) -> Option<[f32; 4]> {
        let s = self.specular_sampling_rate;
        let (pr, pt, pc, pd) = if front {
            (
                s * (1.0 - a.bsdf * (1.0 - f)),
                if self.spec_trans.is_some() {
                    s * a.bsdf * (1.0 - f)
                } else {
                    0.0
                },
                if self.clearcoat.is_some() {
                    0.25 * a.clearcoat * self.clearcoat_sampling_rate
                } else {
                    0.0
                },
                a.brdf * self.diffuse_sampling_rate,
            )
        } else {
            (
                f,
                if self.spec_trans.is_some() {
                    1.0 - f
                } else {
                    0.0
                },
                0.0,
                0.0,
            )
        };
        let total = pr + pt + pc + pd;
        (total > 0.0 && total.is_finite()).then(|| [pd / total, pc / total, pt / total, pr / total])
    }

    /// Upward half vector and whether `(wo, wi)` is a reflection;
    /// `None` at grazing `wo` or a direction in the tangent plane.
    fn half(&self, wo: Vec3, wi: Vec3) -> Option<(Vec3, bool, f32)> {
        let (ci, co) = (wo.z, wi.z);
        if ci == 0.0 || co == 0.0 {
            return None;
        }
        let reflect = ci * co > 0.0;
        let eta_path = if ci > 0.0 { self.eta } else { 1.0 / self.eta };
        let h = (wo + wi * if reflect { 1.0 } else { eta_path }).normalize_or_zero();
        if h == Vec3::ZERO {
            return None;
        }
        Some((mulsign(h, h.z), reflect, eta_path))
    }

    pub(super) fn eval(&self, wo: Vec3, wi: Vec3, uv: TexPoint) -> Spectrum {
        let Some((h, reflect, eta_path)) = self.half(wo, wi) else {
            return Vec3::ZERO;
        };
        let a = self.at(uv);
        let (ci, co) = (wo.z, wi.z);
        let front = ci > 0.0;
        let base = self.base_color.eval(uv);
        let oh = wo.dot(h);
        let ih = wi.dot(h);
        let f = fresnel::dielectric(oh, self.eta).0;
        let md = &a.md;
        let d = md.d(h);
        let g = md.g(wo, wi, h);
        let mut v = Vec3::ZERO;
        if reflect {
            let compat = compatible(h, wo, wi, ci, true);
            if compat && f > 0.0 {
                let fp = if front {
                    let mut fs = Vec3::ZERO;
                    if self.metallic.is_some() {
                        fs += schlick(base, oh, self.eta) * a.metallic;
                    }
                    let tint = opt(&self.spec_tint, uv);
                    if self.spec_tint.is_some() {
                        let lum = luminance(base);
                        let c = if lum > 0.0 { base / lum } else { Vec3::ONE };
                        let eta_it = if oh >= 0.0 { self.eta } else { 1.0 / self.eta };
                        fs +=
                            schlick(c * r0_of(eta_it), oh, self.eta) * ((1.0 - a.metallic) * tint);
                    }
                    Vec3::splat((1.0 - a.metallic) * (1.0 - tint) * f) + fs
                } else {
                    Vec3::splat(a.bsdf * f)
                };
                v += fp * (d * g / (4.0 * ci.abs()));
            }
            if compat && self.clearcoat.is_some() && a.clearcoat > 0.0 && front {
                let fcc = schlick(0.04f32, oh, self.eta);
                let dcc = gtr1_d(self.clearcoat_alpha(uv), h);
                let gcc = ggx1(wo, h, 0.25) * ggx1(wi, h, 0.25);
                v += Vec3::splat(a.clearcoat * 0.25 * fcc * dcc * gcc * co.abs());
            }
            if a.brdf > 0.0 && front {
                let fo = schlick_weight(co.abs());
                let fi = schlick_weight(ci.abs());
                let f_diff = (1.0 - 0.5 * fi) * (1.0 - 0.5 * fo);
                let cos_d = h.dot(wi);
                let rr = 2.0 * a.roughness * cos_d * cos_d;
                let f_retro = rr * (fo + fi + fo * fi * (rr - 1.0));
                let lobe = match &self.flatness {
                    Some(t) => {
                        let flat = scalar(t, uv);
                        let fss90 = rr / 2.0;
                        let fss = (1.0 - fo + fss90 * fo) * (1.0 - fi + fss90 * fi);
                        let f_ss = 1.25 * (fss * (1.0 / (co.abs() + ci.abs()) - 0.5) + 0.5);
                        (f_diff + f_retro) * (1.0 - flat) + f_ss * flat
                    }
                    None => f_diff + f_retro,
                };
                v += base * (a.brdf * co.abs() * FRAC_1_PI * lobe);
                let sheen = opt(&self.sheen, uv);
                if self.sheen.is_some() && sheen > 0.0 && 1.0 - a.metallic > 0.0 {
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
                    v += c_sheen * (sheen * (1.0 - a.metallic) * fd * co.abs());
                }
            }
        } else if !reflect
            && self.spec_trans.is_some()
            && a.bsdf > 0.0
            && f < 1.0
            && compatible(h, wo, wi, ci, false)
        {
            // Radiance mode: the 1 / eta_path^2 scale cancels eta_path^2.
            let den = oh + eta_path * ih;
            let t = ((1.0 - f) * d * g * oh * ih / (ci * den * den)).abs();
            v += base.max(Vec3::ZERO).map(f32::sqrt) * (a.bsdf * t);
        }
        if v.is_finite() {
            v
        } else {
            Vec3::ZERO
        }
    }

    pub(super) fn pdf(&self, wo: Vec3, wi: Vec3, uv: TexPoint) -> f32 {
        let Some((h, reflect, eta_path)) = self.half(wo, wi) else {
            return 0.0;
        };
        let a = self.at(uv);
        let ci = wo.z;
        let front = ci > 0.0;
        // Mitsuba's pdf() gives the back side a reflection density even
        // where sample() refuses it (no transmission weight); caustica
        // follows sample(), so that pdf is the density of the samples.
        if !(front || a.bsdf > 0.0) {
            return 0.0;
        }
        let f = fresnel::dielectric(wo.dot(h), self.eta).0;
        let Some([pd, pc, pt, pr]) = self.probabilities(&a, front, f) else {
            return 0.0;
        };
        let ih = wi.dot(h);
        let jac = if reflect || self.spec_trans.is_none() {
            (1.0 / (4.0 * ih)).abs()
        } else {
            let den = wo.dot(h) + eta_path * ih;
            (eta_path * eta_path * ih / (den * den)).abs()
        };
        let wo_up = mulsign(wo, ci);
        let mut p = 0.0;
        if reflect {
            if compatible(h, wo, wi, ci, true) {
                p += pr * a.md.pdf(wo_up, h) * jac;
                if self.clearcoat.is_some() {
                    p += pc * gtr1_pdf(self.clearcoat_alpha(uv), h) * jac;
                }
            }
            if pd > 0.0 {
                p += pd * warp::cosine_hemisphere_pdf(wi.z);
            }
        } else if self.spec_trans.is_some() && compatible(h, wo, wi, ci, false) {
            p += pt * a.md.pdf(wo_up, h) * jac;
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
        let front = ci > 0.0;
        if !(front || a.bsdf > 0.0) {
            return None;
        }
        let m = a.md.sample(mulsign(wo, ci), u);
        if m == Vec3::ZERO {
            return None;
        }
        let om = wo.dot(m);
        let (f, cos_t, eta_it, eta_ti) = fresnel::dielectric(om, self.eta);
        let [pd, pc, pt, _] = self.probabilities(&a, front, f)?;
        let (wi, lobe, eta) = if u_lobe < pd {
            (
                warp::square_to_cosine_hemisphere(u),
                Lobe::DiffuseReflection,
                1.0,
            )
        } else if u_lobe < pd + pc {
            let mc = gtr1_sample(self.clearcoat_alpha(uv), u);
            let wi = fresnel::reflect_about(wo, mc);
            if !compatible(mc, wo, wi, ci, true) {
                return None;
            }
            (wi, Lobe::GlossyReflection, 1.0)
        } else if u_lobe < pd + pc + pt {
            let wi = m * (om * eta_ti + cos_t) - wo * eta_ti;
            if !compatible(m, wo, wi, ci, false) {
                return None;
            }
            (wi, Lobe::GlossyTransmission, eta_it)
        } else {
            let wi = fresnel::reflect_about(wo, m);
            if !compatible(m, wo, wi, ci, true) {
                return None;
            }
            (wi, Lobe::GlossyReflection, 1.0)
        };
        let wi = wi.normalize_or_zero();
        if wi == Vec3::ZERO || (ci * wi.z < 0.0) != lobe.is_transmission() || wi.z == 0.0 {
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

    /// Mitsuba's albedo for AOVs (`eval_diffuse_reflectance`): the base
    /// colour; black from the back without a transmission lobe.
    pub(super) fn albedo(&self, wo: Vec3, uv: TexPoint) -> Spectrum {
        if wo.z <= 0.0 && self.one_sided() {
            return Vec3::ZERO;
        }
        self.base_color.eval(uv)
    }
}
