//! Scalar functions of one coordinate, as OpenSim defines them.
//!
//! Every function here reproduces the OpenSim 4.6 class of the same name, including its
//! extrapolation outside the data range and its end conditions, because a CustomJoint's
//! motion or a ligament's force-length curve is only equal to OpenSim's when the function
//! is. Sources: `OpenSim/Common/{Constant,LinearFunction,SimmSpline,PiecewiseLinearFunction,
//! PolynomialFunction,MultiplierFunction}.cpp` (opensim-core).

use crate::ModelError;

/// OpenSim's `TINY_NUMBER` (SimmMacros.h): smallest knot spacing used by SIMM-era splines.
const TINY_NUMBER: f64 = 1e-7;
/// OpenSim's `ROUNDOFF_ERROR` (SimmMacros.h): "equal to an end knot" tolerance.
const ROUNDOFF_ERROR: f64 = 2e-13;

/// A function `y = f(x)` of one argument with first and second derivatives.
#[derive(Debug, Clone, PartialEq)]
pub enum Function {
    /// `f(x) = value` (OpenSim `Constant`).
    Constant(f64),
    /// `f(x) = slope * x + intercept` (OpenSim `LinearFunction`, coefficients `[slope, intercept]`).
    Linear {
        /// Slope.
        slope: f64,
        /// Intercept.
        intercept: f64,
    },
    /// A cubic spline through knots (OpenSim `SimmSpline` or a natural cubic spline).
    Spline(CubicSpline),
    /// OpenSim `PiecewiseLinearFunction`: linear between knots, extrapolated with the end slopes.
    PiecewiseLinear(PiecewiseLinear),
    /// OpenSim `PiecewiseConstantFunction`: the value of the knot at or before `x`.
    PiecewiseConstant {
        /// Knot abscissae (increasing).
        x: Vec<f64>,
        /// Knot values.
        y: Vec<f64>,
    },
    /// OpenSim `PolynomialFunction`: coefficients from the highest power to the constant term.
    Polynomial(Vec<f64>),
    /// OpenSim `MultiplierFunction`: `scale * inner(x)`.
    Multiplier {
        /// Scale factor.
        scale: f64,
        /// The function being scaled.
        inner: Box<Function>,
    },
}

/// The end conditions of a [`CubicSpline`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SplineKind {
    /// OpenSim's `SimmSpline` (Forsythe, Malcolm and Moler): third derivatives at the ends
    /// matched to divided differences of the first and last four knots.
    Simm,
    /// Natural cubic spline: zero second derivative at both ends.
    Natural,
}

/// A cubic spline `y = y_k + b_k dx + c_k dx^2 + d_k dx^3` on each interval, with linear
/// extrapolation using the end slopes (both kinds, as OpenSim's SimmSpline does).
#[derive(Debug, Clone, PartialEq)]
pub struct CubicSpline {
    kind: SplineKind,
    x: Vec<f64>,
    y: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    d: Vec<f64>,
}

/// OpenSim's `PiecewiseLinearFunction` with its precomputed slopes.
#[derive(Debug, Clone, PartialEq)]
pub struct PiecewiseLinear {
    x: Vec<f64>,
    y: Vec<f64>,
    b: Vec<f64>,
}

fn check_knots(x: &[f64], y: &[f64], what: &str, min: usize) -> Result<(), ModelError> {
    if x.len() != y.len() {
        return Err(ModelError::InvalidFunction(format!(
            "{what}: {} x values but {} y values",
            x.len(),
            y.len()
        )));
    }
    if x.len() < min {
        return Err(ModelError::InvalidFunction(format!(
            "{what}: needs at least {min} knots, got {}",
            x.len()
        )));
    }
    if let Some(v) = x.iter().chain(y).find(|v| !v.is_finite()) {
        return Err(ModelError::InvalidFunction(format!(
            "{what}: knot value {v} is not finite"
        )));
    }
    if let Some(w) = x.windows(2).position(|w| w[1] < w[0]) {
        return Err(ModelError::InvalidFunction(format!(
            "{what}: x values must not decrease (x[{}] = {} > x[{}] = {})",
            w,
            x[w],
            w + 1,
            x[w + 1]
        )));
    }
    Ok(())
}

/// Binary search as OpenSim's SIMM-era functions do it: the `k` with `x[k] <= a <= x[k+1]`.
fn find_interval(x: &[f64], a: f64) -> usize {
    let n = x.len();
    if n < 3 {
        return 0;
    }
    let (mut i, mut j) = (0usize, n);
    loop {
        let k = (i + j) / 2;
        if a < x[k] {
            j = k;
        } else if k + 1 < n && a > x[k + 1] {
            i = k;
        } else {
            return k.min(n - 2);
        }
    }
}

impl CubicSpline {
    /// Builds a spline through `(x, y)`; `x` must be non-decreasing, at least 2 knots.
    ///
    /// # Errors
    /// [`ModelError::InvalidFunction`] on mismatched lengths, fewer than 2 knots, non-finite
    /// values or decreasing `x`.
    pub fn new(kind: SplineKind, x: Vec<f64>, y: Vec<f64>) -> Result<Self, ModelError> {
        let what = match kind {
            SplineKind::Simm => "SimmSpline",
            SplineKind::Natural => "NaturalCubicSpline",
        };
        check_knots(&x, &y, what, 2)?;
        let (b, c, d) = match kind {
            SplineKind::Simm => simm_coefficients(&x, &y),
            SplineKind::Natural => natural_coefficients(&x, &y),
        };
        Ok(Self {
            kind,
            x,
            y,
            b,
            c,
            d,
        })
    }
    /// The end conditions this spline was built with.
    pub fn kind(&self) -> SplineKind {
        self.kind
    }
    /// Knot abscissae.
    pub fn x(&self) -> &[f64] {
        &self.x
    }
    /// Knot values.
    pub fn y(&self) -> &[f64] {
        &self.y
    }

    fn eval(&self, a: f64) -> (f64, f64, f64) {
        let n = self.x.len();
        let (x, y, b, c, d) = (&self.x, &self.y, &self.b, &self.c, &self.d);
        if a < x[0] {
            return (y[0] + (a - x[0]) * b[0], b[0], 0.0);
        }
        if a > x[n - 1] {
            return (y[n - 1] + (a - x[n - 1]) * b[n - 1], b[n - 1], 0.0);
        }
        if (a - x[0]).abs() <= ROUNDOFF_ERROR {
            return (y[0], b[0], 2.0 * c[0]);
        }
        if (a - x[n - 1]).abs() <= ROUNDOFF_ERROR {
            return (y[n - 1], b[n - 1], 2.0 * c[n - 1]);
        }
        let k = find_interval(x, a);
        let dx = a - x[k];
        (
            y[k] + dx * (b[k] + dx * (c[k] + dx * d[k])),
            b[k] + dx * (2.0 * c[k] + 3.0 * dx * d[k]),
            2.0 * c[k] + 6.0 * dx * d[k],
        )
    }
}

/// Coefficients of OpenSim's SimmSpline (`SimmSpline::calcCoefficients`): a tridiagonal solve
/// with end third derivatives from divided differences (Forsythe, Malcolm & Moler 1977).
fn simm_coefficients(x: &[f64], y: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = x.len();
    let mut b = vec![0.0; n];
    let mut c = vec![0.0; n];
    let mut d = vec![0.0; n];
    if n == 2 {
        let t = TINY_NUMBER.max(x[1] - x[0]);
        b[0] = (y[1] - y[0]) / t;
        b[1] = b[0];
        return (b, c, d);
    }
    let nm1 = n - 1;
    let nm2 = n - 2;
    // Tridiagonal system: b = diagonal, d = off-diagonal, c = right-hand side.
    d[0] = TINY_NUMBER.max(x[1] - x[0]);
    c[1] = (y[1] - y[0]) / d[0];
    for i in 1..nm1 {
        d[i] = TINY_NUMBER.max(x[i + 1] - x[i]);
        b[i] = 2.0 * (d[i - 1] + d[i]);
        c[i + 1] = (y[i + 1] - y[i]) / d[i];
        c[i] = c[i + 1] - c[i];
    }
    // End conditions: third derivatives from divided differences.
    b[0] = -d[0];
    b[nm1] = -d[nm2];
    c[0] = 0.0;
    c[nm1] = 0.0;
    if n > 3 {
        let d31 = TINY_NUMBER.max(x[3] - x[1]);
        let d20 = TINY_NUMBER.max(x[2] - x[0]);
        let d1 = TINY_NUMBER.max(x[nm1] - x[n - 3]);
        let d2 = TINY_NUMBER.max(x[nm2] - x[n - 4]);
        let d30 = TINY_NUMBER.max(x[3] - x[0]);
        let d3 = TINY_NUMBER.max(x[nm1] - x[n - 4]);
        c[0] = c[2] / d31 - c[1] / d20;
        c[nm1] = c[nm2] / d1 - c[n - 3] / d2;
        c[0] = c[0] * d[0] * d[0] / d30;
        c[nm1] = -c[nm1] * d[nm2] * d[nm2] / d3;
    }
    // Forward elimination.
    for i in 1..n {
        let t = d[i - 1] / b[i - 1];
        b[i] -= t * d[i - 1];
        c[i] -= t * c[i - 1];
    }
    // Back substitution.
    c[nm1] /= b[nm1];
    for j in 0..nm1 {
        let i = nm2 - j;
        c[i] = (c[i] - d[i] * c[i + 1]) / b[i];
    }
    // Polynomial coefficients.
    b[nm1] = (y[nm1] - y[nm2]) / d[nm2] + d[nm2] * (c[nm2] + 2.0 * c[nm1]);
    for i in 0..nm1 {
        b[i] = (y[i + 1] - y[i]) / d[i] - d[i] * (c[i + 1] + 2.0 * c[i]);
        d[i] = (c[i + 1] - c[i]) / d[i];
        c[i] *= 3.0;
    }
    c[nm1] *= 3.0;
    d[nm1] = d[nm2];
    (b, c, d)
}

/// Natural cubic spline coefficients (second derivative zero at both ends).
fn natural_coefficients(x: &[f64], y: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = x.len();
    let h: Vec<f64> = x.windows(2).map(|w| TINY_NUMBER.max(w[1] - w[0])).collect();
    // Solve for the second derivatives m (m[0] = m[n-1] = 0) with the Thomas algorithm.
    let mut m = vec![0.0; n];
    if n > 2 {
        let k = n - 2;
        let mut diag = vec![0.0; k];
        let mut rhs = vec![0.0; k];
        for i in 0..k {
            diag[i] = 2.0 * (h[i] + h[i + 1]);
            rhs[i] = 6.0 * ((y[i + 2] - y[i + 1]) / h[i + 1] - (y[i + 1] - y[i]) / h[i]);
        }
        for i in 1..k {
            let w = h[i] / diag[i - 1];
            diag[i] -= w * h[i];
            rhs[i] -= w * rhs[i - 1];
        }
        m[k] = rhs[k - 1] / diag[k - 1];
        for i in (0..k - 1).rev() {
            m[i + 1] = (rhs[i] - h[i + 1] * m[i + 2]) / diag[i];
        }
    }
    let mut b = vec![0.0; n];
    let mut c = vec![0.0; n];
    let mut d = vec![0.0; n];
    for i in 0..n - 1 {
        b[i] = (y[i + 1] - y[i]) / h[i] - h[i] * (2.0 * m[i] + m[i + 1]) / 6.0;
        c[i] = m[i] / 2.0;
        d[i] = (m[i + 1] - m[i]) / (6.0 * h[i]);
    }
    let l = n - 2;
    b[n - 1] = b[l] + 2.0 * c[l] * h[l] + 3.0 * d[l] * h[l] * h[l];
    c[n - 1] = 0.0;
    d[n - 1] = d[l];
    (b, c, d)
}

impl PiecewiseLinear {
    /// Builds the function through `(x, y)` (at least one knot; `x` non-decreasing).
    ///
    /// # Errors
    /// [`ModelError::InvalidFunction`] as for [`CubicSpline::new`].
    pub fn new(x: Vec<f64>, y: Vec<f64>) -> Result<Self, ModelError> {
        check_knots(&x, &y, "PiecewiseLinearFunction", 1)?;
        let n = x.len();
        let mut b = vec![0.0; n];
        for i in 0..n.saturating_sub(1) {
            b[i] = (y[i + 1] - y[i]) / TINY_NUMBER.max(x[i + 1] - x[i]);
        }
        if n > 1 {
            b[n - 1] = b[n - 2];
        }
        Ok(Self { x, y, b })
    }
    /// Knot abscissae.
    pub fn x(&self) -> &[f64] {
        &self.x
    }
    /// Knot values.
    pub fn y(&self) -> &[f64] {
        &self.y
    }
    fn eval(&self, a: f64) -> (f64, f64) {
        let (x, y, b) = (&self.x, &self.y, &self.b);
        let n = x.len();
        if n == 1 {
            return (y[0], 0.0);
        }
        if a < x[0] {
            return (y[0] + (a - x[0]) * b[0], b[0]);
        }
        if a > x[n - 1] {
            return (y[n - 1] + (a - x[n - 1]) * b[n - 1], b[n - 1]);
        }
        if (a - x[0]).abs() <= ROUNDOFF_ERROR {
            return (y[0], b[0]);
        }
        if (a - x[n - 1]).abs() <= ROUNDOFF_ERROR {
            return (y[n - 1], b[n - 1]);
        }
        let k = find_interval(x, a);
        (y[k] + (a - x[k]) * b[k], b[k])
    }
}

impl Function {
    /// Identity `f(x) = x`, what OpenSim puts on a TransformAxis that drives one coordinate.
    pub fn identity() -> Self {
        Function::Linear {
            slope: 1.0,
            intercept: 0.0,
        }
    }

    /// Value, first and second derivative at `x`.
    pub fn eval(&self, x: f64) -> (f64, f64, f64) {
        match self {
            Function::Constant(v) => (*v, 0.0, 0.0),
            Function::Linear { slope, intercept } => (slope * x + intercept, *slope, 0.0),
            Function::Spline(s) => s.eval(x),
            Function::PiecewiseLinear(p) => {
                let (v, d) = p.eval(x);
                (v, d, 0.0)
            }
            Function::PiecewiseConstant { x: xs, y } => {
                if xs.is_empty() {
                    return (f64::NAN, 0.0, 0.0);
                }
                let k = xs.iter().rposition(|&xi| xi <= x).unwrap_or(0);
                (y[k], 0.0, 0.0)
            }
            Function::Polynomial(coef) => {
                // Horner's scheme for the value and both derivatives.
                let (mut p, mut dp, mut ddp) = (0.0, 0.0, 0.0);
                for &a in coef {
                    ddp = ddp * x + 2.0 * dp;
                    dp = dp * x + p;
                    p = p * x + a;
                }
                (p, dp, ddp)
            }
            Function::Multiplier { scale, inner } => {
                let (v, d, dd) = inner.eval(x);
                (scale * v, scale * d, scale * dd)
            }
        }
    }

    /// Value at `x`.
    pub fn value(&self, x: f64) -> f64 {
        self.eval(x).0
    }
    /// First derivative at `x`.
    pub fn d1(&self, x: f64) -> f64 {
        self.eval(x).1
    }
    /// Second derivative at `x`.
    pub fn d2(&self, x: f64) -> f64 {
        self.eval(x).2
    }
    /// True for a function with no dependence on its argument.
    pub fn is_constant(&self) -> bool {
        matches!(self, Function::Constant(_))
    }
    /// True for `f(x) = x` exactly (OpenSim leaves such axes unscaled).
    pub fn is_identity(&self) -> bool {
        matches!(self, Function::Linear { slope, intercept } if *slope == 1.0 && *intercept == 0.0)
    }
    /// OpenSim's class name for this function, for messages and export.
    pub fn type_name(&self) -> &'static str {
        match self {
            Function::Constant(_) => "Constant",
            Function::Linear { .. } => "LinearFunction",
            Function::Spline(s) => match s.kind {
                SplineKind::Simm => "SimmSpline",
                SplineKind::Natural => "NaturalCubicSpline",
            },
            Function::PiecewiseLinear(_) => "PiecewiseLinearFunction",
            Function::PiecewiseConstant { .. } => "PiecewiseConstantFunction",
            Function::Polynomial(_) => "PolynomialFunction",
            Function::Multiplier { .. } => "MultiplierFunction",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fd(f: &Function, x: f64) -> (f64, f64) {
        let h = 1e-6;
        (
            (f.value(x + h) - f.value(x - h)) / (2.0 * h),
            (f.d1(x + h) - f.d1(x - h)) / (2.0 * h),
        )
    }

    #[test]
    fn splines_interpolate_knots_and_derivatives_match_finite_differences() {
        let x = vec![-1.0, -0.3, 0.2, 0.9, 1.5, 2.0];
        let y: Vec<f64> = x.iter().map(|v: &f64| (1.3 * v).sin() + 0.2 * v).collect();
        for kind in [SplineKind::Simm, SplineKind::Natural] {
            let f = Function::Spline(CubicSpline::new(kind, x.clone(), y.clone()).unwrap());
            for (xi, yi) in x.iter().zip(&y) {
                // Interpolation is exact up to round-off of the tridiagonal solve.
                assert!((f.value(*xi) - yi).abs() < 1e-12, "{kind:?} at {xi}");
            }
            for &a in &[-0.9, -0.1, 0.5, 1.2, 1.9] {
                let (d1, d2) = fd(&f, a);
                // Central differences with h = 1e-6 are accurate to ~1e-8 on these cubics.
                assert!((f.d1(a) - d1).abs() < 1e-7, "{kind:?} d1 at {a}");
                assert!((f.d2(a) - d2).abs() < 1e-6, "{kind:?} d2 at {a}");
            }
        }
    }

    #[test]
    fn simm_spline_reproduces_a_cubic_exactly() {
        // FMM end conditions are exact for cubic data (third derivative from divided
        // differences of a cubic is its true third derivative).
        let x: Vec<f64> = (0..7).map(|i| i as f64 * 0.4 - 1.0).collect();
        let cubic = |v: f64| 0.5 * v * v * v - v * v + 0.3 * v + 2.0;
        let y = x.iter().map(|&v| cubic(v)).collect();
        let f = Function::Spline(CubicSpline::new(SplineKind::Simm, x, y).unwrap());
        for a in [-0.95, -0.2, 0.33, 1.1] {
            assert!((f.value(a) - cubic(a)).abs() < 1e-12, "at {a}");
        }
    }

    #[test]
    fn natural_spline_has_zero_curvature_at_ends_and_linear_extrapolation() {
        let f = Function::Spline(
            CubicSpline::new(
                SplineKind::Natural,
                vec![0.0, 1.0, 2.5, 3.0],
                vec![0.0, 2.0, 1.0, 1.5],
            )
            .unwrap(),
        );
        // Second derivative at the end knots: evaluated just inside the range.
        assert!(f.d2(1e-9).abs() < 1e-6);
        assert!(f.d2(3.0 - 1e-9).abs() < 1e-6);
        let slope = f.d1(3.0);
        assert!((f.value(4.0) - (1.5 + slope)).abs() < 1e-12);
    }

    #[test]
    fn polynomial_linear_multiplier() {
        let p = Function::Polynomial(vec![2.0, -1.0, 3.0]); // 2x^2 - x + 3
        assert_eq!(p.eval(2.0), (9.0, 7.0, 4.0));
        let m = Function::Multiplier {
            scale: 2.0,
            inner: Box::new(Function::Linear {
                slope: 3.0,
                intercept: 1.0,
            }),
        };
        assert_eq!(m.eval(1.0), (8.0, 6.0, 0.0));
        let pl = Function::PiecewiseLinear(
            PiecewiseLinear::new(vec![0.0, 1.0, 2.0], vec![0.0, 1.0, 3.0]).unwrap(),
        );
        assert_eq!(pl.value(1.5), 2.0);
        assert_eq!(pl.value(3.0), 5.0);
        assert_eq!(pl.value(-1.0), -1.0);
    }

    #[test]
    fn bad_knots_are_errors() {
        assert!(CubicSpline::new(SplineKind::Simm, vec![0.0], vec![1.0]).is_err());
        assert!(CubicSpline::new(SplineKind::Simm, vec![0.0, 1.0], vec![1.0]).is_err());
        assert!(CubicSpline::new(SplineKind::Simm, vec![1.0, 0.0], vec![1.0, 2.0]).is_err());
        assert!(PiecewiseLinear::new(vec![0.0, f64::NAN], vec![1.0, 2.0]).is_err());
    }
}
