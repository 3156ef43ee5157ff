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
//! * line search: `ftol = 1e-4`, `gtol = 0.9`, `xtol` (Simbody: `SignificantReal`),
//!   `stpmin = 1e-20`, `stpmax = 1e20`, at most 20 evaluations, trial step 1 after the first
//!   iteration; the same safeguarded cubic/quadratic step choice, including the single-precision
//!   constant `0.66f` of Simbody's `mcstep_`;
//! * stop (after each line search): `max_i |g_i| max(1, |x_i|) / max(0.1, |f|) <= eps`, Simbody's
//!   scaled infinity norm (`eps` is the `Assembler`'s accuracy, 1e-4 in OpenSim);
//! * a line search that ends with any other status than success leaves `x` at its last trial
//!   point and ends the minimisation (Simbody throws; the `Assembler` catches and keeps that
//!   point when there are no constraint errors). There is no iteration limit (Simbody ignores
//!   `setMaxIterations` for LBFGS).

/// How [`minimize`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LbfgsStatus {
    /// The scaled gradient test held.
    Converged,
    /// The line search stopped with Moré-Thuente status `info` (2: interval below `xtol`,
    /// 3: 20 evaluations, 4: step at `stpmin`, 5: step at `stpmax`, 6: rounding errors,
    /// 8: not a descent direction); `x` is the last trial point.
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
const XTRAPF: f64 = 4.0;
/// Simbody's `mcstep_` writes `.66f`: a float literal, promoted to double.
const P66F: f64 = 0.66f32 as f64;

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn scaled_gradient_norm(f: f64, x: &[f64], g: &[f64]) -> f64 {
    let fscale = 1.0 / f.abs().max(0.1);
    x.iter()
        .zip(g)
        .map(|(xi, gi)| gi.abs() * fscale * xi.abs().max(1.0))
        .fold(0.0, f64::max)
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
    if scaled_gradient_norm(f, x, &g) <= settings.eps {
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
        if scaled_gradient_norm(f, x, &g) <= settings.eps {
            return LbfgsReport {
                status: LbfgsStatus::Converged,
                iterations: iter,
                evaluations,
                f,
            };
        }
    }
}

/// Moré-Thuente line search along `dir` (Simbody's `mcsrch_`), evaluating as it goes.
/// Returns `(info, evaluations)`; `x`, `f`, `g` hold the last trial point.
#[allow(clippy::too_many_arguments)]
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
    let mut infoc = 1;
    if *stp <= 0.0 {
        return (7, 0);
    }
    let dginit = dot(g, dir);
    if dginit >= 0.0 {
        return (8, 0);
    }
    let mut brackt = false;
    let mut stage1 = true;
    let mut nfev = 0usize;
    let finit = *f;
    let dgtest = FTOL * dginit;
    let mut width = STPMAX - STPMIN;
    let mut width1 = 2.0 * width;
    wa.copy_from_slice(x);
    let (mut stx, mut fx, mut dgx) = (0.0f64, finit, dginit);
    let (mut sty, mut fy, mut dgy) = (0.0f64, finit, dginit);
    loop {
        let (stmin, stmax) = if brackt {
            (stx.min(sty), stx.max(sty))
        } else {
            (stx, *stp + XTRAPF * (*stp - stx))
        };
        *stp = stp.clamp(STPMIN, STPMAX);
        if (brackt && (*stp <= stmin || *stp >= stmax))
            || nfev + 1 >= MAXFEV
            || infoc == 0
            || (brackt && stmax - stmin <= xtol * stmax)
        {
            *stp = stx;
        }
        for j in 0..x.len() {
            x[j] = wa[j] + *stp * dir[j];
        }
        *f = eval(x, g);
        let mut info = 0;
        nfev += 1;
        let dg = dot(g, dir);
        let ftest1 = finit + *stp * dgtest;
        if (brackt && (*stp <= stmin || *stp >= stmax)) || infoc == 0 {
            info = 6;
        }
        if *stp == STPMAX && *f <= ftest1 && dg <= dgtest {
            info = 5;
        }
        if *stp == STPMIN && (*f > ftest1 || dg >= dgtest) {
            info = 4;
        }
        if nfev >= MAXFEV {
            info = 3;
        }
        if brackt && stmax - stmin <= xtol * stmax {
            info = 2;
        }
        if *f <= ftest1 && dg.abs() <= GTOL * (-dginit) {
            info = 1;
        }
        if info != 0 {
            return (info, nfev);
        }
        if stage1 && *f <= ftest1 && dg >= FTOL.min(GTOL) * dginit {
            stage1 = false;
        }
        if stage1 && *f <= fx && *f > ftest1 {
            // Modified function psi(stp) = f(stp) - f(0) - stp * dgtest.
            let mut fm = *f - *stp * dgtest;
            let mut fxm = fx - stx * dgtest;
            let mut fym = fy - sty * dgtest;
            let mut dgm = dg - dgtest;
            let mut dgxm = dgx - dgtest;
            let mut dgym = dgy - dgtest;
            infoc = step(
                &mut stx,
                &mut fxm,
                &mut dgxm,
                &mut sty,
                &mut fym,
                &mut dgym,
                stp,
                &mut fm,
                &mut dgm,
                &mut brackt,
                stmin,
                stmax,
            );
            fx = fxm + stx * dgtest;
            fy = fym + sty * dgtest;
            dgx = dgxm + dgtest;
            dgy = dgym + dgtest;
        } else {
            let mut fp = *f;
            let mut dp = dg;
            infoc = step(
                &mut stx,
                &mut fx,
                &mut dgx,
                &mut sty,
                &mut fy,
                &mut dgy,
                stp,
                &mut fp,
                &mut dp,
                &mut brackt,
                stmin,
                stmax,
            );
        }
        if brackt {
            if (sty - stx).abs() >= 0.66 * width1 {
                *stp = stx + (sty - stx) / 2.0;
            }
            width1 = width;
            width = (sty - stx).abs();
        }
    }
}

/// Simbody's `mcstep_`: the safeguarded step of the Moré-Thuente search. Returns `info`
/// (0 on bad input, 1..4 the case taken).
#[allow(clippy::too_many_arguments)]
fn step(
    stx: &mut f64,
    fx: &mut f64,
    dx: &mut f64,
    sty: &mut f64,
    fy: &mut f64,
    dy: &mut f64,
    stp: &mut f64,
    fp: &mut f64,
    dp: &mut f64,
    brackt: &mut bool,
    stpmin: f64,
    stpmax: f64,
) -> i32 {
    if (*brackt && (*stp <= stx.min(*sty) || *stp >= stx.max(*sty)))
        || *dx * (*stp - *stx) >= 0.0
        || stpmax < stpmin
    {
        // Simbody returns info 9 here, which mcsrch reads as "not 0": the search goes on.
        return 9;
    }
    let sgnd = *dp * (*dx / dx.abs());
    let info;
    let bound;
    let stpf;
    if *fp > *fx {
        // Case 1: higher function value; the minimum is bracketed.
        info = 1;
        bound = true;
        let theta = (*fx - *fp) * 3.0 / (*stp - *stx) + *dx + *dp;
        let s = theta.abs().max(dx.abs()).max(dp.abs());
        let t = theta / s;
        let mut gamma = s * (t * t - *dx / s * (*dp / s)).sqrt();
        if *stp < *stx {
            gamma = -gamma;
        }
        let p = gamma - *dx + theta;
        let q = gamma - *dx + gamma + *dp;
        let r = p / q;
        let stpc = *stx + r * (*stp - *stx);
        let stpq = *stx + *dx / ((*fx - *fp) / (*stp - *stx) + *dx) / 2.0 * (*stp - *stx);
        stpf = if (stpc - *stx).abs() < (stpq - *stx).abs() {
            stpc
        } else {
            stpc + (stpq - stpc) / 2.0
        };
        *brackt = true;
    } else if sgnd < 0.0 {
        // Case 2: derivatives of opposite sign; bracketed.
        info = 2;
        bound = false;
        let theta = (*fx - *fp) * 3.0 / (*stp - *stx) + *dx + *dp;
        let s = theta.abs().max(dx.abs()).max(dp.abs());
        let t = theta / s;
        let mut gamma = s * (t * t - *dx / s * (*dp / s)).sqrt();
        if *stp > *stx {
            gamma = -gamma;
        }
        let p = gamma - *dp + theta;
        let q = gamma - *dp + gamma + *dx;
        let r = p / q;
        let stpc = *stp + r * (*stx - *stp);
        let stpq = *stp + *dp / (*dp - *dx) * (*stx - *stp);
        stpf = if (stpc - *stp).abs() > (stpq - *stp).abs() {
            stpc
        } else {
            stpq
        };
        *brackt = true;
    } else if dp.abs() < dx.abs() {
        // Case 3: same sign, the derivative decreases in magnitude.
        info = 3;
        bound = true;
        let theta = (*fx - *fp) * 3.0 / (*stp - *stx) + *dx + *dp;
        let s = theta.abs().max(dx.abs()).max(dp.abs());
        let t = theta / s;
        let mut gamma = s * (t * t - *dx / s * (*dp / s)).max(0.0).sqrt();
        if *stp > *stx {
            gamma = -gamma;
        }
        let p = gamma - *dp + theta;
        let q = gamma + (*dx - *dp) + gamma;
        let r = p / q;
        let stpc = if r < 0.0 && gamma != 0.0 {
            *stp + r * (*stx - *stp)
        } else if *stp > *stx {
            stpmax
        } else {
            stpmin
        };
        let stpq = *stp + *dp / (*dp - *dx) * (*stx - *stp);
        stpf = if *brackt {
            if (*stp - stpc).abs() < (*stp - stpq).abs() {
                stpc
            } else {
                stpq
            }
        } else if (*stp - stpc).abs() > (*stp - stpq).abs() {
            stpc
        } else {
            stpq
        };
    } else {
        // Case 4: same sign, the derivative does not decrease.
        info = 4;
        bound = false;
        stpf = if *brackt {
            let theta = (*fp - *fy) * 3.0 / (*sty - *stp) + *dy + *dp;
            let s = theta.abs().max(dy.abs()).max(dp.abs());
            let t = theta / s;
            let mut gamma = s * (t * t - *dy / s * (*dp / s)).sqrt();
            if *stp > *sty {
                gamma = -gamma;
            }
            let p = gamma - *dp + theta;
            let q = gamma - *dp + gamma + *dy;
            let r = p / q;
            *stp + r * (*sty - *stp)
        } else if *stp > *stx {
            stpmax
        } else {
            stpmin
        };
    }
    // Update the interval of uncertainty.
    if *fp > *fx {
        *sty = *stp;
        *fy = *fp;
        *dy = *dp;
    } else {
        if sgnd < 0.0 {
            *sty = *stx;
            *fy = *fx;
            *dy = *dx;
        }
        *stx = *stp;
        *fx = *fp;
        *dx = *dp;
    }
    let mut stpf = stpf.min(stpmax).max(stpmin);
    if *brackt && bound {
        let lim = *stx + (*sty - *stx) * P66F;
        stpf = if *sty > *stx {
            lim.min(stpf)
        } else {
            lim.max(stpf)
        };
    }
    *stp = stpf;
    info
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
