//! The photon map against a brute-force linear scan, on distributions that
//! stress the tree (clusters, ties, degenerate extents), and its structure
//! (heap order, left balance, kd invariant, determinism).

use super::*;
use crate::photon::photon::FLAG_USER_MASK;
use crate::sampling::Sampler;

fn photon_at(p: Vec3) -> Photon {
    Photon::new(p, Vec3::ONE, Vec3::Z)
}

fn uniform(n: usize, seed: u64) -> Vec<Photon> {
    (0..n)
        .map(|i| {
            let mut s = Sampler::new(seed, i as u64, 0);
            photon_at(Vec3::new(s.next_1d(), s.next_1d(), s.next_1d()) * 2.0 - Vec3::ONE)
        })
        .collect()
}

fn gaussian(s: &mut Sampler) -> f32 {
    let u1 = s.next_1d().max(1e-7);
    let u2 = s.next_1d();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f32::consts::PI * u2).cos()
}

/// Gaussian blobs of very different sizes and populations.
fn clustered(n: usize, seed: u64) -> Vec<Photon> {
    let centres = [
        (Vec3::new(0.3, -0.2, 0.1), 0.01),
        (Vec3::new(-0.5, 0.5, 0.5), 0.1),
        (Vec3::new(0.8, 0.8, -0.8), 0.001),
        (Vec3::new(0.0, 0.0, 0.0), 0.3),
    ];
    (0..n)
        .map(|i| {
            let mut s = Sampler::new(seed, i as u64, 0);
            let (c, sigma) = centres[i % centres.len()];
            let g = Vec3::new(gaussian(&mut s), gaussian(&mut s), gaussian(&mut s));
            photon_at(c + g * sigma)
        })
        .collect()
}

fn collinear(n: usize, seed: u64) -> Vec<Photon> {
    (0..n)
        .map(|i| {
            let mut s = Sampler::new(seed, i as u64, 0);
            // Quantised so that many photons coincide.
            let t = (s.next_1d() * 64.0).floor() / 64.0;
            photon_at(Vec3::new(1.0, 2.0, 3.0) + Vec3::new(1.0, -0.5, 0.25) * t)
        })
        .collect()
}

fn planar(n: usize, seed: u64) -> Vec<Photon> {
    (0..n)
        .map(|i| {
            let mut s = Sampler::new(seed, i as u64, 0);
            photon_at(Vec3::new(s.next_1d(), s.next_1d(), 0.0))
        })
        .collect()
}

/// An integer lattice: every query has many photons at equal distances.
fn lattice(side: usize) -> Vec<Photon> {
    let mut v = Vec::new();
    for x in 0..side {
        for y in 0..side {
            for z in 0..side {
                v.push(photon_at(Vec3::new(x as f32, y as f32, z as f32)));
            }
        }
    }
    v
}

fn dist2(a: Vec3, b: [f32; 3]) -> f32 {
    // The same expression as the query's, so distances compare exactly.
    let dx = a.x - b[0];
    let dy = a.y - b[1];
    let dz = a.z - b[2];
    dx * dx + dy * dy + dz * dz
}

/// Brute force: photons with `d2 <= max_dist2` passing `accept`, sorted by
/// distance.
fn brute(
    map: &PhotonMap,
    p: Vec3,
    max_dist2: f32,
    accept: &dyn Fn(&Photon) -> bool,
) -> Vec<(usize, f32)> {
    let mut v: Vec<(usize, f32)> = map
        .photons()
        .iter()
        .enumerate()
        .map(|(i, ph)| (i, dist2(p, ph.position)))
        .filter(|&(i, d)| d <= max_dist2 && accept(map.photon(i)))
        .collect();
    v.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    v
}

/// Checks one query against brute force: the same count, the same sorted
/// distances (exactly: the same f32 expression), every photon strictly
/// inside the k-th distance present, indices distinct and their distances
/// true, and `max_dist2` as documented.
fn check(
    map: &PhotonMap,
    p: Vec3,
    k: usize,
    max_dist2: f32,
    accept: Option<&dyn Fn(&Photon) -> bool>,
    out: &mut Nearest,
) {
    let all = |_: &Photon| true;
    let acc: &dyn Fn(&Photon) -> bool = accept.unwrap_or(&all);
    match accept {
        Some(f) => map.k_nearest_filtered(p, k, max_dist2, f, out),
        None => map.k_nearest(p, k, max_dist2, out),
    }
    let want = brute(map, p, max_dist2, acc);
    let expect_len = want.len().min(k);
    let ctx = format!("p={p:?} k={k} r2={max_dist2} n={}", map.len());
    assert_eq!(out.len(), expect_len, "{ctx}");
    let mut got: Vec<(usize, f32)> = out.iter().collect();
    for &(i, d) in &got {
        assert!(i < map.len(), "{ctx}");
        assert_eq!(
            d,
            dist2(p, map.photon(i).position),
            "{ctx}: stored distance"
        );
        assert!(acc(map.photon(i)), "{ctx}: rejected photon returned");
    }
    got.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    let mut ids: Vec<usize> = got.iter().map(|g| g.0).collect();
    ids.dedup();
    assert_eq!(ids.len(), got.len(), "{ctx}: duplicate index");
    let gd: Vec<f32> = got.iter().map(|g| g.1).collect();
    let wd: Vec<f32> = want[..expect_len].iter().map(|g| g.1).collect();
    assert_eq!(gd, wd, "{ctx}: distances");
    if expect_len > 0 {
        let kth = wd[expect_len - 1];
        let inner_got: Vec<usize> = {
            let mut v: Vec<usize> = got.iter().filter(|g| g.1 < kth).map(|g| g.0).collect();
            v.sort();
            v
        };
        let inner_want: Vec<usize> = {
            let mut v: Vec<usize> = want.iter().filter(|g| g.1 < kth).map(|g| g.0).collect();
            v.sort();
            v
        };
        assert_eq!(inner_got, inner_want, "{ctx}: set inside the k-th distance");
    }
    if k > 0 && expect_len == k {
        assert_eq!(out.max_dist2(), wd[k - 1], "{ctx}: radius of a full query");
    } else {
        assert_eq!(
            out.max_dist2().to_bits(),
            max_dist2.to_bits(),
            "{ctx}: radius"
        );
    }
    assert_eq!(
        out.farthest_dist2(),
        wd.last().copied().unwrap_or(0.0),
        "{ctx}"
    );
}

fn query_points(map: &PhotonMap, n: usize, seed: u64) -> Vec<Vec3> {
    let b = map.bounds();
    let (lo, ext) = if b.is_empty() {
        (Vec3::splat(-1.0), Vec3::splat(2.0))
    } else {
        (b.min, b.extent())
    };
    let mut v = Vec::new();
    for i in 0..n {
        let mut s = Sampler::new(seed, i as u64, 1);
        let u = Vec3::new(s.next_1d(), s.next_1d(), s.next_1d());
        match i % 3 {
            // At a photon (distance 0, often coincident ones).
            0 if !map.is_empty() => v.push(map.photon(i * 7919 % map.len()).position()),
            // Inside the bounds, and a little outside.
            1 => v.push(lo + ext * u),
            _ => v.push(lo - ext * 0.25 + ext * 1.5 * u),
        }
    }
    v
}

fn check_distribution(photons: Vec<Photon>, queries: usize) {
    check_map(PhotonMap::build(photons), queries);
}

fn check_map(map: PhotonMap, queries: usize) {
    let b = map.bounds();
    let diag2 = if b.is_empty() {
        1.0
    } else {
        b.extent().length_squared()
    };
    let mut out = Nearest::new(8);
    for (qi, p) in query_points(&map, queries, 11).into_iter().enumerate() {
        for k in [1usize, 2, 8, 50, 200] {
            for r2 in [f32::INFINITY, diag2 * 1e-3, diag2 * 1e-6, 0.0] {
                check(&map, p, k, r2, None, &mut out);
            }
        }
        if qi % 8 == 0 {
            check(&map, p, 500, f32::INFINITY, None, &mut out);
        }
    }
}

#[test]
fn knn_matches_brute_force_uniform() {
    for n in [4, 31, 32, 33, 63, 64, 65, 1000, 5000] {
        check_distribution(uniform(n, n as u64), 60);
    }
}

#[test]
fn knn_matches_brute_force_clustered() {
    check_distribution(clustered(20_000, 3), 120);
}

#[test]
fn knn_matches_brute_force_collinear_and_planar() {
    check_distribution(collinear(3000, 5), 60);
    check_distribution(planar(3000, 6), 60);
}

#[test]
fn knn_matches_brute_force_with_ties() {
    check_distribution(lattice(12), 90);
}

#[test]
fn coincident_photons() {
    // All at one point: the build does not recurse forever, queries return
    // k of them at distance 0.
    let p = Vec3::new(0.25, -3.0, 7.5);
    let map = PhotonMap::build(vec![photon_at(p); 50_000]);
    assert_eq!(map.len(), 50_000);
    let mut out = Nearest::new(64);
    map.k_nearest(p, 50, 1.0, &mut out);
    assert_eq!(out.len(), 50);
    assert!(out.iter().all(|(_, d)| d == 0.0));
    assert_eq!(out.max_dist2(), 0.0);
    map.k_nearest(p, 50, 0.0, &mut out);
    assert_eq!(out.len(), 50);
    map.k_nearest(p + Vec3::X, 50, 0.5, &mut out);
    assert!(out.is_empty());
    assert_eq!(out.max_dist2(), 0.5);
    for q in query_points(&map, 9, 4) {
        check(&map, q, 50, f32::INFINITY, None, &mut out);
    }
}

#[test]
fn tiny_maps_and_large_k() {
    for n in 0..=3 {
        let photons = uniform(n, 40 + n as u64);
        let map = PhotonMap::build(photons);
        assert_eq!(map.len(), n);
        assert_eq!(map.is_empty(), n == 0);
        let mut out = Nearest::new(0);
        for p in query_points(&map, 12, 2) {
            for k in [0usize, 1, 2, 3, 4, 100] {
                for r2 in [f32::INFINITY, 0.5, 0.0] {
                    check(&map, p, k, r2, None, &mut out);
                }
            }
        }
    }
    // k larger than the map: every photon, radius = the search radius.
    let map = PhotonMap::build(uniform(1000, 9));
    let mut out = Nearest::new(0);
    map.k_nearest(Vec3::ZERO, 5000, f32::INFINITY, &mut out);
    assert_eq!(out.len(), 1000);
    assert_eq!(out.max_dist2(), f32::INFINITY);
    check(&map, Vec3::ZERO, 5000, 2.0, None, &mut out);
    // A huge k allocates no more than the map.
    map.k_nearest(Vec3::ZERO, usize::MAX, f32::INFINITY, &mut out);
    assert_eq!(out.len(), 1000);
    assert!(out.buf.capacity() < 10_000);
}

#[test]
fn zero_radius_returns_exact_matches_only() {
    let map = PhotonMap::build(lattice(6));
    let mut out = Nearest::new(8);
    map.k_nearest(Vec3::new(2.0, 3.0, 4.0), 8, 0.0, &mut out);
    assert_eq!(out.len(), 1);
    assert_eq!(
        map.photon(out.iter().next().unwrap().0).position(),
        Vec3::new(2.0, 3.0, 4.0)
    );
    map.k_nearest(Vec3::new(2.0, 3.0, 4.001), 8, 0.0, &mut out);
    assert!(out.is_empty());
    // The boundary is inclusive: the 6 neighbours at distance exactly 1.
    map.k_nearest(Vec3::new(2.0, 3.0, 4.0), 20, 1.0, &mut out);
    assert_eq!(out.len(), 7);
}

#[test]
fn filtered_query() {
    let map = PhotonMap::build(clustered(10_000, 21));
    let mut out = Nearest::new(8);
    let pos_x = |ph: &Photon| ph.position[0] > 0.0;
    for p in query_points(&map, 90, 5) {
        for k in [1usize, 10, 50, 300] {
            for r2 in [f32::INFINITY, 0.01, 1e-5] {
                check(&map, p, k, r2, Some(&pos_x), &mut out);
            }
        }
    }
    // Rejecting everything finds nothing and keeps the search radius.
    map.k_nearest_filtered(Vec3::ZERO, 10, 0.5, |_| false, &mut out);
    assert!(out.is_empty());
    assert_eq!(out.max_dist2(), 0.5);
    // A filter on the user flags, which the build keeps.
    let mut photons = uniform(4000, 22);
    for (i, ph) in photons.iter_mut().enumerate() {
        ph.set_flags(if i % 3 == 0 { 1 << 2 } else { 0 });
    }
    let map = PhotonMap::build(photons);
    let caustic = |ph: &Photon| ph.flags() & (1 << 2) != 0;
    assert_eq!(map.photons().iter().filter(|p| caustic(p)).count(), 1334);
    for p in query_points(&map, 30, 6) {
        check(&map, p, 40, f32::INFINITY, Some(&caustic), &mut out);
    }
}

#[test]
fn non_finite_positions_are_dropped() {
    let mut photons = uniform(500, 30);
    photons.push(photon_at(Vec3::new(f32::NAN, 0.0, 0.0)));
    photons.push(photon_at(Vec3::new(0.0, f32::INFINITY, 0.0)));
    photons.push(photon_at(Vec3::splat(f32::NEG_INFINITY)));
    photons.insert(0, photon_at(Vec3::splat(f32::NAN)));
    let map = PhotonMap::build(photons);
    assert_eq!(map.len(), 500);
    assert!(map.photons().iter().all(|p| p.position().is_finite()));
    assert!(map.bounds().min.is_finite() && map.bounds().max.is_finite());
    let mut out = Nearest::new(8);
    map.k_nearest(Vec3::ZERO, 1000, f32::INFINITY, &mut out);
    assert_eq!(out.len(), 500);
    // All-NaN input is an empty map.
    let map = PhotonMap::build(vec![photon_at(Vec3::splat(f32::NAN)); 10]);
    assert!(map.is_empty());
    assert!(map.bounds().is_empty());
    map.k_nearest(Vec3::ZERO, 10, 1.0, &mut out);
    assert!(out.is_empty());
}

#[test]
fn degenerate_queries_return_nothing() {
    let map = PhotonMap::build(uniform(2000, 31));
    let mut out = Nearest::new(8);
    for (p, r2) in [
        (Vec3::new(f32::NAN, 0.0, 0.0), 1.0),
        (Vec3::splat(f32::INFINITY), f32::INFINITY),
        (Vec3::ZERO, f32::NAN),
        (Vec3::ZERO, -1.0),
        (Vec3::ZERO, f32::NEG_INFINITY),
    ] {
        map.k_nearest(p, 8, r2, &mut out);
        assert!(out.is_empty(), "{p:?} {r2}");
        map.k_nearest_filtered(p, 8, r2, |_| true, &mut out);
        assert!(out.is_empty(), "{p:?} {r2}");
    }
    map.k_nearest(Vec3::ZERO, 0, 1.0, &mut out);
    assert!(out.is_empty());
}

/// In-order traversal of the heap, as heap indices.
fn inorder_of_heap(n: usize) -> Vec<usize> {
    fn go(i: usize, n: usize, v: &mut Vec<usize>) {
        if i < n {
            go(2 * i + 1, n, v);
            v.push(i);
            go(2 * i + 2, n, v);
        }
    }
    let mut v = Vec::new();
    go(0, n, &mut v);
    v
}

#[test]
fn inorder_index_is_the_inorder_traversal() {
    for n in 1..600 {
        let order = inorder_of_heap(n);
        for (j, &i) in order.iter().enumerate() {
            assert_eq!(inorder_index(i, n), j, "n={n} i={i}");
        }
        for j in 0..n {
            assert_eq!(inorder_index(heap_index(j, n), n), j, "n={n} j={j}");
        }
        // left_size is the size of node 0's left subtree.
        assert_eq!(left_size(n), inorder_index(0, n), "n={n}");
    }
}

/// Heap order, left balance (the shape is implicit: n nodes, children at
/// 2i+1, 2i+2), the kd invariant for every node against every descendant,
/// leaf flags, the permutation, and the bucket ranges.
#[test]
fn tree_structure() {
    for (n, photons) in [
        (1usize, uniform(1, 1)),
        (2, uniform(2, 1)),
        (7, uniform(7, 2)),
        (100, clustered(100, 3)),
        (1000, collinear(1000, 4)),
        (5000, uniform(5000, 5)),
        (3000, lattice(15)[..3000].to_vec()),
    ] {
        check_structure(n, photons, usize::MAX);
    }
}

/// The checks of [`tree_structure`] on the map of `photons` built with the
/// parallel median split above `split` photons.
fn check_structure(n: usize, photons: Vec<Photon>, split: usize) {
    {
        let mut before: Vec<[u8; 20]> = photons.iter().map(|p| p.to_bytes()).collect();
        let map = PhotonMap::build_splitting_above(photons, split);
        assert_eq!(map.len(), n);
        let h = map.photons();
        for i in 0..n {
            let a = h[i].axis_bits();
            if 2 * i + 1 >= n {
                assert_eq!(a, FLAG_LEAF, "n={n} i={i}");
                continue;
            }
            assert!(a < 3, "n={n} i={i}");
            let s = h[i].position[a as usize];
            let mut stack = vec![(2 * i + 1, true), (2 * i + 2, false)];
            while let Some((j, left)) = stack.pop() {
                if j >= n {
                    continue;
                }
                let c = h[j].position[a as usize];
                assert!(if left { c <= s } else { c >= s }, "n={n} i={i} j={j}");
                stack.push((2 * j + 1, left));
                stack.push((2 * j + 2, left));
            }
        }
        // Same photons (up to the axis bits).
        let mut after: Vec<[u8; 20]> = h
            .iter()
            .map(|p| {
                let mut q = *p;
                q.set_flags(p.flags() & FLAG_USER_MASK);
                q.to_bytes()
            })
            .collect();
        before.sort();
        after.sort();
        assert_eq!(before, after, "n={n}");
        // Buckets and stem photons tile the tree: every photon is once in a
        // bucket or in the stem, at its own coordinates.
        let nb = map.bucket_start.len() - 1;
        assert_eq!(map.stem.len() + 1, nb);
        let mut seen = vec![false; n];
        for i in 0..map.stem.len() {
            seen[i] = true;
            assert_eq!(map.stem[i].pos, h[i].position);
        }
        for b in 0..nb {
            let lo = map.bucket_start[b] as usize;
            let hi = map.bucket_start[b + 1] as usize;
            let len = hi - lo;
            let c = &map.buckets[4 * lo..4 * hi];
            // Padding: a whole number of lanes, the photons first, then
            // fewer than a lane's worth at +inf.
            assert_eq!(len % BUCKET_LANES, 0, "n={n} b={b}");
            let real = c[3 * len..].iter().filter(|&&i| i != u32::MAX).count();
            assert!(
                real > 0 && real <= BUCKET_MAX && len - real < BUCKET_LANES,
                "n={n} b={b}"
            );
            for j in real..len {
                assert_eq!(c[3 * len + j], u32::MAX, "n={n} b={b}");
                for a in 0..3 {
                    assert_eq!(f32::from_bits(c[a * len + j]), f32::INFINITY);
                }
            }
            let bb = map.bucket_box[b];
            for j in 0..real {
                let pos = [c[j], c[len + j], c[2 * len + j]].map(f32::from_bits);
                for a in 0..3 {
                    assert!(bb[a] <= pos[a] && pos[a] <= bb[3 + a], "n={n} b={b}: box");
                }
            }
            for a in 0..6 {
                // Tight: every face touches a photon.
                let touches = (0..real).any(|j| f32::from_bits(c[(a % 3) * len + j]) == bb[a]);
                assert!(touches, "n={n} b={b}: box not tight");
            }
            for j in 0..real {
                let id = c[3 * len + j] as usize;
                assert!(!seen[id]);
                seen[id] = true;
                let pos = [c[j], c[len + j], c[2 * len + j]].map(f32::from_bits);
                assert_eq!(pos, h[id].position, "n={n}");
            }
        }
        assert!(seen.iter().all(|&s| s), "n={n}");
    }
}

#[test]
fn build_is_deterministic_across_thread_counts() {
    let photons = clustered(60_000, 8);
    let build_with = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| PhotonMap::build(photons.clone()))
    };
    let a = build_with(1);
    let b = build_with(2);
    let bytes =
        |m: &PhotonMap| -> Vec<[u8; 20]> { m.photons().iter().map(|p| p.to_bytes()).collect() };
    assert!(bytes(&a) == bytes(&b));
    assert_eq!(a.buckets, b.buckets);
    assert_eq!(a.bucket_start, b.bucket_start);
    assert_eq!(a.bytes(), b.bytes());
}

#[test]
fn bytes_and_bounds() {
    let map = PhotonMap::build(uniform(100_000, 12));
    let per = map.bytes() as f64 / map.len() as f64;
    assert!((35.0..=40.0).contains(&per), "{per} bytes/photon");
    let b = map.bounds();
    assert!(b.min.cmpge(Vec3::splat(-1.0)).all() && b.max.cmple(Vec3::ONE).all());
    assert!(b.extent().min_element() > 1.99);
    // An empty map holds only its bucket-offset sentinels and the one
    // (empty) bucket's box.
    assert_eq!(PhotonMap::build(Vec::new()).bytes(), 8 + 24);
}

#[test]
fn nearest_buffer_is_reused() {
    let map = PhotonMap::build(uniform(10_000, 13));
    let mut out = Nearest::new(100);
    let cap = out.buf.capacity();
    for p in query_points(&map, 50, 14) {
        map.k_nearest(p, 100, f32::INFINITY, &mut out);
        assert_eq!(out.len(), 100);
    }
    assert_eq!(out.buf.capacity(), cap);
}

/// Photons with no two coordinates equal on any axis (integers, exact in
/// f32), in a scrambled order: no median is ever tied.
fn distinct(n: usize) -> Vec<Photon> {
    assert!(n < 1 << 24 && !n.is_multiple_of(7) && !n.is_multiple_of(11) && !n.is_multiple_of(13));
    (0..n)
        .map(|i| {
            let c = |a: usize| ((i * a + 3) % n) as f32;
            photon_at(Vec3::new(c(7), c(11), c(13)) * 1e-3)
        })
        .collect()
}

/// Without ties at a median, the parallel split builds the serial balance's
/// tree photon for photon (the same set on each side of every median); the
/// threshold is lowered so that small maps go through many levels of it.
#[test]
fn parallel_split_builds_the_serial_tree_without_ties() {
    for (n, split) in [(3001usize, 40usize), (60_001, 700), (150_001, 1 << 16)] {
        let p = distinct(n);
        let a = PhotonMap::build_splitting_above(p.clone(), usize::MAX);
        let b = PhotonMap::build_splitting_above(p, split);
        let bytes =
            |m: &PhotonMap| -> Vec<[u8; 20]> { m.photons().iter().map(|p| p.to_bytes()).collect() };
        assert!(bytes(&a) == bytes(&b), "n={n} split={split}");
        assert_eq!(a.buckets, b.buckets);
        assert_eq!(a.bucket_start, b.bucket_start);
    }
}

/// With ties (lattice, quantised collinear, planar, coincident photons) the
/// parallel split puts tied photons on either side of a median by their
/// order, so the tree may differ from the serial one: it must still be a
/// left-balanced kd-tree of the same photons answering every query as the
/// brute-force scan does, and the same for any thread count.
#[test]
fn parallel_split_with_ties_is_a_valid_tree() {
    for split in [1usize, 33, 500] {
        check_structure(3000, lattice(15)[..3000].to_vec(), split);
        check_structure(1000, collinear(1000, 4), split);
        check_structure(2000, planar(2000, 6), split);
        check_structure(999, vec![photon_at(Vec3::new(0.5, 0.5, 0.5)); 999], split);
        check_structure(5000, clustered(5000, 5), split);
    }
    check_map(PhotonMap::build_splitting_above(lattice(12), 50), 90);
    check_map(PhotonMap::build_splitting_above(collinear(3000, 5), 64), 60);
    check_map(PhotonMap::build_splitting_above(planar(3000, 6), 100), 60);
    check_map(
        PhotonMap::build_splitting_above(clustered(20_000, 3), 300),
        120,
    );
    let photons = lattice(20);
    let build_with = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| PhotonMap::build_splitting_above(photons.clone(), 100))
    };
    let (a, b) = (build_with(1), build_with(2));
    let bytes =
        |m: &PhotonMap| -> Vec<[u8; 20]> { m.photons().iter().map(|p| p.to_bytes()).collect() };
    assert!(bytes(&a) == bytes(&b));
    assert_eq!(a.buckets, b.buckets);
}

/// `build_from_raw` packs as `Photon::new` does, in order.
#[test]
fn build_from_raw_is_build_of_the_packed_photons() {
    use crate::photon::trace::RawPhoton;
    let raw: Vec<RawPhoton> = (0..20_000u64)
        .map(|i| {
            let mut s = Sampler::new(4, i, 0);
            RawPhoton {
                position: Vec3::new(s.next_1d(), s.next_1d(), (i % 7) as f32),
                power: Vec3::new(s.next_1d(), 0.5, 2.0),
                direction: Vec3::new(s.next_1d() - 0.5, 1.0, -0.3),
                bounce: 1,
                normal: Vec3::Y,
            }
        })
        .collect();
    let packed: Vec<Photon> = raw
        .iter()
        .map(|p| Photon::new(p.position, p.power, p.direction))
        .collect();
    let a = PhotonMap::build(packed);
    let b = PhotonMap::build_from_raw(&raw);
    let bytes =
        |m: &PhotonMap| -> Vec<[u8; 20]> { m.photons().iter().map(|p| p.to_bytes()).collect() };
    assert!(bytes(&a) == bytes(&b));
}

/// The parallel extent the top levels of [`balance`] take above
/// [`PAR_EXTENT`] is the serial one bit for bit (min and max are exact), so
/// the split axes, and the tree, do not change: on uniform, clustered,
/// planar and collinear photons (ties, zero extents), sizes around the
/// threshold and the task size.
#[test]
fn parallel_extent_is_the_serial_extent() {
    let keys = |v: &[Photon]| -> Vec<Key> {
        v.iter()
            .enumerate()
            .map(|(i, p)| Key {
                k: p.position.map(order_key),
                i: i as u32,
            })
            .collect()
    };
    for (name, photons) in [
        ("uniform", uniform(PAR_EXTENT + 3, 21)),
        ("clustered", clustered(2 * PAR_EXTENT + 1, 22)),
        ("planar", planar(PAR_EXTENT + SPLIT_CHUNK / 2, 23)),
        ("collinear", collinear(3 * SPLIT_CHUNK + 7, 24)),
        ("one", uniform(1, 25)),
    ] {
        let k = keys(&photons);
        for n in [k.len(), k.len() / 2 + 1] {
            let (a, b) = (key_extent(&k[..n]), par_key_extent(&k[..n]));
            assert_eq!(
                a.to_array().map(f32::to_bits),
                b.to_array().map(f32::to_bits),
                "{name}, {n} photons"
            );
        }
    }
}
