//! `photonmapper` is consistent: on the glass-sphere caustic its error
//! against a converged path reference falls as the photon maps grow (with
//! k growing as sqrt(N), so that both the blur, ~ r² ~ k / N, and the
//! estimate's noise, ~ 1 / k, shrink).

mod common;

use std::path::Path;
use std::sync::atomic::AtomicBool;

use common::*;

use caustica::accel::Backend;
use caustica::film::{read_image, Image};
use caustica::integrators::{self, Context};
use caustica::render::{render_with, RenderSettings};
use caustica::sampling::SamplerConfig;
use caustica::scene::light::Lights;
use caustica::scene::{load_scene, Properties, Scene, Value};

/// `photonmapper` with `n` photons in each map and k-nearest lookups of
/// `k`, `spp` samples per pixel of 16 gather rays.
fn render(sc: &Scene, n: i64, k: i64, spp: u32, seed: u64) -> Image {
    let mut sc = sc.clone();
    sc.integrator.kind = "photonmapper".into();
    sc.integrator.props = Properties::default();
    for (name, v) in [
        ("global_photons", n),
        ("caustic_photons", n),
        ("global_lookup", k),
        ("caustic_lookup", k),
        ("gather_rays", 16),
    ] {
        sc.integrator
            .props
            .values
            .insert(name.into(), Value::Integer(v));
    }
    let acc = build(&sc, Backend::Bvh);
    let lights = Lights::new(&sc);
    let ctx = Context {
        scene: &sc,
        accel: acc.as_ref(),
        lights: &lights,
    };
    let mut integ = integrators::create(&sc.integrator).unwrap();
    let mut log = Vec::new();
    integ.preprocess(&ctx, seed, &mut log).unwrap();
    let settings = RenderSettings::new(SamplerConfig::independent(seed), spp);
    let r = render_with(&ctx, integ.as_ref(), &settings, &AtomicBool::new(false));
    assert_eq!(r.stats.nonfinite, 0);
    r.film.image()
}

/// The glass-sphere caustic (the seed's slides 61-62) at 32x32 against the
/// converged path reference `tests/reference/glass-sphere-caustic-path-32.exr`
/// (65536 spp, with the script that made it), over the floor below the
/// sphere (rows 18-25: the caustic, the shadow and the lit floor; the rows
/// above hold the sphere's sub-pixel highlights of the light, camera-side
/// fireflies that no photon count changes, as in `tests/sppm.rs`). Photon
/// counts x16 with k x4 (k ~ sqrt(N)), 64 spp of 16 gather rays: the
/// error, mean of 2 seeds, must fall at each step, and by the last step
/// below half the first. Measured when written (see the printout): 3.35e-2,
/// 1.67e-2, 1.03e-2 (the last at 0.31x the first; what is left is mostly
/// the camera side's noise at 64 spp, which no photon count lowers, so the
/// fall flattens). The bar at half, not at the measured third, leaves room
/// for the seed-to-seed spread of a 2-seed mean (single seeds differ by up
/// to ~30% here); a fixed map, or k fixed while N grows (the estimate's
/// noise ~ 1/k then stays), would not pass it.
#[test]
fn caustic_error_falls_as_photons_grow() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let reference =
        read_image(&root.join("tests/reference/glass-sphere-caustic-path-32.exr")).unwrap();
    let sc = load_scene(
        &root.join("scenes/glass-sphere-caustic.xml"),
        &[("res".into(), "32".into())],
    )
    .unwrap();
    let err = |n: i64, k: i64| -> f64 {
        [21, 22]
            .iter()
            .map(|&seed| relmse_rows(&render(&sc, n, k, 64, seed), &reference, 18, 26))
            .sum::<f64>()
            / 2.0
    };
    let e: Vec<f64> = [(1_000, 8), (16_000, 32), (256_000, 128)]
        .iter()
        .map(|&(n, k)| err(n, k))
        .collect();
    eprintln!(
        "relMSE below the sphere: 1k photons / k 8 {:.4e}, 16k / 32 {:.4e}, 256k / 128 {:.4e}",
        e[0], e[1], e[2]
    );
    assert!(e[1] < e[0], "{e:?}");
    assert!(e[2] < e[1], "{e:?}");
    assert!(e[2] < 0.5 * e[0], "{e:?}");
}
