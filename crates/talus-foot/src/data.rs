//! The model definition files in `data/` (embedded at compile time) and their parser.
//!
//! Format: comma-separated, one header line, `#` comment lines, no quoting (fields never
//! contain commas). Paths are `segment:x:y:z` points joined by `|`.

use crate::FootError;
use talus_model::Vec3;

/// One parsed table: its file name, header, and rows with their 1-based line numbers.
#[derive(Debug, Clone)]
pub struct Table {
    /// File name (for messages).
    pub file: &'static str,
    header: Vec<String>,
    /// `(line, fields)` per data row.
    pub rows: Vec<(usize, Vec<String>)>,
}

/// A row of a [`Table`], for typed field access with located errors.
#[derive(Debug, Clone, Copy)]
pub struct Row<'a> {
    table: &'a Table,
    /// 1-based line in the file.
    pub line: usize,
    fields: &'a [String],
}

impl Table {
    /// Parses `text` (the contents of `file`).
    ///
    /// # Errors
    /// [`FootError::Data`] for a missing header or a row whose field count differs from it.
    pub fn parse(file: &'static str, text: &str) -> Result<Table, FootError> {
        let mut header: Option<Vec<String>> = None;
        let mut rows = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let t = raw.trim_end_matches('\r');
            if t.trim().is_empty() || t.starts_with('#') {
                continue;
            }
            let fields: Vec<String> = t.split(',').map(|s| s.trim().to_string()).collect();
            match &header {
                None => header = Some(fields),
                Some(h) => {
                    if fields.len() != h.len() {
                        return Err(FootError::Data {
                            file: file.into(),
                            line,
                            field: String::new(),
                            message: format!("{} fields, the header has {}", fields.len(), h.len()),
                        });
                    }
                    rows.push((line, fields));
                }
            }
        }
        let header = header.ok_or_else(|| FootError::Data {
            file: file.into(),
            line: 0,
            field: String::new(),
            message: "no header line".into(),
        })?;
        Ok(Table { file, header, rows })
    }

    /// The rows, for typed access.
    pub fn iter(&self) -> impl Iterator<Item = Row<'_>> {
        self.rows.iter().map(move |(line, fields)| Row {
            table: self,
            line: *line,
            fields,
        })
    }
}

impl<'a> Row<'a> {
    fn err(&self, field: &str, message: impl Into<String>) -> FootError {
        FootError::Data {
            file: self.table.file.into(),
            line: self.line,
            field: field.into(),
            message: message.into(),
        }
    }
    /// The text of column `name`.
    ///
    /// # Errors
    /// [`FootError::Data`] if the table has no such column.
    pub fn str(&self, name: &str) -> Result<&'a str, FootError> {
        let k = self
            .table
            .header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| self.err(name, "no such column"))?;
        Ok(self.fields[k].as_str())
    }
    /// Column `name` as a finite number.
    ///
    /// # Errors
    /// [`FootError::Data`] if missing or not a finite number.
    pub fn num(&self, name: &str) -> Result<f64, FootError> {
        let s = self.str(name)?;
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(self.err(name, format!("expected a finite number, found '{s}'"))),
        }
    }
    /// Columns `{prefix}_x`, `{prefix}_y`, `{prefix}_z` (or `x`, `y`, `z` for an empty prefix) as a vector.
    ///
    /// # Errors
    /// As [`Row::num`].
    pub fn vec3(&self, prefix: &str) -> Result<Vec3, FootError> {
        let col = |c: &str| {
            if prefix.is_empty() {
                c.to_string()
            } else {
                format!("{prefix}_{c}")
            }
        };
        Ok(Vec3::new(
            self.num(&col("x"))?,
            self.num(&col("y"))?,
            self.num(&col("z"))?,
        ))
    }
    /// Column `name` as a path: `(segment, location)` per point.
    ///
    /// # Errors
    /// [`FootError::Data`] for a malformed point or fewer than two points.
    pub fn path(&self, name: &str) -> Result<Vec<(String, Vec3)>, FootError> {
        let pts = self.points(name)?;
        if pts.len() < 2 {
            return Err(self.err(name, "a path needs at least two points"));
        }
        Ok(pts)
    }

    /// Column `name` as one or more `segment:x:y:z` points separated by `|` (part of a path).
    ///
    /// # Errors
    /// [`FootError::Data`] for a malformed point.
    pub fn points(&self, name: &str) -> Result<Vec<(String, Vec3)>, FootError> {
        let s = self.str(name)?;
        let mut pts = Vec::new();
        for (k, p) in s.split('|').enumerate() {
            let parts: Vec<&str> = p.split(':').collect();
            let bad = || {
                self.err(
                    name,
                    format!("point {} '{p}': expected segment:x:y:z", k + 1),
                )
            };
            if parts.len() != 4 {
                return Err(bad());
            }
            let mut v = [0.0; 3];
            for i in 0..3 {
                v[i] = parts[i + 1]
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(bad)?;
            }
            pts.push((parts[0].to_string(), Vec3::from(v)));
        }
        Ok(pts)
    }
}

/// `data/segments.csv`.
pub const SEGMENTS: &str = include_str!("../data/segments.csv");
/// `data/joints.csv`.
pub const JOINTS: &str = include_str!("../data/joints.csv");
/// `data/ligaments.csv`.
pub const LIGAMENTS: &str = include_str!("../data/ligaments.csv");
/// `data/muscles.csv`.
pub const MUSCLES: &str = include_str!("../data/muscles.csv");
/// `data/markers.csv`.
pub const MARKERS: &str = include_str!("../data/markers.csv");
/// `data/extrinsic_muscles.csv`.
pub const EXTRINSIC: &str = include_str!("../data/extrinsic_muscles.csv");
/// `data/rerouted_paths.csv` (paths rebuilt at the metatarsal heads; issue 12).
pub const REROUTED: &str = include_str!("../data/rerouted_paths.csv");
/// `data/muscle_actions.csv` (expected muscle actions; issue 12).
pub const MUSCLE_ACTIONS: &str = include_str!("../data/muscle_actions.csv");
/// `data/muscle_action_deviations.csv` (documented disagreements with the action table).
pub const ACTION_DEVIATIONS: &str = include_str!("../data/muscle_action_deviations.csv");

/// All definition tables, parsed.
#[derive(Debug, Clone)]
pub struct Definition {
    /// Segments (tibia and the five foot segments).
    pub segments: Table,
    /// Joints, one row per coordinate.
    pub joints: Table,
    /// Ligaments.
    pub ligaments: Table,
    /// Intrinsic muscles.
    pub muscles: Table,
    /// Markers.
    pub markers: Table,
    /// Extrinsic-muscle insertion rules for grafting.
    pub extrinsic: Table,
    /// Paths rebuilt at the metatarsal heads.
    pub rerouted: Table,
}

impl Definition {
    /// Parses the embedded definition files.
    ///
    /// # Errors
    /// [`FootError::Data`] naming the file and line of a malformed row.
    pub fn load() -> Result<Definition, FootError> {
        Ok(Definition {
            segments: Table::parse("segments.csv", SEGMENTS)?,
            joints: Table::parse("joints.csv", JOINTS)?,
            ligaments: Table::parse("ligaments.csv", LIGAMENTS)?,
            muscles: Table::parse("muscles.csv", MUSCLES)?,
            markers: Table::parse("markers.csv", MARKERS)?,
            extrinsic: Table::parse("extrinsic_muscles.csv", EXTRINSIC)?,
            rerouted: Table::parse("rerouted_paths.csv", REROUTED)?,
        })
    }
}
