//! Loading the BSDFs from Mitsuba 3 XML: defaults, parameters, errors that
//! name the position, bitmap textures.

use glam::Vec3;

use super::tests::*;
use super::*;
use crate::scene::texture::Texture;

// ---------------------------------------------------------------------------
// Loading from XML
// ---------------------------------------------------------------------------

pub(super) fn load(body: &str) -> Result<crate::scene::Scene, crate::scene::SceneError> {
    crate::scene::load_scene_str(
        &format!("<scene version=\"3.0.0\">\n{body}\n</scene>"),
        std::path::Path::new("."),
        &[],
    )
}

fn load_dir(
    body: &str,
    dir: &std::path::Path,
) -> Result<crate::scene::Scene, crate::scene::SceneError> {
    crate::scene::load_scene_str(
        &format!("<scene version=\"3.0.0\">\n{body}\n</scene>"),
        dir,
        &[],
    )
}

pub(super) fn only_bsdf(body: &str) -> Bsdf {
    let s = load(body).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.bsdfs.len(), 1, "{:?}", s.bsdfs);
    s.bsdfs[0].clone()
}

#[test]
fn xml_defaults() {
    assert_eq!(
        only_bsdf(r#"<bsdf type="diffuse"/>"#),
        Bsdf::diffuse(Vec3::splat(0.5))
    );
    assert_eq!(
        only_bsdf(r#"<bsdf type="conductor"/>"#),
        Bsdf::Conductor(Conductor::mirror())
    );
    match only_bsdf(r#"<bsdf type="roughconductor"/>"#) {
        Bsdf::RoughConductor(r) => {
            // Mitsuba 3's default distribution is Beckmann, alpha 0.1.
            assert_eq!(
                r.distribution,
                Microfacet::new(MicrofacetType::Beckmann, 0.1, 0.1, true)
            );
            assert_eq!((r.eta, r.k), (Vec3::ZERO, Vec3::ONE));
            assert_eq!(r.specular_reflectance, Texture::Constant(Vec3::ONE));
        }
        b => panic!("{b:?}"),
    }
    match only_bsdf(r#"<bsdf type="dielectric"/>"#) {
        Bsdf::Dielectric(d) => {
            assert!((d.eta - 1.5046 / 1.000277).abs() < 1e-6);
            assert_eq!(d.specular_reflectance, Texture::Constant(Vec3::ONE));
            assert_eq!(d.specular_transmittance, Texture::Constant(Vec3::ONE));
        }
        b => panic!("{b:?}"),
    }
    match only_bsdf(r#"<bsdf type="plastic"/>"#) {
        Bsdf::Plastic(p) => {
            assert!((p.eta - 1.49 / 1.000277).abs() < 1e-6);
            assert_eq!(p.diffuse_reflectance, Texture::Constant(Vec3::splat(0.5)));
            assert_eq!(p.specular_reflectance, Texture::Constant(Vec3::ONE));
            assert!(!p.nonlinear);
            assert!((p.specular_sampling_weight - 1.0 / 1.5).abs() < 1e-6);
        }
        b => panic!("{b:?}"),
    }
}

#[test]
fn xml_parameters() {
    let b = only_bsdf(
        r#"<bsdf type="conductor"><rgb name="eta" value="0.2, 0.9, 1.1"/><rgb name="k" value="3.9 2.4 2.1"/>
           <spectrum name="specular_reflectance" value="0.8"/></bsdf>"#,
    );
    assert_eq!(
        b,
        Bsdf::Conductor(Conductor {
            eta: Vec3::new(0.2, 0.9, 1.1),
            k: Vec3::new(3.9, 2.4, 2.1),
            specular_reflectance: Texture::Constant(Vec3::splat(0.8)),
        })
    );
    match only_bsdf(
        r#"<bsdf type="roughconductor"><string name="distribution" value="GGX"/><float name="alpha_u" value="0.05"/>
           <float name="alpha_v" value="0.3"/><boolean name="sample_visible" value="false"/><string name="material" value="none"/></bsdf>"#,
    ) {
        Bsdf::RoughConductor(r) => {
            assert_eq!(
                r.distribution,
                Microfacet::new(MicrofacetType::Ggx, 0.05, 0.3, false)
            );
        }
        b => panic!("{b:?}"),
    }
    match only_bsdf(r#"<bsdf type="roughconductor"><float name="alpha" value="0"/></bsdf>"#) {
        Bsdf::RoughConductor(r) => assert_eq!(r.distribution.alpha_u, microfacet::MIN_ALPHA),
        b => panic!("{b:?}"),
    }
    match only_bsdf(
        r#"<bsdf type="dielectric"><string name="int_ior" value="water"/><float name="ext_ior" value="1"/>
           <rgb name="specular_transmittance" value="0.9, 0.8, 0.7"/></bsdf>"#,
    ) {
        Bsdf::Dielectric(d) => {
            assert!((d.eta - 1.333).abs() < 1e-6);
            assert_eq!(
                d.specular_transmittance,
                Texture::Constant(Vec3::new(0.9, 0.8, 0.7))
            );
        }
        b => panic!("{b:?}"),
    }
    match only_bsdf(
        r#"<bsdf type="dielectric"><string name="int_ior" value="diamond"/><string name="ext_ior" value="vacuum"/></bsdf>"#,
    ) {
        Bsdf::Dielectric(d) => assert!((d.eta - 2.419).abs() < 1e-6),
        b => panic!("{b:?}"),
    }
    match only_bsdf(
        r#"<bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.1, 0.27, 0.36"/><float name="int_ior" value="1.9"/>
           <boolean name="nonlinear" value="true"/><string name="ext_ior" value="acrylic glass"/></bsdf>"#,
    ) {
        Bsdf::Plastic(p) => {
            assert!((p.eta - 1.9 / 1.49).abs() < 1e-6 && p.nonlinear);
            assert_eq!(
                p.diffuse_reflectance,
                Texture::Constant(Vec3::new(0.1, 0.27, 0.36))
            );
        }
        b => panic!("{b:?}"),
    }
    // twosided: one nested, two nested, and a referenced one.
    let s = load(
        r#"<bsdf type="diffuse" id="red"><rgb name="reflectance" value="0.8, 0.1, 0.1"/></bsdf>
           <bsdf type="twosided" id="a"><bsdf type="plastic"/></bsdf>
           <bsdf type="twosided" id="b"><ref id="red"/><bsdf type="conductor"/></bsdf>
           <shape type="cube"><ref id="b"/></shape>"#,
    )
    .unwrap();
    assert_eq!(s.bsdfs.len(), 3);
    match &s.bsdfs[1] {
        Bsdf::TwoSided(t) => {
            assert!(matches!(*t.front, Bsdf::Plastic(_)) && t.back.is_none());
        }
        b => panic!("{b:?}"),
    }
    match &s.bsdfs[s.shapes[0].bsdf] {
        Bsdf::TwoSided(t) => {
            assert_eq!(*t.front, Bsdf::diffuse(Vec3::new(0.8, 0.1, 0.1)));
            assert_eq!(
                t.back.as_deref(),
                Some(&Bsdf::Conductor(Conductor::mirror()))
            );
        }
        b => panic!("{b:?}"),
    }
}

#[test]
fn xml_errors_name_the_position() {
    let cases: &[(&str, u32, &[&str])] = &[
        (
            "<bsdf type=\"diffuse\">\n  <float name=\"reflectanc\" value=\"0.3\"/>\n</bsdf>",
            3,
            &["unknown parameter 'reflectanc'", "parameters of bsdf type 'diffuse': reflectance"],
        ),
        (
            "<bsdf type=\"plastic\">\n<float name=\"alpha\" value=\"0.3\"/>\n</bsdf>",
            3,
            &["unknown parameter 'alpha'", "diffuse_reflectance", "int_ior", "nonlinear"],
        ),
        (
            "<bsdf type=\"conductor\">\n<string name=\"material\" value=\"Unobtainium\"/>\n</bsdf>",
            3,
            &["unknown conductor material 'Unobtainium'", "none", "Au, Be", "eta"],
        ),
        (
            "<bsdf type=\"roughconductor\">\n<string name=\"material\" value=\"Cu\"/>\n<rgb name=\"eta\" value=\"1\"/>\n</bsdf>",
            3,
            &["either (eta, k) or material"],
        ),
        (
            "<bsdf type=\"dielectric\">\n<string name=\"int_ior\" value=\"glasss\"/>\n</bsdf>",
            3,
            &["unknown index of refraction \"glasss\"", "bk7"],
        ),
        (
            "<bsdf type=\"dielectric\">\n<float name=\"int_ior\" value=\"-1\"/>\n</bsdf>",
            3,
            &["must be positive"],
        ),
        (
            "<bsdf type=\"dielectric\">\n<rgb name=\"specular_transmission\" value=\"1\"/>\n</bsdf>",
            3,
            &["unknown parameter 'specular_transmission'", "specular_transmittance"],
        ),
        (
            "<bsdf type=\"roughconductor\">\n<string name=\"distribution\" value=\"phong\"/>\n</bsdf>",
            3,
            &["invalid distribution \"phong\""],
        ),
        (
            "<bsdf type=\"roughconductor\">\n<float name=\"alpha_u\" value=\"0.1\"/>\n</bsdf>",
            3,
            &["both 'alpha_u' and 'alpha_v'"],
        ),
        (
            "<bsdf type=\"roughconductor\">\n<float name=\"alpha\" value=\"0.1\"/>\n<float name=\"alpha_u\" value=\"0.1\"/><float name=\"alpha_v\" value=\"0.1\"/>\n</bsdf>",
            3,
            &["either 'alpha' or 'alpha_u'/'alpha_v'"],
        ),
        (
            "<bsdf type=\"roughconductor\">\n<float name=\"alpha\" value=\"-0.1\"/>\n</bsdf>",
            3,
            &["non-negative"],
        ),
        (
            "<bsdf type=\"twosided\">\n<bsdf type=\"dielectric\"/>\n</bsdf>",
            3,
            &["without a transmission component", "dielectric"],
        ),
        (
            "<bsdf type=\"twosided\">\n</bsdf>",
            2,
            &["needs a nested one-sided BSDF"],
        ),
        (
            "<bsdf type=\"twosided\">\n<bsdf type=\"diffuse\"/><bsdf type=\"diffuse\"/>\n<bsdf type=\"diffuse\"/>\n</bsdf>",
            4,
            &["at most two nested BSDFs"],
        ),
        (
            "<bsdf type=\"diffuse\">\n<bsdf type=\"diffuse\"/>\n</bsdf>",
            3,
            &["does not take the nested <bsdf type=\"diffuse\">"],
        ),
        (
            "<bsdf type=\"diffuse\">\n<rgb name=\"reflectance\" value=\"1.2, 0, 0\"/>\n</bsdf>",
            3,
            &["[0, 1]"],
        ),
        (
            "<bsdf type=\"conductor\">\n<rgb name=\"eta\" value=\"-1\"/>\n</bsdf>",
            3,
            &["non-negative"],
        ),
        (
            "<bsdf type=\"diffuse\">\n<texture type=\"bitmap\" name=\"reflectance\"><string name=\"filename\" value=\"/nonexistent/wood.png\"/></texture>\n</bsdf>",
            3,
            &["cannot load image '/nonexistent/wood.png'"],
        ),
        (
            "<bsdf type=\"diffuse\">\n<rgb name=\"reflectance\" value=\"0.5\"/>\n<texture type=\"bitmap\" name=\"reflectance\"/>\n</bsdf>",
            4,
            &["\"reflectance\" is specified twice"],
        ),
        (
            "<bsdf type=\"diffuse\">\n<texture type=\"bitmap\" name=\"reflectance\">\n<string name=\"filename\" value=\"x.png\"/><string name=\"wrap_mode\" value=\"wrap\"/></texture>\n</bsdf>",
            4,
            &["invalid wrap_mode \"wrap\""],
        ),
        (
            "<bsdf type=\"diffuse\">\n<texture type=\"bitmap\" name=\"reflectance\">\n<string name=\"filename\" value=\"x.png\"/><string name=\"filter_type\" value=\"cubic\"/></texture>\n</bsdf>",
            4,
            &["invalid filter_type \"cubic\""],
        ),
        (
            "<bsdf type=\"diffuse\">\n<texture type=\"bitmap\" name=\"reflectance\">\n<string name=\"filename\" value=\"x.png\"/>\n<string name=\"format\" value=\"fp64\"/></texture>\n</bsdf>",
            5,
            &["format \"fp64\" is not supported"],
        ),
    ];
    for (body, line, needles) in cases {
        let e = load(body).expect_err(body);
        assert_eq!(e.line, Some(*line), "{e}\n{body}");
        assert!(e.column.is_some(), "{e}");
        for n in *needles {
            assert!(e.message.contains(n), "{e}\nshould mention: {n}");
        }
    }
}

#[test]
fn xml_bitmap_textures() {
    let tmp = std::env::temp_dir().join(format!("caustica-bsdf-xml-{}", std::process::id()));
    std::fs::create_dir_all(tmp.join("tex")).unwrap();
    // 2 x 2: top row red, white; bottom row black, sRGB 188 grey.
    let img =
        image::RgbImage::from_raw(2, 2, vec![255, 0, 0, 255, 255, 255, 0, 0, 0, 188, 188, 188])
            .unwrap();
    img.save(tmp.join("tex/checker.png")).unwrap();
    std::fs::write(
        tmp.join("tex/broken.png"),
        b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR garbage",
    )
    .unwrap();
    let s = load_dir(
        r#"<texture type="bitmap" id="chk"><string name="filename" value="tex/checker.png"/>
             <string name="filter_type" value="nearest"/><string name="wrap_mode" value="clamp"/></texture>
           <bsdf type="diffuse" id="d"><ref name="reflectance" id="chk"/></bsdf>
           <bsdf type="plastic" id="p"><texture type="bitmap" name="diffuse_reflectance">
             <string name="filename" value="tex/checker.png"/><boolean name="raw" value="true"/></texture></bsdf>
           <bsdf type="conductor" id="c"><ref id="chk" name="specular_reflectance"/></bsdf>"#,
        &tmp,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.bsdfs.len(), 3);
    let Bsdf::Diffuse(d) = &s.bsdfs[0] else {
        panic!()
    };
    let Texture::Bitmap(bm) = &d.reflectance else {
        panic!()
    };
    assert_eq!(
        (bm.width, bm.height, bm.filter, bm.wrap),
        (
            2,
            2,
            crate::scene::texture::FilterType::Nearest,
            crate::scene::texture::WrapMode::Clamp
        )
    );
    // Row 0 (top of the file) at small v, sRGB decoded.
    assert_eq!(
        d.reflectance.eval_uv(Vec2::new(0.2, 0.2)),
        Vec3::new(1.0, 0.0, 0.0)
    );
    assert!(d
        .reflectance
        .eval_uv(Vec2::new(0.8, 0.8))
        .abs_diff_eq(Vec3::splat(0.502_886), 1e-5));
    // The referenced texture is decoded once and shared.
    let Bsdf::Conductor(c) = &s.bsdfs[2] else {
        panic!()
    };
    let Texture::Bitmap(bm2) = &c.specular_reflectance else {
        panic!()
    };
    assert!(std::sync::Arc::ptr_eq(bm, bm2));
    // Nested, raw, bilinear by default: the plastic's sampling weight uses
    // the texture's mean luminance.
    let Bsdf::Plastic(p) = &s.bsdfs[1] else {
        panic!()
    };
    let Texture::Bitmap(pb) = &p.diffuse_reflectance else {
        panic!()
    };
    assert_eq!(pb.filter, crate::scene::texture::FilterType::Bilinear);
    assert!(pb.texels[3].abs_diff_eq(Vec3::splat(188.0 / 255.0), 1e-6));
    let mean = (0.212_671 + 1.0 + 188.0 / 255.0) / 4.0;
    assert!((pb.mean - mean).abs() < 1e-5);
    assert!((p.specular_sampling_weight - 1.0 / (1.0 + mean)).abs() < 1e-5);
    // Used by a BSDF: eval follows uv.
    let mut it = interaction(dir(0.0, 0.0));
    it.uv = Vec2::new(0.25, 0.25);
    let f = eval(&s.bsdfs[0], &it, it.shading.to_world(Vec3::Z));
    assert!(f.abs_diff_eq(Vec3::new(std::f32::consts::FRAC_1_PI, 0.0, 0.0), 1e-6));
    // A corrupt file: an error naming the file and the line.
    let e = load_dir(
        "<bsdf type=\"diffuse\">\n<texture type=\"bitmap\" name=\"reflectance\">\n  <string name=\"filename\" value=\"tex/broken.png\"/>\n</texture>\n</bsdf>",
        &tmp,
    )
    .unwrap_err();
    assert_eq!(e.line, Some(4), "{e}");
    assert!(
        e.message.contains("broken.png") && e.message.contains("cannot load image"),
        "{e}"
    );
    // A texture where a BSDF belongs, and a BSDF where a texture belongs.
    let e = load_dir(
        "<texture type=\"bitmap\" id=\"t\"><string name=\"filename\" value=\"tex/checker.png\"/></texture>\n<bsdf type=\"twosided\">\n<bsdf type=\"diffuse\"/><ref id=\"t\"/>\n</bsdf>",
        &tmp,
    )
    .unwrap_err();
    assert!(
        e.message.contains("does not take the nested <texture"),
        "{e}"
    );
    let e = load_dir(
        "<bsdf type=\"diffuse\" id=\"x\"/>\n<bsdf type=\"diffuse\">\n<ref name=\"reflectance\" id=\"x\"/>\n</bsdf>",
        &tmp,
    )
    .unwrap_err();
    assert_eq!(e.line, Some(4));
    assert!(e.message.contains("must be a colour or a <texture>"), "{e}");
    let _ = std::fs::remove_dir_all(&tmp);
}
