//! The serialized reader from bytes (see caustica::fuzzing::serialized).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    caustica::fuzzing::serialized(data);
});
