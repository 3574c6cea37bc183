//! Films and their reconstruction filters.

use super::super::super::{Film, SceneError};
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
        let wnode = pr.node("width");
        let hnode = pr.node("height");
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
            self.make_rfilter(t)?;
        }
        Ok(Film {
            width: width as u32,
            height: height as u32,
        })
    }
}
