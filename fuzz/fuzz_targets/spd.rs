//! The spd reader from bytes (see caustica::fuzzing::spd).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(s) = std::str::from_utf8(data) {
        caustica::fuzzing::spd(s);
    }
});
