//! Pass 1, the value tags: numbers, `<point>`/`<vector>`/`<rgb>` triples,
//! `<spectrum>` (inline pairs, files, plugins, blackbody) and `<transform>`,
//! parsed and checked where they are met so their errors carry their own
//! position.

use glam::{Mat4, Vec3};
use roxmltree::{Node, NodeType};

use super::super::super::{transform, SceneError};
use super::{describe, quote, tokenize, Attrs, PValue, Parser};

impl<'a, 'i> Parser<'a, 'i> {
    pub(super) fn float(&self, node: Node, s: &str) -> Result<f64, SceneError> {
        s.trim().parse::<f64>().map_err(|_| {
            self.err(
                node,
                format!(
                    "could not parse floating point value \"{}\" in {}",
                    quote(s),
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
                    "{what} in {} must have exactly 3 values, got \"{}\"",
                    describe(node),
                    quote(s)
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
                        "\"value\" of {} must have exactly 1 or 3 numbers, got \"{}\"",
                        describe(node),
                        quote(v)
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
                if tag == "spectrum" && node.has_attribute("type") {
                    return self.spectrum_plugin(node);
                }
                if tag == "spectrum" && node.has_attribute("filename") {
                    return self.spectrum_file(node);
                }
                let a = self.attrs(node, &["name", "value"], &["name", "value"])?;
                let s = a.get("value").unwrap_or_default().to_string();
                let v = match tag {
                    "integer" => PValue::Integer(s.trim().parse::<i64>().map_err(|_| {
                        self.err(
                            node,
                            format!("could not parse integer value \"{}\" in {}", quote(&s), describe(node)),
                        )
                    })?),
                    "float" => PValue::Float(self.float(node, &s)?),
                    "boolean" => match s.trim().to_ascii_lowercase().as_str() {
                        "true" => PValue::Boolean(true),
                        "false" => PValue::Boolean(false),
                        _ => {
                            return Err(self.err(
                                node,
                                format!("could not parse boolean value \"{}\" in {} -- must be \"true\" or \"false\"", quote(&s), describe(node)),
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
                                    format!("<rgb> requires one or three values, got \"{}\" in {}", quote(&s), describe(node)),
                                ))
                            }
                        };
                        PValue::Rgb(c)
                    }
                    _ => {
                        // spectrum
                        let t = tokenize(&s);
                        if t.len() == 1 && !t[0].contains(':') {
                            PValue::Uniform(self.float(node, t[0])?)
                        } else {
                            let mut pairs = Vec::with_capacity(t.len());
                            for tok in t {
                                let bad = || {
                                    self.err(
                                        node,
                                        format!(
                                            "could not parse wavelength:value pair \"{}\" in {} (expected e.g. value=\"400:0.1, 500:0.3\")",
                                            quote(tok),
                                            describe(node)
                                        ),
                                    )
                                };
                                let (l, v) = tok.split_once(':').ok_or_else(bad)?;
                                let l = l.trim().parse::<f64>().map_err(|_| bad())?;
                                let v = v.trim().parse::<f64>().map_err(|_| bad())?;
                                pairs.push((l, v));
                            }
                            self.check_pairs(node, &pairs)?;
                            PValue::Spectrum(pairs)
                        }
                    }
                };
                (a, v)
            }
        };
        Ok((a.get("name").unwrap_or_default().to_string(), value))
    }

    /// A wavelength:value list is well formed (the conversion itself waits
    /// for the build, which knows whether it is a reflectance).
    fn check_pairs(&self, node: Node, pairs: &[(f64, f64)]) -> Result<(), SceneError> {
        crate::scene::spectrum::list_to_srgb(pairs, false)
            .map(|_| ())
            .map_err(|e| self.err(node, format!("{}: {e}", describe(node))))
    }

    /// `<spectrum name="..." filename="file.spd"/>`: a wavelength:value
    /// list from a file, looked up like any file name.
    fn spectrum_file(&mut self, node: Node<'a, 'i>) -> Result<(String, PValue), SceneError> {
        let a = self.attrs(node, &["name", "filename"], &["name", "filename"])?;
        let name = a.get("name").unwrap_or_default().to_string();
        let file = a.get("filename").unwrap_or_default().to_string();
        let dir = self.dir.clone();
        let Some(path) = self
            .candidates(&file, Some(&dir))
            .into_iter()
            .find(|c| c.is_file())
        else {
            return Err(self.err(
                node,
                format!("spectrum file \"{}\" not found", quote(&file)),
            ));
        };
        const MAX_SPD_BYTES: u64 = 64 << 20;
        let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        if size > MAX_SPD_BYTES {
            return Err(self.err(
                node,
                format!(
                    "spectrum file \"{}\" is {size} bytes; at most {MAX_SPD_BYTES} are read",
                    path.display()
                ),
            ));
        }
        let text = std::fs::read_to_string(&path).map_err(|e| {
            self.err(
                node,
                format!("cannot read spectrum file \"{}\": {e}", path.display()),
            )
        })?;
        let pairs = crate::scene::spectrum::parse_spd(&text)
            .map_err(|e| self.err(node, format!("spectrum file \"{}\": {e}", path.display())))?;
        self.check_pairs(node, &pairs)?;
        Ok((name, PValue::Spectrum(pairs)))
    }

    /// `<spectrum type="..." name="...">` (Mitsuba 3's spectrum plugins),
    /// as Mitsuba 3.9.1 reads them:
    /// - `blackbody` (`temperature`, kelvin): see `spectrum::blackbody_to_srgb`;
    /// - `uniform` (`value`, required): grey `value` (`uniform.cpp`);
    /// - `d65` (`scale`, default 1; optional `<rgb name="color">`): in
    ///   Mitsuba's RGB variants the illuminant is white, so grey `scale`, or
    ///   `color * scale` unclamped (`d65.cpp` turns itself into `uniform` or
    ///   an unbounded `srgb`); a nested texture child is refused;
    /// - `regular` (`wavelength_min`, `wavelength_max`, `values`: evenly
    ///   spaced samples) and `irregular` (`wavelengths`, `values`): the
    ///   piecewise-linear spectrum of those samples, converted to RGB as a
    ///   `value="400:0.1, ..."` list is (`spectrum::list_to_srgb_lit`), which
    ///   is what Mitsuba's spectral variants render; its RGB variants load
    ///   them but stop at the first evaluation ("eval(): not implemented").
    fn spectrum_plugin(&mut self, node: Node<'a, 'i>) -> Result<(String, PValue), SceneError> {
        let a = self.attrs(node, &["name", "type"], &["name", "type"])?;
        let name = a.get("name").unwrap_or_default().to_string();
        let kind = a.get("type").unwrap_or_default().to_string();
        let allowed: &[&str] = match kind.as_str() {
            "blackbody" => &["temperature"],
            "uniform" => &["value", "wavelength_min", "wavelength_max"],
            "d65" => &["scale", "color"],
            "regular" => &["wavelength_min", "wavelength_max", "values"],
            "irregular" => &["wavelengths", "values"],
            _ => {
                return Err(self.err(
                    node,
                    format!(
                        "unsupported spectrum type \"{}\" in {}; supported: blackbody, uniform, d65, regular, irregular (or a value, a wavelength:value list or a .spd file without a type)",
                        quote(&kind),
                        describe(node)
                    ),
                ));
            }
        };
        let mut props: Vec<(String, PValue, Node<'a, 'i>)> = Vec::new();
        for c in node.children() {
            match c.node_type() {
                NodeType::Element => {}
                NodeType::Text if c.text().is_some_and(|t| !t.trim().is_empty()) => {
                    return Err(self.err(c, format!("unexpected text inside {}", describe(node))));
                }
                _ => continue,
            }
            let tag = c.tag_name().name();
            if !matches!(tag, "float" | "integer" | "string" | "rgb") {
                return Err(self.err(
                    c,
                    format!(
                        "spectrum type '{kind}' takes {} as <float>, <integer>, <string> or <rgb>, found {}",
                        allowed.join(", "),
                        describe(c)
                    ),
                ));
            }
            let (n, v) = self.parse_value(c)?;
            if !allowed.contains(&n.as_str()) || props.iter().any(|(m, ..)| *m == n) {
                return Err(self.err(
                    c,
                    format!(
                        "spectrum type '{kind}' takes one each of {}, found {}",
                        allowed.join(", "),
                        describe(c)
                    ),
                ));
            }
            props.push((n, v, c));
        }
        let get = |n: &str| props.iter().find(|(m, ..)| m == n);
        // A number (float or integer) property; `None` where absent.
        let number = |this: &Self, n: &str| -> Result<Option<f64>, SceneError> {
            match get(n) {
                None => Ok(None),
                Some((_, PValue::Float(v), _)) => Ok(Some(*v)),
                Some((_, PValue::Integer(v), _)) => Ok(Some(*v as f64)),
                Some((_, _, c)) => Err(this.err(
                    *c,
                    format!(
                        "spectrum type '{kind}': '{n}' must be a number, found {}",
                        describe(*c)
                    ),
                )),
            }
        };
        let required = |this: &Self, n: &str, v: Option<f64>| -> Result<f64, SceneError> {
            v.ok_or_else(|| {
                this.err(
                    node,
                    format!("spectrum type '{kind}' needs <float name=\"{n}\" value=\"...\"/>"),
                )
            })
        };
        // A comma or space separated list of numbers given as a <string>.
        let list = |this: &Self, n: &str| -> Result<Vec<f64>, SceneError> {
            match get(n) {
                Some((_, PValue::Str(s), c)) => {
                    tokenize(s).into_iter().map(|t| this.float(*c, t)).collect()
                }
                Some((_, _, c)) => Err(this.err(
                    *c,
                    format!(
                        "spectrum type '{kind}': '{n}' must be a <string> of numbers, found {}",
                        describe(*c)
                    ),
                )),
                None => Err(this.err(
                    node,
                    format!(
                        "spectrum type '{kind}' needs <string name=\"{n}\" value=\"v1, v2, ...\"/>"
                    ),
                )),
            }
        };
        let value = match kind.as_str() {
            "blackbody" => {
                let t = required(self, "temperature", number(self, "temperature")?)?;
                crate::scene::spectrum::blackbody_to_srgb(t)
                    .map_err(|e| self.err(node, format!("spectrum type 'blackbody': {e}")))?;
                PValue::Blackbody(t)
            }
            "uniform" => {
                let v = required(self, "value", number(self, "value")?)?;
                PValue::Uniform(v)
            }
            "d65" => {
                let scale = number(self, "scale")?.unwrap_or(1.0);
                match get("color") {
                    None => PValue::Uniform(scale),
                    Some((_, PValue::Rgb(c), _)) => PValue::Rgb(*c * scale as f32),
                    Some((_, _, c)) => {
                        return Err(self.err(
                            *c,
                            format!(
                                "spectrum type 'd65': 'color' must be an <rgb>, found {}",
                                describe(*c)
                            ),
                        ))
                    }
                }
            }
            _ => {
                let values = list(self, "values")?;
                let wavelengths = if kind == "regular" {
                    let lo = required(self, "wavelength_min", number(self, "wavelength_min")?)?;
                    let hi = required(self, "wavelength_max", number(self, "wavelength_max")?)?;
                    if !(lo < hi) || values.len() < 2 {
                        return Err(self.err(
                            node,
                            format!(
                                "spectrum type 'regular' needs wavelength_min < wavelength_max and at least 2 values, got {lo}, {hi} and {} values",
                                values.len()
                            ),
                        ));
                    }
                    let n = values.len() - 1;
                    (0..=n)
                        .map(|i| lo + (hi - lo) * i as f64 / n as f64)
                        .collect()
                } else {
                    list(self, "wavelengths")?
                };
                if wavelengths.len() != values.len() {
                    return Err(self.err(
                        node,
                        format!(
                            "spectrum type '{kind}': {} wavelengths but {} values",
                            wavelengths.len(),
                            values.len()
                        ),
                    ));
                }
                let pairs: Vec<(f64, f64)> = wavelengths.into_iter().zip(values).collect();
                self.check_pairs(node, &pairs)?;
                PValue::Spectrum(pairs)
            }
        };
        Ok((name, value))
    }

    /// `<blackbody name="..." temperature="5000K"/>` (the Mitsuba 0.6 form;
    /// an optional `scale` multiplies it).
    pub(super) fn blackbody_tag(
        &mut self,
        node: Node<'a, 'i>,
    ) -> Result<(String, PValue), SceneError> {
        let a = self.attrs(
            node,
            &["name", "temperature", "scale"],
            &["name", "temperature"],
        )?;
        let name = a.get("name").unwrap_or_default().to_string();
        let t = a.get("temperature").unwrap_or_default();
        let t = t.trim().strip_suffix(['K', 'k']).unwrap_or(t.trim());
        let t = self.float(node, t)?;
        let scale = match a.get("scale") {
            Some(s) => self.float(node, s)?,
            None => 1.0,
        };
        crate::scene::spectrum::blackbody_to_srgb(t)
            .map_err(|e| self.err(node, format!("<blackbody>: {e}")))?;
        if !(scale >= 0.0 && scale.is_finite()) {
            return Err(self.err(
                node,
                format!("<blackbody>: scale must be finite and >= 0, got {scale}"),
            ));
        }
        Ok((name, PValue::ScaledBlackbody(t, scale)))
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
                        format!("<transform> can only contain translate, rotate, scale, matrix and lookat, found <{}>", quote(other)),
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
