//! Plugins Mitsuba 3's public scenes ask for (branch `loader4`): the
//! `orthogonal` sampler, `gridvolume`'s `wrap_mode`, `constvolume`'s
//! `to_world`, and the message for a capitalised plugin name (which Mitsuba
//! 3 refuses too). Each loads from XML as Mitsuba's files write it, or stops
//! at its line with what was expected.

mod common;

use std::path::Path;

use caustica::media::grid::{vol_bytes, WrapMode};
use caustica::media::Density;
use caustica::sampling::setup_from_spec;
use caustica::scene::load_scene_str;
use glam::Vec3;

fn scene(body: &str) -> String {
    format!("<scene version=\"3.0.0\">\n{body}\n</scene>")
}

#[test]
fn orthogonal_sampler_rounds_to_a_prime_square_and_refuses_other_strengths() {
    // docs/scenes/sampler_orthogonal_25spp.xml asks for 25 (5^2); 10 and
    // 26 round up to 25 and 49 as in Mitsuba (it warns).
    for (spp, want) in [(25u32, 25u32), (10, 25), (26, 49), (1, 4)] {
        let xml = scene(&format!(
            r#"<sensor type="perspective"><sampler type="orthogonal">
            <integer name="sample_count" value="{spp}"/><boolean name="jitter" value="false"/>
            <integer name="strength" value="2"/></sampler></sensor>"#
        ));
        let s = load_scene_str(&xml, Path::new("."), &[]).unwrap();
        let setup = setup_from_spec(&s.sampler, 0, s.sampler.sample_count).unwrap();
        assert_eq!(setup.config.sample_count(), want, "{spp}");
    }
    let xml = scene(
        "<sensor type=\"perspective\"><sampler type=\"orthogonal\">\n<integer name=\"strength\" value=\"3\"/></sampler></sensor>",
    );
    let s = load_scene_str(&xml, Path::new("."), &[]).unwrap();
    let e = setup_from_spec(&s.sampler, 0, 16).unwrap_err();
    assert!(e.contains("strength 2") && e.contains("got 3"), "{e}");
}

fn medium_scene(volume: &str) -> String {
    scene(&format!(
        r#"<medium type="heterogeneous" id="m"><float name="scale" value="2"/>
        {volume}
        </medium>
        <shape type="sphere"><ref id="m" name="interior"/><bsdf type="null"/></shape>"#
    ))
}

#[test]
fn gridvolume_takes_every_wrap_mode_and_names_a_wrong_one() {
    let dir = common::TempDir::new("loader4", "wrap");
    let data = [0.1f32, 0.9, 0.4, 0.6];
    std::fs::write(
        dir.join("a.vol"),
        vol_bytes([2, 2, 1], 1, (Vec3::ZERO, Vec3::ONE), &data),
    )
    .unwrap();
    for mode in ["clamp", "repeat", "mirror"] {
        let xml = medium_scene(&format!(
            r#"<volume name="sigma_t" type="gridvolume"><string name="wrap_mode" value="{mode}"/>
            <string name="filename" value="a.vol"/></volume>"#
        ));
        let scene = load_scene_str(&xml, &dir.0, &[]).unwrap_or_else(|e| panic!("{mode}: {e}"));
        // The mode reaches the grid the medium reads (not only the parser).
        let want = match mode {
            "clamp" => WrapMode::Clamp,
            "repeat" => WrapMode::Repeat,
            _ => WrapMode::Mirror,
        };
        match &scene.media.media[0].density {
            Density::Heterogeneous { sigma_t, .. } => assert_eq!(sigma_t.wrap, want, "{mode}"),
            other => panic!("{mode}: not a grid medium: {other:?}"),
        }
    }
    let xml = medium_scene(
        "<volume name=\"sigma_t\" type=\"gridvolume\">\n<string name=\"wrap_mode\" value=\"wrap\"/>\n<string name=\"filename\" value=\"a.vol\"/></volume>",
    );
    let e = load_scene_str(&xml, &dir.0, &[]).unwrap_err().to_string();
    assert!(
        e.contains(":4:") && e.contains("'clamp', 'repeat' or 'mirror'") && e.contains("'wrap'"),
        "{e}"
    );
}

#[test]
fn constvolume_takes_to_world() {
    // tests/scenes/participating_media/test_hetero_spectral_sigmat_no_scattering_volpath.xml
    // places its constant albedo with a to_world, as every Mitsuba volume may.
    let xml = medium_scene(
        r#"<volume name="albedo" type="constvolume"><float name="value" value="0.5"/>
        <transform name="to_world"><scale value="3"/></transform></volume>"#,
    )
    .replace("heterogeneous", "homogeneous");
    load_scene_str(&xml, Path::new("."), &[]).unwrap();
}

#[test]
fn constvolume_to_world_must_be_invertible() {
    // Its box bounds a heterogeneous medium, so a singular to_world (no
    // box, no inverse) is refused at its line, not rendered as NaN.
    let xml = medium_scene(
        r#"<volume name="sigma_t" type="constvolume"><float name="value" value="0.5"/>
        <transform name="to_world"><scale x="1" y="0" z="1"/></transform></volume>"#,
    );
    let e = load_scene_str(&xml, Path::new("."), &[])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(":4:") && e.contains("to_world must be invertible"),
        "{e}"
    );
}

/// Mitsuba's `homogeneous` medium with a gridvolume albedo loads (as a
/// heterogeneous medium whose constant sigma_t spans all of space; its
/// image against Mitsuba: `tests/homogeneous_albedo.rs`).
#[test]
fn homogeneous_medium_with_an_albedo_grid_loads() {
    let dir = common::TempDir::new("loader4", "albedo");
    std::fs::write(
        dir.join("a.vol"),
        vol_bytes([1, 1, 1], 1, (Vec3::ZERO, Vec3::ONE), &[0.5]),
    )
    .unwrap();
    let xml = medium_scene(
        r#"<volume name="albedo" type="gridvolume"><string name="filename" value="a.vol"/></volume>"#,
    )
    .replace("heterogeneous", "homogeneous");
    let sc = load_scene_str(&xml, &dir.0, &[]).unwrap();
    let m = &sc.media.media[0];
    // sigma_t (1, times the scale 2) everywhere, far outside the grid's
    // box too; the albedo from the grid.
    for p in [Vec3::ZERO, Vec3::splat(0.5), Vec3::new(-40.0, 7.0, 1e3)] {
        let c = m.coefficients(p);
        assert_eq!(c.sigma_t, Vec3::splat(2.0), "{p}");
        assert_eq!(c.albedo, Vec3::splat(0.5), "{p}");
    }
    // The same grid in a heterogeneous medium with a constant sigma_t loads.
    let xml = medium_scene(
        r#"<volume name="albedo" type="gridvolume"><string name="filename" value="a.vol"/></volume>"#,
    );
    load_scene_str(&xml, &dir.0, &[]).unwrap();
}

#[test]
fn capitalised_plugin_names_are_refused_as_mitsuba_does() {
    // docs/scenes/principled_blend_creation/*.xml write type="Rectangle";
    // Mitsuba 3.9.1 stops there too ("Plugin \"Rectangle\" not found").
    let xml = scene("<shape type=\"Rectangle\"/>");
    let e = load_scene_str(&xml, Path::new("."), &[])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(":2:")
            && e.contains("did you mean 'rectangle'")
            && e.contains("Mitsuba 3 refuses 'Rectangle' too"),
        "{e}"
    );
    // An unknown name gets no guess.
    let e = load_scene_str(&scene("<shape type=\"torus\"/>"), Path::new("."), &[])
        .unwrap_err()
        .to_string();
    assert!(!e.contains("did you mean"), "{e}");
}
