//! Entry points of the fuzz targets (`fuzz/`, `cargo fuzz`), shared with the
//! regression test that replays every input the fuzzers found
//! (`tests/fuzz_regressions.rs`), so both run exactly the same code. Each
//! takes arbitrary input and must return (an `Err` inside is fine) without a
//! panic, an abort or a hang.

use std::path::Path;

use crate::film::input::{decode_image, InputFormat};
use crate::scene::mesh_io::{parse_obj, parse_ply};
use crate::scene::serialized::parse_serialized;
use crate::scene::xml::load_scene_str;

/// The directory relative file names in fuzzed scenes resolve against: the
/// crate's `scenes/`, so the seeds' meshes load.
fn scenes_dir() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes"))
}

/// The scene reader on a whole document.
pub fn xml(text: &str) {
    if let Ok(scene) = load_scene_str(text, scenes_dir(), &[]) {
        let _ = scene.bounds();
    }
}

/// Escape `s` for an XML attribute value.
fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('"', "&quot;")
}

/// The value parsers: `text` as the value of every kind of property.
pub fn value(text: &str) {
    let v = escape(text);
    let docs = [
        format!(r#"<bsdf type="diffuse"><rgb name="reflectance" value="{v}"/></bsdf>"#),
        format!(r#"<bsdf type="diffuse"><spectrum name="reflectance" value="{v}"/></bsdf>"#),
        format!(r#"<bsdf type="dielectric"><float name="int_ior" value="{v}"/></bsdf>"#),
        format!(r#"<integrator type="path"><integer name="max_depth" value="{v}"/></integrator>"#),
        format!(
            r#"<shape type="sphere"><point name="center" value="{v}"/><boolean name="flip_normals" value="{v}"/></shape>"#
        ),
        format!(
            r#"<shape type="sphere"><transform name="to_world"><matrix value="{v}"/></transform></shape>"#
        ),
        format!(
            r#"<shape type="sphere"><transform name="to_world"><rotate value="{v}" angle="{v}"/><scale value="{v}"/></transform></shape>"#
        ),
        format!(
            r#"<sensor type="perspective"><float name="fov" value="{v}"/><transform name="to_world"><lookat origin="{v}" target="0 0 0" up="{v}"/></transform></sensor>"#
        ),
        format!(
            r#"<emitter type="point"><point name="position" x="{v}" y="1" z="{v}"/><rgb name="intensity" value="{v}"/></emitter>"#
        ),
        format!(
            r#"<default name="d" value="{v}"/><shape type="sphere"><float name="radius" value="$d"/></shape>"#
        ),
    ];
    for body in docs {
        xml(&format!(r#"<scene version="3.0.0">{body}</scene>"#));
    }
}

/// The OBJ reader.
pub fn obj(bytes: &[u8]) {
    let _ = parse_obj(bytes, Path::new("fuzz.obj"), false);
}

/// The PLY reader.
pub fn ply(bytes: &[u8]) {
    let _ = parse_ply(bytes, Path::new("fuzz.ply"));
}

/// The Mitsuba `serialized` reader: the first byte picks the shape index
/// (0 to 3, or -1 for one past the dictionary's end), the rest is the file.
pub fn serialized(bytes: &[u8]) {
    if let Some((&k, file)) = bytes.split_first() {
        let index = if k == 0xff { -1 } else { i64::from(k % 4) };
        let _ = parse_serialized(file, Path::new("fuzz.serialized"), index);
    }
}

/// The image readers: the bytes as OpenEXR, PNG, Radiance HDR and PFM.
pub fn image(bytes: &[u8]) {
    for f in [
        InputFormat::Exr,
        InputFormat::Png,
        InputFormat::Hdr,
        InputFormat::Pfm,
    ] {
        let _ = decode_image(bytes, f);
    }
}
