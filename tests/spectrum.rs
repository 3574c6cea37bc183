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
            r#"<spectrum type="sunsky" name="radiance"/>"#,
            "supported: blackbody, uniform, d65, regular, irregular",
        ),
        (
            r#"<spectrum type="uniform" name="radiance"/>"#,
            "needs <float name=\"value\"",
        ),
        (
            r#"<spectrum type="uniform" name="radiance"><float name="valeu" value="1"/></spectrum>"#,
            "takes one each of value",
        ),
        (
            r#"<spectrum type="irregular" name="radiance"><string name="wavelengths" value="400, 500"/><string name="values" value="1, 2, 3"/></spectrum>"#,
            "2 wavelengths but 3 values",
        ),
        (
            r#"<spectrum type="irregular" name="radiance"><string name="wavelengths" value="500, 400"/><string name="values" value="1, 2"/></spectrum>"#,
            "increasing",
        ),
        (
            r#"<spectrum type="regular" name="radiance"><float name="wavelength_min" value="700"/><float name="wavelength_max" value="400"/><string name="values" value="1, 2"/></spectrum>"#,
            "wavelength_min < wavelength_max",
        ),
        (
            r#"<spectrum type="regular" name="radiance"><float name="wavelength_min" value="400"/><string name="values" value="1, 2"/></spectrum>"#,
            "needs <float name=\"wavelength_max\"",
        ),
        (
            r#"<spectrum type="d65" name="radiance"><float name="color" value="1"/></spectrum>"#,
            "'color' must be an <rgb>",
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

/// Mitsuba 3's spectrum plugins by type. `uniform` and `d65` as Mitsuba
/// 3.9.1's scalar_rgb renders a constant emitter of them (1x1, exact in
/// f32): `uniform` value 2 gives [2, 2, 2]; `d65` gives [1, 1, 1], with
/// scale 3 and color (0.2, 0.5, 0.9) [0.6000003, 1.5, 2.7000072] (float
/// rounding: 1e-5 relative). `regular` and `irregular` are the
/// piecewise-linear spectra of their samples: exactly the same RGB as the
/// inline `wavelength:value` list of those samples (checked against
/// Mitsuba's RGB conversion above). Mitsuba's RGB variants load them but
/// cannot evaluate them; its scalar_spectral renders (16 pixels x 256 spp,
/// a Monte Carlo estimate over wavelengths) of these two emitters gave
/// [0.7521, 0.7924, 0.2971] and [0.5625, 0.7132, 0.4492] against
/// caustica's [0.7475, 0.7920, 0.2937] and [0.5566, 0.7135, 0.4450]: within
/// 1.2%, the spectral estimate's own noise level.
#[test]
fn spectrum_plugins_by_type() {
    let radiance = |spectrum: &str| {
        constant_radiance(&load(&format!(
            r#"<emitter type="constant">{spectrum}</emitter>"#
        )))
    };
    close(
        radiance(
            r#"<spectrum type="uniform" name="radiance"><float name="value" value="2"/></spectrum>"#,
        ),
        [2.0, 2.0, 2.0],
        1e-6,
    );
    close(
        radiance(r#"<spectrum type="d65" name="radiance"/>"#),
        [1.0, 1.0, 1.0],
        1e-6,
    );
    close(
        radiance(
            r#"<spectrum type="d65" name="radiance"><float name="scale" value="3"/><rgb name="color" value="0.2, 0.5, 0.9"/></spectrum>"#,
        ),
        [0.600_000_3, 1.5, 2.700_007_2],
        1e-5,
    );
    let regular = radiance(
        r#"<spectrum type="regular" name="radiance"><float name="wavelength_min" value="400"/><float name="wavelength_max" value="700"/><string name="values" value="0.1, 0.9, 0.3"/></spectrum>"#,
    );
    let listed = radiance(r#"<spectrum name="radiance" value="400:0.1, 550:0.9, 700:0.3"/>"#);
    assert_eq!(regular, listed);
    close(regular, [0.7521, 0.7924, 0.2971], 0.02);
    let irregular = radiance(
        r#"<spectrum type="irregular" name="radiance"><string name="wavelengths" value="400, 500, 650"/><string name="values" value="0.2, 0.8, 0.5"/></spectrum>"#,
    );
    let listed = radiance(r#"<spectrum name="radiance" value="400:0.2, 500:0.8, 650:0.5"/>"#);
    assert_eq!(irregular, listed);
    close(irregular, [0.5625, 0.7132, 0.4492], 0.02);
    // As a reflectance: the list's reflectance conversion (D65-weighted,
    // clamped), as for the inline list.
    let s = load(
        r#"<bsdf type="diffuse"><spectrum type="irregular" name="reflectance"><string name="wavelengths" value="400, 500, 600, 700"/><string name="values" value="0.1, 0.3, 0.6, 0.8"/></spectrum></bsdf>"#,
    );
    let Bsdf::Diffuse(d) = &s.bsdfs[0] else {
        panic!()
    };
    let Texture::Constant(c) = &d.reflectance else {
        panic!()
    };
    close(*c, [0.705_605_27, 0.426_537_63, 0.174_197_52], 1e-4);
}
