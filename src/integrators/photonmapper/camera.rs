//! [`PhotonMapper`]'s camera path on scenes without media: the
//! rendering-equation split of the seed's slide 101 at the first
//! non-specular surface seen through any chain of mirrors and glass, and
//! the `component` views (slides 53, 97-100).

use std::sync::atomic::Ordering::Relaxed;

use glam::{DVec3, Vec3};

use super::{Component, PhotonMapper};
use crate::geometry::Ray;
use crate::integrators::{Context, Stats};
use crate::photon::estimate::radiance_estimate;
use crate::photon::kdtree::Nearest;
use crate::sampling::Sampler;
use crate::scene::light::area_emission_at;
use crate::scene::shape::{surface_interaction, Interaction};
use crate::scene::{bsdf, Emitter};

impl PhotonMapper {
    pub(super) fn li_with(
        &self,
        ctx: &Context,
        ray: &Ray,
        sampler: &mut Sampler,
        stats: &mut Stats,
        buf: &mut Nearest,
        mut probe: Option<&mut GatherProbe>,
    ) -> Vec3 {
        let scene = ctx.scene;
        let mut l = Vec3::ZERO;
        let mut beta = Vec3::ONE;
        let mut ray = *ray;
        // Seen through at least one delta bounce: the "specular" term.
        let mut via_specular = false;
        let want = |c: Component, via: bool| {
            let class = if via { Component::Specular } else { c };
            self.component == Component::All || self.component == class
        };
        for _depth in 0..self.max_depth {
            stats.rays += 1;
            let Some(hit) = ctx.accel.intersect(&ray) else {
                // Reached through delta lobes only (or directly): emission
                // that no other term accounts for.
                if want(Component::Direct, via_specular) {
                    l += beta * ctx.lights.env_radiance(scene, ray.d.normalize());
                }
                break;
            };
            let si = hit.geom_id as usize;
            let shape = &scene.shapes[si];
            let it = surface_interaction(shape, si, &ray, &hit);
            if let Some(e) = shape.emitter {
                if let em @ Emitter::Area { .. } = &scene.emitters[e] {
                    if want(Component::Direct, via_specular) {
                        l += beta * area_emission_at(em, &it);
                    }
                }
            }
            let b = &scene.bsdfs[shape.bsdf];
            if bsdf::has_smooth(b) {
                if self.component == Component::Photons {
                    return self.photon_dot(&it, buf);
                }
                if self.fast_estimate {
                    if let Some(g) = &self.global.map {
                        let e = radiance_estimate(g, &it, b, &self.params(false), buf);
                        if want(Component::Indirect, via_specular) {
                            l += beta * e;
                        }
                    } else {
                        let d = self.direct(ctx, &it, b, sampler, stats);
                        if want(Component::Direct, via_specular) {
                            l += beta * d;
                        }
                    }
                } else {
                    // Every term is computed whatever the component, so the
                    // sample streams and the terms' sum match `all` exactly.
                    let d = self.direct(ctx, &it, b, sampler, stats);
                    if want(Component::Direct, via_specular) {
                        l += beta * d;
                    }
                    if let Some(c) = &self.caustic.map {
                        let e = radiance_estimate(c, &it, b, &self.params(true), buf);
                        if want(Component::Caustics, via_specular) {
                            l += beta * e;
                        }
                    }
                    if self.global.map.is_some() {
                        let t0 = probe.as_ref().map(|_| std::time::Instant::now());
                        let mut sums = probe.as_ref().map(|_| GatherSums::default());
                        let g = self.final_gather_with(
                            b,
                            &it,
                            sampler,
                            |wi, s| {
                                let r = it.point.spawn_ray(wi);
                                self.gather_lookup(ctx, r, s, stats, buf)
                            },
                            sums.as_mut(),
                        );
                        if let (Some(p), Some(t0), Some(sums)) = (probe.as_deref_mut(), t0, sums) {
                            p.record(beta, &sums, self.gather_rays, t0.elapsed().as_secs_f64());
                        }
                        if want(Component::Indirect, via_specular) {
                            l += beta * g / self.gather_rays as f32;
                        }
                    }
                }
            }
            let Some(wi) = follow_delta(b, &it, sampler, &mut beta) else {
                break;
            };
            via_specular = true;
            ray = it.point.spawn_ray(wi);
        }
        l
    }

    /// Final gathering at `it` (slide 101's indirect term): the sum over
    /// `gather_rays` BSDF samples of each non-delta one's weight times what
    /// `read` returns for its direction (the radiance arriving along it);
    /// the caller divides by `gather_rays` (delta samples count as zero:
    /// the specular term covers them). Counts the rays traced in `gathers`,
    /// one atomic add per call.
    pub(super) fn final_gather(
        &self,
        b: &crate::scene::Bsdf,
        it: &Interaction,
        sampler: &mut Sampler,
        read: impl FnMut(Vec3, &mut Sampler) -> Vec3,
    ) -> Vec3 {
        self.final_gather_with(b, it, sampler, read, None)
    }

    /// [`Self::final_gather`], also summing each ray's term and its square
    /// into `sums` when given (the gather-ray pilot's evidence; the same
    /// samples are drawn either way).
    pub(super) fn final_gather_with(
        &self,
        b: &crate::scene::Bsdf,
        it: &Interaction,
        sampler: &mut Sampler,
        mut read: impl FnMut(Vec3, &mut Sampler) -> Vec3,
        mut sums: Option<&mut GatherSums>,
    ) -> Vec3 {
        let mut g = Vec3::ZERO;
        let mut traced = 0u64;
        for _ in 0..self.gather_rays {
            let Some(bs) = bsdf::sample(b, it, sampler.next_1d(), sampler.next_2d()) else {
                continue;
            };
            if bs.delta {
                continue;
            }
            traced += 1;
            let c = bs.weight * read(bs.wi, sampler);
            if let Some(s) = sums.as_deref_mut() {
                let c64 = c.as_dvec3();
                s.sum2 += c64 * c64;
            }
            g += c;
        }
        if let Some(s) = sums {
            s.sum = g.as_dvec3();
        }
        self.gathers.fetch_add(traced, Relaxed);
        g
    }

    /// White where a stored photon (global or caustic map) lies within 1/50
    /// of the search radius of `it`, else black.
    pub(super) fn photon_dot(&self, it: &Interaction, buf: &mut Nearest) -> Vec3 {
        let r = self.radius / 50.0;
        for m in [&self.global.map, &self.caustic.map].into_iter().flatten() {
            m.k_nearest(it.point.p, 1, r * r, buf);
            if !buf.is_empty() {
                return Vec3::ONE;
            }
        }
        Vec3::ZERO
    }
}

/// One final gather's per-ray terms (`weight x radiance`, delta and failed
/// samples counting as zero): their sum and their sum of squares.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct GatherSums {
    pub(super) sum: DVec3,
    pub(super) sum2: DVec3,
}

/// What the gather-ray pilot ([`super::gather_choice`]) measures in one
/// camera sample: the variance one gather ray adds to the sample's value
/// (summed over the sample's gathers, each scaled by its path's throughput
/// squared), and the time spent in the gathers.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct GatherProbe {
    /// Per channel: `sum over gathers of beta² s²`, `s²` the sample
    /// variance of that gather's per-ray terms; the sample's gather noise
    /// with `G` rays is this over `G`.
    pub(super) var_one_ray: DVec3,
    /// Seconds inside the final gathers.
    pub(super) secs: f64,
    /// Gather rays drawn (delta and failed samples included).
    pub(super) rays: u64,
}

impl GatherProbe {
    fn record(&mut self, beta: Vec3, s: &GatherSums, rays: u32, secs: f64) {
        self.secs += secs;
        self.rays += rays as u64;
        if rays < 2 {
            return;
        }
        let n = rays as f64;
        let var = (s.sum2 - s.sum * s.sum / n) / (n - 1.0);
        let b = beta.as_dvec3();
        let v = b * b * var.max(DVec3::ZERO);
        if v.is_finite() {
            self.var_one_ray += v;
        }
    }
}

/// One step of a camera path through mirrors and glass, shared by the
/// media-free path ([`PhotonMapper::li_with`]) and the media path
/// (`li_media`): when `b` has a delta lobe, sample `b` once and, if the
/// sample is a delta one, multiply `beta` by its weight and return its
/// direction (unnormalised, as the BSDF gives it). `None` ends the path: no
/// delta lobe, a non-delta sample (its light is already covered by the
/// direct, caustic and gather terms at `it`), or a path whose throughput
/// fell to zero.
pub(super) fn follow_delta(
    b: &crate::scene::Bsdf,
    it: &Interaction,
    sampler: &mut Sampler,
    beta: &mut Vec3,
) -> Option<Vec3> {
    if !bsdf::has_delta(b) {
        return None;
    }
    let bs = bsdf::sample(b, it, sampler.next_1d(), sampler.next_2d())?;
    if !bs.delta {
        return None;
    }
    *beta *= bs.weight;
    if beta.max_element() <= 0.0 {
        return None;
    }
    Some(bs.wi)
}
