//! Fuzz target: talus_io::parse_external_loads must return Ok or Err, never panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let _ = talus_io::parse_external_loads(&text, "fuzz.xml");
});
