//! The validation rules the readers share, and their bounds.
//!
//! A reader that returns data promises:
//! * labels (columns, markers, points, forces) are unique;
//! * times are finite, strictly increasing and at least [`MIN_TIME_STEP`] apart (a C3D rate is
//!   at most its inverse);
//! * every value is finite and of magnitude at most [`MAX_MAGNITUDE`], except where the format
//!   has missing values: a `.trc` empty field or NaN, a C3D point whose residual word marks it
//!   invalid. Those are missing (NaN); an infinite value is never missing;
//! * every marker position is within [`MAX_MARKER_DISTANCE`] of the lab origin;
//! * the counts a header gives (`NumFrames`, `NumMarkers`, `nRows`, `nColumns`, the C3D frame
//!   count) are those of the data.
//!
//! A file that breaks one is refused with an [`IoError::Invalid`] naming the file, the line
//! (or byte offset), the column or marker and the [`Rule`]. Bounds that depend on a model
//! (joint angles in a motion) are the tools' to check, not the readers'.

use crate::IoError;
use crate::error::{Location, Rule};

/// Smallest time step accepted (s): 1 µs, i.e. a rate of 1 MHz, far above any motion-capture,
/// force-plate or EMG rate. Smaller steps come from corrupt time columns (a step of 1e-300 s
/// turns every derivative and filter coefficient into inf/NaN).
pub const MIN_TIME_STEP: f64 = 1e-6;

/// Largest magnitude accepted in any numeric column (time, positions, forces, angles, header
/// numbers): 1e15. No quantity of a gait lab in its file units (mm, N, N·mm, degrees) comes
/// near it; beyond it, the products and squares of later arithmetic (splines, filters,
/// squared marker errors) lose every digit or overflow. It is also the largest magnitude the
/// writers print in plain decimal.
pub const MAX_MAGNITUDE: f64 = 1e15;

/// Largest distance (m) of a marker from the lab origin accepted: 100 m, several times the
/// largest capture volumes; a sample beyond it is a corrupt value, not a position.
pub const MAX_MARKER_DISTANCE: f64 = 100.0;

/// A numeric field of a text file, as error messages name it: `column 7 ('L.ASIS' Y2)`.
pub(crate) struct Field<'a> {
    /// File, as given to the parser.
    pub path: &'a str,
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// The column's label (a `.trc` marker name).
    pub label: &'a str,
    /// Said after the label: `" Y2"` for a `.trc` coordinate, else empty.
    pub suffix: String,
}

impl Field<'_> {
    /// The [`IoError::Invalid`] of this field breaking `rule`; `what` says how.
    pub(crate) fn error(&self, rule: Rule, what: impl std::fmt::Display) -> IoError {
        IoError::invalid(
            self.path,
            Location::Line(self.line),
            rule,
            Some(self.label),
            format!(
                "column {} ('{}'{}): {what}",
                self.column, self.label, self.suffix
            ),
        )
    }
}

/// Why `v` is not an acceptable value (not finite, or beyond [`MAX_MAGNITUDE`]), or `None`.
#[inline]
pub(crate) fn bad_number(v: f64) -> Option<(Rule, String)> {
    if v.abs() <= MAX_MAGNITUDE {
        None
    } else if !v.is_finite() {
        Some((Rule::NonFinite, format!("{v} is not a finite number")))
    } else {
        Some((
            Rule::Magnitude,
            format!("{v:e} is beyond ±{MAX_MAGNITUDE:e}, the bound on any value"),
        ))
    }
}

/// Checks that the value of a text field is finite and within [`MAX_MAGNITUDE`]; `field` is
/// only built for the error.
#[inline]
pub(crate) fn check_field<'a>(v: f64, field: impl FnOnce() -> Field<'a>) -> Result<(), IoError> {
    match bad_number(v) {
        None => Ok(()),
        Some((rule, what)) => Err(field().error(rule, what)),
    }
}

/// The time column of a text file (`.trc`, `.sto`/`.mot`), checked row by row: finite, within
/// [`MAX_MAGNITUDE`], after the previous row's time by at least [`MIN_TIME_STEP`].
#[derive(Default)]
pub(crate) struct TimeColumn {
    /// The previous row's time and line.
    last: Option<(f64, usize)>,
}

impl TimeColumn {
    /// Checks the time `t` of the row at `line` against the previous row's; `field` names the
    /// time column in the error.
    pub(crate) fn push<'a>(
        &mut self,
        t: f64,
        line: usize,
        field: impl FnOnce() -> Field<'a>,
    ) -> Result<(), IoError> {
        let bad = match (bad_number(t), self.last) {
            (Some((Rule::NonFinite, what)), _) => Some((Rule::Time, what)),
            (Some(bad), _) => Some(bad),
            (None, Some((prev, prev_line))) if t <= prev => Some((
                Rule::Time,
                format!("time {t} s is not after {prev} s (line {prev_line})"),
            )),
            (None, Some((prev, prev_line))) if t - prev < MIN_TIME_STEP => Some((
                Rule::TimeStep,
                format!(
                    "time {t} s is {:e} s after {prev} s (line {prev_line}), below the smallest step of {MIN_TIME_STEP:e} s",
                    t - prev
                ),
            )),
            (None, _) => None,
        };
        match bad {
            Some((rule, what)) => Err(field().error(rule, what)),
            None => {
                self.last = Some((t, line));
                Ok(())
            }
        }
    }
}

/// The first label that repeats an earlier one, as (index of the first, index of the repeat).
pub(crate) fn first_duplicate<'a>(
    labels: impl IntoIterator<Item = &'a str>,
) -> Option<(usize, usize)> {
    let mut seen: std::collections::HashMap<&str, usize> = std::collections::HashMap::new();
    for (i, l) in labels.into_iter().enumerate() {
        if let Some(&first) = seen.get(l) {
            return Some((first, i));
        }
        seen.insert(l, i);
    }
    None
}

/// The distance (m) of a marker position from the lab origin, over its finite coordinates,
/// when it exceeds [`MAX_MARKER_DISTANCE`]; the coordinates are within [`MAX_MAGNITUDE`], so
/// their squares do not overflow.
#[inline]
pub(crate) fn beyond_lab(p: &[f64; 3]) -> Option<f64> {
    let d2: f64 = p.iter().filter(|v| v.is_finite()).map(|v| v * v).sum();
    (d2 > MAX_MARKER_DISTANCE * MAX_MARKER_DISTANCE).then(|| d2.sqrt())
}

/// The message of a marker beyond [`MAX_MARKER_DISTANCE`].
pub(crate) fn distance_message(
    marker: &str,
    frame: impl std::fmt::Display,
    distance: f64,
) -> String {
    format!(
        "marker '{marker}' at frame {frame} is {distance} m from the lab origin, beyond the bound of {MAX_MARKER_DISTANCE} m"
    )
}
