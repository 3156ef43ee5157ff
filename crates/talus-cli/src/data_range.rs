//! The rows `talus id` and `talus analyze` write: the data's, never the filter's padding.
//!
//! With a low-pass cut-off, OpenSim 4.6's InverseDynamicsTool and AnalyzeTool pad the
//! coordinates by reflection (half the rows at each end) before filtering, and write every row
//! of the padded table that falls in the time range: without a time range, 313 rows for the
//! 157 of a 151-frame trial (talus-signal's `opensim_id_coordinate_pipeline` reproduces this).
//! Those rows are mirror images of the motion, not data. talus narrows the time range to the
//! data's first and last times before running the tool, so that only rows within the data are
//! written (the first can lie up to one resampling step before the first frame, as in OpenSim
//! with the same time range), and [`within_data`] says in one line when OpenSim would have
//! written padding for the same run.

use anyhow::{Result, bail};
use talus_signal::{SplineFit, find_index, pad_reflect, storage_lowpass_iir_with};
use talus_trial::Table;

/// `range` narrowed to the first and last times of `table`, and, when OpenSim 4.6 would write
/// rows of the filter padding for this range and cut-off, a note saying how many and what talus
/// writes instead. `file` names the coordinates in messages.
///
/// # Errors
/// A cut-off of 0 Hz or NaN; a time range whose start is after its end; a time range that
/// holds none of the data's times.
pub fn within_data(
    table: &Table,
    range: (f64, f64),
    lowpass_hz: f64,
    file: &str,
) -> Result<((f64, f64), Option<String>)> {
    if lowpass_hz == 0.0 || lowpass_hz.is_nan() {
        bail!(
            "low-pass cut-off {lowpass_hz} Hz: give a positive frequency in Hz, or a negative one (e.g. -1) for no filtering"
        );
    }
    if range.0.is_nan() || range.1.is_nan() || range.0 > range.1 {
        bail!(
            "time range {} .. {} s: the start must be a number at or before the end",
            range.0,
            range.1
        );
    }
    let (Some(&first), Some(&last)) = (table.time.first(), table.time.last()) else {
        // No rows: the tool says so, naming the file.
        return Ok((range, None));
    };
    if range.0 > last || range.1 < first {
        bail!(
            "time range {} .. {} s holds none of the data of {file} ({first} .. {last} s)",
            range.0,
            range.1
        );
    }
    let narrowed = (range.0.max(first), range.1.min(last));
    let note = if lowpass_hz > 0.0 && (range.0 < first || range.1 > last) {
        padding_note(table, range, narrowed, lowpass_hz)
    } else {
        None
    };
    Ok((narrowed, note))
}

/// The note when OpenSim's rows for `range` include padding that talus's rows for `narrowed`
/// leave out; `None` when they are the same rows (or the times cannot be processed, which the
/// tool then reports).
fn padding_note(
    table: &Table,
    range: (f64, f64),
    narrowed: (f64, f64),
    lowpass_hz: f64,
) -> Option<String> {
    let times = processed_times(&table.time, lowpass_hz)?;
    let rows = |(a, b): (f64, f64)| -> Option<(usize, usize)> {
        let (first, last) = (*times.first()?, *times.last()?);
        let i0 = find_index(&times, a.max(first))?;
        let i1 = find_index(&times, b.min(last))?;
        (i1 >= i0).then_some((i0, i1))
    };
    let (o0, o1) = rows(range)?;
    let (t0, t1) = rows(narrowed)?;
    let (opensim, talus) = (o1 - o0 + 1, t1 - t0 + 1);
    if opensim <= talus {
        return None;
    }
    let asked = if range.0 == f64::NEG_INFINITY && range.1 == f64::INFINITY {
        "without a time range".to_string()
    } else {
        format!("for the time range {} .. {} s", range.0, range.1)
    };
    Some(format!(
        "note: {asked} OpenSim 4.6 writes {opensim} rows ({} .. {} s), {} of them the low-pass filter's padding outside the data; talus writes the {talus} rows within the data ({} .. {} s)",
        secs(times[o0]),
        secs(times[o1]),
        opensim - talus,
        secs(times[t0]),
        secs(times[t1]),
    ))
}

/// A time for a message: to the microsecond, without trailing zeros (`-0.002`, `3.742`).
fn secs(t: f64) -> String {
    let s = format!("{t:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// The times of the table OpenSim filters: the data's times padded by reflection
/// (`Storage::pad(n / 2)`), resampled at the smallest step when they are not uniform
/// (`Storage::lowpassIIR`). The grid depends on the times alone, so a ramp stands in for the
/// data.
fn processed_times(time: &[f64], lowpass_hz: f64) -> Option<Vec<f64>> {
    let padded = pad_reflect(time, time.len() / 2).ok()?;
    let ramp = Table::from_columns(vec!["t".into()], padded.clone(), &[padded]).ok()?;
    let (filtered, _, _) =
        storage_lowpass_iir_with(&ramp, lowpass_hz, SplineFit::Interpolating).ok()?;
    Some(filtered.time)
}
