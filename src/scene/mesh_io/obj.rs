//! Wavefront OBJ reader (text checked line by line here, then handed to
//! `tobj`). See the parent module for the rules both readers follow.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

use glam::{Vec2, Vec3};

use super::{check_finite, mesh_err};
use crate::scene::{SceneError, TriangleMesh};

/// Read an OBJ file (all objects and groups merged into one mesh, polygons
/// triangulated as fans). `flip_tex_coords` is Mitsuba's parameter of that
/// name (default true there): `v -> 1 - v`.
pub fn load_obj(path: &Path, flip_tex_coords: bool) -> Result<TriangleMesh, SceneError> {
    let bytes = crate::memory::read_regular_file(path)
        .map_err(|e| mesh_err(path, None, format!("cannot read OBJ file: {e}")))?;
    parse_obj(&bytes, path, flip_tex_coords)
}

/// The first `N` words as numbers, each also copied (as written, after a
/// space) to `text`: `tobj` parses the same words with the same `f32`
/// parser, so it reads exactly these values (no re-formatting needed).
fn parse_floats<const N: usize>(
    words: &mut std::str::SplitWhitespace<'_>,
    text: &mut String,
) -> Option<[f32; N]> {
    let mut out = [0.0f32; N];
    for o in out.iter_mut() {
        let w = words.next()?;
        *o = w.parse::<f32>().ok()?;
        text.push(' ');
        text.push_str(w);
    }
    Some(out)
}

/// Parse OBJ text. `path` is only used in messages.
///
/// Mitsuba's OBJ reader understands `v`, `vt`, `vn` and `f` and ignores
/// everything else (objects, groups, materials, lines, points); so does this.
/// The lines are checked here (numbers, finiteness, index ranges, with line
/// numbers in the messages) and the sanitised text is handed to `tobj`,
/// which de-duplicates `v/vt/vn` triples into single-index vertices and
/// triangulates.
pub fn parse_obj(
    bytes: &[u8],
    path: &Path,
    flip_tex_coords: bool,
) -> Result<TriangleMesh, SceneError> {
    let text = std::str::from_utf8(bytes)
        .map_err(|e| mesh_err(path, None, format!("OBJ file is not valid UTF-8: {e}")))?;
    let mut clean = String::with_capacity(text.len().min(1 << 30));
    let (mut nv, mut nvt, mut nvn) = (0i64, 0i64, 0i64);
    for (i, line) in text.lines().enumerate() {
        let lineno = u32::try_from(i + 1).unwrap_or(u32::MAX);
        let mut words = line.split_whitespace();
        let Some(kw) = words.next() else { continue };
        match kw {
            "v" => {
                clean.push('v');
                let p = parse_floats::<3>(&mut words, &mut clean).ok_or_else(|| {
                    mesh_err(
                        path,
                        Some(lineno),
                        format!("could not parse vertex position \"{line}\""),
                    )
                })?;
                if p.iter().any(|c| !c.is_finite()) {
                    return Err(mesh_err(
                        path,
                        Some(lineno),
                        format!(
                            "vertex {} has a non-finite coordinate ({}, {}, {})",
                            nv + 1,
                            p[0],
                            p[1],
                            p[2]
                        ),
                    ));
                }
                nv += 1;
                clean.push('\n');
            }
            "vt" => {
                clean.push_str("vt");
                let t = parse_floats::<2>(&mut words, &mut clean).ok_or_else(|| {
                    mesh_err(
                        path,
                        Some(lineno),
                        format!("could not parse texture coordinate \"{line}\""),
                    )
                })?;
                if t.iter().any(|c| !c.is_finite()) {
                    return Err(mesh_err(
                        path,
                        Some(lineno),
                        format!("texture coordinate {} is not finite", nvt + 1),
                    ));
                }
                nvt += 1;
                clean.push('\n');
            }
            "vn" => {
                clean.push_str("vn");
                let n = parse_floats::<3>(&mut words, &mut clean).ok_or_else(|| {
                    mesh_err(
                        path,
                        Some(lineno),
                        format!("could not parse vertex normal \"{line}\""),
                    )
                })?;
                if n.iter().any(|c| !c.is_finite()) {
                    return Err(mesh_err(
                        path,
                        Some(lineno),
                        format!("normal {} is not finite", nvn + 1),
                    ));
                }
                nvn += 1;
                clean.push('\n');
            }
            "f" => {
                let mut out = String::from("f");
                let mut corners = 0;
                for tok in words {
                    let parts: Vec<&str> = tok.split('/').collect();
                    if parts.len() > 3 || parts[0].is_empty() {
                        return Err(mesh_err(
                            path,
                            Some(lineno),
                            format!("malformed face vertex \"{tok}\""),
                        ));
                    }
                    for (k, part) in parts.iter().enumerate() {
                        if part.is_empty() {
                            continue;
                        }
                        let (what, whats, count) = match k {
                            0 => ("vertex", "vertices", nv),
                            1 => ("texture coordinate", "texture coordinates", nvt),
                            _ => ("normal", "normals", nvn),
                        };
                        let idx: i64 = part.parse().map_err(|_| {
                            mesh_err(
                                path,
                                Some(lineno),
                                format!("could not parse face index \"{part}\""),
                            )
                        })?;
                        let ok = (idx > 0 && idx <= count) || (idx < 0 && idx >= -count);
                        if !ok {
                            return Err(mesh_err(
                                path,
                                Some(lineno),
                                format!("face refers to {what} {idx}, but only {count} {whats} are defined before it"),
                            ));
                        }
                    }
                    out.push(' ');
                    out.push_str(tok);
                    corners += 1;
                }
                // Faces with fewer than 3 corners have no area: dropped.
                if corners >= 3 {
                    clean.push_str(&out);
                    clean.push('\n');
                }
            }
            _ => {}
        }
    }

    // `..Default::default()` covers fields behind tobj's optional features.
    #[allow(clippy::needless_update)]
    let opts = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let parsed = catch_unwind(AssertUnwindSafe(|| {
        tobj::load_obj_buf(&mut clean.as_bytes(), &opts, |_| {
            Err(tobj::LoadError::OpenFileFailed)
        })
    }));
    let models = match parsed {
        Ok(Ok((models, _materials))) => models,
        Ok(Err(e)) => return Err(mesh_err(path, None, format!("OBJ parse error: {e}"))),
        Err(_) => return Err(mesh_err(path, None, "OBJ parser failed on this file")),
    };

    let mut mesh = TriangleMesh {
        normals: Some(Vec::new()),
        uvs: Some(Vec::new()),
        ..Default::default()
    };
    for model in &models {
        let m = &model.mesh;
        let base = mesh.positions.len();
        let n = m.positions.len() / 3;
        let base_u32 = u32::try_from(base)
            .map_err(|_| mesh_err(path, None, "OBJ file has more than 2^32 vertices"))?;
        mesh.positions.extend(
            m.positions
                .chunks_exact(3)
                .map(|c| Vec3::new(c[0], c[1], c[2])),
        );
        if m.normals.len() == 3 * n {
            if let Some(ns) = &mut mesh.normals {
                ns.extend(
                    m.normals
                        .chunks_exact(3)
                        .map(|c| Vec3::new(c[0], c[1], c[2])),
                );
            }
        } else {
            mesh.normals = None;
        }
        if m.texcoords.len() == 2 * n {
            if let Some(uv) = &mut mesh.uvs {
                uv.extend(
                    m.texcoords
                        .chunks_exact(2)
                        .map(|c| Vec2::new(c[0], if flip_tex_coords { 1.0 - c[1] } else { c[1] })),
                );
            }
        } else {
            mesh.uvs = None;
        }
        for t in m.indices.chunks_exact(3) {
            let mut tri = [0u32; 3];
            for (k, &i) in t.iter().enumerate() {
                if i as usize >= n {
                    return Err(mesh_err(
                        path,
                        None,
                        format!("face index {i} out of range ({n} vertices)"),
                    ));
                }
                tri[k] = base_u32.saturating_add(i);
            }
            mesh.indices.push(tri);
        }
    }
    if mesh.normals.as_ref().is_some_and(|v| v.is_empty()) {
        mesh.normals = None;
    }
    if mesh.uvs.as_ref().is_some_and(|v| v.is_empty()) {
        mesh.uvs = None;
    }
    check_finite(&mesh, path)?;
    Ok(mesh)
}
