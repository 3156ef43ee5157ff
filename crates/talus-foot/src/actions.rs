//! Expected muscle actions (`data/muscle_actions.csv`) against the model's moment arms.
//!
//! Every foot coordinate of one side is swept over its range (the others at their default
//! values) and every muscle's moment arm `r = -dL/dq` is compared with the sign the action
//! table expects: a plantarflexor at a `_pfdf` coordinate must have `r < 0` at every sample, a
//! muscle that does not cross a joint `r = 0` exactly. Indeterminate entries are reported, not
//! checked. A muscle whose moment arm on a foot coordinate is not zero but which the table does
//! not list is reported as unlisted (nothing is skipped silently). Documented exceptions are in
//! `data/muscle_action_deviations.csv` (README "Muscle actions").

use talus_dynamics::{Workspace, path_kinematics};
use talus_model::{CoordId, GeometryPath, Model};

use crate::data::{ACTION_DEVIATIONS, MUSCLE_ACTIONS, Table};
use crate::{FootError, Side, foot_coordinates};

/// The sign a muscle's moment arm should have at a coordinate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Expected {
    /// `r > 0`: the muscle moves the coordinate in its + direction.
    Positive,
    /// `r < 0`.
    Negative,
    /// The muscle does not cross the joint: `r = 0` exactly.
    NotCrossing,
    /// Not checked (the table's `?`).
    Indeterminate,
}

impl Expected {
    /// Whether moment arm `r` agrees.
    pub fn agrees(self, r: f64) -> bool {
        match self {
            Expected::Positive => r > 0.0,
            Expected::Negative => r < 0.0,
            Expected::NotCrossing => r == 0.0,
            Expected::Indeterminate => true,
        }
    }
}

/// The action-table column of a coordinate (its name without the side suffix): the 8-DOF
/// `chopart_antpos` (inversion of the midfoot) is read from `chopart_inev`.
pub fn action_column(coordinate_base: &str) -> &str {
    match coordinate_base {
        "chopart_antpos" => "chopart_inev",
        other => other,
    }
}

/// The expected sign of a table code in `column` (module doc of the CSV).
///
/// # Errors
/// [`FootError::Data`]-style message for a code the column does not allow.
pub fn expected_of(column: &str, code: &str) -> Result<Expected, String> {
    use Expected::{Indeterminate, Negative, NotCrossing, Positive};
    let kind = column.rsplit('_').next().unwrap_or("");
    Ok(match (kind, code) {
        (_, "0") => NotCrossing,
        (_, "?") => Indeterminate,
        ("pfdf", "P") | ("1r", "D") | ("5r", "P") => Negative,
        ("pfdf", "D") | ("1r", "P") | ("5r", "D") => Positive,
        ("inev", "I") | ("abad", "M") | ("obl", "S") => Positive,
        ("inev", "E") | ("abad", "L") | ("obl", "R") => Negative,
        _ => return Err(format!("code '{code}' is not allowed in column {column}")),
    })
}

/// One muscle at one coordinate: the table's code and the moment arms over the range.
#[derive(Debug, Clone, PartialEq)]
pub struct ActionCheck {
    /// Muscle name in the model (with side suffix).
    pub muscle: String,
    /// Coordinate name in the model.
    pub coordinate: String,
    /// The table's code (`P`, `D`, ..., `0`, `?`).
    pub code: String,
    /// The sign expected.
    pub expected: Expected,
    /// Moment arm at the default pose (m).
    pub neutral: f64,
    /// `(angle rad, moment arm m)` over the coordinate's range, the neutral pose included.
    pub samples: Curve,
}

impl ActionCheck {
    /// The sampled angles (rad) where the sign disagrees with the table.
    pub fn disagreeing_angles(&self) -> Vec<f64> {
        self.samples
            .iter()
            .filter(|(_, r)| !self.expected.agrees(*r))
            .map(|(a, _)| *a)
            .collect()
    }
    /// Whether the sign disagrees anywhere in the range.
    pub fn disagrees(&self) -> bool {
        !self.disagreeing_angles().is_empty()
    }
}

/// [`check_actions`]' result.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ActionReport {
    /// Every listed muscle present in the model at every foot coordinate of the side.
    pub checks: Vec<ActionCheck>,
    /// Muscles not in the table with a non-zero moment arm on a foot coordinate.
    pub unlisted: Vec<String>,
}

impl ActionReport {
    /// The checks whose sign disagrees somewhere.
    pub fn disagreements(&self) -> Vec<&ActionCheck> {
        self.checks.iter().filter(|c| c.disagrees()).collect()
    }
}

/// A muscle's name without the side suffix, if it has that side's suffix.
fn base_name(name: &str, side: Side) -> Option<&str> {
    name.strip_suffix(side.suffix())?.strip_suffix('_')
}

/// Every path-actuated element of `side` (path actuators and muscles): `(name, path)`.
pub fn side_muscles(model: &Model, side: Side) -> Vec<(&str, &GeometryPath)> {
    model
        .actuators()
        .iter()
        .map(|a| (a.name.as_str(), &a.path))
        .chain(model.muscles().iter().map(|m| (m.name.as_str(), &m.path)))
        .filter(|(n, _)| base_name(n, side).is_some())
        .collect()
}

/// The moment arm (m) of `path` about coordinate `c` at `q0` with `c` set to each angle.
pub fn moment_arm_curve(
    model: &Model,
    path: &GeometryPath,
    c: CoordId,
    q0: &[f64],
    angles: &[f64],
) -> Curve {
    let mut ws = Workspace::new(model);
    let zero = vec![0.0; model.nq()];
    let mut q = q0.to_vec();
    angles
        .iter()
        .map(|&a| {
            q[c.index()] = a;
            ws.update_positions(model, &q);
            (
                a,
                path_kinematics(model, &ws, path, &q, &zero).moment_arms[c.index()],
            )
        })
        .collect()
}

/// The angles (rad) sampled for coordinate `c`: its default value and `samples` (>= 2) evenly
/// spaced over its range, ascending.
pub fn sweep_angles(model: &Model, c: CoordId, samples: usize) -> Vec<f64> {
    let co = &model.coordinates()[c.index()];
    let [lo, hi] = co.range;
    let n = samples.max(2);
    let mut a: Vec<f64> = (0..n)
        .map(|k| lo + (hi - lo) * k as f64 / (n - 1) as f64)
        .collect();
    a.push(co.default_value);
    a.sort_by(f64::total_cmp);
    a.dedup();
    a
}

fn table() -> Result<Table, FootError> {
    Table::parse("muscle_actions.csv", MUSCLE_ACTIONS)
}

/// Compares every muscle of `side` at every foot coordinate of that side with the action table,
/// sampling each coordinate at its default and `samples` points over its range.
///
/// # Errors
/// [`FootError::InvalidOption`] for a foot coordinate (a name starting with a foot joint's) that
/// has no column (not a talus-foot model); [`FootError::Data`] for a malformed table.
pub fn check_actions(model: &Model, side: Side, samples: usize) -> Result<ActionReport, FootError> {
    let tab = table()?;
    let q0: Vec<f64> = model
        .coordinates()
        .iter()
        .map(|c| c.default_value)
        .collect();
    let coords = foot_coordinates(model, side);
    if let Some(first) = tab.iter().next() {
        for &c in &coords {
            let cname = &model.coordinates()[c.index()].name;
            if first
                .str(action_column(base_name(cname, side).unwrap_or(cname)))
                .is_err()
            {
                return Err(FootError::InvalidOption(format!(
                    "coordinate {cname} of {} is not a talus-foot coordinate (the action table has \
                     columns for ankle_pfdf, subtalar_inev, ..., metatarsophalangeal_abad)",
                    model.name
                )));
            }
        }
    }
    let sweeps: Vec<Vec<f64>> = coords
        .iter()
        .map(|&c| sweep_angles(model, c, samples))
        .collect();
    let aliases = extrinsic_aliases()?;
    let mut report = ActionReport::default();
    for (name, path) in side_muscles(model, side) {
        let base = base_name(name, side).unwrap_or(name);
        let base = aliases.get(base).map_or(base, String::as_str);
        let row = tab
            .iter()
            .find(|r| r.str("muscle").is_ok_and(|m| m == base));
        for (&c, angles) in coords.iter().zip(&sweeps) {
            let cname = &model.coordinates()[c.index()].name;
            let samples = moment_arm_curve(model, path, c, &q0, angles);
            let Some(row) = row else {
                if samples.iter().any(|(_, r)| *r != 0.0)
                    && !report.unlisted.iter().any(|u| u == name)
                {
                    report.unlisted.push(name.to_string());
                }
                continue;
            };
            let column = action_column(base_name(cname, side).unwrap_or(cname));
            let code = row.str(column)?;
            let expected = expected_of(column, code).map_err(|message| FootError::Data {
                file: "muscle_actions.csv".into(),
                line: row.line,
                field: column.into(),
                message,
            })?;
            let neutral = moment_arm_curve(model, path, c, &q0, &[q0[c.index()]])[0].1;
            report.checks.push(ActionCheck {
                muscle: name.to_string(),
                coordinate: cname.clone(),
                code: code.to_string(),
                expected,
                neutral,
                samples,
            });
        }
    }
    Ok(report)
}

/// Other hosts' names of the extrinsic muscles (`extrinsic_muscles.csv` aliases, e.g.
/// Rajagopal 2016's `tibant`) to the action table's.
fn extrinsic_aliases() -> Result<std::collections::HashMap<String, String>, FootError> {
    let t = Table::parse("extrinsic_muscles.csv", crate::data::EXTRINSIC)?;
    let mut out = std::collections::HashMap::new();
    for r in t.iter() {
        for a in r.str("aliases")?.split('|').filter(|a| *a != "-") {
            out.insert(a.to_string(), r.str("muscle")?.to_string());
        }
    }
    Ok(out)
}

/// A documented disagreement (`data/muscle_action_deviations.csv`).
#[derive(Debug, Clone, PartialEq)]
pub struct ActionDeviation {
    /// Muscle name without side suffix.
    pub muscle: String,
    /// Coordinate name without side suffix.
    pub coordinate: String,
    /// Why the model keeps it.
    pub reason: String,
}

/// The documented disagreements for a model label (`foot8`, `foot15`, `gait2354_foot8`,
/// `gait2354_foot15`).
///
/// # Errors
/// [`FootError::Data`] for a malformed file.
pub fn documented_deviations(model_label: &str) -> Result<Vec<ActionDeviation>, FootError> {
    let t = Table::parse("muscle_action_deviations.csv", ACTION_DEVIATIONS)?;
    let mut out = Vec::new();
    for r in t.iter() {
        if r.str("model")?.split('|').any(|m| m == model_label) {
            out.push(ActionDeviation {
                muscle: r.str("muscle")?.to_string(),
                coordinate: r.str("coordinate")?.to_string(),
                reason: r.str("reason")?.to_string(),
            });
        }
    }
    Ok(out)
}

/// `(angle rad, value)` samples of one quantity over a coordinate.
pub type Curve = Vec<(f64, f64)>;

/// The plantar-fascia bands of `side` (`PlantarFascia*`) over MTP dorsiflexion: for each band
/// its name and `(angle rad, strain L/L0 - 1)` at `angles` of `metatarsophalangeal_pfdf_<s>`,
/// every other coordinate at its default (README "Windlass").
///
/// # Errors
/// [`FootError::InvalidOption`] if the model has no such coordinate.
pub fn fascia_strain_curves(
    model: &Model,
    side: Side,
    angles: &[f64],
) -> Result<Vec<(String, Curve)>, FootError> {
    let cname = format!("metatarsophalangeal_pfdf_{}", side.suffix());
    let c = model
        .find_coordinate(&cname)
        .ok_or_else(|| FootError::InvalidOption(format!("the model has no coordinate {cname}")))?;
    let mut q = model.default_q();
    let mut ws = Workspace::new(model);
    let bands: Vec<_> = model
        .ligaments()
        .iter()
        .filter(|l| l.name.starts_with("PlantarFascia") && base_name(&l.name, side).is_some())
        .collect();
    let mut out: Vec<(String, Curve)> =
        bands.iter().map(|l| (l.name.clone(), Vec::new())).collect();
    for &a in angles {
        q[c.index()] = a;
        ws.update_positions(model, &q);
        for (l, (_, curve)) in bands.iter().zip(out.iter_mut()) {
            let len = talus_dynamics::path_length(model, &ws, &l.path, &q);
            curve.push((a, len / l.resting_length - 1.0));
        }
    }
    Ok(out)
}
