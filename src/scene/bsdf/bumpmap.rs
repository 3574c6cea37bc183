//! # `bumpmap`: height-field bump map around a nested BSDF
//!
//! ```xml
//! <bsdf type="bumpmap">
//!     <texture name="arbitrary" type="bitmap">
//!         <boolean name="raw" value="true"/>
//!         <string name="filename" value="textures/bumpmap.png"/>
//!     </texture>
//!     <float name="scale" value="0.5"/>
//!     <bsdf type="roughplastic"/>
//! </bsdf>
//! ```
//!
//! | Parameter | Type | Default |
//! |---|---|---|
//! | one nested `bitmap` texture (any `name`) | the height field (its luminance) | required |
//! | one nested (or referenced) BSDF | the material whose shading frame is perturbed | required |
//! | `scale` | float | 1 |
//! | `flip_invalid_normals` | boolean | true |
//! | `use_shadowing_function` | boolean | true |
//!
//! Mitsuba 3.9.1's `src/bsdfs/bumpmap.cpp`. With `(h_u, h_v) = scale *
//! grad h(uv)` (the texture's gradient in uv,
//! [`crate::scene::texture::Bitmap::eval_1_grad`]: exact for the bilinear
//! filter, 0 for `nearest`) and `n` the shading normal, the displaced
//! surface's tangents are `dp_du' = dp_du + n (h_u - n . dp_du)` and
//! `dp_dv' = dp_dv + n (h_v - n . dp_dv)` (the derivative of the normal is
//! neglected, as Mitsuba does, so a constant offset of `h` has no effect),
//! and the bumped normal is `normalize(dp_du' x dp_dv')`, turned to the side
//! of the geometric normal. From there on as [`super::normalmap`]: the
//! invalid-normal flip, the side test, the terminator term, the nested
//! BSDF's density.
//!
//! # Differences from Mitsuba 3
//!
//! - Mitsuba builds the perturbed tangent by orthogonalising the
//!   world-space `dp_du` against the normal expressed in the local frame (a
//!   mix of coordinate systems); caustica orthogonalises `dp_du` in one
//!   frame. Only anisotropic nested BSDFs see the difference.
//! - The height texture must be a `bitmap` (Mitsuba's only texture with a
//!   gradient; others stop there with "not implemented").

use glam::{Vec2, Vec3};

use super::normalmap::Perturbed;
use super::Bsdf;
use crate::scene::shape::Interaction;
use crate::scene::texture::Bitmap;

/// Bump map around a nested BSDF.
#[derive(Clone, Debug, PartialEq)]
pub struct BumpMap {
    /// The height field (its luminance is `h(uv)`).
    pub height: std::sync::Arc<Bitmap>,
    /// `scale`: factor on the height's gradient.
    pub scale: f32,
    /// The material whose shading frame is perturbed.
    pub nested: Box<Bsdf>,
    /// `flip_invalid_normals`: turn a normal that hides the viewer half way round (see
    /// [`super::normalmap`]).
    pub flip_invalid_normals: bool,
    /// `use_shadowing_function`: apply Estevez et al.'s terminator term (see [`super::normalmap`]).
    pub use_shadowing_function: bool,
}

impl BumpMap {
    /// The bumped normal at `it` (world space, on the geometric normal's
    /// side); `None` where it is degenerate.
    pub fn normal(&self, it: &Interaction) -> Option<Vec3> {
        let g: Vec2 = self.height.eval_1_grad(it.uv) * self.scale;
        let n = it.shading.n;
        let du = it.dp_du + n * (g.x - n.dot(it.dp_du));
        let dv = it.dp_dv + n * (g.y - n.dot(it.dp_dv));
        let nb = du.cross(dv).normalize_or_zero();
        if nb == Vec3::ZERO || !nb.is_finite() {
            return None;
        }
        Some(if it.point.n.dot(nb) < 0.0 { -nb } else { nb })
    }

    /// The perturbed interaction at `it`.
    pub fn perturb(&self, it: &Interaction) -> Option<Perturbed> {
        let base = it.tangent_frame();
        let n = base.to_local(self.normal(it)?);
        Perturbed::new(
            it,
            base,
            n,
            self.flip_invalid_normals,
            self.use_shadowing_function,
        )
    }
}
