//! Tests of the mesh readers.

use super::*;
use crate::scene::builtin;
use glam::Vec2;

fn p() -> &'static Path {
    Path::new("test.ply")
}

#[test]
fn ply_round_trip_all_formats() {
    let mut mesh = builtin::cube();
    mesh.positions[3] = Vec3::new(-1.0, 1.0, 0.25);
    for f in [
        PlyFormat::Ascii,
        PlyFormat::BinaryLittleEndian,
        PlyFormat::BinaryBigEndian,
    ] {
        let bytes = write_ply(&mesh, f);
        let back = parse_ply(&bytes, p()).unwrap_or_else(|e| panic!("{f:?}: {e}"));
        assert_eq!(back.positions, mesh.positions, "{f:?}");
        assert_eq!(back.normals, mesh.normals, "{f:?}");
        assert_eq!(back.uvs, mesh.uvs, "{f:?}");
        assert_eq!(back.indices, mesh.indices, "{f:?}");
    }
}

#[test]
fn ply_quads_become_fans_and_alt_names() {
    let text = "ply\r\nformat ascii 1.0\r\nelement vertex 5\r\nproperty double x\r\nproperty double y\r\nproperty double z\r\nproperty float s\r\nproperty float t\r\nelement face 1\r\nproperty list uint int vertex_index\r\nelement other 1\r\nproperty list uchar float junk\r\nend_header\r\n\
        0 0 0 0 0\n1 0 0 1 0\n1 1 0 1 1\n0 1 0 0 1\n0.5 1.5 0 0.5 1\n5 0 1 2 4 3\n2 1.5 2.5\n";
    let m = parse_ply(text.as_bytes(), p()).unwrap();
    assert_eq!(m.indices, vec![[0, 1, 2], [0, 2, 4], [0, 4, 3]]);
    assert_eq!(m.uvs.as_ref().unwrap()[1], Vec2::new(1.0, 0.0));
    assert!(m.normals.is_none());
}

#[test]
fn ply_bad_inputs_are_errors() {
    let good = write_ply(&builtin::rectangle(), PlyFormat::BinaryLittleEndian);
    // Every truncation is an error, never a panic.
    for cut in 0..good.len() {
        assert!(parse_ply(&good[..cut], p()).is_err(), "cut at {cut}");
    }
    let good_ascii = write_ply(&builtin::rectangle(), PlyFormat::Ascii);
    let text = String::from_utf8(good_ascii.clone()).unwrap();
    let body = text.find("end_header\n").unwrap() + 11;
    for cut in 0..body + 20 {
        assert!(
            parse_ply(&good_ascii[..cut], p()).is_err(),
            "ascii cut at {cut}"
        );
    }
    let huge = b"ply\nformat binary_little_endian 1.0\nelement vertex 2147483648\nproperty float x\nproperty float y\nproperty float z\nend_header\n\0\0\0\0";
    let e = parse_ply(huge, p()).unwrap_err();
    assert!(e.message.contains("2147483648"), "{e}");
    // Garbage after a valid magic line.
    for junk in [
        &b"ply\n\xff\xfe\n"[..],
        b"ply\nformat ascii 2.0\nend_header\n",
        b"plyx",
    ] {
        assert!(parse_ply(junk, p()).is_err());
    }
}

#[test]
fn ply_index_and_nan_checks() {
    let hdr = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
    let e = parse_ply(
        format!("{hdr}0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n").as_bytes(),
        p(),
    )
    .unwrap_err();
    assert!(e.message.contains("refers to vertex 3"), "{e}");
    let e = parse_ply(
        format!("{hdr}0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n").as_bytes(),
        p(),
    )
    .unwrap_err();
    assert!(
        e.message.contains("vertex 1") && e.message.contains("non-finite"),
        "{e}"
    );
    let e = parse_ply(
        format!("{hdr}0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n").as_bytes(),
        p(),
    )
    .unwrap_err();
    assert!(e.message.contains("-1"), "{e}");
}

#[test]
fn obj_loading() {
    let text = b"# a quad and a triangle\nmtllib nowhere.mtl\no thing\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\ng part\nusemtl red\nf 1/1/1 2/2/1 3/3/1 4/4/1\nl 1 2\nf -4/-4/1 -3/-3/1 -1/-1/1\n";
    let m = parse_obj(text, Path::new("t.obj"), true).unwrap();
    assert_eq!(m.indices.len(), 3);
    assert_eq!(m.positions.len(), 4);
    assert!(m.normals.as_ref().unwrap().iter().all(|n| *n == Vec3::Z));
    // flip_tex_coords: vt (1, 0) becomes (1, 1).
    let i = m.positions.iter().position(|p| *p == Vec3::X).unwrap();
    assert_eq!(m.uvs.as_ref().unwrap()[i], Vec2::new(1.0, 1.0));
    for t in &m.indices {
        let [a, b, c] = t.map(|i| m.positions[i as usize]);
        assert!((b - a).cross(c - a).z > 0.0);
    }
    let m = parse_obj(
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        Path::new("t.obj"),
        true,
    )
    .unwrap();
    assert!(m.normals.is_none() && m.uvs.is_none());
}

#[test]
fn obj_bad_inputs() {
    let path = Path::new("bad.obj");
    let e = parse_obj(b"v 0 0 0\nv 1 0 0\nf 1 2 3\n", path, true).unwrap_err();
    assert!(e.message.contains("vertex 3") && e.line == Some(3), "{e}");
    let e = parse_obj(b"v 0 0 0\nv 1 inf 0\nv 0 1 0\nf 1 2 3\n", path, true).unwrap_err();
    assert!(e.message.contains("non-finite") && e.line == Some(2), "{e}");
    for bad in [
        &b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2/1 3/1\n"[..],
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -9223372036854775808\n",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1//99999999999999999 2 3\n",
        b"v 0 0\n",
        b"v 0 0 0\nf 1/2/3/4 1 1\n",
        b"\xff\xfe",
    ] {
        assert!(parse_obj(bad, path, true).is_err());
    }
}

#[test]
fn finish_mesh_drops_degenerates_and_computes_normals() {
    let mesh = TriangleMesh {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(2.0, 0.0, 0.0)],
        normals: None,
        uvs: None,
        indices: vec![[0, 1, 2], [0, 1, 3]],
    };
    let (m, dropped) = finish_mesh(mesh.clone(), true).unwrap();
    assert_eq!(dropped, 1);
    assert_eq!(m.indices, vec![[0, 1, 2]]);
    assert_eq!(m.normals.as_ref().unwrap()[0], Vec3::Z);
    let all_bad = TriangleMesh {
        indices: vec![[0, 1, 3], [1, 1, 2]],
        ..mesh
    };
    let e = finish_mesh(all_bad, true).unwrap_err();
    assert!(e.contains("no triangle with non-zero area"), "{e}");
}

#[test]
fn angle_weighted_normals_of_a_cube_corner() {
    // A cube without normals: each corner's normal is the normalised sum
    // of the three face normals (equal angles of 90 degrees).
    let mut c = builtin::cube();
    c.normals = None;
    let mut positions: Vec<Vec3> = Vec::new();
    let mut remap = Vec::new();
    for p in &c.positions {
        let i = positions.iter().position(|q| q == p).unwrap_or_else(|| {
            positions.push(*p);
            positions.len() - 1
        });
        remap.push(i as u32);
    }
    let idx: Vec<[u32; 3]> = c
        .indices
        .iter()
        .map(|t| t.map(|i| remap[i as usize]))
        .collect();
    let ns = vertex_normals(&positions, &idx);
    for (p, n) in positions.iter().zip(ns) {
        assert!(n.abs_diff_eq(p.normalize(), 1e-5), "{p} {n}");
    }
}
