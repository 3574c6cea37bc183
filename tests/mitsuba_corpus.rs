//! The public-scene corpus (`tests/mitsuba_corpus/`, sources in its
//! `SOURCES.md`): Mitsuba 3 scene files written outside this project load
//! unmodified through the library, and each renders a small window at low
//! spp without error; `caustica info` on them prints a summary of a few
//! lines, never a texture's or mesh's contents.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use caustica::scene::{load_scene, Crop, Emitter};

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/mitsuba_corpus/mitsuba-data")
}

/// The scene files of the corpus, one a line in `SCENES.txt` (relative to
/// `mitsuba-data/`), each followed by the `-D name=value` overrides it is
/// loaded with, if any (as `caustica -D` takes them).
fn scene_list() -> Vec<(PathBuf, Vec<(String, String)>)> {
    let list = std::fs::read_to_string(corpus().parent().unwrap().join("SCENES.txt")).unwrap();
    list.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|l| {
            let mut parts = l.split(" -D ");
            let path = corpus().join(parts.next().unwrap().trim());
            let defines = parts
                .map(|d| {
                    let (k, v) = d.trim().split_once('=').expect("-D name=value");
                    (k.to_string(), v.to_string())
                })
                .collect();
            (path, defines)
        })
        .collect()
}

fn scenes() -> Vec<PathBuf> {
    scene_list().into_iter().map(|(p, _)| p).collect()
}

#[test]
fn corpus_has_at_least_ten_public_scenes() {
    let s = scenes();
    assert!(s.len() >= 10, "{} scenes", s.len());
    for p in &s {
        assert!(p.is_file(), "{} is listed but missing", p.display());
    }
}

#[test]
fn every_corpus_scene_loads_and_renders_a_small_window() {
    let mut failures = Vec::new();
    for (path, defines) in scene_list() {
        let mut scene = match load_scene(&path, &defines) {
            Ok(s) => s,
            Err(e) => {
                failures.push(format!("{}: load: {e}", path.display()));
                continue;
            }
        };
        assert!(
            !scene.shapes.is_empty() || !scene.emitters.is_empty(),
            "{}",
            path.display()
        );
        // A 12 x 12 window in the middle of the film (the camera still sees
        // the whole film's view), 2 spp.
        let (w, h) = (scene.film.width, scene.film.height);
        let (cw, ch) = (w.min(12), h.min(12));
        let (ox, oy, fw, fh) = match scene.film.crop {
            Some(c) => (c.offset_x, c.offset_y, c.full_width, c.full_height),
            None => (0, 0, w, h),
        };
        scene.film.crop = Some(Crop {
            full_width: fw,
            full_height: fh,
            offset_x: ox + (w - cw) / 2,
            offset_y: oy + (h - ch) / 2,
        });
        scene.film.width = cw;
        scene.film.height = ch;
        let backend = common::backends()[0];
        let run = common::render_run(&scene, backend, 2, 7);
        let px = &run.img.pixels;
        assert_eq!(px.len(), (cw * ch) as usize, "{}", path.display());
        let finite = px.iter().flatten().all(|v| v.is_finite() && *v >= 0.0);
        if !finite {
            failures.push(format!("{}: non-finite or negative pixel", path.display()));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn info_on_an_envmap_scene_is_a_short_summary() {
    // bsdf_conductor_gold.xml lights Mitsuba's material-preview object with
    // the 1024 x 512 museum.exr environment: the old `info` printed every
    // texel (5 MB).
    let path = corpus().join("docs/scenes/bsdf_conductor_gold.xml");
    let scene = load_scene(&path, &[]).unwrap();
    assert!(scene
        .emitters
        .iter()
        .any(|e| matches!(e, Emitter::Envmap { .. })));
    let out = Command::new(env!("CARGO_BIN_EXE_caustica"))
        .arg("info")
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    // A summary is a screenful: 4 KB is 50 full lines.
    assert!(
        text.len() < 4096,
        "{} bytes:\n{}",
        text.len(),
        &text[..text.len().min(2000)]
    );
    for want in [
        "shapes",
        "triangles",
        "emitters",
        "envmap",
        "bsdfs",
        "textures",
        "bounds",
        "memory",
        "integrator",
        "builds",
    ] {
        assert!(text.contains(want), "no '{want}' in:\n{text}");
    }
}
