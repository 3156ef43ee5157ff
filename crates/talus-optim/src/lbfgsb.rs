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
//! * the line search: the crate's Moré-Thuente search in its MINPACK-2 coding
//!   (`dcsrch`/`dcstep`, driven as `lnsrlb` drives them) with `ftol = 1e-3`, `gtol = 0.9`,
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
//!
//! Layout: [`minimize`] runs `mainlb`'s stages in turn on one `Run` (Cauchy point and free
//! set, subspace minimisation, line search, stopping tests, update of the limited memory);
//! the submodules hold `cauchy` (`cauchy.rs`), `cmprlb` and `subsm` (`subspace.rs`), the
//! limited memory with `bmv`, `formt`, `matupd`, `formk` (`memory.rs`) and the dense
//! algebra (`linalg.rs`).

mod cauchy;
mod linalg;
mod memory;
mod subspace;

use crate::line_search::{Coding, LineSearch, Params};
use crate::num::{self, std_max, std_min};
use cauchy::cauchy;
use linalg::dot;
use memory::Memory;
use subspace::{reduced_gradient, subsm};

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

/// Machine epsilon as `dpmeps` finds it for IEEE double precision with rounding to nearest.
const EPSMCH: f64 = f64::EPSILON;
const FTOL: f64 = 1e-3;
const GTOL: f64 = 0.9;
const XTOL: f64 = 0.1;
const STPMIN: f64 = 0.0;
/// Largest number of evaluations in one line search.
const MAX_BACKTRACKS: usize = 20;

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

/// The box as L-BFGS-B classifies it.
struct Bounds<'a> {
    l: &'a [f64],
    u: &'a [f64],
    nbd: Vec<Nbd>,
    /// Some variable has a bound (`cnstnd`).
    constrained: bool,
    /// Every variable has both bounds (`boxed`).
    boxed: bool,
}

impl<'a> Bounds<'a> {
    /// The bounds `l`, `u` (one per variable, infinite for none), or `None` when they are
    /// inconsistent (a NaN, `l = +inf`, `u = -inf`, `l > u`).
    fn new(l: &'a [f64], u: &'a [f64]) -> Option<Self> {
        let nbd: Vec<Nbd> = l.iter().zip(u).map(|(&l, &u)| Nbd::of(l, u)).collect();
        let bad = (0..l.len()).any(|i| {
            l[i].is_nan()
                || u[i].is_nan()
                || l[i] == f64::INFINITY
                || u[i] == f64::NEG_INFINITY
                || (nbd[i] == Nbd::Both && l[i] > u[i])
        });
        if bad {
            return None;
        }
        let constrained = nbd.iter().any(|&b| b != Nbd::Free);
        let boxed = nbd.iter().all(|&b| b == Nbd::Both);
        Some(Self {
            l,
            u,
            nbd,
            constrained,
            boxed,
        })
    }

    /// `active`: projects `x` onto the box and returns the initial variable status.
    fn project(&self, x: &mut [f64]) -> Vec<Where> {
        let (l, u) = (self.l, self.u);
        for i in 0..x.len() {
            let b = self.nbd[i];
            if b.has_lower() && x[i] <= l[i] {
                x[i] = l[i];
            } else if b.has_upper() && x[i] >= u[i] {
                x[i] = u[i];
            }
        }
        (0..x.len())
            .map(|i| match self.nbd[i] {
                Nbd::Free => -1,
                Nbd::Both if u[i] - l[i] <= 0.0 => 3,
                _ => 0,
            })
            .collect()
    }

    /// Simbody's `projgr`: the scaled infinity norm of the projected gradient
    /// `P(x - g) - x`.
    fn projected_gradient_norm(&self, x: &[f64], f: f64, g: &[f64]) -> f64 {
        let projected = (0..x.len()).map(|i| {
            let (b, gi) = (self.nbd[i], g[i]);
            if b == Nbd::Free {
                gi
            } else if gi < 0.0 {
                if b.has_upper() {
                    std_max(x[i] - self.u[i], gi)
                } else {
                    gi
                }
            } else if b.has_lower() {
                std_min(x[i] - self.l[i], gi)
            } else {
                gi
            }
        });
        num::scaled_gradient_norm(f, x, projected)
    }

    /// `lnsrlb`'s `stpmx`: the largest step along `d` from `x` that stays in the box (1 on
    /// the first iteration of a constrained problem, at most 1e10).
    fn max_step(&self, x: &[f64], d: &[f64], iter: usize) -> f64 {
        let mut stpmx = 1e10;
        if !self.constrained {
            return stpmx;
        }
        if iter == 0 {
            return 1.0;
        }
        for i in 0..x.len() {
            let a1 = d[i];
            let b = self.nbd[i];
            if b == Nbd::Free {
                continue;
            }
            if a1 < 0.0 && b.has_lower() {
                let a2 = self.l[i] - x[i];
                if a2 >= 0.0 {
                    stpmx = 0.0;
                } else if a1 * stpmx < a2 {
                    stpmx = a2 / a1;
                }
            } else if a1 > 0.0 && b.has_upper() {
                let a2 = self.u[i] - x[i];
                if a2 <= 0.0 {
                    stpmx = 0.0;
                } else if a1 * stpmx > a2 {
                    stpmx = a2 / a1;
                }
            }
        }
        stpmx
    }
}

/// The free variables at the Cauchy point and how they changed (`freev`'s output), with the
/// status of every variable.
struct FreeSet {
    /// Status of each variable (`iwhere`).
    iwhere: Vec<Where>,
    /// The free variables (`index[..nfree]`), then the active ones.
    index: Vec<usize>,
    /// The variables that entered the free set (`indx2[..nenter]`) and that left it
    /// (`indx2[ileave..]`); `cauchy`'s breakpoint order in between.
    indx2: Vec<usize>,
    nfree: usize,
    nenter: usize,
    ileave: usize,
}

impl FreeSet {
    /// `freev`: the free set from `iwhere`, and, when `track` (a constrained problem after
    /// its first iteration), the variables that entered or left it. Returns whether it
    /// changed.
    fn update(&mut self, track: bool) -> bool {
        let n = self.iwhere.len();
        self.nenter = 0;
        self.ileave = n;
        if track {
            for &k in &self.index[..self.nfree] {
                if self.iwhere[k] > 0 {
                    self.ileave -= 1;
                    self.indx2[self.ileave] = k;
                }
            }
            for &k in &self.index[self.nfree..n] {
                if self.iwhere[k] <= 0 {
                    self.indx2[self.nenter] = k;
                    self.nenter += 1;
                }
            }
        }
        let changed = self.ileave < n || self.nenter > 0;
        self.nfree = 0;
        let mut iact = n;
        for i in 0..n {
            if self.iwhere[i] <= 0 {
                self.index[self.nfree] = i;
                self.nfree += 1;
            } else {
                iact -= 1;
                self.index[iact] = i;
            }
        }
        changed
    }
}

/// `mainlb`'s vectors: the gradient at the iterate, the Cauchy point and subspace step `z`,
/// the reduced gradient `r` (then the gradient the line search started from, then `y`), the
/// search direction `d` (then `s`), the iterate the line search started from `t` (also the
/// breakpoints of `cauchy`); and the 2m vectors of `cauchy` (`p`, `c`, `wbp`, `v`), which
/// `cmprlb` and `subsm` use after it.
struct Work {
    g: Vec<f64>,
    z: Vec<f64>,
    r: Vec<f64>,
    d: Vec<f64>,
    t: Vec<f64>,
    wa_p: Vec<f64>,
    wa_c: Vec<f64>,
    wbp: Vec<f64>,
    v: Vec<f64>,
}

impl Work {
    fn new(n: usize, m: usize) -> Self {
        Self {
            g: vec![0.0; n],
            z: vec![0.0; n],
            r: vec![0.0; n],
            d: vec![0.0; n],
            t: vec![0.0; n],
            wa_p: vec![0.0; 2 * m],
            wa_c: vec![0.0; 2 * m],
            wbp: vec![0.0; 2 * m],
            v: vec![0.0; 2 * m],
        }
    }
}

/// A singular middle matrix or `K` (a failed triangular solve or factorisation): the memory
/// is discarded and the iteration restarted.
struct Singular;

/// A line search that ended: its step, the directional derivatives at its start (`gdold`)
/// and end (`gd`), `d.d` before the step was applied (`dtd`) and the objective it started
/// from (`fold`).
struct Step {
    stp: f64,
    gd: f64,
    gdold: f64,
    dtd: f64,
    fold: f64,
}

/// How a line search ended.
enum SearchEnd {
    /// A step was accepted; the iterate is the new point.
    Done(Step),
    /// L-BFGS-B's `info` (-4 uphill, -9 too many evaluations); the iterate is the one the
    /// search started from, with its `f` and `g`.
    Failed(i32),
    /// The objective or gradient was not finite; the iterate is the one the search started
    /// from, `f` its objective.
    NonFinite,
}

/// One minimisation in progress (`mainlb`'s state between stages).
struct Run<'a> {
    b: Bounds<'a>,
    mem: Memory,
    free: FreeSet,
    w: Work,
    ls: LineSearch,
    f: f64,
    sbgnrm: f64,
    iter: usize,
    nfgv: usize,
    nskip: usize,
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
    let bounds = Bounds::new(lower, upper);
    let Some(b) = bounds.filter(|_| {
        n > 0
            && m > 0
            && !settings.factr.is_nan()
            && settings.factr >= 0.0
            && x.iter().all(|v| v.is_finite())
    }) else {
        return LbfgsbReport {
            status: LbfgsbStatus::InvalidInput,
            iterations: 0,
            evaluations: 0,
            f: f64::NAN,
            projected_gradient: f64::NAN,
            skipped_updates: 0,
        };
    };
    let iwhere = b.project(x);
    let mut run = Run {
        b,
        mem: Memory::new(n, m),
        free: FreeSet {
            iwhere,
            index: vec![0; n],
            indx2: vec![0; n],
            nfree: n,
            nenter: 0,
            ileave: n,
        },
        w: Work::new(n, m),
        ls: LineSearch::new(Params {
            coding: Coding::Minpack2,
            ftol: FTOL,
            gtol: GTOL,
            xtol: XTOL,
            stpmin: STPMIN,
        }),
        f: f64::NAN,
        sbgnrm: f64::NAN,
        iter: 0,
        nfgv: 1,
        nskip: 0,
    };
    run.f = eval(x, &mut run.w.g);
    if !finite(run.f, &run.w.g) {
        return run.report(LbfgsbStatus::NonFinite);
    }
    run.sbgnrm = run.b.projected_gradient_norm(x, run.f, &run.w.g);
    if run.sbgnrm <= settings.pgtol {
        return run.report(LbfgsbStatus::ConvergedProjectedGradient);
    }
    run.iterate(x, settings, &mut eval)
}

/// Whether `f` and every component of `g` are finite.
fn finite(f: f64, g: &[f64]) -> bool {
    f.is_finite() && g.iter().all(|v| v.is_finite())
}

impl Run<'_> {
    fn report(&self, status: LbfgsbStatus) -> LbfgsbReport {
        LbfgsbReport {
            status,
            iterations: self.iter,
            evaluations: self.nfgv,
            f: self.f,
            projected_gradient: self.sbgnrm,
            skipped_updates: self.nskip,
        }
    }

    /// `mainlb`'s iterations from an evaluated start: Cauchy point, subspace minimisation,
    /// line search, stopping tests, update of the limited memory, until a stop.
    fn iterate(
        &mut self,
        x: &mut [f64],
        settings: &LbfgsbSettings,
        eval: &mut impl FnMut(&[f64], &mut [f64]) -> f64,
    ) -> LbfgsbReport {
        let tol = settings.factr * EPSMCH;
        loop {
            if let Some(max) = settings.max_iterations
                && self.iter >= max
            {
                return self.report(LbfgsbStatus::MaxIterations);
            }
            let Ok(wrk) = self.cauchy_point(x) else {
                self.mem.refresh();
                continue;
            };
            if self.subspace_minimization(x, wrk).is_err() {
                self.mem.refresh();
                continue;
            }
            let step = match self.line_search(x, eval) {
                SearchEnd::Done(step) => step,
                SearchEnd::Failed(info) => {
                    if self.mem.col == 0 {
                        self.iter += 1;
                        return self.report(LbfgsbStatus::AbnormalLineSearch(info));
                    }
                    self.mem.refresh();
                    continue;
                }
                SearchEnd::NonFinite => return self.report(LbfgsbStatus::NonFinite),
            };
            self.iter += 1;
            self.sbgnrm = self.b.projected_gradient_norm(x, self.f, &self.w.g);
            if self.sbgnrm <= settings.pgtol {
                return self.report(LbfgsbStatus::ConvergedProjectedGradient);
            }
            let (fold, f) = (step.fold, self.f);
            let ddum = std_max(std_max(fold.abs(), f.abs()), 1.0);
            if fold - f <= tol * ddum {
                return self.report(LbfgsbStatus::ConvergedRelativeReduction);
            }
            self.update_memory(&step);
        }
    }

    /// The generalised Cauchy point in `z` (`cauchy`, then `freev`), or `z = x` for an
    /// unconstrained problem with a memory. Returns whether `K` must be formed again (the
    /// free set or the memory changed).
    fn cauchy_point(&mut self, x: &[f64]) -> Result<bool, Singular> {
        if !self.b.constrained && self.mem.col > 0 {
            self.w.z.copy_from_slice(x);
            return Ok(self.mem.updatd);
        }
        cauchy(
            x,
            &self.b,
            &mut self.free,
            &mut self.w,
            &self.mem,
            self.sbgnrm,
        )?;
        let changed = self.free.update(self.iter > 0 && self.b.constrained);
        Ok(changed || self.mem.updatd)
    }

    /// The subspace minimisation from the Cauchy point (`formk` when `wrk`, `cmprlb`,
    /// `subsm`): `z` moves towards the minimum of the model over the free variables.
    fn subspace_minimization(&mut self, x: &[f64], wrk: bool) -> Result<(), Singular> {
        let free = &self.free;
        if free.nfree == 0 || self.mem.col == 0 {
            return Ok(());
        }
        if wrk {
            self.mem
                .formk(
                    free.nfree,
                    &free.index,
                    free.nenter,
                    free.ileave,
                    &free.indx2,
                )
                .map_err(|_| Singular)?;
        }
        reduced_gradient(x, self.b.constrained, free, &mut self.w, &self.mem)?;
        subsm(free, &self.b, &mut self.w, &self.mem)
    }

    /// `lnsrlb`: the line search along `d = z - x`, evaluating as it goes. On success `x`,
    /// `f` and `g` are the new point, `t` and `r` the iterate and gradient it started from.
    fn line_search(
        &mut self,
        x: &mut [f64],
        eval: &mut impl FnMut(&[f64], &mut [f64]) -> f64,
    ) -> SearchEnd {
        let n = x.len();
        let w = &mut self.w;
        for i in 0..n {
            w.d[i] = w.z[i] - x[i];
        }
        let dtd = dot(&w.d, &w.d);
        let dnorm = dtd.sqrt();
        let stpmx = self.b.max_step(x, &w.d, self.iter);
        let mut stp = if self.iter == 0 && !self.b.boxed {
            std_min(1.0 / dnorm, stpmx)
        } else {
            1.0
        };
        w.t.copy_from_slice(x);
        w.r.copy_from_slice(&w.g);
        let fold = self.f;
        let mut ifun = 0usize;
        let mut gdold = 0.0;
        let mut gd;
        // Ok(()) when the search ended; Err(info) when it failed.
        let outcome: Result<(), i32> = loop {
            gd = dot(&w.g, &w.d);
            if ifun == 0 {
                gdold = gd;
                if gd >= 0.0 {
                    break Err(-4);
                }
                // A rejected start (`ERROR: STP .GT. STPMAX`) changes nothing: the step is
                // evaluated and the search goes on from the previous one's state, as
                // Simbody's caller does with a task that is neither convergence nor warning.
                let _ = self.ls.start(self.f, gd, &mut stp, stpmx);
            } else if self.ls.next(self.f, gd, &mut stp, stpmx).is_break() {
                break Ok(());
            }
            ifun += 1;
            self.nfgv += 1;
            let iback = ifun - 1;
            if stp == 1.0 {
                x.copy_from_slice(&w.z);
            } else {
                for i in 0..n {
                    x[i] = stp * w.d[i] + w.t[i];
                }
            }
            if iback >= MAX_BACKTRACKS {
                // The last trial point is not evaluated.
                self.nfgv -= 1;
                break Err(-9);
            }
            self.f = eval(x, &mut w.g);
            if !finite(self.f, &w.g) {
                x.copy_from_slice(&w.t);
                self.f = fold;
                return SearchEnd::NonFinite;
            }
        };
        match outcome {
            Ok(()) => SearchEnd::Done(Step {
                stp,
                gd,
                gdold,
                dtd,
                fold,
            }),
            Err(info) => {
                // Restore the iterate the search started from.
                x.copy_from_slice(&w.t);
                w.g.copy_from_slice(&w.r);
                self.f = fold;
                SearchEnd::Failed(info)
            }
        }
    }

    /// The update of the limited memory with `s = stp d` and `y = g - r` (`matupd`,
    /// `formt`), skipped when `s.y <= eps (-g_old.s)`.
    fn update_memory(&mut self, step: &Step) {
        let w = &mut self.w;
        for i in 0..w.r.len() {
            w.r[i] = w.g[i] - w.r[i];
        }
        let rr = dot(&w.r, &w.r);
        let Step { stp, gd, gdold, .. } = *step;
        let (dr, ddum);
        if stp == 1.0 {
            dr = gd - gdold;
            ddum = -gdold;
        } else {
            dr = (gd - gdold) * stp;
            for di in w.d.iter_mut() {
                *di *= stp;
            }
            ddum = -gdold * stp;
        }
        if dr <= EPSMCH * ddum {
            self.nskip += 1;
            self.mem.updatd = false;
            return;
        }
        self.mem.updatd = true;
        self.mem.iupdat += 1;
        self.mem.matupd(&w.d, &w.r, rr, dr, stp, step.dtd);
        if self.mem.formt().is_err() {
            self.mem.refresh();
        }
    }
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
}
