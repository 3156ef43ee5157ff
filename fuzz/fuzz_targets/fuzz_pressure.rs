//! Fuzz target: `talus_pressure::read_from` (every pressure layout) returns a recording that
//! keeps the readers' promises (`crates/talus-pressure/tests/common/invariants.rs`, shared with
//! the property test `tests/corrupt.rs`) or an error naming the file and a line inside the
//! input; it never panics.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[allow(dead_code)]
#[path = "../../crates/talus-pressure/tests/common/invariants.rs"]
mod invariants;

fuzz_target!(|data: &[u8]| {
    let s = talus_pressure::PlateSettings {
        pitch_mm: Some([7.62, 5.08]),
        unit: Some(talus_pressure::Unit::Newton),
        rate_hz: Some(100.0),
    };
    let lines = String::from_utf8_lossy(data).lines().count();
    let verdict = match talus_pressure::read_from(data, "fuzz.txt", None, &s) {
        Ok(r) => invariants::check_recording(&r),
        Err(e) => invariants::check_error(&e, "fuzz.txt", lines),
    };
    if let Err(broken) = verdict {
        panic!("{broken}");
    }
});
