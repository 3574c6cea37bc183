//! Sensors (`perspective`, `thinlens`, `orthographic`, with their nested
//! film and sampler), and Mitsuba's default camera for a scene without one.

use glam::{Mat4, Vec3};
use roxmltree::Node;

use super::super::super::camera::FovAxis;
use super::super::super::{Camera, Film, SamplerSpec, SceneError};
use super::super::params::Params;
use super::super::parse::{describe, Tag};
use super::super::DEFAULT_FILM;
use super::Builder;
use crate::geometry::Aabb;

impl<'p, 'a, 'i> Builder<'p, 'a, 'i> {
    pub(super) fn make_sensor(
        &mut self,
        o: usize,
    ) -> Result<(Camera, Film, SamplerSpec), SceneError> {
        let p = self.p;
        let obj = &p.objects[o];
        if !["perspective", "thinlens", "orthographic"].contains(&obj.kind.as_str()) {
            return Err(self.err(
                obj.node,
                format!(
                    "unsupported sensor type '{}'; supported: perspective, thinlens, orthographic",
                    obj.kind
                ),
            ));
        }
        let mut film = None;
        let mut sampler = None;
        for child in &obj.children {
            // A referenced film or sampler is built here, where it is used.
            let t = p.target(child)?;
            match p.objects[t].tag {
                // The medium the sensor sits in (Mitsuba: any name).
                Tag::Medium if self.camera_medium.is_none() => {
                    self.camera_medium = Some(self.medium_index(t)?);
                }
                Tag::Medium => {
                    return Err(self.err(child.node, "more than one medium in the sensor"))
                }
                Tag::Film if film.is_none() => film = Some(self.make_film(t)?),
                Tag::Sampler if sampler.is_none() => sampler = Some(self.make_sampler(t)?),
                Tag::Film | Tag::Sampler => {
                    return Err(self.err(
                        child.node,
                        format!("more than one {} in the sensor", describe(child.node)),
                    ))
                }
                tag => {
                    return Err(self.err(
                        child.node,
                        format!("<{}> cannot be nested inside a <sensor>", tag.name()),
                    ))
                }
            }
        }
        let film = film.unwrap_or(DEFAULT_FILM);
        let sampler = sampler.unwrap_or_default();

        let mut pr = Params::new(p, o);
        let to_world = pr.transform("to_world")?.unwrap_or(Mat4::IDENTITY);
        crate::scene::check_point("the camera", to_world.w_axis.truncate())
            .map_err(|e| self.err(pr.node("to_world"), e))?;
        let near = pr.float("near_clip")?.unwrap_or(1e-2);
        let far = pr.float("far_clip")?.unwrap_or(1e4);
        // Read by all of Mitsuba's projective cameras (only thinlens uses it).
        let focus = pr.float("focus_distance")?.unwrap_or(far);
        let aperture = if obj.kind == "thinlens" {
            Some(pr.float("aperture_radius")?.ok_or_else(|| {
                self.err(
                    obj.node,
                    "thinlens: the parameter 'aperture_radius' is required",
                )
            })?)
        } else {
            None
        };
        let ortho = obj.kind == "orthographic";
        let fov = if ortho { None } else { pr.float("fov")? };
        let fov_node = pr.node("fov");
        let (fov_deg, axis) = if ortho {
            (90.0, FovAxis::X)
        } else {
            self.field_of_view(&mut pr, obj.node)?
        };
        pr.finish()?;
        // The camera sees the whole film; a crop window then picks its part.
        let (fw, fh) = film
            .crop
            .map_or((film.width, film.height), |c| (c.full_width, c.full_height));
        let camera = if ortho {
            Camera::orthographic(to_world, fw, fh, near as f32, far as f32)
        } else {
            Camera::new(
                to_world,
                fov_deg as f32,
                axis,
                fw,
                fh,
                near as f32,
                far as f32,
            )
        };
        let mut camera =
            camera.map_err(|e| self.err(if fov.is_some() { fov_node } else { obj.node }, e))?;
        if let Some(a) = aperture {
            camera = camera
                .with_thin_lens(a as f32, focus as f32)
                .map_err(|e| self.err(obj.node, e))?;
        }
        if let Some(c) = film.crop {
            camera = camera.with_crop(c.offset_x, c.offset_y, film.width, film.height, fw, fh);
        }
        Ok((camera, film, sampler))
    }

    /// Mitsuba's `parse_fov` inputs, as the perspective camera and the
    /// projector emitter read them: `fov` (degrees) with `fov_axis`
    /// (default x), else a 35 mm-equivalent `focal_length` (default 50mm)
    /// setting the diagonal field of view.
    pub(super) fn field_of_view(
        &self,
        pr: &mut Params<'p, 'a, 'i>,
        node: roxmltree::Node,
    ) -> Result<(f64, FovAxis), SceneError> {
        Ok(match pr.float("fov")? {
            Some(f) => {
                if pr.has("focal_length") {
                    return Err(self.err(
                    node,
                    "please specify either a focal length ('focal_length') or a field of view ('fov'), not both",
                ));
                }
                let axis_s = pr.string("fov_axis")?.unwrap_or_else(|| "x".into());
                let axis = FovAxis::parse(&axis_s.to_ascii_lowercase()).ok_or_else(|| {
                self.err(
                    pr.node("fov_axis"),
                    format!("fov_axis must be one of x, y, diagonal, smaller, larger; got '{axis_s}'"),
                )
            })?;
                (f, axis)
            }
            None => {
                if pr.has("fov_axis") {
                    return Err(self.err(
                    pr.node("fov_axis"),
                    "fov_axis is only meaningful together with fov (without fov, the focal_length, default 50mm, sets the diagonal field of view)",
                ));
                }
                // Mitsuba: a 35 mm-equivalent focal length (default 50mm)
                // sets the diagonal field of view.
                let s = pr.string("focal_length")?.unwrap_or_else(|| "50mm".into());
                let num = s.trim().strip_suffix("mm").unwrap_or(s.trim());
                let f: f64 = num.trim().parse().ok().filter(|f: &f64| *f > 0.0 && f.is_finite()).ok_or_else(|| {
                self.err(
                    pr.node("focal_length"),
                    format!("could not parse the focal length \"{s}\" (expected a positive number of millimetres, e.g. \"50mm\")"),
                )
            })?;
                let diag = (36.0f64 * 36.0 + 24.0 * 24.0).sqrt();
                (
                    2.0 * (diag / (2.0 * f)).atan().to_degrees(),
                    FovAxis::Diagonal,
                )
            }
        })
    }

    /// Mitsuba's camera for a scene without a sensor: 45 degrees about x,
    /// placed on the -z side of the scene's bounding box so that it sees all
    /// of it, looking along +z.
    pub(super) fn default_sensor(
        &self,
        node: Node,
    ) -> Result<(Camera, Film, SamplerSpec), SceneError> {
        let film = DEFAULT_FILM;
        let bounds = self
            .shapes
            .iter()
            .fold(Aabb::EMPTY, |b, s| b.union(&s.geometry.bounds()));
        let fov = 45.0f32;
        let (to_world, near, far) = {
            let ext = bounds.extent().max_element();
            let distance = ext / (2.0 * (fov * 0.5).to_radians().tan());
            if !bounds.is_empty() && distance > 0.0 && distance.is_finite() {
                let c = bounds.center();
                (
                    Mat4::from_translation(Vec3::new(c.x, c.y, bounds.min.z - distance)),
                    distance / 100.0,
                    ext * 5.0 + distance,
                )
            } else {
                (Mat4::IDENTITY, 1e-2, 1e4)
            }
        };
        let camera = Camera::new(
            to_world,
            fov,
            FovAxis::X,
            film.width,
            film.height,
            near,
            far,
        )
        .map_err(|e| self.err(node, format!("default camera: {e}")))?;
        Ok((camera, film, SamplerSpec::default()))
    }
}
