//! The synthetic-truth benchmark of the IK methods, shared by `tests/kalman_benchmark.rs`
//! (a short trial, asserting the requirements) and `benches/kalman_truth.rs` (long trials,
//! printing the tables). What the truth is and where each choice comes from: the module doc
//! of `tests/kalman_benchmark.rs`.

// Each of the two targets uses a part of this file.
#![allow(dead_code)]

use std::path::Path;
use std::time::{Duration, Instant};

use talus_model::{Model, MotionType};
use talus_synth::{
    CurveSource, CycleSpec, FaultSettings, FaultyMarkers, GaitCycle, Gap, GapTarget, Rng,
    StrideVariation, faulty_markers,
};
use talus_tools::ik::{IkInput, IkMethod, IkSettings};
use talus_trial::{Series, Table, Trajectory};

/// The walk every truth is made from, relative to the shared folder.
pub const WALK: &str = "data/opensim/subject01_gait2354/std_ik/std_subject01_walk1_ik.mot";
/// The KUL foot model, relative to the shared folder.
pub const KUL: &str = "data/kul_foot/DetailedFootModel_MTparam.osim";
/// The environment variable naming a Rajagopal-type model file (not in the repository).
pub const RAJAGOPAL_ENV: &str = "TALUS_RAJAGOPAL";
/// Length of each end region (s).
pub const END_S: f64 = 0.1;
/// Cutoff of the low-pass filter applied to per-frame IK (Hz).
pub const CUTOFF_HZ: f64 = 6.0;
/// Order of each pass of that filter (run forward and backward: 4th-order zero-lag).
pub const FILTER_PASS_ORDER: usize = 2;

/// A model with the walking cycle on it.
pub struct Subject {
    /// Name in the tables.
    pub name: String,
    /// The model (its markers: the trial's).
    pub model: Model,
    /// The truth's cycle.
    pub cycle: GaitCycle,
}

/// The walk (a coordinate table, degrees).
pub fn walk(path: &Path) -> Table {
    talus_io::read_sto(path).expect("the walk's IK")
}

/// The KUL foot model with the cycle of [`CycleSpec::subject01_walk1`].
pub fn kul_subject(model_path: &Path, walk: &Table) -> Subject {
    let model = talus_osim::load_model(model_path)
        .expect("KUL foot model")
        .model;
    let cycle = GaitCycle::new(&model, walk, &CycleSpec::subject01_walk1()).expect("the walk fits");
    Subject {
        name: "KUL foot (47 coordinates, 90 markers)".into(),
        model,
        cycle,
    }
}

/// A Rajagopal-type model (Rajagopal et al. 2016) with the cycle of
/// [`CycleSpec::subject01_walk1`], knees counted the other way (flexion positive, range 0 to
/// 120 degrees: the walk's knee negated, plus 3 degrees so that its fullest extension, 0.8
/// degree beyond straight, stays inside the range). Its joint-centre and tibial-plateau
/// markers (names ending in `JC`, containing `tibial_plateau`) are points computed from
/// other markers in a lab, not measured: left out of the trial.
pub fn rajagopal_subject(model_path: &Path, walk: &Table) -> Subject {
    let full = talus_osim::load_model(model_path)
        .expect("Rajagopal model")
        .model;
    let markers = full
        .markers()
        .iter()
        .filter(|m| !m.name.ends_with("JC") && !m.name.contains("tibial_plateau"))
        .cloned()
        .collect();
    let model = full.with_markers(markers);
    let mut spec = CycleSpec::subject01_walk1();
    for side in ["r", "l"] {
        spec.sources.push((
            format!("knee_angle_{side}"),
            CurveSource::Reference {
                column: format!("knee_angle_{side}"),
                scale: -1.0,
                offset: 3f64.to_radians(),
            },
        ));
    }
    let cycle = GaitCycle::new(&model, walk, &spec).expect("the walk fits");
    let name = format!(
        "Rajagopal 2016 ({} coordinates, {} markers)",
        model.nq(),
        model.markers().len()
    );
    Subject { name, model, cycle }
}

/// What one trial of a case has.
#[derive(Debug, Clone)]
pub struct Case {
    /// Trial length (s) and sampling rate (Hz).
    pub duration_s: f64,
    /// Sampling rate (Hz).
    pub rate_hz: f64,
    /// Noise seeds, one trial each.
    pub seeds: Vec<u64>,
    /// Marker noise SD per axis (m).
    pub noise_m: f64,
    /// Fraction of samples that are outliers.
    pub outlier_fraction: f64,
    /// Outlier displacement (m).
    pub outlier_m: f64,
    /// Single-marker gaps per trial: candidates (marker names) and lengths range (s).
    pub marker_gaps: (usize, Vec<String>, (f64, f64)),
    /// Whole-segment gaps per trial: candidates (body names), taken in turn across seeds and
    /// gaps, and lengths range (s).
    pub segment_gaps: (usize, Vec<String>, (f64, f64)),
    /// Stride-to-stride variation of the truth (seeded by the trial's seed); `None`: every
    /// cycle the same.
    pub variation: Option<StrideVariation>,
}

impl Case {
    /// The gaps of trial `i` (seed `seed`): segment `j` of trial `i` is candidate
    /// `(i * count + j) mod len` (so the seeds take the candidates in turn); markers are
    /// drawn uniformly; lengths uniform in their range; each placed uniformly inside the
    /// trial less the end regions and 50 ms (so that the regions do not mix).
    pub fn gaps(&self, i: usize, seed: u64) -> Vec<Gap> {
        let mut rng = Rng::new(seed ^ 0x5EED_6A95);
        let window = (END_S + 0.05, self.duration_s - END_S - 0.05);
        let mut gaps = Vec::new();
        let length = |rng: &mut Rng, (lo, hi): (f64, f64)| lo + (hi - lo) * rng.uniform();
        let (n, bodies, lengths) = &self.segment_gaps;
        for j in 0..*n {
            let body = bodies[(i * n + j) % bodies.len()].clone();
            let len = length(&mut rng, *lengths);
            gaps.push(Gap::random(GapTarget::Body(body), len, window, &mut rng));
        }
        let (n, markers, lengths) = &self.marker_gaps;
        for _ in 0..*n {
            let m = markers
                [((rng.uniform() * markers.len() as f64) as usize).min(markers.len() - 1)]
            .clone();
            let len = length(&mut rng, *lengths);
            gaps.push(Gap::random(GapTarget::Marker(m), len, window, &mut rng));
        }
        gaps
    }

    /// The frame times (s): `round(duration * rate)` frames from 0 (a right heel strike).
    pub fn time(&self) -> Vec<f64> {
        let n = (self.duration_s * self.rate_hz).round() as usize;
        (0..n).map(|i| i as f64 / self.rate_hz).collect()
    }
}

/// The three regions of a trial and all of it.
pub const REGIONS: [&str; 4] = ["outside gaps", "inside gaps", "ends", "all"];
/// The methods compared.
pub const METHODS: [&str; 4] = [
    "per-frame IK (raw, FD)",
    "per-frame IK + 6 Hz (FD)",
    "Kalman smoother",
    "(smoother 2-SD coverage)",
];

/// Sum of squares, count and largest absolute value of errors, and where that is (sample
/// index, frame-major).
#[derive(Debug, Clone, Copy, Default)]
pub struct Acc {
    pub ss: f64,
    pub n: usize,
    pub max: f64,
    pub at: usize,
}

impl Acc {
    fn add(&mut self, e: f64, at: usize) {
        self.ss += e * e;
        self.n += 1;
        if e.abs() > self.max {
            self.max = e.abs();
            self.at = at;
        }
    }
    pub fn rms(&self) -> f64 {
        if self.n == 0 {
            f64::NAN
        } else {
            (self.ss / self.n as f64).sqrt()
        }
    }
}

/// Errors of one method in one trial: `[series][region]`, series q (rotational, deg),
/// qd (deg/s), qdd (deg/s^2), q (translational, mm).
pub type Errors = [[Acc; 4]; 4];

/// One trial's figures.
#[derive(Debug, Clone)]
pub struct TrialResult {
    /// Per method (raw, filtered, smoother).
    pub errors: [Errors; 3],
    /// Smoother: `[series q, qd, qdd][region]` (within 2 SD, samples).
    pub coverage: [[(usize, usize); 4]; 3],
    /// Wall time of the smoother's run.
    pub smoother_time: Duration,
    /// Wall time of per-frame IK.
    pub frame_time: Duration,
    /// The smoother's mean IEKF iterations per frame.
    pub smoother_iterations: f64,
    /// Frames.
    pub frames: usize,
    /// Outlier samples, gap samples.
    pub faults: (usize, usize),
}

/// Coordinates scored: free (not locked, prescribed or a coupler's dependent) and moving a
/// body that carries a marker; `(rotational, translational)` index lists.
pub fn scored(model: &Model) -> (Vec<usize>, Vec<usize>) {
    let mut moved = vec![false; model.nq()];
    for m in model.markers() {
        for c in model.support(m.body) {
            moved[c.index()] = true;
        }
    }
    let dependent: Vec<usize> = model
        .couplers()
        .iter()
        .filter(|c| c.enforced)
        .map(|c| c.dependent.index())
        .collect();
    let (mut rot, mut trans) = (Vec::new(), Vec::new());
    for (k, c) in model.coordinates().iter().enumerate() {
        if c.locked || c.prescribed.is_some() || dependent.contains(&k) || !moved[k] {
            continue;
        }
        match c.motion_type {
            MotionType::Rotational => rot.push(k),
            MotionType::Translational => trans.push(k),
            MotionType::Coupled => {}
        }
    }
    (rot, trans)
}

/// Zero-lag low-pass of every column of frame-major `q` (`nq` columns).
fn filtered(q: &[f64], nq: usize, rate: f64) -> Vec<f64> {
    let n = q.len() / nq;
    let mut out = vec![0.0; q.len()];
    for k in 0..nq {
        let col: Vec<f64> = (0..n).map(|f| q[f * nq + k]).collect();
        let y = talus_signal::butterworth_filtfilt(&col, rate, CUTOFF_HZ, FILTER_PASS_ORDER)
            .expect("filter");
        for f in 0..n {
            out[f * nq + k] = y[f];
        }
    }
    out
}

/// First and second derivatives of every column by finite differences: central inside,
/// second-order one-sided at the first and last frames (`(-3 x0 + 4 x1 - x2) / 2h`,
/// `(2 x0 - 5 x1 + 4 x2 - x3) / h^2`, mirrored at the end).
pub fn differences(q: &[f64], nq: usize, dt: f64) -> (Vec<f64>, Vec<f64>) {
    let n = q.len() / nq;
    let (mut d1, mut d2) = (vec![0.0; q.len()], vec![0.0; q.len()]);
    let x = |f: usize, k: usize| q[f * nq + k];
    for k in 0..nq {
        for f in 1..n - 1 {
            d1[f * nq + k] = (x(f + 1, k) - x(f - 1, k)) / (2.0 * dt);
            d2[f * nq + k] = (x(f + 1, k) - 2.0 * x(f, k) + x(f - 1, k)) / (dt * dt);
        }
        let (a, b) = (0, n - 1);
        d1[a * nq + k] = (-3.0 * x(a, k) + 4.0 * x(a + 1, k) - x(a + 2, k)) / (2.0 * dt);
        d1[b * nq + k] = (3.0 * x(b, k) - 4.0 * x(b - 1, k) + x(b - 2, k)) / (2.0 * dt);
        d2[a * nq + k] =
            (2.0 * x(a, k) - 5.0 * x(a + 1, k) + 4.0 * x(a + 2, k) - x(a + 3, k)) / (dt * dt);
        d2[b * nq + k] =
            (2.0 * x(b, k) - 5.0 * x(b - 1, k) + 4.0 * x(b - 2, k) - x(b - 3, k)) / (dt * dt);
    }
    (d1, d2)
}

/// Region of each (frame, coordinate), frame-major: 0 outside gaps, 1 inside, 2 ends (the
/// first and last [`END_S`], whatever the gaps).
fn regions(time: &[f64], in_gap: &[bool], nq: usize) -> Vec<usize> {
    let (t0, t1) = (time[0], time[time.len() - 1]);
    let mut r = vec![0; in_gap.len()];
    for (f, &t) in time.iter().enumerate() {
        for k in 0..nq {
            // 1e-9 s: so that round-off in the times does not add a frame at one end.
            r[f * nq + k] = if t - t0 < END_S - 1e-9 || t1 - t < END_S - 1e-9 {
                2
            } else if in_gap[f * nq + k] {
                1
            } else {
                0
            };
        }
    }
    r
}

/// Errors of estimates `[q, qd, qdd]` against the truth.
fn errors(
    est: [&[f64]; 3],
    truth: [&[f64]; 3],
    region: &[usize],
    (rot, trans): (&[usize], &[usize]),
    nq: usize,
) -> Errors {
    let mut e = Errors::default();
    for (i, &r) in region.iter().enumerate() {
        let k = i % nq;
        if rot.contains(&k) {
            for s in 0..3 {
                let d = (est[s][i] - truth[s][i]).to_degrees();
                e[s][r].add(d, i);
                e[s][3].add(d, i);
            }
        } else if trans.contains(&k) {
            let d = 1e3 * (est[0][i] - truth[0][i]);
            e[3][r].add(d, i);
            e[3][3].add(d, i);
        }
    }
    e
}

/// One trial: the truth on `time`, its faulty markers, the three methods and their figures.
pub fn run_trial(subject: &Subject, case: &Case, i: usize, seed: u64) -> TrialResult {
    let model = &subject.model;
    let nq = model.nq();
    let time = case.time();
    let truth = match &case.variation {
        Some(v) => subject.cycle.trajectory_varied(
            model,
            time.clone(),
            &StrideVariation { seed, ..v.clone() },
        ),
        None => subject.cycle.trajectory(model, time.clone()),
    }
    .expect("truth");
    let settings = FaultSettings {
        noise_m: case.noise_m,
        outlier_fraction: case.outlier_fraction,
        outlier_m: case.outlier_m,
        gaps: case.gaps(i, seed),
        seed,
    };
    let fm: FaultyMarkers = faulty_markers(model, &truth, &settings).expect("faults");
    let input = IkInput {
        markers: &fm.markers,
        coordinates: None,
    };
    let start = Instant::now();
    let frame = talus_tools::ik::run(model, &input, &IkSettings::default()).expect("frame IK");
    let frame_time = start.elapsed();
    let kalman_settings = IkSettings {
        method: IkMethod::Kalman,
        ..IkSettings::default()
    };
    let start = Instant::now();
    let kal = talus_tools::ik::run(model, &input, &kalman_settings).expect("smoother");
    let smoother_time = start.elapsed();
    let scored = scored(model);
    let region = regions(&time, &fm.coordinates_in_gaps(model), nq);
    let series = |t: &Trajectory, s: Series| t.series(s).expect("series").to_vec();
    let tq = [
        series(&truth, Series::Q),
        series(&truth, Series::Qd),
        series(&truth, Series::Qdd),
    ];
    let tref = [&tq[0][..], &tq[1][..], &tq[2][..]];
    let dt = 1.0 / case.rate_hz;
    let raw = series(&frame.trajectory, Series::Q);
    let (rd, rdd) = differences(&raw, nq, dt);
    let filt = filtered(&raw, nq, case.rate_hz);
    let (fd, fdd) = differences(&filt, nq, dt);
    let kq = [Series::Q, Series::Qd, Series::Qdd].map(|s| series(&kal.trajectory, s));
    let ksd = [Series::QStd, Series::QdStd, Series::QddStd].map(|s| series(&kal.trajectory, s));
    let sc = (&scored.0[..], &scored.1[..]);
    let errs = [
        errors([&raw, &rd, &rdd], tref, &region, sc, nq),
        errors([&filt, &fd, &fdd], tref, &region, sc, nq),
        errors([&kq[0], &kq[1], &kq[2]], tref, &region, sc, nq),
    ];
    let mut coverage = [[(0, 0); 4]; 3];
    for (i, &r) in region.iter().enumerate() {
        if !scored.0.contains(&(i % nq)) {
            continue;
        }
        for s in 0..3 {
            let inside = usize::from((kq[s][i] - tref[s][i]).abs() < 2.0 * ksd[s][i]);
            for c in [r, 3] {
                coverage[s][c].0 += inside;
                coverage[s][c].1 += 1;
            }
        }
    }
    TrialResult {
        errors: errs,
        coverage,
        smoother_time,
        frame_time,
        smoother_iterations: kal
            .per_frame
            .iter()
            .map(|d| d.iterations as f64)
            .sum::<f64>()
            / kal.per_frame.len() as f64,
        frames: time.len(),
        faults: (
            fm.outliers.iter().filter(|&&o| o).count(),
            fm.gaps.iter().filter(|&&g| g).count(),
        ),
    }
}

/// A case's figures over its seeds: RMS the mean over the seeds (those with samples in the
/// region), max the largest over them, coverage the mean of the seeds' fractions.
#[derive(Debug, Clone)]
pub struct Summary {
    /// `[method][series][region]` (mean RMS, max).
    pub errors: [[[(f64, f64); 4]; 4]; 3],
    /// `[series][region]` mean fraction within 2 SD.
    pub coverage: [[f64; 4]; 3],
    /// The trials.
    pub trials: Vec<TrialResult>,
}

/// Runs every seed of `case` on `subject`.
pub fn run_case(subject: &Subject, case: &Case) -> Summary {
    let trials: Vec<TrialResult> = case
        .seeds
        .iter()
        .enumerate()
        .map(|(i, &s)| run_trial(subject, case, i, s))
        .collect();
    let mut errors = [[[(f64::NAN, f64::NAN); 4]; 4]; 3];
    let mut coverage = [[f64::NAN; 4]; 3];
    let mean = |v: Vec<f64>| {
        if v.is_empty() {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    for m in 0..3 {
        for s in 0..4 {
            for r in 0..4 {
                let with: Vec<&Acc> = trials
                    .iter()
                    .map(|t| &t.errors[m][s][r])
                    .filter(|a| a.n > 0)
                    .collect();
                errors[m][s][r] = (
                    mean(with.iter().map(|a| a.rms()).collect()),
                    with.iter().map(|a| a.max).fold(f64::NAN, f64::max),
                );
            }
        }
    }
    for s in 0..3 {
        for r in 0..4 {
            coverage[s][r] = mean(
                trials
                    .iter()
                    .map(|t| t.coverage[s][r])
                    .filter(|c| c.1 > 0)
                    .map(|(k, n)| k as f64 / n as f64)
                    .collect(),
            );
        }
    }
    Summary {
        errors,
        coverage,
        trials,
    }
}

/// The summary as a markdown table (one row per method and region), with a heading line.
pub fn markdown(title: &str, s: &Summary) -> String {
    let mut out = format!(
        "{title}\n\n| method | region | q RMS (deg) | q max | qd RMS (deg/s) | qd max | qdd RMS (deg/s^2) | qdd max | transl. RMS (mm) | transl. max |\n|---|---|---|---|---|---|---|---|---|---|\n"
    );
    for (m, name) in METHODS.iter().take(3).enumerate() {
        for (r, region) in REGIONS.iter().enumerate() {
            out.push_str(&format!("| {name} | {region} |"));
            for series in 0..4 {
                let (rms, max) = s.errors[m][series][r];
                out.push_str(&format!(" {} | {} |", fig(rms), fig(max)));
            }
            out.push('\n');
        }
    }
    for (r, region) in REGIONS.iter().enumerate() {
        out.push_str(&format!("| {} | {region} |", METHODS[3]));
        for series in 0..3 {
            out.push_str(&format!(" {:.1} % | |", 100.0 * s.coverage[series][r]));
        }
        out.push_str(" | |\n");
    }
    let samples = |r: usize| s.trials.iter().map(|t| t.errors[2][0][r].n).sum::<usize>();
    out.push_str(&format!(
        "\nRotational samples scored (all seeds): outside gaps {}, inside gaps {}, ends {}. RMS: mean over {} seeds; max: largest over them; coverage: mean over seeds of the fraction of |error| < 2 QStd (QdStd, QddStd).\n",
        samples(0),
        samples(1),
        samples(2),
        s.trials.len()
    ));
    out
}

/// Where each method's largest rotational q error of each region is: coordinate, seed,
/// time, error (one line per method and region).
pub fn worst_q(subject: &Subject, case: &Case, s: &Summary) -> String {
    let nq = subject.model.nq();
    let mut out = String::from("Largest q error (coordinate, seed, time):\n");
    for (m, name) in METHODS.iter().take(3).enumerate() {
        for (r, region) in REGIONS.iter().take(3).enumerate() {
            let best = s
                .trials
                .iter()
                .zip(&case.seeds)
                .filter(|(t, _)| t.errors[m][0][r].n > 0)
                .max_by(|a, b| a.0.errors[m][0][r].max.total_cmp(&b.0.errors[m][0][r].max));
            if let Some((t, seed)) = best {
                let a = t.errors[m][0][r];
                out.push_str(&format!(
                    "  {name}, {region}: {:.2} deg, {} (seed {seed}, t = {:.2} s)\n",
                    a.max,
                    subject.model.coordinates()[a.at % nq].name,
                    (a.at / nq) as f64 / case.rate_hz
                ));
            }
        }
    }
    out
}

/// A figure with three significant digits (NaN: `-`).
fn fig(v: f64) -> String {
    if v.is_nan() {
        "-".into()
    } else if v.abs() >= 100.0 {
        format!("{v:.0}")
    } else if v.abs() >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

/// The requirements of the benchmark, as failure messages (empty: all met): in each region
/// the smoother's RMS error of q, qd and qdd below the filtered per-frame IK's; its largest
/// q error below 10 degrees in every region; its 2-SD coverage of q (all samples) within
/// 90-97 %.
pub fn requirements(s: &Summary) -> Vec<String> {
    // NaN (a region without samples) compares as nothing: not a pass.
    let mut fail = Vec::new();
    let series = ["q", "qd", "qdd"];
    for r in 0..3 {
        for (k, name) in series.iter().enumerate() {
            let (filt, kal) = (s.errors[1][k][r].0, s.errors[2][k][r].0);
            if kal.partial_cmp(&filt) != Some(std::cmp::Ordering::Less) {
                fail.push(format!(
                    "{name} RMS {}: smoother {kal:.4} not below filtered per-frame IK {filt:.4}",
                    REGIONS[r]
                ));
            }
        }
        let max = s.errors[2][0][r].1;
        if max.partial_cmp(&10.0) != Some(std::cmp::Ordering::Less) {
            fail.push(format!(
                "largest smoother q error {}: {max:.2} deg, not below 10",
                REGIONS[r]
            ));
        }
    }
    let c = s.coverage[0][3];
    if !(0.90..=0.97).contains(&c) {
        fail.push(format!(
            "2-SD coverage of q {:.1} %, not within 90-97 %",
            100.0 * c
        ));
    }
    fail
}
