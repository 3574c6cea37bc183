//! Precomputed irradiance (Christensen, "Faster photon map global
//! illumination", JGT 4(3), 1999): after the photon pass, the k-nearest
//! irradiance estimate is computed once at a fraction of the global map's
//! photons, and a final-gather ray then reads the **one** nearest of these
//! "radiance photons" whose normal agrees with the surface it hit, instead of
//! running a k-nearest search of its own.
//!
//! Each radiance photon is stored in the seed's 20-byte [`Photon`]: the
//! position, the irradiance `E` (W/m²) as RGBE where the photon keeps its
//! power, and the surface normal (on the side the photon arrived from) where
//! the photon keeps its travel direction (within 0.79°). They live in their
//! own left-balanced kd-tree, so the memory is 20 bytes per radiance photon
//! on top of the global map's 20 per photon (+25% at the default fraction).
//!
//! **Fraction.** The default is 1/4, as Christensen (400k photons, 100k
//! precomputed) and Radiance (`mkpmap -apP 0.25`) use; pbrt-v2 takes 1/8.
//! With k = 50 the estimates at neighbouring photons share most of their
//! photons, so the value varies over a distance of about the estimate's
//! radius; a quarter of the photons puts about k/4 ≈ 12 radiance photons
//! inside every estimate disc, so the nearest one is always well inside the
//! region its value describes, while the precomputation costs a quarter of
//! one k-NN search per photon (measured in BENCHMARKS.md: a few percent of
//! the time it saves). 1/8 halves that cost and the memory but puts the
//! nearest radiance photon up to 1.4x farther away, which shows as larger
//! blotches where the irradiance changes quickly (contact shadows).
//!
//! **Which photons.** Every `1/fraction`-th photon in tracing order (a
//! stratified subset: consecutive photons come from unrelated light paths),
//! so the selection is the same for any thread count.
//!
//! **Radius.** Each radiance photon also keeps its estimate's radius, as a
//! 14-bit fraction of the search limit in the photon's user flags
//! ([`FLAG_USER_MASK`]), for [`RadianceMap::lookup_in_own_disc`]: a sharp
//! caustic's value describes only the small disc its photons fill, and the
//! nearest radiance photon may lie across the caustic's edge.
//!
//! **Lookup.** The nearest radiance photon within `max_dist2` whose stored
//! normal is within [`NORMAL_COS`] of the query's and which lies within the
//! estimate's disc (the same tangent-plane slab as [`super::estimate`]), so
//! a photon on the far side of a thin wall or on the perpendicular wall of a
//! corner is not read. None found: the caller falls back to the full
//! estimate.

use glam::Vec3;
use rayon::prelude::*;

use super::estimate::{disc_search, filter_weight, EstimateParams};
use super::kdtree::{Nearest, PhotonMap};
use super::photon::{decode_direction, encode_direction, Photon, FLAG_USER_MASK};
use super::trace::RawPhoton;

/// Least cosine between a radiance photon's normal and the query's
/// (about 25°): flat walls agree exactly, a sphere of radius R keeps
/// photons within 0.4 R along its surface, and the two walls of a corner
/// (90°) never mix.
pub const NORMAL_COS: f32 = 0.9;

/// The default fraction of global photons that get a precomputed value.
pub const DEFAULT_FRACTION: f32 = 0.25;

/// Irradiance at `x` on the side `n` (unit) faces, from the photons of
/// `map` that arrived from that side and lie in the estimate's disc: the
/// k-nearest estimate `E ~ sum_p w_p dPhi_p / (pi r^2)` (the seed's slide 56
/// without the BSDF).
pub fn irradiance_estimate(
    map: &PhotonMap,
    x: Vec3,
    n: Vec3,
    params: &EstimateParams,
    buf: &mut Nearest,
) -> Vec3 {
    irradiance_and_radius(map, x, n, params, buf).0
}

/// [`irradiance_estimate`] and the estimate's radius squared (0 where it
/// found no photon).
fn irradiance_and_radius(
    map: &PhotonMap,
    x: Vec3,
    n: Vec3,
    params: &EstimateParams,
    buf: &mut Nearest,
) -> (Vec3, f32) {
    if map.is_empty() {
        return (Vec3::ZERO, 0.0);
    }
    let Some(r2) = disc_search(map, x, n, params, buf) else {
        return (Vec3::ZERO, 0.0);
    };
    let mut sum = glam::DVec3::ZERO;
    for (i, d2) in buf.iter_inside() {
        let ph = map.photon(i);
        sum += (ph.power() * filter_weight(params.filter, d2, r2)).as_dvec3();
    }
    ((sum / (std::f64::consts::PI * r2 as f64)).as_vec3(), r2)
}

/// Steps of the radius fraction in a radiance photon's 14 user flag bits.
const RADIUS_STEPS: f32 = ((FLAG_USER_MASK >> 2) as f32).round();

/// The user flag bits for an estimate radius `sqrt(r2)` under the search
/// limit `sqrt(limit2)`: the fraction rounded up (a stored radius is never
/// below the estimate's), at least one step.
fn radius_flags(r2: f32, limit2: f32) -> u16 {
    let f = if limit2 > 0.0 {
        (r2 / limit2).sqrt()
    } else {
        1.0
    };
    let s = (f * RADIUS_STEPS).ceil().clamp(1.0, RADIUS_STEPS);
    (s as u16) << 2
}

/// The radiance photons and how they were made.
#[derive(Debug, Default)]
pub struct RadianceMap {
    map: PhotonMap,
    /// The estimates' search limit (squared), which the radii in the
    /// photons' flags are fractions of.
    limit2: f32,
    /// Fraction of the global photons precomputed.
    pub fraction: f32,
    /// Time the precomputation took.
    pub millis: f64,
}

impl RadianceMap {
    /// Append the map to `w` (saved preprocessing; see [`PhotonMap::write`]).
    pub fn write(&self, w: &mut crate::codec::Writer) {
        w.f32(self.fraction);
        w.f64(self.millis);
        w.f32(self.limit2);
        self.map.write(w);
    }

    /// Read what [`RadianceMap::write`] wrote.
    pub fn read(r: &mut crate::codec::Reader) -> Result<RadianceMap, String> {
        let fraction = r.f32()?;
        let millis = r.f64()?;
        let limit2 = r.f32()?;
        if !(fraction > 0.0 && fraction <= 1.0) {
            return Err("radiance photons: damaged: fraction out of range".into());
        }
        if !(limit2 >= 0.0) {
            return Err("radiance photons: damaged: negative search limit".into());
        }
        Ok(RadianceMap {
            map: PhotonMap::read(r)?,
            limit2,
            fraction,
            millis,
        })
    }

    /// Precompute the irradiance at every `round(1/fraction)`-th photon of
    /// `raw` (the photons `global` was built from) with `params`.
    pub fn build(
        global: &PhotonMap,
        raw: &[RawPhoton],
        fraction: f32,
        params: &EstimateParams,
    ) -> RadianceMap {
        RadianceMap::build_until(global, raw, fraction, params, None)
    }

    /// [`RadianceMap::build`] that stops at `deadline` (a time budget's
    /// share): chunks of photons not started by then get no radiance
    /// photon. The photons are in tracing order, which is unrelated to
    /// their position, so the ones done are a thinner but still uniform
    /// subset (`fraction` is then what was done).
    pub fn build_until(
        global: &PhotonMap,
        raw: &[RawPhoton],
        fraction: f32,
        params: &EstimateParams,
        deadline: Option<std::time::Instant>,
    ) -> RadianceMap {
        let t = std::time::Instant::now();
        let stride = if fraction > 0.0 {
            (1.0 / fraction).round().max(1.0) as usize
        } else {
            return RadianceMap::default();
        };
        let picked: Vec<&RawPhoton> = raw.iter().step_by(stride).collect();
        // The first chunk runs whatever the clock says, so that a map
        // asked for under a deadline is never empty: on a loaded pool the
        // chunks may all start after it (irrcache's test of the budget's
        // caustic precomputation saw 0 photons with 3 other tests running).
        let photons: Vec<Photon> = picked
            .par_chunks(1024)
            .enumerate()
            .map_init(
                || Nearest::new(params.k),
                |buf, (i, chunk)| {
                    if i > 0 && deadline.is_some_and(|d| std::time::Instant::now() >= d) {
                        return Vec::new();
                    }
                    chunk
                        .iter()
                        .map(|p| {
                            // The estimate with the normal as stored (within
                            // 0.79 degrees), so that the value is the one the
                            // stored photon describes.
                            let (t, f) = encode_direction(p.normal);
                            let n = decode_direction(t, f);
                            let (e, r2) = irradiance_and_radius(global, p.position, n, params, buf);
                            let mut ph = Photon::new(p.position, e, n);
                            ph.set_flags(radius_flags(r2, params.max_dist2));
                            ph
                        })
                        .collect::<Vec<_>>()
                },
            )
            .flatten()
            .collect();
        let fraction = if deadline.is_some() && !raw.is_empty() {
            (photons.len() as f32 / raw.len() as f32).clamp(f32::MIN_POSITIVE, 1.0)
        } else {
            1.0 / stride as f32
        };
        RadianceMap {
            map: PhotonMap::build(photons),
            limit2: params.max_dist2,
            fraction,
            millis: t.elapsed().as_secs_f64() * 1e3,
        }
    }

    /// Seconds one irradiance estimate takes on one thread, timed over up
    /// to `n` photons of `raw` spread over the list (a budget's pilot of the
    /// precomputation's cost, which is `raw.len() * fraction` such estimates).
    pub fn time_per_estimate(
        global: &PhotonMap,
        raw: &[RawPhoton],
        params: &EstimateParams,
        n: usize,
    ) -> f64 {
        if raw.is_empty() || n == 0 {
            return 0.0;
        }
        let stride = (raw.len() / n).max(1);
        let mut buf = Nearest::new(params.k);
        let t = std::time::Instant::now();
        let mut done = 0usize;
        for p in raw.iter().step_by(stride).take(n) {
            let e = irradiance_estimate(global, p.position, p.normal, params, &mut buf);
            std::hint::black_box(e);
            done += 1;
        }
        t.elapsed().as_secs_f64() / done.max(1) as f64
    }

    /// The share of the source map's photons that got a radiance photon, for
    /// the log: `1 in N`, or what happened when none did (a deadline that
    /// came before the first chunk of estimates, or no photons at all).
    pub fn share_text(&self) -> String {
        if self.is_empty() {
            "none: no stored photon to precompute from".into()
        } else {
            format!("1 in {}", (1.0 / self.fraction).round())
        }
    }

    /// Number of radiance photons.
    pub fn len(&self) -> usize {
        self.map.len()
    }

    /// Whether there are no radiance photons.
    pub fn is_empty(&self) -> bool {
        self.map.is_empty()
    }

    /// Bytes held (20 per radiance photon plus the tree's own).
    pub fn bytes(&self) -> usize {
        self.map.bytes()
    }

    /// The precomputed irradiance of the nearest radiance photon within
    /// `max_dist2` of `x` whose normal agrees with `n` (unit, on the side
    /// the query looks from) and which lies within `half` of the tangent
    /// plane; `None` if there is none. Of several at the same distance, the
    /// one [`PhotonMap::nearest_filtered`] documents.
    pub fn lookup(&self, x: Vec3, n: Vec3, max_dist2: f32, half: f32) -> Option<Vec3> {
        let (i, _) = self.map.nearest_filtered(x, max_dist2, |ph| {
            (ph.position() - x).dot(n).abs() <= half && ph.direction().dot(n) >= NORMAL_COS
        })?;
        Some(self.map.photon(i).power())
    }

    /// [`Self::lookup`] among the radiance photons whose own estimate's
    /// disc, scaled by `reach`, contains `x`: the nearest agreeing one with
    /// `|x - p| <= reach r_p`, `r_p` its estimate's radius (stored rounded
    /// up to 1/16383 of the search limit). Where the value changes within an
    /// estimate's radius (a sharp caustic's edge) a query is then never
    /// given the value of a photon whose estimate did not reach it.
    pub fn lookup_in_own_disc(
        &self,
        x: Vec3,
        n: Vec3,
        max_dist2: f32,
        half: f32,
        reach: f32,
    ) -> Option<Vec3> {
        let scale2 = reach * reach * self.limit2 / (RADIUS_STEPS * RADIUS_STEPS);
        let (i, _) = self.map.nearest_filtered(x, max_dist2, |ph| {
            let d = ph.position() - x;
            let s = (ph.flags() >> 2) as f32;
            d.dot(n).abs() <= half
                && ph.direction().dot(n) >= NORMAL_COS
                && d.length_squared() <= s * s * scale2
        })?;
        Some(self.map.photon(i).power())
    }

    /// The estimate radius stored with each radiance photon, in the order
    /// of [`Self::photons`] (for tests).
    pub fn radii(&self) -> impl Iterator<Item = f32> + '_ {
        let step = self.limit2.sqrt() / RADIUS_STEPS;
        self.map
            .photons()
            .iter()
            .map(move |p| (p.flags() >> 2) as f32 * step)
    }

    /// The radiance photons (for tests): position, irradiance, normal.
    pub fn photons(&self) -> impl Iterator<Item = (Vec3, Vec3, Vec3)> + '_ {
        self.map
            .photons()
            .iter()
            .map(|p| (p.position(), p.power(), p.direction()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::photon::estimate::Filter;

    /// A caustic with a sharp edge on the plane z = 0: 20,000 photons in
    /// the half square x < 0 and 400 in x > 0 (50x dimmer), all arriving
    /// from above. Radiance photons at a quarter of them, k = 50.
    ///
    /// 1. Each stored radius is the estimate's own (the `k`-th photon's
    ///    distance, found again by [`disc_search`]) rounded up to one step
    ///    of 1/16383 of the search limit: never below it, at most one step
    ///    above.
    /// 2. [`RadianceMap::lookup_in_own_disc`] against brute force over every
    ///    radiance photon at 2,000 points, half within 0.1 of the edge: the
    ///    same photon (value), or none where brute force finds none. Ties
    ///    (two radiance photons at one distance) are not drawn by random
    ///    positions.
    /// 3. On the dim side within 0.05 of the edge the plain nearest lookup
    ///    reads a bright photon's value for some points (the failure the
    ///    own disc avoids), the own-disc lookup never one whose disc does
    ///    not hold the point (checked in 2).
    #[test]
    fn own_disc_lookup_is_brute_force_and_radii_are_the_estimates() {
        let mut st = 0x0c4u64;
        let mut rnd = || {
            st = crate::sampling::mix64(st);
            crate::sampling::u64_to_unit_f32(st)
        };
        let mut raw = Vec::new();
        for i in 0..20_400 {
            let x = if i < 20_000 { -rnd() } else { rnd() };
            raw.push(RawPhoton {
                position: Vec3::new(x, 2.0 * rnd() - 1.0, 0.0),
                power: Vec3::splat(1e-4),
                direction: Vec3::new(0.3 * (rnd() - 0.5), 0.3 * (rnd() - 0.5), -1.0).normalize(),
                bounce: 2,
                normal: Vec3::Z,
            });
        }
        // Interleave bright and dim in tracing order, as a pass would.
        let mut j = 0;
        for i in (0..raw.len()).step_by(51) {
            if j < 400 {
                raw.swap(i, 20_000 + j);
                j += 1;
            }
        }
        let map = PhotonMap::build_from_raw(&raw);
        let params = EstimateParams {
            k: 50,
            max_dist2: 0.3 * 0.3,
            filter: Filter::Box,
            disc: 0.1,
        };
        let rm = RadianceMap::build(&map, &raw, 0.25, &params);
        assert_eq!(rm.len(), 5_100);
        assert_eq!(rm.share_text(), "1 in 4");
        // A deadline already past: the first chunk of 1024 estimates still
        // runs (a map asked for is never empty, however loaded the pool),
        // no other, and the fraction is what was done (1024 of 20,400
        // photons: "1 in 20", not the asked-for 1 in 4); its estimates are
        // those of a build over the first 4096 photons (whose stride-4 picks
        // are the first chunk's), bit for bit.
        let first =
            RadianceMap::build_until(&map, &raw, 0.25, &params, Some(std::time::Instant::now()));
        assert_eq!(first.len(), 1024);
        assert_eq!(first.share_text(), "1 in 20");
        let mut a: Vec<_> = first
            .photons()
            .map(|(p, e, n)| (p.to_array(), e.to_array(), n.to_array()))
            .collect();
        let mut b: Vec<_> = RadianceMap::build(&map, &raw[..4096], 0.25, &params)
            .photons()
            .map(|(p, e, n)| (p.to_array(), e.to_array(), n.to_array()))
            .collect();
        a.sort_by(|x, y| x.partial_cmp(y).unwrap());
        b.sort_by(|x, y| x.partial_cmp(y).unwrap());
        assert_eq!(a, b);
        // No photon at all: an empty map, and the log says why.
        let empty =
            RadianceMap::build_until(&map, &[], 0.25, &params, Some(std::time::Instant::now()));
        assert!(empty.is_empty());
        assert!(
            empty.share_text().starts_with("none"),
            "{}",
            empty.share_text()
        );
        let step = params.max_dist2.sqrt() / RADIUS_STEPS;
        let mut buf = Nearest::new(64);
        let pr: Vec<_> = rm.photons().zip(rm.radii()).collect();
        for ((p, _, n), r) in pr.iter().step_by(7) {
            let r2 = disc_search(&map, *p, *n, &params, &mut buf).unwrap();
            let own = r2.sqrt();
            assert!(
                *r >= own * (1.0 - 1e-6) && *r <= own + step * 1.01,
                "stored radius {r}, estimate's {own}"
            );
        }
        let half = params.disc * params.max_dist2.sqrt();
        let (mut leaks, mut near_edge) = (0, 0);
        for q in 0..2000 {
            let x = if q % 2 == 0 {
                0.2 * rnd() - 0.1
            } else {
                2.0 * rnd() - 1.0
            };
            let x = Vec3::new(x, 1.6 * rnd() - 0.8, 0.0);
            let got = rm.lookup_in_own_disc(x, Vec3::Z, params.max_dist2, half, 1.0);
            let want = pr
                .iter()
                .filter(|((p, _, _), r)| {
                    let d2 = (*p - x).length_squared();
                    d2 <= params.max_dist2 && d2.sqrt() <= *r
                })
                .min_by(|a, b| {
                    (a.0 .0 - x)
                        .length_squared()
                        .total_cmp(&(b.0 .0 - x).length_squared())
                })
                .map(|((_, e, _), _)| *e);
            assert_eq!(got, want, "query {q} at {x}");
            if x.x > 0.0 && x.x < 0.05 {
                near_edge += 1;
                let plain = rm.lookup(x, Vec3::Z, params.max_dist2, half).unwrap();
                let dim = want.map_or(0.0, |e| e.x);
                if plain.x > 10.0 * dim.max(1e-9) {
                    leaks += 1;
                }
            }
        }
        eprintln!("{leaks} of {near_edge} dim-side points near the edge read a bright value by the plain lookup");
        assert!(near_edge > 100 && leaks > 0);
    }
}
