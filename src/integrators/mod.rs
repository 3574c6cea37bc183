//! Integrators: estimators of the radiance arriving along a camera ray, one
//! file per method. Each is built from the scene's `<integrator>` element.

pub mod aov;
pub mod depth;
pub mod direct;
pub mod irrcache;
pub mod moment;
pub mod path;
pub mod photonmapper;
pub mod sppm;
pub mod volpath;
pub mod wavefront;

use glam::Vec3;

use crate::geometry::Ray;
use crate::sampling::Sampler;
use crate::scene::IntegratorSpec;

pub use crate::context::Context;

/// Counters that a render reports; each worker keeps its own and they are
/// summed at the end, so the totals do not depend on the thread count.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Closest-hit rays traced (camera rays included).
    pub rays: u64,
    /// Shadow (occlusion) rays traced.
    pub shadow_rays: u64,
    /// Light samples skipped at the source because a density or distance was
    /// zero or not finite (a shading point on the light, a degenerate
    /// emitter): each would otherwise have divided by zero.
    pub guarded: u64,
    /// Sample values that still came out NaN or infinite and were dropped
    /// by the film. Nonzero means a bug upstream; reported, never hidden.
    pub nonfinite: u64,
    /// Paths cut at the safety depth (only in closed, lossless scenes).
    pub truncated: u64,
}

impl Stats {
    /// Add `o`'s counts to these.
    pub fn merge(&mut self, o: &Stats) {
        self.rays += o.rays;
        self.shadow_rays += o.shadow_rays;
        self.guarded += o.guarded;
        self.nonfinite += o.nonfinite;
        self.truncated += o.truncated;
    }
}

/// A radiance estimator.
pub trait Integrator: Send + Sync {
    /// The `type` name in the scene file.
    fn name(&self) -> &'static str;

    /// One sample of the radiance arriving at the camera along `ray`.
    fn li(&self, ctx: &Context, ray: &Ray, sampler: &mut Sampler, stats: &mut Stats) -> Vec3;

    /// Names of the extra film channels this integrator writes after R, G,
    /// B (Mitsuba's `aov_names`), in [`Integrator::li_aovs`]'s order.
    fn aov_names(&self) -> Vec<String> {
        Vec::new()
    }

    /// One sample, as [`Integrator::li`], also writing the extra channels
    /// into `aovs` (`aov_names().len()` values).
    fn li_aovs(
        &self,
        ctx: &Context,
        ray: &Ray,
        sampler: &mut Sampler,
        stats: &mut Stats,
        _aovs: &mut [f32],
    ) -> Vec3 {
        self.li(ctx, ray, sampler, stats)
    }

    /// Work before the first pixel (photon tracing, cache filling). Lines
    /// for the render log go to `log`: what was built, and why anything was
    /// left out.
    fn preprocess(
        &mut self,
        _ctx: &Context,
        _seed: u64,
        _log: &mut Vec<String>,
    ) -> Result<(), String> {
        Ok(())
    }

    /// What `preprocess` built (photon maps, caches) as bytes, for
    /// `render --save-preprocess` (see [`crate::parts::preprocess`]);
    /// `None` if it builds nothing.
    fn save_preprocess(&self) -> Option<Vec<u8>> {
        None
    }

    /// Restore what [`Integrator::save_preprocess`] wrote, instead of
    /// running `preprocess` (the file's scene digest, integrator and seed
    /// were checked by the caller). A damaged payload is an error.
    fn load_preprocess(
        &mut self,
        _ctx: &Context,
        _bytes: &[u8],
        _log: &mut Vec<String>,
    ) -> Result<(), String> {
        Err(format!(
            "integrator '{}' builds nothing before rendering, so there is nothing to load",
            self.name()
        ))
    }

    /// The wall-clock deadline of the whole run (`--time`), set before
    /// `preprocess`: an integrator with a preprocess sizes it (and chooses
    /// its parameters) so that the run ends by then. Default: ignored.
    fn set_deadline(&mut self, _deadline: Option<std::time::Instant>) {}

    /// With `--target-error`: told the target before `preprocess`, so that a
    /// pilot can size what it builds to it. Default: ignored.
    fn set_target_error(&mut self, _target: Option<f64>) {}

    /// The part of the image's relMSE that more camera samples do not lower
    /// (the bias of a density estimate, the noise of a photon map shared by
    /// every sample), as estimated by the pilot, with how it was estimated;
    /// `None` for unbiased methods. A render with a target error stops when
    /// its noise plus this floor reaches the target.
    fn error_floor(&self) -> Option<(f64, String)> {
        None
    }

    /// What the integrator renders of the scene's participating media,
    /// once `preprocess` has run (default: nothing; see [`media_notes`]).
    fn media_support(&self) -> MediaSupport {
        MediaSupport::Ignored
    }

    /// What the integrator built, for `--report FILE.json` (`null` if
    /// nothing).
    fn report(&self) -> serde_json::Value {
        serde_json::Value::Null
    }

    /// For integrators that do not fit a per-ray `li` (progressive photon
    /// mapping updates every pixel after each photon pass): render the whole
    /// image in passes here. `None` (the default): the common driver calls
    /// `li` per sample.
    fn render_passes(&self, _ctx: &Context, _job: &PassJob) -> Option<PassOutput> {
        None
    }

    /// Whether [`Integrator::li_batch`] traces many samples at once (a
    /// wavefront); the driver then hands it a tile's samples together.
    fn batches(&self) -> bool {
        false
    }

    /// Many camera samples at once: `out[i]` is one sample of the radiance
    /// along `rays[i]` drawn from `samplers[i]` (past the camera's
    /// dimensions), as [`Integrator::li`] gives it. Returns false, leaving
    /// `out` alone, where the integrator does not batch (the default).
    fn li_batch(
        &self,
        _ctx: &Context,
        _rays: &[Ray],
        _samplers: &[Sampler],
        _out: &mut [Vec3],
        _stats: &mut Stats,
    ) -> bool {
        false
    }
}

/// What a self-driven render ([`Integrator::render_passes`]) is asked for.
pub struct PassJob<'a> {
    /// Most passes to run (one sample per pixel each).
    pub max_passes: u32,
    /// The per-pixel sample streams: pass `k` of pixel `p` draws from
    /// `sampler.sampler(p, k)`.
    pub sampler: &'a crate::sampling::SamplerConfig,
    /// No pass starts after it, and the pass running at it is dropped (the
    /// first pass always completes).
    pub deadline: Option<std::time::Instant>,
    /// Polled as the deadline; set, the pass in flight is dropped.
    pub cancel: &'a std::sync::atomic::AtomicBool,
    /// Accumulate the first-hit AOVs.
    pub hit_aovs: bool,
}

/// What a self-driven render produced (the whole passes only).
pub struct PassOutput {
    /// Each pixel's estimate times its pass count, with that count.
    pub film: crate::film::Film,
    /// The first-hit AOV sums, when [`PassJob::hit_aovs`] asked for them.
    pub aovs: Option<crate::film::AovBuffers>,
    /// Ray, guard and truncation counts.
    pub stats: Stats,
    /// Passes completed (samples per pixel).
    pub passes: u32,
    /// From the call to the end of the last completed pass.
    pub elapsed_completed: std::time::Duration,
    /// Whether [`PassJob::cancel`] stopped the render before `max_passes`.
    pub cancelled: bool,
    /// Whether [`PassJob::deadline`] stopped the render before `max_passes`.
    pub timed_out: bool,
}

/// How much of the participating media an integrator renders.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MediaSupport {
    /// Camera and light paths ignore media: the scene renders as in vacuum.
    Ignored,
    /// Absorption and scattering, but not the media's emission (`Le`).
    NoEmission,
    /// Absorption, scattering and emission.
    Full,
}

/// The render-log lines saying what integrator `integ` (after its
/// `preprocess`) leaves out of the scene's media: nothing on a media-free
/// scene or when it renders all of them; otherwise one line naming what is
/// ignored.
pub fn media_notes(integ: &dyn Integrator, media: &crate::media::SceneMedia) -> Vec<String> {
    if media.is_empty() {
        return Vec::new();
    }
    let names = |it: &mut dyn Iterator<Item = &crate::media::Medium>| {
        it.map(|m| format!("'{}'", m.name))
            .collect::<Vec<_>>()
            .join(", ")
    };
    match integ.media_support() {
        MediaSupport::Full => Vec::new(),
        MediaSupport::Ignored => vec![format!(
            "the scene has {} participating medium/media ({}), which integrator '{}' ignores: no absorption, scattering or emission, the image is the scene in vacuum (volpath and volpathmis render media fully, photonmapper all but their emission)",
            media.media.len(),
            names(&mut media.media.iter()),
            integ.name()
        )],
        MediaSupport::NoEmission => {
            let emissive: Vec<_> = media.media.iter().filter(|m| m.is_emissive()).collect();
            if emissive.is_empty() {
                Vec::new()
            } else {
                vec![format!(
                    "integrator '{}' ignores the emission (Le) of medium/media {}: it renders their absorption and scattering only (volpath and volpathmis render medium emission)",
                    integ.name(),
                    names(&mut emissive.into_iter())
                )]
            }
        }
    }
}

/// The integrator names this build knows.
pub const INTEGRATORS: &[&str] = &[
    "direct",
    "path",
    "photonmapper",
    "irrcache",
    "moment",
    "aov",
    "depth",
    "volpath",
    "volpathmis",
    "prb",
    "ptracer",
    "sppm",
];

/// Build the integrator a scene asks for. Unknown names and parameters are
/// errors that list what is accepted.
pub fn create(spec: &IntegratorSpec) -> Result<Box<dyn Integrator>, String> {
    // An error about a parameter written in the scene file names its place.
    create_here(spec).map_err(|e| {
        let names = |p: &crate::scene::Properties| {
            p.origins
                .params
                .keys()
                .any(|k| e.contains(&format!("'{k}'")))
        };
        let at = match spec.nested.as_deref().map(|n| &n.props) {
            Some(n) if !names(&spec.props) && names(n) => n.locate(&e),
            _ => spec.props.locate(&e),
        };
        at.unwrap_or(e)
    })
}

fn create_here(spec: &IntegratorSpec) -> Result<Box<dyn Integrator>, String> {
    match spec.kind.as_str() {
        "direct" => Ok(Box::new(direct::Direct::from_props(&spec.props)?)),
        "path" => Ok(Box::new(wavefront::WavefrontPath::from_props(&spec.props)?)),
        "photonmapper" => Ok(Box::new(photonmapper::PhotonMapper::from_props(
            &spec.props,
        )?)),
        "irrcache" => Ok(Box::new(irrcache::IrrCache::from_spec(spec)?)),
        "moment" => Ok(Box::new(moment::Moment::from_spec(spec)?)),
        "aov" => Ok(Box::new(aov::AovIntegrator::from_spec(spec)?)),
        "depth" => Ok(Box::new(depth::DepthIntegrator::from_spec(spec)?)),
        k if volpath::ALIASES.contains(&k) => {
            Ok(Box::new(volpath::VolPath::from_props(k, &spec.props)?))
        }
        "sppm" => Ok(Box::new(sppm::Sppm::from_props(&spec.props)?)),
        other => Err(format!(
            "unknown integrator '{other}'; this build has: {}",
            INTEGRATORS.join(", ")
        )),
    }
}

/// Direct light at `it` by one light sample and its shadow ray, without MIS:
/// for estimators whose BSDF-sampled rays skip emission (the photon mapper's
/// gather, the irradiance cache's records), so light sampling alone counts
/// every emitter once. Samples that would divide by zero are counted in
/// `stats.guarded`.
pub(crate) fn direct_light(
    ctx: &Context,
    it: &crate::scene::shape::Interaction,
    b: &crate::scene::Bsdf,
    s: &mut Sampler,
    stats: &mut Stats,
) -> Vec3 {
    let u_choice = s.next_1d();
    let u = s.next_2d();
    let u_extra = s.next_1d();
    direct_light_at(ctx, it, b, u_choice, u, u_extra, stats)
}

/// [`direct_light`] with its random numbers given (light choice, position
/// on the light, the light's extra dimension), for callers that stratify
/// several light samples.
pub(crate) fn direct_light_at(
    ctx: &Context,
    it: &crate::scene::shape::Interaction,
    b: &crate::scene::Bsdf,
    u_choice: f32,
    u: glam::Vec2,
    u_extra: f32,
    stats: &mut Stats,
) -> Vec3 {
    match light_sample_at(ctx, it, b, u_choice, u, u_extra, stats) {
        Some((shadow, c)) if !ctx.accel.occluded(&shadow) => c,
        _ => Vec3::ZERO,
    }
}

/// [`direct_light_at`] without its occlusion test, for callers that trace
/// the shadow rays in a batch: the shadow ray and what it adds where
/// unblocked (`f * weight`), or `None` where the sample adds nothing
/// whatever the visibility (counted as [`direct_light_at`] counts it: a
/// shadow ray in `stats.shadow_rays`, a guarded sample in `stats.guarded`).
pub(crate) fn light_sample_at(
    ctx: &Context,
    it: &crate::scene::shape::Interaction,
    b: &crate::scene::Bsdf,
    u_choice: f32,
    u: glam::Vec2,
    u_extra: f32,
    stats: &mut Stats,
) -> Option<(Ray, Vec3)> {
    light_sample_with(ctx, it, u_choice, u, u_extra, stats, |wi| {
        crate::scene::bsdf::eval(b, it, wi)
    })
}

/// [`light_sample_at`] with the BSDF's value toward the light's direction
/// `wi` given by `f` (for a caller that evaluates it in a cheaper way with
/// the same bits, as irrcache's Lambertian first vertex does).
pub(crate) fn light_sample_with(
    ctx: &Context,
    it: &crate::scene::shape::Interaction,
    u_choice: f32,
    u: glam::Vec2,
    u_extra: f32,
    stats: &mut Stats,
    f: impl FnOnce(Vec3) -> Vec3,
) -> Option<(Ray, Vec3)> {
    use crate::scene::light::NoSample;
    match ctx.lights.sample(ctx.scene, it, u_choice, u, u_extra) {
        Ok(ls) => {
            let f = f(ls.wi);
            if f == Vec3::ZERO {
                return None;
            }
            stats.shadow_rays += 1;
            Some((ls.shadow, f * ls.weight))
        }
        Err(NoSample::Guarded) => {
            stats.guarded += 1;
            None
        }
        Err(NoSample::Dark) => None,
    }
}

/// Reject parameters that an integrator does not know. Every integrator
/// also takes `emitter_choice` (the light samples' emitter choice, read by
/// `Lights::new`: [`crate::scene::light::choice`]), whose value is checked here.
pub(crate) fn check_params(
    kind: &str,
    props: &crate::scene::Properties,
    known: &[&str],
) -> Result<(), String> {
    use crate::scene::light::choice;
    for k in props.values.keys() {
        if k == choice::PARAM {
            choice::EmitterChoice::parse(&props.values[k])?;
        } else if !known.contains(&k.as_str()) {
            let takes: Vec<&str> = known.iter().copied().chain([choice::PARAM]).collect();
            return Err(format!(
                "integrator '{kind}' has no parameter '{k}'; it takes: {}",
                takes.join(", ")
            ));
        }
    }
    Ok(())
}
