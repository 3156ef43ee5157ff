//! Statistics on curves for talus studies (issue "Studies"): statistical parametric mapping
//! of 1-D curves ([`spm`]: one-sample, paired and two-sample t tests with random-field-theory
//! thresholds and cluster p values, spm1d's conventions and numbers) and [`curves`] (a signal
//! cut between two events and resampled to % of the interval, mean and SD over curves, RMS
//! difference, correlation, the fraction inside a literature band).
//!
//! Curves are `J` rows of `Q` nodes (`&[Vec<f64>]`), e.g. a joint angle of each subject at
//! 101 points of stance; every row the same length, every value finite ([`StatsError`]).

pub mod curves;
pub mod spm;

pub use spm::{Cluster, Inference, SpmT, ttest, ttest_paired, ttest2};

/// What a test refuses, naming the group, curve and node.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StatsError {
    /// Too few curves for the test.
    #[error("group '{group}' has {found} curves; the test needs at least {needed}")]
    TooFewCurves {
        group: &'static str,
        found: usize,
        needed: usize,
    },
    /// Curves of fewer than 2 nodes.
    #[error("curves of {found} nodes; a field needs at least 2")]
    TooFewNodes { found: usize },
    /// A curve of another length than the first.
    #[error("group '{group}', curve {curve}: {found} nodes, the first has {expected}")]
    Ragged {
        group: &'static str,
        curve: usize,
        found: usize,
        expected: usize,
    },
    /// A value that is NaN or infinite.
    #[error("group '{group}', curve {curve}, node {node}: not a finite number")]
    NotFinite {
        group: &'static str,
        curve: usize,
        node: usize,
    },
    /// A signal that cannot be cut and resampled as asked (the reason).
    #[error("cannot normalise: {0}")]
    Normalise(String),
    /// Paired groups of different sizes.
    #[error("paired groups differ: a has {} curves of {} nodes, b {} of {}", a.0, a.1, b.0, b.1)]
    Unpaired {
        a: (usize, usize),
        b: (usize, usize),
    },
}
