//! The direct integrator against closed-form answers.

mod common;

use common::*;
use glam::Vec3;
use std::f32::consts::PI;

use caustica::scene::{Bsdf, Emitter};

/// A diffuse plane z = 0 (albedo 0.5) under a point light of intensity I at
/// height h: L(x) = rho/pi * I cos(theta) / d^2 with cos(theta) = h/d. The
/// render has no Monte Carlo noise but the pixel jitter, so the pixel mean is
/// compared with the analytic value averaged over the same footprint by a
/// 16x16 midpoint rule.
#[test]
fn plane_under_point_light() {
    let (w, h) = (32, 32);
    let rho = 0.5f32;
    let light = Vec3::new(0.3, -0.2, 2.0);
    let intensity = 10.0f32;
    let cam = camera(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y, 40.0, w, h);
    let sc = scene(
        vec![shape(square(0.0, 0.0, 0.0, 10.0, false), 0, None)],
        vec![Bsdf::diffuse(Vec3::splat(rho))],
        vec![Emitter::Point {
            position: light,
            intensity: Vec3::splat(intensity),
        }],
        cam.clone(),
        w,
        h,
    );
    let analytic = |sx: f32, sy: f32| {
        let r = cam.generate_ray(sx, sy);
        let t = -r.o.z / r.d.z;
        let x = r.at(t);
        let d = light - x;
        let dist = d.length();
        rho / PI * intensity * (d.z / dist) / (dist * dist)
    };
    for backend in backends() {
        let (img, stats) = render_image(&sc, backend, 64, 1);
        assert_eq!(stats.nonfinite, 0);
        let mut worst = 0.0f32;
        for (x, y) in [(0, 0), (5, 17), (16, 16), (31, 31), (20, 3)] {
            let mut expect = 0.0f64;
            for k in 0..256 {
                let (i, j) = (k % 16, k / 16);
                expect += analytic(
                    (x as f32 + (i as f32 + 0.5) / 16.0) / w as f32,
                    (y as f32 + (j as f32 + 0.5) / 16.0) / h as f32,
                ) as f64;
            }
            let expect = (expect / 256.0) as f32;
            let got = img.get(x, y)[0];
            worst = worst.max(((got - expect) / expect).abs());
        }
        // The only randomness is the pixel position: L changes by under 2%
        // across one pixel here, so 64 jittered samples leave well under 0.1%
        // error; 0.5% still catches any wrong factor (pi, a cosine, 1/d^2).
        assert!(worst < 5e-3, "{backend:?}: worst relative error {worst}");
    }
}

/// Irradiance under the centre of a square emitter of radiance Le, side a, at
/// height h (a parallel unit-to-differential form factor, four corner
/// rectangles of side a/2; Howell's catalogue, case B-3):
/// E = 4 pi Le F(a/2h, a/2h), F(A,B) = 1/(2 pi) [A/sqrt(1+A^2) atan(B/sqrt(1+A^2))
///     + B/sqrt(1+B^2) atan(A/sqrt(1+B^2))].
fn square_light_irradiance(le: f64, a: f64, h: f64) -> f64 {
    let f = |x: f64, y: f64| {
        (x / (1.0 + x * x).sqrt() * (y / (1.0 + x * x).sqrt()).atan()
            + y / (1.0 + y * y).sqrt() * (x / (1.0 + y * y).sqrt()).atan())
            / (2.0 * std::f64::consts::PI)
    };
    let r = a / (2.0 * h);
    4.0 * std::f64::consts::PI * le * f(r, r)
}

/// A diffuse floor under a square area light facing down; a narrow camera
/// looks at the point right below the light's centre, so every pixel sees
/// nearly the same irradiance. The emitter is one-sided: flipping it to face
/// up must leave the floor black.
#[test]
fn plane_under_square_area_light() {
    let (w, h) = (8, 8);
    let (rho, le, a, height) = (0.8f32, 5.0f32, 1.0f32, 1.5f32);
    let cam = camera(Vec3::new(0.0, 0.0, 1.0), Vec3::ZERO, Vec3::Y, 0.2, w, h);
    let make = |down: bool| {
        scene(
            vec![
                shape(square(0.0, 0.0, 0.0, 10.0, false), 0, None),
                shape(square(0.0, 0.0, height, a / 2.0, down), 0, Some(0)),
            ],
            vec![Bsdf::diffuse(Vec3::splat(rho))],
            vec![Emitter::Area {
                shape: 1,
                radiance: Vec3::splat(le),
                texture: None,
            }],
            cam.clone(),
            w,
            h,
        )
    };
    let expect = rho as f64 / std::f64::consts::PI
        * square_light_irradiance(le as f64, a as f64, height as f64);
    for backend in backends() {
        let (img, stats) = render_image(&make(true), backend, 512, 3);
        assert_eq!(stats.nonfinite, 0);
        let m = img.mean()[0];
        // 64 pixels x 512 samples of area-sampled direct light: the estimator's
        // relative standard deviation per sample is about 0.3 here, so the
        // mean's is about 0.3/sqrt(32768) = 0.17%; 1% is six sigma.
        assert!(
            ((m - expect) / expect).abs() < 0.01,
            "{backend:?}: {m} vs {expect}"
        );
        let (img, _) = render_image(&make(false), backend, 16, 3);
        assert_eq!(
            img.mean()[0],
            0.0,
            "a one-sided emitter facing away lights nothing"
        );
    }
}
