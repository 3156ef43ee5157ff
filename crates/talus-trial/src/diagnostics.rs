//! What a tool says about its work, frame by frame and as warnings, in a form a report, a JSON
//! summary or a study's exclusion rule can read without parsing prose.

use serde::{Deserialize, Serialize};

/// How one frame of a tool's work ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrameStatus {
    /// Solved as asked.
    Ok,
    /// The solver stopped before its convergence test held; the result is its last iterate.
    NotConverged,
    /// Some inputs of the frame were missing or rejected; solved from the rest.
    Degraded,
    /// Nothing could be computed for the frame (e.g. no marker seen); values are held or NaN,
    /// as the tool documents.
    Skipped,
}

/// One frame's outcome: status, iterations and the residual the tool minimises or checks
/// (markers: m; moments: N m), so that the worst frames can be found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameDiagnostic {
    /// Frame time (s).
    pub time: f64,
    /// Outcome.
    pub status: FrameStatus,
    /// Solver iterations (0 where the tool does not iterate).
    pub iterations: usize,
    /// Root mean square of the residuals (tool-specific unit, see the tool).
    pub residual_rms: f64,
    /// Largest residual (same unit).
    pub residual_max: f64,
}

/// What kind of warning: a stable code that reports and rules match on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WarningCode {
    /// The model or a setup has something talus does not use (named in the message).
    Unsupported,
    /// A task, marker or coordinate named in a setup is not in the model or the data.
    NotFound,
    /// A marker is missing at some frames.
    MarkerMissing,
    /// A marker is never seen in the frames used.
    MarkerNeverSeen,
    /// A measurement was rejected as an outlier (gate, robust rule).
    Rejected,
    /// A measurement looks like an outlier but was kept (rejecting it would leave the
    /// estimate under-determined, or too many were rejected already): the result follows it.
    OutlierKept,
    /// A frame's solve did not converge.
    NotConverged,
    /// A coordinate the model has is absent from the data; held at its default.
    CoordinateMissing,
    /// A coordinate cannot be estimated from the data (no marker observes it).
    Unobservable,
    /// A value lies outside the range it should have (joint range, physical bound).
    OutOfRange,
    /// Anything else, described by the message.
    Other,
}

/// One warning, with what it concerns. Identical warnings (same code, subject and message)
/// are kept once with a count and the frames they occurred at.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Warning {
    /// Kind.
    pub code: WarningCode,
    /// Human-readable message (without the frame: see `frames`).
    pub message: String,
    /// The marker, coordinate, force or element it concerns, if one.
    pub subject: Option<String>,
    /// 0-based frames it occurred at (empty: not frame-specific).
    pub frames: Vec<usize>,
    /// How many times it was raised.
    pub count: usize,
}

/// A tool's per-frame outcomes and its warnings.
///
/// Besides the deduplicated [`Warning`]s it keeps the order in which every occurrence was
/// raised (see [`Diagnostics::occurrences`]), so that a log can list them as they happened.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Diagnostics {
    /// One entry per output frame (empty for tools without frames).
    pub frames: Vec<FrameDiagnostic>,
    /// Warnings, deduplicated, in the order first raised.
    pub warnings: Vec<Warning>,
    /// Every occurrence in the order raised: (index into `warnings`, frame).
    #[serde(default)]
    raised: Vec<(usize, Option<usize>)>,
}

impl Diagnostics {
    /// Records a warning; a repeat of an earlier one (same code, subject, message) only adds
    /// its frame and counts.
    pub fn warn(
        &mut self,
        code: WarningCode,
        subject: Option<&str>,
        frame: Option<usize>,
        message: impl Into<String>,
    ) {
        let message = message.into();
        let found = self.warnings.iter().position(|w| {
            w.code == code && w.subject.as_deref() == subject && w.message == message
        });
        let index = match found {
            Some(i) => {
                self.warnings[i].count += 1;
                i
            }
            None => {
                self.warnings.push(Warning {
                    code,
                    message,
                    subject: subject.map(str::to_string),
                    frames: Vec::new(),
                    count: 1,
                });
                self.warnings.len() - 1
            }
        };
        if let Some(f) = frame {
            self.warnings[index].frames.push(f);
        }
        self.raised.push((index, frame));
    }

    /// Every occurrence of a warning in the order raised, with its frame (0-based, `None`
    /// when not frame-specific). A warning raised `count` times appears `count` times.
    pub fn occurrences(&self) -> impl Iterator<Item = (&Warning, Option<usize>)> {
        self.raised.iter().map(|&(i, f)| (&self.warnings[i], f))
    }

    /// The occurrences as text lines, in the order raised: the message, preceded by
    /// `frame_prefix(frame)` for a frame-specific one.
    pub fn lines(&self, frame_prefix: impl Fn(usize) -> String) -> Vec<String> {
        self.occurrences()
            .map(|(w, f)| match f {
                Some(f) => format!("{}{}", frame_prefix(f), w.message),
                None => w.message.clone(),
            })
            .collect()
    }

    /// Raises every occurrence of `other`'s warnings here, in `other`'s order (frames kept as
    /// they are), and appends its per-frame entries.
    pub fn append(&mut self, other: &Diagnostics) {
        for (w, f) in other.occurrences() {
            self.warn(w.code, w.subject.as_deref(), f, w.message.clone());
        }
        self.frames.extend(other.frames.iter().cloned());
    }

    /// Frames whose status is not [`FrameStatus::Ok`], as (0-based frame, status).
    pub fn troubled_frames(&self) -> Vec<(usize, FrameStatus)> {
        self.frames
            .iter()
            .enumerate()
            .filter(|(_, d)| d.status != FrameStatus::Ok)
            .map(|(i, d)| (i, d.status))
            .collect()
    }

    /// The warnings of one code.
    pub fn with_code(&self, code: WarningCode) -> impl Iterator<Item = &Warning> {
        self.warnings.iter().filter(move |w| w.code == code)
    }
}
