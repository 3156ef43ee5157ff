//! Fuzz target: `talus_io::parse_trc_bytes` returns data that keeps the readers' promises (the
//! checks of `crates/talus-io/tests/common/invariants.rs`, shared with the property test) or an
//! error naming the file and a place inside the input; it never panics.
#![no_main]

use libfuzzer_sys::fuzz_target;

// Each target uses the checks of its own format.
#[allow(dead_code)]
#[path = "../../crates/talus-io/tests/common/invariants.rs"]
mod invariants;

fuzz_target!(|data: &[u8]| {
    let result = talus_io::parse_trc_bytes(data, "fuzz.trc");
    let verdict = match &result {
        Ok(v) => invariants::check_trc(v),
        Err(e) => {
            invariants::check_error(e, "fuzz.trc", String::from_utf8_lossy(data).lines().count())
        }
    };
    if let Err(broken) = verdict {
        panic!("{broken}");
    }
});
