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
//! # The tool
//! [`run`] (or [`run_with_progress`]) takes the trial's [`Markers`] (and a coordinate
//! [`Table`] for `from_file` coordinate tasks) and [`IkSettings`]; `settings.method` chooses
//! per-frame IK or the Kalman smoother, `settings.weights` the task weights or IMD weights.
//! The [`IkOutput`] holds a [`Trajectory`] (q; the smoother adds qd, qdd and their standard
//! deviations), the per-frame marker errors and a [`Diagnostics`].
//!
//! # Outliers
//! Per-frame IK drops, frame by frame, a marker sample far beyond its usual residual and
//! solves the frame again without it (the robust rule of [`frame`], on by default,
//! [`FrameSettings::outliers`]; [`frame::OutlierRule::off`] gives OpenSim's IK); the smoother
//! down-weights markers by a Student-t likelihood and reports those whose normalised residual
//! exceeds `outlier_report` ([`kalman`]). Either way the marker is named in the frame's
//! diagnostics and in a [`WarningCode::Rejected`] warning, and left out of the frame's marker
//! errors. Every result is finite ([`ToolError::NonFinite`] otherwise).
//!
//! Units: SI inside (m, rad); the tables made by [`IkOutput::motion_table`] are in degrees for
//! rotational coordinates (`inDegrees=yes`), like OpenSim's `.mot`.

mod cycle;
pub mod frame;
mod hold;
pub mod kalman;
mod noise;
pub mod observe;
mod tasks;
pub mod weights;

pub use frame::{
    FrameResult, FrameSettings, FrameSolver, KeptBecause, KeptOutlier, OutlierRule, Rejection,
    RobustResult, marker_errors, objective, solve_frame,
};
pub use kalman::{CoordinateNoise, KalmanSettings, NoiseReport, NoiseSource};
pub use tasks::{
    CoordinateRole, CoordinateTask, CoordinateTaskSpec, CoordinateValue, IkTasks, MarkerTask,
    TaskSpec, coordinate_targets_from_table, frame_range,
};
pub use weights::{
    ImdCase, ImdWeightSettings, MarkerImd, apply_weights, foot_segments, imd_weight, imd_weights,
    weights_text,
};

use serde::{Deserialize, Serialize};
use talus_model::Model;
use talus_trial::{
    CoordinateUnit, Diagnostics, FrameDiagnostic, FrameStatus, Markers, Series, Table, Trajectory,
};

use crate::ToolError;

/// What IK works on: the trial's markers and, for `from_file` coordinate tasks, the
/// coordinate table they read (as read from a `.mot`/`.sto`: degrees allowed, see
/// `meta.in_degrees`).
#[derive(Debug, Clone, Copy)]
pub struct IkInput<'a> {
    /// Marker trajectories (m, lab frame).
    pub markers: &'a Markers,
    /// Coordinate data of `from_file` coordinate tasks.
    pub coordinates: Option<&'a Table>,
}

/// How IK solves the trial.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IkMethod {
    /// Per-frame weighted least squares, OpenSim's objective ([`frame`]).
    #[default]
    Frame,
    /// The Kalman smoother over the whole trial ([`kalman`]).
    Kalman,
}

/// Where the marker tasks' weights come from.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MarkerWeights {
    /// The weights of `settings.tasks`.
    #[default]
    Tasks,
    /// Inter-marker-distance weights (thesis 3.4.1, [`weights`]) over the frames solved.
    Imd(ImdWeightSettings),
}

/// Settings of an IK run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IkSettings {
    /// Per-frame IK or the Kalman smoother.
    pub method: IkMethod,
    /// Marker and coordinate tasks.
    pub tasks: TaskSpec,
    /// Marker weights.
    pub weights: MarkerWeights,
    /// Time range (s); the frames nearest to its ends are included (as OpenSim).
    #[serde(with = "crate::serde_f64::pair")]
    pub time_range: (f64, f64),
    /// The per-frame solver (per-frame IK, and the smoother's starting pose).
    pub frame: FrameSettings,
    /// The smoother (method `kalman`).
    pub kalman: KalmanSettings,
}

impl Default for IkSettings {
    fn default() -> Self {
        Self {
            method: IkMethod::Frame,
            tasks: TaskSpec::default(),
            weights: MarkerWeights::Tasks,
            time_range: (f64::NEG_INFINITY, f64::INFINITY),
            frame: FrameSettings::default(),
            kalman: KalmanSettings::default(),
        }
    }
}

/// Per-frame marker errors and solver figures of an IK run.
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
    /// Markers reported as outliers by the smoother (normalised residual above
    /// `KalmanSettings::outlier_report`, down-weighted by its Student-t likelihood), task
    /// indices; empty for per-frame IK.
    pub gated: Vec<usize>,
    /// Markers dropped by the robust rule (per-frame IK only, [`frame::OutlierRule`]), in the
    /// order dropped, with their residuals. Like gated markers they are not in
    /// `total_squared_error`, `rms`, `max`, `worst` or `markers_used`.
    pub rejections: Vec<frame::Rejection>,
}

/// Result of an IK run over a trial.
#[derive(Debug, Clone, PartialEq)]
pub struct IkOutput {
    /// q per output frame, labelled with the model's coordinates (rad or m); the smoother adds
    /// qd, qdd and the standard deviations of all three (0 for coordinates not estimated).
    pub trajectory: Trajectory,
    /// Trial frame index of each output frame.
    pub frames: Vec<usize>,
    /// Marker errors and solver figures per output frame.
    pub per_frame: Vec<FrameDiagnostics>,
    /// Marker task names, in task order (`per_frame` refers to them by index).
    pub marker_names: Vec<String>,
    /// Weight of each marker task as used.
    pub marker_weights: Vec<f64>,
    /// The IMD of each weighted marker task (empty unless `weights` is `Imd`).
    pub imd: Vec<MarkerImd>,
    /// The smoother's noise parameters, estimated or given (`None` for per-frame IK).
    pub noise: Option<kalman::NoiseReport>,
    /// Per-frame status (residuals: marker errors, m) and warnings (tasks ignored, markers
    /// never seen, frames not converged, gated markers).
    pub diagnostics: Diagnostics,
}

fn opensim_motion_meta(table: &mut Table) {
    table.meta.comments = vec![
        "Units are S.I. units (second, meters, Newtons, ...)".into(),
        "If the header above contains a line with 'inDegrees', this indicates whether rotational values are in degrees (yes) or radians (no).".into(),
    ];
}

impl IkOutput {
    /// Time of each output frame (s).
    pub fn time(&self) -> &[f64] {
        self.trajectory.time()
    }

    /// Number of output frames.
    pub fn nframes(&self) -> usize {
        self.trajectory.nframes()
    }

    /// q at output frame `f` (rad or m, q order).
    ///
    /// # Panics
    /// If `f >= nframes()`.
    #[track_caller]
    pub fn q(&self, f: usize) -> &[f64] {
        self.trajectory.q(f)
    }

    /// The warnings as text lines, in the order raised; a frame-specific one starts with
    /// `frame <trial frame> (t = <time> s): `.
    pub fn warning_lines(&self) -> Vec<String> {
        self.diagnostics.lines(|f| {
            format!(
                "frame {} (t = {} s): ",
                self.frames[f],
                self.trajectory.time()[f]
            )
        })
    }

    /// The coordinates as OpenSim's IK `.mot`: name `Coordinates`, `inDegrees=yes`, rotational
    /// coordinates in degrees, translations in m, columns in q order.
    pub fn motion_table(&self) -> Table {
        let mut t = self
            .trajectory
            .table(Series::Q, "Coordinates", true)
            .expect("q is always present");
        opensim_motion_meta(&mut t);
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
        for d in &self.per_frame {
            t.time.push(d.time);
            t.data.extend([d.total_squared_error, d.rms, d.max]);
        }
        t.meta.name = "Model Marker Errors from IK".into();
        t.meta.version = Some(1);
        t.meta.in_degrees = Some(false);
        t
    }

    /// The smoother's q, qd, qdd and their standard deviations as one table: columns
    /// `<name>`, `<name>_u`, `<name>_dudt`, `<name>_std`, `<name>_u_std`, `<name>_dudt_std`;
    /// rotational values in degrees (`inDegrees=yes`). `None` unless the trajectory has all six
    /// series (method `kalman`).
    pub fn states_table(&self) -> Option<Table> {
        let tr = &self.trajectory;
        let series = [
            Series::Q,
            Series::Qd,
            Series::Qdd,
            Series::QStd,
            Series::QdStd,
            Series::QddStd,
        ];
        let blocks: Vec<&[f64]> = series
            .iter()
            .map(|s| tr.series(*s))
            .collect::<Option<_>>()?;
        let mut labels = Vec::new();
        for suffix in ["", "_u", "_dudt", "_std", "_u_std", "_dudt_std"] {
            for n in tr.labels() {
                labels.push(format!("{n}{suffix}"));
            }
        }
        let nq = tr.ncoords();
        let mut t = Table::new(labels);
        for f in 0..tr.nframes() {
            t.time.push(tr.time()[f]);
            for block in &blocks {
                for (v, u) in block[f * nq..(f + 1) * nq].iter().zip(tr.units()) {
                    t.data.push(if *u == CoordinateUnit::Radian {
                        v.to_degrees()
                    } else {
                        *v
                    });
                }
            }
        }
        t.meta.name = "Kalman smoother states".into();
        t.meta.version = Some(1);
        t.meta.in_degrees = Some(true);
        Some(t)
    }

    /// Per-frame diagnostics as tab-separated text with a header line: time, iterations,
    /// converged, objective, total_squared_error (m^2), rms_m, max_m, worst_marker,
    /// markers_used, gated: the markers left out of the frame as outliers, comma-separated
    /// names (the smoother's outliers, down-weighted, or per-frame IK's robust rule in the
    /// order it dropped them; `-` for none). The smoother's noise parameters come first, as
    /// `#` comment lines (`pandas.read_csv(..., sep="\t", comment="#")` skips them):
    /// `# marker_noise_m <value> <estimated|given>`, then one `# marker_noise_m <marker>
    /// <value>` per marker task and one `# jerk_density <coordinate> <value> <unit> <source>`
    /// per free coordinate.
    pub fn diagnostics_text(&self) -> String {
        let mut s = self
            .noise
            .as_ref()
            .map(noise_comment_lines)
            .unwrap_or_default();
        s.push_str(
            "time\titerations\tconverged\tobjective\ttotal_squared_error\trms_m\tmax_m\tworst_marker\tmarkers_used\tgated\n",
        );
        for d in &self.per_frame {
            let worst = d
                .worst
                .and_then(|i| self.marker_names.get(i))
                .map_or("-", |s| s.as_str());
            let gated: Vec<&str> = d
                .gated
                .iter()
                .chain(d.rejections.iter().map(|r| &r.marker))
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

/// The noise parameters of a smoother run as `#` lines (see [`IkOutput::diagnostics_text`]).
fn noise_comment_lines(n: &kalman::NoiseReport) -> String {
    let src = |e: bool| if e { "estimated" } else { "given" };
    let mut s = format!(
        "# marker_noise_m\t{:e}\t{}\n",
        n.marker_noise,
        src(n.marker_noise_estimated)
    );
    for (m, v) in &n.markers {
        s.push_str(&format!("# marker_noise_m\t{m}\t{v:e}\n"));
    }
    for c in &n.coordinates {
        s.push_str(&format!(
            "# jerk_density\t{}\t{:e}\t{}\t{}\n",
            c.name,
            c.jerk_density,
            c.unit,
            match c.source {
                kalman::NoiseSource::Estimated => "estimated",
                kalman::NoiseSource::Given => "given",
                kalman::NoiseSource::Fallback => "fallback",
            }
        ));
    }
    s
}

/// The status of an output frame for [`Diagnostics::frames`].
fn frame_status(d: &FrameDiagnostics, tasks: usize) -> FrameStatus {
    if d.markers_used == 0 && !d.converged {
        FrameStatus::Skipped
    } else if !d.converged {
        FrameStatus::NotConverged
    } else if d.markers_used < tasks {
        FrameStatus::Degraded
    } else {
        FrameStatus::Ok
    }
}

/// Inverse kinematics of a trial (module doc): matches the tasks to the model and the
/// markers, resolves `from_file` targets, sets IMD weights if asked, then solves every frame
/// of the time range by `settings.method`.
///
/// # Errors
/// As [`IkTasks::new`], [`IkTasks::resolve_from_file`] and [`frame_range`];
/// [`ToolError::PoseLength`] for an `initial_q` of the wrong length;
/// [`ToolError::NotPositive`] for a smoother noise setting that is not positive; as
/// [`imd_weights`] for IMD weights.
pub fn run(model: &Model, input: &IkInput, settings: &IkSettings) -> Result<IkOutput, ToolError> {
    run_with_progress(model, input, settings, &mut |_, _| {})
}

/// [`run`], calling `progress(done, total)` as it goes: after each frame (per-frame IK), or
/// over the per-frame pass, the forward and the backward pass (smoother, total = 3 x frames).
///
/// # Errors
/// As [`run`].
pub fn run_with_progress(
    model: &Model,
    input: &IkInput,
    settings: &IkSettings,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<IkOutput, ToolError> {
    let markers = input.markers;
    let mut tasks = IkTasks::new(model, markers.labels(), &settings.tasks)?;
    tasks.resolve_from_file(model, input.coordinates, markers.time())?;
    let range = frame_range(markers, settings.time_range)?;
    if let Some(q0) = &settings.frame.initial_q
        && q0.len() != model.nq()
    {
        return Err(ToolError::PoseLength {
            what: "initial_q",
            found: q0.len(),
            expected: model.nq(),
        });
    }
    let mut late = Diagnostics::default();
    let imd = match &settings.weights {
        MarkerWeights::Tasks => Vec::new(),
        MarkerWeights::Imd(s) => {
            let w = imd_weights(model, &tasks, markers, range.clone(), s, &mut late)?;
            apply_weights(&mut tasks, &w);
            w
        }
    };
    let mut out = match settings.method {
        IkMethod::Frame => {
            settings.frame.outliers.validate()?;
            frame::run_frames(model, markers, &tasks, range, settings, progress)?
        }
        IkMethod::Kalman => {
            kalman::run_smoother(model, markers, &tasks, range, settings, progress)?
        }
    };
    out.imd = imd;
    out.diagnostics.append(&late);
    out.diagnostics.frames = out
        .per_frame
        .iter()
        .map(|d| FrameDiagnostic {
            time: d.time,
            status: frame_status(d, tasks.markers.len()),
            iterations: d.iterations,
            residual_rms: d.rms,
            residual_max: d.max,
        })
        .collect();
    crate::finite::trajectory("IK coordinates", &out.trajectory)?;
    let figures: Vec<f64> = out
        .per_frame
        .iter()
        .flat_map(|d| [d.objective, d.total_squared_error, d.rms, d.max])
        .collect();
    crate::finite::values(
        "IK marker errors",
        &[
            "objective".into(),
            "total_squared_error".into(),
            "marker_error_RMS".into(),
            "marker_error_max".into(),
        ],
        out.trajectory.time(),
        &figures,
    )?;
    Ok(out)
}

/// The output of a run from its frames (`frames`: trial frame of each output frame) and its
/// warnings; names and weights from `tasks`.
pub(crate) fn output(
    tasks: &IkTasks,
    trajectory: Trajectory,
    frames: Vec<usize>,
    per_frame: Vec<FrameDiagnostics>,
    diagnostics: Diagnostics,
) -> IkOutput {
    IkOutput {
        trajectory,
        frames,
        per_frame,
        marker_names: tasks.markers.iter().map(|m| m.name.clone()).collect(),
        marker_weights: tasks.markers.iter().map(|m| m.weight).collect(),
        imd: Vec::new(),
        noise: None,
        diagnostics,
    }
}
