//! `caustica info SCENE`: a summary of a loaded scene (what it holds, where,
//! how much memory it takes, what the integrator will build), never the
//! contents of its meshes or textures (an `envmap` is a few numbers here, not
//! its pixels), so the output stays a screenful for any scene.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use caustica::accel;
use caustica::integrators;
use caustica::memory::human;
use caustica::scene::texture::Texture;
use caustica::scene::{Emitter, Geometry, IntegratorSpec, Scene, Value};

use crate::cli::{out, outln};
use crate::SceneArgs;

/// `caustica info`.
pub fn run(args: &SceneArgs) -> Result<(), String> {
    let defines = super::parse_defines(&args.defines)?;
    let load_start = std::time::Instant::now();
    let (scene, textures) = caustica::scene::xml::load_scene_with_textures(&args.scene, &defines)
        .map_err(|e| e.to_string())?;
    accel::check_point("the camera", scene.camera.to_world.w_axis.truncate())
        .map_err(|e| format!("{}: {e}", args.scene.display()))?;
    // The integrator is made as `render` would make it, so info refuses what
    // render refuses.
    integrators::create(&scene.integrator)?;
    // And the sampler, for the same reason (seed and spp do not matter here).
    caustica::sampling::setup_from_spec(&scene.sampler, 0, scene.sampler.sample_count)?;
    let load_time = load_start.elapsed().as_secs_f64();
    out!("{}", summary(&args.scene, &scene, &textures));
    outln!("load       {load_time:.2} s (XML, meshes, images, BSDF tables)");
    Ok(())
}

/// Most emitters listed one per line; the rest are counted by kind.
const MAX_LISTED: usize = 16;

/// A `fmt::Write` that keeps the first `cap` bytes and then refuses more, so
/// a derived `Debug` of a large value stops formatting at once.
struct Head {
    text: String,
    cap: usize,
}

impl std::fmt::Write for Head {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        let room = self.cap.saturating_sub(self.text.len());
        if s.len() > room {
            let mut end = room;
            while !s.is_char_boundary(end) {
                end -= 1;
            }
            self.text.push_str(&s[..end]);
            return Err(std::fmt::Error);
        }
        self.text.push_str(s);
        Ok(())
    }
}

/// The variant name of a derived `Debug` (`Diffuse(...)` -> `Diffuse`),
/// formatting at most 64 bytes of it.
fn variant(v: &impl std::fmt::Debug) -> String {
    let mut h = Head {
        text: String::new(),
        cap: 64,
    };
    let _ = write!(h, "{v:?}");
    h.text
        .split(|c: char| !c.is_alphanumeric() && c != '_')
        .next()
        .unwrap_or("")
        .to_string()
}

fn rgb(v: glam::Vec3) -> String {
    format!("({:.4}, {:.4}, {:.4})", v.x, v.y, v.z)
}

/// Bytes the loaded geometry holds (positions, normals, uvs, indices; an
/// SDF grid's samples and voxel records).
fn geometry_bytes(g: &Geometry) -> u64 {
    match g {
        Geometry::Mesh(m) => {
            (m.positions.len() * 12
                + m.normals.as_ref().map_or(0, |n| n.len() * 12)
                + m.uvs.as_ref().map_or(0, |u| u.len() * 8)
                + m.indices.len() * 12) as u64
        }
        Geometry::SdfGrid(sg) => sg.bytes() as u64,
        // An instance shares its mesh (counted once, below).
        _ => std::mem::size_of::<Geometry>() as u64,
    }
}

fn describe_emitter(e: &Emitter, scene: &Scene) -> String {
    match e {
        Emitter::Area {
            shape,
            radiance,
            texture,
        } => format!(
            "area on shape [{shape}] '{}', radiance {}{}",
            scene.shapes.get(*shape).map_or("?", |s| s.name.as_str()),
            rgb(*radiance),
            if texture.is_some() { " x texture" } else { "" }
        ),
        Emitter::Point {
            position,
            intensity,
        } => format!("point at {}, intensity {}", rgb(*position), rgb(*intensity)),
        Emitter::Constant { radiance } => format!("constant, radiance {}", rgb(*radiance)),
        Emitter::Spot {
            to_world,
            intensity,
            cutoff_angle,
            beam_width,
            texture,
        } => format!(
            "spot at {}, intensity {}, cutoff {:.2} deg, beam {:.2} deg{}",
            rgb(to_world.w_axis.truncate()),
            rgb(*intensity),
            cutoff_angle.to_degrees(),
            beam_width.to_degrees(),
            if texture.is_some() { ", textured" } else { "" }
        ),
        Emitter::Projector(p) => format!(
            "projector at {}, scale {}, fov {:.2} x {:.2} deg{}",
            rgb(p.position()),
            p.scale,
            2.0 * p.tan_half.x.atan().to_degrees(),
            2.0 * p.tan_half.y.atan().to_degrees(),
            if p.irradiance.constant().is_some() {
                ""
            } else {
                ", textured"
            }
        ),
        Emitter::Directional {
            direction,
            irradiance,
        } => format!(
            "directional along {}, irradiance {}",
            rgb(*direction),
            rgb(*irradiance)
        ),
        Emitter::Envmap { image, scale, .. } => format!(
            "envmap {} x {} texels, scale {scale}",
            image.width, image.height
        ),
        #[allow(unreachable_patterns)]
        other => variant(other),
    }
}

fn value(v: &Value) -> String {
    match v {
        Value::Integer(i) => i.to_string(),
        Value::Float(f) => f.to_string(),
        Value::Boolean(b) => b.to_string(),
        Value::String(s) => format!("\"{}\"", s.chars().take(60).collect::<String>()),
        Value::Rgb(c) | Value::Point(c) | Value::Vector(c) => rgb(*c),
    }
}

fn integer(spec: &IntegratorSpec, name: &str, default: i64) -> i64 {
    match spec.props.values.get(name) {
        Some(Value::Integer(i)) => *i,
        _ => default,
    }
}

/// What the integrator builds before the first pixel, beyond the ray
/// acceleration structure every integrator uses.
fn builds(spec: &IntegratorSpec) -> String {
    match spec.kind.as_str() {
        "photonmapper" => format!(
            "photon maps before the first pixel: global {} photons, caustic {} photons (kd-trees)",
            integer(spec, "global_photons", 200_000),
            integer(spec, "caustic_photons", 50_000)
        ),
        "sppm" => "a photon pass and its hit-point grid every iteration".into(),
        "irrcache" => format!(
            "an irradiance cache filled before the first pixel, around the nested '{}'",
            spec.nested.as_ref().map_or("path", |n| n.kind.as_str())
        ),
        "moment" | "aov" => format!(
            "extra film channels{}",
            spec.nested.as_ref().map_or(String::new(), |n| format!(
                ", around the nested '{}'",
                n.kind
            ))
        ),
        _ => "nothing before the first pixel".into(),
    }
}

/// The summary `caustica info` prints, as lines.
pub fn summary(path: &Path, scene: &Scene, textures: &[Texture]) -> String {
    let mut o = String::new();
    let b = scene.bounds();
    let _ = writeln!(o, "scene      {}", path.display());
    let _ = writeln!(
        o,
        "film       {} x {}, rfilter {:?}",
        scene.film.width, scene.film.height, scene.film.rfilter
    );
    let _ = writeln!(
        o,
        "sampler    {} ({} spp)",
        scene.sampler.kind, scene.sampler.sample_count
    );

    // Shapes by kind, with primitive counts and memory.
    let mut kinds: BTreeMap<&str, (usize, usize)> = BTreeMap::new();
    let mut geo_bytes = 0u64;
    let mut shared: Vec<*const Geometry> = Vec::new();
    for s in &scene.shapes {
        let k = match &s.geometry {
            Geometry::Mesh(_) => "mesh",
            Geometry::Sphere { .. } => "sphere",
            Geometry::Cylinder(_) => "cylinder",
            Geometry::Curves(_) => "curves",
            Geometry::SdfGrid(_) => "sdfgrid",
            Geometry::Instance(inst) => {
                let p: *const Geometry = &*inst.child;
                if !shared.contains(&p) {
                    shared.push(p);
                    geo_bytes += geometry_bytes(&inst.child);
                }
                "instance"
            }
        };
        let e = kinds.entry(k).or_default();
        e.0 += 1;
        e.1 += s.geometry.primitive_count();
        geo_bytes += geometry_bytes(&s.geometry);
    }
    let _ = writeln!(
        o,
        "shapes     {} ({} triangles){}",
        scene.shapes.len(),
        scene.triangle_count(),
        if kinds.is_empty() {
            String::new()
        } else {
            format!(
                ": {}",
                kinds
                    .iter()
                    .map(|(k, (n, p))| format!("{n} {k} ({p} primitives)"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        }
    );
    let flipped = scene.shapes.iter().filter(|s| s.flip_normals).count();
    if flipped > 0 {
        let _ = writeln!(o, "           {flipped} with flip_normals");
    }
    if b.is_empty() {
        let _ = writeln!(o, "bounds     (empty)");
    } else {
        let _ = writeln!(o, "bounds     {} .. {}", rgb(b.min), rgb(b.max));
    }

    let _ = writeln!(o, "emitters   {}", scene.emitters.len());
    let mut env_bytes = 0u64;
    for (i, e) in scene.emitters.iter().enumerate() {
        if let Emitter::Envmap { image, .. } = e {
            env_bytes += image.pixels.len() as u64 * 12;
        }
        if i < MAX_LISTED {
            let _ = writeln!(o, "  [{i}] {}", describe_emitter(e, scene));
        }
    }
    if scene.emitters.len() > MAX_LISTED {
        let mut rest: BTreeMap<String, usize> = BTreeMap::new();
        for e in &scene.emitters[MAX_LISTED..] {
            *rest.entry(variant(e)).or_default() += 1;
        }
        let _ = writeln!(
            o,
            "  ... and {} more: {}",
            scene.emitters.len() - MAX_LISTED,
            rest.iter()
                .map(|(k, n)| format!("{n} {k}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }

    let mut bsdf_kinds: BTreeMap<String, usize> = BTreeMap::new();
    for bs in &scene.bsdfs {
        *bsdf_kinds.entry(variant(bs)).or_default() += 1;
    }
    let _ = writeln!(
        o,
        "bsdfs      {}{}",
        scene.bsdfs.len(),
        if bsdf_kinds.is_empty() {
            String::new()
        } else {
            format!(
                ": {}",
                bsdf_kinds
                    .iter()
                    .map(|(k, n)| format!("{n} {k}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        }
    );

    let mut tex_bytes = 0u64;
    let mut bitmaps = Vec::new();
    let mut checkers = 0;
    let mut attrs: Vec<String> = Vec::new();
    for t in textures {
        match t {
            Texture::Bitmap(bm) => {
                tex_bytes += bm.texels.len() as u64 * 12;
                bitmaps.push(format!(
                    "{} ({} x {})",
                    bm.name.chars().take(60).collect::<String>(),
                    bm.width,
                    bm.height
                ));
            }
            Texture::Checkerboard(_) => checkers += 1,
            Texture::Volume(g) => {
                tex_bytes += g.data.len() as u64 * 4;
                bitmaps.push(format!(
                    "volume grid ({} x {} x {})",
                    g.res[0], g.res[1], g.res[2]
                ));
            }
            Texture::MeshAttribute(m) => attrs.push(m.name.clone()),
            Texture::Constant(_) => {}
        }
    }
    let _ = writeln!(
        o,
        "textures   {} ({} bitmap, {checkers} checkerboard, {} mesh_attribute)",
        textures.len(),
        bitmaps.len(),
        attrs.len()
    );
    for a in attrs.iter().take(MAX_LISTED) {
        let _ = writeln!(o, "  mesh_attribute {a}");
    }
    for (i, bm) in bitmaps.iter().enumerate().take(MAX_LISTED) {
        let _ = writeln!(o, "  [{i}] bitmap {bm}");
    }
    if bitmaps.len() > MAX_LISTED {
        let _ = writeln!(o, "  ... and {} more bitmaps", bitmaps.len() - MAX_LISTED);
    }

    let media = &scene.media.media;
    if !media.is_empty() {
        let names: Vec<&str> = media
            .iter()
            .take(MAX_LISTED)
            .map(|m| m.name.as_str())
            .collect();
        let _ = writeln!(
            o,
            "media      {}: {}{}",
            media.len(),
            names.join(", "),
            if scene.media.camera.is_some() {
                "; the sensor sits in one"
            } else {
                ""
            }
        );
    }

    let spec = &scene.integrator;
    let params: Vec<String> = spec
        .props
        .values
        .iter()
        .take(MAX_LISTED)
        .map(|(k, v)| format!("{k}={}", value(v)))
        .collect();
    let _ = writeln!(
        o,
        "integrator {}{}",
        spec.kind,
        if params.is_empty() {
            String::new()
        } else {
            format!(" ({})", params.join(", "))
        }
    );
    if let Some(n) = &spec.nested {
        let _ = writeln!(o, "  nested   {}", n.kind);
    }
    let _ = writeln!(o, "  builds   {}", builds(spec));

    let _ = writeln!(
        o,
        "memory     scene {} (geometry {}, textures {}, environment {}); \
         film {} at {} x {}; acceleration structure and integrator data come on top",
        human(geo_bytes + tex_bytes + env_bytes),
        human(geo_bytes),
        human(tex_bytes),
        human(env_bytes),
        human(scene.film.width as u64 * scene.film.height as u64 * 81),
        scene.film.width,
        scene.film.height
    );
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn head_stops_a_large_debug_at_its_cap() {
        let big = vec![1.5f32; 1_000_000];
        let mut h = Head {
            text: String::new(),
            cap: 64,
        };
        assert!(write!(h, "{big:?}").is_err());
        assert_eq!(h.text.len(), 64);
        assert_eq!(variant(&Some(big)), "Some");
    }
}
