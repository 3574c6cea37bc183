//! Warps from the unit square to points and directions, with their densities
//! (pbrt-v4 §A.5; Shirley and Chiu 1997 for the concentric disk).

use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, PI};

/// Concentric map of the unit square to the unit disk (Shirley and Chiu 1997).
#[inline]
pub fn square_to_disk_concentric(u: Vec2) -> Vec2 {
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
    fn triangle_samples_stay_inside() {
        for i in 0..10_000 {
            let mut sm = Sampler::new(4, i, 0);
            let b = square_to_triangle(sm.next_2d());
            assert!(b.x >= 0.0 && b.y >= 0.0 && b.x + b.y <= 1.0 + 1e-6);
        }
    }
}
