//! The limited memory of L-BFGS-B: the correction pairs, `S'Y`, `S'S`, the middle matrix
//! (`bmv`, `formt`), their update (`matupd`) and the reduced matrix `K` of the subspace
//! minimisation (`formk`).

use super::Singular;
use super::linalg::{Mat, cholesky_upper, dot, multi_sum, trsl_upper};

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
pub(super) struct Memory {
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
    pub(super) wn: Mat,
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
    pub(super) col: usize,
    head: usize,
    itail: usize,
    pub(super) iupdat: usize,
    pub(super) theta: f64,
    pub(super) updatd: bool,
}

impl Memory {
    /// An empty memory of `m` pairs for `n` variables.
    pub(super) fn new(n: usize, m: usize) -> Self {
        Self {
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
        }
    }

    /// Column `p` of `Y` (storage order).
    fn wy_col(&self, p: usize) -> &[f64] {
        &self.wy[p * self.n..(p + 1) * self.n]
    }
    /// Column `p` of `S` (storage order).
    fn ws_col(&self, p: usize) -> &[f64] {
        &self.ws[p * self.n..(p + 1) * self.n]
    }
    /// Row `i` of `Y` (storage order of the corrections).
    pub(super) fn wy_row(&self, i: usize) -> &[f64] {
        &self.wyt[i * self.m..(i + 1) * self.m]
    }
    /// Row `i` of `S` (storage order of the corrections).
    pub(super) fn ws_row(&self, i: usize) -> &[f64] {
        &self.wst[i * self.m..(i + 1) * self.m]
    }
    /// See [`ring_runs`].
    pub(super) fn runs(&self) -> [(usize, usize, usize); 2] {
        ring_runs(self.head, self.m, self.col)
    }
    /// Storage column of the `j`-th oldest correction (`(head + j) % m` for `j < m`).
    fn ptr(&self, j: usize) -> usize {
        ring(self.head, self.m, j)
    }
    /// Discards the corrections (after a failed factorisation or line search).
    pub(super) fn refresh(&mut self) {
        self.col = 0;
        self.head = 0;
        self.theta = 1.0;
        self.iupdat = 0;
        self.updatd = false;
        self.dd_valid = 0;
    }

    /// `bmv`: `p = M v` for the 2col middle matrix, from `S'Y` and the factor of `T`.
    pub(super) fn bmv(&self, v: &[f64], p: &mut [f64]) -> Result<(), Singular> {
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
    pub(super) fn formt(&mut self) -> Result<(), usize> {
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
    pub(super) fn matupd(&mut self, d: &[f64], r: &[f64], rr: f64, dr: f64, stp: f64, dtd: f64) {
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
    pub(super) fn formk(
        &mut self,
        nsub: usize,
        ind: &[usize],
        nenter: usize,
        ileave: usize,
        indx2: &[usize],
    ) -> Result<(), usize> {
        let col = self.col;
        if col == 0 {
            // Not called with an empty memory; K is empty (the reference's factorisations
            // of order 0 succeed).
            return Ok(());
        }
        let upcl = if self.updatd {
            self.formk_new_pair(nsub, ind);
            col - 1
        } else {
            col
        };
        self.formk_free_set_change(upcl, &indx2[..nenter], &indx2[ileave..self.n]);
        self.formk_factor()
    }

    /// The first part of `formk` after an update of the memory: `wn1` shifted when the
    /// memory was full, then its rows and column for the newest pair, summed over the free
    /// (`ind[..nsub]`) or active (`ind[nsub..]`) variables.
    fn formk_new_pair(&mut self, nsub: usize, ind: &[usize]) {
        let (n, m, col, head) = (self.n, self.m, self.col, self.head);
        let ptr = |j: usize| ring(head, m, j);
        let wn1 = &mut self.wn1;
        let ld1 = wn1.ld;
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
    }

    /// The second part of `formk`: the old parts of blocks (1,1), (2,2) and (2,1) of `wn1`
    /// (its first `upcl` pairs) for the variables that `enter` and `leave` the free set.
    fn formk_free_set_change(&mut self, upcl: usize, enter: &[usize], leave: &[usize]) {
        let (n, m, head) = (self.n, self.m, self.head);
        let ptr = |j: usize| ring(head, m, j);
        let (wy, ws) = (&self.wy, &self.ws);
        let ycol = |p: usize| &wy[p * n..(p + 1) * n];
        let scol = |p: usize| &ws[p * n..(p + 1) * n];
        let wn1 = &mut self.wn1;
        let ld1 = wn1.ld;
        // Old parts of blocks (1,1), (2,2) and (2,1), for the changed free set; each element
        // is updated on its own, so the loops run down the columns.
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
    }

    /// The last part of `formk`: `K` assembled from `wn1`, `S'Y` and `theta`, and its
    /// factor `LL'` of block (1,1), `L^-1 (-L_a' + R_z')` in block (1,2) and the factor of the
    /// Schur complement in block (2,2), in `wn`. Returns the status of the last
    /// factorisation.
    fn formk_factor(&mut self) -> Result<(), usize> {
        let (m, col, theta) = (self.m, self.col, self.theta);
        let ld1 = self.wn1.ld;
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
