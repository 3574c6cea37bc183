//! The careless and hostile inputs of issue 10, end to end through the
//! binary, one test per row of its table (rows 3, 9 and 11 are the loader's,
//! in `bad_input.rs`; row 2 and 16, the signals, are in `signals.rs`). Each
//! asserts the exit status (1 for a refused input, 2 for a flag that clap's
//! value parser refuses, never a signal or abort), that no file was written
//! or clobbered, and what the message names.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use caustica::film::{write_image, Image};

mod common;
use common::{assert_says, files_in};

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_caustica"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn tmpdir(name: &str) -> common::TempDir {
    common::TempDir::new("hostile", name)
}

fn run(c: &mut Command) -> (i32, String) {
    let o: Output = c.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    let code = o
        .status
        .code()
        .unwrap_or_else(|| panic!("killed by a signal: {err}"));
    (code, err)
}

/// A 1 x 1 EXR whose header is patched to claim `w` x `h` pixels.
fn exr_claiming(dir: &Path, w: i32, h: i32) -> PathBuf {
    let p = dir.join("huge.exr");
    write_image(&Image::new(1, 1), &p, 0.0).unwrap();
    let mut b = std::fs::read(&p).unwrap();
    for key in [&b"dataWindow\0box2i\0"[..], &b"displayWindow\0box2i\0"[..]] {
        let at = b.windows(key.len()).position(|x| x == key).unwrap() + key.len() + 4;
        b[at + 8..at + 12].copy_from_slice(&(w - 1).to_le_bytes());
        b[at + 12..at + 16].copy_from_slice(&(h - 1).to_le_bytes());
    }
    std::fs::write(&p, b).unwrap();
    p
}

fn small_exr(dir: &Path, name: &str, value: f32) -> PathBuf {
    let p = dir.join(name);
    let mut img = Image::new(4, 4);
    for px in &mut img.pixels {
        *px = [value; 3];
    }
    write_image(&img, &p, 0.0).unwrap();
    p
}

/// Row 1: an EXR header claiming 10^12 pixels, as envmap, to `compare`,
/// `filter` and `converge --reference`.
#[test]
fn row1_huge_exr_header_is_refused_before_allocating() {
    let d = tmpdir("row1");
    let huge = exr_claiming(&d, 1_000_000, 1_000_000);
    let ok = small_exr(&d, "ok.exr", 0.5);
    let words = ["huge.exr", "1000000 x 1000000", "2^28"];
    let (code, err) = run(bin().arg("compare").arg(&huge).arg(&ok));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &words);
    let (code, err) = run(bin().arg("compare").arg(&ok).arg(&huge));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &words);
    let out = d.join("f.exr");
    let (code, err) = run(bin()
        .args(["filter", "--method", "median", "-o"])
        .arg(&out)
        .arg(&huge));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &words);
    let scene = d.join("env.xml");
    std::fs::write(
        &scene,
        format!(
            r#"<scene version="3.0.0"><emitter type="envmap"><string name="filename" value="{}"/></emitter>
               <shape type="sphere"/></scene>"#,
            huge.display()
        ),
    )
    .unwrap();
    let (code, err) = run(bin().arg("info").arg(&scene));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &words);
    let (code, err) = run(bin()
        .args([
            "converge",
            "scenes/cornell-box.xml",
            "--methods",
            "path",
            "--budget",
            "1",
        ])
        .arg("--reference")
        .arg(&huge)
        .arg("-o")
        .arg(d.join("conv")));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &words);
    assert!(!d.join("conv/converge.csv").exists());
    assert_eq!(files_in(&d), ["env.xml", "huge.exr", "ok.exr"]);
}

/// Row 4: geometry beyond what Embree accepts: the same error from both
/// backends and from crosscheck, before either sees it.
#[test]
fn row4_geometry_beyond_the_range_is_one_error_for_both_backends() {
    let d = tmpdir("row4");
    let scene = d.join("far.xml");
    std::fs::write(
        &scene,
        r#"<scene version="3.0.0"><sensor type="perspective"/>
           <shape type="sphere"><float name="radius" value="1e19"/></shape>
           <emitter type="constant"/></scene>"#,
    )
    .unwrap();
    let mut msgs = Vec::new();
    for accel in ["bvh", "embree"] {
        let out = d.join(format!("{accel}.exr"));
        let (code, err) = run(bin()
            .arg("render")
            .arg(&scene)
            .args(["--spp", "1", "--accel", accel, "-o"])
            .arg(&out));
        assert_eq!(code, 1, "{err}");
        assert!(!out.exists());
        msgs.push(err);
    }
    assert_says(&msgs[0], &["sphere of radius 1e19", "at most 1e16"]);
    assert_eq!(msgs[0], msgs[1], "both backends give the same error");
    let (code, err) = run(bin().arg("crosscheck").arg(&scene).args(["--rays", "100"]));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["at most 1e16"]);
    // A camera out there too.
    std::fs::write(
        &scene,
        r#"<scene version="3.0.0"><sensor type="perspective"><transform name="to_world">
           <translate x="1e30"/></transform></sensor><shape type="sphere"/></scene>"#,
    )
    .unwrap();
    let (code, err) = run(bin().arg("crosscheck").arg(&scene).args(["--rays", "100"]));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["the camera", "at most 1e16"]);
}

/// Row 5: output folder or report path that cannot be written: found before
/// rendering, nothing written.
#[test]
fn row5_unwritable_outputs_are_found_before_rendering() {
    let d = tmpdir("row5");
    let (code, err) = run(bin()
        .args(["render", "scenes/cornell-box.xml", "--spp", "1", "-o"])
        .arg(d.join("missing/img.exr")));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["missing", "does not exist"]);
    assert!(!err.contains("Mrays/s"), "no render ran: {err}");
    let img = d.join("img.exr");
    let (code, err) = run(bin()
        .args(["render", "scenes/cornell-box.xml", "--spp", "1", "-o"])
        .arg(&img)
        .arg("--report")
        .arg(d.join("nope/r.json")));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["--report", "nope", "does not exist"]);
    let folder = d.join("sub.exr");
    std::fs::create_dir(&folder).unwrap();
    let (code, err) = run(bin()
        .args(["render", "scenes/cornell-box.xml", "--spp", "1", "-o"])
        .arg(&folder));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["sub.exr", "is a folder"]);
    let a = small_exr(&d, "a.exr", 1.0);
    let (code, err) = run(bin()
        .arg("compare")
        .arg(&a)
        .arg(&a)
        .arg("-o")
        .arg(d.join("no/e.png")));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["does not exist"]);
    assert_eq!(files_in(&d), ["a.exr", "sub.exr"]);
}

/// Row 5, continued: an output whose "folder" is a plain file, and an AOV
/// whose file name is taken by a folder. Both used to be found late: the
/// first said the folder "does not exist", the second was found only after
/// rendering, once the main image had already been written.
#[test]
fn row5_file_as_folder_and_aov_onto_a_folder_are_refused_before_rendering() {
    let d = tmpdir("row5b");
    std::fs::write(d.join("plain"), b"x").unwrap();
    let (code, err) = run(bin()
        .args([
            "render",
            "scenes/cornell-box.xml",
            "--spp",
            "1",
            "-D",
            "res=4",
            "-o",
        ])
        .arg(d.join("plain/img.exr")));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["-o", "plain", "is a file, not a folder"]);
    std::fs::create_dir(d.join("img.albedo.exr")).unwrap();
    let (code, err) = run(bin()
        .args([
            "render",
            "scenes/cornell-box.xml",
            "--spp",
            "1",
            "-D",
            "res=4",
        ])
        .args(["--aov", "albedo", "-o"])
        .arg(d.join("img.exr")));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["--aov", "img.albedo.exr", "is a folder"]);
    assert!(!err.contains("Mrays/s"), "no render ran: {err}");
    assert_eq!(files_in(&d), ["img.albedo.exr", "plain"], "nothing written");
}

/// Row 6: absurd thread and ray counts: the rule, at once.
#[test]
fn row6_thread_and_ray_counts_are_bounded() {
    let t = std::time::Instant::now();
    let (code, err) = run(bin().args(["render", "scenes/cornell-box.xml", "--threads", "100000"]));
    assert_eq!(code, 2, "{err}");
    assert_says(&err, &["--threads", "from 1 to 1024"]);
    let (code, err) = run(bin().args([
        "crosscheck",
        "scenes/cornell-box.xml",
        "--rays",
        "10000000000",
    ]));
    assert_eq!(code, 2, "{err}");
    assert_says(&err, &["--rays", "from 1 to 4294967296"]);
    assert!(t.elapsed().as_secs_f64() < 10.0);
    // Within the count, the memory decides.
    let (code, err) = run(bin()
        .args([
            "crosscheck",
            "scenes/cornell-box.xml",
            "--rays",
            "4000000000",
        ])
        .env("CAUSTICA_MEMORY_LIMIT", "1G"));
    assert_eq!(code, 1, "{err}");
    if cfg!(feature = "embree") {
        assert_says(&err, &["--rays 4000000000", "needs about", "lower --rays"]);
    } else {
        // crosscheck compares Embree with the BVH: a build without Embree
        // refuses it before any ray count matters.
        assert_says(&err, &["without the `embree` feature"]);
    }
}

/// Row 7: a film of 2^28 pixels against the memory: the need, the limit and
/// the remedy, before anything is allocated.
#[test]
fn row7_film_memory_is_checked_against_the_limit() {
    let d = tmpdir("row7");
    let out = d.join("big.exr");
    let (code, err) = run(bin()
        .args([
            "render",
            "scenes/cornell-box.xml",
            "-D",
            "res=16384",
            "--spp",
            "1",
            "-o",
        ])
        .arg(&out)
        .env("CAUSTICA_MEMORY_LIMIT", "4G"));
    assert_eq!(code, 1, "{err}");
    assert_says(
        &err,
        &[
            "16384 x 16384 film",
            "GiB",
            "4.0 GiB is free",
            "lower the resolution",
        ],
    );
    assert!(!out.exists());
    // The photon maps too.
    let (code, err) = run(bin()
        .args([
            "render",
            "scenes/cornell-box.xml",
            "--integrator",
            "photonmapper",
            "-P",
            "global_photons=200000000",
            "-o",
        ])
        .arg(&out)
        .env("CAUSTICA_MEMORY_LIMIT", "1G"));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["photon maps", "lower global_photons"]);
    assert!(!out.exists());
}

/// Row 8: a texture is limited by the memory (and 2^28 texels), named in the
/// message, not by the image crate's silent 512 MiB decode cap.
#[test]
fn row8_texture_size_is_the_memory_check_not_a_decoder_cap() {
    let d = tmpdir("row8");
    let tex = d.join("t.png");
    image::RgbImage::from_pixel(256, 256, image::Rgb([200, 100, 50]))
        .save(&tex)
        .unwrap();
    let scene = d.join("tex.xml");
    std::fs::write(
        &scene,
        format!(
            r#"<scene version="3.0.0"><shape type="sphere"><bsdf type="diffuse">
               <texture type="bitmap" name="reflectance"><string name="filename" value="{}"/></texture>
               </bsdf></shape></scene>"#,
            tex.display()
        ),
    )
    .unwrap();
    let (code, err) = run(bin().arg("info").arg(&scene));
    assert_eq!(code, 0, "{err}");
    let (code, err) = run(bin()
        .arg("info")
        .arg(&scene)
        .env("CAUSTICA_MEMORY_LIMIT", "1M"));
    assert_eq!(code, 1, "{err}");
    assert_says(
        &err,
        &[
            "t.png",
            "256 x 256 texels",
            "1.0 MiB is free",
            "smaller image",
        ],
    );
}

/// Row 10: a NaN exposure, and comparing images with no finite pixel.
#[test]
fn row10_nan_exposure_and_all_nan_images_are_errors() {
    let d = tmpdir("row10");
    let out = d.join("x.png");
    let (code, err) = run(bin()
        .args([
            "render",
            "scenes/cornell-box.xml",
            "--spp",
            "1",
            "--exposure",
            "nan",
            "-o",
        ])
        .arg(&out));
    assert_eq!(code, 2, "{err}");
    assert_says(&err, &["--exposure", "finite number"]);
    assert!(!out.exists());
    let nan = small_exr(&d, "nan.exr", f32::NAN);
    let ok = small_exr(&d, "ok.exr", 0.5);
    let (code, err) = run(bin().arg("compare").arg(&nan).arg(&ok).arg("--json"));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["no pixel is finite", "16 of 16 pixels"]);
}

/// Row 12: negative numbers get the flag's rule, not clap's `-- -1` tip.
#[test]
fn row12_negative_numbers_get_the_rule() {
    for (cmd, flag, rule) in [
        ("render", "--threads", "from 1 to 1024"),
        ("render", "--spp", "from 1 to 4294967295"),
        ("render", "--seed", "from 0 to 18446744073709551615"),
        ("crosscheck", "--rays", "from 1 to 4294967296"),
    ] {
        let (code, err) = run(bin().args([cmd, "scenes/cornell-box.xml", flag, "-1"]));
        assert_eq!(code, 2, "{err}");
        assert_says(&err, &[flag, rule]);
        assert!(!err.contains("-- -1"), "{err}");
    }
}

/// Row 13: the messages say the right thing.
#[test]
fn row13_messages_name_the_right_thing() {
    let d = tmpdir("row13");
    let ok = small_exr(&d, "ok.exr", 0.5);
    let (code, err) = run(bin().arg("compare").arg(d.join("photo.jpg")).arg(&ok));
    assert_eq!(code, 1, "{err}");
    assert_says(
        &err,
        &["photo.jpg", "input image must be .exr, .png, .hdr or .pfm"],
    );
    assert!(!err.contains("output"), "{err}");
    let (code, err) = run(bin().args(["render", "scenes/cornell-box.xml", "-P", "x"]));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["-P x: expected NAME=VALUE"]);
    let (code, err) = run(bin().args([
        "render",
        "scenes/cornell-box.xml",
        "-D",
        "spp=4611686018427387904",
    ]));
    assert_eq!(code, 1, "{err}");
    assert_says(
        &err,
        &["sample_count must be an integer from 1 to 4294967295"],
    );
    let bad = d.join("bad.exr");
    std::fs::write(
        &bad,
        b"v/1\x01\x00\x00\x00garbage that is not an EXR header",
    )
    .unwrap();
    let (code, err) = run(bin().arg("compare").arg(&bad).arg(&ok));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["bad.exr", "OpenEXR"]);
}

/// Row 14: `-P inner.X` without a nested integrator, and `-D` twice.
#[test]
fn row14_inner_without_nesting_is_an_error_and_the_last_define_wins() {
    let d = tmpdir("row14");
    let out = d.join("x.exr");
    let (code, err) = run(bin()
        .args([
            "render",
            "scenes/cornell-box.xml",
            "--integrator",
            "direct",
            "-P",
            "inner.max_depth=3",
            "-o",
        ])
        .arg(&out));
    assert_eq!(code, 1, "{err}");
    assert_says(
        &err,
        &["inner.max_depth", "'direct' has no nested integrator"],
    );
    assert!(!out.exists());
    let (code, err) = run(bin()
        .args([
            "render",
            "scenes/cornell-box.xml",
            "-D",
            "res=4",
            "-D",
            "res=8",
            "--spp",
            "1",
            "-q",
            "-o",
        ])
        .arg(&out));
    assert_eq!(code, 0, "{err}");
    let img = caustica::film::read_image(&out).unwrap();
    assert_eq!((img.width, img.height), (8, 8), "the last -D res wins");
}

/// Row 15: a sampler's rounding never gives fewer samples than asked.
#[test]
fn row15_sampler_rounding_is_never_smaller() {
    for sampler in ["stratified", "ldsampler"] {
        let (code, err) = run(bin().args([
            "render",
            "scenes/cornell-box.xml",
            "--sampler",
            sampler,
            "--spp",
            "4294967295",
        ]));
        assert_eq!(code, 1, "{err}");
        assert_says(
            &err,
            &[sampler, "beyond the largest count", "ask for at most"],
        );
        assert!(!err.contains("rounded up to 4294836225"), "{err}");
    }
}
