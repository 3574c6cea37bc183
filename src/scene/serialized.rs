//! Mitsuba's `.serialized` mesh format (versions 3 and 4, what Mitsuba 0.5,
//! 0.6 and 3's exporters write), read as a hostile file.
//!
//! # `<shape type="serialized">`
//!
//! | Parameter | Type | Default | Meaning |
//! |---|---|---|---|
//! | `filename` | string (required) | | the `.serialized` file |
//! | `shape_index` | integer | 0 | which mesh of a multi-mesh file |
//! | `face_normals` | boolean | `false` | ignore the stored normals: flat shading |
//! | `flip_normals` | boolean | `false` | the front side is the other one |
//! | `to_world` | transform | identity | placement |
//!
//! # Layout (Mitsuba 3's `src/shapes/serialized.cpp`)
//!
//! Little-endian. Each mesh is an uncompressed header, `u16` magic `0x041C`
//! and `u16` version (3 or 4), then a zlib stream holding: `u32` flags
//! (`0x1` normals, `0x2` texture coordinates, `0x8` vertex colours, `0x2000`
//! double precision), for version 4 a NUL-terminated name, `u64` vertex count
//! `V`, `u64` triangle count `F`, then `3V` positions, `3V` normals, `2V` uvs
//! and `3V` colours (those present, as f32 or f64), then `3F` `u32` indices.
//! Meshes are concatenated; the file ends with the offset of each (`u64` for
//! version 4, `u32` for 3) and a `u32` count, read for `shape_index > 0`.
//! Texture coordinates are used as stored (no flip, unlike OBJ).
//!
//! # Checks
//!
//! Before anything is allocated from a count in the file, the counts are
//! bounded: the data they declare must fit in what the rest of the file can
//! inflate to (zlib expands at most 1032:1) and indices are 32-bit. Data are
//! then read incrementally, so memory follows what actually decompresses. A
//! truncated stream, an out-of-range index, a non-finite value, a bad magic
//! or version, or a `shape_index` past the end is an error naming the file.
//! Version 5 (Mitsuba's newest packed layout) is refused by name.

use std::io::Read;
use std::path::Path;

use glam::{Vec2, Vec3};

use super::{SceneError, TriangleMesh};

const MAGIC: u16 = 0x041C;
const HAS_NORMALS: u32 = 0x0001;
const HAS_TEXCOORDS: u32 = 0x0002;
const HAS_COLORS: u32 = 0x0008;
const DOUBLE_PRECISION: u32 = 0x2000;
/// The most a zlib stream inflates per input byte (deflate's limit, 1032:1).
const MAX_INFLATE_RATIO: u64 = 1032;
/// Longest mesh name accepted (bytes).
const MAX_NAME: usize = 1 << 16;

fn err(path: &Path, message: impl Into<String>) -> SceneError {
    SceneError {
        file: Some(path.to_path_buf()),
        line: None,
        column: None,
        message: format!("serialized mesh: {}", message.into()),
    }
}

fn u16_at(b: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes(b.get(at..at + 2)?.try_into().ok()?))
}
fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
}
fn u64_at(b: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_le_bytes(b.get(at..at + 8)?.try_into().ok()?))
}

/// Read `.serialized` file `path`, mesh `shape_index`.
pub fn load_serialized(path: &Path, shape_index: i64) -> Result<TriangleMesh, SceneError> {
    let bytes = crate::memory::read_regular_file(path)
        .map_err(|e| err(path, format!("cannot read file: {e}")))?;
    parse_serialized(&bytes, path, shape_index)
}

/// Parse the bytes of a `.serialized` file (see the module documentation).
pub fn parse_serialized(
    bytes: &[u8],
    path: &Path,
    shape_index: i64,
) -> Result<TriangleMesh, SceneError> {
    let (magic, version) = match (u16_at(bytes, 0), u16_at(bytes, 2)) {
        (Some(m), Some(v)) => (m, v),
        _ => return Err(err(path, "file is shorter than its 4-byte header")),
    };
    if magic != MAGIC {
        return Err(err(
            path,
            format!("bad magic 0x{magic:04X} (expected 0x041C): not a Mitsuba .serialized file"),
        ));
    }
    match version {
        3 | 4 => {}
        5 => {
            return Err(err(
                path,
                "version 5 (Mitsuba's packed layout) is not supported; versions 3 and 4 are",
            ))
        }
        v => {
            return Err(err(
                path,
                format!("unsupported version {v} (supported: 3, 4)"),
            ))
        }
    }
    if shape_index < 0 {
        return Err(err(
            path,
            format!("shape_index must be non-negative, got {shape_index}"),
        ));
    }
    let start = if shape_index == 0 {
        0
    } else {
        let n = bytes.len();
        let count = n
            .checked_sub(4)
            .and_then(|at| u32_at(bytes, at))
            .ok_or_else(|| err(path, "file too short for its mesh dictionary"))?;
        if shape_index >= count as i64 {
            return Err(err(
                path,
                format!(
                    "shape_index {shape_index} is out of range: the file holds {count} mesh(es)"
                ),
            ));
        }
        let k = (count as i64 - shape_index) as usize;
        let offset = if version == 4 {
            n.checked_sub(4 + 8 * k).and_then(|at| u64_at(bytes, at))
        } else {
            n.checked_sub(4 + 4 * k)
                .and_then(|at| u32_at(bytes, at))
                .map(u64::from)
        }
        .ok_or_else(|| err(path, "mesh dictionary runs past the start of the file"))?;
        let offset = usize::try_from(offset)
            .ok()
            .filter(|&o| o.checked_add(4).is_some_and(|e| e <= n))
            .ok_or_else(|| {
                err(
                    path,
                    format!("mesh {shape_index} starts at offset {offset}, past the end of the file ({n} bytes)"),
                )
            })?;
        if u16_at(bytes, offset) != Some(MAGIC) || u16_at(bytes, offset + 2) != Some(version) {
            return Err(err(
                path,
                format!("mesh {shape_index} at offset {offset} does not start with the header"),
            ));
        }
        offset
    };
    let compressed = &bytes[start + 4..];
    let mut z = flate2::read::ZlibDecoder::new(compressed);
    let what = |e: std::io::Error, part: &str| {
        err(
            path,
            format!("mesh {shape_index}: truncated or corrupt zlib data while reading {part}: {e}"),
        )
    };
    let mut word = [0u8; 8];
    z.read_exact(&mut word[..4])
        .map_err(|e| what(e, "the flags"))?;
    let flags = u32::from_le_bytes(word[..4].try_into().unwrap());
    if version == 4 {
        // NUL-terminated name, bounded.
        let mut b = [0u8; 1];
        let mut len = 0;
        loop {
            z.read_exact(&mut b).map_err(|e| what(e, "the name"))?;
            if b[0] == 0 {
                break;
            }
            len += 1;
            if len > MAX_NAME {
                return Err(err(
                    path,
                    format!("mesh {shape_index}: name longer than {MAX_NAME} bytes"),
                ));
            }
        }
    }
    z.read_exact(&mut word)
        .map_err(|e| what(e, "the vertex count"))?;
    let nv = u64::from_le_bytes(word);
    z.read_exact(&mut word)
        .map_err(|e| what(e, "the triangle count"))?;
    let nf = u64::from_le_bytes(word);
    let real = if flags & DOUBLE_PRECISION != 0 {
        8u64
    } else {
        4
    };
    let per_vertex = 3
        + if flags & HAS_NORMALS != 0 { 3 } else { 0 }
        + if flags & HAS_TEXCOORDS != 0 { 2 } else { 0 }
        + if flags & HAS_COLORS != 0 { 3 } else { 0 };
    if nv > u32::MAX as u64 || nf > u32::MAX as u64 {
        return Err(err(
            path,
            format!("mesh {shape_index}: {nv} vertices and {nf} triangles exceed 32-bit indices"),
        ));
    }
    let need = nv * per_vertex * real + nf * 12;
    let can = compressed.len() as u64 * MAX_INFLATE_RATIO;
    if need > can {
        return Err(err(
            path,
            format!(
                "mesh {shape_index} declares {nv} vertices and {nf} triangles ({need} bytes), more than its {} compressed bytes can hold",
                compressed.len()
            ),
        ));
    }
    let mut read_reals = |count: u64, part: &str| -> Result<Vec<f32>, SceneError> {
        let nbytes = count * real;
        let mut buf = Vec::new();
        (&mut z)
            .take(nbytes)
            .read_to_end(&mut buf)
            .map_err(|e| what(e, part))?;
        if buf.len() as u64 != nbytes {
            return Err(err(
                path,
                format!(
                    "mesh {shape_index}: truncated: {part} needs {nbytes} bytes, found {}",
                    buf.len()
                ),
            ));
        }
        let v: Vec<f32> = if real == 8 {
            buf.chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().unwrap()) as f32)
                .collect()
        } else {
            buf.chunks_exact(4)
                .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
                .collect()
        };
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(err(
                path,
                format!("mesh {shape_index}: {part}: value {i} is not finite (or overflows f32)"),
            ));
        }
        Ok(v)
    };
    let pos = read_reals(3 * nv, "the positions")?;
    let normals = if flags & HAS_NORMALS != 0 {
        Some(read_reals(3 * nv, "the normals")?)
    } else {
        None
    };
    let uvs = if flags & HAS_TEXCOORDS != 0 {
        Some(read_reals(2 * nv, "the texture coordinates")?)
    } else {
        None
    };
    if flags & HAS_COLORS != 0 {
        read_reals(3 * nv, "the vertex colours")?;
    }
    let mut ib = Vec::new();
    (&mut z)
        .take(nf * 12)
        .read_to_end(&mut ib)
        .map_err(|e| what(e, "the indices"))?;
    if ib.len() as u64 != nf * 12 {
        return Err(err(
            path,
            format!(
                "mesh {shape_index}: truncated: the indices need {} bytes, found {}",
                nf * 12,
                ib.len()
            ),
        ));
    }
    let mut indices = Vec::with_capacity(nf as usize);
    for (f, c) in ib.chunks_exact(12).enumerate() {
        let t = [
            u32::from_le_bytes(c[0..4].try_into().unwrap()),
            u32::from_le_bytes(c[4..8].try_into().unwrap()),
            u32::from_le_bytes(c[8..12].try_into().unwrap()),
        ];
        if let Some(&bad) = t.iter().find(|&&i| i as u64 >= nv) {
            return Err(err(
                path,
                format!(
                    "mesh {shape_index}: triangle {f} refers to vertex {bad}, but there are {nv}"
                ),
            ));
        }
        indices.push(t);
    }
    let v3 = |v: &[f32]| -> Vec<Vec3> { v.chunks_exact(3).map(Vec3::from_slice).collect() };
    Ok(TriangleMesh {
        positions: v3(&pos),
        normals: normals.as_deref().map(v3),
        uvs: uvs.map(|u| u.chunks_exact(2).map(Vec2::from_slice).collect()),
        indices,
    })
}
