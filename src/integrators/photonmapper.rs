//! `photonmapper`: Jensen's two-pass photon mapping (the seed, slides
//! 49-111; Jensen 1996).
//!
//! Pass 1 traces photons into a global map and a caustic map
//! ([`crate::photon::trace`]). Pass 2 splits the rendering equation as on
//! slide 101: at the first non-specular surface seen from the camera
//! (through any chain of mirrors and glass),
//! - **direct** light by next-event estimation,
//! - **specular and glossy** reflection by ray tracing (delta lobes are
//!   followed; the smooth part of a mixed BSDF is covered by the terms below),
//! - **caustics** from the caustic map's radiance estimate,
//! - **indirect diffuse** light by **final gathering**: `gather_rays` BSDF
//!   samples whose hits read the global map (their own direct light and
//!   caustics are in it; emission they see is direct light at the gather
//!   point, already counted, and is skipped).
//!
//! With `fast_estimate` the global map is read directly at the first
//! non-specular hit instead (slide 71): fast and blotchy.
//!
//! Parameters (defaults derived from the scene when absent; the render log
//! prints the values used):
//! - `global_photons` (integer, default 200000), `caustic_photons` (default
//!   50000): photons *stored* in each map (a pass stops with the first
//!   photon path whose stores reach the count, so a map holds the count
//!   plus at most that path's other stores; the photons emitted are those
//!   paths, for any thread count);
//! - `global_lookup` (default 50), `caustic_lookup` (default 50): k of the
//!   radiance estimates;
//! - `global_radius`, `caustic_radius` (float): the largest search radius of
//!   each map's estimate. Default: twice the median distance to the k-th
//!   nearest photon, measured at 512 of the map's own photons after the
//!   photon pass — a radius set by the photon density (where the density is
//!   the median one, the estimate finds its k photons at half the cap; where
//!   it is 4x lower, at the cap), not by the scene's size. `max_radius`, the
//!   older single parameter, is still accepted: it sets `global_radius`, and
//!   `caustic_radius` to half of it, unless those are given;
//! - `gather_rays` (default 64; under `--time`, unless given, chosen by a
//!   pilot that measures a camera sample's fixed cost, the cost per gather
//!   ray, and the variance with and without the gather's noise, and takes
//!   the count of least variance x time, `photonmapper/gather_choice.rs`);
//! - `photon_share` (float in (0, 1), default 0.05): under `--time`, the
//!   share of the time left that the global and caustic photon passes may
//!   take (counts not given are what it traces; given counts are cut by it).
//!   Where a caustic map is built and `caustic_photons` is not given, that
//!   share traces a pilot caustic map, and a pilot of camera samples then
//!   gives the caustic pass the extra time that minimises the predicted
//!   relMSE (its blur bias and frozen noise against the camera-sample
//!   noise; `photonmapper/share.rs`); the log's budget lines give the evidence;
//! - `precomputed_fraction` (float in [0, 1], default 0.25): Christensen's
//!   precomputed irradiance ([`crate::photon::precomputed`]) at this fraction
//!   of the global photons; a gather ray that lands on a Lambertian surface
//!   reads the one nearest radiance photon whose normal agrees instead of
//!   running a k-nearest estimate (0: the full estimate at every gather hit);
//! - `corner_guard` (float, default 0): a gather ray whose first hit is closer
//!   than this many global radii continues one more bounce there (direct
//!   light, caustic map, and one BSDF-sampled ray that reads the map),
//!   against the leaks and blotches of map reads next to corners (LuxCore's
//!   PhotonGI does the same); 0 turns it off;
//! - `filter`: `none` (default), `cone` or `gaussian`;
//! - `fast_estimate` (boolean, default false);
//! - `max_depth` (default 16): the longest specular chain from the camera;
//!   -1 (Mitsuba's unbounded) takes the longest accepted, 65536;
//! - `targeting` (boolean, default true): aim caustic photons at specular
//!   objects;
//! - `component` (string, default `all`): render one term of the split
//!   alone, as on the seed's slides 97-100 — `direct`, `specular`
//!   (everything seen through mirrors and glass), `caustics`, `indirect` —
//!   or `photons` (white where a stored photon lies within 1/50 of the
//!   search radius of the first non-specular hit: the photons themselves,
//!   slide 53). The four terms add up to `all` exactly, sample for sample.
//!
//! **What the scene does not need is left out** ([`plan_maps`]): no caustic
//! map without a purely specular surface (mirror, glass; a glossy one
//! receives caustics but does not make them), no global map where no
//! non-specular surface can receive indirect light, no photon pass without
//! emitters; the log and the report say which and why.
//!
//! **Participating media** ([`volume`]): on a scene with a `<medium>`, a
//! third map, the volume photon map (Jensen and Christensen 1998), read by
//! ray marching camera rays through the media; parameters `volume_photons`
//! (default 200000; under `--time`, unless given, what the volume share of
//! the time left traces, as for the surface maps), `volume_lookup` (default
//! 50; under `--time`, unless given, 50 x sqrt(photons / 200000) in [50,
//! 100]), `volume_radius` (default from the photon density) and
//! `volume_step` (default the volume radius), `volume_share` (under
//! `--time`: the share of the time left that the volume pass may trace;
//! default 0.15).
//! A scene without media builds no volume map and runs none of that code.

use std::time::Instant;

use glam::Vec3;

mod camera;
mod floor;
mod gather;
mod gather_choice;
mod maps;
mod params;
mod plan;
mod share;

use super::{Context, Integrator, Stats};
use crate::geometry::Ray;
use crate::photon::estimate::{density_radius, EstimateParams, Filter};
use crate::photon::kdtree::{Nearest, PhotonMap};
use crate::photon::precomputed::RadianceMap;
use crate::photon::trace::{trace_photons_until, MapKind, PassOptions, PhotonPass};
use crate::sampling::Sampler;

pub use params::Component;
use params::{Given, MAX_AUTO_LOOKUP, MAX_AUTO_PHOTONS, MIN_AUTO_FRACTION, PRECOMPUTE_SHARE};
pub use plan::{plan_maps, MapPlan};

pub mod volume;
pub use volume::plan_volume;

thread_local! {
    /// Per-thread query buffer, so no camera ray allocates.
    static NEAREST: std::cell::RefCell<Option<Nearest>> = const { std::cell::RefCell::new(None) };
}

/// A built map and how it came to be.
#[derive(Default)]
struct BuiltMap {
    map: Option<PhotonMap>,
    emitted: u64,
    capped: bool,
    millis: f64,
}

/// Two-pass photon mapping.
pub struct PhotonMapper {
    /// `global_photons`: photons stored in the global map (Jensen 2001).
    pub global_photons: usize,
    /// `caustic_photons`: photons stored in the caustic map.
    pub caustic_photons: usize,
    /// `global_lookup`: k of the global map's k-nearest radiance estimate.
    pub global_lookup: usize,
    /// `caustic_lookup`: k of the caustic map's k-nearest radiance estimate.
    pub caustic_lookup: usize,
    /// `None`: derived from the photon density in `preprocess`.
    pub global_radius: Option<f32>,
    /// `None`: derived from the photon density in `preprocess`.
    pub caustic_radius: Option<f32>,
    /// `gather_rays`: BSDF samples per final gather of the indirect diffuse light.
    pub gather_rays: u32,
    /// `precomputed_fraction`: share of global photons carrying precomputed irradiance (Christensen
    /// 1999).
    pub precomputed_fraction: f32,
    /// `corner_guard`: a gather hit closer than this many global radii bounces once more (0: off).
    pub corner_guard: f32,
    /// Under a budget, the caustic pass's share of the photon time relative
    /// to the global pass's (1: equal halves). `irrcache` raises it: there
    /// the caustic map is read at every camera sample and its blur is most
    /// of the frozen error on a caustic scene.
    pub caustic_share_scale: f64,
    /// `filter`: weighting of the radiance estimate (Jensen 2001, §7.1: none, cone, Gaussian).
    pub filter: Filter,
    /// `fast_estimate`: read the global map at the first non-specular hit, no final gather.
    pub fast_estimate: bool,
    /// `max_depth`: the longest specular chain followed from the camera.
    pub max_depth: u32,
    /// `targeting`: aim caustic photons at specular objects.
    pub targeting: bool,
    /// `component`: render one term of the rendering-equation split alone (default all).
    pub component: Component,
    /// Photons stored in the volume map (scenes with media only).
    pub volume_photons: usize,
    /// `volume_lookup`: k of the volume map's radiance estimate (Jensen and Christensen 1998).
    pub volume_lookup: usize,
    /// `None`: derived from the volume photon density.
    pub volume_radius: Option<f32>,
    /// `None`: the volume radius.
    pub volume_step: Option<f32>,
    /// Share of the time left that the volume photon pass may take under
    /// `--time`.
    pub volume_share: f64,
    /// Share of the time left that the global and caustic photon passes
    /// may take under `--time` (together).
    pub photon_share: f64,
    volume: volume::VolumeState,
    global: BuiltMap,
    caustic: BuiltMap,
    plans: Option<(MapPlan, MapPlan)>,
    /// The search radii used (global, caustic) and how each was set.
    radius: f32,
    caustic_r: f32,
    radius_source: (String, String),
    radiance: Option<RadianceMap>,
    /// Gather hits for which no radiance photon agreed (full estimate used).
    fallbacks: std::sync::atomic::AtomicU64,
    /// Gather hits continued one bounce by the corner guard.
    guarded_hits: std::sync::atomic::AtomicU64,
    /// Final-gather rays traced from camera hits and irradiance-cache
    /// records (the corner guard's own continuation rays not counted): the
    /// denominator of the report's guarded share.
    gathers: std::sync::atomic::AtomicU64,
    /// The run's deadline (`--time`), and which parameters the scene set
    /// (the others are chosen from the budget and a pilot).
    deadline: Option<Instant>,
    given: Given,
    /// Whether the per-pixel gather's cost decides `gather_rays` (off inside
    /// `irrcache`, which gathers per record).
    pub(crate) pilot_gather: bool,
    /// Whether the caustic-share pilot ([`share`]) may raise the caustic
    /// pass's share under a budget. On inside `irrcache` too, whose camera
    /// samples read the caustic map as this integrator's do: there the
    /// pilot's samples gather with 1 ray (the cache replaces the gather), and
    /// on the metal ring the fixed share left `irrcache` at 2.1x the relMSE
    /// of a hand-set 3x photon share (BENCHMARKS.md, branch `deliver3`).
    pub(crate) pilot_caustic: bool,
    /// Keep the caustic pass's photons (in tracing order, with their
    /// surface normals) after `preprocess` in `kept_caustic_photons`, for a
    /// caller that precomputes caustic radiance at them (`irrcache`).
    pub(crate) keep_caustic_photons: bool,
    /// The caustic photons `keep_caustic_photons` kept (taken by the caller).
    pub(crate) kept_caustic_photons: Vec<crate::photon::trace::RawPhoton>,
    /// What the budget chose, and from what evidence.
    choices: Vec<String>,
    /// The gather-ray pilot's evidence (under a budget, without media).
    gather_model: Option<gather_choice::GatherModel>,
    /// `--target-error`, and the error floor the pilot estimated for it.
    target_error: Option<f64>,
    floor: Option<(f64, String)>,
}

impl PhotonMapper {
    fn build_map(
        ctx: &Context,
        opts: &PassOptions,
        deadline: Option<Instant>,
    ) -> (BuiltMap, PhotonPass) {
        let t = Instant::now();
        let pass: PhotonPass = trace_photons_until(ctx, opts, deadline);
        if crate::cancel::cancelled() {
            // preprocess returns the cancel error
            return (BuiltMap::default(), PhotonPass::default());
        }
        // Packed and balanced in parallel.
        let map = PhotonMap::build_from_raw(&pass.photons);
        (
            BuiltMap {
                map: Some(map),
                emitted: pass.emitted,
                capped: pass.capped,
                millis: t.elapsed().as_secs_f64() * 1e3,
            },
            pass,
        )
    }

    /// The precomputed irradiance map (`None` when off or without a global
    /// map).
    pub fn radiance_map(&self) -> Option<&RadianceMap> {
        self.radiance.as_ref()
    }

    /// The global photon map built by `preprocess`.
    pub fn global_map(&self) -> Option<&PhotonMap> {
        self.global.map.as_ref()
    }

    /// The caustic photon map built by `preprocess`.
    pub fn caustic_map(&self) -> Option<&PhotonMap> {
        self.caustic.map.as_ref()
    }

    /// The estimate parameters of the global map (or, with `caustic`, the
    /// caustic map) as `preprocess` set them.
    pub fn estimate_params(&self, caustic: bool) -> EstimateParams {
        self.params(caustic)
    }

    fn params(&self, caustic: bool) -> EstimateParams {
        let r = if caustic { self.caustic_r } else { self.radius };
        EstimateParams {
            k: if caustic {
                self.caustic_lookup
            } else {
                self.global_lookup
            },
            max_dist2: r * r,
            filter: self.filter,
            disc: 0.1,
        }
    }

    /// Whether pass 1 built a global map.
    pub(crate) fn has_global_map(&self) -> bool {
        self.global.map.is_some()
    }

    pub(crate) fn has_caustic_map(&self) -> bool {
        self.caustic.map.is_some()
    }

    /// Run `f` with this thread's photon query buffer.
    pub(crate) fn with_nearest<R>(&self, f: impl FnOnce(&mut Nearest) -> R) -> R {
        let k = self
            .global_lookup
            .max(self.caustic_lookup)
            .max(self.volume_lookup);
        NEAREST.with(|cell| {
            let mut slot = cell.borrow_mut();
            if slot.is_none() {
                *slot = Some(Nearest::new(k));
            }
            f(slot.as_mut().expect("set above"))
        })
    }
}

impl Integrator for PhotonMapper {
    fn name(&self) -> &'static str {
        "photonmapper"
    }

    fn media_support(&self) -> super::MediaSupport {
        // Absorption and scattering (photonmapper/volume.rs), no emission.
        super::MediaSupport::NoEmission
    }

    fn preprocess(
        &mut self,
        ctx: &Context,
        seed: u64,
        log: &mut Vec<String>,
    ) -> Result<(), String> {
        let diag = ctx.scene.bounds().extent().length();
        let fallback = if diag > 0.0 && diag.is_finite() {
            diag / 20.0
        } else {
            1.0
        };
        let (gp, cp) = plan_maps(ctx.scene, self.global_photons, self.caustic_photons);
        // Per photon: the traced list (grown by doubling) and the kd-tree.
        let per = 2 * std::mem::size_of::<crate::photon::trace::RawPhoton>() as u64 + 28;
        let count = |build: bool, n: usize| if build { n as u64 } else { 0 };
        crate::memory::Need::new()
            .add("global", count(gp.build, self.global_photons), per)
            .add("caustic", count(cp.build, self.caustic_photons), per)
            .add(
                "volume",
                count(
                    plan_volume(ctx.scene, self.volume_photons).build,
                    self.volume_photons,
                ),
                per,
            )
            .check(
                "the photon maps",
                "lower global_photons or caustic_photons (-P global_photons=...)",
            )?;
        // Under a budget the photon pass gets a share of the time left: the
        // counts the scene did not give are what that share traces (the
        // pilot is the pass itself: it stops at its share), given counts
        // are kept unless the share runs out first.
        self.choices.clear();
        let start = Instant::now();
        let left = self
            .deadline
            .map(|d| d.saturating_duration_since(start).as_secs_f64());
        let share = |frac: f64| {
            left.map(|l| start + std::time::Duration::from_secs_f64(l * self.photon_share * frac))
        };
        let (g_frac, c_frac) = match (gp.build, cp.build) {
            (true, true) => (0.5, 0.5 * self.caustic_share_scale),
            _ => (1.0, 1.0),
        };
        let g_share = share(g_frac);
        let auto_target = |given: bool, n: usize| {
            if left.is_some() && !given {
                MAX_AUTO_PHOTONS
            } else {
                n
            }
        };
        let mut raw_global = Vec::new();
        if gp.build {
            let (m, pass) = Self::build_map(
                ctx,
                &PassOptions {
                    kind: MapKind::Global,
                    target: auto_target(self.given.global_photons, self.global_photons),
                    seed,
                    targeting: false,
                    max_depth: 64,
                },
                g_share,
            );
            self.global = m;
            raw_global = pass.photons;
            crate::cancel::check()?;
        }
        let mut raw_caustic = Vec::new();
        if cp.build {
            // The caustic pass's deadline counts from when the global pass
            // actually ended (a global pass that overran its share, e.g. in
            // its kd-tree build, does not eat the caustic share).
            let c_share = left.map(|l| {
                Instant::now() + std::time::Duration::from_secs_f64(l * self.photon_share * c_frac)
            });
            let (m, pass) = Self::build_map(
                ctx,
                &PassOptions {
                    kind: MapKind::Caustic,
                    target: auto_target(self.given.caustic_photons, self.caustic_photons),
                    seed,
                    targeting: self.targeting,
                    max_depth: 64,
                },
                c_share,
            );
            self.caustic = m;
            raw_caustic = pass.photons;
            crate::cancel::check()?;
        }
        // Media: the volume map (nothing at all on scenes without media).
        let vol_deadline = self.deadline.map(|d| {
            let now = Instant::now();
            now + d.saturating_duration_since(now).mul_f64(self.volume_share)
        });
        self.build_volume(ctx, seed, vol_deadline, log)?;
        if let Some(l) = left {
            for (name, given, m) in [
                ("global", self.given.global_photons, &self.global),
                ("caustic", self.given.caustic_photons, &self.caustic),
            ] {
                if let Some(map) = &m.map {
                    self.choices.push(format!(
                        "{name} photons: {} stored from {} emitted in {:.2} s ({}; {:.0}% of the {:.2} s left was the photon pass's share)",
                        map.len(),
                        m.emitted,
                        m.millis / 1e3,
                        if given { "count given, cut by the share if it ran out" } else { "what the share traced" },
                        self.photon_share * 100.0,
                        l
                    ));
                }
            }
            // k grows as sqrt(N) past 200k photons (noise and blur both
            // shrink: the consistency of the estimate), from 50.
            if !self.given.global_lookup {
                if let Some(m) = &self.global.map {
                    let k = (50.0 * (m.len() as f64 / 200_000.0).sqrt())
                        .clamp(50.0, MAX_AUTO_LOOKUP) as usize;
                    self.global_lookup = k;
                    self.choices.push(format!(
                        "global_lookup k = {k}: 50 x sqrt(photons / 200000), in [50, {MAX_AUTO_LOOKUP}]"
                    ));
                }
            }
        }
        let choose = |given: Option<f32>, map: &Option<PhotonMap>, k: usize| match (given, map) {
            (Some(r), _) => (r, "given".to_string()),
            (None, Some(m)) => match density_radius(m, k) {
                Some((r, med)) => (
                    r,
                    format!(
                        "2 x the median {k}-th-neighbour distance {med:.4} over the map's photons"
                    ),
                ),
                None => (
                    fallback,
                    "too few photons: 1/20 of the scene's diagonal".into(),
                ),
            },
            (None, None) => (fallback, "no map: 1/20 of the scene's diagonal".into()),
        };
        let (rg, sg) = choose(self.global_radius, &self.global.map, self.global_lookup);
        let (rc, sc) = choose(self.caustic_radius, &self.caustic.map, self.caustic_lookup);
        self.radius = rg;
        self.caustic_r = rc;
        self.radius_source = (sg, sc);
        self.radiance = None;
        if let (Some(g), true) = (&self.global.map, self.precomputed_fraction > 0.0) {
            if !self.fast_estimate {
                let params = self.params(false);
                let mut fraction = self.precomputed_fraction;
                let mut until = None;
                if let Some(l) = left {
                    // Charge the precomputation to the budget: time a pilot
                    // of its estimates and precompute fewer photons if the
                    // fraction asked for would overrun its share.
                    let per = RadianceMap::time_per_estimate(g, &raw_global, &params, 256);
                    let threads = rayon::current_num_threads().max(1) as f64;
                    let n = raw_global.len() as f64;
                    let share = l * PRECOMPUTE_SHARE;
                    let predicted = n * fraction as f64 * per / threads;
                    if predicted > share {
                        fraction = ((share * threads / (n * per.max(1e-12))) as f32)
                            .clamp(MIN_AUTO_FRACTION.min(fraction), fraction);
                    }
                    self.choices.push(format!(
                        "precomputed_fraction {fraction:.4}: a pilot of 256 irradiance estimates at k = {} took {:.1} us each; {:.0} photons x {:.4} on {threads} threads predicted {predicted:.2} s against the {share:.2} s share ({:.0}% of the {l:.2} s left)",
                        params.k,
                        per * 1e6,
                        n,
                        self.precomputed_fraction,
                        PRECOMPUTE_SHARE * 100.0
                    ));
                    // The pilot runs on one thread while the precomputation
                    // shares the cores with whatever else runs: the share is
                    // also a deadline (photons not reached get no value).
                    until = Some(Instant::now() + std::time::Duration::from_secs_f64(share));
                }
                let rm = RadianceMap::build_until(g, &raw_global, fraction, &params, until);
                log.push(format!(
                    "precomputed irradiance (Christensen 1999): {} radiance photons ({} of the global map), {:.1} MiB, {:.0} ms",
                    rm.len(),
                    rm.share_text(),
                    rm.bytes() as f64 / (1 << 20) as f64,
                    rm.millis
                ));
                self.radiance = Some(rm);
            }
        }
        drop(raw_global);
        if let (Some(d), true, false, true) = (
            self.deadline,
            self.pilot_gather && !self.given.gather_rays,
            self.fast_estimate,
            self.global.map.is_some(),
        ) {
            self.choose_gather_rays(ctx, d);
        }
        // The caustic pass's share from the pilot's evidence (inside
        // irrcache too, from the pass `caustic_share_scale` sized; scenes
        // with media keep the pilot pass).
        if let (Some(d), true, true) = (
            self.deadline,
            self.pilot_caustic && !self.given.caustic_photons,
            ctx.scene.media.is_empty() && self.caustic.map.is_some(),
        ) {
            if self.choose_caustic_share(ctx, seed, d, &mut raw_caustic) {
                crate::cancel::check()?;
                let (rc, sc) = choose(self.caustic_radius, &self.caustic.map, self.caustic_lookup);
                self.caustic_r = rc;
                self.radius_source.1 = sc;
            }
        }
        if self.keep_caustic_photons && self.caustic.map.is_some() {
            self.kept_caustic_photons = raw_caustic;
        } else {
            drop(raw_caustic);
        }
        self.floor = None;
        if let Some(e) = self.target_error {
            self.estimate_floor(ctx, e);
        }
        self.log_maps(&gp, &cp, log);
        self.plans = Some((gp, cp));
        Ok(())
    }

    fn save_preprocess(&self) -> Option<Vec<u8>> {
        let mut w = crate::codec::Writer::default();
        self.write_maps(&mut w);
        Some(w.bytes)
    }

    fn load_preprocess(
        &mut self,
        ctx: &Context,
        bytes: &[u8],
        log: &mut Vec<String>,
    ) -> Result<(), String> {
        let mut r = crate::codec::Reader::new(bytes, "photon maps");
        self.read_maps(ctx, &mut r, log)?;
        r.finish()
    }

    fn report(&self) -> serde_json::Value {
        self.report_json()
    }

    fn li(&self, ctx: &Context, ray: &Ray, sampler: &mut Sampler, stats: &mut Stats) -> Vec3 {
        if !ctx.scene.media.is_empty() {
            return self.with_nearest(|buf| self.li_media(ctx, ray, sampler, stats, buf));
        }
        self.with_nearest(|buf| self.li_with(ctx, ray, sampler, stats, buf, None))
    }

    fn set_deadline(&mut self, deadline: Option<Instant>) {
        self.deadline = deadline;
    }

    fn set_target_error(&mut self, target: Option<f64>) {
        self.target_error = target;
    }

    fn error_floor(&self) -> Option<(f64, String)> {
        self.floor.clone()
    }
}
