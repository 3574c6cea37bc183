//! Textures: colour parameters that may be a value or a nested/referenced
//! `<texture>`, and the texture plugins ([`Builder::texture`]).

use super::super::super::texture::{
    uv_transform, Bitmap, Checkerboard, FilterType, MeshAttribute, Texture, WrapMode,
};
use super::super::super::SceneError;
use super::super::link::Parsed;
use super::super::params::Params;
use super::super::parse::{describe, position, PValue, Tag};
use super::Builder;
use crate::media::Volume;
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::PathBuf;

/// Images decoded before the build: (resolved path, `raw`) -> the decoded
/// bitmap (or the decoder's message) and how many `bitmap` objects name it.
pub(in crate::scene::xml) type Decoded = HashMap<(PathBuf, bool), (Result<Bitmap, String>, usize)>;

/// Decodes, in parallel (one image per rayon task), the image of every
/// `<texture type="bitmap">` whose `filename` and `raw` are plain values;
/// the build then takes them from [`Builder::decoded`] in document order,
/// checking every parameter as before (a texture whose parameters are
/// wrong is still refused by the build with its own message, the decoder's
/// messages are kept word for word). Each file is decoded once per `raw`.
pub(in crate::scene::xml) fn decode_bitmaps(p: &Parsed) -> Decoded {
    let mut wanted: HashMap<(PathBuf, bool), usize> = HashMap::new();
    for obj in &p.objects {
        if obj.tag != Tag::Texture || obj.kind != "bitmap" {
            continue;
        }
        let prop = |name: &str| obj.props.iter().find(|q| q.name == name);
        let Some(PValue::Str(filename)) = prop("filename").map(|q| &q.value) else {
            continue;
        };
        let raw = match prop("raw").map(|q| &q.value) {
            None => false,
            Some(PValue::Boolean(b)) => *b,
            Some(_) => continue,
        };
        *wanted.entry((p.resolve(filename), raw)).or_default() += 1;
    }
    let keys: Vec<((PathBuf, bool), usize)> = wanted.into_iter().collect();
    keys.into_par_iter()
        .map(|((path, raw), n)| {
            let b = Bitmap::load(&path, raw, FilterType::Bilinear, WrapMode::Repeat);
            ((path, raw), (b, n))
        })
        .collect()
}

impl<'p, 'a, 'i> Builder<'p, 'a, 'i> {
    /// The child of object `o` that parameter `name` nests or references
    /// (`<texture name="...">`, `<volume name="...">`, `<ref name="...">`):
    /// its index among `o`'s children and its target object, or `None` when
    /// there is none. An error if `name` is also given as a value, or if the
    /// target is not a `tag` (`allowed` says what the parameter may be, as
    /// "a colour or a <texture>").
    pub(super) fn named_object(
        &self,
        pr: &mut Params<'p, 'a, 'i>,
        o: usize,
        name: &'static str,
        tag: Tag,
        allowed: &str,
    ) -> Result<Option<(usize, usize)>, SceneError> {
        let p = self.p;
        let Some((i, child)) = p.objects[o]
            .children
            .iter()
            .enumerate()
            .find(|(_, c)| c.name.as_deref() == Some(name))
        else {
            return Ok(None);
        };
        if pr.has(name) {
            let (l, c) = position(p.doc, pr.node(name));
            return Err(self.err(
                child.node,
                format!("parameter \"{name}\" is specified twice (first at line {l}, col {c})"),
            ));
        }
        pr.known.push(name);
        let t = p.target(child)?;
        let tobj = &p.objects[t];
        if tobj.tag != tag {
            return Err(self.err(
                child.node,
                format!(
                    "parameter '{name}' of {} must be {allowed}, found {}",
                    pr.what(),
                    describe(tobj.node)
                ),
            ));
        }
        Ok(Some((i, t)))
    }

    /// A colour parameter of object `o`: an `<rgb>`/`<float>`/`<spectrum>`
    /// value (range-checked as [`Params::color`] does), or a nested or
    /// referenced `<texture>` whose `name` is the parameter's, or `default`.
    pub(super) fn color_texture(
        &mut self,
        pr: &mut Params<'p, 'a, 'i>,
        o: usize,
        used: &mut [bool],
        name: &'static str,
        default: f32,
        max: Option<f32>,
    ) -> Result<Texture, SceneError> {
        match self.named_object(pr, o, name, Tag::Texture, "a colour or a <texture>")? {
            None => Ok(Texture::Constant(pr.color(name, default, max)?)),
            Some((i, t)) => {
                used[i] = true;
                self.texture(t)
            }
        }
    }

    /// A `<texture>` object, decoded once however often it is referenced.
    pub(super) fn texture(&mut self, t: usize) -> Result<Texture, SceneError> {
        if let Some(tex) = self.textures.get(&t) {
            let tex = tex.clone();
            self.attrs.replay(t);
            return Ok(tex);
        }
        let start = self.attrs.log.len();
        let tex = self.make_texture(t)?;
        self.attrs.record(t, start);
        Ok(tex)
    }

    fn make_texture(&mut self, t: usize) -> Result<Texture, SceneError> {
        let p = self.p;
        let obj = &p.objects[t];
        if obj.kind == "mesh_attribute" {
            let tex = self.mesh_attribute(t)?;
            self.textures.insert(t, tex.clone());
            return Ok(tex);
        }
        if obj.kind == "checkerboard" {
            let tex = self.checkerboard(t)?;
            self.textures.insert(t, tex.clone());
            return Ok(tex);
        }
        if obj.kind == "rawconstant" {
            let tex = self.rawconstant(t)?;
            self.textures.insert(t, tex.clone());
            return Ok(tex);
        }
        if obj.kind == "volume" {
            let tex = self.volume_texture(t)?;
            self.textures.insert(t, tex.clone());
            return Ok(tex);
        }
        if obj.kind != "bitmap" {
            return Err(self.err(
                obj.node,
                format!(
                    "unsupported texture type '{}'; supported: bitmap, checkerboard, rawconstant, mesh_attribute, volume",
                    obj.kind
                ),
            ));
        }
        let mut pr = Params::new(p, t);
        let filename = pr.string("filename")?.ok_or_else(|| {
            self.err(
                obj.node,
                "texture type 'bitmap' needs <string name=\"filename\" value=\"...\"/>",
            )
        })?;
        let filename_node = pr.node("filename");
        let filter = match pr.string("filter_type")? {
            None => FilterType::Bilinear,
            Some(s) => FilterType::parse(&s).map_err(|e| {
                self.err(
                    pr.node("filter_type"),
                    format!("texture type 'bitmap': {e}"),
                )
            })?,
        };
        let wrap = match pr.string("wrap_mode")? {
            None => WrapMode::Repeat,
            Some(s) => WrapMode::parse(&s).map_err(|e| {
                self.err(pr.node("wrap_mode"), format!("texture type 'bitmap': {e}"))
            })?,
        };
        let raw = pr.boolean("raw", false)?;
        // Mitsuba's storage format: "auto" and "variant" keep the texels at
        // the variant's precision (f32 here; see the texture module for
        // auto's half-precision 8-bit storage); "float16" rounds each texel
        // to half precision as Mitsuba stores it.
        let half = match pr.string("format")?.as_deref() {
            None | Some("auto") | Some("variant") => false,
            // Mitsuba 3.9.1 takes "fp16" too (its message names float16).
            Some("float16") | Some("fp16") => true,
            Some(other) => {
                return Err(self.err(
                    pr.node("format"),
                    format!(
                        "texture type 'bitmap': format \"{other}\" is not supported; supported: auto, variant, float16"
                    ),
                ))
            }
        };
        let to_uv = pr.transform("to_uv")?.map(|m| uv_transform(&m));
        pr.finish()?;
        self.no_children(t)?;
        let path = p.resolve(&filename);
        let key = (path.clone(), raw);
        let decoded = match self.decoded.remove(&key) {
            Some((b, n)) if n > 1 => {
                let copy = b.clone();
                self.decoded.insert(key, (b, n - 1));
                copy
            }
            Some((b, _)) => b,
            None => Bitmap::load(&path, raw, filter, wrap),
        };
        let bitmap = decoded.map_err(|e| {
            self.err(
                filename_node,
                format!(
                    "texture type 'bitmap': cannot load image '{}': {e}",
                    path.display()
                ),
            )
        })?;
        let mut bitmap = bitmap;
        bitmap.filter = filter;
        bitmap.wrap = wrap;
        if half {
            bitmap.round_to_half();
        }
        if let Some(m) = to_uv {
            bitmap.to_uv = m;
        }
        let tex = Texture::Bitmap(std::sync::Arc::new(bitmap));
        self.textures.insert(t, tex.clone());
        Ok(tex)
    }

    /// `<texture type="mesh_attribute">` (`src/scene/mesh_attribute.rs`):
    /// `name` and `scale`; bound to the attribute data of the shapes whose
    /// BSDF uses it when the scene is complete ([`Builder::bind_attributes`]).
    fn mesh_attribute(&mut self, t: usize) -> Result<Texture, SceneError> {
        let p = self.p;
        let obj = &p.objects[t];
        let mut pr = Params::new(p, t);
        let name = pr.string("name")?.ok_or_else(|| {
            self.err(
                obj.node,
                "texture type 'mesh_attribute' needs <string name=\"name\" value=\"vertex_...\"/> (or face_...)",
            )
        })?;
        if !name.starts_with("vertex_") && !name.starts_with("face_") {
            return Err(self.err(
                pr.node("name"),
                format!("texture type 'mesh_attribute': the attribute name must start with \"vertex_\" or \"face_\", found \"{name}\""),
            ));
        }
        let scale = pr.float("scale")?.unwrap_or(1.0) as f32;
        pr.finish()?;
        self.no_children(t)?;
        let m = std::sync::Arc::new(MeshAttribute::new(name, scale));
        self.attrs.all.push((m.clone(), obj.node));
        self.attrs.log.push(m.clone());
        Ok(Texture::MeshAttribute(m))
    }

    /// `<texture type="volume">` (Mitsuba 3's `textures/volume.cpp`): one
    /// nested or referenced `<volume name="volume">`, a `gridvolume` looked
    /// up at the shading point's world position or a `constvolume` (the
    /// default, 0.75); see `crate::scene::texture`.
    fn volume_texture(&mut self, t: usize) -> Result<Texture, SceneError> {
        let p = self.p;
        let obj = &p.objects[t];
        let pr = Params::new(p, t);
        if pr.has("volume") {
            return Err(self.err(
                pr.node("volume"),
                "texture type 'volume': parameter 'volume' must be a nested or referenced <volume> (gridvolume or constvolume); Mitsuba 3.9.1 refuses a plain value too",
            ));
        }
        pr.finish()?;
        let mut volume = None;
        for child in &obj.children {
            let v = p.target(child)?;
            if p.objects[v].tag != Tag::Volume || child.name.as_deref() != Some("volume") {
                let what = self.describe_child(child)?;
                return Err(self.err(
                    child.node,
                    format!(
                        "texture type 'volume' takes only a <volume name=\"volume\">, found {what}"
                    ),
                ));
            }
            if volume.is_some() {
                return Err(self.err(
                    child.node,
                    "texture type 'volume' takes one <volume name=\"volume\">; this is the second",
                ));
            }
            volume = Some(v);
        }
        Ok(match volume {
            None => Texture::Constant(glam::Vec3::splat(0.75)),
            Some(v) => match self.make_volume(v, "volume", None)? {
                Volume::Constant(c) => Texture::Constant(c),
                Volume::Grid(g) => Texture::Volume(g),
            },
        })
    }

    /// `<texture type="rawconstant">`: `value`, a `<float>`, `<vector>`,
    /// `<point>` or `<rgb>` returned as it is (no colour conversion; what
    /// `normalmap` reads a constant normal from).
    fn rawconstant(&mut self, t: usize) -> Result<Texture, SceneError> {
        use super::super::parse::PValue;
        let p = self.p;
        let obj = &p.objects[t];
        let mut pr = Params::new(p, t);
        let Some(prop) = pr.get("value") else {
            return Err(self.err(
                obj.node,
                "texture type 'rawconstant' needs a <float>, <vector> or <rgb> named \"value\"",
            ));
        };
        let v = match &prop.value {
            PValue::Float(f) => glam::Vec3::splat(*f as f32),
            PValue::Integer(i) => glam::Vec3::splat(*i as f32),
            PValue::Vector(v) | PValue::Point(v) | PValue::Rgb(v) => *v,
            _ => return Err(pr.type_err(prop, "a <float>, <vector> or <rgb>")),
        };
        if !v.is_finite() {
            return Err(self.err(
                prop.node,
                format!("texture type 'rawconstant': value must be finite, got {v}"),
            ));
        }
        pr.finish()?;
        self.no_children(t)?;
        Ok(Texture::Constant(v))
    }

    /// `<texture type="checkerboard">`: `color0`, `color1` (colours or
    /// textures) and `to_uv`.
    fn checkerboard(&mut self, t: usize) -> Result<Texture, SceneError> {
        let p = self.p;
        let obj = &p.objects[t];
        let mut pr = Params::new(p, t);
        let mut used = vec![false; obj.children.len()];
        let color0 = self.color_texture(&mut pr, t, &mut used, "color0", 0.4, None)?;
        let color1 = self.color_texture(&mut pr, t, &mut used, "color1", 0.2, None)?;
        let to_uv = pr
            .transform("to_uv")?
            .map(|m| uv_transform(&m))
            .unwrap_or(glam::Affine2::IDENTITY);
        pr.finish()?;
        if let Some((i, _)) = used.iter().enumerate().find(|(_, u)| !**u) {
            let c = &obj.children[i];
            return Err(self.err(
                c.node,
                format!(
                    "texture type 'checkerboard' takes only nested textures named color0 or color1, found {}",
                    describe(c.node)
                ),
            ));
        }
        Ok(Texture::Checkerboard(std::sync::Arc::new(Checkerboard {
            color0,
            color1,
            to_uv,
        })))
    }
}
