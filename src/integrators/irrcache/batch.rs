//! The render's camera samples in batches ([`Integrator::li_batch`]): a
//! tile's camera rays go to the accelerator as one batch (the incoherent
//! entry point: Embree's coherent context moved one camera ray in 262k on
//! the plain box, so the image would no longer be the scalar one), the
//! light samples of every sample whose first vertex is diffuse as one
//! shadow-ray batch, then each sample's cache lookup (Embree answers a
//! batch through `rtcIntersect1M` / `rtcOccluded1M`, at about 0.74 of its
//! own ray rate against 0.4 for one-ray calls: BENCHMARKS.md, "Issues 11
//! and 12 on the idle machine after the seventh session's merges").
//!
//! Each sample draws from its own [`Sampler`] the same dimensions in the
//! same order as [`IrrCache::shade`] (the delta chain's BSDF samples, the
//! light samples, the caustic read's roulette where `caustic_lookups` < 1,
//! then an on-the-spot record's key), and adds the same
//! values in the same order, so the image is the scalar one bit for bit
//! (tested), for any thread count and on either backend (the Rust BVH's
//! batch entry points are its one-ray calls in a loop). Samples whose
//! camera ray reaches mirrors or glass continue their chain one ray at a
//! time; those whose first non-specular vertex is not Lambertian are
//! rendered by the inner integrator as in the scalar path.
//!
//! [`Integrator::li_batch`]: crate::integrators::Integrator::li_batch

use std::cell::RefCell;

use glam::Vec3;

use super::{Chain, DiffusePoint, IrrCache};
use crate::geometry::{Hit, Ray};
use crate::integrators::{Context, Stats};
use crate::sampling::Sampler;

/// A thread's batch buffers, kept between calls (a batch of 4096 samples
/// holds about a megabyte of interactions: allocated per call it would be
/// mapped and page-faulted in each time).
#[derive(Default)]
struct Scratch {
    /// One per sample of the call, in the caller's order.
    samplers: Vec<Sampler>,
    hits: Vec<Option<Hit>>,
    /// The samples whose first non-specular vertex is Lambertian: their
    /// index in the call and that vertex.
    diffuse: Vec<(u32, DiffusePoint)>,
    /// The light samples' shadow rays, the slot in `light` each fills and
    /// what it adds where unblocked.
    shadow: Vec<Ray>,
    shadow_of: Vec<u32>,
    contrib: Vec<Vec3>,
    /// Per diffuse sample, its light samples in order: the unblocked
    /// contribution, `None` where blocked or empty.
    light: Vec<Option<Vec3>>,
    blocked: Vec<bool>,
}

/// The most shadow rays one batch holds (a thread's buffers stay near a
/// few megabytes whatever `light_samples` is).
const MAX_SHADOW_BATCH: usize = 1 << 16;

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

impl IrrCache {
    /// `out[i]` = [`IrrCache::shade`] of `rays[i]` drawing from
    /// `samplers[i]` (past the camera's dimensions), the rays in batches.
    pub(super) fn shade_batch(
        &self,
        ctx: &Context,
        rays: &[Ray],
        samplers: &[Sampler],
        out: &mut [Vec3],
        stats: &mut Stats,
    ) {
        assert!(rays.len() == samplers.len() && rays.len() == out.len());
        SCRATCH.with(|cell| {
            let mut guard = cell.borrow_mut();
            self.run_batch(ctx, rays, samplers, out, stats, &mut guard);
        });
    }

    fn run_batch(
        &self,
        ctx: &Context,
        rays: &[Ray],
        samplers: &[Sampler],
        out: &mut [Vec3],
        stats: &mut Stats,
        sc: &mut Scratch,
    ) {
        let Scratch {
            samplers: smp,
            hits,
            diffuse,
            shadow,
            shadow_of,
            contrib,
            light,
            blocked,
        } = sc;
        smp.clear();
        smp.extend_from_slice(samplers);
        hits.clear();
        hits.resize(rays.len(), None);
        stats.rays += rays.len() as u64;
        ctx.accel.intersect_batch(rays, hits);
        // The first vertex of each sample; the chains through mirrors and
        // glass go on one ray at a time.
        diffuse.clear();
        for (i, (ray, hit)) in rays.iter().zip(hits.iter()).enumerate() {
            let sampler = &mut smp[i];
            let mut chain = Chain::new(*ray);
            let first = match self.chain_step(ctx, &mut chain, hit.as_ref(), sampler) {
                Some(f) => f,
                None => self.chain_from(ctx, chain, self.max_chain - 1, sampler, stats),
            };
            match self.shade_not_diffuse(ctx, first, sampler, stats) {
                Ok(l) => out[i] = l,
                Err(dp) => match self.record_dot(&dp) {
                    Some(l) => out[i] = l,
                    None => diffuse.push((i as u32, dp)),
                },
            }
        }
        // Their light samples, the shadow rays in batches of at most
        // `MAX_SHADOW_BATCH` rays (`light_samples` may be up to 1024: a
        // whole call's shadow rays at once would hold 4096 x 1024 slots per
        // thread); each sample draws from its own sampler, so the grouping
        // does not change the image.
        let scene = ctx.scene;
        let m = self.light_sample_count();
        let per = (MAX_SHADOW_BATCH / m.max(1)).max(1);
        for part in diffuse.chunks(per) {
            shadow.clear();
            shadow_of.clear();
            contrib.clear();
            light.clear();
            for (i, dp) in part.iter() {
                let b = &scene.bsdfs[scene.shapes[dp.it.shape].bsdf];
                self.light_samples_at(ctx, dp, b, &mut smp[*i as usize], stats, |s| {
                    if let Some((r, c)) = s {
                        shadow.push(r);
                        shadow_of.push(light.len() as u32);
                        contrib.push(c);
                    }
                    light.push(None);
                });
            }
            blocked.clear();
            blocked.resize(shadow.len(), false);
            ctx.accel.occluded_batch(shadow, blocked);
            for ((&slot, &c), &b) in shadow_of.iter().zip(contrib.iter()).zip(blocked.iter()) {
                if !b {
                    light[slot as usize] = Some(c);
                }
            }
            // The rest of each diffuse sample: caustics and the cache lookup.
            for ((i, dp), ls) in part.iter().zip(light.chunks_exact(m)) {
                let mut sum = Vec3::ZERO;
                for c in ls.iter().flatten() {
                    sum += *c;
                }
                let direct = self.light_mean(sum);
                let i = *i as usize;
                out[i] = self.shade_diffuse(ctx, dp, direct, &mut smp[i], stats);
            }
        }
    }
}
