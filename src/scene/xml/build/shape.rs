//! Shapes with their nested BSDF and area emitter: one match arm per type in
//! [`Builder::build_shape`].

use std::path::PathBuf;
use std::sync::Arc;

use glam::{DAffine3, Mat4, Vec3};

use super::super::super::cylinder::Cylinder;
use super::super::super::instance::Instance;
use super::super::super::shapes::sdfgrid::{SdfGrid, SdfNormals};
use super::super::super::texture::Texture;
use super::super::super::{
    builtin, mesh_io, transform, Emitter, Geometry, SceneError, Shape, TriangleMesh,
};
use super::super::params::Params;
use super::super::parse::{ChildKind, Tag};
use super::meshes::{parse_mesh, MeshRead};
use super::Builder;

/// One shape of a `shapegroup`: its geometry (shared by every instance),
/// BSDF, `flip_normals` and name.
#[derive(Debug)]
pub(in super::super) struct GroupMember {
    geometry: Arc<Geometry>,
    bsdf: usize,
    flip_normals: bool,
    name: String,
}

/// The most shapes all `merge`s of a scene may build, each use of a
/// referenced merge counted (a merge using the previous one twice, 26 deep
/// in 2 KB, was 2^26 spheres: out of memory; Mitsuba 3.9.1 expands such a
/// file alike).
pub(super) const MAX_MERGED_SHAPES: usize = 1 << 20;

impl<'p, 'a, 'i> Builder<'p, 'a, 'i> {
    /// A `shapegroup`'s shapes, built once (in the group's space).
    fn group(&mut self, o: usize) -> Result<Arc<Vec<GroupMember>>, SceneError> {
        if let Some(g) = self.groups.get(&o) {
            return Ok(g.clone());
        }
        let p = self.p;
        let obj = &p.objects[o];
        let pr = Params::new(p, o);
        pr.finish()?;
        let mut members = Vec::new();
        for child in &obj.children {
            let t = p.target(child)?;
            self.check_group_member(child.node, t)?;
            let before = self.emitters.len();
            let shapes_before = self.shapes.len();
            self.build_shape(t)?;
            // One shape per child, none for a mesh of zero-area triangles
            // (nothing to instance), several for a `merge` (its children,
            // all instanced, as Mitsuba expands a merge inside a group).
            let built = self.shapes.split_off(shapes_before);
            for (k, s) in built.into_iter().enumerate() {
                if self.shape_media.remove(&(shapes_before + k)).is_some() {
                    return Err(self.err(
                        child.node,
                        "a shape inside a shapegroup cannot bound a medium (interior/exterior media of instanced shapes are not supported)",
                    ));
                }
                if s.emitter.is_some() || self.emitters.len() != before {
                    return Err(self.err(
                        child.node,
                        "a shape inside a shapegroup cannot carry an emitter (instancing of emitters is not supported, as in Mitsuba)",
                    ));
                }
                members.push(GroupMember {
                    geometry: Arc::new(s.geometry),
                    bsdf: s.bsdf,
                    flip_normals: s.flip_normals,
                    name: s.name,
                });
            }
        }
        let g = Arc::new(members);
        self.groups.insert(o, g.clone());
        Ok(g)
    }

    /// Object `t`, a child (at `node`) of a shapegroup, is a shape that can
    /// be instanced: not a curve, a shapegroup or an instance, and for a
    /// `merge` each of its child shapes likewise (its other children are
    /// refused by [`Self::build_merge`]).
    fn check_group_member(&self, node: roxmltree::Node, t: usize) -> Result<(), SceneError> {
        let p = self.p;
        let tobj = &p.objects[t];
        if tobj.tag != Tag::Shape {
            return Err(self.err(
                node,
                format!(
                    "a shapegroup holds only <shape>s, found <{}>",
                    tobj.tag.name()
                ),
            ));
        }
        if matches!(tobj.kind.as_str(), "linearcurve" | "bsplinecurve") {
            return Err(self.err(
                node,
                format!("a shapegroup cannot contain a '{}' in caustica (instanced curves are not supported)", tobj.kind),
            ));
        }
        if matches!(tobj.kind.as_str(), "shapegroup" | "instance") {
            return Err(self.err(
                node,
                format!(
                    "a shapegroup cannot contain a '{}' (nested instancing is not supported, as in Mitsuba)",
                    tobj.kind
                ),
            ));
        }
        if tobj.kind == "merge" {
            for c in &tobj.children {
                let u = p.target(c)?;
                if p.objects[u].tag == Tag::Shape {
                    self.check_group_member(c.node, u)?;
                }
            }
        }
        Ok(())
    }

    /// `<shape type="instance">`: one scene shape per shape of the group.
    fn build_instance(&mut self, o: usize, name: &str) -> Result<(), SceneError> {
        let p = self.p;
        let obj = &p.objects[o];
        let mut pr = Params::new(p, o);
        let to_world = pr.transform("to_world")?.unwrap_or(Mat4::IDENTITY);
        let to_world_node = pr.node("to_world");
        pr.finish()?;
        let mut group = None;
        for child in &obj.children {
            let t = p.target(child)?;
            let tobj = &p.objects[t];
            if tobj.tag != Tag::Shape || tobj.kind != "shapegroup" {
                return Err(self.err(
                    child.node,
                    format!(
                        "instance '{name}' takes one <ref id=\"...\"/> to a shapegroup, found {}",
                        super::super::parse::describe(tobj.node)
                    ),
                ));
            }
            if group.is_some() {
                return Err(self.err(
                    child.node,
                    format!("instance '{name}' refers to more than one shapegroup"),
                ));
            }
            group = Some(t);
        }
        let Some(g) = group else {
            return Err(self.err(
                obj.node,
                format!("instance '{name}' needs a <ref id=\"...\"/> to a shapegroup"),
            ));
        };
        let members = self.group(g)?;
        let m = DAffine3::from_mat4(to_world.as_dmat4());
        for (k, mem) in members.iter().enumerate() {
            let inst = Instance::new(mem.geometry.clone(), m).ok_or_else(|| {
                self.err(
                    to_world_node,
                    format!("instance '{name}': to_world must be invertible and finite"),
                )
            })?;
            let geometry = Geometry::Instance(inst);
            geometry
                .check_range(&format!("instance '{name}'"))
                .map_err(|e| self.err(obj.node, e))?;
            self.shapes.push(Shape {
                geometry,
                bsdf: mem.bsdf,
                emitter: None,
                flip_normals: mem.flip_normals,
                name: format!("{name}/{}#{k}", mem.name),
            });
        }
        Ok(())
    }

    /// `<shape type="merge">` (Mitsuba 3's `merge.cpp`): its child shapes,
    /// which Mitsuba collapses into one mesh per (BSDF, media, emitter)
    /// for its acceleration structure, are built as the scene's own
    /// shapes. The image is the same; it takes no properties (Mitsuba's
    /// refuses `to_world` and the rest as unqueried).
    fn build_merge(&mut self, o: usize) -> Result<(), SceneError> {
        let p = self.p;
        let obj = &p.objects[o];
        Params::new(p, o).finish()?;
        for child in &obj.children {
            let t = p.target(child)?;
            let tobj = &p.objects[t];
            if tobj.tag != Tag::Shape {
                return Err(self.err(
                    child.node,
                    format!(
                        "a merge shape holds only <shape>s, found <{}>",
                        tobj.tag.name()
                    ),
                ));
            }
            let before = self.shapes.len();
            self.build_shape(t)?;
            if tobj.kind != "merge" {
                self.merged_shapes += self.shapes.len() - before;
                if self.merged_shapes > MAX_MERGED_SHAPES {
                    return Err(self.err(
                        child.node,
                        format!("more than {MAX_MERGED_SHAPES} shapes built inside merges (each use of a referenced merge repeats its shapes); caustica takes at most that many"),
                    ));
                }
            }
        }
        Ok(())
    }

    pub(super) fn build_shape(&mut self, o: usize) -> Result<(), SceneError> {
        let p = self.p;
        let obj = &p.objects[o];
        if obj.kind == "shapegroup" {
            // Renders only through its instances; built (and checked) once.
            if obj.id.is_none() {
                return Err(self.err(
                    obj.node,
                    "a shapegroup needs an id for instances to refer to",
                ));
            }
            self.group(o)?;
            return Ok(());
        }
        if obj.kind == "merge" {
            return self.build_merge(o);
        }
        if obj.kind == "instance" {
            let (line, _) = obj.pos;
            let name = obj.id.clone().unwrap_or_else(|| format!("instance@{line}"));
            return self.build_instance(o, &name);
        }
        let (line, _) = obj.pos;
        let name = obj
            .id
            .clone()
            .unwrap_or_else(|| format!("{}@{line}", obj.kind));
        let mut pr = Params::new(p, o);
        let to_world = pr.transform("to_world")?.unwrap_or(Mat4::IDENTITY);
        let to_world_node = pr.node("to_world");
        let flip_normals = pr.boolean("flip_normals", false)?;

        enum Src {
            File {
                path: PathBuf,
                ply: bool,
                flip_tex_coords: bool,
                /// `Some(shape_index)` for a `.serialized` file.
                serialized: Option<i64>,
            },
            Cylinder {
                p0: Vec3,
                p1: Vec3,
                radius: f64,
            },
            /// A built-in mesh; `flat_analytic` for Mitsuba's analytic planar
            /// shapes (rectangle, disk), whose normal is the transformed +z.
            Builtin {
                mesh: TriangleMesh,
                flat_analytic: bool,
            },
            Sphere {
                center: Vec3,
                radius: f64,
            },
            Curves {
                path: PathBuf,
                basis: crate::scene::curve::CurveBasis,
            },
            SdfGrid {
                path: PathBuf,
                normals: SdfNormals,
            },
        }
        let mut face_normals = false;
        let src = match obj.kind.as_str() {
            "obj" | "ply" | "serialized" => {
                let ply = obj.kind == "ply";
                let serialized = if obj.kind == "serialized" {
                    Some(pr.integer("shape_index")?.unwrap_or(0))
                } else {
                    None
                };
                let filename = pr.string("filename")?.ok_or_else(|| {
                    self.err(
                        obj.node,
                        format!("shape type '{}' needs <string name=\"filename\" value=\"...\"/>", obj.kind),
                    )
                })?;
                face_normals = pr.boolean("face_normals", false)?;
                let flip_tex_coords = if ply || serialized.is_some() {
                    false
                } else {
                    pr.boolean("flip_tex_coords", true)?
                };
                let path = p.resolve(&filename);
                Src::File {
                    path,
                    ply,
                    flip_tex_coords,
                    serialized,
                }
            }
            "cylinder" => Src::Cylinder {
                p0: pr.point("p0")?.unwrap_or(Vec3::ZERO),
                p1: pr.point("p1")?.unwrap_or(Vec3::Z),
                radius: pr.float("radius")?.unwrap_or(1.0),
            },
            "rectangle" => Src::Builtin {
                mesh: builtin::rectangle(),
                flat_analytic: true,
            },
            "disk" => Src::Builtin {
                mesh: builtin::disk(),
                flat_analytic: true,
            },
            "cube" => {
                // Mitsuba's cube is a mesh, so it takes the mesh parameter
                // `face_normals` (its normals are flat either way).
                face_normals = pr.boolean("face_normals", false)?;
                Src::Builtin {
                    mesh: builtin::cube(),
                    flat_analytic: false,
                }
            }
            "sphere" => Src::Sphere {
                center: pr.point("center")?.unwrap_or(Vec3::ZERO),
                radius: pr.float("radius")?.unwrap_or(1.0),
            },
            "linearcurve" | "bsplinecurve" => {
                let filename = pr.string("filename")?.ok_or_else(|| {
                    self.err(
                        obj.node,
                        format!("shape type '{}' needs <string name=\"filename\" value=\"...\"/>", obj.kind),
                    )
                })?;
                // Mitsuba's Shape parameter, without effect on a curve.
                let _ = pr.float("silhouette_sampling_weight")?;
                Src::Curves {
                    path: p.resolve(&filename),
                    basis: if obj.kind == "linearcurve" {
                        crate::scene::curve::CurveBasis::Linear
                    } else {
                        crate::scene::curve::CurveBasis::BSpline
                    },
                }
            }
            "sdfgrid" => {
                let filename = pr.string("filename")?.ok_or_else(|| {
                    self.err(
                        obj.node,
                        "shape type 'sdfgrid' needs <string name=\"filename\" value=\"...\"/> (a one-channel .vol grid)",
                    )
                })?;
                let normals = match pr.string("normals")?.as_deref() {
                    None | Some("smooth") => SdfNormals::Smooth,
                    Some("analytic") => SdfNormals::Analytic,
                    Some(s) => {
                        return Err(self.err(
                            pr.node("normals"),
                            format!("shape type 'sdfgrid': normals must be 'analytic' or 'smooth', got '{s}'"),
                        ))
                    }
                };
                Src::SdfGrid {
                    path: p.resolve(&filename),
                    normals,
                }
            }
            other => {
                return Err(self.err(
                    obj.node,
                    format!("unsupported shape type '{other}'{}; supported: obj, ply, serialized, rectangle, cube, disk, sphere, cylinder, linearcurve, bsplinecurve, sdfgrid, shapegroup, instance", case_hint(other, SHAPE_TYPES)),
                ))
            }
        };
        let mut file_attributes: Option<(Vec<mesh_io::PlyAttribute>, Vec<u32>)> = None;
        let radius_node = pr.node("radius");
        let filename_node = pr.node("filename");
        pr.finish()?;

        // Nested BSDF / area emitter.
        let mut bsdf = None;
        let mut area: Option<usize> = None;
        let mut boundary = crate::media::Boundary::default();
        let mut seen_media = [false; 2];
        for child in &obj.children {
            let t = p.target(child)?;
            let tobj = &p.objects[t];
            match (tobj.tag, &child.kind) {
                (Tag::Medium, _) => {
                    let side = match child.name.as_deref() {
                        Some("interior") => 0,
                        Some("exterior") => 1,
                        other => {
                            return Err(self.err(
                                child.node,
                                format!(
                                    "a medium in shape '{name}' must be named \"interior\" or \"exterior\" (name=\"...\"), found {}",
                                    other.map_or("no name".to_string(), |n| format!("name \"{n}\""))
                                ),
                            ))
                        }
                    };
                    if seen_media[side] {
                        return Err(self.err(
                            child.node,
                            format!("shape '{name}' has more than one {} medium", ["interior", "exterior"][side]),
                        ));
                    }
                    seen_media[side] = true;
                    let m = Some(self.medium_index(t)?);
                    if side == 0 {
                        boundary.interior = m;
                    } else {
                        boundary.exterior = m;
                    }
                }
                (Tag::Bsdf, _) => {
                    if bsdf.is_some() {
                        return Err(self.err(child.node, format!("shape '{name}' has more than one bsdf")));
                    }
                    bsdf = Some(self.bsdf_index(t)?);
                }
                (Tag::Emitter, kind) => {
                    if area.is_some() {
                        return Err(self.err(child.node, format!("shape '{name}' has more than one emitter")));
                    }
                    if let ChildKind::Ref(id) = kind {
                        if let Some(other) = self.attached.get(&t) {
                            return Err(self.err(
                                child.node,
                                format!("<ref id=\"{id}\">: the emitter is already attached to shape '{other}'; an area emitter belongs to one shape (declare one per shape)"),
                            ));
                        }
                        self.attached.insert(t, name.clone());
                    }
                    area = Some(t);
                }
                (tag, ChildKind::Ref(id)) => {
                    return Err(self.err(
                        child.node,
                        format!("<ref id=\"{id}\"> refers to a <{}>; only bsdfs, media and area emitters can be referenced from a shape", tag.name()),
                    ))
                }
                (tag, _) => {
                    return Err(self.err(
                        child.node,
                        format!("<{}> cannot be nested inside a <shape>", tag.name()),
                    ))
                }
            }
        }
        let radiance = match area {
            None => None,
            Some(e) => {
                let eobj = &p.objects[e];
                if eobj.kind != "area" {
                    return Err(self.err(
                        eobj.node,
                        format!(
                            "emitter type '{}' cannot be attached to a shape; only 'area'",
                            eobj.kind
                        ),
                    ));
                }
                let mut er = Params::new(p, e);
                let mut used = vec![false; eobj.children.len()];
                let r = self.color_texture(&mut er, e, &mut used, "radiance", 1.0, None)?;
                er.sampling_weight()?;
                er.finish()?;
                if let Some(i) = used.iter().position(|u| !u) {
                    let c = &eobj.children[i];
                    let what = self.describe_child(c)?;
                    return Err(self.err(
                        c.node,
                        format!("emitter type 'area' does not take the nested {what}"),
                    ));
                }
                if r.needs_position() {
                    return Err(self.err(
                        eobj.node,
                        "area emitter: a 'volume' radiance texture is not supported; a bitmap or checkerboard texture is",
                    ));
                }
                if let Texture::MeshAttribute(m) = &r {
                    return Err(self.err(
                        eobj.node,
                        format!("area emitter: a mesh_attribute radiance (\"{}\") is not supported; a bitmap or checkerboard texture is", m.name),
                    ));
                }
                Some(match r {
                    Texture::Constant(c) => (c, None, e),
                    t => (Vec3::ONE, Some(t), e),
                })
            }
        };
        // Where a textured emitter's uv would not be Mitsuba's.
        let textured_node = radiance
            .as_ref()
            .and_then(|r| r.1.as_ref().map(|_| p.objects[r.2].node));

        // Mitsuba's `sdfgrid` reads `flip_normals` (every shape does) and
        // never applies it.
        let flip_normals = flip_normals && !matches!(src, Src::SdfGrid { .. });
        let geometry = match src {
            Src::SdfGrid { path, normals } => {
                if radiance.is_some() {
                    return Err(self.err(
                        obj.node,
                        format!("shape '{name}': an sdfgrid cannot carry an area emitter (as in Mitsuba 3: it has no area to sample)"),
                    ));
                }
                let what = |e: String| {
                    self.err(
                        filename_node,
                        format!("sdfgrid '{name}': grid file '{}': {e}", path.display()),
                    )
                };
                let grid = crate::media::grid::Grid::load(&path).map_err(what)?;
                if grid.channels != 1 {
                    return Err(what(format!(
                        "{} channels, an sdfgrid reads 1 (the signed distance)",
                        grid.channels
                    )));
                }
                let m = DAffine3::from_mat4(to_world.as_dmat4());
                let g = SdfGrid::new(grid.res, grid.data, m, normals).map_err(what)?;
                Geometry::SdfGrid(Arc::new(g))
            }
            Src::Curves { path, basis } => {
                if radiance.is_some() {
                    return Err(self.err(
                        obj.node,
                        format!("shape '{name}': a {} cannot carry an area emitter in caustica (it cannot be sampled by area)", basis.name()),
                    ));
                }
                let text = crate::memory::read_regular_file(&path)
                    .and_then(|b| String::from_utf8(b).map_err(std::io::Error::other))
                    .map_err(|e| {
                        self.err(
                            filename_node,
                            format!(
                                "{} '{name}': cannot read the curve file '{}': {e}",
                                basis.name(),
                                path.display()
                            ),
                        )
                    })?;
                let c =
                    crate::scene::curve::Curves::parse(&text, basis, &to_world).map_err(|e| {
                        self.err(
                            filename_node,
                            format!(
                                "{} '{name}': curve file '{}', {e}",
                                basis.name(),
                                path.display()
                            ),
                        )
                    })?;
                Geometry::Curves(std::sync::Arc::new(c))
            }
            Src::Cylinder { p0, p1, radius } => {
                let similar = transform::uniform_scale(&to_world).is_some();
                if !similar && radiance.is_some() {
                    return Err(self.err(
                        to_world_node,
                        format!("cylinder '{name}': an emitting cylinder's to_world must be a similarity transform (rotation, uniform scale, translation); non-uniform scale or shear is supported only without an area emitter"),
                    ));
                }
                // Mitsuba intersects a cylinder in its object space, so a
                // non-uniform scale or shear makes an elliptic (or oblique)
                // cylinder: placed as an instance of the object-space
                // cylinder, whose hit, normal (inverse transpose) and uv are
                // computed in that space as Mitsuba's are.
                let m = DAffine3::from_mat4(to_world.as_dmat4());
                let local = if similar { m } else { DAffine3::IDENTITY };
                let c = Cylinder::new(local, p0.as_dvec3(), p1.as_dvec3(), radius).ok_or_else(|| {
                    self.err(
                        obj.node,
                        format!("cylinder '{name}': needs a positive finite radius (got {radius}) and p0 != p1 (got {p0} and {p1})"),
                    )
                })?;
                if similar {
                    Geometry::Cylinder(c)
                } else {
                    let child = std::sync::Arc::new(Geometry::Cylinder(c));
                    let inst = Instance::new(child, m).ok_or_else(|| {
                        self.err(
                            to_world_node,
                            format!("cylinder '{name}': to_world must be invertible and finite"),
                        )
                    })?;
                    Geometry::Instance(inst)
                }
            }
            Src::Sphere { center, radius } => {
                if !(radius > 0.0 && radius.is_finite()) {
                    return Err(self.err(
                        radius_node,
                        format!(
                            "sphere '{name}': radius must be positive and finite, got {radius}"
                        ),
                    ));
                }
                let scale = transform::uniform_scale(&to_world).ok_or_else(|| {
                    self.err(
                        to_world_node,
                        format!("sphere '{name}': to_world must be a similarity transform (rotation, uniform scale, translation); non-uniform scale or shear is not supported"),
                    )
                })?;
                let c = to_world.transform_point3(center);
                let r = radius as f32 * scale;
                if !c.is_finite() || r <= 0.0 || !r.is_finite() {
                    return Err(self.err(
                        obj.node,
                        format!("sphere '{name}': center or radius is not finite after to_world"),
                    ));
                }
                // Mitsuba takes the sphere's uv and tangents in its object
                // space (`to_object(p)`), so a rotation (or mirroring) turns
                // the texture with the sphere. A rotated sphere without an
                // emitter is placed as an instance of the object-space
                // sphere, whose interaction is computed in that space; an
                // emitting sphere stays analytic in world space (its
                // sampling needs the centre), so a textured one must be
                // unrotated for its uv to be Mitsuba's.
                let lin = glam::Mat3::from_mat4(to_world) * (1.0 / scale);
                let rotated = !lin.abs_diff_eq(glam::Mat3::IDENTITY, 1e-6);
                if let (true, Some(n)) = (rotated, textured_node) {
                    return Err(self.err(
                        n,
                        format!("sphere '{name}': a textured area emitter on a rotated or mirrored sphere is not supported (its uv would be taken in world space, Mitsuba's in object space); rotate the texture with to_uv instead"),
                    ));
                }
                if rotated && radiance.is_none() {
                    let child = std::sync::Arc::new(Geometry::Sphere {
                        center,
                        radius: radius as f32,
                    });
                    let m = DAffine3::from_mat4(to_world.as_dmat4());
                    let inst = Instance::new(child, m).ok_or_else(|| {
                        self.err(
                            to_world_node,
                            format!("sphere '{name}': to_world must be invertible and finite"),
                        )
                    })?;
                    Geometry::Instance(inst)
                } else {
                    Geometry::Sphere {
                        center: c,
                        radius: r,
                    }
                }
            }
            Src::Builtin {
                mut mesh,
                flat_analytic,
            } => {
                if face_normals {
                    mesh.normals = None;
                }
                transform::transform_mesh(&mut mesh, &to_world)
                    .map_err(|e| self.err(to_world_node, format!("shape '{name}': {e}")))?;
                if flat_analytic && transform::flips_handedness(&to_world) {
                    // Mitsuba's analytic rectangle and disk take their normal
                    // from to_world applied to +z as a normal; keep the
                    // triangles' winding consistent with it.
                    for t in &mut mesh.indices {
                        t.swap(1, 2);
                    }
                }
                let (mesh, _dropped) = mesh_io::finish_mesh(mesh, false)
                    .map_err(|e| self.err(obj.node, format!("shape '{name}': {e}")))?;
                Geometry::Mesh(mesh)
            }
            Src::File {
                path,
                ply,
                flip_tex_coords,
                serialized: shape_index,
            } => {
                let how = match (shape_index, ply) {
                    (Some(k), _) => MeshRead::Serialized(k),
                    (None, true) => MeshRead::Ply,
                    (None, false) => MeshRead::Obj(flip_tex_coords),
                };
                let context = format!(" (mesh of shape '{name}' at {})", p.place(o));
                let key = (path.clone(), how);
                let parsed = match self.meshes.remove(&key) {
                    Some((m, n)) if n > 1 => {
                        let copy = m.clone();
                        self.meshes.insert(key, (m, n - 1));
                        copy
                    }
                    Some((m, _)) => m,
                    None => {
                        let bytes = crate::memory::read_regular_file(&path).map_err(|e| {
                            self.err(
                                filename_node,
                                format!(
                                    "shape '{name}': cannot open mesh file '{}': {e}",
                                    path.display()
                                ),
                            )
                        })?;
                        parse_mesh(&bytes, &path, how)
                    }
                };
                let (mut mesh, attributes) = parsed.map_err(|mut e| {
                    e.message += &context;
                    e
                })?;
                if face_normals {
                    mesh.normals = None;
                }
                transform::transform_mesh(&mut mesh, &to_world)
                    .map_err(|e| self.err(to_world_node, format!("shape '{name}': {e}")))?;
                if radiance.is_none() && mesh_io::zero_area(&mesh) {
                    // Mitsuba 3 loads a mesh of zero-area triangles and
                    // never hits it: the shape adds nothing to the scene.
                    // (With an area emitter Mitsuba refuses it, "no
                    // probability mass", as finish_mesh_kept does below.)
                    return Ok(());
                }
                let (mesh, kept) =
                    mesh_io::finish_mesh_kept(mesh, !face_normals).map_err(|e| SceneError {
                        file: Some(path.clone()),
                        line: None,
                        column: None,
                        message: format!("{e}{context}"),
                    })?;
                file_attributes = Some((attributes, kept));
                Geometry::Mesh(mesh)
            }
        };

        let bsdf = match bsdf {
            Some(b) => b,
            None => self.default_bsdf(radiance.is_some()),
        };
        geometry
            .check_range(&format!("shape '{name}'"))
            .map_err(|e| self.err(obj.node, e))?;
        let index = self.shapes.len();
        if let (Some((attributes, kept)), Geometry::Mesh(m)) = (&file_attributes, &geometry) {
            self.bind_shape_attributes(index, &name, obj.node, bsdf, m, attributes, kept)?;
        }
        if let (Geometry::Instance(_), Some(n)) = (&geometry, textured_node) {
            return Err(self.err(
                n,
                format!("shape '{name}': a textured area emitter on an instance (a cylinder with a non-uniform scale or shear) is not supported; only on meshes, spheres and cylinders"),
            ));
        }
        let emitter = radiance.map(|(radiance, texture, _)| {
            self.emitters.push(Emitter::Area {
                shape: index,
                radiance,
                texture,
            });
            self.emitters.len() - 1
        });
        self.shapes.push(Shape {
            geometry,
            bsdf,
            emitter,
            flip_normals,
            name,
        });
        if boundary != crate::media::Boundary::default() {
            self.shape_media.insert(index, boundary);
        }
        Ok(())
    }
}

/// The shape plugins, as Mitsuba 3 spells them.
const SHAPE_TYPES: &[&str] = &[
    "obj",
    "ply",
    "serialized",
    "rectangle",
    "cube",
    "disk",
    "sphere",
    "cylinder",
    "linearcurve",
    "bsplinecurve",
    "sdfgrid",
    "shapegroup",
    "instance",
    "merge",
];

/// For a plugin name that differs from a known one only in case (the
/// `Rectangle` of Mitsuba's `docs/scenes/principled_blend_creation`): the
/// name meant, and that Mitsuba 3, whose plugin names are case-sensitive,
/// refuses the file too ("Plugin not found").
pub(super) fn case_hint(name: &str, known: &[&str]) -> String {
    match known.iter().find(|k| k.eq_ignore_ascii_case(name)) {
        Some(k) => format!(
            " (plugin names are case-sensitive: did you mean '{k}'? Mitsuba 3 refuses '{name}' too)"
        ),
        None => String::new(),
    }
}
