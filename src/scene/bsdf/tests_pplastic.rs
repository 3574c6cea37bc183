//! Tests of `pplastic` ([`super::pplastic`]), with the fixtures and the
//! chi-square test of [`super::tests`]. The chi-square runs here form their
//! own suite of [`CHI2_RUNS`] tests for the Sidak correction.

use glam::{Vec2, Vec3};
use std::f64::consts::PI;

use super::microfacet::AlphaTexture;
use super::tests::{checked_sample, chi2_sidak, dir, interaction};
use super::tests_energy::{furnace_sampled, furnace_uniform};
use super::tests_xml::{load, only_bsdf};
use super::*;
use crate::sampling::Sampler;
use crate::scene::texture::Texture;

const CHI2_RUNS: usize = 9;

fn pp(kind: MicrofacetType, au: f32, av: f32, rho: Vec3, rs: f32, eta: f32) -> Bsdf {
    Bsdf::PPlastic(PPlastic::new(
        Microfacet::new(kind, au, av, true),
        None,
        Texture::Constant(rho),
        Texture::Constant(Vec3::splat(rs)),
        eta,
    ))
}

fn grey(kind: MicrofacetType, alpha: f32) -> Bsdf {
    pp(kind, alpha, alpha, Vec3::new(0.5, 0.35, 0.2), 1.0, 1.49)
}

#[test]
fn chi2_pplastic() {
    use MicrofacetType::*;
    let cases = [
        ("pplastic ggx 0.1", grey(Ggx, 0.1)),
        ("pplastic beckmann 0.4", grey(Beckmann, 0.4)),
        (
            "pplastic ggx aniso 0.05/0.5",
            pp(Ggx, 0.05, 0.5, Vec3::splat(0.8), 0.6, 1.7),
        ),
    ];
    let mut runs = 0;
    for (k, (name, b)) in cases.iter().enumerate() {
        for (j, th) in [0.0f32, 55.0, 85.0].iter().enumerate() {
            let it = interaction(dir(*th, 0.6));
            chi2_sidak(
                &format!("{name} wo {th}"),
                b,
                &it,
                100_000,
                (k * 8 + j) as u64 + 500,
                CHI2_RUNS,
            );
            runs += 1;
        }
    }
    assert_eq!(runs, CHI2_RUNS);
}

/// `∫ pdf dω` over the sphere by stratified uniform sampling (f64 sum).
fn pdf_integral(b: &Bsdf, it: &crate::scene::shape::Interaction, n: u64) -> f64 {
    let mut s = 0.0f64;
    for i in 0..n {
        for j in 0..n {
            let mut r = Sampler::new(7, i * n + j, 0);
            let c = -1.0 + 2.0 * (i as f64 + r.next_1d() as f64) / n as f64;
            let phi = 2.0 * PI * (j as f64 + r.next_1d() as f64) / n as f64;
            let st = (1.0 - c * c).max(0.0).sqrt();
            let l = Vec3::new((st * phi.cos()) as f32, (st * phi.sin()) as f32, c as f32);
            s += pdf(b, it, it.shading.to_world(l)) as f64;
        }
    }
    s * 4.0 * PI / (n * n) as f64
}

#[test]
fn pdf_integrates_to_the_accepted_fraction() {
    // ∫ pdf = P(sample() returns a direction) <= 1. The accepted fraction
    // is counted over 200k samples (binomial std <= 0.0012); the stratified
    // integral of the (smooth at alpha 0.3) pdf is good to ~1e-3 at 512²:
    // tolerance 5e-3.
    use MicrofacetType::*;
    for b in [grey(Ggx, 0.3), grey(Beckmann, 0.3)] {
        for th in [0.0f32, 45.0, 80.0] {
            let it = interaction(dir(th, 0.3));
            let integral = pdf_integral(&b, &it, 512);
            let n = 200_000u64;
            let mut ok = 0u64;
            for i in 0..n {
                let mut r = Sampler::new(11, i, 0);
                if checked_sample("pplastic", &b, &it, r.next_1d(), r.next_2d()).is_some() {
                    ok += 1;
                }
            }
            let frac = ok as f64 / n as f64;
            assert!(integral <= 1.0 + 5e-3, "{th}: ∫pdf = {integral}");
            assert!(
                (integral - frac).abs() < 5e-3,
                "{th}: ∫pdf = {integral}, accepted fraction {frac}"
            );
        }
    }
}

#[test]
fn sample_weight_is_eval_over_pdf() {
    // checked_sample asserts weight == eval/pdf and pdf == pdf(wi) to 1e-4.
    use MicrofacetType::*;
    for b in [
        grey(Ggx, 0.02),
        grey(Beckmann, 0.7),
        pp(Ggx, 0.1, 0.6, Vec3::ONE, 0.3, 1.3),
    ] {
        for th in [0.0f32, 30.0, 70.0, 89.0] {
            let it = interaction(dir(th, 1.1));
            let mut got = 0;
            for i in 0..20_000u64 {
                let mut r = Sampler::new(3, i, 0);
                got += checked_sample("pplastic", &b, &it, r.next_1d(), r.next_2d()).is_some()
                    as usize;
            }
            assert!(got > 10_000, "{th}: only {got} samples");
        }
    }
}

#[test]
fn reciprocity() {
    // f(wo, wi) = f(wi, wo): eval / cos theta_i symmetric, to f32 rounding
    // (1e-4 relative).
    use MicrofacetType::*;
    for b in [
        grey(Ggx, 0.2),
        grey(Beckmann, 0.5),
        pp(Ggx, 0.1, 0.4, Vec3::ONE, 0.7, 1.8),
    ] {
        for (a, pa) in [(10.0f32, 0.3f32), (40.0, 2.0), (75.0, -1.0)] {
            for (c, pc) in [(5.0f32, 1.0f32), (50.0, 3.5), (85.0, 0.2)] {
                let (l1, l2) = (dir(a, pa), dir(c, pc));
                let it1 = interaction(l1);
                let it2 = interaction(l2);
                let f12 = eval(&b, &it1, it1.shading.to_world(l2)) / l2.z;
                let f21 = eval(&b, &it2, it2.shading.to_world(l1)) / l1.z;
                assert!(
                    (f12 - f21).abs().max_element() <= 1e-4 * f12.max_element().max(1e-3),
                    "{a},{c}: {f12} vs {f21}"
                );
            }
        }
    }
}

#[test]
fn energy_at_most_one() {
    // White base and coat: the directional albedo stays below 1 (the model
    // loses energy: it never adds the light the coat reflects to the base's
    // share). Uniform 256² stratified integral (error ~1e-3 where the lobe
    // is this wide) and the sampled estimate (standard error given) agree.
    use MicrofacetType::*;
    for b in [
        pp(Ggx, 0.05, 0.05, Vec3::ONE, 1.0, 1.49),
        pp(Ggx, 1.0, 1.0, Vec3::ONE, 1.0, 1.49),
        pp(Beckmann, 0.3, 0.3, Vec3::ONE, 1.0, 3.0),
        pp(Ggx, 0.3, 0.3, Vec3::ONE, 1.0, 1.0 / 1.49),
    ] {
        for th in [0.0f32, 60.0, 85.0] {
            let it = interaction(dir(th, 0.2));
            let (m, se) = furnace_sampled(&b, &it, 100_000, false);
            assert!(m < 1.0 + 4.0 * se, "{th}: sampled albedo {m} ± {se}");
            assert!(m > 0.3, "{th}: sampled albedo {m} suspiciously low");
            let alpha = match &b {
                Bsdf::PPlastic(p) => p.distribution.alpha_u,
                _ => unreachable!(),
            };
            if alpha >= 0.3 {
                let u = furnace_uniform(&b, &it, 256);
                assert!(u < 1.0 + 3e-3, "{th}: albedo {u}");
                assert!((u - m).abs() < 4.0 * se + 5e-3, "{th}: {u} vs {m} ± {se}");
            }
        }
    }
}

/// Unpolarized dielectric Fresnel reflectance (f64, independent of
/// `fresnel.rs`), `cos_i > 0` on the side of the `1` medium.
fn fresnel_ref(cos_i: f64, eta: f64) -> f64 {
    let s2 = (1.0 - cos_i * cos_i) / (eta * eta);
    if s2 >= 1.0 {
        return 1.0;
    }
    let ct = (1.0 - s2).sqrt();
    let rs = (cos_i - eta * ct) / (cos_i + eta * ct);
    let rp = (eta * cos_i - ct) / (eta * cos_i + ct);
    0.5 * (rs * rs + rp * rp)
}

#[test]
fn eval_matches_the_formula() {
    // Isotropic GGX, computed here in f64 from the closed forms:
    // D = a² / (pi cos⁴ (a² + tan²)²), G1 = 2 / (1 + sqrt(1 + a² tan²)),
    // f cos_i = R_s F(wo.h) D G / (4 cos_o) + rho (1-F_o)(1-F_i) cos_i / pi.
    // Tolerance 2e-4 relative: f32 evaluation of the same expression.
    let (a, eta, rho, rs) = (0.25f64, 1.6f64, 0.45f64, 0.8f64);
    let b = pp(
        MicrofacetType::Ggx,
        a as f32,
        a as f32,
        Vec3::splat(rho as f32),
        rs as f32,
        eta as f32,
    );
    let g1 = |v: [f64; 3]| {
        let t2 = (1.0 - v[2] * v[2]) / (v[2] * v[2]);
        2.0 / (1.0 + (1.0 + a * a * t2).sqrt())
    };
    for (to, po, ti, pi_) in [
        (0.0f32, 0.0f32, 30.0f32, 1.0f32),
        (20.0, 0.5, 20.0, 0.5 + std::f32::consts::PI),
        (45.0, 0.0, 60.0, 2.0),
        (70.0, 1.0, 10.0, 3.0),
        (80.0, 0.0, 80.0, 0.1),
    ] {
        let (wo, wi) = (dir(to, po), dir(ti, pi_));
        let o = [wo.x as f64, wo.y as f64, wo.z as f64];
        let i = [wi.x as f64, wi.y as f64, wi.z as f64];
        let hs = [o[0] + i[0], o[1] + i[1], o[2] + i[2]];
        let hl = (hs[0] * hs[0] + hs[1] * hs[1] + hs[2] * hs[2]).sqrt();
        let h = [hs[0] / hl, hs[1] / hl, hs[2] / hl];
        let dot = |u: [f64; 3], v: [f64; 3]| u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
        let c2 = h[2] * h[2];
        let tan2 = (1.0 - c2) / c2;
        let d = a * a / (PI * c2 * c2 * (a * a + tan2).powi(2));
        let spec = rs * fresnel_ref(dot(o, h), eta) * d * g1(o) * g1(i) / (4.0 * o[2]);
        let diff =
            rho * (1.0 - fresnel_ref(o[2], eta)) * (1.0 - fresnel_ref(i[2], eta)) * i[2] / PI;
        let want = spec + diff;
        let it = interaction(wo);
        let got = eval(&b, &it, it.shading.to_world(wi)).x as f64;
        assert!(
            (got - want).abs() <= 2e-4 * want,
            "wo {to} wi {ti}: {got} vs {want} (spec {spec}, diffuse {diff})"
        );
    }
    // Back side: black.
    let it = interaction(dir(30.0, 0.0));
    assert_eq!(
        eval(&b, &it, it.shading.to_world(dir(120.0, 0.0))),
        Vec3::ZERO
    );
}

#[test]
fn sampling_weight_follows_mitsuba() {
    // w_s = mean(R_s) / (mean(rho) + mean(R_s)), independent of the angle.
    let Bsdf::PPlastic(p) = pp(
        MicrofacetType::Ggx,
        0.1,
        0.1,
        Vec3::new(0.2, 0.4, 0.6),
        0.5,
        1.5,
    ) else {
        unreachable!()
    };
    assert!((p.specular_sampling_weight - 0.5 / 0.9).abs() < 1e-6);
}

#[test]
fn xml_pplastic_parameters() {
    // Defaults: Beckmann 0.1, rho 0.5, R_s 1, polypropylene / air.
    let Bsdf::PPlastic(p) = only_bsdf(r#"<bsdf type="pplastic"/>"#) else {
        panic!("not a pplastic")
    };
    assert_eq!(p.distribution.kind, MicrofacetType::Beckmann);
    assert_eq!((p.distribution.alpha_u, p.distribution.alpha_v), (0.1, 0.1));
    assert!(p.distribution.sample_visible);
    assert_eq!(p.diffuse_reflectance, Texture::Constant(Vec3::splat(0.5)));
    assert_eq!(p.specular_reflectance, Texture::Constant(Vec3::ONE));
    assert!((p.eta - 1.49 / 1.000277).abs() < 1e-6, "{}", p.eta);
    assert!((p.specular_sampling_weight - 1.0 / 1.5).abs() < 1e-6);

    let Bsdf::PPlastic(p) = only_bsdf(
        r#"<bsdf type="pplastic">
            <rgb name="diffuse_reflectance" value="0.05, 0.03, 0.1"/>
            <rgb name="specular_reflectance" value="0.9, 0.8, 0.7"/>
            <string name="distribution" value="GGX"/>
            <float name="alpha_u" value="0.06"/>
            <float name="alpha_v" value="0.2"/>
            <boolean name="sample_visible" value="false"/>
            <float name="int_ior" value="1.7"/>
            <string name="ext_ior" value="water"/>
        </bsdf>"#,
    ) else {
        panic!("not a pplastic")
    };
    assert_eq!(p.distribution.kind, MicrofacetType::Ggx);
    assert_eq!(
        (p.distribution.alpha_u, p.distribution.alpha_v),
        (0.06, 0.2)
    );
    assert!(!p.distribution.sample_visible);
    assert_eq!(
        p.diffuse_reflectance,
        Texture::Constant(Vec3::new(0.05, 0.03, 0.1))
    );
    assert_eq!(
        p.specular_reflectance,
        Texture::Constant(Vec3::new(0.9, 0.8, 0.7))
    );
    assert!((p.eta - 1.7 / 1.333).abs() < 1e-5, "{}", p.eta);

    let Bsdf::PPlastic(p) = only_bsdf(
        r#"<bsdf type="pplastic"><float name="eta" value="1.33"/><float name="alpha" value="0.3"/></bsdf>"#,
    ) else {
        panic!("not a pplastic")
    };
    assert_eq!(p.eta, 1.33);
    assert_eq!((p.distribution.alpha_u, p.distribution.alpha_v), (0.3, 0.3));

    // Textured roughness.
    let Bsdf::PPlastic(p) =
        only_bsdf(r#"<bsdf type="pplastic"><texture name="alpha" type="checkerboard"/></bsdf>"#)
    else {
        panic!("not a pplastic")
    };
    assert!(matches!(p.alpha_texture, Some(AlphaTexture { .. })));

    for (body, msg) in [
        (
            r#"<bsdf type="pplastic"><float name="eta" value="1.5"/><float name="int_ior" value="1.5"/></bsdf>"#,
            "either 'eta' or 'int_ior'/'ext_ior'",
        ),
        (
            r#"<bsdf type="pplastic"><float name="int_ior" value="1.2"/><float name="ext_ior" value="1.2"/></bsdf>"#,
            "must differ",
        ),
        (
            r#"<bsdf type="pplastic"><string name="distribution" value="phong"/></bsdf>"#,
            "invalid distribution",
        ),
        (
            r#"<bsdf type="pplastic"><float name="alpha_u" value="0.2"/></bsdf>"#,
            "alpha_v",
        ),
        (
            r#"<bsdf type="pplastic"><float name="eta" value="-1"/></bsdf>"#,
            "positive and finite",
        ),
        (
            r#"<bsdf type="pplastic"><rgb name="diffuse_reflectance" value="1.5, 0, 0"/></bsdf>"#,
            "diffuse_reflectance",
        ),
    ] {
        let e = load(body).expect_err(body).to_string();
        assert!(e.contains(msg), "{body}: {e}");
        assert!(e.contains(":2:"), "{body}: no line/column in {e}");
    }
}

#[test]
fn sample_is_none_from_the_back() {
    let b = grey(MicrofacetType::Ggx, 0.2);
    let it = interaction(dir(120.0, 0.0));
    assert!(sample(&b, &it, 0.3, Vec2::new(0.4, 0.6)).is_none());
    assert!(sample(&b, &it, 0.9, Vec2::new(0.4, 0.6)).is_none());
}
