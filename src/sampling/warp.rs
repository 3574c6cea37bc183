//! Warps from the unit square to points and directions, with their densities
//! (pbrt-v4 §A.5; Shirley and Chiu 1997 for the concentric disk; Arvo 1995
//! for spherical triangles).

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

/// `(sin 2 pi u, cos 2 pi u)` without a libm call: the turn `u` reduced
/// exactly (`x = u - n` with `n` the integer nearest `u`, `y = 4 x`, `q`
/// the integer nearest `y`, `r = y - q` in `[-1/2, 1/2]`; the nearest
/// integers by adding and subtracting `1.5 * 2^23`, and each difference
/// exact by Sterbenz's lemma, for `|u| < 2^22`), [`sin_cos_quarter`] of
/// `(pi/2) r`, and the quadrant `q mod 4` (the low bits of `y + 1.5 *
/// 2^23`) by swaps and signs. Float adds, multiplies and bit selects only
/// (no branch, no float-to-int cast), so a loop over lanes runs it in
/// vector registers. Error against the exact `sin(2 pi u)`: the product
/// `(pi/2) r` rounded (at most `0.79 x 8.8e-8 = 6.9e-8` in the angle, with
/// `pi/2`'s own f32 rounding) plus [`sin_cos_quarter`]'s one ulp of 1
/// (1.2e-7): under 1.9e-7 absolute, asserted by
/// `warp::tests::sin_cos_2pi_error_bound`. libm's `(2 pi u).sin_cos()`
/// rounds the angle `2 pi u` first, up to 2.4e-7 off for `u` near 1, so
/// this is the closer to the exact map. NaN for a NaN or infinite `u`.
#[inline(always)]
pub fn sin_cos_2pi(u: f32) -> (f32, f32) {
    // 1.5 * 2^23: adding it rounds a float of magnitude below 2^22 to an
    // integer (to nearest, ties to even), held in its low mantissa bits.
    const ROUND: f32 = 12_582_912.0;
    let x = u - ((u + ROUND) - ROUND);
    let y = 4.0 * x;
    let yq = y + ROUND;
    let r = y - (yq - ROUND);
    let q = yq.to_bits();
    let (s, c) = sin_cos_quarter(std::f32::consts::FRAC_PI_2 * r);
    let (s, c) = if q & 1 != 0 { (c, -s) } else { (s, c) };
    if q & 2 != 0 {
        (-s, -c)
    } else {
        (s, c)
    }
}

/// [`sin_cos_2pi`] of the first `mv` (at most `W`) of `u` into `sin` and
/// `cos`, four lanes at a time (a fixed-width inner loop the compiler runs
/// in vector registers; a remainder of `mv` past a multiple of 4 one at a
/// time).
#[inline(always)]
pub fn sin_cos_2pi_lanes<const W: usize>(
    u: &[f32; W],
    mv: usize,
    sin: &mut [f32; W],
    cos: &mut [f32; W],
) {
    let lanes = u[..mv]
        .chunks_exact(4)
        .zip(sin[..mv].chunks_exact_mut(4))
        .zip(cos[..mv].chunks_exact_mut(4));
    for ((u, s), c) in lanes {
        for k in 0..4 {
            (s[k], c[k]) = sin_cos_2pi(u[k]);
        }
    }
    for j in mv - mv % 4..mv {
        (sin[j], cos[j]) = sin_cos_2pi(u[j]);
    }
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

/// Uniform direction on the unit sphere; density `1 / (4 pi)` (the azimuth's
/// sine and cosine by [`sin_cos_2pi`]).
#[inline]
pub fn square_to_uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let (sin_phi, cos_phi) = sin_cos_2pi(u.y);
    Vec3::new(r * cos_phi, r * sin_phi, z)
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

/// Smallest solid angle (sr) a spherical triangle is sampled by
/// [`SphericalTriangle::sample`] rather than by area (pbrt-v4's
/// `MinSphericalSampleArea`): below it the f32 warp's relative error grows
/// as `~1e-7 / Omega` (the angles it reads have absolute errors of an ulp),
/// and a triangle that small is nearly a point, where sampling by area
/// loses nothing.
pub const MIN_SPHERICAL_TRIANGLE: f32 = 3e-4;

/// Largest solid angle (sr) sampled by [`SphericalTriangle::sample`]
/// (pbrt-v4's `MaxSphericalSampleArea`, just under 2 pi): a triangle
/// covering nearly a hemisphere, seen from a point almost on it, where the
/// warp's denominators vanish.
pub const MAX_SPHERICAL_TRIANGLE: f32 = 6.22;

/// A triangle as seen from a point: the unit directions to its vertices,
/// their triple product and the solid angle it subtends (Arvo 1995,
/// "Stratified sampling of spherical triangles").
#[derive(Clone, Copy, Debug)]
pub struct SphericalTriangle {
    /// Unit direction to the first vertex.
    pub a: Vec3,
    /// Unit direction to the second vertex.
    pub b: Vec3,
    /// Unit direction to the third vertex.
    pub c: Vec3,
    /// `a . (b x c)`, signed (positive where the vertices run
    /// anticlockwise seen from the centre).
    pub triple: f32,
    /// Solid angle in steradians.
    pub solid_angle: f32,
}

impl SphericalTriangle {
    /// From the vectors (any length) from the centre to the vertices, and
    /// `edge_cross = (b - a) x (c - a)` of those vectors (best the exact
    /// edges of the triangle, `(p1 - p0) x (p2 - p0)`, so that a far or
    /// small triangle's triple product keeps its digits: `det[a, b, c] = a
    /// . edge_cross`). The solid angle by Van Oosterom and Strackee (1983):
    /// `tan(Omega / 2) = |det[a, b, c]| / (|a||b||c| + (a.b)|c| + (a.c)|b| +
    /// (b.c)|a|)`, every term of the denominator positive for triangles
    /// under a hemisphere, so no cancellation: relative error of a few ulps
    /// (`tests::solid_angle_is_van_oosterom_strackee_in_f64`). `None` for a
    /// vertex at the centre.
    #[inline]
    pub fn new(a: Vec3, b: Vec3, c: Vec3, edge_cross: Vec3) -> Option<SphericalTriangle> {
        let (la, lb, lc) = (a.length(), b.length(), c.length());
        if !(la > 0.0 && lb > 0.0 && lc > 0.0) {
            return None;
        }
        let det = a.dot(edge_cross);
        let den = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
        let solid_angle = 2.0 * det.abs().atan2(den);
        let triple = det / (la * lb * lc);
        (solid_angle.is_finite() && triple.is_finite()).then_some(SphericalTriangle {
            a: a / la,
            b: b / lb,
            c: c / lc,
            triple,
            solid_angle,
        })
    }

    /// A direction uniform in the triangle's solid angle (density
    /// `1 / solid_angle`), by Arvo's (1995) area-preserving map: `u.x`
    /// fixes the sub-triangle `(a, b, c')` of area `u.x Omega` with `c'` on
    /// the arc `a c`, `u.y` the point on the arc `b c'` (uniform in
    /// `1 - cos` of its angle from `b`). Arvo's steps 2-6 rewritten so that
    /// no difference of near-equal numbers is taken where the triangle is
    /// small: with `A' = u.x Omega`, `alpha` the angle at `a`,
    /// `s = sin(A' - alpha)`, `t = cos(A' - alpha)`,
    /// `t - cos alpha = 2 sin(A'/2) sin(alpha - A'/2)`,
    /// `1 - cos(arc ab) = |a - b|^2 / 2`, and the distance of `c'` from `a`
    /// as `1 - q = (v (1 - cos A') + u sin A') / ((v s + u t) sin alpha)`
    /// (Arvo's `q` subtracted from 1 in closed form); `cos alpha` and
    /// `sin alpha` from `a x (b - a)`, `a x (c - a)` and the triple
    /// product, no inverse trigonometry. Every step is rotation-invariant,
    /// so the result does not depend on the units or on the vertex order's
    /// handedness. `None` where the triangle has no angle at `a`.
    #[inline]
    pub fn sample(&self, u: Vec2) -> Option<Vec3> {
        let (a, b, c) = (self.a, self.b, self.c);
        let (ab, ac) = (b - a, c - a);
        let n_ab = a.cross(ab);
        let n_ac = a.cross(ac);
        let (l_ab, l_ac) = (n_ab.length(), n_ac.length());
        let l = l_ab * l_ac;
        if !(l > 0.0) {
            return None;
        }
        let cos_alpha = n_ab.dot(n_ac) / l;
        let sin_alpha = self.triple.abs() / l;
        let ah = self.solid_angle * u.x;
        let (sh, ch) = (0.5 * ah).sin_cos();
        let sin_ah = 2.0 * sh * ch;
        let omc_ah = 2.0 * sh * sh;
        let cos_ah = 1.0 - omc_ah;
        let s = sin_ah * cos_alpha - cos_ah * sin_alpha;
        let t = cos_ah * cos_alpha + sin_ah * sin_alpha;
        let uu = 2.0 * sh * (sin_alpha * ch - cos_alpha * sh);
        let omc = 0.5 * ab.length_squared();
        let v = sin_ah * cos_alpha - sin_alpha * (omc - omc_ah);
        let den = (v * s + uu * t) * sin_alpha;
        let omq = ((omc_ah * v + uu * sin_ah) / den).clamp(0.0, 2.0);
        if !omq.is_finite() {
            return None;
        }
        let q = 1.0 - omq;
        let sin_q = (omq * (2.0 - omq)).sqrt();
        // The unit vector along the arc from `a` toward `c`, normal to `a`:
        // `c - (c.a) a`, as `(c - a) + |c - a|^2 / 2 a`.
        let perp_c = (ac + 0.5 * ac.length_squared() * a).normalize_or_zero();
        let cp = (q * a + sin_q * perp_c).normalize_or_zero();
        let d = cp - b;
        let d2 = d.length_squared();
        let omz = u.y * 0.5 * d2;
        let z = 1.0 - omz;
        let sin_z = (omz * (2.0 - omz)).max(0.0).sqrt();
        let perp_b = (d + 0.5 * d2 * b).normalize_or_zero();
        let w = (z * b + sin_z * perp_b).normalize_or_zero();
        (w != Vec3::ZERO).then_some(w)
    }
}

/// Barycentrics `(b1, b2)` of the point where the ray `o + t w` meets the
/// plane of triangle `p0 p1 p2` (Moller and Trumbore 1997, as pbrt-v4's
/// `SampleSphericalTriangle` ends), clamped into the triangle; `None` if
/// the ray is parallel to the plane.
#[inline]
pub fn ray_triangle_barycentrics(o: Vec3, w: Vec3, p: [Vec3; 3]) -> Option<Vec2> {
    let e1 = p[1] - p[0];
    let e2 = p[2] - p[0];
    let s1 = w.cross(e2);
    let div = s1.dot(e1);
    if div == 0.0 || !div.is_finite() {
        return None;
    }
    let inv = 1.0 / div;
    let s = o - p[0];
    let b1 = (s.dot(s1) * inv).clamp(0.0, 1.0);
    let b2 = (w.dot(s.cross(e1)) * inv).clamp(0.0, 1.0);
    let sum = b1 + b2;
    Some(if sum > 1.0 {
        Vec2::new(b1 / sum, b2 / sum)
    } else {
        Vec2::new(b1, b2)
    })
}

#[cfg(test)]
mod spherical_tests;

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

    /// `sin_cos_2pi` against f64 `sin_cos(2 pi u)` of the same f32 `u`: a
    /// grid of 2^22 + 1 turns over [0, 1], every f32 within 64 ulps of
    /// the quadrant points 0, 1/4, 1/2, 3/4 and 1 (where the reduction
    /// switches quadrant), and turns outside [0, 1) (negative, past 1, up
    /// to 2^21). The bound 1.9e-7 is the sum of the angle's rounding
    /// (`(pi/2) r`, at most 6.9e-8 with `pi/2`'s own f32 error) and
    /// `sin_cos_quarter`'s asserted one ulp of 1 (1.2e-7); the radius
    /// `|(s, c)| - 1` is `sin_cos_quarter`'s alone (the swaps and signs
    /// are exact), 1.2e-7. A wrong quadrant or sign is off by ~1.
    #[test]
    fn sin_cos_2pi_error_bound() {
        let n = 1u32 << 22;
        let mut us: Vec<f32> = (0..=n).map(|k| k as f32 / n as f32).collect();
        for q in [0.0f32, 0.25, 0.5, 0.75, 1.0] {
            for k in 1..=64u32 {
                us.push(f32::from_bits(q.to_bits() + k));
                if q > 0.0 {
                    us.push(f32::from_bits(q.to_bits() - k));
                }
            }
        }
        let mut rng = Sampler::new(17, 0, 0);
        for _ in 0..100_000 {
            let u = rng.next_1d();
            us.extend([-u, u + 1.0, u - 3.0, u * 2_097_152.0]);
        }
        let (mut es, mut ec, mut er) = (0.0f64, 0.0f64, 0.0f64);
        for &u in &us {
            let (s, c) = sin_cos_2pi(u);
            // `u` minus its integer part first: f64 keeps every digit of
            // an f32 below 2^24, so this is the exact turn.
            let frac = u as f64 - (u as f64).trunc();
            let (s64, c64) = (2.0 * std::f64::consts::PI * frac).sin_cos();
            es = es.max((s as f64 - s64).abs());
            ec = ec.max((c as f64 - c64).abs());
            er = er.max(((s as f64).hypot(c as f64) - 1.0).abs());
        }
        assert!(
            es <= 1.9e-7 && ec <= 1.9e-7 && er <= 1.2e-7,
            "{es:e} {ec:e} {er:e}"
        );
        assert!(sin_cos_2pi(f32::NAN).0.is_nan() && sin_cos_2pi(f32::INFINITY).1.is_nan());
    }

    /// `square_to_uniform_sphere` with `sin_cos_2pi` is the libm map to
    /// 7.5e-7 per coordinate (this one's 1.9e-7 plus libm's: the f32 angle
    /// `2 pi u` rounded, half an ulp of 4 = 2.4e-7, `2 pi`'s own f32
    /// error times `u <= 1`, 1.7e-7, and libm's ulp, 1.2e-7, each times
    /// the radius <= 1): the directions move by under 1e-6 rad, the same
    /// estimator. And its density is uniform: a chi-square of 2^20
    /// directions over 8 bands of equal `z` by 16 sectors of equal
    /// azimuth (128 cells of equal solid angle, 8,192 expected each)
    /// stays under 217.8, the 1e-6 upper quantile of chi-square with 127
    /// degrees of freedom (Wilson-Hilferty); a sector swapped or a sign
    /// lost would empty some cells and give ~10^5.
    #[test]
    fn uniform_sphere_is_the_libm_map_and_uniform() {
        let libm = |u: Vec2| {
            let z = 1.0 - 2.0 * u.x;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = 2.0 * PI * u.y;
            Vec3::new(r * phi.cos(), r * phi.sin(), z)
        };
        let n = 1u64 << 20;
        let mut cells = [0u64; 128];
        let mut worst = 0.0f32;
        for i in 0..n {
            let mut sm = Sampler::new(29, i, 0);
            let u = sm.next_2d();
            let d = square_to_uniform_sphere(u);
            worst = worst.max((d - libm(u)).abs().max_element());
            let band = (((1.0 - d.z as f64) * 4.0) as usize).min(7);
            let phi = (d.y as f64)
                .atan2(d.x as f64)
                .rem_euclid(2.0 * std::f64::consts::PI);
            let sector = ((phi / (2.0 * std::f64::consts::PI) * 16.0) as usize).min(15);
            cells[band * 16 + sector] += 1;
        }
        assert!(worst <= 7.5e-7, "{worst:e}");
        let expect = n as f64 / 128.0;
        let chi2: f64 = cells
            .iter()
            .map(|&c| (c as f64 - expect).powi(2) / expect)
            .sum();
        assert!(chi2 < 217.8, "chi-square {chi2} over {cells:?}");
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
