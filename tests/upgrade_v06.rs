//! Files older than Mitsuba 2.0 (`<scene version="0.5.0">` / `"0.6.0"`,
//! the form of Bitterli's `scene.xml` downloads), read as Mitsuba 3.9.1
//! reads them (branch `loader9`): its three upgrade rules
//! (`src/scene/xml/parse/upgrade.rs`), and refusals where Mitsuba 3
//! refuses, naming the file, line and what is missing.
//!
//! The pair `tests/upgrade/pair_v06.xml` / `pair_v3.xml` is a scene of this
//! project's own written both ways; Mitsuba 3.9.1 (`scalar_rgb`, 16 spp,
//! seed 3) renders the two to identical bits, and the same scene with the
//! checkerboard's `to_uv` in the other order (translate after scale) to a
//! different image (largest pixel difference 0.58), so the order below is
//! Mitsuba's.

mod common;

use std::path::Path;

use caustica::scene::{load_scene, load_scene_str};

fn load_err(xml: &str) -> String {
    match load_scene_str(xml, Path::new("."), &[]) {
        Ok(_) => panic!("loaded, expected an error:\n{xml}"),
        Err(e) => e.to_string(),
    }
}

/// The message names line `line` (`<scene>:L:C` from the loader, `line
/// L, col C` from an integrator's parameter check).
fn at(e: &str, line: u32) -> bool {
    e.contains(&format!(":{line}:")) || e.contains(&format!("line {line},"))
}

fn v06(body: &str) -> String {
    format!("<scene version=\"0.6.0\">\n{body}\n</scene>")
}

/// The 0.6 file and its hand-written 3.x twin load to the same scene and
/// render the same bits (both backends): every rename (camelCase names,
/// the diffuse BSDF's `diffuseReflectance` texture, `uoffset`... as
/// `to_uv`) lands where the 3.x file puts it. The checkerboard's order
/// matters: with `to_uv` = translate * scale instead (the 3.x twin edited)
/// the image differs, so this test fails if the upgrade composes the other
/// way round.
#[test]
fn a_06_file_renders_as_its_3x_twin() {
    let dir = Path::new("tests/upgrade");
    let a = load_scene(&dir.join("pair_v06.xml"), &[]).unwrap();
    let b = load_scene(&dir.join("pair_v3.xml"), &[]).unwrap();
    let v3 = std::fs::read_to_string(dir.join("pair_v3.xml")).unwrap();
    let swapped = v3.replace(
        "<translate x=\"0.25\" y=\"0.1\"/>\n\t\t\t\t\t<scale x=\"3\" y=\"2\"/>",
        "<scale x=\"3\" y=\"2\"/>\n\t\t\t\t\t<translate x=\"0.25\" y=\"0.1\"/>",
    );
    assert_ne!(swapped, v3, "the twin's to_uv block was not found");
    let c = common::load_xml(&swapped, dir);
    assert_eq!(a.film.width, 24);
    for backend in common::backends() {
        let (ia, _) = common::render_image(&a, backend, 16, 3);
        let (ib, _) = common::render_image(&b, backend, 16, 3);
        let (ic, _) = common::render_image(&c, backend, 16, 3);
        assert_eq!(ia.pixels, ib.pixels, "{backend:?}");
        assert_ne!(
            ia.pixels, ic.pixels,
            "{backend:?}: to_uv order made no difference"
        );
        assert!(common::image_mean(&ia)[0] > 0.0);
    }
}

/// Mitsuba 3's own names for the 0.6 parameters it does not take: each
/// refused naming its line, the snake_case name and the name as written
/// (the messages Mitsuba 3.9.1 gives are in the comments).
#[test]
fn what_mitsuba_3_refuses_in_a_06_file_is_refused_by_name() {
    // Bitterli's teapot scene.xml: "Found 1 unreferenced property in
    // integrator plugin of type "path": boolean "strict_normals"".
    // (Integrator parameters are checked when the integrator is made.)
    let s = load_scene_str(
        &v06(
            "<integrator type=\"path\">\n<integer name=\"maxDepth\" value=\"65\"/>\n<boolean name=\"strictNormals\" value=\"true\"/>\n</integrator>",
        ),
        Path::new("."),
        &[],
    )
    .unwrap();
    let e = match caustica::integrators::create(&s.integrator) {
        Ok(_) => panic!("strict_normals was taken"),
        Err(e) => e.to_string(),
    };
    assert!(at(&e, 4) && e.contains("strict_normals"), "{e}");
    // The staircase, spaceship, living-room-2 copies: "unreferenced
    // property in bsdf plugin of type "roughconductor": float "ext_eta"".
    let e = load_err(&v06(
        "<bsdf type=\"roughconductor\" id=\"m\">\n<float name=\"alpha\" value=\"0.1\"/>\n<float name=\"extEta\" value=\"1\"/>\n</bsdf>",
    ));
    assert!(
        at(&e, 4) && e.contains("'ext_eta' (written 'extEta'"),
        "{e}"
    );
    // The torus: a conductor with an alpha.
    let e = load_err(&v06(
        "<bsdf type=\"conductor\" id=\"m\">\n<float name=\"alpha\" value=\"0.1\"/>\n</bsdf>",
    ));
    assert!(at(&e, 3) && e.contains("'alpha'"), "{e}");
    // The box: "encountered an unsupported XML element: <srgb>".
    let e = load_err(&v06(
        "<bsdf type=\"diffuse\">\n<srgb name=\"reflectance\" value=\"#808080\"/>\n</bsdf>",
    ));
    assert!(at(&e, 3) && e.contains("<srgb> is Mitsuba 0.6's"), "{e}");
    // Bathroom2, bookshelf: "could not parse RGB value "#ffff6a"".
    let e = load_err(&v06(
        "<bsdf type=\"diffuse\">\n<rgb name=\"reflectance\" value=\"#ffff6a\"/>\n</bsdf>",
    ));
    assert!(at(&e, 3) && e.contains("#rrggbb"), "{e}");
    // Artware, glass, water: "Invalid spectrum value "0.1" (expected
    // wavelength:value pairs)" for value="0.1 0.4 0.9".
    let e = load_err(&v06(
        "<bsdf type=\"plastic\">\n<spectrum name=\"diffuseReflectance\" value=\"0.1 0.4 0.9\"/>\n</bsdf>",
    ));
    assert!(at(&e, 3) && e.contains("list of plain numbers"), "{e}");
    // Mitsuba 0.5's test_bidir_1.xml: "unexpected <lookAt> element inside
    // <transform>".
    let e = load_err(&v06(
        "<shape type=\"sphere\">\n<transform name=\"toWorld\">\n<lookAt origin=\"0,0,1\" target=\"0,0,0\" up=\"0,1,0\"/>\n</transform>\n</shape>",
    ));
    assert!(e.contains("lookAt") && e.contains("<lookat>"), "{e}");
    // Both spellings in one object: one parameter given twice.
    let e = load_err(&v06(
        "<shape type=\"sphere\">\n<float name=\"radius\" value=\"1\"/>\n<transform name=\"toWorld\"><scale value=\"2\"/></transform>\n<transform name=\"to_world\"><scale value=\"2\"/></transform>\n</shape>",
    ));
    assert!(
        at(&e, 5) && e.contains("\"to_world\" is specified twice"),
        "{e}"
    );
    // uscale of the wrong type.
    let e = load_err(&v06(
        "<bsdf type=\"diffuse\">\n<texture type=\"checkerboard\" name=\"reflectance\">\n<string name=\"uscale\" value=\"2\"/>\n</texture>\n</bsdf>",
    ));
    assert!(at(&e, 4) && e.contains("'uscale' must be a <float>"), "{e}");
    // A version past 3.x is still refused.
    let e = load_err("<scene version=\"4.0.0\"/>");
    assert!(e.contains("unsupported scene version \"4.0.0\""), "{e}");
}

/// The rules touch only files older than 2.0: in a 3.x file a camelCase
/// name stays as written and is refused (Mitsuba 3.9.1: "unreferenced
/// property "toWorld""), and a plastic's `diffuseReflectance` in a 0.6
/// file is the plastic's `diffuse_reflectance` (rule 2 is for `diffuse`
/// only). An included 3.x file inside a 0.6 one keeps its own names.
#[test]
fn the_upgrade_is_per_file_and_per_plugin() {
    let e = load_err(
        "<scene version=\"3.0.0\">\n<shape type=\"sphere\">\n<transform name=\"toWorld\"><scale value=\"2\"/></transform>\n</shape>\n</scene>",
    );
    assert!(at(&e, 3) && e.contains("'toWorld'"), "{e}");
    let s = load_scene_str(
        &v06("<shape type=\"sphere\"><bsdf type=\"plastic\"><rgb name=\"diffuseReflectance\" value=\"0.2, 0.3, 0.4\"/></bsdf></shape>"),
        Path::new("."),
        &[],
    )
    .unwrap();
    assert_eq!(s.shapes.len(), 1);
    let dir = common::TempDir::new("loader9", "include");
    std::fs::write(
        dir.join("part.xml"),
        "<scene version=\"3.0.0\"><shape type=\"sphere\"><transform name=\"toWorld\"><scale value=\"2\"/></transform></shape></scene>",
    )
    .unwrap();
    let e = match load_scene_str(&v06("<include filename=\"part.xml\"/>"), &dir, &[]) {
        Ok(_) => panic!("an included 3.x file was upgraded"),
        Err(e) => e.to_string(),
    };
    assert!(
        e.contains("'toWorld'") && e.contains("included from"),
        "{e}"
    );
    std::fs::write(
        dir.join("part.xml"),
        "<scene version=\"0.5.0\"><shape type=\"sphere\"><transform name=\"toWorld\"><scale value=\"2\"/></transform></shape></scene>",
    )
    .unwrap();
    let s = load_scene_str(
        "<scene version=\"3.0.0\"><include filename=\"part.xml\"/></scene>",
        &dir,
        &[],
    )
    .unwrap();
    assert_eq!(s.shapes.len(), 1);
}

/// Ids starting with '_' (3ds Max exports such as Bitterli's pool's
/// `_02-Default`) load, as Mitsuba 3.9.1 loads them.
#[test]
fn an_id_may_start_with_an_underscore() {
    let s = load_scene_str(
        "<scene version=\"3.0.0\"><bsdf type=\"diffuse\" id=\"_02-Default\"/><shape type=\"sphere\"><ref id=\"_02-Default\"/></shape></scene>",
        Path::new("."),
        &[],
    )
    .unwrap();
    assert_eq!(s.shapes.len(), 1);
}

/// `samplingWeight` (`sampling_weight`, Mitsuba 3's `Emitter` parameter;
/// NPPM's 0.6 box, Bitterli's veach-lamp copies) is taken on area and
/// top-level emitters: a positive weight changes only Mitsuba's choice of
/// emitter for light sampling (the noise), so the image is the one without
/// it, bit for bit here; 0 and negative weights are refused at their line.
#[test]
fn an_emitter_sampling_weight_is_taken() {
    let body = |w: &str| {
        v06(&format!(
            "<sensor type=\"perspective\"><transform name=\"toWorld\"><lookat origin=\"0,0,3\" target=\"0,0,0\" up=\"0,1,0\"/></transform>\n<film type=\"hdrfilm\"><integer name=\"width\" value=\"8\"/><integer name=\"height\" value=\"8\"/></film></sensor>\n<shape type=\"rectangle\"><bsdf type=\"diffuse\"/></shape>\n<shape type=\"sphere\"><point name=\"center\" x=\"0\" y=\"1\" z=\"1\"/><float name=\"radius\" value=\"0.2\"/>\n<emitter type=\"area\"><rgb name=\"radiance\" value=\"4, 4, 4\"/>{w}</emitter></shape>\n<emitter type=\"point\"><point name=\"position\" x=\"0\" y=\"-1\" z=\"1\"/>{w}</emitter>"
        ))
    };
    let plain = common::load_xml(&body(""), Path::new("."));
    let weighted = common::load_xml(
        &body("<float name=\"samplingWeight\" value=\"2.5\"/>"),
        Path::new("."),
    );
    let backend = common::backends()[0];
    let (a, _) = common::render_image(&plain, backend, 8, 1);
    let (b, _) = common::render_image(&weighted, backend, 8, 1);
    assert_eq!(a.pixels, b.pixels);
    assert!(common::image_mean(&a)[0] > 0.0);
    for w in ["0", "-1"] {
        let e = load_err(&body(&format!(
            "\n<float name=\"samplingWeight\" value=\"{w}\"/>"
        )));
        assert!(
            at(&e, 7) && e.contains("'sampling_weight'") && e.contains("positive"),
            "{e}"
        );
    }
}
