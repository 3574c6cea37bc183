//! What Mitsuba 3 loads outside a scene's root element, and what it
//! refuses: each case below was run through Mitsuba 3.9.1
//! (`mi.set_variant('scalar_rgb'); mi.load_file(...)`, 2026-12-25) and its
//! verdict is quoted beside it. A file Mitsuba loads loads here, to the same
//! scene as without the extra bytes; a file it refuses is refused here too,
//! with the line and column of the fault (Mitsuba's, from pugixml, quoted;
//! ours are roxmltree's, at the same token) and what was expected.
//! The reader: `src/scene/xml/parse/prolog.rs`.

use std::path::Path;

mod common;
use common::{assert_says, TempDir};

use caustica::scene::{load_scene, load_scene_str, IntegratorSpec, Scene, SceneError};

const ROOT: &str = "<scene version=\"3.0.0\">\n<integrator type=\"path\"/>\n</scene>";
const DECL: &str = "<?xml version=\"1.0\"?>";

fn load(text: &str) -> Result<Scene, SceneError> {
    load_scene_str(text, Path::new("."), &[])
}

fn integrator(s: &Scene) -> IntegratorSpec {
    s.integrator.clone()
}

/// Files Mitsuba 3.9.1 loads ("LOADS" for every one of them).
#[test]
fn what_mitsuba_skips_outside_the_root_loads() {
    let plain = integrator(&load(ROOT).unwrap());
    let cases = [
        ("text between the declaration and the root", format!("{DECL}\nstray\n{ROOT}\n")),
        ("text between two comments", format!("<!-- a -->\nstray\n<!-- b -->\n{ROOT}\n")),
        ("CDATA before the root", format!("<![CDATA[x<y]]>\n{ROOT}\n")),
        ("CDATA after the root", format!("{ROOT}\n<![CDATA[x<y]]>\n")),
        ("a declaration after a comment", format!("<!-- a -->\n{DECL}\n{ROOT}\n")),
        ("a second declaration", format!("{DECL}\n{DECL}\n{ROOT}\n")),
        ("a declaration after the root", format!("{ROOT}\n{DECL}\n")),
        ("a declaration inside the root", format!("<scene version=\"3.0.0\">\n{DECL}\n<integrator type=\"path\"/>\n</scene>\n")),
        ("a declaration in capitals", format!("<?XML version=\"1.0\"?>\n{ROOT}\n")),
        ("a declaration without version", format!("<?xml foo=\"bar\"?>\n{ROOT}\n")),
        ("trailing text holding '>'", format!("{ROOT}\na > b\n")),
        ("text holding '&' before the root", format!("a & b\n{ROOT}\n")),
        ("a BOM then stray bytes", format!("\u{feff}512{DECL}\n{ROOT}\n")),
        ("'<' inside a comment", format!("<!-- a < b <scene> -->\n{ROOT}\n")),
        ("'--' inside a comment", format!("<!-- a -- b -->\n{ROOT}\n")),
        ("'--' inside a comment inside the root", "<scene version=\"3.0.0\">\n<!-- a -- b -->\n<integrator type=\"path\"/>\n</scene>".to_string()),
        ("a comment ending '--->'", format!("<!-- a --->\n{ROOT}\n")),
        ("a DOCTYPE", format!("{DECL}\n<!DOCTYPE scene>\n{ROOT}\n")),
        (
            "a DOCTYPE with an internal subset holding '>'",
            format!("{DECL}\n<!DOCTYPE scene [\n<!ENTITY e \"x>y\">\n<!-- c > -->\n<![IGNORE[ > ]]>\n]>\n{ROOT}\n"),
        ),
        ("a DOCTYPE after the root", format!("{ROOT}\n<!DOCTYPE scene>\n")),
        ("a processing instruction holding '>'", format!("{DECL}\n<?foo bar > baz?>\n{ROOT}\n")),
        ("a processing instruction after the root", format!("{ROOT}\n<?foo bar?>\n")),
    ];
    for (what, text) in cases {
        match load(&text) {
            Ok(s) => assert_eq!(integrator(&s), plain, "{what}: {text:?}"),
            Err(e) => panic!("{what}: Mitsuba loads {text:?}; we said {e}"),
        }
    }
}

/// A case refused: its name, the text, where (line, column), what the
/// message says.
type Refused = (&'static str, String, (u32, u32), &'static [&'static str]);

/// Files Mitsuba 3.9.1 refuses (its message quoted), refused here at the
/// same token with what was expected.
#[test]
fn what_mitsuba_refuses_outside_the_root_is_refused_in_place() {
    let cases: [Refused; 11] = [
        // "No document element found (line 3, col 1)"
        (
            "only whitespace",
            " \n\t\n".into(),
            (3, 1),
            &["no element", "<scene"],
        ),
        // "No document element found (line 1, col 1)"
        (
            "an empty file",
            String::new(),
            (1, 1),
            &["no element", "<scene"],
        ),
        // "No document element found (line 2, col 1)"
        (
            "only a comment",
            "<!-- nothing -->\n".into(),
            (2, 1),
            &["no element", "comments"],
        ),
        // "No document element found (line 2, col 1)"
        (
            "only a declaration",
            format!("{DECL}\n"),
            (2, 1),
            &["no element", "declarations"],
        ),
        // "Could not determine tag type (line 4, col 4)"
        (
            "trailing text holding '<'",
            format!("{ROOT}\na < b\n"),
            (4, 3),
            &["malformed XML"],
        ),
        // "Could not determine tag type (line 1, col 2)"
        (
            "a '<' then a space",
            format!("< \n{ROOT}\n"),
            (1, 2),
            &["malformed XML"],
        ),
        // "Could not determine tag type (line 4, col 1)"
        (
            "a file ending in '<'",
            format!("{ROOT}\n<"),
            (4, 1),
            &["malformed XML"],
        ),
        // "Start-end tags mismatch (line 4, col 3)"
        (
            "an end tag after the root",
            format!("{ROOT}\n</scene>\n"),
            (4, 1),
            &["malformed XML"],
        ),
        // "Error parsing document declaration/processing instruction (line 1, col 3)"
        (
            "'<?' without a target",
            format!("<? xml ?>\n{ROOT}\n"),
            (1, 3),
            &["malformed XML"],
        ),
        // "Error parsing comment (line 4, col 7)"
        (
            "an unterminated comment",
            format!("{ROOT}\n<!-- x\n"),
            (5, 1),
            &["-->"],
        ),
        // "Error parsing comment (line 4, col 9)"
        (
            "a comment ending '--' at the end",
            format!("{ROOT}\n<!-- x --"),
            (4, 10),
            &["-->"],
        ),
    ];
    for (what, text, (line, col), words) in cases {
        let e = match load(&text) {
            Ok(_) => panic!("{what}: Mitsuba refuses {text:?}; we loaded it"),
            Err(e) => e,
        };
        assert_eq!((e.line, e.column), (Some(line), Some(col)), "{what}: {e}");
        assert_says(&e.to_string(), words);
    }
}

/// Not like Mitsuba (which reads the first root and ignores the second): a
/// second element after the root stays refused, at its line.
#[test]
fn a_second_root_stays_refused_at_its_line() {
    let e = load(&format!("{ROOT}\n<scene version=\"3.0.0\"/>\n")).unwrap_err();
    assert_eq!(e.line, Some(4), "{e}");
}

/// An included file is read the same way: its prolog skipped, its lack of
/// an element refused with its own file and the including line.
#[test]
fn included_files_have_their_prologs_skipped() {
    let d = TempDir::new("xml-document-level", "include");
    let write = |name: &str, text: &str| std::fs::write(d.join(name), text).unwrap();
    write(
        "part.xml",
        "512<?xml version=\"1.0\"?>\n<!DOCTYPE scene>\n<scene version=\"3.0.0\">\n<integrator type=\"path\"/>\n</scene>\nxyz > 1\n",
    );
    write("empty.xml", "<!-- nothing -->\n\n");
    let main =
        |inc: &str| format!("<scene version=\"3.0.0\">\n<include filename=\"{inc}\"/>\n</scene>\n");
    write("a.xml", &main("part.xml"));
    write("b.xml", &main("empty.xml"));
    let s = load_scene(&d.join("a.xml"), &[]).unwrap();
    assert_eq!(integrator(&s), integrator(&load(ROOT).unwrap()));
    let e = load_scene(&d.join("b.xml"), &[]).unwrap_err();
    assert_eq!((e.line, e.column), (Some(3), Some(1)), "{e}");
    assert_says(
        &e.to_string(),
        &["empty.xml", "no element", "included from", "b.xml:2"],
    );
}
