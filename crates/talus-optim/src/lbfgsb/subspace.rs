//! The subspace minimisation of L-BFGS-B: the reduced gradient at the Cauchy point
//! (`cmprlb`) and the Newton step of the quadratic model over the free variables (`subsm`).

use super::linalg::trsl_upper;
use super::memory::Memory;
use super::{Bounds, FreeSet, Nbd, Singular, Work};

/// `cmprlb`: the reduced gradient `r = -theta (z - x) - g - W M c` of the model at the
/// Cauchy point `z`, over the free variables (`r[..nfree]`; `-g` over all variables for an
/// unconstrained problem). `c` is `cauchy`'s `wa_c`; `wa_p` and `wbp` are overwritten.
pub(super) fn reduced_gradient(
    x: &[f64],
    constrained: bool,
    free: &FreeSet,
    w: &mut Work,
    mem: &Memory,
) -> Result<(), Singular> {
    let (n, nfree, index) = (x.len(), free.nfree, &free.index);
    let (r, g, z) = (&mut w.r, &w.g, &w.z);
    let col = mem.col;
    if !constrained && col > 0 {
        for i in 0..n {
            r[i] = -g[i];
        }
        return Ok(());
    }
    for i in 0..nfree {
        let k = index[i];
        r[i] = -mem.theta * (z[k] - x[k]) - g[k];
    }
    mem.bmv(&w.wa_c[..2 * col], &mut w.wa_p[..2 * col])?;
    // r_i + sum_j (Y(k, j) a1_j + S(k, j) a2_j), j in ring order.
    let (a1s, a2s) = (&w.wa_p[..col], &mut w.wbp[..col]);
    for (a2, &x) in a2s.iter_mut().zip(&w.wa_p[col..2 * col]) {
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
    Ok(())
}

/// `subsm`: the subspace Newton step for the free variables `free.index[..nfree]` from the
/// Cauchy point `z` (updated), from the reduced gradient in `r[..nfree]` (the step on
/// exit), truncated at the first bound it meets. `wa_p` is scratch. `Err` if `K` is
/// singular.
pub(super) fn subsm(
    free: &FreeSet,
    b: &Bounds,
    w: &mut Work,
    mem: &Memory,
) -> Result<(), Singular> {
    let nsub = free.nfree;
    if nsub == 0 {
        return Ok(());
    }
    let (l, u, nbd) = (b.l, b.u, &b.nbd);
    let (x, d, wv) = (&mut w.z, &mut w.r[..nsub], &mut w.wa_p);
    let ind = &free.index[..nsub];
    let (col, theta) = (mem.col, mem.theta);
    let col2 = 2 * col;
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
