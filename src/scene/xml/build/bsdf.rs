//! BSDFs: one match arm per type in [`Builder::make_bsdf`] (see
//! `src/scene/bsdf/` for each plugin's parameters).

use glam::Vec3;

use super::super::super::bsdf::{self as bsdfs, fresnel, Microfacet, MicrofacetType};
use super::super::super::{Bsdf, SceneError, Spectrum};
use super::super::params::Params;
use super::super::parse::{describe, PValue, Tag};
use super::Builder;

impl<'p, 'a, 'i> Builder<'p, 'a, 'i> {
    pub(super) fn bsdf_index(&mut self, o: usize) -> Result<usize, SceneError> {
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
                    let distribution = self.microfacet(&mut pr)?;
                    Bsdf::RoughDielectric(bsdfs::RoughDielectric {
                        distribution,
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
            other => {
                return Err(self.err(
                    obj.node,
                    format!("unsupported bsdf type '{other}'; supported: diffuse, conductor, roughconductor, dielectric, plastic, twosided, roughdielectric, thindielectric, roughplastic, null, mask, blendbsdf"),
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

    pub(super) fn default_bsdf(&mut self) -> usize {
        if let Some(i) = self.default_bsdf {
            return i;
        }
        let i = self.bsdfs.len();
        self.bsdfs.push(Bsdf::diffuse(Vec3::splat(0.5)));
        self.default_bsdf = Some(i);
        i
    }
}
