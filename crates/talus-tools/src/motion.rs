//! Coordinate trajectories: a [`Table`] of coordinates matched to a model, the
//! [`Trajectory`] labels and units of a model's coordinates, and the labelled result tables
//! the tools build.
//!
//! # Matching a table to a model (every tool that reads coordinates: id, analyze, and
//! [`coordinates_from_table`])
//! A column matches a coordinate when its label is the coordinate's name or an OpenSim 4 state
//! path ending in `/<name>/value`; the first such column wins, later ones are unused. The
//! rule counts the model's *free* coordinates (not locked, not prescribed, not the dependent
//! of an enforced coupler: the ones a motion has to give) and the table's data columns:
//!
//! * a table that matches **none** of the free coordinates is refused
//!   ([`ToolError::CoordinatesUnmatched`]): it is the motion of another model, or another
//!   kind of file (its results would be the default pose, whatever the file holds);
//! * a table that matches **fewer than half** of the free coordinates **and** fewer than half
//!   of its own data columns is refused too: most of it is not this model's motion and most of
//!   the model would stand at its default pose;
//! * otherwise the coordinates it lacks are held at their default value (OpenSim's
//!   `Constant(default)`) and the tools warn about each one ([`CoordinateTrajectory::missing`]).
//!
//! So a motion of this model always passes (OpenSim's IK `.mot` of gait2354 matches all 23
//! coordinates); so does a motion that omits locked coordinates, a motion of a model before
//! its feet were replaced (most of the model, every column), a foot-only motion on a model
//! with more joints (every column), and an OpenSim 4 states file (every coordinate, among
//! speeds and muscle states).
//!
//! # Values
//! Every value of a matched column must be finite, and a rotational coordinate's value (after
//! the degrees-to-radians conversion) at most [`MAX_ROTATION_RAD`] = 10 turns (3600 degrees)
//! in magnitude ([`ToolError::CoordinateValue`], naming column, data row and time). Anatomical
//! joints stay within one turn, and the rotations of a free-floating pelvis or foot, unwrapped
//! over a lab trial, make a turn or two at most (a walk with a turn-around is half a turn); a
//! value ten times beyond that is corrupt data (a marker outlier sent one solver's pelvis tilt
//! to -10,500 degrees, 29 turns), not a pose to compute with.

use talus_model::{Model, MotionType};
use talus_trial::{CoordinateUnit, Series, Table, Trajectory, TrialError};

use crate::ToolError;

/// Largest magnitude of a rotational coordinate taken from a table (rad): 10 turns, 3600
/// degrees (module doc).
pub const MAX_ROTATION_RAD: f64 = 20.0 * std::f64::consts::PI;

/// How many names an error lists of a longer list.
const NAMES_SHOWN: usize = 6;

/// Coordinates of a model over time, in SI units and the model's q order.
#[derive(Debug, Clone, PartialEq)]
pub struct CoordinateTrajectory {
    /// Time of each frame (s).
    pub time: Vec<f64>,
    /// One row per frame, `model.nq()` values each (rad or m).
    pub q: Vec<Vec<f64>>,
    /// Coordinates the table did not have (held at their default value).
    pub missing: Vec<String>,
    /// Table columns that are not coordinates of the model (ignored).
    pub unused: Vec<String>,
}

/// The coordinate name a column label refers to: the label itself, or for OpenSim 4 state
/// paths (`/jointset/hip_r/hip_flexion_r/value`) the component before `/value`.
fn coordinate_of_label(label: &str) -> &str {
    if let Some(stripped) = label.strip_suffix("/value") {
        stripped.rsplit('/').next().unwrap_or(stripped)
    } else {
        label
    }
}

/// Whether a motion has to give coordinate `k`: not locked, not prescribed, not the dependent
/// of an enforced coupler.
fn is_free(model: &Model, k: usize) -> bool {
    let c = &model.coordinates()[k];
    !c.locked
        && c.prescribed.is_none()
        && !model
            .couplers()
            .iter()
            .any(|cp| cp.enforced && cp.dependent.index() == k)
}

/// `names` as a short list for a message: the first few, then how many more.
fn few(names: &[String]) -> String {
    let mut s = names
        .iter()
        .take(NAMES_SHOWN)
        .map(|n| format!("'{n}'"))
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > NAMES_SHOWN {
        s.push_str(&format!(" and {} more", names.len() - NAMES_SHOWN));
    }
    if s.is_empty() {
        s.push_str("none");
    }
    s
}

/// The columns of a table matched to a model's coordinates (module doc).
#[derive(Debug, Clone)]
struct ColumnMatch {
    /// Per coordinate (q order), the table column that gives it.
    column_of: Vec<Option<usize>>,
    /// Columns that are no coordinate (or a repeat), in table order.
    unused: Vec<String>,
    /// Coordinates without a column, q order.
    missing: Vec<String>,
    /// Per coordinate, the factor from the table's unit to SI (degrees to radians for
    /// rotational coordinates of a table in degrees).
    scale: Vec<f64>,
}

/// Matches the columns of `table` to the coordinates of `model` and checks the values of the
/// matched columns (module doc).
fn match_columns(model: &Model, table: &Table) -> Result<ColumnMatch, ToolError> {
    let nq = model.nq();
    let mut column_of = vec![None; nq];
    let mut unused = Vec::new();
    for (c, label) in table.labels.iter().enumerate() {
        match model.find_coordinate(coordinate_of_label(label)) {
            Some(id) if column_of[id.index()].is_none() => column_of[id.index()] = Some(c),
            _ => unused.push(label.clone()),
        }
    }
    let free: Vec<usize> = (0..nq).filter(|&k| is_free(model, k)).collect();
    let matched_free = free.iter().filter(|&&k| column_of[k].is_some()).count();
    let matched_columns = table.labels.len() - unused.len();
    if !free.is_empty()
        && (matched_free == 0
            || (2 * matched_free < free.len() && 2 * matched_columns < table.labels.len()))
    {
        let names = |ks: &[usize]| -> Vec<String> {
            ks.iter()
                .map(|&k| model.coordinates()[k].name.clone())
                .collect()
        };
        let unmatched_free: Vec<usize> = free
            .iter()
            .copied()
            .filter(|&k| column_of[k].is_none())
            .collect();
        return Err(ToolError::CoordinatesUnmatched {
            matched_free,
            free: free.len(),
            matched_columns,
            columns: table.labels.len(),
            unmatched_columns: few(&unused),
            model_coordinates: few(&names(&unmatched_free)),
        });
    }
    let missing = model
        .coordinates()
        .iter()
        .zip(&column_of)
        .filter(|(_, c)| c.is_none())
        .map(|(c, _)| c.name.clone())
        .collect();
    let in_degrees = table.meta.in_degrees.unwrap_or(false);
    let scale: Vec<f64> = model
        .coordinates()
        .iter()
        .map(|c| {
            if in_degrees && c.motion_type == MotionType::Rotational {
                std::f64::consts::PI / 180.0
            } else {
                1.0
            }
        })
        .collect();
    let nc = table.ncols();
    for (k, col) in column_of.iter().enumerate() {
        let Some(c) = *col else { continue };
        let coord = &model.coordinates()[k];
        let rotational = coord.motion_type == MotionType::Rotational;
        for r in 0..table.nrows() {
            let v = table.data[r * nc + c];
            check_value(
                &table.labels[c],
                rotational,
                v,
                v * scale[k],
                in_degrees,
                r,
                table.time[r],
            )?;
        }
    }
    Ok(ColumnMatch {
        column_of,
        unused,
        missing,
        scale,
    })
}

/// The value rule of the module doc for one value: `raw` as the table has it, `si` in rad or
/// m; `row` 0-based.
pub(crate) fn check_value(
    column: &str,
    rotational: bool,
    raw: f64,
    si: f64,
    in_degrees: bool,
    row: usize,
    time: f64,
) -> Result<(), ToolError> {
    let problem = if !si.is_finite() {
        Some("not a finite number".to_string())
    } else if rotational && si.abs() > MAX_ROTATION_RAD {
        Some(format!(
            "a rotation beyond 10 turns ({} {}), which is no joint angle",
            if in_degrees { 3600.0 } else { MAX_ROTATION_RAD },
            if in_degrees { "degrees" } else { "rad" }
        ))
    } else {
        None
    };
    match problem {
        None => Ok(()),
        Some(problem) => Err(ToolError::CoordinateValue {
            column: column.to_string(),
            row: row + 1,
            time,
            value: raw,
            problem,
        }),
    }
}

/// Matches the columns of `table` to the coordinates of `model` (module doc); rotational
/// coordinates are converted from degrees when the table says `inDegrees=yes` (as OpenSim's
/// `convertDegreesToRadians`, which converts only rotational coordinates). Coordinates the
/// table lacks are held at their default value.
///
/// # Errors
/// [`ToolError::CoordinatesUnmatched`] when the table matches none or too few of the model's
/// free coordinates; [`ToolError::CoordinateValue`] for a value that is not finite or a
/// rotation beyond [`MAX_ROTATION_RAD`].
pub fn coordinates_from_table(
    model: &Model,
    table: &Table,
) -> Result<CoordinateTrajectory, ToolError> {
    let nq = model.nq();
    let m = match_columns(model, table)?;
    let default = model.default_q();
    let q = (0..table.nrows())
        .map(|r| {
            let row = table.row(r);
            (0..nq)
                .map(|k| m.column_of[k].map_or(default[k], |c| row[c] * m.scale[k]))
                .collect()
        })
        .collect();
    Ok(CoordinateTrajectory {
        time: table.time.clone(),
        q,
        missing: m.missing,
        unused: m.unused,
    })
}

/// Column labels of generalized forces, OpenSim style: `<coordinate>_moment` for rotational
/// coordinates, `<coordinate>_force` otherwise, q order.
pub fn generalized_force_labels(model: &Model) -> Vec<String> {
    model
        .coordinates()
        .iter()
        .map(|c| {
            format!(
                "{}{}",
                c.name,
                if c.motion_type == MotionType::Rotational {
                    "_moment"
                } else {
                    "_force"
                }
            )
        })
        .collect()
}

/// A table named `name` with `labels`, `time` and frame-major `data` (`version=1`,
/// `inDegrees=no`).
pub(crate) fn result_table(name: &str, labels: Vec<String>, time: &[f64], data: Vec<f64>) -> Table {
    let mut t = Table::new(labels);
    t.meta.name = name.to_string();
    t.meta.version = Some(1);
    t.meta.in_degrees = Some(false);
    t.time = time.to_vec();
    t.data = data;
    t
}

/// The unit of a coordinate of `motion` type in a [`Trajectory`].
pub fn coordinate_unit(motion: MotionType) -> CoordinateUnit {
    match motion {
        MotionType::Rotational => CoordinateUnit::Radian,
        MotionType::Translational => CoordinateUnit::Metre,
        MotionType::Coupled => CoordinateUnit::None,
    }
}

/// The coordinate names and units of `model`, in q order (the labels of every trajectory a
/// tool makes).
pub fn model_coordinates(model: &Model) -> (Vec<String>, Vec<CoordinateUnit>) {
    model
        .coordinates()
        .iter()
        .map(|c| (c.name.clone(), coordinate_unit(c.motion_type)))
        .unzip()
}

/// A trajectory of the model's coordinates from frame-major q (`[f * nq + k]`).
pub(crate) fn trajectory_of(
    model: &Model,
    time: Vec<f64>,
    q: Vec<f64>,
) -> Result<Trajectory, TrialError> {
    let (labels, units) = model_coordinates(model);
    Trajectory::new(labels, units, time, q)
}

/// Coordinates processed as OpenSim's InverseDynamicsTool and AnalyzeTool do (padding and
/// low-pass filter when asked, quintic splines, values and derivatives at the output times),
/// in the model's q order; coordinates the table lacks are held at their defaults (speed and
/// acceleration 0).
#[derive(Debug, Clone, PartialEq)]
pub struct SplinedCoordinates {
    /// q, qd and qdd at the output times, labelled with the model's coordinates.
    pub trajectory: Trajectory,
    /// Coordinates the table did not have.
    pub missing: Vec<String>,
}

/// Runs the OpenSim coordinate pipeline ([`talus_signal::opensim_id_coordinate_pipeline`]) on
/// the table's columns that are coordinates of `model` (labels matched, and values checked,
/// as in [`coordinates_from_table`]).
///
/// # Errors
/// [`ToolError::CoordinatesUnmatched`] and [`ToolError::CoordinateValue`] as
/// [`coordinates_from_table`]; [`ToolError::CoordinateProcessing`] with the pipeline's error
/// (too few rows, bad time column, an empty time range, ...).
pub fn splined_coordinates(
    model: &Model,
    table: &Table,
    lowpass_cutoff_hz: f64,
    time_range: (f64, f64),
    spline_fit: talus_signal::SplineFit,
) -> Result<SplinedCoordinates, ToolError> {
    let nq = model.nq();
    let matched = match_columns(model, table)?;
    // (table column, q index) of every column that is a coordinate, in table order.
    let mut cols: Vec<(usize, usize)> = matched
        .column_of
        .iter()
        .enumerate()
        .filter_map(|(k, c)| c.map(|c| (c, k)))
        .collect();
    cols.sort_unstable();
    let missing = matched.missing;
    let columns: Vec<Vec<f64>> = cols
        .iter()
        .map(|(c, _)| (0..table.nrows()).map(|r| table.row(r)[*c]).collect())
        .collect();
    let coordinates = Table::from_columns(
        cols.iter().map(|(c, _)| table.labels[*c].clone()).collect(),
        table.time.clone(),
        &columns,
    )
    .map_err(TrialError::from)?;
    let options = talus_signal::IdCoordinateOptions {
        lowpass_cutoff_hz,
        time_range,
        in_degrees: table.meta.in_degrees.unwrap_or(false),
        rotational: cols
            .iter()
            .map(|(_, k)| model.coordinates()[*k].motion_type == MotionType::Rotational)
            .collect(),
        spline_fit,
    };
    let p = talus_signal::opensim_id_coordinate_pipeline(&coordinates, &options)
        .map_err(|source| ToolError::CoordinateProcessing { source })?;
    let nf = p.time.len();
    let default = model.default_q();
    let spread = |src: &Vec<Vec<f64>>, fill: &dyn Fn(usize) -> f64| -> Vec<f64> {
        let mut v = Vec::with_capacity(nf * nq);
        for f in 0..nf {
            let row = v.len();
            v.extend((0..nq).map(fill));
            for (j, (_, k)) in cols.iter().enumerate() {
                v[row + *k] = src[j][f];
            }
        }
        v
    };
    let q = spread(&p.q, &|k| default[k]);
    let qd = spread(&p.qd, &|_| 0.0);
    let qdd = spread(&p.qdd, &|_| 0.0);
    let trajectory = trajectory_of(model, p.time, q)?
        .with(Series::Qd, qd)
        .and_then(|t| t.with(Series::Qdd, qdd))
        .map_err(TrialError::from)?;
    Ok(SplinedCoordinates {
        trajectory,
        missing,
    })
}
