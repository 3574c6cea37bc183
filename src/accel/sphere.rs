//! The analytic sphere both backends test: the ray/sphere intersection of
//! Haines et al. (2019) and the hit record of a sphere, shared by the Rust
//! BVH (which stores spheres as leaves) and the Embree wrapper (which, on
//! scenes of a few top-level spheres, tests them here beside an Embree
//! scene of the other shapes instead of handing them to Embree's
//! `RTC_GEOMETRY_TYPE_SPHERE_POINT`: [`SphereSet`]).

use glam::{Vec3, Vec4};

use crate::geometry::{Hit, Ray};
use crate::scene::Geometry;

/// Ray/sphere intersection following Haines, Günther, Akenine-Möller,
/// "Precision Improvements for Ray/Sphere Intersection", *Ray Tracing Gems*
/// (2019), ch. 7.
///
/// With `f = o - c` the roots of `|f + t d|^2 = r^2` are
/// `t = (b ± sqrt(b^2 - a c)) / a` for `a = d·d`, `b = -f·d`, `c = f·f - r^2`.
/// Two changes make this accurate:
///
/// * the discriminant is computed as `b^2 - a c = a (r^2 - |l|^2)` with
///   `l = f - (f·d / a) d` the vector from the centre to the point of the ray
///   closest to it, which avoids the cancellation in `b^2 - a c` for rays far
///   from the sphere (eq. 7.5);
/// * the roots use the stable pair `q = b + sign(b) sqrt(a Δ)`,
///   `t0 = c / q`, `t1 = q / a`, which never subtracts nearly equal numbers
///   (eq. 7.6, after Press et al., *Numerical Recipes*).
///
/// Directions need not be unit length. Returns the nearest root in
/// `[tmin, tmax]`, so a ray starting inside the sphere hits the far side.
#[inline]
pub(crate) fn intersect_sphere(
    o: Vec3,
    d: Vec3,
    center: Vec3,
    radius: f32,
    tmin: f32,
    tmax: f32,
) -> Option<f32> {
    let f = o - center;
    let a = d.dot(d);
    let b = -f.dot(d);
    let l = f + (b / a) * d;
    let r2 = radius * radius;
    let disc = r2 - l.dot(l);
    // Written so that NaN (a zero direction) misses too.
    if !(disc >= 0.0) {
        return None;
    }
    let c = f.dot(f) - r2;
    let q = b + (a * disc).sqrt().copysign(b);
    let (t0, t1) = if q == 0.0 {
        // b = 0 and a tangent ray: the single root is t = 0.
        (0.0, 0.0)
    } else {
        let (x, y) = (c / q, q / a);
        if x <= y {
            (x, y)
        } else {
            (y, x)
        }
    };
    if t0 >= tmin && t0 <= tmax {
        Some(t0)
    } else if t1 >= tmin && t1 <= tmax {
        Some(t1)
    } else {
        None
    }
}

/// Whether a sphere can be hit at all: a positive, finite radius and a
/// finite centre (both backends drop the others).
#[inline]
pub(crate) fn sphere_is_valid(center: Vec3, radius: f32) -> bool {
    radius > 0.0 && radius.is_finite() && center.is_finite()
}

/// The crate's hit on sphere `geom_id` (centre `center`) at distance `t`
/// of `ray`: no primitive index or barycentrics, and the outward normal
/// `ray.at(t) - center` ([`Hit::ng`]'s convention for spheres, Embree's
/// too), normalised when `UNIT` (`+z` where it has no direction), else left
/// as that vector, a positive multiple of the unit one whose
/// `normalize_or_zero()` gives the unit one's bits
/// ([`super::Accel::intersect_batch_raw_ng`]).
#[inline]
pub(crate) fn sphere_hit<const UNIT: bool>(ray: &Ray, t: f32, center: Vec3, geom_id: u32) -> Hit {
    let n = ray.at(t) - center;
    Hit {
        t,
        geom_id,
        prim_id: 0,
        u: 0.0,
        v: 0.0,
        ng: if UNIT {
            let n = n.normalize_or_zero();
            if n == Vec3::ZERO {
                Vec3::Z
            } else {
                n
            }
        } else {
            n
        },
    }
}

/// A sphere of a [`SphereSet`]: its centre, radius and shape index.
#[derive(Clone, Copy, Debug, PartialEq)]
struct SetSphere {
    center: Vec3,
    radius: f32,
    geom_id: u32,
}

/// Four spheres of a [`SphereSet`] as lanes: centre coordinates and
/// squared radius (`radius * radius`, rounded as [`intersect_sphere`]
/// rounds it); unused lanes have `r2 = -1`, which no ray reaches.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Group {
    cx: Vec4,
    cy: Vec4,
    cz: Vec4,
    r2: Vec4,
}

/// The lanes (a bitmask, as `Vec4::bitmask` numbers them) where
/// [`intersect_sphere`] with `tmin >= 0` surely returns `None` because both
/// roots are negative: the origin outside the sphere (`c = f·f - r^2 > 0`)
/// and the ray moving away from its centre (`b = -f·d < 0`), for the
/// values `a = d·d`, `b`, `c` and the discriminant `disc >= 0` as that
/// function rounds them. There `q = b - sqrt(a disc) <= b < 0`, so `c / q`
/// and `q / a` are negative, and strictly so — not `-0.0`, which would pass
/// `t >= 0` — because the magnitude windows keep every quotient normal and
/// finite: `2^-30 <= a <= 2^30`, `2^-60 <= |b| <= 2^60`, `c >= 2^-60`, `disc
/// <= 2^60` give `|q| < 2^61`, `|c / q| >= 2^-121` and `2^-90 <= |q / a| <=
/// 2^91`. Rays outside the windows take the full test. This spares the
/// square root and two divisions for a ray leaving a sphere it starts on
/// (every photon from a sphere light, every ray leaving the glass ball).
#[inline(always)]
fn behind(a: Vec4, b: Vec4, c: Vec4, disc: Vec4) -> u32 {
    let (lo30, hi30) = (Vec4::splat(2f32.powi(-30)), Vec4::splat(2f32.powi(30)));
    let (lo60, hi60) = (Vec4::splat(2f32.powi(-60)), Vec4::splat(2f32.powi(60)));
    let nb = -b;
    let ok = a.cmpge(lo30)
        & a.cmple(hi30)
        & nb.cmpge(lo60)
        & nb.cmple(hi60)
        & c.cmpge(lo60)
        & disc.cmple(hi60);
    ok.bitmask()
}

/// The top-level spheres of a scene tested with [`intersect_sphere`],
/// beside an accelerator that holds the rest.
///
/// Most rays miss every sphere, so a ray first meets four spheres at a
/// time in [`SphereSet::candidates`]: the discriminant `r^2 - |l|^2` of
/// [`intersect_sphere`] with the same operations in the same order, lane
/// by lane (SSE lanes round as the scalar code does, and Rust contracts
/// nothing into FMAs), so its sign is that function's bit for bit; only
/// spheres with a non-negative one go on to [`intersect_sphere`] itself,
/// which decides the hit and computes `t` (tested against the plain loop
/// over every sphere, near-tangent rays included).
///
/// glasswave's profile (BENCHMARKS.md, "Specular sphere hits on the
/// wavefront") found Embree's `RTC_GEOMETRY_TYPE_SPHERE_POINT` costing
/// ~250 instructions per ray for the glass box's two spheres (the points'
/// own BVH, traversed by every ray beside the triangles'); two analytic
/// tests cost a fraction of that. A loop over every sphere grows with
/// their number, so the Embree wrapper uses it only for scenes of at most
/// [`super::embree::ANALYTIC_SPHERES_MAX`] top-level spheres (spheres
/// inside instances stay in Embree).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SphereSet {
    spheres: Vec<SetSphere>,
    /// `spheres` four at a time, the last group padded.
    groups: Vec<Group>,
}

impl SphereSet {
    /// The valid ([`sphere_is_valid`]) top-level spheres of `shapes`
    /// (geometry id = index); invalid ones are dropped, as the BVH drops
    /// them.
    pub fn new(shapes: &[&Geometry]) -> SphereSet {
        let spheres: Vec<SetSphere> = shapes
            .iter()
            .enumerate()
            .filter_map(|(i, g)| match g {
                Geometry::Sphere { center, radius } if sphere_is_valid(*center, *radius) => {
                    Some(SetSphere {
                        center: *center,
                        radius: *radius,
                        geom_id: i as u32,
                    })
                }
                _ => None,
            })
            .collect();
        let groups = spheres
            .chunks(4)
            .map(|c| {
                let lane = |f: &dyn Fn(&SetSphere) -> f32, pad: f32| {
                    Vec4::from_array(std::array::from_fn(|k| c.get(k).map_or(pad, f)))
                };
                Group {
                    cx: lane(&|s| s.center.x, 0.0),
                    cy: lane(&|s| s.center.y, 0.0),
                    cz: lane(&|s| s.center.z, 0.0),
                    r2: lane(&|s| s.radius * s.radius, -1.0),
                }
            })
            .collect();
        SphereSet { spheres, groups }
    }

    /// Calls `f(k)` for every sphere `k` whose discriminant for `ray` is
    /// non-negative (the line of the ray meets it) and that is not wholly
    /// behind the ray's origin ([`behind`]), in order, until `f` returns
    /// `false`; the others [`intersect_sphere`] would reject. The lanes
    /// repeat that function's first lines: `f = o - c`, `a = d·d`, `b =
    /// -f·d`, `l = f + (b / a) d`, `r^2 - l·l`, and its `c = f·f - r^2`.
    #[inline(always)]
    fn candidates(&self, ray: &Ray, mut f: impl FnMut(usize) -> bool) {
        let (o, d) = (ray.o, ray.d);
        let a = Vec4::splat(d.dot(d));
        let (dx, dy, dz) = (Vec4::splat(d.x), Vec4::splat(d.y), Vec4::splat(d.z));
        // The behind test needs `t >= tmin` to fail for negative roots.
        let forward = ray.tmin >= 0.0;
        for (g, grp) in self.groups.iter().enumerate() {
            let fx = Vec4::splat(o.x) - grp.cx;
            let fy = Vec4::splat(o.y) - grp.cy;
            let fz = Vec4::splat(o.z) - grp.cz;
            let b = -(fx * dx + fy * dy + fz * dz);
            let s = b / a;
            let (lx, ly, lz) = (fx + s * dx, fy + s * dy, fz + s * dz);
            let disc = grp.r2 - (lx * lx + ly * ly + lz * lz);
            let mut mask = disc.cmpge(Vec4::ZERO).bitmask();
            if forward && mask != 0 {
                let c = (fx * fx + fy * fy + fz * fz) - grp.r2;
                mask &= !behind(a, b, c, disc);
            }
            while mask != 0 {
                if !f(4 * g + mask.trailing_zeros() as usize) {
                    return;
                }
                mask &= mask - 1;
            }
        }
    }

    /// The number of spheres held.
    pub fn len(&self) -> usize {
        self.spheres.len()
    }

    /// Whether the set holds no sphere.
    pub fn is_empty(&self) -> bool {
        self.spheres.is_empty()
    }

    /// The closest sphere hit of `ray` with `ray.tmin <= t <= ray.tmax`:
    /// `(t, k)` for the set's `k`-th sphere. At equal `t` the first wins.
    #[inline]
    pub fn closest(&self, ray: &Ray) -> Option<(f32, usize)> {
        let mut best = None;
        let mut tmax = ray.tmax;
        self.candidates(ray, |k| {
            let s = &self.spheres[k];
            if let Some(t) = intersect_sphere(ray.o, ray.d, s.center, s.radius, ray.tmin, tmax) {
                if best.is_none() || t < tmax {
                    best = Some((t, k));
                    tmax = t;
                }
            }
            true
        });
        best
    }

    /// Whether some sphere lies on `ray` with `ray.tmin <= t <= ray.tmax`.
    #[inline]
    pub fn occluded(&self, ray: &Ray) -> bool {
        let mut blocked = false;
        self.candidates(ray, |k| {
            let s = &self.spheres[k];
            blocked =
                intersect_sphere(ray.o, ray.d, s.center, s.radius, ray.tmin, ray.tmax).is_some();
            !blocked
        });
        blocked
    }

    /// The crate's hit for `(t, k)` of [`SphereSet::closest`] on `ray`
    /// ([`sphere_hit`], `UNIT` as there).
    #[inline]
    pub fn hit<const UNIT: bool>(&self, ray: &Ray, (t, k): (f32, usize)) -> Hit {
        let s = &self.spheres[k];
        sphere_hit::<UNIT>(ray, t, s.center, s.geom_id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_takes_the_nearest_sphere_and_the_far_side_from_inside() {
        let a = Geometry::Sphere {
            center: Vec3::new(0.0, 0.0, 5.0),
            radius: 1.0,
        };
        let b = Geometry::Sphere {
            center: Vec3::new(0.0, 0.0, 10.0),
            radius: 2.0,
        };
        let bad = Geometry::Sphere {
            center: Vec3::ZERO,
            radius: 0.0,
        };
        let set = SphereSet::new(&[&b, &bad, &a]);
        assert_eq!(set.len(), 2, "the zero-radius sphere is dropped");
        let r = Ray::new(Vec3::ZERO, Vec3::Z);
        // Exact in f32: t = 4 on the nearer sphere (shape 2), +z normal
        // reversed.
        let h = set.hit::<true>(&r, set.closest(&r).unwrap());
        assert_eq!((h.t, h.geom_id, h.ng), (4.0, 2, -Vec3::Z));
        // From the centre of shape 2: its far side at t = 1, before shape 0.
        let inside = Ray::new(Vec3::new(0.0, 0.0, 5.0), Vec3::Z);
        let h = set.hit::<true>(&inside, set.closest(&inside).unwrap());
        assert_eq!((h.t, h.geom_id, h.ng), (1.0, 2, Vec3::Z));
        // tmax cuts: nothing before t = 3.9, shape 0 (t = 8) reached past
        // shape 2 when tmin skips it.
        let mut short = r;
        short.tmax = 3.9;
        assert!(set.closest(&short).is_none() && !set.occluded(&short));
        let mut late = r;
        late.tmin = 6.5;
        let h = set.hit::<false>(&late, set.closest(&late).unwrap());
        assert_eq!((h.t, h.geom_id, h.ng), (8.0, 0, Vec3::new(0.0, 0.0, -2.0)));
        assert!(set.occluded(&late));
    }
}

#[cfg(test)]
mod lane_tests {
    use super::*;
    use crate::sampling::{warp, Sampler};

    /// The 4-wide pre-filter changes no answer: [`SphereSet::closest`] and
    /// [`SphereSet::occluded`] against the plain loop of
    /// [`intersect_sphere`] over every sphere, bit for bit, on 11 spheres
    /// (three groups, the last padded) and rays of four kinds: random,
    /// aimed at a sphere's silhouette (a point at distance `r (1 ± 1e-7)`
    /// from the centre across the ray, so the discriminant sits at its
    /// rounding), from inside, and unnormalised. An exactly equal sign
    /// is what makes the filter safe: a lane that rounded the other way
    /// would drop a hit here (summing `l·l` in another order fails it).
    #[test]
    fn the_lanes_keep_every_hit_of_the_plain_loop() {
        let mut sm = Sampler::new(9, 0, 0);
        let shapes: Vec<Geometry> = (0..11)
            .map(|_| Geometry::Sphere {
                center: Vec3::new(sm.next_1d(), sm.next_1d(), sm.next_1d()) * 4.0 - 2.0,
                radius: 0.05 + 0.5 * sm.next_1d(),
            })
            .collect();
        let refs: Vec<&Geometry> = shapes.iter().collect();
        let set = SphereSet::new(&refs);
        assert_eq!((set.len(), set.groups.len()), (11, 3));
        let plain = |r: &Ray| {
            let mut best: Option<(f32, usize)> = None;
            for (k, s) in set.spheres.iter().enumerate() {
                let tmax = best.map_or(r.tmax, |b| b.0);
                if let Some(t) = intersect_sphere(r.o, r.d, s.center, s.radius, r.tmin, tmax) {
                    if best.is_none_or(|b| t < b.0) {
                        best = Some((t, k));
                    }
                }
            }
            best
        };
        let (mut hits, mut grazing_hits) = (0, 0);
        for i in 0..40_000u64 {
            let mut sm = Sampler::new(10, i, 0);
            let s = set.spheres[(i % 11) as usize];
            let d = warp::square_to_uniform_sphere(sm.next_2d());
            let r = match i % 4 {
                0 => Ray::new(
                    Vec3::new(sm.next_1d(), sm.next_1d(), sm.next_1d()) * 6.0 - 3.0,
                    d,
                ),
                1 => {
                    // Through a point beside the centre at the radius.
                    let side = d.any_orthonormal_vector();
                    let scale = 1.0 + (sm.next_1d() - 0.5) * 2e-7;
                    let p = s.center + side * s.radius * scale;
                    Ray::new(p - d * (1.0 + 4.0 * sm.next_1d()), d)
                }
                2 => Ray::new(s.center + d * s.radius * sm.next_1d(), -d),
                _ => Ray::new(
                    Vec3::new(sm.next_1d(), sm.next_1d(), sm.next_1d()) * 6.0 - 3.0,
                    d * 37.0,
                ),
            };
            let want = plain(&r);
            assert_eq!(
                set.closest(&r).map(|(t, k)| (t.to_bits(), k)),
                want.map(|(t, k)| (t.to_bits(), k)),
                "{r:?}"
            );
            assert_eq!(set.occluded(&r), want.is_some(), "{r:?}");
            hits += want.is_some() as u32;
            grazing_hits += (i % 4 == 1 && want.is_some()) as u32;
        }
        // Enough of each for the comparison to mean something.
        assert!(
            hits > 15_000 && grazing_hits > 2_000,
            "{hits} {grazing_hits}"
        );
    }

    /// [`behind`] drops only spheres [`intersect_sphere`] misses: rays from
    /// points on, just outside and just inside a sphere (its surface point
    /// moved by `±1e-6` of the radius along the normal, or not at all), in
    /// uniform directions, their lengths scaled by `2^k` for `k` in
    /// `-20..20` (so `a`'s window, `2^-30..2^30`, is crossed both ways), `tmin =
    /// 0`: wherever a lane says behind, the full test finds no root in
    /// `[0, inf]`; and `closest` / `occluded` stay the plain test's bit for
    /// bit. Exact: no tolerance (a dropped hit is a wrong answer).
    #[test]
    fn behind_lanes_drop_no_hit() {
        let (center, radius) = (Vec3::new(0.6, 4.0, -0.4), 0.15f32);
        let g = Geometry::Sphere { center, radius };
        let set = SphereSet::new(&[&g]);
        let (mut fired, mut checked) = (0u32, 0u32);
        for i in 0..60_000u64 {
            let mut sm = Sampler::new(12, i, 0);
            let n = warp::square_to_uniform_sphere(sm.next_2d());
            let d = warp::square_to_uniform_sphere(sm.next_2d());
            let lift = [0.0, 1e-6, -1e-6][(i % 3) as usize];
            let o = center + n * (radius * (1.0 + lift));
            let k = (i % 40) as i32 - 20;
            let r = Ray::new(o, d * 2f32.powi(k));
            // `candidates`' values for this ray and sphere, one lane.
            let f = r.o - center;
            let a = r.d.dot(r.d);
            let b = -f.dot(r.d);
            let l = f + (b / a) * r.d;
            let r2 = radius * radius;
            let disc = r2 - l.dot(l);
            let c = f.dot(f) - r2;
            let full = intersect_sphere(r.o, r.d, center, radius, r.tmin, r.tmax);
            if disc >= 0.0 {
                checked += 1;
                let s = Vec4::splat;
                if behind(s(a), s(b), s(c), s(disc)) & 1 != 0 {
                    fired += 1;
                    assert!(full.is_none(), "{r:?}: behind, but {full:?}");
                }
            }
            assert_eq!(
                set.closest(&r).map(|(t, _)| t.to_bits()),
                full.map(f32::to_bits),
                "{r:?}"
            );
            assert_eq!(set.occluded(&r), full.is_some(), "{r:?}");
        }
        // About half the rays from outside leave the sphere, less those the
        // windows send to the full test.
        assert!(fired > 5_000 && checked > fired, "{fired} of {checked}");
    }
}
