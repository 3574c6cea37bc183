//! # `normalmap`: tangent-space normal map around a nested BSDF
//!
//! ```xml
//! <bsdf type="normalmap">
//!     <texture name="normalmap" type="bitmap">
//!         <boolean name="raw" value="true"/>
//!         <string name="filename" value="textures/normalmap.png"/>
//!     </texture>
//!     <bsdf type="roughplastic"/>
//! </bsdf>
//! ```
//!
//! | Parameter | Type | Default |
//! |---|---|---|
//! | `normalmap` | `bitmap` texture (give it `raw="true"`: the RGB values are directions, not colours) | required |
//! | one nested (or referenced) BSDF | the material whose shading frame is perturbed | required |
//! | `flip_invalid_normals` | boolean | true |
//! | `use_shadowing_function` | boolean | true |
//!
//! Mitsuba 3.9.1's `src/bsdfs/normalmap.cpp`. The texel's RGB in `[0, 1]` is
//! the normal `n = 2 rgb - 1` in the shading frame of Mitsuba's convention,
//! [`Interaction::tangent_frame`] (x along `dp/du`, z the shading normal).
//! With `flip_invalid_normals`, a normal that puts the viewer `wo` on its
//! other side (`cos theta_o (wo . n) <= 0`) is turned half way round the
//! shading normal (`(-n_x, -n_y, n_z)`). The perturbed frame is
//! `(normalize(x - n n_x), n x s, n)` in that frame. The nested BSDF is
//! evaluated in it; a direction `wi` counts only if it is on the same side
//! of the shading normal and of the perturbed one; with
//! `use_shadowing_function` the value is multiplied by Estevez et al.'s
//! terminator term (Ray Tracing Gems, 2019, ch. 12)
//! `2 / (1 + sqrt(1 + a^2 tan^2 theta_i))`, `a^2 = min(1, tan^2 theta_n / 8)`
//! (`normalmap_helpers.h`). Density: the nested one (the terminator term
//! multiplies `eval` and the sample weight alike).
//!
//! Photon mapping sees what the nested BSDF is (delta, smooth,
//! transmitting); the irradiance cache does not treat a normal-mapped
//! `diffuse` as Lambertian (its value depends on the perturbed normal).
//! Nesting `null` or `mask` is refused (their pass-through is decided at the
//! intersection).

use glam::Vec3;

use super::Bsdf;
use crate::geometry::Frame;
use crate::scene::shape::Interaction;
use crate::scene::texture::Texture;

/// Normal map around a nested BSDF.
#[derive(Clone, Debug, PartialEq)]
pub struct NormalMap {
    /// The tangent-space normals (`n = 2 rgb - 1`).
    pub normalmap: Texture,
    /// The material whose shading frame is perturbed.
    pub nested: Box<Bsdf>,
    /// `flip_invalid_normals`: turn a normal that hides the viewer half way round the shading
    /// normal.
    pub flip_invalid_normals: bool,
    /// `use_shadowing_function`: multiply by Estevez et al.'s terminator term (Ray Tracing Gems,
    /// ch. 12).
    pub use_shadowing_function: bool,
}

/// The interaction the nested BSDF of a `normalmap` or `bumpmap` is
/// evaluated with, and what the side test and terminator term need.
pub struct Perturbed {
    /// `it` with the perturbed shading frame (and `dp_du`/`dp_dv` along its
    /// tangents, so a nested anisotropic BSDF uses them).
    pub it: Interaction,
    /// The unperturbed shading normal (world).
    base_n: Vec3,
    /// `tan^2` of the perturbed normal in the unperturbed frame's terms,
    /// through Estevez's `a^2`, or `None` without the shadowing function.
    alpha2: Option<f32>,
}

impl Perturbed {
    /// `it` perturbed to the normal `n_rel` given in the frame `base`
    /// (`base.n == it.shading.n`), after the optional flip of invalid
    /// normals; `None` for a zero or non-finite normal.
    pub fn new(
        it: &Interaction,
        base: Frame,
        n_rel: Vec3,
        flip: bool,
        shadowing: bool,
    ) -> Option<Self> {
        let mut n = n_rel;
        if flip {
            let wo = base.to_local(it.wo);
            if wo.z * wo.dot(n) <= 0.0 {
                n = Vec3::new(-n.x, -n.y, n.z);
            }
        }
        let n = n.normalize_or_zero();
        if n == Vec3::ZERO || !n.is_finite() {
            return None;
        }
        let s = (Vec3::X - n * n.x).normalize_or_zero();
        let f = if s == Vec3::ZERO {
            Frame::from_normal(n)
        } else {
            Frame {
                s,
                t: n.cross(s),
                n,
            }
        };
        let shading = Frame {
            s: base.to_world(f.s),
            t: base.to_world(f.t),
            n: base.to_world(f.n),
        };
        let mut p = *it;
        p.shading = shading;
        p.dp_du = shading.s;
        p.dp_dv = shading.t;
        let alpha2 = shadowing.then(|| (0.125 * tan2(n.z)).min(1.0));
        Some(Perturbed {
            it: p,
            base_n: base.n,
            alpha2,
        })
    }

    /// `wi` on the same side of the unperturbed and the perturbed normal.
    pub fn side_ok(&self, wi: Vec3) -> bool {
        wi.dot(self.base_n) * wi.dot(self.it.shading.n) > 0.0
    }

    /// The terminator term for `wi` (1 without the shadowing function).
    pub fn term(&self, wi: Vec3) -> f32 {
        match self.alpha2 {
            None => 1.0,
            Some(a2) => {
                let t2 = tan2(wi.dot(self.base_n));
                let v = 2.0 / (1.0 + (1.0 + a2 * t2).sqrt());
                if v.is_finite() {
                    v
                } else {
                    0.0
                }
            }
        }
    }
}

/// `tan^2` of the angle whose cosine is `c` (Mitsuba's `tan_theta_2`).
fn tan2(c: f32) -> f32 {
    (1.0 - c * c).max(0.0) / (c * c)
}

impl NormalMap {
    /// The perturbed interaction at `it`.
    pub fn perturb(&self, it: &Interaction) -> Option<Perturbed> {
        let base = it.tangent_frame();
        let n = self.normalmap.eval(it.tex()) * 2.0 - Vec3::ONE;
        Perturbed::new(
            it,
            base,
            n,
            self.flip_invalid_normals,
            self.use_shadowing_function,
        )
    }
}
