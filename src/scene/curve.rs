//! Mitsuba 3's curve shapes, `linearcurve` and `bsplinecurve`
//! (`src/shapes/linearcurve.cpp`, `src/shapes/bsplinecurve.cpp`): tubes of
//! varying radius around piecewise linear or uniform cubic B-spline centre
//! lines, as Embree's round curves draw them.
//!
//! # `<shape type="linearcurve">`, `<shape type="bsplinecurve">`
//!
//! | Parameter | Type | Default | Meaning |
//! |---|---|---|---|
//! | `filename` | string (required) | | the control points (below), relative to the scene's folders |
//! | `to_world` | transform | identity | applied to the control points' positions; the radii are not scaled (as in Mitsuba) |
//!
//! # The file
//!
//! One control point per line, `x y z radius` (four numbers separated by
//! white space); a blank line (or one of white space only) starts a new
//! curve. A linear curve needs at least 2 points, a B-spline curve 4.
//! Anything else (a line with fewer or more than four numbers, a token that
//! is not a number, a non-finite value, a negative radius, a curve too short,
//! an empty file) is an error naming the file's line and what was expected.
//! (Mitsuba 3.9.1 ignores text after the fourth number and takes negative
//! radii; caustica refuses both.)
//!
//! # Geometry (Embree 3's round curves, which Mitsuba registers)
//!
//! - **Linear**: each segment between points `(a, ra)` and `(b, rb)` is the
//!   convex hull of the spheres at its ends (a cone tangent to both, capped
//!   by the spheres), so consecutive segments meet at a spherical joint and a
//!   curve ends in a spherical cap. [`round_cone`] intersects it exactly; an
//!   entry into a segment inside a connected neighbour's hull is dropped
//!   (inside the curve: Embree subtracts the neighbours' cones).
//! - **B-spline**: segment `i` uses points `i..i+4` with the uniform cubic
//!   B-spline basis for both the centre `c(v)` and the radius `r(v)`, `v` in
//!   `[0, 1]`; the surface is the sweep of the circle of radius `r(v)`
//!   about `c(v)` in the plane normal to `c'(v)`, open at the ends (no caps).
//!   [`Curves::intersect`] finds it by subdividing the segment into
//!   [`BSPLINE_PIECES`] round cones, whose entry points start Newton's
//!   method on the two conditions `(p - c(v)) . c'(v) = 0` and
//!   `|p - c(v)| = r(v)`; converged to `1e-6` of the segment's size.
//! - Only the outside is hit: a hit where the surface faces along the ray is
//!   dropped, so a ray starting inside a curve sees what lies beyond it.
//!   (Mitsuba documents back faces as culled; Embree 3.13 reports them and
//!   Mitsuba's `cull_backface` then turns the ray into a miss; caustica's
//!   Embree geometry filters them out during traversal, as the Rust BVH
//!   never reports them. Only rays starting inside a curve differ from
//!   Mitsuba, which renders never make unless a curve is transmissive.)
//!
//! # At a hit (Mitsuba's `compute_surface_interaction`)
//!
//! - `v_local` is the curve parameter of the hit: linear, where the normal
//!   line meets the axis (0 or 1 on the end spheres); B-spline, the `v` of
//!   the circle through the point.
//! - Normal: linear `normalize(p - c(v))`; B-spline
//!   `normalize((|c'|^2 - (p - c) . c'') (p - c) - r r' c')`, both geometric
//!   and shading.
//! - `uv`: `u = atan2(u_rot . n_r, u_rad . n_r) / 2 pi` in `[0, 1)` with
//!   `n_r = normalize(p - c)` and Mitsuba's frame about the tangent `t`
//!   (`u_rot` = the part of +z normal to `t`, or +y where `t` is +-z;
//!   `u_rad = u_rot x t`); `v = (v_local + segment) / segments` over all the
//!   shape's segments.
//! - `dp_du = 2 pi t x (p - c)`, `dp_dv = segments (c' + r' n_r)` (Mitsuba's
//!   newest `linearcurve`; for B-splines Mitsuba's Frenet-frame partials
//!   add curvature terms, which only an anisotropic BSDF would see).
//!
//! Curves cannot carry an area emitter, nor sit in a `shapegroup` (the
//! loader refuses both).

use glam::{DVec3, Mat4, Vec2, Vec3, Vec4};

use crate::geometry::Aabb;

/// Round cones per B-spline segment whose hits start Newton's method.
pub const BSPLINE_PIECES: usize = 8;

/// The centre line's basis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CurveBasis {
    /// `linearcurve`: straight segments between consecutive points.
    Linear,
    /// `bsplinecurve`: uniform cubic B-spline segments over 4 points.
    BSpline,
}

impl CurveBasis {
    /// Control points per segment.
    pub fn points_per_segment(self) -> usize {
        match self {
            CurveBasis::Linear => 2,
            CurveBasis::BSpline => 4,
        }
    }

    /// Mitsuba's plugin name.
    pub fn name(self) -> &'static str {
        match self {
            CurveBasis::Linear => "linearcurve",
            CurveBasis::BSpline => "bsplinecurve",
        }
    }
}

/// The curves of one shape, in world space.
#[derive(Clone, Debug, PartialEq)]
pub struct Curves {
    /// Linear or B-spline.
    pub basis: CurveBasis,
    /// Control points: world-space position in `xyz`, radius in `w`.
    pub points: Vec<Vec4>,
    /// Index of each segment's first control point.
    pub segments: Vec<u32>,
}

impl Curves {
    /// Read Mitsuba's curve file `text` (see the module documentation),
    /// placing the points by `to_world`. Errors start with `line N:`.
    pub fn parse(text: &str, basis: CurveBasis, to_world: &Mat4) -> Result<Curves, String> {
        let need = basis.points_per_segment();
        let mut points = Vec::new();
        let mut segments = Vec::new();
        // (first line, first point) of the curve being read.
        let mut open: Option<(usize, usize)> = None;
        let mut close = |open: &mut Option<(usize, usize)>, n: usize| -> Result<(), String> {
            if let Some((line, first)) = open.take() {
                let count = n - first;
                if count < need {
                    return Err(format!(
                        "line {line}: the curve starting here has {count} control point(s); a {} needs at least {need}",
                        basis.name()
                    ));
                }
                segments.extend((first..=n - need).map(|i| i as u32));
            }
            Ok(())
        };
        for (k, raw) in text.lines().enumerate() {
            let line = k + 1;
            let fields: Vec<&str> = raw.split_whitespace().collect();
            if fields.is_empty() {
                close(&mut open, points.len())?;
                continue;
            }
            if fields.len() != 4 {
                return Err(format!(
                    "line {line}: expected 4 numbers (x y z radius), found {} field(s): \"{}\"",
                    fields.len(),
                    raw.trim().chars().take(80).collect::<String>()
                ));
            }
            let mut v = [0.0f32; 4];
            for (i, f) in fields.iter().enumerate() {
                v[i] = f.parse::<f32>().map_err(|_| {
                    format!(
                        "line {line}: expected a number (x y z radius), found \"{}\"",
                        f.chars().take(40).collect::<String>()
                    )
                })?;
                if !v[i].is_finite() {
                    return Err(format!(
                        "line {line}: {} must be finite, found {f}",
                        ["x", "y", "z", "the radius"][i]
                    ));
                }
            }
            if v[3] < 0.0 {
                return Err(format!(
                    "line {line}: the radius must be >= 0, found {}",
                    v[3]
                ));
            }
            let p = to_world.transform_point3(Vec3::new(v[0], v[1], v[2]));
            if !p.is_finite() {
                return Err(format!(
                    "line {line}: the point is not finite after to_world"
                ));
            }
            open.get_or_insert((line, points.len()));
            points.push(p.extend(v[3]));
        }
        close(&mut open, points.len())?;
        if points.is_empty() {
            return Err("the file holds no control points".into());
        }
        if points.len() >= u32::MAX as usize {
            return Err("more than 2^32 control points".into());
        }
        Ok(Curves {
            basis,
            points,
            segments,
        })
    }

    /// Bounds of segment `s`: its control points' box grown by their
    /// largest radius (the B-spline's convex hull property holds for the
    /// centre and bounds the radius by the largest of the four).
    pub fn segment_bounds(&self, s: usize) -> Aabb {
        let i = self.segments[s] as usize;
        let cps = &self.points[i..i + self.basis.points_per_segment()];
        let r = cps.iter().fold(0.0f32, |m, c| m.max(c.w));
        let mut b = Aabb::EMPTY;
        for c in cps {
            b.grow(c.truncate() - Vec3::splat(r));
            b.grow(c.truncate() + Vec3::splat(r));
        }
        // A few ulps outward, for the rounding of the tests.
        let pad = (b.min.abs().max(b.max.abs()) + Vec3::splat(r)) * (8.0 * f32::EPSILON);
        Aabb {
            min: b.min - pad,
            max: b.max + pad,
        }
    }

    /// Bounds of every segment.
    pub fn bounds(&self) -> Aabb {
        (0..self.segments.len()).fold(Aabb::EMPTY, |b, s| b.union(&self.segment_bounds(s)))
    }

    /// The centre, its first and second derivatives, the radius and its
    /// derivative of segment `s` at `v` (Mitsuba's `cubic_interpolation`;
    /// for a linear segment the line and the linear radius).
    pub fn centre(&self, s: usize, v: f64) -> (DVec3, DVec3, DVec3, f64, f64) {
        let i = self.segments[s] as usize;
        let p = |k: usize| self.points[i + k].truncate().as_dvec3();
        let r = |k: usize| self.points[i + k].w as f64;
        match self.basis {
            CurveBasis::Linear => (
                p(0) * (1.0 - v) + p(1) * v,
                p(1) - p(0),
                DVec3::ZERO,
                r(0) * (1.0 - v) + r(1) * v,
                r(1) - r(0),
            ),
            CurveBasis::BSpline => {
                let (v2, v3) = (v * v, v * v * v);
                let b = [
                    (-v3 + 3.0 * v2 - 3.0 * v + 1.0) / 6.0,
                    (3.0 * v3 - 6.0 * v2 + 4.0) / 6.0,
                    (-3.0 * v3 + 3.0 * v2 + 3.0 * v + 1.0) / 6.0,
                    v3 / 6.0,
                ];
                let db = [
                    (-3.0 * v2 + 6.0 * v - 3.0) / 6.0,
                    (9.0 * v2 - 12.0 * v) / 6.0,
                    (-9.0 * v2 + 6.0 * v + 3.0) / 6.0,
                    3.0 * v2 / 6.0,
                ];
                let ddb = [1.0 - v, 3.0 * v - 2.0, 1.0 - 3.0 * v, v];
                let mut out = (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO, 0.0, 0.0);
                for k in 0..4 {
                    out.0 += b[k] * p(k);
                    out.1 += db[k] * p(k);
                    out.2 += ddb[k] * p(k);
                    out.3 += b[k] * r(k);
                    out.4 += db[k] * r(k);
                }
                out
            }
        }
    }

    /// The closest hit of the ray `o + t d`, `tmin <= t <= tmax`, on the
    /// outside of segment `s`: `(t, v_local)`.
    pub fn intersect(
        &self,
        s: usize,
        o: Vec3,
        d: Vec3,
        tmin: f32,
        tmax: f32,
    ) -> Option<(f32, f32)> {
        let (o, d) = (o.as_dvec3(), d.as_dvec3());
        let (tmin, tmax) = (tmin as f64, tmax as f64);
        let hit = match self.basis {
            CurveBasis::Linear => {
                let i = self.segments[s] as usize;
                let (a, b) = (self.points[i], self.points[i + 1]);
                let hit = round_cone(
                    o,
                    d,
                    a.truncate().as_dvec3(),
                    a.w as f64,
                    b.truncate().as_dvec3(),
                    b.w as f64,
                    tmin,
                    tmax,
                )?;
                // Embree's joint (`roundline_intersector.h`: a segment less
                // its connected neighbours' cones): an entry into this
                // segment's hull inside a neighbour's is inside the curve.
                let p = o + hit.0 * d;
                let linked = |n: usize| {
                    let j = self.segments[n] as usize;
                    (j + 1 == i || j == i + 1).then(|| self.inside_linear(j, p))
                };
                let left = s.checked_sub(1).and_then(&linked);
                let right = (s + 1 < self.segments.len())
                    .then(|| linked(s + 1))
                    .flatten();
                (left != Some(true) && right != Some(true)).then_some(hit)
            }
            CurveBasis::BSpline => self.intersect_bspline(s, o, d, tmin, tmax),
        }?;
        let t = hit.0 as f32;
        (t >= tmin as f32 && t <= tmax as f32).then_some((t, hit.1 as f32))
    }

    /// Whether `p` lies inside the hull of the linear segment starting at
    /// point `j` by more than rounding: in the plane of the axis, inside
    /// either end disk, or below the tangent line and between the normals
    /// through its tangent points (the hull is convex).
    fn inside_linear(&self, j: usize, p: DVec3) -> bool {
        let (a, b) = (self.points[j], self.points[j + 1]);
        let (ca, cb) = (a.truncate().as_dvec3(), b.truncate().as_dvec3());
        let (ra, rb) = (a.w as f64, b.w as f64);
        let eps = 1e-7 * (p.abs().max_element() + ra.max(rb));
        if (p - ca).length() < ra - eps || (p - cb).length() < rb - eps {
            return true;
        }
        let axis = cb - ca;
        let len = axis.length();
        let sin = (ra - rb) / len;
        if !(len > 0.0 && sin.abs() < 1.0) {
            return false;
        }
        let cos = (1.0 - sin * sin).sqrt();
        let x = (p - ca).dot(axis) / len;
        let y = (p - ca - x * axis / len).length();
        let along = x * cos - y * sin;
        x * sin + y * cos < ra - eps && along > 0.0 && along < len * cos
    }

    fn intersect_bspline(
        &self,
        s: usize,
        o: DVec3,
        d: DVec3,
        tmin: f64,
        tmax: f64,
    ) -> Option<(f64, f64)> {
        let n = BSPLINE_PIECES;
        let size = {
            let b = self.segment_bounds(s);
            (b.max - b.min).max_element().max(1e-30) as f64
        };
        let mut best: Option<(f64, f64)> = None;
        let mut prev = self.centre(s, 0.0);
        for k in 0..n {
            let (v0, v1) = (k as f64 / n as f64, (k + 1) as f64 / n as f64);
            let next = self.centre(s, v1);
            // The piece's round cone, with the radius grown by the chord's
            // distance from the curve (a bound of the sagitta: an eighth of
            // the second difference), so that its entry is near the tube's.
            let mid = self.centre(s, 0.5 * (v0 + v1));
            let sag = (mid.0 - 0.5 * (prev.0 + next.0)).length() * 2.0;
            let guess = round_cone(
                o,
                d,
                prev.0,
                prev.3 + sag,
                next.0,
                next.3 + sag,
                f64::NEG_INFINITY,
                tmax,
            );
            prev = next;
            let Some((t0, u0)) = guess else { continue };
            if let Some((t, v)) = self.newton(s, o, d, t0.max(tmin), v0 + u0 * (v1 - v0), size) {
                if t >= tmin && t <= tmax && best.is_none_or(|b| t < b.0) {
                    best = Some((t, v));
                }
            }
        }
        best
    }

    /// Newton's method on `g1 = (p - c) . c' = 0`, `g2 = |p - c|^2 - r^2 =
    /// 0` with `p = o + t d`, from `(t, v)`; the hit if it converges with
    /// `v` in `[0, 1]` on a face toward the ray.
    fn newton(
        &self,
        s: usize,
        o: DVec3,
        d: DVec3,
        mut t: f64,
        mut v: f64,
        size: f64,
    ) -> Option<(f64, f64)> {
        let dl = d.length();
        for _ in 0..16 {
            let (c, dc, ddc, r, dr) = self.centre(s, v.clamp(-0.25, 1.25));
            let w = o + t * d - c;
            let g1 = w.dot(dc);
            let g2 = w.length_squared() - r * r;
            let j11 = d.dot(dc);
            let j12 = -dc.length_squared() + w.dot(ddc);
            let j21 = 2.0 * w.dot(d);
            let j22 = -2.0 * w.dot(dc) - 2.0 * r * dr;
            let det = j11 * j22 - j12 * j21;
            if !(det.abs() > 0.0) || !det.is_finite() {
                return None;
            }
            let dt = (g1 * j22 - g2 * j12) / det;
            let dv = (j11 * g2 - j21 * g1) / det;
            t -= dt;
            v -= dv;
            if !(t.is_finite() && v.is_finite()) {
                return None;
            }
            if (dt * dl).abs() <= 1e-7 * size && dv.abs() <= 1e-7 {
                if !(0.0..=1.0).contains(&v) {
                    return None;
                }
                let (c, dc, ddc, r, dr) = self.centre(s, v);
                let w = o + t * d - c;
                // On the tube, not on a far-off root of the linearisation.
                if (w.length() - r).abs() > 1e-5 * size
                    || w.dot(dc).abs() > 1e-5 * size * dc.length()
                {
                    return None;
                }
                let n = (dc.length_squared() - w.dot(ddc)) * w - (r * dr) * dc;
                return (n.dot(d) < 0.0).then_some((t, v));
            }
        }
        None
    }

    /// Normal, uv and tangents `dp_du`, `dp_dv` at point `p` of segment `s`
    /// at parameter `v` (see the module documentation).
    pub fn surface_at(&self, s: usize, v: f32, p: Vec3) -> (Vec3, Vec2, Vec3, Vec3) {
        let (c, dc, ddc, r, dr) = self.centre(s, v as f64);
        let w = p.as_dvec3() - c;
        let n = match self.basis {
            CurveBasis::Linear => w,
            CurveBasis::BSpline => (dc.length_squared() - w.dot(ddc)) * w - (r * dr) * dc,
        }
        .normalize_or_zero();
        let t = dc.normalize_or_zero();
        let guide = DVec3::Z;
        let u_rot = if guide.dot(t).abs() == 1.0 {
            DVec3::Y
        } else {
            (guide - t * t.dot(guide)).normalize_or_zero()
        };
        let u_rad = u_rot.cross(t);
        let nr = w.normalize_or_zero();
        let mut u = nr.dot(u_rot).atan2(nr.dot(u_rad));
        if u < 0.0 {
            u += std::f64::consts::TAU;
        }
        let segs = self.segments.len() as f64;
        let uv = Vec2::new(
            (u / std::f64::consts::TAU) as f32,
            ((v as f64 + s as f64) / segs) as f32,
        );
        let dp_du = std::f64::consts::TAU * t.cross(w);
        let dp_dv = segs * (dc + dr * nr);
        let n = if n == DVec3::ZERO { DVec3::Z } else { n };
        (n.as_vec3(), uv, dp_du.as_vec3(), dp_dv.as_vec3())
    }
}

/// The entering hit `(t, u)` of the ray `o + t d` with the convex hull of
/// the spheres `(a, ra)` and `(b, rb)` (Embree's round linear segment),
/// `tmin <= t <= tmax`; `u` is the parameter of the axis point `a + u (b -
/// a)` whose sphere `ra + u (rb - ra)` touches the surface at the hit (0 or
/// 1 on the end spheres). Exact up to f64 rounding: the cone part is the
/// quadric `|p - c(u(p))| = r(u(p))` with `u(p)` linear in `p`.
#[allow(clippy::too_many_arguments)]
pub fn round_cone(
    o: DVec3,
    d: DVec3,
    a: DVec3,
    ra: f64,
    b: DVec3,
    rb: f64,
    tmin: f64,
    tmax: f64,
) -> Option<(f64, f64)> {
    let l = b - a;
    let dr = rb - ra;
    let k = l.length_squared() - dr * dr;
    let mut best: Option<(f64, f64)> = None;
    let mut take = |t: f64, u: f64| {
        if t >= tmin && t <= tmax && best.is_none_or(|b| t < b.0) {
            best = Some((t, u));
        }
    };
    // u of the axis point whose sphere touches the hull at p (unclamped).
    let u_of = |p: DVec3| ((p - a).dot(l) + ra * dr) / k;
    if !(k > 0.0) {
        // One sphere holds the other: the hull is the larger.
        let (c, r, u) = if ra >= rb { (a, ra, 0.0) } else { (b, rb, 1.0) };
        if let Some(t) = sphere_entry(o, d, c, r) {
            take(t, u);
        }
        return best;
    }
    for (c, r, cap) in [(a, ra, 0.0), (b, rb, 1.0)] {
        if let Some(t) = sphere_entry(o, d, c, r) {
            let u = u_of(o + t * d);
            if (cap == 0.0 && u <= 0.0) || (cap == 1.0 && u >= 1.0) {
                take(t, cap);
            }
        }
    }
    // The cone: w(t) = p - c(u(p)), s(t) = r(u(p)), |w|^2 = s^2.
    let q0 = o - a;
    let u0 = (q0.dot(l) + ra * dr) / k;
    let u1 = d.dot(l) / k;
    let w0 = q0 - u0 * l;
    let w1 = d - u1 * l;
    let s0 = ra + u0 * dr;
    let s1 = u1 * dr;
    let qa = w1.length_squared() - s1 * s1;
    let qb = 2.0 * (w0.dot(w1) - s0 * s1);
    let qc = w0.length_squared() - s0 * s0;
    for t in quadratic(qa, qb, qc).into_iter().flatten() {
        let u = u0 + u1 * t;
        let s = s0 + s1 * t;
        if !(0.0..=1.0).contains(&u) || s < 0.0 {
            continue;
        }
        let w = w0 + t * w1;
        // Entering: the outward normal w / s faces against the ray.
        if w.dot(d) < 0.0 {
            take(t, u);
        }
    }
    best
}

/// The smaller root of `|o + t d - c|^2 = r^2` (where the ray enters the
/// sphere), if any.
fn sphere_entry(o: DVec3, d: DVec3, c: DVec3, r: f64) -> Option<f64> {
    let f = o - c;
    let a = d.length_squared();
    let b = f.dot(d);
    // Haines et al.'s form: the discriminant from the distance to the line.
    let perp = f - (b / a) * d;
    let disc = r * r - perp.length_squared();
    if !(disc >= 0.0) || !(a > 0.0) {
        return None;
    }
    let q = -b - b.signum() * (a * disc).sqrt();
    let c = f.length_squared() - r * r;
    let t0 = q / a;
    let t1 = if q != 0.0 { c / q } else { t0 };
    Some(t0.min(t1))
}

/// Real roots of `a t^2 + b t + c = 0` (a linear equation where `a` is 0).
fn quadratic(a: f64, b: f64, c: f64) -> [Option<f64>; 2] {
    if a == 0.0 {
        return [(b != 0.0).then(|| -c / b), None];
    }
    let disc = b * b - 4.0 * a * c;
    if !(disc >= 0.0) {
        return [None, None];
    }
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    let r0 = q / a;
    let r1 = if q != 0.0 { c / q } else { r0 };
    [Some(r0), Some(r1)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reader_splits_curves_at_blank_lines() {
        let c = Curves::parse(
            "0 0 0 0.1\n1 0 0 0.1\n2 0 0 0.2\n  \n0 1 0 1\n0 2 0 1\n",
            CurveBasis::Linear,
            &Mat4::from_translation(Vec3::new(0.0, 0.0, 5.0)),
        )
        .unwrap();
        assert_eq!(c.points.len(), 5);
        assert_eq!(c.segments, vec![0, 1, 3]);
        assert_eq!(c.points[4], Vec4::new(0.0, 2.0, 5.0, 1.0));
        let b = Curves::parse(
            "0 0 0 1\n1 0 0 1\n2 0 0 1\n3 0 0 1\n4 0 0 1\n",
            CurveBasis::BSpline,
            &Mat4::IDENTITY,
        )
        .unwrap();
        assert_eq!(b.segments, vec![0, 1]);
    }

    #[test]
    fn bad_files_name_the_line_and_what_was_expected() {
        let bad = |text: &str, basis| Curves::parse(text, basis, &Mat4::IDENTITY).unwrap_err();
        let e = bad("0 0 0 1\n1 0 0\n", CurveBasis::Linear);
        assert!(
            e.starts_with("line 2:") && e.contains("expected 4 numbers"),
            "{e}"
        );
        let e = bad("0 0 0 1\n1 0 0 -0.5\n", CurveBasis::Linear);
        assert!(
            e.starts_with("line 2:") && e.contains("radius must be >= 0"),
            "{e}"
        );
        let e = bad("0 0 0 1\n1 nan 0 1\n", CurveBasis::Linear);
        assert!(e.starts_with("line 2:") && e.contains("finite"), "{e}");
        let e = bad("0 0 0 1\n1 zero 0 1\n", CurveBasis::Linear);
        assert!(
            e.starts_with("line 2:") && e.contains("expected a number"),
            "{e}"
        );
        let e = bad("0 0 0 1\n1 0 0 1\n\n5 5 5 1\n", CurveBasis::Linear);
        assert!(e.starts_with("line 4:") && e.contains("at least 2"), "{e}");
        let e = bad("0 0 0 1\n1 0 0 1\n2 0 0 1\n", CurveBasis::BSpline);
        assert!(e.starts_with("line 1:") && e.contains("at least 4"), "{e}");
        let e = bad("\n \n", CurveBasis::Linear);
        assert!(e.contains("no control points"), "{e}");
    }

    /// A segment of constant radius is a cylinder with hemispherical caps
    /// (a capsule): hits against the closed forms, to 1e-9 relative (f64).
    #[test]
    fn a_constant_radius_segment_is_a_capsule() {
        let (a, b, r) = (DVec3::new(0.0, 0.0, 0.0), DVec3::new(2.0, 0.0, 0.0), 0.5);
        // Across the cylinder part: enters at y = -r.
        let (t, u) =
            round_cone(DVec3::new(0.7, -3.0, 0.2), DVec3::Y, a, r, b, r, 0.0, 1e9).unwrap();
        let expect = 3.0 - (r * r - 0.04f64).sqrt();
        assert!(
            (t - expect).abs() < 1e-9 && (u - 0.35).abs() < 1e-9,
            "{t} {u}"
        );
        // Along the axis: enters the cap at x = -r, u = 0.
        let (t, u) =
            round_cone(DVec3::new(-3.0, 0.0, 0.0), DVec3::X, a, r, b, r, 0.0, 1e9).unwrap();
        assert!((t - 2.5).abs() < 1e-9 && u == 0.0, "{t} {u}");
        // From the other end: the far cap, u = 1.
        let (t, u) =
            round_cone(DVec3::new(5.0, 0.1, 0.0), -DVec3::X, a, r, b, r, 0.0, 1e9).unwrap();
        assert!(
            (t - (3.0 - (r * r - 0.01f64).sqrt())).abs() < 1e-9 && u == 1.0,
            "{t} {u}"
        );
        // A miss just outside, and no hit from inside (the back face).
        assert!(round_cone(
            DVec3::new(1.0, -3.0, 0.5001),
            DVec3::Y,
            a,
            r,
            b,
            r,
            0.0,
            1e9
        )
        .is_none());
        assert!(round_cone(DVec3::new(1.0, 0.0, 0.0), DVec3::Y, a, r, b, r, 0.0, 1e9).is_none());
        // tmax before the surface: no hit.
        assert!(round_cone(DVec3::new(0.7, -3.0, 0.2), DVec3::Y, a, r, b, r, 0.0, 2.0).is_none());
    }

    /// A cone between spheres of radii 1 and 0.5 whose centres are 2 apart:
    /// its half-angle is asin(0.5 / 2); a ray normal to the axis meets the
    /// surface where the distance from the axis is the tangent cone's
    /// radius there, and the point's normal passes through c(u).
    #[test]
    fn a_varying_radius_segment_is_the_tangent_cone() {
        let (a, ra, b, rb) = (DVec3::ZERO, 1.0, DVec3::new(2.0, 0.0, 0.0), 0.5);
        let sin = (ra - rb) / 2.0f64;
        let cos = (1.0 - sin * sin).sqrt();
        for x in [0.3, 0.9, 1.6] {
            let (t, u) =
                round_cone(DVec3::new(x, -5.0, 0.0), DVec3::Y, a, ra, b, rb, 0.0, 1e9).unwrap();
            let p = DVec3::new(x, -5.0 + t, 0.0);
            // The tangent line of the two circles in the xy plane:
            // distance from the axis at x is (ra - x sin) / cos... measured
            // along the normal: the tangent point of sphere(u) is at
            // x = c(u) + r(u) sin, y = -r(u) cos.
            let c = 2.0 * u;
            let r = ra + u * (rb - ra);
            assert!((p.x - (c + r * sin)).abs() < 1e-9, "x {x}: {p} u {u}");
            assert!((p.y + r * cos).abs() < 1e-9, "x {x}: {p} u {u}");
        }
    }

    /// A straight B-spline (collinear, evenly spaced points, constant
    /// radius) is a cylinder: Newton's hits are the cylinder's, and the
    /// open ends let an axial ray through.
    #[test]
    fn a_straight_bspline_is_a_cylinder() {
        let text = "0 0 0 0.25\n1 0 0 0.25\n2 0 0 0.25\n3 0 0 0.25\n";
        let c = Curves::parse(text, CurveBasis::BSpline, &Mat4::IDENTITY).unwrap();
        // The segment spans x in [1/6 * (0 + 4 + 2) ..] = [1, 2].
        for x in [1.1f32, 1.5, 1.93] {
            let (t, v) = c
                .intersect(0, Vec3::new(x, -2.0, 0.1), Vec3::Y, 0.0, 1e9)
                .unwrap();
            let expect = 2.0 - (0.0625f32 - 0.01).sqrt();
            assert!((t - expect).abs() < 1e-5, "x {x}: t {t} vs {expect}");
            assert!((v - (x - 1.0)).abs() < 1e-5, "x {x}: v {v}");
            let (n, uv, _, _) = c.surface_at(0, v, Vec3::new(x, -2.0 + t, 0.1));
            assert!(
                n.abs_diff_eq(Vec3::new(0.0, -(0.0525f32).sqrt(), 0.1) / 0.25, 1e-4),
                "{n}"
            );
            assert!((uv.y - v).abs() < 1e-6);
        }
        assert!(c
            .intersect(0, Vec3::new(-5.0, 0.0, 0.0), Vec3::X, 0.0, 1e9)
            .is_none());
        assert!(c
            .intersect(0, Vec3::new(0.5, -2.0, 0.0), Vec3::Y, 0.0, 1e9)
            .is_none());
    }
}
