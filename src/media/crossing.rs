//! Stepping through `null` medium boundaries, shared by every tracer that
//! crosses media (`volpath`, the photon mapper's camera and gather rays,
//! the photon pass): a `null` BSDF is no surface, only the place where the
//! medium changes, so a ray that hits one goes on in the same direction from
//! just past it, in the medium on the other side
//! ([`super::SceneMedia::after_crossing`]). The number of crossings per
//! path is bounded, so a ray caught between coincident boundaries ends
//! (the caller counts it truncated) instead of looping.

use glam::Vec3;

use super::SceneMedia;
use crate::geometry::{Ray, SurfacePoint};

/// The crossings of one path, against a limit.
#[derive(Clone, Copy, Debug)]
pub struct Crossings {
    count: usize,
    limit: usize,
}

impl Crossings {
    /// No crossing yet; at most `limit` allowed.
    pub fn new(limit: usize) -> Crossings {
        Crossings { count: 0, limit }
    }

    /// Count one crossing (of a `null` boundary or a null-like lobe such as
    /// a thin dielectric's transmission): false once past the limit.
    #[inline]
    pub fn cross(&mut self) -> bool {
        self.count += 1;
        self.count <= self.limit
    }

    /// Step through the `null` boundary of shape `shape` hit at `point`
    /// along `d`: the ray going on from just past it and the medium there
    /// (`medium` is the one before); `None` past the limit.
    #[inline]
    pub fn step_null(
        &mut self,
        media: &SceneMedia,
        shape: usize,
        point: &SurfacePoint,
        d: Vec3,
        medium: Option<usize>,
    ) -> Option<(Ray, Option<usize>)> {
        if !self.cross() {
            return None;
        }
        let next = media.after_crossing(shape, point.n, d, medium);
        Some((point.spawn_ray(d), next))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The limit is inclusive: `limit` crossings pass, the next one fails.
    #[test]
    fn crossings_stop_past_the_limit() {
        let mut c = Crossings::new(2);
        assert!(c.cross() && c.cross());
        assert!(!c.cross());
    }

    /// Without media the medium is unchanged and the ray goes on along `d`
    /// from the offset origin, exactly as `SurfacePoint::spawn_ray`.
    #[test]
    fn step_keeps_the_direction_and_the_medium() {
        let media = SceneMedia::default();
        let p = SurfacePoint {
            p: Vec3::new(1.0, 2.0, 3.0),
            p_error: Vec3::splat(1e-5),
            n: Vec3::Z,
        };
        let d = Vec3::new(0.0, 0.6, -0.8);
        let mut c = Crossings::new(1);
        let (r, m) = c.step_null(&media, 0, &p, d, Some(7)).unwrap();
        assert_eq!(m, Some(7));
        let want = p.spawn_ray(d);
        assert_eq!((r.o, r.d), (want.o, want.d));
        assert!(c.step_null(&media, 0, &p, d, None).is_none());
    }
}
