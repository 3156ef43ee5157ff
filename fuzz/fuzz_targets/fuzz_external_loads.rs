//! Fuzz target: `talus_osim::setup::ExternalLoads::from_str` returns data that keeps the
//! reader's promises (the checks of `crates/talus-osim/tests/common/invariants.rs`, shared with
//! the property test) or an error naming the file and a line inside the input; it never panics.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../../crates/talus-osim/tests/common/invariants.rs"]
mod invariants;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let result = talus_osim::setup::ExternalLoads::from_str(&text, "fuzz.xml");
    let verdict = match &result {
        Ok(v) => invariants::check_external_loads(v),
        Err(e) => invariants::check_error(e, "fuzz.xml", text.lines().count()),
    };
    if let Err(broken) = verdict {
        panic!("{broken}");
    }
});
