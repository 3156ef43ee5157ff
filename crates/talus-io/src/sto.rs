//! OpenSim `.sto` / `.mot` time-series files: reader (OpenSim 4 and old OpenSim 3/SIMM headers)
//! and writer (OpenSim 4 format).
//!
//! The reader refuses what [`crate::validate`] rules out; this format has no missing values,
//! so NaN and inf are refused with the rest: repeated labels, `nRows`/`nColumns` (or SIMM
//! `datarows`/`datacolumns`) the data contradicts, times not finite, not increasing or closer
//! than 1 µs, values not finite or beyond 1e15. The details are in [`parse_sto`]; the table of
//! every format is in the crate README. The writer writes what it is given, NaN included (as
//! `NaN`, which OpenSim reads).

use crate::atomic::{StagedFile, display_name, read_to_string};
use crate::error::{Location, Rule};
use crate::validate::{Field, TimeColumn, check_field, first_duplicate};
use crate::{IoError, Table, TableMeta};
use std::path::Path;

/// SIMM/OpenSim 3 header keywords written as `keyword value` (no `=`).
const SIMM_KEYS: &[&str] = &[
    "name",
    "datacolumns",
    "datarows",
    "range",
    "otherdata",
    "units",
    "wrapobject",
    "enforce_loops",
    "enforce_constraints",
    "calc_derivatives",
];

/// Header keys that give a count of the data (OpenSim 4 and SIMM spellings).
const COUNT_KEYS: &[&str] = &["nRows", "nColumns", "datarows", "datacolumns"];

/// Header keys the writer computes itself and so never copies from `meta.header`.
const DERIVED_KEYS: &[&str] = &[
    "version",
    "nRows",
    "nColumns",
    "inDegrees",
    "name",
    "datacolumns",
    "datarows",
    "range",
    "otherdata",
    "endheader",
    talus_text::signature::STO_SIGNATURE_KEY,
];

/// Reads a `.sto`/`.mot` file. See [`parse_sto`] for the accepted format.
///
/// # Errors
/// [`IoError::Io`] if the file cannot be read; otherwise as [`parse_sto`], naming `path`.
pub fn read_sto(path: impl AsRef<Path>) -> Result<Table, IoError> {
    let path = path.as_ref();
    let text = read_to_string(path)?;
    parse_sto(&text, &display_name(path))
}

/// Parses `.sto`/`.mot` bytes (invalid UTF-8 is replaced, not rejected); see [`parse_sto`].
pub fn parse_sto_bytes(bytes: &[u8], path: &str) -> Result<Table, IoError> {
    parse_sto(&String::from_utf8_lossy(bytes), path)
}

/// Parses the text of an OpenSim `.sto`/`.mot` file; `path` is only used in error messages.
///
/// Accepted: an OpenSim 4 header (first line = name, `version=1`, `inDegrees=yes|no`, `nRows=`,
/// `nColumns=`, any other `key=value`, free text) or an OpenSim 3/SIMM header (`name …`,
/// `datacolumns N`, `datarows N`, `range a b`, …), closed by `endheader`; then a line of column
/// labels (tab-separated, or whitespace-separated if it has no tab) whose first column is time;
/// then one line per row, fields separated by tabs and/or spaces. Times are kept in seconds and
/// values as written (degrees stay degrees; see `meta.in_degrees`).
///
/// Non-fatal problems are recorded in `meta.warnings`: a first column not called `time` (it is
/// used as time all the same), an unparsable `version`/`inDegrees`.
///
/// # Validation
/// The rules of [`crate::validate`], as they apply to this format (which has no missing
/// values):
/// * column labels unique, the time column's included;
/// * `nRows`/`datarows` (if given) equal to the data rows, `nColumns`/`datacolumns` (if given)
///   to the columns, time included (errors at the header line);
/// * times finite, strictly increasing, at least [`crate::validate::MIN_TIME_STEP`] apart;
/// * every value finite (`NaN` and `inf` are read, then refused at their line and column) and
///   within [`crate::validate::MAX_MAGNITUDE`].
///
/// # Errors
/// [`IoError::Parse`] naming `path` and the 1-based line: no `endheader`, no label line, a row
/// with the wrong number of fields (says expected and found), a field that is not a number
/// (names the 1-based column and its label). [`IoError::Invalid`] naming the line, the column
/// and the [`crate::Rule`] for a file that breaks a validation rule.
pub fn parse_sto(text: &str, path: &str) -> Result<Table, IoError> {
    let lines: Vec<&str> = text.lines().collect();
    let end = lines
        .iter()
        .position(|l| l.trim().eq_ignore_ascii_case("endheader"))
        .ok_or_else(|| {
            IoError::parse(
                path,
                1,
                "no 'endheader' line: expected an OpenSim/SIMM header closed by 'endheader'",
            )
        })?;
    let (mut meta, counts) = read_header(&lines[..end], path);

    // Label line: first non-empty line after endheader.
    let mut idx = end + 1;
    while idx < lines.len() && lines[idx].trim().is_empty() {
        idx += 1;
    }
    if idx >= lines.len() {
        return Err(IoError::parse(
            path,
            end + 2,
            "expected a line of column labels after 'endheader', found end of file",
        ));
    }
    let labels = split_labels(lines[idx]);
    let label_line = idx + 1;
    if labels.is_empty() {
        return Err(IoError::parse(path, label_line, "empty column-label line"));
    }
    if let Some((first, second)) = first_duplicate(labels.iter().map(String::as_str)) {
        let l = &labels[second];
        return Err(IoError::invalid(
            path,
            Location::Line(label_line),
            Rule::DuplicateLabel,
            Some(l),
            format!(
                "column {} ('{l}') repeats the label of column {}",
                second + 1,
                first + 1
            ),
        ));
    }
    let time_label = labels[0].clone();
    if !time_label.eq_ignore_ascii_case("time") {
        meta.warnings.push(format!(
            "{path}:{label_line}: first column is '{time_label}', not 'time'; it is used as time"
        ));
    }
    meta.time_label = time_label;
    let mut table = Table {
        labels: labels[1..].to_vec(),
        time: Vec::new(),
        data: Vec::new(),
        meta: TableMeta::default(),
    };
    read_rows(&lines, idx + 1, &labels, label_line, path, &mut table)?;
    check_counts(&counts, &table, path)?;
    // OpenSim's Storage treats a `.mot` file without a `version` (a SIMM motion file) as being
    // in degrees when it does not say (Storage.cpp: "Motion files from SIMM are in degrees").
    if meta.in_degrees.is_none()
        && meta.version.is_none()
        && path.to_ascii_lowercase().ends_with(".mot")
    {
        meta.in_degrees = Some(true);
        meta.warnings.push(format!(
            "{path}: SIMM-format .mot without inDegrees: rotations taken as degrees, as OpenSim does"
        ));
    }
    table.meta = meta;
    Ok(table)
}

/// A count the header gives: its key (`nRows`, `datacolumns`, …), value as written and
/// 1-based line.
struct HeaderCount {
    key: String,
    value: String,
    line: usize,
}

/// Reads the header lines (before `endheader`) into the table's metadata, and the counts they
/// give.
fn read_header(header: &[&str], path: &str) -> (TableMeta, Vec<HeaderCount>) {
    let mut meta = TableMeta::default();
    let mut counts = Vec::new();
    for (i, raw) in header.iter().enumerate() {
        let line = raw.trim();
        if i == 0 && !line.contains('=') {
            meta.name = line.to_string();
            continue;
        }
        if line.is_empty() {
            continue;
        }
        let (key, value) = if let Some((k, v)) = line.split_once('=') {
            let (k, v) = (k.trim(), v.trim());
            match k {
                "version" => match v.parse::<u32>() {
                    Ok(n) => meta.version = Some(n),
                    Err(_) => {
                        meta.warnings.push(format!(
                            "{path}:{}: version '{v}' is not an integer; kept as text",
                            i + 1
                        ));
                        meta.header.push((k.to_string(), v.to_string()));
                    }
                },
                "inDegrees" => match v.to_ascii_lowercase().as_str() {
                    "yes" | "true" => meta.in_degrees = Some(true),
                    "no" | "false" => meta.in_degrees = Some(false),
                    _ => {
                        meta.warnings.push(format!(
                            "{path}:{}: inDegrees '{v}' is not yes/no; ignored",
                            i + 1
                        ));
                        meta.header.push((k.to_string(), v.to_string()));
                    }
                },
                // talus' own mark (see talus_text::signature) is the writer's, not data.
                talus_text::signature::STO_SIGNATURE_KEY => {}
                _ => meta.header.push((k.to_string(), v.to_string())),
            }
            (k, v)
        } else {
            let mut parts = line.splitn(2, char::is_whitespace);
            let key = parts.next().unwrap_or("");
            let rest = parts.next().unwrap_or("").trim();
            if !SIMM_KEYS.contains(&key) {
                meta.comments.push(line.to_string());
                continue;
            }
            if key == "name" && meta.name.is_empty() {
                meta.name = rest.to_string();
            }
            meta.header.push((key.to_string(), rest.to_string()));
            (key, rest)
        };
        if COUNT_KEYS.contains(&key) {
            counts.push(HeaderCount {
                key: key.to_string(),
                value: value.to_string(),
                line: i + 1,
            });
        }
    }
    (meta, counts)
}

/// Reads the data rows, from 0-based line `first` on, into `table`, checking each.
fn read_rows(
    lines: &[&str],
    first: usize,
    labels: &[String],
    label_line: usize,
    path: &str,
    table: &mut Table,
) -> Result<(), IoError> {
    let nfields = labels.len();
    let mut row: Vec<f64> = Vec::with_capacity(nfields);
    let mut times = TimeColumn::default();
    for (j, raw) in lines.iter().enumerate().skip(first) {
        let line_no = j + 1;
        if raw.trim().is_empty() {
            continue;
        }
        // The common case: a row of exactly `nfields` plain decimals separated by ASCII
        // whitespace, parsed in one pass; any other row takes the general path.
        if !fast_row(raw.as_bytes(), nfields, &mut row) {
            general_row(raw, labels, label_line, path, line_no, &mut row)?;
        }
        let field = |c: usize| {
            move || Field {
                path,
                line: line_no,
                column: c + 1,
                label: &labels[c],
                suffix: String::new(),
            }
        };
        times.push(row[0], line_no, field(0))?;
        for (c, &v) in row.iter().enumerate().skip(1) {
            check_field(v, field(c))?;
        }
        table.time.push(row[0]);
        table.data.extend_from_slice(&row[1..]);
    }
    Ok(())
}

/// Parses a row that [`fast_row`] declined into `row`: every field a number (NaN and inf
/// spellings included), exactly one per label.
fn general_row(
    raw: &str,
    labels: &[String],
    label_line: usize,
    path: &str,
    line_no: usize,
    row: &mut Vec<f64>,
) -> Result<(), IoError> {
    let nfields = labels.len();
    row.clear();
    let mut n = 0usize;
    for (c, field) in raw.split_whitespace().enumerate() {
        n += 1;
        if c >= nfields {
            continue;
        }
        let v = parse_number(field).ok_or_else(|| {
            IoError::parse(
                path,
                line_no,
                format!(
                    "column {} ('{}'): cannot parse '{}' as a number",
                    c + 1,
                    labels[c],
                    truncate(field)
                ),
            )
        })?;
        row.push(v);
    }
    if n != nfields {
        return Err(IoError::parse(
            path,
            line_no,
            format!(
                "row has {n} fields, expected {nfields} (time + {} columns as in the label line {label_line})",
                nfields - 1
            ),
        ));
    }
    Ok(())
}

/// The header counts must be those of the data: rows for `nRows`/`datarows`, columns with
/// time for `nColumns`/`datacolumns`.
fn check_counts(counts: &[HeaderCount], table: &Table, path: &str) -> Result<(), IoError> {
    for c in counts {
        let (found, what) = if c.key == "nRows" || c.key == "datarows" {
            (table.nrows(), "data rows")
        } else {
            (table.ncols() + 1, "columns (time included)")
        };
        if c.value.parse::<usize>().ok() != Some(found) {
            return Err(IoError::invalid(
                path,
                Location::Line(c.line),
                Rule::Count,
                Some(&c.key),
                format!(
                    "the header says {}={}, but the file has {found} {what}",
                    c.key,
                    truncate(&c.value)
                ),
            ));
        }
    }
    Ok(())
}

/// Parses a row of exactly `nfields` plain decimals separated by spaces, tabs or carriage
/// returns into `out` and returns true; false (with `out` unspecified) for any row the general
/// path must see: other whitespace or text, a word such as `NaN`, a number outside the fast
/// path, too few or too many fields. The values are those of the general path (the same
/// correctly rounded parser).
fn fast_row(b: &[u8], nfields: usize, out: &mut Vec<f64>) -> bool {
    out.clear();
    let mut pos = 0;
    loop {
        while pos < b.len() && matches!(b[pos], b' ' | b'\t' | b'\r') {
            pos += 1;
        }
        if pos == b.len() {
            break;
        }
        if out.len() == nfields {
            return false;
        }
        let Some((v, n)) = talus_text::parse_f64_prefix(&b[pos..]) else {
            return false;
        };
        pos += n;
        if pos < b.len() && !matches!(b[pos], b' ' | b'\t' | b'\r') {
            return false;
        }
        out.push(v);
    }
    out.len() == nfields
}

/// Splits a label line: on tabs if it contains one (labels may then contain spaces), otherwise
/// on whitespace. Fields are trimmed and trailing empty fields dropped.
pub(crate) fn split_labels(line: &str) -> Vec<String> {
    let mut v: Vec<String> = if line.contains('\t') {
        line.split('\t').map(|s| s.trim().to_string()).collect()
    } else {
        line.split_whitespace().map(|s| s.to_string()).collect()
    };
    while v.last().is_some_and(|s| s.is_empty()) {
        v.pop();
    }
    v
}

/// Shortens a field for an error message.
pub(crate) fn truncate(s: &str) -> String {
    if s.chars().count() > 40 {
        let t: String = s.chars().take(40).collect();
        format!("{t}…")
    } else {
        s.to_string()
    }
}

/// Parses a decimal number; also accepts NaN/inf spellings of C, MSVC and Rust.
pub(crate) fn parse_number(s: &str) -> Option<f64> {
    if let Some(v) = talus_text::parse_f64(s) {
        return Some(v);
    }
    let l = s.to_ascii_lowercase();
    let body = l.trim_start_matches(['-', '+']);
    if body.starts_with("nan") || body.contains("#ind") || body.contains("#qnan") {
        return Some(f64::NAN);
    }
    if body.contains("#inf") {
        return Some(if l.starts_with('-') {
            f64::NEG_INFINITY
        } else {
            f64::INFINITY
        });
    }
    None
}

/// Formats a number so that it reads back to the same `f64` (shortest round-trip
/// representation), in plain decimal for magnitudes in [1e-4, 1e15) and in exponent form
/// otherwise; `NaN`, `inf`, `-inf` for non-finite values.
pub fn format_number(v: f64) -> String {
    let mut s = String::new();
    push_number(&mut s, v);
    s
}

/// Appends [`format_number`]`(v)` to `out`.
pub fn push_number(out: &mut String, v: f64) {
    if v == 0.0 && v.is_finite() {
        out.push('0');
    } else if (1e-4..1e15).contains(&v.abs()) || !v.is_finite() {
        talus_text::push_fixed(out, v);
    } else {
        talus_text::push_exp(out, v);
    }
}

/// Renders a table as OpenSim 4 `.sto`/`.mot` text: name line, `version=1`, `nRows`,
/// `nColumns` (time included), talus' signature `written_by=talus <version>` (see
/// [`talus_text::signature`]; the reader drops it), `inDegrees` (if known), the other `meta.header` pairs as
/// `key=value` (derived keys such as `nRows` or SIMM `datacolumns` are recomputed, not copied),
/// free-text comments without `=`, `endheader`, the label line and tab-separated rows, numbers in
/// shortest round-trip form (see [`format_number`]).
pub fn sto_to_string(table: &Table) -> String {
    let mut s = sto_header(table, table.nrows());
    let nc = table.ncols();
    for (r, t) in table.time.iter().enumerate() {
        push_row(
            &mut s,
            *t,
            (0..nc).map(|c| table.data.get(r * nc + c).copied()),
        );
    }
    s
}

/// The header of [`sto_to_string`] for a table of `nrows` rows with the labels and metadata of
/// `table` (its data and times are not read), label line included.
fn sto_header(table: &Table, nrows: usize) -> String {
    use std::fmt::Write as _;
    let m = &table.meta;
    let mut s = String::new();
    let name = if m.name.trim().is_empty() {
        "talus"
    } else {
        m.name.trim()
    };
    let _ = writeln!(s, "{}", name.replace(['\n', '\r'], " "));
    let _ = writeln!(s, "version={}", m.version.unwrap_or(1));
    let _ = writeln!(s, "nRows={nrows}");
    let _ = writeln!(s, "nColumns={}", table.ncols() + 1);
    let _ = writeln!(
        s,
        "{}={}",
        talus_text::signature::STO_SIGNATURE_KEY,
        talus_text::signature::sto_signature_value()
    );
    if let Some(d) = m.in_degrees {
        let _ = writeln!(s, "inDegrees={}", if d { "yes" } else { "no" });
    }
    for (k, v) in &m.header {
        if DERIVED_KEYS.contains(&k.as_str()) || k.is_empty() {
            continue;
        }
        let _ = writeln!(
            s,
            "{}={}",
            k.replace(['\n', '\r'], " "),
            v.replace(['\n', '\r'], " ")
        );
    }
    for c in &m.comments {
        if !c.contains('=') && !c.trim().eq_ignore_ascii_case("endheader") {
            let _ = writeln!(s, "{}", c.replace(['\n', '\r'], " "));
        }
    }
    let _ = writeln!(s, "endheader");
    let tl = if m.time_label.is_empty() {
        "time"
    } else {
        m.time_label.as_str()
    };
    s.push_str(tl);
    for l in &table.labels {
        s.push('\t');
        s.push_str(l);
    }
    s.push('\n');
    s
}

/// Appends one row of [`sto_to_string`]: the time, then each value (a missing one as `NaN`).
fn push_row(s: &mut String, time: f64, values: impl Iterator<Item = Option<f64>>) {
    push_number(s, time);
    for v in values {
        s.push('\t');
        push_number(s, v.unwrap_or(f64::NAN));
    }
    s.push('\n');
}

/// The checks of [`write_sto`] on the labels of `table`.
fn check_labels(p: &str, table: &Table) -> Result<(), IoError> {
    if let Some(l) = table
        .labels
        .iter()
        .chain(std::iter::once(&table.meta.time_label))
        .find(|l| l.contains(['\t', '\n', '\r']))
    {
        return Err(IoError::format(
            p,
            format!("label {l:?} contains a tab or newline"),
        ));
    }
    Ok(())
}

/// Writes a table atomically as an OpenSim 4 `.sto`/`.mot` file (see [`sto_to_string`]), row
/// by row into its temporary file (the text is never held whole).
///
/// # Errors
/// [`IoError::Format`] if `data.len() != nrows() * ncols()` or a label contains a tab or newline;
/// [`IoError::Io`] if the file cannot be written.
pub fn write_sto(path: impl AsRef<Path>, table: &Table) -> Result<(), IoError> {
    let path = path.as_ref();
    let p = display_name(path);
    if table.data.len() != table.nrows() * table.ncols() {
        return Err(IoError::format(
            &p,
            format!(
                "table data has {} values, expected {} rows x {} columns",
                table.data.len(),
                table.nrows(),
                table.ncols()
            ),
        ));
    }
    let mut w = StoWriter::create(path, table, table.nrows())?;
    let nc = table.ncols();
    for (r, t) in table.time.iter().enumerate() {
        w.push_row(*t, &table.data[r * nc..(r + 1) * nc])?;
    }
    w.finish()?.commit()
}

/// A `.sto`/`.mot` file written row by row, for tables too large to hold: the header (of a
/// table with the labels and metadata given and the number of rows announced) goes into the
/// file's [`StagedFile`] at once, each row as it is pushed. The bytes are those
/// [`write_sto`] writes for the whole table. Nothing is at the path until the staged file that
/// [`StoWriter::finish`] returns is committed.
#[derive(Debug)]
pub struct StoWriter {
    file: StagedFile,
    ncols: usize,
    nrows: usize,
    rows: usize,
    line: String,
}

impl StoWriter {
    /// Starts the file at `path` with the header of `header` (its labels and metadata; its
    /// data and times are not read) for `nrows` rows.
    ///
    /// # Errors
    /// [`IoError::Format`] if a label contains a tab or newline; [`IoError::Io`] as
    /// [`StagedFile::create`].
    pub fn create(path: &Path, header: &Table, nrows: usize) -> Result<Self, IoError> {
        check_labels(&display_name(path), header)?;
        let mut file = StagedFile::create(path)?;
        file.write_all(sto_header(header, nrows).as_bytes())?;
        Ok(Self {
            file,
            ncols: header.ncols(),
            nrows,
            rows: 0,
            line: String::new(),
        })
    }

    /// Appends the row of `values` (one per label) at `time`.
    ///
    /// # Errors
    /// [`IoError::Format`] for a row of another length or beyond the rows announced;
    /// [`IoError::Io`] as [`StagedFile::write_all`].
    pub fn push_row(&mut self, time: f64, values: &[f64]) -> Result<(), IoError> {
        if values.len() != self.ncols || self.rows == self.nrows {
            return Err(IoError::format(
                &display_name(self.file.path()),
                format!(
                    "row {} has {} values; the table has {} rows x {} columns",
                    self.rows,
                    values.len(),
                    self.nrows,
                    self.ncols
                ),
            ));
        }
        self.line.clear();
        push_row(&mut self.line, time, values.iter().copied().map(Some));
        self.rows += 1;
        self.file.write_all(self.line.as_bytes())
    }

    /// The rows pushed so far.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Finishes the file after the last row.
    ///
    /// # Errors
    /// [`IoError::Format`] when fewer rows were pushed than announced; [`IoError::Io`] as
    /// [`StagedFile::finish`].
    pub fn finish(mut self) -> Result<StagedFile, IoError> {
        if self.rows != self.nrows {
            return Err(IoError::format(
                &display_name(self.file.path()),
                format!("{} rows written of {} announced", self.rows, self.nrows),
            ));
        }
        self.file.finish()?;
        Ok(self.file)
    }
}
