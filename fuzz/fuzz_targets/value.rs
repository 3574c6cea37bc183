//! Spectrum and value parsing: the input is placed, XML-escaped, into the
//! value attributes of a scene (rgb, spectrum, float, integer, point,
//! vector, matrix, lookat, boolean).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        caustica::fuzzing::value(text);
    }
});
