//! Errors of the trial types: shapes that do not fit and data that breaks a type's invariants.

use thiserror::Error;

/// An in-memory operation whose shapes do not fit.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum ShapeError {
    /// A row or column has the wrong length.
    #[error("{what}: expected length {expected}, got {found}")]
    Length {
        /// What was being checked.
        what: String,
        /// Required length.
        expected: usize,
        /// Length given.
        found: usize,
    },
}

/// Data that cannot form a trial type: each variant names the item (label, frame) at fault.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum TrialError {
    /// Lengths do not agree (frames x labels).
    #[error(transparent)]
    Shape(#[from] ShapeError),
    /// Two columns (markers, coordinates, loads) carry the same label.
    #[error("label '{label}' appears twice (positions {first} and {second}, 0-based)")]
    DuplicateLabel {
        /// The repeated label.
        label: String,
        /// Index of its first occurrence.
        first: usize,
        /// Index of the repeat.
        second: usize,
    },
    /// A time is not finite or not after the previous one.
    #[error(
        "time at frame {frame} (0-based) is {time}, not finite or not after the previous frame's"
    )]
    Time {
        /// 0-based frame.
        frame: usize,
        /// The offending value (s).
        time: f64,
    },
}
