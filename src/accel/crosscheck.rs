//! Cross-validation of two intersection backends: the same rays at both, and
//! a count of every disagreement that is not a tie.
//!
//! A *hit mismatch* is one backend hitting where the other misses. An *id
//! mismatch* is both hitting different primitives at distances that are not
//! equal within [`TIE_TOLERANCE`] (relative): a true tie (a ray through a
//! shared edge or vertex) may legitimately pick either primitive.
//!
//! One more case is explained rather than counted: a ray that, recomputed in
//! f64, passes the boundary of the primitive one backend hit (a triangle's
//! edge, a sphere's silhouette) closer than the rounding of the f32 ray
//! itself ([`BOUNDARY_TOLERANCE`] of the coordinates' magnitude). Whether such
//! a ray hits is decided by rounding, and either answer is right. These are
//! reported as `boundary` so that their number stays visible.

use std::time::Instant;

use glam::Vec3;
use rayon::prelude::*;

use super::Accel;
use crate::geometry::{Hit, Ray};
use crate::sampling::{warp, Sampler};
use crate::scene::shape::ShapeSampler;
use crate::scene::{Geometry, Scene};

/// Relative distance difference under which two hits count as a tie.
pub const TIE_TOLERANCE: f32 = 1e-5;

/// Relative size, against the magnitudes of the ray's and the primitive's
/// coordinates, of the band around a primitive's boundary inside which a hit
/// or a miss is decided by rounding: 16 f32 ulps.
pub const BOUNDARY_TOLERANCE: f64 = 16.0 / (1u64 << 24) as f64;

/// The kinds of rays fired.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RayKind {
    /// Through the film, as the camera sees the scene.
    Camera,
    /// Uniform origins in the (enlarged) scene box, uniform directions.
    Random,
    /// Leaving a surface point, offset by the crate's ray-origin rule.
    FromSurface,
    /// Leaving a surface at 89.9 degrees from its normal.
    Grazing,
    /// Aimed exactly at mesh vertices and edge midpoints.
    EdgeVertex,
}

/// The outcome of firing the same rays at two backends.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CrosscheckReport {
    /// Rays fired at each backend.
    pub rays: u64,
    /// Rays one backend hit and the other missed, not explained by a boundary graze.
    pub hit_mismatches: u64,
    /// Rays both hit on different primitives at distances that are not a tie, not a boundary graze.
    pub id_mismatches: u64,
    /// Largest `|t_a - t_b| / max(t_a, t_b, |o|_inf / |d|)` over rays both hit
    /// the same primitive: relative to the distance, or to the origin's
    /// magnitude where that bounds the precision (a short hop from a point
    /// far from the world origin).
    pub max_rel_distance_diff: f32,
    /// The same, times `|cos|` of the angle between ray and surface normal:
    /// the hit points' separation across the surface, which is well
    /// conditioned where the distance along a grazing ray is not (its error
    /// grows as 1/cos).
    pub max_rel_normal_diff: f32,
    /// Rays both hit on different primitives at tied distances.
    pub ties: u64,
    /// Disagreements explained by a ray grazing a primitive's boundary.
    pub boundary: u64,
    /// Disagreements where one backend hit the shape the ray had just left
    /// (a self-hit, counted in `self_hits_*`) and the other went on.
    pub self_hit_disagreements: u64,
    /// Rays that left a surface (cosine-distributed, not grazing) and hit the
    /// same shape again at once (t under 1e-4 of that shape's diagonal), per
    /// backend: a failure of the ray-origin offset.
    pub self_hits_a: u64,
    /// See `self_hits_a`.
    pub self_hits_b: u64,
    /// Backend `a`'s one-ray speed on these rays, in millions of rays per second.
    pub mrays_a: f64,
    /// Backend `b`'s one-ray speed, as `mrays_a`.
    pub mrays_b: f64,
    /// Rays whose batch answer ([`Accel::intersect_batch`], and again
    /// [`Accel::intersect_batch_coherent`] and
    /// [`Accel::intersect_batch_raw_ng`]: a ray counts once per entry
    /// point) disagrees with the same backend's one-ray answer, per backend, by the rules used
    /// across backends (another primitive at a distance that is not a tie,
    /// or a hit against a miss, neither explained by a boundary graze).
    /// Embree's stream kernels round differently from its one-ray kernels
    /// (seen on spheres), so equality is not expected, agreement is.
    pub batch_mismatches_a: u64,
    /// See `batch_mismatches_a`.
    pub batch_mismatches_b: u64,
    /// Rays whose occlusion answer, one at a time or in a batch
    /// ([`Accel::occluded_batch`]), disagrees with the same backend's closest
    /// hit (occluded = some hit), per backend; half the rays are cut at
    /// half their hit distance (or at 1) so that both answers are tested.
    pub occluded_mismatches_a: u64,
    /// See `occluded_mismatches_a`.
    pub occluded_mismatches_b: u64,
    /// [`Self::max_rel_normal_diff`] between each backend's batch and one-ray
    /// answers (the larger of the two backends).
    pub max_rel_normal_diff_batch: f32,
    /// Wrong answers to rays [`super::ray_is_valid`] rejects, per backend:
    /// every third test ray spoiled in one of the ways it refuses
    /// ([`spoil_ray`]), in the batches beside the valid ones, at every
    /// entry point (one ray, occlusion, the three closest-hit batches,
    /// the occlusion batch): each spoiled ray that is not a miss / not
    /// occluded, plus the difference between the spoiled rays fired and
    /// those the backend counted ([`Accel::invalid_rays`]). 0 is right.
    pub invalid_answers_a: u64,
    /// See `invalid_answers_a`.
    pub invalid_answers_b: u64,
    /// Disagreeing rays (up to 20), for diagnosis.
    pub examples: Vec<String>,
}

/// A ray with the primitive it left, if it started on a surface.
#[derive(Clone, Copy, Debug)]
pub struct TestRay {
    /// The ray.
    pub ray: Ray,
    /// How it was generated.
    pub kind: RayKind,
    /// The shape it leaves ([`crate::geometry::Hit::geom_id`]), for [`RayKind::FromSurface`] and
    /// [`RayKind::Grazing`] rays.
    pub origin_shape: Option<u32>,
}

/// Generate `n` test rays over the scene, split evenly over the kinds.
pub fn generate_rays(scene: &Scene, n: usize, seed: u64) -> Vec<TestRay> {
    let b = scene.bounds();
    let (lo, ext) = if b.is_empty() {
        (Vec3::splat(-1.0), Vec3::splat(2.0))
    } else {
        let e = b.extent().max(Vec3::splat(b.extent().max_element() * 1e-3));
        (b.min - 0.25 * e, 1.5 * e)
    };
    let samplers: Vec<Option<ShapeSampler>> = scene
        .shapes
        .iter()
        .map(|s| ShapeSampler::new(&s.geometry))
        .collect();
    let surf: Vec<usize> = (0..scene.shapes.len())
        .filter(|&i| samplers[i].is_some())
        .collect();
    let verts: Vec<Vec3> = scene
        .shapes
        .iter()
        .flat_map(|s| match &s.geometry {
            Geometry::Mesh(m) => m
                .indices
                .iter()
                .flat_map(|t| {
                    let p = [
                        m.positions[t[0] as usize],
                        m.positions[t[1] as usize],
                        m.positions[t[2] as usize],
                    ];
                    [p[0], (p[0] + p[1]) * 0.5, (p[1] + p[2]) * 0.5]
                })
                .collect::<Vec<_>>(),
            // Curves: each segment's centre line at a third and two thirds.
            Geometry::Curves(c) => (0..c.segments.len())
                .flat_map(|k| [c.centre(k, 1.0 / 3.0).0, c.centre(k, 2.0 / 3.0).0])
                .map(|p| p.as_vec3())
                .collect(),
            Geometry::Sphere { .. }
            | Geometry::Cylinder(_)
            | Geometry::Instance(_)
            | Geometry::SdfGrid(_) => vec![],
        })
        .collect();
    (0..n)
        .map(|i| {
            let mut s = Sampler::new(seed, i as u64, 0xc105_5c4e);
            let kind = match i % 5 {
                0 => RayKind::Camera,
                1 => RayKind::Random,
                2 if !surf.is_empty() => RayKind::FromSurface,
                3 if !surf.is_empty() => RayKind::Grazing,
                4 if !verts.is_empty() => RayKind::EdgeVertex,
                _ => RayKind::Random,
            };
            match kind {
                RayKind::Camera => {
                    let u = s.next_2d();
                    TestRay {
                        ray: scene.camera.generate_ray(u.x, u.y),
                        kind,
                        origin_shape: None,
                    }
                }
                RayKind::Random => {
                    let o = lo + ext * Vec3::new(s.next_1d(), s.next_1d(), s.next_1d());
                    let d = warp::square_to_uniform_sphere(s.next_2d());
                    TestRay {
                        ray: Ray::new(o, d),
                        kind,
                        origin_shape: None,
                    }
                }
                RayKind::FromSurface | RayKind::Grazing => {
                    let si = surf[((s.next_1d() * surf.len() as f32) as usize).min(surf.len() - 1)];
                    let shape = &scene.shapes[si];
                    let smp = samplers[si].as_ref().expect("filtered");
                    let u_tri = s.next_1d();
                    let a = smp.sample(shape, u_tri, s.next_2d());
                    let frame = crate::geometry::Frame::from_normal(a.point.n);
                    let side = if s.next_1d() < 0.5 { 1.0 } else { -1.0 };
                    let local = if kind == RayKind::Grazing {
                        let phi = 2.0 * std::f32::consts::PI * s.next_1d();
                        let th = 89.9f32.to_radians();
                        Vec3::new(th.sin() * phi.cos(), th.sin() * phi.sin(), th.cos())
                    } else {
                        warp::square_to_cosine_hemisphere(s.next_2d())
                    };
                    let d = frame.to_world(local * Vec3::new(1.0, 1.0, side));
                    TestRay {
                        ray: a.point.spawn_ray(d),
                        kind,
                        origin_shape: Some(si as u32),
                    }
                }
                RayKind::EdgeVertex => {
                    let v =
                        verts[((s.next_1d() * verts.len() as f32) as usize).min(verts.len() - 1)];
                    let o = lo + ext * Vec3::new(s.next_1d(), s.next_1d(), s.next_1d());
                    let d = v - o;
                    TestRay {
                        ray: Ray::new(o, d.normalize_or(Vec3::Z)),
                        kind,
                        origin_shape: None,
                    }
                }
            }
        })
        .collect()
}

/// A ray that left a surface (cosine-distributed) and hit the same shape
/// again within 1e-4 of that shape's diagonal.
fn is_self_hit(r: &TestRay, h: &Option<Hit>, diag: &[f32]) -> bool {
    match (h, r.origin_shape, r.kind) {
        (Some(h), Some(g), RayKind::FromSurface) => h.geom_id == g && h.t < 1e-4 * diag[g as usize],
        _ => false,
    }
}

fn trace_all(a: &dyn Accel, rays: &[TestRay]) -> (Vec<Option<Hit>>, f64) {
    let plain: Vec<Ray> = rays.iter().map(|r| r.ray).collect();
    // Warm up (thread pools, caches) so the timing measures queries alone.
    plain.par_iter().take(4096).for_each(|r| {
        std::hint::black_box(a.intersect(r));
    });
    let t = Instant::now();
    let hits: Vec<Option<Hit>> = plain
        .par_chunks(4096)
        .flat_map_iter(|c| c.iter().map(|r| a.intersect(r)).collect::<Vec<_>>())
        .collect();
    let secs = t.elapsed().as_secs_f64().max(1e-9);
    (hits, rays.len() as f64 / secs / 1e6)
}

/// What `a` answers through its batch entry points: the closest hits of
/// `rays`, and for `shadow` the one-ray closest hits, the batch occlusion
/// and the one-ray occlusion.
struct BatchAnswers {
    hits: Vec<Option<Hit>>,
    /// The same rays through [`Accel::intersect_batch_coherent`].
    hits_coherent: Vec<Option<Hit>>,
    /// The same rays through [`Accel::intersect_batch_raw_ng`] (chunks
    /// alternately coherent), `ng` normalised where it came raw.
    hits_raw: Vec<Option<Hit>>,
    shadow_hits: Vec<Option<Hit>>,
    occ: Vec<bool>,
    occ_one: Vec<bool>,
}

fn trace_all_batch(a: &dyn Accel, rays: &[Ray], shadow: &[Ray]) -> BatchAnswers {
    // Odd chunk sizes, so that partly filled packets and streams are tested.
    const CHUNK: usize = 4093;
    let mut hits = vec![None; rays.len()];
    hits.par_chunks_mut(CHUNK)
        .zip(rays.par_chunks(CHUNK))
        .for_each(|(h, r)| a.intersect_batch(r, h));
    let mut hits_coherent = vec![None; rays.len()];
    hits_coherent
        .par_chunks_mut(CHUNK)
        .zip(rays.par_chunks(CHUNK))
        .for_each(|(h, r)| a.intersect_batch_coherent(r, h));
    let mut hits_raw = vec![None; rays.len()];
    hits_raw
        .par_chunks_mut(CHUNK)
        .zip(rays.par_chunks(CHUNK))
        .enumerate()
        .for_each(|(k, (h, r))| {
            if a.intersect_batch_raw_ng(r, h, k % 2 == 1) {
                for h in h.iter_mut().flatten() {
                    h.ng = h.ng.normalize_or_zero();
                }
            }
        });
    let mut occ = vec![false; shadow.len()];
    occ.par_chunks_mut(CHUNK)
        .zip(shadow.par_chunks(CHUNK))
        .for_each(|(o, r)| a.occluded_batch(r, o));
    BatchAnswers {
        hits,
        hits_coherent,
        hits_raw,
        shadow_hits: shadow.par_iter().map(|r| a.intersect(r)).collect(),
        occ,
        occ_one: shadow.par_iter().map(|r| a.occluded(r)).collect(),
    }
}

/// How many ways [`spoil_ray`] has.
pub const SPOIL_KINDS: usize = 8;

/// `ray` spoiled in way `k` (modulo [`SPOIL_KINDS`]) so that
/// [`super::ray_is_valid`] refuses it: `tmin < 0`, `tmin > tmax`, a NaN
/// `tmax`, a NaN or infinite origin, a NaN direction, a zero direction, an
/// origin beyond [`super::RAY_COORDINATE_MAX`].
pub fn spoil_ray(ray: &Ray, k: usize) -> Ray {
    let mut r = *ray;
    match k % SPOIL_KINDS {
        0 => r.tmin = -1.0,
        1 => {
            r.tmin = 2.0;
            r.tmax = 1.0;
        }
        2 => r.tmax = f32::NAN,
        3 => r.o.x = f32::NAN,
        4 => r.o.y = f32::INFINITY,
        5 => r.d.z = f32::NAN,
        6 => r.d = Vec3::ZERO,
        _ => r.o.z = -2.0 * super::RAY_COORDINATE_MAX,
    }
    r
}

/// [`CrosscheckReport::invalid_answers_a`] for `a` on `rays`.
fn invalid_answers(a: &dyn Accel, rays: &[Ray]) -> u64 {
    const CHUNK: usize = 4093;
    let spoiled = |i: usize| i.is_multiple_of(3);
    let mixed: Vec<Ray> = rays
        .iter()
        .enumerate()
        .map(|(i, r)| if spoiled(i) { spoil_ray(r, i / 3) } else { *r })
        .collect();
    let fired = (0..mixed.len()).filter(|&i| spoiled(i)).count() as u64;
    let before = a.invalid_rays();
    let wrong_hits = |h: &[Option<Hit>]| {
        h.iter()
            .enumerate()
            .filter(|(i, h)| spoiled(*i) && h.is_some())
            .count() as u64
    };
    let wrong_occ = |o: &[bool]| {
        o.iter()
            .enumerate()
            .filter(|(i, o)| spoiled(*i) && **o)
            .count() as u64
    };
    let mut bad = 0;
    let one: Vec<Option<Hit>> = mixed.par_iter().map(|r| a.intersect(r)).collect();
    bad += wrong_hits(&one);
    let occ_one: Vec<bool> = mixed.par_iter().map(|r| a.occluded(r)).collect();
    bad += wrong_occ(&occ_one);
    for entry in 0..3 {
        let mut hits = vec![None; mixed.len()];
        hits.par_chunks_mut(CHUNK)
            .zip(mixed.par_chunks(CHUNK))
            .enumerate()
            .for_each(|(k, (h, r))| match entry {
                0 => a.intersect_batch(r, h),
                1 => a.intersect_batch_coherent(r, h),
                _ => {
                    a.intersect_batch_raw_ng(r, h, k % 2 == 1);
                }
            });
        bad += wrong_hits(&hits);
    }
    let mut occ = vec![false; mixed.len()];
    occ.par_chunks_mut(CHUNK)
        .zip(mixed.par_chunks(CHUNK))
        .for_each(|(o, r)| a.occluded_batch(r, o));
    bad += wrong_occ(&occ);
    bad + (a.invalid_rays() - before).abs_diff(6 * fired)
}

/// Shadow-ray versions of the test rays: every second ray ends at half its
/// hit distance on `reference` (so that it is not occluded by that hit),
/// or at 1 where it misses.
fn shadow_rays(rays: &[TestRay], reference: &[Option<Hit>]) -> Vec<Ray> {
    rays.iter()
        .zip(reference)
        .enumerate()
        .map(|(i, (r, h))| {
            let mut s = r.ray;
            if i % 2 == 1 {
                s.tmax = h.map_or(1.0, |h| 0.5 * h.t);
            }
            s
        })
        .collect()
}

/// Count the rays where a backend's batch answers disagree with its one-ray
/// answers `one` by the rules of [`crosscheck`] (ties and boundary grazes
/// are not disagreements): (closest-hit disagreements, occlusion
/// disagreements, largest relative hit-point difference across the surface
/// where both found the same primitive).
fn batch_disagreements(
    one: &[Option<Hit>],
    b: &BatchAnswers,
    rays: &[Ray],
    shadow: &[Ray],
    scene: &Scene,
) -> (u64, u64, f32) {
    let mut max_normal = 0f32;
    let mut hit_bad = 0;
    let both = b.hits.iter().chain(&b.hits_coherent).chain(&b.hits_raw);
    for ((x, y), r) in one.iter().cycle().zip(both).zip(rays.iter().cycle()) {
        let graze = |h: &Hit| grazes_boundary(scene, r, h.geom_id, h.prim_id);
        match (x, y) {
            (None, None) => {}
            (Some(x), Some(y)) => {
                let rel = (x.t - y.t).abs() / distance_scale(r, x, y);
                if (x.geom_id, x.prim_id) == (y.geom_id, y.prim_id) {
                    if rel.is_finite() {
                        let cos = r.d.normalize_or_zero().dot(x.ng).abs();
                        max_normal = max_normal.max(rel * cos);
                    }
                } else if rel > TIE_TOLERANCE && !graze(if x.t < y.t { x } else { y }) {
                    hit_bad += 1;
                }
            }
            (Some(h), None) | (None, Some(h)) => hit_bad += u64::from(!graze(h)),
        }
    }
    let occ_bad = (0..b.occ.len())
        .filter(|&i| {
            let h = &b.shadow_hits[i];
            let explained =
                h.is_some_and(|h| grazes_boundary(scene, &shadow[i], h.geom_id, h.prim_id));
            (b.occ[i] != h.is_some() || b.occ_one[i] != h.is_some()) && !explained
        })
        .count() as u64;
    (hit_bad, occ_bad, max_normal)
}

/// The distance scale of [`crosscheck`]'s relative differences: the larger
/// hit distance, or the origin's magnitude where that bounds the precision.
fn distance_scale(r: &Ray, x: &Hit, y: &Hit) -> f32 {
    x.t.abs()
        .max(y.t.abs())
        .max(r.o.abs().max_element() / r.d.length())
        .max(f32::MIN_POSITIVE)
}

/// Whether `ray`, recomputed in f64, passes within the rounding band of the
/// boundary of primitive `prim` of shape `geom` (see [`BOUNDARY_TOLERANCE`]).
pub fn grazes_boundary(scene: &Scene, ray: &Ray, geom: u32, prim: u32) -> bool {
    let Some(shape) = scene.shapes.get(geom as usize) else {
        return false;
    };
    grazes_geometry(&shape.geometry, ray.o.as_dvec3(), ray.d.as_dvec3(), prim)
}

/// [`grazes_boundary`] for the ray `o + t d` (in `g`'s space) and primitive
/// `prim` of `g`.
fn grazes_geometry(g: &Geometry, o: glam::DVec3, d: glam::DVec3, prim: u32) -> bool {
    match g {
        Geometry::Instance(inst) => {
            // In the group's space, where the child's boundary is; the band
            // is relative to the coordinates there.
            let m = glam::DAffine3::from_mat3_translation(
                inst.to_object.matrix3.as_dmat3(),
                inst.to_object.translation.as_dvec3(),
            );
            grazes_geometry(
                &inst.child,
                m.transform_point3(o),
                m.transform_vector3(d),
                prim,
            )
        }
        Geometry::Cylinder(c) => {
            // In the unit cylinder's space: the silhouette (the line's
            // distance from the axis, in projection, is 1) and the two rims
            // (a root at z = 0 or 1). The band is BOUNDARY_TOLERANCE of the
            // world magnitudes, over the smaller of radius and length.
            let world = o.abs().max_element()
                + c.to_world.translation.abs().max_element()
                + (c.radius + c.length) as f64;
            let tol = BOUNDARY_TOLERANCE * world / (c.radius.min(c.length) as f64);
            let lo = c.to_object.transform_point3(o);
            let ld = c.to_object.transform_vector3(d);
            let a = ld.x * ld.x + ld.y * ld.y;
            if a.sqrt() <= tol * ld.length() {
                return true; // along the axis: rounding decides
            }
            let dist = (lo.x * ld.y - lo.y * ld.x).abs() / a.sqrt();
            if (dist - 1.0).abs() <= tol {
                return true;
            }
            let bh = ld.x * lo.x + ld.y * lo.y;
            let disc = bh * bh - a * (lo.x * lo.x + lo.y * lo.y - 1.0);
            if disc < 0.0 {
                return false;
            }
            [(-bh - disc.sqrt()) / a, (-bh + disc.sqrt()) / a]
                .iter()
                .map(|t| lo.z + ld.z * t)
                .any(|z| z.abs() <= tol || (z - 1.0).abs() <= tol)
        }
        _ => grazes_simple(g, o, d, prim),
    }
}

/// [`grazes_geometry`] for triangles and spheres.
fn grazes_simple(g: &Geometry, o: glam::DVec3, d: glam::DVec3, prim: u32) -> bool {
    match g {
        Geometry::Mesh(m) => {
            let Some(t) = m.indices.get(prim as usize) else {
                return false;
            };
            let p: Vec<glam::DVec3> = t
                .iter()
                .map(|&i| m.positions[i as usize].as_dvec3())
                .collect();
            let scale =
                o.abs().max_element() + p.iter().map(|q| q.abs().max_element()).fold(0.0, f64::max);
            let n = (p[1] - p[0]).cross(p[2] - p[0]);
            let area2 = n.length();
            let denom = n.dot(d);
            if area2 == 0.0 || (denom / (area2 * d.length())).abs() < BOUNDARY_TOLERANCE {
                return true; // parallel to the plane: rounding decides
            }
            let tt = n.dot(p[0] - o) / denom;
            // Distance in 3D from the ray's line to each edge segment (not the
            // in-plane distance, which a grazing ray inflates by 1/cos).
            let u = d.normalize();
            let mut closest = f64::INFINITY;
            for k in 0..3 {
                let (a, b) = (p[k], p[(k + 1) % 3]);
                let e = b - a;
                let ee = e.dot(e);
                if ee == 0.0 {
                    return true;
                }
                let w0 = o - a;
                let (bb, dd, e0) = (u.dot(e), u.dot(w0), e.dot(w0));
                let den = ee - bb * bb;
                // Minimiser over the segment of the (convex) distance to the line.
                let sp = if den > 0.0 { (e0 - bb * dd) / den } else { 0.0 };
                let q = a + e * sp.clamp(0.0, 1.0) - o;
                closest = closest.min((q - u * q.dot(u)).length());
            }
            closest <= BOUNDARY_TOLERANCE * (scale + tt.abs() * d.length())
        }
        Geometry::Sphere { center, radius } => {
            let c = center.as_dvec3();
            let dn = d.normalize();
            let oc = c - o;
            let perp = (oc - dn * oc.dot(dn)).length();
            let scale = o.abs().max_element() + c.abs().max_element() + *radius as f64;
            (perp - *radius as f64).abs() <= BOUNDARY_TOLERANCE * scale
        }
        Geometry::Curves(c) => curve_grazes(c, o, d, prim),
        Geometry::SdfGrid(g) => sdf_grazes(g, o, d, prim),
        Geometry::Cylinder(_) | Geometry::Instance(_) => false,
    }
}

/// Whether the line grazes curve segment `prim`: at some of 256 points of
/// the centre line, its distance from the line is within
/// [`CURVE_TOLERANCE`] of the radius there (Embree's round curves are
/// solved to about that relative precision, the B-spline by Newton steps).
fn curve_grazes(
    c: &crate::scene::curve::Curves,
    o: glam::DVec3,
    d: glam::DVec3,
    prim: u32,
) -> bool {
    let s = prim as usize;
    if s >= c.segments.len() {
        return false;
    }
    let u = d.normalize();
    (0..=256).any(|k| {
        let (p, _, _, r, _) = c.centre(s, k as f64 / 256.0);
        let q = p - o;
        let dist = (q - u * q.dot(u)).length();
        (dist - r).abs()
            <= CURVE_TOLERANCE * r.max(1e-6) + BOUNDARY_TOLERANCE * p.abs().max_element()
    })
}

/// Relative radius band in which the two backends may disagree on a curve
/// (see [`curve_grazes`]).
pub const CURVE_TOLERANCE: f64 = 2e-2;

/// Fire `rays` at both backends and count the disagreements that are not
/// ties or boundary grazes.
pub fn crosscheck(
    a: &dyn Accel,
    b: &dyn Accel,
    rays: &[TestRay],
    scene: &Scene,
) -> CrosscheckReport {
    let (ha, mrays_a) = trace_all(a, rays);
    let (hb, mrays_b) = trace_all(b, rays);
    let mut rep = CrosscheckReport {
        rays: rays.len() as u64,
        mrays_a,
        mrays_b,
        ..Default::default()
    };
    // The batch entry points against each backend's own one-ray answers
    // (the one-ray answers are compared across backends below).
    let plain: Vec<Ray> = rays.iter().map(|r| r.ray).collect();
    let shadow = shadow_rays(rays, &ha);
    let check = |acc: &dyn Accel, one: &[Option<Hit>]| {
        let answers = trace_all_batch(acc, &plain, &shadow);
        batch_disagreements(one, &answers, &plain, &shadow, scene)
    };
    let (ma, oa, na) = check(a, &ha);
    let (mb, ob, nb) = check(b, &hb);
    rep.batch_mismatches_a = ma;
    rep.batch_mismatches_b = mb;
    rep.occluded_mismatches_a = oa;
    rep.occluded_mismatches_b = ob;
    rep.max_rel_normal_diff_batch = na.max(nb);
    rep.invalid_answers_a = invalid_answers(a, &plain);
    rep.invalid_answers_b = invalid_answers(b, &plain);
    let diag: Vec<f32> = scene
        .shapes
        .iter()
        .map(|s| s.geometry.bounds().extent().length())
        .collect();
    for (i, r) in rays.iter().enumerate() {
        let self_a = is_self_hit(r, &ha[i], &diag);
        let self_b = is_self_hit(r, &hb[i], &diag);
        rep.self_hits_a += self_a as u64;
        rep.self_hits_b += self_b as u64;
        let graze = |h: &Hit| grazes_boundary(scene, &r.ray, h.geom_id, h.prim_id);
        let note = |rep: &mut CrosscheckReport, what: &str| {
            if rep.examples.len() < 20 {
                rep.examples.push(format!(
                    "{what}: {:?} ray {:?}: {} {:?}, {} {:?}",
                    r.kind,
                    r.ray,
                    a.name(),
                    ha[i],
                    b.name(),
                    hb[i]
                ));
            }
        };
        if self_a != self_b {
            rep.self_hit_disagreements += 1;
            continue;
        }
        match (&ha[i], &hb[i]) {
            (None, None) => {}
            (Some(x), Some(y)) => {
                let scale =
                    x.t.abs()
                        .max(y.t.abs())
                        .max(r.ray.o.abs().max_element() / r.ray.d.length())
                        .max(f32::MIN_POSITIVE);
                let rel = (x.t - y.t).abs() / scale;
                if (x.geom_id, x.prim_id) == (y.geom_id, y.prim_id) {
                    if rel.is_finite() {
                        rep.max_rel_distance_diff = rep.max_rel_distance_diff.max(rel);
                        let cos = (r.ray.d.normalize_or_zero().dot(x.ng)).abs();
                        rep.max_rel_normal_diff = rep.max_rel_normal_diff.max(rel * cos);
                    }
                } else if rel <= TIE_TOLERANCE {
                    rep.ties += 1;
                } else {
                    // The nearer hit is the one the other backend missed.
                    let nearer = if x.t < y.t { x } else { y };
                    if graze(nearer) {
                        rep.boundary += 1;
                    } else {
                        rep.id_mismatches += 1;
                        note(&mut rep, "id");
                    }
                }
            }
            (Some(h), None) | (None, Some(h)) => {
                if graze(h) {
                    rep.boundary += 1;
                } else {
                    rep.hit_mismatches += 1;
                    note(&mut rep, "hit");
                }
            }
        }
    }
    rep
}

/// Whether a hit or miss of voxel `prim` of an SDF grid by the line is
/// decided by rounding: moving the origin by [`BOUNDARY_TOLERANCE`] of the
/// coordinates' magnitude along any axis changes the answer of
/// [`crate::scene::shapes::sdfgrid::SdfGrid::intersect`] (a ray along a
/// voxel's face or edge, or tangent to the surface). Both backends call
/// that function; they differ only in how an instance's ray is transformed.
fn sdf_grazes(
    g: &crate::scene::shapes::sdfgrid::SdfGrid,
    o: glam::DVec3,
    d: glam::DVec3,
    prim: u32,
) -> bool {
    let (of, df) = (o.as_vec3(), d.as_vec3());
    let hit = |p: Vec3| g.intersect(prim, p, df, 0.0, f32::INFINITY).is_some();
    let base = hit(of);
    let b = g.bounds();
    let scale = o.abs().max_element() + b.min.abs().max(b.max.abs()).max_element() as f64;
    let eps = (BOUNDARY_TOLERANCE * scale) as f32;
    (0..6).any(|k| {
        let mut p = of;
        p[k / 2] += if k % 2 == 0 { eps } else { -eps };
        hit(p) != base
    })
}
