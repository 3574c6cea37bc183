//! Cylinders and instances on both backends: against analytic ray geometry,
//! against flattened copies of the same shapes, and Embree against the BVH
//! (`crosscheck`).

mod common;

use std::sync::Arc;

use caustica::geometry::Ray;
use caustica::sampling::Sampler;
use caustica::scene::cylinder::Cylinder;
use caustica::scene::instance::Instance;
use caustica::scene::shape::{surface_interaction, ShapeSampler};
use caustica::scene::{Geometry, Shape, TriangleMesh};
use common::*;
use glam::{DAffine3, DQuat, DVec3, Vec3};

fn rng_ray(s: &mut Sampler, scale: f32) -> Ray {
    let o = (Vec3::new(s.next_1d(), s.next_1d(), s.next_1d()) * 2.0 - Vec3::ONE) * scale;
    let z = 2.0 * s.next_1d() - 1.0;
    let phi = std::f32::consts::TAU * s.next_1d();
    let r = (1.0 - z * z).max(0.0).sqrt();
    Ray::new(o, Vec3::new(r * phi.cos(), r * phi.sin(), z))
}

/// A tilted, scaled, moved cylinder: world axis from `a` to `b`, radius `r`.
fn tilted() -> (Cylinder, DVec3, DVec3, f64) {
    let m = DAffine3::from_scale_rotation_translation(
        DVec3::splat(1.5),
        DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 0.5).normalize(), 0.7),
        DVec3::new(0.3, -0.2, 0.1),
    );
    let (p0, p1, r) = (DVec3::new(0.0, 0.0, -0.5), DVec3::new(0.2, 0.1, 0.6), 0.4);
    let c = Cylinder::new(m, p0, p1, r).unwrap();
    (c, m.transform_point3(p0), m.transform_point3(p1), r * 1.5)
}

/// The nearest hit with `t >= 0` of the world-space tube around `a`-`b` of
/// radius `r`, computed directly in world space in f64 (an independent
/// formula: `|(p - a) x u|^2 = r^2` with `u` the unit axis, `0 <= (p - a).u <= |b - a|`).
fn analytic(o: DVec3, d: DVec3, a: DVec3, b: DVec3, r: f64) -> Option<(f64, bool)> {
    let len = (b - a).length();
    let u = (b - a) / len;
    let w = o - a;
    let (dp, wp) = (d - u * d.dot(u), w - u * w.dot(u));
    let (qa, qb, qc) = (dp.dot(dp), 2.0 * dp.dot(wp), wp.dot(wp) - r * r);
    let disc = qb * qb - 4.0 * qa * qc;
    if disc < 0.0 || qa == 0.0 {
        return None;
    }
    let mut roots = [
        (-qb - disc.sqrt()) / (2.0 * qa),
        (-qb + disc.sqrt()) / (2.0 * qa),
    ];
    roots.sort_by(f64::total_cmp);
    for t in roots {
        let h = (w + d * t).dot(u);
        if t >= 0.0 && (0.0..=len).contains(&h) {
            // Near the rim or the silhouette rounding may decide: flag it.
            let near_edge = h.abs() < 1e-4 || (h - len).abs() < 1e-4 || disc.sqrt() / qa < 1e-4;
            return Some((t, near_edge));
        }
    }
    None
}

#[test]
fn cylinder_matches_analytic_geometry_on_both_backends() {
    let (c, a, b, r) = tilted();
    assert!((c.radius as f64 - r).abs() < 1e-6);
    assert!((c.length as f64 - (b - a).length()).abs() < 1e-6);
    // Area: 2 pi r l, which the sampler uses.
    let g = Geometry::Cylinder(c);
    let area = ShapeSampler::new(&g).unwrap().area() as f64;
    assert!((area - 2.0 * std::f64::consts::PI * r * (b - a).length()).abs() < 1e-5);
    let sh = shape(g.clone(), 0, None);
    for backend in backends() {
        let accel = caustica::accel::build(backend, &[&g]).unwrap();
        let (mut hits, mut edges) = (0, 0);
        for i in 0..20000u64 {
            let mut s = Sampler::new(7, i, 0);
            let ray = rng_ray(&mut s, 2.0);
            let want = analytic(ray.o.as_dvec3(), ray.d.as_dvec3(), a, b, r);
            let got = accel.intersect(&ray);
            assert_eq!(got.is_some(), accel.occluded(&ray), "{backend:?} {ray:?}");
            match (want, got) {
                (None, None) => {}
                (Some((t, edge)), Some(h)) => {
                    hits += 1;
                    // Relative 1e-5: the f64 solution rounded to f32, and
                    // the f32 transform of the ray into object space.
                    if (h.t as f64 - t).abs() > 1e-5 * t.max(1.0) {
                        assert!(edge, "{backend:?} {ray:?}: t {} vs {t}", h.t);
                        edges += 1;
                        continue;
                    }
                    let si = surface_interaction(&sh, 0, &ray, &h);
                    let p = si.point.p.as_dvec3();
                    let u = (b - a).normalize();
                    let radial = (p - a) - u * (p - a).dot(u);
                    assert!((radial.length() - r).abs() < 1e-5, "on the surface");
                    let n = si.point.n.as_dvec3();
                    assert!((n - radial / radial.length()).length() < 1e-4, "outward");
                    assert!((h.ng.as_dvec3() - n).length() < 1e-4);
                    assert!((si.uv.y as f64 - (p - a).dot(u) / (b - a).length()).abs() < 1e-5);
                }
                // Rounding at a rim or silhouette: counted, and bounded below.
                (Some((_, true)), None) | (None, Some(_)) => edges += 1,
                (w, g) => panic!("{backend:?} {ray:?}: analytic {w:?}, backend {g:?}"),
            }
        }
        assert!(hits > 1000, "{hits}");
        assert!(edges < 20, "{edges}");
    }
}

fn transformed(m: &TriangleMesh, t: &DAffine3) -> TriangleMesh {
    TriangleMesh {
        positions: m
            .positions
            .iter()
            .map(|p| t.transform_point3(p.as_dvec3()).as_vec3())
            .collect(),
        ..m.clone()
    }
}

/// Three instances of a group with a mesh and a cylinder, and the same
/// shapes flattened into world space.
fn instanced_and_flat() -> (Vec<Geometry>, Vec<Geometry>, Vec<DAffine3>) {
    let mesh = icosphere(2, 0.5);
    let child_mesh = Arc::new(Geometry::Mesh(mesh.clone()));
    let cyl_to_group = DAffine3::from_translation(DVec3::new(0.8, 0.0, 0.0));
    let (p0, p1, r) = (DVec3::ZERO, DVec3::new(0.0, 0.0, 1.0), 0.2);
    let child_cyl = Arc::new(Geometry::Cylinder(
        Cylinder::new(cyl_to_group, p0, p1, r).unwrap(),
    ));
    let placements = vec![
        DAffine3::from_translation(DVec3::new(-1.5, 0.0, 0.0)),
        DAffine3::from_scale_rotation_translation(
            DVec3::splat(0.7),
            DQuat::from_rotation_y(1.0),
            DVec3::new(1.2, 0.5, -0.3),
        ),
        // A mirror (uniform scale -1 in x... a reflection) and a lift.
        DAffine3::from_scale_rotation_translation(
            DVec3::new(-1.0, 1.0, 1.0),
            DQuat::from_rotation_z(0.3),
            DVec3::new(0.0, 1.6, 0.4),
        ),
    ];
    let mut inst = Vec::new();
    let mut flat = Vec::new();
    for m in &placements {
        inst.push(Geometry::Instance(
            Instance::new(child_mesh.clone(), *m).unwrap(),
        ));
        inst.push(Geometry::Instance(
            Instance::new(child_cyl.clone(), *m).unwrap(),
        ));
        flat.push(Geometry::Mesh(transformed(&mesh, m)));
        flat.push(Geometry::Cylinder(
            Cylinder::new(*m * cyl_to_group, p0, p1, r).unwrap(),
        ));
    }
    // Shared: one mesh and one cylinder for six shapes.
    assert_eq!(Arc::strong_count(&child_mesh), 4);
    (inst, flat, placements)
}

#[test]
fn instances_hit_like_flattened_copies() {
    let (inst, flat, _) = instanced_and_flat();
    let ir: Vec<&Geometry> = inst.iter().collect();
    let fr: Vec<&Geometry> = flat.iter().collect();
    let ishapes: Vec<Shape> = inst.iter().map(|g| shape(g.clone(), 0, None)).collect();
    let fshapes: Vec<Shape> = flat.iter().map(|g| shape(g.clone(), 0, None)).collect();
    for backend in backends() {
        let ai = caustica::accel::build(backend, &ir).unwrap();
        let af = caustica::accel::build(backend, &fr).unwrap();
        let mut hits = 0;
        let mut close = 0;
        for i in 0..20000u64 {
            let mut s = Sampler::new(11, i, 0);
            let ray = rng_ray(&mut s, 2.5);
            let (hi, hf) = (ai.intersect(&ray), af.intersect(&ray));
            assert_eq!(hi.is_some(), ai.occluded(&ray));
            match (hi, hf) {
                (None, None) => {}
                (Some(x), Some(y)) => {
                    hits += 1;
                    // The instance transforms the ray, the copy the vertices:
                    // the same geometry up to a few ulps of rounding, so a ray
                    // through an edge may pick the neighbour (a tie).
                    let rel = (x.t - y.t).abs() / x.t.max(1.0);
                    if (x.geom_id, x.prim_id) != (y.geom_id, y.prim_id) {
                        assert!(rel < 1e-5, "{backend:?} {ray:?}: {x:?} vs {y:?}");
                        close += 1;
                        continue;
                    }
                    assert!(rel < 2e-5, "{backend:?} {ray:?}: {x:?} vs {y:?}");
                    let g = x.geom_id as usize;
                    let si = surface_interaction(&ishapes[g], g, &ray, &x);
                    let sf = surface_interaction(&fshapes[g], g, &ray, &y);
                    assert!((si.point.p - sf.point.p).length() < 1e-4);
                    assert!((si.uv - sf.uv).length() < 1e-4, "{} vs {}", si.uv, sf.uv);
                    // A mirrored copy's triangles wind the other way, so the
                    // copy's normal may be flipped; the instance keeps the
                    // group's outward normal, as Mitsuba's instance does.
                    assert!(si.point.n.dot(sf.point.n).abs() > 0.9999);
                    assert!(x.ng.dot(si.point.n) > 0.9999, "{x:?} vs {:?}", si.point.n);
                    if matches!(flat[g], Geometry::Cylinder(_)) || g < 4 {
                        assert!(si.point.n.dot(sf.point.n) > 0.9999);
                    }
                }
                (x, y) => {
                    // Only rays grazing an edge may differ.
                    let t = x.or(y).unwrap().t;
                    let other = if x.is_some() { &af } else { &ai };
                    let nudge = |dt: f32| Ray {
                        o: ray.o + Vec3::new(dt, -dt, dt),
                        ..ray
                    };
                    let stable = other.intersect(&nudge(1e-4 * t.max(1.0))).is_none()
                        && other.intersect(&nudge(-1e-4 * t.max(1.0))).is_none();
                    assert!(!stable || close < 10, "{backend:?} {ray:?}: {x:?} vs {y:?}");
                    close += 1;
                }
            }
        }
        assert!(hits > 1000, "{hits}");
        assert!(close < 20, "{backend:?}: {close} rays on edges");
    }
}

#[cfg(feature = "embree")]
fn instance_scene() -> caustica::scene::Scene {
    let (inst, _, _) = instanced_and_flat();
    let mut shapes: Vec<Shape> = inst.into_iter().map(|g| shape(g, 0, None)).collect();
    let (c, _, _, _) = tilted();
    shapes.push(shape(Geometry::Cylinder(c), 0, None));
    let cam = camera(
        Vec3::new(0.5, 1.0, 6.0),
        Vec3::new(0.0, 0.5, 0.0),
        Vec3::Y,
        50.0,
        32,
        32,
    );
    scene(
        shapes,
        vec![caustica::scene::Bsdf::diffuse(Vec3::splat(0.5))],
        vec![],
        cam,
        32,
        32,
    )
}

#[cfg(feature = "embree")]
#[test]
fn crosscheck_agrees_with_instances_and_cylinders() {
    use caustica::accel::crosscheck::{crosscheck, generate_rays};
    use caustica::accel::Backend;
    let s = instance_scene();
    let a = build(&s, Backend::Embree);
    let b = build(&s, Backend::Bvh);
    let rays = generate_rays(&s, 50000, 3);
    let rep = crosscheck(a.as_ref(), b.as_ref(), &rays, &s);
    assert_eq!((rep.hit_mismatches, rep.id_mismatches), (0, 0), "{rep:#?}");
    // Both backends transform the ray into the group's space in f32 (Embree
    // with its own inverse of the same matrix), so the hit points agree to
    // a few ulps of the coordinates, as for plain meshes (tests/crosscheck.rs).
    assert!(rep.max_rel_normal_diff < 1e-5, "{rep:?}");
    assert_eq!((rep.self_hits_a, rep.self_hits_b), (0, 0), "{rep:?}");
}

#[test]
fn instance_sampling_is_on_the_surface() {
    let (inst, _, placements) = instanced_and_flat();
    for (k, g) in inst.iter().enumerate() {
        let sm = ShapeSampler::new(g).expect("similarity instances can be sampled");
        let child_area = match g {
            Geometry::Instance(i) => ShapeSampler::new(&i.child).unwrap().area(),
            _ => unreachable!(),
        };
        let s = placements[k / 2].matrix3.x_axis.length() as f32;
        assert!((sm.area() - child_area * s * s).abs() < 1e-4 * sm.area());
        let accel = caustica::accel::build(common::backends()[0], &[g]).unwrap();
        let sh = shape(g.clone(), 0, None);
        for i in 0..200u64 {
            let mut smp = Sampler::new(5, i, 1);
            let a = sm.sample(&sh, smp.next_1d(), smp.next_2d());
            // A ray from outside along -n towards the point hits it.
            let o = a.point.p + a.point.n * 0.01;
            let h = accel.intersect(&Ray::new(o, -a.point.n)).expect("hit");
            assert!((h.t - 0.01).abs() < 1e-4, "{k} {h:?}");
        }
    }
    // A non-uniform scale cannot be sampled uniformly by area: no sampler.
    let m = Arc::new(Geometry::Mesh(icosphere(1, 1.0)));
    let ns = Instance::new(m, DAffine3::from_scale(DVec3::new(1.0, 2.0, 1.0))).unwrap();
    assert!(ShapeSampler::new(&Geometry::Instance(ns)).is_none());
    // Nested instances and singular transforms are refused.
    let m = Arc::new(Geometry::Mesh(icosphere(1, 1.0)));
    let i1 = Instance::new(m.clone(), DAffine3::IDENTITY).unwrap();
    assert!(Instance::new(Arc::new(Geometry::Instance(i1)), DAffine3::IDENTITY).is_none());
    assert!(Instance::new(m, DAffine3::from_scale(DVec3::new(1.0, 0.0, 1.0))).is_none());
}
