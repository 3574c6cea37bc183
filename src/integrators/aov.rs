//! Mitsuba 3's `aov` integrator: arbitrary output variables of the surface
//! the camera ray hits, as extra film channels (filter-weighted like the
//! image, so integer AOVs become fractional where a pixel sees two
//! surfaces), beside an optional nested integrator's image.
//!
//! ```xml
//! <integrator type="aov">
//!     <string name="aovs" value="dd.y:depth,nn:sh_normal"/>   <!-- <name>:<type>, comma-separated -->
//!     <integrator type="path" name="my_image"/>              <!-- optional -->
//! </integrator>
//! ```
//!
//! Types and their channels (Mitsuba's names): `depth` (`<name>.T`, the
//! distance from the near-clip point of the ray, as Mitsuba's `si.t`),
//! `position`, `geo_normal`, `sh_normal` (`.X .Y .Z`), `uv` (`.U .V`),
//! `albedo` (`.R .G .B`, the BSDF's albedo), `prim_index`, `shape_index`
//! (`.I`; shapes count from 1 in scene order, 0 is no hit, as in Mitsuba's
//! scalar variants). A miss gives 0 everywhere. With a nested integrator
//! named N (`_arg_0` if unnamed) the channels start with `N.R N.G N.B N.A`
//! and N's own channels, and the image (R, G, B) is N's; without one the
//! image is black, as in Mitsuba. `N.A` is 1 where the camera ray hits a
//! surface or the scene has an environment emitter (Mitsuba's `path`'s
//! validity), else 0.

use glam::Vec3;

use super::{check_params, Context, Integrator, Stats};
use crate::geometry::Ray;
use crate::sampling::Sampler;
use crate::scene::shape::surface_interaction;
use crate::scene::{bsdf, IntegratorSpec, Value};

/// The AOV types this build has.
pub const AOV_TYPES: &[&str] = &[
    "depth",
    "position",
    "uv",
    "geo_normal",
    "sh_normal",
    "albedo",
    "shape_index",
    "prim_index",
];

/// One AOV type of Mitsuba's `aov` integrator (its `aovs` names).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AovType {
    /// `depth`: ray distance to the hit from the near-clip point (`.T`).
    Depth,
    /// `position`: world-space hit point (`.X .Y .Z`).
    Position,
    /// `uv`: texture coordinates at the hit (`.U .V`).
    Uv,
    /// `geo_normal`: geometric normal (`.X .Y .Z`).
    GeoNormal,
    /// `sh_normal`: shading normal (`.X .Y .Z`).
    ShNormal,
    /// `albedo`: the BSDF's albedo (`.R .G .B`).
    Albedo,
    /// `shape_index`: shape number from 1 in scene order, 0 on a miss (`.I`).
    ShapeIndex,
    /// `prim_index`: primitive (triangle) index within the shape (`.I`).
    PrimIndex,
}

impl AovType {
    fn parse(s: &str) -> Option<AovType> {
        Some(match s {
            "depth" => AovType::Depth,
            "position" => AovType::Position,
            "uv" => AovType::Uv,
            "geo_normal" => AovType::GeoNormal,
            "sh_normal" => AovType::ShNormal,
            "albedo" => AovType::Albedo,
            "shape_index" => AovType::ShapeIndex,
            "prim_index" => AovType::PrimIndex,
            _ => return None,
        })
    }

    fn channels(self) -> &'static [&'static str] {
        match self {
            AovType::Depth => &["T"],
            AovType::Position | AovType::GeoNormal | AovType::ShNormal => &["X", "Y", "Z"],
            AovType::Uv => &["U", "V"],
            AovType::Albedo => &["R", "G", "B"],
            AovType::ShapeIndex | AovType::PrimIndex => &["I"],
        }
    }
}

/// Parse Mitsuba's `aovs` string: `<name>:<type>` pairs separated by commas.
pub fn parse_aovs(spec: &str) -> Result<Vec<(String, AovType)>, String> {
    let mut out = Vec::new();
    for item in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (name, ty) = item
            .split_once(':')
            .filter(|(n, t)| !n.is_empty() && !t.is_empty() && !t.contains(':'))
            .ok_or_else(|| {
                format!("integrator 'aov': invalid AOV \"{item}\": expected <name>:<type>")
            })?;
        let t = AovType::parse(ty.trim()).ok_or_else(|| {
            format!(
                "integrator 'aov': unsupported AOV type \"{ty}\"; supported: {}",
                AOV_TYPES.join(", ")
            )
        })?;
        out.push((name.trim().to_string(), t));
    }
    Ok(out)
}

/// Mitsuba 3's `aov` integrator: the listed AOVs of the camera ray's hit as
/// extra channels, after an optional nested integrator's image and channels.
pub struct AovIntegrator {
    aovs: Vec<(String, AovType)>,
    inner: Option<Box<dyn Integrator>>,
    inner_aovs: usize,
    names: Vec<String>,
}

impl AovIntegrator {
    /// Build from `<integrator type="aov">`: parses `aovs` and builds the nested integrator.
    pub fn from_spec(spec: &IntegratorSpec) -> Result<AovIntegrator, String> {
        check_params("aov", &spec.props, &["aovs"])?;
        let aovs = match spec.props.get("aovs") {
            None => Vec::new(),
            Some(Value::String(s)) => parse_aovs(s)?,
            Some(v) => {
                return Err(format!(
                    "integrator 'aov': 'aovs' should be a string, found {v:?}"
                ))
            }
        };
        let mut names = Vec::new();
        let (inner, inner_aovs) = match spec.nested.as_deref() {
            Some(n) => {
                let i = super::create(n)?;
                let name = n
                    .props
                    .name
                    .clone()
                    .unwrap_or_else(|| super::moment::UNNAMED.into());
                names.extend(["R", "G", "B", "A"].map(|c| format!("{name}.{c}")));
                let own = i.aov_names();
                names.extend(own.iter().map(|a| format!("{name}.{a}")));
                (Some(i), own.len())
            }
            None => (None, 0),
        };
        for (name, t) in &aovs {
            names.extend(t.channels().iter().map(|c| format!("{name}.{c}")));
        }
        if names.is_empty() {
            return Err(
                "integrator 'aov' has nothing to write: give 'aovs' (e.g. \"dd.y:depth,nn:sh_normal\") or a nested <integrator>"
                    .into(),
            );
        }
        Ok(AovIntegrator {
            aovs,
            inner,
            inner_aovs,
            names,
        })
    }
}

impl Integrator for AovIntegrator {
    fn name(&self) -> &'static str {
        "aov"
    }

    fn li(&self, ctx: &Context, ray: &Ray, sampler: &mut Sampler, stats: &mut Stats) -> Vec3 {
        let mut aovs = vec![0.0; self.names.len()];
        self.li_aovs(ctx, ray, sampler, stats, &mut aovs)
    }

    fn aov_names(&self) -> Vec<String> {
        self.names.clone()
    }

    fn li_aovs(
        &self,
        ctx: &Context,
        ray: &Ray,
        sampler: &mut Sampler,
        stats: &mut Stats,
        aovs: &mut [f32],
    ) -> Vec3 {
        stats.rays += 1;
        let hit = ctx.accel.intersect(ray);
        let (l, mut k) = match &self.inner {
            Some(inner) => {
                let l = inner.li_aovs(ctx, ray, sampler, stats, &mut aovs[4..4 + self.inner_aovs]);
                let lf = if l.is_finite() { l } else { Vec3::ZERO };
                aovs[..3].copy_from_slice(&lf.to_array());
                let env = ctx.scene.emitters.iter().any(|e| e.is_environment());
                aovs[3] = if hit.is_some() || env { 1.0 } else { 0.0 };
                (l, 4 + self.inner_aovs)
            }
            None => (Vec3::ZERO, 0),
        };
        let it = hit.as_ref().and_then(|h| {
            let idx = h.geom_id as usize;
            ctx.scene
                .shapes
                .get(idx)
                .map(|s| (h, surface_interaction(s, idx, ray, h)))
        });
        for &(_, t) in &self.aovs {
            let n = t.channels().len();
            let out = &mut aovs[k..k + n];
            k += n;
            let Some((h, it)) = &it else {
                out.fill(0.0);
                continue;
            };
            let v3 = |out: &mut [f32], v: Vec3| out.copy_from_slice(&v.to_array());
            match t {
                AovType::Depth => out[0] = h.t - ray.tmin,
                AovType::Position => v3(out, it.point.p),
                AovType::GeoNormal => v3(out, it.point.n),
                AovType::ShNormal => v3(out, it.shading.n),
                AovType::Uv => out.copy_from_slice(&it.uv.to_array()),
                AovType::Albedo => {
                    let shape = &ctx.scene.shapes[it.shape];
                    let a = ctx
                        .scene
                        .bsdfs
                        .get(shape.bsdf)
                        .map_or(Vec3::ZERO, |b| bsdf::albedo(b, it));
                    v3(out, a)
                }
                AovType::ShapeIndex => out[0] = (it.shape + 1) as f32,
                AovType::PrimIndex => out[0] = h.prim_id as f32,
            }
        }
        l
    }

    fn preprocess(
        &mut self,
        ctx: &Context,
        seed: u64,
        log: &mut Vec<String>,
    ) -> Result<(), String> {
        match &mut self.inner {
            Some(i) => i.preprocess(ctx, seed, log),
            None => Ok(()),
        }
    }

    fn media_support(&self) -> super::MediaSupport {
        self.inner
            .as_ref()
            .map_or(super::MediaSupport::Ignored, |i| i.media_support())
    }

    fn report(&self) -> serde_json::Value {
        self.inner
            .as_ref()
            .map_or(serde_json::Value::Null, |i| i.report())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_mitsuba_syntax_and_names_channels() {
        let a = parse_aovs("dd.y:depth,nn:sh_normal").unwrap();
        assert_eq!(
            a,
            vec![
                ("dd.y".to_string(), AovType::Depth),
                ("nn".to_string(), AovType::ShNormal)
            ]
        );
        assert!(parse_aovs("dd").unwrap_err().contains("<name>:<type>"));
        assert!(parse_aovs("x:dp_du")
            .unwrap_err()
            .contains("supported: depth"));
        let mut spec = IntegratorSpec {
            kind: "aov".into(),
            ..Default::default()
        };
        spec.props.values.insert(
            "aovs".into(),
            Value::String("dd.y:depth,nn:sh_normal".into()),
        );
        let mut nested = IntegratorSpec {
            kind: "path".into(),
            ..Default::default()
        };
        nested.props.name = Some("my_image".into());
        spec.nested = Some(Box::new(nested));
        // Mitsuba 3.9.1's aov_names() for this block.
        assert_eq!(
            AovIntegrator::from_spec(&spec).unwrap().aov_names(),
            [
                "my_image.R",
                "my_image.G",
                "my_image.B",
                "my_image.A",
                "dd.y.T",
                "nn.X",
                "nn.Y",
                "nn.Z"
            ]
        );
        let empty = IntegratorSpec {
            kind: "aov".into(),
            ..Default::default()
        };
        assert!(AovIntegrator::from_spec(&empty).is_err());
    }
}
