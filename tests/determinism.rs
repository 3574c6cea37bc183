//! Same seed, same bits, whatever the thread count: for every sampler, with
//! adaptive sampling, and for the AOVs.

mod common;

use common::*;
use glam::Vec3;

use caustica::film::{Aov, Image};
use caustica::integrators::Stats;
use caustica::render::{Adaptive, RenderResult, RenderSettings};
use caustica::sampling::{SamplerConfig, SamplerKind};
use caustica::scene::{Bsdf, Emitter, Scene};

fn test_scene() -> Scene {
    let (w, h) = (40, 30);
    let cam = camera(Vec3::new(0.0, -3.0, 2.0), Vec3::ZERO, Vec3::Z, 60.0, w, h);
    scene(
        vec![
            shape(square(0.0, 0.0, 0.0, 3.0, false), 0, None),
            shape(square(0.5, 0.0, 1.0, 0.3, false), 1, None),
            shape(square(0.0, 0.0, 2.0, 0.5, true), 0, Some(0)),
        ],
        vec![
            Bsdf::diffuse(Vec3::new(0.7, 0.5, 0.3)),
            Bsdf::diffuse(Vec3::splat(0.2)),
        ],
        vec![
            Emitter::Area {
                shape: 2,
                radiance: Vec3::splat(4.0),
                texture: None,
            },
            Emitter::Point {
                position: Vec3::new(1.0, 1.0, 1.5),
                intensity: Vec3::splat(2.0),
            },
        ],
        cam,
        w,
        h,
    )
}

fn bits(i: &Image) -> Vec<u32> {
    i.pixels
        .iter()
        .flat_map(|p| p.map(f32::to_bits))
        .collect::<Vec<_>>()
}

#[test]
fn same_image_for_one_and_two_threads() {
    let sc = test_scene();
    for backend in backends() {
        let (a, sa) = with_threads(1, || render_image(&sc, backend, 7, 11));
        let (b, sb) = with_threads(2, || render_image(&sc, backend, 7, 11));
        assert_eq!(sa, sb, "statistics must not depend on the thread count");
        assert_eq!(
            bits(&a),
            bits(&b),
            "{backend:?}: images differ between 1 and 2 threads"
        );
        let (c, _) = with_threads(2, || render_image(&sc, backend, 7, 12));
        assert_ne!(
            bits(&a),
            bits(&c),
            "a different seed must give a different image"
        );
    }
}

/// Image, statistics, per-pixel counts and AOVs of a render, as bits.
fn fingerprint(r: &RenderResult) -> (Vec<u32>, Stats, Vec<u32>, Vec<Vec<u32>>) {
    (
        bits(&r.film.image()),
        r.stats.clone(),
        r.film.counts().to_vec(),
        r.aovs.iter().map(|(_, i)| bits(i)).collect(),
    )
}

const KINDS: [SamplerKind; 6] = [
    SamplerKind::Independent,
    SamplerKind::Stratified,
    SamplerKind::Lhs,
    SamplerKind::Multijitter,
    SamplerKind::Halton,
    SamplerKind::Sobol,
];

#[test]
fn every_sampler_gives_the_same_bits_for_one_and_two_threads() {
    let sc = test_scene();
    let mut images = Vec::new();
    for kind in KINDS {
        let s = RenderSettings::new(SamplerConfig::new(kind, 5, 16), 16);
        let a = with_threads(1, || render_settings(&sc, &s));
        let b = with_threads(2, || render_settings(&sc, &s));
        assert_eq!(
            fingerprint(&a),
            fingerprint(&b),
            "{kind:?}: 1 and 2 threads differ"
        );
        assert_eq!(a.spp_done, 16);
        assert_eq!(a.samples, 16 * 40 * 30);
        images.push(bits(&a.film.image()));
    }
    // The samplers really are different sequences.
    for i in 0..images.len() {
        for j in 0..i {
            assert_ne!(images[i], images[j], "{:?} = {:?}", KINDS[i], KINDS[j]);
        }
    }
    // The independent config is the plain render.
    let (plain, _) = with_threads(2, || {
        render_image(&sc, caustica::accel::Backend::Bvh, 16, 5)
    });
    assert_eq!(bits(&plain), images[0]);
}

#[test]
fn adaptive_sampling_and_aovs_are_deterministic() {
    let sc = test_scene();
    for kind in [SamplerKind::Independent, SamplerKind::Sobol] {
        let mut s = RenderSettings::new(SamplerConfig::new(kind, 3, 128), 128);
        s.adaptive = Some(Adaptive {
            threshold: 0.05,
            min_samples: 8,
        });
        s.aovs = Aov::ALL.to_vec();
        let a = with_threads(1, || render_settings(&sc, &s));
        let b = with_threads(2, || render_settings(&sc, &s));
        assert_eq!(fingerprint(&a), fingerprint(&b), "{kind:?}");
        assert_eq!(a.converged, b.converged);
        // Some pixels stopped early (the black background at 8 samples, the
        // smooth lit floor before 128), and some ran to the end.
        let counts = a.film.counts();
        let min = *counts.iter().min().unwrap();
        let max = *counts.iter().max().unwrap();
        assert_eq!(min, 8, "{kind:?}: black pixels stop at the minimum");
        assert!(max > 8, "{kind:?}: noisy pixels keep sampling");
        assert!(a.samples < 128 * 40 * 30);
        assert_eq!(
            a.samples,
            counts.iter().map(|&c| c as u64).sum::<u64>(),
            "samples are the sum of the counts"
        );
        // The spp AOV is the count map.
        let spp = &a.aovs.iter().find(|(k, _)| *k == Aov::Spp).unwrap().1;
        for (p, &c) in spp.pixels.iter().zip(counts) {
            assert_eq!(*p, [c as f32; 3]);
        }
    }
}
