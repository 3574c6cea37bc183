//! The scene digest that ties part files, interrupted renders and saved
//! preprocessing to one scene: SHA-256 over
//!
//! 1. the bytes of the scene file,
//! 2. the bytes of every file it names (`filename="..."` attributes, as on
//!    `<include>`, and `<string name="filename" value="..."/>` of meshes,
//!    bitmaps and envmaps), `$name` references resolved from `-D` and the
//!    file's `<default>`s, paths relative to the scene's folder (a file that
//!    cannot be read counts as "missing"),
//! 3. the loaded scene as caustica sees it (shapes with all vertices, BSDFs,
//!    emitters, camera, film; their `Debug` form, which prints every f32 in
//!    its shortest exact form), which also covers the `-D` overrides.
//!
//! The integrator and the sampler are not in the digest: they can be
//! overridden on the command line, so part files record them beside it.

use std::fmt::Write as _;
use std::path::Path;

use sha2::{Digest, Sha256};

use crate::scene::Scene;

/// Streams `fmt` output into the hash without building the string.
struct HashWriter<'a>(&'a mut Sha256);

impl std::fmt::Write for HashWriter<'_> {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        self.0.update(s.as_bytes());
        Ok(())
    }
}

/// Lower-case hexadecimal of `bytes`.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// SHA-256 of `bytes`, in hexadecimal.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

/// Replace `$name` (and `${name}`) from `vars`.
fn substitute(s: &str, vars: &[(String, String)]) -> String {
    let mut out = s.to_string();
    // Longest names first, so `$spp2` is not taken for `$spp` + "2".
    let mut v: Vec<&(String, String)> = vars.iter().collect();
    v.sort_by_key(|(k, _)| std::cmp::Reverse(k.len()));
    for (k, val) in v {
        out = out.replace(&format!("${{{k}}}"), val);
        out = out.replace(&format!("${k}"), val);
    }
    out
}

/// The files a scene text names, resolved (see the module docs), in
/// document order. Nested includes are followed one level deep per file
/// and at most 64 files in all.
pub fn referenced_files(
    text: &str,
    base: &Path,
    defines: &[(String, String)],
) -> Vec<std::path::PathBuf> {
    let Ok(doc) = roxmltree::Document::parse(text) else {
        return Vec::new();
    };
    let mut vars: Vec<(String, String)> = doc
        .descendants()
        .filter(|n| n.has_tag_name("default"))
        .filter_map(|n| {
            Some((
                n.attribute("name")?.to_string(),
                n.attribute("value")?.to_string(),
            ))
        })
        .collect();
    // -D wins over <default>: later entries are applied last by
    // `substitute`'s stable sort only if they come first, so put them first
    // and drop the defaults they override.
    vars.retain(|(k, _)| !defines.iter().any(|(d, _)| d == k));
    let mut all: Vec<(String, String)> = defines.to_vec();
    all.extend(vars);
    let mut files = Vec::new();
    for n in doc.descendants().filter(|n| n.is_element()) {
        let name = if n.attribute("name") == Some("filename") {
            n.attribute("value")
        } else {
            n.attribute("filename")
        };
        if let Some(f) = name {
            let p = Path::new(&substitute(f, &all)).to_path_buf();
            let p = if p.is_absolute() { p } else { base.join(p) };
            if !files.contains(&p) && files.len() < 64 {
                files.push(p);
            }
        }
    }
    files
}

/// The digest of a loaded scene (see the module docs), in hexadecimal.
/// `path` is the file it was loaded from; `None` (a scene built in memory)
/// hashes the loaded scene alone.
pub fn scene_digest(scene: &Scene, path: Option<&Path>, defines: &[(String, String)]) -> String {
    let mut h = Sha256::new();
    h.update(b"caustica scene digest 1\n");
    if let Some(path) = path {
        match std::fs::read(path) {
            Ok(bytes) => {
                h.update((bytes.len() as u64).to_le_bytes());
                h.update(&bytes);
                let text = String::from_utf8_lossy(&bytes);
                let base = match path.parent() {
                    Some(p) if !p.as_os_str().is_empty() => p,
                    _ => Path::new("."),
                };
                for f in referenced_files(&text, base, defines) {
                    match std::fs::read(&f) {
                        Ok(b) => {
                            h.update(b"file\n");
                            h.update(Sha256::digest(&b));
                        }
                        Err(_) => h.update(b"missing\n"),
                    }
                }
            }
            Err(_) => h.update(b"unreadable scene file\n"),
        }
    }
    let mut w = HashWriter(&mut h);
    let _ = write!(
        w,
        "{:?}\n{:?}\n{:?}\n{:?}\n{:?}\n",
        scene.shapes, scene.bsdfs, scene.emitters, scene.camera, scene.film
    );
    hex(&h.finalize())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn references_resolve_defines_and_defaults() {
        let xml = r#"<scene version="3.0.0">
            <default name="mesh" value="a.obj"/>
            <include filename="common.xml"/>
            <shape type="obj"><string name="filename" value="meshes/$mesh"/></shape>
            <texture type="bitmap"><string name="filename" value="/abs/t.png"/></texture>
        </scene>"#;
        let f = referenced_files(xml, Path::new("/s"), &[]);
        assert_eq!(
            f,
            vec![
                Path::new("/s/common.xml").to_path_buf(),
                Path::new("/s/meshes/a.obj").to_path_buf(),
                Path::new("/abs/t.png").to_path_buf()
            ]
        );
        let f = referenced_files(xml, Path::new("/s"), &[("mesh".into(), "b.ply".into())]);
        assert_eq!(f[1], Path::new("/s/meshes/b.ply"));
    }
}
