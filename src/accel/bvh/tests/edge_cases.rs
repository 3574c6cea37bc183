//! The BVH's edge cases: watertightness on shared edges and vertices, rays
//! in face planes and along axes, spheres from inside, exact values and
//! inclusive t ranges, large and degenerate triangles, slivers, empty and
//! single-primitive scenes, degenerate rays, coincident primitives and
//! adversarial depth; each against the brute-force loop where it applies.

use super::*;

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
            Geometry::Cylinder(_)
            | Geometry::Instance(_)
            | Geometry::Curves(_)
            | Geometry::SdfGrid(_) => {}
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
