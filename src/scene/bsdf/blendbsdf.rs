//! # `blendbsdf`: linear blend of two BSDFs
//!
//! ```xml
//! <bsdf type="blendbsdf">
//!     <float name="weight" value="0.3"/>
//!     <bsdf type="diffuse"/>
//!     <bsdf type="conductor"/>
//! </bsdf>
//! ```
//!
//! | Parameter | Type | Default |
//! |---|---|---|
//! | `weight` | `float`/`rgb` in [0, 1], or a `bitmap` texture (RGB is reduced to its luminance, as Mitsuba's `eval_1` does) | required |
//! | two nested (or referenced) BSDFs | the first at weight 0, the second at weight 1 | required |
//!
//! Mitsuba 3 `src/bsdfs/blendbsdf.cpp`: `f = (1 - w) f_0 + w f_1` with
//! `w = weight(uv)`. Sampling picks the second BSDF with probability `w`
//! and the first otherwise, then samples it. Mitsuba returns that component's
//! own weight and density; caustica returns, for a non-delta sample, the
//! blend's density `pdf = (1 - w) pdf_0 + w pdf_1` and weight
//! `f cos / pdf` (the one-sample mixture estimator, whose density is the one
//! [`super::pdf`] reports, so MIS and the chi-square test see one
//! distribution). A Dirac sample of component `k` has discrete probability
//! `w_k p_k` and weight unchanged (`w_k T / (w_k p_k)`). The sides are each
//! component's own. Nesting `null` or `mask` in a blend is refused (their
//! pass-through is decided at the intersection, which a blend cannot split).

use crate::scene::texture::TexPoint;

use super::Bsdf;
use crate::scene::texture::Texture;

/// Blend of two BSDFs.
#[derive(Clone, Debug, PartialEq)]
pub struct BlendBsdf {
    /// `weight`: `w` in `f = (1 - w) f_a + w f_b` (its luminance for RGB).
    pub weight: Texture,
    /// The first nested BSDF (at weight 0).
    pub a: Box<Bsdf>,
    /// The second nested BSDF (at weight 1).
    pub b: Box<Bsdf>,
}

impl BlendBsdf {
    /// The weight of the second BSDF at `uv`, in [0, 1].
    pub fn weight_at(&self, uv: TexPoint) -> f32 {
        let w = self.weight.eval_1(uv);
        if w.is_nan() {
            0.0
        } else {
            w.clamp(0.0, 1.0)
        }
    }
}
