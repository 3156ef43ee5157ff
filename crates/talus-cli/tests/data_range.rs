//! `talus id` and `talus analyze` write the rows within the data, never the low-pass filter's
//! padding: OpenSim 4.6 pads the coordinates by reflection before filtering and, without a time
//! range, writes the padded rows too (313 rows for walk1's 157; `talus_signal`'s pipeline
//! reproduces that). talus writes what OpenSim writes for the data's own time range and says in
//! one note what OpenSim would have written.
//!
//! Needs the shared data (TALUS_SHARED).

mod common;
use common::talus;
use std::path::Path;

const REF: &str = "data/opensim/reference/subject01_gait2354";

fn s(p: &Path) -> &str {
    p.to_str().expect("UTF-8 path")
}

/// The time column of a `.sto`.
fn times(p: &Path) -> Vec<f64> {
    talus_io::read_sto(p).expect("an output .sto").time
}

/// The note lines of a run's standard error.
fn notes(err: &str) -> Vec<&str> {
    err.lines().filter(|l| l.starts_with("note: ")).collect()
}

#[test]
fn id_writes_the_rows_within_the_data_and_says_what_opensim_writes() {
    let Some(refdir) = talus_testkit::shared_or_skip("id_data_range", REF) else {
        return;
    };
    let d = common::temp_dir("data_range", "id");
    let model = refdir.join("subject01_simbody.osim");
    let coords = refdir.join("subject01_walk1_ik.mot");
    let id = |extra: &[&str], out: &str| {
        let o = d.join(out);
        let mut args = vec![
            "id",
            "--model",
            s(&model),
            "--coordinates",
            s(&coords),
            "--out",
            s(&o),
        ];
        args.extend_from_slice(extra);
        let (code, _, err) = talus(&args);
        assert_eq!(code, 0, "{extra:?}: {err}");
        (o, err)
    };
    let data = times(&coords);
    assert_eq!(data.len(), 151, "walk1's IK frames");

    // No time range, 6 Hz: OpenSim writes 313 rows from -1.25 s; talus the 157 of the data's
    // range, the rows OpenSim writes with the setup's time range 0 .. 2.5 s.
    let (whole, err) = id(&["--lowpass", "6"], "whole.sto");
    let t = times(&whole);
    let opensim = times(&refdir.join("subject01_walk1_id_grf.sto"));
    assert_eq!(t.len(), 157);
    assert_eq!(opensim.len(), 157, "OpenSim 4.6 with time_range 0 2.5");
    for (a, b) in t.iter().zip(&opensim) {
        // OpenSim prints times with 8 decimals.
        assert!((a - b).abs() < 5e-9, "{a} vs OpenSim's {b}");
    }
    assert_eq!(
        notes(&err),
        [
            "note: without a time range OpenSim 4.6 writes 313 rows (-1.25 .. 3.742 s), 156 of them the low-pass filter's padding outside the data; talus writes the 157 rows within the data (-0.002 .. 2.494 s)"
        ],
        "{err}"
    );
    // The data's own time range gives the same bytes, without a note.
    let (ranged, err) = id(
        &["--lowpass", "6", "--time-range", "0", "2.5"],
        "ranged.sto",
    );
    assert!(notes(&err).is_empty(), "{err}");
    assert!(
        std::fs::read(&whole).expect("out") == std::fs::read(&ranged).expect("out"),
        "no time range = the data's time range"
    );

    // A range reaching before the data: OpenSim's padded rows from -0.514 s are left out.
    let (early, err) = id(
        &["--lowpass", "6", "--time-range", "-0.5", "1"],
        "early.sto",
    );
    let t = times(&early);
    assert_eq!(notes(&err).len(), 1, "{err}");
    assert!(
        notes(&err)[0].contains("for the time range -0.5 .. 1 s OpenSim 4.6 writes 95 rows (-0.514 .. 0.99 s), 32 of them")
            && notes(&err)[0].contains(&format!("talus writes the {} rows within the data (-0.002 .. 0.99 s)", t.len())),
        "{err}"
    );
    assert_eq!(t.len(), 63);
    assert!(
        (t[0] + 0.002).abs() < 1e-9 && (t[62] - 0.99).abs() < 1e-9,
        "{t:?}"
    );

    // Without filtering there is no padding: the 151 frames, no note.
    let (raw, err) = id(&[], "raw.sto");
    assert!(notes(&err).is_empty(), "{err}");
    assert_eq!(times(&raw), data);

    // A time range outside the data is an error, not a row of padding.
    let o = d.join("outside.sto");
    let (code, _, err) = talus(&[
        "id",
        "--model",
        s(&model),
        "--coordinates",
        s(&coords),
        "--lowpass",
        "6",
        "--time-range",
        "3",
        "4",
        "--out",
        s(&o),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("time range 3 .. 4 s holds none of the data of")
            && err.contains("(0 .. 2.5 s)"),
        "{err}"
    );
    assert!(!o.exists(), "nothing written");
}

#[test]
fn analyze_writes_the_rows_within_the_data() {
    let Some(refdir) = talus_testkit::shared_or_skip("analyze_data_range", REF) else {
        return;
    };
    let d = common::temp_dir("data_range", "analyze");
    let model = refdir.join("subject01_simbody.osim");
    let coords = refdir.join("subject01_walk1_ik.mot");
    let analyze = |extra: &[&str], out: &str| {
        let o = d.join(out);
        let mut args = vec![
            "analyze",
            "--model",
            s(&model),
            "--coordinates",
            s(&coords),
            "--lowpass",
            "6",
            "--out",
            s(&o),
        ];
        args.extend_from_slice(extra);
        let (code, _, err) = talus(&args);
        assert_eq!(code, 0, "{extra:?}: {err}");
        (o, err)
    };
    let (whole, err) = analyze(&[], "whole");
    assert_eq!(notes(&err).len(), 1, "{err}");
    assert!(
        notes(&err)[0].contains("OpenSim 4.6 writes 313 rows"),
        "{err}"
    );
    let (ranged, err) = analyze(&["--time-range", "0", "2.5"], "ranged");
    assert!(notes(&err).is_empty(), "{err}");
    let files: Vec<String> = std::fs::read_dir(&whole)
        .expect("outputs")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    assert!(files.len() >= 4, "{files:?}");
    for f in &files {
        let t = times(&whole.join(f));
        assert_eq!(t.len(), 157, "{f}");
        assert!(
            (t[0] + 0.002).abs() < 1e-9 && (t[156] - 2.494).abs() < 1e-9,
            "{f}"
        );
        assert!(
            std::fs::read(whole.join(f)).expect("out")
                == std::fs::read(ranged.join(f)).expect("out"),
            "{f}: no time range = the data's time range"
        );
    }
}
