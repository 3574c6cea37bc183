//! [`SphericalTriangle`]: its solid angle against Van Oosterom and
//! Strackee's formula in f64, its samples inside the triangle, its map
//! area-preserving (the sub-triangle of the first coordinate exactly, and
//! a chi-square test of the whole map), over lights of 1e-4 to 1e5 scene
//! units, far, grazing, slivers and near-hemispheres.

use glam::{DVec3, Vec2, Vec3};

use super::*;
use crate::sampling::Sampler;

/// Solid angle of a triangle seen from the origin, in f64 (Van Oosterom and
/// Strackee 1983).
fn omega64(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    let det = a.dot(b.cross(c));
    let den = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    2.0 * det.abs().atan2(den)
}

/// Barycentrics `(b0, b1, b2)` of the ray from the origin along `w` in the
/// plane of `p`, in f64 (Cramer's rule; not clamped).
fn bary64(w: DVec3, p: [DVec3; 3]) -> [f64; 3] {
    let e1 = p[1] - p[0];
    let e2 = p[2] - p[0];
    let s1 = w.cross(e2);
    let inv = 1.0 / s1.dot(e1);
    let s = -p[0];
    let b1 = s.dot(s1) * inv;
    let b2 = w.dot(s.cross(e1)) * inv;
    [1.0 - b1 - b2, b1, b2]
}

/// The test triangles (seen from the origin), with names: scale, then
/// shape and distance.
fn triangles() -> Vec<(&'static str, [Vec3; 3])> {
    let base = |s: f32, d: f32, r: f32| -> [Vec3; 3] {
        // A triangle of circumradius r around (0.3, -0.2, 1) * d, tilted.
        let c = Vec3::new(0.3, -0.2, 1.0) * d;
        let u = Vec3::new(1.0, 0.2, 0.1).normalize();
        let v = Vec3::new(-0.1, 1.0, 0.3).normalize();
        [
            (c + r * u) * s,
            (c + r * (-0.5 * u + 0.8 * v)) * s,
            (c + r * (-0.4 * u - 0.9 * v)) * s,
        ]
    };
    let mut t = Vec::new();
    for (name, s) in [("1e-4", 1e-4f32), ("1", 1.0), ("1e5", 1e5)] {
        t.push((name, base(s, 1.0, 0.5)));
    }
    t.push(("small, near the lower limit", base(1.0, 30.0, 0.6)));
    t.push(("medium", base(1.0, 2.0, 0.5)));
    t.push(("large", base(1.0, 0.3, 2.0)));
    t.push(("nearly a hemisphere", base(1.0, 0.1, 3.0)));
    t.push((
        "sliver",
        [
            Vec3::new(-1.0, 0.0, 1.0),
            Vec3::new(1.0, 0.02, 1.0),
            Vec3::new(1.0, 0.04, 1.2),
        ],
    ));
    t.push((
        "grazing",
        [
            Vec3::new(-0.5, 0.01, 1.0),
            Vec3::new(0.5, 0.01, 1.0),
            Vec3::new(0.0, 0.05, 3.0),
        ],
    ));
    t.push((
        "clockwise",
        [
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(0.0, 0.5, 1.0),
            Vec3::new(0.5, 0.0, 1.0),
        ],
    ));
    t
}

fn sph(p: [Vec3; 3]) -> SphericalTriangle {
    SphericalTriangle::new(p[0], p[1], p[2], (p[1] - p[0]).cross(p[2] - p[0])).unwrap()
}

#[test]
fn solid_angle_is_van_oosterom_strackee_in_f64() {
    // The octant: exactly pi/2.
    let o = sph([Vec3::X, Vec3::Y, Vec3::Z]).solid_angle;
    assert!(
        (o as f64 / std::f64::consts::FRAC_PI_2 - 1.0).abs() < 2.4e-7,
        "{o}"
    );
    // Every test triangle: the f32 formula against the same vertices in
    // f64, relative error 1e-6 (a few ulps: measured 1.6e-7 at most; the
    // inputs are the same f32 numbers, so only the formula's rounding counts).
    for (name, p) in triangles() {
        let st = sph(p);
        let r = omega64(p[0].as_dvec3(), p[1].as_dvec3(), p[2].as_dvec3());
        let e = (st.solid_angle as f64 / r - 1.0).abs();
        eprintln!("solid angle {name}: {r:e} sr, relative error {e:e}");
        assert!(e < 1e-6, "{name}: {} vs {r}: {e:e}", st.solid_angle);
        assert!(st.triple != 0.0, "{name}");
    }
    // Scale invariance: 1e-4, 1 and 1e5 units give the same solid angle to
    // 1e-6 (each to its f64 value).
    let t = triangles();
    let (a, b, c) = (sph(t[0].1), sph(t[1].1), sph(t[2].1));
    assert!((a.solid_angle / b.solid_angle - 1.0).abs() < 1e-6);
    assert!((c.solid_angle / b.solid_angle - 1.0).abs() < 1e-6);
}

/// Each sampled direction meets the triangle: its f64 barycentrics are at
/// least `-1e-5` (the f32 direction's rounding, a few 1e-7 rad, over the
/// triangle's angular size; measured -2.3e-6 at worst, nearly a
/// hemisphere, and -7.8e-7 at 4.1e-4 sr), and it
/// is a unit vector.
#[test]
fn samples_lie_in_the_triangle() {
    for (name, p) in triangles() {
        let st = sph(p);
        let p64 = p.map(|v| v.as_dvec3());
        let mut worst = 0.0f64;
        for i in 0..20_000 {
            let mut s = Sampler::new(21, i, 0);
            let w = st.sample(s.next_2d()).expect(name);
            assert!((w.length() - 1.0).abs() < 1e-6, "{name}: {w}");
            let b = bary64(w.as_dvec3(), p64);
            worst = worst.min(b[0].min(b[1]).min(b[2]));
        }
        // The corners of the square go to the vertices and edges.
        for u in [Vec2::ZERO, Vec2::X, Vec2::Y, Vec2::ONE] {
            let b = bary64(st.sample(u).unwrap().as_dvec3(), p64);
            worst = worst.min(b[0].min(b[1]).min(b[2]));
        }
        eprintln!(
            "inside {name}: {:e} sr, lowest barycentric {worst:e}",
            st.solid_angle
        );
        assert!(worst > -1e-5, "{name}: barycentric {worst:e}");
    }
}

/// The first coordinate fixes the sub-triangle `(a, b, c')`, `c' =
/// sample(u.x, 1)`, of solid angle `u.x Omega`: Arvo's construction, in
/// f64 of the f32 result. Relative to `Omega`, measured 2.2e-6 at most
/// (nearly a hemisphere; 1.1e-6 at 4.1e-4 sr, near the lower limit); the
/// bound 1e-4 is what a 1e-4 bias of the map would leave.
#[test]
fn first_coordinate_sets_the_sub_triangle_area() {
    for (name, p) in triangles() {
        let st = sph(p);
        let (a, b) = (st.a.as_dvec3(), st.b.as_dvec3());
        let mut worst = 0.0f64;
        for k in 1..=64 {
            let ux = k as f32 / 64.0;
            let cp = st.sample(Vec2::new(ux, 1.0)).unwrap().as_dvec3();
            let o = omega64(a, b, cp);
            worst = worst.max((o / st.solid_angle as f64 - ux as f64).abs());
        }
        eprintln!(
            "sub-triangle {name}: {:e} sr, error {worst:e}",
            st.solid_angle
        );
        assert!(worst < 1e-4, "{name}: {worst:e}");
    }
}

/// The map is uniform over the solid angle: the planar triangle cut into
/// the 64 triangles of an 8 x 8 barycentric grid, each with the f64 share
/// of the solid angle it subtends, against 64k samples' counts (chi-square
/// with 63 degrees of freedom: mean 63, standard deviation 11.2; the bound
/// 130 is six standard deviations, so a fixed sample stream that passes
/// once passes always, and a density off by 3% in a bin fails).
#[test]
fn map_is_uniform_in_solid_angle() {
    const N: usize = 8;
    for (name, p) in triangles() {
        let st = sph(p);
        let p64 = p.map(|v| v.as_dvec3());
        let at = |i: usize, j: usize| {
            let (b1, b2) = (i as f64 / N as f64, j as f64 / N as f64);
            p64[0] * (1.0 - b1 - b2) + p64[1] * b1 + p64[2] * b2
        };
        // Bin (i, j, upper): i + j < N (lower) or i + j < N - 1 (upper).
        let mut expected = Vec::new();
        let mut index = std::collections::HashMap::new();
        for i in 0..N {
            for j in 0..N - i {
                index.insert((i, j, false), expected.len());
                expected.push(omega64(at(i, j), at(i + 1, j), at(i, j + 1)));
                if i + j + 1 < N {
                    index.insert((i, j, true), expected.len());
                    expected.push(omega64(at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)));
                }
            }
        }
        assert_eq!(expected.len(), N * N);
        let total: f64 = expected.iter().sum();
        let n = 65_536usize;
        let mut count = vec![0usize; N * N];
        for k in 0..n {
            let mut s = Sampler::new(22, k as u64, 0);
            let w = st.sample(s.next_2d()).unwrap();
            let b = bary64(w.as_dvec3(), p64);
            let (x, y) = (
                (b[1].clamp(0.0, 1.0) * N as f64).min(N as f64 - 1e-9),
                (b[2].clamp(0.0, 1.0) * N as f64).min(N as f64 - 1e-9),
            );
            let (i, j) = (x as usize, y as usize);
            let (i, j) = if i + j >= N { (i, N - 1 - i) } else { (i, j) };
            let upper = x - i as f64 + y - j as f64 > 1.0 && i + j + 1 < N;
            count[index[&(i, j, upper)]] += 1;
        }
        let chi2: f64 = count
            .iter()
            .zip(&expected)
            .map(|(&c, &e)| {
                let m = n as f64 * e / total;
                (c as f64 - m).powi(2) / m
            })
            .sum();
        eprintln!("chi-square {name}: {chi2:.1}");
        assert!(chi2 < 130.0, "{name}: chi-square {chi2}");
    }
}

/// The thresholds: a 1 x 1 light at 1e5 units subtends ~1e-10 sr (below
/// [`MIN_SPHERICAL_TRIANGLE`]: the light code samples it by area), and the
/// f32 solid angle there is still right to 1e-3 (the triple product from
/// the exact edges keeps its digits), so the choice of strategy is made on
/// a meaningful number.
#[test]
fn far_lights_are_below_the_threshold() {
    let d = 1e5f32;
    let p = [
        Vec3::new(0.0, 0.0, d),
        Vec3::new(1.0, 0.0, d),
        Vec3::new(0.0, 1.0, d),
    ];
    let st = sph(p);
    let r = omega64(p[0].as_dvec3(), p[1].as_dvec3(), p[2].as_dvec3());
    assert!(st.solid_angle < MIN_SPHERICAL_TRIANGLE);
    assert!(
        (st.solid_angle as f64 / r - 1.0).abs() < 1e-3,
        "{} {r}",
        st.solid_angle
    );
}
