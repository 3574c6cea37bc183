//! Mesh files parsed in parallel before the build ([`decode_meshes`]).

use std::collections::HashMap;
use std::path::PathBuf;

use rayon::prelude::*;

use super::super::super::mesh_io::{self, PlyAttribute};
use super::super::super::{serialized, SceneError, TriangleMesh};
use super::super::link::Parsed;
use super::super::parse::{PValue, Tag};

/// How a mesh file is read: OBJ (with `flip_tex_coords`), PLY, or shape
/// `shape_index` of a `.serialized` file.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
pub(in crate::scene::xml) enum MeshRead {
    /// Wavefront OBJ; the flag is `flip_tex_coords`.
    Obj(bool),
    /// Stanford PLY, with its extra vertex and face attributes.
    Ply,
    /// Mitsuba's serialized format; the shape index.
    Serialized(i64),
}

/// A parsed mesh file with its PLY attributes (empty for other formats).
pub(in crate::scene::xml) type ParsedMesh = Result<(TriangleMesh, Vec<PlyAttribute>), SceneError>;

/// Meshes parsed before the build: (resolved path, how) -> the parser's
/// result and how many shapes read it.
pub(in crate::scene::xml) type Meshes = HashMap<(PathBuf, MeshRead), (ParsedMesh, usize)>;

/// Parses, in parallel (one file per rayon task), the mesh file of every
/// `obj`/`ply`/`serialized` shape whose `filename` (and `flip_tex_coords` /
/// `shape_index`) are plain values of the right type. The build takes the
/// results in document order and checks every parameter as before; a file
/// that cannot be read is left to the build, which reports it at the
/// shape's line, and the parsers' messages are the same word for word.
pub(in crate::scene::xml) fn decode_meshes(p: &Parsed) -> Meshes {
    let mut wanted: HashMap<(PathBuf, MeshRead), usize> = HashMap::new();
    for obj in &p.objects {
        if obj.tag != Tag::Shape {
            continue;
        }
        let prop = |name: &str| obj.props.iter().find(|q| q.name == name).map(|q| &q.value);
        let how = match obj.kind.as_str() {
            "obj" => match prop("flip_tex_coords") {
                None => MeshRead::Obj(true),
                Some(PValue::Boolean(b)) => MeshRead::Obj(*b),
                Some(_) => continue,
            },
            "ply" => MeshRead::Ply,
            "serialized" => match prop("shape_index") {
                None => MeshRead::Serialized(0),
                Some(PValue::Integer(k)) => MeshRead::Serialized(*k),
                Some(_) => continue,
            },
            _ => continue,
        };
        let Some(PValue::Str(filename)) = prop("filename") else {
            continue;
        };
        *wanted.entry((p.resolve(filename), how)).or_default() += 1;
    }
    let keys: Vec<((PathBuf, MeshRead), usize)> = wanted.into_iter().collect();
    keys.into_par_iter()
        .filter_map(|((path, how), n)| {
            let bytes = crate::memory::read_regular_file(&path).ok()?;
            let parsed = parse_mesh(&bytes, &path, how);
            Some(((path, how), (parsed, n)))
        })
        .collect()
}

/// One mesh file's bytes through its parser.
pub(in crate::scene::xml) fn parse_mesh(
    bytes: &[u8],
    path: &std::path::Path,
    how: MeshRead,
) -> ParsedMesh {
    match how {
        MeshRead::Serialized(k) => {
            serialized::parse_serialized(bytes, path, k).map(|m| (m, Vec::new()))
        }
        MeshRead::Ply => mesh_io::parse_ply_attributes(bytes, path),
        MeshRead::Obj(flip) => mesh_io::parse_obj(bytes, path, flip).map(|m| (m, Vec::new())),
    }
}
