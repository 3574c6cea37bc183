//! Tests of `principledthin`: Mitsuba's values, chi-square of the sampler
//! against `pdf`, the pdf's integral, energy and reciprocity.

use glam::{Vec2, Vec3};

use super::tests::{chi2_sidak, dir, interaction, vec_rel_close};
use super::tests_energy::{furnace_sampled, furnace_uniform};
use super::tests_xml::{load, only_bsdf};
use super::*;
use crate::sampling::Sampler;
use crate::scene::texture::Texture;

const CHI2_RUNS: usize = 14;
const N: u64 = 100_000;

fn c(v: f32) -> Option<Texture> {
    Some(Texture::Constant(Vec3::splat(v)))
}

/// Every lobe off but the diffuse reflection.
fn base(color: Vec3, roughness: f32) -> PrincipledThin {
    PrincipledThin {
        base_color: Texture::Constant(color),
        roughness: Texture::Constant(Vec3::splat(roughness)),
        anisotropic: None,
        spec_trans: None,
        spec_tint: None,
        sheen: None,
        sheen_tint: None,
        flatness: None,
        diff_trans: None,
        eta: Texture::Constant(Vec3::splat(1.5)),
        diffuse_reflectance_sampling_rate: 1.0,
        specular_reflectance_sampling_rate: 1.0,
        specular_transmittance_sampling_rate: 1.0,
        diffuse_transmittance_sampling_rate: 1.0,
    }
}

fn cases() -> Vec<(&'static str, Bsdf)> {
    let col = Vec3::new(0.8, 0.5, 0.3);
    let mut all = base(col, 0.5);
    all.anisotropic = c(0.5);
    all.spec_trans = c(0.6);
    all.spec_tint = c(0.3);
    all.sheen = c(0.7);
    all.sheen_tint = c(0.4);
    all.flatness = c(0.3);
    all.diff_trans = c(0.8);
    all.eta = Texture::Constant(Vec3::splat(1.33));
    let mut glass = base(col, 0.4);
    glass.spec_trans = c(0.9);
    let mut leaf = base(col, 0.6);
    leaf.diff_trans = c(1.4);
    leaf.diffuse_transmittance_sampling_rate = 0.5;
    vec![
        ("thin default", Bsdf::PrincipledThin(base(col, 0.5))),
        ("thin all lobes", Bsdf::PrincipledThin(all)),
        ("thin glass", Bsdf::PrincipledThin(glass)),
        ("thin leaf", Bsdf::PrincipledThin(leaf)),
    ]
}

#[test]
fn chi2_principledthin() {
    // Front at two angles and from the back (both sides are the same
    // model, mirrored), for each case.
    let mut runs = 0;
    for (k, (name, b)) in cases().iter().enumerate() {
        for (j, th) in [15.0f32, 70.0, 130.0].iter().enumerate() {
            let it = interaction(dir(*th, 0.9));
            chi2_sidak(name, b, &it, N, 3000 + (k * 10 + j) as u64, CHI2_RUNS);
            runs += 1;
        }
    }
    // A nearly smooth sheet (alpha 1e-3 after the roughness floor would be
    // a delta in all but name; 0.25 keeps bins resolvable).
    let mut sharp = base(Vec3::splat(0.7), 0.25);
    sharp.spec_trans = c(1.0);
    for (j, th) in [30.0f32, 160.0].iter().enumerate() {
        let it = interaction(dir(*th, 0.2));
        chi2_sidak(
            "thin sharp",
            &Bsdf::PrincipledThin(sharp.clone()),
            &it,
            N,
            3100 + j as u64,
            CHI2_RUNS,
        );
        runs += 1;
    }
    assert_eq!(runs, CHI2_RUNS);
}

/// `∫ pdf dwi` over the sphere (jittered `n x n` strata in (cos theta, phi)).
fn pdf_integral(b: &Bsdf, it: &Interaction, n: u64) -> f64 {
    let mut s = 0.0f64;
    for i in 0..n {
        for j in 0..n {
            let mut r = Sampler::new(17, i * n + j, 0);
            let c = -1.0 + 2.0 * (i as f64 + r.next_1d() as f64) / n as f64;
            let phi = 2.0 * std::f64::consts::PI * (j as f64 + r.next_1d() as f64) / n as f64;
            let st = (1.0 - c * c).max(0.0).sqrt();
            let l = Vec3::new((st * phi.cos()) as f32, (st * phi.sin()) as f32, c as f32);
            s += pdf(b, it, it.shading.to_world(l)) as f64;
        }
    }
    s * 4.0 * std::f64::consts::PI / (n * n) as f64
}

/// [`cases`] with the narrow glass made broad (roughness 0.8: scaled GGX
/// alpha 0.25), for the quadratures: at roughness 0.4 (alpha 0.06) the
/// 512^2-strata quadrature of the transmitted peak at 85 degrees was off
/// by 1.1% against the sampled acceptance (chi-square passes there).
fn broad_cases() -> Vec<(&'static str, Bsdf)> {
    let mut v = cases();
    let mut glass = base(Vec3::new(0.8, 0.5, 0.3), 0.8);
    glass.spec_trans = c(0.9);
    v[2] = ("thin broad glass", Bsdf::PrincipledThin(glass));
    v
}

#[test]
fn pdf_integrates_to_the_sampled_fraction() {
    // The lobe probabilities are normalised, so pdf integrates to 1 less
    // the fraction of samples the sampler rejects (specular directions
    // below the sheet or on the wrong side of their microfacet): the
    // quadrature (512^2 strata) against the observed acceptance (1e5
    // samples, binomial standard error <= 1.6e-3), within 5 standard
    // errors plus 5e-3 for the quadrature of the GGX peaks (roughness
    // >= 0.5 here). The purely diffuse cases accept everything: 1.
    for (name, b) in broad_cases() {
        for th in [0.0f32, 50.0, 85.0, 140.0] {
            let it = interaction(dir(th, 0.7));
            let q = pdf_integral(&b, &it, 512);
            let mut ok = 0u64;
            for i in 0..N {
                let mut s = Sampler::new(41, i, 0);
                ok += sample(&b, &it, s.next_1d(), s.next_2d()).is_some() as u64;
            }
            let f = ok as f64 / N as f64;
            let se = (f * (1.0 - f) / N as f64).sqrt().max(1.0 / N as f64);
            assert!(
                (q - f).abs() <= 5.0 * se + 5e-3,
                "{name} {th}: pdf integrates to {q}, samples accepted {f}"
            );
            if name == "thin default" || name == "thin leaf" {
                assert!((q - 1.0).abs() < 5e-3, "{name} {th}: {q}");
            }
        }
    }
}

#[test]
fn energy_and_sampling_agree() {
    // The integral of eval over the sphere (256^2 strata) equals the mean
    // sample weight (1e5 samples): 5 standard errors plus 3e-3 for the
    // quadrature, as for principled (the lobes here are broad).
    for (name, b) in broad_cases() {
        for th in [0.0f32, 45.0, 80.0, 135.0] {
            let it = interaction(dir(th, 0.4));
            let u = furnace_uniform(&b, &it, 256);
            let (m, se) = furnace_sampled(&b, &it, N, false);
            assert!(
                (u - m).abs() <= 5.0 * se + 3e-3 * u.max(1.0),
                "{name} {th}: quadrature {u} vs sampled {m} ± {se}"
            );
        }
    }
    // A white specular sheet (spec_trans 1): reflected plus transmitted
    // energy at most 1 (F + (1 - F) with masking losses), and most of it
    // kept at roughness 0.3 (measured 0.93-0.99). A white diffuse sheet
    // with diff_trans 1 (half through, half back; no retro-reflection at
    // roughness 0): Burley's (1 - F_i/2)(1 - F_o/2) makes it 1 at normal
    // incidence and less elsewhere.
    let mut glass = base(Vec3::ONE, 0.3);
    glass.spec_trans = c(1.0);
    let mut sheet = base(Vec3::ONE, 0.0);
    sheet.diff_trans = c(1.0);
    for (name, b) in [("glass", glass), ("sheet", sheet)] {
        let b = Bsdf::PrincipledThin(b);
        for th in [0.0f32, 50.0, 80.0, 120.0] {
            let (m, se) = furnace_sampled(&b, &interaction(dir(th, 0.4)), N, false);
            assert!(
                m <= 1.0 + 5.0 * se && m > 0.75,
                "white {name} {th}: {m} ± {se}"
            );
        }
    }
}

#[test]
fn principledthin_is_reciprocal() {
    // f(a, d) / |cos d| = f(d, a) / |cos a|, relative 5e-4 (f32 rounding
    // of the same expressions in another order): every lobe for pairs on
    // one side; through the sheet the specular lobe is reciprocal only
    // where both microfacet side tests pass (Mitsuba tests `wi . h < 0`
    // one way and `wo . h' > 0` the other, and `h'` is `h` turned half
    // about the normal), so transmitted pairs are compared where both
    // values are non-zero, on the glass (no diffuse transmission hiding a
    // zero specular part).
    let all = cases().swap_remove(1).1;
    let glass = cases().swap_remove(2).1;
    let mut checked = [0, 0];
    let mut one_way = 0;
    for i in 0..6000 {
        let mut s = Sampler::new(7, i, 0);
        let a = crate::sampling::warp::square_to_uniform_sphere(s.next_2d());
        let d = crate::sampling::warp::square_to_uniform_sphere(s.next_2d());
        if a.z.abs() < 1e-2 || d.z.abs() < 1e-2 {
            continue;
        }
        let through = a.z * d.z < 0.0;
        let b = if through { &glass } else { &all };
        let (ia, id) = (interaction(a), interaction(d));
        let f_ad = eval(b, &ia, id.wo) / d.z.abs();
        let f_da = eval(b, &id, ia.wo) / a.z.abs();
        if through && (f_ad == Vec3::ZERO) != (f_da == Vec3::ZERO) {
            one_way += 1;
            continue;
        }
        assert!(
            vec_rel_close(f_ad, f_da, 5e-4),
            "{f_ad} vs {f_da} for {a} {d}"
        );
        checked[through as usize] += (f_ad != Vec3::ZERO) as usize;
    }
    assert!(
        checked[0] > 2000 && checked[1] > 100,
        "{checked:?}, {one_way} one-way"
    );
}

#[test]
fn both_sides_are_the_same() {
    // Mirroring both directions through the sheet changes nothing.
    for (name, b) in cases() {
        for k in 0..200 {
            let wo = dir(5.0 + 0.4 * k as f32, 0.31 * k as f32);
            let wi = dir(3.0 + 0.87 * k as f32, 1.7 + 0.53 * k as f32);
            let flip = |v: Vec3| Vec3::new(v.x, v.y, -v.z);
            let (f, g) = (
                eval(&b, &interaction(wo), interaction(wi).wo),
                eval(&b, &interaction(flip(wo)), interaction(flip(wi)).wo),
            );
            assert!(vec_rel_close(f, g, 1e-5), "{name}: {f} vs {g}");
        }
    }
}

/// Mitsuba 3.9.1's `eval` (RGB) and `pdf` of `principledthin` at fixed
/// directions, from `tests/principledthin/mitsuba_eval.py` (its output,
/// `tests/principledthin/mitsuba_eval.txt`): (case, (theta, phi) of `wo`,
/// (theta, phi) of `wi`, eval, pdf).
#[rustfmt::skip]
#[allow(clippy::type_complexity, clippy::excessive_precision)] // Mitsuba's printed table, as printed
const MITSUBA: &[(&str, (f32, f32), (f32, f32), [f32; 3], f32)] = &[
("default", (30.0, 0.3), (40.0, 3.5), [1.9509648e-01, 1.2193529e-01, 7.3161177e-02], 2.4383950e-01),
("default", (60.0, 1.0), (20.0, 2.0), [2.4164590e-01, 1.5102869e-01, 9.0617210e-02], 2.9911345e-01),
("default", (10.0, 0.0), (15.0, 3.1), [2.4597098e-01, 1.5373187e-01, 9.2239119e-02], 3.0746374e-01),
("default", (45.0, 0.5), (135.0, 3.7), [0.0000000e+00, 0.0000000e+00, 0.0000000e+00], 0.0000000e+00),
("default", (150.0, 0.2), (160.0, 3.0), [2.3929419e-01, 1.4955887e-01, 8.9735314e-02], 2.9911345e-01),
("default", (150.0, 0.2), (30.0, 3.0), [0.0000000e+00, 0.0000000e+00, 0.0000000e+00], 0.0000000e+00),
("default", (20.0, 0.4), (165.0, 0.3), [0.0000000e+00, 0.0000000e+00, 0.0000000e+00], 0.0000000e+00),
("all", (30.0, 0.3), (40.0, 3.5), [7.5458527e-02, 5.4827012e-02, 4.1072670e-02], 7.1817696e-01),
("all", (60.0, 1.0), (20.0, 2.0), [5.5400986e-02, 3.4657873e-02, 2.0829130e-02], 7.4746907e-02),
("all", (10.0, 0.0), (15.0, 3.1), [9.2517287e-02, 6.7028180e-02, 5.0035428e-02], 9.4746232e-01),
("all", (45.0, 0.5), (135.0, 3.7), [1.0041196e+01, 6.2757473e+00, 3.7654483e+00], 6.4749260e+00),
("all", (150.0, 0.2), (160.0, 3.0), [7.1383983e-02, 4.9098354e-02, 3.4241270e-02], 4.8893625e-01),
("all", (150.0, 0.2), (30.0, 3.0), [2.4731418e-01, 1.5457137e-01, 9.2742831e-02], 1.7950872e-01),
("all", (20.0, 0.4), (165.0, 0.3), [5.6149833e-02, 3.5093646e-02, 2.1056188e-02], 5.9906200e-02),
("glass", (30.0, 0.3), (40.0, 3.5), [1.3141008e-01, 1.2409541e-01, 1.1921898e-01], 1.3258991e+00),
("glass", (60.0, 1.0), (20.0, 2.0), [2.4265278e-02, 1.5294967e-02, 9.3147606e-03], 3.4139387e-02),
("glass", (10.0, 0.0), (15.0, 3.1), [2.6005134e-01, 2.5082743e-01, 2.4467814e-01], 2.9715376e+00),
("glass", (45.0, 0.5), (135.0, 3.7), [2.1829420e+01, 1.3643388e+01, 8.1860332e+00], 1.4369101e+01),
("glass", (150.0, 0.2), (160.0, 3.0), [8.2664296e-02, 7.3690891e-02, 6.7708626e-02], 7.5266898e-01),
("glass", (150.0, 0.2), (30.0, 3.0), [6.7663765e-01, 4.2289859e-01, 2.5373918e-01], 4.4121620e-01),
("glass", (20.0, 0.4), (165.0, 0.3), [8.6695841e-03, 5.4184902e-03, 3.2510941e-03], 5.6443862e-03),
("leaf", (30.0, 0.3), (40.0, 3.5), [5.8534794e-02, 3.6584243e-02, 2.1950547e-02], 1.1254132e-01),
("leaf", (60.0, 1.0), (20.0, 2.0), [7.2859414e-02, 4.5537136e-02, 2.7322281e-02], 1.3805237e-01),
("leaf", (10.0, 0.0), (15.0, 3.1), [7.3791295e-02, 4.6119563e-02, 2.7671738e-02], 1.4190635e-01),
("leaf", (45.0, 0.5), (135.0, 3.7), [1.2604427e-01, 7.8777671e-02, 4.7266606e-02], 1.2119643e-01),
("leaf", (150.0, 0.2), (160.0, 3.0), [7.1788780e-02, 4.4867989e-02, 2.6920792e-02], 1.3805237e-01),
("leaf", (150.0, 0.2), (30.0, 3.0), [1.5437208e-01, 9.6482553e-02, 5.7889532e-02], 1.4843470e-01),
("leaf", (20.0, 0.4), (165.0, 0.3), [1.7217968e-01, 1.0761230e-01, 6.4567380e-02], 1.6555740e-01),
];

#[test]
fn principledthin_matches_mitsuba() {
    // Relative 1e-3: f32 evaluations of the same expressions in another
    // order, printed to 8 digits; a wrong lobe or weight is off by more.
    let xml = |name: &str| match name {
        "default" => {
            r#"<bsdf type="principledthin"><rgb name="base_color" value="0.8, 0.5, 0.3"/></bsdf>"#
        }
        "all" => {
            r#"<bsdf type="principledthin"><rgb name="base_color" value="0.8, 0.5, 0.3"/>
            <float name="roughness" value="0.4"/><float name="anisotropic" value="0.5"/>
            <float name="spec_trans" value="0.6"/><float name="spec_tint" value="0.3"/>
            <float name="sheen" value="0.7"/><float name="sheen_tint" value="0.4"/>
            <float name="flatness" value="0.3"/><float name="diff_trans" value="0.8"/>
            <float name="eta" value="1.33"/></bsdf>"#
        }
        "glass" => {
            r#"<bsdf type="principledthin"><rgb name="base_color" value="0.8, 0.5, 0.3"/>
            <float name="roughness" value="0.3"/><float name="spec_trans" value="0.9"/>
            <float name="eta" value="1.5"/></bsdf>"#
        }
        _ => {
            r#"<bsdf type="principledthin"><rgb name="base_color" value="0.8, 0.5, 0.3"/>
            <float name="roughness" value="0.6"/><float name="diff_trans" value="1.4"/>
            <float name="diffuse_transmittance_sampling_rate" value="0.5"/></bsdf>"#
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
        let q = pdf(&b, &it, wi);
        assert!(
            (q - p).abs() <= 1e-3 * p.max(1e-6),
            "{name} {to} {ti}: pdf {q} vs Mitsuba {p}"
        );
    }
}

#[test]
fn xml_principledthin() {
    let b = only_bsdf(
        r#"<bsdf type="principledthin"><float name="diff_trans" value="1.5"/>
        <float name="spec_trans" value="0"/></bsdf>"#,
    );
    let Bsdf::PrincipledThin(p) = b else {
        panic!("{b:?}")
    };
    // spec_trans given as 0: the lobe is off (Mitsuba's get_flag).
    assert!(p.spec_trans.is_none() && p.diff_trans.is_some());
    assert!(b_transmits(&Bsdf::PrincipledThin(p)));
    let e = load(r#"<bsdf type="principledthin"><float name="diff_trans" value="2.5"/></bsdf>"#)
        .unwrap_err();
    assert!(e.message.contains("diff_trans"), "{e}");
    let e =
        load(r#"<bsdf type="principledthin"><float name="eta" value="-1"/></bsdf>"#).unwrap_err();
    assert!(e.message.contains("'eta'") && e.line.is_some(), "{e}");
}

fn b_transmits(b: &Bsdf) -> bool {
    b.has_transmission()
}
