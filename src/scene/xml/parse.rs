//! Pass 1, parse: walk the document in order, substituting `$name`
//! parameters (caller defines first, then `<default>`s as they are met), and
//! turn every object tag into an [`Obj`] holding its typed parameters, nested
//! objects and `<ref>`s. Value tags and transforms are fully parsed and
//! checked here, so their errors carry their own position.

use std::collections::HashMap;
use std::path::PathBuf;

use glam::{Mat4, Vec3};
use roxmltree::{Document, Node, NodeType};

use super::super::{transform, SceneError};
use super::MAX_DEPTH;

/// The object tags of the subset.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Tag {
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
    pub(super) fn from_name(s: &str) -> Option<Tag> {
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

    pub(super) fn name(self) -> &'static str {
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
pub(super) enum PValue {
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
    pub(super) fn tag(&self) -> &'static str {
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

pub(super) struct Prop<'a, 'i> {
    pub(super) name: String,
    pub(super) value: PValue,
    pub(super) node: Node<'a, 'i>,
}

pub(super) enum ChildKind {
    Nested(usize),
    Ref(String),
}

pub(super) struct Child<'a, 'i> {
    pub(super) kind: ChildKind,
    pub(super) node: Node<'a, 'i>,
    /// The `name` attribute of a nested object or `<ref>` (the parameter it
    /// fills, e.g. `reflectance` for a texture).
    pub(super) name: Option<String>,
}

/// One object tag with everything inside it.
pub(super) struct Obj<'a, 'i> {
    pub(super) tag: Tag,
    /// The `type` attribute.
    pub(super) kind: String,
    pub(super) id: Option<String>,
    pub(super) node: Node<'a, 'i>,
    pub(super) props: Vec<Prop<'a, 'i>>,
    pub(super) children: Vec<Child<'a, 'i>>,
}

pub(super) fn position(doc: &Document, node: Node) -> (u32, u32) {
    let p = doc.text_pos_at(node.range().start);
    (p.row, p.col)
}

pub(super) fn error_at(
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
pub(super) fn describe(node: Node) -> String {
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
pub(super) fn tokenize(s: &str) -> Vec<&str> {
    s.split(|c: char| c == ',' || c.is_whitespace())
        .filter(|t| !t.is_empty())
        .collect()
}

/// The attributes of one element after `$name` substitution.
pub(super) struct Attrs<'a, 'i> {
    pub(super) node: Node<'a, 'i>,
    pub(super) list: Vec<(String, String)>,
}

impl Attrs<'_, '_> {
    pub(super) fn get(&self, name: &str) -> Option<&str> {
        self.list
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }

    pub(super) fn has(&self, name: &str) -> bool {
        self.get(name).is_some()
    }
}

pub(super) struct Parser<'a, 'i> {
    pub(super) doc: &'a Document<'i>,
    pub(super) file: Option<PathBuf>,
    /// `$name` parameters: caller defines, then `<default>`s in document order.
    pub(super) params: Vec<(String, String)>,
    pub(super) objects: Vec<Obj<'a, 'i>>,
    pub(super) ids: HashMap<String, usize>,
}

impl<'a, 'i> Parser<'a, 'i> {
    pub(super) fn err(&self, node: Node, msg: impl Into<String>) -> SceneError {
        error_at(self.doc, &self.file, node, msg)
    }

    /// Substitute parameters into every attribute (as Mitsuba does: longest
    /// names first; any `$` left over is an undefined parameter), then check
    /// the attribute names against `allowed` and `required`.
    pub(super) fn attrs(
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

    pub(super) fn parse_root(&mut self) -> Result<usize, SceneError> {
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

    pub(super) fn parse_object(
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

    pub(super) fn parse_body(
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

    pub(super) fn add_prop(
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

    pub(super) fn parse_child(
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

    pub(super) fn float(&self, node: Node, s: &str) -> Result<f64, SceneError> {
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

    pub(super) fn float3(&self, node: Node, s: &str, what: &str) -> Result<Vec3, SceneError> {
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
    pub(super) fn xyz(&self, a: &Attrs<'a, 'i>, default: f32) -> Result<Vec3, SceneError> {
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

    pub(super) fn parse_value(
        &mut self,
        node: Node<'a, 'i>,
    ) -> Result<(String, PValue), SceneError> {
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
    pub(super) fn parse_transform(&self, node: Node<'a, 'i>) -> Result<Mat4, SceneError> {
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
