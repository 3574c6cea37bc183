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
//! Photon `i` draws only from the stream keyed by (seed, i), batches are
//! fixed in size and concatenated in order: the maps are bit-identical for
//! any thread count.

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
    Global,
    Caustic,
    /// Scattering events inside participating media
    /// ([`super::media_trace`]).
    Volume,
}

/// A stored photon before packing: world position, power (not yet divided
/// by the number emitted), travel direction, and the bounce it was stored at.
#[derive(Clone, Copy, Debug)]
pub struct RawPhoton {
    pub position: Vec3,
    pub power: Spectrum,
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
    pub kind: MapKind,
    /// Photons to store (the pass stops at the first batch reaching it).
    pub target: usize,
    pub seed: u64,
    /// Aim caustic photons at the specular objects' bounding spheres.
    pub targeting: bool,
    /// Longest photon path, in bounces.
    pub max_depth: u32,
}

/// Photons emitted per batch: a pass emits a whole number of batches.
pub const BATCH: u64 = 1 << 14;

/// Photon indices a thread traces at a time (a batch is 64 chunks).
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

/// Re-aim an emission sample into the cones toward the specular objects.
/// The power becomes `Le(d) cos / (p_pos p_choice p_mix(d))` in place of the
/// emitter's own direction density; `None` if the emitter is not a point,
/// spot or area light (distant lights keep their own sampling) or the new
/// direction carries no light.
///
/// Only the emission sample's origin `o`, its surface normal `normal` and
/// its `emitter` are read (the emitter's own direction is replaced).
fn retarget(
    ctx: &Context,
    origin: (Vec3, Vec3, usize),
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
    (o, normal, emitter): (Vec3, Vec3, usize),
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
        Emitter::Area { radiance, .. } => {
            // Position density 1/A as before; one-sided emission L cos over
            // the new direction density.
            let cos = d.dot(normal);
            if cos <= 0.0 {
                return None;
            }
            let area = ctx.lights.emitter_area(emitter)?;
            *radiance * (cos * area / (pc * pdf))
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
            match retarget(ctx, (e.ray.o, e.normal, e.emitter), spheres, u_pick, u2) {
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
) -> Option<Option<(Vec3, Vec3, usize)>> {
    let o = 2.0 * u_dir - Vec2::ONE;
    if !(o.x.abs().max(o.y.abs()) <= 0.999) {
        return None;
    }
    let (idx, pc) = ctx.lights.choose_emitter(u_choice)?;
    let Emitter::Area { shape, radiance } = &ctx.scene.emitters[idx] else {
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
    Some(Some((point.spawn_ray(point.n).o, point.n, idx)))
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
/// parallel batches; powers are divided by the number emitted.
pub fn trace_photons(ctx: &Context, opts: &PassOptions) -> PhotonPass {
    trace_photons_until(ctx, opts, None)
}

/// [`trace_photons`] that also stops after the first batch to end past
/// `deadline` (at least one batch is traced, so a map exists); the powers
/// are divided by the photons actually emitted, so a pass cut short is as
/// unbiased as a full one, only noisier. A cut pass depends on the machine's
/// speed (the thread count does not change which photons a batch holds).
///
/// The batches are a bookkeeping unit, not a barrier: every thread takes the
/// next chunk of [`CHUNK`] photon indices from one counter and traces it,
/// and the pass ends at the first batch boundary, in index order, where the
/// chunks before it have stored `opts.target` photons (or the cap, the
/// deadline or a cancel is met). Chunks a thread started past that boundary
/// are abandoned. So the photons are those of the batch loop (the same
/// indices, concatenated in index order, the same for any thread count),
/// without the idle tail and serial copy that a barrier per batch costs
/// two threads. Whichever thread completes the in-order prefix appends it to
/// the pass (a copy far faster than the tracing, which goes on meanwhile).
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
    let cap = (opts.target as u64).saturating_mul(MAX_EMITTED_PER_TARGET);
    let per_batch = (BATCH / CHUNK) as usize;
    // The batch loop ran batches while fewer than `cap` had been emitted.
    let limit = usize::try_from(cap.div_ceil(BATCH))
        .unwrap_or(usize::MAX)
        .saturating_mul(per_batch);

    /// The in-order prefix of the chunks that is done, already appended to
    /// the pass, and the chunks done out of order.
    struct Progress {
        /// Chunks 0..prefix are in `pass`.
        prefix: usize,
        pass: PhotonPass,
        /// Photons and dropped samples of the whole batches in `pass`.
        whole: (usize, u64),
        /// Chunks done past the prefix, by index: stores and dropped samples.
        pending: Vec<(usize, Vec<RawPhoton>, u64)>,
        /// Buffers of appended or abandoned chunks, for reuse (no memory is
        /// freshly mapped, and faulted in, per chunk).
        free: Vec<Vec<RawPhoton>>,
    }
    let progress = Mutex::new(Progress {
        prefix: 0,
        pass: PhotonPass::default(),
        whole: (0, 0),
        pending: Vec::new(),
        free: Vec::new(),
    });
    // Chunks handed out, and the number of chunks of the pass once known.
    let next = AtomicUsize::new(0);
    let end = AtomicUsize::new(usize::MAX);

    let worker = || {
        let mut out = Vec::new();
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
            // Abandon a chunk past the end of the pass once it is known.
            let abandon = || c >= end.load(Ordering::Relaxed);
            let mut dead = Some(0u64);
            for k in 0..CHUNK {
                if k.is_multiple_of(64) && abandon() {
                    dead = None;
                    break;
                }
                if !trace_one_with::<_, true>(ctx, opts, &tables, &spheres, first + k, &mut out) {
                    dead = dead.map(|d| d + 1);
                }
            }
            let Some(dead) = dead else {
                continue;
            };
            let mut guard = progress.lock().expect("photon pass lock");
            let p = &mut *guard;
            let spare = p.free.pop().unwrap_or_default();
            p.pending
                .push((c, std::mem::replace(&mut out, spare), dead));
            // Append the chunks that extend the prefix, in index order.
            while end.load(Ordering::Relaxed) == usize::MAX {
                let Some(j) = p.pending.iter().position(|q| q.0 == p.prefix) else {
                    break;
                };
                let (_, buf, dead) = p.pending.swap_remove(j);
                p.pass.photons.extend_from_slice(&buf);
                p.pass.guarded += dead;
                p.free.push(buf);
                p.prefix += 1;
                if !p.prefix.is_multiple_of(per_batch) {
                    continue;
                }
                let stored = p.pass.photons.len();
                p.whole = (stored, p.pass.guarded);
                if p.prefix == per_batch {
                    // Room for the batches to the target plus one (the pass
                    // stops at the first batch reaching it), estimated from
                    // the first batch and capped by the memory a target of
                    // this size allows.
                    let batches = opts.target.div_ceil(stored.max(1)) + 1;
                    let room = stored
                        .saturating_mul(batches)
                        .min(opts.target.saturating_mul(2));
                    p.pass.photons.reserve(room.saturating_sub(stored));
                }
                let reached = stored >= opts.target;
                if !reached && p.prefix >= limit {
                    p.pass.capped = true;
                }
                if reached
                    || p.prefix >= limit
                    || deadline.is_some_and(|d| std::time::Instant::now() >= d)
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

    let p = progress.into_inner().expect("photon pass lock");
    let mut pass = p.pass;
    // A cancelled pass ends at the last whole batch it appended.
    let n_chunks = match end.load(Ordering::Relaxed) {
        usize::MAX => p.prefix / per_batch * per_batch,
        e => e,
    };
    if n_chunks < p.prefix {
        // Only after a cancel: keep the whole batches.
        pass.photons.truncate(p.whole.0);
        pass.guarded = p.whole.1;
    }
    pass.emitted = n_chunks as u64 * CHUNK;
    let inv = 1.0 / pass.emitted as f32;
    pass.photons.par_iter_mut().for_each(|p| p.power *= inv);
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
                let bits = |(o, n, e): (Vec3, Vec3, usize)| {
                    (
                        o.to_array().map(f32::to_bits),
                        n.to_array().map(f32::to_bits),
                        e,
                    )
                };
                match (got, want) {
                    (Some(g), Some(w)) => {
                        assert_eq!(bits(g), bits((w.ray.o, w.normal, w.emitter)), "{file} {i}")
                    }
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
                let a = retarget_in::<2, true>(&ctx, (o, n, emitter), &spheres, u_pick, u_dir);
                let b = retarget_in::<2, false>(&ctx, (o, n, emitter), &spheres, u_pick, u_dir);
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
