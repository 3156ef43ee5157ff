//! What every reader promises about the data it returns (the rules of `talus_io::validate`),
//! checked on the result, independently of the readers' own code. Used by the property test
//! (`tests/corruption.rs`) and by the fuzz targets (`fuzz/fuzz_targets/*.rs` include this file
//! by path), so it depends on nothing but `talus_io` and std.

use std::collections::HashSet;
use talus_io::validate::{MAX_MAGNITUDE, MAX_MARKER_DISTANCE, MIN_TIME_STEP};
use talus_io::{C3d, IoError, Location, Table, Trc};

/// Labels are unique.
fn unique<'a>(what: &str, labels: impl IntoIterator<Item = &'a str>) -> Result<(), String> {
    let mut seen = HashSet::new();
    for l in labels {
        if !seen.insert(l) {
            return Err(format!("{what}: label '{l}' twice"));
        }
    }
    Ok(())
}

/// Times are finite, bounded, strictly increasing, at least `MIN_TIME_STEP` apart.
fn times(what: &str, t: &[f64]) -> Result<(), String> {
    for (i, &v) in t.iter().enumerate() {
        bounded(what, i, v)?;
        // Written so that a NaN step fails too.
        let apart = i == 0 || v - t[i - 1] >= MIN_TIME_STEP;
        if !apart {
            return Err(format!("{what}: time {i} is {v} after {}", t[i - 1]));
        }
    }
    Ok(())
}

/// A value is finite and within `MAX_MAGNITUDE`.
fn bounded(what: &str, i: usize, v: f64) -> Result<(), String> {
    if v.abs() <= MAX_MAGNITUDE {
        Ok(())
    } else {
        Err(format!("{what}: value {i} is {v}"))
    }
}

/// A marker position (m) is missing (NaN) or finite, and within `MAX_MARKER_DISTANCE`.
fn marker(what: &str, i: usize, p: &[f64; 3]) -> Result<(), String> {
    let mut d2 = 0.0;
    for &v in p {
        if v.is_nan() {
            continue;
        }
        bounded(what, i, v)?;
        d2 += v * v;
    }
    if d2.sqrt() > MAX_MARKER_DISTANCE {
        return Err(format!("{what}: marker sample {i} {p:?} is beyond the lab"));
    }
    Ok(())
}

/// The promises of a `.trc` reading; `to_markers` must then succeed.
pub fn check_trc(t: &Trc) -> Result<(), String> {
    unique("trc markers", t.marker_names.iter().map(String::as_str))?;
    times("trc", &t.time)?;
    let n = t.nframes();
    if t.positions.len() != n * t.nmarkers() || t.frame_numbers.len() != n {
        return Err(format!(
            "trc: {} positions for {n} frames",
            t.positions.len()
        ));
    }
    if t.frame_lines.len() != n || t.frame_lines.windows(2).any(|w| w[1] <= w[0]) {
        return Err("trc: frame lines not one increasing line per frame".into());
    }
    for (i, p) in t.positions.iter().enumerate() {
        marker("trc", i, p)?;
    }
    t.to_markers("check.trc")
        .map(|_| ())
        .map_err(|e| format!("trc: to_markers refuses a checked reading: {e}"))
}

/// The promises of a `.sto`/`.mot` reading (no missing values).
pub fn check_table(t: &Table) -> Result<(), String> {
    unique(
        "sto labels",
        std::iter::once(t.meta.time_label.as_str()).chain(t.labels.iter().map(String::as_str)),
    )?;
    times("sto", &t.time)?;
    if t.data.len() != t.nrows() * t.ncols() {
        return Err(format!(
            "sto: {} values for {} rows",
            t.data.len(),
            t.nrows()
        ));
    }
    for (i, &v) in t.data.iter().enumerate() {
        bounded("sto", i, v)?;
    }
    Ok(())
}

/// The promises of a C3D reading.
pub fn check_c3d(c: &C3d) -> Result<(), String> {
    let p = &c.points;
    unique("c3d points", p.labels.iter().map(String::as_str))?;
    if p.positions.len() != p.nframes * p.labels.len() || p.residuals.len() != p.positions.len() {
        return Err(format!(
            "c3d: {} positions for {} frames",
            p.positions.len(),
            p.nframes
        ));
    }
    let sane_rate = p.rate > 0.0 && p.rate * MIN_TIME_STEP <= 1.0;
    if !p.labels.is_empty() && !sane_rate {
        return Err(format!("c3d: point rate {}", p.rate));
    }
    for (i, q) in p.positions.iter().enumerate() {
        if q.iter().any(|v| v.is_nan()) && !q.iter().all(|v| v.is_nan()) {
            return Err(format!("c3d: point sample {i} {q:?} is partly missing"));
        }
        marker("c3d", i, q)?;
    }
    let a = &c.analog;
    if a.data.len() != a.nsamples * a.labels.len() {
        return Err(format!("c3d: {} analog values", a.data.len()));
    }
    for (i, &v) in a.data.iter().enumerate() {
        bounded("c3d analog", i, v)?;
    }
    Ok(())
}

/// An error names the file, and a line of the text (up to one past its last, for "found end
/// of file") or a byte offset within the bytes; `len` is the input's line count (text) or byte
/// length (C3D).
pub fn check_error(e: &IoError, path: &str, len: usize) -> Result<(), String> {
    if e.path() != path {
        return Err(format!("error names '{}', not '{path}': {e}", e.path()));
    }
    if !e.to_string().starts_with(path) {
        return Err(format!("message does not start with the file: {e}"));
    }
    let at = match e {
        IoError::Parse { line, .. }
        | IoError::Invalid {
            at: Location::Line(line),
            ..
        } => Some((*line, len + 1)),
        IoError::Binary { offset, .. }
        | IoError::Invalid {
            at: Location::Byte(offset),
            ..
        } => Some((*offset, len)),
        _ => None,
    };
    match at {
        Some((at, max)) if at > max || (at == 0 && matches!(e, IoError::Parse { .. })) => Err(
            format!("error at {at}, outside the input (length {len}): {e}"),
        ),
        _ => Ok(()),
    }
}
