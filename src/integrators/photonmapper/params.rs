//! [`PhotonMapper`]'s parameters: the scene's parameter block (see the
//! module's doc comment), which of them the scene gave, the shares and
//! limits a `--time` budget sizes the others by, and the pilot that chooses
//! `gather_rays` from the time left.

use std::time::Instant;

use super::{BuiltMap, PhotonMapper};
use crate::integrators::{check_params, Context, Integrator, Stats};
use crate::photon::estimate::Filter;
use crate::photon::precomputed::DEFAULT_FRACTION;
use crate::sampling::Sampler;
use crate::scene::Properties;

/// Which term of the rendering-equation split to render.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Component {
    /// `all`: the whole image, the sum of the four terms below.
    All,
    /// `direct`: direct light by next-event estimation.
    Direct,
    /// `specular`: everything seen through mirrors and glass.
    Specular,
    /// `caustics`: the caustic map's radiance estimate.
    Caustics,
    /// `indirect`: indirect diffuse light (final gathering of the global map).
    Indirect,
    /// `photons`: white where a stored photon lies next to the first non-specular hit (the seed's
    /// slide 53).
    Photons,
}

impl Component {
    /// The component named by a `component` value, or an error listing the names.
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

/// Which budget-sized parameters the scene gave explicitly.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Given {
    pub(super) global_photons: bool,
    pub(super) caustic_photons: bool,
    pub(super) global_lookup: bool,
    pub(super) gather_rays: bool,
    pub(super) volume_photons: bool,
    pub(super) volume_lookup: bool,
}

/// Default share of the time left at the start of `preprocess` that tracing
/// the surface photons may take under a budget (parameter `photon_share`) (the precomputed irradiance then costs about as
/// much again: 5% + ~10%, the rest renders).
pub(super) const PHOTON_SHARE: f64 = 0.05;
/// Share of the time left at the start of `preprocess` that the
/// precomputed irradiance may take under a budget: its cost is timed on a
/// pilot of estimates and the fraction of photons precomputed is lowered
/// (to at least [`MIN_AUTO_FRACTION`]) if the default would take longer.
pub(super) const PRECOMPUTE_SHARE: f64 = 0.05;
/// Default share of the time left (after the surface maps) that the volume
/// photon pass may take under a budget, on scenes with a scattering medium
/// (parameter `volume_share`). Measured on `scenes/volume-caustic.xml` at
/// 32², 8 and 16 s, 4 seeds (BENCHMARKS.md): against 0.05, 0.15 halves the
/// volume estimate's blur (block error 0.56x and 0.62x) at equal or lower
/// relMSE (0.85x and 1.01x); 0.3 lowers the blur further but loses relMSE
/// to the fewer camera samples.
pub(super) const VOLUME_SHARE: f64 = 0.15;
/// Least precomputed fraction a budget chooses.
pub(super) const MIN_AUTO_FRACTION: f32 = 1.0 / 32.0;
/// Largest k a budget chooses: past it the precomputation (N/4 searches of
/// size k) costs more than the smoother estimate returns (measured:
/// k = 189 at 2.9M photons took a third of a 448 s budget).
pub(super) const MAX_AUTO_LOOKUP: f64 = 100.0;
/// Most photons a budget asks for per map (80 MB of photons).
pub(super) const MAX_AUTO_PHOTONS: usize = 4 << 20;
/// Samples per pixel a budgeted per-pixel gather aims for.
pub(super) const AUTO_SPP: f64 = 256.0;
/// Most gather rays a budget chooses. At equal time (4 s, 32², 2 seeds;
/// BENCHMARKS.md, branch `pmfigures`) 4 rays per camera sample had 0.40x
/// to 0.85x the relMSE of 16 rays on the glass box, the Cornell box, the
/// glass sphere and the glossy caustic, and 1.01x on the glass cube; 1 and
/// 2 rays were within 0.92-1.29x of 4: every camera sample also draws the
/// direct light, the caustic lookup and the pixel footprint anew, so past a
/// few gather rays camera samples are worth more (before: 16, chosen
/// against 64).
pub(super) const MAX_AUTO_GATHER: f64 = 4.0;
/// Fewest gather rays a budget chooses.
pub(super) const MIN_AUTO_GATHER: f64 = 1.0;

impl PhotonMapper {
    /// Build from the `<integrator type="photonmapper">` parameters (see the module's block).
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
                "volume_share",
                "photon_share",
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
        let photon_share = p.float("photon_share", PHOTON_SHARE)?;
        if !(photon_share > 0.0 && photon_share < 1.0) {
            return Err(format!(
                "integrator 'photonmapper': photon_share must be in (0, 1) (a share of the time left), got {photon_share}"
            ));
        }
        let volume_share = p.float("volume_share", VOLUME_SHARE)?;
        if !(volume_share > 0.0 && volume_share < 1.0) {
            return Err(format!(
                "integrator 'photonmapper': volume_share must be in (0, 1) (a share of the time left), got {volume_share}"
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
            caustic_share_scale: 1.0,
            filter,
            fast_estimate: p.boolean("fast_estimate", false)?,
            // -1 is Mitsuba's "unbounded" (scenes written for its `path`
            // set `max_depth` -1 or 65 through a shared `$max_depth`): the
            // longest chain accepted, which the chain's own end (a miss, a
            // non-specular hit, a zero weight) cuts first in any real scene.
            max_depth: if p.integer("max_depth", 16)? == -1 {
                1 << 16
            } else {
                count("max_depth", 16, 1, 1 << 16)? as u32
            },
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
            volume_share,
            photon_share,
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
            gathers: Default::default(),
            deadline: None,
            given: Given {
                global_photons: p.get("global_photons").is_some(),
                caustic_photons: p.get("caustic_photons").is_some(),
                global_lookup: p.get("global_lookup").is_some(),
                gather_rays: p.get("gather_rays").is_some(),
                volume_photons: p.get("volume_photons").is_some(),
                volume_lookup: p.get("volume_lookup").is_some(),
            },
            pilot_gather: true,
            pilot_caustic: true,
            keep_caustic_photons: false,
            kept_caustic_photons: Vec::new(),
            choices: Vec::new(),
            gather_model: None,
            target_error: None,
            floor: None,
        })
    }

    /// Under a budget: choose `gather_rays`. On scenes without media, by
    /// the variance-cost pilot of [`super::gather_choice`]; with media (whose
    /// gathers that pilot does not probe), by time: a pilot of 256 camera
    /// samples at random pixels with the current `gather_rays`, and
    /// `gather_rays` set so that [`AUTO_SPP`] samples per pixel fit in the
    /// time left (in [[`MIN_AUTO_GATHER`], [`MAX_AUTO_GATHER`]]). That rule
    /// takes a sample's cost as proportional to its gather rays, which
    /// leaves out the fixed part of a sample and so errs toward *more* rays
    /// than fit.
    pub(super) fn choose_gather_rays(&mut self, ctx: &Context, deadline: Instant) {
        self.gather_model = None;
        if ctx.scene.media.is_empty() {
            self.choose_gather_rays_by_variance(ctx);
            return;
        }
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
        let g =
            (self.gather_rays as f64 * affordable).clamp(MIN_AUTO_GATHER, MAX_AUTO_GATHER) as u32;
        self.choices.push(format!(
            "gather_rays = {g} (scene with media: by time): a pilot of {n} camera samples took {:.1} us each with {} gather rays; {AUTO_SPP} spp of {npix} pixels on {threads} threads in the {left:.2} s left (at most {MAX_AUTO_GATHER}: more camera samples beat more gather rays at equal time)",
            per_sample * 1e6,
            self.gather_rays
        ));
        self.gather_rays = g;
    }
}
