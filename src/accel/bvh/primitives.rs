//! Ray/triangle intersection: the watertight test of Woop, Benthin and Wald
//! (2013), a plain function so that the traversal and the brute-force
//! reference in the tests run exactly the same arithmetic. The analytic
//! sphere after Haines et al. (2019), shared with the Embree wrapper, is
//! [`crate::accel::sphere::intersect_sphere`].

use glam::{DVec3, Vec3};

/// Per-ray constants of the watertight triangle test (Woop, Benthin, Wald
/// 2013, "Watertight Ray/Triangle Intersection", JCGT 2(1), §3).
///
/// The test works in a ray-aligned space: translate by the ray origin,
/// permute the axes so that the dominant direction component `kz` becomes
/// z, then shear so that the direction becomes `(0, 0, 1)`. In that space the
/// ray is the z axis and the 2D edge functions of the projected triangle at
/// the origin decide the hit. The permutation is a type-level constant
/// (`KZ` of [`intersect_triangle`]) so that the three cases compile to
/// straight-line code without runtime indexing.
#[derive(Clone, Copy, Debug)]
pub(super) struct TriRay {
    pub o: Vec3,
    pub d: Vec3,
    /// Dominant axis of the direction: 0, 1 or 2.
    pub kz: usize,
    /// Shear constants `d[kx]/d[kz]` and `d[ky]/d[kz]` (the paper's third,
    /// `1/d[kz]`, only served its distance formula, replaced below).
    pub sx: f32,
    pub sy: f32,
}

impl TriRay {
    #[inline]
    pub fn new(o: Vec3, d: Vec3) -> TriRay {
        let a = d.abs();
        let kz = if a.x > a.y {
            if a.x > a.z {
                0
            } else {
                2
            }
        } else if a.y > a.z {
            1
        } else {
            2
        };
        // kx = (kz + 1) % 3, ky = (kx + 1) % 3. The paper also swaps kx and ky
        // when d[kz] < 0 to keep the winding of the projected triangle; that
        // swap only negates all three edge functions exactly, and the test
        // below is two-sided, so it is not needed.
        let (dx, dy, dz) = match kz {
            0 => (d.y, d.z, d.x),
            1 => (d.z, d.x, d.y),
            _ => (d.x, d.y, d.z),
        };
        TriRay {
            o,
            d,
            kz,
            sx: dx / dz,
            sy: dy / dz,
        }
    }
}

/// The components of `v` in the permuted order `(kx, ky, kz)`.
#[inline(always)]
fn permute<const KZ: usize>(v: Vec3) -> (f32, f32, f32) {
    match KZ {
        0 => (v.y, v.z, v.x),
        1 => (v.z, v.x, v.y),
        _ => (v.x, v.y, v.z),
    }
}

/// Watertight, two-sided ray/triangle intersection (Woop, Benthin, Wald 2013,
/// JCGT 2(1), Listing 1), for a ray whose dominant direction axis is `KZ`.
///
/// Returns `(t, u, v)` with `tmin <= t <= tmax` (both inclusive, as Embree)
/// and `p = (1-u-v) p0 + u p1 + v p2`.
///
/// Watertightness: each edge function depends only on the two vertices of its
/// edge and the ray, and is computed with the same operations in the same
/// order in both triangles that share the edge (up to an exact sign flip), so
/// a ray through a shared edge or vertex sees a zero there and the inclusive
/// sign test accepts at least one of the neighbours. A zero edge function may
/// be the result of rounding, so, as the paper prescribes, all three are then
/// recomputed in f64, where the products of two f32 numbers are exact and the
/// difference therefore has the exact sign.
///
/// A triangle whose projection has zero area (`det == 0`) never hits; the
/// BVH additionally drops triangles with a zero geometric normal at build.
///
/// The distance `t` is not the paper's interpolated one but that of the
/// triangle's plane, computed in f64 from the same translated vertices (see
/// the comment in the body): it is accurate to about an ulp of the vertices'
/// distance from the origin, where the paper's can be off by tens.
// Always inlined: as a call it costs about 20% of the time in scenes of a
// few large triangles (measured on the Cornell box).
#[inline(always)]
pub(super) fn intersect_triangle<const KZ: usize>(
    r: &TriRay,
    p0: Vec3,
    p1: Vec3,
    p2: Vec3,
    tmin: f32,
    tmax: f32,
) -> Option<(f32, f32, f32)> {
    // Vertices relative to the ray origin, in permuted order.
    let (pa, pb, pc) = (p0 - r.o, p1 - r.o, p2 - r.o);
    let (ax, ay, az) = permute::<KZ>(pa);
    let (bx, by, bz) = permute::<KZ>(pb);
    let (cx, cy, cz) = permute::<KZ>(pc);

    // Shear x and y so that the ray direction becomes the z axis (the z
    // coordinates are only needed for the shear).
    let ax = ax - r.sx * az;
    let ay = ay - r.sy * az;
    let bx = bx - r.sx * bz;
    let by = by - r.sy * bz;
    let cx = cx - r.sx * cz;
    let cy = cy - r.sy * cz;

    // Scaled barycentrics: 2D edge functions of the edges opposite p0 (U),
    // p1 (V) and p2 (W), evaluated at the origin of the sheared plane.
    let mut u = cx * by - cy * bx;
    let mut v = ax * cy - ay * cx;
    let mut w = bx * ay - by * ax;

    // Exactly on an edge (or rounded to it): redo in f64 for the exact sign.
    if u == 0.0 || v == 0.0 || w == 0.0 {
        let (ax, ay) = (ax as f64, ay as f64);
        let (bx, by) = (bx as f64, by as f64);
        let (cx, cy) = (cx as f64, cy as f64);
        u = (cx * by - cy * bx) as f32;
        v = (ax * cy - ay * cx) as f32;
        w = (bx * ay - by * ax) as f32;
    }

    // Two-sided: the origin is inside if the edge functions agree in sign
    // (zeros count as either sign).
    if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
        return None;
    }
    // Zero: the projection has no area. Not finite: the edge functions
    // overflowed (vertices beyond about 1e19 from the origin), and their
    // signs mean nothing.
    let det = u + v + w;
    if det == 0.0 || !det.is_finite() {
        return None;
    }

    // The paper's distance, t = (U az + V bz + W cz) / det with the sheared
    // z of the vertices, sums terms as large as the vertices' distance from
    // the origin to get t, so for a large triangle hit close to the origin
    // it is off by many ulps of t (2e-6 of the ray's scale for a floor
    // rectangle hit at t = 0.02 from 4 units of vertex distance). Instead
    // the distance is that of the plane through the same translated
    // vertices the edge test decided on, computed in f64 where it is exact
    // but for the last rounding: its only error is the one rounding of the
    // translation `p - o`, which Embree's test shares. Only evaluated for the
    // few triangles a ray passes through.
    let t = plane_distance(r, pa, pb, pc);
    // Written so that NaN fails; an infinite t (the ray exactly parallel to
    // the plane, which rounding in f32 did not show) is no hit.
    if !(t >= tmin && t <= tmax && t.is_finite()) {
        return None;
    }
    Some((t, v / det, w / det))
}

/// The ray parameter where the ray meets the plane through `a, b, c`
/// (vertices relative to the ray origin): `t = (a . n) / (d . n)` with
/// `n = (b - a) x (c - a)`, in f64, rounded to f32 once.
#[inline(always)]
fn plane_distance(r: &TriRay, a: Vec3, b: Vec3, c: Vec3) -> f32 {
    let (a, b, c) = (a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
    let n = (b - a).cross(c - a);
    (a.dot(n) / r.d.as_dvec3().dot(n)) as f32
}

/// Dispatch [`intersect_triangle`] on the ray's dominant axis (for callers
/// outside the monomorphised traversal: the brute-force reference in tests).
#[cfg(test)]
pub(super) fn intersect_triangle_dyn(
    r: &TriRay,
    p0: Vec3,
    p1: Vec3,
    p2: Vec3,
    tmin: f32,
    tmax: f32,
) -> Option<(f32, f32, f32)> {
    match r.kz {
        0 => intersect_triangle::<0>(r, p0, p1, p2, tmin, tmax),
        1 => intersect_triangle::<1>(r, p0, p1, p2, tmin, tmax),
        _ => intersect_triangle::<2>(r, p0, p1, p2, tmin, tmax),
    }
}

/// Unit geometric normal `normalize((p1-p0) x (p2-p0))`, computed in f64 so
/// that it neither underflows for tiny triangles nor overflows for huge ones;
/// `None` for a triangle with collinear (or non-finite) vertices.
#[inline]
pub(super) fn triangle_normal(p0: Vec3, p1: Vec3, p2: Vec3) -> Option<Vec3> {
    let (p0, p1, p2) = (p0.as_dvec3(), p1.as_dvec3(), p2.as_dvec3());
    let n: DVec3 = (p1 - p0).cross(p2 - p0);
    let len = n.length();
    if len > 0.0 && len.is_finite() {
        Some((n / len).as_vec3())
    } else {
        None
    }
}
