//! The wavefront `path` (src/integrators/wavefront/) against the scalar
//! loop: which scenes take it, the image it makes, determinism, stops.

mod common;

use std::sync::atomic::AtomicBool;

use common::*;
use glam::Vec3;

use caustica::accel::Backend;
use caustica::film::Image;
use caustica::integrators::{self, Context, Stats};
use caustica::render::{render, RenderOptions};
use caustica::scene::light::Lights;
use caustica::scene::{Emitter, Geometry, Scene, Value};

fn cornell(res: u32, wavefront: bool) -> Scene {
    scene("scenes/cornell-box.xml", res, wavefront)
}

/// `file` rendered by `path`, with the wavefront on or off.
fn scene(file: &str, res: u32, wavefront: bool) -> Scene {
    let defines = [
        ("res".to_string(), res.to_string()),
        ("integrator".to_string(), "path".to_string()),
    ];
    let mut s = caustica::scene::load_scene(std::path::Path::new(file), &defines).unwrap();
    s.integrator.kind = "path".into();
    s.integrator.nested = None;
    s.integrator.props = Default::default();
    s.integrator
        .props
        .values
        .insert("wavefront".into(), Value::Boolean(wavefront));
    s
}

/// The glass + mirror box: diffuse rectangles (SIMD) and two spheres, a
/// smooth conductor and a smooth dielectric (scalar per vertex).
fn glass_box(res: u32, wavefront: bool) -> Scene {
    scene("scenes/cornell-both-maps.xml", res, wavefront)
}

fn shape_index(s: &Scene, name: &str) -> usize {
    s.shapes.iter().position(|sh| sh.name == name).unwrap()
}

/// The wavefront's image and counters against the scalar loop's (the
/// tolerances of [`wavefront_image_is_the_scalar_image`]).
fn assert_same_as_scalar(wf: &Run, sc: &Run, what: &str) {
    assert!(
        sc.log
            .iter()
            .any(|l| l == "path: scalar (wavefront = false)"),
        "{:?}",
        sc.log
    );
    let e = relmse(&wf.img, &sc.img);
    assert!(
        e < 1e-6,
        "{what}: relMSE {e:e} between wavefront and scalar"
    );
    let m = image_mean(&wf.img);
    assert!(m[0] > 0.05, "{what}: the image is lit: {m:?}");
    for (k, (a, b)) in [
        (wf.stats.rays, sc.stats.rays),
        (wf.stats.shadow_rays, sc.stats.shadow_rays),
    ]
    .into_iter()
    .enumerate()
    {
        let d = (a as f64 - b as f64).abs() / b as f64;
        assert!(d < 1e-3, "{what}: counter {k}: {a} vs {b}");
    }
    assert_eq!(wf.stats.nonfinite, 0);
    assert_eq!(wf.stats.truncated, sc.stats.truncated);
}

fn relmse(a: &Image, b: &Image) -> f64 {
    let mut s = 0.0f64;
    let mut n = 0usize;
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        for c in 0..3 {
            let (x, y) = (p[c] as f64, q[c] as f64);
            s += (x - y) * (x - y) / (y * y + 1e-2);
            n += 1;
        }
    }
    s / n as f64
}

/// The Cornell box takes the wavefront, and its image is the scalar loop's
/// up to rounding. Every path draws the same random numbers from its own
/// sampler for the same decisions, and the lanes differ from the scalar code
/// only in the last bits (the SIMD sine and cosine), so nearly every path
/// is the same path: the images must agree to relMSE 1e-6, four orders of
/// magnitude below the images' own noise at 16 spp (relMSE ~1e-2 against a
/// converged image), which still leaves room for a rare path whose Russian
/// roulette or shadow test flips on a rounding difference. The ray counts
/// agree to 0.1% for the same reason.
#[test]
fn wavefront_image_is_the_scalar_image() {
    for backend in backends() {
        let wf = render_run(&cornell(32, true), backend, 16, 3);
        let sc = render_run(&cornell(32, false), backend, 16, 3);
        assert!(
            wf.log
                .iter()
                .any(|l| l.starts_with("path: wavefront (all 8 shapes meshes")),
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
        assert!(
            e < 1e-6,
            "{backend:?}: relMSE {e:e} between wavefront and scalar"
        );
        let m = image_mean(&wf.img);
        assert!(m[0] > 0.05, "the image is lit: {m:?}");
        for (k, (a, b)) in [
            (wf.stats.rays, sc.stats.rays),
            (wf.stats.shadow_rays, sc.stats.shadow_rays),
        ]
        .into_iter()
        .enumerate()
        {
            let d = (a as f64 - b as f64).abs() / b as f64;
            assert!(d < 1e-3, "counter {k}: {a} vs {b}");
        }
        assert_eq!(wf.stats.nonfinite, 0);
        assert_eq!(wf.stats.truncated, sc.stats.truncated);
    }
}

/// Same seed, same image for 1 and 2 threads, bit for bit.
#[test]
fn wavefront_is_deterministic_over_threads() {
    let s = cornell(32, true);
    let a = with_threads(1, || render_run(&s, Backend::default_available(), 4, 9));
    let b = with_threads(2, || render_run(&s, Backend::default_available(), 4, 9));
    assert!(a.log.iter().any(|l| l.starts_with("path: wavefront")));
    assert_eq!(a.img.pixels, b.img.pixels);
    assert_eq!(a.stats, b.stats);
}

/// Scenes outside the subset keep the scalar loop and the log says why.
#[test]
fn outside_the_subset_is_scalar_with_a_reason() {
    let mut s = cornell(16, true);
    let light = s.shapes.iter().position(|sh| sh.emitter.is_some()).unwrap();
    s.shapes[light].geometry = Geometry::Sphere {
        center: Vec3::new(0.0, 0.8, 0.0),
        radius: 0.1,
    };
    let r = render_run(&s, Backend::default_available(), 1, 0);
    assert!(
        r.log
            .iter()
            .any(|l| l.starts_with("path: scalar (the area emitter on shape")
                && l.contains("is not a triangle mesh")),
        "{:?}",
        r.log
    );
    let mut s = cornell(16, true);
    s.emitters.push(Emitter::Constant {
        radiance: Vec3::splat(0.1),
    });
    let r = render_run(&s, Backend::default_available(), 1, 0);
    assert!(
        r.log
            .iter()
            .any(|l| l.starts_with("path: scalar (an emitter other than 'area'")),
        "{:?}",
        r.log
    );
}

/// The glass + mirror box takes the wavefront, the spheres' hits through
/// the scalar per-vertex code (`wavefront::fallback`), and its image is
/// the scalar loop's: the same argument and tolerances as for the Cornell
/// box (every path draws the same dimensions for the same decisions; the
/// scalar lanes are the scalar code, the SIMD lanes differ in rounding
/// only). 16 spp at 32 x 32 sends some 10^4 paths through the spheres,
/// refracting and reflecting, so a wrong MIS state after a delta bounce
/// (weight 1 for the light seen in the mirror) or a wrong `eta^2` in the
/// roulette would move the image by far more than 1e-6.
#[test]
fn glass_box_wavefront_is_the_scalar_image() {
    for backend in backends() {
        let wf = render_run(&glass_box(32, true), backend, 16, 3);
        let sc = render_run(&glass_box(32, false), backend, 16, 3);
        assert!(
            wf.log.iter().any(|l| l.starts_with(
                "path: wavefront (6 of 8 shapes SIMD (diffuse meshes), hits on the others scalar per vertex (5 'mirror_sphere': not a mesh, conductor; 6 'glass_sphere': not a mesh, dielectric)"
            )),
            "{:?}",
            wf.log
        );
        assert_same_as_scalar(&wf, &sc, &format!("{backend:?} glass box"));
    }
}

/// Non-diffuse BSDFs on meshes, and on the emitter: the back wall a mirror
/// and the light's own surface a conductor, so that hits on the emitter go
/// through the scalar code (emission weighted by `Lights::pdf_area` from
/// the previous vertex) and diffuse lanes follow mirror lanes.
#[test]
fn mixed_meshes_wavefront_is_the_scalar_image() {
    let make = |wf: bool| {
        let mut s = glass_box(32, wf);
        let mirror = s.shapes[shape_index(&s, "mirror_sphere")].bsdf;
        let back = shape_index(&s, "back");
        let light = shape_index(&s, "light");
        s.shapes[back].bsdf = mirror;
        s.shapes[light].bsdf = mirror;
        s
    };
    let backend = Backend::default_available();
    let wf = render_run(&make(true), backend, 16, 5);
    let sc = render_run(&make(false), backend, 16, 5);
    assert!(
        wf.log
            .iter()
            .any(|l| l.starts_with("path: wavefront (4 of 8")
                && l.contains("'back': conductor")
                && l.contains("'light': conductor")),
        "{:?}",
        wf.log
    );
    assert_same_as_scalar(&wf, &sc, "mixed meshes");
}

/// Same seed, same image for 1 and 2 threads, bit for bit, with lanes on
/// both sides of the SIMD / scalar split.
#[test]
fn glass_box_wavefront_is_deterministic_over_threads() {
    let s = glass_box(32, true);
    let a = with_threads(1, || render_run(&s, Backend::default_available(), 4, 9));
    let b = with_threads(2, || render_run(&s, Backend::default_available(), 4, 9));
    assert!(a.log.iter().any(|l| l.starts_with("path: wavefront")));
    assert_eq!(a.img.pixels, b.img.pixels);
    assert_eq!(a.stats, b.stats);
}

/// A cancelled render returns at once with the pass dropped, as the scalar
/// driver does (the batches poll the flag between them).
#[test]
fn wavefront_honours_cancellation() {
    let s = cornell(32, true);
    let acc = build(&s, Backend::default_available());
    let lights = Lights::new(&s);
    let ctx = Context {
        scene: &s,
        accel: acc.as_ref(),
        lights: &lights,
    };
    let mut integ = integrators::create(&s.integrator).unwrap();
    let mut log = Vec::new();
    integ.preprocess(&ctx, 0, &mut log).unwrap();
    assert!(integ.batches());
    let cancel = AtomicBool::new(true);
    let r = render(
        &ctx,
        integ.as_ref(),
        &RenderOptions {
            spp: 64,
            seed: 0,
            progress: false,
        },
        &cancel,
    );
    assert!(r.cancelled);
    assert_eq!(r.spp_done, 0);
    assert_eq!(r.stats, Stats::default());
}
