//! Scattering models: Mitsuba 3's BSDF plugins in RGB mode, with sampling,
//! evaluation and densities.
//!
//! One file per plugin, each opening with its user documentation (XML
//! parameters, defaults, what it models) and then the maths it implements:
//! [`diffuse`], [`conductor`], [`roughconductor`], [`dielectric`],
//! [`plastic`], [`twosided`], [`roughdielectric`], [`thindielectric`],
//! [`roughplastic`], [`null`], [`mask`], [`blendbsdf`], [`principled`],
//! [`principledthin`], [`normalmap`], [`bumpmap`], [`pplastic`]. Shared maths: [`fresnel`] (Fresnel equations,
//! named IORs) and [`microfacet`] (Beckmann and GGX distributions, Smith
//! masking, visible-normal sampling).
//!
//! # Interface
//!
//! All directions are world-space unit vectors; `it.wo` points back toward
//! the viewer, `wi` toward where light comes from. Internally each BSDF works
//! in the shading frame `it.shading` (z along the shading normal).
//!
//! - [`eval`]: `f(wo, wi) |cos theta_i|` of the non-delta components.
//! - [`pdf`]: the solid-angle density with which [`sample`] returns `wi`
//!   through its non-delta components (including the probability of choosing
//!   the component).
//! - [`sample`]: a direction with `weight = f |cos theta_i| / pdf`; for a
//!   Dirac lobe (`delta = true`), `pdf` is the discrete probability of the
//!   lobe and `weight` its throughput divided by it. For non-delta samples
//!   `weight == eval(wi) / pdf(wi)` and `pdf == pdf(wi)` to rounding.
//! - [`has_delta`], [`has_smooth`], [`albedo`].
//!
//! # Sides
//!
//! `diffuse`, `conductor`, `roughconductor`, `plastic`, `roughplastic`
//! (and `principled` without transmission) are one-sided, as in Mitsuba:
//! zero (and `sample` gives `None`) unless `wo` is on the front of the
//! shading frame (`cos theta_o > 0`). `dielectric` is two-sided; `twosided`
//! flips the frame by the shading side of `wo`.
//!
//! As in Mitsuba 3 (its BSDFs and its `path`, `volpath` integrators), the
//! sides are those of the shading frame alone: [`eval`], [`pdf`] and
//! [`sample`] never look at the geometric normal `n_g`. Where shading and
//! geometric normals disagree about a direction's side (near silhouettes
//! of smooth-shaded meshes) the sample is kept and the ray goes where its
//! direction points: a reflection below the geometric surface enters the
//! object (on a closed one-sided object it then finds its inside, black), a
//! camera ray that meets a triangle's geometric back on its shading front
//! is shaded. Dropping such samples (caustica until parity18) lost light
//! where Mitsuba keeps it: 3% in a furnace around a coarse smooth-shaded
//! mirror sphere, the light that `twosided` lets through the surface, and
//! 0.5% on mitsuba-data's smooth glass spheres (`test_homo_dielectric_envmap`,
//! -5.5 standard errors; parity17).
//!
//! The particle tracers (photon passes) keep that geometric test, as
//! Mitsuba 3's `ptracer` keeps its "light leak" test: [`sample_geometric`]
//! and [`eval_geometric`] drop, for every BSDF but the dielectric
//! interfaces, a direction whose side the geometric normal disagrees with
//! (a reflection needs `(wo . n_g)(wi . n_g) > 0`, a transmission `< 0`,
//! and a one-sided BSDF `wo . n_g > 0`), so photon maps and their density
//! estimates are those of the earlier sessions bit for bit.
//!
//! For the dielectric interfaces (`dielectric`, `roughdielectric`,
//! `thindielectric`) both entry points keep the samples the geometric
//! surface sees on the other side (the medium follows the geometric side,
//! as Mitsuba's `target_medium`); dropping them lost 2.9% in a furnace
//! around a coarse smooth-shaded glass sphere. Beyond Mitsuba, the radiance scaling `1 / eta^2` of such a
//! sample (and [`BsdfSample::eta`]) follows the geometric surface rather than
//! the lobe ([`geometric_eta`]): a refraction that stays on its side is not
//! scaled, a reflection that crosses is, so along any path the factors
//! telescope to `(n_first / n_last)^2` of the media it really crossed and a
//! lossless closed dielectric in a uniform environment returns it exactly
//! (Mitsuba's lobe-based scaling: 0.9999 in that furnace).

pub mod blendbsdf;
pub mod bumpmap;
pub mod conductor;
pub mod dielectric;
pub mod diffuse;
pub mod fresnel;
pub mod mask;
pub mod microfacet;
pub mod normalmap;
pub mod null;
pub mod plastic;
pub mod pplastic;
pub mod principled;
pub mod principledthin;
pub mod roughconductor;
pub mod roughdielectric;
pub mod roughplastic;
pub mod thindielectric;
pub mod twosided;

#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_energy;
#[cfg(test)]
mod tests_layered;
#[cfg(test)]
mod tests_maps;
#[cfg(test)]
mod tests_pplastic;
#[cfg(test)]
mod tests_principledthin;
#[cfg(test)]
mod tests_sides;
#[cfg(test)]
mod tests_textured;
#[cfg(test)]
mod tests_xml;

use crate::scene::texture::TexPoint;
use glam::{Vec2, Vec3};

use super::shape::Interaction;
use super::{Bsdf, Spectrum};
use crate::geometry::Frame;
use normalmap::Perturbed;

pub use blendbsdf::BlendBsdf;
pub use bumpmap::BumpMap;
pub use conductor::Conductor;
pub use dielectric::Dielectric;
pub use diffuse::Diffuse;
pub use mask::Mask;
pub use microfacet::{Microfacet, MicrofacetType};
pub use normalmap::NormalMap;
pub use null::Null;
pub use plastic::Plastic;
pub use pplastic::PPlastic;
pub use principled::Principled;
pub use principledthin::PrincipledThin;
pub use roughconductor::RoughConductor;
pub use roughdielectric::RoughDielectric;
pub use roughplastic::RoughPlastic;
pub use thindielectric::ThinDielectric;
pub use twosided::TwoSided;

/// Which kind of lobe produced a sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lobe {
    /// Cosine-weighted reflection (`diffuse`, plastics' base).
    DiffuseReflection,
    /// Microfacet reflection.
    GlossyReflection,
    /// Mirror reflection (a Dirac lobe).
    SpecularReflection,
    /// Smooth refraction or straight pass-through (a Dirac lobe).
    SpecularTransmission,
    /// Microfacet refraction.
    GlossyTransmission,
    /// Cosine-weighted transmission (`principledthin`'s `diff_trans`).
    DiffuseTransmission,
}

impl Lobe {
    /// Whether the lobe sends light to the other side of the surface.
    pub fn is_transmission(self) -> bool {
        matches!(
            self,
            Lobe::SpecularTransmission | Lobe::GlossyTransmission | Lobe::DiffuseTransmission
        )
    }
}

/// A sampled incident direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BsdfSample {
    /// Sampled incident direction (world space, unit).
    pub wi: Vec3,
    /// `f(wo, wi) |cos theta_i| / pdf`; for delta lobes, the lobe's
    /// throughput divided by the probability of choosing it. Includes the
    /// `1 / eta^2` radiance scaling for refraction.
    pub weight: Spectrum,
    /// Solid-angle density of `wi`; for delta lobes, the discrete
    /// probability of choosing the lobe.
    pub pdf: f32,
    /// `wi` came from a Dirac lobe.
    pub delta: bool,
    /// Which kind of lobe produced it.
    pub lobe: Lobe,
    /// For transmission, the relative index crossed in the direction of
    /// travel (`n` on the side of `wi` over `n` on the side of `wo`), the
    /// ratio used for the radiance scaling; 1 otherwise.
    pub eta: f32,
    /// A pass-through (Mitsuba 3's `BSDFFlags::Null`): `wi = -wo`, no
    /// surface event. Set by `null` and by thindielectric's transmission;
    /// volpath steps through such a sample like a medium boundary, without
    /// counting a bounce or moving the MIS reference vertex.
    pub null: bool,
}

impl Bsdf {
    /// Mitsuba's `diffuse` with a constant reflectance.
    pub fn diffuse(reflectance: Spectrum) -> Bsdf {
        Bsdf::Diffuse(Diffuse::new(reflectance))
    }

    /// Whether the BSDF is black from the back (Mitsuba's one-sided models).
    fn one_sided(&self) -> bool {
        match self {
            Bsdf::Diffuse(_)
            | Bsdf::Conductor(_)
            | Bsdf::RoughConductor(_)
            | Bsdf::Plastic(_)
            | Bsdf::RoughPlastic(_)
            | Bsdf::PPlastic(_) => true,
            Bsdf::Principled(p) => p.one_sided(),
            _ => false,
        }
    }

    /// The frame the BSDF is evaluated in: Mitsuba's tangent frame for the
    /// anisotropic models, else the shading frame.
    #[inline]
    fn frame(&self, it: &Interaction) -> Frame {
        let aniso = match self {
            Bsdf::RoughConductor(r) => {
                r.distribution.alpha_u != r.distribution.alpha_v
                    || r.alpha_texture.as_ref().is_some_and(|t| t.u != t.v)
            }
            Bsdf::RoughDielectric(r) => {
                r.distribution.alpha_u != r.distribution.alpha_v
                    || r.alpha_texture.as_ref().is_some_and(|t| t.u != t.v)
            }
            Bsdf::Principled(p) => p.is_anisotropic(),
            Bsdf::PrincipledThin(p) => p.is_anisotropic(),
            Bsdf::PPlastic(p) => p.is_anisotropic(),
            _ => false,
        };
        if aniso {
            it.tangent_frame()
        } else {
            it.shading
        }
    }

    /// The perturbed interaction and nested BSDF of a `normalmap` or
    /// `bumpmap` (`None` for other BSDFs, and where the perturbed normal is
    /// degenerate).
    fn perturbed(&self, it: &Interaction) -> Option<(&Bsdf, Perturbed)> {
        match self {
            Bsdf::NormalMap(m) => Some((&m.nested, m.perturb(it)?)),
            Bsdf::BumpMap(m) => Some((&m.nested, m.perturb(it)?)),
            _ => None,
        }
    }

    /// Whether any component transmits light (`twosided` refuses these).
    pub fn has_transmission(&self) -> bool {
        match self {
            Bsdf::Dielectric(_) | Bsdf::RoughDielectric(_) | Bsdf::ThinDielectric(_) => true,
            Bsdf::Mask(m) => m.nested.has_transmission(),
            Bsdf::NormalMap(m) => m.nested.has_transmission(),
            Bsdf::BumpMap(m) => m.nested.has_transmission(),
            Bsdf::Principled(p) => !p.one_sided(),
            Bsdf::PrincipledThin(p) => p.transmits(),
            Bsdf::Blend(b) => b.a.has_transmission() || b.b.has_transmission(),
            Bsdf::TwoSided(t) => {
                t.front.has_transmission() || t.back.as_ref().is_some_and(|b| b.has_transmission())
            }
            _ => false,
        }
    }
}

/// The geometric-normal test of the module documentation ("Sides"), plus
/// the one-sided test of `wo` against the geometric normal: applied only by
/// the particle tracers' entry points (`GEO`), always true for [`eval`],
/// [`pdf`] and [`sample`] (Mitsuba 3's convention).
#[inline]
fn geometry_ok<const GEO: bool>(b: &Bsdf, it: &Interaction, wi: Vec3, transmission: bool) -> bool {
    if !GEO {
        return true;
    }
    let go = it.wo.dot(it.point.n);
    if b.one_sided() && !(go > 0.0) {
        return false;
    }
    let g = go * wi.dot(it.point.n);
    if transmission {
        g < 0.0
    } else {
        g > 0.0
    }
}

/// The relative index of a dielectric interface (`int_ior / ext_ior`; 1 for
/// `thindielectric`, whose two sides are the same medium), `None` for the
/// BSDFs to which [`geometry_ok`] applies.
#[inline]
fn interface_eta(b: &Bsdf) -> Option<f32> {
    match b {
        Bsdf::Dielectric(d) => Some(d.eta),
        Bsdf::RoughDielectric(r) => Some(r.eta),
        Bsdf::ThinDielectric(_) => Some(1.0),
        _ => None,
    }
}

/// The relative index a dielectric lobe scaled its radiance by, from the
/// shading-frame sides of `wo` and `wi` (as `roughdielectric` and
/// `fresnel::dielectric` decide it): `eta` entering, `1 / eta` leaving, 1 for
/// a reflection.
#[inline]
fn shading_eta(eta: f32, cos_o: f32, cos_i: f32) -> f32 {
    if cos_o * cos_i < 0.0 {
        if cos_o > 0.0 {
            eta
        } else {
            1.0 / eta
        }
    } else {
        1.0
    }
}

/// The radiance scaling of a dielectric sample made to follow the geometric
/// surface (module documentation, "Sides"): with `go = wo . n_g`, `gi = wi .
/// n_g` and `eta_s` the relative index the lobe scaled by (`1 / eta_s^2`,
/// Veach 1997 §5.2, Mitsuba's `TransportMode::Radiance` factor), returns the
/// factor `(eta_s / eta_g)^2` that turns that scaling into `1 / eta_g^2` and
/// `eta_g`, the index really crossed: `eta` (`int_ior / ext_ior`) entering
/// against `n_g`, `1 / eta` leaving, 1 where `wi` stays on the side of `wo`.
/// The factor is exactly 1 where the shading and geometric sides agree.
#[inline]
pub(crate) fn geometric_eta(eta: f32, go: f32, gi: f32, eta_s: f32) -> (f32, f32) {
    let eta_g = if go * gi < 0.0 {
        if go > 0.0 {
            eta
        } else {
            1.0 / eta
        }
    } else {
        1.0
    };
    if eta_g == eta_s {
        (1.0, eta_g)
    } else {
        let r = eta_s / eta_g;
        (r * r, eta_g)
    }
}

/// `f(wo, wi) |cos theta_i|` of the non-delta components (0 for pure delta
/// BSDFs), the sides from the shading frame alone (module documentation,
/// "Sides").
pub fn eval(b: &Bsdf, it: &Interaction, wi: Vec3) -> Spectrum {
    eval_g::<false>(b, it, wi)
}

/// [`eval`] with the geometric-normal test of the particle tracers (module
/// documentation, "Sides"): what the photon density estimates evaluate.
pub fn eval_geometric(b: &Bsdf, it: &Interaction, wi: Vec3) -> Spectrum {
    eval_g::<true>(b, it, wi)
}

/// [`eval`] (`GEO` false) or [`eval_geometric`] (`GEO` true).
fn eval_g<const GEO: bool>(b: &Bsdf, it: &Interaction, wi: Vec3) -> Spectrum {
    match b {
        Bsdf::TwoSided(t) => {
            return match t.resolve(it) {
                Some((inner, it2)) => eval_g::<GEO>(inner, &it2, wi),
                None => Vec3::ZERO,
            };
        }
        Bsdf::Mask(m) => return eval_g::<GEO>(&m.nested, it, wi),
        Bsdf::Blend(bl) => {
            let w = bl.weight_at(it.tex());
            return eval_g::<GEO>(&bl.a, it, wi) * (1.0 - w) + eval_g::<GEO>(&bl.b, it, wi) * w;
        }
        Bsdf::NormalMap(_) | Bsdf::BumpMap(_) => {
            return match b.perturbed(it) {
                Some((inner, p)) if p.side_ok(wi) => eval_g::<GEO>(inner, &p.it, wi) * p.term(wi),
                _ => Vec3::ZERO,
            };
        }
        _ => {}
    }
    let fr = b.frame(it);
    let wo_l = fr.to_local(it.wo);
    let wi_l = fr.to_local(wi);
    if let Some(eta) = interface_eta(b) {
        let f = eval_local(b, wo_l, wi_l, it.tex());
        let n = it.point.n;
        let eta_s = shading_eta(eta, wo_l.z, wi_l.z);
        let (k, _) = geometric_eta(eta, it.wo.dot(n), wi.dot(n), eta_s);
        return if k == 1.0 { f } else { f * k };
    }
    if !geometry_ok::<GEO>(b, it, wi, wo_l.z * wi_l.z < 0.0) {
        return Vec3::ZERO;
    }
    eval_local(b, wo_l, wi_l, it.tex())
}

/// `eval` of a plain (non-wrapper) BSDF in its local frame.
#[inline]
fn eval_local(b: &Bsdf, wo_l: Vec3, wi_l: Vec3, uv: TexPoint) -> Spectrum {
    match b {
        Bsdf::Diffuse(d) => d.eval(wo_l, wi_l, uv),
        Bsdf::RoughConductor(r) => r.eval(wo_l, wi_l, uv),
        Bsdf::Plastic(p) => p.eval(wo_l, wi_l, uv),
        Bsdf::RoughDielectric(r) => r.eval(wo_l, wi_l, uv),
        Bsdf::RoughPlastic(r) => r.eval(wo_l, wi_l, uv),
        Bsdf::PPlastic(p) => p.eval(wo_l, wi_l, uv),
        Bsdf::Principled(p) => p.eval(wo_l, wi_l, uv),
        Bsdf::PrincipledThin(p) => p.eval(wo_l, wi_l, uv),
        _ => Vec3::ZERO,
    }
}

/// `pdf` of a plain (non-wrapper) BSDF in its local frame.
#[inline]
fn pdf_local(b: &Bsdf, wo_l: Vec3, wi_l: Vec3, uv: TexPoint) -> f32 {
    match b {
        Bsdf::Diffuse(d) => d.pdf(wo_l, wi_l),
        Bsdf::RoughConductor(r) => r.pdf(wo_l, wi_l, uv),
        Bsdf::Plastic(p) => p.pdf(wo_l, wi_l),
        Bsdf::RoughDielectric(r) => r.pdf(wo_l, wi_l, uv),
        Bsdf::RoughPlastic(r) => r.pdf(wo_l, wi_l),
        Bsdf::PPlastic(p) => p.pdf(wo_l, wi_l, uv),
        Bsdf::Principled(p) => p.pdf(wo_l, wi_l, uv),
        Bsdf::PrincipledThin(p) => p.pdf(wo_l, wi_l, uv),
        _ => 0.0,
    }
}

/// Solid-angle density with which [`sample`] returns `wi` through its
/// non-delta components.
pub fn pdf(b: &Bsdf, it: &Interaction, wi: Vec3) -> f32 {
    pdf_g::<false>(b, it, wi)
}

/// [`pdf`] (`GEO` false) or the density of [`sample_geometric`] (`GEO` true).
fn pdf_g<const GEO: bool>(b: &Bsdf, it: &Interaction, wi: Vec3) -> f32 {
    match b {
        Bsdf::TwoSided(t) => {
            return match t.resolve(it) {
                Some((inner, it2)) => pdf_g::<GEO>(inner, &it2, wi),
                None => 0.0,
            };
        }
        Bsdf::Mask(m) => return pdf_g::<GEO>(&m.nested, it, wi),
        Bsdf::Blend(bl) => {
            let w = bl.weight_at(it.tex());
            return pdf_g::<GEO>(&bl.a, it, wi) * (1.0 - w) + pdf_g::<GEO>(&bl.b, it, wi) * w;
        }
        Bsdf::NormalMap(_) | Bsdf::BumpMap(_) => {
            return match b.perturbed(it) {
                Some((inner, p)) if p.side_ok(wi) => pdf_g::<GEO>(inner, &p.it, wi),
                _ => 0.0,
            };
        }
        _ => {}
    }
    let fr = b.frame(it);
    let wo_l = fr.to_local(it.wo);
    let wi_l = fr.to_local(wi);
    if interface_eta(b).is_none() && !geometry_ok::<GEO>(b, it, wi, wo_l.z * wi_l.z < 0.0) {
        return 0.0;
    }
    pdf_local(b, wo_l, wi_l, it.tex())
}

/// [`eval`] and [`pdf`] of the same direction at once (what next-event
/// estimation needs for its MIS weight): the same values, bit for bit. For
/// `diffuse`, the commonest case, the shading-frame transforms are done
/// once; every other BSDF calls the two.
#[inline]
pub fn eval_pdf(b: &Bsdf, it: &Interaction, wi: Vec3) -> (Spectrum, f32) {
    let Bsdf::Diffuse(d) = b else {
        return (eval(b, it, wi), pdf(b, it, wi));
    };
    let wo_l = it.shading.to_local(it.wo);
    let wi_l = it.shading.to_local(wi);
    (d.eval(wo_l, wi_l, it.tex()), d.pdf(wo_l, wi_l))
}

/// Sample an incident direction. `u_lobe` chooses among components, `u`
/// drives the direction. `None` where nothing can be sampled (the back of a
/// one-sided BSDF in the shading frame, a degenerate density).
///
/// `diffuse` is sampled inline at the caller ([`sample_diffuse`]); every
/// other BSDF goes through the general, recursive [`sample_any`].
#[inline]
pub fn sample(b: &Bsdf, it: &Interaction, u_lobe: f32, u: Vec2) -> Option<BsdfSample> {
    sample_g::<false>(b, it, u_lobe, u)
}

/// [`sample`] with the particle tracers' geometric-normal test (module
/// documentation, "Sides"; Mitsuba 3's `ptracer` drops such samples too):
/// `None` also where a non-dielectric lobe's direction, or `wo` of a
/// one-sided BSDF, is on the wrong side of the geometric normal. The same
/// random numbers and, where both give a sample, the same sample.
#[inline]
pub fn sample_geometric(b: &Bsdf, it: &Interaction, u_lobe: f32, u: Vec2) -> Option<BsdfSample> {
    sample_g::<true>(b, it, u_lobe, u)
}

/// [`sample`] (`GEO` false) or [`sample_geometric`] (`GEO` true).
#[inline]
fn sample_g<const GEO: bool>(
    b: &Bsdf,
    it: &Interaction,
    u_lobe: f32,
    u: Vec2,
) -> Option<BsdfSample> {
    match b {
        Bsdf::Diffuse(d) => sample_diffuse::<GEO>(d, it, u),
        _ => sample_any::<GEO>(b, it, u_lobe, u),
    }
}

/// [`sample_g`] of any BSDF (wrappers recurse through [`sample_g`]).
fn sample_any<const GEO: bool>(
    b: &Bsdf,
    it: &Interaction,
    u_lobe: f32,
    u: Vec2,
) -> Option<BsdfSample> {
    match b {
        Bsdf::TwoSided(t) => {
            let (inner, it2) = t.resolve(it)?;
            return sample_g::<GEO>(inner, &it2, u_lobe, u);
        }
        Bsdf::Mask(m) => return sample_g::<GEO>(&m.nested, it, u_lobe, u),
        Bsdf::Blend(bl) => return sample_blend::<GEO>(b, bl, it, u_lobe, u),
        Bsdf::NormalMap(_) | Bsdf::BumpMap(_) => {
            let (inner, p) = b.perturbed(it)?;
            let mut s = sample_g::<GEO>(inner, &p.it, u_lobe, u)?;
            if !p.side_ok(s.wi) {
                return None;
            }
            s.weight *= p.term(s.wi);
            let ok = s.weight.is_finite() && s.weight.max_element() > 0.0;
            return ok.then_some(s);
        }
        _ => {}
    }
    sample_plain::<GEO>(b, it, u_lobe, u)
}

/// [`sample_g`] of a plain (non-wrapper) BSDF through the general dispatch
/// (`diffuse` takes [`sample_diffuse`], which is tested against this).
fn sample_plain<const GEO: bool>(
    b: &Bsdf,
    it: &Interaction,
    u_lobe: f32,
    u: Vec2,
) -> Option<BsdfSample> {
    let fr = b.frame(it);
    let wo_l = fr.to_local(it.wo);
    if GEO && b.one_sided() && !(it.wo.dot(it.point.n) > 0.0) {
        return None;
    }
    let uv = it.tex();
    let s = match b {
        Bsdf::Diffuse(d) => d.sample(wo_l, uv, u),
        Bsdf::Conductor(c) => c.sample(wo_l, uv),
        Bsdf::RoughConductor(r) => r.sample(wo_l, uv, u),
        Bsdf::Dielectric(d) => d.sample(wo_l, uv, u_lobe),
        Bsdf::Plastic(p) => p.sample(wo_l, uv, u_lobe, u),
        Bsdf::RoughDielectric(r) => r.sample(wo_l, uv, u_lobe, u),
        Bsdf::ThinDielectric(t) => t.sample(wo_l, uv, u_lobe),
        Bsdf::RoughPlastic(r) => r.sample(wo_l, uv, u_lobe, u),
        Bsdf::PPlastic(p) => p.sample(wo_l, uv, u_lobe, u),
        Bsdf::Null(n) => n.sample(wo_l),
        Bsdf::Principled(p) => p.sample(wo_l, uv, u_lobe, u),
        Bsdf::PrincipledThin(p) => p.sample(wo_l, uv, u_lobe, u),
        Bsdf::TwoSided(_)
        | Bsdf::Mask(_)
        | Bsdf::Blend(_)
        | Bsdf::NormalMap(_)
        | Bsdf::BumpMap(_) => None,
    }?;
    let wi = fr.to_world(s.wi).normalize_or_zero();
    let eta = interface_eta(b);
    if wi == Vec3::ZERO
        || (eta.is_none() && !geometry_ok::<GEO>(b, it, wi, s.lobe.is_transmission()))
    {
        return None;
    }
    let mut s = BsdfSample { wi, ..s };
    // Lambertian: weight = reflectance and pdf = cos/pi are exact in local
    // coordinates and insensitive to the last bits of wi; skip the recompute.
    if !s.delta && !matches!(b, Bsdf::Diffuse(_)) {
        // Density and weight of the world-space direction returned, through
        // the same code as pdf() and eval(): narrow lobes (small alpha, or
        // grazing half vectors) are so sensitive to the last bits of `wi`
        // that the local values could differ from pdf(wi) by 1e-4.
        let wi_l = fr.to_local(wi);
        s.pdf = pdf_local(b, wo_l, wi_l, uv);
        s.weight = eval_local(b, wo_l, wi_l, uv) / s.pdf;
        if let Some(eta) = eta {
            // The lobe's scaling as `eval` reads it from the sides of wi.
            s.eta = shading_eta(eta, wo_l.z, wi_l.z);
        }
    }
    if let Some(eta) = eta {
        let n = it.point.n;
        let (k, eta_g) = geometric_eta(eta, it.wo.dot(n), wi.dot(n), s.eta);
        if k != 1.0 {
            s.weight *= k;
        }
        s.eta = eta_g;
    }
    let ok = s.weight.is_finite() && s.pdf > 0.0 && s.pdf.is_finite();
    ok.then_some(s)
}

/// [`sample_g`] of a plain `diffuse`, the commonest case, without the
/// general dispatch (the frame choice, the lobe match, the one-sided test
/// done twice): the same tests on the same values, so the same sample bit
/// for bit (tested against [`sample_plain`]).
#[inline]
fn sample_diffuse<const GEO: bool>(d: &Diffuse, it: &Interaction, u: Vec2) -> Option<BsdfSample> {
    let go = it.wo.dot(it.point.n);
    if GEO && !(go > 0.0) {
        return None;
    }
    let s = d.sample(it.shading.to_local(it.wo), it.tex(), u)?;
    let wi = it.shading.to_world(s.wi).normalize_or_zero();
    if wi == Vec3::ZERO || (GEO && !(go * wi.dot(it.point.n) > 0.0)) {
        return None;
    }
    let ok = s.weight.is_finite() && s.pdf > 0.0 && s.pdf.is_finite();
    ok.then_some(BsdfSample { wi, ..s })
}

/// [`sample`] of a `blendbsdf` (see [`blendbsdf`] for the weights).
fn sample_blend<const GEO: bool>(
    b: &Bsdf,
    bl: &BlendBsdf,
    it: &Interaction,
    u_lobe: f32,
    u: Vec2,
) -> Option<BsdfSample> {
    let w = bl.weight_at(it.tex());
    // Reuse u_lobe for the component's own choice, rescaled to [0, 1).
    let (inner, p, u2) = if u_lobe < w {
        (&bl.b, w, u_lobe / w)
    } else {
        (&bl.a, 1.0 - w, (u_lobe - w) / (1.0 - w))
    };
    let mut s = sample_g::<GEO>(inner, it, u2.min(1.0 - f32::EPSILON / 2.0), u)?;
    if s.delta {
        s.pdf *= p;
    } else {
        s.pdf = pdf_g::<GEO>(b, it, s.wi);
        s.weight = eval_g::<GEO>(b, it, s.wi) / s.pdf;
    }
    let ok = s.weight.is_finite() && s.pdf > 0.0 && s.pdf.is_finite();
    ok.then_some(s)
}

/// Any Dirac component (ideal mirror, smooth glass, plastic's coat)?
pub fn has_delta(b: &Bsdf) -> bool {
    match b {
        Bsdf::Diffuse(_)
        | Bsdf::RoughConductor(_)
        | Bsdf::RoughDielectric(_)
        | Bsdf::RoughPlastic(_)
        | Bsdf::PPlastic(_)
        | Bsdf::Principled(_)
        | Bsdf::PrincipledThin(_) => false,
        Bsdf::NormalMap(m) => has_delta(&m.nested),
        Bsdf::BumpMap(m) => has_delta(&m.nested),
        Bsdf::Conductor(_) | Bsdf::Dielectric(_) | Bsdf::Plastic(_) | Bsdf::ThinDielectric(_) => {
            true
        }
        // Never reached (removed at the intersection): neither delta nor
        // smooth, so photon mapping neither aims caustic photons at it nor
        // stores photons on it.
        Bsdf::Null(_) => false,
        Bsdf::Mask(m) => has_delta(&m.nested),
        Bsdf::Blend(bl) => has_delta(&bl.a) || has_delta(&bl.b),
        Bsdf::TwoSided(t) => has_delta(&t.front) || t.back.as_ref().is_some_and(|b| has_delta(b)),
    }
}

/// The fraction of light `b` lets straight through at `it` as a null
/// interaction (Mitsuba 3's `eval_null_transmission`): `(1 - R') T_s` for
/// `thindielectric`, whose transmission lobe Mitsuba flags `Null`; `None`
/// for every other BSDF (`null` itself is stepped through before any BSDF
/// is asked).
pub fn null_transmission(b: &Bsdf, it: &Interaction) -> Option<Spectrum> {
    match b {
        Bsdf::ThinDielectric(t) => Some(t.null_transmission(b.frame(it).to_local(it.wo), it.tex())),
        _ => None,
    }
}

/// Any non-delta component (where next-event estimation is useful)?
/// The plain BSDFs answer inline at the caller; wrappers recurse through
/// [`has_smooth_nested`].
#[inline]
pub fn has_smooth(b: &Bsdf) -> bool {
    match b {
        Bsdf::Diffuse(_)
        | Bsdf::RoughConductor(_)
        | Bsdf::Plastic(_)
        | Bsdf::RoughDielectric(_)
        | Bsdf::RoughPlastic(_)
        | Bsdf::PPlastic(_)
        | Bsdf::Principled(_)
        | Bsdf::PrincipledThin(_) => true,
        Bsdf::Conductor(_) | Bsdf::Dielectric(_) | Bsdf::ThinDielectric(_) | Bsdf::Null(_) => false,
        _ => has_smooth_nested(b),
    }
}

/// [`has_smooth`] of the wrapper BSDFs (recursive, so out of line).
fn has_smooth_nested(b: &Bsdf) -> bool {
    match b {
        Bsdf::Diffuse(_)
        | Bsdf::RoughConductor(_)
        | Bsdf::Plastic(_)
        | Bsdf::RoughDielectric(_)
        | Bsdf::RoughPlastic(_)
        | Bsdf::PPlastic(_)
        | Bsdf::Principled(_)
        | Bsdf::PrincipledThin(_) => true,
        Bsdf::NormalMap(m) => has_smooth(&m.nested),
        Bsdf::BumpMap(m) => has_smooth(&m.nested),
        Bsdf::Conductor(_) | Bsdf::Dielectric(_) | Bsdf::ThinDielectric(_) | Bsdf::Null(_) => false,
        Bsdf::Mask(m) => has_smooth(&m.nested),
        Bsdf::Blend(bl) => has_smooth(&bl.a) || has_smooth(&bl.b),
        Bsdf::TwoSided(t) => has_smooth(&t.front) || t.back.as_ref().is_some_and(|b| has_smooth(b)),
    }
}

/// Directional albedo estimate at `it` for the outgoing direction `it.wo`
/// (for AOVs and photon scattering): `diffuse` its reflectance; `conductor`
/// and `roughconductor` `R F(cos theta_o)` (for the rough one an upper
/// bound: it leaves out the single-scattering energy loss); `dielectric`
/// `F R_s + (1 - F) T_s` (without the radiance scaling); `plastic` the exact
/// integral `R_s F_o + rho' (1 - F_o)(1 - F_dr(eta)) / eta^2`. Zero where
/// `wo` is on the back (of the shading frame, as [`eval`]) of a one-sided
/// BSDF.
pub fn albedo(b: &Bsdf, it: &Interaction) -> Spectrum {
    match b {
        Bsdf::TwoSided(t) => {
            return match t.resolve(it) {
                Some((inner, it2)) => albedo(inner, &it2),
                None => Vec3::ZERO,
            };
        }
        Bsdf::Mask(m) => return albedo(&m.nested, it),
        Bsdf::Blend(bl) => {
            let w = bl.weight_at(it.tex());
            return albedo(&bl.a, it) * (1.0 - w) + albedo(&bl.b, it) * w;
        }
        Bsdf::NormalMap(_) | Bsdf::BumpMap(_) => {
            return match b.perturbed(it) {
                Some((inner, p)) => albedo(inner, &p.it),
                None => Vec3::ZERO,
            };
        }
        _ => {}
    }
    let wo_l = b.frame(it).to_local(it.wo);
    let uv = it.tex();
    match b {
        Bsdf::Diffuse(d) => d.albedo(wo_l, uv),
        Bsdf::Conductor(c) => c.albedo(wo_l, uv),
        Bsdf::RoughConductor(r) => r.albedo(wo_l, uv),
        Bsdf::Dielectric(d) => d.albedo(wo_l, uv),
        Bsdf::Plastic(p) => p.albedo(wo_l, uv),
        Bsdf::RoughDielectric(r) => r.albedo(wo_l, uv),
        Bsdf::ThinDielectric(t) => t.albedo(wo_l, uv),
        Bsdf::RoughPlastic(r) => r.albedo(wo_l, uv),
        Bsdf::PPlastic(p) => p.albedo(wo_l, uv),
        Bsdf::Principled(p) => p.albedo(wo_l, uv),
        Bsdf::PrincipledThin(p) => p.albedo(wo_l, uv),
        // Null: light passes unchanged (albedo 1 by transmission).
        Bsdf::Null(_) => Vec3::ONE,
        Bsdf::TwoSided(_)
        | Bsdf::Mask(_)
        | Bsdf::Blend(_)
        | Bsdf::NormalMap(_)
        | Bsdf::BumpMap(_) => Vec3::ZERO,
    }
}

/// The reflectance `rho` at `it` of a purely Lambertian BSDF (`diffuse`, or
/// `twosided` around one), whose value is `rho / pi` so that the reflected
/// radiance is `rho E / pi` for irradiance `E`: where the irradiance cache
/// applies. `None` for every other BSDF; black from the back of a one-sided
/// `diffuse`.
pub fn lambertian_reflectance(b: &Bsdf, it: &Interaction) -> Option<Spectrum> {
    match b {
        Bsdf::Diffuse(_) => Some(albedo(b, it)),
        Bsdf::TwoSided(t) => match t.resolve(it) {
            Some((inner @ Bsdf::Diffuse(_), it2)) => Some(albedo(inner, &it2)),
            Some(_) => None,
            None => Some(Spectrum::ZERO),
        },
        // The pass-through was decided at the intersection.
        Bsdf::Mask(m) => lambertian_reflectance(&m.nested, it),
        _ => None,
    }
}

/// The probability that a ray meets a surface with BSDF `b` at texture
/// coordinates `uv`, rather than passing through it: 0 for `null`, the
/// opacity for `mask` (times that of what it nests), 1 for everything else.
/// `twosided` with one nested BSDF passes the question on. Applied at the
/// intersection by [`crate::accel::passthrough`].
pub fn opacity(b: &Bsdf, uv: TexPoint) -> f32 {
    match b {
        Bsdf::Null(_) => 0.0,
        Bsdf::Mask(m) => m.opacity_at(uv) * opacity(&m.nested, uv),
        Bsdf::TwoSided(TwoSided { front, back: None }) => opacity(front, uv),
        _ => 1.0,
    }
}

/// Whether [`opacity`] can be below 1 anywhere (the shape needs the
/// pass-through test).
pub fn can_pass_through(b: &Bsdf) -> bool {
    match b {
        Bsdf::Null(_) | Bsdf::Mask(_) => true,
        Bsdf::TwoSided(TwoSided { front, back: None }) => can_pass_through(front),
        _ => false,
    }
}

#[cfg(test)]
mod eval_pdf_tests {
    use super::*;
    use crate::geometry::Frame;
    use crate::sampling::{warp, Sampler};

    /// `diffuse`'s own `sample` returns what the general path returns, bit
    /// for bit (or `None` alike), over random frames, tilted geometric
    /// normals, both sides and a textured-like spread of reflectances.
    #[test]
    fn sample_diffuse_is_the_general_path() {
        let bsdfs = [
            Bsdf::diffuse(Vec3::new(0.7, 0.5, 0.2)),
            Bsdf::diffuse(Vec3::ZERO),
        ];
        let (mut some, mut some_g) = (0, 0);
        for i in 0..20000u64 {
            let mut s = Sampler::new(11, i, 0);
            let ns = warp::square_to_uniform_sphere(s.next_2d());
            let tilt = warp::square_to_uniform_sphere(s.next_2d()) * 0.3;
            let mut it = tests::interaction(Vec3::Z);
            it.point.n = (ns + tilt).normalize();
            it.shading = Frame::from_normal(ns);
            it.uv = s.next_2d();
            it.wo = warp::square_to_uniform_sphere(s.next_2d());
            let u = s.next_2d();
            for b in &bsdfs {
                let fast = sample(b, &it, 0.5, u);
                let general = sample_plain::<false>(b, &it, 0.5, u);
                let (fast_g, general_g) = (
                    sample_geometric(b, &it, 0.5, u),
                    sample_plain::<true>(b, &it, 0.5, u),
                );
                some += fast.is_some() as u32;
                let key = |x: Option<BsdfSample>| {
                    x.map(|x| {
                        (
                            x.wi.to_array().map(f32::to_bits),
                            x.weight.to_array().map(f32::to_bits),
                            x.pdf.to_bits(),
                            x.delta,
                            x.lobe,
                            x.eta.to_bits(),
                        )
                    })
                };
                assert_eq!(key(fast), key(general));
                assert_eq!(key(fast_g), key(general_g));
                some_g += fast_g.is_some() as u32;
            }
        }
        // Both outcomes occur (wo on either side of the normals), and the
        // geometric test drops some samples the shading frame keeps.
        assert!(some > 5000 && some < 35000, "{some}");
        assert!(some_g > 5000 && some_g < some, "{some_g} {some}");
    }

    /// `eval_pdf` returns what `eval` and `pdf` return, bit for bit, for
    /// `diffuse` (its own code) and the others (which call the two), over
    /// random frames, tilted geometric normals and directions on both sides.
    #[test]
    fn eval_pdf_is_eval_and_pdf() {
        let bsdfs = [
            Bsdf::diffuse(Vec3::new(0.7, 0.5, 0.2)),
            tests::gold_like(MicrofacetType::Ggx, 0.3),
            tests::plastic(0.5, 1.5, false),
            Bsdf::Dielectric(Dielectric::new(1.5)),
        ];
        for i in 0..4000u64 {
            let mut s = Sampler::new(9, i, 0);
            let ns = warp::square_to_uniform_sphere(s.next_2d());
            let tilt = warp::square_to_uniform_sphere(s.next_2d()) * 0.3;
            let mut it = tests::interaction(Vec3::Z);
            it.point.n = (ns + tilt).normalize();
            it.shading = Frame::from_normal(ns);
            it.uv = s.next_2d();
            it.wo = warp::square_to_uniform_sphere(s.next_2d());
            let wi = warp::square_to_uniform_sphere(s.next_2d());
            for b in &bsdfs {
                let (f, p) = eval_pdf(b, &it, wi);
                let (fe, pe) = (eval(b, &it, wi), pdf(b, &it, wi));
                assert_eq!(
                    f.to_array().map(f32::to_bits),
                    fe.to_array().map(f32::to_bits)
                );
                assert_eq!(p.to_bits(), pe.to_bits());
            }
        }
    }
}
