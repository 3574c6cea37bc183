//! The sampler, adaptive, time-budget and AOV flags of `caustica render`, and
//! `caustica compare`, end to end through the binary.

use std::path::Path;
use std::process::{Command, Output};

mod common;
use common::TempDir;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_caustica"))
}

/// This file's scratch directories (`common::TempDir`, prefix "rc").
fn tmp(name: &str) -> TempDir {
    TempDir::new("rc", name)
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().unwrap()
}

fn ok(args: &[&str]) -> String {
    let o = run(args);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{args:?} failed: {err}");
    err + &String::from_utf8_lossy(&o.stdout)
}

fn fails(args: &[&str], expect: &str) {
    let o = run(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{args:?} should fail");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    assert!(
        err.contains(expect),
        "{args:?}: expected '{expect}' in: {err}"
    );
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A small scene (the Cornell box at 48 x 48) so the renders are quick.
const SCENE: [&str; 7] = [
    "scenes/cornell-box.xml",
    "-D",
    "res=48",
    "--threads",
    "2",
    "--accel",
    "bvh",
];

fn render(extra: &[&str], out: &Path) -> String {
    let mut a: Vec<&str> = vec!["render"];
    a.extend(SCENE);
    a.extend(extra);
    a.extend(["-o", s(out)]);
    ok(&a)
}

#[test]
fn every_sampler_renders_and_non_squares_are_rounded_with_a_warning() {
    let d = tmp("samplers");
    for name in [
        "independent",
        "stratified",
        "lhs",
        "multijitter",
        "orthogonal",
        "halton",
        "sobol",
        "ldsampler",
    ] {
        let out = d.join(format!("{name}.exr"));
        let log = render(&["--sampler", name, "--spp", "4"], &out);
        assert!(log.contains(&format!("at 4 spp ({name} sampler)")), "{log}");
        let img = caustica::film::read_image(&out).unwrap();
        assert!(img.mean()[0] > 0.0);
    }
    let log = render(&["--sampler", "stratified", "--spp", "5"], &d.join("s.exr"));
    assert!(
        log.contains("rounded up to 9") && log.contains("at 9 spp"),
        "{log}"
    );
    let mut a = vec!["render"];
    a.extend(SCENE);
    a.extend(["--sampler", "pmj02bn", "-o", "never.exr"]);
    fails(
        &a,
        "unknown sampler 'pmj02bn'; this build has: independent, stratified",
    );
}

#[test]
fn adaptive_time_and_aov_flags() {
    let d = tmp("flags");
    let out = d.join("cb.png");
    let log = render(
        &[
            "--spp",
            "64",
            "--adaptive",
            "0.05",
            "--aov",
            "albedo,depth",
            "--aov",
            "normal",
            "--aov",
            "spp",
        ],
        &out,
    );
    assert!(log.contains("adaptive: mean"), "{log}");
    for aov in ["albedo", "depth", "normal", "spp"] {
        let p = d.join(format!("cb.{aov}.exr"));
        let img = caustica::film::read_image(&p).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((img.width, img.height), (48, 48));
    }
    let spp = caustica::film::read_image(&d.join("cb.spp.exr")).unwrap();
    let max = spp.pixels.iter().map(|p| p[0]).fold(0.0, f32::max);
    let min = spp.pixels.iter().map(|p| p[0]).fold(f32::MAX, f32::min);
    assert!(
        min >= 4.0 && max <= 64.0 && min < max,
        "spp map {min}..{max}"
    );
    // Nothing else is left in the folder (no temporary files).
    assert_eq!(std::fs::read_dir(&d.0).unwrap().count(), 5);

    let log = render(&["--time", "0.3", "--sampler", "sobol"], &d.join("t.exr"));
    assert!(
        log.contains("time budget 0.30 s:") && log.contains("spp reached"),
        "{log}"
    );

    let bad = |flag: &str, v: &str, expect: &str| {
        let mut a = vec!["render"];
        a.extend(SCENE);
        a.extend([flag, v, "-o", "never.exr"]);
        fails(&a, expect);
    };
    bad("--time", "0", "--time must be a positive number");
    bad("--time", "nan", "--time must be a positive number");
    bad("--adaptive", "-1", "--adaptive must be a positive number");
    bad("--aov", "albedo,colour", "unknown AOV 'colour'");
    assert!(!Path::new("never.exr").exists());
}

#[test]
fn compare_images() {
    let d = tmp("compare");
    let a = d.join("a.exr");
    let b = d.join("b.exr");
    render(&["--spp", "2", "--seed", "1"], &a);
    render(&["--spp", "2", "--seed", "2"], &b);
    let same = ok(&["compare", s(&a), s(&a), "--json"]);
    let v: serde_json::Value = serde_json::from_str(same.trim()).unwrap();
    assert_eq!(v["rmse"], 0.0);
    assert!(v["psnr"].is_null(), "{v}");
    assert_eq!(v["nonfinite"], 0);
    assert_eq!(
        (v["width"].as_u64(), v["height"].as_u64()),
        (Some(48), Some(48))
    );
    let diff = ok(&[
        "compare",
        s(&a),
        s(&b),
        "--json",
        "-o",
        s(&d.join("err.png")),
    ]);
    let v: serde_json::Value = serde_json::from_str(diff.trim()).unwrap();
    for k in ["rmse", "relmse", "mae", "max_abs_error", "psnr"] {
        assert!(v[k].as_f64().unwrap() > 0.0, "{k}: {v}");
    }
    assert!(std::fs::metadata(d.join("err.png")).unwrap().len() > 100);
    let text = ok(&["compare", s(&a), s(&b), "-o", s(&d.join("err.exr"))]);
    assert!(text.contains("rmse") && text.contains("psnr"), "{text}");
    let err = caustica::film::read_image(&d.join("err.exr")).unwrap();
    assert_eq!(err.width, 48);

    // A different size, a missing file, a bad error-image name.
    let small = d.join("small.exr");
    caustica::film::write_image(&caustica::film::Image::new(3, 2), &small, 0.0).unwrap();
    fails(
        &["compare", s(&a), s(&small)],
        "the image is 48x48 but the reference is 3x2",
    );
    fails(&["compare", s(&a), s(&d.join("none.exr"))], "none.exr");
    fails(&["compare", s(&a), s(&b), "-o", "e.jpg"], ".exr or .png");
}

/// A reader that closes the pipe before `compare` prints (`caustica compare A
/// B | head -0`) ends it quietly with success; `println!` panicked there
/// ("failed printing to stdout: Broken pipe", exit 101). The read end is
/// closed right after the spawn, long before the child has read two images.
#[test]
fn compare_into_a_closed_pipe_is_quiet() {
    use std::process::Stdio;
    let d = tmp("pipe");
    let a = d.join("a.exr");
    caustica::film::write_image(&caustica::film::Image::new(4, 4), &a, 0.0).unwrap();
    for json in [false, true] {
        let mut args = vec!["compare", s(&a), s(&a)];
        if json {
            args.push("--json");
        }
        let mut child = bin()
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(o.status.success(), "{args:?}: {:?} {err}", o.status);
    }
}
