//! IMD marker weights (thesis 3.4.1, fig. 3.12): one test per branch, on constructed marker
//! motions whose inter-marker distances are known exactly; the choice of the weighted bodies
//! (foot segments by default); the robust spread against one wild sample.
//!
//! Construction: `n` markers on one segment, on its x axis at 5 cm spacing. The segment moves
//! rigidly (a rotation about a tilted axis and a translation that change every frame, which
//! leave every distance unchanged); on top of that, in block `k + 1` of `HOLD` frames only
//! marker `k` slides by `d_k` along the segment's x axis (skin motion). The distance of a pair
//! `(j, k)` takes the values `D`, `D + d_k` and `D - d_j` (`d < 5 cm`), each extreme in
//! `2 HOLD` of the `2 (n + 1) HOLD` frames (at least 1/7 of them, far more than the 2.5 % the
//! percentile spread leaves out), so its IMD is `d_j + d_k` exactly, with the default spread
//! (97.5th minus 2.5th percentile) as with the thesis' max - min; a marker's IMD, the mean over
//! its `n - 1` pairs, is `d_k + (S - d_k) / (n - 1)` with `S = sum d`. Inverting: for wanted
//! marker IMDs `m_k`, `S = sum m / 2` and `d_k = ((n - 1) m_k - S) / (n - 2)`.
//!
//! Expected weights are the lines of fig. 3.12 written out in the test with the numbers of
//! the thesis (w in [0.25, 2], upper limit U = 2 cm) and the module's documented choice
//! `w_mid = 1.125` at the segment average.

use talus_io::Trc;
use talus_model::{
    CoordinateSpec, JointSpec, JointType, Mat3, Model, ModelBuilder, MotionType, Transform, Vec3,
};
use talus_tools::ToolError;
use talus_tools::ik::weights::{is_foot_segment_name, percentile_spread};
use talus_tools::ik::{
    IkTasks, ImdCase, ImdWeightSettings, MarkerImd, TaskSpec, apply_weights, foot_segments,
    imd_weight, imd_weights, weights_text,
};
use talus_trial::{Diagnostics, Markers, WarningCode};

const W_MIN: f64 = 0.25;
const W_MAX: f64 = 2.0;
const W_MID: f64 = 1.125;
const U: f64 = 0.02;
/// Distances are sums of squares of O(0.1 m) coordinates: rounding ~1e-16 m; 1e-12 m
/// leaves room for the rotations while catching any wrong pair or mean (>= 1e-4 m).
const IMD_TOL: f64 = 1e-12;
/// Weights are linear in the IMD with slopes <= 0.875 / 0.004 m; 1e-9 covers IMD_TOL.
const W_TOL: f64 = 1e-9;
/// Frames each slide is held for, per repetition (module doc).
const HOLD: usize = 5;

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

/// The trial: 2 (n + 1) HOLD frames (the slide pattern twice, under different rigid poses);
/// the markers of "other" move rigidly only (IMD 0). `hide`: (marker, frames) made NaN.
fn trial(d: &[f64], hide: &[(usize, Vec<usize>)]) -> Trc {
    let n = d.len();
    let mut names: Vec<String> = (0..n).map(|k| format!("M{k}")).collect();
    names.extend(["O0".to_string(), "O1".to_string()]);
    let nm = names.len();
    let nfr = 2 * (n + 1) * HOLD;
    let mut positions = Vec::with_capacity(nfr * nm);
    for f in 0..nfr {
        let r = rot(0.2 * f as f64);
        let p = Vec3::new(0.5 + 0.01 * f as f64, 0.9, -0.1 * f as f64);
        let moving = (f / HOLD) % (n + 1);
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

/// IMD weights of every frame of `markers` with `s`, and the warnings raised.
fn weights_of(
    model: &Model,
    tasks: &IkTasks,
    markers: &Markers,
    s: &ImdWeightSettings,
) -> (Vec<MarkerImd>, Diagnostics) {
    let mut warnings = Diagnostics::default();
    let w = imd_weights(
        model,
        tasks,
        markers,
        0..markers.nframes(),
        s,
        &mut warnings,
    )
    .expect("imd weights");
    (w, warnings)
}

/// Runs the weights for wanted marker IMDs and checks IMDs, mean and max (with the default
/// spread, and the same with the thesis' max - min); returns them.
fn run(wanted: &[f64]) -> (IkTasks, Vec<MarkerImd>) {
    let d = slides_for(wanted);
    let model = model(wanted.len());
    let trc = trial(&d, &[]);
    let tasks = IkTasks::new(&model, &trc.marker_names, &TaskSpec::default()).expect("tasks");
    let markers = trc.to_markers("trial").expect("markers");
    let (w, warnings) = weights_of(&model, &tasks, &markers, &ImdWeightSettings::default());
    // No foot segment in this model: every body is weighted, and the run says so once.
    let fallback: Vec<_> = warnings
        .with_code(WarningCode::Other)
        .filter(|w| w.message.contains("no foot segment"))
        .collect();
    assert_eq!(
        fallback.len(),
        1,
        "fallback warned once: {:?}",
        warnings.warnings
    );
    let range = ImdWeightSettings {
        spread_percentile: 0.0,
        ..ImdWeightSettings::default()
    };
    let (w0, _) = weights_of(&model, &tasks, &markers, &range);
    for (a, b) in w.iter().zip(&w0) {
        assert!(
            (a.imd - b.imd).abs() < IMD_TOL,
            "{}: percentile spread {} = max - min {} on held slides",
            a.name,
            a.imd,
            b.imd
        );
    }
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

fn check(w: &[MarkerImd], k: usize, case: ImdCase, weight: f64) {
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
    let markers = trc.to_markers("trial").expect("markers");
    let (w, warnings) = weights_of(&model, &tasks, &markers, &ImdWeightSettings::default());
    assert!(
        warnings
            .warnings
            .iter()
            .any(|w| w.subject.as_deref() == Some("M5") && w.message.contains("no partner")),
        "M5 warned about: {:?}",
        warnings.warnings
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
    let markers = trc.to_markers("trial").expect("markers");
    let (w, warnings) = weights_of(&model, &tasks, &markers, &s);
    let names: Vec<&str> = w.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["O0", "O1"], "only the listed body");
    assert!(
        warnings.warnings.is_empty(),
        "named bodies: no fallback warning: {:?}",
        warnings.warnings
    );
    // A name that is no body of the model is an error naming it, not an empty selection.
    let typo = ImdWeightSettings {
        bodies: Some(vec!["other".to_string(), "segg".to_string()]),
        ..ImdWeightSettings::default()
    };
    let e = imd_weights(
        &model,
        &tasks,
        &markers,
        0..markers.nframes(),
        &typo,
        &mut Diagnostics::default(),
    )
    .expect_err("unknown body");
    assert!(
        matches!(&e, ToolError::UnknownBody { body, .. } if body == "segg"),
        "{e}"
    );
    assert!(e.to_string().contains("'segg'"), "{e}");
    // A named body with one marker task is warned about: it cannot be weighted.
    let lone = ImdWeightSettings {
        bodies: Some(vec!["ground".to_string()]),
        ..ImdWeightSettings::default()
    };
    let (w, warnings) = weights_of(&model, &tasks, &markers, &lone);
    assert!(w.is_empty(), "nothing weighted on ground");
    assert!(
        warnings
            .warnings
            .iter()
            .any(|w| w.subject.as_deref() == Some("ground") && w.message.contains("0 marker task")),
        "{:?}",
        warnings.warnings
    );
}

/// The percentile spread on samples with known percentiles (Hyndman and Fan's definition 7,
/// `h = (n - 1) p`): 1..=101 has its p-th percentile at 1 + 100 p.
#[test]
fn percentile_spread_is_definition_7() {
    let mut d: Vec<f64> = (1..=101).rev().map(f64::from).collect();
    // 2.5 % and 97.5 %: 3.5 and 98.5, exactly representable.
    assert_eq!(percentile_spread(&mut d, 2.5), Some(95.0));
    assert_eq!(
        percentile_spread(&mut d, 0.0),
        Some(100.0),
        "p = 0: max - min"
    );
    // Interpolation between order statistics: 0..=9 at 10 %: h = 0.9.
    let mut e: Vec<f64> = (0..10).map(f64::from).collect();
    let s = percentile_spread(&mut e, 10.0).expect("samples");
    assert!((s - (8.1 - 0.9)).abs() < 1e-12, "{s}");
    assert_eq!(
        percentile_spread(&mut [0.3], 2.5),
        Some(0.0),
        "one sample: 0"
    );
    assert_eq!(percentile_spread(&mut [], 2.5), None, "no sample");
}

/// Settings outside their range are refused, naming the setting.
#[test]
fn settings_are_validated() {
    let ok = ImdWeightSettings::default();
    assert!(ok.validate().is_ok());
    let bad = [
        ImdWeightSettings {
            spread_percentile: 50.0,
            ..ok.clone()
        },
        ImdWeightSettings {
            spread_percentile: -1.0,
            ..ok.clone()
        },
        ImdWeightSettings {
            w_max: 0.1,
            ..ok.clone()
        },
        ImdWeightSettings {
            upper_limit: 0.0,
            ..ok.clone()
        },
        ImdWeightSettings {
            w_min: f64::NAN,
            ..ok.clone()
        },
    ];
    for (s, name) in bad.iter().zip([
        "spread_percentile",
        "spread_percentile",
        "w_max",
        "upper_limit",
        "w_min",
    ]) {
        let e = s.validate().expect_err(name);
        assert!(e.to_string().contains(name), "{e}");
    }
}

/// The foot-segment rule (module doc of `ik::weights`): on names, on the talus-foot model, on
/// gait2354 and on the KU Leuven model (those two from the shared data).
#[test]
fn foot_segments_by_name_and_distal() {
    for yes in [
        "calcn_r",
        "Calcn_L",
        "talus",
        "forefoot_l",
        "toes_right",
        "FOOT_R",
        "hallux_l",
    ] {
        assert!(is_foot_segment_name(yes), "{yes}");
    }
    for no in [
        "tibia_r",
        "footprint",
        "calcn_rr",
        "pelvis",
        "ground",
        "toe",
    ] {
        assert!(!is_foot_segment_name(no), "{no}");
    }
    let names = |m: &Model| -> Vec<String> {
        foot_segments(m)
            .iter()
            .map(|b| m.body(*b).name.clone())
            .collect()
    };
    let both = |segs: &[&str]| -> Vec<String> {
        segs.iter()
            .flat_map(|s| [format!("{s}_r"), format!("{s}_l")])
            .collect()
    };
    let foot = talus_foot::build_foot(&talus_foot::FootOptions::default()).expect("foot");
    let mut got = names(&foot);
    got.sort();
    let mut want = both(&["talus", "calcn", "midfoot", "forefoot", "toes"]);
    want.sort();
    assert_eq!(got, want, "talus-foot: five segments per side, no shank");
    // A body distal to a foot segment is one, whatever its name.
    let mut mb = ModelBuilder::new("distal");
    mb.add_body("calcn_r", 1.0, Vec3::zeros(), Mat3::identity() * 0.01);
    mb.add_body("phalanx1", 0.1, Vec3::zeros(), Mat3::identity() * 0.001);
    mb.add_body("shank", 1.0, Vec3::zeros(), Mat3::identity() * 0.01);
    for (j, parent, child) in [
        ("j0", "ground", "shank"),
        ("j1", "shank", "calcn_r"),
        ("j2", "calcn_r", "phalanx1"),
    ] {
        mb.add_joint(
            JointSpec::standard(
                j,
                JointType::Pin,
                parent,
                Transform::identity(),
                child,
                Transform::identity(),
                vec![CoordinateSpec::new(
                    format!("{j}_q"),
                    MotionType::Rotational,
                )],
            )
            .expect("joint"),
        );
    }
    assert_eq!(names(&mb.build().expect("model")), ["calcn_r", "phalanx1"]);
    for (rel, mut want) in [
        (
            "data/opensim/reference/subject01_gait2354/subject01_simbody.osim",
            both(&["talus", "calcn", "toes"]),
        ),
        (
            "data/kul_foot/DetailedFootModel_MTparam.osim",
            both(&["talus", "calcn", "midfoot", "forefoot", "toes"]),
        ),
    ] {
        let Some(p) = talus_testkit::shared_or_skip("ik_weights", rel) else {
            continue;
        };
        let m = talus_osim::load_model(&p).expect("model").model;
        let mut got = names(&m);
        got.sort();
        want.sort();
        assert_eq!(got, want, "{rel}");
    }
}

/// A trial of `model(4)` over 1000 frames (100 Hz): the segment moves rigidly, markers M1..M3
/// slide along its x axis by smooth sinusoids of 2, 4 and 8 mm amplitude (M0 stays), 0.5 mm
/// Gaussian noise on every coordinate; `outlier`: M1 is moved 30 mm along the segment's x
/// axis in frame 500 only.
fn sliding_trial(outlier: bool) -> Markers {
    let n = 4;
    let nfr = 1000;
    let amp = [0.0, 0.002, 0.004, 0.008];
    let freq = [0.0, 0.7, 1.1, 0.45];
    let mut rng = talus_synth::Rng::new(20251221);
    let mut names: Vec<String> = (0..n).map(|k| format!("M{k}")).collect();
    names.extend(["O0".to_string(), "O1".to_string()]);
    let mut positions = Vec::new();
    let time: Vec<f64> = (0..nfr).map(|f| f as f64 / 100.0).collect();
    for (f, t) in time.iter().enumerate() {
        let r = rot(0.5 * t);
        let p = Vec3::new(0.5 + 0.3 * t, 0.9, -0.1 * t);
        let mut push = |x: Vec3| {
            positions.push([
                x.x + 5e-4 * rng.normal(),
                x.y + 5e-4 * rng.normal(),
                x.z + 5e-4 * rng.normal(),
            ]);
        };
        for k in 0..n {
            let mut slide = amp[k] * (2.0 * std::f64::consts::PI * freq[k] * t).sin();
            if outlier && k == 1 && f == 500 {
                slide += 0.03;
            }
            push(r * Vec3::new(0.05 * k as f64 + slide, 0.0, 0.0) + p);
        }
        for local in [Vec3::zeros(), Vec3::new(0.0, 0.1, 0.0)] {
            push(r.transpose() * local + p);
        }
    }
    Markers::new(names, time, positions).expect("markers")
}

/// One wild sample (30 mm, one frame of 1000) leaves the default weights where they were
/// without it, while the thesis' max - min moves them by far more than the tolerance.
#[test]
fn one_outlier_in_1000_frames_leaves_the_weights() {
    let model = model(4);
    let clean = sliding_trial(false);
    let wild = sliding_trial(true);
    let tasks = IkTasks::new(&model, clean.labels(), &TaskSpec::default()).expect("tasks");
    let compare = |s: &ImdWeightSettings| {
        let (a, _) = weights_of(&model, &tasks, &clean, s);
        let (b, _) = weights_of(&model, &tasks, &wild, s);
        let dw = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x.weight - y.weight).abs())
            .fold(0.0, f64::max);
        let dimd = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x.imd - y.imd).abs())
            .fold(0.0, f64::max);
        let seg = |w: &[MarkerImd]| {
            w.iter()
                .filter(|m| m.name.starts_with('M'))
                .map(|m| format!("{} {:.2} mm w {:.3}", m.name, m.imd * 1e3, m.weight))
                .collect::<Vec<_>>()
                .join(", ")
        };
        eprintln!(
            "spread_percentile {}: clean [{}]\n    with the outlier [{}]\n    largest change: IMD {:.4} mm, weight {:.4}",
            s.spread_percentile,
            seg(&a),
            seg(&b),
            dimd * 1e3,
            dw
        );
        (dw, dimd)
    };
    let (dw, dimd) = compare(&ImdWeightSettings::default());
    // One sample moves each percentile by at most one order statistic: on these 1000 smooth
    // samples with 0.5 mm noise neighbouring order statistics near the 2.5th and 97.5th
    // percentiles are some 0.01 to 0.05 mm apart (measured: 0.03 mm), so 0.1 mm bounds the
    // IMD change with a margin of 3; the steepest weight line here (blue, 0.875 / a with
    // segment averages a > 10 mm, printed) is < 0.09 per mm, so the weights move by < 0.01:
    // 0.02.
    assert!(dimd < 1e-4, "IMD moved {:.4} mm", dimd * 1e3);
    assert!(dw < 0.02, "weights moved {dw:.4}");
    let (dw0, dimd0) = compare(&ImdWeightSettings {
        spread_percentile: 0.0,
        ..ImdWeightSettings::default()
    });
    // max - min takes the wild sample in full: M1's pairs gain up to 30 mm.
    assert!(
        dimd0 > 0.01,
        "max - min IMD moved only {:.4} mm",
        dimd0 * 1e3
    );
    assert!(dw0 > 0.2, "max - min weights moved only {dw0:.4}");
}

/// The table `talus ik --weights auto` writes: a header and one row per weighted marker, IMDs
/// in mm, `kept` for a marker without a partner.
#[test]
fn weights_table_text() {
    let wanted = [0.005, 0.006, 0.007, 0.010, 0.012];
    let (_, w) = run(&wanted);
    let text = weights_text(&w);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[0],
        "marker\tbody\timd_mm\tsegment_mean_mm\tsegment_max_mm\tcase\tweight"
    );
    assert_eq!(lines.len(), 1 + w.len());
    // M3: IMD 10 mm, segment 8 and 12 mm, green, halfway between w_mid and w_min.
    assert_eq!(lines[4], "M3\tseg\t10.000\t8.000\t12.000\tgreen\t0.687500");
    let kept = MarkerImd {
        imd: f64::NAN,
        case: None,
        weight: 3.0,
        ..w[0].clone()
    };
    assert!(
        weights_text(&[kept])
            .lines()
            .nth(1)
            .unwrap()
            .contains("\tnan\t8.000\t12.000\tkept\t3.000000"),
        "{}",
        weights_text(&[w[0].clone()])
    );
}
