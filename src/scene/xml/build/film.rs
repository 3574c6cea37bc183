//! Films (`hdrfilm`: size, crop window) and their reconstruction filters.

use super::super::super::{Crop, Film, SceneError};
use super::super::params::Params;
use super::super::parse::{describe, ChildKind, Tag};
use super::super::{DEFAULT_FILM, MAX_FILM_PIXELS};
use super::Builder;

impl<'p, 'a, 'i> Builder<'p, 'a, 'i> {
    pub(super) fn make_film(&mut self, o: usize) -> Result<Film, SceneError> {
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
        // Mitsuba 3 marks `banner` queried and ignores it (no banner in
        // Mitsuba 3, `src/films/hdrfilm.cpp`); files written for Mitsuba 0.6 carry it.
        pr.boolean("banner", true)?;
        let wnode = pr.node("width");
        let hnode = pr.node("height");
        let crop_vals = [
            pr.integer("crop_offset_x")?,
            pr.integer("crop_offset_y")?,
            pr.integer("crop_width")?,
            pr.integer("crop_height")?,
        ];
        let crop_node = pr.node("crop_width");
        // Mitsuba's sample_border also samples a border around the film.
        let border_node = pr.node("sample_border");
        if pr.boolean("sample_border", false)? {
            return Err(self.err(
                border_node,
                "hdrfilm: sample_border=true is not supported (samples are taken inside the film only, Mitsuba's default)",
            ));
        }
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
        let mut rfilter = DEFAULT_FILM.rfilter;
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
            rfilter = self.make_rfilter(t)?;
        }
        let (w, h) = (width as u32, height as u32);
        // Mitsuba: the crop window defaults to the whole film, and must lie
        // inside it.
        if crop_vals.iter().all(|v| v.is_none()) {
            return Ok(Film::new(w, h, rfilter));
        }
        let [ox, oy, cw, ch] = crop_vals;
        let (ox, oy) = (ox.unwrap_or(0), oy.unwrap_or(0));
        let (cw, ch) = (cw.unwrap_or(width - ox), ch.unwrap_or(height - oy));
        if ox < 0 || oy < 0 || cw <= 0 || ch <= 0 || ox + cw > width || oy + ch > height {
            return Err(self.err(
                crop_node,
                format!(
                    "hdrfilm: the crop window ({cw} x {ch} at {ox}, {oy}) must be non-empty and lie inside the {width} x {height} film"
                ),
            ));
        }
        Ok(Film {
            width: cw as u32,
            height: ch as u32,
            rfilter,
            crop: Some(Crop {
                full_width: w,
                full_height: h,
                offset_x: ox as u32,
                offset_y: oy as u32,
            }),
        })
    }
}
