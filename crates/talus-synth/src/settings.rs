//! What a synthetic stance is made with.

use serde::{Deserialize, Serialize};

use crate::SynthError;

/// Settings of [`crate::synthesise`]. `Default` is the stance of `talus demo`; a settings
/// file (JSON, ...) may give any subset of the fields, the rest take their defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StanceSettings {
    /// Sampling rate of markers and loads (Hz, finite, > 0). Default 100.
    pub rate_hz: f64,
    /// Stance duration, heel strike to toe-off (s, finite, > 0). Default 0.6.
    pub stance_s: f64,
    /// Standard deviation of the marker noise, per coordinate (m, finite, >= 0). Default 0.001.
    pub marker_noise_m: f64,
    /// Seed of the noise generator ([`crate::Rng::new`]; 0 is replaced by a fixed non-zero
    /// state). Default 20240601.
    pub seed: u64,
    /// Body mass of the subject (kg, finite, > 0): the ground reaction's scale (its vertical
    /// peak is 1.1 times the body weight). Default 75.
    pub body_mass_kg: f64,
}

impl Default for StanceSettings {
    fn default() -> Self {
        StanceSettings {
            rate_hz: 100.0,
            stance_s: 0.6,
            marker_noise_m: 0.001,
            seed: 20_240_601,
            body_mass_kg: 75.0,
        }
    }
}

impl StanceSettings {
    /// Number of frames: `round(stance_s * rate_hz) + 1`, heel strike and toe-off included
    /// (meaningful once [`StanceSettings::validate`] passes).
    pub fn frames(&self) -> usize {
        (self.stance_s * self.rate_hz).round() as usize + 1
    }

    /// Checks the ranges documented on each field and that there are at least two frames.
    ///
    /// # Errors
    /// [`SynthError::Settings`] naming the first field out of range.
    pub fn validate(&self) -> Result<(), SynthError> {
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let bad = if !positive(self.rate_hz) {
            Some(("rate_hz", self.rate_hz, "> 0"))
        } else if !positive(self.stance_s) {
            Some(("stance_s", self.stance_s, "> 0"))
        } else if !(self.marker_noise_m.is_finite() && self.marker_noise_m >= 0.0) {
            Some(("marker_noise_m", self.marker_noise_m, ">= 0"))
        } else if !positive(self.body_mass_kg) {
            Some(("body_mass_kg", self.body_mass_kg, "> 0"))
        } else {
            None
        };
        if let Some((field, value, range)) = bad {
            return Err(SynthError::Settings(format!(
                "{field} is {value}, must be finite and {range}"
            )));
        }
        if self.frames() < 2 {
            return Err(SynthError::Settings(format!(
                "stance_s * rate_hz = {} gives {} frame(s); at least 2 are needed",
                self.stance_s * self.rate_hz,
                self.frames()
            )));
        }
        Ok(())
    }
}
