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
    /// calls or Embree's `1M` streams of the AVX2 kernels
    /// ([`Accel::batches_are_streams8`]).
    fn batches_are_wide(&self) -> bool {
        false
    }

    /// Whether the batch entry points hand a batch to Embree's `1M` streams
    /// on its AVX2 kernels, which trace it as 8-wide packets (Embree on an
    /// AVX2 host without AVX-512, `embree::embree_runs_avx2`): the photon
    /// wavefront measured 1.1-1.3x one ray at a time there (BENCHMARKS.md,
    /// photon17's section), where the instruction counts had said +2-10%
    /// ("Photon pass: a wavefront of photons on AVX-512"). `false` for the
    /// scalar loops and for Embree's 16-wide packets
    /// ([`Accel::batches_are_wide`]).
    fn batches_are_streams8(&self) -> bool {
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

/// Whether lanes `0..n` of a structure-of-arrays packet of `N` rays (origin
/// and direction coordinates, `tmin`, `tmax`: Embree's `RTCRayN` layout)
/// all pass [`ray_is_valid`], each lane tested as that function tests one
/// ray (the same comparisons), lanes `n..N` ignored. A loop over the lanes
/// that the compiler turns into vector compares: a few instructions a ray
/// where the packet is already filled (the Embree wrapper's 16-wide
/// packets). Tested against [`ray_is_valid`] lane by lane.
#[inline(always)]
pub fn lanes_are_valid<const N: usize>(
    o: [&[f32; N]; 3],
    d: [&[f32; N]; 3],
    tmin: &[f32; N],
    tmax: &[f32; N],
    n: usize,
) -> bool {
    let m = RAY_COORDINATE_MAX;
    let mut all = true;
    for i in 0..N {
        let ok = (o[0][i].abs() <= m)
            & (o[1][i].abs() <= m)
            & (o[2][i].abs() <= m)
            & (d[0][i].abs() <= m)
            & (d[1][i].abs() <= m)
            & (d[2][i].abs() <= m)
            & ((d[0][i] != 0.0) | (d[1][i] != 0.0) | (d[2][i] != 0.0))
            & (tmin[i] >= 0.0)
            & (tmin[i] <= tmax[i]);
        all &= ok | (i >= n);
    }
    all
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

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    /// The one-ray test the lane form must match.
    fn reference(ray: &Ray) -> bool {
        ray_is_valid(ray)
    }

    /// splitmix64: the test's own bit patterns (no dependency).
    fn next(state: &mut u64) -> u64 {
        *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Words at the edges of every test: zeros of both signs, the
    /// coordinate bound and its neighbours, infinities, NaNs with other
    /// payloads and signs, subnormals, ordinary values.
    fn specials() -> Vec<f32> {
        let m = RAY_COORDINATE_MAX;
        let up = |x: f32| f32::from_bits(x.to_bits() + 1);
        let down = |x: f32| f32::from_bits(x.to_bits() - 1);
        let mut v = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            m,
            -m,
            up(m),
            -up(m),
            down(m),
            -down(m),
            f32::MAX,
            f32::MIN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            -f32::NAN,
            f32::from_bits(0x7f80_0001),
            f32::from_bits(0xffc0_1234),
            f32::from_bits(1),
            f32::from_bits(0x8000_0001),
            f32::MIN_POSITIVE,
            1e19,
            -1e19,
        ];
        v.extend(v.clone().iter().map(|x| x * 3.0));
        v
    }

    /// A ray from eight words: origin, direction, `tmin`, `tmax`.
    fn ray(w: [f32; 8]) -> Ray {
        Ray {
            o: Vec3::new(w[0], w[1], w[2]),
            d: Vec3::new(w[3], w[4], w[5]),
            tmin: w[6],
            tmax: w[7],
        }
    }

    /// Rays of three kinds: a valid ray with one word (or the whole
    /// direction) replaced by each special value; words drawn from the
    /// specials at random; words of random bits (mostly finite, some NaN
    /// or infinite, some beyond the bound). Both answers must be common,
    /// or the comparison below could not fail.
    fn cases() -> Vec<Ray> {
        let sp = specials();
        let base = [0.25, -3.0, 7.5, 0.0, -1.0, 0.5, 0.0, f32::INFINITY];
        let mut out = vec![ray(base)];
        for &x in &sp {
            for k in 0..8 {
                let mut w = base;
                w[k] = x;
                out.push(ray(w));
            }
            let mut w = base;
            w[3..6].copy_from_slice(&[x, x, x]);
            out.push(ray(w));
            w[3..6].copy_from_slice(&[0.0, -0.0, x]);
            out.push(ray(w));
        }
        let mut s = 11u64;
        for _ in 0..200_000 {
            let mut w = base;
            for x in &mut w {
                let r = next(&mut s);
                *x = match r % 4 {
                    0 => sp[(r >> 8) as usize % sp.len()],
                    1 => f32::from_bits((r >> 32) as u32),
                    _ => *x,
                };
            }
            out.push(ray(w));
        }
        for _ in 0..200_000 {
            let w = std::array::from_fn(|_| f32::from_bits(next(&mut s) as u32));
            out.push(ray(w));
        }
        out
    }

    /// The cases hold plenty of rays [`ray_is_valid`] takes and plenty it
    /// rejects, for each of its conditions, or the lane test below could
    /// not fail.
    #[test]
    fn the_cases_hold_both_answers() {
        let cases = cases();
        let valid = cases.iter().filter(|r| ray_is_valid(r)).count();
        // 29,217 of the 400,000+ are valid (the seed is fixed): ample for
        // the lane test to draw its valid lanes from.
        assert!(valid > 20_000 && cases.len() - valid > 200_000, "{valid}");
        let count = |f: fn(&Ray) -> bool| cases.iter().filter(|r| f(r)).count();
        assert!(count(|r| r.tmin < 0.0) > 1000);
        assert!(count(|r| r.tmin > r.tmax) > 1000);
        assert!(count(|r| r.tmin.is_nan() || r.tmax.is_nan()) > 1000);
        assert!(count(|r| r.o.abs().max_element() > RAY_COORDINATE_MAX) > 1000);
        assert!(count(|r| r.o.is_nan()) > 1000);
        assert!(count(|r| r.d.abs().max_element() > RAY_COORDINATE_MAX) > 1000);
        assert!(count(|r| r.d == Vec3::ZERO) > 4);
    }

    /// [`lanes_are_valid`] over packets of 16 and 4 lanes of the cases
    /// (most packets all valid but one lane, so that one rejected lane
    /// decides) is the reference folded over the first `n` lanes, for
    /// every `n`; lanes past `n` are ignored (filled with rejected rays).
    #[test]
    fn lanes_are_valid_is_the_reference_per_lane() {
        fn check<const N: usize>(cases: &[Ray]) {
            let good: Vec<&Ray> = cases.iter().filter(|r| reference(r)).collect();
            let bad: Vec<&Ray> = cases.iter().filter(|r| !reference(r)).collect();
            let mut s = 5u64;
            let (mut yes, mut no) = (0, 0);
            for j in 0..20_000 {
                let mut lane: [Ray; N] =
                    std::array::from_fn(|_| *good[next(&mut s) as usize % good.len()]);
                // One lane of most packets rejected, at a random place.
                if j % 8 != 0 {
                    lane[next(&mut s) as usize % N] = *bad[next(&mut s) as usize % bad.len()];
                }
                let f = |g: fn(&Ray) -> f32| -> [f32; N] { std::array::from_fn(|i| g(&lane[i])) };
                let (ox, oy, oz) = (f(|r| r.o.x), f(|r| r.o.y), f(|r| r.o.z));
                let (dx, dy, dz) = (f(|r| r.d.x), f(|r| r.d.y), f(|r| r.d.z));
                let (t0, t1) = (f(|r| r.tmin), f(|r| r.tmax));
                for n in 0..=N {
                    let want = lane[..n].iter().all(reference);
                    let got = lanes_are_valid([&ox, &oy, &oz], [&dx, &dy, &dz], &t0, &t1, n);
                    assert_eq!(got, want, "n = {n}: {:?}", &lane[..n]);
                    if want {
                        yes += 1
                    } else {
                        no += 1
                    }
                }
            }
            assert!(yes > 10_000 && no > 10_000, "{yes} {no}");
        }
        let cases = cases();
        check::<16>(&cases);
        check::<4>(&cases);
    }
}
