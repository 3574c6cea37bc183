//! The nearest-one query ([`PhotonMap::nearest_filtered`]): the one nearest
//! accepted photon, as the precomputed-irradiance lookup reads it
//! (Christensen 1999), without the k-nearest heap.
//!
//! It walks the tree exactly as [`PhotonMap::k_nearest_filtered`] does —
//! down the stem near side first, testing each stem photon on the way,
//! scanning a bucket at the bottom, popping far sides
//! whose split plane is nearer than the best so far — but keeps one
//! `(squared distance, index)` instead of a heap: the radius shrinks to the
//! best photon's distance as soon as one is found. A bucket's distances
//! are computed at once ([`super::scan`]) and its candidates tried nearest
//! first, so the filter runs on the bucket's nearest photon (and the next
//! ones only if it is rejected) instead of on every photon nearer than the
//! best so far, and a bucket with no photon inside the radius costs its
//! distances only.
//!
//! # Ties
//!
//! A photon replaces the best only if it is strictly nearer (`d2 < best`).
//! So of the accepted photons at the least distance the one returned is the
//! **first in the traversal order**: at a stem node its own photon, then
//! the whole subtree on the query's side of its split plane (the right one
//! when the query lies on the plane), then the other subtree; a bucket in
//! storage order (the in-order of its subtree); trying a bucket's
//! candidates nearest first, ties in storage order, keeps the same one.
//! Pruning never changes that
//! photon: a subtree is skipped only if its bound (the squared distance to
//! the split plane, computed with the same float operations as a photon's
//! distance, so never above any of its photons' distances) is not below
//! the best, and then none of its photons could replace the best. The
//! k-nearest search with `k = 1` inserts the same photons in the same
//! order under the same strict test, so the two return the same photon
//! (test `nearest_is_k_nearest_one_with_ties`).

use glam::Vec3;

use super::scan::{box_d2, bucket_d2};
use super::{PhotonMap, BUCKET_CAP, STACK};
use crate::photon::photon::Photon;

impl PhotonMap {
    /// The nearest photon to `p` with squared distance `<= max_dist2` for
    /// which `accept` holds: `(heap index, squared distance)`, or `None`.
    /// Of accepted photons at equal least distance, the first in the
    /// traversal order (see the [module docs](self)); always the photon
    /// [`PhotonMap::k_nearest_filtered`] with `k = 1` finds. `accept` is
    /// called only for photons nearer than the best so far. A non-finite
    /// `p` or a negative or NaN `max_dist2` finds nothing.
    pub fn nearest_filtered(
        &self,
        p: Vec3,
        max_dist2: f32,
        accept: impl Fn(&Photon) -> bool,
    ) -> Option<(usize, f32)> {
        if self.photons.is_empty() || !(max_dist2 >= 0.0) || !p.is_finite() {
            return None;
        }
        // `d2 <= max_dist2` as the strict `d2 < next_up(max_dist2)`, as in
        // the k-nearest search.
        let mut r2 = if max_dist2 < f32::INFINITY {
            f32::from_bits(max_dist2.to_bits() + 1)
        } else {
            f32::INFINITY
        };
        let mut best = u32::MAX;
        let q = [p.x, p.y, p.z];
        let n_stem = self.stem.len();
        let mut stack = [(0u32, 0f32); STACK];
        let mut d2s = [0u32; BUCKET_CAP];
        let mut sp = 0usize;
        let mut node = 0usize;
        loop {
            while node < n_stem {
                let s = self.stem[node];
                let axis = self.stem_axis[node] as usize;
                let delta = q[axis.min(2)] - s.split;
                let dx = q[0] - s.pos[0];
                let dy = q[1] - s.pos[1];
                let dz = q[2] - s.pos[2];
                let d2 = dx * dx + dy * dy + dz * dz;
                if d2 < r2 && accept(&self.photons[node]) {
                    r2 = d2;
                    best = node as u32;
                }
                let left = 2 * node + 1;
                let (near, far) = if delta < 0.0 {
                    (left, left + 1)
                } else {
                    (left + 1, left)
                };
                let dd = delta * delta;
                if dd < r2 && sp < STACK {
                    stack[sp] = (far as u32, dd);
                    sp += 1;
                }
                node = near;
            }
            // The bucket, unless its box is outside the radius: its
            // distances at once (vectorised), then its candidates nearest
            // first: the first accepted one is the bucket's answer (of
            // equal distances, the first in storage order: the one the scan
            // in order would keep).
            let b = node - n_stem;
            if box_d2(q, &self.bucket_box[b]) < r2 {
                let (xs, ys, zs, ids) = self.bucket(b);
                let len = ids.len();
                let mut least = bucket_d2(q, xs, ys, zs, &mut d2s);
                while f32::from_bits(least) < r2 {
                    let Some(j) = d2s[..len].iter().position(|&d| d == least) else {
                        break;
                    };
                    if accept(&self.photons[ids[j] as usize]) {
                        r2 = f32::from_bits(least);
                        best = ids[j];
                        break;
                    }
                    // Rejected: the next nearest (u32::MAX is a NaN: never
                    // below the radius).
                    d2s[j] = u32::MAX;
                    least = d2s[..len].iter().copied().min().unwrap_or(u32::MAX);
                }
            }
            loop {
                if sp == 0 {
                    return (best != u32::MAX).then_some((best as usize, r2));
                }
                sp -= 1;
                let (nd, dd) = stack[sp];
                if dd < r2 {
                    node = nd as usize;
                    break;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::photon::kdtree::Nearest;
    use crate::sampling::Sampler;

    /// Heap indices in the order the tie rule names: a stem node, its
    /// near subtree, its far subtree; a bucket's subtree in in-order.
    /// Written from the rule, not from the search.
    fn traversal_order(map: &PhotonMap, q: Vec3) -> Vec<usize> {
        fn inorder(i: usize, n: usize, v: &mut Vec<usize>) {
            if i < n {
                inorder(2 * i + 1, n, v);
                v.push(i);
                inorder(2 * i + 2, n, v);
            }
        }
        fn go(map: &PhotonMap, q: Vec3, i: usize, v: &mut Vec<usize>) {
            let n = map.len();
            if i >= n {
                return;
            }
            if i >= map.stem.len() {
                inorder(i, n, v);
                return;
            }
            v.push(i);
            let ph = map.photon(i);
            let axis = ph.axis_bits().min(2) as usize;
            let (near, far) = if q[axis] < ph.position[axis] {
                (2 * i + 1, 2 * i + 2)
            } else {
                (2 * i + 2, 2 * i + 1)
            };
            go(map, q, near, v);
            go(map, q, far, v);
        }
        let mut v = Vec::new();
        go(map, q, 0, &mut v);
        v
    }

    fn dist2(a: Vec3, b: [f32; 3]) -> f32 {
        // The search's expression, so distances compare exactly.
        let dx = a.x - b[0];
        let dy = a.y - b[1];
        let dz = a.z - b[2];
        dx * dx + dy * dy + dz * dz
    }

    /// Random maps whose positions sit on a coarse lattice (so many
    /// photons coincide and many are equally far from a query), with
    /// random normals, read through the radiance lookup's filter (normal
    /// within 25 degrees, a tangent-plane slab), which rejects most
    /// candidates. Against brute force: the same least distance (exactly:
    /// same f32 expression), the first photon at that distance in the
    /// rule's traversal order, and the k-nearest search's photon at k = 1.
    /// Queries at photons, at lattice points (ties at distance 0 and at
    /// every lattice distance) and anywhere, with radii from none to
    /// unbounded.
    #[test]
    fn nearest_is_k_nearest_one_with_ties() {
        let mut buf = Nearest::new(1);
        let mut ties = 0;
        let mut found = 0;
        let mut queries = 0;
        for (seed, n, cells) in [
            (1u64, 37, 3.0f32),
            (2, 300, 4.0),
            (3, 5000, 6.0),
            (4, 20_000, 12.0),
        ] {
            let photons: Vec<Photon> = (0..n)
                .map(|i| {
                    let mut s = Sampler::new(seed, i as u64, 0);
                    let p = Vec3::new(s.next_1d(), s.next_1d(), s.next_1d()) * cells;
                    let d = Vec3::new(s.next_1d(), s.next_1d(), s.next_1d()) - 0.5;
                    // A third of the normals along +z, the rest anywhere.
                    let d = if i % 3 == 0 { Vec3::Z } else { d.normalize() };
                    Photon::new(p.floor(), Vec3::splat(s.next_1d()), d)
                })
                .collect();
            let map = PhotonMap::build(photons);
            for i in 0..400u64 {
                let mut s = Sampler::new(seed, i, 1);
                let u = Vec3::new(s.next_1d(), s.next_1d(), s.next_1d()) * cells;
                let x = match i % 3 {
                    0 => map.photon(i as usize * 7919 % map.len()).position(),
                    1 => u.floor(),
                    _ => u - Vec3::splat(0.5),
                };
                let nrm = if i % 2 == 0 {
                    Vec3::Z
                } else {
                    (Vec3::new(s.next_1d(), s.next_1d(), s.next_1d()) - 0.5).normalize()
                };
                let half = [0.5f32, 2.0, f32::INFINITY][i as usize % 3];
                let accept = |ph: &Photon| {
                    (ph.position() - x).dot(nrm).abs() <= half && ph.direction().dot(nrm) >= 0.9
                };
                for r2 in [f32::INFINITY, 2.0, 1.0, 0.0] {
                    queries += 1;
                    let got = map.nearest_filtered(x, r2, accept);
                    map.k_nearest_filtered(x, 1, r2, accept, &mut buf);
                    assert_eq!(got, buf.iter().next(), "seed {seed} query {i} r2 {r2}");
                    let least = (0..map.len())
                        .filter(|&j| accept(map.photon(j)))
                        .map(|j| dist2(x, map.photon(j).position))
                        .filter(|&d| d <= r2)
                        .min_by(f32::total_cmp);
                    let Some(least) = least else {
                        assert_eq!(got, None, "seed {seed} query {i} r2 {r2}");
                        continue;
                    };
                    let at_least: Vec<usize> = traversal_order(&map, x)
                        .into_iter()
                        .filter(|&j| {
                            accept(map.photon(j)) && dist2(x, map.photon(j).position) == least
                        })
                        .collect();
                    ties += (at_least.len() > 1) as usize;
                    found += 1;
                    assert_eq!(
                        got,
                        Some((at_least[0], least)),
                        "seed {seed} query {i} r2 {r2}: {} at the least distance",
                        at_least.len()
                    );
                }
            }
        }
        // The cases the test is for occur: ties, misses, finds.
        assert!(ties > 500, "only {ties} tied queries");
        assert!(
            found < queries && found > queries / 2,
            "{found} of {queries}"
        );
    }

    #[test]
    fn degenerate_nearest_queries_find_nothing() {
        let map = PhotonMap::build(vec![Photon::new(Vec3::ZERO, Vec3::ONE, Vec3::Z)]);
        let all = |_: &Photon| true;
        assert_eq!(map.nearest_filtered(Vec3::ZERO, 0.0, all), Some((0, 0.0)));
        assert_eq!(map.nearest_filtered(Vec3::X, 0.5, all), None);
        assert_eq!(map.nearest_filtered(Vec3::NAN, 1.0, all), None);
        assert_eq!(map.nearest_filtered(Vec3::ZERO, f32::NAN, all), None);
        assert_eq!(map.nearest_filtered(Vec3::ZERO, -1.0, all), None);
        assert_eq!(map.nearest_filtered(Vec3::ZERO, 1.0, |_| false), None);
        let empty = PhotonMap::build(Vec::new());
        assert_eq!(empty.nearest_filtered(Vec3::ZERO, f32::INFINITY, all), None);
    }
}
