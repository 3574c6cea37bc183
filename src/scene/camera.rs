//! Mitsuba 3's projective sensors, looking along local +z with local +x to
//! the image's left and +y up, placed by `to_world`:
//!
//! ```xml
//! <sensor type="perspective">   <!-- a pinhole -->
//!     <float name="fov" value="45"/> <string name="fov_axis" value="x"/>  <!-- x, y, diagonal, smaller, larger -->
//!     <float name="near_clip" value="0.01"/> <float name="far_clip" value="10000"/>
//!     <transform name="to_world">...</transform>
//! </sensor>
//! <sensor type="thinlens">      <!-- a thin lens: depth of field -->
//!     <float name="aperture_radius" value="0.1"/>  <!-- required -->
//!     <float name="focus_distance" value="5"/>     <!-- default: far_clip -->
//!     ... as perspective (no scale in to_world)
//! </sensor>
//! <sensor type="orthographic">  <!-- parallel rays; the view spans local x in [-1,1] -->
//!     <float name="near_clip" .../> <float name="far_clip" .../>
//!     <transform name="to_world">...</transform>  <!-- scale it to size the view -->
//! </sensor>
//! ```
//!
//! Film coordinates `(sx, sy)` lie in `[0,1]^2` over the rendered image (the
//! crop window, if the film has one) with `(0,0)` its top-left corner;
//! pixel `(i, j)` covers `[i, i+1] x [j, j+1]` in raster units, so its
//! centre is at `(i + 0.5, j + 0.5)` — Mitsuba's convention. Ray geometry as
//! in Mitsuba's `perspective.cpp`, `thinlens.cpp` and `orthographic.cpp`
//! (the thin lens: Kolb, Mitchell and Hanrahan, "A realistic camera model
//! for computer graphics", SIGGRAPH 1995, in its thin-lens limit): a lens
//! sample on the aperture disk (concentric mapping, Shirley and Chiu 1997)
//! and the point the pinhole ray meets on the plane of focus fix the ray.

use glam::{Mat4, Vec2, Vec3};

use crate::geometry::Ray;
use crate::sampling::warp::square_to_disk_concentric;

/// How film positions become rays.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// A pinhole at the origin.
    Perspective,
    /// A thin lens of radius `aperture_radius` at the origin, focused on the
    /// plane at local depth `focus_distance`.
    ThinLens {
        /// Radius of the lens disk, in local units.
        aperture_radius: f32,
        /// Local depth of the plane in focus.
        focus_distance: f32,
    },
    /// Parallel rays along local +z from the plane z = near_clip.
    Orthographic,
}

/// Which image side `fov` spans (Mitsuba's `fov_axis`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FovAxis {
    /// The image's width.
    X,
    /// The image's height.
    Y,
    /// The image's diagonal.
    Diagonal,
    /// The shorter of width and height.
    Smaller,
    /// The longer of width and height.
    Larger,
}

impl FovAxis {
    /// The axis named by a `fov_axis` value, `None` for an unknown name.
    pub fn parse(s: &str) -> Option<FovAxis> {
        Some(match s {
            "x" => FovAxis::X,
            "y" => FovAxis::Y,
            "diagonal" => FovAxis::Diagonal,
            "smaller" => FovAxis::Smaller,
            "larger" => FovAxis::Larger,
            _ => return None,
        })
    }
}

/// A projective camera.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// Camera-to-world transform (Mitsuba's `to_world`).
    pub to_world: Mat4,
    /// Tangent of half the horizontal field of view of the whole film (for
    /// the orthographic camera: half the view's width in local units, 1).
    pub tan_half_x: f32,
    /// Tangent of half the vertical field of view (orthographic: half the
    /// height, 1 / aspect).
    pub tan_half_y: f32,
    /// Local depth at which rays start (Mitsuba's `near_clip`).
    pub near_clip: f32,
    /// Local depth at which rays end (Mitsuba's `far_clip`).
    pub far_clip: f32,
    /// Pinhole, thin lens or orthographic.
    pub projection: Projection,
    /// The rendered window within the whole film, in whole-film `[0,1]^2`
    /// units: offset x, offset y, width, height (`[0, 0, 1, 1]` uncropped).
    pub window: [f32; 4],
}

impl Camera {
    /// A camera from Mitsuba's parameters; `fov` in degrees along `axis`,
    /// for a film of `width` x `height` pixels.
    ///
    /// Errors on a degenerate set-up: fov outside (0, 180), a singular or
    /// non-finite transform, or clip planes out of order.
    pub fn new(
        to_world: Mat4,
        fov_deg: f32,
        axis: FovAxis,
        width: u32,
        height: u32,
        near_clip: f32,
        far_clip: f32,
    ) -> Result<Camera, String> {
        if !(fov_deg > 0.0 && fov_deg < 180.0) {
            return Err(format!(
                "perspective camera: fov must lie strictly between 0 and 180 degrees, got {fov_deg}"
            ));
        }
        if !to_world.is_finite() || to_world.determinant().abs() < 1e-30 {
            return Err(
                "perspective camera: to_world is singular or not finite (is `up` parallel to the view direction in `lookat`?)"
                    .into(),
            );
        }
        if !(near_clip > 0.0 && far_clip > near_clip && near_clip.is_finite()) {
            return Err(format!(
                "perspective camera: need 0 < near_clip < far_clip, got near_clip={near_clip} far_clip={far_clip}"
            ));
        }
        let aspect = width as f32 / height as f32;
        let t = (fov_deg.to_radians() * 0.5).tan();
        let axis = match axis {
            FovAxis::Smaller if aspect > 1.0 => FovAxis::Y,
            FovAxis::Smaller => FovAxis::X,
            FovAxis::Larger if aspect > 1.0 => FovAxis::X,
            FovAxis::Larger => FovAxis::Y,
            a => a,
        };
        let (tan_half_x, tan_half_y) = match axis {
            FovAxis::X => (t, t / aspect),
            FovAxis::Y => (t * aspect, t),
            _ => {
                // Diagonal: t spans the half diagonal.
                let d = (aspect * aspect + 1.0).sqrt();
                (t * aspect / d, t / d)
            }
        };
        Ok(Camera {
            to_world,
            tan_half_x,
            tan_half_y,
            near_clip,
            far_clip,
            projection: Projection::Perspective,
            window: [0.0, 0.0, 1.0, 1.0],
        })
    }

    /// Mitsuba's `orthographic` sensor for a film of `width` x `height`: the
    /// view spans local x in [-1, 1] and y in [-1/aspect, 1/aspect] (scale
    /// `to_world` to size it); rays start on the plane z = near_clip and run
    /// `far_clip - near_clip` (world units, as in Mitsuba).
    pub fn orthographic(
        to_world: Mat4,
        width: u32,
        height: u32,
        near_clip: f32,
        far_clip: f32,
    ) -> Result<Camera, String> {
        let mut c = Camera::new(
            to_world,
            90.0,
            FovAxis::X,
            width,
            height,
            near_clip,
            far_clip,
        )
        .map_err(|e| e.replace("perspective camera", "orthographic camera"))?;
        c.projection = Projection::Orthographic;
        Ok(c)
    }

    /// Turn a perspective camera into Mitsuba's `thinlens`: an aperture of
    /// `aperture_radius` (0 becomes f32::EPSILON, as in Mitsuba) focused at
    /// local depth `focus_distance`. Mitsuba refuses a scaling `to_world`
    /// for it, and so does this.
    pub fn with_thin_lens(
        mut self,
        aperture_radius: f32,
        focus_distance: f32,
    ) -> Result<Camera, String> {
        if !(aperture_radius >= 0.0 && aperture_radius.is_finite()) {
            return Err(format!(
                "thinlens camera: aperture_radius must be a finite number >= 0, got {aperture_radius}"
            ));
        }
        if !(focus_distance > 0.0 && focus_distance.is_finite()) {
            return Err(format!(
                "thinlens camera: focus_distance must be positive and finite, got {focus_distance}"
            ));
        }
        let m = self.to_world;
        for axis in [m.x_axis, m.y_axis, m.z_axis] {
            if (axis.truncate().length() - 1.0).abs() > 1e-3 {
                return Err(
                    "thinlens camera: scale factors in to_world are not allowed (as in Mitsuba)"
                        .into(),
                );
            }
        }
        self.projection = Projection::ThinLens {
            aperture_radius: aperture_radius.max(f32::EPSILON),
            focus_distance,
        };
        Ok(self)
    }

    /// Render only the crop window of `crop_w` x `crop_h` pixels at
    /// `(off_x, off_y)` of a film of `full_w` x `full_h` (the camera was
    /// built for the whole film): film positions then span the window.
    pub fn with_crop(
        mut self,
        off_x: u32,
        off_y: u32,
        crop_w: u32,
        crop_h: u32,
        full_w: u32,
        full_h: u32,
    ) -> Camera {
        let (fw, fh) = (full_w as f32, full_h as f32);
        self.window = [
            off_x as f32 / fw,
            off_y as f32 / fh,
            crop_w as f32 / fw,
            crop_h as f32 / fh,
        ];
        self
    }

    /// Whether rays need an aperture sample (the thin lens).
    pub fn needs_aperture_sample(&self) -> bool {
        matches!(self.projection, Projection::ThinLens { .. })
    }

    /// The world-space position of the pinhole.
    pub fn position(&self) -> Vec3 {
        self.to_world.transform_point3(Vec3::ZERO)
    }

    /// The primary ray through film position `(sx, sy)` in `[0,1]^2`
    /// (top-left origin). The ray starts at the near clip plane and ends at the
    /// far one, as in Mitsuba; its direction is unit length.
    #[inline]
    pub fn generate_ray(&self, sx: f32, sy: f32) -> Ray {
        self.sample_ray(sx, sy, Vec2::splat(0.5))
    }

    /// The primary ray through film position `(sx, sy)` with aperture
    /// sample `u` in `[0,1)^2` (used by the thin lens only; `(0.5, 0.5)` is
    /// the lens centre, which makes it a pinhole).
    #[inline]
    pub fn sample_ray(&self, sx: f32, sy: f32, u: Vec2) -> Ray {
        let [wx, wy, ww, wh] = self.window;
        let (sx, sy) = (wx + sx * ww, wy + sy * wh);
        let local = Vec3::new(
            (1.0 - 2.0 * sx) * self.tan_half_x,
            (1.0 - 2.0 * sy) * self.tan_half_y,
            1.0,
        );
        match self.projection {
            Projection::Perspective => {}
            Projection::Orthographic => {
                let o = self
                    .to_world
                    .transform_point3(Vec3::new(local.x, local.y, self.near_clip));
                let d = self.to_world.transform_vector3(Vec3::Z).normalize();
                return Ray {
                    o,
                    d,
                    tmin: 0.0,
                    tmax: self.far_clip - self.near_clip,
                };
            }
            Projection::ThinLens {
                aperture_radius,
                focus_distance,
            } => {
                let a = square_to_disk_concentric(u) * aperture_radius;
                let aperture = Vec3::new(a.x, a.y, 0.0);
                let d = (local * focus_distance - aperture).normalize();
                let inv_z = 1.0 / d.z;
                return Ray {
                    o: self.to_world.transform_point3(aperture),
                    d: self.to_world.transform_vector3(d).normalize(),
                    tmin: self.near_clip * inv_z,
                    tmax: self.far_clip * inv_z,
                };
            }
        }
        let o = self.to_world.transform_point3(Vec3::ZERO);
        let d_world = self.to_world.transform_vector3(local);
        let len = d_world.length();
        // Mitsuba clips at near_clip / dz along the unit local direction, i.e. at
        // local depth z = near_clip; with local.z = 1 that is world distance
        // near_clip * |to_world * local|, which also covers a scaling to_world.
        Ray {
            o,
            d: d_world / len,
            tmin: self.near_clip * len,
            tmax: self.far_clip * len,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mitsuba's lookat for a camera at +z looking at the origin, up +y.
    fn cam(w: u32, h: u32, fov: f32, axis: FovAxis) -> Camera {
        let dir = -Vec3::Z;
        let left = Vec3::Y.cross(dir);
        let up = dir.cross(left);
        let m = Mat4::from_cols(
            left.extend(0.0),
            up.extend(0.0),
            dir.extend(0.0),
            Vec3::new(0.0, 0.0, 5.0).extend(1.0),
        );
        Camera::new(m, fov, axis, w, h, 0.01, 100.0).unwrap()
    }

    #[test]
    fn image_left_is_world_left_and_row_zero_is_up() {
        let c = cam(64, 32, 60.0, FovAxis::X);
        let centre = c.generate_ray(0.5, 0.5);
        assert!((centre.d - (-Vec3::Z)).length() < 1e-6);
        // Looking down -z with +y up, the viewer's right is +x.
        assert!(c.generate_ray(0.0, 0.5).d.x < 0.0);
        assert!(c.generate_ray(1.0, 0.5).d.x > 0.0);
        assert!(c.generate_ray(0.5, 0.0).d.y > 0.0);
        // fov spans x: the left edge ray is 30 degrees off axis.
        let e = c.generate_ray(0.0, 0.5).d;
        assert!((e.dot(-Vec3::Z).acos().to_degrees() - 30.0).abs() < 1e-3);
        // Clip distances along the view axis.
        assert!((centre.tmin - 0.01).abs() < 1e-7 && (centre.tmax - 100.0).abs() < 1e-4);
    }

    #[test]
    fn fov_axis_smaller_and_larger() {
        // 64x32: the smaller side is y.
        let c = cam(64, 32, 60.0, FovAxis::Smaller);
        let e = c.generate_ray(0.5, 0.0).d;
        assert!((e.dot(-Vec3::Z).acos().to_degrees() - 30.0).abs() < 1e-3);
        let c = cam(64, 32, 60.0, FovAxis::Larger);
        let e = c.generate_ray(0.0, 0.5).d;
        assert!((e.dot(-Vec3::Z).acos().to_degrees() - 30.0).abs() < 1e-3);
    }

    /// Orthographic rays: parallel to the view axis, from the plane at
    /// near_clip, spanning local x in [-1, 1] and y in [-1/aspect, 1/aspect]
    /// (scaled by to_world), left of the image at local +x.
    #[test]
    fn orthographic_ray_geometry() {
        let m = Mat4::from_scale(Vec3::splat(2.0));
        let c = Camera::orthographic(m, 40, 20, 0.5, 10.0).unwrap();
        for (sx, sy) in [(0.0, 0.0), (0.25, 0.75), (1.0, 1.0), (0.5, 0.5)] {
            let r = c.generate_ray(sx, sy);
            let want = Vec3::new(2.0 * (1.0 - 2.0 * sx), 2.0 * 0.5 * (1.0 - 2.0 * sy), 1.0);
            assert!((r.o - want).length() < 1e-6, "{:?} vs {want:?}", r.o);
            assert!((r.d - Vec3::Z).length() < 1e-6);
            assert_eq!((r.tmin, r.tmax), (0.0, 9.5));
        }
    }

    /// A thin lens: every ray through a film position meets the plane of
    /// focus at the point the pinhole ray meets it (so that plane is sharp),
    /// starts on the aperture disk, and the lens centre gives the pinhole ray.
    #[test]
    fn thin_lens_focuses_on_its_plane() {
        let pin = cam(32, 32, 40.0, FovAxis::X);
        let c = pin.clone().with_thin_lens(0.3, 2.0).unwrap();
        assert!(c.needs_aperture_sample() && !pin.needs_aperture_sample());
        let centre = c.sample_ray(0.3, 0.6, Vec2::splat(0.5));
        let p = pin.generate_ray(0.3, 0.6);
        assert!((centre.d - p.d).length() < 1e-6 && (centre.o - p.o).length() < 1e-6);
        // The camera looks down -z from z = 5: focus plane z = 3.
        let t = (5.0 - 3.0) / -p.d.z;
        let focus = p.o + p.d * t;
        for k in 0..20 {
            let u = Vec2::new((k as f32 * 0.618) % 1.0, (k as f32 * 0.382 + 0.1) % 1.0);
            let r = c.sample_ray(0.3, 0.6, u);
            assert!(((r.o - Vec3::new(0.0, 0.0, 5.0)).length()) <= 0.3 + 1e-5);
            assert!((r.o.z - 5.0).abs() < 1e-6, "on the lens plane");
            let s = (5.0 - 3.0) / -r.d.z;
            assert!((r.o + r.d * s - focus).length() < 1e-4);
            // Clip distances are along the view axis.
            assert!((r.tmin * -r.d.z - 0.01).abs() < 1e-6);
        }
        let scaled = Camera::new(
            Mat4::from_scale(Vec3::splat(2.0)),
            40.0,
            FovAxis::X,
            8,
            8,
            0.01,
            10.0,
        )
        .unwrap();
        assert!(scaled
            .with_thin_lens(0.1, 1.0)
            .unwrap_err()
            .contains("scale"));
        assert!(pin.clone().with_thin_lens(0.1, 0.0).is_err());
    }

    /// A crop window's rays are the whole film's rays at the same pixels.
    #[test]
    fn crop_window_maps_onto_the_whole_film() {
        let full = cam(64, 48, 50.0, FovAxis::X);
        let crop = full.clone().with_crop(16, 8, 20, 10, 64, 48);
        for (px, py) in [(0.0f32, 0.0f32), (3.5, 7.25), (20.0, 10.0)] {
            let a = crop.generate_ray(px / 20.0, py / 10.0);
            let b = full.generate_ray((16.0 + px) / 64.0, (8.0 + py) / 48.0);
            assert!((a.d - b.d).length() < 1e-6, "{px},{py}");
        }
    }

    /// fov_axis y and diagonal against their definitions.
    #[test]
    fn fov_axis_y_and_diagonal() {
        let c = cam(64, 32, 30.0, FovAxis::Y);
        assert!((c.tan_half_y - 15f32.to_radians().tan()).abs() < 1e-6);
        assert!((c.tan_half_x - 2.0 * c.tan_half_y).abs() < 1e-6);
        let c = cam(64, 32, 30.0, FovAxis::Diagonal);
        let d = (c.tan_half_x.powi(2) + c.tan_half_y.powi(2)).sqrt();
        assert!((d - 15f32.to_radians().tan()).abs() < 1e-6);
        assert!((c.tan_half_x / c.tan_half_y - 2.0).abs() < 1e-5);
    }

    #[test]
    fn degenerate_cameras_are_errors() {
        let m = Mat4::IDENTITY;
        assert!(Camera::new(m, 0.0, FovAxis::X, 8, 8, 0.01, 10.0).is_err());
        assert!(Camera::new(m, 180.0, FovAxis::X, 8, 8, 0.01, 10.0).is_err());
        assert!(Camera::new(Mat4::ZERO, 45.0, FovAxis::X, 8, 8, 0.01, 10.0).is_err());
        assert!(Camera::new(m, 45.0, FovAxis::X, 8, 8, 1.0, 0.5).is_err());
    }
}
