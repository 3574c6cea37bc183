//! The second read of the fifteenth session's changes: a `merge` inside a
//! `shapegroup`, outputs naming the scene file, the prefetch's errors in
//! document order, and the `depth` integrator under an orthographic camera
//! with a crop window.

mod common;

use std::path::Path;
use std::process::Command;

use caustica::scene::{load_scene_str, Geometry};
use common::*;

/// A `merge` inside a `shapegroup` (Mitsuba 3 expands the merge into the
/// group: Mitsuba 3.9.1 scalar_rgb loads this scene as one instance whose
/// bounds are x 99..103, both spheres moved by the instance) gives the group
/// both spheres. Before, the group kept only the last shape `build_shape`
/// pushed: the first sphere stayed a top-level shape at x = 0 and the
/// instance held one sphere. Exact: counts and bounds of the shapes.
#[test]
fn a_merge_inside_a_shapegroup_is_instanced_whole() {
    let xml = r#"<scene version="3.0.0">
        <shape type="shapegroup" id="g">
            <shape type="merge">
                <shape type="sphere"><point name="center" x="0" y="0" z="5"/></shape>
                <shape type="merge">
                    <shape type="sphere"><point name="center" x="2" y="0" z="5"/></shape>
                </shape>
            </shape>
        </shape>
        <shape type="instance"><ref id="g"/><transform name="to_world"><translate x="100"/></transform></shape>
        </scene>"#;
    let s = load_xml(xml, Path::new("."));
    assert_eq!(
        s.shapes.len(),
        2,
        "{:?}",
        s.shapes.iter().map(|x| &x.name).collect::<Vec<_>>()
    );
    for sh in &s.shapes {
        assert!(
            matches!(sh.geometry, Geometry::Instance(_)),
            "{}: not instanced",
            sh.name
        );
        let b = sh.geometry.bounds();
        assert!(b.min.x >= 98.99 && b.max.x <= 103.01, "{}: {b:?}", sh.name);
    }
    // What a shapegroup refuses is refused inside its merge too, at the
    // offending child's line.
    for (inner, words) in [
        (
            r#"<shape type="linearcurve"><string name="filename" value="c.txt"/></shape>"#,
            "instanced curves",
        ),
        (
            r#"<shape type="instance"><ref id="h"/></shape>"#,
            "nested instancing",
        ),
    ] {
        let xml = format!(
            "<scene version=\"3.0.0\">\n<shape type=\"shapegroup\" id=\"h\"><shape type=\"sphere\"/></shape>\n<shape type=\"shapegroup\" id=\"g\"><shape type=\"merge\">\n{inner}</shape></shape>\n</scene>"
        );
        let e = load_scene_str(&xml, Path::new("."), &[]).unwrap_err();
        assert!(e.message.contains(words), "{e}");
        assert_eq!(e.line, Some(4), "{e}");
    }
}

/// `--report` or `--save-preprocess` naming the scene file (as given, as
/// `./name`, or the file behind a symlinked scene) is refused before any
/// work, and the scene survives. Before, `render s.xml --report s.xml`
/// exited 0 having replaced the scene with the JSON report.
#[test]
fn outputs_naming_the_scene_file_are_refused() {
    let d = TempDir::new("review15", "scene-output");
    let text = r#"<scene version="3.0.0"><integrator type="path"/>
        <sensor type="perspective"><film type="hdrfilm"><integer name="width" value="4"/><integer name="height" value="4"/></film></sensor>
        <emitter type="constant"/><shape type="sphere"><point name="center" x="0" y="0" z="4"/></shape></scene>"#;
    std::fs::write(d.join("s.xml"), text).unwrap();
    std::os::unix::fs::symlink("s.xml", d.join("link.xml")).unwrap();
    for (scene, flag, out) in [
        ("s.xml", "--report", "s.xml"),
        ("s.xml", "--report", "./s.xml"),
        ("./s.xml", "--save-preprocess", "s.xml"),
        ("link.xml", "--report", "s.xml"),
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_caustica"))
            .args(["render", scene, "-o", "out.exr", "--spp", "1", flag, out])
            .current_dir(&*d)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{scene} {flag} {out}: {err}");
        assert!(
            err.contains("names the scene file"),
            "{scene} {flag} {out}: {err}"
        );
        assert_eq!(std::fs::read_to_string(d.join("s.xml")).unwrap(), text);
        assert!(!d.join("out.exr").exists(), "rendered before refusing");
    }
    // A report beside the scene (or through a symlink of its own) is fine.
    let o = Command::new(env!("CARGO_BIN_EXE_caustica"))
        .args([
            "render", "link.xml", "-o", "out.exr", "--spp", "1", "--report", "r.json",
        ])
        .current_dir(&*d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(d.join("s.xml")).unwrap(), text);
}

/// Files prefetched in parallel still fail in document order: among eight
/// meshes and four images, the one missing file (a mesh or an image, at
/// each place) is the error, at its own line, whichever the decoder
/// threads reached first.
#[test]
fn a_missing_file_among_many_is_reported_at_its_line() {
    let d = TempDir::new("review15", "prefetch-order");
    std::fs::write(d.join("m.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    image::RgbImage::from_raw(1, 1, vec![10, 20, 30])
        .unwrap()
        .save(d.join("a.png"))
        .unwrap();
    for missing in [0usize, 5, 9, 11] {
        let mut lines = Vec::new();
        for k in 0..12 {
            let gone = if k == missing { "gone-" } else { "" };
            lines.push(if k < 8 {
                format!(r#"<shape type="obj"><string name="filename" value="{gone}m.obj"/><transform name="to_world"><translate x="{k}"/></transform></shape>"#)
            } else {
                format!(r#"<texture type="bitmap" id="t{k}"><string name="filename" value="{gone}a.png"/></texture>"#)
            });
        }
        let xml = format!("<scene version=\"3.0.0\">\n{}\n</scene>", lines.join("\n"));
        let path = d.join("s.xml");
        std::fs::write(&path, &xml).unwrap();
        let e = caustica::scene::xml::load_scene_with_textures(&path, &[]).unwrap_err();
        assert_eq!(e.line, Some(missing as u32 + 2), "{e}");
        assert!(e.message.contains("gone-"), "{e}");
    }
}

/// Mitsuba 3's `depth` under an orthographic sensor: every ray starts on
/// the near plane (z = 0.5) and meets the plane z = 4 after 3.5, with a
/// crop window too (Mitsuba 3.9.1 scalar_rgb renders this scene as 3.5 in
/// every pixel and channel). Tolerance: f32 rounding of `t` (a few ulps of
/// 3.5 at most; 1e-5 relative).
#[test]
fn depth_under_an_orthographic_crop_is_from_the_near_plane() {
    let s = load_xml(
        r#"<scene version="3.0.0"><integrator type="depth"/>
        <shape type="rectangle"><transform name="to_world"><scale value="20"/><translate z="4"/></transform></shape>
        <sensor type="orthographic"><float name="near_clip" value="0.5"/>
            <film type="hdrfilm"><integer name="width" value="4"/><integer name="height" value="4"/>
            <integer name="crop_width" value="2"/><integer name="crop_height" value="3"/><integer name="crop_offset_x" value="1"/>
            <rfilter type="box"/></film></sensor></scene>"#,
        Path::new("."),
    );
    for backend in backends() {
        let (img, _) = render_image(&s, backend, 4, 1);
        assert_eq!((img.width, img.height), (2, 3));
        for p in &img.pixels {
            for c in p {
                assert!((c - 3.5).abs() < 3.5e-5, "{backend:?}: {p:?}");
            }
        }
    }
}
