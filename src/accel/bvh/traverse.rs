//! Traversal of the 4-wide tree: a robust 4-box slab test in SIMD and the
//! closest-hit / any-hit loop with a fixed-size stack.

use glam::{Vec3, Vec4};

use super::primitives::{intersect_triangle, TriRay};
use super::{
    robust_slack, Bvh, Node4, Prim, CYLINDER_BIT, INSTANCE_BIT, INTERIOR_BIT, KIND_MASK,
    SPHERE_BIT, STACK_SIZE,
};
use crate::accel::sphere::intersect_sphere;
use crate::geometry::Ray;

/// A hit before it becomes a [`crate::geometry::Hit`]: index of the
/// primitive record, `(t, u, v)`, and for an instance the index of the
/// primitive record in the child's tree (else 0).
pub(super) type Candidate = (usize, f32, f32, f32, u32);

/// Per-ray constants of the slab test, splatted across the four lanes.
pub(super) struct BoxRay {
    o: [Vec4; 3],
    /// `1 / d` per axis. A zero direction component gives `±inf` (by the
    /// sign of the zero).
    inv: [Vec4; 3],
    /// Per axis, whether the direction is negative (its sign bit, so that -0
    /// counts as negative, as its `-inf` inverse requires); then the near
    /// planes of a box are its maxima.
    neg: [bool; 3],
    /// Whether every `inv` is finite: then no `0 * inf` can occur and the
    /// plain SIMD min/max suffice (see [`slab4`]).
    pub finite: bool,
}

impl BoxRay {
    #[inline(always)]
    pub fn new(r: &Ray) -> BoxRay {
        let inv = Vec3::ONE / r.d;
        BoxRay {
            o: r.o.to_array().map(Vec4::splat),
            inv: inv.to_array().map(Vec4::splat),
            neg: r.d.to_array().map(f32::is_sign_negative),
            finite: inv.is_finite(),
        }
    }
}

/// Slab test of the four child boxes of a node against `[tmin, tmax]` (Kay
/// and Kajiya 1986, in the robust form of Ize, "Robust BVH Ray Traversal",
/// JCGT 2(2), 2013). Returns a bit mask of the boxes hit and the distances
/// at which the ray enters them.
///
/// Per axis the near planes are the minima for a positive direction and the
/// maxima for a negative one, and `t = (plane - o) * inv` is computed exactly
/// as in Ize's analysis. Rounding can make the computed exit a little smaller
/// than the true one; Ize shows that enlarging it by the factor
/// `1 + 2 gamma(3)` makes the test conservative, so no hit inside a box is
/// missed. Only the final exit (which includes the ray's own `tmax`) is
/// enlarged, which is equivalent since the enlargement is monotonic; adding
/// `2 gamma(3) |t|` rather than multiplying keeps it conservative for
/// negative values too.
///
/// A zero direction component gives `inv = ±inf`: a plane in front of or
/// behind the origin then gives `±inf` (the slab is all or nothing), and a
/// plane through the origin gives `0 * inf = NaN`. With `FINITE = false` the
/// running maximum and minimum are taken by comparisons that are false for
/// NaN, so such a plane leaves the interval alone, treating the slab as
/// unbounded; that is right, since the ray then lies in the boundary plane
/// and the box is closed. With `FINITE = true` (every `inv` finite, so no NaN
/// can arise) the plain SIMD `max`/`min` are used.
#[inline(always)]
fn slab4<const FINITE: bool>(n: &Node4, r: &BoxRay, tmin: f32, tmax: f32) -> (u32, Vec4) {
    let mut t0 = Vec4::splat(tmin);
    let mut t1 = Vec4::splat(tmax);
    for a in 0..3 {
        let neg = r.neg[a] as usize;
        let near = n.b[a][neg];
        let far = n.b[a][neg ^ 1];
        let tn = (near - r.o[a]) * r.inv[a];
        let tf = (far - r.o[a]) * r.inv[a];
        if FINITE {
            t0 = t0.max(tn);
            t1 = t1.min(tf);
        } else {
            t0 = Vec4::select(tn.cmpgt(t0), tn, t0);
            t1 = Vec4::select(tf.cmplt(t1), tf, t1);
        }
    }
    let hit = t0.cmple(t1 + t1.abs() * robust_slack());
    (hit.bitmask(), t0)
}

/// Read one word of the memory a child starts with (both cache lines of a
/// node; the first and last primitive of a leaf), so that when the ray
/// enters several children the cache misses of the pending ones overlap the
/// work on the nearest instead of following it. This is a software prefetch
/// without `unsafe`: the loads are real and the caller passes the combined
/// words to `black_box` so that they are not optimised away. It gains about
/// 10% on incoherent rays in a soup of 1M small triangles, where traversal
/// waits on memory, and costs nothing measurable elsewhere.
#[inline(always)]
fn touch(nodes: &[Node4], prims: &[Prim], child: u32, meta: u32) -> u32 {
    if meta & INTERIOR_BIT != 0 {
        nodes
            .get(child as usize)
            .map_or(0, |n| n.meta[0] ^ n.b[0][0].x.to_bits())
    } else if meta > 0 {
        let first = child as usize;
        let last = first + meta as usize - 1;
        prims.get(first).map_or(0, |p| p.geom) ^ prims.get(last).map_or(0, |p| p.geom)
    } else {
        0
    }
}

impl Bvh {
    /// A cylinder or an instance record against the ray: `(t, u, v, sub)`.
    /// Kept out of line: it is rare next to triangles, and an instance
    /// traverses its child tree from here.
    #[inline(never)]
    fn other_prim<const ANY: bool>(
        &self,
        p: &Prim,
        ray: &Ray,
        tmin: f32,
        tmax: f32,
    ) -> Option<(f32, f32, f32, u32)> {
        if p.geom & CYLINDER_BIT != 0 {
            self.cylinders[p.prim as usize]
                .intersect(ray.o, ray.d, tmin, tmax)
                .map(|(t, u)| (t, u, 0.0, 0))
        } else {
            debug_assert!(p.geom & INSTANCE_BIT != 0);
            let inst = &self.instances[p.prim as usize];
            let local = Ray {
                tmin,
                tmax,
                ..inst.local_ray(ray)
            };
            inst.child
                .find::<ANY>(&local)
                .map(|(i, t, u, v, _)| (t, u, v, i as u32))
        }
    }

    /// Closest hit, or with `ANY` the first hit found.
    #[inline]
    pub(super) fn find<const ANY: bool>(&self, ray: &Ray) -> Option<Candidate> {
        // Also rejects NaN bounds.
        if !(ray.tmin <= ray.tmax) {
            return None;
        }
        let tri = TriRay::new(ray.o, ray.d);
        let br = BoxRay::new(ray);
        match (tri.kz, br.finite) {
            (0, true) => self.traverse::<0, ANY, true>(ray, &tri, &br),
            (1, true) => self.traverse::<1, ANY, true>(ray, &tri, &br),
            (_, true) => self.traverse::<2, ANY, true>(ray, &tri, &br),
            (0, false) => self.traverse::<0, ANY, false>(ray, &tri, &br),
            (1, false) => self.traverse::<1, ANY, false>(ray, &tri, &br),
            (_, false) => self.traverse::<2, ANY, false>(ray, &tri, &br),
        }
    }

    /// The traversal loop, for a ray whose dominant direction axis is `KZ`.
    ///
    /// The loop holds the current node as `(child, meta)` (see [`Node4`]),
    /// whose box the ray is known to hit. At an interior node the four child
    /// boxes are tested at once; the ray continues into the nearest child hit
    /// and pushes the others, farthest first, with their entry distances, so
    /// that a pending subtree beyond a closer hit found meanwhile is dropped
    /// when popped without touching its memory.
    #[inline(always)]
    fn traverse<const KZ: usize, const ANY: bool, const FINITE: bool>(
        &self,
        ray: &Ray,
        tri: &TriRay,
        br: &BoxRay,
    ) -> Option<Candidate> {
        let nodes = &self.nodes[..];
        let prims = &self.prims[..];
        let tmin = ray.tmin;
        let mut tmax = ray.tmax;
        let mut best: Option<Candidate> = None;

        let (mut child, mut meta) = self.root;
        let mut stack = [(0u32, 0u32, 0.0f32); STACK_SIZE];
        let mut sp = 0usize;
        loop {
            if meta & INTERIOR_BIT == 0 {
                let first = child as usize;
                let leaf = &prims[first..first + meta as usize];
                for (k, p) in leaf.iter().enumerate() {
                    let hit = if p.geom & KIND_MASK == 0 {
                        intersect_triangle::<KZ>(tri, p.p0, p.p1, p.p2, tmin, tmax)
                            .map(|(t, u, v)| (t, u, v, 0))
                    } else if p.geom & SPHERE_BIT != 0 {
                        intersect_sphere(ray.o, ray.d, p.p0, p.p1.x, tmin, tmax)
                            .map(|t| (t, 0.0, 0.0, 0))
                    } else {
                        self.other_prim::<ANY>(p, ray, tmin, tmax)
                    };
                    if let Some((t, u, v, sub)) = hit {
                        best = Some((first + k, t, u, v, sub));
                        if ANY {
                            return best;
                        }
                        tmax = t;
                    }
                }
            } else {
                let n = &nodes[child as usize];
                let (mask, t) = slab4::<FINITE>(n, br, tmin, tmax);
                if mask != 0 {
                    let k = mask.trailing_zeros() as usize & 3;
                    if mask & (mask - 1) == 0 {
                        // One child hit: go on into it.
                        (child, meta) = (n.child[k], n.meta[k]);
                        continue;
                    }
                    // Several: push them all, keeping the pushed run sorted
                    // by decreasing entry distance (any order for `ANY`),
                    // then continue with the top, the nearest.
                    let t = t.to_array();
                    let base = sp;
                    let mut m = mask;
                    let mut warm = 0u32;
                    while m != 0 {
                        let k = m.trailing_zeros() as usize & 3;
                        m &= m - 1;
                        let e = (n.child[k], n.meta[k], t[k]);
                        warm ^= touch(nodes, prims, e.0, e.1);
                        let mut j = sp;
                        if !ANY {
                            while j > base && stack[j - 1].2 < e.2 {
                                stack[j] = stack[j - 1];
                                j -= 1;
                            }
                        }
                        stack[j] = e;
                        sp += 1;
                    }
                    std::hint::black_box(warm);
                    sp -= 1;
                    (child, meta) = (stack[sp].0, stack[sp].1);
                    continue;
                }
            }
            // Pop the next pending subtree that may still hold a closer hit
            // (its entry distance, tested as the slab test does, against the
            // current tmax).
            loop {
                if sp == 0 {
                    return best;
                }
                sp -= 1;
                let (c, m, t) = stack[sp];
                if t <= tmax + tmax.abs() * robust_slack() {
                    (child, meta) = (c, m);
                    break;
                }
            }
        }
    }
}
