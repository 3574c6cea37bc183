//! Curve shapes as Embree 3 round curves (a child module of the Embree
//! wrapper, whose `unsafe` rules it follows): what Mitsuba 3's
//! `scene_embree.inl` registers, `RTC_GEOMETRY_TYPE_ROUND_LINEAR_CURVE` or
//! `RTC_GEOMETRY_TYPE_ROUND_BSPLINE_CURVE` over a `FLOAT4` buffer of the
//! control points (world position, radius) and a `UINT` buffer of each
//! segment's first control point. Embree reports a hit's curve parameter
//! in `u` and its segment in `primID`, which the crate keeps as a mesh
//! hit's (`Kind::Mesh`); `crate::scene::curve` computes the rest.
//!
//! Embree 3.13 reports the inside (back face) of a round curve to a ray
//! that starts in it (measured: rays from random points, `Ng . d > 0`);
//! Mitsuba drops such a hit afterwards (`cull_backface`). An intersection
//! and occlusion filter here rejects it so that Embree goes on to the next
//! hit, as the Rust BVH's curve test does (only the outside is hit).

use super::{sys, EmbreeError, EmbreeScene, W_DIR};
use crate::scene::curve::{CurveBasis, Curves};

impl EmbreeScene {
    /// A committed round-curve geometry holding `c`'s segments.
    pub(super) fn new_curves(&self, c: &Curves) -> Result<sys::RTCGeometry, EmbreeError> {
        let dev = self.device.raw;
        let kind = match c.basis {
            CurveBasis::Linear => sys::RTC_GEOMETRY_TYPE_ROUND_LINEAR_CURVE,
            CurveBasis::BSpline => sys::RTC_GEOMETRY_TYPE_ROUND_BSPLINE_CURVE,
        };
        // SAFETY: the device is live. rtcSetNewGeometryBuffer returns a buffer
        // of exactly `count * stride` bytes, which we fill completely through
        // correctly typed slices of that length before committing; null
        // pointers are checked; the geometry is released on every error path.
        unsafe {
            let geom = sys::rtcNewGeometry(dev, kind);
            if geom.is_null() {
                self.device.check("rtcNewGeometry(curve)")?;
                return Err(EmbreeError("rtcNewGeometry returned null".into()));
            }
            let vb = sys::rtcSetNewGeometryBuffer(
                geom,
                sys::RTC_BUFFER_TYPE_VERTEX,
                0,
                sys::RTC_FORMAT_FLOAT4,
                16,
                c.points.len(),
            ) as *mut f32;
            let ib = sys::rtcSetNewGeometryBuffer(
                geom,
                sys::RTC_BUFFER_TYPE_INDEX,
                0,
                sys::RTC_FORMAT_UINT,
                4,
                c.segments.len(),
            ) as *mut u32;
            if let Err(e) = self.device.check("allocating curve buffers") {
                sys::rtcReleaseGeometry(geom);
                return Err(e);
            }
            if (!c.points.is_empty() && vb.is_null()) || (!c.segments.is_empty() && ib.is_null()) {
                sys::rtcReleaseGeometry(geom);
                return Err(EmbreeError("rtcSetNewGeometryBuffer returned null".into()));
            }
            if !c.points.is_empty() {
                let v = std::slice::from_raw_parts_mut(vb, c.points.len() * 4);
                for (dst, p) in v.chunks_exact_mut(4).zip(&c.points) {
                    dst.copy_from_slice(&p.to_array());
                }
            }
            if !c.segments.is_empty() {
                std::slice::from_raw_parts_mut(ib, c.segments.len()).copy_from_slice(&c.segments);
            }
            sys::rtcSetGeometryIntersectFilterFunction(geom, Some(cull_back_faces));
            sys::rtcSetGeometryOccludedFilterFunction(geom, Some(cull_back_faces));
            sys::rtcCommitGeometry(geom);
            if let Err(e) = self.device.check("rtcCommitGeometry(curve)") {
                sys::rtcReleaseGeometry(geom);
                return Err(e);
            }
            Ok(geom)
        }
    }
}

/// Embree filter: reject the lanes whose hit faces along the ray
/// (`Ng . d > 0`, the curve's inside).
///
/// # Safety
///
/// Called by Embree with `args` pointing to live arguments of `N` lanes:
/// `valid` holds `N` ints, `ray` an `RTCRayN` and `hit` an `RTCHitN` of
/// width `N` (structures of arrays of 4-byte words, see `lane` in the
/// parent module).
unsafe extern "C" fn cull_back_faces(args: *const sys::RTCFilterFunctionNArguments) {
    // SAFETY: see the function's contract; only lanes below N are touched.
    unsafe {
        let a = &*args;
        let n = a.N as usize;
        let ray = a.ray as *const u32;
        let hit = a.hit as *const u32;
        for i in 0..n {
            let valid = a.valid.add(i);
            if *valid == 0 {
                continue;
            }
            let f = |base: *const u32, field: usize| f32::from_bits(*base.add(field * n + i));
            let dot = f(ray, W_DIR) * f(hit, 0)
                + f(ray, W_DIR + 1) * f(hit, 1)
                + f(ray, W_DIR + 2) * f(hit, 2);
            if dot > 0.0 {
                *valid = 0;
            }
        }
    }
}
