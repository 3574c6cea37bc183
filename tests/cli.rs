//! The `caustica` binary end to end: it renders, and bad input ends in a
//! clear error with a non-zero exit, never a panic and never a partial file.

mod common;

use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_caustica"))
}

fn tmpdir(name: &str) -> common::TempDir {
    common::TempDir::new("cli", name)
}

#[test]
fn renders_the_default_scene_to_exr_and_png() {
    let d = tmpdir("render");
    for ext in ["exr", "png"] {
        let out = d.join(format!("cb.{ext}"));
        let o = bin()
            .args([
                "render",
                "scenes/cornell-box.xml",
                "--spp",
                "1",
                "--threads",
                "2",
                "-o",
            ])
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{err}");
        assert!(err.contains("Mrays/s"), "summary line missing: {err}");
        assert!(std::fs::metadata(&out).unwrap().len() > 100);
    }
    let img = caustica::film::read_image(&d.join("cb.exr")).unwrap();
    assert!(
        img.mean()[0] > 0.0,
        "the default scene must not render black"
    );
    // Nothing but the two images is left in the folder (no temporary files).
    assert_eq!(std::fs::read_dir(&d).unwrap().count(), 2);
    std::fs::remove_dir_all(&d).ok();
}

fn fails_cleanly(args: &[&str], expect: &str) {
    let o = bin().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{args:?} should fail");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    assert!(
        err.contains(expect),
        "{args:?}: expected '{expect}' in: {err}"
    );
}

#[test]
fn bad_input_exits_nonzero_without_panicking() {
    let d = tmpdir("bad");
    let bad = d.join("bad.xml");
    std::fs::write(
        &bad,
        "<scene version=\"3.0.0\">\n  <shape type=\"teapot\"/>\n</scene>\n",
    )
    .unwrap();
    let out = d.join("never.exr");
    let bad_s = bad.to_str().unwrap();
    let out_s = out.to_str().unwrap();
    fails_cleanly(&["render", bad_s, "-o", out_s], "bad.xml:2");
    fails_cleanly(&["render", "no/such/scene.xml"], "scene.xml");
    fails_cleanly(
        &["render", "scenes/cornell-box.xml", "-o", "x.jpg"],
        ".exr or .png",
    );
    fails_cleanly(
        &[
            "render",
            "scenes/cornell-box.xml",
            "--accel",
            "optix",
            "-o",
            out_s,
        ],
        "unknown accelerator",
    );
    fails_cleanly(
        &[
            "render",
            "scenes/cornell-box.xml",
            "--integrator",
            "nope",
            "-o",
            out_s,
        ],
        "unknown integrator",
    );
    fails_cleanly(
        &[
            "render",
            "scenes/cornell-box.xml",
            "--spp",
            "0",
            "-o",
            out_s,
        ],
        "an integer from 1 to",
    );
    fails_cleanly(
        &[
            "render",
            "scenes/cornell-box.xml",
            "-D",
            "novalue",
            "-o",
            out_s,
        ],
        "NAME=VALUE",
    );
    fails_cleanly(&["info", bad_s], "teapot");
    // No output was written by any failing render.
    assert!(!out.exists());
    assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1);
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn info_and_crosscheck_json() {
    let o = bin()
        .args(["info", "scenes/cornell-box.xml"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(
        s.contains("triangles") && s.contains("emitters") && s.contains("bounds"),
        "{s}"
    );
    if cfg!(feature = "embree") {
        let o = bin()
            .args([
                "crosscheck",
                "scenes/cornell-box.xml",
                "--rays",
                "20000",
                "--json",
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        for k in [
            "rays",
            "hit_mismatches",
            "id_mismatches",
            "max_rel_distance_diff",
            "embree_mrays",
            "bvh_mrays",
        ] {
            assert!(v.get(k).is_some(), "missing key {k} in {v}");
        }
        assert_eq!(v["rays"], 20000);
        assert_eq!(v["hit_mismatches"], 0);
        assert_eq!(v["id_mismatches"], 0);
    }
}

#[test]
fn photonmapper_report_says_what_was_built_and_why() {
    let d = tmpdir("report");
    let (err, v) = common::render_with_report(
        &[
            "scenes/cornell-box.xml",
            "-D",
            "res=16",
            "--spp",
            "1",
            "--integrator",
            "photonmapper",
        ],
        &d,
        "pm",
    );
    // The render log names both maps and why the caustic one was skipped.
    assert!(
        err.contains("global photon map:") && err.contains("caustic photon map: not built"),
        "{err}"
    );
    for m in ["global", "caustic"] {
        for k in ["built", "photons", "bytes", "reason"] {
            assert!(v["maps"][m].get(k).is_some(), "maps.{m}.{k} missing: {v}");
        }
    }
    assert_eq!(v["maps"]["global"]["built"], true);
    assert_eq!(v["maps"]["caustic"]["built"], false);
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn irrcache_wraps_the_photon_mapper_and_reports_its_records() {
    let d = tmpdir("irrcache");
    let (err, v) = common::render_with_report(
        &[
            "scenes/cornell-box.xml",
            "-D",
            "res=16",
            "--spp",
            "1",
            "--integrator",
            "irrcache",
            "-P",
            "sample_rays=64",
            "-P",
            "inner.global_photons=20000",
        ],
        &d,
        "ic",
    );
    assert!(
        err.contains("irradiance cache:") && err.contains("records"),
        "{err}"
    );
    assert_eq!(v["integrator"]["cache"]["built"], true, "{v}");
    assert!(v["integrator"]["cache"]["records"].as_u64().unwrap() > 0);
    assert_eq!(v["integrator"]["inner"]["integrator"], "photonmapper");
    assert!(v["maps"]["global"]["photons"].as_u64().unwrap() >= 20_000);
    assert!(
        v["maps"]["global"]["photons"].as_u64().unwrap() < 200_000,
        "inner.global_photons was not applied"
    );
    // A parameter the cache does not know is an error naming what it takes.
    let o = bin()
        .args([
            "render",
            "scenes/cornell-box.xml",
            "-D",
            "res=8",
            "--integrator",
            "irrcache",
            "-P",
            "acuracy=0.2",
            "-o",
        ])
        .arg(d.join("bad.exr"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("no parameter 'acuracy'") && err.contains("accuracy"),
        "{err}"
    );
    assert!(!d.join("bad.exr").exists());
    std::fs::remove_dir_all(&d).ok();
}

/// An unknown sampler parameter is refused by `info` as by `render`, and both
/// name the line of the parameter in the file.
#[test]
fn an_unknown_sampler_parameter_names_its_line() {
    let d = tmpdir("sampler-param");
    let scene = d.join("s.xml");
    std::fs::write(
        &scene,
        r#"<scene version="3.0.0">
  <integrator type="path"/>
  <sensor type="perspective">
    <sampler type="independent">
      <integer name="sample_count" value="4"/>
      <integer name="light_samples" value="4"/>
    </sampler>
    <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film>
  </sensor>
  <shape type="sphere"><emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>
</scene>
"#,
    )
    .unwrap();
    let out = d.join("s.exr");
    for args in [
        vec!["info"],
        vec!["render", "-q", "-o", out.to_str().unwrap()],
    ] {
        let o = bin().args(&args).arg(&scene).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} accepted it: {err}");
        assert!(
            err.contains("s.xml:6:") && err.contains("no parameter 'light_samples'"),
            "{args:?}: {err}"
        );
    }
    assert!(!out.exists());
}
