//! `path` as a wavefront: many paths of a tile at once, rays through the
//! accelerator's batch entry points (Embree's `rtcIntersect1M` /
//! `rtcOccluded1M`), shading eight lanes at a time in SIMD.
//!
//! Parameters: those of [`crate::integrators::path`] (`max_depth`,
//! `rr_depth`, `hide_emitters`), plus
//! - `wavefront` (boolean, default true): run the wavefront where the scene
//!   is inside its subset; `false` forces the scalar loop (for tests and
//!   A/B timing). `-P wavefront=false` on the command line.
//!
//! The subset ([`prepared::Prepared::new`]): every emitter an `area`
//! emitter on a triangle mesh, no media. Hits on triangle meshes with an
//! untextured `diffuse` BSDF are shaded eight lanes at a time in SIMD
//! ([`kernel::shade`]); hits on anything else (spheres, disks, smooth
//! `dielectric`/`conductor`, rough or textured BSDFs) are shaded one lane at
//! a time by the scalar loop's own per-vertex code ([`fallback::shade`]),
//! and both kinds of lanes share the ray and shadow-ray batches. Any
//! sampler: each path draws from its own [`Sampler`] (its
//! pixel and sample index), the same dimensions in the same order as the
//! scalar loop, so the lanes' random numbers do not depend on the lane
//! order, the tile or the thread count. Outside the subset the scalar
//! `Path` renders, and the render log says why; inside it the log names
//! the shapes shaded by the scalar code.
//!
//! The estimator is the scalar one (next-event estimation and BSDF sampling
//! combined by the power heuristic, Veach 1997 §9.2; Russian roulette from
//! `rr_depth`), so the image equals the scalar `path`'s in expectation; the
//! lanes differ from the scalar loop only in rounding (the SIMD sine and
//! cosine of the diffuse warp), so most paths are the same bit for bit and
//! the images agree far below their noise (tested).
//!
//! Per bounce: trace the live paths' rays in one batch; end the paths that
//! missed (the subset has no environment light); shade the rest
//! ([`kernel::shade`] for the SIMD lanes, gathered first, then
//! [`fallback::shade`] for the others); test their shadow rays in one
//! batch and add the unblocked contributions; drop the paths that ended (compaction: the live
//! ones stay in order, so the batches stay dense).

pub mod fallback;
pub mod kernel;
pub mod prepared;
pub mod simd;

use glam::Vec3;

use super::path::Path;
use super::{Context, Integrator, Stats};
use crate::geometry::{Hit, Ray};
use crate::sampling::Sampler;
use crate::scene::Properties;
use kernel::{Params, PathState, Shaded};
use prepared::Prepared;

/// A thread's wavefront buffers, kept between calls (a batch's state is
/// some hundred kilobytes: allocated afresh per call, it would be mapped and
/// page-faulted in each time).
#[derive(Default)]
struct Scratch {
    states: Vec<PathState>,
    next: Vec<PathState>,
    ray_buf: Vec<Ray>,
    hit_buf: Vec<Option<Hit>>,
    hits: Vec<Hit>,
    /// The states and hits that take the scalar per-vertex code.
    scalar_states: Vec<PathState>,
    scalar_hits: Vec<Hit>,
    shaded: Vec<Shaded>,
    shadow: Vec<Ray>,
    shadow_of: Vec<u32>,
    blocked: Vec<bool>,
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

/// `path` with a wavefront for the scenes inside the subset.
#[derive(Clone, Debug)]
pub struct WavefrontPath {
    pub path: Path,
    /// `wavefront = false` forces the scalar loop.
    pub enabled: bool,
    /// Built by `preprocess` where the scene is inside the subset.
    prepared: Option<Prepared>,
}

impl WavefrontPath {
    pub fn from_props(p: &Properties) -> Result<WavefrontPath, String> {
        let enabled = p.boolean("wavefront", true)?;
        let mut rest = p.clone();
        rest.values.remove("wavefront");
        Ok(WavefrontPath {
            path: Path::from_props(&rest)?,
            enabled,
            prepared: None,
        })
    }

    /// The scalar `Path` with the wavefront on (for callers that build one
    /// in code).
    pub fn new(path: Path) -> WavefrontPath {
        WavefrontPath {
            path,
            enabled: true,
            prepared: None,
        }
    }

    /// Build the tables for `ctx`'s scene, or say why it is outside the
    /// subset: the line for the render log.
    pub fn prepare(&mut self, ctx: &Context) -> String {
        self.prepared = None;
        if !self.enabled {
            return "path: scalar (wavefront = false)".into();
        }
        match Prepared::new(ctx.scene) {
            Ok(p) => {
                let line = format!("path: wavefront ({})", p.summary);
                self.prepared = Some(p);
                line
            }
            Err(why) => format!("path: scalar ({why}: not in the wavefront subset)"),
        }
    }

    /// Whether [`Self::trace`] runs the wavefront (else the scalar loop).
    pub fn is_wavefront(&self) -> bool {
        self.prepared.is_some()
    }

    /// `out[i]` = one sample of the radiance along `rays[i]`, drawing from
    /// `samplers[i]` (already past the camera's dimensions), as
    /// [`Integrator::li`] would give it; the scalar loop where the scene is
    /// outside the subset.
    pub fn trace(
        &self,
        ctx: &Context,
        rays: &[Ray],
        samplers: &[Sampler],
        out: &mut [Vec3],
        stats: &mut Stats,
    ) {
        assert!(rays.len() == samplers.len() && rays.len() == out.len());
        let Some(prep) = &self.prepared else {
            for ((r, s), o) in rays.iter().zip(samplers).zip(out.iter_mut()) {
                let mut s = s.clone();
                *o = self.path.li(ctx, r, &mut s, stats);
            }
            return;
        };
        let params = Params {
            max_depth: self.path.max_depth,
            rr_depth: self.path.rr_depth,
            hide_emitters: self.path.hide_emitters,
        };
        SCRATCH.with(|cell| {
            let mut guard = cell.borrow_mut();
            let sc = &mut *guard;
            self.run(ctx, prep, &params, rays, samplers, out, stats, sc);
        });
    }

    /// [`Self::trace`]'s wavefront over the thread's reused buffers.
    #[allow(clippy::too_many_arguments)]
    fn run(
        &self,
        ctx: &Context,
        prep: &Prepared,
        params: &Params,
        rays: &[Ray],
        samplers: &[Sampler],
        out: &mut [Vec3],
        stats: &mut Stats,
        sc: &mut Scratch,
    ) {
        let Scratch {
            states,
            next,
            ray_buf,
            hit_buf,
            hits,
            scalar_states,
            scalar_hits,
            shaded,
            shadow,
            shadow_of,
            blocked,
        } = sc;
        states.clear();
        states.extend(
            rays.iter()
                .zip(samplers)
                .enumerate()
                .map(|(i, (r, s))| PathState {
                    ray: *r,
                    beta: Vec3::ONE,
                    l: Vec3::ZERO,
                    prev_p: Vec3::ZERO,
                    prev_pdf: f32::INFINITY,
                    eta_scale: 1.0,
                    depth: 0,
                    out: i as u32,
                    sampler: s.clone(),
                }),
        );
        // The first batch holds the camera rays (coherent: a tile's pixels).
        let mut camera = true;
        while !states.is_empty() {
            ray_buf.clear();
            ray_buf.extend(states.iter().map(|s| s.ray));
            hit_buf.clear();
            hit_buf.resize(states.len(), None);
            stats.rays += states.len() as u64;
            if std::mem::take(&mut camera) {
                ctx.accel.intersect_batch_coherent(ray_buf, hit_buf);
            } else {
                ctx.accel.intersect_batch(ray_buf, hit_buf);
            }
            // Misses end their paths (no environment in the subset). The
            // hits the SIMD kernel shades go first, the others after them.
            next.clear();
            hits.clear();
            scalar_states.clear();
            scalar_hits.clear();
            for (s, h) in states.drain(..).zip(hit_buf.iter()) {
                match h {
                    Some(h) if prep.simd[h.geom_id as usize] => {
                        next.push(s);
                        hits.push(*h);
                    }
                    Some(h) => {
                        scalar_states.push(s);
                        scalar_hits.push(*h);
                    }
                    None => out[s.out as usize] = s.l,
                }
            }
            let n_simd = next.len();
            next.append(scalar_states);
            std::mem::swap(states, next);
            if states.is_empty() {
                break;
            }
            shaded.clear();
            shaded.resize(
                states.len(),
                Shaded {
                    alive: false,
                    shadow: None,
                    contrib: Vec3::ZERO,
                },
            );
            kernel::shade(
                prep,
                params,
                &mut states[..n_simd],
                hits,
                &mut shaded[..n_simd],
                stats,
            );
            for ((st, h), sh) in states[n_simd..]
                .iter_mut()
                .zip(scalar_hits.iter())
                .zip(shaded[n_simd..].iter_mut())
            {
                *sh = fallback::shade(ctx, params, st, h, stats);
            }
            shadow.clear();
            shadow_of.clear();
            for (i, sh) in shaded.iter().enumerate() {
                if let Some(r) = sh.shadow {
                    shadow.push(r);
                    shadow_of.push(i as u32);
                }
            }
            blocked.clear();
            blocked.resize(shadow.len(), false);
            ctx.accel.occluded_batch(shadow, blocked);
            for (&i, &b) in shadow_of.iter().zip(blocked.iter()) {
                if !b {
                    let i = i as usize;
                    states[i].l += shaded[i].contrib;
                }
            }
            next.clear();
            for (s, sh) in states.drain(..).zip(shaded.iter()) {
                if sh.alive {
                    next.push(s);
                } else {
                    out[s.out as usize] = s.l;
                }
            }
            std::mem::swap(states, next);
        }
    }
}

impl Integrator for WavefrontPath {
    fn name(&self) -> &'static str {
        "path"
    }

    fn li(&self, ctx: &Context, ray: &Ray, sampler: &mut Sampler, stats: &mut Stats) -> Vec3 {
        self.path.li(ctx, ray, sampler, stats)
    }

    fn preprocess(
        &mut self,
        ctx: &Context,
        _seed: u64,
        log: &mut Vec<String>,
    ) -> Result<(), String> {
        let line = self.prepare(ctx);
        log.push(line);
        Ok(())
    }

    fn li_batch(
        &self,
        ctx: &Context,
        rays: &[Ray],
        samplers: &[Sampler],
        out: &mut [Vec3],
        stats: &mut Stats,
    ) -> bool {
        if self.prepared.is_none() {
            return false;
        }
        self.trace(ctx, rays, samplers, out, stats);
        true
    }

    fn batches(&self) -> bool {
        self.prepared.is_some()
    }
}
