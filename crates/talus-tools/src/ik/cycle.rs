//! Gaps filled from the trial's own cycles (a "cyclic fill", as gait labs do by hand with a
//! donor cycle): walking and running repeat, so a coordinate that no marker determines for a
//! few tenths of a second is better known from the same coordinate one cycle earlier or later
//! than from the motion model's bridge, which knows only the frames at the two ends.
//!
//! After the smoother's backward pass ([`super::kalman`]):
//! 1. **Period.** On a uniformly sampled trial (every step within 1 % of the median), the
//!    cycle `T` is the lag `L` (0.4-2.5 s, at most half the trial) that minimises the
//!    normalised mismatch `D(L) = mean_c mean_k (q_c(k) - q_c(k - L))^2 / (2 var_c)` over the
//!    moving rotational coordinates (variance above (0.5 degree)^2) and the frames where both
//!    samples are determined by markers. `D` is about 1 for unrelated samples and 0 for an
//!    exact repetition; the trial is taken as cyclic when `D(T) <` [`CYCLIC_MISMATCH`]. A
//!    lag `T / 2` or `T / 3` whose mismatch is within 1.5 `D(T)` + 0.02 is taken instead (a
//!    multiple of the period matches as well as the period).
//! 2. **Donors.** For each gap (the frames where a set of coordinates is unobservable, grouped
//!    by identical runs), up to two donor lags: near `T` (the cycle before) and `-T` (the cycle
//!    after), else `2T` or `-2T`, each refined within +-10 % of `T` by the least mismatch of
//!    the coordinates the markers still determine, over the gap and
//!    [`ALIGN_WINDOW_S`] on each side (the stride-to-stride variation of timing). A donor
//!    must have the gap's coordinates determined over the whole gap and its edge frames.
//! 3. **Prediction.** The mean of the donors' smoothed q, qd and qdd, shifted by an offset
//!    that makes it meet the smoothed estimate at the frames just before and after the gap
//!    (linear in time between the two, so qd gets its slope; constant at a trial end).
//! 4. **Its uncertainty, from the trial.** The same prediction is made for gaps of the same
//!    length and kind placed every 50 ms at the same phase of the cycle (within
//!    [`PHASE_WINDOW`] of a period) wherever the coordinates are determined, and
//!    compared with the smoothed estimate there: at each position in the gap, for q, qd and
//!    qdd, the prediction's variance is the mean squared difference plus the mean smoothed
//!    variance there (the smoothed estimate is itself off the truth by about that much).
//!    Fewer than [`MIN_VALIDATIONS`] such gaps: no prediction.
//! 5. **Fusion.** In each gap frame the prediction `y` (variance `v'`) and the smoother's
//!    bridge or hold `m` (variance `v`) are combined by inverse-variance weights,
//!    `w = v' / (v + v')`, `w m + (1 - w) y`: where the bridge is sure (next to the gap's
//!    ends) it keeps its value, in the middle of a long gap the cycle's shape decides. Both
//!    lean on the frames at the gap's ends, so their errors are correlated: the variance is
//!    the bound that holds for any correlation, `(w sqrt(v) + (1 - w) sqrt(v'))^2` (not the
//!    smaller `v v' / (v + v')` of independent estimates). Where the two differ by more than
//!    3 SD of their difference (`(m - y)^2 > 9 (v + v')`) the bridge is dropped (`w = 0`): it
//!    extrapolates through a nonlinear model and can spin on, its variance does not say so;
//!    the prediction's variance was measured.
//!
//! A trial that is not cyclic (a single step, a static trial, a turn) or has no donor gets
//! no prediction: the bridge and its standard deviation stand, as before.

use nalgebra::DVector;

/// Shortest and longest cycle looked for (s).
pub const CYCLE_RANGE_S: (f64, f64) = (0.4, 2.5);
/// Largest normalised mismatch `D(T)` of a cyclic trial (module doc): 0.15 leaves out a
/// motion whose cycle-to-cycle differences carry more than 15 % of its variance.
pub const CYCLIC_MISMATCH: f64 = 0.5;
/// Donor lags are refined within this fraction of the period around each multiple of it.
pub const LAG_SEARCH: f64 = 0.1;
/// Frames on each side of a gap that align its donors (s).
pub const ALIGN_WINDOW_S: f64 = 0.1;
/// Validation gaps start within this fraction of a period of the gap's phase in the cycle
/// (either way): a gap across toe-off is scored on gaps across toe-off, not on mid-stance,
/// where the cycles differ less (on a 4 s trial of the KUL model, gaps of all phases gave
/// 84 % 2-SD coverage inside the gaps).
pub const PHASE_WINDOW: f64 = 0.25;
/// Fewest validation gaps for a prediction to be used.
pub const MIN_VALIDATIONS: usize = 10;
/// Spacing of the validation gaps (s).
const VALIDATION_STEP_S: f64 = 0.05;
/// A coordinate counts as moving (in the period and the alignment) above this variance
/// (rad^2: 0.5 degree squared).
const MOVING_VARIANCE: f64 =
    0.5 * 0.5 * (std::f64::consts::PI / 180.0) * (std::f64::consts::PI / 180.0);

/// The smoothed series the fill reads and writes: per frame the state `[q; qd; qdd]` (3 nf)
/// and the diagonal of its covariance, and per frame and free coordinate whether markers
/// determine it (`unobs`, row-major).
pub(crate) struct Estimates<'a> {
    pub nf: usize,
    pub xs: &'a mut [DVector<f64>],
    pub var: &'a mut [DVector<f64>],
    pub unobs: &'a [bool],
}

/// One gap filled from the cycles: its coordinates (free indices), frames `first..end`, the
/// donor lags (s; positive: an earlier cycle) and the number of validation gaps.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Filled {
    pub coordinates: Vec<usize>,
    pub first: usize,
    pub end: usize,
    pub lags_s: Vec<f64>,
    pub validations: usize,
}

/// A gap of a group of coordinates and the edges a prediction meets: `before` (frame
/// `first - 1` exists) and `after` (frame `end` exists).
#[derive(Debug, Clone, Copy)]
struct Span {
    first: usize,
    end: usize,
    before: bool,
    after: bool,
}

impl Span {
    fn at(first: usize, len: usize, like: Span) -> Span {
        Span {
            first,
            end: first + len,
            before: like.before,
            after: like.after,
        }
    }

    /// The frames a prediction reads: the gap and the edge frames it meets.
    fn reads(&self) -> std::ops::Range<usize> {
        self.first - usize::from(self.before)..self.end + usize::from(self.after)
    }
}

/// Prefix sums of the mismatch terms at one lag (see [`Reader::row`]).
struct Row {
    sum: Vec<f64>,
    count: Vec<usize>,
}

/// The rows of one group of gap coordinates, by lag (shared by the gaps of that group).
type Rows = std::collections::HashMap<isize, Row>;

struct Reader<'s, 'a> {
    s: &'s Estimates<'a>,
    frames: usize,
    /// Moving rotational coordinates and their variances.
    moving: Vec<(usize, f64)>,
    /// Per moving coordinate, its q over the frames divided by `sqrt(2 var)`, NaN where
    /// markers do not determine it (so that a difference with such a frame is NaN).
    scaled: Vec<Vec<f64>>,
}

impl<'s, 'a> Reader<'s, 'a> {
    fn new(s: &'s Estimates<'a>, frames: usize, rotational: &[bool]) -> Self {
        let moving = moving(s, frames, rotational);
        let scaled = moving
            .iter()
            .map(|&(c, v)| {
                let f = 1.0 / (2.0 * v).sqrt();
                (0..frames)
                    .map(|k| {
                        if s.unobs[k * s.nf + c] {
                            f64::NAN
                        } else {
                            s.xs[k][c] * f
                        }
                    })
                    .collect()
            })
            .collect();
        Reader {
            s,
            frames,
            moving,
            scaled,
        }
    }

    fn seen(&self, k: usize, i: usize) -> bool {
        !self.s.unobs[k * self.s.nf + i]
    }

    fn q(&self, k: usize, i: usize) -> f64 {
        self.s.xs[k][i]
    }

    /// Calls `f(k, d^2)` for every term `d^2 = (q_c(k) - q_c(k - lag))^2 / (2 var_c)` over
    /// `window` and the moving coordinates not in `skip` where both samples are determined.
    fn for_each_term(
        &self,
        window: std::ops::Range<usize>,
        lag: isize,
        skip: &[usize],
        mut f: impl FnMut(usize, f64),
    ) {
        let window = self.lagged(window, lag);
        for (&(c, _), a) in self.moving.iter().zip(&self.scaled) {
            if skip.contains(&c) {
                continue;
            }
            for k in window.clone() {
                let d = a[k] - a[k.wrapping_add_signed(-lag)];
                if d.is_finite() {
                    f(k, d * d);
                }
            }
        }
    }

    /// Sum and count of the terms of [`Reader::for_each_term`].
    fn mismatch(&self, window: std::ops::Range<usize>, lag: isize, skip: &[usize]) -> (f64, usize) {
        let (mut sum, mut count) = (0.0, 0);
        self.for_each_term(window, lag, skip, |_, d2| {
            sum += d2;
            count += 1;
        });
        (sum, count)
    }

    /// The frames `k` of `window` whose `k - lag` is a frame of the trial.
    fn lagged(&self, window: std::ops::Range<usize>, lag: isize) -> std::ops::Range<usize> {
        let lo = window.start.max(lag.max(0) as usize);
        let hi = window
            .end
            .min((self.frames as isize + lag.min(0)).max(0) as usize);
        lo..hi.max(lo)
    }

    /// The cycle in frames (module doc, step 1), or `None` for a trial that is not cyclic.
    fn period(&self, dt: f64) -> Option<usize> {
        let lo = (CYCLE_RANGE_S.0 / dt).round().max(2.0) as usize;
        let hi = ((CYCLE_RANGE_S.1 / dt).round() as usize).min(self.frames / 2);
        if self.moving.is_empty() || lo > hi {
            return None;
        }
        let d: Vec<f64> = (lo..=hi)
            .map(|l| {
                let (s, n) = self.mismatch(l..self.frames, l as isize, &[]);
                if n == 0 { f64::INFINITY } else { s / n as f64 }
            })
            .collect();
        let at = |l: usize| d[l - lo];
        let mut best = (lo..=hi).min_by(|&a, &b| at(a).total_cmp(&at(b)))?;
        for div in [3, 2] {
            let l0 = best as f64 / div as f64;
            let range = (l0 * 0.95).floor() as usize..=(l0 * 1.05).ceil() as usize;
            if let Some(l) = range
                .filter(|l| (lo..=hi).contains(l))
                .min_by(|&a, &b| at(a).total_cmp(&at(b)))
                && at(l) < 1.5 * at(best) + 0.02
            {
                best = l;
                break;
            }
        }
        (at(best) < CYCLIC_MISMATCH).then_some(best)
    }

    /// Prefix sums over the frames of the [`Reader::mismatch`] terms at `lag`, without the
    /// coordinates `skip`: the mismatch of any window is then two lookups.
    fn row(&self, lag: isize, skip: &[usize]) -> Row {
        let mut sum = vec![0.0; self.frames + 1];
        let mut count = vec![0; self.frames + 1];
        self.for_each_term(0..self.frames, lag, skip, |k, d2| {
            sum[k + 1] += d2;
            count[k + 1] += 1;
        });
        for k in 0..self.frames {
            sum[k + 1] += sum[k];
            count[k + 1] += count[k];
        }
        Row { sum, count }
    }

    /// The mean mismatch of `window` at `lag` without the coordinates `skip` (0 if nothing
    /// is compared), from the prefix sums of `rows` (computed on first use).
    fn window_cost(
        &self,
        rows: &mut Rows,
        window: &std::ops::Range<usize>,
        lag: isize,
        skip: &[usize],
    ) -> f64 {
        let row = rows.entry(lag).or_insert_with(|| self.row(lag, skip));
        let n = row.count[window.end] - row.count[window.start];
        if n == 0 {
            0.0
        } else {
            (row.sum[window.end] - row.sum[window.start]) / n as f64
        }
    }

    /// The donor lag near `base` for `span` of `group` (module doc, step 2): the lag of least
    /// mismatch within the search, or `None` when the group is not determined over the frames
    /// the prediction reads at that lag (a worse lag is not taken instead: the validation gaps
    /// would then score donors the real gap does not use).
    fn align(
        &self,
        rows: &mut Rows,
        span: Span,
        group: &[usize],
        (base, search, w): (isize, isize, usize),
    ) -> Option<isize> {
        let reads = span.reads();
        let window = span.first.saturating_sub(w)..(span.end + w).min(self.frames);
        let valid = |lag: isize| {
            reads.clone().all(|k| {
                k.checked_add_signed(-lag)
                    .filter(|&j| j < self.frames)
                    .is_some_and(|j| group.iter().all(|&c| self.seen(j, c)))
            })
        };
        let mut best: Option<(isize, f64)> = None;
        for step in 0..=2 * search {
            // base, base + 1, base - 1, base + 2, ...: a tie keeps the lag nearest the base.
            let off = if step % 2 == 1 {
                step / 2 + 1
            } else {
                -(step / 2)
            };
            let lag = base + off;
            if lag == 0 {
                continue;
            }
            let cost = self.window_cost(rows, &window, lag, group);
            if best.is_none_or(|(_, b)| cost < b) {
                best = Some((lag, cost));
            }
        }
        best.map(|(l, _)| l).filter(|&l| valid(l))
    }

    /// Donor lags of `span` for the multiples `ms` of `period` (all of them or `None`).
    fn donors(
        &self,
        rows: &mut Rows,
        span: Span,
        group: &[usize],
        (period, w): (usize, usize),
        ms: &[isize],
    ) -> Option<Vec<isize>> {
        let search = ((LAG_SEARCH * period as f64).round() as isize).max(1);
        ms.iter()
            .map(|&m| self.align(rows, span, group, (m * period as isize, search, w)))
            .collect()
    }

    /// The prediction of coordinate `c` over `span` from donor `lags`: per gap frame
    /// `[q, qd, qdd]` (module doc, step 3).
    fn predict(&self, span: Span, c: usize, lags: &[isize], time: &[f64]) -> Vec<[f64; 3]> {
        let nf = self.s.nf;
        let donor = |k: usize, b: usize| {
            lags.iter()
                .map(|&l| self.s.xs[k.checked_add_signed(-l).expect("valid donor")][b * nf + c])
                .sum::<f64>()
                / lags.len() as f64
        };
        let edge = |k: usize| (time[k], self.q(k, c) - donor(k, 0));
        let before = span.before.then(|| edge(span.first - 1));
        let after = span.after.then(|| edge(span.end));
        let (offset, slope): (Box<dyn Fn(f64) -> f64>, f64) = match (before, after) {
            (Some((ta, oa)), Some((tb, ob))) => {
                let s = (ob - oa) / (tb - ta);
                (Box::new(move |t| oa + s * (t - ta)), s)
            }
            (Some((_, o)), None) | (None, Some((_, o))) => (Box::new(move |_| o), 0.0),
            (None, None) => (Box::new(|_| 0.0), 0.0),
        };
        (span.first..span.end)
            .map(|k| {
                [
                    donor(k, 0) + offset(time[k]),
                    donor(k, 1) + slope,
                    donor(k, 2),
                ]
            })
            .collect()
    }
}

/// Moving rotational coordinates of `s` (over the frames where they are determined) and
/// their variances.
fn moving(s: &Estimates, frames: usize, rotational: &[bool]) -> Vec<(usize, f64)> {
    (0..s.nf)
        .filter(|&c| rotational[c])
        .filter_map(|c| {
            let v: Vec<f64> = (0..frames)
                .filter(|&k| !s.unobs[k * s.nf + c])
                .map(|k| s.xs[k][c])
                .collect();
            if v.len() < 2 {
                return None;
            }
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / v.len() as f64;
            (var > MOVING_VARIANCE).then_some((c, var))
        })
        .collect()
}

/// The gaps: per run of unobservable frames of a coordinate that markers determine somewhere,
/// the coordinates with exactly that run.
fn gaps(s: &Estimates, frames: usize) -> Vec<(Span, Vec<usize>)> {
    let mut out: Vec<(Span, Vec<usize>)> = Vec::new();
    for c in 0..s.nf {
        let unseen = |k: usize| s.unobs[k * s.nf + c];
        if (0..frames).all(unseen) {
            continue;
        }
        let mut k = 0;
        while k < frames {
            if !unseen(k) {
                k += 1;
                continue;
            }
            let first = k;
            while k < frames && unseen(k) {
                k += 1;
            }
            let span = Span {
                first,
                end: k,
                before: first > 0,
                after: k < frames,
            };
            match out.iter_mut().find(|(g, _)| g.first == first && g.end == k) {
                Some((_, group)) => group.push(c),
                None => out.push((span, vec![c])),
            }
        }
    }
    out
}

/// The median step of `time` if every step is within 1 % of it.
fn uniform_step(time: &[f64]) -> Option<f64> {
    let mut steps: Vec<f64> = time.windows(2).map(|w| w[1] - w[0]).collect();
    if steps.is_empty() {
        return None;
    }
    steps.sort_by(f64::total_cmp);
    let dt = steps[steps.len() / 2];
    (dt > 0.0 && steps.iter().all(|s| (s - dt).abs() <= 0.01 * dt)).then_some(dt)
}

/// Fills the gaps of `s` from the trial's cycles (module doc); returns what it filled.
/// `rotational[c]`: free coordinate `c` is an angle.
pub(crate) fn fill_gaps(s: &mut Estimates, time: &[f64], rotational: &[bool]) -> Vec<Filled> {
    let frames = time.len();
    let Some(dt) = uniform_step(time) else {
        return Vec::new();
    };
    let gap_list = gaps(s, frames);
    if gap_list.is_empty() {
        return Vec::new();
    }
    let reader = Reader::new(s, frames, rotational);
    let Some(period) = reader.period(dt) else {
        return Vec::new();
    };
    let w = (ALIGN_WINDOW_S / dt).round() as usize;
    let mut fills = Vec::new();
    let mut rows: std::collections::HashMap<Vec<usize>, Rows> = std::collections::HashMap::new();
    for (span, group) in gap_list {
        let cache = rows.entry(group.clone()).or_default();
        if let Some(f) = gap_fill(&reader, cache, span, &group, (period, w), time) {
            fills.push(f);
        }
    }
    let nf = s.nf;
    let mut filled = Vec::new();
    for (fill, predictions, variances) in fills {
        for (gi, &c) in fill.coordinates.iter().enumerate() {
            for (j, k) in (fill.first..fill.end).enumerate() {
                for b in 0..3 {
                    let (m, v) = (s.xs[k][b * nf + c], s.var[k][b * nf + c]);
                    let (y, vp) = (predictions[gi][j][b], variances[gi][j][b]);
                    if !(vp > 0.0 && v > 0.0) {
                        continue;
                    }
                    // Inverse-variance weights for the mean; for the variance the bound
                    // that holds whatever the two errors' correlation, (w sd + w' sd')^2:
                    // both estimates lean on the frames at the gap's ends.
                    // Beyond 3 SD of their difference they contradict each other: the bridge
                    // (an extrapolation through a nonlinear model that can spin on) is
                    // dropped, the prediction (whose variance was measured) kept.
                    let wb = if (m - y).powi(2) > 9.0 * (v + vp) {
                        0.0
                    } else {
                        vp / (v + vp)
                    };
                    s.xs[k][b * nf + c] = wb * m + (1.0 - wb) * y;
                    s.var[k][b * nf + c] = (wb * v.sqrt() + (1.0 - wb) * vp.sqrt()).powi(2);
                }
            }
        }
        filled.push(fill);
    }
    filled
}

/// Per coordinate of a group, per gap frame, `[q, qd, qdd]`.
type PerFrame3 = Vec<Vec<[f64; 3]>>;

/// The prediction of one gap and its variances from the validation gaps (module doc, steps
/// 2-4), or `None` without donors or enough validation gaps.
fn gap_fill(
    r: &Reader,
    rows: &mut Rows,
    span: Span,
    group: &[usize],
    (period, w): (usize, usize),
    time: &[f64],
) -> Option<(Filled, PerFrame3, PerFrame3)> {
    let dt = time[1] - time[0];
    let len = span.end - span.first;
    let mut ms = Vec::new();
    for m in [1, -1, 2, -2] {
        if ms.len() < 2 && r.donors(rows, span, group, (period, w), &[m]).is_some() {
            ms.push(m);
        }
    }
    if ms.is_empty() {
        return None;
    }
    let lags = r.donors(rows, span, group, (period, w), &ms)?;
    let predictions: PerFrame3 = group
        .iter()
        .map(|&c| r.predict(span, c, &lags, time))
        .collect();
    // Validation gaps of the same length and kind where the group is determined.
    let step = ((VALIDATION_STEP_S / dt).round() as usize).max(1);
    let mut ss: PerFrame3 = vec![vec![[0.0; 3]; len]; group.len()];
    let mut count = 0;
    let nf = r.s.nf;
    let mut p = usize::from(span.before);
    while p + len + usize::from(span.after) <= r.frames {
        let sim = Span::at(p, len, span);
        p += step;
        // Same phase of the cycle as the gap, within PHASE_WINDOW of a period.
        let phase = (sim.first as isize - span.first as isize).rem_euclid(period as isize) as f64;
        if phase.min(period as f64 - phase) > PHASE_WINDOW * period as f64 {
            continue;
        }
        if !sim.reads().all(|k| group.iter().all(|&c| r.seen(k, c))) {
            continue;
        }
        let Some(sim_lags) = r.donors(rows, sim, group, (period, w), &ms) else {
            continue;
        };
        for (gi, &c) in group.iter().enumerate() {
            for (j, pr) in r.predict(sim, c, &sim_lags, time).iter().enumerate() {
                for b in 0..3 {
                    let at = b * nf + c;
                    let e = pr[b] - r.s.xs[sim.first + j][at];
                    ss[gi][j][b] += e * e + r.s.var[sim.first + j][at];
                }
            }
        }
        count += 1;
    }
    if count < MIN_VALIDATIONS {
        return None;
    }
    for v in ss.iter_mut().flatten().flatten() {
        *v /= count as f64;
    }
    let fill = Filled {
        coordinates: group.to_vec(),
        first: span.first,
        end: span.end,
        lags_s: lags.iter().map(|&l| l as f64 * dt).collect(),
        validations: count,
    };
    Some((fill, predictions, ss))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cyclic series with a known answer: q(t) = sin(2 pi t / T) + 0.3 sin(6 pi t / T),
    /// one coordinate with a gap, a second one always determined (it aligns the donors).
    fn trial(
        frames: usize,
        dt: f64,
        period: f64,
        gap: std::ops::Range<usize>,
    ) -> (Vec<f64>, Vec<DVector<f64>>, Vec<bool>) {
        let nf = 2;
        let time: Vec<f64> = (0..frames).map(|k| k as f64 * dt).collect();
        let w = 2.0 * std::f64::consts::PI / period;
        let xs = time
            .iter()
            .map(|&t| {
                let q = (w * t).sin() + 0.3 * (3.0 * w * t).sin();
                let qd = w * (w * t).cos() + 0.9 * w * (3.0 * w * t).cos();
                let qdd = -w * w * (w * t).sin() - 2.7 * w * w * (3.0 * w * t).sin();
                let p = (w * t).cos();
                DVector::from_vec(vec![q, p, qd, -w * (w * t).sin(), qdd, -w * w * p])
            })
            .collect();
        let mut unobs = vec![false; frames * nf];
        for k in gap {
            unobs[k * nf] = true;
        }
        (time, xs, unobs)
    }

    #[test]
    fn a_gap_of_an_exact_cycle_is_filled_with_it() {
        let (frames, dt, period) = (1000, 0.01, 1.1);
        let gap = 400..450;
        let (time, truth, unobs) = trial(frames, dt, period, gap.clone());
        // The bridge: a wrong value with a large variance inside the gap.
        let mut xs = truth.clone();
        let mut var = vec![DVector::from_element(6, 1e-6); frames];
        for k in gap.clone() {
            xs[k][0] = 0.0;
            xs[k][2] = 0.0;
            xs[k][4] = 0.0;
            for b in [0, 2, 4] {
                var[k][b] = 1.0;
            }
        }
        let mut s = Estimates {
            nf: 2,
            xs: &mut xs,
            var: &mut var,
            unobs: &unobs,
        };
        let filled = fill_gaps(&mut s, &time, &[true, true]);
        assert_eq!(filled.len(), 1, "{filled:?}");
        let f = &filled[0];
        assert_eq!((f.coordinates.clone(), f.first, f.end), (vec![0], 400, 450));
        // The period is 110 frames exactly: the donors one cycle before and after.
        assert_eq!(f.lags_s.len(), 2);
        for (l, want) in f.lags_s.iter().zip([1.1, -1.1]) {
            assert!((l - want).abs() < 1e-9, "lag {l} s, want {want}");
        }
        assert!(f.validations >= MIN_VALIDATIONS);
        // An exact repetition: the validation differences vanish, so the prediction's
        // variance is the smoothed variance of the validation frames, 1e-6, against the
        // bridge's 1 (module doc, step 5). Where the bridge (0) and the truth differ by less
        // than 3 SD of the difference, the fused value is w 0 + (1 - w) truth with
        // w = 1e-6 / (1 + 1e-6) and variance (w 1 + (1 - w) 1e-3)^2; beyond (the qdd here,
        // up to 100 rad/s^2), the bridge is dropped: the truth, variance 1e-6. To rounding.
        let w: f64 = 1e-6 / (1.0 + 1e-6);
        let mut dropped = 0;
        for k in gap {
            for b in [0, 2, 4] {
                let t = truth[k][b];
                let (want, want_var) = if t * t > 9.0 * (1.0 + 1e-6) {
                    dropped += 1;
                    (t, 1e-6)
                } else {
                    ((1.0 - w) * t, (w + (1.0 - w) * 1e-3).powi(2))
                };
                assert!(
                    (xs[k][b] - want).abs() < 1e-12 * (1.0 + want.abs()),
                    "frame {k} component {b}: {} vs {want}",
                    xs[k][b]
                );
                assert!(
                    (var[k][b] - want_var).abs() < 1e-15,
                    "variance {} at frame {k}",
                    var[k][b]
                );
            }
        }
        // Both branches were exercised (q below 3 in size, qdd mostly above).
        assert!(dropped > 0 && dropped < 150, "{dropped} of 150 dropped");
    }

    #[test]
    fn a_motion_that_does_not_repeat_is_left_to_the_bridge() {
        let frames = 600;
        let time: Vec<f64> = (0..frames).map(|k| k as f64 * 0.01).collect();
        // A chirp: no lag makes it match itself.
        let mut xs: Vec<DVector<f64>> = time
            .iter()
            .map(|&t| {
                let q = (2.0 * t * t).sin();
                DVector::from_vec(vec![q, (3.0 * t * t).cos(), 0.0, 0.0, 0.0, 0.0])
            })
            .collect();
        let mut var = vec![DVector::from_element(6, 1.0); frames];
        let mut unobs = vec![false; frames * 2];
        for k in 300..340 {
            unobs[k * 2] = true;
        }
        let before = xs.clone();
        let mut s = Estimates {
            nf: 2,
            xs: &mut xs,
            var: &mut var,
            unobs: &unobs,
        };
        assert!(fill_gaps(&mut s, &time, &[true, true]).is_empty());
        assert_eq!(xs, before);
    }

    #[test]
    fn the_period_is_the_cycle_not_a_multiple_of_it() {
        let (time, xs, unobs) = trial(1200, 0.01, 0.9, 0..0);
        let mut xs = xs;
        let mut var = vec![DVector::from_element(6, 1.0); 1200];
        let s = Estimates {
            nf: 2,
            xs: &mut xs,
            var: &mut var,
            unobs: &unobs,
        };
        let r = Reader::new(&s, 1200, &[true, true]);
        assert_eq!(r.period(uniform_step(&time).unwrap()), Some(90));
    }
}
