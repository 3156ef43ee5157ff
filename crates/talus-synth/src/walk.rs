//! A smooth, periodic walking truth for any model: every coordinate a truncated Fourier series
//! over one gait cycle ([`Periodic`]), so that q, qd and qdd are analytic (no finite
//! differences of noisy data), made from a real walking motion ([`GaitCycle::new`]).
//!
//! Where each coordinate's curve comes from ([`CurveSource`], chosen per coordinate by
//! [`CycleSpec::sources`] or by the default rule of [`GaitCycle::new`]):
//! * a column of the reference motion (an IK result of a real walk), fitted by least squares
//!   with [`CycleSpec::harmonics`] harmonics of the cycle's period;
//! * a [`FOOT_CURVES`] stance curve made periodic: the curve's natural spline over stance, then
//!   through swing a quintic from the spline's value and slope at toe-off back to its value
//!   and slope at heel strike with zero curvature at both joins (as the natural spline's ends),
//!   so the cycle is twice continuously differentiable, then fitted like a reference column;
//! * another coordinate's curve, its excursion scaled about a new mean (e.g. arm swing
//!   following the opposite hip);
//! * a constant.
//!
//! Locked coordinates keep their default value, prescribed ones follow their function of time
//! and the dependent coordinate of an enforced coupler follows its function of the independent
//! one (qd and qdd by the chain rule), so the truth is a motion the model can make.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use talus_model::{CubicSpline, Function, Model, MotionType, SplineKind};
use talus_trial::{Table, Trajectory};

use crate::curves::hermite5;
use crate::{FOOT_CURVES, FootCurve, SynthError};

/// A truncated Fourier series of period `period` (s):
/// `x(t) = mean + sum_k (cos[k-1] cos(k w t) + sin[k-1] sin(k w t))`, `w = 2 pi / period`,
/// with its exact first and second time derivatives ([`Periodic::eval`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Periodic {
    /// Period (s, > 0).
    pub period: f64,
    /// Mean value.
    pub mean: f64,
    /// Cosine coefficients of harmonics 1, 2, ...
    pub cos: Vec<f64>,
    /// Sine coefficients of harmonics 1, 2, ... (as many as `cos`).
    pub sin: Vec<f64>,
}

impl Periodic {
    /// The constant `value` (no harmonics).
    pub fn constant(period: f64, value: f64) -> Periodic {
        Periodic {
            period,
            mean: value,
            cos: Vec::new(),
            sin: Vec::new(),
        }
    }

    /// The least-squares fit of `harmonics` harmonics of `period` (s) to `values` at `time`
    /// (s; any times, they are taken modulo the period).
    ///
    /// # Errors
    /// [`SynthError::Settings`] when `period` is not positive and finite, the lengths differ,
    /// a value is not finite, or the samples do not determine the coefficients (fewer than
    /// `2 harmonics + 1` samples, or samples bunched in a part of the cycle: the ratio of the
    /// smallest to the largest singular value of the design matrix below 1e-6).
    pub fn fit(
        time: &[f64],
        values: &[f64],
        period: f64,
        harmonics: usize,
    ) -> Result<Periodic, SynthError> {
        let bad = |m: String| Err(SynthError::Settings(format!("periodic fit: {m}")));
        if !(period.is_finite() && period > 0.0) {
            return bad(format!("period {period} s, must be finite and > 0"));
        }
        if time.len() != values.len() {
            return bad(format!("{} times, {} values", time.len(), values.len()));
        }
        if let Some(v) = time.iter().chain(values).find(|v| !v.is_finite()) {
            return bad(format!("a sample is {v}"));
        }
        let n = 2 * harmonics + 1;
        if time.len() < n {
            return bad(format!(
                "{} samples for {harmonics} harmonics ({n} coefficients)",
                time.len()
            ));
        }
        let w = 2.0 * std::f64::consts::PI / period;
        let a = DMatrix::from_fn(time.len(), n, |r, c| match c {
            0 => 1.0,
            c if c % 2 == 1 => (c.div_ceil(2) as f64 * w * time[r]).cos(),
            c => ((c / 2) as f64 * w * time[r]).sin(),
        });
        let svd = a.svd(true, true);
        let (lo, hi) = svd
            .singular_values
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), &s| {
                (lo.min(s), hi.max(s))
            });
        if lo < 1e-6 * hi {
            return bad(format!(
                "the samples do not determine {harmonics} harmonics (singular values {lo:.3e} to {hi:.3e})"
            ));
        }
        let x = svd
            .solve(&DVector::from_column_slice(values), 0.0)
            .expect("both factors computed");
        Ok(Periodic {
            period,
            mean: x[0],
            cos: (0..harmonics).map(|k| x[1 + 2 * k]).collect(),
            sin: (0..harmonics).map(|k| x[2 + 2 * k]).collect(),
        })
    }

    /// Value, first and second time derivative at `t` (s).
    pub fn eval(&self, t: f64) -> [f64; 3] {
        let w = 2.0 * std::f64::consts::PI / self.period;
        let mut out = [self.mean, 0.0, 0.0];
        for (k, (a, b)) in self.cos.iter().zip(&self.sin).enumerate() {
            let kw = (k + 1) as f64 * w;
            let (s, c) = (kw * t).sin_cos();
            out[0] += a * c + b * s;
            out[1] += kw * (b * c - a * s);
            out[2] -= kw * kw * (a * c + b * s);
        }
        out
    }

    /// The same curve `dt` (s) later: `y(t) = x(t - dt)`.
    pub fn delayed(&self, dt: f64) -> Periodic {
        let w = 2.0 * std::f64::consts::PI / self.period;
        let mut y = self.clone();
        for (k, (a, b)) in y.cos.iter_mut().zip(y.sin.iter_mut()).enumerate() {
            // a cos(kw(t - dt)) + b sin(kw(t - dt)), expanded in cos(kwt), sin(kwt).
            let (s, c) = ((k + 1) as f64 * w * dt).sin_cos();
            let (a0, b0) = (*a, *b);
            *a = a0 * c - b0 * s;
            *b = a0 * s + b0 * c;
        }
        y
    }

    /// `mean + scale (x(t) - x.mean)`: the excursion scaled about a new mean.
    pub fn scaled(&self, scale: f64, mean: f64) -> Periodic {
        Periodic {
            period: self.period,
            mean,
            cos: self.cos.iter().map(|a| scale * a).collect(),
            sin: self.sin.iter().map(|b| scale * b).collect(),
        }
    }

    /// RMS of `values - x(time)`.
    pub fn rms_residual(&self, time: &[f64], values: &[f64]) -> f64 {
        let ss: f64 = time
            .iter()
            .zip(values)
            .map(|(t, v)| (v - self.eval(*t)[0]).powi(2))
            .sum();
        (ss / time.len().max(1) as f64).sqrt()
    }

    /// Smallest and largest value over one period, sampled at 1000 points.
    pub fn extremes(&self) -> (f64, f64) {
        (0..1000)
            .map(|i| self.eval(self.period * i as f64 / 1000.0)[0])
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            })
    }
}

/// Where one coordinate's curve comes from (module doc). Angles in radians, translations in
/// metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum CurveSource {
    /// `scale * column + offset` of the reference motion, fitted.
    Reference {
        /// Column label in the reference table.
        column: String,
        /// Factor (e.g. -1 where the model counts the other way).
        scale: f64,
        /// Added after scaling (rad or m).
        offset: f64,
    },
    /// The [`FOOT_CURVES`] entry of this right-foot coordinate name made periodic, started at
    /// `phase` (fraction of the cycle at which this foot's heel strikes: 0 for the right foot).
    Foot {
        /// The curve's `coordinate` in [`FOOT_CURVES`].
        curve: String,
        /// Heel strike of this foot, fraction of the cycle.
        phase: f64,
    },
    /// Another coordinate's curve, its excursion scaled by `scale` about the mean `mean`. The
    /// other coordinate's own source must not be a `Follow`.
    Follow {
        /// The model coordinate followed.
        coordinate: String,
        /// Factor on its excursion.
        scale: f64,
        /// The new mean (rad or m).
        mean: f64,
    },
    /// A constant (rad or m).
    Constant(f64),
}

/// How a gait cycle is made from a reference walk (see [`GaitCycle::new`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CycleSpec {
    /// Duration of the cycle (s).
    pub period_s: f64,
    /// Time in the reference motion of the cycle's start (t = 0 of the truth): a right heel
    /// strike.
    pub reference_start_s: f64,
    /// Stance of each foot as a fraction of the cycle ([`FOOT_CURVES`] span one stance).
    pub stance_fraction: f64,
    /// Left heel strike, fraction of the cycle after the right one.
    pub left_heel_strike: f64,
    /// Harmonics of every fitted curve.
    pub harmonics: usize,
    /// Sources given explicitly: (model coordinate name, source). Names the model lacks are an
    /// error; coordinates not named follow the default rule of [`GaitCycle::new`].
    pub sources: Vec<(String, CurveSource)>,
}

impl CycleSpec {
    /// The cycle of subject01's walk1 (OpenSim's gait2354 example, its IK standard
    /// `subject01_gait2354/std_ik/std_subject01_walk1_ik.mot`, 0.4-1.6 s), from the vertical
    /// ground reactions of `subject01_walk1_grf.mot` (threshold 20 N): right heel strikes at
    /// 0.6183 s and 1.8533 s (period 1.235 s), right toe-off at 1.41 s (stance 64.2 % of the
    /// cycle), left heel strike at 1.2467 s (50.9 %). The IK covers 1.2 s of the 1.235 s cycle;
    /// the fit bridges the remaining 35 ms.
    ///
    /// 6 harmonics (to 4.9 Hz): the fit's RMS residual against the walk is then at most 0.75
    /// degree (ankle_angle_r; 0.49 degree hip_rotation_r, below 0.35 degree for the rest;
    /// 1.2 degrees with 4 harmonics, 0.19 degree with 8), below what separates IK solutions
    /// of one walk, and the truth stays below the 6 Hz that gait analysis filters at
    /// (`benches/kalman_truth.rs` of talus-tools prints every coordinate's residual).
    ///
    /// Arms (the walk has none; synthetic, no measured source): each shoulder's flexion
    /// follows the opposite hip's flexion at half its excursion about 0 (about 20 degrees peak
    /// to peak), each elbow flexes 20 degrees plus 0.3 of the opposite hip's excursion, the
    /// forearm is held at 45 degrees of pronation-supination (inside the 0-90 degree range of
    /// the gait2392-type arm, whose default 0 is at its clamp).
    pub fn subject01_walk1() -> CycleSpec {
        let follow = |c: &str, scale: f64, mean_deg: f64| CurveSource::Follow {
            coordinate: c.into(),
            scale,
            mean: mean_deg.to_radians(),
        };
        let mut sources = Vec::new();
        for (side, other) in [("r", "l"), ("l", "r")] {
            let hip = format!("hip_flexion_{other}");
            sources.push((format!("arm_flex_{side}"), follow(&hip, 0.5, 0.0)));
            sources.push((format!("elbow_flex_{side}"), follow(&hip, 0.3, 20.0)));
            sources.push((
                format!("pro_sup_{side}"),
                CurveSource::Constant(45f64.to_radians()),
            ));
        }
        CycleSpec {
            period_s: 1.235,
            reference_start_s: 0.6183,
            stance_fraction: (1.41 - 0.6183) / 1.235,
            left_heel_strike: (1.2467 - 0.6183) / 1.235,
            harmonics: 6,
            sources,
        }
    }
}

/// Stride-to-stride variation of a walk: the truth of [`GaitCycle::trajectory_varied`]. Each
/// of the three is a slow random function of time, the sum of [`SLOW_TERMS`] sinusoids of
/// frequencies drawn uniformly in 0.08-0.4 Hz (slower than a stride: it changes from one
/// cycle to the next, not within one) with random phases, scaled to the SD given:
/// * timing: the cycle runs on a warped clock `t + W(t)`, `W'` of SD `period_sd` (a stride
///   lasts about `T / (1 + W')`);
/// * each coordinate's excursion about its mean scaled by `1 + g_c(t)`, `g_c` of SD `gain_sd`;
/// * each coordinate offset by `o_c(t)` of SD `offset_sd` (rad; translations: `offset_sd_m`).
///
/// q, qd and qdd stay exact (chain rule).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StrideVariation {
    /// SD of the relative rate of the cycle's clock.
    pub period_sd: f64,
    /// SD of the relative excursion of each coordinate.
    pub gain_sd: f64,
    /// SD of the offset of each rotational coordinate (rad).
    pub offset_sd: f64,
    /// SD of the offset of each translational coordinate (m).
    pub offset_sd_m: f64,
    /// Seed of the draws.
    pub seed: u64,
}

/// Sinusoids in each slow random function of [`StrideVariation`].
pub const SLOW_TERMS: usize = 3;

impl StrideVariation {
    /// The variation of a healthy adult's walk at a comfortable speed: stride time CV 2 %
    /// (Hausdorff et al. 1995, J Appl Physiol 78:349, report 1.5-3 %), excursions 5 % and
    /// offsets 1 degree (5 mm) SD, which give the 1-3 degree cycle-to-cycle SD of sagittal
    /// joint angles reported within a session (e.g. Schwartz et al. 2004, Gait Posture
    /// 20:196: 1-2 degrees at hip, knee and ankle).
    pub fn healthy(seed: u64) -> StrideVariation {
        StrideVariation {
            period_sd: 0.02,
            gain_sd: 0.05,
            offset_sd: 1f64.to_radians(),
            offset_sd_m: 0.005,
            seed,
        }
    }

    fn draw(&self, coordinates: usize) -> Drawn {
        let mut rng = crate::Rng::new(self.seed ^ 0x57_81DE);
        let mut slow = |sd: f64| Slow::draw(&mut rng, sd);
        Drawn {
            clock: slow(self.period_sd),
            gain: (0..coordinates).map(|_| slow(self.gain_sd)).collect(),
            offset: (0..coordinates)
                .map(|_| [slow(self.offset_sd), slow(self.offset_sd_m)])
                .collect(),
        }
    }
}

/// `sum_j a_j cos(w_j t + p_j)`: one slow random function of [`StrideVariation`].
#[derive(Debug, Clone)]
struct Slow(Vec<[f64; 3]>);

impl Slow {
    fn draw(rng: &mut crate::Rng, sd: f64) -> Slow {
        // A sum of K unit cosines with independent uniform phases has variance K / 2.
        let a = sd * (2.0 / SLOW_TERMS as f64).sqrt();
        Slow(
            (0..SLOW_TERMS)
                .map(|_| {
                    let w = 2.0 * std::f64::consts::PI * (0.08 + 0.32 * rng.uniform());
                    [a, w, 2.0 * std::f64::consts::PI * rng.uniform()]
                })
                .collect(),
        )
    }

    /// Value and first two derivatives.
    fn eval(&self, t: f64) -> [f64; 3] {
        let mut out = [0.0; 3];
        for &[a, w, p] in &self.0 {
            let (s, c) = (w * t + p).sin_cos();
            out[0] += a * c;
            out[1] -= a * w * s;
            out[2] -= a * w * w * c;
        }
        out
    }

    /// The integral from 0 that starts at 0, and the function and its derivative: the warped
    /// clock's shift `W`, `W'`, `W''`.
    fn integral(&self, t: f64) -> [f64; 3] {
        let mut out = [0.0; 3];
        for &[a, w, p] in &self.0 {
            out[0] += a / w * ((w * t + p).sin() - p.sin());
        }
        let [v, d, _] = self.eval(t);
        [out[0], v, d]
    }
}

/// The draws of a [`StrideVariation`] for one trial.
#[derive(Debug, Clone)]
struct Drawn {
    clock: Slow,
    gain: Vec<Slow>,
    /// Rotational and translational offset function per coordinate.
    offset: Vec<[Slow; 2]>,
}

impl Drawn {
    /// Curve `c` of coordinate `k` (a translation if `translational`) at `t` with the
    /// variation: q, qd, qdd.
    fn eval(&self, c: &Periodic, k: usize, translational: bool, t: f64) -> [f64; 3] {
        if c.cos.is_empty() {
            return c.eval(t);
        }
        let [w, w1, w2] = self.clock.integral(t);
        let [f, f1, f2] = c.eval(t + w);
        // u = f(t + W(t)) - mean and its time derivatives.
        let rate = 1.0 + w1;
        let (u, u1, u2) = (f - c.mean, f1 * rate, f2 * rate * rate + f1 * w2);
        let [g, g1, g2] = self.gain[k].eval(t);
        let [o, o1, o2] = self.offset[k][usize::from(translational)].eval(t);
        [
            c.mean + (1.0 + g) * u + o,
            g1 * u + (1.0 + g) * u1 + o1,
            g2 * u + 2.0 * g1 * u1 + (1.0 + g) * u2 + o2,
        ]
    }
}

/// A model's coordinates over a gait cycle: one [`Periodic`] per coordinate (model order)
/// and where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct GaitCycle {
    /// Coordinate names, model order.
    pub names: Vec<String>,
    /// Curve per coordinate (rad or m); for prescribed and coupled coordinates the constant
    /// of their default value (their truth comes from their functions, [`GaitCycle::trajectory`]).
    pub curves: Vec<Periodic>,
    /// What each curve is made from, as text (e.g. `reference knee_angle_r x -1 + 0.0524`,
    /// `FOOT_CURVES ankle_pfdf_r from 0.509`, `locked`, `coupled to knee_angle_r`).
    pub origins: Vec<String>,
    /// RMS residual of each fitted curve against its samples (rad or m; 0 if not fitted).
    pub fit_residuals: Vec<f64>,
    /// Per coordinate: Some(coupler index) when it is an enforced coupler's dependent.
    dependent: Vec<Option<usize>>,
}

/// Reference column `name` in SI units for a coordinate of `motion` type.
fn reference_column(
    reference: &Table,
    name: &str,
    motion: MotionType,
) -> Result<Vec<f64>, SynthError> {
    let v = reference.column(name).ok_or_else(|| {
        SynthError::Settings(format!("the reference motion has no column '{name}'"))
    })?;
    let degrees = reference.meta.in_degrees.unwrap_or(false) && motion == MotionType::Rotational;
    Ok(if degrees {
        v.into_iter().map(f64::to_radians).collect()
    } else {
        v
    })
}

/// The [`FOOT_CURVES`] curve over a whole cycle (module doc) at `phase` in [0, 1) of the
/// cycle from this foot's heel strike: value (rad) and its first and second derivatives with
/// respect to the phase.
fn foot_cycle(spline: &Function, stance: f64, phase: f64) -> [f64; 3] {
    if phase < stance {
        let (v, d, dd) = spline.eval(phase / stance);
        return [v, d / stance, dd / (stance * stance)];
    }
    // Slopes per unit stance at heel strike and toe-off, per unit swing in the quintic.
    let swing = 1.0 - stance;
    let (p0, v0, _) = spline.eval(0.0);
    let (p1, v1, _) = spline.eval(1.0);
    let u = (phase - stance) / swing;
    let [v, d, dd] = hermite5(u, p1, v1 * swing / stance, p0, v0 * swing / stance);
    [v, d / swing, dd / (swing * swing)]
}

/// The natural spline of a [`FOOT_CURVES`] entry over stance (0 to 1), radians.
fn foot_spline(curve: &FootCurve) -> Function {
    let (x, y): (Vec<f64>, Vec<f64>) = curve
        .knots
        .iter()
        .map(|(p, d)| (p / 100.0, d.to_radians()))
        .unzip();
    Function::Spline(
        CubicSpline::new(SplineKind::Natural, x, y)
            .expect("FOOT_CURVES: at least two knots, increasing in stance"),
    )
}

/// Samples of [`foot_cycle`] at 400 phases, the ones a foot curve's series is fitted to.
fn foot_cycle_samples(curve: &FootCurve, stance: f64) -> Vec<f64> {
    let spline = foot_spline(curve);
    (0..400)
        .map(|i| foot_cycle(&spline, stance, i as f64 / 400.0)[0])
        .collect()
}

impl GaitCycle {
    /// The cycle of every coordinate of `model` from `reference` (a coordinate table: a
    /// time column and named columns, rotations in degrees when `meta.in_degrees` says so,
    /// else radians) and `spec`.
    ///
    /// Default rule for a coordinate not in `spec.sources`, first that applies: locked: its
    /// default value; prescribed or an enforced coupler's dependent: its function (see
    /// [`GaitCycle::trajectory`]); a reference column of its name: that column; a
    /// [`FOOT_CURVES`] entry of its name: that curve from the right heel strike; the `_l`
    /// name of such an entry: the curve from the left heel strike (OpenSim's left joints
    /// mirror the right ones' axes, so a value means the same anatomical motion); otherwise
    /// its default value.
    ///
    /// # Errors
    /// [`SynthError::Settings`] for a source naming a coordinate, column or curve that does
    /// not exist, a `Follow` of a `Follow`, or a fit the samples do not determine;
    /// [`SynthError::OutOfRange`] when a free clamped coordinate's curve leaves its range.
    pub fn new(
        model: &Model,
        reference: &Table,
        spec: &CycleSpec,
    ) -> Result<GaitCycle, SynthError> {
        for (name, _) in &spec.sources {
            if model.find_coordinate(name).is_none() {
                return Err(SynthError::MissingCoordinate(name.clone()));
            }
        }
        let period = spec.period_s;
        let ref_time: Vec<f64> = reference
            .time
            .iter()
            .map(|t| t - spec.reference_start_s)
            .collect();
        let mut dependent = vec![None; model.nq()];
        for (i, c) in model
            .couplers()
            .iter()
            .enumerate()
            .filter(|(_, c)| c.enforced)
        {
            dependent[c.dependent.index()] = Some(i);
        }
        let n = model.nq();
        let mut cycle = GaitCycle {
            names: model.coordinates().iter().map(|c| c.name.clone()).collect(),
            curves: Vec::with_capacity(n),
            origins: Vec::with_capacity(n),
            fit_residuals: vec![0.0; n],
            dependent,
        };
        let mut follows = Vec::new();
        for (k, c) in model.coordinates().iter().enumerate() {
            let source = cycle.source(k, c, reference, spec);
            let (curve, origin) = match source {
                None => {
                    let why = if c.locked {
                        "locked".to_string()
                    } else if let Some(i) = cycle.dependent[k] {
                        let ind = model.couplers()[i].independent.index();
                        format!("coupled to {}", model.coordinates()[ind].name)
                    } else if c.prescribed.is_some() {
                        "prescribed".to_string()
                    } else {
                        "default value".to_string()
                    };
                    (Periodic::constant(period, c.default_value), why)
                }
                Some(CurveSource::Reference {
                    column,
                    scale,
                    offset,
                }) => {
                    let v: Vec<f64> = reference_column(reference, &column, c.motion_type)?
                        .into_iter()
                        .map(|v| scale * v + offset)
                        .collect();
                    let p = Periodic::fit(&ref_time, &v, period, spec.harmonics)?;
                    cycle.fit_residuals[k] = p.rms_residual(&ref_time, &v);
                    (p, format!("reference {column} x {scale} + {offset:.4}"))
                }
                Some(CurveSource::Foot { curve, phase }) => {
                    let fc = FOOT_CURVES
                        .iter()
                        .find(|f| f.coordinate == curve)
                        .ok_or_else(|| {
                            SynthError::Settings(format!("no FOOT_CURVES entry '{curve}'"))
                        })?;
                    let v = foot_cycle_samples(fc, spec.stance_fraction);
                    let t: Vec<f64> = (0..v.len())
                        .map(|i| period * i as f64 / v.len() as f64)
                        .collect();
                    let p = Periodic::fit(&t, &v, period, spec.harmonics)?;
                    cycle.fit_residuals[k] = p.rms_residual(&t, &v);
                    (
                        p.delayed(phase * period),
                        format!("FOOT_CURVES {curve} from {phase:.3}"),
                    )
                }
                Some(CurveSource::Constant(v)) => {
                    (Periodic::constant(period, v), format!("constant {v:.4}"))
                }
                Some(CurveSource::Follow {
                    coordinate,
                    scale,
                    mean,
                }) => {
                    follows.push((k, coordinate.clone(), scale, mean));
                    (
                        Periodic::constant(period, mean),
                        format!("follows {coordinate} x {scale} about {mean:.4}"),
                    )
                }
            };
            cycle.curves.push(curve);
            cycle.origins.push(origin);
        }
        cycle.resolve_follows(model, &follows)?;
        cycle.check_ranges(model)?;
        Ok(cycle)
    }

    /// The source of coordinate `k` (`None`: its default value or its function).
    fn source(
        &self,
        k: usize,
        c: &talus_model::Coordinate,
        reference: &Table,
        spec: &CycleSpec,
    ) -> Option<CurveSource> {
        if c.locked || c.prescribed.is_some() || self.dependent[k].is_some() {
            return None;
        }
        if let Some((_, s)) = spec.sources.iter().find(|(n, _)| *n == c.name) {
            return Some(s.clone());
        }
        if reference.col_index(&c.name).is_some() {
            return Some(CurveSource::Reference {
                column: c.name.clone(),
                scale: 1.0,
                offset: 0.0,
            });
        }
        let right = c.name.strip_suffix("_l").map(|s| format!("{s}_r"));
        FOOT_CURVES.iter().find_map(|f| {
            if f.coordinate == c.name {
                Some(CurveSource::Foot {
                    curve: c.name.clone(),
                    phase: 0.0,
                })
            } else if right.as_deref() == Some(f.coordinate) {
                Some(CurveSource::Foot {
                    curve: f.coordinate.into(),
                    phase: spec.left_heel_strike,
                })
            } else {
                None
            }
        })
    }

    fn resolve_follows(
        &mut self,
        model: &Model,
        follows: &[(usize, String, f64, f64)],
    ) -> Result<(), SynthError> {
        for (k, other, scale, mean) in follows {
            let j = model
                .find_coordinate(other)
                .ok_or_else(|| SynthError::MissingCoordinate(other.clone()))?
                .index();
            if follows.iter().any(|(i, ..)| *i == j) {
                return Err(SynthError::Settings(format!(
                    "'{}' follows '{other}', which itself follows another coordinate",
                    self.names[*k]
                )));
            }
            self.curves[*k] = self.curves[j].scaled(*scale, *mean);
        }
        Ok(())
    }

    fn check_ranges(&self, model: &Model) -> Result<(), SynthError> {
        for (k, c) in model.coordinates().iter().enumerate() {
            if !c.clamped || c.locked || c.prescribed.is_some() || self.dependent[k].is_some() {
                continue;
            }
            let (lo, hi) = self.curves[k].extremes();
            if lo < c.range[0] || hi > c.range[1] {
                return Err(SynthError::OutOfRange {
                    coordinate: c.name.clone(),
                    extremes: [lo, hi],
                    range: c.range,
                });
            }
        }
        Ok(())
    }

    /// q, qd and qdd of every coordinate at `time` (s from the cycle's start; any length of
    /// trial, the cycle repeats): the curves, prescribed coordinates their functions of time,
    /// coupled dependents `f(q_i)`, `f'(q_i) qd_i`, `f''(q_i) qd_i^2 + f'(q_i) qdd_i`.
    ///
    /// # Errors
    /// [`SynthError::Trial`] when `time` is not finite and increasing;
    /// [`SynthError::Coordinates`] when `model` is not the model the cycle was made for.
    pub fn trajectory(&self, model: &Model, time: Vec<f64>) -> Result<Trajectory, SynthError> {
        self.trajectory_with(model, time, None)
    }

    /// [`GaitCycle::trajectory`] with stride-to-stride variation ([`StrideVariation`]): no
    /// two cycles the same, as in a real walk. The coordinates that follow a function
    /// (locked, prescribed, coupled) and the constant curves are as in
    /// [`GaitCycle::trajectory`].
    ///
    /// # Errors
    /// As [`GaitCycle::trajectory`].
    pub fn trajectory_varied(
        &self,
        model: &Model,
        time: Vec<f64>,
        variation: &StrideVariation,
    ) -> Result<Trajectory, SynthError> {
        self.trajectory_with(model, time, Some(&variation.draw(self.curves.len())))
    }

    fn trajectory_with(
        &self,
        model: &Model,
        time: Vec<f64>,
        varied: Option<&Drawn>,
    ) -> Result<Trajectory, SynthError> {
        let n = model.nq();
        if model
            .coordinates()
            .iter()
            .map(|c| &c.name)
            .ne(self.names.iter())
        {
            return Err(SynthError::Coordinates {
                expected: self.names.len(),
                found: n,
                index: 0,
            });
        }
        let (mut q, mut qd, mut qdd) = (
            Vec::with_capacity(time.len() * n),
            Vec::with_capacity(time.len() * n),
            Vec::with_capacity(time.len() * n),
        );
        for &t in &time {
            let mut st: Vec<[f64; 3]> = match varied {
                None => self.curves.iter().map(|c| c.eval(t)).collect(),
                Some(d) => self
                    .curves
                    .iter()
                    .enumerate()
                    .map(|(k, c)| {
                        let tr = model.coordinates()[k].motion_type == MotionType::Translational;
                        d.eval(c, k, tr, t)
                    })
                    .collect(),
            };
            for (k, c) in model.coordinates().iter().enumerate() {
                if c.locked {
                    continue;
                }
                if let Some(f) = &c.prescribed {
                    let (v, d, dd) = f.eval(t);
                    st[k] = [v, d, dd];
                }
            }
            for (k, i) in self.dependent.iter().enumerate() {
                if let Some(i) = i {
                    let cp = &model.couplers()[*i];
                    let [x, xd, xdd] = st[cp.independent.index()];
                    let (v, d, dd) = cp.function.eval(x);
                    st[k] = [v, d * xd, dd * xd * xd + d * xdd];
                }
            }
            for s in st {
                q.push(s[0]);
                qd.push(s[1]);
                qdd.push(s[2]);
            }
        }
        crate::markers::model_trajectory_with_rates(model, time, [q, qd, qdd])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_recovers_a_series_and_derivatives_are_exact() {
        let truth = Periodic {
            period: 1.2,
            mean: 0.3,
            cos: vec![0.5, -0.1, 0.02],
            sin: vec![0.2, 0.05, -0.03],
        };
        // 97 % of the cycle sampled, as the walk's IK covers 1.2 of 1.235 s.
        let t: Vec<f64> = (0..70).map(|i| 0.4 + i as f64 * 1.164 / 69.0).collect();
        let v: Vec<f64> = t.iter().map(|&t| truth.eval(t)[0]).collect();
        let fit = Periodic::fit(&t, &v, 1.2, 3).expect("fit");
        // Exact data, well-conditioned system: coefficients to round-off (1e-12).
        for (a, b) in fit
            .cos
            .iter()
            .chain(&fit.sin)
            .zip(truth.cos.iter().chain(&truth.sin))
        {
            assert!((a - b).abs() < 1e-12, "{fit:?}");
        }
        assert!((fit.mean - truth.mean).abs() < 1e-12);
        // Derivatives against central differences (h = 1e-4 s: truncation ~ h^2 x 5th
        // derivative (< 1e4 here) = 1e-4, relative to values of order 10 and 100).
        let h = 1e-4;
        for &t in &[0.0, 0.37, 0.81] {
            let [_, d, dd] = truth.eval(t);
            let (p, m, c) = (truth.eval(t + h)[0], truth.eval(t - h)[0], truth.eval(t)[0]);
            assert!((d - (p - m) / (2.0 * h)).abs() < 1e-6, "qd at {t}");
            assert!(
                (dd - (p - 2.0 * c + m) / (h * h)).abs() < 1e-3,
                "qdd at {t}"
            );
        }
    }

    #[test]
    fn a_varied_cycle_has_exact_derivatives_and_varies_as_asked() {
        let c = Periodic {
            period: 1.2,
            mean: 0.3,
            cos: vec![0.5, -0.1, 0.02],
            sin: vec![0.2, 0.05, -0.03],
        };
        let v = StrideVariation::healthy(7);
        let d = v.draw(1);
        // Derivatives against central differences (h = 1e-4 s: truncation ~ h^2 x 5th
        // derivative, below 1e-4 here, relative to values of order 10 and 100).
        let h = 1e-4;
        for &t in &[0.0, 0.37, 3.81, 9.5] {
            let [x, dx, ddx] = d.eval(&c, 0, false, t);
            let (p, m) = (
                d.eval(&c, 0, false, t + h)[0],
                d.eval(&c, 0, false, t - h)[0],
            );
            assert!((dx - (p - m) / (2.0 * h)).abs() < 1e-6, "qd at {t}");
            assert!(
                (ddx - (p - 2.0 * x + m) / (h * h)).abs() < 1e-3,
                "qdd at {t}"
            );
        }
        // No variation: the cycle itself, to rounding.
        let none = StrideVariation {
            period_sd: 0.0,
            gain_sd: 0.0,
            offset_sd: 0.0,
            offset_sd_m: 0.0,
            seed: 7,
        }
        .draw(1);
        for &t in &[0.0, 0.37, 3.81] {
            let (a, b) = (none.eval(&c, 0, false, t), c.eval(t));
            assert!(a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-12));
        }
        // The clock's rate has the SD asked for: sampled over 2000 s (many periods of the
        // slowest term, 12.5 s), within 15 % (three sinusoids: the sample SD of a fixed draw
        // is sqrt(K / 2) a exactly in the long run; 15 % allows the finite window).
        let rates: Vec<f64> = (0..20_000)
            .map(|i| d.clock.integral(i as f64 * 0.1)[1])
            .collect();
        let sd = (rates.iter().map(|r| r * r).sum::<f64>() / rates.len() as f64).sqrt();
        assert!((sd / v.period_sd - 1.0).abs() < 0.15, "clock rate SD {sd}");
        // The warp integrates the rate: W(t) against the trapezoidal sum of W'.
        let dt = 1e-3;
        let mut w = 0.0;
        for i in 0..5000 {
            let (a, b) = (
                d.clock.integral(i as f64 * dt)[1],
                d.clock.integral((i + 1) as f64 * dt)[1],
            );
            w += 0.5 * (a + b) * dt;
        }
        assert!((w - d.clock.integral(5.0)[0]).abs() < 1e-8, "warp {w}");
    }

    #[test]
    fn delayed_and_scaled_are_what_they_say() {
        let x = Periodic {
            period: 1.0,
            mean: -0.2,
            cos: vec![0.4, 0.1],
            sin: vec![-0.3, 0.2],
        };
        let y = x.delayed(0.3);
        let z = x.scaled(0.5, 1.0);
        for i in 0..20 {
            let t = i as f64 * 0.07;
            // Sums of a few trigonometric terms: round-off, 1e-12.
            assert!((y.eval(t)[0] - x.eval(t - 0.3)[0]).abs() < 1e-12);
            let want = 1.0 + 0.5 * (x.eval(t)[0] - x.mean);
            assert!((z.eval(t)[0] - want).abs() < 1e-12);
        }
    }

    #[test]
    fn fit_refuses_samples_that_do_not_determine_it() {
        // All samples in a tenth of the cycle cannot fix 6 harmonics.
        let t: Vec<f64> = (0..50).map(|i| i as f64 * 0.002).collect();
        let v = vec![1.0; 50];
        assert!(Periodic::fit(&t, &v, 1.0, 6).is_err());
        assert!(Periodic::fit(&t[..5], &v[..5], 1.0, 3).is_err());
    }

    #[test]
    fn foot_cycle_is_twice_differentiable_at_toe_off_and_heel_strike() {
        // Left and right limits at the joins (1e-12 apart in phase) of value, slope and
        // curvature: equal up to the next derivative times 1e-12 plus round-off; the curves'
        // third derivatives per unit phase are below 1e5, so 1e-6 is ample and a jump of
        // 0.001 degree would fail.
        for c in &FOOT_CURVES {
            let s = foot_spline(c);
            let st = 0.642;
            for (a, b) in [
                (foot_cycle(&s, st, st - 1e-12), foot_cycle(&s, st, st)),
                (foot_cycle(&s, st, 1.0 - 1e-12), foot_cycle(&s, st, 0.0)),
            ] {
                for k in 0..3 {
                    assert!(
                        (a[k] - b[k]).abs() < 1e-6,
                        "{}: {a:?} vs {b:?}",
                        c.coordinate
                    );
                }
            }
        }
    }
}
