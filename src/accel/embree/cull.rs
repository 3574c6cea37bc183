//! A box test in front of Embree: a ray whose segment misses the bounding
//! box of every triangle Embree holds cannot hit one, so it need not enter
//! Embree (a child module of the Embree wrapper; no `unsafe` here).
//!
//! On a scene of a few large triangles in the open (the glass box: a floor
//! of two triangles, the spheres tested in Rust) most photons leave the
//! scene, and Embree's BVH of one leaf has no box of its own to reject them
//! with: every such ray paid ~270 instructions in `rtcIntersect1` for its
//! two triangle tests (BENCHMARKS.md, photon17's section). The slab test
//! (Kay and Kajiya 1986; pbrt-v4 §6.1.2) costs a few tens.
//!
//! **Conservative.** The box is the triangles' vertices' bounds grown by a
//! margin of `1e-4` of its diagonal plus its largest coordinate, far above
//! the rounding of a hit point Embree reports (a few ulps of the
//! coordinates), and a ray is culled only where its entry parameter exceeds
//! its exit parameter by more than `1e-4` of their magnitudes (the slab
//! parameters' own rounding is a few ulps, ~1e-7 relative) and no parameter
//! is NaN. So every ray Embree could hit goes to Embree, and a culled ray's
//! answer is the one Embree would give: a miss (tested against a scene
//! without the box, rays grazing the triangles' edges and the box's faces
//! included).

use glam::{Vec3, Vec3A};

use crate::geometry::Ray;

/// Relative size of the box's margin and of the slack on the slab
/// parameters (see the module's notes).
const SLACK: f32 = 1e-4;

/// The grown bounds of the triangles Embree holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct CullBox {
    lo: Vec3A,
    hi: Vec3A,
}

impl CullBox {
    /// The box of the points `positions` (every vertex of every mesh Embree
    /// holds), grown by the margin; `None` for no point or a non-finite
    /// one (then every ray goes to Embree, as without the box).
    pub(super) fn of_points<'a>(positions: impl IntoIterator<Item = &'a Vec3>) -> Option<CullBox> {
        let (mut lo, mut hi) = (Vec3A::INFINITY, Vec3A::NEG_INFINITY);
        for p in positions {
            let p = Vec3A::from(*p);
            if !p.is_finite() {
                return None;
            }
            lo = lo.min(p);
            hi = hi.max(p);
        }
        if !(lo.cmple(hi).all()) {
            return None;
        }
        let margin =
            SLACK * ((hi - lo).length() + lo.abs().max(hi.abs()).max_element()) + f32::MIN_POSITIVE;
        Some(CullBox {
            lo: lo - Vec3A::splat(margin),
            hi: hi + Vec3A::splat(margin),
        })
    }

    /// Whether the segment `tmin..=tmax` of `ray` surely misses the box
    /// (`tmax` may be below `ray.tmax`: an analytic sphere's hit, past
    /// which Embree is not asked). `false` where unsure.
    #[inline(always)]
    pub(super) fn misses(&self, ray: &Ray, tmax: f32) -> bool {
        let o = Vec3A::from(ray.o);
        // An origin in the box (every ray of a closed room): kept, without
        // the division.
        if (o.cmpge(self.lo) & o.cmple(self.hi)).all() {
            return false;
        }
        let inv = Vec3A::ONE / Vec3A::from(ray.d);
        let t1 = (self.lo - o) * inv;
        let t2 = (self.hi - o) * inv;
        // A zero direction component with the origin on a face: 0 x inf.
        if (t1.is_nan_mask() | t2.is_nan_mask()).any() {
            return false;
        }
        let enter = t1.min(t2).max_element().max(ray.tmin);
        let exit = t1.max(t2).min_element().min(tmax);
        // NaN (inf - inf) compares false: not culled.
        enter - exit > SLACK * (enter.abs() + exit.abs())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_box_culls_rays_that_pass_it_and_keeps_those_that_touch_it() {
        let b =
            CullBox::of_points(&[Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 0.0, 1.0)]).unwrap();
        let ray = |o: Vec3, d: Vec3| Ray::new(o, d);
        // Up from above the flat box, and down beside it: culled.
        assert!(b.misses(&ray(Vec3::new(0.0, 1.0, 0.0), Vec3::Y), f32::INFINITY));
        assert!(b.misses(
            &ray(Vec3::new(0.0, 1.0, 0.0), Vec3::new(2.0, -1.0, 0.0)),
            f32::INFINITY
        ));
        // Down onto it, or to its corner exactly: kept.
        assert!(!b.misses(&ray(Vec3::new(0.0, 1.0, 0.0), -Vec3::Y), f32::INFINITY));
        assert!(!b.misses(
            &ray(Vec3::new(0.0, 1.0, 0.0), Vec3::new(1.0, -1.0, 1.0)),
            f32::INFINITY
        ));
        // Cut short before it (a sphere in the way): culled; not cut: kept.
        let down = ray(Vec3::new(0.0, 1.0, 0.0), -Vec3::Y);
        assert!(b.misses(&down, 0.5) && !b.misses(&down, 1.0));
        // In its plane, along it (a zero direction component, the origin
        // on the grown face or inside): kept.
        assert!(!b.misses(&ray(Vec3::new(-3.0, 0.0, 0.0), Vec3::X), f32::INFINITY));
        // Parallel beside it: the test may keep it, never wrongly cull.
        let _ = b.misses(&ray(Vec3::new(-3.0, 1.0, 0.0), Vec3::X), f32::INFINITY);
        // No points, or a NaN: no box.
        assert!(CullBox::of_points(&[]).is_none());
        assert!(CullBox::of_points(&[Vec3::NAN]).is_none());
    }
}
