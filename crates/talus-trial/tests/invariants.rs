//! The trial types refuse data that breaks their invariants, say which label or frame does, and
//! survive a JSON round trip unchanged.

use talus_trial::{
    BodyLoad, CoordinateUnit, Diagnostics, LoadSource, Loads, Markers, Series, Table, Trajectory,
    TrialError, WarningCode,
};

fn labels(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

#[test]
fn markers_mark_non_finite_positions_missing() {
    let m = Markers::new(
        labels(&["A", "B"]),
        vec![0.0, 0.01],
        vec![
            [1.0, 2.0, 3.0],
            [f64::NAN, 0.0, 0.0],
            [0.0, f64::INFINITY, 0.0],
            [4.0, 5.0, 6.0],
        ],
    )
    .unwrap();
    assert_eq!(m.position(0, 0), Some([1.0, 2.0, 3.0]));
    assert!(m.is_missing(0, 1) && m.is_missing(1, 0));
    // A missing position is stored as NaN in every component, whatever made it missing.
    assert!(m.frame(1)[0].iter().all(|v| v.is_nan()));
    assert_eq!(m.position(1, 1), Some([4.0, 5.0, 6.0]));
    let tail = m.frames(1..2);
    assert_eq!(tail.time(), &[0.01]);
    assert!(tail.is_missing(0, 0));
}

#[test]
fn duplicated_labels_are_named() {
    let e = Markers::new(labels(&["A", "B", "A"]), vec![0.0], vec![[0.0; 3]; 3]).unwrap_err();
    assert_eq!(
        e,
        TrialError::DuplicateLabel {
            label: "A".into(),
            first: 0,
            second: 2
        }
    );
    let e = Trajectory::new(
        labels(&["q", "q"]),
        vec![CoordinateUnit::Radian; 2],
        vec![0.0],
        vec![0.0; 2],
    )
    .unwrap_err();
    assert!(matches!(e, TrialError::DuplicateLabel { .. }), "{e}");
}

#[test]
fn times_must_increase_and_be_finite() {
    for (time, bad) in [
        (vec![0.0, 0.01, 0.01], 2),
        (vec![0.0, 0.02, 0.01], 2),
        (vec![0.0, f64::NAN], 1),
    ] {
        let n = time.len();
        let e = Markers::new(labels(&["A"]), time, vec![[0.0; 3]; n]).unwrap_err();
        assert!(
            matches!(e, TrialError::Time { frame, .. } if frame == bad),
            "{e}"
        );
    }
}

#[test]
fn shapes_are_checked() {
    assert!(Markers::new(labels(&["A"]), vec![0.0, 1.0], vec![[0.0; 3]]).is_err());
    let load = BodyLoad::in_ground(
        "plate1",
        "calcn_r",
        vec![[0.0; 3]; 2],
        vec![[0.0; 3]; 3],
        vec![[0.0; 3]; 2],
        LoadSource::Synthetic,
    );
    let e = Loads::new(vec![0.0, 1.0], vec![load]).unwrap_err();
    assert!(e.to_string().contains("load 'plate1' point"), "{e}");
    let t = Trajectory::new(
        labels(&["a"]),
        vec![CoordinateUnit::Radian],
        vec![0.0],
        vec![1.0],
    )
    .unwrap();
    assert!(t.with(Series::Qd, vec![0.0; 2]).is_err());
}

#[test]
fn trajectory_tables_convert_only_angles() {
    let t = Trajectory::new(
        labels(&["ankle", "pelvis_tx"]),
        vec![CoordinateUnit::Radian, CoordinateUnit::Metre],
        vec![0.0, 0.5],
        vec![std::f64::consts::PI, 1.0, 0.0, 2.0],
    )
    .unwrap()
    .with(Series::Qd, vec![1.0; 4])
    .unwrap();
    let tab = t.table(Series::Q, "Coordinates", true).unwrap();
    assert_eq!(tab.row(0), &[180.0, 1.0]);
    assert_eq!(tab.meta.in_degrees, Some(true));
    assert_eq!(t.at(Series::Qd, 1), Some(&[1.0, 1.0][..]));
    assert!(t.table(Series::Qdd, "x", false).is_none());
}

#[test]
fn warnings_are_counted_once() {
    let mut d = Diagnostics::default();
    for f in 0..4995 {
        d.warn(
            WarningCode::MarkerMissing,
            Some("RHEE"),
            Some(f),
            "marker not seen",
        );
    }
    d.warn(
        WarningCode::MarkerMissing,
        Some("LHEE"),
        Some(3),
        "marker not seen",
    );
    assert_eq!(d.warnings.len(), 2);
    assert_eq!(d.warnings[0].count, 4995);
    assert_eq!(d.warnings[0].frames.len(), 4995);
    assert_eq!(d.with_code(WarningCode::MarkerMissing).count(), 2);
}

#[test]
fn columns_are_the_inverse_of_from_columns() {
    let cols = vec![vec![1.0, 2.0, 3.0], vec![-4.0, 5.5, 6.25]];
    let t = Table::from_columns(labels(&["a", "b"]), vec![0.0, 0.1, 0.2], &cols).unwrap();
    assert_eq!(t.row(1), &[2.0, 5.5]);
    assert_eq!(t.columns().unwrap(), cols);
    let mut bad = t.clone();
    bad.data.pop();
    assert_eq!(
        bad.columns().unwrap_err(),
        talus_trial::ShapeError::Length {
            what: "table data (rows x columns)".into(),
            expected: 6,
            found: 5
        }
    );
}

#[test]
fn occurrences_keep_the_order_raised() {
    let mut d = Diagnostics::default();
    d.warn(WarningCode::NotFound, Some("A"), None, "task ignored");
    d.warn(WarningCode::Rejected, None, Some(7), "gated: A, B");
    d.warn(WarningCode::Rejected, None, Some(8), "gated: A");
    d.warn(WarningCode::Rejected, None, Some(9), "gated: A, B");
    // Three distinct warnings, the repeated one counted twice with both frames.
    assert_eq!(d.warnings.len(), 3);
    assert_eq!(d.warnings[1].frames, vec![7, 9]);
    let lines = d.lines(|f| format!("frame {f}: "));
    assert_eq!(
        lines,
        [
            "task ignored",
            "frame 7: gated: A, B",
            "frame 8: gated: A",
            "frame 9: gated: A, B"
        ]
    );
    let mut e = Diagnostics::default();
    e.warn(WarningCode::Other, None, None, "first");
    e.append(&d);
    assert_eq!(e.lines(|f| format!("{f} ")).len(), 5);
    assert_eq!(e.warnings[2].count, 2);
    let back: Diagnostics = serde_json::from_str(&serde_json::to_string(&e).unwrap()).unwrap();
    assert_eq!(back, e);
}

#[test]
fn json_round_trip_is_exact() {
    let m = Markers::new(
        labels(&["A"]),
        vec![0.0, 0.1],
        vec![[0.1, 0.2, 0.30000000000000004], [1e-300, -5.0, 7.0]],
    )
    .unwrap();
    let back: Markers = serde_json::from_str(&serde_json::to_string(&m).unwrap()).unwrap();
    assert_eq!(back, m);
    let mut t = Table::new(labels(&["x"]));
    t.push_row(0.25, &[std::f64::consts::E]).unwrap();
    let back: Table = serde_json::from_str(&serde_json::to_string(&t).unwrap()).unwrap();
    assert_eq!(back, t);
}

#[test]
fn trial_types_cross_threads() {
    fn send_sync<T: Send + Sync>() {}
    send_sync::<Markers>();
    send_sync::<Loads>();
    send_sync::<Trajectory>();
    send_sync::<Diagnostics>();
    send_sync::<Table>();
}
