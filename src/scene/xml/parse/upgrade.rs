//! Reading files older than Mitsuba 2.0 (`<scene version="0.5.0">`,
//! `"0.6.0"`: Mitsuba 0.x, Bitterli's `scene.xml` downloads) the way
//! Mitsuba 3.9.1 reads them, and no further.
//!
//! Mitsuba 3's loader (`src/core/parser.cpp`, `transform_upgrade` and
//! `upgrade_from_v1`) applies three rules to every object of a file whose
//! version is below 2.0.0, and nothing else:
//!
//! 1. every parameter name, nested object's and `<ref>`'s `name` is turned
//!    from camelCase to snake_case ([`camel_to_underscore`]: `toWorld` ->
//!    `to_world`, `intIOR` -> `int_ior`, `kNN` -> `k_nn`);
//! 2. a `diffuse` BSDF's `diffuse_reflectance` becomes `reflectance`;
//! 3. `uoffset`, `voffset`, `uscale`, `vscale` (any plugin) become one
//!    `to_uv` transform, scale(uscale, vscale) * translate(uoffset, voffset):
//!    uv' = S (uv + o), Mitsuba 3's order (Mitsuba 0.6 itself computed
//!    uv S + o; Mitsuba 3 decides here).
//!
//! Everything else written for 0.6 stays as written and is refused where
//! Mitsuba 3 refuses it: parameters its plugins do not take
//! (`strictNormals`, `extEta`, `sunRadiusScale`, a conductor's `alpha`),
//! plugins it lacks (`phong`, `ward`, `sppm`), `<srgb>`, `#rrggbb` colours,
//! three-number `<spectrum>` values, `<lookAt>`. Messages name the
//! parameter as written when the upgrade renamed it.

use glam::{Mat4, Vec3};
use roxmltree::Node;

use super::{PValue, Parser, Prop};
use crate::scene::SceneError;

/// Mitsuba 3's `camel_to_underscore_case`: an upper-case ASCII letter that
/// follows a lower-case one starts a new word (`_` and the letter in lower
/// case); the upper-case letters right after it are lowered too. Any other
/// character is kept, so names already in snake_case do not change.
pub(super) fn camel_to_underscore(input: &str) -> String {
    let b = input.as_bytes();
    let mut out = String::with_capacity(input.len() + 4);
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if i > 0 && b[i - 1].is_ascii_lowercase() && c.is_ascii_uppercase() {
            out.push('_');
            out.push(c.to_ascii_lowercase() as char);
            while i + 1 < b.len() && b[i + 1].is_ascii_uppercase() {
                i += 1;
                out.push(b[i].to_ascii_lowercase() as char);
            }
            i += 1;
        } else {
            // Copy the whole (possibly multi-byte) character.
            let ch = input[i..].chars().next().unwrap_or_default();
            out.push(ch);
            i += ch.len_utf8().max(1);
        }
    }
    out
}

/// A scene version below 2.0.0: the file is read with the upgrade rules.
pub(super) fn needs_upgrade(major: u32) -> bool {
    major < 2
}

impl<'a, 'i> Parser<'a, 'i> {
    /// Rule 1 for one name, when the current file is older than 2.0:
    /// (name to use, name as written if it changed).
    pub(super) fn upgraded_name(&self, name: String) -> (String, Option<String>) {
        if !self.upgrade {
            return (name, None);
        }
        let new = camel_to_underscore(&name);
        if new == name {
            (name, None)
        } else {
            (new, Some(name))
        }
    }

    /// `e` with a note of the Mitsuba 0.6 form that Mitsuba 3 no longer
    /// reads, when the current file is older than 2.0 and `node` is one.
    pub(super) fn v1_hint(&self, mut e: SceneError, node: Node) -> SceneError {
        if !self.upgrade {
            return e;
        }
        let value = node.attribute("value").unwrap_or_default().trim();
        let plain_list = {
            let t = super::tokenize(value);
            t.len() > 1 && t.iter().all(|x| x.parse::<f64>().is_ok())
        };
        let hint = match node.tag_name().name() {
            "srgb" => "<srgb> is Mitsuba 0.6's; Mitsuba 3 does not read it (give linear values in <rgb>)",
            "rgb" if value.starts_with('#') => "#rrggbb colours are Mitsuba 0.6's; Mitsuba 3 does not read them (give three linear numbers)",
            "spectrum" if plain_list => "Mitsuba 0.6 read a list of plain numbers as a colour; Mitsuba 3 reads one number or wavelength:value pairs (use <rgb>)",
            "transform" if node.children().any(|c| c.tag_name().name() == "lookAt") => "<lookAt> is Mitsuba 0.6's spelling; Mitsuba 3 reads only <lookat>",
            _ => return e,
        };
        e.message = format!("{}; this file is older than 2.0: {hint}", e.message);
        e
    }

    /// Rules 2 and 3 for object `idx` once all its parameters are read.
    pub(super) fn upgrade_object(&mut self, idx: usize) -> Result<(), SceneError> {
        if !self.upgrade {
            return Ok(());
        }
        let obj = &mut self.objects[idx];
        if obj.kind == "diffuse" {
            if let Some(p) = obj
                .props
                .iter_mut()
                .find(|p| p.name == "diffuse_reflectance")
            {
                p.written.get_or_insert_with(|| p.name.clone());
                p.name = "reflectance".into();
            }
            for c in obj.children.iter_mut() {
                if c.name.as_deref() == Some("diffuse_reflectance") {
                    c.name = Some("reflectance".into());
                }
            }
        }
        let names = ["uoffset", "voffset", "uscale", "vscale"];
        if !obj.props.iter().any(|p| names.contains(&p.name.as_str())) {
            return Ok(());
        }
        let mut offset = Vec3::ZERO;
        let mut scale = Vec3::ONE;
        let mut node = None;
        let mut kept = Vec::with_capacity(obj.props.len());
        let mut bad = None;
        for p in std::mem::take(&mut obj.props) {
            let Some(k) = names.iter().position(|n| *n == p.name) else {
                kept.push(p);
                continue;
            };
            let v = match p.value {
                PValue::Float(f) => f as f32,
                PValue::Integer(i) => i as f32,
                _ => {
                    bad.get_or_insert((p.node, p.name.clone(), p.value.tag()));
                    continue;
                }
            };
            match k {
                0 => offset.x = v,
                1 => offset.y = v,
                2 => scale.x = v,
                _ => scale.y = v,
            }
            node.get_or_insert(p.node);
        }
        obj.props = kept;
        if let Some((n, name, tag)) = bad {
            return Err(self.err(
                n,
                format!("parameter '{name}' must be a <float>, found {tag} (a file older than 2.0 gives uoffset, voffset, uscale and vscale as floats; Mitsuba 3 turns them into to_uv)"),
            ));
        }
        let node = node.expect("one of the four was found");
        if let Some(prev) = obj.props.iter().find(|p| p.name == "to_uv") {
            let (l, c) = super::position(self.doc, prev.node);
            return Err(self.err(
                node,
                format!("uoffset/voffset/uscale/vscale become parameter \"to_uv\" in a file older than 2.0, which is already given (at line {l}, col {c})"),
            ));
        }
        let m = Mat4::from_scale(scale) * Mat4::from_translation(offset);
        obj.props.push(Prop {
            name: "to_uv".into(),
            value: PValue::Transform(m),
            node,
            written: Some("uoffset/voffset/uscale/vscale".into()),
        });
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::camel_to_underscore as c;

    /// Mitsuba 3's own cases: its rule on the names of Bitterli's files.
    #[test]
    fn camel_to_underscore_as_mitsuba() {
        assert_eq!(c("toWorld"), "to_world");
        assert_eq!(c("intIOR"), "int_ior");
        assert_eq!(c("extIOR"), "ext_ior");
        assert_eq!(c("kNN"), "k_nn");
        assert_eq!(c("diffuseReflectance"), "diffuse_reflectance");
        assert_eq!(c("sunRadiusScale"), "sun_radius_scale");
        assert_eq!(c("fovAxis"), "fov_axis");
        assert_eq!(c("max_depth"), "max_depth");
        assert_eq!(c("Rectangle"), "Rectangle");
        assert_eq!(c("uvScaleX"), "uv_scale_x");
        assert_eq!(c("aBCdE"), "a_bcd_e");
        assert_eq!(c("x2Y"), "x2Y");
        assert_eq!(c("éA"), "éA");
        assert_eq!(c(""), "");
    }
}
