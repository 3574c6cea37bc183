//! Intel Embree 3 behind the [`Accel`] interface: a safe RAII wrapper around
//! the device, the scene and its geometries.
//!
//! This is the only module with `unsafe` code. The bindings come from bindgen
//! (`build.rs`); `rtcInitIntersectContext`, an inline function that
//! libembree3 does not export, is reached through the C shim in `ffi/`.
//! Pitfalls handled here (see `shared/notes/embree3-ffi.md`): ray masks are
//! compiled in, so every ray carries `mask = u32::MAX`; `geomID`/`instID` start
//! as `RTC_INVALID_GEOMETRY_ID`; packet `valid` masks are 64-byte aligned; `Ng`
//! comes back unnormalised and is normalised (and its sign matched to the
//! crate's convention) before it leaves this module.
//!
//! Cylinders are Embree user geometry whose callbacks call the same
//! [`Cylinder::intersect`] as the Rust BVH. Instances are
//! `RTC_GEOMETRY_TYPE_INSTANCE` geometries over one child scene per group
//! shape (shared by every instance of it, keyed by the [`Arc`] of its
//! geometry); Embree reports their hits in the child's space (`geomID` 0 of
//! the child, `instID[0]` the instance), and this module maps them back to
//! the instance's shape index and a world-space normal.

#[allow(
    non_upper_case_globals,
    non_camel_case_types,
    non_snake_case,
    dead_code,
    clippy::all,
    clippy::pedantic
)]
mod sys {
    include!(concat!(env!("OUT_DIR"), "/embree_bindings.rs"));
}

use std::collections::HashMap;
use std::ffi::CStr;
use std::os::raw::{c_char, c_void};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use glam::{Mat3A, Vec3, Vec3A};

use super::sphere::SphereSet;
use super::{lanes_are_valid, ray_is_valid, Accel};
use crate::geometry::{Hit, Ray};
use crate::scene::cylinder::Cylinder;
use crate::scene::Geometry;

mod cull;
mod curve;
mod packet;
mod sdfgrid;
mod stream;
pub use packet::{embree_runs_avx2, embree_runs_avx512};

/// `RTC_INVALID_GEOMETRY_ID` is a cast macro bindgen does not emit.
const INVALID_ID: u32 = u32::MAX;

/// An Embree device error, with Embree's own message.
#[derive(Debug, Clone, PartialEq)]
pub struct EmbreeError(pub String);

impl std::fmt::Display for EmbreeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Embree: {}", self.0)
    }
}

impl std::error::Error for EmbreeError {}

/// Messages reported through the device error callback.
struct ErrorLog {
    messages: Mutex<Vec<String>>,
}

/// Device error callback: records Embree's message. Called by Embree on the
/// thread of the failing API call.
unsafe extern "C" fn record_error(user: *mut c_void, code: sys::RTCError, msg: *const c_char) {
    // SAFETY: `user` is the `ErrorLog` boxed in `Device::new`, which outlives
    // the device (it is dropped after `rtcReleaseDevice`). `msg` is null or a
    // NUL-terminated string owned by Embree for the duration of the call.
    let log = unsafe { &*(user as *const ErrorLog) };
    let text = if msg.is_null() {
        String::from("(no message)")
    } else {
        unsafe { CStr::from_ptr(msg) }
            .to_string_lossy()
            .into_owned()
    };
    if let Ok(mut m) = log.messages.lock() {
        m.push(format!("error code {code}: {text}"));
    }
}

/// An Embree device; released on drop.
struct Device {
    raw: sys::RTCDevice,
    errors: Box<ErrorLog>,
}

impl Device {
    /// A device with Embree's configuration string `config` (empty: the
    /// default, which picks the widest ISA the CPU has).
    fn new(config: &str) -> Result<Device, EmbreeError> {
        let cfg = std::ffi::CString::new(config)
            .map_err(|_| EmbreeError("device config contains a NUL byte".to_string()))?;
        // SAFETY: a null config string asks for the default configuration;
        // otherwise `cfg` is a NUL-terminated string alive for the call.
        let raw = unsafe {
            sys::rtcNewDevice(if config.is_empty() {
                std::ptr::null()
            } else {
                cfg.as_ptr()
            })
        };
        if raw.is_null() {
            // SAFETY: with a null device, rtcGetDeviceError reports the error
            // of the last rtcNewDevice on this thread.
            let code = unsafe { sys::rtcGetDeviceError(std::ptr::null_mut()) };
            return Err(EmbreeError(format!(
                "rtcNewDevice failed (error code {code})"
            )));
        }
        let errors = Box::new(ErrorLog {
            messages: Mutex::new(Vec::new()),
        });
        // SAFETY: `raw` is a live device; the user pointer stays valid until
        // the device is released in `drop` (the box is dropped after it).
        unsafe {
            sys::rtcSetDeviceErrorFunction(
                raw,
                Some(record_error),
                &*errors as *const ErrorLog as *mut c_void,
            );
        }
        Ok(Device { raw, errors })
    }

    /// The errors reported since the last call, as one `Err`.
    fn check(&self, what: &str) -> Result<(), EmbreeError> {
        let mut m = self
            .errors
            .messages
            .lock()
            .map_err(|_| EmbreeError("error log poisoned".to_string()))?;
        if m.is_empty() {
            Ok(())
        } else {
            let all = m.join("; ");
            m.clear();
            Err(EmbreeError(format!("{what}: {all}")))
        }
    }
}

impl Drop for Device {
    fn drop(&mut self) {
        // SAFETY: `raw` was created by rtcNewDevice and is released once;
        // scenes hold their own references, so they may outlive this handle.
        unsafe { sys::rtcReleaseDevice(self.raw) };
    }
}

/// What a geometry id of the top-level scene holds.
#[derive(Clone, Copy, Debug)]
enum Kind {
    /// A triangle mesh (its hits carry barycentrics and a triangle index).
    Mesh,
    /// An analytic sphere or cylinder (one primitive, no barycentrics).
    Analytic,
    /// An instance: the normal matrix (group space to world) and whether
    /// the group shape is a mesh.
    Instance { normal_matrix: Mat3A, mesh: bool },
}

/// Embree's BVH build quality (`RTCBuildQuality`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BuildQuality {
    /// `RTC_BUILD_QUALITY_LOW`: Embree's two-level build (one BVH per
    /// geometry, built at the geometry's own quality, Embree's default
    /// medium SAH, under a top-level BVH over them); the default here below
    /// [`LOW_QUALITY_MAX_PRIMITIVES`]: 1.2-1.4x the rays per second of
    /// `High` on the Cornell boxes (-11% instructions a `path` render under
    /// callgrind), the same on a 19k-triangle mesh, the same hits
    /// (BENCHMARKS.md, "Embree's entry points on an AVX-512 machine"); on
    /// a 1M-triangle mesh 9-15% slower for incoherent rays than `High`
    /// (BENCHMARKS.md, "Build quality low on one large mesh").
    Low = 0,
    /// `RTC_BUILD_QUALITY_MEDIUM`: Embree's SAH build over all triangles.
    Medium = 1,
    /// `RTC_BUILD_QUALITY_HIGH`: SAH with spatial splits over all triangles.
    High = 2,
}

/// Scenes of fewer primitives than this (triangles, spheres, curve
/// segments, instances counted by their group's) are built at
/// [`BuildQuality::Low`], larger ones at [`BuildQuality::High`]: low
/// measured 1.2-1.6x faster on scenes of tens of triangles and even on a
/// 19k-triangle mesh, 9-15% slower for incoherent rays on a
/// 1M-triangle one (BENCHMARKS.md, "Build quality low on one large mesh").
/// Between the two no scene was measured; 100k sits well below the mesh
/// where low lost.
pub const LOW_QUALITY_MAX_PRIMITIVES: usize = 100_000;

/// The build quality [`EmbreeScene::build_with`] gives a scene of `shapes`
/// ([`LOW_QUALITY_MAX_PRIMITIVES`]).
pub fn default_quality(shapes: &[&Geometry]) -> BuildQuality {
    let prims: usize = shapes.iter().map(|g| g.primitive_count()).sum();
    if prims < LOW_QUALITY_MAX_PRIMITIVES {
        BuildQuality::Low
    } else {
        BuildQuality::High
    }
}

/// Scenes with at least one and at most this many top-level spheres test
/// them analytically ([`SphereSet`], every query: one ray, packets,
/// streams, occlusion) beside an Embree scene of the other shapes (meshes,
/// curves, cylinders, instances: spheres inside instances stay in Embree);
/// larger counts go to
/// Embree's `RTC_GEOMETRY_TYPE_SPHERE_POINT`, whose own BVH over the points
/// costs ~250 instructions a ray on the glass box's two spheres
/// (BENCHMARKS.md, "Analytic spheres beside Embree's triangles", measures
/// the crossing point).
pub const ANALYTIC_SPHERES_MAX: usize = 16;

/// How an [`EmbreeScene`] is built: the device configuration string
/// (Embree's `rtcNewDevice`, e.g. `isa=avx2`, `verbose=1`), the BVH build
/// quality, the scene flags `RTC_SCENE_FLAG_ROBUST` and
/// `RTC_SCENE_FLAG_COMPACT`, and the most top-level spheres tested
/// analytically. The default: Embree's default device,
/// [`BuildQuality::Low`], neither flag, [`ANALYTIC_SPHERES_MAX`]
/// ([`EmbreeScene::build`] takes the quality from [`default_quality`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EmbreeTuning {
    /// `rtcNewDevice`'s configuration string; empty for the default.
    pub device_config: String,
    /// The build quality of the top-level scene and of every child scene.
    pub quality: BuildQuality,
    /// `RTC_SCENE_FLAG_ROBUST` (no accuracy-reducing shortcuts).
    pub robust: bool,
    /// `RTC_SCENE_FLAG_COMPACT` (a smaller BVH, maybe slower to traverse).
    pub compact: bool,
    /// Top-level spheres are tested analytically ([`SphereSet`]) when
    /// there are at least one and at most this many; 0: always Embree's.
    pub analytic_spheres_max: usize,
    /// Test a box of the triangles before Embree where it holds triangle
    /// meshes alone (`cull`'s notes; the same answers either way, tested).
    pub cull: bool,
}

impl Default for EmbreeTuning {
    fn default() -> Self {
        EmbreeTuning {
            device_config: String::new(),
            quality: BuildQuality::Low,
            robust: false,
            compact: false,
            analytic_spheres_max: ANALYTIC_SPHERES_MAX,
            cull: true,
        }
    }
}

/// A committed Embree scene over the crate's shapes: one Embree geometry per
/// shape, attached in order, so Embree's geomID is the shape index.
pub struct EmbreeScene {
    scene: sys::RTCScene,
    /// Per geometry id.
    kinds: Vec<Kind>,
    /// Child scenes of instances (one per group shape), released after the
    /// top-level scene.
    child_scenes: Vec<sys::RTCScene>,
    /// The cylinders user geometries point to; they must outlive the scenes.
    /// Boxed so that their addresses stay put while the vector grows.
    #[allow(clippy::vec_box)]
    cylinders: Vec<Box<Cylinder>>,
    /// The SDF grids user geometries point to (as `cylinders`).
    sdfgrids: Vec<Arc<crate::scene::shapes::sdfgrid::SdfGrid>>,
    /// An initialised intersect context (`rtcInitIntersectContext` through
    /// the shim, once, at build), copied onto the stack by every query:
    /// Embree writes the instance stack of its copy during traversal, so
    /// queries cannot share one, and copying 24 bytes is cheaper than the
    /// call into the shim per ray.
    ctx: sys::RTCIntersectContext,
    /// The flags every scene of this one (top level and children) is
    /// built with: `RTC_SCENE_FLAG_NONE` or `RTC_SCENE_FLAG_ROBUST`.
    flags: sys::RTCSceneFlags,
    /// The build quality of every scene of this one.
    quality: sys::RTCBuildQuality,
    /// Whether the batch entry points take Embree's 16-wide packets (see
    /// [`embree_runs_avx512`]).
    packets16: bool,
    /// Where Embree holds triangle meshes alone, the grown box of their
    /// vertices: a ray that surely misses it is not handed to Embree
    /// (`cull`'s notes); `None` elsewhere.
    cull: Option<cull::CullBox>,
    /// Whether Embree's streams run its AVX2 kernels or wider
    /// ([`embree_runs_avx2`]): 8-wide packets inside a `1M` stream.
    streams8: bool,
    /// Whether `occluded_batch` takes `rtcOccluded16`: `packets16` and
    /// every geometry Embree holds a triangle mesh or a curve (`Kind::Mesh`;
    /// curves answer right there, `tests/review10.rs`; spheres tested in
    /// `spheres` do not count). On the spheres of
    /// `scenes/sphereflake.xml` Embree 3.13.5's `rtcOccluded16` (AVX-512)
    /// reports 25 of 50,000 rays that hit nothing as occluded when they
    /// share a full packet with other rays (each alone, and through
    /// `rtcOccluded1M`, it answers right), so scenes with Embree spheres,
    /// cylinders or instances keep the stream for shadow rays.
    occluded16: bool,
    /// Whether every geometry Embree holds is a triangle mesh (spheres
    /// tested in `spheres` do not count): then the batch entry points give
    /// the one-ray bits ([`Accel::batches_are_one_ray_bits`]).
    triangles_only: bool,
    /// Whether every geometry Embree holds is a triangle mesh or a curve
    /// (`Kind::Mesh`; no instances, spheres tested in `spheres` aside):
    /// then a hit's shape index is Embree's `geomID` and its fields are
    /// Embree's as they come, and `to_hit` skips the lookup of its kind.
    meshes_only: bool,
    /// Rays [`ray_is_valid`] rejected, over every entry point
    /// ([`Accel::invalid_rays`]); added to only when a ray is rejected.
    invalid: AtomicU64,
    /// The top-level spheres tested analytically beside Embree's scene
    /// (empty unless there are at most `analytic_spheres_max`); their
    /// geometry ids are left unattached in Embree's scene.
    spheres: SphereSet,
    device: Device,
}

// SAFETY: after rtcCommitScene an Embree scene is immutable here and Embree
// documents rtcIntersect*/rtcOccluded* as thread-safe on a committed scene;
// the device's error log is behind a Mutex.
unsafe impl Send for EmbreeScene {}
unsafe impl Sync for EmbreeScene {}

impl EmbreeScene {
    /// Build and commit a scene over `shapes` (geometry id = index) with
    /// `RTC_SCENE_FLAG_NONE`, Mitsuba 3's default; see [`EmbreeScene::build_with`].
    pub fn build(shapes: &[&Geometry]) -> Result<EmbreeScene, EmbreeError> {
        Self::build_with(shapes, false)
    }

    /// Build and commit a scene over `shapes` (geometry id = index). Triangle
    /// meshes become `RTC_GEOMETRY_TYPE_TRIANGLE`, spheres
    /// `RTC_GEOMETRY_TYPE_SPHERE_POINT`. The scene and the child scenes of
    /// instances are built at [`default_quality`] and, as Mitsuba 3 does
    /// (`scene_embree.inl`, the scene property
    /// `embree_use_robust_intersections`), with `RTC_SCENE_FLAG_ROBUST` (no
    /// accuracy-reducing shortcuts) when `robust`, else `RTC_SCENE_FLAG_NONE`.
    pub fn build_with(shapes: &[&Geometry], robust: bool) -> Result<EmbreeScene, EmbreeError> {
        Self::build_tuned(
            shapes,
            &EmbreeTuning {
                robust,
                quality: default_quality(shapes),
                ..EmbreeTuning::default()
            },
        )
    }

    /// [`EmbreeScene::build_with`] with every setting of [`EmbreeTuning`]
    /// (for `examples/accel_study` to time them against each other).
    pub fn build_tuned(
        shapes: &[&Geometry],
        tuning: &EmbreeTuning,
    ) -> Result<EmbreeScene, EmbreeError> {
        let device = Device::new(&tuning.device_config)?;
        // SAFETY: `device.raw` is live; every handle created below is checked
        // for null and for device errors before use.
        let scene = unsafe { sys::rtcNewScene(device.raw) };
        if scene.is_null() {
            device.check("rtcNewScene")?;
            return Err(EmbreeError("rtcNewScene returned null".into()));
        }
        let mut out = EmbreeScene {
            scene,
            kinds: Vec::with_capacity(shapes.len()),
            child_scenes: Vec::new(),
            cylinders: Vec::new(),
            sdfgrids: Vec::new(),
            ctx: Self::context(),
            flags: if tuning.robust {
                sys::RTC_SCENE_FLAG_ROBUST
            } else {
                sys::RTC_SCENE_FLAG_NONE
            } | if tuning.compact {
                sys::RTC_SCENE_FLAG_COMPACT
            } else {
                sys::RTC_SCENE_FLAG_NONE
            },
            quality: tuning.quality as sys::RTCBuildQuality,
            packets16: embree_runs_avx512(&tuning.device_config),
            streams8: embree_runs_avx2(&tuning.device_config),
            cull: None,
            occluded16: false,
            triangles_only: false,
            meshes_only: false,
            invalid: AtomicU64::new(0),
            spheres: SphereSet::default(),
            device,
        };
        let sphere_count = shapes
            .iter()
            .filter(|g| matches!(g, Geometry::Sphere { .. }))
            .count();
        let analytic = sphere_count > 0 && sphere_count <= tuning.analytic_spheres_max;
        if analytic {
            out.spheres = SphereSet::new(shapes);
        }
        let mut embree_meshes_only = true;
        let mut triangles_only = true;
        // SAFETY: `scene` is a live scene of this device.
        unsafe {
            sys::rtcSetSceneFlags(scene, out.flags);
            sys::rtcSetSceneBuildQuality(scene, out.quality);
        }
        let mut children: HashMap<*const Geometry, sys::RTCScene> = HashMap::new();
        for (id, g) in shapes.iter().enumerate() {
            let geom = match g {
                Geometry::Instance(inst) => {
                    let key = Arc::as_ptr(&inst.child);
                    let child = match children.get(&key) {
                        Some(c) => *c,
                        None => {
                            let c = out.new_child_scene(&inst.child)?;
                            children.insert(key, c);
                            c
                        }
                    };
                    out.kinds.push(Kind::Instance {
                        normal_matrix: inst.to_object.matrix3.transpose(),
                        // An SDF grid's hit keeps its voxel as a mesh's
                        // keeps its triangle.
                        mesh: matches!(*inst.child, Geometry::Mesh(_) | Geometry::SdfGrid(_)),
                    });
                    out.new_instance(child, &inst.to_world)?
                }
                Geometry::Sphere { .. } if analytic => {
                    // Tested in `spheres`; the id stays free in Embree's
                    // scene, so its ids remain the shape indices.
                    out.kinds.push(Kind::Analytic);
                    continue;
                }
                other => {
                    // A curve hit keeps its segment and parameter as a
                    // mesh hit keeps its triangle and barycentrics.
                    out.kinds.push(
                        if matches!(
                            other,
                            Geometry::Mesh(_) | Geometry::Curves(_) | Geometry::SdfGrid(_)
                        ) {
                            Kind::Mesh
                        } else {
                            Kind::Analytic
                        },
                    );
                    out.new_leaf_geometry(other)?
                }
            };
            // An SDF grid keeps its voxel as `Kind::Mesh` does, but it is
            // user geometry: not a mesh for the packet entry points.
            embree_meshes_only &=
                matches!(out.kinds.last(), Some(Kind::Mesh)) && !matches!(g, Geometry::SdfGrid(_));
            triangles_only &= matches!(g, Geometry::Mesh(_));

            // SAFETY: `geom` is a live, committed geometry of this device;
            // attaching by id keeps geomID equal to the shape index, and the
            // scene holds its own reference, so ours is released right away.
            unsafe {
                sys::rtcAttachGeometryByID(scene, geom, id as u32);
                sys::rtcReleaseGeometry(geom);
            }
            out.device.check("attaching geometry")?;
        }
        out.occluded16 = out.packets16 && embree_meshes_only;
        out.triangles_only = triangles_only;
        if triangles_only && tuning.cull {
            out.cull = cull::CullBox::of_points(shapes.iter().flat_map(|g| match g {
                Geometry::Mesh(m) => &m.positions[..],
                _ => &[],
            }));
        }
        out.meshes_only = embree_meshes_only;
        // SAFETY: all geometries are committed and attached.
        unsafe { sys::rtcCommitScene(scene) };
        out.device.check("rtcCommitScene")?;
        Ok(out)
    }

    /// A mesh, sphere or cylinder geometry (committed, not attached).
    fn new_leaf_geometry(&mut self, g: &Geometry) -> Result<sys::RTCGeometry, EmbreeError> {
        match g {
            Geometry::Mesh(m) => self.new_triangles(&m.positions, &m.indices),
            Geometry::Sphere { center, radius } => self.new_sphere(*center, *radius),
            Geometry::Cylinder(c) => self.new_cylinder(c),
            Geometry::Curves(c) => self.new_curves(c),
            Geometry::SdfGrid(g) => self.new_sdfgrid(g),
            Geometry::Instance(_) => Err(EmbreeError(
                "nested instances are not supported".to_string(),
            )),
        }
    }

    /// A committed scene holding `g` alone (geometry id 0), for instances.
    fn new_child_scene(&mut self, g: &Geometry) -> Result<sys::RTCScene, EmbreeError> {
        // SAFETY: the device is live; the scene is checked for null, kept in
        // `child_scenes` (released in `drop`), and committed after its one
        // geometry is attached (our geometry reference is released once the
        // scene holds its own).
        unsafe {
            let scene = sys::rtcNewScene(self.device.raw);
            if scene.is_null() {
                self.device.check("rtcNewScene(child)")?;
                return Err(EmbreeError("rtcNewScene returned null".into()));
            }
            self.child_scenes.push(scene);
            sys::rtcSetSceneFlags(scene, self.flags);
            sys::rtcSetSceneBuildQuality(scene, self.quality);
            let geom = self.new_leaf_geometry(g)?;
            sys::rtcAttachGeometryByID(scene, geom, 0);
            sys::rtcReleaseGeometry(geom);
            sys::rtcCommitScene(scene);
            self.device.check("committing an instanced scene")?;
            Ok(scene)
        }
    }

    /// An instance of the committed `child` placed by `to_world`.
    fn new_instance(
        &self,
        child: sys::RTCScene,
        to_world: &glam::Affine3A,
    ) -> Result<sys::RTCGeometry, EmbreeError> {
        let m = to_world.matrix3;
        let t = to_world.translation;
        // Column-major 3 x 4: the three columns of the linear part, then the
        // translation.
        let xfm: [f32; 12] = [
            m.x_axis.x, m.x_axis.y, m.x_axis.z, m.y_axis.x, m.y_axis.y, m.y_axis.z, m.z_axis.x,
            m.z_axis.y, m.z_axis.z, t.x, t.y, t.z,
        ];
        // SAFETY: the device and `child` are live; Embree copies the 12
        // floats of `xfm` during the call; the geometry is checked for null
        // and errors before it is returned.
        unsafe {
            let geom = sys::rtcNewGeometry(self.device.raw, sys::RTC_GEOMETRY_TYPE_INSTANCE);
            if geom.is_null() {
                self.device.check("rtcNewGeometry(instance)")?;
                return Err(EmbreeError("rtcNewGeometry returned null".into()));
            }
            sys::rtcSetGeometryInstancedScene(geom, child);
            sys::rtcSetGeometryTimeStepCount(geom, 1);
            sys::rtcSetGeometryTransform(
                geom,
                0,
                sys::RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR,
                xfm.as_ptr() as *const c_void,
            );
            sys::rtcCommitGeometry(geom);
            if let Err(e) = self.device.check("rtcCommitGeometry(instance)") {
                sys::rtcReleaseGeometry(geom);
                return Err(e);
            }
            Ok(geom)
        }
    }

    /// A cylinder as user geometry calling [`Cylinder::intersect`].
    fn new_cylinder(&mut self, c: &Cylinder) -> Result<sys::RTCGeometry, EmbreeError> {
        let boxed = Box::new(*c);
        let ptr = &*boxed as *const Cylinder as *mut c_void;
        self.cylinders.push(boxed);
        // SAFETY: the device is live; `ptr` points to a boxed Cylinder kept
        // in `self.cylinders` until after every scene is released, and is
        // only read by the callbacks below.
        unsafe {
            let geom = sys::rtcNewGeometry(self.device.raw, sys::RTC_GEOMETRY_TYPE_USER);
            if geom.is_null() {
                self.device.check("rtcNewGeometry(user)")?;
                return Err(EmbreeError("rtcNewGeometry returned null".into()));
            }
            sys::rtcSetGeometryUserPrimitiveCount(geom, 1);
            sys::rtcSetGeometryUserData(geom, ptr);
            sys::rtcSetGeometryBoundsFunction(geom, Some(cylinder_bounds), std::ptr::null_mut());
            sys::rtcSetGeometryIntersectFunction(geom, Some(cylinder_intersect));
            sys::rtcSetGeometryOccludedFunction(geom, Some(cylinder_occluded));
            sys::rtcCommitGeometry(geom);
            if let Err(e) = self.device.check("rtcCommitGeometry(cylinder)") {
                sys::rtcReleaseGeometry(geom);
                return Err(e);
            }
            Ok(geom)
        }
    }

    fn new_triangles(
        &self,
        positions: &[Vec3],
        indices: &[[u32; 3]],
    ) -> Result<sys::RTCGeometry, EmbreeError> {
        let dev = self.device.raw;
        // SAFETY: the device is live. rtcSetNewGeometryBuffer returns a buffer
        // of exactly `count * stride` bytes (Embree pads it itself for its
        // vector loads), which we fill completely through correctly typed
        // slices of that length before committing; null pointers are checked.
        unsafe {
            let geom = sys::rtcNewGeometry(dev, sys::RTC_GEOMETRY_TYPE_TRIANGLE);
            if geom.is_null() {
                self.device.check("rtcNewGeometry(triangle)")?;
                return Err(EmbreeError("rtcNewGeometry returned null".into()));
            }
            let vb = sys::rtcSetNewGeometryBuffer(
                geom,
                sys::RTC_BUFFER_TYPE_VERTEX,
                0,
                sys::RTC_FORMAT_FLOAT3,
                12,
                positions.len(),
            ) as *mut f32;
            let ib = sys::rtcSetNewGeometryBuffer(
                geom,
                sys::RTC_BUFFER_TYPE_INDEX,
                0,
                sys::RTC_FORMAT_UINT3,
                12,
                indices.len(),
            ) as *mut u32;
            if let Err(e) = self.device.check("allocating mesh buffers") {
                sys::rtcReleaseGeometry(geom);
                return Err(e);
            }
            if (!positions.is_empty() && vb.is_null()) || (!indices.is_empty() && ib.is_null()) {
                sys::rtcReleaseGeometry(geom);
                return Err(EmbreeError("rtcSetNewGeometryBuffer returned null".into()));
            }
            if !positions.is_empty() {
                let v = std::slice::from_raw_parts_mut(vb, positions.len() * 3);
                for (dst, p) in v.chunks_exact_mut(3).zip(positions) {
                    dst.copy_from_slice(&p.to_array());
                }
            }
            if !indices.is_empty() {
                let i = std::slice::from_raw_parts_mut(ib, indices.len() * 3);
                for (dst, t) in i.chunks_exact_mut(3).zip(indices) {
                    dst.copy_from_slice(t);
                }
            }
            sys::rtcCommitGeometry(geom);
            if let Err(e) = self.device.check("rtcCommitGeometry(triangle)") {
                sys::rtcReleaseGeometry(geom);
                return Err(e);
            }
            Ok(geom)
        }
    }

    fn new_sphere(&self, center: Vec3, radius: f32) -> Result<sys::RTCGeometry, EmbreeError> {
        let dev = self.device.raw;
        // SAFETY: as in `new_triangles`: one FLOAT4 vertex (x, y, z, radius)
        // written into a buffer Embree allocated for exactly one.
        unsafe {
            let geom = sys::rtcNewGeometry(dev, sys::RTC_GEOMETRY_TYPE_SPHERE_POINT);
            if geom.is_null() {
                self.device.check("rtcNewGeometry(sphere)")?;
                return Err(EmbreeError("rtcNewGeometry returned null".into()));
            }
            let vb = sys::rtcSetNewGeometryBuffer(
                geom,
                sys::RTC_BUFFER_TYPE_VERTEX,
                0,
                sys::RTC_FORMAT_FLOAT4,
                16,
                1,
            ) as *mut f32;
            if let Err(e) = self.device.check("allocating sphere buffer") {
                sys::rtcReleaseGeometry(geom);
                return Err(e);
            }
            if vb.is_null() {
                sys::rtcReleaseGeometry(geom);
                return Err(EmbreeError("rtcSetNewGeometryBuffer returned null".into()));
            }
            std::slice::from_raw_parts_mut(vb, 4)
                .copy_from_slice(&[center.x, center.y, center.z, radius]);
            sys::rtcCommitGeometry(geom);
            if let Err(e) = self.device.check("rtcCommitGeometry(sphere)") {
                sys::rtcReleaseGeometry(geom);
                return Err(e);
            }
            Ok(geom)
        }
    }

    /// The flags of the committed top-level scene and of every child
    /// scene, as Embree reports them (`rtcGetSceneFlags`).
    pub fn scene_flags(&self) -> Vec<u32> {
        // SAFETY: the scenes are live (released only in `drop`).
        std::iter::once(self.scene)
            .chain(self.child_scenes.iter().copied())
            .map(|s| unsafe { sys::rtcGetSceneFlags(s) })
            .collect()
    }

    /// Whether the scenes were built with `RTC_SCENE_FLAG_ROBUST`, as
    /// Embree reports it for the top-level scene.
    pub fn is_robust(&self) -> bool {
        // SAFETY: the scene is live.
        let f = unsafe { sys::rtcGetSceneFlags(self.scene) };
        f & sys::RTC_SCENE_FLAG_ROBUST != 0
    }

    /// Add `n` rejected rays to [`Accel::invalid_rays`] (an atomic add only
    /// when there are some).
    #[inline(always)]
    fn count_invalid(&self, n: u64) {
        if n != 0 {
            self.invalid.fetch_add(n, Ordering::Relaxed);
        }
    }

    fn context() -> sys::RTCIntersectContext {
        let mut ctx = sys::RTCIntersectContext::default();
        // SAFETY: the shim calls Embree's inline rtcInitIntersectContext on a
        // valid, exclusively borrowed context.
        unsafe { sys::caustica_rtc_init_intersect_context(&mut ctx) };
        ctx
    }

    fn to_rtc_ray(r: &Ray) -> sys::RTCRay {
        sys::RTCRay {
            org_x: r.o.x,
            org_y: r.o.y,
            org_z: r.o.z,
            tnear: r.tmin,
            dir_x: r.d.x,
            dir_y: r.d.y,
            dir_z: r.d.z,
            time: 0.0,
            tfar: r.tmax,
            mask: u32::MAX,
            id: 0,
            flags: 0,
        }
    }

    fn empty_hit() -> sys::RTCHit {
        sys::RTCHit {
            geomID: INVALID_ID,
            primID: INVALID_ID,
            instID: [INVALID_ID],
            ..Default::default()
        }
    }

    /// The crate's hit from Embree's: `inst_id` is `instID[0]` (the
    /// instance's shape index, or invalid), `geom_id` the geometry within
    /// the (child) scene.
    ///
    /// `UNIT`: `ng` normalised, as [`Hit`] promises; otherwise Embree's raw
    /// normal (instance-transformed), whose `normalize_or_zero()` is the
    /// unit one bit for bit ([`Accel::intersect_batch_raw_ng`]).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn to_hit<const UNIT: bool>(
        &self,
        t: f32,
        ng: Vec3,
        u: f32,
        v: f32,
        geom_id: u32,
        prim_id: u32,
        inst_id: u32,
    ) -> Hit {
        if self.meshes_only {
            // No instances: `inst_id` is invalid, the shape is `geom_id`,
            // a mesh (or curve), as the general code below finds.
            return Hit {
                t,
                geom_id,
                prim_id,
                u,
                v,
                ng: if UNIT { ng.normalize_or_zero() } else { ng },
            };
        }
        let id = if inst_id != INVALID_ID {
            inst_id
        } else {
            geom_id
        };
        let (mesh, ng) = match self.kinds.get(id as usize) {
            Some(Kind::Mesh) | None => (true, ng),
            Some(Kind::Analytic) => (false, ng),
            // Embree reports an instanced hit's Ng in the child's space.
            Some(Kind::Instance {
                normal_matrix,
                mesh,
            }) => (*mesh, Vec3::from(*normal_matrix * Vec3A::from(ng))),
        };
        let (u, v, prim_id) = if mesh { (u, v, prim_id) } else { (0.0, 0.0, 0) };
        Hit {
            t,
            geom_id: id,
            prim_id,
            u,
            v,
            // Embree's triangle Ng is (p1-p0) x (p2-p0) and its sphere Ng points
            // outward, the crate's conventions both (tested below); the
            // cylinder callback reports the outward normal.
            ng: if UNIT { ng.normalize_or_zero() } else { ng },
        }
    }
}

impl Drop for EmbreeScene {
    fn drop(&mut self) {
        // SAFETY: the scenes were created by rtcNewScene and are released
        // once, the top-level one (which references the children through its
        // instances) first, all before the device (field order drops `device`
        // after this body) and before the cylinders the callbacks read.
        unsafe {
            sys::rtcReleaseScene(self.scene);
            for &c in &self.child_scenes {
                sys::rtcReleaseScene(c);
            }
        }
    }
}

// -- Cylinder user geometry ------------------------------------------------
//
// Embree passes rays to user geometry as `RTCRayN` / `RTCRayHitN`: structures
// of arrays of `N` lanes, each field one 4-byte word per lane, in the order of
// `RTCRay` (org_x, org_y, org_z, tnear, dir_x, dir_y, dir_z, time, tfar, mask,
// id, flags) followed for `RTCRayHitN` by those of `RTCHit` (Ng_x, Ng_y, Ng_z,
// u, v, primID, geomID, instID[0]). The header's accessors (`RTCRayN_org_x`
// and so on) are inline functions; these word offsets are what they compute.

const W_ORG: usize = 0;
const W_TNEAR: usize = 3;
const W_DIR: usize = 4;
const W_TFAR: usize = 8;
const W_NG: usize = 12;
const W_U: usize = 15;
const W_V: usize = 16;
const W_PRIM: usize = 17;
const W_GEOM: usize = 18;
const W_INST: usize = 19;

/// Lane `i` of word `field` in an `N`-wide ray structure.
///
/// # Safety
///
/// `base` must point to a live `RTCRayN`/`RTCRayHitN` of width `n` holding
/// `field`.
#[inline]
unsafe fn lane(base: *mut u32, n: usize, field: usize, i: usize) -> *mut u32 {
    unsafe { base.add(field * n + i) }
}

/// The ray of lane `i`: `(o, d, tnear, tfar)`.
///
/// # Safety
///
/// As [`lane`].
unsafe fn read_ray(base: *mut u32, n: usize, i: usize) -> (Vec3, Vec3, f32, f32) {
    unsafe {
        let f = |field: usize| f32::from_bits(*lane(base, n, field, i));
        (
            Vec3::new(f(W_ORG), f(W_ORG + 1), f(W_ORG + 2)),
            Vec3::new(f(W_DIR), f(W_DIR + 1), f(W_DIR + 2)),
            f(W_TNEAR),
            f(W_TFAR),
        )
    }
}

/// Record a user geometry's hit in lane `i`: distance `t`, geometric
/// normal `ng`, `u = v = 0`, and the primitive, geometry and instance ids.
///
/// # Safety
///
/// As [`lane`].
unsafe fn write_hit(base: *mut u32, n: usize, i: usize, t: f32, ng: Vec3, ids: (u32, u32, u32)) {
    unsafe {
        *lane(base, n, W_TFAR, i) = t.to_bits();
        *lane(base, n, W_NG, i) = ng.x.to_bits();
        *lane(base, n, W_NG + 1, i) = ng.y.to_bits();
        *lane(base, n, W_NG + 2, i) = ng.z.to_bits();
        *lane(base, n, W_U, i) = 0f32.to_bits();
        *lane(base, n, W_V, i) = 0f32.to_bits();
        *lane(base, n, W_PRIM, i) = ids.0;
        *lane(base, n, W_GEOM, i) = ids.1;
        *lane(base, n, W_INST, i) = ids.2;
    }
}

/// A user geometry's box as Embree's bounds callback returns it.
fn rtc_bounds(b: &crate::geometry::Aabb) -> sys::RTCBounds {
    sys::RTCBounds {
        lower_x: b.min.x,
        lower_y: b.min.y,
        lower_z: b.min.z,
        align0: 0.0,
        upper_x: b.max.x,
        upper_y: b.max.y,
        upper_z: b.max.z,
        align1: 0.0,
    }
}

unsafe extern "C" fn cylinder_bounds(args: *const sys::RTCBoundsFunctionArguments) {
    // SAFETY: Embree passes valid arguments whose user pointer is the boxed
    // Cylinder set in `new_cylinder` and whose `bounds_o` is writable.
    unsafe {
        let a = &*args;
        let c = &*(a.geometryUserPtr as *const Cylinder);
        let b = c.bounds();
        *a.bounds_o = rtc_bounds(&b);
    }
}

unsafe extern "C" fn cylinder_intersect(args: *const sys::RTCIntersectFunctionNArguments) {
    // SAFETY: Embree passes `N` lanes of a live RTCRayHitN, a valid mask of
    // `N` entries, its context and our user pointer (see `cylinder_bounds`).
    unsafe {
        let a = &*args;
        let c = &*(a.geometryUserPtr as *const Cylinder);
        let n = a.N as usize;
        let base = a.rayhit as *mut u32;
        let inst = (*a.context).instID[0];
        for i in 0..n {
            if *a.valid.add(i) == 0 {
                continue;
            }
            let (o, d, tnear, tfar) = read_ray(base, n, i);
            if let Some(t) = c.intersect(o, d, tnear, tfar) {
                let (_, _, ng, _) = c.surface_at(o + d * t);
                write_hit(base, n, i, t, ng, (a.primID, a.geomID, inst));
            }
        }
    }
}

unsafe extern "C" fn cylinder_occluded(args: *const sys::RTCOccludedFunctionNArguments) {
    // SAFETY: as in `cylinder_intersect`, for an RTCRayN.
    unsafe {
        let a = &*args;
        let c = &*(a.geometryUserPtr as *const Cylinder);
        let n = a.N as usize;
        let base = a.ray as *mut u32;
        for i in 0..n {
            if *a.valid.add(i) == 0 {
                continue;
            }
            let (o, d, tnear, tfar) = read_ray(base, n, i);
            if c.intersect(o, d, tnear, tfar).is_some() {
                *lane(base, n, W_TFAR, i) = f32::NEG_INFINITY.to_bits();
            }
        }
    }
}

impl Accel for EmbreeScene {
    /// "embree", or "embree-robust" for a scene built with
    /// `RTC_SCENE_FLAG_ROBUST` (so the render log says which was built).
    fn name(&self) -> &'static str {
        if self.flags & sys::RTC_SCENE_FLAG_ROBUST != 0 {
            "embree-robust"
        } else {
            "embree"
        }
    }

    /// The analytic spheres first ([`SphereSet::closest`]), then Embree
    /// with `tfar` cut to their hit (Embree's triangles win a tie); a miss
    /// for a ray [`ray_is_valid`] rejects (counted), which Embree never sees.
    #[inline]
    fn intersect(&self, ray: &Ray) -> Option<Hit> {
        if !ray_is_valid(ray) {
            self.count_invalid(1);
            return None;
        }
        let mut ctx = self.ctx;
        let sphere = self.spheres.closest(ray);
        let tfar = sphere.map_or(ray.tmax, |(t, _)| t);
        if self.cull.is_some_and(|c| c.misses(ray, tfar)) {
            return sphere.map(|s| self.spheres.hit::<true>(ray, s));
        }
        let mut rh = sys::RTCRayHit {
            ray: Self::to_rtc_ray(ray),
            hit: Self::empty_hit(),
        };
        rh.ray.tfar = tfar;
        // SAFETY: the scene is committed; `ctx` and `rh` are valid, properly
        // aligned (bindgen's align(16)) and exclusively borrowed for the call.
        unsafe { sys::rtcIntersect1(self.scene, &mut ctx, &mut rh) };
        if rh.hit.geomID == INVALID_ID {
            return sphere.map(|s| self.spheres.hit::<true>(ray, s));
        }
        let h = &rh.hit;
        Some(self.to_hit::<true>(
            rh.ray.tfar,
            Vec3::new(h.Ng_x, h.Ng_y, h.Ng_z),
            h.u,
            h.v,
            h.geomID,
            h.primID,
            h.instID[0],
        ))
    }

    /// The analytic spheres first; Embree only when none blocks. Not
    /// occluded for a ray [`ray_is_valid`] rejects (counted).
    #[inline]
    fn occluded(&self, ray: &Ray) -> bool {
        if !ray_is_valid(ray) {
            self.count_invalid(1);
            return false;
        }
        if self.spheres.occluded(ray) {
            return true;
        }
        let mut ctx = self.ctx;
        let mut r = Self::to_rtc_ray(ray);
        // SAFETY: as in `intersect`; rtcOccluded1 sets tfar = -inf on a hit.
        unsafe { sys::rtcOccluded1(self.scene, &mut ctx, &mut r) };
        r.tfar == f32::NEG_INFINITY
    }

    /// Where Embree runs AVX-512 ([`embree_runs_avx512`]) and the batch
    /// holds more than one ray, `rtcIntersect16` (16-wide packets, the
    /// last partly filled); else `rtcIntersect1M` (a stream of single rays,
    /// which Embree traces as packets of its native width when it holds
    /// more than one ray and with its one-ray kernel when it holds one: so
    /// both routes give the same bits, tested). BENCHMARKS.md measures the
    /// entry points against each other.
    fn intersect_batch(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        if self.packets16 && rays.len() > 1 {
            self.intersect_packets16_with::<true>(rays, hits)
        } else {
            self.intersect_stream(rays, hits)
        }
    }

    /// `rtcIntersect1M` with `RTC_INTERSECT_CONTEXT_FLAG_COHERENT` (faster
    /// than 16-wide packets on camera rays, BENCHMARKS.md).
    fn intersect_batch_coherent(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        self.intersect_stream_coherent(rays, hits)
    }

    /// [`Accel::intersect_batch`] or [`Accel::intersect_batch_coherent`]'s
    /// entry point without normalising the hits' `ng`.
    fn intersect_batch_raw_ng(
        &self,
        rays: &[Ray],
        hits: &mut [Option<Hit>],
        coherent: bool,
    ) -> bool {
        if coherent {
            self.intersect_stream_with::<false>(
                rays,
                hits,
                sys::RTC_INTERSECT_CONTEXT_FLAG_COHERENT,
            );
        } else if self.packets16 && rays.len() > 1 {
            self.intersect_packets16_with::<false>(rays, hits);
        } else {
            self.intersect_stream_with::<false>(
                rays,
                hits,
                sys::RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT,
            );
        }
        true
    }

    /// `rtcOccluded16` or `rtcOccluded1M`, chosen as in `intersect_batch`
    /// where Embree holds triangle meshes and curves alone (spheres tested in
    /// Rust beside it do not count); `rtcOccluded1M` on others (see
    /// the `occluded16` field: a wrong answer of `rtcOccluded16` on spheres).
    fn occluded_batch(&self, rays: &[Ray], out: &mut [bool]) {
        if self.occluded16 && rays.len() > 1 {
            self.occluded_packets16(rays, out)
        } else {
            self.occluded_stream(rays, out)
        }
    }

    /// Where Embree's own scene holds triangle meshes alone: its packet and
    /// stream kernels give them `rtcIntersect1`'s bits (tested, and the
    /// photon wavefront's maps are the one-ray maps on them), and spheres
    /// tested in Rust are the same function on every route. Embree's
    /// spheres and curves round apart between its kernels (embree16's
    /// section of BENCHMARKS.md); cylinders and instances were never
    /// compared bit for bit, so they say `false` too.
    fn batches_are_one_ray_bits(&self) -> bool {
        self.triangles_only
    }

    /// Where the batches take 16-wide packets (`embree_runs_avx512` on this
    /// scene's own device configuration).
    fn batches_are_wide(&self) -> bool {
        self.packets16
    }

    /// Where the batches take the `1M` streams of Embree's AVX2 kernels
    /// (8-wide packets inside Embree) and not its 16-wide packets.
    fn batches_are_streams8(&self) -> bool {
        self.streams8 && !self.packets16
    }

    fn invalid_rays(&self) -> u64 {
        self.invalid.load(Ordering::Relaxed)
    }
}

/// The rare second pass of a batch whose rays were not all valid (the first
/// pass only folds [`ray_is_valid`] over them, so that valid batches pay
/// that alone): for each ray of `rs` it rejects, clear its entry of
/// `spheres` (if there is one) and call `patch` with its index; returns
/// how many.
#[cold]
#[inline(never)]
fn patch_invalid<S: Default>(rs: &[Ray], spheres: &mut [S], mut patch: impl FnMut(usize)) -> u64 {
    let mut n = 0;
    for (i, r) in rs.iter().enumerate() {
        if !ray_is_valid(r) {
            n += 1;
            if let Some(s) = spheres.get_mut(i) {
                *s = S::default();
            }
            patch(i);
        }
    }
    n
}

/// Write `r`'s origin, direction and segment into Embree's ray `b`.
fn set_rtc_ray(b: &mut sys::RTCRay, r: &Ray) {
    b.org_x = r.o.x;
    b.org_y = r.o.y;
    b.org_z = r.o.z;
    b.tnear = r.tmin;
    b.dir_x = r.d.x;
    b.dir_y = r.d.y;
    b.dir_z = r.d.z;
    b.tfar = r.tmax;
}

/// The ray an entry point without a valid mask (`rtcIntersect1M`,
/// `rtcOccluded1M`) passes in place of one [`ray_is_valid`] rejects: an
/// empty segment (`tnear = 1 > tfar = 0`, which Embree skips without a hit
/// and leaves as it is: not `-inf`, so not occluded) on a harmless line.
const EMPTY_RAY: Ray = Ray {
    o: Vec3::ZERO,
    d: Vec3::Z,
    tmin: 1.0,
    tmax: 0.0,
};

#[cfg(test)]
mod tests;
