//! Marker weights from the inter-marker distance (IMD), thesis section 3.4.1 and fig. 3.12.
//!
//! Per segment (the body a marker is fixed to) and per pair of its markers, the distance
//! between the two observed markers is followed over the trial; the pair's IMD is its maximum
//! minus its minimum (frames where either marker is missing are skipped). A marker's IMD is the
//! mean of the IMDs of the pairs it belongs to; the segment's *average* `a` and *maximum* `M`
//! are the mean and the largest of its markers' IMDs. Weights are linear in the marker IMD,
//! high for markers that move little relative to the others, in `[w_min, w_max]`
//! (0.25 and 2) with the upper limit `U` (2 cm):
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
//!   keeps its weight, and is reported with `case = None`.

use serde::{Deserialize, Serialize};
use talus_model::{BodyId, Model};
use talus_trial::Markers;

use super::IkTasks;

/// Settings of the IMD weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImdWeightSettings {
    /// Upper limit `U` (m); 0.02 in the thesis.
    pub upper_limit: f64,
    /// Lowest weight; 0.25.
    pub w_min: f64,
    /// Highest weight; 2.
    pub w_max: f64,
    /// Names of the bodies whose markers are weighted (`None`: every body with two or more
    /// marker tasks; names that are not bodies of the model select nothing). The thesis
    /// weights the foot segments this way and keeps fixed weights elsewhere.
    pub bodies: Option<Vec<String>>,
}

impl Default for ImdWeightSettings {
    fn default() -> Self {
        Self {
            upper_limit: 0.02,
            w_min: 0.25,
            w_max: 2.0,
            bodies: None,
        }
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

/// IMD and weight of one marker task.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerImd {
    /// Marker task index.
    pub task: usize,
    /// Marker name.
    pub name: String,
    /// Its body.
    pub body: BodyId,
    /// Marker IMD (m): mean of its pairs' max - min distance; NaN without a partner.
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

/// IMD weights of the marker tasks of `tasks` (matched to `model`) over the frames `frames`
/// of `trial` (see the module doc). Returns one entry per marker task on a weighted body.
pub fn imd_weights(
    model: &Model,
    tasks: &IkTasks,
    trial: &Markers,
    frames: std::ops::Range<usize>,
    s: &ImdWeightSettings,
) -> Vec<MarkerImd> {
    let mut bodies: Vec<BodyId> = Vec::new();
    for m in &tasks.markers {
        if !bodies.contains(&m.body) {
            bodies.push(m.body);
        }
    }
    if let Some(only) = &s.bodies {
        let only: Vec<BodyId> = only.iter().filter_map(|n| model.find_body(n)).collect();
        bodies.retain(|b| only.contains(b));
    }
    let mut out = Vec::new();
    for b in bodies {
        let idx: Vec<usize> = (0..tasks.markers.len())
            .filter(|&i| tasks.markers[i].body == b)
            .collect();
        if idx.len() < 2 {
            continue;
        }
        let k = idx.len();
        let mut sum = vec![0.0; k];
        let mut cnt = vec![0usize; k];
        for a in 0..k {
            for c in a + 1..k {
                let (ia, ic) = (
                    tasks.markers[idx[a]].trc_index,
                    tasks.markers[idx[c]].trc_index,
                );
                let mut lo = f64::INFINITY;
                let mut hi = f64::NEG_INFINITY;
                for f in frames.clone() {
                    if let (Some(p), Some(q)) = (trial.position(f, ia), trial.position(f, ic)) {
                        let d =
                            ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2))
                                .sqrt();
                        lo = lo.min(d);
                        hi = hi.max(d);
                    }
                }
                if hi >= lo {
                    let imd = hi - lo;
                    sum[a] += imd;
                    sum[c] += imd;
                    cnt[a] += 1;
                    cnt[c] += 1;
                }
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
        for a in 0..k {
            let t = &tasks.markers[idx[a]];
            let (weight, case) = if imd[a].is_finite() {
                let (w, c) = imd_weight(imd[a], mean, max, s);
                (w, Some(c))
            } else {
                (t.weight, None)
            };
            out.push(MarkerImd {
                task: idx[a],
                name: t.name.clone(),
                body: b,
                imd: imd[a],
                segment_mean: mean,
                segment_max: max,
                weight,
                case,
            });
        }
    }
    out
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
