//! Samplers: the type and `sample_count` are read here; the remaining
//! parameters are validated by the renderer.

use super::super::super::{SamplerSpec, SceneError};
use super::super::params::Params;
use super::Builder;

impl<'p, 'a, 'i> Builder<'p, 'a, 'i> {
    pub(super) fn make_sampler(&mut self, o: usize) -> Result<SamplerSpec, SceneError> {
        let p = self.p;
        let obj = &p.objects[o];
        let mut pr = Params::new(p, o);
        let count = pr.integer("sample_count")?.unwrap_or(4);
        let node = pr.node("sample_count");
        if count <= 0 || count > u32::MAX as i64 {
            return Err(self.err(
                node,
                format!("sample_count must be an integer from 1 to 4294967295, got {count}"),
            ));
        }
        let props = pr.rest()?;
        self.no_children(o)?;
        Ok(SamplerSpec {
            kind: obj.kind.clone(),
            sample_count: count as u32,
            props,
        })
    }
}
