//! The parallel render driver: progressive passes over the image, tiles in
//! parallel with rayon, deterministic for any thread count.
//!
//! Sample `i` of pixel `p` draws from the stream keyed by `(seed, p, i)`
//! ([`SamplerConfig::sampler`], any sampler kind); a pass takes a fixed range
//! of sample indices (set by the spp alone), each pixel sums its samples in
//! index order, and passes are added to the film in order. So the bits of the
//! image depend on the seed, the sampler and the spp, never on the thread
//! count or the tile schedule.
//!
//! Each sample is splatted into every pixel its reconstruction filter
//! reaches (the scene's `<rfilter>`, [`crate::film::rfilter`]), weighted,
//! and each pixel is divided by its weight sum, as Mitsuba's film does. A
//! tile's samples go into the tile's own block, grown by the filter's
//! border, and the blocks of a pass are added to the film in tile order, so
//! a pixel near a tile edge still sums its contributions in a fixed order.
//! Adaptive sampling and the `spp` AOV count the samples taken *in* a pixel;
//! the hit AOVs (`--aov`) stay per-pixel means of the pixel's own samples.
//!
//! Three things can end a render before `spp`:
//!
//! - **Adaptive sampling** ([`Adaptive`]): after each pass, a pixel whose
//!   relative standard error has fallen below the threshold stops; the others
//!   keep sampling. The decision reads only the pixel's own samples (their
//!   running luminance variance, merged pass by pass in order), so it is
//!   deterministic too. The render ends when no pixel is left.
//! - **A time budget** ([`RenderSettings::time_limit`]): no pass starts after
//!   the deadline, and the pass running at the deadline is *dropped* (its
//!   tiles stop as they are polled), so the image holds whole passes only
//!   and is the same image that a render of `spp_done` samples (with the
//!   same passes) gives, and no method gets more than its budget. Passes
//!   are sized from the measured rate (below), or with adaptive sampling at
//!   most [`TIME_PASS_CAP`] samples, so little work is wasted.
//!   The first pass is always completed, so there is an image.
//! - **Cancellation** (Ctrl-C): as the deadline, the pass in flight is
//!   dropped and the completed passes are kept.
//! - **A target error** ([`RenderSettings::target_error`]): after each pass
//!   the relMSE of the image is estimated ([`half_buffer_relmse`]: the
//!   samples with even and odd indices are two independent half images, and
//!   the squared difference of their means, per pixel channel, estimates the
//!   variance of the whole mean), the integrator's error floor (the bias its
//!   pilot estimated, [`Integrator::error_floor`]; 0 for unbiased methods) is
//!   added, and the render stops once the sum is at most the target. The
//!   next pass is sized from the estimate (variance falls as 1/spp), so the
//!   render overshoots the samples needed by little.
//!
//! **Pass sizes under a time budget** (without adaptive sampling or a given
//! pass cap): after the first pass (1 spp), each pass is a third of what the
//! rate measured over the previous pass says the time left affords, so the
//! budget is spent in a few large passes that finish before the deadline
//! (a pass is dropped only if the rate falls 3x), not in 1, 1, 2, 4, 4, ...;
//! and no pass is more than 3x the samples done before it, so a rate taken
//! from a tiny first pass cannot size one pass to take the whole budget.
//!
//! **Allocation** ([`RenderSettings::allocation`], [`allocate`]): with
//! [`Allocation::Variance`] (and the box filter, without adaptive sampling),
//! once every pixel has [`allocate::UNIFORM_SAMPLES`], a pass's samples
//! (its nominal spp times the pixels) are spread in proportion to each
//! pixel's estimated `sqrt(w v)`, read once from the uniform phase's samples
//! of its 8 neighbours (so no pixel's count depends on its own samples); pixel
//! `p`'s samples keep the indices `done_p, done_p + 1, ...` of its own
//! stream, so the image depends on the passes alone, never on the thread
//! count. `spp` and `spp_done` are then the nominal mean per pixel.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use crate::film::aov::AovSample;
use crate::film::{luminance, Aov, AovBuffers, Block, Film, Image, Welford};
use crate::geometry::Ray;
use crate::integrators::{Context, Integrator, Stats};
use crate::sampling::{Sampler, SamplerConfig};
use crate::scene::bsdf;
use crate::scene::shape::surface_interaction;

pub mod allocate;
pub use allocate::{Allocation, AllocationReport};

/// Tile edge in pixels. A tile is the unit of work a thread takes (rayon
/// steals whole tiles), so a pass ends with at most one tile's work on one
/// thread while the other waits: 16 px gives a 128² image 64 tiles per pass
/// (32 per thread on 2 threads), small enough that this tail is about 1% of
/// a pass, and large enough that a tile's own cost (its block, its merge)
/// stays negligible. With the default box filter the image does not depend
/// on the tile size (each sample lands in its own pixel's block only).
pub const TILE: u32 = 16;

/// Largest pass, in samples per pixel.
pub const PASS_CAP: u32 = 64;

/// Largest pass with a time budget and adaptive sampling (or the cap a
/// caller asks for): the pass running at the deadline is dropped, so passes
/// are kept short (at most 4 spp) to waste little of the budget. Without
/// adaptive sampling a budget sizes its passes from the measured rate
/// instead (module notes).
pub const TIME_PASS_CAP: u32 = 4;

/// Least time between two progress lines when stderr is not a terminal.
pub const PROGRESS_LINE_INTERVAL: Duration = Duration::from_secs(5);

/// How to render with the independent sampler (the simple form of
/// [`RenderSettings`]).
#[derive(Clone, Debug)]
pub struct RenderOptions {
    /// Samples per pixel.
    pub spp: u32,
    /// Seed of every sample (same seed, same image).
    pub seed: u64,
    /// Show a progress bar (only on a terminal).
    pub progress: bool,
}

/// Adaptive sampling: a pixel stops once it has at least `min_samples`
/// samples and the standard error of its mean luminance, relative to
/// `max(|mean luminance|, LUMINANCE_FLOOR)`, is below `threshold`.
///
/// The floor keeps dark pixels from sampling forever on the relative error
/// of a mean near zero: below a mean luminance of 1e-3 (about the third
/// 8-bit sRGB code value at exposure 0) the criterion becomes an absolute
/// standard error of `threshold * 1e-3`. The variance is the sample
/// variance of the pixel's samples; for stratified and quasi-random samplers
/// it overstates the error of their mean, so they stop later than they
/// could (conservative).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Adaptive {
    /// Relative standard error at which a pixel stops.
    pub threshold: f64,
    /// Samples a pixel takes before it may stop.
    pub min_samples: u32,
}

impl Adaptive {
    /// Luminance below which the error is judged in absolute terms.
    pub const LUMINANCE_FLOOR: f64 = 1e-3;

    /// `threshold` with the default minimum for a nominal `spp`.
    pub fn new(threshold: f64, spp: u32) -> Adaptive {
        Adaptive {
            threshold,
            min_samples: Adaptive::default_min_samples(spp),
        }
    }

    /// `max(16, spp / 16)`, but never above `spp`: enough samples that the
    /// variance estimate itself is not noise (with 16 samples its relative
    /// standard error is about 1/sqrt(2 * 15) ~ 18%).
    pub fn default_min_samples(spp: u32) -> u32 {
        (spp / 16).max(16).min(spp.max(1))
    }

    /// Whether a pixel with these statistics may stop.
    pub fn converged(&self, w: &Welford) -> bool {
        w.n >= self.min_samples as u64
            && w.std_error() < self.threshold * w.mean.abs().max(Adaptive::LUMINANCE_FLOOR)
    }
}

/// Everything about how to render.
#[derive(Clone, Debug)]
pub struct RenderSettings {
    /// Samples per pixel; with a time limit, the upper bound.
    pub spp: u32,
    /// The sampler and its seed.
    pub sampler: SamplerConfig,
    /// Show progress: a bar on a terminal, else a plain line per completed
    /// pass, at most one per [`PROGRESS_LINE_INTERVAL`] (for logs).
    pub progress: bool,
    /// Adaptive sampling; `None`: every pixel takes `spp`.
    pub adaptive: Option<Adaptive>,
    /// Stop at the end of the last pass that completes within this time.
    pub time_limit: Option<Duration>,
    /// Debug outputs to accumulate beside the image.
    pub aovs: Vec<Aov>,
    /// Largest pass in samples per pixel; `None`: [`PASS_CAP`], or
    /// [`TIME_PASS_CAP`] with a time limit. The passes group each pixel's
    /// f64 sums, so two renders are bit-identical only with the same caps.
    pub pass_cap: Option<u32>,
    /// Stop once the estimated relMSE (variance from the half images plus
    /// the integrator's error floor) is at most this (see the module notes).
    pub target_error: Option<f64>,
    /// How each pass's samples are spread over the pixels (module notes);
    /// [`Allocation::Uniform`] is the image of a render without the field.
    pub allocation: Allocation,
}

impl RenderSettings {
    /// `spp` samples of `sampler`, nothing else.
    pub fn new(sampler: SamplerConfig, spp: u32) -> RenderSettings {
        RenderSettings {
            spp,
            sampler,
            progress: false,
            adaptive: None,
            time_limit: None,
            aovs: Vec::new(),
            pass_cap: None,
            target_error: None,
            allocation: Allocation::Uniform,
        }
    }
}

impl From<&RenderOptions> for RenderSettings {
    fn from(o: &RenderOptions) -> RenderSettings {
        RenderSettings {
            progress: o.progress,
            ..RenderSettings::new(SamplerConfig::independent(o.seed), o.spp)
        }
    }
}

/// What a render produced.
pub struct RenderResult {
    /// The accumulated image (f64 sums and weights).
    pub film: Film,
    /// Ray and sample counters, summed over the workers.
    pub stats: Stats,
    /// Wall time from the start to the end of the render.
    pub elapsed: Duration,
    /// Time from the start to the end of the last completed pass (what the
    /// image cost; `elapsed` also counts a dropped pass).
    pub elapsed_completed: Duration,
    /// The sample indices covered by the completed passes: every pixel has
    /// this many samples, or fewer where adaptive sampling stopped it.
    pub spp_done: u32,
    /// Samples taken, over all pixels.
    pub samples: u64,
    /// Pixels that adaptive sampling stopped (their error fell below the
    /// threshold); 0 without adaptive sampling.
    pub converged: u64,
    /// Whether the render was stopped early (Ctrl-C): the film holds the
    /// passes completed before the stop.
    pub cancelled: bool,
    /// Whether the time budget ended the render.
    pub timed_out: bool,
    /// The AOV images asked for, in [`Aov`] order.
    pub aovs: Vec<(Aov, Image)>,
    /// With a target error: the last estimate of the image's relMSE
    /// (variance from the half images plus the error floor), and whether
    /// it reached the target.
    pub error_estimate: Option<ErrorEstimate>,
    /// With [`Allocation::Variance`] asked for: what the allocation did (or
    /// why it stayed uniform).
    pub allocation: Option<AllocationReport>,
}

/// The error a render with a target estimated for its image.
#[derive(Clone, Debug, PartialEq)]
pub struct ErrorEstimate {
    /// The relMSE asked for (`--target-error`).
    pub target: f64,
    /// relMSE from the variance of the half images (what more samples lower).
    pub variance: f64,
    /// The integrator's error floor (bias, estimated by its pilot) and how.
    pub floor: f64,
    /// What the floor was estimated from.
    pub floor_source: String,
    /// Whether `variance + floor` is at most `target`.
    pub reached: bool,
}

/// relMSE of an image's noise, from per-pixel sums of its even-index and
/// odd-index samples (`sums[p]` = RGB of the even half then of the odd half,
/// `counts[p]` = their sample counts): per channel, with `m_a`, `m_b` the
/// half means, `m` the whole mean of `n` samples,
/// `(m_a - m_b)^2 / (n (1/n_a + 1/n_b))` is an unbiased estimate of the variance of `m` (the halves are
/// independent), weighted by `1 / (m^2 + 0.01)` as relMSE weights by the
/// reference. Pixels without samples in both halves are left out; `None` if
/// no pixel has both.
pub fn half_buffer_relmse(sums: &[[f64; 6]], counts: &[[u32; 2]]) -> Option<f64> {
    let (mut sum, mut n) = (0.0f64, 0u64);
    for (h, c) in sums.iter().zip(counts) {
        if c[0] == 0 || c[1] == 0 {
            continue;
        }
        let (na, nb) = (c[0] as f64, c[1] as f64);
        let nt = na + nb;
        for ch in 0..3 {
            let (ma, mb) = (h[ch] / na, h[3 + ch] / nb);
            let m = (h[ch] + h[3 + ch]) / nt;
            let var = (ma - mb).powi(2) / (nt * (1.0 / na + 1.0 / nb));
            if var.is_finite() && m.is_finite() {
                sum += var / (m * m + crate::report::RELMSE_EPSILON);
                n += 1;
            }
        }
    }
    (n > 0).then(|| sum / n as f64)
}

/// The sample ranges of progressive passes: doubling pass sizes
/// (1, 1, 2, 4, ...) capped (at [`PASS_CAP`] by default), up to `spp`. A stopped render
/// keeps a usable image early, later passes amortise the per-pass overhead,
/// and the pass ends 1, 2, 4, ..., 64, 128, 192, ... put the checks of
/// adaptive sampling and the ends of time-limited renders on powers of two
/// (where Sobol and Halton base-2 prefixes are balanced) up to 64.
#[derive(Clone, Debug)]
pub struct Passes {
    start: u32,
    size: u32,
    count: u32,
    spp: u32,
    cap: u32,
}

impl Iterator for Passes {
    type Item = (u32, u32);

    fn next(&mut self) -> Option<(u32, u32)> {
        if self.start >= self.spp {
            return None;
        }
        let end = self.start.saturating_add(self.size).min(self.spp);
        let r = (self.start, end);
        self.start = end;
        self.count += 1;
        if self.count > 1 {
            self.size = (self.size * 2).min(self.cap);
        }
        Some(r)
    }
}

/// The passes for `spp` samples (lazily: `spp` may be `u32::MAX`).
pub fn passes(spp: u32) -> Passes {
    passes_capped(spp, PASS_CAP)
}

/// The passes for `spp` samples with passes of at most `cap` samples.
pub fn passes_capped(spp: u32, cap: u32) -> Passes {
    Passes {
        start: 0,
        size: 1,
        count: 0,
        spp,
        cap: cap.max(1),
    }
}

/// The passes for `spp` samples, as a list.
pub fn pass_ranges(spp: u32) -> Vec<(u32, u32)> {
    passes(spp).collect()
}

/// Render the scene seen by `ctx` with `integrator` and the independent
/// sampler. `cancel` is polled between tiles; when it is set the current
/// pass is dropped and the film of the completed passes is returned.
pub fn render(
    ctx: &Context,
    integrator: &dyn Integrator,
    opts: &RenderOptions,
    cancel: &AtomicBool,
) -> RenderResult {
    render_with(ctx, integrator, &RenderSettings::from(opts), cancel)
}

/// One tile's share of a pass.
struct TileOut {
    /// The filter-weighted sums of the tile's samples, over the tile and the
    /// filter's border around it.
    block: Block,
    counts: Vec<u32>,
    /// Luminance statistics (adaptive sampling only).
    lum: Vec<Welford>,
    /// Hit AOV sums (only when one is asked for).
    aov: Vec<AovSample>,
    /// Even- and odd-index sample sums and counts (target error only).
    halves: Vec<([f64; 6], [u32; 2])>,
    /// Per-channel statistics of the pass's samples (allocation only).
    moments: Vec<[Welford; 3]>,
    stats: Stats,
}

/// One camera sample of pixel `(x, y)` of a `w` x `h` image: its raster
/// position (the pixel plus the sampler's first 2D sample, as Mitsuba's
/// `render_sample`), the ray (with an aperture sample next when the camera
/// needs one), and the integrator's RGB and extra channels in `values`
/// (non-finite RGB is counted in `stats.nonfinite` and dropped to zero).
#[allow(clippy::too_many_arguments)]
fn camera_sample(
    ctx: &Context,
    integrator: &dyn Integrator,
    sampler: &mut Sampler,
    x: u32,
    y: u32,
    w: u32,
    h: u32,
    values: &mut [f32],
    st: &mut Stats,
) -> (f32, f32, Ray) {
    let (sx, sy, ray) = camera_ray(ctx, sampler, x, y, w, h);
    let (rgb, extra) = values.split_at_mut(3);
    let l = integrator.li_aovs(ctx, &ray, sampler, st, extra);
    let l = if l.is_finite() {
        l
    } else {
        st.nonfinite += 1;
        Vec3::ZERO
    };
    rgb.copy_from_slice(&l.to_array());
    (sx, sy, ray)
}

/// The camera ray of one sample of pixel `(x, y)`, as [`camera_sample`]
/// draws it: the raster position and the ray.
fn camera_ray(
    ctx: &Context,
    sampler: &mut Sampler,
    x: u32,
    y: u32,
    w: u32,
    h: u32,
) -> (f32, f32, Ray) {
    let camera = &ctx.scene.camera;
    let jitter = sampler.next_2d();
    let (sx, sy) = (x as f32 + jitter.x, y as f32 + jitter.y);
    let ray = if camera.needs_aperture_sample() {
        let u = sampler.next_2d();
        camera.sample_ray(sx / w as f32, sy / h as f32, u)
    } else {
        camera.generate_ray(sx / w as f32, sy / h as f32)
    };
    (sx, sy, ray)
}

/// Most samples handed to [`Integrator::li_batch`] at once (a wavefront's
/// size; a tile's pass is cut into batches of this many, a pixel's samples
/// may straddle two).
const BATCH: usize = 4096;

/// A tile's pixels and the samples of this pass.
struct BatchTile {
    x0: u32,
    y0: u32,
    x1: u32,
    y1: u32,
}

/// The per-pixel statistics a pass keeps.
#[derive(Clone, Copy)]
struct BatchFlags {
    lum: bool,
    hit: bool,
    halves: bool,
    moments: bool,
}

/// One tile's pass through [`Integrator::li_batch`]: the same samples, the
/// same sums in the same order as the per-sample loop of [`render_range`]
/// (so the film does not depend on the batching), `None` if `stop` said so
/// between batches. Pixel `p` takes `pass.counts[p]` samples from index
/// `pass.starts[p]`. Returns the samples taken.
#[allow(clippy::too_many_arguments)]
fn batched_tile(
    ctx: &Context,
    integrator: &dyn Integrator,
    s: &RenderSettings,
    t: &BatchTile,
    pass: &PassCounts,
    f: BatchFlags,
    out: &mut TileOut,
    stop: &dyn Fn() -> bool,
) -> Option<u64> {
    let (w, h) = (ctx.scene.film.width, ctx.scene.film.height);
    let rfilter = &ctx.scene.film.rfilter;
    let npx = ((t.x1 - t.x0) * (t.y1 - t.y0)) as usize;
    let mut px: Vec<(u32, u32, u64, u32, u32)> = Vec::with_capacity(npx);
    let mut tile_samples = 0usize;
    for y in t.y0..t.y1 {
        for x in t.x0..t.x1 {
            let pixel = y as u64 * w as u64 + x as u64;
            let (count, first) = (pass.counts[pixel as usize], pass.starts[pixel as usize]);
            tile_samples += count as usize;
            px.push((x, y, pixel, count, first));
        }
    }
    // A batch holds at most the tile's samples (a 1-spp pass: 256).
    let cap = tile_samples.min(BATCH);
    let mut jobs: Vec<(u32, u32, f32, f32)> = Vec::with_capacity(cap);
    let mut rays: Vec<Ray> = Vec::with_capacity(cap);
    let mut samplers: Vec<Sampler> = Vec::with_capacity(cap);
    let mut ls: Vec<Vec3> = Vec::with_capacity(cap);
    let (mut pi, mut si) = (0usize, 0u32);
    let mut flushed = 0usize;
    let mut wl = Welford::default();
    let mut av = AovSample::default();
    let mut half = ([0.0f64; 6], [0u32; 2]);
    let mut mo = [Welford::default(); 3];
    let mut taken = 0u64;
    let flush = |out: &mut TileOut,
                 k: usize,
                 wl: &mut Welford,
                 av: &mut AovSample,
                 half: &mut ([f64; 6], [u32; 2]),
                 mo: &mut [Welford; 3]| {
        out.counts.push(px[k].3);
        if f.moments {
            out.moments.push(std::mem::take(mo));
        }
        if f.lum {
            out.lum.push(std::mem::take(wl));
        }
        if f.hit {
            out.aov.push(std::mem::take(av));
        }
        if f.halves {
            out.halves.push(std::mem::replace(half, ([0.0; 6], [0; 2])));
        }
    };
    while pi < px.len() {
        if stop() {
            return None;
        }
        jobs.clear();
        rays.clear();
        samplers.clear();
        while jobs.len() < BATCH && pi < px.len() {
            let (x, y, pixel, count, first) = px[pi];
            // The pixel's samples that fit in this batch, from one
            // per-pixel stream set (the same streams as `sampler(pixel, i)`).
            let take = (count - si).min((BATCH - jobs.len()) as u32);
            let streams = s.sampler.pixel(pixel);
            for i in first + si..first + si + take {
                let mut sampler = streams.sampler(i as u64);
                let (sx, sy, ray) = camera_ray(ctx, &mut sampler, x, y, w, h);
                jobs.push((pi as u32, i, sx, sy));
                rays.push(ray);
                samplers.push(sampler);
            }
            si += take;
            if si >= count {
                pi += 1;
                si = 0;
            }
        }
        ls.clear();
        ls.resize(jobs.len(), Vec3::ZERO);
        if !integrator.li_batch(ctx, &rays, &samplers, &mut ls, &mut out.stats) {
            // Not batched after all: one sample at a time.
            for ((r, sm), l) in rays.iter().zip(&samplers).zip(ls.iter_mut()) {
                let mut sm = sm.clone();
                *l = integrator.li(ctx, r, &mut sm, &mut out.stats);
            }
        }
        for (j, &(k, i, sx, sy)) in jobs.iter().enumerate() {
            let k = k as usize;
            while flushed < k {
                flush(out, flushed, &mut wl, &mut av, &mut half, &mut mo);
                flushed += 1;
            }
            let l = if ls[j].is_finite() {
                ls[j]
            } else {
                out.stats.nonfinite += 1;
                Vec3::ZERO
            };
            let values = l.to_array();
            let (x, y) = (px[k].0, px[k].1);
            out.block.put(rfilter, x, y, sx, sy, &values);
            if f.lum {
                wl.push(luminance(DVec3::new(
                    values[0] as f64,
                    values[1] as f64,
                    values[2] as f64,
                )));
            }
            if f.hit {
                first_hit(ctx, &rays[j], &mut av);
            }
            if f.moments {
                for (c, v) in mo.iter_mut().zip(&values) {
                    c.push(*v as f64);
                }
            }
            if f.halves {
                let o = 3 * (i % 2) as usize;
                for (h, v) in half.0[o..o + 3].iter_mut().zip(&values) {
                    *h += *v as f64;
                }
                half.1[(i % 2) as usize] += 1;
            }
            taken += 1;
        }
    }
    while flushed < px.len() {
        flush(out, flushed, &mut wl, &mut av, &mut half, &mut mo);
        flushed += 1;
    }
    Some(taken)
}

/// The samples each pixel takes in one pass: `counts[p]` samples from
/// index `starts[p]` of its own stream.
struct PassCounts {
    starts: Vec<u32>,
    counts: Vec<u32>,
}

/// Add the first hit of the camera ray to the AOV sums.
fn first_hit(ctx: &Context, ray: &Ray, out: &mut AovSample) {
    let Some(hit) = ctx.accel.intersect(ray) else {
        return;
    };
    let idx = hit.geom_id as usize;
    let Some(shape) = ctx.scene.shapes.get(idx) else {
        return;
    };
    let it = surface_interaction(shape, idx, ray, &hit);
    if let Some(b) = ctx.scene.bsdfs.get(shape.bsdf) {
        out.albedo += bsdf::albedo(b, &it).as_dvec3();
    }
    out.normal += it.shading.n.as_dvec3();
    out.depth += hit.t as f64;
}

/// Render with every option (see the module documentation).
pub fn render_with(
    ctx: &Context,
    integrator: &dyn Integrator,
    s: &RenderSettings,
    cancel: &AtomicBool,
) -> RenderResult {
    render_range(ctx, integrator, s, 0, cancel)
}

/// [`render_with`] over the sample indices `first..s.spp` only: one part of
/// a render split by sample range (`render --part`), or the rest of an
/// interrupted one (`render --resume`). Sample `i` of a pixel is the same
/// sample whichever range it is rendered in, so the sums of the ranges add
/// up to the sums of the whole render (to the rounding of the f64 sums,
/// which are grouped by pass). The passes restart at size 1 from `first`;
/// `spp_done` of the result is the end of the last completed pass (an
/// absolute sample index, `first` if none completed). Self-driven
/// integrators ([`Integrator::render_passes`]) render whole only: for them
/// `first` must be 0 (see [`crate::parts::NOT_SPLITTABLE`]).
pub fn render_range(
    ctx: &Context,
    integrator: &dyn Integrator,
    s: &RenderSettings,
    first: u32,
    cancel: &AtomicBool,
) -> RenderResult {
    let start = Instant::now();
    let deadline = s.time_limit.map(|t| start + t);
    if let Some(r) = render_self_driven(ctx, integrator, s, cancel, start, deadline) {
        return r;
    }
    let (w, h) = (ctx.scene.film.width, ctx.scene.film.height);
    let npix = w as usize * h as usize;
    let rfilter = &ctx.scene.film.rfilter;
    let mut film = Film::with_channels(w, h, integrator.aov_names());
    let nch = film.channels();
    let mut stats = Stats::default();
    let want_lum = s.adaptive.is_some();
    let want_hit = s.aovs.iter().any(|a| a.needs_hit());
    let mut lum = if want_lum {
        vec![Welford::default(); npix]
    } else {
        Vec::new()
    };
    let mut aov_buf = want_hit.then(|| AovBuffers::new(w, h));
    let mut active = vec![true; npix];
    let mut remaining = npix as u64;
    let tiles: Vec<(u32, u32)> = (0..h.div_ceil(TILE))
        .flat_map(|ty| (0..w.div_ceil(TILE)).map(move |tx| (tx * TILE, ty * TILE)))
        .collect();
    let log_lines = s.progress && !std::io::stderr().is_terminal();
    let mut last_line = start;
    let bar = if s.progress && !log_lines {
        let (len, template) = match s.time_limit {
            Some(t) => (
                (t.as_millis() as u64).max(1),
                "{spinner} [{elapsed_precise}] {wide_bar} {percent}% of the time budget {msg}",
            ),
            None => (
                npix as u64 * (s.spp.saturating_sub(first)) as u64,
                "{spinner} [{elapsed_precise}] {wide_bar} {percent}% {msg} (eta {eta})",
            ),
        };
        let b = indicatif::ProgressBar::new(len);
        b.set_style(
            indicatif::ProgressStyle::with_template(template)
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut spp_done = first;
    let mut samples = 0u64;
    let mut cancelled = false;
    let mut timed_out = false;
    let mut elapsed_completed = Duration::ZERO;
    let cap = s.pass_cap.unwrap_or(if s.time_limit.is_some() {
        TIME_PASS_CAP
    } else {
        PASS_CAP
    });
    // Passes sized from the measured rate (module notes).
    let rate_sized = s.time_limit.is_some() && s.pass_cap.is_none() && s.adaptive.is_none();
    let want_halves = s.target_error.is_some();
    // Allocation by variance (module notes): the box filter only, and not
    // with adaptive sampling (which has its own stopping rule).
    let mut alloc_report = (s.allocation == Allocation::Variance).then(|| AllocationReport {
        uniform_spp: allocate::UNIFORM_SAMPLES,
        note: if s.adaptive.is_some() {
            "adaptive sampling chooses the counts".into()
        } else if !rfilter.is_box() {
            format!(
                "the '{}' filter averages neighbouring pixels, whose different sample densities would bias it; the box filter allocates",
                rfilter.name()
            )
        } else {
            "box filter, uniform cost per sample".into()
        },
        ..AllocationReport::default()
    });
    let allocating =
        s.allocation == Allocation::Variance && s.adaptive.is_none() && rfilter.is_box();
    let mut moments: Vec<[Welford; 3]> = if allocating {
        vec![[Welford::default(); 3]; npix]
    } else {
        Vec::new()
    };
    // The floored scores of the allocated passes (read once) and the last
    // allocated pass's (pixels at the cap, at the floor) until it completes.
    let mut frozen_scores: Option<(Vec<f64>, u64)> = None;
    let mut pending_report = (0u64, 0u64);
    // Samples each pixel has (the next one's index in its stream).
    let mut done = vec![first; npix];
    let mut halves: Vec<([f64; 6], [u32; 2])> = if want_halves {
        vec![([0.0; 6], [0, 0]); npix]
    } else {
        Vec::new()
    };
    let floor = integrator.error_floor();
    let mut error_estimate: Option<ErrorEstimate> = None;
    // Samples the target error predicts are still needed (None: unknown).
    let mut needed: Option<u64> = None;
    let mut last_pass = (Duration::ZERO, 0u32);
    let mut pass = 0usize;
    loop {
        let s0 = spp_done;
        if s0 >= s.spp {
            break;
        }
        let size = if pass == 0 || (pass == 1 && !rate_sized) {
            1
        } else if rate_sized {
            // The slower of the last pass's rate and the rate over the whole
            // render so far (a loaded machine's rate varies from pass to pass).
            let per_spp = (last_pass.0.as_secs_f64() / last_pass.1.max(1) as f64)
                .max(elapsed_completed.as_secs_f64() / (spp_done - first).max(1) as f64);
            let left = deadline.map_or(0.0, |d| {
                d.saturating_duration_since(Instant::now()).as_secs_f64()
            });
            // At most 3x the samples done so far: a rate measured on a
            // millisecond pass can be several times the sustained rate of a
            // loaded machine, and a pass sized from it alone overran and was
            // dropped, leaving a whole budget at 1 spp (seen in `converge`).
            ((left / 3.0 / per_spp.max(1e-9)).floor() as u64)
                .min(3 * (spp_done - first).max(1) as u64)
                .clamp(1, 1 << 20) as u32
        } else {
            // The ladder of [`passes_capped`]: 1, 1, 2, 4, ... up to the cap.
            1u32.checked_shl(pass as u32 - 1)
                .unwrap_or(u32::MAX)
                .min(cap.max(1))
        };
        let mut s1 = s0.saturating_add(size).min(s.spp);
        let uniform_end = first.saturating_add(allocate::UNIFORM_SAMPLES);
        if allocating && s0 < uniform_end {
            // The uniform phase ends at its count exactly.
            s1 = s1.min(uniform_end);
        }
        if let Some(n) = needed {
            // No more than the target predicts (at least one sample).
            s1 = s1.min(s0.saturating_add(n.clamp(1, u32::MAX as u64) as u32));
        }
        let pass_start = Instant::now();
        if pass > 0 && deadline.is_some_and(|d| Instant::now() >= d) {
            timed_out = true;
            break;
        }
        let msg = match (s.time_limit, s.adaptive) {
            (None, None) => format!("spp {s1}/{}", s.spp),
            (Some(_), None) => format!("(spp {s1})"),
            (_, Some(_)) => format!("(spp {s1}, {remaining} pixels sampling)"),
        };
        bar.set_message(msg);
        // This pass's samples per pixel: the same count for every sampling
        // pixel, or (after the uniform phase) the allocation's.
        let pass_counts = if allocating && s0 >= uniform_end {
            // The scores are read once, from the uniform phase's samples
            // (module notes of `allocate`: no pixel's count may depend on
            // samples whose number depended on it).
            let (scores, raised) = frozen_scores
                .get_or_insert_with(|| allocate::floored(&allocate::ring_scores(&moments, w, h)));
            let (counts, at_cap) = allocate::allocate(
                scores,
                &done,
                (s1 - s0) as u64 * npix as u64,
                allocate::COUNT_CAP,
            );
            // Reported once the pass is complete (a dropped pass is not in
            // the image).
            pending_report = (at_cap, *raised);
            PassCounts {
                starts: done.clone(),
                counts,
            }
        } else {
            PassCounts {
                starts: done.clone(),
                counts: active
                    .iter()
                    .map(|&on| if on { s1 - s0 } else { 0 })
                    .collect(),
            }
        };
        let allocated_pass = allocating && s0 >= uniform_end;
        // The per-pixel statistics the allocation reads: the uniform phase's.
        let collect = allocating && !allocated_pass;
        let pass_ref = &pass_counts;
        // A wavefront integrator takes a tile's samples together (only
        // with the three colour channels: no integrator AOVs).
        let batched = integrator.batches() && nch == 3;
        let results: Vec<Option<TileOut>> = tiles
            .par_iter()
            .map(|&(x0, y0)| {
                if cancel.load(Ordering::Relaxed)
                    || (pass > 0 && deadline.is_some_and(|d| Instant::now() >= d))
                {
                    return None;
                }
                let x1 = (x0 + TILE).min(w);
                let y1 = (y0 + TILE).min(h);
                let n = ((x1 - x0) * (y1 - y0)) as usize;
                let mut out = TileOut {
                    block: Block::new(x0, y0, x1, y1, nch, rfilter),
                    counts: Vec::with_capacity(n),
                    lum: Vec::with_capacity(if want_lum { n } else { 0 }),
                    aov: Vec::with_capacity(if want_hit { n } else { 0 }),
                    halves: Vec::with_capacity(if want_halves { n } else { 0 }),
                    moments: Vec::with_capacity(if collect { n } else { 0 }),
                    stats: Stats::default(),
                };
                if batched {
                    let tile = BatchTile { x0, y0, x1, y1 };
                    let f = BatchFlags {
                        lum: want_lum,
                        hit: want_hit,
                        halves: want_halves,
                        moments: collect,
                    };
                    let stop = || {
                        cancel.load(Ordering::Relaxed)
                            || (pass > 0 && deadline.is_some_and(|d| Instant::now() >= d))
                    };
                    let taken =
                        batched_tile(ctx, integrator, s, &tile, pass_ref, f, &mut out, &stop)?;
                    match s.time_limit {
                        Some(_) => bar.set_position(start.elapsed().as_millis() as u64),
                        None => bar.inc(taken),
                    }
                    return Some(out);
                }
                let st = &mut out.stats;
                let mut taken = 0u64;
                let mut values = vec![0.0f32; nch];
                for y in y0..y1 {
                    // Polled per row too: a pass sized from the rate can be
                    // one long tile (a small image), and the pass in flight
                    // at the deadline is dropped within a row's work.
                    if cancel.load(Ordering::Relaxed)
                        || (pass > 0 && deadline.is_some_and(|d| Instant::now() >= d))
                    {
                        return None;
                    }
                    for x in x0..x1 {
                        let pixel = y as u64 * w as u64 + x as u64;
                        let mut wl = Welford::default();
                        let mut av = AovSample::default();
                        let mut half = ([0.0f64; 6], [0u32; 2]);
                        let count = pass_ref.counts[pixel as usize];
                        let first_index = pass_ref.starts[pixel as usize];
                        let mut mo = [Welford::default(); 3];
                        let streams = s.sampler.pixel(pixel);
                        for i in first_index..first_index + count {
                            let mut sampler = streams.sampler(i as u64);
                            let (sx, sy, ray) = camera_sample(
                                ctx,
                                integrator,
                                &mut sampler,
                                x,
                                y,
                                w,
                                h,
                                &mut values,
                                st,
                            );
                            out.block.put(rfilter, x, y, sx, sy, &values);
                            if want_lum {
                                wl.push(luminance(DVec3::new(
                                    values[0] as f64,
                                    values[1] as f64,
                                    values[2] as f64,
                                )));
                            }
                            if want_hit {
                                first_hit(ctx, &ray, &mut av);
                            }
                            if collect {
                                for (c, v) in mo.iter_mut().zip(&values[..3]) {
                                    c.push(*v as f64);
                                }
                            }
                            if want_halves {
                                let o = 3 * (i % 2) as usize;
                                for (h, v) in half.0[o..o + 3].iter_mut().zip(&values[..3]) {
                                    *h += *v as f64;
                                }
                                half.1[(i % 2) as usize] += 1;
                            }
                        }
                        taken += count as u64;
                        out.counts.push(count);
                        if want_lum {
                            out.lum.push(wl);
                        }
                        if want_hit {
                            out.aov.push(av);
                        }
                        if want_halves {
                            out.halves.push(half);
                        }
                        if collect {
                            out.moments.push(mo);
                        }
                    }
                }
                match s.time_limit {
                    Some(_) => bar.set_position(start.elapsed().as_millis() as u64),
                    None => bar.inc(taken),
                }
                Some(out)
            })
            .collect();
        if results.iter().any(|r| r.is_none()) {
            if cancel.load(Ordering::Relaxed) {
                cancelled = true;
            } else {
                timed_out = true;
            }
            break;
        }
        for (&(x0, y0), r) in tiles.iter().zip(results) {
            let out = r.expect("checked above");
            stats.merge(&out.stats);
            film.add_block(&out.block);
            let x1 = (x0 + TILE).min(w);
            let mut k = 0;
            for y in y0..(y0 + TILE).min(h) {
                for x in x0..x1 {
                    let p = y as usize * w as usize + x as usize;
                    film.add_count(p, out.counts[k]);
                    samples += out.counts[k] as u64;
                    done[p] += out.counts[k];
                    if collect {
                        for (m, o) in moments[p].iter_mut().zip(&out.moments[k]) {
                            m.merge(o);
                        }
                    }
                    if want_lum {
                        lum[p].merge(&out.lum[k]);
                    }
                    if let Some(b) = aov_buf.as_mut() {
                        b.add(p, &out.aov[k]);
                    }
                    if want_halves {
                        let (hs, hc) = &out.halves[k];
                        for (h, v) in halves[p].0.iter_mut().zip(hs) {
                            *h += v;
                        }
                        halves[p].1[0] += hc[0];
                        halves[p].1[1] += hc[1];
                    }
                    k += 1;
                }
            }
        }
        spp_done = s1;
        if allocated_pass {
            if let Some(r) = alloc_report.as_mut() {
                r.used = true;
                r.passes += 1;
                (r.at_cap, r.at_floor) = pending_report;
            }
        }
        elapsed_completed = start.elapsed();
        last_pass = (pass_start.elapsed(), s1 - s0);
        if let (Some(target), true) = (s.target_error, s1 - first >= 2) {
            let (sums, counts): (Vec<[f64; 6]>, Vec<[u32; 2]>) = halves.iter().cloned().unzip();
            if let Some(v) = half_buffer_relmse(&sums, &counts) {
                let (f, src) = floor.clone().unwrap_or((0.0, "unbiased: no floor".into()));
                // A floor at or above the target cannot be passed: stop
                // once the noise is a quarter of the target.
                let goal = (target - f).max(target / 4.0);
                let reached = v + f <= target;
                error_estimate = Some(ErrorEstimate {
                    target,
                    variance: v,
                    floor: f,
                    floor_source: src,
                    reached,
                });
                if v <= goal {
                    break;
                }
                // Variance ~ 1/spp: the samples still needed, +10%.
                let n = (s1 - first) as f64;
                needed = Some((n * (v / goal - 1.0) * 1.1).ceil().max(1.0) as u64);
            }
        }
        if log_lines && (pass == 0 || last_line.elapsed() >= PROGRESS_LINE_INTERVAL || s1 == s.spp)
        {
            // Plain lines for a scheduler's log (no terminal control codes).
            last_line = Instant::now();
            let of = match s.time_limit {
                Some(t) => format!("of a {:.1} s budget", t.as_secs_f64()),
                None => format!(
                    "of {}, {:.1}%",
                    s.spp,
                    100.0 * (s1 - first) as f64 / (s.spp - first).max(1) as f64
                ),
            };
            eprintln!(
                "progress: samples {first}..{s1} done ({of}) after {:.1} s",
                elapsed_completed.as_secs_f64()
            );
        }
        if let Some(a) = &s.adaptive {
            for (p, on) in active.iter_mut().enumerate() {
                if *on && a.converged(&lum[p]) {
                    *on = false;
                    remaining -= 1;
                }
            }
            if remaining == 0 {
                break;
            }
        }
        pass += 1;
    }
    bar.finish_and_clear();
    if let Some(r) = alloc_report.as_mut() {
        r.set_counts(film.counts());
        if allocating && !r.used {
            r.note = format!(
                "the render ended within the {} uniform samples per pixel that come first",
                allocate::UNIFORM_SAMPLES
            );
        }
    }
    let aovs = s
        .aovs
        .iter()
        .map(|&a| {
            let img = match (&aov_buf, a) {
                (Some(b), a) if a.needs_hit() => b.image(a, film.counts()),
                _ => film.count_image(),
            };
            (a, img)
        })
        .collect();
    RenderResult {
        film,
        stats,
        elapsed: start.elapsed(),
        elapsed_completed,
        spp_done,
        samples,
        converged: if s.adaptive.is_some() {
            npix as u64 - remaining
        } else {
            0
        },
        cancelled,
        timed_out,
        aovs,
        error_estimate,
        allocation: alloc_report,
    }
}

/// Integrators that render whole passes themselves
/// ([`Integrator::render_passes`], e.g. `sppm`): one pass is one sample per
/// pixel, `spp` bounds the passes, the time budget and cancellation drop the
/// pass in flight as above. Adaptive sampling and the allocation do not
/// apply (every pixel takes part in every photon pass): the allocation's
/// report says so.
fn render_self_driven(
    ctx: &Context,
    integrator: &dyn Integrator,
    s: &RenderSettings,
    cancel: &AtomicBool,
    start: Instant,
    deadline: Option<Instant>,
) -> Option<RenderResult> {
    let job = crate::integrators::PassJob {
        max_passes: s.spp,
        sampler: &s.sampler,
        deadline,
        cancel,
        hit_aovs: s.aovs.iter().any(|a| a.needs_hit()),
    };
    let out = integrator.render_passes(ctx, &job)?;
    let aovs = s
        .aovs
        .iter()
        .map(|&a| {
            let img = match (&out.aovs, a) {
                (Some(b), a) if a.needs_hit() => b.image(a, out.film.counts()),
                _ => out.film.count_image(),
            };
            (a, img)
        })
        .collect();
    let samples = out.film.counts().iter().map(|&c| c as u64).sum();
    // `--allocation variance` does not apply (a pass is one sample of every
    // pixel), and says so as the driver's other uniform cases do.
    let allocation = (s.allocation == Allocation::Variance).then(|| {
        let mut r = AllocationReport {
            note: "the integrator renders its own passes, one sample of every pixel each".into(),
            ..AllocationReport::default()
        };
        r.set_counts(out.film.counts());
        r
    });
    Some(RenderResult {
        film: out.film,
        stats: out.stats,
        elapsed: start.elapsed(),
        elapsed_completed: out.elapsed_completed,
        spp_done: out.passes,
        samples,
        converged: 0,
        cancelled: out.cancelled,
        timed_out: out.timed_out,
        aovs,
        error_estimate: None,
        allocation,
    })
}

/// A single pixel's estimate, for tests and debugging: the same samples the
/// driver would take with the independent sampler.
pub fn render_pixel(
    ctx: &Context,
    integrator: &dyn Integrator,
    x: u32,
    y: u32,
    spp: u32,
    seed: u64,
) -> Vec3 {
    let (w, h) = (ctx.scene.film.width, ctx.scene.film.height);
    let pixel = y as u64 * w as u64 + x as u64;
    let mut st = Stats::default();
    let mut sum = DVec3::ZERO;
    for i in 0..spp {
        let mut sampler = Sampler::new(seed, pixel, i as u64);
        let j = sampler.next_2d();
        let ray = ctx
            .scene
            .camera
            .generate_ray((x as f32 + j.x) / w as f32, (y as f32 + j.y) / h as f32);
        sum += integrator.li(ctx, &ray, &mut sampler, &mut st).as_dvec3();
    }
    (sum / spp.max(1) as f64).as_vec3()
}

#[cfg(test)]
mod tests;
