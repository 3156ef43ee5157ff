//! Scaling a generic model to a subject, as OpenSim's `ScaleTool` does (thesis 3.3).
//!
//! Three steps, each a pure function over in-memory data:
//! 1. [`compute_scale_factors`]: OpenSim's `ModelScaler` factors. For each applied
//!    [`Measurement`], the factor is the mean over its marker pairs of
//!    `e / v`, `e` the experimental pair distance averaged over the frames of the time range
//!    (OpenSim's `MarkerData::findFrameRange`: from the last frame at or before the start to
//!    the first frame at or after the end), `v` the model's distance in the default pose; it
//!    is set on the named axes of the named bodies. Manual scales overwrite them in the
//!    order of [`ScalerSettings::scaling_order`].
//! 2. [`scale_model`]: OpenSim's `Model::scale` (see its doc for every rule).
//! 3. [`place_markers`]: OpenSim's `MarkerPlacer`: IK of the time-averaged static pose
//!    (by default stopped where OpenSim's LBFGS or LBFGS-B stops, [`opensim_static_pose`]; or
//!    fully converged, [`PoseSolver`]), then every non-fixed model marker moved onto its
//!    experimental marker.
//!
//! [`run`] runs the three as the tool does, on the static trial's [`Markers`] ([`ScaleInput`]). [`uniform_foot_measurement`] is the thesis'
//! foot option: one factor for all foot segments from the foot marker pairs.
//!
//! Units: metres, kilograms, radians. Deviations from OpenSim, all on bad input: a marker pair
//! naming a marker absent from the model or the trial, a zero model distance, or a time range
//! that selects no frame is an error here ([`ToolError`]); OpenSim logs a warning and skips
//! the measurement (or silently uses the first or last frame).

mod apply;
mod place;

pub use apply::{default_pose, scale_model};
pub use place::{
    AssemblerOptimizer, MarkerPlacement, StaticPoseProblem, StaticPoseReport, average_markers,
    opensim_static_pose, place_markers, place_markers_at, static_pose_problem, static_targets,
};

use serde::{Deserialize, Serialize};
use talus_dynamics::Workspace;
use talus_model::{Model, Vec3};
use talus_trial::{Diagnostics, Markers, WarningCode};

use crate::ToolError;
use crate::ik::CoordinateValue;

/// A marker pair of a measurement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MarkerPair {
    /// First marker name.
    pub first: String,
    /// Second marker name.
    pub second: String,
}

/// A body scaled by a measurement, on some of its axes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyScale {
    /// Body name.
    pub body: String,
    /// Which of X, Y, Z get the factor.
    pub axes: [bool; 3],
}

/// OpenSim's `Measurement`: marker pairs whose mean distance ratio scales some bodies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Measurement {
    /// Name.
    pub name: String,
    /// Whether it is used.
    pub apply: bool,
    /// Marker pairs.
    pub pairs: Vec<MarkerPair>,
    /// Bodies and axes it scales.
    pub bodies: Vec<BodyScale>,
    /// Line in the setup file (0 when not from a file), for messages.
    #[serde(default)]
    pub line: u32,
}

impl Measurement {
    fn element(&self) -> String {
        if self.line > 0 {
            format!("Measurement '{}' (line {})", self.name, self.line)
        } else {
            format!("Measurement '{}'", self.name)
        }
    }
}

/// OpenSim's manual `Scale`: factors for one segment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManualScale {
    /// Segment (body) name.
    pub segment: String,
    /// Factors along X, Y, Z.
    pub factors: [f64; 3],
    /// Whether it is used.
    pub apply: bool,
}

/// A step of `scaling_order`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScalingStep {
    /// `measurements`.
    Measurements,
    /// `manualScale`.
    ManualScale,
}

/// OpenSim's `ModelScaler` settings. The default is OpenSim's: measurements first, none
/// given, the whole trial, masses scaled with the volume.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScalerSettings {
    /// Steps in order.
    pub scaling_order: Vec<ScalingStep>,
    /// Measurements.
    pub measurements: Vec<Measurement>,
    /// Manual scales.
    pub manual_scales: Vec<ManualScale>,
    /// Time range of the static trial averaged for measurements (s).
    #[serde(with = "crate::serde_f64::pair")]
    pub time_range: (f64, f64),
    /// Keep the mass distribution (masses not scaled by the volume factor before the
    /// subject-mass rescaling).
    pub preserve_mass_distribution: bool,
}

impl Default for ScalerSettings {
    fn default() -> Self {
        Self {
            scaling_order: vec![ScalingStep::Measurements],
            measurements: Vec::new(),
            manual_scales: Vec::new(),
            time_range: (f64::NEG_INFINITY, f64::INFINITY),
            preserve_mass_distribution: false,
        }
    }
}

/// A coordinate task of the marker placer's IK.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlacerCoordinateTask {
    /// Coordinate name.
    pub name: String,
    /// Weight.
    pub weight: f64,
    /// Target (`FromFile` is not accepted here).
    pub value: CoordinateValue,
}

/// OpenSim's `MarkerPlacer` settings. The default: every model marker in the trial with
/// weight 1, no coordinate task, the whole trial, no movement check, markers moved, the pose
/// solved as OpenSim does.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlacerSettings {
    /// Applied marker tasks `(name, weight)` in task order. Empty: every model marker that is
    /// in the trial, weight 1 (OpenSim's `MarkersReference` with an empty weight set).
    pub marker_tasks: Vec<(String, f64)>,
    /// Applied coordinate tasks.
    pub coordinate_tasks: Vec<PlacerCoordinateTask>,
    /// Time range averaged (s); clamped to the trial's times as OpenSim does.
    #[serde(with = "crate::serde_f64::pair")]
    pub time_range: (f64, f64),
    /// Largest marker movement in the range before a warning (m); negative: no check.
    pub max_marker_movement: f64,
    /// Move the model markers (OpenSim's `move_model_markers`, default true).
    pub move_markers: bool,
    /// How the static pose is solved.
    pub pose_solver: PoseSolver,
}

impl Default for PlacerSettings {
    fn default() -> Self {
        Self {
            marker_tasks: Vec::new(),
            coordinate_tasks: Vec::new(),
            time_range: (f64::NEG_INFINITY, f64::INFINITY),
            max_marker_movement: -1.0,
            move_markers: true,
            pose_solver: PoseSolver::OpenSim,
        }
    }
}

/// How marker placement solves its static pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PoseSolver {
    /// As OpenSim 4.6: Simbody's `Assembler` (goal `F/2`, accuracy 1e-4) minimised from the
    /// default pose by its LBFGS ([`talus_optim::lbfgs`]) or, when a free coordinate is
    /// clamped, its LBFGS-B ([`talus_optim::lbfgsb`]), which stop before the minimum. Used
    /// when the problem has no constraint (no locked, prescribed or coupled coordinate, where
    /// Simbody would switch to IPOPT); otherwise [`PoseSolver::Converged`] is used with a
    /// warning.
    #[default]
    OpenSim,
    /// The IK minimum ([`crate::ik::solve_frame`], fully converged).
    Converged,
}

/// Everything the scale tool needs besides the model and the trial. The default applies
/// neither step and keeps the model's mass.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScaleSettings {
    /// Subject mass (kg); `<= 0` keeps the scaled model's mass.
    pub subject_mass: f64,
    /// Name of the scaled model (OpenSim: the ScaleTool's name); `None` keeps the generic
    /// model's.
    pub model_name: Option<String>,
    /// The model scaler, if applied.
    pub scaler: Option<ScalerSettings>,
    /// The marker placer, if applied.
    pub placer: Option<PlacerSettings>,
}

impl Default for ScaleSettings {
    fn default() -> Self {
        Self {
            subject_mass: -1.0,
            model_name: None,
            scaler: None,
            placer: None,
        }
    }
}

/// The static trials of the scale tool (m, lab frame).
#[derive(Debug, Clone, Copy, Default)]
pub struct ScaleInput<'a> {
    /// The static trial of the measurements (`ModelScaler/marker_file`); needed when a
    /// measurement is applied.
    pub static_trial: Option<&'a Markers>,
    /// The static trial of marker placement (`MarkerPlacer/marker_file`, often the same as
    /// `static_trial`); needed when marker placement is applied.
    pub placer_trial: Option<&'a Markers>,
}

/// Scale factors per body (ground first, in [`Model::bodies`] order), OpenSim's applied
/// `ScaleSet`.
#[derive(Debug, Clone, PartialEq)]
pub struct ScaleFactors {
    /// Body names (ground first).
    pub names: Vec<String>,
    /// Factors along the body's X, Y, Z axes.
    pub factors: Vec<Vec3>,
}

impl ScaleFactors {
    /// All ones for `model`.
    pub fn unity(model: &Model) -> Self {
        Self {
            names: model.bodies().iter().map(|b| b.name.clone()).collect(),
            factors: vec![Vec3::new(1.0, 1.0, 1.0); model.nbodies()],
        }
    }
    /// The factors of the body called `name`.
    pub fn get(&self, name: &str) -> Option<Vec3> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.factors[i])
    }
}

/// One measurement's result.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasurementResult {
    /// Measurement name.
    pub name: String,
    /// Per pair: (model distance m, mean experimental distance m).
    pub pairs: Vec<(f64, f64)>,
    /// The factor (mean of the ratios).
    pub factor: f64,
}

/// What [`compute_scale_factors`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct FactorsReport {
    /// The factors.
    pub factors: ScaleFactors,
    /// Every applied measurement's distances and factor.
    pub measurements: Vec<MeasurementResult>,
    /// Frames `first..=last` of the trial averaged (when measurements were used).
    pub frames: Option<(usize, usize)>,
    /// Non-fatal findings (bodies not in the model, measurements skipped for missing data).
    pub diagnostics: Diagnostics,
}

/// OpenSim's `MarkerData::findFrameRange`: from the last frame at or before `t0` (default
/// the first) to the first frame from there at or after `t1` (default the last).
///
/// # Errors
/// [`ToolError::TimeRangeReversed`] for `t0 > t1`, [`ToolError::EmptyTrial`],
/// [`ToolError::TimeRangeOutsideTrial`] for a range entirely outside the trial's times; each
/// names `element`.
pub fn find_frame_range(
    trial: &Markers,
    t0: f64,
    t1: f64,
    element: &str,
) -> Result<(usize, usize), ToolError> {
    let time = trial.time();
    let n = time.len();
    if t0.is_nan() || t1.is_nan() || t0 > t1 {
        return Err(ToolError::TimeRangeReversed {
            element: element.into(),
            start: t0,
            end: t1,
        });
    }
    if n == 0 {
        return Err(ToolError::EmptyTrial {
            element: element.into(),
        });
    }
    let (first, last) = (time[0], time[n - 1]);
    if t1 < first || t0 > last {
        return Err(ToolError::TimeRangeOutsideTrial {
            element: element.into(),
            start: t0,
            end: t1,
            first,
            last,
        });
    }
    let start = (0..n).rev().find(|&i| time[i] <= t0).unwrap_or(0);
    let end = (start..n).find(|&i| time[i] >= t1).unwrap_or(n - 1);
    Ok((start, end))
}

/// One measurement's factor over frames `f0..=f1` of `trial` with the model's markers at the
/// positions stage of `ws`; `None` (with a warning, as OpenSim) when a marker is missing in a
/// frame of the range.
fn measurement_factor(
    model: &Model,
    ws: &Workspace,
    trial: &Markers,
    m: &Measurement,
    (f0, f1): (usize, usize),
    warnings: &mut Diagnostics,
) -> Result<Option<MeasurementResult>, ToolError> {
    let mut sum = 0.0;
    let mut pairs = Vec::new();
    for (k, p) in m.pairs.iter().enumerate() {
        let el = format!(
            "{}, marker pair {} ({} {})",
            m.element(),
            k + 1,
            p.first,
            p.second
        );
        let model_pt = |name: &str| {
            model
                .find_marker(name)
                .map(|id| {
                    let mk = &model.markers()[id.index()];
                    ws.point_position(mk.body, &mk.location)
                })
                .ok_or_else(|| ToolError::MarkerNotInModel {
                    element: el.clone(),
                    marker: name.into(),
                })
        };
        let v = (model_pt(&p.first)? - model_pt(&p.second)?).norm();
        if v.is_nan() || v <= 0.0 {
            return Err(ToolError::ZeroModelDistance { element: el });
        }
        let col = |name: &str| {
            trial.find(name).ok_or_else(|| ToolError::MarkerNotInTrial {
                element: el.clone(),
                marker: name.into(),
            })
        };
        let (c1, c2) = (col(&p.first)?, col(&p.second)?);
        let nm = trial.nmarkers();
        let mut e = 0.0;
        for fi in f0..=f1 {
            let a = Vec3::from(trial.positions()[fi * nm + c1]);
            let b = Vec3::from(trial.positions()[fi * nm + c2]);
            e += (b - a).norm();
        }
        let e = e / (f1 - f0 + 1) as f64;
        if e.is_nan() {
            // OpenSim: NaN factor, measurement not used, warning.
            warnings.warn(
                WarningCode::MarkerMissing,
                Some(&m.name),
                None,
                format!(
                    "{el}: a marker is missing in frames {f0}..={f1}; measurement not used (as OpenSim)"
                ),
            );
            return Ok(None);
        }
        pairs.push((v, e));
        sum += e / v;
    }
    Ok(Some(MeasurementResult {
        name: m.name.clone(),
        pairs,
        factor: sum / m.pairs.len() as f64,
    }))
}

/// Scale factors as OpenSim's `ModelScaler::processModel` computes them.
///
/// `trial` is needed only when a measurement is applied. Model distances are taken in
/// [`default_pose`].
///
/// # Errors
/// [`ToolError::MarkerNotInModel`], [`ToolError::MarkerNotInTrial`] and
/// [`ToolError::ZeroModelDistance`] naming the measurement and pair;
/// [`ToolError::NoScalerTrial`]; the errors of [`find_frame_range`].
pub fn compute_scale_factors(
    model: &Model,
    trial: Option<&Markers>,
    settings: &ScalerSettings,
) -> Result<FactorsReport, ToolError> {
    let mut factors = ScaleFactors::unity(model);
    let mut report_m = Vec::new();
    let mut warnings = Diagnostics::default();
    let mut frames = None;
    let q = default_pose(model);
    let mut ws = Workspace::new(model);
    ws.update_positions(model, &q);
    for step in &settings.scaling_order {
        match step {
            ScalingStep::Measurements => {
                for m in settings.measurements.iter().filter(|m| m.apply) {
                    let trial = trial.ok_or_else(|| ToolError::NoScalerTrial {
                        element: m.element(),
                    })?;
                    let range = find_frame_range(
                        trial,
                        settings.time_range.0,
                        settings.time_range.1,
                        "ModelScaler time_range",
                    )?;
                    frames = Some(range);
                    if m.pairs.is_empty() {
                        warnings.warn(
                            WarningCode::Other,
                            Some(&m.name),
                            None,
                            format!("{}: no marker pairs; not used", m.element()),
                        );
                        continue;
                    }
                    let Some(result) =
                        measurement_factor(model, &ws, trial, m, range, &mut warnings)?
                    else {
                        continue;
                    };
                    for bs in &m.bodies {
                        match factors.names.iter().position(|n| n == &bs.body) {
                            Some(i) => {
                                for a in 0..3 {
                                    if bs.axes[a] {
                                        factors.factors[i][a] = result.factor;
                                    }
                                }
                            }
                            None => warnings.warn(
                                WarningCode::NotFound,
                                Some(&bs.body),
                                None,
                                format!(
                                    "{}: body '{}' is not in the model; ignored (as OpenSim)",
                                    m.element(),
                                    bs.body
                                ),
                            ),
                        }
                    }
                    report_m.push(result);
                }
            }
            ScalingStep::ManualScale => {
                for s in settings.manual_scales.iter().filter(|s| s.apply) {
                    match factors.names.iter().position(|n| n == &s.segment) {
                        Some(i) => factors.factors[i] = Vec3::from(s.factors),
                        None => warnings.warn(
                            WarningCode::NotFound,
                            Some(&s.segment),
                            None,
                            format!(
                                "ScaleSet: segment '{}' is not in the model; ignored (as OpenSim)",
                                s.segment
                            ),
                        ),
                    }
                }
            }
        }
    }
    Ok(FactorsReport {
        factors,
        measurements: report_m,
        frames,
        diagnostics: warnings,
    })
}

/// The thesis' foot option (3.3): one measurement that gives every foot segment the same
/// uniform factor, the mean ratio over the foot marker pairs (the thesis: four calcaneus-to-toe
/// pairs, first and fifth metatarsal base-to-head). Put it after the setup's measurements so
/// it overrides theirs for these bodies.
pub fn uniform_foot_measurement(
    name: &str,
    foot_bodies: &[&str],
    pairs: &[(&str, &str)],
) -> Measurement {
    Measurement::uniform(name, foot_bodies, pairs)
}

impl Measurement {
    /// A measurement that scales every axis of `bodies` by the mean distance ratio of `pairs`.
    pub fn uniform(name: &str, bodies: &[&str], pairs: &[(&str, &str)]) -> Measurement {
        Measurement {
            name: name.into(),
            apply: true,
            pairs: pairs
                .iter()
                .map(|(a, b)| MarkerPair {
                    first: (*a).into(),
                    second: (*b).into(),
                })
                .collect(),
            bodies: bodies
                .iter()
                .map(|b| BodyScale {
                    body: (*b).into(),
                    axes: [true; 3],
                })
                .collect(),
            line: 0,
        }
    }
}

/// [`uniform_foot_measurement`] for one side (`'r'` or `'l'`) of the KU Leuven foot model
/// (`calcn`, `midfoot`, `forefoot`, `toes`; marker prefix `R`/`L`): calcaneus markers LCV and
/// MCV each to toe markers HAL and TOE5 (four pairs), BMT1-HMT1 and BMT5-HMT5.
pub fn kul_foot_measurement(side: char) -> Measurement {
    let s = side.to_ascii_lowercase();
    let p = if s == 'l' { "L" } else { "R" };
    let bodies: Vec<String> = ["calcn", "midfoot", "forefoot", "toes"]
        .iter()
        .map(|b| format!("{b}_{s}"))
        .collect();
    let mk = |n: &str| format!("{p}{n}");
    let pairs: Vec<(String, String)> = vec![
        (mk("LCV"), mk("HAL")),
        (mk("LCV"), mk("TOE5")),
        (mk("MCV"), mk("HAL")),
        (mk("MCV"), mk("TOE5")),
        (mk("BMT1"), mk("HMT1")),
        (mk("BMT5"), mk("HMT5")),
    ];
    let b: Vec<&str> = bodies.iter().map(String::as_str).collect();
    let pr: Vec<(&str, &str)> = pairs
        .iter()
        .map(|(a, b)| (a.as_str(), b.as_str()))
        .collect();
    uniform_foot_measurement(&format!("foot_{s}"), &b, &pr)
}

/// Everything the scale tool produced.
#[derive(Debug, Clone)]
pub struct ScaleOutput {
    /// The factors and measurement details (unity when the scaler is not applied).
    pub factors: FactorsReport,
    /// The scaled model before marker placement (OpenSim's `ModelScaler` output model).
    pub scaled: Model,
    /// Marker placement, if applied (its model is the final one).
    pub placement: Option<MarkerPlacement>,
    /// Non-fatal findings of all steps, in the order they arose.
    pub diagnostics: Diagnostics,
}

impl ScaleOutput {
    /// The final model: placed if marker placement ran, else scaled.
    pub fn model(&self) -> &Model {
        self.placement.as_ref().map_or(&self.scaled, |p| &p.model)
    }

    /// The warnings as text lines, in the order raised.
    pub fn warning_lines(&self) -> Vec<String> {
        self.diagnostics.lines(|f| format!("frame {f}: "))
    }
}

/// OpenSim's `ScaleTool::run`: scale factors, model scaling (with the subject mass, named
/// `settings.model_name`), marker placement on the scaled model.
///
/// # Errors
/// As [`compute_scale_factors`], [`scale_model`] and [`place_markers`];
/// [`ToolError::NoPlacerTrial`] when marker placement has no trial. Nothing is returned
/// half-done.
pub fn run(
    model: &Model,
    input: &ScaleInput,
    settings: &ScaleSettings,
) -> Result<ScaleOutput, ToolError> {
    let mut warnings = Diagnostics::default();
    let (factors, mut scaled) = match &settings.scaler {
        Some(sc) => {
            let rep = compute_scale_factors(model, input.static_trial, sc)?;
            let (m, w) = scale_model(
                model,
                &rep.factors,
                sc.preserve_mass_distribution,
                settings.subject_mass,
            )?;
            warnings.append(&rep.diagnostics);
            warnings.append(&w);
            (rep, m)
        }
        None => (
            FactorsReport {
                factors: ScaleFactors::unity(model),
                measurements: Vec::new(),
                frames: None,
                diagnostics: Diagnostics::default(),
            },
            model.clone(),
        ),
    };
    if let Some(name) = &settings.model_name {
        scaled.name = name.clone();
    }
    let placement = match &settings.placer {
        Some(p) => {
            let trial = input.placer_trial.ok_or(ToolError::NoPlacerTrial)?;
            let pl = place_markers(&scaled, trial, p)?;
            warnings.append(&pl.diagnostics);
            Some(pl)
        }
        None => None,
    };
    if let Some(pl) = &placement {
        check_placement(pl)?;
    }
    Ok(ScaleOutput {
        factors,
        scaled,
        placement,
        diagnostics: warnings,
    })
}

/// The marker placer's results are finite (the static pose, its marker errors and objective,
/// the moved markers); the factors are checked by [`scale_model`].
fn check_placement(pl: &MarkerPlacement) -> Result<(), ToolError> {
    let t = [pl.time];
    let (names, _) = crate::motion::model_coordinates(&pl.model);
    crate::finite::values("static pose", &names, &t, &pl.q)?;
    let (names, errors): (Vec<String>, Vec<f64>) = pl.marker_errors.iter().cloned().unzip();
    // A marker absent from the static trial has no error (NaN): not a result.
    let present: Vec<f64> = errors
        .iter()
        .map(|e| if e.is_nan() { 0.0 } else { *e })
        .collect();
    crate::finite::values("static pose marker errors", &names, &t, &present)?;
    crate::finite::values("static pose", &["objective".into()], &t, &[pl.objective])?;
    let markers = pl.model.markers();
    let names: Vec<String> = markers.iter().map(|m| m.name.clone()).collect();
    for axis in 0..3 {
        let v: Vec<f64> = markers.iter().map(|m| m.location[axis]).collect();
        crate::finite::values("placed marker locations", &names, &t, &v)?;
    }
    Ok(())
}
