//! Pass 1 of photon mapping: photon tracing (the seed, slides 75-95).
//!
//! Photons leave the emitters (chosen in proportion to power,
//! [`Lights::sample_emission`]), scatter by Russian roulette on the BSDF's
//! albedo — absorbed, or reflected/transmitted with power `Phi * weight / q`
//! where `q` is the survival probability — so stored photons keep similar
//! powers (slides 83-93), and are stored at surfaces with a non-specular
//! component. Each carries `Phi / N` with `N` the number of photons
//! *emitted*, not stored (slide 76).
//!
//! Two maps: the **global** map keeps every non-specular hit of every path
//! (L {S|D}* D); the **caustic** map keeps the first non-specular hit of paths
//! that reached it through specular (delta) bounces only (L S+ D): a surface
//! with any non-delta part, glossy or diffuse, receives caustic photons and
//! ends them. Caustic
//! photons are aimed at the specular objects: each leaves a point, spot or
//! area light toward the bounding sphere of a specular shape, chosen in
//! proportion to the solid angle it subtends, and its power is divided by the
//! mixture density of all the cones, so no photon is wasted on directions
//! that cannot start a caustic path and the estimate stays unbiased.
//!
//! Photon `i` draws only from the stream keyed by (seed, i), and a pass keeps
//! the stores of photons 0, 1, ... in index order up to the first path that
//! brings them to the count asked for: the maps are bit-identical for any
//! thread count.

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use super::bounce::{PhotonTables, SmoothLobe};
use crate::context::Context;
use crate::geometry::{Hit, Ray};
use crate::sampling::Sampler;
use crate::scene::bsdf::{self, Lobe};
use crate::scene::light::EmissionSample;
use crate::scene::shape::{surface_interaction, surface_interaction_untangented};
use crate::scene::{Bsdf, Emitter, Geometry, Scene, Spectrum};

/// Which map a pass fills.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MapKind {
    /// Every non-specular hit of every path, L {S|D}* D (Jensen 2001).
    Global,
    /// The first non-specular hit after specular bounces only, L S+ D.
    Caustic,
    /// Scattering events inside participating media
    /// ([`super::media_trace`]).
    Volume,
}

/// A stored photon before packing: world position, power (not yet divided
/// by the number emitted), travel direction, and the bounce it was stored at.
#[derive(Clone, Copy, Debug)]
pub struct RawPhoton {
    /// World-space hit point.
    pub position: Vec3,
    /// Power carried (RGB flux, not yet divided by the photons emitted).
    pub power: Spectrum,
    /// Direction of travel when it hit.
    pub direction: Vec3,
    /// 1 for the first surface hit after leaving the light.
    pub bounce: u32,
    /// Geometric surface normal at the hit, on the side the photon arrived
    /// from (for precomputed irradiance, [`super::precomputed`]).
    pub normal: Vec3,
}

/// What a photon pass produced.
#[derive(Clone, Debug, Default)]
pub struct PhotonPass {
    /// Photons with power already divided by `emitted`.
    pub photons: Vec<RawPhoton>,
    /// Photons emitted (the N in Phi / N).
    pub emitted: u64,
    /// Whether the pass stopped at the emission cap before reaching the
    /// target count (too few photons stick: say so in the report).
    pub capped: bool,
    /// Emitted photons whose power came out zero or not finite and were
    /// dropped at the source.
    pub guarded: u64,
}

/// How photons are shot.
#[derive(Clone, Debug)]
pub struct PassOptions {
    /// Which map the pass fills.
    pub kind: MapKind,
    /// Photons to store (the pass stops with the first photon path whose
    /// stores reach it).
    pub target: usize,
    /// Seed of the photon streams: photon `i` draws from the stream keyed by (seed, i).
    pub seed: u64,
    /// Aim caustic photons at the specular objects' bounding spheres.
    pub targeting: bool,
    /// Longest photon path, in bounces.
    pub max_depth: u32,
}

/// Photons a pass emits at least before its deadline may end it (a pass cut
/// by `--time` still holds a map a budget's pilot can measure).
pub const MIN_EMITTED: u64 = 1 << 14;

/// Photon indices a thread traces at a time.
const CHUNK: u64 = 256;

/// Emission cap: a pass never emits more than this many photons per photon
/// asked for (a scene where almost nothing sticks must still end).
pub const MAX_EMITTED_PER_TARGET: u64 = 256;

/// Whether a BSDF sample came from a specular or glossy lobe (the S of the
/// L S+ D caustic paths).
pub(crate) fn is_specular(lobe: Lobe, delta: bool) -> bool {
    delta || matches!(lobe, Lobe::GlossyReflection | Lobe::GlossyTransmission)
}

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
fn bounding_spheres(scene: &Scene, shapes: &[usize]) -> Vec<(Vec3, f32)> {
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
type AimOrigin = (Vec3, Vec3, usize, Spectrum);

/// Re-aim an emission sample into the cones toward the specular objects.
/// The power becomes `Le(d) cos / (p_pos p_choice p_mix(d))` in place of the
/// emitter's own direction density; `None` if the emitter is not a point,
/// spot or area light (distant lights keep their own sampling) or the new
/// direction carries no light.
///
/// Only the emission sample's origin `o`, its surface normal `normal`, its
/// `emitter` and its radiance are read ([`AimOrigin`]; the emitter's own
/// direction is replaced).
fn retarget(
    ctx: &Context,
    origin: AimOrigin,
    spheres: &[(Vec3, f32)],
    u_pick: f32,
    u_dir: Vec2,
) -> Option<EmissionSample> {
    // A stack of two cones for the common one or two targets: clearing
    // sixteen costs a photon ~45 instructions.
    if spheres.len() <= 2 {
        retarget_in::<2, true>(ctx, origin, spheres, u_pick, u_dir)
    } else {
        retarget_in::<STACK_CONES, true>(ctx, origin, spheres, u_pick, u_dir)
    }
}

/// [`retarget`] with room for `K` cones on the stack; `EARLY` gives up on
/// an area light's photon as soon as its cone is seen to lie wholly behind
/// the emitting side (`false` only for the test that shows this changes no
/// result).
fn retarget_in<const K: usize, const EARLY: bool>(
    ctx: &Context,
    (o, normal, emitter, radiance): AimOrigin,
    spheres: &[(Vec3, f32)],
    u_pick: f32,
    u_dir: Vec2,
) -> Option<EmissionSample> {
    let scene = ctx.scene;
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
    // Mixture density over all cones containing d.
    let pdf: f32 = (0..n)
        .map(cone_at)
        .filter(|c| d.dot(c.0) >= c.1)
        .map(|c| (c.2 / total) / c.2)
        .sum();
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

/// Whether sampling `b` may read an interaction's tangents (`dp_du`,
/// `dp_dv`): anisotropic lobes and normal or bump maps do. Conservative:
/// only the BSDFs known not to read them say `false`, so a photon hitting
/// them takes [`surface_interaction_untangented`].
#[inline]
pub(crate) fn uses_tangents(b: &Bsdf) -> bool {
    match b {
        Bsdf::Diffuse(_)
        | Bsdf::Conductor(_)
        | Bsdf::Dielectric(_)
        | Bsdf::ThinDielectric(_)
        | Bsdf::Plastic(_)
        | Bsdf::Null(_) => false,
        _ => nested_uses_tangents(b),
    }
}

/// [`uses_tangents`] of the BSDFs that wrap others (out of line: it
/// recurses).
#[inline(never)]
fn nested_uses_tangents(b: &Bsdf) -> bool {
    match b {
        Bsdf::TwoSided(t) => {
            uses_tangents(&t.front) || t.back.as_deref().is_some_and(uses_tangents)
        }
        Bsdf::Mask(m) => uses_tangents(&m.nested),
        _ => true,
    }
}

/// Where a traced photon's stores go: a `Vec` for the photon maps, or a
/// callback that deposits them at once (progressive photon mapping keeps
/// no map).
pub trait PhotonSink {
    /// Take one stored photon.
    fn push(&mut self, p: RawPhoton);
}

impl PhotonSink for Vec<RawPhoton> {
    fn push(&mut self, p: RawPhoton) {
        Vec::push(self, p)
    }
}

/// Trace one photon (index `i`) and hand what it stores to `out`, with its
/// power *not* divided by the number emitted. `spheres` are the caustic
/// targets (empty for a global pass). `false` if the emission sample was
/// dropped at the source (counted as guarded).
pub fn trace_one<S: PhotonSink>(
    ctx: &Context,
    opts: &PassOptions,
    spheres: &[(Vec3, f32)],
    i: u64,
    out: &mut S,
) -> bool {
    trace_one_with::<S, true>(ctx, opts, &PhotonTables::default(), spheres, i, out)
}

/// [`trace_one`]; `LEAN` takes the specialised bounce of
/// [`super::bounce`] at diffuse mesh hits and
/// [`surface_interaction_untangented`] at other hits whose BSDF does not
/// read the tangents (`false` only for the tests that show this changes no
/// photon).
fn trace_one_with<S: PhotonSink, const LEAN: bool>(
    ctx: &Context,
    opts: &PassOptions,
    tables: &PhotonTables,
    spheres: &[(Vec3, f32)],
    i: u64,
    out: &mut S,
) -> bool {
    match emit(ctx, opts, spheres, i) {
        Emitted::Dead => false,
        Emitted::Done => true,
        Emitted::Media(e, mut s) => {
            // Media: free flights, scattering and null boundaries.
            super::media_trace::trace_in_media(ctx, opts, e, &mut s, out);
            true
        }
        Emitted::Path(mut p) => {
            loop {
                let hit = ctx.accel.intersect(&p.ray);
                let hit = hit.as_ref();
                if !scatter::<_, LEAN>(ctx, opts, tables, &mut p, hit, |r| out.push(r)) {
                    break;
                }
            }
            true
        }
    }
}

/// A photon between two surface hits: its random stream, power, next ray,
/// the bounce its next hit will be (1 = the first after the light) and
/// whether every bounce so far was specular; [`trace_one`] carries one
/// through its loop.
#[derive(Clone, Debug)]
pub(super) struct PhotonPath {
    pub(super) s: Sampler,
    pub(super) power: Spectrum,
    pub(super) ray: Ray,
    pub(super) bounce: u32,
    pub(super) specular_only: bool,
}

/// What emitting photon `i` gave.
enum Emitted {
    /// The emission sample was dropped at the source (counted as guarded).
    Dead,
    /// Emitted, and nothing to trace (the caustic re-aim found no light, or
    /// `max_depth` is 0).
    Done,
    /// A scene with media: the photon goes to [`super::media_trace`].
    Media(EmissionSample, Sampler),
    /// A surface path to trace, starting with `ray`.
    Path(PhotonPath),
}

/// Emit photon `i`: its emission sample from the stream keyed by (seed, i),
/// re-aimed at the caustic targets `spheres` on a caustic pass.
#[inline]
fn emit(ctx: &Context, opts: &PassOptions, spheres: &[(Vec3, f32)], i: u64) -> Emitted {
    let scene = ctx.scene;
    let mut s = Sampler::new(opts.seed, i, 0x9407_0000 + opts.kind as u64);
    let u_choice = s.next_1d();
    let u_pos = s.next_2d();
    let u_dir = s.next_2d();
    let u_extra = s.next_1d();
    let aim = opts.kind == MapKind::Caustic && opts.targeting && !spheres.is_empty();
    if aim {
        if let Some(origin) = aimed_area_origin(ctx, u_choice, u_pos, u_dir, u_extra) {
            let Some(origin) = origin else {
                return Emitted::Dead;
            };
            let u_pick = s.next_1d();
            let u2 = s.next_2d();
            return match retarget(ctx, origin, spheres, u_pick, u2) {
                Some(e) => emitted(scene, opts, e, s),
                None => Emitted::Done,
            };
        }
    }
    let Some(mut e) = ctx
        .lights
        .sample_emission(scene, u_choice, u_pos, u_dir, u_extra)
    else {
        return Emitted::Dead;
    };
    if aim {
        let is_local = matches!(
            scene.emitters[e.emitter],
            Emitter::Point { .. } | Emitter::Spot { .. } | Emitter::Area { .. }
        );
        if is_local {
            let u_pick = s.next_1d();
            let u2 = s.next_2d();
            match retarget(
                ctx,
                (e.ray.o, e.normal, e.emitter, e.radiance),
                spheres,
                u_pick,
                u2,
            ) {
                Some(r) => e = r,
                None => return Emitted::Done,
            }
        }
    }
    emitted(scene, opts, e, s)
}

/// What an emitted photon traces from its (final) emission sample `e` and
/// its stream `s`.
#[inline]
fn emitted(scene: &Scene, opts: &PassOptions, e: EmissionSample, s: Sampler) -> Emitted {
    if !scene.media.is_empty() {
        return Emitted::Media(e, s);
    }
    if opts.max_depth == 0 {
        return Emitted::Done;
    }
    Emitted::Path(PhotonPath {
        s,
        power: e.power,
        ray: e.ray,
        bounce: 1,
        specular_only: true,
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
fn aimed_area_origin(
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
    let point = sm.sample(&ctx.scene.shapes[*shape], u_extra, u_pos).point;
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

/// One bounce of photon `p` at its next hit `hit` (`None`: it left the
/// scene): store it where the map keeps it (through `store`), then sample
/// the BSDF and Russian roulette. `true` if the photon goes on, with
/// `p.ray` its next ray.
#[inline]
pub(super) fn scatter<F: FnMut(RawPhoton), const LEAN: bool>(
    ctx: &Context,
    opts: &PassOptions,
    tables: &PhotonTables,
    p: &mut PhotonPath,
    hit: Option<&Hit>,
    mut store: F,
) -> bool {
    let Some(hit) = hit else {
        return false;
    };
    let scene = ctx.scene;
    let bounce = p.bounce;
    let ray = &p.ray;
    let si = hit.geom_id as usize;
    let shape = &scene.shapes[si];
    let b = &scene.bsdfs[shape.bsdf];
    if LEAN {
        // The common surface, specialised (same bits, [`super::bounce`]).
        match (&shape.geometry, b) {
            (Geometry::Mesh(m), Bsdf::Diffuse(df)) => {
                return super::bounce::scatter_diffuse_mesh(
                    opts,
                    tables,
                    p,
                    m,
                    shape.flip_normals,
                    df,
                    si,
                    hit,
                    store,
                );
            }
            (Geometry::Sphere { center, radius }, _) => {
                if let Some(lobe) = SmoothLobe::of(b) {
                    return super::bounce::scatter_smooth_sphere(
                        opts,
                        p,
                        *center,
                        *radius,
                        shape.flip_normals,
                        &lobe,
                        hit,
                    );
                }
            }
            _ => {}
        }
    }
    let it = if LEAN && !uses_tangents(b) {
        surface_interaction_untangented(shape, si, ray, hit)
    } else {
        surface_interaction(shape, si, ray, hit)
    };
    let d = ray.d.normalize_or_zero();
    if bsdf::has_smooth(b) {
        let keep = match opts.kind {
            MapKind::Global => true,
            MapKind::Caustic => p.specular_only && bounce > 1,
            MapKind::Volume => false,
        };
        if keep {
            let n = if d.dot(it.point.n) <= 0.0 {
                it.point.n
            } else {
                -it.point.n
            };
            store(RawPhoton {
                position: it.point.p,
                power: p.power,
                direction: d,
                bounce,
                normal: n,
            });
        }
        if opts.kind == MapKind::Caustic {
            // A caustic path ends at its first non-specular surface.
            return false;
        }
    }
    // Scatter: the BSDF sampled as seen from where the photon came from.
    let s = &mut p.s;
    let u_lobe = s.next_1d();
    let u = s.next_2d();
    let u_rr = s.next_1d();
    let Some(bs) = bsdf::sample(b, &it, u_lobe, u) else {
        return false;
    };
    // Radiance-mode weights of refraction carry 1/eta^2; flux does not.
    let w = if bs.lobe.is_transmission() {
        bs.weight * (bs.eta * bs.eta)
    } else {
        bs.weight
    };
    if !w.is_finite() {
        return false;
    }
    if opts.kind == MapKind::Caustic && !is_specular(bs.lobe, bs.delta) {
        return false;
    }
    p.specular_only &= is_specular(bs.lobe, bs.delta);
    // Russian roulette on the scattering albedo (slides 83-93): survive
    // with q = max(w), capped at 1, and keep the photon's power similar.
    let q = w.max_element().min(1.0);
    if !(q > 0.0) || u_rr >= q {
        return false;
    }
    if bounce >= opts.max_depth {
        // The scalar loop's last bounce (its power and ray are not used).
        return false;
    }
    p.power *= w / q;
    p.ray = it.point.spawn_ray(bs.wi);
    p.bounce += 1;
    true
}

/// Trace photons until `opts.target` are stored (or the emission cap), in
/// parallel chunks; powers are divided by the number emitted. The map holds
/// exactly the photons of paths `0..=m`, `m` the first photon index whose
/// path brings the stores to the target (see [`trace_photons_until`]).
pub fn trace_photons(ctx: &Context, opts: &PassOptions) -> PhotonPass {
    trace_photons_until(ctx, opts, None)
}

/// What one chunk of photon indices stored: the stores in index order,
/// where each photon's stores end in them, and which photons were dropped
/// at the source (offsets in the chunk).
#[derive(Default)]
struct ChunkOut {
    photons: Vec<RawPhoton>,
    /// `ends[k]`: stores of the chunk's photons `0..=k`.
    ends: Vec<u32>,
    /// Offsets of the photons whose emission sample was dropped.
    dead: Vec<u16>,
}

impl ChunkOut {
    fn clear(&mut self) {
        self.photons.clear();
        self.ends.clear();
        self.dead.clear();
    }
}

/// [`trace_photons`] that also stops at the first chunk boundary past
/// `deadline`, once at least [`MIN_EMITTED`] photons are emitted (so a map
/// exists and a budget's pilot measures something); the powers are divided
/// by the photons actually emitted, so a pass cut short is as unbiased as a
/// full one, only noisier. A cut pass depends on the machine's speed (the
/// thread count does not change which photons it holds).
///
/// **Exact counts.** Photon `i`'s path depends only on (seed, `i`), and the
/// pass keeps, in index order, the stores of photons `0..=m` where `m` is
/// the first index at which they reach `opts.target`; it counts `emitted =
/// m + 1` (Phi / N, slide 76). A path is emitted whole or not at all — its
/// stores are never split, which would leave photons that were emitted
/// without some of their stores — so the map holds the target plus at most
/// the last path's stores less one. The same photons for any thread count.
///
/// **Stopping bias.** Ending at a store count makes `N = m + 1` random; the
/// stored power `Phi S_N / N` then has a relative bias of about `Var(N) /
/// E[N]^2 = sigma^2 / (mu T)` (renewal theory; `mu`, `sigma^2` the mean and
/// variance of one path's stores, `T` the target), which is the square of
/// the pass's own relative noise: 0.075% at `T` = 2000 in a closed box of
/// albedo 0.6 (`mu` = 2.5, `sigma^2` = 3.75), vanishing as `1/T` (the photon
/// map's estimate is consistent, not unbiased). Passes over one batch of
/// 16384 had it before too, at batch granularity.
///
/// The chunks are a bookkeeping unit, not a barrier: every thread takes the
/// next chunk of [`CHUNK`] photon indices from one counter and traces it,
/// and whichever thread completes the in-order prefix of chunks appends it
/// to the pass (a copy far faster than the tracing, which goes on
/// meanwhile). The pass ends inside the first chunk where the prefix reaches
/// the target (or at the cap, the deadline or a cancel); chunks a thread
/// started past it are abandoned.
pub fn trace_photons_until(
    ctx: &Context,
    opts: &PassOptions,
    deadline: Option<std::time::Instant>,
) -> PhotonPass {
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;

    let spheres = if opts.kind == MapKind::Caustic {
        bounding_spheres(ctx.scene, &specular_shapes(ctx.scene))
    } else {
        Vec::new()
    };
    if ctx.lights.is_empty() || opts.target == 0 || crate::cancel::cancelled() {
        return PhotonPass::default();
    }
    let tables = PhotonTables::new(ctx.scene);
    // At most `cap` photons are emitted; the last chunk may be short.
    let cap = (opts.target as u64).saturating_mul(MAX_EMITTED_PER_TARGET);
    let limit = usize::try_from(cap.div_ceil(CHUNK)).unwrap_or(usize::MAX);
    // Chunks of the first MIN_EMITTED photons (the deadline waits for them).
    let min_chunks = (MIN_EMITTED / CHUNK) as usize;

    /// The in-order prefix of the chunks that is done, already appended to
    /// the pass, and the chunks done out of order.
    struct Progress {
        /// Chunks 0..prefix are in `pass`.
        prefix: usize,
        pass: PhotonPass,
        /// Chunks done past the prefix, by index.
        pending: Vec<(usize, ChunkOut)>,
        /// Buffers of appended or abandoned chunks, for reuse (no memory is
        /// freshly mapped, and faulted in, per chunk).
        free: Vec<ChunkOut>,
    }
    let progress = Mutex::new(Progress {
        prefix: 0,
        pass: PhotonPass::default(),
        pending: Vec::new(),
        free: Vec::new(),
    });
    // Chunks handed out, and the number of chunks of the pass once known.
    let next = AtomicUsize::new(0);
    let end = AtomicUsize::new(usize::MAX);

    let worker = || {
        let mut out = ChunkOut::default();
        loop {
            if crate::cancel::cancelled() {
                return;
            }
            let c = next.fetch_add(1, Ordering::Relaxed);
            if c >= limit || c >= end.load(Ordering::Relaxed) {
                return;
            }
            out.clear();
            let first = c as u64 * CHUNK;
            let n = CHUNK.min(cap - first);
            // Abandon a chunk past the end of the pass once it is known.
            let abandon = || c >= end.load(Ordering::Relaxed);
            let mut abandoned = false;
            for k in 0..n {
                if k.is_multiple_of(64) && abandon() {
                    abandoned = true;
                    break;
                }
                let i = first + k;
                if !trace_one_with::<_, true>(ctx, opts, &tables, &spheres, i, &mut out.photons) {
                    out.dead.push(k as u16);
                }
                out.ends.push(out.photons.len() as u32);
            }
            if abandoned {
                continue;
            }
            let mut guard = progress.lock().expect("photon pass lock");
            let p = &mut *guard;
            let spare = p.free.pop().unwrap_or_default();
            p.pending.push((c, std::mem::replace(&mut out, spare)));
            // Append the chunks that extend the prefix, in index order.
            while end.load(Ordering::Relaxed) == usize::MAX {
                let Some(j) = p.pending.iter().position(|q| q.0 == p.prefix) else {
                    break;
                };
                let (_, buf) = p.pending.swap_remove(j);
                let before = p.pass.photons.len();
                let first = p.prefix as u64 * CHUNK;
                // The first photon of the chunk whose stores reach the
                // target, if one does: the pass ends with its path.
                let need = opts.target.saturating_sub(before);
                let cut = if buf.photons.len() >= need {
                    Some(buf.ends.partition_point(|&e| (e as usize) < need))
                } else {
                    None
                };
                let taken = cut.map_or(buf.ends.len(), |k| k + 1);
                let stores = buf.ends[..taken].last().map_or(0, |&e| e as usize);
                p.pass.photons.extend_from_slice(&buf.photons[..stores]);
                p.pass.guarded += buf.dead.iter().filter(|&&d| (d as usize) < taken).count() as u64;
                p.pass.emitted = first + taken as u64;
                p.free.push(buf);
                p.prefix += 1;
                if p.prefix == min_chunks && cut.is_none() {
                    // Room for the target (and the last path's stores) or,
                    // for a target the cap or deadline may cut, what the
                    // rate so far predicts to the cap.
                    let stored = p.pass.photons.len();
                    let predicted = (stored as u64)
                        .saturating_mul(cap / p.pass.emitted.max(1))
                        .min(usize::MAX as u64) as usize;
                    let room = predicted.min(opts.target.saturating_add(CHUNK as usize));
                    p.pass.photons.reserve(room.saturating_sub(stored));
                }
                if cut.is_some() {
                    end.store(p.prefix, Ordering::Relaxed);
                } else if p.prefix >= limit {
                    p.pass.capped = true;
                    end.store(p.prefix, Ordering::Relaxed);
                } else if p.prefix >= min_chunks
                    && deadline.is_some_and(|d| std::time::Instant::now() >= d)
                {
                    end.store(p.prefix, Ordering::Relaxed);
                }
            }
        }
    };
    let threads = rayon::current_num_threads().max(1);
    rayon::scope(|s| {
        for _ in 0..threads {
            s.spawn(|_| worker());
        }
    });

    // After a cancel the pass holds the whole chunks it appended.
    let mut pass = progress.into_inner().expect("photon pass lock").pass;
    if pass.emitted > 0 {
        let inv = 1.0 / pass.emitted as f32;
        pass.photons.par_iter_mut().for_each(|p| p.power *= inv);
    }
    pass
}

/// Total stored power per bounce (index 0 = first hit), in f64.
pub fn power_by_bounce(photons: &[RawPhoton]) -> Vec<[f64; 3]> {
    let mut v: Vec<[f64; 3]> = Vec::new();
    for p in photons {
        let b = p.bounce as usize - 1;
        if v.len() <= b {
            v.resize(b + 1, [0.0; 3]);
        }
        for (c, acc) in v[b].iter_mut().enumerate() {
            *acc += p.power[c] as f64;
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::{self, Backend};
    use crate::scene::light::Lights;

    /// Every field of each photon as bits (for exact comparisons).
    fn photon_bits(v: &[RawPhoton]) -> Vec<[u32; 13]> {
        v.iter()
            .map(|p| {
                let f = [
                    p.position.to_array(),
                    p.power.to_array(),
                    p.direction.to_array(),
                    p.normal.to_array(),
                ]
                .concat();
                let mut w = [p.bounce; 13];
                for (x, y) in w.iter_mut().zip(f) {
                    *x = y.to_bits();
                }
                w
            })
            .collect()
    }

    /// `scenes/FILE` loaded, its accelerator and lights, handed to `f`.
    fn with_scene<T>(file: &str, f: impl FnOnce(&Context) -> T) -> T {
        let scene = crate::scene::load_scene(std::path::Path::new(file), &[]).unwrap();
        let acc = accel::build_for_scene(Backend::default_available(), &scene).unwrap();
        let lights = Lights::new(&scene);
        f(&Context {
            scene: &scene,
            accel: acc.as_ref(),
            lights: &lights,
        })
    }

    /// What the pass must hold, by brute force: photons 0, 1, ... traced
    /// one after another on this thread until their stores reach the target
    /// (or the emission cap), powers divided by the count traced.
    fn serial_pass(ctx: &Context, opts: &PassOptions) -> (PhotonPass, usize) {
        let spheres = if opts.kind == MapKind::Caustic {
            bounding_spheres(ctx.scene, &specular_shapes(ctx.scene))
        } else {
            Vec::new()
        };
        let tables = PhotonTables::new(ctx.scene);
        let cap = opts.target as u64 * MAX_EMITTED_PER_TARGET;
        let mut pass = PhotonPass::default();
        let mut last = 0;
        while pass.photons.len() < opts.target && pass.emitted < cap {
            let before = pass.photons.len();
            let i = pass.emitted;
            if !trace_one_with::<_, true>(ctx, opts, &tables, &spheres, i, &mut pass.photons) {
                pass.guarded += 1;
            }
            pass.emitted += 1;
            last = pass.photons.len() - before;
        }
        pass.capped = pass.photons.len() < opts.target;
        let inv = 1.0 / pass.emitted as f32;
        for p in &mut pass.photons {
            p.power *= inv;
        }
        (pass, last)
    }

    /// A pass holds exactly the photon paths 0..=m, `m` the first index
    /// whose path brings the stores to the target, and counts m + 1
    /// emitted: the same photons bit for bit (powers divided by m + 1), the
    /// same emitted and guarded counts as tracing them one by one, on 1 and
    /// 2 threads, for targets of 1 photon, below one chunk's and one
    /// 16384-photon batch's stores (Cornell's first batch stored 30,322),
    /// between batches and above two; for the global, caustic and volume
    /// maps. The map holds the target plus less than the last path's stores.
    #[test]
    fn pass_keeps_the_paths_up_to_the_one_reaching_the_target() {
        let run = |threads: usize, ctx: &Context, o: &PassOptions| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| trace_photons(ctx, o))
        };
        for (file, kind, targets) in [
            (
                "scenes/cornell-box.xml",
                MapKind::Global,
                &[1, 100, 2000, 8000, 40_000, 70_000][..],
            ),
            (
                "scenes/glass-sphere-caustic.xml",
                MapKind::Caustic,
                &[1, 500, 5000, 30_000][..],
            ),
            (
                "scenes/volume-caustic.xml",
                MapKind::Volume,
                &[1, 300, 3000][..],
            ),
        ] {
            with_scene(file, |ctx| {
                for &target in targets {
                    let o = PassOptions {
                        kind,
                        target,
                        seed: 7,
                        targeting: true,
                        max_depth: 64,
                    };
                    let (want, last) = serial_pass(ctx, &o);
                    let n = want.photons.len();
                    assert!(!want.capped, "{file} {target}");
                    assert!(
                        n >= target && n - target < last.max(1),
                        "{file} {target}: {n} stored, the last path {last}"
                    );
                    for threads in [1, 2] {
                        let got = run(threads, ctx, &o);
                        let what = format!("{file} {kind:?} target {target}, {threads} threads");
                        assert_eq!(
                            (got.emitted, got.guarded, got.capped, got.photons.len()),
                            (want.emitted, want.guarded, want.capped, n),
                            "{what}"
                        );
                        assert!(
                            photon_bits(&got.photons) == photon_bits(&want.photons),
                            "{what}: photons differ"
                        );
                    }
                }
            });
        }
    }

    /// A pass where nothing sticks (caustic photons in the Cornell box,
    /// which has no specular object) stops at exactly the emission cap,
    /// `MAX_EMITTED_PER_TARGET` per photon asked (one chunk, several, and
    /// past the 16384 photons a deadline waits for), stores nothing and says
    /// it was capped.
    #[test]
    fn a_pass_that_stores_nothing_stops_at_the_cap() {
        with_scene("scenes/cornell-box.xml", |ctx| {
            for target in [1, 3, 70] {
                let o = PassOptions {
                    kind: MapKind::Caustic,
                    target,
                    seed: 1,
                    targeting: true,
                    max_depth: 64,
                };
                let p = trace_photons(ctx, &o);
                assert_eq!(
                    (p.emitted, p.photons.len(), p.capped),
                    (target as u64 * MAX_EMITTED_PER_TARGET, 0, true),
                    "target {target}"
                );
            }
        });
    }

    /// The specialised diffuse-mesh bounce ([`super::bounce`]) and the
    /// untangented interaction change no photon: the first 3 x 4096
    /// photons of a global and a caustic pass on the two photon scenes store
    /// the same positions, powers, directions, bounces and normals, bit for
    /// bit, with and without it (what the photons read of an interaction is
    /// the same; the tangents only feed BSDFs that `uses_tangents` keeps on
    /// the full path).
    #[test]
    fn untangented_hits_store_the_same_photons() {
        for (file, kind) in [
            ("scenes/cornell-box.xml", MapKind::Global),
            ("scenes/glass-sphere-caustic.xml", MapKind::Global),
            ("scenes/glass-sphere-caustic.xml", MapKind::Caustic),
        ] {
            let scene = crate::scene::load_scene(std::path::Path::new(file), &[]).unwrap();
            let acc = accel::build_for_scene(Backend::default_available(), &scene).unwrap();
            let lights = Lights::new(&scene);
            let ctx = Context {
                scene: &scene,
                accel: acc.as_ref(),
                lights: &lights,
            };
            let opts = PassOptions {
                kind,
                target: 1,
                seed: 3,
                targeting: true,
                max_depth: 64,
            };
            let spheres = if kind == MapKind::Caustic {
                bounding_spheres(&scene, &specular_shapes(&scene))
            } else {
                Vec::new()
            };
            let tables = PhotonTables::new(&scene);
            let (mut a, mut b) = (Vec::new(), Vec::new());
            for i in 0..3 * 4096 {
                let ka = trace_one_with::<_, true>(&ctx, &opts, &tables, &spheres, i, &mut a);
                let kb = trace_one_with::<_, false>(&ctx, &opts, &tables, &spheres, i, &mut b);
                assert_eq!(ka, kb);
            }
            assert!(a.len() > 1000, "{file}: {} photons", a.len());
            assert!(photon_bits(&a) == photon_bits(&b), "{file} {kind:?}");
        }
    }

    /// The aimed emission's shortcut is the general emission sample where
    /// it applies: on an area light on a mesh (the two-sphere Cornell box),
    /// on a sphere (the glass scene) and on each flipped, for 20,000 draws
    /// of which half put `u_dir` within 1e-3 of the concentric map's rim
    /// (where the cosine direction's `z` is smallest, and the bound of
    /// `aimed_area_origin` is tightest), [`aimed_area_origin`] gives the same
    /// origin, normal and emitter as `Lights::sample_emission`, bit for
    /// bit, or drops the sample where it does; and it applies to all but
    /// the rim's draws.
    #[test]
    fn aimed_emission_is_the_general_sample() {
        for (file, flip) in [
            ("scenes/cornell-both-maps.xml", false),
            ("scenes/cornell-both-maps.xml", true),
            ("scenes/glass-sphere-caustic.xml", false),
            ("scenes/glass-sphere-caustic.xml", true),
        ] {
            let path = std::path::Path::new(file);
            let mut scene = crate::scene::load_scene(path, &[]).unwrap();
            for s in scene.shapes.iter_mut().filter(|s| s.emitter.is_some()) {
                s.flip_normals = flip;
            }
            let acc = accel::build_for_scene(Backend::default_available(), &scene).unwrap();
            let lights = Lights::new(&scene);
            let ctx = Context {
                scene: &scene,
                accel: acc.as_ref(),
                lights: &lights,
            };
            let mut rng = Sampler::new(7, 1, 2);
            let (mut fast, mut dead) = (0, 0);
            for i in 0..20_000 {
                let u_choice = rng.next_1d();
                let u_pos = rng.next_2d();
                let mut u_dir = rng.next_2d();
                if i % 2 == 1 {
                    // Near the rim: one coordinate within 1e-3 of 0 or 1.
                    let rim = 1e-3 * rng.next_1d();
                    let v = if rng.next_1d() < 0.5 { rim } else { 1.0 - rim };
                    if rng.next_1d() < 0.5 {
                        u_dir.x = v;
                    } else {
                        u_dir.y = v;
                    }
                }
                let u_extra = rng.next_1d();
                let Some(got) = aimed_area_origin(&ctx, u_choice, u_pos, u_dir, u_extra) else {
                    continue;
                };
                fast += 1;
                let want = lights.sample_emission(&scene, u_choice, u_pos, u_dir, u_extra);
                let bits = |(o, n, e, l): AimOrigin| {
                    (
                        o.to_array().map(f32::to_bits),
                        n.to_array().map(f32::to_bits),
                        e,
                        l.to_array().map(f32::to_bits),
                    )
                };
                match (got, want) {
                    (Some(g), Some(w)) => assert_eq!(
                        bits(g),
                        bits((w.ray.o, w.normal, w.emitter, w.radiance)),
                        "{file} {i}"
                    ),
                    (None, None) => dead += 1,
                    (g, w) => panic!("{file} {i}: {g:?} against {:?}", w.map(|w| w.ray)),
                }
            }
            // All of the interior draws, and the rim's draws inside 0.999.
            assert!(
                fast > 10_000 && fast < 20_000,
                "{file}: {fast} on the shortcut"
            );
            assert_eq!(dead, 0, "{file}: these lights emit");
        }
    }

    /// `retarget`'s early exit changes no result: for 20,000 random
    /// origins and unit normals (normals half the time facing away from
    /// the targets) around the two-sphere Cornell box's mirror and glass
    /// balls and the glass scene's ball, re-aiming with and without it
    /// gives the same `None`s and the same samples bit for bit (over 5,000
    /// of each).
    #[test]
    fn retarget_early_exit_changes_nothing() {
        for file in [
            "scenes/cornell-both-maps.xml",
            "scenes/glass-sphere-caustic.xml",
        ] {
            let path = std::path::Path::new(file);
            let scene = crate::scene::load_scene(path, &[]).unwrap();
            let acc = accel::build_for_scene(Backend::default_available(), &scene).unwrap();
            let lights = Lights::new(&scene);
            let ctx = Context {
                scene: &scene,
                accel: acc.as_ref(),
                lights: &lights,
            };
            let emitter = (0..scene.emitters.len())
                .find(|&e| matches!(scene.emitters[e], Emitter::Area { .. }))
                .expect("an area light");
            let spheres = bounding_spheres(&scene, &specular_shapes(&scene));
            assert!(!spheres.is_empty());
            let (c, r) = spheres[0];
            let mut rng = Sampler::new(13, 0, 0);
            let (mut none, mut some) = (0, 0);
            for _ in 0..20_000 {
                let dir = crate::sampling::warp::square_to_uniform_sphere(rng.next_2d());
                let o = c + dir * (r * (1.2 + 6.0 * rng.next_1d()));
                let n = crate::sampling::warp::square_to_uniform_sphere(rng.next_2d());
                let (u_pick, u_dir) = (rng.next_1d(), rng.next_2d());
                let le = Spectrum::splat(1.0);
                let origin = (o, n, emitter, le);
                let a = retarget_in::<2, true>(&ctx, origin, &spheres, u_pick, u_dir);
                let b = retarget_in::<2, false>(&ctx, origin, &spheres, u_pick, u_dir);
                let bits = |e: &EmissionSample| {
                    [e.ray.o, e.ray.d, e.power, e.normal].map(|v| v.to_array().map(f32::to_bits))
                };
                assert_eq!(a.as_ref().map(bits), b.as_ref().map(bits), "{file}");
                if a.is_some() {
                    some += 1;
                } else {
                    none += 1;
                }
            }
            assert!(
                some > 5_000 && none > 5_000,
                "{file}: {some} aimed, {none} not"
            );
        }
    }

    /// The specialised bounce is the general path bit for bit on the hits
    /// the scenes' passes rarely give: flipped normals, meshes without
    /// shading normals or without uvs, a textured (checkerboard) reflectance,
    /// back-facing and grazing directions, the first and later bounces, both
    /// map kinds, the depth limit. Each of 4,000 random hits on the Cornell
    /// box's meshes (so altered) is scattered both ways from the same photon:
    /// the same decision, stores, next ray, power and state, bit for bit.
    #[test]
    fn specialised_bounce_is_the_general_path() {
        use crate::scene::texture::{Checkerboard, Texture};
        let path = std::path::Path::new("scenes/cornell-box.xml");
        let mut scene = crate::scene::load_scene(path, &[]).unwrap();
        for (k, s) in scene.shapes.iter_mut().enumerate() {
            s.flip_normals = k % 2 == 1;
            if let Geometry::Mesh(m) = &mut s.geometry {
                match k % 3 {
                    0 => m.normals = None,
                    1 => m.uvs = None,
                    _ => {}
                }
            }
        }
        let checker = Texture::Checkerboard(std::sync::Arc::new(Checkerboard {
            color0: Texture::Constant(Vec3::new(0.8, 0.1, 0.3)),
            color1: Texture::Constant(Vec3::splat(0.4)),
            to_uv: glam::Affine2::from_scale(Vec2::splat(4.0)),
        }));
        let mut textured = false;
        for b in scene.bsdfs.iter_mut().take(1) {
            if let Bsdf::Diffuse(d) = b {
                d.reflectance = checker.clone();
                textured = true;
            }
        }
        assert!(textured, "the first BSDF of the Cornell box is diffuse");
        let acc = accel::build_for_scene(Backend::default_available(), &scene).unwrap();
        let lights = Lights::new(&scene);
        let ctx = Context {
            scene: &scene,
            accel: acc.as_ref(),
            lights: &lights,
        };
        let meshes: Vec<usize> = (0..scene.shapes.len())
            .filter(|&i| {
                matches!(scene.shapes[i].geometry, Geometry::Mesh(_))
                    && matches!(scene.bsdfs[scene.shapes[i].bsdf], Bsdf::Diffuse(_))
            })
            .collect();
        assert!(meshes.len() >= 5);
        let (tables, none) = (PhotonTables::new(&scene), PhotonTables::default());
        let mut rng = Sampler::new(5, 0, 0);
        let (mut went_on, mut stored) = (0, 0);
        for i in 0..4000u64 {
            let si = meshes[i as usize % meshes.len()];
            let Geometry::Mesh(m) = &scene.shapes[si].geometry else {
                unreachable!()
            };
            let prim = (rng.next_1d() * m.indices.len() as f32) as u32;
            let u = rng.next_2d();
            let (b1, b2) = if u.x + u.y > 1.0 {
                (1.0 - u.x, 1.0 - u.y)
            } else {
                (u.x, u.y)
            };
            let hit = Hit {
                t: 1.0,
                geom_id: si as u32,
                prim_id: prim.min(m.indices.len() as u32 - 1),
                u: b1,
                v: b2,
                ng: Vec3::Z,
            };
            let d = crate::sampling::warp::square_to_uniform_sphere(rng.next_2d())
                * (0.5 + 2.0 * rng.next_1d());
            let ray = Ray::new(Vec3::new(0.1, 0.2, -0.3), d);
            for kind in [MapKind::Global, MapKind::Caustic] {
                let opts = PassOptions {
                    kind,
                    target: 1,
                    seed: 3,
                    targeting: true,
                    max_depth: 3,
                };
                for (bounce, specular_only) in [(1, true), (2, true), (2, false), (3, false)] {
                    let p0 = PhotonPath {
                        s: Sampler::new(9, i, bounce as u64),
                        power: Vec3::new(1.0, 0.5, 0.25),
                        ray,
                        bounce,
                        specular_only,
                    };
                    let (mut a, mut b) = (p0.clone(), p0);
                    let (mut sa, mut sb) = (Vec::new(), Vec::new());
                    // With the tables, without (per hit), and the general path.
                    let t = if i % 2 == 0 { &tables } else { &none };
                    let ka = scatter::<_, true>(&ctx, &opts, t, &mut a, Some(&hit), |r| sa.push(r));
                    let kb =
                        scatter::<_, false>(&ctx, &opts, t, &mut b, Some(&hit), |r| sb.push(r));
                    assert_eq!(ka, kb, "hit {i} {kind:?} bounce {bounce}");
                    assert!(
                        photon_bits(&sa) == photon_bits(&sb),
                        "hit {i}: stores differ"
                    );
                    stored += sa.len();
                    if ka {
                        went_on += 1;
                        let st = |p: &mut PhotonPath| {
                            (
                                [p.ray.o, p.ray.d, p.power].map(|v| v.to_array().map(f32::to_bits)),
                                p.bounce,
                                p.specular_only,
                                p.s.next_1d().to_bits(),
                            )
                        };
                        assert_eq!(st(&mut a.clone()), st(&mut b.clone()), "hit {i}");
                    }
                }
            }
        }
        // Enough of every outcome to mean something (about half the hits
        // face the photon; of those the roulette keeps about 0.6).
        assert!(
            went_on > 1000 && stored > 4000,
            "{went_on} went on, {stored} stored"
        );
    }
}
