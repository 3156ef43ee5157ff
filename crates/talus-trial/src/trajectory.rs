//! Generalized coordinates over a trial: q, and where known their speeds and accelerations,
//! with standard deviations when an estimator gives them.

use serde::{Deserialize, Serialize};

use crate::{ShapeError, Table, TrialError, check_labels, check_times};

/// What a coordinate measures, so that writers know which values to show in degrees.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CoordinateUnit {
    /// An angle: rad, rad/s, rad/s^2 inside.
    Radian,
    /// A length: m, m/s, m/s^2.
    Metre,
    /// A dimensionless coordinate (OpenSim's `Coupled` motion type).
    None,
}

/// q, qd, qdd per frame, frame-major (`values[f * ncoords + c]`), in SI units and radians.
///
/// `qd` and `qdd` are present when the producer computed them (a smoother, a spline, the
/// derivatives of a synthetic motion); `*_std` are standard deviations in the same units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    labels: Vec<String>,
    units: Vec<CoordinateUnit>,
    time: Vec<f64>,
    q: Vec<f64>,
    qd: Option<Vec<f64>>,
    qdd: Option<Vec<f64>>,
    q_std: Option<Vec<f64>>,
    qd_std: Option<Vec<f64>>,
    qdd_std: Option<Vec<f64>>,
}

/// Which series of a [`Trajectory`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Series {
    /// Coordinates.
    Q,
    /// Speeds.
    Qd,
    /// Accelerations.
    Qdd,
    /// Standard deviation of q.
    QStd,
    /// Standard deviation of qd.
    QdStd,
    /// Standard deviation of qdd.
    QddStd,
}

impl Trajectory {
    /// Coordinates `labels` (with their units) at `time` (s); `q` frame-major.
    ///
    /// # Errors
    /// [`TrialError::DuplicateLabel`], [`TrialError::Time`], or a [`ShapeError`] when the
    /// lengths do not agree.
    pub fn new(
        labels: Vec<String>,
        units: Vec<CoordinateUnit>,
        time: Vec<f64>,
        q: Vec<f64>,
    ) -> Result<Trajectory, TrialError> {
        check_labels(&labels)?;
        check_times(&time)?;
        if units.len() != labels.len() {
            return Err(ShapeError::Length {
                what: "coordinate units".into(),
                expected: labels.len(),
                found: units.len(),
            }
            .into());
        }
        let t = Trajectory {
            labels,
            units,
            time,
            q: Vec::new(),
            qd: None,
            qdd: None,
            q_std: None,
            qd_std: None,
            qdd_std: None,
        };
        let q = t.checked("q", q)?;
        Ok(Trajectory { q, ..t })
    }

    fn checked(&self, what: &str, v: Vec<f64>) -> Result<Vec<f64>, ShapeError> {
        let n = self.nframes() * self.ncoords();
        if v.len() == n {
            Ok(v)
        } else {
            Err(ShapeError::Length {
                what: format!("{what} (frames x coordinates)"),
                expected: n,
                found: v.len(),
            })
        }
    }

    /// Adds (or replaces) a series other than q.
    ///
    /// # Errors
    /// A [`ShapeError`] when `values` is not frames x coordinates long.
    ///
    /// # Panics
    /// If `series` is [`Series::Q`] (q is given to [`Trajectory::new`]).
    pub fn with(mut self, series: Series, values: Vec<f64>) -> Result<Trajectory, ShapeError> {
        let what = format!("{series:?}");
        let v = Some(self.checked(&what, values)?);
        match series {
            Series::Q => panic!("q is given to Trajectory::new"),
            Series::Qd => self.qd = v,
            Series::Qdd => self.qdd = v,
            Series::QStd => self.q_std = v,
            Series::QdStd => self.qd_std = v,
            Series::QddStd => self.qdd_std = v,
        }
        Ok(self)
    }

    /// Coordinate labels.
    pub fn labels(&self) -> &[String] {
        &self.labels
    }

    /// Unit of each coordinate.
    pub fn units(&self) -> &[CoordinateUnit] {
        &self.units
    }

    /// Frame times (s).
    pub fn time(&self) -> &[f64] {
        &self.time
    }

    /// Number of frames.
    pub fn nframes(&self) -> usize {
        self.time.len()
    }

    /// Number of coordinates.
    pub fn ncoords(&self) -> usize {
        self.labels.len()
    }

    /// A whole series, frame-major; `None` when it was not computed.
    pub fn series(&self, s: Series) -> Option<&[f64]> {
        match s {
            Series::Q => Some(&self.q),
            Series::Qd => self.qd.as_deref(),
            Series::Qdd => self.qdd.as_deref(),
            Series::QStd => self.q_std.as_deref(),
            Series::QdStd => self.qd_std.as_deref(),
            Series::QddStd => self.qdd_std.as_deref(),
        }
    }

    /// The values of series `s` at frame `f`; `None` when the series was not computed.
    ///
    /// # Panics
    /// If `f >= nframes()`.
    #[track_caller]
    pub fn at(&self, s: Series, f: usize) -> Option<&[f64]> {
        let n = self.ncoords();
        self.series(s).map(|v| &v[f * n..(f + 1) * n])
    }

    /// q at frame `f`.
    ///
    /// # Panics
    /// If `f >= nframes()`.
    #[track_caller]
    pub fn q(&self, f: usize) -> &[f64] {
        let n = self.ncoords();
        &self.q[f * n..(f + 1) * n]
    }

    /// Series `s` as a table (`in_degrees` converts angles to degrees and says so in the
    /// header), labelled with the coordinate names; `None` when the series was not computed.
    pub fn table(&self, s: Series, name: &str, in_degrees: bool) -> Option<Table> {
        let v = self.series(s)?;
        let mut t = Table::new(self.labels.clone());
        t.meta.name = name.to_string();
        t.meta.version = Some(1);
        t.meta.in_degrees = Some(in_degrees);
        t.time = self.time.clone();
        t.data = v
            .chunks(self.ncoords().max(1))
            .flat_map(|row| {
                row.iter().zip(&self.units).map(|(x, u)| {
                    if in_degrees && *u == CoordinateUnit::Radian {
                        x.to_degrees()
                    } else {
                        *x
                    }
                })
            })
            .collect();
        if self.ncoords() == 0 {
            t.data.clear();
        }
        Some(t)
    }
}
