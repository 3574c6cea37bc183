//! `principled` and `principledthin` (see [`bsdfs::principled`] and
//! [`bsdfs::principledthin`]): Disney's BSDFs, whose lobes are off unless
//! their parameter is given.

use super::super::super::bsdf as bsdfs;
use super::super::super::texture::Texture;
use super::super::super::{Bsdf, SceneError};
use super::super::params::Params;
use super::super::parse::PValue;
use super::Builder;

impl<'p, 'a, 'i> Builder<'p, 'a, 'i> {
    /// A `principled` lobe parameter: `None` when absent or given as the
    /// float 0 (Mitsuba's `get_flag`: the lobe is off), else its texture.
    fn lobe_texture(
        &mut self,
        pr: &mut Params<'p, 'a, 'i>,
        o: usize,
        used: &mut [bool],
        name: &'static str,
        max: f32,
    ) -> Result<Option<Texture>, SceneError> {
        let child = self.p.objects[o]
            .children
            .iter()
            .any(|c| c.name.as_deref() == Some(name));
        let zero = matches!(pr.get(name).map(|p| &p.value), Some(PValue::Float(f)) if *f == 0.0);
        let given = child || (pr.has(name) && !zero);
        let t = self.color_texture(pr, o, used, name, 0.0, Some(max))?;
        Ok(given.then_some(t))
    }

    /// `principled` (see [`bsdfs::principled`]).
    pub(super) fn principled(
        &mut self,
        pr: &mut Params<'p, 'a, 'i>,
        o: usize,
        used: &mut [bool],
    ) -> Result<Bsdf, SceneError> {
        let base_color = self.color_texture(pr, o, used, "base_color", 0.5, Some(1.0))?;
        let roughness = self.color_texture(pr, o, used, "roughness", 0.5, Some(1.0))?;
        let anisotropic = self.lobe_texture(pr, o, used, "anisotropic", 1.0)?;
        let metallic = self.lobe_texture(pr, o, used, "metallic", 1.0)?;
        let spec_trans = self.lobe_texture(pr, o, used, "spec_trans", 1.0)?;
        let spec_tint = self.lobe_texture(pr, o, used, "spec_tint", 1.0)?;
        let sheen = self.lobe_texture(pr, o, used, "sheen", 1.0)?;
        let sheen_tint = self.lobe_texture(pr, o, used, "sheen_tint", 1.0)?;
        let flatness = self.lobe_texture(pr, o, used, "flatness", 1.0)?;
        let clearcoat = self.lobe_texture(pr, o, used, "clearcoat", 1.0)?;
        let clearcoat_gloss = self.color_texture(pr, o, used, "clearcoat_gloss", 0.0, Some(1.0))?;
        let rate = |pr: &mut Params<'p, 'a, 'i>, name: &'static str| -> Result<f32, SceneError> {
            let v = pr.float(name)?.unwrap_or(1.0) as f32;
            if !(v >= 0.0 && v.is_finite()) {
                return Err(self.err(
                    pr.node(name),
                    format!("parameter '{name}' of bsdf type 'principled' must be finite and non-negative, got {v}"),
                ));
            }
            Ok(v)
        };
        let diffuse_sampling_rate = rate(pr, "diffuse_reflectance_sampling_rate")?;
        let specular_sampling_rate = rate(pr, "main_specular_sampling_rate")?;
        let clearcoat_sampling_rate = rate(pr, "clearcoat_sampling_rate")?;
        let has_eta = pr.has("eta");
        let has_specular = pr.has("specular");
        if has_eta && has_specular {
            return Err(self.err(
                pr.node("specular"),
                "bsdf type 'principled': specify either 'eta' or 'specular', not both",
            ));
        }
        let eta = if has_eta {
            let e = pr.float("eta")?.unwrap_or(1.5) as f32;
            if !(e > 0.0 && e.is_finite()) {
                return Err(self.err(
                    pr.node("eta"),
                    format!("parameter 'eta' of bsdf type 'principled' must be positive and finite, got {e}"),
                ));
            }
            // Mitsuba: eta = 1 is not plausible for transmission.
            if spec_trans.is_some() && e == 1.0 {
                1.001
            } else {
                e
            }
        } else {
            let mut sp = pr.float("specular")?.unwrap_or(0.5) as f32;
            if !(0.0..1.0).contains(&(0.08 * sp)) || !sp.is_finite() {
                return Err(self.err(
                    pr.node("specular"),
                    format!("parameter 'specular' of bsdf type 'principled' must lie in [0, 12.5), got {sp}"),
                ));
            }
            if spec_trans.is_some() && sp == 0.0 {
                sp = 1e-3;
            }
            bsdfs::Principled::eta_from_specular(sp)
        };
        Ok(Bsdf::Principled(bsdfs::Principled {
            base_color,
            roughness,
            anisotropic,
            metallic,
            spec_trans,
            spec_tint,
            sheen,
            sheen_tint,
            flatness,
            clearcoat,
            clearcoat_gloss,
            eta,
            diffuse_sampling_rate,
            specular_sampling_rate,
            clearcoat_sampling_rate,
        }))
    }

    /// `principledthin` (see [`bsdfs::principledthin`]).
    pub(super) fn principled_thin(
        &mut self,
        pr: &mut Params<'p, 'a, 'i>,
        o: usize,
        used: &mut [bool],
    ) -> Result<Bsdf, SceneError> {
        let base_color = self.color_texture(pr, o, used, "base_color", 0.5, Some(1.0))?;
        let roughness = self.color_texture(pr, o, used, "roughness", 0.5, Some(1.0))?;
        let anisotropic = self.lobe_texture(pr, o, used, "anisotropic", 1.0)?;
        let spec_trans = self.lobe_texture(pr, o, used, "spec_trans", 1.0)?;
        let spec_tint = self.lobe_texture(pr, o, used, "spec_tint", 1.0)?;
        let sheen = self.lobe_texture(pr, o, used, "sheen", 1.0)?;
        let sheen_tint = self.lobe_texture(pr, o, used, "sheen_tint", 1.0)?;
        let flatness = self.lobe_texture(pr, o, used, "flatness", 1.0)?;
        // Mitsuba documents diff_trans in [0, 2] (2: all diffuse light
        // transmitted).
        let diff_trans = self.lobe_texture(pr, o, used, "diff_trans", 2.0)?;
        let eta = self.color_texture(pr, o, used, "eta", 1.5, None)?;
        if let Texture::Constant(e) = &eta {
            if !(e.min_element() > 0.0 && e.is_finite()) {
                return Err(self.err(
                    pr.node("eta"),
                    format!("parameter 'eta' of bsdf type 'principledthin' must be positive and finite, got {}", e.x),
                ));
            }
        }
        let rate = |pr: &mut Params<'p, 'a, 'i>, name: &'static str| -> Result<f32, SceneError> {
            let v = pr.float(name)?.unwrap_or(1.0) as f32;
            if !(v >= 0.0 && v.is_finite()) {
                return Err(self.err(
                    pr.node(name),
                    format!("parameter '{name}' of bsdf type 'principledthin' must be finite and non-negative, got {v}"),
                ));
            }
            Ok(v)
        };
        Ok(Bsdf::PrincipledThin(bsdfs::PrincipledThin {
            base_color,
            roughness,
            anisotropic,
            spec_trans,
            spec_tint,
            sheen,
            sheen_tint,
            flatness,
            diff_trans,
            eta,
            diffuse_reflectance_sampling_rate: rate(pr, "diffuse_reflectance_sampling_rate")?,
            specular_reflectance_sampling_rate: rate(pr, "specular_reflectance_sampling_rate")?,
            specular_transmittance_sampling_rate: rate(pr, "specular_transmittance_sampling_rate")?,
            diffuse_transmittance_sampling_rate: rate(pr, "diffuse_transmittance_sampling_rate")?,
        }))
    }
}
