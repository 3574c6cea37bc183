//! Stiff and extreme cases (issue 6): each scene in `scenes/stress/` says
//! what it stresses and what the right answer is. Every case asserts that
//! the output is finite, that nothing escaped the guards at the source
//! (`Stats::nonfinite == 0`: it counts values the film had to drop), the
//! analytic value where there is one, and `guarded` / `truncated` where a
//! guard or the safety depth is expected to act. Tolerances are set from
//! the measured noise (numbers in the comments), at tiny resolutions so
//! that the whole file runs in seconds.

mod common;

use std::path::Path;
use std::process::Command;

use caustica::accel::Backend;
use caustica::film::Image;
use caustica::geometry::{Frame, SurfacePoint};
use caustica::photon::estimate::{radiance_estimate, EstimateParams, Filter};
use caustica::photon::kdtree::{Nearest, PhotonMap};
use caustica::photon::photon::{rgbe_decode, rgbe_encode, Photon};
use caustica::scene::shape::Interaction;
use caustica::scene::{load_scene, Bsdf, Scene};
use glam::{Vec2, Vec3};

fn stress(name: &str) -> String {
    format!("scenes/stress/{name}")
}

fn load(name: &str, defines: &[(&str, &str)]) -> Scene {
    let d: Vec<(String, String)> = defines
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    load_scene(Path::new(&stress(name)), &d).unwrap_or_else(|e| panic!("{e}"))
}

/// What a render gave: the image, the counters and the render log.
use common::Run;

/// Preprocess and render `scene` with its own integrator, as the CLI does.
fn run_with(scene: &Scene, backend: Backend, spp: u32, seed: u64) -> Run {
    common::render_run(scene, backend, spp, seed)
}

fn run(scene: &Scene, seed: u64) -> Run {
    run_with(
        scene,
        Backend::default_available(),
        scene.sampler.sample_count,
        seed,
    )
}

fn assert_finite(name: &str, r: &Run) {
    eprintln!("{name}: {:?}", r.stats);
    let bad = r
        .img
        .pixels
        .iter()
        .filter(|p| !p.iter().all(|c| c.is_finite()))
        .count();
    assert_eq!(bad, 0, "{name}: {bad} non-finite pixels");
    assert_eq!(
        r.stats.nonfinite, 0,
        "{name}: non-finite samples reached the film: {:?}",
        r.stats
    );
}

fn relmse(a: &Image, b: &Image) -> f64 {
    caustica::report::metrics(a, b).unwrap().relmse
}

/// Mean and standard error of the mean of channel 0 over the pixels (each
/// pixel an independent mean of its samples).
fn mean_and_se(img: &Image) -> (f64, f64) {
    let v: Vec<f64> = img.pixels.iter().map(|p| p[0] as f64).collect();
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

/// Albedo 0.999: L = Le / (1 - rho) = 1000, paths of about 1000 bounces.
#[test]
fn furnace_albedo_0_999() {
    let sc = load("furnace-albedo-0999.xml", &[]);
    let r = run(&sc, 11);
    assert_finite("furnace 0.999", &r);
    assert_eq!(
        r.stats.truncated, 0,
        "no path should reach the safety depth"
    );
    let (m, se) = mean_and_se(&r.img);
    eprintln!(
        "furnace 0.999: mean {m:.2} (expect 1000), standard error {se:.2} ({:.2}%), rays {}",
        100.0 * se / m,
        r.stats.rays
    );
    assert!(
        (m - 1000.0).abs() / 1000.0 < 0.02,
        "mean {m}, expected 1000"
    );
    assert!(
        se / m < 0.006,
        "standard error {se} too large for the 2% bar"
    );
}

/// A light of side 1e-4 with 1e6 times the radiance against one of side
/// 0.1: the same power, so the same image.
#[test]
fn tiny_bright_light_matches_a_normal_one() {
    let normal = load("tiny-light.xml", &[]);
    let tiny = load("tiny-light.xml", &[("side", "1e-4"), ("radiance", "1e7")]);
    let a = run(&normal, 1);
    let a2 = run(&normal, 2);
    let b = run(&tiny, 2);
    assert_finite("normal light", &a);
    assert_finite("tiny light", &b);
    // The lit floor: pixels the normal light lights at all.
    let lit: Vec<usize> = (0..a.img.pixels.len())
        .filter(|&i| a.img.pixels[i][0] > 0.0)
        .collect();
    assert!(
        lit.len() > a.img.pixels.len() / 3,
        "too little floor in view"
    );
    let mean =
        |img: &Image| lit.iter().map(|&i| img.pixels[i][0] as f64).sum::<f64>() / lit.len() as f64;
    let (ma, ma2, mb) = (mean(&a.img), mean(&a2.img), mean(&b.img));
    let noise = relmse(&a2.img, &a.img);
    let err = relmse(&b.img, &a.img);
    eprintln!(
        "tiny light: lit-floor mean normal {ma:.5} / {ma2:.5} (seeds 1, 2), tiny {mb:.5}; \
         relMSE tiny-vs-normal {err:.3e}, normal-vs-normal {noise:.3e}"
    );
    // Measured: the three lit-floor means agree to 5 digits (0.00398) and
    // relMSE tiny-vs-normal 1.4e-6 against 1.5e-6 seed to seed; 1% on the
    // mean is the finite-size bound (below 0.3%) plus ample noise room.
    assert!(((mb - ma) / ma).abs() < 0.01, "lit-floor mean {mb} vs {ma}");
    assert!(err < 2.0 * noise + 1e-4, "relMSE {err} vs noise {noise}");
}

/// The Cornell box at 1e-4 and 1e5 scene units against scale 1.
#[test]
fn cornell_box_at_extreme_scales() {
    let base = load("cornell-box-scaled.xml", &[]);
    let r1 = run(&base, 1);
    let r1b = run(&base, 2);
    assert_finite("cornell scale 1", &r1);
    let noise = relmse(&r1b.img, &r1.img);
    for s in ["1e-4", "1e5"] {
        let sc = load("cornell-box-scaled.xml", &[("scale", s)]);
        let r = run(&sc, 2);
        assert_finite(s, &r);
        let e = relmse(&r.img, &r1.img);
        // The same seed at scale 1: the same paths but where rounding
        // changes one, so far below the seed-to-seed noise.
        let same = relmse(&r.img, &r1b.img);
        let (m, m1) = (r.img.mean()[0], r1b.img.mean()[0]);
        eprintln!(
            "cornell scale {s}: relMSE vs scale 1 {e:.4e} (1-vs-1 noise {noise:.4e}), same seed {same:.4e}; mean {m:.5} vs {m1:.5}"
        );
        assert!(e < 1.5 * noise, "scale {s}: relMSE {e} vs noise {noise}");
        assert!(
            same < 0.1 * noise,
            "scale {s}: same-seed relMSE {same} vs noise {noise}"
        );
        assert!(((m - m1) / m1).abs() < 0.01, "scale {s}: mean {m} vs {m1}");
    }
}

/// Rays at 89.9 degrees to a plane, 1000 units out: every pixel is 0.5.
#[test]
fn grazing_rays_see_the_exact_value() {
    let sc = load("grazing.xml", &[]);
    for backend in common::backends() {
        let r = run_with(&sc, backend, sc.sampler.sample_count, 3);
        assert_finite("grazing", &r);
        let (lo, hi) = r
            .img
            .pixels
            .iter()
            .fold((f32::MAX, f32::MIN), |(lo, hi), p| {
                (lo.min(p[0]), hi.max(p[0]))
            });
        eprintln!("grazing {backend:?}: pixels in [{lo}, {hi}] (expect 0.5)");
        // Deterministic but for f32 rounding of cos = 1 and E / pi.
        assert!(
            (lo - 0.5).abs() < 1e-4 && (hi - 0.5).abs() < 1e-4,
            "{backend:?}: pixels in [{lo}, {hi}], expected 0.5 everywhere"
        );
    }
}

/// Glass of IOR 1 is invisible; IOR 10 is finite.
#[test]
fn glass_ior_1_is_invisible_and_ior_10_is_finite() {
    let glass = load("glass-ior.xml", &[]);
    let mut bare = glass.clone();
    let last = bare.shapes.pop().unwrap();
    assert_eq!(last.name, "glass");
    let a = run(&bare, 1);
    let a2 = run(&bare, 2);
    let g = run(&glass, 2);
    assert_finite("no glass", &a);
    assert_finite("ior 1", &g);
    let g3 = run(&glass, 3);
    // relMSE(a, b) ~ var_a + var_b: the bound is the mean of the two
    // seed-to-seed levels (each 2 var), with room for their own noise.
    let noise = relmse(&a2.img, &a.img);
    let noise_g = relmse(&g3.img, &g.img);
    let e = relmse(&g.img, &a.img);
    let (mg, ma) = (g.img.mean()[0], a.img.mean()[0]);
    eprintln!(
        "glass ior 1: relMSE vs no glass {e:.4e} (noise without {noise:.4e}, with {noise_g:.4e}); mean {mg:.5} vs {ma:.5}"
    );
    assert!(
        e < 0.75 * (noise + noise_g),
        "relMSE {e} vs noise {noise} / {noise_g}"
    );
    assert!(((mg - ma) / ma).abs() < 0.03, "mean {mg} vs {ma}");
    let g10 = run(&load("glass-ior.xml", &[("ior", "10")]), 2);
    assert_finite("ior 10", &g10);
    eprintln!("glass ior 10: mean {:.5}", g10.img.mean()[0]);
    assert!(g10.img.mean()[0] > 0.0);
}

/// Camera rays trapped by total internal reflection in a glass sphere.
#[test]
fn tir_trap_is_ended_by_roulette_or_counted_at_the_safety_depth() {
    let sc = load("tir-trap.xml", &[]);
    let r = run(&sc, 5);
    assert_finite("tir trap, rr", &r);
    let npix = r.img.pixels.len() as u64;
    let dark = r.img.pixels.iter().filter(|p| p[0] == 0.0).count();
    eprintln!(
        "tir trap (rr_depth 5): {} rays for {npix} camera rays, {dark} black pixels, truncated {}",
        r.stats.rays, r.stats.truncated
    );
    assert_eq!(r.stats.truncated, 0);
    // Trapped paths run ~4096 bounces under roulette.
    assert!(
        r.stats.rays > 100 * npix,
        "no path was trapped: {:?}",
        r.stats
    );
    assert!(dark > 0, "trapped paths carry no light");
    let sc = load("tir-trap.xml", &[("rr", "1000000")]);
    let r = run(&sc, 5);
    assert_finite("tir trap, no rr", &r);
    eprintln!(
        "tir trap (no roulette): {} rays, truncated {}",
        r.stats.rays, r.stats.truncated
    );
    assert!(
        r.stats.truncated > 0,
        "trapped paths must hit the safety depth"
    );
    assert!(r.stats.truncated <= npix);
}

/// Rough metal at alpha 1e-4 and 1.
#[test]
fn roughconductor_extremes() {
    let smooth = run(&load("roughconductor.xml", &[("material", "smooth")]), 1);
    let smooth2 = run(&load("roughconductor.xml", &[("material", "smooth")]), 2);
    let sharp = run(&load("roughconductor.xml", &[]), 2);
    let rough = run(&load("roughconductor.xml", &[("alpha", "1")]), 2);
    for (n, r) in [
        ("smooth", &smooth),
        ("alpha 1e-4", &sharp),
        ("alpha 1", &rough),
    ] {
        assert_finite(n, r);
    }
    let noise = relmse(&smooth2.img, &smooth.img);
    let e = relmse(&sharp.img, &smooth.img);
    let same = relmse(&sharp.img, &smooth2.img);
    eprintln!(
        "roughconductor: alpha 1e-4 vs smooth relMSE {e:.4e} (noise {noise:.4e}, same seed {same:.4e}); means smooth {:.4} 1e-4 {:.4} alpha 1 {:.4}",
        smooth.img.mean()[0],
        sharp.img.mean()[0],
        rough.img.mean()[0]
    );
    assert!(e < 1.5 * noise, "relMSE {e} vs noise {noise}");
    assert!(
        same < 0.5 * noise,
        "same-seed relMSE {same} vs noise {noise}"
    );
    assert!(rough.img.mean()[0] > 0.0);
}

fn interaction(p: Vec3, n: Vec3) -> Interaction {
    Interaction {
        point: SurfacePoint {
            p,
            p_error: Vec3::ZERO,
            n,
        },
        shading: Frame::from_normal(n),
        uv: Vec2::ZERO,
        dp_du: Frame::from_normal(n).s,
        dp_dv: Frame::from_normal(n).t,
        wo: n,
        shape: 0,
        prim: 0,
        bary: Vec2::ZERO,
    }
}

/// 1000 photons at one point: the kd-tree builds, queries find them, and
/// the radiance estimate is finite everywhere (0 at the point itself, where
/// the radius is 0: the estimate's guard).
#[test]
fn photons_all_at_one_point() {
    let p = Vec3::new(0.3, -0.2, 0.0);
    let photons = vec![Photon::new(p, Vec3::splat(1e-3), -Vec3::Z); 1000];
    let map = PhotonMap::build(photons);
    assert_eq!(map.len(), 1000);
    let mut buf = Nearest::new(50);
    map.k_nearest(p, 50, 1.0, &mut buf);
    assert_eq!(buf.len(), 50);
    assert_eq!(buf.max_dist2(), 0.0);
    let b = Bsdf::diffuse(Vec3::splat(0.5));
    let params = EstimateParams {
        k: 50,
        max_dist2: 0.01,
        filter: Filter::Box,
        disc: 0.5,
    };
    for (q, expect_zero) in [
        (p, true),
        (p + Vec3::new(1e-6, 0.0, 0.0), false),
        (p + Vec3::new(0.05, 0.0, 0.0), false),
        (p + Vec3::new(5.0, 0.0, 0.0), true),
    ] {
        for f in [Filter::Box, Filter::Cone(1.1), Filter::Gaussian] {
            let l = radiance_estimate(
                &map,
                &interaction(q, Vec3::Z),
                &b,
                &EstimateParams {
                    filter: f,
                    ..params
                },
                &mut buf,
            );
            assert!(l.is_finite(), "{q} {f:?}: {l}");
            assert_eq!(l == Vec3::ZERO, expect_zero, "{q} {f:?}: {l}");
        }
    }
}

/// RGBE at f32's limits: 1e30 and 1e-30 round-trip within 1/256; beyond the
/// range it clamps (above 2^127) or flushes to 0 (below 2^-128), and
/// non-powers become safe.
#[test]
fn photon_power_rgbe_at_f32_limits() {
    for v in [1e30f32, 1e-30, 1e38, 1e-37] {
        let c = Vec3::new(v, 0.5 * v, 0.25 * v);
        let d = rgbe_decode(rgbe_encode(c));
        assert!(d.is_finite());
        for i in 0..3 {
            assert!(
                (d[i] - c[i]).abs() <= c.x / 256.0 * 1.0001,
                "{v}: {d} vs {c}"
            );
        }
    }
    let d = rgbe_decode(rgbe_encode(Vec3::new(f32::MAX, f32::INFINITY, 1.0)));
    assert!(d.is_finite() && d.x > 1.6e38 && d.y > 1.6e38, "{d}");
    assert_eq!(rgbe_decode(rgbe_encode(Vec3::splat(1e-39))), Vec3::ZERO);
    let d = rgbe_decode(rgbe_encode(Vec3::new(f32::NAN, -1.0, 2.0)));
    assert!(d.is_finite() && d.x <= 2.0 / 256.0 && d.y <= 2.0 / 256.0 && (d.z - 2.0).abs() < 0.01);
}

/// The photon mapper is linear in the emitted radiance: the Cornell box lit
/// at 1e30 and 1e-30 times its radiance renders the same image times 1e30 and
/// 1e-30, up to RGBE quantisation (the same seed traces the same photons).
#[test]
fn photon_powers_near_f32_limits_scale_linearly() {
    let pm = |le: &str| {
        let mut sc = load(
            "cornell-box-scaled.xml",
            &[("integrator", "photonmapper"), ("res", "12"), ("le", le)],
        );
        for (k, v) in [("global_photons", 5000), ("gather_rays", 8)] {
            sc.integrator
                .props
                .values
                .insert(k.into(), caustica::scene::Value::Integer(v));
        }
        run_with(&sc, Backend::default_available(), 1, 4)
    };
    let base = pm("17, 12, 4");
    assert_finite("pm le", &base);
    for (le, s) in [
        ("1.7e31, 1.2e31, 4e30", 1e30f64),
        ("1.7e-29, 1.2e-29, 4e-30", 1e-30),
    ] {
        let r = pm(le);
        assert_finite(le, &r);
        let mut worst = 0.0f64;
        let mut sum = 0.0f64;
        let mut n = 0;
        for (p, q) in r.img.pixels.iter().zip(&base.img.pixels) {
            for c in 0..3 {
                let (a, b) = (p[c] as f64 / s, q[c] as f64);
                if b > 1e-3 {
                    let e = ((a - b) / b).abs();
                    worst = worst.max(e);
                    sum += e;
                    n += 1;
                }
            }
        }
        eprintln!(
            "photon power x{s:e}: mean relative difference {:.3e}, worst {worst:.3e}",
            sum / n as f64
        );
        assert!(
            sum / (n as f64) < 5e-3 && worst < 0.05,
            "x{s:e}: mean {} worst {worst}",
            sum / n as f64
        );
    }
}

/// An emitter facing away from everything: no photon is stored, the render
/// is finite (and black), and the log says 0 photons.
#[test]
fn photon_map_with_no_photons() {
    let sc = load("photons-away.xml", &[]);
    let r = run(&sc, 1);
    assert_finite("no photons", &r);
    eprintln!("no photons: {:?}", r.log);
    assert_eq!(r.report["maps"]["global"]["photons"], 0, "{}", r.report);
    assert!(
        r.log
            .iter()
            .any(|l| l.contains("global photon map: 0 photons")),
        "{:?}",
        r.log
    );
    assert_eq!(r.img.mean(), [0.0; 3]);
}

/// An irradiance cache in a 5 degree wedge: R -> 0 at the crease.
#[test]
fn irrcache_in_a_sharp_corner() {
    let sc = load("irrcache-wedge.xml", &[]);
    let r = run(&sc, 1);
    assert_finite("wedge", &r);
    let records = r.report["cache"]["records"].as_u64().unwrap();
    let npix = r.img.pixels.len() as u64;
    eprintln!(
        "irrcache wedge: {records} records for {npix} pixels; log {:?}",
        r.log
    );
    assert!(records > 0);
    // The fill looks at 5 film positions per pixel; with the 1-pixel
    // minimum spacing the count stays below one record per pixel (measured
    // 643 of 1024), while with that clamp off (min_pixel_spacing 1e-6, only
    // the world-unit floor left) it exceeds it (measured 1130).
    assert!(records < npix, "{records} records for {npix} pixels");
}

/// Degenerate cameras and a zero-area emitter: an error with the file and
/// line, a non-zero exit, no panic.
#[test]
fn degenerate_inputs_fail_cleanly_through_the_cli() {
    for (file, line, words) in [
        ("bad-zero-fov.xml", 13, &["fov", "between 0 and 180"][..]),
        ("bad-up-parallel.xml", 12, &["<lookat>", "parallel"][..]),
        ("bad-zero-area-emitter.xml", 17, &["light", "singular"][..]),
    ] {
        let path = stress(file);
        let o = Command::new(env!("CARGO_BIN_EXE_caustica"))
            .args(["render", &path, "-o"])
            .arg(std::env::temp_dir().join(format!("caustica-stress-{}.exr", std::process::id())))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{file} should fail");
        assert!(!err.contains("panicked"), "{file} panicked: {err}");
        assert!(
            err.contains(&format!("{file}:{line}")),
            "{file}: no file:line in {err}"
        );
        for w in words {
            assert!(err.contains(w), "{file}: expected {w:?} in {err}");
        }
    }
}

/// The counters reach the render log: the CLI's summary line.
#[test]
fn counters_are_in_the_cli_render_log() {
    let out = std::env::temp_dir().join(format!("caustica-stress-log-{}.exr", std::process::id()));
    let o = Command::new(env!("CARGO_BIN_EXE_caustica"))
        .args([
            "render",
            &stress("tir-trap.xml"),
            "-D",
            "rr=1000000",
            "-D",
            "res=4",
            "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("light samples guarded"), "{err}");
    assert!(err.contains(" 0 non-finite samples dropped"), "{err}");
    let truncated = err
        .split(" paths truncated")
        .next()
        .and_then(|s| s.rsplit(' ').next())
        .and_then(|n| n.parse::<u64>().ok());
    assert!(truncated.is_some_and(|n| n > 0), "{err}");
    std::fs::remove_file(&out).ok();
}

/// A camera looking at an emitter of radiance 1 through a slab of
/// thickness 1 holding `medium` (id "m"), rendered by volpath with at most
/// `max_depth` segments.
fn media_slab(medium: &str, max_depth: i32) -> Scene {
    let xml = format!(
        r#"<scene version="3.0.0">
        <integrator type="volpath"><integer name="max_depth" value="{max_depth}"/></integrator>
        <sensor type="orthographic">
            <transform name="to_world"><scale value="0.5"/><lookat origin="0,0,3" target="0,0,0" up="0,1,0"/></transform>
            <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/><rfilter type="box"/></film>
        </sensor>
        {medium}
        <shape type="cube"><transform name="to_world"><scale x="4" y="4" z="0.5"/></transform>
            <bsdf type="null"/><ref name="interior" id="m"/></shape>
        <shape type="rectangle"><transform name="to_world"><scale value="5"/><translate z="-2"/></transform>
            <emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>
        </scene>"#
    );
    caustica::scene::load_scene_str(&xml, Path::new("."), &[]).unwrap()
}

#[test]
fn stiff_media() {
    let homog = |sigma: &str, albedo: &str, phase: &str| {
        format!(
            r#"<medium type="homogeneous" id="m"><float name="sigma_t" value="{sigma}"/><float name="albedo" value="{albedo}"/>{phase}</medium>"#
        )
    };
    // (medium, max_depth, expected image mean, tolerance); None: finite only.
    type Case = (String, i32, Option<(f64, f64)>);
    let cases: Vec<Case> = vec![
        // Optically very thick: 10^4 mean free paths, nothing gets through
        // within 64 segments.
        (homog("1e4", "0.5", ""), 64, Some((0.0, 1e-3))),
        // Very thin: T = exp(-1e-4); of 4096 paths about 0.4 collide, each
        // moving the mean by at most 1/4096.
        (homog("1e-4", "0.5", ""), -1, Some((1.0, 2e-3))),
        // Albedo 1, thick enough for many scatterings: finite, at most 1
        // (the slab only redistributes the emitter's light).
        (homog("5", "1", ""), -1, None),
        // Strongly forward scattering, lossless: the slab is nearly
        // transparent (every deflection is under a few degrees and the
        // emitter fills the view): within 3% of 1.
        (
            homog(
                "1",
                "1",
                r#"<phase type="hg"><float name="g" value="0.999"/></phase>"#,
            ),
            -1,
            Some((1.0, 0.03)),
        ),
        (
            homog(
                "1",
                "1",
                r#"<phase type="hg"><float name="g" value="-0.999"/></phase>"#,
            ),
            -1,
            None,
        ),
    ];
    for (m, depth, expect) in cases {
        let scene = media_slab(&m, depth);
        let r = run_with(&scene, Backend::default_available(), 64, 1);
        assert_finite(&m, &r);
        let (mean, _) = mean_and_se(&r.img);
        assert!(mean <= 1.0 + 0.02, "{m}: {mean}");
        if let Some((want, tol)) = expect {
            assert!((mean - want).abs() <= tol, "{m}: {mean} vs {want}");
        }
    }
    // A grid that is zero everywhere, and one that is zero in its lower
    // half and 2 in the upper one: the zero region passes everything (the
    // majorant 0 skips tracking altogether; in the half-empty grid, delta
    // tracking must step through zeros without stopping).
    let dir = std::env::temp_dir().join(format!("caustica-stiff-media-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (name, data, want) in [
        ("zero.vol", vec![0.0f32; 8], 1.0f64),
        (
            "half.vol",
            vec![0.0, 0.0, 0.0, 0.0, 2.0, 2.0, 2.0, 2.0],
            (-1.0f64).exp(),
        ),
    ] {
        let p = dir.join(name);
        std::fs::write(
            &p,
            caustica::media::grid::vol_bytes([2, 2, 2], 1, (Vec3::ZERO, Vec3::ONE), &data),
        )
        .unwrap();
        // Albedo 0: the image is the transmittance. The half grid's
        // trilinear lookup ramps from 0 to 2 between the texel centres at
        // z = 0.25 and 0.75, so its optical depth is 1 exactly.
        let m = format!(
            r#"<medium type="heterogeneous" id="m"><float name="albedo" value="0"/>
            <volume type="gridvolume" name="sigma_t"><string name="filename" value="{}"/>
            <transform name="to_world"><scale x="8" y="8" z="1"/><translate x="-4" y="-4" z="-0.5"/></transform></volume></medium>"#,
            p.display()
        );
        let r = run_with(&media_slab(&m, -1), Backend::default_available(), 64, 2);
        assert_finite(name, &r);
        let (mean, _) = mean_and_se(&r.img);
        // 4096 paths: Bernoulli noise under 0.03 at 4 sigma.
        assert!((mean - want).abs() < 0.03, "{name}: {mean} vs {want}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
