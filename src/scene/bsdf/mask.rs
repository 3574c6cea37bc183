//! # `mask`: opacity mask (cut-outs: leaves, fences, decals)
//!
//! ```xml
//! <bsdf type="mask">
//!     <texture name="opacity" type="bitmap">
//!         <string name="filename" value="leaf_alpha.png"/>
//!         <boolean name="raw" value="true"/>
//!     </texture>
//!     <bsdf type="diffuse"/>
//! </bsdf>
//! ```
//!
//! | Parameter | Type | Default |
//! |---|---|---|
//! | `opacity` | `float`/`rgb` in [0, 1], or a `bitmap` texture (RGB is reduced to its luminance, as Mitsuba's `eval_1` does) | 0.5 |
//! | one nested (or referenced) BSDF | the material where the surface is opaque | required |
//!
//! Mitsuba 3 `src/bsdfs/mask.cpp`: a blend of the nested BSDF, with weight
//! `a = opacity(uv)`, and of the `null` BSDF (straight pass-through), with
//! weight `1 - a`: `f = a f_nested + (1 - a) delta(wi + wo)`.
//!
//! # How caustica applies it
//!
//! Mitsuba samples the pass-through as a Dirac transmission when the path
//! reaches the surface (so its shadow rays are blocked by a mask of any
//! opacity, and each crossing costs a bounce). caustica makes the choice at
//! the intersection instead ([`crate::accel::passthrough`], as pbrt-v4's
//! alpha test does): a ray, closest-hit or shadow, meets the surface with
//! probability `a` and passes through it with probability `1 - a`, decided
//! by a hash of the ray and the hit, so the same ray always gets the same
//! answer (deterministic for any thread count). Both are unbiased estimates
//! of the same model. A surface that was met scatters with the nested BSDF
//! alone, which is what [`super::eval`], [`super::pdf`] and
//! [`super::sample`] then return for a `mask`.
//!
//! After a crossing the ray leaves out the slab that Mitsuba's
//! `spawn_ray` leaves out (`(1 + max |p_i|) 8.9e-5` along the normal), so
//! a thin sheet whose two faces both carry the mask passes `1 - a` once, as
//! in Mitsuba (Bitterli's kitchen's blinds; `tests/mask_window.rs`).
//!
//! Where Mitsuba 3.9.1 is not the reference: its `path` zeroes a sample
//! whose only interaction was a pass-through (`valid_ray` in `path.cpp`),
//! the light gathered at the mask before it included, so a directly lit
//! mask with nothing behind it renders at `a^2` of its opaque value; the
//! exact value, which caustica gives (and Mitsuba's `direct`), is `a`.

use crate::scene::texture::TexPoint;

use super::Bsdf;
use crate::scene::texture::Texture;

/// Opacity mask around a nested BSDF.
#[derive(Clone, Debug, PartialEq)]
pub struct Mask {
    /// `opacity`: probability that a ray meets the nested BSDF rather than passes through.
    pub opacity: Texture,
    /// The BSDF where the surface is opaque.
    pub nested: Box<Bsdf>,
}

impl Mask {
    /// The opacity at `uv`, in [0, 1].
    pub fn opacity_at(&self, uv: TexPoint) -> f32 {
        let a = self.opacity.eval_1(uv);
        if a.is_nan() {
            0.0
        } else {
            a.clamp(0.0, 1.0)
        }
    }
}
