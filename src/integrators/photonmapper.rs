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
//!   50000): photons *stored* in each map;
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
//! - `gather_rays` (default 64);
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
//! (default 200000), `volume_lookup` (default 50), `volume_radius` (default
//! from the photon density) and `volume_step` (default the volume radius).
//! A scene without media builds no volume map and runs none of that code.

use std::sync::atomic::Ordering::Relaxed;
use std::time::Instant;

use glam::Vec3;

mod floor;
mod maps;

use super::{check_params, Context, Integrator, Stats};
use crate::geometry::Ray;
use crate::photon::estimate::{density_radius, radiance_estimate, EstimateParams, Filter};
use crate::photon::kdtree::{Nearest, PhotonMap};
use crate::photon::photon::Photon;
use crate::photon::precomputed::{RadianceMap, DEFAULT_FRACTION};
use crate::photon::trace::{
    specular_shapes, trace_photons_until, MapKind, PassOptions, PhotonPass,
};
use crate::sampling::Sampler;
use crate::scene::light::area_emission;
use crate::scene::shape::{surface_interaction, Interaction};
use crate::scene::{bsdf, Emitter, Geometry, Properties, Scene};

pub mod volume;
pub use volume::plan_volume;

/// Whether a map is built, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct MapPlan {
    pub build: bool,
    pub reason: String,
}

/// Decide which maps the scene needs (the users' "leave out what a scene
/// does not need").
pub fn plan_maps(scene: &Scene, global: usize, caustic: usize) -> (MapPlan, MapPlan) {
    let no = |r: &str| MapPlan {
        build: false,
        reason: r.to_string(),
    };
    if scene.emitters.is_empty() {
        let r = "the scene has no emitters: no photon pass";
        return (no(r), no(r));
    }
    let smooth: Vec<usize> = (0..scene.shapes.len())
        .filter(|&i| bsdf::has_smooth(&scene.bsdfs[scene.shapes[i].bsdf]))
        .collect();
    let specular = specular_shapes(scene);
    let caustic_plan = if caustic == 0 {
        no("caustic_photons = 0")
    } else if specular.is_empty() {
        no("no shape has a purely specular BSDF (mirror or glass), so no caustic paths (L S+ D) exist")
    } else if smooth.is_empty() {
        no("no shape has a non-specular BSDF to receive caustics")
    } else {
        MapPlan {
            build: true,
            reason: format!("{} specular shape(s) can focus light", specular.len()),
        }
    };
    // Indirect light needs light to leave one surface and reach another
    // non-specular one (or a concave one to reach itself).
    let single_convex = scene.shapes.len() == 1
        && match &scene.shapes[0].geometry {
            Geometry::Sphere { .. } => !scene.shapes[0].flip_normals,
            Geometry::Mesh(m) => is_planar(m),
            // An open tube sees its own inside; instances: not analysed.
            Geometry::Cylinder(_) | Geometry::Instance(_) => false,
        };
    let global_plan = if global == 0 {
        no("global_photons = 0")
    } else if smooth.is_empty() {
        no("no shape has a non-specular BSDF: nothing stores photons")
    } else if single_convex {
        no("the only shape is convex (a plane or a sphere seen from outside): it receives no indirect light")
    } else {
        MapPlan {
            build: true,
            reason: format!(
                "{} non-specular shape(s) receive indirect light",
                smooth.len()
            ),
        }
    };
    (global_plan, caustic_plan)
}

fn is_planar(m: &crate::scene::TriangleMesh) -> bool {
    let mut n0: Option<Vec3> = None;
    for i in 0..m.indices.len() {
        let [a, b, c] = crate::scene::shape::triangle(m, i);
        let n = (b - a).cross(c - a).normalize_or_zero();
        match n0 {
            None => n0 = Some(n),
            Some(m0) if (m0 - n).length() > 1e-4 || (a - m.positions[0]).dot(m0).abs() > 1e-4 => {
                return false
            }
            _ => {}
        }
    }
    true
}

/// Which term of the rendering-equation split to render.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Component {
    All,
    Direct,
    Specular,
    Caustics,
    Indirect,
    Photons,
}

impl Component {
    pub fn parse(s: &str) -> Result<Component, String> {
        Ok(match s {
            "all" => Component::All,
            "direct" => Component::Direct,
            "specular" => Component::Specular,
            "caustics" => Component::Caustics,
            "indirect" => Component::Indirect,
            "photons" => Component::Photons,
            _ => {
                return Err(format!(
                    "integrator 'photonmapper': unknown component '{s}'; expected all, direct, specular, caustics, indirect or photons"
                ))
            }
        })
    }
}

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
    pub global_photons: usize,
    pub caustic_photons: usize,
    pub global_lookup: usize,
    pub caustic_lookup: usize,
    /// `None`: derived from the photon density in `preprocess`.
    pub global_radius: Option<f32>,
    /// `None`: derived from the photon density in `preprocess`.
    pub caustic_radius: Option<f32>,
    pub gather_rays: u32,
    pub precomputed_fraction: f32,
    pub corner_guard: f32,
    pub filter: Filter,
    pub fast_estimate: bool,
    pub max_depth: u32,
    pub targeting: bool,
    pub component: Component,
    /// Photons stored in the volume map (scenes with media only).
    pub volume_photons: usize,
    pub volume_lookup: usize,
    /// `None`: derived from the volume photon density.
    pub volume_radius: Option<f32>,
    /// `None`: the volume radius.
    pub volume_step: Option<f32>,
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
    /// The run's deadline (`--time`), and which parameters the scene set
    /// (the others are chosen from the budget and a pilot).
    deadline: Option<Instant>,
    given: Given,
    /// Whether the per-pixel gather's cost decides `gather_rays` (off inside
    /// `irrcache`, which gathers per record).
    pub(crate) pilot_gather: bool,
    /// What the budget chose, and from what evidence.
    choices: Vec<String>,
    /// `--target-error`, and the error floor the pilot estimated for it.
    target_error: Option<f64>,
    floor: Option<(f64, String)>,
}

/// Which budget-sized parameters the scene gave explicitly.
#[derive(Clone, Copy, Debug, Default)]
struct Given {
    global_photons: bool,
    caustic_photons: bool,
    global_lookup: bool,
    gather_rays: bool,
}

/// Share of the time left at the start of `preprocess` that tracing photons
/// may take under a budget (the precomputed irradiance then costs about as
/// much again: 5% + ~10%, the rest renders).
const PHOTON_SHARE: f64 = 0.05;
/// Share of the time left at the start of `preprocess` that the
/// precomputed irradiance may take under a budget: its cost is timed on a
/// pilot of estimates and the fraction of photons precomputed is lowered
/// (to at least [`MIN_AUTO_FRACTION`]) if the default would take longer.
const PRECOMPUTE_SHARE: f64 = 0.05;
/// Least precomputed fraction a budget chooses.
const MIN_AUTO_FRACTION: f32 = 1.0 / 32.0;
/// Largest k a budget chooses: past it the precomputation (N/4 searches of
/// size k) costs more than the smoother estimate returns (measured:
/// k = 189 at 2.9M photons took a third of a 448 s budget).
const MAX_AUTO_LOOKUP: f64 = 100.0;
/// Most photons a budget asks for per map (80 MB of photons).
const MAX_AUTO_PHOTONS: usize = 4 << 20;
/// Samples per pixel a budgeted per-pixel gather aims for.
const AUTO_SPP: f64 = 16.0;

impl PhotonMapper {
    pub fn from_props(p: &Properties) -> Result<PhotonMapper, String> {
        check_params(
            "photonmapper",
            p,
            &[
                "global_photons",
                "caustic_photons",
                "global_lookup",
                "caustic_lookup",
                "max_radius",
                "global_radius",
                "caustic_radius",
                "gather_rays",
                "precomputed_fraction",
                "corner_guard",
                "filter",
                "fast_estimate",
                "max_depth",
                "targeting",
                "component",
                "volume_photons",
                "volume_lookup",
                "volume_radius",
                "volume_step",
            ],
        )?;
        let count = |name: &str, d: i64, lo: i64, hi: i64| -> Result<i64, String> {
            let v = p.integer(name, d)?;
            if !(lo..=hi).contains(&v) {
                return Err(format!(
                    "integrator 'photonmapper': {name} must be in {lo}..={hi}, got {v}"
                ));
            }
            Ok(v)
        };
        let radius = |name: &str| -> Result<Option<f32>, String> {
            match p.get(name) {
                None => Ok(None),
                Some(_) => {
                    let r = p.float(name, 0.0)? as f32;
                    if !(r > 0.0 && r.is_finite()) {
                        return Err(format!(
                            "integrator 'photonmapper': {name} must be positive and finite, got {r}"
                        ));
                    }
                    Ok(Some(r))
                }
            }
        };
        let max_radius = radius("max_radius")?;
        let global_radius = radius("global_radius")?.or(max_radius);
        let caustic_radius = radius("caustic_radius")?.or(max_radius.map(|r| r * 0.5));
        let fraction = p.float("precomputed_fraction", DEFAULT_FRACTION as f64)? as f32;
        if !(0.0..=1.0).contains(&fraction) {
            return Err(format!(
                "integrator 'photonmapper': precomputed_fraction must be in [0, 1], got {fraction}"
            ));
        }
        let corner_guard = p.float("corner_guard", 0.0)? as f32;
        if !(0.0..=1e3).contains(&corner_guard) {
            return Err(format!(
                "integrator 'photonmapper': corner_guard must be in [0, 1000] (global radii), got {corner_guard}"
            ));
        }
        let filter = match p.get("filter") {
            None => Filter::Box,
            Some(crate::scene::Value::String(s)) => Filter::parse(s)?,
            Some(v) => {
                return Err(format!(
                    "parameter 'filter' should be a string, found {v:?}"
                ))
            }
        };
        Ok(PhotonMapper {
            global_photons: count("global_photons", 200_000, 0, 1 << 28)? as usize,
            caustic_photons: count("caustic_photons", 50_000, 0, 1 << 28)? as usize,
            global_lookup: count("global_lookup", 50, 1, 100_000)? as usize,
            caustic_lookup: count("caustic_lookup", 50, 1, 100_000)? as usize,
            global_radius,
            caustic_radius,
            gather_rays: count("gather_rays", 64, 1, 1 << 16)? as u32,
            precomputed_fraction: fraction,
            corner_guard,
            filter,
            fast_estimate: p.boolean("fast_estimate", false)?,
            max_depth: count("max_depth", 16, 1, 1 << 16)? as u32,
            targeting: p.boolean("targeting", true)?,
            component: match p.get("component") {
                None => Component::All,
                Some(crate::scene::Value::String(s)) => Component::parse(s)?,
                Some(v) => {
                    return Err(format!(
                        "parameter 'component' should be a string, found {v:?}"
                    ))
                }
            },
            volume_photons: count("volume_photons", 200_000, 0, 1 << 28)? as usize,
            volume_lookup: count("volume_lookup", 50, 1, 100_000)? as usize,
            volume_radius: radius("volume_radius")?,
            volume_step: radius("volume_step")?,
            volume: Default::default(),
            global: BuiltMap::default(),
            caustic: BuiltMap::default(),
            plans: None,
            radius: 0.0,
            caustic_r: 0.0,
            radius_source: Default::default(),
            radiance: None,
            fallbacks: Default::default(),
            guarded_hits: Default::default(),
            deadline: None,
            given: Given {
                global_photons: p.get("global_photons").is_some(),
                caustic_photons: p.get("caustic_photons").is_some(),
                global_lookup: p.get("global_lookup").is_some(),
                gather_rays: p.get("gather_rays").is_some(),
            },
            pilot_gather: true,
            choices: Vec::new(),
            target_error: None,
            floor: None,
        })
    }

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
        let photons: Vec<Photon> = pass
            .photons
            .iter()
            .map(|p| Photon::new(p.position, p.power, p.direction))
            .collect();
        let map = PhotonMap::build(photons);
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

    /// Under a budget: time a pilot of 256 camera samples at random pixels
    /// with the current `gather_rays`, and set `gather_rays` so that
    /// [`AUTO_SPP`] samples per pixel fit in the time left (in [4, 256];
    /// the cost of a sample is taken as proportional to its gather rays,
    /// which overstates the camera ray's share and errs toward fewer rays).
    fn choose_gather_rays(&mut self, ctx: &Context, deadline: Instant) {
        let film = &ctx.scene.film;
        let npix = film.width as f64 * film.height as f64;
        let n = 256u64;
        let t = Instant::now();
        let mut stats = Stats::default();
        (0..n).for_each(|i| {
            let mut s = Sampler::new(0x9170_7000, i, 0);
            let u = s.next_2d();
            let ray = ctx.scene.camera.generate_ray(u.x, u.y);
            let _ = self.li(ctx, &ray, &mut s, &mut stats);
        });
        let per_sample = t.elapsed().as_secs_f64() / n as f64;
        let threads = rayon::current_num_threads().max(1) as f64;
        let left = deadline
            .saturating_duration_since(Instant::now())
            .as_secs_f64();
        let affordable = left * threads / (AUTO_SPP * npix * per_sample.max(1e-9));
        let g = (self.gather_rays as f64 * affordable).clamp(4.0, 256.0) as u32;
        self.choices.push(format!(
            "gather_rays = {g}: a pilot of {n} camera samples took {:.1} us each with {} gather rays; {AUTO_SPP} spp of {npix} pixels on {threads} threads in the {left:.2} s left",
            per_sample * 1e6,
            self.gather_rays
        ));
        self.gather_rays = g;
    }

    /// The global photon map built by `preprocess`.
    pub fn global_map(&self) -> Option<&PhotonMap> {
        self.global.map.as_ref()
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

    /// Direct light at `it` by one light sample (no MIS: the BSDF-sampled
    /// side of this integrator is the gather, which skips emission).
    fn direct(
        &self,
        ctx: &Context,
        it: &Interaction,
        b: &crate::scene::Bsdf,
        s: &mut Sampler,
        stats: &mut Stats,
    ) -> Vec3 {
        super::direct_light(ctx, it, b, s, stats)
    }

    /// Radiance from the global map seen along a gather ray: follows delta
    /// lobes (up to 4) to the first non-specular surface and reads the map
    /// there; emission and the environment are skipped (direct light and
    /// caustics at the gather origin come from the other terms).
    fn gather_lookup(
        &self,
        ctx: &Context,
        ray: Ray,
        s: &mut Sampler,
        stats: &mut Stats,
        buf: &mut Nearest,
    ) -> Vec3 {
        self.gather_radiance(ctx, ray, s, stats, buf).0
    }

    /// [`Self::gather_lookup`] with the distance to the ray's first hit
    /// (infinite on a miss), for the irradiance cache's records.
    pub(crate) fn gather_radiance(
        &self,
        ctx: &Context,
        ray: Ray,
        s: &mut Sampler,
        stats: &mut Stats,
        buf: &mut Nearest,
    ) -> (Vec3, f32) {
        self.gather_radiance_guarded(ctx, ray, s, stats, buf, self.corner_guard > 0.0)
    }

    /// The radiance leaving `it` toward `it.wo` as the global map gives it:
    /// the nearest agreeing radiance photon's `rho E / pi` on a Lambertian
    /// surface (Christensen), else (other BSDFs, no radiance photon near)
    /// the full k-nearest estimate.
    fn map_radiance(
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
                if let Some(e) = rm.lookup(it.point.p, n, p.max_dist2, half, buf) {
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
        let mut l = super::direct_light(ctx, it, b, s, stats);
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

    /// Whether pass 1 built a global map.
    pub(crate) fn has_global_map(&self) -> bool {
        self.global.map.is_some()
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
            left.map(|l| start + std::time::Duration::from_secs_f64(l * PHOTON_SHARE * frac))
        };
        let (g_share, c_share) = match (gp.build, cp.build) {
            (true, true) => (share(0.5), share(0.5)),
            _ => (share(1.0), share(1.0)),
        };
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
        if cp.build {
            self.caustic = Self::build_map(
                ctx,
                &PassOptions {
                    kind: MapKind::Caustic,
                    target: auto_target(self.given.caustic_photons, self.caustic_photons),
                    seed,
                    targeting: self.targeting,
                    max_depth: 64,
                },
                c_share.map(|d| d + g_share.map_or(Default::default(), |g| g - start)),
            )
            .0;
            crate::cancel::check()?;
        }
        // Media: the volume map (nothing at all on scenes without media).
        let vol_deadline = self.deadline.map(|d| {
            let now = Instant::now();
            now + d.saturating_duration_since(now).mul_f64(PHOTON_SHARE)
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
                        PHOTON_SHARE * 100.0,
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
                    "precomputed irradiance (Christensen 1999): {} radiance photons (1 in {} of the global map), {:.1} MiB, {:.0} ms",
                    rm.len(),
                    (1.0 / rm.fraction).round(),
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
        self.with_nearest(|buf| self.li_with(ctx, ray, sampler, stats, buf))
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

impl PhotonMapper {
    fn li_with(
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
                            g += bs.weight * self.gather_lookup(ctx, r, sampler, stats, buf);
                        }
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
    fn photon_dot(&self, it: &Interaction, buf: &mut Nearest) -> Vec3 {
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
