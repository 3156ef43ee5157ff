//! Test-only oracle: the original, straightforward transcription of GCVSPL's search (`SPLC`,
//! `BANDET`, `BANSOL`, `TRINV`) that the optimised code in `gcv.rs` must reproduce bit for
//! bit. It was itself checked against OpenSim 4.6 (fixtures in tests/fixtures); the unit tests
//! in `gcv.rs` compare the fast paths (single fit, shared basis, lockstep many-column fits,
//! parallel) against it on random data in every mode.

use crate::gcv::{Band, GOLDEN, P_EPS, P_UPPER, SmoothingCriterion, knot_basis, penalty_matrix};

/// Fits like the original `GcvSpline::fit` (inputs already validated); returns the
/// coefficients and GCVSPL's WK(1..6).
pub(crate) fn reference_fit(
    x: &[f64],
    y: &[f64],
    degree: usize,
    criterion: SmoothingCriterion,
) -> (Vec<f64>, [f64; 6]) {
    let m = degree.div_ceil(2);
    let n = x.len();
    let (b, bl) = knot_basis(m, x);
    let (we, wl) = penalty_matrix(m, x);
    let el = wl / bl;
    let mut fitter = Fitter {
        m,
        n,
        y,
        b,
        we,
        el,
        bwe: Band::zeros(m, n),
        c: vec![0.0; n],
        stat: [0.0; 6],
        mode: criterion.mode(),
        val: criterion.value(),
    };
    let p = fitter.search(criterion);
    fitter.solve(p);
    (fitter.c, fitter.stat)
}

/// Working state of one fit.
struct Fitter<'a> {
    m: usize,
    n: usize,
    y: &'a [f64],
    b: Band,
    we: Band,
    el: f64,
    bwe: Band,
    c: Vec<f64>,
    /// GCVSPL's WK(1..6).
    stat: [f64; 6],
    mode: u8,
    val: f64,
}

impl Fitter<'_> {
    /// GCVSPL's search for `p`; returns the `p` of the final solve.
    fn search(&mut self, criterion: SmoothingCriterion) -> f64 {
        if let SmoothingCriterion::SmoothingParameter(p) = criterion {
            return p;
        }
        let mut r1 = 1.0 / self.el;
        let mut r2 = r1 * 2.0;
        let mut gf2 = self.solve(r2);
        // Downward: halve p while the criterion does not increase.
        loop {
            let gf1 = self.solve(r1);
            if gf1 > gf2 {
                break;
            }
            if self.stat[3] <= 0.0 {
                return r1;
            }
            r2 = r1;
            gf2 = gf1;
            r1 /= 2.0;
        }
        // Upward: double p while the criterion does not increase.
        let mut r3 = r2 * 2.0;
        let mut gf3;
        loop {
            gf3 = self.solve(r3);
            if gf3 > gf2 {
                break;
            }
            if self.stat[3] >= P_UPPER {
                return r1;
            }
            if self.stat[3].to_bits() != r3.to_bits() {
                // Clamped from above: GCVSPL would loop forever from here (same guard as the
                // fast search; see `Search::step`).
                return r1;
            }
            gf2 = gf3;
            r3 *= 2.0;
        }
        // Golden-section refinement on [r1, r2].
        r2 = r3;
        let mut alpha = (r2 - r1) / GOLDEN;
        let mut r4 = r1 + alpha;
        r3 = r2 - alpha;
        gf3 = self.solve(r3);
        let mut gf4 = self.solve(r4);
        loop {
            if gf3 <= gf4 {
                r2 = r4;
                let err = (r2 - r1) / (r1 + r2);
                if err * err + 1.0 == 1.0 || err <= 1e-6 {
                    break;
                }
                r4 = r3;
                gf4 = gf3;
                alpha /= GOLDEN;
                r3 = r2 - alpha;
                gf3 = self.solve(r3);
            } else {
                r1 = r3;
                let err = (r2 - r1) / (r1 + r2);
                if err * err + 1.0 == 1.0 || err <= 1e-6 {
                    break;
                }
                r3 = r4;
                gf3 = gf4;
                alpha /= GOLDEN;
                r4 = r1 + alpha;
                gf4 = self.solve(r4);
            }
        }
        (r1 + r2) / 2.0
    }

    /// GCVSPL's SPLC: solves `(B + p W) c = y`, fills the statistics and returns the criterion.
    fn solve(&mut self, p: f64) -> f64 {
        let (m, n) = (self.m as isize, self.n as isize);
        let mut dp = p;
        self.stat[3] = p;
        let pel = p * self.el;
        if pel < P_EPS {
            dp = P_EPS / self.el;
            self.stat[3] = 0.0;
        }
        if pel * P_EPS > 1.0 {
            dp = 1.0 / (self.el * P_EPS);
            self.stat[3] = dp;
        }
        for i in 1..=n {
            for l in -m.min(i - 1)..=m.min(n - i) {
                let v = if l.abs() == m {
                    dp * self.we.get(l, i)
                } else {
                    self.b.get(l, i) + dp * self.we.get(l, i)
                };
                self.bwe.set(l, i, v);
            }
        }
        band_lu(&mut self.bwe, m, n);
        band_solve(&self.bwe, self.y, &mut self.c, m, n);
        self.stat[2] = trace_of_inverse_product(&self.we, &mut self.bwe, m, n) * dp;
        let trn = self.stat[2] / n as f64;
        let mut esn = 0.0;
        for i in 1..=n {
            let mut dt = -self.y[(i - 1) as usize];
            for l in -(m - 1).min(i - 1)..=(m - 1).min(n - i) {
                dt += self.b.get(l, i) * self.c[(i + l - 1) as usize];
            }
            esn += dt * dt;
        }
        esn /= n as f64;
        self.stat[5] = esn / trn;
        self.stat[0] = self.stat[5] / trn;
        self.stat[1] = esn;
        if self.mode == 3 {
            self.stat[4] = esn - self.val * (trn * 2.0 - 1.0);
            self.stat[4]
        } else {
            self.stat[4] = self.stat[5] - esn;
            match self.mode {
                2 => self.stat[0],
                4 => (self.stat[2] - self.val).abs(),
                _ => 0.0,
            }
        }
    }
}

/// In-place LU decomposition without pivoting of a band matrix with `m` diagonals each side
/// (GCVSPL's BANDET): afterwards the lower part holds L (unit diagonal) and the rest U.
fn band_lu(e: &mut Band, m: isize, n: isize) {
    for i in 1..=n {
        let mut di = e.get(0, i);
        let mi = m.min(i - 1);
        if mi >= 1 {
            for k in 1..=mi {
                di -= e.get(-k, i) * e.get(k, i - k);
            }
            e.set(0, i, di);
        }
        let lm = m.min(n - i);
        for l in 1..=lm {
            let mut dl = e.get(-l, i + l);
            let km = (m - l).min(i - 1);
            if km >= 1 {
                let mut du = e.get(l, i);
                for k in 1..=km {
                    du -= e.get(-k, i) * e.get(l + k, i - k);
                    dl -= e.get(-l - k, l + i) * e.get(k, i - k);
                }
                e.set(l, i, du);
            }
            e.set(-l, i + l, dl / di);
        }
    }
}

/// Solves `L U c = y` with the factors of [`band_lu`] (GCVSPL's BANSOL for one column).
fn band_solve(e: &Band, y: &[f64], c: &mut [f64], m: isize, n: isize) {
    let ix = |i: isize| (i - 1) as usize;
    c[0] = y[0];
    for i in 2..=n {
        let mut d = y[ix(i)];
        for l in 1..=m.min(i - 1) {
            d -= e.get(-l, i) * c[ix(i - l)];
        }
        c[ix(i)] = d;
    }
    c[ix(n)] /= e.get(0, n);
    for i in (1..n).rev() {
        let mut d = c[ix(i)];
        for l in 1..=m.min(n - i) {
            d -= e.get(l, i) * c[ix(i + l)];
        }
        c[ix(i)] = d / e.get(0, i);
    }
}

/// Overwrites the band of `e` (LU factors of `A`) with the band of `A^-1` and returns
/// `trace(W A^-1)` restricted to the band (GCVSPL's TRINV, Hutchinson & de Hoog's recursion).
fn trace_of_inverse_product(w: &Band, e: &mut Band, m: isize, n: isize) -> f64 {
    let mu = m as usize;
    // Row `i` of U scaled by 1/u_ii, and column `i` of L (GCVSPL keeps them in the unused
    // corner slots of the band; separate buffers here).
    let mut upper = vec![0.0; mu + 1];
    let mut lower = vec![0.0; mu + 1];
    e.set(0, n, 1.0 / e.get(0, n));
    for i in (1..n).rev() {
        let mi = m.min(n - i);
        let mut dd = 1.0 / e.get(0, i);
        for k in 1..=mi {
            upper[k as usize] = e.get(k, i) * dd;
            lower[k as usize] = e.get(-k, k + i);
        }
        dd += dd;
        for j in (1..=mi).rev() {
            let mut du = 0.0;
            let mut dl = 0.0;
            for k in 1..=mi {
                du -= upper[k as usize] * e.get(j - k, i + k);
                dl -= lower[k as usize] * e.get(k - j, i + j);
            }
            e.set(j, i, du);
            e.set(-j, j + i, dl);
            dd -= upper[j as usize] * dl + lower[j as usize] * du;
        }
        e.set(0, i, dd / 2.0);
    }
    let mut dd = 0.0;
    for i in 1..=n {
        for k in -m.min(i - 1)..=m.min(n - i) {
            dd += w.get(k, i) * e.get(-k, k + i);
        }
    }
    dd
}
