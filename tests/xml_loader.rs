//! The XML reader's file handling: `<include>`, `<path>`, positions in
//! included files, long values in messages, and integrator parameter errors
//! pointing into the scene file.

use std::path::{Path, PathBuf};

use caustica::scene::{load_scene, Scene, SceneError};

mod common;

/// A fresh folder under the system's temporary folder.
fn temp_dir(name: &str) -> common::TempDir {
    common::TempDir::new("xml", name)
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    if let Some(parent) = p.parent() {
        std::fs::create_dir_all(parent).unwrap();
    }
    std::fs::write(&p, text).unwrap();
    p
}

fn load(p: &Path) -> Result<Scene, SceneError> {
    load_scene(p, &[])
}

const SPHERE: &str = r#"<shape type="sphere"><float name="radius" value="2"/></shape>"#;

#[test]
fn include_reads_the_other_file_relative_to_the_including_one() {
    let d = temp_dir("include");
    write(
        &d,
        "parts/shapes.xml",
        &format!("<scene version=\"3.0.0\">{SPHERE}{SPHERE}</scene>"),
    );
    // A file whose root is not a <scene> is one object.
    write(&d, "parts/more/one.xml", r#"<shape type="cube"/>"#);
    write(
        &d,
        "parts/nested.xml",
        r#"<scene version="3.0.0"><include filename="more/one.xml"/></scene>"#,
    );
    let main = write(
        &d,
        "main.xml",
        r#"<scene version="3.0.0">
<include filename="parts/shapes.xml"/>
<include filename="parts/nested.xml"/>
</scene>"#,
    );
    let s = load(&main).unwrap();
    assert_eq!(s.shapes.len(), 3);
}

#[test]
fn errors_inside_an_included_file_name_it_and_its_line() {
    let d = temp_dir("include-err");
    write(
        &d,
        "inc.xml",
        "<scene version=\"3.0.0\">\n\n<shape type=\"sphere\"><float name=\"radius\" value=\"x\"/></shape></scene>",
    );
    let main = write(
        &d,
        "main.xml",
        "<scene version=\"3.0.0\">\n<include filename=\"inc.xml\"/></scene>",
    );
    let e = load(&main).unwrap_err();
    assert_eq!(e.file.as_deref(), Some(d.join("inc.xml").as_path()));
    assert_eq!(e.line, Some(3));
    assert!(e.message.contains("main.xml:2:1"), "{e}");
    // An error found while building (an unknown parameter) too.
    write(
        &d,
        "inc.xml",
        "<scene version=\"3.0.0\">\n<shape type=\"sphere\">\n<float name=\"radiuz\" value=\"1\"/></shape></scene>",
    );
    let e = load(&main).unwrap_err();
    assert_eq!(e.file.as_deref(), Some(d.join("inc.xml").as_path()));
    assert_eq!(e.line, Some(3), "{e}");
    assert!(
        e.message.contains("radiuz") && e.message.contains("included from"),
        "{e}"
    );
}

#[test]
fn include_cycles_and_depth_bombs_are_errors() {
    let d = temp_dir("include-cycle");
    write(
        &d,
        "a.xml",
        "<scene version=\"3.0.0\">\n<include filename=\"b.xml\"/></scene>",
    );
    write(
        &d,
        "b.xml",
        "<scene version=\"3.0.0\">\n\n<include filename=\"a.xml\"/></scene>",
    );
    let e = load(&d.join("a.xml")).unwrap_err();
    assert!(e.message.contains("cycle"), "{e}");
    assert_eq!(e.file.as_deref(), Some(d.join("b.xml").as_path()));
    assert_eq!(e.line, Some(3));
    // A chain of 40 distinct files.
    for i in 0..40 {
        write(
            &d,
            &format!("c{i}.xml"),
            &format!(
                "<scene version=\"3.0.0\"><include filename=\"c{}.xml\"/></scene>",
                i + 1
            ),
        );
    }
    write(&d, "c40.xml", "<scene version=\"3.0.0\"/>");
    let e = load(&d.join("c0.xml")).unwrap_err();
    assert!(e.message.contains("nested more than 15 deep"), "{e}");
    // Breadth: every file includes the next one 10 times.
    for i in 0..6 {
        let inc = format!("<include filename=\"w{}.xml\"/>", i + 1).repeat(10);
        write(
            &d,
            &format!("w{i}.xml"),
            &format!("<scene version=\"3.0.0\">{inc}</scene>"),
        );
    }
    write(&d, "w6.xml", "<scene version=\"3.0.0\"/>");
    let e = load(&d.join("w0.xml")).unwrap_err();
    assert!(e.message.contains("more than 1000 files"), "{e}");
    // A missing file.
    let m = write(
        &d,
        "m.xml",
        "<scene version=\"3.0.0\"><include filename=\"nope.xml\"/></scene>",
    );
    let e = load(&m).unwrap_err();
    assert!(e.message.contains("\"nope.xml\" not found"), "{e}");
}

#[test]
fn path_folders_are_searched_last_declared_first_then_the_scene_folder() {
    let d = temp_dir("path");
    let tri = |x: f32| format!("v {x} 0 0\nv {x} 1 0\nv {x} 0 1\nf 1 2 3\n");
    write(&d, "meshes/a/m.obj", &tri(1.0));
    write(&d, "meshes/b/m.obj", &tri(2.0));
    write(&d, "m.obj", &tri(3.0));
    write(&d, "meshes/b/only_b.obj", &tri(4.0));
    let x_of = |s: &Scene| s.bounds().min.x;
    let scene = |paths: &str, file: &str| {
        format!(
            "<scene version=\"3.0.0\">{paths}<shape type=\"obj\"><string name=\"filename\" value=\"{file}\"/></shape></scene>"
        )
    };
    let p = write(&d, "s1.xml", &scene("", "m.obj"));
    assert_eq!(x_of(&load(&p).unwrap()), 3.0);
    let p = write(
        &d,
        "s2.xml",
        &scene(
            "<path value=\"meshes/a\"/><path value=\"meshes/b\"/>",
            "m.obj",
        ),
    );
    assert_eq!(x_of(&load(&p).unwrap()), 2.0);
    let p = write(
        &d,
        "s3.xml",
        &scene(
            "<path value=\"meshes/b\"/><path value=\"meshes/a\"/>",
            "m.obj",
        ),
    );
    assert_eq!(x_of(&load(&p).unwrap()), 1.0);
    let p = write(
        &d,
        "s4.xml",
        &scene(
            "<path value=\"meshes/a\"/><path value=\"meshes/b\"/>",
            "only_b.obj",
        ),
    );
    assert_eq!(x_of(&load(&p).unwrap()), 4.0);
    // A folder that does not exist, and a <path> below the top level.
    let p = write(&d, "s5.xml", &scene("<path value=\"nowhere\"/>", "m.obj"));
    let e = load(&p).unwrap_err();
    assert!(e.message.contains("folder \"nowhere\" not found"), "{e}");
    let p = write(
        &d,
        "s6.xml",
        "<scene version=\"3.0.0\"><shape type=\"sphere\"><path value=\"meshes\"/></shape></scene>",
    );
    let e = load(&p).unwrap_err();
    assert!(e.message.contains("top level"), "{e}");
}

#[test]
fn long_values_are_cut_in_messages() {
    let d = temp_dir("long");
    let long = "9".repeat(1 << 20) + "x";
    let p = write(
        &d,
        "s.xml",
        &format!("<scene version=\"3.0.0\"><shape type=\"sphere\"><float name=\"radius\" value=\"{long}\"/></shape></scene>"),
    );
    let e = load(&p).unwrap_err();
    assert!(e.message.len() < 400, "{} bytes", e.message.len());
    assert!(e.message.contains("bytes in all"), "{e}");
    let p = write(
        &d,
        "t.xml",
        &format!("<scene version=\"3.0.0\"><shape type=\"{long}\"/></scene>"),
    );
    let e = load(&p).unwrap_err();
    assert!(e.message.len() < 400, "{} bytes", e.message.len());
}

#[test]
fn integrator_parameter_errors_name_file_and_line() {
    let d = temp_dir("integrator");
    let p = write(
        &d,
        "s.xml",
        "<scene version=\"3.0.0\">\n<integrator type=\"path\">\n\n  <string name=\"max_depth\" value=\"deep\"/>\n</integrator></scene>",
    );
    let s = load(&p).unwrap();
    let e = caustica::integrators::create(&s.integrator)
        .err()
        .expect("a bad max_depth");
    let want = format!("{}:4:3", p.display());
    assert!(e.starts_with(&want), "{e}");
    assert!(e.contains("max_depth"), "{e}");
    // A value set from the command line has no place in the file.
    let mut s = s;
    s.integrator.props.set(
        "max_depth".into(),
        caustica::scene::Value::String("x".into()),
    );
    let e = caustica::integrators::create(&s.integrator).err().unwrap();
    assert!(!e.contains(":4:3"), "{e}");
}

/// Positions found by the parser's cursor equal a scan from the start, for
/// every object (a shape's default name holds its line).
#[test]
fn shape_names_carry_their_lines() {
    let d = temp_dir("lines");
    let mut body = String::new();
    for i in 0..50 {
        body += &"\n".repeat(i % 3);
        body += "<shape type=\"sphere\"/>";
    }
    let text = format!("<scene version=\"3.0.0\">{body}</scene>");
    let p = write(&d, "s.xml", &text);
    let s = load(&p).unwrap();
    let mut line = 1;
    let mut lines = Vec::new();
    for (i, l) in text.lines().enumerate() {
        for _ in l.matches("<shape").take(1) {
            line = i + 1;
        }
        for _ in 1..l.matches("<shape").count() {
            lines.push(line);
        }
        if l.contains("<shape") {
            lines.push(line);
        }
    }
    let names: Vec<String> = s.shapes.iter().map(|s| s.name.clone()).collect();
    let want: Vec<String> = lines.iter().map(|l| format!("sphere@{l}")).collect();
    assert_eq!(names, want);
}
