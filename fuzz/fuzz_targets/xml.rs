//! The scene reader from a string (`load_scene_str`). Relative file names
//! resolve against `scenes/`, so the seeds' meshes load.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        caustica::fuzzing::xml(text);
    }
});
