//! Embree's `1M` stream entry points (`rtcIntersect1M`, `rtcOccluded1M`)
//! behind the batch methods of [`EmbreeScene`] where 16-wide packets do not
//! serve (a child module of the Embree wrapper, whose `unsafe` rules it
//! follows): [`STREAM`] rays per call from a stack buffer, the analytic
//! spheres tested beside each chunk, rejected rays passed as [`EMPTY_RAY`].

use super::*;

/// Rays per `rtcIntersect1M` / `rtcOccluded1M` call: the stream buffer lives
/// on the stack (64 x 80 bytes), so batches allocate nothing.
const STREAM: usize = 64;

/// The entry points the batch methods of [`Accel`] can use, public so that
/// `examples/accel_study` can time them against each other.
impl EmbreeScene {
    /// [`Accel::intersect_batch`] through `rtcIntersect1M`, [`STREAM`] rays
    /// per call, with Embree's default (incoherent) context.
    pub fn intersect_stream(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        self.intersect_stream_with::<true>(rays, hits, sys::RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT)
    }

    /// [`Accel::intersect_batch_coherent`]: `rtcIntersect1M` with
    /// `RTC_INTERSECT_CONTEXT_FLAG_COHERENT`, Embree's hint for rays that
    /// travel together (camera rays of a tile). The answers are those of
    /// [`EmbreeScene::intersect_stream`] (tested).
    pub fn intersect_stream_coherent(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        self.intersect_stream_with::<true>(rays, hits, sys::RTC_INTERSECT_CONTEXT_FLAG_COHERENT)
    }

    /// `rtcIntersect1M` with context `flags`. Per ray only what Embree reads
    /// or answers in is written: origin, direction, `tnear`, `tfar`, and the
    /// hit's `geomID` / `instID[0]` reset to invalid (`mask`, `time`, `id`
    /// and `flags`, which Embree does not write, keep the values of the
    /// buffer's initialisation); misses convert to `None` without reading
    /// the rest of the hit. `UNIT`: normalise `ng` (else Embree's raw
    /// normal, for [`Accel::intersect_batch_raw_ng`]).
    pub(super) fn intersect_stream_with<const UNIT: bool>(
        &self,
        rays: &[Ray],
        hits: &mut [Option<Hit>],
        flags: sys::RTCIntersectContextFlags,
    ) {
        /// The body, without the spheres' code where there are none.
        #[inline(always)]
        fn with<const UNIT: bool, const SPHERES: bool>(
            this: &EmbreeScene,
            rays: &[Ray],
            hits: &mut [Option<Hit>],
            flags: sys::RTCIntersectContextFlags,
        ) {
            assert_eq!(rays.len(), hits.len());
            let mut ctx = this.ctx;
            ctx.flags = flags;
            let blank = sys::RTCRayHit {
                ray: EmbreeScene::to_rtc_ray(&Ray::new(Vec3::ZERO, Vec3::Z)),
                hit: EmbreeScene::empty_hit(),
            };
            let mut buf = [blank; STREAM];
            let mut spheres = [None; STREAM];
            let mut invalid = 0;
            for (rs, hs) in rays.chunks(STREAM).zip(hits.chunks_mut(STREAM)) {
                let mut all_valid = true;
                for ((b, r), s) in buf.iter_mut().zip(rs).zip(&mut spheres) {
                    all_valid &= ray_is_valid(r);
                    b.ray.org_x = r.o.x;
                    b.ray.org_y = r.o.y;
                    b.ray.org_z = r.o.z;
                    b.ray.tnear = r.tmin;
                    b.ray.dir_x = r.d.x;
                    b.ray.dir_y = r.d.y;
                    b.ray.dir_z = r.d.z;
                    // The analytic spheres first, as in `intersect`.
                    *s = if SPHERES {
                        this.spheres.closest(r)
                    } else {
                        None
                    };
                    b.ray.tfar = s.map_or(r.tmax, |(t, _)| t);
                    b.hit.geomID = INVALID_ID;
                    b.hit.instID[0] = INVALID_ID;
                }
                if !all_valid {
                    invalid += patch_invalid(rs, &mut spheres, |i| {
                        let b = &mut buf[i].ray;
                        set_rtc_ray(b, &EMPTY_RAY);
                    });
                }
                // SAFETY: the scene is committed; `buf` holds `rs.len()` (at most
                // STREAM) initialised, 16-byte-aligned RTCRayHit structures at a
                // stride of their size, exclusively borrowed for the call, as is
                // the context copy.
                unsafe {
                    sys::rtcIntersect1M(
                        this.scene,
                        &mut ctx,
                        buf.as_mut_ptr(),
                        rs.len() as u32,
                        std::mem::size_of::<sys::RTCRayHit>(),
                    )
                };
                for (((h, b), r), s) in hs.iter_mut().zip(&buf).zip(rs).zip(&spheres) {
                    // A rejected ray's lane is the empty ray's: no Embree
                    // hit, and no sphere (none lies on an empty segment).
                    *h = if b.hit.geomID == INVALID_ID {
                        if SPHERES {
                            s.map(|s| this.spheres.hit::<UNIT>(r, s))
                        } else {
                            None
                        }
                    } else {
                        Some(this.to_hit::<UNIT>(
                            b.ray.tfar,
                            Vec3::new(b.hit.Ng_x, b.hit.Ng_y, b.hit.Ng_z),
                            b.hit.u,
                            b.hit.v,
                            b.hit.geomID,
                            b.hit.primID,
                            b.hit.instID[0],
                        ))
                    };
                }
            }
            this.count_invalid(invalid);
        }
        if self.spheres.is_empty() {
            with::<UNIT, false>(self, rays, hits, flags)
        } else {
            with::<UNIT, true>(self, rays, hits, flags)
        }
    }

    /// [`Accel::occluded_batch`] through `rtcOccluded1M`.
    pub fn occluded_stream(&self, rays: &[Ray], out: &mut [bool]) {
        self.occluded_stream_with(rays, out, sys::RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT)
    }

    /// [`EmbreeScene::occluded_stream`] with
    /// `RTC_INTERSECT_CONTEXT_FLAG_COHERENT` (for `examples/accel_study` to
    /// time on shadow rays; the answers are the same, tested).
    pub fn occluded_stream_coherent(&self, rays: &[Ray], out: &mut [bool]) {
        self.occluded_stream_with(rays, out, sys::RTC_INTERSECT_CONTEXT_FLAG_COHERENT)
    }

    /// `rtcOccluded1M` with context `flags`.
    pub(super) fn occluded_stream_with(
        &self,
        rays: &[Ray],
        out: &mut [bool],
        flags: sys::RTCIntersectContextFlags,
    ) {
        /// The body, without the spheres' code where there are none.
        #[inline(always)]
        fn with<const SPHERES: bool>(
            this: &EmbreeScene,
            rays: &[Ray],
            out: &mut [bool],
            flags: sys::RTCIntersectContextFlags,
        ) {
            assert_eq!(rays.len(), out.len());
            let mut ctx = this.ctx;
            ctx.flags = flags;
            let mut buf = [EmbreeScene::to_rtc_ray(&Ray::new(Vec3::ZERO, Vec3::Z)); STREAM];
            let mut invalid = 0;
            for (rs, os) in rays.chunks(STREAM).zip(out.chunks_mut(STREAM)) {
                let mut all_valid = true;
                for (b, r) in buf.iter_mut().zip(rs) {
                    all_valid &= ray_is_valid(r);
                    b.org_x = r.o.x;
                    b.org_y = r.o.y;
                    b.org_z = r.o.z;
                    b.tnear = r.tmin;
                    b.dir_x = r.d.x;
                    b.dir_y = r.d.y;
                    b.dir_z = r.d.z;
                    // A ray an analytic sphere blocks enters Embree's stream
                    // already answered (tfar = -inf: an empty segment, which
                    // Embree leaves as it is).
                    b.tfar = if SPHERES && this.spheres.occluded(r) {
                        f32::NEG_INFINITY
                    } else {
                        r.tmax
                    };
                }
                if !all_valid {
                    // Not occluded: the empty ray's tfar stays 0.
                    invalid +=
                        patch_invalid(rs, &mut [(); 0], |i| set_rtc_ray(&mut buf[i], &EMPTY_RAY));
                }
                // SAFETY: as in `intersect_stream`, for RTCRay (16-byte aligned,
                // 48 bytes); rtcOccluded1M sets tfar = -inf on a hit.
                unsafe {
                    sys::rtcOccluded1M(
                        this.scene,
                        &mut ctx,
                        buf.as_mut_ptr(),
                        rs.len() as u32,
                        std::mem::size_of::<sys::RTCRay>(),
                    )
                };
                for (o, b) in os.iter_mut().zip(&buf) {
                    *o = b.tfar == f32::NEG_INFINITY;
                }
            }
            this.count_invalid(invalid);
        }
        if self.spheres.is_empty() {
            with::<false>(self, rays, out, flags)
        } else {
            with::<true>(self, rays, out, flags)
        }
    }
}
