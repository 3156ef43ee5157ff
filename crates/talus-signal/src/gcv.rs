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
pub(crate) const P_EPS: f64 = 1e-15;
/// Golden ratio constant exactly as written in GCVSPL.
pub(crate) const GOLDEN: f64 = 1.618033983;
/// Upper limit of `p` at which the upward search stops (GCVSPL's `1/EPS` written as in simbody).
pub(crate) const P_UPPER: f64 = 999_999_999_999_999.9; // = simbody's 999999999999999.88 (both round to ...999.875)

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
    pub(crate) fn mode(self) -> u8 {
        match self {
            Self::SmoothingParameter(_) => 1,
            Self::GeneralizedCrossValidation => 2,
            Self::ErrorVariance(_) => 3,
            Self::DegreesOfFreedom(_) => 4,
        }
    }
    pub(crate) fn value(self) -> f64 {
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
pub(crate) struct Band {
    w: usize,
    data: Vec<f64>,
}

impl Band {
    pub(crate) fn zeros(w: usize, n: usize) -> Self {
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
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) fn get(&self, l: isize, i: isize) -> f64 {
        self.data[self.idx(l, i)]
    }
    #[inline]
    pub(crate) fn set(&mut self, l: isize, i: isize, v: f64) {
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
        let m = validate(x, y, degree, criterion)?;
        let basis = GcvBasis::build(m, x);
        let mut out = basis.fit_chunk(&[y], criterion, &FactorCache::new(&basis, CACHE_ENTRIES));
        Ok(out.remove(0))
    }

    /// Fits one spline per column of `columns` (all on the abscissae `x`), bit-identical to
    /// calling [`GcvSpline::fit`] on each column, but much faster: the basis is built once
    /// ([`GcvBasis`]), band factorizations are shared between columns, and the columns run on
    /// rayon's thread pool ([`Execution::Parallel`]).
    ///
    /// * `x`: strictly increasing abscissae, length `n >= degree + 1`; `columns[k]`: ordinates
    ///   of spline `k`, length `n`.
    ///
    /// Errors: those of [`GcvSpline::fit`] for the first failing column, checked in the same
    /// order. An empty `columns` gives an empty result without checking `x`.
    pub fn fit_many<C: AsRef<[f64]> + Sync>(
        x: &[f64],
        columns: &[C],
        degree: usize,
        criterion: SmoothingCriterion,
    ) -> Result<Vec<Self>> {
        Self::fit_many_with(x, columns, degree, criterion, Execution::Parallel)
    }

    /// [`GcvSpline::fit_many`] with an explicit [`Execution`] (results do not depend on it).
    pub fn fit_many_with<C: AsRef<[f64]> + Sync>(
        x: &[f64],
        columns: &[C],
        degree: usize,
        criterion: SmoothingCriterion,
        execution: Execution,
    ) -> Result<Vec<Self>> {
        let Some(first) = columns.first() else {
            return Ok(Vec::new());
        };
        let m = validate(x, first.as_ref(), degree, criterion)?;
        let basis = GcvBasis::build(m, x);
        for c in &columns[1..] {
            basis.check_column(c.as_ref(), criterion)?;
        }
        let cols: Vec<&[f64]> = columns.iter().map(|c| c.as_ref()).collect();
        Ok(basis.fit_checked(&cols, criterion, execution))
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

/// Half order `m` of an odd degree `2m - 1` in 1..=7.
fn check_degree(degree: usize) -> Result<usize> {
    if degree.is_multiple_of(2) || !(1..=7).contains(&degree) {
        return Err(SignalError::InvalidDegree(degree));
    }
    Ok(degree.div_ceil(2))
}

/// Checks the criterion's value for `n` points of half order `m`.
fn check_criterion(criterion: SmoothingCriterion, n: usize, m: usize) -> Result<()> {
    let bad = match criterion {
        SmoothingCriterion::SmoothingParameter(p) => !(p >= 0.0 && p.is_finite()),
        SmoothingCriterion::ErrorVariance(v) => !(v >= 0.0 && v.is_finite()),
        SmoothingCriterion::DegreesOfFreedom(d) => !(d >= 0.0 && d <= (n - m) as f64),
        SmoothingCriterion::GeneralizedCrossValidation => false,
    };
    if bad {
        return Err(SignalError::InvalidParameter {
            name: "smoothing criterion value",
            value: criterion.value(),
            expected: "p >= 0, error variance >= 0, or 0 <= dof <= n - m",
        });
    }
    Ok(())
}

/// The checks of [`GcvSpline::opensim`] on one column (for callers that fit many columns at
/// once but must report the first failing column's error exactly as one-by-one fits would).
pub(crate) fn validate_column_fit(x: &[f64], y: &[f64], degree: usize) -> Result<()> {
    validate(x, y, degree, SmoothingCriterion::ErrorVariance(0.0)).map(|_| ())
}

/// All input checks of [`GcvSpline::fit`], in its order; returns the half order.
fn validate(x: &[f64], y: &[f64], degree: usize, criterion: SmoothingCriterion) -> Result<usize> {
    let m = check_degree(degree)?;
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
    check_criterion(criterion, n, m)?;
    Ok(m)
}

/// Values at the knots of GCVSPL's basis functions: returns the band matrix `B` (`m - 1`
/// diagonals each side) and the mean |B| (`bl`).
pub(crate) fn knot_basis(m: usize, x: &[f64]) -> (Band, f64) {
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
pub(crate) fn penalty_matrix(m: usize, x: &[f64]) -> (Band, f64) {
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

/// Budget of the factorization cache of one many-column fit (bytes of LU factors kept).
const CACHE_BYTES: usize = 32 << 20;
/// At most this many factorizations are kept (oldest dropped first).
const CACHE_ENTRIES: usize = 64;

/// LU factors of `B + dp W` and `trace(dp W (B + dp W)^-1)`: everything of GCVSPL's `SPLC`
/// that depends on the abscissae and `dp` only, not on the ordinates.
#[derive(Debug)]
struct Factor {
    /// Band LU factors (GCVSPL's BANDET result), row stride `2m + 1`.
    lu: Vec<f64>,
    /// GCVSPL's WK(3) = TRINV trace times `dp`.
    stat2: f64,
}

/// `p` as GCVSPL's SPLC clamps it: returns `(dp, WK(4))`.
#[inline]
fn clamp_p(p: f64, el: f64) -> (f64, f64) {
    let mut dp = p;
    let mut stat3 = p;
    let pel = p * el;
    if pel < P_EPS {
        dp = P_EPS / el;
        stat3 = 0.0;
    }
    if pel * P_EPS > 1.0 {
        dp = 1.0 / (el * P_EPS);
        stat3 = dp;
    }
    (dp, stat3)
}

/// The part of a GCV fit that depends only on the abscissae and the degree: the basis matrix
/// `B` at the knots, the penalty matrix `W` and their scale ratio `el`. Build it once per time
/// grid and fit any number of ordinate columns with [`GcvBasis::fit`] /
/// [`GcvBasis::fit_many`]; the results are bit-identical to [`GcvSpline::fit`] on each column.
///
/// [`GcvBasis::fit_many`] also shares the band factorizations of `B + p W` between columns
/// (they depend on `p` only, and GCVSPL's search visits the same `p` ladder for every column)
/// and runs the columns' searches in lockstep so that one triangular solve serves many columns.
#[derive(Debug, Clone)]
pub struct GcvBasis {
    m: usize,
    x: Vec<f64>,
    b: Band,
    we: Band,
    el: f64,
}

/// How [`GcvBasis::fit_many`] runs. Both give bit-identical results.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Execution {
    /// On the calling thread only.
    Sequential,
    /// Columns split over rayon's current thread pool (one chunk per thread). Inside a
    /// `ThreadPool::install` with one thread, or with `RAYON_NUM_THREADS=1`, this is sequential.
    #[default]
    Parallel,
}

impl GcvBasis {
    /// Precomputes the basis for abscissae `x` and odd `degree` (1, 3, 5 or 7).
    ///
    /// * `x`: strictly increasing abscissae (e.g. time in s), length `n >= degree + 1`.
    ///
    /// Errors: [`SignalError::InvalidDegree`], [`SignalError::TooFewSamples`],
    /// [`SignalError::NonFinite`], [`SignalError::NotIncreasing`].
    pub fn new(x: &[f64], degree: usize) -> Result<Self> {
        let m = check_degree(degree)?;
        if x.len() < 2 * m {
            return Err(SignalError::TooFewSamples {
                what: "GCV spline",
                needed: 2 * m,
                found: x.len(),
            });
        }
        check_finite("GCV spline abscissae", x)?;
        check_increasing("GCV spline", x)?;
        Ok(Self::build(m, x))
    }

    /// Builds the basis from validated inputs.
    fn build(m: usize, x: &[f64]) -> Self {
        let (b, bl) = knot_basis(m, x);
        let (we, wl) = penalty_matrix(m, x);
        Self {
            m,
            x: x.to_vec(),
            b,
            we,
            el: wl / bl,
        }
    }

    /// Degree `2m - 1` of the splines this basis fits.
    pub fn degree(&self) -> usize {
        2 * self.m - 1
    }

    /// The abscissae (knots).
    pub fn x(&self) -> &[f64] {
        &self.x
    }

    /// Fits one column of ordinates `y` (length `n`, finite); same result as
    /// [`GcvSpline::fit`]`(x, y, degree, criterion)`.
    ///
    /// Errors: [`SignalError::LengthMismatch`], [`SignalError::NonFinite`],
    /// [`SignalError::InvalidParameter`] (as [`GcvSpline::fit`]).
    pub fn fit(&self, y: &[f64], criterion: SmoothingCriterion) -> Result<GcvSpline> {
        self.check_column(y, criterion)?;
        let mut out = self.fit_chunk(&[y], criterion, &FactorCache::new(self, CACHE_ENTRIES));
        Ok(out.remove(0))
    }

    /// Fits every column of `columns` (each of length `n`) with the same criterion. Result `k`
    /// is bit-identical to [`GcvSpline::fit`] on column `k`, whatever `execution` is.
    ///
    /// Errors: as [`GcvBasis::fit`], for the first failing column.
    pub fn fit_many<C: AsRef<[f64]> + Sync>(
        &self,
        columns: &[C],
        criterion: SmoothingCriterion,
        execution: Execution,
    ) -> Result<Vec<GcvSpline>> {
        for c in columns {
            self.check_column(c.as_ref(), criterion)?;
        }
        let cols: Vec<&[f64]> = columns.iter().map(|c| c.as_ref()).collect();
        Ok(self.fit_checked(&cols, criterion, execution))
    }

    /// [`GcvBasis::fit_many`] on validated columns.
    fn fit_checked(
        &self,
        cols: &[&[f64]],
        criterion: SmoothingCriterion,
        execution: Execution,
    ) -> Vec<GcvSpline> {
        let cache = FactorCache::new(self, CACHE_ENTRIES);
        let threads = match execution {
            Execution::Sequential => 1,
            Execution::Parallel => rayon::current_num_threads().max(1),
        };
        if threads == 1 || cols.len() < 2 {
            return self.fit_chunk(cols, criterion, &cache);
        }
        let chunk = cols.len().div_ceil(threads);
        use rayon::prelude::*;
        cols.par_chunks(chunk)
            .map(|part| self.fit_chunk(part, criterion, &cache))
            .collect::<Vec<_>>()
            .into_iter()
            .flatten()
            .collect()
    }

    fn check_column(&self, y: &[f64], criterion: SmoothingCriterion) -> Result<()> {
        let n = self.x.len();
        if y.len() != n {
            return Err(SignalError::LengthMismatch {
                what: "GCV spline ordinates".into(),
                expected: n,
                found: y.len(),
            });
        }
        check_finite("GCV spline ordinates", y)?;
        check_criterion(criterion, n, self.m)
    }

    /// LU factors and traces for up to a few (4 or 8) values of `dp` at once (GCVSPL's SPLC up to
    /// the solve, BANDET and TRINV), one SIMD lane per `dp`: every lane runs exactly the
    /// one-matrix operations in their order, so each result equals the one-at-a-time
    /// computation. Returns one factor per entry of `dps`.
    fn factor_batch(&self, dps: &[f64], fs: &mut FactorScratch) -> Vec<Factor> {
        let mut out = Vec::with_capacity(dps.len());
        let mut rest = dps;
        while !rest.is_empty() {
            let take = rest.len().min(MAX_LANES);
            let (now, later) = rest.split_at(take);
            match take {
                1 => self.factor_padded::<1>(now, &mut fs.e1, &mut out),
                _ => self.factor_padded::<MAX_LANES>(now, &mut fs.e4, &mut out),
            }
            rest = later;
        }
        out
    }

    /// Factors of `now` (`1..=L` values of `dp`) with `L` lanes; unused lanes repeat the first
    /// `dp` and their results are dropped.
    fn factor_padded<const L: usize>(
        &self,
        now: &[f64],
        e: &mut Vec<[f64; L]>,
        out: &mut Vec<Factor>,
    ) {
        let mut d = [now[0]; L];
        d[..now.len()].copy_from_slice(now);
        let keep = now.len();
        match self.m {
            1 => self.factor_simd::<L, 1>(d, e, out, keep),
            2 => self.factor_simd::<L, 2>(d, e, out, keep),
            3 => self.factor_simd::<L, 3>(d, e, out, keep),
            _ => self.factor_simd::<L, 4>(d, e, out, keep),
        }
    }

    /// [`GcvBasis::factor_lanes`] with the best instruction set of this CPU.
    fn factor_simd<const L: usize, const M: usize>(
        &self,
        dps: [f64; L],
        e: &mut Vec<[f64; L]>,
        out: &mut Vec<Factor>,
        keep: usize,
    ) {
        match simd() {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `simd()` returned Avx2 only after detecting AVX2 on this CPU.
            Simd::Avx2 => unsafe { self.factor_lanes_avx2::<L, M>(dps, e, out, keep) },
            _ => self.factor_lanes::<L, M>(dps, e, out, keep),
        }
    }

    /// [`GcvBasis::factor_lanes`] compiled for AVX2: wider registers only. FMA is not enabled,
    /// and Rust never contracts `a * b + c` into one rounding, so the arithmetic is unchanged.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn factor_lanes_avx2<const L: usize, const M: usize>(
        &self,
        dps: [f64; L],
        e: &mut Vec<[f64; L]>,
        out: &mut Vec<Factor>,
        keep: usize,
    ) {
        self.factor_lanes::<L, M>(dps, e, out, keep)
    }

    /// [`GcvBasis::factor_batch`] for `L` lanes; pushes the first `keep` factors to `out`.
    #[inline(always)]
    fn factor_lanes<const L: usize, const M: usize>(
        &self,
        dps: [f64; L],
        e: &mut Vec<[f64; L]>,
        out: &mut Vec<Factor>,
        keep: usize,
    ) {
        // `m` as a constant lets the compiler unroll the short inner loops.
        debug_assert_eq!(self.m, M);
        let (m, n) = (M, self.x.len());
        let s = 2 * m + 1;
        let sb = 2 * m - 1;
        let (b, we) = (&self.b.data, &self.we.data);
        e.clear();
        e.resize(n * s, [0.0; L]);
        for r in 0..n {
            let lo = m.min(r);
            let hi = m.min(n - 1 - r);
            for k in (m - lo)..(m + hi + 1) {
                // k = m + l, l the diagonal offset; the outermost diagonals of B are empty.
                let wv = we[r * s + k];
                let slot = &mut e[r * s + k];
                if k == 0 || k == 2 * m {
                    for j in 0..L {
                        slot[j] = dps[j] * wv;
                    }
                } else {
                    let bv = b[r * sb + k - 1];
                    for j in 0..L {
                        slot[j] = bv + dps[j] * wv;
                    }
                }
            }
        }
        band_lu_lanes::<L, M>(e, n);
        let lus: Vec<Vec<f64>> = (0..keep)
            .map(|j| e.iter().map(|v| v[j]).collect())
            .collect();
        let traces = trace_lanes::<L, M>(we, e, n);
        for (j, lu) in lus.into_iter().enumerate() {
            out.push(Factor {
                lu,
                stat2: traces[j] * dps[j],
            });
        }
    }

    /// Runs the searches of `cols` in lockstep: in each round every unfinished column is
    /// solved at the `p` its search asks for; the distinct `p` of the round are factorized
    /// together (or found in `cache`), and the triangular solves run a few (4 or 8) columns at a
    /// time.
    fn fit_chunk(
        &self,
        cols: &[&[f64]],
        criterion: SmoothingCriterion,
        cache: &FactorCache,
    ) -> Vec<GcvSpline> {
        let n = self.x.len();
        let mode = criterion.mode();
        let val = criterion.value();
        let mut searches: Vec<Search> = cols.iter().map(|_| Search::new(criterion)).collect();
        let mut actions: Vec<Action> = searches.iter_mut().map(|s| s.start(self.el)).collect();
        let mut results: Vec<Option<GcvSpline>> = vec![None; cols.len()];
        let mut ws = Workspace::default();
        let mut fs = FactorScratch::default();
        let mut lanes: Vec<usize> = Vec::with_capacity(cols.len());
        // Distinct dp of the round (bits) and their factors.
        let mut keys: Vec<u64> = Vec::new();
        let mut cells: Vec<FactorCell> = Vec::new();
        let mut missing: Vec<f64> = Vec::new();
        let mut spec_cells: Vec<(u64, FactorCell)> = Vec::new();
        let mut slot_of: Vec<usize> = Vec::new();
        let mut esn: Vec<f64> = Vec::new();
        let mut coefficients: Vec<Option<Vec<f64>>> = Vec::new();
        loop {
            lanes.clear();
            lanes.extend((0..actions.len()).filter(|&k| actions[k].p().is_some()));
            if lanes.is_empty() {
                break;
            }
            keys.clear();
            cells.clear();
            missing.clear();
            slot_of.clear();
            for &k in &lanes {
                let (dp, _) = clamp_p(actions[k].p().unwrap_or(0.0), self.el);
                let key = dp.to_bits();
                let slot = match keys.iter().position(|&kk| kk == key) {
                    Some(i) => i,
                    None => {
                        keys.push(key);
                        let cell = cache.get(dp);
                        if cell.get().is_none() {
                            missing.push(dp);
                        }
                        cells.push(cell);
                        keys.len() - 1
                    }
                };
                slot_of.push(slot);
            }
            if !missing.is_empty() {
                // Speculate along GCVSPL's ladder: a column halving (doubling) p will next ask
                // for p / 2 (2 p); factor some of those now, in otherwise idle lanes. The cache
                // keeps them; a factor is a pure function of dp, so this never changes results.
                let target = missing.len().next_multiple_of(MAX_LANES);
                'spec: for &k in &lanes {
                    let mut guess = searches[k].ladder();
                    while let Some(p) = guess.next_p() {
                        if missing.len() >= target {
                            break 'spec;
                        }
                        let (dp, _) = clamp_p(p, self.el);
                        let known = keys.contains(&dp.to_bits())
                            || spec_cells.iter().any(|(kk, _)| *kk == dp.to_bits());
                        if !known {
                            let cell = cache.get(dp);
                            if cell.get().is_none() {
                                missing.push(dp);
                            }
                            spec_cells.push((dp.to_bits(), cell));
                        }
                        if dp.to_bits() != p.to_bits() {
                            break; // clamped: the ladder ends here
                        }
                    }
                }
                for (dp, f) in missing.iter().zip(self.factor_batch(&missing, &mut fs)) {
                    if let Some(i) = keys.iter().position(|&kk| kk == dp.to_bits()) {
                        // Another thread may have set it meanwhile: same value, keep theirs.
                        let _ = cells[i].set(f);
                    } else if let Some((_, c)) =
                        spec_cells.iter().find(|(kk, _)| *kk == dp.to_bits())
                    {
                        let _ = c.set(f);
                    }
                }
            }
            spec_cells.clear();
            // All cells are set by now; `get_or_init` only to avoid an unwrap.
            let factors: Vec<&Factor> = cells
                .iter()
                .zip(&keys)
                .map(|(c, &key)| {
                    c.get_or_init(|| {
                        let dp = f64::from_bits(key);
                        let mut f = self.factor_batch(&[dp], &mut fs);
                        f.swap_remove(0)
                    })
                })
                .collect();
            let lane_lu: Vec<&[f64]> = slot_of.iter().map(|&i| &factors[i].lu[..]).collect();
            let lane_y: Vec<&[f64]> = lanes.iter().map(|&k| cols[k]).collect();
            let want: Vec<bool> = lanes
                .iter()
                .map(|&k| matches!(actions[k], Action::Finish(_)))
                .collect();
            ws.solve_all(self, &lane_lu, &lane_y, &want, &mut esn, &mut coefficients);
            for (j, &k) in lanes.iter().enumerate() {
                let p = actions[k].p().unwrap_or(0.0);
                let (_, stat3) = clamp_p(p, self.el);
                let stat2 = factors[slot_of[j]].stat2;
                let (stat, crit) = statistics(esn[j], stat2, stat3, n, mode, val);
                if let Action::Finish(_) = actions[k] {
                    results[k] = Some(GcvSpline {
                        half_order: self.m,
                        x: self.x.clone(),
                        coefficients: coefficients[j].take().unwrap_or_default(),
                        stats: FitStatistics {
                            gcv: stat[0],
                            mean_squared_residual: stat[1],
                            residual_dof: stat[2],
                            smoothing_parameter: stat[3],
                            true_mse: stat[4],
                            error_variance: stat[5],
                        },
                    });
                    actions[k] = Action::Done;
                } else {
                    actions[k] = searches[k].step(crit, stat3);
                }
            }
        }
        results.into_iter().flatten().collect()
    }
}

/// Buffers of [`GcvBasis::factor_batch`].
#[derive(Default)]
struct FactorScratch {
    e1: Vec<[f64; 1]>,
    e4: Vec<[f64; MAX_LANES]>,
}

/// Factorizations shared by the columns (and threads) of one many-column fit. Each entry is a
/// pure function of `dp`, so whether it is found here or recomputed never changes a result.
struct FactorCache {
    entries: std::sync::Mutex<Vec<(u64, FactorCell)>>,
    max_entries: usize,
}

type FactorCell = std::sync::Arc<std::sync::OnceLock<Factor>>;

impl FactorCache {
    fn new(basis: &GcvBasis, max_entries: usize) -> Self {
        let bytes = basis.x.len() * (2 * basis.m + 1) * std::mem::size_of::<f64>();
        Self {
            entries: std::sync::Mutex::new(Vec::new()),
            max_entries: max_entries.min(CACHE_BYTES / bytes.max(1)).max(1),
        }
    }

    /// The entry for `dp`, possibly not computed yet (then the caller computes and sets it).
    fn get(&self, dp: f64) -> FactorCell {
        let key = dp.to_bits();
        // A poisoned lock only means another thread panicked mid-insert; the entries are still
        // valid (each is a pure function of its key).
        let mut e = self.entries.lock().unwrap_or_else(|p| p.into_inner());
        if let Some((_, c)) = e.iter().find(|(k, _)| *k == key) {
            return c.clone();
        }
        let c = FactorCell::default();
        if e.len() >= self.max_entries {
            e.remove(0);
        }
        e.push((key, c.clone()));
        c
    }
}

/// Buffers of the lockstep solves (coefficients of a few (4 or 8) columns, interleaved).
#[derive(Default)]
struct Workspace {
    c1: Vec<[f64; 1]>,
    c4: Vec<[f64; MAX_LANES]>,
}

impl Workspace {
    /// Solves column `j` (ordinates `ys[j]`) with the LU factors `lus[j]`: its mean squared
    /// residual goes to `esn[j]` and, if `want[j]`, its coefficients to `coefficients[j]`.
    fn solve_all(
        &mut self,
        basis: &GcvBasis,
        lus: &[&[f64]],
        ys: &[&[f64]],
        want: &[bool],
        esn: &mut Vec<f64>,
        coefficients: &mut Vec<Option<Vec<f64>>>,
    ) {
        esn.clear();
        coefficients.clear();
        let mut start = 0;
        while start < lus.len() {
            let take = (lus.len() - start).min(MAX_LANES);
            let range = start..start + take;
            let (l, y, w) = (&lus[range.clone()], &ys[range.clone()], &want[range]);
            match take {
                1 => solve_padded::<1>(basis, l, y, w, &mut self.c1, esn, coefficients),
                _ => solve_padded::<MAX_LANES>(basis, l, y, w, &mut self.c4, esn, coefficients),
            }
            start += take;
        }
    }
}

/// [`solve_lanes`] of `1..=L` columns (unused lanes repeat the first column; their results are
/// dropped); appends to `esn` and `coefficients` as [`Workspace::solve_all`].
fn solve_padded<const L: usize>(
    basis: &GcvBasis,
    lus: &[&[f64]],
    ys: &[&[f64]],
    want: &[bool],
    c: &mut Vec<[f64; L]>,
    esn: &mut Vec<f64>,
    coefficients: &mut Vec<Option<Vec<f64>>>,
) {
    let mut l = [lus[0]; L];
    let mut y = [ys[0]; L];
    l[..lus.len()].copy_from_slice(lus);
    y[..ys.len()].copy_from_slice(ys);
    let e = match basis.m {
        1 => solve_simd::<L, 1>(basis, l, y, c),
        2 => solve_simd::<L, 2>(basis, l, y, c),
        3 => solve_simd::<L, 3>(basis, l, y, c),
        _ => solve_simd::<L, 4>(basis, l, y, c),
    };
    for (j, &w) in want.iter().enumerate() {
        esn.push(e[j]);
        coefficients.push(w.then(|| c.iter().map(|v| v[j]).collect()));
    }
}

/// [`solve_lanes`] with the best instruction set of this CPU.
fn solve_simd<const L: usize, const M: usize>(
    basis: &GcvBasis,
    lus: [&[f64]; L],
    ys: [&[f64]; L],
    c: &mut Vec<[f64; L]>,
) -> [f64; L] {
    match simd() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `simd()` returned Avx2 only after detecting AVX2 on this CPU.
        Simd::Avx2 => unsafe { solve_lanes_avx2::<L, M>(basis, lus, ys, c) },
        _ => solve_lanes::<L, M>(basis, lus, ys, c),
    }
}

/// [`solve_lanes`] compiled for AVX2 (no FMA: same arithmetic).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn solve_lanes_avx2<const L: usize, const M: usize>(
    basis: &GcvBasis,
    lus: [&[f64]; L],
    ys: [&[f64]; L],
    c: &mut Vec<[f64; L]>,
) -> [f64; L] {
    solve_lanes::<L, M>(basis, lus, ys, c)
}

/// Guesses of a [`Search`]'s next values of `p` (see [`Search::ladder`]).
struct Ladder {
    p: f64,
    factor: f64,
    /// Whether `p` itself is still to come (before the first halving step).
    first: bool,
    steps: usize,
}

impl Ladder {
    /// The next guess (at most 64: beyond that the ladder has hit a clamp anyway).
    fn next_p(&mut self) -> Option<f64> {
        if self.factor == 0.0 || !self.p.is_finite() || self.steps >= 64 {
            return None;
        }
        self.steps += 1;
        if self.first {
            self.first = false;
            return Some(self.p);
        }
        self.p *= self.factor;
        Some(self.p)
    }
}

/// Instruction set the lane kernels run with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Simd {
    /// The compilation target's baseline (SSE2 on x86-64).
    Baseline,
    /// AVX2 (4 doubles per register).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    Avx2,
}

/// Lanes of one batched factorization or solve: 4 doubles fill an AVX2 register, and more
/// lanes did not pay off in measurements (the kernels are then throughput-bound).
const MAX_LANES: usize = 4;

/// The best [`Simd`] this CPU supports (detected once). Results never depend on it: the
/// kernels do the same IEEE-754 operations in every variant, only more at a time.
fn simd() -> Simd {
    static LEVEL: std::sync::OnceLock<Simd> = std::sync::OnceLock::new();
    *LEVEL.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                return Simd::Avx2;
            }
        }
        Simd::Baseline
    })
}

/// GCVSPL's BANSOL and the residual sum of SPLC for `L` columns at once: lane `j` solves
/// `L_j U_j c = y_j` with the band LU factors `lus[j]` (stride `2m + 1`) into `c[.][j]` and
/// returns `esn_j = sum_i (B c_j - y_j)_i^2 / n`. Per lane exactly the operations of the
/// one-column code, in its order.
#[inline(always)]
fn solve_lanes<const L: usize, const M: usize>(
    basis: &GcvBasis,
    lus: [&[f64]; L],
    ys: [&[f64]; L],
    c: &mut Vec<[f64; L]>,
) -> [f64; L] {
    debug_assert_eq!(basis.m, M);
    let (m, n) = (M, basis.x.len());
    let s = 2 * m + 1;
    c.clear();
    c.extend((0..n).map(|r| std::array::from_fn(|j| ys[j][r])));
    // Forward substitution with L (unit diagonal).
    for r in 1..n {
        let rows: [&[f64]; L] = std::array::from_fn(|j| &lus[j][r * s..r * s + m]);
        let mut d = c[r];
        for l in 1..m.min(r) + 1 {
            let prev = c[r - l];
            for j in 0..L {
                d[j] -= rows[j][m - l] * prev[j];
            }
        }
        c[r] = d;
    }
    // Back substitution with U.
    let last: [&[f64]; L] = std::array::from_fn(|j| &lus[j][(n - 1) * s + m..n * s]);
    for j in 0..L {
        c[n - 1][j] /= last[j][0];
    }
    for r in (0..n - 1).rev() {
        let rows: [&[f64]; L] = std::array::from_fn(|j| &lus[j][r * s + m..(r + 1) * s]);
        let mut d = c[r];
        for l in 1..m.min(n - 1 - r) + 1 {
            let next = c[r + l];
            for j in 0..L {
                d[j] -= rows[j][l] * next[j];
            }
        }
        for j in 0..L {
            d[j] /= rows[j][0];
        }
        c[r] = d;
    }
    // esn = sum_i (B c - y)_i^2 / n.
    let w = m - 1;
    let sb = 2 * m - 1;
    let b = &basis.b.data;
    let mut esn = [0.0; L];
    for r in 0..n {
        let mut dt: [f64; L] = std::array::from_fn(|j| -ys[j][r]);
        let lo = w.min(r);
        let hi = w.min(n - 1 - r);
        let brow = &b[r * sb..(r + 1) * sb];
        for k in (w - lo)..(w + hi + 1) {
            let e = brow[k];
            let cr = c[r + k - w];
            for j in 0..L {
                dt[j] += e * cr[j];
            }
        }
        for j in 0..L {
            esn[j] += dt[j] * dt[j];
        }
    }
    for v in &mut esn {
        *v /= n as f64;
    }
    esn
}

/// GCVSPL's statistics WK(1..6) of one solve and the criterion the search minimises.
#[inline]
fn statistics(esn: f64, stat2: f64, stat3: f64, n: usize, mode: u8, val: f64) -> ([f64; 6], f64) {
    let mut stat = [0.0; 6];
    stat[2] = stat2;
    stat[3] = stat3;
    let trn = stat2 / n as f64;
    stat[5] = esn / trn;
    stat[0] = stat[5] / trn;
    stat[1] = esn;
    let crit = if mode == 3 {
        stat[4] = esn - val * (trn * 2.0 - 1.0);
        stat[4]
    } else {
        stat[4] = stat[5] - esn;
        match mode {
            2 => stat[0],
            4 => (stat[2] - val).abs(),
            _ => 0.0,
        }
    };
    (stat, crit)
}

/// What a column's search asks for next.
#[derive(Debug, Clone, Copy)]
enum Action {
    /// Evaluate the criterion at `p` and call [`Search::step`] with it.
    Solve(f64),
    /// The search is over: the final fit is the solve at `p`.
    Finish(f64),
    /// Fitted.
    Done,
}

/// GCVSPL's search for `p` as a state machine (one [`Action::Solve`] per criterion
/// evaluation), so that many columns can be advanced in lockstep. Same steps, same
/// comparisons, same arithmetic as the loop in GCVSPL:
/// halve `p` while the criterion does not increase (stop at the lower clamp), double it while
/// it does not increase (stop at the upper limit), then golden-section search.
#[derive(Debug, Clone, Copy)]
struct Search {
    criterion: SmoothingCriterion,
    state: State,
    r1: f64,
    r2: f64,
    r3: f64,
    r4: f64,
    alpha: f64,
    gf2: f64,
    gf3: f64,
    gf4: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum State {
    /// Waiting for the criterion at `r2 = 2 / el`.
    First,
    /// Waiting for the criterion at `r1` (downward halving).
    Down,
    /// Waiting for the criterion at `r3` (upward doubling).
    Up,
    /// Waiting for the first golden-section value at `r3`.
    GoldenFirst3,
    /// Waiting for the first golden-section value at `r4`.
    GoldenFirst4,
    /// Waiting for a new value at `r3`.
    Golden3,
    /// Waiting for a new value at `r4`.
    Golden4,
}

impl Action {
    /// The `p` to solve at, if any.
    fn p(&self) -> Option<f64> {
        match *self {
            Self::Solve(p) | Self::Finish(p) => Some(p),
            Self::Done => None,
        }
    }
}

impl Search {
    fn new(criterion: SmoothingCriterion) -> Self {
        Self {
            criterion,
            state: State::First,
            r1: 0.0,
            r2: 0.0,
            r3: 0.0,
            r4: 0.0,
            alpha: 0.0,
            gf2: 0.0,
            gf3: 0.0,
            gf4: 0.0,
        }
    }

    fn start(&mut self, el: f64) -> Action {
        if let SmoothingCriterion::SmoothingParameter(p) = self.criterion {
            return Action::Finish(p);
        }
        self.r1 = 1.0 / el;
        self.r2 = self.r1 * 2.0;
        self.state = State::First;
        Action::Solve(self.r2)
    }

    /// Feeds the criterion `gf` and GCVSPL's WK(4) (`stat3`) of the last requested solve.
    fn step(&mut self, gf: f64, stat3: f64) -> Action {
        match self.state {
            State::First => {
                self.gf2 = gf;
                self.state = State::Down;
                Action::Solve(self.r1)
            }
            State::Down => {
                let gf1 = gf;
                if gf1 > self.gf2 {
                    self.r3 = self.r2 * 2.0;
                    self.state = State::Up;
                    return Action::Solve(self.r3);
                }
                if stat3 <= 0.0 {
                    return Action::Finish(self.r1);
                }
                self.r2 = self.r1;
                self.gf2 = gf1;
                self.r1 /= 2.0;
                Action::Solve(self.r1)
            }
            State::Up => {
                self.gf3 = gf;
                if self.gf3 > self.gf2 {
                    self.r2 = self.r3;
                    self.alpha = (self.r2 - self.r1) / GOLDEN;
                    self.r4 = self.r1 + self.alpha;
                    self.r3 = self.r2 - self.alpha;
                    self.state = State::GoldenFirst3;
                    return Action::Solve(self.r3);
                }
                if stat3 >= P_UPPER {
                    return Action::Finish(self.r1);
                }
                if stat3.to_bits() != self.r3.to_bits() {
                    // `p` was clamped from above (to 1 / (el EPS), below P_UPPER when el > 1):
                    // every further doubling solves the same system, so the criterion stays
                    // equal to gf2 and GCVSPL (and Simbody's copy) loop here forever. End the
                    // search as the P_UPPER exit would; no terminating case is affected.
                    return Action::Finish(self.r1);
                }
                self.gf2 = self.gf3;
                self.r3 *= 2.0;
                Action::Solve(self.r3)
            }
            State::GoldenFirst3 => {
                self.gf3 = gf;
                self.state = State::GoldenFirst4;
                Action::Solve(self.r4)
            }
            State::GoldenFirst4 | State::Golden4 => {
                self.gf4 = gf;
                self.golden()
            }
            State::Golden3 => {
                self.gf3 = gf;
                self.golden()
            }
        }
    }

    /// The values of `p` this search asks for next if the criterion keeps not increasing
    /// (none outside the halving and doubling phases).
    fn ladder(&self) -> Ladder {
        let (p, factor) = match self.state {
            State::First | State::Down => (self.r1, 0.5),
            State::Up => (self.r3, 2.0),
            _ => (f64::NAN, 0.0),
        };
        Ladder {
            p,
            factor,
            first: self.state == State::First,
            steps: 0,
        }
    }

    /// One pass of the golden-section loop body with `gf3`, `gf4` known.
    fn golden(&mut self) -> Action {
        if self.gf3 <= self.gf4 {
            self.r2 = self.r4;
            let err = (self.r2 - self.r1) / (self.r1 + self.r2);
            if err * err + 1.0 == 1.0 || err <= 1e-6 {
                return Action::Finish((self.r1 + self.r2) / 2.0);
            }
            self.r4 = self.r3;
            self.gf4 = self.gf3;
            self.alpha /= GOLDEN;
            self.r3 = self.r2 - self.alpha;
            self.state = State::Golden3;
            Action::Solve(self.r3)
        } else {
            self.r1 = self.r3;
            let err = (self.r2 - self.r1) / (self.r1 + self.r2);
            if err * err + 1.0 == 1.0 || err <= 1e-6 {
                return Action::Finish((self.r1 + self.r2) / 2.0);
            }
            self.r3 = self.r4;
            self.gf3 = self.gf4;
            self.alpha /= GOLDEN;
            self.r4 = self.r1 + self.alpha;
            self.state = State::Golden4;
            Action::Solve(self.r4)
        }
    }
}

/// In-place LU decomposition without pivoting of `L` band matrices with `m` diagonals each
/// side, lane `j` of `e[r * (2m + 1) + m + l]` being element (row `r`, diagonal `l`) of matrix
/// `j` (GCVSPL's BANDET for each matrix, same operation order). Afterwards the lower part
/// holds L (unit diagonal) and the rest U.
#[inline(always)]
fn band_lu_lanes<const L: usize, const M: usize>(e: &mut [[f64; L]], n: usize) {
    let m = M;
    let s = 2 * m + 1;
    // (r - k, m + k) is k * (s - 1) slots before (r, m): moving up a column is a stride of 2m.
    let up = s - 1;
    for r in 0..n {
        let d = r * s + m;
        let mut di = e[d];
        let mi = m.min(r);
        if mi >= 1 {
            for k in 1..mi + 1 {
                let (a, b) = (e[d - k], e[d - k * up]);
                for j in 0..L {
                    di[j] -= a[j] * b[j];
                }
            }
            e[d] = di;
        }
        let lm = m.min(n - 1 - r);
        for l in 1..lm + 1 {
            let dlx = (r + l) * s + m - l;
            let mut dl = e[dlx];
            let km = (m - l).min(r);
            if km >= 1 {
                let mut du = e[d + l];
                for k in 1..km + 1 {
                    let (a, b) = (e[d - k], e[d + l - k * up]);
                    let (a2, b2) = (e[dlx - k], e[d - k * up]);
                    for j in 0..L {
                        du[j] -= a[j] * b[j];
                        dl[j] -= a2[j] * b2[j];
                    }
                }
                e[d + l] = du;
            }
            for j in 0..L {
                e[dlx][j] = dl[j] / di[j];
            }
        }
    }
}

/// Overwrites the bands of `e` (`L` lanes of LU factors of matrices `A_j`, layout of
/// [`band_lu_lanes`]) with the bands of `A_j^-1` and returns `trace(W A_j^-1)` restricted to
/// the band (GCVSPL's TRINV, Hutchinson & de Hoog's recursion, same operation order for each
/// matrix).
#[inline(always)]
fn trace_lanes<const L: usize, const M: usize>(
    w: &[f64],
    e: &mut [[f64; L]],
    n: usize,
) -> [f64; L] {
    let m = M;
    let s = 2 * m + 1;
    // Row `r` of U scaled by 1/u_rr and column `r` of L (GCVSPL keeps them in the unused corner
    // slots of the band; separate buffers here). Index 0 unused; m <= 4.
    let mut upper = [[0.0_f64; L]; 5];
    let mut lower = [[0.0_f64; L]; 5];
    let last = (n - 1) * s + m;
    for j in 0..L {
        e[last][j] = 1.0 / e[last][j];
    }
    for r in (0..n - 1).rev() {
        let mi = m.min(n - 1 - r);
        let d = r * s + m;
        let mut dd = [0.0; L];
        for j in 0..L {
            dd[j] = 1.0 / e[d][j];
        }
        for k in 1..mi + 1 {
            let (a, b) = (e[d + k], e[(r + k) * s + m - k]);
            for j in 0..L {
                upper[k][j] = a[j] * dd[j];
            }
            lower[k] = b;
        }
        for v in dd.iter_mut() {
            *v += *v;
        }
        for jj in (1..mi + 1).rev() {
            let mut du = [0.0; L];
            let mut dl = [0.0; L];
            for k in 1..mi + 1 {
                // e(jj - k, r + k) and e(k - jj, r + jj)
                let a = e[(r + k) * s + m + jj - k];
                let b = e[(r + jj) * s + m + k - jj];
                for j in 0..L {
                    du[j] -= upper[k][j] * a[j];
                    dl[j] -= lower[k][j] * b[j];
                }
            }
            e[d + jj] = du;
            e[(r + jj) * s + m - jj] = dl;
            for j in 0..L {
                dd[j] -= upper[jj][j] * dl[j] + lower[jj][j] * du[j];
            }
        }
        for j in 0..L {
            e[d][j] = dd[j] / 2.0;
        }
    }
    let mut tr = [0.0; L];
    for r in 0..n {
        let lo = m.min(r);
        let hi = m.min(n - 1 - r);
        // w(k - m, r) * e(m - k, r + k - m) for k = m - lo ..= m + hi; in `e` these are 2m
        // slots apart, starting at row r - lo, diagonal lo.
        let wrow = &w[r * s + m - lo..r * s + m + hi + 1];
        let start = (r - lo) * s + m + lo;
        for (&wv, x) in wrow.iter().zip(e[start..].iter().step_by(2 * m)) {
            for j in 0..L {
                tr[j] += wv * x[j];
            }
        }
    }
    tr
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gcv_reference::reference_fit;

    /// Deterministic pseudo-random numbers in [0, 1) (64-bit LCG, top 53 bits).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// Strictly increasing abscissae: uniform, jittered or very uneven steps.
    fn abscissae(rng: &mut Lcg, n: usize, kind: usize) -> Vec<f64> {
        let mut t = rng.next();
        (0..n)
            .map(|i| {
                t += match kind % 3 {
                    0 => 0.016,
                    1 => 0.01 + 0.02 * rng.next(),
                    _ => 1e-3 + rng.next() * if i % 7 == 0 { 3.0 } else { 0.05 },
                };
                t
            })
            .collect()
    }

    /// Ordinates of different character so that columns take different search paths.
    fn ordinates(rng: &mut Lcg, x: &[f64], kind: usize) -> Vec<f64> {
        let f = 0.5 + 3.0 * rng.next();
        x.iter()
            .map(|&t| match kind % 5 {
                0 => (f * t).sin(),
                1 => 20.0 * (f * t).sin() + 0.1 * rng.next(),
                2 => -0.0075,
                3 => 700.0 * (f * t).sin().max(0.0),
                _ => rng.next() - 0.5,
            })
            .collect()
    }

    fn criteria(rng: &mut Lcg, n: usize, m: usize) -> [SmoothingCriterion; 6] {
        [
            SmoothingCriterion::ErrorVariance(0.0),
            SmoothingCriterion::ErrorVariance(0.01 * rng.next()),
            SmoothingCriterion::GeneralizedCrossValidation,
            SmoothingCriterion::DegreesOfFreedom(rng.next() * (n - m) as f64),
            SmoothingCriterion::SmoothingParameter(rng.next() * 1e-3),
            SmoothingCriterion::SmoothingParameter(0.0),
        ]
    }

    /// Bit-level equality of a fit with the reference transcription of GCVSPL.
    fn assert_same(s: &GcvSpline, reference: &(Vec<f64>, [f64; 6]), what: &str) {
        let (c, stat) = reference;
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        // Tolerance: none (bit patterns). The fast paths reorder no floating-point operation.
        assert_eq!(bits(s.coefficients()), bits(c), "{what}: coefficients");
        let st = s.stats();
        let got = [
            st.gcv,
            st.mean_squared_residual,
            st.residual_dof,
            st.smoothing_parameter,
            st.true_mse,
            st.error_variance,
        ];
        assert_eq!(bits(&got), bits(stat), "{what}: statistics");
    }

    #[test]
    fn single_fits_match_reference_bit_for_bit() {
        let mut rng = Lcg(7);
        for case in 0..48 {
            let degree: usize = [1, 3, 5, 7][case % 4];
            let m = degree.div_ceil(2);
            let n = [2 * m, 2 * m + 1, 17, 60, 151][case % 5];
            let x = abscissae(&mut rng, n, case / 4);
            let y = ordinates(&mut rng, &x, case);
            for crit in criteria(&mut rng, n, m) {
                let s = GcvSpline::fit(&x, &y, degree, crit).unwrap();
                let what = format!("case {case} degree {degree} n {n} {crit:?}");
                assert_same(&s, &reference_fit(&x, &y, degree, crit), &what);
                let b = GcvBasis::new(&x, degree).unwrap().fit(&y, crit).unwrap();
                assert_same(&b, &reference_fit(&x, &y, degree, crit), &what);
            }
        }
    }

    #[test]
    fn many_column_fits_match_reference_bit_for_bit() {
        let mut rng = Lcg(11);
        for case in 0..12 {
            let degree: usize = [5, 3, 1, 7][case % 4];
            let m = degree.div_ceil(2);
            let n = [313, 40, 2 * m, 151][case % 4];
            let x = abscissae(&mut rng, n, case);
            let cols: Vec<Vec<f64>> = (0..(3 + 5 * case % 23))
                .map(|k| ordinates(&mut rng, &x, k))
                .collect();
            for crit in criteria(&mut rng, n, m) {
                let seq = GcvSpline::fit_many_with(&x, &cols, degree, crit, Execution::Sequential)
                    .unwrap();
                let par = GcvSpline::fit_many(&x, &cols, degree, crit).unwrap();
                let basis = GcvBasis::new(&x, degree).unwrap();
                let via_basis = basis.fit_many(&cols, crit, Execution::Parallel).unwrap();
                assert_eq!(seq.len(), cols.len());
                for (k, col) in cols.iter().enumerate() {
                    let r = reference_fit(&x, col, degree, crit);
                    let what = format!("case {case} column {k} degree {degree} n {n} {crit:?}");
                    assert_same(&seq[k], &r, &what);
                    assert_same(&par[k], &r, &what);
                    assert_same(&via_basis[k], &r, &what);
                }
            }
        }
    }

    #[test]
    fn upward_search_clamped_from_above_terminates() {
        // A constant column with a positive error variance drives GCVSPL's upward search into
        // the upper clamp of p; with el > 1 (fine uniform steps, degree 7) the original loop
        // never ends there. Both our search and the reference stop as at the P_UPPER exit.
        let x: Vec<f64> = (0..151).map(|i| 0.3 + 0.016 * i as f64).collect();
        let y = vec![-0.0075; 151];
        let crit = SmoothingCriterion::ErrorVariance(0.007);
        let s = GcvSpline::fit(&x, &y, 7, crit).unwrap();
        assert_same(
            &s,
            &reference_fit(&x, &y, 7, crit),
            "constant column, degree 7",
        );
        assert!(s.coefficients().iter().all(|c| c.is_finite()));
    }

    #[test]
    fn parallel_result_does_not_depend_on_thread_count() {
        let mut rng = Lcg(3);
        let x = abscissae(&mut rng, 200, 1);
        let cols: Vec<Vec<f64>> = (0..9).map(|k| ordinates(&mut rng, &x, k)).collect();
        let crit = SmoothingCriterion::ErrorVariance(0.0);
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let three = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        let a = one.install(|| GcvSpline::fit_many(&x, &cols, 5, crit).unwrap());
        let b = three.install(|| GcvSpline::fit_many(&x, &cols, 5, crit).unwrap());
        // Exact equality (PartialEq on f64): same arithmetic whatever the chunking.
        assert_eq!(a, b);
    }

    #[test]
    fn many_column_errors_are_those_of_the_first_bad_column() {
        let x: Vec<f64> = (0..20).map(|i| i as f64 * 0.1).collect();
        let good: Vec<f64> = x.iter().map(|t| t.sin()).collect();
        let mut nan = good.clone();
        nan[4] = f64::NAN;
        let short = vec![0.0; 19];
        let crit = SmoothingCriterion::ErrorVariance(0.0);
        let cols = vec![good.clone(), nan.clone(), short.clone()];
        let many = GcvSpline::fit_many(&x, &cols, 5, crit).unwrap_err();
        let single = GcvSpline::fit(&x, &nan, 5, crit).unwrap_err();
        assert_eq!(many.to_string(), single.to_string());
        let cols = vec![good.clone(), short.clone(), nan];
        let many = GcvSpline::fit_many(&x, &cols, 5, crit).unwrap_err();
        let single = GcvSpline::fit(&x, &short, 5, crit).unwrap_err();
        assert_eq!(many.to_string(), single.to_string());
        // Bad abscissae and degree are reported as by the first column's fit.
        let mut bad_x = x.clone();
        bad_x[3] = bad_x[2];
        let e = GcvSpline::fit_many(&bad_x, std::slice::from_ref(&good), 5, crit).unwrap_err();
        assert_eq!(
            e.to_string(),
            GcvSpline::fit(&bad_x, &good, 5, crit)
                .unwrap_err()
                .to_string()
        );
        assert!(matches!(
            GcvSpline::fit_many(&x, std::slice::from_ref(&good), 4, crit),
            Err(SignalError::InvalidDegree(4))
        ));
        assert!(matches!(
            GcvBasis::new(&x[..5], 5),
            Err(SignalError::TooFewSamples { .. })
        ));
        let empty: Vec<Vec<f64>> = Vec::new();
        assert!(GcvSpline::fit_many(&x, &empty, 5, crit).unwrap().is_empty());
    }
}
