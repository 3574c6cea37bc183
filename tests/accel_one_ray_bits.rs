//! `Accel::batches_are_one_ray_bits` and `Accel::batches_are_wide` say what
//! the backends' batches are, and `PhotonTracer::for_context` asks them
//! rather than guessing from the shapes: an Embree scene holding its
//! spheres (an `EmbreeTuning` with `analytic_spheres_max = 0`, as
//! `examples/accel_study` builds) says no and keeps the one-ray tracer,
//! where the old rule (16 spheres or fewer and an Embree name) took the
//! wavefront, whose sphere hits would round apart.

use caustica::accel::{self, bvh::Bvh, Accel, Backend};
use caustica::context::Context;
use caustica::photon::trace::PhotonTracer;
use caustica::scene::light::Lights;
use caustica::scene::{Geometry, TriangleMesh};
use glam::Vec3;

fn triangle() -> Geometry {
    Geometry::Mesh(TriangleMesh {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
        indices: vec![[0, 1, 2]],
        ..Default::default()
    })
}

fn ball(x: f32) -> Geometry {
    Geometry::Sphere {
        center: Vec3::new(x, 0.0, 2.0),
        radius: 0.3,
    }
}

/// The Rust BVH batches by the scalar loop: the one-ray bits, not wide.
#[test]
fn bvh_batches_are_the_one_ray_calls() {
    let (t, b) = (triangle(), ball(0.0));
    let bvh = Bvh::build(&[&t, &b]);
    assert!(bvh.batches_are_one_ray_bits());
    assert!(!bvh.batches_are_wide());
    assert!(!bvh.batches_are_streams8());
}

/// Embree says yes for triangles alone and for triangles beside spheres it
/// tests in Rust, no where its own scene holds spheres (chosen by the
/// tuning, or more than `ANALYTIC_SPHERES_MAX` of them).
#[cfg(feature = "embree")]
#[test]
fn embree_says_whether_its_batches_are_the_one_ray_bits() {
    use caustica::accel::embree::{
        embree_runs_avx2, embree_runs_avx512, EmbreeScene, EmbreeTuning, ANALYTIC_SPHERES_MAX,
    };
    let t = triangle();
    let balls: Vec<Geometry> = (0..=ANALYTIC_SPHERES_MAX).map(|i| ball(i as f32)).collect();
    let few: Vec<&Geometry> = std::iter::once(&t).chain(&balls[..2]).collect();
    let many: Vec<&Geometry> = std::iter::once(&t).chain(&balls).collect();
    let tuned = |shapes: &[&Geometry], analytic_spheres_max| {
        EmbreeScene::build_tuned(
            shapes,
            &EmbreeTuning {
                analytic_spheres_max,
                ..EmbreeTuning::default()
            },
        )
        .unwrap()
    };
    assert!(EmbreeScene::build(&[&t])
        .unwrap()
        .batches_are_one_ray_bits());
    assert!(EmbreeScene::build(&few).unwrap().batches_are_one_ray_bits());
    assert!(!tuned(&few, 0).batches_are_one_ray_bits());
    assert!(!EmbreeScene::build(&many)
        .unwrap()
        .batches_are_one_ray_bits());
    // Wide where its own device runs AVX-512; a device pinned to AVX2 is not.
    let s = EmbreeScene::build(&[&t]).unwrap();
    assert_eq!(s.batches_are_wide(), embree_runs_avx512(""));
    let avx2 = EmbreeScene::build_tuned(
        &[&t],
        &EmbreeTuning {
            device_config: "isa=avx2".into(),
            ..EmbreeTuning::default()
        },
    )
    .unwrap();
    assert!(!avx2.batches_are_wide());
    // The streams are AVX2's where the device runs AVX2 and not AVX-512.
    assert_eq!(
        s.batches_are_streams8(),
        embree_runs_avx2("") && !embree_runs_avx512("")
    );
    assert_eq!(avx2.batches_are_streams8(), embree_runs_avx2(""));
    let sse = EmbreeScene::build_tuned(
        &[&t],
        &EmbreeTuning {
            device_config: "isa=sse4.2".into(),
            ..EmbreeTuning::default()
        },
    )
    .unwrap();
    assert!(!sse.batches_are_wide() && !sse.batches_are_streams8());
    assert!(!embree_runs_avx2("threads=1,isa=sse4.2") && !embree_runs_avx2("isa=avx"));
}

/// The photon pass's choice on the glass scene (a sphere among meshes):
/// the wavefront on default Embree with AVX-512 (16 lanes) or AVX2 (32
/// lanes, also on an AVX2-pinned device), the one-ray tracer with the
/// sphere in Embree, on an SSE-pinned device, and on the BVH.
#[test]
fn for_context_asks_the_accelerator() {
    let scene =
        caustica::scene::load_scene(std::path::Path::new("scenes/glass-sphere-caustic.xml"), &[])
            .unwrap();
    let lights = Lights::new(&scene);
    let tracer = |acc: &dyn Accel| {
        PhotonTracer::for_context(&Context {
            scene: &scene,
            accel: acc,
            lights: &lights,
        })
    };
    let bvh = accel::build_for_scene(Backend::Bvh, &scene).unwrap();
    assert_eq!(tracer(bvh.as_ref()), PhotonTracer::OneRay);
    #[cfg(feature = "embree")]
    {
        use caustica::accel::embree::{
            embree_runs_avx2, embree_runs_avx512, EmbreeScene, EmbreeTuning,
        };
        let shapes = scene.geometries();
        let default = accel::build_for_scene(Backend::Embree, &scene).unwrap();
        let want = if embree_runs_avx512("") {
            PhotonTracer::Wavefront16
        } else if embree_runs_avx2("") {
            PhotonTracer::Wavefront32
        } else {
            PhotonTracer::OneRay
        };
        assert_eq!(tracer(default.as_ref()), want);
        let tuned =
            |tuning: &EmbreeTuning| tracer(&EmbreeScene::build_tuned(&shapes, tuning).unwrap());
        // Spheres in Embree: its kernels round them apart, so one ray.
        let in_embree = EmbreeTuning {
            analytic_spheres_max: 0,
            ..EmbreeTuning::default()
        };
        assert_eq!(tuned(&in_embree), PhotonTracer::OneRay);
        // Pinned to AVX2: the streams (where the host has AVX2).
        let avx2 = EmbreeTuning {
            device_config: "isa=avx2".into(),
            ..EmbreeTuning::default()
        };
        let want = if embree_runs_avx2("") {
            PhotonTracer::Wavefront32
        } else {
            PhotonTracer::OneRay
        };
        assert_eq!(tuned(&avx2), want);
        let sse = EmbreeTuning {
            device_config: "isa=sse4.2".into(),
            ..EmbreeTuning::default()
        };
        assert_eq!(tuned(&sse), PhotonTracer::OneRay);
    }
}
