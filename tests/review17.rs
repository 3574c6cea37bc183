//! The second read of the sixteenth session's merges (volbias, lightpick,
//! irrvar, photonrate11, prolog16, review16).

mod common;

use std::path::Path;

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
