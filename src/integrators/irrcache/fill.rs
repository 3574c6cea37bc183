//! The fill pass of [`IrrCache`](super::IrrCache) (the module notes give
//! its order and its determinism), and the record it computes at a diffuse
//! point.

use std::time::Instant;

use rayon::prelude::*;

use super::{quartiles, DiffusePoint, First, Inner, IrrCache};
use crate::cache::{sample_hemisphere_refined, IrradianceCache, Record, Refined};
use crate::geometry::Frame;
use crate::integrators::{Context, Stats};
use crate::sampling::{mix64, u64_to_unit_f32, Sampler};

/// Pixels per fill batch: few enough that records computed in one batch
/// rarely overlap, enough to keep the workers busy.
pub(super) const FILL_BATCH: usize = 64;
/// Sampler stream tags, apart from the camera samples'.
const TAG_FILL: u64 = 0x1ca5_f111;
const TAG_RECORD: u64 = 0x1ca5_3ec0;
const TAG_JITTER: u64 = 0x1ca5_d1e7;
/// Rays a refined stratum gets each time the second round picks it (its
/// first ray stays in its mean: `sample_hemisphere_refined`).
const REFINE_PER_STRATUM: u32 = 4;

/// Where in its pixel fill position `q` looks (0 the centre, 1-4 the
/// centres of the pixel's quarters), jittered by up to an eighth of a pixel
/// in each axis by `key`'s hash (deterministic). Without the jitter the
/// positions sit on the image's symmetry lines, and in a symmetric view
/// (the Cornell box's camera on the room's axis, a square film) the room's
/// receding edges project onto the image diagonals, through the pixel
/// centres: those camera rays hit an edge exactly, and a record made on
/// the edge loses its rays toward the other wall (they start on that
/// wall's plane and leave the room), so it reads about half the
/// irradiance, and the minimum spacing stretches it over the pixel line
/// beside the edge (the dark line of BENCHMARKS.md; test
/// `edges_of_a_furnace_room_are_not_dark`).
fn fill_position(q: usize, key: u64) -> (f32, f32) {
    let (ox, oy) = match q {
        0 => (0.5, 0.5),
        1 => (0.25, 0.25),
        2 => (0.75, 0.25),
        3 => (0.25, 0.75),
        _ => (0.75, 0.75),
    };
    let h = mix64(key);
    let j = |bits: u64| (u64_to_unit_f32(bits) - 0.5) * 0.25;
    (ox + j(h), oy + j(h.rotate_left(32)))
}

/// Levels of the fill's order: pixel centres every 32, 16, 8, 4, 2 and 1
/// pixels, then the quarter-pixel positions.
const FILL_LEVELS: usize = 7;

/// The positions `(pixel index y w + x, q)` (`q` as in [`fill_position`])
/// of fill level `level` on a `w x h` film, in the fill's order. Levels 0-5 are the pixel
/// centres every `32 >> level` pixels not in a coarser level; level 6 the
/// centres of every pixel's four quarters (camera samples land anywhere in
/// the pixel, and a sliver of surface that no centre sees, the edge of a
/// box against the floor behind it, would otherwise need records made
/// while rendering). Within a level a fixed pseudo-random order spreads
/// each batch over the image, so that its records (computed against the
/// cache before the batch) seldom cover each other: sorted by `mix64` of
/// the pixel index (xor the stride) or of the position index, keys that
/// are distinct within a level (`mix64` is a bijection), so the unstable
/// parallel sort gives the one order a stable sort would.
fn fill_level(level: usize, w: usize, h: usize) -> Vec<(u32, u8)> {
    // (key, position index: the pixel, or 5 x the pixel + q).
    let mut keyed: Vec<(u64, u64)> = if level + 1 < FILL_LEVELS {
        let stride = 32usize >> level;
        let mut v = Vec::new();
        for y in (0..h).step_by(stride) {
            for x in (0..w).step_by(stride) {
                let coarser = stride < 32 && x % (2 * stride) == 0 && y % (2 * stride) == 0;
                if !coarser {
                    let p = (y * w + x) as u64;
                    v.push((mix64(p ^ stride as u64), 5 * p));
                }
            }
        }
        v
    } else {
        let mut v = Vec::with_capacity(4 * w * h);
        for p in 0..(w * h) as u64 {
            for q in 1..=4 {
                v.push((mix64(p * 5 + q), p * 5 + q));
            }
        }
        v
    };
    keyed.par_sort_unstable_by_key(|e| e.0);
    keyed
        .into_iter()
        .map(|(_, i)| ((i / 5) as u32, (i % 5) as u8))
        .collect()
}

impl IrrCache {
    /// The minimum record spacing in pixels at this accuracy:
    /// `min_pixel_spacing` at `a >= 0.1`, scaled by `a / 0.1` below. With a
    /// fixed pixel bound a smaller `a` stops adding records once the spacing
    /// reaches it, and the interpolation error stays: on the 32² Cornell box
    /// bias² stayed at 9.9e-5 from a = 0.1 to 0.025 with 16x the photons,
    /// and fell 7.8e-5, 2.3e-5, 9.9e-6 at a pixel bound of 1, 1/2, 1/4.
    fn min_pixel_spacing_at_accuracy(&self) -> f32 {
        self.min_pixel_spacing * (self.accuracy / 0.1).min(1.0)
    }

    /// Bounds on `R` at a point `travelled` from the camera: the spacing
    /// limits on `a R`, divided by `a`.
    pub(super) fn r_bounds(&self, travelled: f32) -> (f32, f32) {
        let px = self.pixel_angle * travelled;
        let lo = self
            .spacing
            .0
            .max(self.min_pixel_spacing_at_accuracy() * px);
        let hi = self.spacing.1.min(self.max_pixel_spacing * px);
        (lo / self.accuracy, hi.max(lo) / self.accuracy)
    }

    /// Sample a new record at `dp`; `key` picks its random numbers. With
    /// `record_error` set, the hemisphere gets a second round of rays on
    /// its noisiest strata ([`crate::cache::Refine`]).
    pub(super) fn compute_record(
        &self,
        ctx: &Context,
        dp: &DiffusePoint,
        key: u64,
        stats: &mut Stats,
    ) -> (Record, Refined) {
        let frame = Frame::from_normal(dp.n);
        let seed = mix64(self.seed ^ TAG_RECORD);
        let (t, p) = self.strata;
        let jitter = |i: u32| {
            let mut s = Sampler::new(seed, key, i as u64);
            let u = s.next_2d();
            (u.x, u.y)
        };
        let it = &dp.it;
        let refine = self.refine();
        let (s, refined) = match &self.inner {
            Inner::Path(path) => {
                sample_hemisphere_refined(&frame, t, p, refine, jitter, |i, dir| {
                    let mut s = Sampler::new(seed ^ 1, key, i as u64);
                    let ray = it.point.spawn_ray(dir);
                    path.radiance_excluding_emission(ctx, &ray, &mut s, stats, 1)
                })
            }
            Inner::PhotonMapper(pm) => pm.with_nearest(|buf| {
                sample_hemisphere_refined(&frame, t, p, refine, jitter, |i, dir| {
                    let mut s = Sampler::new(seed ^ 1, key, i as u64);
                    let ray = it.point.spawn_ray(dir);
                    pm.gather_radiance(ctx, ray, &mut s, stats, buf)
                })
            }),
        };
        let (lo, hi) = self.r_bounds(dp.travelled);
        (Record::new(it.point.p, dp.n, &s, lo, hi), refined)
    }

    /// The second round's settings (`record_error`, `record_extra`), or
    /// `None` where `record_error` is 0.
    fn refine(&self) -> Option<crate::cache::Refine> {
        (self.record_error > 0.0).then(|| crate::cache::Refine {
            target: self.record_error,
            max_extra: (self.record_extra * (self.strata.0 * self.strata.1) as f32) as u32,
            per_stratum: REFINE_PER_STRATUM,
        })
    }

    /// The fill pass (module notes).
    pub(super) fn fill(&mut self, ctx: &Context, deadline: Option<Instant>) -> IrradianceCache {
        let scene = ctx.scene;
        let b = scene.bounds();
        let mut cache = IrradianceCache::new(b.min, b.max, self.accuracy, self.neighbour_clamp);
        let mut stopped = false;
        let (w, h) = (scene.film.width as usize, scene.film.height as usize);
        // The positions, level by level (`fill_level`), each level built
        // when the fill reaches it: a fill that a budget cuts after the
        // 2-pixel level never builds or sorts the 4 w h quarter positions
        // (72 M instructions of serial sorting on the 128² Cornell box).
        // The batches are the same `FILL_BATCH` chunks of the whole order
        // as if it were built at once.
        let mut levels = 0..FILL_LEVELS;
        let mut order: Vec<(u32, u8)> = Vec::new();
        let mut at = 0usize;
        let seed = mix64(self.seed ^ TAG_FILL);
        let jitter_seed = mix64(self.seed ^ TAG_JITTER);
        let this = &*self;
        let mut report = FillReport {
            points: 5 * (w * h) as u64,
            ..FillReport::default()
        };
        loop {
            while order.len() - at < FILL_BATCH {
                let Some(level) = levels.next() else { break };
                order.drain(..at);
                at = 0;
                order.extend(fill_level(level, w, h));
            }
            if at == order.len() {
                break;
            }
            let end = (at + FILL_BATCH).min(order.len());
            let batch = &order[at..end];
            at = end;
            if crate::cancel::cancelled() {
                break;
            }
            // Under a budget the fill stops between batches at its share;
            // the coarse-to-fine order leaves a coarser cache (the render's
            // relaxed lookups and records made on the spot cover the rest).
            if deadline.is_some_and(|d| Instant::now() >= d) {
                stopped = true;
                break;
            }
            report.visited += batch.len() as u64;
            let cache_ref = &cache;
            let made: Vec<(Option<(Record, Refined)>, Stats)> = batch
                .par_iter()
                .map(|&(p, q)| {
                    let (p, q) = (p as usize, q as usize);
                    let (x, y) = (p % w, p / w);
                    let mut st = Stats::default();
                    if crate::cancel::cancelled() {
                        return (None, st);
                    }
                    let key = ((y * w + x) * 5 + q) as u64;
                    let mut s = Sampler::new(seed, key, 0);
                    let (ox, oy) = fill_position(q, key ^ jitter_seed);
                    let ray = scene
                        .camera
                        .generate_ray((x as f32 + ox) / w as f32, (y as f32 + oy) / h as f32);
                    let rec = match this.first_vertex(ctx, &ray, &mut s, &mut st) {
                        First::Diffuse(dp)
                            if dp.rho.max_element() > 0.0
                                && !cache_ref.covers(dp.it.point.p, dp.n) =>
                        {
                            Some(this.compute_record(ctx, &dp, key, &mut st))
                        }
                        _ => None,
                    };
                    (rec, st)
                })
                .collect();
            for (rec, st) in made {
                report.stats.merge(&st);
                if let Some((r, refined)) = rec {
                    report.computed += 1;
                    report.extra_rays += refined.extra_rays as u64;
                    report.refined += (refined.extra_rays > 0) as u64;
                    report.rel_se.push(refined.rel_se);
                    report.rel_se_after.push(refined.rel_se_after);
                    if cache.covers(r.p, r.n) {
                        report.dropped += 1;
                    } else {
                        cache.insert(r);
                    }
                }
            }
        }
        report.stopped_at_deadline = stopped;
        self.fill = report;
        cache
    }
}

/// What the fill pass did.
#[derive(Clone, Debug, Default)]
pub(super) struct FillReport {
    /// Pixel centres looked at.
    pub(super) points: u64,
    /// Film positions visited before the fill ended.
    pub(super) visited: u64,
    /// Records computed (kept or dropped).
    pub(super) computed: u64,
    /// Computed records dropped because one inserted earlier in the same
    /// batch already covered them.
    pub(super) dropped: u64,
    pub(super) millis: f64,
    pub(super) stats: Stats,
    pub(super) built: bool,
    pub(super) reason: String,
    /// The fill stopped at its share of a time budget.
    pub(super) stopped_at_deadline: bool,
    /// Second-round rays added to the records (`record_error`), and the
    /// records that got any.
    pub(super) extra_rays: u64,
    pub(super) refined: u64,
    /// Each computed record's estimated relative standard error before and
    /// after its second round (`Refined`), for the report's quartiles.
    pub(super) rel_se: Vec<f32>,
    pub(super) rel_se_after: Vec<f32>,
}

impl FillReport {
    /// The log's line on the second round (`record_error`,
    /// [`crate::cache::Refine`]): records refined, rays added and the
    /// quartiles of the records' estimated relative standard error.
    pub(super) fn second_round_line(&self, record_error: f32, record_extra: f32) -> String {
        let q = |v: &[f32]| {
            quartiles(v.iter().copied())
                .iter()
                .map(|x| format!("{x:.3}"))
                .collect::<Vec<_>>()
                .join(" / ")
        };
        format!(
            "irradiance cache: second round (record_error {record_error}, at most {record_extra} x sample_rays): {} of {} records refined, {} rays added; estimated relative standard error (quartiles) {} before, {} after",
            self.refined,
            self.computed,
            self.extra_rays,
            q(&self.rel_se),
            q(&self.rel_se_after),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The order as the fill built it before it went level by level: all
    /// levels at once, each sorted stably by its key.
    fn whole_order(w: usize, h: usize) -> Vec<(u32, u8)> {
        let mut order: Vec<(usize, usize, usize)> = Vec::new();
        let mut stride = 32usize;
        loop {
            let start = order.len();
            for y in (0..h).step_by(stride) {
                for x in (0..w).step_by(stride) {
                    let coarser = stride < 32 && x % (2 * stride) == 0 && y % (2 * stride) == 0;
                    if !coarser {
                        order.push((x, y, 0));
                    }
                }
            }
            order[start..].sort_by_key(|&(x, y, _)| mix64((y * w + x) as u64 ^ stride as u64));
            if stride == 1 {
                break;
            }
            stride /= 2;
        }
        let start = order.len();
        for y in 0..h {
            for x in 0..w {
                for q in 1..=4 {
                    order.push((x, y, q));
                }
            }
        }
        order[start..].sort_by_key(|&(x, y, q)| mix64(((y * w + x) * 5 + q) as u64));
        order
            .into_iter()
            .map(|(x, y, q)| ((y * w + x) as u32, q as u8))
            .collect()
    }

    /// Exact: the levels, one after the other, are that order entry for
    /// entry (so the batches, the records and the image are the same), and
    /// every pixel centre and quarter appears once.
    #[test]
    fn levels_make_the_whole_order() {
        for (w, h) in [(1, 1), (7, 3), (33, 65), (128, 128), (100, 37)] {
            let levels: Vec<(u32, u8)> =
                (0..FILL_LEVELS).flat_map(|l| fill_level(l, w, h)).collect();
            assert_eq!(levels, whole_order(w, h), "{w}x{h}");
            let mut seen = vec![0u8; 5 * w * h];
            for &(p, q) in &levels {
                seen[p as usize * 5 + q as usize] += 1;
            }
            assert!(seen.iter().all(|&c| c == 1), "{w}x{h}");
        }
    }
}
