//! # `null`: an invisible surface
//!
//! ```xml
//! <shape type="obj">
//!     <string name="filename" value="bounds.obj"/>
//!     <bsdf type="null"/>
//! </shape>
//! ```
//!
//! No parameters. The surface does not interact with light at all (Mitsuba 3
//! `src/bsdfs/null.cpp`): rays pass through it unchanged. Mitsuba uses it
//! for the boundaries of participating media and for emitters that should
//! not block light; an `area` emitter on a null shape still emits.
//!
//! # How caustica makes it invisible
//!
//! Mitsuba reports a null hit to the integrator, which continues the path as
//! a Dirac transmission `wi = -wo` with weight 1 (counting a bounce, and
//! blocking shadow rays in `path`). caustica removes null shapes at the
//! intersection instead ([`crate::accel::passthrough`]): neither closest-hit
//! nor shadow rays ever report them, so every integrator (path, direct,
//! photon tracing, the irradiance cache and the photon mapper's gathers)
//! sees the scene without them, and a null shape costs no bounce. Should a
//! null interaction still be reached (an accelerator built without the
//! pass-through wrapper), [`super::sample`] continues it as Mitsuba does:
//! a delta transmission `wi = -wo` of weight 1.

use glam::Vec3;

use super::{BsdfSample, Lobe};

/// The null BSDF.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Null;

impl Null {
    /// Straight through, weight 1 (Mitsuba's `BSDFFlags::Null` sample).
    pub(super) fn sample(&self, wo: Vec3) -> Option<BsdfSample> {
        Some(BsdfSample {
            wi: -wo,
            weight: Vec3::ONE,
            pdf: 1.0,
            delta: true,
            lobe: Lobe::SpecularTransmission,
            eta: 1.0,
            null: true,
        })
    }
}
