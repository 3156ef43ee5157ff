//! IK tasks: what the settings ask for ([`TaskSpec`]), matched to a model and a trial
//! ([`IkTasks`]), and the frames a time range selects.

use serde::{Deserialize, Serialize};
use talus_model::{BodyId, CoordId, MarkerId, Model, MotionType, Vec3};
use talus_trial::{Diagnostics, Markers, Table, WarningCode};

use crate::{TaskKind, ToolError};

/// Where a coordinate task's target comes from (OpenSim's `IKCoordinateTask::value_type`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CoordinateValue {
    /// `default_value`: the coordinate's default value in the model.
    DefaultValue,
    /// `manual_value`: this value (rad or m).
    Manual(f64),
    /// `from_file`: the coordinate's column of the coordinate table given to the tool, fitted
    /// with a quintic GCV spline and evaluated at the trial's frame times (as OpenSim; see
    /// [`coordinate_targets_from_table`]).
    FromFile,
}

/// A coordinate task by name, before it is matched to a model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoordinateTaskSpec {
    /// Coordinate name.
    pub name: String,
    /// Weight (>= 0; 0 drops the task).
    pub weight: f64,
    /// Target.
    pub value: CoordinateValue,
}

/// Tasks by name: an OpenSim IKTaskSet (only the tasks with `apply = true`) or our own.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TaskSpec {
    /// Marker tasks `(name, weight)`. When `None`, every model marker that is a trial marker
    /// is a task with weight 1.
    pub markers: Option<Vec<(String, f64)>>,
    /// Coordinate tasks.
    pub coordinates: Vec<CoordinateTaskSpec>,
}

/// A marker task matched to the model and to the trial.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerTask {
    /// Marker name.
    pub name: String,
    /// The model marker.
    pub marker: MarkerId,
    /// Its body.
    pub body: BodyId,
    /// Its location in the body frame (m).
    pub location: Vec3,
    /// Index of the trial marker (in [`Markers::labels`]) it is compared with.
    pub trc_index: usize,
    /// Weight (> 0).
    pub weight: f64,
}

/// A coordinate task matched to the model.
#[derive(Debug, Clone, PartialEq)]
pub struct CoordinateTask {
    /// Coordinate name.
    pub name: String,
    /// The coordinate.
    pub coord: CoordId,
    /// Weight (> 0).
    pub weight: f64,
    /// Target.
    pub value: CoordinateValue,
    /// `from_file` targets, one per trial frame (rad or m; empty for the other values and
    /// until [`IkTasks::resolve_from_file`]).
    pub per_frame: Vec<f64>,
}

impl CoordinateTask {
    /// The target at trial frame `frame` (rad or m); NaN for a `from_file` target not resolved.
    pub fn target(&self, model: &Model, frame: usize) -> f64 {
        match &self.value {
            CoordinateValue::DefaultValue => model.coordinate(self.coord).default_value,
            CoordinateValue::Manual(v) => *v,
            CoordinateValue::FromFile => self.per_frame.get(frame).copied().unwrap_or(f64::NAN),
        }
    }
}

/// How each coordinate is determined.
#[derive(Debug, Clone, PartialEq)]
pub enum CoordinateRole {
    /// Solved for; its index among the free coordinates.
    Free(usize),
    /// Locked at this value (the default value).
    Locked(f64),
    /// Prescribed: its function of time.
    Prescribed,
    /// Dependent of the enforced coupler with this index in `model.couplers()`.
    Coupled(usize),
}

/// Marker and coordinate tasks matched to a model and a trial, plus the coordinate roles.
#[derive(Debug, Clone, PartialEq)]
pub struct IkTasks {
    /// Marker tasks in use (model marker and trc column both exist, weight > 0).
    pub markers: Vec<MarkerTask>,
    /// Coordinate tasks in use (weight > 0, coordinate free).
    pub coordinates: Vec<CoordinateTask>,
    /// Role of each coordinate (length `model.nq()`).
    pub roles: Vec<CoordinateRole>,
    /// q indices of the free coordinates, in q order.
    pub free: Vec<usize>,
    /// Lower and upper bound per free coordinate (infinite unless clamped).
    pub bounds: Vec<[f64; 2]>,
    /// Everything that was ignored or looks wrong (unknown names, tasks given twice, ...).
    pub diagnostics: Diagnostics,
}

impl IkTasks {
    /// The input contract of one frame's solve: `q_init` has one entry per coordinate, `obs`
    /// one per marker task, `targets` one per coordinate task (panics naming the expected size).
    #[track_caller]
    pub fn check_frame_inputs(&self, model: &Model, obs: &[Vec3], targets: &[f64], q_init: &[f64]) {
        assert_eq!(q_init.len(), model.nq(), "q_init must have nq entries");
        assert_eq!(
            obs.len(),
            self.markers.len(),
            "one observation per marker task"
        );
        assert_eq!(
            targets.len(),
            self.coordinates.len(),
            "one target per coordinate task"
        );
    }

    /// Matches `spec` to `model` and to the marker names of a trial (`trc_names`, in the
    /// order of [`Markers::labels`]).
    ///
    /// Marker tasks whose marker is not in the model, or not in the trial, are left out with a
    /// warning (OpenSim ignores them silently); trial markers without a task are ignored (as
    /// OpenSim). Coordinate tasks on locked, prescribed or coupled-dependent coordinates are
    /// left out with a warning (OpenSim drops tasks on locked coordinates too).
    ///
    /// # Errors
    /// [`ToolError::UnknownCoordinate`] for a coordinate task naming no coordinate;
    /// [`ToolError::TaskWeight`] for a negative or non-finite weight; [`ToolError::NoMarkers`]
    /// when no marker task can be used.
    pub fn new(model: &Model, trc_names: &[String], spec: &TaskSpec) -> Result<IkTasks, ToolError> {
        let mut warnings = Diagnostics::default();
        let requested: Vec<(String, f64)> = match &spec.markers {
            Some(m) => m.clone(),
            None => model
                .markers()
                .iter()
                .filter(|m| trc_names.iter().any(|n| n == &m.name))
                .map(|m| (m.name.clone(), 1.0))
                .collect(),
        };
        let mut markers = Vec::new();
        for (name, w) in &requested {
            if !(w.is_finite() && *w >= 0.0) {
                return Err(ToolError::TaskWeight {
                    task: TaskKind::Marker,
                    name: name.clone(),
                    weight: *w,
                });
            }
            if *w == 0.0 {
                continue;
            }
            let Some(id) = model.find_marker(name) else {
                warnings.warn(
                    WarningCode::NotFound,
                    Some(name),
                    None,
                    format!("marker task '{name}': the model has no marker of that name; ignored"),
                );
                continue;
            };
            let Some(col) = trc_names.iter().position(|n| n == name) else {
                warnings.warn(
                    WarningCode::NotFound,
                    Some(name),
                    None,
                    format!("marker task '{name}': the marker file has no such marker; ignored"),
                );
                continue;
            };
            if markers.iter().any(|m: &MarkerTask| m.marker == id) {
                warnings.warn(
                    WarningCode::Other,
                    Some(name),
                    None,
                    format!("marker task '{name}' given twice; the first is used"),
                );
                continue;
            }
            let mk = &model.markers()[id.index()];
            markers.push(MarkerTask {
                name: name.clone(),
                marker: id,
                body: mk.body,
                location: mk.location,
                trc_index: col,
                weight: *w,
            });
        }
        if markers.is_empty() {
            return Err(ToolError::NoMarkers {
                tasks: requested.len(),
            });
        }

        let nq = model.nq();
        let mut roles = vec![CoordinateRole::Free(0); nq];
        for (k, c) in model.coordinates().iter().enumerate() {
            if c.locked {
                roles[k] = CoordinateRole::Locked(c.default_value);
            } else if c.prescribed.is_some() {
                roles[k] = CoordinateRole::Prescribed;
            }
        }
        for (ci, cp) in model.couplers().iter().enumerate() {
            if cp.enforced && matches!(roles[cp.dependent.index()], CoordinateRole::Free(_)) {
                roles[cp.dependent.index()] = CoordinateRole::Coupled(ci);
            }
        }
        let mut free = Vec::new();
        let mut bounds = Vec::new();
        for k in 0..nq {
            if let CoordinateRole::Free(_) = roles[k] {
                roles[k] = CoordinateRole::Free(free.len());
                free.push(k);
                let c = &model.coordinates()[k];
                bounds.push(if c.clamped && c.range[0] <= c.range[1] {
                    c.range
                } else {
                    [f64::NEG_INFINITY, f64::INFINITY]
                });
            }
        }

        let mut coordinates = Vec::new();
        for t in &spec.coordinates {
            if !(t.weight.is_finite() && t.weight >= 0.0) {
                return Err(ToolError::TaskWeight {
                    task: TaskKind::Coordinate,
                    name: t.name.clone(),
                    weight: t.weight,
                });
            }
            let Some(id) = model.find_coordinate(&t.name) else {
                return Err(ToolError::UnknownCoordinate {
                    coordinate: t.name.clone(),
                });
            };
            if t.weight == 0.0 {
                continue;
            }
            match roles[id.index()] {
                CoordinateRole::Free(_) => coordinates.push(CoordinateTask {
                    name: t.name.clone(),
                    coord: id,
                    weight: t.weight,
                    value: t.value.clone(),
                    per_frame: Vec::new(),
                }),
                _ => warnings.warn(
                    WarningCode::Unsupported,
                    Some(&t.name),
                    None,
                    format!(
                        "coordinate task '{}': the coordinate is locked, prescribed or coupled; task ignored",
                        t.name
                    ),
                ),
            }
        }
        Ok(IkTasks {
            markers,
            coordinates,
            roles,
            free,
            bounds,
            diagnostics: warnings,
        })
    }

    /// Evaluates the `from_file` coordinate tasks' targets at `times` (s, the trial's frame
    /// times) from `table` ([`coordinate_targets_from_table`]).
    ///
    /// # Errors
    /// [`ToolError::NoCoordinateData`] when a task is `from_file` and `table` is `None`; the
    /// errors of [`coordinate_targets_from_table`].
    pub fn resolve_from_file(
        &mut self,
        model: &Model,
        table: Option<&Table>,
        times: &[f64],
    ) -> Result<(), ToolError> {
        for c in &mut self.coordinates {
            if c.value == CoordinateValue::FromFile {
                let table = table.ok_or_else(|| ToolError::NoCoordinateData {
                    coordinate: c.name.clone(),
                })?;
                c.per_frame = coordinate_targets_from_table(model, table, &c.name, times)?;
            }
        }
        Ok(())
    }

    /// The observed positions of the marker tasks at `frame` of `trial` (m; NaN = missing), in
    /// task order.
    pub fn observations(&self, trial: &Markers, frame: usize) -> Vec<Vec3> {
        self.markers
            .iter()
            .map(|m| match trial.position(frame, m.trc_index) {
                Some(p) => Vec3::new(p[0], p[1], p[2]),
                None => Vec3::repeat(f64::NAN),
            })
            .collect()
    }

    /// Coordinate-task targets at trial frame `frame`, in task order (rad or m).
    pub fn coordinate_targets(&self, model: &Model, frame: usize) -> Vec<f64> {
        self.coordinates
            .iter()
            .map(|c| c.target(model, frame))
            .collect()
    }

    /// Fills the non-free coordinates of `q` (locked, prescribed at time `t`, coupled).
    pub fn complete_q(&self, model: &Model, q: &mut [f64], t: f64) {
        for (k, r) in self.roles.iter().enumerate() {
            match r {
                CoordinateRole::Locked(v) => q[k] = *v,
                CoordinateRole::Prescribed => {
                    if let Some(f) = &model.coordinates()[k].prescribed {
                        q[k] = f.value(t);
                    }
                }
                _ => {}
            }
        }
        // Couplers in model order (a chain is resolved when listed parent-first).
        for cp in model.couplers() {
            if let CoordinateRole::Coupled(_) = self.roles[cp.dependent.index()] {
                q[cp.dependent.index()] = cp.function.value(q[cp.independent.index()]);
            }
        }
    }

    /// Warns about the trial in `out`: marker tasks whose marker is never present in `frames`.
    pub fn check_trial(
        &self,
        trial: &Markers,
        frames: std::ops::Range<usize>,
        out: &mut Diagnostics,
    ) {
        for m in &self.markers {
            let seen = frames
                .clone()
                .filter(|&f| !trial.is_missing(f, m.trc_index))
                .count();
            if seen == 0 {
                out.warn(
                    WarningCode::MarkerNeverSeen,
                    Some(&m.name),
                    None,
                    format!(
                        "marker '{}' is missing (NaN) in every frame of the trial; it does not contribute",
                        m.name
                    ),
                );
            }
        }
    }
}

/// Matches `from_file` coordinate data to the trial's times: the column called `name` (or
/// `/.../name/value`) of `table`, degrees converted for rotational coordinates when the table
/// says `inDegrees=yes`, fitted with a quintic GCV spline (as OpenSim's `GCVSplineSet(5, ...)`)
/// and evaluated at `times` (s).
///
/// # Errors
/// [`ToolError::MissingCoordinateColumn`] if the column is absent;
/// [`ToolError::CoordinateValue`] for a value that is not finite or a rotation beyond
/// [`crate::motion::MAX_ROTATION_RAD`] (the rule of [`crate::motion`]);
/// [`ToolError::CoordinateSpline`] if the spline cannot be fitted (too few rows,
/// non-increasing time).
pub fn coordinate_targets_from_table(
    model: &Model,
    table: &Table,
    name: &str,
    times: &[f64],
) -> Result<Vec<f64>, ToolError> {
    let col = table
        .labels
        .iter()
        .position(|l| {
            l == name
                || l.strip_suffix("/value")
                    .and_then(|s| s.rsplit('/').next())
                    .is_some_and(|s| s == name)
        })
        .ok_or_else(|| ToolError::MissingCoordinateColumn {
            coordinate: name.to_string(),
        })?;
    let rotational = model
        .find_coordinate(name)
        .is_some_and(|id| model.coordinate(id).motion_type == MotionType::Rotational);
    let in_degrees = table.meta.in_degrees == Some(true);
    let scale = if rotational && in_degrees {
        std::f64::consts::PI / 180.0
    } else {
        1.0
    };
    let nc = table.ncols();
    let mut y = Vec::with_capacity(table.nrows());
    for r in 0..table.nrows() {
        let raw = table.data[r * nc + col];
        crate::motion::check_value(
            &table.labels[col],
            rotational,
            raw,
            raw * scale,
            in_degrees,
            r,
            table.time[r],
        )?;
        y.push(raw * scale);
    }
    let spline = talus_signal::GcvSpline::opensim(&table.time, &y, 5).map_err(|source| {
        ToolError::CoordinateSpline {
            coordinate: name.to_string(),
            source,
        }
    })?;
    Ok(times.iter().map(|&t| spline.value(t)).collect())
}

/// The output frames of a trial for a time range (OpenSim: the rows nearest to the start and
/// end times, clipped to the trial).
///
/// # Errors
/// [`ToolError::EmptyMarkerRange`] if the range selects nothing or the trial is empty.
pub fn frame_range(
    trial: &Markers,
    time_range: (f64, f64),
) -> Result<std::ops::Range<usize>, ToolError> {
    let empty = || ToolError::EmptyMarkerRange {
        start: time_range.0,
        end: time_range.1,
    };
    let time = trial.time();
    let n = time.len();
    if n == 0 {
        return Err(empty());
    }
    let t0 = time[0];
    let t1 = time[n - 1];
    let start = time_range.0.max(t0);
    let end = time_range.1.min(t1);
    if end.is_nan() || start.is_nan() || end < start {
        return Err(empty());
    }
    let nearest = |t: f64| -> usize {
        let mut best = 0;
        for (i, ti) in time.iter().enumerate() {
            if (ti - t).abs() < (time[best] - t).abs() {
                best = i;
            }
        }
        best
    };
    let (a, b) = (nearest(start), nearest(end));
    if b < a {
        return Err(empty());
    }
    Ok(a..b + 1)
}
