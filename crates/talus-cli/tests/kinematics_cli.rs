//! `talus run` on OpenSim's BodyKinematics setup for subject01 walk1 and `talus kinematics`:
//! OpenSim 4.6's file names, headers and columns, its positions and velocities to the files'
//! 8 decimals; a setup with a MuscleAnalysis beside it writes both analyses' files; the local
//! frame's names; refusals leave nothing written.

mod common;

use std::path::{Path, PathBuf};

use common::{talus, temp_dir};

const REF: &str = "data/opensim/reference/subject01_gait2354";

/// OpenSim's setup with absolute input paths and `results` as its results_directory, written
/// into `dir`; `extra` is inserted into its AnalysisSet before the BodyKinematics.
fn setup_in(dir: &Path, refdir: &Path, extra: &str) -> PathBuf {
    let text = std::fs::read_to_string(refdir.join("subject01_Setup_BodyKinematics.xml")).unwrap();
    let abs = |f: &str| refdir.join(f).display().to_string();
    let text = text
        .replace(
            "<model_file>subject01_simbody.osim",
            &format!("<model_file>{}", abs("subject01_simbody.osim")),
        )
        .replace(
            "<coordinates_file>subject01_walk1_ik.mot",
            &format!("<coordinates_file>{}", abs("subject01_walk1_ik.mot")),
        )
        .replace(
            "<results_directory>.</results_directory>",
            "<results_directory>results</results_directory>",
        )
        .replace(
            "<BodyKinematics name=\"BodyKinematics\">",
            &format!("{extra}<BodyKinematics name=\"BodyKinematics\">"),
        );
    let p = dir.join("setup.xml");
    std::fs::write(&p, text).unwrap();
    p
}

/// Worst absolute difference of two tables with the same labels and rows.
fn worst(a: &talus_io::Table, b: &talus_io::Table) -> f64 {
    assert_eq!(a.labels, b.labels);
    assert_eq!(a.nrows(), b.nrows());
    a.data
        .iter()
        .zip(&b.data)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn run_on_opensims_setup_writes_its_files_with_its_numbers() {
    let Some(refdir) = talus_testkit::shared_or_skip("kinematics_cli_run", REF) else {
        return;
    };
    let d = temp_dir("kinematics_cli", "run");
    let setup = setup_in(&d, &refdir, "");
    let (code, _, err) = talus(&["run", setup.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    for k in ["pos", "vel", "acc"] {
        let name = format!("subject01_walk1_BodyKinematics_{k}_global.sto");
        let ours = talus_io::read_sto(d.join("results").join(&name)).unwrap();
        let theirs = talus_io::read_sto(refdir.join(&name)).unwrap();
        assert_eq!(ours.meta.name, theirs.meta.name);
        assert_eq!(ours.meta.in_degrees, Some(true));
        assert_eq!(
            ours.meta.comments, theirs.meta.comments,
            "{name} description"
        );
        let w = worst(&ours, &theirs);
        eprintln!("{name}: worst {w:.2e}");
        if k != "acc" {
            // OpenSim writes 8 decimals (rounding up to 5e-9); measured 5.0e-9.
            assert!(w <= 1e-8, "{name}: {w}");
        }
        for r in 0..ours.nrows() {
            assert!((ours.time[r] - theirs.time[r]).abs() < 1e-8);
        }
    }
    // A file talus did not write in the way: refused (exit 2), nothing replaced.
    let results = d.join("results");
    let foreign = results.join("subject01_walk1_BodyKinematics_acc_global.sto");
    std::fs::write(&foreign, "not talus's").unwrap();
    let pos = results.join("subject01_walk1_BodyKinematics_pos_global.sto");
    let before = std::fs::read(&pos).unwrap();
    let (code, _, err) = talus(&["kinematics", "--setup", setup.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--force"), "{err}");
    assert_eq!(std::fs::read(&pos).unwrap(), before);
    assert_eq!(std::fs::read_to_string(&foreign).unwrap(), "not talus's");
}

#[test]
fn run_with_a_muscle_analysis_beside_writes_both() {
    let Some(refdir) = talus_testkit::shared_or_skip("kinematics_cli_both", REF) else {
        return;
    };
    let d = temp_dir("kinematics_cli", "both");
    let setup = setup_in(
        &d,
        &refdir,
        "<MuscleAnalysis name=\"MuscleAnalysis\"><on>true</on></MuscleAnalysis>",
    );
    let (code, _, err) = talus(&["run", setup.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("is not run"), "{err}");
    let out = d.join("results");
    for f in [
        "subject01_walk1_BodyKinematics_pos_global.sto",
        "subject01_walk1_BodyKinematics_vel_global.sto",
        "subject01_walk1_BodyKinematics_acc_global.sto",
        "subject01_walk1_PathAnalysis_length.sto",
        "subject01_walk1_PathAnalysis_MomentArm_knee_angle_r.sto",
    ] {
        assert!(out.join(f).is_file(), "{f} missing; {err}");
    }
    let ours =
        talus_io::read_sto(out.join("subject01_walk1_BodyKinematics_vel_global.sto")).unwrap();
    let theirs =
        talus_io::read_sto(refdir.join("subject01_walk1_BodyKinematics_vel_global.sto")).unwrap();
    // as above: the files' 8 decimals
    assert!(worst(&ours, &theirs) <= 1e-8);
}

#[test]
fn kinematics_flags_local_frame_and_refusals() {
    let Some(refdir) = talus_testkit::shared_or_skip("kinematics_cli_flags", REF) else {
        return;
    };
    let d = temp_dir("kinematics_cli", "flags");
    let model = refdir.join("subject01_simbody.osim");
    let ik = refdir.join("subject01_walk1_ik.mot");
    let (m, q) = (model.to_str().unwrap(), ik.to_str().unwrap());
    let out = d.join("bk");
    let (code, _, err) = talus(&[
        "kinematics",
        "--model",
        m,
        "--coordinates",
        q,
        "--lowpass",
        "6",
        "--local",
        "--bodies",
        "calcn_r",
        "center_of_mass",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let vel = talus_io::read_sto(out.join("subject01_walk1_ik_BodyKinematics_vel_bodyLocal.sto"))
        .unwrap();
    assert!(
        out.join("subject01_walk1_ik_BodyKinematics_acc_bodyLocal.sto")
            .is_file()
    );
    let pos =
        talus_io::read_sto(out.join("subject01_walk1_ik_BodyKinematics_pos_global.sto")).unwrap();
    let labels = [
        "calcn_r_X",
        "calcn_r_Y",
        "calcn_r_Z",
        "calcn_r_Ox",
        "calcn_r_Oy",
        "calcn_r_Oz",
        "center_of_mass_X",
        "center_of_mass_Y",
        "center_of_mass_Z",
    ];
    assert_eq!(vel.labels, labels);
    assert!(
        vel.meta
            .comments
            .iter()
            .any(|c| c.contains("expressed in the body-local frame"))
    );
    // Positions stay global: equal to OpenSim's global file's columns (8 decimals).
    let theirs =
        talus_io::read_sto(refdir.join("subject01_walk1_BodyKinematics_pos_global.sto")).unwrap();
    for l in labels {
        let (a, b) = (pos.column(l).unwrap(), theirs.column(l).unwrap());
        let w = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(w <= 1e-8, "{l}: {w}");
    }
    // An unknown body: an error naming it, nothing written.
    let out2 = d.join("bk2");
    let (code, _, err) = talus(&[
        "kinematics",
        "--model",
        m,
        "--coordinates",
        q,
        "--bodies",
        "calcaneus",
        "--out",
        out2.to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("calcaneus"), "{err}");
    assert!(std::fs::read_dir(&out2).map_or(true, |mut r| r.next().is_none()));
    // An output over the coordinates file is refused.
    let (code, _, err) = talus(&[
        "kinematics",
        "--model",
        m,
        "--coordinates",
        q,
        "--out",
        refdir.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn kinematics_on_a_talus_foot_model_writes_the_segment_angles() {
    let d = temp_dir("kinematics_cli", "foot");
    let model = d.join("foot15.osim");
    let (code, _, err) = talus(&[
        "foot",
        "export",
        "--dof",
        "15",
        "--out",
        model.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let m = talus_osim::load_model(&model).unwrap().model;
    // A smooth motion of every coordinate (radians, metres), 101 frames at 100 Hz.
    let names: Vec<String> = m.coordinates().iter().map(|c| c.name.clone()).collect();
    let mut t = talus_io::Table::new(names.clone());
    t.meta.in_degrees = Some(false);
    for i in 0..=100 {
        let time = i as f64 / 100.0;
        let row: Vec<f64> = (0..names.len())
            .map(|k| 0.2 * (2.0 * std::f64::consts::PI * (0.5 + 0.1 * k as f64) * time).sin())
            .collect();
        t.push_row(time, &row).unwrap();
    }
    let q = d.join("motion.mot");
    talus_io::write_sto(&q, &t).unwrap();
    let out = d.join("bk");
    let (code, _, err) = talus(&[
        "kinematics",
        "--model",
        model.to_str().unwrap(),
        "--coordinates",
        q.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let angles =
        talus_io::read_sto(out.join("motion_BodyKinematics_foot_segment_angles.sto")).unwrap();
    assert_eq!(angles.ncols(), 2 * 4 * 3, "{:?}", angles.labels);
    assert_eq!(angles.labels[0], "shank_calcaneus_r_sagittal");
    // The file holds the library's angles over the same splined coordinates.
    let (traj, _) = talus_tools::analyze::coordinates(
        &m,
        &talus_tools::analyze::AnalyzeInput { coordinates: &t },
        &talus_tools::analyze::AnalyzeSettings::default(),
    )
    .unwrap();
    let pairs = talus_tools::segment_angles::foot_pairs(&m);
    let lib = talus_tools::segment_angles::relative_angles(&m, &traj, &pairs).unwrap();
    // the file's numbers are shortest round-trip: exact
    assert_eq!(angles.data, lib.data);
    assert!(lib.data.iter().any(|v| v.abs() > 5.0), "motion too small");
}
