//! Embree's `1M` stream entry points (`rtcIntersect1M`, `rtcOccluded1M`)
//! behind the batch methods of [`EmbreeScene`] where 16-wide packets do not
//! serve (a child module of the Embree wrapper, whose `unsafe` rules it
//! follows): [`STREAM`] rays per call from a stack buffer, the analytic
//! spheres tested beside each chunk, rejected rays passed as [`EMPTY_RAY`].

use std::mem::MaybeUninit;

use super::*;

/// Rays per `rtcIntersect1M` / `rtcOccluded1M` call: the stream buffer lives
/// on the stack (64 x 80 bytes), so batches allocate nothing.
const STREAM: usize = 64;

/// `intersect_stream_with`'s place of a ray the box test culled (no place
/// in Embree's buffer; `STREAM` fits in a byte below it).
const CULLED: u8 = u8::MAX;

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

    /// `rtcIntersect1M` with context `flags`. Each ray Embree is given is
    /// written whole into the stack buffer (which is not initialised per
    /// call: only the rays the box test keeps are written, packed at its
    /// front, and only those are passed or read back); misses convert to
    /// `None` without reading the rest of the hit. `UNIT`: normalise `ng` (else Embree's raw
    /// normal, for [`Accel::intersect_batch_raw_ng`]).
    pub(super) fn intersect_stream_with<const UNIT: bool>(
        &self,
        rays: &[Ray],
        hits: &mut [Option<Hit>],
        flags: sys::RTCIntersectContextFlags,
    ) {
        /// The body, without the spheres' code where there are none and
        /// without the box test (`cull`) where there is no box.
        #[inline(always)]
        fn with<const UNIT: bool, const SPHERES: bool, const CULL: bool>(
            this: &EmbreeScene,
            rays: &[Ray],
            hits: &mut [Option<Hit>],
            flags: sys::RTCIntersectContextFlags,
        ) {
            assert_eq!(rays.len(), hits.len());
            let mut ctx = this.ctx;
            ctx.flags = flags;
            // Not initialised as a whole per call (64 x 80 bytes, ~55
            // instructions a photon on the Cornell box's 20-ray calls):
            // each ray written is a whole `RTCRayHit`, and only the first
            // `n` written are passed to Embree or read back.
            let mut buf = [const { MaybeUninit::<sys::RTCRayHit>::uninit() }; STREAM];
            let mut spheres = [None; STREAM];
            // Ray `i`'s place in `buf`: the rays the box test keeps are
            // packed at its front, in order (Embree's answers do not
            // depend on which rays share its packets: triangles alone).
            let mut at = [CULLED; STREAM];
            let mut invalid = 0;
            for (rs, hs) in rays.chunks(STREAM).zip(hits.chunks_mut(STREAM)) {
                let mut all_valid = true;
                let mut n = 0;
                for ((r, s), a) in rs.iter().zip(&mut spheres).zip(&mut at) {
                    all_valid &= ray_is_valid(r);
                    // The analytic spheres first, as in `intersect`.
                    *s = if SPHERES {
                        this.spheres.closest(r)
                    } else {
                        None
                    };
                    let tfar = s.map_or(r.tmax, |(t, _)| t);
                    if CULL && this.cull.is_some_and(|c| c.misses(r, tfar)) {
                        *a = CULLED;
                        continue;
                    }
                    buf[n].write(sys::RTCRayHit {
                        ray: sys::RTCRay {
                            tfar,
                            ..EmbreeScene::to_rtc_ray(r)
                        },
                        hit: EmbreeScene::empty_hit(),
                    });
                    *a = n as u8;
                    n += 1;
                }
                if !all_valid {
                    invalid += patch_invalid(rs, &mut spheres, |i| {
                        if at[i] != CULLED {
                            // SAFETY: a place `at` holds (not CULLED) is
                            // below `n`: written in the loop above.
                            let b = unsafe { buf[at[i] as usize].assume_init_mut() };
                            set_rtc_ray(&mut b.ray, &EMPTY_RAY);
                        }
                    });
                }
                if n > 0 {
                    // SAFETY: the scene is committed; `buf` holds `n` (at
                    // most STREAM) initialised (its first `n`, written
                    // above), 16-byte-aligned RTCRayHit structures at a
                    // stride of their size (MaybeUninit has its type's
                    // layout), exclusively borrowed for the call, as is the
                    // context copy.
                    unsafe {
                        sys::rtcIntersect1M(
                            this.scene,
                            &mut ctx,
                            buf.as_mut_ptr().cast::<sys::RTCRayHit>(),
                            n as u32,
                            std::mem::size_of::<sys::RTCRayHit>(),
                        )
                    };
                }
                for (((h, &a), r), s) in hs.iter_mut().zip(&at).zip(rs).zip(&spheres) {
                    // A culled ray misses Embree's triangles; a rejected
                    // ray's lane is the empty ray's: no Embree hit, and no
                    // sphere (none lies on an empty segment).
                    // SAFETY: a place that is not CULLED is below `n`,
                    // written above (and answered in by Embree).
                    let b = (a != CULLED).then(|| unsafe { buf[a as usize].assume_init_ref() });
                    *h = match b {
                        Some(b) if b.hit.geomID != INVALID_ID => Some(this.to_hit::<UNIT>(
                            b.ray.tfar,
                            Vec3::new(b.hit.Ng_x, b.hit.Ng_y, b.hit.Ng_z),
                            b.hit.u,
                            b.hit.v,
                            b.hit.geomID,
                            b.hit.primID,
                            b.hit.instID[0],
                        )),
                        _ => {
                            if SPHERES {
                                s.map(|s| this.spheres.hit::<UNIT>(r, s))
                            } else {
                                None
                            }
                        }
                    };
                }
            }
            this.count_invalid(invalid);
        }
        match (self.spheres.is_empty(), self.cull.is_some()) {
            (true, false) => with::<UNIT, false, false>(self, rays, hits, flags),
            (true, true) => with::<UNIT, false, true>(self, rays, hits, flags),
            (false, false) => with::<UNIT, true, false>(self, rays, hits, flags),
            (false, true) => with::<UNIT, true, true>(self, rays, hits, flags),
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
