//! The volume photon map end to end (`photonmapper` on scenes with media,
//! `src/integrators/photonmapper/volume.rs`): which maps a scene gets,
//! agreement with the unbiased `volpath` on a homogeneous fog box, and
//! determinism across thread counts. (The volume radiance estimate itself
//! is tested against analytic photon clouds in `src/photon/volume.rs`.)

mod common;

use std::path::Path;

use caustica::accel::Backend;
use caustica::film::Image;
use caustica::scene::{load_scene_str, Scene};

/// A fog box (homogeneous, sigma_t 0.5, albedo 0.8, isotropic; null
/// walls) on a diffuse floor under a square area light (just out of view,
/// so that no block's mean is dominated by the light's edge pixels), seen
/// from the side.
fn fog_scene(integrator: &str, res: u32) -> Scene {
    let xml = format!(
        r#"<scene version="3.0.0">
    {integrator}
    <sensor type="perspective">
        <float name="fov" value="38"/>
        <transform name="to_world"><lookat origin="0, 1.2, 5" target="0, 1, 0" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="{res}"/><integer name="height" value="{res}"/>
            <rfilter type="box"/></film>
    </sensor>
    <medium type="homogeneous" id="fog">
        <rgb name="albedo" value="0.8, 0.8, 0.8"/>
        <float name="sigma_t" value="0.5"/>
    </medium>
    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/><rotate x="1" angle="-90"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.5, 0.5, 0.5"/></bsdf>
    </shape>
    <shape type="cube">
        <transform name="to_world"><translate y="1.01"/></transform>
        <bsdf type="null"/>
        <ref name="interior" id="fog"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="0.4"/><rotate x="1" angle="90"/><translate y="3"/></transform>
        <emitter type="area"><rgb name="radiance" value="30, 30, 30"/></emitter>
    </shape>
</scene>"#
    );
    load_scene_str(&xml, Path::new("."), &[]).unwrap()
}

const PM: &str = r#"<integrator type="photonmapper">
        <integer name="gather_rays" value="16"/>
        <integer name="volume_photons" value="400000"/>
        <integer name="volume_lookup" value="100"/>
    </integrator>"#;

/// Mean of each `b x b` block (grey: the channel mean), in f64.
fn blocks(img: &Image, b: u32) -> Vec<f64> {
    let mut v = Vec::new();
    for by in 0..img.height / b {
        for bx in 0..img.width / b {
            let mut s = 0.0f64;
            for y in by * b..(by + 1) * b {
                for x in bx * b..(bx + 1) * b {
                    let p = img.pixels[(y * img.width + x) as usize];
                    s += (p[0] + p[1] + p[2]) as f64 / 3.0;
                }
            }
            v.push(s / (b * b) as f64);
        }
    }
    v
}

#[test]
fn media_free_scene_builds_no_volume_map_and_says_why() {
    let mut sc = caustica::scene::load_scene(Path::new("scenes/cornell-box.xml"), &[]).unwrap();
    sc.integrator.kind = "photonmapper".into();
    let r = common::render_run(&sc, Backend::default_available(), 1, 1);
    let v = &r.report["maps"]["volume"];
    assert_eq!(v["built"], false, "{v}");
    assert_eq!(v["photons"], 0);
    assert!(v["reason"]
        .as_str()
        .unwrap()
        .contains("no participating medium"));
    assert!(!r.log.iter().any(|l| l.contains("volume")), "{:?}", r.log);
}

#[test]
fn fog_box_builds_a_volume_map_and_says_why() {
    let sc = fog_scene(PM, 8);
    let r = common::render_run(&sc, Backend::default_available(), 1, 1);
    let v = &r.report["maps"]["volume"];
    assert_eq!(v["built"], true, "{v}");
    assert!(v["photons"].as_u64().unwrap() >= 400_000);
    assert!(v["reason"].as_str().unwrap().contains("scattering medium"));
    assert!(
        r.log.iter().any(|l| l.starts_with("volume photon map:")),
        "{:?}",
        r.log
    );
}

/// photonmapper with the volume map against volpath on the fog box, 24x24
/// in 3x3 blocks of 8x8 pixels. volpath at 2 x 1024 spp: the two seeds'
/// block means differ by at most 2 x 1.4% (measured; the test requires
/// under 2%, so the reference is good to about 1.5% per block).
/// photonmapper at 8 spp x 16 gather rays has its own noise (a few % per
/// block) and its bias: the k-nearest sphere reaching out of the box at its
/// walls (no photons outside) and the blur of the lighting's gradient.
/// Measured: image mean -1.4%, blocks 0.964 to 1.008 (reference noise
/// 1.3%).
/// We allow 3.5% on the image mean and 7% on every block: a missing term
/// (the `indirect` component, the volume map's multiple scattering with the
/// floor's gathered light, was measured at 21-40% of every fog block;
/// single scattering is most of the rest) or a transmittance error in the
/// march exceeds that.
#[test]
fn fog_box_matches_volpath() {
    let res = 24;
    let vp = fog_scene(r#"<integrator type="volpath"/>"#, res);
    let pm = fog_scene(PM, res);
    let be = Backend::default_available();
    let (r1, _) = common::render_image(&vp, be, 1024, 11);
    let (r2, _) = common::render_image(&vp, be, 1024, 12);
    let (p, _) = common::render_image(&pm, be, 8, 3);
    let (b1, b2, bp) = (blocks(&r1, 8), blocks(&r2, 8), blocks(&p, 8));
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let rf: Vec<f64> = b1.iter().zip(&b2).map(|(a, b)| 0.5 * (a + b)).collect();
    // Relative noise of the reference's block means, from the seeds' halves.
    let noise = b1
        .iter()
        .zip(&b2)
        .map(|(a, b)| ((a - b) / (a + b)).abs())
        .fold(0.0f64, f64::max);
    let ratios: Vec<f64> = bp.iter().zip(&rf).map(|(a, b)| a / b).collect();
    let msg = format!(
        "image mean {:.4} vs {:.4}, block ratios {ratios:.3?}, reference noise <= {noise:.4}",
        mean(&bp),
        mean(&rf)
    );
    eprintln!("{msg}");
    assert!(noise < 0.02, "{msg}");
    assert!((mean(&bp) / mean(&rf) - 1.0).abs() < 0.035, "{msg}");
    assert!(ratios.iter().all(|r| (r - 1.0).abs() < 0.07), "{msg}");

    // Consistency: the error against the same reference falls as the volume
    // map grows (k = 50 fixed, so the radius shrinks as N^(-1/3) and with it
    // the blur at the box's walls and across the light cone). Mean squared
    // relative block error, photonmapper at 8 spp x 16 gather rays (its own
    // block noise, a few %, is the floor both counts share).
    let block_err = |vol: u32| {
        let sc = fog_scene(
            &format!(
                r#"<integrator type="photonmapper">
        <integer name="gather_rays" value="16"/>
        <integer name="volume_photons" value="{vol}"/>
    </integrator>"#
            ),
            res,
        );
        let (img, _) = common::render_image(&sc, be, 8, 3);
        let b = blocks(&img, 8);
        b.iter()
            .zip(&rf)
            .map(|(a, r)| (a / r - 1.0).powi(2))
            .sum::<f64>()
            / b.len() as f64
    };
    let errs: Vec<f64> = [2_000, 20_000, 200_000].map(block_err).to_vec();
    eprintln!("fog box block relMSE by volume photons 2k, 20k, 200k: {errs:?}");
    assert!(errs[2] < errs[0] / 2.0 && errs[1] < errs[0], "{errs:?}");
}

/// `--time` bounds the run on a media scene with the volume map sized by
/// the budget (volume_photons not given: the photon share of the time left
/// traces what it can, as for the surface maps): wall clock within 10% +
/// 0.1 s of the budget (the batch or pass running at the deadline is
/// dropped), and four times the budget emits at least 1.5x the volume
/// photons (4x less fixed costs expected, measured 2x: the pass stops at
/// batch boundaries; the machine is shared, +-30% per run).
#[test]
fn volume_map_grows_with_the_time_budget() {
    let d = std::env::temp_dir().join(format!("caustica-volbudget-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let mut emitted = Vec::new();
    for t in [1.5f64, 6.0] {
        let time = t.to_string();
        let (_, v) = common::render_with_report(
            &[
                "scenes/volume-caustic.xml",
                "-D",
                "res=24",
                "--time",
                &time,
                "--threads",
                "2",
                "-q",
            ],
            &d,
            &time,
        );
        let wall = v["wall_seconds"].as_f64().unwrap();
        let vol = &v["integrator"]["maps"]["volume"];
        eprintln!("--time {t}: wall {wall:.2} s, volume map {vol}");
        assert!(wall <= t * 1.1 + 0.1, "{wall} s for a {t} s budget");
        assert!(vol["photons"].as_u64().unwrap() > 0, "{vol}");
        let said = v["integrator"]["budget_choices"].to_string();
        assert!(said.contains("volume photons"), "{said}");
        emitted.push(vol["emitted"].as_u64().unwrap());
    }
    let _ = std::fs::remove_dir_all(&d);
    assert!(emitted[1] as f64 >= 1.5 * emitted[0] as f64, "{emitted:?}");
}

/// The volume pass's share of the time under `--time` (`volume_share`,
/// default 0.15 since the volume-share study of BENCHMARKS.md; 0.05
/// before): on `scenes/volume-caustic.xml` at 24² with `--time 3`, the
/// default must store at least twice the volume photons of
/// `volume_share=0.05` (the pass traces for 3x as long; its rate is the
/// same, so 3x is expected and 2x leaves room for the machine's load), and
/// its pass must take 8-30% of the wall clock (0.15 of the ~95% left after
/// the surface maps is 14%; the last batch may run past its deadline).
#[test]
fn volume_share_defaults_to_fifteen_percent() {
    let d = std::env::temp_dir().join(format!("caustica-volshare-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec!["scenes/volume-caustic.xml", "-D", "res=24"];
        args.extend(["--time", "3", "--threads", "2", "-q"]);
        args.extend(extra);
        let (_, v) = common::render_with_report(&args, &d, "r");
        let vol = &v["integrator"]["maps"]["volume"];
        (
            vol["photons"].as_u64().unwrap(),
            vol["millis"].as_f64().unwrap() / 1e3 / v["wall_seconds"].as_f64().unwrap(),
            v["integrator"]["budget_choices"].to_string(),
        )
    };
    let (low, _, _) = run(&["-P", "volume_share=0.05"]);
    let (def, share, said) = run(&[]);
    let _ = std::fs::remove_dir_all(&d);
    eprintln!("volume photons: {low} at 0.05, {def} at the default ({share:.3} of the wall clock)");
    assert!(def >= 2 * low, "{def} vs {low}");
    assert!(
        (0.08..=0.30).contains(&share),
        "volume pass {share} of the wall clock"
    );
    assert!(said.contains("volume share (15%"), "{said}");
}

/// Same seed, same image for 1 and 2 threads (photon passes are batched by
/// index, the render by tile).
#[test]
fn fog_box_is_deterministic_across_threads() {
    let sc = fog_scene(
        r#"<integrator type="photonmapper">
        <integer name="gather_rays" value="4"/>
        <integer name="volume_photons" value="20000"/>
        <integer name="global_photons" value="20000"/>
    </integrator>"#,
        16,
    );
    let be = Backend::default_available();
    let a = common::with_threads(1, || common::render_image(&sc, be, 2, 5).0);
    let b = common::with_threads(2, || common::render_image(&sc, be, 2, 5).0);
    assert!(a.pixels.iter().any(|p| p[0] > 0.0));
    assert_eq!(a.pixels, b.pixels);
}

/// A point (or spot) light at the centre of a null sphere of radius 1
/// holding a purely absorbing medium (sigma_t 1), inside a closed diffuse
/// sphere of radius 3 that faces inward.
fn light_in_medium(emitter: &str) -> Scene {
    let xml = format!(
        r#"<scene version="3.0.0">
    <sensor type="perspective"><transform name="to_world"><lookat origin="0,0,2" target="0,0,0" up="0,1,0"/></transform>
        <film type="hdrfilm"><integer name="width" value="4"/><integer name="height" value="4"/></film></sensor>
    <medium type="homogeneous" id="ink"><float name="albedo" value="0"/><float name="sigma_t" value="1"/></medium>
    <shape type="sphere"><float name="radius" value="1"/><bsdf type="null"/><ref name="interior" id="ink"/></shape>
    <shape type="sphere"><float name="radius" value="3"/><boolean name="flip_normals" value="true"/><bsdf type="diffuse"/></shape>
    {emitter}
    </scene>"#
    );
    load_scene_str(&xml, Path::new("."), &[]).unwrap()
}

#[test]
fn a_point_light_inside_a_medium_emits_into_it() {
    // Every photon crosses 1 unit of the medium before the wall: the
    // first-hit photons carry Phi exp(-1) of the emitted power Phi = 4 pi I
    // (a photon starting as if in vacuum would carry all of Phi). The
    // escaped fraction is binomial: over N emitted photons its relative
    // standard deviation is sqrt((1 - T) / (T N)), 0.93% at N ~ 20000;
    // 4% allowed. (Next-event estimation needs no fix: shadow rays start
    // in the receiver's medium and follow the crossings to the light.)
    use caustica::integrators::Context;
    use caustica::photon::trace::{trace_photons_until, MapKind, PassOptions};
    use caustica::scene::light::Lights;
    for emitter in [
        r#"<emitter type="point"><point name="position" x="0" y="0" z="0.1"/><rgb name="intensity" value="1"/></emitter>"#,
        r#"<emitter type="spot"><transform name="to_world"><lookat origin="0.1,0,0" target="0,0,-1" up="0,1,0"/></transform>
            <rgb name="intensity" value="1"/><float name="cutoff_angle" value="30"/><float name="beam_width" value="30"/></emitter>"#,
    ] {
        let scene = light_in_medium(emitter);
        let acc = common::build(&scene, common::backends()[0]);
        let lights = Lights::new(&scene);
        let ctx = Context {
            scene: &scene,
            accel: acc.as_ref(),
            lights: &lights,
        };
        assert_eq!(
            caustica::photon::media_trace::medium_at(&ctx, glam::Vec3::new(0.0, 0.0, 0.1)),
            Some(0)
        );
        assert_eq!(
            caustica::photon::media_trace::medium_at(&ctx, glam::Vec3::new(0.0, 2.0, 0.0)),
            None
        );
        let pass = trace_photons_until(
            &ctx,
            &PassOptions {
                kind: MapKind::Global,
                target: 8000,
                seed: 3,
                targeting: false,
                max_depth: 1,
            },
            None,
        );
        let first: f64 = pass
            .photons
            .iter()
            .filter(|p| p.bounce == 1)
            .map(|p| p.power.x as f64)
            .sum();
        // Emitted power: 4 pi I for the point light; for the spot (a cone
        // of half-angle 30 degrees at full intensity) 2 pi (1 - cos 30) I.
        let phi = if emitter.contains("point") {
            4.0 * std::f64::consts::PI
        } else {
            2.0 * std::f64::consts::PI * (1.0 - (30f64).to_radians().cos())
        };
        let want = phi * (-1f64).exp();
        assert!(
            pass.emitted > 15_000 && ((first - want) / want).abs() < 0.04,
            "{emitter}: {first} vs {want} ({} emitted)",
            pass.emitted
        );
    }
}
