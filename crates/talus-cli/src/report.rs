//! What a command tells its user: the options every command shares ([`Global`]), the summary
//! of a run ([`Summary`]: what was read and written, the steps' timings, the warnings with their
//! codes, the command's figures), printed as text or JSON on stdout, and the diagnostics on
//! stderr.
//!
//! Streams: stdout carries the results summary (or, with `--json`, one JSON object); stderr
//! carries warnings, progress and errors. `--quiet` leaves only errors on stderr and nothing on
//! stdout but the JSON when `--json` is given; `--verbose` adds the per-step timings and every
//! occurrence of a warning (by default each distinct warning is shown once, with its count and
//! the frames it concerns).

use std::path::PathBuf;
use std::time::Instant;

use serde::Serialize;
use talus_trial::{Diagnostics, Warning, WarningCode};

use crate::plan::FilePlan;

/// Options every command takes (before or after the command's name).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Global {
    /// Replace existing files that talus did not write.
    pub force: bool,
    /// Print what would be read and written, and stop.
    pub dry_run: bool,
    /// Only errors (and the JSON of `--json`).
    pub quiet: bool,
    /// Every warning occurrence and the step timings.
    pub verbose: bool,
    /// The summary as one JSON object on stdout.
    pub json: bool,
}

/// One step of a run and how long it took.
#[derive(Debug, Clone, Serialize)]
pub struct Step {
    /// What was done (`read`, `compute`, `write`, ...).
    pub step: String,
    /// Wall time (s).
    pub seconds: f64,
}

/// A warning as the JSON summary gives it.
#[derive(Debug, Clone, Serialize)]
pub struct WarningEntry {
    /// Stable code (`rejected`, `marker_missing`, ...; `model` for a model-file warning).
    pub code: String,
    /// The message.
    pub message: String,
    /// What it concerns (marker, coordinate, element), when one.
    pub subject: Option<String>,
    /// How many times it was raised.
    pub count: usize,
    /// 0-based frames it concerns (empty: not frame-specific).
    pub frames: Vec<usize>,
}

/// The summary of one run of a command.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// The command (`ik`, `id`, `scale`, `analyze`, ...).
    pub command: String,
    /// talus' version.
    pub talus_version: String,
    /// The files read and the outputs planned.
    pub files: FilePlan,
    /// The outputs written (empty with `--dry-run`).
    pub written: Vec<PathBuf>,
    /// The steps and their timings.
    pub timings: Vec<Step>,
    /// Warnings, deduplicated.
    pub warnings: Vec<WarningEntry>,
    /// The command's figures (frames, errors, ...).
    pub result: serde_json::Map<String, serde_json::Value>,
    /// The same figures as text lines for the terminal.
    #[serde(skip)]
    pub lines: Vec<String>,
    #[serde(skip)]
    step_start: Option<(String, Instant)>,
}

impl Summary {
    /// An empty summary of `command`.
    pub fn new(command: &str) -> Self {
        Summary {
            command: command.into(),
            talus_version: env!("CARGO_PKG_VERSION").into(),
            files: FilePlan::new(),
            written: Vec::new(),
            timings: Vec::new(),
            warnings: Vec::new(),
            result: serde_json::Map::new(),
            lines: Vec::new(),
            step_start: None,
        }
    }

    /// Starts timing a step (ending the previous one).
    pub fn step(&mut self, name: &str) {
        self.end_step();
        self.step_start = Some((name.into(), Instant::now()));
    }

    /// Ends the current step.
    pub fn end_step(&mut self) {
        if let Some((name, t)) = self.step_start.take() {
            self.timings.push(Step {
                step: name,
                seconds: t.elapsed().as_secs_f64(),
            });
        }
    }

    /// Records a figure for the JSON summary.
    pub fn figure(&mut self, key: &str, value: impl Into<serde_json::Value>) {
        self.result.insert(key.into(), value.into());
    }

    /// Adds a text line to the terminal summary.
    pub fn line(&mut self, text: impl Into<String>) {
        self.lines.push(text.into());
    }

    /// Records the warnings of a tool's diagnostics.
    pub fn tool_warnings(&mut self, d: &Diagnostics) {
        for w in &d.warnings {
            self.warnings.push(WarningEntry {
                code: code_name(w.code),
                message: w.message.clone(),
                subject: w.subject.clone(),
                count: w.count,
                frames: w.frames.clone(),
            });
        }
    }

    /// Records model-load warnings (already grouped lines).
    pub fn model_warnings(&mut self, lines: &[String]) {
        for l in lines {
            self.warnings.push(WarningEntry {
                code: "model".into(),
                message: l.strip_prefix("warning: ").unwrap_or(l).to_string(),
                subject: None,
                count: 1,
                frames: Vec::new(),
            });
        }
    }

    /// Prints the summary on stdout: JSON with `--json`, else the text lines (not with
    /// `--quiet`), with the timings under `--verbose`.
    pub fn print(&mut self, g: Global) {
        self.end_step();
        if g.json {
            match serde_json::to_string_pretty(self) {
                Ok(s) => println!("{s}"),
                Err(e) => eprintln!("error: cannot render the JSON summary: {e}"),
            }
            return;
        }
        if g.quiet {
            return;
        }
        // Paths and names come from files and setups: escaped for the terminal.
        for l in &self.lines {
            println!("{}", talus_text::printable(l));
        }
        if !self.written.is_empty() {
            println!("wrote {} file(s):", self.written.len());
            for p in &self.written {
                println!("  {}", talus_text::printable(&p.display().to_string()));
            }
        }
        if g.verbose {
            for s in &self.timings {
                println!("  {:<10} {:>9.3} s", s.step, s.seconds);
            }
        }
    }
}

/// The snake-case name of a warning code (as serde writes it).
fn code_name(c: WarningCode) -> String {
    serde_json::to_value(c)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_else(|| format!("{c:?}"))
}

/// The lines showing a tool's warnings on stderr: by default one per distinct warning, with
/// its count and frames (`warning[rejected]: ... (x12, frames 3-14)`); with `verbose` one per
/// occurrence, as raised.
pub fn warning_lines(d: &Diagnostics, verbose: bool) -> Vec<String> {
    if verbose {
        return d
            .occurrences()
            .map(|(w, f)| {
                let at = f.map(|f| format!("frame {f}: ")).unwrap_or_default();
                format!("warning[{}]: {at}{}", code_name(w.code), w.message)
            })
            .collect();
    }
    d.warnings.iter().map(distinct_line).collect()
}

fn distinct_line(w: &Warning) -> String {
    let mut extra = Vec::new();
    if w.count > 1 {
        extra.push(format!("x{}", w.count));
    }
    if !w.frames.is_empty() {
        let mut frames = w.frames.clone();
        frames.sort_unstable();
        frames.dedup();
        extra.push(format!(
            "{} {}",
            if frames.len() == 1 { "frame" } else { "frames" },
            ranges(&frames)
        ));
    }
    let extra = if extra.is_empty() {
        String::new()
    } else {
        format!(" ({})", extra.join(", "))
    };
    format!("warning[{}]: {}{extra}", code_name(w.code), w.message)
}

/// Sorted frame numbers as ranges, at most six shown: `3-7, 10, 12-14 and 40 more`.
fn ranges(frames: &[usize]) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut i = 0;
    let mut shown = 0;
    while i < frames.len() {
        let mut j = i;
        while j + 1 < frames.len() && frames[j + 1] == frames[j] + 1 {
            j += 1;
        }
        if parts.len() == 6 {
            break;
        }
        parts.push(if j > i {
            format!("{}-{}", frames[i], frames[j])
        } else {
            frames[i].to_string()
        });
        shown = j + 1;
        i = j + 1;
    }
    let mut s = parts.join(", ");
    if shown < frames.len() {
        s.push_str(&format!(" and {} more", frames.len() - shown));
    }
    s
}

/// Prints a tool's warnings on stderr (module doc), unless `--quiet`.
pub fn print_tool_warnings(d: &Diagnostics, g: Global) {
    if g.quiet {
        return;
    }
    for l in warning_lines(d, g.verbose) {
        eprintln!("{}", talus_text::printable(&l));
    }
}

/// A dry run: prints the plan (text, or the JSON summary) and returns.
pub fn print_dry_run(summary: &mut Summary, g: Global) {
    if g.json {
        summary.print(g);
    } else {
        for l in summary.files.text().lines() {
            println!("{}", talus_text::printable(l));
        }
        println!("(dry run: nothing was computed or written)");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_shown_as_ranges() {
        assert_eq!(ranges(&[3, 4, 5, 7, 9, 10]), "3-5, 7, 9-10");
        let many: Vec<usize> = (0..20).map(|k| 3 * k).collect();
        assert_eq!(ranges(&many), "0, 3, 6, 9, 12, 15 and 14 more");
    }

    #[test]
    fn a_repeated_warning_is_one_line_with_its_count() {
        let mut d = Diagnostics::default();
        for f in 0..4995 {
            d.warn(
                WarningCode::MarkerMissing,
                Some("RASI"),
                Some(f),
                "marker RASI is missing",
            );
        }
        let lines = warning_lines(&d, false);
        assert_eq!(
            lines,
            ["warning[marker_missing]: marker RASI is missing (x4995, frames 0-4994)"]
        );
        assert_eq!(warning_lines(&d, true).len(), 4995);
    }
}
