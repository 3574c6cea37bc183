//! The irradiance cache's caustic term read from precomputed caustic
//! irradiance (`caustic_precomputed_fraction`, `irrcache/caustic.rs`):
//! against the full k-nearest estimate, under a budget, and through saved
//! preprocessing.

mod common;

use std::path::Path;

use caustica::film::Image;
use caustica::integrators::{self, Context, Integrator};
use caustica::scene::light::Lights;
use caustica::scene::{load_scene, IntegratorSpec, Scene, Value};

/// The glass + mirror box at `res`² under `irrcache` around `photonmapper`
/// (50k global photons, the scene's 50k caustic photons), with `params`.
fn glass_box(res: u32, params: &[(&str, Value)]) -> Scene {
    let defines = [("res".to_string(), res.to_string())];
    let mut sc = load_scene(Path::new("scenes/cornell-both-maps.xml"), &defines).unwrap();
    let mut nested = IntegratorSpec {
        kind: "photonmapper".into(),
        ..Default::default()
    };
    nested
        .props
        .values
        .insert("global_photons".into(), Value::Integer(50_000));
    sc.integrator = IntegratorSpec {
        kind: "irrcache".into(),
        nested: Some(Box::new(nested)),
        ..Default::default()
    };
    sc.integrator
        .props
        .values
        .insert("sample_rays".into(), Value::Integer(16));
    for (k, v) in params {
        sc.integrator.props.values.insert(k.to_string(), v.clone());
    }
    sc
}

/// Preprocess (fill seed 1, under a 5 s budget if `budget`), optionally
/// through saved preprocessing, and render `spp` at seed 3: the image and
/// the report.
fn run(sc: &Scene, spp: u32, budget: bool, reload: bool) -> (Image, serde_json::Value) {
    let acc = common::build(sc, caustica::accel::Backend::default_available());
    let lights = Lights::new(sc);
    let ctx = Context {
        scene: sc,
        accel: acc.as_ref(),
        lights: &lights,
    };
    let mut ic = integrators::irrcache::IrrCache::from_spec(&sc.integrator).unwrap();
    if budget {
        ic.set_deadline(Some(
            std::time::Instant::now() + std::time::Duration::from_secs(5),
        ));
    }
    ic.preprocess(&ctx, 1, &mut Vec::new()).unwrap();
    if reload {
        let bytes = ic.save_preprocess().unwrap();
        ic = integrators::irrcache::IrrCache::from_spec(&sc.integrator).unwrap();
        ic.load_preprocess(&ctx, &bytes, &mut Vec::new()).unwrap();
    }
    if spp == 0 {
        return (Image::new(1, 1), ic.report());
    }
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let r = caustica::render::render(
        &ctx,
        &ic as &dyn Integrator,
        &caustica::render::RenderOptions {
            spp,
            seed: 3,
            progress: false,
        },
        &cancel,
    );
    (r.film.image(), ic.report())
}

fn caustics(fraction: f64) -> Vec<(&'static str, Value)> {
    vec![
        ("component", Value::String("caustics".into())),
        ("caustic_precomputed_fraction", Value::Float(fraction)),
    ]
}

/// The caustic term read from precomputed irradiance against the full
/// k-nearest estimate at every sample, on the same photon maps and the same
/// camera samples (64², 64 spp, the scene's 50k caustic photons, a quarter
/// precomputed): the difference is the lookup's alone. Two measures:
/// - the image sum within 4%: the nearest value of an estimate whose own
///   disc holds the query, taken over the image, is the full estimate
///   resampled at the radiance photons' spacing (a fraction of the
///   estimate's radius); measured +1.3%. Reading the nearest value at any
///   distance within the caustic radius (the global map's lookup) measured
///   +7.7%: its values leak across the glass sphere's contact shadow.
/// - relMSE against the full estimate (`(a - b)^2 / (b^2 + 0.01)`) below
///   2e-4: measured 1.9e-5; the plain nearest lookup measured 1.5e-3.
///
/// And the map is used: most reads found a value (measured 98.6%).
#[test]
fn precomputed_caustics_are_the_full_estimate_resampled() {
    let (full, _) = run(&glass_box(64, &caustics(0.0)), 64, false, false);
    let (pre, rep) = run(&glass_box(64, &caustics(0.25)), 64, false, false);
    let sum = |img: &Image| -> f64 { img.pixels.iter().flatten().map(|&v| v as f64).sum() };
    let ratio = sum(&pre) / sum(&full);
    let e = full
        .pixels
        .iter()
        .zip(&pre.pixels)
        .flat_map(|(a, b)| a.iter().zip(b.iter()))
        .map(|(&a, &b)| {
            let (a, b) = (a as f64, b as f64);
            (b - a).powi(2) / (a * a + 0.01)
        })
        .sum::<f64>()
        / (3 * full.pixels.len()) as f64;
    let c = &rep["caustic_read"];
    let reads = c["caustic_precomputed_reads"].as_f64().unwrap();
    let fallbacks = c["caustic_fallbacks"].as_f64().unwrap();
    eprintln!(
        "precomputed / full caustic sum {ratio:.4}, relMSE {e:.3e}, {reads} reads, {fallbacks} fell back"
    );
    assert!(sum(&full) > 0.0, "no caustic light");
    assert_eq!(c["caustic_radiance_photons"].as_u64().unwrap(), 12_500);
    assert!((ratio - 1.0).abs() < 0.04, "sum ratio {ratio}");
    assert!(e < 2e-4, "relMSE {e:e} against the full estimate");
    assert!(reads > 0.0 && fallbacks < 0.1 * reads, "{c}");
}

/// Under a time budget the caustic irradiance is precomputed (at most a
/// quarter of the caustic photons, a plan of at least 1/32 where the pilot
/// finds it too slow, cut by its deadline) unless the scene gives the fraction, and then every camera
/// sample reads it (`caustic_lookups` stays 1: the roulette's saving was
/// the search this removes); without a budget nothing is precomputed, so
/// images rendered without `--time` do not change; on the plain box (no
/// caustic map) nothing is built.
#[test]
fn budget_precomputes_the_caustics_unless_given() {
    let chosen = |params: &[(&str, Value)], budget: bool| {
        let (_, r) = run(&glass_box(8, params), 0, budget, false);
        (
            r["caustic_read"]["caustic_precomputed_fraction"]
                .as_f64()
                .unwrap(),
            r["cache"]["caustic_lookups"].as_f64().unwrap(),
        )
    };
    let (f, q) = chosen(&[], true);
    // The plan is in [1/32, 1/4]; the build then stops at its share's
    // deadline, so the fraction reached (what the report gives) may fall
    // below the plan's floor on a slow or loaded machine (CI saw 0.029), but
    // not to 0: the share (5% of this 5 s budget, ~0.2 s) is many 1024-photon
    // chunks' time, and a chunk checks the clock only before it starts.
    assert!(f > 0.0 && f <= 0.25 + 1e-6, "{f}");
    assert_eq!(q, 1.0);
    assert_eq!(chosen(&[], false), (0.0, 1.0));
    let off = [("caustic_precomputed_fraction", Value::Float(0.0))];
    assert_eq!(chosen(&off, true), (0.0, 0.5));
    let mut plain = load_scene(
        Path::new("scenes/cornell-box.xml"),
        &[("res".to_string(), "8".to_string())],
    )
    .unwrap();
    plain.integrator = glass_box(8, &[]).integrator;
    let acc = common::build(&plain, caustica::accel::Backend::default_available());
    let lights = Lights::new(&plain);
    let ctx = Context {
        scene: &plain,
        accel: acc.as_ref(),
        lights: &lights,
    };
    let mut ic = integrators::irrcache::IrrCache::from_spec(&plain.integrator).unwrap();
    ic.set_deadline(Some(
        std::time::Instant::now() + std::time::Duration::from_secs(5),
    ));
    ic.preprocess(&ctx, 1, &mut Vec::new()).unwrap();
    let r = ic.report();
    assert_eq!(r["caustic_read"]["caustic_radiance_photons"], 0);
}

/// Saved preprocessing keeps the precomputed caustic irradiance: the image
/// rendered after a save and a load is the one rendered from the built
/// maps, bit for bit, and the loaded map is read (its reads counted).
#[test]
fn saved_preprocessing_keeps_the_precomputed_caustics() {
    let sc = glass_box(32, &caustics(0.25));
    let (built, _) = run(&sc, 4, false, false);
    let (loaded, rep) = run(&sc, 4, false, true);
    assert!(built.pixels == loaded.pixels);
    assert!(
        rep["caustic_read"]["caustic_precomputed_reads"]
            .as_u64()
            .unwrap()
            > 0
    );
}

/// Under a budget the inner photon mapper's caustic-share pilot runs inside
/// `irrcache` too (`photonmapper/share.rs`; it was off with the per-pixel
/// gather pilot): on the seed's metal ring (32x24, no hand settings) the
/// caustic map's blur is most of the predicted error (pilot: bias² 2.7e-2
/// against camera-sample noise 1e-3), so the share is raised and the map
/// holds more photons than the pilot pass traced; the fixed 4x share had
/// 1.7-3.1x the relMSE of a hand-set 3x photon share at 4 s (BENCHMARKS.md,
/// branch `deliver3`). And the precomputed caustic irradiance is taken from
/// the merged map's photons, not the pilot pass's: its photons over the
/// fraction reached are the map's count (the deadline's fraction is
/// `done / kept photons`), within 1% for the rounding of a stride.
#[test]
fn budget_raises_the_caustic_share_inside_irrcache() {
    let defines = [
        ("res".to_string(), "32".to_string()),
        ("height".to_string(), "24".to_string()),
    ];
    let mut sc = load_scene(Path::new("scenes/metal-ring.xml"), &defines).unwrap();
    sc.integrator = IntegratorSpec {
        kind: "irrcache".into(),
        nested: Some(Box::new(IntegratorSpec {
            kind: "photonmapper".into(),
            ..Default::default()
        })),
        ..Default::default()
    };
    sc.integrator
        .props
        .values
        .insert("sample_rays".into(), Value::Integer(16));
    let (_, r) = run(&sc, 0, true, false);
    let choices: Vec<&str> = r["inner"]["budget_choices"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    assert!(
        choices
            .iter()
            .any(|c| c.starts_with("caustic share raised")),
        "{choices:?}"
    );
    let pilot: f64 = choices
        .iter()
        .find_map(|c| c.strip_prefix("caustic photons: "))
        .and_then(|c| c.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap();
    let map = r["inner"]["maps"]["caustic"]["photons"].as_f64().unwrap();
    assert!(map > 1.1 * pilot, "map {map}, pilot pass {pilot}");
    let read = &r["caustic_read"];
    let n = read["caustic_radiance_photons"].as_f64().unwrap();
    let f = read["caustic_precomputed_fraction"].as_f64().unwrap();
    assert!(n > 0.0 && f > 0.0, "{read}");
    assert!((n / f / map - 1.0).abs() < 0.01, "{n} / {f} vs map {map}");
}
