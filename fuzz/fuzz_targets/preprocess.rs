//! The preprocess reader from bytes (see caustica::fuzzing::preprocess).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    caustica::fuzzing::preprocess(data);
});
