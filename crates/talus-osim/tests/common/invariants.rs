//! What the ExternalLoads reader promises about what it returns, checked on the result,
//! independently of the reader's own code. Used by `tests/external_loads.rs` (the property test
//! on corrupted files) and by `fuzz/fuzz_targets/fuzz_external_loads.rs` (which includes this
//! file by path), so it depends on nothing but `talus_osim` and std.

use std::collections::HashSet;
use talus_osim::OsimError;
use talus_osim::setup::ExternalLoads;

/// The promises of an ExternalLoads reading: force names unique and given, bodies named, and
/// every enabled force applies something.
pub fn check_external_loads(x: &ExternalLoads) -> Result<(), String> {
    let mut seen = HashSet::new();
    for f in &x.forces {
        if !seen.insert(f.name.as_str()) {
            return Err(format!("external forces: label '{}' twice", f.name));
        }
        let named = [
            &f.name,
            &f.applied_to_body,
            &f.force_expressed_in_body,
            &f.point_expressed_in_body,
        ];
        if named.iter().any(|s| s.is_empty()) {
            return Err(format!("external force {f:?} has an empty name"));
        }
        if !f.is_disabled && f.force_identifier.is_none() && f.torque_identifier.is_none() {
            return Err(format!("external force '{}' applies nothing", f.name));
        }
    }
    Ok(())
}

/// An error names the file and a line of the text (up to one past its last, for "found end of
/// file"); `len` is the input's line count.
pub fn check_error(e: &OsimError, path: &str, len: usize) -> Result<(), String> {
    if e.path != path {
        return Err(format!("error names '{}', not '{path}': {e}", e.path));
    }
    if !e.to_string().starts_with(path) {
        return Err(format!("message does not start with the file: {e}"));
    }
    let line = e.line as usize;
    if line == 0 || line > len + 1 {
        return Err(format!("line {line} outside 1..={}: {e}", len + 1));
    }
    Ok(())
}
