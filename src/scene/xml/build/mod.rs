//! Pass 3, build: turn the linked objects into the renderer's [`Scene`].
//! Each plugin queries the parameters it knows; any parameter left over is an
//! error (Mitsuba's "unreferenced property" rule), as is any plugin type
//! outside the subset. One file per plugin kind; adding a plugin type is one
//! match arm in the `make_*` function of its kind's file.

pub(super) mod attributes;
mod bsdf;
mod conductor_ior;
mod emitter;
mod film;
mod integrator;
mod medium;
mod meshes;
pub(super) use meshes::decode_meshes;
mod principled;
mod rfilter;
mod sampler;
mod sensor;
mod shape;
mod texture;
pub(super) use texture::decode_bitmaps;

use std::collections::HashMap;

use roxmltree::Node;

use super::super::texture::Texture;
use super::super::{Bsdf, Emitter, Scene, SceneError, Shape};
use super::link::Parsed;
use super::params::Params;
use super::parse::{describe, Child, ChildKind, Tag};

pub(super) struct Builder<'p, 'a, 'i> {
    pub(super) p: &'p Parsed<'a, 'i>,
    pub(super) shapes: Vec<Shape>,
    pub(super) bsdfs: Vec<Bsdf>,
    pub(super) emitters: Vec<Emitter>,
    /// Object index -> index in `bsdfs`, so a referenced BSDF is built once.
    pub(super) bsdf_cache: HashMap<usize, usize>,
    pub(super) default_bsdf: Option<usize>,
    pub(super) default_emitter_bsdf: Option<usize>,
    /// Object index -> texture, so a referenced image is decoded once.
    pub(super) textures: HashMap<usize, Texture>,
    /// Images decoded in parallel before the build ([`texture::decode_bitmaps`]).
    pub(super) decoded: texture::Decoded,
    /// Mesh files parsed in parallel before the build ([`meshes::decode_meshes`]).
    pub(super) meshes: meshes::Meshes,
    /// Object index of a `shapegroup` -> its shapes, built once.
    pub(super) groups: HashMap<usize, std::sync::Arc<Vec<shape::GroupMember>>>,
    /// Area emitter object -> the shape it is attached to (a referenced
    /// emitter belongs to one shape only, as in Mitsuba).
    pub(super) attached: HashMap<usize, String>,
    /// The scene's participating media, in the order they are built.
    pub(super) media: Vec<crate::media::Medium>,
    /// Object index of a `<medium>` -> index in `media`, so a referenced
    /// medium is built once.
    pub(super) medium_cache: HashMap<usize, usize>,
    /// Shape index -> the media it bounds (shapes naming a medium only).
    pub(super) shape_media: HashMap<usize, crate::media::Boundary>,
    /// The medium the sensor sits in.
    pub(super) camera_medium: Option<usize>,
    /// Shapes built so far as children of `merge`s, each use of a
    /// referenced merge counted again (bounded by [`shape::MAX_MERGED_SHAPES`]).
    pub(super) merged_shapes: usize,
    /// Which BSDFs and textures use `mesh_attribute` textures, and the
    /// shapes' attribute data bound to them.
    pub(super) attrs: attributes::AttrUses<'a, 'i>,
}

impl<'p, 'a, 'i> Builder<'p, 'a, 'i> {
    pub(super) fn err(&self, node: Node, msg: impl Into<String>) -> SceneError {
        self.p.err(node, msg)
    }

    /// How a message names nested object `c`: its element (as `describe`
    /// gives it) and the `name` it was given, e.g. for a child a plugin
    /// does not take.
    pub(super) fn describe_child(&self, c: &Child) -> Result<String, SceneError> {
        let what = describe(self.p.objects[self.p.target(c)?].node);
        Ok(match &c.name {
            Some(n) => format!("{what} (name=\"{n}\")"),
            None => what,
        })
    }

    /// Error unless the object has no nested objects or references.
    pub(super) fn no_children(&self, o: usize) -> Result<(), SceneError> {
        let obj = &self.p.objects[o];
        if let Some(c) = obj.children.first() {
            return Err(self.err(
                c.node,
                format!(
                    "{} cannot contain {} in this subset",
                    describe(obj.node),
                    describe(c.node)
                ),
            ));
        }
        Ok(())
    }

    pub(super) fn build(&mut self, root: usize) -> Result<Scene, SceneError> {
        let p = self.p;
        let scene = &p.objects[root];
        let mut props = Params::new(p, root);
        // Mitsuba's scene-wide Embree flag (src/render/scene_embree.inl).
        let embree_use_robust_intersections =
            props.boolean("embree_use_robust_intersections", false)?;
        props.finish()?;
        let mut sensor = None;
        let mut integrator = None;
        let mut have_env = false;
        // Objects some `<ref>` points at: a top-level emitter, sampler or
        // film declared with an id is built where it is referenced (Mitsuba's
        // cbox declares its area emitter at the top level and refers to it
        // from the luminaire).
        let referenced: std::collections::HashSet<usize> = p
            .objects
            .iter()
            .flat_map(|o| o.children.iter())
            .filter_map(|c| match &c.kind {
                ChildKind::Ref(id) => p.ids.get(id).copied(),
                ChildKind::Nested(_) => None,
            })
            .collect();
        for child in &scene.children {
            let c = match child.kind {
                ChildKind::Nested(c) => c,
                ChildKind::Ref(_) => {
                    return Err(self.err(
                        child.node,
                        "<ref> at the top level of the scene is not supported; refer to BSDFs from inside a <shape>",
                    ))
                }
            };
            let obj = &p.objects[c];
            if referenced.contains(&c)
                && matches!(
                    obj.tag,
                    Tag::Emitter | Tag::Film | Tag::Sampler | Tag::RFilter
                )
            {
                continue;
            }
            match obj.tag {
                Tag::Shape => self.build_shape(c)?,
                // Built (and so checked) even if nothing refers to it, as in
                // Mitsuba.
                Tag::Bsdf => {
                    self.bsdf_index(c)?;
                }
                Tag::Emitter => {
                    let e = self.make_emitter(c)?;
                    if matches!(e, Emitter::Constant { .. } | Emitter::Envmap { .. }) {
                        if have_env {
                            return Err(self.err(
                                obj.node,
                                "only one environment emitter can be specified per scene",
                            ));
                        }
                        have_env = true;
                    }
                    self.emitters.push(e);
                }
                Tag::Sensor => {
                    if sensor.is_some() {
                        return Err(self.err(
                            obj.node,
                            "more than one <sensor>: this renderer supports a single camera",
                        ));
                    }
                    sensor = Some(self.make_sensor(c)?);
                }
                Tag::Integrator => {
                    if integrator.is_some() {
                        return Err(
                            self.err(obj.node, "only one integrator can be specified per scene")
                        );
                    }
                    integrator = Some(self.make_integrator(c)?);
                }
                Tag::Film | Tag::Sampler | Tag::RFilter => {
                    return Err(self.err(
                        obj.node,
                        format!(
                            "<{}> must be nested inside a <sensor> (or given an id and referenced from one)",
                            obj.tag.name()
                        ),
                    ))
                }
                // Built (and so checked) even if nothing refers to it.
                Tag::Texture => {
                    self.texture(c)?;
                }
                // Built (and so checked) even if nothing refers to it.
                Tag::Medium | Tag::Phase | Tag::Volume => self.check_unattached(c)?,
                Tag::Scene => {}
            }
        }
        let (camera, film, sampler) = match sensor {
            Some(s) => s,
            None => self.default_sensor(scene.node)?,
        };
        self.bind_attributes()?;
        let camera_medium = self.camera_medium;
        Ok(Scene {
            shapes: std::mem::take(&mut self.shapes),
            bsdfs: std::mem::take(&mut self.bsdfs),
            emitters: std::mem::take(&mut self.emitters),
            camera,
            film,
            sampler,
            integrator: integrator.unwrap_or_default(),
            source: None,
            media: crate::media::SceneMedia {
                media: std::mem::take(&mut self.media),
                boundaries: self.boundaries(),
                camera: camera_medium,
            },
            embree_use_robust_intersections,
        })
    }
}
