//! Readers of pressure recordings. Each streams its input line by line (`BufRead`); the
//! values go straight into the recording (reserved from the file's size after the first frame,
//! so a file needs about twice its size in memory: 8-byte values for ~4-byte fields).
//!
//! Every reader refuses, naming the file, the line (1-based) and the frame (0-based, in file
//! order): a frame with fewer or more rows than the first (a truncated frame), a row with
//! another number of values than the first row (a ragged row), a value that is not a finite
//! number, a frame number that does not follow the previous one, a time that does not
//! increase, and a file with no frame. Pitch, unit and rate come from the file where it holds
//! them, else from [`PlateSettings`]; a setting that disagrees with the file (1e-9 relative;
//! a rate by more than 1 %) or that is missing is refused.
//!
//! # Layouts
//!
//! **RSscan footscan "Entire Plate Roll Off" ASCII** ([`Format::RsScan`]; real samples in
//! `../shared/data/pressure`): per frame a header line `Frame N (t ms)` (Dutch: `Beeld N (t
//! ms)`), then one line per sensor row (the samples: 256 rows of 63 values), values separated
//! by tabs (any ASCII whitespace is taken), decimal point or comma, then a blank line. CRLF or
//! LF. The first non-blank line is the first frame's header (the samples have no other
//! header). No pitch, unit or rate in the file; times from the headers.
//!
//! **Tekscan ASCII** ([`Format::Tekscan`], `.asf`/`.csv`): header lines `KEY value [unit]`
//! (whitespace or comma separated; keys case-insensitive): `ROWS`, `COLS` (required),
//! `ROW_SPACING`, `COL_SPACING` (value and unit `mm`, `cm`, `m` or `in`; the pitch along rows
//! and columns), `SECONDS_PER_FRAME`, `UNITS` (`N`, `N/cm2`, `kPa`; other header keys are
//! ignored); then per frame a line `Frame N` and `ROWS` lines of `COLS` comma-separated values,
//! blank lines between. The layout is that of foot-model-sources.md section 6.2 and the public
//! readers it names; no public sample file exists, so the tests use files written to it.
//!
//! **Zebris raw export** ([`Format::Zebris`]): per frame `Frame N {`, then lines whose first
//! field starts with `y` followed by that row's values (whitespace separated), then `}`; the
//! file begins with its first `Frame N {` line, other lines inside or between frames are
//! skipped (as Pawlabeling's `load_zebris` does). No
//! times: the rate comes from the settings. Also from the layout only, no public sample.
//!
//! **talus grid** ([`Format::TalusGrid`], written by [`crate::write::write_grid`]):
//! ```text
//! talus-pressure-grid 1
//! rows 256
//! cols 63
//! pitch_mm 7.62 5.08
//! unit N/cm2
//! frames 249
//! frame 0 0
//! <rows lines of cols space-separated values>
//! frame 1 0.00794
//! ...
//! ```
//! `#` lines are comments anywhere; `frame K T` gives the frame number and its time in
//! seconds; numbers are written with their shortest round-trip digits, so a written
//! recording reads back bit for bit.

use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::Path;

use serde::Serialize;

use crate::{PlateSettings, PressureError, Recording, Unit};

/// The file layouts [`read_from`] recognises (from the first non-blank line).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Format {
    /// RSscan footscan "Entire Plate Roll Off" ASCII.
    RsScan,
    /// Tekscan ASCII.
    Tekscan,
    /// Zebris raw export.
    Zebris,
    /// talus' own grid format.
    TalusGrid,
}

impl Format {
    /// A short name for messages and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Format::RsScan => "RSscan footscan ASCII",
            Format::Tekscan => "Tekscan ASCII",
            Format::Zebris => "Zebris raw",
            Format::TalusGrid => "talus grid",
        }
    }
}

/// Reads the recording at `path` (any of the [`Format`]s).
///
/// # Errors
/// The file cannot be read, or as [`read_from`].
pub fn read_file(path: &Path, settings: &PlateSettings) -> Result<Recording, PressureError> {
    let name = path.display().to_string();
    let io = |source| PressureError::Io {
        file: name.clone(),
        source,
    };
    let f = File::open(path).map_err(io)?;
    let len = f.metadata().map_err(io)?.len();
    read_from(
        BufReader::with_capacity(1 << 16, f),
        &name,
        Some(len),
        settings,
    )
}

/// Reads a recording from `input`; `file` names it in messages, `size_hint` (bytes, if known)
/// sizes the value buffer after the first frame.
///
/// # Errors
/// [`PressureError::Parse`] naming file, line and frame for malformed input (module doc),
/// [`PressureError::Settings`] for a missing or disagreeing pitch, unit or rate.
pub fn read_from<R: BufRead>(
    input: R,
    file: &str,
    size_hint: Option<u64>,
    settings: &PlateSettings,
) -> Result<Recording, PressureError> {
    let mut lines = Lines::new(input, file);
    let first = loop {
        if !lines.next()? {
            return Err(lines.err("no frame: the file is empty"));
        }
        let t = lines.text()?.trim();
        if !t.is_empty() {
            break t.to_string();
        }
    };
    lines.push_back();
    let mut frames = Frames::new(size_hint);
    let format = detect(&first).ok_or_else(|| {
        lines.err(format!(
            "not a pressure recording talus reads (RSscan, Tekscan, Zebris, talus grid): first line '{first}'"
        ))
    })?;
    let header = match format {
        Format::RsScan => {
            read_rsscan(&mut lines, &mut frames)?;
            FileHeader::default()
        }
        Format::Zebris => {
            read_zebris(&mut lines, &mut frames)?;
            FileHeader::default()
        }
        Format::Tekscan => read_tekscan(&mut lines, &mut frames)?,
        Format::TalusGrid => read_grid(&mut lines, &mut frames)?,
    };
    if frames.times.is_empty() {
        return Err(lines.err("no frame in the file"));
    }
    finish(file, format, frames, header, settings)
}

/// What a file's header says (Tekscan, talus grid).
#[derive(Default)]
struct FileHeader {
    pitch_m: Option<[f64; 2]>,
    unit: Option<Unit>,
    seconds_per_frame: Option<f64>,
}

fn detect(first: &str) -> Option<Format> {
    let word = first.split_ascii_whitespace().next().unwrap_or("");
    if word == "talus-pressure-grid" {
        Some(Format::TalusGrid)
    } else if (word == "Frame" || word == "Beeld") && first.contains('(') {
        Some(Format::RsScan)
    } else if word == "Frame" && first.ends_with('{') {
        Some(Format::Zebris)
    } else if !word.is_empty()
        && word
            .bytes()
            .all(|b| b.is_ascii_uppercase() || b == b'_' || b.is_ascii_digit() || b == b',')
    {
        Some(Format::Tekscan)
    } else {
        None
    }
}

/// Lines of the input with their 1-based numbers, CR/LF stripped.
struct Lines<R> {
    input: R,
    buf: Vec<u8>,
    line: usize,
    file: String,
    frame: Option<usize>,
    again: bool,
    bytes: u64,
}

impl<R: BufRead> Lines<R> {
    fn new(input: R, file: &str) -> Self {
        Lines {
            input,
            buf: Vec::with_capacity(1024),
            line: 0,
            file: file.to_string(),
            frame: None,
            again: false,
            bytes: 0,
        }
    }

    /// Advances to the next line; `false` at the end of the input.
    fn next(&mut self) -> Result<bool, PressureError> {
        if self.again {
            self.again = false;
            return Ok(true);
        }
        self.buf.clear();
        let n = self
            .input
            .read_until(b'\n', &mut self.buf)
            .map_err(|source| PressureError::Io {
                file: self.file.clone(),
                source,
            })?;
        if n == 0 {
            return Ok(false);
        }
        self.bytes += n as u64;
        self.line += 1;
        while matches!(self.buf.last(), Some(b'\n' | b'\r')) {
            self.buf.pop();
        }
        Ok(true)
    }

    /// The next call of [`Lines::next`] gives the current line again.
    fn push_back(&mut self) {
        self.again = true;
    }

    fn text(&self) -> Result<&str, PressureError> {
        std::str::from_utf8(&self.buf).map_err(|_| self.err("not text (invalid UTF-8)"))
    }

    fn err(&self, msg: impl Into<String>) -> PressureError {
        PressureError::Parse {
            file: self.file.clone(),
            line: self.line.max(1),
            frame: self.frame,
            msg: msg.into(),
        }
    }
}

/// Frames as they are read.
struct Frames {
    rows: usize,
    cols: usize,
    values: Vec<f64>,
    times: Vec<f64>,
    numbers: Vec<i64>,
    rows_now: usize,
    size_hint: Option<u64>,
    open: bool,
}

impl Frames {
    fn new(size_hint: Option<u64>) -> Self {
        Frames {
            rows: 0,
            cols: 0,
            values: Vec::new(),
            times: Vec::new(),
            numbers: Vec::new(),
            rows_now: 0,
            size_hint,
            open: false,
        }
    }

    /// Starts frame number `number` at `time` (s; NaN when the file has none).
    fn begin<R: BufRead>(
        &mut self,
        lines: &mut Lines<R>,
        number: i64,
        time: f64,
    ) -> Result<(), PressureError> {
        let index = self.times.len();
        lines.frame = Some(index);
        if let Some(&prev) = self.numbers.last()
            && prev.checked_add(1) != Some(number)
        {
            return Err(lines.err(format!(
                "frame number {number} follows frame number {prev} (a frame missing or repeated)"
            )));
        }
        if let Some(&prev) = self.times.last()
            && !time.is_nan()
            && (!time.is_finite() || time <= prev)
        {
            return Err(lines.err(format!(
                "time {time} s does not increase (previous frame {prev} s)"
            )));
        }
        self.numbers.push(number);
        self.times.push(time);
        self.rows_now = 0;
        self.open = true;
        Ok(())
    }

    /// One row of the open frame, from the fields of `text` separated by commas (`comma`;
    /// spaces around them and one trailing comma allowed) or by ASCII whitespace. Numbers are
    /// parsed straight from the bytes (Clinger's fast path of talus-text, the standard
    /// library's parser for anything else: the same values as `str::parse`).
    fn row<R: BufRead>(
        &mut self,
        lines: &Lines<R>,
        text: &[u8],
        comma: bool,
    ) -> Result<(), PressureError> {
        if self.rows > 0 && self.rows_now == self.rows {
            return Err(lines.err(format!(
                "more than {} rows in this frame (the first frame's count)",
                self.rows
            )));
        }
        let start = self.values.len();
        let (n, mut i, mut k) = (text.len(), 0, 0);
        let ws = |b: u8| b == b' ' || b == b'\t';
        let sep = |b: u8| ws(b) || (comma && b == b',');
        loop {
            while i < n && ws(text[i]) {
                i += 1;
            }
            if i >= n {
                break;
            }
            // Most sensors of a plate read `0.0`: taken without parsing.
            let zero = text[i..].starts_with(b"0.0") && (i + 3 == n || sep(text[i + 3]));
            let fast = if zero {
                Some((0.0, 3))
            } else {
                talus_text::parse_f64_prefix(&text[i..])
                    .filter(|(_, l)| i + l == n || sep(text[i + l]))
            };
            let (v, len) = match fast {
                Some(x) => x,
                None => {
                    let end = (i..n).find(|&j| sep(text[j])).unwrap_or(n);
                    let field = String::from_utf8_lossy(&text[i..end]);
                    let v = talus_text::parse_f64(&field).unwrap_or(f64::NAN);
                    (v, end - i)
                }
            };
            if !v.is_finite() {
                let end = (i..n).find(|&j| sep(text[j])).unwrap_or(n);
                return Err(lines.err(format!(
                    "row {}, value {}: '{}' is not a finite number",
                    self.rows_now + 1,
                    k + 1,
                    String::from_utf8_lossy(&text[i..end])
                )));
            }
            self.values.push(v);
            k += 1;
            i += len;
            if comma {
                while i < n && ws(text[i]) {
                    i += 1;
                }
                if i < n {
                    if text[i] != b',' {
                        return Err(lines.err(format!(
                            "row {}, value {}: no comma after it",
                            self.rows_now + 1,
                            k
                        )));
                    }
                    i += 1;
                    while i < n && ws(text[i]) {
                        i += 1;
                    }
                    if i < n && text[i] == b',' {
                        return Err(lines.err(format!(
                            "row {}, value {}: empty",
                            self.rows_now + 1,
                            k + 1
                        )));
                    }
                }
            }
        }
        let n = self.values.len() - start;
        if self.cols == 0 {
            self.cols = n;
        } else if n != self.cols {
            return Err(lines.err(format!(
                "row {} has {n} values, the first row {} (a ragged row)",
                self.rows_now + 1,
                self.cols
            )));
        }
        self.rows_now += 1;
        Ok(())
    }

    /// Closes the open frame: its row count must be the first frame's.
    fn end<R: BufRead>(&mut self, lines: &Lines<R>) -> Result<(), PressureError> {
        if !self.open {
            return Ok(());
        }
        self.open = false;
        if self.rows_now == 0 {
            return Err(lines.err("frame has no rows"));
        }
        if self.rows == 0 {
            self.rows = self.rows_now;
            self.reserve(lines.bytes);
        } else if self.rows_now != self.rows {
            return Err(lines.err(format!(
                "frame has {} rows, the first frame {} (a truncated frame)",
                self.rows_now, self.rows
            )));
        }
        Ok(())
    }

    /// After the first frame: room for the frames the file's size promises (2 % over).
    fn reserve(&mut self, bytes_so_far: u64) {
        if let Some(total) = self.size_hint
            && bytes_so_far > 0
        {
            let frames = (total as f64 / bytes_so_far as f64 * 1.02).ceil() as usize + 1;
            let want = frames.saturating_mul(self.rows.saturating_mul(self.cols));
            self.values
                .reserve(want.saturating_sub(self.values.len()).min(1 << 31));
        }
    }
}

/// `Frame N (t ms)` / `Beeld N (t ms)` -> (N, t in s).
fn rsscan_header(text: &str) -> Option<(i64, f64)> {
    let rest = text
        .strip_prefix("Frame")
        .or_else(|| text.strip_prefix("Beeld"))?;
    let (num, rest) = rest.split_once('(')?;
    let inner = rest.trim_end().strip_suffix(')')?.trim();
    let ms = inner.strip_suffix("ms")?.trim().replace(',', ".");
    let n = num.trim().parse::<i64>().ok()?;
    let t = talus_text::parse_f64(&ms)?;
    Some((n, t / 1000.0))
}

fn read_rsscan<R: BufRead>(lines: &mut Lines<R>, frames: &mut Frames) -> Result<(), PressureError> {
    let mut started = false;
    while lines.next()? {
        let b = lines.buf.trim_ascii();
        if b.starts_with(b"Frame") || b.starts_with(b"Beeld") {
            frames.end(lines)?;
            let t = lines.text()?.trim();
            let (n, time) = rsscan_header(t).ok_or_else(|| {
                lines.err(format!(
                    "a frame header must read 'Frame N (t ms)', not '{t}'"
                ))
            })?;
            frames.begin(lines, n, time)?;
            started = true;
        } else if b.is_empty() {
            frames.end(lines)?;
        } else if started {
            if !frames.open {
                return Err(lines.err("values after the frame's blank line, before a header"));
            }
            // Decimal commas (tab-separated fields): made points in place.
            if b.contains(&b',') {
                for c in lines.buf.iter_mut() {
                    if *c == b',' {
                        *c = b'.';
                    }
                }
            }
            frames.row(lines, lines.buf.trim_ascii(), false)?;
        }
    }
    frames.end(lines)
}

fn read_zebris<R: BufRead>(lines: &mut Lines<R>, frames: &mut Frames) -> Result<(), PressureError> {
    while lines.next()? {
        let text = lines.text()?.trim();
        if frames.open {
            if text.starts_with('}') {
                frames.end(lines)?;
                lines.frame = None;
            } else if text.starts_with('y') {
                let values = text.split_once(char::is_whitespace).map_or("", |x| x.1);
                frames.row(lines, values.as_bytes(), false)?;
            }
        } else if text.starts_with("Frame") && text.ends_with('{') {
            let n = text
                .trim_start_matches("Frame")
                .trim_end_matches('{')
                .trim()
                .parse::<i64>()
                .map_err(|_| {
                    lines.err(format!(
                        "a frame header must read 'Frame N {{', not '{text}'"
                    ))
                })?;
            frames.begin(lines, n, f64::NAN)?;
        }
    }
    if frames.open {
        return Err(lines.err("the input ends inside a frame (no closing '}': a truncated frame)"));
    }
    Ok(())
}

/// A length with its unit (`0.508 cm`) in metres.
fn length_m(value: &str, unit: Option<&str>) -> Option<f64> {
    let v = talus_text::parse_f64(value)?;
    let f = match unit?.to_ascii_lowercase().as_str() {
        "mm" => 1e-3,
        "cm" => 1e-2,
        "m" => 1.0,
        "in" | "inch" | "inches" => 0.0254,
        _ => return None,
    };
    (v.is_finite() && v > 0.0).then_some(v * f)
}

fn read_tekscan<R: BufRead>(
    lines: &mut Lines<R>,
    frames: &mut Frames,
) -> Result<FileHeader, PressureError> {
    let mut h = FileHeader::default();
    let (mut rows, mut cols, mut pitch) = (None, None, [None, None]);
    while lines.next()? {
        let text = lines.text()?.trim();
        if text.is_empty() {
            continue;
        }
        if text.starts_with("Frame") {
            lines.push_back();
            break;
        }
        let mut it = text
            .split(|c: char| c.is_ascii_whitespace() || c == ',')
            .filter(|s| !s.is_empty());
        let key = it.next().unwrap_or("").to_ascii_uppercase();
        let value = it.next().unwrap_or("");
        let unit = it.next();
        let bad = |what: &str| lines.err(format!("header {key}: '{value}' is not {what}"));
        match key.as_str() {
            "ROWS" | "COLS" => {
                let n = value
                    .parse::<usize>()
                    .ok()
                    .filter(|n| *n > 0)
                    .ok_or_else(|| bad("a positive integer"))?;
                if key == "ROWS" {
                    rows = Some(n)
                } else {
                    cols = Some(n)
                }
            }
            "ROW_SPACING" | "COL_SPACING" => {
                let m = length_m(value, unit)
                    .ok_or_else(|| bad("a length with unit mm, cm, m or in"))?;
                pitch[usize::from(key == "COL_SPACING")] = Some(m);
            }
            "SECONDS_PER_FRAME" => {
                let s = talus_text::parse_f64(value)
                    .filter(|s| s.is_finite() && *s > 0.0)
                    .ok_or_else(|| bad("a positive number"))?;
                h.seconds_per_frame = Some(s);
            }
            "UNITS" => h.unit = Some(Unit::parse(value).ok_or_else(|| bad("N, N/cm2 or kPa"))?),
            _ => {}
        }
    }
    let (Some(rows), Some(cols)) = (rows, cols) else {
        return Err(lines.err("the header must give ROWS and COLS before the first frame"));
    };
    frames.rows = rows;
    frames.cols = cols;
    if let [Some(x), Some(y)] = pitch {
        h.pitch_m = Some([x, y]);
    }
    while lines.next()? {
        let text = lines.text()?.trim();
        if text.is_empty() {
            continue;
        }
        if let Some(rest) = text.strip_prefix("Frame") {
            frames.end(lines)?;
            let n = rest
                .split(|c: char| c.is_ascii_whitespace() || c == ',')
                .find(|s| !s.is_empty())
                .and_then(|s| s.parse::<i64>().ok())
                .ok_or_else(|| {
                    lines.err(format!("a frame header must read 'Frame N', not '{text}'"))
                })?;
            frames.begin(lines, n, f64::NAN)?;
        } else if frames.open {
            frames.row(lines, text.as_bytes(), true)?;
        } else {
            return Err(lines.err("values before the first 'Frame N' line"));
        }
    }
    frames.end(lines)?;
    Ok(h)
}

fn read_grid<R: BufRead>(
    lines: &mut Lines<R>,
    frames: &mut Frames,
) -> Result<FileHeader, PressureError> {
    let mut h = FileHeader::default();
    let mut declared_frames = None;
    let next_content = |lines: &mut Lines<R>| -> Result<bool, PressureError> {
        while lines.next()? {
            let t = lines.text()?.trim();
            if !t.is_empty() && !t.starts_with('#') {
                return Ok(true);
            }
        }
        Ok(false)
    };
    next_content(lines)?;
    let version = lines.text()?.split_ascii_whitespace().nth(1).unwrap_or("");
    if version != "1" {
        return Err(lines.err(format!(
            "talus grid version '{version}' (this reader knows 1)"
        )));
    }
    while next_content(lines)? {
        let text = lines.text()?.trim();
        let mut it = text.split_ascii_whitespace();
        let key = it.next().unwrap_or("");
        let vals: Vec<&str> = it.collect();
        let num = |k: usize| -> Result<f64, PressureError> {
            vals.get(k)
                .and_then(|s| talus_text::parse_f64(s))
                .filter(|v| v.is_finite())
                .ok_or_else(|| lines.err(format!("'{key}' needs a number at position {}", k + 1)))
        };
        match key {
            "rows" => frames.rows = num(0)? as usize,
            "cols" => frames.cols = num(0)? as usize,
            "pitch_mm" => h.pitch_m = Some([num(0)? * 1e-3, num(1)? * 1e-3]),
            "unit" => {
                let u = vals.first().copied().unwrap_or("");
                h.unit = Some(
                    Unit::parse(u)
                        .ok_or_else(|| lines.err(format!("unit '{u}' (N, N/cm2, kPa)")))?,
                );
            }
            "frames" => declared_frames = Some(num(0)? as usize),
            "frame" => {
                if frames.rows == 0 || frames.cols == 0 {
                    return Err(lines.err("rows and cols must come before the first frame"));
                }
                let (n, t) = (num(0)?, num(1)?);
                frames.begin(lines, n as i64, t)?;
                for _ in 0..frames.rows {
                    if !lines.next()? {
                        return Err(lines.err("the input ends inside a frame (a truncated frame)"));
                    }
                    let row = lines.text()?.trim();
                    frames.row(lines, row.as_bytes(), false)?;
                }
                frames.end(lines)?;
            }
            _ => return Err(lines.err(format!("unknown line '{text}'"))),
        }
    }
    if let Some(n) = declared_frames
        && n != frames.times.len()
    {
        return Err(lines.err(format!(
            "the header declares {n} frames, the file holds {} (a truncated file)",
            frames.times.len()
        )));
    }
    Ok(h)
}

/// Pitch, unit and times from the file and the settings.
fn finish(
    file: &str,
    format: Format,
    frames: Frames,
    header: FileHeader,
    s: &PlateSettings,
) -> Result<Recording, PressureError> {
    let err = |msg: String| PressureError::Settings {
        file: file.to_string(),
        msg,
    };
    let flag_pitch = match s.pitch_mm {
        Some([x, y]) if x > 0.0 && y > 0.0 && x.is_finite() && y.is_finite() => {
            Some([x * 1e-3, y * 1e-3])
        }
        Some(p) => return Err(err(format!("sensor pitch {p:?} mm must be positive"))),
        None => None,
    };
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs());
    let pitch = match (header.pitch_m, flag_pitch) {
        (Some(f), Some(g)) if !(close(f[0], g[0]) && close(f[1], g[1])) => {
            return Err(err(format!(
                "the file's sensor pitch {} x {} mm disagrees with the one given, {} x {} mm",
                f[0] * 1e3,
                f[1] * 1e3,
                g[0] * 1e3,
                g[1] * 1e3
            )));
        }
        (Some(f), _) => f,
        (None, Some(g)) => g,
        (None, None) => {
            return Err(err(
                "no sensor pitch: the file holds none; give --pitch DX DY (mm)".into(),
            ));
        }
    };
    let unit = match (header.unit, s.unit) {
        (Some(f), Some(g)) if f != g => {
            return Err(err(format!(
                "the file's unit {f} disagrees with the one given, {g}"
            )));
        }
        (Some(u), _) | (None, Some(u)) => u,
        (None, None) => {
            return Err(err(
                "no unit: the file holds none; give --unit N|N/cm2|kPa".into()
            ));
        }
    };
    let mut times = frames.times;
    let file_times = !times[0].is_nan();
    if !file_times {
        let dt = match (header.seconds_per_frame, s.rate_hz) {
            (Some(d), _) => d,
            (None, Some(r)) if r.is_finite() && r > 0.0 => 1.0 / r,
            _ => {
                return Err(err(
                    "no frame rate: the file holds no times; give --rate HZ".into(),
                ));
            }
        };
        for (k, t) in times.iter_mut().enumerate() {
            *t = k as f64 * dt;
        }
    }
    let rec = Recording {
        times,
        rows: frames.rows,
        cols: frames.cols,
        pitch,
        unit,
        values: frames.values,
        format,
    };
    if let (Some(r), Some(file_rate)) = (s.rate_hz, rec.rate_hz())
        && (file_times || header.seconds_per_frame.is_some())
        && (r - file_rate).abs() > 0.01 * file_rate
    {
        return Err(err(format!(
            "the rate given, {r} Hz, disagrees with the file's times ({file_rate:.3} Hz) by more than 1 %"
        )));
    }
    Ok(rec)
}
