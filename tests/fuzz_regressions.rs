//! Every input the fuzzers (`fuzz/`, see `fuzz/README.md`) found to crash,
//! hang or abort a reader, replayed through the same entry points
//! (`caustica::fuzzing`): each must return within the time limit without a
//! panic. One folder per target under `tests/fuzz_regressions/`.

use std::path::Path;
use std::sync::mpsc;
use std::time::Duration;

/// Far above what any of these inputs takes (milliseconds), and well below
/// the libFuzzer timeout that flagged the hangs.
const LIMIT: Duration = Duration::from_secs(20);

fn replay(target: &str, run: fn(&[u8])) -> usize {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fuzz_regressions")
        .join(target);
    let mut n = 0;
    let mut entries: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file() && p.file_name().is_some_and(|n| n != ".keep"))
        .collect();
    entries.sort();
    for p in entries {
        let bytes = std::fs::read(&p).unwrap();
        let (tx, rx) = mpsc::channel();
        let name = p.display().to_string();
        std::thread::spawn(move || {
            let r = std::panic::catch_unwind(|| run(&bytes));
            let _ = tx.send(r.is_ok());
        });
        match rx.recv_timeout(LIMIT) {
            Ok(true) => {}
            Ok(false) => panic!("{name}: the {target} reader panicked"),
            Err(_) => panic!("{name}: the {target} reader took over {LIMIT:?}"),
        }
        n += 1;
    }
    n
}

fn text(f: fn(&str)) -> impl Fn(&[u8]) {
    move |b| {
        if let Ok(s) = std::str::from_utf8(b) {
            f(s)
        }
    }
}

#[test]
fn xml_regressions() {
    replay("xml", |b| text(caustica::fuzzing::xml)(b));
}

#[test]
fn value_regressions() {
    replay("value", |b| text(caustica::fuzzing::value)(b));
}

#[test]
fn obj_regressions() {
    replay("obj", caustica::fuzzing::obj);
}

#[test]
fn ply_regressions() {
    replay("ply", caustica::fuzzing::ply);
}

#[test]
fn image_regressions() {
    replay("image", caustica::fuzzing::image);
}

#[test]
fn serialized_regressions() {
    replay("serialized", caustica::fuzzing::serialized);
}
