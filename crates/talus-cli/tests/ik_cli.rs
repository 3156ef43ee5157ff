//! The `talus ik` binary end to end on subject01 walk1 (gait2354, shared data):
//!
//! * `--setup ... --out TMP/walk1_ik.mot` writes the OpenSim 4 `.mot` (151 rows,
//!   `inDegrees=yes`), the marker-errors `.sto` and the diagnostics beside `--out`, and nothing
//!   else (the temp folder holds exactly those three; the setup and reference folders are
//!   unchanged).
//! * `--method kalman --weights auto` (0.5 s of the trial) writes the q/qd/qdd states, and qd
//!   agrees with a finite difference of q.
//! * `--weights auto` writes the IMD weights table (signed; the 12 calcaneus markers of
//!   gait2354's foot segments, weights in [0.25, 2], the same weights the tool used) and
//!   summarises them per body; `--weight-bodies` restricts them, names no unknown body and
//!   needs `--weights auto`; a foreign file where the table goes is refused.
//! * `--weights FILE` in the `marker weight` text format: a file equal to the setup weights
//!   gives the setup's result; a file leaving one marker out uses one marker fewer; a bad line
//!   is an error naming file and line.
//! * A missing marker file and a garbled `.trc` give exit code 1 and a message naming the file
//!   (and the line) and write nothing.

mod common;
use common::TempDir;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

const SETUP: &str = "data/opensim/subject01_gait2354/subject01_Setup_IK.xml";
const REF_DIR: &str = "data/opensim/reference/subject01_gait2354";

/// Exit code and stderr of one run.
fn talus(args: &[&str]) -> (i32, String) {
    let (code, _, err) = common::talus(args);
    (code, err)
}

fn tmp(name: &str) -> TempDir {
    common::temp_dir("ik_cli", name)
}

/// File names in a folder (not recursive).
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("read folder")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Every file under a folder with its size and modification time.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, (u64, Option<SystemTime>)> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("read folder") {
            let e = e.expect("entry");
            let md = e.metadata().expect("metadata");
            if md.is_dir() {
                stack.push(e.path());
            } else {
                out.insert(e.path(), (md.len(), md.modified().ok()));
            }
        }
    }
    out
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// Reads the `marker weight` pairs of the setup's IKTaskSet (the IKMarkerTask elements with
/// apply = true), with a small XML reader of our own so the test does not use the code under
/// test to derive its expectation.
fn setup_marker_weights(setup: &Path) -> Vec<(String, f64)> {
    let text = std::fs::read_to_string(setup).expect("setup");
    let doc = roxmltree::Document::parse(&text).expect("setup XML");
    doc.descendants()
        .filter(|n| n.has_tag_name("IKMarkerTask"))
        .filter(|n| {
            n.children()
                .find(|c| c.has_tag_name("apply"))
                .and_then(|c| c.text())
                .is_none_or(|t| t.trim() != "false")
        })
        .map(|n| {
            let w = n
                .children()
                .find(|c| c.has_tag_name("weight"))
                .and_then(|c| c.text())
                .map_or(1.0, |t| t.trim().parse().expect("weight"));
            (n.attribute("name").expect("name").to_string(), w)
        })
        .collect()
}

/// `markers_used` of every diagnostics row.
fn markers_used(diag: &Path) -> Vec<usize> {
    let text = std::fs::read_to_string(diag).expect("diagnostics");
    // The first line is talus' signature comment (`# written by talus ...`).
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().expect("header").split('\t').collect();
    let k = header
        .iter()
        .position(|h| *h == "markers_used")
        .expect("markers_used column");
    lines
        .map(|l| l.split('\t').nth(k).expect("field").parse().expect("count"))
        .collect()
}

fn worst_markers(diag: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(diag).expect("diagnostics");
    // The first line is talus' signature comment (`# written by talus ...`).
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().expect("header").split('\t').collect();
    let k = header
        .iter()
        .position(|h| *h == "worst_marker")
        .expect("worst_marker column");
    lines
        .map(|l| l.split('\t').nth(k).expect("field").to_string())
        .collect()
}

#[test]
fn setup_run_writes_three_files_beside_out_and_nothing_else() {
    let Some(setup) = talus_testkit::shared_or_skip("ik_cli", SETUP) else {
        return;
    };
    let Some(refdir) = talus_testkit::shared_or_skip("ik_cli", REF_DIR) else {
        return;
    };
    let setup_dir = setup.parent().expect("setup folder").to_path_buf();
    let before = (snapshot(&setup_dir), snapshot(&refdir));
    let d = tmp("setup");
    let out = d.join("walk1_ik.mot");
    let (code, err) = talus(&["ik", "--setup", s(&setup), "--out", s(&out)]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        names(&d),
        [
            "walk1_ik.mot",
            "walk1_ik_diagnostics.tsv",
            "walk1_ik_marker_errors.sto"
        ],
        "exactly the motion, the marker errors and the diagnostics, beside --out"
    );
    let after = (snapshot(&setup_dir), snapshot(&refdir));
    assert!(before == after, "setup and reference folders unchanged");

    // OpenSim 4 header, as OpenSim's own subject01_walk1_ik.mot.
    let text = std::fs::read_to_string(&out).expect("mot");
    let header: Vec<&str> = text.lines().take_while(|l| *l != "endheader").collect();
    assert_eq!(header.first(), Some(&"Coordinates"), "{header:?}");
    for line in ["version=1", "nRows=151", "inDegrees=yes"] {
        assert!(header.contains(&line), "header has {line}: {header:?}");
    }
    assert!(
        header.iter().any(|l| l.starts_with("nColumns=")),
        "{header:?}"
    );
    let mot = talus_io::read_sto(&out).expect("mot parses");
    assert_eq!(mot.nrows(), 151, "every frame of 0..2.5 s");
    assert_eq!(mot.meta.in_degrees, Some(true));
    // The reference .mot from OpenSim 4.6 has the same coordinate columns (OpenSim lists them
    // in CoordinateSet order, we in q order; readers match columns by name).
    let reference = talus_io::read_sto(refdir.join("subject01_walk1_ik.mot")).expect("reference");
    let mut ours = mot.labels.clone();
    let mut theirs = reference.labels.clone();
    ours.sort();
    theirs.sort();
    assert_eq!(ours, theirs, "same coordinate columns");
    // Degrees, not radians: knee flexion of walking peaks well above 2 "units" (≈ 60 deg).
    let knee = mot.column("knee_angle_r").expect("knee column");
    assert!(
        talus_testkit::peak_abs(&knee) > 20.0,
        "knee in degrees: peak {}",
        talus_testkit::peak_abs(&knee)
    );

    let errs = talus_io::read_sto(d.join("walk1_ik_marker_errors.sto")).expect("errors parse");
    assert_eq!(errs.nrows(), 151, "one row a frame");
    assert_eq!(
        errs.labels,
        [
            "total_squared_error",
            "marker_error_RMS",
            "marker_error_max"
        ]
    );
    let used = markers_used(&d.join("walk1_ik_diagnostics.tsv"));
    assert_eq!(used.len(), 151, "one diagnostics row a frame");
}

#[test]
fn kalman_auto_weights_writes_states() {
    let Some(setup) = talus_testkit::shared_or_skip("ik_cli", SETUP) else {
        return;
    };
    let d = tmp("kalman");
    let out = d.join("walk1_kalman.mot");
    let (code, err) = talus(&[
        "ik",
        "--setup",
        s(&setup),
        "--method",
        "kalman",
        "--weights",
        "auto",
        "--time-range",
        "0.5",
        "1.0",
        "--out",
        s(&out),
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        names(&d),
        [
            "walk1_kalman.mot",
            "walk1_kalman_diagnostics.tsv",
            "walk1_kalman_marker_errors.sto",
            "walk1_kalman_marker_weights.tsv",
            "walk1_kalman_states.sto"
        ],
        "motion, errors, diagnostics, IMD weights and states beside --out"
    );
    let mot = talus_io::read_sto(&out).expect("mot");
    let st = talus_io::read_sto(d.join("walk1_kalman_states.sto")).expect("states");
    assert_eq!(st.nrows(), mot.nrows(), "one state row per motion row");
    // 0.5..1.0 s at 60 Hz: 30 intervals, 31 rows (one either way for the file's time rounding).
    assert!(
        (30..=32).contains(&st.nrows()),
        "rows in 0.5..1.0 s: {}",
        st.nrows()
    );
    assert!(
        st.time[0] >= 0.5 - 1.0 / 60.0 && st.time[st.nrows() - 1] <= 1.0 + 1.0 / 60.0,
        "times within the range (to one frame): {} .. {}",
        st.time[0],
        st.time[st.nrows() - 1]
    );
    for c in &mot.labels {
        for suffix in ["", "_u", "_dudt"] {
            assert!(
                st.col_index(&format!("{c}{suffix}")).is_some(),
                "states have {c}{suffix}"
            );
        }
    }
    // The states' q equals the .mot's (same run, same units).
    let q_mot = mot.column("knee_angle_r").expect("knee");
    let q_st = st.column("knee_angle_r").expect("knee state");
    assert_eq!(q_mot.len(), q_st.len());
    for (a, b) in q_mot.iter().zip(&q_st) {
        // 1e-6 deg: both files print the same f64 with at least 8 decimals.
        assert!((a - b).abs() < 1e-6, "q in .mot {a} vs states {b}");
    }
    // qd is the derivative of q: a central difference of the smoothed knee angle agrees with
    // knee_angle_r_u to 5 % of its peak (a smoother's states are consistent with its
    // constant-acceleration motion model; the central difference errs by dt^2/6 * jerk,
    // measured 0.9 % of the peak here, so 5 % leaves room without hiding a wrong derivative,
    // which would be off by the order of the peak itself).
    let u = st.column("knee_angle_r_u").expect("knee speed");
    let t = &st.time;
    let mut worst = 0.0f64;
    for i in 1..t.len() - 1 {
        let fd = (q_st[i + 1] - q_st[i - 1]) / (t[i + 1] - t[i - 1]);
        worst = worst.max((fd - u[i]).abs());
    }
    let peak = talus_testkit::peak_abs(&u);
    eprintln!("knee: central difference vs qd {worst:.4} deg/s, peak qd {peak:.1} deg/s");
    assert!(peak > 10.0, "knee speed peaks above 10 deg/s: {peak}");
    assert!(
        worst <= 0.05 * peak,
        "central difference vs qd: {worst} deg/s, peak {peak}"
    );
}

#[test]
fn weights_file_is_used() {
    let Some(setup) = talus_testkit::shared_or_skip("ik_cli", SETUP) else {
        return;
    };
    let d = tmp("weights");
    let weights = setup_marker_weights(&setup);
    assert!(
        weights.iter().any(|(n, _)| n == "Top.Head"),
        "the setup has Top.Head"
    );
    // File 1: the setup's weights, with comments and blank lines.
    let mut same = String::from("# the setup's marker weights\n\n");
    for (n, w) in &weights {
        same.push_str(&format!("{n}\t{w}   # from the setup\n"));
    }
    let same_path = d.join("same.txt");
    std::fs::write(&same_path, same).expect("write");
    // File 2: the same without Top.Head.
    let mut fewer = String::new();
    for (n, w) in weights.iter().filter(|(n, _)| n != "Top.Head") {
        fewer.push_str(&format!("{n} {w}\n"));
    }
    let fewer_path = d.join("fewer.txt");
    std::fs::write(&fewer_path, fewer).expect("write");

    let run = |tag: &str, w: Option<&Path>| -> PathBuf {
        let out = d.join(format!("{tag}.mot"));
        let mut args = vec!["ik", "--setup", s(&setup), "--out", s(&out)];
        // 0.5 s keeps the three runs short.
        args.extend(["--time-range", "0", "0.5"]);
        if let Some(w) = w {
            args.extend(["--weights", s(w)]);
        }
        let (code, err) = talus(&args);
        assert_eq!(code, 0, "{tag}: {err}");
        out
    };
    let base = run("base", None);
    let same = run("same", Some(&same_path));
    let fewer = run("fewer", Some(&fewer_path));
    let tb = talus_io::read_sto(&base).expect("base");
    let ts = talus_io::read_sto(&same).expect("same");
    assert_eq!(tb.labels, ts.labels);
    assert_eq!(tb.nrows(), ts.nrows());
    // Exactly equal: the same weights make the same deterministic problem.
    assert_eq!(
        tb.data, ts.data,
        "the setup's weights from a file give the setup's result"
    );

    let ub = markers_used(&d.join("base_diagnostics.tsv"));
    let uf = markers_used(&d.join("fewer_diagnostics.tsv"));
    assert_eq!(ub.len(), uf.len());
    for (f, (b, x)) in ub.iter().zip(&uf).enumerate() {
        // Top.Head is visible throughout walk1, so leaving it out uses exactly one fewer.
        assert_eq!(*x + 1, *b, "frame {f}: one marker fewer");
    }
    assert!(
        worst_markers(&d.join("fewer_diagnostics.tsv"))
            .iter()
            .all(|w| w != "Top.Head"),
        "Top.Head is not a task"
    );
    let tf = talus_io::read_sto(&fewer).expect("fewer");
    assert_ne!(tb.data, tf.data, "a different weighting changes the result");
}

#[test]
fn bad_weights_line_names_file_and_line() {
    let Some(setup) = talus_testkit::shared_or_skip("ik_cli", SETUP) else {
        return;
    };
    let d = tmp("bad_weights");
    let out = d.join("o.mot");
    for (tag, body, needle) in [
        (
            "nan",
            "# weights\nR.ASIS 10\nR.Heel ten\n",
            "'ten' is not a number",
        ),
        (
            "three",
            "R.ASIS 10\n\nR.Heel 1 2\n",
            "expected 'marker weight'",
        ),
        ("neg", "R.ASIS 10\n# c\nR.Heel -1\n", ">= 0"),
    ] {
        let w = d.join(format!("{tag}.txt"));
        std::fs::write(&w, body).expect("write");
        let (code, err) = talus(&[
            "ik",
            "--setup",
            s(&setup),
            "--weights",
            s(&w),
            "--out",
            s(&out),
        ]);
        assert_eq!(code, 1, "{tag}: {err}");
        assert!(
            err.contains(&format!("{}:3:", w.display())),
            "{tag}: names file and line 3: {err}"
        );
        assert!(err.contains(needle), "{tag}: says what is wrong: {err}");
        assert!(err.contains("R.Heel"), "{tag}: names the marker: {err}");
    }
    assert_eq!(
        names(&d),
        ["nan.txt", "neg.txt", "three.txt"],
        "nothing written"
    );
}

#[test]
fn missing_marker_file_names_it() {
    let Some(setup) = talus_testkit::shared_or_skip("ik_cli", SETUP) else {
        return;
    };
    let d = tmp("missing_trc");
    let trc = d.join("no_such_trial.trc");
    let out = d.join("o.mot");
    let (code, err) = talus(&[
        "ik",
        "--setup",
        s(&setup),
        "--markers",
        s(&trc),
        "--out",
        s(&out),
    ]);
    // A named input that does not exist: the command cannot run as given (exit 2), before
    // anything is read.
    assert_eq!(code, 2, "{err}");
    assert!(err.contains(s(&trc)), "names the marker file: {err}");
    assert!(names(&d).is_empty(), "nothing written");
}

#[test]
fn garbled_trc_names_file_and_line() {
    let Some(setup) = talus_testkit::shared_or_skip("ik_cli", SETUP) else {
        return;
    };
    let d = tmp("garbled_trc");
    let trc = d.join("garbled.trc");
    // A three-marker trial written by hand; line 8 (second data row) has a non-number.
    std::fs::write(
        &trc,
        "PathFileType\t4\t(X/Y/Z)\tgarbled.trc\n\
         DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n\
         60.00\t60.00\t3\t3\tmm\t60.00\t1\t3\n\
         Frame#\tTime\tR.ASIS\t\t\tL.ASIS\t\t\tV.Sacral\t\t\n\
         \t\tX1\tY1\tZ1\tX2\tY2\tZ2\tX3\tY3\tZ3\n\
         \n\
         1\t0.0\t617.2\t1055.3\t170.8\t639.6\t1044.3\t-88.9\t430.9\t1051.3\t30.0\n\
         2\t0.0167\t618.0\t1053.2\tabc\t641.2\t1042.3\t-90.9\t432.3\t1050.2\t26.8\n\
         3\t0.0333\t618.7\t1051.0\t166.2\t642.8\t1040.3\t-92.9\t433.8\t1049.2\t23.7\n",
    )
    .expect("write");
    let out = d.join("o.mot");
    let (code, err) = talus(&[
        "ik",
        "--setup",
        s(&setup),
        "--markers",
        s(&trc),
        "--out",
        s(&out),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains(&format!("{}:8:", trc.display())),
        "names the file and line 8: {err}"
    );
    assert!(err.contains("'abc'"), "quotes the bad field: {err}");
    assert_eq!(names(&d), ["garbled.trc"], "nothing written");
}

/// One marker sample 1 m off (frame 40 of walk1, R.ASIS x): per-frame IK drops it for that
/// frame and says so (warning code `rejected`, naming the marker); with `--keep-outliers` it is
/// used, as OpenSim uses it. Against the solution of the clean trial, the frame's rotations
/// are off by 7.2 degrees RMS (15.7 max, hip flexion) when the sample is rejected and by 28.5
/// (56.8, knee) when it is kept: walk1's pelvis has three markers, and without R.ASIS its
/// orientation rests on the thigh markers through the hips, as at a frame where the marker is
/// missing. Every other frame stays the clean trial's solution.
#[test]
fn an_outlier_is_rejected_unless_kept() {
    let Some(setup) = talus_testkit::shared_or_skip("ik_cli", SETUP) else {
        return;
    };
    let d = tmp("outlier");
    let clean_trc = setup.parent().unwrap().join("subject01_walk1.trc");
    let trc_text = std::fs::read_to_string(&clean_trc).expect("trc");
    let mut lines: Vec<String> = trc_text.lines().map(str::to_string).collect();
    let row = lines
        .iter()
        .position(|l| l.starts_with("40\t"))
        .expect("frame 40");
    let mut f: Vec<String> = lines[row].split('\t').map(str::to_string).collect();
    let x: f64 = f[2].trim().parse().expect("R.ASIS x");
    f[2] = format!("{}", x + 1000.0);
    lines[row] = f.join("\t");
    let trc = d.join("walk_outlier.trc");
    std::fs::write(&trc, lines.join("\n") + "\n").unwrap();
    let run = |name: &str, markers: &Path, extra: &[&str]| {
        let out = d.join(name);
        let mut args = vec![
            "ik",
            "--setup",
            s(&setup),
            "--markers",
            s(markers),
            "--out",
            s(&out),
        ];
        args.extend_from_slice(extra);
        let (code, err) = talus(&args);
        assert_eq!(code, 0, "{err}");
        (talus_io::read_sto(&out).expect("motion"), err)
    };
    let (clean, _) = run("clean.mot", &clean_trc, &[]);
    let (robust, err) = run("robust.mot", &trc, &[]);
    assert!(
        err.lines()
            .any(|l| l.starts_with("warning[rejected]") && l.contains("R.ASIS")),
        "the rejection is reported: {err}"
    );
    let (kept, err_kept) = run("kept.mot", &trc, &["--keep-outliers"]);
    assert!(!err_kept.contains("warning[rejected]"), "{err_kept}");
    // RMS over the rotational coordinates (degrees) of a row against the clean solution.
    let rot: Vec<usize> = (0..clean.ncols())
        .filter(|&c| !clean.labels[c].starts_with("pelvis_t"))
        .collect();
    let off = |t: &talus_io::Table, r: usize| {
        let e2: f64 = rot
            .iter()
            .map(|&c| (t.row(r)[c] - clean.row(r)[c]).powi(2))
            .sum();
        (e2 / rot.len() as f64).sqrt()
    };
    let (r, k) = (off(&robust, 39), off(&kept, 39));
    // measured 7.2 and 28.5 degrees: robust must stay at least 3 times closer
    assert!(r * 3.0 < k, "robust {r:.2} deg vs kept {k:.2} deg");
    for row in (0..clean.nrows()).filter(|&r| r != 39) {
        // other frames: the clean solution to the solver's convergence (the next frame starts
        // from a different pose; the next frame differs by about 1e-6 degree)
        assert!(
            off(&robust, row) < 1e-3,
            "frame {}: {}",
            row + 1,
            off(&robust, row)
        );
    }
}

/// The rows of a weights table: (marker, body, imd_mm, case, weight), after the comment and
/// header lines.
fn weight_rows(path: &Path) -> Vec<(String, String, f64, String, f64)> {
    let text = std::fs::read_to_string(path).expect("weights table");
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    assert_eq!(
        lines.next(),
        Some("marker\tbody\timd_mm\tsegment_mean_mm\tsegment_max_mm\tcase\tweight")
    );
    lines
        .map(|l| {
            let f: Vec<&str> = l.split('\t').collect();
            assert_eq!(f.len(), 7, "{l}");
            (
                f[0].to_string(),
                f[1].to_string(),
                f[2].parse().expect("imd"),
                f[5].to_string(),
                f[6].parse().expect("weight"),
            )
        })
        .collect()
}

#[test]
fn auto_weights_are_written_and_summarised() {
    let Some(setup) = talus_testkit::shared_or_skip("ik_cli", SETUP) else {
        return;
    };
    let d = tmp("auto_weights");
    let out = d.join("walk1.mot");
    let (code, stdout, err) = common::talus(&[
        "ik",
        "--setup",
        s(&setup),
        "--weights",
        "auto",
        "--out",
        s(&out),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let table = d.join("walk1_marker_weights.tsv");
    assert!(
        talus_io::written_by_talus(&table).expect("readable"),
        "signed like every output"
    );
    let rows = weight_rows(&table);
    // gait2354's foot segments carry the six calcaneus markers of each side.
    assert_eq!(rows.len(), 12, "{rows:?}");
    for (m, body, imd, case, w) in &rows {
        assert!(body == "calcn_r" || body == "calcn_l", "{m} on {body}");
        assert!(*imd > 0.0 && *imd < 100.0, "{m}: IMD {imd} mm");
        assert!(
            ["blue", "red", "green"].contains(&case.as_str()),
            "{m}: {case}"
        );
        assert!((0.25..=2.0).contains(w), "{m}: weight {w}");
    }
    // The summary: per body its markers and weight range, and the figure imd_weights.
    let json: serde_json::Value = serde_json::from_str(&stdout).expect("json summary");
    let figures = json["result"]["imd_weights"]
        .as_array()
        .expect("imd_weights");
    assert_eq!(figures.len(), 2, "{figures:?}");
    for f in figures {
        let body = f["body"].as_str().expect("body");
        let ws: Vec<f64> = rows.iter().filter(|r| r.1 == body).map(|r| r.4).collect();
        assert_eq!(f["markers"], 6);
        let lo = ws.iter().copied().fold(f64::INFINITY, f64::min);
        // 1e-6: the table prints six decimals.
        assert!((f["weight_min"].as_f64().unwrap() - lo).abs() < 1e-6, "{f}");
    }
    let (code, text, err) = common::talus(&[
        "ik",
        "--setup",
        s(&setup),
        "--weights",
        "auto",
        "--out",
        s(&out),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        text.contains("IMD marker weights on 2 bodies")
            && text.contains("calcn_r: 6 markers, weights")
            && text.contains("calcn_l: 6 markers, weights"),
        "{text}"
    );
    // The weights in the table are those the tool used: the same run with them as a
    // `marker weight` file (the other markers at the setup's weights) gives the same motion.
    let mut file = String::new();
    for (n, w) in setup_marker_weights(&setup) {
        let w = rows.iter().find(|r| r.0 == n).map_or(w, |r| r.4);
        file.push_str(&format!("{n} {w}\n"));
    }
    let wfile = d.join("weights.txt");
    std::fs::write(&wfile, file).unwrap();
    let out2 = d.join("from_file.mot");
    let (code, err) = talus(&[
        "ik",
        "--setup",
        s(&setup),
        "--weights",
        s(&wfile),
        "--out",
        s(&out2),
    ]);
    assert_eq!(code, 0, "{err}");
    let (a, b) = (
        talus_io::read_sto(&out).expect("auto"),
        talus_io::read_sto(&out2).expect("file"),
    );
    let worst = a
        .data
        .iter()
        .zip(&b.data)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    // The table rounds the weights to 1e-6; the solution moves by far less than 1e-4 deg.
    assert!(worst < 1e-4, "auto vs its table as a file: {worst} deg");
}

#[test]
fn weight_bodies_restrict_and_are_checked() {
    let Some(setup) = talus_testkit::shared_or_skip("ik_cli", SETUP) else {
        return;
    };
    let d = tmp("weight_bodies");
    // --weight-bodies: only the named body.
    let out3 = d.join("right.mot");
    let (code, err) = talus(&[
        "ik",
        "--setup",
        s(&setup),
        "--weights",
        "auto",
        "--weight-bodies",
        "calcn_r",
        "--out",
        s(&out3),
    ]);
    assert_eq!(code, 0, "{err}");
    let right = weight_rows(&d.join("right_marker_weights.tsv"));
    assert_eq!(right.len(), 6);
    assert!(right.iter().all(|r| r.1 == "calcn_r"));
    // An unknown body is an error naming it; nothing is written.
    let before = names(&d);
    let (code, err) = talus(&[
        "ik",
        "--setup",
        s(&setup),
        "--weights",
        "auto",
        "--weight-bodies",
        "calcn_r,calcnl",
        "--out",
        s(&d.join("typo.mot")),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("'calcnl'"), "{err}");
    // Without --weights auto it is a usage error.
    let (code, err) = talus(&[
        "ik",
        "--setup",
        s(&setup),
        "--weight-bodies",
        "calcn_r",
        "--out",
        s(&d.join("nouse.mot")),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--weights auto"), "{err}");
    assert_eq!(names(&d), before, "nothing written by the refused runs");
    // A file talus did not write where the table goes is refused before any work.
    let foreign = d.join("guarded_marker_weights.tsv");
    std::fs::write(&foreign, "my notes\n").unwrap();
    let (code, err) = talus(&[
        "ik",
        "--setup",
        s(&setup),
        "--weights",
        "auto",
        "--out",
        s(&d.join("guarded.mot")),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("marker weights"), "{err}");
    assert_eq!(std::fs::read_to_string(&foreign).unwrap(), "my notes\n");
}
