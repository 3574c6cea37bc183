//! Stanford PLY reader (ascii, binary_little_endian, binary_big_endian) and
//! writer. See the parent module for the rules both readers follow.

use std::fmt::Write as _;
use std::path::Path;

use glam::{Vec2, Vec3};

use super::mesh_err;
use crate::scene::{SceneError, TriangleMesh};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Ty {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Ty {
    fn parse(s: &str) -> Option<Ty> {
        Some(match s {
            "char" | "int8" => Ty::I8,
            "uchar" | "uint8" => Ty::U8,
            "short" | "int16" => Ty::I16,
            "ushort" | "uint16" => Ty::U16,
            "int" | "int32" => Ty::I32,
            "uint" | "uint32" => Ty::U32,
            "float" | "float32" => Ty::F32,
            "double" | "float64" => Ty::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Ty::I8 | Ty::U8 => 1,
            Ty::I16 | Ty::U16 => 2,
            Ty::I32 | Ty::U32 | Ty::F32 => 4,
            Ty::F64 => 8,
        }
    }

    fn is_int(self) -> bool {
        !matches!(self, Ty::F32 | Ty::F64)
    }
}

#[derive(Clone, Debug)]
enum PlyProp {
    Scalar { name: String, ty: Ty },
    List { name: String, count: Ty, item: Ty },
}

impl PlyProp {
    fn name(&self) -> &str {
        match self {
            PlyProp::Scalar { name, .. } | PlyProp::List { name, .. } => name,
        }
    }
}

#[derive(Clone, Debug)]
struct PlyElement {
    name: String,
    count: u64,
    props: Vec<PlyProp>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Ascii,
    Le,
    Be,
}

/// Which PLY body encoding [`write_ply`] produces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlyFormat {
    /// `format ascii 1.0`.
    Ascii,
    /// `format binary_little_endian 1.0`.
    BinaryLittleEndian,
    /// `format binary_big_endian 1.0`.
    BinaryBigEndian,
}

fn parse_header(bytes: &[u8]) -> Result<(Format, Vec<PlyElement>, usize), String> {
    let mut pos = 0usize;
    let next_line = |pos: &mut usize| -> Option<&[u8]> {
        if *pos >= bytes.len() {
            return None;
        }
        let rest = &bytes[*pos..];
        let end = rest.iter().position(|&b| b == b'\n')?;
        *pos += end + 1;
        let line = &rest[..end];
        Some(line.strip_suffix(b"\r").unwrap_or(line))
    };
    match next_line(&mut pos) {
        Some(b"ply") => {}
        _ => return Err("not a PLY file (it does not start with the line \"ply\")".into()),
    }
    let mut format = None;
    let mut elements: Vec<PlyElement> = Vec::new();
    let mut lineno = 1;
    loop {
        lineno += 1;
        let Some(raw) = next_line(&mut pos) else {
            return Err("PLY header is not terminated by \"end_header\"".into());
        };
        let line = std::str::from_utf8(raw)
            .map_err(|_| format!("PLY header line {lineno} is not text"))?;
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            [] => {}
            ["comment", ..] | ["obj_info", ..] => {}
            ["format", f, version] => {
                if format.is_some() {
                    return Err(format!("PLY header line {lineno}: second \"format\" line"));
                }
                if *version != "1.0" {
                    return Err(format!(
                        "PLY header line {lineno}: unsupported version {version}"
                    ));
                }
                format = Some(match *f {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::Le,
                    "binary_big_endian" => Format::Be,
                    _ => return Err(format!("PLY header line {lineno}: unknown format \"{f}\"")),
                });
            }
            ["element", name, count] => {
                let count: u64 = count.parse().map_err(|_| {
                    format!("PLY header line {lineno}: bad element count \"{count}\"")
                })?;
                elements.push(PlyElement {
                    name: (*name).to_string(),
                    count,
                    props: Vec::new(),
                });
            }
            ["property", "list", ct, it, name] => {
                let el = elements.last_mut().ok_or_else(|| {
                    format!("PLY header line {lineno}: property before any element")
                })?;
                let count = Ty::parse(ct)
                    .ok_or_else(|| format!("PLY header line {lineno}: unknown type \"{ct}\""))?;
                let item = Ty::parse(it)
                    .ok_or_else(|| format!("PLY header line {lineno}: unknown type \"{it}\""))?;
                if !count.is_int() {
                    return Err(format!(
                        "PLY header line {lineno}: list count type must be an integer type"
                    ));
                }
                el.props.push(PlyProp::List {
                    name: (*name).to_string(),
                    count,
                    item,
                });
            }
            ["property", ty, name] => {
                let el = elements.last_mut().ok_or_else(|| {
                    format!("PLY header line {lineno}: property before any element")
                })?;
                let ty = Ty::parse(ty)
                    .ok_or_else(|| format!("PLY header line {lineno}: unknown type \"{ty}\""))?;
                el.props.push(PlyProp::Scalar {
                    name: (*name).to_string(),
                    ty,
                });
            }
            ["end_header"] => break,
            _ => return Err(format!("PLY header line {lineno}: cannot parse \"{line}\"")),
        }
    }
    let format = format.ok_or("PLY header has no \"format\" line")?;
    Ok((format, elements, pos))
}

/// Sequential reader over a PLY body.
struct Body<'a> {
    data: &'a [u8],
    pos: usize,
    format: Format,
}

impl<'a> Body<'a> {
    fn remaining(&self) -> usize {
        self.data.len() - self.pos
    }

    fn token(&mut self) -> Option<&'a str> {
        let d = self.data;
        while self.pos < d.len() && d[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        let start = self.pos;
        while self.pos < d.len() && !d[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        if start == self.pos {
            return None;
        }
        std::str::from_utf8(&d[start..self.pos]).ok()
    }

    fn bytes<const N: usize>(&mut self) -> Option<[u8; N]> {
        let s = self.data.get(self.pos..self.pos.checked_add(N)?)?;
        self.pos += N;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        Some(a)
    }

    /// A value as f64; `Err(true)` when the data ends, `Err(false)` when a
    /// token does not parse.
    fn value(&mut self, ty: Ty) -> Result<f64, bool> {
        if self.format == Format::Ascii {
            let t = self.token().ok_or(true)?;
            return if ty.is_int() {
                t.parse::<i64>().map(|v| v as f64).map_err(|_| false)
            } else {
                t.parse::<f64>().map_err(|_| false)
            };
        }
        let be = self.format == Format::Be;
        macro_rules! rd {
            ($t:ty, $n:literal) => {{
                let b = self.bytes::<$n>().ok_or(true)?;
                (if be {
                    <$t>::from_be_bytes(b)
                } else {
                    <$t>::from_le_bytes(b)
                }) as f64
            }};
        }
        Ok(match ty {
            Ty::I8 => rd!(i8, 1),
            Ty::U8 => rd!(u8, 1),
            Ty::I16 => rd!(i16, 2),
            Ty::U16 => rd!(u16, 2),
            Ty::I32 => rd!(i32, 4),
            Ty::U32 => rd!(u32, 4),
            Ty::F32 => rd!(f32, 4),
            Ty::F64 => rd!(f64, 8),
        })
    }

    /// An integer value (list counts and indices), exact.
    fn int(&mut self, ty: Ty) -> Result<i64, bool> {
        if self.format == Format::Ascii {
            let t = self.token().ok_or(true)?;
            return t.parse::<i64>().map_err(|_| false);
        }
        // All integer PLY types are exact in f64.
        let v = self.value(ty)?;
        Ok(v as i64)
    }
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Role {
    X,
    Y,
    Z,
    Nx,
    Ny,
    Nz,
    U,
    V,
    Skip,
}

/// Read a PLY file.
pub fn load_ply(path: &Path) -> Result<TriangleMesh, SceneError> {
    let bytes = crate::memory::read_regular_file(path)
        .map_err(|e| mesh_err(path, None, format!("cannot read PLY file: {e}")))?;
    parse_ply(&bytes, path)
}

/// Parse PLY bytes. `path` is only used in messages.
///
/// Vertex properties `x y z` (required), `nx ny nz`, and `u v` (or
/// `texture_u texture_v`, or `s t`), as Mitsuba reads them; the face list
/// `vertex_indices` or `vertex_index`. Polygons become triangle fans; faces
/// with fewer than three corners are dropped. Other elements and properties
/// are skipped.
pub fn parse_ply(bytes: &[u8], path: &Path) -> Result<TriangleMesh, SceneError> {
    parse_ply_attributes(bytes, path).map(|(m, _)| m)
}

/// A PLY attribute as read: its name (`vertex_color`, `face_weight`, ...),
/// channels, and `dim` values per vertex or per triangle (a polygon's value
/// repeated over its fan), in the mesh's triangle order.
#[derive(Clone, Debug, PartialEq)]
pub struct PlyAttribute {
    /// The attribute's name with its `vertex_` or `face_` prefix.
    pub name: String,
    /// Channels per vertex or triangle.
    pub dim: usize,
    /// `dim` values per vertex or triangle, row after row.
    pub values: Vec<f32>,
}

/// [`parse_ply`], with the vertex and face attributes Mitsuba reads from the
/// other scalar properties (grouped by
/// [`crate::scene::mesh_attribute::group_ply_attributes`]).
pub fn parse_ply_attributes(
    bytes: &[u8],
    path: &Path,
) -> Result<(TriangleMesh, Vec<PlyAttribute>), SceneError> {
    let fail = |m: String| mesh_err(path, None, m);
    let (format, elements, body_start) = parse_header(bytes).map_err(&fail)?;

    // Refuse headers that claim more elements than the file can hold, before
    // anything is allocated: every element needs at least its fixed-size part
    // (binary) or two bytes per property (ascii: one character and one
    // separator).
    let remaining = (bytes.len() - body_start) as u128;
    let mut needed: u128 = 0;
    for el in &elements {
        if el.count > 0 && el.props.is_empty() {
            return Err(fail(format!(
                "PLY element \"{}\" has no properties",
                el.name
            )));
        }
        let per: u128 = match format {
            Format::Ascii => 2 * el.props.len() as u128,
            _ => el
                .props
                .iter()
                .map(|p| match p {
                    PlyProp::Scalar { ty, .. } => ty.size() as u128,
                    PlyProp::List { count, .. } => count.size() as u128,
                })
                .sum(),
        };
        let need = el.count as u128 * per;
        needed = needed.saturating_add(need);
        let slack = if format == Format::Ascii { 1 } else { 0 };
        if needed > remaining + slack {
            return Err(fail(format!(
                "PLY header claims {} \"{}\" elements, which need at least {} bytes, but the file has only {} bytes after the header (truncated or corrupt file)",
                el.count, el.name, need, remaining
            )));
        }
    }

    let vertex_els: Vec<&PlyElement> = elements.iter().filter(|e| e.name == "vertex").collect();
    let vertex_el = match vertex_els.as_slice() {
        [v] => *v,
        [] => return Err(fail("PLY file has no \"vertex\" element".into())),
        _ => return Err(fail("PLY file has more than one \"vertex\" element".into())),
    };
    if elements.iter().filter(|e| e.name == "face").count() > 1 {
        return Err(fail("PLY file has more than one \"face\" element".into()));
    }
    let nverts = vertex_el.count;
    if nverts > u32::MAX as u64 {
        return Err(fail(format!(
            "PLY file has {nverts} vertices; at most 2^32 - 1 are supported"
        )));
    }

    // Vertex property roles.
    let has = |n: &str| vertex_el.props.iter().any(|p| p.name() == n);
    let (uname, vname) = if has("u") && has("v") {
        ("u", "v")
    } else if has("texture_u") && has("texture_v") {
        ("texture_u", "texture_v")
    } else if has("s") && has("t") {
        ("s", "t")
    } else {
        ("", "")
    };
    let with_normals = has("nx") && has("ny") && has("nz");
    let with_uvs = !uname.is_empty();
    let mut roles = Vec::with_capacity(vertex_el.props.len());
    for p in &vertex_el.props {
        let n = p.name();
        let role = match n {
            "x" => Role::X,
            "y" => Role::Y,
            "z" => Role::Z,
            "nx" if with_normals => Role::Nx,
            "ny" if with_normals => Role::Ny,
            "nz" if with_normals => Role::Nz,
            _ if with_uvs && n == uname => Role::U,
            _ if with_uvs && n == vname => Role::V,
            _ => Role::Skip,
        };
        if role != Role::Skip && matches!(p, PlyProp::List { .. }) {
            return Err(fail(format!(
                "PLY vertex property \"{n}\" must be a scalar, not a list"
            )));
        }
        roles.push(role);
    }
    // Attribute channels: per element, property position -> (attribute,
    // channel); attributes of the vertex element first, then the face's.
    let mut attrs: Vec<PlyAttribute> = Vec::new();
    let mut attr_slots: Vec<Vec<Option<(usize, usize)>>> = Vec::with_capacity(elements.len());
    let mut attr_ranges: Vec<std::ops::Range<usize>> = Vec::with_capacity(elements.len());
    for el in &elements {
        let mut slots = vec![None; el.props.len()];
        let first = attrs.len();
        let kind = match el.name.as_str() {
            "vertex" => "vertex_",
            "face" => "face_",
            _ => {
                attr_slots.push(slots);
                attr_ranges.push(first..first);
                continue;
            }
        };
        let is_vertex = kind == "vertex_";
        let names: Vec<(usize, &str)> = el
            .props
            .iter()
            .enumerate()
            .filter(|(pi, p)| {
                matches!(p, PlyProp::Scalar { .. })
                    && !(is_vertex && roles[*pi] != Role::Skip)
                    && !(is_vertex
                        && ["x", "y", "z", "nx", "ny", "nz", "u", "v"].contains(&p.name()))
            })
            .map(|(i, p)| (i, p.name()))
            .collect();
        for (name, pos) in crate::scene::mesh_attribute::group_ply_attributes(kind, &names) {
            if attrs.iter().any(|a| a.name == name) {
                continue;
            }
            for (ch, &pi) in pos.iter().enumerate() {
                slots[pi] = Some((attrs.len(), ch));
            }
            attrs.push(PlyAttribute {
                name,
                dim: pos.len(),
                values: Vec::new(),
            });
        }
        attr_slots.push(slots);
        attr_ranges.push(first..attrs.len());
    }
    let mut row_vals = vec![[0.0f32; 4]; attrs.len()];
    for r in [Role::X, Role::Y, Role::Z] {
        if !roles.contains(&r) {
            return Err(fail(
                "PLY vertex element lacks one of the properties x, y, z".into(),
            ));
        }
    }

    let mut body = Body {
        data: bytes,
        pos: body_start,
        format,
    };
    // The size check above bounds these capacities by the file length.
    let mut positions = Vec::with_capacity(nverts as usize);
    let mut normals = if with_normals {
        Some(Vec::with_capacity(nverts as usize))
    } else {
        None
    };
    let mut uvs = if with_uvs {
        Some(Vec::with_capacity(nverts as usize))
    } else {
        None
    };
    let mut indices: Vec<[u32; 3]> = Vec::new();
    let mut poly: Vec<u32> = Vec::new();

    let ended = |el: &str, row: u64, count: u64| {
        fail(format!(
            "PLY file is truncated: it ends inside {el} {row} of {count}"
        ))
    };
    let bad = |el: &str, row: u64| fail(format!("PLY file: cannot parse a value of {el} {row}"));
    let err = |e: bool, el: &str, row: u64, count: u64| {
        if e {
            ended(el, row, count)
        } else {
            bad(el, row)
        }
    };

    for (ei, el) in elements.iter().enumerate() {
        let slots = &attr_slots[ei];
        let own = attr_ranges[ei].clone();
        let face_prop = if el.name == "face" {
            let i = el
                .props
                .iter()
                .position(|p| p.name() == "vertex_indices")
                .or_else(|| el.props.iter().position(|p| p.name() == "vertex_index"))
                .ok_or_else(|| {
                    fail("PLY face element has no vertex_indices/vertex_index list".into())
                })?;
            match &el.props[i] {
                PlyProp::List { item, .. } if item.is_int() => {}
                _ => {
                    return Err(fail(
                        "PLY face vertex_indices must be a list of an integer type".into(),
                    ))
                }
            }
            indices.reserve(el.count as usize);
            Some(i)
        } else {
            None
        };
        let is_vertex = el.name == "vertex";
        for row in 0..el.count {
            let mut v = [0.0f64; 8];
            let mut fan = 0usize;
            for (pi, p) in el.props.iter().enumerate() {
                match p {
                    PlyProp::Scalar { ty, .. } => {
                        let x = body
                            .value(*ty)
                            .map_err(|e| err(e, &el.name, row, el.count))?;
                        if let Some((a, ch)) = slots[pi] {
                            row_vals[a][ch] = x as f32;
                        }
                        if is_vertex {
                            let slot = match roles[pi] {
                                Role::X => 0,
                                Role::Y => 1,
                                Role::Z => 2,
                                Role::Nx => 3,
                                Role::Ny => 4,
                                Role::Nz => 5,
                                Role::U => 6,
                                Role::V => 7,
                                Role::Skip => continue,
                            };
                            v[slot] = x;
                        }
                    }
                    PlyProp::List { count, item, .. } => {
                        let n = body
                            .int(*count)
                            .map_err(|e| err(e, &el.name, row, el.count))?;
                        if n < 0 {
                            return Err(fail(format!(
                                "PLY {} {row}: negative list length {n}",
                                el.name
                            )));
                        }
                        let n = n as u64;
                        if format != Format::Ascii
                            && (n as u128) * (item.size() as u128) > body.remaining() as u128
                        {
                            return Err(ended(&el.name, row, el.count));
                        }
                        let is_face_list = face_prop == Some(pi);
                        poly.clear();
                        for _ in 0..n {
                            if is_face_list {
                                let idx = body
                                    .int(*item)
                                    .map_err(|e| err(e, &el.name, row, el.count))?;
                                if idx < 0 || idx as u64 >= nverts {
                                    return Err(fail(format!(
                                        "PLY face {row} refers to vertex {idx}, but the file has {nverts} vertices (valid indices are 0..{})",
                                        nverts.saturating_sub(1)
                                    )));
                                }
                                poly.push(idx as u32);
                            } else {
                                body.value(*item)
                                    .map_err(|e| err(e, &el.name, row, el.count))?;
                            }
                        }
                        if is_face_list && poly.len() >= 3 {
                            for k in 1..poly.len() - 1 {
                                indices.push([poly[0], poly[k], poly[k + 1]]);
                            }
                            fan += poly.len() - 2;
                        }
                    }
                }
            }
            // This row's attribute values: once per vertex, once per
            // triangle of a face's fan.
            let copies = if is_vertex { 1 } else { fan };
            for a in own.clone() {
                let dim = attrs[a].dim;
                for _ in 0..copies {
                    attrs[a].values.extend_from_slice(&row_vals[a][..dim]);
                }
            }
            if is_vertex {
                let p = Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32);
                if !p.is_finite() {
                    return Err(fail(format!(
                        "PLY vertex {row} has a non-finite position ({}, {}, {})",
                        v[0], v[1], v[2]
                    )));
                }
                positions.push(p);
                if let Some(ns) = &mut normals {
                    let n = Vec3::new(v[3] as f32, v[4] as f32, v[5] as f32);
                    if !n.is_finite() {
                        return Err(fail(format!("PLY vertex {row} has a non-finite normal")));
                    }
                    ns.push(n);
                }
                if let Some(uv) = &mut uvs {
                    let t = Vec2::new(v[6] as f32, v[7] as f32);
                    if !t.is_finite() {
                        return Err(fail(format!(
                            "PLY vertex {row} has a non-finite texture coordinate"
                        )));
                    }
                    uv.push(t);
                }
            }
        }
    }

    Ok((
        TriangleMesh {
            positions,
            normals,
            uvs,
            indices,
        },
        attrs,
    ))
}

/// Serialise a mesh as PLY (float positions, normals and uvs if present;
/// `uchar`/`int` face lists). Used by tests and the scene generators.
pub fn write_ply(mesh: &TriangleMesh, format: PlyFormat) -> Vec<u8> {
    let mut h = String::from("ply\n");
    h += match format {
        PlyFormat::Ascii => "format ascii 1.0\n",
        PlyFormat::BinaryLittleEndian => "format binary_little_endian 1.0\n",
        PlyFormat::BinaryBigEndian => "format binary_big_endian 1.0\n",
    };
    h += "comment written by caustica\n";
    let _ = writeln!(h, "element vertex {}", mesh.positions.len());
    h += "property float x\nproperty float y\nproperty float z\n";
    if mesh.normals.is_some() {
        h += "property float nx\nproperty float ny\nproperty float nz\n";
    }
    if mesh.uvs.is_some() {
        h += "property float u\nproperty float v\n";
    }
    let _ = writeln!(h, "element face {}", mesh.indices.len());
    h += "property list uchar int vertex_indices\nend_header\n";
    let mut out = h.into_bytes();
    let mut floats = Vec::with_capacity(8);
    for i in 0..mesh.positions.len() {
        floats.clear();
        floats.extend_from_slice(&mesh.positions[i].to_array());
        if let Some(n) = &mesh.normals {
            floats.extend_from_slice(&n.get(i).copied().unwrap_or(Vec3::Z).to_array());
        }
        if let Some(uv) = &mesh.uvs {
            floats.extend_from_slice(&uv.get(i).copied().unwrap_or(Vec2::ZERO).to_array());
        }
        match format {
            PlyFormat::Ascii => {
                let line: Vec<String> = floats.iter().map(|f| f.to_string()).collect();
                out.extend_from_slice(line.join(" ").as_bytes());
                out.push(b'\n');
            }
            PlyFormat::BinaryLittleEndian => {
                for f in &floats {
                    out.extend_from_slice(&f.to_le_bytes());
                }
            }
            PlyFormat::BinaryBigEndian => {
                for f in &floats {
                    out.extend_from_slice(&f.to_be_bytes());
                }
            }
        }
    }
    for t in &mesh.indices {
        match format {
            PlyFormat::Ascii => {
                out.extend_from_slice(format!("3 {} {} {}\n", t[0], t[1], t[2]).as_bytes());
            }
            PlyFormat::BinaryLittleEndian => {
                out.push(3);
                for i in t {
                    out.extend_from_slice(&(*i as i32).to_le_bytes());
                }
            }
            PlyFormat::BinaryBigEndian => {
                out.push(3);
                for i in t {
                    out.extend_from_slice(&(*i as i32).to_be_bytes());
                }
            }
        }
    }
    out
}
