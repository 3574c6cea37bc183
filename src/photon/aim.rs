//! Caustic photons aimed at the specular objects (the role of Jensen's
//! projection maps, *Realistic Image Synthesis Using Photon Maps*, 2001; here
//! cones toward bounding spheres). Each caustic photon leaves a point, spot or area
//! light toward the bounding sphere of a specular shape, chosen in
//! proportion to the solid angle it subtends from the emission point, and
//! its power is divided by the mixture density of all the cones, so no
//! photon is wasted on directions that cannot start a caustic path and the
//! estimate stays unbiased. [`super::trace`] calls [`retarget`] per photon.

use glam::{Vec2, Vec3};

use crate::context::Context;
use crate::geometry::{gamma, Frame, SurfacePoint};
use crate::sampling::warp;
use crate::scene::bsdf;
use crate::scene::light::EmissionSample;
use crate::scene::shape::ShapeSampler;
use crate::scene::{Emitter, Geometry, Scene, Spectrum};

/// Shapes that can start a caustic path: those a caustic photon passes
/// through, i.e. purely specular BSDFs (mirror, glass). A BSDF with any
/// non-delta part (rough metal, plastic) ends a caustic photon in
/// [`trace_one`] — it receives caustics but does not pass them on — so it
/// is neither a target nor a reason to build a caustic map. (Counting rough
/// metal here made a scene whose only shiny object is a `roughconductor`
/// emit photons up to the emission cap without storing one, and a glossy
/// floor a target that swallowed most caustic photons.)
pub fn specular_shapes(scene: &Scene) -> Vec<usize> {
    scene
        .shapes
        .iter()
        .enumerate()
        .filter(|(_, s)| {
            let b = &scene.bsdfs[s.bsdf];
            bsdf::has_delta(b) && !bsdf::has_smooth(b)
        })
        .map(|(i, _)| i)
        .collect()
}

/// Bounding spheres (centre, radius) of the given shapes.
pub(super) fn bounding_spheres(scene: &Scene, shapes: &[usize]) -> Vec<(Vec3, f32)> {
    shapes
        .iter()
        .map(|&i| match &scene.shapes[i].geometry {
            Geometry::Sphere { center, radius } => (*center, *radius),
            g => {
                let b = g.bounds();
                (
                    b.center(),
                    (b.extent().length() * 0.5).max(f32::MIN_POSITIVE),
                )
            }
        })
        .collect()
}

/// The cone toward a bounding sphere as seen from `x`: (axis, cos of the
/// half angle, solid angle). A point inside the sphere sees it everywhere.
fn cone(x: Vec3, (c, r): (Vec3, f32)) -> (Vec3, f32, f32) {
    let d = c - x;
    let dist2 = d.length_squared();
    if dist2 <= r * r {
        (Vec3::Z, -1.0, 4.0 * std::f32::consts::PI)
    } else {
        let cos_max = (1.0 - r * r / dist2).max(0.0).sqrt();
        let omega = 2.0 * std::f32::consts::PI * (1.0 - cos_max);
        (d / dist2.sqrt(), cos_max, omega.max(f32::MIN_POSITIVE))
    }
}

/// Cones toward up to this many specular objects are kept on the stack per
/// photon; more are recomputed on each pass over them (no allocation).
const STACK_CONES: usize = 16;

/// What [`retarget`] reads of an emission sample: the ray's origin, the
/// surface normal at it (area lights), the emitter and, for an area light,
/// the radiance at the point (unused for point and spot lights).
pub(super) type AimOrigin = (Vec3, Vec3, usize, Spectrum);

/// Re-aim an emission sample into the cones toward the specular objects.
/// The power becomes `Le(d) cos / (p_pos p_choice p_mix(d))` in place of the
/// emitter's own direction density; `None` if the emitter is not a point,
/// spot or area light (distant lights keep their own sampling) or the new
/// direction carries no light.
///
/// Only the emission sample's origin `o`, its surface normal `normal`, its
/// `emitter` and its radiance are read ([`AimOrigin`]; the emitter's own
/// direction is replaced).
pub(super) fn retarget(
    ctx: &Context,
    origin: AimOrigin,
    spheres: &[(Vec3, f32)],
    u_pick: f32,
    u_dir: Vec2,
) -> Option<EmissionSample> {
    // One target without the sums over cones; a stack of two cones for
    // two targets: clearing sixteen costs a photon ~45 instructions.
    if let [one] = spheres {
        retarget_one::<true>(ctx, origin, *one, u_dir)
    } else if spheres.len() <= 2 {
        retarget_in::<2, true>(ctx, origin, spheres, u_pick, u_dir)
    } else {
        retarget_in::<STACK_CONES, true>(ctx, origin, spheres, u_pick, u_dir)
    }
}

/// [`retarget`] with room for `K` cones on the stack; `EARLY` gives up on
/// an area light's photon as soon as its cone is seen to lie wholly behind
/// the emitting side (`false` only for the test that shows this changes no
/// result).
pub(super) fn retarget_in<const K: usize, const EARLY: bool>(
    ctx: &Context,
    (o, normal, emitter, radiance): AimOrigin,
    spheres: &[(Vec3, f32)],
    u_pick: f32,
    u_dir: Vec2,
) -> Option<EmissionSample> {
    // The cones, on the stack where they fit (this runs once per caustic
    // photon); the sums run in the same order either way.
    let mut stack = [(Vec3::Z, 0.0f32, 0.0f32); K];
    let on_stack = spheres.len() <= K;
    if on_stack {
        for (c, &s) in stack.iter_mut().zip(spheres) {
            *c = cone(o, s);
        }
    }
    let cone_at = |i: usize| {
        if on_stack {
            stack[i]
        } else {
            cone(o, spheres[i])
        }
    };
    let n = spheres.len();
    let total: f32 = (0..n).map(|i| cone_at(i).2).sum();
    if !(total > 0.0) {
        return None;
    }
    // Pick a cone by solid angle, then a direction uniform in it.
    let mut acc = 0.0;
    let mut pick = n - 1;
    for i in 0..n {
        acc += cone_at(i).2 / total;
        if u_pick < acc {
            pick = i;
            break;
        }
    }
    let (axis, cos_max, _) = cone_at(pick);
    // Mixture density over all cones containing d.
    let mixture = |d: Vec3| -> f32 {
        (0..n)
            .map(cone_at)
            .filter(|c| d.dot(c.0) >= c.1)
            .map(|c| (c.2 / total) / c.2)
            .sum()
    };
    aim_in_cone::<EARLY>(
        ctx,
        (o, normal, emitter, radiance),
        (axis, cos_max),
        u_dir,
        mixture,
    )
}

/// [`retarget_in`] for one target (the common case: one glass or mirror
/// object): the same result bit for bit without the sums over the cones.
/// With one cone of solid angle `omega`, `total` is `omega` (a sum of one
/// term), the pick is that cone whatever `u_pick` (`omega / omega` is
/// exactly 1), and the mixture density is `(omega / omega) / omega`, i.e.
/// `1 / omega`, where `d` lies in the cone and 0 elsewhere (tested against
/// [`retarget_in`]: `single_target_retarget_is_the_general_one`).
pub(super) fn retarget_one<const EARLY: bool>(
    ctx: &Context,
    (o, normal, emitter, radiance): AimOrigin,
    sphere: (Vec3, f32),
    u_dir: Vec2,
) -> Option<EmissionSample> {
    let (axis, cos_max, omega) = cone(o, sphere);
    if !(omega > 0.0) {
        return None;
    }
    let pdf = 1.0 / omega;
    let in_cone = move |d: Vec3| -> f32 {
        if d.dot(axis) >= cos_max {
            pdf
        } else {
            0.0
        }
    };
    aim_in_cone::<EARLY>(
        ctx,
        (o, normal, emitter, radiance),
        (axis, cos_max),
        u_dir,
        in_cone,
    )
}

/// The rest of a re-aim once the cone (`axis`, `cos_max`) is picked: the
/// early exit of an area light's photon (`EARLY`), a direction uniform in
/// the cone from `u_dir`, its density over all cones `mixture(d)`, and the
/// photon's power.
#[inline(always)]
fn aim_in_cone<const EARLY: bool>(
    ctx: &Context,
    (o, normal, emitter, radiance): AimOrigin,
    (axis, cos_max): (Vec3, f32),
    u_dir: Vec2,
    mixture: impl Fn(Vec3) -> f32,
) -> Option<EmissionSample> {
    let scene = ctx.scene;
    if EARLY && matches!(scene.emitters[emitter], Emitter::Area { .. }) {
        // Every direction `d` of the cone (half angle `b`, `cos b =
        // cos_max`) around the unit `axis` has `d . n <= cos(a - b)` with
        // `cos a = axis . n`: `cos_max c + sin b sqrt(1 - c^2)` for `c < 0`.
        // Below -1e-3 (the rounding of `d`, its frame and its
        // normalisation is ~1e-6) the area light's `cos <= 0` test below
        // fails whatever `d` is drawn: the same `None`, without drawing it.
        let c = axis.dot(normal);
        let sin_b = (1.0 - cos_max * cos_max).max(0.0).sqrt();
        let bound = cos_max * c + sin_b * (1.0 - c * c).max(0.0).sqrt();
        let unit = (normal.length_squared() - 1.0).abs() <= 1e-3;
        if unit && c < 0.0 && bound < -1e-3 {
            return None;
        }
    }
    let cos_t = 1.0 - u_dir.x * (1.0 - cos_max);
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let phi = 2.0 * std::f32::consts::PI * u_dir.y;
    let d = crate::geometry::Frame::from_normal(axis)
        .to_world(Vec3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t))
        .normalize_or_zero();
    let pdf = mixture(d);
    if !(pdf > 0.0) {
        return None;
    }
    let pc = ctx.lights.choice_pmf(emitter);
    let power = match &scene.emitters[emitter] {
        Emitter::Area { .. } => {
            // Position density 1/A as before; one-sided emission L cos over
            // the new direction density (L at the emission point, textured
            // or not).
            let cos = d.dot(normal);
            if cos <= 0.0 {
                return None;
            }
            let area = ctx.lights.emitter_area(emitter)?;
            radiance * (cos * area / (pc * pdf))
        }
        Emitter::Point { intensity, .. } => *intensity / (pc * pdf),
        s @ Emitter::Spot { .. } => crate::scene::light::spot_intensity(s, d) / (pc * pdf),
        _ => return None,
    };
    (power.max_element() > 0.0 && power.is_finite()).then(|| EmissionSample {
        ray: crate::geometry::Ray::new(o, d),
        power,
        emitter,
        normal,
        radiance,
    })
}

/// The part of an area light's emission sample
/// ([`Lights::sample_emission`](crate::scene::light::Lights::sample_emission))
/// that [`retarget`] reads — the ray's origin, the surface normal and the
/// emitter — for a photon about to be re-aimed, without the cosine-weighted
/// direction it replaces. That direction enters the origin only through the
/// side of the surface it leaves from (`offset_ray_origin` tests `d . n <
/// 0`), and where the concentric map's radius is at most 0.999 (`u_dir`'s
/// coordinates `2u - 1` within [-0.999, 0.999]) its local `z` is at least
/// `sqrt(1 - 0.999^2 (1 + 1e-6)) > 0.04`, so `d . n >= 0.04 - 1e-5 > 0` for a
/// unit normal and the offset goes along `+n`, as `spawn_ray(n)` offsets it:
/// the same origin bit for bit. `None`: not this case (another emitter, a
/// radius past 0.999, a normal that is not unit within 1e-3): the caller
/// takes the general sample. `Some(None)`: the sample is dropped at the
/// source, as the general one would be (zero or non-finite power).
#[inline]
pub(super) fn aimed_area_origin(
    ctx: &Context,
    u_choice: f32,
    u_pos: Vec2,
    u_dir: Vec2,
    u_extra: f32,
) -> Option<Option<AimOrigin>> {
    let o = 2.0 * u_dir - Vec2::ONE;
    if !(o.x.abs().max(o.y.abs()) <= 0.999) {
        return None;
    }
    let (idx, pc) = ctx.lights.choose_emitter(u_choice)?;
    // A textured emitter's radiance depends on the point: the general
    // sample reads it there.
    let Emitter::Area {
        shape,
        radiance,
        texture: None,
    } = &ctx.scene.emitters[idx]
    else {
        return None;
    };
    let sm = ctx.lights.area_sampler(idx)?;
    let point = area_point(ctx, sm, *shape, u_pos, u_extra);
    if !((point.n.length_squared() - 1.0).abs() <= 1e-3) {
        return None;
    }
    // `sample_emission`'s power and its test (its `out`).
    let power = *radiance * (std::f32::consts::PI * sm.area() / pc);
    if !(power.max_element() > 0.0 && power.is_finite()) {
        return Some(None);
    }
    Some(Some((point.spawn_ray(point.n).o, point.n, idx, *radiance)))
}

/// A uniform point on the area light `shape` whose sampler is `sm`:
/// `ShapeSampler::sample`'s point, with its sphere arm (`sample_geometry`)
/// inline and without the sample's area density and triangle fields, which
/// the photon pass does not read: the same point, error bound and normal
/// (after `flip_normals`).
#[inline(always)]
fn area_point(
    ctx: &Context,
    sm: &ShapeSampler,
    shape: usize,
    u_pos: Vec2,
    u_extra: f32,
) -> SurfacePoint {
    let sh = &ctx.scene.shapes[shape];
    match sh.geometry {
        Geometry::Sphere { center, radius } => {
            let dir = warp::square_to_uniform_sphere(u_pos);
            let p = center + dir * radius;
            let p_error = gamma(5) * (dir * radius).abs() + gamma(2) * (center.abs() + p.abs());
            SurfacePoint {
                p,
                p_error,
                n: if sh.flip_normals { -dir } else { dir },
            }
        }
        _ => sm.sample(sh, u_extra, u_pos).point,
    }
}

/// [`Lights::sample_emission`](crate::scene::light::Lights::sample_emission)
/// of an area light without a radiance texture (the photon pass's common
/// emitter), inline: a uniform point ([`area_point`]), a cosine-weighted
/// direction about its normal (the seed, slide 79) and the power `pi A L /
/// p_choice`, the same sample bit for bit (tested:
/// `area_emission_is_the_general_sample`). `None`: not this case (another
/// emitter, a textured one, no light); the caller takes the general sample.
/// `Some(None)`: the sample is dropped at the source, as the general one
/// would be (zero or non-finite power).
#[inline]
pub(super) fn area_emission(
    ctx: &Context,
    u_choice: f32,
    u_pos: Vec2,
    u_dir: Vec2,
    u_extra: f32,
) -> Option<Option<EmissionSample>> {
    let (idx, pc) = ctx.lights.choose_emitter(u_choice)?;
    let Emitter::Area {
        shape,
        radiance,
        texture: None,
    } = &ctx.scene.emitters[idx]
    else {
        return None;
    };
    let sm = ctx.lights.area_sampler(idx)?;
    let point = area_point(ctx, sm, *shape, u_pos, u_extra);
    let local = warp::square_to_cosine_hemisphere(u_dir);
    let d = Frame::from_normal(point.n).to_world(local);
    // L cos / (p_A * cos/pi) = pi A L, as `sample_emission` has it.
    let power = *radiance * (std::f32::consts::PI * sm.area() / pc);
    if !(power.max_element() > 0.0 && power.is_finite()) {
        return Some(None);
    }
    Some(Some(EmissionSample {
        ray: point.spawn_ray(d),
        power,
        emitter: idx,
        normal: point.n,
        radiance: *radiance,
    }))
}
