//! `path`: unidirectional path tracing, the unbiased reference.
//!
//! Parameters (Mitsuba 3's `path`):
//! - `max_depth` (integer, default -1 = unbounded): the longest path, in
//!   segments; 1 shows only emitters seen directly, 2 adds direct light.
//! - `rr_depth` (integer, default 5): the depth from which Russian roulette
//!   may end a path.
//! - `hide_emitters` (boolean, default false): emitters seen directly by the
//!   camera render black.
//!
//! At every vertex the estimator combines next-event estimation (a light
//! sample drawn from one 2D sample, emitter choice included, as Mitsuba 3's
//! `path` draws it, and a shadow ray) with BSDF sampling, weighting both by the power
//! heuristic (Veach 1997, §9.2, beta = 2), and follows delta lobes (mirrors,
//! glass) by BSDF sampling alone. Russian roulette (Arvo and Kirk 1990; the
//! seed, slides 83-93) survives with probability `q = min(max(beta) eta^2,
//! Q_MAX)` and divides the throughput by `q`, which keeps the estimate
//! unbiased. Mitsuba caps `q` at 0.95, which gives infinite variance once the
//! albedo exceeds 0.95 (the throughput then grows by albedo / 0.95 per
//! bounce); here the cap is `Q_MAX = 1 - 2^-12`, so a white furnace with
//! albedo 0.999 still converges. Paths longer than [`SAFETY_DEPTH`] (only
//! possible in a closed, lossless scene) are cut and counted.

use glam::Vec3;

use super::{check_params, Context, Integrator, Stats};
use crate::geometry::{Hit, Ray, SurfacePoint};
use crate::photon::trace::uses_tangents;
use crate::sampling::Sampler;
use crate::scene::bsdf;
use crate::scene::light::{area_emission_at, NoSample};
use crate::scene::shape::surface_interaction_lean;
use crate::scene::{Emitter, Properties};

/// Largest survival probability of Russian roulette.
pub const Q_MAX: f32 = 1.0 - 1.0 / 4096.0;

/// Hard limit on path length where `max_depth` is unbounded.
pub const SAFETY_DEPTH: u32 = 1 << 16;

/// Power heuristic with beta = 2 (Veach 1997, eq. 9.13), for one sample from
/// each of two strategies with densities `a` (the one used) and `b`.
#[inline]
pub fn power_heuristic(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if !(a2.is_finite()) {
        return 1.0;
    }
    if a2 + b2 > 0.0 {
        a2 / (a2 + b2)
    } else {
        0.0
    }
}

/// Unidirectional path tracer with MIS.
#[derive(Clone, Debug)]
pub struct Path {
    /// Longest path in segments; `u32::MAX` for unbounded.
    pub max_depth: u32,
    /// `rr_depth`: the depth from which Russian roulette may end a path.
    pub rr_depth: u32,
    /// `hide_emitters`: emitters seen directly by the camera render black.
    pub hide_emitters: bool,
}

impl Path {
    /// Build from Mitsuba's `path` parameters (`max_depth`, `rr_depth`, `hide_emitters`).
    pub fn from_props(p: &Properties) -> Result<Path, String> {
        check_params("path", p, &["max_depth", "rr_depth", "hide_emitters"])?;
        let md = p.integer("max_depth", -1)?;
        let rr = p.integer("rr_depth", 5)?;
        if md < -1 || md == 0 {
            return Err(format!(
                "integrator 'path': max_depth must be -1 (unbounded) or at least 1, got {md}"
            ));
        }
        if rr < 1 {
            return Err(format!(
                "integrator 'path': rr_depth must be at least 1, got {rr}"
            ));
        }
        Ok(Path {
            max_depth: if md < 0 { u32::MAX } else { md as u32 },
            rr_depth: rr.min(u32::MAX as i64) as u32,
            hide_emitters: p.boolean("hide_emitters", false)?,
        })
    }
}

/// The state carried from one vertex to the next for MIS of emission found
/// by BSDF sampling.
#[derive(Clone, Copy)]
pub(crate) struct Prev {
    /// The vertex the ray left.
    pub point: SurfacePoint,
    /// BSDF density of the direction taken (solid angle).
    pub pdf: f32,
    /// The direction came from a delta lobe (no light sampling competed).
    pub delta: bool,
}

/// MIS weight of emission found by a ray (at a hit on an area emitter, or
/// from the environment when it escapes) against light sampling, which could
/// have produced the same direction with density `light_pdf(prev)`. Camera
/// rays and delta bounces had no competing strategy: weight 1.
pub(crate) fn emission_weight(prev: Option<&Prev>, light_pdf: impl FnOnce(&Prev) -> f32) -> f32 {
    match prev {
        None => 1.0,
        Some(p) if p.delta => 1.0,
        Some(p) => power_heuristic(p.pdf, light_pdf(p)),
    }
}

/// What the path loop carries from one vertex to the next (the scalar
/// loop's locals; a wavefront lane's state besides its sampler).
#[derive(Clone, Copy, Debug)]
pub struct PathVertex {
    /// The ray to trace next.
    pub ray: Ray,
    /// Path throughput: the product of the BSDF sample weights over the roulette survival
    /// probabilities.
    pub beta: Vec3,
    /// Radiance gathered so far.
    pub l: Vec3,
    /// Position of the vertex the ray left (MIS of emission found by it).
    pub prev_p: Vec3,
    /// BSDF density of the ray's direction; infinite for camera rays and
    /// after delta bounces (the power heuristic then gives weight 1, as for
    /// no competing strategy).
    pub prev_pdf: f32,
    /// Product of `eta^2` over the refractions so far (Russian roulette).
    pub eta_scale: f32,
    /// Segments so far.
    pub depth: u32,
}

impl PathVertex {
    /// A path starting along `ray` after `depth` segments.
    pub fn new(ray: Ray, depth: u32) -> PathVertex {
        PathVertex {
            ray,
            beta: Vec3::ONE,
            l: Vec3::ZERO,
            prev_p: Vec3::ZERO,
            prev_pdf: f32::INFINITY,
            eta_scale: 1.0,
            depth,
        }
    }

    /// [`emission_weight`] for emission found by `ray`: 1 after a camera
    /// ray or a delta bounce, else the power heuristic against light
    /// sampling's density `light_pdf()`.
    #[inline(always)]
    fn emission_weight(&self, light_pdf: impl FnOnce() -> f32) -> f32 {
        if self.prev_pdf.is_finite() {
            power_heuristic(self.prev_pdf, light_pdf())
        } else {
            1.0
        }
    }
}

/// What [`Path::vertex`] leaves besides the updated [`PathVertex`].
#[derive(Clone, Copy, Debug)]
pub struct VertexStep {
    /// A shadow ray to trace, and what to add to `l` if it is unblocked.
    pub shadow: Option<(Ray, Vec3)>,
    /// The path goes on along `ray`.
    pub alive: bool,
}

impl Integrator for Path {
    fn name(&self) -> &'static str {
        "path"
    }

    fn li(&self, ctx: &Context, ray: &Ray, sampler: &mut Sampler, stats: &mut Stats) -> Vec3 {
        self.trace(ctx, ray, sampler, stats, 0, false).0
    }
}

impl Path {
    /// Radiance arriving along a record ray of the irradiance cache, which
    /// leaves a surface after `start_depth` segments: emission found by the
    /// ray itself (an emitter hit, or the environment on a miss) is left out,
    /// because the record's point gets its direct light apart; from the
    /// first hit on this is the same MIS path tracer. Returns the radiance
    /// and the distance to the first hit (infinite on a miss).
    pub(crate) fn radiance_excluding_emission(
        &self,
        ctx: &Context,
        ray: &Ray,
        sampler: &mut Sampler,
        stats: &mut Stats,
        start_depth: u32,
    ) -> (Vec3, f32) {
        self.trace(ctx, ray, sampler, stats, start_depth, true)
    }

    fn trace(
        &self,
        ctx: &Context,
        ray: &Ray,
        sampler: &mut Sampler,
        stats: &mut Stats,
        start_depth: u32,
        skip_first_emission: bool,
    ) -> (Vec3, f32) {
        let scene = ctx.scene;
        let mut v = PathVertex::new(*ray, start_depth);
        let mut first_t = f32::INFINITY;
        let mut first = true;
        loop {
            stats.rays += 1;
            let skip = first && skip_first_emission;
            let Some(hit) = ctx.accel.intersect(&v.ray) else {
                if ctx.lights.has_environment() && !(v.depth == 0 && self.hide_emitters) && !skip {
                    let le = ctx.lights.env_radiance(scene, v.ray.d.normalize());
                    let w = v.emission_weight(|| ctx.lights.pdf_env(scene, v.ray.d.normalize()));
                    v.l += v.beta * le * w;
                }
                break;
            };
            if first {
                first_t = hit.t * v.ray.d.length();
                first = false;
            }
            let step = self.vertex(ctx, &mut v, &hit, sampler, stats, skip);
            if let Some((shadow, contrib)) = step.shadow {
                if !ctx.accel.occluded(&shadow) {
                    v.l += contrib;
                }
            }
            if !step.alive {
                break;
            }
        }
        (v.l, first_t)
    }

    /// One vertex of the path, the body of the scalar loop and of the
    /// wavefront's scalar lanes: at `hit` (on `v.ray`), add the emission
    /// found by the ray with its MIS weight (left out if `skip_emission`),
    /// draw the light sample and give back its shadow ray with the
    /// contribution to add if that ray is unblocked (the caller traces it),
    /// sample the BSDF, update the throughput, `eta^2` and the ray, and play
    /// Russian roulette. The sampler's dimensions per vertex: 2 for the
    /// light (drawn and dropped where the BSDF has no smooth lobe), 1 for
    /// the lobe, 2 for the direction, 1 for the roulette.
    #[inline(always)]
    pub fn vertex(
        &self,
        ctx: &Context,
        v: &mut PathVertex,
        hit: &Hit,
        sampler: &mut Sampler,
        stats: &mut Stats,
        skip_emission: bool,
    ) -> VertexStep {
        let scene = ctx.scene;
        let mut step = VertexStep {
            shadow: None,
            alive: false,
        };
        let si = hit.geom_id as usize;
        let shape = &scene.shapes[si];
        let b = &scene.bsdfs[shape.bsdf];
        // The uv tangents only where the BSDF reads them.
        let it = surface_interaction_lean(shape, si, &v.ray, hit, uses_tangents(b));
        if let Some(e) = shape.emitter {
            if let em @ Emitter::Area { .. } = &scene.emitters[e] {
                if !(skip_emission || v.depth == 0 && self.hide_emitters) {
                    let le = area_emission_at(em, &it);
                    if le != Vec3::ZERO {
                        // `Lights::pdf_area` reads only the position of `from`.
                        let from = SurfacePoint {
                            p: v.prev_p,
                            p_error: Vec3::ZERO,
                            n: Vec3::ZERO,
                        };
                        let w =
                            v.emission_weight(|| ctx.lights.pdf_area(scene, e, &from, &it.point));
                        v.l += v.beta * le * w;
                    }
                }
            }
        }
        if v.depth + 1 >= self.max_depth {
            return step;
        }
        if v.depth >= SAFETY_DEPTH {
            stats.truncated += 1;
            return step;
        }
        // Next-event estimation.
        if bsdf::has_smooth(b) {
            // One 2D sample chooses the emitter and places the point on
            // it (Mitsuba 3's `path`; see `Lights::sample_reuse`).
            let u = sampler.next_2d();
            match ctx.lights.sample_reuse(scene, &it, u) {
                Ok(ls) => {
                    let (f, bsdf_pdf) = bsdf::eval_pdf(b, &it, ls.wi);
                    if f != Vec3::ZERO {
                        stats.shadow_rays += 1;
                        let w = if ls.delta {
                            1.0
                        } else {
                            power_heuristic(ls.pdf, bsdf_pdf)
                        };
                        step.shadow = Some((ls.shadow, v.beta * f * ls.weight * w));
                    }
                }
                Err(NoSample::Guarded) => stats.guarded += 1,
                Err(NoSample::Dark) => {}
            }
        } else {
            // Keep the dimension count per vertex fixed, so samplers that
            // stratify by dimension see the same layout at every vertex.
            sampler.next_2d();
        }
        // BSDF sampling.
        let u_lobe = sampler.next_1d();
        let u = sampler.next_2d();
        let Some(bs) = bsdf::sample(b, &it, u_lobe, u) else {
            return step;
        };
        if !(bs.pdf > 0.0) || !bs.weight.is_finite() {
            stats.guarded += 1;
            return step;
        }
        v.beta *= bs.weight;
        if bs.eta != 1.0 {
            v.eta_scale *= bs.eta * bs.eta;
        }
        v.prev_p = it.point.p;
        v.prev_pdf = if bs.delta { f32::INFINITY } else { bs.pdf };
        v.ray = it.point.spawn_ray(bs.wi);
        v.depth += 1;
        // Russian roulette.
        let u_rr = sampler.next_1d();
        let m = v.beta.max_element();
        if m <= 0.0 {
            return step;
        }
        if v.depth >= self.rr_depth {
            let q = (m * v.eta_scale).min(Q_MAX);
            if u_rr >= q {
                return step;
            }
            v.beta /= q;
        }
        step.alive = true;
        step
    }
}
