//! `photonmapper` on scenes with participating media: the volume photon map
//! (Jensen and Christensen 1998, *Efficient simulation of light transport
//! in scenes with participating media using photon maps*) read by ray
//! marching.
//!
//! ```xml
//! <integrator type="photonmapper">
//!     <integer name="volume_photons" value="200000"/> <!-- stored in the volume map -->
//!     <integer name="volume_lookup" value="50"/>      <!-- k of the volume estimate -->
//!     <float name="volume_radius" value="..."/>       <!-- default: from the photon density -->
//!     <float name="volume_step" value="..."/>         <!-- ray-march step; default: the volume radius -->
//!     <float name="volume_share" value="0.15"/>       <!-- under --time: share of the time left the volume pass traces -->
//! </integrator>
//! ```
//!
//! Only scenes with a `<medium>` run this code (the media-free path of the
//! integrator is untouched, and no volume map is built: [`plan_volume`]).
//!
//! A camera ray (and whatever it follows through mirrors, glass and `null`
//! boundaries) is **ray marched** through each medium it crosses (their
//! §5.2, eq. 9): from a jittered offset, steps of `volume_step`, at each
//! point `x` at distance `t` adding `T(t) dt` times
//! - single scattering by next-event estimation: `sigma_s(x)` x phase x the
//!   light's radiance x the shadow ray's transmittance through media and
//!   `null` boundaries (Mitsuba's `sample_emitters` turns it off), and
//! - multiple scattering and volume caustics from the volume map's radiance
//!   estimate ([`crate::photon::volume::volume_estimate`], its photons
//!   without the single-scattering flag, which the first term covers).
//!
//! The jittered offset makes the sum an unbiased estimate of the integral
//! of those terms along the segment; `T` is exact in a homogeneous medium
//! and the product of the steps' `exp(-sigma_t dt)` in a heterogeneous one
//! (the march's only approximation there). The surface behind is seen
//! through `T` of the whole segment. Direct light at surfaces takes the
//! shadow ray's transmittance too.
//!
//! **Final gather rays** crossing a medium draw one free flight (the
//! media module's sampler, unbiased): at a collision `x` they return the
//! flight's weight `T sigma_s / p` times `L_i = estimate / sigma_s` from
//! the whole volume map (single scattering included: a gather ray has no
//! next-event estimate of its own); past it, the surface reads the global
//! map as without media. The corner guard applies as without media: a
//! gather ray whose first surface lies closer than `corner_guard` global
//! radii to its origin continues one more bounce there (direct light
//! through the media, the caustic map, one BSDF-sampled gather ray).
//!
//! Components: single scattering counts as `direct`, the volume map as
//! `indirect` (or `specular` when seen through mirrors and glass).

use std::sync::atomic::Ordering::Relaxed;
use std::time::Instant;

use glam::Vec3;

use super::camera::follow_delta;
use super::params::{MAX_AUTO_LOOKUP, MAX_AUTO_PHOTONS};
use super::{Component, MapPlan, PhotonMapper};
use crate::accel::passthrough::MAX_CROSSINGS;
use crate::geometry::{Hit, Ray};
use crate::integrators::volpath::tracer::{medium_point, shadow_transmittance};
use crate::integrators::{Context, Stats};
use crate::media::Crossings;
use crate::media::{Density, Medium};
use crate::photon::kdtree::{Nearest, PhotonMap};
use crate::photon::trace::{trace_photons_until, MapKind, PassOptions};
use crate::photon::volume::{self, volume_estimate, Scattering, VolumeParams};
use crate::sampling::Sampler;
use crate::scene::light::{area_emission_at, NoSample};
use crate::scene::shape::{surface_interaction, Interaction};
use crate::scene::{bsdf, Bsdf, Emitter, Scene, Shape};

/// Most ray-march steps along one segment (the step grows past it).
pub const MAX_MARCH_STEPS: usize = 512;

/// The volume map and its parameters, as `preprocess` built them.
#[derive(Default)]
pub(super) struct VolumeState {
    pub(super) map: Option<PhotonMap>,
    pub(super) emitted: u64,
    pub(super) capped: bool,
    pub(super) millis: f64,
    /// Search radius and how it was set.
    pub(super) radius: f32,
    pub(super) radius_source: String,
    /// Ray-march step.
    pub(super) step: f32,
    pub(super) plan: Option<MapPlan>,
}

/// Whether the scene needs a volume map, and why.
pub fn plan_volume(scene: &Scene, photons: usize) -> MapPlan {
    let no = |r: &str| MapPlan {
        build: false,
        reason: r.to_string(),
    };
    if scene.media.is_empty() {
        no("the scene has no participating medium")
    } else if scene.emitters.is_empty() {
        no("the scene has no emitters: no photon pass")
    } else if photons == 0 {
        no("volume_photons = 0")
    } else {
        let scattering = scene.media.media.iter().filter(|m| scatters(m)).count();
        if scattering == 0 {
            no("every medium has albedo 0 or no extinction: nothing scatters (absorption only)")
        } else {
            MapPlan {
                build: true,
                reason: format!(
                    "{scattering} scattering medium(s): multiple scattering and volume caustics"
                ),
            }
        }
    }
}

/// Whether a medium can scatter light at all.
fn scatters(m: &Medium) -> bool {
    match &m.density {
        Density::Homogeneous { sigma_t, albedo } => (*sigma_t * *albedo).max_element() > 0.0,
        Density::Heterogeneous {
            albedo, majorant, ..
        } => *majorant > 0.0 && albedo.max() > 0.0,
    }
}

/// What a march along one segment gathered.
struct March {
    /// Single scattering (next-event estimation).
    direct: Vec3,
    /// The volume map's multiple scattering and volume caustics.
    map: Vec3,
    /// Transmittance of the whole segment.
    tr: Vec3,
}

impl PhotonMapper {
    /// Pass 1's volume part: trace the volume photons (when the plan says
    /// so) and set the radius and step.
    pub(super) fn build_volume(
        &mut self,
        ctx: &Context,
        seed: u64,
        deadline: Option<Instant>,
        log: &mut Vec<String>,
    ) -> Result<(), String> {
        let plan = plan_volume(ctx.scene, self.volume_photons);
        self.volume = VolumeState::default();
        if plan.build {
            let t = Instant::now();
            // Under a budget, as the surface maps: a count the scene did not
            // give is what the share traces (chunks go on while it lasts).
            let target = if deadline.is_some() && !self.given.volume_photons {
                MAX_AUTO_PHOTONS
            } else {
                self.volume_photons
            };
            let pass = trace_photons_until(
                ctx,
                &PassOptions {
                    kind: MapKind::Volume,
                    target,
                    seed,
                    targeting: false,
                    max_depth: 64,
                },
                deadline,
            );
            crate::cancel::check()?;
            let map = volume::build_map(&pass.photons);
            self.volume.emitted = pass.emitted;
            self.volume.capped = pass.capped;
            self.volume.millis = t.elapsed().as_secs_f64() * 1e3;
            if deadline.is_some() {
                self.choices.push(format!(
                    "volume photons: {} stored from {} emitted in {:.2} s ({})",
                    map.len(),
                    pass.emitted,
                    self.volume.millis / 1e3,
                    if self.given.volume_photons {
                        format!("volume_photons = {} given, cut by the volume share ({:.0}%) of the time left if it ran out first", self.volume_photons, self.volume_share * 100.0)
                    } else {
                        format!("what the volume share ({:.0}%, volume_share) of the time left traced", self.volume_share * 100.0)
                    }
                ));
                // k grows as sqrt(N) past 200k photons, as the global map's.
                if !self.given.volume_lookup {
                    let k = (50.0 * (map.len() as f64 / 200_000.0).sqrt())
                        .clamp(50.0, MAX_AUTO_LOOKUP) as usize;
                    self.volume_lookup = k;
                    self.choices.push(format!(
                        "volume_lookup k = {k}: 50 x sqrt(volume photons / 200000), in [50, {MAX_AUTO_LOOKUP}]"
                    ));
                }
            }
            self.volume.map = Some(map);
        }
        self.finish_volume(ctx, plan, log);
        Ok(())
    }

    /// Radius, step and log lines once the volume map is there (built or
    /// loaded).
    pub(super) fn finish_volume(&mut self, ctx: &Context, plan: MapPlan, log: &mut Vec<String>) {
        if ctx.scene.media.is_empty() {
            // Media-free scenes: nothing to say, nothing to set.
            self.volume.plan = Some(plan);
            return;
        }
        let diag = ctx.scene.bounds().extent().length();
        let fallback = if diag > 0.0 && diag.is_finite() {
            diag / 50.0
        } else {
            1.0
        };
        let (r, src) = match (self.volume_radius, &self.volume.map) {
            (Some(r), _) => (r, "given".to_string()),
            (None, Some(m)) => match crate::photon::estimate::density_radius(m, self.volume_lookup)
            {
                Some((r, med)) => (
                    r,
                    format!(
                        "2 x the median {}-th-neighbour distance {med:.4} over the map's photons",
                        self.volume_lookup
                    ),
                ),
                None => (
                    fallback,
                    "too few photons: 1/50 of the scene's diagonal".into(),
                ),
            },
            (None, None) => (fallback, "no map: 1/50 of the scene's diagonal".into()),
        };
        self.volume.radius = r;
        self.volume.radius_source = src;
        self.volume.step = self.volume_step.unwrap_or(r);
        match &self.volume.map {
            Some(m) => log.push(format!(
                "volume photon map: {} photons from {} emitted ({} single-scattering, skipped by camera rays), {:.1} MiB, {:.0} ms{} ({})",
                m.len(),
                self.volume.emitted,
                m.photons()
                    .iter()
                    .filter(|p| p.flags() & volume::FLAG_DIRECT != 0)
                    .count(),
                m.bytes() as f64 / (1 << 20) as f64,
                self.volume.millis,
                if self.volume.capped {
                    "; stopped at the emission cap"
                } else {
                    ""
                },
                plan.reason
            )),
            None => log.push(format!("volume photon map: not built: {}", plan.reason)),
        }
        log.push(format!(
            "photonmapper media: volume k={} r<={:.4} ({}), ray-march step {:.4}{}",
            self.volume_lookup,
            r,
            self.volume.radius_source,
            self.volume.step,
            if self.volume_step.is_some() {
                " (given)"
            } else {
                " (the volume radius)"
            }
        ));
        for l in ctx.scene.media.describe() {
            log.push(l);
        }
        self.volume.plan = Some(plan);
    }

    fn volume_params(&self) -> VolumeParams {
        VolumeParams {
            k: self.volume_lookup,
            max_dist2: self.volume.radius * self.volume.radius,
        }
    }

    /// Ray march medium `m` along `o + t d` (`d` unit), `t` in `[0, t_end]`.
    #[allow(clippy::too_many_arguments)]
    fn march(
        &self,
        ctx: &Context,
        m: usize,
        o: Vec3,
        d: Vec3,
        t_end: f32,
        s: &mut Sampler,
        stats: &mut Stats,
        buf: &mut Nearest,
    ) -> March {
        let scene = ctx.scene;
        let med = &scene.media.media[m];
        let mut out = March {
            direct: Vec3::ZERO,
            map: Vec3::ZERO,
            tr: Vec3::ONE,
        };
        let Some((t0, mut t1)) = med.support(o, d, t_end) else {
            return out;
        };
        let homogeneous_st = match &med.density {
            Density::Homogeneous { sigma_t, .. } => Some(*sigma_t),
            _ => None,
        };
        if !t1.is_finite() {
            // An unbounded homogeneous medium: march until the least
            // extinguished channel's transmittance is 1e-4.
            let s_min = homogeneous_st
                .map(|st| {
                    [st.x, st.y, st.z]
                        .into_iter()
                        .filter(|&v| v > 0.0)
                        .fold(f32::INFINITY, f32::min)
                })
                .unwrap_or(f32::INFINITY);
            if !s_min.is_finite() {
                return out;
            }
            t1 = t0 + 9.22 / s_min;
            out.tr = Vec3::ZERO;
        }
        let len = t1 - t0;
        if !(len > 0.0) {
            return out;
        }
        let mut dt = self.volume.step.max(len / MAX_MARCH_STEPS as f32);
        if !(dt > 0.0) {
            dt = len;
        }
        let n = ((len / dt).ceil() as usize).clamp(1, MAX_MARCH_STEPS);
        let u0 = s.next_1d();
        let wo = -d;
        let params = self.volume_params();
        let mut tr_het = Vec3::ONE;
        for i in 0..n {
            let t = t0 + (i as f32 + u0) * dt;
            if t >= t1 {
                break;
            }
            let x = o + d * t;
            let c = med.coefficients(x);
            let tr = match homogeneous_st {
                Some(st) => crate::media::tr(st, t),
                None => {
                    // Half a step of this point's extinction before it,
                    // half after (midpoint product).
                    let half = crate::media::tr(c.sigma_t, 0.5 * dt);
                    let before = tr_het * half;
                    tr_het = before * half;
                    before
                }
            };
            if tr.max_element() < 1e-6 {
                break;
            }
            let sigma_s = c.sigma_t * c.albedo;
            if sigma_s.max_element() <= 0.0 {
                continue;
            }
            if med.sample_emitters {
                let u_choice = s.next_1d();
                let u = s.next_2d();
                let u_extra = s.next_1d();
                match ctx
                    .lights
                    .sample(scene, &medium_point(x, wo), u_choice, u, u_extra)
                {
                    Ok(ls) => {
                        let ph = med.phase.eval(wo, ls.wi);
                        if ph > 0.0 {
                            stats.shadow_rays += 1;
                            let tl = shadow_transmittance(ctx, &ls.shadow, Some(m), s, stats);
                            out.direct += tr * sigma_s * tl * ls.weight * (ph * dt);
                        }
                    }
                    Err(NoSample::Guarded) => stats.guarded += 1,
                    Err(NoSample::Dark) => {}
                }
            }
            if let Some(map) = &self.volume.map {
                let e = volume_estimate(map, x, wo, &med.phase, Scattering::Indirect, &params, buf);
                out.map += tr * e * dt;
            }
        }
        if homogeneous_st.is_none() {
            // The rest of the segment (past the last sample) and the part
            // before the support have no extinction beyond what the steps
            // accounted for.
            out.tr = tr_het;
        } else if t_end.is_finite() {
            out.tr = crate::media::tr(homogeneous_st.unwrap_or(Vec3::ZERO), t_end);
        }
        out
    }

    /// Direct light at surface `it` (ray arrived in `medium`) with the shadow
    /// ray's transmittance through media and `null` boundaries.
    fn direct_media(
        &self,
        ctx: &Context,
        it: &Interaction,
        b: &Bsdf,
        medium: Option<usize>,
        s: &mut Sampler,
        stats: &mut Stats,
    ) -> Vec3 {
        let u_choice = s.next_1d();
        let u = s.next_2d();
        let u_extra = s.next_1d();
        match ctx.lights.sample(ctx.scene, it, u_choice, u, u_extra) {
            Ok(ls) => {
                let f = bsdf::eval(b, it, ls.wi);
                if f == Vec3::ZERO {
                    return Vec3::ZERO;
                }
                stats.shadow_rays += 1;
                let start = start_medium(ctx.scene, it, ls.wi, medium);
                let tr = shadow_transmittance(ctx, &ls.shadow, start, s, stats);
                f * ls.weight * tr
            }
            Err(NoSample::Guarded) => {
                stats.guarded += 1;
                Vec3::ZERO
            }
            Err(NoSample::Dark) => Vec3::ZERO,
        }
    }

    /// One final-gather ray in a scene with media (see the module docs):
    /// the global map at its first non-specular surface, attenuated by the
    /// media it crosses, or the volume map at a free-flight collision. With
    /// `guard`, a first surface closer to the ray's origin than
    /// `corner_guard` global radii continues one more bounce there
    /// ([`Self::one_more_bounce_media`]), as on scenes without media.
    #[allow(clippy::too_many_arguments)]
    fn gather_media(
        &self,
        ctx: &Context,
        mut ray: Ray,
        mut medium: Option<usize>,
        s: &mut Sampler,
        stats: &mut Stats,
        buf: &mut Nearest,
        guard: bool,
    ) -> Vec3 {
        let scene = ctx.scene;
        let origin = ray.o;
        let media = &scene.media;
        let channel = ((s.next_1d() * 3.0) as usize).min(2);
        let mut beta = Vec3::ONE;
        let mut bounces = 0;
        let mut crossings = Crossings::new(MAX_CROSSINGS);
        ray.d = ray.d.normalize_or_zero();
        loop {
            stats.rays += 1;
            let hit = ctx.accel.intersect(&ray);
            if let Some(m) = medium {
                let med = &media.media[m];
                let t_end = hit.map_or(f32::INFINITY, |h| h.t);
                let ff = {
                    let mut rng = || s.next_1d();
                    med.sample_free_flight(ray.o, ray.d, t_end, channel, &mut rng)
                };
                if ff.truncated {
                    stats.truncated += 1;
                }
                if !ff.weight.is_finite() {
                    stats.guarded += 1;
                    return Vec3::ZERO;
                }
                if let Some(t) = ff.t {
                    let Some(map) = &self.volume.map else {
                        return Vec3::ZERO;
                    };
                    let x = ray.o + ray.d * t;
                    let c = med.coefficients(x);
                    let sigma_s = c.sigma_t * c.albedo;
                    let e = volume_estimate(
                        map,
                        x,
                        -ray.d,
                        &med.phase,
                        Scattering::All,
                        &self.volume_params(),
                        buf,
                    );
                    let li = Vec3::select(
                        sigma_s.cmpgt(Vec3::ZERO),
                        e / sigma_s.max(Vec3::splat(f32::MIN_POSITIVE)),
                        Vec3::ZERO,
                    );
                    return beta * ff.weight * li;
                }
                beta *= ff.weight;
                if beta.max_element() <= 0.0 {
                    return Vec3::ZERO;
                }
            }
            let Some(hit) = hit else {
                return Vec3::ZERO;
            };
            let (it, b) =
                match surface_or_cross(scene, &hit, &mut ray, &mut medium, &mut crossings, stats) {
                    Step::Surface(_, it, b) => (it, b),
                    Step::Crossed => continue,
                    Step::Stop => return Vec3::ZERO,
                };
            if bsdf::has_smooth(b) {
                // Distance along the straight ray (null boundaries do not
                // bend it), as `hit.t` is on scenes without media.
                if guard
                    && bounces == 0
                    && (it.point.p - origin).length() < self.corner_guard * self.radius
                {
                    self.guarded_hits.fetch_add(1, Relaxed);
                    return beta * self.one_more_bounce_media(ctx, &it, b, medium, s, stats, buf);
                }
                let Some(map) = &self.global.map else {
                    return Vec3::ZERO;
                };
                return beta * self.map_radiance(map, &it, b, buf);
            }
            bounces += 1;
            if bounces > 4 {
                return Vec3::ZERO;
            }
            let Some(bs) = bsdf::sample(b, &it, s.next_1d(), s.next_2d()) else {
                return Vec3::ZERO;
            };
            beta *= bs.weight;
            (ray, medium) = leave(scene, &it, bs.wi, medium);
        }
    }

    /// The corner guard's extra bounce at a gather hit `it` reached in
    /// `medium`: direct light (with the shadow ray's transmittance), the
    /// caustic map, and one BSDF-sampled gather ray (unguarded) through
    /// the media.
    #[allow(clippy::too_many_arguments)]
    fn one_more_bounce_media(
        &self,
        ctx: &Context,
        it: &Interaction,
        b: &Bsdf,
        medium: Option<usize>,
        s: &mut Sampler,
        stats: &mut Stats,
        buf: &mut Nearest,
    ) -> Vec3 {
        let mut l = self.direct_media(ctx, it, b, medium, s, stats);
        l += self.caustic_radiance(it, b, buf);
        if let Some(bs) = bsdf::sample(b, it, s.next_1d(), s.next_2d()) {
            if !bs.delta {
                let (r, start) = leave(ctx.scene, it, bs.wi, medium);
                l += bs.weight * self.gather_media(ctx, r, start, s, stats, buf, false);
            }
        }
        l
    }

    /// [`PhotonMapper::li`] on a scene with media (see the module docs).
    pub(super) fn li_media(
        &self,
        ctx: &Context,
        ray: &Ray,
        sampler: &mut Sampler,
        stats: &mut Stats,
        buf: &mut Nearest,
    ) -> Vec3 {
        let scene = ctx.scene;
        let media = &scene.media;
        let mut medium = media.camera;
        let mut l = Vec3::ZERO;
        let mut beta = Vec3::ONE;
        let len = ray.d.length();
        if !(len > 0.0 && len.is_finite()) {
            return Vec3::ZERO;
        }
        let mut ray = Ray::new(ray.o, ray.d / len);
        let mut via_specular = false;
        let want = |c: Component, via: bool| {
            let class = if via { Component::Specular } else { c };
            self.component == Component::All || self.component == class
        };
        let mut depth = 0;
        let mut crossings = Crossings::new(MAX_CROSSINGS);
        while depth < self.max_depth {
            stats.rays += 1;
            let hit = ctx.accel.intersect(&ray);
            if let Some(m) = medium {
                let t_end = hit.map_or(f32::INFINITY, |h| h.t);
                let mr = self.march(ctx, m, ray.o, ray.d, t_end, sampler, stats, buf);
                if want(Component::Direct, via_specular) {
                    l += beta * mr.direct;
                }
                if want(Component::Indirect, via_specular) {
                    l += beta * mr.map;
                }
                beta *= mr.tr;
                if beta.max_element() <= 0.0 {
                    break;
                }
            }
            let Some(hit) = hit else {
                if want(Component::Direct, via_specular) {
                    l += beta * ctx.lights.env_radiance(scene, ray.d);
                }
                break;
            };
            let (shape, it, b) =
                match surface_or_cross(scene, &hit, &mut ray, &mut medium, &mut crossings, stats) {
                    Step::Surface(shape, it, b) => (shape, it, b),
                    Step::Crossed => continue,
                    Step::Stop => break,
                };
            depth += 1;
            if let Some(e) = shape.emitter {
                if let em @ Emitter::Area { .. } = &scene.emitters[e] {
                    if want(Component::Direct, via_specular) {
                        l += beta * area_emission_at(em, &it);
                    }
                }
            }
            if bsdf::has_smooth(b) {
                if self.component == Component::Photons {
                    return self.photon_dot(&it, buf);
                }
                let d = self.direct_media(ctx, &it, b, medium, sampler, stats);
                if want(Component::Direct, via_specular) {
                    l += beta * d;
                }
                if let Some(c) = &self.caustic.map {
                    let e = crate::photon::estimate::radiance_estimate(
                        c,
                        &it,
                        b,
                        &self.params(true),
                        buf,
                    );
                    if want(Component::Caustics, via_specular) {
                        l += beta * e;
                    }
                }
                if self.global.map.is_some() || self.volume.map.is_some() {
                    let g = self.final_gather(b, &it, sampler, |wi, s| {
                        let (r, start) = leave(scene, &it, wi, medium);
                        self.gather_media(ctx, r, start, s, stats, buf, self.corner_guard > 0.0)
                    });
                    if want(Component::Indirect, via_specular) {
                        l += beta * g / self.gather_rays as f32;
                    }
                }
            }
            let Some(wi) = follow_delta(b, &it, sampler, &mut beta) else {
                break;
            };
            via_specular = true;
            (ray, medium) = leave(scene, &it, wi, medium);
        }
        l
    }
}

/// What a media loop's ray met at `hit`: a surface to shade (its shape,
/// interaction and BSDF), a null boundary it crossed (`ray` and `medium`
/// now continue beyond it), or one crossing too many (counted in
/// `stats.truncated`), which ends the path.
enum Step<'s> {
    Surface(&'s Shape, Interaction, &'s Bsdf),
    Crossed,
    Stop,
}

/// The step both loops ([`PhotonMapper::gather_media`],
/// [`PhotonMapper::li_media`]) take at a hit: shade it, or pass straight
/// through a null-BSDF boundary into the medium beyond.
fn surface_or_cross<'s>(
    scene: &'s Scene,
    hit: &Hit,
    ray: &mut Ray,
    medium: &mut Option<usize>,
    crossings: &mut Crossings,
    stats: &mut Stats,
) -> Step<'s> {
    let si = hit.geom_id as usize;
    let shape = &scene.shapes[si];
    let it = surface_interaction(shape, si, ray, hit);
    let b = &scene.bsdfs[shape.bsdf];
    if !matches!(b, Bsdf::Null(_)) {
        return Step::Surface(shape, it, b);
    }
    match crossings.step_null(&scene.media, si, &it.point, ray.d, *medium) {
        Some((next, m)) => {
            (*ray, *medium) = (next, m);
            Step::Crossed
        }
        None => {
            stats.truncated += 1;
            Step::Stop
        }
    }
}

/// The ray leaving surface `it` along `wi` (normalised here) and the
/// medium it travels in ([`start_medium`]).
fn leave(scene: &Scene, it: &Interaction, wi: Vec3, medium: Option<usize>) -> (Ray, Option<usize>) {
    let wi = wi.normalize_or_zero();
    (it.point.spawn_ray(wi), start_medium(scene, it, wi, medium))
}

/// The medium a ray leaving surface `it` along `wi` travels in, the
/// incoming ray having been in `medium`: the other side's on transmission
/// through a shape that bounds media, else unchanged.
fn start_medium(scene: &Scene, it: &Interaction, wi: Vec3, medium: Option<usize>) -> Option<usize> {
    if it.shape < scene.shapes.len() && wi.dot(it.point.n) * it.wo.dot(it.point.n) < 0.0 {
        scene.media.after_crossing(it.shape, it.point.n, wi, medium)
    } else {
        medium
    }
}
