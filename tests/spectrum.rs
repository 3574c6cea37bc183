//! Spectra become RGB as Mitsuba 3 makes them. The expected numbers come
//! from Mitsuba 3.9.1 by `tests/spectrum/mitsuba_expected.py` (its output is
//! quoted beside each one).

use std::path::Path;

use caustica::scene::texture::Texture;
use caustica::scene::{load_scene_str, Bsdf, Emitter, Scene};
use glam::Vec3;

mod common;

fn load(body: &str) -> Scene {
    load_scene_str(
        &format!("<scene version=\"3.0.0\">{body}</scene>"),
        Path::new("."),
        &[],
    )
    .unwrap()
}

fn close(got: Vec3, want: [f32; 3], rel: f32) {
    for k in 0..3 {
        let (g, w) = (got[k], want[k]);
        assert!(
            (g - w).abs() <= rel * w.abs(),
            "channel {k}: got {got:?}, want {want:?} (relative tolerance {rel})"
        );
    }
}

fn constant_radiance(s: &Scene) -> Vec3 {
    match &s.emitters[0] {
        Emitter::Constant { radiance } => *radiance,
        e => panic!("not a constant emitter: {e:?}"),
    }
}

/// A reflectance list: Mitsuba's scalar_rgb srgb texture holds
/// [0.7056052684783936, 0.4265376329421997, 0.17419752478599548].
/// Both sides run the same deterministic sum (Mitsuba in f32, caustica in
/// f64), so they agree to float rounding: 1e-4 relative.
#[test]
fn reflectance_list_matches_mitsuba() {
    let s = load(
        r#"<bsdf type="diffuse" id="b"><spectrum name="reflectance" value="400:0.1, 500:0.3, 600:0.6, 700:0.8"/></bsdf>"#,
    );
    let c = match &s.bsdfs[0] {
        Bsdf::Diffuse(d) => match &d.reflectance {
            Texture::Constant(c) => *c,
            t => panic!("{t:?}"),
        },
        b => panic!("{b:?}"),
    };
    close(c, [0.705_605_27, 0.426_537_63, 0.174_197_52], 1e-4);
}

/// An emitter list: the pixel of Mitsuba's scalar_rgb 1x1 render of a
/// constant emitter, [3.522407054901123, 2.3518481254577637,
/// 1.249861240386963] (not clamped to 1: radiance is unbounded). 1e-4 as
/// above.
#[test]
fn emitter_list_matches_mitsuba() {
    let s = load(
        r#"<emitter type="constant"><spectrum name="radiance" value="400:1, 500:2, 600:3, 700:2"/></emitter>"#,
    );
    close(
        constant_radiance(&s),
        [3.522_407, 2.351_848, 1.249_861_2],
        1e-4,
    );
}

/// A 5000 K blackbody: Mitsuba's RGB variants refuse it, so the reference is
/// its scalar_spectral render, [15294.9921875, 12094.1826171875,
/// 9616.0361328125], a Monte Carlo estimate over wavelengths (65536
/// samples). The same script's spectral render of the emitter list above is
/// within 0.31% of the exact RGB value, so 1% holds the estimate's error
/// with room and still catches a wrong normalisation (a factor 106.75) or
/// the wrong units.
#[test]
fn blackbody_matches_mitsuba_spectral() {
    let s = load(
        r#"<emitter type="constant"><spectrum type="blackbody" name="radiance"><float name="temperature" value="5000"/></spectrum></emitter>"#,
    );
    close(
        constant_radiance(&s),
        [15294.992, 12094.183, 9616.036],
        0.01,
    );
    // The Mitsuba 0.6 tag, with a scale.
    let s = load(
        r#"<emitter type="constant"><blackbody name="radiance" temperature="5000K" scale="0.5"/></emitter>"#,
    );
    close(constant_radiance(&s), [7647.496, 6047.091, 4808.018], 0.01);
}

/// A `.spd` file gives the same as the same list inline.
#[test]
fn spd_file_equals_the_inline_list() {
    let dir = common::TempDir::new("spd", "inline");
    std::fs::write(
        dir.join("r.spd"),
        "# wavelength value\n400 0.1\n500 0.3\n\n600 0.6\n700 0.8\n",
    )
    .unwrap();
    let xml = r#"<scene version="3.0.0"><bsdf type="diffuse"><spectrum name="reflectance" filename="r.spd"/></bsdf></scene>"#;
    let s = load_scene_str(xml, &dir, &[]).unwrap();
    let Bsdf::Diffuse(d) = &s.bsdfs[0] else {
        panic!()
    };
    let Texture::Constant(c) = &d.reflectance else {
        panic!()
    };
    close(*c, [0.705_605_27, 0.426_537_63, 0.174_197_52], 1e-4);
}

/// Bad spectra stop with the element's line.
#[test]
fn bad_spectra_are_errors_with_positions() {
    for (body, what) in [
        (
            r#"<spectrum name="radiance" value="500:1, 400:2"/>"#,
            "increasing",
        ),
        (
            r#"<spectrum name="radiance" value="400:1, 500:x"/>"#,
            "wavelength:value pair",
        ),
        (
            r#"<spectrum name="radiance" filename="missing.spd"/>"#,
            "not found",
        ),
        (
            r#"<spectrum type="d65" name="radiance"/>"#,
            "supported: blackbody",
        ),
        (
            r#"<spectrum type="blackbody" name="radiance"><float name="temperature" value="-3"/></spectrum>"#,
            "positive",
        ),
    ] {
        let xml = format!(
            "<scene version=\"3.0.0\">\n<emitter type=\"constant\">\n{body}</emitter></scene>"
        );
        let e = load_scene_str(&xml, Path::new("."), &[]).unwrap_err();
        assert_eq!(e.line, Some(3), "{e}");
        assert!(e.message.contains(what), "{e}");
    }
}
