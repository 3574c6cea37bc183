//! `sppm`: stochastic progressive photon mapping (Hachisuka and Jensen
//! 2009, *Stochastic progressive photon mapping*, ACM TOG 28(5); after
//! Hachisuka, Ogaki and Jensen 2008, *Progressive photon mapping*).
//!
//! Parameters (named as Mitsuba 0.6's `sppm`):
//! - `photon_count` (integer, default -1 = the pixel count, pbrt-v4's
//!   rule): photon paths *emitted* per pass (Mitsuba counts photons stored;
//!   emitted paths make a pass's cost independent of the scene's albedo).
//!   Mitsuba's default is a fixed 250000; more, shorter passes shrink the
//!   radii sooner (R^2 falls per pass, not per photon): on the glass-sphere
//!   caustic at 64x64 in 8 s, 250000 per pass (21 passes) gave relMSE
//!   2.0e-2, 10000 (285 passes) 6.0e-3, the pixel count 4096 (391) 7.0e-3;
//! - `initial_radius` (float, default 0 = automatic): the radius every
//!   pixel starts from. Automatic is one pixel footprint at the median
//!   distance of the surfaces the camera sees (a 16x16 grid of rays): the
//!   jittered visible points already spread over the pixel, and a wider
//!   disc blurs what the image could resolve, which relMSE punishes next to
//!   a sharp caustic (1 footprint: 6.4e-3, 2.5 footprints: 3.3e-2 on the
//!   glass-sphere caustic at 64x64 in 8 s). Mitsuba 0.6 takes
//!   `5 r / max(width, height)` with `r` the radius of the scene's bounding
//!   sphere, 2.5 footprints where that sphere fills the view, 8 on the
//!   glass-sphere caustic (a wide floor, a high light). Mitsuba's rule
//!   remains the fallback when no camera ray hits a surface;
//! - `alpha` (float in (0, 1], default 0.7): the fraction of new photons
//!   kept per pass, which sets how fast the radii shrink;
//! - `max_depth` (integer, default -1 = unbounded): the longest path in
//!   segments, camera and light sides together, as `path` counts it (1
//!   shows only emitters, 2 adds direct light). Mitsuba 0.6 defaults to 5;
//!   unbounded here so that `sppm` converges to the image `path` converges
//!   to;
//! - `granularity` (integer, default 500): photons per work unit.
//!
//! No `rr_depth`: photons are ended by Russian roulette on the albedo from
//! the first bounce ([`crate::photon::trace`]), camera paths follow delta
//! lobes only.
//!
//! ## One pass
//!
//! 1. **Visible points**: one camera ray per pixel, through a new jittered
//!    position in the pixel each pass (sample `k` of the pixel's stream for
//!    pass `k`), follows delta lobes (mirrors, glass) to the first surface
//!    with a non-delta part, the pass's visible point, with the path's
//!    throughput `beta`. Emission met on the way and at the point is added
//!    to the pixel's camera term. At a BSDF with both parts (plastic) the
//!    point is made there with probability 1/2 and the delta lobe followed
//!    otherwise, each branch weighted by 2 (unbiased; one point per pixel).
//! 2. **Direct light by next-event estimation** at the visible point: one
//!    light sample and a shadow ray, added to the camera term. Mitsuba 0.6
//!    leaves direct light to the photons; pbrt-v4 samples it at the visible
//!    point and skips the photons' first hits. This follows pbrt-v4: direct
//!    light is usually the largest and sharpest term, and NEE estimates it
//!    without the blur (and so the bias) of a density estimate, so the bias
//!    that remains is that of indirect light and caustics alone. Photons
//!    therefore deposit only from their second surface hit on (`bounce >=
//!    2`, light that left another surface first; a caustic's photons reach
//!    the floor at bounce 2 through the glass, which blocks shadow rays).
//! 3. **Photon pass**: `photon_count` paths from the lights
//!    ([`crate::photon::trace::trace_one`], the photon maps' own tracer,
//!    with per-pass, per-photon seeds). Each stored hit is looked up in a
//!    hash grid over this pass's visible points (pbrt-v4's: cells of the
//!    largest radius, each point listed in the buckets of the cells its
//!    sphere touches) and deposits `Phi += beta f(wo, wi) Phi_p` and
//!    `M += 1` at every point within the pixel's radius whose surface it
//!    reaches from the viewer's side (Mitsuba issue #145: photons on the far
//!    side shrank radii and added noise). No photon is stored: memory is the
//!    per-pixel state plus the pass's points and grid, whatever the photon
//!    total.
//! 4. **Update** of each pixel with `M > 0` (Hachisuka and Jensen 2009,
//!    eqs. 7-10 with the progressive radius reduction of Hachisuka et al.
//!    2008, eqs. 5-9):
//!    `N' = N + alpha M`, `R' = R sqrt(N' / (N + M))`,
//!    `tau' = (tau + Phi) R'^2 / R^2`;
//!    after `P` passes with `N_e` paths emitted in all, the pixel is
//!    `L = (camera terms summed) / P + tau / (pi R^2 N_e)`.
//!
//! With `alpha < 1` the radii go to zero while the photon count per disc
//! grows without bound, so bias and variance both vanish: the estimate is
//! consistent, unlike a photon map of fixed size (`photonmapper`), whose
//! error flattens at its bias.
//!
//! ## Determinism
//!
//! Photon `i` of pass `k` draws from the stream keyed by (seed of pass `k`,
//! `i`); the photons of a pass are cut into work units of `granularity`,
//! each unit lists its deposits (pixel, flux) in photon order, and the units
//! are summed into per-pixel f64 accumulators in unit order. The sums thus
//! run in one fixed order whatever the thread count (atomics would sum in
//! the order the threads arrive, and fixed-point integers would need a
//! scale fitting every flux); units are merged in groups of
//! [`UNITS_PER_GROUP`], so the memory held for deposits is bounded.
//!
//! ## Time and what is left out
//!
//! A time budget ends the render between passes; the pass running at the
//! deadline is dropped (its state is applied only when the pass ends), so
//! the image is that of the last complete pass; the first pass always
//! completes. Without emitters, without a non-specular surface, or with a
//! single convex shape (no indirect light) there is no photon pass: the
//! camera terms alone are then exact (the log and the report say so).

use std::sync::atomic::Ordering;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use glam::{DVec3, Vec3};
use rayon::prelude::*;
use serde_json::json;

use super::photonmapper::{plan_maps, MapPlan};
use super::{check_params, Context, Integrator, PassJob, PassOutput, Stats};
use crate::film::aov::AovSample;
use crate::film::{AovBuffers, Film};
use crate::geometry::Ray;
use crate::photon::trace::{trace_one, MapKind, PassOptions, PhotonSink, RawPhoton};
use crate::sampling::{mix64, Sampler};
use crate::scene::light::area_emission_at;
use crate::scene::shape::{surface_interaction, Interaction};
use crate::scene::{bsdf, Emitter, Properties};

/// Longest chain of delta bounces a camera path follows.
pub const CAMERA_CHAIN_CAP: u32 = 64;

/// Longest photon path where `max_depth` is unbounded (Russian roulette ends
/// paths long before, except in a closed lossless scene).
pub const PHOTON_DEPTH_CAP: u32 = 1024;

/// Work units merged per group (the deadline is polled between groups).
pub const UNITS_PER_GROUP: u64 = 32;

/// Stochastic progressive photon mapping.
pub struct Sppm {
    /// 0: the pixel count (set in `preprocess`).
    pub photon_count: u64,
    /// Photon paths per pass (`photon_count` resolved).
    per_pass: u64,
    /// 0: automatic.
    pub initial_radius: f32,
    /// `alpha`: the fraction of new photons kept per pass, `N' = N + alpha M` (Hachisuka et al.
    /// 2008).
    pub alpha: f32,
    /// Longest path in segments; `u32::MAX` for unbounded.
    pub max_depth: u32,
    /// `granularity`: photons per work unit.
    pub granularity: u64,
    seed: u64,
    radius0: f32,
    radius_rule: String,
    plan: Option<MapPlan>,
    record: Mutex<Record>,
}

/// What the last render did, for the report.
#[derive(Clone, Debug, Default)]
struct Record {
    passes: u32,
    emitted: u64,
    deposits: u64,
    guarded_photons: u64,
    visible_points: u64,
    grid_buckets: usize,
    bytes: usize,
    radius_min: f64,
    radius_mean: f64,
    radius_max: f64,
    camera_ms: f64,
    photon_ms: f64,
    dropped_pass: bool,
}

/// One pixel's progressive state (f64: these are long sums).
#[derive(Clone, Copy, Debug, Default)]
struct PixelState {
    /// Camera terms (emission, direct light) summed over passes.
    camera: DVec3,
    tau: DVec3,
    n: f64,
    r: f64,
}

/// A pass's visible point.
#[derive(Clone, Copy, Debug)]
struct VisiblePoint {
    it: Interaction,
    bsdf: usize,
    beta: Vec3,
    /// Camera-path segments to the point.
    depth: u32,
    /// Geometric normal on the viewer's side.
    n: Vec3,
}

/// What one camera path gives.
struct CameraSample {
    l: Vec3,
    vp: Option<VisiblePoint>,
    aov: AovSample,
}

impl Sppm {
    /// Build from the `<integrator type="sppm">` parameters (see the module's block).
    pub fn from_props(p: &Properties) -> Result<Sppm, String> {
        check_params(
            "sppm",
            p,
            &[
                "photon_count",
                "initial_radius",
                "alpha",
                "max_depth",
                "granularity",
            ],
        )?;
        let err = |m: String| format!("integrator 'sppm': {m}");
        let photon_count = p.integer("photon_count", -1)?;
        if photon_count != -1 && !(1..=1 << 30).contains(&photon_count) {
            return Err(err(format!(
                "photon_count must be -1 (the pixel count) or in 1..={}, got {photon_count}",
                1 << 30
            )));
        }
        let r = p.float("initial_radius", 0.0)?;
        if !(r >= 0.0 && r.is_finite()) {
            return Err(err(format!(
                "initial_radius must be 0 (automatic) or positive and finite, got {r}"
            )));
        }
        let alpha = p.float("alpha", 0.7)?;
        if !(alpha > 0.0 && alpha <= 1.0) {
            return Err(err(format!("alpha must be in (0, 1], got {alpha}")));
        }
        let md = p.integer("max_depth", -1)?;
        if md < -1 || md == 0 {
            return Err(err(format!(
                "max_depth must be -1 (unbounded) or at least 1, got {md}"
            )));
        }
        let g = p.integer("granularity", 500)?;
        if !(1..=1 << 24).contains(&g) {
            return Err(err(format!(
                "granularity must be in 1..={}, got {g}",
                1 << 24
            )));
        }
        Ok(Sppm {
            photon_count: photon_count.max(0) as u64,
            per_pass: photon_count.max(0) as u64,
            initial_radius: r as f32,
            alpha: alpha as f32,
            max_depth: if md < 0 {
                u32::MAX
            } else {
                md.min(u32::MAX as i64 - 1) as u32
            },
            granularity: g as u64,
            seed: 0,
            radius0: r as f32,
            radius_rule: String::new(),
            plan: None,
            record: Mutex::new(Record::default()),
        })
    }

    /// The camera path of one pixel sample: emission on the way, direct
    /// light at the visible point, and the point.
    fn camera_path(
        &self,
        ctx: &Context,
        mut ray: Ray,
        s: &mut Sampler,
        stats: &mut Stats,
        want_aov: bool,
    ) -> CameraSample {
        let scene = ctx.scene;
        let mut out = CameraSample {
            l: Vec3::ZERO,
            vp: None,
            aov: AovSample::default(),
        };
        let mut beta = Vec3::ONE;
        for depth in 1..=self.max_depth.min(CAMERA_CHAIN_CAP) {
            stats.rays += 1;
            let Some(hit) = ctx.accel.intersect(&ray) else {
                out.l += beta * ctx.lights.env_radiance(scene, ray.d.normalize());
                break;
            };
            let si = hit.geom_id as usize;
            let shape = &scene.shapes[si];
            let it = surface_interaction(shape, si, &ray, &hit);
            let b = &scene.bsdfs[shape.bsdf];
            if depth == 1 && want_aov {
                out.aov.albedo = bsdf::albedo(b, &it).as_dvec3();
                out.aov.normal = it.shading.n.as_dvec3();
                out.aov.depth = hit.t as f64;
            }
            if let Some(e) = shape.emitter {
                if let em @ Emitter::Area { .. } = &scene.emitters[e] {
                    out.l += beta * area_emission_at(em, &it);
                }
            }
            let smooth = bsdf::has_smooth(b);
            let delta = bsdf::has_delta(b);
            if smooth {
                // Mixed BSDFs: the point here or the delta lobe, 1/2 each.
                let here = !delta || s.next_1d() < 0.5;
                if delta {
                    beta *= 2.0;
                }
                if here {
                    if depth < self.max_depth {
                        out.l += beta * super::direct_light(ctx, &it, b, s, stats);
                    }
                    // A deposit needs two more segments at least.
                    if depth.saturating_add(2) <= self.max_depth {
                        let n = if it.wo.dot(it.point.n) >= 0.0 {
                            it.point.n
                        } else {
                            -it.point.n
                        };
                        out.vp = Some(VisiblePoint {
                            it,
                            bsdf: shape.bsdf,
                            beta,
                            depth,
                            n,
                        });
                    }
                    break;
                }
            }
            if !delta {
                break;
            }
            let Some(bs) = bsdf::sample(b, &it, s.next_1d(), s.next_2d()) else {
                break;
            };
            if !bs.delta {
                // The non-delta part is the other branch's.
                break;
            }
            beta *= bs.weight;
            if !(beta.max_element() > 0.0) {
                break;
            }
            ray = it.point.spawn_ray(bs.wi);
        }
        out
    }

    fn photon_depth(&self) -> u32 {
        if self.max_depth == u32::MAX {
            PHOTON_DEPTH_CAP
        } else {
            self.max_depth.saturating_sub(1).max(1)
        }
    }
}

/// Initial radius in pixel footprints (automatic `initial_radius`).
pub const FOOTPRINTS: f32 = 1.0;

/// The median width of a pixel's footprint at the first surface seen, over
/// a 16x16 grid of camera rays through pixel centres: the distance to the
/// hit times the angle between the ray and its neighbour one pixel to the
/// right. `None` if no ray hits.
fn median_footprint(ctx: &Context) -> Option<f32> {
    let (w, h) = (ctx.scene.film.width as f32, ctx.scene.film.height as f32);
    let cam = &ctx.scene.camera;
    let mut f: Vec<f32> = Vec::new();
    for j in 0..16 {
        for i in 0..16 {
            let u = ((i as f32 + 0.5) / 16.0 * w).floor() + 0.5;
            let v = ((j as f32 + 0.5) / 16.0 * h).floor() + 0.5;
            let a = cam.generate_ray(u / w, v / h);
            let b = cam.generate_ray((u + 1.0) / w, v / h);
            let Some(hit) = ctx.accel.intersect(&a) else {
                continue;
            };
            let (da, db) = (a.d.normalize_or_zero(), b.d.normalize_or_zero());
            let dist = hit.t * a.d.length();
            let x = dist * da.cross(db).length().atan2(da.dot(db));
            if x.is_finite() && x > 0.0 {
                f.push(x);
            }
        }
    }
    if f.is_empty() {
        return None;
    }
    f.sort_by(f32::total_cmp);
    Some(f[f.len() / 2])
}

/// The hash grid over a pass's visible points (pbrt-v4's SPPM grid, with
/// each point's buckets deduplicated so that no point is listed twice in a
/// bucket): compressed rows, built serially in pixel order.
struct Grid {
    min: Vec3,
    inv_cell: f32,
    res: [i64; 3],
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Grid {
    fn bucket(&self, c: [i64; 3]) -> usize {
        let h = (c[0].wrapping_mul(73_856_093)
            ^ c[1].wrapping_mul(19_349_663)
            ^ c[2].wrapping_mul(83_492_791)) as u64;
        (h % (self.start.len() as u64 - 1)) as usize
    }

    fn cell(&self, p: Vec3) -> Option<[i64; 3]> {
        let q = (p - self.min) * self.inv_cell;
        let c = [q.x.floor() as i64, q.y.floor() as i64, q.z.floor() as i64];
        (0..3).all(|a| c[a] >= 0 && c[a] < self.res[a]).then_some(c)
    }

    fn build(vps: &[Option<VisiblePoint>], state: &[PixelState]) -> Option<Grid> {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        let mut rmax = 0.0f32;
        let mut count = 0usize;
        for (vp, st) in vps.iter().zip(state) {
            if let Some(v) = vp {
                let r = st.r as f32;
                lo = lo.min(v.it.point.p - Vec3::splat(r));
                hi = hi.max(v.it.point.p + Vec3::splat(r));
                rmax = rmax.max(r);
                count += 1;
            }
        }
        if count == 0 || !(rmax > 0.0) || !lo.is_finite() || !hi.is_finite() {
            return None;
        }
        // Cells of the largest diameter (so a point's sphere touches at most
        // 2 cells per axis, 8 in all), at most 2^20 per axis.
        let ext = hi - lo;
        let cell = (2.0 * 1.001 * rmax).max(ext.max_element() / (1 << 20) as f32);
        let inv_cell = 1.0 / cell;
        let res = [
            ((ext.x * inv_cell).ceil() as i64).max(1),
            ((ext.y * inv_cell).ceil() as i64).max(1),
            ((ext.z * inv_cell).ceil() as i64).max(1),
        ];
        let mut g = Grid {
            min: lo,
            inv_cell,
            res,
            start: vec![0; count + 1],
            items: Vec::new(),
        };
        // Each point's buckets (at most 8 cells: diameter <= cell).
        let mut lists: Vec<(u32, [u32; 8], u8)> = Vec::with_capacity(count);
        for (i, (vp, st)) in vps.iter().zip(state).enumerate() {
            let Some(v) = vp else { continue };
            let r = Vec3::splat(st.r as f32);
            let clamp = |c: [i64; 3]| -> [i64; 3] {
                [
                    c[0].clamp(0, res[0] - 1),
                    c[1].clamp(0, res[1] - 1),
                    c[2].clamp(0, res[2] - 1),
                ]
            };
            let q0 = ((v.it.point.p - r - lo) * inv_cell).floor();
            let q1 = ((v.it.point.p + r - lo) * inv_cell).floor();
            let c0 = clamp([q0.x as i64, q0.y as i64, q0.z as i64]);
            let c1 = clamp([q1.x as i64, q1.y as i64, q1.z as i64]);
            let mut b = [0u32; 8];
            let mut nb = 0usize;
            for z in c0[2]..=c1[2] {
                for y in c0[1]..=c1[1] {
                    for x in c0[0]..=c1[0] {
                        let k = g.bucket([x, y, z]) as u32;
                        // nb < 8 always holds (the margin of 1.001
                        // absorbs rounding); the test keeps indexing safe.
                        if nb < 8 && !b[..nb].contains(&k) {
                            b[nb] = k;
                            nb += 1;
                        }
                    }
                }
            }
            lists.push((i as u32, b, nb as u8));
        }
        for (_, b, nb) in &lists {
            for &k in &b[..*nb as usize] {
                g.start[k as usize + 1] += 1;
            }
        }
        for k in 1..g.start.len() {
            g.start[k] += g.start[k - 1];
        }
        let mut fill = g.start.clone();
        g.items = vec![0; *g.start.last().unwrap_or(&0) as usize];
        for (i, b, nb) in &lists {
            for &k in &b[..*nb as usize] {
                g.items[fill[k as usize] as usize] = *i;
                fill[k as usize] += 1;
            }
        }
        Some(g)
    }

    fn bytes(&self) -> usize {
        (self.start.len() + self.items.len()) * 4
    }
}

/// What a work unit returns: its deposits, photons dropped at emission,
/// deposits dropped as not finite, and photon rays traced (to each photon's
/// last non-specular vertex, at least one per photon: a lower bound, as
/// the rays after that vertex and through mirrors and glass beyond it are
/// not seen by the sink).
type UnitOut = (Vec<(u32, Vec3)>, u64, u64, u64);

/// A work unit's deposits: (pixel, flux already times the point's `beta`).
struct Deposits<'a> {
    ctx: &'a Context<'a>,
    grid: &'a Grid,
    vps: &'a [Option<VisiblePoint>],
    state: &'a [PixelState],
    max_depth: u32,
    out: Vec<(u32, Vec3)>,
    nonfinite: u64,
    /// The deepest bounce handed over for the photon being traced: the rays
    /// it traced up to its last non-specular vertex.
    deepest: u32,
}

impl PhotonSink for Deposits<'_> {
    fn push(&mut self, p: RawPhoton) {
        self.deepest = self.deepest.max(p.bounce);
        // First hits are direct light, which NEE counts.
        if p.bounce < 2 {
            return;
        }
        let Some(c) = self.grid.cell(p.position) else {
            return;
        };
        let k = self.grid.bucket(c);
        let (a, b) = (self.grid.start[k] as usize, self.grid.start[k + 1] as usize);
        for &i in &self.grid.items[a..b] {
            let Some(v) = &self.vps[i as usize] else {
                continue;
            };
            if v.depth.saturating_add(p.bounce) > self.max_depth {
                continue;
            }
            let r = self.state[i as usize].r as f32;
            if (v.it.point.p - p.position).length_squared() > r * r {
                continue;
            }
            // From the viewer's side only.
            if !(p.direction.dot(v.n) < 0.0) {
                continue;
            }
            let wi = -p.direction;
            let cos = v.it.shading.n.dot(wi).abs();
            let phi = if cos > 1e-6 {
                // f cos(theta_i) over cos: f, with the photon passes'
                // geometric test (`bsdf::eval_geometric`).
                let b = &self.ctx.scene.bsdfs[v.bsdf];
                v.beta * bsdf::eval_geometric(b, &v.it, wi) / cos * p.power
            } else {
                Vec3::ZERO
            };
            if !phi.is_finite() {
                self.nonfinite += 1;
                continue;
            }
            self.out.push((i, phi));
        }
    }
}

impl Integrator for Sppm {
    fn name(&self) -> &'static str {
        "sppm"
    }

    /// The camera term of one sample (emission and direct light at the
    /// visible point), without the photons: the photon term exists only for
    /// whole passes ([`Integrator::render_passes`]), which the render driver
    /// always uses for this integrator.
    fn li(&self, ctx: &Context, ray: &Ray, sampler: &mut Sampler, stats: &mut Stats) -> Vec3 {
        self.camera_path(ctx, *ray, sampler, stats, false).l
    }

    fn preprocess(
        &mut self,
        ctx: &Context,
        seed: u64,
        log: &mut Vec<String>,
    ) -> Result<(), String> {
        self.seed = seed;
        let b = ctx.scene.bounds();
        let r_scene = if b.is_empty() {
            1.0
        } else {
            (b.extent().length() * 0.5).max(f32::MIN_POSITIVE)
        };
        let (w, h) = (ctx.scene.film.width, ctx.scene.film.height);
        if self.initial_radius > 0.0 {
            self.radius0 = self.initial_radius;
            self.radius_rule = "initial_radius as given".into();
        } else if let Some(f) = median_footprint(ctx) {
            self.radius0 = FOOTPRINTS * f;
            self.radius_rule = format!(
                "automatic: {FOOTPRINTS} x the median pixel footprint {f:.5} at the surfaces a 16x16 grid of camera rays sees"
            );
        } else {
            self.radius0 = 5.0 * r_scene / w.max(h).max(1) as f32;
            self.radius_rule = format!(
                "automatic: no camera ray hits a surface; 5 x scene bounding-sphere radius {r_scene:.4} / {} pixels (Mitsuba 0.6's rule)",
                w.max(h)
            );
        }
        let photon_rule = if self.photon_count == 0 {
            self.per_pass = (w as u64 * h as u64).clamp(1, 1 << 30);
            " (the pixel count)"
        } else {
            self.per_pass = self.photon_count;
            ""
        };
        let (plan, _) = plan_maps(ctx.scene, 1, 0);
        log.push(format!(
            "sppm: {} photon paths per pass{photon_rule}, initial radius {:.5} ({}), alpha {}, max_depth {}, granularity {}; direct light by next-event estimation at the visible points, photons deposit from their second hit on",
            self.per_pass,
            self.radius0,
            self.radius_rule,
            self.alpha,
            if self.max_depth == u32::MAX {
                "unbounded".to_string()
            } else {
                self.max_depth.to_string()
            },
            self.granularity
        ));
        log.push(if plan.build {
            format!("sppm: photon passes: {}", plan.reason)
        } else {
            format!(
                "sppm: no photon pass: {}; the camera terms (emission, direct light) are the whole image",
                plan.reason
            )
        });
        self.plan = Some(plan);
        Ok(())
    }

    fn report(&self) -> serde_json::Value {
        let r = self.record.lock().map(|r| r.clone()).unwrap_or_default();
        let plan = self.plan.clone().unwrap_or(MapPlan {
            build: false,
            reason: "preprocess not run".into(),
        });
        json!({
            "integrator": "sppm",
            "photon_count": self.per_pass,
            "initial_radius": self.radius0,
            "initial_radius_rule": self.radius_rule,
            "alpha": self.alpha,
            "max_depth": if self.max_depth == u32::MAX { -1 } else { self.max_depth as i64 },
            "granularity": self.granularity,
            "direct_light": "next-event estimation at the visible points; photons deposit from bounce 2",
            "photon_pass": { "built": plan.build, "reason": plan.reason },
            "passes": r.passes,
            "photons_emitted": r.emitted,
            "photons_guarded": r.guarded_photons,
            "deposits": r.deposits,
            "visible_points_last_pass": r.visible_points,
            "grid_buckets": r.grid_buckets,
            "bytes": r.bytes,
            "radius": { "min": r.radius_min, "mean": r.radius_mean, "max": r.radius_max },
            "camera_ms": r.camera_ms,
            "photon_ms": r.photon_ms,
            "dropped_pass_at_deadline": r.dropped_pass,
        })
    }

    fn render_passes(&self, ctx: &Context, job: &PassJob) -> Option<PassOutput> {
        Some(self.run(ctx, job))
    }
}

impl Sppm {
    fn run(&self, ctx: &Context, job: &PassJob) -> PassOutput {
        let start = Instant::now();
        let (w, h) = (ctx.scene.film.width, ctx.scene.film.height);
        let npix = w as usize * h as usize;
        let photons_on = self.plan.as_ref().is_some_and(|p| p.build);
        let mut state = vec![
            PixelState {
                r: self.radius0 as f64,
                ..Default::default()
            };
            npix
        ];
        let mut aovs = job.hit_aovs.then(|| AovBuffers::new(w, h));
        let mut stats = Stats::default();
        let mut rec = Record::default();
        let mut passes = 0u32;
        let mut elapsed_completed = Duration::ZERO;
        let (mut cancelled, mut timed_out) = (false, false);
        let stop = |k: u32| -> Option<bool> {
            if k == 0 {
                return None;
            }
            if job.cancel.load(Ordering::Relaxed) {
                return Some(true);
            }
            job.deadline
                .is_some_and(|d| Instant::now() >= d)
                .then_some(false)
        };
        let camera = &ctx.scene.camera;
        let mut emitted = 0u64;
        for k in 0..job.max_passes {
            if let Some(c) = stop(k) {
                (cancelled, timed_out) = (c, !c);
                break;
            }
            // 1-2. Visible points and camera terms, rows in parallel.
            let t = Instant::now();
            let rows: Vec<(Vec<CameraSample>, Stats)> = (0..h)
                .into_par_iter()
                .map(|y| {
                    let mut st = Stats::default();
                    let row = (0..w)
                        .map(|x| {
                            let pixel = y as u64 * w as u64 + x as u64;
                            let mut s = job.sampler.sampler(pixel, k as u64);
                            let j = s.next_2d();
                            let ray = camera.generate_ray(
                                (x as f32 + j.x) / w as f32,
                                (y as f32 + j.y) / h as f32,
                            );
                            let mut c = self.camera_path(ctx, ray, &mut s, &mut st, job.hit_aovs);
                            if !c.l.is_finite() {
                                st.nonfinite += 1;
                                c.l = Vec3::ZERO;
                            }
                            c
                        })
                        .collect();
                    (row, st)
                })
                .collect();
            let mut pass_stats = Stats::default();
            let mut cam: Vec<Vec3> = Vec::with_capacity(npix);
            let mut vps: Vec<Option<VisiblePoint>> = Vec::with_capacity(npix);
            let mut pass_aov: Vec<AovSample> = Vec::new();
            for (row, st) in rows {
                pass_stats.merge(&st);
                for c in row {
                    cam.push(c.l);
                    vps.push(c.vp);
                    if job.hit_aovs {
                        pass_aov.push(c.aov);
                    }
                }
            }
            rec.camera_ms += t.elapsed().as_secs_f64() * 1e3;
            // 3. Photons into the grid.
            let t = Instant::now();
            let mut phi = vec![DVec3::ZERO; npix];
            let mut m = vec![0u64; npix];
            let mut deposits = 0u64;
            let mut guarded = 0u64;
            let mut dropped = false;
            let grid = if photons_on {
                Grid::build(&vps, &state)
            } else {
                None
            };
            if let Some(grid) = &grid {
                let opts = PassOptions {
                    kind: MapKind::Global,
                    target: 0,
                    seed: mix64(self.seed ^ mix64(0x5999_0000_0000 + k as u64)),
                    targeting: false,
                    max_depth: self.photon_depth(),
                };
                let units = self.per_pass.div_ceil(self.granularity);
                let mut u0 = 0u64;
                while u0 < units {
                    if stop(k).is_some() {
                        dropped = true;
                        break;
                    }
                    let u1 = (u0 + UNITS_PER_GROUP).min(units);
                    let outs: Vec<UnitOut> = (u0..u1)
                        .into_par_iter()
                        .map(|u| {
                            let mut sink = Deposits {
                                ctx,
                                grid,
                                vps: &vps,
                                state: &state,
                                max_depth: self.max_depth,
                                out: Vec::new(),
                                nonfinite: 0,
                                deepest: 0,
                            };
                            let i0 = u * self.granularity;
                            let i1 = (i0 + self.granularity).min(self.per_pass);
                            let (mut dead, mut rays) = (0, 0u64);
                            for i in i0..i1 {
                                sink.deepest = 0;
                                if !trace_one(ctx, &opts, &[], i, &mut sink) {
                                    dead += 1;
                                } else {
                                    rays += sink.deepest.max(1) as u64;
                                }
                            }
                            (sink.out, dead, sink.nonfinite, rays)
                        })
                        .collect();
                    for (out, dead, nonfinite, rays) in outs {
                        guarded += dead;
                        pass_stats.rays += rays;
                        pass_stats.nonfinite += nonfinite;
                        deposits += out.len() as u64;
                        for (i, f) in out {
                            phi[i as usize] += f.as_dvec3();
                            m[i as usize] += 1;
                        }
                    }
                    u0 = u1;
                }
            }
            rec.photon_ms += t.elapsed().as_secs_f64() * 1e3;
            if dropped {
                rec.dropped_pass = true;
                (cancelled, timed_out) = match stop(k) {
                    Some(true) => (true, false),
                    _ => (false, true),
                };
                break;
            }
            // 4. The update (applied only for a complete pass).
            let alpha = self.alpha as f64;
            for (p, st) in state.iter_mut().enumerate() {
                st.camera += cam[p].as_dvec3();
                if m[p] > 0 {
                    let mm = m[p] as f64;
                    let n_new = st.n + alpha * mm;
                    let ratio = n_new / (st.n + mm);
                    st.r *= ratio.sqrt();
                    st.tau = (st.tau + phi[p]) * ratio;
                    st.n = n_new;
                }
            }
            if let Some(b) = aovs.as_mut() {
                for (p, a) in pass_aov.iter().enumerate() {
                    b.add(p, a);
                }
            }
            if grid.is_some() {
                emitted += self.per_pass;
            }
            stats.merge(&pass_stats);
            rec.deposits += deposits;
            rec.guarded_photons += guarded;
            rec.visible_points = vps.iter().filter(|v| v.is_some()).count() as u64;
            rec.grid_buckets = grid.as_ref().map_or(0, |g| g.start.len() - 1);
            rec.bytes = npix
                * (std::mem::size_of::<PixelState>()
                    + std::mem::size_of::<Option<VisiblePoint>>()
                    + std::mem::size_of::<DVec3>()
                    + 8
                    + std::mem::size_of::<Vec3>())
                + grid.as_ref().map_or(0, |g| g.bytes());
            passes = k + 1;
            elapsed_completed = start.elapsed();
        }
        stats.guarded += rec.guarded_photons;
        // The image: L = camera / P + tau / (pi R^2 N_e).
        let mut film = Film::new(w, h);
        let np = passes.max(1) as f64;
        let (mut rmin, mut rsum, mut rmax) = (f64::INFINITY, 0.0, 0.0f64);
        for (p, st) in state.iter().enumerate() {
            let mut l = st.camera / np;
            if emitted > 0 && st.r > 0.0 {
                l += st.tau / (std::f64::consts::PI * st.r * st.r * emitted as f64);
            }
            if passes > 0 {
                film.add(p, l * np, passes);
            }
            rmin = rmin.min(st.r);
            rmax = rmax.max(st.r);
            rsum += st.r;
        }
        rec.passes = passes;
        rec.emitted = emitted;
        rec.radius_min = if npix > 0 { rmin } else { 0.0 };
        rec.radius_mean = rsum / npix.max(1) as f64;
        rec.radius_max = rmax;
        if let Ok(mut r) = self.record.lock() {
            *r = rec;
        }
        PassOutput {
            film,
            aovs,
            stats,
            passes,
            elapsed_completed,
            cancelled,
            timed_out,
        }
    }
}
