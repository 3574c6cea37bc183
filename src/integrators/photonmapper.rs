//! `photonmapper`: Jensen's two-pass photon mapping (the seed, slides
//! 49-111; Jensen 1996).
//!
//! Pass 1 traces photons into a global map and a caustic map
//! ([`crate::photon::trace`]). Pass 2 splits the rendering equation as on
//! slide 101: at the first non-specular surface seen from the camera
//! (through any chain of mirrors and glass),
//! - **direct** light by next-event estimation,
//! - **specular and glossy** reflection by ray tracing (delta lobes are
//!   followed; the smooth part of a mixed BSDF is covered by the terms below),
//! - **caustics** from the caustic map's radiance estimate,
//! - **indirect diffuse** light by **final gathering**: `gather_rays` BSDF
//!   samples whose hits read the global map (their own direct light and
//!   caustics are in it; emission they see is direct light at the gather
//!   point, already counted, and is skipped).
//!
//! With `fast_estimate` the global map is read directly at the first
//! non-specular hit instead (slide 71): fast and blotchy.
//!
//! Parameters (defaults derived from the scene when absent; the render log
//! prints the values used):
//! - `global_photons` (integer, default 200000), `caustic_photons` (default
//!   50000): photons *stored* in each map;
//! - `global_lookup` (default 50), `caustic_lookup` (default 50): k of the
//!   radiance estimates;
//! - `max_radius` (float, default 1/20 of the scene's bounding diagonal for
//!   the global map; the caustic map uses half of it);
//! - `gather_rays` (default 64);
//! - `filter`: `none` (default), `cone` or `gaussian`;
//! - `fast_estimate` (boolean, default false);
//! - `max_depth` (default 16): the longest specular chain from the camera;
//! - `targeting` (boolean, default true): aim caustic photons at specular
//!   objects;
//! - `component` (string, default `all`): render one term of the split
//!   alone, as on the seed's slides 97-100 — `direct`, `specular`
//!   (everything seen through mirrors and glass), `caustics`, `indirect` —
//!   or `photons` (white where a stored photon lies within 1/50 of the
//!   search radius of the first non-specular hit: the photons themselves,
//!   slide 53). The four terms add up to `all` exactly, sample for sample.
//!
//! **What the scene does not need is left out** ([`plan_maps`]): no caustic
//! map without a purely specular surface (mirror, glass; a glossy one
//! receives caustics but does not make them), no global map where no
//! non-specular surface can receive indirect light, no photon pass without
//! emitters; the log and the report say which and why.

use std::time::Instant;

use glam::Vec3;
use serde_json::json;

use super::{check_params, Context, Integrator, Stats};
use crate::geometry::Ray;
use crate::photon::estimate::{radiance_estimate, EstimateParams, Filter};
use crate::photon::kdtree::{Nearest, PhotonMap};
use crate::photon::photon::Photon;
use crate::photon::trace::{specular_shapes, trace_photons, MapKind, PassOptions, PhotonPass};
use crate::sampling::Sampler;
use crate::scene::light::area_emission;
use crate::scene::shape::{surface_interaction, Interaction};
use crate::scene::{bsdf, Emitter, Geometry, Properties, Scene};

/// Whether a map is built, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct MapPlan {
    pub build: bool,
    pub reason: String,
}

/// Decide which maps the scene needs (the users' "leave out what a scene
/// does not need").
pub fn plan_maps(scene: &Scene, global: usize, caustic: usize) -> (MapPlan, MapPlan) {
    let no = |r: &str| MapPlan {
        build: false,
        reason: r.to_string(),
    };
    if scene.emitters.is_empty() {
        let r = "the scene has no emitters: no photon pass";
        return (no(r), no(r));
    }
    let smooth: Vec<usize> = (0..scene.shapes.len())
        .filter(|&i| bsdf::has_smooth(&scene.bsdfs[scene.shapes[i].bsdf]))
        .collect();
    let specular = specular_shapes(scene);
    let caustic_plan = if caustic == 0 {
        no("caustic_photons = 0")
    } else if specular.is_empty() {
        no("no shape has a purely specular BSDF (mirror or glass), so no caustic paths (L S+ D) exist")
    } else if smooth.is_empty() {
        no("no shape has a non-specular BSDF to receive caustics")
    } else {
        MapPlan {
            build: true,
            reason: format!("{} specular shape(s) can focus light", specular.len()),
        }
    };
    // Indirect light needs light to leave one surface and reach another
    // non-specular one (or a concave one to reach itself).
    let single_convex = scene.shapes.len() == 1
        && match &scene.shapes[0].geometry {
            Geometry::Sphere { .. } => !scene.shapes[0].flip_normals,
            Geometry::Mesh(m) => is_planar(m),
        };
    let global_plan = if global == 0 {
        no("global_photons = 0")
    } else if smooth.is_empty() {
        no("no shape has a non-specular BSDF: nothing stores photons")
    } else if single_convex {
        no("the only shape is convex (a plane or a sphere seen from outside): it receives no indirect light")
    } else {
        MapPlan {
            build: true,
            reason: format!(
                "{} non-specular shape(s) receive indirect light",
                smooth.len()
            ),
        }
    };
    (global_plan, caustic_plan)
}

fn is_planar(m: &crate::scene::TriangleMesh) -> bool {
    let mut n0: Option<Vec3> = None;
    for i in 0..m.indices.len() {
        let [a, b, c] = crate::scene::shape::triangle(m, i);
        let n = (b - a).cross(c - a).normalize_or_zero();
        match n0 {
            None => n0 = Some(n),
            Some(m0) if (m0 - n).length() > 1e-4 || (a - m.positions[0]).dot(m0).abs() > 1e-4 => {
                return false
            }
            _ => {}
        }
    }
    true
}

/// Which term of the rendering-equation split to render.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Component {
    All,
    Direct,
    Specular,
    Caustics,
    Indirect,
    Photons,
}

impl Component {
    pub fn parse(s: &str) -> Result<Component, String> {
        Ok(match s {
            "all" => Component::All,
            "direct" => Component::Direct,
            "specular" => Component::Specular,
            "caustics" => Component::Caustics,
            "indirect" => Component::Indirect,
            "photons" => Component::Photons,
            _ => {
                return Err(format!(
                    "integrator 'photonmapper': unknown component '{s}'; expected all, direct, specular, caustics, indirect or photons"
                ))
            }
        })
    }
}

thread_local! {
    /// Per-thread query buffer, so no camera ray allocates.
    static NEAREST: std::cell::RefCell<Option<Nearest>> = const { std::cell::RefCell::new(None) };
}

/// A built map and how it came to be.
#[derive(Default)]
struct BuiltMap {
    map: Option<PhotonMap>,
    emitted: u64,
    capped: bool,
    millis: f64,
}

/// Two-pass photon mapping.
pub struct PhotonMapper {
    pub global_photons: usize,
    pub caustic_photons: usize,
    pub global_lookup: usize,
    pub caustic_lookup: usize,
    /// `None`: derived from the scene in `preprocess`.
    pub max_radius: Option<f32>,
    pub gather_rays: u32,
    pub filter: Filter,
    pub fast_estimate: bool,
    pub max_depth: u32,
    pub targeting: bool,
    pub component: Component,
    global: BuiltMap,
    caustic: BuiltMap,
    plans: Option<(MapPlan, MapPlan)>,
    radius: f32,
}

impl PhotonMapper {
    pub fn from_props(p: &Properties) -> Result<PhotonMapper, String> {
        check_params(
            "photonmapper",
            p,
            &[
                "global_photons",
                "caustic_photons",
                "global_lookup",
                "caustic_lookup",
                "max_radius",
                "gather_rays",
                "filter",
                "fast_estimate",
                "max_depth",
                "targeting",
                "component",
            ],
        )?;
        let count = |name: &str, d: i64, lo: i64, hi: i64| -> Result<i64, String> {
            let v = p.integer(name, d)?;
            if !(lo..=hi).contains(&v) {
                return Err(format!(
                    "integrator 'photonmapper': {name} must be in {lo}..={hi}, got {v}"
                ));
            }
            Ok(v)
        };
        let max_radius = match p.get("max_radius") {
            None => None,
            Some(_) => {
                let r = p.float("max_radius", 0.0)? as f32;
                if !(r > 0.0 && r.is_finite()) {
                    return Err(format!(
                        "integrator 'photonmapper': max_radius must be positive and finite, got {r}"
                    ));
                }
                Some(r)
            }
        };
        let filter = match p.get("filter") {
            None => Filter::Box,
            Some(crate::scene::Value::String(s)) => Filter::parse(s)?,
            Some(v) => {
                return Err(format!(
                    "parameter 'filter' should be a string, found {v:?}"
                ))
            }
        };
        Ok(PhotonMapper {
            global_photons: count("global_photons", 200_000, 0, 1 << 28)? as usize,
            caustic_photons: count("caustic_photons", 50_000, 0, 1 << 28)? as usize,
            global_lookup: count("global_lookup", 50, 1, 100_000)? as usize,
            caustic_lookup: count("caustic_lookup", 50, 1, 100_000)? as usize,
            max_radius,
            gather_rays: count("gather_rays", 64, 1, 1 << 16)? as u32,
            filter,
            fast_estimate: p.boolean("fast_estimate", false)?,
            max_depth: count("max_depth", 16, 1, 1 << 16)? as u32,
            targeting: p.boolean("targeting", true)?,
            component: match p.get("component") {
                None => Component::All,
                Some(crate::scene::Value::String(s)) => Component::parse(s)?,
                Some(v) => {
                    return Err(format!(
                        "parameter 'component' should be a string, found {v:?}"
                    ))
                }
            },
            global: BuiltMap::default(),
            caustic: BuiltMap::default(),
            plans: None,
            radius: 0.0,
        })
    }

    fn build_map(ctx: &Context, opts: &PassOptions) -> BuiltMap {
        let t = Instant::now();
        let pass: PhotonPass = trace_photons(ctx, opts);
        if crate::cancel::cancelled() {
            return BuiltMap::default(); // preprocess returns the cancel error
        }
        let photons: Vec<Photon> = pass
            .photons
            .iter()
            .map(|p| Photon::new(p.position, p.power, p.direction))
            .collect();
        let map = PhotonMap::build(photons);
        BuiltMap {
            map: Some(map),
            emitted: pass.emitted,
            capped: pass.capped,
            millis: t.elapsed().as_secs_f64() * 1e3,
        }
    }

    fn params(&self, caustic: bool) -> EstimateParams {
        let r = if caustic {
            self.radius * 0.5
        } else {
            self.radius
        };
        EstimateParams {
            k: if caustic {
                self.caustic_lookup
            } else {
                self.global_lookup
            },
            max_dist2: r * r,
            filter: self.filter,
            disc: 0.1,
        }
    }

    /// Direct light at `it` by one light sample (no MIS: the BSDF-sampled
    /// side of this integrator is the gather, which skips emission).
    fn direct(
        &self,
        ctx: &Context,
        it: &Interaction,
        b: &crate::scene::Bsdf,
        s: &mut Sampler,
        stats: &mut Stats,
    ) -> Vec3 {
        super::direct_light(ctx, it, b, s, stats)
    }

    /// Radiance from the global map seen along a gather ray: follows delta
    /// lobes (up to 4) to the first non-specular surface and reads the map
    /// there; emission and the environment are skipped (direct light and
    /// caustics at the gather origin come from the other terms).
    fn gather_lookup(
        &self,
        ctx: &Context,
        ray: Ray,
        s: &mut Sampler,
        stats: &mut Stats,
        buf: &mut Nearest,
    ) -> Vec3 {
        self.gather_radiance(ctx, ray, s, stats, buf).0
    }

    /// [`Self::gather_lookup`] with the distance to the ray's first hit
    /// (infinite on a miss), for the irradiance cache's records.
    pub(crate) fn gather_radiance(
        &self,
        ctx: &Context,
        mut ray: Ray,
        s: &mut Sampler,
        stats: &mut Stats,
        buf: &mut Nearest,
    ) -> (Vec3, f32) {
        let mut first_t = f32::INFINITY;
        let Some(map) = &self.global.map else {
            return (Vec3::ZERO, first_t);
        };
        let mut beta = Vec3::ONE;
        for bounce in 0..4 {
            stats.rays += 1;
            let Some(hit) = ctx.accel.intersect(&ray) else {
                return (Vec3::ZERO, first_t);
            };
            if bounce == 0 {
                first_t = hit.t * ray.d.length();
            }
            let si = hit.geom_id as usize;
            let sh = &ctx.scene.shapes[si];
            let it = surface_interaction(sh, si, &ray, &hit);
            let b = &ctx.scene.bsdfs[sh.bsdf];
            if bsdf::has_smooth(b) {
                let l = beta * radiance_estimate(map, &it, b, &self.params(false), buf);
                return (l, first_t);
            }
            let Some(bs) = bsdf::sample(b, &it, s.next_1d(), s.next_2d()) else {
                return (Vec3::ZERO, first_t);
            };
            beta *= bs.weight;
            ray = it.point.spawn_ray(bs.wi);
        }
        (Vec3::ZERO, first_t)
    }

    /// The caustic-map radiance estimate at `it` (zero without a caustic
    /// map).
    pub(crate) fn caustic_radiance(
        &self,
        it: &Interaction,
        b: &crate::scene::Bsdf,
        buf: &mut Nearest,
    ) -> Vec3 {
        match &self.caustic.map {
            Some(c) => radiance_estimate(c, it, b, &self.params(true), buf),
            None => Vec3::ZERO,
        }
    }

    /// Whether pass 1 built a global map.
    pub(crate) fn has_global_map(&self) -> bool {
        self.global.map.is_some()
    }

    /// Run `f` with this thread's photon query buffer.
    pub(crate) fn with_nearest<R>(&self, f: impl FnOnce(&mut Nearest) -> R) -> R {
        let k = self.global_lookup.max(self.caustic_lookup);
        NEAREST.with(|cell| {
            let mut slot = cell.borrow_mut();
            if slot.is_none() {
                *slot = Some(Nearest::new(k));
            }
            f(slot.as_mut().expect("set above"))
        })
    }
}

impl Integrator for PhotonMapper {
    fn name(&self) -> &'static str {
        "photonmapper"
    }

    fn preprocess(
        &mut self,
        ctx: &Context,
        seed: u64,
        log: &mut Vec<String>,
    ) -> Result<(), String> {
        let diag = ctx.scene.bounds().extent().length();
        self.radius = self
            .max_radius
            .unwrap_or(if diag > 0.0 { diag / 20.0 } else { 1.0 });
        let (gp, cp) = plan_maps(ctx.scene, self.global_photons, self.caustic_photons);
        // Per photon: the traced list (grown by doubling) and the kd-tree.
        let per = 2 * std::mem::size_of::<crate::photon::trace::RawPhoton>() as u64 + 28;
        let count = |build: bool, n: usize| if build { n as u64 } else { 0 };
        crate::memory::Need::new()
            .add("global", count(gp.build, self.global_photons), per)
            .add("caustic", count(cp.build, self.caustic_photons), per)
            .check(
                "the photon maps",
                "lower global_photons or caustic_photons (-P global_photons=...)",
            )?;
        let needs_global = gp.build;
        if needs_global {
            self.global = Self::build_map(
                ctx,
                &PassOptions {
                    kind: MapKind::Global,
                    target: self.global_photons,
                    seed,
                    targeting: false,
                    max_depth: 64,
                },
            );
            crate::cancel::check()?;
        }
        if cp.build {
            self.caustic = Self::build_map(
                ctx,
                &PassOptions {
                    kind: MapKind::Caustic,
                    target: self.caustic_photons,
                    seed,
                    targeting: self.targeting,
                    max_depth: 64,
                },
            );
            crate::cancel::check()?;
        }
        for (name, plan, m) in [
            ("global", &gp, &self.global),
            ("caustic", &cp, &self.caustic),
        ] {
            match &m.map {
                Some(map) => log.push(format!(
                    "{name} photon map: {} photons from {} emitted, {:.1} MiB, {:.0} ms{} ({})",
                    map.len(),
                    m.emitted,
                    map.bytes() as f64 / (1 << 20) as f64,
                    m.millis,
                    if m.capped {
                        "; stopped at the emission cap"
                    } else {
                        ""
                    },
                    plan.reason
                )),
                None => log.push(format!("{name} photon map: not built: {}", plan.reason)),
            }
        }
        log.push(format!(
            "photonmapper: global k={} r<={:.4}, caustic k={} r<={:.4}, {} gather rays, filter {:?}{}",
            self.global_lookup,
            self.radius,
            self.caustic_lookup,
            self.radius * 0.5,
            self.gather_rays,
            self.filter,
            if self.fast_estimate { ", fast estimate" } else { "" }
        ));
        self.plans = Some((gp, cp));
        Ok(())
    }

    fn report(&self) -> serde_json::Value {
        let (gp, cp) = self.plans.clone().unwrap_or((
            MapPlan {
                build: false,
                reason: "preprocess not run".into(),
            },
            MapPlan {
                build: false,
                reason: "preprocess not run".into(),
            },
        ));
        let one = |plan: &MapPlan, m: &BuiltMap| {
            json!({
                "built": m.map.is_some(),
                "photons": m.map.as_ref().map_or(0, |m| m.len()),
                "bytes": m.map.as_ref().map_or(0, |m| m.bytes()),
                "emitted": m.emitted,
                "capped": m.capped,
                "millis": m.millis,
                "reason": plan.reason,
            })
        };
        json!({
            "integrator": "photonmapper",
            "maps": { "global": one(&gp, &self.global), "caustic": one(&cp, &self.caustic) },
            "max_radius": self.radius,
            "global_lookup": self.global_lookup,
            "caustic_lookup": self.caustic_lookup,
            "gather_rays": self.gather_rays,
            "fast_estimate": self.fast_estimate,
        })
    }

    fn li(&self, ctx: &Context, ray: &Ray, sampler: &mut Sampler, stats: &mut Stats) -> Vec3 {
        self.with_nearest(|buf| self.li_with(ctx, ray, sampler, stats, buf))
    }
}

impl PhotonMapper {
    fn li_with(
        &self,
        ctx: &Context,
        ray: &Ray,
        sampler: &mut Sampler,
        stats: &mut Stats,
        buf: &mut Nearest,
    ) -> Vec3 {
        let scene = ctx.scene;
        let mut l = Vec3::ZERO;
        let mut beta = Vec3::ONE;
        let mut ray = *ray;
        // Seen through at least one delta bounce: the "specular" term.
        let mut via_specular = false;
        let want = |c: Component, via: bool| {
            let class = if via { Component::Specular } else { c };
            self.component == Component::All || self.component == class
        };
        for _depth in 0..self.max_depth {
            stats.rays += 1;
            let Some(hit) = ctx.accel.intersect(&ray) else {
                // Reached through delta lobes only (or directly): emission
                // that no other term accounts for.
                if want(Component::Direct, via_specular) {
                    l += beta * ctx.lights.env_radiance(scene, ray.d.normalize());
                }
                break;
            };
            let si = hit.geom_id as usize;
            let shape = &scene.shapes[si];
            let it = surface_interaction(shape, si, &ray, &hit);
            if let Some(e) = shape.emitter {
                if let Emitter::Area { radiance, .. } = &scene.emitters[e] {
                    if want(Component::Direct, via_specular) {
                        l += beta * area_emission(*radiance, &it.point, it.wo);
                    }
                }
            }
            let b = &scene.bsdfs[shape.bsdf];
            if bsdf::has_smooth(b) {
                if self.component == Component::Photons {
                    return self.photon_dot(&it, buf);
                }
                if self.fast_estimate {
                    if let Some(g) = &self.global.map {
                        let e = radiance_estimate(g, &it, b, &self.params(false), buf);
                        if want(Component::Indirect, via_specular) {
                            l += beta * e;
                        }
                    } else {
                        let d = self.direct(ctx, &it, b, sampler, stats);
                        if want(Component::Direct, via_specular) {
                            l += beta * d;
                        }
                    }
                } else {
                    // Every term is computed whatever the component, so the
                    // sample streams and the terms' sum match `all` exactly.
                    let d = self.direct(ctx, &it, b, sampler, stats);
                    if want(Component::Direct, via_specular) {
                        l += beta * d;
                    }
                    if let Some(c) = &self.caustic.map {
                        let e = radiance_estimate(c, &it, b, &self.params(true), buf);
                        if want(Component::Caustics, via_specular) {
                            l += beta * e;
                        }
                    }
                    if self.global.map.is_some() {
                        let mut g = Vec3::ZERO;
                        for _ in 0..self.gather_rays {
                            let Some(bs) =
                                bsdf::sample(b, &it, sampler.next_1d(), sampler.next_2d())
                            else {
                                continue;
                            };
                            if bs.delta {
                                continue;
                            }
                            let r = it.point.spawn_ray(bs.wi);
                            g += bs.weight * self.gather_lookup(ctx, r, sampler, stats, buf);
                        }
                        if want(Component::Indirect, via_specular) {
                            l += beta * g / self.gather_rays as f32;
                        }
                    }
                }
            }
            if !bsdf::has_delta(b) {
                break;
            }
            // Follow the delta part; a non-delta sample is already covered.
            let Some(bs) = bsdf::sample(b, &it, sampler.next_1d(), sampler.next_2d()) else {
                break;
            };
            if !bs.delta {
                break;
            }
            beta *= bs.weight;
            if beta.max_element() <= 0.0 {
                break;
            }
            via_specular = true;
            ray = it.point.spawn_ray(bs.wi);
        }
        l
    }

    /// White where a stored photon (global or caustic map) lies within 1/50
    /// of the search radius of `it`, else black.
    fn photon_dot(&self, it: &Interaction, buf: &mut Nearest) -> Vec3 {
        let r = self.radius / 50.0;
        for m in [&self.global.map, &self.caustic.map].into_iter().flatten() {
            m.k_nearest(it.point.p, 1, r * r, buf);
            if !buf.is_empty() {
                return Vec3::ONE;
            }
        }
        Vec3::ZERO
    }
}
