//! `caustica converge` end to end on a tiny Cornell box: the outputs, their
//! columns, that path tracing's error falls with time, and bad input.

use std::path::Path;
use std::process::{Command, Output};

mod common;
use common::TempDir;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_caustica"))
}

/// This file's scratch directories (`common::TempDir`, prefix "cv").
fn tmp(name: &str) -> TempDir {
    TempDir::new("cv", name)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().unwrap()
}

/// The Cornell box at 32 x 32 (one tile).
const SCENE: [&str; 3] = ["scenes/cornell-box.xml", "-D", "res=32"];

fn converge(extra: &[&str]) -> Output {
    let mut a = vec!["converge"];
    a.extend(SCENE);
    a.extend(extra);
    run(&a)
}

fn parse_csv(text: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (header, rows)
}

#[test]
fn writes_csv_markdown_and_plot_and_path_error_falls() {
    let d = tmp("run");
    let out = d.join("out");
    // 3 budgets (0.1, 0.2, 0.4 s) x 2 seeds x 2 methods, reference 1 s:
    // about 4 s in all.
    let o = converge(&[
        "--methods",
        "path,photonmapper",
        "-P",
        "photonmapper.global_photons=5000",
        "-P",
        "photonmapper.gather_rays=8",
        "--budget",
        "0.4",
        "--steps",
        "3",
        "--seeds",
        "2",
        "--reference-budget",
        "1",
        "--threads",
        "2",
        "-o",
        s(&out),
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    // The reference's cost and noise are reported on stdout.
    assert!(
        stdout.contains("Reference: rendered here with `path`") && stdout.contains("relMSE"),
        "{stdout}"
    );
    let csv = std::fs::read_to_string(out.join("converge.csv")).unwrap();
    let (header, rows) = parse_csv(&csv);
    assert_eq!(
        header,
        [
            "method",
            "budget_s",
            "seconds_actual",
            "preprocess_s",
            "spp",
            "seeds",
            "relmse",
            "rmse",
            "bias2",
            "variance"
        ]
    );
    assert_eq!(rows.len(), 6, "{csv}");
    let num = |r: &Vec<String>, i: usize| -> f64 {
        r[i].parse()
            .unwrap_or_else(|_| panic!("column {i} of {r:?}"))
    };
    for r in &rows {
        assert_eq!(r.len(), 10, "{r:?}");
        assert_eq!(r[5], "2");
        for i in 1..10 {
            assert!(num(r, i).is_finite(), "{r:?}");
        }
        assert!(num(r, 4) >= 1.0, "every render has a pass: {r:?}");
        // bias² + variance = relMSE (to the 7 printed digits).
        let (rel, b2, var) = (num(r, 6), num(r, 8), num(r, 9));
        assert!((b2 + var - rel).abs() < 1e-5 * rel, "{r:?}");
        assert!(var > 0.0);
    }
    let path: Vec<&Vec<String>> = rows.iter().filter(|r| r[0] == "path").collect();
    assert_eq!(path.len(), 3);
    assert!(rows.iter().filter(|r| r[0] == "photonmapper").count() == 3);
    let budgets: Vec<f64> = path.iter().map(|r| num(r, 1)).collect();
    assert_eq!(budgets, [0.1, 0.2, 0.4]);
    // What the budgets buy depends on the machine's load (a 0.1 s rung at
    // a load of 20 on 2 cores gets a pass or two), so the error is judged
    // against the samples each rung measured, not against its seconds.
    // 4x the time never buys fewer samples (only a machine slowing 4x
    // within a second would).
    let spp: Vec<f64> = path.iter().map(|r| num(r, 4)).collect();
    assert!(spp[2] >= spp[0], "fewer samples with more time: {spp:?}");
    // Path tracing's noise falls as 1/spp: variance x spp is the same at
    // every rung, measured 0.19-0.25 (1 to 80 spp, loads 0-13), and once
    // 1.77x apart at a load of 17-21 (a rung of 1-2 spp, where a few
    // fireflies among 32² pixels carry a two-seed variance estimate);
    // allowed a spread of 2.2x. Rungs that shared or dropped samples, or a
    // variance column not the seeds' spread, break the law by the rungs'
    // spp ratio (4x on a quiet machine).
    let vn: Vec<f64> = path.iter().map(|r| num(r, 9) * num(r, 4)).collect();
    let (lo, hi) = vn
        .iter()
        .fold((f64::MAX, 0f64), |(a, b), &v| (a.min(v), b.max(v)));
    assert!(hi < 2.2 * lo, "variance x spp by rung: {vn:?}\n{csv}");
    // And the error falls: with at least twice the samples (4x on a quiet
    // machine, where relMSE is near 1/4 plus the reference's noise) by at
    // least 20%; with fewer (a loaded machine) it does not rise.
    let (first, last) = (num(path[0], 6), num(path[2], 6));
    let fall = if spp[2] >= 2.0 * spp[0] { 0.8 } else { 1.05 };
    assert!(
        last < fall * first,
        "path relMSE {first} -> {last} at {spp:?} spp\n{csv}"
    );
    // Markdown and plot.
    let md = std::fs::read_to_string(out.join("converge.md")).unwrap();
    assert!(
        md.contains("| method | budget s |") && md.contains("| photonmapper |"),
        "{md}"
    );
    assert!(md.contains("Its own noise"), "{md}");
    let png = std::fs::read(out.join("converge.png")).unwrap();
    assert!(png.len() > 1000 && &png[1..4] == b"PNG");
    // The rendered reference is kept, and nothing temporary is left.
    let reference = out.join("reference.exr");
    let r = caustica::film::read_image(&reference).unwrap();
    assert_eq!((r.width, r.height), (32, 32));
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "converge.csv",
            "converge.md",
            "converge.png",
            "reference.exr"
        ]
    );

    // With that reference and one seed: no split, the file is named.
    let out2 = d.join("out2");
    let o = converge(&[
        "--methods",
        "path",
        "--budget",
        "0.05",
        "--steps",
        "1",
        "--seeds",
        "1",
        "--reference",
        s(&reference),
        "-q",
        "-o",
        s(&out2),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (_, rows) = parse_csv(&std::fs::read_to_string(out2.join("converge.csv")).unwrap());
    assert_eq!(rows.len(), 1);
    assert_eq!((rows[0][8].as_str(), rows[0][9].as_str()), ("", ""));
    let md = std::fs::read_to_string(out2.join("converge.md")).unwrap();
    assert!(md.contains("read from file"), "{md}");
    assert!(!out2.join("reference.exr").exists());
}

fn fails(extra: &[&str], expect: &str, out: &Path) {
    let mut a = extra.to_vec();
    a.extend(["-o", s(out)]);
    let o = converge(&a);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{extra:?} should fail");
    assert!(!err.contains("panicked"), "{extra:?} panicked: {err}");
    assert!(
        err.contains(expect),
        "{extra:?}: expected '{expect}' in: {err}"
    );
    assert!(!out.exists(), "{extra:?}: nothing is written on bad input");
}

#[test]
fn bad_input_is_a_clear_error() {
    let d = tmp("bad");
    let out = d.join("never");
    let b = ["--budget", "0.1"];
    let with = |x: &[&'static str]| -> Vec<&'static str> { [&b[..], x].concat() };
    fails(
        &with(&["--methods", "path,teapot"]),
        "unknown method 'teapot'",
        &out,
    );
    fails(&with(&["--methods", "path,path"]), "named twice", &out);
    fails(
        &with(&["--methods", "path", "--reference", "no/such.exr"]),
        "cannot read the reference",
        &out,
    );
    // The committed reference is 128 x 128; the scene here renders 32 x 32.
    fails(
        &with(&[
            "--methods",
            "path",
            "--reference",
            "tests/reference/cornell-box-path-128.exr",
        ]),
        "is 128x128 but the scene renders 32x32",
        &out,
    );
    fails(
        &with(&["--methods", "path", "-P", "photonmapper.gather_rays=4"]),
        "not one of --methods",
        &out,
    );
    fails(
        &with(&["--methods", "path", "-P", "max_depth=4"]),
        "METHOD.NAME=VALUE",
        &out,
    );
    fails(
        &with(&["--methods", "path", "-P", "path.no_such=1"]),
        "has no parameter 'no_such'",
        &out,
    );
    fails(
        &["--methods", "path", "--budget", "0"],
        "--budget must be a positive",
        &out,
    );
    fails(
        &with(&["--methods", "path", "--seeds", "0"]),
        "--seeds",
        &out,
    );
}
