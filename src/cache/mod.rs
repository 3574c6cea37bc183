//! The irradiance cache of Ward, Rubinstein and Clear (1988; the seed,
//! slides 35-48): irradiance changes slowly over diffuse surfaces, so it is
//! computed at selected points (records) and interpolated elsewhere.
//!
//! A record keeps position, normal, irradiance, the harmonic mean distance
//! `R` to the surfaces its rays hit, and the gradients of Ward and Heckbert
//! (1992). Its weight at a point `x` with normal `N` is the seed's (slide 41)
//! `w_i(x) = 1 / (|x - x_i| / R_i + sqrt(1 - N . N_i))`; a lookup
//! interpolates `E(x) = sum w_i E_i(x) / sum w_i` over the records with
//! `w_i > 1/a` (the seed's `w > q`, `a` the accuracy), where with gradients
//! `E_i(x) = E_i + (N_i x N) . grad_r + (x - x_i) . grad_t`. Records behind
//! the point (`(x - x_i) . (N + N_i)/2 < 0`, beyond a small tolerance) are
//! not used.
//!
//! Stability: `R` is clamped so that the record's radius of influence `a R`
//! lies between a minimum and a maximum spacing, both in world units and in
//! pixels at the record (corners, where `R -> 0`, would otherwise spawn
//! records without end; open areas would stretch one record too far), and
//! by neighbour clamping (Křivánek et al. 2006): `R_i <= R_j + |x_i - x_j|`
//! for every pair of records that overlap when the later one is inserted
//! (before the spacing clamp, whose bounds vary with the pixel footprint).

pub mod grid;
pub mod hemisphere;
pub mod octree;

use glam::Vec3;

use grid::Grid;
pub use hemisphere::{
    sample_hemisphere, sample_hemisphere_refined, strata_for, HemisphereSample, Refine, Refined,
};
use octree::Octree;

/// One irradiance record.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Record {
    /// Position.
    pub p: Vec3,
    /// Unit normal of the side the record serves.
    pub n: Vec3,
    /// Irradiance (RGB).
    pub e: Vec3,
    /// Harmonic mean distance after neighbour clamping, before the spacing
    /// clamp.
    pub r_raw: f32,
    /// The distance used in the weight: `r_raw` clamped to `[r_lo, r_hi]`.
    pub r: f32,
    /// Bounds on `r` from the spacing limits at this record.
    pub r_lo: f32,
    /// See `r_lo`.
    pub r_hi: f32,
    /// Translational gradient `dE/dx` per channel (Ward and Heckbert 1992, eq. 9).
    pub translational: [Vec3; 3],
    /// Rotational gradient per channel (Ward and Heckbert 1992, eq. 6).
    pub rotational: [Vec3; 3],
}

impl Record {
    /// A record from a sampled hemisphere; `r_lo..r_hi` bound `R`.
    pub fn new(p: Vec3, n: Vec3, s: &HemisphereSample, r_lo: f32, r_hi: f32) -> Record {
        let r_raw = s.harmonic_mean_distance;
        let r = clamp_r(r_raw, r_lo, r_hi);
        // Where the minimum spacing stretched R (a corner), the record
        // serves points farther than its own rays' geometry warrants, and
        // its translational gradient, which grows as 1/distance, would
        // extrapolate wildly: scale it by R_raw / R (Křivánek et al. 2006).
        let g = if r > r_raw && r_raw > 0.0 {
            r_raw / r
        } else {
            1.0
        };
        Record {
            p,
            n,
            e: s.irradiance,
            r_raw,
            r,
            r_lo,
            r_hi,
            translational: s.translational.map(|v| v * g),
            rotational: s.rotational,
        }
    }

    /// The record's irradiance extrapolated to `(x, n)` by its gradients,
    /// clamped at zero per channel.
    pub fn extrapolate(&self, x: Vec3, n: Vec3) -> Vec3 {
        let axis = self.n.cross(n);
        let d = x - self.p;
        let mut e = self.e;
        for c in 0..3 {
            e[c] += axis.dot(self.rotational[c]) + d.dot(self.translational[c]);
        }
        e.max(Vec3::ZERO)
    }
}

/// The weight a qualifying record gets in the interpolated mean: Ward's
/// `w` (`ward`, computed with the clamped `R`) unless the minimum spacing
/// stretched the record's `R` past its own harmonic mean distance `r_raw`
/// (next to an edge or corner, where `r_raw -> 0`), in which case Ward's
/// weight with `r_raw`. The stretched `R` lets such a record answer points
/// up to a pixel or more away so that corners do not spawn records without
/// end, but its irradiance is that of the edge (darker or brighter than a
/// pixel farther out) and, with its gradient scaled down, nothing corrects
/// it there. (On the plain Cornell box the pixel line beside the room's
/// edges was 8-14% dark, but that came from records made exactly on the
/// edges, fixed in the fill (`irrcache::fill::fill_position`); with those
/// gone the raw weights change that box's frozen error by under 1e-6.)
/// With the raw weight an unstretched neighbour farther out dominates
/// where it qualifies, and where only stretched records qualify the
/// nearest of them do.
fn interpolation_weight(rec: &Record, x: Vec3, n: Vec3, ward: f32) -> f32 {
    if !(rec.r > rec.r_raw) {
        return ward;
    }
    // Bounded below so that a record at the very edge (r_raw ~ 0) keeps a
    // weight in f32 range; the mean is normalised, only ratios matter.
    let r = rec.r_raw.max(rec.r * 1e-4);
    let eps = (x - rec.p).length() / r + (1.0 - n.dot(rec.n)).max(0.0).sqrt();
    if eps > 1e-7 {
        1.0 / eps
    } else {
        1e7
    }
}

fn clamp_r(r: f32, lo: f32, hi: f32) -> f32 {
    let r = if r.is_nan() { hi } else { r };
    r.max(lo).min(hi.max(lo))
}

/// Result of a lookup.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lookup {
    /// The interpolated irradiance.
    pub irradiance: Vec3,
    /// Sum of the weights of the records used.
    pub weight: f32,
    /// Number of records used.
    pub records: u32,
}

/// The cache: records, the octree over their spheres of influence, and the
/// accuracy `a`.
pub struct IrradianceCache {
    /// `a`: records with `w > 1/a` are used.
    pub accuracy: f32,
    /// Clamp each new record's `R` by its neighbours' (Křivánek et al. 2006).
    pub neighbour_clamp: bool,
    /// Interpolate with weights from each record's own `r_raw` where the
    /// spacing clamp stretched its `R` (see [`interpolation_weight`]); the
    /// stretched `R` still decides which records qualify. Not saved: the
    /// integrator sets it (default true).
    pub raw_radius_weights: bool,
    records: Vec<Record>,
    tree: Octree,
    /// The render's lookup grid, built by [`IrradianceCache::freeze`] once
    /// the fill is done (dropped by an insertion).
    grid: Option<Grid>,
}

/// Tolerance of the in-front test, as a fraction of a record's radius of
/// influence: points that sit a hair behind a record's tangent plane (one
/// curved surface, round-off) still use it.
const BEHIND_TOLERANCE: f32 = 0.05;

impl IrradianceCache {
    /// An empty cache for a scene within `min..max`.
    pub fn new(min: Vec3, max: Vec3, accuracy: f32, neighbour_clamp: bool) -> IrradianceCache {
        IrradianceCache {
            accuracy,
            neighbour_clamp,
            raw_radius_weights: true,
            records: Vec::new(),
            tree: Octree::new(min, max),
            grid: None,
        }
    }

    /// The records, in insertion order.
    pub fn records(&self) -> &[Record] {
        &self.records
    }

    /// Number of records.
    pub fn len(&self) -> usize {
        self.records.len()
    }

    /// Whether the cache holds no record.
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// Nodes of the octree (for the report).
    pub fn node_count(&self) -> usize {
        self.tree.node_count()
    }

    /// Append the cache to `w` (saved preprocessing): accuracy, clamping,
    /// the records field by field, and the octree as built (so lookups visit
    /// the records in the same order and sum to the same bits).
    pub fn write(&self, w: &mut crate::codec::Writer) {
        w.f32(self.accuracy);
        w.bool(self.neighbour_clamp);
        w.u64(self.records.len() as u64);
        for r in &self.records {
            for v in [r.p, r.n, r.e] {
                w.vec3(v);
            }
            for v in [r.r_raw, r.r, r.r_lo, r.r_hi] {
                w.f32(v);
            }
            for v in r.translational.iter().chain(&r.rotational) {
                w.vec3(*v);
            }
        }
        self.tree.write(w);
    }

    /// Read what [`IrradianceCache::write`] wrote.
    pub fn read(rd: &mut crate::codec::Reader) -> Result<IrradianceCache, String> {
        let accuracy = rd.f32()?;
        if !(accuracy > 0.0 && accuracy <= 1.0) {
            return Err("irradiance cache: damaged: accuracy out of range".into());
        }
        let neighbour_clamp = rd.bool()?;
        let n = rd.count(31 * 4)?;
        let mut records = Vec::with_capacity(n);
        for _ in 0..n {
            let (p, nn, e) = (rd.vec3()?, rd.vec3()?, rd.vec3()?);
            let (r_raw, r, r_lo, r_hi) = (rd.f32()?, rd.f32()?, rd.f32()?, rd.f32()?);
            let mut g = [Vec3::ZERO; 6];
            for v in g.iter_mut() {
                *v = rd.vec3()?;
            }
            // A record's sphere of influence indexes the lookup grid: a
            // negative or NaN radius, or a non-finite position, would give a
            // cell span that ends before it starts. (An infinite radius is
            // legal: `r_hi` is unbounded by default.)
            let finite = p.is_finite() && nn.is_finite() && e.is_finite();
            let radii_ok = [r_raw, r, r_lo, r_hi].iter().all(|v| *v >= 0.0);
            if !(finite && radii_ok && g.iter().all(|v| v.is_finite())) {
                return Err(format!(
                    "irradiance cache: damaged: record {} of {n} has a non-finite value or a negative or NaN radius",
                    records.len()
                ));
            }
            records.push(Record {
                p,
                n: nn,
                e,
                r_raw,
                r,
                r_lo,
                r_hi,
                translational: [g[0], g[1], g[2]],
                rotational: [g[3], g[4], g[5]],
            });
        }
        let tree = Octree::read(rd, n)?;
        let mut c = IrradianceCache {
            accuracy,
            neighbour_clamp,
            raw_radius_weights: true,
            records,
            tree,
            grid: None,
        };
        c.freeze();
        Ok(c)
    }

    /// Ward's weight of record `rec` at `(x, n)` (the seed, slide 41), or
    /// `None` if the record lies in front of the point (the point is behind
    /// the record's tangent plane) or faces away.
    fn weight(&self, rec: &Record, x: Vec3, n: Vec3) -> Option<f32> {
        let ndot = n.dot(rec.n);
        if !(ndot > 0.0) {
            return None;
        }
        let d = x - rec.p;
        let dist = d.length();
        if d.dot(n + rec.n) * 0.5 < -BEHIND_TOLERANCE * self.accuracy * rec.r {
            return None;
        }
        let eps = dist / rec.r + (1.0 - ndot).max(0.0).sqrt();
        if !(eps >= 0.0) {
            return None;
        }
        Some(if eps > 1e-7 { 1.0 / eps } else { 1e7 })
    }

    /// Interpolate at `(x, n)` over the records with `w > 1/(a * relax)`;
    /// `relax` 1 is the seed's rule, up to 2 widens it (for points the fill
    /// pass did not cover). `None` if no record qualifies.
    pub fn lookup(&self, x: Vec3, n: Vec3, relax: f32, gradients: bool) -> Option<Lookup> {
        let relax = relax.clamp(1.0, 2.0);
        let q = 1.0 / (self.accuracy * relax);
        let mut sum = glam::DVec3::ZERO;
        let mut wsum = 0.0f64;
        let mut wward = 0.0f64;
        let mut count = 0u32;
        let visit = |i: u32| {
            let rec = &self.records[i as usize];
            // w > q needs |x - x_i| / R_i < a relax: a cheap rejection of
            // the candidates whose sphere does not hold x.
            let reach = self.accuracy * relax * rec.r;
            if (x - rec.p).length_squared() >= reach * reach {
                return;
            }
            if let Some(w) = self.weight(rec, x, n) {
                if w > q {
                    let e = if gradients {
                        rec.extrapolate(x, n)
                    } else {
                        rec.e
                    };
                    let wi = if self.raw_radius_weights {
                        interpolation_weight(rec, x, n, w)
                    } else {
                        w
                    };
                    sum += e.as_dvec3() * wi as f64;
                    wsum += wi as f64;
                    wward += w as f64;
                    count += 1;
                }
            }
        };
        match &self.grid {
            Some(g) => g.for_each_near(x, relax > 1.0, visit),
            None => self.tree.for_each_near(x, 0.0, visit),
        }
        (count > 0).then(|| Lookup {
            irradiance: (sum / wsum).as_vec3(),
            weight: wward as f32,
            records: count,
        })
    }

    /// Build the read-only lookup grid (after the fill; see [`grid`]).
    /// Later lookups read it; an insertion drops it.
    pub fn freeze(&mut self) {
        let spheres: Vec<(Vec3, f32)> = self
            .records
            .iter()
            .map(|r| (r.p, self.accuracy * r.r))
            .collect();
        self.grid = Grid::build(&spheres);
    }

    /// Filter the records' irradiance over their neighbours: each record's
    /// `e` becomes the mean of the records' values extrapolated (with their
    /// gradients) to its own position and normal, over the records whose
    /// Ward error there `eps_j = |x_i - x_j| / R_j + sqrt(1 - N_i . N_j)`
    /// is below `a relax` (itself included, `eps = 0`), weighted by the
    /// linear falloff `1 - eps_j / (a relax)`, so that a neighbour at the
    /// edge of the reach adds nothing and the filtered irradiance is
    /// continuous in the records' values. A record's estimate from `n`
    /// hemisphere rays has a noise that does not average out over the
    /// camera samples (it is frozen in the cache), and Ward's interpolation
    /// with weights `1/eps` gives the nearest record nearly all the weight
    /// near its position: this averages each record with the few it
    /// overlaps, lowering that noise by about their number at the cost of
    /// a blur no wider than `relax` times the records' reach (measured on
    /// the plain Cornell box: BENCHMARKS.md, branch `irrfill`). `relax` in
    /// (0, 2] (the lookup grid's relaxed list bounds the reach); the
    /// positions, radii and gradients are unchanged, so the lookup grid
    /// stays valid. Every new value is computed from the old values, so the
    /// result does not depend on the record order or the thread count.
    /// Builds the grid first if need be; returns the mean number of
    /// records averaged per record.
    pub fn smooth(&mut self, relax: f32) -> f64 {
        use rayon::prelude::*;
        let relax = relax.clamp(1e-3, 2.0);
        if self.records.is_empty() {
            return 0.0;
        }
        if self.grid.is_none() {
            self.freeze();
        }
        let Some(grid) = &self.grid else {
            return 0.0;
        };
        let reach = self.accuracy * relax;
        let records = &self.records;
        let out: Vec<(Vec3, u32)> = records
            .par_iter()
            .map(|ri| {
                let mut sum = glam::DVec3::ZERO;
                let mut wsum = 0.0f64;
                let mut count = 0u32;
                grid.for_each_near(ri.p, true, |j| {
                    let rj = &records[j as usize];
                    let ndot = ri.n.dot(rj.n);
                    if !(ndot > 0.0) || !(rj.r > 0.0) {
                        return;
                    }
                    let d = ri.p - rj.p;
                    // Behind the other record's tangent plane, as in `weight`.
                    if d.dot(ri.n + rj.n) * 0.5 < -BEHIND_TOLERANCE * self.accuracy * rj.r {
                        return;
                    }
                    let eps = d.length() / rj.r + (1.0 - ndot).max(0.0).sqrt();
                    if !(eps < reach) {
                        return;
                    }
                    let k = (1.0 - eps / reach) as f64;
                    sum += rj.extrapolate(ri.p, ri.n).as_dvec3() * k;
                    wsum += k;
                    count += 1;
                });
                if wsum > 0.0 {
                    ((sum / wsum).as_vec3(), count)
                } else {
                    (ri.e, 1)
                }
            })
            .collect();
        let mut total = 0u64;
        for (r, (e, c)) in self.records.iter_mut().zip(out) {
            if e.is_finite() {
                r.e = e;
            }
            total += c as u64;
        }
        total as f64 / self.records.len() as f64
    }

    /// List entries of the lookup grid (0 before [`IrradianceCache::freeze`]).
    pub fn grid_entries(&self) -> usize {
        self.grid.as_ref().map_or(0, |g| g.entries())
    }

    /// Whether some record qualifies at `(x, n)` (the seed, slide 42).
    pub fn covers(&self, x: Vec3, n: Vec3) -> bool {
        let q = 1.0 / self.accuracy;
        let mut found = false;
        self.tree.for_each_near(x, 0.0, |i| {
            if !found {
                let rec = &self.records[i as usize];
                found = self.weight(rec, x, n).is_some_and(|w| w > q);
            }
        });
        found
    }

    /// The irradiance of the nearest record within `radius` of `x` whose
    /// normal is within about 25 degrees of `n` and which is not in front of
    /// `x` (the weight's side test): the last resort of a cache whose fill
    /// a time budget cut short, cheaper than a record made on the spot.
    pub fn nearest_agreeing(&self, x: Vec3, n: Vec3, radius: f32) -> Option<Vec3> {
        let mut best: Option<(f32, Vec3)> = None;
        self.tree.for_each_near(x, radius, |i| {
            let rec = &self.records[i as usize];
            let d = rec.p - x;
            let d2 = d.length_squared();
            if d2 <= radius * radius
                && rec.n.dot(n) >= 0.9
                && d.dot(n + rec.n) >= -0.05 * d2.sqrt()
                && best.is_none_or(|(b, _)| d2 < b)
            {
                best = Some((d2, rec.e));
            }
        });
        best.map(|(_, e)| e)
    }

    /// Whether a record lies within `radius` of `x` (for the overlay).
    pub fn record_within(&self, x: Vec3, radius: f32) -> bool {
        let mut found = false;
        self.tree.for_each_near(x, radius, |i| {
            found |= (self.records[i as usize].p - x).length() <= radius;
        });
        found
    }

    /// Add a record. With neighbour clamping, the new record's and its
    /// overlapping neighbours' `R` are limited by each other's plus their
    /// distance (Křivánek et al. 2006), then re-clamped to their spacing
    /// bounds.
    pub fn insert(&mut self, mut rec: Record) {
        if self.neighbour_clamp {
            let mut near = Vec::new();
            let reach = self.accuracy * rec.r;
            self.tree.for_each_near(rec.p, reach, |i| near.push(i));
            for &i in &near {
                let other = &self.records[i as usize];
                let d = (other.p - rec.p).length();
                if d < self.accuracy * (other.r + rec.r) {
                    rec.r_raw = rec.r_raw.min(other.r_raw + d);
                }
            }
            rec.r = clamp_r(rec.r_raw, rec.r_lo, rec.r_hi);
            for &i in &near {
                let other = &mut self.records[i as usize];
                let d = (other.p - rec.p).length();
                if d < self.accuracy * (other.r + rec.r) && other.r_raw > rec.r_raw + d {
                    other.r_raw = rec.r_raw + d;
                    other.r = clamp_r(other.r_raw, other.r_lo, other.r_hi);
                }
            }
        }
        self.grid = None;
        let id = self.records.len() as u32;
        self.tree.insert(id, rec.p, self.accuracy * rec.r);
        self.records.push(rec);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A saved cache whose record has a negative radius (the `preprocess`
    /// fuzzer's overflow in the lookup grid's cell count) or a NaN
    /// irradiance is refused as damaged; the same cache with sane values
    /// reads back (the bytes differ only in that field).
    #[test]
    fn read_refuses_negative_radii_and_non_finite_records() {
        let bytes = |r: f32, e: f32| {
            let mut c = IrradianceCache::new(Vec3::splat(-1.0), Vec3::ONE, 0.2, false);
            c.insert(rec(Vec3::ZERO, Vec3::Z, 1.0, 0.5));
            c.insert(rec(Vec3::new(0.3, 0.0, 0.0), Vec3::Z, 2.0, 0.4));
            c.records[1].r = r;
            c.records[1].e = Vec3::splat(e);
            let mut w = crate::codec::Writer::default();
            c.write(&mut w);
            w.bytes
        };
        let read = |b: &[u8]| IrradianceCache::read(&mut crate::codec::Reader::new(b, "test"));
        assert!(read(&bytes(0.4, 2.0)).is_ok());
        for (r, e) in [
            (-0.4, 2.0),
            (f32::NAN, 2.0),
            (0.4, f32::NAN),
            (0.4, f32::INFINITY),
        ] {
            let err = read(&bytes(r, e)).err().expect("refused");
            assert!(err.contains("record 1 of 2"), "{err}");
        }
    }

    fn rec(p: Vec3, n: Vec3, e: f32, r: f32) -> Record {
        let s = HemisphereSample {
            irradiance: Vec3::splat(e),
            harmonic_mean_distance: r,
            translational: [Vec3::ZERO; 3],
            rotational: [Vec3::ZERO; 3],
        };
        Record::new(p, n, &s, 0.0, f32::INFINITY)
    }

    /// A jittered grid of records on the plane z = 0 (normal +z, R = 0.3,
    /// `a` = 0.1, so each reaches 0.03, and 0.06 smoothed at 2, and the
    /// grid's 0.05 spacing puts a few within reach of each other),
    /// irradiance `value(p) + noise`.
    fn plane_records(value: impl Fn(Vec3) -> f32, grad: Vec3, noise: f32) -> IrradianceCache {
        let mut c = IrradianceCache::new(Vec3::splat(-1.0), Vec3::ONE, 0.1, false);
        let mut st = 7u64;
        let mut rnd = || {
            st = crate::sampling::mix64(st);
            crate::sampling::u64_to_unit_f32(st)
        };
        for i in 0..20 {
            for j in 0..20 {
                let p = Vec3::new(
                    -0.5 + 0.05 * (i as f32 + 0.5 * rnd()),
                    -0.5 + 0.05 * (j as f32 + 0.5 * rnd()),
                    0.0,
                );
                let s = HemisphereSample {
                    irradiance: Vec3::splat(value(p) + noise * (rnd() - 0.5)),
                    harmonic_mean_distance: 0.3,
                    translational: [grad; 3],
                    rotational: [Vec3::ZERO; 3],
                };
                c.insert(Record::new(p, Vec3::Z, &s, 0.0, f32::INFINITY));
            }
        }
        c
    }

    /// Smoothing keeps a field its gradients extrapolate exactly: records
    /// of the linear irradiance `2 + x + 0.5 y` with that gradient are each
    /// the mean of neighbours that all extrapolate to its own value, so they
    /// must not move (tolerance 1e-5 of ~2: f32 rounding of a few terms).
    #[test]
    fn smoothing_keeps_a_linear_field() {
        let f = |p: Vec3| 2.0 + p.x + 0.5 * p.y;
        let mut c = plane_records(f, Vec3::new(1.0, 0.5, 0.0), 0.0);
        let n = c.smooth(2.0);
        assert!(n > 2.0, "each record averaged with {n} records");
        for r in c.records() {
            assert!(
                (r.e.x - f(r.p)).abs() < 1e-5,
                "{} against {}",
                r.e.x,
                f(r.p)
            );
        }
    }

    /// Smoothing lowers independent record noise: with a constant field and
    /// noise uniform in +-0.5, each record averaged over its neighbours
    /// (4.4 records each here, about the 5-6 of the Cornell box's budget
    /// caches; with the linear falloff the effective count is ~2.3) keeps
    /// about 1/sqrt(n_eff) of its error: measured 1.53x lower RMS. The bound,
    /// 1.3x, fails if the neighbours are not found or not weighted in (1x).
    #[test]
    fn smoothing_lowers_record_noise() {
        let rms = |c: &IrradianceCache| {
            let s: f64 = c
                .records()
                .iter()
                .map(|r| ((r.e.x - 1.0) as f64).powi(2))
                .sum();
            (s / c.len() as f64).sqrt()
        };
        let mut c = plane_records(|_| 1.0, Vec3::ZERO, 1.0);
        let before = rms(&c);
        let n = c.smooth(2.0);
        let after = rms(&c);
        assert!(n > 3.0, "each record averaged with {n} records");
        assert!(after * 1.3 < before, "RMS error {before} -> {after}");
        // The lookups read the smoothed values: at a record's own position
        // its weight (1e7) outweighs the rest by 1e5 or more.
        let r = c.records()[57];
        let l = c.lookup(r.p, Vec3::Z, 1.0, false).unwrap();
        assert!(
            (l.irradiance.x - r.e.x).abs() < 1e-3,
            "{} against {}",
            l.irradiance.x,
            r.e.x
        );
    }

    #[test]
    fn weights_follow_ward() {
        let mut c = IrradianceCache::new(Vec3::splat(-1.0), Vec3::ONE, 0.2, false);
        c.insert(rec(Vec3::ZERO, Vec3::Z, 3.0, 1.0));
        // At distance 0.1 with the same normal: w = 1/0.1 = 10 > 1/0.2.
        let l = c
            .lookup(Vec3::new(0.1, 0.0, 0.0), Vec3::Z, 1.0, false)
            .unwrap();
        assert!((l.weight - 10.0).abs() < 1e-3 && l.irradiance == Vec3::splat(3.0));
        // At 0.25: w = 4 < 5, not used; relaxed 2x (q = 2.5) it is.
        assert!(c
            .lookup(Vec3::new(0.25, 0.0, 0.0), Vec3::Z, 1.0, false)
            .is_none());
        assert!(c
            .lookup(Vec3::new(0.25, 0.0, 0.0), Vec3::Z, 2.0, false)
            .is_some());
        // A normal at 60 degrees: sqrt(1 - 0.5) = 0.707 > 0.2.
        let n60 = Vec3::new(3f32.sqrt() / 2.0, 0.0, 0.5);
        assert!(!c.covers(Vec3::ZERO, n60));
        // Behind the record's plane (below z = 0 beyond the tolerance).
        assert!(!c.covers(Vec3::new(0.0, 0.0, -0.05), Vec3::Z));
        assert!(c.covers(Vec3::new(0.0, 0.0, 0.05), Vec3::Z));
    }

    #[test]
    fn interpolation_is_a_weighted_mean() {
        let mut c = IrradianceCache::new(Vec3::splat(-1.0), Vec3::ONE, 0.5, false);
        c.insert(rec(Vec3::new(-0.1, 0.0, 0.0), Vec3::Z, 1.0, 1.0));
        c.insert(rec(Vec3::new(0.3, 0.0, 0.0), Vec3::Z, 2.0, 1.0));
        // At x = 0: w1 = 10, w2 = 1/0.3; E = (10*1 + 3.33*2) / 13.33 = 1.25.
        let l = c.lookup(Vec3::ZERO, Vec3::Z, 1.0, false).unwrap();
        assert!((l.irradiance.x - 1.25).abs() < 1e-5, "{l:?}");
        assert_eq!(l.records, 2);
    }

    #[test]
    fn neighbour_clamping_makes_r_lipschitz() {
        let mut c = IrradianceCache::new(Vec3::splat(-10.0), Vec3::splat(10.0), 0.5, true);
        c.insert(rec(Vec3::ZERO, Vec3::Z, 1.0, 8.0));
        // A record in a corner, R = 0.1, at distance 1: the first one's R
        // drops to 1.1 and the new one keeps 0.1.
        c.insert(rec(Vec3::new(1.0, 0.0, 0.0), Vec3::Z, 1.0, 0.1));
        assert!(
            (c.records()[0].r - 1.1).abs() < 1e-5,
            "{:?}",
            c.records()[0]
        );
        assert!((c.records()[1].r - 0.1).abs() < 1e-6);
        for a in c.records() {
            for b in c.records() {
                assert!(a.r <= b.r + (a.p - b.p).length() + 1e-5);
            }
        }
    }

    /// An edge at x = 0: a record beside it (x = 0.02, E = 0, its harmonic
    /// mean distance 0.02 as next to a real edge) that the minimum spacing
    /// stretches to R = 0.5, and two records farther out (x = 0.3 and 0.45,
    /// E = 1, R = 1, unstretched); a = 0.5. At x = 0.25 the edge record
    /// still qualifies (w = 0.5 / 0.23 > 2). With Ward's weight from the
    /// stretched R it pulls the mean to 0.9 (its value bleeds outward, as
    /// the pixels beside the Cornell box's edges were 10-25% dark); with
    /// its own distance it weighs 1/25 of that and the mean is within 0.01
    /// of 1 (tolerance: a tenth of the bleed). Right beside the edge record
    /// (x = 0.0201) it still dominates (mean below 0.2).
    #[test]
    fn stretched_records_do_not_bleed_outward() {
        let make = |raw: bool| {
            let mut c = IrradianceCache::new(Vec3::splat(-2.0), Vec3::splat(2.0), 0.5, false);
            c.raw_radius_weights = raw;
            for (x, e, r) in [
                (0.02f32, 0.0f32, 0.02f32),
                (0.3, 1.0, 1.0),
                (0.45, 1.0, 1.0),
            ] {
                let s = HemisphereSample {
                    irradiance: Vec3::splat(e),
                    harmonic_mean_distance: r,
                    translational: [Vec3::ZERO; 3],
                    rotational: [Vec3::ZERO; 3],
                };
                c.insert(Record::new(Vec3::new(x, 0.0, 0.0), Vec3::Z, &s, 0.5, 10.0));
            }
            c.freeze();
            c
        };
        let at = |c: &IrradianceCache, x: f32| {
            let l = c
                .lookup(Vec3::new(x, 0.0, 0.0), Vec3::Z, 1.0, false)
                .unwrap();
            (l.irradiance.x, l.records)
        };
        let (old, n_old) = at(&make(false), 0.25);
        let (new, n_new) = at(&make(true), 0.25);
        assert_eq!((n_old, n_new), (3, 3), "the same records qualify");
        assert!((new - 1.0).abs() < 0.01, "raw weights: {new}");
        assert!(old < 0.95, "stretched weights: {old}");
        let (edge, _) = at(&make(true), 0.0201);
        assert!(edge < 0.2, "beside the edge record: {edge}");
    }

    #[test]
    fn spacing_clamp_bounds_r() {
        let s = HemisphereSample {
            irradiance: Vec3::ONE,
            harmonic_mean_distance: 1e-9,
            translational: [Vec3::ZERO; 3],
            rotational: [Vec3::ZERO; 3],
        };
        assert_eq!(Record::new(Vec3::ZERO, Vec3::Z, &s, 0.5, 4.0).r, 0.5);
        let s = HemisphereSample {
            harmonic_mean_distance: f32::INFINITY,
            ..s
        };
        assert_eq!(Record::new(Vec3::ZERO, Vec3::Z, &s, 0.5, 4.0).r, 4.0);
    }
}
