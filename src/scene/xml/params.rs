//! Typed, tracked access to one object's parameters for the build pass.

use glam::{Mat4, Vec3};
use roxmltree::Node;

use super::super::{Properties, SceneError, Spectrum, Value};
use super::link::Parsed;
use super::parse::Obj;
use super::parse::{PValue, Prop, Tag};

/// Typed, tracked access to one object's parameters; [`Params::finish`]
/// rejects any parameter nobody asked for.
pub(super) struct Params<'p, 'a, 'i> {
    pub(super) p: &'p Parsed<'a, 'i>,
    pub(super) obj: &'p Obj<'a, 'i>,
    pub(super) used: Vec<bool>,
    pub(super) known: Vec<&'static str>,
}

impl<'p, 'a, 'i> Params<'p, 'a, 'i> {
    pub(super) fn new(p: &'p Parsed<'a, 'i>, o: usize) -> Self {
        let obj = &p.objects[o];
        Params {
            p,
            obj,
            used: vec![false; obj.props.len()],
            known: Vec::new(),
        }
    }

    pub(super) fn what(&self) -> String {
        format!("{} type '{}'", self.obj.tag.name(), self.obj.kind)
    }

    pub(super) fn get(&mut self, name: &'static str) -> Option<&'p Prop<'a, 'i>> {
        self.known.push(name);
        let i = self.obj.props.iter().position(|p| p.name == name)?;
        self.used[i] = true;
        Some(&self.obj.props[i])
    }

    pub(super) fn has(&self, name: &str) -> bool {
        self.obj.props.iter().any(|p| p.name == name)
    }

    /// The element of parameter `name` if present, else the object's.
    pub(super) fn node(&self, name: &str) -> Node<'a, 'i> {
        self.obj
            .props
            .iter()
            .find(|p| p.name == name)
            .map_or(self.obj.node, |p| p.node)
    }

    pub(super) fn type_err(&self, prop: &Prop, expected: &str) -> SceneError {
        self.p.err(
            prop.node,
            format!(
                "parameter '{}'{} of {} must be {expected}, found {}",
                prop.name,
                written(prop),
                self.what(),
                prop.value.tag()
            ),
        )
    }

    pub(super) fn float(&mut self, name: &'static str) -> Result<Option<f64>, SceneError> {
        let Some(prop) = self.get(name) else {
            return Ok(None);
        };
        match prop.value {
            PValue::Float(f) => Ok(Some(f)),
            PValue::Integer(i) => Ok(Some(i as f64)),
            _ => Err(self.type_err(prop, "a <float>")),
        }
    }

    pub(super) fn integer(&mut self, name: &'static str) -> Result<Option<i64>, SceneError> {
        let Some(prop) = self.get(name) else {
            return Ok(None);
        };
        match prop.value {
            PValue::Integer(i) => Ok(Some(i)),
            _ => Err(self.type_err(prop, "an <integer>")),
        }
    }

    pub(super) fn boolean(
        &mut self,
        name: &'static str,
        default: bool,
    ) -> Result<bool, SceneError> {
        let Some(prop) = self.get(name) else {
            return Ok(default);
        };
        match prop.value {
            PValue::Boolean(b) => Ok(b),
            _ => Err(self.type_err(prop, "a <boolean>")),
        }
    }

    pub(super) fn string(&mut self, name: &'static str) -> Result<Option<String>, SceneError> {
        let Some(prop) = self.get(name) else {
            return Ok(None);
        };
        match &prop.value {
            PValue::Str(s) => Ok(Some(s.clone())),
            _ => Err(self.type_err(prop, "a <string>")),
        }
    }

    pub(super) fn point(&mut self, name: &'static str) -> Result<Option<Vec3>, SceneError> {
        let Some(prop) = self.get(name) else {
            return Ok(None);
        };
        match prop.value {
            PValue::Point(v) | PValue::Vector(v) => Ok(Some(v)),
            _ => Err(self.type_err(prop, "a <point>")),
        }
    }

    pub(super) fn transform(&mut self, name: &'static str) -> Result<Option<Mat4>, SceneError> {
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
    pub(super) fn color(
        &mut self,
        name: &'static str,
        default: f32,
        max: Option<f32>,
    ) -> Result<Spectrum, SceneError> {
        let Some(prop) = self.get(name) else {
            return Ok(Vec3::splat(default));
        };
        let c = match &prop.value {
            PValue::Rgb(c) => *c,
            PValue::Float(f) | PValue::Uniform(f) => Vec3::splat(*f as f32),
            PValue::Integer(i) => Vec3::splat(*i as f32),
            // Reflectances (bounded by `max`) are clamped to [0, 1] as
            // Mitsuba's RGB variants do; radiances and indices to >= 0.
            v @ (PValue::Spectrum(_) | PValue::Blackbody(_) | PValue::ScaledBlackbody(..)) => {
                let emitter = self.obj.tag == Tag::Emitter;
                spectrum_rgb(v, max.is_some(), !emitter).map_err(|e| {
                    self.p.err(
                        prop.node,
                        format!("parameter '{name}' of {}: {e}", self.what()),
                    )
                })?
            }
            _ => return Err(self.type_err(prop, "an <rgb>, a <float> or a <spectrum>")),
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

    /// An emitter's `sampling_weight` (Mitsuba 3's `Emitter` base class,
    /// default 1): Mitsuba picks emitters for light sampling in proportion
    /// to it, which changes the noise and not the expected image while it
    /// is positive (the pick's probability is divided out). caustica picks
    /// emitters by its own rule, so a positive finite weight is taken and
    /// has no effect; 0 (Mitsuba would never light-sample the emitter, so a
    /// point or spot light would add nothing), negative or non-finite
    /// weights are refused.
    pub(super) fn sampling_weight(&mut self) -> Result<(), SceneError> {
        let Some(w) = self.float("sampling_weight")? else {
            return Ok(());
        };
        if !(w.is_finite() && w > 0.0) {
            return Err(self.p.err(
                self.node("sampling_weight"),
                format!(
                    "parameter 'sampling_weight' of {} must be a positive finite number, got {w} (caustica does not leave an emitter out of light sampling)",
                    self.what()
                ),
            ));
        }
        Ok(())
    }

    /// Error on the first parameter that no query asked for.
    pub(super) fn finish(self) -> Result<(), SceneError> {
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
                    "unknown parameter '{}'{} ({}) for {}; {expected}",
                    prop.name,
                    written(prop),
                    prop.value.tag(),
                    self.what()
                ),
            ));
        }
        Ok(())
    }

    /// The parameters nobody asked for, as loosely typed [`Properties`]
    /// (integrator and sampler parameters, validated by the renderer).
    pub(super) fn rest(self) -> Result<Properties, SceneError> {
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
                v @ (PValue::Spectrum(_) | PValue::Blackbody(_) | PValue::ScaledBlackbody(..)) => {
                    Value::Rgb(spectrum_rgb(v, false, true).map_err(|e| self.p.err(prop.node, e))?)
                }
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
            out.origins
                .params
                .insert(prop.name.clone(), self.p.at(prop.node));
        }
        out.origins.object = Some(self.p.at(self.obj.node));
        Ok(out)
    }
}

/// " (written 'toWorld'; ...)" for a parameter the upgrade of a file older
/// than 2.0 renamed, else nothing.
pub(super) fn written(prop: &Prop) -> String {
    match &prop.written {
        Some(w) => {
            format!(" (written '{w}' in this file older than 2.0, renamed as Mitsuba 3 renames it)")
        }
        None => String::new(),
    }
}

/// The RGB of a spectrum value (see `scene::spectrum`); `bounded` clamps to
/// [0, 1] (reflectances), `lit` weights by D65 (all but emitters).
fn spectrum_rgb(v: &PValue, bounded: bool, lit: bool) -> Result<Vec3, String> {
    use crate::scene::spectrum;
    match v {
        PValue::Spectrum(pairs) => spectrum::list_to_srgb_lit(pairs, bounded, lit),
        PValue::Blackbody(t) => spectrum::blackbody_to_srgb(*t),
        PValue::ScaledBlackbody(t, s) => Ok(spectrum::blackbody_to_srgb(*t)? * *s as f32),
        _ => Err("not a spectrum".into()),
    }
}
