//! talus-pressure: plantar-pressure recordings and the ground reaction split over the foot
//! segments (thesis section 3.4.2).
//!
//! * [`Recording`]: one pressure recording (times, a `rows x cols` sensor grid with its pitch,
//!   the unit of the values, the values frame-major) read by [`read`] from RSscan footscan
//!   "Entire Plate Roll Off" ASCII, Tekscan ASCII, Zebris raw exports or talus' own grid format
//!   ([`read::Format`]; the layouts are in that module's doc). Files hold no pitch, unit or
//!   rate (except Tekscan headers and talus' grid): [`PlateSettings`] supplies them.
//! * [`contacts`]: foot contacts, connected regions of loaded sensors in space and time, with
//!   side, partial flag, foot axis, per-frame force and centre of pressure.
//! * [`regions`]: the four segments in contact with the floor (calcaneus, midfoot, forefoot,
//!   toes) from four landmarks, given (`points`) or found in the peak-pressure image
//!   (`footprint`).
//! * [`split`]: the force plate's load divided over the segments in proportion to their
//!   vertical pressure force (the thesis' rule).
//! * [`picture`]: the peak-pressure picture (SVG and PNG) of a contact with landmarks and region borders.
//!
//! The plate frame (NOTATION.md): origin at the outer corner of sensor (0, 0); `x` along the
//! row index, `y` along the column index, `z = x × y` taken as up; sensor `(r, c)` has its
//! centre at `((r + 0.5) dx, (c + 0.5) dy)`. Lengths in metres, forces in newtons.
//!
//! No function of this crate reads a path it was not given or writes a file.

pub mod contacts;
pub mod picture;
pub mod read;
pub mod regions;
pub mod split;
pub mod write;

pub use contacts::{Contact, ContactSettings, Side, find_contacts};
pub use read::{Format, read_file, read_from};
pub use regions::{Landmarks, RegionRule, Segment};
pub use split::{PlateLoad, PlatePose, Registration, SegmentSplit, register, split_contact};

use serde::Serialize;
use std::fmt;

/// The unit of the values of a recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Unit {
    /// Force per sensor, N.
    Newton,
    /// Pressure, N/cm².
    NPerCm2,
    /// Pressure, kPa.
    KPa,
}

impl Unit {
    /// Parses `N`, `N/cm2` (also `N/cm^2`, `N/cm²`) or `kPa` (case-insensitive).
    pub fn parse(s: &str) -> Option<Unit> {
        match s.trim().to_ascii_lowercase().as_str() {
            "n" => Some(Unit::Newton),
            "n/cm2" | "n/cm^2" | "n/cm²" | "ncm2" => Some(Unit::NPerCm2),
            "kpa" => Some(Unit::KPa),
            _ => None,
        }
    }

    /// The name [`Unit::parse`] reads back.
    pub fn name(self) -> &'static str {
        match self {
            Unit::Newton => "N",
            Unit::NPerCm2 => "N/cm2",
            Unit::KPa => "kPa",
        }
    }

    /// Newtons per unit value on one sensor of `area` m².
    pub fn force_factor(self, area: f64) -> f64 {
        match self {
            Unit::Newton => 1.0,
            Unit::NPerCm2 => area * 1e4,
            Unit::KPa => area * 1e3,
        }
    }
}

impl fmt::Display for Unit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// What the user says about the plate (flags or a plate file); a reader takes from it what
/// the file does not hold, and refuses a value that disagrees with the file's.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct PlateSettings {
    /// Sensor pitch along the row index (x) and the column index (y), mm.
    pub pitch_mm: Option<[f64; 2]>,
    /// Unit of the values.
    pub unit: Option<Unit>,
    /// Frame rate, Hz (needed where the file has no times: Zebris; checked against the file's
    /// times elsewhere, 1 % tolerance).
    pub rate_hz: Option<f64>,
}

/// One pressure recording: `times.len()` frames of a `rows x cols` grid.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Recording {
    /// Time of each frame, s, strictly increasing.
    pub times: Vec<f64>,
    /// Sensor rows (the x index).
    pub rows: usize,
    /// Sensor columns (the y index).
    pub cols: usize,
    /// Sensor pitch along x and y, m.
    pub pitch: [f64; 2],
    /// Unit of `values`.
    pub unit: Unit,
    /// Values, frame-major: frame `f`, row `r`, column `c` at `(f * rows + r) * cols + c`.
    pub values: Vec<f64>,
    /// The format it was read from.
    pub format: Format,
}

impl Recording {
    /// Number of frames.
    pub fn nframes(&self) -> usize {
        self.times.len()
    }

    /// Sensors per frame.
    pub fn nsensors(&self) -> usize {
        self.rows * self.cols
    }

    /// The values of frame `f` (row-major).
    pub fn frame(&self, f: usize) -> &[f64] {
        let n = self.nsensors();
        &self.values[f * n..(f + 1) * n]
    }

    /// Area of one sensor, m².
    pub fn sensor_area(&self) -> f64 {
        self.pitch[0] * self.pitch[1]
    }

    /// Newtons per value on one sensor.
    pub fn force_factor(&self) -> f64 {
        self.unit.force_factor(self.sensor_area())
    }

    /// Centre of sensor `(r, c)` in the plate frame, m.
    pub fn sensor_centre(&self, r: usize, c: usize) -> [f64; 2] {
        [
            (r as f64 + 0.5) * self.pitch[0],
            (c as f64 + 0.5) * self.pitch[1],
        ]
    }

    /// The median frame interval's rate, Hz (`None` for fewer than two frames).
    pub fn rate_hz(&self) -> Option<f64> {
        let mut dt: Vec<f64> = self.times.windows(2).map(|w| w[1] - w[0]).collect();
        if dt.is_empty() {
            return None;
        }
        dt.sort_by(f64::total_cmp);
        Some(1.0 / dt[dt.len() / 2])
    }

    /// Total force of frame `f`, N (every sensor, threshold none).
    pub fn total_force(&self, f: usize) -> f64 {
        self.frame(f).iter().sum::<f64>() * self.force_factor()
    }
}

/// An error of this crate; parse errors name file, line and frame.
#[derive(Debug, thiserror::Error)]
pub enum PressureError {
    /// Malformed input at a line (1-based) and, where inside one, a frame (0-based index in
    /// the file's order).
    #[error("{}", parse_message(file, *line, *frame, msg))]
    Parse {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// 0-based frame index (order in the file), if inside a frame.
        frame: Option<usize>,
        /// What is wrong.
        msg: String,
    },
    /// A setting is missing or disagrees with the file.
    #[error("{}: {}", talus_text::printable(file), talus_text::printable(msg))]
    Settings {
        /// The file.
        file: String,
        /// What is wrong.
        msg: String,
    },
    /// The file cannot be read.
    #[error("{}: {source}", talus_text::printable(file))]
    Io {
        /// The file.
        file: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The data do not allow the computation asked for.
    #[error("{}", talus_text::printable(.0))]
    Invalid(String),
}

fn parse_message(file: &str, line: usize, frame: Option<usize>, msg: &str) -> String {
    let frame = frame.map_or(String::new(), |f| format!(", frame {f}"));
    format!(
        "{}, line {line}{frame}: {}",
        talus_text::printable(file),
        talus_text::printable(msg)
    )
}
