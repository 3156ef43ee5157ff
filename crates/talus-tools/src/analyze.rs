//! Path analysis over a motion: length, lengthening speed, tension and moment arms of every
//! ligament, path actuator and muscle (OpenSim's MuscleAnalysis, for talus's force elements).
//!
//! Steps:
//! 1. Coordinates as OpenSim's AnalyzeTool / InverseDynamicsTool process them
//!    ([`talus_signal::opensim_id_coordinate_pipeline`]): optional low-pass filter
//!    (`lowpass_cutoff_hz >= 0`), degrees to radians, quintic GCV splines; q and qd are the
//!    spline and its derivative at the output times. Coordinates the table lacks are held at
//!    their default (speed 0).
//! 2. At each frame: positions stage, then for each element its path length `L`, speed
//!    `dL/dt = sum_k (dL/dq_k) qd_k` and moment arms `r_k = -dL/dq_k`
//!    ([`talus_dynamics::path_kinematics`], wrapped over cylinders, spheres and ellipsoids as
//!    OpenSim does; other wrap types are ignored with a warning).
//! 3. Tension: ligaments by their law at the current length (rate-independent, as OpenSim's
//!    `Ligament`); path actuators and muscles need controls or activations talus does not have
//!    here, so their tension columns are 0 and a warning says so.
//!
//! [`run`] takes the coordinates as read from a `.mot` ([`AnalyzeInput`]); the [`AnalyzeOutput`]
//! holds the q and qd used and one labelled table per quantity. Output columns are the
//! elements in this order: ligaments, path actuators, muscles.

use serde::{Deserialize, Serialize};
use talus_dynamics::{Workspace, ligament_tension, path_kinematics};
use talus_model::{GeometryPath, Model};
use talus_trial::{Diagnostics, Series, Table, Trajectory, WarningCode};

use crate::ToolError;
use crate::motion::result_table;

/// What an analysis works on.
#[derive(Debug, Clone, Copy)]
pub struct AnalyzeInput<'a> {
    /// The motion as read from a `.mot`/`.sto` (degrees allowed, see `meta.in_degrees`;
    /// columns may be coordinate names or OpenSim 4 state paths `/jointset/j/c/value`).
    pub coordinates: &'a Table,
}

/// Settings of an analysis (AnalyzeTool properties).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AnalyzeSettings {
    /// Low-pass cut-off for the coordinates (Hz); negative: no filtering (OpenSim's -1).
    pub lowpass_cutoff_hz: f64,
    /// Time range (s).
    #[serde(with = "crate::serde_f64::pair")]
    pub time_range: (f64, f64),
    /// How the coordinate splines are computed (see [`talus_signal::SplineFit`]).
    pub spline_fit: talus_signal::SplineFit,
}

impl Default for AnalyzeSettings {
    fn default() -> Self {
        Self {
            lowpass_cutoff_hz: -1.0,
            time_range: (f64::NEG_INFINITY, f64::INFINITY),
            spline_fit: talus_signal::SplineFit::Interpolating,
        }
    }
}

/// What kind of element a column is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ElementKind {
    /// A ligament.
    Ligament,
    /// A path actuator.
    PathActuator,
    /// A muscle.
    Muscle,
}

/// Result of [`run`]: every table has one column per element (`names`) and one row per
/// output frame.
#[derive(Debug, Clone, PartialEq)]
pub struct AnalyzeOutput {
    /// The coordinates and speeds used (rad or m, per s), labelled with the model's
    /// coordinates, at the output times.
    pub trajectory: Trajectory,
    /// Element names (ligaments, then path actuators, then muscles).
    pub names: Vec<String>,
    /// Element kinds, parallel to `names`.
    pub kinds: Vec<ElementKind>,
    /// Path length (m); table name `Length`.
    pub length: Table,
    /// Lengthening speed dL/dt (m/s); table name `LengtheningSpeed`.
    pub lengthening_speed: Table,
    /// Tension (N): ligaments by their law, 0 for actuators and muscles; name `Tension`.
    pub tension: Table,
    /// Per coordinate of the model (q order): its name and the moment arms `-dL/dq` of every
    /// element (m for rotations, m/m for translations); table name `MomentArm_<coordinate>`.
    pub moment_arms: Vec<(String, Table)>,
    /// Warnings: missing coordinates, tensions not computed, unsupported wrap objects.
    pub diagnostics: Diagnostics,
}

impl AnalyzeOutput {
    /// Output times (s).
    pub fn time(&self) -> &[f64] {
        self.trajectory.time()
    }

    /// The results as `(file suffix, table)` pairs, named like OpenSim's MuscleAnalysis
    /// outputs: `PathAnalysis_length`, `PathAnalysis_lengthening_speed`,
    /// `PathAnalysis_tension`, and `PathAnalysis_MomentArm_<coordinate>` for every coordinate
    /// with a non-zero moment arm of some element at some frame. A trial's files are
    /// `<trial>_<suffix>.sto`.
    pub fn tables(&self) -> Vec<(String, Table)> {
        let mut out = vec![
            ("PathAnalysis_length".to_string(), self.length.clone()),
            (
                "PathAnalysis_lengthening_speed".to_string(),
                self.lengthening_speed.clone(),
            ),
            ("PathAnalysis_tension".to_string(), self.tension.clone()),
        ];
        for (c, arms) in &self.moment_arms {
            if arms.data.iter().any(|v| *v != 0.0) {
                out.push((format!("PathAnalysis_MomentArm_{c}"), arms.clone()));
            }
        }
        out
    }

    /// The warnings as text lines, in the order raised.
    pub fn warning_lines(&self) -> Vec<String> {
        self.diagnostics.lines(|f| format!("frame {f}: "))
    }
}

/// Warns in `out` when the path of element `name` wraps over objects of a type talus does
/// not apply (its length and moment arms are then computed without them).
pub(crate) fn warn_unsupported_wraps(
    model: &Model,
    name: &str,
    path: &GeometryPath,
    out: &mut Diagnostics,
) {
    let unsupported: Vec<String> = path
        .wraps
        .iter()
        .map(|w| model.wrap_object(w.wrap_object))
        .filter(|o| !o.shape.is_supported())
        .map(|o| format!("{} ({})", o.name, o.kind()))
        .collect();
    if !unsupported.is_empty() {
        out.warn(
            WarningCode::Unsupported,
            Some(name),
            None,
            format!(
                "'{name}' wraps over {}, of a type talus does not apply: its length and moment arms are computed without it",
                unsupported.join(", ")
            ),
        );
    }
}

/// The elements analysed: names, kinds and paths (ligaments, path actuators, muscles).
fn elements(model: &Model) -> (Vec<String>, Vec<ElementKind>, Vec<&GeometryPath>) {
    let mut names = Vec::new();
    let mut kinds = Vec::new();
    let mut paths: Vec<&GeometryPath> = Vec::new();
    for l in model.ligaments() {
        names.push(l.name.clone());
        kinds.push(ElementKind::Ligament);
        paths.push(&l.path);
    }
    for a in model.actuators() {
        names.push(a.name.clone());
        kinds.push(ElementKind::PathActuator);
        paths.push(&a.path);
    }
    for m in model.muscles() {
        names.push(m.name.clone());
        kinds.push(ElementKind::Muscle);
        paths.push(&m.path);
    }
    (names, kinds, paths)
}

/// Analyses every ligament, path actuator and muscle of `model` over the motion in
/// `input.coordinates` (module doc).
///
/// # Errors
/// [`ToolError::CoordinateProcessing`] when the coordinates cannot be splined,
/// [`ToolError::EmptyCoordinateRange`] when the time range is empty.
pub fn run(
    model: &Model,
    input: &AnalyzeInput,
    settings: &AnalyzeSettings,
) -> Result<AnalyzeOutput, ToolError> {
    let nq = model.nq();
    let mut warnings = Diagnostics::default();
    let sc = crate::motion::splined_coordinates(
        model,
        input.coordinates,
        settings.lowpass_cutoff_hz,
        settings.time_range,
        settings.spline_fit,
    )?;
    for m in &sc.missing {
        warnings.warn(
            WarningCode::CoordinateMissing,
            Some(m),
            None,
            format!("coordinate '{m}' is not in the coordinates file; held at its default"),
        );
    }
    let traj = sc.trajectory;
    if traj.nframes() == 0 {
        return Err(ToolError::EmptyCoordinateRange {
            start: settings.time_range.0,
            end: settings.time_range.1,
        });
    }
    let nf = traj.nframes();
    let (names, kinds, paths) = elements(model);
    if !model.actuators().is_empty() || !model.muscles().is_empty() {
        warnings.warn(
            WarningCode::Unsupported,
            None,
            None,
            "path actuator and muscle tensions need controls/activations: written as 0",
        );
    }
    for (name, p) in names.iter().zip(&paths) {
        warn_unsupported_wraps(model, name, p, &mut warnings);
    }
    let ne = names.len();
    let mut ws = Workspace::new(model);
    let mut length = vec![0.0; nf * ne];
    let mut speed = vec![0.0; nf * ne];
    let mut tension = vec![0.0; nf * ne];
    let mut arms = vec![vec![0.0; nf * ne]; nq];
    let nlig = model.ligaments().len();
    let qd_all = traj.series(Series::Qd).unwrap_or(&[]);
    for f in 0..nf {
        let (q, qd) = (traj.q(f), &qd_all[f * nq..(f + 1) * nq]);
        ws.update_positions(model, q);
        for (e, p) in paths.iter().enumerate() {
            let pk = path_kinematics(model, &ws, p, q, qd);
            length[f * ne + e] = pk.length;
            speed[f * ne + e] = pk.speed;
            if e < nlig {
                tension[f * ne + e] = ligament_tension(&model.ligaments()[e], pk.length);
            }
            for k in 0..nq {
                arms[k][f * ne + e] = pk.moment_arms[k];
            }
        }
    }
    let time = traj.time();
    let moment_arms = model
        .coordinates()
        .iter()
        .zip(arms)
        .map(|(c, a)| {
            let t = result_table(&format!("MomentArm_{}", c.name), names.clone(), time, a);
            (c.name.clone(), t)
        })
        .collect();
    let out = AnalyzeOutput {
        length: result_table("Length", names.clone(), time, length),
        lengthening_speed: result_table("LengtheningSpeed", names.clone(), time, speed),
        tension: result_table("Tension", names.clone(), time, tension),
        moment_arms,
        names,
        kinds,
        trajectory: traj,
        diagnostics: warnings,
    };
    crate::finite::trajectory("analysis coordinates", &out.trajectory)?;
    crate::finite::table("path length", &out.length)?;
    crate::finite::table("path lengthening speed", &out.lengthening_speed)?;
    crate::finite::table("path tension", &out.tension)?;
    for (c, t) in &out.moment_arms {
        crate::finite::table(&format!("moment arm about '{c}'"), t)?;
    }
    Ok(out)
}
