//! Why a synthetic trial cannot be made.

use talus_trial::TrialError;
use thiserror::Error;

/// An error of [`crate::synthesise`], [`crate::markers_from_trajectory`], the gait cycle
/// ([`crate::GaitCycle`]) or the faults ([`crate::faulty_markers`]).
#[derive(Debug, Error)]
pub enum SynthError {
    /// A setting is out of its range (the message names it and its value).
    #[error("stance settings: {0}")]
    Settings(String),
    /// The model lacks a body the stance needs (it needs the right foot of `talus-foot`).
    #[error("the model has no body '{0}' (the synthetic stance needs talus-foot's right foot)")]
    MissingBody(String),
    /// The model lacks a coordinate the stance needs.
    #[error(
        "the model has no coordinate '{0}' (the synthetic stance needs talus-foot's 8-DOF right foot)"
    )]
    MissingCoordinate(String),
    /// A trajectory's coordinates are not the model's, in the model's order.
    #[error(
        "the trajectory's coordinates are not the model's: {found} labels, the model has {expected} (first difference at index {index})"
    )]
    Coordinates {
        /// The model's number of coordinates.
        expected: usize,
        /// The trajectory's.
        found: usize,
        /// First index whose label differs (or the shorter length).
        index: usize,
    },
    /// The shank's six coordinates cannot place the calcaneus as prescribed at a frame (the
    /// model is not the foot the curves were made for).
    #[error("shank pose at frame {frame} (0-based): {what}")]
    Shank {
        /// 0-based frame.
        frame: usize,
        /// What failed, with the figure.
        what: String,
    },
    /// A clamped coordinate's truth leaves its range (a truth the model's limits forbid would
    /// bias the IK that enforces them).
    #[error(
        "coordinate '{coordinate}' goes from {:.4} to {:.4}, outside its clamped range [{:.4}, {:.4}]",
        extremes[0], extremes[1], range[0], range[1]
    )]
    OutOfRange {
        /// The coordinate.
        coordinate: String,
        /// Smallest and largest value of its curve (rad or m).
        extremes: [f64; 2],
        /// Its range (rad or m).
        range: [f64; 2],
    },
    /// A trial type rejected the data: times not finite and increasing, or lengths that do not
    /// agree (from [`crate::model_trajectory`]'s inputs).
    #[error(transparent)]
    Trial(#[from] TrialError),
}
