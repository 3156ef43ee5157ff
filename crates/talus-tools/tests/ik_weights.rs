//! IMD marker weights (thesis 3.4.1, fig. 3.12): one test per branch, on constructed marker
//! motions whose inter-marker distances are known exactly.
//!
//! Construction: `n` markers on one segment, on its x axis at 5 cm spacing. The segment moves
//! rigidly (a rotation about a tilted axis and a translation that change every frame, which
//! leave every distance unchanged); on top of that, in frame `k + 1` only marker `k` slides
//! by `d_k` along the segment's x axis (skin motion). The distance of a pair `(j, k)` takes
//! the values `D`, `D + d_k` and `D - d_j` (`d < 5 cm`), so its IMD (max - min) is
//! `d_j + d_k` exactly, and a marker's IMD, the mean over its `n - 1` pairs, is
//! `d_k + (S - d_k) / (n - 1)` with `S = sum d`. Inverting: for wanted marker IMDs `m_k`,
//! `S = sum m / 2` and `d_k = ((n - 1) m_k - S) / (n - 2)`.
//!
//! Expected weights are the lines of fig. 3.12 written out in the test with the numbers of
//! the thesis (w in [0.25, 2], upper limit U = 2 cm) and the module's documented choice
//! `w_mid = 1.125` at the segment average.

use talus_io::Trc;
use talus_model::{
    CoordinateSpec, JointSpec, JointType, Mat3, Model, ModelBuilder, MotionType, Transform, Vec3,
};
use talus_tools::ik::{
    IkTasks, ImdCase, ImdWeightSettings, TaskSpec, apply_weights, imd_weight, imd_weights,
};

const W_MIN: f64 = 0.25;
const W_MAX: f64 = 2.0;
const W_MID: f64 = 1.125;
const U: f64 = 0.02;
/// Distances are sums of squares of O(0.1 m) coordinates: rounding ~1e-16 m; 1e-12 m
/// leaves room for the rotations while catching any wrong pair or mean (>= 1e-4 m).
const IMD_TOL: f64 = 1e-12;
/// Weights are linear in the IMD with slopes <= 0.875 / 0.004 m; 1e-9 covers IMD_TOL.
const W_TOL: f64 = 1e-9;

/// One segment "seg" (free joint) with markers M0..M(n-1) on its x axis, and a second body
/// "other" with two markers (so per-segment grouping is exercised).
fn model(n: usize) -> Model {
    let mut mb = ModelBuilder::new("imd");
    for b in ["seg", "other"] {
        mb.add_body(b, 1.0, Vec3::zeros(), Mat3::identity() * 0.01);
    }
    let c = |n: &str, t: MotionType| CoordinateSpec::new(n, t);
    for (j, b) in [("free_seg", "seg"), ("free_other", "other")] {
        let r = MotionType::Rotational;
        let t = MotionType::Translational;
        mb.add_joint(
            JointSpec::standard(
                j,
                JointType::Free,
                "ground",
                Transform::identity(),
                b,
                Transform::identity(),
                vec![
                    c(&format!("{j}_rx"), r),
                    c(&format!("{j}_ry"), r),
                    c(&format!("{j}_rz"), r),
                    c(&format!("{j}_tx"), t),
                    c(&format!("{j}_ty"), t),
                    c(&format!("{j}_tz"), t),
                ],
            )
            .expect("joint"),
        );
    }
    for k in 0..n {
        mb.add_marker(
            format!("M{k}"),
            "seg",
            Vec3::new(0.05 * k as f64, 0.0, 0.0),
            false,
        );
    }
    mb.add_marker("O0", "other", Vec3::new(0.0, 0.0, 0.0), false);
    mb.add_marker("O1", "other", Vec3::new(0.0, 0.1, 0.0), false);
    mb.build().expect("model")
}

/// Slides `d_k` for wanted marker IMDs `m` (see the module doc).
fn slides_for(m: &[f64]) -> Vec<f64> {
    let n = m.len() as f64;
    let s = m.iter().sum::<f64>() / 2.0;
    let d: Vec<f64> = m
        .iter()
        .map(|mk| ((n - 1.0) * mk - s) / (n - 2.0))
        .collect();
    assert!(
        d.iter().all(|&v| (0.0..0.05).contains(&v)),
        "constructible: 0 <= d < spacing, {d:?}"
    );
    d
}

/// Rotation about a fixed tilted axis by angle `a`.
fn rot(a: f64) -> Mat3 {
    let axis = nalgebra::Unit::new_normalize(Vec3::new(0.3, 1.0, -0.4));
    *nalgebra::Rotation3::from_axis_angle(&axis, a).matrix()
}

/// The trial: 2 (n + 1) frames (the slide pattern twice, under different rigid poses); the
/// markers of "other" move rigidly only (IMD 0). `hide`: (marker, frames) made NaN.
fn trial(d: &[f64], hide: &[(usize, Vec<usize>)]) -> Trc {
    let n = d.len();
    let mut names: Vec<String> = (0..n).map(|k| format!("M{k}")).collect();
    names.extend(["O0".to_string(), "O1".to_string()]);
    let nm = names.len();
    let nfr = 2 * (n + 1);
    let mut positions = Vec::with_capacity(nfr * nm);
    for f in 0..nfr {
        let r = rot(0.2 * f as f64);
        let p = Vec3::new(0.5 + 0.01 * f as f64, 0.9, -0.1 * f as f64);
        let moving = f % (n + 1);
        for k in 0..n {
            let slide = if moving == k + 1 { d[k] } else { 0.0 };
            let local = Vec3::new(0.05 * k as f64 + slide, 0.0, 0.0);
            let x = r * local + p;
            positions.push([x.x, x.y, x.z]);
        }
        for local in [Vec3::zeros(), Vec3::new(0.0, 0.1, 0.0)] {
            let x = r.transpose() * local + p;
            positions.push([x.x, x.y, x.z]);
        }
    }
    for (m, frames) in hide {
        for &f in frames {
            positions[f * nm + m] = [f64::NAN; 3];
        }
    }
    Trc {
        marker_names: names,
        data_rate: 100.0,
        camera_rate: 100.0,
        units_original: "m".into(),
        frame_numbers: (1..=nfr as i64).collect(),
        time: (0..nfr).map(|i| i as f64 / 100.0).collect(),
        positions,
        ..Trc::default()
    }
}

/// Blue line: w_max at IMD 0 down to w_mid at the segment average `a`.
fn blue(m: f64, a: f64) -> f64 {
    W_MAX - (W_MAX - W_MID) * m / a
}

/// Runs the weights for wanted marker IMDs and checks IMDs, mean and max; returns them.
fn run(wanted: &[f64]) -> (IkTasks, Vec<talus_tools::ik::MarkerImd>) {
    let d = slides_for(wanted);
    let model = model(wanted.len());
    let trc = trial(&d, &[]);
    let tasks = IkTasks::new(&model, &trc.marker_names, &TaskSpec::default()).expect("tasks");
    let w = imd_weights(
        &model,
        &tasks,
        &trc.to_markers("trial").expect("markers"),
        0..trc.nframes(),
        &ImdWeightSettings::default(),
    );
    let seg: Vec<_> = w.iter().filter(|m| m.name.starts_with('M')).collect();
    assert_eq!(seg.len(), wanted.len(), "one entry per segment marker");
    let mean = wanted.iter().sum::<f64>() / wanted.len() as f64;
    let max = wanted.iter().copied().fold(0.0, f64::max);
    for (k, m) in seg.iter().enumerate() {
        assert_eq!(m.name, format!("M{k}"), "task order");
        assert!(
            (m.imd - wanted[k]).abs() < IMD_TOL,
            "{}: IMD {} wanted {}",
            m.name,
            m.imd,
            wanted[k]
        );
        assert!((m.segment_mean - mean).abs() < IMD_TOL, "segment mean");
        assert!((m.segment_max - max).abs() < IMD_TOL, "segment max");
    }
    // The rigid body "other": both markers have IMD 0 (rigid motion keeps distances).
    for m in w.iter().filter(|m| m.name.starts_with('O')) {
        assert!(m.imd.abs() < IMD_TOL, "{}: rigid pair has IMD 0", m.name);
    }
    (tasks, w)
}

fn check(w: &[talus_tools::ik::MarkerImd], k: usize, case: ImdCase, weight: f64) {
    let m = &w[k];
    assert_eq!(m.case, Some(case), "{}: case", m.name);
    assert!(
        (m.weight - weight).abs() < W_TOL,
        "{}: weight {} expected {}",
        m.name,
        m.weight,
        weight
    );
    assert!(
        (W_MIN..=W_MAX).contains(&m.weight),
        "{}: weight within [0.25, 2]",
        m.name
    );
}

/// Segment max > 2 cm, average below it: blue below the average, red from w_mid at the
/// average down to w_min at U, w_min beyond U.
#[test]
fn red_and_blue_when_segment_max_exceeds_upper_limit() {
    let wanted = [0.010, 0.012, 0.014, 0.018, 0.026];
    let (_, w) = run(&wanted);
    let a = 0.016;
    for k in 0..3 {
        check(&w, k, ImdCase::Blue, blue(wanted[k], a));
    }
    // Halfway between a = 1.6 cm and U = 2 cm: halfway between w_mid and w_min.
    check(&w, 3, ImdCase::Red, W_MID - (W_MID - W_MIN) * 0.5);
    check(&w, 4, ImdCase::Red, W_MIN);
}

/// Segment max <= 2 cm: blue below the average, green from w_mid at the average down to
/// w_min at the segment's max.
#[test]
fn green_and_blue_when_segment_max_within_upper_limit() {
    let wanted = [0.005, 0.006, 0.007, 0.010, 0.012];
    let (_, w) = run(&wanted);
    let a = 0.008;
    for k in 0..3 {
        check(&w, k, ImdCase::Blue, blue(wanted[k], a));
    }
    // 1.0 cm is halfway between a = 0.8 cm and M = 1.2 cm.
    check(&w, 3, ImdCase::Green, W_MID - (W_MID - W_MIN) * 0.5);
    check(&w, 4, ImdCase::Green, W_MIN);
    // The heavier weights go to the steadier markers.
    for k in 1..5 {
        assert!(w[k].weight < w[k - 1].weight, "weights decrease with IMD");
    }
}

/// The documented choice for an average above the limit (the text says it may be): every
/// marker at or above the average gets w_min; those below it stay on the blue line.
#[test]
fn red_with_average_above_upper_limit() {
    let wanted = [0.016, 0.020, 0.030, 0.030];
    let (_, w) = run(&wanted);
    let a = 0.024;
    check(&w, 0, ImdCase::Blue, blue(0.016, a));
    check(&w, 1, ImdCase::Blue, blue(0.020, a));
    check(&w, 2, ImdCase::Red, W_MIN);
    check(&w, 3, ImdCase::Red, W_MIN);
}

/// The boundaries of the branches, on the line function itself: IMD equal to the average is
/// red/green (the caption's "equal or larger"), a segment max equal to U is green ("equal or
/// smaller"), and the lines meet (continuity at the average).
#[test]
fn branch_boundaries() {
    let s = ImdWeightSettings::default();
    let (w, c) = imd_weight(0.01, 0.01, 0.03, &s);
    assert_eq!(c, ImdCase::Red, "IMD = average, max > U: red");
    assert!((w - W_MID).abs() < 1e-15, "red starts at w_mid: {w}");
    let (w, c) = imd_weight(0.01, 0.01, U, &s);
    assert_eq!(c, ImdCase::Green, "IMD = average, max = U: green");
    assert!((w - W_MID).abs() < 1e-15, "green starts at w_mid: {w}");
    let (w, c) = imd_weight(0.01 * (1.0 - 1e-12), 0.01, 0.03, &s);
    assert_eq!(c, ImdCase::Blue, "just below the average: blue");
    assert!((w - W_MID).abs() < 1e-9, "blue ends at w_mid: {w}");
    let (w, c) = imd_weight(0.0, 0.01, 0.03, &s);
    assert_eq!(c, ImdCase::Blue);
    assert!((w - W_MAX).abs() < 1e-15, "IMD 0 gets w_max: {w}");
    // All markers equal (M = a): w_mid (documented choice).
    let (w, c) = imd_weight(0.005, 0.005, 0.005, &s);
    assert_eq!(c, ImdCase::Green);
    assert!((w - W_MID).abs() < 1e-15, "{w}");
}

/// Weights stay in [0.25, 2] and never grow with the IMD, over a grid of segment averages
/// and maxima on both sides of U (including a > U).
#[test]
fn weights_within_range_and_monotone() {
    let s = ImdWeightSettings::default();
    for ia in 1..=30 {
        let a = 0.001 * ia as f64;
        for im in 0..=30 {
            let m = a + 0.001 * im as f64;
            let mut prev = f64::INFINITY;
            for ii in 0..=400 {
                let imd = m * ii as f64 / 400.0 * 1.2;
                let (w, _) = imd_weight(imd, a, m, &s);
                assert!((W_MIN..=W_MAX).contains(&w), "w({imd}, {a}, {m}) = {w}");
                // 1e-12: rounding of the line formulas at the branch joints.
                assert!(
                    w <= prev + 1e-12,
                    "non-increasing at imd {imd} (a {a}, M {m})"
                );
                prev = w;
            }
        }
    }
}

/// A marker never seen together with another one on its segment has no IMD: it keeps its
/// weight and says so (case None); the others are computed without it; `apply_weights`
/// writes the computed weights into the tasks.
#[test]
fn marker_without_partner_keeps_weight_and_apply_writes_weights() {
    let wanted = [0.005, 0.006, 0.007, 0.010, 0.012];
    let d = slides_for(&wanted);
    let model = model(6);
    // Six markers on the model; the trial has M5 only as a column of NaN.
    let mut trc = trial(&d, &[]);
    let nm_old = trc.nmarkers();
    let mut pos = Vec::new();
    for f in 0..trc.nframes() {
        pos.extend_from_slice(&trc.positions[f * nm_old..(f + 1) * nm_old]);
        pos.push([f64::NAN; 3]);
    }
    trc.positions = pos;
    trc.marker_names.push("M5".into());
    let spec = TaskSpec {
        markers: Some(
            ["M0", "M1", "M2", "M3", "M4", "M5", "O0", "O1"]
                .iter()
                .map(|n| (n.to_string(), 3.0))
                .collect(),
        ),
        coordinates: vec![],
    };
    let mut tasks = IkTasks::new(&model, &trc.marker_names, &spec).expect("tasks");
    let w = imd_weights(
        &model,
        &tasks,
        &trc.to_markers("trial").expect("markers"),
        0..trc.nframes(),
        &ImdWeightSettings::default(),
    );
    let m5 = w.iter().find(|m| m.name == "M5").expect("M5 reported");
    assert_eq!(m5.case, None, "no partner: no case");
    assert!(m5.imd.is_nan(), "no IMD");
    assert_eq!(m5.weight, 3.0, "keeps its task weight");
    // The others as in the green test (M5 does not enter the mean).
    let m3 = w.iter().find(|m| m.name == "M3").expect("M3");
    assert!((m3.segment_mean - 0.008).abs() < IMD_TOL, "mean without M5");
    apply_weights(&mut tasks, &w);
    let task = |n: &str| tasks.markers.iter().find(|m| m.name == n).expect(n).weight;
    assert!((task("M3") - 0.6875).abs() < W_TOL, "applied green weight");
    assert_eq!(task("M5"), 3.0, "M5 unchanged");
    // "other": two markers with IMD 0 = average = max: green, w_mid.
    assert!((task("O0") - W_MID).abs() < W_TOL, "rigid pair: w_mid");
}

/// `bodies` restricts the weighting to the listed segments.
#[test]
fn only_listed_bodies_are_weighted() {
    let wanted = [0.005, 0.006, 0.007, 0.010, 0.012];
    let d = slides_for(&wanted);
    let model = model(5);
    let trc = trial(&d, &[(0, vec![3])]);
    let tasks = IkTasks::new(&model, &trc.marker_names, &TaskSpec::default()).expect("tasks");
    let s = ImdWeightSettings {
        bodies: Some(vec!["other".to_string()]),
        ..ImdWeightSettings::default()
    };
    let w = imd_weights(
        &model,
        &tasks,
        &trc.to_markers("trial").expect("markers"),
        0..trc.nframes(),
        &s,
    );
    let names: Vec<&str> = w.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["O0", "O1"], "only the listed body");
}
