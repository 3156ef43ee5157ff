//! # talus-signal
//!
//! Pure numerics on slices of `f64` and on the columns of a [`talus_trial::Table`] (the one
//! table type of talus; OpenSim's `Storage` operations take and return one): OpenSim 4.6's signal processing reproduced to rounding
//! (reflect padding, its third-order IIR low-pass, GCV-spline resampling, Woltring's GCV
//! splines), the coordinate pipeline of OpenSim's `InverseDynamicsTool`, the functions that
//! OpenSim's `ExternalForce` builds from load data, and a standard zero-lag Butterworth
//! low-pass.
//!
//! ## What OpenSim 4.6's `InverseDynamicsTool::run` does to the coordinates
//!
//! Read from opensim-core (`OpenSim/Tools/InverseDynamicsTool.cpp`, `Common/Storage.cpp`,
//! `Common/Signal.cpp`, `Common/GCVSplineSet.cpp`, `Common/GCVSpline.cpp`) and Simbody
//! (`SimTKmath/Geometry`: `SplineFitter.h`, `gcvspl.cpp`). [`opensim_id_coordinate_pipeline`]
//! implements it:
//!
//! 1. The coordinates file is read into a `Storage` (time column + data columns, values as in
//!    the file: degrees if `inDegrees=yes`).
//! 2. If `lowpass_cutoff_frequency_for_coordinates >= 0` (the default -1, or any negative
//!    value, skips steps 2-4 entirely):
//!    * `pad(n / 2)` (integer division; 151 rows -> 75): [`pad_reflect`] on the time column and
//!      on each data column. Padded times are mirrored: `2 t_0 - t_k` in front and
//!      `2 t_{n-1} - t_{n-1-k}` at the back, so the padded table spans
//!      `[2 t_0 - t_{n/2}, 2 t_{n-1} - t_{n-1-n/2}]`.
//! 3. `lowpassIIR(cutoff)` ([`storage_lowpass_iir`]):
//!    * `dtmin` = smallest difference of consecutive (padded) times, `avg` = (last - first) /
//!      (rows - 1). If `avg - dtmin > SimTK::Eps` the data are resampled
//!      ([`storage_resample`]): a quintic GCV spline (error variance 0, i.e. almost
//!      interpolating) per column, evaluated at `t = first; t <= last; t += dtmin` (an
//!      accumulated sum, not `first + k dtmin`).
//!    * Each column is filtered by [`lowpass_iir_opensim`] with `dt = dtmin`: third-order
//!      recursive low-pass run forward and backward (cutoff clamped to `0.49 fs` if at or above
//!      Nyquist).
//! 4. If the file is in degrees, the columns of rotational model coordinates are multiplied by
//!    pi/180 (`SimbodyEngine::convertDegreesToRadians`, after filtering; translational and
//!    unknown columns unchanged).
//! 5. `GCVSplineSet(5, storage)`: a quintic [`GcvSpline`] per column with OpenSim's default
//!    error variance 0 ([`GcvSpline::opensim`]). q, qd, qdd are its value, first and second
//!    derivative (model coordinates absent from the file get their default value: the tool's
//!    business, not this crate's).
//! 6. Output rows: with `first`/`last` the first/last time of the *processed* table,
//!    `start = max(first, time_range[0])`, `end = min(last, time_range[1])` (default range
//!    `(-inf, inf)`, so without a range the padded rows are included). The rows are the
//!    processed table's rows `findIndex(start) ..= findIndex(end)`, where [`find_index`] is the
//!    last row with time `<= t` (0 if none). Their times are the output times.
//!
//! ### Why walk1 gives 157 rows on a 0.016 s grid starting at -0.002 s
//!
//! `subject01_walk1_ik.mot` has 151 rows at the trc's 60 Hz, but with times rounded to 1 ms
//! (0, 0.017, 0.033, 0.05, ...), so the steps alternate between 0.016 and 0.017 s.
//! `pad(75)` mirrors the times to `-1.25 .. 3.75` (301 rows). The steps are not uniform
//! (mean 0.01667 vs min 0.016), so `lowpassIIR` resamples at `dtmin = 0.01599999999999996`
//! (the smallest difference of the padded times, in floating point) on the accumulated grid
//! `-1.25, -1.234, ...` (313 rows, up to 3.742). With `time_range` 0..2.5: `findIndex(0)` is
//! grid row 78, time `-1.25 + 78 * 0.016 = -0.002` (in floating point -0.002000000000000668),
//! and `findIndex(2.5)` is row 234, time 2.494: rows 78..=234, 157 rows from -0.002 to 2.494 s.
//! The ID output therefore starts 2 ms *before* the requested start and ends 6 ms before the
//! requested end. Without filtering (cutoff < 0) the rows are the file's own 151 rows.
//!
//! ## External loads (OpenSim 4.6)
//!
//! `DynamicsTool::createExternalLoads` adds the `ExternalLoads` as they are: 4.6 no longer
//! re-expresses points in the applied bodies and ignores
//! `lowpass_cutoff_frequency_for_load_kinematics`. Each `ExternalForce` takes the force, point
//! and torque columns of the loads file on the file's own times, unfiltered, and makes a
//! [`LoadFunction`] of each: a cubic GCV spline with error variance 0 (4 or more rows), evaluated
//! for its value at the solver's times (extrapolated outside the data as a natural spline).
//!
//! ## Arithmetic
//!
//! All routines follow OpenSim's (and GCVSPL's) order of operations, including the x87
//! long-double product `2 * SimTK_PI * fc` of `Signal::LowpassIIR` (emulated exactly), so that
//! results agree with OpenSim 4.6 to the last bit: the tests compare against OpenSim's own
//! classes (fixtures made by `tools/signal_reference.py`) and find zero difference for the GCV
//! fits (coefficients and derivatives), padding, resampling, the IIR filter, the whole walk1
//! coordinate pipeline (q, qd, qdd, output times) and the GRF functions. The GCV code uses only
//! IEEE-754 `+ - * /`, so it is bit-reproducible anywhere; the filter also calls `tan`.

//!
//! ## Speed
//!
//! Every column of a table shares its time grid, so [`GcvSpline::fit_many`] / [`GcvBasis`]
//! (used by [`storage_resample`], [`opensim_id_coordinate_pipeline`] and
//! [`opensim_external_load_functions`]) build GCVSPL's basis and penalty matrices once, run
//! the columns' searches for `p` in lockstep, factor the band matrix `B + p W` once per
//! distinct `p` (GCVSPL's halving ladder is the same for every column; the next ladder steps
//! are factored ahead in otherwise idle SIMD lanes), batch four factorizations or four
//! triangular solves per call (AVX2 when the CPU has it, detected at run time; no FMA, so the
//! arithmetic is unchanged) and spread the columns over rayon's threads ([`Execution`]).
//! Each lane performs exactly the one-column operations in GCVSPL's order, so the results are
//! bit-identical to the one-column fit whatever the batching, the instruction set or the
//! number of threads (unit tests compare against a test-only transcription of the original
//! code in every mode). OpenSim's error variance 0 does not short-circuit the search: `p`
//! halves about 35-50 times until the residual, by then rounding noise, stops decreasing,
//! and a golden-section search on that noise follows, so its path depends on the last bits of
//! every residual and cannot be predicted without doing the solves.

mod butter;
mod error;
mod gcv;
#[cfg(test)]
mod gcv_reference;
mod opensim;

pub use butter::butterworth_filtfilt;
pub use error::{Result, SignalError};
pub use gcv::{Execution, FitStatistics, GcvBasis, GcvSpline, SmoothingCriterion};
pub use opensim::{
    DEGREES_TO_RADIANS, IdCoordinateOptions, IdCoordinates, LoadFunction, MAX_RESAMPLE_SIZE,
    SIMTK_EPS, SplineFit, find_index, lowpass_iir_opensim, min_time_step,
    opensim_external_load_functions, opensim_external_load_functions_with,
    opensim_id_coordinate_pipeline, pad_reflect, storage_lowpass_iir, storage_lowpass_iir_with,
    storage_pad, storage_resample, storage_resample_with,
};
