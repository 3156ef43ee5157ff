//! Inverse kinematics: OpenSim-equivalent per-frame IK ([`frame`]), a Kalman smoother over a
//! whole trial ([`kalman`]) and marker weights from inter-marker distances ([`weights`]).
//!
//! # The problem (both methods)
//! Marker tasks `i` (a model marker matched by name to a `.trc` column, weight `w_i`) and
//! coordinate tasks `c` (target `r_c`, weight `w_c`). Per frame, per-frame IK minimises OpenSim's
//! objective (Simbody's `Assembler` with a `Markers` goal of weight 1 and one `QValue` goal per
//! coordinate task, the common factor 1/2 dropped):
//!
//! `F(q) = sum_i w_i |x_i(q) - y_i|^2 / W + sum_c w_c (q_c - r_c)^2`, `W = sum_i w_i`,
//!
//! where the sums over markers run over the markers *present* in the frame (a NaN marker drops
//! out of both the sum and `W`, as in Simbody's `Markers::calcGoal`).
//!
//! # Which coordinates are solved for
//! * locked coordinates are held at their default value;
//! * prescribed coordinates follow their function of time;
//! * the dependent coordinate of an enforced [`talus_model::CoordinateCoupler`] is eliminated:
//!   `q_dep = f(q_indep)`, its Jacobian column is chained into the independent one, so the
//!   constraint holds exactly at every frame;
//! * every other coordinate is free; clamped ones are kept inside their range (projection
//!   with an active set).
//!
//! Units: SI inside (m, rad); the tables made by [`IkOutput::motion_table`] are in degrees for
//! rotational coordinates (`inDegrees=yes`), like OpenSim's `.mot`.

pub mod frame;
pub mod kalman;
pub mod weights;

pub use frame::{
    FrameResult, FrameSolver, IkSettings, marker_errors, objective, run_frame_ik,
    run_frame_ik_with, solve_frame,
};
pub use kalman::{KalmanOutput, KalmanSettings, run_kalman_ik};
pub use weights::{ImdCase, ImdWeightSettings, MarkerImd, apply_weights, imd_weight, imd_weights};

use talus_io::{Table, Trc};
use talus_model::{BodyId, CoordId, MarkerId, Model, MotionType, Vec3};

/// Why an IK run could not be done.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IkError {
    /// A coordinate task names a coordinate the model does not have.
    #[error("coordinate task '{0}': the model has no coordinate of that name")]
    UnknownCoordinate(String),
    /// A `from_file` coordinate task has no column in the coordinate data.
    #[error(
        "coordinate task '{0}': value_type from_file, but the coordinate data has no such column"
    )]
    MissingCoordinateData(String),
    /// No marker task can be used (no marker is both in the model and in the trial).
    #[error(
        "no usable marker: none of the {tasks} marker task(s) is both a model marker and a .trc column"
    )]
    NoMarkers {
        /// Number of marker tasks asked for.
        tasks: usize,
    },
    /// The time range selects no frame.
    #[error("time range {0} .. {1} s selects no frame of the trial")]
    EmptyRange(f64, f64),
    /// A length or value is inconsistent.
    #[error("{0}")]
    Invalid(String),
}

/// Where a coordinate task's target comes from (OpenSim's `IKCoordinateTask::value_type`).
#[derive(Debug, Clone, PartialEq)]
pub enum CoordinateValue {
    /// `default_value`: the coordinate's default value in the model.
    DefaultValue,
    /// `manual_value`: this value (rad or m).
    Manual(f64),
    /// `from_file`: one target per trial frame (rad or m), already evaluated at the frame
    /// times (OpenSim fits a quintic GCV spline to the coordinate file; see
    /// [`coordinate_targets_from_table`]).
    PerFrame(Vec<f64>),
}

/// A coordinate task by name, before it is matched to a model.
#[derive(Debug, Clone, PartialEq)]
pub struct CoordinateTaskSpec {
    /// Coordinate name.
    pub name: String,
    /// Weight (>= 0; 0 drops the task).
    pub weight: f64,
    /// Target.
    pub value: CoordinateValue,
}

/// Tasks by name: an OpenSim IKTaskSet (only the tasks with `apply = true`) or our own.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TaskSpec {
    /// Marker tasks `(name, weight)`. When `None`, every model marker that is a `.trc` column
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
    /// Column of the `.trc` (marker index) it is compared with.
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
}

impl CoordinateTask {
    /// The target at trial frame `frame` (rad or m).
    pub fn target(&self, model: &Model, frame: usize) -> f64 {
        match &self.value {
            CoordinateValue::DefaultValue => model.coordinate(self.coord).default_value,
            CoordinateValue::Manual(v) => *v,
            CoordinateValue::PerFrame(v) => v.get(frame).copied().unwrap_or(f64::NAN),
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
    /// Everything that was ignored or looks wrong (unknown names, markers never seen, ...).
    pub warnings: Vec<String>,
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

    /// Matches `spec` to `model` and to the marker names of a trial (`trc_names`, in `.trc`
    /// column order).
    ///
    /// Marker tasks whose marker is not in the model, or not in the trial, are left out with a
    /// warning (OpenSim ignores them silently); trial markers without a task are ignored (as
    /// OpenSim). Coordinate tasks on locked, prescribed or coupled-dependent coordinates are
    /// left out with a warning (OpenSim drops tasks on locked coordinates too).
    ///
    /// # Errors
    /// [`IkError::UnknownCoordinate`] for a coordinate task naming no coordinate;
    /// [`IkError::Invalid`] for a negative or non-finite weight; [`IkError::NoMarkers`] when
    /// no marker task can be used.
    pub fn new(model: &Model, trc_names: &[String], spec: &TaskSpec) -> Result<IkTasks, IkError> {
        let mut warnings = Vec::new();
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
                return Err(IkError::Invalid(format!(
                    "marker task '{name}': weight {w} is not a finite number >= 0"
                )));
            }
            if *w == 0.0 {
                continue;
            }
            let Some(id) = model.find_marker(name) else {
                warnings.push(format!(
                    "marker task '{name}': the model has no marker of that name; ignored"
                ));
                continue;
            };
            let Some(col) = trc_names.iter().position(|n| n == name) else {
                warnings.push(format!(
                    "marker task '{name}': the marker file has no such marker; ignored"
                ));
                continue;
            };
            if markers.iter().any(|m: &MarkerTask| m.marker == id) {
                warnings.push(format!(
                    "marker task '{name}' given twice; the first is used"
                ));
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
            return Err(IkError::NoMarkers {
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
                return Err(IkError::Invalid(format!(
                    "coordinate task '{}': weight {} is not a finite number >= 0",
                    t.name, t.weight
                )));
            }
            let Some(id) = model.find_coordinate(&t.name) else {
                return Err(IkError::UnknownCoordinate(t.name.clone()));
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
                }),
                _ => warnings.push(format!(
                    "coordinate task '{}': the coordinate is locked, prescribed or coupled; task ignored",
                    t.name
                )),
            }
        }
        Ok(IkTasks {
            markers,
            coordinates,
            roles,
            free,
            bounds,
            warnings,
        })
    }

    /// The observed positions of the marker tasks at `frame` of `trc` (m; NaN = missing), in
    /// task order.
    pub fn observations(&self, trc: &Trc, frame: usize) -> Vec<Vec3> {
        self.markers
            .iter()
            .map(|m| match trc.marker(frame, m.trc_index) {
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

    /// Warnings about the trial: marker tasks whose marker is never present.
    pub fn check_trial(&self, trc: &Trc, frames: std::ops::Range<usize>) -> Vec<String> {
        let mut w = Vec::new();
        for m in &self.markers {
            let seen = frames
                .clone()
                .filter(|&f| trc.marker(f, m.trc_index).is_some())
                .count();
            if seen == 0 {
                w.push(format!(
                    "marker '{}' is missing (NaN) in every frame of the trial; it does not contribute",
                    m.name
                ));
            }
        }
        w
    }
}

/// Matches `from_file` coordinate data to the trial's times: the column called `name` (or
/// `/.../name/value`) of `table`, degrees converted for rotational coordinates when the table
/// says `inDegrees=yes`, fitted with a quintic GCV spline (as OpenSim's `GCVSplineSet(5, ...)`)
/// and evaluated at `times` (s).
///
/// # Errors
/// [`IkError::MissingCoordinateData`] if the column is absent; [`IkError::Invalid`] if the
/// spline cannot be fitted (too few rows, non-increasing time).
pub fn coordinate_targets_from_table(
    model: &Model,
    table: &Table,
    name: &str,
    times: &[f64],
) -> Result<Vec<f64>, IkError> {
    let col = table
        .labels
        .iter()
        .position(|l| {
            l == name
                || l.strip_suffix("/value")
                    .and_then(|s| s.rsplit('/').next())
                    .is_some_and(|s| s == name)
        })
        .ok_or_else(|| IkError::MissingCoordinateData(name.to_string()))?;
    let scale = match (model.find_coordinate(name), table.meta.in_degrees) {
        (Some(id), Some(true)) if model.coordinate(id).motion_type == MotionType::Rotational => {
            std::f64::consts::PI / 180.0
        }
        _ => 1.0,
    };
    let nc = table.ncols();
    let y: Vec<f64> = (0..table.nrows())
        .map(|r| table.data[r * nc + col] * scale)
        .collect();
    let spline = talus_signal::GcvSpline::opensim(&table.time, &y, 5)
        .map_err(|e| IkError::Invalid(format!("coordinate data for '{name}': {e}")))?;
    Ok(times.iter().map(|&t| spline.value(t)).collect())
}

/// Per-frame diagnostics of an IK run.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameDiagnostics {
    /// Time (s).
    pub time: f64,
    /// Solver iterations (per-frame IK) or iterated-EKF iterations (Kalman, forward pass).
    pub iterations: usize,
    /// True if the convergence criteria were met (per-frame IK); always true for Kalman.
    pub converged: bool,
    /// Objective `F(q)` of the module doc at the solution (m^2 for the marker part).
    pub objective: f64,
    /// `sum_i |e_i|^2` over present markers (m^2), as OpenSim's `total_squared_error`.
    pub total_squared_error: f64,
    /// `sqrt(total / n)`, n = markers present (m).
    pub rms: f64,
    /// Largest marker error (m).
    pub max: f64,
    /// Task index of the marker with the largest error (None if no marker present).
    pub worst: Option<usize>,
    /// Markers present in the frame.
    pub markers_used: usize,
    /// Markers rejected by the innovation gate (Kalman only), task indices.
    pub gated: Vec<usize>,
}

/// Result of an IK run over a trial.
#[derive(Debug, Clone, PartialEq)]
pub struct IkOutput {
    /// Coordinate names in q order.
    pub names: Vec<String>,
    /// Motion type per coordinate.
    pub motion: Vec<MotionType>,
    /// Time of each output frame (s).
    pub time: Vec<f64>,
    /// Trial frame index of each output frame.
    pub frames: Vec<usize>,
    /// q per frame (rad or m), `model.nq()` values each.
    pub q: Vec<Vec<f64>>,
    /// Per-frame diagnostics.
    pub diagnostics: Vec<FrameDiagnostics>,
    /// Marker task names, in task order (diagnostics refer to them by index).
    pub marker_names: Vec<String>,
    /// Warnings (tasks ignored, markers never seen, frames not converged, gated markers).
    pub warnings: Vec<String>,
}

fn to_degrees(motion: &[MotionType], row: &[f64]) -> Vec<f64> {
    row.iter()
        .zip(motion)
        .map(|(v, m)| {
            if *m == MotionType::Rotational {
                v.to_degrees()
            } else {
                *v
            }
        })
        .collect()
}

fn opensim_motion_meta(table: &mut Table, name: &str) {
    table.meta.name = name.to_string();
    table.meta.version = Some(1);
    table.meta.in_degrees = Some(true);
    table.meta.comments = vec![
        "Units are S.I. units (second, meters, Newtons, ...)".into(),
        "If the header above contains a line with 'inDegrees', this indicates whether rotational values are in degrees (yes) or radians (no).".into(),
    ];
}

impl IkOutput {
    /// The coordinates as OpenSim's IK `.mot`: name `Coordinates`, `inDegrees=yes`, rotational
    /// coordinates in degrees, translations in m, columns in q order.
    pub fn motion_table(&self) -> Table {
        let mut t = Table::new(self.names.clone());
        for (time, q) in self.time.iter().zip(&self.q) {
            t.time.push(*time);
            t.data.extend(to_degrees(&self.motion, q));
        }
        opensim_motion_meta(&mut t, "Coordinates");
        t
    }

    /// OpenSim's `<name>_ik_marker_errors.sto`: `total_squared_error` (m^2),
    /// `marker_error_RMS`, `marker_error_max` (m) per frame, `inDegrees=no`.
    pub fn marker_error_table(&self) -> Table {
        let mut t = Table::new(vec![
            "total_squared_error".into(),
            "marker_error_RMS".into(),
            "marker_error_max".into(),
        ]);
        for d in &self.diagnostics {
            t.time.push(d.time);
            t.data.extend([d.total_squared_error, d.rms, d.max]);
        }
        t.meta.name = "Model Marker Errors from IK".into();
        t.meta.version = Some(1);
        t.meta.in_degrees = Some(false);
        t
    }

    /// Per-frame diagnostics as tab-separated text with a header line: time, iterations,
    /// converged, objective, total_squared_error (m^2), rms_m, max_m, worst_marker,
    /// markers_used, gated (comma-separated names).
    pub fn diagnostics_text(&self) -> String {
        let mut s = String::from(
            "time\titerations\tconverged\tobjective\ttotal_squared_error\trms_m\tmax_m\tworst_marker\tmarkers_used\tgated\n",
        );
        for d in &self.diagnostics {
            let worst = d
                .worst
                .and_then(|i| self.marker_names.get(i))
                .map_or("-", |s| s.as_str());
            let gated: Vec<&str> = d
                .gated
                .iter()
                .filter_map(|&i| self.marker_names.get(i).map(|s| s.as_str()))
                .collect();
            s.push_str(&format!(
                "{}\t{}\t{}\t{:.9e}\t{:.9e}\t{:.9e}\t{:.9e}\t{}\t{}\t{}\n",
                d.time,
                d.iterations,
                u8::from(d.converged),
                d.objective,
                d.total_squared_error,
                d.rms,
                d.max,
                worst,
                d.markers_used,
                if gated.is_empty() {
                    "-".to_string()
                } else {
                    gated.join(",")
                }
            ));
        }
        s
    }
}

/// The output frames of a trial for a time range (OpenSim: the rows nearest to the start and
/// end times, clipped to the trial).
///
/// # Errors
/// [`IkError::EmptyRange`] if the range selects nothing or the trial is empty.
pub fn frame_range(trc: &Trc, time_range: (f64, f64)) -> Result<std::ops::Range<usize>, IkError> {
    let n = trc.nframes();
    if n == 0 {
        return Err(IkError::EmptyRange(time_range.0, time_range.1));
    }
    let t0 = trc.time[0];
    let t1 = trc.time[n - 1];
    let start = time_range.0.max(t0);
    let end = time_range.1.min(t1);
    if end.is_nan() || start.is_nan() || end < start {
        return Err(IkError::EmptyRange(time_range.0, time_range.1));
    }
    let nearest = |t: f64| -> usize {
        let mut best = 0;
        for (i, ti) in trc.time.iter().enumerate() {
            if (ti - t).abs() < (trc.time[best] - t).abs() {
                best = i;
            }
        }
        best
    };
    let (a, b) = (nearest(start), nearest(end));
    if b < a {
        return Err(IkError::EmptyRange(time_range.0, time_range.1));
    }
    Ok(a..b + 1)
}
