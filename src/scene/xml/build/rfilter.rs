//! Reconstruction filters (nested in a film): the types and parameters are
//! [`crate::film::RFilter`]'s (Mitsuba 3's), built in
//! [`Builder::make_rfilter`].

use super::super::super::SceneError;
use super::super::params::Params;
use super::Builder;
use crate::film::RFilter;

impl<'p, 'a, 'i> Builder<'p, 'a, 'i> {
    /// The `<rfilter>` object `t` of a film.
    pub(super) fn make_rfilter(&mut self, t: usize) -> Result<RFilter, SceneError> {
        let p = self.p;
        let f = &p.objects[t];
        let props = Params::new(p, t).rest()?;
        let r = RFilter::from_props(&f.kind, &props).map_err(|e| self.err(f.node, e))?;
        self.no_children(t)?;
        Ok(r)
    }
}
