//! Scalar and vector primitives with the exact semantics of the codes reproduced.

/// C++'s `std::max(a, b)`: `a` unless `a < b` (so `b` is returned only when it is larger;
/// a NaN `a` is returned, a NaN `b` is not).
pub(crate) fn std_max(a: f64, b: f64) -> f64 {
    if a < b { b } else { a }
}

/// C++'s `std::min(a, b)`: `a` unless `b < a`.
pub(crate) fn std_min(a: f64, b: f64) -> f64 {
    if b < a { b } else { a }
}

/// Simbody's scaled infinity norm of the optimizers' stopping tests (its `projgr` for
/// L-BFGS-B, the same test in `LBFGSOptimizer`): `max_i |v_i| max(1, |x_i|) / max(0.1, |f|)`,
/// `v` the (projected) gradient, given component by component in the order of `x`. A NaN
/// component is skipped.
pub(crate) fn scaled_gradient_norm(f: f64, x: &[f64], v: impl Iterator<Item = f64>) -> f64 {
    let fscale = 1.0 / std_max(0.1, f.abs());
    let mut norm = 0.0;
    for (xi, vi) in x.iter().zip(v) {
        let xscale = std_max(1.0, xi.abs());
        norm = std_max(norm, vi.abs() * fscale * xscale);
    }
    norm
}
