//! SIGINT and SIGTERM in every phase (issue 10, deliverable 2): the binary
//! is started, signalled during the photon pass, the irradiance-cache fill,
//! the render and `converge`, and must exit within [`PROMPT`] with
//! 128 + the signal's number, saying so; with no completed pass it writes
//! nothing and an existing output file is left as it was, with completed
//! passes it writes their image.

#![cfg(unix)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// How soon an interrupted run must have exited, on an idle machine. The
/// loops poll the flag at least every few milliseconds of work; a second
/// leaves room for the writing of the image. Both this bound and the delay
/// before the signal are CPU work, so each is scaled by the load stretch the
/// child's own run measured (`common::Stretch`, as `tests/budgets.rs` scales
/// its slack): on a loaded machine the child reaches the phase a test aims
/// at later, and finishes its last poll interval later.
const PROMPT: Duration = Duration::from_secs(2);

mod common;

fn dir(name: &str) -> common::TempDir {
    common::TempDir::new("signals", name)
}

fn cornell() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.xml")
}

fn spawn(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_caustica"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Let `child` run `after` times the load stretch measured so far (the
/// phase a test aims at comes that much later on a loaded machine), send
/// `sig`, and return (exit code, stderr, seconds from the signal to the
/// exit, the stretch over the whole run).
fn interrupt(mut child: Child, after: Duration, sig: &str) -> (i32, String, f64, f64) {
    let mut stretch = common::Stretch::new(child.id());
    let start = Instant::now();
    loop {
        stretch.sample();
        if start.elapsed().as_secs_f64() >= after.as_secs_f64() * stretch.value() {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "the run's stretch {:.1} keeps the signal from being sent",
            stretch.value()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(
        child.try_wait().unwrap().is_none(),
        "the run ended before the signal was sent"
    );
    let t = Instant::now();
    let ok = Command::new("kill")
        .arg(format!("-{sig}"))
        .arg(child.id().to_string())
        .status()
        .unwrap();
    assert!(ok.success());
    loop {
        if let Some(_status) = child.try_wait().unwrap() {
            break;
        }
        stretch.sample();
        if t.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("no exit 60 s after {sig}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let secs = t.elapsed().as_secs_f64();
    let out = child.wait_with_output().unwrap();
    let code = out.status.code().expect("exited, not killed");
    (
        code,
        String::from_utf8_lossy(&out.stderr).into_owned(),
        secs,
        stretch.value(),
    )
}

fn prompt(secs: f64, stretch: f64, what: &str) {
    assert!(
        secs < PROMPT.as_secs_f64() * stretch.max(1.0),
        "{what}: exit took {secs:.2} s after the signal (stretch {stretch:.2})"
    );
}

#[test]
fn sigint_in_the_photon_pass_writes_nothing_and_keeps_the_old_file() {
    let d = dir("photons");
    let out = d.join("keep.exr");
    std::fs::write(&out, b"the previous render").unwrap();
    let scene = cornell();
    let child = spawn(&[
        "render",
        scene.to_str().unwrap(),
        "--integrator",
        "photonmapper",
        "-P",
        "global_photons=50000000",
        "-o",
        out.to_str().unwrap(),
    ]);
    let (code, err, secs, stretch) = interrupt(child, Duration::from_millis(1500), "INT");
    prompt(secs, stretch, "photon pass");
    assert_eq!(code, 130, "{err}");
    assert!(
        err.contains("interrupted by SIGINT during the preprocess"),
        "{err}"
    );
    assert!(
        err.contains("nothing written") && err.contains("left as it was"),
        "{err}"
    );
    assert_eq!(std::fs::read(&out).unwrap(), b"the previous render");
    // No temporary file left beside it.
    assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1);
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn sigterm_in_the_cache_fill_writes_nothing() {
    let d = dir("fill");
    let out = d.join("keep.exr");
    std::fs::write(&out, b"the previous render").unwrap();
    let scene = cornell();
    // A few photons (a fast photon pass), then the fill of a 768^2 film:
    // 3 million positions, far more than 1.5 s of work.
    let child = spawn(&[
        "render",
        scene.to_str().unwrap(),
        "-D",
        "res=768",
        "--integrator",
        "irrcache",
        "-P",
        "inner.global_photons=2000",
        "-P",
        "inner.caustic_photons=0",
        "-o",
        out.to_str().unwrap(),
    ]);
    // Late enough to be past the ordering of the fill's positions (a sort).
    let (code, err, secs, stretch) = interrupt(child, Duration::from_millis(3000), "TERM");
    prompt(secs, stretch, "cache fill");
    assert_eq!(code, 143, "{err}");
    assert!(
        err.contains("interrupted by SIGTERM during the preprocess"),
        "{err}"
    );
    assert_eq!(std::fs::read(&out).unwrap(), b"the previous render");
    std::fs::remove_dir_all(&d).ok();
}

/// SIGTERM and SIGINT (Ctrl-C) mid-render: the image of the completed
/// passes is written, replacing the old file.
#[test]
fn sigterm_and_sigint_while_rendering_write_the_completed_passes() {
    for (sig, name, code_expected) in [("TERM", "SIGTERM", 143), ("INT", "SIGINT", 130)] {
        let d = dir(&format!("render-{sig}"));
        let out = d.join("img.exr");
        std::fs::write(&out, b"the previous render").unwrap();
        let scene = cornell();
        let child = spawn(&[
            "render",
            scene.to_str().unwrap(),
            "-D",
            "res=32",
            "--integrator",
            "path",
            "--spp",
            "1000000",
            "-o",
            out.to_str().unwrap(),
        ]);
        let (code, err, secs, stretch) = interrupt(child, Duration::from_millis(1500), sig);
        prompt(secs, stretch, "render");
        assert_eq!(code, code_expected, "{err}");
        assert!(
            err.contains(&format!("interrupted by {name}: wrote")),
            "{err}"
        );
        let img = caustica::film::read_image(&out).unwrap();
        assert_eq!((img.width, img.height), (32, 32));
        assert!(img.mean()[0] > 0.0, "the completed passes are in the image");
        std::fs::remove_dir_all(&d).ok();
    }
}

#[test]
fn sigint_before_the_first_pass_completes_keeps_the_old_file() {
    let d = dir("first");
    let out = d.join("keep.exr");
    std::fs::write(&out, b"the previous render").unwrap();
    let scene = cornell();
    // One sample per pixel of a 3072^2 path-traced film takes several
    // seconds: the signal lands in the first pass (or in the build before
    // it, which ends the same way).
    let child = spawn(&[
        "render",
        scene.to_str().unwrap(),
        "-D",
        "res=3072",
        "--integrator",
        "path",
        "-o",
        out.to_str().unwrap(),
    ]);
    let (code, err, secs, stretch) = interrupt(child, Duration::from_millis(1000), "INT");
    prompt(secs, stretch, "first pass");
    assert_eq!(code, 130, "{err}");
    assert!(err.contains("nothing written"), "{err}");
    assert_eq!(std::fs::read(&out).unwrap(), b"the previous render");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn sigint_stops_converge() {
    let d = dir("converge");
    let scene = cornell();
    let child = spawn(&[
        "converge",
        scene.to_str().unwrap(),
        "-D",
        "res=16",
        "--methods",
        "path",
        "--budget",
        "30",
        "--reference-budget",
        "60",
        "-q",
        "-o",
        d.join("out").to_str().unwrap(),
    ]);
    let (code, err, secs, stretch) = interrupt(child, Duration::from_millis(1500), "INT");
    prompt(secs, stretch, "converge");
    assert_eq!(code, 130, "{err}");
    assert!(err.contains("interrupted by SIGINT"), "{err}");
    assert!(!d.join("out/converge.csv").exists());
    std::fs::remove_dir_all(&d).ok();
}
