//! OpenSim's `MarkerPlacer`: static-pose IK on time-averaged markers, then model markers moved
//! onto the experimental ones.

use talus_dynamics::Workspace;
use talus_model::{MarkerId, Model, Vec3};
use talus_trial::{Diagnostics, Markers, WarningCode};

use talus_dynamics::{generalized_forces_to_dq, point_forces_to_generalized};

use super::{PlacerSettings, PoseSolver, find_frame_range};
use crate::ToolError;
use crate::ik::{
    CoordinateRole, CoordinateTaskSpec, CoordinateValue, FrameResult, FrameSettings, IkTasks,
    TaskSpec, solve_frame,
};
use talus_optim::lbfgs::{self, LbfgsSettings, LbfgsStatus};
use talus_optim::lbfgsb::{self, LbfgsbSettings, LbfgsbStatus};

/// The result of marker placement.
#[derive(Debug, Clone)]
pub struct MarkerPlacement {
    /// The model with its markers moved (and, as OpenSim, markers absent from the trial
    /// deleted).
    pub model: Model,
    /// The static pose (length nq, rad or m).
    pub q: Vec<f64>,
    /// Time of the pose (the start of the clamped time range, s).
    pub time: f64,
    /// Per IK marker task: name and distance (m) between model and averaged experimental
    /// marker at the pose, before the markers were moved (OpenSim's reported errors).
    pub marker_errors: Vec<(String, f64)>,
    /// The IK objective at the pose.
    pub objective: f64,
    /// Whether the IK converged.
    pub converged: bool,
    /// Names of the markers moved.
    pub moved: Vec<String>,
    /// Findings (deleted markers, large movement, missing markers).
    pub diagnostics: Diagnostics,
}

/// Mean position (m) of each trial marker over frames `f0..=f1`, skipping missing samples
/// (NaN if missing in all), as OpenSim's `MarkerData::averageFrames`; also the largest
/// per-axis range of each marker over those frames.
pub fn average_markers(trial: &Markers, f0: usize, f1: usize) -> (Vec<Vec3>, Vec<f64>) {
    let nm = trial.nmarkers();
    let mut avg = vec![Vec3::zeros(); nm];
    let mut range = vec![0.0; nm];
    for (k, (a, r)) in avg.iter_mut().zip(range.iter_mut()).enumerate() {
        let mut n = 0usize;
        let mut lo = Vec3::repeat(f64::INFINITY);
        let mut hi = Vec3::repeat(f64::NEG_INFINITY);
        for fi in f0..=f1.min(trial.nframes().saturating_sub(1)) {
            let p = Vec3::from(trial.positions()[fi * nm + k]);
            if p.iter().any(|v| v.is_nan()) {
                continue;
            }
            *a += p;
            lo = lo.inf(&p);
            hi = hi.sup(&p);
            n += 1;
        }
        if n > 0 {
            *a /= n as f64;
            *r = (hi - lo).max();
        } else {
            *a = Vec3::repeat(f64::NAN);
        }
    }
    (avg, range)
}

/// OpenSim's `MarkerPlacer::processModel` on the scaled model.
///
/// 1. The time range is clamped to the trial's times; it must then have `end > start`.
/// 2. Model markers that are not trial markers are deleted (OpenSim's `deleteUnusedMarkers`).
/// 3. IK target: the mean of the trial rows with `start <= t <= end` (OpenSim's
///    `TimeSeriesTable::averageRow`; a marker missing in any of them is missing), solved from
///    the default pose with the marker and coordinate tasks by [`opensim_static_pose`]
///    ([`PoseSolver::OpenSim`], stopping where OpenSim does; falls back to the converged solve
///    with a warning when OpenSim would use IPOPT) or [`crate::ik::solve_frame`]
///    ([`PoseSolver::Converged`]).
/// 4. Each non-fixed model marker is moved onto its experimental position averaged over
///    [`super::find_frame_range`]'s frames, skipping missing samples (`MarkerData::averageFrames`,
///    which can include one more frame than step 3 when no frame falls on the end time).
///
/// # Errors
/// The errors of [`static_targets`] and [`find_frame_range`] for an empty time range or no
/// frames; [`ToolError::PlacerTasks`] and [`ToolError::PlacerFromFile`] for tasks that cannot
/// be matched (unknown coordinate, no usable marker, a `from_file` target).
pub fn place_markers(
    model: &Model,
    trial: &Markers,
    settings: &PlacerSettings,
) -> Result<MarkerPlacement, ToolError> {
    place_markers_at(model, trial, settings, None)
}

/// [`place_markers`] with the static pose given (`Some(q)`, length nq: no IK is solved, e.g.
/// to place markers at another tool's pose) or solved (`None`).
///
/// # Errors
/// As [`place_markers`]; [`ToolError::PoseLength`] if `q` has the wrong length.
pub fn place_markers_at(
    model: &Model,
    trial: &Markers,
    settings: &PlacerSettings,
    pose: Option<&[f64]>,
) -> Result<MarkerPlacement, ToolError> {
    let el = "MarkerPlacer time_range";
    let (t0, t1, target) = static_targets(trial, settings.time_range)?;
    let mut warnings = Diagnostics::default();
    // ---- positions the markers are moved to: MarkerData::averageFrames ----
    let (f0, f1) = find_frame_range(trial, t0, t1, el)?;
    let (placed, range) = average_markers(trial, f0, f1);
    if settings.max_marker_movement > 0.0 {
        for (k, r) in range.iter().enumerate() {
            if *r > settings.max_marker_movement {
                let name = &trial.labels()[k];
                warnings.warn(
                    WarningCode::OutOfRange,
                    Some(name),
                    None,
                    format!(
                        "marker '{name}' moves {r} m in frames {f0}..={f1} (max_marker_movement {})",
                        settings.max_marker_movement
                    ),
                );
            }
        }
    }
    let sp = static_pose_problem(model, trial, settings, &target)?;
    warnings.append(&sp.diagnostics);
    let StaticPoseProblem {
        model: mut m,
        tasks,
        obs,
        targets,
        ..
    } = sp;
    let mut ws = Workspace::new(&m);
    let q_init = super::default_pose(&m);
    let problem = PoseProblem {
        tasks: &tasks,
        obs: &obs,
        targets: &targets,
        q_init: &q_init,
        t0,
    };
    let res = match pose {
        None => solve_static_pose(&m, &mut ws, &problem, settings.pose_solver, &mut warnings),
        Some(q) => {
            if q.len() != m.nq() {
                return Err(ToolError::PoseLength {
                    what: "the given pose",
                    found: q.len(),
                    expected: m.nq(),
                });
            }
            FrameResult {
                marker_errors: crate::ik::marker_errors(&m, &mut ws, &tasks, &obs, q),
                objective: crate::ik::objective(&m, &mut ws, &tasks, &obs, &targets, q),
                q: q.to_vec(),
                iterations: 0,
                converged: true,
            }
        }
    };
    if !res.converged {
        warnings.warn(
            WarningCode::NotConverged,
            None,
            None,
            format!(
                "static pose IK did not converge in {} iterations",
                res.iterations
            ),
        );
    }
    let marker_errors = tasks
        .markers
        .iter()
        .map(|t| t.name.clone())
        .zip(res.marker_errors.iter().copied())
        .collect();
    let moved = if settings.move_markers {
        ws.update_positions(&m, &res.q);
        move_markers(&mut m, &ws, trial, &placed, (f0, f1), &mut warnings)
    } else {
        Vec::new()
    };
    Ok(MarkerPlacement {
        model: m,
        q: res.q,
        time: t0,
        marker_errors,
        objective: res.objective,
        converged: res.converged,
        moved,
        diagnostics: warnings,
    })
}

/// The static pose's IK problem: tasks, observations and targets, start and time.
struct PoseProblem<'a> {
    tasks: &'a IkTasks,
    obs: &'a [Vec3],
    targets: &'a [f64],
    q_init: &'a [f64],
    t0: f64,
}

/// The static pose by `solver` (as OpenSim, falling back to the converged solve with a
/// warning where OpenSim would use IPOPT).
fn solve_static_pose(
    m: &Model,
    ws: &mut Workspace,
    pp: &PoseProblem,
    solver: PoseSolver,
    warnings: &mut Diagnostics,
) -> FrameResult {
    let converged = |ws: &mut Workspace| {
        let ik = FrameSettings::default();
        solve_frame(m, ws, pp.tasks, pp.obs, pp.targets, pp.q_init, pp.t0, &ik)
    };
    match solver {
        PoseSolver::Converged => converged(ws),
        PoseSolver::OpenSim => {
            match opensim_static_pose(m, ws, pp.tasks, pp.obs, pp.targets, pp.q_init) {
                Ok((r, rep)) => {
                    if let Some(why) = rep.abnormal_end() {
                        warnings.warn(
                            WarningCode::NotConverged,
                            None,
                            None,
                            format!(
                                "static pose: {why} after {} iterations; its last point is kept (as OpenSim)",
                                rep.iterations
                            ),
                        );
                    }
                    r
                }
                Err(why) => {
                    warnings.warn(
                        WarningCode::Unsupported,
                        None,
                        None,
                        format!(
                            "static pose: {why}; OpenSim's optimizer (IPOPT) is not reproduced, the pose is solved to convergence instead"
                        ),
                    );
                    converged(ws)
                }
            }
        }
    }
}

/// Moves every non-fixed marker of `m` that is a trial marker onto its averaged experimental
/// position `placed` (per trial marker, m, ground) at the pose of `ws`; returns the names moved.
fn move_markers(
    m: &mut Model,
    ws: &Workspace,
    trial: &Markers,
    placed: &[Vec3],
    (f0, f1): (usize, usize),
    warnings: &mut Diagnostics,
) -> Vec<String> {
    let mut moved = Vec::new();
    for k in 0..m.markers().len() {
        let mk = m.markers()[k].clone();
        if mk.fixed {
            continue;
        }
        let Some(col) = trial.find(&mk.name) else {
            continue;
        };
        let g = placed[col];
        if g.iter().any(|v| v.is_nan()) {
            warnings.warn(
                WarningCode::MarkerMissing,
                Some(&mk.name),
                None,
                format!(
                    "marker '{}' is missing in frames {f0}..={f1}; not moved (as OpenSim)",
                    mk.name
                ),
            );
            continue;
        }
        let local = ws.pose(mk.body).inverse().apply(&g);
        *m.marker_mut(MarkerId(k as u32)).location = local;
        moved.push(mk.name);
    }
    moved
}

/// The static-pose IK problem of marker placement: the model without the markers absent from
/// the trial (OpenSim's `deleteUnusedMarkers`), the matched tasks, the observations (one per
/// marker task, from `target`: averaged trial positions per trial marker, m) and the
/// coordinate targets.
#[derive(Debug, Clone)]
pub struct StaticPoseProblem {
    /// The model with only markers that are in the trial.
    pub model: Model,
    /// Marker and coordinate tasks.
    pub tasks: IkTasks,
    /// Observed position per marker task (m, NaN = missing).
    pub obs: Vec<Vec3>,
    /// Coordinate-task targets (rad or m).
    pub targets: Vec<f64>,
    /// Findings (deleted markers, ignored tasks).
    pub diagnostics: Diagnostics,
}

/// Builds the [`StaticPoseProblem`] (see [`place_markers`]).
///
/// # Errors
/// [`ToolError::PlacerFromFile`] for a `from_file` coordinate task, [`ToolError::PlacerTasks`]
/// for tasks that cannot be matched.
pub fn static_pose_problem(
    model: &Model,
    trial: &Markers,
    settings: &PlacerSettings,
    target: &[Vec3],
) -> Result<StaticPoseProblem, ToolError> {
    let mut warnings = Diagnostics::default();
    // ---- the model, without markers absent from the trial ----
    let mut m = model.clone();
    let mut deleted = Vec::new();
    m.retain_markers(|mk| {
        let keep = trial.find(&mk.name).is_some();
        if !keep {
            deleted.push(mk.name.clone());
        }
        keep
    });
    if !deleted.is_empty() {
        warnings.warn(
            WarningCode::NotFound,
            None,
            None,
            format!(
                "deleted {} model marker(s) not in the marker file (as OpenSim): {}",
                deleted.len(),
                deleted.join(", ")
            ),
        );
    }
    // ---- IK ----
    let mut coords = Vec::new();
    for c in &settings.coordinate_tasks {
        if c.value == CoordinateValue::FromFile {
            return Err(ToolError::PlacerFromFile {
                coordinate: c.name.clone(),
            });
        }
        coords.push(CoordinateTaskSpec {
            name: c.name.clone(),
            weight: c.weight,
            value: c.value.clone(),
        });
    }
    let spec = TaskSpec {
        markers: if settings.marker_tasks.is_empty() {
            None
        } else {
            Some(settings.marker_tasks.clone())
        },
        coordinates: coords,
    };
    let tasks =
        IkTasks::new(&m, trial.labels(), &spec).map_err(|e| ToolError::PlacerTasks(Box::new(e)))?;
    warnings.append(&tasks.diagnostics);
    let obs: Vec<Vec3> = tasks.markers.iter().map(|t| target[t.trc_index]).collect();
    let targets = tasks.coordinate_targets(&m, 0);
    Ok(StaticPoseProblem {
        model: m,
        tasks,
        obs,
        targets,
        diagnostics: warnings,
    })
}

/// The IK targets of marker placement: the time range clamped to the trial, and the mean of
/// the trial rows with `t0 <= t <= t1` per trial marker (OpenSim's
/// `TimeSeriesTable::averageRow`; a marker missing in any row is NaN).
///
/// # Errors
/// [`ToolError::EmptyTrial`]; [`ToolError::TimeRangeEmptyInTrial`] if the clamped range is
/// empty (`t1 <= t0`); [`ToolError::TimeRangeBetweenFrames`] if it holds no row.
pub fn static_targets(
    trial: &Markers,
    time_range: (f64, f64),
) -> Result<(f64, f64, Vec<Vec3>), ToolError> {
    let el = "MarkerPlacer time_range";
    let time = trial.time();
    let n = time.len();
    if n == 0 {
        return Err(ToolError::EmptyTrial {
            element: "MarkerPlacer marker_file".into(),
        });
    }
    let (mut t0, mut t1) = time_range;
    t0 = t0.max(time[0]);
    t1 = t1.min(time[n - 1]);
    if t0.is_nan() || t1.is_nan() || t1 <= t0 {
        return Err(ToolError::TimeRangeEmptyInTrial {
            element: el.into(),
            start: time_range.0,
            end: time_range.1,
            clamped_start: t0,
            clamped_end: t1,
        });
    }
    // ---- IK targets: averageRow ----
    let nm = trial.nmarkers();
    let rows: Vec<usize> = (0..n).filter(|&i| time[i] >= t0 && time[i] <= t1).collect();
    if rows.is_empty() {
        return Err(ToolError::TimeRangeBetweenFrames {
            element: el.into(),
            start: t0,
            end: t1,
        });
    }
    let mut target = vec![Vec3::zeros(); nm];
    for &r in &rows {
        for (k, t) in target.iter_mut().enumerate() {
            *t += Vec3::from(trial.positions()[r * nm + k]);
        }
    }
    for t in &mut target {
        *t /= rows.len() as f64;
    }
    Ok((t0, t1, target))
}

/// Which of Simbody's optimizers minimised the static pose, and how it ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AssemblerOptimizer {
    /// None: the goal at the start was already below `(accuracy / 10)^2`.
    NotRun,
    /// `LBFGSOptimizer` (no bounds), with its end.
    Lbfgs(LbfgsStatus),
    /// `LBFGSBOptimizer` (some free coordinate clamped), with its end.
    Lbfgsb(LbfgsbStatus),
}

/// How [`opensim_static_pose`]'s minimisation went.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticPoseReport {
    /// The optimizer and its end.
    pub optimizer: AssemblerOptimizer,
    /// Optimizer iterations.
    pub iterations: usize,
    /// Objective-and-gradient evaluations of the optimizer (OpenSim's `grad` count of the
    /// `Assembler`'s debug log); 0 when it did not run.
    pub evaluations: usize,
    /// Simbody's goal (half the IK objective) at the returned pose.
    pub f: f64,
}

impl StaticPoseReport {
    /// Whether the optimizer's own stopping test held (or it did not need to run).
    pub fn converged(&self) -> bool {
        match self.optimizer {
            AssemblerOptimizer::NotRun => true,
            AssemblerOptimizer::Lbfgs(s) => s == LbfgsStatus::Converged,
            AssemblerOptimizer::Lbfgsb(s) => s.converged(),
        }
    }

    /// A description of the optimizer's failure (Simbody throws there and the `Assembler`
    /// keeps the optimizer's last point), `None` if it converged.
    pub fn abnormal_end(&self) -> Option<String> {
        match self.optimizer {
            AssemblerOptimizer::NotRun | AssemblerOptimizer::Lbfgs(LbfgsStatus::Converged) => None,
            AssemblerOptimizer::Lbfgs(LbfgsStatus::LineSearch(info)) => Some(format!(
                "Simbody's LBFGS line search ended with status {info}"
            )),
            AssemblerOptimizer::Lbfgsb(s) => match s {
                LbfgsbStatus::ConvergedProjectedGradient
                | LbfgsbStatus::ConvergedRelativeReduction => None,
                LbfgsbStatus::AbnormalLineSearch(info) => Some(format!(
                    "Simbody's LBFGS-B line search failed (info {info})"
                )),
                LbfgsbStatus::NonFinite => {
                    Some("the goal or its gradient became non-finite in LBFGS-B".to_string())
                }
                LbfgsbStatus::MaxIterations => {
                    Some("LBFGS-B reached its iteration limit".to_string())
                }
                LbfgsbStatus::InvalidInput => {
                    Some("LBFGS-B rejected the coordinate bounds".to_string())
                }
            },
        }
    }
}

/// The static pose as OpenSim 4.6's `MarkerPlacer` solves it: Simbody's `Assembler` with the
/// coordinate goals `w_c (q_c - r_c)^2 / 2` (task order) and one `Markers` goal
/// `sum_i w_i |x_i - y_i|^2 / (2 W)` (half the IK objective of [`crate::ik`]), minimised from
/// `q_init` (the default pose) over the free coordinates with the analytic gradient and the
/// `Assembler`'s settings (accuracy 1e-4, history 50) by the optimizer Simbody's `Optimizer`
/// picks: [`lbfgs::minimize`] when no free coordinate is clamped, else
/// [`lbfgsb::minimize`] with the clamped ranges as bounds (`pgtol` = accuracy, `factr` 1e7).
/// As `Assembler::assemble`: no optimisation if the goal is already below
/// `(accuracy/10)^2`; when the optimizer fails (Simbody throws) its last point is kept; the
/// start is kept if the optimizer ends higher.
///
/// Returns the pose (`objective` in the units of [`crate::ik::objective`]; `iterations`:
/// optimizer iterations; `converged`: the optimizer's stopping test held) and the report.
///
/// # Errors
/// When Simbody would not use LBFGS or LBFGS-B: [`ToolError::ConstrainedCoordinate`] for a
/// locked, prescribed or coupled coordinate (constraints: IPOPT),
/// [`ToolError::NoFreeCoordinate`].
///
/// # Panics
/// On length mismatches (contract violation).
#[track_caller]
pub fn opensim_static_pose(
    model: &Model,
    ws: &mut Workspace,
    tasks: &IkTasks,
    obs: &[Vec3],
    targets: &[f64],
    q_init: &[f64],
) -> Result<(FrameResult, StaticPoseReport), ToolError> {
    tasks.check_frame_inputs(model, obs, targets, q_init);
    for (k, r) in tasks.roles.iter().enumerate() {
        let role = match r {
            CoordinateRole::Free(_) => continue,
            CoordinateRole::Locked(_) => "locked",
            CoordinateRole::Prescribed => "prescribed",
            CoordinateRole::Coupled(_) => "coupled (an enforced coupler constraint)",
        };
        return Err(ToolError::ConstrainedCoordinate {
            coordinate: model.coordinates()[k].name.clone(),
            role,
        });
    }
    if tasks.free.is_empty() {
        return Err(ToolError::NoFreeCoordinate);
    }
    let mut goal = AssemblerGoal::new(model, tasks, obs, targets);
    let mut q = q_init.to_vec();
    let mut x: Vec<f64> = tasks.free.iter().map(|&k| q_init[k]).collect();
    let x0 = x.clone();
    let f0 = goal.eval(ws, &mut q, &x0, None);
    let tolerance = 1e-4 / 10.0; // Assembler::getErrorToleranceInUse at accuracy 1e-4
    let report = if f0 <= tolerance * tolerance {
        StaticPoseReport {
            optimizer: AssemblerOptimizer::NotRun,
            iterations: 0,
            evaluations: 0,
            f: f0,
        }
    } else {
        let mut qq = q.clone();
        let mut rep = minimise(&mut goal, ws, &mut qq, &mut x);
        rep.f = goal.eval(ws, &mut q, &x, None);
        if rep.f > f0 {
            x.copy_from_slice(&x0);
            rep.f = f0;
        }
        rep
    };
    for (i, &k) in tasks.free.iter().enumerate() {
        q[k] = x[i];
    }
    let result = FrameResult {
        marker_errors: crate::ik::marker_errors(model, ws, tasks, obs, &q),
        objective: crate::ik::objective(model, ws, tasks, obs, targets, &q),
        iterations: report.iterations,
        converged: report.converged(),
        q,
    };
    Ok((result, report))
}

/// Simbody's Assembler goal of the static pose (see [`opensim_static_pose`]) and its
/// analytic gradient, with the buffers they need.
struct AssemblerGoal<'a> {
    model: &'a Model,
    tasks: &'a IkTasks,
    obs: &'a [Vec3],
    targets: &'a [f64],
    /// Present marker tasks in Simbody's order: mobilized-body order, then their markers.
    order: Vec<usize>,
    /// Sum of the present markers' weights.
    wtot: f64,
    point_forces: Vec<(talus_model::BodyId, Vec3, Vec3)>,
    qgrad: Vec<f64>,
    mg: Vec<f64>,
}

impl<'a> AssemblerGoal<'a> {
    fn new(model: &'a Model, tasks: &'a IkTasks, obs: &'a [Vec3], targets: &'a [f64]) -> Self {
        let mut order: Vec<usize> = (0..tasks.markers.len())
            .filter(|&i| obs[i].iter().all(|v| v.is_finite()))
            .collect();
        order.sort_by_key(|&i| (tasks.markers[i].body.index(), tasks.markers[i].trc_index));
        let wtot: f64 = order.iter().map(|&i| tasks.markers[i].weight).sum();
        Self {
            model,
            tasks,
            obs,
            targets,
            point_forces: Vec::with_capacity(order.len()),
            order,
            wtot,
            qgrad: vec![0.0; model.nq()],
            mg: vec![0.0; model.nq()],
        }
    }

    /// The goal at the free coordinates `x` (written into `q`, positions stage updated), and
    /// its gradient into `grad` when given.
    fn eval(
        &mut self,
        ws: &mut Workspace,
        q: &mut [f64],
        x: &[f64],
        grad: Option<&mut [f64]>,
    ) -> f64 {
        let (model, tasks) = (self.model, self.tasks);
        for (i, &k) in tasks.free.iter().enumerate() {
            q[k] = x[i];
        }
        ws.update_positions(model, q);
        let mut f = 0.0;
        for (c, t) in tasks.coordinates.iter().zip(self.targets) {
            let d = q[c.coord.index()] - t;
            f += c.weight * (d * d / 2.0);
        }
        let mut goal = 0.0;
        for &i in &self.order {
            let mk = &tasks.markers[i];
            let e = ws.point_position(mk.body, &mk.location) - self.obs[i];
            goal += mk.weight * e.norm_squared();
        }
        if self.wtot > 0.0 {
            f += goal / (2.0 * self.wtot);
        }
        if let Some(grad) = grad {
            self.gradient(ws, q, grad);
        }
        f
    }

    /// The goal's gradient over the free coordinates at the pose of `ws` (`q`).
    fn gradient(&mut self, ws: &mut Workspace, q: &[f64], grad: &mut [f64]) {
        let (model, tasks) = (self.model, self.tasks);
        self.qgrad.iter_mut().for_each(|v| *v = 0.0);
        for (c, t) in tasks.coordinates.iter().zip(self.targets) {
            self.qgrad[c.coord.index()] += c.weight * (q[c.coord.index()] - t);
        }
        if self.wtot > 0.0 {
            // sum_i w_i J_i^T (x_i - y_i), in one sweep over the tree, then in q (N^-T).
            self.point_forces.clear();
            let obs = self.obs;
            self.point_forces.extend(self.order.iter().map(|&i| {
                let mk = &tasks.markers[i];
                let x = ws.point_position(mk.body, &mk.location);
                (mk.body, x, (x - obs[i]) * mk.weight)
            }));
            point_forces_to_generalized(model, ws, self.point_forces.iter().copied(), &mut self.mg);
            generalized_forces_to_dq(model, ws, &mut self.mg);
            for (g, v) in self.qgrad.iter_mut().zip(&self.mg) {
                *g += v / self.wtot;
            }
        }
        for (i, &k) in tasks.free.iter().enumerate() {
            grad[i] = self.qgrad[k];
        }
    }
}

/// Minimises the goal from `x` with the optimizer Simbody's `Optimizer` picks: LBFGS-B with
/// the clamped ranges as bounds when a free coordinate is clamped, else LBFGS (`q`: the pose
/// buffer the goal writes into).
fn minimise(
    goal: &mut AssemblerGoal,
    ws: &mut Workspace,
    q: &mut [f64],
    x: &mut [f64],
) -> StaticPoseReport {
    let bounds = &goal.tasks.bounds;
    let bounded = bounds.iter().any(|b| b[0].is_finite() || b[1].is_finite());
    if bounded {
        let lower: Vec<f64> = bounds.iter().map(|b| b[0]).collect();
        let upper: Vec<f64> = bounds.iter().map(|b| b[1]).collect();
        let settings = LbfgsbSettings {
            history: 50,
            pgtol: 1e-4,
            factr: 1e7,
            max_iterations: None,
        };
        let r = lbfgsb::minimize(x, &lower, &upper, &settings, |x, g| {
            goal.eval(ws, q, x, Some(g))
        });
        StaticPoseReport {
            optimizer: AssemblerOptimizer::Lbfgsb(r.status),
            iterations: r.iterations,
            evaluations: r.evaluations,
            f: r.f,
        }
    } else {
        let r = lbfgs::minimize(x, &LbfgsSettings::default(), |x, g| {
            goal.eval(ws, q, x, Some(g))
        });
        StaticPoseReport {
            optimizer: AssemblerOptimizer::Lbfgs(r.status),
            iterations: r.iterations,
            evaluations: r.evaluations,
            f: r.f,
        }
    }
}
