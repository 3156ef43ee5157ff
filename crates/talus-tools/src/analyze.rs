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
//! Output columns are the elements in this order: ligaments, path actuators, muscles.

use talus_dynamics::{Workspace, ligament_tension, path_kinematics};
use talus_io::Table;
use talus_model::{GeometryPath, Model};

/// Settings of an analysis (AnalyzeTool properties).
#[derive(Debug, Clone, PartialEq)]
pub struct AnalyzeSettings {
    /// Low-pass cut-off for the coordinates (Hz); negative: no filtering (OpenSim's -1).
    pub lowpass_cutoff_hz: f64,
    /// Time range (s).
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

/// Why an analysis could not be done.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnalyzeError {
    /// The coordinate data cannot be processed (message from the signal pipeline).
    #[error("coordinates: {0}")]
    Coordinates(String),
    /// The time range selects no frames.
    #[error("time range {0} to {1} s selects no frames of the coordinates")]
    EmptyRange(f64, f64),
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

/// Result of [`run_analyze`]: every series is `[frame][element]`.
#[derive(Debug, Clone, PartialEq)]
pub struct AnalyzeOutput {
    /// Output times (s).
    pub time: Vec<f64>,
    /// Element names (ligaments, then path actuators, then muscles).
    pub names: Vec<String>,
    /// Element kinds, parallel to `names`.
    pub kinds: Vec<ElementKind>,
    /// Path length (m).
    pub length: Vec<Vec<f64>>,
    /// Lengthening speed dL/dt (m/s).
    pub lengthening_speed: Vec<Vec<f64>>,
    /// Tension (N): ligaments by their law, 0 for actuators and muscles.
    pub tension: Vec<Vec<f64>>,
    /// Coordinate names of `moment_arms`, in q order (all coordinates of the model).
    pub coordinates: Vec<String>,
    /// `moment_arms[c][frame][element]`: `-dL/dq_c` (m for rotations, m/m for translations).
    pub moment_arms: Vec<Vec<Vec<f64>>>,
    /// Coordinates used (rad or m), `[frame][q]`.
    pub q: Vec<Vec<f64>>,
    /// Speeds used, `[frame][q]`.
    pub qd: Vec<Vec<f64>>,
    /// Non-fatal notes (missing coordinates, tensions not computed).
    pub warnings: Vec<String>,
}

fn table_of(
    time: &[f64],
    labels: &[String],
    rows: &[Vec<f64>],
    name: &str,
    in_degrees: bool,
) -> Table {
    let mut t = Table::new(labels.to_vec());
    t.meta.name = name.to_string();
    t.meta.version = Some(1);
    t.meta.in_degrees = Some(in_degrees);
    for (time, row) in time.iter().zip(rows) {
        // labels and rows are built together, so shapes agree
        let _ = t.push_row(*time, row);
    }
    t
}

impl AnalyzeOutput {
    /// The results as `(file suffix, table)` pairs, named like OpenSim's MuscleAnalysis
    /// outputs: `PathAnalysis_length`, `PathAnalysis_lengthening_speed`,
    /// `PathAnalysis_tension`, and `PathAnalysis_MomentArm_<coordinate>` for every coordinate
    /// with a non-zero moment arm of some element at some frame. A trial's files are
    /// `<trial>_<suffix>.sto`.
    pub fn tables(&self) -> Vec<(String, Table)> {
        let mut out = vec![
            (
                "PathAnalysis_length".to_string(),
                table_of(&self.time, &self.names, &self.length, "Length", false),
            ),
            (
                "PathAnalysis_lengthening_speed".to_string(),
                table_of(
                    &self.time,
                    &self.names,
                    &self.lengthening_speed,
                    "LengtheningSpeed",
                    false,
                ),
            ),
            (
                "PathAnalysis_tension".to_string(),
                table_of(&self.time, &self.names, &self.tension, "Tension", false),
            ),
        ];
        for (c, arms) in self.coordinates.iter().zip(&self.moment_arms) {
            if arms.iter().flatten().any(|v| *v != 0.0) {
                out.push((
                    format!("PathAnalysis_MomentArm_{c}"),
                    table_of(
                        &self.time,
                        &self.names,
                        arms,
                        &format!("MomentArm_{c}"),
                        false,
                    ),
                ));
            }
        }
        out
    }
}

/// Analyses every ligament, path actuator and muscle of `model` over the motion in
/// `coordinates` (a `.mot`/`.sto` table; degrees allowed, see `meta.in_degrees`; columns may be
/// coordinate names or OpenSim 4 state paths `/jointset/j/c/value`).
///
/// # Errors
/// [`AnalyzeError`] when the coordinates cannot be splined or the time range is empty.
pub fn run_analyze(
    model: &Model,
    coordinates: &Table,
    settings: &AnalyzeSettings,
) -> Result<AnalyzeOutput, AnalyzeError> {
    let nq = model.nq();
    let mut warnings = Vec::new();
    let sc = crate::motion::splined_coordinates(
        model,
        coordinates,
        settings.lowpass_cutoff_hz,
        settings.time_range,
        settings.spline_fit,
    )
    .map_err(|e| AnalyzeError::Coordinates(e.to_string()))?;
    for m in &sc.missing {
        warnings.push(format!(
            "coordinate '{m}' is not in the coordinates file; held at its default"
        ));
    }
    if sc.time.is_empty() {
        return Err(AnalyzeError::EmptyRange(
            settings.time_range.0,
            settings.time_range.1,
        ));
    }
    let nf = sc.time.len();
    let (q, qd) = (sc.q, sc.qd);
    let processed_time = sc.time;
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
    if !model.actuators().is_empty() || !model.muscles().is_empty() {
        warnings.push(
            "path actuator and muscle tensions need controls/activations: written as 0".into(),
        );
    }
    for (name, p) in names.iter().zip(&paths) {
        let unsupported: Vec<String> = p
            .wraps
            .iter()
            .map(|w| model.wrap_object(w.wrap_object))
            .filter(|o| !o.shape.is_supported())
            .map(|o| format!("{} ({})", o.name, o.kind()))
            .collect();
        if !unsupported.is_empty() {
            warnings.push(format!(
                "'{name}' wraps over {}, of a type talus does not apply: its length and moment arms are computed without it",
                unsupported.join(", ")
            ));
        }
    }
    let ne = names.len();
    let mut ws = Workspace::new(model);
    let mut length = Vec::with_capacity(nf);
    let mut speed = Vec::with_capacity(nf);
    let mut tension = Vec::with_capacity(nf);
    let mut arms = vec![vec![vec![0.0; ne]; nf]; nq];
    let nlig = model.ligaments().len();
    for f in 0..nf {
        ws.update_positions(model, &q[f]);
        let mut lrow = vec![0.0; ne];
        let mut srow = vec![0.0; ne];
        let mut trow = vec![0.0; ne];
        for (e, p) in paths.iter().enumerate() {
            let pk = path_kinematics(model, &ws, p, &q[f], &qd[f]);
            lrow[e] = pk.length;
            srow[e] = pk.speed;
            if e < nlig {
                trow[e] = ligament_tension(&model.ligaments()[e], pk.length);
            }
            for k in 0..nq {
                arms[k][f][e] = pk.moment_arms[k];
            }
        }
        length.push(lrow);
        speed.push(srow);
        tension.push(trow);
    }
    Ok(AnalyzeOutput {
        time: processed_time,
        names,
        kinds,
        length,
        lengthening_speed: speed,
        tension,
        coordinates: model.coordinates().iter().map(|c| c.name.clone()).collect(),
        moment_arms: arms,
        q,
        qd,
        warnings,
    })
}
