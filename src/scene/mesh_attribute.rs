//! Mitsuba 3's `mesh_attribute` texture: a per-vertex or per-face attribute
//! of the mesh that was hit (vertex colours, face weights), as a texture.
//!
//! # `<texture type="mesh_attribute">`
//!
//! | Parameter | Type | Default | Meaning |
//! |---|---|---|---|
//! | `name` | string (required) | | the attribute, `vertex_...` or `face_...` (e.g. `vertex_color`) |
//! | `scale` | float | 1 | factor applied to the attribute's value |
//!
//! ```xml
//! <shape type="ply">
//!     <string name="filename" value="bunny_with_colors.ply"/>
//!     <bsdf type="diffuse">
//!         <texture type="mesh_attribute" name="reflectance">
//!             <string name="name" value="vertex_color"/>
//!         </texture>
//!     </bsdf>
//! </shape>
//! ```
//!
//! # Where the attributes come from
//!
//! PLY files (Mitsuba's `src/shapes/ply.h`, `find_other_fields`): vertex or
//! face properties `r g b` or `red green blue` (with an optional alpha) are
//! the attribute `vertex_color` / `face_color`; other properties named
//! `{prefix}_{x|y|z|w}`, `{prefix}_{r|g|b|a}`, `{prefix}_{0|1|2|3}` or
//! `{prefix}_{1|2|3|4}`, consecutive in the file, are one attribute
//! `vertex_{prefix}` / `face_{prefix}` of 1 or 3 channels (the `r g b`
//! scheme adds `_color`: `albedo_r albedo_g albedo_b` is
//! `vertex_albedo_color`). Groups of 2 or 4 channels, and properties
//! without such a suffix, are ignored as Mitsuba ignores them. Integer
//! properties are read as their values (not divided by 255), as Mitsuba reads
//! them (it warns that colours are expected in [0, 1]).
//!
//! # Evaluation (Mitsuba's `Mesh::interpolate_attribute`)
//!
//! - A vertex attribute is interpolated with the hit's barycentrics,
//!   `b0 a[i0] + b1 a[i1] + b2 a[i2]`; a face attribute is the value of the
//!   hit triangle's face (every triangle of a polygon's fan has its face's).
//! - `eval` (colours) of a 1-channel attribute is that value in all three
//!   channels, of a 3-channel one the colour, of any other size 0;
//!   `eval_1` (scalar parameters such as `blendbsdf`'s `weight`) is the
//!   value of a 1-channel attribute and 0 for other sizes; both times
//!   `scale`.
//! - Mitsuba throws at render time when a shape without the attribute is
//!   hit; caustica refuses the scene at load time, naming the shape and the
//!   attributes its mesh has.
//! - The texture mean (what `plastic` weighs its lobes with) is the mean
//!   over the attribute's rows of their luminance (of the value itself for
//!   one channel), over all the shapes that use it.

use std::sync::{Arc, OnceLock};

use glam::{Vec2, Vec3};

use super::texture::luminance;
use super::Spectrum;

/// A point at which a texture is looked up: the surface's uv, and, on a
/// mesh, which shape and triangle was hit and where on it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TexPoint {
    /// The surface's texture coordinates.
    pub uv: Vec2,
    /// Index of the shape in the scene ([`TexPoint::NO_SHAPE`] where the
    /// point is on no shape: an environment lookup, a test).
    pub shape: u32,
    /// Triangle index within the mesh.
    pub prim: u32,
    /// Barycentrics `(b1, b2)` of the hit: `p = (1-b1-b2) p0 + b1 p1 + b2 p2`.
    pub bary: Vec2,
    /// The world-space position of the point (what Mitsuba's `volume`
    /// texture looks its grid up at; the origin where the point is on no
    /// shape).
    pub p: Vec3,
}

impl TexPoint {
    /// The [`TexPoint::shape`] of a point on no shape.
    pub const NO_SHAPE: u32 = u32::MAX;

    /// A lookup at `uv` on no shape (mesh attributes are 0 there).
    #[inline]
    pub fn at_uv(uv: Vec2) -> TexPoint {
        TexPoint {
            uv,
            shape: Self::NO_SHAPE,
            prim: 0,
            bary: Vec2::ZERO,
            p: Vec3::ZERO,
        }
    }
}

/// One attribute of one mesh, in the mesh's final triangle order.
#[derive(Clone, Debug, PartialEq)]
pub struct AttrData {
    /// Channels per row (1 to 4).
    pub dim: usize,
    /// `dim` values per vertex (vertex attribute) or per triangle (face
    /// attribute, already repeated over a polygon's fan).
    pub values: Arc<Vec<f32>>,
    /// The mesh's triangles (vertex attributes), `None` for a face attribute.
    pub indices: Option<Arc<Vec<[u32; 3]>>>,
}

impl AttrData {
    /// The attribute at triangle `prim`, barycentrics `bary`, as
    /// `(value of a 1-channel, colour of a 3-channel)` interpolation:
    /// returns the first `min(dim, 3)` channels.
    #[inline]
    fn interpolate(&self, prim: u32, bary: Vec2) -> Vec3 {
        let d = self.dim;
        let row = |i: usize| -> Vec3 {
            let r = &self.values[i * d..i * d + d];
            match d {
                1 => Vec3::new(r[0], 0.0, 0.0),
                _ => Vec3::new(r[0], r[1], *r.get(2).unwrap_or(&0.0)),
            }
        };
        match &self.indices {
            None => row(prim as usize),
            Some(ix) => {
                let [a, b, c] = ix[prim as usize];
                let b0 = 1.0 - bary.x - bary.y;
                row(a as usize) * b0 + row(b as usize) * bary.x + row(c as usize) * bary.y
            }
        }
    }

    /// Mean luminance of the rows (of the value for one channel).
    pub fn mean(&self) -> f64 {
        let rows = self.values.len() / self.dim.max(1);
        if rows == 0 {
            return 0.0;
        }
        let mut s = 0.0f64;
        for i in 0..rows {
            let r = &self.values[i * self.dim..(i + 1) * self.dim];
            s += match self.dim {
                1 => r[0] as f64,
                3 => luminance(Vec3::new(r[0], r[1], r[2])) as f64,
                _ => 0.0,
            };
        }
        s / rows as f64
    }
}

/// The named attributes a mesh file brought, in the final triangle order.
pub type MeshAttributes = Vec<(String, AttrData)>;

/// Mitsuba's `mesh_attribute` texture. The per-shape data is bound when the
/// scene is built (`table`, indexed by shape, set once every shape is known).
#[derive(Debug)]
pub struct MeshAttribute {
    /// The attribute's name (`vertex_*` or `face_*`, Mitsuba's `name`).
    pub name: String,
    /// Factor on every value (Mitsuba's `scale`).
    pub scale: f32,
    /// Per shape index, that shape's data for `name` (`None` where it has none).
    pub table: OnceLock<Vec<Option<AttrData>>>,
    /// Set with the table: the mean over the bound shapes' rows.
    pub mean: OnceLock<f32>,
}

impl PartialEq for MeshAttribute {
    fn eq(&self, other: &Self) -> bool {
        std::ptr::eq(self, other)
    }
}

impl MeshAttribute {
    /// The texture for attribute `name` times `scale`, not yet bound to shapes.
    pub fn new(name: String, scale: f32) -> MeshAttribute {
        MeshAttribute {
            name,
            scale,
            table: OnceLock::new(),
            mean: OnceLock::new(),
        }
    }

    /// Whether this is a face attribute (else a vertex one).
    pub fn is_face(&self) -> bool {
        self.name.starts_with("face_")
    }

    #[inline]
    fn data(&self, p: &TexPoint) -> Option<&AttrData> {
        self.table.get()?.get(p.shape as usize)?.as_ref()
    }

    /// Mitsuba's `eval`: a colour (see the module documentation).
    #[inline]
    pub fn eval(&self, p: &TexPoint) -> Spectrum {
        let Some(a) = self.data(p) else {
            return Vec3::ZERO;
        };
        let v = a.interpolate(p.prim, p.bary);
        match a.dim {
            1 => Vec3::splat(v.x * self.scale),
            3 => v * self.scale,
            _ => Vec3::ZERO,
        }
    }

    /// Mitsuba's `eval_1`: the value of a 1-channel attribute, else 0.
    #[inline]
    pub fn eval_1(&self, p: &TexPoint) -> f32 {
        match self.data(p) {
            Some(a) if a.dim == 1 => a.interpolate(p.prim, p.bary).x * self.scale,
            _ => 0.0,
        }
    }

    /// The texture's mean (0 before the scene is bound).
    pub fn mean(&self) -> f32 {
        self.mean.get().copied().unwrap_or(0.0) * self.scale
    }
}

/// Group PLY property names into Mitsuba's attributes (`find_other_fields`):
/// returns `(attribute name, property positions)` for `kind` = `"vertex_"`
/// or `"face_"`. `props` are the element's scalar property names in file
/// order with their position; reserved names are left out by the caller.
pub fn group_ply_attributes(kind: &str, props: &[(usize, &str)]) -> Vec<(String, Vec<usize>)> {
    let mut out: Vec<(String, Vec<usize>)> = Vec::new();
    let find = |n: &str| props.iter().find(|(_, p)| *p == n).map(|(i, _)| *i);
    // Un-prefixed colours.
    let rgb = match (find("r"), find("g"), find("b")) {
        (Some(r), Some(g), Some(b)) => Some(([r, g, b], find("a"))),
        _ => match (find("red"), find("green"), find("blue")) {
            (Some(r), Some(g), Some(b)) => Some(([r, g, b], find("alpha"))),
            _ => None,
        },
    };
    let mut reserved: Vec<&str> = vec!["r", "g", "b", "a"];
    if let Some((c, a)) = rgb {
        let mut v = c.to_vec();
        v.extend(a);
        if find("red").is_some() && find("r").is_none() {
            reserved.extend(["red", "green", "blue", "alpha"]);
        }
        out.push((format!("{kind}color"), v));
    }
    const POSTFIXES: [&[u8; 4]; 4] = [b"xr01", b"yg12", b"zb23", b"wa34"];
    let mut seen: Vec<String> = Vec::new();
    // (prefix, category, positions)
    let mut cur: Option<(String, usize, Vec<usize>)> = None;
    let flush = |cur: &mut Option<(String, usize, Vec<usize>)>,
                 out: &mut Vec<(String, Vec<usize>)>,
                 seen: &mut Vec<String>| {
        if let Some((prefix, cat, pos)) = cur.take() {
            if pos.len() == 1 || pos.len() == 3 {
                let colour = if cat == 1 { "_color" } else { "" };
                out.push((format!("{kind}{prefix}{colour}"), pos));
                seen.push(prefix);
            }
        }
    };
    for &(i, name) in props {
        if reserved.contains(&name) {
            continue;
        }
        let Some(us) = name.rfind('_') else {
            flush(&mut cur, &mut out, &mut seen);
            continue;
        };
        let (prefix, post) = (&name[..us], &name[us + 1..]);
        if post.len() != 1 {
            flush(&mut cur, &mut out, &mut seen);
            continue;
        }
        let ch = post.as_bytes()[0];
        if cur.as_ref().is_some_and(|c| c.0 != prefix) {
            flush(&mut cur, &mut out, &mut seen);
        }
        match &mut cur {
            None => {
                if seen.iter().any(|s| s == prefix) {
                    continue;
                }
                if let Some(cat) = POSTFIXES[0].iter().position(|&c| c == ch) {
                    cur = Some((prefix.to_string(), cat, vec![i]));
                }
            }
            Some((_, cat, pos)) => {
                if pos.len() < 4 && POSTFIXES[pos.len()][*cat] == ch {
                    pos.push(i);
                } else {
                    // An invalid sequence: Mitsuba drops the attribute.
                    let p = cur.take().unwrap().0;
                    seen.push(p);
                }
            }
        }
    }
    flush(&mut cur, &mut out, &mut seen);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ply_names_group_as_mitsuba_groups_them() {
        let names = [
            "color_0", "color_1", "color_2", "weight_0", "n_x", "n_y", "uv_u", "albedo_r",
            "albedo_g", "albedo_b", "plain",
        ];
        let props: Vec<(usize, &str)> = names.iter().copied().enumerate().collect();
        let g = group_ply_attributes("face_", &props);
        assert_eq!(
            g,
            vec![
                ("face_color".to_string(), vec![0, 1, 2]),
                ("face_weight".to_string(), vec![3]),
                ("face_albedo_color".to_string(), vec![7, 8, 9]),
            ]
        );
        let props = [(3, "red"), (4, "green"), (5, "blue"), (6, "alpha")];
        assert_eq!(
            group_ply_attributes("vertex_", &props),
            vec![("vertex_color".to_string(), vec![3, 4, 5, 6])]
        );
    }

    fn bound(name: &str, a: AttrData) -> MeshAttribute {
        let t = MeshAttribute::new(name.into(), 2.0);
        t.table.set(vec![None, Some(a)]).unwrap();
        t
    }

    #[test]
    fn vertex_attributes_interpolate_and_face_attributes_do_not() {
        // Two triangles sharing an edge; vertex colours are the identity
        // rows plus one more vertex.
        let ix = Arc::new(vec![[0, 1, 2], [2, 1, 3]]);
        let v = bound(
            "vertex_color",
            AttrData {
                dim: 3,
                values: Arc::new(vec![1., 0., 0., 0., 1., 0., 0., 0., 1., 0.5, 0.5, 0.5]),
                indices: Some(ix),
            },
        );
        let p = |prim, b1, b2| TexPoint {
            uv: Vec2::ZERO,
            shape: 1,
            prim,
            bary: Vec2::new(b1, b2),
            p: Vec3::ZERO,
        };
        // Exact: products of binary fractions.
        assert_eq!(v.eval(&p(0, 0.25, 0.5)), Vec3::new(0.5, 0.5, 1.0));
        assert_eq!(v.eval(&p(1, 0.0, 1.0)), Vec3::splat(1.0));
        assert_eq!(v.eval_1(&p(0, 0.25, 0.5)), 0.0, "3 channels: eval_1 is 0");
        // On another shape, or on none: 0.
        assert_eq!(
            v.eval(&TexPoint {
                shape: 0,
                ..p(0, 0.2, 0.2)
            }),
            Vec3::ZERO
        );
        assert_eq!(v.eval(&TexPoint::at_uv(Vec2::ONE)), Vec3::ZERO);
        let f = bound(
            "face_weight",
            AttrData {
                dim: 1,
                values: Arc::new(vec![0.25, 0.125]),
                indices: None,
            },
        );
        assert_eq!(f.eval_1(&p(1, 0.3, 0.3)), 0.25);
        assert_eq!(f.eval(&p(0, 0.9, 0.05)), Vec3::splat(0.5));
    }
}
