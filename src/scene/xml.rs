//! The Mitsuba 3 XML reader for the subset documented in `scenes/README.md`.
//!
//! Loading runs in three passes, as Mitsuba's own loader does:
//!
//! 1. **Parse**: walk the document in order, substituting `$name` parameters
//!    (caller defines first, then `<default>`s as they are met), and turn every
//!    object tag (`shape`, `bsdf`, ...) into an [`Obj`] holding its typed
//!    parameters, nested objects and `<ref>`s. Value tags and transforms are
//!    fully parsed and checked here, so their errors carry their own position.
//! 2. **Link**: resolve every `<ref id>` and reject unknown ids and reference
//!    cycles.
//! 3. **Build**: turn the objects into the renderer's [`Scene`]. Each plugin
//!    queries the parameters it knows; any parameter left over is an error
//!    (Mitsuba's "unreferenced property" rule), as is any plugin type outside
//!    the subset. Adding a plugin type is one match arm in the `make_*`
//!    function of its kind.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3};
use roxmltree::{Document, Node, NodeType};

use super::bsdf::{self as bsdfs, fresnel, Microfacet, MicrofacetType};
use super::camera::FovAxis;
use super::texture::{Bitmap, FilterType, Texture, WrapMode};
use super::{
    builtin, mesh_io, transform, Bsdf, Camera, Emitter, Film, Geometry, IntegratorSpec, Properties,
    SamplerSpec, Scene, SceneError, Shape, Spectrum, TriangleMesh, Value,
};
use crate::geometry::Aabb;

/// Largest film accepted, in pixels (2^28: a 16384 x 16384 image).
pub const MAX_FILM_PIXELS: u64 = 1 << 28;
/// Mitsuba's `hdrfilm` default size.
pub const DEFAULT_FILM: Film = Film {
    width: 768,
    height: 576,
};
/// Deepest element nesting accepted (real scenes need fewer than 10 levels).
const MAX_DEPTH: usize = 64;

/// Read a scene file, with `-D name=value` substitutions.
pub fn load_scene(path: &Path, defines: &[(String, String)]) -> Result<Scene, SceneError> {
    let text = std::fs::read_to_string(path).map_err(|e| SceneError {
        file: Some(path.to_path_buf()),
        line: None,
        column: None,
        message: format!("cannot read scene file: {e}"),
    })?;
    let base = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    load(&text, base, defines, Some(path))
}

/// Read a scene from a string; relative mesh paths resolve against `base_dir`.
pub fn load_scene_str(
    text: &str,
    base_dir: &Path,
    defines: &[(String, String)],
) -> Result<Scene, SceneError> {
    load(text, base_dir, defines, None)
}

fn load(
    text: &str,
    base_dir: &Path,
    defines: &[(String, String)],
    file: Option<&Path>,
) -> Result<Scene, SceneError> {
    let doc = Document::parse(text).map_err(|e| {
        let pos = e.pos();
        SceneError {
            file: file.map(Path::to_path_buf),
            line: Some(pos.row),
            column: Some(pos.col),
            message: format!("malformed XML: {e}"),
        }
    })?;
    let mut parser = Parser {
        doc: &doc,
        file: file.map(Path::to_path_buf),
        params: defines.to_vec(),
        objects: Vec::new(),
        ids: HashMap::new(),
    };
    let root = parser.parse_root()?;
    let parsed = Parsed {
        doc: &doc,
        file: parser.file,
        objects: parser.objects,
        ids: parser.ids,
    };
    parsed.link()?;
    let mut b = Builder {
        p: &parsed,
        base_dir: base_dir.to_path_buf(),
        shapes: Vec::new(),
        bsdfs: Vec::new(),
        emitters: Vec::new(),
        bsdf_cache: HashMap::new(),
        default_bsdf: None,
        textures: HashMap::new(),
    };
    let mut scene = b.build(root)?;
    scene.source = file.map(Path::to_path_buf);
    Ok(scene)
}

// ---------------------------------------------------------------------------
// Pass 1: parse
// ---------------------------------------------------------------------------

/// The object tags of the subset.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Tag {
    Scene,
    Shape,
    Bsdf,
    Emitter,
    Sensor,
    Film,
    Sampler,
    Integrator,
    RFilter,
    Texture,
}

impl Tag {
    fn from_name(s: &str) -> Option<Tag> {
        Some(match s {
            "shape" => Tag::Shape,
            "bsdf" => Tag::Bsdf,
            "emitter" => Tag::Emitter,
            "sensor" => Tag::Sensor,
            "film" => Tag::Film,
            "sampler" => Tag::Sampler,
            "integrator" => Tag::Integrator,
            "rfilter" => Tag::RFilter,
            "texture" => Tag::Texture,
            _ => return None,
        })
    }

    fn name(self) -> &'static str {
        match self {
            Tag::Scene => "scene",
            Tag::Shape => "shape",
            Tag::Bsdf => "bsdf",
            Tag::Emitter => "emitter",
            Tag::Sensor => "sensor",
            Tag::Film => "film",
            Tag::Sampler => "sampler",
            Tag::Integrator => "integrator",
            Tag::RFilter => "rfilter",
            Tag::Texture => "texture",
        }
    }
}

/// A parameter value, as typed by its tag.
#[derive(Clone, Debug)]
enum PValue {
    Integer(i64),
    Float(f64),
    Boolean(bool),
    Str(String),
    Rgb(Vec3),
    /// `<spectrum value="v"/>`: a uniform spectrum (grey in RGB mode).
    Uniform(f64),
    Point(Vec3),
    Vector(Vec3),
    Transform(Mat4),
}

impl PValue {
    fn tag(&self) -> &'static str {
        match self {
            PValue::Integer(_) => "<integer>",
            PValue::Float(_) => "<float>",
            PValue::Boolean(_) => "<boolean>",
            PValue::Str(_) => "<string>",
            PValue::Rgb(_) => "<rgb>",
            PValue::Uniform(_) => "<spectrum>",
            PValue::Point(_) => "<point>",
            PValue::Vector(_) => "<vector>",
            PValue::Transform(_) => "<transform>",
        }
    }
}

struct Prop<'a, 'i> {
    name: String,
    value: PValue,
    node: Node<'a, 'i>,
}

enum ChildKind {
    Nested(usize),
    Ref(String),
}

struct Child<'a, 'i> {
    kind: ChildKind,
    node: Node<'a, 'i>,
    /// The `name` attribute of a nested object or `<ref>` (the parameter it
    /// fills, e.g. `reflectance` for a texture).
    name: Option<String>,
}

/// One object tag with everything inside it.
struct Obj<'a, 'i> {
    tag: Tag,
    /// The `type` attribute.
    kind: String,
    id: Option<String>,
    node: Node<'a, 'i>,
    props: Vec<Prop<'a, 'i>>,
    children: Vec<Child<'a, 'i>>,
}

fn position(doc: &Document, node: Node) -> (u32, u32) {
    let p = doc.text_pos_at(node.range().start);
    (p.row, p.col)
}

fn error_at(
    doc: &Document,
    file: &Option<PathBuf>,
    node: Node,
    msg: impl Into<String>,
) -> SceneError {
    let (line, col) = position(doc, node);
    SceneError {
        file: file.clone(),
        line: Some(line),
        column: Some(col),
        message: msg.into(),
    }
}

/// `<tag name="..." type="..." id="...">` as written, for messages.
fn describe(node: Node) -> String {
    let mut s = format!("<{}", node.tag_name().name());
    for a in ["name", "type", "id"] {
        if let Some(v) = node.attribute(a) {
            s += &format!(" {a}=\"{v}\"");
        }
    }
    s + ">"
}

/// Mitsuba's tokenizer for lists of numbers: separators are commas and
/// whitespace.
fn tokenize(s: &str) -> Vec<&str> {
    s.split(|c: char| c == ',' || c.is_whitespace())
        .filter(|t| !t.is_empty())
        .collect()
}

/// The attributes of one element after `$name` substitution.
struct Attrs<'a, 'i> {
    node: Node<'a, 'i>,
    list: Vec<(String, String)>,
}

impl Attrs<'_, '_> {
    fn get(&self, name: &str) -> Option<&str> {
        self.list
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }

    fn has(&self, name: &str) -> bool {
        self.get(name).is_some()
    }
}

struct Parser<'a, 'i> {
    doc: &'a Document<'i>,
    file: Option<PathBuf>,
    /// `$name` parameters: caller defines, then `<default>`s in document order.
    params: Vec<(String, String)>,
    objects: Vec<Obj<'a, 'i>>,
    ids: HashMap<String, usize>,
}

impl<'a, 'i> Parser<'a, 'i> {
    fn err(&self, node: Node, msg: impl Into<String>) -> SceneError {
        error_at(self.doc, &self.file, node, msg)
    }

    /// Substitute parameters into every attribute (as Mitsuba does: longest
    /// names first; any `$` left over is an undefined parameter), then check
    /// the attribute names against `allowed` and `required`.
    fn attrs(
        &self,
        node: Node<'a, 'i>,
        allowed: &[&str],
        required: &[&str],
    ) -> Result<Attrs<'a, 'i>, SceneError> {
        let mut params: Vec<&(String, String)> = self.params.iter().collect();
        params.sort_by_key(|(n, _)| std::cmp::Reverse(n.len()));
        let mut list = Vec::new();
        for a in node.attributes() {
            let name = a.name();
            if a.namespace().is_some() || !allowed.contains(&name) {
                return Err(self.err(
                    node,
                    format!(
                        "unexpected attribute \"{name}\" in {}; allowed: {}",
                        describe(node),
                        allowed.join(", ")
                    ),
                ));
            }
            let mut v = a.value().to_string();
            if v.contains('$') {
                for (pn, pv) in &params {
                    if !pn.is_empty() {
                        v = v.replace(&format!("${pn}"), pv);
                    }
                }
                if v.contains('$') {
                    return Err(self.err(
                        node,
                        format!(
                            "undefined parameter in attribute {name}=\"{}\" of {} (declare it with <default name=\"...\" value=\"...\"/> or pass -D name=value)",
                            a.value(),
                            describe(node)
                        ),
                    ));
                }
            }
            list.push((name.to_string(), v));
        }
        for r in required {
            if !list.iter().any(|(n, _)| n == r) {
                return Err(self.err(
                    node,
                    format!("missing attribute \"{r}\" in {}", describe(node)),
                ));
            }
        }
        Ok(Attrs { node, list })
    }

    fn parse_root(&mut self) -> Result<usize, SceneError> {
        let root = self.doc.root_element();
        if root.tag_name().name() != "scene" {
            return Err(self.err(
                root,
                format!(
                    "the root element must be <scene version=\"3.0.0\">, found <{}>",
                    root.tag_name().name()
                ),
            ));
        }
        let a = self.attrs(root, &["version"], &["version"])?;
        let version = a.get("version").unwrap_or_default();
        let parts: Vec<&str> = version.split('.').map(str::trim).collect();
        let nums: Option<Vec<u32>> = parts.iter().map(|p| p.parse().ok()).collect();
        match nums.as_deref() {
            Some([2 | 3, _, _]) => {}
            Some([_, _, _]) => {
                return Err(self.err(
                    root,
                    format!("unsupported scene version \"{version}\"; this reader accepts versions 2.x.y and 3.x.y"),
                ))
            }
            _ => {
                return Err(self.err(
                    root,
                    format!("could not parse version number \"{version}\" (expected major.minor.patch, e.g. 3.0.0)"),
                ))
            }
        }
        self.parse_body(root, Tag::Scene, "scene".into(), None, 0)
    }

    fn parse_object(
        &mut self,
        node: Node<'a, 'i>,
        tag: Tag,
        depth: usize,
    ) -> Result<(usize, Option<String>), SceneError> {
        let a = self.attrs(node, &["type", "id", "name"], &["type"])?;
        let name = a.get("name").map(str::to_string);
        let kind = a.get("type").unwrap_or_default().to_string();
        if kind.is_empty() {
            return Err(self.err(node, format!("empty \"type\" in {}", describe(node))));
        }
        let id = match a.get("id") {
            None => None,
            Some(id) if id.is_empty() || id.starts_with('_') => {
                return Err(self.err(
                    node,
                    format!(
                    "invalid id \"{id}\" in {}: ids must be non-empty and must not start with '_'",
                    describe(node)
                ),
                ))
            }
            Some(id) => Some(id.to_string()),
        };
        Ok((self.parse_body(node, tag, kind, id, depth)?, name))
    }

    fn parse_body(
        &mut self,
        node: Node<'a, 'i>,
        tag: Tag,
        kind: String,
        id: Option<String>,
        depth: usize,
    ) -> Result<usize, SceneError> {
        if depth > MAX_DEPTH {
            return Err(self.err(node, format!("elements nested more than {MAX_DEPTH} deep")));
        }
        let idx = self.objects.len();
        if let Some(id) = &id {
            if let Some(&prev) = self.ids.get(id) {
                let (l, c) = position(self.doc, self.objects[prev].node);
                return Err(self.err(
                    node,
                    format!(
                        "{} has duplicate id \"{id}\" (previous was at line {l}, col {c})",
                        describe(node)
                    ),
                ));
            }
            self.ids.insert(id.clone(), idx);
        }
        self.objects.push(Obj {
            tag,
            kind,
            id,
            node,
            props: Vec::new(),
            children: Vec::new(),
        });
        for child in node.children() {
            match child.node_type() {
                NodeType::Element => self.parse_child(idx, child, depth + 1)?,
                NodeType::Text if child.text().is_some_and(|t| !t.trim().is_empty()) => {
                    return Err(
                        self.err(child, format!("unexpected text inside {}", describe(node)))
                    );
                }
                _ => {}
            }
        }
        Ok(idx)
    }

    fn add_prop(
        &mut self,
        parent: usize,
        name: String,
        value: PValue,
        node: Node<'a, 'i>,
    ) -> Result<(), SceneError> {
        if name.is_empty() || name.starts_with('_') {
            return Err(self.err(
                node,
                format!("invalid parameter name \"{name}\" in {}", describe(node)),
            ));
        }
        if let Some(prev) = self.objects[parent].props.iter().find(|p| p.name == name) {
            let (l, c) = position(self.doc, prev.node);
            return Err(self.err(
                node,
                format!("parameter \"{name}\" is specified twice (first at line {l}, col {c})"),
            ));
        }
        self.objects[parent].props.push(Prop { name, value, node });
        Ok(())
    }

    fn parse_child(
        &mut self,
        parent: usize,
        node: Node<'a, 'i>,
        depth: usize,
    ) -> Result<(), SceneError> {
        let tag = node.tag_name().name();
        match tag {
            "integer" | "float" | "boolean" | "string" | "rgb" | "spectrum" | "point" | "vector" => {
                let (name, value) = self.parse_value(node)?;
                self.add_prop(parent, name, value, node)
            }
            "transform" => {
                let a = self.attrs(node, &["name"], &["name"])?;
                let name = a.get("name").unwrap_or_default().to_string();
                let m = self.parse_transform(node)?;
                self.add_prop(parent, name, PValue::Transform(m), node)
            }
            "ref" => {
                let a = self.attrs(node, &["id", "name"], &["id"])?;
                let id = a.get("id").unwrap_or_default().to_string();
                let name = a.get("name").map(str::to_string);
                self.objects[parent].children.push(Child {
                    kind: ChildKind::Ref(id),
                    node,
                    name,
                });
                Ok(())
            }
            "default" => {
                let a = self.attrs(node, &["name", "value"], &["name", "value"])?;
                let name = a.get("name").unwrap_or_default().to_string();
                if name.is_empty() {
                    return Err(self.err(node, "<default>: name must be non-empty"));
                }
                let value = a.get("value").unwrap_or_default().to_string();
                // Caller defines (and earlier defaults) win.
                if !self.params.iter().any(|(n, _)| *n == name) {
                    self.params.push((name, value));
                }
                Ok(())
            }
            "translate" | "rotate" | "scale" | "matrix" | "lookat" => Err(self.err(
                node,
                format!("<{tag}> can only occur inside a <transform>"),
            )),
            "scene" => Err(self.err(node, "<scene> cannot be nested")),
            "medium" | "phase" | "volume" => Err(self.err(
                node,
                format!(
                    "{} is not supported by caustica yet (the subset has no media or volumes; see scenes/README.md)",
                    describe(node)
                ),
            )),
            "include" | "alias" | "path" => Err(self.err(
                node,
                format!("<{tag}> is not supported by this reader (see scenes/README.md for the subset)"),
            )),
            _ => match Tag::from_name(tag) {
                Some(t) => {
                    let (c, name) = self.parse_object(node, t, depth)?;
                    self.objects[parent].children.push(Child {
                        kind: ChildKind::Nested(c),
                        node,
                        name,
                    });
                    Ok(())
                }
                None => Err(self.err(
                    node,
                    format!(
                        "unknown element <{tag}>; expected one of: shape, bsdf, texture, emitter, sensor, film, sampler, rfilter, integrator, ref, default, integer, float, boolean, string, rgb, spectrum, point, vector, transform"
                    ),
                )),
            },
        }
    }

    fn float(&self, node: Node, s: &str) -> Result<f64, SceneError> {
        s.trim().parse::<f64>().map_err(|_| {
            self.err(
                node,
                format!(
                    "could not parse floating point value \"{s}\" in {}",
                    describe(node)
                ),
            )
        })
    }

    fn float3(&self, node: Node, s: &str, what: &str) -> Result<Vec3, SceneError> {
        let t = tokenize(s);
        if t.len() != 3 {
            return Err(self.err(
                node,
                format!(
                    "{what} in {} must have exactly 3 values, got \"{s}\"",
                    describe(node)
                ),
            ));
        }
        Ok(Vec3::new(
            self.float(node, t[0])? as f32,
            self.float(node, t[1])? as f32,
            self.float(node, t[2])? as f32,
        ))
    }

    /// x/y/z attributes or `value` with 1 or 3 numbers; missing components
    /// take `default`.
    fn xyz(&self, a: &Attrs<'a, 'i>, default: f32) -> Result<Vec3, SceneError> {
        let node = a.node;
        if let Some(v) = a.get("value") {
            if a.has("x") || a.has("y") || a.has("z") {
                return Err(self.err(
                    node,
                    format!(
                        "can't mix \"value\" and \"x\"/\"y\"/\"z\" attributes in {}",
                        describe(node)
                    ),
                ));
            }
            let t = tokenize(v);
            return match t.len() {
                1 => Ok(Vec3::splat(self.float(node, t[0])? as f32)),
                3 => Ok(Vec3::new(
                    self.float(node, t[0])? as f32,
                    self.float(node, t[1])? as f32,
                    self.float(node, t[2])? as f32,
                )),
                _ => Err(self.err(
                    node,
                    format!(
                        "\"value\" of {} must have exactly 1 or 3 numbers, got \"{v}\"",
                        describe(node)
                    ),
                )),
            };
        }
        let mut out = Vec3::splat(default);
        for (i, c) in ["x", "y", "z"].iter().enumerate() {
            if let Some(s) = a.get(c) {
                out[i] = self.float(node, s)? as f32;
            }
        }
        Ok(out)
    }

    fn parse_value(&mut self, node: Node<'a, 'i>) -> Result<(String, PValue), SceneError> {
        let tag = node.tag_name().name();
        let (a, value) = match tag {
            "point" | "vector" => {
                let a = self.attrs(node, &["name", "x", "y", "z", "value"], &["name"])?;
                let v = self.xyz(&a, 0.0)?;
                if !v.is_finite() {
                    return Err(self.err(node, format!("non-finite value in {}", describe(node))));
                }
                let v = if tag == "point" {
                    PValue::Point(v)
                } else {
                    PValue::Vector(v)
                };
                (a, v)
            }
            _ => {
                if tag == "spectrum" && node.has_attribute("filename") {
                    return Err(self.err(
                        node,
                        "<spectrum filename=...> is not supported; use a single uniform value or <rgb>",
                    ));
                }
                if tag == "spectrum" && node.has_attribute("type") {
                    return Err(self.err(
                        node,
                        format!("{} (a spectrum plugin) is not supported; use a single uniform value or <rgb>", describe(node)),
                    ));
                }
                let a = self.attrs(node, &["name", "value"], &["name", "value"])?;
                let s = a.get("value").unwrap_or_default().to_string();
                let v = match tag {
                    "integer" => PValue::Integer(s.trim().parse::<i64>().map_err(|_| {
                        self.err(
                            node,
                            format!("could not parse integer value \"{s}\" in {}", describe(node)),
                        )
                    })?),
                    "float" => PValue::Float(self.float(node, &s)?),
                    "boolean" => match s.trim().to_ascii_lowercase().as_str() {
                        "true" => PValue::Boolean(true),
                        "false" => PValue::Boolean(false),
                        _ => {
                            return Err(self.err(
                                node,
                                format!("could not parse boolean value \"{s}\" in {} -- must be \"true\" or \"false\"", describe(node)),
                            ))
                        }
                    },
                    "string" => PValue::Str(s),
                    "rgb" => {
                        let t = tokenize(&s);
                        let c = match t.len() {
                            1 => Vec3::splat(self.float(node, t[0])? as f32),
                            3 => Vec3::new(
                                self.float(node, t[0])? as f32,
                                self.float(node, t[1])? as f32,
                                self.float(node, t[2])? as f32,
                            ),
                            _ => {
                                return Err(self.err(
                                    node,
                                    format!("<rgb> requires one or three values, got \"{s}\" in {}", describe(node)),
                                ))
                            }
                        };
                        PValue::Rgb(c)
                    }
                    _ => {
                        // spectrum
                        let t = tokenize(&s);
                        if t.len() != 1 || t[0].contains(':') {
                            return Err(self.err(
                                node,
                                format!(
                                    "only a single uniform value is supported for <spectrum> (got \"{s}\" in {}); wavelength:value lists are not in this subset -- use <rgb>",
                                    describe(node)
                                ),
                            ));
                        }
                        PValue::Uniform(self.float(node, t[0])?)
                    }
                };
                (a, v)
            }
        };
        Ok((a.get("name").unwrap_or_default().to_string(), value))
    }

    /// `<transform>`: operations apply in document order, so the matrix is
    /// `T_last * ... * T_first`.
    fn parse_transform(&self, node: Node<'a, 'i>) -> Result<Mat4, SceneError> {
        let mut m = Mat4::IDENTITY;
        for op in node.children() {
            match op.node_type() {
                NodeType::Element => {}
                NodeType::Text if op.text().is_some_and(|t| !t.trim().is_empty()) => {
                    return Err(self.err(op, "unexpected text inside <transform>"));
                }
                _ => continue,
            }
            let t = match op.tag_name().name() {
                "translate" => {
                    let a = self.attrs(op, &["x", "y", "z", "value"], &[])?;
                    Mat4::from_translation(self.xyz(&a, 0.0)?)
                }
                "scale" => {
                    let a = self.attrs(op, &["x", "y", "z", "value"], &[])?;
                    Mat4::from_scale(self.xyz(&a, 1.0)?)
                }
                "rotate" => {
                    let a = self.attrs(op, &["x", "y", "z", "value", "angle"], &["angle"])?;
                    let axis = self.xyz(&a, 0.0)?;
                    let angle = self.float(op, a.get("angle").unwrap_or_default())? as f32;
                    transform::rotate(axis, angle)
                        .map_err(|e| self.err(op, format!("invalid <rotate>: {e}")))?
                }
                "matrix" => {
                    let a = self.attrs(op, &["value"], &["value"])?;
                    let s = a.get("value").unwrap_or_default();
                    let t = tokenize(s);
                    let vals: Vec<f32> = t
                        .iter()
                        .map(|x| self.float(op, x).map(|v| v as f32))
                        .collect::<Result<_, _>>()?;
                    match vals.len() {
                        16 => {
                            let mut arr = [0.0f32; 16];
                            arr.copy_from_slice(&vals);
                            transform::from_rows(&arr)
                        }
                        9 => {
                            let mut arr = [0.0f32; 9];
                            arr.copy_from_slice(&vals);
                            transform::from_rows3(&arr)
                        }
                        n => {
                            return Err(self.err(
                                op,
                                format!("<matrix> needs 16 values (row-major 4x4) or 9 (3x3), got {n}"),
                            ))
                        }
                    }
                }
                "lookat" => {
                    let a = self.attrs(op, &["origin", "target", "up"], &["origin", "target"])?;
                    let origin = self.float3(op, a.get("origin").unwrap_or_default(), "\"origin\"")?;
                    let target = self.float3(op, a.get("target").unwrap_or_default(), "\"target\"")?;
                    let up = match a.get("up") {
                        Some(u) => {
                            let u = self.float3(op, u, "\"up\"")?;
                            // Mitsuba: a zero `up` means "pick one".
                            if u == Vec3::ZERO {
                                None
                            } else {
                                Some(u)
                            }
                        }
                        None => None,
                    };
                    transform::look_at(origin, target, up)
                        .map_err(|e| self.err(op, format!("invalid <lookat>: {e}")))?
                }
                other => {
                    return Err(self.err(
                        op,
                        format!("<transform> can only contain translate, rotate, scale, matrix and lookat, found <{other}>"),
                    ))
                }
            };
            m = t * m;
        }
        if !m.is_finite() {
            return Err(self.err(node, "the transform has non-finite entries"));
        }
        Ok(m)
    }
}

// ---------------------------------------------------------------------------
// Pass 2: link
// ---------------------------------------------------------------------------

struct Parsed<'a, 'i> {
    doc: &'a Document<'i>,
    file: Option<PathBuf>,
    objects: Vec<Obj<'a, 'i>>,
    ids: HashMap<String, usize>,
}

impl<'a, 'i> Parsed<'a, 'i> {
    fn err(&self, node: Node, msg: impl Into<String>) -> SceneError {
        error_at(self.doc, &self.file, node, msg)
    }

    fn label(&self, o: usize) -> String {
        let obj = &self.objects[o];
        match &obj.id {
            Some(id) => format!("{} '{id}'", obj.tag.name()),
            None => {
                let (l, c) = position(self.doc, obj.node);
                format!("{} at line {l}, col {c}", obj.tag.name())
            }
        }
    }

    /// The object a child stands for.
    fn target(&self, c: &Child) -> Result<usize, SceneError> {
        match &c.kind {
            ChildKind::Nested(i) => Ok(*i),
            ChildKind::Ref(id) => self.ids.get(id).copied().ok_or_else(|| {
                self.err(
                    c.node,
                    format!(
                        "reference to unknown id \"{id}\" (no object with id=\"{id}\" is defined)"
                    ),
                )
            }),
        }
    }

    /// Every `<ref>` resolves, and no object (through nesting and references)
    /// contains itself. Iterative depth-first search, so a long chain of
    /// references cannot overflow the stack.
    fn link(&self) -> Result<(), SceneError> {
        const WHITE: u8 = 0;
        const GREY: u8 = 1;
        const BLACK: u8 = 2;
        let mut color = vec![WHITE; self.objects.len()];
        for start in 0..self.objects.len() {
            if color[start] != WHITE {
                continue;
            }
            // (object, next child to visit)
            let mut stack: Vec<(usize, usize)> = vec![(start, 0)];
            color[start] = GREY;
            while let Some(top) = stack.last_mut() {
                let (o, k) = *top;
                let obj = &self.objects[o];
                if k == obj.children.len() {
                    color[o] = BLACK;
                    stack.pop();
                    continue;
                }
                top.1 += 1;
                let child = &obj.children[k];
                let t = self.target(child)?;
                match color[t] {
                    WHITE => {
                        color[t] = GREY;
                        stack.push((t, 0));
                    }
                    GREY => {
                        let from = stack.iter().position(|&(s, _)| s == t).unwrap_or(0);
                        let mut chain: Vec<String> =
                            stack[from..].iter().map(|&(s, _)| self.label(s)).collect();
                        chain.push(self.label(t));
                        return Err(self.err(
                            child.node,
                            format!("reference cycle: {}", chain.join(" -> ")),
                        ));
                    }
                    _ => {}
                }
            }
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------
// Pass 3: build
// ---------------------------------------------------------------------------

/// Typed, tracked access to one object's parameters; [`Params::finish`]
/// rejects any parameter nobody asked for.
struct Params<'p, 'a, 'i> {
    p: &'p Parsed<'a, 'i>,
    obj: &'p Obj<'a, 'i>,
    used: Vec<bool>,
    known: Vec<&'static str>,
}

impl<'p, 'a, 'i> Params<'p, 'a, 'i> {
    fn new(p: &'p Parsed<'a, 'i>, o: usize) -> Self {
        let obj = &p.objects[o];
        Params {
            p,
            obj,
            used: vec![false; obj.props.len()],
            known: Vec::new(),
        }
    }

    fn what(&self) -> String {
        format!("{} type '{}'", self.obj.tag.name(), self.obj.kind)
    }

    fn get(&mut self, name: &'static str) -> Option<&'p Prop<'a, 'i>> {
        self.known.push(name);
        let i = self.obj.props.iter().position(|p| p.name == name)?;
        self.used[i] = true;
        Some(&self.obj.props[i])
    }

    fn has(&self, name: &str) -> bool {
        self.obj.props.iter().any(|p| p.name == name)
    }

    /// The element of parameter `name` if present, else the object's.
    fn node(&self, name: &str) -> Node<'a, 'i> {
        self.obj
            .props
            .iter()
            .find(|p| p.name == name)
            .map_or(self.obj.node, |p| p.node)
    }

    fn type_err(&self, prop: &Prop, expected: &str) -> SceneError {
        self.p.err(
            prop.node,
            format!(
                "parameter '{}' of {} must be {expected}, found {}",
                prop.name,
                self.what(),
                prop.value.tag()
            ),
        )
    }

    fn float(&mut self, name: &'static str) -> Result<Option<f64>, SceneError> {
        let Some(prop) = self.get(name) else {
            return Ok(None);
        };
        match prop.value {
            PValue::Float(f) => Ok(Some(f)),
            PValue::Integer(i) => Ok(Some(i as f64)),
            _ => Err(self.type_err(prop, "a <float>")),
        }
    }

    fn integer(&mut self, name: &'static str) -> Result<Option<i64>, SceneError> {
        let Some(prop) = self.get(name) else {
            return Ok(None);
        };
        match prop.value {
            PValue::Integer(i) => Ok(Some(i)),
            _ => Err(self.type_err(prop, "an <integer>")),
        }
    }

    fn boolean(&mut self, name: &'static str, default: bool) -> Result<bool, SceneError> {
        let Some(prop) = self.get(name) else {
            return Ok(default);
        };
        match prop.value {
            PValue::Boolean(b) => Ok(b),
            _ => Err(self.type_err(prop, "a <boolean>")),
        }
    }

    fn string(&mut self, name: &'static str) -> Result<Option<String>, SceneError> {
        let Some(prop) = self.get(name) else {
            return Ok(None);
        };
        match &prop.value {
            PValue::Str(s) => Ok(Some(s.clone())),
            _ => Err(self.type_err(prop, "a <string>")),
        }
    }

    fn point(&mut self, name: &'static str) -> Result<Option<Vec3>, SceneError> {
        let Some(prop) = self.get(name) else {
            return Ok(None);
        };
        match prop.value {
            PValue::Point(v) | PValue::Vector(v) => Ok(Some(v)),
            _ => Err(self.type_err(prop, "a <point>")),
        }
    }

    fn transform(&mut self, name: &'static str) -> Result<Option<Mat4>, SceneError> {
        let Some(prop) = self.get(name) else {
            return Ok(None);
        };
        match prop.value {
            PValue::Transform(m) => Ok(Some(m)),
            _ => Err(self.type_err(prop, "a <transform>")),
        }
    }

    /// A colour: `<rgb>`, a `<float>` (grey), or a uniform `<spectrum>`.
    /// Must be finite and non-negative; `max` bounds it (reflectances).
    fn color(
        &mut self,
        name: &'static str,
        default: f32,
        max: Option<f32>,
    ) -> Result<Spectrum, SceneError> {
        let Some(prop) = self.get(name) else {
            return Ok(Vec3::splat(default));
        };
        let c = match prop.value {
            PValue::Rgb(c) => c,
            PValue::Float(f) | PValue::Uniform(f) => Vec3::splat(f as f32),
            PValue::Integer(i) => Vec3::splat(i as f32),
            _ => return Err(self.type_err(prop, "an <rgb>, a <float> or a uniform <spectrum>")),
        };
        if !c.is_finite() || c.min_element() < 0.0 {
            return Err(self.p.err(
                prop.node,
                format!(
                    "parameter '{name}' of {} must be finite and non-negative, got ({}, {}, {})",
                    self.what(),
                    c.x,
                    c.y,
                    c.z
                ),
            ));
        }
        if let Some(m) = max {
            if c.max_element() > m {
                return Err(self.p.err(
                    prop.node,
                    format!(
                        "parameter '{name}' of {} must lie in [0, {m}], got ({}, {}, {})",
                        self.what(),
                        c.x,
                        c.y,
                        c.z
                    ),
                ));
            }
        }
        Ok(c)
    }

    /// Error on the first parameter that no query asked for.
    fn finish(self) -> Result<(), SceneError> {
        if let Some(i) = self.used.iter().position(|u| !u) {
            let prop = &self.obj.props[i];
            let mut known = self.known.clone();
            known.sort_unstable();
            known.dedup();
            let expected = if known.is_empty() {
                format!("{} takes no parameters", self.what())
            } else {
                format!("parameters of {}: {}", self.what(), known.join(", "))
            };
            return Err(self.p.err(
                prop.node,
                format!(
                    "unknown parameter '{}' ({}) for {}; {expected}",
                    prop.name,
                    prop.value.tag(),
                    self.what()
                ),
            ));
        }
        Ok(())
    }

    /// The parameters nobody asked for, as loosely typed [`Properties`]
    /// (integrator and sampler parameters, validated by the renderer).
    fn rest(self) -> Result<Properties, SceneError> {
        let mut out = Properties::default();
        for (prop, used) in self.obj.props.iter().zip(&self.used) {
            if *used {
                continue;
            }
            let v = match &prop.value {
                PValue::Integer(i) => Value::Integer(*i),
                PValue::Float(f) => Value::Float(*f),
                PValue::Boolean(b) => Value::Boolean(*b),
                PValue::Str(s) => Value::String(s.clone()),
                PValue::Rgb(c) => Value::Rgb(*c),
                PValue::Uniform(f) => Value::Rgb(Vec3::splat(*f as f32)),
                PValue::Point(p) => Value::Point(*p),
                PValue::Vector(v) => Value::Vector(*v),
                PValue::Transform(_) => {
                    return Err(self.p.err(
                        prop.node,
                        format!("{} does not take a <transform>", self.what()),
                    ))
                }
            };
            out.values.insert(prop.name.clone(), v);
        }
        Ok(out)
    }
}

struct Builder<'p, 'a, 'i> {
    p: &'p Parsed<'a, 'i>,
    base_dir: PathBuf,
    shapes: Vec<Shape>,
    bsdfs: Vec<Bsdf>,
    emitters: Vec<Emitter>,
    /// Object index -> index in `bsdfs`, so a referenced BSDF is built once.
    bsdf_cache: HashMap<usize, usize>,
    default_bsdf: Option<usize>,
    /// Object index -> texture, so a referenced image is decoded once.
    textures: HashMap<usize, Texture>,
}

impl<'p, 'a, 'i> Builder<'p, 'a, 'i> {
    fn err(&self, node: Node, msg: impl Into<String>) -> SceneError {
        self.p.err(node, msg)
    }

    /// Error unless the object has no nested objects or references.
    fn no_children(&self, o: usize) -> Result<(), SceneError> {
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

    fn build(&mut self, root: usize) -> Result<Scene, SceneError> {
        let p = self.p;
        let scene = &p.objects[root];
        Params::new(p, root).finish()?;
        let mut sensor = None;
        let mut integrator = None;
        let mut have_env = false;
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
                        format!("<{}> must be nested inside a <sensor>", obj.tag.name()),
                    ))
                }
                // Built (and so checked) even if nothing refers to it.
                Tag::Texture => {
                    self.texture(c)?;
                }
                Tag::Scene => {}
            }
        }
        let (camera, film, sampler) = match sensor {
            Some(s) => s,
            None => self.default_sensor(scene.node)?,
        };
        Ok(Scene {
            shapes: std::mem::take(&mut self.shapes),
            bsdfs: std::mem::take(&mut self.bsdfs),
            emitters: std::mem::take(&mut self.emitters),
            camera,
            film,
            sampler,
            integrator: integrator.unwrap_or_default(),
            source: None,
        })
    }

    // -- BSDFs -------------------------------------------------------------

    fn bsdf_index(&mut self, o: usize) -> Result<usize, SceneError> {
        if let Some(&i) = self.bsdf_cache.get(&o) {
            return Ok(i);
        }
        let b = self.make_bsdf(o)?;
        let i = self.bsdfs.len();
        self.bsdfs.push(b);
        self.bsdf_cache.insert(o, i);
        Ok(i)
    }

    /// The BSDF value of object `o` (nested in a `twosided`): a copy of the
    /// one already built for a referenced id, else built now.
    fn bsdf_value(&mut self, o: usize) -> Result<Bsdf, SceneError> {
        if let Some(&i) = self.bsdf_cache.get(&o) {
            return Ok(self.bsdfs[i].clone());
        }
        self.make_bsdf(o)
    }

    /// One match arm per BSDF type (see `src/scene/bsdf/` for each plugin's
    /// parameters). Colour parameters may be nested or referenced textures
    /// ([`Builder::color_texture`]); nested BSDFs (`twosided`) come from
    /// [`Builder::bsdf_value`]; the link pass has already ruled out cycles.
    fn make_bsdf(&mut self, o: usize) -> Result<Bsdf, SceneError> {
        let p = self.p;
        let obj = &p.objects[o];
        let mut pr = Params::new(p, o);
        let mut used = vec![false; obj.children.len()];
        let bsdf = match obj.kind.as_str() {
            "diffuse" => {
                // Mitsuba refuses RGB reflectances outside [0, 1].
                let reflectance =
                    self.color_texture(&mut pr, o, &mut used, "reflectance", 0.5, Some(1.0))?;
                Bsdf::Diffuse(bsdfs::Diffuse { reflectance })
            }
            "conductor" => {
                let (eta, k) = self.conductor_ior(&mut pr)?;
                let specular_reflectance = self.color_texture(
                    &mut pr,
                    o,
                    &mut used,
                    "specular_reflectance",
                    1.0,
                    Some(1.0),
                )?;
                Bsdf::Conductor(bsdfs::Conductor {
                    eta,
                    k,
                    specular_reflectance,
                })
            }
            "roughconductor" => {
                let (eta, k) = self.conductor_ior(&mut pr)?;
                let specular_reflectance = self.color_texture(
                    &mut pr,
                    o,
                    &mut used,
                    "specular_reflectance",
                    1.0,
                    Some(1.0),
                )?;
                let distribution = self.microfacet(&mut pr)?;
                Bsdf::RoughConductor(bsdfs::RoughConductor {
                    distribution,
                    eta,
                    k,
                    specular_reflectance,
                })
            }
            "dielectric" => {
                let int_ior = self.ior(&mut pr, o, "int_ior", "bk7")?;
                let ext_ior = self.ior(&mut pr, o, "ext_ior", "air")?;
                let specular_reflectance = self.color_texture(
                    &mut pr,
                    o,
                    &mut used,
                    "specular_reflectance",
                    1.0,
                    Some(1.0),
                )?;
                let specular_transmittance = self.color_texture(
                    &mut pr,
                    o,
                    &mut used,
                    "specular_transmittance",
                    1.0,
                    Some(1.0),
                )?;
                Bsdf::Dielectric(bsdfs::Dielectric {
                    eta: int_ior / ext_ior,
                    specular_reflectance,
                    specular_transmittance,
                })
            }
            "plastic" => {
                let int_ior = self.ior(&mut pr, o, "int_ior", "polypropylene")?;
                let ext_ior = self.ior(&mut pr, o, "ext_ior", "air")?;
                let diffuse = self.color_texture(
                    &mut pr,
                    o,
                    &mut used,
                    "diffuse_reflectance",
                    0.5,
                    Some(1.0),
                )?;
                let specular = self.color_texture(
                    &mut pr,
                    o,
                    &mut used,
                    "specular_reflectance",
                    1.0,
                    Some(1.0),
                )?;
                let nonlinear = pr.boolean("nonlinear", false)?;
                Bsdf::Plastic(bsdfs::Plastic::new(
                    diffuse,
                    specular,
                    int_ior / ext_ior,
                    nonlinear,
                ))
            }
            "twosided" => {
                let mut nested = Vec::new();
                for (i, child) in obj.children.iter().enumerate() {
                    let t = p.target(child)?;
                    if p.objects[t].tag != Tag::Bsdf {
                        continue;
                    }
                    used[i] = true;
                    if nested.len() == 2 {
                        return Err(self.err(
                            child.node,
                            "bsdf type 'twosided': at most two nested BSDFs can be specified (front, back)",
                        ));
                    }
                    let b = self.bsdf_value(t)?;
                    if b.has_transmission() {
                        return Err(self.err(
                            child.node,
                            format!(
                                "bsdf type 'twosided': only materials without a transmission component can be nested, found '{}'",
                                p.objects[t].kind
                            ),
                        ));
                    }
                    nested.push(b);
                }
                let mut it = nested.into_iter();
                let Some(front) = it.next() else {
                    return Err(self.err(
                        obj.node,
                        "bsdf type 'twosided' needs a nested one-sided BSDF (or two: front and back)",
                    ));
                };
                Bsdf::TwoSided(bsdfs::TwoSided {
                    front: Box::new(front),
                    back: it.next().map(Box::new),
                })
            }
            other => {
                return Err(self.err(
                    obj.node,
                    format!("unsupported bsdf type '{other}'; supported: diffuse, conductor, roughconductor, dielectric, plastic, twosided"),
                ))
            }
        };
        pr.finish()?;
        if let Some(i) = used.iter().position(|u| !u) {
            let c = &obj.children[i];
            let t = p.target(c)?;
            let what = match &c.name {
                Some(n) => format!("{} (name=\"{n}\")", describe(p.objects[t].node)),
                None => describe(p.objects[t].node),
            };
            return Err(self.err(
                c.node,
                format!("bsdf type '{}' does not take the nested {what}", obj.kind),
            ));
        }
        Ok(bsdf)
    }

    /// A colour parameter of object `o`: an `<rgb>`/`<float>`/`<spectrum>`
    /// value (range-checked as [`Params::color`] does), or a nested or
    /// referenced `<texture>` whose `name` is the parameter's, or `default`.
    fn color_texture(
        &mut self,
        pr: &mut Params<'p, 'a, 'i>,
        o: usize,
        used: &mut [bool],
        name: &'static str,
        default: f32,
        max: Option<f32>,
    ) -> Result<Texture, SceneError> {
        let p = self.p;
        let obj = &p.objects[o];
        let child = obj
            .children
            .iter()
            .enumerate()
            .find(|(_, c)| c.name.as_deref() == Some(name));
        let Some((i, child)) = child else {
            return Ok(Texture::Constant(pr.color(name, default, max)?));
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
        if tobj.tag != Tag::Texture {
            return Err(self.err(
                child.node,
                format!(
                    "parameter '{name}' of {} must be a colour or a <texture>, found {}",
                    pr.what(),
                    describe(tobj.node)
                ),
            ));
        }
        used[i] = true;
        self.texture(t)
    }

    /// A `<texture>` object, decoded once however often it is referenced.
    fn texture(&mut self, t: usize) -> Result<Texture, SceneError> {
        if let Some(tex) = self.textures.get(&t) {
            return Ok(tex.clone());
        }
        let p = self.p;
        let obj = &p.objects[t];
        if obj.kind != "bitmap" {
            return Err(self.err(
                obj.node,
                format!("unsupported texture type '{}'; supported: bitmap", obj.kind),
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
        pr.finish()?;
        self.no_children(t)?;
        let path = Path::new(&filename);
        let path = if path.is_absolute() {
            path.to_path_buf()
        } else {
            self.base_dir.join(path)
        };
        let bitmap = Bitmap::load(&path, raw, filter, wrap).map_err(|e| {
            self.err(
                filename_node,
                format!(
                    "texture type 'bitmap': cannot load image '{}': {e}",
                    path.display()
                ),
            )
        })?;
        let tex = Texture::Bitmap(std::sync::Arc::new(bitmap));
        self.textures.insert(t, tex.clone());
        Ok(tex)
    }

    /// A float index of refraction, or one of Mitsuba's named ones
    /// (`default` when absent); must be positive and finite.
    fn ior(
        &self,
        pr: &mut Params<'p, 'a, 'i>,
        o: usize,
        name: &'static str,
        default: &str,
    ) -> Result<f32, SceneError> {
        let value = match pr.get(name) {
            None => {
                fresnel::lookup_ior(default).map_err(|e| self.err(self.p.objects[o].node, e))?
            }
            Some(prop) => match &prop.value {
                PValue::Float(f) => *f as f32,
                PValue::Integer(i) => *i as f32,
                PValue::Str(s) => fresnel::lookup_ior(s).map_err(|e| {
                    self.err(
                        prop.node,
                        format!("parameter '{name}' of {}: {e}", pr.what()),
                    )
                })?,
                _ => return Err(pr.type_err(prop, "a <float> or a <string> naming a material")),
            },
        };
        if !(value > 0.0 && value.is_finite()) {
            return Err(self.err(
                pr.node(name),
                format!(
                    "parameter '{name}' of {} must be positive and finite, got {value}",
                    pr.what()
                ),
            ));
        }
        Ok(value)
    }

    /// `material` or `eta`/`k` of a conductor (Mitsuba: `eta` given or
    /// `material == "none"` selects the explicit values, defaults 0 and 1).
    fn conductor_ior(
        &self,
        pr: &mut Params<'p, 'a, 'i>,
    ) -> Result<(Spectrum, Spectrum), SceneError> {
        let material = pr.string("material")?;
        let material_node = pr.node("material");
        let named = material.as_deref().filter(|m| *m != "none");
        if let Some(m) = named {
            if pr.has("eta") || pr.has("k") {
                return Err(self.err(
                    material_node,
                    format!(
                        "{}: should specify either (eta, k) or material, not both",
                        pr.what()
                    ),
                ));
            }
            return Err(self.err(
                material_node,
                format!(
                    "{}: unsupported conductor material '{m}'; supported: 'none' (an ideal mirror, the default), or give the complex index as <rgb name=\"eta\"/> and <rgb name=\"k\"/>",
                    pr.what()
                ),
            ));
        }
        let eta = pr.color("eta", 0.0, None)?;
        let k = pr.color("k", 1.0, None)?;
        Ok((eta, k))
    }

    /// `distribution`, `alpha` / `alpha_u` + `alpha_v`, `sample_visible`.
    fn microfacet(&self, pr: &mut Params<'p, 'a, 'i>) -> Result<Microfacet, SceneError> {
        let kind = match pr.string("distribution")? {
            None => MicrofacetType::Beckmann,
            Some(s) => match s.to_lowercase().as_str() {
                "beckmann" => MicrofacetType::Beckmann,
                "ggx" => MicrofacetType::Ggx,
                _ => {
                    return Err(self.err(
                        pr.node("distribution"),
                        format!(
                            "{}: invalid distribution \"{s}\", must be \"beckmann\" or \"ggx\"",
                            pr.what()
                        ),
                    ))
                }
            },
        };
        let alpha = pr.float("alpha")?;
        let au = pr.float("alpha_u")?;
        let av = pr.float("alpha_v")?;
        let (au, av) = match (alpha, au, av) {
            (None, None, None) => (0.1, 0.1),
            (Some(a), None, None) => (a, a),
            (None, Some(u), Some(v)) => (u, v),
            (Some(_), _, _) => {
                return Err(self.err(
                    pr.node("alpha"),
                    format!(
                        "{}: specify either 'alpha' or 'alpha_u'/'alpha_v', not both",
                        pr.what()
                    ),
                ))
            }
            _ => {
                let n = if au.is_some() { "alpha_u" } else { "alpha_v" };
                return Err(self.err(
                    pr.node(n),
                    format!(
                        "{}: both 'alpha_u' and 'alpha_v' must be specified",
                        pr.what()
                    ),
                ));
            }
        };
        for (n, v) in [
            ("alpha", alpha),
            ("alpha_u", Some(au)),
            ("alpha_v", Some(av)),
        ] {
            if let Some(v) = v {
                if !(v >= 0.0 && v.is_finite()) {
                    return Err(self.err(
                        pr.node(n),
                        format!(
                            "{}: '{n}' must be finite and non-negative, got {v}",
                            pr.what()
                        ),
                    ));
                }
            }
        }
        let sample_visible = pr.boolean("sample_visible", true)?;
        Ok(Microfacet::new(kind, au as f32, av as f32, sample_visible))
    }

    fn default_bsdf(&mut self) -> usize {
        if let Some(i) = self.default_bsdf {
            return i;
        }
        let i = self.bsdfs.len();
        self.bsdfs.push(Bsdf::diffuse(Vec3::splat(0.5)));
        self.default_bsdf = Some(i);
        i
    }

    // -- Emitters ----------------------------------------------------------

    /// A top-level emitter. One match arm per emitter type.
    fn make_emitter(&mut self, o: usize) -> Result<Emitter, SceneError> {
        let p = self.p;
        let obj = &p.objects[o];
        let mut pr = Params::new(p, o);
        let e = match obj.kind.as_str() {
            "point" => {
                let position = pr.point("position")?;
                let to_world = pr.transform("to_world")?;
                let intensity = pr.color("intensity", 1.0, None)?;
                let position = match (position, to_world) {
                    (Some(_), Some(_)) => {
                        return Err(self.err(
                            obj.node,
                            "point emitter: only one of the parameters 'position' and 'to_world' can be specified",
                        ))
                    }
                    (Some(p), None) => p,
                    (None, Some(m)) => m.transform_point3(Vec3::ZERO),
                    (None, None) => Vec3::ZERO,
                };
                Emitter::Point {
                    position,
                    intensity,
                }
            }
            "constant" => Emitter::Constant {
                radiance: pr.color("radiance", 1.0, None)?,
            },
            "spot" => {
                let to_world = pr.transform("to_world")?.unwrap_or(Mat4::IDENTITY);
                let intensity = pr.color("intensity", 1.0, None)?;
                let cutoff = pr.float("cutoff_angle")?.unwrap_or(20.0);
                let beam = pr.float("beam_width")?.unwrap_or(cutoff * 0.75);
                if !(cutoff > 0.0 && cutoff <= 90.0 && beam > 0.0 && beam <= cutoff) {
                    return Err(self.err(
                        obj.node,
                        format!(
                            "spot emitter: need 0 < beam_width <= cutoff_angle <= 90 degrees, got beam_width={beam}, cutoff_angle={cutoff}"
                        ),
                    ));
                }
                if !to_world.is_finite() || to_world.determinant().abs() < 1e-30 {
                    return Err(self.err(obj.node, "spot emitter: to_world is singular or not finite"));
                }
                Emitter::Spot {
                    to_world,
                    intensity,
                    cutoff_angle: (cutoff as f32).to_radians(),
                    beam_width: (beam as f32).to_radians(),
                }
            }
            "directional" => {
                let dir = pr.point("direction")?;
                let to_world = pr.transform("to_world")?;
                let irradiance = pr.color("irradiance", 1.0, None)?;
                let d = match (dir, to_world) {
                    (Some(_), Some(_)) => {
                        return Err(self.err(
                            obj.node,
                            "directional emitter: only one of 'direction' and 'to_world' can be specified",
                        ))
                    }
                    (Some(d), None) => d,
                    (None, Some(m)) => m.transform_vector3(Vec3::Z),
                    (None, None) => Vec3::Z,
                };
                let d = d.normalize_or_zero();
                if d == Vec3::ZERO || !d.is_finite() {
                    return Err(self.err(obj.node, "directional emitter: the direction must be a non-zero vector"));
                }
                Emitter::Directional {
                    direction: d,
                    irradiance,
                }
            }
            "envmap" => {
                let filename_node = pr.node("filename");
                let filename = pr.string("filename")?.ok_or_else(|| {
                    self.err(obj.node, "envmap emitter needs <string name=\"filename\" value=\"...\"/>")
                })?;
                let scale = pr.float("scale")?.unwrap_or(1.0);
                if !(scale >= 0.0 && scale.is_finite()) {
                    return Err(self.err(obj.node, format!("envmap emitter: scale must be finite and >= 0, got {scale}")));
                }
                let to_world = pr.transform("to_world")?.unwrap_or(Mat4::IDENTITY);
                if !to_world.is_finite() || to_world.determinant().abs() < 1e-30 {
                    return Err(self.err(obj.node, "envmap emitter: to_world is singular or not finite"));
                }
                let path = Path::new(&filename);
                let path = if path.is_absolute() { path.to_path_buf() } else { self.base_dir.join(path) };
                let image = crate::scene::light::load_envmap(&path)
                    .map_err(|e| self.err(filename_node, format!("envmap emitter: {e}")))?;
                Emitter::Envmap {
                    image: std::sync::Arc::new(image),
                    scale: scale as f32,
                    to_world,
                }
            }
            "area" => {
                return Err(self.err(
                    obj.node,
                    "an area emitter must be nested inside the <shape> that emits",
                ))
            }
            other => {
                return Err(self.err(
                    obj.node,
                    format!("unsupported emitter type '{other}'; supported: point, spot, directional, constant, envmap, area (inside a shape)"),
                ))
            }
        };
        pr.finish()?;
        self.no_children(o)?;
        Ok(e)
    }

    // -- Shapes ------------------------------------------------------------

    fn build_shape(&mut self, o: usize) -> Result<(), SceneError> {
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

    // -- Sensor, film, sampler, integrator -----------------------------------

    fn make_sensor(&mut self, o: usize) -> Result<(Camera, Film, SamplerSpec), SceneError> {
        let p = self.p;
        let obj = &p.objects[o];
        if obj.kind != "perspective" {
            return Err(self.err(
                obj.node,
                format!(
                    "unsupported sensor type '{}'; supported: perspective",
                    obj.kind
                ),
            ));
        }
        let mut film = None;
        let mut sampler = None;
        for child in &obj.children {
            let t = match child.kind {
                ChildKind::Nested(t) => t,
                ChildKind::Ref(_) => {
                    return Err(self.err(child.node, "<ref> inside a <sensor> is not supported"))
                }
            };
            match p.objects[t].tag {
                Tag::Film if film.is_none() => film = Some(self.make_film(t)?),
                Tag::Sampler if sampler.is_none() => sampler = Some(self.make_sampler(t)?),
                Tag::Film | Tag::Sampler => {
                    return Err(self.err(
                        child.node,
                        format!("more than one {} in the sensor", describe(child.node)),
                    ))
                }
                tag => {
                    return Err(self.err(
                        child.node,
                        format!("<{}> cannot be nested inside a <sensor>", tag.name()),
                    ))
                }
            }
        }
        let film = film.unwrap_or(DEFAULT_FILM);
        let sampler = sampler.unwrap_or_default();

        let mut pr = Params::new(p, o);
        let to_world = pr.transform("to_world")?.unwrap_or(Mat4::IDENTITY);
        let near = pr.float("near_clip")?.unwrap_or(1e-2);
        let far = pr.float("far_clip")?.unwrap_or(1e4);
        // Read by Mitsuba's projective cameras (depth of field is thinlens'),
        // so accepted and ignored.
        let _ = pr.float("focus_distance")?;
        let fov = pr.float("fov")?;
        let fov_node = pr.node("fov");
        let (fov_deg, axis) = match fov {
            Some(f) => {
                if pr.has("focal_length") {
                    return Err(self.err(
                        obj.node,
                        "please specify either a focal length ('focal_length') or a field of view ('fov'), not both",
                    ));
                }
                let axis_s = pr.string("fov_axis")?.unwrap_or_else(|| "x".into());
                let axis = FovAxis::parse(&axis_s.to_ascii_lowercase()).ok_or_else(|| {
                    self.err(
                        pr.node("fov_axis"),
                        format!("fov_axis must be one of x, y, diagonal, smaller, larger; got '{axis_s}'"),
                    )
                })?;
                (f, axis)
            }
            None => {
                if pr.has("fov_axis") {
                    return Err(self.err(
                        pr.node("fov_axis"),
                        "fov_axis is only meaningful together with fov (without fov, the focal_length, default 50mm, sets the diagonal field of view)",
                    ));
                }
                // Mitsuba: a 35 mm-equivalent focal length (default 50mm)
                // sets the diagonal field of view.
                let s = pr.string("focal_length")?.unwrap_or_else(|| "50mm".into());
                let num = s.trim().strip_suffix("mm").unwrap_or(s.trim());
                let f: f64 = num.trim().parse().ok().filter(|f: &f64| *f > 0.0 && f.is_finite()).ok_or_else(|| {
                    self.err(
                        pr.node("focal_length"),
                        format!("could not parse the focal length \"{s}\" (expected a positive number of millimetres, e.g. \"50mm\")"),
                    )
                })?;
                let diag = (36.0f64 * 36.0 + 24.0 * 24.0).sqrt();
                (
                    2.0 * (diag / (2.0 * f)).atan().to_degrees(),
                    FovAxis::Diagonal,
                )
            }
        };
        pr.finish()?;
        let camera = Camera::new(
            to_world,
            fov_deg as f32,
            axis,
            film.width,
            film.height,
            near as f32,
            far as f32,
        )
        .map_err(|e| self.err(if fov.is_some() { fov_node } else { obj.node }, e))?;
        Ok((camera, film, sampler))
    }

    /// Mitsuba's camera for a scene without a sensor: 45 degrees about x,
    /// placed on the -z side of the scene's bounding box so that it sees all
    /// of it, looking along +z.
    fn default_sensor(&self, node: Node) -> Result<(Camera, Film, SamplerSpec), SceneError> {
        let film = DEFAULT_FILM;
        let bounds = self
            .shapes
            .iter()
            .fold(Aabb::EMPTY, |b, s| b.union(&s.geometry.bounds()));
        let fov = 45.0f32;
        let (to_world, near, far) = {
            let ext = bounds.extent().max_element();
            let distance = ext / (2.0 * (fov * 0.5).to_radians().tan());
            if !bounds.is_empty() && distance > 0.0 && distance.is_finite() {
                let c = bounds.center();
                (
                    Mat4::from_translation(Vec3::new(c.x, c.y, bounds.min.z - distance)),
                    distance / 100.0,
                    ext * 5.0 + distance,
                )
            } else {
                (Mat4::IDENTITY, 1e-2, 1e4)
            }
        };
        let camera = Camera::new(
            to_world,
            fov,
            FovAxis::X,
            film.width,
            film.height,
            near,
            far,
        )
        .map_err(|e| self.err(node, format!("default camera: {e}")))?;
        Ok((camera, film, SamplerSpec::default()))
    }

    fn make_film(&mut self, o: usize) -> Result<Film, SceneError> {
        let p = self.p;
        let obj = &p.objects[o];
        if obj.kind != "hdrfilm" {
            return Err(self.err(
                obj.node,
                format!("unsupported film type '{}'; supported: hdrfilm", obj.kind),
            ));
        }
        let mut pr = Params::new(p, o);
        let width = pr.integer("width")?.unwrap_or(DEFAULT_FILM.width as i64);
        let height = pr.integer("height")?.unwrap_or(DEFAULT_FILM.height as i64);
        // Output encoding: accepted, ignored (caustica writes its own files).
        for s in ["pixel_format", "component_format", "file_format"] {
            pr.string(s)?;
        }
        let wnode = pr.node("width");
        let hnode = pr.node("height");
        pr.finish()?;
        for (v, n, what) in [(width, wnode, "width"), (height, hnode, "height")] {
            if v <= 0 || v > u32::MAX as i64 {
                return Err(self.err(
                    n,
                    format!("film {what} must be a positive integer, got {v}"),
                ));
            }
        }
        let pixels = width as u64 * height as u64;
        if pixels > MAX_FILM_PIXELS {
            return Err(self.err(
                obj.node,
                format!(
                    "film of {width} x {height} = {pixels} pixels is too large; at most {MAX_FILM_PIXELS} (2^28) pixels are supported"
                ),
            ));
        }
        let mut have_filter = false;
        for child in &obj.children {
            let t = match child.kind {
                ChildKind::Nested(t) if p.objects[t].tag == Tag::RFilter => t,
                _ => {
                    return Err(self.err(
                        child.node,
                        format!(
                            "{} cannot be nested inside a <film>; only <rfilter>",
                            describe(child.node)
                        ),
                    ))
                }
            };
            if have_filter {
                return Err(self.err(child.node, "more than one <rfilter> in the film"));
            }
            have_filter = true;
            let f = &p.objects[t];
            if f.kind != "box" {
                return Err(self.err(
                    f.node,
                    format!("unsupported rfilter type '{}'; supported: box", f.kind),
                ));
            }
            Params::new(p, t).finish()?;
            self.no_children(t)?;
        }
        Ok(Film {
            width: width as u32,
            height: height as u32,
        })
    }

    fn make_sampler(&mut self, o: usize) -> Result<SamplerSpec, SceneError> {
        let p = self.p;
        let obj = &p.objects[o];
        let mut pr = Params::new(p, o);
        let count = pr.integer("sample_count")?.unwrap_or(4);
        let node = pr.node("sample_count");
        if count <= 0 || count > u32::MAX as i64 {
            return Err(self.err(
                node,
                format!("sample_count must be an integer from 1 to 4294967295, got {count}"),
            ));
        }
        let props = pr.rest()?;
        self.no_children(o)?;
        Ok(SamplerSpec {
            kind: obj.kind.clone(),
            sample_count: count as u32,
            props,
        })
    }

    fn make_integrator(&mut self, o: usize) -> Result<IntegratorSpec, SceneError> {
        let p = self.p;
        let obj = &p.objects[o];
        let props = Params::new(p, o).rest()?;
        let mut nested = None;
        for child in &obj.children {
            match child.kind {
                ChildKind::Nested(t) if p.objects[t].tag == Tag::Integrator => {
                    if nested.is_some() {
                        return Err(self.err(child.node, "an integrator can nest only one other"));
                    }
                    nested = Some(Box::new(self.make_integrator(t)?));
                }
                _ => {
                    return Err(self.err(
                        child.node,
                        format!(
                            "{} cannot contain {}; only a nested <integrator>",
                            describe(obj.node),
                            describe(child.node)
                        ),
                    ))
                }
            }
        }
        Ok(IntegratorSpec {
            kind: obj.kind.clone(),
            props,
            nested,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load(xml: &str) -> Result<Scene, SceneError> {
        load_scene_str(xml, Path::new("."), &[])
    }

    fn scene(body: &str) -> String {
        format!("<scene version=\"3.0.0\">\n{body}\n</scene>")
    }

    fn mesh(s: &Scene, i: usize) -> &TriangleMesh {
        match &s.shapes[i].geometry {
            Geometry::Mesh(m) => m,
            g => panic!("not a mesh: {g:?}"),
        }
    }

    #[test]
    fn transform_children_apply_in_document_order() {
        let s = load(&scene(
            r#"<shape type="rectangle"><transform name="to_world">
                <translate x="1"/>
                <scale value="2"/>
            </transform></shape>"#,
        ))
        .unwrap();
        // translate first, then scale: (-1,-1,0) -> (0,-1,0) -> (0,-2,0).
        assert_eq!(mesh(&s, 0).positions[0], Vec3::new(0.0, -2.0, 0.0));
        let s = load(&scene(
            r#"<shape type="rectangle"><transform name="to_world">
                <scale value="2"/>
                <translate x="1"/>
            </transform></shape>"#,
        ))
        .unwrap();
        assert_eq!(mesh(&s, 0).positions[0], Vec3::new(-1.0, -2.0, 0.0));
    }

    #[test]
    fn rotate_then_translate_and_matrix() {
        let s = load(&scene(
            r#"<shape type="rectangle"><transform name="to_world">
                <rotate value="0, 0, 1" angle="90"/>
                <translate value="10 0 0"/>
                <matrix value="1 0 0 0  0 1 0 0  0 0 1 5  0 0 0 1"/>
            </transform></shape>"#,
        ))
        .unwrap();
        // (1,-1,0) rotated 90 degrees about z -> (1,1,0); +10 x; +5 z.
        let p = mesh(&s, 0).positions[1];
        assert!(p.abs_diff_eq(Vec3::new(11.0, 1.0, 5.0), 1e-5), "{p}");
    }

    #[test]
    fn sensor_lookat_matches_mitsuba() {
        let s = load(&scene(
            r#"<sensor type="perspective">
                <float name="fov" value="45"/>
                <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
                <film type="hdrfilm"><integer name="width" value="64"/><integer name="height" value="32"/></film>
            </sensor>"#,
        ))
        .unwrap();
        let m = s.camera.to_world;
        assert!(m.x_axis.truncate().abs_diff_eq(-Vec3::X, 1e-6));
        assert!(m.y_axis.truncate().abs_diff_eq(Vec3::Y, 1e-6));
        assert!(m.z_axis.truncate().abs_diff_eq(-Vec3::Z, 1e-6));
        assert_eq!(m.w_axis.truncate(), Vec3::new(0.0, 0.0, 5.0));
        assert_eq!(
            s.film,
            Film {
                width: 64,
                height: 32
            }
        );
        assert!((s.camera.tan_half_x - (22.5f32).to_radians().tan()).abs() < 1e-6);
    }

    #[test]
    fn default_substitution_and_define_override() {
        let xml = scene(
            r#"<default name="spp" value="8"/>
               <default name="w" value="20"/>
               <sensor type="perspective"><float name="fov" value="30"/>
                 <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
                 <film type="hdrfilm"><integer name="width" value="$w"/><integer name="height" value="1$w"/></film>
               </sensor>"#,
        );
        let s = load(&xml).unwrap();
        assert_eq!(s.sampler.sample_count, 8);
        assert_eq!(
            s.film,
            Film {
                width: 20,
                height: 120
            }
        );
        let defines = vec![("spp".to_string(), "64".to_string())];
        let s = load_scene_str(&xml, Path::new("."), &defines).unwrap();
        assert_eq!(s.sampler.sample_count, 64);
        assert_eq!(s.film.width, 20);
        // Undefined parameter.
        let e = load(&scene(
            r#"<integrator type="path"><integer name="max_depth" value="$depth"/></integrator>"#,
        ))
        .unwrap_err();
        assert!(e.message.contains("undefined parameter"), "{e}");
        assert_eq!(e.line, Some(2));
    }

    #[test]
    fn longest_parameter_name_wins() {
        let xml = scene(
            r#"<default name="a" value="1"/><default name="ab" value="7"/>
               <integrator type="path"><integer name="max_depth" value="$ab"/></integrator>"#,
        );
        let s = load(&xml).unwrap();
        assert_eq!(
            s.integrator.props.get("max_depth"),
            Some(&Value::Integer(7))
        );
    }

    #[test]
    fn area_light_rectangle_faces_down_in_cornell_box() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.xml");
        let s = load_scene(&path, &[]).unwrap();
        let lights: Vec<_> = s
            .emitters
            .iter()
            .filter_map(|e| match e {
                Emitter::Area { shape, radiance } => Some((*shape, *radiance)),
                _ => None,
            })
            .collect();
        assert_eq!(lights.len(), 1);
        let (li, radiance) = lights[0];
        assert_eq!(radiance, Vec3::new(17.0, 12.0, 4.0));
        let light = &s.shapes[li];
        let m = mesh(&s, li);
        let room = s.bounds();
        for t in &m.indices {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            let mut n = (b - a).cross(c - a).normalize();
            if light.flip_normals {
                n = -n;
            }
            assert!(n.abs_diff_eq(-Vec3::Y, 1e-5), "light normal {n}");
            // Just under the ceiling, inside the room.
            assert!(a.y < room.max.y && a.y > room.max.y - 0.1, "{a}");
        }
        assert_eq!(
            s.film,
            Film {
                width: 256,
                height: 256
            }
        );
        assert_eq!(s.sampler.sample_count, 16);
        assert_eq!(s.integrator.kind, "direct");
        // The camera sees the light's front? It looks at the box from +z.
        assert!(s.camera.position().z > room.max.z);
    }

    #[test]
    fn cornell_box_surfaces_face_the_room() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.xml");
        let s = load_scene(&path, &[]).unwrap();
        assert_eq!(s.shapes.len(), 8);
        for (i, shape) in s.shapes.iter().enumerate() {
            let m = mesh(&s, i);
            let b = shape.geometry.bounds();
            assert!(
                b.min.cmpge(Vec3::splat(-1.0 - 1e-5)).all()
                    && b.max.cmple(Vec3::splat(1.0 + 1e-5)).all()
            );
            let is_box = shape.name.ends_with("_box");
            if is_box {
                // Standing on the floor.
                assert!((b.min.y + 1.0).abs() < 1e-5, "{}: {b:?}", shape.name);
            }
            for t in &m.indices {
                let [a, bb, c] = t.map(|i| m.positions[i as usize]);
                let n = (bb - a).cross(c - a);
                let centroid = (a + bb + c) / 3.0;
                let towards = if is_box {
                    centroid - b.center()
                } else {
                    -centroid
                };
                assert!(n.dot(towards) > 0.0, "{} faces the wrong way", shape.name);
            }
        }
    }

    #[test]
    fn shipped_meshes_are_wound_outward() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/meshes");
        let torus = mesh_io::load_obj(&dir.join("torus.obj"), true).unwrap();
        let ns = torus.normals.as_ref().unwrap();
        for t in &torus.indices {
            let [a, b, c] = t.map(|i| torus.positions[i as usize]);
            assert!((b - a).cross(c - a).dot(ns[t[0] as usize]) > 0.0);
        }
        let blob = mesh_io::load_ply(&dir.join("blob.ply")).unwrap();
        assert_eq!(blob.indices.len(), 5120);
        for t in &blob.indices {
            let [a, b, c] = t.map(|i| blob.positions[i as usize]);
            assert!((b - a).cross(c - a).dot(a + b + c) > 0.0);
        }
        for f in ["torus.obj", "blob.ply"] {
            assert!(std::fs::metadata(dir.join(f)).unwrap().len() < 500_000);
        }
    }

    #[test]
    fn shipped_scenes_load() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
        for f in ["cornell-box.xml", "obj-scene.xml", "ply-scene.xml"] {
            let s = load_scene(&dir.join(f), &[]).unwrap_or_else(|e| panic!("{e}"));
            assert!(
                s.emitters.iter().any(|e| matches!(e, Emitter::Area { .. })),
                "{f}"
            );
            assert!(s.triangle_count() > 0, "{f}");
        }
    }

    #[test]
    fn bsdf_refs_are_shared_and_default_bsdf() {
        let s = load(&scene(
            r#"<bsdf type="diffuse" id="red"><rgb name="reflectance" value="0.8, 0.1, 0.1"/></bsdf>
               <shape type="cube"><ref id="red"/></shape>
               <shape type="rectangle"><ref name="bsdf" id="red"/></shape>
               <shape type="disk"><bsdf type="diffuse" id="inner"><float name="reflectance" value="0.25"/></bsdf></shape>
               <shape type="sphere"><ref id="inner"/></shape>
               <shape type="sphere"/>"#,
        ))
        .unwrap();
        assert_eq!(s.shapes[0].bsdf, s.shapes[1].bsdf);
        assert_eq!(
            s.bsdfs[s.shapes[0].bsdf],
            Bsdf::diffuse(Vec3::new(0.8, 0.1, 0.1))
        );
        assert_eq!(s.shapes[2].bsdf, s.shapes[3].bsdf);
        assert_eq!(s.bsdfs[s.shapes[4].bsdf], Bsdf::diffuse(Vec3::splat(0.5)));
        assert_eq!(s.shapes[4].name, "sphere@7");
    }

    #[test]
    fn sphere_from_to_world() {
        let s = load(&scene(
            r#"<shape type="sphere" id="ball"><float name="radius" value="0.5"/><point name="center" x="1"/>
                 <transform name="to_world"><scale value="2"/><rotate y="1" angle="30"/><translate value="0 3 0"/></transform>
                 <boolean name="flip_normals" value="true"/></shape>"#,
        ))
        .unwrap();
        match s.shapes[0].geometry {
            Geometry::Sphere { center, radius } => {
                let expected = Mat4::from_translation(Vec3::new(0.0, 3.0, 0.0))
                    * Mat4::from_rotation_y(30f32.to_radians())
                    * Vec3::new(2.0, 0.0, 0.0).extend(1.0);
                assert!(center.abs_diff_eq(expected.truncate(), 1e-5), "{center}");
                assert!((radius - 1.0).abs() < 1e-6);
            }
            _ => panic!(),
        }
        assert!(s.shapes[0].flip_normals);
        assert_eq!(s.shapes[0].name, "ball");
        let e = load(&scene(
            r#"<shape type="sphere"><transform name="to_world"><scale x="1" y="2" z="1"/></transform></shape>"#,
        ))
        .unwrap_err();
        assert!(e.message.contains("similarity"), "{e}");
    }

    #[test]
    fn mirrored_rectangle_keeps_mitsuba_normal() {
        // scale z by -1 leaves the plane in place but Mitsuba's analytic
        // normal (inverse transpose of +z) becomes -z.
        let s = load(&scene(
            r#"<shape type="rectangle"><transform name="to_world"><scale z="-1"/></transform></shape>"#,
        ))
        .unwrap();
        let m = mesh(&s, 0);
        let [a, b, c] = m.indices[0].map(|i| m.positions[i as usize]);
        assert!((b - a).cross(c - a).normalize().abs_diff_eq(-Vec3::Z, 1e-6));
    }

    #[test]
    fn emitters_and_integrator_props() {
        let s = load(&scene(
            r#"<emitter type="point"><point name="position" value="1, 2, 3"/><rgb name="intensity" value="5"/></emitter>
               <emitter type="point"><transform name="to_world"><translate y="4"/></transform></emitter>
               <emitter type="constant"><spectrum name="radiance" value="0.25"/></emitter>
               <integrator type="photon_mapping"><integer name="photons" value="100000"/><float name="radius" value="0.1"/><boolean name="final_gather" value="TRUE"/><string name="mode" value="fast"/></integrator>
               <shape type="rectangle"><emitter type="area"/></shape>"#,
        ))
        .unwrap();
        assert_eq!(
            s.emitters[0],
            Emitter::Point {
                position: Vec3::new(1.0, 2.0, 3.0),
                intensity: Vec3::splat(5.0)
            }
        );
        assert_eq!(
            s.emitters[1],
            Emitter::Point {
                position: Vec3::new(0.0, 4.0, 0.0),
                intensity: Vec3::ONE
            }
        );
        assert_eq!(
            s.emitters[2],
            Emitter::Constant {
                radiance: Vec3::splat(0.25)
            }
        );
        assert_eq!(
            s.emitters[3],
            Emitter::Area {
                shape: 0,
                radiance: Vec3::ONE
            }
        );
        assert_eq!(s.shapes[0].emitter, Some(3));
        assert_eq!(s.integrator.kind, "photon_mapping");
        let props = &s.integrator.props;
        assert_eq!(props.integer("photons", 0), Ok(100000));
        assert_eq!(props.float("radius", 0.0), Ok(0.1));
        assert_eq!(props.boolean("final_gather", false), Ok(true));
        assert_eq!(props.get("mode"), Some(&Value::String("fast".into())));
    }

    #[test]
    fn no_sensor_gives_mitsuba_default_camera() {
        let s = load(&scene(r#"<shape type="cube"/>"#)).unwrap();
        assert_eq!(s.film, DEFAULT_FILM);
        assert_eq!(s.sampler, SamplerSpec::default());
        assert_eq!(s.integrator, IntegratorSpec::default());
        // 45 degrees about x, centred on the box, on its -z side.
        assert!((s.camera.tan_half_x - (22.5f32).to_radians().tan()).abs() < 1e-6);
        let d = 2.0 / (2.0 * (22.5f32).to_radians().tan());
        assert!(s
            .camera
            .position()
            .abs_diff_eq(Vec3::new(0.0, 0.0, -1.0 - d), 1e-5));
        let s = load(&scene("")).unwrap();
        assert_eq!(s.camera.to_world, Mat4::IDENTITY);
    }

    #[test]
    fn focal_length_default_is_50mm_diagonal() {
        let s = load(&scene(r#"<sensor type="perspective"><film type="hdrfilm"><integer name="width" value="36"/><integer name="height" value="24"/></film></sensor>"#)).unwrap();
        // A 36 x 24 film with a 50 mm lens: tan(half fov x) = 18 / 50.
        assert!(
            (s.camera.tan_half_x - 0.36).abs() < 1e-5,
            "{}",
            s.camera.tan_half_x
        );
        let e = load(&scene(r#"<sensor type="perspective"><float name="fov" value="30"/><string name="focal_length" value="35mm"/></sensor>"#)).unwrap_err();
        assert!(e.message.contains("either a focal length"), "{e}");
    }

    #[test]
    fn errors_carry_positions() {
        let e = load("<scene version=\"3.0.0\">\n  <shape type=\"sphere\">\n    <float name=\"radius\" value=\"abc\"/>\n  </shape>\n</scene>").unwrap_err();
        assert_eq!((e.line, e.column), (Some(3), Some(5)));
        assert!(e.message.contains("abc"), "{e}");
        let e = load(&scene(r#"<shape type="sphere"><float name="radius" value="1"/><float name="radius" value="2"/></shape>"#)).unwrap_err();
        assert!(e.message.contains("twice"), "{e}");
        let e = load(&scene(
            r#"<shape type="sphere"><string name="radius" value="1"/></shape>"#,
        ))
        .unwrap_err();
        assert!(e.message.contains("must be a <float>"), "{e}");
        let e = load(&scene(
            r#"<shape type="sphere"><float name="radiuss" value="1"/></shape>"#,
        ))
        .unwrap_err();
        assert!(
            e.message.contains("unknown parameter 'radiuss'") && e.message.contains("radius"),
            "{e}"
        );
        let e = load(&scene(r#"<bsdf type="roughplastic"/>"#)).unwrap_err();
        assert_eq!(
            e.message,
            "unsupported bsdf type 'roughplastic'; supported: diffuse, conductor, roughconductor, dielectric, plastic, twosided"
        );
        assert_eq!(e.line, Some(2));
        let e = load(&scene(
            r#"<bsdf type="diffuse"><texture type="bitmap" name="reflectance"/></bsdf>"#,
        ))
        .unwrap_err();
        assert!(e.message.contains("needs <string name=\"filename\""), "{e}");
        let e = load(&scene(
            r#"<bsdf type="diffuse"><rgb name="reflectance" value="1.5"/></bsdf>"#,
        ))
        .unwrap_err();
        assert!(e.message.contains("[0, 1]"), "{e}");
        let e = load("<scene><shape type=\"cube\"/></scene>").unwrap_err();
        assert!(e.message.contains("version"), "{e}");
        let e = load("<scene version=\"1.0.0\"/>").unwrap_err();
        assert!(e.message.contains("unsupported scene version"), "{e}");
        let e = load(&scene(r#"<emitter type="area"/>"#)).unwrap_err();
        assert!(e.message.contains("inside the <shape>"), "{e}");
        let e = load(&scene(r#"<sensor type="perspective"><float name="fov" value="40"/><film type="hdrfilm"><rfilter type="gaussian"/></film></sensor>"#)).unwrap_err();
        assert!(
            e.message.contains("unsupported rfilter type 'gaussian'"),
            "{e}"
        );
        let e = load(&scene(r#"<spectrum name="x" value="400:1, 500:2"/>"#)).unwrap_err();
        assert!(e.message.contains("uniform"), "{e}");
    }
}
