//! `irrcache`: irradiance caching (Ward, Rubinstein and Clear 1988; the
//! seed, slides 35-48) around another integrator, as Mitsuba 0.6 does it.
//!
//! ```xml
//! <integrator type="irrcache">
//!     <float name="accuracy" value="0.1"/>      <!-- the seed's w > 10 -->
//!     <integer name="sample_rays" value="1000"/>
//!     <integrator type="photonmapper"/>          <!-- or "path" -->
//! </integrator>
//! ```
//!
//! At the first diffuse (Lambertian) surface a camera ray reaches, directly
//! or through mirrors and glass, the outgoing radiance is split as
//! `L = Le + L_direct + L_caustic + rho/pi E_indirect`: direct light by one
//! light sample, caustics from the inner photon mapper's caustic map (with
//! `path` inside, caustics arrive through the records' rays instead), and
//! the indirect irradiance `E_indirect` interpolated from the cache. A
//! record samples the hemisphere with `T x P` strata (`sample_rays` rays,
//! `P ~ pi T`); what each ray brings back comes from the inner integrator:
//! with `photonmapper` inside it is the global photon map's radiance
//! estimate where the ray lands (Jensen's final gather, once per record
//! instead of once per pixel), with `path` inside a path-traced estimate of
//! the radiance leaving the hit, emission excluded. Where a camera ray's
//! first non-specular surface is not Lambertian (glossy metal, plastic),
//! the inner integrator continues the path from that surface (along the
//! branch the mirrors and glass already chose), and the sample counts in
//! `all` (and `records`) but in none of the single terms.
//!
//! The cache is filled before rendering, in a fixed coarse-to-fine order of
//! pixel centres (every 32nd pixel, then every 16th, ... every pixel, then
//! the centres of every pixel's four quarters; each position jittered by up
//! to 1/8 pixel by a fixed hash, so that no fill ray runs exactly along a
//! symmetry line of the image onto an edge of the room), in batches: the batch's new records are computed in parallel against the
//! cache as it stood before the batch, then inserted one by one in pixel
//! order, each only if the records inserted before it do not already cover
//! it. The cache, and the image, are therefore the same for any thread
//! count. While rendering the cache is read-only; a sample point that no
//! record covers uses the records within twice the radius, and failing
//! that a record computed on the spot and not kept (both counted in the
//! report).
//!
//! Parameters (defaults in brackets):
//! - `accuracy` [0.1]: `a`; records with `w > 1/a` are used (the seed's
//!   `w > 10` is `a = 0.1`, `w > 20` is `a = 0.05`).
//! - `sample_rays` [1000]: rays per record (the seed uses 1000 and 5000).
//! - `min_spacing`, `max_spacing` [scene diagonal * 1e-4, / 8]: bounds on a
//!   record's radius of influence `a R`, in world units.
//! - `min_pixel_spacing`, `max_pixel_spacing` [1, 64]: the same bounds in
//!   pixels at the record (its distance along the camera path times the
//!   angle a pixel subtends). The minimum holds at `accuracy` 0.1 and
//!   above; below 0.1 it shrinks with `a` (`min_pixel_spacing a / 0.1`), so
//!   that a finer accuracy keeps refining the cache where the pixel bound
//!   would otherwise fix the record spacing and the interpolation error
//!   with it (the bias floor `converge` showed on the Cornell box). Under
//!   `--time` the minimum is `(a / 0.1)^1.65` pixels within [1, 4] at the
//!   accuracy the budget chose, unless given (a fill the budget cuts short
//!   then spends fewer records along edges).
//! - `gradients` [true]: interpolate with the rotational and translational
//!   gradients of Ward and Heckbert (1992).
//! - `neighbour_clamp` [true]: Křivánek et al.'s neighbour clamping of `R`.
//! - `raw_radius_weights` [true]: where the minimum spacing stretched a
//!   record's `R` (next to edges and corners), interpolate with Ward's
//!   weight from its own harmonic mean distance, so that the edge's value
//!   does not bleed a pixel outward (the stretched `R` still decides which
//!   records qualify; `IrradianceCache::lookup`).
//! - `fill_share` [0.25]: under `--time`, the share of the time left after
//!   the photon pass that the fill may take (the rest renders).
//! - `light_samples` [1]: light samples (shadow rays) per camera sample for
//!   the direct term at the first diffuse surface, stratified over the
//!   light's square of random numbers (`k x k` strata when a square, else
//!   `n x 1`) and averaged. Once the cache is filled, a camera sample is
//!   its ray, one grid lookup and these shadow rays, and the direct light
//!   is most of its noise: more light samples cost less than more camera
//!   samples. Under `--time` it is 2 unless given.
//! - `caustic_lookups` [1]: the probability that a camera sample reads the
//!   inner photon mapper's caustic map, a read weighted by its inverse
//!   (Russian roulette on the term, Arvo and Kirk 1990: the same
//!   expectation, more noise per sample). On caustic scenes the map's
//!   k-nearest search is most of a render sample's instructions (61% on
//!   the Cornell box with a mirror and a glass sphere: BENCHMARKS.md,
//!   branch `irrrender`), while the caustic term is a small part of its
//!   noise, so fewer reads buy more camera samples. 1 reads at every
//!   sample (and draws no random number for it). Under `--time` 0.5
//!   unless given, where the inner photon mapper built a caustic map and
//!   no caustic irradiance was precomputed (`caustic_precomputed_fraction`
//!   0, or its build cut to nothing by its share of the budget).
//! - `caustic_precomputed_fraction` [0; under `--time` 0.25 unless given]:
//!   the share of the caustic photons at which the caustic map's irradiance
//!   is precomputed; a camera sample then reads the nearest precomputed
//!   value whose own estimate covers it instead of the k-nearest search
//!   (`caustic.rs`).
//! - `smoothing` [0; under `--time` 2 unless given]: after the fill, each
//!   record's irradiance becomes the mean of its neighbours' values
//!   extrapolated to it, over those whose Ward error there is below
//!   `smoothing a`, weighted by the linear falloff `1 - eps / (smoothing a)`
//!   (`IrradianceCache::smooth`; at most 2). A record's hemisphere noise is
//!   frozen in the cache, and Ward's weights `1/eps` give the nearest
//!   record nearly all the weight around it; the few rays a budget affords
//!   leave that noise most of the cache's error. 0 keeps the records as
//!   sampled.
//! - `record_error` [0; 0.05 under a budget]: a record whose irradiance has an estimated
//!   relative standard error above this (luminance; from its first
//!   round's strata, each stratum's variance that of its neighbours in
//!   the other half of a checkerboard) gets a second round: 4 new rays at
//!   a time in its noisiest strata, largest variance first, until the
//!   predicted error is below the target or `record_extra` is spent (Ward
//!   and Heckbert 1992's adaptive subdivision of the hemisphere). A
//!   stratum's refinement depends on the other half's rays only, so the
//!   record stays unbiased. 0 keeps one round (the image is then the same
//!   bit for bit).
//! - `record_extra` [1]: the most second-round rays a record gets, as a
//!   share of `sample_rays`.
//! - `max_depth` [16]: the longest chain of mirror and glass bounces a
//!   camera ray follows to its first non-specular surface (as
//!   `photonmapper`'s `max_depth`, and handed to the default inner photon
//!   mapper); -1 (Mitsuba's unbounded, which scenes written for its `path`
//!   pass through a shared `$max_depth`) takes the longest accepted, 65536.
//! - `batch` [true]: render a tile's camera samples together, their camera
//!   rays and then their shadow rays through the accelerator's batch entry
//!   points (the same image bit for bit; `false` renders one sample at a
//!   time, for tests and A/B timing).
//!
//! Under `--time`, the inner photon mapper's `corner_guard` is 3 unless
//! given (record rays that land near an edge continue one bounce), and its
//! caustic pass gets 4x the global pass's share of the photon time.
//! - `component` [all]: `direct`, `caustics`, `indirect` (the cached term
//!   `rho E/pi` alone), `irradiance` (`E/pi`, the indirect light a white
//!   surface would reflect: the seed's slide 34), or `records` (the image
//!   with a red dot at each record, the seed's slides 44, 46 and 48).

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use glam::Vec3;
use serde_json::json;

mod batch;
mod caustic;
mod fill;
mod params;

use super::path::Path;
use super::photonmapper::PhotonMapper;
use super::{light_sample_at, light_sample_with, Context, Integrator, Stats};
use crate::cache::{IrradianceCache, Record};
use crate::geometry::{Hit, Ray};
use crate::photon::trace::uses_tangents;
use crate::sampling::Sampler;
use crate::scene::bsdf;
use crate::scene::light::area_emission_at;
use crate::scene::shape::{surface_interaction_lean, Interaction};
use crate::scene::{Bsdf, Emitter};
use fill::FillReport;
use params::{
    BUDGET_CAUSTIC_LOOKUPS, BUDGET_CAUSTIC_SHARE_SCALE, BUDGET_CORNER_GUARD, BUDGET_LIGHT_SAMPLES,
    BUDGET_RECORD_ERROR, BUDGET_SMOOTHING,
};

/// Which term(s) of the split to render.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Component {
    /// `all`: the whole image.
    All,
    /// `direct`: direct light at the first diffuse surface.
    Direct,
    /// `caustics`: the inner photon mapper's caustic map.
    Caustics,
    /// `indirect`: the cached term `rho E / pi` alone.
    Indirect,
    /// `irradiance`: `E / pi`, what a white surface would reflect (the seed's slide 34).
    Irradiance,
    /// `records`: the image with a red dot at each record (the seed's slides 44-48).
    Records,
}

impl Component {
    fn parse(s: &str) -> Result<Component, String> {
        Ok(match s {
            "all" => Component::All,
            "direct" => Component::Direct,
            "caustics" => Component::Caustics,
            "indirect" => Component::Indirect,
            "irradiance" => Component::Irradiance,
            "records" => Component::Records,
            _ => {
                return Err(format!(
                "integrator 'irrcache': unknown component '{s}'; expected all, direct, caustics, indirect, irradiance or records"
            ))
            }
        })
    }
}

/// The integrator whose estimates fill the records.
enum Inner {
    Path(Path),
    PhotonMapper(Box<PhotonMapper>),
}

impl Inner {
    fn as_integrator(&self) -> &dyn Integrator {
        match self {
            Inner::Path(p) => p,
            Inner::PhotonMapper(p) => p.as_ref(),
        }
    }
}

/// Irradiance caching around `path` or `photonmapper`.
pub struct IrrCache {
    /// `accuracy`: `a`; records with Ward's weight `w > 1/a` are used (Ward et al. 1988).
    pub accuracy: f32,
    /// `sample_rays`: rays per record, over `T x P` hemisphere strata.
    pub sample_rays: u32,
    /// `min_spacing`: lower bound on a record's radius `a R`, world units (`None`: from the scene).
    pub min_spacing: Option<f32>,
    /// `max_spacing`: upper bound on a record's radius `a R`, world units (`None`: from the scene).
    pub max_spacing: Option<f32>,
    /// `min_pixel_spacing`: lower bound on `a R` in pixels at the record.
    pub min_pixel_spacing: f32,
    /// `max_pixel_spacing`: upper bound on `a R` in pixels at the record.
    pub max_pixel_spacing: f32,
    /// `gradients`: interpolate with Ward and Heckbert's (1992) gradients.
    pub gradients: bool,
    /// `neighbour_clamp`: Křivánek et al.'s (2006) neighbour clamping of `R`.
    pub neighbour_clamp: bool,
    /// `raw_radius_weights`: weight stretched records by their own harmonic mean distance.
    pub raw_radius_weights: bool,
    /// `fill_share`: under `--time`, the share of the time left that the fill may take.
    pub fill_share: f64,
    /// `light_samples`: stratified shadow rays per camera sample for the direct term.
    pub light_samples: u32,
    /// `caustic_lookups`: the probability that a camera sample reads the
    /// caustic map (Russian roulette, the read weighted by its inverse).
    pub caustic_lookups: f32,
    /// `caustic_precomputed_fraction` and the precomputed caustic
    /// irradiance (`caustic.rs`).
    caustic: caustic::CausticRead,
    /// `record_error`: the relative standard error of a record's
    /// irradiance (estimated from its strata) above which it gets a second
    /// round of rays (0: none; [`crate::cache::Refine`]).
    pub record_error: f32,
    /// `record_extra`: the most second-round rays a record gets, as a
    /// share of `sample_rays`.
    pub record_extra: f32,
    /// Relative reach of the records' smoothing after the fill (0: none;
    /// [`IrradianceCache::smooth`]).
    pub smoothing: f32,
    /// Render the camera samples in batches (`batch.rs`); `false` one at a
    /// time (for tests and A/B timing).
    pub batch: bool,
    /// `component`: which term of the split to render.
    pub component: Component,
    inner: Inner,
    /// `max_depth`: the longest delta chain a camera ray follows to its
    /// first non-specular vertex.
    max_chain: u32,
    strata: (u32, u32),
    cache: Option<IrradianceCache>,
    /// Radians per pixel at the image centre.
    pixel_angle: f32,
    spacing: (f32, f32),
    seed: u64,
    fill: FillReport,
    relaxed: AtomicU64,
    /// Render lookups a cut-short fill answered with the nearest record.
    nearest: AtomicU64,
    on_the_spot: AtomicU64,
    /// The run's deadline (`--time`) and whether the scene set
    /// `sample_rays` / `accuracy` (else a budget chooses them).
    deadline: Option<Instant>,
    given_rays: bool,
    given_accuracy: bool,
    given_corner_guard: bool,
    given_light_samples: bool,
    given_caustic_lookups: bool,
    given_smoothing: bool,
    given_record_error: bool,
    given_min_pixel_spacing: bool,
    choices: Vec<String>,
}

/// Longest chain of mirror and glass bounces followed to a diffuse surface
/// unless `max_depth` says otherwise (photonmapper's default too).
const MAX_SPECULAR_CHAIN: u32 = 16;

/// Where a camera ray's first non-specular vertex is.
enum First {
    /// A Lambertian surface: the cache applies.
    Diffuse(DiffusePoint),
    /// Another BSDF, reached along `ray` with throughput `beta` after the
    /// delta chain picked up `emitted` (not counting this vertex's own
    /// emission): the inner integrator renders the rest of the path from
    /// `ray`, so the branch taken at glass stays the one that led here.
    Other { ray: Ray, beta: Vec3, emitted: Vec3 },
    /// The path ended (escaped, absorbed) with this radiance.
    Done(Vec3),
}

/// A camera ray's delta chain so far: the ray to trace next, the
/// throughput and emission gathered, the path length from the camera.
struct Chain {
    ray: Ray,
    beta: Vec3,
    emitted: Vec3,
    travelled: f32,
}

impl Chain {
    fn new(ray: Ray) -> Chain {
        Chain {
            ray,
            beta: Vec3::ONE,
            emitted: Vec3::ZERO,
            travelled: 0.0,
        }
    }
}

struct DiffusePoint {
    it: Interaction,
    /// The BSDF's Lambertian reflectance.
    rho: Vec3,
    /// Shading normal on the side the ray arrived from.
    n: Vec3,
    /// The shading and geometric normals the Lambertian BSDF is evaluated
    /// with ([`lambertian_side`]; `None` where that is not known, and the
    /// general BSDF evaluation is used).
    side: Option<(Vec3, Vec3)>,
    /// Path length from the camera (for the pixel footprint).
    travelled: f32,
    beta: Vec3,
    /// Emission picked up on the way (camera-visible emitters).
    emitted: Vec3,
}

impl IrrCache {
    /// The budget's render-time choices (`light_samples`,
    /// `caustic_lookups`), made where the preprocess is built and where it
    /// is loaded, so that `--load-preprocess` under `--time` renders as
    /// the run that saved it.
    fn budget_render_choices(&mut self) {
        if self.deadline.is_some() && !self.given_light_samples {
            self.light_samples = BUDGET_LIGHT_SAMPLES;
            self.choices.push(format!(
                "light_samples {BUDGET_LIGHT_SAMPLES} (shadow rays per camera sample: after the fill the direct light is most of a sample's noise)"
            ));
        }
        if self.deadline.is_some()
            && !self.given_caustic_lookups
            && !self.caustic.precomputed()
            && matches!(&self.inner, Inner::PhotonMapper(pm) if pm.has_caustic_map())
        {
            self.caustic_lookups = BUDGET_CAUSTIC_LOOKUPS;
            self.choices.push(format!(
                "caustic_lookups {BUDGET_CAUSTIC_LOOKUPS} (a camera sample reads the caustic map with this probability, the read weighted by its inverse: the map's search is most of a render sample's cost, the caustic term a small part of its noise)"
            ));
        }
    }

    /// The cache built by `preprocess` (for tests and studies).
    pub fn cache(&self) -> Option<&IrradianceCache> {
        self.cache.as_ref()
    }

    /// Follow a camera ray through delta bounces to its first non-specular
    /// vertex.
    fn first_vertex(
        &self,
        ctx: &Context,
        ray: &Ray,
        sampler: &mut Sampler,
        stats: &mut Stats,
    ) -> First {
        self.chain_from(ctx, Chain::new(*ray), self.max_chain, sampler, stats)
    }

    /// [`Self::first_vertex`] from `chain`, with at most `bounces` more rays.
    fn chain_from(
        &self,
        ctx: &Context,
        mut chain: Chain,
        bounces: u32,
        sampler: &mut Sampler,
        stats: &mut Stats,
    ) -> First {
        for _ in 0..bounces {
            stats.rays += 1;
            let hit = ctx.accel.intersect(&chain.ray);
            if let Some(f) = self.chain_step(ctx, &mut chain, hit.as_ref(), sampler) {
                return f;
            }
        }
        First::Done(chain.emitted)
    }

    /// One vertex of a camera ray's delta chain: where `chain.ray` found
    /// `hit` (`None`: it escaped), the first non-specular vertex, or `None`
    /// with `chain` now along the next ray.
    fn chain_step(
        &self,
        ctx: &Context,
        chain: &mut Chain,
        hit: Option<&Hit>,
        sampler: &mut Sampler,
    ) -> Option<First> {
        let scene = ctx.scene;
        let Some(hit) = hit else {
            return Some(First::Done(
                chain.emitted
                    + chain.beta * ctx.lights.env_radiance(scene, chain.ray.d.normalize()),
            ));
        };
        let ray = chain.ray;
        chain.travelled += hit.t * ray.d.length();
        let si = hit.geom_id as usize;
        let shape = &scene.shapes[si];
        let b = &scene.bsdfs[shape.bsdf];
        // Without the uv solve for the tangents where neither this vertex's
        // BSDF nor anything after reads them (the light samples, the
        // caustic estimate and the records read the point, the normals and
        // the uv; a vertex continued by the inner integrator is recomputed
        // there): the same bits otherwise (`surface_interaction_lean`).
        let it = surface_interaction_lean(shape, si, &ray, hit, uses_tangents(b));
        // (Once: it evaluates the BSDF's texture.)
        let rho = bsdf::lambertian_reflectance(b, &it);
        if rho.is_none() && bsdf::has_smooth(b) {
            return Some(First::Other {
                ray,
                beta: chain.beta,
                emitted: chain.emitted,
            });
        }
        if let Some(e) = shape.emitter {
            if let em @ Emitter::Area { .. } = &scene.emitters[e] {
                chain.emitted += chain.beta * area_emission_at(em, &it);
            }
        }
        if let Some(rho) = rho {
            let n = if it.shading.n.dot(it.wo) >= 0.0 {
                it.shading.n
            } else {
                -it.shading.n
            };
            let side = lambertian_side(b, &it);
            return Some(First::Diffuse(DiffusePoint {
                it,
                rho,
                n,
                side,
                travelled: chain.travelled,
                beta: chain.beta,
                emitted: chain.emitted,
            }));
        }
        let Some(bs) = bsdf::sample(b, &it, sampler.next_1d(), sampler.next_2d()) else {
            return Some(First::Done(chain.emitted));
        };
        chain.beta *= bs.weight;
        if !(chain.beta.max_element() > 0.0) {
            return Some(First::Done(chain.emitted));
        }
        chain.ray = it.point.spawn_ray(bs.wi);
        None
    }

    /// Indirect irradiance at `dp` from the cache (see the module notes for
    /// points the fill did not cover).
    fn indirect_irradiance(
        &self,
        ctx: &Context,
        cache: &IrradianceCache,
        dp: &DiffusePoint,
        sampler: &mut Sampler,
        stats: &mut Stats,
    ) -> Vec3 {
        let x = dp.it.point.p;
        if let Some(l) = cache.lookup(x, dp.n, 1.0, self.gradients) {
            return l.irradiance;
        }
        if let Some(l) = cache.lookup(x, dp.n, 2.0, self.gradients) {
            self.relaxed.fetch_add(1, Ordering::Relaxed);
            return l.irradiance;
        }
        // A fill cut short by the budget leaves gaps: the nearest agreeing
        // record within the largest spacing, so that the render's first
        // pass (which always completes) does not make records on the spot
        // where the fill did not reach (they cost the budget's overrun).
        if self.fill.stopped_at_deadline {
            let reach = self.r_bounds(dp.travelled).1 * self.accuracy * 4.0;
            if let Some(e) = cache.nearest_agreeing(x, dp.n, reach) {
                self.nearest.fetch_add(1, Ordering::Relaxed);
                return e;
            }
        }
        self.on_the_spot.fetch_add(1, Ordering::Relaxed);
        // The key comes from the pixel sample's own stream, so the record
        // is the same whatever thread renders the pixel.
        let key = (1u64 << 63)
            | (sampler.next_1d().to_bits() as u64) << 31
            | sampler.next_1d().to_bits() as u64;
        self.compute_record(ctx, dp, key, stats).0.e
    }

    /// Direct light at a camera ray's first diffuse vertex: the mean of
    /// `light_samples` light samples, their positions on the light
    /// stratified (`k x k` cells of the light's square when `light_samples`
    /// is `k^2`, else `n` columns); each sample is uniform on its own, so
    /// the mean is unbiased as one sample is.
    fn direct(
        &self,
        ctx: &Context,
        dp: &DiffusePoint,
        b: &crate::scene::Bsdf,
        sampler: &mut Sampler,
        stats: &mut Stats,
    ) -> Vec3 {
        let mut sum = Vec3::ZERO;
        self.light_samples_at(ctx, dp, b, sampler, stats, |s| {
            if let Some((shadow, c)) = s {
                if !ctx.accel.occluded(&shadow) {
                    sum += c;
                }
            }
        });
        self.light_mean(sum)
    }

    /// The light samples of [`Self::direct`] before their occlusion test,
    /// in order: `each` gets each sample's shadow ray and unblocked
    /// contribution, or `None` where it adds nothing. Where the point's
    /// Lambertian side is known the BSDF is not evaluated per sample
    /// ([`lambertian_f`] in place of `bsdf::eval`: the same values).
    fn light_samples_at(
        &self,
        ctx: &Context,
        dp: &DiffusePoint,
        b: &crate::scene::Bsdf,
        sampler: &mut Sampler,
        stats: &mut Stats,
        mut each: impl FnMut(Option<(Ray, Vec3)>),
    ) {
        let it = &dp.it;
        let one = |u_choice: f32, u: glam::Vec2, u_extra: f32, stats: &mut Stats| match dp.side {
            Some(side) => light_sample_with(ctx, it, u_choice, u, u_extra, stats, |wi| {
                lambertian_f(it.wo, side, dp.rho, wi)
            }),
            None => light_sample_at(ctx, it, b, u_choice, u, u_extra, stats),
        };
        let n = self.light_samples;
        if n <= 1 {
            let u_choice = sampler.next_1d();
            let u = sampler.next_2d();
            let u_extra = sampler.next_1d();
            each(one(u_choice, u, u_extra, stats));
            return;
        }
        let k = (n as f64).sqrt().round() as u32;
        let (kx, ky) = if k * k == n { (k, k) } else { (n, 1) };
        let cell = |i: u32, u: f32, k: u32| {
            ((i as f32 + u) / k as f32).min(crate::sampling::sequences::ONE_MINUS_EPSILON)
        };
        for i in 0..n {
            let u_choice = sampler.next_1d();
            let u = sampler.next_2d();
            let u_extra = sampler.next_1d();
            let u = glam::Vec2::new(cell(i % kx, u.x, kx), cell(i / kx, u.y, ky));
            each(one(u_choice, u, u_extra, stats));
        }
    }

    /// Light samples per camera sample as [`Self::light_samples_at`] draws
    /// them.
    fn light_sample_count(&self) -> usize {
        self.light_samples.max(1) as usize
    }

    /// The mean of [`Self::direct`] from the sum of its unblocked samples.
    fn light_mean(&self, sum: Vec3) -> Vec3 {
        if self.light_samples <= 1 {
            sum
        } else {
            sum / self.light_samples as f32
        }
    }

    fn shade(&self, ctx: &Context, ray: &Ray, sampler: &mut Sampler, stats: &mut Stats) -> Vec3 {
        let first = self.first_vertex(ctx, ray, sampler, stats);
        let dp = match self.shade_not_diffuse(ctx, first, sampler, stats) {
            Ok(l) => return l,
            Err(dp) => dp,
        };
        if let Some(l) = self.record_dot(&dp) {
            return l;
        }
        let scene = ctx.scene;
        let b = &scene.bsdfs[scene.shapes[dp.it.shape].bsdf];
        let direct = self.direct(ctx, &dp, b, sampler, stats);
        self.shade_diffuse(ctx, &dp, direct, sampler, stats)
    }

    /// What a sample renders whose first vertex is not diffuse (`Ok`), or
    /// that vertex (`Err`; moved once a sample, where a box would allocate
    /// once a sample).
    #[allow(clippy::result_large_err)]
    fn shade_not_diffuse(
        &self,
        ctx: &Context,
        first: First,
        sampler: &mut Sampler,
        stats: &mut Stats,
    ) -> Result<Vec3, DiffusePoint> {
        match first {
            First::Done(l) => Ok(match self.component {
                Component::All | Component::Direct | Component::Records => l,
                _ => Vec3::ZERO,
            }),
            // Not split into terms: counted in `all` (and `records`) only.
            First::Other { ray, beta, emitted } => {
                let l = emitted + beta * self.inner.as_integrator().li(ctx, &ray, sampler, stats);
                Ok(match self.component {
                    Component::All | Component::Records => l,
                    _ => Vec3::ZERO,
                })
            }
            First::Diffuse(dp) => Err(dp),
        }
    }

    /// `component = records`: red where a record lies within a pixel of
    /// `dp` (no light sample drawn).
    fn record_dot(&self, dp: &DiffusePoint) -> Option<Vec3> {
        if self.component == Component::Records {
            if let Some(c) = &self.cache {
                let r = self.pixel_angle * dp.travelled;
                if c.record_within(dp.it.point.p, r) {
                    return Some(Vec3::new(1.0, 0.0, 0.0));
                }
            }
        }
        None
    }

    /// The terms at a first diffuse vertex, given its direct light (the
    /// mean of [`Self::direct`]'s light samples).
    fn shade_diffuse(
        &self,
        ctx: &Context,
        dp: &DiffusePoint,
        direct_light: Vec3,
        sampler: &mut Sampler,
        stats: &mut Stats,
    ) -> Vec3 {
        let scene = ctx.scene;
        let b = &scene.bsdfs[scene.shapes[dp.it.shape].bsdf];
        // Every term is computed whatever the component, so the sample
        // streams, and the terms' sum, match `all` exactly.
        let direct = dp.emitted + dp.beta * direct_light;
        let caustics = match &self.inner {
            Inner::PhotonMapper(pm) => {
                // Russian roulette on the read (`caustic_lookups`): the
                // number is drawn only where it may skip one.
                let q = self.caustic_lookups;
                let rr = q < 1.0 && pm.has_caustic_map();
                if rr && sampler.next_1d() >= q {
                    Vec3::ZERO
                } else {
                    let l = dp.beta * self.caustic.radiance(pm, dp, b);
                    if rr {
                        l / q
                    } else {
                        l
                    }
                }
            }
            Inner::Path(_) => Vec3::ZERO,
        };
        let e = match &self.cache {
            Some(cache)
                if dp.rho.max_element() > 0.0 || self.component == Component::Irradiance =>
            {
                self.indirect_irradiance(ctx, cache, dp, sampler, stats)
            }
            _ => Vec3::ZERO,
        };
        let indirect = dp.beta * dp.rho * e / std::f32::consts::PI;
        match self.component {
            Component::All | Component::Records => direct + caustics + indirect,
            Component::Direct => direct,
            Component::Caustics => caustics,
            Component::Indirect => indirect,
            Component::Irradiance => e / std::f32::consts::PI,
        }
    }
}

impl Integrator for IrrCache {
    fn name(&self) -> &'static str {
        "irrcache"
    }

    fn preprocess(
        &mut self,
        ctx: &Context,
        seed: u64,
        log: &mut Vec<String>,
    ) -> Result<(), String> {
        self.seed = seed;
        let mut caustic_choices = Vec::new();
        match &mut self.inner {
            Inner::Path(p) => p.preprocess(ctx, seed, log)?,
            Inner::PhotonMapper(p) => {
                p.pilot_gather = false;
                if self.deadline.is_some() && !self.given_corner_guard {
                    p.corner_guard = BUDGET_CORNER_GUARD;
                }
                if self.deadline.is_some() {
                    p.caustic_share_scale = BUDGET_CAUSTIC_SHARE_SCALE;
                }
                p.set_deadline(self.deadline);
                self.caustic.before_photons(p, self.deadline.is_some());
                p.preprocess(ctx, seed, log)?;
                self.caustic
                    .build(p, self.deadline, &mut caustic_choices, log);
            }
        }
        let scene = ctx.scene;
        let diag = scene.bounds().extent().length();
        let diag = if diag > 0.0 && diag.is_finite() {
            diag
        } else {
            1.0
        };
        self.spacing = (
            self.min_spacing.unwrap_or(diag * 1e-4),
            self.max_spacing.unwrap_or(diag / 8.0),
        );
        // The angle of one pixel of the whole film: under a crop window the
        // film is the window (`window[2]` its share of the full width), while
        // the camera's field of view spans the full film.
        self.pixel_angle =
            2.0 * scene.camera.tan_half_x * scene.camera.window[2] / scene.film.width.max(1) as f32;
        let reason = if scene.emitters.is_empty() {
            Some("the scene has no emitters")
        } else if matches!(&self.inner, Inner::PhotonMapper(pm) if !pm.has_global_map()) {
            Some("the photon mapper built no global map, so there is no indirect light to cache")
        } else {
            None
        };
        if let Some(r) = reason {
            self.fill.reason = r.to_string();
            log.push(format!("irradiance cache: not built: {r}"));
            return Ok(());
        }
        // The fill's positions (at most its last level's, 4 a pixel: 16 B
        // of sort key and 8 B of position each) and, as a bound, one record
        // a pixel with its octree entry.
        let pixels = scene.film.width as u64 * scene.film.height as u64;
        crate::memory::Need::new()
            .add("fill positions", 4 * pixels, 24)
            .add("records", pixels, std::mem::size_of::<Record>() as u64 + 16)
            .check("the irradiance cache", "lower the resolution")?;
        let t0 = Instant::now();
        self.choices.clear();
        self.choices.append(&mut caustic_choices);
        if matches!(self.inner, Inner::PhotonMapper(_))
            && self.deadline.is_some()
            && !self.given_corner_guard
        {
            self.choices.push(format!(
                "inner corner_guard {BUDGET_CORNER_GUARD} (record rays landing within {BUDGET_CORNER_GUARD} global radii continue one bounce: the photon estimate darkens along edges)"
            ));
        }
        if self.deadline.is_some()
            && matches!(&self.inner, Inner::PhotonMapper(pm) if pm.has_caustic_map())
        {
            self.choices.push(format!(
                "inner caustic pass {BUDGET_CAUSTIC_SHARE_SCALE}x the global pass's share of the photon time (the caustic map is read at every camera sample: its blur is the frozen error on caustic scenes)"
            ));
        }
        self.budget_render_choices();
        if self.deadline.is_some() && !self.given_record_error {
            self.record_error = BUDGET_RECORD_ERROR;
            self.choices.push(format!("record_error {BUDGET_RECORD_ERROR} (a second round of record rays on the strata the other half of the strata says are noisy, up to {}x sample_rays)", self.record_extra));
        }
        let fill_deadline = self.deadline.map(|d| {
            let left = d.saturating_duration_since(t0);
            t0 + left.mul_f64(self.fill_share)
        });
        if let Some(fd) = fill_deadline {
            if !(self.given_rays && self.given_accuracy) {
                self.choose_from_pilot(ctx, fd);
            }
        }
        if self.deadline.is_some() && !self.given_min_pixel_spacing {
            // (Never above the maximum: a scene's `max_pixel_spacing` holds.)
            let rule = params::budget_min_pixel_spacing(self.accuracy as f64) as f32;
            self.min_pixel_spacing = rule.min(self.max_pixel_spacing);
            let capped = if rule > self.max_pixel_spacing {
                format!(
                    ", capped by the scene's max_pixel_spacing {}",
                    self.max_pixel_spacing
                )
            } else {
                String::new()
            };
            self.choices.push(format!(
                "min_pixel_spacing {:.2} ((a / 0.1)^1.65 within [1, 4] at a = {}{capped}: a fill cut short spends fewer records along edges and corners and reaches more of the open surfaces)",
                self.min_pixel_spacing, self.accuracy
            ));
        }
        let mut cache = self.fill(ctx, fill_deadline);
        cache.raw_radius_weights = self.raw_radius_weights;
        cache.freeze();
        if self.deadline.is_some() && !self.given_smoothing {
            self.smoothing = BUDGET_SMOOTHING;
            self.choices.push(format!(
                "smoothing {BUDGET_SMOOTHING} (the records' irradiance averaged over their neighbours within {BUDGET_SMOOTHING}x their reach: the budget's few rays a record leave record noise most of the cache's error)"
            ));
        }
        if self.smoothing > 0.0 {
            let n = cache.smooth(self.smoothing);
            log.push(format!(
                "irradiance cache: records smoothed over their neighbours within {}x their reach ({n:.1} records each on average)",
                self.smoothing
            ));
        }
        crate::cancel::check()?;
        self.fill.millis = t0.elapsed().as_secs_f64() * 1e3;
        self.fill.built = true;
        self.fill.reason = format!(
            "indirect light on Lambertian surfaces, from {} records",
            match self.inner {
                Inner::Path(_) => "path-traced",
                Inner::PhotonMapper(_) => "photon-map final-gather",
            }
        );
        log.push(format!(
            "irradiance cache: {} records ({} computed, {} dropped as covered) over {} film positions, \
             {}x{} strata ({} rays each), a = {} (w > {:.3}), {} ms; gradients {}, neighbour clamping {}",
            cache.len(),
            self.fill.computed,
            self.fill.dropped,
            self.fill.points,
            self.strata.0,
            self.strata.1,
            self.strata.0 * self.strata.1,
            self.accuracy,
            1.0 / self.accuracy,
            self.fill.millis.round(),
            if self.gradients { "on" } else { "off" },
            if self.neighbour_clamp { "on" } else { "off" },
        ));
        if self.record_error > 0.0 {
            log.push(
                self.fill
                    .second_round_line(self.record_error, self.record_extra),
            );
        }
        if self.fill.stopped_at_deadline {
            log.push(format!(
                "irradiance cache: the fill stopped at its share of the time budget after {} of {} film positions",
                self.fill.visited, self.fill.points
            ));
        }
        for c in &self.choices {
            log.push(format!("irrcache budget: {c}"));
        }
        self.cache = Some(cache);
        Ok(())
    }

    fn li(&self, ctx: &Context, ray: &Ray, sampler: &mut Sampler, stats: &mut Stats) -> Vec3 {
        self.shade(ctx, ray, sampler, stats)
    }

    /// With `batch` on, a tile's samples go to [`IrrCache::shade_batch`].
    fn batches(&self) -> bool {
        self.batch
    }

    fn li_batch(
        &self,
        ctx: &Context,
        rays: &[Ray],
        samplers: &[Sampler],
        out: &mut [Vec3],
        stats: &mut Stats,
    ) -> bool {
        if !self.batch {
            return false;
        }
        self.shade_batch(ctx, rays, samplers, out, stats);
        true
    }

    /// The inner photon maps (if any), the fill's figures and the cache with
    /// its octree.
    fn save_preprocess(&self) -> Option<Vec<u8>> {
        let mut w = crate::codec::Writer::default();
        match &self.inner {
            Inner::Path(_) => w.u8(0),
            Inner::PhotonMapper(p) => {
                w.u8(1);
                p.write_maps(&mut w);
            }
        }
        w.u64(self.seed);
        w.f32(self.spacing.0);
        w.f32(self.spacing.1);
        w.f32(self.pixel_angle);
        let f = &self.fill;
        for v in [f.points, f.computed, f.dropped] {
            w.u64(v);
        }
        w.f64(f.millis);
        w.bool(f.built);
        // A fill the budget cut short is read with the nearest-record
        // fallback (see `indirect_irradiance`), loaded as well as built.
        w.bool(f.stopped_at_deadline);
        w.u64(f.visited);
        w.str(&f.reason);
        w.bool(self.cache.is_some());
        if let Some(c) = &self.cache {
            c.write(&mut w);
        }
        self.caustic.write(&mut w);
        Some(w.bytes)
    }

    fn load_preprocess(
        &mut self,
        ctx: &Context,
        bytes: &[u8],
        log: &mut Vec<String>,
    ) -> Result<(), String> {
        let mut r = crate::codec::Reader::new(bytes, "irradiance cache");
        match (r.u8()?, &mut self.inner) {
            (0, Inner::Path(_)) => {}
            (1, Inner::PhotonMapper(p)) => p.read_maps(ctx, &mut r, log)?,
            _ => return Err("saved for another inner integrator".into()),
        }
        self.seed = r.u64()?;
        self.spacing = (r.f32()?, r.f32()?);
        self.pixel_angle = r.f32()?;
        self.fill.points = r.u64()?;
        self.fill.computed = r.u64()?;
        self.fill.dropped = r.u64()?;
        self.fill.millis = r.f64()?;
        self.fill.built = r.bool()?;
        self.fill.stopped_at_deadline = r.bool()?;
        self.fill.visited = r.u64()?;
        self.fill.reason = r.str()?;
        self.cache = if r.bool()? {
            let mut c = IrradianceCache::read(&mut r)?;
            c.raw_radius_weights = self.raw_radius_weights;
            Some(c)
        } else {
            None
        };
        self.caustic.read(&mut r, log)?;
        r.finish()?;
        // (Where the saved run built a cache: its preprocess stopped
        // before its choices otherwise.)
        if self.fill.built {
            self.choices.clear();
            self.budget_render_choices();
        }
        log.push(format!(
            "irradiance cache: {} records loaded (filled in {} ms when saved)",
            self.cache.as_ref().map_or(0, |c| c.len()),
            self.fill.millis.round()
        ));
        Ok(())
    }

    fn set_deadline(&mut self, deadline: Option<Instant>) {
        self.deadline = deadline;
    }

    fn set_target_error(&mut self, target: Option<f64>) {
        if let Inner::PhotonMapper(p) = &mut self.inner {
            p.set_target_error(target);
        }
    }

    /// The inner photon mapper's floor (its caustic map, read at the first
    /// surface here too); the cache's interpolation error is not estimated.
    fn error_floor(&self) -> Option<(f64, String)> {
        match &self.inner {
            Inner::PhotonMapper(p) => p.error_floor().map(|(f, s)| {
                (
                    f,
                    format!("{s}; the cache's interpolation error not estimated"),
                )
            }),
            Inner::Path(_) => Some((
                0.0,
                "path-traced records: the cache's interpolation error not estimated".into(),
            )),
        }
    }

    fn report(&self) -> serde_json::Value {
        let c = self.cache.as_ref();
        let inner = self.inner.as_integrator().report();
        json!({
            "integrator": "irrcache",
            // The inner photon maps, where `--report` readers look for them.
            "maps": inner.get("maps").cloned().unwrap_or(serde_json::Value::Null),
            "inner": inner,
            "cache": {
                "built": self.fill.built,
                "reason": self.fill.reason,
                "records": c.map_or(0, |c| c.len()),
                "octree_nodes": c.map_or(0, |c| c.node_count()),
                "grid_entries": c.map_or(0, |c| c.grid_entries()),
                "computed": self.fill.computed,
                "dropped": self.fill.dropped,
                "fill_points": self.fill.points,
                "fill_rays": self.fill.stats.rays,
                "fill_millis": self.fill.millis,
                "fill_visited": self.fill.visited,
                "fill_stopped_at_deadline": self.fill.stopped_at_deadline,
                "budget_choices": self.choices,
                "strata": [self.strata.0, self.strata.1],
                "accuracy": self.accuracy,
                "gradients": self.gradients,
                "neighbour_clamp": self.neighbour_clamp,
                "raw_radius_weights": self.raw_radius_weights,
                "light_samples": self.light_samples,
                "caustic_lookups": self.caustic_lookups,
                "smoothing": self.smoothing,
                "record_error": self.record_error,
                "record_extra": self.record_extra,
                "second_round_rays": self.fill.extra_rays,
                "refined_records": self.fill.refined,
                "record_rel_se_quartiles": quartiles(self.fill.rel_se.iter().copied()),
                "record_rel_se_after_quartiles": quartiles(self.fill.rel_se_after.iter().copied()),
                "min_pixel_spacing": self.min_pixel_spacing,
                "r_quartiles": c.map_or(vec![], |c| quartiles(c.records().iter().map(|r| r.r))),
                "r_raw_quartiles": c.map_or(vec![], |c| quartiles(c.records().iter().map(|r| r.r_raw))),
                "render_relaxed_lookups": self.relaxed.load(Ordering::Relaxed),
                "render_nearest_record_lookups": self.nearest.load(Ordering::Relaxed),
                "render_records_on_the_spot": self.on_the_spot.load(Ordering::Relaxed),
            },
            "caustic_read": self.caustic.report(),
        })
    }
}

/// The shading and geometric normals a Lambertian BSDF `b` (one whose
/// [`bsdf::lambertian_reflectance`] is `Some`) is evaluated with at `it`:
/// negated where `twosided` shows its back ([`bsdf::TwoSided::resolve`]);
/// `None` for any other BSDF (the caustic estimate then evaluates `b`).
fn lambertian_side(b: &Bsdf, it: &Interaction) -> Option<(Vec3, Vec3)> {
    match b {
        Bsdf::Diffuse(_) => Some((it.shading.n, it.point.n)),
        Bsdf::TwoSided(t) => match t.resolve(it) {
            Some((Bsdf::Diffuse(_), it2)) => Some((it2.shading.n, it2.point.n)),
            _ => None,
        },
        Bsdf::Mask(m) => lambertian_side(&m.nested, it),
        _ => None,
    }
}

/// `bsdf::eval` of a `diffuse` BSDF of reflectance `rho` seen from the side
/// `(n_s, n_g)`: the local cosines' signs (the shading frame's sides alone,
/// as Mitsuba 3's: `bsdf` module "Sides"), then `rho (1/pi wi.n_s)` (as
/// `Diffuse::eval` computes it).
#[inline]
fn lambertian_f(wo: Vec3, (n_s, _): (Vec3, Vec3), rho: Vec3, wi: Vec3) -> Vec3 {
    let wo_z = wo.dot(n_s);
    let wi_z = wi.dot(n_s);
    if wo_z > 0.0 && wi_z > 0.0 {
        rho * (std::f32::consts::FRAC_1_PI * wi_z)
    } else {
        Vec3::ZERO
    }
}

/// Minimum, quartiles and maximum of `v` (empty for no values).
fn quartiles(v: impl Iterator<Item = f32>) -> Vec<f32> {
    let mut v: Vec<f32> = v.collect();
    if v.is_empty() {
        return v;
    }
    v.sort_by(f32::total_cmp);
    let n = v.len() - 1;
    [0, n / 4, n / 2, 3 * n / 4, n]
        .iter()
        .map(|&i| v[i])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Frame, SurfacePoint};
    use crate::sampling::mix64;
    use crate::scene::bsdf::TwoSided;
    use glam::Vec2;

    /// A unit vector from two hashes (uniform enough for a test).
    fn unit(h: u64) -> Vec3 {
        let u = |b: u64| (b >> 40) as f32 / (1u64 << 24) as f32;
        let z = 2.0 * u(h) - 1.0;
        let phi = std::f32::consts::TAU * u(mix64(h));
        let r = (1.0 - z * z).max(0.0).sqrt();
        Vec3::new(r * phi.cos(), r * phi.sin(), z)
    }

    /// Exact (bits): `lambertian_f` with the side and reflectance of
    /// `lambertian_side` / `lambertian_reflectance` is `bsdf::eval` for
    /// `diffuse` and `twosided` of one and of two `diffuse`s, over 20k
    /// random interactions (shading normal tilted
    /// off the geometric one, `wo` and `wi` anywhere on the sphere, so
    /// every branch of the sign tests is taken), so
    /// `light_sample_with` of it is `light_sample_at`.
    #[test]
    fn lambertian_light_sample_is_the_general_one() {
        let front = Bsdf::diffuse(Vec3::new(0.7, 0.4, 0.2));
        let back = Bsdf::diffuse(Vec3::new(0.1, 0.5, 0.9));
        let bsdfs = [
            front.clone(),
            Bsdf::TwoSided(TwoSided {
                front: Box::new(front.clone()),
                back: None,
            }),
            Bsdf::TwoSided(TwoSided {
                front: Box::new(front.clone()),
                back: Some(Box::new(back)),
            }),
        ];
        let (mut nonzero, mut zero) = (0, 0);
        for i in 0..20_000u64 {
            let h = mix64(i);
            let ng = unit(h);
            let ns = (ng + 0.3 * unit(mix64(h ^ 1))).normalize();
            let it = Interaction {
                point: SurfacePoint {
                    p: Vec3::ZERO,
                    p_error: Vec3::ZERO,
                    n: ng,
                },
                shading: Frame::from_normal(ns),
                uv: Vec2::new(0.25, 0.75),
                dp_du: Vec3::X,
                dp_dv: Vec3::Y,
                wo: unit(mix64(h ^ 2)),
                shape: 0,
                prim: 0,
                bary: Vec2::ZERO,
            };
            let wi = unit(mix64(h ^ 3));
            for b in &bsdfs {
                let side = lambertian_side(b, &it).expect("a Lambertian BSDF");
                let rho = bsdf::lambertian_reflectance(b, &it).expect("a Lambertian BSDF");
                let f = lambertian_f(it.wo, side, rho, wi);
                let g = bsdf::eval(b, &it, wi);
                assert_eq!(
                    f.to_array().map(f32::to_bits),
                    g.to_array().map(f32::to_bits),
                    "{b:?} at {it:?}, wi {wi}"
                );
                if g == Vec3::ZERO {
                    zero += 1;
                } else {
                    nonzero += 1;
                }
            }
        }
        // Both outcomes are exercised (about a quarter of the pairs are lit).
        assert!(nonzero > 5000 && zero > 5000, "{nonzero} {zero}");
    }
}
