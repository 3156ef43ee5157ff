//! GcvSpline against OpenSim 4.6's GCVSpline (fixture from tools/signal_reference.py).

mod common;
use common::*;
use talus_signal::{GcvSpline, SmoothingCriterion};

fn criterion(ev: f64) -> SmoothingCriterion {
    // OpenSim's GCVSpline: negative error variance -> SplineFitter::fitFromGCV,
    // otherwise fitFromErrorVariance(ev).
    if ev < 0.0 {
        SmoothingCriterion::GeneralizedCrossValidation
    } else {
        SmoothingCriterion::ErrorVariance(ev)
    }
}

#[test]
fn gcv_spline_matches_opensim() {
    let fx = fixture("gcv_synthetic.json");
    let cases = fx["cases"].as_array().unwrap();
    assert!(cases.len() >= 16);
    let mut worst_coef = 0.0_f64;
    let mut worst_deriv = vec![0.0_f64; 9];
    for case in cases {
        let label = case["label"].as_str().unwrap();
        let degree = case["degree"].as_u64().unwrap() as usize;
        let ev = case["error_variance"].as_f64().unwrap();
        let x = f64s(&case["x"]);
        let y = f64s(&case["y"]);
        let spline = GcvSpline::fit(&x, &y, degree, criterion(ev)).unwrap();
        let coef_err = rel_err(spline.coefficients(), &f64s(&case["coefficients"]), 1e-300);
        worst_coef = worst_coef.max(coef_err);
        let t = f64s(&case["t"]);
        for (order, expected) in f64s2(&case["derivatives"]).iter().enumerate() {
            let got: Vec<f64> = t.iter().map(|&ti| spline.derivative(order, ti)).collect();
            if order > degree {
                // Above the degree both are identically zero.
                assert!(
                    got.iter().chain(expected).all(|v| *v == 0.0),
                    "{label} order {order}"
                );
                continue;
            }
            let e = rel_err(&got, expected, 1e-300);
            worst_deriv[order] = worst_deriv[order].max(e);
            // Tolerance 0 (bit-exact): the fit and the evaluation use only IEEE-754 +,-,*,/ and
            // abs, in GCVSPL's order of operations, so the result is fully determined. Any
            // difference means a deviation from OpenSim's arithmetic (which for GCV/positive
            // variance modes shows up as ~1e-8..1e-6 through a different search path).
            assert!(e == 0.0, "{label}: derivative {order} relative error {e:e}");
        }
        // Coefficients: same reasoning (tolerance 0).
        assert!(
            coef_err == 0.0,
            "{label}: coefficient relative error {coef_err:e}"
        );
    }
    eprintln!("worst coefficient error {worst_coef:e}, derivatives {worst_deriv:?}");
}

#[test]
fn error_variance_zero_nearly_interpolates() {
    // OpenSim's default (error variance 0) drives p towards its lower clamp 1e-15/el (the search
    // may stop a little above it where the criterion is rounding noise): residuals are tiny.
    let x: Vec<f64> = (0..30).map(|i| (i as f64 * 0.1).powf(1.2)).collect();
    let y: Vec<f64> = x.iter().map(|v| (3.0 * v).sin()).collect();
    for degree in [1, 3, 5, 7] {
        let s = GcvSpline::opensim(&x, &y, degree).unwrap();
        // Mean squared residual at rounding level (values are O(1)): 1e-20.
        assert!(s.stats().mean_squared_residual < 1e-20, "degree {degree}");
        for (xi, yi) in x.iter().zip(&y) {
            // 1e-9: p el = 1e-15 leaves a relative residual far below this.
            assert!((s.value(*xi) - yi).abs() < 1e-9, "degree {degree} at {xi}");
        }
    }
}

#[test]
fn polynomial_derivatives_are_exact_for_smooth_fit() {
    // A cubic is reproduced by an (almost) interpolating quintic natural spline only where the
    // natural end conditions allow; check interior derivatives of a quintic fit of a cubic.
    let x: Vec<f64> = (0..60).map(|i| i as f64 * 0.05).collect();
    let f = |t: f64| 0.5 * t * t * t - t * t + 2.0;
    let y: Vec<f64> = x.iter().map(|&t| f(t)).collect();
    let s = GcvSpline::opensim(&x, &y, 5).unwrap();
    let t = 1.4321;
    // 1e-6: interior, far from the natural boundary; fit error of an interpolant.
    assert!((s.derivative(1, t) - (1.5 * t * t - 2.0 * t)).abs() < 1e-6);
    assert!((s.derivative(2, t) - (3.0 * t - 2.0)).abs() < 1e-5);
}

#[test]
fn bad_input_is_an_error() {
    let x = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
    let y = [0.0; 6];
    assert!(GcvSpline::opensim(&x, &y, 4).is_err());
    assert!(GcvSpline::opensim(&x, &y, 9).is_err());
    assert!(GcvSpline::opensim(&x[..5], &y[..5], 5).is_err());
    assert!(GcvSpline::opensim(&x, &y[..5], 3).is_err());
    assert!(GcvSpline::opensim(&[0.0, 1.0, 1.0, 2.0], &[0.0; 4], 3).is_err());
    assert!(GcvSpline::opensim(&[0.0, 1.0, f64::NAN, 2.0], &[0.0; 4], 3).is_err());
    assert!(GcvSpline::fit(&x, &y, 3, SmoothingCriterion::SmoothingParameter(-1.0)).is_err());
    assert!(GcvSpline::fit(&x, &y, 3, SmoothingCriterion::DegreesOfFreedom(100.0)).is_err());
}

#[test]
fn no_panic_over_sizes_and_evaluation_points() {
    // Every size from the minimum up, every degree, evaluation everywhere incl. outside.
    for degree in [1usize, 3, 5, 7] {
        let m = degree.div_ceil(2);
        for n in 2 * m..2 * m + 12 {
            let x: Vec<f64> = (0..n).map(|i| i as f64 + 0.1 * (i as f64).sin()).collect();
            let y: Vec<f64> = x.iter().map(|v| v.cos()).collect();
            for crit in [
                SmoothingCriterion::ErrorVariance(0.0),
                SmoothingCriterion::GeneralizedCrossValidation,
                SmoothingCriterion::SmoothingParameter(0.3),
            ] {
                let s = GcvSpline::fit(&x, &y, degree, crit).unwrap();
                for k in -10..(10 * n as i32 + 10) {
                    let t = k as f64 * 0.1;
                    for order in 0..=degree + 1 {
                        assert!(s.derivative(order, t).is_finite());
                    }
                }
            }
        }
    }
}
