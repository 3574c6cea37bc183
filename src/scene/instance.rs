//! Mitsuba 3's `shapegroup` and `instance`: shapes defined once and placed
//! many times, sharing their geometry in memory.
//!
//! # `<shape type="shapegroup" id="...">` and `<shape type="instance">`
//!
//! | Plugin | Parameter | Type | Meaning |
//! |---|---|---|---|
//! | `shapegroup` | nested `<shape>`s | | the shapes of the group, in the group's space (their own `to_world` applies first); no emitters, no nested groups or instances |
//! | `instance` | `<ref id="..."/>` | | the group to place (exactly one) |
//! | `instance` | `to_world` | transform | the group's space to world (any invertible affine map) |
//!
//! A group renders nothing itself. Each instance of a group with `k` shapes
//! becomes `k` scene shapes of kind [`Geometry::Instance`], each with the BSDF
//! and `flip_normals` of its shape in the group and an [`Arc`] of that shape's
//! geometry: the triangles are stored once however many instances there are.
//! Both backends instance them too (Embree: `RTC_GEOMETRY_TYPE_INSTANCE` over
//! one child scene per group shape; the BVH: one child tree per group shape
//! under the top-level tree), so no geometry is copied.
//!
//! Normals are transformed as Mitsuba's `instance` does, by the inverse
//! transpose of `to_world`, so an outward normal stays outward under a
//! mirroring transform.

use std::sync::Arc;

use glam::{Affine3A, Vec3};

use super::Geometry;
use crate::geometry::{gamma, Aabb};

/// One shape of a group, placed by one instance.
#[derive(Clone, Debug)]
pub struct Instance {
    /// The shape's geometry in the group's space, shared by all instances.
    pub child: Arc<Geometry>,
    /// Group space to world.
    pub to_world: Affine3A,
    /// World to group space (the inverse, computed in f64).
    pub to_object: Affine3A,
}

impl Instance {
    /// `None` if `child` is itself an instance (nested instancing is not
    /// supported, as in Mitsuba) or `to_world` is not invertible and finite.
    pub fn new(child: Arc<Geometry>, to_world: glam::DAffine3) -> Option<Instance> {
        if matches!(*child, Geometry::Instance(_)) {
            return None;
        }
        let det = to_world.matrix3.determinant();
        if !(det != 0.0 && det.is_finite() && to_world.is_finite()) {
            return None;
        }
        let inv = to_world.inverse();
        let (m, i) = (
            Affine3A::from_mat3_translation(
                to_world.matrix3.as_mat3(),
                to_world.translation.as_vec3(),
            ),
            Affine3A::from_mat3_translation(inv.matrix3.as_mat3(), inv.translation.as_vec3()),
        );
        (m.is_finite() && i.is_finite()).then_some(Instance {
            child,
            to_world: m,
            to_object: i,
        })
    }

    /// World bounds: the child's box with its eight corners transformed,
    /// padded by the rounding of the transform.
    pub fn bounds(&self) -> Aabb {
        transform_bounds(&self.to_world, &self.child.bounds())
    }

    /// A normal from group space to world (inverse transpose), unit length.
    pub fn normal_to_world(&self, n: Vec3) -> Vec3 {
        let w = self.to_object.matrix3.transpose() * glam::Vec3A::from(n);
        Vec3::from(w).normalize_or_zero()
    }

    /// A point and its error bound from group space to world: the child's
    /// bound carried through the matrix, plus the rounding of the transform
    /// itself and of the inverse transform a spawned ray will go through
    /// (pbrt-v4 §6.8.6), so that offset origins stay on their side.
    pub fn point_to_world(&self, p: Vec3, err: Vec3) -> (Vec3, Vec3) {
        let m = &self.to_world;
        let abs_m = glam::Mat3A::from_cols(
            m.matrix3.x_axis.abs(),
            m.matrix3.y_axis.abs(),
            m.matrix3.z_axis.abs(),
        );
        let i = &self.to_object;
        let abs_i = glam::Mat3A::from_cols(
            i.matrix3.x_axis.abs(),
            i.matrix3.y_axis.abs(),
            i.matrix3.z_axis.abs(),
        );
        let pw = Vec3::from(m.transform_point3a(p.into()));
        let fwd = abs_m * glam::Vec3A::from(p.abs()) + m.translation.abs();
        let back = abs_i * glam::Vec3A::from(pw.abs()) + i.translation.abs();
        let e = abs_m * glam::Vec3A::from(err) * (1.0 + gamma(3))
            + fwd * gamma(3)
            + abs_m * back * gamma(4);
        (pw, Vec3::from(e))
    }
}

/// The box around the eight transformed corners of `b`, padded by a few
/// ulps of its magnitude for the rounding of the transform.
pub fn transform_bounds(m: &Affine3A, b: &Aabb) -> Aabb {
    if b.is_empty() {
        return *b;
    }
    let mut out = Aabb::EMPTY;
    for k in 0..8 {
        let c = Vec3::new(
            if k & 1 == 0 { b.min.x } else { b.max.x },
            if k & 2 == 0 { b.min.y } else { b.max.y },
            if k & 4 == 0 { b.min.z } else { b.max.z },
        );
        out.grow(m.transform_point3(c));
    }
    let pad = out.min.abs().max(out.max.abs()) * (8.0 * f32::EPSILON);
    Aabb {
        min: out.min - pad,
        max: out.max + pad,
    }
}
