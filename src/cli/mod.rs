//! Checks of the command line done before any work: numeric flags with their
//! rule (also for negative numbers, which clap would otherwise answer with
//! its "use '-- -1'" tip), `-D`/`-P` assignments, output paths that must be
//! writable before a render starts, and the memory a render will need; the
//! scene loading and worker threads every subcommand shares, and one module
//! per subcommand.

pub mod compare;
pub mod converge;
pub mod crosscheck;
pub mod info;
pub mod render;

use std::path::{Path, PathBuf};

use caustica::accel;
use caustica::memory::Need;
use caustica::scene::{load_scene, IntegratorSpec, Scene, Value};

use crate::SceneArgs;

/// `println!` for the subcommands' results: a reader that closed the pipe
/// (`caustica compare A B | head -1`) ends the program quietly with success,
/// as the tools it is piped into expect, instead of `println!`'s panic; any
/// other write failure (a full disk behind a redirect) is an error and exit 1.
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::cli::write_stdout(format_args!("{}\n", format_args!($($arg)*)))
    };
}
pub(crate) use outln;

/// `print!` with [`outln!`]'s handling of a closed or failing standard output.
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::cli::write_stdout(format_args!($($arg)*))
    };
}
pub(crate) use out;

/// Write `args` to standard output and flush; see [`outln!`].
pub fn write_stdout(args: std::fmt::Arguments) {
    use std::io::Write;
    let mut o = std::io::stdout().lock();
    if let Err(e) = o.write_fmt(args).and_then(|()| o.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("error: cannot write to standard output: {e}");
        std::process::exit(1);
    }
}

/// Most worker threads accepted (`--threads`): far beyond any useful count,
/// and small enough that starting them is instant.
pub const MAX_THREADS: usize = 1024;

/// Most rays `crosscheck --rays` accepts (each is also checked against the
/// memory).
pub const MAX_RAYS: u64 = 1 << 32;

/// An integer flag in `lo..=hi`; the error states the rule.
fn integer_in(s: &str, lo: u64, hi: u64, what: &str) -> Result<u64, String> {
    let rule = || format!("expected {what}: an integer from {lo} to {hi}");
    let t = s.trim();
    match t.parse::<u64>() {
        Ok(v) if (lo..=hi).contains(&v) => Ok(v),
        _ => Err(rule()),
    }
}

/// `--threads`.
pub fn threads(s: &str) -> Result<usize, String> {
    integer_in(s, 1, MAX_THREADS as u64, "the number of worker threads").map(|v| v as usize)
}

/// `--spp`.
pub fn spp(s: &str) -> Result<u32, String> {
    integer_in(s, 1, u32::MAX as u64, "samples per pixel").map(|v| v as u32)
}

/// `--seed`.
pub fn seed(s: &str) -> Result<u64, String> {
    integer_in(s, 0, u64::MAX, "a seed")
}

/// `--rays`.
pub fn rays(s: &str) -> Result<usize, String> {
    integer_in(s, 1, MAX_RAYS, "the number of rays").map(|v| v as usize)
}

/// `--seeds`, `--steps` (converge).
pub fn count(s: &str) -> Result<usize, String> {
    integer_in(s, 1, 1 << 20, "a count").map(|v| v as usize)
}

/// `--exposure`: a finite number of stops.
pub fn exposure(s: &str) -> Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(v) if v.is_finite() && v.abs() <= 1000.0 => Ok(v),
        _ => Err("expected the exposure in stops: a finite number from -1000 to 1000".into()),
    }
}

/// `NAME=VALUE` assignments of `flag` (`-D` or `-P`). A name given twice
/// keeps its last value, as Mitsuba's `-D` does.
pub fn assignments(flag: &str, items: &[String]) -> Result<Vec<(String, String)>, String> {
    let mut out: Vec<(String, String)> = Vec::new();
    for s in items {
        match s.split_once('=') {
            Some((k, v)) if !k.trim().is_empty() => {
                out.retain(|(name, _)| name != k);
                out.push((k.to_string(), v.to_string()));
            }
            _ => {
                let shown: String = s.chars().take(60).collect();
                return Err(format!("{flag} {shown}: expected NAME=VALUE"));
            }
        }
    }
    Ok(out)
}

/// Integrators with a nested integrator (`-P inner.NAME=VALUE`).
const NESTING: &[&str] = &["irrcache"];

/// Apply `-P` assignments to the scene's integrator; values are typed
/// boolean, integer, float or string by their form.
pub fn apply_params(spec: &mut IntegratorSpec, params: &[String]) -> Result<(), String> {
    for (k, v) in assignments("-P", params)? {
        let value = match v.as_str() {
            "true" => Value::Boolean(true),
            "false" => Value::Boolean(false),
            _ => match (v.parse::<i64>(), v.parse::<f64>()) {
                (Ok(i), _) => Value::Integer(i),
                (_, Ok(f)) => Value::Float(f),
                _ => Value::String(v),
            },
        };
        // `inner.NAME` sets a parameter of the nested integrator (irrcache's
        // photon mapper by default).
        match k.strip_prefix("inner.") {
            Some(inner) => {
                if !NESTING.contains(&spec.kind.as_str()) {
                    return Err(format!(
                        "-P {k}: integrator '{}' has no nested integrator (only {} has one)",
                        spec.kind,
                        NESTING.join(", ")
                    ));
                }
                let nested = spec.nested.get_or_insert_with(|| {
                    Box::new(IntegratorSpec {
                        kind: "photonmapper".into(),
                        ..Default::default()
                    })
                });
                nested.props.set(inner.to_string(), value);
            }
            None => {
                spec.props.set(k, value);
            }
        }
    }
    Ok(())
}

/// The folder a file will be written into.
fn parent_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Refuse two outputs of one run that name the same file (`-o` and
/// `--report`, an `--aov` image, `--save-preprocess`): the later write would
/// replace the earlier one, and the image would be lost to a JSON report.
/// Each path's folder must exist ([`check_writable`] first); the folders are
/// compared canonically, so `./a.exr` and `a.exr` are the same file.
pub fn check_distinct(outputs: &[(&str, &Path)]) -> Result<(), String> {
    let key = output_key;
    for (i, (what_a, a)) in outputs.iter().enumerate() {
        for (what_b, b) in &outputs[i + 1..] {
            if key(a).is_some() && key(a) == key(b) {
                return Err(format!(
                    "{what_a} {} and {what_b} {} name the same file: the second write would replace the first; give each its own name",
                    a.display(),
                    b.display()
                ));
            }
        }
    }
    Ok(())
}

/// The file an output path names: its folder canonical, its own name as
/// given (an output replaces a symlink, never writes through it: every
/// write is a temporary file renamed into place).
fn output_key(p: &Path) -> Option<PathBuf> {
    let dir = parent_dir(p);
    let dir = std::fs::canonicalize(&dir).unwrap_or(dir);
    p.file_name().map(|n| dir.join(n))
}

/// Refuse an output that names the scene file being rendered (`--report
/// scene.xml` or `--save-preprocess scene.xml` replaced the scene with the
/// JSON report or the preprocess). Compared as [`check_distinct`] compares,
/// and against the file behind the scene's symlinks, which a write there
/// would replace.
pub fn check_not_scene(outputs: &[(&str, &Path)], scene: &Path) -> Result<(), String> {
    let names = [output_key(scene), std::fs::canonicalize(scene).ok()];
    for (what, p) in outputs {
        let k = output_key(p);
        if k.is_some() && names.contains(&k) {
            return Err(format!(
                "{what} {} names the scene file {}: the write would replace the scene; give the output its own name",
                p.display(),
                scene.display()
            ));
        }
    }
    Ok(())
}

/// Refuse an output path that cannot be written, before the work starts:
/// its folder must exist and take a new file, and the path must not be a
/// folder. `what` names the flag ("-o", "--report").
pub fn check_writable(path: &Path, what: &str) -> Result<(), String> {
    if path.is_dir() {
        return Err(format!(
            "{what} {}: is a folder; give a file name",
            path.display()
        ));
    }
    let dir = parent_dir(path);
    if dir.exists() && !dir.is_dir() {
        return Err(format!(
            "{what} {}: {} is a file, not a folder",
            path.display(),
            dir.display()
        ));
    }
    if !dir.is_dir() {
        return Err(format!(
            "{what} {}: the folder {} does not exist",
            path.display(),
            dir.display()
        ));
    }
    // A probe file beside the target: permissions, read-only mounts and
    // full disks all show here, before hours of rendering.
    let probe = dir.join(format!(".caustica-probe-{}", std::process::id()));
    match std::fs::write(&probe, b"") {
        Ok(()) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(format!(
            "{what} {}: cannot write into {}: {e}",
            path.display(),
            dir.display()
        )),
    }
}

/// The memory a render of `scene` will hold at once, per pixel: the film's
/// sums and counts (28 B), the active mask, one pass of tile results (28 B),
/// the image (12 B) and its encoding for the file (12 B); adaptive sampling's
/// statistics (2 x 24 B), the AOVs' hit sums (56 B) and images (12 B each),
/// and a filter's working copies (3 x 12 B).
pub fn check_film_memory(
    scene: &Scene,
    adaptive: bool,
    aovs: usize,
    filter: bool,
) -> Result<(), String> {
    let (w, h) = (scene.film.width as u64, scene.film.height as u64);
    let n = w * h;
    let mut need =
        Need::new()
            .add("film", n, 28 + 1)
            .add("pass", n, 28)
            .add("image and file", n, 24);
    if adaptive {
        need = need.add("adaptive statistics", n, 48);
    }
    if aovs > 0 {
        need = need.add("AOVs", n, 56 + 12 * aovs as u64);
    }
    if filter {
        need = need.add("filter", n, 36);
    }
    need.check(
        &format!("the {w} x {h} film"),
        "lower the resolution (-D res=... or the film's width and height)",
    )
}

/// The `-D` assignments.
pub fn parse_defines(d: &[String]) -> Result<Vec<(String, String)>, String> {
    assignments("-D", d)
}

/// The scene of `args`, with its `-D` values, its camera checked.
pub fn load(args: &SceneArgs) -> Result<Scene, String> {
    let defines = parse_defines(&args.defines)?;
    let scene = load_scene(&args.scene, &defines).map_err(|e| e.to_string())?;
    accel::check_point("the camera", scene.camera.to_world.w_axis.truncate())
        .map_err(|e| format!("{}: {e}", args.scene.display()))?;
    Ok(scene)
}

/// The worker threads of `--threads` (default: all cores).
pub fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool, String> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        if n == 0 {
            return Err("--threads must be at least 1".into());
        }
        b = b.num_threads(n);
    }
    b.build()
        .map_err(|e| format!("could not start the worker threads: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negative_and_huge_numbers_get_the_rule() {
        for bad in ["-1", "0", "100000", "x", "1e3"] {
            let e = threads(bad).unwrap_err();
            assert!(e.contains("from 1 to 1024"), "{bad}: {e}");
        }
        assert_eq!(threads("2"), Ok(2));
        assert!(spp("4611686018427387904")
            .unwrap_err()
            .contains("from 1 to 4294967295"));
        assert!(seed("-1").unwrap_err().contains("from 0 to"));
        assert!(rays("10000000000").unwrap_err().contains("4294967296"));
        assert!(exposure("nan").is_err() && exposure("inf").is_err());
        assert_eq!(exposure("-2.5"), Ok(-2.5));
    }

    #[test]
    fn the_last_assignment_wins() {
        let v = assignments("-D", &["res=4".into(), "spp=2".into(), "res=8".into()]).unwrap();
        assert_eq!(
            v,
            vec![("spp".into(), "2".into()), ("res".into(), "8".into())]
        );
        let e = assignments("-P", &["x".into()]).unwrap_err();
        assert!(e.starts_with("-P x"), "{e}");
    }

    #[test]
    fn inner_needs_an_integrator_with_one() {
        let mut s = IntegratorSpec {
            kind: "direct".into(),
            ..Default::default()
        };
        let e = apply_params(&mut s, &["inner.max_depth=3".into()]).unwrap_err();
        assert!(e.contains("'direct' has no nested integrator"), "{e}");
        s.kind = "irrcache".into();
        apply_params(&mut s, &["inner.max_depth=3".into()]).unwrap();
        assert!(s.nested.unwrap().props.values.contains_key("max_depth"));
    }
}
