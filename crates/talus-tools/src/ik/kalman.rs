//! Kalman-smoother inverse kinematics (De Groote et al. 2008, thesis 3.4.1): a robust
//! per-frame pass that estimates the noise, a forward iterated extended Kalman filter over the
//! whole marker trial, then a backward pass.
//!
//! * Noise from the data ([`super::noise`]): a first pass solves every frame on its own
//!   (Gauss-Newton with a Student-t marker likelihood, started from the previous frame, a
//!   coordinate the present markers do not determine held where it was); the marker noise is
//!   the median of its residuals (one common figure and one per marker, the larger used), and
//!   each free coordinate's jerk density is the maximum-likelihood value of a one-dimensional
//!   white-jerk model of its per-frame series. Settings given override the estimates
//!   ([`KalmanSettings`]); the values used are in [`NoiseReport`] (`IkOutput::noise`).
//! * State: per free coordinate `[q, qd, qdd]`, stacked as `x = [q (nf); qd (nf); qdd (nf)]`.
//! * Process model: constant acceleration driven by white jerk of spectral density `s_c`: over
//!   a step `dt`, `F = [[1, dt, dt^2/2], [0, 1, dt], [0, 0, 1]]` per coordinate and
//!   `Q = s_c [[dt^5/20, dt^4/8, dt^3/6], [dt^4/8, dt^3/3, dt^2/2], [dt^3/6, dt^2/2, dt]]`
//!   (its smoothed estimate is a quintic smoothing spline's, the derivatives included).
//! * Gaps. A coordinate the present markers do not determine ([`super::observe`]'s rule, in
//!   the per-frame pass) has no measurement; inside the trial the process model bridges it
//!   from both sides (its variance grows through the gap and the smoother pulls it to the
//!   frames after), and the first frame after the gap starts its iterations from the per-frame
//!   solution, which held the coordinate through the gap: the prediction, which may have
//!   spun on through the gap, does not decide which turn the estimate lands on. A gap at the
//!   start or end of the trial (or a coordinate no marker ever determines) is *held*: in those
//!   steps the coordinate's `F` keeps q and zeroes qd and qdd, its q variance grows by
//!   `qd_rms^2 HOLD_TIME dt` (`qd_rms` the RMS speed of its per-frame series, [`HOLD_TIME`]
//!   0.2 s) and qd and qdd restart from their prior variances, so that the estimate stays at
//!   the value of the nearest frame that determines it with a standard deviation that grows
//!   with the distance. In a cyclic trial (walking, running) every such gap is then filled
//!   from the same coordinate one cycle earlier or later, fused with the bridge or hold by
//!   inverse variances, with the prediction's variance measured on gaps of the same length
//!   placed in the trial where the coordinate is seen ([`super::cycle`];
//!   [`KalmanSettings::cycle_fill`]). Either way a warning names the coordinate, the frames
//!   and the largest standard deviation (code `unobservable`).
//! * Measurement: the positions of the present marker tasks, `y_i = x_i(q) + v_i`,
//!   `v_i ~ N(0, sigma_i^2 / (w_i u_i) I3)` with a heavy-tailed likelihood for outliers: the
//!   first two iterations of each frame re-weight each marker by
//!   `u_i = min(1, (nu + 7.815) / (nu + d_i^2))`, `d_i^2 = w_i |r_i|^2 / sigma_i^2` at the
//!   current iterate ([`KalmanSettings::outlier_dof`] `nu` = 4; a Student-t weight with its
//!   plateau at 1 up to the 95 % quantile of the Gaussian `d^2`, 7.815, so that ordinary
//!   noise keeps its full weight). A marker far off gets a small weight (30 mm at 2 mm noise:
//!   0.05), never a lock-out: its weight is computed afresh in every frame, from the iterate,
//!   not from the prediction. Markers with `d^2` above
//!   [`KalmanSettings::outlier_report`] are reported per frame (`gated` in the diagnostics).
//!   Coordinate tasks are measurements `q_c = target` of variance `sigma^2 / w_c` (the
//!   weights of OpenSim's objective as inverse variances); a clamped coordinate that crosses
//!   a bound in the iterations of a frame whose markers determine it gets a measurement at
//!   the bound (standard deviation 1e-4) for the rest of the frame's iterations, and the
//!   smoothed q is projected into the range.
//!   The update is iterated (IEKF, Gauss-Newton on the MAP of one frame) until the change of q
//!   is below `iteration_tolerance`. Because the measurement depends on q only, the update is
//!   done in the nf-dimensional form `K nu = C (I + Lambda A)^-1 J^T R^-1 nu`,
//!   `P+ = P- - C (I + Lambda A)^-1 Lambda C^T` with `A = P-_qq`, `C = P-_{x q}`,
//!   `Lambda = J^T R^-1 J` (no m x m matrix is formed).
//! * Backward pass: the modified Bryson-Frazier recursion (no inversion of the predicted
//!   covariance): `Lambda~_k = H^T S^-1 H + E^T Lambda^_k E` (`E = I - K H`, symmetrised each
//!   step), `Lambda^_k-1 = F^T Lambda~_k F`; means `x_s = x- - P- lambda~`, variances the
//!   diagonal of `P_s = P- - P- Lambda~ P-` (two thirds of an n x n x n product per frame,
//!   using the symmetry of `Lambda~`; the filtered `P+` likewise computes only its blocks on
//!   and below the block diagonal). q, qd and qdd and their standard deviations come out of
//!   the smoother directly.
//! * Memory: the backward pass needs, per frame, the predicted mean and covariance (`3nf x
//!   3nf`) and the update's `Z` and `m`; kept for every frame they grew as frames x n^2 (4.7 GB
//!   for 100 000 frames of gait2354, n = 69). The forward pass instead keeps a checkpoint of its
//!   state (filtered mean and covariance, pose vector: all that a step reads besides the trial
//!   and the per-frame pass) at the start of every block of `B = ceil(sqrt(frames))` frames,
//!   and the steps of the last block. The backward pass goes block by block from the last: it
//!   recomputes the block's forward steps from its checkpoint, then runs the recursion over
//!   them. The recomputation performs the same operations on the same state, so the results
//!   are bit-identical to keeping every step (a unit test compares several block lengths with
//!   one block of all the frames); memory is `O(sqrt(frames) n^2 + frames n)`, and the time
//!   that of about two forward passes plus the backward one and the per-frame pass.
//!
//! The stages: the starting pose (per-frame IK of the first frame), the per-frame pass and
//! the noise (`super::noise`, `SmootherModel`), the forward pass (`Forward`: predict, iterated
//! update, covariance; `Checkpoint`), the backward pass (`Backward`, fed block by block by
//! `run_smoother_in_blocks`), and the output (q, qd, qdd and standard deviations, completed
//! for locked, prescribed and coupled coordinates; marker errors at the smoothed q; warnings).
//! Locked, prescribed and coupled coordinates are handled as in per-frame IK.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use talus_dynamics::{Workspace, point_jacobian_dq_into};
use talus_model::{Model, MotionType};
use talus_trial::{Diagnostics, Markers, Series, TrialError, WarningCode};

use super::frame::{chain_couplers, diagnostics, marker_errors};
use super::noise::PerFrame;
use super::observe::add_normal_equations;
use super::{CoordinateRole, FrameDiagnostics, IkOutput, IkSettings, IkTasks};
use crate::ToolError;

/// Settings of the Kalman smoother. The noise parameters left `None` are estimated from the
/// trial ([`super::noise`]); a value given overrides the estimate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct KalmanSettings {
    /// Marker measurement noise standard deviation at weight 1 (m); `None`: estimated.
    pub marker_noise: Option<f64>,
    /// White-jerk spectral density of every rotational coordinate (rad^2 / s^5); `None`:
    /// estimated per coordinate.
    pub jerk_noise_rotational: Option<f64>,
    /// White-jerk spectral density of every translational coordinate (m^2 / s^5); `None`:
    /// estimated per coordinate.
    pub jerk_noise_translational: Option<f64>,
    /// Largest number of IEKF iterations per frame.
    pub max_iterations: usize,
    /// IEKF stops when the largest change of q is below this (rad or m). The default 1e-4
    /// (0.006 degree, 0.1 mm) is far below the posterior standard deviations (0.2 degree and
    /// more on the KUL benchmark trial, whose RMS error is the same to 1e-4 degree at 1e-4 and
    /// 1e-6); each decade costs about 0.8 iteration a frame.
    pub iteration_tolerance: f64,
    /// Degrees of freedom `nu` of the Student-t likelihood of a marker (module doc); infinity
    /// (`"inf"` in a settings file) gives the Gaussian likelihood (no outlier handling).
    #[serde(with = "crate::serde_f64")]
    pub outlier_dof: f64,
    /// A marker whose squared normalised residual `w |r|^2 / sigma^2` exceeds this is
    /// reported as an outlier (its Student-t weight is then below `(nu + 3) / (nu + this)`,
    /// 0.13 by default). The default 50 (a residual 7 times the marker noise) is far beyond
    /// what Gaussian noise gives (a chi-square with 3 degrees of freedom exceeds it with
    /// probability 1e-10) and above the bursts of soft-tissue motion of a real trial
    /// (subject01 walk1: at 21.1, the 99.99 % quantile, 8 markers were reported in runs of 5 to
    /// 10 frames in a clean trial).
    #[serde(with = "crate::serde_f64")]
    pub outlier_report: f64,
    /// Initial standard deviations of q (rad or m), qd (per s) and qdd (per s^2).
    pub initial_std: [f64; 3],
    /// Fill the gaps of a cyclic trial (walking, running) from the same coordinate one cycle
    /// earlier or later, fused with the motion model's bridge ([`super::cycle`]); `false`
    /// keeps the bridge alone.
    pub cycle_fill: bool,
}

impl Default for KalmanSettings {
    fn default() -> Self {
        Self {
            marker_noise: None,
            jerk_noise_rotational: None,
            jerk_noise_translational: None,
            max_iterations: 10,
            iteration_tolerance: 1e-4,
            outlier_dof: 4.0,
            outlier_report: 50.0,
            initial_std: [0.1, 10.0, 500.0],
            cycle_fill: true,
        }
    }
}

/// The noise parameters a smoother run used, and where each came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NoiseReport {
    /// Marker noise standard deviation at weight 1 (m).
    pub marker_noise: f64,
    /// True if estimated from the trial, false if given.
    pub marker_noise_estimated: bool,
    /// Per marker task, the noise it was given (m, at weight 1): `max(marker_noise, its
    /// own estimate)` when estimated ([`super::noise`]), else `marker_noise`.
    pub markers: Vec<(String, f64)>,
    /// Per free coordinate, in q order.
    pub coordinates: Vec<CoordinateNoise>,
}

/// The process noise of one free coordinate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CoordinateNoise {
    /// Coordinate name.
    pub name: String,
    /// White-jerk spectral density (in `unit`).
    pub jerk_density: f64,
    /// `rad^2/s^5` or `m^2/s^5`.
    pub unit: &'static str,
    /// Where it came from.
    pub source: NoiseSource,
}

/// Where a noise parameter came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum NoiseSource {
    /// Maximum likelihood on the trial ([`super::noise`]).
    Estimated,
    /// The settings.
    Given,
    /// Too few frames determine the coordinate to estimate it: the fallback density
    /// ([`FALLBACK_JERK_ROTATIONAL`], [`FALLBACK_JERK_TRANSLATIONAL`]).
    Fallback,
}

/// Jerk density of a rotational coordinate that cannot be estimated (rad^2 / s^5).
pub const FALLBACK_JERK_ROTATIONAL: f64 = 1e3;
/// Jerk density of a translational coordinate that cannot be estimated (m^2 / s^5).
pub const FALLBACK_JERK_TRANSLATIONAL: f64 = 10.0;

/// In an interior gap a coordinate's jerk density is this many times its estimate (module
/// doc).
pub const GAP_JERK_FACTOR: f64 = 10.0;

/// A held coordinate's variance grows as `qd_rms^2 x HOLD_TIME` per second (module doc).
pub const HOLD_TIME: f64 = 0.2;

/// Standard deviation of the pseudo-observation that keeps a clamped coordinate at the bound
/// it crossed (rad or m).
const CLAMP_SD: f64 = 1e-4;

/// The transition of one step: `dt` and the coordinates held (module doc: `F` keeps a held
/// coordinate's q and zeroes its qd and qdd; every other coordinate follows the
/// constant-acceleration `F`).
#[derive(Clone, Copy)]
struct Transition<'h> {
    dt: f64,
    hold: &'h [bool],
    /// Coordinates in an interior gap in the step's frame (process noise raised by
    /// [`GAP_JERK_FACTOR`]); empty in the backward pass, which does not use `Q`.
    gap: &'h [bool],
}

/// Multiplies the block matrix by F from the left in place: rows of block 0 += dt rows of 1
/// plus dt^2/2 rows of 2; rows of block 1 += dt rows of 2 (held coordinates: rows of blocks 1
/// and 2 zeroed).
fn f_left(p: &mut DMatrix<f64>, nf: usize, tr: Transition) {
    let dt = tr.dt;
    let h = 0.5 * dt * dt;
    let nc = p.ncols();
    for c in 0..nc {
        for r in 0..nf {
            if tr.hold[r] {
                p[(nf + r, c)] = 0.0;
                p[(2 * nf + r, c)] = 0.0;
                continue;
            }
            let v1 = p[(nf + r, c)];
            let v2 = p[(2 * nf + r, c)];
            p[(r, c)] += dt * v1 + h * v2;
            p[(nf + r, c)] += dt * v2;
        }
    }
}

/// `p F^T` in place (column operations, the transpose of [`f_left`]).
fn f_right_t(p: &mut DMatrix<f64>, nf: usize, tr: Transition) {
    let dt = tr.dt;
    let h = 0.5 * dt * dt;
    let nr = p.nrows();
    for r in 0..nf {
        if tr.hold[r] {
            p.column_mut(nf + r).fill(0.0);
            p.column_mut(2 * nf + r).fill(0.0);
            continue;
        }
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
fn ft_vec(v: &mut DVector<f64>, nf: usize, tr: Transition) {
    let dt = tr.dt;
    let h = 0.5 * dt * dt;
    for r in 0..nf {
        if tr.hold[r] {
            v[nf + r] = 0.0;
            v[2 * nf + r] = 0.0;
            continue;
        }
        let v0 = v[r];
        let v1 = v[nf + r];
        v[nf + r] = v1 + dt * v0;
        v[2 * nf + r] += h * v0 + dt * v1;
    }
}

/// `F^T M F` in place: `F^T` on the left is the transpose of the column operation.
fn ft_left(p: &mut DMatrix<f64>, nf: usize, tr: Transition) {
    let dt = tr.dt;
    let h = 0.5 * dt * dt;
    let nc = p.ncols();
    for c in 0..nc {
        for r in 0..nf {
            if tr.hold[r] {
                p[(nf + r, c)] = 0.0;
                p[(2 * nf + r, c)] = 0.0;
                continue;
            }
            let v0 = p[(r, c)];
            let v1 = p[(nf + r, c)];
            p[(nf + r, c)] = v1 + dt * v0;
            p[(2 * nf + r, c)] += h * v0 + dt * v1;
        }
    }
}

fn f_right(p: &mut DMatrix<f64>, nf: usize, tr: Transition) {
    let dt = tr.dt;
    let h = 0.5 * dt * dt;
    let nr = p.nrows();
    for r in 0..nf {
        if tr.hold[r] {
            p.column_mut(nf + r).fill(0.0);
            p.column_mut(2 * nf + r).fill(0.0);
            continue;
        }
        for row in 0..nr {
            let v0 = p[(row, r)];
            let v1 = p[(row, nf + r)];
            p[(row, nf + r)] = v1 + dt * v0;
            p[(row, 2 * nf + r)] += h * v0 + dt * v1;
        }
    }
}

/// Adds the process noise of one step: white jerk of density `s[i]` per coordinate; a held
/// coordinate's q variance grows by `hold_rate[i] dt` and its qd and qdd restart from their
/// prior variances `hold_prior[i]`.
fn add_q(p: &mut DMatrix<f64>, nf: usize, tr: Transition, sm: &SmootherModel) {
    let dt = tr.dt;
    let blk = super::noise::white_jerk_q(dt);
    for i in 0..nf {
        if tr.hold[i] {
            p[(i, i)] += sm.hold_rate[i] * dt;
            p[(nf + i, nf + i)] += sm.hold_prior[i][0];
            p[(2 * nf + i, 2 * nf + i)] += sm.hold_prior[i][1];
            continue;
        }
        let si = if tr.gap.get(i).copied().unwrap_or(false) {
            GAP_JERK_FACTOR * sm.s_jerk[i]
        } else {
            sm.s_jerk[i]
        };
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
/// coordinate, inverse measurement variance per marker task, and what a held coordinate's
/// variance does.
struct SmootherModel {
    /// Free coordinates.
    nf: usize,
    /// State size `3 nf`.
    n: usize,
    /// Marker tasks.
    nm: usize,
    s_jerk: Vec<f64>,
    /// `w_i / sigma^2` per marker task.
    inv_var: Vec<f64>,
    /// `1 / sigma^2`: a coordinate task of weight `w` is an observation of variance
    /// `sigma^2 / w`.
    inv_var0: f64,
    /// Growth of a held coordinate's q variance per second.
    hold_rate: Vec<f64>,
    /// Prior variances of a held coordinate's qd and qdd.
    hold_prior: Vec<[f64; 2]>,
    report: NoiseReport,
}

impl SmootherModel {
    /// The noise of the settings where given, else estimated from the per-frame pass.
    ///
    /// # Errors
    /// [`ToolError::NotPositive`] for a noise setting that is not > 0.
    fn new(
        model: &Model,
        tasks: &IkTasks,
        s: &KalmanSettings,
        pass: &mut PerFrame,
        time: &[f64],
    ) -> Result<Self, ToolError> {
        for (setting, value) in [
            ("marker_noise", s.marker_noise),
            ("jerk_noise_rotational", s.jerk_noise_rotational),
            ("jerk_noise_translational", s.jerk_noise_translational),
        ] {
            if let Some(v) = value
                && (v.is_nan() || v <= 0.0)
            {
                return Err(ToolError::NotPositive { setting, value: v });
            }
        }
        let nf = tasks.free.len();
        let (sigma, per_marker) = match s.marker_noise {
            Some(v) => (v, vec![v; tasks.markers.len()]),
            None => pass.marker_noise(),
        };
        let mut coordinates = Vec::with_capacity(nf);
        let mut s_jerk = Vec::with_capacity(nf);
        let mut hold_rate = Vec::with_capacity(nf);
        let mut hold_prior = Vec::with_capacity(nf);
        let (mut zi, mut ri) = (Vec::new(), Vec::new());
        for (i, &k) in tasks.free.iter().enumerate() {
            let c = &model.coordinates()[k];
            let translational = c.motion_type == MotionType::Translational;
            let given = if translational {
                s.jerk_noise_translational
            } else {
                s.jerk_noise_rotational
            };
            zi.clear();
            ri.clear();
            for f in 0..time.len() {
                zi.push(pass.z[f * nf + i]);
                ri.push(sigma * sigma * pass.zvar[f * nf + i]);
            }
            let ml = super::noise::ml_jerk_density(time, &zi, &ri);
            let (density, source) = match (given, ml) {
                (Some(v), _) => (v, NoiseSource::Given),
                (None, Some((v, _))) => (v, NoiseSource::Estimated),
                (None, None) if translational => {
                    (FALLBACK_JERK_TRANSLATIONAL, NoiseSource::Fallback)
                }
                (None, None) => (FALLBACK_JERK_ROTATIONAL, NoiseSource::Fallback),
            };
            let qd_rms = ml.map_or(s.initial_std[1], |(_, v)| v.max(1e-3));
            s_jerk.push(density);
            hold_rate.push(qd_rms * qd_rms * HOLD_TIME);
            hold_prior.push([qd_rms * qd_rms, s.initial_std[2].powi(2)]);
            coordinates.push(CoordinateNoise {
                name: c.name.clone(),
                jerk_density: density,
                unit: if translational {
                    "m^2/s^5"
                } else {
                    "rad^2/s^5"
                },
                source,
            });
        }
        Ok(Self {
            nf,
            n: 3 * nf,
            nm: tasks.markers.len(),
            s_jerk,
            inv_var: tasks
                .markers
                .iter()
                .zip(&per_marker)
                .map(|(m, si)| m.weight / (si * si))
                .collect(),
            inv_var0: 1.0 / (sigma * sigma),
            hold_rate,
            hold_prior,
            report: NoiseReport {
                marker_noise: sigma,
                marker_noise_estimated: s.marker_noise.is_none(),
                markers: tasks
                    .markers
                    .iter()
                    .zip(per_marker)
                    .map(|(m, v)| (m.name.clone(), v))
                    .collect(),
                coordinates,
            },
        })
    }
}

/// Which coordinates are held at each step (module doc): those unobservable from the first
/// frame up to the step's frame (a leading gap), or from before the step's frame to the last
/// (a trailing gap); an interior gap is bridged by the motion model, not held.
struct Holds {
    /// Per free coordinate, the first frame that determines it (`frames` if none).
    first_seen: Vec<usize>,
    /// Per free coordinate, one past the last frame that determines it (0 if none).
    end_seen: Vec<usize>,
    buf: Vec<bool>,
    gap: Vec<bool>,
}

impl Holds {
    fn new(pass: &PerFrame, frames: usize) -> Self {
        let nf = pass.nf;
        let mut first_seen = vec![frames; nf];
        let mut end_seen = vec![0; nf];
        for f in 0..frames {
            for (i, &u) in pass.unobservable(f).iter().enumerate() {
                if !u {
                    first_seen[i] = first_seen[i].min(f);
                    end_seen[i] = f + 1;
                }
            }
        }
        Self {
            first_seen,
            end_seen,
            buf: vec![false; nf],
            gap: vec![false; nf],
        }
    }

    /// The held coordinates of the prediction into step `k` (k >= 1).
    fn at(&mut self, k: usize) -> &[bool] {
        for (i, h) in self.buf.iter_mut().enumerate() {
            *h = k <= self.first_seen[i] || k >= self.end_seen[i];
        }
        &self.buf
    }

    /// The transition into step `k` of the forward pass: held coordinates, and those in an
    /// interior gap at `k` (unobservable there, not held).
    fn forward(&mut self, k: usize, dt: f64, pass: &PerFrame) -> Transition<'_> {
        if k == 0 {
            return Transition {
                dt,
                hold: &[],
                gap: &[],
            };
        }
        self.at(k);
        for (i, g) in self.gap.iter_mut().enumerate() {
            *g = pass.unobservable(k)[i] && !self.buf[i];
        }
        Transition {
            dt,
            hold: &self.buf,
            gap: &self.gap,
        }
    }

    /// True if coordinate `i` is never determined by the trial's markers.
    fn never_seen(&self, i: usize) -> bool {
        self.end_seen[i] == 0
    }
}

/// Kalman-smoother IK of the frames `range` of `trial` with matched tasks (module doc).
/// `progress(done, total)` counts the per-frame pass, the forward frames then the backward
/// frames (total = 3 x frames; a backward frame includes its recomputed forward step).
/// `settings.frame.initial_q` (checked by the caller) starts the first frame's per-frame IK.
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
    let n = 3 * tasks.free.len();
    let block = block_length(range.len())
        .max(STEP_MEMORY / step_bytes(n))
        .min(range.len());
    run_smoother_in_blocks(model, trial, tasks, range, settings, block, progress)
}

/// Memory for the forward steps the backward pass reads (bytes): as many frames as fit are
/// kept in one block (a trial of 1000 frames of the KUL model, n = 141: all of them), so
/// that only longer trials pay for recomputing blocks.
const STEP_MEMORY: usize = 256 << 20;

/// Bytes of one stored forward step for a state of size `n` (mean, covariance, `Z`, `m`).
fn step_bytes(n: usize) -> usize {
    let nf = n / 3;
    8 * (n + n * n + nf * nf + nf) + 64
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
    let frames: Vec<usize> = range.clone().collect();
    let nfr = frames.len();
    let total = 3 * nfr;
    let mut warnings = tasks.diagnostics.clone();
    tasks.check_trial(trial, range, &mut warnings);
    let mut ws = Workspace::new(model);
    let q_start = starting_pose(model, &mut ws, tasks, trial, frames[0], settings);
    let mut pass = super::noise::per_frame_pass(
        model,
        &mut ws,
        tasks,
        trial,
        &frames,
        &q_start,
        settings.kalman.outlier_dof,
        &mut |k| progress(k, total),
    );
    let time: Vec<f64> = frames.iter().map(|&f| trial.time()[f]).collect();
    let sm = SmootherModel::new(model, tasks, &settings.kalman, &mut pass, &time)?;
    warn_noisy_markers(&sm.report, &mut warnings);
    let mut holds = Holds::new(&pass, nfr);
    let dt_of = |step_i: usize| {
        if step_i == 0 {
            0.0
        } else {
            time[step_i] - time[step_i - 1]
        }
    };
    let mut fwd = Forward::new(model, tasks, &settings.kalman, &sm, &q_start, &pass);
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
        let tr = holds.forward(step_i, dt_of(step_i), &pass);
        let (st, it, g) = fwd.step(&mut ws, trial, fi, step_i, tr, &mut warnings);
        steps.push(st);
        iterations.push(it);
        gated.push(g);
        progress(nfr + step_i + 1, total);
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
                let tr = holds.forward(step_i, dt_of(step_i), &pass);
                let (st, _, _) =
                    fwd.step(&mut ws, trial, frames[step_i], step_i, tr, &mut recomputed);
                steps.push(st);
            }
        }
        for k in (start..end).rev() {
            // The transition from frame k - 1 into frame k, for the recursion to k - 1.
            let hold = if k > 0 {
                holds.at(k).to_vec()
            } else {
                Vec::new()
            };
            bw.step(k, &steps[k - start], &hold);
            progress(2 * nfr + (nfr - k), total);
        }
        first = false;
    }
    let mut sm_out = Smoothed {
        xs: bw.xs,
        var: bw.var,
        iterations,
        gated,
    };
    let filled = if settings.kalman.cycle_fill {
        let rotational: Vec<bool> = tasks
            .free
            .iter()
            .map(|&k| model.coordinates()[k].motion_type != MotionType::Translational)
            .collect();
        let mut est = super::cycle::Estimates {
            nf: sm.nf,
            xs: &mut sm_out.xs,
            var: &mut sm_out.var,
            unobs: &pass.unobs,
        };
        super::cycle::fill_gaps(&mut est, &time, &rotational)
    } else {
        Vec::new()
    };
    let gaps = Gaps {
        pass: &pass,
        holds: &holds,
        filled: &filled,
    };
    warn_unobservable(model, tasks, &time, &gaps, &sm_out, &mut warnings);
    let mut out = assemble(model, &mut ws, tasks, trial, &frames, &sm_out, warnings)?;
    out.noise = Some(sm.report);
    Ok(out)
}

/// Per-frame IK of the first frame (without coordinate tasks) from `initial_q` or the default
/// pose: where the per-frame pass starts.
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
/// once). A step's results depend on the state alone ([`Checkpoint`]) and the per-frame pass:
/// every buffer is written before it is read within a step.
struct Forward<'a> {
    model: &'a Model,
    tasks: &'a IkTasks,
    settings: &'a KalmanSettings,
    sm: &'a SmootherModel,
    pass: &'a PerFrame,
    /// Filtered mean and covariance.
    x: DVector<f64>,
    p: DMatrix<f64>,
    /// Full pose (all coordinates) used for the kinematics.
    q: Vec<f64>,
    jfull: nalgebra::Matrix3xX<f64>,
    /// Jacobian rows of every marker task (3 per marker, free columns; zero outside the
    /// marker's columns).
    jstack: DMatrix<f64>,
    /// Free columns each marker task's Jacobian can be non-zero in.
    cols: Vec<Vec<usize>>,
    nuw: DVector<f64>,
    wrow: DVector<f64>,
    lam: DMatrix<f64>,
    resid_it: Vec<[f64; 3]>,
    /// Student-t weight of each marker at the last iterate.
    robust: Vec<f64>,
    /// Free index of each coordinate task's coordinate.
    task_free: Vec<Option<usize>>,
}

/// The state of the forward pass between two steps, all that a step reads besides the
/// trial and the per-frame pass: filtered mean and covariance, and the pose vector (its
/// coordinates that are neither free nor completed keep their starting values).
struct Checkpoint {
    x: DVector<f64>,
    p: DMatrix<f64>,
    q: Vec<f64>,
}

impl<'a> Forward<'a> {
    fn new(
        model: &'a Model,
        tasks: &'a IkTasks,
        settings: &'a KalmanSettings,
        sm: &'a SmootherModel,
        q_start: &[f64],
        pass: &'a PerFrame,
    ) -> Self {
        let (nf, n, nm) = (sm.nf, sm.n, sm.nm);
        let mut x = DVector::zeros(n);
        let mut p = DMatrix::zeros(n, n);
        let unobs0 = pass.unobservable(0);
        for (i, &k) in tasks.free.iter().enumerate() {
            x[i] = if unobs0[i] { q_start[k] } else { pass.z(0)[i] };
            for b in 0..3 {
                p[(b * nf + i, b * nf + i)] = settings.initial_std[b].powi(2);
            }
            if unobs0[i] {
                // Nothing known at the start: a diffuse prior, so that a leading gap takes
                // the value of the first frame that determines the coordinate.
                p[(i, i)] = UNSEEN_VARIANCE;
            }
        }
        Self {
            model,
            tasks,
            settings,
            sm,
            pass,
            x,
            p,
            q: q_start.to_vec(),
            jfull: nalgebra::Matrix3xX::<f64>::zeros(model.nq()),
            jstack: DMatrix::<f64>::zeros(3 * nm, nf),
            cols: super::observe::marker_columns(model, tasks),
            nuw: DVector::<f64>::zeros(3 * nm),
            wrow: DVector::<f64>::zeros(3 * nm),
            lam: DMatrix::<f64>::zeros(nf, nf),
            resid_it: vec![[0.0; 3]; nm],
            robust: vec![1.0; nm],
            task_free: super::observe::task_columns(tasks),
        }
    }

    /// The state before the next step.
    fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            x: self.x.clone(),
            p: self.p.clone(),
            q: self.q.clone(),
        }
    }

    /// Returns to a state saved by [`Forward::checkpoint`].
    fn restore(&mut self, c: &Checkpoint) {
        self.x.copy_from(&c.x);
        self.p.copy_from(&c.p);
        self.q.copy_from_slice(&c.q);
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

    /// One frame `fi` (forward step `step_i`, transition `tr` from the previous one):
    /// predict, iterated update from the per-frame solution, filtered covariance. Returns what
    /// the backward pass needs, the IEKF iterations and the markers reported as outliers.
    fn step(
        &mut self,
        ws: &mut Workspace,
        trial: &Markers,
        fi: usize,
        step_i: usize,
        tr: Transition,
        warnings: &mut Diagnostics,
    ) -> (Step, usize, Vec<usize>) {
        let (nf, n) = (self.sm.nf, self.sm.n);
        let t = trial.time()[fi];
        if step_i > 0 {
            self.predict(tr);
        }
        if step_i > 0 {
            self.reenter(step_i);
        }
        let x_pred = self.x.clone();
        let p_pred = self.p.clone();
        let obs = self.tasks.observations(trial, fi);
        let present: Vec<bool> = obs
            .iter()
            .map(|o| o.iter().all(|v| v.is_finite()))
            .collect();
        if !present.iter().any(|&b| b) {
            warnings.warn(
                WarningCode::MarkerMissing,
                None,
                Some(step_i),
                "no marker present; the estimate comes from the process model and the neighbouring frames",
            );
        }
        // The iterations start from the prediction, except for a coordinate that the previous
        // frame did not determine: after a gap the prediction may be far off, or a full turn
        // away, and the per-frame solution (which held it through the gap) decides the turn.
        let mut q0: DVector<f64> = x_pred.rows(0, nf).into_owned();
        let now = self.pass.unobservable(step_i);
        let before = self.pass.unobservable(step_i.saturating_sub(1));
        for (i, &z) in self.pass.z(step_i).iter().enumerate() {
            if !now[i] && (before[i] || step_i == 0) && z.is_finite() {
                q0[i] = z;
            }
        }
        let targets = self.tasks.coordinate_targets(self.model, fi);
        let (z, mvec, iterations) = self.update(
            ws,
            &x_pred,
            &p_pred,
            &obs,
            &present,
            &targets,
            q0,
            (t, step_i),
        );
        let outliers = (0..self.sm.nm)
            .filter(|&i| present[i] && self.normalised_residual(i) > self.settings.outlier_report)
            .collect();
        // Symmetrise Z, P+ = P- - C Z C^T. P+ is symmetric: only the 6 nf x nf blocks on and
        // below the block diagonal are computed, the 3 above are mirrored.
        let zs = (&z + z.transpose()) * 0.5;
        {
            // `self.p` still holds the prediction (the update changes only the mean).
            let c = p_pred.view((0, 0), (n, nf));
            let cz = c * &zs;
            sub_sym_product(&mut self.p, &cz, &c, nf);
        }
        let step = Step {
            x_pred,
            p_pred,
            z: zs,
            m: mvec,
            dt: tr.dt,
        };
        (step, iterations, outliers)
    }

    /// The prediction of a coordinate that markers determine again at step `k` after a gap
    /// (unobservable at `k - 1`): an angle is moved by whole turns to the turn nearest the
    /// per-frame solution `z`, and where it is still more than 3 SD from `z` (the bridge
    /// spun on, or left with the entry velocity) the coordinate restarts at `z`: q variance
    /// `P_qq + (q- - z)^2`, qd and qdd zero with the prior variances of a held coordinate,
    /// no covariance with the rest (a larger process noise into this step; the backward pass
    /// reads this prediction as it reads any other). Without it the returning markers sit
    /// far out in the Student-t tail, are down-weighted as outliers, and the estimate stays
    /// off (seen on a Rajagopal-model trial: an ankle a turn away after a 0.3 s gap of the
    /// tibia and calcaneus, then swinging between its range limits).
    fn reenter(&mut self, k: usize) {
        let (nf, n) = (self.sm.nf, self.sm.n);
        let (now, before) = (self.pass.unobservable(k), self.pass.unobservable(k - 1));
        for (i, &z) in self.pass.z(k).iter().enumerate() {
            if now[i] || !before[i] || !z.is_finite() {
                continue;
            }
            let kq = self.tasks.free[i];
            if self.model.coordinates()[kq].motion_type != MotionType::Translational {
                let turn = 2.0 * std::f64::consts::PI;
                self.x[i] -= turn * ((self.x[i] - z) / turn).round();
            }
            let d = self.x[i] - z;
            if d * d <= 9.0 * self.p[(i, i)] {
                continue;
            }
            let q_var = self.p[(i, i)] + d * d;
            for b in 0..3 {
                let r = b * nf + i;
                for c in 0..n {
                    self.p[(r, c)] = 0.0;
                    self.p[(c, r)] = 0.0;
                }
            }
            self.x[i] = z;
            self.x[nf + i] = 0.0;
            self.x[2 * nf + i] = 0.0;
            self.p[(i, i)] = q_var;
            self.p[(nf + i, nf + i)] = self.sm.hold_prior[i][0];
            self.p[(2 * nf + i, 2 * nf + i)] = self.sm.hold_prior[i][1];
        }
    }

    /// `w |r|^2 / sigma^2` of marker `i` at the last iterate.
    fn normalised_residual(&self, i: usize) -> f64 {
        let r = self.resid_it[i];
        self.sm.inv_var[i] * (r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    }

    /// The prediction over `tr`: `x = F x`, `P = F P F^T + Q`.
    fn predict(&mut self, tr: Transition) {
        let nf = self.sm.nf;
        let dt = tr.dt;
        let h = 0.5 * dt * dt;
        for i in 0..nf {
            if tr.hold[i] {
                self.x[nf + i] = 0.0;
                self.x[2 * nf + i] = 0.0;
                continue;
            }
            let (v, a) = (self.x[nf + i], self.x[2 * nf + i]);
            self.x[i] += dt * v + h * a;
            self.x[nf + i] += dt * a;
        }
        f_left(&mut self.p, nf, tr);
        f_right_t(&mut self.p, nf, tr);
        add_q(&mut self.p, nf, tr, self.sm);
    }

    /// Jacobian rows, residuals and Student-t weights of the present markers at the pose of
    /// `ws` (module doc).
    /// The weights are recomputed only when `reweight` (the first [`REWEIGHT_ITERATIONS`]
    /// iterations of a frame); later iterations keep them, so that Gauss-Newton converges at
    /// its own rate instead of the slower one of the weights' feedback.
    fn linearise(
        &mut self,
        ws: &Workspace,
        obs: &[talus_model::Vec3],
        present: &[bool],
        reweight: bool,
    ) {
        let nu = self.settings.outlier_dof;
        for (i, m) in self.tasks.markers.iter().enumerate() {
            if !present[i] {
                self.robust[i] = 0.0;
                continue;
            }
            point_jacobian_dq_into(self.model, ws, m.body, &m.location, &mut self.jfull);
            chain_couplers(self.model, self.tasks, &self.q, &mut self.jfull);
            for &c in &self.cols[i] {
                let k = self.tasks.free[c];
                for a in 0..3 {
                    self.jstack[(3 * i + a, c)] = self.jfull[(a, k)];
                }
            }
            let e = obs[i] - ws.point_position(m.body, &m.location);
            self.resid_it[i] = [e.x, e.y, e.z];
            if reweight {
                self.robust[i] = if nu.is_finite() {
                    super::noise::robust_weight(nu, self.normalised_residual(i))
                } else {
                    1.0
                };
            }
        }
    }

    /// The iterated update (IEKF) from the prediction, linearised first at `q0`; sets the
    /// filtered mean and returns `Z = (I + Lambda A)^-1 Lambda` at the last linearisation,
    /// `m` and the iterations done. Each iteration re-linearises and re-weights the markers
    /// (Student-t, module doc), adds the coordinate tasks and, for a clamped coordinate that
    /// the frame's markers determine and that has crossed a bound in this frame, an
    /// observation at the bound (not in a gap: the bound says where the coordinate is not,
    /// not where it is, and as an observation it would pin an unseen coordinate there).
    #[allow(clippy::too_many_arguments)]
    fn update(
        &mut self,
        ws: &mut Workspace,
        x_pred: &DVector<f64>,
        p_pred: &DMatrix<f64>,
        obs: &[talus_model::Vec3],
        present: &[bool],
        targets: &[f64],
        q0: DVector<f64>,
        (t, step): (f64, usize),
    ) -> (DMatrix<f64>, DVector<f64>, usize) {
        let (nf, n) = (self.sm.nf, self.sm.n);
        let a_qq = p_pred.view((0, 0), (nf, nf));
        let observed: Vec<bool> = self.pass.unobservable(step).iter().map(|u| !u).collect();
        let mut qi = q0;
        let mut last_lu = None;
        let mut mvec = DVector::zeros(nf);
        let mut iterations = 0;
        let mut at_bound: Vec<Option<f64>> = vec![None; nf];
        for it in 0..self.settings.max_iterations.max(1) {
            iterations = it + 1;
            let qv = qi.clone();
            self.pose_at(ws, &qv, t);
            self.linearise(ws, obs, present, it < REWEIGHT_ITERATIONS);
            let dq: DVector<f64> = x_pred.rows(0, nf) - &qi;
            self.weighted_rows(present);
            // nu_s -= W J dq over each marker's columns; Lambda = (W J)^T (W J) and
            // b = (W J)^T nu_s likewise (the Jacobian is zero outside them).
            for (i, ci) in self.cols.iter().enumerate() {
                let w = self.wrow[3 * i];
                if w == 0.0 {
                    continue;
                }
                for a in 0..3 {
                    let jd: f64 = ci
                        .iter()
                        .map(|&c| self.jstack[(3 * i + a, c)] * dq[c])
                        .sum();
                    self.nuw[3 * i + a] -= w * jd;
                }
            }
            self.lam.fill(0.0);
            let mut b = DVector::zeros(nf);
            add_normal_equations(
                &mut self.lam,
                &mut b,
                &self.jstack,
                self.wrow.as_slice(),
                self.nuw.as_slice(),
                &self.cols,
            );
            self.add_linear_observations(&mut b, x_pred, targets, &at_bound);
            let ila = DMatrix::<f64>::identity(nf, nf) + &self.lam * a_qq;
            let lu = ila.lu();
            let mv = lu.solve(&b).unwrap_or_else(|| DVector::zeros(nf));
            // x+ = x- + C m, C = P-[:, q]
            let c = p_pred.view((0, 0), (n, nf));
            let x_new = x_pred + c * &mv;
            let q_new: DVector<f64> = x_new.rows(0, nf).into_owned();
            let mut crossed = false;
            for (i, ab) in at_bound.iter_mut().enumerate() {
                let [lo, hi] = self.tasks.bounds[i];
                if ab.is_none() && observed[i] && (q_new[i] < lo || q_new[i] > hi) {
                    *ab = Some(q_new[i].clamp(lo, hi));
                    crossed = true;
                }
            }
            let change = (&q_new - &qi).amax();
            qi = q_new;
            self.x = x_new;
            last_lu = Some(lu);
            mvec = mv;
            if change <= self.settings.iteration_tolerance && !crossed {
                break;
            }
        }
        // Z = (I + Lambda A)^-1 Lambda at the last linearisation (only needed once).
        let z = last_lu
            .and_then(|lu| lu.solve(&self.lam))
            .unwrap_or_else(|| DMatrix::zeros(nf, nf));
        (z, mvec, iterations)
    }

    /// Adds to `lam` and `b` the observations that are linear in q: each coordinate task
    /// (`q_c = target`, variance `sigma^2 / w_c`) and each bound a clamped coordinate crossed
    /// (`q_c = bound`, standard deviation [`CLAMP_SD`]). For an observation `q_c = y` of
    /// information `a`: `Lambda_cc += a`, `b_c += a (y - x-_c)`.
    fn add_linear_observations(
        &mut self,
        b: &mut DVector<f64>,
        x_pred: &DVector<f64>,
        targets: &[f64],
        at_bound: &[Option<f64>],
    ) {
        super::observe::add_coordinate_tasks(
            &mut self.lam,
            b,
            self.tasks,
            &self.task_free,
            targets,
            self.sm.inv_var0,
            |i| x_pred[i],
        );
        for (i, bound) in at_bound.iter().enumerate() {
            if let Some(y) = *bound {
                let a = 1.0 / (CLAMP_SD * CLAMP_SD);
                self.lam[(i, i)] += a;
                b[i] += a * (y - x_pred[i]);
            }
        }
    }

    /// Weighted rows `sqrt(u w / sigma^2)` (into `wrow`) and weighted innovations
    /// `nu = y - h(q_i)` of the present markers (others zero), from [`Forward::linearise`].
    fn weighted_rows(&mut self, present: &[bool]) {
        for i in 0..self.sm.nm {
            let w = if present[i] {
                (self.sm.inv_var[i] * self.robust[i]).sqrt()
            } else {
                0.0
            };
            for a in 0..3 {
                self.wrow[3 * i + a] = w;
                self.nuw[3 * i + a] = if present[i] {
                    w * self.resid_it[i][a]
                } else {
                    0.0
                };
            }
        }
    }
}

/// Iterations of a frame in which the markers' Student-t weights are recomputed (then held):
/// on the KUL benchmark trial holding them from the third iteration on changes the RMS error
/// by 0.001 degree (0.365 degree), and recomputing them every iteration took 6.5 iterations a
/// frame instead of 4.3 (at a tolerance of 1e-5).
const REWEIGHT_ITERATIONS: usize = 2;

/// Prior variance of q of a coordinate the first frame does not determine (rad^2 or m^2).
const UNSEEN_VARIANCE: f64 = 1.0;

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

    /// Frame `k` from its forward step `st` (frames `k + 1..` done); `hold`: the coordinates
    /// held in the transition from frame `k - 1` into `k`.
    fn step(&mut self, k: usize, st: &Step, hold: &[bool]) {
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
            let tr = Transition {
                dt: st.dt,
                hold,
                gap: &[],
            };
            ft_left(&mut lt, nf, tr);
            f_right(&mut lt, nf, tr);
            self.lam_hat = lt;
            ft_vec(&mut ltv, nf, tr);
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
    /// Markers reported as outliers (normalised residual above `outlier_report`).
    gated: Vec<Vec<usize>>,
}

/// A marker reported as an outlier in this many consecutive frames or more is warned about
/// once for the run: the marker has probably moved on the skin or been swapped (its weight is
/// small, so the estimate follows the other markers).
pub const LOST_MARKER_FRAMES: usize = 10;

/// Warns (code `rejected`, subject the marker) for every run of at least
/// [`LOST_MARKER_FRAMES`] consecutive frames in which a marker was reported as an outlier.
fn warn_long_rejections(tasks: &IkTasks, time: &[f64], sm: &Smoothed, warnings: &mut Diagnostics) {
    let nfr = sm.gated.len().min(time.len());
    for (i, task) in tasks.markers.iter().enumerate() {
        for (first, end) in runs(nfr, |k| sm.gated[k].contains(&i)) {
            let run = end - first;
            if run >= LOST_MARKER_FRAMES {
                warnings.warn(
                    WarningCode::Rejected,
                    Some(&task.name),
                    Some(first),
                    format!(
                        "marker '{}' was an outlier in {run} consecutive frames (t = {} to {} s) and was down-weighted there: it may have moved on the skin, been swapped or mislabelled; check the marker",
                        task.name,
                        time[first],
                        time[end - 1]
                    ),
                );
            }
        }
    }
}

/// A marker whose own noise estimate exceeds the common one by this factor is warned about.
pub const NOISY_MARKER_FACTOR: f64 = 3.0;

/// Warns (code `other`, subject the marker) about every marker whose noise, estimated from
/// its own residuals, is above [`NOISY_MARKER_FACTOR`] times the common marker noise: the
/// model fits it much worse than the others all through the trial, so the smoother counts it
/// as a noisy marker (its weight divided by the square of the ratio).
fn warn_noisy_markers(report: &NoiseReport, warnings: &mut Diagnostics) {
    if !report.marker_noise_estimated {
        return;
    }
    let sigma = report.marker_noise;
    for (name, si) in &report.markers {
        let ratio = si / sigma;
        if ratio > NOISY_MARKER_FACTOR {
            warnings.warn(
                WarningCode::Other,
                Some(name),
                None,
                format!(
                    "marker '{name}' fits the model much worse than the others through the trial (its noise {:.1} mm, the markers' {:.1} mm): counted as a noisy marker, its weight divided by {:.0}; check its placement and label, or whether it moved",
                    si * 1e3,
                    sigma * 1e3,
                    ratio * ratio
                ),
            );
        }
    }
}

/// The runs `[first, end)` of consecutive frames among `0..n` where `flag` holds.
fn runs(n: usize, flag: impl Fn(usize) -> bool) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut k = 0;
    while k < n {
        if !flag(k) {
            k += 1;
            continue;
        }
        let first = k;
        while k < n && flag(k) {
            k += 1;
        }
        out.push((first, k));
    }
    out
}

/// Warns (code `unobservable`, subject the coordinate) once per run of frames in which the
/// present markers do not determine a free coordinate, saying how the smoother filled it and
/// its largest standard deviation there.
/// Where the coordinates were unobservable and what filled them.
struct Gaps<'a> {
    pass: &'a PerFrame,
    holds: &'a Holds,
    filled: &'a [super::cycle::Filled],
}

fn warn_unobservable(
    model: &Model,
    tasks: &IkTasks,
    time: &[f64],
    gaps: &Gaps,
    sm: &Smoothed,
    warnings: &mut Diagnostics,
) {
    let (pass, holds) = (gaps.pass, gaps.holds);
    let nfr = time.len();
    for (i, &k) in tasks.free.iter().enumerate() {
        let c = &model.coordinates()[k];
        let (scale, unit) = if c.motion_type == MotionType::Translational {
            (1e3, "mm")
        } else {
            (180.0 / std::f64::consts::PI, "deg")
        };
        if holds.never_seen(i) {
            warnings.warn(
                WarningCode::Unobservable,
                Some(&c.name),
                None,
                format!(
                    "coordinate '{}' is determined by no marker in any frame: held at its starting value",
                    c.name
                ),
            );
            continue;
        }
        for (first, end) in runs(nfr, |f| pass.unobservable(f)[i]) {
            let sd = (first..end)
                .map(|f| sm.var[f][i].sqrt())
                .fold(0.0_f64, f64::max);
            let cyclic = gaps
                .filled
                .iter()
                .find(|g| g.first == first && g.end == end && g.coordinates.contains(&i));
            let how = if let Some(g) = cyclic {
                let lags: Vec<String> = g.lags_s.iter().map(|l| format!("{l:+.3}")).collect();
                format!(
                    "filled from the same coordinate in the trial's other cycles (donors {} s away; uncertainty from {} trial gaps of the same length) fused with the motion model's estimate",
                    lags.join(", "),
                    g.validations
                )
            } else if first == 0 {
                format!("held at its value of frame {end}, where markers first determine it")
            } else if end == nfr {
                format!(
                    "held at its value of frame {}, the last that determines it",
                    first - 1
                )
            } else {
                "bridged by the motion model from the frames on both sides".to_string()
            };
            warnings.warn(
                WarningCode::Unobservable,
                Some(&c.name),
                Some(first),
                format!(
                    "coordinate '{}' is determined by no marker present in frames {first}-{} (t = {} to {} s): {how}; its standard deviation there reaches {:.3} {unit}",
                    c.name,
                    end - 1,
                    time[first],
                    time[end - 1],
                    sd * scale
                ),
            );
        }
    }
}

/// The output: every coordinate's q, qd, qdd and standard deviations (locked, prescribed and
/// coupled ones completed; a clamped coordinate projected into its range), marker errors and
/// objective at the smoothed q, outlier warnings.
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
    for (k, &fi) in frames.iter().enumerate() {
        let t = trial.time()[fi];
        let xs = &sm.xs[k];
        let var = &sm.var[k];
        let mut qv = vec![0.0; nq];
        let mut qdv = vec![0.0; nq];
        let mut qddv = vec![0.0; nq];
        let mut sd = [vec![0.0; nq], vec![0.0; nq], vec![0.0; nq]];
        for (i, &kq) in tasks.free.iter().enumerate() {
            qdv[kq] = xs[nf + i];
            qddv[kq] = xs[2 * nf + i];
            for b in 0..3 {
                sd[b][kq] = var[b * nf + i].sqrt();
            }
            // A clamped coordinate is kept in its range by observations at the bound in the
            // forward pass; the backward pass can still carry it a little beyond: projected.
            let [lo, hi] = tasks.bounds[i];
            qv[kq] = xs[i].clamp(lo, hi);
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
                    "marker(s) down-weighted as outliers (normalised residual above outlier_report): {}",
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

    /// Every number of an output as bits, the iterations and reported outliers per frame, and
    /// the warning lines.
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
    /// on the 8-DOF right foot) has a marker 5 cm off for 4 frames (reported as an outlier),
    /// one drifting by 3 mm per frame, a 15-frame gap of another and a frame without markers.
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
            "the displaced marker is reported as an outlier"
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
