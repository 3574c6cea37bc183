//! The volumetric path tracer behind `volpath` and `volpathmis` on scenes
//! with participating media (see the parent module for the method).
//!
//! Per camera ray: a colour channel is chosen uniformly (one number); then,
//! at every segment, the ray's current medium (the sensor's at first,
//! changed where a transmitted ray crosses a shape that bounds media,
//! [`crate::media::SceneMedia::after_crossing`]) samples a free flight up
//! to the closest surface. A real collision is a medium vertex: light
//! sampling (phase function x transmittance of the shadow ray, MIS against
//! phase sampling), then phase sampling. Otherwise the surface is a
//! `null` boundary (crossed: the medium changes, the depth does not) or an
//! ordinary surface (emission with MIS, light sampling with the shadow
//! ray's transmittance, BSDF sampling). Throughput is kept as `beta = f /
//! p_ch` and `r = p_c / p_ch` per channel, a contribution being `beta L /
//! mean(r)` (pbrt-v4's `r_u`): `r` takes every medium's decisions for
//! `volpathmis`, and for `volpath` only those in a homogeneous medium with
//! a zero channel ([`crate::media::has_lone_zero`]), so it stays one, and
//! the contribution `beta L`, wherever `volpath` crosses no such medium
//! (the estimator and the random numbers as before). An emitting
//! medium (`Le`, a caustica extension) adds each segment's emission
//! estimate ([`crate::media::FreeFlight::emission`]: exact in a homogeneous
//! medium, collected at every real and null collision of delta tracking in
//! a heterogeneous one) times the throughput before the segment; it is
//! found only by this unidirectional strategy (media are not light sources
//! for next-event estimation), so it takes no MIS weight but the channels'.

use glam::{Vec2, Vec3};

use super::super::path::{emission_weight, power_heuristic, Path, Prev, Q_MAX, SAFETY_DEPTH};
use super::super::{Context, Stats};
use crate::accel::passthrough::MAX_CROSSINGS;
use crate::geometry::{Frame, Ray, SurfacePoint};
use crate::media::Crossings;
use crate::sampling::Sampler;
use crate::scene::bsdf;
use crate::scene::light::{area_emission_at, NoSample};
use crate::scene::shape::{surface_interaction, Interaction};
use crate::scene::{Bsdf, Emitter};

/// An [`Interaction`] at a point inside a medium, for light sampling (which
/// reads only the position; the normal only orients the tiny offset of the
/// shadow ray's origin, which has no surface to clear). Shared with
/// `photonmapper`'s ray march.
pub(crate) fn medium_point(p: Vec3, wo: Vec3) -> Interaction {
    Interaction {
        point: SurfacePoint {
            p,
            p_error: Vec3::ZERO,
            n: wo,
        },
        shading: Frame::from_normal(wo),
        uv: Vec2::ZERO,
        dp_du: Vec3::ZERO,
        dp_dv: Vec3::ZERO,
        wo,
        shape: usize::MAX,
        prim: 0,
        bary: Vec2::ZERO,
    }
}

/// `beta / mean(r)`: the balance heuristic over the channels of the
/// decisions `r` records (all of them for `volpathmis`; for `volpath` those
/// in media with a zero channel, so `r` is one and this is `beta` wherever
/// no such medium was crossed).
#[inline]
fn weighted(beta: Vec3, r: Vec3) -> Vec3 {
    if r == Vec3::ONE {
        return beta;
    }
    let m = (r.x + r.y + r.z) / 3.0;
    if m > 0.0 {
        beta / m
    } else {
        Vec3::ZERO
    }
}

/// Transmittance along shadow ray `shadow` (as [`crate::scene::light::Lights::sample`]
/// makes it) starting in `medium`, through the `null` boundaries on its way
/// (each changes the medium); zero if an ordinary surface blocks it.
pub(crate) fn shadow_transmittance(
    ctx: &Context,
    shadow: &Ray,
    medium: Option<usize>,
    sampler: &mut Sampler,
    stats: &mut Stats,
) -> Vec3 {
    let scene = ctx.scene;
    let len = shadow.d.length();
    if !(len > 0.0 && len.is_finite()) {
        return Vec3::ZERO;
    }
    let dir = shadow.d / len;
    let total = shadow.tmax * len;
    let end = shadow.o + shadow.d * shadow.tmax;
    let mut o = shadow.o;
    let mut remaining = total;
    let mut med = medium;
    let mut tr = Vec3::ONE;
    for _ in 0..=MAX_CROSSINGS {
        let ray = Ray {
            o,
            d: dir,
            tmin: 0.0,
            tmax: remaining,
        };
        let hit = ctx.accel.intersect(&ray);
        let seg = hit.map_or(remaining, |h| h.t);
        if let Some(m) = med {
            let mut rng = || sampler.next_1d();
            tr *= scene.media.media[m].transmittance(o, dir, seg, &mut rng);
            if tr == Vec3::ZERO {
                return tr;
            }
        }
        let Some(h) = hit else {
            return tr;
        };
        let si = h.geom_id as usize;
        let shape = &scene.shapes[si];
        let b = &scene.bsdfs[shape.bsdf];
        let it = surface_interaction(shape, si, &ray, &h);
        if !matches!(b, Bsdf::Null(_)) {
            // A thin dielectric lets (1 - R') T_s through, as Mitsuba's
            // volpath has it (its transmission is a null interaction).
            match bsdf::null_transmission(b, &it) {
                Some(t) if t != Vec3::ZERO => tr *= t,
                _ => return Vec3::ZERO,
            }
        }
        stats.shadow_rays += 1;
        med = scene.media.after_crossing(si, it.point.n, dir, med);
        o = it.point.spawn_ray(dir).o;
        remaining = if total.is_finite() {
            (end - o).dot(dir)
        } else {
            f32::INFINITY
        };
        if !(remaining > 0.0) {
            return tr;
        }
    }
    Vec3::ZERO
}

/// One sample of the radiance along camera ray `ray`.
pub(crate) fn li(
    params: &Path,
    mis: bool,
    ctx: &Context,
    ray: &Ray,
    sampler: &mut Sampler,
    stats: &mut Stats,
) -> Vec3 {
    let scene = ctx.scene;
    let media = &scene.media;
    let channel = ((sampler.next_1d() * 3.0) as usize).min(2);
    let mut medium = media.camera;
    let mut l = Vec3::ZERO;
    let mut beta = Vec3::ONE;
    let mut r = Vec3::ONE;
    let mut eta_scale = 1.0f32;
    let len = ray.d.length();
    if !(len > 0.0 && len.is_finite()) {
        return Vec3::ZERO;
    }
    let mut ray = Ray {
        o: ray.o,
        d: ray.d / len,
        tmin: ray.tmin * len,
        tmax: ray.tmax * len,
    };
    let mut prev: Option<Prev> = None;
    let mut depth = 0u32;
    let mut crossings = Crossings::new(MAX_CROSSINGS);
    loop {
        stats.rays += 1;
        let hit = ctx.accel.intersect(&ray);
        if let Some(m) = medium {
            let med = &media.media[m];
            let t_end = hit.map_or(f32::INFINITY, |h| h.t);
            let mut rng = || sampler.next_1d();
            // The path's channel draws the distance. `volpathmis` weights
            // every medium's decisions by the balance heuristic over the
            // channels (`r`); `volpath` by that channel's density alone
            // (Mitsuba 3's volpath) except in a homogeneous medium whose
            // extinction is 0 in a channel and not in another, where that
            // density vanishes for the other channels' collisions: its
            // decisions join `r` (see the parent module).
            let balanced = mis || med.has_lone_zero_extinction();
            let mis_ratio = if balanced { Some(r) } else { None };
            let ff =
                med.sample_free_flight_emissive(ray.o, ray.d, t_end, channel, mis_ratio, &mut rng);
            if ff.truncated {
                stats.truncated += 1;
            }
            if ff.emission != Vec3::ZERO {
                // The segment's emission with the throughput before it (no
                // light sampling competes: media are not in the light list).
                let e = weighted(beta, r) * ff.emission;
                if e.is_finite() {
                    l += e;
                } else {
                    stats.guarded += 1;
                }
            }
            beta *= ff.weight;
            if balanced {
                r *= ff.ratio;
            }
            if !beta.is_finite() {
                stats.guarded += 1;
                break;
            }
            if beta == Vec3::ZERO {
                break;
            }
            if let Some(t) = ff.t {
                // A scattering vertex inside the medium.
                if depth + 1 >= params.max_depth {
                    break;
                }
                if depth >= SAFETY_DEPTH {
                    stats.truncated += 1;
                    break;
                }
                let p = ray.o + ray.d * t;
                let wo = -ray.d;
                let u_choice = sampler.next_1d();
                let u = sampler.next_2d();
                let u_extra = sampler.next_1d();
                if med.sample_emitters {
                    let it = medium_point(p, wo);
                    match ctx.lights.sample(scene, &it, u_choice, u, u_extra) {
                        Ok(ls) => {
                            let ph = med.phase.eval(wo, ls.wi);
                            if ph > 0.0 {
                                stats.shadow_rays += 1;
                                let tr =
                                    shadow_transmittance(ctx, &ls.shadow, medium, sampler, stats);
                                if tr != Vec3::ZERO {
                                    let w = if ls.delta {
                                        1.0
                                    } else {
                                        power_heuristic(ls.pdf, med.phase.pdf(wo, ls.wi))
                                    };
                                    l += weighted(beta, r) * tr * ls.weight * (ph * w);
                                }
                            }
                        }
                        Err(NoSample::Guarded) => stats.guarded += 1,
                        Err(NoSample::Dark) => {}
                    }
                }
                let ps = med.phase.sample(wo, sampler.next_2d());
                if !(ps.pdf > 0.0) {
                    stats.guarded += 1;
                    break;
                }
                beta *= ps.weight;
                prev = Some(Prev {
                    point: SurfacePoint {
                        p,
                        p_error: Vec3::ZERO,
                        n: ps.wi,
                    },
                    pdf: ps.pdf,
                    // Without light sampling here, emission found by the
                    // phase-sampled ray has no competing strategy.
                    delta: !med.sample_emitters,
                });
                ray = Ray::new(p, ps.wi);
                depth += 1;
                if !roulette(params, &mut beta, r, eta_scale, depth, sampler) {
                    break;
                }
                continue;
            }
        }
        let Some(hit) = hit else {
            if ctx.lights.has_environment() && !(depth == 0 && params.hide_emitters) {
                let le = ctx.lights.env_radiance(scene, ray.d);
                let w = emission_weight(prev.as_ref(), |_| ctx.lights.pdf_env(scene, ray.d));
                l += weighted(beta, r) * le * w;
            }
            break;
        };
        let si = hit.geom_id as usize;
        let shape = &scene.shapes[si];
        let it = surface_interaction(shape, si, &ray, &hit);
        let b = &scene.bsdfs[shape.bsdf];
        if matches!(b, Bsdf::Null(_)) {
            // A medium boundary without a surface: step through it.
            let Some((next, m)) = crossings.step_null(media, si, &it.point, ray.d, medium) else {
                stats.truncated += 1;
                break;
            };
            (ray, medium) = (next, m);
            continue;
        }
        if let Some(e) = shape.emitter {
            if let em @ Emitter::Area { .. } = &scene.emitters[e] {
                if !(depth == 0 && params.hide_emitters) {
                    let le = area_emission_at(em, &it);
                    if le != Vec3::ZERO {
                        let w = emission_weight(prev.as_ref(), |p| {
                            ctx.lights.pdf_area(scene, e, &p.point, &it.point)
                        });
                        l += weighted(beta, r) * le * w;
                    }
                }
            }
        }
        // The depth checks wait for the BSDF's sample: a null sample
        // (thindielectric's transmission, which Mitsuba 3 flags `Null`) is
        // a crossing, not a bounce, and goes on at any depth. No light is
        // sampled from a vertex that cannot bounce.
        let last = depth + 1 >= params.max_depth;
        let too_deep = !last && depth >= SAFETY_DEPTH;
        let u_choice = sampler.next_1d();
        let u = sampler.next_2d();
        let u_extra = sampler.next_1d();
        if !last && !too_deep && bsdf::has_smooth(b) {
            match ctx.lights.sample(scene, &it, u_choice, u, u_extra) {
                Ok(ls) => {
                    let f = bsdf::eval(b, &it, ls.wi);
                    if f != Vec3::ZERO {
                        stats.shadow_rays += 1;
                        let start = media.after_crossing(si, it.point.n, ls.wi, medium);
                        let start = if ls.wi.dot(it.point.n) * it.wo.dot(it.point.n) < 0.0 {
                            start
                        } else {
                            medium
                        };
                        let tr = shadow_transmittance(ctx, &ls.shadow, start, sampler, stats);
                        if tr != Vec3::ZERO {
                            let w = if ls.delta {
                                1.0
                            } else {
                                power_heuristic(ls.pdf, bsdf::pdf(b, &it, ls.wi))
                            };
                            l += weighted(beta, r) * f * ls.weight * tr * w;
                        }
                    }
                }
                Err(NoSample::Guarded) => stats.guarded += 1,
                Err(NoSample::Dark) => {}
            }
        }
        let u_lobe = sampler.next_1d();
        let u = sampler.next_2d();
        let sample = bsdf::sample(b, &it, u_lobe, u);
        if let Some(bs) = sample.filter(|bs| bs.null) {
            // Stepped through like a medium boundary, without counting a
            // bounce or moving the MIS reference vertex; its shadow rays
            // pass through too (see `shadow_transmittance`).
            if !crossings.cross() {
                stats.truncated += 1;
                break;
            }
            beta *= bs.weight;
            if !beta.is_finite() {
                stats.guarded += 1;
                break;
            }
            medium = media.after_crossing(si, it.point.n, bs.wi, medium);
            ray = it.point.spawn_ray(bs.wi.normalize());
            if !roulette(params, &mut beta, r, eta_scale, depth, sampler) {
                break;
            }
            continue;
        }
        if last {
            break;
        }
        if too_deep {
            stats.truncated += 1;
            break;
        }
        let Some(bs) = sample else {
            break;
        };
        if !(bs.pdf > 0.0) || !bs.weight.is_finite() {
            stats.guarded += 1;
            break;
        }
        beta *= bs.weight;
        if bs.eta != 1.0 {
            eta_scale *= bs.eta * bs.eta;
        }
        prev = Some(Prev {
            point: it.point,
            pdf: bs.pdf,
            delta: bs.delta,
        });
        // A transmitted ray enters the medium on the other side.
        if bs.wi.dot(it.point.n) * it.wo.dot(it.point.n) < 0.0 {
            medium = media.after_crossing(si, it.point.n, bs.wi, medium);
        }
        ray = it.point.spawn_ray(bs.wi.normalize());
        depth += 1;
        if !roulette(params, &mut beta, r, eta_scale, depth, sampler) {
            break;
        }
    }
    l
}

/// Russian roulette as `path` plays it (one number per vertex, survival
/// `min(max(beta) eta^2, Q_MAX)` from `rr_depth` on); false ends the path.
#[inline]
fn roulette(
    params: &Path,
    beta: &mut Vec3,
    r: Vec3,
    eta_scale: f32,
    depth: u32,
    sampler: &mut Sampler,
) -> bool {
    let u_rr = sampler.next_1d();
    let m = weighted(*beta, r).max_element();
    if !(m > 0.0) {
        return false;
    }
    if depth >= params.rr_depth {
        let q = (m * eta_scale).min(Q_MAX);
        if u_rr >= q {
            return false;
        }
        *beta /= q;
    }
    true
}
