//! What the integrators need from a shape: the local geometry at a hit, and
//! uniform sampling of points by area (for area emitters).

use glam::{Vec2, Vec3};

use super::{Geometry, Shape, TriangleMesh};
use crate::geometry::{gamma, Frame, Hit, Ray, SurfacePoint};
use crate::sampling::{warp, Distribution1D};

/// The local geometry at a ray hit.
#[derive(Clone, Copy, Debug)]
pub struct Interaction {
    /// Position, its error bound, and the geometric normal on the shape's
    /// front side (after `flip_normals`).
    pub point: SurfacePoint,
    /// Shading frame (interpolated vertex normal where the mesh has one,
    /// flipped with the geometric normal).
    pub shading: Frame,
    /// Texture coordinates (0 where the mesh has none).
    pub uv: Vec2,
    /// Direction back toward the ray origin (unit).
    pub wo: Vec3,
    /// Index of the shape in the scene.
    pub shape: usize,
}

impl Interaction {
    /// Whether `w` lies on the front side of the surface.
    pub fn is_front(&self, w: Vec3) -> bool {
        w.dot(self.point.n) > 0.0
    }
}

/// Vertices of triangle `i`.
#[inline]
pub fn triangle(m: &TriangleMesh, i: usize) -> [Vec3; 3] {
    let [a, b, c] = m.indices[i];
    [
        m.positions[a as usize],
        m.positions[b as usize],
        m.positions[c as usize],
    ]
}

/// The rounding of the backends' own ray/triangle tests, which work on the
/// vertices' coordinates in every axis (after translating, shearing and
/// permuting them, Woop et al. 2013): a ray that starts closer to the plane
/// than this may be reported hitting it at t = 0. Bounded by `gamma(3)` of the
/// largest vertex coordinate, in every direction.
#[inline]
fn intersector_error(p0: Vec3, p1: Vec3, p2: Vec3) -> Vec3 {
    let m = p0.abs().max(p1.abs()).max(p2.abs()).max_element();
    Vec3::splat(gamma(3) * m)
}

/// Rebuild the hit point on the surface from the backend's answer.
///
/// Triangles: `p` from the barycentrics with pbrt-v4's bound
/// `gamma(7) * (|b0 p0| + |b1 p1| + |b2 p2|)` (§6.8.3); spheres: the point is
/// reprojected onto the sphere and bounded by `gamma(5)` of its magnitude
/// (§6.8.5), plus the rounding of the centre translation. To the triangle
/// bound is added the backends' own rounding ([`intersector_error`]).
#[inline]
pub fn surface_interaction(shape: &Shape, shape_index: usize, ray: &Ray, hit: &Hit) -> Interaction {
    let wo = (-ray.d).normalize_or_zero();
    let (p, p_error, mut ng, mut ns, uv) = local_geometry(&shape.geometry, ray, hit);
    if shape.flip_normals {
        ng = -ng;
        ns = -ns;
    }
    Interaction {
        point: SurfacePoint { p, p_error, n: ng },
        shading: Frame::from_normal(ns),
        uv,
        wo,
        shape: shape_index,
    }
}

/// Position, error bound, geometric and shading normals (before
/// `flip_normals`) and uv of `hit` on `geometry`, in the geometry's space.
fn local_geometry(geometry: &Geometry, ray: &Ray, hit: &Hit) -> (Vec3, Vec3, Vec3, Vec3, Vec2) {
    match geometry {
        Geometry::Mesh(m) => {
            let i = hit.prim_id as usize;
            let [p0, p1, p2] = triangle(m, i);
            let (b1, b2) = (hit.u, hit.v);
            let b0 = 1.0 - b1 - b2;
            let p = b0 * p0 + b1 * p1 + b2 * p2;
            let err = gamma(7) * ((b0 * p0).abs() + (b1 * p1).abs() + (b2 * p2).abs())
                + intersector_error(p0, p1, p2);
            let ng = (p1 - p0).cross(p2 - p0).normalize_or_zero();
            let [ia, ib, ic] = m.indices[i];
            let ns = match &m.normals {
                Some(n) => {
                    let v = b0 * n[ia as usize] + b1 * n[ib as usize] + b2 * n[ic as usize];
                    let v = v.normalize_or_zero();
                    if v == Vec3::ZERO {
                        ng
                    } else {
                        v
                    }
                }
                None => ng,
            };
            let uv = match &m.uvs {
                Some(t) => b0 * t[ia as usize] + b1 * t[ib as usize] + b2 * t[ic as usize],
                None => Vec2::new(b1, b2),
            };
            (p, err, ng, ns, uv)
        }
        Geometry::Sphere { center, radius } => {
            let raw = ray.at(hit.t);
            let dir = (raw - *center).normalize_or_zero();
            let dir = if dir == Vec3::ZERO { Vec3::Z } else { dir };
            let p = *center + dir * *radius;
            let err = gamma(5) * (dir * *radius).abs() + gamma(2) * (center.abs() + p.abs());
            let uv = Vec2::new(
                (dir.y.atan2(dir.x) / (2.0 * std::f32::consts::PI)).rem_euclid(1.0),
                dir.z.clamp(-1.0, 1.0).acos() / std::f32::consts::PI,
            );
            (p, err, dir, dir, uv)
        }
        Geometry::Cylinder(c) => {
            let (p, err, n, uv) = c.surface_at(ray.at(hit.t));
            (p, err, n, n, uv)
        }
        Geometry::Instance(inst) => {
            // The ray in group space, exactly as the backends transform it
            // (the same `t` applies in both spaces).
            let local = Ray {
                o: inst.to_object.transform_point3(ray.o),
                d: inst.to_object.transform_vector3(ray.d),
                ..*ray
            };
            let (p, err, ng, ns, uv) = local_geometry(&inst.child, &local, hit);
            let (pw, ew) = inst.point_to_world(p, err);
            let ngw = inst.normal_to_world(ng);
            let nsw = inst.normal_to_world(ns);
            let ngw = if ngw == Vec3::ZERO { Vec3::Z } else { ngw };
            let nsw = if nsw == Vec3::ZERO { ngw } else { nsw };
            (pw, ew, ngw, nsw, uv)
        }
    }
}

/// Uniform sampling by area over a shape.
#[derive(Clone, Debug)]
pub struct ShapeSampler {
    /// Triangle choice by area (meshes only).
    triangles: Option<Distribution1D>,
    /// Meshes: each triangle's unit geometric normal, computed once as the
    /// sampler would compute it per sample (the same bits).
    triangle_normals: Vec<Vec3>,
    area: f32,
    /// For an instance: the sampler of its group-space geometry and the
    /// instance's uniform scale (instances must be similarities to sample).
    child: Option<(Box<ShapeSampler>, f32)>,
}

/// A point sampled on a shape, with the density of choosing it per unit area.
#[derive(Clone, Copy, Debug)]
pub struct AreaSample {
    pub point: SurfacePoint,
    pub pdf_area: f32,
}

impl ShapeSampler {
    /// `None` for a shape with no area.
    pub fn new(geometry: &Geometry) -> Option<ShapeSampler> {
        match geometry {
            Geometry::Mesh(m) => {
                let d = Distribution1D::new((0..m.indices.len()).map(|i| {
                    let [a, b, c] = triangle(m, i);
                    0.5 * (b - a).cross(c - a).length() as f64
                }))?;
                let area = d.total() as f32;
                let triangle_normals = (0..m.indices.len())
                    .map(|i| {
                        let [p0, p1, p2] = triangle(m, i);
                        (p1 - p0).cross(p2 - p0).normalize_or_zero()
                    })
                    .collect();
                Some(ShapeSampler {
                    triangles: Some(d),
                    triangle_normals,
                    area,
                    child: None,
                })
            }
            Geometry::Sphere { radius, .. } => {
                let area = 4.0 * std::f32::consts::PI * radius * radius;
                (area > 0.0 && area.is_finite()).then_some(ShapeSampler {
                    triangles: None,
                    triangle_normals: Vec::new(),
                    area,
                    child: None,
                })
            }
            Geometry::Cylinder(c) => {
                let area = c.area();
                (area > 0.0 && area.is_finite()).then_some(ShapeSampler {
                    triangles: None,
                    triangle_normals: Vec::new(),
                    area,
                    child: None,
                })
            }
            Geometry::Instance(inst) => {
                // Uniform by area in world space only if the instance scales
                // every direction alike (then areas scale by s^2); otherwise
                // this shape cannot be sampled (nor carry an emitter).
                let m = glam::Mat4::from(inst.to_world);
                let s = super::transform::uniform_scale(&m)?;
                let child = ShapeSampler::new(&inst.child)?;
                let area = child.area * s * s;
                (area > 0.0 && area.is_finite()).then_some(ShapeSampler {
                    triangles: None,
                    triangle_normals: Vec::new(),
                    area,
                    child: Some((Box::new(child), s)),
                })
            }
        }
    }

    /// Total surface area.
    pub fn area(&self) -> f32 {
        self.area
    }

    /// A uniformly distributed point; the normal is on the front side of
    /// `shape` (after `flip_normals`).
    #[inline]
    pub fn sample(&self, shape: &Shape, u_choice: f32, u: Vec2) -> AreaSample {
        let (p, err, mut n) = self.sample_geometry(&shape.geometry, u_choice, u);
        if shape.flip_normals {
            n = -n;
        }
        AreaSample {
            point: SurfacePoint { p, p_error: err, n },
            pdf_area: 1.0 / self.area,
        }
    }

    /// Position, error bound and normal (before `flip_normals`) of a
    /// uniformly distributed point on `geometry` (the one this sampler was
    /// made for).
    fn sample_geometry(&self, geometry: &Geometry, u_choice: f32, u: Vec2) -> (Vec3, Vec3, Vec3) {
        match (geometry, &self.triangles) {
            (Geometry::Mesh(m), Some(d)) => {
                let (i, _, _) = d.sample(u_choice);
                let [p0, p1, p2] = triangle(m, i);
                let b = warp::square_to_triangle(u);
                let b0 = 1.0 - b.x - b.y;
                let p = b0 * p0 + b.x * p1 + b.y * p2;
                let err = gamma(6) * ((b0 * p0).abs() + (b.x * p1).abs() + (b.y * p2).abs())
                    + intersector_error(p0, p1, p2);
                (p, err, self.triangle_normals[i])
            }
            (Geometry::Sphere { center, radius }, _) => {
                let dir = warp::square_to_uniform_sphere(u);
                let p = *center + dir * *radius;
                let err = gamma(5) * (dir * *radius).abs() + gamma(2) * (center.abs() + p.abs());
                (p, err, dir)
            }
            (Geometry::Cylinder(c), _) => c.sample(u),
            (Geometry::Instance(inst), _) => {
                let (child, _) = self
                    .child
                    .as_ref()
                    .expect("instance samplers always hold the child's");
                let cs = child.sample_geometry(&inst.child, u_choice, u);
                let (p, err) = inst.point_to_world(cs.0, cs.1);
                (p, err, inst.normal_to_world(cs.2))
            }
            (Geometry::Mesh(_), None) => unreachable!("mesh samplers always hold a distribution"),
        }
    }
}
