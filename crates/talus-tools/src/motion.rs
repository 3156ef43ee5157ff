//! Coordinate trajectories: a [`talus_io::Table`] of coordinates matched to a model.

use talus_io::Table;
use talus_model::{Model, MotionType};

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
