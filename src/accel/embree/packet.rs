//! Embree's packet entry points (`rtcIntersect4/8/16`, `rtcOccluded4/8/16`)
//! behind the batch methods of [`EmbreeScene`] (a child module of the Embree
//! wrapper, whose `unsafe` rules it follows), and the test of whether
//! Embree runs its AVX-512 kernels, where 16-wide packets beat the `1M`
//! streams (BENCHMARKS.md, "Embree's entry points on an AVX-512 machine").

use super::*;

/// Whether Embree runs its AVX-512 kernels on a device made with `config`:
/// the CPU has the five extensions of Embree's `AVX512` target (F, CD, DQ,
/// BW, VL, besides AVX2) and `config` does not pin another ISA. There the
/// batch entry points use `rtcIntersect16` / `rtcOccluded16`, faster than
/// the `1M` streams on the wavefront's batches; elsewhere (AVX2 kernels,
/// where 8-wide packets measured slower than the streams) the streams
/// (BENCHMARKS.md, "Embree's entry points on an AVX-512 machine").
pub fn embree_runs_avx512(config: &str) -> bool {
    let pinned = config
        .split(',')
        .filter_map(|kv| kv.trim().strip_prefix("isa="))
        .next_back();
    if pinned.is_some_and(|isa| isa.trim() != "avx512") {
        return false;
    }
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512cd")
            && std::arch::is_x86_feature_detected!("avx512dq")
            && std::arch::is_x86_feature_detected!("avx512bw")
            && std::arch::is_x86_feature_detected!("avx512vl")
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Whether Embree runs its AVX2 kernels, or wider, on a device made with
/// `config`: the CPU has AVX2 and `config` pins no ISA below it
/// (`sse2`, `sse4.2`, `avx`). There a `1M` stream of more than one ray is
/// traced as Embree's 8-wide packets (16-wide with AVX-512), which the
/// photon wavefront measured faster than one ray at a time on an AVX2 host
/// without AVX-512 (BENCHMARKS.md, photon17's section).
pub fn embree_runs_avx2(config: &str) -> bool {
    let pinned = config
        .split(',')
        .filter_map(|kv| kv.trim().strip_prefix("isa="))
        .next_back();
    if pinned.is_some_and(|isa| !matches!(isa.trim(), "avx2" | "avx512")) {
        return false;
    }
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Lane masks aligned to their packet's width, as `rtcIntersect4/8/16`
/// require (an aligned vector load inside libembree3; pitfall 2 of the
/// Embree notes).
#[repr(C, align(16))]
struct Valid4([i32; 4]);
/// See [`Valid4`].
#[repr(C, align(32))]
struct Valid8([i32; 8]);
/// See [`Valid4`].
#[repr(C, align(64))]
struct Valid16([i32; 16]);

/// Lane `$i` of the packet rays `$r` set to [`EMPTY_RAY`] (for a rejected
/// ray, out of the valid mask).
macro_rules! empty_lane {
    ($r:expr, $i:expr) => {{
        let (r, i) = (&mut $r, $i);
        r.org_x[i] = EMPTY_RAY.o.x;
        r.org_y[i] = EMPTY_RAY.o.y;
        r.org_z[i] = EMPTY_RAY.o.z;
        r.dir_x[i] = EMPTY_RAY.d.x;
        r.dir_y[i] = EMPTY_RAY.d.y;
        r.dir_z[i] = EMPTY_RAY.d.z;
        r.tnear[i] = EMPTY_RAY.tmin;
        r.tfar[i] = EMPTY_RAY.tmax;
    }};
}

/// `intersect_packetsN` / `occluded_packetsN` over Embree's `N`-wide packet
/// entry points: rays taken `N` at a time into bindgen's aligned packet
/// structure, the last packet partly filled under its valid mask.
macro_rules! packet_entry_points {
    ($n:literal, $valid:ident, $rayhit:ident, $ray:ident, $isect:ident, $occ:ident,
     $fi:ident, $fiw:ident, $fo:ident) => {
        impl EmbreeScene {
            #[doc = concat!("[`Accel::intersect_batch`] through `", stringify!($isect),
                                "` (", stringify!($n), "-wide packets, an aligned valid mask).")]
            pub fn $fi(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
                self.$fiw::<true>(rays, hits)
            }

            /// The packets; `UNIT` as in `to_hit`.
            pub(super) fn $fiw<const UNIT: bool>(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
                /// The body, without the spheres' code where there are none.
                #[inline(always)]
                fn with<const UNIT: bool, const SPHERES: bool>(
                    this: &EmbreeScene,
                    rays: &[Ray],
                    hits: &mut [Option<Hit>],
                ) {
                    assert_eq!(rays.len(), hits.len());
                    let mut ctx = this.ctx;
                    let mut spheres = [None; $n];
                    let mut invalid = 0;
                    // One packet for the whole batch: zeroed once, every
                    // lane's mask set once (Embree does not write it); per
                    // packet only what Embree reads or answers in is
                    // written. Lanes past the last packet's rays keep the
                    // previous packet's rays (valid ones, or the empty
                    // ray) outside the valid mask.
                    // SAFETY: the packet is plain old data (floats and
                    // integers), so the all-zero bit pattern is a valid value.
                    let mut p: sys::$rayhit = unsafe { std::mem::zeroed() };
                    p.ray.mask = [u32::MAX; $n];
                    for (rs, hs) in rays.chunks($n).zip(hits.chunks_mut($n)) {
                        let len = rs.len();
                        let mut valid = $valid([0; $n]);
                        for (i, r) in rs.iter().enumerate() {
                            // The analytic spheres first, as in `intersect`.
                            spheres[i] = if SPHERES { this.spheres.closest(r) } else { None };
                            valid.0[i] = -1;
                            p.ray.org_x[i] = r.o.x;
                            p.ray.org_y[i] = r.o.y;
                            p.ray.org_z[i] = r.o.z;
                            p.ray.dir_x[i] = r.d.x;
                            p.ray.dir_y[i] = r.d.y;
                            p.ray.dir_z[i] = r.d.z;
                            p.ray.tnear[i] = r.tmin;
                            p.ray.tfar[i] = r.tmax;
                        }
                        // `ray_is_valid` on the filled lanes (the rays' own
                        // `tmax`, before the spheres cut it).
                        let all_valid = lanes_are_valid(
                            [&p.ray.org_x, &p.ray.org_y, &p.ray.org_z],
                            [&p.ray.dir_x, &p.ray.dir_y, &p.ray.dir_z],
                            &p.ray.tnear,
                            &p.ray.tfar,
                            len,
                        );
                        if SPHERES {
                            for (t, s) in p.ray.tfar.iter_mut().zip(&spheres).take(len) {
                                if let Some((ts, _)) = s {
                                    *t = *ts;
                                }
                            }
                        }
                        p.hit.geomID = [INVALID_ID; $n];
                        p.hit.instID[0] = [INVALID_ID; $n];
                        // A rejected ray leaves the valid mask (its lane the
                        // empty ray's): a miss, which Embree never sees.
                        if !all_valid {
                            invalid += patch_invalid(rs, &mut spheres, |i| {
                                valid.0[i] = 0;
                                empty_lane!(p.ray, i);
                            });
                        }
                        if all_valid || valid.0.iter().any(|&v| v != 0) {
                            // SAFETY: `valid` is aligned to the packet width and
                            // marks only the lanes filled with valid rays; `p` is
                            // bindgen's aligned packet, exclusively borrowed, as
                            // is the context copy.
                            unsafe { sys::$isect(valid.0.as_ptr(), this.scene, &mut ctx, &mut p) };
                        }
                        for (i, (h, r)) in hs.iter_mut().zip(rs).enumerate() {
                            *h = if p.hit.geomID[i] == INVALID_ID {
                                if SPHERES {
                                    spheres[i].map(|s| this.spheres.hit::<UNIT>(r, s))
                                } else {
                                    None
                                }
                            } else {
                                Some(this.to_hit::<UNIT>(
                                    p.ray.tfar[i],
                                    Vec3::new(p.hit.Ng_x[i], p.hit.Ng_y[i], p.hit.Ng_z[i]),
                                    p.hit.u[i],
                                    p.hit.v[i],
                                    p.hit.geomID[i],
                                    p.hit.primID[i],
                                    p.hit.instID[0][i],
                                ))
                            };
                        }
                    }
                    this.count_invalid(invalid);
                }
                if self.spheres.is_empty() {
                    with::<UNIT, false>(self, rays, hits)
                } else {
                    with::<UNIT, true>(self, rays, hits)
                }
            }

            #[doc = concat!("[`Accel::occluded_batch`] through `", stringify!($occ), "`.")]
            pub fn $fo(&self, rays: &[Ray], out: &mut [bool]) {
                /// The body, without the spheres' code where there are none.
                #[inline(always)]
                fn with<const SPHERES: bool>(this: &EmbreeScene, rays: &[Ray], out: &mut [bool]) {
                    assert_eq!(rays.len(), out.len());
                    let mut ctx = this.ctx;
                    let mut invalid = 0;
                    // One packet for the batch, its masks set once, as in
                    // the closest-hit packets.
                    // SAFETY: plain old data; all-zero is a valid value.
                    let mut p: sys::$ray = unsafe { std::mem::zeroed() };
                    p.mask = [u32::MAX; $n];
                    for (rs, os) in rays.chunks($n).zip(out.chunks_mut($n)) {
                        let len = rs.len();
                        let mut valid = $valid([0; $n]);
                        for (i, r) in rs.iter().enumerate() {
                            valid.0[i] = -1;
                            p.org_x[i] = r.o.x;
                            p.org_y[i] = r.o.y;
                            p.org_z[i] = r.o.z;
                            p.dir_x[i] = r.d.x;
                            p.dir_y[i] = r.d.y;
                            p.dir_z[i] = r.d.z;
                            p.tnear[i] = r.tmin;
                            p.tfar[i] = r.tmax;
                        }
                        let all_valid = lanes_are_valid(
                            [&p.org_x, &p.org_y, &p.org_z],
                            [&p.dir_x, &p.dir_y, &p.dir_z],
                            &p.tnear,
                            &p.tfar,
                            len,
                        );
                        // A ray an analytic sphere blocks is answered
                        // (tfar = -inf, as Embree marks a hit) and left out
                        // of the packet's valid mask.
                        if SPHERES {
                            for (i, r) in rs.iter().enumerate() {
                                if this.spheres.occluded(r) {
                                    p.tfar[i] = f32::NEG_INFINITY;
                                    valid.0[i] = 0;
                                }
                            }
                        }
                        // A rejected ray leaves the valid mask with the
                        // empty ray's tfar = 0: not occluded.
                        if !all_valid {
                            invalid += patch_invalid(rs, &mut [(); 0], |i| {
                                valid.0[i] = 0;
                                empty_lane!(p, i);
                            });
                        }
                        if valid.0.iter().any(|&v| v != 0) {
                            // SAFETY: as in the closest-hit packets; a hit sets
                            // the lane's tfar to -inf.
                            unsafe { sys::$occ(valid.0.as_ptr(), this.scene, &mut ctx, &mut p) };
                        }
                        for (o, t) in os.iter_mut().zip(&p.tfar) {
                            *o = *t == f32::NEG_INFINITY;
                        }
                    }
                    this.count_invalid(invalid);
                }
                if self.spheres.is_empty() {
                    with::<false>(self, rays, out)
                } else {
                    with::<true>(self, rays, out)
                }
            }
        }
    };
}

packet_entry_points!(
    4,
    Valid4,
    RTCRayHit4,
    RTCRay4,
    rtcIntersect4,
    rtcOccluded4,
    intersect_packets4,
    intersect_packets4_with,
    occluded_packets4
);
packet_entry_points!(
    8,
    Valid8,
    RTCRayHit8,
    RTCRay8,
    rtcIntersect8,
    rtcOccluded8,
    intersect_packets8,
    intersect_packets8_with,
    occluded_packets8
);
packet_entry_points!(
    16,
    Valid16,
    RTCRayHit16,
    RTCRay16,
    rtcIntersect16,
    rtcOccluded16,
    intersect_packets16,
    intersect_packets16_with,
    occluded_packets16
);
