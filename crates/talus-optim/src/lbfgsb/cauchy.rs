//! The generalised Cauchy point of L-BFGS-B (`cauchy`, with the breakpoint heap `hpsolb`):
//! the first local minimiser of the quadratic model along the projected steepest-descent
//! path `P(x - t g)`, `t >= 0`.

use super::linalg::{axpy, dot};
use super::memory::Memory;
use super::{Bounds, EPSMCH, FreeSet, Singular, Where, Work};
use crate::num::std_max;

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

/// What the first pass of `cauchy` found: `nbreak` breakpoints (in `t[..nbreak]`, their
/// variables in `iorder[..nbreak]`), the least at `ibkmin` (`bkmin`), the `nfree` variables
/// without one (`iorder[nfree..]`), the slope `f1 = -d.d` of the path at 0, and whether the
/// path is bounded (`bnded`: no free variable moves without a breakpoint).
struct Breakpoints {
    nbreak: usize,
    nfree: usize,
    ibkmin: usize,
    bkmin: f64,
    f1: f64,
    bnded: bool,
}

/// `cauchy`: the generalised Cauchy point `xcp` (`w.z`) along the projected steepest descent
/// path from `x`, with `p = W'd` and `c = W'(xcp - x)` left in `w.wa_p`, `w.wa_c` for
/// `cmprlb`. Updates `free.iwhere` (`free.indx2` holds the breakpoint order, `w.t` the
/// breakpoints); `w.d` ends as the unfinished part of `-g`. `Err` if the middle matrix is
/// singular.
pub(super) fn cauchy(
    x: &[f64],
    b: &Bounds,
    free: &mut FreeSet,
    w: &mut Work,
    mem: &Memory,
    sbgnrm: f64,
) -> Result<(), Singular> {
    let n = x.len();
    let xcp = &mut w.z;
    if sbgnrm <= 0.0 {
        xcp.copy_from_slice(x);
        return Ok(());
    }
    let (col, theta) = (mem.col, mem.theta);
    let col2 = 2 * col;
    let (iorder, iwhere) = (&mut free.indx2, &mut free.iwhere);
    let (t, d, p, c, v) = (&mut w.t, &mut w.d, &mut w.wa_p, &mut w.wa_c, &mut w.v);
    let bp = collect_breakpoints(x, b, &w.g, iorder, iwhere, t, d, mem, p);
    if theta != 1.0 {
        for pj in &mut p[col..col2] {
            *pj *= theta;
        }
    }
    xcp.copy_from_slice(x);
    if bp.nbreak == 0 && bp.nfree == n {
        return Ok(());
    }
    c[..col2].iter_mut().for_each(|v| *v = 0.0);
    let mut f2 = -theta * bp.f1;
    let f2_org = f2;
    if col > 0 {
        mem.bmv(&p[..col2], &mut v[..col2])?;
        f2 -= dot(&v[..col2], &p[..col2]);
    }
    let walk = Walk {
        x,
        b,
        mem,
        iorder,
        iwhere,
        t,
        d,
        xcp,
        p,
        c,
        wbp: &mut w.wbp,
        v,
    };
    walk.run(&bp, f2, f2_org)
}

/// The first pass of `cauchy`: the status of every variable at `x`, `d = -g` over the
/// variables that can move (0 elsewhere), `p = W'd` (its `S` part not yet scaled by
/// `theta`) and the breakpoints `t` with their variables in `iorder`.
fn collect_breakpoints(
    x: &[f64],
    b: &Bounds,
    g: &[f64],
    iorder: &mut [usize],
    iwhere: &mut [Where],
    t: &mut [f64],
    d: &mut [f64],
    mem: &Memory,
    p: &mut [f64],
) -> Breakpoints {
    let (l, u, nbd) = (b.l, b.u, &b.nbd);
    let n = x.len();
    let col = mem.col;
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
    Breakpoints {
        nbreak,
        nfree,
        ibkmin,
        bkmin,
        f1,
        bnded,
    }
}

/// The second pass of `cauchy`: the walk along the piecewise-linear path from breakpoint
/// to breakpoint, each variable fixed at its bound as its breakpoint is passed, until the
/// minimiser of the model on a segment lies inside it.
struct Walk<'a> {
    x: &'a [f64],
    b: &'a Bounds<'a>,
    mem: &'a Memory,
    iorder: &'a mut [usize],
    iwhere: &'a mut [Where],
    t: &'a mut [f64],
    d: &'a mut [f64],
    xcp: &'a mut [f64],
    p: &'a mut [f64],
    c: &'a mut [f64],
    wbp: &'a mut [f64],
    v: &'a mut [f64],
}

impl Walk<'_> {
    /// Walks from the first and second derivatives `bp.f1`, `f2` of the model along the path
    /// at 0 (`f2_org`: `f2` without the limited-memory term, for the safeguard
    /// `f2 >= eps f2_org`) and leaves the Cauchy point in `xcp`, `c = W'(xcp - x)`.
    fn run(self, bp: &Breakpoints, mut f2: f64, f2_org: f64) -> Result<(), Singular> {
        let Self {
            x,
            b,
            mem,
            iorder,
            iwhere,
            t,
            d,
            xcp,
            p,
            c,
            wbp,
            v,
        } = self;
        let (l, u) = (b.l, b.u);
        let n = x.len();
        let (col, theta) = (mem.col, mem.theta);
        let col2 = 2 * col;
        let Breakpoints {
            nbreak,
            ibkmin,
            bkmin,
            mut f1,
            bnded,
            ..
        } = *bp;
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
}

#[cfg(test)]
mod tests {
    use super::*;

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
