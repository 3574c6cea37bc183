//! Tests of `principled`, `normalmap` and `bumpmap`, with the fixtures and
//! the chi-square test of [`super::tests`] (its module documentation
//! describes them). The chi-square runs here form their own suite of
//! [`CHI2_RUNS`] tests for the Sidak correction.

use std::sync::Arc;

use glam::{Vec2, Vec3};

use super::tests::{checked_sample, chi2_sidak, dir, interaction, plastic, rough, vec_rel_close};
use super::tests_energy::{furnace_sampled, furnace_uniform};
use super::tests_xml::{load, only_bsdf};
use super::*;
use crate::sampling::Sampler;
use crate::scene::texture::{Bitmap, FilterType, Texture, WrapMode};

const CHI2_RUNS: usize = 22;
const N: u64 = 100_000;

fn c(v: f32) -> Option<Texture> {
    Some(Texture::Constant(Vec3::splat(v)))
}

/// A principled BSDF with every lobe off but the base.
fn base(color: Vec3, roughness: f32) -> Principled {
    Principled {
        base_color: Texture::Constant(color),
        roughness: Texture::Constant(Vec3::splat(roughness)),
        anisotropic: None,
        metallic: None,
        spec_trans: None,
        spec_tint: None,
        sheen: None,
        sheen_tint: None,
        flatness: None,
        clearcoat: None,
        clearcoat_gloss: Texture::Constant(Vec3::ZERO),
        eta: 1.5,
        diffuse_sampling_rate: 1.0,
        specular_sampling_rate: 1.0,
        clearcoat_sampling_rate: 1.0,
    }
}

fn principled_cases() -> Vec<(&'static str, Bsdf)> {
    let col = Vec3::new(0.8, 0.5, 0.3);
    let mut all = base(col, 0.4);
    all.metallic = c(0.3);
    all.anisotropic = c(0.6);
    all.spec_tint = c(0.5);
    all.sheen = c(0.7);
    all.sheen_tint = c(0.4);
    all.flatness = c(0.3);
    all.clearcoat = c(0.8);
    all.clearcoat_gloss = Texture::Constant(Vec3::splat(0.6));
    let mut glass = base(col, 0.3);
    glass.spec_trans = c(0.7);
    glass.metallic = c(0.1);
    let mut metal = base(Vec3::new(0.9, 0.7, 0.4), 0.2);
    metal.metallic = c(1.0);
    vec![
        ("principled default", Bsdf::Principled(base(col, 0.5))),
        ("principled all lobes", Bsdf::Principled(all)),
        ("principled spec_trans", Bsdf::Principled(glass)),
        ("principled metal", Bsdf::Principled(metal)),
    ]
}

/// A bitmap of `w x h` texels (bilinear, repeat).
fn bitmap(w: usize, h: usize, texels: Vec<Vec3>) -> Arc<Bitmap> {
    Arc::new(
        Bitmap::from_texels(w, h, texels, FilterType::Bilinear, WrapMode::Repeat, "t").unwrap(),
    )
}

fn normalmap(n: Vec3, nested: Bsdf) -> Bsdf {
    let rgb = (n.normalize() + Vec3::ONE) * 0.5;
    Bsdf::NormalMap(NormalMap {
        normalmap: Texture::Bitmap(bitmap(1, 1, vec![rgb])),
        nested: Box::new(nested),
        flip_invalid_normals: true,
        use_shadowing_function: true,
    })
}

/// A bump map whose height rises along u and v (a 3 x 3 ramp).
fn bumpmap(scale: f32, nested: Bsdf) -> Bsdf {
    let t = (0..9)
        .map(|i| Vec3::splat(0.3 * (i % 3) as f32 + 0.1 * (i / 3) as f32))
        .collect();
    Bsdf::BumpMap(BumpMap {
        height: bitmap(3, 3, t),
        scale,
        nested: Box::new(nested),
        flip_invalid_normals: true,
        use_shadowing_function: true,
    })
}

fn map_cases() -> Vec<(&'static str, Bsdf)> {
    vec![
        (
            "normalmap diffuse",
            normalmap(Vec3::new(0.4, -0.3, 0.8), Bsdf::diffuse(Vec3::splat(0.8))),
        ),
        (
            "normalmap roughconductor aniso",
            normalmap(
                Vec3::new(-0.2, 0.3, 0.9),
                rough(MicrofacetType::Ggx, 0.1, 0.4, true),
            ),
        ),
        (
            "bumpmap plastic-free",
            bumpmap(0.05, Bsdf::diffuse(Vec3::splat(0.7))),
        ),
        (
            "bumpmap principled",
            bumpmap(0.08, principled_cases().swap_remove(0).1),
        ),
    ]
}

#[test]
fn chi2_principled_and_maps() {
    let mut runs = 0;
    for (k, (name, b)) in principled_cases().iter().enumerate() {
        // Front at three angles; from inside for the transmitting one.
        let mut angles = vec![10.0f32, 55.0, 84.0];
        if b.has_transmission() {
            angles.extend([130.0, 170.0]);
        }
        for (j, th) in angles.iter().enumerate() {
            let it = interaction(dir(*th, 0.9));
            chi2_sidak(name, b, &it, N, 1000 + (k * 10 + j) as u64, CHI2_RUNS);
            runs += 1;
        }
    }
    for (k, (name, b)) in map_cases().iter().enumerate() {
        for (j, th) in [25.0f32, 70.0].iter().enumerate() {
            let it = interaction(dir(*th, -1.3));
            chi2_sidak(name, b, &it, N, 2000 + (k * 10 + j) as u64, CHI2_RUNS);
            runs += 1;
        }
    }
    assert_eq!(runs, CHI2_RUNS);
}

#[test]
fn energy_and_sampling_agree() {
    // The white furnace: the integral of eval over the sphere (stratified,
    // 256^2 strata) equals the mean sample weight (1e5 samples: 5 standard
    // errors plus 3e-3 for the quadrature). The quadrature converges slowly
    // on narrow lobes (a principled glass of roughness 0.3 at normal
    // incidence gave 0.75, 0.66, 0.58 with 128^2, 256^2, 1024^2 strata
    // against 0.570 sampled), so the lobes here are broad (alpha >= 0.16).
    // Energy conservation of a white metal (a narrow lobe) is checked on the
    // sampled estimate: below 1 within 5 standard errors.
    let col = Vec3::new(0.8, 0.5, 0.3);
    let mut glass = base(col, 0.7);
    glass.spec_trans = c(0.7);
    glass.metallic = c(0.1);
    let mut metal = base(col, 0.6);
    metal.metallic = c(1.0);
    let mut cases = principled_cases();
    cases.truncate(2);
    cases.push(("broad glass", Bsdf::Principled(glass)));
    cases.push(("broad metal", Bsdf::Principled(metal)));
    cases.extend(map_cases());
    for (name, b) in &cases {
        for th in [0.0f32, 45.0, 80.0] {
            let it = interaction(dir(th, 0.4));
            let u = furnace_uniform(b, &it, 256);
            let (m, se) = furnace_sampled(b, &it, N, false);
            assert!(
                (u - m).abs() <= 5.0 * se + 3e-3 * u.max(1.0),
                "{name} {th}: quadrature {u} vs sampled {m} ± {se}"
            );
        }
    }
    let mut white = base(Vec3::ONE, 0.1);
    white.metallic = c(1.0);
    let w = Bsdf::Principled(white);
    for th in [0.0f32, 45.0, 80.0] {
        let (m, se) = furnace_sampled(&w, &interaction(dir(th, 0.4)), N, false);
        assert!(
            m <= 1.0 + 5.0 * se && m > 0.8,
            "white metal {th}: {m} ± {se}"
        );
    }
    // Transmission: R + T <= 1 once the radiance scaling is undone.
    let mut glass = base(Vec3::ONE, 0.2);
    glass.spec_trans = c(1.0);
    let g = Bsdf::Principled(glass);
    for th in [0.0f32, 50.0, 120.0] {
        let (m, se) = furnace_sampled(&g, &interaction(dir(th, 0.4)), N, true);
        assert!(m <= 1.0 + 5.0 * se && m > 0.5, "glass {th}: {m}");
    }
}

#[test]
fn principled_reflection_is_reciprocal() {
    let mut all = base(Vec3::new(0.8, 0.5, 0.3), 0.4);
    all.metallic = c(0.3);
    all.anisotropic = c(0.6);
    all.spec_tint = c(0.5);
    all.sheen = c(0.7);
    all.flatness = c(0.3);
    all.clearcoat = c(0.8);
    let b = Bsdf::Principled(all);
    let mut checked = 0;
    for i in 0..2000 {
        let mut s = Sampler::new(7, i, 0);
        let a = crate::sampling::warp::square_to_cosine_hemisphere(s.next_2d());
        let d = crate::sampling::warp::square_to_cosine_hemisphere(s.next_2d());
        if a.z < 1e-3 || d.z < 1e-3 {
            continue;
        }
        let (ia, id) = (interaction(a), interaction(d));
        let f_ad = eval(&b, &ia, id.wo) / d.z;
        let f_da = eval(&b, &id, ia.wo) / a.z;
        assert!(
            vec_rel_close(f_ad, f_da, 5e-4),
            "{f_ad} vs {f_da} for {a} {d}"
        );
        checked += 1;
    }
    assert!(checked > 1500);
}

#[test]
fn flat_maps_are_the_nested_bsdf() {
    // A normal map of (0, 0, 1) and a bump map of constant height change
    // nothing (terminator term 1 for an unperturbed normal): exact up to
    // the rounding of the rebuilt frame.
    let nested = [
        Bsdf::diffuse(Vec3::splat(0.6)),
        plastic(0.5, 1.5, false),
        principled_cases().swap_remove(1).1,
    ];
    for b in nested {
        let nm = normalmap(Vec3::Z, b.clone());
        let bm = Bsdf::BumpMap(BumpMap {
            height: bitmap(2, 2, vec![Vec3::splat(0.4); 4]),
            scale: 3.0,
            nested: Box::new(b.clone()),
            flip_invalid_normals: true,
            use_shadowing_function: true,
        });
        for th in [5.0f32, 40.0, 80.0] {
            let it = interaction(dir(th, 0.3));
            for k in 0..50 {
                let wi = it
                    .shading
                    .to_world(dir(2.0 + 1.7 * k as f32, 0.37 * k as f32));
                let f = eval(&b, &it, wi);
                for m in [&nm, &bm] {
                    assert!(vec_rel_close(eval(m, &it, wi), f, 1e-4), "{:?}", m);
                    let (p, q) = (pdf(m, &it, wi), pdf(&b, &it, wi));
                    assert!((p - q).abs() <= 1e-4 * q.max(1e-3), "{p} vs {q}");
                }
            }
        }
    }
}

#[test]
fn normalmap_tilts_the_lobe_and_bumpmap_follows_the_gradient() {
    // A tilted normal map: a mirror-like nested lobe reflects about the
    // perturbed normal.
    let n = Vec3::new(0.3, 0.1, 0.9).normalize();
    let b = normalmap(n, rough(MicrofacetType::Ggx, 1e-3, 1e-3, true));
    let it = interaction(dir(20.0, 0.5));
    let s = checked_sample("tilted", &b, &it, 0.5, Vec2::new(0.3, 0.6)).unwrap();
    let frame = it.tangent_frame();
    let nw = frame.to_world(n);
    let refl = (2.0 * it.wo.dot(nw) * nw - it.wo).normalize();
    assert!(s.wi.dot(refl) > 0.999, "{} vs {refl}", s.wi);
    // The bump map's normal leans against the height gradient: the ramp
    // rises along u (dp_du = 2 s in the fixture), so n tilts toward -s.
    if let Bsdf::BumpMap(m) = bumpmap(0.5, Bsdf::diffuse(Vec3::ONE)) {
        let nb = m.normal(&it).unwrap();
        assert!(nb.dot(it.shading.s) < -0.01, "{nb}");
        assert!(nb.dot(it.point.n) > 0.0);
        // Against the formula: n ~ dp_du' x dp_dv' with the gradient.
        let g = m.height.eval_1_grad(it.uv) * m.scale;
        let du = it.dp_du + it.shading.n * g.x;
        let dv = it.dp_dv + it.shading.n * g.y;
        assert!(nb.abs_diff_eq(du.cross(dv).normalize(), 1e-5));
    }
}

#[test]
fn photon_classification() {
    // principled: smooth (stores photons), not delta (ends caustic paths
    // from the light as a receiver); the maps are what they nest.
    for (name, b) in principled_cases() {
        assert!(has_smooth(&b) && !has_delta(&b), "{name}");
    }
    let glass = Bsdf::Dielectric(Dielectric::new(1.5));
    let nm = normalmap(Vec3::new(0.1, 0.2, 0.9), glass.clone());
    assert!(has_delta(&nm) && !has_smooth(&nm) && nm.has_transmission());
    let bm = bumpmap(0.1, Bsdf::Conductor(Conductor::mirror()));
    assert!(has_delta(&bm) && !has_smooth(&bm) && !bm.has_transmission());
    let bd = bumpmap(0.1, Bsdf::diffuse(Vec3::ONE));
    assert!(has_smooth(&bd) && !has_delta(&bd));
    // A normal-mapped diffuse is not Lambertian in the unperturbed frame.
    let it = interaction(dir(30.0, 0.1));
    assert!(lambertian_reflectance(&bd, &it).is_none());
    // Delta lobes pass through the perturbation: a mirror under a flat
    // normal map reflects about the normal, weight 1.
    let m = normalmap(Vec3::Z, Bsdf::Conductor(Conductor::mirror()));
    let s = sample(&m, &it, 0.5, Vec2::splat(0.5)).unwrap();
    assert!(s.delta && (s.weight - Vec3::ONE).abs().max_element() < 1e-5);
}

#[test]
fn xml_principled_and_maps() {
    let b = only_bsdf(
        r#"<bsdf type="principled">
            <rgb name="base_color" value="0.8, 0.2, 0.1"/>
            <float name="metallic" value="0.3"/>
            <float name="clearcoat" value="0"/>
            <float name="specular" value="0.5"/>
        </bsdf>"#,
    );
    let Bsdf::Principled(p) = b else {
        panic!("{b:?}")
    };
    assert!(p.metallic.is_some() && p.clearcoat.is_none() && p.spec_trans.is_none());
    assert!((p.eta - 1.5).abs() < 1e-6, "{}", p.eta);
    assert_eq!(p.base_color, Texture::Constant(Vec3::new(0.8, 0.2, 0.1)));
    let e = load(r#"<bsdf type="principled"><float name="eta" value="1.3"/><float name="specular" value="0.2"/></bsdf>"#)
        .unwrap_err();
    assert!(e.message.contains("either 'eta' or 'specular'"), "{e}");
    let e =
        load(r#"<bsdf type="principled"><float name="metallic" value="1.5"/></bsdf>"#).unwrap_err();
    assert!(
        e.message.contains("metallic") && e.message.contains("[0, 1]"),
        "{e}"
    );
    let e = load(r#"<bsdf type="normalmap"><bsdf type="diffuse"/></bsdf>"#).unwrap_err();
    assert!(e.message.contains("name=\"normalmap\""), "{e}");
    assert_eq!(e.line, Some(2));
    let e =
        load(r#"<bsdf type="bumpmap"><texture type="checkerboard"/><bsdf type="diffuse"/></bsdf>"#)
            .unwrap_err();
    assert!(e.message.contains("must be a 'bitmap'"), "{e}");
    let e = load(r#"<bsdf type="bumpmap"><texture type="checkerboard"/></bsdf>"#).unwrap_err();
    assert!(
        e.message.contains("bitmap") || e.message.contains("BSDF"),
        "{e}"
    );
    let e = load(r#"<bsdf type="normalmap"><bsdf type="null"/></bsdf>"#).unwrap_err();
    assert!(e.message.contains("'null' is not supported"), "{e}");
}

/// Mitsuba 3.9.1's `eval` (RGB) and `pdf` of `principled` at fixed
/// directions, from `tests/principled/mitsuba_eval.py` (its output,
/// `tests/principled/mitsuba_eval.txt`): (case, (theta, phi) of `wo`,
/// (theta, phi) of `wi`, eval, pdf).
#[rustfmt::skip]
#[allow(clippy::type_complexity, clippy::excessive_precision)] // Mitsuba's printed table, as printed
const MITSUBA: &[(&str, (f32, f32), (f32, f32), [f32; 3], f32)] = &[
("default", (30.0, 0.3), (40.0, 3.5), [2.4475220e-01, 1.7159100e-01, 1.2281689e-01], 7.0490104e-01),
("default", (60.0, 1.0), (20.0, 2.0), [2.4401884e-01, 1.5340163e-01, 9.2990153e-02], 1.7873631e-01),
("default", (10.0, 0.0), (15.0, 3.1), [2.9479539e-01, 2.0255627e-01, 1.4106351e-01], 7.6413649e-01),
("default", (45.0, 0.5), (135.0, 3.7), [0.0000000e+00, 0.0000000e+00, 0.0000000e+00], 0.0000000e+00),
("default", (150.0, 0.2), (160.0, 3.0), [0.0000000e+00, 0.0000000e+00, 0.0000000e+00], 1.0107592e+00),
("default", (150.0, 0.2), (30.0, 3.0), [0.0000000e+00, 0.0000000e+00, 0.0000000e+00], 0.0000000e+00),
("all", (30.0, 0.3), (40.0, 3.5), [7.3552674e-01, 4.8335102e-01, 3.1523392e-01], 1.3621709e+00),
("all", (60.0, 1.0), (20.0, 2.0), [1.6974433e-01, 1.0660450e-01, 6.4511292e-02], 1.2789907e-01),
("all", (10.0, 0.0), (15.0, 3.1), [1.0123730e+00, 6.8733561e-01, 4.7064406e-01], 1.9296644e+00),
("all", (45.0, 0.5), (135.0, 3.7), [0.0000000e+00, 0.0000000e+00, 0.0000000e+00], 0.0000000e+00),
("all", (150.0, 0.2), (160.0, 3.0), [0.0000000e+00, 0.0000000e+00, 0.0000000e+00], 1.5606121e+00),
("all", (150.0, 0.2), (30.0, 3.0), [0.0000000e+00, 0.0000000e+00, 0.0000000e+00], 0.0000000e+00),
("glass", (30.0, 0.3), (40.0, 3.5), [3.6261231e-01, 2.5623509e-01, 1.8531695e-01], 9.3800712e-01),
("glass", (60.0, 1.0), (20.0, 2.0), [6.5577731e-02, 4.1076109e-02, 2.4741696e-02], 6.6460714e-02),
("glass", (10.0, 0.0), (15.0, 3.1), [7.5268215e-01, 5.3175342e-01, 3.8446748e-01], 2.0594432e+00),
("glass", (45.0, 0.5), (135.0, 3.7), [4.6128165e-02, 3.6467515e-02, 2.8247619e-02], 7.9753593e-02),
("glass", (150.0, 0.2), (160.0, 3.0), [3.0955648e-02, 3.0955648e-02, 3.0955648e-02], 4.9149130e-02),
("glass", (150.0, 0.2), (30.0, 3.0), [7.5672731e-02, 5.9824545e-02, 4.6339899e-02], 6.8563126e-02),
];

#[test]
fn principled_matches_mitsuba() {
    // Relative 1e-3: both are f32 evaluations of the same expressions in a
    // different order (and Mitsuba's numbers are printed to 8 digits); any
    // lobe or weight that differed would be off by far more.
    let xml = |name: &str| match name {
        "default" => {
            r#"<bsdf type="principled"><rgb name="base_color" value="0.8, 0.5, 0.3"/></bsdf>"#
        }
        "all" => {
            r#"<bsdf type="principled"><rgb name="base_color" value="0.8, 0.5, 0.3"/>
            <float name="roughness" value="0.4"/><float name="metallic" value="0.3"/>
            <float name="spec_tint" value="0.5"/><float name="sheen" value="0.7"/>
            <float name="sheen_tint" value="0.4"/><float name="flatness" value="0.3"/>
            <float name="clearcoat" value="0.8"/><float name="clearcoat_gloss" value="0.6"/></bsdf>"#
        }
        _ => {
            r#"<bsdf type="principled"><rgb name="base_color" value="0.8, 0.5, 0.3"/>
            <float name="roughness" value="0.3"/><float name="spec_trans" value="0.7"/>
            <float name="metallic" value="0.1"/><float name="eta" value="1.4"/></bsdf>"#
        }
    };
    let frame = crate::geometry::Frame {
        s: Vec3::X,
        t: Vec3::Y,
        n: Vec3::Z,
    };
    for &(name, (to, po), (ti, pi), f, p) in MITSUBA {
        let b = only_bsdf(xml(name));
        let wo = dir(to, po);
        let it = crate::scene::shape::Interaction {
            point: crate::geometry::SurfacePoint {
                p: Vec3::ZERO,
                p_error: Vec3::ZERO,
                n: Vec3::Z,
            },
            shading: frame,
            uv: Vec2::splat(0.5),
            dp_du: Vec3::X,
            dp_dv: Vec3::Y,
            wo,
            shape: 0,
            prim: 0,
            bary: Vec2::ZERO,
        };
        let wi = dir(ti, pi);
        let v = eval(&b, &it, wi);
        assert!(
            vec_rel_close(v, Vec3::from(f), 1e-3),
            "{name} {to} {ti}: eval {v} vs Mitsuba {f:?}"
        );
        // From the back without transmission Mitsuba reports a density its
        // sampler never produces; caustica reports 0 (see principled.rs).
        let expect = if !b.has_transmission() && wo.z < 0.0 {
            0.0
        } else {
            p
        };
        let q = pdf(&b, &it, wi);
        assert!(
            (q - expect).abs() <= 1e-3 * expect.max(1e-6),
            "{name} {to} {ti}: pdf {q} vs Mitsuba {p}"
        );
    }
}
