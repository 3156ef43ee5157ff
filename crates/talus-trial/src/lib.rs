//! talus-trial: the in-memory data of a trial, shared by every talus tool.
//!
//! What a trial is made of, in one shape whatever file or device it came from:
//! * [`Table`]: the one labelled table (a time column and named columns) that every tool's
//!   tabular output is, and that `.sto`/`.mot` files hold (talus-io reads and writes it);
//! * [`Markers`]: marker trajectories in metres with a missing mask (from `.trc` or C3D);
//! * [`Loads`]: external loads per body (force, point, torque over time) from ExternalLoads
//!   files, force plates, or per-segment loads measured from plantar pressure;
//! * [`Trajectory`]: q, qd, qdd (and standard deviations) with coordinate labels and units;
//! * [`Diagnostics`]: per-frame status and residuals, and deduplicated warnings with codes and
//!   the marker, coordinate or element they concern.
//!
//! Each type checks its invariants when built (unique labels, finite increasing times, lengths
//! that agree) and says which label or frame breaks them ([`TrialError`]). Everything is
//! `serde`-serialisable, `Send + Sync`, and in SI units and radians; degrees and millimetres
//! exist only in files. This crate knows no model, no file format and no algorithm.

#![warn(missing_docs)]

mod diagnostics;
mod error;
mod loads;
mod markers;
mod table;
mod trajectory;

pub use diagnostics::{Diagnostics, FrameDiagnostic, FrameStatus, Warning, WarningCode};
pub use error::{ShapeError, TrialError};
pub use loads::{BodyLoad, GROUND, LoadSource, Loads};
pub use markers::Markers;
pub use table::{Table, TableMeta};
pub use trajectory::{CoordinateUnit, Series, Trajectory};

/// Labels must be unique.
fn check_labels(labels: &[String]) -> Result<(), TrialError> {
    let mut seen: std::collections::HashMap<&str, usize> =
        std::collections::HashMap::with_capacity(labels.len());
    for (i, l) in labels.iter().enumerate() {
        if let Some(&first) = seen.get(l.as_str()) {
            return Err(TrialError::DuplicateLabel {
                label: l.clone(),
                first,
                second: i,
            });
        }
        seen.insert(l, i);
    }
    Ok(())
}

/// Times must be finite and strictly increasing.
fn check_times(time: &[f64]) -> Result<(), TrialError> {
    for (i, &t) in time.iter().enumerate() {
        if !t.is_finite() || (i > 0 && t <= time[i - 1]) {
            return Err(TrialError::Time { frame: i, time: t });
        }
    }
    Ok(())
}
