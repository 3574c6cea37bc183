//! The XML side of issue 9's shapes and textures: `serialized` against an OBJ
//! of the same mesh (`tests/serialized/make_serialized.py` wrote both; Mitsuba
//! 3.9.1 reads the file as 4 + 2 triangles with areas 2.366 and 4, and
//! `two_v3.serialized` as the same two meshes in the other order),
//! hostile `.serialized` files, `cylinder`, `shapegroup` + `instance`
//! (shared geometry, images equal to flattened copies), `checkerboard` and
//! bitmap `to_uv`.

mod common;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use caustica::scene::serialized::parse_serialized;
use caustica::scene::texture::Texture;
use caustica::scene::{load_scene, load_scene_str, Bsdf, Geometry, Scene};
use common::*;
use glam::{Vec2, Vec3};

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/serialized")
}

/// Write `body` as a scene file in `dir` and load it.
fn load_in(dir: &Path, name: &str, body: &str) -> Result<Scene, caustica::scene::SceneError> {
    let path = dir.join(name);
    std::fs::write(&path, format!("<scene version=\"3.0.0\">{body}</scene>")).unwrap();
    let r = load_scene(&path, &[]);
    let _ = std::fs::remove_file(&path);
    r
}

fn mesh(s: &Scene, i: usize) -> &caustica::scene::TriangleMesh {
    match &s.shapes[i].geometry {
        Geometry::Mesh(m) => m,
        g => panic!("not a mesh: {g:?}"),
    }
}

#[test]
fn serialized_matches_the_obj_of_the_same_mesh() {
    let s = load_in(
        &dir(),
        "t1.xml",
        r#"<shape type="serialized"><string name="filename" value="two.serialized"/>
             <integer name="shape_index" value="1"/></shape>
           <shape type="obj"><string name="filename" value="mesh1.obj"/></shape>
           <shape type="serialized"><string name="filename" value="two.serialized"/></shape>
           <shape type="serialized"><string name="filename" value="two_v3.serialized"/></shape>
           <shape type="serialized"><string name="filename" value="two_v3.serialized"/>
             <integer name="shape_index" value="1"/></shape>
           <shape type="serialized"><string name="filename" value="two.serialized"/>
             <integer name="shape_index" value="1"/><boolean name="face_normals" value="true"/></shape>"#,
    )
    .unwrap();
    // Version 3 (no name, u32 dictionary), meshes in the other order.
    assert_eq!(mesh(&s, 3).positions, mesh(&s, 0).positions);
    assert_eq!(mesh(&s, 3).indices, mesh(&s, 0).indices);
    assert_eq!(mesh(&s, 3).normals, mesh(&s, 0).normals);
    assert_eq!(mesh(&s, 4).positions, mesh(&s, 2).positions);
    assert_eq!(mesh(&s, 4).indices, mesh(&s, 2).indices);
    // face_normals drops the stored normals (flat shading).
    assert!(mesh(&s, 5).normals.is_none());
    assert!(mesh(&s, 0).normals.is_some());
    let (a, b) = (mesh(&s, 0), mesh(&s, 1));
    assert_eq!(a.indices, b.indices);
    assert_eq!(a.positions, b.positions);
    assert_eq!(a.normals, b.normals);
    // Both end up with Mitsuba's uv (the OBJ stores 1 - v and is flipped).
    for (x, y) in a.uvs.as_ref().unwrap().iter().zip(b.uvs.as_ref().unwrap()) {
        assert!((*x - *y).length() < 1e-6, "{x} vs {y}");
    }
    // Mesh 0: the tetrahedron, area 1.5 + sqrt(3)/2 = 2.366 (Mitsuba's).
    let t = mesh(&s, 2);
    assert_eq!((t.positions.len(), t.indices.len()), (4, 4));
    let area: f32 = t
        .indices
        .iter()
        .map(|f| {
            let p = f.map(|i| t.positions[i as usize]);
            0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length()
        })
        .sum();
    assert!((area - 2.366_025_4).abs() < 1e-5, "{area}");
}

#[test]
fn hostile_serialized_files_are_clear_errors() {
    let good = std::fs::read(dir().join("two.serialized")).unwrap();
    let p = Path::new("x.serialized");
    let e = |b: &[u8], k: i64| parse_serialized(b, p, k).unwrap_err().message;
    // Truncated anywhere: an error, never a panic.
    for n in 0..good.len() {
        let cut = &good[..n];
        for k in [0, 1] {
            if let Ok(m) = parse_serialized(cut, p, k) {
                // Cutting only the dictionary leaves mesh 0 readable.
                assert_eq!((k, m.indices.len()), (0, 4), "cut at {n}");
            }
        }
    }
    assert!(
        e(&good[..30], 0).contains("truncated or corrupt"),
        "{}",
        e(&good[..30], 0)
    );
    assert!(e(&good, 2).contains("out of range"));
    assert!(e(&good, -1).contains("non-negative"));
    assert!(e(b"\x1c\x05\x04\x00", 0).contains("magic"));
    assert!(e(b"\x1c\x04\x05\x00", 0).contains("version 5"));
    // A header that declares 2^31 vertices in a 60-byte stream: refused
    // before anything is allocated.
    let mut body = Vec::new();
    body.extend_from_slice(&0x1000u32.to_le_bytes());
    body.push(0);
    body.extend_from_slice(&(1u64 << 31).to_le_bytes());
    body.extend_from_slice(&1u64.to_le_bytes());
    let z = {
        use std::io::Write;
        let mut w = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
        w.write_all(&body).unwrap();
        w.finish().unwrap()
    };
    let mut file = vec![0x1c, 0x04, 0x04, 0x00];
    file.extend_from_slice(&z);
    let m = e(&file, 0);
    assert!(
        m.contains("more than its") && m.contains("compressed bytes"),
        "{m}"
    );
    // An index past the vertex count.
    let mut body = Vec::new();
    body.extend_from_slice(&0x1000u32.to_le_bytes());
    body.push(0);
    body.extend_from_slice(&3u64.to_le_bytes());
    body.extend_from_slice(&1u64.to_le_bytes());
    for v in [0f32, 0., 0., 1., 0., 0., 0., 1., 0.] {
        body.extend_from_slice(&v.to_le_bytes());
    }
    for i in [0u32, 1, 7] {
        body.extend_from_slice(&i.to_le_bytes());
    }
    let z = {
        use std::io::Write;
        let mut w = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
        w.write_all(&body).unwrap();
        w.finish().unwrap()
    };
    let mut file = vec![0x1c, 0x04, 0x04, 0x00];
    file.extend_from_slice(&z);
    assert!(e(&file, 0).contains("refers to vertex 7"));
    // Through the XML loader the message names the file and the shape.
    let err = load_in(
        &dir(),
        "t2.xml",
        r#"<shape type="serialized"><string name="filename" value="two.serialized"/>
             <integer name="shape_index" value="5"/></shape>"#,
    )
    .unwrap_err();
    let s = err.to_string();
    assert!(
        s.contains("two.serialized") && s.contains("out of range"),
        "{s}"
    );
}

const GROUP: &str = r#"
    <bsdf type="diffuse" id="red"><rgb name="reflectance" value="0.8, 0.1, 0.1"/></bsdf>
    <shape type="shapegroup" id="g">
        <shape type="sphere"><float name="radius" value="0.3"/><ref id="red"/></shape>
        <shape type="cylinder"><float name="radius" value="0.1"/>
            <point name="p0" x="0" y="0" z="-0.6"/><point name="p1" x="0" y="0" z="0.6"/>
            <boolean name="flip_normals" value="true"/></shape>
    </shape>
"#;

fn instances(places: &[(f32, f32)]) -> String {
    places
        .iter()
        .map(|(x, y)| {
            format!(
                r#"<shape type="instance"><ref id="g"/><transform name="to_world">
                     <rotate x="1" angle="30"/><translate x="{x}" y="{y}"/></transform></shape>"#
            )
        })
        .collect()
}

fn flattened(places: &[(f32, f32)]) -> String {
    places
        .iter()
        .map(|(x, y)| {
            let t = format!(
                r#"<transform name="to_world"><rotate x="1" angle="30"/><translate x="{x}" y="{y}"/></transform>"#
            );
            format!(
                r#"<shape type="sphere"><float name="radius" value="0.3"/><ref id="red"/>{t}</shape>
                   <shape type="cylinder"><float name="radius" value="0.1"/>
                     <point name="p0" x="0" y="0" z="-0.6"/><point name="p1" x="0" y="0" z="0.6"/>
                     <boolean name="flip_normals" value="true"/>{t}</shape>"#
            )
        })
        .collect()
}

const VIEW: &str = r#"
    <sensor type="perspective"><float name="fov" value="40"/>
      <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
      <film type="hdrfilm"><integer name="width" value="48"/><integer name="height" value="48"/>
        <rfilter type="box"/></film>
      <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
    </sensor>
    <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
    <integrator type="path"><integer name="max_depth" value="4"/></integrator>
"#;

#[test]
fn instances_share_geometry_and_render_as_flattened_copies() {
    let places = [(-1.0, 0.0), (0.0, 0.5), (1.0, -0.4)];
    let si = load_scene_str(
        &format!(
            "<scene version=\"3.0.0\">{VIEW}{GROUP}{}</scene>",
            instances(&places)
        ),
        Path::new("."),
        &[],
    )
    .unwrap();
    let sf = load_scene_str(
        &format!(
            "<scene version=\"3.0.0\">{VIEW}{GROUP}{}</scene>",
            flattened(&places)
        ),
        Path::new("."),
        &[],
    )
    .unwrap();
    assert_eq!(si.shapes.len(), 6);
    assert_eq!(sf.shapes.len(), 6);
    // One sphere and one cylinder in memory for three instances each.
    let child = |k: usize| match &si.shapes[k].geometry {
        Geometry::Instance(i) => i.child.clone(),
        g => panic!("{g:?}"),
    };
    assert!(Arc::ptr_eq(&child(0), &child(2)) && Arc::ptr_eq(&child(0), &child(4)));
    assert!(Arc::ptr_eq(&child(1), &child(3)));
    // Three instances and the clone held here.
    assert_eq!(Arc::strong_count(&child(1)), 3 + 1);
    // BSDFs and flip_normals follow the group's shapes.
    assert!(matches!(si.bsdfs[si.shapes[0].bsdf], Bsdf::Diffuse(_)));
    assert!(si.shapes[1].flip_normals && !si.shapes[0].flip_normals);
    for backend in backends() {
        let (a, _) = render_image(&si, backend, 4, 9);
        let (b, _) = render_image(&sf, backend, 4, 9);
        // Same paths through the same surfaces up to f32 rounding of the
        // transforms: pixel values agree to 1e-3 except where a path's
        // branch flips at an edge (allowed in at most 0.5% of the pixels).
        let av: Vec<f32> = a.pixels.iter().flatten().copied().collect();
        let bv: Vec<f32> = b.pixels.iter().flatten().copied().collect();
        let n = av.len();
        let bad = av
            .iter()
            .zip(&bv)
            .filter(|(x, y)| (**x - **y).abs() > 1e-3 * (1.0 + x.abs()))
            .count();
        assert!(bad * 200 <= n, "{backend:?}: {bad} of {n} values differ");
        let (ma, mb) = (
            av.iter().map(|v| *v as f64).sum::<f64>(),
            bv.iter().map(|v| *v as f64).sum::<f64>(),
        );
        assert!((ma - mb).abs() < 1e-3 * ma, "{ma} vs {mb}");
    }
}

#[test]
fn instance_errors_are_clear() {
    let e = |body: &str| {
        load_scene_str(
            &format!("<scene version=\"3.0.0\">{body}</scene>"),
            Path::new("."),
            &[],
        )
        .unwrap_err()
        .to_string()
    };
    let m = e(r#"<shape type="instance"><ref id="nothing"/></shape>"#);
    assert!(m.contains("unknown id \"nothing\""), "{m}");
    let m = e(r#"<shape type="instance"/>"#);
    assert!(m.contains("needs a <ref"), "{m}");
    let m = e(r#"<bsdf type="diffuse" id="b"/><shape type="instance"><ref id="b"/></shape>"#);
    assert!(m.contains("to a shapegroup"), "{m}");
    let m = e(
        r#"<shape type="shapegroup" id="g"><shape type="sphere"><emitter type="area"/></shape></shape>"#,
    );
    assert!(m.contains("cannot carry an emitter"), "{m}");
    let m = e(r#"<shape type="shapegroup" id="g"><shape type="shapegroup" id="h"/></shape>"#);
    assert!(m.contains("nested instancing"), "{m}");
    let m = e(
        r#"<shape type="cylinder"><emitter type="area"/><transform name="to_world"><scale x="2"/></transform></shape>"#,
    );
    assert!(m.contains("similarity"), "{m}");
    let m = e(r#"<shape type="cylinder"><point name="p1" x="0" y="0" z="0"/></shape>"#);
    assert!(m.contains("p0 != p1"), "{m}");
    assert!(m.contains(":1:"), "position in the message: {m}");
}

#[test]
fn checkerboard_and_to_uv_from_xml() {
    let tex = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/textures");
    let s = load_in(
        &tex,
        "t3.xml",
        r#"<bsdf type="diffuse" id="a"><texture type="checkerboard" name="reflectance">
              <rgb name="color0" value="0.9, 0.5, 0.1"/>
              <texture type="bitmap" name="color1"><string name="filename" value="tex4x3.png"/>
                 <string name="filter_type" value="nearest"/>
                 <transform name="to_uv"><scale x="2"/></transform></texture>
              <transform name="to_uv"><translate x="0.5"/></transform>
           </texture></bsdf>
           <shape type="rectangle"><ref id="a"/></shape>"#,
    )
    .unwrap();
    let Bsdf::Diffuse(d) = &s.bsdfs[0] else {
        panic!()
    };
    let Texture::Checkerboard(c) = &d.reflectance else {
        panic!("{:?}", d.reflectance)
    };
    // translate 0.5: (0.1, 0.1) -> (0.6, 0.1): color1.
    assert!(!c.is_color0(Vec2::new(0.1, 0.1)));
    assert_eq!(c.color0.eval_uv(Vec2::ZERO), Vec3::new(0.9, 0.5, 0.1));
    let Texture::Bitmap(b) = &c.color1 else {
        panic!()
    };
    assert_eq!(
        b.to_uv.transform_point2(Vec2::new(0.3, 0.4)),
        Vec2::new(0.6, 0.4)
    );
    let m = load_scene_str(
        r#"<scene version="3.0.0"><bsdf type="diffuse"><texture type="checkerboard" name="reflectance">
             <rgb name="color3" value="1"/></texture></bsdf></scene>"#,
        Path::new("."),
        &[],
    )
    .unwrap_err()
    .to_string();
    assert!(m.contains("color3"), "{m}");
}
