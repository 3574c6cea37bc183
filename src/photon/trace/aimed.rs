//! The caustic pass's aimed emission across the wavefront's lanes, as
//! [`super::lanes`] computes the un-aimed one: for a pass whose photons
//! are aimed at one specular object (the common caustic scene: one glass
//! or mirror ball) and whose chosen emitter is an untextured sphere area
//! light, the emission samples of the free lanes' photons stage by stage
//! over arrays of the lanes: the point on the light (`aim::area_point`'s
//! sphere arm), its offset origin (`aim::aimed_area_origin`), the cone
//! toward the target's bounding sphere, the early exit of a cone wholly
//! behind the emitting side, a direction uniform in the cone and the
//! power `L cos A omega / p_choice` (`aim::retarget_one` and
//! `aim_in_cone`: one cone, mixture density `1 / omega`). Each stage runs
//! the one-photon code's IEEE operations in its order, so every photon
//! keeps its bits (`aimed_lane_emission_is_emit`, and the maps:
//! `wavefront_maps_are_the_one_ray_maps`); the sphere point's azimuth is
//! `warp::sin_cos_2pi`'s polynomial (in [`uniform_sphere_lanes`]), the
//! cone direction's libm `sincosf`, in a loop of its own (the polynomial
//! there made the stages around it dearer: BENCHMARKS.md, photonrate11's
//! section).
//! A lane whose photon is not this case (another emitter, the direction
//! sample's radius past 0.999, where `aimed_area_origin` declines) is left
//! to [`super::emit`].

use glam::{Vec2, Vec3};

use super::lanes::{uniform_sphere_lanes, Emissions, LaneEmit, SphereLight, UniformSphereLanes};
use super::{MapKind, PassOptions};
use crate::context::Context;
use crate::geometry::{gamma, offset_ray_origin, Frame};
use crate::sampling::Sampler;

/// Whether a pass's refill takes [`emit_lanes_aimed`]: caustic photons
/// aimed at exactly one target, a scene without media, a path to trace
/// (`max_depth > 0`), and some emitter of the case.
pub(super) fn applies(
    ctx: &Context,
    opts: &PassOptions,
    spheres: &[(Vec3, f32)],
    lights: &[Option<SphereLight>],
) -> bool {
    let aim = opts.kind == MapKind::Caustic && opts.targeting && !spheres.is_empty();
    aim && spheres.len() == 1
        && ctx.scene.media.is_empty()
        && opts.max_depth > 0
        && lights.iter().any(Option::is_some)
}

/// Emit the aimed photons `first..first + m` (`m <= W`) into `e`, lane `j`
/// holding photon `first + j`: its stream keyed by (seed, index) as
/// [`super::emit`] keys it, the same six draws, and for a [`SphereLight`]
/// emitter the outcome of `emit`'s aimed branch bit for bit:
/// [`LaneEmit::Dead`] (`aimed_area_origin` dropped it),
/// [`LaneEmit::Done`] (`retarget_one` found no light) or
/// [`LaneEmit::Path`]; other photons are left as [`LaneEmit::Other`].
/// `sphere` is the pass's one target. Only for a pass where [`applies`]
/// holds.
#[inline(never)]
pub(super) fn emit_lanes_aimed<const W: usize>(
    ctx: &Context,
    opts: &PassOptions,
    lights: &[Option<SphereLight>],
    sphere: (Vec3, f32),
    first: u64,
    m: usize,
    e: &mut Emissions<W>,
) {
    // Stage 1, per lane: the stream, its draws, the emitter and its light.
    let mut u_pos = [Vec2::ZERO; W];
    let mut u2 = [Vec2::ZERO; W];
    let mut light = [None::<SphereLight>; W];
    let mut pc = [0.0f32; W];
    for j in 0..m {
        let mut s = Sampler::new(opts.seed, first + j as u64, 0x9407_0000 + opts.kind as u64);
        let u_choice = s.next_1d();
        u_pos[j] = s.next_2d();
        let u_dir = s.next_2d();
        let _u_extra = s.next_1d();
        let _u_pick = s.next_1d();
        u2[j] = s.next_2d();
        e.samplers[j] = s;
        // `aimed_area_origin`'s cases: the direction sample's radius at
        // most 0.999, an emitter chosen, an untextured sphere light.
        let o = 2.0 * u_dir - Vec2::ONE;
        if !(o.x.abs().max(o.y.abs()) <= 0.999) {
            continue;
        }
        let Some((idx, p)) = ctx.lights.choose_emitter(u_choice) else {
            continue;
        };
        if let Some(Some(l)) = lights.get(idx) {
            light[j] = Some(*l);
            pc[j] = p;
        }
    }
    // The arithmetic stages run over the first `m` lanes rounded up to a
    // multiple of 4 (the vector width; the lanes past `m` compute on
    // zeros and are never read): a refill of the caustic pass has ~5 free
    // lanes of 16.
    let mv = m.next_multiple_of(4).min(W);
    // Stages 2 and 3: `square_to_uniform_sphere` across the lanes.
    let UniformSphereLanes {
        z,
        r,
        mut cos,
        mut sin,
    } = uniform_sphere_lanes(&u_pos, mv);
    // (`cos` and `sin` are reused for the direction's azimuth in stage 5.)
    // Stage 4: the point and its normal (`area_point`), the origin
    // (`spawn_ray(n)`), the cone toward the target (`aim::cone`), the
    // early exit's bound and the direction's polar angle (`aim_in_cone`).
    let (sc, sr) = sphere;
    let mut normal = [Vec3::ZERO; W];
    let mut unit = [false; W];
    let mut axis = [Vec3::ZERO; W];
    let mut cos_max = [0.0f32; W];
    let mut omega = [0.0f32; W];
    let mut behind = [false; W];
    let mut cos_t = [0.0f32; W];
    let mut sin_t = [0.0f32; W];
    let mut phi2 = [0.0f32; W];
    for j in 0..mv {
        let l = light[j].unwrap_or(NO_LIGHT);
        let dir = Vec3::new(r[j] * cos[j], r[j] * sin[j], z[j]);
        let (c, rad) = (l.center, l.radius);
        let p = c + dir * rad;
        let p_error = gamma(5) * (dir * rad).abs() + gamma(2) * (c.abs() + p.abs());
        let n = if l.flip { -dir } else { dir };
        normal[j] = n;
        unit[j] = (n.length_squared() - 1.0).abs() <= 1e-3;
        let o = offset_ray_origin(p, p_error, n, n);
        e.origin[j] = o;
        // `cone(o, sphere)`.
        let d = sc - o;
        let dist2 = d.length_squared();
        let inside = dist2 <= sr * sr;
        let cm = (1.0 - sr * sr / dist2).max(0.0).sqrt();
        let om = (2.0 * std::f32::consts::PI * (1.0 - cm)).max(f32::MIN_POSITIVE);
        let (ax, cm, om) = if inside {
            (Vec3::Z, -1.0, 4.0 * std::f32::consts::PI)
        } else {
            (d / dist2.sqrt(), cm, om)
        };
        axis[j] = ax;
        cos_max[j] = cm;
        omega[j] = om;
        // The early exit (the normal is unit here: `unit` or not the case).
        let cn = ax.dot(n);
        let sin_b = (1.0 - cm * cm).max(0.0).sqrt();
        let bound = cm * cn + sin_b * (1.0 - cn * cn).max(0.0).sqrt();
        behind[j] = cn < 0.0 && bound < -1e-3;
        let ct = 1.0 - u2[j].x * (1.0 - cm);
        cos_t[j] = ct;
        sin_t[j] = (1.0 - ct * ct).max(0.0).sqrt();
        phi2[j] = 2.0 * std::f32::consts::PI * u2[j].y;
    }
    // Stage 5: the direction's azimuth (libm, one lane at a time).
    for j in 0..m {
        cos[j] = phi2[j].cos();
        sin[j] = phi2[j].sin();
    }
    // Stage 6: the direction in the cone, its density, the power, and
    // each lane's outcome in the one-photon code's order of tests.
    for j in 0..mv {
        let l = light[j].unwrap_or(NO_LIGHT);
        let local = Vec3::new(sin_t[j] * cos[j], sin_t[j] * sin[j], cos_t[j]);
        let d = Frame::from_normal(axis[j])
            .to_world(local)
            .normalize_or_zero();
        e.dir[j] = d;
        let pdf = 1.0 / omega[j];
        let pdf = if d.dot(axis[j]) >= cos_max[j] {
            pdf
        } else {
            0.0
        };
        let cos_d = d.dot(normal[j]);
        // `aim_in_cone`'s power (`emitter_area` is the sampler's area).
        let power = l.radiance * (cos_d * l.area / (l.pmf * pdf));
        e.power[j] = power;
        // `aimed_area_origin`'s power test (`sample_emission`'s).
        let source = l.radiance * (std::f32::consts::PI * l.area / pc[j]);
        e.state[j] = if j >= m || light[j].is_none() || !unit[j] {
            LaneEmit::Other
        } else if !(source.max_element() > 0.0 && source.is_finite()) {
            LaneEmit::Dead
        } else if !(omega[j] > 0.0)
            || behind[j]
            || !(pdf > 0.0)
            || cos_d <= 0.0
            || !(power.max_element() > 0.0 && power.is_finite())
        {
            LaneEmit::Done
        } else {
            LaneEmit::Path
        };
    }
}

/// The light read by a lane that has none (its results are discarded).
const NO_LIGHT: SphereLight = SphereLight {
    center: Vec3::ZERO,
    radius: 1.0,
    flip: false,
    radiance: Vec3::ZERO,
    area: 1.0,
    pmf: 1.0,
};

#[cfg(test)]
mod tests {
    use super::super::lanes::sphere_lights;
    use super::super::{emit, Emitted, PhotonPath};
    use super::*;
    use crate::accel::{self, Backend};
    use crate::photon::aim::{bounding_spheres, specular_shapes};
    use crate::scene::light::Lights;

    /// The lanes' aimed emission is `emit`'s aimed branch bit for bit: on
    /// the glass scene's sphere light aimed at its glass ball, as it is,
    /// with the light's normals flipped (most photons then leave the side
    /// facing away from the ball: the early exit), with the ball moved
    /// around the light so that the light sits inside its bounding sphere
    /// (`cone`'s whole-sphere case), and with a dark light (no emitter to
    /// choose: every lane left to `emit`), for 20,000 photons each in batches of 1 to 16 lanes:
    /// every lane that is not [`LaneEmit::Other`] has `emit`'s outcome
    /// (dropped, done or a path), and a path its ray's origin, direction
    /// and power, its bounce 1 and `specular_only`, and its stream's next
    /// draw. The lanes left to `emit` are those whose direction sample's
    /// radius passes 0.999 (`1 - 0.999^2`, 0.2% of a uniform square,
    /// expected 40 of 20,000; at most 100 here), and paths and early exits
    /// both occur where the case makes them (asserted below), so the test
    /// cannot pass on one kind alone. (A dropped sample needs a chosen
    /// light of no power, which `Lights` does not choose: not reached.)
    #[test]
    fn aimed_lane_emission_is_emit() {
        for (case, flip, dark, surround) in [
            ("as is", false, false, false),
            ("flipped", true, false, false),
            ("light inside the target's sphere", false, false, true),
            ("dark", false, true, false),
        ] {
            let scene =
                super::super::tests::emission_scene("scenes/glass-sphere-caustic.xml", flip, dark);
            let acc = accel::build_for_scene(Backend::default_available(), &scene).unwrap();
            let lights = Lights::new(&scene);
            let ctx = Context {
                scene: &scene,
                accel: acc.as_ref(),
                lights: &lights,
            };
            let mut spheres = bounding_spheres(&scene, &specular_shapes(&scene));
            assert_eq!(spheres.len(), 1);
            if surround {
                // A target sphere about the light (centre (0.6, 4, -0.4),
                // radius 0.15): every origin is inside it.
                spheres[0] = (Vec3::new(0.6, 3.9, -0.4), 1.0);
            }
            let table = sphere_lights(&ctx);
            let opts = PassOptions {
                kind: MapKind::Caustic,
                target: 1,
                seed: 29,
                targeting: true,
                max_depth: 8,
            };
            if !dark {
                assert!(applies(&ctx, &opts, &spheres, &table));
            }
            let (mut paths, mut dead, mut done, mut other) = (0, 0, 0, 0);
            let mut em = Emissions::<16>::default();
            let (mut first, mut batch) = (0u64, 1usize);
            while first < 20_000 {
                let m = batch.min((20_000 - first) as usize);
                emit_lanes_aimed::<16>(&ctx, &opts, &table, spheres[0], first, m, &mut em);
                for j in 0..m {
                    let i = first + j as u64;
                    let what = format!("{case}: photon {i}");
                    let mut slot = PhotonPath::idle();
                    let want = emit(&ctx, &opts, &spheres, i, &mut slot);
                    match (em.state[j], want) {
                        (LaneEmit::Other, _) => other += 1,
                        (LaneEmit::Dead, Emitted::Dead) => dead += 1,
                        (LaneEmit::Done, Emitted::Done) => done += 1,
                        (LaneEmit::Path, Emitted::Path) => {
                            paths += 1;
                            let bits = |v: [Vec3; 3]| v.map(|v| v.to_array().map(f32::to_bits));
                            assert_eq!(
                                bits([em.origin[j], em.dir[j], em.power[j]]),
                                bits([slot.ray.o, slot.ray.d, slot.power]),
                                "{what}"
                            );
                            assert!(slot.bounce == 1 && slot.specular_only, "{what}");
                            let mut got = em.samplers[j].clone();
                            assert_eq!(got.next_1d().to_bits(), slot.s.next_1d().to_bits());
                        }
                        (got, _) => panic!("{what}: lanes say {got:?}, emit otherwise"),
                    }
                }
                first += m as u64;
                batch = batch % 16 + 1;
            }
            let what = format!("{case}: {paths} paths, {dead} dead, {done} done, {other} other");
            if dark {
                // No emitter to choose: every lane is left to `emit`.
                assert_eq!(other, 20_000, "{what}");
            } else {
                assert!(other <= 100 && paths > 1000 && dead == 0, "{what}");
                if !surround {
                    // Photons leaving the far side of the light exit early.
                    assert!(done > 1000, "{what}");
                }
            }
        }
    }
}
