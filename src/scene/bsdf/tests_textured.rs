//! Textured roughness (`alpha`, `alpha_u`, `alpha_v` given as `<texture>`s)
//! on `roughconductor` and `roughdielectric`.
//!
//! - **Equivalence** (exact): at any `uv`, the textured BSDF's `eval`, `pdf`
//!   and `sample` equal, bit for bit, those of the same BSDF with constant
//!   roughness `alpha = luminance(texture(uv))` (the definition: Mitsuba's
//!   `eval_1`, then its `MicrofacetDistribution`). Checked on two squares
//!   of a checkerboard whose roughness differs, so a texture that was
//!   ignored, or looked up at the wrong `uv`, fails.
//! - **Chi-square** of `sample` against `pdf` at a textured point (the
//!   harness of `tests.rs`, Sidak-corrected over this file's runs).
//! - **Reciprocity** of the textured conductor, `eval(wo, wi) / cos_i ==
//!   eval(wi, wo) / cos_o`, to 2e-4 relative (f32 rounding of two
//!   independently evaluated expressions).

use glam::{Affine2, Vec2, Vec3};

use super::microfacet::AlphaTexture;
use super::tests::{chi2_sidak, dir, interaction, rel_close};
use super::*;
use crate::scene::texture::{Checkerboard, Texture};

const RUNS: usize = 4;

fn checker(a: f32, b: f32, scale: f32) -> Texture {
    Texture::Checkerboard(std::sync::Arc::new(Checkerboard {
        color0: Texture::Constant(Vec3::splat(a)),
        color1: Texture::Constant(Vec3::splat(b)),
        to_uv: Affine2::from_scale(Vec2::splat(scale)),
    }))
}

fn conductor(kind: MicrofacetType, tex: Option<AlphaTexture>, au: f32, av: f32) -> Bsdf {
    Bsdf::RoughConductor(RoughConductor {
        distribution: Microfacet::new(kind, au, av, true),
        alpha_texture: tex,
        eta: Vec3::new(0.2, 0.42, 1.37),
        k: Vec3::new(3.6, 2.3, 1.8),
        specular_reflectance: Texture::Constant(Vec3::ONE),
    })
}

fn glass(kind: MicrofacetType, tex: Option<AlphaTexture>, a: f32, visible: bool) -> Bsdf {
    Bsdf::RoughDielectric(RoughDielectric {
        distribution: Microfacet::new(kind, a, a, visible),
        alpha_texture: tex,
        eta: 1.5,
        specular_reflectance: Texture::Constant(Vec3::ONE),
        specular_transmittance: Texture::Constant(Vec3::ONE),
    })
}

/// The carbon-fibre pattern of Mitsuba's documentation: inverted
/// checkerboards for `alpha_u` and `alpha_v`.
fn carbon() -> AlphaTexture {
    AlphaTexture {
        u: checker(0.05, 0.3, 4.0),
        v: checker(0.3, 0.05, 4.0),
    }
}

/// Every direction pair and sample of `a` and `b` at `it` agree exactly.
fn assert_same(name: &str, a: &Bsdf, b: &Bsdf, it: &Interaction) {
    for ti in [5.0f32, 40.0, 75.0, 120.0, 160.0] {
        for ph in [0.3f32, 1.7, 4.0] {
            let wi = it.shading.to_world(dir(ti, ph));
            assert_eq!(eval(a, it, wi), eval(b, it, wi), "{name}: eval");
            assert_eq!(pdf(a, it, wi), pdf(b, it, wi), "{name}: pdf");
        }
    }
    for k in 0..64u32 {
        let u = Vec2::new((k % 8) as f32 / 8.0 + 0.03, (k / 8) as f32 / 8.0 + 0.05);
        let ul = (k as f32 * 0.618).fract();
        let (sa, sb) = (sample(a, it, ul, u), sample(b, it, ul, u));
        assert_eq!(
            sa.map(|s| (s.wi, s.weight, s.pdf)),
            sb.map(|s| (s.wi, s.weight, s.pdf)),
            "{name}: sample"
        );
    }
}

#[test]
fn textured_roughness_is_the_constant_roughness_at_that_point() {
    // uv (0.05, 0.05) * 4 lies on a square `eval` gives color0, (0.2, 0.05)
    // * 4 on a color1 one; `eval_1`, what roughness reads, swaps them as
    // Mitsuba 3.9.1 does (see `Texture::eval_1`).
    let squares = [
        (Vec2::new(0.05, 0.05), 0.3f32, 0.05f32),
        (Vec2::new(0.2, 0.05), 0.05, 0.3),
    ];
    for (uv, au, av) in squares {
        let mut it = interaction(dir(35.0, 0.8));
        it.uv = uv;
        for kind in [MicrofacetType::Beckmann, MicrofacetType::Ggx] {
            assert_same(
                "conductor",
                &conductor(kind, Some(carbon()), 0.1, 0.1),
                &conductor(kind, None, au, av),
                &it,
            );
            let tex = AlphaTexture {
                u: checker(0.02, 0.4, 4.0),
                v: checker(0.02, 0.4, 4.0),
            };
            let a = if au > av { 0.4 } else { 0.02 };
            for visible in [true, false] {
                assert_same(
                    "glass",
                    &glass(kind, Some(tex.clone()), 0.1, visible),
                    &glass(kind, None, a, visible),
                    &it,
                );
            }
        }
    }
    // And the two squares differ (the texture is not ignored).
    let b = conductor(MicrofacetType::Ggx, Some(carbon()), 0.1, 0.1);
    let (mut i1, mut i2) = (interaction(dir(35.0, 0.8)), interaction(dir(35.0, 0.8)));
    i1.uv = squares[0].0;
    i2.uv = squares[1].0;
    let wi = i1.shading.to_world(dir(50.0, 2.5));
    assert_ne!(eval(&b, &i1, wi), eval(&b, &i2, wi));
}

#[test]
fn textured_roughness_below_the_clamp_is_clamped() {
    // A zero in the texture becomes Mitsuba's 1e-4, as a constant 0 does.
    let mut it = interaction(dir(20.0, 0.1));
    it.uv = Vec2::new(0.2, 0.05);
    let tex = AlphaTexture {
        u: checker(0.0, 0.4, 4.0),
        v: checker(0.0, 0.4, 4.0),
    };
    assert_same(
        "glass alpha 0",
        &glass(MicrofacetType::Beckmann, Some(tex), 0.1, true),
        &glass(MicrofacetType::Beckmann, None, 0.0, true),
        &it,
    );
}

#[test]
fn chi2_textured_roughness() {
    let mut it = interaction(dir(50.0, 2.0));
    it.uv = Vec2::new(0.2, 0.05);
    let c = conductor(MicrofacetType::Ggx, Some(carbon()), 0.1, 0.1);
    chi2_sidak("textured conductor", &c, &it, 100_000, 401, RUNS);
    it.uv = Vec2::new(0.05, 0.05);
    chi2_sidak(
        "textured conductor (other square)",
        &c,
        &it,
        100_000,
        402,
        RUNS,
    );
    let tex = AlphaTexture {
        u: checker(0.1, 0.4, 4.0),
        v: checker(0.1, 0.4, 4.0),
    };
    let g = glass(MicrofacetType::Beckmann, Some(tex), 0.1, true);
    chi2_sidak("textured glass", &g, &it, 100_000, 403, RUNS);
    it.wo = it.shading.to_world(-dir(30.0, 1.0));
    chi2_sidak("textured glass from inside", &g, &it, 100_000, 404, RUNS);
}

#[test]
fn textured_conductor_is_reciprocal() {
    let b = conductor(MicrofacetType::Beckmann, Some(carbon()), 0.1, 0.1);
    for uv in [Vec2::new(0.05, 0.05), Vec2::new(0.2, 0.05)] {
        for (to, ti) in [(20.0f32, 60.0f32), (45.0, 10.0), (70.0, 35.0)] {
            let mut it = interaction(dir(to, 0.4));
            it.uv = uv;
            let wo = it.wo;
            let wi = it.shading.to_world(dir(ti, 2.9));
            let f1 = eval(&b, &it, wi) / it.shading.to_local(wi).z;
            let mut it2 = it;
            it2.wo = wi;
            let f2 = eval(&b, &it2, wo) / it.shading.to_local(wo).z;
            for c in 0..3 {
                assert!(
                    rel_close(f1[c], f2[c], 2e-4),
                    "{uv} {to} {ti}: {f1} vs {f2}"
                );
            }
        }
    }
}

#[test]
fn textured_roughness_from_xml() {
    use super::tests_xml::{load, only_bsdf};
    // Mitsuba's carbon-fibre example (docs/scenes/bsdf_roughconductor_textured_carbon.xml).
    let b = only_bsdf(
        r#"<bsdf type="roughconductor"><string name="distribution" value="beckmann"/>
        <texture name="alpha_u" type="checkerboard"><transform name="to_uv"><scale x="4" y="4"/></transform>
            <float name="color0" value="0.05"/><float name="color1" value="0.3"/></texture>
        <texture name="alpha_v" type="checkerboard"><transform name="to_uv"><scale x="4" y="4"/></transform>
            <float name="color0" value="0.3"/><float name="color1" value="0.05"/></texture>
        </bsdf>"#,
    );
    let Bsdf::RoughConductor(r) = &b else {
        panic!("{b:?}")
    };
    assert_eq!(r.alpha_texture, Some(carbon()));
    assert_eq!(r.distribution.kind, MicrofacetType::Beckmann);
    // `alpha` as a texture serves both directions; a <float> beside a texture is fine.
    let b = only_bsdf(
        r#"<bsdf type="roughdielectric"><texture name="alpha" type="checkerboard">
            <float name="color0" value="0.0"/><float name="color1" value="0.4"/></texture></bsdf>"#,
    );
    let Bsdf::RoughDielectric(r) = &b else {
        panic!("{b:?}")
    };
    let t = r.alpha_texture.as_ref().expect("textured");
    assert_eq!(t.u, t.v);
    let b = only_bsdf(
        r#"<bsdf type="roughconductor"><float name="alpha_u" value="0.2"/><texture name="alpha_v" type="checkerboard"/></bsdf>"#,
    );
    let Bsdf::RoughConductor(r) = &b else {
        panic!("{b:?}")
    };
    assert_eq!(
        r.alpha_texture.as_ref().unwrap().u,
        Texture::Constant(Vec3::splat(0.2))
    );
    // Mitsuba's rules stay errors, with the line.
    for (body, want) in [
        (
            r#"<bsdf type="roughconductor"><float name="alpha" value="0.2"/><texture name="alpha_v" type="checkerboard"/></bsdf>"#,
            "specify either 'alpha' or 'alpha_u'/'alpha_v'",
        ),
        (
            r#"<bsdf type="roughdielectric"><texture name="alpha_u" type="checkerboard"/></bsdf>"#,
            "both 'alpha_u' and 'alpha_v' must be specified",
        ),
        // Mitsuba 3's roughplastic reads a scalar alpha only.
        (
            r#"<bsdf type="roughplastic"><texture name="alpha" type="checkerboard"/></bsdf>"#,
            "'alpha' of bsdf type 'roughplastic' is a float in Mitsuba 3",
        ),
    ] {
        let e = load(body).expect_err(body).to_string();
        assert!(e.contains(want) && e.contains(":2:"), "{body}: {e}");
    }
}

/// Scalar parameters read a checkerboard through Mitsuba's `eval_1`, whose
/// squares are the opposite of its colour `eval` ([`Texture::eval_1`]):
/// `principled`'s `metallic`, `blendbsdf`'s `weight` and `mask`'s
/// `opacity` with a checkerboard of (0.05, 0.8) must, on a square where the
/// colour lookup is `color0`, be the BSDF with the constant 0.8 there, bit
/// for bit (the same arithmetic on the same f32). Mitsuba 3.9.1 renders
/// `tests/scenes/bsdf_spheres/test_texturedprincipled*` this way
/// (`bench/mitsuba_refs.py`: 42% of the pixels failed its z-test with
/// `color0` there).
#[test]
fn scalar_parameters_read_the_checkerboard_as_mitsuba_eval_1() {
    use super::tests_xml::only_bsdf;
    let checker = r#"<texture name="NAME" type="checkerboard"><transform name="to_uv"><scale x="4" y="4"/></transform><float name="color0" value="0.05"/><float name="color1" value="0.8"/></texture>"#;
    let cases = [
        (
            r#"<bsdf type="principled"><float name="roughness" value="0.3"/>X</bsdf>"#,
            "metallic",
        ),
        (
            r#"<bsdf type="blendbsdf">X<bsdf type="diffuse"/><bsdf type="roughconductor"/></bsdf>"#,
            "weight",
        ),
        (
            r#"<bsdf type="mask">X<bsdf type="roughconductor"/></bsdf>"#,
            "opacity",
        ),
    ];
    let it = interaction(Vec3::new(0.3, -0.2, 0.8));
    // uv (0.25, 0.75) * 4 = (1, 3): both fractions 0, on a color0 square.
    let Texture::Checkerboard(c) = checker_of(checker) else {
        unreachable!()
    };
    assert!(c.is_color0(it.uv));
    for (body, name) in cases {
        let tex = only_bsdf(&body.replace('X', &checker.replace("NAME", name)));
        let flat = only_bsdf(&body.replace('X', &format!(r#"<float name="{name}" value="0.8"/>"#)));
        assert_ne!(tex, flat, "{name}");
        for (ti, ph) in [(10.0f32, 0.5f32), (45.0, 2.0), (70.0, 4.0)] {
            let wi = it.shading.to_world(dir(ti, ph));
            assert_eq!(eval(&tex, &it, wi), eval(&flat, &it, wi), "{name}: eval");
            assert_eq!(pdf(&tex, &it, wi), pdf(&flat, &it, wi), "{name}: pdf");
        }
    }
}

fn checker_of(xml: &str) -> Texture {
    use super::tests_xml::only_bsdf;
    let s = format!(
        r#"<bsdf type="diffuse">{}</bsdf>"#,
        xml.replace("NAME", "reflectance")
    );
    match only_bsdf(&s) {
        Bsdf::Diffuse(d) => d.reflectance,
        b => panic!("{b:?}"),
    }
}
