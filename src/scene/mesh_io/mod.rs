//! Mesh files: Wavefront OBJ (through `tobj`) and Stanford PLY (a small
//! reader of our own: ascii, binary_little_endian and binary_big_endian).
//!
//! Both readers treat the file as hostile: they never panic, never allocate
//! from a count in the file before checking that the file is big enough to
//! hold that many elements, reject non-finite vertex data and out-of-range
//! indices, and name the file and the offending vertex or face.
//!
//! [`finish_mesh`] then drops zero-area triangles and computes Mitsuba's
//! angle-weighted vertex normals where the file had none.
//!
//! Layout: [`obj`] and [`ply`] hold the two readers (and the PLY writer);
//! this file the parts both share (errors, validation, normals).

use std::path::Path;

use glam::Vec3;

use super::{SceneError, TriangleMesh};

mod obj;
mod ply;
#[cfg(test)]
mod tests;

pub use obj::{load_obj, parse_obj};
pub use ply::{load_ply, parse_ply, parse_ply_attributes, write_ply, PlyAttribute, PlyFormat};

pub(super) fn mesh_err(path: &Path, line: Option<u32>, message: impl Into<String>) -> SceneError {
    SceneError {
        file: Some(path.to_path_buf()),
        line,
        column: None,
        message: message.into(),
    }
}

// ---------------------------------------------------------------------------
// Validation and normals
// ---------------------------------------------------------------------------

pub(super) fn check_finite(mesh: &TriangleMesh, path: &Path) -> Result<(), SceneError> {
    if let Some(i) = mesh.positions.iter().position(|p| !p.is_finite()) {
        return Err(mesh_err(
            path,
            None,
            format!("vertex {i} has a non-finite position"),
        ));
    }
    Ok(())
}

/// The angle between two unit vectors, accurate near 0 and pi (Mitsuba's
/// `unit_angle`).
fn unit_angle(a: Vec3, b: Vec3) -> f32 {
    if a.dot(b) < 0.0 {
        std::f32::consts::PI - 2.0 * ((a + b).length() * 0.5).min(1.0).asin()
    } else {
        2.0 * ((a - b).length() * 0.5).min(1.0).asin()
    }
}

/// Mitsuba's `recompute_vertex_normals`: face normals weighted by the angle of
/// each face at the vertex (Thürmer and Wüthrich 1998). A vertex whose
/// weighted sum vanishes takes the normal of one of its faces; an unused
/// vertex gets +x (as in Mitsuba).
pub fn vertex_normals(positions: &[Vec3], indices: &[[u32; 3]]) -> Vec<Vec3> {
    let mut acc = vec![Vec3::ZERO; positions.len()];
    let mut fallback = vec![Vec3::ZERO; positions.len()];
    for t in indices {
        let (Some(&p0), Some(&p1), Some(&p2)) = (
            positions.get(t[0] as usize),
            positions.get(t[1] as usize),
            positions.get(t[2] as usize),
        ) else {
            continue;
        };
        let p = [p0, p1, p2];
        let n = (p1 - p0).cross(p2 - p0);
        let l2 = n.length_squared();
        if !(l2 > 0.0 && l2.is_finite()) {
            continue;
        }
        let n = n / l2.sqrt();
        for k in 0..3 {
            let d0 = (p[(k + 1) % 3] - p[k]).normalize_or_zero();
            let d1 = (p[(k + 2) % 3] - p[k]).normalize_or_zero();
            let i = t[k] as usize;
            acc[i] += n * unit_angle(d0, d1);
            fallback[i] = n;
        }
    }
    acc.iter()
        .zip(&fallback)
        .map(|(a, f)| {
            let l = a.length();
            if l > 0.0 && l.is_finite() {
                *a / l
            } else if *f != Vec3::ZERO {
                *f
            } else {
                Vec3::X
            }
        })
        .collect()
}

/// Whether triangle `t` of `positions` has a non-zero, finite area (its
/// edge cross product's squared length is positive and finite). Indices must
/// be in range.
fn has_area(positions: &[Vec3], t: &[u32; 3]) -> bool {
    let [a, b, c] = t.map(|i| positions[i as usize]);
    let l2 = (b - a).cross(c - a).length_squared();
    l2 > 0.0 && l2.is_finite()
}

/// Whether a mesh has triangles, all indices in range and all positions
/// finite, but no triangle of non-zero area: Mitsuba 3 loads such a mesh and
/// no ray ever hits it, so a scene may carry one (the staircase of Bitterli's
/// resources has a 2-triangle mesh of repeated vertices). Meshes with bad
/// indices or positions are left to [`finish_mesh`]'s errors. Checked in world
/// space, where [`finish_mesh`] drops degenerate triangles.
pub fn zero_area(mesh: &TriangleMesh) -> bool {
    let nv = mesh.positions.len();
    !mesh.indices.is_empty()
        && mesh.positions.iter().all(|p| p.is_finite())
        && mesh
            .indices
            .iter()
            .all(|t| t.iter().all(|&i| (i as usize) < nv))
        && !mesh.indices.iter().any(|t| has_area(&mesh.positions, t))
}

/// Final clean-up of a world-space mesh: checks indices, drops zero-area
/// triangles (returning how many), and fills in vertex normals — all of them
/// when `compute_normals` and the mesh has none, and any zero-length ones a
/// file provided.
///
/// Errors if no triangle with non-zero area remains.
pub fn finish_mesh(
    mesh: TriangleMesh,
    compute_normals: bool,
) -> Result<(TriangleMesh, usize), String> {
    let total = mesh.indices.len();
    finish_mesh_kept(mesh, compute_normals).map(|(m, kept)| (m, total - kept.len()))
}

/// [`finish_mesh`], returning with the mesh which of the input's triangles
/// were kept (their indices, in order) instead of how many were dropped:
/// what face attributes are carried over with.
pub fn finish_mesh_kept(
    mut mesh: TriangleMesh,
    compute_normals: bool,
) -> Result<(TriangleMesh, Vec<u32>), String> {
    let nv = mesh.positions.len();
    if let Some(n) = &mesh.normals {
        if n.len() != nv {
            return Err(format!("mesh has {} normals for {nv} vertices", n.len()));
        }
    }
    if let Some(uv) = &mesh.uvs {
        if uv.len() != nv {
            return Err(format!(
                "mesh has {} texture coordinates for {nv} vertices",
                uv.len()
            ));
        }
    }
    if let Some(t) = mesh
        .indices
        .iter()
        .position(|t| t.iter().any(|&i| i as usize >= nv))
    {
        return Err(format!(
            "triangle {t} has a vertex index out of range ({nv} vertices)"
        ));
    }
    if let Some(i) = mesh.positions.iter().position(|p| !p.is_finite()) {
        return Err(format!("vertex {i} has a non-finite position"));
    }
    let total = mesh.indices.len();
    let positions = &mesh.positions;
    let keep = |t: &[u32; 3]| has_area(positions, t);
    let kept: Vec<u32> = (0..total as u32)
        .filter(|&i| keep(&mesh.indices[i as usize]))
        .collect();
    if kept.len() < total {
        mesh.indices = kept.iter().map(|&i| mesh.indices[i as usize]).collect();
    }
    if mesh.indices.is_empty() {
        return Err(if total == 0 {
            "mesh has no triangles".into()
        } else {
            format!("mesh has no triangle with non-zero area (all {total} are degenerate)")
        });
    }
    match &mut mesh.normals {
        None if compute_normals => {
            mesh.normals = Some(vertex_normals(&mesh.positions, &mesh.indices));
        }
        Some(ns) => {
            let bad = |n: &Vec3| n.length_squared() <= 0.0 || !n.is_finite();
            if ns.iter().any(bad) {
                let computed = vertex_normals(&mesh.positions, &mesh.indices);
                for (n, c) in ns.iter_mut().zip(computed) {
                    if bad(n) {
                        *n = c;
                    } else {
                        *n = n.normalize();
                    }
                }
            } else {
                for n in ns.iter_mut() {
                    *n = n.normalize();
                }
            }
        }
        None => {}
    }
    Ok((mesh, kept))
}
