//! Mitsuba 3's `volpath` and `volpathmis` (volumetric path tracing), and
//! `prb`.
//!
//! ```xml
//! <integrator type="volpath">          <!-- or volpathmis, prb -->
//!     <integer name="max_depth" value="-1"/>   <!-- longest path in segments; -1 unbounded -->
//!     <integer name="rr_depth" value="5"/>     <!-- Russian roulette from this depth -->
//!     <boolean name="hide_emitters" value="false"/>
//! </integrator>
//! ```
//!
//! **Without participating media** (the scene names no `<medium>`) each is
//! the unidirectional path tracer with next-event estimation and MIS (Veach
//! 1997, ch. 9), the estimator of [`super::path::Path`]: the render runs
//! exactly `path`'s code, no media code is on its hot path, and the render
//! log says so.
//!
//! **With media**, `volpath` and `volpathmis` run the volumetric path tracer
//! of [`tracer`] (Novák et al. 2018, *Monte Carlo methods for volumetric
//! light transport simulation*; Mitsuba 3's `volpath.cpp`): free-flight
//! sampling (exact in homogeneous media, delta tracking in heterogeneous
//! ones), next-event estimation at surface and medium vertices with the
//! transmittance of the shadow ray through media and `null` boundaries
//! (exact for homogeneous media, ratio tracking for heterogeneous ones),
//! MIS by the power heuristic between light sampling and BSDF/phase
//! sampling, Russian roulette as in `path`, and the emission of media with
//! `Le` (a caustica extension, pbrt-v4's convention, see [`crate::media`])
//! along every segment. In RGB, as Mitsuba 3's RGB
//! variants do, each path picks one colour channel uniformly and samples
//! distances with that channel's coefficients: `volpath` then weights each
//! channel by `f / p_channel` (Mitsuba 3's `volpath`), `volpathmis`
//! combines the three channels' sampling strategies by the balance
//! heuristic, `f / mean_c p_c` (Mitsuba 3's `volpathmis`, which does this
//! "spectral MIS" over the RGB channels; in a grey medium both are the same
//! estimator). Mitsuba 3's `volpath` is biased (it gives NaN) in a
//! homogeneous medium whose `sigma_t` is exactly 0 in a channel and not in
//! another, e.g. `(1, 0, 0.5)`: the zero channel's density never collides,
//! so the third of the paths it draws lose the other channels' scattered
//! light (2/3 of the single scattering), and in an unbounded medium the
//! others' paths never escape with the zero channel's light (1/3 of it).
//! caustica's `volpath` weights the decisions made in such a medium, and
//! those alone, by the balance heuristic over the channels, `f / mean_c
//! p_c` (Miller et al. 2019, *A null-scattering path integral formulation
//! of light transport*, its spectral MIS; valid MIS weights because they
//! sum to one over the channels and a channel's weight is nonzero only
//! where its density is), so it is unbiased whatever channel is 0 and is
//! unchanged, random numbers included, in every other medium
//! (`tests/media_zero_channel.rs`). Heterogeneous media decide collisions
//! with the channels' mean (see [`crate::media`]) and need none of this.
//! `volpathmis` is unbiased always.
//!
//! `prb` is Mitsuba's differentiable surface path tracer; its primal image
//! is the path tracer's, and it ignores media as Mitsuba's does.
//!
//! `ptracer` is Mitsuba's particle (light) tracer, which traces paths from
//! the emitters and splats them onto the film. It estimates the same image
//! as the path tracer (Veach 1997, §10.2: the same measurement, from the
//! other end), so a file asking for it renders with `path`'s estimator,
//! and the render log says so; it takes `max_depth`, `rr_depth` and
//! `hide_emitters` as `path` does. The images differ where the camera sees
//! emitters through mirrors or glass: Mitsuba's light tracer cannot form
//! those paths and draws them black (`/work/shared/notes/mitsuba3-parity.md`),
//! `path` renders them. Surface-only, as Mitsuba's: media are ignored.

pub mod tracer;

use glam::Vec3;

use super::path::Path;
use super::{Context, Integrator, Stats};
use crate::geometry::Ray;
use crate::sampling::Sampler;
use crate::scene::Properties;

/// The names this file builds.
pub const ALIASES: &[&str] = &["volpath", "volpathmis", "prb", "ptracer"];

/// `volpath`, `volpathmis` or `prb`.
pub struct VolPath {
    kind: &'static str,
    inner: Path,
    /// Combine the channels' distance sampling by the balance heuristic.
    mis: bool,
    /// Set by `preprocess`: the scene has media and this integrator renders
    /// them.
    volumetric: bool,
    /// What `preprocess` found, for `report`.
    media_lines: Vec<String>,
}

/// The old name of [`VolPath`].
pub type AsPath = VolPath;

impl VolPath {
    /// Build the integrator `kind` (one of [`ALIASES`]) from `path`'s parameters.
    pub fn from_props(kind: &str, props: &Properties) -> Result<VolPath, String> {
        let kind = ALIASES
            .iter()
            .copied()
            .find(|k| *k == kind)
            .ok_or_else(|| format!("'{kind}' is not one of {}", ALIASES.join(", ")))?;
        let inner =
            Path::from_props(props).map_err(|e| e.replace("'path'", &format!("'{kind}'")))?;
        Ok(VolPath {
            kind,
            inner,
            mis: kind == "volpathmis",
            volumetric: false,
            media_lines: Vec::new(),
        })
    }

    /// Whether `preprocess` chose the volumetric estimator.
    pub fn is_volumetric(&self) -> bool {
        self.volumetric
    }
}

impl Integrator for VolPath {
    fn name(&self) -> &'static str {
        self.kind
    }

    fn li(&self, ctx: &Context, ray: &Ray, sampler: &mut Sampler, stats: &mut Stats) -> Vec3 {
        if self.volumetric {
            tracer::li(&self.inner, self.mis, ctx, ray, sampler, stats)
        } else {
            self.inner.li(ctx, ray, sampler, stats)
        }
    }

    fn preprocess(
        &mut self,
        ctx: &Context,
        seed: u64,
        log: &mut Vec<String>,
    ) -> Result<(), String> {
        let media = &ctx.scene.media;
        let surface_only = matches!(self.kind, "prb" | "ptracer");
        self.volumetric = !media.is_empty() && !surface_only;
        self.media_lines = media.describe();
        if self.kind == "ptracer" {
            log.push(format!(
                "integrator 'ptracer' (Mitsuba's light tracer) renders with 'path': the same image in expectation, except where the camera sees emitters through mirrors or glass, which Mitsuba's ptracer draws black{}",
                if media.is_empty() { "" } else { "; the scene's participating media are ignored, as ptracer is surface-only" }
            ));
        } else if media.is_empty() {
            log.push(format!(
                "integrator '{}': the scene has no participating media, so it renders as 'path' (the same estimator without media)",
                self.kind
            ));
        } else if !self.volumetric {
            log.push(format!(
                "integrator 'prb': the scene has {} participating medium/media, which prb ignores (as Mitsuba 3's does): it renders as 'path'",
                media.media.len()
            ));
        } else {
            let het = media.media.iter().filter(|m| !m.is_homogeneous()).count();
            log.push(format!(
                "integrator '{}': the scene has {} participating medium/media ({} homogeneous, {het} heterogeneous){}: volumetric path tracing (free-flight sampling{}, next-event estimation with {} transmittance, {})",
                self.kind,
                media.media.len(),
                media.media.len() - het,
                if media.camera.is_some() { ", the sensor inside one" } else { "" },
                if het > 0 { ", delta tracking in the heterogeneous ones" } else { "" },
                if het > 0 { "exact and ratio-tracked" } else { "exact" },
                if self.mis {
                    "the RGB channels' distance sampling combined by the balance heuristic"
                } else {
                    "one RGB channel's distance sampling per path"
                }
            ));
            let emissive = media.media.iter().filter(|m| m.is_emissive()).count();
            if emissive > 0 {
                log.push(format!(
                    "integrator '{}': {emissive} medium/media emit (Le): their emission sigma_a Le is estimated along every segment (exactly in homogeneous media, at every real and null collision in heterogeneous ones)",
                    self.kind
                ));
            }
            for l in &self.media_lines {
                log.push(format!("  {l}"));
            }
        }
        self.inner.preprocess(ctx, seed, log)
    }

    fn media_support(&self) -> super::MediaSupport {
        if self.volumetric {
            super::MediaSupport::Full
        } else {
            super::MediaSupport::Ignored
        }
    }

    fn report(&self) -> serde_json::Value {
        serde_json::json!({
            "estimator": if self.volumetric { "volumetric path tracing" } else { "path" },
            "channel_mis": self.volumetric && self.mis,
            "media": self.media_lines,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Value;

    #[test]
    fn takes_paths_parameters_and_names_itself() {
        let mut p = Properties::default();
        p.values.insert("max_depth".into(), Value::Integer(3));
        assert_eq!(
            VolPath::from_props("volpath", &p).unwrap().name(),
            "volpath"
        );
        p.values.insert("sigma".into(), Value::Float(1.0));
        let e = VolPath::from_props("prb", &p).err().unwrap();
        assert!(e.contains("'prb'") && e.contains("sigma"), "{e}");
    }

    #[test]
    fn ptracer_is_created_by_name_and_takes_paths_parameters() {
        // Mitsuba's light tracer (tests/scenes/various_emitters/
        // test_various_emitters_ptracer.xml writes max_depth).
        let mut p = Properties::default();
        p.values.insert("max_depth".into(), Value::Integer(4));
        p.values
            .insert("hide_emitters".into(), Value::Boolean(true));
        let spec = crate::scene::IntegratorSpec {
            kind: "ptracer".into(),
            props: p.clone(),
            ..Default::default()
        };
        assert_eq!(crate::integrators::create(&spec).unwrap().name(), "ptracer");
        p.values
            .insert("samples_per_pass".into(), Value::Integer(1));
        let e = VolPath::from_props("ptracer", &p).err().unwrap();
        assert!(
            e.contains("'ptracer'") && e.contains("samples_per_pass"),
            "{e}"
        );
    }
}
