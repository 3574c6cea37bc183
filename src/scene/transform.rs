//! Transform math for the scene loader, with Mitsuba 3's conventions:
//! `lookat`, `rotate` (degrees, right-handed about a normalised axis), the
//! normal matrix (inverse transpose), and applying `to_world` to meshes.

use glam::{Mat3, Mat4, Vec3};

use super::TriangleMesh;
use crate::geometry::Frame;

/// Mitsuba's `Transform4f::look_at`: `dir = normalize(target - origin)`,
/// `left = normalize(cross(up, dir))`, `new_up = cross(dir, left)`, and the
/// matrix columns are `(left, new_up, dir, origin)`.
///
/// `up = None` is Mitsuba's missing `up` attribute: an arbitrary vector
/// orthogonal to the view direction (the first vector of
/// `coordinate_system(dir)`).
pub fn look_at(origin: Vec3, target: Vec3, up: Option<Vec3>) -> Result<Mat4, String> {
    if !(origin.is_finite() && target.is_finite() && up.is_none_or(|u| u.is_finite())) {
        return Err("origin, target and up must be finite".into());
    }
    let d = target - origin;
    if d.length_squared() == 0.0 || !d.length_squared().is_finite() {
        return Err("target coincides with origin, so there is no view direction".into());
    }
    let dir = d.normalize();
    let up = match up {
        Some(u) => u,
        None => Frame::from_normal(dir).s,
    };
    let ul = up.length();
    if ul == 0.0 {
        return Err("`up` is the zero vector".into());
    }
    let c = (up / ul).cross(dir);
    // The cross product of two unit vectors has the length of the sine of the
    // angle between them; below 1e-6 the frame is numerically meaningless.
    if c.length() <= 1e-6 || !c.is_finite() {
        return Err(format!(
            "`up` ({}, {}, {}) is parallel to the view direction ({}, {}, {})",
            up.x, up.y, up.z, dir.x, dir.y, dir.z
        ));
    }
    let left = c.normalize();
    let new_up = dir.cross(left);
    Ok(Mat4::from_cols(
        left.extend(0.0),
        new_up.extend(0.0),
        dir.extend(0.0),
        origin.extend(1.0),
    ))
}

/// Mitsuba's `Transform4f::rotate(axis, angle)`: `angle_deg` degrees about
/// `axis`, right-handed: `c I + s [axis]x + (1 - c) axis axis^T` with the
/// axis as given. Mitsuba 3 does not normalise it (Dr.Jit's
/// `transform.h`), so a non-unit axis such as `<rotate y="1" z="1">` (in
/// mitsuba-data's `scenes/hello.xml`) also scales and shears, and a file
/// renders as it does in Mitsuba; for a unit axis it is the rotation.
pub fn rotate(axis: Vec3, angle_deg: f32) -> Result<Mat4, String> {
    let l = axis.length();
    if !(l > 0.0 && l.is_finite()) {
        return Err(format!(
            "the axis ({}, {}, {}) must be a non-zero finite vector",
            axis.x, axis.y, axis.z
        ));
    }
    if !angle_deg.is_finite() {
        return Err(format!("the angle {angle_deg} is not finite"));
    }
    // Rodrigues' formula in f64, with sin and cos exact at multiples of 90
    // degrees: f32's sin(pi/2) path leaves 4e-8 residues, which open cracks
    // between rectangles that should share an edge (the Cornell box's walls)
    // and let diagonal rays through.
    let a = axis.as_dvec3();
    let deg = angle_deg as f64;
    let quarter = deg / 90.0;
    let (s, c) = if quarter == quarter.round() {
        match (quarter as i64).rem_euclid(4) {
            0 => (0.0, 1.0),
            1 => (1.0, 0.0),
            2 => (0.0, -1.0),
            _ => (-1.0, 0.0),
        }
    } else {
        deg.to_radians().sin_cos()
    };
    let k = glam::DMat3::from_cols(
        glam::DVec3::new(0.0, a.z, -a.y),
        glam::DVec3::new(-a.z, 0.0, a.x),
        glam::DVec3::new(a.y, -a.x, 0.0),
    );
    let aat = glam::DMat3::from_cols(a * a.x, a * a.y, a * a.z);
    let r = glam::DMat3::IDENTITY * c + k * s + aat * (1.0 - c);
    Ok(Mat4::from_mat3(r.as_mat3()))
}

/// A 4x4 matrix from 16 numbers in row-major order (Mitsuba's `<matrix>`).
pub fn from_rows(v: &[f32; 16]) -> Mat4 {
    Mat4::from_cols_array(v).transpose()
}

/// A 4x4 matrix from a 3x3 one given row-major (Mitsuba accepts 9 values).
pub fn from_rows3(v: &[f32; 9]) -> Mat4 {
    Mat4::from_mat3(Mat3::from_cols_array(v).transpose())
}

/// The matrix that transforms normals: the inverse transpose of the linear
/// part. Errors on a singular or non-finite transform.
pub fn normal_matrix(m: &Mat4) -> Result<Mat3, String> {
    if !m.is_finite() {
        return Err("the transform is not finite".into());
    }
    let l = Mat3::from_mat4(*m);
    let det = l.determinant();
    if det == 0.0 {
        return Err("the transform is singular (determinant 0)".into());
    }
    if !det.is_finite() {
        // A scale of 1e13 or more: the entries are finite, their product not.
        return Err(format!(
            "the transform's determinant overflows ({det}): its scale is too large"
        ));
    }
    let n = l.inverse().transpose();
    if !n.is_finite() {
        return Err("the transform is numerically singular".into());
    }
    Ok(n)
}

/// If the linear part of `m` is a rotation (or reflection) times a uniform
/// scale, that scale; otherwise `None`. Tolerance 1e-4 relative.
pub fn uniform_scale(m: &Mat4) -> Option<f32> {
    let l = Mat3::from_mat4(*m);
    let cols = [l.x_axis, l.y_axis, l.z_axis];
    let lens = cols.map(|c| c.length());
    let s = lens[0];
    if !(s > 0.0 && s.is_finite()) {
        return None;
    }
    for len in lens {
        if ((len - s) / s).abs() > 1e-4 {
            return None;
        }
    }
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        if (cols[i].dot(cols[j]) / (s * s)).abs() > 1e-4 {
            return None;
        }
    }
    Some(s)
}

/// Apply `to_world` to a mesh in place: positions by the affine transform,
/// normals by the inverse transpose (renormalised). Mitsuba uses the affine
/// part only (`transform_affine`), so does this.
///
/// Errors if the transform is singular or produces non-finite positions.
pub fn transform_mesh(mesh: &mut TriangleMesh, m: &Mat4) -> Result<(), String> {
    if *m == Mat4::IDENTITY {
        return Ok(());
    }
    let nm = normal_matrix(m)?;
    // Mitsuba's `transform_affine`: the bottom row is ignored.
    let affine = Mat4::from_cols(
        m.x_axis.truncate().extend(0.0),
        m.y_axis.truncate().extend(0.0),
        m.z_axis.truncate().extend(0.0),
        m.w_axis.truncate().extend(1.0),
    );
    for (i, p) in mesh.positions.iter_mut().enumerate() {
        let q = affine.transform_point3(*p);
        if !q.is_finite() {
            return Err(format!("to_world maps vertex {i} to a non-finite position"));
        }
        *p = q;
    }
    if let Some(ns) = &mut mesh.normals {
        for n in ns.iter_mut() {
            // A zero normal stays zero; the mesh cleaner replaces it.
            *n = (nm * *n).normalize_or_zero();
        }
    }
    Ok(())
}

/// Whether the transform flips handedness (negative determinant of its
/// linear part).
pub fn flips_handedness(m: &Mat4) -> bool {
    Mat3::from_mat4(*m).determinant() < 0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Vec2, Vec4};

    fn close(a: Mat4, b: Mat4) -> bool {
        a.abs_diff_eq(b, 1e-5)
    }

    #[test]
    fn lookat_matches_hand_computed_matrix() {
        // origin (0,0,5) looking at the origin with up +y:
        // dir = (0,0,-1); left = normalize(cross((0,1,0),(0,0,-1))) = (-1,0,0);
        // new_up = cross(dir, left) = (0,1,0).
        let m = look_at(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Some(Vec3::Y)).unwrap();
        let expected = Mat4::from_cols(
            Vec4::new(-1.0, 0.0, 0.0, 0.0),
            Vec4::new(0.0, 1.0, 0.0, 0.0),
            Vec4::new(0.0, 0.0, -1.0, 0.0),
            Vec4::new(0.0, 0.0, 5.0, 1.0),
        );
        assert!(close(m, expected), "{m:?}");

        // A less symmetric one: origin (1,2,3), target (1,2,4) (dir +z),
        // up +x: left = cross(x, z) = -y; new_up = cross(z, -y) = x.
        let m = look_at(
            Vec3::new(1.0, 2.0, 3.0),
            Vec3::new(1.0, 2.0, 4.0),
            Some(Vec3::X),
        )
        .unwrap();
        let expected = Mat4::from_cols(
            Vec4::new(0.0, -1.0, 0.0, 0.0),
            Vec4::new(1.0, 0.0, 0.0, 0.0),
            Vec4::new(0.0, 0.0, 1.0, 0.0),
            Vec4::new(1.0, 2.0, 3.0, 1.0),
        );
        assert!(close(m, expected), "{m:?}");
    }

    #[test]
    fn lookat_rejects_parallel_up() {
        let e = look_at(Vec3::ZERO, Vec3::new(0.0, 3.0, 0.0), Some(Vec3::Y)).unwrap_err();
        assert!(e.contains("parallel"), "{e}");
        let e = look_at(Vec3::ZERO, Vec3::ZERO, Some(Vec3::Y)).unwrap_err();
        assert!(e.contains("coincides"), "{e}");
    }

    #[test]
    fn lookat_without_up_is_orthonormal() {
        let m = look_at(Vec3::ZERO, Vec3::new(1.0, 2.0, 3.0), None).unwrap();
        let l = Mat3::from_mat4(m);
        assert!((l.determinant() - 1.0).abs() < 1e-5);
        assert!(l
            .z_axis
            .abs_diff_eq(Vec3::new(1.0, 2.0, 3.0).normalize(), 1e-6));
    }

    #[test]
    fn rotate_is_right_handed_in_degrees() {
        let m = rotate(Vec3::new(0.0, 0.0, 1.0), 90.0).unwrap();
        assert!(m.transform_vector3(Vec3::X).abs_diff_eq(Vec3::Y, 1e-6));
        let m = rotate(Vec3::X, 90.0).unwrap();
        assert!(m.transform_vector3(Vec3::Z).abs_diff_eq(-Vec3::Y, 1e-6));
        assert!(rotate(Vec3::ZERO, 10.0).is_err());
    }

    #[test]
    fn rotate_keeps_a_non_unit_axis_as_mitsuba_does() {
        // Mitsuba 3.9.1: mi.ScalarTransform4f().rotate([1, 1, 0], 40).matrix
        // (printed to 6 digits, hence the tolerance).
        let want = [
            [1.0, 0.233956, 0.642788],
            [0.233956, 1.0, -0.642788],
            [-0.642788, 0.642788, 0.766044],
        ];
        let m = rotate(Vec3::new(1.0, 1.0, 0.0), 40.0).unwrap();
        for (i, row) in want.iter().enumerate() {
            for (j, &w) in row.iter().enumerate() {
                let got = m.col(j)[i];
                assert!((got - w).abs() < 2e-6, "({i}, {j}): {got} vs {w}");
            }
        }
        // The axis (0, 0, 2) by 90 degrees takes x to 2y.
        let m = rotate(Vec3::new(0.0, 0.0, 2.0), 90.0).unwrap();
        assert!(m
            .transform_vector3(Vec3::X)
            .abs_diff_eq(Vec3::new(0.0, 2.0, 0.0), 1e-6));
    }

    #[test]
    fn matrix_rows() {
        let m = from_rows(&[
            1.0, 0.0, 0.0, 7.0, //
            0.0, 1.0, 0.0, 8.0, //
            0.0, 0.0, 1.0, 9.0, //
            0.0, 0.0, 0.0, 1.0,
        ]);
        assert_eq!(m.transform_point3(Vec3::ZERO), Vec3::new(7.0, 8.0, 9.0));
    }

    #[test]
    fn uniform_scale_detection() {
        let m = Mat4::from_scale_rotation_translation(
            Vec3::splat(2.5),
            glam::Quat::from_rotation_y(0.3),
            Vec3::ONE,
        );
        assert!((uniform_scale(&m).unwrap() - 2.5).abs() < 1e-5);
        assert!(uniform_scale(&Mat4::from_scale(Vec3::new(1.0, 2.0, 1.0))).is_none());
        let shear = Mat4::from_cols(Vec4::X, Vec4::new(0.5, 1.0, 0.0, 0.0), Vec4::Z, Vec4::W);
        assert!(uniform_scale(&shear).is_none());
    }

    #[test]
    fn normals_use_inverse_transpose() {
        let mut mesh = TriangleMesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            normals: Some(vec![Vec3::new(1.0, 1.0, 0.0).normalize(); 3]),
            uvs: Some(vec![Vec2::ZERO; 3]),
            indices: vec![[0, 1, 2]],
        };
        // Stretch x by 2: the plane x + y = c becomes x/2 + y = c, whose
        // normal is (1/2, 1, 0) normalised.
        transform_mesh(&mut mesh, &Mat4::from_scale(Vec3::new(2.0, 1.0, 1.0))).unwrap();
        assert_eq!(mesh.positions[1], Vec3::new(2.0, 0.0, 0.0));
        let n = mesh.normals.unwrap()[0];
        assert!(
            n.abs_diff_eq(Vec3::new(0.5, 1.0, 0.0).normalize(), 1e-6),
            "{n}"
        );
        assert!(normal_matrix(&Mat4::from_scale(Vec3::new(1.0, 0.0, 1.0))).is_err());
    }
}

#[cfg(test)]
mod exact_rotation_tests {
    use super::*;

    #[test]
    fn quarter_turns_are_exact() {
        for (axis, angle) in [
            (Vec3::X, 90.0),
            (Vec3::Y, -90.0),
            (Vec3::Z, 180.0),
            (Vec3::X, 270.0),
        ] {
            let m = rotate(axis, angle).unwrap();
            for v in m.to_cols_array() {
                assert!(v == 0.0 || v.abs() == 1.0, "{axis} {angle}: {m:?}");
            }
        }
        // Other angles agree with glam's f32 rotation to rounding.
        let m = rotate(Vec3::new(1.0, 2.0, 3.0).normalize(), 33.0).unwrap();
        let g = Mat4::from_axis_angle(Vec3::new(1.0, 2.0, 3.0).normalize(), 33f32.to_radians());
        assert!(m.abs_diff_eq(g, 1e-6));
    }
}
