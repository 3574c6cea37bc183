//! Phase functions: Mitsuba 3's `isotropic`, `hg` (Henyey and Greenstein
//! 1941, *Diffuse radiation in the galaxy*, ApJ 93; pbrt-v4 §11.3.1) and
//! `rayleigh` (unpolarised Rayleigh scattering, Chandrasekhar 1960,
//! *Radiative Transfer*, §I.17; Mitsuba 3's `rayleigh.cpp`).
//!
//! ```xml
//! <phase type="isotropic"/>
//! <phase type="hg">
//!     <float name="g" value="0.8"/>   <!-- mean cosine, in (-1, 1); Mitsuba's default 0.8 -->
//! </phase>
//! <phase type="rayleigh"/>            <!-- no parameters -->
//! ```
//!
//! Directions follow the surface convention of [`crate::scene::shape::Interaction`]:
//! `wo` points back along the ray that reached the scattering point (toward
//! the camera side), `wi` toward where the light comes from. The deflection
//! angle of the light is then `cos theta = -dot(wo, wi)`, and
//! `p(wo, wi) = (1 - g^2) / (4 pi (1 + g^2 + 2 g dot(wo, wi))^(3/2))`, as in
//! Mitsuba 3's `hg.cpp` and pbrt-v4: `g > 0` scatters forward. Rayleigh's
//! `p = 3 (1 + cos^2 theta) / (16 pi)` is symmetric in `cos theta`, so the
//! sign convention does not matter for it. All three are normalised over the
//! sphere and sampled exactly, so the sample weight `p / pdf` is 1.

use std::f32::consts::PI;

use glam::{Vec2, Vec3};

use crate::geometry::Frame;
use crate::sampling::warp;

/// A phase function.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Phase {
    /// Uniform over the sphere: `1 / (4 pi)`.
    #[default]
    Isotropic,
    /// Henyey-Greenstein with mean cosine `g`, `-1 < g < 1`.
    HenyeyGreenstein {
        /// Mean cosine of the deflection angle.
        g: f32,
    },
    /// Unpolarised Rayleigh scattering: `3 (1 + cos^2 theta) / (16 pi)`.
    Rayleigh,
}

/// A direction drawn from a phase function.
#[derive(Clone, Copy, Debug)]
pub struct PhaseSample {
    /// Unit direction toward the light (the next ray's direction).
    pub wi: Vec3,
    /// Solid-angle density of `wi` (equal to the phase function's value).
    pub pdf: f32,
    /// `p(wo, wi) / pdf`: 1, since both phase functions are sampled exactly.
    pub weight: f32,
}

/// `(1 - g^2) / (4 pi (1 + g^2 + 2 g c)^(3/2))` with `c = dot(wo, wi)`.
#[inline]
fn hg(g: f32, c: f32) -> f32 {
    let denom = (1.0 + g * g + 2.0 * g * c).max(f32::MIN_POSITIVE);
    (1.0 - g * g) / (4.0 * PI * denom * denom.sqrt())
}

/// `3 (1 + c^2) / (16 pi)`: Rayleigh's phase function at `c = cos theta`.
#[inline]
fn rayleigh(c: f32) -> f32 {
    3.0 / (16.0 * PI) * (1.0 + c * c)
}

/// The cosine whose Rayleigh CDF is `u`. The CDF over `c` in [-1, 1] is
/// `(3 c + c^3) / 8 + 1/2`, so `c` is the one real root of
/// `c^3 + 3 c - z = 0` with `z = 4 (2 u - 1)`; Cardano's formula gives it
/// as `cbrt(z/2 + sqrt(z^2/4 + 1)) + cbrt(z/2 - sqrt(z^2/4 + 1))` (the
/// discriminant is positive for every `z`, so there is no complex branch),
/// as Mitsuba 3's `rayleigh.cpp` samples it.
#[inline]
fn rayleigh_cos(u: f32) -> f32 {
    let h = 2.0 * (2.0 * u - 1.0);
    let r = (h * h + 1.0).sqrt();
    ((h + r).cbrt() + (h - r).cbrt()).clamp(-1.0, 1.0)
}

impl Phase {
    /// A Henyey-Greenstein phase function, or why `g` is refused (it must
    /// be finite and strictly inside (-1, 1)).
    pub fn hg(g: f64) -> Result<Phase, String> {
        if g.is_finite() && g > -1.0 && g < 1.0 && (g as f32).abs() < 1.0 {
            Ok(Phase::HenyeyGreenstein { g: g as f32 })
        } else {
            Err(format!(
                "the Henyey-Greenstein parameter g must lie strictly between -1 and 1, got {g}"
            ))
        }
    }

    /// The phase function's value for the pair (a density over `wi`).
    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> f32 {
        match *self {
            Phase::Isotropic => warp::UNIFORM_SPHERE_PDF,
            Phase::HenyeyGreenstein { g } => hg(g, wo.dot(wi).clamp(-1.0, 1.0)),
            Phase::Rayleigh => rayleigh(wo.dot(wi).clamp(-1.0, 1.0)),
        }
    }

    /// Density with which [`Phase::sample`] draws `wi` (equal to `eval`).
    #[inline]
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.eval(wo, wi)
    }

    /// Draw `wi` given `wo` from two uniform numbers.
    pub fn sample(&self, wo: Vec3, u: Vec2) -> PhaseSample {
        match *self {
            Phase::Isotropic => PhaseSample {
                wi: warp::square_to_uniform_sphere(u),
                pdf: warp::UNIFORM_SPHERE_PDF,
                weight: 1.0,
            },
            Phase::HenyeyGreenstein { g } => {
                // Cosine of the deflection from the propagation direction
                // -wo (pbrt-v4 SampleHenyeyGreenstein, inverted CDF).
                let cos = if g.abs() < 1e-3 {
                    1.0 - 2.0 * u.x
                } else {
                    let s = (1.0 - g * g) / (1.0 - g + 2.0 * g * u.x);
                    (1.0 + g * g - s * s) / (2.0 * g)
                }
                .clamp(-1.0, 1.0);
                PhaseSample {
                    wi: deflected(wo, cos, u.y),
                    pdf: hg(g, -cos),
                    weight: 1.0,
                }
            }
            Phase::Rayleigh => {
                let cos = rayleigh_cos(u.x);
                PhaseSample {
                    wi: deflected(wo, cos, u.y),
                    pdf: rayleigh(cos),
                    weight: 1.0,
                }
            }
        }
    }

    /// Mean cosine of the deflection (0 for isotropic).
    pub fn mean_cosine(&self) -> f32 {
        match *self {
            Phase::Isotropic => 0.0,
            Phase::HenyeyGreenstein { g } => g,
            Phase::Rayleigh => 0.0,
        }
    }
}

/// The unit direction at deflection cosine `cos` from the propagation
/// direction `-wo`, at azimuth `2 pi v` around it.
#[inline]
fn deflected(wo: Vec3, cos: f32, v: f32) -> Vec3 {
    let sin = (1.0 - cos * cos).max(0.0).sqrt();
    let phi = 2.0 * PI * v;
    Frame::from_normal(-wo)
        .to_world(Vec3::new(sin * phi.cos(), sin * phi.sin(), cos))
        .normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Integral of the phase function over the sphere by a midpoint rule in
    /// (cos theta, phi) around the axis -wo; and the mean cosine.
    fn moments(p: &Phase) -> (f64, f64) {
        let wo = Vec3::new(0.3, -0.5, 0.81).normalize();
        let f = Frame::from_normal(-wo);
        let (n, m) = (4000, 8);
        let (mut s0, mut s1) = (0.0f64, 0.0f64);
        for i in 0..n {
            let c = -1.0 + (i as f32 + 0.5) * 2.0 / n as f32;
            for j in 0..m {
                let phi = (j as f32 + 0.5) * 2.0 * PI / m as f32;
                let s = (1.0 - c * c).sqrt();
                let wi = f.to_world(Vec3::new(s * phi.cos(), s * phi.sin(), c));
                let v = p.eval(wo, wi) as f64 * (2.0 / n as f64) * (2.0 * PI as f64 / m as f64);
                s0 += v;
                s1 += v * c as f64;
            }
        }
        (s0, s1)
    }

    #[test]
    fn normalised_with_the_mean_cosine_g() {
        // Midpoint rule with 4000 cos-steps: error ~ (1/4000)^2 times the
        // curvature, which for g = 0.9 (peak 1.9e1/(4 pi (0.01)^1.5)) stays
        // well under 1e-3.
        for g in [-0.9f32, -0.3, 0.0, 0.5, 0.9] {
            let (s0, s1) = moments(&Phase::HenyeyGreenstein { g });
            assert!((s0 - 1.0).abs() < 1e-3, "g={g}: integral {s0}");
            assert!((s1 - g as f64).abs() < 2e-3, "g={g}: mean cosine {s1}");
        }
        let (s0, s1) = moments(&Phase::Isotropic);
        assert!((s0 - 1.0).abs() < 1e-5 && s1.abs() < 1e-5);
    }

    #[test]
    fn samples_follow_the_density() {
        // Mean cosine of sampled deflections against g: 20000 samples, the
        // standard deviation of a cosine is at most 1, so 5 sigma < 0.036.
        let wo = Vec3::new(0.0, 0.6, 0.8);
        for g in [-0.7f32, 0.0, 0.4, 0.95] {
            let p = Phase::HenyeyGreenstein { g };
            let n = 20000;
            let mut mean = 0.0f64;
            for i in 0..n {
                let u = Vec2::new(
                    (i as f32 + 0.5) / n as f32,
                    ((i as u64 * 7919) % n as u64) as f32 / n as f32,
                );
                let s = p.sample(wo, u);
                assert!((s.pdf - p.eval(wo, s.wi)).abs() <= 1e-3 * s.pdf.max(1.0));
                mean += -wo.dot(s.wi) as f64;
            }
            mean /= n as f64;
            assert!((mean - g as f64).abs() < 0.036, "g={g}: {mean}");
        }
    }

    #[test]
    fn rayleigh_is_normalised_and_sampled_by_its_cdf() {
        // Normalisation and mean cosine 0 by the same midpoint rule (the
        // integrand is a quadratic in c: the rule's error is ~1/n^2 = 6e-8).
        let (s0, s1) = moments(&Phase::Rayleigh);
        assert!((s0 - 1.0).abs() < 1e-5, "integral {s0}");
        assert!(s1.abs() < 1e-5, "mean cosine {s1}");
        // The inverted CDF against the exact CDF (3c + c^3)/8 + 1/2 at 2001
        // points: f32 cube roots of arguments in [0.24, 4.3] are good to a
        // few ulp, and the cancellation in A + B near c = 0 costs at most
        // |A| ulp(1) ~ 2e-7 in c, so 1e-5 leaves a margin of 50.
        for i in 0..=2000 {
            let u = i as f32 / 2000.0;
            let c = rayleigh_cos(u) as f64;
            let cdf = (3.0 * c + c * c * c) / 8.0 + 0.5;
            assert!((cdf - u as f64).abs() < 1e-5, "u={u}: c={c}, cdf {cdf}");
        }
        // Sampled directions: pdf equals eval, and E[cos^2] = 2/5 (the
        // density's second moment: (3/8) int (c^2 + c^4) dc = 2/5); the
        // stratified u makes the error of the mean far below the i.i.d.
        // bound 5 sqrt(Var(c^2) / n) = 5 * 0.32 / 141 = 0.011.
        let wo = Vec3::new(0.6, 0.0, -0.8);
        let p = Phase::Rayleigh;
        let n = 20000;
        let mut m2 = 0.0f64;
        for i in 0..n {
            let u = Vec2::new(
                (i as f32 + 0.5) / n as f32,
                ((i as u64 * 7919) % n as u64) as f32 / n as f32,
            );
            let s = p.sample(wo, u);
            assert!((s.wi.length() - 1.0).abs() < 1e-5);
            assert!((s.pdf - p.eval(wo, s.wi)).abs() <= 1e-4 * s.pdf);
            let c = -wo.dot(s.wi) as f64;
            m2 += c * c;
        }
        m2 /= n as f64;
        assert!((m2 - 0.4).abs() < 0.011, "E[cos^2] {m2}");
    }

    #[test]
    fn g_outside_the_open_interval_is_refused() {
        for g in [1.0, -1.0, 1.5, f64::NAN, f64::INFINITY, 0.99999999999] {
            assert!(Phase::hg(g).is_err(), "{g}");
        }
        assert!(Phase::hg(0.999).is_ok());
    }
}
