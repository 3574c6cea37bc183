//! Mitsuba 3's analytic `cylinder` (`src/shapes/cylinder.cpp`): the open
//! tube (no end caps) around the segment from `p0` to `p1`.
//!
//! # `<shape type="cylinder">`
//!
//! | Parameter | Type | Default | Meaning |
//! |---|---|---|---|
//! | `p0` | point | (0, 0, 0) | object-space start of the centre line |
//! | `p1` | point | (0, 0, 1) | object-space end of the centre line |
//! | `radius` | float | 1 | radius in object space |
//! | `flip_normals` | boolean | `false` | the front side (normal) points inward |
//! | `to_world` | transform | identity | any invertible affine map; a non-similarity (non-uniform scale, shear) makes an elliptic cylinder, placed as an instance of the object-space one (refused for an emitting cylinder) |
//!
//! # Conventions (as Mitsuba's)
//!
//! The shape is the unit cylinder `x^2 + y^2 = 1`, `0 <= z <= 1`, placed by
//! `to_world * translate(p0) * to_frame(Frame(d)) * scale(r, r, |d|)` with
//! `d = (p1 - p0) / |p1 - p0|`, where `Frame(d)` completes `d` to an
//! orthonormal basis `(s, t, d)` by Duff et al., "Building an Orthonormal
//! Basis, Revisited" (JCGT 6(1), 2017), exactly as Mitsuba's
//! `coordinate_system`, so that `u` starts at the same place. At a point with
//! object coordinates `(cos phi, sin phi, z)`:
//!
//! * `uv = (phi / 2 pi, z)` with `phi` in `[0, 2 pi)`;
//! * the normal is the outward one, `M^-T (cos phi, sin phi, 0)` normalised
//!   (negated by `flip_normals`); the shading normal is the same;
//! * area `2 pi r l` with `r = |M (1, 0, 0)|`, `l = |M (0, 0, 1)|`; points are
//!   sampled uniformly by area as `M (cos 2 pi u2, sin 2 pi u2, u1)`.
//!
//! A ray is intersected in object space in f64 (as Mitsuba's CPU variants
//! do): the two roots of the quadratic, nearest first, each kept if it lies
//! in `[tmin, tmax]` and its `z` in `[0, 1]`, so a ray from inside the tube
//! hits the far wall and a ray through an open end may hit the inside.
//!
//! # Differences from Mitsuba 3
//!
//! Mitsuba warns about a non-uniform scale or shear in `to_world` and goes
//! on: it intersects the elliptic cylinder in object space (as caustica's
//! instance does) but samples it as an emitter with an area formula that is
//! then wrong; caustica refuses them on an emitting cylinder only.

use glam::{DAffine3, DMat3, DVec3, Vec2, Vec3};

use crate::geometry::{gamma, Aabb};

/// An analytic open cylinder in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cylinder {
    /// Unit cylinder to world.
    pub to_world: DAffine3,
    /// World to unit cylinder.
    pub to_object: DAffine3,
    /// World-space radius and length.
    pub radius: f32,
    /// See `radius`.
    pub length: f32,
}

/// Mitsuba's `coordinate_system(n)` (Duff et al. 2017): `(s, t)` with
/// `(s, t, n)` a right-handed orthonormal basis.
pub fn coordinate_system(n: DVec3) -> (DVec3, DVec3) {
    let sign = if n.z >= 0.0 { 1.0 } else { -1.0 };
    // drjit's `mulsign(x, z)`: x with the sign of z (by its sign bit).
    let mulsign = |x: f64| if n.z.is_sign_negative() { -x } else { x };
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        DVec3::new(mulsign(n.x * n.x * a) + 1.0, mulsign(b), -mulsign(n.x)),
        DVec3::new(b, n.y * n.y * a + sign, -n.y),
    )
}

impl Cylinder {
    /// The cylinder of Mitsuba's parameters. `to_world` must be a similarity
    /// (checked by the caller); `None` if the result is degenerate or not
    /// finite (zero radius, `p0 == p1`).
    pub fn new(to_world: DAffine3, p0: DVec3, p1: DVec3, radius: f64) -> Option<Cylinder> {
        let d = p1 - p0;
        let len = d.length();
        if !(len > 0.0 && len.is_finite() && radius > 0.0 && radius.is_finite()) {
            return None;
        }
        let n = d / len;
        let (s, t) = coordinate_system(n);
        let frame = DAffine3::from_mat3_translation(DMat3::from_cols(s, t, n), p0);
        let m = to_world * frame * DAffine3::from_scale(DVec3::new(radius, radius, len));
        if m.matrix3.determinant() == 0.0 || !m.is_finite() {
            return None;
        }
        let inv = m.inverse();
        let r = m.transform_vector3(DVec3::X).length() as f32;
        let l = m.transform_vector3(DVec3::Z).length() as f32;
        if !(inv.is_finite() && r > 0.0 && l > 0.0 && r.is_finite() && l.is_finite()) {
            return None;
        }
        Some(Cylinder {
            to_world: m,
            to_object: inv,
            radius: r,
            length: l,
        })
    }

    /// Surface area `2 pi r l`.
    pub fn area(&self) -> f32 {
        2.0 * std::f32::consts::PI * self.radius * self.length
    }

    /// World bounds: the box around the two end circles (Mitsuba's `bbox`),
    /// padded by a few ulps for the rounding of the f64 to f32 conversion.
    pub fn bounds(&self) -> Aabb {
        let m = &self.to_world;
        let x1 = m.transform_vector3(DVec3::X);
        let x2 = m.transform_vector3(DVec3::Y);
        let ext = (x1 * x1 + x2 * x2).map(f64::sqrt);
        let p0 = m.transform_point3(DVec3::ZERO);
        let p1 = m.transform_point3(DVec3::Z);
        let lo = (p0 - ext).min(p1 - ext);
        let hi = (p0 + ext).max(p1 + ext);
        let pad = (lo.abs().max(hi.abs())) * (4.0 * f32::EPSILON as f64);
        Aabb {
            min: (lo - pad).as_vec3(),
            max: (hi + pad).as_vec3(),
        }
    }

    /// The nearest `t` in `[tmin, tmax]` where the ray `o + t d` meets the
    /// tube (see the module documentation). Both backends call this.
    #[inline]
    pub fn intersect(&self, o: Vec3, d: Vec3, tmin: f32, tmax: f32) -> Option<f32> {
        let o = self.to_object.transform_point3(o.as_dvec3());
        let d = self.to_object.transform_vector3(d.as_dvec3());
        let a = d.x * d.x + d.y * d.y;
        let bh = d.x * o.x + d.y * o.y;
        let c = o.x * o.x + o.y * o.y - 1.0;
        let disc = bh * bh - a * c;
        // Written so that NaN misses; a = 0 is a ray parallel to the axis.
        if !(disc >= 0.0 && a > 0.0) {
            return None;
        }
        // The stable pair of roots (Press et al.): no cancellation.
        let q = -(bh + disc.sqrt().copysign(bh));
        let (x, y) = if q == 0.0 { (0.0, 0.0) } else { (q / a, c / q) };
        let (t0, t1) = if x <= y { (x, y) } else { (y, x) };
        for t in [t0, t1] {
            let tf = t as f32;
            let z = o.z + d.z * t;
            if tf >= tmin && tf <= tmax && (0.0..=1.0).contains(&z) {
                return Some(tf);
            }
        }
        None
    }

    /// The surface point nearest `p` (a hit point, reprojected onto the tube
    /// in object space, as Mitsuba does), its error bound, the outward unit
    /// normal, and `uv`.
    pub fn surface_at(&self, p: Vec3) -> (Vec3, Vec3, Vec3, Vec2) {
        let local = self.to_object.transform_point3(p.as_dvec3());
        let r = local.x.hypot(local.y);
        let (x, y) = if r > 0.0 && r.is_finite() {
            (local.x / r, local.y / r)
        } else {
            (1.0, 0.0)
        };
        let z = local.z.clamp(0.0, 1.0);
        self.point_at(x, y, z)
    }

    /// `dp/du = M 2 pi (-y, x, 0)` and `dp/dv = M (0, 0, 1)` at the surface
    /// point nearest `p` (Mitsuba's `cylinder.cpp`).
    pub fn tangents_at(&self, p: Vec3) -> (Vec3, Vec3) {
        let local = self.to_object.transform_point3(p.as_dvec3());
        let r = local.x.hypot(local.y);
        let (x, y) = if r > 0.0 && r.is_finite() {
            (local.x / r, local.y / r)
        } else {
            (1.0, 0.0)
        };
        let du = DVec3::new(-y, x, 0.0) * std::f64::consts::TAU;
        (
            self.to_world.transform_vector3(du).as_vec3(),
            self.to_world.transform_vector3(DVec3::Z).as_vec3(),
        )
    }

    /// Position, error bound, outward normal and uv of the object-space
    /// point `(x, y, z)` with `x^2 + y^2 = 1`.
    fn point_at(&self, x: f64, y: f64, z: f64) -> (Vec3, Vec3, Vec3, Vec2) {
        let local = DVec3::new(x, y, z);
        let pw = self.to_world.transform_point3(local);
        let p = pw.as_vec3();
        // Computed in f64, so the error is the rounding to f32 (half an ulp)
        // and the f64 arithmetic (negligible): bounded by gamma(2) |p|, plus
        // the magnitude of the terms that summed to p (cancellation).
        let terms = self.to_world.matrix3.abs() * local.abs() + self.to_world.translation.abs();
        let err = Vec3::splat(gamma(2)) * (p.abs() + terms.as_vec3() * 1e-6);
        let n = (self.to_object.matrix3.transpose() * DVec3::new(x, y, 0.0)).normalize_or_zero();
        let n = if n == DVec3::ZERO {
            Vec3::Z
        } else {
            n.as_vec3()
        };
        let mut phi = y.atan2(x);
        if phi < 0.0 {
            phi += 2.0 * std::f64::consts::PI;
        }
        let u = ((phi / (2.0 * std::f64::consts::PI)) as f32).min(1.0 - f32::EPSILON / 2.0);
        (p, err, n, Vec2::new(u, z as f32))
    }

    /// A point uniform by area for `u` uniform in `[0, 1)^2`: position,
    /// error bound and outward normal (Mitsuba's `sample_position`).
    pub fn sample(&self, u: Vec2) -> (Vec3, Vec3, Vec3) {
        let phi = 2.0 * std::f64::consts::PI * u.y as f64;
        let (p, err, n, _) = self.point_at(phi.cos(), phi.sin(), u.x as f64);
        (p, err, n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit() -> Cylinder {
        Cylinder::new(DAffine3::IDENTITY, DVec3::ZERO, DVec3::Z, 1.0).unwrap()
    }

    #[test]
    fn basis_is_orthonormal_and_matches_duff() {
        for n in [
            DVec3::Z,
            -DVec3::Z,
            DVec3::X,
            DVec3::new(0.3, -0.5, 0.8).normalize(),
            DVec3::new(-0.7, 0.1, -0.2).normalize(),
        ] {
            let (s, t) = coordinate_system(n);
            assert!((s.length() - 1.0).abs() < 1e-12 && (t.length() - 1.0).abs() < 1e-12);
            assert!(s.dot(t).abs() < 1e-12 && s.dot(n).abs() < 1e-12);
            assert!((s.cross(t) - n).length() < 1e-12, "right-handed for {n}");
        }
        // For n = +z the basis is the identity: u starts on +x.
        let (s, t) = coordinate_system(DVec3::Z);
        assert_eq!((s, t), (DVec3::X, DVec3::Y));
    }

    #[test]
    fn rays_against_analytic_geometry() {
        let c = Cylinder::new(
            DAffine3::IDENTITY,
            DVec3::new(1.0, 2.0, 3.0),
            DVec3::new(1.0, 2.0, 7.0),
            0.5,
        )
        .unwrap();
        assert!((c.radius - 0.5).abs() < 1e-6 && (c.length - 4.0).abs() < 1e-6);
        assert!((c.area() - 2.0 * std::f32::consts::PI * 0.5 * 4.0).abs() < 1e-5);
        // From outside along -x at height 5: enters at x = 1.5, distance 8.5.
        let o = Vec3::new(10.0, 2.0, 5.0);
        let t = c.intersect(o, -Vec3::X, 0.0, f32::INFINITY).unwrap();
        assert!((t - 8.5).abs() < 1e-5, "t = {t}");
        let (p, _, n, uv) = c.surface_at(o - Vec3::X * t);
        assert!((p - Vec3::new(1.5, 2.0, 5.0)).length() < 1e-5);
        assert!((n - Vec3::X).length() < 1e-6);
        // Axis +z: the frame is the identity, so +x is phi = 0, z = 1/2.
        assert!(uv.x.abs() < 1e-6 && (uv.y - 0.5).abs() < 1e-6, "{uv}");
        // Past the first wall (tmin beyond it): the far wall at 9.5.
        let t2 = c.intersect(o, -Vec3::X, 9.0, f32::INFINITY).unwrap();
        assert!((t2 - 9.5).abs() < 1e-5);
        let (_, _, n2, uv2) = c.surface_at(o - Vec3::X * t2);
        assert!(
            (n2 + Vec3::X).length() < 1e-6,
            "outward normal on the far wall"
        );
        assert!((uv2.x - 0.5).abs() < 1e-6);
        // Above the top (z = 8) or parallel to the axis: no hit.
        assert!(c
            .intersect(Vec3::new(10.0, 2.0, 8.0), -Vec3::X, 0.0, f32::INFINITY)
            .is_none());
        assert!(c
            .intersect(Vec3::new(1.2, 2.0, 0.0), Vec3::Z, 0.0, f32::INFINITY)
            .is_none());
        // Through the open end, obliquely: hits the inside wall.
        let o3 = Vec3::new(1.0, 2.0, 9.0);
        let d3 = Vec3::new(0.1, 0.0, -1.0);
        let t3 = c.intersect(o3, d3, 0.0, f32::INFINITY).unwrap();
        // x = 1 + 0.1 t = 1.5 at t = 5, z = 4.
        assert!((t3 - 5.0).abs() < 1e-4, "t3 = {t3}");
        // tmax before the hit: none.
        assert!(c.intersect(o, -Vec3::X, 0.0, 8.0).is_none());
        // Tangent-ish miss just outside the radius.
        assert!(c
            .intersect(Vec3::new(10.0, 2.5001, 5.0), -Vec3::X, 0.0, f32::INFINITY)
            .is_none());
        // NaN and zero directions miss without panicking.
        assert!(c.intersect(o, Vec3::ZERO, 0.0, 1.0).is_none());
        assert!(c.intersect(o, Vec3::NAN, 0.0, 1.0).is_none());
    }

    #[test]
    fn transformed_and_uv_follow_mitsubas_frame() {
        // Axis along +x: Frame(+x) by Duff has s = (0, 0, -1), t = (0, 1, 0).
        let c = Cylinder::new(DAffine3::IDENTITY, DVec3::ZERO, DVec3::X, 2.0).unwrap();
        let (s, t) = coordinate_system(DVec3::X);
        assert!((s - DVec3::new(0.0, 0.0, -1.0)).length() < 1e-12);
        assert!((t - DVec3::Y).length() < 1e-12);
        // The point at phi = 0 is p0 + r s = (0, 0, -2); at phi = 90°, (0, 2, 0).
        let (_, _, n, uv) = c.surface_at(Vec3::new(0.5, 0.0, -2.0));
        assert!(uv.x.abs() < 1e-6 && (uv.y - 0.5).abs() < 1e-6);
        assert!((n - Vec3::new(0.0, 0.0, -1.0)).length() < 1e-6);
        let (_, _, _, uv) = c.surface_at(Vec3::new(0.25, 2.0, 0.0));
        assert!((uv.x - 0.25).abs() < 1e-6 && (uv.y - 0.25).abs() < 1e-6);
        // A uniform scale by 3 and a translation scale radius and length.
        let m = DAffine3::from_scale_rotation_translation(
            DVec3::splat(3.0),
            glam::DQuat::from_rotation_y(0.4),
            DVec3::new(1.0, -2.0, 0.5),
        );
        let c = Cylinder::new(m, DVec3::ZERO, DVec3::Z, 1.0).unwrap();
        assert!((c.radius - 3.0).abs() < 1e-5 && (c.length - 3.0).abs() < 1e-5);
        let b = c.bounds();
        for i in 0..64 {
            let u = Vec2::new((i % 8) as f32 / 8.0 + 0.06, (i / 8) as f32 / 8.0 + 0.01);
            let (p, _, n) = c.sample(u);
            assert!(p.cmpge(b.min).all() && p.cmple(b.max).all());
            // On the surface: distance from the axis = radius, normal radial.
            let l = c.to_object.transform_point3(p.as_dvec3());
            assert!((l.x.hypot(l.y) - 1.0).abs() < 1e-5);
            let axis = m.transform_vector3(DVec3::Z).normalize().as_vec3();
            assert!(n.dot(axis).abs() < 1e-5 && (n.length() - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn sampling_is_uniform_by_area() {
        // The fraction of samples in the sector phi in [0, pi/2) and the lower
        // fifth of the height is (1/4)(1/5) for uniform sampling; 4096
        // stratified samples give it exactly.
        let c = unit();
        let mut n = 0;
        for i in 0..64 {
            for j in 0..64 {
                let u = Vec2::new((i as f32 + 0.5) / 64.0, (j as f32 + 0.5) / 64.0);
                let (p, _, _) = c.sample(u);
                if p.x > 0.0 && p.y >= 0.0 && p.z < 0.2 {
                    n += 1;
                }
            }
        }
        assert!((n as f32 / 4096.0 - 0.05).abs() < 0.005, "{n}");
    }

    #[test]
    fn degenerate_parameters_are_refused() {
        assert!(Cylinder::new(DAffine3::IDENTITY, DVec3::ZERO, DVec3::ZERO, 1.0).is_none());
        assert!(Cylinder::new(DAffine3::IDENTITY, DVec3::ZERO, DVec3::Z, 0.0).is_none());
        assert!(Cylinder::new(DAffine3::IDENTITY, DVec3::ZERO, DVec3::Z, f64::NAN).is_none());
    }
}
