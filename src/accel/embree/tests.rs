//! Tests of the Embree wrapper against the crate's conventions, the batch
//! and packet entry points against one-ray calls, bit for bit.

use super::*;
use crate::scene::TriangleMesh;

fn triangle() -> Geometry {
    Geometry::Mesh(TriangleMesh {
        positions: vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ],
        indices: vec![[0, 1, 2]],
        ..Default::default()
    })
}

#[test]
fn triangle_hit_matches_crate_conventions() {
    let g = triangle();
    let s = EmbreeScene::build(&[&g]).unwrap();
    let r = Ray::new(Vec3::new(0.25, 0.5, 1.0), Vec3::new(0.0, 0.0, -1.0));
    let h = s.intersect(&r).expect("hit");
    assert_eq!((h.geom_id, h.prim_id), (0, 0));
    // t = 1 for this axis-aligned case, up to Embree's division: on
    // some ISAs (seen with AVX-512 kernels) it multiplies by a refined
    // reciprocal, which can land one f32 ulp (6e-8) off. 4 ulps allowed.
    assert!((h.t - 1.0).abs() <= 4.0 * f32::EPSILON, "t = {}", h.t);
    // p = (1-u-v) p0 + u p1 + v p2 = (u, v, 0).
    assert!((h.u - 0.25).abs() < 1e-6 && (h.v - 0.5).abs() < 1e-6);
    // (p1-p0) x (p2-p0) = +z.
    assert!((h.ng - Vec3::Z).length() < 1e-6, "ng = {:?}", h.ng);
    assert!(s.occluded(&r));
    let miss = Ray::new(Vec3::new(0.8, 0.8, 1.0), Vec3::new(0.0, 0.0, -1.0));
    assert!(s.intersect(&miss).is_none());
    assert!(!s.occluded(&miss));
}

#[test]
fn sphere_hit_from_outside_and_inside() {
    let g = Geometry::Sphere {
        center: Vec3::new(0.0, 0.0, 5.0),
        radius: 2.0,
    };
    let s = EmbreeScene::build(&[&g]).unwrap();
    let h = s
        .intersect(&Ray::new(Vec3::ZERO, Vec3::Z))
        .expect("outside hit");
    assert!((h.t - 3.0).abs() < 1e-5);
    assert!(
        (h.ng + Vec3::Z).length() < 1e-5,
        "outward normal, got {:?}",
        h.ng
    );
    let h = s
        .intersect(&Ray::new(Vec3::new(0.0, 0.0, 5.0), Vec3::Z))
        .expect("a ray from inside must hit the far side");
    assert!((h.t - 2.0).abs() < 1e-5);
    assert!(
        (h.ng - Vec3::Z).length() < 1e-5,
        "outward normal, got {:?}",
        h.ng
    );
}

#[test]
fn packets_and_streams_agree_with_single_rays() {
    let tri = triangle();
    let ball = Geometry::Sphere {
        center: Vec3::new(0.5, 0.5, -2.0),
        radius: 0.4,
    };
    let s = EmbreeScene::build(&[&tri, &ball]).unwrap();
    // 37 and 100 rays: partly filled last packets (37 = 4 x 8 + 5) and
    // streams (100 = 64 + 36); some hit the triangle, some pass it and
    // hit the sphere behind, some miss, some are cut short by tmax.
    for n in [1usize, 37, 100] {
        let rays: Vec<Ray> = (0..n)
            .map(|i| {
                let x = (i as f32 + 0.5) / n as f32 * 1.2 - 0.1;
                let mut r = Ray::new(Vec3::new(x, 0.45, 1.0), Vec3::new(0.0, 0.0, -1.0));
                if i % 7 == 3 {
                    r.tmax = 0.5;
                }
                r
            })
            .collect();
        let one: Vec<Option<Hit>> = rays.iter().map(|r| s.intersect(r)).collect();
        let occ_one: Vec<bool> = rays.iter().map(|r| s.occluded(r)).collect();
        if n > 1 {
            assert!(one.iter().any(|h| h.is_some_and(|h| h.geom_id == 1)));
            assert!(one.iter().any(|h| h.is_none()));
        }
        let mut hits = vec![None; n];
        let mut occ = vec![false; n];
        s.intersect_stream(&rays, &mut hits);
        s.occluded_stream(&rays, &mut occ);
        assert_eq!(hits, one, "rtcIntersect1M, {n} rays");
        assert_eq!(occ, occ_one, "rtcOccluded1M, {n} rays");
        s.intersect_stream_coherent(&rays, &mut hits);
        assert_eq!(hits, one, "rtcIntersect1M coherent, {n} rays");
        s.occluded_stream_coherent(&rays, &mut occ);
        assert_eq!(occ, occ_one, "rtcOccluded1M coherent, {n} rays");
        // Raw normals: the same hits, and `ng` normalises to the bits
        // of the unit one.
        for coherent in [false, true] {
            assert!(s.intersect_batch_raw_ng(&rays, &mut hits, coherent));
            for (a, b) in hits.iter_mut().zip(&one) {
                if let Some(a) = a {
                    a.ng = a.ng.normalize_or_zero();
                }
                assert_eq!(a, b, "raw ng, coherent {coherent}, {n} rays");
            }
        }
        s.intersect_packets8(&rays, &mut hits);
        s.occluded_packets8(&rays, &mut occ);
        // Packets run other kernels: the same primitives, distances
        // within 4 ulps (as in the triangle test above).
        for (a, b) in hits.iter().zip(&one) {
            match (a, b) {
                (Some(a), Some(b)) => {
                    assert_eq!((a.geom_id, a.prim_id), (b.geom_id, b.prim_id));
                    assert!((a.t - b.t).abs() <= 4.0 * f32::EPSILON * b.t, "{a:?} {b:?}");
                }
                (a, b) => assert_eq!(a.is_some(), b.is_some(), "{a:?} {b:?}"),
            }
        }
        assert_eq!(occ, occ_one, "rtcOccluded8, {n} rays");
        // Through the trait, too.
        s.intersect_batch(&rays, &mut hits);
        assert_eq!(hits, one);
        s.occluded_batch(&rays, &mut occ);
        assert_eq!(occ, occ_one);
    }
}

/// Every bit of a hit (`t`, `u`, `v`, `ng`, the ids).
fn bits(h: &Option<Hit>) -> Option<(u32, u32, u32, [u32; 3], u32, u32)> {
    h.map(|h| {
        (
            h.t.to_bits(),
            h.u.to_bits(),
            h.v.to_bits(),
            h.ng.to_array().map(f32::to_bits),
            h.geom_id,
            h.prim_id,
        )
    })
}

/// A 6 x 6 grid of quads (72 triangles sharing edges) on `[0, 1]^2` at
/// z = 0.
fn grid() -> Geometry {
    let mut grid = TriangleMesh::default();
    for j in 0..7 {
        for i in 0..7 {
            grid.positions
                .push(Vec3::new(i as f32 / 6.0, j as f32 / 6.0, 0.0));
        }
    }
    for j in 0..6u32 {
        for i in 0..6u32 {
            let a = j * 7 + i;
            grid.indices.push([a, a + 1, a + 8]);
            grid.indices.push([a, a + 8, a + 7]);
        }
    }
    Geometry::Mesh(grid)
}

#[test]
fn batch_methods_give_the_streams_bits() {
    // A 6 x 6 grid of quads (72 triangles sharing edges) at z = 0,
    // a second mesh across it, and a sphere: rays from a box around
    // them in uniform directions, many hitting edges' neighbourhoods,
    // some meshes behind others, some misses, some cut by tmax.
    let grid = grid();
    let wall = Geometry::Mesh(TriangleMesh {
        positions: vec![
            Vec3::new(0.5, -0.2, -0.5),
            Vec3::new(0.5, 1.2, -0.5),
            Vec3::new(0.5, 0.5, 0.8),
        ],
        indices: vec![[0, 1, 2]],
        ..Default::default()
    });
    let ball = Geometry::Sphere {
        center: Vec3::new(0.3, 0.6, 0.4),
        radius: 0.25,
    };
    // The meshes alone: there `occluded_batch` takes `rtcOccluded16`.
    let meshes = EmbreeScene::build(&[&grid, &wall]).unwrap();
    // The sphere tested analytically (the default) and in Embree.
    for analytic_spheres_max in [ANALYTIC_SPHERES_MAX, 0] {
        let s = EmbreeScene::build_tuned(
            &[&grid, &wall, &ball],
            &EmbreeTuning {
                analytic_spheres_max,
                ..EmbreeTuning::default()
            },
        )
        .unwrap();
        assert_eq!(s.spheres.is_empty(), analytic_spheres_max == 0);
        batch_methods_give_the_streams_bits_on(&s, &meshes);
    }
}

/// [`batch_methods_give_the_streams_bits`] on one scene `s` (the grid, the
/// wall and the sphere) beside `meshes` (the grid and the wall).
fn batch_methods_give_the_streams_bits_on(s: &EmbreeScene, meshes: &EmbreeScene) {
    use crate::sampling::{warp, Sampler};
    let rays: Vec<Ray> = (0..3000u64)
        .map(|i| {
            let mut sm = Sampler::new(3, i, 0);
            let o = Vec3::new(sm.next_1d(), sm.next_1d(), sm.next_1d()) * 2.0 - Vec3::splat(0.5);
            let mut r = Ray::new(o, warp::square_to_uniform_sphere(sm.next_2d()));
            if i % 5 == 2 {
                r.tmax = 0.4;
            }
            r
        })
        .collect();
    let one: Vec<Option<Hit>> = rays.iter().map(|r| s.intersect(r)).collect();
    let occ_one: Vec<bool> = rays.iter().map(|r| s.occluded(r)).collect();
    let occ_meshes: Vec<bool> = rays.iter().map(|r| meshes.occluded(r)).collect();
    let kinds = |g: u32| {
        one.iter()
            .filter(|h| h.is_some_and(|h| h.geom_id == g))
            .count()
    };
    assert!(
        kinds(0) > 100 && kinds(1) > 50 && kinds(2) > 30,
        "{} {} {}",
        kinds(0),
        kinds(1),
        kinds(2)
    );
    // Batch lengths around the packet width and the stream buffer:
    // whole packets, partly filled last packets, one-ray batches.
    for len in [1usize, 2, 15, 16, 17, 64, 100, 256] {
        for (k, (rs, ones)) in rays.chunks(len).zip(one.chunks(len)).enumerate() {
            let n = rs.len();
            let mut stream = vec![None; n];
            let mut batch = vec![None; n];
            s.intersect_stream(rs, &mut stream);
            s.intersect_batch(rs, &mut batch);
            // What the batch methods answer is the stream's, bit for
            // bit (so images do not change with the route taken).
            assert_eq!(
                batch.iter().map(bits).collect::<Vec<_>>(),
                stream.iter().map(bits).collect::<Vec<_>>(),
                "intersect_batch, batches of {len}, #{k}"
            );
            // And rtcIntersect1's on triangles, bit for bit. Embree's
            // sphere kernels for one ray and for packets round `t`
            // (and so `ng`) differently by an ulp or so: the same
            // sphere, `t` within 4 ulps.
            for (a, b) in stream.iter().zip(ones) {
                match (a, b) {
                    (Some(a), Some(b)) if b.geom_id == 2 => {
                        assert_eq!(a.geom_id, 2);
                        assert!((a.t - b.t).abs() <= 4.0 * f32::EPSILON * b.t, "{a:?} {b:?}");
                    }
                    _ => assert_eq!(
                        bits(a),
                        bits(b),
                        "stream vs rtcIntersect1, batches of {len}"
                    ),
                }
            }
            for coherent in [false, true] {
                assert!(s.intersect_batch_raw_ng(rs, &mut batch, coherent));
                let mut want = vec![None; n];
                if coherent {
                    s.intersect_batch_coherent(rs, &mut want);
                } else {
                    want.clone_from(&stream);
                }
                for (a, b) in batch.iter_mut().zip(&want) {
                    if let Some(a) = a {
                        a.ng = a.ng.normalize_or_zero();
                    }
                    assert_eq!(
                        bits(a),
                        bits(b),
                        "raw ng, coherent {coherent}, batches of {len}"
                    );
                }
            }
            let mut occ = vec![false; n];
            s.occluded_batch(rs, &mut occ);
            assert_eq!(
                occ,
                occ_one[k * len..k * len + n],
                "occluded_batch, batches of {len}"
            );
            s.occluded_stream(rs, &mut occ);
            assert_eq!(
                occ,
                occ_one[k * len..k * len + n],
                "occluded_stream, batches of {len}"
            );
            meshes.occluded_batch(rs, &mut occ);
            assert_eq!(
                occ,
                occ_meshes[k * len..k * len + n],
                "occluded_batch on meshes alone, batches of {len}"
            );
            // The 16-wide packets themselves: the batch methods' route
            // where Embree runs AVX-512 (there, the streams' bits for
            // more than one ray); elsewhere emulated, within 4 ulps.
            let mut p16 = vec![None; n];
            s.intersect_packets16(rs, &mut p16);
            for (a, b) in p16.iter().zip(&stream) {
                if s.packets16 && n > 1 {
                    assert_eq!(bits(a), bits(b), "rtcIntersect16, batches of {len}");
                } else {
                    assert_eq!(
                        a.map(|h| (h.geom_id, h.prim_id)),
                        b.map(|h| (h.geom_id, h.prim_id))
                    );
                    if let (Some(a), Some(b)) = (a, b) {
                        assert!((a.t - b.t).abs() <= 4.0 * f32::EPSILON * b.t, "{a:?} {b:?}");
                    }
                }
            }
            s.occluded_packets16(rs, &mut occ);
            assert_eq!(
                occ,
                occ_one[k * len..k * len + n],
                "rtcOccluded16, batches of {len}"
            );
        }
    }
}

#[test]
fn packets16_follow_the_cpu_and_the_device_config() {
    let g = triangle();
    let avx2 = EmbreeScene::build_tuned(
        &[&g],
        &EmbreeTuning {
            device_config: "isa=avx2".into(),
            ..EmbreeTuning::default()
        },
    )
    .unwrap();
    assert!(!avx2.packets16, "isa=avx2 pins the AVX2 kernels");
    // Shadow rays take the packets on scenes of meshes alone.
    let mesh_only = EmbreeScene::build(&[&g]).unwrap();
    assert_eq!(mesh_only.occluded16, mesh_only.packets16);
    let ball = Geometry::Sphere {
        center: Vec3::ZERO,
        radius: 1.0,
    };
    // A sphere tested analytically leaves Embree's scene of meshes alone
    // (the packets); a sphere in Embree keeps shadow rays off
    // `rtcOccluded16` (its wrong answers on spheres, the field's doc).
    let analytic = EmbreeScene::build(&[&g, &ball]).unwrap();
    assert_eq!(analytic.spheres.len(), 1);
    assert_eq!(analytic.occluded16, analytic.packets16);
    let in_embree = EmbreeScene::build_tuned(
        &[&g, &ball],
        &EmbreeTuning {
            analytic_spheres_max: 0,
            ..EmbreeTuning::default()
        },
    )
    .unwrap();
    assert!(in_embree.spheres.is_empty() && !in_embree.occluded16);
    assert!(!embree_runs_avx512("threads=1,isa=sse4.2"));
    let default = EmbreeScene::build(&[&g]).unwrap();
    #[cfg(target_arch = "x86_64")]
    assert_eq!(
        default.packets16,
        ["avx2", "avx512f", "avx512cd", "avx512dq", "avx512bw", "avx512vl"]
            .iter()
            .all(|f| match *f {
                "avx2" => std::arch::is_x86_feature_detected!("avx2"),
                "avx512f" => std::arch::is_x86_feature_detected!("avx512f"),
                "avx512cd" => std::arch::is_x86_feature_detected!("avx512cd"),
                "avx512dq" => std::arch::is_x86_feature_detected!("avx512dq"),
                "avx512bw" => std::arch::is_x86_feature_detected!("avx512bw"),
                _ => std::arch::is_x86_feature_detected!("avx512vl"),
            })
    );
    // Both route their batches to the same answers.
    let r = [Ray::new(Vec3::new(0.25, 0.5, 1.0), -Vec3::Z); 3];
    let (mut a, mut b) = ([None; 3], [None; 3]);
    avx2.intersect_batch(&r, &mut a);
    default.intersect_batch(&r, &mut b);
    assert_eq!(
        a.map(|h| h.map(|h| (h.geom_id, h.prim_id))),
        b.map(|h| h.map(|h| (h.geom_id, h.prim_id)))
    );
}

#[test]
fn empty_scene_misses() {
    let s = EmbreeScene::build(&[]).unwrap();
    assert!(s.intersect(&Ray::new(Vec3::ZERO, Vec3::Z)).is_none());
}

#[test]
fn degenerate_triangle_never_hits() {
    let g = Geometry::Mesh(TriangleMesh {
        positions: vec![Vec3::ZERO; 3],
        indices: vec![[0, 1, 2]],
        ..Default::default()
    });
    // Degenerate but valid: Embree must accept it and never hit it.
    let s = EmbreeScene::build(&[&g]).unwrap();
    assert!(s
        .intersect(&Ray::new(Vec3::new(0.0, 0.0, 1.0), -Vec3::Z))
        .is_none());
}

/// The build quality follows the scene's size: low below
/// `LOW_QUALITY_MAX_PRIMITIVES` (one triangle), high from it (a strip of
/// that many triangles; one fewer stays low, and high again with one more
/// shape beside it: the count is the scene's), and the scene `build` makes
/// carries it.
#[test]
fn build_quality_follows_the_primitive_count() {
    let small = triangle();
    assert_eq!(default_quality(&[&small]), BuildQuality::Low);
    let n = LOW_QUALITY_MAX_PRIMITIVES;
    let big = Geometry::Mesh(TriangleMesh {
        positions: (0..n + 2)
            .map(|i| Vec3::new(i as f32 * 1e-3, (i % 2) as f32, 0.0))
            .collect(),
        indices: (0..n as u32).map(|i| [i, i + 1, i + 2]).collect(),
        ..Default::default()
    });
    assert_eq!(default_quality(&[&big]), BuildQuality::High);
    // One primitive fewer stays low.
    let Geometry::Mesh(m) = &big else {
        unreachable!()
    };
    let below = Geometry::Mesh(TriangleMesh {
        indices: m.indices[1..].to_vec(),
        ..m.clone()
    });
    assert_eq!(default_quality(&[&below]), BuildQuality::Low);
    assert_eq!(default_quality(&[&below, &small]), BuildQuality::High);
    let s = EmbreeScene::build(&[&big]).unwrap();
    assert_eq!(s.quality, BuildQuality::High as sys::RTCBuildQuality);
    let s = EmbreeScene::build(&[&small]).unwrap();
    assert_eq!(s.quality, BuildQuality::Low as sys::RTCBuildQuality);
}

/// Analytic spheres beside Embree's triangles: the Rust BVH's answers
/// (both run [`crate::accel::sphere::intersect_sphere`]), on every entry
/// point. The grid, a small ball, a shell of radius 1 around the grid (so
/// a third of the rays start inside it) and a ball across the shell's
/// surface; rays from a box around them, some cut by `tmax`, some starting
/// at `tmin = 0.3`. A sphere hit is the BVH's bit for bit (the same
/// function on the same ray), unless the BVH's answer is a triangle at a
/// distance tied within 1e-5 (Embree's triangle test rounds its own way);
/// every batch route gives each sphere hit the one-ray call's bits (the
/// same function again), each triangle hit the same triangle within
/// 4 ulps (Embree's kernels, `packets_and_streams_agree_with_single_rays`),
/// and the one-ray occlusion answer.
#[test]
fn analytic_spheres_are_the_bvh_s_on_every_route() {
    use crate::accel::bvh::Bvh;
    use crate::sampling::{warp, Sampler};
    let grid = grid();
    let ball = Geometry::Sphere {
        center: Vec3::new(0.3, 0.6, 0.4),
        radius: 0.25,
    };
    let shell = Geometry::Sphere {
        center: Vec3::new(0.5, 0.5, 0.0),
        radius: 1.0,
    };
    let across = Geometry::Sphere {
        center: Vec3::new(1.4, 0.5, 0.2),
        radius: 0.3,
    };
    let shapes = [&grid, &ball, &shell, &across];
    let s = EmbreeScene::build(&shapes).unwrap();
    assert_eq!(s.spheres.len(), 3);
    let bvh = Bvh::build(&shapes);
    let rays: Vec<Ray> = (0..4000u64)
        .map(|i| {
            let mut sm = Sampler::new(5, i, 0);
            let o = Vec3::new(sm.next_1d(), sm.next_1d(), sm.next_1d()) * 3.0 - Vec3::splat(1.0);
            let mut r = Ray::new(o, warp::square_to_uniform_sphere(sm.next_2d()));
            match i % 7 {
                2 => r.tmax = 0.4,
                5 => r.tmin = 0.3,
                _ => {}
            }
            r
        })
        .collect();
    let one: Vec<Option<Hit>> = rays.iter().map(|r| s.intersect(r)).collect();
    let occ_one: Vec<bool> = rays.iter().map(|r| s.occluded(r)).collect();
    let (mut from_inside, mut spheres, mut ties) = (0, 0, 0);
    for ((r, a), &o) in rays.iter().zip(&one).zip(&occ_one) {
        assert_eq!(o, a.is_some(), "occluded vs closest hit, {r:?}");
        let b = bvh.intersect(r);
        match (a, b) {
            (Some(a), Some(b)) if a.geom_id > 0 || b.geom_id > 0 => {
                if a.geom_id != b.geom_id {
                    assert!(
                        (a.t - b.t).abs() <= 1e-5 * a.t.max(b.t),
                        "{r:?}: {a:?} vs BVH {b:?}"
                    );
                    ties += 1;
                    continue;
                }
                assert_eq!(bits(&Some(*a)), bits(&Some(b)), "{r:?}");
                spheres += 1;
                if a.geom_id == 2 && (r.o - Vec3::new(0.5, 0.5, 0.0)).length() < 1.0 {
                    from_inside += 1;
                }
            }
            (a, b) => assert_eq!(
                a.map(|h| (h.geom_id, h.prim_id)),
                b.map(|h| (h.geom_id, h.prim_id)),
                "{r:?}"
            ),
        }
    }
    assert!(
        spheres > 600 && from_inside > 300 && ties < 10,
        "{spheres} sphere hits, {from_inside} from inside the shell, {ties} ties"
    );
    let same = |a: &Option<Hit>, b: &Option<Hit>, what: &str| match (a, b) {
        (Some(_), Some(y)) if y.geom_id > 0 => assert_eq!(bits(a), bits(b), "{what}"),
        (Some(x), Some(y)) => {
            assert_eq!((x.geom_id, x.prim_id), (y.geom_id, y.prim_id), "{what}");
            assert!(
                (x.t - y.t).abs() <= 4.0 * f32::EPSILON * y.t,
                "{what}: {x:?} {y:?}"
            );
        }
        _ => assert_eq!(a.is_some(), b.is_some(), "{what}: {a:?} {b:?}"),
    };
    type Route = fn(&EmbreeScene, &[Ray], &mut [Option<Hit>]);
    let routes: [(&str, Route); 7] = [
        ("intersect_batch", |s, r, h| s.intersect_batch(r, h)),
        ("coherent", |s, r, h| s.intersect_batch_coherent(r, h)),
        ("stream", |s, r, h| s.intersect_stream(r, h)),
        ("packets4", |s, r, h| s.intersect_packets4(r, h)),
        ("packets8", |s, r, h| s.intersect_packets8(r, h)),
        ("packets16", |s, r, h| s.intersect_packets16(r, h)),
        ("raw ng", |s, r, h| {
            s.intersect_batch_raw_ng(r, h, false);
            for x in h.iter_mut().flatten() {
                x.ng = x.ng.normalize_or_zero();
            }
        }),
    ];
    type OccRoute = fn(&EmbreeScene, &[Ray], &mut [bool]);
    let occ_routes: [(&str, OccRoute); 5] = [
        ("occluded_batch", |s, r, o| s.occluded_batch(r, o)),
        ("occluded_stream", |s, r, o| s.occluded_stream(r, o)),
        ("occluded4", |s, r, o| s.occluded_packets4(r, o)),
        ("occluded8", |s, r, o| s.occluded_packets8(r, o)),
        ("occluded16", |s, r, o| s.occluded_packets16(r, o)),
    ];
    for len in [1usize, 7, 16, 33, 64, 100] {
        for (k, rs) in rays.chunks(len).enumerate() {
            let n = rs.len();
            let base = k * len;
            for (name, route) in routes {
                let mut hits = vec![None; n];
                route(&s, rs, &mut hits);
                for (i, h) in hits.iter().enumerate() {
                    same(h, &one[base + i], &format!("{name}, batches of {len}"));
                }
            }
            for (name, route) in occ_routes {
                let mut occ = vec![false; n];
                route(&s, rs, &mut occ);
                assert_eq!(occ, occ_one[base..base + n], "{name}, batches of {len}");
            }
        }
    }
}

/// The box test in front of Embree (`cull`) changes no answer: a floor of
/// two triangles, a tilted triangle and an analytic sphere, with and
/// without the box, give the same bits on `intersect` and on the batches
/// for random rays, rays aimed at the triangles' vertices and edges (whose
/// hits are the box's corners and faces), rays in the floor's plane and
/// rays cut short by `tmax`; and the box does cull most rays that pass
/// the scene by (the test is not vacuous).
#[test]
fn the_box_test_gives_embrees_answers() {
    use crate::sampling::{warp, Sampler};
    let floor = Geometry::Mesh(TriangleMesh {
        positions: vec![
            Vec3::new(-4.0, 0.0, -4.0),
            Vec3::new(4.0, 0.0, -4.0),
            Vec3::new(4.0, 0.0, 4.0),
            Vec3::new(-4.0, 0.0, 4.0),
        ],
        indices: vec![[0, 1, 2], [0, 2, 3]],
        ..Default::default()
    });
    let tilted = Geometry::Mesh(TriangleMesh {
        positions: vec![
            Vec3::new(1.0, 0.5, 1.0),
            Vec3::new(2.0, 1.5, 1.0),
            Vec3::new(1.5, 1.0, 2.5),
        ],
        indices: vec![[0, 1, 2]],
        ..Default::default()
    });
    let ball = Geometry::Sphere {
        center: Vec3::new(0.0, 0.8, 0.0),
        radius: 0.8,
    };
    let shapes = [&floor, &tilted, &ball];
    let culled = EmbreeScene::build(&shapes).unwrap();
    let plain = EmbreeScene::build_tuned(
        &shapes,
        &EmbreeTuning {
            cull: false,
            ..EmbreeTuning::default()
        },
    )
    .unwrap();
    assert!(culled.cull.is_some() && plain.cull.is_none());
    let corners = [
        Vec3::new(-4.0, 0.0, -4.0),
        Vec3::new(4.0, 0.0, -4.0),
        Vec3::new(4.0, 0.0, 4.0),
        Vec3::new(-4.0, 0.0, 4.0),
        Vec3::new(1.0, 0.5, 1.0),
        Vec3::new(2.0, 1.5, 1.0),
        Vec3::new(1.5, 1.0, 2.5),
    ];
    let rays: Vec<Ray> = (0..40_000u64)
        .map(|i| {
            let mut sm = Sampler::new(11, i, 0);
            let o = (Vec3::new(sm.next_1d(), sm.next_1d(), sm.next_1d()) * 2.0 - Vec3::ONE) * 8.0;
            let mut r = match i % 4 {
                // Random directions.
                0 => Ray::new(o, warp::square_to_uniform_sphere(sm.next_2d())),
                // At a vertex, or a point of an edge (grazing the box).
                1 | 2 => {
                    let a = corners[(sm.next_1d() * 7.0) as usize % 7];
                    let b = corners[(sm.next_1d() * 7.0) as usize % 7];
                    let t = if i % 4 == 1 { 0.0 } else { sm.next_1d() };
                    Ray::new(o, a.lerp(b, t) - o)
                }
                // In the floor's plane, from the floor's edges outward too.
                _ => {
                    let o = Vec3::new(o.x, 0.0, o.z);
                    let d = warp::square_to_uniform_sphere(sm.next_2d());
                    Ray::new(o, Vec3::new(d.x, 0.0, d.z))
                }
            };
            if i % 7 == 3 {
                r.tmax = sm.next_1d() * 10.0;
            }
            r
        })
        .collect();
    let one: Vec<_> = rays.iter().map(|r| bits(&culled.intersect(r))).collect();
    let want: Vec<_> = rays.iter().map(|r| bits(&plain.intersect(r))).collect();
    let differ = one.iter().zip(&want).filter(|(a, b)| a != b).count();
    assert_eq!(differ, 0, "intersect: {differ} of {} differ", rays.len());
    let hits = want.iter().filter(|h| h.is_some_and(|h| h.4 < 2)).count();
    assert!(hits > 10_000, "{hits} triangle hits");
    let mut batch = vec![None; rays.len()];
    for raw in [false, true] {
        if raw {
            culled.intersect_batch_raw_ng(&rays, &mut batch, false);
        } else {
            culled.intersect_batch(&rays, &mut batch);
        }
        let mut plain_batch = vec![None; rays.len()];
        if raw {
            plain.intersect_batch_raw_ng(&rays, &mut plain_batch, false);
        } else {
            plain.intersect_batch(&rays, &mut plain_batch);
        }
        let differ = batch
            .iter()
            .zip(&plain_batch)
            .filter(|(a, b)| bits(a) != bits(b))
            .count();
        assert_eq!(differ, 0, "batch (raw ng {raw}): {differ} differ");
    }
    // The streams give the one-ray bits on triangles (culled or not).
    culled.intersect_stream(&rays, &mut batch);
    assert!(batch.iter().map(bits).eq(want.iter().cloned()));
    let c = culled.cull.unwrap();
    let passed = rays
        .iter()
        .zip(&want)
        .filter(|(_, h)| h.is_none_or(|h| h.4 == 2))
        .count();
    let cut = rays.iter().filter(|r| c.misses(r, r.tmax)).count();
    assert!(
        cut * 2 > passed,
        "{cut} culled of {passed} that miss the triangles"
    );
}

/// The box test at other scales and segments: the floor-and-tilted-triangle
/// scene of [`the_box_test_gives_embrees_answers`] scaled by 1e-4 to 1e5 and
/// moved off the origin (by 0 or 3e3 of its size), hit by rays from up to
/// 100 scene sizes away, rays nearly in the tilted triangle's plane (where
/// Embree's `t` is least accurate), and segments starting past `tmin > 0`
/// or cut by `tmax`: the same bits with and without the box.
#[test]
fn the_box_test_gives_embrees_answers_at_any_scale_and_segment() {
    use crate::sampling::{warp, Sampler};
    let tri = [
        Vec3::new(1.0, 0.5, 1.0),
        Vec3::new(2.0, 1.5, 1.0),
        Vec3::new(1.5, 1.0, 2.5),
    ];
    let tilted_n = (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize();
    let mut differ_total = 0;
    let mut culled_total = 0;
    let mut hits_total = 0;
    for scale in [1e-4f32, 1e-2, 1.0, 1e3, 1e5] {
        for offset in [Vec3::ZERO, Vec3::new(3e3, -2e3, 1e3)] {
            let place = |p: Vec3| (p + offset) * scale;
            let floor = Geometry::Mesh(TriangleMesh {
                positions: [
                    Vec3::new(-4.0, 0.0, -4.0),
                    Vec3::new(4.0, 0.0, -4.0),
                    Vec3::new(4.0, 0.0, 4.0),
                    Vec3::new(-4.0, 0.0, 4.0),
                ]
                .map(place)
                .to_vec(),
                indices: vec![[0, 1, 2], [0, 2, 3]],
                ..Default::default()
            });
            let tilted = Geometry::Mesh(TriangleMesh {
                positions: tri.map(place).to_vec(),
                indices: vec![[0, 1, 2]],
                ..Default::default()
            });
            let shapes = [&floor, &tilted];
            let culled = EmbreeScene::build(&shapes).unwrap();
            let plain = EmbreeScene::build_tuned(
                &shapes,
                &EmbreeTuning {
                    cull: false,
                    ..EmbreeTuning::default()
                },
            )
            .unwrap();
            assert!(culled.cull.is_some());
            let rays: Vec<Ray> = (0..20_000u64)
                .map(|i| {
                    let mut sm = Sampler::new(13, i, 0);
                    let far = [1.0, 10.0, 100.0][(i % 3) as usize];
                    let o = (Vec3::new(sm.next_1d(), sm.next_1d(), sm.next_1d()) * 2.0 - Vec3::ONE)
                        * (8.0 * far);
                    let target = tri[0].lerp(tri[1], sm.next_1d()).lerp(tri[2], sm.next_1d());
                    let d = match i % 4 {
                        0 => warp::square_to_uniform_sphere(sm.next_2d()),
                        1 => target - o,
                        // Nearly in the tilted triangle's plane, through it.
                        2 => {
                            let d = target - o;
                            let d = d - tilted_n * d.dot(tilted_n);
                            d + tilted_n * (d.length() * 10f32.powf(-7.0 + 4.0 * sm.next_1d()))
                        }
                        _ => {
                            let o2 = Vec3::new(o.x, 0.0, o.z);
                            target - o2
                        }
                    };
                    let o = if i % 4 == 3 {
                        Vec3::new(o.x, 0.0, o.z)
                    } else if i % 4 == 2 {
                        // On the triangle's plane, far off.
                        o - tilted_n * (o - tri[0]).dot(tilted_n)
                    } else {
                        o
                    };
                    let mut r = Ray::new(place(o), d);
                    let len = (place(target) - r.o).length() / d.length();
                    match i % 5 {
                        // Starting past or before the triangles.
                        1 => r.tmin = len * (0.5 + sm.next_1d()),
                        // Ending before or past them.
                        2 => r.tmax = len * (0.5 + sm.next_1d()),
                        // Both, around them.
                        3 => {
                            r.tmin = len * (0.9 + 0.1 * sm.next_1d());
                            r.tmax = len * (1.0 + 0.1 * sm.next_1d());
                        }
                        _ => {}
                    }
                    r
                })
                .collect();
            let one: Vec<_> = rays.iter().map(|r| bits(&culled.intersect(r))).collect();
            let want: Vec<_> = rays.iter().map(|r| bits(&plain.intersect(r))).collect();
            let mut batch = vec![None; rays.len()];
            culled.intersect_stream(&rays, &mut batch);
            let differ = (0..rays.len())
                .filter(|&i| one[i] != want[i] || bits(&batch[i]) != want[i])
                .inspect(|&i| {
                    eprintln!(
                        "scale {scale} offset {offset} ray {i} {:?}: {:?} vs {:?}",
                        rays[i], one[i], want[i]
                    )
                })
                .count();
            differ_total += differ;
            hits_total += want.iter().filter(|h| h.is_some()).count();
            let c = culled.cull.unwrap();
            culled_total += rays.iter().filter(|r| c.misses(r, r.tmax)).count();
        }
    }
    assert!(
        culled_total > 10_000 && hits_total > 10_000,
        "{culled_total} culled, {hits_total} hits"
    );
    assert_eq!(differ_total, 0, "{differ_total} differ");
}
