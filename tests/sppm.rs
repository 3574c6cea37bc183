//! `sppm` (stochastic progressive photon mapping): the converged value in a
//! furnace, consistency on the glass-sphere caustic against a converged path
//! reference, the same image for 1 and 2 threads, time budgets, and what a
//! scene without emitters leaves out.

mod common;

use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use common::*;
use glam::Vec3;

use caustica::accel::Backend;
use caustica::film::read_image;
use caustica::integrators::{self, Context};
use caustica::render::{render_with, RenderResult, RenderSettings};
use caustica::sampling::SamplerConfig;
use caustica::scene::light::Lights;
use caustica::scene::{load_scene, Bsdf, Emitter, Geometry, Properties, Scene, Shape, Value};

fn set(sc: &mut Scene, kind: &str, params: &[(&str, Value)]) {
    sc.integrator.kind = kind.into();
    sc.integrator.props = Properties::default();
    for (k, v) in params {
        sc.integrator.props.values.insert(k.to_string(), v.clone());
    }
}

/// Preprocess and render with the scene's integrator: `passes` passes (or
/// until `time`), returning the result and the integrator's report.
fn run(
    sc: &Scene,
    passes: u32,
    seed: u64,
    time: Option<Duration>,
) -> (RenderResult, serde_json::Value, Vec<String>) {
    let acc = build(sc, Backend::Bvh);
    let lights = Lights::new(sc);
    let ctx = Context {
        scene: sc,
        accel: acc.as_ref(),
        lights: &lights,
    };
    let mut integ = integrators::create(&sc.integrator).unwrap();
    let mut log = Vec::new();
    integ.preprocess(&ctx, seed, &mut log).unwrap();
    let settings = RenderSettings {
        time_limit: time,
        ..RenderSettings::new(SamplerConfig::independent(seed), passes)
    };
    let r = render_with(&ctx, integ.as_ref(), &settings, &AtomicBool::new(false));
    (r, integ.report(), log)
}

fn furnace(rho: f32) -> Scene {
    let shapes = vec![Shape {
        geometry: Geometry::Sphere {
            center: Vec3::ZERO,
            radius: 1.0,
        },
        bsdf: 0,
        emitter: Some(0),
        flip_normals: true,
        name: "furnace".into(),
    }];
    let cam = camera(Vec3::ZERO, Vec3::new(0.0, 0.0, 1.0), Vec3::Y, 90.0, 32, 32);
    scene(
        shapes,
        vec![Bsdf::diffuse(Vec3::splat(rho))],
        vec![Emitter::Area {
            shape: 0,
            radiance: Vec3::ONE,
            texture: None,
        }],
        cam,
        32,
        32,
    )
}

/// A closed diffuse sphere of albedo 0.5 emitting Le = 1 inside: every
/// point sees L = Le / (1 - rho) = 2, of which Le is seen, rho Le = 0.5 is
/// direct light (NEE) and rho^2 Le / (1 - rho) = 0.5 comes from photons
/// (their second hit on). The ball of radius R around a point of a sphere
/// cuts exactly pi R^2 of its surface (Archimedes), so the density estimate
/// has no bias here at any radius: the test checks the normalisation by the
/// photons emitted, the radius and flux updates, and that first hits are
/// not counted twice. 16 passes x 40000 paths: the image means of seeds
/// 1-6 were 1.9953-2.0028 (standard deviation 0.12%); 1% is 8 sigma, while
/// counting the first hits too would give 2.25 (+12%), and a missed update
/// of tau by R'^2 / R^2 at least +30%.
#[test]
fn furnace_converges_to_le_over_one_minus_rho() {
    let mut sc = furnace(0.5);
    set(&mut sc, "sppm", &[("photon_count", Value::Integer(40_000))]);
    let (r, rep, _) = run(&sc, 16, 3, None);
    let img = r.film.image();
    let m = img.mean()[0];
    assert_eq!(r.spp_done, 16);
    assert_eq!(r.stats.nonfinite, 0);
    assert!((m - 2.0).abs() / 2.0 < 0.01, "mean {m}, expected 2");
    // Every pixel on its own: per-pixel noise with ~16 x 700 photons in
    // the final disc is a few percent; 15% is far outside it.
    for p in &img.pixels {
        assert!((p[0] - 2.0).abs() < 0.3, "pixel {p:?}");
    }
    // The radii shrank as the update says: with many photons per disc
    // every pass, R^2 falls roughly as passes^-(1 - alpha), so after 16
    // passes R / R0 is near 16^-0.15 = 0.66 (0.58 measured).
    let r0 = rep["initial_radius"].as_f64().unwrap();
    let rmax = rep["radius"]["max"].as_f64().unwrap();
    let rmin = rep["radius"]["min"].as_f64().unwrap();
    assert!(
        rmax < 0.75 * r0 && rmin > 0.4 * r0,
        "radius {rmin}..{rmax} from {r0}"
    );
    assert_eq!(rep["photons_emitted"].as_u64(), Some(16 * 40_000));
}

/// The glass-sphere caustic (the seed's slides 61-62) at 32x32 against a
/// converged path reference (65536 spp, committed beside this test with the
/// script that made it): the relMSE over the floor below the sphere (rows
/// 18-25: the caustic, the shadow around it and the lit floor; the rows
/// above show the sphere, where sub-pixel highlights of the light make
/// rare fireflies that are the camera side's noise, the same as path
/// tracing's) must fall as passes are added: below half its 4-pass value
/// after 64 passes, the mean over 2 seeds. With a fixed photon map the
/// bias would hold the error up; here the radii shrink. Measured (see the
/// printout): 0.15, 0.056 and 0.034 at 4, 16 and 64 passes (the caustic
/// is a line under a pixel wide, which the shrinking radii resolve slowly);
/// single seeds vary by up to 2x at 4 passes, hence the mean of two and
/// the bar at half rather than at the measured quarter.
#[test]
fn caustic_error_falls_with_passes() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"));
    let reference =
        read_image(&path.join("tests/reference/glass-sphere-caustic-path-32.exr")).unwrap();
    let mut sc = load_scene(
        &path.join("scenes/glass-sphere-caustic.xml"),
        &[("res".into(), "32".into())],
    )
    .unwrap();
    set(&mut sc, "sppm", &[("photon_count", Value::Integer(50_000))]);
    let err = |passes: u32| -> f64 {
        [11, 12]
            .iter()
            .map(|&seed| {
                let (r, _, _) = run(&sc, passes, seed, None);
                relmse_rows(&r.film.image(), &reference, 18, 26)
            })
            .sum::<f64>()
            / 2.0
    };
    let (e4, e16, e64) = (err(4), err(16), err(64));
    eprintln!("relMSE below the sphere: 4 passes {e4:.4e}, 16 {e16:.4e}, 64 {e64:.4e}");
    assert!(e16 < e4, "{e16} !< {e4}");
    assert!(e64 < 0.5 * e4, "{e64} !< 0.5 x {e4}");
}

/// Same seed, same bits, for 1 and 2 threads (camera rows and photon work
/// units run in parallel; deposits are summed in unit order).
#[test]
fn same_image_for_one_and_two_threads() {
    let mut sc = load_scene(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/glass-sphere-caustic.xml"),
        &[("res".into(), "24".into())],
    )
    .unwrap();
    set(
        &mut sc,
        "sppm",
        &[
            ("photon_count", Value::Integer(20_000)),
            ("granularity", Value::Integer(300)),
        ],
    );
    let a = with_threads(1, || run(&sc, 3, 5, None).0.film.image());
    let b = with_threads(2, || run(&sc, 3, 5, None).0.film.image());
    assert_eq!(a.pixels, b.pixels);
    assert!(a.mean()[0] > 0.0);
}

/// A time budget: passes until the deadline, the pass at it dropped, at
/// least one pass; the image is the one a render of that many passes gives.
#[test]
fn time_budget_keeps_whole_passes() {
    let mut sc = furnace(0.5);
    set(&mut sc, "sppm", &[("photon_count", Value::Integer(20_000))]);
    let (r, _, _) = run(&sc, u32::MAX, 9, Some(Duration::from_millis(300)));
    assert!(r.timed_out);
    assert!(r.spp_done >= 1);
    let (again, _, _) = run(&sc, r.spp_done, 9, None);
    assert_eq!(r.film.image().pixels, again.film.image().pixels);
}

/// No emitters: no photon pass, said in the log and the report; the image
/// is black. Bad parameters are errors naming the parameter.
#[test]
fn leaves_out_what_the_scene_does_not_need_and_rejects_bad_parameters() {
    let mut sc = furnace(0.5);
    sc.emitters.clear();
    sc.shapes[0].emitter = None;
    set(&mut sc, "sppm", &[("photon_count", Value::Integer(1000))]);
    let (r, rep, log) = run(&sc, 2, 1, None);
    assert!(log.iter().any(|l| l.contains("no photon pass")), "{log:?}");
    assert_eq!(rep["photon_pass"]["built"], false);
    assert_eq!(rep["photons_emitted"].as_u64(), Some(0));
    assert!(r.film.image().pixels.iter().all(|p| *p == [0.0; 3]));
    for (k, v) in [
        ("alpha", Value::Float(0.0)),
        ("alpha", Value::Float(1.5)),
        ("photon_count", Value::Integer(0)),
        ("initial_radius", Value::Float(-1.0)),
        ("max_depth", Value::Integer(0)),
        ("granularity", Value::Integer(0)),
        ("photons", Value::Integer(10)),
    ] {
        let mut s = furnace(0.5);
        set(&mut s, "sppm", &[(k, v)]);
        let e = integrators::create(&s.integrator).err().unwrap();
        assert!(e.contains(k), "{e}");
    }
}

/// The XML reader passes `sppm` and its Mitsuba-0.6 parameters (in Mitsuba
/// 3's spelling) to the renderer, which builds it; a misspelt one is an
/// error that lists the parameters.
#[test]
fn reads_from_xml() {
    let xml = |body: &str| {
        format!(
            r#"<scene version="3.0.0"><integrator type="sppm">{body}</integrator>
               <shape type="sphere"/></scene>"#
        )
    };
    let sc = caustica::scene::load_scene_str(
        &xml(
            r#"<integer name="photon_count" value="1000"/><float name="alpha" value="0.6"/>
                <float name="initial_radius" value="0.01"/><integer name="max_depth" value="6"/>
                <integer name="granularity" value="100"/>"#,
        ),
        Path::new("."),
        &[],
    )
    .unwrap();
    assert_eq!(sc.integrator.kind, "sppm");
    let integ = integrators::create(&sc.integrator).unwrap();
    assert_eq!(integ.name(), "sppm");
    let rep = integ.report();
    assert_eq!(rep["photon_count"], 1000);
    assert_eq!(rep["max_depth"], 6);
    let sc = caustica::scene::load_scene_str(
        &xml(r#"<integer name="photonCount" value="1000"/>"#),
        Path::new("."),
        &[],
    )
    .unwrap();
    let e = integrators::create(&sc.integrator).err().unwrap();
    assert!(
        e.contains("photonCount") && e.contains("photon_count"),
        "{e}"
    );
}
