//! Textured area emitters (branch `loader5`): Mitsuba's
//! `<emitter type="area"><texture name="radiance" .../></emitter>`, as
//! `tests/scenes/various_emitters/test_various_emitters_ptracer.xml` of
//! Mitsuba's data writes it.
//!
//! - Light samples of a textured emitter estimate the irradiance that a
//!   brute-force quadrature of the emitter's texture gives (a mesh and an
//!   analytic sphere, which is sampled in its cone).
//! - Photons from a textured emitter carry its flux, `pi * int L dA`.
//! - A 48x48 render against Mitsuba 3.9.1 (`tests/reference/textured_area/`,
//!   made by the `make_reference.py` there), by 8x8 tile.
//! - What is refused names its line.

#![allow(clippy::needless_range_loop)] // per-channel sums over [f64; 3]

mod common;

use std::path::Path;

use caustica::film::read_image;
use caustica::geometry::{Frame, SurfacePoint};
use caustica::sampling::Sampler;
use caustica::scene::light::{Lights, NoSample};
use caustica::scene::load_scene_str;
use caustica::scene::shape::Interaction;
use glam::{Vec2, Vec3};

fn scene(body: &str) -> String {
    format!("<scene version=\"3.0.0\">\n{body}\n</scene>")
}

/// Checkerboard colours of the emitters below.
const C0: [f32; 3] = [1.0, 0.6, 0.15];
const C1: [f32; 3] = [0.05, 0.2, 0.9];

fn checker(scale: (f32, f32)) -> String {
    format!(
        r#"<texture type="checkerboard" name="radiance">
            <rgb name="color0" value="{}, {}, {}"/><rgb name="color1" value="{}, {}, {}"/>
            <transform name="to_uv"><scale x="{}" y="{}"/></transform></texture>"#,
        C0[0], C0[1], C0[2], C1[0], C1[1], C1[2], scale.0, scale.1
    )
}

/// Mitsuba's checkerboard at `uv` (color0 where frac(u) and frac(v) are on
/// the same side of 1/2), after `to_uv`'s scale.
fn checker_at(uv: Vec2, scale: (f32, f32)) -> Vec3 {
    let (u, v) = (uv.x * scale.0, uv.y * scale.1);
    if (u - u.floor() > 0.5) == (v - v.floor() > 0.5) {
        Vec3::from(C0)
    } else {
        Vec3::from(C1)
    }
}

fn receiver(p: Vec3, n: Vec3) -> Interaction {
    Interaction {
        point: SurfacePoint {
            p,
            p_error: Vec3::ZERO,
            n,
        },
        shading: Frame::from_normal(n),
        uv: Vec2::ZERO,
        dp_du: Vec3::X,
        dp_dv: Vec3::Y,
        wo: n,
        shape: 0,
        prim: 0,
        bary: Vec2::ZERO,
    }
}

/// Mean and standard error of the light-sampling estimate of the
/// irradiance at `it`, per channel, from `n` samples.
fn irradiance_mc(xml: &str, it: &Interaction, n: u64) -> ([f64; 3], [f64; 3]) {
    let sc = load_scene_str(xml, Path::new("."), &[]).unwrap();
    let lights = Lights::new(&sc);
    let (mut s1, mut s2) = ([0.0f64; 3], [0.0f64; 3]);
    for i in 0..n {
        let mut s = Sampler::new(5, i, 0);
        let (c, u, e) = (s.next_1d(), s.next_2d(), s.next_1d());
        let v = match lights.sample(&sc, it, c, u, e) {
            Ok(ls) => ls.weight * ls.wi.dot(it.point.n).max(0.0),
            Err(NoSample::Dark) => Vec3::ZERO,
            Err(NoSample::Guarded) => panic!("guarded sample"),
        };
        for k in 0..3 {
            s1[k] += v[k] as f64;
            s2[k] += (v[k] as f64).powi(2);
        }
    }
    let m = s1.map(|x| x / n as f64);
    let se = std::array::from_fn(|k| ((s2[k] / n as f64 - m[k] * m[k]) / n as f64).sqrt());
    (m, se)
}

/// Irradiance at `it` from `L(q)` on a surface given by a parameterisation
/// `q(a, b)` over `[0,1]^2` with normal `n(a, b)` and area element `dA(a,
/// b)`, by the midpoint rule on a `k x k` grid.
fn irradiance_quadrature(
    it: &Interaction,
    k: usize,
    at: impl Fn(f64, f64) -> (Vec3, Vec3, f64, Vec3),
) -> [f64; 3] {
    let mut e = [0.0f64; 3];
    for i in 0..k {
        for j in 0..k {
            let (a, b) = ((i as f64 + 0.5) / k as f64, (j as f64 + 0.5) / k as f64);
            let (q, n, da, l) = at(a, b);
            let d = (q - it.point.p).as_dvec3();
            let d2 = d.length_squared();
            let w = d / d2.sqrt();
            let cos_r = w.dot(it.point.n.as_dvec3());
            let cos_l = -w.dot(n.as_dvec3());
            if cos_r > 0.0 && cos_l > 0.0 {
                let g = cos_r * cos_l / d2 * da / (k * k) as f64;
                for c in 0..3 {
                    e[c] += l[c] as f64 * g;
                }
            }
        }
    }
    e
}

fn assert_within(name: &str, mc: ([f64; 3], [f64; 3]), exact: [f64; 3]) {
    for c in 0..3 {
        // 5 standard errors of 400k samples (a false alarm once in 1.7
        // million per channel), plus 1e-4 relative for the quadrature's
        // error on the checker edges (a 1000^2 midpoint grid over
        // 4 x 4 squares: the squares' edges cut about 1/125 of the cells,
        // each wrong by at most half its weight, and the errors cancel in
        // pairs to far below that).
        let tol = 5.0 * mc.1[c] + 1e-4 * exact[c];
        assert!(
            (mc.0[c] - exact[c]).abs() <= tol,
            "{name} channel {c}: light samples {} +- {} vs quadrature {}",
            mc.0[c],
            mc.1[c],
            exact[c]
        );
    }
}

#[test]
fn light_samples_of_a_textured_rectangle_give_its_irradiance() {
    // Rectangle [-1,1]^2 at z = 1 facing down (rotated 180 degrees about
    // x: uv (0,0) at object (-1,-1) -> world (-1, 1)); the receiver at the
    // origin off-centre, facing up and tilted.
    let scale = (2.0, 2.0);
    let xml = scene(&format!(
        r#"<shape type="rectangle">
            <transform name="to_world"><rotate x="1" angle="180"/><translate value="0 0 1"/></transform>
            <emitter type="area">{}</emitter></shape>"#,
        checker(scale)
    ));
    let it = receiver(
        Vec3::new(0.3, -0.2, 0.0),
        Vec3::new(0.2, 0.1, 1.0).normalize(),
    );
    let exact = irradiance_quadrature(&it, 1000, |a, b| {
        // Object (x, y) = (2a - 1, 2b - 1), uv (a, b); world (x, -y, 1).
        let q = Vec3::new(2.0 * a as f32 - 1.0, -(2.0 * b as f32 - 1.0), 1.0);
        (
            q,
            -Vec3::Z,
            4.0,
            checker_at(Vec2::new(a as f32, b as f32), scale),
        )
    });
    assert_within("rectangle", irradiance_mc(&xml, &it, 400_000), exact);
}

#[test]
fn light_samples_of_a_textured_sphere_give_its_irradiance() {
    // Sphere of radius 0.5 at (0, 0, 2) seen from below (cone sampling);
    // Mitsuba's sphere uv: u = phi / 2pi, v = theta / pi about +z.
    let scale = (4.0, 2.0);
    let (c, r) = (Vec3::new(0.0, 0.0, 2.0), 0.5f32);
    let xml = scene(&format!(
        r#"<shape type="sphere"><point name="center" value="0, 0, 2"/><float name="radius" value="0.5"/>
            <emitter type="area">{}</emitter></shape>"#,
        checker(scale)
    ));
    let it = receiver(Vec3::new(0.4, 0.1, 0.0), Vec3::Z);
    let exact = irradiance_quadrature(&it, 1000, |a, b| {
        let (phi, theta) = (2.0 * std::f64::consts::PI * a, std::f64::consts::PI * b);
        let n = Vec3::new(
            (theta.sin() * phi.cos()) as f32,
            (theta.sin() * phi.sin()) as f32,
            theta.cos() as f32,
        );
        let da = 2.0 * std::f64::consts::PI * std::f64::consts::PI * theta.sin() * (r * r) as f64;
        (
            c + n * r,
            n,
            da,
            checker_at(Vec2::new(a as f32, b as f32), scale),
        )
    });
    assert_within("sphere", irradiance_mc(&xml, &it, 400_000), exact);
}

#[test]
fn photons_from_a_textured_emitter_carry_its_flux() {
    // Flux of a one-sided Lambertian emitter: pi * int L dA; on the 2 x 2
    // rectangle with a 4 x 4 checkerboard, pi * 4 * (C0 + C1) / 2. Each
    // photon's power is pi A L(x) at a uniform x: two values, so the mean
    // of n = 200k has a known spread; 5 standard errors.
    let xml = scene(&format!(
        r#"<shape type="rectangle"><emitter type="area">{}</emitter></shape>"#,
        checker((2.0, 2.0))
    ));
    let sc = load_scene_str(&xml, Path::new("."), &[]).unwrap();
    let lights = Lights::new(&sc);
    let n = 200_000u64;
    let mut sum = [0.0f64; 3];
    for i in 0..n {
        let mut s = Sampler::new(9, i, 0);
        let (c, p, d, e) = (s.next_1d(), s.next_2d(), s.next_2d(), s.next_1d());
        let em = lights.sample_emission(&sc, c, p, d, e).unwrap();
        assert!(em.ray.d.z > 0.0, "photon leaves the back side");
        assert_eq!(em.power, em.radiance * (std::f32::consts::PI * 4.0));
        for k in 0..3 {
            sum[k] += em.power[k] as f64;
        }
    }
    for k in 0..3 {
        let (a, b) = (C0[k] as f64, C1[k] as f64);
        let pa = std::f64::consts::PI * 4.0;
        let want = pa * (a + b) / 2.0;
        let se = pa * (a - b).abs() / 2.0 / (n as f64).sqrt();
        let got = sum[k] / n as f64;
        assert!(
            (got - want).abs() <= 5.0 * se + 1e-6 * want,
            "channel {k}: {got} vs {want} (se {se})"
        );
    }
}

#[test]
fn textured_emitters_match_mitsuba_by_tile() {
    let reference = read_image(Path::new(
        "tests/reference/textured_area/textured-mitsuba-48.exr",
    ))
    .unwrap();
    let render = |seed| {
        let sc = caustica::scene::load_scene(
            Path::new("tests/reference/textured_area/scene.xml"),
            &[("res".to_string(), "48".to_string())],
        )
        .unwrap();
        common::render_image(
            &sc,
            caustica::accel::Backend::default_available(),
            256,
            seed,
        )
        .0
    };
    let (a, b) = (render(1), render(2));
    let worst = common::assert_tiles_match("textured_area", &a, &b, &reference);
    eprintln!("textured_area: worst tile error / tolerance: {worst}");
}

#[test]
fn a_textured_emitter_where_its_uv_would_differ_is_refused_at_its_line() {
    let xml = scene(&format!(
        r#"<shape type="sphere">
            <transform name="to_world"><rotate x="1" angle="30"/></transform>
            <emitter type="area">{}</emitter></shape>"#,
        checker((1.0, 1.0))
    ));
    let e = load_scene_str(&xml, Path::new("."), &[])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(":4:") && e.contains("rotated") && e.contains("textured area emitter"),
        "{e}"
    );
    let xml = scene(
        r#"<shape type="rectangle"><emitter type="area">
            <rgb name="radiance" value="1"/><bsdf type="diffuse"/></emitter></shape>"#,
    );
    let e = load_scene_str(&xml, Path::new("."), &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains(":3:") && e.contains("does not take"), "{e}");
}
