//! Emitters (top-level ones; `area` is read with its shape): one match arm
//! per type in [`Builder::make_emitter`].

use glam::{Mat4, Vec3};

use super::super::super::camera::Camera;
use super::super::super::projector::Projector;
use super::super::super::texture::Texture;
use super::super::super::{Emitter, SceneError};
use super::super::params::Params;
use super::Builder;

impl<'p, 'a, 'i> Builder<'p, 'a, 'i> {
    /// A top-level emitter. One match arm per emitter type.
    pub(super) fn make_emitter(&mut self, o: usize) -> Result<Emitter, SceneError> {
        let p = self.p;
        let obj = &p.objects[o];
        let mut pr = Params::new(p, o);
        // Nested objects taken as parameters (textures).
        let mut used = vec![false; obj.children.len()];
        let e = match obj.kind.as_str() {
            "point" => {
                let position = pr.point("position")?;
                let to_world = pr.transform("to_world")?;
                let intensity = pr.color("intensity", 1.0, None)?;
                let position = match (position, to_world) {
                    (Some(_), Some(_)) => {
                        return Err(self.err(
                            obj.node,
                            "point emitter: only one of the parameters 'position' and 'to_world' can be specified",
                        ))
                    }
                    (Some(p), None) => p,
                    (None, Some(m)) => m.transform_point3(Vec3::ZERO),
                    (None, None) => Vec3::ZERO,
                };
                Emitter::Point {
                    position,
                    intensity,
                }
            }
            "constant" => Emitter::Constant {
                radiance: pr.color("radiance", 1.0, None)?,
            },
            "spot" => {
                let to_world = pr.transform("to_world")?.unwrap_or(Mat4::IDENTITY);
                let intensity = pr.color("intensity", 1.0, None)?;
                let cutoff = pr.float("cutoff_angle")?.unwrap_or(20.0);
                let beam = pr.float("beam_width")?.unwrap_or(cutoff * 0.75);
                let has_texture = pr.has("texture")
                    || obj.children.iter().any(|c| c.name.as_deref() == Some("texture"));
                let texture = if has_texture {
                    let t = self.color_texture(&mut pr, o, &mut used, "texture", 1.0, None)?;
                    // Mitsuba 3: "The parameter 'texture' must be spatially
                    // varying (e.g. bitmap type)!"
                    if !matches!(t, Texture::Bitmap(_) | Texture::Checkerboard(_))
                        || t.needs_position()
                    {
                        return Err(self.err(
                            pr.node("texture"),
                            "spot emitter: the parameter 'texture' must be spatially varying (a bitmap or checkerboard texture), as in Mitsuba 3",
                        ));
                    }
                    Some(t)
                } else {
                    None
                };
                // Mitsuba 3 asserts only beam_width <= cutoff_angle: a cone
                // wider than a hemisphere (up to 180 degrees, the whole
                // sphere) is sampled and falls off as a narrow one does. A
                // texture is projected through tan(cutoff_angle), which needs
                // a cone no wider than a hemisphere.
                let max_cutoff = if texture.is_some() { 90.0 } else { 180.0 };
                if !(cutoff > 0.0 && cutoff <= max_cutoff && beam > 0.0 && beam <= cutoff) {
                    return Err(self.err(
                        obj.node,
                        format!(
                            "spot emitter: need 0 < beam_width <= cutoff_angle <= {max_cutoff} degrees{}, got beam_width={beam}, cutoff_angle={cutoff}",
                            if texture.is_some() { " (90 with a texture, which is projected through tan(cutoff_angle))" } else { "" }
                        ),
                    ));
                }
                if !to_world.is_finite() || to_world.determinant().abs() < 1e-30 {
                    return Err(self.err(obj.node, "spot emitter: to_world is singular or not finite"));
                }
                Emitter::Spot {
                    to_world,
                    intensity,
                    cutoff_angle: (cutoff as f32).to_radians(),
                    beam_width: (beam as f32).to_radians(),
                    texture,
                }
            }
            "projector" => {
                let irradiance =
                    self.color_texture(&mut pr, o, &mut used, "irradiance", 1.0, None)?;
                if matches!(irradiance, Texture::MeshAttribute(_)) {
                    return Err(self.err(
                        obj.node,
                        "projector emitter: 'irradiance' must be a bitmap, checkerboard or constant (a mesh_attribute has no meaning on the image plane)",
                    ));
                }
                if irradiance.needs_position() {
                    return Err(self.err(
                        obj.node,
                        "projector emitter: 'irradiance' must be a bitmap, checkerboard or constant (a 'volume' texture needs a surface point, which the image plane does not have)",
                    ));
                }
                let scale = pr.float("scale")?.unwrap_or(1.0);
                if !(scale >= 0.0 && scale.is_finite()) {
                    return Err(self.err(
                        pr.node("scale"),
                        format!("projector emitter: scale must be finite and >= 0, got {scale}"),
                    ));
                }
                let to_world = pr.transform("to_world")?.unwrap_or(Mat4::IDENTITY);
                let fov_node = pr.node("fov");
                let (fov, axis) = self.field_of_view(&mut pr, obj.node)?;
                // Mitsuba: the image plane has the texture's aspect.
                let (w, h) = Projector::resolution(&irradiance);
                let cam = Camera::new(to_world, fov as f32, axis, w, h, 1e-4, 1e4)
                    .map_err(|e| self.err(fov_node, e.replace("perspective camera", "projector emitter")))?;
                let tan_half = glam::Vec2::new(cam.tan_half_x, cam.tan_half_y);
                let proj = Projector::new(to_world, irradiance, scale as f32, tan_half)
                    .ok_or_else(|| self.err(obj.node, "projector emitter: to_world is singular or not finite"))?;
                Emitter::Projector(std::sync::Arc::new(proj))
            }
            "directional" => {
                let dir = pr.point("direction")?;
                let to_world = pr.transform("to_world")?;
                let irradiance = pr.color("irradiance", 1.0, None)?;
                let d = match (dir, to_world) {
                    (Some(_), Some(_)) => {
                        return Err(self.err(
                            obj.node,
                            "directional emitter: only one of 'direction' and 'to_world' can be specified",
                        ))
                    }
                    (Some(d), None) => d,
                    (None, Some(m)) => m.transform_vector3(Vec3::Z),
                    (None, None) => Vec3::Z,
                };
                let d = d.normalize_or_zero();
                if d == Vec3::ZERO || !d.is_finite() {
                    return Err(self.err(obj.node, "directional emitter: the direction must be a non-zero vector"));
                }
                Emitter::Directional {
                    direction: d,
                    irradiance,
                }
            }
            "envmap" => {
                let filename_node = pr.node("filename");
                let filename = pr.string("filename")?.ok_or_else(|| {
                    self.err(obj.node, "envmap emitter needs <string name=\"filename\" value=\"...\"/>")
                })?;
                let scale = pr.float("scale")?.unwrap_or(1.0);
                if !(scale >= 0.0 && scale.is_finite()) {
                    return Err(self.err(obj.node, format!("envmap emitter: scale must be finite and >= 0, got {scale}")));
                }
                let to_world = pr.transform("to_world")?.unwrap_or(Mat4::IDENTITY);
                if !to_world.is_finite() || to_world.determinant().abs() < 1e-30 {
                    return Err(self.err(obj.node, "envmap emitter: to_world is singular or not finite"));
                }
                let path = p.resolve(&filename);
                let image = crate::scene::light::load_envmap(&path)
                    .map_err(|e| self.err(filename_node, format!("envmap emitter: {e}")))?;
                Emitter::Envmap {
                    image: std::sync::Arc::new(image),
                    scale: scale as f32,
                    to_world,
                }
            }
            "area" => {
                return Err(self.err(
                    obj.node,
                    "an area emitter must be nested inside the <shape> that emits",
                ))
            }
            other => {
                return Err(self.err(
                    obj.node,
                    format!("unsupported emitter type '{other}'; supported: point, spot, projector, directional, constant, envmap, area (inside a shape)"),
                ))
            }
        };
        pr.sampling_weight()?;
        pr.finish()?;
        if let Some(i) = used.iter().position(|u| !u) {
            let c = &obj.children[i];
            let what = self.describe_child(c)?;
            return Err(self.err(
                c.node,
                format!(
                    "emitter type '{}' does not take the nested {what}",
                    obj.kind
                ),
            ));
        }
        Ok(e)
    }
}
