//! The Rust BVH's table of primitives tested by a shape's own function
//! (records with `CYLINDER_BIT`): Mitsuba's cylinders and curve segments
//! ([`crate::scene::curve::Curves::intersect`], the same arithmetic for
//! every query).

use std::sync::Arc;

use glam::Vec3;

use crate::scene::curve::Curves;
use crate::scene::cylinder::Cylinder;
use crate::scene::shapes::sdfgrid::SdfGrid;

/// One entry of the table.
#[derive(Clone, Debug)]
pub(super) enum UserPrim {
    /// An analytic cylinder.
    Cylinder(Cylinder),
    /// Segment `.1` of a curve shape.
    Curve(Arc<Curves>, u32),
    /// Voxel `.1` of an SDF grid.
    Sdf(Arc<SdfGrid>, u32),
}

impl UserPrim {
    /// The hit `(t, u)` within `[tmin, tmax]` (`u` is a curve's `v_local`,
    /// 0 for a cylinder).
    #[inline]
    pub(super) fn intersect(&self, o: Vec3, d: Vec3, tmin: f32, tmax: f32) -> Option<(f32, f32)> {
        match self {
            UserPrim::Cylinder(c) => c.intersect(o, d, tmin, tmax).map(|t| (t, 0.0)),
            UserPrim::Curve(c, s) => c.intersect(*s as usize, o, d, tmin, tmax),
            UserPrim::Sdf(g, v) => g.intersect(*v, o, d, tmin, tmax).map(|t| (t, 0.0)),
        }
    }

    /// Primitive id and geometric normal of the hit at `p` with parameter `u`.
    pub(super) fn hit_at(&self, p: Vec3, u: f32) -> (u32, Vec3) {
        match self {
            UserPrim::Cylinder(c) => (0, c.surface_at(p).2),
            UserPrim::Curve(c, s) => (*s, c.surface_at(*s as usize, u, p).0),
            UserPrim::Sdf(g, v) => (*v, g.geometric_normal(*v, p)),
        }
    }
}
