//! The dense linear algebra of L-BFGS-B in the floating-point order of the reference BLAS
//! and LAPACK (sequential `ddot`/`daxpy`, unblocked `dpotf2`, LINPACK `dtrsl`).

use super::Singular;

/// Sequential dot product (reference BLAS `ddot`).
pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut s = 0.0;
    for (x, y) in a.iter().zip(b) {
        s += x * y;
    }
    s
}

/// `y += a x` (reference BLAS `daxpy`, which returns at once when `a == 0`).
pub(super) fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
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
pub(super) fn multi_sum<U: Copy, F: Fn(U, f64) -> f64>(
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
pub(super) struct Mat {
    pub(super) ld: usize,
    pub(super) a: Vec<f64>,
}

impl Mat {
    pub(super) fn new(ld: usize) -> Self {
        Self {
            ld,
            a: vec![0.0; ld * ld],
        }
    }
    pub(super) fn at(&self, i: usize, j: usize) -> f64 {
        self.a[i + j * self.ld]
    }
    pub(super) fn set(&mut self, i: usize, j: usize, v: f64) {
        self.a[i + j * self.ld] = v;
    }
    /// Rows `r0..r0 + len` of column `j`.
    pub(super) fn col(&self, r0: usize, j: usize, len: usize) -> &[f64] {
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
pub(super) fn cholesky_upper(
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
pub(super) fn trsl_upper(
    t: &[f64],
    ld: usize,
    n: usize,
    b: &mut [f64],
    transposed: bool,
) -> Result<(), Singular> {
    let at = |i: usize, j: usize| t[i + j * ld];
    let col = |j: usize, len: usize| &t[j * ld..j * ld + len];
    if t.iter().step_by(ld + 1).take(n).any(|&d| d == 0.0) {
        return Err(Singular);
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
