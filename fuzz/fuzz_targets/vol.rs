//! The vol reader from bytes (see caustica::fuzzing::vol).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    caustica::fuzzing::vol(data);
});
