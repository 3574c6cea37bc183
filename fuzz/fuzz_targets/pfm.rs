//! The pfm reader from bytes (see caustica::fuzzing::pfm).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    caustica::fuzzing::pfm(data);
});
