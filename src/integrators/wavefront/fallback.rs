//! One bounce of one path with the scalar code: the wavefront's shading for
//! a hit outside the SIMD kernel's subset (a sphere, a disk, any BSDF other
//! than an untextured `diffuse`: smooth `dielectric` and `conductor`, rough
//! lobes, textures, normal maps...).
//!
//! It is one iteration of `Path::trace`'s loop (src/integrators/path.rs),
//! statement for statement: the surface interaction
//! (`shape::surface_interaction_lean`), the emission found by the ray with
//! its MIS weight (power heuristic, Veach 1997 §9.2; weight 1 after a camera
//! ray or a delta bounce), next-event estimation where the BSDF has a
//! smooth lobe (else the light's 2D sample is drawn and dropped, as there),
//! BSDF sampling, the throughput and `eta^2` update, and Russian roulette,
//! drawing the same sampler dimensions in the same order. The one
//! difference is that the shadow ray is returned in [`Shaded`] for the
//! wavefront's occlusion batch instead of traced at once; its contribution
//! `beta f w_light w_MIS` is computed here, with the same expression, and
//! added by the caller if the ray is unblocked, so the radiance is summed in
//! the scalar loop's order.

use glam::Vec3;

use super::kernel::{Params, PathState, Shaded};
use crate::geometry::{Hit, SurfacePoint};
use crate::integrators::path::{emission_weight, power_heuristic, Prev, Q_MAX, SAFETY_DEPTH};
use crate::integrators::{Context, Stats};
use crate::photon::trace::uses_tangents;
use crate::scene::bsdf;
use crate::scene::light::{area_emission, NoSample};
use crate::scene::shape::surface_interaction_lean;
use crate::scene::Emitter;

/// Shade `st` at `hit` with the scalar code and return what the SIMD kernel
/// would (see the module documentation); `st` is updated in place.
pub fn shade(
    ctx: &Context,
    params: &Params,
    st: &mut PathState,
    hit: &Hit,
    stats: &mut Stats,
) -> Shaded {
    let scene = ctx.scene;
    let mut out = Shaded {
        alive: false,
        shadow: None,
        contrib: Vec3::ZERO,
    };
    // The vertex the ray left, as `Path::trace` keeps it: `None` after a
    // camera ray or a delta bounce (an infinite `prev_pdf`), whose emission
    // weight is 1. `Lights::pdf_area` reads only the position of `from`.
    let prev = st.prev_pdf.is_finite().then_some(Prev {
        point: SurfacePoint {
            p: st.prev_p,
            p_error: Vec3::ZERO,
            n: Vec3::ZERO,
        },
        pdf: st.prev_pdf,
        delta: false,
    });
    let si = hit.geom_id as usize;
    let shape = &scene.shapes[si];
    let b = &scene.bsdfs[shape.bsdf];
    let it = surface_interaction_lean(shape, si, &st.ray, hit, uses_tangents(b));
    if let Some(e) = shape.emitter {
        if let Emitter::Area { radiance, .. } = &scene.emitters[e] {
            if !(st.depth == 0 && params.hide_emitters) {
                let le = area_emission(*radiance, &it.point, it.wo);
                if le != Vec3::ZERO {
                    let w = emission_weight(prev.as_ref(), |p| {
                        ctx.lights.pdf_area(scene, e, &p.point, &it.point)
                    });
                    st.l += st.beta * le * w;
                }
            }
        }
    }
    if st.depth + 1 >= params.max_depth {
        return out;
    }
    if st.depth >= SAFETY_DEPTH {
        stats.truncated += 1;
        return out;
    }
    let sampler = &mut st.sampler;
    // Next-event estimation.
    if bsdf::has_smooth(b) {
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
                    out.shadow = Some(ls.shadow);
                    out.contrib = st.beta * f * ls.weight * w;
                }
            }
            Err(NoSample::Guarded) => stats.guarded += 1,
            Err(NoSample::Dark) => {}
        }
    } else {
        sampler.next_2d();
    }
    // BSDF sampling.
    let u_lobe = sampler.next_1d();
    let u = sampler.next_2d();
    let Some(bs) = bsdf::sample(b, &it, u_lobe, u) else {
        return out;
    };
    if !(bs.pdf > 0.0) || !bs.weight.is_finite() {
        stats.guarded += 1;
        return out;
    }
    st.beta *= bs.weight;
    if bs.eta != 1.0 {
        st.eta_scale *= bs.eta * bs.eta;
    }
    st.prev_p = it.point.p;
    st.prev_pdf = if bs.delta { f32::INFINITY } else { bs.pdf };
    st.ray = it.point.spawn_ray(bs.wi);
    st.depth += 1;
    // Russian roulette.
    let u_rr = st.sampler.next_1d();
    let m = st.beta.max_element();
    if m <= 0.0 {
        return out;
    }
    if st.depth >= params.rr_depth {
        let q = (m * st.eta_scale).min(Q_MAX);
        if u_rr >= q {
            return out;
        }
        st.beta /= q;
    }
    out.alive = true;
    out
}
