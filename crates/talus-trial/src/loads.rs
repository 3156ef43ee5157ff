//! External loads on a model's bodies over time: ground reactions from force plates, the loads
//! of an OpenSim ExternalLoads file, or per-segment loads measured from plantar pressure.

use serde::{Deserialize, Serialize};

use crate::{ShapeError, TrialError, check_labels, check_times};

/// The frame a force, point or torque is expressed in: OpenSim's `*_expressed_in_body`.
pub const GROUND: &str = "ground";

/// Where a load came from (kept for reports and provenance).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LoadSource {
    /// An `<ExternalForce>` of an OpenSim ExternalLoads file and its data file's columns.
    ExternalLoads {
        /// The ExternalLoads file, as given.
        file: String,
        /// The data (`.mot`/`.sto`) file, as given.
        datafile: String,
    },
    /// A force plate of a C3D file (0-based plate index).
    ForcePlate {
        /// The C3D file, as given.
        file: String,
        /// 0-based plate index.
        plate: usize,
    },
    /// The share of one foot segment of a plate's reaction, split by plantar pressure.
    PressureSplit {
        /// The split method's name (`points`, `footprint`, `kinematic`).
        method: String,
    },
    /// Made by a program (a synthetic trial, a test).
    Synthetic,
}

/// One load applied to one body: a force through a point, and a torque, each sampled at the
/// times of the [`Loads`] it belongs to.
///
/// Units: force N, point m, torque N m. `force` and `torque` are expressed in
/// `force_expressed_in`, `point` in `point_expressed_in` (body names, or [`GROUND`]), as OpenSim's
/// ExternalForce; loads made by talus are in ground. A component that is `None` is not applied
/// (no force; the body's origin as point; no torque), as in OpenSim.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BodyLoad {
    /// Name of the load (unique within its [`Loads`]).
    pub name: String,
    /// Body the load acts on.
    pub body: String,
    /// Frame of `force` and `torque`.
    pub force_expressed_in: String,
    /// Frame of `point`.
    pub point_expressed_in: String,
    /// Force per frame (N).
    pub force: Option<Vec<[f64; 3]>>,
    /// Point of application per frame (m).
    pub point: Option<Vec<[f64; 3]>>,
    /// Torque per frame (N m).
    pub torque: Option<Vec<[f64; 3]>>,
    /// Where the load came from.
    pub source: LoadSource,
}

impl BodyLoad {
    /// A load in ground on `body`, with every component given.
    pub fn in_ground(
        name: impl Into<String>,
        body: impl Into<String>,
        force: Vec<[f64; 3]>,
        point: Vec<[f64; 3]>,
        torque: Vec<[f64; 3]>,
        source: LoadSource,
    ) -> BodyLoad {
        BodyLoad {
            name: name.into(),
            body: body.into(),
            force_expressed_in: GROUND.into(),
            point_expressed_in: GROUND.into(),
            force: Some(force),
            point: Some(point),
            torque: Some(torque),
            source,
        }
    }
}

/// Every external load of a trial, sampled at common times.
///
/// Invariants (checked by [`Loads::new`]): times finite and strictly increasing; load names
/// unique; every present component has one sample per time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Loads {
    time: Vec<f64>,
    loads: Vec<BodyLoad>,
}

impl Loads {
    /// Loads sampled at `time` (s).
    ///
    /// # Errors
    /// [`TrialError::Time`], [`TrialError::DuplicateLabel`] (load names), or a [`ShapeError`]
    /// naming the load and component whose length is not `time.len()`.
    pub fn new(time: Vec<f64>, loads: Vec<BodyLoad>) -> Result<Loads, TrialError> {
        check_times(&time)?;
        let names: Vec<String> = loads.iter().map(|l| l.name.clone()).collect();
        check_labels(&names)?;
        for l in &loads {
            for (what, v) in [
                ("force", &l.force),
                ("point", &l.point),
                ("torque", &l.torque),
            ] {
                if let Some(v) = v
                    && v.len() != time.len()
                {
                    return Err(ShapeError::Length {
                        what: format!("load '{}' {what}", l.name),
                        expected: time.len(),
                        found: v.len(),
                    }
                    .into());
                }
            }
        }
        Ok(Loads { time, loads })
    }

    /// No loads at all (inverse dynamics with gravity only).
    pub fn none() -> Loads {
        Loads {
            time: Vec::new(),
            loads: Vec::new(),
        }
    }

    /// Sample times (s).
    pub fn time(&self) -> &[f64] {
        &self.time
    }

    /// The loads, in order.
    pub fn loads(&self) -> &[BodyLoad] {
        &self.loads
    }

    /// True when there is no load.
    pub fn is_empty(&self) -> bool {
        self.loads.is_empty()
    }

    /// The sum of every load's force at frame `f` (N), for loads expressed in ground.
    ///
    /// # Panics
    /// If `f` is out of range.
    #[track_caller]
    pub fn total_force_in_ground(&self, f: usize) -> [f64; 3] {
        let mut s = [0.0; 3];
        for l in &self.loads {
            if l.force_expressed_in == GROUND
                && let Some(v) = &l.force
            {
                for k in 0..3 {
                    s[k] += v[f][k];
                }
            }
        }
        s
    }
}
