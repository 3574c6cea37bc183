//! Surfaces that rays pass through: `null` shapes and the transparent part
//! of `mask` shapes, removed at the intersection so that every integrator
//! and every shadow ray sees the same scene.
//!
//! [`build_for_scene`] wraps the chosen backend when some shape's BSDF can
//! pass light ([`crate::scene::bsdf::can_pass_through`]); otherwise it
//! returns the backend itself, at no cost. The wrapper answers a query by
//! asking the backend for the closest hit, and while that hit is on a
//! pass-through shape and the surface lets the ray through, asks again with
//! the same origin and direction and `tmin` just past the hit, leaving out
//! the surfaces that Mitsuba 3 does not see when it continues a path past
//! a `null` or `mask` surface (`si.spawn_ray`: the hit point moved along
//! the normal by `mag = (1 + max |p_i|) RayEpsilon`, `RayEpsilon = 1500 *
//! 2^-24`, `Interaction::offset_p` in
//! `include/mitsuba/render/interaction.h`, the direction kept): those the
//! moved ray starts beyond, such as a face parallel to the one crossed and
//! closer than `mag` behind it ([`in_spawn_slab`]). So the two faces of a
//! thin masked sheet (Bitterli's kitchen's blinds: 0.26 mm apart) let
//! light through once, with probability `1 - a`, not `(1 - a)^2`, while a
//! wall across the slab, met by a ray at grazing incidence, is seen, as in
//! Mitsuba. The backend answers the same ray as before with a larger
//! `tmin`, so the hits behind a pass-through surface are those without it,
//! bit for bit. Hit distances
//! stay relative to the caller's ray.
//!
//! The decision: a `null` surface always lets the ray through (unless it
//! bounds a participating medium: then it is kept, see [`wrap`]); a `mask`
//! surface with opacity `a` at the hit's texture coordinates
//! ([`crate::scene::bsdf::opacity`]) stops it with probability `a`, decided
//! by comparing `a` with a hash of the ray (origin, direction), the shape,
//! the primitive and the hit distance (pbrt-v4's stochastic alpha test,
//! `Primitive::Intersect`). The same ray always gets the same answer, so
//! images do not depend on the thread count, and different rays get
//! independent answers. At most [`MAX_CROSSINGS`] pass-through surfaces are
//! crossed by one ray; past that the ray is treated as escaping (a bound
//! against pathological stacks, never reached by real scenes).

use glam::Vec3;

use super::Accel;
use crate::geometry::{Hit, Ray};
use crate::sampling::{mix64, u64_to_unit_f32};
use crate::scene::bsdf;
use crate::scene::shape::surface_interaction;
use crate::scene::Scene;

/// The most pass-through surfaces one ray crosses.
pub const MAX_CROSSINGS: usize = 1024;

/// Mitsuba 3's `math::RayEpsilon<float>` (`1500 * dr::Epsilon<float>`, with
/// `dr::Epsilon<float> = 2^-24`): the relative offset of a ray spawned from
/// a surface (`include/mitsuba/core/math.h`).
pub const MITSUBA_RAY_EPSILON: f32 = 1500.0 / 16_777_216.0;

/// A backend with pass-through surfaces removed.
pub struct PassThrough<'a> {
    inner: Box<dyn Accel + 'a>,
    scene: &'a Scene,
    /// Per shape: whether its BSDF can let rays through.
    pass: Vec<bool>,
}

/// Build `backend` over `scene`'s shapes, wrapped in [`PassThrough`] when
/// some shape needs it.
pub fn build_for_scene<'a>(
    backend: super::Backend,
    scene: &'a Scene,
) -> Result<Box<dyn Accel + 'a>, String> {
    let inner = super::build_with(
        backend,
        &scene.geometries(),
        scene.embree_use_robust_intersections,
    )?;
    Ok(wrap(inner, scene))
}

/// Wrap an already built backend (see [`build_for_scene`]).
pub fn wrap<'a>(inner: Box<dyn Accel + 'a>, scene: &'a Scene) -> Box<dyn Accel + 'a> {
    // A `null` shape that bounds a participating medium is not removed: the
    // volumetric estimators must see it to change media (they step through
    // it themselves, `crate::integrators::volpath`).
    let pass: Vec<bool> = scene
        .shapes
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let b = &scene.bsdfs[s.bsdf];
            bsdf::can_pass_through(b)
                && !(matches!(b, crate::scene::Bsdf::Null(_)) && scene.media.has_media(i))
        })
        .collect();
    if pass.iter().any(|&p| p) {
        Box::new(PassThrough { inner, scene, pass })
    } else {
        inner
    }
}

/// A uniform number in [0, 1) from the ray and the hit.
fn hash_unit(ray: &Ray, hit: &Hit) -> f32 {
    let mut h = 0x9e37_79b9_7f4a_7c15u64;
    for v in [ray.o.x, ray.o.y, ray.o.z, ray.d.x, ray.d.y, ray.d.z, hit.t] {
        h = mix64(h ^ v.to_bits() as u64);
    }
    h = mix64(h ^ ((hit.geom_id as u64) << 32 | hit.prim_id as u64));
    u64_to_unit_f32(h)
}

impl PassThrough<'_> {
    /// Whether the surface of `hit` stops `ray`.
    fn stops(&self, ray: &Ray, hit: &Hit) -> bool {
        let i = hit.geom_id as usize;
        if !self.pass.get(i).copied().unwrap_or(false) {
            return true;
        }
        let shape = &self.scene.shapes[i];
        let b = &self.scene.bsdfs[shape.bsdf];
        if matches!(b, crate::scene::Bsdf::Null(_)) {
            return false;
        }
        let uv = surface_interaction(shape, i, ray, hit).tex();
        let a = bsdf::opacity(b, uv);
        a >= 1.0 || (a > 0.0 && hash_unit(ray, hit) < a)
    }

    fn first_stop(&self, ray: &Ray) -> Option<Hit> {
        let mut r = *ray;
        // The last surface crossed: its ray parameter, its unit normal on
        // the side the ray leaves toward, and Mitsuba's offset there.
        let mut crossed: Option<(f32, Vec3, f32)> = None;
        for _ in 0..=MAX_CROSSINGS {
            let h = self.inner.intersect(&r)?;
            let in_slab = crossed.is_some_and(|c| in_spawn_slab(ray, c, &h));
            if !in_slab {
                if self.stops(ray, &h) {
                    return Some(h);
                }
                let p = ray.o + ray.d * h.t;
                let mag = (1.0 + p.abs().max_element()) * MITSUBA_RAY_EPSILON;
                let n = h.ng.normalize_or_zero();
                let n = if n.dot(ray.d) >= 0.0 { n } else { -n };
                crossed = Some((h.t, n, mag));
            }
            // A few ulps past the hit, so the same surface is never
            // reported again.
            let next = h.t + h.t.abs() * 4.0 * f32::EPSILON + f32::MIN_POSITIVE;
            if !(next <= r.tmax) {
                return None;
            }
            r.tmin = next;
        }
        None
    }
}

/// Whether hit `h` of `ray`, past the pass-through surface crossed at ray
/// parameter `t1` with unit normal `n` (turned toward `ray.d`) and offset
/// `mag`, lies in the slab Mitsuba's `spawn_ray` leaves out: that ray
/// starts at `p + mag n` with the same direction, and meets the plane of
/// `h` (normal `n2`) at parameter `(t - t1) - mag (n . n2) / (d . n2)` of
/// its own, which must be positive for the surface to be seen. A second
/// face parallel to the crossed one (a thin sheet) within `mag` of it is
/// left out (parameter window `mag / |n . d|`), a surface across the slab
/// (a wall behind a mask met at grazing incidence) is not.
#[inline]
fn in_spawn_slab(ray: &Ray, (t1, n, mag): (f32, Vec3, f32), h: &Hit) -> bool {
    let x = n.dot(h.ng) / ray.d.dot(h.ng);
    h.t - t1 < mag * x
}

impl Accel for PassThrough<'_> {
    fn name(&self) -> &'static str {
        self.inner.name()
    }

    fn intersect(&self, ray: &Ray) -> Option<Hit> {
        self.first_stop(ray)
    }

    fn occluded(&self, ray: &Ray) -> bool {
        self.first_stop(ray).is_some()
    }

    /// The batches are the default loops over [`PassThrough::first_stop`]
    /// (not the inner backend's batches), so its bits.
    fn batches_are_one_ray_bits(&self) -> bool {
        true
    }

    /// The inner backend's count (a rejected ray stops at its first query).
    fn invalid_rays(&self) -> u64 {
        self.inner.invalid_rays()
    }
}
