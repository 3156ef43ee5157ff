//! Joint power: `P_k = tau_k * qd_k` per coordinate (thesis eq. 3.7; W for rotations in N m
//! times rad/s and for translations in N times m/s). Positive is generation, negative
//! absorption (NOTATION.md).
//!
//! The moments come from an inverse-dynamics output ([`crate::id::IdOutput::generalized_forces`])
//! or any table whose columns are `<coordinate>_moment`, `<coordinate>_force` or the coordinate
//! name itself; the speeds from a [`Trajectory`] with qd at the same frames.

use serde::{Deserialize, Serialize};
use talus_model::Model;
use talus_trial::{Diagnostics, Series, Table, Trajectory, WarningCode};

use crate::ToolError;
use crate::motion::result_table;

/// Largest difference between a moment row's time and the trajectory's (s) for the two to be
/// the same frame: files print times with 8 or more significant digits.
const TIME_TOLERANCE: f64 = 1e-9;

/// What joint power is computed from.
#[derive(Debug, Clone, Copy)]
pub struct PowerInput<'a> {
    /// Generalized forces (N m or N), one row per frame of `trajectory`.
    pub moments: &'a Table,
    /// Coordinates with their speeds (qd).
    pub trajectory: &'a Trajectory,
}

/// Settings of the power tool.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PowerSettings {
    /// The coordinates whose power is computed, in this order (`None`: every moment column
    /// that names a coordinate of the trajectory, in the table's order).
    pub coordinates: Option<Vec<String>>,
}

/// Result of [`run`].
#[derive(Debug, Clone, PartialEq)]
pub struct PowerOutput {
    /// Joint power per coordinate (W), columns `<coordinate>_power`; name `joint powers`.
    pub power: Table,
    /// Warnings: moment columns that name no coordinate of the model (ignored).
    pub diagnostics: Diagnostics,
}

/// The model coordinate a moment column is about: `<c>_moment`, `<c>_force` or `<c>`.
fn coordinate_of<'a>(label: &'a str, model: &Model) -> Option<&'a str> {
    [
        label.strip_suffix("_moment"),
        label.strip_suffix("_force"),
        Some(label),
    ]
    .into_iter()
    .flatten()
    .find(|n| model.find_coordinate(n).is_some())
}

/// Joint powers `tau * qd` of the coordinates asked for (module doc); moment columns are
/// matched to the coordinates of `model`, their speeds taken from the trajectory by name.
///
/// # Errors
/// [`ToolError::TrajectoryMissingSeries`] when the trajectory has no qd;
/// [`ToolError::TimeMismatch`] when the moments' rows are not the trajectory's frames (another
/// count, or a time more than 1e-9 s apart); [`ToolError::TrajectoryMissingCoordinate`] for a
/// moment's coordinate the trajectory lacks; [`ToolError::MissingMomentColumn`] when a
/// coordinate asked for has no moment column.
pub fn run(
    model: &Model,
    input: &PowerInput,
    settings: &PowerSettings,
) -> Result<PowerOutput, ToolError> {
    let (tab, tr) = (input.moments, input.trajectory);
    let qd = tr
        .series(Series::Qd)
        .ok_or(ToolError::TrajectoryMissingSeries {
            series: "speeds (qd)",
        })?;
    check_frames(tab, tr)?;
    let mut diagnostics = Diagnostics::default();
    let mut matched: Vec<(usize, usize, String)> = Vec::new(); // (column, coordinate, name)
    for (c, label) in tab.labels.iter().enumerate() {
        let Some(name) = coordinate_of(label, model) else {
            diagnostics.warn(
                WarningCode::NotFound,
                Some(label),
                None,
                format!("moment column '{label}' names no coordinate of the model; ignored"),
            );
            continue;
        };
        let k = tr.labels().iter().position(|l| l == name).ok_or_else(|| {
            ToolError::TrajectoryMissingCoordinate {
                coordinate: name.to_string(),
            }
        })?;
        matched.push((c, k, name.to_string()));
    }
    let chosen: Vec<(usize, usize, String)> = match &settings.coordinates {
        None => matched,
        Some(names) => names
            .iter()
            .map(|n| {
                matched
                    .iter()
                    .find(|(_, _, m)| m == n)
                    .cloned()
                    .ok_or_else(|| ToolError::MissingMomentColumn {
                        coordinate: n.clone(),
                    })
            })
            .collect::<Result<_, _>>()?,
    };
    let nq = tr.ncoords();
    let mut data = Vec::with_capacity(tr.nframes() * chosen.len());
    for f in 0..tr.nframes() {
        let row = tab.row(f);
        data.extend(chosen.iter().map(|(c, k, _)| row[*c] * qd[f * nq + k]));
    }
    let labels = chosen
        .iter()
        .map(|(_, _, n)| format!("{n}_power"))
        .collect();
    let power = result_table("joint powers", labels, tr.time(), data);
    crate::finite::table("joint power", &power)?;
    Ok(PowerOutput { power, diagnostics })
}

/// The moments' rows must be the trajectory's frames.
fn check_frames(tab: &Table, tr: &Trajectory) -> Result<(), ToolError> {
    let n = tab.nrows().max(tr.nframes());
    for f in 0..n {
        let a = tab.time.get(f).copied().unwrap_or(f64::NAN);
        let b = tr.time().get(f).copied().unwrap_or(f64::NAN);
        let same = (a - b).abs() <= TIME_TOLERANCE;
        if !same {
            return Err(ToolError::TimeMismatch {
                what: "moments",
                frame: f,
                found: a,
                expected: b,
            });
        }
    }
    Ok(())
}
