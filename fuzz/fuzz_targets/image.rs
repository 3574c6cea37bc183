//! The image reader from bytes (see caustica::fuzzing::image).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    caustica::fuzzing::image(data);
});
