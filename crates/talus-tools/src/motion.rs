//! Coordinate trajectories: a [`Table`] of coordinates matched to a model, the
//! [`Trajectory`] labels and units of a model's coordinates, and the labelled result tables
//! the tools build.

use talus_model::{Model, MotionType};
use talus_trial::{CoordinateUnit, Series, Table, Trajectory, TrialError};

use crate::ToolError;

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

/// Matches the columns of `table` to the coordinates of `model`; rotational coordinates are
/// converted from degrees when the table says `inDegrees=yes` (as OpenSim's
/// `convertDegreesToRadians`, which converts only rotational coordinates).
pub fn coordinates_from_table(model: &Model, table: &Table) -> CoordinateTrajectory {
    let nq = model.nq();
    let in_degrees = table.meta.in_degrees.unwrap_or(false);
    let mut column_of = vec![None; nq];
    let mut unused = Vec::new();
    for (c, label) in table.labels.iter().enumerate() {
        match model.find_coordinate(coordinate_of_label(label)) {
            Some(id) if column_of[id.index()].is_none() => column_of[id.index()] = Some(c),
            _ => unused.push(label.clone()),
        }
    }
    let missing = model
        .coordinates()
        .iter()
        .zip(&column_of)
        .filter(|(_, c)| c.is_none())
        .map(|(c, _)| c.name.clone())
        .collect();
    let default = model.default_q();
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
    let q = (0..table.nrows())
        .map(|r| {
            let row = table.row(r);
            (0..nq)
                .map(|k| column_of[k].map_or(default[k], |c| row[c] * scale[k]))
                .collect()
        })
        .collect();
    CoordinateTrajectory {
        time: table.time.clone(),
        q,
        missing,
        unused,
    }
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
/// the table's columns that are coordinates of `model` (labels matched as in
/// [`coordinates_from_table`]).
///
/// # Errors
/// [`ToolError::CoordinateProcessing`] with the pipeline's error (too few rows, bad time
/// column, an empty time range, ...).
pub fn splined_coordinates(
    model: &Model,
    table: &Table,
    lowpass_cutoff_hz: f64,
    time_range: (f64, f64),
    spline_fit: talus_signal::SplineFit,
) -> Result<SplinedCoordinates, ToolError> {
    let nq = model.nq();
    // (table column, q index) of every column that is a coordinate, in table order.
    let mut cols: Vec<(usize, usize)> = Vec::new();
    for (c, label) in table.labels.iter().enumerate() {
        if let Some(id) = model.find_coordinate(coordinate_of_label(label))
            && !cols.iter().any(|(_, k)| *k == id.index())
        {
            cols.push((c, id.index()));
        }
    }
    let missing = model
        .coordinates()
        .iter()
        .enumerate()
        .filter(|(k, _)| !cols.iter().any(|(_, kk)| kk == k))
        .map(|(_, c)| c.name.clone())
        .collect();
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
