//! Shapes with their nested BSDF and area emitter: one match arm per type in
//! [`Builder::build_shape`].

use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3};

use super::super::super::{
    builtin, mesh_io, transform, Emitter, Geometry, SceneError, Shape, TriangleMesh,
};
use super::super::params::Params;
use super::super::parse::{position, ChildKind, Tag};
use super::Builder;

impl<'p, 'a, 'i> Builder<'p, 'a, 'i> {
    pub(super) fn build_shape(&mut self, o: usize) -> Result<(), SceneError> {
        let p = self.p;
        let obj = &p.objects[o];
        let (line, _) = position(p.doc, obj.node);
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
        }
        let mut face_normals = false;
        let src = match obj.kind.as_str() {
            "obj" | "ply" => {
                let ply = obj.kind == "ply";
                let filename = pr.string("filename")?.ok_or_else(|| {
                    self.err(
                        obj.node,
                        format!("shape type '{}' needs <string name=\"filename\" value=\"...\"/>", obj.kind),
                    )
                })?;
                face_normals = pr.boolean("face_normals", false)?;
                let flip_tex_coords = if ply {
                    false
                } else {
                    pr.boolean("flip_tex_coords", true)?
                };
                let path = Path::new(&filename);
                let path = if path.is_absolute() {
                    path.to_path_buf()
                } else {
                    self.base_dir.join(path)
                };
                Src::File {
                    path,
                    ply,
                    flip_tex_coords,
                }
            }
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
            other => {
                return Err(self.err(
                    obj.node,
                    format!("unsupported shape type '{other}'; supported: obj, ply, rectangle, cube, disk, sphere"),
                ))
            }
        };
        let radius_node = pr.node("radius");
        let filename_node = pr.node("filename");
        pr.finish()?;

        // Nested BSDF / area emitter.
        let mut bsdf = None;
        let mut area: Option<usize> = None;
        for child in &obj.children {
            let t = p.target(child)?;
            let tobj = &p.objects[t];
            match (tobj.tag, &child.kind) {
                (Tag::Bsdf, _) => {
                    if bsdf.is_some() {
                        return Err(self.err(child.node, format!("shape '{name}' has more than one bsdf")));
                    }
                    bsdf = Some(self.bsdf_index(t)?);
                }
                (Tag::Emitter, ChildKind::Nested(_)) => {
                    if area.is_some() {
                        return Err(self.err(child.node, format!("shape '{name}' has more than one emitter")));
                    }
                    area = Some(t);
                }
                (tag, ChildKind::Ref(id)) => {
                    return Err(self.err(
                        child.node,
                        format!("<ref id=\"{id}\"> refers to a <{}>; only bsdfs can be referenced in this subset", tag.name()),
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
                let r = er.color("radiance", 1.0, None)?;
                er.finish()?;
                self.no_children(e)?;
                Some(r)
            }
        };

        let geometry = match src {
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
                Geometry::Sphere {
                    center: c,
                    radius: r,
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
            } => {
                let bytes = std::fs::read(&path).map_err(|e| {
                    self.err(
                        filename_node,
                        format!(
                            "shape '{name}': cannot open mesh file '{}': {e}",
                            path.display()
                        ),
                    )
                })?;
                let (sl, sc) = position(p.doc, obj.node);
                let context = match &p.file {
                    Some(f) => format!(" (mesh of shape '{name}' at {}:{sl}:{sc})", f.display()),
                    None => format!(" (mesh of shape '{name}' at line {sl}, col {sc})"),
                };
                let parsed = if ply {
                    mesh_io::parse_ply(&bytes, &path)
                } else {
                    mesh_io::parse_obj(&bytes, &path, flip_tex_coords)
                };
                let mut mesh = parsed.map_err(|mut e| {
                    e.message += &context;
                    e
                })?;
                if face_normals {
                    mesh.normals = None;
                }
                transform::transform_mesh(&mut mesh, &to_world)
                    .map_err(|e| self.err(to_world_node, format!("shape '{name}': {e}")))?;
                let (mesh, _dropped) =
                    mesh_io::finish_mesh(mesh, !face_normals).map_err(|e| SceneError {
                        file: Some(path.clone()),
                        line: None,
                        column: None,
                        message: format!("{e}{context}"),
                    })?;
                Geometry::Mesh(mesh)
            }
        };

        let bsdf = match bsdf {
            Some(b) => b,
            None => self.default_bsdf(),
        };
        let index = self.shapes.len();
        let emitter = radiance.map(|radiance| {
            self.emitters.push(Emitter::Area {
                shape: index,
                radiance,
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
        Ok(())
    }
}
