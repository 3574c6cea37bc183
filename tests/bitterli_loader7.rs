//! What users' copies of Bitterli's rendering resources (Mitsuba 3 form)
//! needed (branch `loader7`), each on a small scene of this project's own
//! (Bitterli's files are not committed):
//!
//! - A mesh whose triangles all have zero area (the staircase's
//!   `models/Mesh432.obj`: 2 triangles of repeated vertices) loads as
//!   nothing, as Mitsuba 3.9.1 loads it and never hits it; with an area
//!   emitter it is refused, as Mitsuba refuses it ("no probability mass").
//! - A `spot` wider than a hemisphere (`cutoff_angle` up to 180 degrees; a
//!   user's classroom has 135 / 180): against Mitsuba 3.9.1 by 8x8 tile
//!   (`tests/reference/wide_spot/`, 4096-spp reference).

mod common;

use std::path::Path;

use caustica::scene::load_scene_str;

fn scene(body: &str) -> String {
    format!("<scene version=\"3.0.0\">\n{body}\n</scene>")
}

fn load_err(xml: &str, dir: &Path) -> String {
    match load_scene_str(xml, dir, &[]) {
        Ok(_) => panic!("loaded, expected an error:\n{xml}"),
        Err(e) => e.to_string(),
    }
}

const CAMERA: &str = r#"<sensor type="perspective">
    <float name="fov" value="60"/>
    <transform name="to_world"><lookat origin="0, 0, 3" target="0, 0, 0" up="0, 1, 0"/></transform>
    <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/>
        <rfilter type="box"/></film>
</sensor>"#;

/// Two triangles, each with a repeated vertex (as the staircase's mesh has).
const ZERO_AREA_OBJ: &str = "v 0 0 0\nv 0 1 0\nv 0 1 0\nv 0 0.5 0\nf 1 2 3\nf 2 3 4\n";

/// A zero-area mesh adds nothing: under a constant environment of radiance
/// 0.25 every camera ray misses and returns exactly 0.25 (Mitsuba 3.9.1
/// renders the same scene, radiance 1, as exactly 1.0 in every pixel), the
/// shape is not in the scene, and in a shapegroup it is skipped too.
/// Exact: no estimator is involved once nothing is hit.
#[test]
fn a_zero_area_mesh_loads_as_nothing() {
    let dir = common::TempDir::new("loader7", "zero-area");
    std::fs::write(dir.join("flat.obj"), ZERO_AREA_OBJ).unwrap();
    let xml = scene(&format!(
        r#"{CAMERA}
        <shape type="obj" id="Flat"><string name="filename" value="flat.obj"/></shape>
        <shape type="obj"><string name="filename" value="flat.obj"/>
            <boolean name="face_normals" value="true"/></shape>
        <emitter type="constant"><rgb name="radiance" value="0.25"/></emitter>"#
    ));
    let sc = common::load_xml(&xml, &dir.0);
    assert!(sc.shapes.is_empty(), "{} shapes", sc.shapes.len());
    for backend in common::backends() {
        let (img, _) = common::render_image(&sc, backend, 4, 1);
        for p in &img.pixels {
            assert_eq!(*p, [0.25f32; 3], "{backend:?}");
        }
    }
    // In a shapegroup beside a real shape: the instance holds only that one.
    let grouped = scene(&format!(
        r#"{CAMERA}
        <shape type="shapegroup" id="G">
            <shape type="obj"><string name="filename" value="flat.obj"/></shape>
            <shape type="sphere"><float name="radius" value="0.5"/></shape>
        </shape>
        <shape type="instance"><ref id="G"/></shape>
        <emitter type="constant"/>"#
    ));
    let sc = common::load_xml(&grouped, &dir.0);
    assert_eq!(sc.shapes.len(), 1);
}

/// With an area emitter a zero-area mesh has nothing to sample: refused,
/// naming the mesh file and the shape's line, as before (Mitsuba refuses it
/// too: "DiscreteDistribution: no probability mass found").
#[test]
fn an_emitting_zero_area_mesh_is_refused_by_name() {
    let dir = common::TempDir::new("loader7", "zero-area-emitter");
    std::fs::write(dir.join("flat.obj"), ZERO_AREA_OBJ).unwrap();
    let xml = scene(&format!(
        r#"{CAMERA}
<shape type="obj" id="Lamp"><string name="filename" value="flat.obj"/><emitter type="area"/></shape>"#
    ));
    let e = load_err(&xml, &dir.0);
    assert!(e.contains("flat.obj"), "{e}");
    assert!(e.contains("no triangle with non-zero area"), "{e}");
    assert!(e.contains("shape 'Lamp' at line 8"), "{e}");
}

/// A spot of `cutoff_angle` 150 and `beam_width` 100 degrees pointing up
/// over a floor (lit only beyond 90 degrees from the axis) and before a
/// wall, against Mitsuba 3.9.1 (4096 spp, `make_reference.py`) by 8x8 tile
/// at `common::assert_tiles_match`'s tolerance (5 standard errors from two
/// 256-spp seeds + 1% of the value). Before this branch caustica refused
/// any cutoff over 90 degrees.
#[test]
fn a_spot_wider_than_a_hemisphere_matches_mitsuba() {
    let dir = Path::new("tests/reference/wide_spot");
    let reference = caustica::film::read_image(&dir.join("wide-spot-mitsuba-48.exr")).unwrap();
    for backend in common::backends() {
        let render = |seed| {
            let sc = caustica::scene::load_scene(&dir.join("scene.xml"), &[]).unwrap();
            common::render_image(&sc, backend, 256, seed).0
        };
        let (a, b) = (render(1), render(2));
        let worst =
            common::assert_tiles_match(&format!("wide spot {backend:?}"), &a, &b, &reference);
        eprintln!("wide spot {backend:?}: worst tile error / tolerance: {worst}");
    }
}

/// What a spot still refuses names its line: a cutoff over 180 degrees, a
/// beam wider than the cutoff, and a texture on a cone wider than a
/// hemisphere (projected through tan(cutoff_angle)).
#[test]
fn what_a_spot_refuses_names_its_line() {
    let dir = Path::new(".");
    let spot = |params: &str| {
        scene(&format!(
            "{CAMERA}\n<emitter type=\"spot\">\n{params}\n</emitter>"
        ))
    };
    let e = load_err(&spot(r#"<float name="cutoff_angle" value="190"/>"#), dir);
    assert!(e.contains(":8:") && e.contains("<= 180 degrees"), "{e}");
    let e = load_err(
        &spot(r#"<float name="cutoff_angle" value="120"/><float name="beam_width" value="130"/>"#),
        dir,
    );
    assert!(e.contains(":8:") && e.contains("beam_width=130"), "{e}");
    let e = load_err(
        &spot(
            r#"<float name="cutoff_angle" value="120"/>
<texture type="checkerboard" name="texture"/>"#,
        ),
        dir,
    );
    assert!(e.contains(":8:") && e.contains("<= 90 degrees"), "{e}");
}
