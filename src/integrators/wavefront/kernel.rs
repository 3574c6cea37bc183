//! One bounce of many paths at once: the SIMD twin of one iteration of
//! `Path::trace`'s loop, for hits inside the wavefront's subset (diffuse
//! triangle meshes, area emitters).
//!
//! For eight paths at a time the kernel gathers what each lane's hit and
//! light sample read from the [`Prepared`] tables, draws each lane's random
//! numbers from its own [`Sampler`] (same dimensions, same order as the
//! scalar loop: light choice, light point, triangle choice, lobe, BSDF
//! direction, Russian roulette), and then computes, lane-wise: the surface
//! interaction, the emission found by the ray with its MIS weight, the light
//! sample with its shadow ray and candidate contribution (Veach 1997 §9.2,
//! power heuristic), the cosine-weighted BSDF sample, the throughput update,
//! the spawned ray and Russian roulette.

use glam::Vec3;

use super::prepared::Prepared;
use super::simd::{self, bits, F, V3, W};
use crate::geometry::{gamma, Hit, Ray, SHADOW_EPSILON};
use crate::integrators::path::{Q_MAX, SAFETY_DEPTH};
use crate::integrators::Stats;
use crate::sampling::Sampler;
use std::f32::consts::FRAC_1_PI;

/// One path in flight.
#[derive(Clone, Debug)]
pub struct PathState {
    /// The ray to trace next.
    pub ray: Ray,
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
    pub depth: u32,
    /// Where its radiance goes in the caller's output.
    pub out: u32,
    pub sampler: Sampler,
}

/// What [`shade`] leaves per lane besides the updated [`PathState`].
#[derive(Clone, Copy, Debug)]
pub struct Shaded {
    /// Still going: `state.ray` is its next ray.
    pub alive: bool,
    /// A shadow ray to test; `contrib` is added to `l` if it is unblocked.
    pub shadow: Option<Ray>,
    pub contrib: Vec3,
}

/// The integrator's parameters the kernel needs.
#[derive(Clone, Copy, Debug)]
pub struct Params {
    pub max_depth: u32,
    pub rr_depth: u32,
    pub hide_emitters: bool,
}

/// Shade `states[i]` at `hits[i]` (every state's ray hit something inside
/// the subset) and write `out[i]`; counts shadow rays, guarded light samples
/// and truncated paths into `stats`.
pub fn shade(
    prep: &Prepared,
    params: &Params,
    states: &mut [PathState],
    hits: &[Hit],
    out: &mut [Shaded],
    stats: &mut Stats,
) {
    assert!(states.len() == hits.len() && hits.len() == out.len());
    let n = states.len();
    let mut i = 0;
    while i < n {
        let m = (n - i).min(W);
        shade8(
            prep,
            params,
            &mut states[i..i + m],
            &hits[i..i + m],
            &mut out[i..i + m],
            stats,
        );
        i += m;
    }
}

/// Per-lane scalar inputs of one group of up to eight lanes.
struct Gathered {
    /// Random numbers: light choice, light point (2), triangle choice, BSDF
    /// direction (2), Russian roulette.
    u: [[f32; W]; 7],
    p_choice: [f32; W],
    /// The light triangle's vertices, normal, error bound; the emitter's
    /// radiance and area density.
    lp: [[Vec3; 3]; W],
    ln: [Vec3; W],
    lerr: [Vec3; W],
    lrad: [Vec3; W],
    lpdf_area: [f32; W],
    /// Whether a light could be chosen at all.
    has_light: [bool; W],
}

#[inline(always)]
fn shade8(
    prep: &Prepared,
    params: &Params,
    states: &mut [PathState],
    hits: &[Hit],
    out: &mut [Shaded],
    stats: &mut Stats,
) {
    let m = states.len();
    let live = (1u32 << m) - 1;
    // Lanes past `m` repeat the last lane; their results are dropped.
    let li = |i: usize| i.min(m - 1);
    let tri = |i: usize| {
        let h = &hits[li(i)];
        &prep.tris[(prep.tri_base[h.geom_id as usize] + h.prim_id) as usize]
    };
    let mut g = Gathered {
        u: [[0.0; W]; 7],
        p_choice: [0.0; W],
        lp: [[Vec3::ZERO; 3]; W],
        ln: [Vec3::ZERO; W],
        lerr: [Vec3::ZERO; W],
        lrad: [Vec3::ZERO; W],
        lpdf_area: [0.0; W],
        has_light: [false; W],
    };
    for (k, st) in states.iter_mut().enumerate() {
        // The scalar loop's dimension layout per vertex: 2d for the light
        // (emitter, triangle and point, `Lights::sample_reuse`), 1d, 2d for
        // the BSDF, 1d for the roulette.
        let s = &mut st.sampler;
        let ul = s.next_2d();
        let _u_lobe = s.next_1d();
        let ub = s.next_2d();
        let u_rr = s.next_1d();
        for (j, v) in [0.0, ul.x, ul.y, 0.0, ub.x, ub.y, u_rr]
            .into_iter()
            .enumerate()
        {
            g.u[j][k] = v;
        }
        if let Some(c) = &prep.choice {
            // `u.x` chooses the emitter and `u.y` the triangle; each goes on
            // rescaled within its choice as a coordinate of the point.
            let (e, pc, ux) = c.sample(ul.x);
            let lm = &prep.lights[e];
            let (t, _, uy) = lm.triangles.sample(ul.y);
            g.u[1][k] = ux;
            g.u[2][k] = uy;
            let lt = &prep.light_tris[lm.first + t];
            g.p_choice[k] = pc as f32;
            g.lp[k] = lt.p;
            g.ln[k] = lt.n;
            g.lerr[k] = lt.err;
            g.lrad[k] = lm.radiance;
            g.lpdf_area[k] = lm.pdf_area;
            g.has_light[k] = true;
        }
    }
    for k in m..W {
        g.p_choice[k] = g.p_choice[m - 1];
        g.lp[k] = g.lp[m - 1];
        g.ln[k] = g.ln[m - 1];
        g.lerr[k] = g.lerr[m - 1];
        g.lrad[k] = g.lrad[m - 1];
        g.lpdf_area[k] = g.lpdf_area[m - 1];
        g.has_light[k] = g.has_light[m - 1];
        for j in 0..7 {
            g.u[j][k] = g.u[j][m - 1];
        }
    }
    let lane_f = |f: &dyn Fn(usize) -> f32| {
        let mut a = [0.0f32; W];
        for (k, v) in a.iter_mut().enumerate() {
            *v = f(k);
        }
        F::from_array(a)
    };

    // Surface interaction (`shape::mesh_interaction`).
    let p0 = V3::gather(|i| tri(i).p[0]);
    let p1 = V3::gather(|i| tri(i).p[1]);
    let p2 = V3::gather(|i| tri(i).p[2]);
    let b1 = lane_f(&|i| hits[li(i)].u);
    let b2 = lane_f(&|i| hits[li(i)].v);
    let b0 = F::ONE - b1 - b2;
    let p = p0 * b0 + p1 * b1 + p2 * b2;
    let p_error = ((p0 * b0).abs() + (p1 * b1).abs() + (p2 * b2).abs()) * F::splat(gamma(7))
        + V3::gather(|i| tri(i).err);
    let ng = V3::gather(|i| tri(i).ng);
    let nsi = (V3::gather(|i| tri(i).n[0]) * b0
        + V3::gather(|i| tri(i).n[1]) * b1
        + V3::gather(|i| tri(i).n[2]) * b2)
        .normalize_or_zero();
    let ns_zero = nsi.x.simd_eq(F::ZERO) & nsi.y.simd_eq(F::ZERO) & nsi.z.simd_eq(F::ZERO);
    let ns = V3::select(ns_zero, ng, nsi);
    let d = V3::gather(|i| states[li(i)].ray.d);
    let wo = (-d).normalize_or_zero();
    let beta = V3::gather(|i| states[li(i)].beta);
    let depth: [u32; W] = std::array::from_fn(|i| states[li(i)].depth);
    let eta_scale = lane_f(&|i| states[li(i)].eta_scale);
    let go = wo.dot(ng);

    // Emission found by the ray (`area_emission`, `Lights::pdf_area`).
    let emit = V3::gather(|i| tri(i).emit);
    let emits = bits(go.simd_gt(F::ZERO))
        & !bits(emit.x.simd_eq(F::ZERO) & emit.y.simd_eq(F::ZERO) & emit.z.simd_eq(F::ZERO))
        & live;
    let mut l_add = V3::splat(Vec3::ZERO);
    if emits != 0 {
        let prev_p = V3::gather(|i| states[li(i)].prev_p);
        let prev_pdf = lane_f(&|i| states[li(i)].prev_pdf);
        let dv = p - prev_p;
        let dist2 = dv.length_squared();
        let cos_l = (dv.dot(ng) / dist2.sqrt()).abs();
        let ok = cos_l.simd_gt(F::ZERO) & dist2.simd_gt(F::ZERO);
        let lpa = lane_f(&|i| tri(i).light_pdf_area);
        let light_pdf = ok.select(lpa * dist2 / cos_l, F::ZERO);
        let w = simd::power_heuristic(prev_pdf, light_pdf);
        l_add = beta.mul_v(emit) * w;
    }
    let mut emits = emits;
    if params.hide_emitters {
        for (k, &dk) in depth.iter().enumerate() {
            if dk == 0 {
                emits &= !(1 << k);
            }
        }
    }

    // Which lanes go on past this vertex.
    let mut cont = live;
    for (k, &dk) in depth.iter().enumerate().take(m) {
        if dk.saturating_add(1) >= params.max_depth {
            cont &= !(1 << k);
        } else if dk >= SAFETY_DEPTH {
            cont &= !(1 << k);
            stats.truncated += 1;
        }
    }

    // Next-event estimation (`Lights::sample` on a mesh emitter, then
    // `bsdf::eval_pdf` of diffuse).
    let u = |j: usize| F::from_array(g.u[j]);
    let lsu = u(1).sqrt();
    let lb1 = F::ONE - lsu;
    let lb2 = u(2) * lsu;
    let lb0 = F::ONE - lb1 - lb2;
    let lq0 = V3::gather(|i| g.lp[i][0]);
    let lq1 = V3::gather(|i| g.lp[i][1]);
    let lq2 = V3::gather(|i| g.lp[i][2]);
    let lpos = lq0 * lb0 + lq1 * lb1 + lq2 * lb2;
    let lerr = ((lq0 * lb0).abs() + (lq1 * lb1).abs() + (lq2 * lb2).abs()) * F::splat(gamma(6))
        + V3::gather(|i| g.lerr[i]);
    let ln = V3::gather(|i| g.ln[i]);
    let dl = lpos - p;
    let dist2 = dl.length_squared();
    let dist = dist2.sqrt();
    let cos_l = (dl.dot(ln) / dist).abs();
    let lpdf_area = F::from_array(g.lpdf_area);
    let pdf_w = lpdf_area * dist2 / cos_l;
    let dist_ok = dist2.simd_gt(F::ZERO) & dist2.is_finite();
    let wi = dl / dist;
    let front = (-wi.dot(ln)).simd_gt(F::ZERO);
    let pdf = pdf_w * F::from_array(g.p_choice);
    let pdf_ok = pdf.simd_gt(F::ZERO) & pdf.is_finite();
    let has_light = g
        .has_light
        .iter()
        .enumerate()
        .fold(0u32, |a, (k, &b)| a | (b as u32) << k);
    let guarded = cont & has_light & (!bits(dist_ok) | (bits(front) & !bits(pdf_ok)));
    stats.guarded += guarded.count_ones() as u64;
    let lrad = V3::gather(|i| g.lrad[i]);
    let lweight = lrad / pdf;
    // Diffuse `eval_pdf`: local z of wo and wi, the one-sided and
    // geometric tests.
    let wo_z = wo.dot(ns);
    let wi_z = wi.dot(ns);
    let geo_ok = go.simd_gt(F::ZERO) & (go * wi.dot(ng)).simd_gt(F::ZERO);
    let lobe_ok = wo_z.simd_gt(F::ZERO) & wi_z.simd_gt(F::ZERO);
    let albedo = V3::gather(|i| tri(i).albedo);
    let f = albedo * (F::splat(FRAC_1_PI) * wi_z);
    let bsdf_pdf = simd::cosine_hemisphere_pdf(wi_z);
    let f_nonzero = !(f.x.simd_eq(F::ZERO) & f.y.simd_eq(F::ZERO) & f.z.simd_eq(F::ZERO));
    let nee = cont & has_light & bits(dist_ok & front & pdf_ok & geo_ok & lobe_ok & f_nonzero);
    let contrib = beta.mul_v(f).mul_v(lweight) * simd::power_heuristic(pdf, bsdf_pdf);
    // The shadow ray (`SurfacePoint::spawn_ray_to_surface`).
    let so = simd::offset_ray_origin(p, p_error, ng, lpos - p);
    let st = simd::offset_ray_origin(lpos, lerr, ln, so - lpos);
    let sd = st - so;

    // BSDF sampling (`bsdf::sample_diffuse`).
    let (fs, ft) = simd::frame(ns);
    let wl = simd::square_to_cosine_hemisphere(u(4), u(5));
    let spdf = simd::cosine_hemisphere_pdf(wl.z);
    let wi_s = (fs * wl.x + ft * wl.y + ns * wl.z).normalize_or_zero();
    let wi_zero = wi_s.x.simd_eq(F::ZERO) & wi_s.y.simd_eq(F::ZERO) & wi_s.z.simd_eq(F::ZERO);
    let s_ok = go.simd_gt(F::ZERO)
        & wo_z.simd_gt(F::ZERO)
        & spdf.simd_gt(F::ZERO)
        & spdf.is_finite()
        & !wi_zero
        & (go * wi_s.dot(ng)).simd_gt(F::ZERO)
        & albedo.is_finite();
    let beta2 = beta.mul_v(albedo);
    let ro = simd::offset_ray_origin(p, p_error, ng, wi_s);
    // Russian roulette.
    let mx = beta2.max_element();
    let alive_rr = mx.simd_gt(F::ZERO);
    let mut go_on = cont & bits(s_ok & alive_rr);
    let q = (mx * eta_scale).min(F::splat(Q_MAX));
    let u_rr = u(6);
    let rr_kill = bits(u_rr.simd_ge(q));
    let rr_apply: u32 = (0..m)
        .filter(|&k| depth[k] + 1 >= params.rr_depth)
        .fold(0, |a, k| a | 1 << k);
    go_on &= !(rr_apply & rr_kill);
    let beta_rr = beta2 / q;

    // Write the lanes back.
    for (k, (s, o)) in states.iter_mut().zip(out.iter_mut()).enumerate() {
        let bit = 1u32 << k;
        if emits & bit != 0 {
            s.l += l_add.lane(k);
        }
        o.shadow = (nee & bit != 0).then(|| Ray {
            o: so.lane(k),
            d: sd.lane(k),
            tmin: 0.0,
            tmax: 1.0 - SHADOW_EPSILON,
        });
        o.contrib = contrib.lane(k);
        o.alive = go_on & bit != 0;
        if o.alive {
            s.ray = Ray::new(ro.lane(k), wi_s.lane(k));
            s.beta = if rr_apply & bit != 0 {
                beta_rr.lane(k)
            } else {
                beta2.lane(k)
            };
            s.prev_p = p.lane(k);
            s.prev_pdf = spdf.as_array()[k];
            s.depth += 1;
        }
    }
    stats.shadow_rays += nee.count_ones() as u64;
}
