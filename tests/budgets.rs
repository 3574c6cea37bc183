//! Budgets (issue 12): `--time` bounds the whole run for every integrator and
//! in `converge`; `--target-error` stops on an estimate of the image's
//! relMSE that matches the noise measured between independent renders; the
//! photon mapper's final gather is consistent (its error falls as photons
//! grow).

mod common;

use std::path::Path;
use std::process::Command;
use std::sync::atomic::AtomicBool;

use caustica::film::{read_image, Image};
use caustica::integrators::{self, Context};
use caustica::render::{render_with, RenderResult, RenderSettings};
use caustica::sampling::SamplerConfig;
use caustica::scene::light::Lights;
use caustica::scene::{load_scene, Scene, Value};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_caustica"))
}

fn tmpdir(name: &str) -> common::TempDir {
    common::TempDir::new("budgets", name)
}

fn box_scene(res: u32, kind: &str, params: &[(&str, Value)]) -> Scene {
    let defines = [("res".to_string(), res.to_string())];
    let mut sc = load_scene(Path::new("scenes/cornell-box.xml"), &defines).unwrap();
    sc.integrator.kind = kind.into();
    sc.integrator.props.values.clear();
    for (k, v) in params {
        sc.integrator.props.values.insert(k.to_string(), v.clone());
    }
    sc
}

fn render(sc: &Scene, s: &RenderSettings) -> RenderResult {
    let acc = common::build(sc, caustica::accel::Backend::default_available());
    let lights = Lights::new(sc);
    let ctx = Context {
        scene: sc,
        accel: acc.as_ref(),
        lights: &lights,
    };
    let mut integ = integrators::create(&sc.integrator).unwrap();
    integ.preprocess(&ctx, 1, &mut Vec::new()).unwrap();
    render_with(&ctx, integ.as_ref(), s, &AtomicBool::new(false))
}

fn relmse(a: &Image, r: &Image) -> f64 {
    caustica::report::metrics(a, r).unwrap().relmse
}

/// The half-image estimate of a render's noise against the noise measured
/// between two renders with different seeds: for independent images `A`,
/// `B` of the same spp, `relMSE(A, B)` is about twice the relMSE of either's
/// noise (`E[(A - B)^2] = 2 Var`, weighted by `1/(B^2 + 0.01)` instead of
/// the truth's, a few percent apart at 16 spp). The estimate averages a
/// one-degree-of-freedom chi-square over 64² x 3 pixel channels (relative
/// standard error ~3%, more with the box's bright ceiling light), and the
/// tolerance is 25%; a wrong factor (the /4 of equal halves, a missed
/// 1/n) is off by 2x or more.
#[test]
fn target_error_estimate_matches_the_noise_between_seeds() {
    let sc = box_scene(64, "path", &[]);
    let run = |seed: u64| {
        let mut s = RenderSettings::new(SamplerConfig::independent(seed), 16);
        s.target_error = Some(1e-12);
        render(&sc, &s)
    };
    let (a, b) = (run(1), run(2));
    let ea = a.error_estimate.clone().expect("an estimate");
    let eb = b.error_estimate.clone().expect("an estimate");
    assert_eq!((a.spp_done, b.spp_done), (16, 16));
    assert!(!ea.reached && ea.floor == 0.0, "{ea:?}");
    let measured = relmse(&a.film.image(), &b.film.image()) / 2.0;
    let estimated = 0.5 * (ea.variance + eb.variance);
    eprintln!(
        "measured {measured:.4e}, estimated {estimated:.4e} ({:.4e}, {:.4e})",
        ea.variance, eb.variance
    );
    assert!(
        (estimated / measured - 1.0).abs() < 0.25,
        "estimated {estimated} vs measured {measured}"
    );
}

/// With a target the render stops once the estimate reaches it, and not
/// much later: a target of twice the 16-spp noise needs about 8 spp (the
/// noise falls as 1/spp), and the passes sized from the estimate land
/// between 6 and 12 (the estimate's own noise and the first, doubling
/// passes before an estimate exists).
#[test]
fn target_error_stops_near_the_samples_it_needs() {
    let sc = box_scene(64, "path", &[]);
    let mut s = RenderSettings::new(SamplerConfig::independent(3), 16);
    s.target_error = Some(1e-12);
    let v16 = render(&sc, &s).error_estimate.unwrap().variance;
    let mut s = RenderSettings::new(SamplerConfig::independent(4), u32::MAX);
    s.target_error = Some(2.0 * v16);
    let r = render(&sc, &s);
    let e = r.error_estimate.unwrap();
    eprintln!(
        "target {:.3e}: {} spp, estimate {:.3e}",
        2.0 * v16,
        r.spp_done,
        e.variance
    );
    assert!(e.reached && e.variance <= 2.0 * v16);
    assert!((6..=12).contains(&r.spp_done), "{} spp", r.spp_done);
}

/// `--time T` bounds the whole run (load, photon passes, precomputation,
/// cache fill, render, write: the report's `wall_seconds`, timed from the
/// start of the command) for every integrator, on a scene that needs both
/// photon maps. Tolerance 10% + 0.1 s x the run's stretch: the pass or fill
/// batch running at the deadline is dropped at the next tile or batch, and
/// the image is written after the deadline's reserve; that slack is CPU
/// work, which a loaded machine stretches (`common::output_and_stretch`:
/// 1 when idle, ~10 at a load of 20 on 2 cores, where a fixed 0.1 s failed).
/// A run that ignored the deadline has no end (no --spp), and one that kept
/// the slack's work unbounded would overrun by whole passes, so the bound
/// still fails on what it is there for.
#[test]
fn time_budget_holds_for_every_integrator() {
    let d = tmpdir("time");
    let t = 2.0;
    for integ in [
        "direct",
        "path",
        "volpath",
        "photonmapper",
        "irrcache",
        "sppm",
    ] {
        let out = d.join(format!("{integ}.exr"));
        let rep = d.join(format!("{integ}.json"));
        let (o, stretch) = common::output_and_stretch(
            bin()
                .args(["render", "scenes/cornell-both-maps.xml", "-D", "res=48"])
                .args([
                    "--integrator",
                    integ,
                    "--time",
                    &t.to_string(),
                    "--threads",
                    "2",
                    "-q",
                ])
                .arg("-o")
                .arg(&out)
                .arg("--report")
                .arg(&rep),
        );
        assert!(
            o.status.success(),
            "{integ}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&rep).unwrap()).unwrap();
        let wall = v["wall_seconds"].as_f64().unwrap();
        eprintln!(
            "{integ}: wall {wall:.3} s for a {t} s budget, {} spp, stretch {stretch:.2}",
            v["spp"]
        );
        assert!(
            wall <= t * 1.1 + 0.1 * stretch,
            "{integ}: {wall} s for a {t} s budget (stretch {stretch:.2})"
        );
        // Spent, not abandoned: at least half the budget went into the run.
        assert!(wall >= t * 0.5, "{integ}: only {wall} s of {t}");
    }
}

/// The same in `converge`: each rung's `seconds_actual` (preprocess plus the
/// completed passes) stays within the rung's budget (+10%, + 0.1 s x the
/// stretch the study's run measured, as above).
#[test]
fn converge_rungs_keep_their_budget() {
    let d = tmpdir("converge");
    let reference = d.join("ref.exr");
    let o = bin()
        .args(["render", "scenes/cornell-both-maps.xml", "-D", "res=32"])
        .args(["--integrator", "path", "--spp", "16", "-q", "-o"])
        .arg(&reference)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = d.join("conv");
    let (o, stretch) = common::output_and_stretch(
        bin()
            .args(["converge", "scenes/cornell-both-maps.xml", "-D", "res=32"])
            .args(["--methods", "path,photonmapper,irrcache,sppm"])
            .args([
                "--budget",
                "1.5",
                "--steps",
                "2",
                "--seeds",
                "1",
                "--reference",
            ])
            .arg(&reference)
            .arg("-o")
            .arg(&out),
    );
    eprintln!("converge: stretch {stretch:.2}");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("converge.csv")).unwrap();
    let mut rows = 0;
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let (budget, actual): (f64, f64) = (f[1].parse().unwrap(), f[2].parse().unwrap());
        assert!(
            actual <= budget * 1.1 + 0.1 * stretch,
            "{line} (stretch {stretch:.2})"
        );
        rows += 1;
    }
    assert_eq!(rows, 8, "{csv}");
}

/// The photon mapper's final gather is consistent: with more photons (and
/// k growing as sqrt(N), so that the estimate's noise and blur both
/// shrink), the relMSE against the path-traced reference falls. 32², the
/// 128² reference averaged 4x4; 16 spp of 32 gather rays, the same camera
/// and gather samples at every count (common random numbers), so the
/// difference is the maps'. The camera and gather noise and the
/// reference's filter are a floor the larger maps approach (measured when
/// written: 1k: 4.6e-3, 10k: 2.7e-3, 100k: 2.6e-3), so asserted: the first
/// tenfold step lowers the error by at least 20%, the second lowers it.
#[test]
fn final_gather_error_falls_with_photon_count() {
    let reference = downsampled_reference(4);
    let mut errors = Vec::new();
    for (n, k) in [(1_000i64, 10i64), (10_000, 32), (100_000, 100)] {
        let sc = box_scene(
            32,
            "photonmapper",
            &[
                ("global_photons", Value::Integer(n)),
                ("global_lookup", Value::Integer(k)),
                ("gather_rays", Value::Integer(32)),
            ],
        );
        let r = render(&sc, &RenderSettings::new(SamplerConfig::independent(5), 16));
        errors.push(relmse(&r.film.image(), &reference));
    }
    eprintln!("final-gather relMSE by photon count (1k, 10k, 100k): {errors:?}");
    assert!(
        errors[1] < errors[0] * 0.8 && errors[2] < errors[1],
        "{errors:?}"
    );
}

fn downsampled_reference(f: usize) -> Image {
    let r = read_image(Path::new("tests/reference/cornell-box-path-128.exr")).unwrap();
    let (w, h) = (r.width as usize / f, r.height as usize / f);
    let mut px = vec![[0.0f32; 3]; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut s = [0.0f64; 3];
            for dy in 0..f {
                for dx in 0..f {
                    let p = r.pixels[(y * f + dy) * r.width as usize + x * f + dx];
                    for c in 0..3 {
                        s[c] += p[c] as f64;
                    }
                }
            }
            px[y * w + x] = s.map(|v| (v / (f * f) as f64) as f32);
        }
    }
    Image {
        width: w as u32,
        height: h as u32,
        pixels: px,
    }
}
