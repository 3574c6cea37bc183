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
//! - PFM images (the `textures/envmap.pfm` of Bitterli's car and others), as
//!   environment maps and bitmap textures: read as Mitsuba 3.9.1's
//!   `Bitmap::read_pfm` reads them (`tests/reference/pfm/`, exact).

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

/// Mitsuba 3.9.1's PFM (written by its `Bitmap`, little-endian, scale -1)
/// reads to exactly the pixels Mitsuba reads from it (its read-back, saved
/// as f32 OpenEXR by `tests/reference/pfm/make_reference.py`), row 0 at the
/// top. Exact: both are the same f32 values.
#[test]
fn a_pfm_reads_as_mitsuba_reads_it() {
    let dir = Path::new("tests/reference/pfm");
    let pfm = caustica::film::read_image(&dir.join("ramp.pfm")).unwrap();
    let exr = caustica::film::read_image(&dir.join("ramp-as-mitsuba-reads-it.exr")).unwrap();
    assert_eq!((pfm.width, pfm.height), (6, 4));
    assert_eq!(pfm.pixels, exr.pixels);
    assert_eq!(pfm.get(0, 3), [0.0625, 1.25, 33.0]);
}

/// The other PFM forms Mitsuba's reader takes, written here byte by byte: a
/// big-endian file (positive scale) whose scale 2 multiplies every value,
/// and a one-channel `Pf` file (grey, copied to R, G and B); bottom row
/// first in the file. Truncated data and a bad header are errors that say
/// what is wrong.
#[test]
fn pfm_byte_orders_scales_and_grey() {
    let dir = common::TempDir::new("loader7", "pfm");
    // 2 x 2 RGB, big-endian, scale 2: file rows bottom-up.
    let mut be = b"PF\n2 2\n2.0\n".to_vec();
    for v in [
        1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0,
    ] {
        be.extend_from_slice(&v.to_be_bytes());
    }
    std::fs::write(dir.join("be.pfm"), &be).unwrap();
    let img = caustica::film::read_image(&dir.join("be.pfm")).unwrap();
    // Bottom row (y = 1) is the file's first: (1,2,3) (4,5,6), doubled.
    assert_eq!(img.get(0, 1), [2.0, 4.0, 6.0]);
    assert_eq!(img.get(1, 1), [8.0, 10.0, 12.0]);
    assert_eq!(img.get(0, 0), [14.0, 16.0, 18.0]);
    // 3 x 1 grey, little-endian.
    let mut grey = b"Pf\n3 1\n-1.0\n".to_vec();
    for v in [0.25f32, 0.5, 0.75] {
        grey.extend_from_slice(&v.to_le_bytes());
    }
    std::fs::write(dir.join("grey.pfm"), &grey).unwrap();
    let img = caustica::film::read_image(&dir.join("grey.pfm")).unwrap();
    assert_eq!(img.pixels, vec![[0.25; 3], [0.5; 3], [0.75; 3]]);
    // Truncated: 3 floats of 12.
    std::fs::write(dir.join("short.pfm"), &be[..be.len() - 36]).unwrap();
    let e = caustica::film::read_image(&dir.join("short.pfm")).unwrap_err();
    assert!(e.contains("short.pfm") && e.contains("truncated"), "{e}");
    std::fs::write(dir.join("bad.pfm"), b"PF\n2 x\n-1\n").unwrap();
    let e = caustica::film::read_image(&dir.join("bad.pfm")).unwrap_err();
    assert!(e.contains("bad size 'x'"), "{e}");
}

/// An environment map and a bitmap texture given as `.pfm` render the same
/// image as the same pixels given as OpenEXR (`cmp`-exact: the same f32
/// values reach the same code). The envmap path is the one the car's
/// `<emitter type="envmap"><string name="filename" value="textures/envmap.pfm"/>`
/// takes; before this branch it was refused.
#[test]
fn pfm_envmap_and_texture_render_as_their_exr() {
    let dir = Path::new("tests/reference/pfm");
    let xml = |ext: &str| {
        scene(&format!(
            r#"{CAMERA}
        <shape type="sphere"><float name="radius" value="0.8"/>
            <bsdf type="diffuse"><texture type="bitmap" name="reflectance">
                <string name="filename" value="{0}"/><boolean name="raw" value="true"/>
            </texture></bsdf></shape>
        <emitter type="envmap"><string name="filename" value="{0}"/></emitter>"#,
            if ext == "pfm" {
                "ramp.pfm"
            } else {
                "ramp-as-mitsuba-reads-it.exr"
            }
        ))
    };
    let a = common::load_xml(&xml("pfm"), dir);
    let b = common::load_xml(&xml("exr"), dir);
    let backend = common::backends()[0];
    let (ia, _) = common::render_image(&a, backend, 8, 3);
    let (ib, _) = common::render_image(&b, backend, 8, 3);
    assert_eq!(ia.pixels, ib.pixels);
    assert!(common::image_mean(&ia)[2] > 0.0);
}

/// A header field longer than 32 characters (a scale written with many
/// digits, `-1.000…0`) is read whole, as Mitsuba 3's `read_token` reads it
/// (up to the next whitespace byte): the reader once cut a field at 32
/// bytes and took the rest as pixel data, a few bytes off, so every value
/// was garbage and no error said so. Exact: the same f32 values as the
/// short header's.
#[test]
fn a_long_pfm_header_field_is_read_whole() {
    let dir = common::TempDir::new("loader7", "pfm-long");
    let values = [0.25f32, 0.5, 0.75, 1.0, 2.0, 4.0];
    let file = |scale: &str| {
        let mut b = format!("PF\n2 1\n{scale}\n").into_bytes();
        for v in values {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b
    };
    std::fs::write(dir.join("short.pfm"), file("-1.0")).unwrap();
    let long = format!("-1.{}", "0".repeat(40));
    std::fs::write(dir.join("long.pfm"), file(&long)).unwrap();
    let want = caustica::film::read_image(&dir.join("short.pfm")).unwrap();
    assert_eq!(want.pixels, vec![[0.25, 0.5, 0.75], [1.0, 2.0, 4.0]]);
    let got = caustica::film::read_image(&dir.join("long.pfm"));
    assert_eq!(got.map(|i| i.pixels), Ok(want.pixels));
    // A field that is not a number still names itself, shortened.
    std::fs::write(dir.join("bad.pfm"), file(&"x".repeat(100))).unwrap();
    let e = caustica::film::read_image(&dir.join("bad.pfm")).unwrap_err();
    assert!(e.contains("bad scale 'xxxx") && e.len() < 200, "{e}");
}
