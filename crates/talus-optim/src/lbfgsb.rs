//! Simbody's `LBFGSBOptimizer` (SimTKmath, `lbfgsb.cpp`: the ITK f2c translation of Zhu,
//! Byrd, Lu and Nocedal's L-BFGS-B 2.1), re-implemented so that a bound-constrained
//! minimisation stops where Simbody's does. OpenSim's `Assembler` uses it for IK and marker
//! placement when some free coordinate is clamped (has a range) and there are no constraints.
//!
//! What is reproduced, step by step and in the same floating-point order (sequential dot
//! products and `y + a x` updates as the reference BLAS, Cholesky factors as LAPACK's
//! unblocked `dpotf2`; OpenSim's Simbody links OpenBLAS, whose vectorised kernels round
//! differently, which on the reference problems of tests/lbfgsb_reference.rs changes values
//! at rounding level and never a count):
//! * bounds: `nbd` from the infinite limits as `LBFGSBOptimizer::optimize` derives it
//!   (0 none, 1 lower, 2 both, 3 upper); the start is projected onto the box (`active`);
//! * stopping tests: Simbody's *scaled* projected gradient (its own `projgr`):
//!   `max_i |P(g)_i| max(1, |x_i|) / max(0.1, |f|) <= pgtol`, tested at the start and after
//!   every line search, and the relative reduction
//!   `(f_old - f) <= factr * eps * max(|f_old|, |f|, 1)` with `eps = 2^-52` (what `dpmeps`
//!   computes in IEEE double precision);
//! * the generalised Cauchy point (`cauchy`) with the breakpoint heap (`hpsolb`), the
//!   `f'' >= eps f''_0` safeguard of 2.1, the middle-matrix products (`bmv`, `formt`);
//! * free-variable bookkeeping (`freev`), the reduced matrix `K` (`formk`, updated for
//!   entering and leaving variables), the reduced gradient (`cmprlb`) and the direct
//!   primal subspace minimisation truncated at the first bound (`subsm`);
//! * the MINPACK-2 line search (`dcsrch`/`dcstep`) with `ftol = 1e-3`, `gtol = 0.9`,
//!   `xtol = 0.1`, `stpmin = 0`, `stpmax` the largest feasible step (1 on the first iteration
//!   of a bounded problem, 1e10 otherwise); first trial step `min(1/|d|, stpmax)` on the first
//!   iteration unless every variable has both bounds, else 1; a warning of the search ends it
//!   as a success, as in 2.1;
//! * the update of the limited memory (`matupd`), skipped when `s.y <= eps (-g_old.s)`;
//! * failures: a line search that starts uphill or needs more than 20 evaluations restores
//!   the iterate it started from; with a non-empty memory the memory is discarded and the
//!   iteration restarted, otherwise the minimisation ends (Simbody throws, the `Assembler`
//!   catches it and keeps that point). A Cholesky factorisation that fails also discards the
//!   memory (the failure of the first block of `formk` is not detected, as in Simbody);
//! * there is no iteration limit (Simbody ignores `setMaxIterations` for LBFGSB); an
//!   optional one is offered here.
//!
//! Deviation, on bad input only: a non-finite objective or gradient ends the minimisation at
//! once with [`LbfgsbStatus::NonFinite`], `x` the last iterate (Simbody would go on with NaN
//! arithmetic); inconsistent input (`l > u`, NaN bounds, a non-finite or empty `x`, zero
//! history, negative `factr`) returns [`LbfgsbStatus::InvalidInput`] without evaluating.

/// How [`minimize`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LbfgsbStatus {
    /// `CONVERGENCE: NORM OF PROJECTED GRADIENT <= PGTOL` (Simbody's scaled norm).
    ConvergedProjectedGradient,
    /// `CONVERGENCE: REL_REDUCTION_OF_F <= FACTR*EPSMCH`.
    ConvergedRelativeReduction,
    /// `ABNORMAL_TERMINATION_IN_LNSRCH` with L-BFGS-B's `info`: -4 the search direction is
    /// not a descent direction, -9 no acceptable point in 20 evaluations. `x` is the iterate
    /// the failed search started from. Simbody throws here; the `Assembler` keeps `x`.
    AbnormalLineSearch(i32),
    /// The objective or its gradient was not finite at an evaluated point; `x` is the last
    /// iterate (not Simbody's behaviour, which is undefined there).
    NonFinite,
    /// The optional iteration limit of [`LbfgsbSettings::max_iterations`] was reached.
    MaxIterations,
    /// The input is inconsistent (see the module doc); nothing was evaluated.
    InvalidInput,
}

impl LbfgsbStatus {
    /// Whether Simbody would have returned normally (a convergence test held).
    pub fn converged(self) -> bool {
        matches!(
            self,
            Self::ConvergedProjectedGradient | Self::ConvergedRelativeReduction
        )
    }
}

/// Result of [`minimize`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LbfgsbReport {
    /// Why it stopped.
    pub status: LbfgsbStatus,
    /// Iterations as L-BFGS-B counts them (line searches that ended, plus one for an
    /// abnormal end).
    pub iterations: usize,
    /// Objective-and-gradient evaluations, the first included (L-BFGS-B's `nfgv`).
    pub evaluations: usize,
    /// Objective at the returned `x` (NaN if nothing was evaluated).
    pub f: f64,
    /// Simbody's scaled projected-gradient norm at the last iterate (NaN if nothing was
    /// evaluated).
    pub projected_gradient: f64,
    /// Limited-memory updates skipped because `s.y` was too small.
    pub skipped_updates: usize,
}

/// Settings of [`minimize`] (Simbody's values by default, as OpenSim's `Assembler` sets them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LbfgsbSettings {
    /// Number of correction pairs kept `m` (`setLimitedMemoryHistory`; the `Assembler` uses
    /// 50).
    pub history: usize,
    /// Tolerance of the scaled projected-gradient test (`setConvergenceTolerance`; the
    /// `Assembler`'s accuracy, 1e-4 in OpenSim).
    pub pgtol: f64,
    /// Relative-reduction factor (Simbody's default 1e7, the advanced option `factr`).
    pub factr: f64,
    /// Optional limit on iterations (`None`: none, as Simbody).
    pub max_iterations: Option<usize>,
}

impl Default for LbfgsbSettings {
    fn default() -> Self {
        Self {
            history: 50,
            pgtol: 1e-4,
            factr: 1e7,
            max_iterations: None,
        }
    }
}

use crate::line_search::{Coding, LineSearch, Params};
use crate::num::{self, std_max, std_min};

/// Machine epsilon as `dpmeps` finds it for IEEE double precision with rounding to nearest.
const EPSMCH: f64 = f64::EPSILON;
const FTOL: f64 = 1e-3;
const GTOL: f64 = 0.9;
const XTOL: f64 = 0.1;
const STPMIN: f64 = 0.0;
/// Largest number of evaluations in one line search.
const MAX_BACKTRACKS: usize = 20;

/// Sequential dot product (reference BLAS `ddot`).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut s = 0.0;
    for (x, y) in a.iter().zip(b) {
        s += x * y;
    }
    s
}

/// `y += a x` (reference BLAS `daxpy`, which returns at once when `a == 0`).
fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    if a == 0.0 {
        return;
    }
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

/// `out[q] = sum_i term(u[i], m[i * stride + q])` over the rows `i` of `u`, each sum started
/// from 0.0 and taken in increasing `i` (the order of a sequential `ddot` over `i`). The
/// outputs `q` are independent, so they are formed in register blocks of 16 lanes; the
/// remainder is one narrower block placed flush with the end, overlapping lanes already
/// done (a lane computed twice gets the same value). Every lane sees exactly the operations
/// of its own sequential sum.
#[inline(always)]
fn multi_sum<U: Copy, F: Fn(U, f64) -> f64>(
    u: &[U],
    m: &[f64],
    stride: usize,
    out: &mut [f64],
    term: F,
) {
    let w = out.len();
    let mut q0 = 0;
    while q0 + 16 <= w {
        sum_block::<16, U, F>(u, &m[q0..], stride, &mut out[q0..q0 + 16], &term);
        q0 += 16;
    }
    let r = w - q0;
    if r == 0 {
        return;
    }
    // The narrowest block covering the remainder, or, when the output is narrower than
    // that, two copies of the widest block that fits.
    let width = r.next_power_of_two();
    if width <= w {
        block_at(width, u, m, stride, out, w - width, &term);
    } else {
        let half = width / 2;
        block_at(half, u, m, stride, out, 0, &term);
        if half < w {
            block_at(half, u, m, stride, out, w - half, &term);
        }
    }
}

/// The block of [`multi_sum`] of `width` (a power of two up to 16) lanes from lane `at`.
#[inline(always)]
fn block_at<U: Copy, F: Fn(U, f64) -> f64>(
    width: usize,
    u: &[U],
    m: &[f64],
    stride: usize,
    out: &mut [f64],
    at: usize,
    term: &F,
) {
    let (m, out) = (&m[at..], &mut out[at..]);
    match width {
        16 => sum_block::<16, U, F>(u, m, stride, out, term),
        8 => sum_block::<8, U, F>(u, m, stride, out, term),
        4 => sum_block::<4, U, F>(u, m, stride, out, term),
        2 => sum_block::<2, U, F>(u, m, stride, out, term),
        _ => sum_block::<1, U, F>(u, m, stride, out, term),
    }
}

/// One block of [`multi_sum`]: the `W` outputs whose row `i` starts at `m[i * stride]`.
#[inline(always)]
fn sum_block<const W: usize, U: Copy, F: Fn(U, f64) -> f64>(
    u: &[U],
    m: &[f64],
    stride: usize,
    out: &mut [f64],
    term: &F,
) {
    let mut acc = [0.0f64; W];
    if let Some((&last, first)) = u.split_last() {
        let rows = first.len();
        if rows > 0 {
            for (row, &ui) in m[..rows * stride].chunks_exact(stride).zip(first) {
                let row = &row[..W];
                for q in 0..W {
                    acc[q] += term(ui, row[q]);
                }
            }
        }
        let row = &m[rows * stride..][..W];
        for q in 0..W {
            acc[q] += term(last, row[q]);
        }
    }
    out[..W].copy_from_slice(&acc);
}

/// A column-major square block with leading dimension `ld` (Fortran storage).
struct Mat {
    ld: usize,
    a: Vec<f64>,
}

impl Mat {
    fn new(ld: usize) -> Self {
        Self {
            ld,
            a: vec![0.0; ld * ld],
        }
    }
    fn at(&self, i: usize, j: usize) -> f64 {
        self.a[i + j * self.ld]
    }
    fn set(&mut self, i: usize, j: usize, v: f64) {
        self.a[i + j * self.ld] = v;
    }
    /// Rows `r0..r0 + len` of column `j`.
    fn col(&self, r0: usize, j: usize, len: usize) -> &[f64] {
        let s = r0 + j * self.ld;
        &self.a[s..s + len]
    }
}

/// Upper Cholesky factor `U' U = A` of the `n x n` block at `(o, o)` of `a`, as LAPACK's
/// unblocked `dpotf2('U')` with reference BLAS: row `j` of `U` from the rows above. The
/// block's diagonal is read from `a`; its strict upper triangle is given transposed in `lt`
/// (`lt[k + i n] = A(i, k)` for `k > i`, so that row `i` of the upper triangle is
/// contiguous), and `a` never needs it. On return the block of `a` holds what `dpotf2`
/// leaves in it: the factor, or, on `Err(j)` (0-based: the leading minor of order `j + 1` is
/// not positive definite), the finished rows above `j`, `a(j, j)` reduced
/// (`A(j, j) - sum U(i, j)^2`, not square-rooted) and the input elsewhere in rows `j..n`.
/// The lower triangle of the block is not touched. `lt` (at least `n * n`) and `s` (at least
/// `n`) are scratch.
///
/// The dot products of `dpotf2` (`U(0..j, k) . U(0..j, j)` for every `k > j`, each summed in
/// increasing `i`) are formed together by [`multi_sum`] on `lt`: every sum sees the same
/// terms in the same order as the sequential `ddot`.
fn cholesky_upper(
    a: &mut Mat,
    o: usize,
    n: usize,
    lt: &mut [f64],
    s: &mut [f64],
) -> Result<(), usize> {
    let ld = a.ld;
    for j in 0..n {
        // Column j of `a` above the diagonal already holds the final U(0..j, j).
        let cj = a.col(o, o + j, j);
        let ajj = a.at(o + j, o + j) - dot(cj, cj);
        if ajj <= 0.0 || ajj.is_nan() {
            a.set(o + j, o + j, ajj);
            // Rows j.. keep their input, as in dpotf2.
            for r in j..n {
                let base = (o + r) + (o + r + 1) * ld;
                for (q, &v) in lt[r * n + r + 1..(r + 1) * n].iter().enumerate() {
                    a.a[base + q * ld] = v;
                }
            }
            return Err(j);
        }
        if j > 0 && j + 1 < n {
            // s[k] = U(0..j, k) . U(0..j, j) = sum_i L(k, i) U(i, j).
            multi_sum(cj, &lt[j + 1..], n, &mut s[j + 1..n], |uij, x| x * uij);
        }
        let ajj = ajj.sqrt();
        a.set(o + j, o + j, ajj);
        if j + 1 < n {
            let lj = &mut lt[j * n + j + 1..(j + 1) * n];
            if j > 0 {
                for (v, &t) in lj.iter_mut().zip(&s[j + 1..n]) {
                    *v += -t;
                }
            }
            let r = 1.0 / ajj;
            for v in lj.iter_mut() {
                #[allow(clippy::assign_op_pattern)] // operand order of the reference
                {
                    *v = r * *v;
                }
            }
            // Row j of U is final: store it.
            let base = (o + j) + (o + j + 1) * ld;
            for (q, &v) in lj.iter().enumerate() {
                a.a[base + q * ld] = v;
            }
        }
    }
    Ok(())
}

/// LINPACK `dtrsl` for the upper triangle `T` of the leading `n x n` block of the
/// column-major `t` (leading dimension `ld`): `transposed` solves `T' x = b` (job 11), else
/// `T x = b` (job 01), `b` overwritten. `Err` if a diagonal element is zero (nothing solved).
fn trsl_upper(t: &[f64], ld: usize, n: usize, b: &mut [f64], transposed: bool) -> Result<(), ()> {
    let at = |i: usize, j: usize| t[i + j * ld];
    let col = |j: usize, len: usize| &t[j * ld..j * ld + len];
    if t.iter().step_by(ld + 1).take(n).any(|&d| d == 0.0) {
        return Err(());
    }
    if n == 0 {
        return Ok(());
    }
    if transposed {
        b[0] /= at(0, 0);
        for j in 1..n {
            let s = dot(col(j, j), &b[..j]);
            b[j] -= s;
            b[j] /= at(j, j);
        }
    } else {
        b[n - 1] /= at(n - 1, n - 1);
        for j in (0..n - 1).rev() {
            let temp = -b[j + 1];
            axpy(temp, col(j + 1, j + 1), &mut b[..=j]);
            b[j] /= at(j, j);
        }
    }
    Ok(())
}

/// Removes the least element of the heap `t[..n]` (built first when `build`), moving it to
/// `t[n - 1]` with its index in `order` (`hpsolb`).
fn heap_pop(t: &mut [f64], order: &mut [usize], n: usize, build: bool) {
    // 1-based heap positions, as the original.
    if build {
        for k in 2..=n {
            let ddum = t[k - 1];
            let indxin = order[k - 1];
            let mut i = k;
            while i > 1 {
                let j = i / 2;
                if ddum < t[j - 1] {
                    t[i - 1] = t[j - 1];
                    order[i - 1] = order[j - 1];
                    i = j;
                } else {
                    break;
                }
            }
            t[i - 1] = ddum;
            order[i - 1] = indxin;
        }
    }
    if n > 1 {
        let mut i = 1;
        let out = t[0];
        let indxou = order[0];
        let ddum = t[n - 1];
        let indxin = order[n - 1];
        loop {
            let mut j = i + i;
            if j < n {
                if t[j] < t[j - 1] {
                    j += 1;
                }
                if t[j - 1] < ddum {
                    t[i - 1] = t[j - 1];
                    order[i - 1] = order[j - 1];
                    i = j;
                    continue;
                }
            }
            break;
        }
        t[i - 1] = ddum;
        order[i - 1] = indxin;
        t[n - 1] = out;
        order[n - 1] = indxou;
    }
}

/// Bound kind of one variable (`nbd`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Nbd {
    Free,
    Lower,
    Both,
    Upper,
}

impl Nbd {
    fn of(l: f64, u: f64) -> Self {
        match (l == f64::NEG_INFINITY, u == f64::INFINITY) {
            (true, true) => Self::Free,
            (true, false) => Self::Upper,
            (false, true) => Self::Lower,
            (false, false) => Self::Both,
        }
    }
    /// `nbd <= 2 && nbd != 0`: a finite lower bound.
    fn has_lower(self) -> bool {
        matches!(self, Self::Lower | Self::Both)
    }
    /// `nbd >= 2`: a finite upper bound.
    fn has_upper(self) -> bool {
        matches!(self, Self::Both | Self::Upper)
    }
}

/// Variable status `iwhere`: -1 unbounded, 0 free, 1 at its lower bound, 2 at its upper
/// bound, 3 fixed (`l == u`), -3 free with zero gradient at the Cauchy step.
type Where = i8;

/// The ring order of `col` stored corrections from `head` as at most two runs of storage
/// columns: `(first storage column, first position in ring order, length)`.
fn ring_runs(head: usize, m: usize, col: usize) -> [(usize, usize, usize); 2] {
    let first = col.min(m - head);
    [(head, 0, first), (0, first, col - first)]
}

/// `(head + j) % m` for `head < m`, `j < m`.
fn ring(head: usize, m: usize, j: usize) -> usize {
    let p = head + j;
    if p >= m { p - m } else { p }
}

/// The limited-memory matrices and the scratch of one minimisation (`mainlb`'s arrays).
struct Memory {
    n: usize,
    m: usize,
    /// Correction pairs `s` and `y`, column `j` at `[j * n..]`, circular from `head`.
    ws: Vec<f64>,
    wy: Vec<f64>,
    /// The same, row-major (`wst[i * m + j] = ws[i + j * n]`), for the loops over
    /// corrections of one variable.
    wst: Vec<f64>,
    wyt: Vec<f64>,
    /// `S'Y` and `S'S` (m x m): the lower triangle of `S'Y` and the upper one of `S'S` as
    /// L-BFGS-B stores them, each mirrored into its other triangle.
    sy: Mat,
    ss: Mat,
    /// Cholesky factor of `theta S'S + L D^-1 L'` (m x m).
    wt: Mat,
    /// `K` and its factor (2m x 2m), and `formk`'s unfactored copy.
    wn: Mat,
    wn1: Mat,
    /// Scratch of the factorisations (m x m) and of `formk`'s block (1,2) (m x m, row-major).
    lt: Vec<f64>,
    bt: Vec<f64>,
    /// Scratch accumulators (m and 3m) and gathered operand pairs (m).
    acc: Vec<f64>,
    acc3: Vec<f64>,
    gath: Vec<(f64, f64)>,
    /// `formt`'s sums `sum_k<i S'Y(i, k) S'Y(j, k) / S'Y(k, k)` (row-major m x m, `i <= j`),
    /// valid for the columns `j < dd_valid`: they depend only on entries of `S'Y` that stay
    /// as they are until the memory is shifted or discarded.
    dd: Vec<f64>,
    dd_valid: usize,
    col: usize,
    head: usize,
    itail: usize,
    iupdat: usize,
    theta: f64,
    updatd: bool,
}

impl Memory {
    /// Column `p` of `Y` (storage order).
    fn wy_col(&self, p: usize) -> &[f64] {
        &self.wy[p * self.n..(p + 1) * self.n]
    }
    /// Column `p` of `S` (storage order).
    fn ws_col(&self, p: usize) -> &[f64] {
        &self.ws[p * self.n..(p + 1) * self.n]
    }
    /// Row `i` of `Y` (storage order of the corrections).
    fn wy_row(&self, i: usize) -> &[f64] {
        &self.wyt[i * self.m..(i + 1) * self.m]
    }
    /// Row `i` of `S` (storage order of the corrections).
    fn ws_row(&self, i: usize) -> &[f64] {
        &self.wst[i * self.m..(i + 1) * self.m]
    }
    /// See [`ring_runs`].
    fn runs(&self) -> [(usize, usize, usize); 2] {
        ring_runs(self.head, self.m, self.col)
    }
    /// Storage column of the `j`-th oldest correction (`(head + j) % m` for `j < m`).
    fn ptr(&self, j: usize) -> usize {
        ring(self.head, self.m, j)
    }
    /// Discards the corrections (after a failed factorisation or line search).
    fn refresh(&mut self) {
        self.col = 0;
        self.head = 0;
        self.theta = 1.0;
        self.iupdat = 0;
        self.updatd = false;
        self.dd_valid = 0;
    }

    /// `bmv`: `p = M v` for the 2col middle matrix, from `S'Y` and the factor of `T`.
    fn bmv(&self, v: &[f64], p: &mut [f64]) -> Result<(), ()> {
        let col = self.col;
        if col == 0 {
            return Ok(());
        }
        let sy = &self.sy;
        let ld = sy.ld;
        p[col] = v[col];
        // sum_k<i S'Y(i, k) v_k / S'Y(k, k) for i in 1..col, formed in p[col + i] one term k
        // at a time (each sum in increasing k, as the reference's inner loop).
        {
            let acc = &mut p[col + 1..2 * col];
            acc.fill(0.0);
            for k in 0..col - 1 {
                let (vk, dk) = (v[k], sy.at(k, k));
                let ck = &sy.a[k * ld + k + 1..k * ld + col];
                for (sum, &x) in acc[k..].iter_mut().zip(ck) {
                    *sum += x * vk / dk;
                }
            }
            for (pi, &vi) in acc.iter_mut().zip(&v[col + 1..2 * col]) {
                #[allow(clippy::assign_op_pattern)] // operand order of the reference
                {
                    *pi = vi + *pi;
                }
            }
        }
        trsl_upper(&self.wt.a, self.wt.ld, col, &mut p[col..2 * col], true)?;
        for i in 0..col {
            p[i] = v[i] / sy.at(i, i).sqrt();
        }
        trsl_upper(&self.wt.a, self.wt.ld, col, &mut p[col..2 * col], false)?;
        for i in 0..col {
            p[i] = -p[i] / sy.at(i, i).sqrt();
        }
        let (lo, hi) = p[..2 * col].split_at_mut(col);
        for i in 0..col {
            let di = sy.at(i, i);
            let ci = &sy.a[i * ld + i + 1..i * ld + col];
            let mut sum = 0.0;
            for (&x, &pk) in ci.iter().zip(&hi[i + 1..]) {
                sum += x * pk / di;
            }
            lo[i] += sum;
        }
        Ok(())
    }

    /// `formt`: the upper triangle of `theta S'S + L D^-1 L'`, factored into `wt` (its
    /// strict upper part assembled transposed in `lt`, see [`cholesky_upper`]).
    fn formt(&mut self) -> Result<(), usize> {
        let (m, col, theta) = (self.m, self.col, self.theta);
        let (sy, ss, wt, lt) = (&self.sy, &self.ss, &mut self.wt, &mut self.lt);
        let ld = sy.ld;
        // Row i of the upper triangle is column i of lt.
        if col > 0 {
            wt.set(0, 0, theta * ss.at(0, 0));
            // ss(0, j) = ss(j, 0).
            for (v, &x) in lt[1..col].iter_mut().zip(&ss.a[1..col]) {
                *v = theta * x;
            }
        }
        // (S'Y(i, k), S'Y(k, k)) for k < i.
        let ad = &mut self.gath[..col];
        for (k, v) in ad.iter_mut().enumerate() {
            v.1 = sy.at(k, k);
        }
        let known = self.dd_valid.min(col);
        for i in 1..col {
            // ddum(j) = sum_k<i S'Y(i, k) S'Y(j, k) / S'Y(k, k) for the columns j >= i not
            // known yet, formed one term k at a time for all j (each sum in increasing k).
            let dd = &mut self.dd[i * m..i * m + col];
            let j0 = i.max(known);
            if j0 < col {
                // sy(i, k) = sy(k, i).
                for (v, &x) in ad[..i].iter_mut().zip(&sy.a[i * ld..i * ld + i]) {
                    v.0 = x;
                }
                multi_sum(&ad[..i], &sy.a[j0..], ld, &mut dd[j0..], |(a, dk), b| {
                    a * b / dk
                });
            }
            // ss(i, j) = ss(j, i) for j >= i.
            let row_i = &ss.a[i + i * ld..col + i * ld];
            let mut out = dd[i..]
                .iter()
                .zip(row_i)
                .map(|(&ddum, &x)| ddum + theta * x);
            if let Some(v) = out.next() {
                wt.set(i, i, v);
            }
            for (dst, v) in lt[i * col + i + 1..(i + 1) * col].iter_mut().zip(out) {
                *dst = v;
            }
        }
        self.dd_valid = col;
        cholesky_upper(&mut self.wt, 0, col, &mut self.lt, &mut self.acc)
    }

    /// `matupd`: stores the new pair `(d, r)` and updates `S'Y`, `S'S`.
    fn matupd(&mut self, d: &[f64], r: &[f64], rr: f64, dr: f64, stp: f64, dtd: f64) {
        let (n, m) = (self.n, self.m);
        if self.iupdat <= m {
            self.col = self.iupdat;
            self.itail = (self.head + self.iupdat - 1) % m;
        } else {
            self.itail = (self.itail + 1) % m;
            self.head = (self.head + 1) % m;
        }
        let t = self.itail;
        self.ws[t * n..(t + 1) * n].copy_from_slice(d);
        self.wy[t * n..(t + 1) * n].copy_from_slice(r);
        for (i, (&di, &ri)) in d.iter().zip(r).enumerate() {
            self.wst[i * m + t] = di;
            self.wyt[i * m + t] = ri;
        }
        self.theta = rr / dr;
        let col = self.col;
        if self.iupdat > m {
            self.dd_valid = 0;
            // Move the old information up one place: a(i, j) = a(i + 1, j + 1) in both
            // triangles of ss and sy (column j from column j + 1, which is moved afterwards).
            let ld = self.ss.ld;
            for j in 0..col - 1 {
                for a in [&mut self.ss.a, &mut self.sy.a] {
                    let src = 1 + (j + 1) * ld;
                    a.copy_within(src..src + j + 1, j * ld);
                    let src = (j + 1) + (j + 1) * ld;
                    a.copy_within(src..src + col - 1 - j, j + j * ld);
                }
            }
        }
        for j in 0..col - 1 {
            let pointr = self.ptr(j);
            // Stored in both triangles (formt reads the mirrors down their columns).
            let v = dot(d, self.wy_col(pointr));
            self.sy.set(col - 1, j, v);
            self.sy.set(j, col - 1, v);
            let v = dot(self.ws_col(pointr), d);
            self.ss.set(j, col - 1, v);
            self.ss.set(col - 1, j, v);
        }
        let sscc = if stp == 1.0 { dtd } else { stp * stp * dtd };
        self.ss.set(col - 1, col - 1, sscc);
        self.sy.set(col - 1, col - 1, dr);
    }

    /// `formk`: the factor of `K` for the free set `ind[..nsub]`, updating `wn1` for the
    /// variables that entered (`indx2[..nenter]`) or left (`indx2[ileave..]`) it.
    /// Returns the status of the second factorisation (the first one's is lost, as in
    /// Simbody's translation).
    fn formk(
        &mut self,
        nsub: usize,
        ind: &[usize],
        nenter: usize,
        ileave: usize,
        indx2: &[usize],
    ) -> Result<(), usize> {
        let (n, m, col, head, theta) = (self.n, self.m, self.col, self.head, self.theta);
        if col == 0 {
            // Not called with an empty memory; K is empty (the reference's factorisations
            // of order 0 succeed).
            return Ok(());
        }
        let ptr = |j: usize| ring(head, m, j);
        let (wy, ws) = (&self.wy, &self.ws);
        let ycol = |p: usize| &wy[p * n..(p + 1) * n];
        let scol = |p: usize| &ws[p * n..(p + 1) * n];
        let wn1 = &mut self.wn1;
        let ld1 = wn1.ld;
        let upcl = if self.updatd {
            if self.iupdat > m {
                // Shift the old part of wn1: column jy (js) from column jy + 1 (js + 1),
                // which is moved afterwards.
                for jy in 0..m - 1 {
                    let js = m + jy;
                    let src = (jy + 1) + (jy + 1) * ld1;
                    wn1.a.copy_within(src..src + m - 1 - jy, jy + jy * ld1);
                    let src = (js + 1) + (js + 1) * ld1;
                    wn1.a.copy_within(src..src + m - 1 - jy, js + js * ld1);
                    let src = (m + 1) + (jy + 1) * ld1;
                    wn1.a.copy_within(src..src + m - 1, m + jy * ld1);
                }
            }
            // New rows of blocks (1,1), (2,1), (2,2).
            let iy = col - 1;
            let is = m + col - 1;
            // The sums over the variables k1 (in their order) for all jy at once, from the
            // rows of Y and S.
            let ipntr = ptr(col - 1);
            let runs = ring_runs(head, m, col);
            let (wyt, wst) = (&self.wyt, &self.wst);
            let row = |k: usize| k * m..(k + 1) * m;
            let (temp1, rest) = self.acc3.split_at_mut(m);
            let (temp2, temp3) = rest.split_at_mut(m);
            let (temp1, temp2, temp3) = (&mut temp1[..col], &mut temp2[..col], &mut temp3[..col]);
            temp1.fill(0.0);
            temp2.fill(0.0);
            temp3.fill(0.0);
            for &k1 in &ind[..nsub] {
                let yr = &wyt[row(k1)];
                let u = yr[ipntr];
                for (p0, j0, len) in runs {
                    for (t, &x) in temp1[j0..j0 + len].iter_mut().zip(&yr[p0..p0 + len]) {
                        *t += u * x;
                    }
                }
            }
            for &k1 in &ind[nsub..n] {
                let (yr, sr) = (&wyt[row(k1)], &wst[row(k1)]);
                let u = sr[ipntr];
                for (p0, j0, len) in runs {
                    for (t, &x) in temp2[j0..j0 + len].iter_mut().zip(&sr[p0..p0 + len]) {
                        *t += u * x;
                    }
                    for (t, &x) in temp3[j0..j0 + len].iter_mut().zip(&yr[p0..p0 + len]) {
                        *t += u * x;
                    }
                }
            }
            for jy in 0..col {
                wn1.set(iy, jy, temp1[jy]);
                wn1.set(is, m + jy, temp2[jy]);
                wn1.set(is, jy, temp3[jy]);
            }
            // New column of block (2,1).
            let jy = col - 1;
            let jpntr = ptr(col - 1);
            let dst = &mut wn1.a[m + jy * ld1..m + col + jy * ld1];
            dst.fill(0.0);
            for &k1 in &ind[..nsub] {
                let (yr, sr) = (&wyt[row(k1)], &wst[row(k1)]);
                let u = yr[jpntr];
                for (p0, j0, len) in runs {
                    for (t, &x) in dst[j0..j0 + len].iter_mut().zip(&sr[p0..p0 + len]) {
                        *t += x * u;
                    }
                }
            }
            col - 1
        } else {
            col
        };
        // Old parts of blocks (1,1), (2,2) and (2,1), for the changed free set; each element
        // is updated on its own, so the loops run down the columns.
        let (enter, leave) = (&indx2[..nenter], &indx2[ileave..n]);
        if enter.is_empty() && leave.is_empty() {
            // All the sums are empty (0.0): the same updates with zero terms.
            for jy in 0..upcl {
                let js = m + jy;
                for v in &mut wn1.a[jy + jy * ld1..upcl + jy * ld1] {
                    *v = *v + 0.0 - 0.0;
                }
                for v in &mut wn1.a[js + js * ld1..m + upcl + js * ld1] {
                    *v = *v - 0.0 + 0.0;
                }
                let c21 = &mut wn1.a[m + jy * ld1..m + upcl + jy * ld1];
                let (upper, lower) = c21.split_at_mut(jy + 1);
                for v in upper {
                    *v = *v + 0.0 - 0.0;
                }
                for v in lower {
                    *v = *v - 0.0 + 0.0;
                }
            }
        } else {
            for jy in 0..upcl {
                let js = m + jy;
                let jpntr = ptr(jy);
                let (yj, sj) = (ycol(jpntr), scol(jpntr));
                for iy in jy..upcl {
                    let is = m + iy;
                    let ipntr = ptr(iy);
                    let (yi, si) = (ycol(ipntr), scol(ipntr));
                    let (mut temp1, mut temp2, mut temp3, mut temp4) = (0.0, 0.0, 0.0, 0.0);
                    for &k1 in enter {
                        temp1 += yi[k1] * yj[k1];
                        temp2 += si[k1] * sj[k1];
                    }
                    for &k1 in leave {
                        temp3 += yi[k1] * yj[k1];
                        temp4 += si[k1] * sj[k1];
                    }
                    let v = wn1.at(iy, jy) + temp1 - temp3;
                    wn1.set(iy, jy, v);
                    let v = wn1.at(is, js) - temp2 + temp4;
                    wn1.set(is, js, v);
                }
                for i in 0..upcl {
                    let is = m + i;
                    let si = scol(ptr(i));
                    let (mut temp1, mut temp3) = (0.0, 0.0);
                    for &k1 in enter {
                        temp1 += si[k1] * yj[k1];
                    }
                    for &k1 in leave {
                        temp3 += si[k1] * yj[k1];
                    }
                    let v = if is <= jy + m {
                        wn1.at(is, jy) + temp1 - temp3
                    } else {
                        wn1.at(is, jy) - temp1 + temp3
                    };
                    wn1.set(is, jy, v);
                }
            }
        }
        // The upper triangle of K: [[wn1_11 / theta + D, block (1,2)], [., wn1_22 theta]],
        // the lower triangle of wn1 read down its columns. Strict upper parts of the diagonal
        // blocks go transposed to lt for the factorisations; block (1,2) goes row-major to bt
        // (bt[jy col + iy] = K(jy, col + iy) = -wn1(m + iy, jy) for jy < iy, else +).
        let wn1 = &self.wn1;
        let ld = self.wn.ld;
        let lt = &mut self.lt[..col * col];
        for jy in 0..col {
            let c = &wn1.a[jy * ld1..jy * ld1 + ld1];
            let v = c[jy] / theta;
            self.wn.set(jy, jy, v);
            for (dst, &x) in lt[jy * col + jy + 1..(jy + 1) * col]
                .iter_mut()
                .zip(&c[jy + 1..col])
            {
                *dst = x / theta;
            }
            let v = self.wn.at(jy, jy) + self.sy.at(jy, jy);
            self.wn.set(jy, jy, v);
        }
        let bt = &mut self.bt[..col * col];
        for (jy, row) in bt.chunks_exact_mut(col).enumerate() {
            let c = &wn1.a[m + jy * ld1..m + col + jy * ld1];
            let (pos, neg) = row.split_at_mut(jy + 1);
            pos.copy_from_slice(&c[..=jy]);
            for (dst, &x) in neg.iter_mut().zip(&c[jy + 1..]) {
                *dst = -x;
            }
        }
        // LL' of block (1,1); Simbody does not look at its status.
        let _ = cholesky_upper(&mut self.wn, 0, col, lt, &mut self.acc);
        let wn = &mut self.wn;
        // L^-1 (-L_a' + R_z') in block (1,2): the col systems U' x = b of `dtrsl` (job 11),
        // solved together on bt, one unknown j at a time for every right-hand side (each sum
        // in increasing i).
        if col > 0 && (0..col).all(|i| wn.at(i, i) != 0.0) {
            let d0 = wn.at(0, 0);
            for b in &mut bt[..col] {
                *b /= d0;
            }
            for j in 1..col {
                let acc = &mut self.acc[..col];
                multi_sum(wn.col(0, j, j), bt, col, acc, |u, b| u * b);
                let djj = wn.at(j, j);
                for (b, &s) in bt[j * col..(j + 1) * col].iter_mut().zip(acc.iter()) {
                    *b -= s;
                    *b /= djj;
                }
            }
        }
        // Back to block (1,2) of wn: wn(i, col + r) = bt[i col + r], two rows i at a time.
        let mut pairs = bt.chunks_exact(2 * col);
        for (pi, pair) in pairs.by_ref().enumerate() {
            let (r0, r1) = pair.split_at(col);
            let i = 2 * pi;
            for (r, (&a, &b)) in r0.iter().zip(r1).enumerate() {
                let d = &mut wn.a[(col + r) * ld + i..][..2];
                d[0] = a;
                d[1] = b;
            }
        }
        let last = pairs.remainder();
        if !last.is_empty() {
            let i = col - 1;
            for (r, &a) in last.iter().enumerate() {
                wn.a[(col + r) * ld + i] = a;
            }
        }
        // Block (2,2): wn1_22 theta, then + the dot products of columns is <= js of block
        // (1,2), for all js at once (each in increasing i).
        for jy in 0..col {
            let c = &wn1.a[m + (m + jy) * ld1..m + col + (m + jy) * ld1];
            wn.set(col + jy, col + jy, c[jy] * theta);
            for (dst, &x) in lt[jy * col + jy + 1..(jy + 1) * col]
                .iter_mut()
                .zip(&c[jy + 1..])
            {
                *dst = x * theta;
            }
        }
        for is in 0..col {
            let acc = &mut self.acc[is..col];
            multi_sum(wn.col(0, col + is, col), &bt[is..], col, acc, |u, y| u * y);
            let v = wn.at(col + is, col + is) + acc[0];
            wn.set(col + is, col + is, v);
            for (dst, &t) in lt[is * col + is + 1..(is + 1) * col]
                .iter_mut()
                .zip(&acc[1..])
            {
                *dst += t;
            }
        }
        cholesky_upper(wn, col, col, lt, &mut self.acc)
    }
}

/// Minimises `eval` over the box `lower <= x <= upper` from `x` (updated in place) as
/// Simbody's LBFGSB does.
///
/// `eval(x, g)` returns the objective at `x` and writes its gradient into `g` (length
/// `x.len()`). `lower[i] = -inf` / `upper[i] = +inf` mean no bound. The start is projected
/// onto the box before the first evaluation. Every evaluated point is inside the box.
///
/// On return `x` is the last iterate (on an abnormal end, the one the failed line search
/// started from, which is what Simbody leaves in its parameter vector).
///
/// # Panics
/// If `lower` or `upper` has another length than `x` (contract violation).
pub fn minimize(
    x: &mut [f64],
    lower: &[f64],
    upper: &[f64],
    settings: &LbfgsbSettings,
    mut eval: impl FnMut(&[f64], &mut [f64]) -> f64,
) -> LbfgsbReport {
    let n = x.len();
    assert!(
        lower.len() == n && upper.len() == n,
        "lbfgsb: bounds of length {} and {} for {n} variables",
        lower.len(),
        upper.len()
    );
    let m = settings.history;
    let mut report = LbfgsbReport {
        status: LbfgsbStatus::InvalidInput,
        iterations: 0,
        evaluations: 0,
        f: f64::NAN,
        projected_gradient: f64::NAN,
        skipped_updates: 0,
    };
    let nbd: Vec<Nbd> = lower
        .iter()
        .zip(upper)
        .map(|(&l, &u)| Nbd::of(l, u))
        .collect();
    let bad_bounds = (0..n).any(|i| {
        lower[i].is_nan()
            || upper[i].is_nan()
            || lower[i] == f64::INFINITY
            || upper[i] == f64::NEG_INFINITY
            || (nbd[i] == Nbd::Both && lower[i] > upper[i])
    });
    if n == 0
        || m == 0
        || settings.factr.is_nan()
        || settings.factr < 0.0
        || bad_bounds
        || x.iter().any(|v| !v.is_finite())
    {
        return report;
    }
    let (l, u) = (lower, upper);
    let tol = settings.factr * EPSMCH;
    let pgtol = settings.pgtol;

    // ---- active: project the start, initialise iwhere ----
    let mut iwhere: Vec<Where> = vec![0; n];
    let mut cnstnd = false;
    let mut boxed = true;
    for i in 0..n {
        match nbd[i] {
            Nbd::Free => {}
            b => {
                if b.has_lower() && x[i] <= l[i] {
                    x[i] = l[i];
                } else if b.has_upper() && x[i] >= u[i] {
                    x[i] = u[i];
                }
            }
        }
    }
    for i in 0..n {
        if nbd[i] != Nbd::Both {
            boxed = false;
        }
        if nbd[i] == Nbd::Free {
            iwhere[i] = -1;
        } else {
            cnstnd = true;
            iwhere[i] = if nbd[i] == Nbd::Both && u[i] - l[i] <= 0.0 {
                3
            } else {
                0
            };
        }
    }

    let mut mem = Memory {
        n,
        m,
        ws: vec![0.0; n * m],
        wy: vec![0.0; n * m],
        wst: vec![0.0; n * m],
        wyt: vec![0.0; n * m],
        sy: Mat::new(m),
        ss: Mat::new(m),
        wt: Mat::new(m),
        wn: Mat::new(2 * m),
        wn1: Mat::new(2 * m),
        lt: vec![0.0; m * m],
        bt: vec![0.0; m * m],
        acc: vec![0.0; m],
        acc3: vec![0.0; 3 * m],
        gath: vec![(0.0, 0.0); m],
        dd: vec![0.0; m * m],
        dd_valid: 0,
        col: 0,
        head: 0,
        itail: 0,
        iupdat: 0,
        theta: 1.0,
        updatd: false,
    };
    let mut g = vec![0.0; n];
    let mut z = vec![0.0; n];
    let mut r = vec![0.0; n];
    let mut d = vec![0.0; n];
    let mut t = vec![0.0; n];
    // cauchy's p, c, wbp, v (2m each); cmprlb and subsm use the first two parts.
    let mut wa_p = vec![0.0; 2 * m];
    let mut wa_c = vec![0.0; 2 * m];
    let mut wbp = vec![0.0; 2 * m];
    let mut v = vec![0.0; 2 * m];
    let mut index = vec![0usize; n];
    let mut indx2 = vec![0usize; n];
    let mut nfree = n;
    let mut nenter = 0usize;
    let mut ileave = n;
    let mut ls = LineSearch::new(Params {
        coding: Coding::Minpack2,
        ftol: FTOL,
        gtol: GTOL,
        xtol: XTOL,
        stpmin: STPMIN,
    });

    let finite = |f: f64, g: &[f64]| f.is_finite() && g.iter().all(|v| v.is_finite());

    // ---- the first evaluation ----
    let mut f = eval(x, &mut g);
    report.evaluations = 1;
    report.f = f;
    if !finite(f, &g) {
        report.status = LbfgsbStatus::NonFinite;
        return report;
    }
    let mut sbgnrm = projected_gradient_norm(x, f, &g, l, u, &nbd);
    report.projected_gradient = sbgnrm;
    if sbgnrm <= pgtol {
        report.status = LbfgsbStatus::ConvergedProjectedGradient;
        return report;
    }
    let mut iter = 0usize;
    let mut nfgv = 1usize;
    let mut nskip = 0usize;
    let finish = |mut rep: LbfgsbReport, status, iter, nfgv, nskip, f, sbgnrm| {
        rep.status = status;
        rep.iterations = iter;
        rep.evaluations = nfgv;
        rep.skipped_updates = nskip;
        rep.f = f;
        rep.projected_gradient = sbgnrm;
        rep
    };
    loop {
        // ---- L222: a new iteration ----
        if let Some(max) = settings.max_iterations
            && iter >= max
        {
            return finish(
                report,
                LbfgsbStatus::MaxIterations,
                iter,
                nfgv,
                nskip,
                f,
                sbgnrm,
            );
        }
        let wrk;
        if !cnstnd && mem.col > 0 {
            z.copy_from_slice(x);
            wrk = mem.updatd;
        } else {
            // Generalised Cauchy point.
            if cauchy(
                x,
                l,
                u,
                &nbd,
                &g,
                &mut indx2,
                &mut iwhere,
                &mut t,
                &mut d,
                &mut z,
                &mem,
                &mut wa_p,
                &mut wa_c,
                &mut wbp,
                &mut v,
                sbgnrm,
            )
            .is_err()
            {
                mem.refresh();
                continue;
            }
            // freev: the free set at the Cauchy point and its changes.
            nenter = 0;
            ileave = n;
            if iter > 0 && cnstnd {
                for &k in &index[..nfree] {
                    if iwhere[k] > 0 {
                        ileave -= 1;
                        indx2[ileave] = k;
                    }
                }
                for &k in &index[nfree..n] {
                    if iwhere[k] <= 0 {
                        indx2[nenter] = k;
                        nenter += 1;
                    }
                }
            }
            wrk = ileave < n || nenter > 0 || mem.updatd;
            nfree = 0;
            let mut iact = n;
            for i in 0..n {
                if iwhere[i] <= 0 {
                    index[nfree] = i;
                    nfree += 1;
                } else {
                    iact -= 1;
                    index[iact] = i;
                }
            }
        }
        // ---- L333: subspace minimisation ----
        if nfree != 0 && mem.col != 0 {
            if wrk && mem.formk(nfree, &index, nenter, ileave, &indx2).is_err() {
                mem.refresh();
                continue;
            }
            // cmprlb: the reduced gradient at the Cauchy point.
            let col = mem.col;
            if !cnstnd && col > 0 {
                for i in 0..n {
                    r[i] = -g[i];
                }
            } else {
                for i in 0..nfree {
                    let k = index[i];
                    r[i] = -mem.theta * (z[k] - x[k]) - g[k];
                }
                if mem.bmv(&wa_c[..2 * col], &mut wa_p[..2 * col]).is_err() {
                    mem.refresh();
                    continue;
                }
                // r_i + sum_j (Y(k, j) a1_j + S(k, j) a2_j), j in ring order.
                let (a1s, a2s) = (&wa_p[..col], &mut wbp[..col]);
                for (a2, &x) in a2s.iter_mut().zip(&wa_p[col..2 * col]) {
                    *a2 = mem.theta * x;
                }
                let runs = mem.runs();
                for (ri, &k) in r[..nfree].iter_mut().zip(&index[..nfree]) {
                    let (yr, sr) = (mem.wy_row(k), mem.ws_row(k));
                    let mut v = *ri;
                    for (p0, j0, len) in runs {
                        let ys = yr[p0..p0 + len].iter().zip(&sr[p0..p0 + len]);
                        let aa = a1s[j0..j0 + len].iter().zip(&a2s[j0..j0 + len]);
                        for ((&y, &s), (&a1, &a2)) in ys.zip(aa) {
                            v = v + y * a1 + s * a2;
                        }
                    }
                    *ri = v;
                }
            }
            if subsm(
                nfree,
                &index,
                l,
                u,
                &nbd,
                &mut z,
                &mut r[..nfree],
                &mem,
                &mut wa_p,
            )
            .is_err()
            {
                mem.refresh();
                continue;
            }
        }
        // ---- L555: the line search along d = z - x ----
        for i in 0..n {
            d[i] = z[i] - x[i];
        }
        let dtd = dot(&d, &d);
        let dnorm = dtd.sqrt();
        let mut stpmx = 1e10;
        if cnstnd {
            if iter == 0 {
                stpmx = 1.0;
            } else {
                for i in 0..n {
                    let a1 = d[i];
                    if nbd[i] == Nbd::Free {
                        continue;
                    }
                    if a1 < 0.0 && nbd[i].has_lower() {
                        let a2 = l[i] - x[i];
                        if a2 >= 0.0 {
                            stpmx = 0.0;
                        } else if a1 * stpmx < a2 {
                            stpmx = a2 / a1;
                        }
                    } else if a1 > 0.0 && nbd[i].has_upper() {
                        let a2 = u[i] - x[i];
                        if a2 <= 0.0 {
                            stpmx = 0.0;
                        } else if a1 * stpmx > a2 {
                            stpmx = a2 / a1;
                        }
                    }
                }
            }
        }
        let mut stp = if iter == 0 && !boxed {
            std_min(1.0 / dnorm, stpmx)
        } else {
            1.0
        };
        t.copy_from_slice(x);
        r.copy_from_slice(&g);
        let fold = f;
        let mut ifun = 0usize;
        let mut gdold = 0.0;
        let mut gd;
        // Ok(()) when the search ended; Err(info) when it failed (-4 uphill, 0 too long).
        let outcome: Result<(), i32> = loop {
            gd = dot(&g, &d);
            if ifun == 0 {
                gdold = gd;
                if gd >= 0.0 {
                    break Err(-4);
                }
                // A rejected start (`ERROR: STP .GT. STPMAX`) changes nothing: the step is
                // evaluated and the search goes on from the previous one's state, as
                // Simbody's caller does with a task that is neither convergence nor warning.
                let _ = ls.start(f, gd, &mut stp, stpmx);
            } else if ls.next(f, gd, &mut stp, stpmx).is_break() {
                break Ok(());
            }
            ifun += 1;
            nfgv += 1;
            let iback = ifun - 1;
            if stp == 1.0 {
                x.copy_from_slice(&z);
            } else {
                for i in 0..n {
                    x[i] = stp * d[i] + t[i];
                }
            }
            if iback >= MAX_BACKTRACKS {
                break Err(0);
            }
            f = eval(x, &mut g);
            if !finite(f, &g) {
                x.copy_from_slice(&t);
                return finish(
                    report,
                    LbfgsbStatus::NonFinite,
                    iter,
                    nfgv,
                    nskip,
                    fold,
                    sbgnrm,
                );
            }
        };
        if let Err(info) = outcome {
            // Restore the iterate the search started from.
            x.copy_from_slice(&t);
            g.copy_from_slice(&r);
            f = fold;
            if info == 0 {
                nfgv -= 1; // the last trial point was not evaluated
            }
            if mem.col == 0 {
                let info = if info == 0 { -9 } else { info };
                return finish(
                    report,
                    LbfgsbStatus::AbnormalLineSearch(info),
                    iter + 1,
                    nfgv,
                    nskip,
                    f,
                    sbgnrm,
                );
            }
            mem.refresh();
            continue;
        }
        iter += 1;
        sbgnrm = projected_gradient_norm(x, f, &g, l, u, &nbd);
        // ---- L777: stopping tests ----
        if sbgnrm <= pgtol {
            return finish(
                report,
                LbfgsbStatus::ConvergedProjectedGradient,
                iter,
                nfgv,
                nskip,
                f,
                sbgnrm,
            );
        }
        let ddum = std_max(std_max(fold.abs(), f.abs()), 1.0);
        if fold - f <= tol * ddum {
            return finish(
                report,
                LbfgsbStatus::ConvergedRelativeReduction,
                iter,
                nfgv,
                nskip,
                f,
                sbgnrm,
            );
        }
        // ---- the limited-memory update ----
        for i in 0..n {
            r[i] = g[i] - r[i];
        }
        let rr = dot(&r, &r);
        let (dr, ddum);
        if stp == 1.0 {
            dr = gd - gdold;
            ddum = -gdold;
        } else {
            dr = (gd - gdold) * stp;
            for di in d.iter_mut() {
                *di *= stp;
            }
            ddum = -gdold * stp;
        }
        if dr <= EPSMCH * ddum {
            nskip += 1;
            mem.updatd = false;
            continue;
        }
        mem.updatd = true;
        mem.iupdat += 1;
        mem.matupd(&d, &r, rr, dr, stp, dtd);
        if mem.formt().is_err() {
            mem.refresh();
        }
    }
}

/// Simbody's `projgr`: the scaled infinity norm of the projected gradient `P(x - g) - x`.
fn projected_gradient_norm(x: &[f64], f: f64, g: &[f64], l: &[f64], u: &[f64], nbd: &[Nbd]) -> f64 {
    let projected = (0..x.len()).map(|i| {
        let gi = g[i];
        if nbd[i] == Nbd::Free {
            gi
        } else if gi < 0.0 {
            if nbd[i].has_upper() {
                std_max(x[i] - u[i], gi)
            } else {
                gi
            }
        } else if nbd[i].has_lower() {
            std_min(x[i] - l[i], gi)
        } else {
            gi
        }
    });
    num::scaled_gradient_norm(f, x, projected)
}

/// `cauchy`: the generalised Cauchy point `xcp` along the projected steepest descent path
/// from `x`, with `p = W'd` and `c = W'(xcp - x)` left in `p`, `c` for `cmprlb`. Updates
/// `iwhere`; `d` (scratch) ends as the unfinished part of `-g`. `Err` if the middle matrix
/// is singular.
#[allow(clippy::too_many_arguments)]
fn cauchy(
    x: &[f64],
    l: &[f64],
    u: &[f64],
    nbd: &[Nbd],
    g: &[f64],
    iorder: &mut [usize],
    iwhere: &mut [Where],
    t: &mut [f64],
    d: &mut [f64],
    xcp: &mut [f64],
    mem: &Memory,
    p: &mut [f64],
    c: &mut [f64],
    wbp: &mut [f64],
    v: &mut [f64],
    sbgnrm: f64,
) -> Result<(), ()> {
    let n = x.len();
    if sbgnrm <= 0.0 {
        xcp.copy_from_slice(x);
        return Ok(());
    }
    let (col, theta) = (mem.col, mem.theta);
    let col2 = 2 * col;
    let mut bnded = true;
    let mut nfree = n;
    let mut nbreak = 0usize;
    let mut ibkmin = 0usize;
    let mut bkmin = 0.0;
    let mut f1 = 0.0;
    let (mut tl, mut tu) = (0.0, 0.0);
    p[..col2].iter_mut().for_each(|v| *v = 0.0);
    for i in 0..n {
        let neggi = -g[i];
        if iwhere[i] != 3 && iwhere[i] != -1 {
            // nbd <= 2 (lower or both, or none: not reached for none) and nbd >= 2.
            if nbd[i].has_lower() {
                tl = x[i] - l[i];
            }
            if nbd[i].has_upper() {
                tu = u[i] - x[i];
            }
            let xlower = nbd[i].has_lower() && tl <= 0.0;
            let xupper = nbd[i].has_upper() && tu <= 0.0;
            iwhere[i] = 0;
            if xlower {
                if neggi <= 0.0 {
                    iwhere[i] = 1;
                }
            } else if xupper {
                if neggi >= 0.0 {
                    iwhere[i] = 2;
                }
            } else if neggi.abs() <= 0.0 {
                iwhere[i] = -3;
            }
        }
        if iwhere[i] != 0 && iwhere[i] != -1 {
            d[i] = 0.0;
        } else {
            d[i] = neggi;
            f1 -= neggi * neggi;
            let (py, ps) = p[..col2].split_at_mut(col);
            let (yr, sr) = (mem.wy_row(i), mem.ws_row(i));
            for (p0, j0, len) in mem.runs() {
                for (pj, &y) in py[j0..j0 + len].iter_mut().zip(&yr[p0..p0 + len]) {
                    *pj += y * neggi;
                }
                for (pj, &s) in ps[j0..j0 + len].iter_mut().zip(&sr[p0..p0 + len]) {
                    *pj += s * neggi;
                }
            }
            if nbd[i].has_lower() && neggi < 0.0 {
                t[nbreak] = tl / (-neggi);
                iorder[nbreak] = i;
                nbreak += 1;
                if nbreak == 1 || t[nbreak - 1] < bkmin {
                    bkmin = t[nbreak - 1];
                    ibkmin = nbreak - 1;
                }
            } else if nbd[i].has_upper() && neggi > 0.0 {
                t[nbreak] = tu / neggi;
                iorder[nbreak] = i;
                nbreak += 1;
                if nbreak == 1 || t[nbreak - 1] < bkmin {
                    bkmin = t[nbreak - 1];
                    ibkmin = nbreak - 1;
                }
            } else {
                nfree -= 1;
                iorder[nfree] = i;
                if neggi.abs() > 0.0 {
                    bnded = false;
                }
            }
        }
    }
    if theta != 1.0 {
        for pj in &mut p[col..col2] {
            *pj *= theta;
        }
    }
    xcp.copy_from_slice(x);
    if nbreak == 0 && nfree == n {
        return Ok(());
    }
    c[..col2].iter_mut().for_each(|v| *v = 0.0);
    let mut f2 = -theta * f1;
    let f2_org = f2;
    if col > 0 {
        mem.bmv(&p[..col2], &mut v[..col2])?;
        f2 -= dot(&v[..col2], &p[..col2]);
    }
    let mut dtm = -f1 / f2;
    let mut tsum = 0.0;
    let mut reached_all = false;
    if nbreak > 0 {
        let mut nleft = nbreak;
        let mut iter = 1usize;
        let mut tj = 0.0;
        loop {
            let tj0 = tj;
            let ibp;
            if iter == 1 {
                // The least breakpoint, found while collecting them.
                tj = bkmin;
                ibp = iorder[ibkmin];
            } else {
                if iter == 2 && ibkmin != nbreak - 1 {
                    // Replace the used least breakpoint by the last one, then heapify.
                    t[ibkmin] = t[nbreak - 1];
                    iorder[ibkmin] = iorder[nbreak - 1];
                }
                heap_pop(t, iorder, nleft, iter == 2);
                tj = t[nleft - 1];
                ibp = iorder[nleft - 1];
            }
            let dt = tj - tj0;
            if dtm < dt {
                break;
            }
            // Fix variable ibp at its bound.
            tsum += dt;
            nleft -= 1;
            iter += 1;
            let dibp = d[ibp];
            d[ibp] = 0.0;
            let zibp;
            if dibp > 0.0 {
                zibp = u[ibp] - x[ibp];
                xcp[ibp] = u[ibp];
                iwhere[ibp] = 2;
            } else {
                zibp = l[ibp] - x[ibp];
                xcp[ibp] = l[ibp];
                iwhere[ibp] = 1;
            }
            if nleft == 0 && nbreak == n {
                // All n variables are fixed: xcp is the last breakpoint.
                dtm = dt;
                reached_all = true;
                break;
            }
            let dibp2 = dibp * dibp;
            f1 = f1 + dt * f2 + dibp2 - theta * dibp * zibp;
            f2 -= theta * dibp2;
            if col > 0 {
                axpy(dt, &p[..col2], &mut c[..col2]);
                let (yr, sr) = (mem.wy_row(ibp), mem.ws_row(ibp));
                for (p0, j0, len) in mem.runs() {
                    wbp[j0..j0 + len].copy_from_slice(&yr[p0..p0 + len]);
                    for (w, &s) in wbp[col + j0..col + j0 + len]
                        .iter_mut()
                        .zip(&sr[p0..p0 + len])
                    {
                        *w = theta * s;
                    }
                }
                mem.bmv(&wbp[..col2], &mut v[..col2])?;
                let wmc = dot(&c[..col2], &v[..col2]);
                let wmp = dot(&p[..col2], &v[..col2]);
                let wmw = dot(&wbp[..col2], &v[..col2]);
                axpy(-dibp, &wbp[..col2], &mut p[..col2]);
                f1 += dibp * wmc;
                f2 = f2 + dibp * 2.0 * wmp - dibp2 * wmw;
            }
            f2 = std_max(EPSMCH * f2_org, f2);
            if nleft > 0 {
                dtm = -f1 / f2;
                continue;
            } else if bnded {
                dtm = 0.0;
            } else {
                dtm = -f1 / f2;
            }
            break;
        }
    }
    if !reached_all {
        if dtm <= 0.0 {
            dtm = 0.0;
        }
        tsum += dtm;
        axpy(tsum, d, xcp);
    }
    if col > 0 {
        axpy(dtm, &p[..col2], &mut c[..col2]);
    }
    Ok(())
}

/// `subsm`: the subspace Newton step for the free variables `ind[..nsub]` from the Cauchy
/// point `x` (updated), `d` the reduced gradient on entry and the step on exit, truncated
/// at the first bound it meets. `wv` is scratch (2m). `Err` if `K` is singular.
#[allow(clippy::too_many_arguments)]
fn subsm(
    nsub: usize,
    ind: &[usize],
    l: &[f64],
    u: &[f64],
    nbd: &[Nbd],
    x: &mut [f64],
    d: &mut [f64],
    mem: &Memory,
    wv: &mut [f64],
) -> Result<(), ()> {
    if nsub == 0 {
        return Ok(());
    }
    let (col, theta) = (mem.col, mem.theta);
    let col2 = 2 * col;
    let ind = &ind[..nsub];
    // temp1_i = sum_j Y(k_j, i) d_j and temp2_i likewise, for all i at once (each sum in
    // increasing j), from the rows of Y and S.
    let runs = mem.runs();
    {
        let (temp1, temp2) = wv[..col2].split_at_mut(col);
        temp1.fill(0.0);
        temp2.fill(0.0);
        for (&k, &dj) in ind.iter().zip(d.iter()) {
            let (yr, sr) = (mem.wy_row(k), mem.ws_row(k));
            for (p0, j0, len) in runs {
                for (t, &y) in temp1[j0..j0 + len].iter_mut().zip(&yr[p0..p0 + len]) {
                    *t += y * dj;
                }
                for (t, &s) in temp2[j0..j0 + len].iter_mut().zip(&sr[p0..p0 + len]) {
                    *t += s * dj;
                }
            }
        }
        for t in temp2.iter_mut() {
            #[allow(clippy::assign_op_pattern)] // operand order of the reference
            {
                *t = theta * *t;
            }
        }
    }
    trsl_upper(&mem.wn.a, mem.wn.ld, col2, &mut wv[..col2], true)?;
    for w in &mut wv[..col] {
        *w = -*w;
    }
    trsl_upper(&mem.wn.a, mem.wn.ld, col2, &mut wv[..col2], false)?;
    for (di, &k) in d.iter_mut().zip(ind) {
        let (yr, sr) = (mem.wy_row(k), mem.ws_row(k));
        let mut v = *di;
        for (p0, j0, len) in runs {
            let ys = yr[p0..p0 + len].iter().zip(&sr[p0..p0 + len]);
            let ws = wv[j0..j0 + len].iter().zip(&wv[col + j0..col + j0 + len]);
            for ((&y, &s), (&wj, &wsj)) in ys.zip(ws) {
                v = v + y * wj / theta + s * wsj;
            }
        }
        *di = v;
    }
    for di in d[..nsub].iter_mut() {
        *di /= theta;
    }
    // Backtrack into the box.
    let mut alpha = 1.0;
    let mut temp1 = alpha;
    let mut ibd = 0usize;
    for i in 0..nsub {
        let k = ind[i];
        let dk = d[i];
        if nbd[k] != Nbd::Free {
            if dk < 0.0 && nbd[k].has_lower() {
                let temp2 = l[k] - x[k];
                if temp2 >= 0.0 {
                    temp1 = 0.0;
                } else if dk * alpha < temp2 {
                    temp1 = temp2 / dk;
                }
            } else if dk > 0.0 && nbd[k].has_upper() {
                let temp2 = u[k] - x[k];
                if temp2 <= 0.0 {
                    temp1 = 0.0;
                } else if dk * alpha > temp2 {
                    temp1 = temp2 / dk;
                }
            }
            if temp1 < alpha {
                alpha = temp1;
                ibd = i;
            }
        }
    }
    if alpha < 1.0 {
        let dk = d[ibd];
        let k = ind[ibd];
        if dk > 0.0 {
            x[k] = u[k];
            d[ibd] = 0.0;
        } else if dk < 0.0 {
            x[k] = l[k];
            d[ibd] = 0.0;
        }
    }
    for i in 0..nsub {
        let k = ind[i];
        x[k] += alpha * d[i];
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Separable quadratic `sum w_i (x_i - c_i)^2 / 2` whose minimum over a box is `c`
    /// clamped to it.
    fn separable(x: &[f64], g: &mut [f64]) -> f64 {
        let mut f = 0.0;
        for i in 0..x.len() {
            let w = 1.0 + i as f64;
            let c = 2.0 * (i as f64 * 0.7).sin();
            g[i] = w * (x[i] - c);
            f += 0.5 * w * (x[i] - c) * (x[i] - c);
        }
        f
    }

    fn tight() -> LbfgsbSettings {
        LbfgsbSettings {
            history: 5,
            pgtol: 1e-12,
            factr: 10.0,
            max_iterations: None,
        }
    }

    /// The known solution of a quadratic with active bounds: `c` clamped to the box, every
    /// evaluated point inside the box.
    #[test]
    fn quadratic_with_active_bounds_reaches_the_clamped_minimum() {
        let n = 8;
        let lower: Vec<f64> = (0..n)
            .map(|i| if i % 3 == 2 { f64::NEG_INFINITY } else { -0.5 })
            .collect();
        let upper: Vec<f64> = (0..n)
            .map(|i| if i % 4 == 3 { f64::INFINITY } else { 1.0 })
            .collect();
        let mut x = vec![0.3; n];
        let mut outside = 0;
        let rep = minimize(&mut x, &lower, &upper, &tight(), |x, g| {
            outside += (0..n)
                .filter(|&i| x[i] < lower[i] || x[i] > upper[i])
                .count();
            separable(x, g)
        });
        assert!(rep.status.converged(), "{rep:?}");
        assert_eq!(outside, 0, "evaluated points outside the box");
        let mut active = 0;
        for i in 0..n {
            let c = 2.0 * (i as f64 * 0.7).sin();
            let want = c.clamp(lower[i], upper[i]);
            if want != c {
                active += 1;
                // an active bound is hit exactly (the Cauchy point sets it)
                assert_eq!(x[i], want, "x[{i}]");
            } else {
                // 1e-9: pgtol 1e-12 on the scaled projected gradient, curvature >= 1
                assert!((x[i] - want).abs() < 1e-9, "x[{i}] {} vs {want}", x[i]);
            }
        }
        assert!(active >= 3, "the test has active bounds ({active})");
    }

    /// A start outside the box is projected onto it before the first evaluation.
    #[test]
    fn start_is_projected() {
        let mut first = None;
        let mut x = vec![5.0, -5.0, 0.2];
        let lower = [-1.0, -1.0, f64::NEG_INFINITY];
        let upper = [1.0, f64::INFINITY, 1.0];
        minimize(&mut x, &lower, &upper, &tight(), |x, g| {
            first.get_or_insert_with(|| x.to_vec());
            separable(x, g)
        });
        assert_eq!(first, Some(vec![1.0, -1.0, 0.2]));
    }

    /// NaN from the objective ends the minimisation without a panic, at the last iterate.
    #[test]
    fn nan_objective_is_reported() {
        let mut x = vec![0.0, 0.0];
        let mut calls = 0;
        let rep = minimize(&mut x, &[-1.0, -1.0], &[1.0, 1.0], &tight(), |x, g| {
            calls += 1;
            let f = separable(x, g);
            if calls >= 2 { f64::NAN } else { f }
        });
        assert_eq!(rep.status, LbfgsbStatus::NonFinite);
        assert_eq!(rep.evaluations, 2);
        assert!(x.iter().all(|v| v.is_finite() && v.abs() <= 1.0), "{x:?}");
        // NaN at the very start
        let mut x = vec![0.5];
        let rep = minimize(&mut x, &[0.0], &[1.0], &tight(), |_, g| {
            g[0] = f64::NAN;
            1.0
        });
        assert_eq!(rep.status, LbfgsbStatus::NonFinite);
        assert_eq!(rep.evaluations, 1);
    }

    /// Inconsistent input is rejected before any evaluation.
    #[test]
    fn invalid_input_is_rejected() {
        let mut calls = 0;
        let mut eval = |x: &[f64], g: &mut [f64]| {
            calls += 1;
            separable(x, g)
        };
        let s = tight();
        let mut x = vec![0.0];
        assert_eq!(
            minimize(&mut x, &[1.0], &[0.0], &s, &mut eval).status,
            LbfgsbStatus::InvalidInput
        );
        assert_eq!(
            minimize(&mut x, &[f64::NAN], &[1.0], &s, &mut eval).status,
            LbfgsbStatus::InvalidInput
        );
        let zero = LbfgsbSettings { history: 0, ..s };
        assert_eq!(
            minimize(&mut x, &[0.0], &[1.0], &zero, &mut eval).status,
            LbfgsbStatus::InvalidInput
        );
        assert_eq!(
            minimize(&mut [], &[], &[], &s, &mut eval).status,
            LbfgsbStatus::InvalidInput
        );
        assert_eq!(calls, 0);
    }

    /// Fixed variables (`l == u`) stay at their value; the rest converges.
    #[test]
    fn fixed_variable_stays() {
        let mut x = vec![0.0, 0.4, 0.0];
        let rep = minimize(
            &mut x,
            &[-3.0, 0.4, -3.0],
            &[3.0, 0.4, 3.0],
            &tight(),
            separable,
        );
        assert!(rep.status.converged(), "{rep:?}");
        assert_eq!(x[1], 0.4);
        // 1e-9: as in the active-bounds test
        assert!(
            x[0].abs() < 1e-9 && (x[2] - 2.0 * 1.4f64.sin()).abs() < 1e-9,
            "{x:?}"
        );
    }

    /// The optional iteration limit stops the run.
    #[test]
    fn iteration_limit() {
        let mut x = vec![0.0; 6];
        let s = LbfgsbSettings {
            max_iterations: Some(2),
            ..tight()
        };
        let lo = vec![f64::NEG_INFINITY; 6];
        let hi = vec![f64::INFINITY; 6];
        let rep = minimize(&mut x, &lo, &hi, &s, separable);
        assert_eq!(rep.status, LbfgsbStatus::MaxIterations);
        assert_eq!(rep.iterations, 2);
    }

    /// The heap yields the breakpoints in increasing order.
    #[test]
    fn heap_orders_breakpoints() {
        let mut t = vec![0.5, 3.0, -1.0, 2.0, 0.25, 7.0, 1.5];
        let n = t.len();
        let mut order: Vec<usize> = (0..n).collect();
        let mut got = Vec::new();
        for (k, nleft) in (1..=n).rev().enumerate() {
            heap_pop(&mut t, &mut order, nleft, k == 0);
            got.push(t[nleft - 1]);
        }
        assert_eq!(got, vec![-1.0, 0.25, 0.5, 1.5, 2.0, 3.0, 7.0]);
    }
}
