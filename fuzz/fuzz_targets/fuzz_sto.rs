//! Fuzz target: talus_io::parse_sto_bytes must return Ok or Err, never panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = talus_io::parse_sto_bytes(data, "fuzz.sto");
});
