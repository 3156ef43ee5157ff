//! The last step of every tool: no number that is not finite leaves a tool. Inputs pass the
//! readers' and the tools' checks (finite, bounded), but a computation can still overflow
//! (forces of 1e300 N times a lever arm, a path stretched to 1e200 m); rather than a NaN or an
//! infinity written to a file, the tool returns [`ToolError::NonFinite`] naming the quantity,
//! the column and the time of the first such value (frame by frame, columns in order).
//!
//! Values that are NaN by definition are not results and are not checked here: a missing
//! marker's error in IK (its per-marker errors are never written; the per-frame aggregates
//! skip it).

use talus_trial::{Series, Table, Trajectory};

use crate::ToolError;

/// `Err` at the first value of `table` that is not finite (frame-major order).
pub(crate) fn table(quantity: &str, table: &Table) -> Result<(), ToolError> {
    values(quantity, &table.labels, &table.time, &table.data)
}

/// `Err` at the first value of any series of `trajectory` that is not finite (q, then qd,
/// qdd and the standard deviations, each frame-major).
pub(crate) fn trajectory(quantity: &str, trajectory: &Trajectory) -> Result<(), ToolError> {
    for (series, name) in [
        (Series::Q, "q"),
        (Series::Qd, "qd"),
        (Series::Qdd, "qdd"),
        (Series::QStd, "standard deviation of q"),
        (Series::QdStd, "standard deviation of qd"),
        (Series::QddStd, "standard deviation of qdd"),
    ] {
        if let Some(v) = trajectory.series(series) {
            values(
                &format!("{quantity} ({name})"),
                trajectory.labels(),
                trajectory.time(),
                v,
            )?;
        }
    }
    Ok(())
}

/// `Err` at the first value of frame-major `data` (columns `labels`, rows at `time`) that is
/// not finite.
pub(crate) fn values(
    quantity: &str,
    labels: &[String],
    time: &[f64],
    data: &[f64],
) -> Result<(), ToolError> {
    let n = labels.len().max(1);
    match data.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(ToolError::NonFinite {
            quantity: quantity.to_string(),
            column: labels.get(i % n).cloned().unwrap_or_default(),
            time: time.get(i / n).copied().unwrap_or(f64::NAN),
            frame: i / n,
            value: data[i],
        }),
    }
}
