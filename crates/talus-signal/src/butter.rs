//! Standard zero-lag Butterworth low-pass (SciPy `filtfilt` conventions).

use crate::error::{Result, SignalError, check_finite};
use butterworth::{Cutoff, Filter};

/// Zero-lag Butterworth low-pass, equal to SciPy's
/// `filtfilt(*butter(order, cutoff, fs=fs), signal)` with its defaults.
///
/// * `signal`: uniformly sampled values (any unit), more than `3 (order + 1)` samples.
/// * `fs`: sample rate in Hz (> 0).
/// * `cutoff_hz`: cutoff of each pass in Hz, `0 < cutoff_hz < fs / 2`. Running the filter
///   twice squares the magnitude response: the -3 dB point of the result is lower than
///   `cutoff_hz` (no correction is applied).
/// * `order`: order of each pass (>= 1); the effective order is `2 order`.
///
/// Padding: the signal is extended at each end by `3 (order + 1)` samples of odd reflection
/// (`2 x_0 - x_k`, `2 x_{n-1} - x_{n-1-k}`), SciPy's `padtype="odd"`, `padlen=3*max(len(a),
/// len(b))`; each pass starts from the steady state for the first sample of its input
/// (`lfilter_zi` scaled), and the padding is cut off afterwards.
///
/// This is *not* OpenSim's filter: for that use [`crate::lowpass_iir_opensim`].
///
/// Errors: [`SignalError::InvalidParameter`] (order 0, bad `fs` or cutoff),
/// [`SignalError::TooFewSamples`], [`SignalError::NonFinite`], [`SignalError::Butterworth`].
pub fn butterworth_filtfilt(
    signal: &[f64],
    fs: f64,
    cutoff_hz: f64,
    order: usize,
) -> Result<Vec<f64>> {
    if order == 0 {
        return Err(SignalError::InvalidParameter {
            name: "order",
            value: 0.0,
            expected: "an order of at least 1",
        });
    }
    if !(fs > 0.0 && fs.is_finite()) {
        return Err(SignalError::InvalidParameter {
            name: "fs",
            value: fs,
            expected: "a positive, finite sample rate in Hz",
        });
    }
    if !(cutoff_hz > 0.0 && cutoff_hz < fs / 2.0) {
        return Err(SignalError::InvalidParameter {
            name: "cutoff_hz",
            value: cutoff_hz,
            expected: "0 < cutoff < fs / 2",
        });
    }
    let padlen = 3 * (order + 1);
    if signal.len() <= padlen {
        return Err(SignalError::TooFewSamples {
            what: "butterworth_filtfilt",
            needed: padlen + 1,
            found: signal.len(),
        });
    }
    check_finite("butterworth_filtfilt signal", signal)?;
    let filter = Filter::new(order, fs, Cutoff::LowPass(cutoff_hz))
        .map_err(|e| SignalError::Butterworth(e.to_string()))?;
    filter
        .bidirectional_with_padding(&signal.to_vec(), padlen)
        .map_err(|e| SignalError::Butterworth(e.to_string()))
}
