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
//! [`run_scale`] runs the three as the tool does. [`uniform_foot_measurement`] is the thesis'
//! foot option: one factor for all foot segments from the foot marker pairs.
//!
//! Units: metres, kilograms, radians. Deviations from OpenSim, all on bad input: a marker pair
//! naming a marker absent from the model or the trial, a zero model distance, or a time range
//! that selects no frame is an error here ([`ScaleError`]); OpenSim logs a warning and skips
//! the measurement (or silently uses the first or last frame).

mod apply;
mod place;

pub use apply::{default_pose, scale_model};
pub use place::{
    AssemblerOptimizer, MarkerPlacement, StaticPoseProblem, StaticPoseReport, average_markers,
    opensim_static_pose, place_markers, place_markers_at, static_pose_problem, static_targets,
};

use talus_dynamics::Workspace;
use talus_io::Trc;
use talus_model::{Model, Vec3};

use crate::ik::CoordinateValue;

/// Why scaling could not be done. Every variant names the setup element at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScaleError {
    /// A setup element is inconsistent with the model, the trial or itself.
    #[error("{element}: {message}")]
    Setup {
        /// The element, e.g. `Measurement 'torso' (line 34), marker pair 1`.
        element: String,
        /// What is wrong.
        message: String,
    },
    /// The scaled model could not be represented (e.g. a negative mass from bad factors).
    #[error("scaled model: {0}")]
    Model(String),
    /// Marker placement's IK could not be set up.
    #[error("MarkerPlacer IKTaskSet: {0}")]
    Ik(String),
}

fn setup_err(element: impl Into<String>, message: impl Into<String>) -> ScaleError {
    ScaleError::Setup {
        element: element.into(),
        message: message.into(),
    }
}

/// A marker pair of a measurement.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerPair {
    /// First marker name.
    pub first: String,
    /// Second marker name.
    pub second: String,
}

/// A body scaled by a measurement, on some of its axes.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyScale {
    /// Body name.
    pub body: String,
    /// Which of X, Y, Z get the factor.
    pub axes: [bool; 3],
}

/// OpenSim's `Measurement`: marker pairs whose mean distance ratio scales some bodies.
#[derive(Debug, Clone, PartialEq)]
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
#[derive(Debug, Clone, PartialEq)]
pub struct ManualScale {
    /// Segment (body) name.
    pub segment: String,
    /// Factors along X, Y, Z.
    pub factors: [f64; 3],
    /// Whether it is used.
    pub apply: bool,
}

/// A step of `scaling_order`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScalingStep {
    /// `measurements`.
    Measurements,
    /// `manualScale`.
    ManualScale,
}

/// OpenSim's `ModelScaler` settings.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalerSettings {
    /// Steps in order.
    pub scaling_order: Vec<ScalingStep>,
    /// Measurements.
    pub measurements: Vec<Measurement>,
    /// Manual scales.
    pub manual_scales: Vec<ManualScale>,
    /// Time range of the static trial averaged for measurements (s).
    pub time_range: (f64, f64),
    /// Keep the mass distribution (masses not scaled by the volume factor before the
    /// subject-mass rescaling).
    pub preserve_mass_distribution: bool,
}

/// A coordinate task of the marker placer's IK.
#[derive(Debug, Clone, PartialEq)]
pub struct PlacerCoordinateTask {
    /// Coordinate name.
    pub name: String,
    /// Weight.
    pub weight: f64,
    /// Target (`PerFrame` is not accepted here).
    pub value: CoordinateValue,
}

/// OpenSim's `MarkerPlacer` settings.
#[derive(Debug, Clone, PartialEq)]
pub struct PlacerSettings {
    /// Applied marker tasks `(name, weight)` in task order. Empty: every model marker that is
    /// in the trial, weight 1 (OpenSim's `MarkersReference` with an empty weight set).
    pub marker_tasks: Vec<(String, f64)>,
    /// Applied coordinate tasks.
    pub coordinate_tasks: Vec<PlacerCoordinateTask>,
    /// Time range averaged (s); clamped to the trial's times as OpenSim does.
    pub time_range: (f64, f64),
    /// Largest marker movement in the range before a warning (m); negative: no check.
    pub max_marker_movement: f64,
    /// Move the model markers (OpenSim's `move_model_markers`, default true).
    pub move_markers: bool,
    /// How the static pose is solved.
    pub pose_solver: PoseSolver,
}

/// How marker placement solves its static pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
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

/// Everything the scale tool needs besides the model and the trial.
#[derive(Debug, Clone, PartialEq)]
pub struct ScaleSettings {
    /// Subject mass (kg); `<= 0` keeps the scaled model's mass.
    pub subject_mass: f64,
    /// The model scaler, if applied.
    pub scaler: Option<ScalerSettings>,
    /// The marker placer, if applied.
    pub placer: Option<PlacerSettings>,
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
    pub warnings: Vec<String>,
}

/// OpenSim's `MarkerData::findFrameRange`: from the last frame at or before `t0` (default
/// the first) to the first frame from there at or after `t1` (default the last).
///
/// # Errors
/// `t0 > t1`, an empty trial, or a range entirely outside the trial's times.
pub fn find_frame_range(
    trc: &Trc,
    t0: f64,
    t1: f64,
    element: &str,
) -> Result<(usize, usize), ScaleError> {
    let n = trc.nframes();
    if t0.is_nan() || t1.is_nan() || t0 > t1 {
        return Err(setup_err(
            element,
            format!("time_range {t0} .. {t1}: the start is after the end (an empty range)"),
        ));
    }
    if n == 0 {
        return Err(setup_err(element, "the marker file has no frames"));
    }
    let (first, last) = (trc.time[0], trc.time[n - 1]);
    if t1 < first || t0 > last {
        return Err(setup_err(
            element,
            format!(
                "time_range {t0} .. {t1} selects no frame of the marker file (times {first} .. {last})"
            ),
        ));
    }
    let start = (0..n).rev().find(|&i| trc.time[i] <= t0).unwrap_or(0);
    let end = (start..n).find(|&i| trc.time[i] >= t1).unwrap_or(n - 1);
    Ok((start, end))
}

/// Scale factors as OpenSim's `ModelScaler::processModel` computes them.
///
/// `trc` is needed only when a measurement is applied. Model distances are taken in
/// [`default_pose`].
///
/// # Errors
/// [`ScaleError::Setup`] naming the measurement and pair for a marker absent from the model
/// or the trial, a zero model distance, no marker file, or an empty time range.
pub fn compute_scale_factors(
    model: &Model,
    trc: Option<&Trc>,
    settings: &ScalerSettings,
) -> Result<FactorsReport, ScaleError> {
    let mut factors = ScaleFactors::unity(model);
    let mut report_m = Vec::new();
    let mut warnings = Vec::new();
    let mut frames = None;
    let q = default_pose(model);
    let mut ws = Workspace::new(model);
    ws.update_positions(model, &q);
    for step in &settings.scaling_order {
        match step {
            ScalingStep::Measurements => {
                for m in settings.measurements.iter().filter(|m| m.apply) {
                    let trc = trc.ok_or_else(|| {
                        setup_err(
                            m.element(),
                            "measurements are used but no marker_file is given",
                        )
                    })?;
                    let (f0, f1) = find_frame_range(
                        trc,
                        settings.time_range.0,
                        settings.time_range.1,
                        "ModelScaler time_range",
                    )?;
                    frames = Some((f0, f1));
                    if m.pairs.is_empty() {
                        warnings.push(format!("{}: no marker pairs; not used", m.element()));
                        continue;
                    }
                    let mut sum = 0.0;
                    let mut pairs = Vec::new();
                    let mut skipped = false;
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
                                .ok_or_else(|| {
                                    setup_err(&el, format!("marker '{name}' is not in the model"))
                                })
                        };
                        let v = (model_pt(&p.first)? - model_pt(&p.second)?).norm();
                        if v.is_nan() || v <= 0.0 {
                            return Err(setup_err(
                                &el,
                                "the two model markers coincide in the default pose (zero model distance)",
                            ));
                        }
                        let col = |name: &str| {
                            trc.marker_index(name).ok_or_else(|| {
                                setup_err(&el, format!("marker '{name}' is not in the marker file"))
                            })
                        };
                        let (c1, c2) = (col(&p.first)?, col(&p.second)?);
                        let nm = trc.nmarkers();
                        let mut e = 0.0;
                        for fi in f0..=f1 {
                            let a = Vec3::from(trc.positions[fi * nm + c1]);
                            let b = Vec3::from(trc.positions[fi * nm + c2]);
                            e += (b - a).norm();
                        }
                        let e = e / (f1 - f0 + 1) as f64;
                        if e.is_nan() {
                            // OpenSim: NaN factor, measurement not used, warning.
                            warnings.push(format!(
                                "{el}: a marker is missing in frames {f0}..={f1}; measurement not used (as OpenSim)"
                            ));
                            skipped = true;
                            break;
                        }
                        pairs.push((v, e));
                        sum += e / v;
                    }
                    if skipped {
                        continue;
                    }
                    let factor = sum / m.pairs.len() as f64;
                    for bs in &m.bodies {
                        match factors.names.iter().position(|n| n == &bs.body) {
                            Some(i) => {
                                for a in 0..3 {
                                    if bs.axes[a] {
                                        factors.factors[i][a] = factor;
                                    }
                                }
                            }
                            None => warnings.push(format!(
                                "{}: body '{}' is not in the model; ignored (as OpenSim)",
                                m.element(),
                                bs.body
                            )),
                        }
                    }
                    report_m.push(MeasurementResult {
                        name: m.name.clone(),
                        pairs,
                        factor,
                    });
                }
            }
            ScalingStep::ManualScale => {
                for s in settings.manual_scales.iter().filter(|s| s.apply) {
                    match factors.names.iter().position(|n| n == &s.segment) {
                        Some(i) => factors.factors[i] = Vec3::from(s.factors),
                        None => warnings.push(format!(
                            "ScaleSet: segment '{}' is not in the model; ignored (as OpenSim)",
                            s.segment
                        )),
                    }
                }
            }
        }
    }
    Ok(FactorsReport {
        factors,
        measurements: report_m,
        frames,
        warnings,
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
    /// Non-fatal findings of all steps.
    pub warnings: Vec<String>,
}

impl ScaleOutput {
    /// The final model: placed if marker placement ran, else scaled.
    pub fn model(&self) -> &Model {
        self.placement.as_ref().map_or(&self.scaled, |p| &p.model)
    }
}

/// OpenSim's `ScaleTool::run`: scale factors, model scaling (with the subject mass), marker
/// placement. `trc` is the static trial (needed for measurements and placement).
///
/// # Errors
/// As [`compute_scale_factors`], [`scale_model`] and [`place_markers`]; nothing is
/// returned half-done.
pub fn run_scale(
    model: &Model,
    trc: Option<&Trc>,
    settings: &ScaleSettings,
) -> Result<ScaleOutput, ScaleError> {
    let mut warnings = Vec::new();
    let (factors, scaled) = match &settings.scaler {
        Some(sc) => {
            let rep = compute_scale_factors(model, trc, sc)?;
            let (m, w) = scale_model(
                model,
                &rep.factors,
                sc.preserve_mass_distribution,
                settings.subject_mass,
            )?;
            warnings.extend(rep.warnings.iter().cloned());
            warnings.extend(w);
            (rep, m)
        }
        None => (
            FactorsReport {
                factors: ScaleFactors::unity(model),
                measurements: Vec::new(),
                frames: None,
                warnings: Vec::new(),
            },
            model.clone(),
        ),
    };
    let placement = match &settings.placer {
        Some(p) => {
            let trc = trc
                .ok_or_else(|| setup_err("MarkerPlacer marker_file", "no marker file is given"))?;
            let pl = place_markers(&scaled, trc, p)?;
            warnings.extend(pl.warnings.iter().cloned());
            Some(pl)
        }
        None => None,
    };
    Ok(ScaleOutput {
        factors,
        scaled,
        placement,
        warnings,
    })
}
