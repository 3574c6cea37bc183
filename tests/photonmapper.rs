//! Photon mapping end to end: which maps a scene gets (and why), and
//! consistency — the error against a converged reference falls as photons
//! grow.

mod common;

use std::path::Path;

use caustica::film::read_image;
use caustica::integrators::{self, Context, Integrator};
use caustica::scene::light::Lights;
use caustica::scene::{load_scene, load_scene_str, Scene, Value};

fn preprocess(scene: &Scene) -> serde_json::Value {
    let acc = common::build(scene, caustica::accel::Backend::default_available());
    let lights = Lights::new(scene);
    let ctx = Context {
        scene,
        accel: acc.as_ref(),
        lights: &lights,
    };
    let mut spec = scene.integrator.clone();
    spec.kind = "photonmapper".into();
    let mut integ = integrators::create(&spec).unwrap();
    let mut log = Vec::new();
    integ.preprocess(&ctx, 1, &mut log).unwrap();
    // Three lines, and one more when precomputed irradiance was built.
    let pre = log.iter().any(|l| l.starts_with("precomputed irradiance"));
    assert_eq!(log.len(), 3 + pre as usize, "{log:?}");
    integ.report()
}

#[test]
fn cornell_box_gets_no_caustic_map_and_says_why() {
    let sc = load_scene(Path::new("scenes/cornell-box.xml"), &[]).unwrap();
    let r = preprocess(&sc);
    let m = &r["maps"];
    assert_eq!(m["global"]["built"], true);
    assert!(m["global"]["photons"].as_u64().unwrap() >= 200_000);
    assert!(m["global"]["bytes"].as_u64().unwrap() >= 20 * 200_000);
    assert_eq!(m["caustic"]["built"], false);
    assert_eq!(m["caustic"]["photons"], 0);
    assert!(
        m["caustic"]["reason"]
            .as_str()
            .unwrap()
            .contains("specular"),
        "{m}"
    );
}

#[test]
fn glass_sphere_scene_gets_both_maps() {
    let sc = load_scene(Path::new("scenes/glass-sphere-caustic.xml"), &[]).unwrap();
    let r = preprocess(&sc);
    assert_eq!(r["maps"]["global"]["built"], true);
    assert_eq!(r["maps"]["caustic"]["built"], true);
    assert!(r["maps"]["caustic"]["photons"].as_u64().unwrap() >= 50_000);
}

#[test]
fn scenes_without_emitters_or_receivers_skip_the_photon_pass() {
    let dark = r#"<scene version="3.0.0"><shape type="cube"/><shape type="rectangle"/></scene>"#;
    let sc = load_scene_str(dark, Path::new("."), &[]).unwrap();
    let r = preprocess(&sc);
    for m in ["global", "caustic"] {
        assert_eq!(r["maps"][m]["built"], false);
        assert!(r["maps"][m]["reason"]
            .as_str()
            .unwrap()
            .contains("no emitters"));
    }
    // One plane under a point light: convex, it can receive no indirect light.
    let plane = r#"<scene version="3.0.0"><shape type="rectangle"/>
        <emitter type="point"><point name="position" x="0" y="0" z="1"/></emitter></scene>"#;
    let sc = load_scene_str(plane, Path::new("."), &[]).unwrap();
    let r = preprocess(&sc);
    assert_eq!(r["maps"]["global"]["built"], false);
    assert!(r["maps"]["global"]["reason"]
        .as_str()
        .unwrap()
        .contains("convex"));
    assert_eq!(r["maps"]["caustic"]["built"], false);
}

/// relMSE as `caustica compare` reports it.
fn relmse(a: &caustica::film::Image, r: &caustica::film::Image) -> f64 {
    caustica::report::metrics(a, r).unwrap().relmse
}

/// The seed's "fast estimate" (slide 71): the global map read at the first
/// hit, so its error is all density-estimation error. Growing the map 10x
/// at a time with k growing as sqrt(N) (so that both the noise, ~1/sqrt(k),
/// and the blur, ~r, shrink) must lower the relMSE against the Mitsuba
/// reference each time. Measured when written: 10k/k=20: 0.0208,
/// 100k/k=63: 0.0089, 1M/k=200: 0.0045 (see BENCHMARKS.md).
#[test]
fn fast_estimate_is_consistent_on_the_cornell_box() {
    let reference = read_image(Path::new("tests/reference/cornell-box-path-128.exr")).unwrap();
    let defines = [("res".to_string(), "128".to_string())];
    let mut errors = Vec::new();
    for (n, k) in [(10_000i64, 20i64), (100_000, 63), (1_000_000, 200)] {
        let mut sc = load_scene(Path::new("scenes/cornell-box.xml"), &defines).unwrap();
        sc.integrator.kind = "photonmapper".into();
        let p = &mut sc.integrator.props.values;
        p.insert("global_photons".into(), Value::Integer(n));
        p.insert("global_lookup".into(), Value::Integer(k));
        p.insert("fast_estimate".into(), Value::Boolean(true));
        p.insert("max_radius".into(), Value::Float(0.5));
        let img = render_pm(&sc, 4);
        errors.push(relmse(&img, &reference));
    }
    eprintln!("fast-estimate relMSE by photon count: {errors:?}");
    assert!(
        errors[1] < errors[0] * 0.8 && errors[2] < errors[1] * 0.8,
        "{errors:?}"
    );
}

fn render_pm(sc: &Scene, spp: u32) -> caustica::film::Image {
    render_pm_report(sc, spp).0
}

/// [`render_pm`] with the integrator's report after rendering.
fn render_pm_report(sc: &Scene, spp: u32) -> (caustica::film::Image, serde_json::Value) {
    let acc = common::build(sc, caustica::accel::Backend::default_available());
    let lights = Lights::new(sc);
    let ctx = Context {
        scene: sc,
        accel: acc.as_ref(),
        lights: &lights,
    };
    let mut integ = integrators::create(&sc.integrator).unwrap();
    let mut log = Vec::new();
    integ.preprocess(&ctx, 1, &mut log).unwrap();
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let r = caustica::render::render(
        &ctx,
        integ.as_ref() as &dyn Integrator,
        &caustica::render::RenderOptions {
            spp,
            seed: 2,
            progress: false,
        },
        &cancel,
    );
    (r.film.image(), integ.report())
}

/// The report counts the final gather's rays and the share the corner
/// guard continued, checked against the exact share in the furnace: from a
/// point on the inside of a sphere of radius R, a cosine-distributed ray
/// travels 2R cos(theta) to its hit, and P(2R cos(theta) < d) = (d / 2R)^2
/// (the pdf of cos(theta) is 2 cos(theta)). With the global radius set to
/// 0.1 (R = 1) and corner_guard 10, d = 1 and the share is 1/4. 32^2 pixels
/// x 1 spp x 16 gather rays = 16384 rays, each on the diffuse sphere (no
/// sample fails, none is delta), so the count is exact; the share's
/// standard error is sqrt(0.25 x 0.75 / 16384) = 0.0034, the tolerance
/// 0.015 is 4.4 of them. The guard's own continuation rays are not gathers
/// (were they counted, the share would be 0.25 / 1.25 = 0.2); corner_guard
/// 0 guards nothing, and a guard past the sphere's diameter guards all.
#[test]
fn report_counts_guarded_gathers() {
    for (guard, want) in [(0.0, 0.0), (10.0, 0.25), (1000.0, 1.0)] {
        let mut sc = load_scene(Path::new("scenes/furnace.xml"), &[]).unwrap();
        sc.integrator.kind = "photonmapper".into();
        let p = &mut sc.integrator.props.values;
        p.clear();
        p.insert("global_photons".into(), Value::Integer(10_000));
        p.insert("gather_rays".into(), Value::Integer(16));
        p.insert("global_radius".into(), Value::Float(0.1));
        p.insert("corner_guard".into(), Value::Float(guard));
        let (_, rep) = render_pm_report(&sc, 1);
        let gathers = rep["gathers"].as_u64().unwrap();
        let guarded = rep["corner_guarded_hits"].as_u64().unwrap();
        let share = rep["corner_guarded_share"].as_f64().unwrap();
        assert_eq!(gathers, 32 * 32 * 16, "{rep}");
        assert_eq!(share, guarded as f64 / gathers as f64);
        assert!(
            (share - want).abs() <= 0.015,
            "corner_guard {guard}: share {share}, expected {want}"
        );
    }
}

/// The corner guard on a scene with media: the furnace of
/// [`report_counts_guarded_gathers`] with a null sphere (radius 0.3,
/// centre (0, 0, 0.5)) holding a nearly transparent absorbing medium
/// (sigma_t 1e-4, albedo 0), so the integrator takes its media path
/// (`photonmapper/volume.rs`) while the gather rays still reach the wall as
/// in the furnace (a free-flight collision is a ~1e-4 event per ray) and
/// travel in straight lines (the null sphere does not bend them). The
/// share guarded is the same 1/4 for corner_guard 10 (same tolerance,
/// 0.015 = 4.4 standard errors), 0 for 0 and 1 for 1000; before the media
/// path applied the guard it was 0 for all three. The furnace's radiance,
/// 5 (the medium absorbs at most 2e-4 of it per bounce), must hold with the
/// guard on as off: the image mean within 3% of 5 (at 1 spp x 16 gather
/// rays of an 82k-photon map, k = 50, the mean over 1024 pixels; measured
/// when written: see the eprintln). 82k is the map the tolerance was set
/// against: the test asked for 10k when a pass emitted whole batches of
/// 16384 photons, and the first batch stored 82,391 in this furnace.
#[test]
fn corner_guard_applies_on_the_media_path() {
    for (guard, want) in [(0.0, 0.0), (10.0, 0.25), (1000.0, 1.0)] {
        let xml = format!(
            r#"<scene version="3.0.0">
    <integrator type="photonmapper">
        <integer name="global_photons" value="82000"/>
        <integer name="gather_rays" value="16"/>
        <float name="global_radius" value="0.1"/>
        <float name="corner_guard" value="{guard}"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="90"/>
        <transform name="to_world"><lookat origin="0, 0, 0" target="0, 0, 1" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/>
            <rfilter type="box"/></film>
    </sensor>
    <medium type="homogeneous" id="haze">
        <float name="albedo" value="0"/>
        <float name="sigma_t" value="0.0001"/>
    </medium>
    <shape type="sphere">
        <boolean name="flip_normals" value="true"/>
        <bsdf type="diffuse"><float name="reflectance" value="0.8"/></bsdf>
        <emitter type="area"><rgb name="radiance" value="1, 1, 1"/></emitter>
    </shape>
    <shape type="sphere">
        <point name="center" x="0" y="0" z="0.5"/>
        <float name="radius" value="0.3"/>
        <bsdf type="null"/>
        <ref name="interior" id="haze"/>
    </shape>
</scene>"#
        );
        let sc = load_scene_str(&xml, Path::new("."), &[]).unwrap();
        assert!(!sc.media.is_empty());
        let (img, rep) = render_pm_report(&sc, 1);
        let gathers = rep["gathers"].as_u64().unwrap();
        let share = rep["corner_guarded_share"].as_f64().unwrap();
        let mean = common::image_mean(&img);
        eprintln!("media corner_guard {guard}: share {share}, gathers {gathers}, mean {mean:?}");
        assert_eq!(gathers, 32 * 32 * 16, "{rep}");
        assert!(
            (share - want).abs() <= 0.015,
            "corner_guard {guard}: share {share}, expected {want}"
        );
        for c in mean {
            assert!(
                (c / 5.0 - 1.0).abs() < 0.03,
                "corner_guard {guard}: mean {mean:?}"
            );
        }
    }
}

/// Under `--time`, `gather_rays` (not given) is chosen by the pilot's
/// variance-cost rule (`photonmapper/gather_choice.rs`): the report's
/// `gather_choice` holds the evidence (fixed and per-ray cost, V0, V1), and
/// the chosen count must be the integer minimiser of `(V0 + V1/g)(c0 + c1 g)`
/// over [1, max], recomputed here from the reported numbers by brute force;
/// on the Cornell box (gather noise several times the camera's, a ray a
/// large part of a sample's cost) it must not be the cap. The log's
/// `budget_choices` must say so, and a given value must be kept (and no
/// pilot evidence reported).
#[test]
fn budget_chooses_gather_rays_from_the_pilot() {
    let d = std::env::temp_dir().join(format!("caustica-gather4-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec!["scenes/cornell-box.xml", "-D", "res=32"];
        args.extend(["--integrator", "photonmapper", "--time", "2", "-q"]);
        args.extend(extra);
        common::render_with_report(&args, &d, "r").1["integrator"].clone()
    };
    let auto = run(&[]);
    let given = run(&["-P", "gather_rays=16"]);
    let _ = std::fs::remove_dir_all(&d);
    let g = auto["gather_rays"].as_u64().unwrap();
    let c = &auto["gather_choice"];
    assert_eq!(c["chosen"].as_u64(), Some(g), "{auto}");
    let f = |k: &str| c[k].as_f64().unwrap_or_else(|| panic!("{k} missing: {c}"));
    let (c0, c1, v0, v1) = (f("fixed_us"), f("per_ray_us"), f("v_camera"), f("v_ray"));
    let max = c["max"].as_u64().unwrap();
    assert!(c0 > 0.0 && c1 > 0.0 && v0 > 0.0 && v1 > 0.0, "{c}");
    let cost = |g: u64| (v0 + v1 / g as f64) * (c0 + c1 * g as f64);
    let best = (1..=max).map(cost).fold(f64::INFINITY, f64::min);
    assert!(cost(g) <= best * (1.0 + 1e-9), "chose {g}: {c}");
    assert!(g < max, "{c}");
    assert!(auto["budget_choices"]
        .to_string()
        .contains(&format!("gather_rays = {g}:")));
    assert_eq!(given["gather_rays"].as_u64(), Some(16));
    assert!(given["gather_choice"].is_null(), "{given}");
}

/// The white furnace (albedo 0.8, L = 5 everywhere) read from the global
/// map directly: the photon density is uniform, so the estimate's error is
/// its noise, about L_r / sqrt(k) for the reflected part L_r = 4, which must
/// fall as photons and k grow together. RMS error of the pixels against 5
/// measured when written: 10k/k=20: 1.00, 100k/k=63: 0.51, 1M/k=200: 0.30
/// (4/sqrt(k) = 0.89, 0.50, 0.28); the test asserts the trend (each step at
/// most 0.8x the previous).
#[test]
fn fast_estimate_is_consistent_in_the_furnace() {
    let mut errors = Vec::new();
    for (n, k) in [(10_000i64, 20i64), (100_000, 63), (1_000_000, 200)] {
        let mut sc = load_scene(Path::new("scenes/furnace.xml"), &[]).unwrap();
        sc.integrator.kind = "photonmapper".into();
        let p = &mut sc.integrator.props.values;
        p.clear();
        p.insert("global_photons".into(), Value::Integer(n));
        p.insert("global_lookup".into(), Value::Integer(k));
        p.insert("fast_estimate".into(), Value::Boolean(true));
        p.insert("max_radius".into(), Value::Float(1.0));
        let img = render_pm(&sc, 1);
        let mse: f64 = img
            .pixels
            .iter()
            .map(|p| (p[0] as f64 - 5.0).powi(2))
            .sum::<f64>()
            / img.pixels.len() as f64;
        errors.push(mse.sqrt());
    }
    eprintln!("furnace fast-estimate RMS error by photon count: {errors:?}");
    assert!(
        errors[1] < errors[0] * 0.8 && errors[2] < errors[1] * 0.8,
        "{errors:?}"
    );
}

/// The split of slide 101: direct + specular + caustics + indirect = all,
/// sample for sample (every term is computed whatever the component, so the
/// random streams are the same; only float summation order differs, hence
/// the 1e-4 relative tolerance).
#[test]
fn components_add_up_to_the_whole() {
    let render = |component: &str| {
        let mut sc = load_scene(
            Path::new("scenes/glass-sphere-caustic.xml"),
            &[("res".to_string(), "24".to_string())],
        )
        .unwrap();
        let p = &mut sc.integrator.props.values;
        p.insert("component".into(), Value::String(component.into()));
        p.insert("gather_rays".into(), Value::Integer(8));
        p.insert("global_photons".into(), Value::Integer(20_000));
        p.insert("caustic_photons".into(), Value::Integer(20_000));
        render_pm(&sc, 1)
    };
    let all = render("all");
    let parts: Vec<_> = ["direct", "specular", "caustics", "indirect"]
        .iter()
        .map(|c| render(c))
        .collect();
    let mut caustic_energy = 0.0;
    for (i, a) in all.pixels.iter().enumerate() {
        for (c, &want) in a.iter().enumerate().take(3) {
            let s: f32 = parts.iter().map(|p| p.pixels[i][c]).sum();
            assert!(
                (s - want).abs() <= 1e-4 * want.abs().max(1e-3),
                "pixel {i} channel {c}: {s} vs {want}"
            );
        }
        caustic_energy += parts[2].pixels[i][0] as f64;
    }
    assert!(caustic_energy > 0.0, "the glass sphere must cast a caustic");
    let dots = render("photons");
    assert!(dots.pixels.iter().any(|p| p[0] == 1.0) && dots.pixels.iter().any(|p| p[0] == 0.0));
}

/// Christensen's precomputed irradiance against the full k-nearest estimate
/// at the same points, on the Cornell box (200k global photons, k = 50).
///
/// 1. At every radiance photon's own position and normal the lookup returns
///    that photon, and its value is the full estimate there to RGBE's 1/256
///    of the largest channel (plus f32 summation noise): the precomputation
///    stores what the estimate gives.
/// 2. At 4000 points where camera rays land (not photon positions), the
///    nearest agreeing radiance photon's value against the full estimate at
///    the point itself: the two estimates differ only by their position, at
///    most a few photon spacings, so they share most of their 50 photons.
///    The mean over the points must agree within 2% (a systematic error of
///    the lookup, such as reading the wrong wall, shows as a bias; the
///    random part averages out over 4000 points to ~0.2%), and the median
///    per-point relative difference must be below 10% (the k = 50
///    estimate's own noise is 1/sqrt(50) = 14%, and neighbouring estimates
///    share most photons, so they differ by much less).
#[test]
fn precomputed_irradiance_matches_the_full_estimate() {
    use caustica::integrators::photonmapper::PhotonMapper;
    use caustica::photon::kdtree::Nearest;
    use caustica::photon::precomputed::irradiance_estimate;
    use caustica::scene::shape::surface_interaction;
    let sc = load_scene(
        Path::new("scenes/cornell-box.xml"),
        &[("res".to_string(), "64".to_string())],
    )
    .unwrap();
    let acc = common::build(&sc, caustica::accel::Backend::default_available());
    let lights = Lights::new(&sc);
    let ctx = Context {
        scene: &sc,
        accel: acc.as_ref(),
        lights: &lights,
    };
    let mut pm = PhotonMapper::from_props(&Default::default()).unwrap();
    let mut log = Vec::new();
    pm.preprocess(&ctx, 1, &mut log).unwrap();
    let rm = pm.radiance_map().expect("precomputed by default");
    let global = pm.global_map().unwrap();
    assert!((rm.len() as f64 - global.len() as f64 / 4.0).abs() <= 1.0);
    let params = pm.estimate_params(false);
    let half = params.disc * params.max_dist2.sqrt();
    let mut buf = Nearest::new(64);
    for (i, (p, e, n)) in rm.photons().enumerate().step_by(37) {
        let got = rm.lookup(p, n, params.max_dist2, half).unwrap();
        let full = irradiance_estimate(global, p, n, &params, &mut buf);
        let tol = full.max_element() / 256.0 * 1.01 + 1e-6 * full.max_element();
        assert!(
            (got - full).abs().max_element() <= tol && (got - e).abs().max_element() <= tol,
            "radiance photon {i}: lookup {got:?}, stored {e:?}, full {full:?}"
        );
    }
    let (mut sum_pre, mut sum_full) = (0.0f64, 0.0f64);
    let mut rel = Vec::new();
    let mut s = caustica::sampling::Sampler::new(5, 0, 0);
    while rel.len() < 4000 {
        let u = s.next_2d();
        let ray = sc.camera.generate_ray(u.x, u.y);
        let Some(hit) = ctx.accel.intersect(&ray) else {
            continue;
        };
        let si = hit.geom_id as usize;
        let it = surface_interaction(&sc.shapes[si], si, &ray, &hit);
        let n = if it.wo.dot(it.point.n) >= 0.0 {
            it.point.n
        } else {
            -it.point.n
        };
        let full = irradiance_estimate(global, it.point.p, n, &params, &mut buf);
        let Some(pre) = rm.lookup(it.point.p, n, params.max_dist2, half) else {
            continue;
        };
        let (a, b) = (pre.x as f64 + pre.y as f64, full.x as f64 + full.y as f64);
        if b <= 0.0 {
            continue;
        }
        sum_pre += a;
        sum_full += b;
        rel.push(((a - b) / b).abs());
    }
    rel.sort_by(f64::total_cmp);
    let median = rel[rel.len() / 2];
    let ratio = sum_pre / sum_full;
    eprintln!("precomputed / full mean ratio {ratio:.4}, median relative difference {median:.4}");
    assert!((ratio - 1.0).abs() < 0.02, "mean ratio {ratio}");
    assert!(median < 0.10, "median relative difference {median}");
}

/// Render `scene` at 32² with `photonmapper` under `--time secs` and return
/// the report's integrator object.
fn budget_report(scene: &str, secs: &str, extra: &[&str]) -> serde_json::Value {
    let d = std::env::temp_dir().join(format!(
        "caustica-cshare-{}-{}",
        std::process::id(),
        scene.replace(['/', '.'], "_")
    ));
    std::fs::create_dir_all(&d).unwrap();
    let mut args = vec![scene, "-D", "res=32"];
    args.extend(["--integrator", "photonmapper", "--time", secs, "-q"]);
    args.extend(extra);
    let (_, v) = common::render_with_report(&args, &d, "r");
    let _ = std::fs::remove_dir_all(&d);
    v["integrator"].clone()
}

/// The stored count of the pilot caustic pass, read from its budget line.
fn pilot_caustic_photons(rep: &serde_json::Value) -> u64 {
    let line = rep["budget_choices"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|c| c.as_str())
        .find(|c| c.starts_with("caustic photons: "))
        .unwrap_or_else(|| panic!("no caustic pass line: {rep}"));
    line["caustic photons: ".len()..]
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

/// On a scene without caustics (the Cornell box: no mirror or glass) the
/// caustic-share pilot does not run: no caustic map, no share line, and the
/// global pass keeps the 5% share it had (its line says so).
#[test]
fn caustic_share_leaves_scenes_without_caustics_alone() {
    let rep = budget_report("scenes/cornell-box.xml", "2", &[]);
    let choices = rep["budget_choices"].to_string();
    assert_eq!(rep["maps"]["caustic"]["built"], false, "{rep}");
    assert!(!choices.contains("caustic share"), "{choices}");
    assert!(
        choices.contains("global photons:") && choices.contains("5% of the"),
        "{choices}"
    );
}

/// On the glass sphere's caustic the caustic-share pilot runs and says
/// from what evidence it decided: either it raised the share (and the map
/// ends with more photons than the pilot pass stored) or it kept it (and
/// the map has the pilot pass's photons); a given `caustic_photons` is kept
/// (the pilot does not run). Which of the two depends on the load at the
/// moment of the pilot (it times camera samples on the render's threads
/// and the photon pass's share bounds the pilot map's density), so this
/// test checks that the decision and the map agree; that the share does
/// rise on this scene is `caustic_share_rises_on_the_glass_sphere`, run
/// alone.
#[test]
fn caustic_share_pilot_reports_its_evidence_on_the_glass_sphere() {
    let rep = budget_report("scenes/glass-sphere-caustic.xml", "3", &[]);
    let pilot = pilot_caustic_photons(&rep);
    let stored = rep["maps"]["caustic"]["photons"].as_u64().unwrap();
    let choices = rep["budget_choices"].to_string();
    assert!(choices.contains("caustic blur bias"), "{choices}");
    if choices.contains("caustic share raised") {
        assert!(stored > pilot, "stored {stored}, pilot {pilot}: {choices}");
    } else {
        assert!(choices.contains("caustic share kept"), "{choices}");
        assert_eq!(stored, pilot, "{choices}");
    }
    let given = budget_report(
        "scenes/glass-sphere-caustic.xml",
        "3",
        &["-P", "caustic_photons=20000"],
    );
    assert!(!given["budget_choices"]
        .to_string()
        .contains("caustic share"));
    assert!(given["maps"]["caustic"]["photons"].as_u64().unwrap() <= 20_000 * 2);
}

/// On the glass sphere's caustic the pilot finds the caustic map's error
/// (blur bias and frozen noise on the floor) larger than what the camera
/// samples it would cost, and raises the caustic share: the map ends with
/// more photons than the pilot pass stored. Load-dependent (see above):
/// inside the parallel test suite the BVH run once kept the share (the
/// pilot map too sparse for its k against k/2 bias estimate: bias² 0), so
/// it is ignored by default; run it alone with
/// `cargo test --release --test photonmapper -- --ignored`.
#[test]
#[ignore]
fn caustic_share_rises_on_the_glass_sphere() {
    let rep = budget_report("scenes/glass-sphere-caustic.xml", "3", &[]);
    let pilot = pilot_caustic_photons(&rep);
    let stored = rep["maps"]["caustic"]["photons"].as_u64().unwrap();
    let choices = rep["budget_choices"].to_string();
    assert!(choices.contains("caustic share raised"), "{choices}");
    assert!(stored > pilot, "stored {stored}, pilot {pilot}: {choices}");
}

/// `max_depth` -1 is Mitsuba's "unbounded": scenes written for Mitsuba's
/// `path` (Bitterli's, through a shared `$max_depth`) hand it to whichever
/// integrator `-D integrator=` picks. The photon mapper takes it as its
/// longest accepted chain (65536), so the image is that of `max_depth`
/// 65536 bit for bit (same streams, same chains: the glass sphere's
/// camera chains end long before either cap); 0 and -2 are refused with
/// the parameter's name.
#[test]
fn max_depth_minus_one_is_unbounded() {
    let sc = |md: i64| {
        let mut sc = load_scene(
            Path::new("scenes/glass-sphere-caustic.xml"),
            &[("res".into(), "16".into())],
        )
        .unwrap();
        sc.integrator.kind = "photonmapper".into();
        let p = &mut sc.integrator.props.values;
        p.insert("global_photons".into(), Value::Integer(2000));
        p.insert("caustic_photons".into(), Value::Integer(2000));
        p.insert("gather_rays".into(), Value::Integer(4));
        p.insert("max_depth".into(), Value::Integer(md));
        sc
    };
    let a = render_pm(&sc(-1), 1);
    let b = render_pm(&sc(1 << 16), 1);
    let c = render_pm(&sc(1), 1);
    assert_eq!(a.pixels, b.pixels);
    // A chain of one vertex cannot see the caustic through the sphere: the
    // cap is really applied (the test would not tell -1 from 1 otherwise).
    assert_ne!(a.pixels, c.pixels);
    for bad in [0, -2] {
        let e = integrators::create(&sc(bad).integrator).err().unwrap();
        assert!(e.contains("max_depth"), "{e}");
    }
}
