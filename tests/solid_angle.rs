//! Solid-angle sampling of area lights (`scene::light::solid_angle`,
//! switched on by `CAUSTICA_LIGHT_SAMPLING=solid_angle`): `path` on the
//! Cornell box against the committed Mitsuba reference (an unbiased
//! estimator with another density: the same image within noise), and the
//! wavefront's lanes against the scalar loop with it on. Its own test
//! binary, since the switch is the process's environment: every test here
//! sets it the same way before it builds a `Lights`.

mod common;

use std::path::Path;

use common::*;

use caustica::accel::Backend;
use caustica::film::read_image;
use caustica::scene::light::solid_angle::LightSampling;
use caustica::scene::light::Lights;
use caustica::scene::{load_scene, Scene, Value};

fn solid_angle_on() {
    std::env::set_var("CAUSTICA_LIGHT_SAMPLING", "solid_angle");
    assert_eq!(LightSampling::from_env(), LightSampling::SolidAngle);
}

fn cornell(res: u32, wavefront: bool) -> Scene {
    let defines = [
        ("res".to_string(), res.to_string()),
        ("integrator".to_string(), "path".to_string()),
    ];
    let mut s = load_scene(Path::new("scenes/cornell-box.xml"), &defines).unwrap();
    s.integrator.kind = "path".into();
    s.integrator.nested = None;
    s.integrator.props = Default::default();
    s.integrator
        .props
        .values
        .insert("wavefront".into(), Value::Boolean(wavefront));
    s
}

fn relmse(a: &caustica::film::Image, r: &caustica::film::Image) -> f64 {
    caustica::report::metrics(a, r).unwrap().relmse
}

/// `tests/cornell.rs`'s test with the light sampled by solid angle, its
/// bounds unchanged: relMSE falling as 1/spp (no bias floor), at 16 spp
/// below 1.5x what area sampling measured (0.0116), and the 64 spp image's
/// channel means within 0.5% of the reference's. Measured: see
/// BENCHMARKS.md (about 5% below area sampling's error at equal spp).
#[test]
fn path_with_solid_angle_sampling_matches_mitsuba_reference() {
    solid_angle_on();
    let reference = read_image(Path::new("tests/reference/cornell-box-path-128.exr")).unwrap();
    let s = cornell(128, false);
    let lights = Lights::new(&s);
    let light = s.emitters.len() - 1;
    assert!(
        lights.solid_angle_mesh(light).is_some(),
        "the light is sampled by solid angle"
    );
    let a = render_image(&s, Backend::default_available(), 16, 3).0;
    let b = render_image(&s, Backend::default_available(), 64, 3).0;
    let (ea, eb) = (relmse(&a, &reference), relmse(&b, &reference));
    assert!(eb < ea / 2.5, "relMSE {ea} at 16 spp, {eb} at 64 spp");
    assert!(ea < 0.0175, "relMSE at 16 spp = {ea}");
    let (mb, mr) = (b.mean(), reference.mean());
    for c in 0..3 {
        assert!(
            ((mb[c] - mr[c]) / mr[c]).abs() < 5e-3,
            "channel {c}: mean {} vs reference {}",
            mb[c],
            mr[c]
        );
    }
}

/// With solid-angle sampling, the wavefront's lanes call the scalar
/// sampler (and the scalar density for the emission's MIS weight), so its
/// image is the scalar loop's to `tests/wavefront.rs`'s tolerance (relMSE
/// 1e-6, four orders below the noise; the shadow-ray counts to 0.1%).
#[test]
fn wavefront_with_solid_angle_sampling_is_the_scalar_image() {
    solid_angle_on();
    for backend in backends() {
        let wf = render_run(&cornell(32, true), backend, 16, 3);
        let sc = render_run(&cornell(32, false), backend, 16, 3);
        assert!(
            wf.log.iter().any(|l| l.starts_with("path: wavefront")),
            "{:?}",
            wf.log
        );
        assert!(
            sc.log
                .iter()
                .any(|l| l == "path: scalar (wavefront = false)"),
            "{:?}",
            sc.log
        );
        let e = relmse(&wf.img, &sc.img);
        assert!(e < 1e-6, "{backend:?}: relMSE {e:e}");
        let d = (wf.stats.shadow_rays as f64 - sc.stats.shadow_rays as f64).abs()
            / sc.stats.shadow_rays as f64;
        assert!(
            d < 1e-3,
            "{backend:?}: shadow rays {} vs {}",
            wf.stats.shadow_rays,
            sc.stats.shadow_rays
        );
        assert_eq!(wf.stats.guarded, sc.stats.guarded);
    }
}
