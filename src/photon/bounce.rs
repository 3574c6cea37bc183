//! A photon's bounce specialised to the common surface: a triangle mesh with
//! a `diffuse` BSDF (issue 11). A photon needs at such a hit only the point
//! (with its error bound and geometric normal, to store it and spawn the next
//! ray), the shading normal's frame and the albedo `rho` (the diffuse
//! sample's weight `f cos / pdf = rho`, pbrt-v4 §9.2) — not a full
//! [`Interaction`](crate::scene::shape::Interaction) with tangents, uv,
//! outgoing direction and a [`BsdfSample`](crate::scene::bsdf::BsdfSample)
//! to carry them. [`scatter_diffuse_mesh`] computes exactly the expressions
//! of `mesh_interaction` and `sample_diffuse` that a photon reads, in the
//! same order, so the photons are the same bits (tested against the general
//! path in `trace`'s tests and here); every other shape or BSDF takes the
//! general path of [`super::trace`].

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use super::trace::{MapKind, PassOptions, PhotonPath, RawPhoton};
use crate::geometry::{gamma, Frame, Hit, SurfacePoint};
use crate::sampling::warp;
use crate::scene::bsdf::Diffuse;
use crate::scene::shape::intersector_error;
use crate::scene::texture::{TexPoint, Texture};
use crate::scene::{Bsdf, Geometry, Scene, TriangleMesh};

/// Per triangle of a diffuse mesh: the unit geometric normal (before
/// `flip_normals`) and the intersector's error bound of its vertices,
/// computed once per pass with the expressions the bounce would evaluate per
/// hit (so the same bits).
#[derive(Clone, Copy, Debug)]
pub(super) struct TriangleGeometry {
    ng: Vec3,
    err: Vec3,
}

/// What the specialised bounce reads from tables, per shape (an empty row:
/// computed per hit, as for a shape [`PhotonTables::default`] holds nothing
/// of).
#[derive(Clone, Debug, Default)]
pub(super) struct PhotonTables {
    triangles: Vec<Vec<TriangleGeometry>>,
}

/// Triangles tabulated per pass at most (24 bytes each, 24 MB); meshes past
/// the budget compute their normals per hit.
const MAX_TABLED_TRIANGLES: usize = 1 << 20;

impl PhotonTables {
    /// The tables of `scene`'s diffuse meshes (in parallel over triangles).
    pub(super) fn new(scene: &Scene) -> PhotonTables {
        let mut budget = MAX_TABLED_TRIANGLES;
        let triangles = scene
            .shapes
            .iter()
            .map(|s| match (&s.geometry, &scene.bsdfs[s.bsdf]) {
                (Geometry::Mesh(m), Bsdf::Diffuse(_)) if m.indices.len() <= budget => {
                    budget -= m.indices.len();
                    m.indices
                        .par_iter()
                        .map(|&[a, b, c]| {
                            let (p0, p1, p2) = (
                                m.positions[a as usize],
                                m.positions[b as usize],
                                m.positions[c as usize],
                            );
                            TriangleGeometry {
                                ng: (p1 - p0).cross(p2 - p0).normalize_or_zero(),
                                err: intersector_error(p0, p1, p2),
                            }
                        })
                        .collect()
                }
                _ => Vec::new(),
            })
            .collect();
        PhotonTables { triangles }
    }

    /// The tabulated triangle `prim` of shape `shape`, if any.
    #[inline]
    fn triangle(&self, shape: usize, prim: u32) -> Option<&TriangleGeometry> {
        self.triangles.get(shape)?.get(prim as usize)
    }
}

/// The bounce of photon `p` at `hit` on mesh `m` (shape `si`, its
/// `flip_normals` in `flip`, its triangles' normals in `tables` where
/// tabulated) whose BSDF is `df`: store it where the map
/// keeps it, then sample the cosine lobe and Russian roulette (the seed,
/// slides 83-93). `true` if the photon goes on with `p.ray` its next ray;
/// the same decisions, draws and bits as `trace::scatter` on the general
/// path.
#[inline]
#[allow(clippy::too_many_arguments)]
pub(super) fn scatter_diffuse_mesh<F: FnMut(RawPhoton)>(
    opts: &PassOptions,
    tables: &PhotonTables,
    p: &mut PhotonPath,
    m: &TriangleMesh,
    flip: bool,
    df: &Diffuse,
    si: usize,
    hit: &Hit,
    mut store: F,
) -> bool {
    // The hit (`shape::mesh_interaction` without uv, tangents or frame).
    let [ia, ib, ic] = m.indices[hit.prim_id as usize];
    let (p0, p1, p2) = (
        m.positions[ia as usize],
        m.positions[ib as usize],
        m.positions[ic as usize],
    );
    let (b1, b2) = (hit.u, hit.v);
    let b0 = 1.0 - b1 - b2;
    let pos = b0 * p0 + b1 * p1 + b2 * p2;
    let (ng, err) = match tables.triangle(si, hit.prim_id) {
        Some(t) => (t.ng, t.err),
        None => (
            (p1 - p0).cross(p2 - p0).normalize_or_zero(),
            intersector_error(p0, p1, p2),
        ),
    };
    let p_error = gamma(7) * ((b0 * p0).abs() + (b1 * p1).abs() + (b2 * p2).abs()) + err;
    let ns = match &m.normals {
        Some(n) => {
            let v = b0 * n[ia as usize] + b1 * n[ib as usize] + b2 * n[ic as usize];
            let v = v.normalize_or_zero();
            if v == Vec3::ZERO {
                ng
            } else {
                v
            }
        }
        None => ng,
    };
    let (ng, ns) = if flip { (-ng, -ns) } else { (ng, ns) };
    let d = p.ray.d.normalize_or_zero();
    // `(-ray.d).normalize_or_zero()`: the same bits as `-d` (negation is
    // exact and the length the same), but +0 where `d` is zero.
    let wo = if d == Vec3::ZERO { Vec3::ZERO } else { -d };
    // Store (a diffuse surface is non-specular).
    let keep = match opts.kind {
        MapKind::Global => true,
        MapKind::Caustic => p.specular_only && p.bounce > 1,
        MapKind::Volume => false,
    };
    if keep {
        let n = if d.dot(ng) <= 0.0 { ng } else { -ng };
        store(RawPhoton {
            position: pos,
            power: p.power,
            direction: d,
            bounce: p.bounce,
            normal: n,
        });
    }
    if opts.kind == MapKind::Caustic {
        // A caustic path ends at its first non-specular surface.
        return false;
    }
    let s = &mut p.s;
    let _u_lobe = s.next_1d();
    let u = s.next_2d();
    let u_rr = s.next_1d();
    // `bsdf::sample_diffuse` and `Diffuse::sample`: one-sided, seen from
    // the geometric normal's front and the shading normal's.
    let go = wo.dot(ng);
    if !(go > 0.0) || wo.dot(ns) <= 0.0 {
        return false;
    }
    let wi_local = warp::square_to_cosine_hemisphere(u);
    let pdf = warp::cosine_hemisphere_pdf(wi_local.z);
    if pdf <= 0.0 {
        return false;
    }
    let w = match &df.reflectance {
        Texture::Constant(c) => *c,
        t => t.eval(tex_point(m, si, hit, b0, b1, b2)),
    };
    let wi = Frame::from_normal(ns)
        .to_world(wi_local)
        .normalize_or_zero();
    if wi == Vec3::ZERO || !(go * wi.dot(ng) > 0.0) {
        return false;
    }
    if !(w.is_finite() && pdf.is_finite()) {
        return false;
    }
    // Russian roulette on the albedo; a diffuse bounce ends `specular_only`.
    p.specular_only = false;
    let q = w.max_element().min(1.0);
    if !(q > 0.0) || u_rr >= q {
        return false;
    }
    if p.bounce >= opts.max_depth {
        return false;
    }
    p.power *= w / q;
    p.ray = SurfacePoint {
        p: pos,
        p_error,
        n: ng,
    }
    .spawn_ray(wi);
    p.bounce += 1;
    true
}

/// The texture lookup point of a mesh hit (`Interaction::tex` of
/// `shape::mesh_interaction`), for reflectances that are not constant.
#[inline(never)]
fn tex_point(m: &TriangleMesh, si: usize, hit: &Hit, b0: f32, b1: f32, b2: f32) -> TexPoint {
    let [ia, ib, ic] = m.indices[hit.prim_id as usize];
    let uv = match &m.uvs {
        Some(t) => b0 * t[ia as usize] + b1 * t[ib as usize] + b2 * t[ic as usize],
        None => Vec2::new(b1, b2),
    };
    TexPoint {
        uv,
        shape: si as u32,
        prim: hit.prim_id,
        bary: Vec2::new(hit.u, hit.v),
    }
}
