//! The smoother's first pass over the trial: a robust per-frame solution of every frame, and
//! from it the noise parameters of the smoother, estimated from the data.
//!
//! # The per-frame pass
//! Frame by frame, Gauss-Newton on OpenSim's IK objective (marker tasks of weight `w_i` and
//! coordinate tasks of weight `w_c`, [`super`]), started from the previous frame's solution
//! (the first frame from the per-frame IK of [`super::frame`]), with a Student-t likelihood for
//! the markers: iteratively reweighted least squares with weights
//! `u_i = min(1, (nu + 7.815) / (nu + |r_i|^2 / s^2))` (`nu` =
//! [`super::KalmanSettings::outlier_dof`], 4; [`robust_weight`]: capped at 1, so that a marker
//! that fits better than usual does not count as more precise than the noise says, up to the
//! 95 % quantile of a chi-square with 3 degrees of freedom, so that ordinary noise keeps its
//! full weight),
//! `s` the frame's robust scale `median_i |r_i| / 1.538` (the median of a chi-square with 3
//! degrees of freedom is 2.366 = 1.538^2). The normal equations carry a ridge of `1e-9 x`
//! their largest diagonal entry, so that a coordinate the present markers do not determine
//! keeps the value it had (it is *held*: no extrapolation); clamped coordinates are projected
//! into their range. Per frame it yields the solution `z`, the diagonal of `L^-1`
//! (`L = sum u_i w_i J_i^T J_i + sum w_c e_c e_c^T`: the solution's covariance per unit marker
//! variance) and which free coordinates are unobservable ([`super::observe`]'s rule on `L`
//! divided by the mean weight of the present markers).
//!
//! # The marker noise
//! `sigma^2` (the variance of a marker coordinate at weight 1) from the residuals at the
//! solutions: `median(w_i |r_i|^2 / (1 - p / 3m)) / 2.366` over every present marker of every
//! frame (`m` markers present, `p` coordinates determined: `1 - p / 3m` is the mean leverage
//! correction of a least-squares residual), floored at 0.1 mm. The median makes it blind to
//! outliers (fewer than half the samples). Each marker also gets its own `sigma_i`, the same
//! median over its own samples, and is given `max(sigma, sigma_i)`: a marker the model fits
//! worse than the others all through the trial (soft tissue, a marker on a segment the model
//! makes rigid, a misplaced marker) is then a noisier marker, not an outlier in every frame,
//! and counts less; a better one is not trusted beyond the common noise.
//!
//! # The process noise
//! Per free coordinate, the white-jerk spectral density `s_c` of the smoother's motion model,
//! by maximum likelihood on that coordinate alone: the series `z` with its variances
//! `sigma^2 [L^-1]_cc` (frames where the coordinate is unobservable, or its standard
//! deviation above 0.5, left out) is treated as the measurement of a one-dimensional
//! constant-acceleration model driven by white jerk (the smoother's model, [`super::kalman`]),
//! and `log10 s_c` maximises the likelihood of the innovations of that model's Kalman filter
//! (the prediction-error decomposition; the first three measurements, which only initialise
//! the state, are left out; an innovation beyond 4 of its standard deviations counts
//! `ln S + 16` and does not update the state, so that a stray per-frame solution cannot inflate
//! `s_c`): a grid of decades from 1e-3 to 1e9 refined by golden-section search over the two
//! decades around its best point to 0.01 decade. This treats each coordinate's per-frame errors as independent of the others' (the
//! off-diagonal terms of `L^-1` are ignored); it costs about 26 one-dimensional filter passes
//! per coordinate, far less than the smoother itself.

use nalgebra::{DMatrix, DVector};
use talus_dynamics::{Workspace, point_jacobian_dq_into};
use talus_model::{Model, Vec3};
use talus_trial::Markers;

use super::IkTasks;
use super::frame::chain_couplers;
use super::observe::{add_coordinate_tasks, add_normal_equations, marker_columns, task_columns};

/// The 95 % quantile of a chi-square variable with 3 degrees of freedom.
const CHI2_3_Q95: f64 = 7.815;

/// The weight of a marker whose squared normalised residual is `d2`, for a Student-t
/// likelihood of `nu` degrees of freedom whose weights are capped at 1 up to the 95 %
/// quantile of the Gaussian case: `min(1, (nu + 7.815) / (nu + d2))` (module doc); 1 for an
/// infinite `nu`.
pub(crate) fn robust_weight(nu: f64, d2: f64) -> f64 {
    if nu.is_finite() {
        ((nu + CHI2_3_Q95) / (nu + d2)).min(1.0)
    } else {
        1.0
    }
}

/// Median of a chi-square variable with 3 degrees of freedom.
const CHI2_3_MEDIAN: f64 = 2.365_973_884;

/// Largest number of Gauss-Newton iterations per frame of the per-frame pass, and the step
/// (rad or m) below which it stops: each frame starts from the previous one's solution, a
/// step or two away; 1e-5 rad is far below the per-frame noise (0.1 degree and more).
const GN_ITERATIONS: usize = 2;
const GN_TOLERANCE: f64 = 1e-5;

/// Lowest estimated marker noise (m): 0.1 mm.
pub const MARKER_NOISE_FLOOR: f64 = 1e-4;

/// Per-frame standard deviation (rad or m, at the estimated marker noise) above which a
/// per-frame solution is not used to estimate a coordinate's process noise.
const PSEUDO_SD_LIMIT: f64 = 0.5;

/// What the per-frame pass found: per frame (row-major, `nf` per frame) the solution, its
/// variances per unit marker variance and the unobservable flags; per marker task the
/// normalised squared residuals for the marker-noise medians.
pub(crate) struct PerFrame {
    pub nf: usize,
    pub z: Vec<f64>,
    pub zvar: Vec<f64>,
    pub unobs: Vec<bool>,
    sq: Vec<Vec<f64>>,
}

impl PerFrame {
    /// The solution at pass frame `k` (nf values).
    pub fn z(&self, k: usize) -> &[f64] {
        &self.z[k * self.nf..(k + 1) * self.nf]
    }

    /// Unobservable flags at pass frame `k`.
    pub fn unobservable(&self, k: usize) -> &[bool] {
        &self.unobs[k * self.nf..(k + 1) * self.nf]
    }

    /// The marker noise of the module doc (m): the common `sigma` and each marker task's
    /// `max(sigma, sigma_i)` (`sigma` for a marker never present).
    pub fn marker_noise(&mut self) -> (f64, Vec<f64>) {
        let from_median = |v: &mut Vec<f64>| {
            if v.is_empty() {
                None
            } else {
                Some((median(v) / CHI2_3_MEDIAN).sqrt().max(MARKER_NOISE_FLOOR))
            }
        };
        let mut all: Vec<f64> = self.sq.iter().flatten().copied().collect();
        let sigma = from_median(&mut all).unwrap_or(MARKER_NOISE_FLOOR);
        let per = self
            .sq
            .iter_mut()
            .map(|v| from_median(v).map_or(sigma, |s| s.max(sigma)))
            .collect();
        (sigma, per)
    }
}

/// Buffers of the per-frame Gauss-Newton solve (allocated once).
struct Solver<'a> {
    model: &'a Model,
    tasks: &'a IkTasks,
    nu: f64,
    jfull: nalgebra::Matrix3xX<f64>,
    /// Jacobian rows of the markers (3 per marker task; zero outside `cols`).
    jw: DMatrix<f64>,
    wrow: Vec<f64>,
    rw: DVector<f64>,
    cols: Vec<Vec<usize>>,
    resid: Vec<[f64; 3]>,
    norms: Vec<f64>,
    buf: Vec<f64>,
    /// Free index of each coordinate task's coordinate.
    task_free: Vec<Option<usize>>,
}

/// Median of `v` (reordered; the upper middle of an even count); 0 for none.
fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mid = v.len() / 2;
    *v.select_nth_unstable_by(mid, f64::total_cmp).1
}

impl<'a> Solver<'a> {
    fn new(model: &'a Model, tasks: &'a IkTasks, nu: f64) -> Self {
        let (nf, nm) = (tasks.free.len(), tasks.markers.len());
        Self {
            model,
            tasks,
            nu,
            jfull: nalgebra::Matrix3xX::zeros(model.nq()),
            jw: DMatrix::zeros(3 * nm, nf),
            wrow: vec![0.0; 3 * nm],
            rw: DVector::zeros(3 * nm),
            cols: marker_columns(model, tasks),
            resid: vec![[0.0; 3]; nm],
            norms: Vec::with_capacity(nm),
            buf: Vec::with_capacity(nm),
            task_free: task_columns(tasks),
        }
    }

    /// Residuals and Jacobian rows (free columns) of the present markers at `q` (positions
    /// updated here).
    fn linearise(&mut self, ws: &mut Workspace, obs: &[Vec3], present: &[bool], q: &[f64]) {
        self.residuals(ws, obs, present, q, true);
    }

    /// Residuals (and, with `jacobian`, Jacobian rows) of the present markers at `q`.
    fn residuals(
        &mut self,
        ws: &mut Workspace,
        obs: &[Vec3],
        present: &[bool],
        q: &[f64],
        jacobian: bool,
    ) {
        ws.update_positions(self.model, q);
        self.norms.clear();
        for (i, m) in self.tasks.markers.iter().enumerate() {
            if !present[i] {
                continue;
            }
            let e = obs[i] - ws.point_position(m.body, &m.location);
            self.resid[i] = [e.x, e.y, e.z];
            self.norms.push(e.norm());
            if !jacobian {
                continue;
            }
            point_jacobian_dq_into(self.model, ws, m.body, &m.location, &mut self.jfull);
            chain_couplers(self.model, self.tasks, q, &mut self.jfull);
            for &c in &self.cols[i] {
                let k = self.tasks.free[c];
                for a in 0..3 {
                    self.jw[(3 * i + a, c)] = self.jfull[(a, k)];
                }
            }
        }
    }

    /// The robust weight of each present marker from its residual (module doc).
    fn weights(&mut self, present: &[bool], u: &mut [f64]) {
        self.buf.clear();
        self.buf.extend_from_slice(&self.norms);
        let s = (median(&mut self.buf) / CHI2_3_MEDIAN.sqrt()).max(1e-6);
        for (i, ui) in u.iter_mut().enumerate() {
            *ui = if present[i] {
                let r = self.resid[i];
                let d2 = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]) / (s * s);
                robust_weight(self.nu, d2)
            } else {
                0.0
            };
        }
    }

    /// The normal equations `L dq = g` at the present linearisation with weights `u`.
    fn normal_equations(
        &mut self,
        present: &[bool],
        u: &[f64],
        targets: &[f64],
        q: &[f64],
    ) -> (DMatrix<f64>, DVector<f64>) {
        let nf = self.tasks.free.len();
        for (i, m) in self.tasks.markers.iter().enumerate() {
            let w = if present[i] {
                (m.weight * u[i]).sqrt()
            } else {
                0.0
            };
            for a in 0..3 {
                self.wrow[3 * i + a] = w;
                self.rw[3 * i + a] = if present[i] {
                    w * self.resid[i][a]
                } else {
                    0.0
                };
            }
        }
        let mut l = DMatrix::zeros(nf, nf);
        let mut g = DVector::zeros(nf);
        add_normal_equations(
            &mut l,
            &mut g,
            &self.jw,
            &self.wrow,
            self.rw.as_slice(),
            &self.cols,
        );
        let free = &self.tasks.free;
        add_coordinate_tasks(
            &mut l,
            &mut g,
            self.tasks,
            &self.task_free,
            targets,
            1.0,
            |i| q[free[i]],
        );
        (l, g)
    }
}

/// The ridge of the normal equations (module doc).
fn ridged(l: &DMatrix<f64>) -> DMatrix<f64> {
    let n = l.nrows();
    let scale = (0..n).map(|c| l[(c, c)]).fold(1e-12_f64, f64::max);
    let mut r = l.clone();
    for c in 0..n {
        r[(c, c)] += 1e-9 * scale;
    }
    r
}

/// The per-frame pass of the module doc over `frames` of `trial`, from the full pose `q0` of
/// the first frame. `nu` is the Student-t degrees of freedom; `progress(done)` is called
/// after each frame.
#[allow(clippy::too_many_arguments)]
pub(crate) fn per_frame_pass(
    model: &Model,
    ws: &mut Workspace,
    tasks: &IkTasks,
    trial: &Markers,
    frames: &[usize],
    q0: &[f64],
    nu: f64,
    progress: &mut dyn FnMut(usize),
) -> PerFrame {
    let nf = tasks.free.len();
    let nm = tasks.markers.len();
    let mut out = PerFrame {
        nf,
        z: Vec::with_capacity(frames.len() * nf),
        zvar: Vec::with_capacity(frames.len() * nf),
        unobs: Vec::with_capacity(frames.len() * nf),
        sq: vec![Vec::with_capacity(frames.len()); nm],
    };
    let mut sv = Solver::new(model, tasks, nu);
    let mut q = q0.to_vec();
    let mut u = vec![0.0; nm];
    for (done, &fi) in frames.iter().enumerate() {
        progress(done + 1);
        let t = trial.time()[fi];
        let obs = tasks.observations(trial, fi);
        let targets = tasks.coordinate_targets(model, fi);
        let present: Vec<bool> = obs
            .iter()
            .map(|o| o.iter().all(|v| v.is_finite()))
            .collect();
        let mut l = DMatrix::zeros(nf, nf);
        for _ in 0..GN_ITERATIONS {
            tasks.complete_q(model, &mut q, t);
            sv.linearise(ws, &obs, &present, &q);
            sv.weights(&present, &mut u);
            let (li, g) = sv.normal_equations(&present, &u, &targets, &q);
            l = li;
            let Some(ch) = ridged(&l).cholesky() else {
                break;
            };
            let dq = ch.solve(&g);
            let mut step: f64 = 0.0;
            for (i, &k) in tasks.free.iter().enumerate() {
                let [lo, hi] = tasks.bounds[i];
                let v = (q[k] + dq[i]).clamp(lo, hi);
                step = step.max((v - q[k]).abs());
                q[k] = v;
            }
            if step.is_nan() || step < GN_TOLERANCE {
                break;
            }
        }
        tasks.complete_q(model, &mut q, t);
        sv.residuals(ws, &obs, &present, &q, false);
        let p = record_frame(&mut out, &l, tasks, &present, &q);
        let npresent = present.iter().filter(|&&b| b).count();
        let leverage = 1.0 - (p as f64 / (3.0 * npresent as f64)).min(0.9);
        for (i, m) in tasks.markers.iter().enumerate() {
            if present[i] {
                let r = sv.resid[i];
                let e2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
                if e2.is_finite() {
                    out.sq[i].push(m.weight * e2 / leverage);
                }
            }
        }
    }
    out
}

/// Records one frame's solution, variances and unobservable flags; returns the number of
/// coordinates determined.
fn record_frame(
    out: &mut PerFrame,
    l: &DMatrix<f64>,
    tasks: &IkTasks,
    present: &[bool],
    q: &[f64],
) -> usize {
    let nf = out.nf;
    let wsum: f64 = tasks
        .markers
        .iter()
        .zip(present)
        .filter(|(_, p)| **p)
        .map(|(m, _)| m.weight)
        .sum();
    let npresent = present.iter().filter(|&&b| b).count();
    let wmean = if npresent > 0 {
        wsum / npresent as f64
    } else {
        1.0
    };
    // One inverse for both: the variances, and the conditional information of the rule of
    // `observe` on `l / wmean` (`1 / [(l / wmean)^-1]_cc = 1 / (wmean [l^-1]_cc)`).
    let var = ridged(l)
        .cholesky()
        .map(|c| super::observe::inverse_diagonal(c.l_dirty()))
        .unwrap_or_else(|| DVector::from_element(nf, f64::INFINITY));
    let unobs: Vec<bool> = var
        .iter()
        .map(|&v| {
            // NaN (a failed factorisation) counts as unobservable.
            let info = 1.0 / (wmean * v);
            info.is_nan() || info < super::observe::UNOBSERVABLE_INFORMATION
        })
        .collect();
    for (i, &k) in tasks.free.iter().enumerate() {
        out.z.push(q[k]);
        out.zvar.push(if unobs[i] { f64::INFINITY } else { var[i] });
    }
    let p = unobs.iter().filter(|&&b| !b).count();
    out.unobs.extend(unobs);
    p
}

/// The maximum-likelihood white-jerk spectral density of one coordinate (module doc) from the
/// times `time`, per-frame values `z` and their variances `r` (infinite: not measured).
/// Returns `(s, qd_rms)`: the density and the RMS of the filtered speed at it (`None` with
/// fewer than 8 measurements).
pub(crate) fn ml_jerk_density(time: &[f64], z: &[f64], r: &[f64]) -> Option<(f64, f64)> {
    let limit = PSEUDO_SD_LIMIT * PSEUDO_SD_LIMIT;
    if r.iter().filter(|&&v| v <= limit).count() < 8 {
        return None;
    }
    let nll = |log_s: f64| filter_1d(time, z, r, 10f64.powf(log_s)).0;
    let grid: Vec<f64> = (0..=12).map(|k| -3.0 + k as f64).collect();
    let values: Vec<f64> = grid.iter().map(|&g| nll(g)).collect();
    let best = (0..grid.len())
        .min_by(|&a, &b| values[a].total_cmp(&values[b]))
        .unwrap_or(0);
    let (mut a, mut b) = (grid[best] - 1.0, grid[best] + 1.0);
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    let mut c = b - phi * (b - a);
    let mut d = a + phi * (b - a);
    let (mut fc, mut fd) = (nll(c), nll(d));
    while b - a > 0.01 {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - phi * (b - a);
            fc = nll(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + phi * (b - a);
            fd = nll(d);
        }
    }
    let s = 10f64.powf(0.5 * (a + b));
    Some((s, filter_1d(time, z, r, s).1))
}

/// The one-dimensional white-jerk Kalman filter of the module doc: negative log-likelihood
/// (constants dropped) and the RMS of the filtered speed.
fn filter_1d(time: &[f64], z: &[f64], r: &[f64], s: f64) -> (f64, f64) {
    let limit = PSEUDO_SD_LIMIT * PSEUDO_SD_LIMIT;
    let mut x = [0.0; 3];
    let mut p = [[0.0; 3]; 3];
    let mut started = false;
    let mut seen = 0usize;
    let mut nll = 0.0;
    let (mut qd2, mut nqd) = (0.0, 0usize);
    let mut t_prev = time.first().copied().unwrap_or(0.0);
    for k in 0..z.len() {
        let observed = r[k] <= limit && z[k].is_finite();
        if !started {
            if !observed {
                continue;
            }
            x = [z[k], 0.0, 0.0];
            p = [[r[k], 0.0, 0.0], [0.0, 1e2, 0.0], [0.0, 0.0, 1e6]];
            started = true;
            seen = 1;
            t_prev = time[k];
            continue;
        }
        let dt = time[k] - t_prev;
        t_prev = time[k];
        predict_1d(&mut x, &mut p, dt, s);
        if !observed {
            continue;
        }
        let nu = z[k] - x[0];
        let sv = p[0][0] + r[k];
        let e2 = nu * nu / sv;
        seen += 1;
        let counts = seen > 3;
        if e2 > 16.0 {
            if counts {
                nll += sv.ln() + 16.0;
            }
            continue;
        }
        if counts {
            nll += sv.ln() + e2;
        }
        let kg = [p[0][0] / sv, p[1][0] / sv, p[2][0] / sv];
        for a in 0..3 {
            x[a] += kg[a] * nu;
        }
        let row0 = p[0];
        for a in 0..3 {
            for b in 0..3 {
                p[a][b] -= kg[a] * row0[b];
            }
        }
        qd2 += x[1] * x[1];
        nqd += 1;
    }
    (nll, (qd2 / nqd.max(1) as f64).sqrt())
}

/// `x = F x`, `P = F P F^T + s Q(dt)` of the white-jerk model.
fn predict_1d(x: &mut [f64; 3], p: &mut [[f64; 3]; 3], dt: f64, s: f64) {
    let h = 0.5 * dt * dt;
    let f = [[1.0, dt, h], [0.0, 1.0, dt], [0.0, 0.0, 1.0]];
    let fx = [x[0] + dt * x[1] + h * x[2], x[1] + dt * x[2], x[2]];
    *x = fx;
    let mut fp = [[0.0; 3]; 3];
    for a in 0..3 {
        for b in 0..3 {
            fp[a][b] = (0..3).map(|c| f[a][c] * p[c][b]).sum();
        }
    }
    let q = white_jerk_q(dt);
    for a in 0..3 {
        for b in 0..3 {
            p[a][b] = (0..3).map(|c| fp[a][c] * f[b][c]).sum::<f64>() + s * q[a][b];
        }
    }
}

/// The white-jerk process covariance per unit density over `dt`.
pub(crate) fn white_jerk_q(dt: f64) -> [[f64; 3]; 3] {
    let (d2, d3, d4, d5) = (dt * dt, dt.powi(3), dt.powi(4), dt.powi(5));
    [
        [d5 / 20.0, d4 / 8.0, d3 / 6.0],
        [d4 / 8.0, d3 / 3.0, d2 / 2.0],
        [d3 / 6.0, d2 / 2.0, dt],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use talus_synth::Rng;

    /// Maximum likelihood recovers the jerk density of a simulated white-jerk process
    /// (1000 frames at 100 Hz, measured with 2 mrad noise) within a factor of 2 (0.3 decade:
    /// the estimate of a variance from 1000 correlated samples), for densities from 1e2 to 1e5.
    #[test]
    fn ml_recovers_a_simulated_jerk_density() {
        for (seed, s_true) in [(1u64, 1e2_f64), (2, 1e3), (3, 1e4), (4, 1e5)] {
            let mut rng = Rng::new(seed);
            let dt = 0.01;
            let n = 1000;
            let time: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
            let mut x = [0.0, 0.0, 0.0];
            let q = white_jerk_q(dt);
            // Cholesky of Q (3 x 3) for exact process samples.
            let l = chol3(q);
            let mut z = Vec::new();
            for _ in 0..n {
                let e = [rng.normal(), rng.normal(), rng.normal()];
                let h = 0.5 * dt * dt;
                x = [x[0] + dt * x[1] + h * x[2], x[1] + dt * x[2], x[2]];
                for a in 0..3 {
                    x[a] += s_true.sqrt() * (0..=a).map(|c| l[a][c] * e[c]).sum::<f64>();
                }
                z.push(x[0] + 0.002 * rng.normal());
            }
            let r = vec![0.002 * 0.002; n];
            let (s, _) = ml_jerk_density(&time, &z, &r).expect("estimate");
            let err = (s / s_true).log10().abs();
            assert!(err < 0.3, "s {s_true}: estimated {s} ({err} decades off)");
        }
    }

    fn chol3(a: [[f64; 3]; 3]) -> [[f64; 3]; 3] {
        let mut l = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..=i {
                let s: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
                l[i][j] = if i == j {
                    (a[i][i] - s).sqrt()
                } else {
                    (a[i][j] - s) / l[j][j]
                };
            }
        }
        l
    }
}
