//! .sto/.mot reader and writer, checked against OpenSim 4.6 as an oracle.

mod common;
use common::*;
use talus_io::*;

const GRF: &str = "data/opensim/subject01_gait2354/subject01_walk1_grf.mot";
const OLD_IK: &str = "data/opensim/subject01_gait2354/std_ik/std_subject01_walk1_ik.mot";
const IK4: &str = "data/opensim/reference/subject01_gait2354/subject01_walk1_ik.mot";
const ID_STO: &str = "data/opensim/arm26/std_arm26_InverseDynamics.sto";

/// Our table must equal what OpenSim reads, bit for bit (both parse the same decimal text with
/// correctly rounded conversions, so no tolerance is needed).
fn assert_matches_opensim(t: &Table, o: &OsimTable, what: &str) {
    assert_eq!(t.labels, o.labels, "{what}: labels");
    assert_eq!(t.nrows(), o.time.len(), "{what}: rows");
    for r in 0..t.nrows() {
        assert!(same(t.time[r], o.time[r]), "{what}: time row {r}");
        assert_eq!(o.data[r].len(), t.ncols(), "{what}: row {r} width");
        for c in 0..t.ncols() {
            assert!(
                same(t.row(r)[c], o.data[r][c]),
                "{what}: row {r} col {c}: {} vs OpenSim {}",
                t.row(r)[c],
                o.data[r][c]
            );
        }
    }
}

#[test]
fn grf_mot_matches_opensim() {
    let Some(p) = shared_file(GRF) else { return };
    let t = read_sto(&p).unwrap();
    assert_eq!(t.meta.name, "subject01_walk1_grf.mot");
    assert_eq!(t.meta.version, Some(1));
    assert_eq!(t.meta.in_degrees, Some(true));
    assert_eq!(t.meta.time_label, "time");
    assert!(t.meta.warnings.is_empty(), "{:?}", t.meta.warnings);
    assert_eq!(
        t.ncols() + 1,
        t.meta.get("nColumns").unwrap().parse::<usize>().unwrap()
    );
    assert_eq!(
        t.nrows(),
        t.meta.get("nRows").unwrap().parse::<usize>().unwrap()
    );
    if let Some(o) = opensim_read(&p, "timeseries") {
        assert_matches_opensim(&t, &o, "grf");
    }
}

#[test]
fn old_simm_header_matches_opensim_storage() {
    let Some(p) = shared_file(OLD_IK) else { return };
    let t = read_sto(&p).unwrap();
    assert_eq!(t.meta.name, "first trial");
    assert_eq!(t.meta.get("datacolumns"), Some("24"));
    assert_eq!(t.meta.get("range"), Some("0.400000 1.600000"));
    assert!(t.meta.comments.iter().any(|c| c.starts_with("# SIMM")));
    // A SIMM .mot without inDegrees is in degrees for OpenSim's Storage; we say so.
    assert_eq!(t.meta.in_degrees, Some(true));
    assert_eq!(t.meta.warnings.len(), 1, "{:?}", t.meta.warnings);
    assert!(t.meta.warnings[0].contains("degrees"));
    if let Some(o) = opensim_read(&p, "storage") {
        assert_matches_opensim(&t, &o, "old ik");
    }
}

#[test]
fn opensim4_ik_and_free_text_header() {
    let Some(p) = shared_file(IK4) else { return };
    let t = read_sto(&p).unwrap();
    assert_eq!(t.meta.name, "Coordinates");
    assert!(
        t.meta
            .comments
            .iter()
            .any(|c| c.starts_with("Units are S.I."))
    );
    let tx = t.column("pelvis_tx").unwrap();
    assert_eq!(tx.len(), t.nrows());
    assert_eq!(t.column("time").unwrap(), t.time);
    if let Some(o) = opensim_read(&p, "timeseries") {
        assert_matches_opensim(&t, &o, "ik4");
    }
    let Some(p2) = shared_file(ID_STO) else {
        return;
    };
    let t2 = read_sto(&p2).unwrap();
    assert_eq!(t2.meta.name, "Inverse Dynamics");
    assert_eq!(t2.labels, ["r_shoulder_elev_moment", "r_elbow_flex_moment"]);
    if let Some(o) = opensim_read(&p2, "storage") {
        assert_matches_opensim(&t2, &o, "arm26 id");
    }
}

#[test]
fn written_sto_reads_back_exactly_here_and_in_opensim() {
    let Some(p) = shared_file(GRF) else { return };
    let mut t = read_sto(&p).unwrap();
    // Values that need full precision, small ones exponent notation (the readers refuse
    // magnitudes beyond 1e15, so large ones stay in plain decimal).
    t.data[0] = 0.1 + 0.2;
    t.data[1] = 1.234_567_890_123_456_7e-12;
    t.data[2] = -9.876_543_210_987_654e14;
    t.data[3] = f64::MIN_POSITIVE;
    let dir = temp_dir("sto-write");
    for ext in ["sto", "mot"] {
        let out = dir.join(format!("grf_copy.{ext}"));
        write_sto(&out, &t).unwrap();
        let back = read_sto(&out).unwrap();
        assert_eq!(back.labels, t.labels);
        assert_eq!(back.meta.in_degrees, t.meta.in_degrees);
        assert_eq!(back.meta.name, t.meta.name);
        assert!(back.meta.warnings.is_empty(), "{:?}", back.meta.warnings);
        assert!(t.time.iter().zip(&back.time).all(|(a, b)| same(*a, *b)));
        assert!(t.data.iter().zip(&back.data).all(|(a, b)| same(*a, *b)));
        // No temporary file is left beside the output.
        let n = std::fs::read_dir(&dir).unwrap().count();
        assert!(n <= 2, "leftover files in {}", dir.display());
        if let Some(o) = opensim_read(&out, "timeseries") {
            assert_matches_opensim(&t, &o, "written (TimeSeriesTable)");
        }
        if let Some(o) = opensim_read(&out, "storage") {
            assert_matches_opensim(&t, &o, "written (Storage)");
        }
    }
}

/// NaN spellings are read as numbers (so that the error can say where), then refused: a
/// `.sto`/`.mot` has no missing values. The writer still spells NaN so that OpenSim reads it.
#[test]
fn nan_literal_read_then_refused_and_written() {
    let text =
        "x\nversion=1\nnRows=2\nnColumns=3\nendheader\ntime\ta\tb\n0\t0\t1\n0.5\t2\t-nan(ind)\n";
    let e = parse_sto(text, "nan.sto").unwrap_err();
    assert_eq!(e.rule(), Some(Rule::NonFinite), "{e}");
    assert_eq!((e.line(), e.label()), (Some(8), Some("b")), "{e}");
    assert_eq!(
        e.to_string(),
        "nan.sto:8: column 3 ('b'): NaN is not a finite number"
    );
    let mut t = parse_sto(&text.replace("-nan(ind)", "3"), "ok.sto").unwrap();
    t.data[1] = f64::NAN;
    let s = sto_to_string(&t);
    // line 8: name, version, nRows, nColumns, written_by, endheader, labels, then the rows
    assert!(s.lines().nth(7).unwrap().ends_with("\tNaN"), "{s}");
    let dir = temp_dir("sto-nan");
    let out = dir.join("nan.sto");
    write_sto(&out, &t).unwrap();
    // OpenSim's TimeSeriesTable reads our NaN spelling as NaN.
    if let Some(o) = opensim_read(&out, "timeseries") {
        assert!(o.data[0][1].is_nan());
        assert_eq!(o.data[0][0], 0.0);
    }
}

#[test]
fn row_count_mismatch_is_an_error_at_the_header_line() {
    let text = "x\nversion=1\nnRows=5\nnColumns=2\nendheader\ntime\ta\n0\t1\n1\t2\n";
    let e = parse_sto(text, "short.sto").unwrap_err();
    assert_eq!(e.rule(), Some(Rule::Count), "{e}");
    assert_eq!((e.line(), e.label()), (Some(3), Some("nRows")), "{e}");
    assert!(e.to_string().contains("the file has 2"), "{e}");
}

#[test]
fn first_column_not_time_is_kept_as_time_with_warning() {
    let text = "x\nendheader\nframe a b\n1 2 3\n2 4 6\n";
    let t = parse_sto(text, "frames.mot").unwrap();
    assert_eq!(t.time, [1.0, 2.0]);
    assert_eq!(t.meta.time_label, "frame");
    assert_eq!(t.labels, ["a", "b"]);
    assert!(t.meta.warnings.iter().any(|w| w.contains("'frame'")));
}

#[test]
fn bad_number_error_names_file_line_column_and_label() {
    let text = "subject01\nversion=1\nendheader\ntime\tpelvis_tilt\tpelvis_list\tpelvis_rotation\tpelvis_tx\n0\t1\t2\t3\t4\n0.1\t1\t2\t3\tabc\n";
    let e = parse_sto(text, "subject01_walk1_ik.mot").unwrap_err();
    assert_eq!(
        e.to_string(),
        "subject01_walk1_ik.mot:6: column 5 ('pelvis_tx'): cannot parse 'abc' as a number"
    );
    assert_eq!(e.line(), Some(6));
}

#[test]
fn wrong_field_count_is_an_error() {
    let text = "x\nendheader\ntime\ta\tb\n0\t1\t2\n1\t2\n";
    let e = parse_sto(text, "f.sto").unwrap_err();
    assert_eq!(e.line(), Some(5));
    assert!(
        e.to_string().contains("row has 2 fields, expected 3"),
        "{e}"
    );
}

#[test]
fn table_helpers() {
    let mut t = Table::from_columns(
        vec!["a".into(), "b".into()],
        vec![0.0, 0.1],
        &[vec![1.0, 2.0], vec![3.0, 4.0]],
    )
    .unwrap();
    assert_eq!(t.row(1), [2.0, 4.0]);
    assert_eq!(t.get(0, 1), Some(3.0));
    assert_eq!(t.get(2, 0), None);
    assert_eq!(t.col_index("b"), Some(1));
    t.push_row(0.2, &[5.0, 6.0]).unwrap();
    assert_eq!(t.column("b").unwrap(), [3.0, 4.0, 6.0]);
    assert!(t.push_row(0.3, &[1.0]).is_err());
    assert!(Table::from_columns(vec!["a".into()], vec![0.0], &[vec![1.0, 2.0]]).is_err());
}

/// The one-pass reader of plain rows and the general reader (split on any whitespace, then
/// parsed) give bit-identical tables: the walking trial's GRF file as written, and the same
/// text with an em space (Unicode whitespace) opening every data row, which sends each row
/// down the general path.
#[test]
fn fast_and_general_row_paths_agree() {
    let Some(p) = shared_file(GRF) else {
        return;
    };
    let text = std::fs::read_to_string(&p).unwrap();
    let mut general = String::new();
    let mut data = false;
    let mut after_header = false;
    for line in text.lines() {
        if data && !line.trim().is_empty() {
            general.push('\u{2003}');
        }
        general.push_str(line);
        general.push('\n');
        if after_header {
            data = true;
            after_header = false;
        }
        if line.trim().eq_ignore_ascii_case("endheader") {
            after_header = true;
        }
    }
    let a = parse_sto(&text, "grf.mot").unwrap();
    let b = parse_sto(&general, "grf_em.mot").unwrap();
    assert!(
        a.nrows() > 1000 && a.ncols() > 10,
        "{} x {}",
        a.nrows(),
        a.ncols()
    );
    assert_eq!(a.labels, b.labels);
    let bits =
        |t: &Table| -> Vec<u64> { t.time.iter().chain(&t.data).map(|v| v.to_bits()).collect() };
    // Exact: both paths call the same correctly rounded parser on the same digits.
    assert_eq!(bits(&a), bits(&b));
}
