//! Mitsuba 3's `depth` integrator: the distance along the camera ray to the
//! first surface it meets, as a grey image; 0 where it meets none.
//!
//! ```xml
//! <integrator type="depth"/>    <!-- no parameters -->
//! ```
//!
//! As Mitsuba's `depth.cpp`: the preliminary intersection's `t`, measured
//! from the ray's origin at the sensor's near-clip point (so it is the
//! [`super::aov`] integrator's `depth` channel). One difference: caustica's
//! ray queries pass through `null` surfaces and the clear parts of `mask`
//! ones for every integrator ([`crate::accel::passthrough`]), so the depth
//! is that of the first surface behind them, where Mitsuba's
//! `ray_intersect_preliminary` stops at them. A debugging view: no light
//! is traced.

use glam::Vec3;

use super::{check_params, Context, Integrator, Stats};
use crate::geometry::Ray;
use crate::sampling::Sampler;
use crate::scene::IntegratorSpec;

/// Mitsuba 3's `depth` integrator: the camera ray's first hit distance.
pub struct DepthIntegrator;

impl DepthIntegrator {
    /// Build from `<integrator type="depth">` (it takes no parameters).
    pub fn from_spec(spec: &IntegratorSpec) -> Result<DepthIntegrator, String> {
        check_params("depth", &spec.props, &[])?;
        if spec.nested.is_some() {
            return Err("integrator 'depth' takes no nested integrator".into());
        }
        Ok(DepthIntegrator)
    }
}

impl Integrator for DepthIntegrator {
    fn name(&self) -> &'static str {
        "depth"
    }

    fn li(&self, ctx: &Context, ray: &Ray, _sampler: &mut Sampler, stats: &mut Stats) -> Vec3 {
        stats.rays += 1;
        match ctx.accel.intersect(ray) {
            Some(h) => Vec3::splat(h.t - ray.tmin),
            None => Vec3::ZERO,
        }
    }
}
