//! Emitting media (`Le`/`Lescale`, a caustica extension with pbrt-v4's
//! convention: the medium emits `sigma_a Le` per unit length) under
//! `volpath`/`volpathmis`: the infinite-medium furnace of issue #13 and a
//! thin emitting slab, both against closed forms.
//!
//! **The furnace.** In an unbounded medium of extinction `sigma_t(p)`,
//! constant albedo `a` and emission `Le`, the radiance is uniform and
//! isotropic, and the transport equation
//! `dL/ds = -sigma_t L + sigma_t a L + sigma_t (1 - a) Le` is stationary at
//! `L = Le`. Order by order: the
//! unscattered emission reaching the eye is `int_0^inf T(t) sigma_t(t) (1 -
//! a) Le dt = (1 - a) Le`, each scattering order adds the previous one times
//! `a`, so a path of at most `k` segments (`max_depth = k`) sees
//! `(1 - a) Le (1 + a + ... + a^(k-1)) = (1 - a^k) Le`, and the unbounded
//! sum is the unscattered emission over `1 - a`: `(1 - a) Le / (1 - a) =
//! Le` (issue #13's "emitted radiance over 1 - albedo"). At albedo 0.999 the
//! unscattered part is only 0.1% of the answer, so the test checks the
//! scattering orders, not the emission alone.
//!
//! **The slab.** A purely absorbing slab of thickness `d` seen straight on
//! over vacuum shows `L = Le (1 - exp(-sigma_t d))`.
//!
//! Tolerances come from the measured noise: every pixel is an independent
//! estimate of the same value, so the spread of the pixel means gives the
//! standard error `se` of the image mean; each check allows `4 se` (plus
//! 1e-4 relative for f32 sums) and also requires `se` below a stated bound
//! (so that a noisy image cannot pass).

mod common;

use caustica::scene::load_scene_str;
use common::*;

/// Per channel, the mean of the pixels and its standard error.
fn mean_se(img: &caustica::film::Image) -> [(f64, f64); 3] {
    let n = img.pixels.len() as f64;
    let mut out = [(0.0, 0.0); 3];
    for (c, o) in out.iter_mut().enumerate() {
        let m = img.pixels.iter().map(|p| p[c] as f64).sum::<f64>() / n;
        let v = img
            .pixels
            .iter()
            .map(|p| (p[c] as f64 - m).powi(2))
            .sum::<f64>()
            / (n - 1.0);
        *o = (m, (v / n).sqrt());
    }
    out
}

/// `got` within 4 standard errors of `want` per channel (and `se` under
/// `max_rel_se` of `want`).
fn check(what: &str, img: &caustica::film::Image, want: [f64; 3], max_rel_se: f64) {
    let ms = mean_se(img);
    eprintln!("{what}: {ms:?} vs {want:?}");
    for c in 0..3 {
        let (m, se) = ms[c];
        let w = want[c];
        assert!(
            se <= max_rel_se * w,
            "{what}: channel {c} too noisy to judge: se {se} vs {w}"
        );
        assert!(
            (m - w).abs() <= 4.0 * se + 1e-4 * w,
            "{what}: channel {c}: {m} +- {se} vs {w} (all: {ms:?})"
        );
    }
}

const LE: [f64; 3] = [1.0, 0.5, 2.0];

/// A camera inside medium `medium` (id "m"), with nothing else in the scene.
fn inside(integrator: &str, max_depth: i32, medium: &str, spp: u32) -> String {
    format!(
        r#"<scene version="3.0.0">
        <integrator type="{integrator}"><integer name="max_depth" value="{max_depth}"/></integrator>
        {medium}
        <sensor type="perspective"><float name="fov" value="60"/>
            <ref id="m"/>
            <sampler type="independent"><integer name="sample_count" value="{spp}"/></sampler>
            <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/><rfilter type="box"/></film>
        </sensor>
        </scene>"#
    )
}

fn homogeneous(a: &str, sigma_t: &str) -> String {
    format!(
        r#"<medium type="homogeneous" id="m"><rgb name="albedo" value="{a}"/><rgb name="sigma_t" value="{sigma_t}"/>
        <rgb name="Le" value="2, 1, 4"/><float name="Lescale" value="0.5"/></medium>"#
    )
}

#[test]
fn infinite_homogeneous_furnace() {
    let dir = std::env::temp_dir();
    for a in [0.9f64, 0.999] {
        // max_depth 1 and 3 end before Russian roulette (rr_depth 5) and
        // the homogeneous emission is integrated exactly: (1 - a^k) Le with
        // no noise at all, so only f32 rounding is allowed.
        for k in [1, 3] {
            let scene = load_xml(
                &inside("volpath", k, &homogeneous(&a.to_string(), "1"), 4),
                &dir,
            );
            let run = render_run(&scene, backends()[0], 4, 1);
            let want = LE.map(|l| l * (1.0 - a.powi(k)));
            let ms = mean_se(&run.img);
            for c in 0..3 {
                assert!(
                    (ms[c].0 - want[c]).abs() < 2e-5 * LE[c] && ms[c].1 < 1e-5,
                    "a {a} max_depth {k}: {ms:?} vs {want:?}"
                );
            }
        }
        // Unbounded: Le. Per path the estimate is (1 - a) Le times the
        // number of segments (roulette keeps the throughput at 1), whose
        // standard deviation is about Le; 64 pixels x 256 paths give
        // se ~ Le / 128 ~ 0.8% (measured 0.64-0.74%): 2% allowed for se.
        let scene = load_xml(
            &inside("volpath", -1, &homogeneous(&a.to_string(), "1"), 256),
            &dir,
        );
        let run = render_run(&scene, backends()[0], 256, 2);
        check(&format!("volpath a {a}"), &run.img, LE, 0.02);
    }
    // Chromatic albedo (volpath) and chromatic extinction too
    // (volpathmis, which combines the channels' distance sampling by the
    // balance heuristic: bounded weights for any spread of sigma_t). Not
    // volpath with chromatic extinction: its weight per segment,
    // sigma_c / sigma_ch exp((sigma_ch - sigma_c) t), has a second moment
    // m > 1 (infinite unless sigma_ch < 2 sigma_c), and over the ~100
    // segments of an albedo-0.99 path the product's grows as (a^2 m)^n:
    // infinite variance, and a finite run reads low (measured 1.71 for 2
    // with sigma_t 0.8, 1, 1.25), as Mitsuba 3's volpath would. Both
    // converge to Le in every channel; measured se 0.1-1.2%, 3% allowed.
    for (integ, sigma_t) in [("volpath", "1"), ("volpathmis", "0.5, 1, 2")] {
        let scene = load_xml(
            &inside(integ, -1, &homogeneous("0.9, 0.95, 0.99", sigma_t), 256),
            &dir,
        );
        let run = render_run(&scene, backends()[0], 256, 3);
        check(&format!("{integ} chromatic"), &run.img, LE, 0.03);
    }
}

#[test]
fn infinite_heterogeneous_furnace() {
    // A density varying from 0.25 to 1 (times scale 2) over a box of side
    // 2e4 around the camera: paths of ~1000 scatterings (mean free path
    // 0.5-2) wander ~100 units, so the box is unbounded for them (escape
    // chance far below the tolerance). Delta tracking against the majorant
    // 2 makes null collisions wherever the density is under its maximum,
    // and the emission is collected at each tentative collision. L = Le
    // for any density, as long as the albedo and Le are constant.
    let dir = std::env::temp_dir();
    let vol = write_vol("ramp.vol", 8, |x, y, z| {
        0.25 + 0.75 * (0.5 + 0.5 * (9.0 * x + 5.0 * y + 7.0 * z).sin())
    });
    for (integ, a, k, spp, max_se) in [
        // One segment: (1 - a) Le, from the collisions of one walk. Measured
        // se 1.1% (one segment) and 0.7-0.8% (unbounded): 2% allowed.
        ("volpath", 0.9f64, 1, 64, 0.02),
        ("volpath", 0.9, -1, 256, 0.02),
        ("volpathmis", 0.999, -1, 256, 0.02),
    ] {
        let medium = format!(
            r#"<medium type="heterogeneous" id="m"><float name="albedo" value="{a}"/><float name="scale" value="2"/>
            <rgb name="Le" value="1, 0.5, 2"/>
            <volume type="gridvolume" name="sigma_t"><string name="filename" value="{}"/>
            <transform name="to_world"><scale value="20000"/><translate value="-10000, -10000, -10000"/></transform></volume></medium>"#,
            vol.display()
        );
        let scene = load_xml(&inside(integ, k, &medium, spp), &dir);
        let run = render_run(&scene, backends()[0], spp, 4);
        let want = LE.map(|l| if k > 0 { l * (1.0 - a.powi(k)) } else { l });
        check(
            &format!("{integ} heterogeneous a {a} max_depth {k}"),
            &run.img,
            want,
            max_se,
        );
        assert!(
            run.log.iter().any(|l| l.contains("emit (Le)")),
            "{:?}",
            run.log
        );
    }
}

#[test]
fn thin_emitting_slab() {
    // An orthographic camera looks down -z through a purely absorbing,
    // emitting slab z in [0, d] (bounded by a null cube) into vacuum: L =
    // Le (1 - exp(-sigma_t d)). Homogeneous: exact, f32 rounding only.
    // Heterogeneous (a constant grid, so every tentative collision is
    // real and the estimate is Le where the walk collides in the slab, 0
    // where it passes): a Bernoulli(1 - T) mean over 16 x 16 x 256 paths.
    let dir = std::env::temp_dir();
    let vol = write_vol("one.vol", 4, |_, _, _| 1.0);
    let d = 0.05f64;
    for sigma in [0.2f64, 3.0] {
        let media = [
            format!(
                r#"<medium type="homogeneous" id="m"><float name="albedo" value="0"/><float name="sigma_t" value="{sigma}"/><rgb name="Le" value="1, 0.5, 2"/></medium>"#
            ),
            format!(
                r#"<medium type="heterogeneous" id="m"><float name="albedo" value="0"/><float name="scale" value="{sigma}"/><rgb name="Le" value="1, 0.5, 2"/>
                <volume type="gridvolume" name="sigma_t"><string name="filename" value="{}"/>
                <transform name="to_world"><scale x="8" y="8" z="{d}"/><translate x="-4" y="-4" z="0"/></transform></volume></medium>"#,
                vol.display()
            ),
        ];
        for (kind, m) in media.iter().enumerate() {
            let xml = format!(
                r#"<scene version="3.0.0"><integrator type="volpath"/>
                <sensor type="orthographic">
                    <transform name="to_world"><scale value="0.5"/><lookat origin="0,0,3" target="0,0,0" up="0,1,0"/></transform>
                    <sampler type="independent"><integer name="sample_count" value="256"/></sampler>
                    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="16"/><rfilter type="box"/></film>
                </sensor>
                {m}
                <shape type="cube">
                    <transform name="to_world"><scale x="4" y="4" z="{h}"/><translate z="{h}"/></transform>
                    <bsdf type="null"/><ref name="interior" id="m"/>
                </shape></scene>"#,
                h = d / 2.0
            );
            let scene = load_xml(&xml, &dir);
            let run = render_run(&scene, backends()[0], 256, 5);
            let e = 1.0 - (-sigma * d).exp();
            let want = LE.map(|l| l * e);
            if kind == 0 {
                let ms = mean_se(&run.img);
                for c in 0..3 {
                    assert!(
                        (ms[c].0 - want[c]).abs() < 1e-4 * want[c],
                        "homogeneous sigma {sigma}: {ms:?} vs {want:?}"
                    );
                }
            } else {
                // se / value = sqrt((1 - e) / (e 65536)): 0.7% (sigma 3)
                // to 3.9% (sigma 0.2); allow 5%.
                check(
                    &format!("heterogeneous slab sigma {sigma}"),
                    &run.img,
                    want,
                    0.05,
                );
            }
        }
    }
}

#[test]
fn bad_emission_is_an_error_at_its_line() {
    let dir = std::env::temp_dir();
    for (bad, what) in [
        (r#"<rgb name="Le" value="-1"/>"#, "'Le'"),
        (r#"<float name="Lescale" value="nan"/>"#, "'Lescale'"),
        (r#"<float name="Lescale" value="-2"/>"#, "'Lescale'"),
    ] {
        let xml = inside(
            "volpath",
            -1,
            &format!(r#"<medium type="homogeneous" id="m">{bad}</medium>"#),
            1,
        );
        let e = load_scene_str(&xml, &dir, &[]).err().unwrap().to_string();
        assert!(e.contains(what) && e.contains("<scene>:3:"), "{e}");
    }
}

#[test]
fn integrators_say_what_they_leave_out_of_media() {
    // An emitting, scattering medium in a lit box: every integrator either
    // renders it all (volpath, volpathmis: no note), all but the emission
    // (photonmapper, and aov around it), or nothing (path, prb, sppm,
    // irrcache with either inner estimator): the note names what is
    // ignored. irrcache around photonmapper builds no volume map.
    use caustica::integrators::{self, media_notes, Context};
    use caustica::scene::light::Lights;
    let dir = std::env::temp_dir();
    let pm = r#"<integer name="global_photons" value="2000"/><integer name="caustic_photons" value="0"/><integer name="volume_photons" value="2000"/>"#;
    let cases = [
        ("volpath", String::new(), None),
        ("volpathmis", String::new(), None),
        (
            "photonmapper",
            pm.to_string(),
            Some("ignores the emission (Le) of medium/media 'fog'"),
        ),
        (
            "aov",
            format!(
                r#"<string name="aovs" value="dd:depth"/><integrator type="photonmapper">{pm}</integrator>"#
            ),
            Some("ignores the emission (Le)"),
        ),
        (
            "path",
            String::new(),
            Some("which integrator 'path' ignores: no absorption, scattering or emission"),
        ),
        ("prb", String::new(), Some("which integrator 'prb' ignores")),
        (
            "sppm",
            r#"<integer name="photon_count" value="1000"/>"#.to_string(),
            Some("which integrator 'sppm' ignores"),
        ),
        (
            "irrcache",
            format!(r#"<integrator type="photonmapper">{pm}</integrator>"#),
            Some("which integrator 'irrcache' ignores"),
        ),
        (
            "irrcache",
            r#"<integrator type="path"/>"#.to_string(),
            Some("which integrator 'irrcache' ignores"),
        ),
    ];
    for (integ, params, want) in cases {
        let xml = format!(
            r#"<scene version="3.0.0">
            <integrator type="{integ}">{params}</integrator>
            <sensor type="perspective"><float name="fov" value="60"/>
                <transform name="to_world"><lookat origin="0,0,3" target="0,0,0" up="0,1,0"/></transform>
                <sampler type="independent"><integer name="sample_count" value="1"/></sampler>
                <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film>
            </sensor>
            <medium type="homogeneous" id="fog"><float name="sigma_t" value="0.5"/><float name="albedo" value="0.8"/><rgb name="Le" value="0.1"/></medium>
            <shape type="cube"><bsdf type="null"/><ref name="interior" id="fog"/></shape>
            <shape type="rectangle"><transform name="to_world"><scale value="3"/><translate z="-1.5"/></transform>
                <bsdf type="diffuse"/></shape>
            <shape type="rectangle"><transform name="to_world"><rotate x="1" angle="180"/><translate z="2.5"/></transform>
                <emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
            </scene>"#
        );
        let scene = load_xml(&xml, &dir);
        let acc = build(&scene, backends()[0]);
        let lights = Lights::new(&scene);
        let ctx = Context {
            scene: &scene,
            accel: acc.as_ref(),
            lights: &lights,
        };
        let mut it = integrators::create(&scene.integrator).unwrap();
        let mut log = Vec::new();
        it.preprocess(&ctx, 1, &mut log).unwrap();
        let notes = media_notes(it.as_ref(), &scene.media);
        match want {
            None => assert!(notes.is_empty(), "{integ}: {notes:?}"),
            Some(w) => assert!(
                notes.len() == 1 && notes[0].contains(w) && notes[0].contains("'fog'"),
                "{integ} {params}: {notes:?}"
            ),
        }
        if integ == "irrcache" && params.contains("photonmapper") {
            assert!(
                log.iter()
                    .any(|l| l.starts_with("volume photon map: not built")),
                "{log:?}"
            );
        }
    }
}
