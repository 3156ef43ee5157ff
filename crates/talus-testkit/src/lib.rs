//! talus-testkit: helpers shared by the test suites (not published).
//!
//! * [`shared_dir`] finds the read-only data folder through `TALUS_SHARED` (default
//!   `../shared` from the workspace root). Tests that need it call [`shared_or_skip`], which
//!   prints why it skips when the folder is missing.
//! * [`corrupt`]: random corruptions of text data files for property tests.
//! * [`peak_abs`] and [`max_rel_to_peak`] express the comparisons the parity tests use.

pub mod corrupt;

use std::path::{Path, PathBuf};

/// The shared data folder, if present.
pub fn shared_dir() -> Option<PathBuf> {
    let p = match std::env::var_os("TALUS_SHARED") {
        Some(v) => PathBuf::from(v),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared"),
    };
    p.is_dir().then_some(p)
}

/// `shared/<rel>` if the shared folder and that file exist; otherwise prints a skip reason
/// naming the test and returns `None`.
pub fn shared_or_skip(test: &str, rel: &str) -> Option<PathBuf> {
    match shared_dir() {
        None => {
            eprintln!("SKIP {test}: shared data folder not found (set TALUS_SHARED)");
            None
        }
        Some(d) => {
            let p = d.join(rel);
            if p.exists() {
                Some(p)
            } else {
                eprintln!("SKIP {test}: {} not found", p.display());
                None
            }
        }
    }
}

/// Largest absolute value of a series (0 for an empty one).
pub fn peak_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// `max |a - b| / max(peak |b|, floor)`: the error relative to the reference's peak.
pub fn max_rel_to_peak(a: &[f64], b: &[f64], floor: f64) -> f64 {
    assert_eq!(a.len(), b.len(), "series of different lengths");
    let peak = peak_abs(b).max(floor);
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
        / peak
}
