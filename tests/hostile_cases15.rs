//! Hand-made hostile inputs, end to end through the binary (session 15's
//! list): each case asserts the exit status, that the message names the
//! file and line (where the input is a file) and what was expected, that no
//! panic (`RUST_BACKTRACE=1` would print "panicked") and no signal ended the
//! process, and that it ends within `timeout 120`. Every run is under
//! `ulimit -v 4 GiB`: a reader that allocated what a header claims would die
//! on the allocation instead of refusing the file.
//!
//! Cases covered elsewhere are not repeated: 100k-deep nesting, `$param`
//! cycles and 2^40-element `.vol`/PFM headers (`hostile_structure.rs`),
//! huge EXR headers and unwritable outputs (`hostile_cli.rs`), zero films,
//! `ply` 2^31 vertices and `up` parallel to the view on the library API
//! (`bad_input.rs`).

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::{assert_says, files_in};

fn tmpdir(name: &str) -> common::TempDir {
    common::TempDir::new("hostile-cases15", name)
}

/// `caustica ARGS` under `ulimit -v` (and `limits`, e.g. `ulimit -f`) and
/// `timeout 120`, in the repository: exit status and stderr. A signal, a
/// timeout (124) or a panic fails the test.
fn run_with(limits: &str, args: &[&str]) -> (i32, String) {
    let mut line = format!("ulimit -v 4194304; {limits} exec timeout 120 \"$0\"");
    for i in 0..args.len() {
        line += &format!(" \"${{{}}}\"", i + 1);
    }
    let o = Command::new("sh")
        .arg("-c")
        .arg(line)
        .arg(env!("CARGO_BIN_EXE_caustica"))
        .args(args)
        .env("RUST_BACKTRACE", "1")
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    let code = o.status.code().unwrap_or(-1);
    assert!(code != 124, "timed out (a hang): {args:?}");
    assert!(
        (0..128).contains(&code),
        "ended by a signal ({code}): {args:?}: {err}"
    );
    assert!(!err.contains("panicked"), "a panic: {args:?}: {err}");
    (code, err)
}

fn run(args: &[&str]) -> (i32, String) {
    run_with("", args)
}

fn put(d: &Path, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
    let p = d.join(name);
    if let Some(dir) = p.parent() {
        std::fs::create_dir_all(dir).unwrap();
    }
    std::fs::write(&p, bytes).unwrap();
    p
}

/// An 8x8 scene: a sphere seen from z = 4 under a point light, with
/// `sensor` inside the sensor, `sampler` the sampler's body and `body`
/// after the light. Line 4 is the fov (where camera errors point), line 10
/// the first of `body`.
fn scene(sensor: &str, sampler: &str, body: &str) -> String {
    format!(
        r#"<scene version="3.0.0">
<integrator type="direct"/>
<sensor type="perspective">
<float name="fov" value="40"/>
<transform name="to_world"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform>{sensor}
<sampler type="independent">{sampler}</sampler>
<film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film>
</sensor>
<shape type="sphere"><bsdf type="diffuse"/></shape><emitter type="point"><point name="position" value="0, 0, 3"/></emitter>
{body}
</scene>
"#
    )
}

/// Render `text` (written as `name` in `d`) at 1 spp with `extra` flags to
/// `d/out.exr`: exit status and stderr.
fn render_text(d: &Path, name: &str, text: &str, extra: &[&str]) -> (i32, String) {
    let f = put(d, name, text);
    render_file(d, &f, extra)
}

fn render_file(d: &Path, f: &Path, extra: &[&str]) -> (i32, String) {
    let out = d.join("out.exr");
    let mut args = vec!["render", f.to_str().unwrap(), "-q", "--threads", "2"];
    if !extra.contains(&"--time") && !extra.contains(&"--spp") {
        args.extend(["--spp", "1"]);
    }
    args.extend(extra);
    args.extend(["-o", out.to_str().unwrap()]);
    run(&args)
}

/// `render_text` expecting exit status 1 and a message that starts with
/// `name:LINE:` and holds `words`.
fn refused(d: &Path, name: &str, text: &str, line: u32, words: &[&str]) {
    let (code, err) = render_text(d, name, text, &[]);
    assert_eq!(code, 1, "{name}: {err}");
    let at = format!("{name}:{line}:");
    assert_says(&err, &[&at]);
    assert_says(&err, words);
}

/// Film sizes of 0, 1e9 and 2^31 (and 2^32, a float, 20 digits): each
/// refused at the film's line with the rule, before a pixel is allocated.
#[test]
fn film_sizes_are_checked_before_allocating() {
    let d = tmpdir("film");
    let film = |w: &str, h: &str| {
        format!(
            "<scene version=\"3.0.0\">\n<sensor type=\"perspective\">\n<film type=\"hdrfilm\">\n<integer name=\"width\" value=\"{w}\"/>\n<integer name=\"height\" value=\"{h}\"/>\n</film>\n</sensor>\n<shape type=\"sphere\"/>\n</scene>\n"
        )
    };
    let cases: [(&str, &str, u32, &[&str]); 7] = [
        (
            "0",
            "8",
            4,
            &["film width must be a positive integer, got 0"],
        ),
        (
            "1000000000",
            "8",
            3,
            &["1000000000 x 8 = 8000000000 pixels", "2^28"],
        ),
        (
            "1000000000",
            "1000000000",
            3,
            &["= 1000000000000000000 pixels", "too large"],
        ),
        ("2147483648", "8", 3, &["2147483648 x 8", "too large"]),
        (
            "4294967296",
            "1",
            4,
            &["film width must be a positive integer, got 4294967296"],
        ),
        (
            "1e9",
            "8",
            4,
            &["could not parse integer value \"1e9\"", "width"],
        ),
        (
            "99999999999999999999",
            "8",
            4,
            &["could not parse integer value \"99999999999999999999\""],
        ),
    ];
    for (i, (w, h, line, words)) in cases.iter().enumerate() {
        refused(&d, &format!("f{i}.xml"), &film(w, h), *line, words);
    }
    assert!(!d.join("out.exr").exists());
}

/// `sample_count` 0, 2^32 and 20 digits refused at their line; 4e9 is in
/// range (the sampler's 32-bit count) and renders under `--time`; `--time`
/// 0, negative, NaN and infinite are refused, 1e30 is capped (no
/// `Duration` overflow) and `--spp 0` is refused by the flag's parser.
#[test]
fn sample_counts_and_time_limits() {
    let d = tmpdir("spp");
    let count = |v: &str| {
        scene(
            "",
            &format!("<integer name=\"sample_count\" value=\"{v}\"/>"),
            "",
        )
    };
    for (i, v) in ["0", "4294967296", "-1"].iter().enumerate() {
        refused(
            &d,
            &format!("s{i}.xml"),
            &count(v),
            6,
            &["sample_count must be an integer from 1 to 4294967295", v],
        );
    }
    refused(
        &d,
        "s9.xml",
        &count("99999999999999999999"),
        6,
        &["could not parse integer value", "sample_count"],
    );
    // 4e9 samples per pixel: a legal count; --time 0.2 stops it, with
    // nothing sized by the count.
    let f = put(&d, "s4e9.xml", count("4000000000"));
    let (code, err) = render_file(&d, &f, &["--time", "0.2"]);
    assert_eq!(code, 0, "{err}");
    let good = put(&d, "good.xml", scene("", "", ""));
    for t in ["0", "-1", "-0", "NaN", "inf"] {
        let (code, err) = render_file(&d, &good, &["--time", t]);
        assert_eq!(code, 1, "--time {t}: {err}");
        assert_says(&err, &["--time must be a positive number"]);
    }
    let t = std::time::Instant::now();
    let (code, err) = render_file(&d, &good, &["--time", "1e30", "--spp", "1"]);
    assert_eq!(code, 0, "--time 1e30: {err}");
    assert!(t.elapsed().as_secs() < 60, "--spp bounds it");
    let (code, err) = render_file(&d, &good, &["--spp", "0"]);
    assert_eq!(code, 2, "{err}");
    assert_says(&err, &["'0'", "--spp", "from 1 to 4294967295"]);
}

/// An include cycle (two files, and a file including itself) is named with
/// the chain; a chain of 1000 includes stops at the depth limit with the
/// line of the include that went one too deep.
#[test]
fn include_cycles_and_1000_deep_includes() {
    let d = tmpdir("include");
    put(
        &d,
        "a.xml",
        "<scene version=\"3.0.0\">\n<include filename=\"b.xml\"/>\n</scene>\n",
    );
    put(
        &d,
        "b.xml",
        "<scene version=\"3.0.0\">\n<include filename=\"a.xml\"/>\n</scene>\n",
    );
    let (code, err) = render_file(&d, &d.join("a.xml"), &[]);
    assert_eq!(code, 1, "{err}");
    assert_says(
        &err,
        &[
            "b.xml:2:1: <include> cycle",
            "a.xml includes",
            "b.xml includes",
        ],
    );
    put(
        &d,
        "self.xml",
        "<scene version=\"3.0.0\">\n<include filename=\"self.xml\"/>\n</scene>\n",
    );
    let (code, err) = render_file(&d, &d.join("self.xml"), &[]);
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["self.xml:2:1: <include> cycle"]);
    for i in 0..1000 {
        put(
            &d,
            &format!("deep/d{i}.xml"),
            format!(
                "<scene version=\"3.0.0\">\n<include filename=\"d{}.xml\"/>\n</scene>\n",
                i + 1
            ),
        );
    }
    put(&d, "deep/d1000.xml", scene("", "", ""));
    let (code, err) = render_file(&d, &d.join("deep/d0.xml"), &[]);
    assert_eq!(code, 1, "{err}");
    assert_says(
        &err,
        &[
            "d14.xml:2:1: <include> nested more than 15 deep",
            "included from",
        ],
    );
    assert!(!d.join("out.exr").exists());
}

/// NaN, infinities and an f32 overflow (1e39) in `<float>`, `<point>`,
/// `<rgb>`, `<spectrum>`, `<matrix>`, `<translate>` and `<rotate>`: each
/// refused at its line, saying what must be finite.
#[test]
fn non_finite_values_are_refused_at_their_line() {
    let d = tmpdir("nonfinite");
    let mut n = 0;
    for v in ["nan", "inf", "-inf", "1e39"] {
        let cases: [(String, &str); 7] = [
            (
                format!("<shape type=\"sphere\"><float name=\"radius\" value=\"{v}\"/></shape>"),
                "radius",
            ),
            (
                format!("<emitter type=\"point\"><point name=\"position\" value=\"{v}, 0, 0\"/></emitter>"),
                "non-finite value in <point name=\"position\">",
            ),
            (
                format!("<shape type=\"sphere\"><bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"{v}, 0.5, 0.5\"/></bsdf></shape>"),
                "must be finite and non-negative",
            ),
            (
                format!("<shape type=\"sphere\"><bsdf type=\"diffuse\"><spectrum name=\"reflectance\" value=\"{v}\"/></bsdf></shape>"),
                "must be finite and non-negative",
            ),
            (
                format!("<shape type=\"cube\"><transform name=\"to_world\"><matrix value=\"1 0 0 {v} 0 1 0 0 0 0 1 0 0 0 0 1\"/></transform></shape>"),
                "the transform has non-finite entries",
            ),
            (
                format!("<shape type=\"cube\"><transform name=\"to_world\"><translate x=\"{v}\"/></transform></shape>"),
                "the transform has non-finite entries",
            ),
            (
                format!("<shape type=\"cube\"><transform name=\"to_world\"><rotate x=\"1\" angle=\"{v}\"/></transform></shape>"),
                "is not finite",
            ),
        ];
        for (body, words) in &cases {
            refused(&d, &format!("n{n}.xml"), &scene("", "", body), 10, &[words]);
            n += 1;
        }
        refused(
            &d,
            &format!("n{n}.xml"),
            &scene("", "", "").replace("value=\"40\"", &format!("value=\"{v}\"")),
            4,
            &["fov must lie strictly between 0 and 180"],
        );
        n += 1;
    }
}

/// Singular and overflowing transforms: a zero or rank-2 `<matrix>` and
/// `<scale value="0">` on meshes, a sphere, a cylinder, the camera and a
/// spot light, each refused at its line; a scale of 1e30 is refused as an
/// overflow, not (as before) as "determinant 0".
#[test]
fn singular_and_overflowing_transforms_are_refused() {
    let d = tmpdir("singular");
    let tf = |shape: &str, t: &str| {
        format!("<shape type=\"{shape}\"><transform name=\"to_world\">{t}</transform></shape>")
    };
    let cases: [(String, &[&str]); 7] = [
        (tf("cube", "<matrix value=\"0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\"/>"), &["singular (determinant 0)"]),
        (tf("cube", "<matrix value=\"1 0 0 0 0 1 0 0 0 0 0 0 0 0 0 1\"/>"), &["singular (determinant 0)"]),
        (tf("rectangle", "<scale value=\"0\"/>"), &["singular (determinant 0)"]),
        (tf("sphere", "<scale value=\"0\"/>"), &["similarity transform"]),
        (tf("cylinder", "<scale value=\"0\"/>"), &["invertible and finite"]),
        (tf("cube", "<scale value=\"1e30\"/>"), &["determinant overflows (inf)", "scale is too large"]),
        (
            "<emitter type=\"spot\"><transform name=\"to_world\"><scale value=\"0\"/></transform></emitter>".into(),
            &["spot emitter: to_world is singular or not finite"],
        ),
    ];
    for (i, (body, words)) in cases.iter().enumerate() {
        refused(&d, &format!("t{i}.xml"), &scene("", "", body), 10, words);
    }
    refused(
        &d,
        "cam.xml",
        &scene("", "", "").replace(
            "<lookat origin=\"0, 0, 4\" target=\"0, 0, 0\" up=\"0, 1, 0\"/>",
            "<scale value=\"0\"/>",
        ),
        4,
        &["perspective camera: to_world is singular"],
    );
}

/// `lookat` with the origin on the target or `up` along the view, and fov
/// 0, 180, negative and 1e30: refused at the line, with the rule.
#[test]
fn degenerate_views_are_refused() {
    let d = tmpdir("views");
    let look = |o: &str, t: &str, u: &str| {
        scene("", "", "").replace(
            "<lookat origin=\"0, 0, 4\" target=\"0, 0, 0\" up=\"0, 1, 0\"/>",
            &format!("<lookat origin=\"{o}\" target=\"{t}\" up=\"{u}\"/>"),
        )
    };
    refused(
        &d,
        "l0.xml",
        &look("0, 0, 4", "0, 0, 4", "0, 1, 0"),
        5,
        &["invalid <lookat>", "target coincides with origin"],
    );
    refused(
        &d,
        "l1.xml",
        &look("0, 0, 4", "0, 0, 0", "0, 0, 1"),
        5,
        &["invalid <lookat>", "parallel to the view direction"],
    );
    refused(
        &d,
        "l2.xml",
        &look("nan, 0, 4", "0, 0, 0", "0, 1, 0"),
        5,
        &["invalid <lookat>", "must be finite"],
    );
    for (i, f) in ["0", "180", "-5", "1e30"].iter().enumerate() {
        let text = scene("", "", "").replace("value=\"40\"", &format!("value=\"{f}\""));
        refused(
            &d,
            &format!("fov{i}.xml"),
            &text,
            4,
            &["fov must lie strictly between 0 and 180 degrees"],
        );
    }
}

/// Mesh files that lie: a PLY announcing 2^40 vertices (binary and ASCII)
/// or 2^40 elements of another kind, OBJ indices past the end, 0, negative
/// beyond the start and of 20 digits, and serialized meshes whose counts
/// exceed their data or 32-bit indices. Each names the mesh file (with the
/// OBJ line) and the shape's line in the scene.
#[test]
fn mesh_files_with_lying_sizes_are_refused() {
    let d = tmpdir("meshes");
    let mesh = |kind: &str, f: &str| {
        scene(
            "",
            "",
            &format!("<shape type=\"{kind}\"><string name=\"filename\" value=\"{f}\"/></shape>"),
        )
    };
    let mut ply = b"ply\nformat binary_little_endian 1.0\nelement vertex 1099511627776\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
    ply.extend([0u8; 100]);
    put(&d, "m/huge.ply", &ply);
    put(&d, "m/ascii.ply", "ply\nformat ascii 1.0\nelement vertex 1099511627776\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n");
    put(&d, "m/other.ply", "ply\nformat binary_little_endian 1.0\nelement junk 1099511627776\nproperty double a\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n");
    let cases: [(&str, &str, &[&str]); 3] = [
        (
            "huge.ply",
            "ply",
            &[
                "huge.ply: PLY header claims 1099511627776 \"vertex\" elements",
                "100 bytes after the header",
            ],
        ),
        (
            "ascii.ply",
            "ply",
            &["ascii.ply: PLY header claims 1099511627776 \"vertex\" elements"],
        ),
        (
            "other.ply",
            "ply",
            &["other.ply: PLY header claims 1099511627776 \"junk\" elements"],
        ),
    ];
    let mut n = 0;
    let mut check = |f: &str, kind: &str, words: &[&str]| {
        let name = format!("mesh{n}.xml");
        n += 1;
        let (code, err) = render_text(&d, &name, &mesh(kind, &format!("m/{f}")), &[]);
        assert_eq!(code, 1, "{f}: {err}");
        assert_says(&err, words);
        assert_says(&err, &[&format!("{name}:10:1)")]);
    };
    for (f, kind, words) in cases {
        check(f, kind, words);
    }
    let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    let objs: [(&str, &str); 5] = [
        (
            "f 1 2 9\n",
            "face refers to vertex 9, but only 3 vertices are defined",
        ),
        ("f 0 1 2\n", "face refers to vertex 0"),
        ("f -1 -2 -4\n", "face refers to vertex -4"),
        (
            "f 1 2 99999999999999999999\n",
            "could not parse face index \"99999999999999999999\"",
        ),
        (
            "f 1 2 -9223372036854775808\n",
            "face refers to vertex -9223372036854775808",
        ),
    ];
    for (i, (face, words)) in objs.iter().enumerate() {
        let f = format!("o{i}.obj");
        put(&d, &format!("m/{f}"), format!("{tri}{face}"));
        check(&f, "obj", &[&format!("{f}:4: "), words]);
    }
    // Mitsuba's serialized format: magic, version 4, a zlib stream (flags,
    // name, vertex and face counts as u64, data), then the offset table.
    let serialized = |verts: u64, faces: u64, data: usize| {
        let mut body = 0x2000u32.to_le_bytes().to_vec();
        body.extend(b"m\0");
        body.extend(verts.to_le_bytes());
        body.extend(faces.to_le_bytes());
        body.extend(vec![0u8; data]);
        let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
        std::io::Write::write_all(&mut z, &body).unwrap();
        let mut file = vec![0x1C, 0x04, 4, 0];
        file.extend(z.finish().unwrap());
        file.extend(0u64.to_le_bytes());
        file.extend(1u32.to_le_bytes());
        file
    };
    put(&d, "m/v40.serialized", serialized(1 << 40, 1, 48));
    check(
        "v40.serialized",
        "serialized",
        &["1099511627776 vertices and 1 triangles exceed 32-bit indices"],
    );
    put(&d, "m/f40.serialized", serialized(3, 1 << 40, 48));
    check(
        "f40.serialized",
        "serialized",
        &["3 vertices and 1099511627776 triangles exceed 32-bit indices"],
    );
    put(&d, "m/short.serialized", serialized(100, 10, 48));
    check(
        "short.serialized",
        "serialized",
        &["truncated: the positions needs 2400 bytes, found 48"],
    );
}

/// Truncated and empty textures (PNG and EXR as `bitmap`, EXR, HDR and PFM
/// as `envmap`), an empty mesh, grid and spectrum, and a folder where a
/// file is expected: each an error at the plugin's line naming the file.
#[test]
fn truncated_and_empty_files_are_refused() {
    let d = tmpdir("truncated");
    let (code, err) = run(&[
        "render",
        "scenes/cornell-box.xml",
        "-D",
        "res=4",
        "--spp",
        "1",
        "-q",
        "-o",
        d.join("tex.exr").to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let (code, err) = run(&[
        "render",
        "scenes/cornell-box.xml",
        "-D",
        "res=4",
        "--spp",
        "1",
        "-q",
        "-o",
        d.join("tex.png").to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let exr = std::fs::read(d.join("tex.exr")).unwrap();
    let png = std::fs::read(d.join("tex.png")).unwrap();
    let bitmap = |f: &str| {
        format!("<shape type=\"sphere\"><bsdf type=\"diffuse\"><texture type=\"bitmap\" name=\"reflectance\"><string name=\"filename\" value=\"{f}\"/></texture></bsdf></shape>")
    };
    let envmap = |f: &str| {
        format!("<emitter type=\"envmap\"><string name=\"filename\" value=\"{f}\"/></emitter>")
    };
    let mut files: Vec<(String, Vec<u8>)> = vec![
        ("t40.png".into(), png[..40].to_vec()),
        ("tend.png".into(), png[..png.len() - 12].to_vec()),
    ];
    for n in [8, 100, exr.len() / 2, exr.len() - 1] {
        files.push((format!("t{n}.exr"), exr[..n].to_vec()));
    }
    for ext in [
        "png",
        "exr",
        "hdr",
        "pfm",
        "ply",
        "obj",
        "serialized",
        "vol",
        "spd",
    ] {
        files.push((format!("empty.{ext}"), Vec::new()));
    }
    for (f, bytes) in &files {
        put(&d, &format!("t/{f}"), bytes);
    }
    std::fs::create_dir_all(d.join("t/folder.png")).unwrap();
    let mut n = 0;
    let mut check = |body: String, words: &[&str]| {
        let name = format!("tex{n}.xml");
        n += 1;
        let (code, err) = render_text(&d, &name, &scene("", "", &body), &[]);
        assert_eq!(code, 1, "{body}: {err}");
        assert_says(&err, &[&format!("{name}:10:")]);
        assert_says(&err, words);
    };
    for f in [
        "t40.png",
        "tend.png",
        "empty.png",
        "empty.exr",
        "folder.png",
    ] {
        check(
            bitmap(&format!("t/{f}")),
            &["texture type 'bitmap': cannot load image", f],
        );
    }
    for (f, _) in files
        .iter()
        .filter(|(f, _)| f.ends_with(".exr") && f.starts_with('t'))
    {
        check(bitmap(&format!("t/{f}")), &["cannot load image", f]);
        check(
            envmap(&format!("t/{f}")),
            &["envmap emitter", f, "not a valid OpenEXR file"],
        );
    }
    check(
        envmap("t/empty.hdr"),
        &["empty.hdr: not a valid Radiance HDR file"],
    );
    check(envmap("t/empty.pfm"), &["empty.pfm: not a PFM file"]);
    for (kind, f, words) in [
        ("ply", "empty.ply", "not a PLY file"),
        ("obj", "empty.obj", "mesh has no triangles"),
        (
            "serialized",
            "empty.serialized",
            "shorter than its 4-byte header",
        ),
    ] {
        check(
            format!("<shape type=\"{kind}\"><string name=\"filename\" value=\"t/{f}\"/></shape>"),
            &[f, words],
        );
    }
    check(
        "<shape type=\"cube\"><bsdf type=\"null\"/><medium type=\"heterogeneous\" name=\"interior\"><volume type=\"gridvolume\" name=\"sigma_t\"><string name=\"filename\" value=\"t/empty.vol\"/></volume></medium></shape>".into(),
        &["empty.vol", "48-byte header; this one has 0 bytes"],
    );
    check(
        "<shape type=\"sphere\"><bsdf type=\"diffuse\"><spectrum name=\"reflectance\" filename=\"t/empty.spd\"/></bsdf></shape>".into(),
        &["at least two wavelength:value pairs, got 0"],
    );
    // An empty scene file, and a folder given as the scene.
    let empty = put(&d, "empty.xml", "");
    let (code, err) = render_file(&d, &empty, &[]);
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["empty.xml:1:1: malformed XML"]);
    let (code, err) = render_file(&d, &d.join("t"), &[]);
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["cannot read scene file"]);
    assert!(!d.join("out.exr").exists());
}

/// `.vol` grids whose header lies about the resolution (negative, zero,
/// larger than the data, 2^90 voxels) or the channels: each refused
/// before the data is read, naming the grid file and the scene's line.
#[test]
fn vol_grids_with_lying_dims_are_refused() {
    let d = tmpdir("vol");
    let vol = |dims: [i32; 3], channels: i32, data: usize| {
        let mut v = b"VOL\x03".to_vec();
        for x in [1, dims[0], dims[1], dims[2], channels] {
            v.extend(x.to_le_bytes());
        }
        for x in [0f32, 0.0, 0.0, 1.0, 1.0, 1.0] {
            v.extend(x.to_le_bytes());
        }
        v.extend(vec![0u8; data]);
        v
    };
    let cases: [(Vec<u8>, &str); 5] = [
        (
            vol([4, 4, 4], 1, 32),
            "(4 x 4 x 4 voxels, 1 channel(s)) needs 304 bytes, but the file has 80",
        ),
        (
            vol([-4, 4, 4], 1, 256),
            "a resolution of -4 x 4 x 4; each must be at least 1",
        ),
        (vol([0, 4, 4], 1, 0), "a resolution of 0 x 4 x 4"),
        (
            vol([1 << 30, 1 << 30, 1 << 30], 1, 64),
            "1073741824 x 1073741824 x 1073741824 voxels",
        ),
        (
            vol([2, 2, 2], 1 << 30, 32),
            "1073741824 channels; 1 (density) or 3 (RGB) are read",
        ),
    ];
    for (i, (bytes, words)) in cases.iter().enumerate() {
        put(&d, &format!("g{i}.vol"), bytes);
        let body = format!("<shape type=\"cube\"><bsdf type=\"null\"/><medium type=\"heterogeneous\" name=\"interior\"><volume type=\"gridvolume\" name=\"sigma_t\"><string name=\"filename\" value=\"g{i}.vol\"/></volume></medium></shape>");
        refused(
            &d,
            &format!("v{i}.xml"),
            &scene("", "", &body),
            10,
            &[&format!("g{i}.vol"), words],
        );
    }
}

/// Encodings: a UTF-8 byte-order mark and UTF-16 (LE and BE) with one load
/// and render the same image as the UTF-8 file; UTF-16 without a mark, a
/// NUL byte and bytes that are not UTF-8 are refused with the line and
/// column of the first bad byte (before: "stream did not contain valid
/// UTF-8" without a place, UTF-16 refused, a trailing NUL accepted).
#[test]
fn scene_encodings_bom_utf16_nul_and_bad_utf8() {
    let d = tmpdir("encodings");
    let text = format!("<?xml version=\"1.0\"?>\n{}", scene("", "", ""));
    let render_bytes = |name: &str, bytes: &[u8]| {
        let f = put(&d, name, bytes);
        let out = d.join(format!("{name}.exr"));
        let r = run(&[
            "render",
            f.to_str().unwrap(),
            "-q",
            "--spp",
            "1",
            "--threads",
            "1",
            "-o",
            out.to_str().unwrap(),
        ]);
        (r, out)
    };
    let ((code, err), plain) = render_bytes("plain.xml", text.as_bytes());
    assert_eq!(code, 0, "{err}");
    let plain = std::fs::read(plain).unwrap();
    let utf16 = |big: bool| {
        let mut b = if big {
            vec![0xFE, 0xFF]
        } else {
            vec![0xFF, 0xFE]
        };
        for u in text.encode_utf16() {
            b.extend(if big {
                u.to_be_bytes()
            } else {
                u.to_le_bytes()
            });
        }
        b
    };
    let mut bom8 = vec![0xEF, 0xBB, 0xBF];
    bom8.extend(text.as_bytes());
    for (name, bytes) in [
        ("bom8.xml", bom8),
        ("le.xml", utf16(false)),
        ("be.xml", utf16(true)),
    ] {
        let ((code, err), out) = render_bytes(name, &bytes);
        assert_eq!(code, 0, "{name}: {err}");
        assert_eq!(
            std::fs::read(out).unwrap(),
            plain,
            "{name} renders as the UTF-8 file"
        );
    }
    let nobom: Vec<u8> = text.encode_utf16().flat_map(|u| u.to_le_bytes()).collect();
    let mut odd = utf16(false);
    odd.push(b'x');
    let mut bad8 = text.clone().into_bytes();
    let at = text.find("<shape").unwrap();
    bad8.splice(at..at, *b"\xff");
    let nul_in = text.replacen("<shape", "<sha\0pe", 1);
    let nul_end = format!("{text}\0");
    let latin1: Vec<u8> = text
        .replacen("<shape", "<!-- caf\u{e9} -->", 1)
        .chars()
        .map(|c| c as u8)
        .collect();
    let cases: [(&str, Vec<u8>, &str, &str); 6] = [
        ("nobom.xml", nobom, ":1:2: ", "a NUL character"),
        (
            "odd.xml",
            odd,
            ":13:1: ",
            "not valid UTF-16: the file ends in half a code unit",
        ),
        ("bad8.xml", bad8, ":10:1: ", "not UTF-8: byte 0xFF"),
        ("nul.xml", nul_in.into_bytes(), ":10:5: ", "a NUL character"),
        (
            "nulend.xml",
            nul_end.into_bytes(),
            ":13:1: ",
            "a NUL character",
        ),
        ("latin1.xml", latin1, ":10:9: ", "not UTF-8: byte 0xE9"),
    ];
    for (name, bytes, place, words) in cases {
        let ((code, err), out) = render_bytes(name, &bytes);
        assert_eq!(code, 1, "{name}: {err}");
        assert_says(&err, &[&format!("{name}{place}{words}")]);
        assert!(!out.exists());
    }
    // The same checks on an included file, with the include's place.
    put(
        &d,
        "inc.xml",
        "<scene version=\"3.0.0\">\n<include filename=\"nul.xml\"/>\n</scene>\n",
    );
    let (code, err) = render_file(&d, &d.join("inc.xml"), &[]);
    assert_eq!(code, 1, "{err}");
    assert_says(
        &err,
        &[
            "nul.xml:10:5: a NUL character",
            "(included from",
            "inc.xml:2:1)",
        ],
    );
}

/// Outputs: `-o` a folder, `-o` into a missing folder, `-o` onto an
/// existing file when loading fails (the file survives), `-o` and
/// `--report` (or `--save-preprocess`) naming one file (refused before
/// rendering; before, the JSON report replaced the image), and a PNG
/// written past `ulimit -f` (an error and the old file kept; before, exit
/// 0 and a PNG cut at the limit).
#[test]
fn outputs_are_never_half_written_or_clobbered() {
    let d = tmpdir("outputs");
    let good = put(&d, "good.xml", scene("", "", ""));
    let bad = put(
        &d,
        "bad.xml",
        scene("", "", "").replace("value=\"40\"", "value=\"0\""),
    );
    std::fs::create_dir(d.join("folder")).unwrap();
    let render = |scene: &Path, out: &Path, extra: &[&str]| {
        let mut a = vec![
            "render",
            scene.to_str().unwrap(),
            "-q",
            "--spp",
            "1",
            "-o",
            out.to_str().unwrap(),
        ];
        a.extend(extra);
        run(&a)
    };
    let (code, err) = render(&good, &d.join("folder"), &[]);
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["-o", "folder: is a folder; give a file name"]);
    let (code, err) = render(&good, &d.join("missing/x.exr"), &[]);
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["-o", "missing/x.exr: the folder", "does not exist"]);
    let old = put(&d, "old.exr", "the previous render");
    let (code, err) = render(&bad, &old, &[]);
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["bad.xml:4:1: perspective camera: fov"]);
    assert_eq!(std::fs::read(&old).unwrap(), b"the previous render");
    let dotted = d.join(".").join("old.exr");
    let (code, err) = render(&good, &old, &["--report", dotted.to_str().unwrap()]);
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["-o", "and --report", "name the same file"]);
    assert!(!err.contains("Mrays/s"), "refused before rendering: {err}");
    let (code, err) = render(
        &good,
        &d.join("p.exr"),
        &[
            "--integrator",
            "photonmapper",
            "--save-preprocess",
            d.join("p.exr").to_str().unwrap(),
        ],
    );
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["and --save-preprocess", "name the same file"]);
    let (code, err) = render(
        &good,
        &d.join("a.exr"),
        &[
            "--aov",
            "albedo",
            "--report",
            d.join("a.albedo.exr").to_str().unwrap(),
        ],
    );
    assert_eq!(code, 1, "{err}");
    assert_says(
        &err,
        &["--report", "--aov", "a.albedo.exr", "name the same file"],
    );
    assert_eq!(std::fs::read(&old).unwrap(), b"the previous render");
    // A 64x64 PNG of one noisy sample per pixel is tens of KB; `ulimit -f
    // 4` allows 2 KiB (dash counts 512-byte blocks).
    let png = put(&d, "old.png", "the previous png");
    let (code, err) = run_with(
        "ulimit -f 4;",
        &[
            "render",
            "scenes/cornell-box.xml",
            "-D",
            "res=64",
            "--spp",
            "1",
            "-q",
            "-o",
            png.to_str().unwrap(),
        ],
    );
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["old.png: could not write image", "too large"]);
    assert_eq!(std::fs::read(&png).unwrap(), b"the previous png");
    let mut left = files_in(&d);
    left.retain(|f| f.starts_with('.'));
    assert!(left.is_empty(), "no temporary file left: {left:?}");
}

/// `converge --budget` (and `--reference-budget`) beyond 1e9 seconds: an
/// error with the bound. Before, `Duration::from_secs_f64` panicked on
/// 1e30 (exit 101).
#[test]
fn converge_budgets_beyond_1e9_seconds_are_refused() {
    let d = tmpdir("converge");
    let out = d.join("cv");
    for (flag, rest) in [
        ("--budget", &["--budget"][..]),
        (
            "--reference-budget",
            &["--budget", "0.1", "--reference-budget"][..],
        ),
    ] {
        let mut a = vec![
            "converge",
            "scenes/cornell-box.xml",
            "-D",
            "res=8",
            "--methods",
            "path",
            "--steps",
            "1",
            "--seeds",
            "1",
            "-q",
            "-o",
            out.to_str().unwrap(),
        ];
        a.extend(rest);
        a.push("1e30");
        let (code, err) = run(&a);
        assert_eq!(code, 1, "{flag}: {err}");
        assert_says(
            &err,
            &[flag, "at most 1e9", "1000000000000000000000000000000"],
        );
    }
    assert!(!out.exists());
}
