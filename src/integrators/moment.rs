//! Mitsuba 3's `moment` integrator: renders with its nested integrator and
//! also writes, as extra film channels, the nested result in CIE XYZ and its
//! per-channel square, so the film holds the first and second moments of the
//! estimator per pixel (filter-weighted like the image) and a pixel's
//! sample variance is `m2 - m1²` (times n / (n - 1)).
//!
//! ```xml
//! <integrator type="moment">
//!     <integrator type="path" name="nested"/>   <!-- exactly one -->
//! </integrator>
//! ```
//!
//! Channels, as Mitsuba names them: `<name>.<aov>` for each of the nested
//! integrator's own channels, then `<name>.X`, `<name>.Y`, `<name>.Z`, then
//! `m2_` before each of those for the squares. `<name>` is the nested
//! element's `name` attribute, `_arg_0` without one (Mitsuba's name for an
//! unnamed child). XYZ from linear sRGB with Mitsuba's `srgb_to_xyz` matrix
//! (Rec. 709 primaries, D65). The image (R, G, B) is the nested one.

use glam::Vec3;

use super::{check_params, Context, Integrator, Stats};
use crate::geometry::Ray;
use crate::sampling::Sampler;
use crate::scene::IntegratorSpec;

/// Mitsuba's `srgb_to_xyz` (rows X, Y, Z).
pub const SRGB_TO_XYZ: [[f32; 3]; 3] = [
    [0.412453, 0.357580, 0.180423],
    [0.212671, 0.715160, 0.072169],
    [0.019334, 0.119193, 0.950227],
];

/// Linear sRGB to CIE XYZ.
pub fn srgb_to_xyz(c: Vec3) -> Vec3 {
    let m = SRGB_TO_XYZ;
    Vec3::new(
        m[0][0] * c.x + m[0][1] * c.y + m[0][2] * c.z,
        m[1][0] * c.x + m[1][1] * c.y + m[1][2] * c.z,
        m[2][0] * c.x + m[2][1] * c.y + m[2][2] * c.z,
    )
}

/// The name Mitsuba gives an unnamed nested integrator.
pub const UNNAMED: &str = "_arg_0";

/// Mitsuba 3's `moment` integrator: the nested integrator's image, its XYZ and their squares.
pub struct Moment {
    inner: Box<dyn Integrator>,
    /// The nested integrator's own channel count.
    inner_aovs: usize,
    names: Vec<String>,
}

impl Moment {
    /// Build from `<integrator type="moment">` and its one nested integrator.
    pub fn from_spec(spec: &IntegratorSpec) -> Result<Moment, String> {
        check_params("moment", &spec.props, &[])?;
        let nested = spec
            .nested
            .as_deref()
            .ok_or("integrator 'moment' needs a nested <integrator> (whose moments it records)")?;
        let inner = super::create(nested)?;
        let name = nested.props.name.clone().unwrap_or_else(|| UNNAMED.into());
        let own = inner.aov_names();
        let mut first: Vec<String> = own.iter().map(|a| format!("{name}.{a}")).collect();
        first.extend(["X", "Y", "Z"].map(|c| format!("{name}.{c}")));
        let mut names = first.clone();
        names.extend(first.iter().map(|n| format!("m2_{n}")));
        Ok(Moment {
            inner_aovs: own.len(),
            inner,
            names,
        })
    }
}

impl Integrator for Moment {
    fn name(&self) -> &'static str {
        "moment"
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
        let k = self.inner_aovs;
        let half = self.names.len() / 2;
        let l = self.inner.li_aovs(ctx, ray, sampler, stats, &mut aovs[..k]);
        // A non-finite sample is dropped by the driver (its RGB becomes 0);
        // its moments are dropped with it.
        let l_ok = if l.is_finite() { l } else { Vec3::ZERO };
        aovs[k..k + 3].copy_from_slice(&srgb_to_xyz(l_ok).to_array());
        let (first, second) = aovs.split_at_mut(half);
        for (s, f) in second.iter_mut().zip(first.iter()) {
            *s = f * f;
        }
        l
    }

    fn preprocess(
        &mut self,
        ctx: &Context,
        seed: u64,
        log: &mut Vec<String>,
    ) -> Result<(), String> {
        self.inner.preprocess(ctx, seed, log)
    }

    fn media_support(&self) -> super::MediaSupport {
        self.inner.media_support()
    }

    fn report(&self) -> serde_json::Value {
        self.inner.report()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xyz_of_white_is_d65() {
        // Mitsuba's matrix maps sRGB white to D65 (Y = 1).
        let w = srgb_to_xyz(Vec3::ONE);
        assert!(
            (w - Vec3::new(0.950456, 1.0, 1.088754)).length() < 1e-5,
            "{w}"
        );
    }

    #[test]
    fn channel_names_as_mitsuba() {
        let mut spec = IntegratorSpec {
            kind: "moment".into(),
            ..Default::default()
        };
        assert!(Moment::from_spec(&spec).is_err());
        spec.nested = Some(Box::new(IntegratorSpec {
            kind: "path".into(),
            ..Default::default()
        }));
        let m = Moment::from_spec(&spec).unwrap();
        assert_eq!(
            m.aov_names(),
            [
                "_arg_0.X",
                "_arg_0.Y",
                "_arg_0.Z",
                "m2__arg_0.X",
                "m2__arg_0.Y",
                "m2__arg_0.Z"
            ]
        );
        spec.nested.as_mut().unwrap().props.name = Some("nested".into());
        let m = Moment::from_spec(&spec).unwrap();
        assert_eq!(m.aov_names()[0], "nested.X");
    }
}
