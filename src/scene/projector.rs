//! Mitsuba 3's `projector` emitter (`src/emitters/projector.cpp`): a
//! pinhole that projects a texture into the scene, the reciprocal of the
//! `perspective` camera (same pixel-to-direction mapping).
//!
//! Parameters (as Mitsuba 3.9.1 documents them):
//!
//! | name | type | meaning |
//! |---|---|---|
//! | `irradiance` | texture or colour | irradiance on the virtual image plane at local `z = 1` (a `bitmap`, or a constant; default 1) |
//! | `scale` | float | factor on `irradiance` (default 1) |
//! | `to_world` | transform | projector-to-world; it looks along local +z (default identity) |
//! | `fov` | float | field of view in degrees, in (0, 180) |
//! | `focal_length` | string | instead of `fov`: 35 mm-equivalent focal length (default `50mm`, diagonal) |
//! | `fov_axis` | string | with `fov` only: `x` (default), `y`, `diagonal`, `smaller`, `larger` |
//!
//! The image plane's aspect is the texture's (1 for a constant). A point at
//! local `(x, y, z)`, `z > 0`, sees the texture at
//! `uv = (1/2 - x / (2 z tan_x), 1/2 - y / (2 z tan_y))` (Mitsuba's
//! `perspective_projection`, `u = 0` at the film's left, `v = 0` at its top)
//! and receives, from a delta in position, the incident radiance-times-solid
//! angle `E(uv) pi scale / (z^2 cos theta)` (theta from the axis; Mitsuba's
//! `sample_direction`), so that a plane at `z = 1` facing the projector gets
//! irradiance `pi scale E(uv)`. The emitted flux is therefore
//! `pi scale A mean(E)`, `A = 4 tan_x tan_y` the image plane's area at
//! `z = 1`; photons leave with directions through a point of the image
//! plane drawn with density `pdf(uv)` and power `E(uv) pi scale A / pdf(uv)`
//! (Mitsuba's `sample_ray`). Mitsuba's other projector parameters (film
//! crop, clip planes) do not exist: anything else is refused at load.

use std::f32::consts::PI;

use glam::{Mat4, Vec2, Vec3};

use super::texture::{luminance, Texture};
use super::Spectrum;

/// A `projector` emitter (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct Projector {
    /// Projector-to-world (Mitsuba's `to_world`).
    pub to_world: Mat4,
    /// Its inverse.
    pub to_local: Mat4,
    /// Irradiance on the image plane at local `z = 1`.
    pub irradiance: Texture,
    /// Mitsuba's `scale`.
    pub scale: f32,
    /// Tangents of half the field of view along x and y.
    pub tan_half: Vec2,
}

impl Projector {
    /// A projector; `tan_half` from the field of view and the texture's
    /// aspect (see `Camera::new`). `None` for a singular or non-finite
    /// transform or a non-finite or negative scale.
    pub fn new(to_world: Mat4, irradiance: Texture, scale: f32, tan_half: Vec2) -> Option<Self> {
        if !to_world.is_finite() || to_world.determinant().abs() < 1e-30 {
            return None;
        }
        if !(scale >= 0.0
            && scale.is_finite()
            && tan_half.is_finite()
            && tan_half.min_element() > 0.0)
        {
            return None;
        }
        Some(Projector {
            to_world,
            to_local: to_world.inverse(),
            irradiance,
            scale,
            tan_half,
        })
    }

    /// The pinhole (Mitsuba's `to_world.translation()`).
    pub fn position(&self) -> Vec3 {
        self.to_world.w_axis.truncate()
    }

    /// Area of the image rectangle on the plane `z = 1` (Mitsuba's
    /// `m_sensor_area`).
    pub fn sensor_area(&self) -> f32 {
        4.0 * self.tan_half.x * self.tan_half.y
    }

    /// The texture's resolution as Mitsuba's `Texture::resolution` gives it:
    /// a bitmap's size, else 1 x 1 (the aspect of the image plane).
    pub fn resolution(t: &Texture) -> (u32, u32) {
        match t {
            Texture::Bitmap(b) => (b.width as u32, b.height as u32),
            _ => (1, 1),
        }
    }

    /// Emitted flux (luminance): `pi scale A mean(lum E)`.
    pub fn power(&self) -> f32 {
        let mean = match &self.irradiance {
            Texture::Constant(c) => luminance(*c),
            t => t.mean(),
        };
        PI * self.scale * self.sensor_area() * mean
    }

    /// Per-texel weights for drawing image-plane points in proportion to
    /// the irradiance: for a bitmap looked up without a uv transform, the
    /// largest luminance among each texel and its eight neighbours (with the
    /// bitmap's wrap mode), which is positive wherever the bilinear lookup
    /// can be, so that the estimator stays unbiased; `None` (draw uniformly)
    /// otherwise. Returns (width, height, weights row-major, row 0 at v = 0).
    pub fn sampling_weights(&self) -> Option<(usize, usize, Vec<f64>)> {
        let Texture::Bitmap(b) = &self.irradiance else {
            return None;
        };
        if b.to_uv != glam::Affine2::IDENTITY {
            return None;
        }
        let (w, h) = (b.width, b.height);
        let lum: Vec<f32> = b.texels.iter().map(|&c| luminance(c).max(0.0)).collect();
        let at = |x: i64, y: i64| lum[b.wrap.wrap(y, h as i64) * w + b.wrap.wrap(x, w as i64)];
        let mut out = Vec::with_capacity(w * h);
        for y in 0..h as i64 {
            for x in 0..w as i64 {
                let mut m = 0.0f32;
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        m = m.max(at(x + dx, y + dy));
                    }
                }
                out.push(m as f64);
            }
        }
        Some((w, h, out))
    }

    /// The image-plane coordinates of world point `p`, and `p`'s local
    /// depth `z`; `None` behind the projector or outside its image.
    pub fn uv_of(&self, p: Vec3) -> Option<(Vec2, f32)> {
        let l = self.to_local.transform_point3(p);
        if !(l.z > 0.0) {
            return None;
        }
        let uv = Vec2::new(
            0.5 - 0.5 * l.x / (l.z * self.tan_half.x),
            0.5 - 0.5 * l.y / (l.z * self.tan_half.y),
        );
        (uv.min_element() >= 0.0 && uv.max_element() <= 1.0).then_some((uv, l.z))
    }

    /// What a point `p` receives from the projector (Mitsuba's
    /// `sample_direction` weight): the unit direction toward the pinhole,
    /// the distance, and `E(uv) pi scale / (z^2 cos theta)`. `None` where
    /// the projector sends nothing.
    pub fn incident(&self, p: Vec3) -> Option<(Vec3, f32, Spectrum)> {
        let (uv, z) = self.uv_of(p)?;
        let d = self.position() - p;
        let dist = d.length();
        if !(dist > 0.0 && dist.is_finite()) {
            return None;
        }
        let wi = d / dist;
        let cos = -self.to_world.transform_vector3(Vec3::Z).dot(wi);
        if !(cos > 0.0) {
            return None;
        }
        let e = self.irradiance.eval_uv(uv) * (PI * self.scale / (z * z * cos));
        (e.is_finite() && e.max_element() > 0.0).then_some((wi, dist, e))
    }

    /// A photon through image-plane point `uv` drawn with density `pdf`
    /// over `[0,1]^2`: its world direction and its power
    /// `E(uv) pi scale A / pdf` (Mitsuba's `sample_ray`).
    pub fn emit(&self, uv: Vec2, pdf: f32) -> Option<(Vec3, Spectrum)> {
        if !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        let local = Vec3::new(
            (1.0 - 2.0 * uv.x) * self.tan_half.x,
            (1.0 - 2.0 * uv.y) * self.tan_half.y,
            1.0,
        );
        let d = self
            .to_world
            .transform_vector3(local.normalize())
            .normalize_or_zero();
        let power = self.irradiance.eval_uv(uv) * (PI * self.scale * self.sensor_area() / pdf);
        (d != Vec3::ZERO && power.is_finite() && power.max_element() > 0.0).then_some((d, power))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn proj() -> Projector {
        let to_world =
            crate::scene::transform::look_at(Vec3::new(0.3, -0.2, 2.0), Vec3::ZERO, Some(Vec3::Y))
                .unwrap();
        Projector::new(
            to_world,
            Texture::Constant(Vec3::new(1.0, 0.5, 0.25)),
            2.0,
            Vec2::new(0.6, 0.4),
        )
        .unwrap()
    }

    #[test]
    fn emitted_directions_project_back_to_their_uv() {
        let p = proj();
        for &(u, v) in &[(0.1f32, 0.2f32), (0.5, 0.5), (0.9, 0.05), (0.02, 0.97)] {
            let (d, _) = p.emit(Vec2::new(u, v), 1.0).unwrap();
            let x = p.position() + d * 3.7;
            let (uv, _) = p.uv_of(x).unwrap();
            assert!((uv - Vec2::new(u, v)).abs().max_element() < 1e-5, "{uv}");
        }
    }

    #[test]
    fn a_plane_at_unit_depth_receives_pi_scale_e() {
        // A plane at local z = 1, facing the pinhole: irradiance
        // incident * cos(theta) = pi scale E everywhere in the image.
        let p = proj();
        let n = p.to_world.transform_vector3(Vec3::Z);
        for &(x, y) in &[(0.0f32, 0.0f32), (0.5, -0.3), (-0.55, 0.35)] {
            let q = p.to_world.transform_point3(Vec3::new(x, y, 1.0));
            let (wi, _, e) = p.incident(q).unwrap();
            let irr = e * (-wi).dot(n);
            let want = Vec3::new(1.0, 0.5, 0.25) * (PI * 2.0);
            assert!(
                (irr - want).abs().max_element() < 1e-4 * want.x,
                "{irr} {want}"
            );
        }
        // Outside the image (|x| > tan_x at z = 1) and behind: nothing.
        assert!(p
            .incident(p.to_world.transform_point3(Vec3::new(0.61, 0.0, 1.0)))
            .is_none());
        assert!(p
            .incident(p.to_world.transform_point3(Vec3::new(0.0, 0.0, -1.0)))
            .is_none());
    }

    #[test]
    fn flux_from_photons_equals_power() {
        // Uniform uv: each photon carries E pi scale A; their mean is the
        // flux pi scale A E, and `power` is its luminance.
        let p = proj();
        let (_, w) = p.emit(Vec2::new(0.3, 0.7), 1.0).unwrap();
        assert!((luminance(w) - p.power()).abs() < 1e-5 * p.power());
    }
}
