//! Hostile inputs that a byte fuzzer (`fuzz/`) does not reach: structure
//! across files and sizes announced in headers, run end to end through the
//! binary so that a stack overflow or an allocation abort shows as a signal
//! (a test process of its own would die with it). Each asserts exit status
//! 1 (2 where clap's value parser refuses a flag), what the message names,
//! and that no output was written or clobbered.
//!
//! The announced-size cases run under `ulimit -v` (2 GiB of address space):
//! a reader that allocated what its header claims (tens of GiB to TiB) would
//! abort on the failed allocation instead of refusing the file.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::{assert_says, files_in};

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_caustica"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn tmpdir(name: &str) -> common::TempDir {
    common::TempDir::new("hostile-structure", name)
}

/// Exit code and stderr; a death by signal fails the test with stderr.
fn run(c: &mut Command) -> (i32, String) {
    let o = c.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    let code = o
        .status
        .code()
        .unwrap_or_else(|| panic!("killed by a signal ({:?}): {err}", o.status));
    (code, err)
}

/// `caustica ARGS` under a shell that first runs `limits` (`ulimit ...`).
/// The shell `exec`s caustica, so its exit status is caustica's (a signal
/// shows as 128 + its number).
fn run_limited(limits: &str, args: &[&str]) -> (i32, String) {
    let mut line = format!("{limits}; exec \"$0\"");
    for i in 0..args.len() {
        line += &format!(" \"${}\"", i + 1);
    }
    let o = Command::new("sh")
        .arg("-c")
        .arg(line)
        .arg(env!("CARGO_BIN_EXE_caustica"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    let code = o.status.code().unwrap_or(-1);
    assert!(
        (0..128).contains(&code),
        "ended by a signal ({code}): {err}"
    );
    (code, err)
}

fn write(d: &Path, name: &str, text: &str) -> PathBuf {
    let p = d.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn render(scene: &Path, out: &Path) -> Command {
    let mut c = bin();
    c.arg("render")
        .arg(scene)
        .args(["-D", "res=8", "--spp", "1", "-o"])
        .arg(out);
    c
}

/// 100,000 nested elements: a recursive reader without a depth limit would
/// overflow its stack (an abort, SIGSEGV); the loader refuses the nesting
/// at its limit with the place.
#[test]
fn nesting_100k_deep_is_an_error_not_a_stack_overflow() {
    let d = tmpdir("deep");
    let n = 100_000;
    let deep = format!(
        r#"<scene version="3.0.0">{}{}</scene>"#,
        r#"<shape type="sphere">"#.repeat(n),
        "</shape>".repeat(n)
    );
    let scene = write(&d, "deep.xml", &deep);
    let out = d.join("o.exr");
    let (code, err) = run(&mut render(&scene, &out));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["deep.xml:1:", "nested more than"]);
    // Unknown elements nested as deep inside a transform.
    let deep = format!(
        r#"<scene version="3.0.0"><shape type="sphere"><transform name="to_world">{}{}</transform></shape></scene>"#,
        "<a>".repeat(n),
        "</a>".repeat(n)
    );
    let scene = write(&d, "deep2.xml", &deep);
    let (code, err) = run(&mut render(&scene, &out));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["deep2.xml:1:", "<transform>", "found <a>"]);
    assert_eq!(files_in(&d), ["deep.xml", "deep2.xml"]);
}

/// `<include>` cycles, of two files and of a file including itself: the
/// cycle is named, not followed until the stack or the memory runs out.
#[test]
fn include_cycles_are_named() {
    let d = tmpdir("include");
    let a = write(
        &d,
        "a.xml",
        r#"<scene version="3.0.0"><include filename="b.xml"/></scene>"#,
    );
    write(
        &d,
        "b.xml",
        r#"<scene version="3.0.0">
    <include filename="a.xml"/>
</scene>"#,
    );
    let me = write(
        &d,
        "me.xml",
        r#"<scene version="3.0.0"><include filename="me.xml"/></scene>"#,
    );
    let out = d.join("o.exr");
    let (code, err) = run(&mut render(&a, &out));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["b.xml:2:5", "<include> cycle", "a.xml includes"]);
    let (code, err) = run(&mut render(&me, &out));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["me.xml:1:", "<include> cycle"]);
    assert!(!out.exists());
}

/// `$param` whose value refers to itself (in a `<default>` and in `-D`) or
/// to a parameter that refers back: refused at once (values are
/// substituted once), not expanded without end.
#[test]
fn self_referring_parameters_are_refused() {
    let d = tmpdir("param");
    let own = write(
        &d,
        "own.xml",
        r#"<scene version="3.0.0">
    <default name="r" value="$r"/>
    <shape type="sphere"><float name="radius" value="$r"/></shape>
</scene>"#,
    );
    let out = d.join("o.exr");
    let (code, err) = run(&mut render(&own, &out));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["own.xml:2:5", "refers to itself"]);
    let (code, err) = run(render(&own, &out).args(["-D", "r=$r"]));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["$r", "cannot refer to parameters"]);
    let (code, err) = run(bin().args([
        "render",
        "scenes/cornell-box.xml",
        "-D",
        "spp=$res",
        "-D",
        "res=$spp",
        "-o",
        out.to_str().unwrap(),
    ]));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["cornell-box.xml:", "cannot refer to parameters"]);
    assert!(!out.exists());
}

/// A film of 2^31 pixels and 2^40 samples per pixel: refused before any
/// allocation, with the size asked for and the bound.
#[test]
fn film_of_2_31_pixels_and_2_40_spp_are_refused_with_the_size() {
    let d = tmpdir("film");
    let out = d.join("o.exr");
    let (code, err) = run_limited(
        "ulimit -v 2097152",
        &[
            "render",
            "scenes/cornell-box.xml",
            "-D",
            "res=46341",
            "--spp",
            "1",
            "-o",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["46341 x 46341 = 2147488281 pixels", "2^28"]);
    let (code, err) = run(bin().args([
        "render",
        "scenes/cornell-box.xml",
        "--spp",
        "1099511627776",
        "-o",
        out.to_str().unwrap(),
    ]));
    assert_eq!(code, 2, "{err}");
    assert_says(&err, &["1099511627776", "--spp", "from 1 to 4294967295"]);
    let (code, err) = run(bin().args([
        "render",
        "scenes/cornell-box.xml",
        "-D",
        "spp=1099511627776",
        "-o",
        out.to_str().unwrap(),
    ]));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["cornell-box.xml:", "sample_count", "1099511627776"]);
    assert!(!out.exists());
}

/// `.vol`, PLY (binary and ASCII) and PFM (envmap and bitmap) headers that
/// announce 2^40 elements in files of a few hundred bytes: each refused
/// before allocating, naming the file, the count and the scene's line.
#[test]
fn headers_announcing_2_40_elements_in_small_files_are_refused() {
    let d = tmpdir("headers");
    let i32s = |v: &[i32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let mut vol = b"VOL\x03".to_vec();
    vol.extend(i32s(&[1, 1 << 14, 1 << 14, 1 << 12, 1]));
    vol.extend([0u8; 24 + 64]);
    std::fs::write(d.join("huge.vol"), &vol).unwrap();
    // 2^30 values (within the grid's bound of 2^31): the size check.
    let mut vol = b"VOL\x03".to_vec();
    vol.extend(i32s(&[1, 1 << 15, 1 << 15, 1, 1]));
    vol.extend([0u8; 24 + 64]);
    std::fs::write(d.join("big.vol"), &vol).unwrap();
    let ply = |format: &str| {
        format!(
            "ply\nformat {format} 1.0\nelement vertex 1099511627776\nproperty float x\nproperty float y\nproperty float z\n\
             element face 1099511627776\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n"
        )
    };
    write(&d, "bin.ply", &ply("binary_little_endian"));
    write(&d, "ascii.ply", &ply("ascii"));
    let mut pfm = b"PF\n1048576 1048576\n-1\n".to_vec();
    pfm.extend([0u8; 64]);
    std::fs::write(d.join("huge.pfm"), &pfm).unwrap();
    let mut pfm = b"PF\n16384 16384\n-1\n".to_vec();
    pfm.extend([0u8; 64]);
    std::fs::write(d.join("big.pfm"), &pfm).unwrap();
    let grid = |f: &str| {
        format!(
            r#"<scene version="3.0.0">
<shape type="cube"><bsdf type="null"/><medium type="heterogeneous" name="interior">
<volume type="gridvolume" name="sigma_t"><string name="filename" value="{f}"/></volume>
</medium></shape></scene>"#
        )
    };
    let mesh = |f: &str| {
        format!(
            r#"<scene version="3.0.0">
<shape type="ply"><string name="filename" value="{f}"/></shape></scene>"#
        )
    };
    let envmap = |f: &str| {
        format!(
            r#"<scene version="3.0.0">
<emitter type="envmap"><string name="filename" value="{f}"/></emitter></scene>"#
        )
    };
    let bitmap = |f: &str| {
        format!(
            r#"<scene version="3.0.0"><shape type="sphere"><bsdf type="diffuse">
<texture type="bitmap" name="reflectance"><string name="filename" value="{f}"/></texture></bsdf></shape></scene>"#
        )
    };
    let cases: [(String, &[&str]); 8] = [
        (
            grid("huge.vol"),
            &[
                "huge.vol",
                "16384 x 16384 x 4096 voxels",
                "more than 2147483648 values",
            ],
        ),
        (
            grid("big.vol"),
            &[
                "big.vol",
                "32768 x 32768 x 1 voxels",
                "needs 4294967344 bytes",
                "has 112",
            ],
        ),
        (
            mesh("bin.ply"),
            &[
                "bin.ply",
                "1099511627776 \"vertex\" elements",
                "truncated or corrupt",
            ],
        ),
        (
            mesh("ascii.ply"),
            &[
                "ascii.ply",
                "1099511627776 \"vertex\" elements",
                "truncated or corrupt",
            ],
        ),
        (
            envmap("huge.pfm"),
            &["huge.pfm", "1048576 x 1048576 pixels", "2^28"],
        ),
        (
            envmap("big.pfm"),
            &["big.pfm", "truncated", "need 3221225472 bytes", "found 64"],
        ),
        (
            bitmap("huge.pfm"),
            &["huge.pfm", "1048576 x 1048576 pixels", "2^28"],
        ),
        (
            bitmap("big.pfm"),
            &["big.pfm", "truncated", "need 3221225472 bytes"],
        ),
    ];
    let out = d.join("o.exr");
    for (k, (xml, words)) in cases.iter().enumerate() {
        let scene = write(&d, &format!("s{k}.xml"), xml);
        let (code, err) = run_limited(
            "ulimit -v 2097152",
            &[
                "render",
                scene.to_str().unwrap(),
                "--spp",
                "1",
                "-o",
                out.to_str().unwrap(),
            ],
        );
        assert_eq!(code, 1, "{err}");
        assert_says(&err, words);
        assert_says(&err, &[&format!("s{k}.xml:")]);
        assert!(!out.exists());
    }
}

/// An output in a read-only folder: refused before rendering, nothing
/// written. (Root writes into a folder without write permission, so as
/// root the folder is sysfs', which refuses every new file.)
#[test]
fn output_in_a_read_only_folder_is_refused_before_rendering() {
    use std::os::unix::fs::PermissionsExt;
    let d = tmpdir("readonly");
    let ro = d.join("ro");
    std::fs::create_dir(&ro).unwrap();
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
    let root = std::fs::write(ro.join("probe"), b"x").is_ok();
    let folder = if root {
        std::fs::remove_file(ro.join("probe")).unwrap();
        PathBuf::from("/sys")
    } else {
        ro.clone()
    };
    let out = folder.join("caustica-hostile.exr");
    let (code, err) = run(bin()
        .args([
            "render",
            "scenes/cornell-box.xml",
            "-D",
            "res=8",
            "--spp",
            "1",
            "-o",
        ])
        .arg(&out));
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["-o", "cannot write into", folder.to_str().unwrap()]);
    assert!(!err.contains("Mrays/s"), "no render ran: {err}");
    assert!(!out.exists());
    assert!(files_in(&ro).is_empty());
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
}

/// A write cut short by the file-size limit (`ulimit -f 16`, 8 KiB in dash's blocks; the
/// 64x64 EXR is 34 KB): an error naming the output, the previous file kept
/// and no half-written temporary file left beside it. Before caustica
/// caught SIGXFSZ the signal ended the process mid-write and left
/// `.img.exr.tmp-PID` behind.
#[test]
fn a_write_past_the_file_size_limit_is_an_error_and_leaves_no_half_file() {
    let d = tmpdir("fsize");
    let out = d.join("img.exr");
    std::fs::write(&out, b"the previous render").unwrap();
    let (code, err) = run_limited(
        "ulimit -f 16",
        &[
            "render",
            "scenes/cornell-box.xml",
            "-D",
            "res=64",
            "--spp",
            "4",
            "-o",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(code, 1, "{err}");
    assert_says(&err, &["img.exr", "could not write", "too large"]);
    assert_eq!(std::fs::read(&out).unwrap(), b"the previous render");
    assert_eq!(files_in(&d), ["img.exr"]);
}

/// A scene that names a device or a FIFO where a file belongs: `/dev/zero`
/// never ends (a reader that read to the end would take all the memory;
/// under `ulimit -v` it failed with "out of memory"), and opening a FIFO
/// blocks until something writes to it (a hang). Each reader refuses it as
/// not a regular file, with the scene's place and the file's name, and
/// without opening it; the scene runs under 2 GiB of address space and
/// `timeout` (a hang would be exit status 124).
#[test]
fn a_device_or_a_fifo_named_as_a_scene_file_is_refused_not_read() {
    let d = tmpdir("devices");
    let fifo = d.join("pipe.ply");
    let made = Command::new("mkfifo").arg(&fifo).status();
    if !made.is_ok_and(|s| s.success()) {
        eprintln!("no mkfifo: the FIFO cases are skipped");
    }
    // Named as an image by its extension, so that the envmap reader,
    // which picks the decoder by extension, opens it.
    std::os::unix::fs::symlink("/dev/zero", d.join("zero.exr")).unwrap();
    let shape = |t: &str, f: &str| {
        format!(r#"<shape type="{t}"><string name="filename" value="{f}"/></shape>"#)
    };
    let bitmap = |f: &str| {
        format!(
            r#"<shape type="sphere"><bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="{f}"/></texture></bsdf></shape>"#
        )
    };
    let grid = |f: &str| {
        format!(
            r#"<shape type="cube"><bsdf type="null"/><medium type="heterogeneous" name="interior"><volume type="gridvolume" name="sigma_t"><string name="filename" value="{f}"/></volume></medium></shape>"#
        )
    };
    let envmap = |f: &str| {
        format!(r#"<emitter type="envmap"><string name="filename" value="{f}"/></emitter>"#)
    };
    let fifo = fifo.to_str().unwrap();
    let zero_exr = d.join("zero.exr");
    let zero_exr = zero_exr.to_str().unwrap();
    let mut cases = vec![
        (shape("ply", "/dev/zero"), "/dev/zero"),
        (shape("obj", "/dev/zero"), "/dev/zero"),
        (shape("serialized", "/dev/zero"), "/dev/zero"),
        (shape("linearcurve", "/dev/zero"), "/dev/zero"),
        (bitmap("/dev/zero"), "/dev/zero"),
        (grid("/dev/zero"), "/dev/zero"),
        (envmap(zero_exr), "zero.exr"),
    ];
    if Path::new(fifo).exists() {
        cases.extend([
            (shape("ply", fifo), "pipe.ply"),
            (shape("linearcurve", fifo), "pipe.ply"),
            (bitmap(fifo), "pipe.ply"),
            (grid(fifo), "pipe.ply"),
        ]);
    }
    for (k, (body, name)) in cases.iter().enumerate() {
        let scene = write(
            &d,
            &format!("s{k}.xml"),
            &format!(r#"<scene version="3.0.0">{body}</scene>"#),
        );
        // `timeout` runs caustica in the shell's place (exit status 124 if
        // it is still running after 60 s); the `exec` that `run_limited`
        // appends is never reached.
        let (code, err) = run_limited(
            "ulimit -v 2097152; exec timeout 60 \"$0\" \"$@\"",
            &["info", scene.to_str().unwrap()],
        );
        assert_eq!(code, 1, "{body}: {err}");
        assert_says(&err, &[&format!("s{k}.xml:1:"), name, "not a regular file"]);
    }
}
