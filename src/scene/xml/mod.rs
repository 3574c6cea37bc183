//! The Mitsuba 3 XML reader for the subset documented in `scenes/README.md`.
//!
//! Loading runs in three passes, as Mitsuba's own loader does:
//!
//! 1. **Parse**: walk the document in order, substituting `$name` parameters
//!    (caller defines first, then `<default>`s as they are met), and turn every
//!    object tag (`shape`, `bsdf`, ...) into an [`Obj`] holding its typed
//!    parameters, nested objects and `<ref>`s. Value tags and transforms are
//!    fully parsed and checked here, so their errors carry their own position.
//! 2. **Link**: resolve every `<ref id>` and reject unknown ids and reference
//!    cycles.
//! 3. **Build**: turn the objects into the renderer's [`Scene`]. Each plugin
//!    queries the parameters it knows; any parameter left over is an error
//!    (Mitsuba's "unreferenced property" rule), as is any plugin type outside
//!    the subset. Adding a plugin type is one match arm in the `make_*`
//!    function of its kind.
//!
//! One module per pass (`parse`, `link`, `params` for the build pass's typed
//! parameter access) and, under `build/`, one file per plugin kind.

mod build;
mod link;
mod params;
mod parse;

use std::collections::HashMap;
use std::path::Path;

use roxmltree::Document;
use typed_arena::Arena;

use super::texture::Texture;
use super::{Film, Scene, SceneError};
use build::Builder;
use link::Parsed;
use parse::{Parser, Source};

/// Largest film accepted, in pixels (2^28: a 16384 x 16384 image).
pub const MAX_FILM_PIXELS: u64 = 1 << 28;
/// Mitsuba's `hdrfilm` default size.
pub const DEFAULT_FILM: Film = Film::new(768, 576, crate::film::RFilter::Gaussian { stddev: 0.5 });
/// Deepest element nesting accepted (real scenes need fewer than 10 levels).
pub(super) const MAX_DEPTH: usize = 64;

/// Read a scene file, with `-D name=value` substitutions.
pub fn load_scene(path: &Path, defines: &[(String, String)]) -> Result<Scene, SceneError> {
    load_scene_with_textures(path, defines).map(|(s, _)| s)
}

/// [`load_scene`], also returning every texture the file declares (once
/// each, in document order), for summaries such as `caustica info`.
pub fn load_scene_with_textures(
    path: &Path,
    defines: &[(String, String)],
) -> Result<(Scene, Vec<Texture>), SceneError> {
    let text = std::fs::read_to_string(path).map_err(|e| SceneError {
        file: Some(path.to_path_buf()),
        line: None,
        column: None,
        message: format!("cannot read scene file: {e}"),
    })?;
    let base = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    load(&text, base, defines, Some(path))
}

/// Read a scene from a string; relative mesh paths resolve against `base_dir`.
pub fn load_scene_str(
    text: &str,
    base_dir: &Path,
    defines: &[(String, String)],
) -> Result<Scene, SceneError> {
    load(text, base_dir, defines, None).map(|(s, _)| s)
}

fn load(
    text: &str,
    base_dir: &Path,
    defines: &[(String, String)],
    file: Option<&Path>,
) -> Result<(Scene, Vec<Texture>), SceneError> {
    // What Mitsuba's pugixml skips outside the root, blanked in place.
    let text = parse::pugixml_prolog(text);
    // Included files' texts and documents live here until loading ends;
    // `docs` is declared last so that it is dropped first.
    let texts: Arena<String> = Arena::new();
    let docs: Arena<Document> = Arena::new();
    let doc = Document::parse(&text).map_err(|e| {
        let pos = e.pos();
        SceneError {
            file: file.map(Path::to_path_buf),
            line: Some(pos.row),
            column: Some(pos.col),
            message: format!("malformed XML: {e}"),
        }
    })?;
    let doc: &Document = docs.alloc(doc);
    let mut parser = Parser {
        doc,
        file: file.map(Path::to_path_buf),
        params: defines.to_vec(),
        objects: Vec::new(),
        ids: HashMap::new(),
        texts: &texts,
        docs: &docs,
        sources: vec![Source {
            doc,
            file: file.map(Path::to_path_buf),
            included_from: String::new(),
        }],
        included_from: String::new(),
        include_stack: file
            .map(|f| f.canonicalize().unwrap_or_else(|_| f.to_path_buf()))
            .into_iter()
            .collect(),
        search: Vec::new(),
        base_dir: base_dir.to_path_buf(),
        dir: base_dir.to_path_buf(),
        cursor: (0, 1, 1),
        upgrade: false,
    };
    let root = parser.parse_root()?;
    let parsed = Parsed {
        doc,
        file: parser.file,
        objects: parser.objects,
        ids: parser.ids,
        sources: parser.sources,
        search: parser.search,
        base_dir: base_dir.to_path_buf(),
    };
    parsed.link()?;
    let mut b = Builder {
        p: &parsed,
        shapes: Vec::new(),
        bsdfs: Vec::new(),
        emitters: Vec::new(),
        bsdf_cache: HashMap::new(),
        default_bsdf: None,
        default_emitter_bsdf: None,
        textures: HashMap::new(),
        decoded: build::decode_bitmaps(&parsed),
        meshes: build::decode_meshes(&parsed),
        groups: HashMap::new(),
        attached: HashMap::new(),
        media: Vec::new(),
        medium_cache: HashMap::new(),
        shape_media: HashMap::new(),
        camera_medium: None,
        attrs: Default::default(),
    };
    let mut scene = b.build(root)?;
    scene.source = file.map(Path::to_path_buf);
    let mut textures: Vec<(usize, Texture)> = b.textures.drain().collect();
    textures.sort_by_key(|t| t.0);
    Ok((scene, textures.into_iter().map(|t| t.1).collect()))
}

#[cfg(test)]
mod tests;
