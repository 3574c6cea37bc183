//! The obj reader from bytes (see caustica::fuzzing::obj).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    caustica::fuzzing::obj(data);
});
