//! The error type shared by every reader and writer of this crate.

use thiserror::Error;

/// An error of a reader or writer. Every variant names the file (the display path given to the
/// parser) and, where it applies, the line (1-based) or byte offset and what was expected.
#[derive(Debug, Error)]
pub enum IoError {
    /// The operating system could not read or write the file.
    #[error("{path}: {source}")]
    Io {
        /// File that failed.
        path: String,
        /// Underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A text file has a problem at a given line (1-based). `msg` says what was expected and,
    /// for a bad field, names its column (1-based) and label.
    #[error("{path}:{line}: {msg}")]
    Parse {
        /// File that failed.
        path: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong, including the column/field where known.
        msg: String,
    },
    /// A binary file (C3D) has a problem at a byte offset (0-based, from the start of the file).
    #[error("{path}: byte {offset}: {msg}")]
    Binary {
        /// File that failed.
        path: String,
        /// 0-based byte offset of the offending item.
        offset: usize,
        /// What is wrong.
        msg: String,
    },
    /// A whole-file problem without a line: empty file, unknown extension, or data given to a
    /// writer that cannot be written (e.g. mismatched lengths).
    #[error("{path}: {msg}")]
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
            | IoError::Format { path, .. } => path,
        }
    }

    /// The 1-based line number for text-file errors, if any.
    pub fn line(&self) -> Option<usize> {
        match self {
            IoError::Parse { line, .. } => Some(*line),
            _ => None,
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
