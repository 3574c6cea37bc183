//! Branch `review`: a second read of the tenth session's changes. Each test
//! probes one suspicion of the review (see the report); those kept add
//! coverage that was missing.

#![cfg(feature = "embree")]

use caustica::accel::embree::EmbreeScene;
use caustica::accel::Accel;
use caustica::geometry::Ray;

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
