//! The second read of the sixteenth session's merges (volbias, lightpick,
//! irrvar, photonrate11, prolog16, review16).

mod common;

use std::path::Path;

use caustica::accel::Backend;
use caustica::integrators::wavefront::prepared::Prepared;
use caustica::scene::light::Lights;
use common::*;

/// A scene of `n` rectangle emitters of sizes and radiances that vary
/// (areas and luminances whose f32 products round differently from f64's),
/// the first 4 m^2 of radiance `first` (1e38 puts its power `pi A L`,
/// pi x 4 x 7.4e37 in luminance = 9.3e38, past f32::MAX, not f64's), with
/// the integrator's `emitter_choice`.
fn rectangles(n: usize, first: f32, choice: &str) -> String {
    let mut s = format!(
        r#"<scene version="3.0.0"><integrator type="path"><string name="emitter_choice" value="{choice}"/></integrator>
        <bsdf type="diffuse" id="w"/>
        <shape type="rectangle"><transform name="to_world"><scale value="10"/></transform><ref id="w"/></shape>"#
    );
    for i in 0..n {
        let size = if i == 0 { 1.0 } else { 0.1 + 0.37 * i as f32 };
        let l = if i == 0 { first } else { 1.3 + 2.71 * i as f32 };
        s += &format!(
            r#"<shape type="rectangle"><transform name="to_world"><scale value="{size}"/><rotate x="1" angle="180"/><translate x="{}" z="{}"/></transform>
            <ref id="w"/><emitter type="area"><rgb name="radiance" value="{l}, {}, {}"/></emitter></shape>"#,
            i as f32 - 2.0,
            1.0 + 0.3 * i as f32,
            0.7 * l,
            0.3 * l
        );
    }
    s + "</scene>"
}

/// The wavefront's emitter choice (`Prepared::lights[i].p_choice`, which
/// both its light samples and the MIS weights of its emitter hits read) is
/// the scalar `Lights`' next-event pmf bit for bit, for every choice:
/// lanes fall back to the scalar code for shapes outside the subset, whose
/// emitter hits are weighted with `Lights::pdf_area`, so the two must be
/// one distribution. The wavefront formed the power `pi A L` as an f32
/// product (`Lights`: f64), which rounds differently (emitter 0 of the
/// plain case: 0.04496106 against 0.044961065), and past f32::MAX
/// became infinite, a zero weight: that emitter was never light-sampled by
/// the lanes while a scalar-shaded hit on it took an MIS weight below 1.
#[test]
fn wavefront_choice_is_the_scalar_choice_bit_for_bit() {
    let dir = Path::new(".");
    for choice in ["power", "uniform", "mixture", "0.3"] {
        for first in [5.0f32, 1e38] {
            let scene = load_xml(&rectangles(6, first, choice), dir);
            let lights = Lights::new(&scene);
            let prep = Prepared::new(&scene).expect("area emitters on meshes only");
            for (i, lm) in prep.lights.iter().enumerate() {
                assert_eq!(
                    lm.p_choice.to_bits(),
                    lights.nee_pmf(i).to_bits(),
                    "{choice}, first radiance {first:e}: emitter {i}: wavefront {} vs Lights {}",
                    lm.p_choice,
                    lights.nee_pmf(i)
                );
            }
        }
    }
}

/// An unknown parameter of an integrator that has none of its own but
/// `emitter_choice` (depth, moment) is refused with the list it takes, not
/// "it takes: , emitter_choice" (the empty list joined before the comma);
/// one with parameters lists them, then `emitter_choice`.
#[test]
fn unknown_parameter_lists_what_the_integrator_takes() {
    let err = |kind: &str| {
        let xml = format!(
            r#"<scene version="3.0.0"><integrator type="{kind}"><integer name="foo" value="1"/>{}</integrator></scene>"#,
            if kind == "moment" {
                r#"<integrator type="path"/>"#
            } else {
                ""
            }
        );
        let scene = load_xml(&xml, Path::new("."));
        match caustica::integrators::create(&scene.integrator) {
            Ok(_) => panic!("{kind}: 'foo' accepted"),
            Err(e) => e,
        }
    };
    for kind in ["depth", "moment"] {
        let e = err(kind);
        assert!(
            e.contains(&format!(
                "integrator '{kind}' has no parameter 'foo'; it takes: emitter_choice"
            )),
            "{e}"
        );
    }
    let e = err("path");
    assert!(
        e.contains("it takes: max_depth, rr_depth, hide_emitters, emitter_choice"),
        "{e}"
    );
}

/// A glossy floor and a diffuse ball under four emitters of unlike powers:
/// a small bright rectangle, a dim sphere light, a point light and a
/// constant sky, with the integrator `kind` and `emitter_choice` `choice`.
fn four_lights(kind: &str, choice: &str) -> String {
    format!(
        r#"<scene version="3.0.0">
  <integrator type="{kind}">{depth}<string name="emitter_choice" value="{choice}"/></integrator>
  <sensor type="perspective"><float name="fov" value="50"/>
    <transform name="to_world"><lookat origin="0, 4, 6" target="0, 0, 0" up="0, 1, 0"/></transform>
    <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/><rfilter type="box"/></film></sensor>
  <shape type="rectangle"><transform name="to_world"><scale value="4"/><rotate x="1" angle="-90"/></transform>
    <bsdf type="roughconductor"><float name="alpha" value="0.15"/></bsdf></shape>
  <shape type="sphere"><point name="center" x="1.5" y="0.6" z="0.5"/><float name="radius" value="0.5"/>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.7"/></bsdf></shape>
  <shape type="rectangle"><transform name="to_world"><scale value="0.3"/><rotate x="1" angle="90"/><translate x="-1" y="2" z="-1"/></transform>
    <emitter type="area"><rgb name="radiance" value="60, 50, 40"/></emitter></shape>
  <shape type="sphere"><point name="center" x="-2" y="1.2" z="1.5"/><float name="radius" value="0.6"/>
    <emitter type="area"><rgb name="radiance" value="1, 2, 3"/></emitter></shape>
  <emitter type="point"><point name="position" x="2" y="3" z="-2"/><rgb name="intensity" value="10"/></emitter>
  <emitter type="constant"><rgb name="radiance" value="0.2, 0.25, 0.3"/></emitter>
</scene>"#,
        depth = if kind == "direct" {
            ""
        } else {
            r#"<integer name="max_depth" value="3"/>"#
        }
    )
}

/// The emitter choice changes the noise, not the mean: with MIS between
/// light samples and BSDF samples (path, direct; volpath without media runs
/// path's code), each emitter hit by a BSDF sample (the rectangle, the
/// sphere light, the sky seen in the glossy floor) must be weighted with
/// the pmf its light samples were drawn with, or the two weights stop
/// summing to 1 and the image moves with the choice. For each integrator,
/// seed by seed, the image mean (luminance) under `uniform` and `0.3` less
/// `power`'s (the same seed: correlated, so their difference is less noisy
/// than either) must be 0 within 5 standard errors of the mean difference
/// over 10 seeds of 32 spp (from the differences' spread). With `pdf_area`
/// and `pdf_env` reading the power pmf (`choice_pmf`) in place of the
/// sampled one this fails (checked by hand: path, uniform, +0.0131 =
/// 14.4 se).
#[test]
fn image_means_agree_over_emitter_choices() {
    let dir = Path::new(".");
    let lum = |m: [f64; 3]| 0.2126 * m[0] + 0.7152 * m[1] + 0.0722 * m[2];
    let seeds = 10u64;
    for kind in ["path", "direct"] {
        let means = |choice: &str| -> Vec<f64> {
            let scene = load_xml(&four_lights(kind, choice), dir);
            (0..seeds)
                .map(|s| {
                    let r = render_run(&scene, Backend::default_available(), 32, 100 + s);
                    lum(image_mean(&r.img))
                })
                .collect()
        };
        let power = means("power");
        for choice in ["uniform", "0.3"] {
            let d: Vec<f64> = means(choice)
                .iter()
                .zip(&power)
                .map(|(a, b)| a - b)
                .collect();
            let n = seeds as f64;
            let m = d.iter().sum::<f64>() / n;
            let se = (d.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0) / n).sqrt();
            eprintln!("{kind} {choice}: mean difference {m:.5}: {:.2} se", m / se);
            assert!(
                m.abs() < 5.0 * se,
                "{kind} {choice}: mean difference from power's {m} (se {se})"
            );
        }
    }
}
