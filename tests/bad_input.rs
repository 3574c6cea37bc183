//! Loader-level bad input: every case must be a `SceneError` that names the
//! cause (and, for scene-file errors, the line), never a panic and never a
//! huge allocation.

use std::path::{Path, PathBuf};

use caustica::scene::mesh_io::{self, PlyFormat};
use caustica::scene::{load_scene, load_scene_str, SceneError, TriangleMesh};
use glam::Vec3;

/// A scratch directory under the system temp dir, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> TempDir {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        let dir = std::env::temp_dir().join(format!(
            "caustica-bad-input-{}-{name}-{nanos}",
            std::process::id()
        ));
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }

    fn write(&self, name: &str, bytes: &[u8]) -> PathBuf {
        let p = self.0.join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn scene(body: &str) -> String {
    format!("<scene version=\"3.0.0\">\n{body}\n</scene>\n")
}

fn load_str(xml: &str) -> Result<caustica::scene::Scene, SceneError> {
    load_scene_str(xml, Path::new("."), &[])
}

fn err(xml: &str) -> SceneError {
    match load_str(xml) {
        Ok(_) => panic!("expected an error for:\n{xml}"),
        Err(e) => e,
    }
}

fn assert_mentions(e: &SceneError, words: &[&str]) {
    let text = e.to_string();
    for w in words {
        assert!(text.contains(w), "error {text:?} should mention {w:?}");
    }
}

/// A scene with one PLY or OBJ shape referring to `file`.
fn mesh_scene(kind: &str, file: &str) -> String {
    scene(&format!(
        "<shape type=\"{kind}\">\n    <string name=\"filename\" value=\"{file}\"/>\n</shape>"
    ))
}

fn triangle() -> TriangleMesh {
    TriangleMesh {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
        normals: None,
        uvs: None,
        indices: vec![[0, 1, 2]],
    }
}

/// Load a scene file written next to its mesh.
fn load_with_mesh(name: &str, mesh_name: &str, mesh: &[u8], kind: &str) -> SceneError {
    let dir = TempDir::new(name);
    dir.write(mesh_name, mesh);
    let xml = dir.write("scene.xml", mesh_scene(kind, mesh_name).as_bytes());
    match load_scene(&xml, &[]) {
        Ok(_) => panic!("{name}: expected an error"),
        Err(e) => e,
    }
}

#[test]
fn malformed_xml() {
    let e = err("<scene version=\"3.0.0\">\n  <shape type=\"cube\">\n</scene>\n");
    assert_eq!(e.line, Some(3), "{e}");
    assert!(e.column.is_some());
    assert_mentions(&e, &["malformed XML"]);
    let e = err("<scene version=\"3.0.0\"><shape type=\"cube\" type=\"sphere\"/></scene>");
    assert_mentions(&e, &["malformed XML"]);
    let e = err("");
    assert_mentions(&e, &["malformed XML"]);
}

#[test]
fn unknown_element() {
    let e = err(&scene("  <teapot/>"));
    assert_eq!((e.line, e.column), (Some(2), Some(3)));
    assert_mentions(&e, &["unknown element <teapot>", "expected one of"]);
}

#[test]
fn unknown_plugin_type() {
    let e = err(&scene("<shape type=\"teapot\"/>"));
    assert_eq!(e.line, Some(2));
    assert_mentions(
        &e,
        &["unsupported shape type 'teapot'", "supported: obj, ply"],
    );
    let e = err(&scene(
        "<shape type=\"cube\">\n<bsdf type=\"hair\"/>\n</shape>",
    ));
    assert_eq!(e.line, Some(3));
    assert_eq!(
        e.message,
        "unsupported bsdf type 'hair'; supported: diffuse, conductor, roughconductor, dielectric, plastic, twosided, roughdielectric, thindielectric, roughplastic, pplastic, null, mask, blendbsdf, principled, principledthin, normalmap, bumpmap"
    );
    let e = err(&scene("<emitter type=\"sunsky\"/>"));
    assert_mentions(&e, &["unsupported emitter type 'sunsky'"]);
    let e = err(&scene("<sensor type=\"radiancemeter\"/>"));
    assert_mentions(
        &e,
        &[
            "unsupported sensor type 'radiancemeter'",
            "supported: perspective, thinlens, orthographic",
        ],
    );
    let e = err(&scene(
        "<bsdf type=\"diffuse\">\n<texture type=\"bitmap\" name=\"reflectance\"/>\n</bsdf>",
    ));
    assert_eq!(e.line, Some(3));
    assert_mentions(&e, &["texture type 'bitmap'", "filename"]);
    let e = err(&scene(
        "<bsdf type=\"diffuse\">\n<texture type=\"mesh_attribute\" name=\"reflectance\"/>\n</bsdf>",
    ));
    assert_eq!(e.line, Some(3));
    assert_mentions(&e, &["texture type 'mesh_attribute'", "vertex_"]);
    let e = err(&scene(
        "<bsdf type=\"diffuse\">\n<texture type=\"marble\" name=\"reflectance\"/>\n</bsdf>",
    ));
    assert_eq!(e.line, Some(3));
    assert_mentions(
        &e,
        &[
            "unsupported texture type 'marble'",
            "bitmap, checkerboard",
            "volume",
        ],
    );
}

#[test]
fn unknown_parameter_and_wrong_types() {
    let e = err(&scene(
        "<shape type=\"cube\">\n<float name=\"radius\" value=\"1\"/>\n</shape>",
    ));
    assert_eq!(e.line, Some(3));
    assert_mentions(
        &e,
        &[
            "unknown parameter 'radius'",
            "shape type 'cube'",
            "to_world",
        ],
    );
    let e = err(&scene(
        "<shape type=\"sphere\">\n<rgb name=\"radius\" value=\"1\"/>\n</shape>",
    ));
    assert_eq!(e.line, Some(3));
    assert_mentions(&e, &["'radius'", "must be a <float>", "<rgb>"]);
    let e = err(&scene(
        "<shape type=\"sphere\">\n<float name=\"radius\" value=\"1.0.0\"/>\n</shape>",
    ));
    assert_eq!(e.line, Some(3));
    assert_mentions(&e, &["could not parse floating point value \"1.0.0\""]);
    let e = err(&scene(
        "<integrator type=\"path\"><integer name=\"max_depth\" value=\"2.5\"/></integrator>",
    ));
    assert_mentions(&e, &["could not parse integer value \"2.5\""]);
    let e = err(&scene(
        "<integrator type=\"path\"><boolean name=\"hide_emitters\" value=\"yes\"/></integrator>",
    ));
    assert_mentions(&e, &["boolean", "\"yes\""]);
    let e = err(&scene(
        "<integrator type=\"path\"><integer name=\"max_depth\" value=\"$depth\"/></integrator>",
    ));
    assert_mentions(&e, &["undefined parameter", "$depth"]);
}

#[test]
fn missing_mesh_file() {
    let dir = TempDir::new("missing-mesh");
    let xml = dir.write(
        "scene.xml",
        mesh_scene("ply", "meshes/nowhere.ply").as_bytes(),
    );
    let e = load_scene(&xml, &[]).unwrap_err();
    assert_eq!(e.file.as_deref(), Some(xml.as_path()));
    assert_eq!(e.line, Some(3));
    assert_mentions(&e, &["cannot open mesh file", "nowhere.ply"]);
    let xml = dir.write("scene2.xml", mesh_scene("obj", "gone.obj").as_bytes());
    let e = load_scene(&xml, &[]).unwrap_err();
    assert_mentions(&e, &["cannot open mesh file", "gone.obj"]);
}

#[test]
fn missing_scene_file() {
    let e = load_scene(Path::new("/nonexistent/caustica/scene.xml"), &[]).unwrap_err();
    assert_mentions(
        &e,
        &["cannot read scene file", "/nonexistent/caustica/scene.xml"],
    );
}

#[test]
fn truncated_ply() {
    let good = mesh_io::write_ply(&triangle(), PlyFormat::BinaryLittleEndian);
    let e = load_with_mesh("truncated-ply", "t.ply", &good[..good.len() - 5], "ply");
    assert!(e.file.as_ref().is_some_and(|f| f.ends_with("t.ply")), "{e}");
    assert_mentions(&e, &["t.ply", "truncated"]);
    let ascii = mesh_io::write_ply(&triangle(), PlyFormat::Ascii);
    let e = load_with_mesh(
        "truncated-ply-ascii",
        "t.ply",
        &ascii[..ascii.len() - 4],
        "ply",
    );
    assert_mentions(&e, &["t.ply", "truncated"]);
}

#[test]
fn ply_with_nan_vertices() {
    let mut m = triangle();
    m.positions[1] = Vec3::new(1.0, f32::NAN, 0.0);
    let bytes = mesh_io::write_ply(&m, PlyFormat::BinaryBigEndian);
    let e = load_with_mesh("nan-ply", "nan.ply", &bytes, "ply");
    assert_mentions(&e, &["nan.ply", "vertex 1", "non-finite"]);
    m.positions[1] = Vec3::new(f32::INFINITY, 0.0, 0.0);
    let bytes = mesh_io::write_ply(&m, PlyFormat::Ascii);
    let e = load_with_mesh("inf-ply", "inf.ply", &bytes, "ply");
    assert_mentions(&e, &["inf.ply", "vertex 1", "non-finite"]);
}

#[test]
fn obj_with_nan_vertices() {
    let e = load_with_mesh(
        "nan-obj",
        "nan.obj",
        b"v 0 0 0\nv nan 1 0\nv 0 1 0\nf 1 2 3\n",
        "obj",
    );
    assert_eq!(e.line, Some(2));
    assert_mentions(&e, &["nan.obj", "vertex 2", "non-finite"]);
}

#[test]
fn out_of_range_indices() {
    let mut m = triangle();
    m.indices.push([0, 2, 7]);
    let e = load_with_mesh(
        "range-ply",
        "r.ply",
        &mesh_io::write_ply(&m, PlyFormat::BinaryLittleEndian),
        "ply",
    );
    assert_mentions(&e, &["r.ply", "face 1", "vertex 7", "3 vertices"]);
    let e = load_with_mesh(
        "range-obj",
        "r.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",
        "obj",
    );
    assert_eq!(e.line, Some(4));
    assert_mentions(&e, &["r.obj", "vertex 4"]);
}

#[test]
fn all_zero_area_mesh() {
    let m = TriangleMesh {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::new(2.0, 0.0, 0.0)],
        normals: None,
        uvs: None,
        indices: vec![[0, 1, 2], [1, 1, 0]],
    };
    // Without an emitter Mitsuba 3 loads such a mesh and never hits it, and
    // so does caustica (tests/bitterli_loader7.rs); an emitting one has
    // nothing to sample and is refused.
    let dir = TempDir::new("zero-area");
    dir.write("flat.ply", &mesh_io::write_ply(&m, PlyFormat::Ascii));
    let s = load_scene_str(&mesh_scene("ply", "flat.ply"), &dir.0, &[]).unwrap();
    assert_eq!(s.shapes.len(), 0);
    let emitting = scene(
        "<shape type=\"ply\">\n    <string name=\"filename\" value=\"flat.ply\"/>\n    <emitter type=\"area\"/>\n</shape>",
    );
    let e = load_scene_str(&emitting, &dir.0, &[]).unwrap_err();
    assert_mentions(&e, &["flat.ply", "no triangle with non-zero area"]);
    // A degenerate triangle among good ones is dropped silently.
    let dir = TempDir::new("some-zero-area");
    let mut ok = triangle();
    ok.indices.push([0, 0, 1]);
    dir.write("m.ply", &mesh_io::write_ply(&ok, PlyFormat::Ascii));
    let s = load_scene_str(&mesh_scene("ply", "m.ply"), &dir.0, &[]).unwrap();
    assert_eq!(s.triangle_count(), 1);
}

#[test]
fn negative_sphere_radius() {
    let e = err(&scene(
        "<shape type=\"sphere\">\n  <float name=\"radius\" value=\"-1\"/>\n</shape>",
    ));
    assert_eq!(e.line, Some(3));
    assert_mentions(&e, &["radius must be positive", "-1"]);
    let e = err(&scene(
        "<shape type=\"sphere\"><float name=\"radius\" value=\"nan\"/></shape>",
    ));
    assert_mentions(&e, &["radius must be positive"]);
}

#[test]
fn zero_size_film() {
    let e = err(&scene(
        "<sensor type=\"perspective\"><float name=\"fov\" value=\"40\"/>\n<film type=\"hdrfilm\">\n<integer name=\"width\" value=\"0\"/>\n</film></sensor>",
    ));
    assert_eq!(e.line, Some(4));
    assert_mentions(&e, &["film width must be a positive integer", "0"]);
    let e = err(&scene(
        "<sensor type=\"perspective\"><float name=\"fov\" value=\"40\"/><film type=\"hdrfilm\"><integer name=\"height\" value=\"-5\"/></film></sensor>",
    ));
    assert_mentions(&e, &["film height must be a positive integer", "-5"]);
}

#[test]
fn huge_film() {
    let e = err(&scene(
        "<sensor type=\"perspective\"><float name=\"fov\" value=\"40\"/>\n<film type=\"hdrfilm\"><integer name=\"width\" value=\"1000000\"/><integer name=\"height\" value=\"1000000\"/></film></sensor>",
    ));
    assert_eq!(e.line, Some(3));
    assert_mentions(&e, &["1000000 x 1000000", "too large", "2^28"]);
}

#[test]
fn ply_header_claims_2_pow_31_vertices() {
    let mut bytes = b"ply\nformat binary_little_endian 1.0\nelement vertex 2147483648\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
    bytes.resize(200, 0);
    let e = load_with_mesh("huge-ply", "huge.ply", &bytes, "ply");
    assert_mentions(&e, &["huge.ply", "2147483648", "vertex"]);
    // The same for ascii, and for a face count.
    let ascii = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 4000000000\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
    let e = load_with_mesh("huge-ply-ascii", "huge.ply", ascii, "ply");
    assert_mentions(&e, &["4000000000", "face"]);
    // A list claiming 2^31 entries in a small file.
    let mut list = b"ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list int int vertex_indices\nend_header\n".to_vec();
    list.extend_from_slice(&[0u8; 36]);
    list.extend_from_slice(&0x7fff_ffffi32.to_be_bytes());
    list.extend_from_slice(&[0u8; 12]);
    let e = load_with_mesh("huge-list", "list.ply", &list, "ply");
    assert_mentions(&e, &["list.ply", "truncated"]);
}

#[test]
fn unknown_ref() {
    let e = err(&scene(
        "<shape type=\"cube\">\n  <ref id=\"nosuch\"/>\n</shape>",
    ));
    assert_eq!(e.line, Some(3));
    assert_mentions(&e, &["unknown id \"nosuch\""]);
}

#[test]
fn reference_cycle() {
    // A BSDF that refers to itself, and a two-BSDF loop. (The link pass runs
    // before any plugin is built, so the cycle is what gets reported.)
    let e = err(&scene(
        "<bsdf type=\"diffuse\" id=\"a\">\n  <ref id=\"a\"/>\n</bsdf>",
    ));
    assert_eq!(e.line, Some(3));
    assert_mentions(&e, &["reference cycle", "bsdf 'a' -> bsdf 'a'"]);
    let e = err(&scene(
        "<bsdf type=\"diffuse\" id=\"a\"><ref id=\"b\"/></bsdf>\n<bsdf type=\"diffuse\" id=\"b\"><ref id=\"a\"/></bsdf>\n<shape type=\"cube\"><ref id=\"a\"/></shape>",
    ));
    assert_mentions(&e, &["reference cycle", "bsdf 'a' -> bsdf 'b' -> bsdf 'a'"]);
    // A shape whose nested BSDF refers back to the shape.
    let e = err(&scene(
        "<shape type=\"cube\" id=\"s\"><bsdf type=\"diffuse\"><ref id=\"s\"/></bsdf></shape>",
    ));
    assert_mentions(&e, &["reference cycle", "shape 's'"]);
}

/// `$param` defaults that refer to themselves (or a `-D` value that holds a
/// `$`): substitution is one pass, so neither can loop; the message says
/// which parameter and why, at the line of the use.
#[test]
fn self_referencing_parameters() {
    let body = "<default name=\"r\" value=\"$r\"/>\n<shape type=\"sphere\"><float name=\"radius\" value=\"$r\"/></shape>";
    let e = err(&scene(body));
    assert_eq!(e.line, Some(2));
    assert_mentions(&e, &["<default name=\"r\"> refers to itself", "$r"]);
    let defines = [("r".to_string(), "$r".to_string())];
    let e = load_scene_str(&scene(body), Path::new("."), &defines).unwrap_err();
    assert_eq!(e.line, Some(2));
    assert_mentions(&e, &["parameter $r is set to \"$r\"", "substituted once"]);
    // Two defaults naming each other: the first is undefined where it is used.
    let e = err(&scene(
        "<default name=\"a\" value=\"$b\"/>\n<default name=\"b\" value=\"$a\"/>",
    ));
    assert_eq!(e.line, Some(2));
    assert_mentions(&e, &["undefined parameter $b", "before its use"]);
}

#[test]
fn duplicate_id() {
    let e = err(&scene(
        "<bsdf type=\"diffuse\" id=\"a\"/>\n<bsdf type=\"diffuse\" id=\"a\"/>",
    ));
    assert_eq!(e.line, Some(3));
    assert_mentions(&e, &["duplicate id \"a\"", "line 2"]);
}

#[test]
fn lookat_with_up_parallel_to_view() {
    let e = err(&scene(
        "<sensor type=\"perspective\">\n<float name=\"fov\" value=\"40\"/>\n<transform name=\"to_world\">\n    <lookat origin=\"0, 5, 0\" target=\"0, 0, 0\" up=\"0, 1, 0\"/>\n</transform>\n</sensor>",
    ));
    assert_eq!((e.line, e.column), (Some(5), Some(5)));
    assert_mentions(&e, &["<lookat>", "parallel"]);
}

#[test]
fn zero_fov() {
    let e = err(&scene(
        "<sensor type=\"perspective\">\n<float name=\"fov\" value=\"0\"/>\n</sensor>",
    ));
    assert_eq!(e.line, Some(3));
    assert_mentions(&e, &["fov", "between 0 and 180"]);
    let e = err(&scene(
        "<sensor type=\"perspective\"><float name=\"fov\" value=\"180\"/></sensor>",
    ));
    assert_mentions(&e, &["fov"]);
}

#[test]
fn area_emitter_outside_a_shape() {
    let e = err(&scene("<emitter type=\"area\"/>"));
    assert_mentions(&e, &["area emitter", "inside"]);
}

#[test]
fn non_uniform_sphere_transform() {
    let e = err(&scene(
        "<shape type=\"sphere\">\n<transform name=\"to_world\"><scale x=\"2\"/></transform>\n</shape>",
    ));
    assert_eq!(e.line, Some(3));
    assert_mentions(&e, &["similarity"]);
}

/// Deterministic garbage (xorshift), so the test is reproducible.
fn garbage(seed: u64, len: usize) -> Vec<u8> {
    let mut x = seed | 1;
    (0..len)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 24) as u8
        })
        .collect()
}

#[test]
fn garbage_meshes_never_panic() {
    let p = Path::new("garbage");
    let good = mesh_io::write_ply(&triangle(), PlyFormat::BinaryLittleEndian);
    let header_len = good.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    for seed in 0..300u64 {
        let g = garbage(seed, (seed as usize * 7) % 300);
        let _ = mesh_io::parse_ply(&g, p);
        let _ = mesh_io::parse_obj(&g, p, true);
        // A valid header followed by garbage, and a good file with one byte
        // corrupted.
        let mut h = good[..header_len].to_vec();
        h.extend_from_slice(&g);
        let _ = mesh_io::parse_ply(&h, p);
        let mut c = good.clone();
        let i = seed as usize % c.len();
        c[i] = g.first().copied().unwrap_or(0xff);
        let _ = mesh_io::parse_ply(&c, p);
        // Garbage OBJ statements.
        let words = [
            "v",
            "vt",
            "vn",
            "f",
            "1",
            "-1",
            "0",
            "/",
            "//",
            "1/2/3",
            "nan",
            "9999999999999999999",
            "-9223372036854775808",
            " ",
            "\n",
        ];
        let text: String = g
            .iter()
            .map(|b| words[*b as usize % words.len()])
            .collect::<Vec<_>>()
            .join(" ");
        let _ = mesh_io::parse_obj(text.as_bytes(), p, true);
    }
}

#[test]
fn garbage_scenes_never_panic() {
    for seed in 0..200u64 {
        let g = garbage(seed, 200);
        let _ = load_scene_str(&String::from_utf8_lossy(&g), Path::new("."), &[]);
        let tags = [
            "<scene version=\"3.0.0\">",
            "</scene>",
            "<shape type=\"cube\">",
            "</shape>",
            "<ref id=\"a\"/>",
            "<bsdf type=\"diffuse\" id=\"a\">",
            "</bsdf>",
            "<transform name=\"to_world\">",
            "</transform>",
            "<lookat origin=\"0,0,0\" target=\"0,0,0\"/>",
            "<float name=\"fov\" value=\"-1\"/>",
            "<sensor type=\"perspective\">",
            "</sensor>",
        ];
        let text: String = g
            .iter()
            .take(12)
            .map(|b| tags[*b as usize % tags.len()])
            .collect();
        let _ = load_scene_str(&text, Path::new("."), &[]);
    }
    // Very deep nesting is refused, not a stack overflow.
    let deep = format!(
        "<scene version=\"3.0.0\">{}{}</scene>",
        "<bsdf type=\"diffuse\">".repeat(5000),
        "</bsdf>".repeat(5000)
    );
    let e = load_str(&deep).unwrap_err();
    assert!(
        e.to_string().contains("nested") || e.to_string().contains("malformed"),
        "{e}"
    );
}

#[test]
fn envmap_without_file_or_with_a_bad_file() {
    let e = err(&scene("<emitter type=\"envmap\"/>"));
    assert_mentions(&e, &["envmap", "filename"]);
    let e = err(&scene(
        "<emitter type=\"envmap\"><string name=\"filename\" value=\"no-such-sky.exr\"/></emitter>",
    ));
    assert_mentions(&e, &["no-such-sky.exr"]);
}

#[test]
fn spot_with_beam_wider_than_cutoff() {
    let e = err(&scene(
        "<emitter type=\"spot\"><float name=\"cutoff_angle\" value=\"10\"/><float name=\"beam_width\" value=\"20\"/></emitter>",
    ));
    assert_mentions(&e, &["beam_width", "cutoff_angle"]);
}

#[test]
fn bad_media() {
    // Each bad medium value is an error at its own line, never a clamp.
    let medium = |body: &str| {
        scene(&format!(
            "<medium type=\"homogeneous\" id=\"m\">\n{body}\n</medium>"
        ))
    };
    for (body, words) in [
        (
            "<float name=\"sigma_t\" value=\"-1\"/>",
            &["sigma_t", "finite and non-negative"][..],
        ),
        (
            "<float name=\"sigma_t\" value=\"nan\"/>",
            &["sigma_t", "finite and non-negative"],
        ),
        (
            "<rgb name=\"sigma_t\" value=\"1, inf, 1\"/>",
            &["sigma_t", "finite"],
        ),
        (
            "<float name=\"albedo\" value=\"1.5\"/>",
            &["albedo", "[0, 1]"],
        ),
        (
            "<rgb name=\"albedo\" value=\"0.5, -0.1, 0.5\"/>",
            &["albedo", "non-negative"],
        ),
        (
            "<float name=\"scale\" value=\"-2\"/>",
            &["scale", "non-negative"],
        ),
        (
            "<phase type=\"hg\"><float name=\"g\" value=\"1\"/></phase>",
            &["g", "strictly between -1 and 1"],
        ),
        (
            "<phase type=\"hg\"><float name=\"g\" value=\"-1.5\"/></phase>",
            &["strictly between -1 and 1"],
        ),
        (
            "<phase type=\"sggx\"/>",
            &["unsupported phase type 'sggx'", "isotropic, hg, rayleigh"],
        ),
        (
            "<float name=\"density\" value=\"1\"/>",
            &["unknown parameter 'density'"],
        ),
    ] {
        let e = err(&medium(body));
        assert_eq!(e.line, Some(3), "{e}");
        assert_mentions(&e, words);
    }
    let e = err(&scene("<medium type=\"rgbgrid\"/>"));
    assert_eq!(e.line, Some(2));
    assert_mentions(
        &e,
        &[
            "unsupported medium type 'rgbgrid'",
            "homogeneous, heterogeneous",
        ],
    );
    // A medium referenced but never defined.
    let e = err(&scene(
        "<shape type=\"cube\">\n<bsdf type=\"null\"/>\n<ref name=\"interior\" id=\"fog\"/>\n</shape>",
    ));
    assert_eq!(e.line, Some(4));
    assert_mentions(&e, &["unknown id \"fog\""]);
    // A medium in a shape needs its side.
    let e = err(&scene(
        "<shape type=\"cube\">\n<medium type=\"homogeneous\" name=\"inside\"/>\n</shape>",
    ));
    assert_eq!(e.line, Some(3));
    assert_mentions(&e, &["\"interior\" or \"exterior\""]);
}

#[test]
fn vol_header_disagreeing_with_its_size() {
    let dir = TempDir::new("vol");
    let mut bytes =
        caustica::media::grid::vol_bytes([4, 4, 4], 1, (Vec3::ZERO, Vec3::ONE), &[0.5; 64]);
    bytes.truncate(bytes.len() - 4);
    dir.write("short.vol", &bytes);
    // A header claiming 2^30 voxels in a 300-byte file: refused before
    // anything is allocated.
    let mut huge = caustica::media::grid::vol_bytes([1, 1, 1], 1, (Vec3::ZERO, Vec3::ONE), &[0.5]);
    huge[8..12].copy_from_slice(&1024i32.to_le_bytes());
    huge[12..16].copy_from_slice(&1024i32.to_le_bytes());
    huge[16..20].copy_from_slice(&1024i32.to_le_bytes());
    dir.write("huge.vol", &huge);
    dir.write(
        "neg.vol",
        &caustica::media::grid::vol_bytes([1, 1, 1], 1, (Vec3::ZERO, Vec3::ONE), &[-1.0]),
    );
    for (file, words) in [
        ("short.vol", &["needs 304 bytes", "the file has 300"][..]),
        ("huge.vol", &["needs", "the file has 52"]),
        ("neg.vol", &["values must lie in [0, inf)"]),
        ("missing.vol", &["cannot open"]),
    ] {
        let xml = scene(&format!(
            "<medium type=\"heterogeneous\" id=\"m\">\n<volume type=\"gridvolume\" name=\"sigma_t\">\n<string name=\"filename\" value=\"{file}\"/>\n</volume>\n</medium>"
        ));
        let path = dir.write("scene.xml", xml.as_bytes());
        let e = load_scene(&path, &[]).unwrap_err();
        assert_eq!(e.line, Some(4), "{e}");
        assert_mentions(&e, words);
        assert!(e.to_string().contains("scene.xml"), "{e}");
    }
}

/// Geometry beyond the intersectors' range (`MAX_COORDINATE`, 1e16) is
/// refused by the loader at the shape's own line, for a sphere, a mesh
/// stretched by its transform, an instance placed far away and a camera
/// (before, the accelerator's build and the CLI refused them as "shape 0"
/// and "the camera" with no file or line).
#[test]
fn geometry_beyond_the_coordinate_range_names_its_line() {
    let e = err(&scene(
        "<shape type=\"sphere\">\n<float name=\"radius\" value=\"1e30\"/></shape>",
    ));
    assert_eq!(e.line, Some(2), "{e}");
    assert_mentions(&e, &["sphere", "1e16"]);
    let e = err(&scene(
        "<shape type=\"rectangle\"/>\n<shape type=\"rectangle\" id=\"far\">\n<transform name=\"to_world\"><scale x=\"1e17\"/></transform></shape>",
    ));
    assert_eq!(e.line, Some(3), "{e}");
    assert_mentions(&e, &["'far'", "1e16"]);
    let e = err(&scene(
        "<shape type=\"shapegroup\" id=\"g\"><shape type=\"sphere\"/></shape>\n<shape type=\"instance\" id=\"i\">\n<ref id=\"g\"/><transform name=\"to_world\"><translate x=\"1e18\"/></transform></shape>",
    ));
    assert_eq!(e.line, Some(3), "{e}");
    assert_mentions(&e, &["instance 'i'", "1e16"]);
    let e = err(&scene(
        "<sensor type=\"perspective\">\n<transform name=\"to_world\"><translate x=\"1e30\"/></transform></sensor>",
    ));
    assert_eq!(e.line, Some(3), "{e}");
    assert_mentions(&e, &["the camera", "1e16"]);
}

/// A nested object a plugin does not take is named, with the `name` it was
/// given, at its own line: for an emitter and for a BSDF (one message,
/// `Builder::describe_child`).
#[test]
fn nested_objects_a_plugin_does_not_take_are_named() {
    let e = err(&scene(
        "<emitter type=\"point\">\n<texture type=\"checkerboard\" name=\"intensity\"/></emitter>",
    ));
    assert_eq!(e.line, Some(3), "{e}");
    assert_mentions(
        &e,
        &[
            "emitter type 'point'",
            "does not take",
            "checkerboard",
            "name=\"intensity\"",
        ],
    );
    let e = err(&scene(
        "<bsdf type=\"conductor\" id=\"m\">\n<texture type=\"checkerboard\" name=\"tint\"/></bsdf>",
    ));
    assert_eq!(e.line, Some(3), "{e}");
    assert_mentions(
        &e,
        &[
            "bsdf type 'conductor'",
            "does not take",
            "checkerboard",
            "name=\"tint\"",
        ],
    );
}
