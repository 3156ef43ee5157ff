//! Marker trajectories: what a `.trc` file or a C3D's points hold, in metres, with the frames
//! where a marker was not seen marked missing.

use serde::{Deserialize, Serialize};

use crate::{ShapeError, TrialError, check_labels, check_times};

/// Measured marker positions over a trial.
///
/// Invariants (checked by [`Markers::new`]): labels are unique; times are finite and strictly
/// increasing; `positions` has `nframes * nmarkers` entries, frame-major (`[f * nmarkers + m]`),
/// in metres in the lab (ground) frame. A position with any non-finite component is *missing*:
/// it is stored as `[NaN; 3]` and [`Markers::is_missing`] says so.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Markers {
    labels: Vec<String>,
    time: Vec<f64>,
    positions: Vec<[f64; 3]>,
    missing: Vec<bool>,
}

const MISSING: [f64; 3] = [f64::NAN; 3];

impl Markers {
    /// Builds the trajectories of `labels` at `time` (s) from frame-major `positions` (m).
    ///
    /// # Errors
    /// [`TrialError::DuplicateLabel`], [`TrialError::Time`], or a [`ShapeError`] when
    /// `positions.len() != time.len() * labels.len()`.
    pub fn new(
        labels: Vec<String>,
        time: Vec<f64>,
        mut positions: Vec<[f64; 3]>,
    ) -> Result<Markers, TrialError> {
        check_labels(&labels)?;
        check_times(&time)?;
        if positions.len() != time.len() * labels.len() {
            return Err(ShapeError::Length {
                what: "marker positions (frames x markers)".into(),
                expected: time.len() * labels.len(),
                found: positions.len(),
            }
            .into());
        }
        let missing: Vec<bool> = positions
            .iter()
            .map(|p| !p.iter().all(|v| v.is_finite()))
            .collect();
        for (p, &m) in positions.iter_mut().zip(&missing) {
            if m {
                *p = MISSING;
            }
        }
        Ok(Markers {
            labels,
            time,
            positions,
            missing,
        })
    }

    /// Marker labels, in column order.
    pub fn labels(&self) -> &[String] {
        &self.labels
    }

    /// Time of each frame (s).
    pub fn time(&self) -> &[f64] {
        &self.time
    }

    /// Number of frames.
    pub fn nframes(&self) -> usize {
        self.time.len()
    }

    /// Number of markers.
    pub fn nmarkers(&self) -> usize {
        self.labels.len()
    }

    /// Index of the marker called `label` (exact match).
    pub fn find(&self, label: &str) -> Option<usize> {
        self.labels.iter().position(|l| l == label)
    }

    /// The positions of frame `f` (m), one per marker; missing ones are NaN.
    ///
    /// # Panics
    /// If `f >= nframes()`.
    #[track_caller]
    pub fn frame(&self, f: usize) -> &[[f64; 3]] {
        let n = self.nmarkers();
        &self.positions[f * n..(f + 1) * n]
    }

    /// Position of marker `m` at frame `f` (m), `None` when missing.
    ///
    /// # Panics
    /// If `f` or `m` is out of range.
    #[track_caller]
    pub fn position(&self, f: usize, m: usize) -> Option<[f64; 3]> {
        assert!(m < self.nmarkers(), "marker index {m} out of range");
        let i = f * self.nmarkers() + m;
        (!self.missing[i]).then(|| self.positions[i])
    }

    /// True when marker `m` was not seen at frame `f`.
    ///
    /// # Panics
    /// If `f` or `m` is out of range.
    #[track_caller]
    pub fn is_missing(&self, f: usize, m: usize) -> bool {
        assert!(m < self.nmarkers(), "marker index {m} out of range");
        self.missing[f * self.nmarkers() + m]
    }

    /// Every position, frame-major (`[f * nmarkers + m]`), missing ones NaN.
    pub fn positions(&self) -> &[[f64; 3]] {
        &self.positions
    }

    /// The missing mask, parallel to [`Markers::positions`].
    pub fn missing_mask(&self) -> &[bool] {
        &self.missing
    }

    /// The frames `range` as trajectories of their own.
    ///
    /// # Panics
    /// If the range is out of bounds.
    #[track_caller]
    pub fn frames(&self, range: std::ops::Range<usize>) -> Markers {
        let n = self.nmarkers();
        Markers {
            labels: self.labels.clone(),
            time: self.time[range.clone()].to_vec(),
            positions: self.positions[range.start * n..range.end * n].to_vec(),
            missing: self.missing[range.start * n..range.end * n].to_vec(),
        }
    }
}
