//! Woltring's generalized cross-validation (GCV) smoothing spline, as OpenSim uses it.
//!
//! A [`GcvSpline`] of odd degree `2m - 1` (half order `m`) is the natural smoothing spline of
//! Woltring (1986) through `n >= 2m` points `(x_i, y_i)`: it minimises
//!
//! ```text
//!     sum_i (y_i - s(x_i))^2  +  p * integral (s^(m)(x))^2 dx
//! ```
//!
//! over natural splines `s` with knots at the `x_i`. The spline is represented by `n`
//! coefficients `c_j` of the B-spline-like basis of GCVSPL (Woltring's normalisation): with `B`
//! the band matrix of the basis functions at the knots and `W` the band matrix of the penalty
//! (divided differences of order `m`), the coefficients solve `(B + p W) c = y`.
//!
//! The smoothing parameter `p` is chosen as in GCVSPL (Woltring 1986, "A FORTRAN package for
//! generalized, cross-validatory spline smoothing and differentiation", Adv. Eng. Software
//! 8(2):104-113), which Simbody's `SplineFitter` wraps and OpenSim's `GCVSpline` calls:
//! starting from `p = 1/el` (`el` = mean |W| / mean |B|), `p` is halved while the criterion does
//! not increase, then doubled while it does not increase, then refined by golden-section search
//! on the bracket until the relative width is below 1e-6. `p * el` is clamped to
//! `[1e-15, 1e15]`.
//!
//! The arithmetic follows GCVSPL operation for operation (same loops, same order of sums and
//! products) so that a fit reproduces OpenSim's to the last bit on the same machine: this
//! matters because OpenSim's default (error variance 0) lets the search run into the lower
//! clamp, where the criterion is rounding noise and any change in rounding can change the path.

use crate::error::{Result, SignalError, check_finite, check_increasing};

/// Lower clamp of `p * el` (GCVSPL's `EPS`).
const P_EPS: f64 = 1e-15;
/// Golden ratio constant exactly as written in GCVSPL.
const GOLDEN: f64 = 1.618033983;
/// Upper limit of `p` at which the upward search stops (GCVSPL's `1/EPS` written as in simbody).
const P_UPPER: f64 = 999_999_999_999_999.9; // = simbody's 999999999999999.88 (both round to ...999.875)

/// How the smoothing parameter `p` is chosen (GCVSPL's `MD`, positive values).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SmoothingCriterion {
    /// Use this `p` (>= 0) as is (GCVSPL mode 1, `SplineFitter::fitForSmoothingParameter`).
    SmoothingParameter(f64),
    /// Minimise the generalized cross-validation function (mode 2, `fitFromGCV`). OpenSim uses it
    /// when a `GCVSpline` is given a negative error variance.
    GeneralizedCrossValidation,
    /// Known error variance `v >= 0` of the data (mode 3, `fitFromErrorVariance`). OpenSim's
    /// default everywhere (coordinates, resampling, external loads) is `ErrorVariance(0.0)`,
    /// which drives `p` to its lower clamp `1e-15 / el`: an almost interpolating spline.
    ErrorVariance(f64),
    /// Known number of degrees of freedom of the residual, `0 <= dof <= n - m` (mode 4,
    /// `fitFromDOF`).
    DegreesOfFreedom(f64),
}

impl SmoothingCriterion {
    fn mode(self) -> u8 {
        match self {
            Self::SmoothingParameter(_) => 1,
            Self::GeneralizedCrossValidation => 2,
            Self::ErrorVariance(_) => 3,
            Self::DegreesOfFreedom(_) => 4,
        }
    }
    fn value(self) -> f64 {
        match self {
            Self::SmoothingParameter(v) | Self::ErrorVariance(v) | Self::DegreesOfFreedom(v) => v,
            Self::GeneralizedCrossValidation => 0.0,
        }
    }
}

/// Statistics of the final fit (GCVSPL's `WK(1..6)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitStatistics {
    /// Generalized cross-validation value `(esn / trn) / trn`.
    pub gcv: f64,
    /// Mean squared residual `esn = sum (y_i - s(x_i))^2 / n`.
    pub mean_squared_residual: f64,
    /// Estimated degrees of freedom of the residual, `tr(p W (B + p W)^-1)`.
    pub residual_dof: f64,
    /// Smoothing parameter used, as GCVSPL reports it (0 when clamped from below).
    pub smoothing_parameter: f64,
    /// Estimated true mean squared error (GCVSPL's `WK(5)`).
    pub true_mse: f64,
    /// Estimated error variance `esn / trn` (GCVSPL's `WK(6)`).
    pub error_variance: f64,
}

/// A fitted Woltring natural spline: knots `x`, coefficients, degree. Evaluate it with
/// [`GcvSpline::value`] / [`GcvSpline::derivative`]; outside `[x_0, x_{n-1}]` it continues as
/// the natural extension (a polynomial of degree `m - 1`), as Simbody's `Spline` does.
#[derive(Debug, Clone, PartialEq)]
pub struct GcvSpline {
    half_order: usize,
    x: Vec<f64>,
    coefficients: Vec<f64>,
    stats: FitStatistics,
}

/// Band matrix of `n` rows with `w` diagonals on each side, stored row after row as GCVSPL does:
/// entry `(l, i)` (1-based row `i`, diagonal offset `l` in `-w..=w`) is element `(i, i + l)`.
#[derive(Debug, Clone)]
struct Band {
    w: usize,
    data: Vec<f64>,
}

impl Band {
    fn zeros(w: usize, n: usize) -> Self {
        Self {
            w,
            data: vec![0.0; n * (2 * w + 1)],
        }
    }
    #[inline]
    fn idx(&self, l: isize, i: isize) -> usize {
        debug_assert!(l.unsigned_abs() <= self.w && i >= 1);
        (i - 1) as usize * (2 * self.w + 1) + (l + self.w as isize) as usize
    }
    #[inline]
    fn get(&self, l: isize, i: isize) -> f64 {
        self.data[self.idx(l, i)]
    }
    #[inline]
    fn set(&mut self, l: isize, i: isize, v: f64) {
        let k = self.idx(l, i);
        self.data[k] = v;
    }
    /// Mean of |entries| over all `n (2w + 1)` slots, divided by `n`.
    fn mean_abs(&self, n: usize) -> f64 {
        let mut s = 0.0;
        for v in &self.data {
            s += v.abs();
        }
        s / n as f64
    }
}

impl GcvSpline {
    /// Fits a spline of odd `degree` (1, 3, 5 or 7) to `(x, y)` with unit weights.
    ///
    /// * `x`: strictly increasing abscissae (e.g. time in s), length `n >= degree + 1`.
    /// * `y`: ordinates, length `n`.
    /// * `criterion`: how the smoothing parameter is chosen.
    ///
    /// Errors: [`SignalError::InvalidDegree`], [`SignalError::LengthMismatch`],
    /// [`SignalError::TooFewSamples`], [`SignalError::NotIncreasing`],
    /// [`SignalError::NonFinite`], [`SignalError::InvalidParameter`] (negative `p` or variance,
    /// `dof` outside `[0, n - m]`).
    pub fn fit(x: &[f64], y: &[f64], degree: usize, criterion: SmoothingCriterion) -> Result<Self> {
        if degree.is_multiple_of(2) || !(1..=7).contains(&degree) {
            return Err(SignalError::InvalidDegree(degree));
        }
        let m = degree.div_ceil(2);
        let n = x.len();
        if y.len() != n {
            return Err(SignalError::LengthMismatch {
                what: "GCV spline ordinates".into(),
                expected: n,
                found: y.len(),
            });
        }
        if n < 2 * m {
            return Err(SignalError::TooFewSamples {
                what: "GCV spline",
                needed: 2 * m,
                found: n,
            });
        }
        check_finite("GCV spline abscissae", x)?;
        check_finite("GCV spline ordinates", y)?;
        check_increasing("GCV spline", x)?;
        let val = criterion.value();
        let bad = match criterion {
            SmoothingCriterion::SmoothingParameter(p) => !(p >= 0.0 && p.is_finite()),
            SmoothingCriterion::ErrorVariance(v) => !(v >= 0.0 && v.is_finite()),
            SmoothingCriterion::DegreesOfFreedom(d) => !(d >= 0.0 && d <= (n - m) as f64),
            SmoothingCriterion::GeneralizedCrossValidation => false,
        };
        if bad {
            return Err(SignalError::InvalidParameter {
                name: "smoothing criterion value",
                value: val,
                expected: "p >= 0, error variance >= 0, or 0 <= dof <= n - m",
            });
        }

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
            val,
        };
        let p = fitter.search(criterion);
        fitter.solve(p);
        let s = fitter.stat;
        Ok(Self {
            half_order: m,
            x: x.to_vec(),
            coefficients: fitter.c,
            stats: FitStatistics {
                gcv: s[0],
                mean_squared_residual: s[1],
                residual_dof: s[2],
                smoothing_parameter: s[3],
                true_mse: s[4],
                error_variance: s[5],
            },
        })
    }

    /// Fits the spline exactly as `OpenSim::GCVSpline(degree, n, x, y)` does with its default
    /// error variance 0 (used by `GCVSplineSet(5, storage)` for coordinates, by
    /// `Storage::resample` and by `ExternalForce` for loads). Same inputs and errors as
    /// [`GcvSpline::fit`].
    pub fn opensim(x: &[f64], y: &[f64], degree: usize) -> Result<Self> {
        Self::fit(x, y, degree, SmoothingCriterion::ErrorVariance(0.0))
    }

    /// Degree `2m - 1` of the spline.
    pub fn degree(&self) -> usize {
        2 * self.half_order - 1
    }

    /// Knots (the abscissae the spline was fitted to).
    pub fn x(&self) -> &[f64] {
        &self.x
    }

    /// GCVSPL coefficients (same numbers as `OpenSim::GCVSpline::getCoefficients()`).
    pub fn coefficients(&self) -> &[f64] {
        &self.coefficients
    }

    /// Statistics of the fit.
    pub fn stats(&self) -> FitStatistics {
        self.stats
    }

    /// Value of the spline at `t` (same unit as the ordinates).
    pub fn value(&self, t: f64) -> f64 {
        self.derivative(0, t)
    }

    /// `order`-th derivative at `t` (unit of y per unit of x^order); `order = 0` is the value.
    /// Derivatives above the degree are 0. Same algorithm as GCVSPL's `SPLDER`.
    pub fn derivative(&self, order: usize, t: f64) -> f64 {
        evaluate(self.half_order, &self.x, &self.coefficients, t, order)
    }
}

/// Values at the knots of GCVSPL's basis functions: returns the band matrix `B` (`m - 1`
/// diagonals each side) and the mean |B| (`bl`).
fn knot_basis(m: usize, x: &[f64]) -> (Band, f64) {
    let n = x.len();
    let w = m - 1;
    let mut b = Band::zeros(w, n);
    if m == 1 {
        for i in 1..=n as isize {
            b.set(0, i, 1.0);
        }
        return (b, 1.0);
    }
    let ni = n as isize;
    let mi = m as isize;
    let wi = w as isize;
    let m2 = 2 * mi;
    let xa = |j: isize| x[(j - 1) as usize];
    // q[j], j in -(m-1)..=m, stored at j + m - 1.
    let mut q = vec![0.0; 2 * m];
    let qi = |j: isize| (j + wi) as usize;
    for l in 1..=ni {
        q.fill(0.0);
        q[qi(wi)] = if l != 1 && l != ni {
            1.0 / (xa(l + 1) - xa(l - 1))
        } else {
            1.0
        };
        let arg = xa(l);
        for i in 3..=m2 {
            let mut ir = mi + 1 - i;
            let mut v = q[qi(ir)];
            if l < i {
                for j in (l + 1)..=i {
                    let u = v;
                    v = q[qi(ir + 1)];
                    q[qi(ir)] = u + (xa(j) - arg) * v;
                    ir += 1;
                }
            }
            let j1 = (l - i + 1).max(1);
            let j2 = (l - 1).min(ni - i);
            if j1 <= j2 {
                if i < m2 {
                    for j in j1..=j2 {
                        let y = xa(i + j);
                        let u = v;
                        v = q[qi(ir + 1)];
                        q[qi(ir)] = u + (v - u) * (y - arg) / (y - xa(j));
                        ir += 1;
                    }
                } else {
                    for j in j1..=j2 {
                        let u = v;
                        v = q[qi(ir + 1)];
                        q[qi(ir)] = (arg - xa(j)) * u + (xa(i + j) - arg) * v;
                        ir += 1;
                    }
                }
            }
            let nmip1 = ni - i + 1;
            if nmip1 < l {
                for j in nmip1..l {
                    let u = v;
                    v = q[qi(ir + 1)];
                    q[qi(ir)] = (arg - xa(j)) * u + v;
                    ir += 1;
                }
            }
        }
        for j in -wi..=wi {
            b.set(j, l, q[qi(j)]);
        }
    }
    // Slots outside the matrix (top-left and bottom-right corners).
    for i in 1..=wi {
        for k in i..=wi {
            b.set(-k, i, 0.0);
            b.set(k, ni + 1 - i, 0.0);
        }
    }
    let bl = b.mean_abs(n);
    (b, bl)
}

/// GCVSPL's penalty matrix `W` (`m` diagonals each side; column `j` holds the weights of the
/// divided difference of order `2m` around `x_j`, scaled), for unit data weights. Returns `W`
/// and the mean |W|.
fn penalty_matrix(m: usize, x: &[f64]) -> (Band, f64) {
    let n = x.len();
    let mut we = Band::zeros(m, n);
    let ni = n as isize;
    let mi = m as isize;
    let m2 = 2 * mi;
    let m2p1 = m2 + 1;
    let nm = ni - mi;
    let xa = |j: isize| x[(j - 1) as usize];
    let mut f1: f64 = -1.0;
    if m != 1 {
        for i in 2..=mi {
            f1 = -f1 * i as f64;
        }
        for i in (mi + 1)..m2 {
            f1 *= i as f64;
        }
    }
    // `slot` walks the storage linearly (0-based); +2m moves one row down and one diagonal to
    // the left, i.e. down the same column.
    let mut i1 = 1;
    let mut i2 = mi;
    let mut start = mi; // 0-based slot of element (1, 1)
    for j in 1..=ni {
        let mut inc = m2p1;
        let f = if j > nm {
            f1 = -f1;
            f1
        } else if j < mi + 1 {
            inc = 1;
            f1
        } else {
            f1 * (xa(j + mi) - xa(j - mi))
        };
        if j > mi + 1 {
            i1 += 1;
        }
        if i2 < ni {
            i2 += 1;
        }
        let mut slot = start;
        for r in i1..=i2 {
            let y = xa(r);
            let mut ff = f;
            for i in i1..=i2 {
                if i != r {
                    ff /= y - xa(i);
                }
            }
            we.data[slot as usize] = ff;
            slot += m2;
        }
        start += inc;
    }
    for i in 1..=mi {
        for l in -mi..=-i {
            we.set(l, i, 0.0);
            we.set(-l, ni + 1 - i, 0.0);
        }
    }
    let el = we.mean_abs(n);
    (we, el)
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

/// Derivative of order `ider` at `t` of the natural spline of half order `m` with knots `x` and
/// GCVSPL coefficients `c` (GCVSPL's SPLDER): the `2m` coefficients around `t` are differenced
/// `ider` times, then a de Boor-like recursion on the knots gives the value.
fn evaluate(m: usize, x: &[f64], c: &[f64], t: f64, ider: usize) -> f64 {
    let m2 = 2 * m as isize;
    let mi = m as isize;
    let ider = ider.min(m2 as usize) as isize;
    let k = m2 - ider;
    if k < 1 {
        return 0.0;
    }
    let n = x.len() as isize;
    let xa = |j: isize| x[(j - 1) as usize];
    // Knot interval: number of knots <= t (0 left of the data, n at or right of the last knot).
    let l = x.partition_point(|&xi| xi <= t) as isize;
    // q[1..=2m] (index 0 unused).
    let mut q = [0.0_f64; 17];
    for j in (l + 1)..=(l + m2) {
        q[(j - l) as usize] = if j > mi && j <= n + mi {
            c[(j - mi - 1) as usize]
        } else {
            0.0
        };
    }
    let qa = |q: &[f64; 17], j: isize| q[j as usize];
    if ider > 0 {
        let mut jl = l + 1 - m2;
        let ml = m2 - l;
        let mut ii = n - m2;
        for i in 1..=ider {
            jl += 1;
            ii += 1;
            let j1 = jl.max(1);
            let j2 = l.min(ii);
            let span = m2 - i;
            for j in (j1..=j2).rev() {
                let jm = ml + j;
                q[jm as usize] = (qa(&q, jm) - qa(&q, jm - 1)) / (xa(j + span) - xa(j));
            }
            if jl < 1 {
                for j in ((i + 1)..=ml).rev() {
                    q[j as usize] = -qa(&q, j - 1);
                }
            }
        }
        for j in 1..=k {
            q[j as usize] = qa(&q, j + ider);
        }
    }
    let nk = n - k;
    let lk1 = l - k + 1;
    for i in 1..k {
        let nki = nk + i;
        let mut ir = k;
        let mut jj = l;
        let ki = k - i;
        for _ in (nki + 1)..=l {
            q[ir as usize] = qa(&q, ir - 1) + (t - xa(jj)) * qa(&q, ir);
            jj -= 1;
            ir -= 1;
        }
        let lk1i = lk1 + i;
        let j1 = lk1i.max(1);
        let j2 = l.min(nki);
        for _ in j1..=j2 {
            let xjki = xa(jj + ki);
            let z = qa(&q, ir);
            q[ir as usize] = z + (xjki - t) * (qa(&q, ir - 1) - z) / (xjki - xa(jj));
            ir -= 1;
            jj -= 1;
        }
        if lk1i <= 0 {
            jj = ki;
            for _ in 1..=(1 - lk1i) {
                q[ir as usize] += (xa(jj) - t) * qa(&q, ir - 1);
                jj -= 1;
                ir -= 1;
            }
        }
    }
    let mut z = qa(&q, k);
    if ider > 0 {
        for j in k..m2 {
            z *= j as f64;
        }
    }
    z
}
