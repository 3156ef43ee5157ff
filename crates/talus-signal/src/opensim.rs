//! OpenSim 4.6's `Storage` / `Signal` processing, reproduced to rounding.
//!
//! Every function here names the OpenSim routine it reproduces. Columns are slices of samples
//! sharing one time column; all arithmetic follows OpenSim's operation order.

use talus_trial::Table;

use crate::error::{Result, SignalError, check_finite, check_increasing};
use crate::gcv::{GcvSpline, SmoothingCriterion, validate_column_fit};

/// `SimTK::Eps`, the machine epsilon OpenSim compares time steps with.
pub const SIMTK_EPS: f64 = f64::EPSILON;

/// `Storage::MAX_RESAMPLE_SIZE`: resampling never makes more than this many intervals.
pub const MAX_RESAMPLE_SIZE: usize = 100_000;

/// `SimTK_DEGREE_TO_RADIAN` as OpenSim applies it (`multiplyColumn(i, double)` receives the
/// long-double constant rounded to double, which is `pi/180` in f64).
pub const DEGREES_TO_RADIANS: f64 = std::f64::consts::PI / 180.0;

/// 64-bit significand of the x87 long double nearest to pi (`SimTK_PI` is a long-double
/// literal): pi_ld = PI_LD_SIGNIFICAND * 2^-62.
const PI_LD_SIGNIFICAND: u64 = 0xc90f_daa2_2168_c235;

/// Reflect-and-negate padding exactly as `Signal::Pad(int, Array<double>&)` (used by
/// `Storage::pad` on the time column and on every data column).
///
/// With `s` the signal (length `n`) and `p = pad`: the result has `n + 2p` samples,
/// `out[i] = 2 s[0] - s[p - i]` for `i < p`, then `s`, then
/// `out[p + n + i] = 2 s[n-1] - s[n - 2 - i]` for `i < p`. This keeps value and slope at both
/// ends (odd extension). Applied to times it mirrors them about the first and last time, so the
/// padded rows have times `2 t_0 - t_{p-i}` and `2 t_{n-1} - t_{n-2-i}`.
/// When `pad >= n`, OpenSim pads repeatedly by `n - 1` (then by what is still missing, at most
/// `size - 1` each time) until `n + 2 pad` samples exist; this is reproduced.
///
/// Errors: [`SignalError::TooFewSamples`] when `pad > 0` and `n < 2` (OpenSim loops forever).
pub fn pad_reflect(signal: &[f64], pad: usize) -> Result<Vec<f64>> {
    if pad == 0 {
        return Ok(signal.to_vec());
    }
    let n = signal.len();
    if n < 2 {
        return Err(SignalError::TooFewSamples {
            what: "pad_reflect",
            needed: 2,
            found: n,
        });
    }
    if pad < n {
        return Ok(pad_once(signal, pad));
    }
    let target = n + 2 * pad;
    let mut s = signal.to_vec();
    let mut step = n - 1;
    while s.len() < target {
        s = pad_once(&s, step);
        let size = s.len();
        step = (target - size) / 2;
        if step >= size {
            step = size - 1;
        }
        if step == 0 && s.len() < target {
            // Cannot happen for target - size even (it always is); guard against a stall.
            break;
        }
    }
    Ok(s)
}

fn pad_once(s: &[f64], pad: usize) -> Vec<f64> {
    let n = s.len();
    let mut out = Vec::with_capacity(n + 2 * pad);
    for i in 0..pad {
        out.push(2.0 * s[0] - s[pad - i]);
    }
    out.extend_from_slice(s);
    for i in 0..pad {
        out.push(2.0 * s[n - 1] - s[n - 2 - i]);
    }
    out
}

/// `Storage::getMinTimeStep`: the smallest difference between consecutive times
/// (`+inf` for fewer than two samples).
pub fn min_time_step(time: &[f64]) -> f64 {
    let mut dtmin = f64::INFINITY;
    for w in time.windows(2) {
        let dt = w[1] - w[0];
        if dt < dtmin {
            dtmin = dt;
        }
    }
    dtmin
}

/// `Storage::findIndex(double t)`: index of the last row whose time is `<= t`, or 0 if `t` is
/// before the first row. `None` for an empty time column.
pub fn find_index(time: &[f64], t: f64) -> Option<usize> {
    if time.is_empty() {
        return None;
    }
    let i = time.iter().position(|&ti| t < ti).unwrap_or(time.len());
    Some(i.saturating_sub(1))
}

/// `2 * SimTK_PI * fc` as OpenSim computes it: in x87 long double (64-bit significand), then
/// rounded to double on assignment. Emulated exactly with integer arithmetic.
fn two_pi_long_double(fc: f64) -> f64 {
    if fc == 0.0 || !fc.is_finite() {
        return 2.0 * std::f64::consts::PI * fc;
    }
    let bits = fc.abs().to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i32;
    let frac = bits & ((1u64 << 52) - 1);
    let (mant, exp) = if biased == 0 {
        (frac, -1074)
    } else {
        (frac | (1u64 << 52), biased - 1075)
    };
    let product = u128::from(PI_LD_SIGNIFICAND) * u128::from(mant);
    let (p64, s1) = round_to_bits(product, 64);
    let (p53, s2) = round_to_bits(p64, 53);
    // 2 * pi_ld * fc = product * 2^(exp - 61)
    let magnitude = (p53 as f64) * 2f64.powi(exp + s1 + s2 - 61);
    if fc < 0.0 { -magnitude } else { magnitude }
}

/// Rounds `v` to `bits` significant bits (nearest, ties to even); returns the rounded
/// significand and the binary exponent shift applied.
fn round_to_bits(v: u128, bits: u32) -> (u128, i32) {
    let len = 128 - v.leading_zeros();
    if len <= bits {
        return (v, 0);
    }
    let shift = len - bits;
    let q = v >> shift;
    let rem = v & ((1u128 << shift) - 1);
    let half = 1u128 << (shift - 1);
    let q = if rem > half || (rem == half && q & 1 == 1) {
        q + 1
    } else {
        q
    };
    (q, shift as i32)
}

/// Coefficients `(a, b)` of OpenSim's third-order low-pass (`Signal::LowpassIIR`): a bilinear
/// transform with pre-warped cutoff `wa = tan(pi fc dt)`. `b[0] = 1`.
fn iir_coefficients(dt: f64, fc: f64) -> ([f64; 4], [f64; 4]) {
    let wc = two_pi_long_double(fc);
    let wa = (wc * dt / 2.0).tan();
    let wa2 = wa * wa;
    let wa3 = wa * wa * wa;
    let denom = (wa + 1.0) * (wa * wa + wa + 1.0);
    let a = [
        wa3 / denom,
        3.0 * wa3 / denom,
        3.0 * wa3 / denom,
        wa3 / denom,
    ];
    let b = [
        1.0,
        (3.0 * wa3 + 2.0 * wa2 - 2.0 * wa - 3.0) / denom,
        (3.0 * wa3 - 2.0 * wa2 - 2.0 * wa + 3.0) / denom,
        (wa - 1.0) * (wa2 - wa + 1.0) / denom,
    ];
    (a, b)
}

fn iir_pass(a: &[f64; 4], b: &[f64; 4], s: &[f64]) -> Vec<f64> {
    let mut f = s.to_vec();
    for i in 3..s.len() {
        f[i] = a[0] * s[i] + a[1] * s[i - 1] + a[2] * s[i - 2] + a[3] * s[i - 3]
            - b[1] * f[i - 1]
            - b[2] * f[i - 2]
            - b[3] * f[i - 3];
    }
    f
}

/// `Signal::LowpassIIR`: OpenSim's zero-lag low-pass of a uniformly sampled signal.
///
/// * `signal`: samples (any unit), at least 4.
/// * `dt`: sample interval in s (> 0).
/// * `cutoff_hz`: cutoff in Hz; if `>= 0.5 / dt` it is replaced by `0.49 / dt` (as OpenSim does,
///   with a warning there).
///
/// A third-order Butterworth-type recursive filter (bilinear transform, pre-warped) is run
/// forward, then on the reversed result, and the output reversed back. Each pass starts by
/// copying the first three input samples to the output unchanged (no initial-condition
/// matching): this is OpenSim's initialisation, which is why it pads before filtering.
///
/// Errors: [`SignalError::TooFewSamples`] (< 4 samples), [`SignalError::InvalidParameter`]
/// (`dt` not positive and finite, `cutoff_hz` negative or not finite).
pub fn lowpass_iir_opensim(signal: &[f64], dt: f64, cutoff_hz: f64) -> Result<Vec<f64>> {
    if signal.len() < 4 {
        return Err(SignalError::TooFewSamples {
            what: "lowpass_iir_opensim",
            needed: 4,
            found: signal.len(),
        });
    }
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(SignalError::InvalidParameter {
            name: "dt",
            value: dt,
            expected: "a positive, finite sample interval in s",
        });
    }
    if !(cutoff_hz >= 0.0 && cutoff_hz.is_finite()) {
        return Err(SignalError::InvalidParameter {
            name: "cutoff_hz",
            value: cutoff_hz,
            expected: "a non-negative, finite frequency in Hz",
        });
    }
    let fs = 1.0 / dt;
    let fc = if cutoff_hz >= 0.5 * fs {
        0.49 * fs
    } else {
        cutoff_hz
    };
    let (a, b) = iir_coefficients(dt, fc);
    let mut forward = iir_pass(&a, &b, signal);
    forward.reverse();
    let mut backward = iir_pass(&a, &b, &forward);
    backward.reverse();
    Ok(backward)
}

/// The columns of `table` (time, data columns), checked: every column one value per time.
fn table_columns(table: &Table) -> Result<Vec<Vec<f64>>> {
    table.columns().map_err(|e| match e {
        talus_trial::ShapeError::Length {
            what,
            expected,
            found,
        } => SignalError::LengthMismatch {
            what,
            expected,
            found,
        },
    })
}

/// A table with the data columns `columns` (`columns[c][row]`) at `time`, labelled `labels`.
fn table_of(labels: &[String], time: Vec<f64>, columns: &[Vec<f64>]) -> Result<Table> {
    Table::from_columns(labels.to_vec(), time, columns).map_err(|e| match e {
        talus_trial::ShapeError::Length {
            what,
            expected,
            found,
        } => SignalError::LengthMismatch {
            what,
            expected,
            found,
        },
    })
}

/// `Storage::pad(pad)`: [`pad_reflect`] of the time column and of every data column of
/// `table` (labels kept).
///
/// Errors: as [`pad_reflect`]; [`SignalError::LengthMismatch`] for a table whose data do not
/// fill its rows.
pub fn storage_pad(table: &Table, pad: usize) -> Result<Table> {
    let (time, columns) = pad_columns(&table.time, &table_columns(table)?, pad)?;
    table_of(&table.labels, time, &columns)
}

fn pad_columns(
    time: &[f64],
    columns: &[Vec<f64>],
    pad: usize,
) -> Result<(Vec<f64>, Vec<Vec<f64>>)> {
    Ok((
        pad_reflect(time, pad)?,
        columns
            .iter()
            .map(|c| pad_reflect(c, pad))
            .collect::<Result<_>>()?,
    ))
}

/// `Storage::resample(dt, degree)`: fits an OpenSim GCV spline of `degree` (error variance
/// 0) to every column of `table` and evaluates it on the grid
/// `t = t_0; while t <= t_last { t += dt }` (the accumulated sum, as
/// `GCVSplineSet::constructStorage` steps). If the range would need more than
/// [`MAX_RESAMPLE_SIZE`] steps, `dt = (t_last - t_0) / MAX_RESAMPLE_SIZE`. Returns the
/// resampled table (labels kept) and the `dt` used.
///
/// Errors: as [`GcvSpline::opensim`]; [`SignalError::InvalidParameter`] for `dt <= 0`;
/// [`SignalError::LengthMismatch`] for a table whose data do not fill its rows.
pub fn storage_resample(table: &Table, dt: f64, degree: usize) -> Result<(Table, f64)> {
    storage_resample_with(table, dt, degree, SplineFit::OpenSimSearch)
}

/// [`storage_resample`] with the splines computed as `fit` says.
///
/// Errors: as [`storage_resample`].
pub fn storage_resample_with(
    table: &Table,
    dt: f64,
    degree: usize,
    fit: SplineFit,
) -> Result<(Table, f64)> {
    let (time, columns, dt) =
        resample_columns(&table.time, &table_columns(table)?, dt, degree, fit)?;
    Ok((table_of(&table.labels, time, &columns)?, dt))
}

/// Time, data columns and time step of a resampled table.
type Resampled = (Vec<f64>, Vec<Vec<f64>>, f64);

/// Time, data columns, time step and whether it was resampled, of a filtered table.
type Filtered = (Vec<f64>, Vec<Vec<f64>>, f64, bool);

fn resample_columns(
    time: &[f64],
    columns: &[Vec<f64>],
    dt: f64,
    degree: usize,
    fit: SplineFit,
) -> Result<Resampled> {
    if time.len() <= 1 {
        return Ok((time.to_vec(), columns.to_vec(), dt));
    }
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(SignalError::InvalidParameter {
            name: "dt",
            value: dt,
            expected: "a positive, finite time step in s",
        });
    }
    let first = time[0];
    let last = time[time.len() - 1];
    let mut dt = dt;
    if (last - first) / dt > MAX_RESAMPLE_SIZE as f64 {
        dt = (last - first) / MAX_RESAMPLE_SIZE as f64;
    }
    let splines = GcvSpline::fit_many(time, columns, degree, fit.criterion())?;
    let mut grid = Vec::new();
    let mut x = first;
    while x <= last {
        grid.push(x);
        x += dt;
    }
    let columns = splines
        .iter()
        .map(|s| grid.iter().map(|&t| s.value(t)).collect())
        .collect();
    Ok((grid, columns, dt))
}

/// `Storage::lowpassIIR(cutoff)` on `table`: if the sampling is not uniform
/// (`mean step - min step > SimTK::Eps`), first [`storage_resample`] at the minimum step
/// with degree 5; then [`lowpass_iir_opensim`] of every column with `dt` = that step.
/// Returns the filtered table (labels kept), the `dt` used and whether it was resampled.
///
/// Errors: [`SignalError::TooFewSamples`] (< 4 rows, before or after resampling),
/// [`SignalError::InvalidParameter`] when the minimum step is below `SimTK::Eps` (OpenSim
/// logs "storage cannot be resampled" and leaves the data unfiltered; we refuse instead),
/// and the errors of the steps.
pub fn storage_lowpass_iir(table: &Table, cutoff_hz: f64) -> Result<(Table, f64, bool)> {
    storage_lowpass_iir_with(table, cutoff_hz, SplineFit::OpenSimSearch)
}

/// [`storage_lowpass_iir`] with the resampling splines computed as `fit` says.
///
/// Errors: as [`storage_lowpass_iir`].
pub fn storage_lowpass_iir_with(
    table: &Table,
    cutoff_hz: f64,
    fit: SplineFit,
) -> Result<(Table, f64, bool)> {
    let (time, columns, dt, resampled) =
        lowpass_columns(&table.time, &table_columns(table)?, cutoff_hz, fit)?;
    Ok((table_of(&table.labels, time, &columns)?, dt, resampled))
}

fn lowpass_columns(
    time: &[f64],
    columns: &[Vec<f64>],
    cutoff_hz: f64,
    fit: SplineFit,
) -> Result<Filtered> {
    let n = time.len();
    if n < 4 {
        return Err(SignalError::TooFewSamples {
            what: "Storage::lowpassIIR",
            needed: 4,
            found: n,
        });
    }
    let mut dtmin = min_time_step(time);
    let avg = (time[n - 1] - time[0]) / (n - 1) as f64;
    if dtmin < SIMTK_EPS {
        return Err(SignalError::InvalidParameter {
            name: "minimum time step",
            value: dtmin,
            expected: "at least SimTK::Eps (2.2e-16 s)",
        });
    }
    let resampled = avg - dtmin > SIMTK_EPS;
    let (time, mut columns) = if resampled {
        let (t, c, dt) = resample_columns(time, columns, dtmin, 5, fit)?;
        dtmin = dt;
        (t, c)
    } else {
        (time.to_vec(), columns.to_vec())
    };
    if time.len() < 4 {
        return Err(SignalError::TooFewSamples {
            what: "Storage::lowpassIIR after resampling",
            needed: 4,
            found: time.len(),
        });
    }
    for c in &mut columns {
        *c = lowpass_iir_opensim(c, dtmin, cutoff_hz)?;
    }
    Ok((time, columns, dtmin, resampled))
}

/// Inputs of [`opensim_id_coordinate_pipeline`] besides the data.
#[derive(Debug, Clone, PartialEq)]
pub struct IdCoordinateOptions {
    /// `lowpass_cutoff_frequency_for_coordinates` in Hz. Negative (OpenSim's default -1) means
    /// no padding, no resampling and no filtering.
    pub lowpass_cutoff_hz: f64,
    /// `time_range` of the setup in s (OpenSim's default is `(-inf, inf)`).
    pub time_range: (f64, f64),
    /// Whether the coordinate file says `inDegrees=yes`.
    pub in_degrees: bool,
    /// Per data column: true when the column is a rotational coordinate of the model
    /// (`Coordinate::Rotational`); those are multiplied by pi/180 when `in_degrees`. Columns that
    /// are not model coordinates, or are translational, are false. Length = number of columns.
    pub rotational: Vec<bool>,
    /// How the GCV splines are computed (default: OpenSim's own search, bit-exact).
    pub spline_fit: SplineFit,
}

impl Default for IdCoordinateOptions {
    fn default() -> Self {
        Self {
            lowpass_cutoff_hz: -1.0,
            time_range: (f64::NEG_INFINITY, f64::INFINITY),
            in_degrees: false,
            rotational: Vec::new(),
            spline_fit: SplineFit::OpenSimSearch,
        }
    }
}

/// How the splines that OpenSim fits with GCVSPL at error variance 0 are computed.
///
/// With error variance 0, GCVSPL's search drives the smoothing parameter `p` down to about
/// `1e-15 / el`, so the spline it returns is the natural interpolating spline of the data up
/// to round-off. [`SplineFit::Interpolating`] computes that spline directly (`p = 0`, one band
/// solve instead of the search's 50-100): 30-300 times faster, and equal to OpenSim's spline to
/// about 1e-15 of the data's peak (tests check it on the walk1 coordinates and GRF).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SplineFit {
    /// GCVSPL's mode 3 search with error variance 0, step by step: bit-exact with OpenSim.
    #[default]
    OpenSimSearch,
    /// The interpolating spline (`p = 0`) the search converges to.
    Interpolating,
}

impl SplineFit {
    /// The GCVSPL criterion this choice stands for.
    pub fn criterion(self) -> SmoothingCriterion {
        match self {
            SplineFit::OpenSimSearch => SmoothingCriterion::ErrorVariance(0.0),
            SplineFit::Interpolating => SmoothingCriterion::SmoothingParameter(0.0),
        }
    }
}

/// Output of [`opensim_id_coordinate_pipeline`].
#[derive(Debug, Clone, PartialEq)]
pub struct IdCoordinates {
    /// Output times (s): the rows of the processed table from `findIndex(start)` to
    /// `findIndex(end)`. These are the rows of OpenSim's ID output file.
    pub time: Vec<f64>,
    /// `q[c][r]`: value of column `c` at `time[r]` (rad for converted columns, else file unit).
    pub q: Vec<Vec<f64>>,
    /// First time derivative (unit/s).
    pub qd: Vec<Vec<f64>>,
    /// Second time derivative (unit/s^2).
    pub qdd: Vec<Vec<f64>>,
    /// The quintic splines of each column (knots = `processed.time`), for evaluation at other
    /// times (e.g. speeds for joint reaction reporting).
    pub splines: Vec<GcvSpline>,
    /// The table the splines were fitted to (padded, resampled, filtered, in radians),
    /// labelled as the input.
    pub processed: Table,
    /// Sample interval the filter used (s), `None` without filtering.
    pub filter_dt: Option<f64>,
    /// Whether `Storage::lowpassIIR` resampled (non-uniform input times).
    pub resampled: bool,
    /// Index in `processed` of the first output row.
    pub start_index: usize,
}

/// The coordinate processing of OpenSim 4.6's `InverseDynamicsTool::run`, step by step:
///
/// 1. If `lowpass_cutoff_hz >= 0`: `pad(n / 2)` ([`storage_pad`], integer division), then
///    `lowpassIIR(cutoff)` ([`storage_lowpass_iir`]: resample at the smallest time step with
///    quintic GCV splines if the padded times are not uniform, then [`lowpass_iir_opensim`]).
/// 2. If `in_degrees`: multiply the rotational columns by pi/180 (after filtering).
/// 3. `GCVSplineSet(5, storage)`: a quintic [`GcvSpline::opensim`] (error variance 0) per column.
/// 4. Rows: `start = max(first time, time_range.0)`, `end = min(last time, time_range.1)`;
///    output rows are `findIndex(start) ..= findIndex(end)` of the processed table
///    ([`find_index`]: last row at or before the time), so the first row can lie before
///    `time_range.0`.
/// 5. q, qd, qdd = spline value, first and second derivative at those row times.
///
/// * `table`: the coordinate file's time column (s, strictly increasing) and data columns
///   (values as in the file).
///
/// Errors: [`SignalError::LengthMismatch`] (data that do not fill the table's rows, or
/// `rotational` of the wrong length),
/// [`SignalError::NotIncreasing`], [`SignalError::NonFinite`], [`SignalError::TooFewSamples`]
/// (fewer than 6 rows), [`SignalError::EmptyTimeRange`] (`time_range.0 > time_range.1` beyond
/// the data), and the errors of the steps.
pub fn opensim_id_coordinate_pipeline(
    table: &Table,
    options: &IdCoordinateOptions,
) -> Result<IdCoordinates> {
    let columns = table_columns(table)?;
    if options.rotational.len() != columns.len() {
        return Err(SignalError::LengthMismatch {
            what: "IdCoordinateOptions::rotational".into(),
            expected: columns.len(),
            found: options.rotational.len(),
        });
    }
    check_finite("time", &table.time)?;
    check_increasing("coordinate time column", &table.time)?;
    for (c, col) in columns.iter().enumerate() {
        check_finite(&format!("column {c}"), col)?;
    }
    let (time, mut columns, filter_dt, resampled) = if options.lowpass_cutoff_hz >= 0.0 {
        let (time, padded) = pad_columns(&table.time, &columns, table.nrows() / 2)?;
        let (t, c, dt, r) = lowpass_columns(
            &time,
            &padded,
            options.lowpass_cutoff_hz,
            options.spline_fit,
        )?;
        (t, c, Some(dt), r)
    } else {
        (table.time.clone(), columns, None, false)
    };
    if options.in_degrees {
        for (col, &rot) in columns.iter_mut().zip(&options.rotational) {
            if rot {
                for v in col.iter_mut() {
                    *v *= DEGREES_TO_RADIANS;
                }
            }
        }
    }
    let splines = GcvSpline::fit_many(&time, &columns, 5, options.spline_fit.criterion())?;
    if time.len() < 6 {
        return Err(SignalError::TooFewSamples {
            what: "InverseDynamicsTool coordinates",
            needed: 6,
            found: time.len(),
        });
    }
    let first = time[0];
    let last = time[time.len() - 1];
    let start = if first > options.time_range.0 {
        first
    } else {
        options.time_range.0
    };
    let end = if last < options.time_range.1 {
        last
    } else {
        options.time_range.1
    };
    let empty = || SignalError::EmptyTimeRange {
        start: options.time_range.0,
        end: options.time_range.1,
        first,
        last,
    };
    let i0 = find_index(&time, start).ok_or_else(empty)?;
    let i1 = find_index(&time, end).ok_or_else(empty)?;
    if i1 < i0 {
        return Err(empty());
    }
    let out_time = time[i0..=i1].to_vec();
    let eval = |order: usize| -> Vec<Vec<f64>> {
        splines
            .iter()
            .map(|s| out_time.iter().map(|&t| s.derivative(order, t)).collect())
            .collect()
    };
    Ok(IdCoordinates {
        q: eval(0),
        qd: eval(1),
        qdd: eval(2),
        time: out_time,
        splines,
        processed: table_of(&table.labels, time, &columns)?,
        filter_dt,
        resampled,
        start_index: i0,
    })
}

/// A function of time built by OpenSim's `ExternalForce` from one data column of the loads
/// file (force, point or torque component).
#[derive(Debug, Clone, PartialEq)]
pub enum LoadFunction {
    /// One row: `Constant`.
    Constant(f64),
    /// Two or three rows: `PiecewiseLinearFunction` (linear extrapolation outside).
    PiecewiseLinear {
        /// Times (s).
        x: Vec<f64>,
        /// Values.
        y: Vec<f64>,
        /// Slope of each segment (the last repeats the one before).
        slopes: Vec<f64>,
    },
    /// Four or more rows: `GCVSpline(3, ...)` with error variance 0.
    Spline(GcvSpline),
}

impl LoadFunction {
    /// Builds the function exactly as `ExternalForce::extendConnectToModel` does for a column:
    /// `n == 1` constant, `n == 2 | 3` piecewise linear, else a cubic [`GcvSpline::opensim`].
    /// No filtering or resampling is applied to loads in OpenSim 4.6 (the ExternalLoads
    /// property `lowpass_cutoff_frequency_for_load_kinematics` is read and ignored).
    ///
    /// * `time`: times in s (strictly increasing), `values`: one column, same length.
    ///
    /// Errors: [`SignalError::TooFewSamples`] (empty), [`SignalError::LengthMismatch`], and
    /// the errors of [`GcvSpline::opensim`].
    pub fn opensim(time: &[f64], values: &[f64]) -> Result<Self> {
        Self::check(time, values)?;
        match time.len() {
            0 => Err(SignalError::TooFewSamples {
                what: "ExternalForce function",
                needed: 1,
                found: 0,
            }),
            1 => Ok(Self::Constant(values[0])),
            2 | 3 => {
                let n = time.len();
                let mut slopes: Vec<f64> = (0..n - 1)
                    .map(|i| (values[i + 1] - values[i]) / (time[i + 1] - time[i]).max(1e-7))
                    .collect();
                slopes.push(slopes[n - 2]);
                Ok(Self::PiecewiseLinear {
                    x: time.to_vec(),
                    y: values.to_vec(),
                    slopes,
                })
            }
            _ => Ok(Self::Spline(GcvSpline::opensim(time, values, 3)?)),
        }
    }

    /// The input checks of [`LoadFunction::opensim`] before any fit.
    fn check(time: &[f64], values: &[f64]) -> Result<()> {
        if values.len() != time.len() {
            return Err(SignalError::LengthMismatch {
                what: "load column".into(),
                expected: time.len(),
                found: values.len(),
            });
        }
        check_finite("load time", time)?;
        check_finite("load column", values)
    }

    /// Value at time `t` (s), as `Function::calcValue`.
    pub fn value(&self, t: f64) -> f64 {
        match self {
            Self::Constant(c) => *c,
            Self::Spline(s) => s.value(t),
            Self::PiecewiseLinear { x, y, slopes } => {
                let n = x.len();
                if t < x[0] {
                    return y[0] + (t - x[0]) * slopes[0];
                }
                if t > x[n - 1] {
                    return y[n - 1] + (t - x[n - 1]) * slopes[n - 1];
                }
                const ROUNDOFF: f64 = 0.0000000000002;
                if (t - x[0]).abs() <= ROUNDOFF {
                    return y[0];
                }
                if (t - x[n - 1]).abs() <= ROUNDOFF {
                    return y[n - 1];
                }
                let k = (x.partition_point(|&xi| xi <= t).max(1) - 1).min(n - 2);
                y[k] + (t - x[k]) * slopes[k]
            }
        }
    }
}

/// [`LoadFunction::opensim`] for every column of a loads table (e.g. all 18 columns of a GRF
/// `.mot`). Errors: as [`LoadFunction::opensim`], the first failing column.
///
/// With 4 or more rows the cubic splines of all columns are fitted together
/// ([`GcvSpline::fit_many`]: shared basis and factorizations, rayon threads); the functions are
/// bit-identical to calling [`LoadFunction::opensim`] column by column.
pub fn opensim_external_load_functions<C: AsRef<[f64]>>(
    time: &[f64],
    columns: &[C],
) -> Result<Vec<LoadFunction>> {
    opensim_external_load_functions_with(time, columns, SplineFit::OpenSimSearch)
}

/// [`opensim_external_load_functions`] with the cubic splines computed as `fit` says.
pub fn opensim_external_load_functions_with<C: AsRef<[f64]>>(
    time: &[f64],
    columns: &[C],
    fit: SplineFit,
) -> Result<Vec<LoadFunction>> {
    if time.len() < 4 || columns.is_empty() {
        return columns
            .iter()
            .map(|c| LoadFunction::opensim(time, c.as_ref()))
            .collect();
    }
    // The checks of LoadFunction::opensim and GcvSpline::fit, column by column in their order,
    // so that the first failing column reports the same error as the one-by-one path.
    for c in columns {
        LoadFunction::check(time, c.as_ref())?;
        validate_column_fit(time, c.as_ref(), 3)?;
    }
    let cols: Vec<&[f64]> = columns.iter().map(|c| c.as_ref()).collect();
    Ok(GcvSpline::fit_many(time, &cols, 3, fit.criterion())?
        .into_iter()
        .map(LoadFunction::Spline)
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_double_two_pi_differs_where_x87_does() {
        // Reference values computed with numpy.longdouble (80-bit) on x86-64:
        // float(2 * longdouble(pi) * 13.7) = 86.07963870836033 while 2*pi*13.7 in f64 is
        // 86.07963870836032. Exact equality: the emulation must be bit exact.
        assert_eq!(two_pi_long_double(13.7), 86.07963870836033);
        assert_eq!(2.0 * std::f64::consts::PI * 13.7, 86.07963870836032);
        assert_eq!(two_pi_long_double(6.0), 37.69911184307752);
        assert_eq!(two_pi_long_double(-6.0), -37.69911184307752);
    }

    #[test]
    fn pad_small_example() {
        let s = [1.0, 2.0, 4.0, 7.0];
        let p = pad_reflect(&s, 2).unwrap();
        // 2*1-4, 2*1-2, signal, 2*7-4, 2*7-2 (exact small integers)
        assert_eq!(p, vec![-2.0, 0.0, 1.0, 2.0, 4.0, 7.0, 10.0, 12.0]);
    }

    #[test]
    fn batched_fits_equal_column_by_column_fits() {
        // The many-column paths (shared basis, lockstep searches, threads) against the
        // one-column API. Exact equality: the same IEEE operations in the same order.
        let time: Vec<f64> = (0..120)
            .map(|i| (i as f64 / 60.0 * 1e3).round() / 1e3)
            .collect();
        let cols: Vec<Vec<f64>> = (0..7)
            .map(|c| {
                time.iter()
                    .map(|&t| (t * (1.0 + c as f64)).sin() * 10.0)
                    .collect()
            })
            .collect();
        let loads = opensim_external_load_functions(&time, &cols).unwrap();
        for (c, f) in cols.iter().zip(&loads) {
            assert_eq!(*f, LoadFunction::opensim(&time, c).unwrap());
        }
        let labels: Vec<String> = (0..cols.len()).map(|c| format!("c{c}")).collect();
        let table = Table::from_columns(labels, time.clone(), &cols).unwrap();
        let (resampled, dt) = storage_resample(&table, 0.016, 5).unwrap();
        for (c, col) in cols.iter().zip(&resampled.columns().unwrap()) {
            let s = GcvSpline::opensim(&time, c, 5).unwrap();
            let expected: Vec<f64> = resampled.time.iter().map(|&t| s.value(t)).collect();
            assert_eq!(*col, expected);
        }
        assert_eq!(dt, 0.016);
        // The first bad column's error, as the one-by-one path reports it.
        let mut bad = cols.clone();
        bad[3][5] = f64::INFINITY;
        let e = opensim_external_load_functions(&time, &bad).unwrap_err();
        assert_eq!(
            e.to_string(),
            LoadFunction::opensim(&time, &bad[3])
                .unwrap_err()
                .to_string()
        );
    }

    #[test]
    fn find_index_semantics() {
        let t = [0.0, 1.0, 2.0];
        assert_eq!(find_index(&t, -1.0), Some(0));
        assert_eq!(find_index(&t, 1.0), Some(1));
        assert_eq!(find_index(&t, 1.5), Some(1));
        assert_eq!(find_index(&t, 9.0), Some(2));
        assert_eq!(find_index(&[], 0.0), None);
    }
}
