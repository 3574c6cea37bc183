//! `gather_rays` under a `--time` budget for [`PhotonMapper`], chosen from
//! a pilot of the scene by the variance-cost trade of splitting (Kahn's
//! splitting / Russian roulette efficiency; Veach 1997, section 2.5: an
//! estimator's efficiency is `1 / (variance x time)`).
//!
//! A camera sample with `g` gather rays has a value whose variance within
//! its pixel is `V0 + V1 / g`: `V0` is everything but the gather's own
//! noise (the pixel footprint, the direct light's sample, the caustic
//! lookup, which point the gather starts from), `V1` the variance one
//! gather ray adds given the camera path. It costs `c0 + c1 g` seconds: a
//! fixed part (camera ray, specular chain, direct light, caustic lookup,
//! the film) and `c1` per gather ray. At equal time the pixel's variance is
//! `(V0 + V1 / g)(c0 + c1 g) / T`, least at `g* = sqrt(V1 c0 / (V0 c1))`;
//! the integer optimum is the floor or the ceiling of `g*`
//! ([`GatherModel::best`]).
//!
//! The pilot measures all four in one pass of [`PILOT_PIXELS`] random
//! pixels x [`PILOT_SPP`] camera samples at [`PILOT_RAYS`] gather rays:
//! each sample's time and the time inside its gathers (so `c0` and `c1`
//! come from the same samples under the same load: only their ratio
//! matters, and a loaded machine slows both alike), each gather's per-ray
//! terms (their sample variance, times the path's throughput squared,
//! estimates `V1`), and the samples' variance within each pixel (`V0 + V1 /
//! G`, so `V0` is that less `V1 / G`). Every pixel's terms are weighted as
//! the relMSE weighs them (`1 / (mean² + 0.01)`).
//!
//! The earlier rule sized `g` so that 256 spp fit the time left, from the
//! pilot's time at 64 rays scaled in proportion to the rays: that left out
//! the fixed part `c0`, so it predicted more spp than the render reached
//! and chose more rays than fit (its comment said the opposite); and it
//! depended on the pilot's absolute speed, which under load was a third of
//! the render's (BENCHMARKS.md, section "photonmapper: the caustic share
//! from the pilot"). This rule uses no absolute time.

use std::time::Instant;

use glam::{DVec3, Vec3};

use super::camera::GatherProbe;
use super::PhotonMapper;
use crate::integrators::{Context, Stats};
use crate::report::RELMSE_EPSILON;
use crate::sampling::Sampler;

/// Gather rays of the pilot's samples.
pub(super) const PILOT_RAYS: u32 = 8;
/// Pixels of the gather-ray pilot, and camera samples in each.
pub(super) const PILOT_PIXELS: u64 = 128;
pub(super) const PILOT_SPP: usize = 4;
/// Most gather rays a budget chooses (the scene's default, 64).
pub(super) const MAX_CHOSEN_RAYS: u32 = 64;

/// What the gather-ray pilot measured: a camera sample's cost and variance
/// as functions of its gather rays (see the module's doc comment).
#[derive(Clone, Debug, Default)]
pub struct GatherModel {
    /// Seconds of a camera sample outside its gathers (`c0`).
    pub fixed: f64,
    /// Seconds of a camera sample's gathers per gather ray (`c1`).
    pub per_ray: f64,
    /// relMSE weight x variance of a camera sample without the gather's
    /// noise (`V0`, clamped at 0).
    pub v_camera: f64,
    /// relMSE weight x variance one gather ray adds to a sample (`V1`).
    pub v_ray: f64,
    /// The pilot's samples' weighted variance at [`PILOT_RAYS`] rays.
    pub v_pilot: f64,
    /// `V0` before clamping at 0 (negative where the sampling noise of the
    /// two variances exceeds `V0`).
    pub v_camera_raw: f64,
    /// Samples the pilot kept (outliers in time dropped) and took.
    pub samples: u64,
}

impl GatherModel {
    /// relMSE x seconds of one camera sample with `g` gather rays:
    /// `(V0 + V1 / g)(c0 + c1 g)` (its inverse is the efficiency).
    pub fn cost(&self, g: f64) -> f64 {
        (self.v_camera + self.v_ray / g) * (self.fixed + self.per_ray * g)
    }

    /// The real `g` minimising [`Self::cost`]: `sqrt(V1 c0 / (V0 c1))`
    /// (infinite where `V0` or `c1` is zero).
    pub fn continuous_optimum(&self) -> f64 {
        let num = self.v_ray * self.fixed;
        let den = self.v_camera * self.per_ray;
        if !(num > 0.0) {
            return 0.0;
        }
        if !(den > 0.0) {
            return f64::INFINITY;
        }
        (num / den).sqrt()
    }

    /// The integer `g` in `[1, max]` minimising [`Self::cost`]: `cost` is
    /// convex in `g > 0` (`V0 c0 + V1 c1 + V0 c1 g + V1 c0 / g`), so it is
    /// the floor or the ceiling of the real optimum, clamped.
    pub fn best(&self, max: u32) -> u32 {
        let max = max.max(1);
        let g = self.continuous_optimum();
        if !(g < max as f64) {
            return max;
        }
        let lo = (g.floor() as u32).clamp(1, max);
        let hi = (g.ceil() as u32).clamp(1, max);
        if self.cost(hi as f64) < self.cost(lo as f64) {
            hi
        } else {
            lo
        }
    }
}

/// One pilot camera sample: its value, the gather probe's evidence, and
/// its whole time (sampler, camera ray, radiance).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct PilotSample {
    pub(super) value: Vec3,
    pub(super) probe: GatherProbe,
    pub(super) secs: f64,
}

/// Fit a [`GatherModel`] to pilot samples taken at `rays` gather rays,
/// `pixels[p]` holding pixel p's samples (at least 2 each). A sample that
/// took more than 10x the median sample's time (a preemption, under load)
/// is left out of the costs but kept in the variances.
pub(super) fn fit(pixels: &[Vec<PilotSample>], rays: u32) -> GatherModel {
    let mut times: Vec<f64> = pixels.iter().flatten().map(|s| s.secs).collect();
    let taken = times.len() as u64;
    if taken == 0 || rays == 0 {
        return GatherModel::default();
    }
    times.sort_by(f64::total_cmp);
    let cut = 10.0 * times[times.len() / 2];
    let (mut fixed, mut gather, mut kept) = (0.0f64, 0.0f64, 0u64);
    for s in pixels.iter().flatten() {
        if s.secs <= cut {
            let g = s.probe.secs.min(s.secs);
            fixed += s.secs - g;
            gather += g;
            kept += 1;
        }
    }
    let kept_f = kept.max(1) as f64;
    let (mut v_pilot, mut v_ray, mut used) = (0.0f64, 0.0f64, 0usize);
    for px in pixels {
        if let Some((a, b)) = weighted_variances(px) {
            v_pilot += a;
            v_ray += b;
            used += 1;
        }
    }
    let used = used.max(1) as f64;
    let (v_pilot, v_ray) = (v_pilot / used, v_ray / used);
    let v0 = v_pilot - v_ray / rays as f64;
    GatherModel {
        fixed: fixed / kept_f,
        per_ray: gather / kept_f / rays as f64,
        v_camera: v0.max(0.0),
        v_ray,
        v_pilot,
        v_camera_raw: v0,
        samples: kept,
    }
}

/// One pixel's samples: the relMSE-weighted (`1 / (mean² + 0.01)`, per
/// channel, averaged over the channels) variance of their values, and of
/// their gathers' one-ray variance; `None` below 2 samples or if not finite.
fn weighted_variances(px: &[PilotSample]) -> Option<(f64, f64)> {
    let m = px.len();
    if m < 2 {
        return None;
    }
    let mean = px.iter().map(|s| s.value.as_dvec3()).sum::<DVec3>() / m as f64;
    let var = px
        .iter()
        .map(|s| {
            let d = s.value.as_dvec3() - mean;
            d * d
        })
        .sum::<DVec3>()
        / (m - 1) as f64;
    let one = px.iter().map(|s| s.probe.var_one_ray).sum::<DVec3>() / m as f64;
    let w = DVec3::ONE / (mean * mean + DVec3::splat(RELMSE_EPSILON));
    let (a, b) = ((var * w).element_sum() / 3.0, (one * w).element_sum() / 3.0);
    (a.is_finite() && b.is_finite()).then_some((a, b))
}

impl PhotonMapper {
    /// [`PILOT_PIXELS`]-style pilot: `pixels` random pixels of `spp`
    /// camera samples each at the current `gather_rays`, each timed and
    /// probed; `stream` keeps the pilots' random streams apart.
    fn pilot_samples(
        &self,
        ctx: &Context,
        stream: u64,
        pixels: u64,
        spp: usize,
    ) -> Vec<Vec<PilotSample>> {
        let film = &ctx.scene.film;
        let (w, h) = (film.width.max(1) as f64, film.height.max(1) as f64);
        let cam = &ctx.scene.camera;
        let mut stats = Stats::default();
        (0..pixels)
            .map(|j| {
                let mut s = Sampler::new(stream, j, 0);
                let u = s.next_2d();
                let px = (u.x as f64 * w).floor().min(w - 1.0);
                let py = (u.y as f64 * h).floor().min(h - 1.0);
                (0..spp)
                    .map(|m| {
                        let t = Instant::now();
                        let mut s = Sampler::new(stream + 1, j * spp as u64 + m as u64, 0);
                        let v = s.next_2d();
                        let ray = cam.generate_ray(
                            ((px + v.x as f64) / w) as f32,
                            ((py + v.y as f64) / h) as f32,
                        );
                        let mut probe = GatherProbe::default();
                        let value = self.with_nearest(|buf| {
                            self.li_with(ctx, &ray, &mut s, &mut stats, buf, Some(&mut probe))
                        });
                        PilotSample {
                            value,
                            probe,
                            secs: t.elapsed().as_secs_f64(),
                        }
                    })
                    .collect()
            })
            .collect()
    }

    /// Under a budget, on a scene without media: choose `gather_rays` by
    /// the pilot of the module's doc comment, and record the evidence.
    pub(super) fn choose_gather_rays_by_variance(&mut self, ctx: &Context) {
        let t = Instant::now();
        self.gather_rays = PILOT_RAYS;
        let at_pilot = self.pilot_samples(ctx, 0x9170_7005, PILOT_PIXELS, PILOT_SPP);
        let pilot_ms = t.elapsed().as_secs_f64() * 1e3;
        let model = fit(&at_pilot, PILOT_RAYS);
        let g = model.best(MAX_CHOSEN_RAYS);
        self.choices.push(format!(
            "gather_rays = {g}: a pilot of {PILOT_PIXELS} pixels x {PILOT_SPP} camera samples at {PILOT_RAYS} gather rays ({pilot_ms:.0} ms, {} samples timed) measured a sample's fixed cost c0 = {:.2} us and {:.2} us per gather ray c1, the variance without the gather's noise V0 = {:.3e} and one gather ray's V1 = {:.3e} (relMSE-weighted; {:.3e} at {PILOT_RAYS} rays); equal-time optimum sqrt(V1 c0 / (V0 c1)) = {:.2}, in [1, {MAX_CHOSEN_RAYS}]; predicted relMSE x time against 1 ray: {:.2}x, against 4: {:.2}x",
            model.samples,
            model.fixed * 1e6,
            model.per_ray * 1e6,
            model.v_camera,
            model.v_ray,
            model.v_pilot,
            model.continuous_optimum(),
            model.cost(g as f64) / model.cost(1.0),
            model.cost(g as f64) / model.cost(4.0),
        ));
        self.gather_rays = g;
        self.gather_model = Some(model);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(c0: f64, c1: f64, v0: f64, v1: f64) -> GatherModel {
        GatherModel {
            fixed: c0,
            per_ray: c1,
            v_camera: v0,
            v_ray: v1,
            ..Default::default()
        }
    }

    /// Brute force, written independently of the rule: simulate the
    /// equal-time render of `T` seconds with `g` rays (the whole samples
    /// that fit, `floor(T / (c0 + c1 g))`, each of variance `V0 + V1 / g`)
    /// and take the g in [1, max] of least variance of the pixel mean. With
    /// `T` large the whole-sample rounding is below the gaps between
    /// neighbouring g's costs except where they nearly tie, so the rule's g
    /// must give a variance within 1e-6 of the brute-force minimum (and is
    /// then the same g wherever the two costs differ by more).
    #[test]
    fn gather_rule_matches_the_brute_force_optimum() {
        let t = 1e9;
        let mut cases = 0;
        for &c0 in &[0.0, 1e-7, 1e-6, 5e-6, 2e-5, 1e-4] {
            for &c1 in &[0.0, 1e-7, 1e-6, 4e-6, 3e-5] {
                for &v0 in &[0.0, 1e-5, 1e-3, 0.1, 3.0] {
                    for &v1 in &[0.0, 1e-5, 1e-3, 0.1, 10.0] {
                        if c0 + c1 == 0.0 || v0 + v1 == 0.0 {
                            continue;
                        }
                        for &max in &[1u32, 4, 16, 64] {
                            let m = model(c0, c1, v0, v1);
                            let var = |g: u32| {
                                let n = (t / (c0 + c1 * g as f64)).floor();
                                (v0 + v1 / g as f64) / n
                            };
                            let best = (1..=max).map(var).fold(f64::INFINITY, f64::min);
                            let got = m.best(max);
                            assert!((1..=max).contains(&got));
                            assert!(
                                var(got) <= best * (1.0 + 1e-6),
                                "c0 {c0} c1 {c1} V0 {v0} V1 {v1} max {max}: chose {got} ({}), best {best}",
                                var(got)
                            );
                            cases += 1;
                        }
                    }
                }
            }
        }
        assert!(cases > 1500, "{cases}");
    }

    /// The cases the rule's doc comment names: no fixed cost, one ray (a
    /// ray costs as a sample does, and a sample also redraws V0); no
    /// camera noise or free rays, the most allowed; the glass box's kind of
    /// numbers (fixed cost 6x a ray's, gather noise 2x the camera's):
    /// sqrt(2 x 6) = 3.46, so 3 or 4, whichever costs less.
    #[test]
    fn gather_rule_limits() {
        assert_eq!(model(0.0, 1e-6, 1e-3, 1e-2).best(64), 1);
        assert_eq!(model(1e-5, 1e-6, 0.0, 1e-2).best(64), 64);
        assert_eq!(model(1e-5, 0.0, 1e-3, 1e-2).best(64), 64);
        assert_eq!(model(1e-5, 1e-6, 1e-3, 0.0).best(64), 1);
        let m = model(6e-6, 1e-6, 1e-3, 2e-3);
        let g = m.best(64);
        let want = if m.cost(3.0) <= m.cost(4.0) { 3 } else { 4 };
        assert_eq!(g, want);
        assert!((m.continuous_optimum() - 12f64.sqrt()).abs() < 1e-12);
    }

    /// The fit on synthetic pilot samples of known V0, V1, c0 and c1: each
    /// pixel's value is a camera part of variance V0 around a mean of 1
    /// plus the mean of G ray terms of variance V1 (drawn exactly as a
    /// gather's terms would be summed), each sample timed c0 + c1 G. Over
    /// 4000 pixels x 4 samples the estimates must be within 10% of the
    /// truth (the relative standard error of a variance from 12k degrees
    /// of freedom is about 1.3%; the weight 1/(mean² + 0.01) uses each
    /// pixel's own 4-sample mean, which biases V0 and V1 alike by ~1%), and
    /// a sample of 50x the time (a preemption) must not move the costs.
    #[test]
    fn fit_recovers_synthetic_variances_and_costs() {
        let (v0, v1, c0, c1, g) = (2e-3f64, 1.5e-2f64, 6e-6f64, 1e-6f64, PILOT_RAYS);
        let mut rng = Sampler::new(7, 0, 0);
        let mut gauss = move || {
            let u = rng.next_2d();
            let r = (-2.0 * (1.0 - u.x as f64).max(1e-300).ln()).sqrt();
            r * (std::f64::consts::TAU * u.y as f64).cos()
        };
        let mut pixels = Vec::new();
        for p in 0..4000 {
            let mut px = Vec::new();
            for _ in 0..4 {
                let cam = 1.0 + v0.sqrt() * gauss();
                let mut sums = super::super::camera::GatherSums::default();
                for _ in 0..g {
                    let c = v1.sqrt() * gauss();
                    sums.sum += DVec3::splat(c);
                    sums.sum2 += DVec3::splat(c * c);
                }
                let n = g as f64;
                let var_one = (sums.sum2 - sums.sum * sums.sum / n) / (n - 1.0);
                let value = Vec3::splat((cam + sums.sum.x / n) as f32);
                let slow = if p == 17 { 50.0 } else { 1.0 };
                px.push(PilotSample {
                    value,
                    probe: GatherProbe {
                        var_one_ray: var_one,
                        secs: c1 * n,
                        rays: g as u64,
                    },
                    secs: (c0 + c1 * n) * slow,
                });
            }
            pixels.push(px);
        }
        let m = fit(&pixels, g);
        // The relMSE weight at mean 1: 1 / 1.01.
        let w = 1.0 / (1.0 + RELMSE_EPSILON);
        let close = |a: f64, b: f64, tol: f64| (a / b - 1.0).abs() < tol;
        assert!(close(m.v_ray, v1 * w, 0.1), "{m:?}");
        assert!(close(m.v_camera, v0 * w, 0.1), "{m:?}");
        assert!(close(m.fixed, c0, 1e-6), "{m:?}");
        assert!(close(m.per_ray, c1, 1e-6), "{m:?}");
        assert_eq!(m.samples, 4 * 4000 - 4);
    }
}
