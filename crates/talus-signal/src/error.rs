//! Error type of talus-signal.

use thiserror::Error;

/// Everything that can go wrong in talus-signal. No function of this crate panics on bad input;
/// each returns one of these instead.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SignalError {
    /// Two inputs that must have the same length do not.
    #[error("{what}: expected {expected} values, found {found}")]
    LengthMismatch {
        /// Which input (e.g. "column 3").
        what: String,
        /// Expected number of values.
        expected: usize,
        /// Number of values given.
        found: usize,
    },
    /// Not enough samples for the requested operation.
    #[error("{what}: needs at least {needed} samples, got {found}")]
    TooFewSamples {
        /// The operation.
        what: &'static str,
        /// Minimum number of samples.
        needed: usize,
        /// Number of samples given.
        found: usize,
    },
    /// The abscissae (times) are not strictly increasing.
    #[error("{what}: abscissae must be strictly increasing, but x[{index}] = {value} follows x[{}] = {previous}", .index - 1)]
    NotIncreasing {
        /// The operation.
        what: &'static str,
        /// Index of the offending sample (>= 1).
        index: usize,
        /// `x[index - 1]`.
        previous: f64,
        /// `x[index]`.
        value: f64,
    },
    /// A value that must be finite is NaN or infinite.
    #[error("{what}: value at index {index} is not finite ({value})")]
    NonFinite {
        /// Which input.
        what: String,
        /// Index of the value.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A spline degree that is not 1, 3, 5 or 7.
    #[error("spline degree must be odd and between 1 and 7, got {0}")]
    InvalidDegree(usize),
    /// A scalar parameter out of its valid range.
    #[error("parameter {name} = {value} is invalid: {expected}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
    /// The requested output time range selects no samples.
    #[error("time range [{start}, {end}] selects no rows of the data (first {first}, last {last})")]
    EmptyTimeRange {
        /// Requested start.
        start: f64,
        /// Requested end.
        end: f64,
        /// First time of the (processed) data.
        first: f64,
        /// Last time of the (processed) data.
        last: f64,
    },
    /// Error reported by the `butterworth` crate.
    #[error("butterworth filter: {0}")]
    Butterworth(String),
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, SignalError>;

/// Checks that all values are finite.
pub(crate) fn check_finite(what: &str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(SignalError::NonFinite {
            what: what.to_string(),
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}

/// Checks that `x` is strictly increasing.
pub(crate) fn check_increasing(what: &'static str, x: &[f64]) -> Result<()> {
    for (i, w) in x.windows(2).enumerate() {
        // `!(a < b)` also rejects NaN.
        if w[0].partial_cmp(&w[1]) != Some(std::cmp::Ordering::Less) {
            return Err(SignalError::NotIncreasing {
                what,
                index: i + 1,
                previous: w[0],
                value: w[1],
            });
        }
    }
    Ok(())
}
