//! The dielectric interfaces where shading and geometric normals disagree
//! about a direction's side (module documentation, "Sides"): the sample is
//! kept, as in Mitsuba 3, and its radiance scaling follows the geometric
//! surface ([`geometric_eta`]).

use glam::{Vec2, Vec3};

use super::tests::*;
use super::*;
use crate::geometry::Frame;
use crate::sampling::{warp, Sampler};
use crate::scene::texture::Texture;

fn rough_glass(alpha: f32) -> Bsdf {
    Bsdf::RoughDielectric(RoughDielectric {
        distribution: Microfacet::new(MicrofacetType::Ggx, alpha, alpha, true),
        alpha_texture: None,
        eta: 1.5,
        specular_reflectance: Texture::Constant(Vec3::ONE),
        specular_transmittance: Texture::Constant(Vec3::ONE),
    })
}

/// A smooth refraction that the bent geometric normal sees on the side of
/// `wo` is kept (the old geometric test dropped it: its light was lost), and
/// carries no `1 / eta^2`: it crosses no index. A mirror reflection that the
/// geometric normal sees crossing is kept with the scaling of the crossing,
/// `1 / eta^2` and `eta` = 1.5 (entering). Exact values: the weights are 1
/// (refraction, `T / T`) and `(1/1.5)^2` (reflection, `R / R` times the
/// scaling), to f32 rounding.
#[test]
fn dielectric_keeps_the_samples_the_geometric_normal_disagrees_with() {
    let b = Bsdf::Dielectric(Dielectric::new(1.5));
    let wo_l = dir(60.0, 0.0);
    let mut it = interaction(wo_l);
    let (_, cos_t, _, eta_ti) = fresnel::dielectric(wo_l.z, 1.5);
    let wt = it.shading.to_world(fresnel::refract(wo_l, cos_t, eta_ti));
    // Geometric normal between wo and the refracted direction: both on its
    // front, so the refraction does not cross the geometric surface.
    it.point.n = (it.wo + wt).normalize();
    assert!(it.wo.dot(it.point.n) > 0.0 && wt.dot(it.point.n) > 0.0);
    let s = sample(&b, &it, 0.999, Vec2::new(0.5, 0.5)).expect("refraction kept");
    assert!(s.lobe.is_transmission() && s.delta);
    assert!((s.wi - wt).length() < 1e-5, "{:?} {wt:?}", s.wi);
    assert!(
        (s.weight - Vec3::ONE).abs().max_element() < 1e-5,
        "{:?}",
        s.weight
    );
    assert_eq!(s.eta, 1.0);

    // Reflection about the shading normal that the geometric normal sees
    // going through the surface.
    let mut it = interaction(wo_l);
    let wr = it.shading.to_world(fresnel::reflect(wo_l));
    it.point.n = (it.wo - wr).normalize() + it.shading.n * 0.1;
    it.point.n = it.point.n.normalize();
    assert!(it.wo.dot(it.point.n) > 0.0 && wr.dot(it.point.n) < 0.0);
    let s = sample(&b, &it, 0.0, Vec2::new(0.5, 0.5)).expect("reflection kept");
    assert!(!s.lobe.is_transmission());
    assert!((s.wi - wr).length() < 1e-5);
    let k = 1.0 / (1.5f32 * 1.5);
    assert!(
        (s.weight - Vec3::splat(k)).abs().max_element() < 1e-6,
        "{:?}",
        s.weight
    );
    assert_eq!(s.eta, 1.5);

    // The same from inside the glass (wo on the back of both normals): the
    // reflection that crosses leaves it, scaling eta^2, eta = 1/1.5.
    let mut it = interaction(-wo_l);
    let wr = it.shading.to_world(fresnel::reflect(-wo_l));
    it.point.n = -((it.wo - wr).normalize() + it.shading.n * -0.1).normalize();
    assert!(it.wo.dot(it.point.n) < 0.0 && wr.dot(it.point.n) > 0.0);
    let s = sample(&b, &it, 0.0, Vec2::new(0.5, 0.5)).expect("reflection kept");
    assert!((s.weight - Vec3::splat(1.5 * 1.5)).abs().max_element() < 1e-5);
    assert_eq!(s.eta, 1.0 / 1.5);
}

/// `thindielectric` keeps its mirror reflection where the geometric normal
/// sees it crossing, with weight 1 (a thin sheet crosses no index).
#[test]
fn thindielectric_keeps_the_reflection_that_crosses() {
    let b = Bsdf::ThinDielectric(ThinDielectric::new(1.5));
    let wo_l = dir(60.0, 0.0);
    let mut it = interaction(wo_l);
    let wr = it.shading.to_world(fresnel::reflect(wo_l));
    it.point.n = ((it.wo - wr).normalize() + it.shading.n * 0.1).normalize();
    assert!(it.wo.dot(it.point.n) > 0.0 && wr.dot(it.point.n) < 0.0);
    let s = sample(&b, &it, 0.0, Vec2::new(0.5, 0.5)).expect("reflection kept");
    assert!((s.wi - wr).length() < 1e-5);
    assert!(
        (s.weight - Vec3::ONE).abs().max_element() < 1e-6,
        "{:?}",
        s.weight
    );
    assert_eq!(s.eta, 1.0);
}

/// Where the sides agree nothing changes: `geometric_eta` gives the factor
/// 1 exactly and the lobe's own index, entering, leaving and reflecting.
#[test]
fn geometric_eta_is_the_identity_where_the_sides_agree() {
    let eta = 1.5f32;
    for (go, gi, eta_s) in [
        (0.5, -0.3, eta),
        (-0.5, 0.3, 1.0 / eta),
        (0.5, 0.3, 1.0),
        (-0.5, -0.3, 1.0),
    ] {
        assert_eq!(geometric_eta(eta, go, gi, eta_s), (1.0, eta_s));
    }
    // Disagreeing: refraction kept on its side, reflection crossing out.
    assert_eq!(geometric_eta(eta, 0.5, 0.3, eta), (eta * eta, 1.0));
    let (k, e) = geometric_eta(eta, -0.5, 0.3, 1.0);
    assert!((k - 1.0 / (e * e)).abs() < 1e-6 && e == 1.0 / eta);
}

/// Over random shading frames with tilted geometric normals and both sides
/// of `wo`, a `roughdielectric` sample's `pdf` is `pdf(wi)` and its weight
/// `eval(wi) / pdf(wi)` (relative 1e-3: narrow lobes amplify the last bits
/// of `wi`), so the geometric scaling is the same in `eval` and `sample`;
/// and some samples do fall where the sides disagree (else this proves
/// nothing about them).
#[test]
fn roughdielectric_sample_is_eval_over_pdf_with_tilted_normals() {
    let bsdfs = [rough_glass(0.1), rough_glass(0.5)];
    let (mut checked, mut disagreeing) = (0, 0);
    for i in 0..20000u64 {
        let mut s = Sampler::new(17, i, 0);
        let ns = warp::square_to_uniform_sphere(s.next_2d());
        let tilt = warp::square_to_uniform_sphere(s.next_2d()) * 0.3;
        let mut it = interaction(Vec3::Z);
        it.point.n = (ns + tilt).normalize();
        it.shading = Frame::from_normal(ns);
        it.dp_du = it.shading.s;
        it.dp_dv = it.shading.t;
        it.wo = warp::square_to_uniform_sphere(s.next_2d());
        let (ul, u) = (s.next_1d(), s.next_2d());
        for b in &bsdfs {
            let Some(bs) = sample(b, &it, ul, u) else {
                continue;
            };
            let (f, p) = (eval(b, &it, bs.wi), pdf(b, &it, bs.wi));
            if !(p > 1e-3 && p < 1e3) {
                continue;
            }
            checked += 1;
            let n = it.point.n;
            let lo = it.shading.to_local(it.wo).z * it.shading.to_local(bs.wi).z < 0.0;
            let lg = it.wo.dot(n) * bs.wi.dot(n) < 0.0;
            disagreeing += (lo != lg) as u32;
            assert!((bs.pdf - p).abs() <= 1e-3 * p, "pdf {} vs {p}", bs.pdf);
            let w = f / p;
            let err = (bs.weight - w).abs().max_element();
            assert!(
                err <= 1e-3 * w.max_element().max(1e-3),
                "{:?} vs {w:?}",
                bs.weight
            );
            // eta: the index really crossed.
            assert_eq!(bs.eta != 1.0, lg, "eta {} crossing {lg}", bs.eta);
        }
    }
    assert!(checked > 20000, "{checked}");
    assert!(disagreeing > 100, "{disagreeing}");
}
