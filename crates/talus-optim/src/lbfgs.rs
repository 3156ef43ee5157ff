//! Simbody's `LBFGSOptimizer` (SimTKmath, `lbfgs.cpp`): Nocedal's limited-memory BFGS with the
//! Moré-Thuente line search (`mcsrch`/`mcstep`) and Simbody's own stopping test, re-implemented
//! so that a minimisation stops where Simbody's does (OpenSim's `Assembler` uses it for IK and
//! marker placement when there are no constraints and no coordinate bounds).
//!
//! What is reproduced, step by step:
//! * start: `f`, `g` at `x0`; stop at once if the scaled gradient test below already holds;
//!   first step length `1 / |g|_2` along `-g`;
//! * direction: the two-loop recursion over the last `m` pairs `(s, y)`, initial inverse
//!   Hessian `(y.s / y.y) I` from the newest pair;
//! * line search: the crate's Moré-Thuente search in its MINPACK-1 coding (`mcsrch`/`mcstep`
//!   as Simbody has them, including the single-precision constant `0.66f` of its `mcstep_`),
//!   `ftol = 1e-4`, `gtol = 0.9`, `xtol` (Simbody: `SignificantReal`), `stpmin = 1e-20`,
//!   `stpmax = 1e20`, at most 20 evaluations, trial step 1 after the first iteration;
//! * stop (after each line search): `max_i |g_i| max(1, |x_i|) / max(0.1, |f|) <= eps`, Simbody's
//!   scaled infinity norm (`eps` is the `Assembler`'s accuracy, 1e-4 in OpenSim);
//! * a line search that ends with any other status than success leaves `x` at its last trial
//!   point and ends the minimisation (Simbody throws; the `Assembler` catches and keeps that
//!   point when there are no constraint errors). There is no iteration limit (Simbody ignores
//!   `setMaxIterations` for LBFGS).

use std::ops::ControlFlow;

use crate::line_search::{Coding, LineSearch, Params};
use crate::num;

/// How [`minimize`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LbfgsStatus {
    /// The scaled gradient test held.
    Converged,
    /// The line search stopped with MINPACK-1's status `info` (2: interval below `xtol`,
    /// 3: 20 evaluations, 4: step at `stpmin`, 5: step at `stpmax`, 6: rounding errors,
    /// 7: a first step that is not positive, 8: not a descent direction); `x` is the last
    /// trial point (the start of the search for 7 and 8).
    LineSearch(i32),
}

/// Result of [`minimize`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LbfgsReport {
    /// Why it stopped.
    pub status: LbfgsStatus,
    /// Outer iterations (line searches) done.
    pub iterations: usize,
    /// Objective-and-gradient evaluations, the first included.
    pub evaluations: usize,
    /// Objective at the returned `x`.
    pub f: f64,
}

/// Settings of [`minimize`] (Simbody's values by default, as OpenSim's `Assembler` sets them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LbfgsSettings {
    /// Number of correction pairs kept (`setLimitedMemoryHistory`; the `Assembler` uses 50).
    pub history: usize,
    /// Convergence tolerance of the scaled gradient test (the `Assembler`'s accuracy).
    pub eps: f64,
    /// Relative interval width that ends a line search (Simbody: `SignificantReal`,
    /// `eps^(7/8)`).
    pub xtol: f64,
}

impl Default for LbfgsSettings {
    fn default() -> Self {
        Self {
            history: 50,
            eps: 1e-4,
            xtol: f64::EPSILON.powf(7.0 / 8.0),
        }
    }
}

const FTOL: f64 = 1e-4;
const GTOL: f64 = 0.9;
const STPMIN: f64 = 1e-20;
const STPMAX: f64 = 1e20;
const MAXFEV: usize = 20;

/// Sequential dot product, as `Iterator::sum` forms it (from -0.0). L-BFGS-B's reference
/// `ddot` starts from +0.0 instead; the two differ when every product is -0.0 (e.g. `y.s`
/// with `y = 0`), which changes signs downstream (`1 / y.s`), so each keeps its own.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Minimises `eval` from `x` (updated in place) as Simbody's LBFGS does.
///
/// `eval(x, g)` returns the objective at `x` and writes its gradient into `g` (length
/// `x.len()`).
///
/// # Panics
/// If `x` is empty or `settings.history == 0` (contract violation).
pub fn minimize(
    x: &mut [f64],
    settings: &LbfgsSettings,
    mut eval: impl FnMut(&[f64], &mut [f64]) -> f64,
) -> LbfgsReport {
    let n = x.len();
    let m = settings.history;
    assert!(n > 0 && m > 0, "lbfgs: n and m must be positive");
    let mut g = vec![0.0; n];
    let mut f = eval(x, &mut g);
    let mut evaluations = 1;
    if num::scaled_gradient_norm(f, x, g.iter().copied()) <= settings.eps {
        return LbfgsReport {
            status: LbfgsStatus::Converged,
            iterations: 0,
            evaluations,
            f,
        };
    }
    let stp1 = 1.0 / dot(&g, &g).sqrt();
    // s and y pairs, circular, newest at `point - 1`.
    let mut s = vec![vec![0.0; n]; m];
    let mut y = vec![vec![0.0; n]; m];
    let mut rho = vec![0.0; m];
    let mut alpha = vec![0.0; m];
    let mut d = vec![0.0; n];
    let mut g_old = vec![0.0; n];
    let mut wa = vec![0.0; n];
    for i in 0..n {
        s[0][i] = -g[i];
    }
    let mut point = 0usize;
    let mut npt = 0usize; // index of the newest pair
    let mut iter = 0usize;
    loop {
        iter += 1;
        if iter != 1 {
            let bound = (iter - 1).min(m);
            let ys = dot(&y[npt], &s[npt]);
            let yy = dot(&y[npt], &y[npt]);
            let diag = ys / yy;
            let newest = if point == 0 { m - 1 } else { point - 1 };
            rho[newest] = 1.0 / ys;
            for i in 0..n {
                d[i] = -g[i];
            }
            let mut cp = point;
            for _ in 0..bound {
                cp = if cp == 0 { m - 1 } else { cp - 1 };
                let sq = dot(&s[cp], &d);
                alpha[cp] = rho[cp] * sq;
                let a = -alpha[cp];
                for (di, yi) in d.iter_mut().zip(&y[cp]) {
                    *di += a * yi;
                }
            }
            for di in d.iter_mut() {
                *di *= diag;
            }
            for _ in 0..bound {
                let yr = dot(&y[cp], &d);
                let beta = alpha[cp] - rho[cp] * yr;
                for (di, si) in d.iter_mut().zip(&s[cp]) {
                    *di += beta * si;
                }
                cp += 1;
                if cp == m {
                    cp = 0;
                }
            }
            s[point].copy_from_slice(&d);
        }
        let mut stp = if iter == 1 { stp1 } else { 1.0 };
        g_old.copy_from_slice(&g);
        let (info, nfev) = line_search(
            x,
            &mut f,
            &mut g,
            &s[point],
            &mut stp,
            settings.xtol,
            &mut wa,
            &mut eval,
        );
        evaluations += nfev;
        if info != 1 {
            return LbfgsReport {
                status: LbfgsStatus::LineSearch(info),
                iterations: iter,
                evaluations,
                f,
            };
        }
        npt = point;
        for i in 0..n {
            s[point][i] *= stp;
            y[point][i] = g[i] - g_old[i];
        }
        point += 1;
        if point == m {
            point = 0;
        }
        if num::scaled_gradient_norm(f, x, g.iter().copied()) <= settings.eps {
            return LbfgsReport {
                status: LbfgsStatus::Converged,
                iterations: iter,
                evaluations,
                f,
            };
        }
    }
}

/// The line search along `dir` from `x` (Simbody's `mcsrch_`: the Moré-Thuente search in
/// its MINPACK-1 coding), evaluating as it goes. Returns `(info, evaluations)` with
/// MINPACK-1's `info` (1 success, see [`LbfgsStatus::LineSearch`]); `x`, `f`, `g` hold the
/// last trial point, `stp` its step. `wa` (length of `x`) is scratch.
fn line_search(
    x: &mut [f64],
    f: &mut f64,
    g: &mut [f64],
    dir: &[f64],
    stp: &mut f64,
    xtol: f64,
    wa: &mut [f64],
    eval: &mut impl FnMut(&[f64], &mut [f64]) -> f64,
) -> (i32, usize) {
    let mut ls = LineSearch::new(Params {
        coding: Coding::Minpack1 { maxfev: MAXFEV },
        ftol: FTOL,
        gtol: GTOL,
        xtol,
        stpmin: STPMIN,
    });
    if let Err(e) = ls.start(*f, dot(g, dir), stp, STPMAX) {
        return (e as i32, 0);
    }
    wa.copy_from_slice(x);
    let mut nfev = 0usize;
    loop {
        for j in 0..x.len() {
            x[j] = wa[j] + *stp * dir[j];
        }
        *f = eval(x, g);
        nfev += 1;
        if let ControlFlow::Break(outcome) = ls.next(*f, dot(g, dir), stp, STPMAX) {
            return (outcome as i32, nfev);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock's function converges to (1, 1) (the method works at all).
    #[test]
    fn rosenbrock_converges() {
        let mut x = vec![-1.2, 1.0];
        let settings = LbfgsSettings {
            eps: 1e-10,
            ..LbfgsSettings::default()
        };
        let r = minimize(&mut x, &settings, |x, g| {
            let a = 1.0 - x[0];
            let b = x[1] - x[0] * x[0];
            g[0] = -2.0 * a - 400.0 * x[0] * b;
            g[1] = 200.0 * b;
            a * a + 100.0 * b * b
        });
        assert_eq!(r.status, LbfgsStatus::Converged);
        // 1e-5: the stopping test is on the scaled gradient at 1e-10 (f = 0 near the end)
        assert!(
            (x[0] - 1.0).abs() < 1e-5 && (x[1] - 1.0).abs() < 1e-5,
            "{x:?}"
        );
    }

    /// On a quadratic the first iteration is an exact line search from a step of 1/|g|:
    /// the stopping test uses the scaled infinity norm.
    #[test]
    fn stops_on_scaled_gradient() {
        let mut x = vec![3.0, -2.0, 0.5];
        let settings = LbfgsSettings::default();
        let r = minimize(&mut x, &settings, |x, g| {
            let w = [1.0, 10.0, 100.0];
            let mut f = 0.0;
            for i in 0..3 {
                g[i] = w[i] * x[i];
                f += 0.5 * w[i] * x[i] * x[i];
            }
            f
        });
        assert_eq!(r.status, LbfgsStatus::Converged);
        let fscale = 1.0 / r.f.abs().max(0.1);
        for (i, xi) in x.iter().enumerate() {
            let w = [1.0, 10.0, 100.0][i];
            // the returned point satisfies Simbody's test exactly as written
            assert!((w * xi).abs() * fscale * xi.abs().max(1.0) <= 1e-4);
        }
    }
}
