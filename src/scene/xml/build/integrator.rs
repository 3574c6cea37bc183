//! Integrators: the type and parameters are passed on to the renderer
//! (which validates them); nested integrators are read recursively.

use super::super::super::{IntegratorSpec, SceneError};
use super::super::params::Params;
use super::super::parse::{describe, ChildKind, Tag};
use super::Builder;

impl<'p, 'a, 'i> Builder<'p, 'a, 'i> {
    pub(super) fn make_integrator(&mut self, o: usize) -> Result<IntegratorSpec, SceneError> {
        let p = self.p;
        let obj = &p.objects[o];
        let props = Params::new(p, o).rest()?;
        let mut nested = None;
        for child in &obj.children {
            match child.kind {
                ChildKind::Nested(t) if p.objects[t].tag == Tag::Integrator => {
                    if nested.is_some() {
                        return Err(self.err(child.node, "an integrator can nest only one other"));
                    }
                    let mut spec = self.make_integrator(t)?;
                    // Mitsuba names a nested integrator's channels after it
                    // (`moment`, `aov`).
                    spec.props.name = child.name.clone();
                    nested = Some(Box::new(spec));
                }
                _ => {
                    return Err(self.err(
                        child.node,
                        format!(
                            "{} cannot contain {}; only a nested <integrator>",
                            describe(obj.node),
                            describe(child.node)
                        ),
                    ))
                }
            }
        }
        Ok(IntegratorSpec {
            kind: obj.kind.clone(),
            props,
            nested,
        })
    }
}
