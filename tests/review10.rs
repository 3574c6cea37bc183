//! Branch `review`: a second read of the tenth session's changes. Each test
//! probes one suspicion of the review (see the report); those kept add
//! coverage that was missing.

#![cfg(feature = "embree")]

use std::path::Path;

use caustica::accel::crosscheck::generate_rays;
use caustica::accel::embree::EmbreeScene;
use caustica::accel::Accel;
use caustica::geometry::{Hit, Ray};

/// Both backends over one shape.
fn both(g: &caustica::scene::Geometry) -> (EmbreeScene, caustica::accel::bvh::Bvh) {
    (
        EmbreeScene::build(&[g]).unwrap(),
        caustica::accel::bvh::Bvh::build(&[g]),
    )
}

/// A linear curve of two segments with decreasing radii (0.3, 0.2, 0.1),
/// bent at the joint, probed where the round cones meet: along the axis
/// into the start cap (a point of the sphere at the first point, `u` 0,
/// the sphere's normal, to 1e-5 of the extent: Embree's f32 curve solve)
/// and into the end cap, straight down onto the joint, and from
/// inside the first segment along its axis toward the joint (all inside
/// the tube: no hit on either backend, as Mitsuba's culled back faces).
/// The two backends: the same hit or miss, segment and `t` within 1e-5.
#[test]
fn curve_caps_and_joints_agree_on_both_backends() {
    use caustica::scene::curve::{CurveBasis, Curves};
    use caustica::scene::Geometry;
    use glam::{Mat4, Vec3};
    let c = Curves::parse(
        "0 0 0 0.3\n1 0 0 0.2\n2 0.5 0 0.1\n",
        CurveBasis::Linear,
        &Mat4::IDENTITY,
    )
    .unwrap();
    let g = Geometry::Curves(std::sync::Arc::new(c));
    let (e, b) = both(&g);
    // (Rays exactly along a segment's axis miss Embree's caps, all of
    // them: a degenerate case of its solve, measured on a capsule; a tilt
    // of 1 degree hits, as the Rust BVH does at every angle. So the axial
    // rays here are tilted by ~0.6 degrees.)
    let start = Ray::new(Vec3::new(-5.0, 0.05, 0.0), Vec3::new(1.0, -0.01, 0.0));
    for acc in [&e as &dyn Accel, &b] {
        let h = acc.intersect(&start).expect("the start cap");
        // The sphere of radius 0.3 at the origin, entered near (-0.3, 0, 0).
        let p = start.at(h.t);
        assert!(
            (p.length() - 0.3).abs() < 1e-5 * 5.0,
            "{}: {h:?}",
            acc.name()
        );
        assert_eq!(h.prim_id, 0, "{}", acc.name());
        let n = h.ng.normalize();
        assert!(
            h.u.abs() < 1e-5 && (n - p / 0.3).length() < 1e-4,
            "{}: {h:?}",
            acc.name()
        );
    }
    let dir_end = Vec3::new(1.0, 0.5, 0.0).normalize();
    let rays = [
        start,
        // Into the end cap along the last segment's axis.
        Ray::new(
            Vec3::new(2.0, 0.5, 0.02) + 3.0 * dir_end,
            -dir_end - Vec3::new(0.0, 0.0, 0.01),
        ),
        // Down onto the joint and just beside it.
        Ray::new(Vec3::new(1.0, 0.0, 3.0), -Vec3::Z),
        Ray::new(Vec3::new(1.02, 0.01, 3.0), -Vec3::Z),
        Ray::new(Vec3::new(0.97, -0.02, 3.0), -Vec3::Z),
        // From inside, along the first axis, through the joint.
        Ray::new(Vec3::new(0.5, 0.0, 0.0), Vec3::X),
        Ray::new(Vec3::new(0.5, 0.0, 0.05), Vec3::X),
        // From inside the second segment back toward the first.
        Ray::new(Vec3::new(1.5, 0.25, 0.0), -dir_end),
    ];
    for (k, r) in rays.iter().enumerate() {
        let (he, hb) = (e.intersect(r), b.intersect(r));
        match (he, hb) {
            (Some(x), Some(y)) => {
                assert_eq!(x.prim_id, y.prim_id, "ray {k}: {x:?} {y:?}");
                assert!((x.t - y.t).abs() < 1e-5 * 3.0, "ray {k}: {x:?} {y:?}");
            }
            (x, y) => assert_eq!(x.is_some(), y.is_some(), "ray {k}: embree {x:?} bvh {y:?}"),
        }
        assert_eq!(e.occluded(r), b.occluded(r), "ray {k} occluded");
    }
    // From inside: nothing (the tube's inside is culled).
    for r in &rays[5..] {
        assert_eq!(e.intersect(r), None, "embree from inside {r:?}");
    }
    // A B-spline (open tube, no caps) from inside along it, through the
    // joint of its two segments: nothing on either backend; from outside
    // across the joint, the same segment and t.
    let c = Curves::parse(
        "0 0 0 0.2\n1 0 0 0.25\n2 0.3 0 0.2\n3 0.3 0 0.15\n4 0 0 0.1\n",
        CurveBasis::BSpline,
        &Mat4::IDENTITY,
    )
    .unwrap();
    let joint = c.centre(1, 0.0).0.as_vec3();
    let g = Geometry::Curves(std::sync::Arc::new(c));
    let (e, b) = both(&g);
    for r in [
        Ray::new(joint - Vec3::new(0.3, 0.0, 0.0), Vec3::new(1.0, 0.02, 0.01)),
        Ray::new(joint + Vec3::new(0.0, 0.0, 3.0), -Vec3::Z),
        Ray::new(joint + Vec3::new(0.05, 0.02, 3.0), -Vec3::Z),
    ] {
        let (he, hb) = (e.intersect(&r), b.intersect(&r));
        assert_eq!(he.is_some(), hb.is_some(), "b-spline {r:?}: {he:?} {hb:?}");
        if let (Some(x), Some(y)) = (he, hb) {
            assert!(
                (x.t - y.t).abs() < 1e-5 * 3.0,
                "b-spline {r:?}: {x:?} {y:?}"
            );
        }
    }
}

/// `rtcIntersect16` on the sphereflake's spheres (where `rtcOccluded16`
/// reports false occlusions: 176 of 200,000 `generate_rays` rays measured
/// here, so the wrapper keeps the stream for shadow rays there), in full
/// packets, against the one-ray kernel: the same hit or miss and primitive
/// on every ray, `t` within 1e-6 of the scene's extent (the two kernels
/// round the quadric differently: up to ~1e-8 absolute on rays leaving a
/// surface, many ulps of their small `t`); and `occluded_batch` the
/// one-ray answers. Coverage that was missing: the existing packet tests
/// hold one sphere and 3,000 rays.
#[test]
fn packets16_on_spheres_hit_what_single_rays_hit() {
    packets16_hit_what_single_rays_hit("scenes/sphereflake.xml", 1e-6);
}

/// As [`packets16_on_spheres_hit_what_single_rays_hit`] on the round
/// curves of `tests/reference/curves`, which the wrapper counts as meshes
/// (`Kind::Mesh`), so that their shadow rays take `rtcOccluded16` (no
/// false occlusion on 200,000 rays measured here, unlike the spheres).
#[test]
fn packets16_on_curves_hit_what_single_rays_hit() {
    packets16_hit_what_single_rays_hit("tests/reference/curves/scene.xml", 1e-6);
}

fn packets16_hit_what_single_rays_hit(scene: &str, tol: f32) {
    let sc = caustica::scene::load_scene(Path::new(scene), &[]).unwrap();
    let shapes: Vec<&caustica::scene::Geometry> = sc.shapes.iter().map(|s| &s.geometry).collect();
    let s = EmbreeScene::build(&shapes).unwrap();
    let rays: Vec<Ray> = generate_rays(&sc, 50_000, 5)
        .into_iter()
        .map(|t| t.ray)
        .collect();
    let one: Vec<Option<Hit>> = rays.iter().map(|r| s.intersect(r)).collect();
    let mut p16 = vec![None; rays.len()];
    s.intersect_packets16(&rays, &mut p16);
    let mut batch = vec![None; rays.len()];
    s.intersect_batch(&rays, &mut batch);
    // Hit or miss and the primitive exactly; `t` within `tol` of the
    // scene's extent (the one-ray and packet kernels solve the quadric in
    // other orders: on rays leaving a surface, t ~ 1e-2, they differ by
    // ~1e-8 absolute, many ulps of t but f32 rounding of the scene scale).
    let scale = sc.bounds().extent().max_element();
    let mut bad = Vec::new();
    let mut worst = 0f32;
    for (i, (a, b)) in p16.iter().zip(&one).enumerate() {
        let ok = match (a, b) {
            (Some(a), Some(b)) => {
                worst = worst.max((a.t - b.t).abs() / scale);
                (a.geom_id, a.prim_id) == (b.geom_id, b.prim_id) && (a.t - b.t).abs() <= tol * scale
            }
            (None, None) => true,
            _ => false,
        };
        if !ok {
            bad.push((i, *a, *b));
        }
    }
    eprintln!("{scene}: worst |dt| / extent {worst:e}");
    assert!(
        bad.is_empty(),
        "{} of {} rays differ, e.g. {:?}",
        bad.len(),
        rays.len(),
        &bad[..bad.len().min(4)]
    );
    assert_eq!(
        batch
            .iter()
            .map(|h| h.map(|h| (h.geom_id, h.prim_id)))
            .collect::<Vec<_>>(),
        p16.iter()
            .map(|h| h.map(|h| (h.geom_id, h.prim_id)))
            .collect::<Vec<_>>()
    );
    let occ_one: Vec<bool> = rays.iter().map(|r| s.occluded(r)).collect();
    let mut occ = vec![false; rays.len()];
    s.occluded_batch(&rays, &mut occ);
    assert_eq!(occ, occ_one);
}

/// The packets' handling of the ray interval against the one-ray kernel's,
/// on a triangle mesh (where `rtcIntersect16` and `rtcOccluded16` give the
/// streams' bits): in one full packet, rays whose `tmin` is above `tmax`,
/// equal to it at the hit, the surface behind the origin,
/// `tmax` 0, `tmax` just below and at the hit's `t`, `tmin` just below it,
/// a ray with a zero direction beside ordinary ones. (Not negative `tmin`
/// nor non-finite directions: Debian's libembree3 is built with its
/// assertions, and `rtcIntersect1` aborts the process on either.) Exact: every answer the one-ray
/// kernel's, bit for bit (a lane's interval leaking into another's, or a
/// clamp of `tnear` that the one-ray path does not make, would show).
#[test]
fn packets16_keep_each_lanes_interval() {
    use caustica::scene::{Geometry, TriangleMesh};
    use glam::Vec3;
    let quad = Geometry::Mesh(TriangleMesh {
        positions: vec![
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(-1.0, 1.0, 0.0),
        ],
        indices: vec![[0, 1, 2], [0, 2, 3]],
        ..Default::default()
    });
    let s = EmbreeScene::build(&[&quad]).unwrap();
    let down = |x: f32, y: f32, tmin: f32, tmax: f32| {
        let mut r = Ray::new(Vec3::new(x, y, 1.0), -Vec3::Z);
        r.tmin = tmin;
        r.tmax = tmax;
        r
    };
    // The hit's t from the one-ray kernel, for rays cut at it.
    let t_hit = s.intersect(&down(0.3, 0.2, 0.0, f32::INFINITY)).unwrap().t;
    let below = f32::from_bits(t_hit.to_bits() - 1);
    // Behind the origin: never hit (t < 0 is outside any interval).
    let from_below = Ray::new(Vec3::new(0.1, 0.1, -1.0), -Vec3::Z);
    let lanes = vec![
        down(0.3, 0.2, 0.0, f32::INFINITY),
        down(0.3, 0.2, 2.0, 1.0),
        down(0.3, 0.2, t_hit, t_hit),
        down(0.3, 0.2, 0.0, t_hit),
        down(0.3, 0.2, 0.0, below),
        down(0.3, 0.2, 0.0, 0.0),
        from_below,
        down(0.2, 0.2, 0.0, f32::INFINITY),
        Ray::new(Vec3::new(0.2, 0.2, 1.0), Vec3::ZERO),
        down(-0.5, 0.5, 0.0, f32::INFINITY),
        down(0.5, -0.5, 0.5, 0.999),
        down(0.9, 0.9, 1.5, f32::INFINITY),
        down(1.5, 0.0, 0.0, f32::INFINITY),
        down(0.0, 0.0, 0.0, f32::INFINITY),
        down(-0.2, -0.7, 0.0, 5.0),
        down(0.7, 0.1, below, f32::INFINITY),
    ];
    assert_eq!(lanes.len(), 16);
    let bits =
        |h: &Option<Hit>| h.map(|h| (h.t.to_bits(), h.u.to_bits(), h.v.to_bits(), h.prim_id));
    let one: Vec<_> = lanes.iter().map(|r| bits(&s.intersect(r))).collect();
    let occ_one: Vec<bool> = lanes.iter().map(|r| s.occluded(r)).collect();
    // The cases mean something: a hit, misses by the interval (empty, and
    // cut one ulp before the hit). A ray cut exactly at the hit's t (lanes
    // 2 and 3) is Embree's choice, and it differs by ISA: the AVX-512
    // kernels reported the hit, the AVX2 ones miss it (t = 0.99999994,
    // this test on the two hosts the project has run on). The lanes must
    // still agree with the one-ray kernel below, whichever it is.
    assert!(one[0].is_some() && one[1].is_none() && one[4].is_none());
    let mut hits = vec![None; 16];
    s.intersect_packets16(&lanes, &mut hits);
    let got: Vec<_> = hits.iter().map(bits).collect();
    let mut occ = vec![false; 16];
    s.occluded_packets16(&lanes, &mut occ);
    for k in 0..16 {
        assert_eq!(got[k], one[k], "lane {k}: {:?}", lanes[k]);
        assert_eq!(occ[k], occ_one[k], "lane {k} occluded: {:?}", lanes[k]);
    }
    s.intersect_batch(&lanes, &mut hits);
    assert_eq!(hits.iter().map(bits).collect::<Vec<_>>(), one);
}

/// Embree's round B-spline against the Rust BVH's (Newton on the circle
/// sweep) on two bent curves of two segments, one of constant radius and
/// one whose radius varies eightfold (0.05 to 0.4: where a sweep of
/// spheres and the sweep of circles normal to the curve would part;
/// `tests/reference/curves` has constant radii only): 20,000 rays through
/// random points near the centre line from 3 away, in uniform directions.
/// The same hit or miss on every ray and `t` within 3e-4 (1e-4 of the
/// rays' 3-unit reach, `embree_round_curves_agree_with_the_rust_bvh`'s
/// bound: Embree's f32 solve, worst at grazing hits; measured 4.5e-6 on
/// the B-splines, 8.3e-5 on the linear curves). The same
/// points as linear curves (four segments, joints dropped inside a
/// neighbour's hull by the Rust BVH as by Embree), from outside.
#[test]
fn varying_radius_curves_agree_on_both_backends() {
    use caustica::sampling::{warp, Sampler};
    use caustica::scene::curve::{CurveBasis, Curves};
    use caustica::scene::Geometry;
    use glam::{Mat4, Vec3};
    let texts = [
        "0 0 0 0.1\n1 0 0 0.1\n2 0.5 0 0.1\n3 0.5 0.5 0.1\n4 0 0 0.1\n",
        "0 0 0 0.05\n1 0 0 0.4\n2 0.5 0 0.1\n3 0.5 0.5 0.3\n4 0 0 0.05\n",
    ];
    for (basis, text) in [CurveBasis::BSpline, CurveBasis::Linear]
        .into_iter()
        .flat_map(|b| texts.map(|t| (b, t)))
    {
        let c = Curves::parse(text, basis, &Mat4::IDENTITY).unwrap();
        let g = Geometry::Curves(std::sync::Arc::new(c.clone()));
        let (e, b) = both(&g);
        let (mut worst, mut hits, mut misses) = (0f32, 0, 0);
        let mut s = Sampler::new(1, 0, 0);
        for k in 0..20_000u64 {
            let seg = k as usize % c.segments.len();
            let p = c.centre(seg, s.next_1d() as f64).0.as_vec3();
            let d = warp::square_to_uniform_sphere(s.next_2d());
            let off = Vec3::new(s.next_1d() - 0.5, s.next_1d() - 0.5, s.next_1d() - 0.5) * 0.3;
            let r = Ray::new(p + off - 3.0 * d, d);
            match (e.intersect(&r), b.intersect(&r)) {
                (Some(x), Some(y)) => {
                    hits += 1;
                    worst = worst.max((x.t - y.t).abs());
                }
                (None, None) => misses += 1,
                (x, y) => panic!("{text:?} ray {k}: embree {x:?} bvh {y:?}"),
            }
        }
        assert!(worst <= 3e-4, "{basis:?} {text:?}: |dt| up to {worst:e}");
        assert!(
            hits > 5_000 && misses > 1_000,
            "{hits} hits, {misses} misses"
        );
    }
}
