//! Embree against the Rust BVH: the same rays at both, on every scene in
//! `scenes/` and on generated hard cases. The bar is zero disagreements that
//! are not ties (two primitives at distances equal within 1e-5 relative).
#![cfg(feature = "embree")]

mod common;

use common::*;
use glam::Vec3;

use caustica::accel::crosscheck::{crosscheck, generate_rays, CrosscheckReport};
use caustica::accel::Backend;
use caustica::sampling::Sampler;
use caustica::scene::{Bsdf, Geometry, Scene, Shape, TriangleMesh};

fn check(scene: &Scene, n: usize, what: &str) -> CrosscheckReport {
    check_with(scene, n, what, 4e-6)
}

fn check_with(scene: &Scene, n: usize, what: &str, normal_tol: f32) -> CrosscheckReport {
    let a = build(scene, Backend::Embree);
    let b = build(scene, Backend::Bvh);
    let rays = generate_rays(scene, n, 5);
    let rep = crosscheck(a.as_ref(), b.as_ref(), &rays, scene);
    assert_eq!(
        (rep.hit_mismatches, rep.id_mismatches),
        (0, 0),
        "{what}: {} hit and {} id disagreements in {} rays; e.g. {:#?}",
        rep.hit_mismatches,
        rep.id_mismatches,
        rep.rays,
        rep.examples
    );
    // Where both hit the same primitive, the hit points agree across the
    // surface to within 64 f32 ulps of the coordinates' magnitude
    // (2^-24 * 64 = 3.8e-6): each backend's distance carries its own error of
    // up to about 32 ulps (pbrt-v4 bounds the watertight test's t by a few
    // gamma(3) times the largest coordinate), and the two errors can add.
    // Measured: up to 2.1e-6 on large overlapping triangles.
    // Along the ray the distance of a grazing hit is ill-conditioned (its
    // error grows as 1/cos), so it is reported but not held to this bar.
    assert!(rep.max_rel_normal_diff < normal_tol, "{what}: {rep:?}");
    // The batch (stream) entry points answer what the one-ray calls do, on
    // each backend, by the same rules and bar as across backends (Embree's
    // stream kernels round differently), and occlusion agrees with the
    // closest hit, one ray at a time and in batches.
    assert_eq!(
        (
            rep.batch_mismatches_a,
            rep.batch_mismatches_b,
            rep.occluded_mismatches_a,
            rep.occluded_mismatches_b,
            rep.invalid_answers_a,
            rep.invalid_answers_b
        ),
        (0, 0, 0, 0, 0, 0),
        "{what}: batch/occlusion disagreements: {rep:?}"
    );
    assert!(
        rep.max_rel_normal_diff_batch < normal_tol,
        "{what}: batch hit points: {rep:?}"
    );
    rep
}

fn mesh_scene(meshes: Vec<TriangleMesh>) -> Scene {
    let shapes: Vec<Shape> = meshes
        .into_iter()
        .map(|m| shape(Geometry::Mesh(m), 0, None))
        .collect();
    let b = shapes.iter().fold(caustica::geometry::Aabb::EMPTY, |b, s| {
        b.union(&s.geometry.bounds())
    });
    let c = b.center();
    let r = b.extent().length().max(1e-30);
    let cam = camera(c + Vec3::new(0.3, 0.4, 1.5) * r, c, Vec3::Y, 45.0, 64, 64);
    scene(
        shapes,
        vec![Bsdf::diffuse(Vec3::splat(0.5))],
        vec![],
        cam,
        64,
        64,
    )
}

fn soup(n: u32, seed: u64, size: f32) -> TriangleMesh {
    let mut m = TriangleMesh::default();
    for i in 0..n {
        let mut s = Sampler::new(seed, i as u64, 0);
        let c = Vec3::new(s.next_1d(), s.next_1d(), s.next_1d()) * 2.0 - Vec3::ONE;
        for _ in 0..3 {
            let d = Vec3::new(s.next_1d(), s.next_1d(), s.next_1d()) - Vec3::splat(0.5);
            m.positions.push(c + d * size);
        }
        m.indices.push([3 * i, 3 * i + 1, 3 * i + 2]);
    }
    m
}

/// A regular n x n grid of quads in z = 0 split into triangles: every
/// interior edge and vertex is shared, so rays aimed at them test
/// watertightness.
fn grid(n: u32) -> TriangleMesh {
    let mut m = TriangleMesh::default();
    for j in 0..=n {
        for i in 0..=n {
            m.positions.push(
                Vec3::new(i as f32 / n as f32, j as f32 / n as f32, 0.0) * 2.0
                    - Vec3::new(1.0, 1.0, 0.0),
            );
        }
    }
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i;
            m.indices.push([a, a + 1, a + n + 2]);
            m.indices.push([a, a + n + 2, a + n + 1]);
        }
    }
    m
}

fn icosphere(levels: u32) -> TriangleMesh {
    common::icosphere(levels, 1.0)
}

fn scaled(mut m: TriangleMesh, s: f32) -> TriangleMesh {
    for p in &mut m.positions {
        *p *= s;
    }
    m
}

#[test]
fn every_scene_in_scenes_dir() {
    let mut n = 0;
    for e in std::fs::read_dir("scenes").unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "xml") {
            let sc = caustica::scene::load_scene(&p, &[]).unwrap_or_else(|e| panic!("{e}"));
            check(&sc, 50_000, &p.display().to_string());
            n += 1;
        }
    }
    assert!(n >= 3, "expected the Cornell box, an OBJ and a PLY scene");
}

#[test]
fn random_triangle_soups() {
    for (seed, size) in [(1, 0.05), (2, 0.5), (3, 2.0)] {
        check(
            &mesh_scene(vec![soup(5000, seed, size)]),
            50_000,
            &format!("soup {seed}"),
        );
    }
}

#[test]
fn degenerate_and_sliver_triangles() {
    let mut m = soup(2000, 9, 0.3);
    // Zero-area: repeated vertices and collinear vertices.
    let base = m.positions.len() as u32;
    m.positions.extend([
        Vec3::new(0.1, 0.1, 0.1),
        Vec3::new(0.1, 0.1, 0.1),
        Vec3::new(0.1, 0.1, 0.1),
        Vec3::new(-0.5, 0.0, 0.0),
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(0.5, 0.0, 0.0),
    ]);
    m.indices.push([base, base + 1, base + 2]);
    m.indices.push([base + 3, base + 4, base + 5]);
    // Slivers: long and needle-thin.
    for i in 0..500 {
        let mut s = Sampler::new(10, i, 0);
        let a = Vec3::new(s.next_1d(), s.next_1d(), s.next_1d()) * 2.0 - Vec3::ONE;
        let b = Vec3::new(s.next_1d(), s.next_1d(), s.next_1d()) * 2.0 - Vec3::ONE;
        let k = m.positions.len() as u32;
        m.positions
            .extend([a, b, (a + b) * 0.5 + Vec3::splat(1e-4 * s.next_1d())]);
        m.indices.push([k, k + 1, k + 2]);
    }
    // A needle's plane is itself ill-conditioned: its normal, from the cross
    // product of two nearly parallel edges, is uncertain by about
    // eps * length / width = 6e-8 * 2 / 1e-4 ~ 1e-3 rad, so where both
    // backends hit the same needle their points may differ across it by that
    // much of the distance (5e-2 allows for t up to ~3 scene units and
    // needles thinner than 1e-4). For the same reason a ray leaving a needle
    // may re-hit it: allowed for at most 0.1% of the rays, never elsewhere.
    let rep = check_with(&mesh_scene(vec![m]), 50_000, "degenerate and slivers", 5e-2);
    assert!(rep.self_hits_a + rep.self_hits_b <= 50, "{rep:?}");
}

/// Rays aimed exactly at a shared vertex or edge midpoint of the grid that
/// Embree's default mode (`RTC_SCENE_FLAG_NONE`, Mitsuba 3's default) may
/// let through: without the robust flag Embree's triangle test is not
/// watertight. Measured: 75 of the 675 rays (11%, Embree 3.13.5, AVX2);
/// the bound is 1/6 of the rays (112). Robust mode leaks none (tested in
/// `shared_edges_are_watertight_in_robust_mode`), nor does the BVH; rays not
/// aimed at an edge see no difference (`rays_from_inside_a_closed_mesh_always_hit`,
/// the crosschecks above: zero disagreements in either mode).
const LEAK_BOUND: usize = 675 / 6;

#[test]
fn shared_edges_and_vertices_default_mode_leaks_little() {
    let sc = mesh_scene(vec![grid(16)]);
    let a = build(&sc, Backend::Embree);
    let b = build(&sc, Backend::Bvh);
    let g = grid(16);
    let mut rays = Vec::new();
    for (k, v) in g.positions.iter().enumerate() {
        // Interior vertices and the midpoints of the edges leaving them.
        if v.x.abs() >= 1.0 || v.y.abs() >= 1.0 {
            continue;
        }
        let mut s = Sampler::new(4, k as u64, 0);
        for target in [
            *v,
            *v + Vec3::new(1.0 / 16.0, 0.0, 0.0),
            *v + Vec3::new(1.0 / 16.0, 1.0 / 16.0, 0.0),
        ] {
            let o = Vec3::new(s.next_1d() - 0.5, s.next_1d() - 0.5, 1.0 + s.next_1d()) * 3.0;
            rays.push(caustica::geometry::Ray::new(o, (target - o).normalize()));
        }
    }
    let mut leaks = 0;
    for r in &rays {
        leaks += a.intersect(r).is_none() as usize;
        assert!(
            b.intersect(r).is_some(),
            "the BVH leaked through a shared edge/vertex: {r:?}"
        );
    }
    eprintln!("default-mode Embree: {leaks} of {} rays leaked", rays.len());
    assert_eq!(rays.len(), 675);
    assert!(leaks <= LEAK_BOUND, "{leaks} of {} rays leaked", rays.len());
}

#[test]
fn scaled_scenes() {
    for s in [1e-4f32, 1.0, 1e5] {
        let rep = check(
            &mesh_scene(vec![scaled(icosphere(3), s), scaled(grid(8), s * 3.0)]),
            30_000,
            &format!("scale {s}"),
        );
        assert_eq!(
            (rep.self_hits_a, rep.self_hits_b),
            (0, 0),
            "scale {s}: rays leaving a surface hit it again: {rep:?}"
        );
    }
}

#[test]
fn rays_from_inside_a_closed_mesh_always_hit() {
    let sc = mesh_scene(vec![icosphere(3)]);
    let a = build(&sc, Backend::Embree);
    let b = build(&sc, Backend::Bvh);
    for i in 0..20_000 {
        let mut s = Sampler::new(8, i, 0);
        let o = (Vec3::new(s.next_1d(), s.next_1d(), s.next_1d()) - Vec3::splat(0.5)) * 0.8;
        let d = caustica::sampling::warp::square_to_uniform_sphere(s.next_2d());
        let r = caustica::geometry::Ray::new(o, d);
        let (ha, hb) = (a.intersect(&r), b.intersect(&r));
        assert!(
            ha.is_some() && hb.is_some(),
            "escaped a closed mesh: {r:?} {ha:?} {hb:?}"
        );
    }
    check(&sc, 20_000, "icosphere");
}

#[test]
fn spheres_agree() {
    let shapes = vec![
        shape(
            Geometry::Sphere {
                center: Vec3::new(0.0, 0.0, 0.0),
                radius: 1.0,
            },
            0,
            None,
        ),
        shape(
            Geometry::Sphere {
                center: Vec3::new(2.5, 0.3, -0.2),
                radius: 0.4,
            },
            0,
            None,
        ),
        shape(
            Geometry::Sphere {
                center: Vec3::new(1e3, 0.0, 0.0),
                radius: 1e-2,
            },
            0,
            None,
        ),
    ];
    let cam = camera(Vec3::new(0.0, 1.0, 6.0), Vec3::ZERO, Vec3::Y, 50.0, 64, 64);
    let sc = scene(shapes, vec![Bsdf::diffuse(Vec3::ONE)], vec![], cam, 64, 64);
    let rep = check(&sc, 50_000, "spheres");
    assert_eq!((rep.self_hits_a, rep.self_hits_b), (0, 0), "{rep:?}");
}

/// The same scene with Embree built in robust mode (the scene property
/// `embree_use_robust_intersections`).
fn robust(mut sc: Scene) -> Scene {
    sc.embree_use_robust_intersections = true;
    sc
}

#[test]
fn robust_mode_crosscheck_is_exact() {
    // `RTC_SCENE_FLAG_ROBUST` on the scenes the default mode is checked on
    // above, by the same bar (zero disagreements that are not ties, hit
    // points within 4e-6 of the coordinates).
    let cbox =
        caustica::scene::load_scene(std::path::Path::new("scenes/cornell-box.xml"), &[]).unwrap();
    assert_eq!(
        build(&robust(cbox.clone()), Backend::Embree).name(),
        "embree-robust"
    );
    check(&robust(cbox), 50_000, "Cornell box, robust");
    check(&robust(mesh_scene(vec![grid(16)])), 30_000, "grid, robust");
    for s in [1e-4f32, 1e5] {
        let rep = check(
            &robust(mesh_scene(vec![
                scaled(icosphere(3), s),
                scaled(grid(8), s * 3.0),
            ])),
            30_000,
            &format!("scale {s}, robust"),
        );
        assert_eq!((rep.self_hits_a, rep.self_hits_b), (0, 0), "{rep:?}");
    }
}

#[test]
fn shared_edges_are_watertight_in_robust_mode() {
    // As `shared_edges_and_vertices_are_watertight`, Embree in robust mode:
    // no ray leaks.
    let sc = robust(mesh_scene(vec![grid(16)]));
    let a = build(&sc, Backend::Embree);
    assert_eq!(a.name(), "embree-robust");
    let g = grid(16);
    let mut n = 0;
    for (k, v) in g.positions.iter().enumerate() {
        if v.x.abs() >= 1.0 || v.y.abs() >= 1.0 {
            continue;
        }
        let mut s = Sampler::new(4, k as u64, 0);
        for target in [
            *v,
            *v + Vec3::new(1.0 / 16.0, 0.0, 0.0),
            *v + Vec3::new(1.0 / 16.0, 1.0 / 16.0, 0.0),
        ] {
            let o = Vec3::new(s.next_1d() - 0.5, s.next_1d() - 0.5, 1.0 + s.next_1d()) * 3.0;
            let r = caustica::geometry::Ray::new(o, (target - o).normalize());
            assert!(a.intersect(&r).is_some(), "robust Embree leaked: {r:?}");
            n += 1;
        }
    }
    assert!(n > 600, "{n} rays");
}

/// A scene file in a fresh temporary directory, loaded.
fn load_file(name: &str, xml: &str) -> Result<Scene, caustica::scene::SceneError> {
    let dir = std::env::temp_dir().join(format!("caustica-robust-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("scene.xml");
    std::fs::write(&p, xml).unwrap();
    let r = caustica::scene::load_scene(&p, &[]);
    std::fs::remove_dir_all(&dir).ok();
    r
}

fn flag_scene(prop: &str) -> String {
    format!("<scene version=\"3.0.0\">\n    {prop}\n    <shape type=\"sphere\"/>\n</scene>\n")
}

#[test]
fn scene_property_chooses_the_embree_flags() {
    use caustica::accel::embree::EmbreeScene;
    let robust_flag = 4; // RTC_SCENE_FLAG_ROBUST
    for (prop, want) in [
        ("", false),
        (
            r#"<boolean name="embree_use_robust_intersections" value="false"/>"#,
            false,
        ),
        (
            r#"<boolean name="embree_use_robust_intersections" value="true"/>"#,
            true,
        ),
    ] {
        let sc = load_file("ok", &flag_scene(prop)).unwrap_or_else(|e| panic!("{prop}: {e}"));
        assert_eq!(sc.embree_use_robust_intersections, want, "{prop}");
        // What Embree itself reports for the scene the renderer builds.
        let e =
            EmbreeScene::build_with(&sc.geometries(), sc.embree_use_robust_intersections).unwrap();
        assert_eq!(e.is_robust(), want, "{prop}");
        assert_eq!(e.scene_flags(), vec![if want { robust_flag } else { 0 }]);
        let name = build(&sc, Backend::Embree).name();
        assert_eq!(name, if want { "embree-robust" } else { "embree" });
    }
    // Child scenes of instances carry the same flags.
    let child = std::sync::Arc::new(Geometry::Mesh(grid(2)));
    let inst = Geometry::Instance(
        caustica::scene::instance::Instance::new(child, glam::DAffine3::IDENTITY).unwrap(),
    );
    for robust in [false, true] {
        let e = EmbreeScene::build_with(&[&inst], robust).unwrap();
        let f = if robust { robust_flag } else { 0 };
        assert_eq!(e.scene_flags(), vec![f, f], "robust {robust}");
    }
}

#[test]
fn ill_typed_robust_property_is_a_clear_error() {
    for (prop, want) in [
        (
            r#"<integer name="embree_use_robust_intersections" value="1"/>"#,
            "must be a <boolean>",
        ),
        (
            r#"<boolean name="embree_use_robust_intersections" value="maybe"/>"#,
            "maybe",
        ),
        (
            r#"<boolean name="embree_use_robust" value="true"/>"#,
            "unknown parameter 'embree_use_robust'",
        ),
    ] {
        let e = load_file("bad", &flag_scene(prop)).expect_err(prop);
        let msg = e.to_string();
        assert!(
            msg.contains("scene.xml") && msg.contains(":2"),
            "{prop}: {msg}"
        );
        assert!(msg.contains(want), "{prop}: {msg}");
    }
}

#[test]
fn coherent_camera_batch_answers_bit_for_bit() {
    // The camera batch goes through `intersect_batch_coherent`: it must give
    // the very hits `intersect_batch` gives (not only up to ties), in both
    // modes, so that the coherent hint changes no image (robust-mode images
    // stay those of before the hint).
    let sc = caustica::scene::load_scene(
        std::path::Path::new("scenes/cornell-box.xml"),
        &[("res".to_string(), "64".to_string())],
    )
    .unwrap();
    let (w, h) = (sc.film.width, sc.film.height);
    let mut rays = Vec::new();
    for p in 0..w * h {
        for i in 0..4u64 {
            let mut s = Sampler::new(0, p as u64, i);
            let j = s.next_2d();
            let (x, y) = ((p % w) as f32 + j.x, (p / w) as f32 + j.y);
            rays.push(sc.camera.generate_ray(x / w as f32, y / h as f32));
        }
    }
    for sc in [sc.clone(), robust(sc)] {
        let a = build(&sc, Backend::Embree);
        let mut plain = vec![None; rays.len()];
        let mut coherent = vec![None; rays.len()];
        for (r, (p, c)) in rays
            .chunks(1024)
            .zip(plain.chunks_mut(1024).zip(coherent.chunks_mut(1024)))
        {
            a.intersect_batch(r, p);
            a.intersect_batch_coherent(r, c);
        }
        assert!(plain.iter().filter(|h| h.is_some()).count() > rays.len() / 2);
        assert_eq!(plain, coherent, "{}", a.name());
    }
}

/// `intersect_batch_raw_ng` (the wavefront's closest-hit batch): Embree
/// leaves `ng` unnormalised, and `normalize_or_zero` of it gives the bits
/// of `intersect_batch` / `intersect_batch_coherent` (the same primitives
/// as the one-ray `intersect`), also through an instance
/// (whose normal matrix the raw path applies too) and on a sphere; the BVH
/// forwards and says its normals are unit.
#[cfg(feature = "embree")]
#[test]
fn raw_normal_batch_normalises_to_the_unit_normal() {
    use caustica::accel::embree::EmbreeScene;
    use caustica::accel::Accel;
    use caustica::geometry::Ray;
    // A 2 x 2 grid scaled by 3 (so Embree's raw triangle normal is not
    // unit), rotated and moved through an instance, and a sphere.
    let child = std::sync::Arc::new(Geometry::Mesh(grid(2)));
    let to_world = glam::DAffine3::from_scale_rotation_translation(
        glam::DVec3::splat(3.0),
        glam::DQuat::from_rotation_y(0.3),
        glam::DVec3::new(-2.5, 0.0, -1.0),
    );
    let inst =
        Geometry::Instance(caustica::scene::instance::Instance::new(child, to_world).unwrap());
    let mesh = Geometry::Mesh({
        let mut m = grid(2);
        for p in &mut m.positions {
            *p = *p * 3.0 + Vec3::new(0.0, 0.0, -5.0);
        }
        m
    });
    let ball = Geometry::Sphere {
        center: Vec3::new(0.8, 0.7, 2.0),
        radius: 0.3,
    };
    let shapes = [&inst, &mesh, &ball];
    let rays: Vec<Ray> = (0..300)
        .map(|i| {
            let (x, y) = ((i % 20) as f32 / 10.0 - 1.0, (i / 20) as f32 / 7.5 - 1.0);
            Ray::new(Vec3::new(0.0, 0.0, 6.0), Vec3::new(x, y, -4.0))
        })
        .collect();
    let e = EmbreeScene::build(&shapes).unwrap();
    let one: Vec<_> = rays.iter().map(|r| e.intersect(r)).collect();
    let hit_ids: std::collections::BTreeSet<u32> =
        one.iter().flatten().map(|h| h.geom_id).collect();
    assert_eq!(hit_ids.len(), 3, "every shape hit: {hit_ids:?}");
    for coherent in [false, true] {
        // Against the same stream kernel (Embree's stream and one-ray
        // kernels round spheres differently: the same hits, not the same
        // bits, as the crosscheck's batch comparison allows).
        let mut unit = vec![None; rays.len()];
        if coherent {
            e.intersect_batch_coherent(&rays, &mut unit);
        } else {
            e.intersect_batch(&rays, &mut unit);
        }
        let mut raw = vec![None; rays.len()];
        assert!(e.intersect_batch_raw_ng(&rays, &mut raw, coherent));
        let mut not_unit = 0;
        for ((r, o), u) in raw.iter_mut().zip(&one).zip(&unit) {
            assert_eq!(
                r.map(|h| (h.geom_id, h.prim_id)),
                o.map(|h| (h.geom_id, h.prim_id))
            );
            if let Some(h) = r {
                not_unit += usize::from((h.ng.length() - 1.0).abs() > 1e-3);
                h.ng = h.ng.normalize_or_zero();
            }
            assert_eq!(r, u, "coherent {coherent}");
        }
        assert!(not_unit > 0, "the raw normals were normalised already");
    }
    let bvh = caustica::accel::bvh::Bvh::build(&shapes);
    let mut hits = vec![None; rays.len()];
    assert!(!bvh.intersect_batch_raw_ng(&rays, &mut hits, false));
    let bvh_one: Vec<_> = rays.iter().map(|r| bvh.intersect(r)).collect();
    assert_eq!(hits, bvh_one);
}
