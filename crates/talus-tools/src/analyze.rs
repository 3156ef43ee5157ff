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
//!    `dL/dt = sum_k (dL/dq_k) qd_k` and moment arms as OpenSim's `computeMomentArm`: the
//!    partial derivatives `g_k = -dL/dq_k` ([`talus_dynamics::path_kinematics`], wrapped over
//!    cylinders, spheres and ellipsoids as OpenSim does; other wrap types are ignored with a
//!    warning), then along the model's enforced coordinate couplers
//!    ([`talus_dynamics::Coupling`]): about a coordinate of a coupler chain, the derivative
//!    of `-L` with the chain moved on its constraint (`r_k = sum_j c_j g_j / c_k`), about
//!    independent and dependent (coupled) coordinates alike; `r_k = g_k` elsewhere. About a
//!    dependent coordinate whose factor `c_k` is 0 at some frame of the motion (a constant
//!    coupler, a spline's turning point) the moment arm is not defined (OpenSim writes NaN):
//!    its moment arms are 0 at every frame, so no file is written for it, and a warning
//!    names it.
//! 3. Tension: ligaments by their law at the current length (rate-independent, as OpenSim's
//!    `Ligament`); path actuators and muscles need controls or activations talus does not have
//!    here, so their tension columns are 0 and a warning says so.
//!
//! [`run`] takes the coordinates as read from a `.mot` ([`AnalyzeInput`]); the [`AnalyzeOutput`]
//! holds the q and qd used and one labelled table per quantity. Output columns are the
//! elements in this order: ligaments, path actuators, muscles.
//!
//! Memory: the outputs are elements x frames per quantity, and there are 3 + (coordinates)
//! quantities (1.1 GB of numbers for 100 000 frames of gait2354's 54 muscles and 23
//! coordinates). [`run`] holds them once. [`Analysis`] is the same computation in two steps
//! for a caller that writes the frames as they come ([`Analysis::new`]: step 1 and the
//! warnings; [`Analysis::for_each_frame`]: step 2 and 3, one frame at a time), so that only
//! the splined coordinates are held; `talus analyze` writes its files so.

use serde::{Deserialize, Serialize};
use talus_dynamics::{Coupling, Workspace, ligament_tension, path_kinematics_into};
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
    /// Per coordinate of the model (q order): its name and the moment arms of every element
    /// (`-dL/dq` along the couplers, module doc; m for rotations, m/m for translations); table
    /// name `MomentArm_<coordinate>`.
    pub moment_arms: Vec<(String, Table)>,
    /// Warnings: missing coordinates, tensions not computed, unsupported wrap objects,
    /// couplers that cannot be honoured.
    pub diagnostics: Diagnostics,
}

impl AnalyzeOutput {
    /// Output times (s).
    pub fn time(&self) -> &[f64] {
        self.trajectory.time()
    }

    /// The results as `(file suffix, table)` pairs, named like OpenSim's MuscleAnalysis
    /// outputs ([`Quantity::file_suffix`]): `PathAnalysis_length`,
    /// `PathAnalysis_lengthening_speed`, `PathAnalysis_tension`, and
    /// `PathAnalysis_MomentArm_<coordinate>` for every coordinate with a non-zero moment arm
    /// of some element at some frame. A trial's files are `<trial>_<suffix>.sto`.
    pub fn tables(&self) -> Vec<(String, &Table)> {
        let mut out = vec![
            ("PathAnalysis_length".to_string(), &self.length),
            (
                "PathAnalysis_lengthening_speed".to_string(),
                &self.lengthening_speed,
            ),
            ("PathAnalysis_tension".to_string(), &self.tension),
        ];
        for (c, arms) in &self.moment_arms {
            if arms.data.iter().any(|v| *v != 0.0) {
                out.push((format!("PathAnalysis_MomentArm_{c}"), arms));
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

/// The quantities of an analysis, one table (and one file) each.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Path length (m).
    Length,
    /// Lengthening speed dL/dt (m/s).
    LengtheningSpeed,
    /// Tension (N).
    Tension,
    /// Moment arms about the coordinate with this index (q order).
    MomentArm(usize),
}

impl Quantity {
    /// The quantities in output order: length, lengthening speed, tension, then the moment
    /// arms of every coordinate of `model` in q order.
    pub fn all(model: &Model) -> impl Iterator<Item = Quantity> {
        [
            Quantity::Length,
            Quantity::LengtheningSpeed,
            Quantity::Tension,
        ]
        .into_iter()
        .chain((0..model.nq()).map(Quantity::MomentArm))
    }

    /// The table's name: `Length`, `LengtheningSpeed`, `Tension`, `MomentArm_<coordinate>`.
    pub fn table_name(self, model: &Model) -> String {
        match self {
            Quantity::Length => "Length".into(),
            Quantity::LengtheningSpeed => "LengtheningSpeed".into(),
            Quantity::Tension => "Tension".into(),
            Quantity::MomentArm(k) => format!("MomentArm_{}", model.coordinates()[k].name),
        }
    }

    /// The file suffix, as OpenSim's MuscleAnalysis names its outputs:
    /// `PathAnalysis_length`, `PathAnalysis_lengthening_speed`, `PathAnalysis_tension`,
    /// `PathAnalysis_MomentArm_<coordinate>` (see [`AnalyzeOutput::tables`]).
    pub fn file_suffix(self, model: &Model) -> String {
        match self {
            Quantity::Length => "PathAnalysis_length".into(),
            Quantity::LengtheningSpeed => "PathAnalysis_lengthening_speed".into(),
            Quantity::Tension => "PathAnalysis_tension".into(),
            Quantity::MomentArm(k) => {
                format!("PathAnalysis_MomentArm_{}", model.coordinates()[k].name)
            }
        }
    }
}

/// One frame of an analysis, every slice in element order (`names`).
#[derive(Debug, Clone, Copy)]
pub struct AnalyzeFrame<'a> {
    /// Output frame.
    pub index: usize,
    /// Time (s).
    pub time: f64,
    /// Path lengths (m).
    pub length: &'a [f64],
    /// Lengthening speeds (m/s).
    pub lengthening_speed: &'a [f64],
    /// Tensions (N).
    pub tension: &'a [f64],
    /// Moment arms, coordinate-major (`[k * elements + e]`).
    moment_arms: &'a [f64],
}

impl<'a> AnalyzeFrame<'a> {
    /// The moment arms (module doc) of every element about coordinate `k`.
    pub fn moment_arms(&self, k: usize) -> &'a [f64] {
        let ne = self.length.len();
        &self.moment_arms[k * ne..(k + 1) * ne]
    }

    /// The values of `quantity` in this frame, one per element.
    pub fn values(&self, quantity: Quantity) -> &'a [f64] {
        match quantity {
            Quantity::Length => self.length,
            Quantity::LengtheningSpeed => self.lengthening_speed,
            Quantity::Tension => self.tension,
            Quantity::MomentArm(k) => self.moment_arms(k),
        }
    }
}

/// Step 1 of the module doc: the coordinates of `input` filtered and splined (q, qd, qdd at
/// the output times, labelled with the model's coordinates in q order), and a warning per
/// model coordinate the table lacks (held at its default, speed 0).
///
/// # Errors
/// [`ToolError::CoordinateProcessing`] when the coordinates cannot be splined,
/// [`ToolError::EmptyCoordinateRange`] when the time range is empty.
pub fn coordinates(
    model: &Model,
    input: &AnalyzeInput,
    settings: &AnalyzeSettings,
) -> Result<(Trajectory, Diagnostics), ToolError> {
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
    let trajectory = sc.trajectory;
    if trajectory.nframes() == 0 {
        return Err(ToolError::EmptyCoordinateRange {
            start: settings.time_range.0,
            end: settings.time_range.1,
        });
    }
    Ok((trajectory, warnings))
}

/// An analysis prepared over a motion (module doc): the coordinates splined, the elements
/// listed and the warnings raised; its frames come from [`Analysis::for_each_frame`].
#[derive(Debug, Clone)]
pub struct Analysis<'m> {
    model: &'m Model,
    trajectory: Trajectory,
    /// Per coordinate: its moment arms are not defined at some frame (module doc, step 2).
    undefined: Vec<bool>,
    names: Vec<String>,
    kinds: Vec<ElementKind>,
    paths: Vec<&'m GeometryPath>,
    diagnostics: Diagnostics,
}

impl<'m> Analysis<'m> {
    /// Step 1 of the module doc, the elements, and the warnings (missing coordinates,
    /// tensions not computed, unsupported wrap objects).
    ///
    /// # Errors
    /// [`ToolError::CoordinateProcessing`] when the coordinates cannot be splined,
    /// [`ToolError::EmptyCoordinateRange`] when the time range is empty.
    pub fn new(
        model: &'m Model,
        input: &AnalyzeInput,
        settings: &AnalyzeSettings,
    ) -> Result<Self, ToolError> {
        let (trajectory, mut warnings) = coordinates(model, input, settings)?;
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
        let undefined = undefined_moment_arms(model, &trajectory, &mut warnings);
        if let Some(why) = Coupling::new(model).error() {
            warnings.warn(
                WarningCode::Unsupported,
                None,
                None,
                format!(
                    "moment arms are the partial derivatives -dL/dq, without the couplers: {why}"
                ),
            );
        }
        Ok(Self {
            model,
            trajectory,
            undefined,
            names,
            kinds,
            paths,
            diagnostics: warnings,
        })
    }

    /// Output frames.
    pub fn nframes(&self) -> usize {
        self.trajectory.nframes()
    }

    /// Output times (s).
    pub fn time(&self) -> &[f64] {
        self.trajectory.time()
    }

    /// Element names (ligaments, then path actuators, then muscles).
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The coordinates and speeds used.
    pub fn trajectory(&self) -> &Trajectory {
        &self.trajectory
    }

    /// The warnings of step 1.
    pub fn diagnostics(&self) -> &Diagnostics {
        &self.diagnostics
    }

    /// The warnings as text lines, in the order raised.
    pub fn warning_lines(&self) -> Vec<String> {
        self.diagnostics.lines(|f| format!("frame {f}: "))
    }

    /// The table of `quantity` without rows: its name, labels (the elements) and metadata,
    /// those of the tables of [`run`] (for a writer that adds the rows as they come).
    pub fn table_header(&self, quantity: Quantity) -> Table {
        result_table(
            &quantity.table_name(self.model),
            self.names.clone(),
            &[],
            Vec::new(),
        )
    }

    /// Steps 2 and 3 of the module doc, frame by frame in time order: `f` gets each frame (its
    /// slices live until `f` returns); the first error of `f` stops the loop and is returned.
    ///
    /// # Errors
    /// The first error of `f`.
    pub fn for_each_frame<E>(
        &self,
        mut f: impl FnMut(&AnalyzeFrame) -> Result<(), E>,
    ) -> Result<(), E> {
        let model = self.model;
        let (nq, ne) = (model.nq(), self.names.len());
        let nlig = model.ligaments().len();
        let mut ws = Workspace::new(model);
        let mut coupling = Coupling::new(model);
        let mut length = vec![0.0; ne];
        let mut speed = vec![0.0; ne];
        let mut tension = vec![0.0; ne];
        let mut arms = vec![0.0; nq * ne];
        let mut ma = vec![0.0; nq];
        let traj = &self.trajectory;
        let qd_all = traj.series(Series::Qd).unwrap_or(&[]);
        for fi in 0..traj.nframes() {
            let (q, qd) = (traj.q(fi), &qd_all[fi * nq..(fi + 1) * nq]);
            ws.update_positions(model, q);
            coupling.update(model, q);
            for (e, p) in self.paths.iter().enumerate() {
                let (l, v) = path_kinematics_into(model, &ws, p, q, qd, &mut ma);
                coupling.moment_arms_along(&mut ma);
                for (r, u) in ma.iter_mut().zip(&self.undefined) {
                    if *u {
                        *r = 0.0;
                    }
                }
                length[e] = l;
                speed[e] = v;
                if e < nlig {
                    tension[e] = ligament_tension(&model.ligaments()[e], l);
                }
                for (k, r) in ma.iter().enumerate() {
                    arms[k * ne + e] = *r;
                }
            }
            f(&AnalyzeFrame {
                index: fi,
                time: traj.time()[fi],
                length: &length,
                lengthening_speed: &speed,
                tension: &tension,
                moment_arms: &arms,
            })?;
        }
        Ok(())
    }
}

/// The coordinates whose moment arms are not defined at some frame of `trajectory`:
/// dependents of enforced couplers whose coupling factor is 0 there (module doc, step 2),
/// each named in a warning with its first such frame.
fn undefined_moment_arms(
    model: &Model,
    trajectory: &Trajectory,
    warnings: &mut Diagnostics,
) -> Vec<bool> {
    let mut coupling = Coupling::new(model);
    let mut undefined = vec![false; model.nq()];
    if !coupling.is_active() {
        return undefined;
    }
    for fi in 0..trajectory.nframes() {
        coupling.update(model, trajectory.q(fi));
        for (k, c) in coupling.factors().iter().enumerate() {
            if *c == 0.0 && !undefined[k] {
                undefined[k] = true;
                let name = &model.coordinates()[k].name;
                warnings.warn(
                    WarningCode::Other,
                    Some(name),
                    Some(fi),
                    format!(
                        "moment arms about '{name}' are not defined: its coupler's slope is 0 \
                         (at t = {} s first; OpenSim writes NaN); not written",
                        trajectory.time()[fi]
                    ),
                );
            }
        }
    }
    undefined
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
    run_with_progress(model, input, settings, &mut |_, _| {})
}

/// [`run`], calling `progress(done, total)` after each frame.
///
/// # Errors
/// As [`run`].
pub fn run_with_progress(
    model: &Model,
    input: &AnalyzeInput,
    settings: &AnalyzeSettings,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<AnalyzeOutput, ToolError> {
    let an = Analysis::new(model, input, settings)?;
    let (nq, ne, nf) = (model.nq(), an.names.len(), an.nframes());
    let mut length = Vec::with_capacity(nf * ne);
    let mut speed = Vec::with_capacity(nf * ne);
    let mut tension = Vec::with_capacity(nf * ne);
    let mut arms: Vec<Vec<f64>> = (0..nq).map(|_| Vec::with_capacity(nf * ne)).collect();
    an.for_each_frame(|fr| -> Result<(), std::convert::Infallible> {
        length.extend_from_slice(fr.length);
        speed.extend_from_slice(fr.lengthening_speed);
        tension.extend_from_slice(fr.tension);
        for (k, a) in arms.iter_mut().enumerate() {
            a.extend_from_slice(fr.moment_arms(k));
        }
        progress(fr.index + 1, nf);
        Ok(())
    })
    .unwrap_or_else(|e| match e {});
    let Analysis {
        trajectory,
        names,
        kinds,
        diagnostics,
        ..
    } = an;
    let time = trajectory.time();
    let table =
        |q: Quantity, data: Vec<f64>| result_table(&q.table_name(model), names.clone(), time, data);
    let moment_arms = arms
        .into_iter()
        .enumerate()
        .map(|(k, a)| {
            (
                model.coordinates()[k].name.clone(),
                table(Quantity::MomentArm(k), a),
            )
        })
        .collect();
    let out = AnalyzeOutput {
        length: table(Quantity::Length, length),
        lengthening_speed: table(Quantity::LengtheningSpeed, speed),
        tension: table(Quantity::Tension, tension),
        moment_arms,
        names,
        kinds,
        trajectory,
        diagnostics,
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
