//! The pure-Rust backend: a bounding volume hierarchy over the scene's
//! triangles and analytic spheres.
//!
//! * **Build** ([`build`]): a binary tree by top-down binned SAH (Wald 2007)
//!   with 32 bins per axis over the centroid bounds, subtrees of 4096+
//!   primitives built in parallel with `rayon::join`, deterministic for any
//!   thread count, depth bounded so that a fixed traversal stack always
//!   suffices; then collapsed into a 4-wide tree by giving each node its
//!   grandchildren (as Embree's BVH4 and Wald et al.'s "Getting Rid of
//!   Packets", IEEE RT 2008).
//! * **Layout**: 128-byte nodes (two cache lines) holding the four child
//!   boxes axis by axis for a 4-wide SIMD slab test, in one depth-first
//!   array; one array of 44-byte primitive records in leaf order, each with
//!   its vertices (or sphere centre and radius) and its `(geom_id, prim_id)`,
//!   so a leaf is one contiguous run of memory.
//! * **Traversal** ([`traverse`]): nearest child first by entry distance,
//!   the robust slab test of Ize (2013), a fixed-size stack that carries the
//!   entry distances (pending subtrees beyond the closest hit are culled
//!   without a memory access), early exit for occlusion. The triangle test
//!   is the watertight one of Woop, Benthin and Wald (2013) ([`primitives`]),
//!   so rays through shared edges and vertices never leak.
//!
//! * **Cylinders and instances** are primitives of the tree like the others:
//!   a cylinder record points into a table of [`crate::scene::cylinder::Cylinder`]s and curve segments (tested by
//!   [`crate::scene::cylinder::Cylinder::intersect`] and `Curves::intersect`, the function Embree's user geometry calls too);
//!   an instance record points into a table of `(world-to-group transform,
//!   child tree)`, so the tree is two-level: the ray is transformed into the
//!   group's space (the same `t` applies there) and the child's tree, built
//!   once per group shape and shared through an [`Arc`] by every instance of
//!   it, is traversed.
//!
//! The binary tree of the build is what the SAH optimises; the 4-wide form
//! halves the number of dependent memory accesses per ray, which is what
//! bounds traversal speed on scenes larger than the caches.

mod build;
mod curve;
mod primitives;
#[cfg(test)]
mod tests;
mod traverse;

use std::collections::HashMap;
use std::fmt;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use glam::{Affine3A, Vec3, Vec4};
use rayon::prelude::*;

use super::Accel;
use crate::accel::sphere::{sphere_hit, sphere_is_valid};
use crate::geometry::{gamma, Aabb, Hit, Ray};
use crate::scene::instance::transform_bounds;
use crate::scene::Geometry;
use build::BuildPrim;
use primitives::triangle_normal;
use traverse::Candidate;

/// Bound on the depth of the binary tree (root = 0, leaves at most
/// `MAX_DEPTH - 1`).
const MAX_DEPTH: u32 = 64;
/// The 4-wide tree takes two binary levels per level, so its interior nodes
/// are at depth `k <= MAX_DEPTH / 2 - 1`; each ancestor leaves at most three
/// children pending, and a visit pushes at most four before taking the
/// nearest back, so the stack never holds more than `3 k + 4` entries.
const STACK_SIZE: usize = 3 * (MAX_DEPTH as usize / 2) + 1;

/// Marks a sphere in [`Prim::geom`] (shape indices stay below 2^29).
const SPHERE_BIT: u32 = 1 << 31;
/// Marks a cylinder in [`Prim::geom`]; [`Prim::prim`] indexes
/// [`Bvh::cylinders`].
const CYLINDER_BIT: u32 = 1 << 30;
/// Marks an instance in [`Prim::geom`]; [`Prim::prim`] indexes
/// [`Bvh::instances`].
const INSTANCE_BIT: u32 = 1 << 29;
/// All kind bits.
const KIND_MASK: u32 = SPHERE_BIT | CYLINDER_BIT | INSTANCE_BIT;
/// Marks an interior node in [`Node::meta`].
const INTERIOR_BIT: u32 = 1 << 31;

/// A node of the binary tree the builder makes: 32 bytes.
///
/// * Leaf: `offset` = index of its first primitive in [`Bvh::prims`],
///   `meta` = primitive count (>= 1).
/// * Interior: first child at the next index (depth-first order), second at
///   `offset`; `meta` = `INTERIOR_BIT | split axis`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
struct Node {
    min: [f32; 3],
    offset: u32,
    max: [f32; 3],
    meta: u32,
}

impl Node {
    fn leaf(b: &Aabb, first: usize, count: usize) -> Node {
        Node {
            min: b.min.to_array(),
            offset: first as u32,
            max: b.max.to_array(),
            meta: count as u32,
        }
    }

    /// The second child's index is filled in once it is known.
    fn interior(b: &Aabb, axis: u32) -> Node {
        Node {
            min: b.min.to_array(),
            offset: 0,
            max: b.max.to_array(),
            meta: INTERIOR_BIT | axis,
        }
    }

    fn is_leaf(&self) -> bool {
        self.meta & INTERIOR_BIT == 0
    }

    fn bounds(&self) -> Aabb {
        Aabb {
            min: Vec3::from_array(self.min),
            max: Vec3::from_array(self.max),
        }
    }
}

/// A node of the 4-wide tree: 128 bytes, aligned to a cache line.
///
/// Slot `k` describes child `k`: its box (lane `k` of `b`), and
/// * interior: `child[k]` = index of its node, `meta[k]` = `INTERIOR_BIT`;
/// * leaf: `child[k]` = index of its first primitive, `meta[k]` = count;
/// * empty slot: an empty box (`min = +inf`, `max = -inf`) and count 0, so
///   that even if a degenerate ray "hits" it there is nothing to test.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
struct Node4 {
    /// Per axis x, y, z: `[minima, maxima]` of the four child boxes.
    b: [[Vec4; 2]; 3],
    child: [u32; 4],
    meta: [u32; 4],
}

impl Node4 {
    const EMPTY: Node4 = Node4 {
        b: [[Vec4::INFINITY, Vec4::NEG_INFINITY]; 3],
        child: [0; 4],
        meta: [0; 4],
    };

    fn set(&mut self, k: usize, n: &Node, child: u32) {
        for a in 0..3 {
            self.b[a][0][k] = n.min[a];
            self.b[a][1][k] = n.max[a];
        }
        self.child[k] = child;
        self.meta[k] = if n.is_leaf() { n.meta } else { INTERIOR_BIT };
    }

    /// The box of slot `k`.
    fn bounds(&self, k: usize) -> Aabb {
        Aabb {
            min: Vec3::new(self.b[0][0][k], self.b[1][0][k], self.b[2][0][k]),
            max: Vec3::new(self.b[0][1][k], self.b[1][1][k], self.b[2][1][k]),
        }
    }
}

/// A primitive in leaf order: the data its test needs and its ids.
///
/// Triangle: the three world-space vertices. Sphere (`geom & SPHERE_BIT`):
/// `p0` = centre, `p1.x` = radius. Cylinder and instance: `prim` indexes
/// their table.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Prim {
    p0: Vec3,
    p1: Vec3,
    p2: Vec3,
    geom: u32,
    prim: u32,
}

/// Size and shape of a [`Bvh`], for logs and benchmarks.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BvhStats {
    /// Nodes of the 4-wide tree.
    pub nodes: usize,
    /// Non-empty leaves.
    pub leaves: usize,
    /// Depth of the deepest leaf in 4-wide levels (the root node's children
    /// are at depth 1; a lone root leaf has depth 0).
    pub max_depth: u32,
    /// Primitives in the tree (degenerate triangles and spheres are dropped).
    pub primitives: usize,
    /// Most primitives in one leaf.
    pub max_leaf_size: usize,
    /// Memory of the node and primitive arrays.
    pub bytes: usize,
    /// SAH cost of the 4-wide tree with unit node-visit and primitive-test
    /// costs, relative to the scene's surface area (lower is better).
    pub sah_cost: f64,
}

impl fmt::Display for BvhStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} prims, {} nodes ({} leaves, max leaf {}), depth {}, SAH {:.2}, {:.1} MiB",
            self.primitives,
            self.nodes,
            self.leaves,
            self.max_leaf_size,
            self.max_depth,
            self.sah_cost,
            self.bytes as f64 / (1024.0 * 1024.0)
        )
    }
}

/// A bounding volume hierarchy over triangle meshes and analytic spheres.
///
/// Construction is the binned SAH of Wald, "On fast Construction of SAH-based
/// Bounding Volume Hierarchies" (IEEE RT 2007). Traversal uses the robust
/// slab test of Ize, "Robust BVH Ray Traversal" (JCGT 2(2), 2013), triangles
/// the watertight test of Woop, Benthin, Wald, "Watertight Ray/Triangle
/// Intersection" (JCGT 2(1), 2013), and spheres the formulation of Haines et
/// al., "Precision Improvements for Ray/Sphere Intersection" (*Ray Tracing
/// Gems*, ch. 7, 2019). Hits are accepted for `ray.tmin <= t <= ray.tmax`,
/// both ends inclusive as in Embree; both sides of a triangle are hit.
pub struct Bvh {
    nodes: Vec<Node4>,
    /// The root as a slot `(child, meta)`: node 0, or a lone leaf, or an
    /// empty leaf for an empty scene.
    root: (u32, u32),
    /// Bounds of everything (for the SAH statistic).
    bounds: Aabb,
    prims: Vec<Prim>,
    max_depth: u32,
    cylinders: Vec<curve::UserPrim>,
    instances: Vec<BvhInstance>,
    /// Rays [`crate::accel::ray_is_valid`] rejected ([`Accel::invalid_rays`]).
    invalid: AtomicU64,
}

/// An instance in the top-level tree: world to group space and the group
/// shape's own tree (shared by all its instances).
struct BvhInstance {
    to_object: Affine3A,
    /// Group space to world for normals: the transpose of `to_object`'s
    /// linear part.
    normal_matrix: glam::Mat3A,
    child: Arc<Bvh>,
}

impl Bvh {
    /// Build over `shapes`; a hit's `geom_id` is the index into `shapes`,
    /// its `prim_id` the triangle index within the mesh (0 for a sphere).
    ///
    /// Triangles with out-of-range indices, non-finite vertices or a zero
    /// geometric normal (zero area) and spheres with a non-positive or
    /// non-finite radius can never be hit and are left out.
    ///
    /// Instances of the same group shape (the same [`Arc`]) share one child
    /// tree.
    ///
    /// # Panics
    ///
    /// If there are 2^29 or more shapes or 2^32 or more primitives.
    pub fn build(shapes: &[&Geometry]) -> Bvh {
        Bvh::build_limited(shapes, MAX_DEPTH)
    }

    /// [`Bvh::build`] with binary leaves at depth below `limit` (tests use a
    /// small limit to exercise the median fallback that bounds the depth).
    fn build_limited(shapes: &[&Geometry], limit: u32) -> Bvh {
        assert!(shapes.len() < INSTANCE_BIT as usize, "bvh: too many shapes");
        // Gather the valid primitives with their bounds and centroids.
        let mut refs: Vec<(u32, u32)> = Vec::new();
        let mut bprims: Vec<BuildPrim> = Vec::new();
        let mut cylinders = Vec::new();
        let mut instances = Vec::new();
        let mut children: HashMap<*const Geometry, Arc<Bvh>> = HashMap::new();
        for (g, shape) in shapes.iter().enumerate() {
            match shape {
                Geometry::Mesh(m) => {
                    refs.reserve(m.indices.len());
                    bprims.reserve(m.indices.len());
                    for (i, _) in m.indices.iter().enumerate() {
                        if let Some([p0, p1, p2]) = mesh_triangle(shape, i as u32) {
                            let mut b = Aabb::from_point(p0);
                            b.grow(p1);
                            b.grow(p2);
                            push_prim(&mut refs, &mut bprims, g as u32, i as u32, b);
                        }
                    }
                }
                Geometry::Sphere { center, radius } => {
                    if let Some(b) = sphere_bounds(*center, *radius) {
                        push_prim(&mut refs, &mut bprims, g as u32 | SPHERE_BIT, 0, b);
                    }
                }
                Geometry::Cylinder(c) => {
                    let b = c.bounds();
                    if b.min.is_finite() && b.max.is_finite() {
                        let i = cylinders.len() as u32;
                        cylinders.push(curve::UserPrim::Cylinder(*c));
                        push_prim(&mut refs, &mut bprims, g as u32 | CYLINDER_BIT, i, b);
                    }
                }
                Geometry::Curves(c) => {
                    for seg in 0..c.segments.len() {
                        let b = c.segment_bounds(seg);
                        if b.min.is_finite() && b.max.is_finite() {
                            let i = cylinders.len() as u32;
                            cylinders.push(curve::UserPrim::Curve(c.clone(), seg as u32));
                            push_prim(&mut refs, &mut bprims, g as u32 | CYLINDER_BIT, i, b);
                        }
                    }
                }
                Geometry::SdfGrid(sg) => {
                    for v in 0..sg.voxel_count() {
                        let b = sg.voxel_bounds(v);
                        let i = cylinders.len() as u32;
                        cylinders.push(curve::UserPrim::Sdf(sg.clone(), v as u32));
                        push_prim(&mut refs, &mut bprims, g as u32 | CYLINDER_BIT, i, b);
                    }
                }
                Geometry::Instance(inst) => {
                    let child = children
                        .entry(Arc::as_ptr(&inst.child))
                        .or_insert_with(|| Arc::new(Bvh::build_limited(&[&*inst.child], limit)))
                        .clone();
                    if child.prims.is_empty() {
                        continue;
                    }
                    let b = transform_bounds(&inst.to_world, &child.bounds);
                    if b.min.is_finite() && b.max.is_finite() {
                        let i = instances.len() as u32;
                        instances.push(BvhInstance {
                            to_object: inst.to_object,
                            normal_matrix: inst.to_object.matrix3.transpose(),
                            child,
                        });
                        push_prim(&mut refs, &mut bprims, g as u32 | INSTANCE_BIT, i, b);
                    }
                }
            }
        }

        let built = build::build(&mut bprims, limit);

        // Primitive records in leaf order.
        let prims: Vec<Prim> = bprims
            .par_iter()
            .map(|bp| {
                let (geom, prim) = refs[bp.index as usize];
                if geom & KIND_MASK != 0 {
                    match shapes[(geom & !KIND_MASK) as usize] {
                        Geometry::Sphere { center, radius } => Prim {
                            p0: *center,
                            p1: Vec3::new(*radius, 0.0, 0.0),
                            p2: Vec3::ZERO,
                            geom,
                            prim: 0,
                        },
                        // The record's box centre is kept for `touch` and
                        // the statistics only; the test uses the table.
                        _ => Prim {
                            p0: bp.centroid,
                            p1: Vec3::ZERO,
                            p2: Vec3::ZERO,
                            geom,
                            prim,
                        },
                    }
                } else {
                    let [p0, p1, p2] = mesh_triangle(shapes[geom as usize], prim)
                        .expect("triangle validated at gather");
                    Prim {
                        p0,
                        p1,
                        p2,
                        geom,
                        prim,
                    }
                }
            })
            .collect();

        Bvh {
            nodes: built.nodes,
            root: built.root,
            bounds: built.bounds,
            prims,
            max_depth: built.max_depth,
            cylinders,
            instances,
            invalid: AtomicU64::new(0),
        }
    }

    /// Node and leaf counts, depth, memory and SAH cost of the tree.
    pub fn stats(&self) -> BvhStats {
        let mut s = BvhStats {
            nodes: self.nodes.len(),
            max_depth: self.max_depth,
            primitives: self.prims.len(),
            bytes: self.nodes.len() * std::mem::size_of::<Node4>()
                + self.prims.len() * std::mem::size_of::<Prim>(),
            ..BvhStats::default()
        };
        let leaf = |count: u32, area: f64, s: &mut BvhStats| {
            if count > 0 {
                s.leaves += 1;
                s.max_leaf_size = s.max_leaf_size.max(count as usize);
            }
            area * count as f64
        };
        let root_area = self.bounds.half_area() as f64;
        let mut sah = 0.0f64;
        if self.root.1 & INTERIOR_BIT == 0 {
            sah += leaf(self.root.1, root_area, &mut s);
        } else {
            sah += root_area;
        }
        for n in &self.nodes {
            for k in 0..4 {
                let area = n.bounds(k).half_area() as f64;
                if n.meta[k] & INTERIOR_BIT != 0 {
                    sah += area;
                } else {
                    sah += leaf(n.meta[k], area, &mut s);
                }
            }
        }
        s.sah_cost = if root_area > 0.0 {
            sah / root_area
        } else {
            0.0
        };
        s
    }

    fn hit_record(&self, ray: &Ray, (i, t, u, v, sub): Candidate) -> Hit {
        let p = &self.prims[i];
        if p.geom & INSTANCE_BIT != 0 {
            let inst = &self.instances[p.prim as usize];
            let local = inst.local_ray(ray);
            let h = inst.child.hit_record(&local, (sub as usize, t, u, v, 0));
            let n = Vec3::from(inst.normal_matrix * glam::Vec3A::from(h.ng)).normalize_or_zero();
            Hit {
                geom_id: p.geom & !KIND_MASK,
                ng: if n == Vec3::ZERO { Vec3::Z } else { n },
                ..h
            }
        } else if p.geom & CYLINDER_BIT != 0 {
            let (prim_id, n) = self.cylinders[p.prim as usize].hit_at(ray.at(t), u);
            Hit {
                t,
                geom_id: p.geom & !KIND_MASK,
                prim_id,
                u,
                v: 0.0,
                ng: n,
            }
        } else if p.geom & SPHERE_BIT != 0 {
            sphere_hit::<true>(ray, t, p.p0, p.geom & !KIND_MASK)
        } else {
            Hit {
                t,
                geom_id: p.geom,
                prim_id: p.prim,
                u,
                v,
                // Non-degenerate by construction.
                ng: triangle_normal(p.p0, p.p1, p.p2).unwrap_or(Vec3::Z),
            }
        }
    }
}

impl BvhInstance {
    /// The ray in group space (the same `t` range: the direction is not
    /// normalised).
    #[inline]
    fn local_ray(&self, ray: &Ray) -> Ray {
        Ray {
            o: self.to_object.transform_point3(ray.o),
            d: self.to_object.transform_vector3(ray.d),
            ..*ray
        }
    }
}

/// `1 + 2 gamma(3)` of Ize (2013), written as the increment `2 gamma(3)`.
#[inline(always)]
fn robust_slack() -> f32 {
    2.0 * gamma(3)
}

/// The vertices of triangle `i` of a mesh, or `None` if the triangle can
/// never be hit (bad index, non-finite vertex, zero geometric normal).
fn mesh_triangle(g: &Geometry, i: u32) -> Option<[Vec3; 3]> {
    let Geometry::Mesh(m) = g else {
        return None;
    };
    let [a, b, c] = *m.indices.get(i as usize)?;
    let p = [
        *m.positions.get(a as usize)?,
        *m.positions.get(b as usize)?,
        *m.positions.get(c as usize)?,
    ];
    if !p.iter().all(|v| v.is_finite()) {
        return None;
    }
    triangle_normal(p[0], p[1], p[2])?;
    Some(p)
}

/// Bounds of a sphere, rounded outward by a few ulps so that the rounding of
/// `c ± r` (and of the sphere test itself) cannot push a hit outside the box.
fn sphere_bounds(c: Vec3, r: f32) -> Option<Aabb> {
    if !sphere_is_valid(c, r) {
        return None;
    }
    let pad = Vec3::splat(r) + (c.abs() + Vec3::splat(r)) * (8.0 * f32::EPSILON);
    let b = Aabb {
        min: c - pad,
        max: c + pad,
    };
    if b.min.is_finite() && b.max.is_finite() {
        Some(b)
    } else {
        None
    }
}

fn push_prim(
    refs: &mut Vec<(u32, u32)>,
    bprims: &mut Vec<BuildPrim>,
    geom: u32,
    prim: u32,
    b: Aabb,
) {
    let index = u32::try_from(refs.len()).expect("bvh: 2^32 or more primitives");
    refs.push((geom, prim));
    bprims.push(BuildPrim {
        bounds: b,
        centroid: b.center(),
        index,
    });
}

impl Accel for Bvh {
    fn name(&self) -> &'static str {
        "bvh"
    }

    /// A miss for a ray [`crate::accel::ray_is_valid`] rejects (counted),
    /// as Embree's wrapper answers it.
    fn intersect(&self, ray: &Ray) -> Option<Hit> {
        if !crate::accel::ray_is_valid(ray) {
            self.invalid.fetch_add(1, Ordering::Relaxed);
            return None;
        }
        self.find::<false>(ray).map(|h| self.hit_record(ray, h))
    }

    /// Not occluded for a ray [`crate::accel::ray_is_valid`] rejects.
    fn occluded(&self, ray: &Ray) -> bool {
        if !crate::accel::ray_is_valid(ray) {
            self.invalid.fetch_add(1, Ordering::Relaxed);
            return false;
        }
        self.find::<true>(ray).is_some()
    }

    /// The batches are the default loops over the one-ray calls.
    fn batches_are_one_ray_bits(&self) -> bool {
        true
    }

    fn invalid_rays(&self) -> u64 {
        self.invalid.load(Ordering::Relaxed)
    }
}
