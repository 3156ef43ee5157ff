//! Fuzz target: talus_io::parse_trc_bytes must return Ok or Err, never panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = talus_io::parse_trc_bytes(data, "fuzz.trc");
});
