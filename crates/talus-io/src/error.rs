//! The error type shared by every reader and writer of this crate.

use std::fmt;
use talus_text::printable;
use thiserror::Error;

/// Where in a file an [`IoError::Invalid`] was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Location {
    /// 1-based line of a text file (displayed as `path:line`).
    Line(usize),
    /// 0-based byte offset in a binary file (displayed as `path: byte offset`).
    Byte(usize),
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Line(l) => write!(f, ":{l}"),
            Location::Byte(o) => write!(f, ": byte {o}"),
        }
    }
}

/// The validation rules of the readers (bounds in [`crate::validate`]); each
/// [`IoError::Invalid`] names the one it breaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Rule {
    /// Two columns or markers carry the same label.
    DuplicateLabel,
    /// A count given by the header (`NumFrames`, `NumMarkers`, `nRows`, `nColumns`, the C3D
    /// frame count) disagrees with the data, or the data stops in the middle of a row.
    Count,
    /// A time is not finite or not after the previous one.
    Time,
    /// Two successive times are closer than [`crate::validate::MIN_TIME_STEP`] (or a rate
    /// above its inverse).
    TimeStep,
    /// A value is NaN or infinite where the format has no missing values (or infinite where
    /// NaN means missing).
    NonFinite,
    /// A value's magnitude exceeds [`crate::validate::MAX_MAGNITUDE`].
    Magnitude,
    /// A marker is farther than [`crate::validate::MAX_MARKER_DISTANCE`] from the lab origin.
    Distance,
}

/// An error of a reader or writer. Every variant names the file (the display path given to the
/// parser) and, where it applies, the line (1-based) or byte offset and what was expected.
/// Displayed through [`talus_text::printable`]: what a message quotes from a file (a line, a
/// label) never reaches the terminal as raw control characters, and a long message is shortened
/// in the middle.
#[derive(Debug, Error)]
pub enum IoError {
    /// The operating system could not read or write the file.
    #[error("{}: {source}", printable(.path))]
    Io {
        /// File that failed.
        path: String,
        /// Underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A text file has a problem at a given line (1-based). `msg` says what was expected and,
    /// for a bad field, names its column (1-based) and label.
    #[error("{}:{line}: {}", printable(.path), printable(.msg))]
    Parse {
        /// File that failed.
        path: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong, including the column/field where known.
        msg: String,
    },
    /// A binary file (C3D) has a problem at a byte offset (0-based, from the start of the file).
    #[error("{}: byte {offset}: {}", printable(.path), printable(.msg))]
    Binary {
        /// File that failed.
        path: String,
        /// 0-based byte offset of the offending item.
        offset: usize,
        /// What is wrong.
        msg: String,
    },
    /// Data that parses but breaks one of the validation rules of its format (the table in
    /// talus-io's README and the readers' module docs): a repeated label, a count the header
    /// gets wrong, a time out of order, a value that is not finite or out of bounds, an empty
    /// name. `label` is the column, marker or element concerned, when there is one.
    #[error("{}{at}: {}", printable(.path), printable(.msg))]
    Invalid {
        /// File that failed.
        path: String,
        /// Where: the 1-based line (text files) or the byte offset (C3D).
        at: Location,
        /// The rule broken.
        rule: Rule,
        /// The column label, marker name or element the rule is about.
        label: Option<String>,
        /// What is wrong, naming the column and, where it applies, the frame.
        msg: String,
    },
    /// A whole-file problem without a line: empty file, unknown extension, or data given to a
    /// writer that cannot be written (e.g. mismatched lengths).
    #[error("{}: {}", printable(.path), printable(.msg))]
    Format {
        /// File concerned.
        path: String,
        /// What is wrong.
        msg: String,
    },
}

impl IoError {
    /// The file name/path this error is about.
    pub fn path(&self) -> &str {
        match self {
            IoError::Io { path, .. }
            | IoError::Parse { path, .. }
            | IoError::Binary { path, .. }
            | IoError::Invalid { path, .. }
            | IoError::Format { path, .. } => path,
        }
    }

    /// The 1-based line number for text-file errors, if any.
    pub fn line(&self) -> Option<usize> {
        match self {
            IoError::Parse { line, .. }
            | IoError::Invalid {
                at: Location::Line(line),
                ..
            } => Some(*line),
            _ => None,
        }
    }

    /// The validation rule an [`IoError::Invalid`] breaks; `None` for the other variants.
    pub fn rule(&self) -> Option<Rule> {
        match self {
            IoError::Invalid { rule, .. } => Some(*rule),
            _ => None,
        }
    }

    /// The column, marker or element an [`IoError::Invalid`] names, if any.
    pub fn label(&self) -> Option<&str> {
        match self {
            IoError::Invalid { label, .. } => label.as_deref(),
            _ => None,
        }
    }

    pub(crate) fn invalid(
        path: &str,
        at: Location,
        rule: Rule,
        label: Option<&str>,
        msg: impl Into<String>,
    ) -> Self {
        IoError::Invalid {
            path: path.to_string(),
            at,
            rule,
            label: label.map(str::to_string),
            msg: msg.into(),
        }
    }

    pub(crate) fn parse(path: &str, line: usize, msg: impl Into<String>) -> Self {
        IoError::Parse {
            path: path.to_string(),
            line,
            msg: msg.into(),
        }
    }

    pub(crate) fn format(path: &str, msg: impl Into<String>) -> Self {
        IoError::Format {
            path: path.to_string(),
            msg: msg.into(),
        }
    }

    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        IoError::Io {
            path: path.display().to_string(),
            source,
        }
    }
}
