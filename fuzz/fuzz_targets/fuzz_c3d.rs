//! Fuzz target: `talus_io::parse_c3d` returns data that keeps the readers' promises (the
//! checks of `crates/talus-io/tests/common/invariants.rs`, shared with the property test) or an
//! error naming the file and a place inside the input; it never panics.
#![no_main]

use libfuzzer_sys::fuzz_target;

// Each target uses the checks of its own format.
#[allow(dead_code)]
#[path = "../../crates/talus-io/tests/common/invariants.rs"]
mod invariants;

fuzz_target!(|data: &[u8]| {
    let result = talus_io::parse_c3d(data, "fuzz.c3d");
    let verdict = match &result {
        Ok(v) => invariants::check_c3d(v),
        Err(e) => invariants::check_error(e, "fuzz.c3d", data.len()),
    };
    if let Err(broken) = verdict {
        panic!("{broken}");
    }
});
