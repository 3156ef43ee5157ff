//! Kalman-smoother inverse kinematics (De Groote et al. 2008, thesis 3.4.1): a forward
//! iterated extended Kalman filter over the whole marker trial, then a backward pass.
//!
//! * State: per free coordinate `[q, qd, qdd]`, stacked as `x = [q (nf); qd (nf); qdd (nf)]`.
//! * Process model: constant acceleration driven by white jerk of spectral density `s_c`
//!   (`jerk_noise_rotational`, `jerk_noise_translational`): over a step `dt`,
//!   `F = [[1, dt, dt^2/2], [0, 1, dt], [0, 0, 1]]` per coordinate and
//!   `Q = s_c [[dt^5/20, dt^4/8, dt^3/6], [dt^4/8, dt^3/3, dt^2/2], [dt^3/6, dt^2/2, dt]]`.
//! * Measurement: the positions of the present marker tasks, `y_i = x_i(q) + v_i`,
//!   `v_i ~ N(0, sigma_i^2 I3)`, `sigma_i = marker_noise / sqrt(w_i)` (a task weight acts as an
//!   inverse variance, so weights mean what they mean in per-frame IK); a missing marker
//!   drops its three rows. The update is iterated (IEKF, Gauss-Newton on the MAP of one frame)
//!   until the change of q is below `iteration_tolerance`.
//!   Because the measurement depends on q only, the update is done in the nf-dimensional
//!   form `K nu = C (I + Lambda A)^-1 J^T R^-1 nu`, `P+ = P- - C (I + Lambda A)^-1 Lambda C^T`
//!   with `A = P-_qq`, `C = P-_{x q}`, `Lambda = J^T R^-1 J` (no m x m matrix is formed).
//! * Innovation gating: before the update, each present marker's innovation, less the residual
//!   it had at the previous filtered estimate (so a marker that fits the model with a constant
//!   offset, e.g. a misplaced marker, is not punished for it), is tested against its predicted
//!   covariance `S_i = J_i A J_i^T + sigma_i^2 I3`: a chi-square value above `gate_threshold`
//!   (3 degrees of freedom) rejects the marker for that frame (reported in the diagnostics).
//!   If more than half the present markers fail, none is rejected (the prediction, not the
//!   markers, is then the suspect) and a warning says so.
//!   A marker rejected in [`LOST_MARKER_FRAMES`] (10) consecutive frames or more is warned
//!   about once per run: the gate is not re-checked against anything but the prediction, so a
//!   marker the estimate has drifted away from can stay rejected (a known lock-out).
//! * Backward pass: the modified Bryson-Frazier recursion (no inversion of the predicted
//!   covariance): `Lambda~_k = H^T S^-1 H + E^T Lambda^_k E` (`E = I - K H`, symmetrised each
//!   step), `Lambda^_k-1 = F^T Lambda~_k F`; means `x_s = x- - P- lambda~`, variances the
//!   diagonal of `P_s = P- - P- Lambda~ P-` (two thirds of an n x n x n product per frame,
//!   using the symmetry of `Lambda~`; the filtered `P+` likewise computes only its blocks on
//!   and below the block diagonal; these equal the
//!   Rauch-Tung-Striebel covariances the previous version computed with a Cholesky of `P-`
//!   per frame, to the 4 printed decimals of the ground-truth test).
//!   q, qd and qdd and their standard deviations come out of the smoother directly.
//! * Memory: the backward pass needs, per frame, the predicted mean and covariance (`3nf x
//!   3nf`) and the update's `Z` and `m`; kept for every frame they grew as frames x n^2 (4.7 GB
//!   for 100 000 frames of gait2354, n = 69). The forward pass instead keeps a checkpoint of its
//!   state (filtered mean and covariance, pose vector, the gate's residuals: all that a step
//!   reads besides the trial) at the start of every block of `B = ceil(sqrt(frames))` frames,
//!   and the steps of the last block. The backward pass goes block by block from the last: it
//!   recomputes the block's forward steps from its checkpoint, then runs the recursion over
//!   them. The recomputation performs the same operations on the same state, so the results
//!   are bit-identical to keeping every step (a unit test compares several block lengths with
//!   one block of all the frames); memory is `O(sqrt(frames) n^2 + frames n)`, and the time
//!   that of about two forward passes plus the backward one.
//!
//! The stages: `SmootherModel` (noise per coordinate and marker), the starting pose (per-frame
//! IK of the first frame), the forward pass (`Forward`: predict, linearise and gate, iterated
//! update, covariance; `Checkpoint`), the backward pass (`Backward`, fed block by block by
//! `run_smoother_in_blocks`), and the output (q, qd, qdd and standard deviations,
//! completed for locked, prescribed and coupled coordinates; marker errors at the smoothed q).
//!
//! Not enforced by the smoother: coordinate clamping ranges (estimates outside a clamped
//! range are reported as warnings) and coordinate tasks (the thesis' smoother has none; they
//! are ignored with a warning). Locked, prescribed and coupled coordinates are handled as in
//! per-frame IK.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use talus_dynamics::{Workspace, point_jacobian_dq_into};
use talus_model::{Model, MotionType};
use talus_trial::{Diagnostics, Markers, Series, TrialError, WarningCode};

use super::frame::{chain_couplers, diagnostics, marker_errors};
use super::{CoordinateRole, FrameDiagnostics, IkOutput, IkSettings, IkTasks};
use crate::ToolError;

/// Settings of the Kalman smoother.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct KalmanSettings {
    /// Marker measurement noise standard deviation at weight 1 (m).
    pub marker_noise: f64,
    /// White-jerk spectral density of rotational coordinates (rad^2 / s^5).
    pub jerk_noise_rotational: f64,
    /// White-jerk spectral density of translational coordinates (m^2 / s^5).
    pub jerk_noise_translational: f64,
    /// Largest number of IEKF iterations per frame.
    pub max_iterations: usize,
    /// IEKF stops when the largest change of q is below this (rad or m). The default 1e-5
    /// (0.0006 degree, 0.01 mm) is far below the marker noise and the posterior standard
    /// deviations (0.1 degree and more in the ground-truth test, whose errors are the same
    /// to their 4 printed decimals at 1e-9 and 1e-5, and move by 1 in the 4th at 1e-4); the
    /// iterations converge linearly (about one decade each on the KUL foot model), so each
    /// decade costs an iteration.
    pub iteration_tolerance: f64,
    /// Chi-square threshold (3 dof) of the innovation gate; infinity (`"inf"` in a settings
    /// file) disables gating. The default 21.1 is the 99.99 % quantile.
    #[serde(with = "crate::serde_f64")]
    pub gate_threshold: f64,
    /// Initial standard deviations of q (rad or m), qd (per s) and qdd (per s^2).
    pub initial_std: [f64; 3],
}

impl Default for KalmanSettings {
    fn default() -> Self {
        Self {
            marker_noise: 0.005,
            jerk_noise_rotational: 1e3,
            jerk_noise_translational: 10.0,
            max_iterations: 10,
            iteration_tolerance: 1e-5,
            gate_threshold: 21.1,
            initial_std: [0.1, 10.0, 500.0],
        }
    }
}

/// Multiplies the block matrix by F from the left in place: rows of block 0 += dt rows of 1
/// + dt^2/2 rows of 2; rows of block 1 += dt rows of 2.
fn f_left(p: &mut DMatrix<f64>, nf: usize, dt: f64) {
    let h = 0.5 * dt * dt;
    let nc = p.ncols();
    for c in 0..nc {
        for r in 0..nf {
            let v1 = p[(nf + r, c)];
            let v2 = p[(2 * nf + r, c)];
            p[(r, c)] += dt * v1 + h * v2;
            p[(nf + r, c)] += dt * v2;
        }
    }
}

/// `p F^T` in place (column operations, the transpose of [`f_left`]).
fn f_right_t(p: &mut DMatrix<f64>, nf: usize, dt: f64) {
    let h = 0.5 * dt * dt;
    let nr = p.nrows();
    for r in 0..nf {
        // Column blocks: c0 += dt c1 + h c2; c1 += dt c2.
        for row in 0..nr {
            let v1 = p[(row, nf + r)];
            let v2 = p[(row, 2 * nf + r)];
            p[(row, r)] += dt * v1 + h * v2;
            p[(row, nf + r)] += dt * v2;
        }
    }
}

/// `F^T v` for a vector.
fn ft_vec(v: &mut DVector<f64>, nf: usize, dt: f64) {
    let h = 0.5 * dt * dt;
    for r in 0..nf {
        let v0 = v[r];
        let v1 = v[nf + r];
        v[nf + r] = v1 + dt * v0;
        v[2 * nf + r] += h * v0 + dt * v1;
    }
}

/// `F^T M F` in place: `F^T` on the left is the transpose of the column operation.
fn ft_left(p: &mut DMatrix<f64>, nf: usize, dt: f64) {
    let h = 0.5 * dt * dt;
    let nc = p.ncols();
    for c in 0..nc {
        for r in 0..nf {
            let v0 = p[(r, c)];
            let v1 = p[(nf + r, c)];
            p[(nf + r, c)] = v1 + dt * v0;
            p[(2 * nf + r, c)] += h * v0 + dt * v1;
        }
    }
}

fn f_right(p: &mut DMatrix<f64>, nf: usize, dt: f64) {
    let h = 0.5 * dt * dt;
    let nr = p.nrows();
    for r in 0..nf {
        for row in 0..nr {
            let v0 = p[(row, r)];
            let v1 = p[(row, nf + r)];
            p[(row, nf + r)] = v1 + dt * v0;
            p[(row, 2 * nf + r)] += h * v0 + dt * v1;
        }
    }
}

fn add_q(p: &mut DMatrix<f64>, nf: usize, dt: f64, s: &[f64]) {
    let (d2, d3, d4, d5) = (dt * dt, dt.powi(3), dt.powi(4), dt.powi(5));
    for i in 0..nf {
        let si = s[i];
        let blk = [
            [d5 / 20.0, d4 / 8.0, d3 / 6.0],
            [d4 / 8.0, d3 / 3.0, d2 / 2.0],
            [d3 / 6.0, d2 / 2.0, dt],
        ];
        for a in 0..3 {
            for b in 0..3 {
                p[(a * nf + i, b * nf + i)] += si * blk[a][b];
            }
        }
    }
}

/// Copies the three nf x nf blocks below the block diagonal of a 3nf x 3nf matrix onto their
/// transposed places above it (a symmetric matrix of which only the lower blocks are set).
fn mirror_lower_blocks(p: &mut DMatrix<f64>, nf: usize) {
    for (br, bc) in [(1, 0), (2, 0), (2, 1)] {
        for i in 0..nf {
            for j in 0..nf {
                p[(bc * nf + j, br * nf + i)] = p[(br * nf + i, bc * nf + j)];
            }
        }
    }
}

/// `p -= a b^T` for a result known to be symmetric (3nf x 3nf; `a`, `b` are 3nf x nf): the 6
/// nf x nf blocks on and below the block diagonal are computed, the 3 above mirrored.
fn sub_sym_product(
    p: &mut DMatrix<f64>,
    a: &DMatrix<f64>,
    b: &nalgebra::DMatrixView<f64>,
    nf: usize,
) {
    let n = 3 * nf;
    for bc in 0..3 {
        let rows = n - bc * nf;
        p.view_mut((bc * nf, bc * nf), (rows, nf)).gemm(
            -1.0,
            &a.rows(bc * nf, rows),
            &b.rows(bc * nf, nf).transpose(),
            1.0,
        );
    }
    mirror_lower_blocks(p, nf);
}

/// The diagonal of `P - P L P` (clamped at 0) for symmetric 3nf x 3nf `P` and `L`, with `w` as
/// workspace (3nf x 3nf): `p_i^T L p_i = p_i^T (M P)_i`, where M is L with its blocks below
/// the block diagonal dropped and those above doubled (`p^T L p = sum_b p_b^T L_bb p_b
/// + 2 sum_{b<c} p_b^T L_bc p_c`): 6 of the 9 nf x nf x 3nf block products.
fn smoothed_variances(
    p: &DMatrix<f64>,
    l: &DMatrix<f64>,
    w: &mut DMatrix<f64>,
    nf: usize,
) -> DVector<f64> {
    let n = 3 * nf;
    for b in 0..3 {
        let r0 = b * nf;
        let mut wb = w.rows_mut(r0, nf);
        wb.gemm(1.0, &l.view((r0, r0), (nf, nf)), &p.rows(r0, nf), 0.0);
        if b < 2 {
            let rest = n - r0 - nf;
            wb.gemm(
                2.0,
                &l.view((r0, r0 + nf), (nf, rest)),
                &p.rows(r0 + nf, rest),
                1.0,
            );
        }
    }
    DVector::from_fn(n, |i, _| {
        (p[(i, i)] - p.column(i).dot(&w.column(i))).max(0.0)
    })
}

/// What the backward pass needs from each forward step.
struct Step {
    /// Predicted mean.
    x_pred: DVector<f64>,
    /// Predicted covariance.
    p_pred: DMatrix<f64>,
    /// `Z = J^T S^-1 J` (nf x nf) at the last linearisation.
    z: DMatrix<f64>,
    /// `m = J^T S^-1 nu` (nf).
    m: DVector<f64>,
    /// Time step from the previous frame.
    dt: f64,
}

/// The noise model of the smoother for one task set: jerk spectral density per free
/// coordinate and inverse measurement variance per marker task.
struct SmootherModel {
    /// Free coordinates.
    nf: usize,
    /// State size `3 nf`.
    n: usize,
    /// Marker tasks.
    nm: usize,
    s_jerk: Vec<f64>,
    inv_var: Vec<f64>,
}

impl SmootherModel {
    /// # Errors
    /// [`ToolError::NotPositive`] for a noise setting that is not > 0.
    fn new(model: &Model, tasks: &IkTasks, s: &KalmanSettings) -> Result<Self, ToolError> {
        for (setting, value) in [
            ("marker_noise", s.marker_noise),
            ("jerk_noise_rotational", s.jerk_noise_rotational),
            ("jerk_noise_translational", s.jerk_noise_translational),
        ] {
            if value.is_nan() || value <= 0.0 {
                return Err(ToolError::NotPositive { setting, value });
            }
        }
        let nf = tasks.free.len();
        Ok(Self {
            nf,
            n: 3 * nf,
            nm: tasks.markers.len(),
            s_jerk: tasks
                .free
                .iter()
                .map(|&k| match model.coordinates()[k].motion_type {
                    MotionType::Translational => s.jerk_noise_translational,
                    _ => s.jerk_noise_rotational,
                })
                .collect(),
            inv_var: tasks
                .markers
                .iter()
                .map(|m| m.weight / (s.marker_noise * s.marker_noise))
                .collect(),
        })
    }
}

/// Kalman-smoother IK of the frames `range` of `trial` with matched tasks (module doc).
/// `progress(done, total)` counts the forward frames then the backward frames (total = 2 x
/// frames; a backward frame includes its recomputed forward step). `settings.frame.initial_q`
/// (checked by the caller) starts the first frame's per-frame IK.
///
/// # Errors
/// [`ToolError::NotPositive`] for non-positive noise settings.
pub(crate) fn run_smoother(
    model: &Model,
    trial: &Markers,
    tasks: &IkTasks,
    range: std::ops::Range<usize>,
    settings: &IkSettings,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<IkOutput, ToolError> {
    let block = block_length(range.len());
    run_smoother_in_blocks(model, trial, tasks, range, settings, block, progress)
}

/// Frames per block of the backward pass for a trial of `frames` frames: `ceil(sqrt(frames))`,
/// which minimises the `frames / block` checkpoints plus the `block` stored steps (module doc).
fn block_length(frames: usize) -> usize {
    let mut b = (frames as f64).sqrt().ceil() as usize;
    // The float square root can be one off for large counts; settle on the exact ceiling.
    while b > 1 && (b - 1) * (b - 1) >= frames {
        b -= 1;
    }
    while b * b < frames {
        b += 1;
    }
    b.max(1)
}

/// [`run_smoother`] with the forward state checkpointed every `block` frames (module doc).
/// The results do not depend on `block`, bit for bit; only memory does.
fn run_smoother_in_blocks(
    model: &Model,
    trial: &Markers,
    tasks: &IkTasks,
    range: std::ops::Range<usize>,
    settings: &IkSettings,
    block: usize,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<IkOutput, ToolError> {
    let block = block.max(1);
    let sm = SmootherModel::new(model, tasks, &settings.kalman)?;
    let frames: Vec<usize> = range.clone().collect();
    let nfr = frames.len();
    let mut warnings = tasks.diagnostics.clone();
    tasks.check_trial(trial, range, &mut warnings);
    if !tasks.coordinates.is_empty() {
        warnings.warn(
            WarningCode::Unsupported,
            None,
            None,
            format!(
                "{} coordinate task(s) ignored by the Kalman smoother",
                tasks.coordinates.len()
            ),
        );
    }
    let mut ws = Workspace::new(model);
    let q_start = starting_pose(model, &mut ws, tasks, trial, frames[0], settings);
    let total = 2 * nfr;
    let dt_of = |step_i: usize| {
        if step_i == 0 {
            0.0
        } else {
            trial.time()[frames[step_i]] - trial.time()[frames[step_i - 1]]
        }
    };
    let mut fwd = Forward::new(model, tasks, &settings.kalman, &sm, &q_start);
    // Forward pass: a checkpoint at the start of every block; the steps of the block in
    // progress are kept (after the loop, those of the last block, which the backward pass
    // then needs first and does not recompute).
    let mut checkpoints = Vec::with_capacity(nfr.div_ceil(block));
    let mut steps: Vec<Step> = Vec::with_capacity(block.min(nfr));
    let mut iterations = Vec::with_capacity(nfr);
    let mut gated = Vec::with_capacity(nfr);
    for (step_i, &fi) in frames.iter().enumerate() {
        if step_i % block == 0 {
            checkpoints.push(fwd.checkpoint());
            steps.clear();
        }
        let (st, it, g) = fwd.step(&mut ws, trial, fi, step_i, dt_of(step_i), &mut warnings);
        steps.push(st);
        iterations.push(it);
        gated.push(g);
        progress(step_i + 1, total);
    }
    // Backward pass, block by block from the last: the block's forward steps recomputed from
    // its checkpoint (the same operations on the same state, so the same bits; the warnings
    // were raised by the first pass and are not raised again), then the recursion over them.
    let mut bw = Backward::new(sm.nf, nfr);
    let mut first = true;
    while let Some(cp) = checkpoints.pop() {
        let start = checkpoints.len() * block;
        let end = (start + block).min(nfr);
        if !first {
            fwd.restore(&cp);
            steps.clear();
            let mut recomputed = Diagnostics::default();
            for step_i in start..end {
                let (st, _, _) = fwd.step(
                    &mut ws,
                    trial,
                    frames[step_i],
                    step_i,
                    dt_of(step_i),
                    &mut recomputed,
                );
                steps.push(st);
            }
        }
        for k in (start..end).rev() {
            bw.step(k, &steps[k - start]);
            progress(nfr + (nfr - k), total);
        }
        first = false;
    }
    assemble(
        model,
        &mut ws,
        tasks,
        trial,
        &frames,
        &Smoothed {
            xs: bw.xs,
            var: bw.var,
            iterations,
            gated,
        },
        warnings,
    )
}

/// Per-frame IK of the first frame (without coordinate tasks) from `initial_q` or the default
/// pose: the smoother's starting mean.
fn starting_pose(
    model: &Model,
    ws: &mut Workspace,
    tasks: &IkTasks,
    trial: &Markers,
    first: usize,
    settings: &IkSettings,
) -> Vec<f64> {
    let t0 = trial.time()[first];
    let obs = tasks.observations(trial, first);
    let mut tk = tasks.clone();
    tk.coordinates.clear();
    let q0 = settings
        .frame
        .initial_q
        .clone()
        .unwrap_or_else(|| model.default_q());
    super::solve_frame(model, ws, &tk, &obs, &[], &q0, t0, &settings.frame).q
}

/// The forward pass (iterated extended Kalman filter): its state and its buffers (allocated
/// once). A step's results depend on the state alone ([`Checkpoint`]): every buffer is
/// written before it is read within a step.
struct Forward<'a> {
    model: &'a Model,
    tasks: &'a IkTasks,
    settings: &'a KalmanSettings,
    sm: &'a SmootherModel,
    /// Filtered mean and covariance.
    x: DVector<f64>,
    p: DMatrix<f64>,
    /// Full pose (all coordinates) used for the kinematics.
    q: Vec<f64>,
    /// Residual of each marker at its last filtered estimate (for the gate).
    last_resid: Vec<Option<[f64; 3]>>,
    jfull: nalgebra::Matrix3xX<f64>,
    /// Jacobian rows of every marker task (3 per marker, free columns).
    jstack: DMatrix<f64>,
    ja: DMatrix<f64>,
    jw: DMatrix<f64>,
    jwt: DMatrix<f64>,
    nuw: DVector<f64>,
    wrow: DVector<f64>,
    jd: DVector<f64>,
    lam: DMatrix<f64>,
    resid_pred: Vec<[f64; 3]>,
    resid_it: Vec<[f64; 3]>,
}

/// The state of the forward pass between two steps, all that a step reads besides the
/// trial: filtered mean and covariance, the pose vector (its coordinates that are neither
/// free nor completed keep their starting values) and the gate's residuals.
struct Checkpoint {
    x: DVector<f64>,
    p: DMatrix<f64>,
    q: Vec<f64>,
    last_resid: Vec<Option<[f64; 3]>>,
}

impl<'a> Forward<'a> {
    fn new(
        model: &'a Model,
        tasks: &'a IkTasks,
        settings: &'a KalmanSettings,
        sm: &'a SmootherModel,
        q_start: &[f64],
    ) -> Self {
        let (nf, n, nm) = (sm.nf, sm.n, sm.nm);
        let mut x = DVector::zeros(n);
        for (i, &k) in tasks.free.iter().enumerate() {
            x[i] = q_start[k];
        }
        let mut p = DMatrix::zeros(n, n);
        for i in 0..nf {
            for b in 0..3 {
                p[(b * nf + i, b * nf + i)] = settings.initial_std[b].powi(2);
            }
        }
        Self {
            model,
            tasks,
            settings,
            sm,
            x,
            p,
            q: q_start.to_vec(),
            last_resid: vec![None; nm],
            jfull: nalgebra::Matrix3xX::<f64>::zeros(model.nq()),
            jstack: DMatrix::<f64>::zeros(3 * nm, nf),
            ja: DMatrix::<f64>::zeros(3 * nm, nf),
            jw: DMatrix::<f64>::zeros(3 * nm, nf),
            jwt: DMatrix::<f64>::zeros(nf, 3 * nm),
            nuw: DVector::<f64>::zeros(3 * nm),
            wrow: DVector::<f64>::zeros(3 * nm),
            jd: DVector::<f64>::zeros(3 * nm),
            lam: DMatrix::<f64>::zeros(nf, nf),
            resid_pred: vec![[0.0; 3]; nm],
            resid_it: vec![[0.0; 3]; nm],
        }
    }

    /// The state before the next step.
    fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            x: self.x.clone(),
            p: self.p.clone(),
            q: self.q.clone(),
            last_resid: self.last_resid.clone(),
        }
    }

    /// Returns to a state saved by [`Forward::checkpoint`].
    fn restore(&mut self, c: &Checkpoint) {
        self.x.copy_from(&c.x);
        self.p.copy_from(&c.p);
        self.q.copy_from_slice(&c.q);
        self.last_resid.copy_from_slice(&c.last_resid);
    }

    /// Sets the free coordinates of `q` from the first `nf` entries of `x`, completes the
    /// others at time `t` and updates the positions stage.
    fn pose_at(&mut self, ws: &mut Workspace, x: &DVector<f64>, t: f64) {
        for (i, &k) in self.tasks.free.iter().enumerate() {
            self.q[k] = x[i];
        }
        self.tasks.complete_q(self.model, &mut self.q, t);
        ws.update_positions(self.model, &self.q);
    }

    /// One frame `fi` (forward step `step_i`, `dt` after the previous one): predict,
    /// linearise and gate, iterated update, filtered covariance. Returns what the backward
    /// pass needs, the IEKF iterations and the markers rejected by the gate.
    fn step(
        &mut self,
        ws: &mut Workspace,
        trial: &Markers,
        fi: usize,
        step_i: usize,
        dt: f64,
        warnings: &mut Diagnostics,
    ) -> (Step, usize, Vec<usize>) {
        let (nf, n) = (self.sm.nf, self.sm.n);
        let t = trial.time()[fi];
        if step_i > 0 {
            self.predict(dt);
        }
        let x_pred = self.x.clone();
        let p_pred = self.p.clone();
        let obs = self.tasks.observations(trial, fi);
        let present: Vec<bool> = obs
            .iter()
            .map(|o| o.iter().all(|v| v.is_finite()))
            .collect();
        let a_qq = p_pred.view((0, 0), (nf, nf)).into_owned();
        if !present.iter().any(|&b| b) {
            warnings.warn(
                WarningCode::MarkerMissing,
                None,
                Some(step_i),
                "no marker present; the estimate comes from the process model and the neighbouring frames",
            );
        }
        self.linearise(ws, &x_pred, &obs, t);
        let mut use_m = present.clone();
        let mut gated = Vec::new();
        if self.settings.gate_threshold.is_finite() && step_i > 0 {
            gated = self.gate(&a_qq, &present, step_i, warnings);
            for &g in &gated {
                use_m[g] = false;
            }
        }
        let (z, mvec, iterations) = self.update(ws, &x_pred, &p_pred, &a_qq, &obs, &use_m, t);
        // Symmetrise Z, P+ = P- - C Z C^T. P+ is symmetric: only the 6 nf x nf blocks on and
        // below the block diagonal are computed, the 3 above are mirrored.
        let zs = (&z + z.transpose()) * 0.5;
        {
            let c = p_pred.view((0, 0), (n, nf));
            let cz = c * &zs;
            self.p.copy_from(&p_pred);
            sub_sym_product(&mut self.p, &cz, &c, nf);
        }
        // Residuals at the filtered estimate (for the next gate).
        let x = self.x.clone();
        self.pose_at(ws, &x, t);
        for (i, m) in self.tasks.markers.iter().enumerate() {
            if use_m[i] {
                let e = obs[i] - ws.point_position(m.body, &m.location);
                self.last_resid[i] = Some([e.x, e.y, e.z]);
            }
        }
        let step = Step {
            x_pred,
            p_pred,
            z: zs,
            m: mvec,
            dt,
        };
        (step, iterations, gated)
    }

    /// The constant-acceleration prediction over `dt`: `x = F x`, `P = F P F^T + Q`.
    fn predict(&mut self, dt: f64) {
        let nf = self.sm.nf;
        let h = 0.5 * dt * dt;
        for i in 0..nf {
            let (v, a) = (self.x[nf + i], self.x[2 * nf + i]);
            self.x[i] += dt * v + h * a;
            self.x[nf + i] += dt * a;
        }
        f_left(&mut self.p, nf, dt);
        f_right_t(&mut self.p, nf, dt);
        add_q(&mut self.p, nf, dt, &self.sm.s_jerk);
    }

    /// Jacobian rows and residuals of every marker task at the prediction.
    fn linearise(
        &mut self,
        ws: &mut Workspace,
        x_pred: &DVector<f64>,
        obs: &[talus_model::Vec3],
        t: f64,
    ) {
        self.pose_at(ws, x_pred, t);
        for (i, m) in self.tasks.markers.iter().enumerate() {
            point_jacobian_dq_into(self.model, ws, m.body, &m.location, &mut self.jfull);
            chain_couplers(self.model, self.tasks, &self.q, &mut self.jfull);
            for a in 0..3 {
                for (c, &k) in self.tasks.free.iter().enumerate() {
                    self.jstack[(3 * i + a, c)] = self.jfull[(a, k)];
                }
            }
            let e = obs[i] - ws.point_position(m.body, &m.location);
            self.resid_pred[i] = [e.x, e.y, e.z];
        }
    }

    /// The innovation gate (module doc): the present markers whose chi-square value exceeds
    /// the threshold, or none (with a warning) when more than half of them do.
    fn gate(
        &mut self,
        a_qq: &DMatrix<f64>,
        present: &[bool],
        step_i: usize,
        warnings: &mut Diagnostics,
    ) -> Vec<usize> {
        let nf = self.sm.nf;
        let mut gated = Vec::new();
        // S_i = J_i A J_i^T + sigma_i^2 I: one product J A for all markers.
        self.ja.gemm(1.0, &self.jstack, a_qq, 0.0);
        for i in 0..self.sm.nm {
            if !present[i] {
                continue;
            }
            let mut s3 = nalgebra::Matrix3::<f64>::zeros();
            for a in 0..3 {
                for b in 0..3 {
                    let mut v = 0.0;
                    for c in 0..nf {
                        v += self.ja[(3 * i + a, c)] * self.jstack[(3 * i + b, c)];
                    }
                    s3[(a, b)] = v;
                }
                s3[(a, a)] += 1.0 / self.sm.inv_var[i];
            }
            let r = self.resid_pred[i];
            let mut nu = nalgebra::Vector3::new(r[0], r[1], r[2]);
            if let Some(prev) = self.last_resid[i] {
                nu -= nalgebra::Vector3::new(prev[0], prev[1], prev[2]);
            }
            let d2 = s3
                .cholesky()
                .map(|c| nu.dot(&c.solve(&nu)))
                .unwrap_or(f64::INFINITY);
            if d2 > self.settings.gate_threshold {
                gated.push(i);
            }
        }
        let npresent = present.iter().filter(|&&b| b).count();
        if 2 * gated.len() > npresent {
            warnings.warn(
                WarningCode::Rejected,
                None,
                Some(step_i),
                format!(
                    "{} of {} markers failed the innovation gate; none rejected",
                    gated.len(),
                    npresent
                ),
            );
            gated.clear();
        }
        gated
    }

    /// The iterated update (IEKF) from the prediction with the markers `use_m`; sets the
    /// filtered mean and returns `Z = (I + Lambda A)^-1 Lambda` at the last linearisation,
    /// `m` and the iterations done.
    #[allow(clippy::too_many_arguments)]
    fn update(
        &mut self,
        ws: &mut Workspace,
        x_pred: &DVector<f64>,
        p_pred: &DMatrix<f64>,
        a_qq: &DMatrix<f64>,
        obs: &[talus_model::Vec3],
        use_m: &[bool],
        t: f64,
    ) -> (DMatrix<f64>, DVector<f64>, usize) {
        let (nf, n) = (self.sm.nf, self.sm.n);
        let mut qi: DVector<f64> = x_pred.rows(0, nf).into_owned();
        let mut last_lu = None;
        let mut mvec = DVector::zeros(nf);
        let mut iterations = 0;
        for it in 0..self.settings.max_iterations.max(1) {
            iterations = it + 1;
            if it > 0 {
                let qv = qi.clone();
                self.pose_at(ws, &qv, t);
            }
            let dq: DVector<f64> = x_pred.rows(0, nf) - &qi;
            self.weighted_rows(ws, obs, use_m, it);
            // nu_s -= W J dq; Js = W J (column by column, the storage order).
            self.jd.gemv(1.0, &self.jstack, &dq, 0.0);
            for ((v, w), j) in self
                .nuw
                .iter_mut()
                .zip(self.wrow.iter())
                .zip(self.jd.iter())
            {
                *v -= w * j;
            }
            self.jw.copy_from(&self.jstack);
            for mut col in self.jw.column_iter_mut() {
                col.component_mul_assign(&self.wrow);
            }
            self.jw.transpose_to(&mut self.jwt);
            self.lam.gemm(1.0, &self.jwt, &self.jw, 0.0);
            let b = &self.jwt * &self.nuw;
            let ila = DMatrix::<f64>::identity(nf, nf) + &self.lam * a_qq;
            let lu = ila.lu();
            let mv = lu.solve(&b).unwrap_or_else(|| DVector::zeros(nf));
            // x+ = x- + C m, C = P-[:, q]
            let c = p_pred.view((0, 0), (n, nf));
            let x_new = x_pred + c * &mv;
            let q_new: DVector<f64> = x_new.rows(0, nf).into_owned();
            let change = (&q_new - &qi).amax();
            qi = q_new;
            self.x = x_new;
            last_lu = Some(lu);
            mvec = mv;
            if change <= self.settings.iteration_tolerance {
                break;
            }
        }
        // Z = (I + Lambda A)^-1 Lambda at the last linearisation (only needed once).
        let z = last_lu
            .and_then(|lu| lu.solve(&self.lam))
            .unwrap_or_else(|| DMatrix::zeros(nf, nf));
        (z, mvec, iterations)
    }

    /// Weighted rows `sqrt(1/sigma^2) J` (into `wrow` and, re-linearised after the first
    /// iteration, `jstack`) and weighted innovations `nu = y - h(q_i)` of the markers in use
    /// (others zero), at the pose of `ws`.
    fn weighted_rows(
        &mut self,
        ws: &Workspace,
        obs: &[talus_model::Vec3],
        use_m: &[bool],
        it: usize,
    ) {
        for (i, m) in self.tasks.markers.iter().enumerate() {
            let w = if use_m[i] {
                self.sm.inv_var[i].sqrt()
            } else {
                0.0
            };
            if it > 0 && use_m[i] {
                point_jacobian_dq_into(self.model, ws, m.body, &m.location, &mut self.jfull);
                chain_couplers(self.model, self.tasks, &self.q, &mut self.jfull);
                for (c, &k) in self.tasks.free.iter().enumerate() {
                    for a in 0..3 {
                        self.jstack[(3 * i + a, c)] = self.jfull[(a, k)];
                    }
                }
                let e = obs[i] - ws.point_position(m.body, &m.location);
                self.resid_it[i] = [e.x, e.y, e.z];
            } else if it == 0 {
                self.resid_it[i] = self.resid_pred[i];
            }
            for a in 0..3 {
                self.wrow[3 * i + a] = w;
                self.nuw[3 * i + a] = if use_m[i] {
                    w * self.resid_it[i][a]
                } else {
                    0.0
                };
            }
        }
    }
}

/// The backward pass (modified Bryson-Frazier), fed the forward steps from the last frame to
/// the first: the adjoint state carried between frames, its buffers, and the smoothed means
/// and the diagonals of the smoothed covariances per frame.
struct Backward {
    nf: usize,
    lam_hat: DMatrix<f64>,
    l_hat: DVector<f64>,
    t_mat: DMatrix<f64>,
    w_mat: DMatrix<f64>,
    xs: Vec<DVector<f64>>,
    var: Vec<DVector<f64>>,
}

impl Backward {
    fn new(nf: usize, nfr: usize) -> Self {
        let n = 3 * nf;
        Self {
            nf,
            lam_hat: DMatrix::<f64>::zeros(n, n),
            l_hat: DVector::<f64>::zeros(n),
            t_mat: DMatrix::<f64>::zeros(n, nf),
            w_mat: DMatrix::<f64>::zeros(n, n),
            xs: vec![DVector::zeros(0); nfr],
            var: vec![DVector::zeros(0); nfr],
        }
    }

    /// Frame `k` from its forward step `st` (frames `k + 1..` done).
    fn step(&mut self, k: usize, st: &Step) {
        let nf = self.nf;
        let n = 3 * nf;
        let c = st.p_pred.view((0, 0), (n, nf));
        let d = c * &st.z; // K H restricted to q columns (n x nf)
        // Lambda~ = H^T S^-1 H + E^T Lambda^ E, E = I - [D 0 0]
        self.t_mat.gemm(1.0, &self.lam_hat, &d, 0.0); // Lambda^ D
        let dtt = d.transpose() * &self.t_mat; // D^T Lambda^ D
        let mut lt = self.lam_hat.clone();
        for col in 0..nf {
            for row in 0..n {
                lt[(row, col)] -= self.t_mat[(row, col)];
                lt[(col, row)] -= self.t_mat[(row, col)];
            }
        }
        for a in 0..nf {
            for b in 0..nf {
                lt[(a, b)] += dtt[(a, b)] + st.z[(a, b)];
            }
        }
        // Symmetrise: the recursion amplifies the antisymmetric part of rounding errors
        // (it grew to 1e146 over 150 frames without this); the symmetric part is stable.
        for a in 0..n {
            for b in 0..a {
                let v = 0.5 * (lt[(a, b)] + lt[(b, a)]);
                lt[(a, b)] = v;
                lt[(b, a)] = v;
            }
        }
        // lambda~ = -H^T S^-1 nu + E^T lambda^
        let mut ltv = self.l_hat.clone();
        let dl = d.transpose() * &self.l_hat;
        for a in 0..nf {
            ltv[a] -= dl[a] + st.m[a];
        }
        let xs = &st.x_pred - &st.p_pred * &ltv;
        // Covariance by the same recursion: P_s = P- - P- Lambda~ P-; only its diagonal is
        // needed (the symmetric block form in `smoothed_variances`).
        let var = smoothed_variances(&st.p_pred, &lt, &mut self.w_mat, nf);
        self.xs[k] = xs;
        self.var[k] = var;
        // to the previous frame
        if k > 0 {
            ft_left(&mut lt, nf, st.dt);
            f_right(&mut lt, nf, st.dt);
            self.lam_hat = lt;
            ft_vec(&mut ltv, nf, st.dt);
            self.l_hat = ltv;
        }
    }
}

/// What the passes found per frame.
struct Smoothed {
    /// Smoothed state means.
    xs: Vec<DVector<f64>>,
    /// Diagonals of the smoothed covariances.
    var: Vec<DVector<f64>>,
    /// IEKF iterations of the forward pass.
    iterations: Vec<usize>,
    /// Markers rejected by the gate.
    gated: Vec<Vec<usize>>,
}

/// The output: every coordinate's q, qd, qdd and standard deviations (locked, prescribed and
/// coupled ones completed), marker errors and objective at the smoothed q, clamp-range and
/// gate warnings.
/// A marker rejected by the gate in this many consecutive frames or more is warned about as
/// possibly lost (the gate compares each frame with the prediction, so once the estimate has
/// drifted away from a marker it can keep rejecting it: the estimate, not the marker, may be at
/// fault).
pub const LOST_MARKER_FRAMES: usize = 10;

/// Warns (code `rejected`, subject the marker) for every run of at least
/// [`LOST_MARKER_FRAMES`] consecutive frames in which a marker was rejected by the gate.
fn warn_long_rejections(tasks: &IkTasks, time: &[f64], sm: &Smoothed, warnings: &mut Diagnostics) {
    let nfr = sm.gated.len().min(time.len());
    for (i, task) in tasks.markers.iter().enumerate() {
        let mut k = 0;
        while k < nfr {
            if !sm.gated[k].contains(&i) {
                k += 1;
                continue;
            }
            let first = k;
            while k < nfr && sm.gated[k].contains(&i) {
                k += 1;
            }
            let run = k - first;
            if run >= LOST_MARKER_FRAMES {
                warnings.warn(
                    WarningCode::Rejected,
                    Some(&task.name),
                    Some(first),
                    format!(
                        "marker '{}' was rejected by the innovation gate in {run} consecutive frames (t = {} to {} s): the smoother may have lost it (the estimate, not the marker, may be wrong); check the marker, or compare with per-frame IK",
                        task.name,
                        time[first],
                        time[k - 1]
                    ),
                );
            }
        }
    }
}

fn assemble(
    model: &Model,
    ws: &mut Workspace,
    tasks: &IkTasks,
    trial: &Markers,
    frames: &[usize],
    sm: &Smoothed,
    mut warnings: Diagnostics,
) -> Result<IkOutput, ToolError> {
    let nq = model.nq();
    let nf = tasks.free.len();
    let nfr = frames.len();
    let mut series: [Vec<f64>; 6] = std::array::from_fn(|_| Vec::with_capacity(nfr * nq));
    let mut time = Vec::with_capacity(nfr);
    let mut per_frame = Vec::with_capacity(nfr);
    let mut clamp_warned = vec![false; nf];
    for (k, &fi) in frames.iter().enumerate() {
        let t = trial.time()[fi];
        let xs = &sm.xs[k];
        let var = &sm.var[k];
        let mut qv = vec![0.0; nq];
        let mut qdv = vec![0.0; nq];
        let mut qddv = vec![0.0; nq];
        let mut sd = [vec![0.0; nq], vec![0.0; nq], vec![0.0; nq]];
        for (i, &kq) in tasks.free.iter().enumerate() {
            qv[kq] = xs[i];
            qdv[kq] = xs[nf + i];
            qddv[kq] = xs[2 * nf + i];
            for b in 0..3 {
                sd[b][kq] = var[b * nf + i].sqrt();
            }
            let [lo, hi] = tasks.bounds[i];
            if (xs[i] < lo || xs[i] > hi) && !clamp_warned[i] {
                clamp_warned[i] = true;
                let name = &model.coordinates()[kq].name;
                warnings.warn(
                    WarningCode::OutOfRange,
                    Some(name),
                    None,
                    format!(
                        "coordinate '{name}' leaves its clamped range at t = {t} s (the smoother does not enforce ranges)"
                    ),
                );
            }
        }
        complete_derivatives(model, tasks, t, &mut qv, &mut qdv, &mut qddv, &mut sd);
        per_frame.push(frame_figures(model, ws, tasks, trial, fi, &qv, sm, k));
        if !sm.gated[k].is_empty() {
            let names: Vec<&str> = sm.gated[k]
                .iter()
                .map(|&i| tasks.markers[i].name.as_str())
                .collect();
            warnings.warn(
                WarningCode::Rejected,
                None,
                Some(k),
                format!(
                    "marker(s) rejected by the innovation gate: {}",
                    names.join(", ")
                ),
            );
        }
        time.push(t);
        let [s0, s1, s2] = sd;
        for (dst, src) in series.iter_mut().zip([qv, qdv, qddv, s0, s1, s2]) {
            dst.extend(src);
        }
    }
    warn_long_rejections(tasks, &time, sm, &mut warnings);
    let [q, qd, qdd, q_std, qd_std, qdd_std] = series;
    let trajectory = (|| -> Result<_, TrialError> {
        Ok(crate::motion::trajectory_of(model, time, q)?
            .with(Series::Qd, qd)?
            .with(Series::Qdd, qdd)?
            .with(Series::QStd, q_std)?
            .with(Series::QdStd, qd_std)?
            .with(Series::QddStd, qdd_std)?)
    })()?;
    Ok(super::output(
        tasks,
        trajectory,
        frames.to_vec(),
        per_frame,
        warnings,
    ))
}

/// Fills the coordinates the smoother does not estimate: locked, prescribed (values and
/// derivatives of their functions of time `t`) and coupled (chain rule through the coupler;
/// standard deviations scaled by `|f'|`).
fn complete_derivatives(
    model: &Model,
    tasks: &IkTasks,
    t: f64,
    qv: &mut [f64],
    qdv: &mut [f64],
    qddv: &mut [f64],
    sd: &mut [Vec<f64>; 3],
) {
    tasks.complete_q(model, qv, t);
    for (kq, r) in tasks.roles.iter().enumerate() {
        if let CoordinateRole::Prescribed = r
            && let Some(f) = &model.coordinates()[kq].prescribed
        {
            let (_, d1, d2) = f.eval(t);
            qdv[kq] = d1;
            qddv[kq] = d2;
        }
    }
    for cp in model.couplers() {
        let dep = cp.dependent.index();
        if let CoordinateRole::Coupled(_) = tasks.roles[dep] {
            let ind = cp.independent.index();
            let (_, d1, d2) = cp.function.eval(qv[ind]);
            qdv[dep] = d1 * qdv[ind];
            qddv[dep] = d2 * qdv[ind] * qdv[ind] + d1 * qddv[ind];
            for b in 0..3 {
                sd[b][dep] = d1.abs() * sd[b][ind];
            }
        }
    }
}

/// Marker errors and the objective at the smoothed pose `qv` of output frame `k` (trial frame
/// `fi`).
#[allow(clippy::too_many_arguments)]
fn frame_figures(
    model: &Model,
    ws: &mut Workspace,
    tasks: &IkTasks,
    trial: &Markers,
    fi: usize,
    qv: &[f64],
    sm: &Smoothed,
    k: usize,
) -> FrameDiagnostics {
    let obs = tasks.observations(trial, fi);
    let errs = marker_errors(model, ws, tasks, &obs, qv);
    let targets = tasks.coordinate_targets(model, fi);
    let f_obj = super::objective(model, ws, tasks, &obs, &targets, qv);
    diagnostics(
        trial.time()[fi],
        sm.iterations[k],
        true,
        f_obj,
        &errs,
        sm.gated[k].clone(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ik::TaskSpec;

    /// Every number of an output as bits, the iterations and gated markers per frame, and the
    /// warning lines.
    type Fingerprint = (Vec<u64>, Vec<(usize, Vec<usize>)>, Vec<String>);

    fn fingerprint(out: &IkOutput) -> Fingerprint {
        let mut bits: Vec<u64> = out.trajectory.time().iter().map(|v| v.to_bits()).collect();
        for s in [
            Series::Q,
            Series::Qd,
            Series::Qdd,
            Series::QStd,
            Series::QdStd,
            Series::QddStd,
        ] {
            let v = out.trajectory.series(s).expect("every series");
            bits.extend(v.iter().map(|v| v.to_bits()));
        }
        for d in &out.per_frame {
            for v in [d.objective, d.total_squared_error, d.rms, d.max] {
                bits.push(v.to_bits());
            }
        }
        let frames = out
            .per_frame
            .iter()
            .map(|d| (d.iterations, d.gated.clone()))
            .collect();
        (bits, frames, out.diagnostics.lines(|f| format!("{f}: ")))
    }

    /// The checkpointed backward pass against the former one, which kept every forward step
    /// (one block of all the frames: nothing recomputed): bit for bit the same numbers,
    /// iterations, gated markers and warnings for blocks of 1, 2, 7 (not dividing the 61
    /// frames) and the default `ceil(sqrt(61)) = 8` frames. The trial (talus-synth's stance
    /// on the 8-DOF right foot) has a marker 5 cm off for 4 frames (gated), one drifting by
    /// 3 mm per frame (passed by the gate only because it subtracts the residual of the
    /// previous frame, so a checkpoint that lost those residuals would show), a 15-frame gap of
    /// another and a frame without markers.
    #[test]
    fn checkpointed_backward_pass_is_bit_identical_to_storing_every_step() {
        let model = talus_foot::build_foot(&talus_foot::FootOptions {
            sides: talus_foot::Sides::Right,
            body_mass: Some(75.0),
            ..talus_foot::FootOptions::with_dof(talus_foot::Dof::Eight)
        })
        .expect("foot model");
        let stance = talus_synth::synthesise(&model, &talus_synth::StanceSettings::default())
            .expect("stance");
        let m = &stance.markers;
        let nm = m.labels().len();
        let mut pos = m.positions().to_vec();
        for f in 20..24 {
            pos[f * nm + 2][0] += 0.05;
        }
        for (f, p) in pos.chunks_mut(nm).enumerate() {
            p[7][1] += 3e-3 * f as f64;
        }
        for f in 30..45 {
            pos[f * nm + 5] = [f64::NAN; 3];
        }
        for p in &mut pos[50 * nm..51 * nm] {
            *p = [f64::NAN; 3];
        }
        let trial = Markers::new(m.labels().to_vec(), m.time().to_vec(), pos).expect("trial");
        let tasks = IkTasks::new(&model, trial.labels(), &TaskSpec::default()).expect("tasks");
        let settings = IkSettings {
            method: super::super::IkMethod::Kalman,
            ..IkSettings::default()
        };
        let nfr = trial.nframes();
        assert_eq!(nfr, 61);
        assert_eq!(block_length(nfr), 8);
        let run = |block: usize| {
            run_smoother_in_blocks(
                &model,
                &trial,
                &tasks,
                0..nfr,
                &settings,
                block,
                &mut |_, _| {},
            )
            .expect("smoother")
        };
        let whole = fingerprint(&run(nfr));
        assert!(
            whole.1[20..24].iter().any(|(_, g)| g.contains(&2)),
            "the displaced marker is gated"
        );
        for block in [1, 2, 7, block_length(nfr)] {
            let f = fingerprint(&run(block));
            assert!(f.0 == whole.0, "block {block}: numbers differ");
            assert_eq!(f.1, whole.1, "block {block}: iterations or gated markers");
            assert_eq!(f.2, whole.2, "block {block}: warnings");
        }
    }

    #[test]
    fn block_length_is_the_ceiling_of_the_square_root() {
        for (frames, b) in [(1, 1), (2, 2), (4, 2), (5, 3), (151, 13), (100_000, 317)] {
            assert_eq!(block_length(frames), b, "{frames} frames");
        }
        for frames in [9_999_999_999usize, 10_000_000_000, 10_000_000_001] {
            let b = block_length(frames);
            assert!(
                b * b >= frames && (b - 1) * (b - 1) < frames,
                "{frames}: {b}"
            );
        }
    }

    /// A deterministic symmetric 3nf x 3nf matrix with entries in about [-1, 1] (plus `diag`
    /// on the diagonal).
    fn sym(nf: usize, seed: u64, diag: f64) -> DMatrix<f64> {
        let n = 3 * nf;
        let mut state = seed;
        let mut next = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let mut m = DMatrix::zeros(n, n);
        for j in 0..n {
            for i in j..n {
                let v = next();
                m[(i, j)] = v;
                m[(j, i)] = v;
            }
            m[(j, j)] += diag;
        }
        m
    }

    #[test]
    fn symmetric_block_update_equals_full_product() {
        for nf in [1, 2, 5] {
            let n = 3 * nf;
            let p0 = sym(nf, 1, 10.0);
            let z = sym(nf, 2, 0.0).view((0, 0), (nf, nf)).into_owned();
            let c = p0.view((0, 0), (n, nf));
            let cz = c * &z;
            let full = &p0 - &cz * c.transpose();
            let mut p = p0.clone();
            sub_sym_product(&mut p, &cz, &c, nf);
            // 1e-12: the same sums of products of O(10) numbers, in another grouping.
            assert!(
                (&p - &full).amax() < 1e-12,
                "nf {nf}: {}",
                (&p - &full).amax()
            );
        }
    }

    #[test]
    fn block_variances_equal_full_diagonal() {
        for nf in [1, 2, 5] {
            let n = 3 * nf;
            let p = sym(nf, 3, 0.5);
            let l = sym(nf, 4, 0.0) * 0.01;
            let full = &p - &p * &l * &p;
            let mut w = DMatrix::zeros(n, n);
            let v = smoothed_variances(&p, &l, &mut w, nf);
            for i in 0..n {
                // 1e-12: sums of O(n) products of O(1) numbers, grouped differently.
                assert!(
                    (v[i] - full[(i, i)].max(0.0)).abs() < 1e-12,
                    "nf {nf}, i {i}: {} vs {}",
                    v[i],
                    full[(i, i)]
                );
            }
        }
    }
}
