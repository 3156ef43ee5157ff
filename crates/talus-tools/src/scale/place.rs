//! OpenSim's `MarkerPlacer`: static-pose IK on time-averaged markers, then model markers moved
//! onto the experimental ones.

use talus_dynamics::Workspace;
use talus_io::Trc;
use talus_model::{MarkerId, Model, Vec3};

use talus_dynamics::{generalized_forces_to_dq, point_forces_to_generalized};

use super::lbfgs::{self, LbfgsSettings, LbfgsStatus};
use super::lbfgsb::{self, LbfgsbSettings, LbfgsbStatus};
use super::{PlacerSettings, PoseSolver, ScaleError, find_frame_range, setup_err};
use crate::ik::{
    CoordinateRole, CoordinateTaskSpec, CoordinateValue, FrameResult, IkSettings, IkTasks,
    TaskSpec, solve_frame,
};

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
    pub warnings: Vec<String>,
}

/// Mean position (m) of each trial marker over frames `f0..=f1`, skipping missing samples
/// (NaN if missing in all), as OpenSim's `MarkerData::averageFrames`; also the largest
/// per-axis range of each marker over those frames.
pub fn average_markers(trc: &Trc, f0: usize, f1: usize) -> (Vec<Vec3>, Vec<f64>) {
    let nm = trc.nmarkers();
    let mut avg = vec![Vec3::zeros(); nm];
    let mut range = vec![0.0; nm];
    for (k, (a, r)) in avg.iter_mut().zip(range.iter_mut()).enumerate() {
        let mut n = 0usize;
        let mut lo = Vec3::repeat(f64::INFINITY);
        let mut hi = Vec3::repeat(f64::NEG_INFINITY);
        for fi in f0..=f1.min(trc.nframes().saturating_sub(1)) {
            let p = Vec3::from(trc.positions[fi * nm + k]);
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
/// [`ScaleError::Setup`] for an empty time range or no frames; [`ScaleError::Ik`] for tasks
/// that cannot be matched (unknown coordinate, no usable marker, a `PerFrame` target).
pub fn place_markers(
    model: &Model,
    trc: &Trc,
    settings: &PlacerSettings,
) -> Result<MarkerPlacement, ScaleError> {
    place_markers_at(model, trc, settings, None)
}

/// [`place_markers`] with the static pose given (`Some(q)`, length nq: no IK is solved, e.g.
/// to place markers at another tool's pose) or solved (`None`).
///
/// # Errors
/// As [`place_markers`]; [`ScaleError::Ik`] if `q` has the wrong length.
pub fn place_markers_at(
    model: &Model,
    trc: &Trc,
    settings: &PlacerSettings,
    pose: Option<&[f64]>,
) -> Result<MarkerPlacement, ScaleError> {
    let el = "MarkerPlacer time_range";
    let n = trc.nframes();
    if n == 0 {
        return Err(setup_err(
            "MarkerPlacer marker_file",
            "the marker file has no frames",
        ));
    }
    let (t0, t1, target) = static_targets(trc, settings.time_range)?;
    let mut warnings = Vec::new();
    // ---- positions the markers are moved to: MarkerData::averageFrames ----
    let (f0, f1) = find_frame_range(trc, t0, t1, el)?;
    let (placed, range) = average_markers(trc, f0, f1);
    if settings.max_marker_movement > 0.0 {
        for (k, r) in range.iter().enumerate() {
            if *r > settings.max_marker_movement {
                warnings.push(format!(
                    "marker '{}' moves {r} m in frames {f0}..={f1} (max_marker_movement {})",
                    trc.marker_names[k], settings.max_marker_movement
                ));
            }
        }
    }
    let sp = static_pose_problem(model, trc, settings, &target)?;
    warnings.extend(sp.warnings.iter().cloned());
    let StaticPoseProblem {
        model: mut m,
        tasks,
        obs,
        targets,
        ..
    } = sp;
    let mut ws = Workspace::new(&m);
    let q_init = super::default_pose(&m);
    let res = match pose {
        None => {
            let converged = |ws: &mut Workspace| {
                let ik = IkSettings::default();
                solve_frame(&m, ws, &tasks, &obs, &targets, &q_init, t0, &ik)
            };
            match settings.pose_solver {
                PoseSolver::Converged => converged(&mut ws),
                PoseSolver::OpenSim => {
                    match opensim_static_pose(&m, &mut ws, &tasks, &obs, &targets, &q_init) {
                        Ok((r, rep)) => {
                            if let Some(why) = rep.abnormal_end() {
                                warnings.push(format!(
                                    "static pose: {why} after {} iterations; its last point is kept (as OpenSim)",
                                    rep.iterations
                                ));
                            }
                            r
                        }
                        Err(why) => {
                            warnings.push(format!(
                                "static pose: {why}; OpenSim's optimizer (IPOPT) is not reproduced, the pose is solved to convergence instead"
                            ));
                            converged(&mut ws)
                        }
                    }
                }
            }
        }
        Some(q) => {
            if q.len() != m.nq() {
                return Err(ScaleError::Ik(format!(
                    "the given pose has {} values, the model {} coordinates",
                    q.len(),
                    m.nq()
                )));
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
        warnings.push(format!(
            "static pose IK did not converge in {} iterations",
            res.iterations
        ));
    }
    let marker_errors = tasks
        .markers
        .iter()
        .map(|t| t.name.clone())
        .zip(res.marker_errors.iter().copied())
        .collect();
    // ---- move the markers ----
    ws.update_positions(&m, &res.q);
    let mut moved = Vec::new();
    if settings.move_markers {
        for k in 0..m.markers().len() {
            let mk = m.markers()[k].clone();
            if mk.fixed {
                continue;
            }
            let Some(col) = trc.marker_index(&mk.name) else {
                continue;
            };
            let g = placed[col];
            if g.iter().any(|v| v.is_nan()) {
                warnings.push(format!(
                    "marker '{}' is missing in frames {f0}..={f1}; not moved (as OpenSim)",
                    mk.name
                ));
                continue;
            }
            let local = ws.pose(mk.body).inverse().apply(&g);
            *m.marker_mut(MarkerId(k as u32)).location = local;
            moved.push(mk.name);
        }
    }
    Ok(MarkerPlacement {
        model: m,
        q: res.q,
        time: t0,
        marker_errors,
        objective: res.objective,
        converged: res.converged,
        moved,
        warnings,
    })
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
    pub warnings: Vec<String>,
}

/// Builds the [`StaticPoseProblem`] (see [`place_markers`]).
///
/// # Errors
/// [`ScaleError::Ik`] for tasks that cannot be matched.
pub fn static_pose_problem(
    model: &Model,
    trc: &Trc,
    settings: &PlacerSettings,
    target: &[Vec3],
) -> Result<StaticPoseProblem, ScaleError> {
    let mut warnings = Vec::new();
    // ---- the model, without markers absent from the trial ----
    let mut m = model.clone();
    let mut deleted = Vec::new();
    m.retain_markers(|mk| {
        let keep = trc.marker_index(&mk.name).is_some();
        if !keep {
            deleted.push(mk.name.clone());
        }
        keep
    });
    if !deleted.is_empty() {
        warnings.push(format!(
            "deleted {} model marker(s) not in the marker file (as OpenSim): {}",
            deleted.len(),
            deleted.join(", ")
        ));
    }
    // ---- IK ----
    let mut coords = Vec::new();
    for c in &settings.coordinate_tasks {
        if let CoordinateValue::PerFrame(_) = c.value {
            return Err(ScaleError::Ik(format!(
                "IKCoordinateTask '{}': value_type from_file (a coordinate_file) is not supported by talus scale",
                c.name
            )));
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
        IkTasks::new(&m, &trc.marker_names, &spec).map_err(|e| ScaleError::Ik(e.to_string()))?;
    warnings.extend(tasks.warnings.iter().cloned());
    let obs: Vec<Vec3> = tasks.markers.iter().map(|t| target[t.trc_index]).collect();
    let targets = tasks.coordinate_targets(&m, 0);
    Ok(StaticPoseProblem {
        model: m,
        tasks,
        obs,
        targets,
        warnings,
    })
}

/// The IK targets of marker placement: the time range clamped to the trial, and the mean of
/// the trial rows with `t0 <= t <= t1` per trial marker (OpenSim's
/// `TimeSeriesTable::averageRow`; a marker missing in any row is NaN).
///
/// # Errors
/// [`ScaleError::Setup`] if the clamped range is empty (`t1 <= t0`) or holds no row.
pub fn static_targets(
    trc: &Trc,
    time_range: (f64, f64),
) -> Result<(f64, f64, Vec<Vec3>), ScaleError> {
    let el = "MarkerPlacer time_range";
    let n = trc.nframes();
    if n == 0 {
        return Err(setup_err(
            "MarkerPlacer marker_file",
            "the marker file has no frames",
        ));
    }
    let (mut t0, mut t1) = time_range;
    t0 = t0.max(trc.time[0]);
    t1 = t1.min(trc.time[n - 1]);
    if t0.is_nan() || t1.is_nan() || t1 <= t0 {
        return Err(setup_err(
            el,
            format!(
                "time_range {} .. {} (clamped to the trial: {t0} .. {t1}) is empty: the end must be after the start",
                time_range.0, time_range.1
            ),
        ));
    }
    // ---- IK targets: averageRow ----
    let nm = trc.nmarkers();
    let rows: Vec<usize> = (0..n)
        .filter(|&i| trc.time[i] >= t0 && trc.time[i] <= t1)
        .collect();
    if rows.is_empty() {
        return Err(setup_err(
            el,
            format!("time_range {t0} .. {t1} contains no frame"),
        ));
    }
    let mut target = vec![Vec3::zeros(); nm];
    for &r in &rows {
        for (k, t) in target.iter_mut().enumerate() {
            *t += Vec3::from(trc.positions[r * nm + k]);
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
/// A message when Simbody would not use LBFGS or LBFGS-B: a locked, prescribed or coupled
/// coordinate (constraints: IPOPT), or no free coordinate.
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
) -> Result<(FrameResult, StaticPoseReport), String> {
    tasks.check_frame_inputs(model, obs, targets, q_init);
    for (k, r) in tasks.roles.iter().enumerate() {
        let what = match r {
            CoordinateRole::Free(_) => continue,
            CoordinateRole::Locked(_) => "locked",
            CoordinateRole::Prescribed => "prescribed",
            CoordinateRole::Coupled(_) => "coupled (an enforced coupler constraint)",
        };
        return Err(format!(
            "coordinate '{}' is {what}",
            model.coordinates()[k].name
        ));
    }
    if tasks.free.is_empty() {
        return Err("no free coordinate".to_string());
    }
    // Simbody's Markers goal visits bodies in mobilized-body order, then their markers.
    let mut order: Vec<usize> = (0..tasks.markers.len())
        .filter(|&i| obs[i].iter().all(|v| v.is_finite()))
        .collect();
    order.sort_by_key(|&i| (tasks.markers[i].body.index(), tasks.markers[i].trc_index));
    let wtot: f64 = order.iter().map(|&i| tasks.markers[i].weight).sum();
    let mut q = q_init.to_vec();
    let mut point_forces = Vec::with_capacity(order.len());
    let mut qgrad = vec![0.0; model.nq()];
    let mut mg = vec![0.0; model.nq()];
    let free = tasks.free.clone();
    let mut goal_and_gradient = |q: &mut [f64], x: &[f64], grad: Option<&mut [f64]>| -> f64 {
        for (i, &k) in free.iter().enumerate() {
            q[k] = x[i];
        }
        ws.update_positions(model, q);
        let mut f = 0.0;
        for (c, t) in tasks.coordinates.iter().zip(targets) {
            let d = q[c.coord.index()] - t;
            f += c.weight * (d * d / 2.0);
        }
        let mut goal = 0.0;
        for &i in &order {
            let mk = &tasks.markers[i];
            let e = ws.point_position(mk.body, &mk.location) - obs[i];
            goal += mk.weight * e.norm_squared();
        }
        if wtot > 0.0 {
            f += goal / (2.0 * wtot);
        }
        if let Some(grad) = grad {
            qgrad.iter_mut().for_each(|v| *v = 0.0);
            for (c, t) in tasks.coordinates.iter().zip(targets) {
                qgrad[c.coord.index()] += c.weight * (q[c.coord.index()] - t);
            }
            if wtot > 0.0 {
                // sum_i w_i J_i^T (x_i - y_i), in one sweep over the tree, then in q (N^-T).
                point_forces.clear();
                point_forces.extend(order.iter().map(|&i| {
                    let mk = &tasks.markers[i];
                    let x = ws.point_position(mk.body, &mk.location);
                    (mk.body, x, (x - obs[i]) * mk.weight)
                }));
                point_forces_to_generalized(model, ws, point_forces.iter().copied(), &mut mg);
                generalized_forces_to_dq(model, ws, &mut mg);
                for (g, v) in qgrad.iter_mut().zip(&mg) {
                    *g += v / wtot;
                }
            }
            for (i, &k) in free.iter().enumerate() {
                grad[i] = qgrad[k];
            }
        }
        f
    };
    let mut x: Vec<f64> = free.iter().map(|&k| q_init[k]).collect();
    let x0 = x.clone();
    let f0 = goal_and_gradient(&mut q, &x0, None);
    let tolerance = 1e-4 / 10.0; // Assembler::getErrorToleranceInUse at accuracy 1e-4
    let bounded = tasks
        .bounds
        .iter()
        .any(|b| b[0].is_finite() || b[1].is_finite());
    let report = if f0 <= tolerance * tolerance {
        StaticPoseReport {
            optimizer: AssemblerOptimizer::NotRun,
            iterations: 0,
            evaluations: 0,
            f: f0,
        }
    } else {
        let mut qq = q.clone();
        let mut rep = if bounded {
            let lower: Vec<f64> = tasks.bounds.iter().map(|b| b[0]).collect();
            let upper: Vec<f64> = tasks.bounds.iter().map(|b| b[1]).collect();
            let settings = LbfgsbSettings {
                history: 50,
                pgtol: 1e-4,
                factr: 1e7,
                max_iterations: None,
            };
            let r = lbfgsb::minimize(&mut x, &lower, &upper, &settings, |x, g| {
                goal_and_gradient(&mut qq, x, Some(g))
            });
            StaticPoseReport {
                optimizer: AssemblerOptimizer::Lbfgsb(r.status),
                iterations: r.iterations,
                evaluations: r.evaluations,
                f: r.f,
            }
        } else {
            let r = lbfgs::minimize(&mut x, &LbfgsSettings::default(), |x, g| {
                goal_and_gradient(&mut qq, x, Some(g))
            });
            StaticPoseReport {
                optimizer: AssemblerOptimizer::Lbfgs(r.status),
                iterations: r.iterations,
                evaluations: r.evaluations,
                f: r.f,
            }
        };
        rep.f = goal_and_gradient(&mut q, &x, None);
        if rep.f > f0 {
            x.copy_from_slice(&x0);
            rep.f = f0;
        }
        rep
    };
    for (i, &k) in free.iter().enumerate() {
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
