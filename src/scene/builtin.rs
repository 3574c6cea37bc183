//! Mitsuba's built-in shapes as triangle meshes in object space.
//!
//! Every triangle is wound so that `cross(p1 - p0, p2 - p0)` points to the
//! shape's front (Mitsuba's normal side): +z for `rectangle` and `disk`,
//! outward for `cube`.

use std::f32::consts::TAU;

use glam::{Vec2, Vec3};

use super::TriangleMesh;

/// Segments of the triangle fan that stands in for Mitsuba's analytic disk.
pub const DISK_SEGMENTS: u32 = 256;

/// `[-1,1]^2` in the plane z = 0, normal +z, uv `(0,0)` at `(-1,-1)` and
/// `(1,1)` at `(1,1)`. No shading normals (flat).
pub fn rectangle() -> TriangleMesh {
    TriangleMesh {
        positions: vec![
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(-1.0, 1.0, 0.0),
        ],
        normals: None,
        uvs: Some(vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
        ]),
        indices: vec![[0, 1, 2], [2, 3, 0]],
    }
}

/// `[-1,1]^3`: 6 faces of 4 vertices each (24 vertices, 12 triangles), with
/// flat outward vertex normals and per-face uvs over `[0,1]^2` as Mitsuba 3
/// lays them (`src/shapes/cube.cpp`, read back from Mitsuba 3.9.1 with
/// `mi.traverse(mi.load_dict({"type": "cube"}))`), so that a texture on a
/// cube lands on the same faces in the same orientation. The triangles are
/// caustica's own split of each face (uv is affine over a face, so either
/// diagonal interpolates Mitsuba's uvs exactly); Mitsuba's split measured
/// 7% more Embree work a ray on the Cornell box's two boxes (BENCHMARKS.md,
/// the ninth session's idle figures), and keeping ours leaves every cube's
/// geometry and acceleration structure as it was.
pub fn cube() -> TriangleMesh {
    const P: [[f32; 3]; 24] = [
        [1.0, -1.0, -1.0],
        [1.0, -1.0, 1.0],
        [-1.0, -1.0, 1.0],
        [-1.0, -1.0, -1.0],
        [1.0, 1.0, -1.0],
        [-1.0, 1.0, -1.0],
        [-1.0, 1.0, 1.0],
        [1.0, 1.0, 1.0],
        [1.0, -1.0, -1.0],
        [1.0, 1.0, -1.0],
        [1.0, 1.0, 1.0],
        [1.0, -1.0, 1.0],
        [1.0, -1.0, 1.0],
        [1.0, 1.0, 1.0],
        [-1.0, 1.0, 1.0],
        [-1.0, -1.0, 1.0],
        [-1.0, -1.0, 1.0],
        [-1.0, 1.0, 1.0],
        [-1.0, 1.0, -1.0],
        [-1.0, -1.0, -1.0],
        [1.0, 1.0, -1.0],
        [1.0, -1.0, -1.0],
        [-1.0, -1.0, -1.0],
        [-1.0, 1.0, -1.0],
    ];
    // Each face's four vertices take these uvs in order.
    const UV: [[f32; 2]; 4] = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
    // Mitsuba's vertex `k` lies on face `k / 4`, whose outward normal its
    // winding gives.
    let mitsuba_normal = |f: usize| {
        let [p0, p1, p2] = [0, 1, 2].map(|k| Vec3::from(P[4 * f + k]));
        (p1 - p0).cross(p2 - p0).normalize()
    };
    let mitsuba_uv = |p: Vec3, n: Vec3| {
        (0..24)
            .find(|&k| Vec3::from(P[k]) == p && mitsuba_normal(k / 4).dot(n) > 0.5)
            .map(|k| Vec2::from(UV[k % 4]))
            .expect("every corner of every face is in Mitsuba's table")
    };
    let e = [Vec3::X, Vec3::Y, Vec3::Z];
    let mut m = TriangleMesh {
        positions: Vec::with_capacity(24),
        normals: Some(Vec::with_capacity(24)),
        uvs: Some(Vec::with_capacity(24)),
        indices: Vec::with_capacity(12),
    };
    for a in 0..3 {
        for sign in [1.0f32, -1.0] {
            let n = e[a] * sign;
            // cross(u, v) = n.
            let (u, v) = if sign > 0.0 {
                (e[(a + 1) % 3], e[(a + 2) % 3])
            } else {
                (e[(a + 2) % 3], e[(a + 1) % 3])
            };
            let base = m.positions.len() as u32;
            for (du, dv) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                let p = n + u * du + v * dv;
                m.positions.push(p);
                if let Some(ns) = &mut m.normals {
                    ns.push(n);
                }
                if let Some(uv) = &mut m.uvs {
                    uv.push(mitsuba_uv(p, n));
                }
            }
            m.indices.push([base, base + 1, base + 2]);
            m.indices.push([base, base + 2, base + 3]);
        }
    }
    m
}

/// The unit disk in z = 0, normal +z, as a fan of [`DISK_SEGMENTS`]
/// triangles, with Mitsuba 3's polar uv `(r, phi / 2 pi)` (`disk.cpp`) at
/// the vertices: each triangle has its own centre vertex at `v` midway
/// between its rim vertices' (and the rim's first vertex a copy at `v` =
/// 1), so the interpolated uv is Mitsuba's to `1 - cos(pi / n)` in `u` and
/// half a segment's `1 / 2n` in `v` (only toward the centre, where that is
/// a short arc). No shading normals (flat).
pub fn disk() -> TriangleMesh {
    let n = DISK_SEGMENTS;
    let mut positions = Vec::with_capacity(2 * n as usize + 1);
    let mut uvs = Vec::with_capacity(2 * n as usize + 1);
    for i in 0..=n {
        let phi = TAU * (i % n) as f32 / n as f32;
        let (s, c) = phi.sin_cos();
        positions.push(Vec3::new(c, s, 0.0));
        uvs.push(Vec2::new(1.0, i as f32 / n as f32));
    }
    for i in 0..n {
        positions.push(Vec3::ZERO);
        uvs.push(Vec2::new(0.0, (i as f32 + 0.5) / n as f32));
    }
    let indices = (0..n).map(|i| [n + 1 + i, i, i + 1]).collect();
    TriangleMesh {
        positions,
        normals: None,
        uvs: Some(uvs),
        indices,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn face_normal(m: &TriangleMesh, t: [u32; 3]) -> Vec3 {
        let p = t.map(|i| m.positions[i as usize]);
        (p[1] - p[0]).cross(p[2] - p[0])
    }

    #[test]
    fn rectangle_faces_plus_z() {
        let m = rectangle();
        assert_eq!(m.indices.len(), 2);
        for &t in &m.indices {
            let n = face_normal(&m, t).normalize();
            assert!(n.abs_diff_eq(Vec3::Z, 1e-6), "{n}");
        }
        assert_eq!(m.positions[0], Vec3::new(-1.0, -1.0, 0.0));
        assert_eq!(m.positions[2], Vec3::new(1.0, 1.0, 0.0));
    }

    #[test]
    fn cube_normals_point_outward() {
        let m = cube();
        assert_eq!(m.positions.len(), 24);
        assert_eq!(m.indices.len(), 12);
        let ns = m.normals.as_ref().unwrap();
        let mut seen = Vec::new();
        for &t in &m.indices {
            let p = t.map(|i| m.positions[i as usize]);
            let centroid = (p[0] + p[1] + p[2]) / 3.0;
            let n = face_normal(&m, t).normalize();
            assert!(n.dot(centroid) > 0.0, "inward triangle {t:?}");
            for i in t {
                assert!(ns[i as usize].abs_diff_eq(n, 1e-6));
                assert!(m.positions[i as usize].abs().abs_diff_eq(Vec3::ONE, 1e-6));
            }
            seen.push(n);
        }
        for axis in [Vec3::X, Vec3::Y, Vec3::Z, -Vec3::X, -Vec3::Y, -Vec3::Z] {
            assert_eq!(seen.iter().filter(|n| n.abs_diff_eq(axis, 1e-6)).count(), 2);
        }
    }

    #[test]
    fn disk_is_a_fan_facing_plus_z() {
        let m = disk();
        assert_eq!(m.indices.len(), DISK_SEGMENTS as usize);
        let mut area = 0.0;
        for &t in &m.indices {
            let n = face_normal(&m, t);
            assert!(n.z > 0.0 && n.x.abs() < 1e-6 && n.y.abs() < 1e-6);
            area += 0.5 * n.length();
        }
        assert!((area - std::f32::consts::PI).abs() < 1e-3, "{area}");
    }

    #[test]
    fn cube_uvs_are_mitsubas() {
        // Mitsuba 3.9.1: `mi.load_dict({"type": "scene", "c": {"type":
        // "cube"}}).ray_intersect(ray)` for a ray along -n onto each face:
        // the hit point and its uv.
        let mitsuba = [
            ([0.3, -1.0, 0.6], [0.8, 0.65]),
            ([-0.2, 1.0, -0.7], [0.6, 0.85]),
            ([1.0, 0.4, 0.1], [0.7, 0.45]),
            ([-1.0, -0.5, 0.8], [0.25, 0.9]),
            ([0.6, -0.1, 1.0], [0.45, 0.8]),
            ([-0.4, 0.7, -1.0], [0.15, 0.3]),
        ];
        let m = cube();
        let uvs = m.uvs.as_ref().unwrap();
        for (p, uv) in mitsuba {
            let p = Vec3::from(p);
            let mut found = false;
            for t in &m.indices {
                let [a, b, c] = t.map(|i| m.positions[i as usize]);
                let n = (b - a).cross(c - a);
                if (p - a).dot(n).abs() > 1e-5 {
                    continue;
                }
                // Barycentrics of p in the triangle.
                let (v0, v1, v2) = (b - a, c - a, p - a);
                let (d00, d01, d11) = (v0.dot(v0), v0.dot(v1), v1.dot(v1));
                let (d20, d21) = (v2.dot(v0), v2.dot(v1));
                let den = d00 * d11 - d01 * d01;
                let b1 = (d11 * d20 - d01 * d21) / den;
                let b2 = (d00 * d21 - d01 * d20) / den;
                if b1 < -1e-6 || b2 < -1e-6 || b1 + b2 > 1.0 + 1e-6 {
                    continue;
                }
                let [ua, ub, uc] = t.map(|i| uvs[i as usize]);
                let got = (1.0 - b1 - b2) * ua + b1 * ub + b2 * uc;
                // Mitsuba prints 6 decimals; f32 barycentrics: 1e-5.
                assert!(
                    (got - Vec2::from(uv)).abs().max_element() < 1e-5,
                    "{p}: uv {got} vs Mitsuba's {uv:?}"
                );
                found = true;
            }
            assert!(found, "{p} is on no triangle");
        }
    }
}
