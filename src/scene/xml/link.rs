//! Pass 2, link: resolve every `<ref id>` and reject unknown ids and
//! reference cycles.

use std::collections::HashMap;
use std::path::PathBuf;

use roxmltree::{Document, Node};

use super::super::SceneError;
use super::parse::{error_at, position, Child, ChildKind, Obj};

pub(super) struct Parsed<'a, 'i> {
    pub(super) doc: &'a Document<'i>,
    pub(super) file: Option<PathBuf>,
    pub(super) objects: Vec<Obj<'a, 'i>>,
    pub(super) ids: HashMap<String, usize>,
}

impl<'a, 'i> Parsed<'a, 'i> {
    pub(super) fn err(&self, node: Node, msg: impl Into<String>) -> SceneError {
        error_at(self.doc, &self.file, node, msg)
    }

    pub(super) fn label(&self, o: usize) -> String {
        let obj = &self.objects[o];
        match &obj.id {
            Some(id) => format!("{} '{id}'", obj.tag.name()),
            None => {
                let (l, c) = position(self.doc, obj.node);
                format!("{} at line {l}, col {c}", obj.tag.name())
            }
        }
    }

    /// The object a child stands for.
    pub(super) fn target(&self, c: &Child) -> Result<usize, SceneError> {
        match &c.kind {
            ChildKind::Nested(i) => Ok(*i),
            ChildKind::Ref(id) => self.ids.get(id).copied().ok_or_else(|| {
                self.err(
                    c.node,
                    format!(
                        "reference to unknown id \"{id}\" (no object with id=\"{id}\" is defined)"
                    ),
                )
            }),
        }
    }

    /// Every `<ref>` resolves, and no object (through nesting and references)
    /// contains itself. Iterative depth-first search, so a long chain of
    /// references cannot overflow the stack.
    pub(super) fn link(&self) -> Result<(), SceneError> {
        const WHITE: u8 = 0;
        const GREY: u8 = 1;
        const BLACK: u8 = 2;
        let mut color = vec![WHITE; self.objects.len()];
        for start in 0..self.objects.len() {
            if color[start] != WHITE {
                continue;
            }
            // (object, next child to visit)
            let mut stack: Vec<(usize, usize)> = vec![(start, 0)];
            color[start] = GREY;
            while let Some(top) = stack.last_mut() {
                let (o, k) = *top;
                let obj = &self.objects[o];
                if k == obj.children.len() {
                    color[o] = BLACK;
                    stack.pop();
                    continue;
                }
                top.1 += 1;
                let child = &obj.children[k];
                let t = self.target(child)?;
                match color[t] {
                    WHITE => {
                        color[t] = GREY;
                        stack.push((t, 0));
                    }
                    GREY => {
                        let from = stack.iter().position(|&(s, _)| s == t).unwrap_or(0);
                        let mut chain: Vec<String> =
                            stack[from..].iter().map(|&(s, _)| self.label(s)).collect();
                        chain.push(self.label(t));
                        return Err(self.err(
                            child.node,
                            format!("reference cycle: {}", chain.join(" -> ")),
                        ));
                    }
                    _ => {}
                }
            }
        }
        Ok(())
    }
}
