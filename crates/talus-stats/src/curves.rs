//! Curves of a study: a signal cut between two events and resampled to `n` points of the
//! interval (`% stance` at 101 points: 0, 1, ..., 100 %), their mean and SD (the thesis: per
//! subject the mean of its trials, then mean and SD over subjects), and the figures that
//! compare two curves or a curve with a literature band.

use serde::Serialize;

use crate::StatsError;

/// `values` (at `time`, increasing) between `start` and `end` (s) at `n` equally spaced points
/// (the first at `start`, the last at `end`), by linear interpolation: a trial's stance as
/// 0-100 % with `n = 101`.
///
/// # Errors
/// [`StatsError::Normalise`] when the lengths differ, `time` is not increasing, a value is not
/// finite, `n < 2`, or `[start, end]` is empty or not inside `time`.
pub fn normalise(
    time: &[f64],
    values: &[f64],
    start: f64,
    end: f64,
    n: usize,
) -> Result<Vec<f64>, StatsError> {
    let bad = |why: String| Err(StatsError::Normalise(why));
    if time.len() != values.len() || time.len() < 2 {
        return bad(format!(
            "{} times and {} values (at least 2 each, as many of both)",
            time.len(),
            values.len()
        ));
    }
    if let Some(k) = time
        .windows(2)
        .position(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
    {
        return bad(format!("time not increasing at sample {}", k + 1));
    }
    if let Some(k) = values.iter().position(|v| !v.is_finite()) {
        return bad(format!("value {k} is not finite"));
    }
    let ordered = start.partial_cmp(&end) == Some(std::cmp::Ordering::Less);
    if n < 2 || !ordered || start < time[0] || end > time[time.len() - 1] {
        return bad(format!(
            "interval {start}-{end} s at {n} points is not inside the data's {}-{} s",
            time[0],
            time[time.len() - 1]
        ));
    }
    let mut k = 0;
    Ok((0..n)
        .map(|i| {
            let t = start + (end - start) * i as f64 / (n - 1) as f64;
            while k + 2 < time.len() && time[k + 1] < t {
                k += 1;
            }
            let u = (t - time[k]) / (time[k + 1] - time[k]);
            values[k] + u.clamp(0.0, 1.0) * (values[k + 1] - values[k])
        })
        .collect())
}

/// Mean and sample standard deviation (`J - 1` in the denominator; 0 for one curve) at every
/// point of `curves` (rows of equal length).
///
/// # Errors
/// No curves, ragged rows or a value that is not finite.
pub fn mean_sd(curves: &[Vec<f64>]) -> Result<(Vec<f64>, Vec<f64>), StatsError> {
    let Some(first) = curves.first() else {
        return Err(StatsError::TooFewCurves {
            group: "curves",
            found: 0,
            needed: 1,
        });
    };
    let q = first.len();
    for (j, c) in curves.iter().enumerate() {
        if c.len() != q {
            return Err(StatsError::Ragged {
                group: "curves",
                curve: j,
                found: c.len(),
                expected: q,
            });
        }
        if let Some(n) = c.iter().position(|v| !v.is_finite()) {
            return Err(StatsError::NotFinite {
                group: "curves",
                curve: j,
                node: n,
            });
        }
    }
    let jn = curves.len() as f64;
    let mean: Vec<f64> = (0..q)
        .map(|n| curves.iter().map(|c| c[n]).sum::<f64>() / jn)
        .collect();
    let sd = (0..q)
        .map(|n| {
            if curves.len() < 2 {
                return 0.0;
            }
            let ss: f64 = curves.iter().map(|c| (c[n] - mean[n]).powi(2)).sum();
            (ss / (jn - 1.0)).sqrt()
        })
        .collect();
    Ok((mean, sd))
}

/// How two curves (or a curve and a band) compare.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Comparison {
    /// RMS of the difference.
    pub rms_difference: f64,
    /// Largest absolute difference.
    pub max_difference: f64,
    /// Pearson correlation (NaN when either curve is constant).
    pub correlation: f64,
}

/// RMS and largest difference and Pearson correlation of `a` and `b` (same length).
///
/// # Errors
/// Different lengths, fewer than 2 points, or a value that is not finite.
pub fn compare(a: &[f64], b: &[f64]) -> Result<Comparison, StatsError> {
    let rows = [a.to_vec(), b.to_vec()];
    crate::spm::check_rows("a and b", &rows, 1)?;
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb, mut ss, mut mx) = (0.0, 0.0, 0.0, 0.0, 0.0_f64);
    for (x, y) in a.iter().zip(b) {
        let (da, db) = (x - ma, y - mb);
        sab += da * db;
        saa += da * da;
        sbb += db * db;
        ss += (x - y) * (x - y);
        mx = mx.max((x - y).abs());
    }
    Ok(Comparison {
        rms_difference: (ss / n).sqrt(),
        max_difference: mx,
        correlation: sab / (saa * sbb).sqrt(),
    })
}

/// The fraction of the points of `curve` inside `[lower, upper]` (a literature band; same
/// lengths).
///
/// # Errors
/// Different lengths, or a value that is not finite.
pub fn fraction_inside(curve: &[f64], lower: &[f64], upper: &[f64]) -> Result<f64, StatsError> {
    let rows = [curve.to_vec(), lower.to_vec(), upper.to_vec()];
    crate::spm::check_rows("curve and band", &rows, 1)?;
    let inside = curve
        .iter()
        .zip(lower.iter().zip(upper))
        .filter(|(v, (lo, hi))| *v >= lo && *v <= hi)
        .count();
    Ok(inside as f64 / curve.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalise_is_exact_on_a_line_and_hits_the_events() {
        // A line sampled at 60 Hz with a jitter-free clock: the resampled line is exact (1e-12).
        let time: Vec<f64> = (0..121).map(|i| i as f64 / 60.0).collect();
        let v: Vec<f64> = time.iter().map(|t| 3.0 * t - 1.0).collect();
        let c = normalise(&time, &v, 0.25, 1.65, 101).expect("normalised");
        assert_eq!(c.len(), 101);
        for (i, y) in c.iter().enumerate() {
            let t = 0.25 + 1.4 * i as f64 / 100.0;
            assert!((y - (3.0 * t - 1.0)).abs() < 1e-12, "{i}: {y}");
        }
        assert!(
            normalise(&time, &v, 1.0, 2.5, 101).is_err(),
            "end beyond the data"
        );
        assert!(
            normalise(&time, &v, 1.0, 1.0, 101).is_err(),
            "empty interval"
        );
    }

    #[test]
    fn mean_sd_and_comparisons_are_their_closed_forms() {
        let curves = vec![vec![1.0, 2.0, 3.0], vec![3.0, 2.0, 5.0]];
        let (m, s) = mean_sd(&curves).expect("mean");
        assert_eq!(m, vec![2.0, 2.0, 4.0]);
        // sqrt(((1-2)^2 + (3-2)^2) / 1) = sqrt(2); 0; sqrt(2).
        let r2 = 2f64.sqrt();
        assert!((s[0] - r2).abs() < 1e-15 && s[1] == 0.0 && (s[2] - r2).abs() < 1e-15);
        let a = [0.0, 1.0, 2.0, 3.0];
        let b = [1.0, 3.0, 5.0, 7.0]; // 2a + 1: correlation 1, differences 1, 2, 3, 4
        let c = compare(&a, &b).expect("compare");
        assert!((c.correlation - 1.0).abs() < 1e-15);
        assert!((c.rms_difference - (30.0f64 / 4.0).sqrt()).abs() < 1e-15);
        assert_eq!(c.max_difference, 4.0);
        let f = fraction_inside(&a, &[0.5; 4], &[2.0; 4]).expect("band");
        assert_eq!(f, 0.5);
        assert!(compare(&a, &b[..3]).is_err());
    }
}
