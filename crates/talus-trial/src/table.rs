//! The one labelled table of talus: a time column and named data columns, what an OpenSim
//! `.sto`/`.mot` file holds and what every tool's tabular output is. talus-io reads and writes
//! it as `.sto`/`.mot` and CSV.

use crate::ShapeError;
use serde::{Deserialize, Serialize};

/// Header information of a [`Table`], as read from (or to be written to) a `.sto`/`.mot` file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TableMeta {
    /// Name of the table: the first header line of an OpenSim file (or the `name` key of an old
    /// SIMM header when the first line is empty).
    pub name: String,
    /// `version=` value of an OpenSim 4 header (1 for current files); `None` if absent.
    pub version: Option<u32>,
    /// `inDegrees=yes|no`: `Some(true)` when rotational columns are in degrees, `None` if the
    /// file does not say. Values are kept as written; converting is the caller's job.
    pub in_degrees: Option<bool>,
    /// Label of the time column as written in the file (usually `time`).
    pub time_label: String,
    /// Every other header `key=value` (OpenSim 4) or `key value` (SIMM) pair, in file order,
    /// e.g. `("DataType","double")`, `("nRows","151")`, `("datacolumns","24")`.
    pub header: Vec<(String, String)>,
    /// Header lines that are neither the name nor a key/value pair (free text), in order.
    pub comments: Vec<String>,
    /// Non-fatal problems found while reading (e.g. `nRows` disagreeing with the data, a first
    /// column not called `time`).
    pub warnings: Vec<String>,
}

impl TableMeta {
    /// Value of a header key (exact, case-sensitive match on the stored keys), if present.
    pub fn get(&self, key: &str) -> Option<&str> {
        self.header
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

/// A time series: one time column plus `labels.len()` data columns, stored row-major
/// (one row per frame).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Table {
    /// Labels of the data columns (the time column excluded), in file order.
    pub labels: Vec<String>,
    /// Time of each row, in seconds; length `nrows()`.
    pub time: Vec<f64>,
    /// Row-major values, length `nrows() * ncols()`; element (r, c) is `data[r * ncols() + c]`.
    /// Missing values are NaN.
    pub data: Vec<f64>,
    /// Header information.
    pub meta: TableMeta,
}

impl Table {
    /// An empty table (no rows) with the given data-column labels and a time column `time`.
    pub fn new(labels: Vec<String>) -> Self {
        Table {
            labels,
            time: Vec::new(),
            data: Vec::new(),
            meta: TableMeta {
                time_label: "time".to_string(),
                ..TableMeta::default()
            },
        }
    }

    /// Builds a table from column vectors: `columns[c][r]` is the value of column `labels[c]` at
    /// `time[r]`.
    ///
    /// # Errors
    /// [`ShapeError`] if `columns.len() != labels.len()` or a column's length differs from
    /// `time.len()`.
    pub fn from_columns(
        labels: Vec<String>,
        time: Vec<f64>,
        columns: &[Vec<f64>],
    ) -> Result<Self, ShapeError> {
        if columns.len() != labels.len() {
            return Err(ShapeError::Length {
                what: "number of columns".into(),
                expected: labels.len(),
                found: columns.len(),
            });
        }
        for (c, col) in columns.iter().enumerate() {
            if col.len() != time.len() {
                return Err(ShapeError::Length {
                    what: format!("column '{}'", labels[c]),
                    expected: time.len(),
                    found: col.len(),
                });
            }
        }
        let nr = time.len();
        let nc = labels.len();
        let mut data = vec![0.0; nr * nc];
        for (c, col) in columns.iter().enumerate() {
            for (r, v) in col.iter().enumerate() {
                data[r * nc + c] = *v;
            }
        }
        let mut t = Table::new(labels);
        t.time = time;
        t.data = data;
        Ok(t)
    }

    /// Number of rows (frames).
    pub fn nrows(&self) -> usize {
        self.time.len()
    }

    /// Number of data columns (the time column excluded).
    pub fn ncols(&self) -> usize {
        self.labels.len()
    }

    /// Index of the data column called `name` (exact match; the time column is not counted).
    pub fn col_index(&self, name: &str) -> Option<usize> {
        self.labels.iter().position(|l| l == name)
    }

    /// A copy of the column called `name`, one value per row. If no data column has that name
    /// but it equals the time label (`meta.time_label`), the time column is returned.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        match self.col_index(name) {
            Some(c) => {
                let nc = self.ncols();
                Some((0..self.nrows()).map(|r| self.data[r * nc + c]).collect())
            }
            None if name == self.meta.time_label => Some(self.time.clone()),
            None => None,
        }
    }

    /// Every data column, column-major (`columns()[c][r]` is row r of column c), for
    /// algorithms that work column by column.
    ///
    /// # Errors
    /// [`ShapeError`] when `data` does not hold `nrows() * ncols()` values (the fields are
    /// public, so a table can be built inconsistent).
    pub fn columns(&self) -> Result<Vec<Vec<f64>>, ShapeError> {
        let (nr, nc) = (self.nrows(), self.ncols());
        if self.data.len() != nr * nc {
            return Err(ShapeError::Length {
                what: "table data (rows x columns)".into(),
                expected: nr * nc,
                found: self.data.len(),
            });
        }
        Ok((0..nc)
            .map(|c| (0..nr).map(|r| self.data[r * nc + c]).collect())
            .collect())
    }

    /// The data values of row `i` (length `ncols()`, time excluded).
    ///
    /// # Panics
    /// If `i >= nrows()` (like slice indexing).
    pub fn row(&self, i: usize) -> &[f64] {
        let nc = self.ncols();
        &self.data[i * nc..(i + 1) * nc]
    }

    /// Value at row `r`, data column `c`, or `None` when out of range.
    pub fn get(&self, r: usize, c: usize) -> Option<f64> {
        if r < self.nrows() && c < self.ncols() {
            self.data.get(r * self.ncols() + c).copied()
        } else {
            None
        }
    }

    /// Appends a row at time `t` with `values` (length `ncols()`).
    ///
    /// # Errors
    /// [`ShapeError`] if `values.len() != ncols()`.
    pub fn push_row(&mut self, t: f64, values: &[f64]) -> Result<(), ShapeError> {
        if values.len() != self.ncols() {
            return Err(ShapeError::Length {
                what: "row".into(),
                expected: self.ncols(),
                found: values.len(),
            });
        }
        self.time.push(t);
        self.data.extend_from_slice(values);
        Ok(())
    }
}
