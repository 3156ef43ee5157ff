//! Per-frame inverse kinematics, OpenSim's objective, solved by a bounded Levenberg-Marquardt
//! method on the analytic marker Jacobians, warm-started from the previous frame.
//!
//! Algorithm per frame (free coordinates `x`, residual `r(x)` with `|r|^2 = F`, see the
//! module doc of [`crate::ik`]):
//! 1. `J = dr/dx` from [`talus_dynamics::point_jacobian_dq_into`] (couplers chained in; each
//!    marker only on the free columns of its chain), `g = J^T r`,
//!    `H = J^T J`.
//! 2. Active set: a clamped coordinate at a bound whose gradient points outward is held.
//! 3. Step `(H + lambda diag(H)) d = -g` on the other coordinates, projected onto the bounds;
//!    accepted if `F` does not grow (then `lambda /= 3`), otherwise `lambda *= 5` and retry.
//! 4. Converged when, after an accepted step, the relative decrease of `F` is below
//!    `objective_tolerance` **and** the largest step component is below `step_tolerance`, or
//!    when the projected gradient is below `gradient_tolerance`.
//!
//! # Gaps
//! A free coordinate that the markers present in a frame do not determine (every marker of
//! its segment missing) is held at its last determined value and left out of the frame's
//! solve, with one [`WarningCode::Unobservable`] warning per run of such frames (the rule and
//! its reasons: `ik/hold.rs`).
//!
//! # Outliers: the robust rule of per-frame IK ([`OutlierRule`], on by default)
//! Least squares follows a wild sample: one marker 0.3 to 5 m off bends the whole chain
//! towards it, and the next frames, warm-started from the bent pose, may never come back.
//! After a frame is solved, let `e_i` be the distance (m) between each present marker and its
//! model marker, `m` their median, and `b_i` marker i's distance in the last earlier frame
//! where it was used (its usual misfit: soft tissue, placement). Marker i's threshold is
//!
//! * `T_i = max(b_i + jump_m, median_factor * m)` when it has such a frame,
//! * `T_i = max(floor_m, median_factor * m)` otherwise (the first frame it is seen in),
//!
//! by default `jump_m = 0.05 m`, `floor_m = 0.10 m`, `median_factor = 5`. The marker furthest
//! beyond its threshold (largest `e_i - T_i > 0`) is an outlier: it is dropped for this frame
//! (as a missing marker: out of the sum and of `W`) and the frame is solved again **from the
//! same starting pose** as the first solve (the warm start, not the pose the outlier bent).
//! This repeats, one marker at a time, at most `max_rejections` (3) times per frame, so that a
//! swap of two markers drops both. A marker is never dropped when the pose would become
//! under-determined without it: when the rank of the Gauss-Newton matrix `H = J^T J` (plus
//! the coordinate tasks) over the free coordinates, at the starting pose, would fall (pivots of
//! its Cholesky factorisation below 1e-8 of their diagonal count as zero). Every rejection is
//! in the frame's diagnostics ([`super::FrameDiagnostics::rejections`]) and is a warning
//! ([`WarningCode::Rejected`]: marker, residual, threshold); an outlier kept (the pose would be
//! under-determined, or `max_rejections` reached) is a warning too
//! ([`WarningCode::OutlierKept`]): that frame's pose follows it, so it does not warm-start the
//! next frames (they start from the frames before it). Neither a rejected marker nor a kept
//! outlier updates its baseline.
//!
//! Why these numbers. A marker's misfit changes slowly from frame to frame but differs much
//! between markers: in OpenSim's own tutorial trial (gait2354 subject01 walk1, 60 Hz)
//! R.Acromium sits 7.2 to 8.5 cm from its model marker in every frame (scaling and soft
//! tissue) while the frame's median residual is 0.4 to 2.3 cm, so no threshold common to all
//! markers below 8.5 cm (nor any multiple of the median below 18) leaves that clean trial
//! alone. Hence the per-marker baseline `b_i`: the largest rise of any marker's residual from
//! one frame to the next in walk1 is 1.3 cm, and `jump_m` = 5 cm leaves a margin of almost 4
//! for faster motions; 10 cm, above every clean residual of walk1, covers a marker without
//! history. The factor 5 raises the thresholds only where the whole frame fits poorly (a
//! median above 1 cm for a marker that usually fits well, above 2 cm for one without
//! history), so that such a frame is not stripped of its worst markers one by one. On clean data nothing is rejected and the results are the first
//! solve's, bit for bit. What the rule cannot see: a sample that, once least squares has
//! spread it, rises less than 5 cm above its marker's usual residual (on the synthetic trials
//! of `tests/ik_outliers.rs` offsets of 8 cm and more are caught, 5 cm are not), or stays below
//! 10 cm where the marker has no history; and a marker that drifts away by less than 5 cm per
//! frame. The Kalman smoother's heavy-tailed marker likelihood, which weighs each marker's
//! residual against its estimated noise in every frame, is the tool for those.

use serde::{Deserialize, Serialize};
use talus_dynamics::{Workspace, point_jacobian_dq_into};
use talus_model::{Model, Vec3};
use talus_trial::{Diagnostics, Markers, WarningCode};

use super::hold::GapHold;
use super::{CoordinateRole, FrameDiagnostics, IkOutput, IkSettings, IkTasks};
use crate::ToolError;

/// Settings of the per-frame solver.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FrameSettings {
    /// Largest number of Levenberg-Marquardt iterations per frame.
    pub max_iterations: usize,
    /// Relative decrease of the objective below which (with the step test) a frame has
    /// converged.
    pub objective_tolerance: f64,
    /// Largest step component (rad or m) below which (with the objective test) a frame has
    /// converged.
    pub step_tolerance: f64,
    /// Projected-gradient norm (objective units per rad) below which a frame has converged.
    pub gradient_tolerance: f64,
    /// Starting pose of the first frame (length nq); `None`: the model's default pose.
    pub initial_q: Option<Vec<f64>>,
    /// The robust rule against marker outliers (module doc); per-frame IK (`method = frame`)
    /// only.
    pub outliers: OutlierRule,
}

impl Default for FrameSettings {
    fn default() -> Self {
        Self {
            max_iterations: 200,
            objective_tolerance: 1e-10,
            step_tolerance: 1e-6,
            gradient_tolerance: 1e-14,
            initial_q: None,
            outliers: OutlierRule::default(),
        }
    }
}

/// The robust rule of per-frame IK (module doc): after a frame's solve, the marker furthest
/// beyond its threshold (its last residual plus `jump_m`, or `floor_m` without one; at least
/// `median_factor` times the frame's median residual) is dropped and the frame solved again.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutlierRule {
    /// Apply the rule. Default `true`.
    pub enabled: bool,
    /// How far (m, > 0) a marker's residual may rise above its residual in the last earlier
    /// frame where it was used. Default 0.05.
    pub jump_m: f64,
    /// The threshold of a marker without such a frame (m, > 0). Default 0.10.
    pub floor_m: f64,
    /// The threshold as a multiple of the frame's median marker residual (> 0). Default 5.
    pub median_factor: f64,
    /// Most markers dropped in one frame. Default 3.
    pub max_rejections: usize,
}

impl Default for OutlierRule {
    fn default() -> Self {
        OutlierRule {
            enabled: true,
            jump_m: 0.05,
            floor_m: 0.10,
            median_factor: 5.0,
            max_rejections: 3,
        }
    }
}

impl OutlierRule {
    /// No rule: every present marker is used (OpenSim's IK).
    pub fn off() -> OutlierRule {
        OutlierRule {
            enabled: false,
            ..OutlierRule::default()
        }
    }

    /// Checks the settings.
    ///
    /// # Errors
    /// [`ToolError::NotPositive`] for a jump, floor or factor that is not a positive number.
    pub fn validate(&self) -> Result<(), ToolError> {
        for (setting, value) in [
            ("frame.outliers.jump_m", self.jump_m),
            ("frame.outliers.floor_m", self.floor_m),
            ("frame.outliers.median_factor", self.median_factor),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(ToolError::NotPositive { setting, value });
            }
        }
        Ok(())
    }
}

/// A marker dropped from one frame by the robust rule.
#[derive(Debug, Clone, PartialEq)]
pub struct Rejection {
    /// Marker task index.
    pub marker: usize,
    /// Its residual in the solve that rejected it (m).
    pub residual: f64,
    /// The rule's threshold in that solve (m).
    pub threshold: f64,
    /// The median residual of that solve (m).
    pub median: f64,
    /// Its residual in the last earlier frame where it was used (m), the baseline of its
    /// threshold; `None` when it had none (the threshold's floor was `floor_m`).
    pub previous: Option<f64>,
    /// Its distance from the model marker at the frame's final pose (m).
    pub distance: f64,
}

/// The solution of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameResult {
    /// All coordinates (rad or m), q order.
    pub q: Vec<f64>,
    /// Iterations done.
    pub iterations: usize,
    /// Convergence criteria met.
    pub converged: bool,
    /// Objective at `q`.
    pub objective: f64,
    /// Distance model marker - observed marker per marker task (m; NaN if missing).
    pub marker_errors: Vec<f64>,
}

/// The objective of one frame (positions stage updated for `q`).
fn eval_objective(
    model: &Model,
    ws: &mut Workspace,
    tasks: &IkTasks,
    obs: &[Vec3],
    targets: &[f64],
    scale: &[f64],
    q: &[f64],
) -> f64 {
    ws.update_positions(model, q);
    let mut f = 0.0;
    for (i, m) in tasks.markers.iter().enumerate() {
        if scale[i] > 0.0 {
            let e = ws.point_position(m.body, &m.location) - obs[i];
            f += scale[i] * scale[i] * e.norm_squared();
        }
    }
    for (c, t) in tasks.coordinates.iter().zip(targets) {
        let d = q[c.coord.index()] - t;
        f += c.weight * d * d;
    }
    f
}

fn set_q(model: &Model, tasks: &IkTasks, q: &mut [f64], x: &[f64], t: f64) {
    for (i, &k) in tasks.free.iter().enumerate() {
        q[k] = x[i];
    }
    tasks.complete_q(model, q, t);
}

/// In-place Cholesky of the leading `n x n` block of the row-major `a` (stride `n`); false if
/// the matrix is not positive definite.
fn cholesky_in_place(a: &mut [f64], n: usize) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        cholesky_column(a, n, j, d);
    }
    true
}

/// Column `j` of the Cholesky factor in the row-major `a` (stride `n`) from its pivot `d`
/// (positive; the columns before `j` done): the diagonal `sqrt(d)` and the entries below.
fn cholesky_column(a: &mut [f64], n: usize, j: usize, d: f64) {
    let d = d.sqrt();
    a[j * n + j] = d;
    for i in j + 1..n {
        let mut v = a[i * n + j];
        for k in 0..j {
            v -= a[i * n + k] * a[j * n + k];
        }
        a[i * n + j] = v / d;
    }
}

/// Solves `L L^T x = b` in place with the factor of [`cholesky_in_place`].
fn cholesky_solve(l: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..n {
        let mut v = b[i];
        for k in 0..i {
            v -= l[i * n + k] * b[k];
        }
        b[i] = v / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut v = b[i];
        for k in i + 1..n {
            v -= l[k * n + i] * b[k];
        }
        b[i] = v / l[i * n + i];
    }
}

/// Rank of the symmetric positive semi-definite leading `n x n` block of the row-major `a`
/// (stride `n`, destroyed): the pivots of its Cholesky factorisation that stay above
/// `1e-8` times their diagonal entry (a pivot below that is taken as zero and its column
/// dropped).
fn semidefinite_rank(a: &mut [f64], n: usize) -> usize {
    let mut rank = 0;
    for j in 0..n {
        let diag = a[j * n + j];
        let mut d = diag;
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        // (A NaN pivot counts as zero too.)
        if d.is_nan() || d <= 1e-8 * diag {
            for i in j..n {
                a[i * n + j] = 0.0;
            }
            continue;
        }
        rank += 1;
        cholesky_column(a, n, j, d);
    }
    rank
}

/// The median of the finite values of `v` (NaN if none); `buf` is scratch.
fn median_of(v: &[f64], buf: &mut Vec<f64>) -> f64 {
    buf.clear();
    buf.extend(v.iter().copied().filter(|x| x.is_finite()));
    if buf.is_empty() {
        return f64::NAN;
    }
    buf.sort_by(f64::total_cmp);
    let n = buf.len();
    if n % 2 == 1 {
        buf[n / 2]
    } else {
        0.5 * (buf[n / 2 - 1] + buf[n / 2])
    }
}

/// Why the robust rule kept an outlier.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeptBecause {
    /// Without it the pose is under-determined.
    Undetermined,
    /// `max_rejections` markers were already dropped in the frame.
    TooMany,
}

/// An outlier the robust rule found but kept.
#[derive(Debug, Clone, PartialEq)]
pub struct KeptOutlier {
    /// Marker task index.
    pub marker: usize,
    /// Its residual (m).
    pub residual: f64,
    /// The rule's threshold for it (m).
    pub threshold: f64,
    /// Why it was kept.
    pub because: KeptBecause,
}

/// A frame solved with the robust rule: the result of the last solve, the markers it dropped
/// and an outlier it had to keep.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustResult {
    /// The solution (without the rejected markers; their errors are NaN in it).
    pub result: FrameResult,
    /// The markers dropped, in the order dropped.
    pub rejections: Vec<Rejection>,
    /// An outlier left in the solve.
    pub kept: Option<KeptOutlier>,
}

/// Buffers of per-frame IK for one model and task set, reused across iterations and frames
/// (no allocation inside the solver loop).
#[derive(Debug, Clone)]
pub struct FrameSolver {
    nf: usize,
    /// Per marker task: the free columns its Jacobian can have non-zero (its body's chain,
    /// couplers folded in).
    cols: Vec<Vec<usize>>,
    jfull: nalgebra::Matrix3xX<f64>,
    /// Compact Jacobian rows of one marker: per entry of `cols`, the 3 components.
    jm: Vec<[f64; 3]>,
    h: Vec<f64>,
    g: Vec<f64>,
    a: Vec<f64>,
    d: Vec<f64>,
    idx: Vec<usize>,
    x: Vec<f64>,
    x_try: Vec<f64>,
    q_try: Vec<f64>,
    scale: Vec<f64>,
    /// The robust rule's sorted residuals.
    sorted: Vec<f64>,
    /// Per free coordinate: held at its starting value ([`FrameSolver::set_held`]).
    held: Vec<bool>,
}

impl FrameSolver {
    /// Buffers for `tasks` on `model`.
    pub fn new(model: &Model, tasks: &IkTasks) -> FrameSolver {
        let nq = model.nq();
        let nf = tasks.free.len();
        let cols = tasks
            .markers
            .iter()
            .map(|m| {
                let mut moves = vec![false; nq];
                for c in model.support(m.body) {
                    moves[c.index()] = true;
                }
                for cp in model.couplers().iter().rev() {
                    if let CoordinateRole::Coupled(_) = tasks.roles[cp.dependent.index()]
                        && moves[cp.dependent.index()]
                    {
                        moves[cp.independent.index()] = true;
                    }
                }
                (0..nf).filter(|&c| moves[tasks.free[c]]).collect()
            })
            .collect();
        FrameSolver {
            nf,
            cols,
            jfull: nalgebra::Matrix3xX::zeros(nq),
            jm: Vec::with_capacity(nf),
            h: vec![0.0; nf * nf],
            g: vec![0.0; nf],
            a: vec![0.0; nf * nf],
            d: vec![0.0; nf],
            idx: Vec::with_capacity(nf),
            x: vec![0.0; nf],
            x_try: vec![0.0; nf],
            q_try: vec![0.0; nq],
            scale: vec![0.0; tasks.markers.len()],
            sorted: Vec::with_capacity(tasks.markers.len()),
            held: vec![false; nf],
        }
    }

    /// Holds the free coordinates flagged in `held` (one entry per free coordinate, `tasks.free`
    /// order) at their starting value in the next solves: they are left out of every step, as
    /// a coordinate at an active bound is. All false (the default) solves for every free
    /// coordinate.
    ///
    /// # Panics
    /// If `held` does not have one entry per free coordinate.
    #[track_caller]
    pub fn set_held(&mut self, held: &[bool]) {
        assert_eq!(held.len(), self.nf, "one flag per free coordinate");
        self.held.copy_from_slice(held);
    }

    /// Gradient `g = J^T r` and Gauss-Newton matrix `H = J^T J` at `q` (positions stage must
    /// be at `q`), exploiting that a marker's Jacobian is non-zero on its chain only.
    fn normal_equations(
        &mut self,
        model: &Model,
        ws: &Workspace,
        tasks: &IkTasks,
        obs: &[Vec3],
        targets: &[f64],
        q: &[f64],
    ) {
        let nf = self.nf;
        self.h.fill(0.0);
        self.g.fill(0.0);
        for (i, m) in tasks.markers.iter().enumerate() {
            let s = self.scale[i];
            if s == 0.0 {
                continue;
            }
            let e = (ws.point_position(m.body, &m.location) - obs[i]) * s;
            point_jacobian_dq_into(model, ws, m.body, &m.location, &mut self.jfull);
            chain_couplers(model, tasks, q, &mut self.jfull);
            let cols = &self.cols[i];
            self.jm.clear();
            for &c in cols {
                let k = tasks.free[c];
                self.jm.push([
                    s * self.jfull[(0, k)],
                    s * self.jfull[(1, k)],
                    s * self.jfull[(2, k)],
                ]);
            }
            for (u, &cu) in cols.iter().enumerate() {
                let ju = self.jm[u];
                self.g[cu] += ju[0] * e.x + ju[1] * e.y + ju[2] * e.z;
                let row = &mut self.h[cu * nf..(cu + 1) * nf];
                for (v, &cv) in cols.iter().enumerate().take(u + 1) {
                    let jv = self.jm[v];
                    row[cv] += ju[0] * jv[0] + ju[1] * jv[1] + ju[2] * jv[2];
                }
            }
        }
        for (c, t) in tasks.coordinates.iter().zip(targets) {
            if let CoordinateRole::Free(col) = tasks.roles[c.coord.index()] {
                self.g[col] += c.weight * (q[c.coord.index()] - t);
                self.h[col * nf + col] += c.weight;
            }
        }
        // Mirror the lower triangle (cols are ascending, so entries sit at (cu >= cv)).
        for i in 0..nf {
            for j in 0..i {
                self.h[j * nf + i] = self.h[i * nf + j];
            }
        }
    }

    /// Solves one frame; see [`solve_frame`].
    #[track_caller]
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &mut self,
        model: &Model,
        ws: &mut Workspace,
        tasks: &IkTasks,
        obs: &[Vec3],
        targets: &[f64],
        q_init: &[f64],
        t: f64,
        settings: &FrameSettings,
    ) -> FrameResult {
        tasks.check_frame_inputs(model, obs, targets, q_init);
        assert_eq!(self.nf, tasks.free.len(), "solver made for these tasks");
        marker_scales_into(tasks, obs, &mut self.scale);
        let nf = self.nf;
        let mut q = q_init.to_vec();
        for (i, (&k, b)) in tasks.free.iter().zip(&tasks.bounds).enumerate() {
            let v = if q[k].is_finite() { q[k] } else { 0.0 };
            self.x[i] = v.clamp(b[0], b[1]);
        }
        set_q(model, tasks, &mut q, &self.x, t);
        let any_marker = self.scale.iter().any(|&s| s > 0.0);
        let mut f = eval_objective(model, ws, tasks, obs, targets, &self.scale, &q);
        if !any_marker || nf == 0 {
            return FrameResult {
                marker_errors: marker_errors(model, ws, tasks, obs, &q),
                q,
                iterations: 0,
                converged: any_marker,
                objective: f,
            };
        }
        let mut lambda = 1e-6;
        let mut converged = false;
        let mut iterations = 0;
        self.q_try.copy_from_slice(&q);
        while iterations < settings.max_iterations {
            iterations += 1;
            // The positions stage is at q: the last objective evaluation was at the accepted
            // step (or at the start).
            self.normal_equations(model, ws, tasks, obs, targets, &q);
            // Active set: bound reached and the descent direction points outward, or held.
            self.idx.clear();
            for i in 0..nf {
                let [lo, hi] = tasks.bounds[i];
                let g = self.g[i];
                if !((self.x[i] <= lo && g > 0.0) || (self.x[i] >= hi && g < 0.0) || self.held[i]) {
                    self.idx.push(i);
                }
            }
            let pg = self
                .idx
                .iter()
                .map(|&i| self.g[i] * self.g[i])
                .sum::<f64>()
                .sqrt();
            if pg <= settings.gradient_tolerance || self.idx.is_empty() {
                converged = true;
                break;
            }
            let n = self.idx.len();
            let mut accepted = false;
            let mut step_max = 0.0f64;
            let mut f_new = f;
            for _ in 0..40 {
                for (ii, &i) in self.idx.iter().enumerate() {
                    self.d[ii] = -self.g[i];
                    for (jj, &j) in self.idx.iter().enumerate() {
                        self.a[ii * n + jj] = self.h[i * nf + j];
                    }
                    self.a[ii * n + ii] += lambda * self.h[i * nf + i].max(1e-12);
                }
                if !cholesky_in_place(&mut self.a, n) {
                    lambda *= 5.0;
                    continue;
                }
                cholesky_solve(&self.a, n, &mut self.d[..n]);
                step_max = 0.0;
                self.x_try.copy_from_slice(&self.x);
                for (ii, &i) in self.idx.iter().enumerate() {
                    let [lo, hi] = tasks.bounds[i];
                    self.x_try[i] = (self.x[i] + self.d[ii]).clamp(lo, hi);
                    step_max = step_max.max((self.x_try[i] - self.x[i]).abs());
                }
                set_q(model, tasks, &mut self.q_try, &self.x_try, t);
                f_new = eval_objective(model, ws, tasks, obs, targets, &self.scale, &self.q_try);
                if f_new <= f {
                    accepted = true;
                    lambda = (lambda / 3.0).max(1e-12);
                    break;
                }
                lambda *= 5.0;
                if lambda > 1e12 {
                    break;
                }
            }
            if !accepted {
                // No decrease possible within rounding: at the minimum if the steps were tiny.
                converged = step_max <= settings.step_tolerance.max(1e-12) || f <= 0.0;
                break;
            }
            let rel = (f - f_new) / f.max(f64::MIN_POSITIVE);
            self.x.copy_from_slice(&self.x_try);
            q.copy_from_slice(&self.q_try);
            f = f_new;
            if rel <= settings.objective_tolerance && step_max <= settings.step_tolerance {
                converged = true;
                break;
            }
        }
        FrameResult {
            marker_errors: marker_errors(model, ws, tasks, obs, &q),
            q,
            iterations,
            converged,
            objective: f,
        }
    }

    /// The rank of `H` over the free coordinates at `q` with the markers present in `obs`
    /// (and the coordinate tasks), for the robust rule's determinacy test.
    fn rank_at(
        &mut self,
        model: &Model,
        ws: &mut Workspace,
        tasks: &IkTasks,
        obs: &[Vec3],
        targets: &[f64],
        q: &[f64],
    ) -> usize {
        marker_scales_into(tasks, obs, &mut self.scale);
        ws.update_positions(model, q);
        self.normal_equations(model, ws, tasks, obs, targets, q);
        let n = self.nf;
        self.a[..n * n].copy_from_slice(&self.h);
        semidefinite_rank(&mut self.a, n)
    }

    /// Solves one frame with the robust rule of `settings.outliers` (module doc):
    /// [`FrameSolver::solve`], then while a marker is beyond its threshold and may be dropped,
    /// drops the one furthest beyond and solves again from `q_init`. `previous[i]`: marker
    /// task i's residual in the last earlier frame where it was used (m), the baseline of its
    /// threshold. With the rule off, or no outlier, the result is the first solve's.
    ///
    /// # Panics
    /// As [`FrameSolver::solve`], and if `previous` does not have one entry per marker task.
    #[track_caller]
    #[allow(clippy::too_many_arguments)]
    pub fn solve_robust(
        &mut self,
        model: &Model,
        ws: &mut Workspace,
        tasks: &IkTasks,
        obs: &[Vec3],
        targets: &[f64],
        q_init: &[f64],
        t: f64,
        settings: &FrameSettings,
        previous: &[Option<f64>],
    ) -> RobustResult {
        assert_eq!(
            previous.len(),
            tasks.markers.len(),
            "one previous residual per marker task"
        );
        let mut result = self.solve(model, ws, tasks, obs, targets, q_init, t, settings);
        let rule = &settings.outliers;
        let mut rejections = Vec::new();
        let mut kept = None;
        if !rule.enabled {
            return RobustResult {
                result,
                rejections,
                kept,
            };
        }
        let mut used: Option<Vec<Vec3>> = None;
        let mut start: Option<Vec<f64>> = None;
        loop {
            let e = &result.marker_errors;
            let median = median_of(e, &mut self.sorted);
            let relative = rule.median_factor * median;
            let threshold_of = |i: usize| match previous[i] {
                Some(b) => (b + rule.jump_m).max(relative),
                None => rule.floor_m.max(relative),
            };
            let Some((worst, beyond)) = e
                .iter()
                .enumerate()
                .filter(|(_, v)| v.is_finite())
                .map(|(i, v)| (i, v - threshold_of(i)))
                .max_by(|a, b| a.1.total_cmp(&b.1))
            else {
                break;
            };
            // (NaN, from a rule with a NaN setting: no outlier.)
            if beyond.is_nan() || beyond <= 0.0 {
                break;
            }
            let (residual, threshold) = (e[worst], threshold_of(worst));
            let outlier = |because| KeptOutlier {
                marker: worst,
                residual,
                threshold,
                because,
            };
            if rejections.len() >= rule.max_rejections {
                kept = Some(outlier(KeptBecause::TooMany));
                break;
            }
            // The starting pose, completed (locked, prescribed, coupled), for the rank test.
            let start = start.get_or_insert_with(|| {
                let mut q = q_init.to_vec();
                for (&k, b) in tasks.free.iter().zip(&tasks.bounds) {
                    let v = if q[k].is_finite() { q[k] } else { 0.0 };
                    q[k] = v.clamp(b[0], b[1]);
                }
                tasks.complete_q(model, &mut q, t);
                q
            });
            let current = used.get_or_insert_with(|| obs.to_vec());
            let rank_with = self.rank_at(model, ws, tasks, current, targets, start);
            let y = current[worst];
            current[worst] = Vec3::new(f64::NAN, f64::NAN, f64::NAN);
            let rank_without = self.rank_at(model, ws, tasks, current, targets, start);
            if rank_without < rank_with {
                current[worst] = y;
                kept = Some(outlier(KeptBecause::Undetermined));
                break;
            }
            rejections.push(Rejection {
                marker: worst,
                residual,
                threshold,
                median,
                previous: previous[worst],
                distance: f64::NAN,
            });
            result = self.solve(model, ws, tasks, current, targets, q_init, t, settings);
        }
        if !rejections.is_empty() {
            let full = marker_errors(model, ws, tasks, obs, &result.q);
            for r in &mut rejections {
                r.distance = full[r.marker];
            }
        }
        RobustResult {
            result,
            rejections,
            kept,
        }
    }
}

/// Adds the columns of coupled (dependent) coordinates into their independent coordinates:
/// `d x / d q_indep += d x / d q_dep * f'(q_indep)`; couplers are visited last-first so that a
/// chain listed parent-first is resolved.
pub(crate) fn chain_couplers(
    model: &Model,
    tasks: &IkTasks,
    q: &[f64],
    jac: &mut nalgebra::Matrix3xX<f64>,
) {
    for cp in model.couplers().iter().rev() {
        let dep = cp.dependent.index();
        if let CoordinateRole::Coupled(_) = tasks.roles[dep] {
            let ind = cp.independent.index();
            let d = cp.function.d1(q[ind]);
            for a in 0..3 {
                let v = jac[(a, dep)];
                jac[(a, ind)] += v * d;
                jac[(a, dep)] = 0.0;
            }
        }
    }
}

fn marker_scales_into(tasks: &IkTasks, obs: &[Vec3], out: &mut [f64]) {
    let present = |i: usize| obs.get(i).is_some_and(|p| p.iter().all(|v| v.is_finite()));
    let wtot: f64 = (0..tasks.markers.len())
        .filter(|&i| present(i))
        .map(|i| tasks.markers[i].weight)
        .sum();
    for (i, o) in out.iter_mut().enumerate() {
        *o = if present(i) && wtot > 0.0 {
            (tasks.markers[i].weight / wtot).sqrt()
        } else {
            0.0
        };
    }
}

/// OpenSim's IK objective (module doc of [`crate::ik`]) at `q` for one frame.
///
/// `obs`: observed positions per marker task (m, NaN = missing); `targets`: coordinate-task
/// targets in task order; `t`: time (s) for prescribed coordinates. `q` is used as given
/// (locked/coupled values are not re-imposed).
///
/// # Panics
/// If `q.len() != model.nq()` or `obs`/`targets` do not match the tasks.
#[track_caller]
pub fn objective(
    model: &Model,
    ws: &mut Workspace,
    tasks: &IkTasks,
    obs: &[Vec3],
    targets: &[f64],
    q: &[f64],
) -> f64 {
    assert_eq!(
        obs.len(),
        tasks.markers.len(),
        "one observation per marker task"
    );
    assert_eq!(
        targets.len(),
        tasks.coordinates.len(),
        "one target per coordinate task"
    );
    let mut scale = vec![0.0; tasks.markers.len()];
    marker_scales_into(tasks, obs, &mut scale);
    eval_objective(model, ws, tasks, obs, targets, &scale, q)
}

/// Distance (m) between model and observed marker per marker task at `q` (NaN if missing).
pub fn marker_errors(
    model: &Model,
    ws: &mut Workspace,
    tasks: &IkTasks,
    obs: &[Vec3],
    q: &[f64],
) -> Vec<f64> {
    ws.update_positions(model, q);
    tasks
        .markers
        .iter()
        .zip(obs)
        .map(|(m, y)| (ws.point_position(m.body, &m.location) - y).norm())
        .collect()
}

/// Solves one frame.
///
/// * `obs`: observed position per marker task (m, NaN = missing), see [`IkTasks::observations`];
/// * `targets`: coordinate-task targets (rad or m), see [`IkTasks::coordinate_targets`];
/// * `q_init`: starting pose (length nq; free coordinates outside their clamp range are moved
///   inside it);
/// * `t`: time (s) for prescribed coordinates.
///
/// A frame with no marker present returns `q_init` (completed) with `converged = false`.
/// Every present marker is used: the robust rule is [`FrameSolver::solve_robust`]'s.
///
/// # Panics
/// On length mismatches (contract violation), like the dynamics kernels.
#[track_caller]
pub fn solve_frame(
    model: &Model,
    ws: &mut Workspace,
    tasks: &IkTasks,
    obs: &[Vec3],
    targets: &[f64],
    q_init: &[f64],
    t: f64,
    settings: &FrameSettings,
) -> FrameResult {
    FrameSolver::new(model, tasks).solve(model, ws, tasks, obs, targets, q_init, t, settings)
}

/// Diagnostics of one frame from its marker errors.
pub(crate) fn diagnostics(
    time: f64,
    iterations: usize,
    converged: bool,
    objective: f64,
    errors: &[f64],
    gated: Vec<usize>,
) -> FrameDiagnostics {
    let mut total = 0.0;
    let mut n = 0;
    let mut max = 0.0f64;
    let mut worst = None;
    for (i, e) in errors.iter().enumerate() {
        if e.is_finite() && !gated.contains(&i) {
            total += e * e;
            n += 1;
            if worst.is_none() || *e > max {
                max = *e;
                worst = Some(i);
            }
        }
    }
    FrameDiagnostics {
        time,
        iterations,
        converged,
        objective,
        total_squared_error: total,
        rms: if n > 0 {
            (total / n as f64).sqrt()
        } else {
            0.0
        },
        max,
        worst,
        markers_used: n,
        gated,
        rejections: Vec::new(),
    }
}

/// Warns about the markers the robust rule dropped in output frame `done` and an outlier it
/// kept.
fn warn_outliers(
    tasks: &IkTasks,
    fs: &FrameSettings,
    done: usize,
    rejections: &[Rejection],
    kept: Option<&KeptOutlier>,
    warnings: &mut Diagnostics,
) {
    for r in rejections {
        let name = &tasks.markers[r.marker].name;
        let base = match r.previous {
            Some(b) => format!("its previous residual {b:.3} m + {} m", fs.outliers.jump_m),
            None => format!("{} m, no previous residual", fs.outliers.floor_m),
        };
        warnings.warn(
            WarningCode::Rejected,
            Some(name),
            Some(done),
            format!(
                "marker '{name}' rejected as an outlier: residual {:.3} m > threshold {:.3} m (the larger of {base} and {} x the median residual {:.3} m); solved without it, it is {:.3} m from the model's marker",
                r.residual,
                r.threshold,
                fs.outliers.median_factor,
                r.median,
                r.distance
            ),
        );
    }
    if let Some(k) = kept {
        let name = &tasks.markers[k.marker].name;
        let why = match k.because {
            KeptBecause::Undetermined => "without it the pose is under-determined".to_string(),
            KeptBecause::TooMany => format!(
                "{} markers were already rejected in this frame (frame.outliers.max_rejections)",
                fs.outliers.max_rejections
            ),
        };
        warnings.warn(
            WarningCode::OutlierKept,
            Some(name),
            Some(done),
            format!(
                "marker '{name}' looks like an outlier (residual {:.3} m > {:.3} m) but is kept: {why}; this frame's pose follows it",
                k.residual, k.threshold
            ),
        );
    }
}

/// Per-frame IK of the frames `range` of `trial` with matched tasks; each frame starts from
/// the previous solution (the first from `settings.frame.initial_q`, checked by the caller,
/// or the default pose) and is solved with the robust rule of `settings.frame.outliers`
/// (module doc). A coordinate the markers present do not determine is held at its last
/// determined value ([`super::hold`]). `progress(done, total)` is called after each frame.
/// Frames that do not converge, rejected markers, outliers kept and held coordinates are
/// warned about.
///
/// # Errors
/// [`ToolError::Trial`] if the output trajectory cannot be formed (it always can from a valid
/// [`Markers`]).
pub(crate) fn run_frames(
    model: &Model,
    trial: &Markers,
    tasks: &IkTasks,
    range: std::ops::Range<usize>,
    settings: &IkSettings,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<IkOutput, ToolError> {
    let fs = &settings.frame;
    let mut ws = Workspace::new(model);
    let mut q = fs.initial_q.clone().unwrap_or_else(|| model.default_q());
    let mut warnings = tasks.diagnostics.clone();
    tasks.check_trial(trial, range.clone(), &mut warnings);
    let total = range.len();
    let mut time = Vec::with_capacity(total);
    let mut frames = Vec::with_capacity(total);
    let mut qs = Vec::with_capacity(total * model.nq());
    let mut per_frame = Vec::with_capacity(total);
    let mut solver = FrameSolver::new(model, tasks);
    let mut gaps = GapHold::new(model, tasks, &q);
    let mut prev: Option<Vec<f64>> = None;
    let mut prev2: Option<Vec<f64>> = None;
    // A frame has been solved: `q` is a solution, not the starting pose.
    let mut posed = false;
    // Each marker task's residual in the last frame where it was used (the robust rule's
    // baselines).
    let mut previous: Vec<Option<f64>> = vec![None; tasks.markers.len()];
    for (done, fi) in range.enumerate() {
        let obs = tasks.observations(trial, fi);
        let targets = tasks.coordinate_targets(model, fi);
        let t = trial.time()[fi];
        let present: Vec<bool> = obs
            .iter()
            .map(|p| p.iter().all(|v| v.is_finite()))
            .collect();
        let any_present = present.iter().any(|&p| p);
        // Warm start: linear extrapolation of the last two converged solutions (same step).
        let mut init = match (&prev, &prev2) {
            (Some(a), Some(b)) if any_present => {
                a.iter().zip(b).map(|(a, b)| 2.0 * a - b).collect()
            }
            _ => q.clone(),
        };
        // The coordinates the present markers leave undetermined: at the warm start once a
        // frame is solved, else after an unconstrained solve of this frame (module doc of
        // `hold`).
        let held = if posed {
            gaps.find(model, &mut ws, &present, &init)
        } else {
            gaps.clear()
        };
        solver.set_held(held);
        gaps.hold_in(&mut init);
        let mut robust = solver.solve_robust(
            model, &mut ws, tasks, &obs, &targets, &init, t, fs, &previous,
        );
        if !posed && any_present {
            let held = gaps.find(model, &mut ws, &present, &robust.result.q);
            solver.set_held(held);
            if gaps.any_held() {
                gaps.hold_in(&mut init);
                robust = solver.solve_robust(
                    model, &mut ws, tasks, &obs, &targets, &init, t, fs, &previous,
                );
            }
        }
        let RobustResult {
            result: res,
            rejections,
            kept,
        } = robust;
        warn_outliers(tasks, fs, done, &rejections, kept.as_ref(), &mut warnings);
        // Baselines: the residuals of the markers used, except an outlier kept (its residual
        // is no usual misfit).
        for (i, (p, e)) in previous.iter_mut().zip(&res.marker_errors).enumerate() {
            if e.is_finite() && kept.as_ref().is_none_or(|k| k.marker != i) {
                *p = Some(*e);
            }
        }
        // A pose that follows a kept outlier starts no later frame: they start from the
        // frames before it.
        let trusted = kept.is_none();
        gaps.record(
            fi,
            t,
            &res.q,
            trusted && res.converged,
            any_present,
            &mut warnings,
        );
        if res.converged {
            if trusted {
                prev2 = prev.take();
                prev = Some(res.q.clone());
            }
        } else {
            prev = None;
            prev2 = None;
            if any_present {
                warnings.warn(
                    WarningCode::NotConverged,
                    None,
                    Some(done),
                    format!("not converged after {} iterations", res.iterations),
                );
            } else {
                warnings.warn(
                    WarningCode::MarkerMissing,
                    None,
                    Some(done),
                    "no marker present; the previous frame's pose is repeated",
                );
            }
        }
        let mut d = diagnostics(
            t,
            res.iterations,
            res.converged,
            res.objective,
            &res.marker_errors,
            Vec::new(),
        );
        d.rejections = rejections;
        per_frame.push(d);
        if trusted {
            q.clone_from(&res.q);
            posed |= any_present;
        }
        time.push(t);
        frames.push(fi);
        qs.extend_from_slice(&res.q);
        progress(done + 1, total);
    }
    gaps.finish(&mut warnings);
    let trajectory = crate::motion::trajectory_of(model, time, qs)?;
    Ok(super::output(
        tasks, trajectory, frames, per_frame, warnings,
    ))
}
