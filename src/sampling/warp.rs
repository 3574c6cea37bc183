//! Warps from the unit square to points and directions, with their densities
//! (pbrt-v4 §A.5; Shirley and Chiu 1997 for the concentric disk).

use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, PI};

/// `(sin a, cos a)` for `|a| <= pi/4`, the only angles the concentric map
/// needs, by their Taylor polynomials to `a^9` and `a^8` in Horner form
/// (plain multiplies and adds: no libm call, and no FMA, which this build's
/// baseline x86-64 lacks). On `|a| <= pi/4` the truncation error is below
/// `(pi/4)^11 / 11! = 1.8e-9` (sine) and `(pi/4)^10 / 10! = 2.5e-8` (cosine),
/// under the f32 rounding of the evaluation; the whole error measured over
/// 2^21 angles is 6.0e-8 (sine) and 6.6e-8 (cosine) absolute, about half an
/// ulp of 1, and `warp::tests::quarter_sin_cos_error_bound` asserts one ulp
/// (1.2e-7), libm `sincosf`'s own bound. Mitsuba 3 evaluates its `sincos` by polynomial too.
#[inline(always)]
pub fn sin_cos_quarter(a: f32) -> (f32, f32) {
    let a2 = a * a;
    let s = a
        * (1.0
            + a2 * (-1.0 / 6.0
                + a2 * (1.0 / 120.0 + a2 * (-1.0 / 5040.0 + a2 * (1.0 / 362_880.0)))));
    let c = 1.0
        + a2 * (-0.5
            + a2 * (1.0 / 24.0
                + a2 * (-1.0 / 720.0 + a2 * (1.0 / 40_320.0 + a2 * (-1.0 / 3_628_800.0)))));
    (s, c)
}

/// Concentric map of the unit square to the unit disk (Shirley and Chiu 1997).
/// The angle is `(pi/4) t` with `|t| <= 1` in either octant pair, so its sine
/// and cosine come from [`sin_cos_quarter`]; the second case's `pi/2 - a`
/// swaps them.
#[inline]
pub fn square_to_disk_concentric(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o.x == 0.0 && o.y == 0.0 {
        return Vec2::ZERO;
    }
    if o.x.abs() > o.y.abs() {
        let (s, c) = sin_cos_quarter((PI / 4.0) * (o.y / o.x));
        o.x * Vec2::new(c, s)
    } else {
        let (s, c) = sin_cos_quarter((PI / 4.0) * (o.x / o.y));
        o.y * Vec2::new(s, c)
    }
}

/// Cosine-weighted direction on the +z hemisphere (Malley's method); density
/// `cos(theta) / pi` per steradian. This is the seed's "diffuse direction".
#[inline]
pub fn square_to_cosine_hemisphere(u: Vec2) -> Vec3 {
    let d = square_to_disk_concentric(u);
    let z = (1.0 - d.x * d.x - d.y * d.y).max(0.0).sqrt();
    Vec3::new(d.x, d.y, z)
}

/// Density of [`square_to_cosine_hemisphere`].
#[inline]
pub fn cosine_hemisphere_pdf(cos_theta: f32) -> f32 {
    cos_theta.max(0.0) * FRAC_1_PI
}

/// Uniform direction on the unit sphere; density `1 / (4 pi)`.
#[inline]
pub fn square_to_uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// Density of [`square_to_uniform_sphere`].
pub const UNIFORM_SPHERE_PDF: f32 = 0.25 * FRAC_1_PI;

/// Uniform barycentrics `(b1, b2)` on a triangle (the square-root
/// parameterisation, Osada et al. 2002): `p = (1-b1-b2) p0 + b1 p1 + b2 p2`.
#[inline]
pub fn square_to_triangle(u: Vec2) -> Vec2 {
    let su = u.x.sqrt();
    Vec2::new(1.0 - su, u.y * su)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Sampler;

    #[test]
    fn cosine_hemisphere_mean_cosine() {
        // E[cos theta] under cos/pi is 2/3; 100k samples give a standard error
        // of about 7e-4 (var of cos = 1/2 - 4/9 = 1/18); allow 5 sigma.
        let n = 100_000;
        let mut s = 0.0f64;
        for i in 0..n {
            let mut sm = Sampler::new(3, i, 0);
            let d = square_to_cosine_hemisphere(sm.next_2d());
            assert!((d.length() - 1.0).abs() < 1e-5 && d.z >= 0.0);
            s += d.z as f64;
        }
        assert!((s / n as f64 - 2.0 / 3.0).abs() < 3.7e-3);
    }

    #[test]
    fn quarter_sin_cos_error_bound() {
        // Against f64 sin/cos of the same f32 angle, over 2^21 + 1 angles
        // spanning [-pi/4, pi/4] (both ends included). Measured: 6.0e-8
        // (sine), 6.6e-8 (cosine), 8.4e-8 (radius); the bound 1.2e-7 is one
        // ulp of 1.0 (f32::EPSILON), libm sincosf's own: the polynomial's
        // truncation (< 2.5e-8) plus the f32 rounding of its ~10
        // operations. Also the radius: |(s, c)| - 1 within the same
        // bound, so the disk points stay in the disk.
        let n = 1 << 21;
        let (mut es, mut ec, mut er) = (0.0f64, 0.0f64, 0.0f64);
        for k in 0..=n {
            let a = (PI / 4.0) * (2.0 * k as f32 / n as f32 - 1.0);
            let (s, c) = sin_cos_quarter(a);
            let (s64, c64) = (a as f64).sin_cos();
            es = es.max((s as f64 - s64).abs());
            ec = ec.max((c as f64 - c64).abs());
            er = er.max(((s as f64).hypot(c as f64) - 1.0).abs());
        }
        assert!(
            es <= 1.2e-7 && ec <= 1.2e-7 && er <= 1.2e-7,
            "{es:e} {ec:e} {er:e}"
        );
    }

    #[test]
    fn concentric_map_is_libms_to_a_few_ulps() {
        // The map as it was with libm's sin/cos: every point within 4e-7,
        // the sum of the polynomial's bound (1.2e-7), libm's (1 ulp,
        // <= 1.2e-7) and the rounding of the old `pi/2 - a` (half an ulp
        // of pi/2, 1.2e-7), each times the radius <= 1. So a direction
        // moves by at most ~4e-7 rad: the same estimator, not the same
        // bits.
        let libm = |u: Vec2| {
            let o = 2.0 * u - Vec2::ONE;
            if o.x == 0.0 && o.y == 0.0 {
                return Vec2::ZERO;
            }
            let (r, theta) = if o.x.abs() > o.y.abs() {
                (o.x, (PI / 4.0) * (o.y / o.x))
            } else {
                (o.y, PI / 2.0 - (PI / 4.0) * (o.x / o.y))
            };
            r * Vec2::new(theta.cos(), theta.sin())
        };
        let mut worst = 0.0f32;
        for i in 0..200_000 {
            let mut sm = Sampler::new(5, i, 0);
            let u = sm.next_2d();
            let (a, b) = (square_to_disk_concentric(u), libm(u));
            worst = worst.max((a - b).abs().max_element());
            assert!(a.length() <= 1.0 + 1.2e-7, "{u} -> {a}");
        }
        for u in [
            Vec2::ZERO,
            Vec2::splat(0.5),
            Vec2::new(0.5, 0.0),
            Vec2::new(0.0, 0.5),
        ] {
            assert!((square_to_disk_concentric(u) - libm(u)).abs().max_element() <= 4e-7);
        }
        assert!(worst <= 4e-7, "{worst:e}");
    }

    #[test]
    fn triangle_samples_stay_inside() {
        for i in 0..10_000 {
            let mut sm = Sampler::new(4, i, 0);
            let b = square_to_triangle(sm.next_2d());
            assert!(b.x >= 0.0 && b.y >= 0.0 && b.x + b.y <= 1.0 + 1e-6);
        }
    }
}
