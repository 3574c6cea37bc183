//! Mitsuba 3's `volpath`, `volpathmis` and `prb` on scenes without
//! participating media: there, each is the unidirectional path tracer with
//! next-event estimation and MIS (Veach 1997, ch. 9), the estimator of
//! [`super::path::Path`], so they render as `path` with the same parameters
//! and say so in the render log.
//!
//! ```xml
//! <integrator type="volpath">          <!-- or volpathmis, prb -->
//!     <integer name="max_depth" value="-1"/>
//!     <integer name="rr_depth" value="5"/>
//!     <boolean name="hide_emitters" value="false"/>
//! </integrator>
//! ```
//!
//! Media are not supported: the scene reader stops at a `<medium>` (with
//! its file and line), so a scene that reaches this integrator has none.
//! (`prb` is Mitsuba's differentiable path tracer; its primal image is the
//! path tracer's. Its `volpath` parameter of the same names is taken; its
//! differentiation-only ones are not.)

use glam::Vec3;

use super::path::Path;
use super::{Context, Integrator, Stats};
use crate::geometry::Ray;
use crate::sampling::Sampler;
use crate::scene::Properties;

/// The names that render as `path` on scenes without media.
pub const ALIASES: &[&str] = &["volpath", "volpathmis", "prb"];

pub struct AsPath {
    kind: &'static str,
    inner: Path,
}

impl AsPath {
    pub fn from_props(kind: &str, props: &Properties) -> Result<AsPath, String> {
        let kind = ALIASES
            .iter()
            .copied()
            .find(|k| *k == kind)
            .ok_or_else(|| format!("'{kind}' is not one of {}", ALIASES.join(", ")))?;
        let inner =
            Path::from_props(props).map_err(|e| e.replace("'path'", &format!("'{kind}'")))?;
        Ok(AsPath { kind, inner })
    }
}

impl Integrator for AsPath {
    fn name(&self) -> &'static str {
        self.kind
    }

    fn li(&self, ctx: &Context, ray: &Ray, sampler: &mut Sampler, stats: &mut Stats) -> Vec3 {
        self.inner.li(ctx, ray, sampler, stats)
    }

    fn preprocess(
        &mut self,
        ctx: &Context,
        seed: u64,
        log: &mut Vec<String>,
    ) -> Result<(), String> {
        log.push(format!(
            "integrator '{}': the scene has no participating media, so it renders as 'path' (the same estimator without media)",
            self.kind
        ));
        self.inner.preprocess(ctx, seed, log)
    }

    fn report(&self) -> serde_json::Value {
        self.inner.report()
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
        assert_eq!(AsPath::from_props("volpath", &p).unwrap().name(), "volpath");
        p.values.insert("sigma".into(), Value::Float(1.0));
        let e = AsPath::from_props("prb", &p).err().unwrap();
        assert!(e.contains("'prb'") && e.contains("sigma"), "{e}");
    }
}
