//! The Moré-Thuente line search (Moré and Thuente 1994, "Line search algorithms with
//! guaranteed sufficient decrease", ACM TOMS 20(3)), shared by both optimizers in the two
//! codings they reproduce: MINPACK-1's `mcsrch`/`mcstep` as Simbody's `lbfgs.cpp` has them
//! ([`Coding::Minpack1`], used by [`crate::lbfgs`]) and MINPACK-2's `dcsrch`/`dcstep` as
//! L-BFGS-B 2.1 has them ([`Coding::Minpack2`], used by [`crate::lbfgsb`]).
//!
//! The search finds a step `stp > 0` along a descent direction satisfying the strong Wolfe
//! conditions `f(stp) <= f(0) + ftol stp f'(0)` and `|f'(stp)| <= gtol |f'(0)|`, `f'` the
//! directional derivative, keeping an interval of uncertainty `[stx, sty]` (its ends with
//! their `f` and `f'`), working on the modified function `psi(stp) = f(stp) - f(0) -
//! ftol stp f'(0)` until a step with `psi <= 0` and `f' >= 0` (MINPACK-2; MINPACK-1:
//! `f' >= min(ftol, gtol) f'(0)`) is found, and choosing each trial step by a safeguarded
//! cubic or quadratic interpolation ([`step`], four cases: [`higher_value`],
//! [`opposite_slopes`], [`decreasing_slope`], [`steady_slope`]). It is driven by reverse
//! communication ([`LineSearch::start`], then [`LineSearch::next`] after every evaluation),
//! as `dcsrch` is.
//!
//! The two codings perform the same operations in the same order wherever they agree (the
//! interpolation formulas of the four cases, the update of the interval, the bisection when
//! the interval does not shrink fast enough, the termination tests, the clamping of the
//! step); where they differ, the shared code branches on [`Coding`]:
//! * start: MINPACK-1 rejects `stp <= 0`, MINPACK-2 a step outside `[stpmin, stpmax]`
//!   (both reject an ascent direction);
//! * the end of the first stage: `f' >= min(ftol, gtol) f'(0)` (MINPACK-1) or `f' >= 0`
//!   (MINPACK-2), with `psi <= 0` in both;
//! * the lower end of the next step's range while the minimum is not bracketed: `stx`
//!   (MINPACK-1) or `stp + 1.1 (stp - stx)` (MINPACK-2); the upper end is `stp + 4 (stp - stx)`
//!   in both;
//! * the safeguard of the trial step in [`step`]: MINPACK-1 clamps the step of every case to
//!   the range, then, when the minimum is bracketed and the case is 1 or 3, keeps it within
//!   `0.66` of the new interval from its `stx` end, where `0.66` is the single-precision
//!   literal `.66f` of Simbody's `mcstep_` (0.660000026...); MINPACK-2 safeguards case 3 only,
//!   within the double `0.66` of the old interval from `stp` when bracketed, else clamped;
//! * input checks: MINPACK-1's `mcstep` leaves everything unchanged when the step is outside
//!   the bracket, not a descent from `stx`, or the range empty (Simbody then lets the search
//!   go on); MINPACK-2's `dcstep` checks nothing;
//! * the evaluation limit: MINPACK-1's search counts evaluations itself (its last trial is at
//!   `stx` and the search ends after it), MINPACK-2's leaves the count to its caller;
//! * `max`/`min` of two values: `f64::max`/`f64::min` (a NaN operand ignored) in the
//!   MINPACK-1 coding, as talus' port of `mcstep` has always computed them, and C++'s
//!   `std::max`/`std::min` ([`std_max`]: `a` unless `a < b`) in the MINPACK-2 coding, each
//!   with its operand order. Simbody's `mcstep_` calls `std::max` too: the MINPACK-1 coding
//!   departs from it only when an operand is NaN (an objective returning NaN).
//!
//! Nothing of either search is left in a second copy. The termination tests are taken in
//! `mcsrch`'s order (the last that holds names the outcome); `dcsrch`'s caller in L-BFGS-B
//! only asks whether one held, which does not depend on the order.

use std::ops::ControlFlow;

use crate::num::{std_max, std_min};

/// Which of the two codings of the search is reproduced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Coding {
    /// MINPACK-1 `mcsrch`/`mcstep` as in Simbody's `lbfgs.cpp`; the search ends after
    /// `maxfev` evaluations.
    Minpack1 {
        /// Evaluations after which the search ends (Simbody: 20).
        maxfev: usize,
    },
    /// MINPACK-2 `dcsrch`/`dcstep` as in L-BFGS-B 2.1 (Simbody's `lbfgsb.cpp`).
    Minpack2,
}

impl Coding {
    /// `max(a, b)` as the coding writes it.
    fn max(self, a: f64, b: f64) -> f64 {
        match self {
            Self::Minpack1 { .. } => a.max(b),
            Self::Minpack2 => std_max(a, b),
        }
    }

    /// `min(a, b)` as the coding writes it.
    fn min(self, a: f64, b: f64) -> f64 {
        match self {
            Self::Minpack1 { .. } => a.min(b),
            Self::Minpack2 => std_min(a, b),
        }
    }

    /// `max(v, 0)` under the square root of case 3, as the coding writes it.
    fn nonnegative(self, v: f64) -> f64 {
        match self {
            Self::Minpack1 { .. } => v.max(0.0),
            Self::Minpack2 => std_max(0.0, v),
        }
    }
}

/// Constants of one use of the search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Params {
    /// The coding reproduced.
    pub coding: Coding,
    /// Sufficient-decrease constant `ftol`.
    pub ftol: f64,
    /// Curvature constant `gtol`.
    pub gtol: f64,
    /// Relative width of the interval of uncertainty that ends the search.
    pub xtol: f64,
    /// Smallest step.
    pub stpmin: f64,
}

/// Why a search ended; the numbers are MINPACK-1's `info`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Outcome {
    /// Both Wolfe conditions hold (`info` 1).
    Converged = 1,
    /// The interval of uncertainty is narrower than `xtol` (2).
    IntervalTooSmall = 2,
    /// MINPACK-1's evaluation limit was reached (3).
    MaxEvaluations = 3,
    /// The step is at `stpmin` (4).
    AtStepMin = 4,
    /// The step is at `stpmax` (5).
    AtStepMax = 5,
    /// Rounding errors prevent progress: the step left the bracket (6).
    RoundingErrors = 6,
}

/// Why a search did not start; the numbers are MINPACK-1's `info`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum StartError {
    /// The first step is out of range (MINPACK-1: `stp <= 0`, `info` 7).
    BadStep = 7,
    /// The direction is not a descent direction (`info` 8).
    Uphill = 8,
}

/// A step with the function value and directional derivative there.
#[derive(Debug, Clone, Copy, Default)]
struct Point {
    st: f64,
    f: f64,
    g: f64,
}

/// The state of one search (`dcsrch`'s `isave`/`dsave`, `mcsrch`'s statics).
#[derive(Debug, Clone, Copy)]
pub(crate) struct LineSearch {
    p: Params,
    brackt: bool,
    stage1: bool,
    nfev: usize,
    ginit: f64,
    gtest: f64,
    finit: f64,
    /// The end of the interval with the least `f` (`stx`, `fx`, `gx`) and the other one.
    x: Point,
    y: Point,
    stmin: f64,
    stmax: f64,
    width: f64,
    width1: f64,
}

impl LineSearch {
    /// A search with the constants `p`; its state is zero until [`Self::start`].
    pub(crate) fn new(p: Params) -> Self {
        Self {
            p,
            brackt: false,
            stage1: false,
            nfev: 0,
            ginit: 0.0,
            gtest: 0.0,
            finit: 0.0,
            x: Point::default(),
            y: Point::default(),
            stmin: 0.0,
            stmax: 0.0,
            width: 0.0,
            width1: 0.0,
        }
    }

    /// Starts a search from `f`, `g` (value and directional derivative at step 0) with the
    /// first trial step `stp` and the largest step `stpmax`. On success `stp` is the step to
    /// evaluate (clamped to `[stpmin, stpmax]`). On an error nothing changes: neither the
    /// state (L-BFGS-B's caller then evaluates at `stp` and goes on with [`Self::next`] from
    /// the previous search's state, as Simbody's does) nor `stp`.
    pub(crate) fn start(
        &mut self,
        f: f64,
        g: f64,
        stp: &mut f64,
        stpmax: f64,
    ) -> Result<(), StartError> {
        let stpmin = self.p.stpmin;
        let bad_step = match self.p.coding {
            Coding::Minpack1 { .. } => *stp <= 0.0,
            Coding::Minpack2 => *stp < stpmin || *stp > stpmax || stpmax < stpmin,
        };
        if bad_step {
            return Err(StartError::BadStep);
        }
        if g >= 0.0 {
            return Err(StartError::Uphill);
        }
        self.brackt = false;
        self.stage1 = true;
        self.nfev = 0;
        self.finit = f;
        self.ginit = g;
        self.gtest = self.p.ftol * g;
        self.width = stpmax - stpmin;
        self.width1 = 2.0 * self.width;
        self.x = Point { st: 0.0, f, g };
        self.y = self.x;
        self.stmin = 0.0;
        self.stmax = *stp + *stp * 4.0;
        self.prepare_trial(stp, stpmax);
        Ok(())
    }

    /// After an evaluation at `stp`: `f` and `g` (value and directional derivative) there,
    /// `stpmax` as given to [`Self::start`]. Continues with the new trial step in `stp`, or
    /// breaks with the outcome when a termination test holds (`stp` is then unchanged).
    pub(crate) fn next(
        &mut self,
        f: f64,
        g: f64,
        stp: &mut f64,
        stpmax: f64,
    ) -> ControlFlow<Outcome> {
        self.nfev += 1;
        let ftest = self.finit + *stp * self.gtest;
        let first_stage_done = match self.p.coding {
            Coding::Minpack1 { .. } => g >= self.p.ftol.min(self.p.gtol) * self.ginit,
            Coding::Minpack2 => g >= 0.0,
        };
        if self.stage1 && f <= ftest && first_stage_done {
            self.stage1 = false;
        }
        if let Some(outcome) = self.test(f, g, *stp, ftest, stpmax) {
            return ControlFlow::Break(outcome);
        }
        let trial = Point { st: *stp, f, g };
        *stp = if self.stage1 && f <= self.x.f && f > ftest {
            // The modified function psi(stp) = f(stp) - f(0) - stp * gtest.
            let gtest = self.gtest;
            let psi = |p: Point| Point {
                st: p.st,
                f: p.f - p.st * gtest,
                g: p.g - gtest,
            };
            let (mut x, mut y) = (psi(self.x), psi(self.y));
            let range = (self.stmin, self.stmax);
            let s = step(
                self.p.coding,
                &mut x,
                &mut y,
                &mut self.brackt,
                psi(trial),
                range,
            );
            let unpsi = |p: Point| Point {
                st: p.st,
                f: p.f + p.st * gtest,
                g: p.g + gtest,
            };
            (self.x, self.y) = (unpsi(x), unpsi(y));
            s
        } else {
            let (mut x, mut y) = (self.x, self.y);
            let range = (self.stmin, self.stmax);
            let s = step(
                self.p.coding,
                &mut x,
                &mut y,
                &mut self.brackt,
                trial,
                range,
            );
            (self.x, self.y) = (x, y);
            s
        };
        if self.brackt {
            // Bisect when the interval did not shrink by a factor of 0.66 in two steps.
            let (stx, sty) = (self.x.st, self.y.st);
            if (sty - stx).abs() >= 0.66 * self.width1 {
                *stp = stx + (sty - stx) / 2.0;
            }
            self.width1 = self.width;
            self.width = (sty - stx).abs();
        }
        let (stx, sty, c) = (self.x.st, self.y.st, self.p.coding);
        if self.brackt {
            self.stmin = c.min(stx, sty);
            self.stmax = c.max(stx, sty);
        } else {
            self.stmin = match c {
                Coding::Minpack1 { .. } => stx,
                Coding::Minpack2 => *stp + (*stp - stx) * 1.1,
            };
            self.stmax = *stp + (*stp - stx) * 4.0;
        }
        self.prepare_trial(stp, stpmax);
        ControlFlow::Continue(())
    }

    /// The termination tests at `stp` (`f`, `g`; `ftest` the sufficient-decrease bound), in
    /// `mcsrch`'s order: the last that holds is the outcome.
    fn test(&self, f: f64, g: f64, stp: f64, ftest: f64, stpmax: f64) -> Option<Outcome> {
        let mut outcome = None;
        if self.brackt && (stp <= self.stmin || stp >= self.stmax) {
            outcome = Some(Outcome::RoundingErrors);
        }
        if stp == stpmax && f <= ftest && g <= self.gtest {
            outcome = Some(Outcome::AtStepMax);
        }
        if stp == self.p.stpmin && (f > ftest || g >= self.gtest) {
            outcome = Some(Outcome::AtStepMin);
        }
        if let Coding::Minpack1 { maxfev } = self.p.coding
            && self.nfev >= maxfev
        {
            outcome = Some(Outcome::MaxEvaluations);
        }
        if self.brackt && self.stmax - self.stmin <= self.p.xtol * self.stmax {
            outcome = Some(Outcome::IntervalTooSmall);
        }
        if f <= ftest && g.abs() <= self.p.gtol * (-self.ginit) {
            outcome = Some(Outcome::Converged);
        }
        outcome
    }

    /// The trial step `stp` clamped to `[stpmin, stpmax]`, or the best step so far when the
    /// search cannot make progress (the step left the bracket or the bracket is within
    /// `xtol`) or, in MINPACK-1, when this is its last evaluation.
    fn prepare_trial(&self, stp: &mut f64, stpmax: f64) {
        *stp = std_min(std_max(*stp, self.p.stpmin), stpmax);
        let last = match self.p.coding {
            Coding::Minpack1 { maxfev } => self.nfev + 1 >= maxfev,
            Coding::Minpack2 => false,
        };
        if (self.brackt
            && (*stp <= self.stmin
                || *stp >= self.stmax
                || self.stmax - self.stmin <= self.p.xtol * self.stmax))
            || last
        {
            *stp = self.x.st;
        }
    }
}

/// `mcstep` / `dcstep`: the safeguarded trial step from the interval ends `x`, `y` and the
/// trial point `t` (Moré and Thuente's four cases), and the update of the interval (`x`, `y`,
/// `brackt`). `range` is `(stmin, stmax)`, the range of the new step. Returns the new step,
/// safeguarded as the coding does it.
fn step(
    c: Coding,
    x: &mut Point,
    y: &mut Point,
    brackt: &mut bool,
    t: Point,
    range: (f64, f64),
) -> f64 {
    let (stpmin, stpmax) = range;
    let (stx, dx) = (x.st, x.g);
    let (stp, fp, dp) = (t.st, t.f, t.g);
    if let Coding::Minpack1 { .. } = c
        && ((*brackt && (stp <= stx.min(y.st) || stp >= stx.max(y.st)))
            || dx * (stp - stx) >= 0.0
            || stpmax < stpmin)
    {
        // Simbody's mcstep_ returns info 9 here, which its mcsrch reads as "not 0": nothing
        // changes and the search goes on.
        return stp;
    }
    let sgnd = dp * (dx / dx.abs());
    // The candidate step and whether MINPACK-1 safeguards it within the bracket.
    let (stpf, bound) = if fp > x.f {
        let stpf = higher_value(c, x, &t);
        *brackt = true;
        (stpf, true)
    } else if sgnd < 0.0 {
        let stpf = opposite_slopes(c, x, &t);
        *brackt = true;
        (stpf, false)
    } else if dp.abs() < dx.abs() {
        (decreasing_slope(c, x, y, &t, *brackt, range), true)
    } else {
        (steady_slope(c, x, y, &t, *brackt, range), false)
    };
    // The new interval of uncertainty.
    if fp > x.f {
        *y = t;
    } else {
        if sgnd < 0.0 {
            *y = *x;
        }
        *x = t;
    }
    match c {
        Coding::Minpack1 { .. } => minpack1_safeguard(stpf, bound && *brackt, x, y, range),
        Coding::Minpack2 => stpf,
    }
}

/// Case 1 of [`step`]: a higher function value at `t` than at `x`; the minimum is
/// bracketed. The cubic step if it is closer to `stx` than the quadratic one, else their
/// mean.
fn higher_value(c: Coding, x: &Point, t: &Point) -> f64 {
    let (stx, fx, dx) = (x.st, x.f, x.g);
    let (stp, fp, dp) = (t.st, t.f, t.g);
    let theta = (fx - fp) * 3.0 / (stp - stx) + dx + dp;
    let s = c.max(c.max(theta.abs(), dx.abs()), dp.abs());
    let t = theta / s;
    let mut gamma = s * (t * t - dx / s * (dp / s)).sqrt();
    if stp < stx {
        gamma = -gamma;
    }
    let p = gamma - dx + theta;
    let q = gamma - dx + gamma + dp;
    let r = p / q;
    let stpc = stx + r * (stp - stx);
    let stpq = stx + dx / ((fx - fp) / (stp - stx) + dx) / 2.0 * (stp - stx);
    if (stpc - stx).abs() < (stpq - stx).abs() {
        stpc
    } else {
        stpc + (stpq - stpc) / 2.0
    }
}

/// Case 2 of [`step`]: a lower function value and derivatives of opposite sign; the minimum
/// is bracketed. The cubic step if it is farther from `stp` than the secant step, else the
/// secant step.
fn opposite_slopes(c: Coding, x: &Point, t: &Point) -> f64 {
    let (stx, fx, dx) = (x.st, x.f, x.g);
    let (stp, fp, dp) = (t.st, t.f, t.g);
    let theta = (fx - fp) * 3.0 / (stp - stx) + dx + dp;
    let s = c.max(c.max(theta.abs(), dx.abs()), dp.abs());
    let t = theta / s;
    let mut gamma = s * (t * t - dx / s * (dp / s)).sqrt();
    if stp > stx {
        gamma = -gamma;
    }
    let p = gamma - dp + theta;
    let q = gamma - dp + gamma + dx;
    let r = p / q;
    let stpc = stp + r * (stx - stp);
    let stpq = stp + dp / (dp - dx) * (stx - stp);
    if (stpc - stp).abs() > (stpq - stp).abs() {
        stpc
    } else {
        stpq
    }
}

/// Case 3 of [`step`]: a lower function value, derivatives of the same sign, the derivative
/// decreasing in magnitude. The cubic step (or the end of `range` it tends to) or the secant
/// step: the closer to `stp` when the minimum is `brackt`, else the farther, then the
/// coding's own safeguard (MINPACK-2's here; MINPACK-1's after the interval update).
fn decreasing_slope(
    c: Coding,
    x: &Point,
    y: &Point,
    t: &Point,
    brackt: bool,
    range: (f64, f64),
) -> f64 {
    let (stpmin, stpmax) = range;
    let (stx, fx, dx) = (x.st, x.f, x.g);
    let sty = y.st;
    let (stp, fp, dp) = (t.st, t.f, t.g);
    let theta = (fx - fp) * 3.0 / (stp - stx) + dx + dp;
    let s = c.max(c.max(theta.abs(), dx.abs()), dp.abs());
    let t = theta / s;
    let mut gamma = s * c.nonnegative(t * t - dx / s * (dp / s)).sqrt();
    if stp > stx {
        gamma = -gamma;
    }
    let p = gamma - dp + theta;
    let q = gamma + (dx - dp) + gamma;
    let r = p / q;
    let stpc = if r < 0.0 && gamma != 0.0 {
        stp + r * (stx - stp)
    } else if stp > stx {
        stpmax
    } else {
        stpmin
    };
    let stpq = stp + dp / (dp - dx) * (stx - stp);
    let closer = if (stpc - stp).abs() < (stpq - stp).abs() {
        stpc
    } else {
        stpq
    };
    let farther = if (stpc - stp).abs() > (stpq - stp).abs() {
        stpc
    } else {
        stpq
    };
    match (c, brackt) {
        (Coding::Minpack1 { .. }, true) => closer,
        (Coding::Minpack1 { .. }, false) => farther,
        (Coding::Minpack2, true) => {
            let lim = stp + (sty - stp) * 0.66;
            if stp > stx {
                std_min(lim, closer)
            } else {
                std_max(lim, closer)
            }
        }
        (Coding::Minpack2, false) => std_max(stpmin, std_min(stpmax, farther)),
    }
}

/// Case 4 of [`step`]: a lower function value, derivatives of the same sign, the derivative
/// not decreasing in magnitude. The cubic step from `t` and `y` when the minimum is
/// `brackt`, else the end of `range` in the direction of the step.
fn steady_slope(
    c: Coding,
    x: &Point,
    y: &Point,
    t: &Point,
    brackt: bool,
    range: (f64, f64),
) -> f64 {
    let (stpmin, stpmax) = range;
    let (sty, fy, dy) = (y.st, y.f, y.g);
    let (stp, fp, dp) = (t.st, t.f, t.g);
    if brackt {
        let theta = (fp - fy) * 3.0 / (sty - stp) + dy + dp;
        let s = c.max(c.max(theta.abs(), dy.abs()), dp.abs());
        let t = theta / s;
        let mut gamma = s * (t * t - dy / s * (dp / s)).sqrt();
        if stp > sty {
            gamma = -gamma;
        }
        let p = gamma - dp + theta;
        let q = gamma - dp + gamma + dy;
        let r = p / q;
        stp + r * (sty - stp)
    } else if stp > x.st {
        stpmax
    } else {
        stpmin
    }
}

/// MINPACK-1's last safeguard of a trial step: clamped to `range` (`(stmin, stmax)`), then,
/// when `in_bracket` (cases 1 and 3 with the minimum bracketed), kept within `0.66`
/// (Simbody's single-precision `.66f`) of the new interval `x`, `y` from the `x` end.
fn minpack1_safeguard(stpf: f64, in_bracket: bool, x: &Point, y: &Point, range: (f64, f64)) -> f64 {
    /// Simbody's `mcstep_` writes `.66f`: a float literal, promoted to double.
    const P66F: f64 = 0.66f32 as f64;
    let (stpmin, stpmax) = range;
    let stpf = stpf.min(stpmax).max(stpmin);
    if !in_bracket {
        return stpf;
    }
    let lim = x.st + (y.st - x.st) * P66F;
    if y.st > x.st {
        lim.min(stpf)
    } else {
        lim.max(stpf)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CODINGS: [Coding; 2] = [Coding::Minpack1 { maxfev: 20 }, Coding::Minpack2];

    /// A function of the step: its value and derivative.
    type Phi<'a> = &'a dyn Fn(f64) -> (f64, f64);

    fn params(coding: Coding, ftol: f64, gtol: f64) -> Params {
        Params {
            coding,
            ftol,
            gtol,
            xtol: 1e-10,
            stpmin: 0.0,
        }
    }

    /// Runs a search on `phi` (value and derivative) from `stp`; returns the outcome, the
    /// final step and the evaluations.
    fn search(
        p: Params,
        phi: impl Fn(f64) -> (f64, f64),
        mut stp: f64,
        stpmax: f64,
    ) -> (Outcome, f64, usize) {
        let mut ls = LineSearch::new(p);
        let (f0, g0) = phi(0.0);
        ls.start(f0, g0, &mut stp, stpmax).expect("a descent start");
        for evaluations in 1..=50 {
            let (f, g) = phi(stp);
            if let ControlFlow::Break(outcome) = ls.next(f, g, &mut stp, stpmax) {
                return (outcome, stp, evaluations);
            }
        }
        panic!("no end in 50 evaluations");
    }

    /// On a quadratic the second trial step is its minimiser (the secant step of case 2),
    /// where the search converges.
    #[test]
    fn quadratic_minimiser_in_two_evaluations() {
        let phi = |a: f64| ((a - 2.0) * (a - 2.0), 2.0 * (a - 2.0));
        for coding in CODINGS {
            // gtol 0.1: the first trial (3, slope 2 against 4 at 0) is not accepted
            let (outcome, stp, evaluations) = search(params(coding, 1e-3, 0.1), phi, 3.0, 1e10);
            assert_eq!(outcome, Outcome::Converged, "{coding:?}");
            assert_eq!(evaluations, 2, "{coding:?}");
            // 4e-16: the secant step 3 + 2 / 6 (0 - 3) rounds at most once per operation
            assert!((stp - 2.0).abs() <= 4e-16, "{coding:?}: {stp}");
        }
    }

    /// The first three test functions of Moré and Thuente (1994, section 5), with
    /// `(ftol, gtol)` = (1e-3, 0.1), (0.1, 0.1), (0.1, 0.1), from the first steps 1e-3, 0.1,
    /// 10 and 1000 in both codings: every search converges, and both strong Wolfe conditions
    /// hold exactly (no tolerance) at the step it returns.
    #[test]
    fn more_thuente_functions_end_at_wolfe_points() {
        let pi = std::f64::consts::PI;
        let phi1 = |a: f64| {
            let d = a * a + 2.0;
            (-a / d, (a * a - 2.0) / (d * d))
        };
        let phi2 = |a: f64| {
            let b = a + 0.004;
            (
                b.powi(5) - 2.0 * b.powi(4),
                5.0 * b.powi(4) - 8.0 * b.powi(3),
            )
        };
        let phi3 = |a: f64| {
            let (beta, l) = (0.01, 39.0);
            let (p0, d0) = if a <= 1.0 - beta {
                (1.0 - a, -1.0)
            } else if a >= 1.0 + beta {
                (a - 1.0, 1.0)
            } else {
                (
                    (a - 1.0) * (a - 1.0) / (2.0 * beta) + beta / 2.0,
                    (a - 1.0) / beta,
                )
            };
            let k = 2.0 * (1.0 - beta) / (l * pi);
            (
                p0 + k * (l * pi * a / 2.0).sin(),
                d0 + (1.0 - beta) * (l * pi * a / 2.0).cos(),
            )
        };
        let functions: [(Phi, f64, f64); 3] =
            [(&phi1, 1e-3, 0.1), (&phi2, 0.1, 0.1), (&phi3, 0.1, 0.1)];
        for (k, &(phi, ftol, gtol)) in functions.iter().enumerate() {
            for coding in CODINGS {
                for stp0 in [1e-3, 1e-1, 1e1, 1e3] {
                    let (outcome, stp, _) = search(params(coding, ftol, gtol), phi, stp0, 1e10);
                    let what = format!("function {}, {coding:?}, stp0 {stp0}", k + 1);
                    assert_eq!(outcome, Outcome::Converged, "{what}: stp {stp}");
                    let ((f0, g0), (f, g)) = (phi(0.0), phi(stp));
                    assert!(f <= f0 + ftol * stp * g0, "{what}: sufficient decrease");
                    assert!(g.abs() <= gtol * g0.abs(), "{what}: curvature");
                }
            }
        }
    }
}
