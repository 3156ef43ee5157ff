//! A short summary of a data file, for `talus info` (text via `Display`, JSON via serde).

use crate::{IoError, read_c3d, read_sto, read_trc};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::Path;

/// Kind of data file, detected from the extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DataKind {
    /// `.c3d`
    C3d,
    /// `.trc`
    Trc,
    /// `.sto`
    Sto,
    /// `.mot`
    Mot,
}

impl DataKind {
    /// Kind from a path's extension (case-insensitive), `None` if not a known data file.
    pub fn from_path(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "c3d" => Some(DataKind::C3d),
            "trc" => Some(DataKind::Trc),
            "sto" => Some(DataKind::Sto),
            "mot" => Some(DataKind::Mot),
            _ => None,
        }
    }
}

/// Summary of one force platform.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ForcePlateInfo {
    /// `FORCE_PLATFORM:TYPE`.
    pub plate_type: i32,
    /// Surface corners in the lab frame, metres.
    pub corners: [[f64; 3]; 4],
    /// Centre of the surface (mean of the corners), metres.
    pub center: [f64; 3],
    /// 1-based analog channel numbers.
    pub channels: Vec<usize>,
}

/// Summary of a `.c3d`, `.trc`, `.sto` or `.mot` file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DataFileInfo {
    /// Path as given.
    pub path: String,
    /// File kind.
    pub kind: DataKind,
    /// Marker labels (c3d, trc) or data-column labels without time (sto, mot).
    pub labels: Vec<String>,
    /// Analog channel labels (c3d only; empty otherwise).
    pub analog_labels: Vec<String>,
    /// Frame rate in Hz: the file's rate (c3d, trc) or the mean rate of the time column
    /// (`(n − 1) / (t_last − t_first)`, sto/mot); `None` if unknown.
    pub rate: Option<f64>,
    /// Analog rate in Hz (c3d only).
    pub analog_rate: Option<f64>,
    /// Number of frames (rows).
    pub frames: usize,
    /// First and last time in seconds (c3d: first stored frame at 0), `None` if no frames.
    pub time_range: Option<(f64, f64)>,
    /// Length unit the file stores positions in (c3d, trc); for sto/mot `degrees`/`radians`
    /// from `inDegrees`, or `None`.
    pub units: Option<String>,
    /// Force platforms (c3d only).
    pub force_plates: Vec<ForcePlateInfo>,
    /// Warnings the reader produced.
    pub warnings: Vec<String>,
}

/// Reads `path` with the reader chosen by its extension and summarises it.
///
/// # Errors
/// [`IoError::Format`] for an unknown extension; any error of the chosen reader.
pub fn data_file_info(path: impl AsRef<Path>) -> Result<DataFileInfo, IoError> {
    let path = path.as_ref();
    let p = path.display().to_string();
    let kind = DataKind::from_path(path).ok_or_else(|| {
        IoError::format(
            &p,
            "unknown data file extension, expected .c3d, .trc, .sto or .mot",
        )
    })?;
    Ok(match kind {
        DataKind::C3d => {
            let c = read_c3d(path)?;
            let n = c.points.nframes;
            DataFileInfo {
                path: p,
                kind,
                labels: c.points.labels.clone(),
                analog_labels: c.analog.labels.clone(),
                rate: Some(c.points.rate),
                analog_rate: (!c.analog.labels.is_empty()).then_some(c.analog.rate),
                frames: n,
                time_range: (n > 0).then(|| (0.0, c.points.time(n - 1))),
                units: Some(c.points.units_original.clone()),
                force_plates: c
                    .force_plates
                    .iter()
                    .map(|f| ForcePlateInfo {
                        plate_type: f.plate_type,
                        corners: f.corners,
                        center: f.center,
                        channels: f.channels.clone(),
                    })
                    .collect(),
                warnings: c.warnings,
            }
        }
        DataKind::Trc => {
            let t = read_trc(path)?;
            DataFileInfo {
                path: p,
                kind,
                labels: t.marker_names.clone(),
                analog_labels: Vec::new(),
                rate: Some(t.data_rate),
                analog_rate: None,
                frames: t.nframes(),
                time_range: range(&t.time),
                units: Some(t.units_original.clone()),
                force_plates: Vec::new(),
                warnings: t.warnings,
            }
        }
        DataKind::Sto | DataKind::Mot => {
            let t = read_sto(path)?;
            let n = t.nrows();
            let rate = match range(&t.time) {
                Some((a, b)) if n > 1 && b > a => Some((n - 1) as f64 / (b - a)),
                _ => None,
            };
            DataFileInfo {
                path: p,
                kind,
                labels: t.labels.clone(),
                analog_labels: Vec::new(),
                rate,
                analog_rate: None,
                frames: n,
                time_range: range(&t.time),
                units: t
                    .meta
                    .in_degrees
                    .map(|d| if d { "degrees" } else { "radians" }.to_string()),
                force_plates: Vec::new(),
                warnings: t.meta.warnings,
            }
        }
    })
}

fn range(t: &[f64]) -> Option<(f64, f64)> {
    Some((*t.first()?, *t.last()?))
}

impl fmt::Display for DataFileInfo {
    /// Multi-line human-readable summary.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "file:    {}", self.path)?;
        writeln!(f, "kind:    {:?}", self.kind)?;
        writeln!(f, "frames:  {}", self.frames)?;
        if let Some(r) = self.rate {
            writeln!(f, "rate:    {r} Hz")?;
        }
        if let Some((a, b)) = self.time_range {
            writeln!(f, "time:    {a} .. {b} s")?;
        }
        if let Some(u) = &self.units {
            writeln!(f, "units:   {u}")?;
        }
        writeln!(
            f,
            "labels ({}): {}",
            self.labels.len(),
            self.labels.join(", ")
        )?;
        if !self.analog_labels.is_empty() {
            writeln!(
                f,
                "analog ({} at {} Hz): {}",
                self.analog_labels.len(),
                self.analog_rate.unwrap_or(f64::NAN),
                self.analog_labels.join(", ")
            )?;
        }
        for (i, p) in self.force_plates.iter().enumerate() {
            writeln!(
                f,
                "force plate {}: type {}, centre ({:.4}, {:.4}, {:.4}) m, channels {:?}",
                i + 1,
                p.plate_type,
                p.center[0],
                p.center[1],
                p.center[2],
                p.channels
            )?;
        }
        for w in &self.warnings {
            writeln!(f, "warning: {w}")?;
        }
        Ok(())
    }
}
