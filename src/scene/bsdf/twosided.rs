//! # `twosided`: two-sided BRDF adapter
//!
//! ```xml
//! <bsdf type="twosided">
//!     <bsdf type="diffuse">
//!         <rgb name="reflectance" value="0.4"/>
//!     </bsdf>
//! </bsdf>
//! ```
//!
//! | Content | |
//! |---|---|
//! | one nested (or referenced) BSDF | used on both sides |
//! | two nested (or referenced) BSDFs | the first on the front side, the second on the back |
//!
//! No parameters. One-sided materials (`diffuse`, `conductor`,
//! `roughconductor`, `plastic`) are black seen from the back; this adapter
//! makes them reflect on both sides, which helps with geometry that is not
//! closed or consistently oriented. A nested material with a transmission
//! component (`dielectric`) is an error, as in Mitsuba ("Only materials
//! without a transmission component can be nested!"), and so are zero or more
//! than two nested BSDFs.
//!
//! # Maths
//!
//! Seen from the back (`cos theta_o < 0` in the shading frame; Mitsuba 3
//! `src/bsdfs/twosided.cpp`), the nested BSDF is evaluated in the frame
//! mirrored through the tangent plane, `(s, t, n) -> (s, t, -n)` (local
//! `z -> -z`), with the geometric normal flipped alike:
//! `f_2(wo, wi) = f_back(M wo, M wi)` with `M = diag(1, 1, -1)`. With one
//! nested BSDF, `cos theta_o = 0` counts as the front (Mitsuba's `abs`); with
//! two, it is neither side and gives nothing.

use super::Bsdf;
use crate::geometry::Frame;
use crate::scene::shape::Interaction;

/// Front and (optional, else the front's) back BSDF.
#[derive(Clone, Debug, PartialEq)]
pub struct TwoSided {
    /// The BSDF of the front side.
    pub front: Box<Bsdf>,
    /// The BSDF of the back side, if it differs from the front's.
    pub back: Option<Box<Bsdf>>,
}

/// `it` seen from the other side: shading normal and geometric normal
/// negated, tangents kept (so anisotropy keeps its directions).
pub fn flipped(it: &Interaction) -> Interaction {
    let mut f = *it;
    f.shading = Frame {
        s: it.shading.s,
        t: it.shading.t,
        n: -it.shading.n,
    };
    f.point.n = -it.point.n;
    f
}

impl TwoSided {
    /// The nested BSDF that applies at `it` and the interaction to evaluate
    /// it with (flipped on the back side); `None` when `wo` lies in the
    /// tangent plane and the sides differ.
    pub fn resolve(&self, it: &Interaction) -> Option<(&Bsdf, Interaction)> {
        let c = it.shading.n.dot(it.wo);
        match &self.back {
            None => {
                if c >= 0.0 {
                    Some((&self.front, *it))
                } else {
                    Some((&self.front, flipped(it)))
                }
            }
            Some(back) => {
                if c > 0.0 {
                    Some((&self.front, *it))
                } else if c < 0.0 {
                    Some((back, flipped(it)))
                } else {
                    None
                }
            }
        }
    }
}
