//! Marker weights from the inter-marker distance (IMD), thesis section 3.4.1 and fig. 3.12.
//!
//! # Which markers are weighted
//! The thesis weights the markers of the *foot segments* this way and gives the markers of the
//! upper body and leg one fixed weight (3.4.1: "Regarding the markers of the upper body and
//! leg, the same weight was attributed to all the trials"). So by default
//! ([`ImdWeightSettings::bodies`] `None`) the weighted bodies are the model's foot segments,
//! found by this rule ([`foot_segments`]): a body is a foot segment when its name, lower-cased
//! and without a side suffix (`_r`, `_l`, `_right`, `_left`), is one of [`FOOT_SEGMENT_NAMES`]
//! (`talus`, `calcn`, `calcaneus`, `midfoot`, `forefoot`, `toes`, `hallux`, `foot`), or when
//! it is distal to one (a descendant in the model's tree, e.g. a phalanx under `toes_r`).
//! The names are those of OpenSim's gait models (gait2354, gait2392, Rajagopal: `talus_r`,
//! `calcn_r`, `toes_r`), of the KU Leuven foot model and of talus-foot (`talus_r`, `calcn_r`,
//! `midfoot_r`, `forefoot_r`, `toes_r`). A model without any such body (an arm, a custom
//! model) gets every body with two or more marker tasks weighted instead, with a warning
//! saying so; naming the bodies (`bodies: Some(...)`, `talus ik --weight-bodies`) chooses
//! them exactly (a name that is no body of the model is an error, [`ToolError::UnknownBody`]).
//!
//! # The IMD
//! Per segment and per pair of its markers, the distance between the two observed markers is
//! followed over the trial (frames where either marker is missing are skipped). The thesis
//! takes the pair's IMD as its maximum minus its minimum. Here it is the spread of the central
//! `100 - 2 p` percent of the distances: the `(100 - p)`th minus the `p`th percentile
//! ([`ImdWeightSettings::spread_percentile`], `p` = 2.5 by default; percentiles by linear
//! interpolation between order statistics, Hyndman and Fan 1996 definition 7, numpy's and R's
//! default; `p = 0` is the thesis' max - min exactly). Why:
//! * max - min has a breakdown point of zero: one wild sample (a marker swapped or mislabelled
//!   for one frame, a reflection) raises it by the sample's error, and a single 3 cm sample
//!   is on its own above the 2 cm limit `U`, turning a good marker's weight to `w_min`. The
//!   percentile spread moves by at most one order statistic per wild sample and ignores any
//!   wild samples in up to 2.5 % of the frames (its breakdown point, Huber and Ronchetti,
//!   *Robust Statistics*, 2009, 1.4); `tests/ik_weights.rs` checks one 30 mm sample in 1000
//!   frames;
//! * it does not grow with the trial's length: on Gaussian distance noise of deviation `s` it
//!   is `3.92 s` for any number of frames, while the expected max - min of `n` samples grows
//!   like `2 s sqrt(2 ln n)` (`6.5 s` at 1000 frames);
//! * on skin motion it is the thesis' measure: it equals max - min when each extreme is held
//!   in at least 2.5 % of the frames, and for a sinusoidal slide is `sin(0.475 pi)` = 0.997 of
//!   it. The thesis itself names its weighting as the part to improve (5.1, "Marker Weight
//!   Attribution": "the weight attribution algorithm can still be improved").
//!
//! A marker's IMD is the mean of the IMDs of the pairs it belongs to; the segment's
//! *average* `a` and *maximum* `M` are the mean and the largest of its markers' IMDs. Weights
//! are linear in the marker IMD, high for markers that move little relative to the others, in
//! `[w_min, w_max]` (0.25 and 2) with the upper limit `U` (2 cm):
//!
//! | case (fig. 3.12) | condition | weight |
//! |---|---|---|
//! | blue | IMD < a (either segment case) | from `w_max` at IMD 0 down to `w_mid` at IMD = a |
//! | red | M > U and IMD >= a | from `w_mid` at a down to `w_min` at U, `w_min` beyond U |
//! | green | M <= U and IMD >= a | from `w_mid` at a down to `w_min` at IMD = M |
//!
//! Choices where the text and caption are not explicit (documented and tested):
//! * `w_mid`, the weight at the segment's average, is the middle of the range,
//!   `(w_min + w_max) / 2 = 1.125` (the figure gives no number);
//! * "the maximum IMD of the segment" is the largest marker IMD (mean over its pairs), the
//!   quantity the weights are computed from, not the largest pair IMD;
//! * red with `a >= U` (the text notes the average may exceed the limit): every marker with
//!   IMD >= a gets `w_min`;
//! * green with `M = a` (all markers equal): `w_mid`;
//! * a marker with no partner on its segment (alone, or never seen together with another)
//!   keeps its weight, and is reported with `case = None` and a warning.
//!
//! Limits (measured on the KU Leuven model by `tests/ik_imd_kul.rs`): with skin-motion
//! artefact on one marker per foot segment the weights lower the foot joints' RMS error by 9 to
//! 33 % (per-frame IK) and 25 to 60 % (smoother); with marker noise alone they raise it by 9 to
//! 17 %. Every IMD is then the noise floor (about 5.5 mm for 1 mm noise), and the green line
//! stretches the tenths of a millimetre between a segment's average and maximum over the
//! whole range from `w_mid` to `w_min`. A marker moving across the lines to its segment's other
//! markers changes their distances little and is not found.
//!
//! [`weights_text`] gives the table `talus ik --weights auto` writes (marker, body, IMD,
//! segment average and maximum in mm, case, weight).

use serde::{Deserialize, Serialize};
use talus_model::{BodyId, Model};
use talus_trial::{Diagnostics, Markers, WarningCode};

use super::IkTasks;
use crate::ToolError;

/// The body names (lower-case, side suffix removed) that make a body a foot segment (module
/// doc); bodies distal to one are foot segments too.
pub const FOOT_SEGMENT_NAMES: [&str; 8] = [
    "talus",
    "calcn",
    "calcaneus",
    "midfoot",
    "forefoot",
    "toes",
    "hallux",
    "foot",
];

/// Whether `name` is a foot segment's by [`FOOT_SEGMENT_NAMES`] (lower-cased, a trailing
/// `_r`, `_l`, `_right` or `_left` removed).
pub fn is_foot_segment_name(name: &str) -> bool {
    let lower = name.to_ascii_lowercase();
    let base = ["_right", "_left", "_r", "_l"]
        .iter()
        .find_map(|s| lower.strip_suffix(s))
        .unwrap_or(&lower);
    FOOT_SEGMENT_NAMES.contains(&base)
}

/// The model's foot segments (module doc): bodies named as one ([`is_foot_segment_name`]) and
/// the bodies distal to them, in the model's body order.
pub fn foot_segments(model: &Model) -> Vec<BodyId> {
    let bodies = model.bodies();
    let mut foot = vec![false; bodies.len()];
    // Bodies are in tree order (a parent before its children): one pass.
    for (k, b) in bodies.iter().enumerate().skip(1) {
        foot[k] = is_foot_segment_name(&b.name) || b.parent.is_some_and(|p| foot[p.index()]);
    }
    (0..bodies.len())
        .filter(|&k| foot[k])
        .map(|k| BodyId(k as u32))
        .collect()
}

/// Settings of the IMD weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImdWeightSettings {
    /// Upper limit `U` (m, > 0); 0.02 in the thesis.
    pub upper_limit: f64,
    /// Lowest weight (> 0); 0.25.
    pub w_min: f64,
    /// Highest weight (>= `w_min`); 2.
    pub w_max: f64,
    /// `p` (percent, 0 <= p < 50): a pair's IMD is the `(100 - p)`th minus the `p`th
    /// percentile of its distance over the trial; 2.5 by default, 0 for the thesis' max - min
    /// (module doc).
    pub spread_percentile: f64,
    /// Names of the bodies whose markers are weighted; `None`: the model's foot segments
    /// ([`foot_segments`]), or every body with two or more marker tasks when the model has
    /// none (with a warning). Markers of other bodies keep their task weights.
    pub bodies: Option<Vec<String>>,
}

impl Default for ImdWeightSettings {
    fn default() -> Self {
        Self {
            upper_limit: 0.02,
            w_min: 0.25,
            w_max: 2.0,
            spread_percentile: 2.5,
            bodies: None,
        }
    }
}

impl ImdWeightSettings {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`ToolError::NotPositive`] for an upper limit or lowest weight that is not a positive
    /// number; [`ToolError::SettingOutOfRange`] for `w_max < w_min` or a percentile outside
    /// `[0, 50)`.
    pub fn validate(&self) -> Result<(), ToolError> {
        for (setting, value) in [
            ("weights.imd.upper_limit", self.upper_limit),
            ("weights.imd.w_min", self.w_min),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(ToolError::NotPositive { setting, value });
            }
        }
        if !(self.w_max.is_finite() && self.w_max >= self.w_min) {
            return Err(ToolError::SettingOutOfRange {
                setting: "weights.imd.w_max",
                value: self.w_max,
                range: "a finite number >= w_min",
            });
        }
        if !(0.0..50.0).contains(&self.spread_percentile) {
            return Err(ToolError::SettingOutOfRange {
                setting: "weights.imd.spread_percentile",
                value: self.spread_percentile,
                range: "0 <= p < 50 (percent)",
            });
        }
        Ok(())
    }
}

/// Which line of fig. 3.12 gave a weight.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImdCase {
    /// IMD below the segment average.
    Blue,
    /// Segment maximum above the upper limit, IMD at or above the average.
    Red,
    /// Segment maximum at or below the upper limit, IMD at or above the average.
    Green,
}

impl ImdCase {
    /// `blue`, `red` or `green`.
    pub fn name(self) -> &'static str {
        match self {
            ImdCase::Blue => "blue",
            ImdCase::Red => "red",
            ImdCase::Green => "green",
        }
    }
}

/// IMD and weight of one marker task.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerImd {
    /// Marker task index.
    pub task: usize,
    /// Marker name.
    pub name: String,
    /// Its body.
    pub body: BodyId,
    /// Its body's name.
    pub body_name: String,
    /// Marker IMD (m): mean of its pairs' spreads (module doc); NaN without a partner.
    pub imd: f64,
    /// Segment average of the marker IMDs (m).
    pub segment_mean: f64,
    /// Segment maximum of the marker IMDs (m).
    pub segment_max: f64,
    /// The weight (the task's weight where `case` is None).
    pub weight: f64,
    /// The line of fig. 3.12 used, None if the marker kept its weight.
    pub case: Option<ImdCase>,
}

/// The weight of a marker with IMD `imd` on a segment with average `a` and maximum `m`
/// (all in m), per the table of the module doc.
pub fn imd_weight(imd: f64, a: f64, m: f64, s: &ImdWeightSettings) -> (f64, ImdCase) {
    let w_mid = 0.5 * (s.w_min + s.w_max);
    if imd < a {
        let w = s.w_max - (s.w_max - w_mid) * (imd / a);
        return (w.clamp(s.w_min, s.w_max), ImdCase::Blue);
    }
    if m > s.upper_limit {
        let u = s.upper_limit;
        let w = if a >= u || imd >= u {
            s.w_min
        } else {
            w_mid - (w_mid - s.w_min) * (imd - a) / (u - a)
        };
        (w.clamp(s.w_min, s.w_max), ImdCase::Red)
    } else {
        let w = if m > a {
            w_mid - (w_mid - s.w_min) * (imd - a) / (m - a)
        } else {
            w_mid
        };
        (w.clamp(s.w_min, s.w_max), ImdCase::Green)
    }
}

/// The spread of the samples `d` (finite, any order; sorted in place): the
/// `(100 - p)`th minus the `p`th percentile (`p` in percent), percentiles by linear
/// interpolation between order statistics (Hyndman and Fan's definition 7); `p = 0` is
/// max - min. `None` for no sample.
pub fn percentile_spread(d: &mut [f64], p: f64) -> Option<f64> {
    if d.is_empty() {
        return None;
    }
    d.sort_by(f64::total_cmp);
    let quantile = |f: f64| {
        let h = (d.len() - 1) as f64 * f;
        let lo = h.floor() as usize;
        let hi = (lo + 1).min(d.len() - 1);
        d[lo] + (h - lo as f64) * (d[hi] - d[lo])
    };
    let f = p / 100.0;
    Some(quantile(1.0 - f) - quantile(f))
}

/// The bodies to weight (module doc) in the order their first marker task comes, and whether
/// they are the fallback of a model without foot segments.
fn weighted_bodies(
    model: &Model,
    tasks: &IkTasks,
    s: &ImdWeightSettings,
) -> Result<(Vec<BodyId>, bool), ToolError> {
    let mut with_tasks: Vec<BodyId> = Vec::new();
    for m in &tasks.markers {
        if !with_tasks.contains(&m.body) {
            with_tasks.push(m.body);
        }
    }
    let chosen: Vec<BodyId> = match &s.bodies {
        Some(names) => names
            .iter()
            .map(|n| {
                model.find_body(n).ok_or_else(|| ToolError::UnknownBody {
                    setting: "weights.imd.bodies",
                    body: n.clone(),
                })
            })
            .collect::<Result<_, _>>()?,
        None => foot_segments(model),
    };
    let mut bodies: Vec<BodyId> = with_tasks
        .iter()
        .copied()
        .filter(|b| chosen.contains(b))
        .collect();
    let fallback = s.bodies.is_none() && chosen.is_empty();
    if fallback {
        bodies = with_tasks;
    }
    Ok((bodies, fallback))
}

/// The IMD of each pair of the markers `idx` (task indices, one body) over `frames`, as
/// (first, second, spread), for the pairs seen together at least once.
fn pair_spreads(
    tasks: &IkTasks,
    trial: &Markers,
    frames: std::ops::Range<usize>,
    idx: &[usize],
    p: f64,
) -> Vec<(usize, usize, f64)> {
    let mut out = Vec::new();
    let mut d = Vec::with_capacity(frames.len());
    for a in 0..idx.len() {
        for c in a + 1..idx.len() {
            let (ia, ic) = (
                tasks.markers[idx[a]].trc_index,
                tasks.markers[idx[c]].trc_index,
            );
            d.clear();
            for f in frames.clone() {
                if let (Some(x), Some(y)) = (trial.position(f, ia), trial.position(f, ic)) {
                    d.push(
                        ((x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2) + (x[2] - y[2]).powi(2))
                            .sqrt(),
                    );
                }
            }
            if let Some(spread) = percentile_spread(&mut d, p) {
                out.push((a, c, spread));
            }
        }
    }
    out
}

/// IMD weights of the marker tasks of `tasks` (matched to `model`) over the frames `frames`
/// of `trial` (module doc). Returns one entry per marker task on a weighted body, in task
/// order body by body. Raises in `warnings`: the fallback to every body on a model without
/// foot segments, a named body with fewer than two marker tasks, and each marker without a
/// partner (it keeps its weight).
///
/// # Errors
/// As [`ImdWeightSettings::validate`]; [`ToolError::UnknownBody`] for a name in
/// `s.bodies` that is not a body of the model.
pub fn imd_weights(
    model: &Model,
    tasks: &IkTasks,
    trial: &Markers,
    frames: std::ops::Range<usize>,
    s: &ImdWeightSettings,
    warnings: &mut Diagnostics,
) -> Result<Vec<MarkerImd>, ToolError> {
    s.validate()?;
    let (bodies, fallback) = weighted_bodies(model, tasks, s)?;
    if fallback {
        warnings.warn(
            WarningCode::Other,
            None,
            None,
            format!(
                "auto weights: the model has no foot segment (a body named {}, or distal to one); the markers of every body with two or more markers are weighted",
                FOOT_SEGMENT_NAMES.join(", ")
            ),
        );
    }
    if let Some(names) = &s.bodies {
        for n in names {
            let id = model.find_body(n);
            let k = tasks.markers.iter().filter(|m| Some(m.body) == id).count();
            if k < 2 {
                warnings.warn(
                    WarningCode::Other,
                    Some(n),
                    None,
                    format!(
                        "auto weights: body '{n}' has {k} marker task(s); an IMD needs two, its markers keep their weights"
                    ),
                );
            }
        }
    }
    let mut out = Vec::new();
    for b in bodies {
        let idx: Vec<usize> = (0..tasks.markers.len())
            .filter(|&i| tasks.markers[i].body == b)
            .collect();
        if idx.len() < 2 {
            continue;
        }
        out.extend(segment_weights(
            model,
            tasks,
            &idx,
            &pair_spreads(tasks, trial, frames.clone(), &idx, s.spread_percentile),
            s,
        ));
    }
    for m in out.iter().filter(|m| m.case.is_none()) {
        warnings.warn(
            WarningCode::Other,
            Some(&m.name),
            None,
            format!(
                "auto weights: marker '{}' has no partner seen with it on its body; weight kept",
                m.name
            ),
        );
    }
    Ok(out)
}

/// The marker IMDs, segment figures and weights of one body's markers `idx` from its pairs'
/// spreads (indices into `idx`).
fn segment_weights(
    model: &Model,
    tasks: &IkTasks,
    idx: &[usize],
    pairs: &[(usize, usize, f64)],
    s: &ImdWeightSettings,
) -> Vec<MarkerImd> {
    let k = idx.len();
    let mut sum = vec![0.0; k];
    let mut cnt = vec![0usize; k];
    for &(a, c, spread) in pairs {
        for m in [a, c] {
            sum[m] += spread;
            cnt[m] += 1;
        }
    }
    let imd: Vec<f64> = (0..k)
        .map(|a| {
            if cnt[a] > 0 {
                sum[a] / cnt[a] as f64
            } else {
                f64::NAN
            }
        })
        .collect();
    let valid: Vec<f64> = imd.iter().copied().filter(|v| v.is_finite()).collect();
    let (mean, max) = if valid.is_empty() {
        (f64::NAN, f64::NAN)
    } else {
        (
            valid.iter().sum::<f64>() / valid.len() as f64,
            valid.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    };
    (0..k)
        .map(|a| {
            let t = &tasks.markers[idx[a]];
            let (weight, case) = if imd[a].is_finite() {
                let (w, c) = imd_weight(imd[a], mean, max, s);
                (w, Some(c))
            } else {
                (t.weight, None)
            };
            MarkerImd {
                task: idx[a],
                name: t.name.clone(),
                body: t.body,
                body_name: model.body(t.body).name.clone(),
                imd: imd[a],
                segment_mean: mean,
                segment_max: max,
                weight,
                case,
            }
        })
        .collect()
}

/// Sets the weights of `tasks` from [`imd_weights`] output (entries with `case = None` keep
/// their weight).
pub fn apply_weights(tasks: &mut IkTasks, weights: &[MarkerImd]) {
    for w in weights {
        if w.case.is_some()
            && let Some(t) = tasks.markers.get_mut(w.task)
        {
            t.weight = w.weight;
        }
    }
}

/// The weights as tab-separated text with a header line: `marker`, `body`, `imd_mm`,
/// `segment_mean_mm`, `segment_max_mm` (mm, `nan` without a partner), `case` (`blue`, `red`,
/// `green`, or `kept`: no partner, the task's weight), `weight`; one row per entry of
/// [`imd_weights`], in its order.
pub fn weights_text(weights: &[MarkerImd]) -> String {
    let mut s =
        String::from("marker\tbody\timd_mm\tsegment_mean_mm\tsegment_max_mm\tcase\tweight\n");
    let mm = |v: f64| {
        if v.is_finite() {
            format!("{:.3}", v * 1e3)
        } else {
            "nan".to_string()
        }
    };
    for w in weights {
        s.push_str(&format!(
            "{}\t{}\t{}\t{}\t{}\t{}\t{:.6}\n",
            w.name,
            w.body_name,
            mm(w.imd),
            mm(w.segment_mean),
            mm(w.segment_max),
            w.case.map_or("kept", ImdCase::name),
            w.weight
        ));
    }
    s
}
