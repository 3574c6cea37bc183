//! Photon tracing (pass 1) against exact energy balances.

mod common;

use common::*;
use glam::Vec3;

use caustica::accel::Backend;
use caustica::integrators::Context;
use caustica::photon::kdtree::PhotonMap;
use caustica::photon::trace::{power_by_bounce, trace_photons, MapKind, PassOptions, PhotonPass};
use caustica::scene::light::Lights;
use caustica::scene::{Bsdf, Emitter, Geometry, Scene, Shape, TriangleMesh};

/// The set-up every test here shares: `scene` on `backend`, its lights, and
/// the context a photon pass reads, handed to `f`.
fn with_ctx<T>(scene: &Scene, backend: Backend, f: impl FnOnce(&Context) -> T) -> T {
    let acc = build(scene, backend);
    let lights = Lights::new(scene);
    let ctx = Context {
        scene,
        accel: acc.as_ref(),
        lights: &lights,
    };
    f(&ctx)
}

/// A scene file of the repository.
fn load(file: &str) -> Scene {
    caustica::scene::load_scene(std::path::Path::new(file), &[])
        .unwrap_or_else(|e| panic!("{file}: {e}"))
}

fn opts(kind: MapKind, target: usize, seed: u64, targeting: bool, max_depth: u32) -> PassOptions {
    PassOptions {
        kind,
        target,
        seed,
        targeting,
        max_depth,
    }
}

/// Everything a pass hands on, as bits: counts, then per stored photon its
/// position, power, direction, normal and bounce.
fn pass_bits(p: &PhotonPass) -> (u64, u64, bool, Vec<[u32; 13]>) {
    let photons = p
        .photons
        .iter()
        .map(|r| {
            let f = [
                r.position.to_array(),
                r.power.to_array(),
                r.direction.to_array(),
                r.normal.to_array(),
            ]
            .concat();
            let mut w = [r.bounce; 13];
            for (x, y) in w.iter_mut().zip(f) {
                *x = y.to_bits();
            }
            w
        })
        .collect();
    (p.emitted, p.guarded, p.capped, photons)
}

/// The packed, balanced map's bytes (what the renders read and
/// `--save-preprocess` writes).
fn map_bytes(p: &PhotonPass) -> Vec<u8> {
    let map = PhotonMap::build_from_raw(&p.photons);
    map.photons().iter().flat_map(|q| q.to_bytes()).collect()
}

/// A closed cube [-1,1]^3 wound inward (normals into the room).
fn inward_cube() -> TriangleMesh {
    let mut m = TriangleMesh::default();
    let faces: [(Vec3, Vec3, Vec3); 6] = [
        (Vec3::X, Vec3::Y, Vec3::Z),
        (-Vec3::X, Vec3::Z, Vec3::Y),
        (Vec3::Y, Vec3::Z, Vec3::X),
        (-Vec3::Y, Vec3::X, Vec3::Z),
        (Vec3::Z, Vec3::X, Vec3::Y),
        (-Vec3::Z, Vec3::Y, Vec3::X),
    ];
    for (n, a, b) in faces {
        let k = m.positions.len() as u32;
        for (s, t) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            m.positions.push(n + a * s + b * t);
        }
        // Wind so that (p1-p0) x (p2-p0) points to -n (inward).
        let e = (m.positions[k as usize + 1] - m.positions[k as usize])
            .cross(m.positions[k as usize + 2] - m.positions[k as usize]);
        if e.dot(n) > 0.0 {
            m.indices.extend([[k, k + 2, k + 1], [k, k + 3, k + 2]]);
        } else {
            m.indices.extend([[k, k + 1, k + 2], [k, k + 2, k + 3]]);
        }
    }
    m
}

/// A point light of intensity I inside a closed diffuse box of albedo rho:
/// every emitted photon hits a wall, so the power stored at bounce k is
/// Phi rho^(k-1) with Phi = 4 pi I, in expectation. With Russian roulette on
/// the albedo the photons keep power Phi/N, and the count surviving to
/// bounce k is binomial: at 200k photons the relative standard error of the
/// bounce-k total is sqrt((1 - rho^(k-1)) / (N rho^(k-1))), under 0.6% for
/// k <= 4 with rho = 0.6; 2% is more than three sigma.
#[test]
fn closed_box_stores_phi_rho_to_the_k() {
    let rho = 0.6f32;
    let i = 2.0f32;
    let cam = camera(Vec3::new(0.0, 0.0, 0.5), Vec3::ZERO, Vec3::Y, 60.0, 8, 8);
    let sc = scene(
        vec![Shape {
            geometry: Geometry::Mesh(inward_cube()),
            bsdf: 0,
            emitter: None,
            flip_normals: false,
            name: "box".into(),
        }],
        vec![Bsdf::diffuse(Vec3::splat(rho))],
        vec![Emitter::Point {
            position: Vec3::new(0.1, -0.2, 0.3),
            intensity: Vec3::splat(i),
        }],
        cam,
        8,
        8,
    );
    let pass = with_ctx(&sc, Backend::default_available(), |ctx| {
        trace_photons(ctx, &opts(MapKind::Global, 200_000, 1, false, 64))
    });
    assert!(!pass.capped);
    let phi = 4.0 * std::f64::consts::PI * i as f64;
    let by = power_by_bounce(&pass.photons);
    for (k, b) in by.iter().take(4).enumerate() {
        let expect = phi * (rho as f64).powi(k as i32);
        let got = b[0];
        assert!(
            ((got - expect) / expect).abs() < 0.02,
            "bounce {}: {got} vs {expect}",
            k + 1
        );
    }
    // Photons keep similar power: every stored photon has exactly Phi / N.
    let p0 = pass.photons[0].power.x;
    assert!(pass
        .photons
        .iter()
        .all(|p| (p.power.x - p0).abs() <= 1e-6 * p0));
    // Total stored power = Phi / (1 - rho) over all bounces (geometric sum).
    let total: f64 = by.iter().map(|b| b[0]).sum();
    let expect = phi / (1.0 - rho as f64);
    assert!(
        ((total - expect) / expect).abs() < 0.02,
        "{total} vs {expect}"
    );
}

/// The closed box of [`closed_box_stores_phi_rho_to_the_k`] at small
/// counts, where a pass now ends inside its first 16384 photons: every
/// emitted photon stores once at bounce 1, so the bounce-1 power is exactly
/// Phi whatever the count — if and only if the pass divides by the photons
/// whose paths it kept (one more or fewer in N = m + 1 is off by 1/N, over
/// 0.1% at 2000 stores; the f32 sums are good to 1e-5). The total stored
/// power of 64 passes of 2000 photons (seeds 1..64) averages to Phi / (1 -
/// rho) within 4 standard errors of their mean (the stopping bias is
/// sigma^2 / (mu T) = 3.75 / (2.5 x 2000) = 0.075%, a fifth of one standard
/// error of the mean: one pass's relative noise is sqrt(0.075%) = 2.7%, so
/// 4 se = 1.4%). And each pass holds 2000 photons plus less than the last
/// path's stores (the box keeps paths to bounce 64: under 64 over).
#[test]
fn closed_box_flux_is_right_at_small_counts() {
    let rho = 0.6f32;
    let i = 2.0f32;
    let cam = camera(Vec3::new(0.0, 0.0, 0.5), Vec3::ZERO, Vec3::Y, 60.0, 8, 8);
    let sc = scene(
        vec![Shape {
            geometry: Geometry::Mesh(inward_cube()),
            bsdf: 0,
            emitter: None,
            flip_normals: false,
            name: "box".into(),
        }],
        vec![Bsdf::diffuse(Vec3::splat(rho))],
        vec![Emitter::Point {
            position: Vec3::new(0.1, -0.2, 0.3),
            intensity: Vec3::splat(i),
        }],
        cam,
        8,
        8,
    );
    let phi = 4.0 * std::f64::consts::PI * i as f64;
    let target = 2000;
    let totals: Vec<f64> = with_ctx(&sc, Backend::default_available(), |ctx| {
        (1..=64)
            .map(|seed| {
                let pass = trace_photons(ctx, &opts(MapKind::Global, target, seed, false, 64));
                let n = pass.photons.len();
                assert!((target..target + 64).contains(&n), "seed {seed}: {n}");
                assert!(pass.emitted < 16384 && !pass.capped, "seed {seed}");
                let by = power_by_bounce(&pass.photons);
                assert!(
                    (by[0][0] / phi - 1.0).abs() < 1e-5,
                    "seed {seed}: bounce 1 {} vs {phi} from {} emitted",
                    by[0][0],
                    pass.emitted
                );
                by.iter().map(|b| b[0]).sum()
            })
            .collect()
    });
    let expect = phi / (1.0 - rho as f64);
    let k = totals.len() as f64;
    let mean = totals.iter().sum::<f64>() / k;
    let sd = (totals.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / (k - 1.0)).sqrt();
    let se = sd / k.sqrt();
    assert!(
        (mean - expect).abs() < 4.0 * se,
        "mean {mean} vs {expect} (4 se = {})",
        4.0 * se
    );
    // The spread is a pass's noise, not zero (the test can fail).
    assert!(sd / expect > 0.01 && sd / expect < 0.06, "sd {sd}");
}

/// Same seed, same photons, for 1 and 2 threads.
#[test]
fn photon_pass_is_deterministic() {
    let cam = camera(Vec3::new(0.0, 0.0, 0.5), Vec3::ZERO, Vec3::Y, 60.0, 8, 8);
    let sc = scene(
        vec![
            Shape {
                geometry: Geometry::Mesh(inward_cube()),
                bsdf: 0,
                emitter: None,
                flip_normals: false,
                name: "box".into(),
            },
            shape(square(0.0, 0.0, 0.99, 0.3, true), 0, Some(0)),
        ],
        vec![Bsdf::diffuse(Vec3::new(0.7, 0.5, 0.3))],
        vec![Emitter::Area {
            shape: 1,
            radiance: Vec3::splat(3.0),
            texture: None,
        }],
        cam,
        8,
        8,
    );
    let run = |threads| {
        with_threads(threads, || {
            with_ctx(&sc, Backend::Bvh, |ctx| {
                pass_bits(&trace_photons(
                    ctx,
                    &opts(MapKind::Global, 40_000, 9, false, 64),
                ))
            })
        })
    };
    assert_eq!(run(1), run(2));
}

/// The photon passes the renders make, on the repository's scenes: 1 and 2
/// threads store the same photons bit for bit (position, power, direction,
/// normal, bounce; emitted, guarded and capped counts) in the same order,
/// and the packed kd-trees are the same bytes. Exact equality is the right
/// test: photon `i` draws only from its own stream and the chunks are
/// concatenated in index order, so any difference is a bug. Short paths
/// (`max_depth` 2 and 3: the last bounce stores and stops) on the Rust BVH.
#[test]
fn scene_photon_maps_are_the_same_on_1_and_2_threads() {
    let cornell = load("scenes/cornell-box.xml");
    let glass = load("scenes/glass-sphere-caustic.xml");
    let default = Backend::default_available();
    for (name, sc, backend, o) in [
        (
            "cornell global",
            &cornell,
            default,
            opts(MapKind::Global, 30_000, 5, true, 64),
        ),
        (
            "glass global",
            &glass,
            default,
            opts(MapKind::Global, 30_000, 5, true, 64),
        ),
        (
            "glass caustic",
            &glass,
            default,
            opts(MapKind::Caustic, 20_000, 5, true, 64),
        ),
        (
            "cornell depth 2, bvh",
            &cornell,
            Backend::Bvh,
            opts(MapKind::Global, 20_000, 5, true, 2),
        ),
        (
            "glass caustic depth 3, bvh",
            &glass,
            Backend::Bvh,
            opts(MapKind::Caustic, 10_000, 5, true, 3),
        ),
    ] {
        let pass = |threads| {
            with_threads(threads, || {
                with_ctx(sc, backend, |ctx| trace_photons(ctx, &o))
            })
        };
        let (a, b) = (pass(1), pass(2));
        assert!(
            a.photons.len() >= o.target,
            "{name}: {} stored",
            a.photons.len()
        );
        let (wa, wb) = (pass_bits(&a), pass_bits(&b));
        assert_eq!((wa.0, wa.1, wa.2), (wb.0, wb.1, wb.2), "{name}: counts");
        assert_eq!(wa.3.len(), wb.3.len(), "{name}: stored");
        if let Some(i) = (0..wa.3.len()).find(|&i| wa.3[i] != wb.3[i]) {
            panic!(
                "{name}: stored photon {i} differs: {:?} vs {:?}",
                wa.3[i], wb.3[i]
            );
        }
        assert!(map_bytes(&a) == map_bytes(&b), "{name}: maps differ");
    }
}

/// Scenes with media trace their photons through free flights and null
/// boundaries (`photon::media_trace`): the same photons for 1 and 2 threads
/// there too.
#[test]
fn media_photon_pass_is_the_same_on_1_and_2_threads() {
    let sc = load("scenes/volume-caustic.xml");
    assert!(!sc.media.is_empty());
    let o = opts(MapKind::Global, 2_000, 5, true, 64);
    let pass = |threads| {
        with_threads(threads, || {
            with_ctx(&sc, Backend::default_available(), |ctx| {
                trace_photons(ctx, &o)
            })
        })
    };
    let a = pass(1);
    assert!(!a.photons.is_empty());
    assert_eq!(pass_bits(&a), pass_bits(&pass(2)));
}

/// Aiming caustic photons at the glass sphere's bounding sphere changes the
/// density photons are emitted with, and their powers compensate: the total
/// caustic power must match the untargeted pass. 40k photons each; the
/// untargeted total has a relative standard error near 0.5% (photon counts
/// are binomial, powers nearly equal), the targeted one less (its powers
/// vary with the emitter's cosine); 3% is over four sigma of the
/// difference. The targeted pass must also emit far fewer photons.
#[test]
fn caustic_targeting_is_unbiased_and_cheaper() {
    let sc = load("scenes/glass-sphere-caustic.xml");
    let (t, u) = with_ctx(&sc, Backend::default_available(), |ctx| {
        let run = |targeting| trace_photons(ctx, &opts(MapKind::Caustic, 40_000, 3, targeting, 64));
        (run(true), run(false))
    });
    let total = |p: &PhotonPass| p.photons.iter().map(|p| p.power.x as f64).sum::<f64>();
    let (pt, pu) = (total(&t), total(&u));
    assert!(
        ((pt - pu) / pu).abs() < 0.03,
        "targeted {pt} vs untargeted {pu}"
    );
    assert!(
        t.emitted * 5 < u.emitted,
        "targeting emitted {} vs {}",
        t.emitted,
        u.emitted
    );
}

/// The glass scene with its spheres (the glass ball and the light) made
/// icospheres (5,120 triangles each, smooth normals), on the default
/// backend: the pass picks the wavefront exactly where Embree runs its
/// AVX-512 kernels (16 lanes) or its AVX2 kernels (32 lanes; on the scene
/// as loaded too: its spheres are tested in Rust beside Embree's triangles),
/// and every width, on 1 and 2 threads, stores the one-ray tracer's
/// photons in its order, bit for bit, with its emitted, guarded and capped
/// counts, on the global and caustic passes (specular mesh bounces
/// through the packets; targets cut inside a chunk). Exact equality is
/// the right test: a photon draws only from its own stream and the batch
/// entry points give `intersect`'s hits on triangles.
#[test]
fn wavefront_photon_maps_are_the_one_ray_maps() {
    use caustica::photon::trace::{trace_photons_with, PhotonTracer};
    let glass = load("scenes/glass-sphere-caustic.xml");
    let mut meshed = glass.clone();
    for s in &mut meshed.shapes {
        if let Geometry::Sphere { center, radius } = s.geometry {
            let mut m = icosphere(4, radius);
            m.normals = Some(m.positions.iter().map(|p| p.normalize()).collect());
            for p in &mut m.positions {
                *p += center;
            }
            s.geometry = Geometry::Mesh(m);
        }
    }
    #[cfg(feature = "embree")]
    let (avx512, avx2) = (
        caustica::accel::embree::embree_runs_avx512(""),
        caustica::accel::embree::embree_runs_avx2(""),
    );
    #[cfg(not(feature = "embree"))]
    let (avx512, avx2) = (false, false);
    let default = Backend::default_available();
    // 16 lanes on Embree's AVX-512 packets, 32 on its AVX2 streams.
    let want = match (default == Backend::Embree, avx512, avx2) {
        (true, true, _) => PhotonTracer::Wavefront16,
        (true, false, true) => PhotonTracer::Wavefront32,
        _ => PhotonTracer::OneRay,
    };
    // The glass scene's sphere is tested in Rust beside Embree's triangles,
    // so the scene as loaded takes the wavefront too (its photons against
    // the one-ray tracer's: the library test
    // `wavefront_maps_are_the_one_ray_maps`).
    with_ctx(&glass, default, |ctx| {
        assert_eq!(PhotonTracer::for_context(ctx), want);
    });
    for o in [
        opts(MapKind::Global, 30_001, 9, true, 64),
        opts(MapKind::Caustic, 20_003, 9, true, 64),
    ] {
        with_ctx(&meshed, default, |ctx| {
            assert_eq!(PhotonTracer::for_context(ctx), want);
            let pass = |threads, t| with_threads(threads, || trace_photons_with(ctx, &o, None, t));
            let a = pass_bits(&pass(1, PhotonTracer::OneRay));
            assert!(
                a.3.len() >= o.target && !a.2,
                "{:?}: {} stored",
                o.kind,
                a.3.len()
            );
            for t in [
                PhotonTracer::Wavefront16,
                PhotonTracer::Wavefront32,
                PhotonTracer::Wavefront64,
            ] {
                for threads in [1, 2] {
                    let b = pass_bits(&pass(threads, t));
                    let what = format!("{:?} {t:?} {threads} threads", o.kind);
                    assert_eq!((a.0, a.1, a.2), (b.0, b.1, b.2), "{what}: counts");
                    let differ = a.3.iter().zip(&b.3).filter(|(x, y)| x != y).count();
                    assert!(
                        a.3.len() == b.3.len() && differ == 0,
                        "{what}: {differ} differ"
                    );
                }
            }
        });
    }
}
