//! The rules a coordinate table must meet before a tool computes with it (talus-tools
//! `motion` module doc): a table that is not a motion of the model (it matches none of its
//! free coordinates, or fewer than half of them with fewer than half of its own columns) is an
//! error naming columns and coordinates, not a default pose; a value that is not finite or a
//! rotation beyond 10 turns is an error naming column, row and time. Legitimate tables pass:
//! OpenSim's IK motion of gait2354, a motion omitting locked coordinates, a gait2354 motion on
//! the KUL foot model (foot coordinates held at default, with warnings), OpenSim 4 states paths
//! among other columns, a motion of a single joint.

use talus_foot::{Dof, FootOptions, Sides};
use talus_model::{Model, MotionType};
use talus_tools::ToolError;
use talus_tools::analyze::{AnalyzeInput, AnalyzeSettings};
use talus_tools::coordinates_from_table;
use talus_tools::id::{IdInput, IdSettings};
use talus_trial::{Loads, Table, WarningCode};

fn foot() -> Model {
    talus_foot::build_foot(&FootOptions {
        sides: Sides::Right,
        ..FootOptions::with_dof(Dof::Eight)
    })
    .expect("foot model")
}

/// A table with `labels`, 20 rows 0.01 s apart, every value `value(row, column)`.
fn table(labels: &[String], value: impl Fn(usize, usize) -> f64) -> Table {
    let mut t = Table::new(labels.to_vec());
    for r in 0..20 {
        let row: Vec<f64> = (0..labels.len()).map(|c| value(r, c)).collect();
        t.push_row(r as f64 * 0.01, &row).expect("row");
    }
    t
}

fn names(model: &Model) -> Vec<String> {
    model.coordinates().iter().map(|c| c.name.clone()).collect()
}

/// ID and analyze on `t`: both results, errors as text.
fn id_and_analyze(model: &Model, t: &Table) -> [Result<(), ToolError>; 2] {
    let id = talus_tools::id::run(
        model,
        &IdInput {
            coordinates: t,
            loads: &Loads::none(),
        },
        &IdSettings::default(),
    )
    .map(|_| ());
    let an = talus_tools::analyze::run(
        model,
        &AnalyzeInput { coordinates: t },
        &AnalyzeSettings::default(),
    )
    .map(|_| ());
    [id, an]
}

#[test]
fn a_table_of_another_model_is_refused_naming_columns_and_coordinates() {
    let model = foot();
    let other: Vec<String> = ["r_shoulder_elev", "r_elbow_flex", "ground_force_vx"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let t = table(&other, |r, _| 0.01 * r as f64);
    let e = coordinates_from_table(&model, &t).expect_err("no column matches");
    let ToolError::CoordinatesUnmatched {
        matched_free,
        free,
        ref unmatched_columns,
        ref model_coordinates,
        ..
    } = e
    else {
        panic!("{e:?}");
    };
    assert_eq!(matched_free, 0);
    assert_eq!(free, model.nq(), "every coordinate of the foot is free");
    assert!(unmatched_columns.contains("'r_elbow_flex'"), "{e}");
    assert!(
        model_coordinates.contains(&format!("'{}'", model.coordinates()[0].name)),
        "{e}"
    );
    // A long list is cut: six names, then how many more.
    assert!(
        model_coordinates.contains(&format!("and {} more", model.nq() - 6)),
        "{e}"
    );
    for r in id_and_analyze(&model, &t) {
        assert_eq!(r, Err(e.clone()), "ID and analyze refuse it the same way");
    }
}

#[test]
fn a_table_mostly_of_other_columns_matching_few_coordinates_is_refused() {
    let model = foot();
    let nq = model.nq();
    // One coordinate among nine other columns: 1 of nq coordinates, 1 of 10 columns.
    let mut labels: Vec<String> = (0..9).map(|i| format!("emg_{i}")).collect();
    labels.push(model.coordinates()[nq - 1].name.clone());
    let t = table(&labels, |_, _| 0.0);
    let e = coordinates_from_table(&model, &t).expect_err("too few");
    assert!(
        matches!(
            e,
            ToolError::CoordinatesUnmatched {
                matched_free: 1,
                matched_columns: 1,
                columns: 10,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("'emg_0'"), "{e}");
    // The same coordinate alone (a one-joint sweep): every column is a coordinate, accepted;
    // the others are held at their defaults and listed as missing.
    let t = table(&labels[9..], |r, _| 0.02 * r as f64);
    let m = coordinates_from_table(&model, &t).expect("a one-joint motion");
    assert_eq!(m.missing.len(), nq - 1);
    assert_eq!(m.q[5][nq - 1], 0.1, "the column is used as given (rad)");
    // Half the coordinates among as many other columns: accepted (half matches).
    let mut labels: Vec<String> = names(&model)[..nq / 2].to_vec();
    labels.extend((0..nq / 2 + 3).map(|i| format!("other_{i}")));
    let t = table(&labels, |_, _| 0.0);
    coordinates_from_table(&model, &t).expect("half of the coordinates");
}

#[test]
fn values_beyond_ten_turns_or_not_finite_are_refused_naming_column_row_and_time() {
    let model = foot();
    let all = names(&model);
    let k = model
        .coordinates()
        .iter()
        .position(|c| c.motion_type == MotionType::Rotational)
        .expect("a rotation");
    let tx = model
        .coordinates()
        .iter()
        .position(|c| c.motion_type == MotionType::Translational)
        .expect("a translation");
    // In degrees: 3599 degrees passes, 3601 does not (10 turns = 3600 degrees).
    let at = |v: f64| {
        move |r: usize, c: usize| {
            if r == 7 && c == k { v } else { 0.0 }
        }
    };
    let mut t = table(&all, at(3599.0));
    t.meta.in_degrees = Some(true);
    coordinates_from_table(&model, &t).expect("3599 degrees is within the bound");
    let mut t = table(&all, at(-3601.0));
    t.meta.in_degrees = Some(true);
    let e = coordinates_from_table(&model, &t).expect_err("beyond 10 turns");
    assert_eq!(
        e,
        ToolError::CoordinateValue {
            column: all[k].clone(),
            row: 8,
            time: 0.07,
            value: -3601.0,
            problem: "a rotation beyond 10 turns (3600 degrees), which is no joint angle".into(),
        }
    );
    assert!(
        e.to_string()
            .contains(&format!("column '{}', data row 8 (t = 0.07 s)", all[k])),
        "{e}"
    );
    for r in id_and_analyze(&model, &t) {
        assert_eq!(r, Err(e.clone()));
    }
    // In radians the bound is 20 pi.
    let t = table(&all, at(62.8));
    coordinates_from_table(&model, &t).expect("62.8 rad < 20 pi");
    let t = table(&all, at(62.9));
    assert!(matches!(
        coordinates_from_table(&model, &t),
        Err(ToolError::CoordinateValue { row: 8, .. })
    ));
    // A translation has no such bound (a walk can be long), but must be finite.
    let t = table(&all, |r, c| if c == tx { 100.0 * r as f64 } else { 0.0 });
    coordinates_from_table(&model, &t).expect("translations of any finite size");
    let t = table(&all, |r, c| if r == 3 && c == tx { f64::NAN } else { 0.0 });
    let e = coordinates_from_table(&model, &t).expect_err("NaN");
    assert!(
        matches!(e, ToolError::CoordinateValue { row: 4, ref problem, .. } if problem == "not a finite number"),
        "{e:?}"
    );
    for r in id_and_analyze(&model, &t) {
        // (NaN != NaN: compared as text.)
        assert_eq!(r.map_err(|e| e.to_string()), Err(e.to_string()));
    }
    // A corrupt value in a column that is no coordinate is not the tools' business.
    let mut labels = all.clone();
    labels.push("notes".into());
    let n = labels.len();
    let t = table(&labels, |r, c| if r == 3 && c == n - 1 { 1e9 } else { 0.0 });
    coordinates_from_table(&model, &t).expect("unused columns are not checked");
}

#[test]
fn state_paths_among_other_columns_match() {
    let model = foot();
    let mut labels = Vec::new();
    for c in model.coordinates() {
        labels.push(format!("/jointset/{}/{}/value", "j", c.name));
        labels.push(format!("/jointset/{}/{}/speed", "j", c.name));
    }
    labels.extend((0..3 * model.nq()).map(|i| format!("/forceset/m{i}/activation")));
    let t = table(&labels, |_, _| 0.0);
    let m = coordinates_from_table(&model, &t).expect("a states file");
    assert!(m.missing.is_empty(), "{:?}", m.missing);
    assert_eq!(
        m.unused.len(),
        4 * model.nq(),
        "speeds and activations unused"
    );
}

#[test]
fn shared_motions_of_the_model_and_of_a_model_before_its_feet_were_replaced_pass() {
    let (Some(gait), Some(mot), Some(kul), Some(poses)) = (
        talus_testkit::shared_or_skip(
            "coordinate_rules",
            "data/opensim/reference/subject01_gait2354/subject01_simbody.osim",
        ),
        talus_testkit::shared_or_skip(
            "coordinate_rules",
            "data/opensim/reference/subject01_gait2354/subject01_walk1_ik.mot",
        ),
        talus_testkit::shared_or_skip(
            "coordinate_rules",
            "data/kul_foot/DetailedFootModel_MTparam.osim",
        ),
        talus_testkit::shared_or_skip("coordinate_rules", "data/kul_foot/reference/poses.mot"),
    ) else {
        return;
    };
    let gait = talus_osim::load_model(&gait).expect("gait2354").model;
    let kul = talus_osim::load_model(&kul).expect("KUL foot model").model;
    let mot = talus_io::read_sto(&mot).expect("IK motion");
    let poses = talus_io::read_sto(&poses).expect("poses");

    // OpenSim's IK of gait2354: every coordinate.
    let m = coordinates_from_table(&gait, &mot).expect("walk1 IK");
    assert!(m.missing.is_empty(), "{:?}", m.missing);

    // The KUL model's poses without its four locked wrist coordinates: accepted.
    let locked: Vec<&str> = kul
        .coordinates()
        .iter()
        .filter(|c| c.locked)
        .map(|c| c.name.as_str())
        .collect();
    assert_eq!(locked.len(), 4, "{locked:?}");
    let keep: Vec<usize> = (0..poses.ncols())
        .filter(|&c| !locked.contains(&poses.labels[c].as_str()))
        .collect();
    let columns: Vec<Vec<f64>> = keep
        .iter()
        .map(|&c| (0..poses.nrows()).map(|r| poses.row(r)[c]).collect())
        .collect();
    let without = Table::from_columns(
        keep.iter().map(|&c| poses.labels[c].clone()).collect(),
        poses.time.clone(),
        &columns,
    )
    .expect("table");
    let m = coordinates_from_table(&kul, &without).expect("locked coordinates omitted");
    assert_eq!(m.missing.len(), 4);

    // gait2354's walk on the KUL model (feet replaced): fewer than half of the KUL model's
    // free coordinates, but most of the motion's columns, match: accepted, the foot held at
    // its default, and ID warns about each coordinate it lacks.
    let m = coordinates_from_table(&kul, &mot).expect("a motion before the feet changed");
    let free = kul.coordinates().iter().filter(|c| !c.locked).count();
    let given = kul.nq() - m.missing.len();
    assert!(
        2 * given < free,
        "{given} of {free}: the second rule is needed"
    );
    let id = talus_tools::id::run(
        &kul,
        &IdInput {
            coordinates: &mot,
            loads: &Loads::none(),
        },
        &IdSettings::default(),
    )
    .expect("ID runs");
    let warned: Vec<_> = id
        .diagnostics
        .with_code(WarningCode::CoordinateMissing)
        .collect();
    assert_eq!(
        warned.len(),
        m.missing.len(),
        "one warning per missing coordinate"
    );

    // The other way round, the KUL poses on gait2354: their full-body columns match most of
    // gait2354's coordinates.
    coordinates_from_table(&gait, &poses).expect("most of gait2354 is given");
}
