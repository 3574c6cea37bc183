//! Media (`homogeneous`, `heterogeneous`), their phase functions
//! (`isotropic`, `hg`) and volumes (`gridvolume`, `constvolume`), built once
//! per object however often they are referenced; and the media each shape
//! bounds. The parameters are Mitsuba 3's (see `crate::media`), with
//! pbrt-v4's `Le`/`Lescale` (emission) as a caustica extension; every value
//! is checked here, so a bad one is an error at its line, never clamped.

use std::sync::Arc;

use glam::Mat4;

use super::super::super::SceneError;
use super::super::params::Params;
use super::super::parse::{describe, Tag};
use super::Builder;
use crate::media::grid::WrapMode;
use crate::media::{Boundary, Density, Grid, Medium, Phase, Volume};

/// The medium types of the subset.
pub(super) const MEDIUM_TYPES: &str = "homogeneous, heterogeneous";

impl<'p, 'a, 'i> Builder<'p, 'a, 'i> {
    /// The index in the scene's media of medium object `o`, built once.
    pub(super) fn medium_index(&mut self, o: usize) -> Result<usize, SceneError> {
        if let Some(&i) = self.medium_cache.get(&o) {
            return Ok(i);
        }
        let m = self.make_medium(o)?;
        self.media.push(m);
        let i = self.media.len() - 1;
        self.medium_cache.insert(o, i);
        Ok(i)
    }

    /// Per shape, the media it bounds (for `SceneMedia::boundaries`).
    pub(super) fn boundaries(&self) -> Vec<Boundary> {
        let n = self.shape_media.keys().max().map_or(0, |&k| k + 1);
        let mut out = vec![Boundary::default(); n];
        for (&k, &b) in &self.shape_media {
            out[k] = b;
        }
        out
    }

    fn make_medium(&mut self, o: usize) -> Result<Medium, SceneError> {
        let p = self.p;
        let obj = &p.objects[o];
        let (line, _) = obj.pos;
        let name = obj
            .id
            .clone()
            .unwrap_or_else(|| format!("{}@{line}", obj.kind));
        if !["homogeneous", "heterogeneous"].contains(&obj.kind.as_str()) {
            return Err(self.err(
                obj.node,
                format!(
                    "unsupported medium type '{}'; supported: {MEDIUM_TYPES}",
                    obj.kind
                ),
            ));
        }
        let mut pr = Params::new(p, o);
        let mut used = vec![false; obj.children.len()];
        let sigma_t = self.volume_param(&mut pr, o, &mut used, "sigma_t", 1.0, None)?;
        let albedo = self.volume_param(&mut pr, o, &mut used, "albedo", 0.75, Some(1.0))?;
        let scale = pr.float("scale")?.unwrap_or(1.0);
        if !(scale >= 0.0 && scale.is_finite()) {
            return Err(self.err(
                pr.node("scale"),
                format!(
                    "parameter 'scale' of {} must be finite and non-negative, got {scale}",
                    pr.what()
                ),
            ));
        }
        let sample_emitters = pr.boolean("sample_emitters", true)?;
        // caustica extension (pbrt-v4's convention): emission sigma_a Le.
        let le = pr.color("Le", 0.0, None)?;
        let le_scale = pr.float("Lescale")?.unwrap_or(1.0);
        if !(le_scale >= 0.0 && le_scale.is_finite()) {
            return Err(self.err(
                pr.node("Lescale"),
                format!(
                    "parameter 'Lescale' of {} must be finite and non-negative, got {le_scale}",
                    pr.what()
                ),
            ));
        }
        let emission = le * le_scale as f32;
        if !emission.is_finite() {
            return Err(self.err(
                pr.node("Lescale"),
                format!("medium '{name}': Le times Lescale overflows to infinity"),
            ));
        }
        // Mitsuba 3 parameters with no effect on an RGB render.
        let _ = pr.boolean("has_spectral_extinction", true)?;
        pr.finish()?;
        // Phase function: at most one nested or referenced <phase>.
        let mut phase = None;
        for (k, child) in obj.children.iter().enumerate() {
            if used[k] {
                continue;
            }
            let t = p.target(child)?;
            let tobj = &p.objects[t];
            if tobj.tag != Tag::Phase {
                return Err(self.err(
                    child.node,
                    format!(
                        "{} cannot contain {}; a medium takes a <phase> and the volumes 'sigma_t' and 'albedo'",
                        describe(obj.node),
                        describe(tobj.node)
                    ),
                ));
            }
            if phase.is_some() {
                return Err(self.err(
                    child.node,
                    format!("medium '{name}' has more than one <phase>"),
                ));
            }
            phase = Some(self.make_phase(t)?);
        }
        let phase = phase.unwrap_or(Phase::Isotropic);
        // Mitsuba 3's `heterogeneous` medium exists only inside its
        // sigma_t volume's box (`intersect_aabb` is `m_sigmat->bbox()`), and
        // a constant sigma_t is a `constvolume` whose box is its `to_world`
        // applied to [0, 1]^3 (a plain value: [0, 1]^3 itself). So a
        // constant sigma_t becomes a one-voxel grid over that box, which
        // bounds the medium as a gridvolume's box does.
        let sigma_t = match sigma_t {
            Volume::Constant(c) if obj.kind == "heterogeneous" => {
                let to_world = self.volume_to_world(o, "sigma_t")?;
                Volume::Grid(Arc::new(Grid::constant(c, to_world)))
            }
            v => v,
        };
        let density = match (sigma_t, albedo) {
            (Volume::Constant(s), Volume::Constant(a)) => Density::Homogeneous {
                sigma_t: s * scale as f32,
                albedo: a,
            },
            (Volume::Grid(g), albedo) if obj.kind == "heterogeneous" => Density::Heterogeneous {
                majorant: g.max * scale as f32,
                sigma_t: g,
                albedo,
                scale: scale as f32,
            },
            (Volume::Grid(_), _) => {
                return Err(self.err(
                    obj.node,
                    format!("medium '{name}': a 'homogeneous' medium takes constant coefficients; use type=\"heterogeneous\" for a gridvolume"),
                ))
            }
            // Mitsuba 3's `homogeneous` medium with a volume albedo: the
            // constant sigma_t everywhere inside its shape, the albedo
            // evaluated per point (`homogeneous.cpp`). A heterogeneous
            // medium whose constant sigma_t grid spans all of space (a box
            // of half-width 1e9) has the same coefficients everywhere, and
            // its tracking, with the majorant equal to sigma_t, meets only
            // real collisions where sigma_t is grey.
            (Volume::Constant(s), albedo @ Volume::Grid(_)) => {
                // (The inverse of its to_world must stay finite in f32:
                // the determinant is (2 r)^3.)
                let r = 1e9f32;
                let everywhere = Mat4::from_translation(glam::Vec3::splat(-r))
                    * Mat4::from_scale(glam::Vec3::splat(2.0 * r));
                let g = Arc::new(Grid::constant(s, everywhere));
                Density::Heterogeneous {
                    majorant: g.max * scale as f32,
                    sigma_t: g,
                    albedo,
                    scale: scale as f32,
                }
            }
        };
        if !density_finite(&density) {
            return Err(self.err(
                obj.node,
                format!("medium '{name}': sigma_t times scale overflows to infinity"),
            ));
        }
        Ok(Medium {
            name,
            density,
            phase,
            sample_emitters,
            emission,
        })
    }

    /// The `to_world` of medium `o`'s nested or referenced `<volume
    /// name="NAME">` (the identity where `NAME` is a plain value or the
    /// volume has none; already checked by [`Self::make_volume`]).
    fn volume_to_world(&self, o: usize, name: &str) -> Result<Mat4, SceneError> {
        let p = self.p;
        let Some(child) = p.objects[o]
            .children
            .iter()
            .find(|c| c.name.as_deref() == Some(name))
        else {
            return Ok(Mat4::IDENTITY);
        };
        let t = p.target(child)?;
        Ok(Params::new(p, t)
            .transform("to_world")?
            .unwrap_or(Mat4::IDENTITY))
    }

    /// A coefficient of medium `o`: a value (`<float>`, `<rgb>`,
    /// `<spectrum>`, checked as [`Params::color`] does) or a nested or
    /// referenced `<volume name="...">`.
    fn volume_param(
        &mut self,
        pr: &mut Params<'p, 'a, 'i>,
        o: usize,
        used: &mut [bool],
        name: &'static str,
        default: f32,
        max: Option<f32>,
    ) -> Result<Volume, SceneError> {
        match self.named_object(pr, o, name, Tag::Volume, "a value or a <volume>")? {
            None => Ok(Volume::Constant(pr.color(name, default, max)?)),
            Some((k, t)) => {
                used[k] = true;
                self.make_volume(t, name, max)
            }
        }
    }

    /// `<volume type="gridvolume">` or `"constvolume"`; values must be
    /// non-negative and at most `max`.
    pub(super) fn make_volume(
        &mut self,
        t: usize,
        what: &str,
        max: Option<f32>,
    ) -> Result<Volume, SceneError> {
        let p = self.p;
        let obj = &p.objects[t];
        let mut pr = Params::new(p, t);
        match obj.kind.as_str() {
            "constvolume" => {
                let c = pr.color("value", 0.75, max)?;
                // Mitsuba's volumes all take `to_world`; a constant one
                // reads the same value wherever it is placed, but its box
                // bounds a `heterogeneous` medium ([`Self::volume_to_world`]).
                if let Some(m) = pr.transform("to_world")? {
                    let det = m.determinant();
                    if !(det.is_finite() && det.abs() > 0.0) {
                        return Err(self.err(
                            pr.node("to_world"),
                            "volume type 'constvolume': to_world must be invertible",
                        ));
                    }
                }
                pr.finish()?;
                self.no_children(t)?;
                Ok(Volume::Constant(c))
            }
            "gridvolume" => {
                let filename = pr.string("filename")?.ok_or_else(|| {
                    self.err(
                        obj.node,
                        "volume type 'gridvolume' needs <string name=\"filename\" value=\"...\"/>",
                    )
                })?;
                let filename_node = pr.node("filename");
                let trilinear = match pr.string("filter_type")?.as_deref() {
                    None | Some("trilinear") => true,
                    Some("nearest") => false,
                    Some(s) => {
                        return Err(self.err(
                            pr.node("filter_type"),
                            format!("volume type 'gridvolume': filter_type must be 'trilinear' or 'nearest', got '{s}'"),
                        ))
                    }
                };
                let wrap = match pr.string("wrap_mode")?.as_deref() {
                    None | Some("clamp") => WrapMode::Clamp,
                    Some("repeat") => WrapMode::Repeat,
                    Some("mirror") => WrapMode::Mirror,
                    Some(s) => {
                        return Err(self.err(
                            pr.node("wrap_mode"),
                            format!("volume type 'gridvolume': wrap_mode must be 'clamp', 'repeat' or 'mirror', got '{s}'"),
                        ))
                    }
                };
                let use_grid_bbox = pr.boolean("use_grid_bbox", false)?;
                // No conversion of stored values happens in RGB mode.
                let _ = pr.boolean("raw", false)?;
                let _ = pr.boolean("accel", true)?;
                let to_world = pr.transform("to_world")?.unwrap_or(Mat4::IDENTITY);
                let to_world_node = pr.node("to_world");
                pr.finish()?;
                self.no_children(t)?;
                let path = p.resolve(&filename);
                let mut g = Grid::load(&path).map_err(|e| {
                    self.err(
                        filename_node,
                        format!(
                            "volume type 'gridvolume': grid file '{}': {e}",
                            path.display()
                        ),
                    )
                })?;
                g.trilinear = trilinear;
                g.wrap = wrap;
                let (lo, hi) = g.min_max();
                if lo < 0.0 || max.is_some_and(|m| hi > m) {
                    let range = match max {
                        Some(m) => format!("[0, {m}]"),
                        None => "[0, inf)".into(),
                    };
                    return Err(self.err(
                        filename_node,
                        format!(
                            "volume '{what}' from '{}': values must lie in {range}, found values from {lo} to {hi}",
                            path.display()
                        ),
                    ));
                }
                let unit_to_grid = if use_grid_bbox {
                    let (bmin, bmax) = g.file_bbox;
                    Mat4::from_translation(bmin) * Mat4::from_scale(bmax - bmin)
                } else {
                    Mat4::IDENTITY
                };
                let m = to_world * unit_to_grid;
                let det = m.determinant();
                if !(det.is_finite() && det.abs() > 0.0) {
                    return Err(self.err(
                        to_world_node,
                        "volume type 'gridvolume': to_world (with the grid's bbox, if used) must be invertible",
                    ));
                }
                g.to_local = m.inverse();
                Ok(Volume::Grid(Arc::new(g)))
            }
            other => Err(self.err(
                obj.node,
                format!("unsupported volume type '{other}'; supported: gridvolume, constvolume"),
            )),
        }
    }

    /// `<phase type="isotropic">`, `"hg"` (with `g`, default 0.8) or
    /// `"rayleigh"` (no parameters).
    fn make_phase(&mut self, t: usize) -> Result<Phase, SceneError> {
        let p = self.p;
        let obj = &p.objects[t];
        let mut pr = Params::new(p, t);
        let phase = match obj.kind.as_str() {
            "isotropic" => Phase::Isotropic,
            "rayleigh" => Phase::Rayleigh,
            "hg" => {
                let g = pr.float("g")?.unwrap_or(0.8);
                Phase::hg(g).map_err(|e| self.err(pr.node("g"), format!("phase type 'hg': {e}")))?
            }
            other => {
                return Err(self.err(
                    obj.node,
                    format!("unsupported phase type '{other}'; supported: isotropic, hg, rayleigh"),
                ))
            }
        };
        pr.finish()?;
        self.no_children(t)?;
        Ok(phase)
    }

    /// A phase function or volume at the top level of the scene: built (and
    /// so checked) even if nothing refers to it, as in Mitsuba.
    pub(super) fn check_unattached(&mut self, o: usize) -> Result<(), SceneError> {
        match self.p.objects[o].tag {
            Tag::Phase => self.make_phase(o).map(|_| ()),
            Tag::Volume => self.make_volume(o, "volume", None).map(|_| ()),
            _ => self.medium_index(o).map(|_| ()),
        }
    }
}

fn density_finite(d: &Density) -> bool {
    match d {
        Density::Homogeneous { sigma_t, .. } => sigma_t.is_finite(),
        Density::Heterogeneous { majorant, .. } => majorant.is_finite(),
    }
}
