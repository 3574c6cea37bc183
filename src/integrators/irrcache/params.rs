//! Parameters of [`IrrCache`](super::IrrCache): parsing the scene's
//! `<integrator type="irrcache">` block, and under `--time` the budget's
//! choice of `sample_rays` and `accuracy` from a timed pilot of records.

use std::sync::atomic::AtomicU64;
use std::time::Instant;

use rayon::prelude::*;

use super::fill::FillReport;
use super::fill::FILL_BATCH;
use super::{Component, First, Inner, IrrCache, MAX_SPECULAR_CHAIN};
use crate::cache::strata_for;
use crate::integrators::path::Path;
use crate::integrators::photonmapper::PhotonMapper;
use crate::integrators::{check_params, Context, Stats};
use crate::sampling::Sampler;
use crate::scene::{IntegratorSpec, Properties, Value};

/// Share of the time left after the photon pass that the fill may take
/// under a budget; the rest renders (and every pass there is cheap).
/// 0.25, from paired runs at Mitsuba's 256-spp time on the 128² boxes
/// after the records' smoothing and the Lambertian caustic estimate
/// (BENCHMARKS.md, branch `irrfill`): against 0.4 it had the lower relMSE
/// in 5 of 6 pairs on the plain Cornell box (median 0.256x -> 0.239x
/// Mitsuba's) and 3 of 3 on the box with a mirror and a glass sphere
/// (0.118x -> 0.104x), where the render's noise is ~85% of the error;
/// 0.15 was worse on the plain box in 3 of 3 pairs (the coarser cache's
/// frozen error outgrew the render noise it saved). The third session had
/// measured 0.4 best of 0.3 / 0.4 / 0.6 / 0.75 in separate runs, with a
/// fill whose records were neither smoothed nor as cheap.
const FILL_SHARE: f64 = 0.25;
/// The inner photon mapper's `corner_guard` under a budget unless given:
/// on the plain Cornell box the cache's error is mostly the photon map's
/// darkening along the room's edges (the estimate's disc there half off the
/// surface), read by record rays that land near an edge; letting those rays
/// continue one bounce halved the frozen error of a full fill (bias² 8.9e-5
/// to 4.7e-5 at 256 spp) where 4x the photons took it only to 6.8e-5.
pub(super) const BUDGET_CORNER_GUARD: f32 = 3.0;
/// `light_samples` under a budget unless given: at Mitsuba's 256-spp time
/// 2 had 0.54-0.76x the relMSE of 1 in four pairs on the plain Cornell box
/// and 0.98x on the box with two spheres, 4 and 9 more than 2
/// (BENCHMARKS.md, "Irradiance cache against Mitsuba, second pass").
pub(super) const BUDGET_LIGHT_SAMPLES: u32 = 2;
/// `caustic_lookups` under a budget unless given, where there is a caustic
/// map: on the 128² Cornell box with a mirror and a glass sphere (two
/// 32-spp halves from one full fill) a render sample cost 13.9k / 9.3k /
/// 7.9k instructions at 1 / 0.5 / 0.35 (the caustic map's search 9.1k of
/// the 13.9k) and its noise per spp was 3.77e-2 / 4.05e-2 / 4.66e-2
/// (5.34e-2 at 0.25): noise times cost 523 / 376 / 368 (374 at 0.25), so
/// 0.35-0.5 render 1.4x the samples' worth; 0.5 adds the least noise where
/// the caustic is a larger share of it (BENCHMARKS.md, branch
/// `irrrender`).
pub(super) const BUDGET_CAUSTIC_LOOKUPS: f32 = 0.5;
/// `smoothing` under a budget unless given: the relative reach over which
/// each record is averaged with its neighbours after the fill. On the
/// plain Cornell box at 128² (record rays a 3.6 s budget affords, 279; two
/// 256-spp halves from one saved cache) it took the frozen error of a full
/// fill at a = 0.195 from 6.6e-5 to 6.0e-5 at 1.5 and 5.4e-5 at 2, and of
/// the budget's own cut fill from 8.3e-5 to 7.0e-5 at 2; two passes at 2
/// gave 6.3e-5 and three 8.0e-5 (the blur's bias), so one pass at the
/// largest reach the lookup grid holds (BENCHMARKS.md, branch `irrfill`).
pub(super) const BUDGET_SMOOTHING: f32 = 2.0;
/// `record_error` under a budget unless given: the second round of record
/// rays ([`crate::cache::Refine`]). At Mitsuba's 256-spp time on the 128²
/// plain Cornell box it lowered irrcache's relMSE from 0.114-0.121x
/// Mitsuba's to 0.080-0.081x, and at a given `accuracy` 0.15625 from
/// 0.104-0.118x to 0.073-0.077x; the mirror-and-glass box stayed within
/// its spread (0.021-0.023x before, 0.021-0.025x after). The pilot's
/// records are refined too, so its cost per ray counts the second round's
/// share (BENCHMARKS.md, branch `irrvar`).
pub(super) const BUDGET_RECORD_ERROR: f32 = 0.05;
/// `min_pixel_spacing` under a budget unless given, at the budget's
/// `accuracy` `a`: `(a / 0.1)^1.65` pixels, within [1, 4] (3 at a = 0.195)
/// ([`budget_min_pixel_spacing`]). The minimum reach is what stops records
/// piling up along edges and corners, where `R -> 0`: at 1 pixel a fill
/// the budget cuts short spends its records on every edge pixel before it
/// reaches the open surfaces. Frozen error of fills cut at the same record
/// rays (128² boxes, two seeds, BENCHMARKS.md, branch `irrorder`): plain
/// Cornell box at a = 0.195, 256 rays, minimum 1 / 1.5 / 2 / 3 / 4 / 6
/// pixels: 1.36 / 1.45 / 1.30 / 1.11 / 1.10 / 1.63e-4 and 1.28 / 1.17 /
/// 1.03 / 0.90 / 1.02 / 1.47e-4; the box with a mirror and a glass sphere
/// at a = 0.25, 200 rays, 1 / 2 / 3 / 4 / 6: 5.39 / 4.65 / 4.43 / 4.36 /
/// 4.58e-4 and 5.86 / 5.33 / 4.70 / 4.69 / 4.92e-4. A fill that completes
/// loses by it (a = 0.125, 374 rays: 3.2e-5 at 1, 3.8e-5 at 1.25, for 18%
/// fewer record rays), so the minimum grows only as the budget coarsens
/// `a` (which it does when a full fill would get too few rays), and stays
/// 1 at the finest `a` the budget starts from.
pub(super) fn budget_min_pixel_spacing(a: f64) -> f64 {
    (a / 0.1).powf(1.65).clamp(1.0, 4.0)
}
/// Under a budget, the inner photon mapper's caustic pass gets this many
/// times the global pass's share of the photon time (the share is what
/// bounds a count, given or not): here the caustic map is read at every
/// camera sample, and on the box with a mirror and a glass sphere (128²,
/// a 30 s budget's cache) its blur was 63% of the frozen error; 4x the
/// caustic photons (30k to 120k) took the frozen error from 2.5e-4 to
/// 1.8e-4, 16x to 1.6e-4 (BENCHMARKS.md, branch `irrcache3`). 4x costs
/// about 2 s of a 30 s budget.
pub(super) const BUDGET_CAUSTIC_SHARE_SCALE: f64 = 4.0;
/// Records per film pixel a full fill makes at `accuracy` 0.1 (measured:
/// 0.28 on the 256² and 0.43 on the 128² Cornell box with two spheres);
/// the prior of the budget's choice, which scales it as `(0.1 / a)^2`.
const RECORDS_PER_PIXEL_AT_0_1: f64 = 0.35;
/// Rays a record is given under a budget, at least (the pilot's
/// coarsening of `accuracy` keeps a record above this many where it can)
/// and at most.
const BUDGET_RAYS: (f64, f64) = (64.0, 1008.0);
/// Below this many rays a record (the prior's full fill at the current
/// `accuracy`), the budget coarsens `accuracy` (up to [`BUDGET_MAX_ACCURACY`]).
const COARSEN_BELOW_RAYS: f64 = 256.0;
/// The coarsest `accuracy` the budget chooses (interpolation bias appears
/// from 0.3 on the plain Cornell box: BENCHMARKS.md, branch `irrfill`).
const BUDGET_MAX_ACCURACY: f64 = 0.25;

/// The budget's choice of `accuracy` and rays a record from the pilot's
/// wall seconds per record ray `per_ray`, the fill's seconds `left` and
/// the film's `pixels`: starting at `a`, `accuracy` is coarsened by 1.25x
/// (unless `given_accuracy`) while the prior's full fill
/// ([`RECORDS_PER_PIXEL_AT_0_1`] `(0.1/a)^2` records a pixel) would get
/// fewer than [`COARSEN_BELOW_RAYS`] rays a record; the rays are then
/// what that fill would get, within [`BUDGET_RAYS`]. The prior undercounts
/// a full fill about 3x at `a` ~ 0.2, so the fill is cut short (at
/// Mitsuba's 256-spp time on the 128² Cornell box, after the 2-pixel
/// level); fewer rays a record reaching further lowered the plain box's
/// frozen error at equal fill instructions but raised the glass box's
/// (BENCHMARKS.md, branch `irrbudget`), so the rule stays. Returns `(a,
/// rays, predicted records)`.
pub(super) fn budget_choice(
    per_ray: f64,
    left: f64,
    pixels: f64,
    a: f64,
    given_accuracy: bool,
) -> (f64, u32, f64) {
    let predict = |a: f64| RECORDS_PER_PIXEL_AT_0_1 * pixels * (0.1 / a).powi(2);
    let rays_for = |a: f64| left / (predict(a) * per_ray);
    let mut a = a;
    if !given_accuracy {
        while rays_for(a) < COARSEN_BELOW_RAYS && a < BUDGET_MAX_ACCURACY {
            a = (a * 1.25).min(BUDGET_MAX_ACCURACY);
        }
    }
    let r = rays_for(a).clamp(BUDGET_RAYS.0, BUDGET_RAYS.1);
    (a, r as u32, predict(a))
}

impl IrrCache {
    /// Build from `<integrator type="irrcache">` and its nested `path` or `photonmapper`.
    pub fn from_spec(spec: &IntegratorSpec) -> Result<IrrCache, String> {
        let p = &spec.props;
        check_params(
            "irrcache",
            p,
            &[
                "accuracy",
                "sample_rays",
                "min_spacing",
                "max_spacing",
                "min_pixel_spacing",
                "max_pixel_spacing",
                "gradients",
                "neighbour_clamp",
                "component",
                "fill_share",
                "light_samples",
                "caustic_lookups",
                "caustic_precomputed_fraction",
                "raw_radius_weights",
                "batch",
                "smoothing",
                "max_depth",
                "record_error",
                "record_extra",
            ],
        )?;
        let positive = |name: &str, d: f64| -> Result<f32, String> {
            let v = p.float(name, d)? as f32;
            if !(v > 0.0 && v.is_finite()) {
                return Err(format!(
                    "integrator 'irrcache': {name} must be positive and finite, got {v}"
                ));
            }
            Ok(v)
        };
        let optional = |name: &str| -> Result<Option<f32>, String> {
            match p.get(name) {
                None => Ok(None),
                Some(_) => Ok(Some(positive(name, 1.0)?)),
            }
        };
        let accuracy = positive("accuracy", 0.1)?;
        if accuracy > 1.0 {
            return Err(format!(
                "integrator 'irrcache': accuracy must be in (0, 1], got {accuracy}"
            ));
        }
        let rays = p.integer("sample_rays", 1000)?;
        if !(1..=1 << 20).contains(&rays) {
            return Err(format!(
                "integrator 'irrcache': sample_rays must be in 1..=1048576, got {rays}"
            ));
        }
        let min_pixel_spacing = positive("min_pixel_spacing", 1.0)?;
        let max_pixel_spacing = positive("max_pixel_spacing", 64.0)?;
        let (min_spacing, max_spacing) = (optional("min_spacing")?, optional("max_spacing")?);
        if min_pixel_spacing > max_pixel_spacing
            || min_spacing.zip(max_spacing).is_some_and(|(a, b)| a > b)
        {
            return Err("integrator 'irrcache': a minimum spacing exceeds the maximum".to_string());
        }
        let fill_share = p.float("fill_share", FILL_SHARE)?;
        if !(fill_share > 0.0 && fill_share < 1.0) {
            return Err(format!(
                "integrator 'irrcache': fill_share must be in (0, 1), got {fill_share}"
            ));
        }
        let light_samples = p.integer("light_samples", 1)?;
        if !(1..=1024).contains(&light_samples) {
            return Err(format!(
                "integrator 'irrcache': light_samples must be in 1..=1024, got {light_samples}"
            ));
        }
        let caustic_lookups = p.float("caustic_lookups", 1.0)? as f32;
        if !(caustic_lookups > 0.0 && caustic_lookups <= 1.0) {
            return Err(format!(
                "integrator 'irrcache': caustic_lookups must be in (0, 1], got {caustic_lookups}"
            ));
        }
        let smoothing = p.float("smoothing", 0.0)? as f32;
        if !(0.0..=2.0).contains(&smoothing) {
            return Err(format!(
                "integrator 'irrcache': smoothing must be in [0, 2], got {smoothing}"
            ));
        }
        let record_error = p.float("record_error", 0.0)? as f32;
        if !(0.0..=1.0).contains(&record_error) {
            return Err(format!(
                "integrator 'irrcache': record_error must be in [0, 1], got {record_error}"
            ));
        }
        let record_extra = p.float("record_extra", 1.0)? as f32;
        if !(0.0..=16.0).contains(&record_extra) {
            return Err(format!(
                "integrator 'irrcache': record_extra must be in [0, 16], got {record_extra}"
            ));
        }
        let component = match p.get("component") {
            None => Component::All,
            Some(Value::String(s)) => Component::parse(s)?,
            Some(v) => {
                return Err(format!(
                    "parameter 'component' should be a string, found {v:?}"
                ))
            }
        };
        // -1: Mitsuba's unbounded (see `max_depth` in the module's list).
        let max_chain = match p.integer("max_depth", MAX_SPECULAR_CHAIN as i64)? {
            -1 => 1 << 16,
            d if (1..=1 << 16).contains(&d) => d as u32,
            d => {
                return Err(format!(
                "integrator 'irrcache': max_depth must be -1 (unbounded) or in 1..=65536, got {d}"
            ))
            }
        };
        let inner = match &spec.nested {
            None => {
                let mut inner_props = Properties::default();
                if let Some(v) = p.get("max_depth") {
                    inner_props.values.insert("max_depth".into(), v.clone());
                }
                let mut pm = PhotonMapper::from_props(&inner_props)?;
                pm.volume_photons = 0;
                Inner::PhotonMapper(Box::new(pm))
            }
            Some(n) => match n.kind.as_str() {
                "path" => Inner::Path(Path::from_props(&n.props)?),
                "photonmapper" => {
                    let mut pm = PhotonMapper::from_props(&n.props)?;
                    // irrcache ignores media (its gathers read surfaces
                    // only; the render log says so): no volume map.
                    pm.volume_photons = 0;
                    Inner::PhotonMapper(Box::new(pm))
                }
                other => {
                    return Err(format!(
                        "integrator 'irrcache' can wrap 'path' or 'photonmapper', not '{other}'"
                    ))
                }
            },
        };
        Ok(IrrCache {
            accuracy,
            sample_rays: rays as u32,
            min_spacing,
            max_spacing,
            min_pixel_spacing,
            max_pixel_spacing,
            gradients: p.boolean("gradients", true)?,
            neighbour_clamp: p.boolean("neighbour_clamp", true)?,
            raw_radius_weights: p.boolean("raw_radius_weights", true)?,
            fill_share,
            light_samples: light_samples as u32,
            caustic_lookups,
            caustic: super::caustic::CausticRead::from_props(p)?,
            smoothing,
            record_error,
            record_extra,
            batch: p.boolean("batch", true)?,
            component,
            inner,
            max_chain,
            strata: strata_for(rays as u32),
            cache: None,
            pixel_angle: 0.0,
            spacing: (0.0, f32::INFINITY),
            seed: 0,
            fill: FillReport::default(),
            relaxed: AtomicU64::new(0),
            nearest: AtomicU64::new(0),
            on_the_spot: AtomicU64::new(0),
            deadline: None,
            given_rays: p.get("sample_rays").is_some(),
            given_accuracy: p.get("accuracy").is_some(),
            given_light_samples: p.get("light_samples").is_some(),
            given_caustic_lookups: p.get("caustic_lookups").is_some(),
            given_smoothing: p.get("smoothing").is_some(),
            given_record_error: p.get("record_error").is_some(),
            given_min_pixel_spacing: p.get("min_pixel_spacing").is_some(),
            given_corner_guard: spec
                .nested
                .as_ref()
                .is_some_and(|n| n.props.get("corner_guard").is_some()),
            choices: Vec::new(),
        })
    }

    /// Under a budget: time a pilot of records (the fill's first batches,
    /// at the current `sample_rays`, at most 128) and choose `accuracy` and
    /// `sample_rays` from its cost per ray and the time to `fill_deadline`
    /// ([`budget_choice`]). The choice and its evidence go to the log.
    pub(super) fn choose_from_pilot(&mut self, ctx: &Context, fill_deadline: Instant) {
        let film = &ctx.scene.film;
        let npix = film.width as f64 * film.height as f64;
        let t = Instant::now();
        let budget = fill_deadline.saturating_duration_since(t).as_secs_f64();
        // Pilot: up to 2 batches of points, at no more than 128
        // rays a record (a record's cost is proportional to its rays), so
        // that the pilot itself stays small against short budgets.
        let full_strata = self.strata;
        self.strata = strata_for(self.sample_rays.min(128));
        let rays0 = self.strata.0 * self.strata.1;
        let (w, h) = (film.width as usize, film.height as usize);
        // The coarsest pixel stride with at least 2 batches of points (a
        // 128² film has only 16 points 32 pixels apart: too few to time, 9
        // records made the pilot under-predict the fill 4x), every n-th of
        // them so that the pilot spreads over the whole film.
        let mut stride = 32usize;
        while stride > 1 && w.div_ceil(stride) * h.div_ceil(stride) < 2 * FILL_BATCH {
            stride /= 2;
        }
        let all: Vec<(usize, usize)> = (0..h)
            .step_by(stride)
            .flat_map(|y| (0..w).step_by(stride).map(move |x| (x, y)))
            .collect();
        let every = (all.len() / (2 * FILL_BATCH)).max(1);
        let points: Vec<(usize, usize)> = all
            .into_iter()
            .step_by(every)
            .take(2 * FILL_BATCH)
            .collect();
        // In chunks of 16, stopping once the pilot has used a fifth of the
        // fill's share (a budget of a second on a small film must not be
        // spent timing records).
        let mut made: Vec<u64> = Vec::new();
        for chunk in points.chunks(16) {
            if !made.is_empty() && t.elapsed().as_secs_f64() > 0.2 * budget {
                break;
            }
            made.extend(
                chunk
                    .par_iter()
                    .map(|&(x, y)| {
                        let mut st = Stats::default();
                        let mut s = Sampler::new(0x9170_7001, (y * w + x) as u64, 0);
                        let ray = ctx
                            .scene
                            .camera
                            .generate_ray((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32);
                        match self.first_vertex(ctx, &ray, &mut s, &mut st) {
                            First::Diffuse(dp) => {
                                let _ = self.compute_record(ctx, &dp, (y * w + x) as u64, &mut st);
                                1
                            }
                            _ => 0,
                        }
                    })
                    .collect::<Vec<u64>>(),
            );
        }
        let records: u64 = made.iter().sum();
        let secs = t.elapsed().as_secs_f64();
        self.strata = full_strata;
        if records == 0 {
            return;
        }
        // Wall seconds per record per ray on this machine's threads.
        let per_ray = secs / (records as f64 * rays0 as f64);
        let left = (budget - secs).max(0.0);
        let (a, r, predicted) = budget_choice(
            per_ray,
            left,
            npix,
            self.accuracy as f64,
            self.given_accuracy,
        );
        self.accuracy = a as f32;
        if !self.given_rays {
            self.sample_rays = r;
            self.strata = strata_for(r);
        }
        self.choices.push(format!(
            "pilot of {records} records at {rays0} rays: {:.1} us per ray (wall); a full fill predicted at {:.0} records ({RECORDS_PER_PIXEL_AT_0_1} per pixel x (0.1/a)^2) in the {left:.2} s share ({:.0}% of the time left): accuracy {}{}, sample_rays {}{}",
            per_ray * 1e6,
            predicted,
            self.fill_share * 100.0,
            self.accuracy,
            if self.given_accuracy { " (given)" } else { "" },
            self.strata.0 * self.strata.1,
            if self.given_rays { " (given)" } else { "" },
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rays the prior's full fill would give a record at `a`.
    fn full_fill_rays(per_ray: f64, left: f64, pixels: f64, a: f64) -> f64 {
        left / (RECORDS_PER_PIXEL_AT_0_1 * pixels * (0.1 / a).powi(2) * per_ray)
    }

    #[test]
    fn rays_are_what_the_priors_full_fill_allows() {
        // Any cost and time: the rays scale as 1 / cost and with the time,
        // within the bounds (rounding down to whole rays is the only
        // difference, < 1 ray); the predicted records are the prior's.
        let (pixels, a): (f64, f64) = (128.0 * 128.0, 0.1);
        for per_ray in [2e-7, 5e-7, 1e-6, 3e-6] {
            for left in [0.05, 0.2, 1.0] {
                let (a2, r, predicted) = budget_choice(per_ray, left, pixels, a, true);
                assert_eq!(a2, a);
                let want =
                    full_fill_rays(per_ray, left, pixels, a).clamp(BUDGET_RAYS.0, BUDGET_RAYS.1);
                assert!(
                    (r as f64 - want).abs() < 1.0,
                    "{per_ray} {left}: {r} against {want}"
                );
                let prior = RECORDS_PER_PIXEL_AT_0_1 * pixels * (0.1 / a).powi(2);
                assert!((predicted - prior).abs() < 1e-9 * prior);
            }
        }
    }

    /// The rule's points: 1 pixel at and below the budget's starting
    /// accuracy 0.1, 3 at 0.195 and 4 at the coarsest 0.25 (the measured
    /// optima: 3 at 0.195, 3-4 at 0.25), rising with `a` between.
    #[test]
    fn min_pixel_spacing_grows_with_the_coarsened_accuracy() {
        assert_eq!(budget_min_pixel_spacing(0.05), 1.0);
        assert_eq!(budget_min_pixel_spacing(0.1), 1.0);
        assert!((budget_min_pixel_spacing(0.195) - 3.0).abs() < 0.01);
        assert_eq!(budget_min_pixel_spacing(BUDGET_MAX_ACCURACY), 4.0);
        assert_eq!(budget_min_pixel_spacing(1.0), 4.0);
        let mut last = 0.0;
        for i in 0..=40 {
            let m = budget_min_pixel_spacing(0.05 + 0.01 * i as f64);
            assert!(m >= last && (1.0..=4.0).contains(&m), "{i}: {m}");
            last = m;
        }
    }

    #[test]
    fn accuracy_coarsens_only_while_a_full_fill_gets_too_few_rays() {
        let pixels = 128.0 * 128.0;
        let per_ray = 1e-6;
        for left in [0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 5.0] {
            let (a, r, _) = budget_choice(per_ray, left, pixels, 0.1, false);
            assert!(
                (0.1..=BUDGET_MAX_ACCURACY + 1e-12).contains(&a),
                "{left}: a {a}"
            );
            // Stopped at the first accuracy with enough rays, or at the cap.
            let full = full_fill_rays(per_ray, left, pixels, a);
            assert!(
                full >= COARSEN_BELOW_RAYS || a == BUDGET_MAX_ACCURACY,
                "{left}: {full}"
            );
            if a > 0.1 {
                let finer = full_fill_rays(per_ray, left, pixels, a / 1.25);
                assert!(finer < COARSEN_BELOW_RAYS, "{left}: coarsened past need");
            }
            assert!((BUDGET_RAYS.0 as u32..=BUDGET_RAYS.1 as u32).contains(&r));
            // A given accuracy is kept whatever the time.
            assert_eq!(budget_choice(per_ray, left, pixels, 0.1, true).0, 0.1);
        }
        // More time never coarsens.
        let a = |left: f64| budget_choice(per_ray, left, pixels, 0.1, false).0;
        assert!(a(0.05) >= a(0.5) && a(0.5) >= a(5.0));
    }
}
