//! Gait events: foot strike and foot off, from the force plates where a foot is on one and
//! from the markers elsewhere.
//!
//! * **Plates**: a foot is in contact while the plate's vertical force exceeds a threshold
//!   ([`PLATE_THRESHOLD_N`], 20 N by default: above a plate's noise, below the few per cent
//!   of body weight of the first contact); a contact shorter than [`MIN_CONTACT_S`] is noise,
//!   not a step. Strike and off are the threshold crossings, interpolated linearly between the
//!   two samples around each (so their time is finer than the sampling). A contact already
//!   under way at the first sample has no strike; one still under way at the last, no off.
//! * **Markers** (Zeni et al. 2008, Gait Posture 27:710): along the walking direction, foot
//!   strike is a maximum of the heel's distance ahead of the sacrum, foot off a minimum of the
//!   toe's (the foot furthest behind). The direction is the foot's own: the mean horizontal
//!   vector from heel to toe over the trial (Y is up, OpenSim's axes), so that a treadmill
//!   trial, where the sacrum stays in place, works as an overground one. An extremum counts
//!   when it is the largest (smallest) value within [`ZENI_WINDOW_S`] on both sides and that
//!   window lies inside the trial with every sample present; its time is refined by the
//!   parabola through it and its two neighbours. A foot whose heel moves less than
//!   [`MIN_WALK_M`] back and forth relative to the sacrum is not walking: no marker events.

use serde::Serialize;
use talus_trial::Markers;

/// Default vertical-force threshold of a plate contact (N).
pub const PLATE_THRESHOLD_N: f64 = 20.0;
/// Shortest plate contact that is a step (s).
pub const MIN_CONTACT_S: f64 = 0.05;
/// Half-width of the window in which a Zeni extremum must be the extreme value (s): shorter
/// than half a stance (about 0.3 s at a slow walk), longer than the wobble of a heel marker.
pub const ZENI_WINDOW_S: f64 = 0.2;
/// Least excursion of the heel relative to the sacrum along the walking direction of a
/// walking foot (m): a step is about 0.5 m of it at a slow walk.
pub const MIN_WALK_M: f64 = 0.2;

/// Left or right foot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    Left,
    Right,
}

/// Foot strike (initial contact) or foot off (end of contact).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    FootStrike,
    FootOff,
}

/// One gait event.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Event {
    /// Time (s).
    pub time: f64,
    pub side: Side,
    pub kind: EventKind,
    /// Where it comes from: `plate <name>` or `markers (Zeni)`.
    pub source: String,
}

/// The events of one plate (vertical force `fy` at `time`) under the foot `side` (module
/// doc).
pub fn plate_events(
    time: &[f64],
    fy: &[f64],
    threshold: f64,
    side: Side,
    plate: &str,
) -> Vec<Event> {
    let n = time.len().min(fy.len());
    let crossing = |k: usize| {
        // Between samples k - 1 and k, where fy passes the threshold.
        let (f0, f1) = (fy[k - 1], fy[k]);
        let u = if f1 != f0 {
            (threshold - f0) / (f1 - f0)
        } else {
            0.5
        };
        time[k - 1] + u.clamp(0.0, 1.0) * (time[k] - time[k - 1])
    };
    let mut out = Vec::new();
    let mut k = 0;
    while k < n {
        // NaN counts as unloaded.
        if fy[k].partial_cmp(&threshold) != Some(std::cmp::Ordering::Greater) {
            k += 1;
            continue;
        }
        let first = k;
        while k < n && fy[k] > threshold {
            k += 1;
        }
        let strike = (first > 0).then(|| crossing(first));
        let off = (k < n).then(|| crossing(k));
        let start = strike.unwrap_or(time[first]);
        let end = off.unwrap_or(time[k - 1]);
        if end - start < MIN_CONTACT_S {
            continue;
        }
        let event = |time, kind| Event {
            time,
            side,
            kind,
            source: format!("plate {plate}"),
        };
        out.extend(strike.map(|t| event(t, EventKind::FootStrike)));
        out.extend(off.map(|t| event(t, EventKind::FootOff)));
    }
    out
}

/// The Zeni events of one foot (`heel`, `toe` and `sacrum` marker indices of `markers`),
/// module doc; empty when the trial is not walking.
pub fn zeni_events(
    markers: &Markers,
    heel: usize,
    toe: usize,
    sacrum: usize,
    side: Side,
) -> Vec<Event> {
    let n = markers.nframes();
    let time = markers.time();
    let present = |f: usize, m: usize| markers.position(f, m);
    let (mut dx, mut dz) = (0.0, 0.0);
    for f in 0..n {
        if let (Some(h), Some(t)) = (present(f, heel), present(f, toe)) {
            dx += t[0] - h[0];
            dz += t[2] - h[2];
        }
    }
    let len = (dx * dx + dz * dz).sqrt();
    if len.is_nan() || len <= 0.0 {
        return Vec::new();
    }
    let dir = [dx / len, dz / len];
    let ahead = |m: usize| -> Vec<Option<f64>> {
        (0..n)
            .map(|f| {
                let (p, s) = (present(f, m)?, present(f, sacrum)?);
                Some((p[0] - s[0]) * dir[0] + (p[2] - s[2]) * dir[1])
            })
            .collect()
    };
    let dt = if n > 1 {
        (time[n - 1] - time[0]) / (n - 1) as f64
    } else {
        1.0
    };
    let w = ((ZENI_WINDOW_S / dt).round() as usize).max(1);
    let heel_ahead: Vec<f64> = ahead(heel).into_iter().flatten().collect();
    let excursion = heel_ahead.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        - heel_ahead.iter().copied().fold(f64::INFINITY, f64::min);
    if excursion.is_nan() || excursion < MIN_WALK_M {
        return Vec::new();
    }
    let mut out = Vec::new();
    for (m, kind, sign) in [
        (heel, EventKind::FootStrike, 1.0),
        (toe, EventKind::FootOff, -1.0),
    ] {
        let v = ahead(m);
        for k in w..n.saturating_sub(w) {
            let window: Option<Vec<f64>> =
                (k - w..=k + w).map(|j| v[j].map(|x| sign * x)).collect();
            let Some(win) = window else {
                continue;
            };
            let c = win[w];
            // The extreme value of its window; of equal values the first.
            if win.iter().take(w).any(|&x| x >= c) || win.iter().skip(w + 1).any(|&x| x > c) {
                continue;
            }
            let (y0, y2) = (win[w - 1], win[w + 1]);
            let curv = y0 - 2.0 * c + y2;
            let shift = if curv < 0.0 {
                0.5 * (y0 - y2) / curv
            } else {
                0.0
            };
            out.push(Event {
                time: time[k] + shift.clamp(-0.5, 0.5) * 0.5 * (time[k + 1] - time[k - 1]),
                side,
                kind,
                source: "markers (Zeni)".into(),
            });
        }
    }
    out.sort_by(|a, b| a.time.total_cmp(&b.time));
    out
}

/// Plate events, and marker events of a foot and kind with no plate event of the same foot
/// and kind within `tolerance` (s): where a plate saw the foot, the plate's time stands.
pub fn combine(plates: &[Event], markers: &[Event], tolerance: f64) -> Vec<Event> {
    let mut out: Vec<Event> = plates.to_vec();
    for m in markers {
        let seen = plates
            .iter()
            .any(|p| p.side == m.side && p.kind == m.kind && (p.time - m.time).abs() <= tolerance);
        if !seen {
            out.push(m.clone());
        }
    }
    out.sort_by(|a, b| a.time.total_cmp(&b.time));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plate_crossings_are_interpolated_and_blips_dropped() {
        // 1 kHz; a ramp from 0 up through 20 N at t = 0.1025 s, a plateau, down through 20 N at
        // 0.6 s exactly; a 10 ms blip later.
        let time: Vec<f64> = (0..1000).map(|i| i as f64 * 1e-3).collect();
        let fy: Vec<f64> = time
            .iter()
            .map(|&t| {
                if (0.1..0.3).contains(&t) {
                    800.0 * (t - 0.1) + 18.0
                } else if (0.3..0.6).contains(&t) {
                    160.0 * (0.6 - t) / 0.3 * 3.0 + 20.0
                } else if (0.8..0.81).contains(&t) {
                    100.0
                } else {
                    0.0
                }
            })
            .collect();
        let ev = plate_events(&time, &fy, 20.0, Side::Right, "1");
        assert_eq!(ev.len(), 2, "{ev:?}");
        assert_eq!(ev[0].kind, EventKind::FootStrike);
        // 800 (t - 0.1) + 18 = 20 at t = 0.1025 (the ramp is linear: exact to rounding).
        assert!((ev[0].time - 0.1025).abs() < 1e-12, "{}", ev[0].time);
        assert_eq!(ev[1].kind, EventKind::FootOff);
        // The force falls to 20 N at t = 0.6 and to 0 at the next sample: crossing at 0.6.
        assert!((ev[1].time - 0.6).abs() < 1.5e-3, "{}", ev[1].time);
    }
}
