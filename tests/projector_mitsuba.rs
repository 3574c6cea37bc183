//! The `projector` emitter and the textured `spot` against Mitsuba 3's
//! renderings of the same files, and their photon emission against path
//! tracing.
//!
//! Scenes: tests/reference/projector/{projector,spot}.xml (a diffuse floor
//! and wall; an off-axis textured projector with `fov_axis` y over an 8x6
//! image and a constant one sized by `focal_length`; a spot with the same
//! image as its `texture`). References: {projector,spot}-mitsuba-48.exr,
//! Mitsuba 3.9.1 scalar_rgb `direct`, 4096 spp (make_reference.py beside
//! them).
//!
//! Direct light: `common::assert_tiles_match` (each 8x8 tile's mean over two
//! 256-spp renders within 5 standard errors from their difference plus 1%
//! of the value; whole-image means within 1%). With delta lights and a box
//! filter the only noise is where the pixel footprint straddles an edge of
//! the projected image, so the 1% is the margin that matters: a mirrored
//! image, a wrong aspect (fov on the wrong axis) or a wrong `cos^3` / `1 /
//! z^2` law moves whole tiles by far more. Measured when written: image
//! means within 0.11% (projector) and 0.02% (spot) of Mitsuba's.
//!
//! Photons: `sppm` takes direct light by next-event estimation and all
//! indirect light from photons (deposited from their second hit on), so
//! `sppm - direct` is what the photons emitted by the projector or spot
//! carry and `path - direct` the same quantity path-traced. Their image
//! means must agree within 3%: measured 0.2% (projector) and 0.8% (spot) at
//! 256 spp; a photon power off by any factor that matters (pi, the image
//! plane's area, the texture's density) is far outside it.

mod common;

use std::path::Path;

use caustica::film::{read_image, Image};
use caustica::scene::load_scene;

fn render(name: &str, integrator: &str, spp: u32, seed: u64) -> Image {
    let defines = [
        ("res".to_string(), "48".to_string()),
        ("integrator".to_string(), integrator.to_string()),
    ];
    let path = format!("tests/reference/projector/{name}.xml");
    let sc = load_scene(Path::new(&path), &defines).unwrap();
    common::render_image(
        &sc,
        caustica::accel::Backend::default_available(),
        spp,
        seed,
    )
    .0
}

fn matches_mitsuba(name: &str) {
    let reference = read_image(Path::new(&format!(
        "tests/reference/projector/{name}-mitsuba-48.exr"
    )))
    .unwrap();
    let a = render(name, "direct", 256, 1);
    let b = render(name, "direct", 256, 2);
    let worst = common::assert_tiles_match(name, &a, &b, &reference);
    eprintln!("{name}: worst tile error / tolerance: {worst}");
}

#[test]
fn projector_matches_mitsuba_by_tile() {
    matches_mitsuba("projector");
}

#[test]
fn textured_spot_matches_mitsuba_by_tile() {
    matches_mitsuba("spot");
}

fn photons_carry_the_indirect_light(name: &str) {
    let mean = |img: &Image| {
        let m = img.mean();
        (m[0] + m[1] + m[2]) / 3.0
    };
    let direct = mean(&render(name, "direct", 256, 3));
    let path = mean(&render(name, "path", 256, 3)) - direct;
    let sppm = mean(&render(name, "sppm", 256, 3)) - direct;
    eprintln!("{name}: indirect light, path {path}, sppm {sppm}, direct {direct}");
    assert!(
        path > 0.1 * direct,
        "{name}: too little indirect light to test"
    );
    assert!(
        ((sppm - path) / path).abs() < 0.03,
        "{name}: indirect light from photons {sppm} vs path {path}"
    );
}

#[test]
fn projector_photons_match_path() {
    photons_carry_the_indirect_light("projector");
}

#[test]
fn textured_spot_photons_match_path() {
    photons_carry_the_indirect_light("spot");
}

fn load_err(xml: &str) -> String {
    let dir = Path::new("tests/reference/projector");
    match caustica::scene::load_scene_str(xml, dir, &[]) {
        Ok(_) => panic!("loaded: {xml}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn unsupported_parameters_are_named() {
    let e = load_err(
        r#"<scene version="3.0.0"><emitter type="projector">
        <float name="fov" value="30"/><float name="near_clip" value="0.1"/>
        </emitter></scene>"#,
    );
    assert!(
        e.contains(":2:") && e.contains("'near_clip'") && e.contains("projector"),
        "{e}"
    );
    let e = load_err(
        r#"<scene version="3.0.0"><emitter type="spot">
        <rgb name="texture" value="0.5"/>
        </emitter></scene>"#,
    );
    assert!(e.contains("spatially varying"), "{e}");
    let e = load_err(
        r#"<scene version="3.0.0"><emitter type="projector">
        <float name="fov" value="180"/>
        </emitter></scene>"#,
    );
    assert!(e.contains("projector emitter") && e.contains("fov"), "{e}");
}

/// The two polarisation-only BSDFs stop with a reason, at their line.
#[test]
fn polarisation_only_bsdfs_are_refused_with_a_reason() {
    let e = load_err(
        "<scene version=\"3.0.0\">\n<shape type=\"rectangle\"><bsdf type=\"polarizer\"/></shape></scene>",
    );
    assert!(
        e.contains(":2:") && e.contains("'polarizer'") && e.contains("polarization"),
        "{e}"
    );
    let e = load_err(
        "<scene version=\"3.0.0\">\n<shape type=\"rectangle\"><bsdf type=\"measured_polarized\"/></shape></scene>",
    );
    assert!(
        e.contains(":2:") && e.contains("'measured_polarized'") && e.contains("polarized"),
        "{e}"
    );
}

/// BMP bitmaps (Mitsuba's `docs/scenes/emitter_projector_textured.xml`
/// projects `flower.bmp`) decode as 8-bit sRGB, as PNG does.
#[test]
fn bmp_bitmaps_load_as_srgb() {
    use caustica::scene::texture::{srgb_to_linear, Bitmap, FilterType, WrapMode};
    let dir = common::TempDir::new("projector", "bmp");
    let path = dir.join("two.bmp");
    let img = image::RgbImage::from_raw(2, 1, vec![255, 128, 0, 10, 20, 30]).unwrap();
    img.save_with_format(&path, image::ImageFormat::Bmp)
        .unwrap();
    let b = Bitmap::load(&path, false, FilterType::Nearest, WrapMode::Clamp).unwrap();
    assert_eq!((b.width, b.height), (2, 1));
    let want = |v: u8| srgb_to_linear(v as f32 / 255.0);
    let t0 = b.texels[0];
    let t1 = b.texels[1];
    for (got, v) in [
        (t0.x, 255),
        (t0.y, 128),
        (t0.z, 0),
        (t1.x, 10),
        (t1.y, 20),
        (t1.z, 30),
    ] {
        assert!((got - want(v)).abs() < 1e-3, "{got} vs {}", want(v));
    }
}
