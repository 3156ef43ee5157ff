//! Fuzz target: talus_io::parse_c3d must return Ok or Err, never panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = talus_io::parse_c3d(data, "fuzz.c3d");
});
