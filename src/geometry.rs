//! Rays, hits, and the floating-point error bounds that make spawned rays
//! robust at any scene scale.
//!
//! The ray-origin rule follows pbrt-v4 (Pharr, Jakob, Humphreys, *Physically
//! Based Rendering*, 4th ed., §6.8.6): an intersection point carries a
//! conservative bound on its rounding error, and a new ray starts from the
//! point pushed along the geometric normal just past that bound. The bound is
//! relative to the magnitudes of the numbers that produced the point, so the
//! rule holds at 1e-4 and at 1e5 scene units alike; no fixed epsilon appears.

use glam::Vec3;

/// A ray `o + t d` for `t` in `[tmin, tmax]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Origin.
    pub o: Vec3,
    /// Direction (not necessarily unit length; `t` is in its units).
    pub d: Vec3,
    /// Smallest parameter of the segment searched.
    pub tmin: f32,
    /// Largest parameter of the segment searched (`INFINITY` for unbounded).
    pub tmax: f32,
}

impl Ray {
    /// A ray with `tmin = 0` and unbounded `tmax`.
    #[inline]
    pub fn new(o: Vec3, d: Vec3) -> Self {
        Ray {
            o,
            d,
            tmin: 0.0,
            tmax: f32::INFINITY,
        }
    }

    /// The point at parameter `t`.
    #[inline]
    pub fn at(&self, t: f32) -> Vec3 {
        self.o + self.d * t
    }
}

/// The closest hit of a ray, as every acceleration backend reports it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter of the hit.
    pub t: f32,
    /// Index of the shape in [`crate::scene::Scene::shapes`].
    pub geom_id: u32,
    /// Triangle index within a mesh; 0 for a sphere.
    pub prim_id: u32,
    /// Barycentrics: `p = (1-u-v) p0 + u p1 + v p2` for triangles; 0 for spheres.
    pub u: f32,
    /// Second barycentric coordinate (see `u`).
    pub v: f32,
    /// Unit geometric normal: `normalize((p1-p0) x (p2-p0))` for triangles,
    /// outward for spheres (before `flip_normals`, which the scene applies).
    pub ng: Vec3,
}

/// `gamma(n) = n u / (1 - n u)` with `u` the unit roundoff of f32 (2^-24):
/// the bound on the relative error of `n` chained floating-point operations
/// (Higham, *Accuracy and Stability of Numerical Algorithms*, §3.1).
#[inline]
pub fn gamma(n: i32) -> f32 {
    let u = f32::EPSILON * 0.5;
    (n as f32 * u) / (1.0 - n as f32 * u)
}

/// Next representable f32 above `v` (toward +inf).
#[inline]
pub fn next_float_up(v: f32) -> f32 {
    if v.is_infinite() && v > 0.0 {
        return v;
    }
    let v = if v == -0.0 { 0.0 } else { v };
    let bits = v.to_bits();
    let bits = if v >= 0.0 { bits + 1 } else { bits - 1 };
    f32::from_bits(bits)
}

/// Next representable f32 below `v` (toward -inf).
#[inline]
pub fn next_float_down(v: f32) -> f32 {
    if v.is_infinite() && v < 0.0 {
        return v;
    }
    let v = if v == 0.0 { -0.0 } else { v };
    let bits = v.to_bits();
    let bits = if v > 0.0 { bits - 1 } else { bits + 1 };
    f32::from_bits(bits)
}

/// Offset a surface point `p` with absolute error bound `p_error` along the
/// geometric normal `n` to the side that `w` points into, far enough that a ray
/// leaving it cannot re-hit the surface it left (pbrt-v4 `OffsetRayOrigin`).
///
/// Always inlined: out of line its arguments went through memory and its
/// chain of dependent operations could not overlap the caller's, 6-11% of
/// the photon passes' CPU time (BENCHMARKS.md, photonlane's section).
#[inline(always)]
pub fn offset_ray_origin(p: Vec3, p_error: Vec3, n: Vec3, w: Vec3) -> Vec3 {
    // pbrt-v4's distance along n that clears the error box of p. Where p was
    // computed exactly (an axis-aligned plane) that distance is zero, but the
    // backend's own ray/surface test still rounds, relative to the size of
    // the coordinates; so never offset by less than gamma(2) of p's largest
    // coordinate. Both terms scale with the scene: no absolute epsilon.
    let pmax = p.abs().max_element();
    let d = n.abs().dot(p_error).max(gamma(2) * pmax);
    // The addition p + offset rounds each coordinate by at most half an ulp
    // of the result, which gamma(1) (pmax + d) bounds: adding it keeps the
    // new origin strictly past the error box without pbrt's per-component
    // next-float stepping (branch-free, and as conservative).
    let d = d + gamma(1) * (pmax + d);
    let d = if w.dot(n) < 0.0 { -d } else { d };
    p + n * d
}

/// A point on a surface with its error bound and geometric normal, enough to
/// spawn rays from it robustly.
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint {
    /// The point.
    pub p: Vec3,
    /// Per-coordinate bound on the absolute rounding error of `p` (pbrt-v4 §6.8).
    pub p_error: Vec3,
    /// Unit geometric normal.
    pub n: Vec3,
}

/// Fraction of a shadow ray's length left out at its far end so that it does
/// not hit the surface of the light point it aims at; the light point itself
/// is offset by its error bound first, so this only absorbs the rounding of
/// the direction (pbrt-v4 `ShadowEpsilon`).
pub const SHADOW_EPSILON: f32 = 1e-4;

impl SurfacePoint {
    /// A ray leaving the surface in direction `d`.
    #[inline]
    pub fn spawn_ray(&self, d: Vec3) -> Ray {
        Ray::new(offset_ray_origin(self.p, self.p_error, self.n, d), d)
    }

    /// A shadow ray from this point toward point `target` (not normalised:
    /// `tmax` is just under 1, so it stops before `target`).
    #[inline]
    pub fn spawn_ray_to(&self, target: Vec3) -> Ray {
        let o = offset_ray_origin(self.p, self.p_error, self.n, target - self.p);
        let d = target - o;
        Ray {
            o,
            d,
            tmin: 0.0,
            tmax: 1.0 - SHADOW_EPSILON,
        }
    }

    /// A shadow ray between two surface points, each offset to the side that
    /// faces the other.
    #[inline]
    pub fn spawn_ray_to_surface(&self, other: &SurfacePoint) -> Ray {
        let o = offset_ray_origin(self.p, self.p_error, self.n, other.p - self.p);
        let t = offset_ray_origin(other.p, other.p_error, other.n, o - other.p);
        Ray {
            o,
            d: t - o,
            tmin: 0.0,
            tmax: 1.0 - SHADOW_EPSILON,
        }
    }
}

/// Orthonormal frame around a unit normal (Duff et al. 2017, "Building an
/// Orthonormal Basis, Revisited", JCGT 6(1)).
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    /// First tangent.
    pub s: Vec3,
    /// Second tangent (`n x s`).
    pub t: Vec3,
    /// The unit normal (local +z).
    pub n: Vec3,
}

impl Frame {
    /// The right-handed frame with `n` as z, branch-free for all unit `n` (Duff et al. 2017).
    #[inline]
    pub fn from_normal(n: Vec3) -> Self {
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let s = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let t = Vec3::new(b, sign + n.y * n.y * a, -n.y);
        Frame { s, t, n }
    }

    /// World vector to local coordinates (z along the normal).
    #[inline]
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }

    /// Local vector to world coordinates.
    #[inline]
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.s * v.x + self.t * v.y + self.n * v.z
    }
}

/// Axis-aligned bounding box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Lower corner.
    pub min: Vec3,
    /// Upper corner.
    pub max: Vec3,
}

impl Default for Aabb {
    fn default() -> Self {
        Aabb::EMPTY
    }
}

impl Aabb {
    /// The empty box (`min = +inf`, `max = -inf`): the identity of [`Aabb::union`].
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    /// The degenerate box holding only `p`.
    pub fn from_point(p: Vec3) -> Self {
        Aabb { min: p, max: p }
    }

    /// Enlarge the box to contain `p`.
    pub fn grow(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    /// The smallest box containing both.
    pub fn union(&self, o: &Aabb) -> Aabb {
        Aabb {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    /// Whether the box contains no point (some `min > max`, as for [`Aabb::EMPTY`]).
    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x || self.min.y > self.max.y || self.min.z > self.max.z
    }

    /// `max - min`, or zero for an empty box.
    pub fn extent(&self) -> Vec3 {
        if self.is_empty() {
            Vec3::ZERO
        } else {
            self.max - self.min
        }
    }

    /// The centre point.
    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }

    /// Half the surface area (the SAH cost only needs ratios).
    pub fn half_area(&self) -> f32 {
        let e = self.extent();
        e.x * e.y + e.y * e.z + e.z * e.x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn next_float_steps_one_ulp() {
        for v in [1.0f32, -1.0, 0.0, -0.0, 1e-30, 1e30, -3.5] {
            let up = next_float_up(v);
            let down = next_float_down(v);
            assert!(up > v && down < v, "v={v} up={up} down={down}");
        }
    }

    #[test]
    fn frame_is_orthonormal() {
        for n in [
            Vec3::Z,
            -Vec3::Z,
            Vec3::X,
            Vec3::new(0.3, -0.5, 0.8).normalize(),
        ] {
            let f = Frame::from_normal(n);
            // Orthonormality to a few f32 ulps.
            assert!((f.s.length() - 1.0).abs() < 1e-6);
            assert!((f.t.length() - 1.0).abs() < 1e-6);
            assert!(f.s.dot(f.t).abs() < 1e-6 && f.s.dot(n).abs() < 1e-6);
            let v = Vec3::new(0.1, 0.7, -0.2);
            assert!((f.to_world(f.to_local(v)) - v).length() < 1e-6);
        }
    }

    #[test]
    fn offset_moves_past_error_bound() {
        let p = Vec3::new(1e5, 2e5, 0.0);
        let err = Vec3::splat(gamma(7) * 3e5);
        let n = Vec3::Z;
        let o = offset_ray_origin(p, err, n, Vec3::new(0.0, 0.0, 1.0));
        assert!(o.z > err.z);
        let o = offset_ray_origin(p, err, n, Vec3::new(0.0, 0.0, -1.0));
        assert!(o.z < -err.z);
    }
}
