//! [`PhotonMapper`]'s camera path on scenes without media: the
//! rendering-equation split of the seed's slide 101 at the first
//! non-specular surface seen through any chain of mirrors and glass, and
//! the `component` views (slides 53, 97-100).

use std::sync::atomic::Ordering::Relaxed;

use glam::Vec3;

use super::{Component, PhotonMapper};
use crate::geometry::Ray;
use crate::integrators::{Context, Stats};
use crate::photon::estimate::radiance_estimate;
use crate::photon::kdtree::Nearest;
use crate::sampling::Sampler;
use crate::scene::light::area_emission;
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
                if let Emitter::Area { radiance, .. } = &scene.emitters[e] {
                    if want(Component::Direct, via_specular) {
                        l += beta * area_emission(*radiance, &it.point, it.wo);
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
                        let mut g = Vec3::ZERO;
                        let mut traced = 0u64;
                        for _ in 0..self.gather_rays {
                            let Some(bs) =
                                bsdf::sample(b, &it, sampler.next_1d(), sampler.next_2d())
                            else {
                                continue;
                            };
                            if bs.delta {
                                continue;
                            }
                            let r = it.point.spawn_ray(bs.wi);
                            traced += 1;
                            g += bs.weight * self.gather_lookup(ctx, r, sampler, stats, buf);
                        }
                        // One atomic add per camera hit, not per ray.
                        self.gathers.fetch_add(traced, Relaxed);
                        if want(Component::Indirect, via_specular) {
                            l += beta * g / self.gather_rays as f32;
                        }
                    }
                }
            }
            if !bsdf::has_delta(b) {
                break;
            }
            // Follow the delta part; a non-delta sample is already covered.
            let Some(bs) = bsdf::sample(b, &it, sampler.next_1d(), sampler.next_2d()) else {
                break;
            };
            if !bs.delta {
                break;
            }
            beta *= bs.weight;
            if beta.max_element() <= 0.0 {
                break;
            }
            via_specular = true;
            ray = it.point.spawn_ray(bs.wi);
        }
        l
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
