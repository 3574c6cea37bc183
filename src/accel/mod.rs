//! The ray-intersection interface and its two backends: Intel Embree 3
//! ([`embree`], behind the `embree` feature) and a pure-Rust BVH ([`bvh`]).
//!
//! Both take the scene's shapes as they are (triangle meshes and analytic
//! spheres, in world space) and answer the same questions: the closest hit of
//! a ray and whether a shadow ray is blocked, one at a time or in batches.
//! Geometry ids are indices into the shape list, so the two backends' answers
//! can be compared one for one (`caustica crosscheck`).

pub mod bvh;
pub mod crosscheck;
#[cfg(feature = "embree")]
pub mod embree;
pub mod passthrough;
pub mod sphere;

use glam::Vec3A;

use crate::geometry::{Hit, Ray};
use crate::scene::Geometry;

/// Closest-hit and occlusion queries over a fixed set of shapes.
pub trait Accel: Send + Sync {
    /// Short name for logs ("embree", "bvh").
    fn name(&self) -> &'static str;

    /// Closest hit with `ray.tmin <= t <= ray.tmax`, if any.
    fn intersect(&self, ray: &Ray) -> Option<Hit>;

    /// Whether anything lies on the ray with `ray.tmin <= t <= ray.tmax`.
    fn occluded(&self, ray: &Ray) -> bool;

    /// The batch (stream) entry point: `hits[i] = intersect(&rays[i])` for
    /// every `i`. Any length; `rays` and `hits` must have the same length
    /// (panics otherwise). No allocation: call it with buffers the caller
    /// reuses (a wavefront of independent rays, e.g. one bounce of many
    /// photons or paths). Embree answers through `rtcIntersect16` where it
    /// runs AVX-512, else `rtcIntersect1M` over stack buffers of 64 rays;
    /// the answers are those of [`Accel::intersect`] (tested). A ray that
    /// [`ray_is_valid`] rejects is a miss (and counted,
    /// [`Accel::invalid_rays`]) at every entry point of every backend. The
    /// default, used by the Rust BVH and the pass-through wrapper, is the
    /// scalar loop (BENCHMARKS.md, "Ray batches", compares the entry
    /// points).
    fn intersect_batch(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        assert_eq!(rays.len(), hits.len());
        for (r, h) in rays.iter().zip(hits.iter_mut()) {
            *h = self.intersect(r);
        }
    }

    /// [`Accel::intersect_batch`] for rays known to travel together (the
    /// camera rays of a tile, consecutive rays through neighbouring pixel
    /// positions): the same answers, a hint to the backend. Embree passes
    /// `RTC_INTERSECT_CONTEXT_FLAG_COHERENT` (BENCHMARKS.md, "Embree scene
    /// flags and entry points", measures it); the default forwards.
    fn intersect_batch_coherent(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        self.intersect_batch(rays, hits)
    }

    /// [`Accel::intersect_batch`] (or, when `coherent`,
    /// [`Accel::intersect_batch_coherent`]) for callers that seldom read
    /// [`Hit::ng`]: the backend may leave `ng` as its raw geometric normal,
    /// a positive multiple of the unit one, and then returns `true`; the
    /// caller normalises it (`normalize_or_zero`) where it needs it, which
    /// gives the bits the other batch entry points give. Returns `false`
    /// when `ng` is already unit (the default, which forwards). The
    /// wavefront `path` uses it: its SIMD kernel takes the normals from its
    /// own triangle records (BENCHMARKS.md, "The wavefront's hits without
    /// their normal").
    fn intersect_batch_raw_ng(
        &self,
        rays: &[Ray],
        hits: &mut [Option<Hit>],
        coherent: bool,
    ) -> bool {
        if coherent {
            self.intersect_batch_coherent(rays, hits)
        } else {
            self.intersect_batch(rays, hits)
        }
        false
    }

    /// The batch entry point for shadow rays: `out[i] = occluded(&rays[i])`,
    /// as [`Accel::intersect_batch`] (Embree: `rtcOccluded1M`).
    fn occluded_batch(&self, rays: &[Ray], out: &mut [bool]) {
        assert_eq!(rays.len(), out.len());
        for (r, o) in rays.iter().zip(out.iter_mut()) {
            *o = self.occluded(r);
        }
    }

    /// Whether every batch entry point ([`Accel::intersect_batch`],
    /// [`Accel::intersect_batch_coherent`], [`Accel::intersect_batch_raw_ng`]
    /// once its `ng` is normalised, [`Accel::occluded_batch`]) gives each
    /// ray the bits of [`Accel::intersect`] / [`Accel::occluded`] on it,
    /// whatever rays share its batch. A caller whose result must not depend
    /// on how its rays are grouped (the photon wavefront,
    /// `PhotonTracer::for_context`) batches only where this holds. `true`
    /// for the scalar loops (the Rust BVH, the pass-through wrapper) and
    /// for Embree scenes whose own geometry is triangle meshes alone
    /// (spheres tested in Rust beside them count as triangles do: the same
    /// function on every route); `false` where Embree holds spheres, curves,
    /// cylinders or instances, whose packet kernels round hits apart from
    /// the one-ray kernel's or were never compared (BENCHMARKS.md,
    /// embree16's section). The default says `false`: a backend must know.
    fn batches_are_one_ray_bits(&self) -> bool {
        false
    }

    /// Whether the batch entry points trace several rays at once (Embree's
    /// 16-wide packets where it runs AVX-512,
    /// `embree::embree_runs_avx512` on the scene's own device), so that a
    /// caller gains by batching; `false` where a batch is a loop of one-ray
    /// calls or Embree's `1M` streams of the AVX2 kernels, which measured no
    /// gain for the photon wavefront (BENCHMARKS.md, "Photon pass: a
    /// wavefront of photons on AVX-512").
    fn batches_are_wide(&self) -> bool {
        false
    }

    /// Rays that [`ray_is_valid`] rejected since the backend was built, over
    /// every entry point (each such ray answered a miss / not occluded).
    /// Nonzero means a bug upstream; the render reports it as
    /// "invalid rays", as it reports non-finite samples.
    fn invalid_rays(&self) -> u64 {
        0
    }
}

/// The largest magnitude of an origin or direction coordinate a ray may
/// have: Embree's `FLT_LARGE` (`1.844e18`, `common/math/constants.h`),
/// beyond which its `Ray::valid()` fails.
pub const RAY_COORDINATE_MAX: f32 = 1.844e18;

/// Whether the backends trace `ray`: every coordinate of its origin and
/// direction of magnitude at most [`RAY_COORDINATE_MAX`] (so finite, not
/// NaN), a direction that is not zero, `tmin >= 0` and `tmin <= tmax`
/// (neither NaN; `tmax` may be `+inf`). Debian's libembree3 is built with
/// its assertions on and aborts the process on a ray with `tmin < 0`, a NaN
/// bound or a NaN, infinite or huge coordinate (`assert(ray.valid())`,
/// `assert(ray.tnear() >= 0.0f)` in its traversal kernels), and a zero
/// direction in a coherent `rtcIntersect1M` stream changes the answers of
/// the other rays of the stream (`tests/accel_hostile.rs` reproduces
/// each). Every entry point of both backends answers such a ray a miss /
/// not occluded and counts it ([`Accel::invalid_rays`]). An empty segment
/// (`tmin > tmax`) is refused too: no backend could hit anything on it.
#[inline(always)]
pub fn ray_is_valid(ray: &Ray) -> bool {
    let (o, d) = (Vec3A::from(ray.o), Vec3A::from(ray.d));
    let big = Vec3A::splat(RAY_COORDINATE_MAX);
    // `cmple` is false for NaN, so a NaN coordinate fails too. Without
    // branches (`&`, not `&&`): the batch loops fold it over their rays.
    (o.abs().cmple(big) & d.abs().cmple(big)).all()
        & d.cmpne(Vec3A::ZERO).any()
        & (ray.tmin >= 0.0)
        & (ray.tmin <= ray.tmax)
}

/// Which backend to build.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    /// Intel Embree 3 (the `embree` feature).
    Embree,
    /// The pure-Rust BVH.
    Bvh,
}

impl Backend {
    /// The default: Embree where the crate was built with it, else the BVH.
    pub fn default_available() -> Backend {
        if cfg!(feature = "embree") {
            Backend::Embree
        } else {
            Backend::Bvh
        }
    }

    /// The backend named `embree` or `bvh` on the command line.
    pub fn parse(s: &str) -> Result<Backend, String> {
        match s {
            "embree" => Ok(Backend::Embree),
            "bvh" => Ok(Backend::Bvh),
            _ => Err(format!(
                "unknown accelerator '{s}': expected 'embree' or 'bvh'"
            )),
        }
    }
}

pub use passthrough::build_for_scene;

/// Build the chosen backend over `shapes` (geometry id = index); Embree
/// with `RTC_SCENE_FLAG_NONE`, Mitsuba 3's default (see [`build_with`]).
pub fn build(backend: Backend, shapes: &[&Geometry]) -> Result<Box<dyn Accel>, String> {
    build_with(backend, shapes, false)
}

/// [`build`], with Embree's scenes built with `RTC_SCENE_FLAG_ROBUST` when
/// `robust` (the scene property `embree_use_robust_intersections`, as in
/// Mitsuba 3; the Rust BVH has one mode and ignores it). Robust mode avoids
/// Embree's accuracy-reducing shortcuts (BENCHMARKS.md, "Embree scene
/// flags", measures both).
pub fn build_with(
    backend: Backend,
    shapes: &[&Geometry],
    robust: bool,
) -> Result<Box<dyn Accel>, String> {
    check_range(shapes)?;
    #[cfg(not(feature = "embree"))]
    let _ = robust;
    match backend {
        Backend::Bvh => Ok(Box::new(bvh::Bvh::build(shapes))),
        #[cfg(feature = "embree")]
        Backend::Embree => Ok(Box::new(
            embree::EmbreeScene::build_with(shapes, robust).map_err(|e| e.to_string())?,
        )),
        #[cfg(not(feature = "embree"))]
        Backend::Embree => {
            Err("this caustica was built without the `embree` feature; use --accel bvh".to_string())
        }
    }
}

pub use crate::scene::{check_point, MAX_COORDINATE};

/// [`crate::scene::Geometry::check_range`] for every shape (the loader
/// already checked each at its file and line; this guards scenes built in
/// code).
pub fn check_range(shapes: &[&Geometry]) -> Result<(), String> {
    for (i, g) in shapes.iter().enumerate() {
        g.check_range(&format!("shape {i}"))?;
    }
    Ok(())
}
