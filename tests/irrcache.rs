//! Irradiance caching end to end: interpolation against exact irradiance,
//! the records the fill creates, determinism, the seed's table (slides
//! 43-48) and agreement with the path-traced reference.

mod common;

use std::path::Path;

use caustica::cache::{sample_hemisphere, IrradianceCache, Record};
use caustica::film::{read_image, Image};
use caustica::geometry::{Frame, Ray};
use caustica::integrators::{self, Context, Integrator};
use caustica::scene::light::Lights;
use caustica::scene::{load_scene, load_scene_str, IntegratorSpec, Scene, Value};
use glam::{DVec3, Vec3};

/// Irradiance at `x` (normal +z) under a uniform sky of radiance 1 with a
/// black unit square `[0,1]^2` at height `h` blocking part of it: `pi` minus
/// the square's share by Lambert's polygon formula.
fn sky_minus_square(x: DVec3, h: f64) -> f64 {
    let poly = [
        DVec3::new(0.0, 0.0, h),
        DVec3::new(1.0, 0.0, h),
        DVec3::new(1.0, 1.0, h),
        DVec3::new(0.0, 1.0, h),
    ];
    let mut e = 0.0;
    for i in 0..4 {
        let a = (poly[i] - x).normalize();
        let b = (poly[(i + 1) % 4] - x).normalize();
        e += a.dot(b).clamp(-1.0, 1.0).acos() * DVec3::Z.dot(a.cross(b).normalize());
    }
    std::f64::consts::PI - 0.5 * e.abs()
}

fn rnd(state: &mut u64) -> f32 {
    *state = caustica::sampling::mix64(*state);
    caustica::sampling::u64_to_unit_f32(*state)
}

/// A diffuse plane under a uniform sky, part of it shaded by a square
/// occluder at height 0.5: records made where the cache does not cover yet
/// (the seed's algorithm, slide 42, over a coarse-to-fine grid), then the
/// interpolated irradiance at 400 random points against the exact value.
/// The tolerances: with gradients the mean relative error stays under 1.5%
/// (measured 0.3%) and the largest under 8% (measured 1.6%, at the shadow's
/// edge), room for other jitter seeds; without gradients the error is
/// larger (measured 2x), which is what gradients are for (Ward and Heckbert
/// 1992).
#[test]
fn plane_under_sky_interpolation_matches_exact_irradiance() {
    let h = 0.5f32;
    let incident = |x: Vec3, d: Vec3| -> (Vec3, f32) {
        let t = (h - x.z) / d.z;
        let p = x + d * t;
        if d.z > 0.0 && (0.0..=1.0).contains(&p.x) && (0.0..=1.0).contains(&p.y) {
            (Vec3::ZERO, t)
        } else {
            (Vec3::ONE, f32::INFINITY)
        }
    };
    let make = |x: Vec3, key: u64| -> Record {
        let f = Frame::from_normal(Vec3::Z);
        let s = sample_hemisphere(
            &f,
            18,
            56,
            |i| {
                let mut st = key * 7919 + i as u64;
                (rnd(&mut st), rnd(&mut st))
            },
            |_, d| incident(x, d),
        );
        Record::new(x, Vec3::Z, &s, 0.02, 0.5)
    };
    let mut cache = IrradianceCache::new(Vec3::splat(-1.0), Vec3::new(2.0, 2.0, 1.0), 0.2, true);
    let mut key = 0;
    for step in [0.25f32, 0.125, 0.0625, 0.03125, 0.015625] {
        let n = (3.0 / step) as i32;
        for i in 0..=n {
            for j in 0..=n {
                let x = Vec3::new(
                    -0.5 + i as f32 * step * 0.66,
                    -0.5 + j as f32 * step * 0.66,
                    0.0,
                );
                if !cache.covers(x, Vec3::Z) {
                    key += 1;
                    cache.insert(make(x, key));
                }
            }
        }
    }
    let mut st = 99u64;
    let (mut sum_g, mut sum_n, mut max_g) = (0.0f64, 0.0f64, 0.0f64);
    let pts = 400;
    for _ in 0..pts {
        let x = Vec3::new(rnd(&mut st) * 1.8 - 0.4, rnd(&mut st) * 1.8 - 0.4, 0.0);
        let exact = sky_minus_square(x.as_dvec3(), h as f64);
        let g = cache
            .lookup(x, Vec3::Z, 1.0, true)
            .expect("the fill covers the plane");
        let n = cache.lookup(x, Vec3::Z, 1.0, false).unwrap();
        let eg = (g.irradiance.x as f64 - exact).abs() / exact;
        sum_g += eg;
        max_g = max_g.max(eg);
        sum_n += (n.irradiance.x as f64 - exact).abs() / exact;
    }
    let (mg, mn) = (sum_g / pts as f64, sum_n / pts as f64);
    eprintln!(
        "{} records; mean rel error {mg:.4} with gradients, {mn:.4} without; max {max_g:.4}",
        cache.len()
    );
    assert!(mg < 0.015, "mean relative error with gradients {mg}");
    assert!(
        max_g < 0.08,
        "largest relative error with gradients {max_g}"
    );
    assert!(mg < mn, "gradients should help: {mg} vs {mn}");
}

fn cornell(
    res: u32,
    inner: &str,
    params: &[(&str, Value)],
    inner_params: &[(&str, Value)],
) -> Scene {
    let defines = [("res".to_string(), res.to_string())];
    let mut sc = load_scene(Path::new("scenes/cornell-box.xml"), &defines).unwrap();
    let mut nested = IntegratorSpec {
        kind: inner.into(),
        ..Default::default()
    };
    for (k, v) in inner_params {
        nested.props.values.insert(k.to_string(), v.clone());
    }
    sc.integrator = IntegratorSpec {
        kind: "irrcache".into(),
        nested: Some(Box::new(nested)),
        ..Default::default()
    };
    for (k, v) in params {
        sc.integrator.props.values.insert(k.to_string(), v.clone());
    }
    sc
}

/// Preprocess and render; returns the image, the report, the records.
fn render_ic(sc: &Scene, spp: u32) -> (Image, serde_json::Value, Vec<Record>) {
    render_ic_seed(sc, spp, 2)
}

/// [`render_ic`] with the render's seed given (the fill's stays 1).
fn render_ic_seed(sc: &Scene, spp: u32, seed: u64) -> (Image, serde_json::Value, Vec<Record>) {
    let acc = common::build(sc, caustica::accel::Backend::default_available());
    let lights = Lights::new(sc);
    let ctx = Context {
        scene: sc,
        accel: acc.as_ref(),
        lights: &lights,
    };
    let mut ic = integrators::irrcache::IrrCache::from_spec(&sc.integrator).unwrap();
    let mut log = Vec::new();
    ic.preprocess(&ctx, 1, &mut log).unwrap();
    let records = ic.cache().map_or(vec![], |c| c.records().to_vec());
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let r = caustica::render::render(
        &ctx,
        &ic as &dyn Integrator,
        &caustica::render::RenderOptions {
            spp,
            seed,
            progress: false,
        },
        &cancel,
    );
    (r.film.image(), ic.report(), records)
}

/// The 128-pixel path-traced reference averaged down by `f` in each axis
/// (the box-filtered image at the lower resolution).
fn reference(f: usize) -> Image {
    let r = read_image(Path::new("tests/reference/cornell-box-path-128.exr")).unwrap();
    let (w, h) = (r.width as usize / f, r.height as usize / f);
    let mut px = vec![[0.0f32; 3]; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut s = DVec3::ZERO;
            for dy in 0..f {
                for dx in 0..f {
                    let p = r.pixels[(y * f + dy) * r.width as usize + x * f + dx];
                    s += Vec3::from(p).as_dvec3();
                }
            }
            px[y * w + x] = (s / (f * f) as f64).as_vec3().to_array();
        }
    }
    Image {
        width: w as u32,
        height: h as u32,
        pixels: px,
    }
}

fn relmse(a: &Image, r: &Image) -> f64 {
    caustica::report::metrics(a, r).unwrap().relmse
}

fn pm_params() -> Vec<(&'static str, Value)> {
    vec![("global_photons", Value::Integer(50_000))]
}

/// Fewer records as the accuracy parameter grows (a larger `a` lets each
/// record serve farther), and every record faces the inside of the box it
/// lies in and sits on a surface.
#[test]
fn records_fall_as_accuracy_grows_and_lie_on_their_surfaces() {
    let mut counts = Vec::new();
    for a in [0.1, 0.2, 0.4] {
        let sc = cornell(
            32,
            "photonmapper",
            &[
                ("accuracy", Value::Float(a)),
                ("sample_rays", Value::Integer(128)),
            ],
            &pm_params(),
        );
        let acc = common::build(&sc, caustica::accel::Backend::default_available());
        let (_, report, records) = render_ic(&sc, 1);
        assert_eq!(
            report["cache"]["records"].as_u64().unwrap() as usize,
            records.len()
        );
        let b = sc.bounds();
        let eps = 1e-3 * b.extent().length();
        for r in &records {
            // A step along the record's normal stays inside the scene (the
            // box's interior), and a ray back along -n hits the surface
            // right there.
            let q = r.p + r.n * eps;
            // (A point on the edge of two walls lies on the bounds to
            // within f32 round-off.)
            let slack = Vec3::splat(1e-6 * b.extent().max_element());
            assert!(
                q.cmpge(b.min - slack).all() && q.cmple(b.max + slack).all(),
                "record {r:?} faces out"
            );
            // (Nudged toward the centre, so a record on the edge where two
            // walls meet still finds its own wall.)
            let q = q + (b.center() - q) * 1e-4;
            let hit = acc.intersect(&Ray::new(q, -r.n));
            let t = hit.map_or(f32::INFINITY, |h| h.t);
            assert!(
                (t - eps).abs() < 0.1 * eps,
                "record {r:?}: surface at {t}, not {eps}"
            );
            assert!(r.e.is_finite() && r.e.min_element() >= 0.0);
        }
        counts.push(records.len());
    }
    eprintln!("records at a = 0.1, 0.2, 0.4: {counts:?}");
    assert!(counts[0] > counts[1] && counts[1] > counts[2], "{counts:?}");
}

/// Same seed, same bits, on one thread and on two: the fill's batches are
/// decided against the cache as it stood before each batch.
#[test]
fn same_image_for_any_thread_count() {
    let sc = cornell(
        24,
        "photonmapper",
        &[("sample_rays", Value::Integer(64))],
        &pm_params(),
    );
    let (a, ra, _) = common::with_threads(1, || render_ic(&sc, 2));
    let (b, rb, _) = common::with_threads(2, || render_ic(&sc, 2));
    assert_eq!(ra["cache"]["records"], rb["cache"]["records"]);
    assert!(
        a.pixels == b.pixels,
        "images differ between 1 and 2 threads"
    );
}

/// The seed's table on the Cornell box (slides 43-48), with its ray counts
/// divided by ten to fit CI: (100 rays, w > 10), (100, w > 20), (500, w >
/// 10). Larger w: more records; more rays: lower error against the
/// path-traced reference (measured 2.13e-3 at 100 rays, 2.05e-3 at 500).
/// The images are deterministic, so the comparison does not flicker, but
/// most of either error is the photon map's bias and the 16-spp direct
/// light that both rows share: the 4% gap is the records' noise, and this
/// is a weak check of it (it fails if more rays stop helping at all).
/// `seed_table_full` below runs the seed's own counts; figures in
/// BENCHMARKS.md.
#[test]
fn seed_table_ordering() {
    seed_table(&[(100, 10.0), (100, 20.0), (500, 10.0)]);
}

/// The seed's table with its own counts, 1000 and 5000 rays (about 2
/// minutes on two cores: run with `--ignored`).
#[test]
#[ignore]
fn seed_table_full() {
    seed_table(&[(1000, 10.0), (1000, 20.0), (5000, 10.0)]);
}

fn seed_table(rows_in: &[(i64, f64); 3]) {
    let reference = reference(4);
    let mut rows = Vec::new();
    for &(rays, w) in rows_in {
        let sc = cornell(
            32,
            "photonmapper",
            &[
                ("accuracy", Value::Float(1.0 / w)),
                ("sample_rays", Value::Integer(rays)),
                // At 32x32 one pixel is 1/16 of a wall: a 1-pixel minimum
                // spacing would decide the record count instead of w.
                ("min_pixel_spacing", Value::Float(0.125)),
            ],
            &[("global_photons", Value::Integer(200_000))],
        );
        let t = std::time::Instant::now();
        let (img, report, _) = render_ic(&sc, 16);
        let secs = t.elapsed().as_secs_f64();
        let e = relmse(&img, &reference);
        let n = report["cache"]["records"].as_u64().unwrap();
        eprintln!("{rays} rays, w > {w}: {n} records, {secs:.2} s, relMSE {e:.5}");
        rows.push((n, e));
    }
    assert!(
        rows[1].0 > rows[0].0,
        "w > 20 must make more records than w > 10: {rows:?}"
    );
    assert!(
        rows[2].1 < rows[0].1,
        "more rays must give a lower error: {rows:?}"
    );
}

/// `irrcache(path)` and `irrcache(photonmapper)` against the path-traced
/// reference at 32x32. The bound 0.01 sits above the measured relMSE
/// (0.0021 and 0.0022: interpolation and photon-map bias plus the 16-spp
/// noise of direct light) and far below what a missing or doubled term
/// gives (no indirect light: about 0.1).
#[test]
fn cached_images_match_the_path_traced_reference() {
    let reference = reference(4);
    for (inner, ip) in [("path", vec![]), ("photonmapper", pm_params())] {
        let sc = cornell(32, inner, &[("sample_rays", Value::Integer(500))], &ip);
        let (img, report, _) = render_ic(&sc, 16);
        let e = relmse(&img, &reference);
        eprintln!("irrcache({inner}): relMSE {e:.5}, {}", report["cache"]);
        assert!(e < 0.01, "irrcache({inner}) relMSE {e}");
        assert!(img.pixels.iter().flatten().all(|c| c.is_finite()));
    }
}

#[test]
fn scene_files_nest_the_inner_integrator() {
    let xml = |inner: &str| {
        format!(
            r#"<scene version="3.0.0">
                <integrator type="irrcache">
                    <float name="accuracy" value="0.2"/>
                    <integrator type="{inner}"><integer name="max_depth" value="4"/></integrator>
                </integrator>
                <shape type="sphere"><emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>
            </scene>"#
        )
    };
    let sc = load_scene_str(&xml("path"), Path::new("."), &[]).unwrap();
    assert_eq!(sc.integrator.kind, "irrcache");
    assert_eq!(sc.integrator.nested.as_ref().unwrap().kind, "path");
    assert!(integrators::create(&sc.integrator).is_ok());
    let sc = load_scene_str(&xml("direct"), Path::new("."), &[]).unwrap();
    let err = integrators::create(&sc.integrator).err().unwrap();
    assert!(err.contains("can wrap 'path' or 'photonmapper'"), "{err}");
    let bad = r#"<scene version="3.0.0"><integrator type="irrcache"><bsdf type="diffuse"/></integrator></scene>"#;
    let err = load_scene_str(bad, Path::new("."), &[])
        .unwrap_err()
        .to_string();
    assert!(err.contains("only a nested <integrator>"), "{err}");
}

/// A camera ray that meets glass (IOR 10, so reflection and refraction are
/// both likely) and then a non-Lambertian surface is handed to the inner
/// integrator from where it is, so the Fresnel branch already taken stays
/// taken: the image then has the same mean as `path` alone. Reflection
/// reaches a lit diffuse wall, refraction a dark rough metal; re-tracing
/// from the camera instead would weight the wall by F(2 - F) instead of F,
/// +34% here (measured +34% before the fix). Tolerance 3%: measured -1.2%
/// (-0.9% with another cache seed): the noise of two 64-spp renders of
/// 16 x 16 pixels with a Bernoulli branch per sample, plus the cache's own
/// interpolation bias on the wall seen in the glass.
#[test]
fn glass_then_glossy_keeps_its_branch() {
    let xml = |integrator: &str| {
        format!(
            r#"<scene version="3.0.0">
    {integrator}
    <sensor type="perspective">
        <float name="fov" value="30"/>
        <transform name="to_world"><lookat origin="0,0,0" target="0,0,-1" up="0,1,0"/></transform>
        <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="16"/></film>
        <sampler type="independent"><integer name="sample_count" value="64"/></sampler>
    </sensor>
    <emitter type="point"><point name="position" x="1.5" y="0" z="-1"/><rgb name="intensity" value="5"/></emitter>
    <shape type="rectangle">
        <transform name="to_world"><scale value="5"/><rotate y="1" angle="45"/><translate x="0" y="0" z="-2"/></transform>
        <bsdf type="dielectric"><float name="int_ior" value="10"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="5"/><rotate y="1" angle="-90"/><translate x="3" y="0" z="-2"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.8"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="10"/><translate x="0" y="0" z="-6"/></transform>
        <bsdf type="roughconductor"><float name="alpha" value="0.3"/></bsdf>
    </shape>
</scene>"#
        )
    };
    let render = |integrator: &str| {
        let sc = load_scene_str(&xml(integrator), Path::new("."), &[]).unwrap();
        let backend = caustica::accel::Backend::default_available();
        common::render_run(&sc, backend, 64, 5).img.mean()
    };
    let p = render(r#"<integrator type="path"/>"#);
    let c = render(
        r#"<integrator type="irrcache"><integer name="sample_rays" value="64"/><integrator type="path"/></integrator>"#,
    );
    eprintln!("path mean {p:?}, irrcache(path) mean {c:?}");
    for k in 0..3 {
        assert!(p[k] > 0.0);
        let rel = (c[k] - p[k]).abs() / p[k];
        assert!(
            rel < 0.03,
            "channel {k}: irrcache {} vs path {} ({rel:.3})",
            c[k],
            p[k]
        );
    }
}

/// The terms add up: on the all-diffuse Cornell box `direct + caustics +
/// indirect` equals `all` pixel by pixel (every term is computed whatever
/// the component, so the sample streams agree; 1e-4 relative is f32
/// round-off of a three-term sum).
#[test]
fn components_add_up_to_all() {
    let render = |c: &str| {
        let sc = cornell(
            16,
            "photonmapper",
            &[
                ("sample_rays", Value::Integer(64)),
                ("component", Value::String(c.into())),
            ],
            &pm_params(),
        );
        render_ic(&sc, 2).0
    };
    let all = render("all");
    let parts: Vec<Image> = ["direct", "caustics", "indirect"]
        .iter()
        .map(|c| render(c))
        .collect();
    for (i, a) in all.pixels.iter().enumerate() {
        for (c, &want) in a.iter().enumerate() {
            let s: f32 = parts.iter().map(|p| p.pixels[i][c]).sum();
            assert!(
                (s - want).abs() <= 1e-4 * want.abs().max(1e-3),
                "pixel {i} channel {c}: {s} vs {want}"
            );
        }
    }
    assert!(
        parts[2].pixels.iter().any(|p| p[0] > 0.0),
        "indirect light is missing"
    );
}

/// Several light samples per camera sample (`light_samples`) estimate the
/// same direct light with less noise. 16² Cornell box, the `direct` term:
/// (1) 1 sample at 1024 spp and 4 samples at 256 spp (the same number of
/// shadow rays) agree in the mean over the lit surfaces to 1.5% (pixels
/// whose every channel is under 1 in both, which leaves out the light and
/// its edges, where the pixel position's noise of a radiance of ~17 would
/// swamp the comparison; each mean is over ~200k shadow rays with a
/// relative standard error of about 0.3%, so 1.5% is 5 of them) and the
/// whole images to a relMSE of 2e-3 (their two noises add to a few 1e-4);
/// (measured: means 24.360 and 24.365 over 252 pixels, relMSE 2.7e-4);
/// (2) at 48², 16 spp, over the lit surfaces, against a 9-sample 256-spp
/// image of another seed, 4 stratified samples have under 0.7x the error
/// of 1 (measured 0.58x, 9.4e-4 against 1.6e-3; without a gain the ratio
/// would be about 1; the pixel position's noise, which more light samples
/// do not touch, keeps it from 0.25x).
#[test]
fn light_samples_agree_and_cut_the_direct_noise() {
    let render_at = |res: u32, ls: i64, spp: u32, seed: u64| {
        let sc = cornell(
            res,
            "photonmapper",
            &[
                ("sample_rays", Value::Integer(32)),
                ("component", Value::String("direct".into())),
                ("light_samples", Value::Integer(ls)),
            ],
            &pm_params(),
        );
        render_ic_seed(&sc, spp, seed).0
    };
    let render = |ls: i64, spp: u32, seed: u64| render_at(16, ls, spp, seed);
    let one = render(1, 1024, 3);
    let four = render(4, 256, 4);
    let (mut m1, mut m4, mut n) = (0.0f64, 0.0f64, 0usize);
    for (a, b) in one.pixels.iter().zip(&four.pixels) {
        if a.iter().chain(b).all(|&v| v < 1.0) {
            m1 += a.iter().map(|&v| v as f64).sum::<f64>();
            m4 += b.iter().map(|&v| v as f64).sum::<f64>();
            n += 1;
        }
    }
    let between = relmse(&one, &four);
    // The noise test at 48², where a pixel's own spread (edges, the shadow
    // boundaries) is smaller against the light's, over the lit surfaces.
    let lit = |a: &Image, r: &Image| {
        let (mut s, mut m) = (0.0f64, 0usize);
        for (p, q) in a.pixels.iter().zip(&r.pixels) {
            if q.iter().all(|&v| v < 1.0) {
                for c in 0..3 {
                    let d = (p[c] - q[c]) as f64;
                    s += d * d / (q[c] as f64 * q[c] as f64 + 0.01);
                    m += 1;
                }
            }
        }
        s / m as f64
    };
    let reference = render_at(48, 9, 256, 5);
    let e1 = lit(&render_at(48, 1, 16, 6), &reference);
    let e4 = lit(&render_at(48, 4, 16, 6), &reference);
    eprintln!(
        "lit-surface means over {n} pixels: 1 sample {m1}, 4 samples {m4}; relMSE between them {between:.3e}; \
         48², 16 spp, lit surfaces, against the 9-sample image: 1 sample {e1:.3e}, 4 samples {e4:.3e}"
    );
    assert!(n > 150, "{n} pixels compared");
    assert!((m1 - m4).abs() < 0.015 * m1, "{m1} vs {m4}");
    assert!(between < 2e-3, "{between}");
    assert!(e4 < 0.7 * e1, "{e4} vs {e1}");
}

/// Below `accuracy` 0.1 the pixel bound on record spacing shrinks with `a`,
/// so a finer accuracy still adds records: at 32² a fixed bound of one
/// pixel held the cache at 927, 999, 1023 records for a = 0.1, 0.05, 0.025
/// (the film has 1024 pixels) and the interpolation error at a floor;
/// scaled, a = 0.025 makes 3824 (4.1x). Ward's spacing predicts up to 16x
/// where the bound did not bind; 3x is the threshold, far above 1.1x.
#[test]
fn finer_accuracy_refines_below_the_pixel_spacing() {
    let records = |a: f64| {
        let sc = cornell(
            32,
            "photonmapper",
            &[
                ("accuracy", Value::Float(a)),
                ("sample_rays", Value::Integer(32)),
            ],
            &pm_params(),
        );
        render_ic(&sc, 1).2.len()
    };
    let (coarse, fine) = (records(0.1), records(0.025));
    eprintln!("records at a = 0.1: {coarse}, at 0.025: {fine}");
    assert!(fine >= 3 * coarse, "{fine} vs {coarse}");
}

/// Preprocess `irrcache` around `photonmapper` on the 8-pixel Cornell box
/// with `params`, under a 5 s budget when `budget`; the report after it.
fn preprocess_report(params: &[(&str, Value)], budget: bool) -> serde_json::Value {
    let sc = cornell(8, "photonmapper", params, &pm_params());
    let budget = budget.then_some(std::time::Duration::from_secs(5));
    common::irrcache_preprocessed(&sc, budget).report()
}

/// Under a time budget `light_samples` is 2 unless the scene gives it;
/// without a budget it stays at its default 1.
#[test]
fn budget_chooses_two_light_samples_unless_given() {
    let chosen = |given: Option<i64>, budget: bool| {
        let mut params = vec![("sample_rays", Value::Integer(16))];
        if let Some(n) = given {
            params.push(("light_samples", Value::Integer(n)));
        }
        preprocess_report(&params, budget)["cache"]["light_samples"]
            .as_u64()
            .unwrap()
    };
    assert_eq!(chosen(None, false), 1);
    assert_eq!(chosen(None, true), 2);
    assert_eq!(chosen(Some(3), true), 3);
    assert_eq!(chosen(Some(1), true), 1);
}

/// Under a time budget `caustic_lookups` is 0.5 unless the scene gives it,
/// where the inner photon mapper has a caustic map (the glass + mirror
/// box); without a budget, or without a caustic map (the plain box), it
/// stays 1, so images rendered without `--time` do not change. (With the
/// caustic irradiance precomputed, the budget's default, every sample reads
/// it: `tests/irrcache_caustic.rs`; here it is off.)
#[test]
fn budget_halves_the_caustic_reads_unless_given() {
    let chosen = |file: &str, given: Option<f64>, budget: bool| {
        let mut params = vec![
            ("sample_rays", Value::Integer(16)),
            ("caustic_precomputed_fraction", Value::Float(0.0)),
        ];
        if let Some(q) = given {
            params.push(("caustic_lookups", Value::Float(q)));
        }
        let sc = irrcache_scene(file, 8, &params, true);
        let budget = budget.then_some(std::time::Duration::from_secs(5));
        common::irrcache_preprocessed(&sc, budget).report()["cache"]["caustic_lookups"]
            .as_f64()
            .unwrap()
    };
    let glass = "scenes/cornell-both-maps.xml";
    assert_eq!(chosen(glass, None, false), 1.0);
    assert_eq!(chosen(glass, None, true), 0.5);
    assert_eq!(chosen(glass, Some(0.75), true), 0.75);
    assert_eq!(chosen(glass, Some(1.0), true), 1.0);
    assert_eq!(chosen("scenes/cornell-box.xml", None, true), 1.0);
}

/// Under a time budget `smoothing` is 2 unless the scene gives it (0 keeps
/// it off); without a budget it stays off, so images rendered without
/// `--time` do not change.
#[test]
fn budget_smooths_the_records_unless_given() {
    let chosen = |given: Option<f64>, budget: bool| {
        let mut params = vec![("sample_rays", Value::Integer(16))];
        if let Some(s) = given {
            params.push(("smoothing", Value::Float(s)));
        }
        preprocess_report(&params, budget)["cache"]["smoothing"]
            .as_f64()
            .unwrap()
    };
    assert_eq!(chosen(None, false), 0.0);
    assert_eq!(chosen(None, true), 2.0);
    assert_eq!(chosen(Some(0.0), true), 0.0);
    assert_eq!(chosen(Some(1.0), true), 1.0);
    let sc = cornell(8, "photonmapper", &[("smoothing", Value::Float(2.5))], &[]);
    assert!(integrators::irrcache::IrrCache::from_spec(&sc.integrator).is_err());
}

/// Under a time budget `record_error` is 0.05 unless the scene gives it
/// (0 keeps one round of record rays); without a budget it stays 0, so
/// images rendered without `--time` do not change.
#[test]
fn budget_refines_the_records_unless_given() {
    let chosen = |given: Option<f64>, budget: bool| {
        let mut params = vec![("sample_rays", Value::Integer(16))];
        if let Some(e) = given {
            params.push(("record_error", Value::Float(e)));
        }
        preprocess_report(&params, budget)["cache"]["record_error"]
            .as_f64()
            .unwrap() as f32
    };
    assert_eq!(chosen(None, false), 0.0);
    assert_eq!(chosen(None, true), 0.05);
    assert_eq!(chosen(Some(0.0), true), 0.0);
    assert_eq!(chosen(Some(0.1), true), 0.1);
    let sc = cornell(
        8,
        "photonmapper",
        &[("record_error", Value::Float(1.5))],
        &[],
    );
    assert!(integrators::irrcache::IrrCache::from_spec(&sc.integrator).is_err());
}

/// Under a time budget `min_pixel_spacing` follows the accuracy the budget
/// chose, `(a / 0.1)^1.65` within [1, 4], unless the scene gives it; without
/// a budget it stays at its default 1, so images rendered without `--time`
/// do not change. (The 8-pixel film's 5 s budget keeps the finest accuracy
/// the pilot starts from, so `accuracy` is given here to exercise the rule.)
#[test]
fn budget_sets_the_minimum_pixel_spacing_from_the_accuracy_unless_given() {
    let chosen = |accuracy: f64, given: Option<f64>, budget: bool| {
        let mut params = vec![
            ("sample_rays", Value::Integer(16)),
            ("accuracy", Value::Float(accuracy)),
        ];
        if let Some(m) = given {
            params.push(("min_pixel_spacing", Value::Float(m)));
        }
        let r = preprocess_report(&params, budget);
        (
            r["cache"]["min_pixel_spacing"].as_f64().unwrap(),
            r["cache"]["accuracy"].as_f64().unwrap(),
        )
    };
    for a in [0.1, 0.15, 0.195, 0.25] {
        let (m, a2) = chosen(a, None, true);
        let want = (a2 / 0.1).powf(1.65).clamp(1.0, 4.0);
        assert!((m - want).abs() < 1e-5, "a {a}: {m} against {want}");
        assert_eq!(chosen(a, None, false).0, 1.0);
        assert_eq!(chosen(a, Some(1.5), true).0, 1.5);
    }
}

/// The budget's wider minimum spacing keeps the fill deterministic: the
/// same bits on 1 and 2 threads, and fewer records than at 1 pixel (the
/// spacing is what it changes).
#[test]
fn wider_minimum_spacing_same_image_for_any_thread_count() {
    let records = |m: f64| {
        let sc = cornell(
            24,
            "photonmapper",
            &[
                ("sample_rays", Value::Integer(32)),
                ("accuracy", Value::Float(0.25)),
                ("min_pixel_spacing", Value::Float(m)),
            ],
            &pm_params(),
        );
        let (a, ra, _) = common::with_threads(1, || render_ic(&sc, 2));
        let (b, rb, _) = common::with_threads(2, || render_ic(&sc, 2));
        assert_eq!(ra["cache"]["records"], rb["cache"]["records"]);
        assert!(a.pixels == b.pixels, "min_pixel_spacing {m}: images differ");
        ra["cache"]["records"].as_u64().unwrap()
    };
    let (n1, n4) = (records(1.0), records(3.95));
    assert!(n4 < n1, "{n4} records at 3.95 pixels against {n1} at 1");
}

/// Smoothing at the budget's setting lowers the error of a cache of noisy
/// records and does not blur the room: the Cornell box at 32², records of
/// 24 rays (fewer than any budget chooses, so record noise dominates the
/// cache's error, as it does at the budget's 128² and 250-350 rays), the
/// same camera samples with and without smoothing, so the difference is
/// the cache's alone. Against the path-traced reference the smoothed image
/// must have at most the unsmoothed one's relMSE (measured 1.135e-3
/// unsmoothed, 7.96e-4 smoothed: 0.70x; a smoothing that blurred across the
/// room's edges or lost the gradients would raise it).
#[test]
fn smoothing_lowers_the_error_of_noisy_records() {
    let reference = reference(4);
    let err = |smoothing: f64| {
        let sc = cornell(
            32,
            "photonmapper",
            &[
                ("sample_rays", Value::Integer(24)),
                ("smoothing", Value::Float(smoothing)),
                ("light_samples", Value::Integer(4)),
            ],
            &pm_params(),
        );
        let (img, report, _) = render_ic(&sc, 64);
        (relmse(&img, &reference), report["cache"]["records"].clone())
    };
    let (plain, n0) = err(0.0);
    let (smooth, n1) = err(2.0);
    eprintln!("relMSE unsmoothed {plain:.4e}, smoothed {smooth:.4e} ({n0} / {n1} records)");
    assert_eq!(n0, n1, "smoothing must not change the records' placement");
    assert!(smooth <= plain, "smoothed {smooth} against {plain}");
}

/// Under a budget the inner photon mapper's caustic pass gets 4x the global
/// pass's share of the photon time (`BUDGET_CAUSTIC_SHARE_SCALE`), and the
/// report says so; without a budget (or without a caustic map) nothing is
/// chosen. The pass's time itself is not asserted: its deadline is absolute
/// from the photon pass's start, so a global pass slowed by other builds
/// eats into it (measured 403 ms alone, 112 ms beside the test suite's
/// build); BENCHMARKS.md gives the photon counts it bought.
#[test]
fn budget_gives_the_caustic_pass_four_times_the_share() {
    let defines = vec![("res".to_string(), "32".to_string())];
    let mut sc = load_scene(Path::new("scenes/cornell-both-maps.xml"), &defines).unwrap();
    sc.integrator = IntegratorSpec {
        kind: "irrcache".into(),
        ..IntegratorSpec::default()
    };
    let acc = common::build(&sc, caustica::accel::Backend::default_available());
    let lights = Lights::new(&sc);
    let ctx = Context {
        scene: &sc,
        accel: acc.as_ref(),
        lights: &lights,
    };
    let choices = |budget: bool| {
        let mut ic = integrators::irrcache::IrrCache::from_spec(&sc.integrator).unwrap();
        if budget {
            ic.set_deadline(Some(
                std::time::Instant::now() + std::time::Duration::from_secs(2),
            ));
        }
        ic.preprocess(&ctx, 1, &mut Vec::new()).unwrap();
        let r = ic.report();
        assert_eq!(r["maps"]["caustic"]["built"], true, "{}", r["maps"]);
        r["cache"]["budget_choices"]
            .as_array()
            .unwrap()
            .iter()
            .any(|c| c.as_str().unwrap().contains("caustic pass 4x"))
    };
    assert!(
        choices(true),
        "a budget gives the caustic pass 4x the share"
    );
    assert!(!choices(false), "no budget, no share");
}

/// `file` rendered by `irrcache` around `photonmapper` (50k global
/// photons) with `params` and `batch` set.
fn irrcache_scene(file: &str, res: u32, params: &[(&str, Value)], batch: bool) -> Scene {
    let defines = [("res".to_string(), res.to_string())];
    let mut sc = load_scene(Path::new(file), &defines).unwrap();
    let mut nested = IntegratorSpec {
        kind: "photonmapper".into(),
        ..Default::default()
    };
    for (k, v) in pm_params() {
        nested.props.values.insert(k.to_string(), v);
    }
    sc.integrator = IntegratorSpec {
        kind: "irrcache".into(),
        nested: Some(Box::new(nested)),
        ..Default::default()
    };
    for (k, v) in params.iter().chain(&[("batch", Value::Boolean(batch))]) {
        sc.integrator.props.values.insert(k.to_string(), v.clone());
    }
    sc
}

/// The batched render (`batch`, the default: a tile's camera rays, then
/// the shadow rays of its samples' first diffuse vertices, through the
/// accelerator's batch entry points) is the one-sample-at-a-time render,
/// and the same on 1 and 2 threads bit for bit. Each sample draws the same
/// random numbers in the same order and adds the same values in the same
/// order, so where the batch entry points answer as the one-ray calls do
/// (the Rust BVH, whose batches are its one-ray calls in a loop; Embree's
/// `rtcIntersect1M` on triangles) image and counters are the scalar ones
/// bit for bit. Embree's stream intersects spheres with other rounding than
/// `rtcIntersect1` (measured on the glass + mirror box at 32², 4 spp: 34 of
/// 1024 pixels differ, by at most 2.3e-6), so there the images must agree
/// to relMSE 1e-6 (the wavefront `path` test's bound, four orders below a
/// 4-spp image's own noise, room for a rare glass branch flipped by the
/// rounding) and the ray counters to 0.1%. Scenes: the plain box with 2
/// stratified light samples, the glass + mirror box (delta chains continued
/// one ray at a time, the caustic map at the first diffuse vertex) with 1,
/// and the `records` view (whose red dots take no light sample).
#[test]
fn batched_render_is_the_scalar_render() {
    type Case = (&'static str, Vec<(&'static str, Value)>, bool);
    let cases: [Case; 6] = [
        (
            "scenes/cornell-box.xml",
            vec![("light_samples", Value::Integer(2))],
            false,
        ),
        // 256 light samples: a call's shadow rays go in several batches of
        // at most 2^16 rays (256 samples each).
        (
            "scenes/cornell-box.xml",
            vec![("light_samples", Value::Integer(256))],
            false,
        ),
        ("scenes/cornell-both-maps.xml", vec![], true),
        // The caustic read's roulette: one more number drawn per sample,
        // in the same place of both paths.
        (
            "scenes/cornell-both-maps.xml",
            vec![("caustic_lookups", Value::Float(0.5))],
            true,
        ),
        // The precomputed caustic irradiance read in both paths.
        (
            "scenes/cornell-both-maps.xml",
            vec![("caustic_precomputed_fraction", Value::Float(0.25))],
            true,
        ),
        (
            "scenes/cornell-box.xml",
            vec![("component", Value::String("records".into()))],
            false,
        ),
    ];
    for backend in common::backends() {
        for (file, params, spheres) in &cases {
            let mut params = params.clone();
            params.push(("sample_rays", Value::Integer(64)));
            let run = |threads: usize, batch: bool| {
                let sc = irrcache_scene(file, 32, &params, batch);
                common::with_threads(threads, || common::render_run(&sc, backend, 4, 3))
            };
            let (scalar, batched, batched1) = (run(2, false), run(2, true), run(1, true));
            let what = format!("{file} {params:?} on {backend:?}");
            assert!(
                batched.img.pixels.iter().flatten().any(|&v| v > 0.0),
                "{what}: black image"
            );
            assert!(
                batched.img.pixels == batched1.img.pixels,
                "{what}: the batched image differs between 1 and 2 threads"
            );
            assert_eq!(batched.stats, batched1.stats, "{what}");
            if *spheres && backend != caustica::accel::Backend::Bvh {
                let e = relmse(&batched.img, &scalar.img);
                assert!(e < 1e-6, "{what}: relMSE {e:e} against the scalar image");
                for (a, b) in [
                    (batched.stats.rays, scalar.stats.rays),
                    (batched.stats.shadow_rays, scalar.stats.shadow_rays),
                ] {
                    let d = (a as f64 - b as f64).abs() / b as f64;
                    assert!(d < 1e-3, "{what}: ray counts {a} vs {b}");
                }
            } else {
                assert!(
                    batched.img.pixels == scalar.img.pixels,
                    "{what}: the batched image differs from the scalar one"
                );
                assert_eq!(batched.stats, scalar.stats, "{what}");
            }
        }
    }
}

/// `max_depth` on `irrcache` (scenes written for Mitsuba's `path` pass a
/// shared `$max_depth` to whichever integrator is chosen): the longest
/// delta chain a camera ray follows, -1 unbounded. On the glass-sphere
/// scene every camera chain ends within a few bounces, so -1, 65536 and the
/// default give the same image bit for bit, while 1 (the sphere's first
/// refraction is the chain's last ray) changes it: the cap is applied. 0
/// and -2 are refused, naming the parameter.
#[test]
fn max_depth_bounds_the_camera_chain() {
    let sc = |md: Option<i64>| {
        let mut sc = load_scene(
            Path::new("scenes/glass-sphere-caustic.xml"),
            &[("res".into(), "16".into())],
        )
        .unwrap();
        sc.integrator = IntegratorSpec {
            kind: "irrcache".into(),
            ..Default::default()
        };
        let p = &mut sc.integrator.props.values;
        p.insert("sample_rays".into(), Value::Integer(16));
        p.insert("accuracy".into(), Value::Float(0.5));
        if let Some(md) = md {
            p.insert("max_depth".into(), Value::Integer(md));
        }
        sc
    };
    let img = |md| render_ic(&sc(md), 1).0.pixels;
    let unbounded = img(Some(-1));
    assert_eq!(unbounded, img(Some(1 << 16)));
    assert_eq!(unbounded, img(None));
    assert_ne!(unbounded, img(Some(1)));
    for bad in [0, -2] {
        let e = integrators::irrcache::IrrCache::from_spec(&sc(Some(bad)).integrator)
            .err()
            .unwrap();
        assert!(e.contains("max_depth"), "{e}");
    }
}

/// `caustic_lookups` (Russian roulette on the caustic map's read at the
/// first diffuse vertex, a read weighted by 1/q) keeps the caustic term's
/// expectation: glass + mirror box at 32², `component = caustics`, the same
/// cache and photon maps (fill seed 1), every read (q = 1) against q = 0.5
/// and q = 0.25, 512 spp each, three seeds. The image means (sum over
/// pixels and channels) agree within 5 standard deviations of the
/// roulette's noise, `sigma^2 = sum_p (1/q - 1) x_p^2 / spp` from the q = 1
/// image's pixel sums `x_p` (a lower bound: it leaves out the read's spread
/// within a pixel, and q = 1's own pixel-footprint noise, 4% at 64 spp,
/// so 5 of them; the caustic is a few bright pixels, so sigma is 1-2% of
/// the mean, while a read left unweighted would be 50-75% low; measured
/// -0.97% at 0.5, -0.62% at 0.25). And the roulette is applied: at q =
/// 0.25 the image differs from q = 1's at the same samples (relMSE above
/// 1e-4, measured 8.4e-4; the same samples at q = 1 give 0).
#[test]
fn caustic_roulette_keeps_the_caustic_term() {
    let render = |q: f64, spp: u32, seed: u64| {
        let sc = irrcache_scene(
            "scenes/cornell-both-maps.xml",
            32,
            &[
                ("sample_rays", Value::Integer(16)),
                ("component", Value::String("caustics".into())),
                ("caustic_lookups", Value::Float(q)),
            ],
            true,
        );
        render_ic_seed(&sc, spp, seed).0
    };
    let pixel_sums = |img: &Image| -> Vec<f64> {
        img.pixels
            .iter()
            .map(|p| p.iter().map(|&v| v as f64).sum())
            .collect()
    };
    let spp = 512;
    let every = render(1.0, spp, 3);
    let x = pixel_sums(&every);
    let m1: f64 = x.iter().sum();
    assert!(m1 > 0.0, "no caustic light");
    for (q, seed) in [(0.5, 4), (0.25, 5)] {
        let m: f64 = pixel_sums(&render(q, spp, seed)).iter().sum();
        let sigma = (x.iter().map(|v| (1.0 / q - 1.0) * v * v).sum::<f64>() / spp as f64).sqrt();
        let z = (m - m1) / sigma;
        eprintln!(
            "caustic image sum: q = 1 {m1:.3}, q = {q} {m:.3} ({:+.2}%, sigma {:.2}%, z {z:+.2})",
            (m / m1 - 1.0) * 100.0,
            sigma / m1 * 100.0
        );
        assert!(z.abs() < 5.0, "q = {q}: {m} vs {m1}, sigma {sigma}");
        assert!(sigma < 0.2 * m1, "sigma {sigma} too wide to tell a bias");
    }
    let differs = relmse(&render(0.25, 64, 3), &render(1.0, 64, 3));
    eprintln!("q = 0.25 against q = 1 at the same 64 samples: relMSE {differs:.3e}");
    assert!(differs > 1e-4, "{differs}");
}
