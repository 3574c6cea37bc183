//! [`PhotonMapper`]'s final gather: the radiance a gather ray reads from
//! the global map (through the precomputed irradiance where it agrees), the
//! corner guard's extra bounce, and the caustic-map and direct-light terms
//! that the camera path and the irradiance cache share.

use std::sync::atomic::Ordering::Relaxed;

use glam::Vec3;

use super::PhotonMapper;
use crate::geometry::Ray;
use crate::integrators::{Context, Stats};
use crate::photon::estimate::{lambertian_radiance_estimate, radiance_estimate};
use crate::photon::kdtree::{Nearest, PhotonMap};
use crate::sampling::Sampler;
use crate::scene::bsdf;
use crate::scene::shape::{surface_interaction, Interaction};

impl PhotonMapper {
    /// Direct light at `it` by one light sample (no MIS: the BSDF-sampled
    /// side of this integrator is the gather, which skips emission).
    pub(super) fn direct(
        &self,
        ctx: &Context,
        it: &Interaction,
        b: &crate::scene::Bsdf,
        s: &mut Sampler,
        stats: &mut Stats,
    ) -> Vec3 {
        crate::integrators::direct_light(ctx, it, b, s, stats)
    }

    /// Radiance from the global map seen along a gather ray: follows delta
    /// lobes (up to 4) to the first non-specular surface and reads the map
    /// there; emission and the environment are skipped (direct light and
    /// caustics at the gather origin come from the other terms). The
    /// caller counts its rays in `gathers` (once per camera hit).
    pub(super) fn gather_lookup(
        &self,
        ctx: &Context,
        ray: Ray,
        s: &mut Sampler,
        stats: &mut Stats,
        buf: &mut Nearest,
    ) -> Vec3 {
        self.gather_radiance_guarded(ctx, ray, s, stats, buf, self.corner_guard > 0.0)
            .0
    }

    /// [`Self::gather_lookup`] with the distance to the ray's first hit
    /// (infinite on a miss), for the irradiance cache's records; each call
    /// is counted in `gathers`.
    pub(crate) fn gather_radiance(
        &self,
        ctx: &Context,
        ray: Ray,
        s: &mut Sampler,
        stats: &mut Stats,
        buf: &mut Nearest,
    ) -> (Vec3, f32) {
        self.gathers.fetch_add(1, Relaxed);
        self.gather_radiance_guarded(ctx, ray, s, stats, buf, self.corner_guard > 0.0)
    }

    /// The radiance leaving `it` toward `it.wo` as the global map gives it:
    /// the nearest agreeing radiance photon's `rho E / pi` on a Lambertian
    /// surface (Christensen), else (other BSDFs, no radiance photon near)
    /// the full k-nearest estimate.
    pub(super) fn map_radiance(
        &self,
        map: &PhotonMap,
        it: &Interaction,
        b: &crate::scene::Bsdf,
        buf: &mut Nearest,
    ) -> Vec3 {
        if let Some(rm) = &self.radiance {
            if let Some(rho) = bsdf::lambertian_reflectance(b, it) {
                if rho.max_element() <= 0.0 {
                    return Vec3::ZERO;
                }
                let n = if it.wo.dot(it.point.n) >= 0.0 {
                    it.point.n
                } else {
                    -it.point.n
                };
                let p = self.params(false);
                let half = p.disc * self.radius;
                if let Some(e) = rm.lookup(it.point.p, n, p.max_dist2, half) {
                    return rho * e * std::f32::consts::FRAC_1_PI;
                }
                self.fallbacks.fetch_add(1, Relaxed);
            }
        }
        radiance_estimate(map, it, b, &self.params(false), buf)
    }

    /// The corner guard's extra bounce at a gather hit `it`: direct light,
    /// the caustic map, and one BSDF-sampled ray reading the global map.
    fn one_more_bounce(
        &self,
        ctx: &Context,
        it: &Interaction,
        b: &crate::scene::Bsdf,
        s: &mut Sampler,
        stats: &mut Stats,
        buf: &mut Nearest,
    ) -> Vec3 {
        let mut l = crate::integrators::direct_light(ctx, it, b, s, stats);
        if let Some(c) = &self.caustic.map {
            l += radiance_estimate(c, it, b, &self.params(true), buf);
        }
        if let Some(bs) = bsdf::sample(b, it, s.next_1d(), s.next_2d()) {
            if !bs.delta {
                let r = it.point.spawn_ray(bs.wi);
                l += bs.weight * self.gather_radiance_guarded(ctx, r, s, stats, buf, false).0;
            }
        }
        l
    }

    fn gather_radiance_guarded(
        &self,
        ctx: &Context,
        mut ray: Ray,
        s: &mut Sampler,
        stats: &mut Stats,
        buf: &mut Nearest,
        guard: bool,
    ) -> (Vec3, f32) {
        let mut first_t = f32::INFINITY;
        let Some(map) = &self.global.map else {
            return (Vec3::ZERO, first_t);
        };
        let mut beta = Vec3::ONE;
        for bounce in 0..4 {
            stats.rays += 1;
            let Some(hit) = ctx.accel.intersect(&ray) else {
                return (Vec3::ZERO, first_t);
            };
            if bounce == 0 {
                first_t = hit.t * ray.d.length();
            }
            let si = hit.geom_id as usize;
            let sh = &ctx.scene.shapes[si];
            let it = surface_interaction(sh, si, &ray, &hit);
            let b = &ctx.scene.bsdfs[sh.bsdf];
            if bsdf::has_smooth(b) {
                let guard = guard && bounce == 0 && first_t < self.corner_guard * self.radius;
                let l = if guard {
                    self.guarded_hits.fetch_add(1, Relaxed);
                    self.one_more_bounce(ctx, &it, b, s, stats, buf)
                } else {
                    self.map_radiance(map, &it, b, buf)
                };
                return (beta * l, first_t);
            }
            let Some(bs) = bsdf::sample(b, &it, s.next_1d(), s.next_2d()) else {
                return (Vec3::ZERO, first_t);
            };
            beta *= bs.weight;
            ray = it.point.spawn_ray(bs.wi);
        }
        (Vec3::ZERO, first_t)
    }

    /// The caustic-map radiance estimate at `it` (zero without a caustic
    /// map).
    pub(crate) fn caustic_radiance(
        &self,
        it: &Interaction,
        b: &crate::scene::Bsdf,
        buf: &mut Nearest,
    ) -> Vec3 {
        match &self.caustic.map {
            Some(c) => radiance_estimate(c, it, b, &self.params(true), buf),
            None => Vec3::ZERO,
        }
    }

    /// [`Self::caustic_radiance`] on a Lambertian surface of reflectance
    /// `rho` seen from the side of `normals` (shading, geometric), without
    /// a BSDF evaluation per photon
    /// ([`crate::photon::estimate::lambertian_radiance_estimate`]; the
    /// irradiance cache's first diffuse vertex, where the caustic lookup
    /// is most of a camera sample's cost on caustic scenes).
    pub(crate) fn caustic_radiance_lambertian(
        &self,
        it: &Interaction,
        normals: (Vec3, Vec3),
        rho: Vec3,
        buf: &mut Nearest,
    ) -> Vec3 {
        match &self.caustic.map {
            Some(c) => lambertian_radiance_estimate(c, it, normals, rho, &self.params(true), buf),
            None => Vec3::ZERO,
        }
    }
}
