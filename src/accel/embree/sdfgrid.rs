//! Mitsuba's `sdfgrid` as Embree user geometry: one primitive per occupied
//! voxel, whose callbacks call the same
//! [`SdfGrid::intersect`](crate::scene::shapes::sdfgrid::SdfGrid::intersect)
//! as the Rust BVH (Mitsuba 3 registers its SDF grid with Embree alike).

use std::os::raw::c_void;
use std::sync::Arc;

use super::W_TFAR;
use super::{lane, read_ray, rtc_bounds, sys, write_hit, EmbreeError, EmbreeScene};
use crate::scene::shapes::sdfgrid::SdfGrid;

impl EmbreeScene {
    /// An SDF grid as user geometry of `voxel_count` primitives.
    pub(super) fn new_sdfgrid(
        &mut self,
        g: &Arc<SdfGrid>,
    ) -> Result<sys::RTCGeometry, EmbreeError> {
        let ptr = Arc::as_ptr(g) as *mut c_void;
        self.sdfgrids.push(g.clone());
        // SAFETY: the device is live; `ptr` points to the SdfGrid of an Arc
        // kept in `self.sdfgrids` until after every scene is released (the
        // field is dropped after `Drop::drop` releases them), and is only
        // read by the callbacks below.
        unsafe {
            let geom = sys::rtcNewGeometry(self.device.raw, sys::RTC_GEOMETRY_TYPE_USER);
            if geom.is_null() {
                self.device.check("rtcNewGeometry(user)")?;
                return Err(EmbreeError("rtcNewGeometry returned null".into()));
            }
            sys::rtcSetGeometryUserPrimitiveCount(geom, g.voxel_count() as u32);
            sys::rtcSetGeometryUserData(geom, ptr);
            sys::rtcSetGeometryBoundsFunction(geom, Some(sdf_bounds), std::ptr::null_mut());
            sys::rtcSetGeometryIntersectFunction(geom, Some(sdf_intersect));
            sys::rtcSetGeometryOccludedFunction(geom, Some(sdf_occluded));
            sys::rtcCommitGeometry(geom);
            if let Err(e) = self.device.check("rtcCommitGeometry(sdfgrid)") {
                sys::rtcReleaseGeometry(geom);
                return Err(e);
            }
            Ok(geom)
        }
    }
}

unsafe extern "C" fn sdf_bounds(args: *const sys::RTCBoundsFunctionArguments) {
    // SAFETY: Embree passes valid arguments whose user pointer is the
    // SdfGrid set in `new_sdfgrid`, a `primID` below the primitive count set
    // there (so a valid voxel), and a writable `bounds_o`.
    unsafe {
        let a = &*args;
        let g = &*(a.geometryUserPtr as *const SdfGrid);
        let b = g.voxel_bounds(a.primID as usize);
        *a.bounds_o = rtc_bounds(&b);
    }
}

unsafe extern "C" fn sdf_intersect(args: *const sys::RTCIntersectFunctionNArguments) {
    // SAFETY: Embree passes `N` lanes of a live RTCRayHitN, a valid mask of
    // `N` entries, its context and our user pointer (see `sdf_bounds`).
    unsafe {
        let a = &*args;
        let g = &*(a.geometryUserPtr as *const SdfGrid);
        let n = a.N as usize;
        let base = a.rayhit as *mut u32;
        let inst = (*a.context).instID[0];
        for i in 0..n {
            if *a.valid.add(i) == 0 {
                continue;
            }
            let (o, d, tnear, tfar) = read_ray(base, n, i);
            if let Some(t) = g.intersect(a.primID, o, d, tnear, tfar) {
                let ng = g.geometric_normal(a.primID, o + d * t);
                write_hit(base, n, i, t, ng, (a.primID, a.geomID, inst));
            }
        }
    }
}

unsafe extern "C" fn sdf_occluded(args: *const sys::RTCOccludedFunctionNArguments) {
    // SAFETY: as in `sdf_intersect`, for an RTCRayN.
    unsafe {
        let a = &*args;
        let g = &*(a.geometryUserPtr as *const SdfGrid);
        let n = a.N as usize;
        let base = a.ray as *mut u32;
        for i in 0..n {
            if *a.valid.add(i) == 0 {
                continue;
            }
            let (o, d, tnear, tfar) = read_ray(base, n, i);
            if g.intersect(a.primID, o, d, tnear, tfar).is_some() {
                *lane(base, n, W_TFAR, i) = f32::NEG_INFINITY.to_bits();
            }
        }
    }
}
