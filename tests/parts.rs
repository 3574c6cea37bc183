//! Renders in parts, their merge, resume and saved preprocessing, through
//! the `caustica` binary (issue 14; issue 10, resume).
//!
//! Exactness: a part's sums are f64 sums of the same samples the single
//! render takes, grouped by other passes, so they agree to f64 rounding
//! (~1e-16 relative); the f32 images then differ by at most one f32
//! rounding of the mean. The tolerance is 2^-23 (one f32 ulp, 1.2e-7)
//! relative per channel, with an absolute floor of 1e-30 for zeros; a
//! sample taken twice or left out would change pixels by ~1/spp.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use caustica::film::read_image;

mod common;

const SCENE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cornell-box.xml");

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_caustica"))
}

fn dir(name: &str) -> common::TempDir {
    common::TempDir::new("parts", name)
}

fn run(args: &[&str]) -> Output {
    let out = bin().args(args).output().unwrap();
    out
}

fn ok(args: &[&str]) -> String {
    let out = run(args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{args:?} failed:\n{err}");
    err
}

fn fail(args: &[&str]) -> String {
    let out = run(args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "{args:?} should fail:\n{err}");
    assert!(!err.contains("panicked"), "{err}");
    err
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Largest per-channel difference in f32 ulps of the larger value, and
/// the number of bit-identical pixels.
fn ulps(a: &Path, b: &Path) -> (f64, usize) {
    let (a, b) = (read_image(a).unwrap(), read_image(b).unwrap());
    assert_eq!((a.width, a.height), (b.width, b.height));
    let mut worst = 0f64;
    let mut same = 0;
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        same += (p == q) as usize;
        for c in 0..3 {
            let m = (p[c].abs().max(q[c].abs()) as f64).max(1e-30);
            worst = worst.max((p[c] as f64 - q[c] as f64).abs() / (m * f32::EPSILON as f64));
        }
    }
    (worst, same)
}

/// The integrator flags of each method, small enough for a test.
fn method(name: &str) -> Vec<&'static str> {
    match name {
        "path" => vec!["--integrator", "path"],
        "photonmapper" => vec![
            "--integrator",
            "photonmapper",
            "-P",
            "global_photons=20000",
            "-P",
            "caustic_photons=5000",
            "-P",
            "gather_rays=4",
        ],
        "irrcache" => vec![
            "--integrator",
            "irrcache",
            "-P",
            "sample_rays=64",
            "-P",
            "inner.global_photons=20000",
            "-P",
            "inner.gather_rays=4",
        ],
        _ => unreachable!(),
    }
}

fn render(extra: &[&str], m: &str, out: &Path) -> String {
    let mut a = vec![
        "render",
        SCENE,
        "-D",
        "res=24",
        "--spp",
        "8",
        "--seed",
        "5",
        "-o",
        s(out),
    ];
    a.extend(method(m));
    a.extend(extra);
    ok(&a)
}

fn merge_equals_single(m: &str) {
    let d = dir(m);
    let whole = d.join("whole.exr");
    render(&[], m, &whole);
    // 3 parts of 8 samples: 0-2, 2-5, 5-8 (uneven), merged out of order.
    let parts: Vec<PathBuf> = (0..3).map(|i| d.join(format!("part{i}.exr"))).collect();
    for (i, p) in parts.iter().enumerate() {
        let tag = format!("{i}/3");
        render(&["--part", &tag], m, p);
    }
    let merged = d.join("merged.exr");
    ok(&[
        "merge",
        s(&parts[2]),
        s(&parts[0]),
        s(&parts[1]),
        "-o",
        s(&merged),
    ]);
    let (worst, same) = ulps(&merged, &whole);
    assert!(worst <= 1.0, "{m}: {worst} ulps");
    eprintln!(
        "{m}: merge vs single render: {worst} ulps at most, {same} of 576 pixels bit-identical"
    );
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn merge_equals_single_render_path() {
    merge_equals_single("path");
}

#[test]
fn merge_equals_single_render_photonmapper() {
    merge_equals_single("photonmapper");
}

#[test]
fn merge_equals_single_render_irrcache() {
    merge_equals_single("irrcache");
}

/// Parts under a reconstruction filter that spreads samples over several
/// pixels (Mitsuba's default gaussian, radius 2 pixels) and across tile
/// edges (48² is 2 x 2 tiles of 32): the merged weighted sums and weight
/// sums equal the single render's to the rounding of f64 sums added in
/// another order, so at most 1 f32 ulp per channel once divided.
#[test]
fn merge_equals_single_render_with_a_gaussian_filter() {
    let d = dir("gaussian");
    let text = std::fs::read_to_string(SCENE)
        .unwrap()
        .replace(r#"<rfilter type="box"/>"#, r#"<rfilter type="gaussian"/>"#);
    assert!(text.contains(r#"<rfilter type="gaussian"/>"#));
    let scene = d.join("cornell-gaussian.xml");
    std::fs::write(&scene, text).unwrap();
    let go = |extra: &[&str], out: &Path| {
        let mut a = vec![
            "render",
            s(&scene),
            "-D",
            "res=48",
            "--spp",
            "8",
            "--seed",
            "5",
            "-o",
            s(out),
        ];
        a.extend(method("path"));
        a.extend(extra);
        ok(&a);
    };
    let whole = d.join("whole.exr");
    go(&[], &whole);
    let parts: Vec<PathBuf> = (0..3).map(|i| d.join(format!("part{i}.exr"))).collect();
    for (i, p) in parts.iter().enumerate() {
        go(&["--part", &format!("{i}/3")], p);
    }
    let merged = d.join("merged.exr");
    ok(&[
        "merge",
        s(&parts[1]),
        s(&parts[2]),
        s(&parts[0]),
        "-o",
        s(&merged),
    ]);
    let (worst, same) = ulps(&merged, &whole);
    assert!(worst <= 1.0, "gaussian: {worst} ulps");
    eprintln!("gaussian: {worst} ulps at most, {same} of 2304 pixels bit-identical");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn bad_merges_are_refused_and_write_nothing() {
    let d = dir("bad");
    let p: Vec<PathBuf> = (0..2).map(|i| d.join(format!("p{i}.exr"))).collect();
    for (i, f) in p.iter().enumerate() {
        render(&["--part", &format!("{i}/2")], "path", f);
    }
    let other_seed = d.join("seed.exr");
    ok(&[
        "render",
        SCENE,
        "-D",
        "res=24",
        "--spp",
        "8",
        "--seed",
        "6",
        "--integrator",
        "path",
        "--part",
        "1/2",
        "-o",
        s(&other_seed),
    ]);
    let plain = d.join("plain.exr");
    render(&[], "path", &plain);
    let bytes = std::fs::read(&p[1]).unwrap();
    let truncated = d.join("truncated.exr");
    std::fs::write(&truncated, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let garbage = d.join("garbage.exr");
    std::fs::write(&garbage, b"not an exr at all").unwrap();
    let out = d.join("out.exr");
    std::fs::write(&out, b"keep me").unwrap();
    let o = s(&out);
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![s(&p[0]), s(&truncated)],
            "truncated.exr: damaged or truncated",
        ),
        (
            vec![s(&p[0]), s(&garbage)],
            "garbage.exr: not a readable OpenEXR",
        ),
        (
            vec![s(&p[0]), s(&plain)],
            "plain.exr: not a caustica part file",
        ),
        (vec![s(&p[0]), s(&other_seed)], "different seed: 5 vs 6"),
        (vec![s(&p[0]), s(&p[1]), s(&p[1])], "are in both"),
        (vec![s(&p[1])], "sample ranges 0-4 of 8 are in no part"),
    ];
    for (files, expect) in cases {
        let mut a = vec!["merge"];
        a.extend(files);
        a.extend(["-o", o]);
        let e = fail(&a);
        assert!(e.contains(expect), "expected '{expect}' in: {e}");
        assert_eq!(
            std::fs::read(&out).unwrap(),
            b"keep me",
            "{a:?} touched the output"
        );
    }
    // --allow-missing: the samples that are there, weighted by their count.
    let half = d.join("half.exr");
    let e = ok(&["merge", s(&p[1]), "--allow-missing", "-o", s(&half)]);
    assert!(e.contains("missing 0-4"), "{e}");
    assert_eq!(ulps(&half, &p[1]).0, 0.0);
    let info = caustica::parts::read_part(&half).unwrap();
    assert_eq!(info.info.ranges, vec![(4, 8)]);
    assert!(info.film.counts().iter().all(|&n| n == 4));
    // A part is an .exr, and adaptive sampling cannot be split.
    let e = fail(&["render", SCENE, "--part", "0/2", "-o", s(&d.join("x.png"))]);
    assert!(e.contains("must end in .exr"), "{e}");
    let e = fail(&[
        "render",
        SCENE,
        "--part",
        "0/2",
        "--adaptive",
        "0.1",
        "-o",
        s(&d.join("x.exr")),
    ]);
    assert!(e.contains("adaptive sampling cannot be split"), "{e}");
    // sppm is progressive: its passes cannot be rendered apart.
    let e = fail(&[
        "render",
        SCENE,
        "--integrator",
        "sppm",
        "--part",
        "0/2",
        "-o",
        s(&d.join("x.exr")),
    ]);
    assert!(e.contains("cannot be split into parts"), "{e}");
    let e = fail(&["render", SCENE, "--part", "2/2", "-o", s(&d.join("x.exr"))]);
    assert!(e.contains("0 <= I < N"), "{e}");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn resume_continues_to_the_uninterrupted_image() {
    let d = dir("resume");
    let whole = d.join("whole.exr");
    render(&[], "photonmapper", &whole);
    // The state of a render stopped after samples 0-4 (what an interrupted
    // render leaves, here made as the first half).
    let half = d.join("half.exr");
    render(&["--part", "0/2"], "photonmapper", &half);
    let resumed = d.join("resumed.exr");
    let e = render(&["--resume", s(&half)], "photonmapper", &resumed);
    assert!(e.contains("at 8 spp"), "{e}");
    let (worst, _) = ulps(&resumed, &whole);
    assert!(worst <= 1.0, "{worst} ulps");
    // A resume of another render is refused.
    let e = fail(&[
        "render",
        SCENE,
        "-D",
        "res=24",
        "--spp",
        "8",
        "--seed",
        "5",
        "--integrator",
        "path",
        "--resume",
        s(&half),
        "-o",
        s(&d.join("x.exr")),
    ]);
    assert!(
        e.contains("cannot resume this render from it: different integrator"),
        "{e}"
    );
    std::fs::remove_dir_all(&d).ok();
}

/// A real interruption: SIGINT while rendering leaves `<stem>.partial.exr`,
/// and `--resume` from it gives the image of the uninterrupted render.
#[cfg(unix)]
#[test]
fn sigint_leaves_a_resumable_state() {
    use std::io::{BufRead, BufReader};
    let d = dir("sigint");
    let args = |out: &Path| -> Vec<String> {
        [
            "render",
            SCENE,
            "-D",
            "res=32",
            "--spp",
            "1024",
            "--integrator",
            "path",
            "-o",
            s(out),
        ]
        .iter()
        .map(|x| x.to_string())
        .collect()
    };
    let out = d.join("int.exr");
    let mut child = bin()
        .args(args(&out))
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The progress lines are plain text on a pipe: wait for the first, then
    // interrupt.
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    while err.read_line(&mut line).unwrap() > 0 && !line.contains("progress:") {
        line.clear();
    }
    assert!(!line.contains('\x1b'), "terminal codes in a log: {line:?}");
    Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut err, &mut rest).unwrap();
    child.wait().unwrap();
    let partial = d.join("int.partial.exr");
    assert!(partial.exists(), "{rest}");
    let st = caustica::parts::read_part(&partial).unwrap();
    let done = st.info.ranges.clone();
    assert!(
        done.len() == 1 && done[0].0 == 0 && done[0].1 < 1024,
        "{done:?}"
    );
    // Resume, and render the same thing uninterrupted.
    let resumed = d.join("resumed.exr");
    let mut a = args(&resumed);
    a.extend(["--resume".into(), s(&partial).into()]);
    let o = bin().args(&a).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let whole = d.join("whole.exr");
    let o = bin().args(args(&whole)).output().unwrap();
    assert!(o.status.success());
    let (worst, _) = ulps(&resumed, &whole);
    assert!(worst <= 1.0, "{worst} ulps");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn saved_preprocessing_gives_the_same_image_and_is_checked() {
    let d = dir("pre");
    for m in ["photonmapper", "irrcache"] {
        let pre = d.join(format!("{m}.pre"));
        let a = d.join(format!("{m}-a.exr"));
        let b = d.join(format!("{m}-b.exr"));
        render(&["--save-preprocess", s(&pre)], m, &a);
        let e = render(&["--load-preprocess", s(&pre)], m, &b);
        assert!(e.contains("preprocessing loaded"), "{e}");
        // The same maps and cache, so the same bits.
        assert_eq!(read_image(&a).unwrap(), read_image(&b).unwrap(), "{m}");
    }
    let pre = d.join("photonmapper.pre");
    let x = d.join("x.exr");
    let base = |extra: &[&str]| -> String {
        let mut a = vec!["render", SCENE, "--spp", "1", "-o", s(&x)];
        a.extend(extra);
        a.extend(method("photonmapper"));
        a.extend(["--load-preprocess", s(&pre)]);
        fail(&a)
    };
    assert!(base(&["-D", "res=24", "--seed", "6"]).contains("made with seed 5"));
    assert!(base(&["-D", "res=16", "--seed", "5"]).contains("made for another scene"));
    assert!(
        base(&["-D", "res=24", "--seed", "5", "-P", "global_lookup=20"])
            .contains("other integrator parameters")
    );
    let bytes = std::fs::read(&pre).unwrap();
    let mut bad = bytes.clone();
    let k = bad.len() / 2;
    bad[k] ^= 0x40;
    std::fs::write(&pre, &bad).unwrap();
    assert!(base(&["-D", "res=24", "--seed", "5"]).contains("damaged"));
    std::fs::write(&pre, &bytes[..bytes.len() - 10]).unwrap();
    assert!(base(&["-D", "res=24", "--seed", "5"]).contains("damaged"));
    std::fs::write(&pre, b"hello").unwrap();
    assert!(base(&["-D", "res=24", "--seed", "5"]).contains("not a caustica preprocess file"));
    // path builds nothing to save.
    let e = fail(&[
        "render",
        SCENE,
        "--spp",
        "1",
        "--integrator",
        "path",
        "--save-preprocess",
        s(&pre),
        "-o",
        s(&x),
    ]);
    assert!(e.contains("builds nothing"), "{e}");
    std::fs::remove_dir_all(&d).ok();
}
