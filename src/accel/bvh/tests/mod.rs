//! Tests of the BVH against a brute-force loop over all primitives that uses
//! the same triangle and sphere functions, plus watertightness, robustness
//! and degenerate-input cases.

use super::primitives::{intersect_sphere, intersect_triangle_dyn, triangle_normal, TriRay};
use super::*;
use crate::scene::TriangleMesh;

/// splitmix64 (Steele, Lea, Flood 2014): tiny, deterministic.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.f32()
    }
    fn vec(&mut self, lo: f32, hi: f32) -> Vec3 {
        Vec3::new(self.range(lo, hi), self.range(lo, hi), self.range(lo, hi))
    }
    /// Uniform on the unit sphere.
    fn dir(&mut self) -> Vec3 {
        let z = self.range(-1.0, 1.0);
        let phi = self.range(0.0, std::f32::consts::TAU);
        let s = (1.0 - z * z).max(0.0).sqrt();
        Vec3::new(s * phi.cos(), s * phi.sin(), z)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

fn mesh(positions: Vec<Vec3>, indices: Vec<[u32; 3]>) -> Geometry {
    Geometry::Mesh(TriangleMesh {
        positions,
        normals: None,
        uvs: None,
        indices,
    })
}

/// `n` random triangles in [-1, 1]^3, mostly small, some large and some
/// slivers.
fn soup(rng: &mut Rng, n: usize) -> Geometry {
    let mut pos = Vec::with_capacity(3 * n);
    let mut idx = Vec::with_capacity(n);
    for i in 0..n {
        let c = rng.vec(-1.0, 1.0);
        let s = match rng.below(10) {
            0 => 0.8,
            1..=3 => 0.2,
            _ => 0.05,
        };
        let a = c + rng.vec(-s, s);
        let b = c + rng.vec(-s, s);
        let mut d = c + rng.vec(-s, s);
        if rng.below(8) == 0 {
            // Sliver: third vertex almost on the first edge.
            d = a.lerp(b, rng.f32()) + rng.vec(-1e-5, 1e-5);
        }
        pos.extend([a, b, d]);
        let k = 3 * i as u32;
        idx.push([k, k + 1, k + 2]);
    }
    mesh(pos, idx)
}

fn random_spheres(rng: &mut Rng, n: usize) -> Vec<Geometry> {
    (0..n)
        .map(|_| Geometry::Sphere {
            center: rng.vec(-1.0, 1.0),
            radius: rng.range(0.01, 0.3),
        })
        .collect()
}

/// A ray from around the scene through a random point of it, with a random
/// (non-unit) direction length and sometimes a finite `[tmin, tmax]`.
fn random_ray(rng: &mut Rng, scale: f32) -> Ray {
    let o = rng.vec(-1.5, 1.5) * scale;
    let d = if rng.below(2) == 0 {
        (rng.vec(-1.0, 1.0) * scale - o) * rng.range(0.1, 3.0)
    } else {
        rng.dir() * rng.range(0.01, 10.0)
    };
    let mut r = Ray::new(o, d);
    match rng.below(4) {
        0 => {
            r.tmin = rng.range(0.0, 0.5);
            r.tmax = r.tmin + rng.range(0.0, 1.0);
        }
        1 => r.tmax = rng.range(0.0, 2.0),
        _ => {}
    }
    r
}

/// The hit of one primitive, computed as the BVH computes it.
fn prim_hit(shapes: &[&Geometry], g: usize, i: usize, ray: &Ray, tmax: f32) -> Option<Hit> {
    let tri = TriRay::new(ray.o, ray.d);
    match shapes[g] {
        Geometry::Mesh(_) => {
            let [p0, p1, p2] = mesh_triangle(shapes[g], i as u32)?;
            let (t, u, v) = intersect_triangle_dyn(&tri, p0, p1, p2, ray.tmin, tmax)?;
            Some(Hit {
                t,
                geom_id: g as u32,
                prim_id: i as u32,
                u,
                v,
                ng: triangle_normal(p0, p1, p2).unwrap(),
            })
        }
        Geometry::Sphere { center, radius } => {
            sphere_bounds(*center, *radius)?;
            let t = intersect_sphere(ray.o, ray.d, *center, *radius, ray.tmin, tmax)?;
            Some(Hit {
                t,
                geom_id: g as u32,
                prim_id: 0,
                u: 0.0,
                v: 0.0,
                ng: (ray.at(t) - *center).normalize(),
            })
        }
        // Tested in tests/shapes.rs.
        Geometry::Cylinder(_) | Geometry::Instance(_) => None,
    }
}

/// Closest hit by testing every primitive.
fn brute(shapes: &[&Geometry], ray: &Ray) -> Option<Hit> {
    let mut best: Option<Hit> = None;
    let mut tmax = ray.tmax;
    for (g, s) in shapes.iter().enumerate() {
        for i in 0..s.primitive_count() {
            if let Some(h) = prim_hit(shapes, g, i, ray, tmax) {
                tmax = h.t;
                best = Some(h);
            }
        }
    }
    best
}

/// Compare the BVH with brute force on `rays`; returns the number of hits.
fn check_against_brute(bvh: &Bvh, shapes: &[&Geometry], rays: &[Ray]) -> usize {
    let mut hits = 0;
    for (k, ray) in rays.iter().enumerate() {
        let got = bvh.intersect(ray);
        let want = brute(shapes, ray);
        match (got, want) {
            (None, None) => {}
            (Some(g), Some(w)) => {
                hits += 1;
                assert_eq!(g.t, w.t, "ray {k}: {ray:?}\n got {g:?}\nwant {w:?}");
                if (g.geom_id, g.prim_id) == (w.geom_id, w.prim_id) {
                    assert_eq!(g, w, "ray {k}: same primitive, different record");
                } else {
                    // A tie: the BVH's primitive must hit at the same t.
                    let again = prim_hit(
                        shapes,
                        g.geom_id as usize,
                        g.prim_id as usize,
                        ray,
                        ray.tmax,
                    )
                    .expect("reported primitive does not hit");
                    assert_eq!(again.t, w.t, "ray {k}: not a tie");
                }
            }
            (g, w) => panic!("ray {k}: {ray:?}\n got {g:?}\nwant {w:?}"),
        }
        assert_eq!(
            bvh.occluded(ray),
            want.is_some(),
            "ray {k}: occlusion {ray:?}"
        );
    }
    hits
}

/// Structural invariants: every slot's box holds its subtree / primitives,
/// leaves partition the primitive array, every node is reached once and
/// after its parent (depth first), the depth is within the stack bound.
fn check_structure(bvh: &Bvh) {
    let s = bvh.stats();
    let contains = |outer: &Aabb, inner: &Aabb| {
        (0..3).all(|a| outer.min[a] <= inner.min[a] && inner.max[a] <= outer.max[a])
    };
    let mut covered = vec![0u32; bvh.prims.len()];
    let mut leaf = |first: u32, count: u32, b: &Aabb| {
        let (lo, hi) = (first as usize, (first + count) as usize);
        for (c, p) in covered[lo..hi].iter_mut().zip(&bvh.prims[lo..hi]) {
            *c += 1;
            let pb = if p.geom & SPHERE_BIT != 0 {
                sphere_bounds(p.p0, p.p1.x).unwrap()
            } else {
                let mut pb = Aabb::from_point(p.p0);
                pb.grow(p.p1);
                pb.grow(p.p2);
                pb
            };
            assert!(contains(b, &pb));
        }
    };
    let (mut max_depth, mut leaves) = (0, 0);
    if bvh.root.1 & INTERIOR_BIT == 0 {
        assert!(bvh.nodes.is_empty());
        leaf(bvh.root.0, bvh.root.1, &bvh.bounds);
        leaves += (bvh.root.1 > 0) as usize;
    } else {
        let mut seen = vec![0u32; bvh.nodes.len()];
        let mut stack = vec![(0usize, 1u32, bvh.bounds)];
        while let Some((i, depth, parent)) = stack.pop() {
            seen[i] += 1;
            let n = &bvh.nodes[i];
            let mut slots = 0;
            for k in 0..4 {
                let b = n.bounds(k);
                if n.meta[k] & INTERIOR_BIT != 0 {
                    slots += 1;
                    assert!(contains(&parent, &b));
                    let c = n.child[k] as usize;
                    assert!(c > i, "depth-first order");
                    stack.push((c, depth + 1, b));
                } else if n.meta[k] > 0 {
                    slots += 1;
                    assert!(contains(&parent, &b));
                    leaves += 1;
                    max_depth = max_depth.max(depth);
                    leaf(n.child[k], n.meta[k], &b);
                } else {
                    assert!(b.is_empty(), "empty slot with a box");
                }
            }
            assert!(slots >= 2, "a node has two to four children");
        }
        assert!(seen.iter().all(|&c| c == 1), "every node reached once");
    }
    assert!(
        covered.iter().all(|&c| c == 1),
        "leaves must partition the primitives"
    );
    assert_eq!(leaves, s.leaves);
    assert_eq!(max_depth, s.max_depth);
    assert!(s.max_depth <= MAX_DEPTH / 2);
    assert_eq!(s.nodes, bvh.nodes.len());
}

#[test]
fn node_layouts_have_the_documented_sizes() {
    assert_eq!(std::mem::size_of::<Node>(), 32);
    assert_eq!(std::mem::size_of::<Node4>(), 128);
    assert_eq!(std::mem::align_of::<Node4>(), 64);
    assert_eq!(std::mem::size_of::<Prim>(), 44);
}

#[test]
fn random_soups_match_brute_force() {
    for (seed, n) in [
        (1u64, 1usize),
        (2, 2),
        (3, 7),
        (4, 64),
        (5, 1000),
        (6, 6000),
    ] {
        let mut rng = Rng(seed);
        let g = soup(&mut rng, n);
        let shapes = [&g];
        let bvh = Bvh::build(&shapes);
        check_structure(&bvh);
        let rays: Vec<Ray> = (0..1500).map(|_| random_ray(&mut rng, 1.0)).collect();
        let hits = check_against_brute(&bvh, &shapes, &rays);
        if n >= 64 {
            assert!(hits > 100, "n={n}: only {hits} hits; the test is too weak");
        }
    }
}

#[test]
fn mixed_meshes_and_spheres_match_brute_force() {
    let mut rng = Rng(77);
    let mut geoms = vec![soup(&mut rng, 300), mesh(vec![], vec![])];
    geoms.extend(random_spheres(&mut rng, 40));
    geoms.push(soup(&mut rng, 500));
    geoms.push(Geometry::Sphere {
        center: Vec3::ZERO,
        radius: 2.0,
    }); // encloses everything: rays start inside it
    let shapes: Vec<&Geometry> = geoms.iter().collect();
    let bvh = Bvh::build(&shapes);
    check_structure(&bvh);
    let rays: Vec<Ray> = (0..3000).map(|_| random_ray(&mut rng, 1.0)).collect();
    let hits = check_against_brute(&bvh, &shapes, &rays);
    assert!(hits > 1000);
}

#[test]
fn large_soup_parallel_build_matches_brute_force() {
    // Above the parallel-binning threshold (2^16 primitives).
    let mut rng = Rng(9);
    let g = soup(&mut rng, 70_000);
    let shapes = [&g];
    let bvh = Bvh::build(&shapes);
    check_structure(&bvh);
    let s = bvh.stats();
    assert!(s.max_leaf_size <= build::MAX_LEAF);
    let rays: Vec<Ray> = (0..150).map(|_| random_ray(&mut rng, 1.0)).collect();
    check_against_brute(&bvh, &shapes, &rays);
}

#[test]
fn build_is_deterministic_across_thread_counts() {
    let mut rng = Rng(5);
    let mut geoms = vec![soup(&mut rng, 80_000)];
    geoms.extend(random_spheres(&mut rng, 100));
    let shapes: Vec<&Geometry> = geoms.iter().collect();
    let build_with = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| Bvh::build(&shapes))
    };
    let a = build_with(1);
    for threads in [2, 3, 8] {
        let b = build_with(threads);
        assert!(a.nodes == b.nodes, "nodes differ with {threads} threads");
        assert_eq!(a.root, b.root);
        assert!(
            a.prims == b.prims,
            "primitives differ with {threads} threads"
        );
        assert_eq!(a.max_depth, b.max_depth);
    }
}

/// An `n` x `n` height field over [0, 1]^2 with jittered vertices and small
/// random heights (slopes below 0.25 for n = 24), two triangles per cell,
/// alternating diagonals.
fn height_field(rng: &mut Rng, n: usize, scale: f32) -> Geometry {
    let mut pos = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let x = i as f32 / n as f32
                + rng.range(-0.3, 0.3) / n as f32 * ((i % n != 0) as u32 as f32);
            let y = j as f32 / n as f32
                + rng.range(-0.3, 0.3) / n as f32 * ((j % n != 0) as u32 as f32);
            pos.push(Vec3::new(x, y, rng.range(-0.002, 0.002)) * scale);
        }
    }
    let v = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    let mut idx = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1));
            if (i + j) % 2 == 0 {
                idx.push([a, b, c]);
                idx.push([a, c, d]);
            } else {
                idx.push([a, b, d]);
                idx.push([b, c, d]);
            }
        }
    }
    mesh(pos, idx)
}

#[test]
fn watertight_on_shared_edges_and_vertices() {
    let mut rng = Rng(2024);
    for scale in [1.0f32, 1e-4, 1e5] {
        let g = height_field(&mut rng, 24, scale);
        let Geometry::Mesh(m) = &g else {
            unreachable!()
        };
        let shapes = [&g];
        let bvh = Bvh::build(&shapes);
        let n = 24;
        let interior = |k: usize| {
            let (i, j) = (k % (n + 1), k / (n + 1));
            i > 0 && i < n && j > 0 && j < n
        };
        // Targets: interior vertices and the midpoints of interior edges.
        let mut targets: Vec<Vec3> = (0..m.positions.len())
            .filter(|&k| interior(k))
            .map(|k| m.positions[k])
            .collect();
        for t in &m.indices {
            for e in 0..3 {
                let (a, b) = (t[e] as usize, t[(e + 1) % 3] as usize);
                if interior(a) || interior(b) {
                    targets.push((m.positions[a] + m.positions[b]) * 0.5);
                }
            }
        }
        let mut misses = 0;
        let mut total = 0;
        for target in &targets {
            for k in 0..6 {
                // From above and below, oblique, and exactly axis-aligned
                // (zero direction components, ±0).
                let (o, d) = match k {
                    0 => (
                        target + Vec3::new(0.0, 0.0, scale),
                        Vec3::new(0.0, 0.0, -1.0),
                    ),
                    1 => (
                        target - Vec3::new(0.0, 0.0, scale),
                        Vec3::new(-0.0, 0.0, 1.0),
                    ),
                    _ => {
                        // Steeper than the surface anywhere (slope > 0.57),
                        // so the line crosses it exactly once, near target.
                        let mut dir = rng.dir();
                        dir.z = dir.z.abs().max(0.5) * if k % 2 == 0 { 1.0 } else { -1.0 };
                        let o = *target - dir * scale * rng.range(0.5, 2.0);
                        (o, *target - o)
                    }
                };
                let ray = Ray::new(o, d);
                total += 1;
                let hit = bvh.intersect(&ray);
                if hit.is_none() || !bvh.occluded(&ray) || brute(&shapes, &ray).is_none() {
                    misses += 1;
                }
                if let Some(h) = hit {
                    assert_eq!(Some(h.t), brute(&shapes, &ray).map(|b| b.t));
                }
            }
        }
        assert_eq!(misses, 0, "scale {scale}: {misses} of {total} rays leaked");
    }
}

#[test]
fn ray_in_box_face_plane_with_zero_direction_components() {
    // Triangle A in the plane z = 0, triangle B in the plane x = 1 standing on
    // it. Rays travel in z = 0 (d.z = ±0, so the box's lower z slab gives
    // 0 * inf = NaN) and meet B exactly on its bottom edge.
    let g = mesh(
        vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(1.0, 2.0, 0.0),
            Vec3::new(1.0, 0.5, 1.0),
        ],
        vec![[0, 1, 2], [3, 4, 5]],
    );
    let shapes = [&g];
    let bvh = Bvh::build(&shapes);
    for y in [0.0f32, 0.25, 0.5, 0.9] {
        for dz in [0.0f32, -0.0] {
            for dy in [0.0f32, -0.0] {
                let ray = Ray::new(Vec3::new(-1.0, y, 0.0), Vec3::new(2.0, dy, dz));
                let h = bvh
                    .intersect(&ray)
                    .expect("edge-on ray must hit the wall's edge");
                assert_eq!((h.geom_id, h.prim_id), (0, 1));
                assert_eq!(h.t, 1.0);
                assert!(bvh.occluded(&ray));
                assert_eq!(brute(&shapes, &ray).map(|b| b.t), Some(1.0));
            }
        }
    }
    // Along the top face of the box (z = 1 = max z), hitting B's apex.
    let ray = Ray::new(Vec3::new(-1.0, 0.5, 1.0), Vec3::new(1.0, 0.0, 0.0));
    assert_eq!(bvh.intersect(&ray).map(|h| h.t), Some(2.0));
}

#[test]
fn axis_aligned_rays_on_a_lattice_match_brute_force() {
    // Vertices on a coarse lattice and rays with exactly zero components
    // that start on lattice planes: many slabs hit exactly 0 * inf.
    let mut rng = Rng(31);
    let mut pos = Vec::new();
    let mut idx = Vec::new();
    let lat = |rng: &mut Rng| {
        Vec3::new(
            rng.below(5) as f32,
            rng.below(5) as f32,
            rng.below(5) as f32,
        ) * 0.25
    };
    for i in 0..400u32 {
        pos.extend([lat(&mut rng), lat(&mut rng), lat(&mut rng)]);
        idx.push([3 * i, 3 * i + 1, 3 * i + 2]);
    }
    let g = mesh(pos, idx);
    let shapes = [&g];
    let bvh = Bvh::build(&shapes);
    check_structure(&bvh);
    let mut rays = Vec::new();
    for _ in 0..3000 {
        let o = lat(&mut rng) * 1.5 - Vec3::splat(0.25);
        let axis = rng.below(3);
        let mut d = [0.0f32; 3];
        for (a, c) in d.iter_mut().enumerate() {
            let sign = if rng.below(2) == 0 { 1.0 } else { -1.0 };
            *c = if a == axis {
                sign * rng.range(0.5, 2.0)
            } else if rng.below(3) == 0 {
                sign * 0.25
            } else {
                sign * 0.0
            };
        }
        rays.push(Ray::new(o, Vec3::from_array(d)));
    }
    let hits = check_against_brute(&bvh, &shapes, &rays);
    assert!(hits > 300);
}

#[test]
fn sphere_from_inside_hits_the_far_side() {
    let mut rng = Rng(11);
    let c = Vec3::new(1.0, -2.0, 0.5);
    let r = 3.0;
    let g = Geometry::Sphere {
        center: c,
        radius: r,
    };
    let shapes = [&g];
    let bvh = Bvh::build(&shapes);
    for _ in 0..1000 {
        let o = c + rng.dir() * rng.range(0.0, 0.99) * r;
        let d = rng.dir() * rng.range(0.01, 100.0);
        let ray = Ray::new(o, d);
        let h = bvh.intersect(&ray).expect("a ray from inside must hit");
        let p = ray.at(h.t);
        assert!(
            ((p - c).length() - r).abs() < 1e-5 * r,
            "{p} is not on the sphere"
        );
        assert!(
            h.ng.dot(d) > 0.0,
            "outward normal faces along an outgoing ray"
        );
        assert!((h.ng.length() - 1.0).abs() < 1e-6);
        assert_eq!((h.geom_id, h.prim_id, h.u, h.v), (0, 0, 0.0, 0.0));
        // The segment up to just before the wall is free.
        assert!(!bvh.occluded(&Ray {
            tmax: h.t * 0.999,
            ..ray
        }));
        assert!(bvh.occluded(&ray));
    }
}

#[test]
fn sphere_exact_values_and_unnormalised_directions() {
    let g = Geometry::Sphere {
        center: Vec3::ZERO,
        radius: 1.0,
    };
    let bvh = Bvh::build(&[&g]);
    for (len, t) in [(1.0f32, 4.0f32), (2.0, 2.0), (0.5, 8.0), (4.0, 1.0)] {
        let ray = Ray::new(Vec3::new(0.0, 0.0, -5.0), Vec3::new(0.0, 0.0, len));
        let h = bvh.intersect(&ray).unwrap();
        assert_eq!(h.t, t);
        assert_eq!(h.ng, Vec3::new(0.0, 0.0, -1.0));
    }
    // Far from the sphere and nearly tangent: the stable form stays accurate.
    let ray = Ray::new(Vec3::new(0.0, 0.999, -1e4), Vec3::new(0.0, 0.0, 1.0));
    let h = bvh.intersect(&ray).unwrap();
    let expect = 1e4 - (1.0f64 - 0.999f64 * 0.999).sqrt();
    assert!((h.t as f64 - expect).abs() < 2e-3, "t = {}", h.t);
    // Shadow ray between two points outside, blocked; segment stopping short.
    let a = Vec3::new(-3.0, 0.1, 0.0);
    let b = Vec3::new(3.0, 0.0, 0.2);
    let seg = Ray {
        o: a,
        d: b - a,
        tmin: 0.0,
        tmax: 1.0 - 1e-4,
    };
    assert!(bvh.occluded(&seg));
    assert!(!bvh.occluded(&Ray { tmax: 0.3, ..seg }));
    // Missing rays.
    assert!(bvh
        .intersect(&Ray::new(Vec3::new(0.0, 1.01, -5.0), Vec3::Z))
        .is_none());
    assert!(bvh
        .intersect(&Ray::new(Vec3::new(0.0, 0.0, -5.0), -Vec3::Z))
        .is_none());
}

#[test]
fn t_range_is_inclusive_at_both_ends() {
    let tri = mesh(
        vec![
            Vec3::new(-1.0, -1.0, 2.0),
            Vec3::new(3.0, -1.0, 2.0),
            Vec3::new(-1.0, 3.0, 2.0),
        ],
        vec![[0, 1, 2]],
    );
    let sph = Geometry::Sphere {
        center: Vec3::new(10.0, 0.0, 0.0),
        radius: 1.0,
    };
    for (g, o, d) in [
        (&tri, Vec3::ZERO, Vec3::new(0.1, 0.2, 0.7)),
        (&sph, Vec3::new(10.3, 0.2, -5.0), Vec3::new(0.0, 0.0, 1.3)),
    ] {
        let bvh = Bvh::build(&[g]);
        let t = bvh.intersect(&Ray::new(o, d)).unwrap().t;
        let at = |tmin: f32, tmax: f32| Ray { o, d, tmin, tmax };
        assert_eq!(bvh.intersect(&at(0.0, t)).map(|h| h.t), Some(t));
        assert_eq!(bvh.intersect(&at(t, t)).map(|h| h.t), Some(t));
        assert_eq!(bvh.intersect(&at(t, f32::INFINITY)).map(|h| h.t), Some(t));
        assert!(bvh.occluded(&at(t, t)));
        assert!(bvh.intersect(&at(0.0, next_down(t))).is_none());
        assert!(!bvh.occluded(&at(0.0, next_down(t))));
        // Past the first hit: nothing for the triangle, the far side of the
        // sphere.
        let beyond = bvh.intersect(&at(next_up(t), f32::INFINITY)).map(|h| h.t);
        match g {
            Geometry::Mesh(_) => assert_eq!(beyond, None),
            Geometry::Sphere { .. } => assert!(beyond.unwrap() > t + 1.0),
            Geometry::Cylinder(_) | Geometry::Instance(_) => {}
        }
        // An empty range never hits.
        assert!(bvh.intersect(&at(next_up(t), t)).is_none());
    }
}

fn next_up(t: f32) -> f32 {
    crate::geometry::next_float_up(t)
}

fn next_down(t: f32) -> f32 {
    crate::geometry::next_float_down(t)
}

#[test]
fn barycentrics_and_normal_convention() {
    let p = [
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(2.0, 0.0, 1.0),
        Vec3::new(0.0, 4.0, 1.0),
    ];
    let g = mesh(p.to_vec(), vec![[0, 1, 2]]);
    let bvh = Bvh::build(&[&g]);
    let mut rng = Rng(3);
    for _ in 0..200 {
        let (u, v) = (rng.f32(), rng.f32());
        let (u, v) = if u + v > 1.0 {
            (1.0 - u, 1.0 - v)
        } else {
            (u, v)
        };
        let target = (1.0 - u - v) * p[0] + u * p[1] + v * p[2];
        let o = target + rng.dir() * 3.0;
        let h = bvh.intersect(&Ray::new(o, target - o)).unwrap();
        assert!(
            (h.u - u).abs() < 1e-5 && (h.v - v).abs() < 1e-5,
            "{h:?} vs ({u}, {v})"
        );
        assert!((h.t - 1.0).abs() < 1e-5);
        assert_eq!(h.ng, Vec3::Z); // (p1-p0) x (p2-p0) = +z, either side
    }
}

#[test]
fn distance_is_accurate_for_large_triangles_hit_near_the_origin() {
    // Rays leaving points just off large triangles (vertices 4 units away,
    // hits at t ~ 0.01): the distance must agree with an f64 reference to a
    // few ulps of the ray's scale across the surface (Woop et al.'s
    // interpolated distance is off by ~30 ulps here).
    let mut rng = Rng(6);
    let (mut worst, mut hits) = (0.0f64, 0);
    for _ in 0..300 {
        let c = rng.vec(-1.0, 1.0);
        let p = [
            c + rng.dir() * 4.0,
            c + rng.dir() * 4.0,
            c + rng.dir() * 4.0,
        ];
        let g = mesh(p.to_vec(), vec![[0, 1, 2]]);
        let bvh = Bvh::build(&[&g]);
        let n = triangle_normal(p[0], p[1], p[2]).unwrap();
        for _ in 0..20 {
            let (a, b) = (rng.f32(), rng.f32());
            let (a, b) = if a + b > 1.0 {
                (1.0 - a, 1.0 - b)
            } else {
                (a, b)
            };
            let target = p[0] + (p[1] - p[0]) * a + (p[2] - p[0]) * b;
            let o = target - n * rng.range(0.005, 0.02) + rng.dir() * 0.01;
            let mut d = rng.dir();
            if d.dot(n) < 0.0 {
                d = -d;
            }
            let ray = Ray::new(o, d);
            let Some(h) = bvh.intersect(&ray) else {
                continue;
            };
            hits += 1;
            let (pd, od, dd) = (p.map(|v| v.as_dvec3()), o.as_dvec3(), d.as_dvec3());
            let nd = (pd[1] - pd[0]).cross(pd[2] - pd[0]);
            let t_ref = (pd[0] - od).dot(nd) / dd.dot(nd);
            let scale = (h.t as f64).max(o.abs().max_element() as f64);
            let cos = dd.dot(nd.normalize()).abs();
            worst = worst.max((h.t as f64 - t_ref).abs() / scale * cos);
        }
    }
    assert!(hits > 3000, "{hits} hits");
    assert!(worst < 4e-7, "distance error {worst:e} of the ray's scale");
}

#[test]
fn degenerate_triangles_never_hit() {
    let g = mesh(
        vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(f32::NAN, 0.0, 0.0),
            Vec3::new(f32::INFINITY, 1.0, 0.0),
        ],
        vec![
            [0, 0, 1],  // repeated vertex
            [0, 1, 2],  // collinear
            [1, 1, 1],  // a point
            [0, 1, 3],  // NaN vertex
            [0, 1, 4],  // infinite vertex
            [0, 1, 99], // index out of range
        ],
    );
    let shapes = [&g];
    let bvh = Bvh::build(&shapes);
    assert_eq!(bvh.stats().primitives, 0);
    for o in [
        Vec3::new(1.0, 0.0, 1.0),
        Vec3::new(0.5, 0.0, -1.0),
        Vec3::new(1.0, -1.0, 0.0),
    ] {
        for target in [
            Vec3::ZERO,
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.5, 0.0, 0.0),
        ] {
            let ray = Ray::new(o, target - o);
            assert!(bvh.intersect(&ray).is_none());
            assert!(!bvh.occluded(&ray));
            assert!(brute(&shapes, &ray).is_none());
        }
    }
    // Exactly collinear triangles also never pass the edge test itself.
    let tri = TriRay::new(Vec3::new(1.0, 0.0, 1.0), Vec3::new(0.0, 0.0, -1.0));
    let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::X * 2.0);
    assert!(intersect_triangle_dyn(&tri, a, b, c, 0.0, f32::INFINITY).is_none());
    assert!(intersect_triangle_dyn(&tri, a, a, b, 0.0, f32::INFINITY).is_none());
}

#[test]
fn slivers_and_tiny_triangles_match_brute_force() {
    let mut rng = Rng(99);
    let mut pos = Vec::new();
    let mut idx = Vec::new();
    for i in 0..500u32 {
        let a = rng.vec(-1.0, 1.0);
        let b = a + rng.dir() * rng.range(0.1, 1.0);
        // Third vertex within 1e-6 of the edge, or a triangle of size 1e-6.
        let c = if i % 2 == 0 {
            a.lerp(b, rng.f32()) + rng.dir() * 1e-6
        } else {
            a + rng.dir() * 1e-6
        };
        let b = if i % 2 == 0 { b } else { a + rng.dir() * 1e-6 };
        pos.extend([a, b, c]);
        idx.push([3 * i, 3 * i + 1, 3 * i + 2]);
    }
    let g = mesh(pos, idx);
    let shapes = [&g];
    let bvh = Bvh::build(&shapes);
    check_structure(&bvh);
    // Rays aimed at the slivers' edges.
    let Geometry::Mesh(m) = &g else {
        unreachable!()
    };
    let rays: Vec<Ray> = (0..3000)
        .map(|_| {
            let t = m.indices[rng.below(m.indices.len())];
            let target = m.positions[t[0] as usize].lerp(m.positions[t[1] as usize], rng.f32());
            let o = target + rng.dir() * 2.0;
            Ray::new(o, target - o)
        })
        .collect();
    let hits = check_against_brute(&bvh, &shapes, &rays);
    assert!(hits > 100);
}

#[test]
fn single_primitive_scenes() {
    let g = mesh(vec![Vec3::ZERO, Vec3::X, Vec3::Y], vec![[0, 1, 2]]);
    let bvh = Bvh::build(&[&g]);
    let s = bvh.stats();
    assert_eq!((s.nodes, s.leaves, s.primitives, s.max_depth), (0, 1, 1, 0));
    let h = bvh
        .intersect(&Ray::new(Vec3::new(0.25, 0.25, 1.0), -Vec3::Z))
        .unwrap();
    assert_eq!(
        (h.t, h.u, h.v, h.geom_id, h.prim_id),
        (1.0, 0.25, 0.25, 0, 0)
    );
    assert!(bvh
        .intersect(&Ray::new(Vec3::new(0.75, 0.75, 1.0), -Vec3::Z))
        .is_none());

    let s = Geometry::Sphere {
        center: Vec3::ZERO,
        radius: 1.0,
    };
    // The sphere is shape 1; shape 0 is an empty mesh.
    let empty = mesh(vec![], vec![]);
    let bvh = Bvh::build(&[&empty, &s]);
    let h = bvh
        .intersect(&Ray::new(Vec3::new(0.0, 0.0, 2.0), -Vec3::Z))
        .unwrap();
    assert_eq!((h.t, h.geom_id, h.prim_id), (1.0, 1, 0));
}

#[test]
fn empty_scenes_never_hit_and_never_panic() {
    let empty_mesh = mesh(vec![Vec3::ZERO], vec![]);
    let no_positions = mesh(vec![], vec![]);
    let zero_sphere = Geometry::Sphere {
        center: Vec3::ZERO,
        radius: 0.0,
    };
    let nan_sphere = Geometry::Sphere {
        center: Vec3::ZERO,
        radius: f32::NAN,
    };
    let scenes: Vec<Vec<&Geometry>> = vec![
        vec![],
        vec![&empty_mesh],
        vec![&no_positions, &empty_mesh],
        vec![&zero_sphere, &nan_sphere],
    ];
    let mut rng = Rng(1);
    for shapes in &scenes {
        let bvh = Bvh::build(shapes);
        assert_eq!(bvh.stats(), BvhStats::default());
        for _ in 0..50 {
            let ray = random_ray(&mut rng, 1.0);
            assert!(bvh.intersect(&ray).is_none());
            assert!(!bvh.occluded(&ray));
        }
        let mut hits = vec![
            Some(Hit {
                t: 0.0,
                geom_id: 0,
                prim_id: 0,
                u: 0.0,
                v: 0.0,
                ng: Vec3::Z
            });
            3
        ];
        let rays = [Ray::new(Vec3::ZERO, Vec3::X); 3];
        bvh.intersect_batch(&rays, &mut hits);
        assert!(hits.iter().all(|h| h.is_none()));
    }
}

#[test]
fn degenerate_rays_do_not_panic() {
    let mut rng = Rng(4);
    let g = soup(&mut rng, 200);
    let s = Geometry::Sphere {
        center: Vec3::ZERO,
        radius: 0.5,
    };
    let bvh = Bvh::build(&[&g, &s]);
    for ray in [
        Ray::new(Vec3::ZERO, Vec3::ZERO),
        Ray::new(Vec3::ZERO, Vec3::splat(f32::NAN)),
        Ray::new(Vec3::splat(f32::NAN), Vec3::X),
        Ray::new(Vec3::splat(f32::INFINITY), -Vec3::X),
        Ray {
            tmin: 1.0,
            tmax: 0.0,
            ..Ray::new(Vec3::splat(-2.0), Vec3::ONE)
        },
        Ray {
            tmin: f32::NAN,
            ..Ray::new(Vec3::splat(-2.0), Vec3::ONE)
        },
    ] {
        assert!(bvh.intersect(&ray).is_none(), "{ray:?}");
        assert!(!bvh.occluded(&ray), "{ray:?}");
    }
}

#[test]
fn identical_and_coincident_primitives_terminate() {
    // 2000 copies of one triangle (all centroids equal) and 50 copies of
    // one sphere.
    let tri = [Vec3::ZERO, Vec3::X, Vec3::Y];
    let pos: Vec<Vec3> = (0..2000).flat_map(|_| tri).collect();
    let idx: Vec<[u32; 3]> = (0..2000u32)
        .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
        .collect();
    let g = mesh(pos, idx);
    let s = Geometry::Sphere {
        center: Vec3::new(0.2, 0.2, 2.0),
        radius: 0.1,
    };
    let mut shapes = vec![&g];
    shapes.extend(std::iter::repeat_n(&s, 50));
    let bvh = Bvh::build(&shapes);
    check_structure(&bvh);
    assert!(bvh.stats().max_leaf_size <= build::MAX_LEAF);
    let ray = Ray::new(Vec3::new(0.2, 0.2, 5.0), -Vec3::Z);
    let h = bvh.intersect(&ray).unwrap();
    assert!((h.t - 2.9).abs() < 1e-6, "t = {}", h.t);
    assert!(h.geom_id >= 1);
    let ray = Ray::new(Vec3::new(0.2, 0.3, 1.0), -Vec3::Z);
    assert_eq!(
        bvh.intersect(&ray).map(|h| (h.t, h.geom_id)),
        Some((1.0, 0))
    );
}

#[test]
fn depth_is_bounded_for_adversarial_distributions() {
    // Triangles at geometrically growing distances: an unbounded SAH build
    // peels one off per level.
    let mut pos = Vec::new();
    let mut idx = Vec::new();
    for i in 0..3000u32 {
        let x = 1.02f32.powi(i as i32) - 1.0;
        let s = 1e-3 * (1.0 + x);
        pos.extend([
            Vec3::new(x, 0.0, 0.0),
            Vec3::new(x + s, 0.0, 0.0),
            Vec3::new(x, s, 0.1 * s),
        ]);
        idx.push([3 * i, 3 * i + 1, 3 * i + 2]);
    }
    let g = mesh(pos, idx);
    let shapes = [&g];
    let bvh = Bvh::build(&shapes);
    check_structure(&bvh);
    let mut rng = Rng(8);
    let xmax = 1.02f32.powi(3000);
    let rays: Vec<Ray> = (0..500)
        .map(|_| {
            let o = Vec3::new(
                rng.range(-1.0, 0.0),
                rng.range(-0.1, 0.1),
                rng.range(-0.1, 0.1),
            );
            let target = Vec3::new((rng.f32() * 40.0).exp2().min(xmax), 0.0, 0.0);
            Ray::new(o, target - o + rng.vec(-1e-3, 1e-3))
        })
        .collect();
    check_against_brute(&bvh, &shapes, &rays);
}

#[test]
fn depth_limit_falls_back_to_median_splits() {
    // A low depth limit forces the median fallback (and, below 2^limit
    // leaves, over-full leaves at the limit); the tree stays exact.
    let mut rng = Rng(17);
    let g = soup(&mut rng, 5000);
    let shapes = [&g];
    let rays: Vec<Ray> = (0..1000).map(|_| random_ray(&mut rng, 1.0)).collect();
    for limit in [2u32, 5, 9, 14, 20] {
        let bvh = Bvh::build_limited(&shapes, limit);
        check_structure(&bvh);
        let s = bvh.stats();
        // Binary leaves at depth <= limit - 1, two binary levels per level.
        assert!(s.max_depth <= limit / 2, "limit {limit}: {s}");
        if limit <= 9 {
            assert!(s.max_leaf_size > build::MAX_LEAF, "limit {limit}: {s}");
        } else {
            assert!(s.max_leaf_size <= build::MAX_LEAF, "limit {limit}: {s}");
        }
        check_against_brute(&bvh, &shapes, &rays);
    }
}

fn scaled(g: &Geometry, s: f32) -> Geometry {
    match g {
        Geometry::Mesh(m) => mesh(
            m.positions.iter().map(|p| *p * s).collect(),
            m.indices.clone(),
        ),
        Geometry::Sphere { center, radius } => Geometry::Sphere {
            center: *center * s,
            radius: *radius * s,
        },
        other => other.clone(),
    }
}

#[test]
fn scaled_scenes_give_the_same_relative_results() {
    let mut rng = Rng(12);
    let mut base = vec![soup(&mut rng, 2000)];
    base.extend(random_spheres(&mut rng, 20));
    let rays: Vec<Ray> = (0..2000).map(|_| random_ray(&mut rng, 1.0)).collect();
    let shapes: Vec<&Geometry> = base.iter().collect();
    let reference = Bvh::build(&shapes);
    let ref_hits: Vec<Option<Hit>> = rays.iter().map(|r| reference.intersect(r)).collect();

    // Powers of two scale every operation exactly: identical results.
    for s in [2f32.powi(-13), 2f32.powi(17)] {
        let geoms: Vec<Geometry> = base.iter().map(|g| scaled(g, s)).collect();
        let shapes: Vec<&Geometry> = geoms.iter().collect();
        let bvh = Bvh::build(&shapes);
        for (ray, want) in rays.iter().zip(&ref_hits) {
            // Scaling the direction too leaves t unchanged.
            let r = Ray {
                o: ray.o * s,
                d: ray.d * s,
                ..*ray
            };
            let got = bvh.intersect(&r);
            assert_eq!(got, *want);
            assert_eq!(bvh.occluded(&r), want.is_some());
        }
    }

    // 1e-4 and 1e5: rounding differs, so the results agree up to rays that
    // graze an edge; every scaled scene still matches its own brute force.
    for s in [1e-4f32, 1e5] {
        let geoms: Vec<Geometry> = base.iter().map(|g| scaled(g, s)).collect();
        let shapes: Vec<&Geometry> = geoms.iter().collect();
        let bvh = Bvh::build(&shapes);
        let scaled_rays: Vec<Ray> = rays
            .iter()
            .map(|r| Ray {
                o: r.o * s,
                d: r.d * s,
                ..*r
            })
            .collect();
        check_against_brute(&bvh, &shapes, &scaled_rays[..500]);
        let mut differ = 0;
        for (r, want) in scaled_rays.iter().zip(&ref_hits) {
            match (bvh.intersect(r), want) {
                (None, None) => {}
                (Some(g), Some(w)) if (g.geom_id, g.prim_id) == (w.geom_id, w.prim_id) => {
                    assert!(
                        (g.t - w.t).abs() <= 1e-4 * w.t.abs().max(1e-3),
                        "{} vs {}",
                        g.t,
                        w.t
                    );
                    assert!((g.ng - w.ng).length() < 1e-3);
                }
                _ => differ += 1,
            }
        }
        assert!(
            differ <= 4,
            "scale {s}: {differ} of {} rays differ",
            rays.len()
        );
    }
}

#[test]
fn stats_are_consistent() {
    let mut rng = Rng(21);
    let g = soup(&mut rng, 5000);
    let sp = random_spheres(&mut rng, 10);
    let mut shapes = vec![&g];
    shapes.extend(sp.iter());
    let bvh = Bvh::build(&shapes);
    let s = bvh.stats();
    assert_eq!(s.primitives, bvh.prims.len());
    assert!(s.primitives >= 5000 && s.primitives <= 5010);
    assert_eq!(s.bytes, 128 * s.nodes + 44 * s.primitives);
    assert!(s.sah_cost > 1.0);
    assert!(!format!("{s}").is_empty());
    check_structure(&bvh);
}

// --- Throughput (run with `cargo test --release --lib accel::bvh -- --ignored --nocapture`).

/// A UV sphere of radius 1 with `2 * rings * segments` triangles.
pub(super) fn uv_sphere(rings: usize, segments: usize) -> Geometry {
    let mut pos = Vec::new();
    for j in 0..=rings {
        let theta = std::f64::consts::PI * j as f64 / rings as f64;
        for i in 0..segments {
            let phi = std::f64::consts::TAU * i as f64 / segments as f64;
            pos.push(Vec3::new(
                (theta.sin() * phi.cos()) as f32,
                (theta.sin() * phi.sin()) as f32,
                theta.cos() as f32,
            ));
        }
    }
    let v = |i: usize, j: usize| (j * segments + i % segments) as u32;
    let mut idx = Vec::new();
    for j in 0..rings {
        for i in 0..segments {
            idx.push([v(i, j), v(i, j + 1), v(i + 1, j + 1)]);
            idx.push([v(i, j), v(i + 1, j + 1), v(i + 1, j)]);
        }
    }
    mesh(pos, idx)
}

/// CPU time of this thread in seconds, where Linux tells it (wall-clock
/// rates are meaningless on a shared machine), else `None`.
fn thread_cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns as f64 * 1e-9)
}

#[test]
#[ignore = "benchmark"]
fn throughput_tessellated_sphere() {
    use std::time::Instant;
    let g = uv_sphere(500, 1000); // 1M triangles (the pole rows are degenerate)
    let t0 = Instant::now();
    let bvh = Bvh::build(&[&g]);
    let build = t0.elapsed();
    println!("build: {:.3} s, {}", build.as_secs_f64(), bvh.stats());

    // Incoherent rays: origin uniform in [-2, 2]^3, direction uniform.
    let mut rng = Rng(42);
    let rays: Vec<Ray> = (0..1_000_000)
        .map(|_| Ray::new(rng.vec(-2.0, 2.0), rng.dir()))
        .collect();
    let rate = |name: &str, f: &dyn Fn(&Ray) -> bool| {
        let (w0, c0) = (Instant::now(), thread_cpu_seconds());
        let n = rays.iter().filter(|r| f(r)).count();
        let wall = w0.elapsed().as_secs_f64();
        let cpu = thread_cpu_seconds().zip(c0).map(|(c1, c0)| c1 - c0);
        let mrays = |s: f64| rays.len() as f64 / s / 1e6;
        match cpu {
            Some(c) => println!(
                "{name}: {:.2} Mrays/s per CPU second ({:.2} wall), {n} hits",
                mrays(c),
                mrays(wall)
            ),
            None => println!("{name}: {:.2} Mrays/s (wall), {n} hits", mrays(wall)),
        }
    };
    for _ in 0..3 {
        rate("intersect", &|r| bvh.intersect(r).is_some());
        rate("occluded ", &|r| bvh.occluded(r));
    }
}
