//! The batched photon tracer (wavefronts of photon paths through
//! `Accel::intersect_batch`, `caustica::photon::batch`) against the scalar
//! one: the same photons, bit for bit, in the same order, for any batch
//! width and thread count. Exact equality is the right test: both run the
//! same per-bounce code on the same hits with each photon's own random
//! stream, so any difference is a bug (a lost, duplicated or reordered
//! store, or a stream shared between lanes).

mod common;

use common::*;

use caustica::accel::Backend;
use caustica::integrators::Context;
use caustica::photon::kdtree::PhotonMap;
use caustica::photon::trace::{trace_photons_with, MapKind, PassOptions, PhotonPass, Tracer};
use caustica::scene::light::Lights;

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

fn check(file: &str, kind: MapKind, target: usize, max_depth: u32, backend: Backend) {
    let scene = caustica::scene::load_scene(std::path::Path::new(file), &[]).unwrap();
    let acc = build(&scene, backend);
    let lights = Lights::new(&scene);
    let ctx = Context {
        scene: &scene,
        accel: acc.as_ref(),
        lights: &lights,
    };
    let opts = PassOptions {
        kind,
        target,
        seed: 5,
        targeting: true,
        max_depth,
    };
    let pass =
        |threads, tracer| with_threads(threads, || trace_photons_with(&ctx, &opts, None, tracer));
    let reference = pass(1, Tracer::Scalar);
    assert_eq!(reference.tracer, Tracer::Scalar);
    assert!(
        reference.photons.len() >= target,
        "{file} {kind:?}: {} stored",
        reference.photons.len()
    );
    let (want, want_map) = (pass_bits(&reference), map_bytes(&reference));
    for threads in [1, 2] {
        for tracer in [
            Tracer::Scalar,
            Tracer::Batched { width: 1 },
            Tracer::Batched { width: 7 },
            Tracer::Batched { width: 64 },
            Tracer::Batched { width: 256 },
            Tracer::Batched { width: 1000 },
        ] {
            let got = pass(threads, tracer);
            assert_eq!(got.tracer, tracer);
            let what = format!(
                "{file} {kind:?} depth {max_depth} {backend:?}, {threads} threads, {tracer:?}"
            );
            let bits = pass_bits(&got);
            assert_eq!(
                (bits.0, bits.1, bits.2),
                (want.0, want.1, want.2),
                "{what}: counts"
            );
            assert_eq!(bits.3.len(), want.3.len(), "{what}: stored");
            if let Some(i) = (0..bits.3.len()).find(|&i| bits.3[i] != want.3[i]) {
                panic!(
                    "{what}: stored photon {i} differs: {:?} vs {:?}",
                    bits.3[i], want.3[i]
                );
            }
            assert!(map_bytes(&got) == want_map, "{what}: maps differ");
        }
    }
}

#[test]
fn batched_cornell_global_is_the_scalar_map() {
    check(
        "scenes/cornell-box.xml",
        MapKind::Global,
        30_000,
        64,
        Backend::default_available(),
    );
}

#[test]
fn batched_glass_global_is_the_scalar_map() {
    check(
        "scenes/glass-sphere-caustic.xml",
        MapKind::Global,
        30_000,
        64,
        Backend::default_available(),
    );
}

#[test]
fn batched_glass_caustic_is_the_scalar_map() {
    check(
        "scenes/glass-sphere-caustic.xml",
        MapKind::Caustic,
        20_000,
        64,
        Backend::default_available(),
    );
}

/// Short paths (the last bounce stores and then stops, as the scalar loop's
/// `1..=max_depth`) and the Rust BVH's scalar `intersect_batch`.
#[test]
fn batched_short_paths_and_bvh_are_the_scalar_map() {
    check(
        "scenes/cornell-box.xml",
        MapKind::Global,
        20_000,
        2,
        Backend::Bvh,
    );
    check(
        "scenes/glass-sphere-caustic.xml",
        MapKind::Caustic,
        10_000,
        3,
        Backend::Bvh,
    );
}

/// Scenes with media keep the scalar tracer (free flights between hits),
/// and the pass says so.
#[test]
fn media_fall_back_to_the_scalar_tracer() {
    let scene = caustica::scene::load_scene(std::path::Path::new("scenes/volume-caustic.xml"), &[])
        .unwrap();
    assert!(!scene.media.is_empty());
    let acc = build(&scene, Backend::default_available());
    let lights = Lights::new(&scene);
    let ctx = Context {
        scene: &scene,
        accel: acc.as_ref(),
        lights: &lights,
    };
    let opts = PassOptions {
        kind: MapKind::Global,
        target: 2_000,
        seed: 5,
        targeting: true,
        max_depth: 64,
    };
    let a = trace_photons_with(&ctx, &opts, None, Tracer::Batched { width: 64 });
    assert_eq!(a.tracer, Tracer::Scalar);
    let b = trace_photons_with(&ctx, &opts, None, Tracer::Scalar);
    assert!(!a.photons.is_empty());
    assert_eq!(pass_bits(&a), pass_bits(&b));
}
