//! Tests of the BVH against a brute-force loop over all primitives that uses
//! the same triangle and sphere functions, plus watertightness, robustness
//! and degenerate-input cases.

use super::primitives::{intersect_triangle_dyn, triangle_normal, TriRay};
use super::*;
use crate::accel::sphere::intersect_sphere;
use crate::scene::TriangleMesh;

mod edge_cases;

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
        // Tested in tests/shapes.rs and tests/coverage_loader6.rs.
        Geometry::Cylinder(_)
        | Geometry::Instance(_)
        | Geometry::Curves(_)
        | Geometry::SdfGrid(_) => None,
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
