//! Reconstruction filters (nested in a film): one match arm per type in
//! [`Builder::make_rfilter`].

use super::super::super::SceneError;
use super::super::params::Params;
use super::Builder;

impl<'p, 'a, 'i> Builder<'p, 'a, 'i> {
    /// The `<rfilter>` object `t` of a film.
    pub(super) fn make_rfilter(&mut self, t: usize) -> Result<(), SceneError> {
        let p = self.p;
        let f = &p.objects[t];
        match f.kind.as_str() {
            "box" => {}
            other => {
                return Err(self.err(
                    f.node,
                    format!("unsupported rfilter type '{other}'; supported: box"),
                ))
            }
        }
        Params::new(p, t).finish()?;
        self.no_children(t)?;
        Ok(())
    }
}
