//! BSDFs: one match arm per type in [`Builder::make_bsdf`] (see
//! `src/scene/bsdf/` for each plugin's parameters).

use glam::Vec3;

use super::super::super::bsdf::microfacet::AlphaTexture;
use super::super::super::bsdf::{self as bsdfs, fresnel, Microfacet, MicrofacetType};
use super::super::super::texture::Texture;
use super::super::super::{Bsdf, SceneError, Spectrum};
use super::super::params::Params;
use super::super::parse::{PValue, Tag};
use super::Builder;

/// The most BSDFs one material may hold, itself and its nested ones, each
/// use of a referenced id counted (a `blendbsdf` of the same id twice, 24
/// deep, was a 16-million-node tree: the build cloned it until the memory
/// ran out, from a 2 KB file).
const MAX_BSDF_NODES: u32 = 1024;

/// The number of BSDFs in `b`'s tree (itself and every nested one) and its
/// depth (1 for a BSDF without nested ones).
fn bsdf_tree(b: &Bsdf) -> (u32, u32) {
    let kids: [Option<&Bsdf>; 2] = match b {
        Bsdf::TwoSided(t) => [Some(&t.front), t.back.as_deref()],
        Bsdf::Blend(x) => [Some(&x.a), Some(&x.b)],
        Bsdf::Mask(m) => [Some(&m.nested), None],
        Bsdf::NormalMap(n) => [Some(&n.nested), None],
        Bsdf::BumpMap(n) => [Some(&n.nested), None],
        _ => [None, None],
    };
    let (mut nodes, mut depth) = (1u32, 0u32);
    for k in kids.into_iter().flatten() {
        let (n, d) = bsdf_tree(k);
        nodes = nodes.saturating_add(n);
        depth = depth.max(d);
    }
    (nodes, depth + 1)
}

impl<'p, 'a, 'i> Builder<'p, 'a, 'i> {
    pub(super) fn bsdf_index(&mut self, o: usize) -> Result<usize, SceneError> {
        if let Some(&i) = self.bsdf_cache.get(&o) {
            self.attrs.replay(o);
            return Ok(i);
        }
        let start = self.attrs.log.len();
        let b = self.make_bsdf(o)?;
        self.attrs.record(o, start);
        let i = self.bsdfs.len();
        self.bsdfs.push(b);
        self.bsdf_cache.insert(o, i);
        self.attrs.bsdf_object.insert(i, o);
        Ok(i)
    }

    /// The BSDF value of object `o` (nested in a `twosided`): a copy of the
    /// one already built for a referenced id, else built now.
    fn bsdf_value(&mut self, o: usize) -> Result<Bsdf, SceneError> {
        if let Some(&i) = self.bsdf_cache.get(&o) {
            self.attrs.replay(o);
            return Ok(self.bsdfs[i].clone());
        }
        let start = self.attrs.log.len();
        let b = self.make_bsdf(o)?;
        self.attrs.record(o, start);
        Ok(b)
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
                let (distribution, alpha_texture) =
                    self.microfacet_textured(&mut pr, o, &mut used)?;
                Bsdf::RoughConductor(bsdfs::RoughConductor {
                    distribution,
                    alpha_texture,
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
            "roughdielectric" | "thindielectric" => {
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
                let eta = int_ior / ext_ior;
                if obj.kind == "thindielectric" {
                    Bsdf::ThinDielectric(bsdfs::ThinDielectric {
                        eta,
                        specular_reflectance,
                        specular_transmittance,
                    })
                } else {
                    let (distribution, alpha_texture) =
                        self.microfacet_textured(&mut pr, o, &mut used)?;
                    Bsdf::RoughDielectric(bsdfs::RoughDielectric {
                        distribution,
                        alpha_texture,
                        eta,
                        specular_reflectance,
                        specular_transmittance,
                    })
                }
            }
            "roughplastic" => {
                let int_ior = self.ior(&mut pr, o, "int_ior", "polypropylene")?;
                let ext_ior = self.ior(&mut pr, o, "ext_ior", "air")?;
                if int_ior == ext_ior {
                    return Err(self.err(
                        obj.node,
                        "bsdf type 'roughplastic': the interior and exterior indices of refraction must differ",
                    ));
                }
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
                let md = self.microfacet(&mut pr)?;
                if md.alpha_u != md.alpha_v {
                    return Err(self.err(
                        pr.node("alpha_u"),
                        "bsdf type 'roughplastic' does not support anisotropic roughness (alpha_u != alpha_v), as in Mitsuba 3; use 'alpha'",
                    ));
                }
                Bsdf::RoughPlastic(bsdfs::RoughPlastic::new(
                    md.kind,
                    md.alpha_u,
                    md.sample_visible,
                    diffuse,
                    specular,
                    int_ior / ext_ior,
                    nonlinear,
                ))
            }
            "pplastic" => {
                let eta = if pr.has("eta") {
                    for n in ["int_ior", "ext_ior"] {
                        if pr.has(n) {
                            return Err(self.err(
                                pr.node(n),
                                format!("bsdf type 'pplastic': specify either 'eta' or 'int_ior'/'ext_ior', not both (found 'eta' and '{n}')"),
                            ));
                        }
                    }
                    let e = pr.float("eta")?.unwrap_or(0.0) as f32;
                    if !(e > 0.0 && e.is_finite()) {
                        return Err(self.err(
                            pr.node("eta"),
                            format!("parameter 'eta' of bsdf type 'pplastic' must be positive and finite, got {e}"),
                        ));
                    }
                    e
                } else {
                    let int_ior = self.ior(&mut pr, o, "int_ior", "polypropylene")?;
                    let ext_ior = self.ior(&mut pr, o, "ext_ior", "air")?;
                    if int_ior == ext_ior {
                        return Err(self.err(
                            obj.node,
                            "bsdf type 'pplastic': the interior and exterior indices of refraction must differ",
                        ));
                    }
                    int_ior / ext_ior
                };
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
                let (distribution, alpha_texture) =
                    self.microfacet_textured(&mut pr, o, &mut used)?;
                Bsdf::PPlastic(bsdfs::PPlastic::new(
                    distribution,
                    alpha_texture,
                    diffuse,
                    specular,
                    eta,
                ))
            }
            "null" => Bsdf::Null(bsdfs::Null),
            "mask" | "blendbsdf" => {
                let blend = obj.kind == "blendbsdf";
                let param = if blend { "weight" } else { "opacity" };
                let given = pr.has(param)
                    || obj.children.iter().any(|c| c.name.as_deref() == Some(param));
                if blend && !given {
                    return Err(self.err(
                        obj.node,
                        "bsdf type 'blendbsdf' needs a 'weight' (a float in [0, 1] or a texture)",
                    ));
                }
                let tex = self.color_texture(&mut pr, o, &mut used, param, 0.5, Some(1.0))?;
                let mut nested = Vec::new();
                for (i, child) in obj.children.iter().enumerate() {
                    let t = p.target(child)?;
                    if p.objects[t].tag != Tag::Bsdf {
                        continue;
                    }
                    used[i] = true;
                    let b = self.bsdf_value(t)?;
                    if blend && bsdfs::can_pass_through(&b) {
                        return Err(self.err(
                            child.node,
                            format!(
                                "bsdf type 'blendbsdf': a nested '{}' is not supported (its pass-through is decided at the intersection); put the 'mask' around the blend instead",
                                p.objects[t].kind
                            ),
                        ));
                    }
                    nested.push(b);
                }
                let want = if blend { 2 } else { 1 };
                if nested.len() != want {
                    return Err(self.err(
                        obj.node,
                        format!(
                            "bsdf type '{}' needs exactly {want} nested BSDF{}, found {}",
                            obj.kind,
                            if want == 1 { "" } else { "s" },
                            nested.len()
                        ),
                    ));
                }
                let mut it = nested.into_iter().map(Box::new);
                let first = it.next().expect("counted");
                if blend {
                    Bsdf::Blend(bsdfs::BlendBsdf {
                        weight: tex,
                        a: first,
                        b: it.next().expect("counted"),
                    })
                } else {
                    Bsdf::Mask(bsdfs::Mask {
                        opacity: tex,
                        nested: first,
                    })
                }
            }
            "principled" => self.principled(&mut pr, o, &mut used)?,
            "principledthin" => self.principled_thin(&mut pr, o, &mut used)?,
            "normalmap" | "bumpmap" => self.perturbing(&mut pr, o, &mut used)?,
            // Mitsuba 3 in an RGB (unpolarized) variant reduces `polarizer`
            // to a 50% neutral filter, which draws crossed polarizers as
            // passing a quarter of the light: not what these files show.
            "polarizer" => {
                return Err(self.err(
                    obj.node,
                    "unsupported bsdf type 'polarizer': it only changes polarization, which caustica does not track (Mitsuba 3 draws it in RGB variants as a 50% neutral filter, so crossed polarizers would still pass light); render this file with a polarized Mitsuba variant",
                ))
            }
            "measured_polarized" => {
                return Err(self.err(
                    obj.node,
                    "unsupported bsdf type 'measured_polarized': a measured polarized (pBRDF) table, which needs spectral, polarized transport (Mitsuba 3 refuses it too in RGB variants unless one 'wavelength' is chosen)",
                ))
            }
            other => {
                return Err(self.err(
                    obj.node,
                    format!("unsupported bsdf type '{other}'; supported: diffuse, conductor, roughconductor, dielectric, plastic, twosided, roughdielectric, thindielectric, roughplastic, pplastic, null, mask, blendbsdf, principled, principledthin, normalmap, bumpmap"),
                ))
            }
        };
        pr.finish()?;
        if let Some(i) = used.iter().position(|u| !u) {
            let c = &obj.children[i];
            let what = self.describe_child(c)?;
            let hint = match (obj.kind.as_str(), c.name.as_deref()) {
                ("roughplastic", Some("alpha" | "alpha_u" | "alpha_v")) => "; 'alpha' of bsdf type 'roughplastic' is a float in Mitsuba 3 (no texture): use <float name=\"alpha\" value=\"...\"/>, or a roughconductor/roughdielectric, whose roughness may be textured",
                _ => "",
            };
            return Err(self.err(
                c.node,
                format!(
                    "bsdf type '{}' does not take the nested {what}{hint}",
                    obj.kind
                ),
            ));
        }
        // Each nested BSDF was checked when it was made, so this walk visits
        // at most 2 * MAX_BSDF_NODES + 1 BSDFs.
        let (nodes, depth) = bsdf_tree(&bsdf);
        if nodes > MAX_BSDF_NODES || depth as usize > super::super::MAX_DEPTH {
            return Err(self.err(
                obj.node,
                format!(
                    "bsdf type '{}' holds {nodes} BSDFs {depth} deep (itself and its nested ones, each use of a referenced id counted); caustica takes at most {MAX_BSDF_NODES} BSDFs {} deep in one material",
                    obj.kind,
                    super::super::MAX_DEPTH
                ),
            ));
        }
        Ok(bsdf)
    }

    /// `normalmap` and `bumpmap` (see [`bsdfs::normalmap`],
    /// [`bsdfs::bumpmap`]): one nested BSDF and one bitmap.
    fn perturbing(
        &mut self,
        pr: &mut Params<'p, 'a, 'i>,
        o: usize,
        used: &mut [bool],
    ) -> Result<Bsdf, SceneError> {
        let p = self.p;
        let obj = &p.objects[o];
        let kind = obj.kind.as_str();
        let normal = kind == "normalmap";
        let mut nested = None;
        let mut texture = None;
        for (i, child) in obj.children.iter().enumerate() {
            let t = p.target(child)?;
            let tag = p.objects[t].tag;
            if tag != Tag::Bsdf && tag != Tag::Texture {
                continue;
            }
            if tag == Tag::Texture && normal && child.name.as_deref() != Some("normalmap") {
                continue;
            }
            used[i] = true;
            let what = if tag == Tag::Bsdf { "BSDF" } else { "texture" };
            let slot_full = if tag == Tag::Bsdf {
                nested.is_some()
            } else {
                texture.is_some()
            };
            if slot_full {
                return Err(self.err(
                    child.node,
                    format!(
                        "bsdf type '{kind}': only a single {what} child object can be specified"
                    ),
                ));
            }
            if tag == Tag::Bsdf {
                let b = self.bsdf_value(t)?;
                if bsdfs::can_pass_through(&b) {
                    return Err(self.err(
                        child.node,
                        format!(
                            "bsdf type '{kind}': a nested '{}' is not supported (its pass-through is decided at the intersection); put the 'mask' around the '{kind}' instead",
                            p.objects[t].kind
                        ),
                    ));
                }
                nested = Some(b);
            } else {
                match self.texture(t)? {
                    Texture::Bitmap(b) => texture = Some(Texture::Bitmap(b)),
                    // A constant normal (Mitsuba's `rawconstant`, as in
                    // mitsuba-data's identity normal-map test) is exact.
                    c @ Texture::Constant(_) if normal => texture = Some(c),
                    _ => {
                        return Err(self.err(
                            child.node,
                            format!("bsdf type '{kind}': the {} must be a {} texture (the only {}), found '{}'",
                                if normal { "normal map" } else { "height field" },
                                if normal { "'bitmap' or 'rawconstant'" } else { "'bitmap'" },
                                if normal { "ones with RGB directions" } else { "one with a gradient" },
                                p.objects[t].kind),
                        ))
                    }
                }
            }
        }
        let Some(nested) = nested else {
            return Err(self.err(
                obj.node,
                format!("bsdf type '{kind}': exactly one nested BSDF must be specified"),
            ));
        };
        let Some(texture) = texture else {
            return Err(self.err(
                obj.node,
                if normal {
                    "bsdf type 'normalmap' needs <texture type=\"bitmap\" name=\"normalmap\"> (with raw=\"true\")".to_string()
                } else {
                    "bsdf type 'bumpmap' needs one nested <texture type=\"bitmap\"> (the height field)".to_string()
                },
            ));
        };
        let flip_invalid_normals = pr.boolean("flip_invalid_normals", true)?;
        let use_shadowing_function = pr.boolean("use_shadowing_function", true)?;
        let nested = Box::new(nested);
        Ok(if normal {
            Bsdf::NormalMap(bsdfs::NormalMap {
                normalmap: texture,
                nested,
                flip_invalid_normals,
                use_shadowing_function,
            })
        } else {
            let scale = pr.float("scale")?.unwrap_or(1.0) as f32;
            if !scale.is_finite() {
                return Err(self.err(
                    pr.node("scale"),
                    format!("parameter 'scale' of bsdf type 'bumpmap' must be finite, got {scale}"),
                ));
            }
            let Texture::Bitmap(texture) = texture else {
                return Err(self.err(
                    obj.node,
                    "bsdf type 'bumpmap' needs a 'bitmap' height field",
                ));
            };
            Bsdf::BumpMap(bsdfs::BumpMap {
                height: texture,
                scale,
                nested,
                flip_invalid_normals,
                use_shadowing_function,
            })
        })
    }

    /// A float index of refraction, or one of Mitsuba's named ones
    /// (`default` when absent); must be positive and finite.
    pub(super) fn ior(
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
    pub(super) fn conductor_ior(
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
            if let Some((eta, k)) = super::conductor_ior::lookup(m) {
                return Ok((Vec3::from(eta), Vec3::from(k)));
            }
            return Err(self.err(
                material_node,
                format!(
                    "{}: unknown conductor material '{m}'; supported: 'none' (an ideal mirror, the default), one of Mitsuba 3's named materials ({}), or give the complex index as <rgb name=\"eta\"/> and <rgb name=\"k\"/>",
                    pr.what(),
                    super::conductor_ior::CONDUCTORS.iter().map(|c| c.0).collect::<Vec<_>>().join(", ")
                ),
            ));
        }
        let eta = pr.color("eta", 0.0, None)?;
        let k = pr.color("k", 1.0, None)?;
        Ok((eta, k))
    }

    /// `distribution`, `alpha` / `alpha_u` + `alpha_v`, `sample_visible`.
    pub(super) fn microfacet(&self, pr: &mut Params<'p, 'a, 'i>) -> Result<Microfacet, SceneError> {
        let kind = self.microfacet_kind(pr)?;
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

    /// `distribution` (Beckmann by default, as in Mitsuba 3).
    fn microfacet_kind(&self, pr: &mut Params<'p, 'a, 'i>) -> Result<MicrofacetType, SceneError> {
        Ok(match pr.string("distribution")? {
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
        })
    }

    /// [`Self::microfacet`], where `alpha` or `alpha_u`/`alpha_v` may also be
    /// nested or referenced `<texture>`s (Mitsuba 3's `roughconductor` and
    /// `roughdielectric` read them with `get_unbounded_texture`): the same
    /// rules (`alpha` or both of `alpha_u`/`alpha_v`), no range check on
    /// the texture values (they are clamped to `1e-4` per point, as
    /// Mitsuba's distribution does).
    pub(super) fn microfacet_textured(
        &mut self,
        pr: &mut Params<'p, 'a, 'i>,
        o: usize,
        used: &mut [bool],
    ) -> Result<(Microfacet, Option<AlphaTexture>), SceneError> {
        let nested = |b: &Self, n: &str| {
            b.p.objects[o]
                .children
                .iter()
                .any(|c| c.name.as_deref() == Some(n))
        };
        if !["alpha", "alpha_u", "alpha_v"]
            .iter()
            .any(|n| nested(self, n))
        {
            return Ok((self.microfacet(pr)?, None));
        }
        let kind = self.microfacet_kind(pr)?;
        let has = |b: &Self, pr: &Params<'p, 'a, 'i>, n: &str| nested(b, n) || pr.has(n);
        let (a, au, av) = (
            has(self, pr, "alpha"),
            has(self, pr, "alpha_u"),
            has(self, pr, "alpha_v"),
        );
        let node = |b: &Self, pr: &Params<'p, 'a, 'i>, n: &str| {
            b.p.objects[o]
                .children
                .iter()
                .find(|c| c.name.as_deref() == Some(n))
                .map_or_else(|| pr.node(n), |c| c.node)
        };
        if a && (au || av) {
            return Err(self.err(
                node(self, pr, "alpha"),
                format!(
                    "{}: specify either 'alpha' or 'alpha_u'/'alpha_v', not both",
                    pr.what()
                ),
            ));
        }
        let (u, v) = if a {
            let t = self.color_texture(pr, o, used, "alpha", 0.1, None)?;
            (t.clone(), t)
        } else {
            if au != av {
                let n = if au { "alpha_u" } else { "alpha_v" };
                return Err(self.err(
                    node(self, pr, n),
                    format!(
                        "{}: both 'alpha_u' and 'alpha_v' must be specified",
                        pr.what()
                    ),
                ));
            }
            (
                self.color_texture(pr, o, used, "alpha_u", 0.1, None)?,
                self.color_texture(pr, o, used, "alpha_v", 0.1, None)?,
            )
        };
        let sample_visible = pr.boolean("sample_visible", true)?;
        let base = Microfacet::new(kind, 0.1, 0.1, sample_visible);
        Ok((base, Some(AlphaTexture { u, v })))
    }

    /// The BSDF of a shape that names none. As Mitsuba 3 (`Shape::Shape` in
    /// `src/render/shape.cpp`): `diffuse` with reflectance 0.5, but reflectance 0
    /// (black) when the shape carries an area emitter, so a light without a BSDF
    /// does not reflect.
    pub(super) fn default_bsdf(&mut self, emitting: bool) -> usize {
        let slot = if emitting {
            &mut self.default_emitter_bsdf
        } else {
            &mut self.default_bsdf
        };
        if let Some(i) = *slot {
            return i;
        }
        let i = self.bsdfs.len();
        *slot = Some(i);
        let albedo = if emitting { 0.0 } else { 0.5 };
        self.bsdfs.push(Bsdf::diffuse(Vec3::splat(albedo)));
        i
    }
}
