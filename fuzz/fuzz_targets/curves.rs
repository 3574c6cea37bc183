//! The curves reader from bytes (see caustica::fuzzing::curves).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    caustica::fuzzing::curves(data);
});
