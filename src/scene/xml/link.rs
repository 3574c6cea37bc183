//! Pass 2, link: resolve every `<ref id>` and reject unknown ids and
//! reference cycles.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use roxmltree::{Document, Node};

use super::super::SceneError;
use super::parse::{error_at, position, quote, Child, ChildKind, Obj, Source};

pub(super) struct Parsed<'a, 'i> {
    pub(super) doc: &'a Document<'i>,
    pub(super) file: Option<PathBuf>,
    pub(super) objects: Vec<Obj<'a, 'i>>,
    pub(super) ids: HashMap<String, usize>,
    /// Every document read (the scene file, then included ones).
    pub(super) sources: Vec<Source<'a, 'i>>,
    /// `<path>` folders in document order (searched last one first).
    pub(super) search: Vec<PathBuf>,
    /// The scene file's folder.
    pub(super) base_dir: PathBuf,
}

impl<'a, 'i> Parsed<'a, 'i> {
    /// The document `node` belongs to.
    fn source(&self, node: Node) -> Option<&Source<'a, 'i>> {
        let d = node.document();
        self.sources.iter().find(|s| std::ptr::eq(s.doc, d))
    }

    /// An error at `node`, naming the file (included or not) it is in.
    pub(super) fn err(&self, node: Node, msg: impl Into<String>) -> SceneError {
        match self.source(node) {
            Some(s) => {
                let mut e = error_at(s.doc, &s.file, node, msg);
                e.message += &s.included_from;
                e
            }
            None => error_at(self.doc, &self.file, node, msg),
        }
    }

    /// "file:line:col" (or "line l, col c" for a scene read from a string)
    /// of object `o`, for messages.
    pub(super) fn place(&self, o: usize) -> String {
        let obj = &self.objects[o];
        let (l, c) = obj.pos;
        match self.source(obj.node).and_then(|s| s.file.as_ref()) {
            Some(f) => format!("{}:{l}:{c}", f.display()),
            None => format!("line {l}, col {c}"),
        }
    }

    /// "file:line:col" (or "line l, col c") of any node, for messages.
    pub(super) fn at(&self, node: Node) -> String {
        let (l, c) = position(self.doc, node);
        match self.source(node).and_then(|s| s.file.as_ref()) {
            Some(f) => format!("{}:{l}:{c}", f.display()),
            None => format!("line {l}, col {c}"),
        }
    }

    /// A relative file name (mesh, texture, spectrum) as Mitsuba resolves
    /// it: the first existing file among the `<path>` folders, last declared
    /// first, then the scene's folder; the scene's folder joined with the
    /// name if none exists (so the error names that).
    pub(super) fn resolve(&self, name: &str) -> PathBuf {
        let p = Path::new(name);
        if p.is_absolute() {
            return p.to_path_buf();
        }
        self.search
            .iter()
            .rev()
            .map(|d| d.join(p))
            .find(|c| c.exists())
            .unwrap_or_else(|| self.base_dir.join(p))
    }

    pub(super) fn label(&self, o: usize) -> String {
        let obj = &self.objects[o];
        match &obj.id {
            Some(id) => format!("{} '{}'", obj.tag.name(), quote(id)),
            None => {
                let (l, c) = obj.pos;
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
                        "reference to unknown id \"{}\" (no object with this id is defined)",
                        quote(id)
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
