//! `caustica filter` and `caustica render --filter` end to end: every method
//! runs from the command line, the energy-preserving ones keep the total of
//! the file they read, and bad input ends in a clear error with a non-zero
//! exit, never a panic and never a partial file.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use caustica::film::{read_image, write_image, Image};
use caustica::filter::{energy, Method};

mod common;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_caustica"))
}

fn tmpdir(name: &str) -> common::TempDir {
    common::TempDir::new("filter", name)
}

/// A 24x20 noisy image with three fireflies, and flat AOVs of its size.
fn write_inputs(d: &Path) -> [PathBuf; 4] {
    let (w, h) = (24u32, 20u32);
    let mut img = Image::new(w, h);
    for (i, p) in img.pixels.iter_mut().enumerate() {
        let n = ((i * 7919) % 101) as f32 / 100.0;
        *p = [0.2 + 0.3 * n, 0.3 + 0.2 * n, 0.1 + 0.1 * n];
    }
    for i in [0, 77, 300] {
        img.pixels[i] = [60.0, 40.0, 20.0];
    }
    let flat = |v: [f32; 3]| Image {
        width: w,
        height: h,
        pixels: vec![v; (w * h) as usize],
    };
    let paths = ["in.exr", "albedo.exr", "normal.exr", "depth.exr"].map(|n| d.join(n));
    write_image(&img, &paths[0], 0.0).unwrap();
    write_image(&flat([0.5, 0.5, 0.5]), &paths[1], 0.0).unwrap();
    write_image(&flat([0.0, 0.0, 1.0]), &paths[2], 0.0).unwrap();
    write_image(&flat([3.0; 3]), &paths[3], 0.0).unwrap();
    paths
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn fails_cleanly(args: &[&str], expect: &[&str]) {
    let o = run(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{args:?} should fail");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    for e in expect {
        assert!(err.contains(e), "{args:?}: expected '{e}' in: {err}");
    }
}

#[test]
fn every_method_runs_and_the_energy_preserving_ones_keep_the_total() {
    let d = tmpdir("methods");
    let [input, albedo, normal, depth] = write_inputs(&d);
    let e0 = energy(&read_image(&input).unwrap());
    for m in Method::ALL {
        let out = d.join(format!("out-{}.exr", m.name()));
        let o = run(&[
            "filter",
            s(&input),
            "-o",
            s(&out),
            "--method",
            m.name(),
            "--albedo",
            s(&albedo),
            "--normal",
            s(&normal),
            "--depth",
            s(&depth),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{}: {err}", m.name());
        assert!(err.contains("filtered with"), "{err}");
        let img = read_image(&out).unwrap();
        assert_eq!((img.width, img.height), (24, 20));
        if m.preserves_energy() {
            // 1e-6 relative: f64 sums with weights normalised per source
            // pixel, one f32 rounding per output pixel (see src/filter).
            let e1 = energy(&img);
            for c in 0..3 {
                let rel = ((e1[c] - e0[c]) / e0[c]).abs();
                assert!(rel < 1e-6, "{}: channel {c} energy off by {rel}", m.name());
            }
        }
    }
    // PNG output works too; no temporary file is left anywhere.
    let png = d.join("out.png");
    let o = run(&["filter", s(&input), "-o", s(&png), "--method", "median"]);
    assert!(o.status.success());
    assert!(std::fs::read_dir(&d).unwrap().all(|e| !e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .contains(".tmp-")));
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn bad_input_exits_nonzero_with_a_clear_message() {
    let d = tmpdir("bad");
    let [input, albedo, normal, depth] = write_inputs(&d);
    let small = d.join("small.exr");
    write_image(&Image::new(8, 8), &small, 0.0).unwrap();
    let out = d.join("never.exr");
    let o = s(&out);
    fails_cleanly(
        &["filter", s(&input), "-o", o, "--method", "gaussian"],
        &["unknown filter method 'gaussian'", "bilateral"],
    );
    fails_cleanly(
        &[
            "filter",
            "no/such/image.exr",
            "-o",
            o,
            "--method",
            "lowpass",
        ],
        &["no/such/image.exr"],
    );
    fails_cleanly(
        &["filter", s(&input), "-o", o, "--method", "bilateral"],
        &["--albedo", "--normal", "--depth"],
    );
    fails_cleanly(
        &[
            "filter",
            s(&input),
            "-o",
            o,
            "--method",
            "bilateral",
            "--albedo",
            s(&albedo),
        ],
        &["all three"],
    );
    fails_cleanly(
        &[
            "filter",
            s(&input),
            "-o",
            o,
            "--method",
            "bilateral",
            "--albedo",
            s(&albedo),
            "--normal",
            s(&small),
            "--depth",
            s(&depth),
        ],
        &["small.exr", "8x8", "24x20"],
    );
    fails_cleanly(
        &[
            "filter",
            s(&input),
            "-o",
            o,
            "--method",
            "diffusion",
            "--albedo",
            s(&albedo),
            "--normal",
            s(&normal),
            "--depth",
            "missing-depth.exr",
        ],
        &["missing-depth.exr"],
    );
    fails_cleanly(
        &["filter", s(&input), "-o", "x.jpg", "--method", "median"],
        &[".exr or .png"],
    );
    // An image that is not an image.
    let junk = d.join("junk.exr");
    std::fs::write(&junk, b"not an exr").unwrap();
    fails_cleanly(
        &["filter", s(&junk), "-o", o, "--method", "median"],
        &["junk.exr"],
    );
    fails_cleanly(
        &[
            "render",
            "scenes/cornell-box.xml",
            "--filter",
            "blur",
            "-o",
            o,
        ],
        &["unknown filter method 'blur'"],
    );
    assert!(!out.exists(), "a failing command wrote its output");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn render_filters_the_image_and_computes_the_guide_itself() {
    // The bilateral filter needs the AOVs: render computes them but writes
    // only those asked for (here depth).
    let d = tmpdir("render");
    let out = d.join("cb.exr");
    let o = run(&[
        "render",
        "scenes/cornell-box.xml",
        "-D",
        "res=32",
        "--spp",
        "2",
        "--threads",
        "2",
        "--filter",
        "bilateral",
        "--aov",
        "depth",
        "-o",
        s(&out),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("filtered with bilateral"), "{err}");
    let mut names: Vec<String> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["cb.depth.exr", "cb.exr"]);
    let img = read_image(&out).unwrap();
    assert!(img.mean()[0] > 0.0);
    std::fs::remove_dir_all(&d).ok();
}
