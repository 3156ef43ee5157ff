//! `.trc` marker-trajectory files (OpenSim / Motion Analysis "PathFileType 4" format).
//!
//! The reader refuses what [`crate::validate`] rules out, as this format allows: repeated
//! marker names, `NumFrames`/`NumMarkers` the data contradicts, a file cut inside its last
//! row, times not finite, not increasing or closer than 1 µs, infinite values, magnitudes
//! beyond 1e15 and markers beyond 100 m. An empty field or NaN is a missing coordinate, as
//! the format means it. The details are in [`parse_trc`]; the table of every format is in the
//! crate README.

use crate::IoError;
use crate::atomic::{display_name, read_to_string, write_atomic};
use crate::error::{Location, Rule};
use crate::sto::{format_number, parse_number, push_number, split_labels, truncate};
use crate::validate::{
    Field, TimeColumn, beyond_lab, check_field, distance_message, first_duplicate,
};
use serde::{Deserialize, Serialize};
use std::path::Path;
use talus_trial::TrialError;

/// Marker trajectories of a `.trc` file, positions in metres.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Trc {
    /// Marker names in file order (from the 4th line).
    pub marker_names: Vec<String>,
    /// `DataRate` in Hz.
    pub data_rate: f64,
    /// `CameraRate` in Hz (equal to `data_rate` when the file does not give it).
    pub camera_rate: f64,
    /// Unit the file was written in (`mm`, `cm` or `m`); positions were converted from it.
    pub units_original: String,
    /// `OrigDataRate` in Hz, if given.
    pub orig_data_rate: Option<f64>,
    /// `OrigDataStartFrame`, if given.
    pub orig_data_start_frame: Option<f64>,
    /// `OrigNumFrames`, if given.
    pub orig_num_frames: Option<f64>,
    /// The file name written on the first line (`PathFileType 4 (X/Y/Z) <name>`), may be empty.
    pub file_name: String,
    /// All key/value pairs of header lines 2–3, as written, in order.
    pub header: Vec<(String, String)>,
    /// `Frame#` of each frame.
    pub frame_numbers: Vec<i64>,
    /// Time of each frame in seconds.
    pub time: Vec<f64>,
    /// Positions, row-major frames × markers (`positions[f * nmarkers + m]`), in metres; a
    /// missing coordinate is NaN.
    pub positions: Vec<[f64; 3]>,
    /// 1-based line of each frame in the file it was read from (empty for a [`Trc`] built in
    /// memory): what [`Trc::to_markers`] names in its errors.
    #[serde(default)]
    pub frame_lines: Vec<usize>,
    /// Non-fatal problems found while reading (e.g. no `Units` key, mm assumed).
    pub warnings: Vec<String>,
}

impl Trc {
    /// Number of frames.
    pub fn nframes(&self) -> usize {
        self.time.len()
    }

    /// Number of markers.
    pub fn nmarkers(&self) -> usize {
        self.marker_names.len()
    }

    /// Index of the marker called `name` (exact match).
    pub fn marker_index(&self, name: &str) -> Option<usize> {
        self.marker_names.iter().position(|n| n == name)
    }

    /// Position (m) of marker `idx` at frame `frame`; `None` if out of range or if any
    /// coordinate is missing (NaN).
    pub fn marker(&self, frame: usize, idx: usize) -> Option<[f64; 3]> {
        if frame >= self.nframes() || idx >= self.nmarkers() {
            return None;
        }
        let p = *self.positions.get(frame * self.nmarkers() + idx)?;
        if p.iter().any(|v| v.is_nan()) {
            None
        } else {
            Some(p)
        }
    }

    /// The trajectories as trial data ([`talus_trial::Markers`], metres, missing = NaN).
    ///
    /// # Errors
    /// What [`talus_trial::Markers::new`] refuses, naming `path`: a repeated marker label
    /// ([`IoError::Invalid`] at line 4, the marker-name line, [`Rule::DuplicateLabel`]), a
    /// time that is not finite or not after the previous one ([`IoError::Invalid`] at the
    /// frame's line, [`Rule::Time`], when `frame_lines` knows it), positions that do not fit
    /// frames × markers, or the same without a line for a [`Trc`] built in memory
    /// ([`IoError::Format`]). A [`Trc`] returned by [`parse_trc`] has been checked already.
    pub fn to_markers(&self, path: &str) -> Result<talus_trial::Markers, IoError> {
        talus_trial::Markers::new(
            self.marker_names.clone(),
            self.time.clone(),
            self.positions.clone(),
        )
        .map_err(|e| {
            let (line, rule, label) = match &e {
                TrialError::DuplicateLabel { label, .. } => {
                    (Some(4), Rule::DuplicateLabel, Some(label.as_str()))
                }
                TrialError::Time { frame, .. } => (
                    self.frame_lines.get(*frame).copied(),
                    Rule::Time,
                    Some("Time"),
                ),
                _ => (None, Rule::Count, None),
            };
            match line {
                Some(l) if !self.frame_lines.is_empty() => {
                    IoError::invalid(path, Location::Line(l), rule, label, e.to_string())
                }
                _ => IoError::format(path, e.to_string()),
            }
        })
    }

    /// Trajectory (m, NaN = missing) of marker `idx` over all frames; empty if out of range.
    pub fn trajectory(&self, idx: usize) -> Vec<[f64; 3]> {
        let nm = self.nmarkers();
        if idx >= nm {
            return Vec::new();
        }
        (0..self.nframes())
            .filter_map(|f| self.positions.get(f * nm + idx).copied())
            .collect()
    }
}

/// Metres per unit for a length unit name, or `None` if unknown.
pub fn unit_to_metres(unit: &str) -> Option<f64> {
    match unit.trim().to_ascii_lowercase().as_str() {
        "mm" | "millimeters" | "millimetres" => Some(1e-3),
        "cm" | "centimeters" | "centimetres" => Some(1e-2),
        "dm" => Some(1e-1),
        "m" | "meters" | "metres" => Some(1.0),
        _ => None,
    }
}

/// Reads a `.trc` file; see [`parse_trc`].
///
/// # Errors
/// [`IoError::Io`] if the file cannot be read; otherwise as [`parse_trc`].
pub fn read_trc(path: impl AsRef<Path>) -> Result<Trc, IoError> {
    let path = path.as_ref();
    let text = read_to_string(path)?;
    parse_trc(&text, &display_name(path))
}

/// Parses `.trc` bytes (invalid UTF-8 is replaced, not rejected); see [`parse_trc`].
pub fn parse_trc_bytes(bytes: &[u8], path: &str) -> Result<Trc, IoError> {
    parse_trc(&String::from_utf8_lossy(bytes), path)
}

/// Parses the text of a `.trc` file; `path` is only used in messages.
///
/// Layout: line 1 `PathFileType 4 (X/Y/Z) name`; line 2 header keys (`DataRate CameraRate
/// NumFrames NumMarkers Units OrigDataRate …`); line 3 their values; line 4 `Frame# Time` and
/// marker names (tab-separated, each name followed by two empty fields); line 5 `X1 Y1 Z1 …`;
/// then data rows `frame time x y z …` (blank lines skipped). Empty fields, `NaN`, and fields
/// missing at the end of a row are missing coordinates (NaN). Positions are converted from
/// `Units` (mm, cm or m) to metres.
///
/// # Validation
/// The rules of [`crate::validate`], as they apply to this format:
/// * marker names unique (line 4);
/// * `NumMarkers` (if given) equal to the names of line 4 and `NumFrames` (if given) to the
///   data rows (errors at line 3); a last row shorter than a full row in a file that does not
///   end with a line break is a cut file;
/// * times finite, strictly increasing, at least [`crate::validate::MIN_TIME_STEP`] apart;
/// * every number (header values, `Frame#`, time, coordinates in the file's unit) within
///   [`crate::validate::MAX_MAGNITUDE`]; a coordinate may be missing (empty or NaN) but not
///   infinite;
/// * every marker within [`crate::validate::MAX_MARKER_DISTANCE`] of the lab origin.
///
/// # Errors
/// [`IoError::Parse`] naming `path` and the line: missing header lines, no `DataRate`, an
/// unknown unit, a non-numeric field (names the column and the marker/coordinate), a row with
/// more fields than `2 + 3 × markers`. [`IoError::Invalid`] naming the line, the column or
/// marker and the [`crate::Rule`] for a file that breaks a validation rule.
pub fn parse_trc(text: &str, path: &str) -> Result<Trc, IoError> {
    let lines: Vec<&str> = text.lines().collect();
    let mut trc = Trc::default();
    let header = read_header(&lines, path, &mut trc)?;
    read_marker_names(&lines, path, header.num_markers, &mut trc)?;
    let last_fields = read_rows(&lines, path, header.scale, &mut trc)?;
    if let Some((n, col)) = header.num_frames
        && n != trc.nframes() as f64
    {
        return Err(IoError::invalid(
            path,
            Location::Line(3),
            Rule::Count,
            Some("NumFrames"),
            format!(
                "column {col} ('NumFrames'): the header says {n} frames, but the file has {} data rows",
                trc.nframes()
            ),
        ));
    }
    let full = 2 + 3 * trc.nmarkers();
    if let (Some(&line), Some(found)) = (trc.frame_lines.last(), last_fields)
        && found < full
        && !text.ends_with('\n')
    {
        return Err(IoError::invalid(
            path,
            Location::Line(line),
            Rule::Count,
            None,
            format!(
                "the last row has {found} of {full} fields and the file does not end with a line break: it looks cut short"
            ),
        ));
    }
    Ok(trc)
}

/// What lines 1-3 give beyond the fields they set in the [`Trc`].
struct Header {
    /// Metres per file unit.
    scale: f64,
    /// `NumFrames` and its 1-based column, if given.
    num_frames: Option<(f64, usize)>,
    /// `NumMarkers` and its 1-based column, if given.
    num_markers: Option<(f64, usize)>,
}

/// Reads lines 1-3 (file type, header keys, header values) into `trc`.
fn read_header(lines: &[&str], path: &str, trc: &mut Trc) -> Result<Header, IoError> {
    let first = lines.first().map(|l| l.trim()).unwrap_or("");
    if !first.starts_with("PathFileType") {
        return Err(IoError::parse(
            path,
            1,
            format!(
                "expected a TRC header starting with 'PathFileType', found '{}'",
                truncate(first)
            ),
        ));
    }
    trc.file_name = split_labels(first).get(3).cloned().unwrap_or_default();
    let keys = split_labels(need(
        lines,
        path,
        1,
        "the header-key line (DataRate CameraRate …)",
    )?);
    let vals = split_labels(need(lines, path, 2, "the header-value line")?);
    for (i, k) in keys.iter().enumerate() {
        trc.header
            .push((k.clone(), vals.get(i).cloned().unwrap_or_default()));
    }
    let get_num = |key: &str| -> Result<Option<(f64, usize)>, IoError> {
        let Some(i) = keys.iter().position(|k| k == key) else {
            return Ok(None);
        };
        let v = vals.get(i).map(|s| s.as_str()).unwrap_or("");
        let x = parse_number(v).ok_or_else(|| {
            IoError::parse(
                path,
                3,
                format!(
                    "column {} ('{key}'): cannot parse '{}' as a number",
                    i + 1,
                    truncate(v)
                ),
            )
        })?;
        check_field(x, || Field {
            path,
            line: 3,
            column: i + 1,
            label: key,
            suffix: String::new(),
        })?;
        Ok(Some((x, i + 1)))
    };
    let value = |key: &str| get_num(key).map(|v| v.map(|(x, _)| x));
    trc.data_rate = value("DataRate")?
        .ok_or_else(|| IoError::parse(path, 2, "header has no 'DataRate' key"))?;
    trc.camera_rate = value("CameraRate")?.unwrap_or(trc.data_rate);
    trc.orig_data_rate = value("OrigDataRate")?;
    trc.orig_data_start_frame = value("OrigDataStartFrame")?;
    trc.orig_num_frames = value("OrigNumFrames")?;
    let num_frames = get_num("NumFrames")?;
    let num_markers = get_num("NumMarkers")?;
    let unit_col = keys.iter().position(|k| k == "Units");
    let units = match unit_col {
        Some(i) => vals.get(i).cloned().unwrap_or_default(),
        None => {
            trc.warnings
                .push(format!("{path}:2: no 'Units' key; assuming mm"));
            "mm".to_string()
        }
    };
    let scale = unit_to_metres(&units).ok_or_else(|| {
        IoError::parse(
            path,
            3,
            format!(
                "column {} ('Units'): unknown length unit '{}', expected mm, cm or m",
                unit_col.map(|i| i + 1).unwrap_or(0),
                truncate(&units)
            ),
        )
    })?;
    trc.units_original = units;
    Ok(Header {
        scale,
        num_frames,
        num_markers,
    })
}

/// Line `i` (0-based) of the file, or an error at it saying `what` was expected.
fn need<'a>(lines: &[&'a str], path: &str, i: usize, what: &str) -> Result<&'a str, IoError> {
    lines
        .get(i)
        .copied()
        .ok_or_else(|| IoError::parse(path, i + 1, format!("expected {what}, found end of file")))
}

/// Reads the marker names of line 4 (unique, as many as `NumMarkers` says) and checks that
/// line 5 is there.
fn read_marker_names(
    lines: &[&str],
    path: &str,
    num_markers: Option<(f64, usize)>,
    trc: &mut Trc,
) -> Result<(), IoError> {
    let names_line = need(lines, path, 3, "the marker-name line (Frame# Time names…)")?;
    let names = split_labels(names_line);
    if names.len() < 2 || !names[0].to_ascii_lowercase().starts_with("frame") {
        return Err(IoError::parse(
            path,
            4,
            format!(
                "expected 'Frame#' 'Time' and marker names, found '{}'",
                truncate(names_line.trim())
            ),
        ));
    }
    trc.marker_names = names[2..]
        .iter()
        .filter(|s| !s.is_empty())
        .cloned()
        .collect();
    let nm = trc.marker_names.len();
    if let Some((first, second)) = first_duplicate(trc.marker_names.iter().map(String::as_str)) {
        let name = &trc.marker_names[second];
        return Err(IoError::invalid(
            path,
            Location::Line(4),
            Rule::DuplicateLabel,
            Some(name),
            format!(
                "marker '{name}' is named twice: column {} (marker {}) and column {} (marker {})",
                3 + 3 * first,
                first + 1,
                3 + 3 * second,
                second + 1
            ),
        ));
    }
    if let Some((n, col)) = num_markers
        && n != nm as f64
    {
        return Err(IoError::invalid(
            path,
            Location::Line(3),
            Rule::Count,
            Some("NumMarkers"),
            format!(
                "column {col} ('NumMarkers'): the header says {n} markers, but line 4 names {nm}"
            ),
        ));
    }
    need(lines, path, 4, "the coordinate line (X1 Y1 Z1 …)")?;
    Ok(())
}

/// Reads the data rows (from line 6) into `trc`, checking each; returns the field count of
/// the last row, if any.
fn read_rows(
    lines: &[&str],
    path: &str,
    scale: f64,
    trc: &mut Trc,
) -> Result<Option<usize>, IoError> {
    let nm = trc.nmarkers();
    let max_fields = 2 + 3 * nm;
    let mut fields: Vec<&str> = Vec::with_capacity(max_fields + 1);
    let mut vals: Vec<f64> = Vec::with_capacity(max_fields + 1);
    let mut times = TimeColumn::default();
    let mut last_fields = None;
    let rows = lines.len().saturating_sub(5);
    trc.positions.reserve(rows * nm);
    trc.time.reserve(rows);
    for (j, raw) in lines.iter().enumerate().skip(5) {
        let line_no = j + 1;
        if raw.trim().is_empty() {
            continue;
        }
        // The common case: a tab-separated row of plain decimals, parsed in one pass. Any
        // other row (spaces, padding, NaN words, errors) takes the general path.
        let n = if fast_row(raw.as_bytes(), max_fields, &mut vals) {
            vals.len()
        } else {
            general_row(
                raw,
                path,
                line_no,
                &trc.marker_names,
                &mut fields,
                &mut vals,
            )?;
            fields.len()
        };
        last_fields = Some(n);
        push_row(trc, &vals, scale, path, line_no, &mut times)?;
    }
    Ok(last_fields)
}

/// The name of 0-based data column `c` of a row for messages: the marker and its coordinate
/// (`'L.ASIS' Y2` is said as label `L.ASIS`, suffix ` Y2`).
fn coordinate_field<'a>(path: &'a str, line: usize, names: &'a [String], c: usize) -> Field<'a> {
    let (m, k) = ((c - 2) / 3, (c - 2) % 3);
    Field {
        path,
        line,
        column: c + 1,
        label: &names[m],
        suffix: format!(" {}{}", ["X", "Y", "Z"][k], m + 1),
    }
}

/// Parses a row that [`fast_row`] declined into `vals` (Frame#, time, then the coordinates in
/// the file's unit, NaN where empty), splitting it into `fields`.
fn general_row<'a>(
    raw: &'a str,
    path: &str,
    line_no: usize,
    names: &[String],
    fields: &mut Vec<&'a str>,
    vals: &mut Vec<f64>,
) -> Result<(), IoError> {
    let nm = names.len();
    let max_fields = 2 + 3 * nm;
    split_row(raw, fields);
    let used = fields
        .iter()
        .rposition(|s| !s.is_empty())
        .map(|p| p + 1)
        .unwrap_or(0);
    if used > max_fields {
        return Err(IoError::parse(
            path,
            line_no,
            format!(
                "row has {used} fields, expected at most {max_fields} (Frame#, Time and 3 × {nm} markers)"
            ),
        ));
    }
    if used < 2 {
        return Err(IoError::parse(
            path,
            line_no,
            format!("row has {used} fields, expected at least Frame# and Time"),
        ));
    }
    let frame = parse_number(fields[0])
        .filter(|v| v.is_finite() && v.fract() == 0.0 && v.abs() < 9.0e15)
        .ok_or_else(|| {
            IoError::parse(
                path,
                line_no,
                format!(
                    "column 1 ('Frame#'): cannot parse '{}' as a frame number",
                    truncate(fields[0])
                ),
            )
        })?;
    let t = parse_number(fields[1]).ok_or_else(|| {
        IoError::parse(
            path,
            line_no,
            format!(
                "column 2 ('Time'): cannot parse '{}' as a number",
                truncate(fields[1])
            ),
        )
    })?;
    vals.clear();
    vals.extend([frame, t]);
    for c in 2..max_fields {
        let f = fields.get(c).copied().unwrap_or("");
        if f.is_empty() {
            vals.push(f64::NAN);
            continue;
        }
        let v = parse_number(f).ok_or_else(|| {
            let field = coordinate_field(path, line_no, names, c);
            IoError::parse(
                path,
                line_no,
                format!(
                    "column {} ('{}'{}): cannot parse '{}' as a number",
                    field.column,
                    field.label,
                    field.suffix,
                    truncate(f)
                ),
            )
        })?;
        vals.push(v);
    }
    Ok(())
}

/// Checks a parsed row (`vals`: Frame#, time, coordinates in the file's unit, possibly fewer
/// than all) and appends it to `trc` in metres.
fn push_row(
    trc: &mut Trc,
    vals: &[f64],
    scale: f64,
    path: &str,
    line_no: usize,
    times: &mut TimeColumn,
) -> Result<(), IoError> {
    let field = |column: usize, label: &'static str| {
        move || Field {
            path,
            line: line_no,
            column,
            label,
            suffix: String::new(),
        }
    };
    check_field(vals[0], field(1, "Frame#"))?;
    times.push(vals[1], line_no, field(2, "Time"))?;
    let names = &trc.marker_names;
    for m in 0..names.len() {
        let mut p = [f64::NAN; 3];
        for (k, pk) in p.iter_mut().enumerate() {
            let c = 2 + 3 * m + k;
            let v = vals.get(c).copied().unwrap_or(f64::NAN);
            if !v.is_nan() {
                check_field(v, || coordinate_field(path, line_no, names, c))?;
                *pk = v * scale;
            }
        }
        if let Some(d) = beyond_lab(&p) {
            return Err(IoError::invalid(
                path,
                Location::Line(line_no),
                Rule::Distance,
                Some(&names[m]),
                format!(
                    "columns {}-{}: {}",
                    3 + 3 * m,
                    5 + 3 * m,
                    distance_message(&names[m], vals[0], d)
                ),
            ));
        }
        trc.positions.push(p);
    }
    trc.frame_numbers.push(vals[0] as i64);
    trc.time.push(vals[1]);
    trc.frame_lines.push(line_no);
    Ok(())
}

/// Parses a tab-separated row whose fields are all plain decimals (or empty) into `vals`
/// (empty fields as NaN) and returns true; returns false, with `vals` unspecified, for any row
/// the general path must see: another separator or padding, a word such as `NaN`, a number
/// outside the fast path, more than `max_fields` non-empty fields, an empty or non-integral
/// frame number, an empty time. For the rows it accepts, the values are those of the general
/// path (the same parser underneath).
fn fast_row(b: &[u8], max_fields: usize, vals: &mut Vec<f64>) -> bool {
    vals.clear();
    let mut pos = 0;
    loop {
        if pos < b.len() && b[pos] != b'\t' {
            if vals.len() >= max_fields {
                return false;
            }
            let Some((v, n)) = talus_text::parse_f64_prefix(&b[pos..]) else {
                return false;
            };
            vals.push(v);
            pos += n;
        } else {
            vals.push(f64::NAN);
        }
        if pos == b.len() {
            break;
        }
        if b[pos] != b'\t' {
            return false;
        }
        pos += 1;
    }
    // Frame# and Time must be present; the frame an integer (as the general path checks).
    vals.len() >= 2
        && vals[1].is_finite()
        && vals[0].is_finite()
        && vals[0].fract() == 0.0
        && vals[0].abs() < 9.0e15
}

/// Splits a data row into `out` (cleared first): on tabs with each field trimmed when the row
/// has a tab, else on runs of whitespace.
fn split_row<'a>(raw: &'a str, out: &mut Vec<&'a str>) {
    out.clear();
    let b = raw.as_bytes();
    if b.contains(&b'\t') {
        let mut start = 0;
        for (i, &c) in b.iter().enumerate() {
            if c == b'\t' {
                out.push(trim_field(&raw[start..i]));
                start = i + 1;
            }
        }
        out.push(trim_field(&raw[start..]));
    } else {
        out.extend(raw.split_whitespace());
    }
}

/// `s.trim()`, skipping the Unicode-aware scan when both ends are printable ASCII.
#[inline]
fn trim_field(s: &str) -> &str {
    match (s.as_bytes().first(), s.as_bytes().last()) {
        (Some(a), Some(b)) if a.is_ascii_graphic() && b.is_ascii_graphic() => s,
        _ => s.trim(),
    }
}

/// Renders a [`Trc`] as `.trc` text in its `units_original` unit (metres if that is unknown),
/// missing coordinates as empty fields, numbers in shortest round-trip form.
pub fn trc_to_string(trc: &Trc) -> String {
    use std::fmt::Write as _;
    let (unit, scale) = match unit_to_metres(&trc.units_original) {
        Some(s) => (trc.units_original.trim().to_string(), s),
        None => ("m".to_string(), 1.0),
    };
    let nm = trc.nmarkers();
    let nf = trc.nframes();
    let mut s = String::new();
    // The fifth field, free text in the format, carries talus' signature.
    let _ = writeln!(
        s,
        "PathFileType\t4\t(X/Y/Z)\t{}\t{}",
        trc.file_name,
        talus_text::signature::signature()
    );
    let _ = writeln!(
        s,
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames"
    );
    let _ = writeln!(
        s,
        "{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}",
        format_number(trc.data_rate),
        format_number(trc.camera_rate),
        nf,
        nm,
        unit,
        format_number(trc.orig_data_rate.unwrap_or(trc.data_rate)),
        format_number(trc.orig_data_start_frame.unwrap_or(1.0)),
        format_number(trc.orig_num_frames.unwrap_or(nf as f64)),
    );
    s.push_str("Frame#\tTime");
    for n in &trc.marker_names {
        let _ = write!(s, "\t{n}\t\t");
    }
    s.push_str("\n\t");
    for i in 1..=nm {
        let _ = write!(s, "\tX{i}\tY{i}\tZ{i}");
    }
    s.push_str("\n\n");
    for f in 0..nf {
        let frame = trc.frame_numbers.get(f).copied().unwrap_or(f as i64 + 1);
        let _ = write!(s, "{}\t{}", frame, format_number(trc.time[f]));
        for m in 0..nm {
            let p = trc
                .positions
                .get(f * nm + m)
                .copied()
                .unwrap_or([f64::NAN; 3]);
            for v in p {
                s.push('\t');
                if !v.is_nan() {
                    push_number(&mut s, v / scale);
                }
            }
        }
        s.push('\n');
    }
    s
}

/// Writes a [`Trc`] atomically (see [`trc_to_string`]).
///
/// # Errors
/// [`IoError::Format`] if `positions.len() != nframes() × nmarkers()` or a marker name contains
/// a tab/newline; [`IoError::Io`] if the file cannot be written.
pub fn write_trc(path: impl AsRef<Path>, trc: &Trc) -> Result<(), IoError> {
    let path = path.as_ref();
    let p = display_name(path);
    if trc.positions.len() != trc.nframes() * trc.nmarkers() {
        return Err(IoError::format(
            &p,
            format!(
                "{} positions, expected {} frames x {} markers",
                trc.positions.len(),
                trc.nframes(),
                trc.nmarkers()
            ),
        ));
    }
    if let Some(n) = trc
        .marker_names
        .iter()
        .find(|n| n.is_empty() || n.contains(['\t', '\n', '\r']))
    {
        return Err(IoError::format(
            &p,
            format!("marker name {n:?} is empty or contains a tab/newline"),
        ));
    }
    write_atomic(path, trc_to_string(trc).as_bytes())
}
