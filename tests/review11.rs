//! Branch `review`: a second read of the eleventh session's changes (the
//! analytic spheres beside Embree's triangles). Each test probes one
//! suspicion of the review; those kept add coverage that was missing.

#![cfg(feature = "embree")]

use std::sync::Arc;

use caustica::accel::bvh::Bvh;
use caustica::accel::embree::{EmbreeScene, ANALYTIC_SPHERES_MAX};
use caustica::accel::Accel;
use caustica::geometry::{Hit, Ray};
use caustica::sampling::{warp, Sampler};
use caustica::scene::instance::Instance;
use caustica::scene::{Geometry, TriangleMesh};

fn sphere(x: f32, y: f32, z: f32, radius: f32) -> Geometry {
    Geometry::Sphere {
        center: glam::Vec3::new(x, y, z),
        radius,
    }
}

/// Rays from a box around `[-1.5, 1.5]^3` in uniform directions, some with
/// `tmax` or `tmin` cut.
fn rays(n: u64, seed: u64) -> Vec<Ray> {
    (0..n)
        .map(|i| {
            let mut sm = Sampler::new(seed, i, 0);
            let o = glam::Vec3::new(sm.next_1d(), sm.next_1d(), sm.next_1d()) * 3.0 - 1.5;
            let mut r = Ray::new(o, warp::square_to_uniform_sphere(sm.next_2d()));
            match i % 5 {
                1 => r.tmax = 0.5,
                3 => r.tmin = 0.2,
                _ => {}
            }
            r
        })
        .collect()
}

/// Embree against the Rust BVH on `shapes`, one ray at a time and on every
/// batch route: the same shape hit or missed, `t` within `tol` relative
/// (both backends test top-level spheres with the same function, so 0 is
/// right there; Embree's own solvers for instanced spheres and triangles
/// round their own way), the same occlusion answers. Returns the hits per
/// shape, so a caller can check each shape was reached.
fn agree(shapes: &[&Geometry], tol: f32, what: &str) -> Vec<usize> {
    let e = EmbreeScene::build(shapes).unwrap();
    let b = Bvh::build(shapes);
    let rs = rays(6000, 21);
    let mut per_shape = vec![0; shapes.len()];
    let check = |a: &Option<Hit>, b: &Option<Hit>, route: &str| match (a, b) {
        (Some(x), Some(y)) => {
            assert_eq!(x.geom_id, y.geom_id, "{what} {route}: {x:?} {y:?}");
            assert!(
                (x.t - y.t).abs() <= tol * y.t.max(1.0),
                "{what} {route}: {x:?} {y:?}"
            );
        }
        _ => assert_eq!(a.is_some(), b.is_some(), "{what} {route}: {a:?} {b:?}"),
    };
    let one: Vec<Option<Hit>> = rs.iter().map(|r| e.intersect(r)).collect();
    for (r, h) in rs.iter().zip(&one) {
        let want = b.intersect(r);
        check(h, &want, "intersect");
        assert_eq!(e.occluded(r), b.occluded(r), "{what} occluded {r:?}");
        if let Some(h) = h {
            per_shape[h.geom_id as usize] += 1;
        }
    }
    type Route = fn(&EmbreeScene, &[Ray], &mut [Option<Hit>]);
    let routes: [(&str, Route); 4] = [
        ("batch", |s, r, h| s.intersect_batch(r, h)),
        ("coherent", |s, r, h| s.intersect_batch_coherent(r, h)),
        ("packets16", |s, r, h| s.intersect_packets16(r, h)),
        ("packets8", |s, r, h| s.intersect_packets8(r, h)),
    ];
    for len in [1usize, 5, 16, 17, 64] {
        for (k, chunk) in rs.chunks(len).enumerate() {
            for (name, route) in routes {
                let mut hits = vec![None; chunk.len()];
                route(&e, chunk, &mut hits);
                for (i, h) in hits.iter().enumerate() {
                    check(h, &one[k * len + i], name);
                }
            }
            let mut occ = vec![false; chunk.len()];
            e.occluded_batch(chunk, &mut occ);
            let want: Vec<bool> = chunk.iter().map(|r| e.occluded(r)).collect();
            assert_eq!(occ, want, "{what} occluded_batch, batches of {len}");
        }
    }
    per_shape
}

/// A scene of spheres alone (Embree's own scene left empty), one of them
/// invalid (radius 0, dropped by both backends), one inside another.
#[test]
fn spheres_alone_leave_embree_empty_and_agree_with_the_bvh() {
    let (a, bad, inner, c) = (
        sphere(0.0, 0.0, 0.0, 1.0),
        sphere(0.5, 0.5, 0.5, 0.0),
        sphere(0.2, 0.0, 0.0, 0.3),
        sphere(1.2, 1.2, -1.0, 0.4),
    );
    let hits = agree(&[&a, &bad, &inner, &c], 0.0, "spheres alone");
    assert!(
        hits[0] > 1000 && hits[1] == 0 && hits[2] > 50 && hits[3] > 50,
        "{hits:?}"
    );
}

/// Top-level spheres tested in Rust beside an instanced sphere (a
/// non-uniform scale: Embree's sphere in a child scene) and a triangle
/// mesh; and the same with one sphere more than [`ANALYTIC_SPHERES_MAX`]
/// (all in Embree). Embree's sphere and triangle solvers round apart from
/// the Rust ones: `t` within 1e-4 relative.
#[test]
fn analytic_spheres_beside_instanced_spheres_and_meshes() {
    let ball = Arc::new(sphere(0.0, 0.0, 0.0, 0.5));
    let m = glam::DAffine3::from_scale_rotation_translation(
        glam::DVec3::new(1.0, 0.4, 0.7),
        glam::DQuat::from_rotation_z(0.3),
        glam::DVec3::new(-0.6, 0.5, 0.2),
    );
    let inst = Geometry::Instance(Instance::new(ball, m).unwrap());
    let floor = Geometry::Mesh(TriangleMesh {
        positions: vec![
            glam::Vec3::new(-1.5, -1.0, -1.5),
            glam::Vec3::new(1.5, -1.0, -1.5),
            glam::Vec3::new(1.5, -1.0, 1.5),
            glam::Vec3::new(-1.5, -1.0, 1.5),
        ],
        normals: None,
        uvs: None,
        indices: vec![[0, 1, 2], [0, 2, 3]],
    });
    let spheres: Vec<Geometry> = (0..ANALYTIC_SPHERES_MAX + 1)
        .map(|k| {
            let t = k as f32 / ANALYTIC_SPHERES_MAX as f32;
            sphere(
                1.4 * (6.0 * t).cos(),
                -0.7 + 1.2 * t,
                1.4 * (6.0 * t).sin(),
                0.25,
            )
        })
        .collect();
    for extra in [false, true] {
        let n = if extra {
            spheres.len()
        } else {
            spheres.len() - 1
        };
        let mut shapes: Vec<&Geometry> = vec![&inst, &floor];
        shapes.extend(spheres[..n].iter());
        let hits = agree(
            &shapes,
            1e-4,
            if extra { "17 spheres" } else { "16 spheres" },
        );
        assert!(
            hits[0] > 50 && hits[1] > 200 && hits[2..].iter().all(|&h| h > 5),
            "{hits:?}"
        );
    }
}
