//! The ply reader from bytes (see caustica::fuzzing::ply).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    caustica::fuzzing::ply(data);
});
