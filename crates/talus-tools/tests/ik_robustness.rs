//! Bad trials and setups give clear reports, never a panic or a silent wrong answer:
//! frames with no marker at all (NaN rows), a marker never seen, one wild marker in one frame
//! (rejected by per-frame IK's robust rule, gated by the smoother), unknown names in the tasks. Per-frame IK and the Kalman smoother on subject01 walk1
//! (gait2354, every model marker with weight 1).

use talus_io::Trc;
use talus_model::{Model, MotionType};
use talus_tools::ToolError;
use talus_tools::ik::{
    FrameSettings, IkInput, IkMethod, IkOutput, IkSettings, KalmanSettings, OutlierRule, TaskSpec,
};
use talus_trial::{Series, WarningCode};

/// IK of `trc` by `settings` (its method).
fn ik(model: &Model, trc: &Trc, settings: &IkSettings) -> Result<IkOutput, ToolError> {
    let markers = trc.to_markers("walk1.trc").expect("markers");
    let input = IkInput {
        markers: &markers,
        coordinates: None,
    };
    talus_tools::ik::run(model, &input, settings)
}

/// Per-frame IK with `tasks`.
fn run_frame_ik(model: &Model, trc: &Trc, tasks: TaskSpec) -> Result<IkOutput, ToolError> {
    let settings = IkSettings {
        tasks,
        ..IkSettings::default()
    };
    ik(model, trc, &settings)
}

/// The smoother with `tasks` and `kalman`.
fn run_kalman_ik(
    model: &Model,
    trc: &Trc,
    tasks: TaskSpec,
    kalman: KalmanSettings,
) -> Result<IkOutput, ToolError> {
    let settings = IkSettings {
        method: IkMethod::Kalman,
        tasks,
        kalman,
        ..IkSettings::default()
    };
    ik(model, trc, &settings)
}

fn load() -> Option<(Model, Trc)> {
    let mp = talus_testkit::shared_or_skip(
        "ik_robustness",
        "data/opensim/reference/subject01_gait2354/subject01_simbody.osim",
    )?;
    let tp = talus_testkit::shared_or_skip(
        "ik_robustness",
        "data/opensim/subject01_gait2354/subject01_walk1.trc",
    )?;
    let model = talus_osim::load_model(&mp).expect("model").model;
    let trc = talus_io::read_trc(&tp).expect("trc");
    Some((model, trc))
}

fn col(trc: &Trc, name: &str) -> usize {
    trc.marker_names
        .iter()
        .position(|n| n == name)
        .expect("marker in trial")
}

/// Largest |dq| over the rotational coordinates between two poses (degrees).
fn max_rot_diff(model: &Model, a: &[f64], b: &[f64]) -> f64 {
    model
        .coordinates()
        .iter()
        .enumerate()
        .filter(|(_, c)| c.motion_type == MotionType::Rotational)
        .map(|(k, _)| (a[k] - b[k]).abs().to_degrees())
        .fold(0.0, f64::max)
}

#[test]
fn nan_rows_are_reported_per_frame_and_bridged_by_the_smoother() {
    let Some((model, mut trc)) = load() else {
        return;
    };
    let nm = trc.nmarkers();
    let empty = 60..64;
    for f in empty.clone() {
        for m in 0..nm {
            trc.positions[f * nm + m] = [f64::NAN; 3];
        }
    }
    let out = run_frame_ik(&model, &trc, TaskSpec::default()).expect("frame ik");
    assert_eq!(out.nframes(), trc.nframes(), "every frame has a row");
    for f in empty.clone() {
        let d = &out.per_frame[f];
        assert_eq!(d.markers_used, 0, "frame {f}: no marker used");
        assert!(!d.converged, "frame {f}: not marked converged");
        assert!(
            out.warning_lines()
                .iter()
                .any(|w| w.contains(&format!("frame {f} ")) && w.contains("no marker present")),
            "frame {f} named in a warning: {:?}",
            out.warning_lines()
        );
        assert!(out.q(f).iter().all(|v| v.is_finite()), "finite pose");
    }
    // The frames after the gap are solved again (not stuck).
    assert!(out.per_frame[64].converged, "frame 64 converges");
    assert!(
        out.per_frame[64].markers_used > 20,
        "frame 64 uses the markers"
    );

    let k = run_kalman_ik(&model, &trc, TaskSpec::default(), KalmanSettings::default())
        .expect("kalman");
    assert_eq!(k.nframes(), trc.nframes(), "every frame");
    for f in empty.clone() {
        assert!(
            k.warning_lines()
                .iter()
                .any(|w| w.contains(&format!("frame {f} ")) && w.contains("no marker")),
            "Kalman names the empty frame {f}: {:?}",
            k.warning_lines()
        );
        assert!(k.q(f).iter().all(|v| v.is_finite()), "finite estimate");
    }
    // Bridged smoothly: within the gap the smoothed q stays between its neighbours' range
    // plus the motion of 4 frames at 60 Hz (walking joints move < 10 degree in 67 ms).
    let q_gap_jump = max_rot_diff(&model, k.q(59), k.q(64));
    for f in empty {
        let d = max_rot_diff(&model, k.q(f), k.q(59));
        assert!(
            d <= q_gap_jump + 10.0,
            "frame {f}: {d:.2} deg from frame 59 (59 -> 64: {q_gap_jump:.2} deg)"
        );
    }
    // The standard deviations grow inside the gap (no information there).
    let k_idx = model.find_coordinate("knee_angle_r").expect("knee").index();
    assert!(
        k.trajectory.at(Series::QStd, 62).unwrap()[k_idx]
            > k.trajectory.at(Series::QStd, 50).unwrap()[k_idx],
        "knee std larger in the gap"
    );
}

#[test]
fn marker_never_seen_is_named_and_does_not_contribute() {
    let Some((model, mut trc)) = load() else {
        return;
    };
    let heel = col(&trc, "R.Heel");
    let nm = trc.nmarkers();
    let clean = run_frame_ik(&model, &trc, TaskSpec::default()).expect("clean");
    for f in 0..trc.nframes() {
        trc.positions[f * nm + heel] = [f64::NAN; 3];
    }
    let out = run_frame_ik(&model, &trc, TaskSpec::default()).expect("frame ik");
    assert!(
        out.warning_lines()
            .iter()
            .any(|w| w.contains("'R.Heel'") && w.contains("every frame")),
        "R.Heel named: {:?}",
        out.warning_lines()
    );
    assert!(
        out.per_frame.iter().all(|d| d.converged),
        "every frame still converges"
    );
    let hi = out
        .marker_names
        .iter()
        .position(|n| n == "R.Heel")
        .expect("task");
    assert!(
        out.per_frame.iter().all(|d| d.worst != Some(hi)),
        "a missing marker is never the worst"
    );
    // One marker of 31 less: the pose moves, but by little (the other foot markers remain);
    // 5 degree bounds the effect on subtalar/ankle, far below a failed solve.
    let worst = (0..trc.nframes())
        .map(|f| max_rot_diff(&model, out.q(f), clean.q(f)))
        .fold(0.0, f64::max);
    eprintln!("without R.Heel: largest change of a rotation {worst:.3} deg");
    assert!(worst < 5.0, "{worst}");

    let k = run_kalman_ik(&model, &trc, TaskSpec::default(), KalmanSettings::default())
        .expect("kalman");
    assert!(
        k.warning_lines().iter().any(|w| w.contains("'R.Heel'")),
        "Kalman names R.Heel"
    );
}

#[test]
fn wild_marker_is_rejected_per_frame_and_gated_by_the_smoother() {
    let Some((model, trc)) = load() else {
        return;
    };
    let m = col(&trc, "R.Shank.Front");
    let nm = trc.nmarkers();
    let wf = 75;
    let mut wild = trc.clone();
    wild.positions[wf * nm + m][0] += 0.5;

    // Without the robust rule (OpenSim's IK): least squares spreads the 0.5 m outlier, its
    // error stays well above 0.25 m and it is the frame's worst marker.
    let plain = ik(
        &model,
        &wild,
        &IkSettings {
            frame: FrameSettings {
                outliers: OutlierRule::off(),
                ..FrameSettings::default()
            },
            ..IkSettings::default()
        },
    )
    .expect("frame ik without the rule");
    let task = plain
        .marker_names
        .iter()
        .position(|n| n == "R.Shank.Front")
        .expect("task");
    let d = &plain.per_frame[wf];
    assert_eq!(d.worst, Some(task), "the wild marker is the worst");
    assert!(d.max > 0.25, "its error is reported: {} m", d.max);
    assert!(d.rejections.is_empty(), "nothing rejected without the rule");

    // With the rule (the default): rejected at that frame only, named in the diagnostics and
    // a warning, and the pose is the one without the marker.
    let clean = run_frame_ik(&model, &trc, TaskSpec::default()).expect("clean");
    let out = run_frame_ik(&model, &wild, TaskSpec::default()).expect("frame ik");
    let d = &out.per_frame[wf];
    assert_eq!(
        d.rejections.iter().map(|r| r.marker).collect::<Vec<_>>(),
        vec![task],
        "the wild marker is rejected"
    );
    let r = &d.rejections[0];
    // 0.5 m off: spread by least squares it keeps more than half; solved without it, it is
    // about 0.5 m from its model marker.
    assert!(r.residual > 0.25 && r.residual > r.threshold, "{r:?}");
    assert!((r.distance - 0.5).abs() < 0.05, "{r:?}");
    assert_eq!(
        d.markers_used,
        out.marker_names.len() - 1,
        "one marker left out"
    );
    assert_ne!(d.worst, Some(task), "a rejected marker is not the worst");
    let rejected_elsewhere: usize = out
        .per_frame
        .iter()
        .enumerate()
        .filter(|(f, _)| *f != wf)
        .map(|(_, d)| d.rejections.len())
        .sum();
    assert_eq!(rejected_elsewhere, 0, "no other frame has a rejection");
    let text = out.diagnostics_text();
    let line = text.lines().nth(wf + 1).expect("diagnostics line");
    assert!(
        line.ends_with("\tR.Shank.Front"),
        "named in the diagnostics: {line}"
    );
    let warned: Vec<_> = out.diagnostics.with_code(WarningCode::Rejected).collect();
    assert_eq!(warned.len(), 1, "one rejection warning: {warned:?}");
    assert_eq!(warned[0].subject.as_deref(), Some("R.Shank.Front"));
    assert_eq!(warned[0].frames, vec![wf]);
    // Dropping one of 31 markers in one frame: the pose is within 0.5 degree of the clean
    // one (without R.Heel for the whole trial it moves < 5 degrees, see above), where the
    // plain solve is bent by degrees.
    let dev = max_rot_diff(&model, out.q(wf), clean.q(wf));
    let dev_plain = max_rot_diff(&model, plain.q(wf), clean.q(wf));
    eprintln!("wild marker, frame {wf}: robust {dev:.3} deg, plain {dev_plain:.3} deg from clean");
    assert!(dev < 0.5, "robust pose near the clean one: {dev} deg");
    assert!(
        dev_plain > 1.0,
        "the outlier bends the plain solve: {dev_plain} deg"
    );

    let s = KalmanSettings::default();
    let clean = run_kalman_ik(&model, &trc, TaskSpec::default(), s.clone()).expect("clean");
    let k = run_kalman_ik(&model, &wild, TaskSpec::default(), s.clone()).expect("wild");
    assert!(
        k.per_frame[wf].gated.contains(&task),
        "gated at frame {wf}: {:?}",
        k.per_frame[wf].gated
    );
    assert!(
        k.warning_lines()
            .iter()
            .any(|w| w.contains(&format!("frame {wf} ")) && w.contains("R.Shank.Front")),
        "the outlier is reported"
    );
    let other_gated: usize = k
        .per_frame
        .iter()
        .enumerate()
        .filter(|(f, _)| *f != wf)
        .map(|(_, d)| d.gated.len())
        .sum::<usize>();
    let clean_gated: usize = clean.per_frame.iter().map(|d| d.gated.len()).sum();
    assert_eq!(
        other_gated, clean_gated,
        "no other frame gated because of it"
    );
    // Neighbours not derailed: frames wf-2 ..= wf+2 within 0.2 degree of the clean run
    // (dropping one of 31 markers at one frame moves the smoothed pose by ~0.01 degree).
    let mut dev = 0.0f64;
    for f in wf - 2..=wf + 2 {
        dev = dev.max(max_rot_diff(&model, k.q(f), clean.q(f)));
    }
    // With a Gaussian likelihood (no outlier handling) the same outlier pulls the pose
    // (shows the check can fail).
    let ungated = run_kalman_ik(
        &model,
        &wild,
        TaskSpec::default(),
        KalmanSettings {
            outlier_dof: f64::INFINITY,
            ..s.clone()
        },
    )
    .expect("ungated");
    let mut dev_ungated = 0.0f64;
    for f in wf - 2..=wf + 2 {
        dev_ungated = dev_ungated.max(max_rot_diff(&model, ungated.q(f), clean.q(f)));
    }
    eprintln!(
        "wild marker: smoothed pose change near frame {wf}: gated {dev:.4} deg, ungated {dev_ungated:.3} deg"
    );
    assert!(dev < 0.2, "gated: neighbours not derailed ({dev} deg)");
    assert!(
        dev_ungated > 1.0,
        "ungated the outlier does derail ({dev_ungated} deg)"
    );
}

#[test]
fn unknown_names_in_the_tasks_are_reported() {
    let Some((model, trc)) = load() else {
        return;
    };
    let mut markers: Vec<(String, f64)> = model
        .markers()
        .iter()
        .filter(|m| trc.marker_names.contains(&m.name))
        .map(|m| (m.name.clone(), 1.0))
        .collect();
    markers.push(("R.Knee.Typo".into(), 1.0));
    let spec = TaskSpec {
        markers: Some(markers),
        coordinates: vec![],
    };
    let out = run_frame_ik(&model, &trc, spec.clone()).expect("runs without the unknown marker");
    assert!(
        out.warning_lines()
            .iter()
            .any(|w| w.contains("'R.Knee.Typo'") && w.contains("no marker of that name")),
        "unknown marker named: {:?}",
        out.warning_lines()
    );
    assert!(
        !out.marker_names.iter().any(|n| n == "R.Knee.Typo"),
        "not used"
    );

    // A model marker missing from the trial.
    let mut trc2 = trc.clone();
    let heel = col(&trc2, "R.Heel");
    trc2.marker_names[heel] = "R.Heel.Renamed".into();
    let out = run_frame_ik(&model, &trc2, spec).expect("runs");
    assert!(
        out.warning_lines()
            .iter()
            .any(|w| w.contains("'R.Heel'") && w.contains("marker file has no such marker")),
        "{:?}",
        out.warning_lines()
    );

    // Only unknown markers: an error, not an empty result.
    let none = TaskSpec {
        markers: Some(vec![("Nope".into(), 1.0), ("Neither".into(), 2.0)]),
        coordinates: vec![],
    };
    let err = run_frame_ik(&model, &trc, none).expect_err("no usable marker");
    assert_eq!(err, ToolError::NoMarkers { tasks: 2 });
    assert!(err.to_string().contains("2 marker task(s)"), "{err}");

    // Unknown coordinate: an error naming it.
    let bad = TaskSpec {
        markers: None,
        coordinates: vec![talus_tools::ik::CoordinateTaskSpec {
            name: "knee_angle_x".into(),
            weight: 1.0,
            value: talus_tools::ik::CoordinateValue::DefaultValue,
        }],
    };
    let err = run_kalman_ik(&model, &trc, bad, KalmanSettings::default())
        .expect_err("unknown coordinate");
    assert!(err.to_string().contains("'knee_angle_x'"), "{err}");
}

/// A marker moved 10 cm for good from frame 60 on (a marker knocked off and re-stuck, 91 of
/// the 151 frames): the smoother's noise estimate for that marker (the median of its own
/// residuals) makes it a noisy marker for the whole trial, a warning names it once, and the
/// pose follows the other markers: that of the trial without the marker, to a fraction of a
/// degree.
#[test]
fn a_marker_moved_for_good_is_warned_about_and_does_not_derail() {
    let Some((model, trc)) = load() else {
        return;
    };
    let m = col(&trc, "R.Shank.Front");
    let nm = trc.nmarkers();
    let mut moved = trc.clone();
    for f in 60..trc.nframes() {
        moved.positions[f * nm + m][0] += 0.1;
    }
    let k = run_kalman_ik(
        &model,
        &moved,
        TaskSpec::default(),
        KalmanSettings::default(),
    )
    .expect("smoother");
    let clean =
        run_kalman_ik(&model, &trc, TaskSpec::default(), KalmanSettings::default()).expect("clean");
    let about = |out: &IkOutput| -> Vec<String> {
        out.diagnostics
            .warnings
            .iter()
            .filter(|w| w.subject.as_deref() == Some("R.Shank.Front"))
            .map(|w| w.message.clone())
            .collect()
    };
    let warned = about(&k);
    eprintln!("moved marker: {warned:?}");
    assert_eq!(
        warned.len(),
        1,
        "one warning names the moved marker: {warned:?}"
    );
    assert!(
        warned[0].contains("fits the model much worse"),
        "{warned:?}"
    );
    assert!(
        about(&clean).is_empty(),
        "the clean trial has none: {:?}",
        about(&clean)
    );
    // What it should equal: the trial without the marker. Its noise is one figure for the
    // whole trial, so the frames before it moved lose it too (the price of a per-marker noise
    // estimate).
    let mut dropped = trc.clone();
    for f in 0..trc.nframes() {
        dropped.positions[f * nm + m] = [f64::NAN; 3];
    }
    let without = run_kalman_ik(
        &model,
        &dropped,
        TaskSpec::default(),
        KalmanSettings::default(),
    )
    .expect("dropped");
    let (mut dev, mut dev_clean) = (0.0f64, 0.0f64);
    for f in 0..trc.nframes() {
        dev = dev.max(max_rot_diff(&model, k.q(f), without.q(f)));
        dev_clean = dev_clean.max(max_rot_diff(&model, without.q(f), clean.q(f)));
    }
    eprintln!(
        "moved marker: largest rotation difference from the run without it {dev:.3} deg (without it vs clean: {dev_clean:.3} deg)"
    );
    // 0.5 degree: the moved marker keeps a weight divided by several hundred, a pull of
    // 10 cm / 333 = 0.3 mm-equivalent on the shank.
    assert!(dev < 0.5, "the pose follows the other markers: {dev} deg");
}

/// The whole right foot unseen for 0.5 s (all its markers missing, frames 60-89 of walk1 at
/// 60 Hz): the smoother bridges the ankle and subtalar from both sides, takes the markers back
/// when they return (none reported as an outlier there: the iterations start from the
/// per-frame solution, which held the foot through the gap, so the estimate cannot land a turn
/// off), warns which coordinates were unseen, and its standard deviation grows in the gap
/// and covers the error there.
/// Before, the foot spun on through such a gap (-327 degrees in 0.5 s) and the innovation
/// gate then used locked the returning markers out.
#[test]
fn the_smoother_bridges_a_whole_foot_gap() {
    let Some((model, trc)) = load() else {
        return;
    };
    let foot = [
        "R.Heel",
        "R.Midfoot.Sup",
        "R.Midfoot.Lat",
        "R.Toe.Tip",
        "R.Toe.Lat",
        "R.Toe.Med",
    ];
    let nm = trc.nmarkers();
    let mut gap = trc.clone();
    let cols: Vec<usize> = foot
        .iter()
        .filter(|n| trc.marker_names.iter().any(|l| l == *n))
        .map(|n| col(&trc, n))
        .collect();
    assert!(cols.len() >= 4, "the right foot's markers are in walk1");
    for f in 60..90 {
        for &m in &cols {
            gap.positions[f * nm + m] = [f64::NAN; 3];
        }
    }
    let clean =
        run_kalman_ik(&model, &trc, TaskSpec::default(), KalmanSettings::default()).expect("clean");
    let k =
        run_kalman_ik(&model, &gap, TaskSpec::default(), KalmanSettings::default()).expect("gap");
    let ankle = model
        .find_coordinate("ankle_angle_r")
        .expect("ankle")
        .index();
    let nq = model.nq();
    let q = k.trajectory.series(Series::Q).expect("q");
    let qc = clean.trajectory.series(Series::Q).expect("q");
    let sd = k.trajectory.series(Series::QStd).expect("sd");
    let dev = (60..90)
        .map(|f| (q[f * nq + ankle] - qc[f * nq + ankle]).abs().to_degrees())
        .fold(0.0, f64::max);
    // The error in units of the reported SD, at its worst in the gap.
    let in_sd = (60..90)
        .map(|f| (q[f * nq + ankle] - qc[f * nq + ankle]).abs() / sd[f * nq + ankle])
        .fold(0.0, f64::max);
    let after = (92..k.nframes())
        .map(|f| (q[f * nq + ankle] - qc[f * nq + ankle]).abs().to_degrees())
        .fold(0.0, f64::max);
    let (sd_gap, sd_out) = (sd[75 * nq + ankle], sd[30 * nq + ankle]);
    eprintln!(
        "whole-foot gap: ankle within {dev:.2} deg ({in_sd:.2} SD) of the clean run in the gap, {after:.3} deg from 2 frames after it; SD mid-gap {:.2} deg, outside {:.3} deg",
        sd_gap.to_degrees(),
        sd_out.to_degrees()
    );
    // Measured 24 degrees at worst (the clean ankle rises to +10 then falls to -10 degrees in
    // the gap, and the bridge follows the fast dorsiflexion after it back into the gap): the
    // smoother does not know the motion it cannot see, but it says so, the error staying
    // within 2 of its standard deviations (before: a full turn with an SD under 6 degrees).
    assert!(
        in_sd < 2.0,
        "the error in the gap within 2 SD: {dev} deg, {in_sd} SD"
    );
    // 1 degree from 2 frames after the gap on: the returning markers are taken back at once
    // (the first frames still share the bridge's uncertainty).
    assert!(
        after < 1.0,
        "after the gap the estimate is the clean one: {after} deg"
    );
    let returned: usize = k.per_frame[90..]
        .iter()
        .map(|d| {
            d.gated
                .iter()
                .filter(|&&i| foot.contains(&k.marker_names[i].as_str()))
                .count()
        })
        .sum();
    assert_eq!(
        returned, 0,
        "no returning foot marker reported as an outlier"
    );
    assert!(sd_gap > 5.0 * sd_out, "the SD grows in the gap");
    let unseen: Vec<_> = k
        .diagnostics
        .with_code(WarningCode::Unobservable)
        .filter(|w| w.frames == vec![60])
        .map(|w| w.subject.clone().unwrap_or_default())
        .collect();
    assert!(
        unseen.iter().any(|s| s == "ankle_angle_r"),
        "the unseen ankle is warned about: {unseen:?}"
    );
}
