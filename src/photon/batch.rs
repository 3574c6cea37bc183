//! Photon tracing in ray batches (issue 11): a chunk of photon indices
//! traced as a wavefront. Up to `width` photon paths are live at once; each
//! round sends all their next rays through [`crate::accel::Accel::intersect_batch`]
//! (Embree's `rtcIntersect1M` stream, the Rust BVH's scalar loop), then
//! scatters each lane with the scalar tracer's own bounce
//! ([`super::trace::scatter`]: the store, BSDF sample and Russian roulette),
//! drops the paths that ended and refills the freed lanes from the next
//! photon indices of the chunk.
//!
//! The map is bit-identical to the scalar tracer's ([`super::trace::trace_one`])
//! for any `width`: photon `i` draws only from its own stream (seed, i) and
//! its bounces run the same code on the same hits, so only the order of the
//! stores changes; each store is tagged with its photon's place in the chunk
//! and a stable counting sort puts them back in index order (a photon's own
//! stores stay in bounce order). The hits must then be those of
//! `Accel::intersect` bit for bit, and Embree's stream is not that on every
//! geometry: on its native spheres `rtcIntersect1M` runs packet kernels
//! whose distances differ from `rtcIntersect1`'s in the last bits (measured:
//! photon positions 7 ulp apart after a pass through the glass sphere; the
//! triangles agree exactly, `tests/photon_batch.rs` on the Cornell box). So a
//! lane whose batched answer is a non-mesh shape, or whose ray segment up to
//! that answer meets the (padded) bounding box of one, asks `intersect`
//! again ([`Exact`]): every answer that could differ is re-asked, so the
//! hits are the scalar ones. Scenes with media stay on the scalar tracer
//! ([`super::media_trace`]): a photon there steps through free flights and
//! null boundaries between hits, which this loop does not.

use crate::geometry::{Aabb, Hit, Ray};
use crate::integrators::Context;
use crate::scene::{Geometry, Scene};

use super::trace::{emit, scatter, Emitted, PassOptions, PhotonPath, RawPhoton};

/// The shapes whose batched hits may differ from `Accel::intersect`'s in
/// rounding (spheres, cylinders, instances: everything but plain meshes),
/// as padded bounding boxes, and which shape indices they are.
#[derive(Clone, Debug, Default)]
pub(crate) struct Exact {
    boxes: Vec<Aabb>,
    inexact: Vec<bool>,
}

impl Exact {
    pub(crate) fn new(scene: &Scene) -> Exact {
        let inexact: Vec<bool> = scene
            .shapes
            .iter()
            .map(|s| !matches!(s.geometry, Geometry::Mesh(_)))
            .collect();
        let boxes = scene
            .shapes
            .iter()
            .zip(&inexact)
            .filter(|(_, &x)| x)
            .map(|(s, _)| {
                let b = s.geometry.bounds();
                // Padded by far more than any rounding of a hit distance.
                let pad = (b.max - b.min).max_element() * 1e-3
                    + b.min.abs().max(b.max.abs()).max_element() * 1e-5
                    + 1e-6;
                Aabb {
                    min: b.min - pad,
                    max: b.max + pad,
                }
            })
            .collect();
        Exact { boxes, inexact }
    }

    /// Whether the batched answer `hit` to `ray` must be asked again of
    /// `Accel::intersect`.
    #[inline]
    fn must_requery(&self, ray: &Ray, hit: Option<&Hit>) -> bool {
        if self.boxes.is_empty() {
            return false;
        }
        let t_end = match hit {
            Some(h) => {
                if self
                    .inexact
                    .get(h.geom_id as usize)
                    .copied()
                    .unwrap_or(true)
                {
                    return true;
                }
                h.t * (1.0 + 1e-4) + 1e-6
            }
            None => ray.tmax,
        };
        let inv = ray.d.recip();
        self.boxes.iter().any(|b| {
            let t0 = (b.min - ray.o) * inv;
            let t1 = (b.max - ray.o) * inv;
            let near = t0.min(t1).max_element().max(ray.tmin);
            let far = t0.max(t1).min_element().min(t_end);
            // A direction component 0 with the origin on a padded slab
            // plane gives NaN there, which `min`/`max` drop: that slab then
            // excludes the ray, rightly (it runs outside the padded shape).
            near <= far
        })
    }
}

/// What every chunk of a pass shares: the scene, the pass's options, its
/// caustic targets and the shapes whose batched hits are re-asked.
#[derive(Clone, Copy)]
pub(crate) struct Job<'a> {
    pub(crate) ctx: &'a Context<'a>,
    pub(crate) opts: &'a PassOptions,
    pub(crate) spheres: &'a [(glam::Vec3, f32)],
    pub(crate) exact: &'a Exact,
}

/// Reusable buffers of one thread's wavefront (no allocation per chunk once
/// they have grown).
#[derive(Default)]
pub(crate) struct Wavefront {
    /// The live paths and their photon's place in the chunk.
    lanes: Vec<(u32, PhotonPath)>,
    rays: Vec<Ray>,
    hits: Vec<Option<Hit>>,
    /// Stores in the order the lanes made them, tagged by place in the chunk.
    tagged: Vec<(u32, RawPhoton)>,
    /// Stores per place in the chunk, then their offsets.
    counts: Vec<u32>,
}

impl Wavefront {
    /// Trace photons `first .. first + count` with up to `width` paths live
    /// (at least 1), appending their stores to `out` (cleared first) in
    /// photon index order, as the scalar tracer would. Returns the emission
    /// samples dropped at the source, or `None` if `abandon()` said so (it
    /// is asked before every 64th photon is emitted, as the scalar loop
    /// does; `out` is then not meaningful).
    pub(crate) fn trace_chunk(
        &mut self,
        job: &Job,
        (first, count): (u64, u32),
        width: usize,
        out: &mut Vec<RawPhoton>,
        abandon: &dyn Fn() -> bool,
    ) -> Option<u64> {
        let Job {
            ctx,
            opts,
            spheres,
            exact,
        } = *job;
        let width = width.max(1);
        out.clear();
        self.lanes.clear();
        self.tagged.clear();
        let mut dead = 0u64;
        let mut next = 0u32;
        loop {
            // Refill the free lanes from the next photon indices.
            while self.lanes.len() < width && next < count {
                if next.is_multiple_of(64) && abandon() {
                    return None;
                }
                let k = next;
                next += 1;
                match emit(ctx, opts, spheres, first + k as u64) {
                    Emitted::Dead => dead += 1,
                    Emitted::Done => {}
                    Emitted::Media(..) => {
                        unreachable!("the batched photon tracer does not run on scenes with media")
                    }
                    Emitted::Path(p) => self.lanes.push((k, p)),
                }
            }
            if self.lanes.is_empty() {
                break;
            }
            // All the live paths' next rays at once.
            self.rays.clear();
            self.rays.extend(self.lanes.iter().map(|(_, p)| p.ray));
            self.hits.clear();
            self.hits.resize(self.rays.len(), None);
            ctx.accel.intersect_batch(&self.rays, &mut self.hits);
            for (r, h) in self.rays.iter().zip(self.hits.iter_mut()) {
                if exact.must_requery(r, h.as_ref()) {
                    *h = ctx.accel.intersect(r);
                }
            }
            // Scatter each lane; keep the live ones packed at the front.
            let mut live = 0;
            for j in 0..self.lanes.len() {
                let (k, p) = &mut self.lanes[j];
                let k = *k;
                let tagged = &mut self.tagged;
                let on = scatter::<_, true>(ctx, opts, p, self.hits[j].as_ref(), |r| {
                    tagged.push((k, r))
                });
                if on {
                    if live != j {
                        self.lanes[live] = self.lanes[j].clone();
                    }
                    live += 1;
                }
            }
            self.lanes.truncate(live);
        }
        // Stable counting sort of the stores by photon.
        self.counts.clear();
        self.counts.resize(count as usize + 1, 0);
        for (k, _) in &self.tagged {
            self.counts[*k as usize + 1] += 1;
        }
        for j in 1..self.counts.len() {
            self.counts[j] += self.counts[j - 1];
        }
        if let Some(&(_, fill)) = self.tagged.first() {
            out.resize(self.tagged.len(), fill);
        }
        for (k, r) in &self.tagged {
            let at = &mut self.counts[*k as usize];
            out[*at as usize] = *r;
            *at += 1;
        }
        Some(dead)
    }
}
