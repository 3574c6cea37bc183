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
use super::photon::{decode_direction, encode_direction, Photon};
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
    if map.is_empty() {
        return Vec3::ZERO;
    }
    let Some(r2) = disc_search(map, x, n, params, buf) else {
        return Vec3::ZERO;
    };
    let mut sum = glam::DVec3::ZERO;
    for (i, d2) in buf.iter() {
        let ph = map.photon(i);
        sum += (ph.power() * filter_weight(params.filter, d2, r2)).as_dvec3();
    }
    (sum / (std::f64::consts::PI * r2 as f64)).as_vec3()
}

/// The radiance photons and how they were made.
#[derive(Debug, Default)]
pub struct RadianceMap {
    map: PhotonMap,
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
        self.map.write(w);
    }

    /// Read what [`RadianceMap::write`] wrote.
    pub fn read(r: &mut crate::codec::Reader) -> Result<RadianceMap, String> {
        let fraction = r.f32()?;
        let millis = r.f64()?;
        if !(fraction > 0.0 && fraction <= 1.0) {
            return Err("radiance photons: damaged: fraction out of range".into());
        }
        Ok(RadianceMap {
            map: PhotonMap::read(r)?,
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
        let photons: Vec<Photon> = picked
            .par_chunks(1024)
            .map_init(
                || Nearest::new(params.k),
                |buf, chunk| {
                    if deadline.is_some_and(|d| std::time::Instant::now() >= d) {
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
                            let e = irradiance_estimate(global, p.position, n, params, buf);
                            Photon::new(p.position, e, n)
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

    /// The radiance photons (for tests): position, irradiance, normal.
    pub fn photons(&self) -> impl Iterator<Item = (Vec3, Vec3, Vec3)> + '_ {
        self.map
            .photons()
            .iter()
            .map(|p| (p.position(), p.power(), p.direction()))
    }
}
