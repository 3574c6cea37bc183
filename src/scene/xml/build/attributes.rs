//! Binding `mesh_attribute` textures to the shapes that use them
//! (`src/scene/mesh_attribute.rs`). While the scene is built, every use of a
//! mesh-attribute texture is logged; each BSDF and texture object keeps the
//! ones it used (so a referenced BSDF built once still tells each shape
//! what it reads), each mesh shape binds its file's attribute data to them,
//! and [`Builder::bind_attributes`] finally sets every texture's per-shape
//! table, refusing a shape whose BSDF reads an attribute it does not have.

use std::collections::HashMap;
use std::sync::Arc;

use roxmltree::Node;

use super::super::super::mesh_attribute::{AttrData, MeshAttribute};
use super::super::super::mesh_io::PlyAttribute;
use super::super::super::{Geometry, SceneError, TriangleMesh};
use super::Builder;

#[derive(Default)]
pub(in crate::scene::xml) struct AttrUses<'a, 'i> {
    /// Every use of a mesh-attribute texture, in build order.
    pub(super) log: Vec<Arc<MeshAttribute>>,
    /// Object (BSDF or texture) -> the mesh-attribute textures it uses.
    by_object: HashMap<usize, Vec<Arc<MeshAttribute>>>,
    /// BSDF index -> its object.
    pub(super) bsdf_object: HashMap<usize, usize>,
    /// Every mesh-attribute texture with its XML node.
    pub(super) all: Vec<(Arc<MeshAttribute>, Node<'a, 'i>)>,
    /// (texture, shape index, data).
    bindings: Vec<(Arc<MeshAttribute>, usize, AttrData)>,
}

impl AttrUses<'_, '_> {
    /// Object `o` is used again (from a cache): log its uses once more.
    pub(super) fn replay(&mut self, o: usize) {
        if let Some(v) = self.by_object.get(&o) {
            self.log.extend(v.iter().cloned());
        }
    }

    /// Object `o` was built while the log grew from `start`.
    pub(super) fn record(&mut self, o: usize, start: usize) {
        let mut v: Vec<Arc<MeshAttribute>> = Vec::new();
        for m in &self.log[start..] {
            if !v.iter().any(|x| Arc::ptr_eq(x, m)) {
                v.push(m.clone());
            }
        }
        if !v.is_empty() {
            self.by_object.insert(o, v);
        }
    }

    /// The mesh-attribute textures BSDF `i` reads.
    pub(super) fn of_bsdf(&self, i: usize) -> Vec<Arc<MeshAttribute>> {
        self.bsdf_object
            .get(&i)
            .and_then(|o| self.by_object.get(o))
            .cloned()
            .unwrap_or_default()
    }
}

impl<'p, 'a, 'i> Builder<'p, 'a, 'i> {
    /// Bind the attributes `file` brought (`kept`: which of the file's
    /// triangles `mesh` kept) to the mesh-attribute textures BSDF `bsdf`
    /// reads, for shape `shape`. Errors name the shape, the attribute and
    /// the attributes the file has.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn bind_shape_attributes(
        &mut self,
        shape: usize,
        shape_name: &str,
        node: Node<'a, 'i>,
        bsdf: usize,
        mesh: &TriangleMesh,
        file: &[PlyAttribute],
        kept: &[u32],
    ) -> Result<(), SceneError> {
        let used = self.attrs.of_bsdf(bsdf);
        if used.is_empty() {
            return Ok(());
        }
        let indices = Arc::new(mesh.indices.clone());
        for m in used {
            let Some(a) = file.iter().find(|a| a.name == m.name) else {
                let have: Vec<&str> = file.iter().map(|a| a.name.as_str()).collect();
                return Err(self.err(
                    node,
                    format!(
                        "shape '{shape_name}': its BSDF reads the mesh attribute \"{}\", which its mesh file does not have ({})",
                        m.name,
                        if have.is_empty() {
                            "it has no attributes".to_string()
                        } else {
                            format!("it has: {}", have.join(", "))
                        }
                    ),
                ));
            };
            let data = if m.is_face() {
                let mut v = Vec::with_capacity(kept.len() * a.dim);
                for &t in kept {
                    let t = t as usize;
                    v.extend_from_slice(&a.values[t * a.dim..(t + 1) * a.dim]);
                }
                AttrData {
                    dim: a.dim,
                    values: Arc::new(v),
                    indices: None,
                }
            } else {
                AttrData {
                    dim: a.dim,
                    values: Arc::new(a.values.clone()),
                    indices: Some(indices.clone()),
                }
            };
            self.attrs.bindings.push((m, shape, data));
        }
        Ok(())
    }

    /// Set every mesh-attribute texture's per-shape table; refuse a shape
    /// whose BSDF reads an attribute it was not bound to (a sphere, a
    /// built-in shape, an instance, a mesh format without attributes).
    pub(super) fn bind_attributes(&mut self) -> Result<(), SceneError> {
        if self.attrs.all.is_empty() {
            return Ok(());
        }
        for (si, s) in self.shapes.iter().enumerate() {
            for m in self.attrs.of_bsdf(s.bsdf) {
                let bound = self
                    .attrs
                    .bindings
                    .iter()
                    .any(|(t, i, _)| *i == si && Arc::ptr_eq(t, &m));
                if !bound {
                    let node = self
                        .attrs
                        .all
                        .iter()
                        .find(|(t, _)| Arc::ptr_eq(t, &m))
                        .map(|(_, n)| *n)
                        .expect("every mesh_attribute texture is listed");
                    let what = match &s.geometry {
                        Geometry::Mesh(_) => {
                            "a mesh without attributes (only PLY files carry them)"
                        }
                        Geometry::Instance(_) => {
                            "an instance (mesh attributes are read on plain meshes only)"
                        }
                        _ => "not a mesh",
                    };
                    return Err(self.err(
                        node,
                        format!(
                            "texture 'mesh_attribute' (\"{}\") is used by shape '{}', which is {what}",
                            m.name, s.name
                        ),
                    ));
                }
            }
        }
        let n = self.shapes.len();
        for (m, _) in &self.attrs.all {
            let mut table: Vec<Option<AttrData>> = vec![None; n];
            let (mut sum, mut rows) = (0.0f64, 0usize);
            for (t, si, d) in &self.attrs.bindings {
                if Arc::ptr_eq(t, m) {
                    let r = d.values.len() / d.dim.max(1);
                    sum += d.mean() * r as f64;
                    rows += r;
                    table[*si] = Some(d.clone());
                }
            }
            let _ = m.mean.set(if rows > 0 {
                (sum / rows as f64) as f32
            } else {
                0.0
            });
            let _ = m.table.set(table);
        }
        Ok(())
    }
}
