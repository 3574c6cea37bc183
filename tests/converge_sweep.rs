//! `caustica converge --sweep`: rungs over parameter values instead of
//! budgets (the consistency studies of the photon methods), its outputs and
//! its bad input.

use std::process::{Command, Output};

mod common;

fn dir(name: &str) -> common::TempDir {
    common::TempDir::new("sweep", name)
}

fn converge(extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_caustica"))
        .args([
            "converge",
            "scenes/glass-sphere-caustic.xml",
            "-D",
            "res=32",
            "--reference",
            "tests/reference/glass-sphere-caustic-path-32.exr",
            "--threads",
            "2",
            "-q",
        ])
        .args(extra)
        .output()
        .unwrap()
}

/// Two settings x 2 seeds at 2 spp: a row per setting with its `setting`
/// column, the fixed spp, and bias² + variance = relMSE; `default` leaves a
/// parameter unset (the scene's 10000 caustic photons, which the log of
/// the first rung's setting names as `default`).
#[test]
fn sweep_rows_are_the_settings() {
    let out = dir("rows");
    let o = converge(&[
        "--methods",
        "photonmapper",
        "--sweep",
        "photonmapper.caustic_photons=default,4000",
        "--sweep",
        "photonmapper.global_photons=1000,4000",
        "-P",
        "photonmapper.gather_rays=4",
        "--spp",
        "2",
        "--seeds",
        "2",
        "--crop",
        "0,18,32,26",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("converge.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert!(lines[0].ends_with(",variance,setting"), "{csv}");
    assert_eq!(lines.len(), 3, "{csv}");
    assert!(
        lines[1].ends_with(",caustic_photons=default global_photons=1000"),
        "{csv}"
    );
    assert!(
        lines[2].ends_with(",caustic_photons=4000 global_photons=4000"),
        "{csv}"
    );
    for l in &lines[1..] {
        let f: Vec<&str> = l.split(',').collect();
        assert_eq!(f[4], "2.0", "fixed spp: {l}");
        let num = |i: usize| f[i].parse::<f64>().unwrap();
        assert!((num(8) + num(9) - num(6)).abs() < 1e-5 * num(6), "{l}");
    }
    let md = std::fs::read_to_string(out.join("converge.md")).unwrap();
    assert!(
        md.contains("| setting |") && md.contains("Swept: caustic_photons, global_photons"),
        "{md}"
    );
    assert!(std::fs::metadata(out.join("converge.png")).unwrap().len() > 1000);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn sweep_bad_input_is_refused_before_rendering() {
    let out = dir("bad");
    let o = out.to_str().unwrap();
    for (args, want) in [
        (
            vec![
                "--methods",
                "photonmapper,path",
                "--sweep",
                "photonmapper.global_photons=1,2",
                "--spp",
                "1",
            ],
            "method 'path' of --methods is not swept",
        ),
        (
            vec![
                "--methods",
                "photonmapper",
                "--sweep",
                "photonmapper.global_photons=1,2",
                "--sweep",
                "photonmapper.caustic_photons=1",
                "--spp",
                "1",
            ],
            "need the same length",
        ),
        (
            vec![
                "--methods",
                "photonmapper",
                "--sweep",
                "photonmapper.global_photons=1,-5",
                "--spp",
                "1",
            ],
            "global_photons must be in",
        ),
        (
            vec![
                "--methods",
                "photonmapper",
                "--sweep",
                "photonmapper.global_photons=1,2",
            ],
            "--sweep needs --spp",
        ),
        (
            vec![
                "--methods",
                "photonmapper",
                "--sweep",
                "sppm.photon_count=1",
                "--spp",
                "1",
            ],
            "'sppm' is not one of --methods",
        ),
    ] {
        let mut a = args.clone();
        a.extend(["-o", o]);
        let r = converge(&a);
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success(), "{args:?} succeeded");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(!out.join("converge.csv").exists());
    }
    let _ = std::fs::remove_dir_all(&out);
}
