//! The validation rules of the readers (`talus_io::validate`, the table in the crate README),
//! one test per class and format on data made in memory: each asserts the rule, the line (or
//! byte offset) and the column, marker or element the error names. Every assertion is exact;
//! the bounds themselves are the documented constants.

mod common;
use common::invariants;
use talus_io::validate::{MAX_MAGNITUDE, MAX_MARKER_DISTANCE, MIN_TIME_STEP};
use talus_io::*;

/// Replaces tab-separated field `field` (0-based) of 1-based line `line` with `with`.
fn edit(text: &str, line: usize, field: usize, with: &str) -> String {
    let mut out = String::new();
    for (i, l) in text.lines().enumerate() {
        if i + 1 == line {
            let mut f: Vec<&str> = l.split('\t').collect();
            f[field] = with;
            out.push_str(&f.join("\t"));
        } else {
            out.push_str(l);
        }
        out.push('\n');
    }
    out
}

/// Drops 1-based line `line`.
fn drop_line(text: &str, line: usize) -> String {
    let mut out = String::new();
    for (i, l) in text.lines().enumerate() {
        if i + 1 != line {
            out.push_str(l);
            out.push('\n');
        }
    }
    out
}

/// The rule, line and label of an error, for one assertion.
fn site(e: &IoError) -> (Option<Rule>, Option<usize>, Option<&str>) {
    (e.rule(), e.line(), e.label())
}

/// Two markers, three frames at 100 Hz, in mm; data rows are lines 7-9.
const TRC: &str = "PathFileType\t4\t(X/Y/Z)\tv.trc\n\
DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n\
100\t100\t3\t2\tmm\n\
Frame#\tTime\tA\t\t\tB\t\t\n\
\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\
\n\
1\t0\t1\t2\t3\t4\t5\t6\n\
2\t0.01\t1\t2\t3\t4\t5\t6\n\
3\t0.02\t1\t2\t3\t4\t5\t6\n";

fn trc_err(text: &str) -> IoError {
    let e = parse_trc(text, "v.trc").unwrap_err();
    assert_eq!(e.path(), "v.trc");
    e
}

#[test]
fn trc_base_is_valid() {
    let t = parse_trc(TRC, "v.trc").unwrap();
    assert_eq!(t.nframes(), 3);
    assert_eq!(t.frame_lines, [7, 8, 9]);
    invariants::check_trc(&t).unwrap();
}

#[test]
fn trc_duplicated_marker_names_both_columns() {
    let e = trc_err(&TRC.replace("\tB\t\t\n", "\tA\t\t\n"));
    assert_eq!(site(&e), (Some(Rule::DuplicateLabel), Some(4), Some("A")));
    assert_eq!(
        e.to_string(),
        "v.trc:4: marker 'A' is named twice: column 3 (marker 1) and column 6 (marker 2)"
    );
}

#[test]
fn trc_frame_count_must_match_num_frames() {
    // Fewer rows than NumFrames (a cut file), and more.
    let e = trc_err(&drop_line(TRC, 9));
    assert_eq!(site(&e), (Some(Rule::Count), Some(3), Some("NumFrames")));
    assert!(e.to_string().contains("the file has 2 data rows"), "{e}");
    let e = trc_err(&format!("{TRC}4\t0.03\t1\t2\t3\t4\t5\t6\n"));
    assert_eq!(site(&e), (Some(Rule::Count), Some(3), Some("NumFrames")));
    assert!(e.to_string().contains("the file has 4 data rows"), "{e}");
    // NumMarkers disagreeing with the names of line 4.
    let e = trc_err(&edit(TRC, 3, 3, "3"));
    assert_eq!(site(&e), (Some(Rule::Count), Some(3), Some("NumMarkers")));
    assert_eq!(
        e.to_string(),
        "v.trc:3: column 4 ('NumMarkers'): the header says 3 markers, but line 4 names 2"
    );
}

#[test]
fn trc_cut_inside_its_last_row() {
    // The last row stops after marker A and the file has no final line break: cut short.
    let cut = TRC
        .trim_end()
        .rsplit_once("\t4\t5\t6")
        .unwrap()
        .0
        .to_string();
    let e = trc_err(&cut);
    assert_eq!(site(&e), (Some(Rule::Count), Some(9), None));
    assert!(e.to_string().contains("5 of 8 fields"), "{e}");
    // The same row ended by a line break is a row with marker B missing (the format allows it).
    let t = parse_trc(&format!("{cut}\n"), "v.trc").unwrap();
    assert_eq!(t.marker(2, 1), None);
}

#[test]
fn trc_times_finite_increasing_and_apart() {
    for (with, rule) in [
        ("0", Rule::Time),   // equal to the previous
        ("-1", Rule::Time),  // before it
        ("NaN", Rule::Time), // not finite
        ("inf", Rule::Time),
        ("1e300", Rule::Magnitude),
    ] {
        let e = trc_err(&edit(TRC, 8, 1, with));
        assert_eq!(site(&e), (Some(rule), Some(8), Some("Time")), "{with}: {e}");
        assert!(
            e.to_string().starts_with("v.trc:8: column 2 ('Time'): "),
            "{e}"
        );
    }
    // A step of 1e-300 s (and one just under the bound) after time 0.
    for with in ["1e-300", "9.99e-7"] {
        let e = trc_err(&edit(TRC, 8, 1, with));
        assert_eq!(
            site(&e),
            (Some(Rule::TimeStep), Some(8), Some("Time")),
            "{e}"
        );
    }
    // A step of exactly the bound is accepted.
    let t = parse_trc(&edit(TRC, 8, 1, &MIN_TIME_STEP.to_string()), "v.trc").unwrap();
    assert_eq!(t.time[1], MIN_TIME_STEP);
}

#[test]
fn trc_missing_is_empty_or_nan_but_never_inf() {
    // Empty and NaN coordinates are missing markers.
    let t = parse_trc(&edit(&edit(TRC, 7, 3, ""), 8, 6, "NaN"), "v.trc").unwrap();
    assert_eq!((t.marker(0, 0), t.marker(1, 1)), (None, None));
    // The reader's own product (value x 1e-3), so exact.
    assert_eq!(t.marker(2, 0), Some([1.0 * 1e-3, 2.0 * 1e-3, 3.0 * 1e-3]));
    invariants::check_trc(&t).unwrap();
    // An infinite one is an error at its line and column.
    let e = trc_err(&edit(TRC, 8, 6, "-inf"));
    assert_eq!(site(&e), (Some(Rule::NonFinite), Some(8), Some("B")));
    assert_eq!(
        e.to_string(),
        "v.trc:8: column 7 ('B' Y2): -inf is not a finite number"
    );
}

#[test]
fn trc_values_within_bounds() {
    // |x| > 1e15 in any numeric column: a coordinate, Frame#, a header number.
    let e = trc_err(&edit(TRC, 9, 7, "1e308"));
    assert_eq!(site(&e), (Some(Rule::Magnitude), Some(9), Some("B")));
    assert!(
        e.to_string().starts_with("v.trc:9: column 8 ('B' Z2): "),
        "{e}"
    );
    let e = trc_err(&edit(TRC, 9, 0, "2000000000000000"));
    assert_eq!(site(&e), (Some(Rule::Magnitude), Some(9), Some("Frame#")));
    let e = trc_err(&edit(TRC, 3, 0, "1e308"));
    assert_eq!(site(&e), (Some(Rule::Magnitude), Some(3), Some("DataRate")));
    // One marker sample of 1e7 mm (10 km) is no position: an error naming marker and frame.
    let e = trc_err(&edit(TRC, 8, 2, "1e7"));
    assert_eq!(site(&e), (Some(Rule::Distance), Some(8), Some("A")));
    let msg = e.to_string();
    assert!(
        msg.starts_with("v.trc:8: columns 3-5: marker 'A' at frame 2 is 10000."),
        "{e}"
    );
    assert!(
        msg.ends_with("m from the lab origin, beyond the bound of 100 m"),
        "{e}"
    );
    // Just inside the bound (metres: 99 999 mm along x) is a position.
    let inside = format!("{}", MAX_MARKER_DISTANCE * 1e3 - 1.0);
    let t = parse_trc(&edit(TRC, 8, 2, &inside), "v.trc").unwrap();
    assert!(t.positions[2][0] < MAX_MARKER_DISTANCE);
}

#[test]
fn trc_to_markers_names_the_line_of_the_frame() {
    let mut t = parse_trc(TRC, "v.trc").unwrap();
    t.time[2] = t.time[1];
    let e = t.to_markers("v.trc").unwrap_err();
    assert_eq!(site(&e), (Some(Rule::Time), Some(9), Some("Time")));
    let mut t = parse_trc(TRC, "v.trc").unwrap();
    t.marker_names[1] = "A".into();
    let e = t.to_markers("v.trc").unwrap_err();
    assert_eq!(site(&e), (Some(Rule::DuplicateLabel), Some(4), Some("A")));
    // Built in memory, a trial has no lines: the error names the file only.
    t.frame_lines.clear();
    let e = t.to_markers("mem.trc").unwrap_err();
    assert!(matches!(e, IoError::Format { .. }), "{e}");
    assert!(e.to_string().starts_with("mem.trc: "), "{e}");
}

/// Two data columns, three rows; the label line is line 5, the rows lines 6-8.
const STO: &str =
    "s\nnRows=3\nnColumns=3\nendheader\ntime\ta\tb\n0\t1\t2\n0.01\t1\t2\n0.02\t1\t2\n";

fn sto_err(text: &str) -> IoError {
    let e = parse_sto(text, "s.sto").unwrap_err();
    assert_eq!(e.path(), "s.sto");
    e
}

#[test]
fn sto_base_is_valid() {
    let t = parse_sto(STO, "s.sto").unwrap();
    assert_eq!((t.nrows(), t.ncols()), (3, 2));
    invariants::check_table(&t).unwrap();
}

#[test]
fn sto_duplicated_label_names_both_columns() {
    let e = sto_err(&STO.replace("time\ta\tb", "time\ta\ta"));
    assert_eq!(site(&e), (Some(Rule::DuplicateLabel), Some(5), Some("a")));
    assert_eq!(
        e.to_string(),
        "s.sto:5: column 3 ('a') repeats the label of column 2"
    );
    // The time column's label counts too.
    let e = sto_err(&STO.replace("time\ta\tb", "time\ta\ttime"));
    assert_eq!(
        site(&e),
        (Some(Rule::DuplicateLabel), Some(5), Some("time"))
    );
}

#[test]
fn sto_counts_must_match_the_header() {
    let e = sto_err(&drop_line(STO, 8));
    assert_eq!(site(&e), (Some(Rule::Count), Some(2), Some("nRows")));
    assert_eq!(
        e.to_string(),
        "s.sto:2: the header says nRows=3, but the file has 2 data rows"
    );
    let e = sto_err(&format!("{STO}0.03\t1\t2\n"));
    assert_eq!(site(&e), (Some(Rule::Count), Some(2), Some("nRows")));
    let e = sto_err(&STO.replace("nColumns=3", "nColumns=4"));
    assert_eq!(site(&e), (Some(Rule::Count), Some(3), Some("nColumns")));
    // The SIMM spellings, and a count that is no number.
    let simm = "s\ndatacolumns 3\ndatarows 2\nendheader\ntime a b\n0 1 2\n0.01 1 2\n0.02 1 2\n";
    let e = sto_err(simm);
    assert_eq!(site(&e), (Some(Rule::Count), Some(3), Some("datarows")));
    let e = sto_err(&STO.replace("nRows=3", "nRows=three"));
    assert_eq!(site(&e), (Some(Rule::Count), Some(2), Some("nRows")));
}

#[test]
fn sto_times_finite_increasing_and_apart() {
    for (with, rule) in [
        ("0", Rule::Time),
        ("nan", Rule::Time),
        ("-inf", Rule::Time),
        ("1e-300", Rule::TimeStep),
        ("1e16", Rule::Magnitude),
    ] {
        let e = sto_err(&edit(STO, 7, 0, with));
        assert_eq!(site(&e), (Some(rule), Some(7), Some("time")), "{with}: {e}");
        assert!(
            e.to_string().starts_with("s.sto:7: column 1 ('time'): "),
            "{e}"
        );
    }
}

#[test]
fn sto_values_finite_and_within_bounds() {
    for (with, rule) in [
        ("NaN", Rule::NonFinite),
        ("-1.#IND", Rule::NonFinite),
        ("inf", Rule::NonFinite),
        ("1e308", Rule::Magnitude),
        ("-1.5e15", Rule::Magnitude),
    ] {
        let e = sto_err(&edit(STO, 8, 2, with));
        assert_eq!(site(&e), (Some(rule), Some(8), Some("b")), "{with}: {e}");
        assert!(
            e.to_string().starts_with("s.sto:8: column 3 ('b'): "),
            "{e}"
        );
    }
    // The bound itself is a value.
    let t = parse_sto(&edit(STO, 8, 2, "-1e15"), "s.sto").unwrap();
    assert_eq!(t.row(2)[1], -MAX_MAGNITUDE);
}

/// A float, Intel C3D with the given point labels and, per frame, each point's x, y, z (mm)
/// and residual word; `frames_param` adds `POINT:FRAMES`. Data starts at block 3.
fn c3d(labels: &[&str], frames: &[Vec<[f32; 4]>], frames_param: Option<i16>) -> Vec<u8> {
    let np = labels.len();
    let mut b = vec![0u8; 1024];
    let w = |b: &mut Vec<u8>, word: usize, v: u16| {
        b[2 * (word - 1)..2 * word].copy_from_slice(&v.to_le_bytes())
    };
    b[0] = 2;
    b[1] = 0x50;
    w(&mut b, 2, np as u16);
    w(&mut b, 4, 1);
    w(&mut b, 5, frames.len() as u16);
    b[12..16].copy_from_slice(&(-1.0f32).to_le_bytes());
    w(&mut b, 9, 3);
    b[20..24].copy_from_slice(&100.0f32.to_le_bytes());
    // Parameter block: header, the POINT group (id 1), its parameters, an end record.
    b[512..516].copy_from_slice(&[1, 0x50, 1, 84]);
    let mut p: Vec<u8> = Vec::new();
    let group = |p: &mut Vec<u8>, name: &str| {
        p.extend([name.len() as u8, (-1i8) as u8]);
        p.extend(name.as_bytes());
        p.extend(3i16.to_le_bytes());
        p.push(0);
    };
    let param = |p: &mut Vec<u8>, name: &str, dtype: i8, dims: &[u8], data: &[u8]| {
        p.extend([name.len() as u8, 1]);
        p.extend(name.as_bytes());
        p.extend(((5 + dims.len() + data.len()) as i16).to_le_bytes());
        p.extend([dtype as u8, dims.len() as u8]);
        p.extend(dims);
        p.extend(data);
        p.push(0);
    };
    group(&mut p, "POINT");
    param(&mut p, "USED", 2, &[], &(np as i16).to_le_bytes());
    let width = labels.iter().map(|l| l.len()).max().unwrap_or(1).max(1);
    let chars: Vec<u8> = labels
        .iter()
        .flat_map(|l| format!("{l:width$}").into_bytes())
        .collect();
    param(&mut p, "LABELS", -1, &[width as u8, np as u8], &chars);
    param(&mut p, "UNITS", -1, &[2], b"mm");
    if let Some(n) = frames_param {
        param(&mut p, "FRAMES", 2, &[], &n.to_le_bytes());
    }
    p.extend([0, 0]);
    b[516..516 + p.len()].copy_from_slice(&p);
    for f in frames {
        for v in f.iter().flatten() {
            b.extend(v.to_le_bytes());
        }
    }
    b.resize(b.len().div_ceil(512) * 512, 0);
    b
}

/// Three frames of points A and B, all valid (residual word 0).
fn c3d_frames() -> Vec<Vec<[f32; 4]>> {
    (0..3)
        .map(|f| vec![[f as f32, 2.0, 3.0, 0.0], [4.0, 5.0, 6.0, 0.0]])
        .collect()
}

/// Byte offset of word `k` (x, y, z, residual) of point `p` at 0-based frame `f`.
fn c3d_word(f: usize, p: usize, k: usize) -> usize {
    1024 + f * 2 * 16 + p * 16 + k * 4
}

fn c3d_err(b: &[u8]) -> IoError {
    let e = parse_c3d(b, "v.c3d").unwrap_err();
    assert_eq!(e.path(), "v.c3d");
    e
}

#[test]
fn c3d_base_is_valid() {
    let c = parse_c3d(&c3d(&["A", "B"], &c3d_frames(), Some(3)), "v.c3d").unwrap();
    assert_eq!((c.points.nframes, c.points.labels.len()), (3, 2));
    // The reader's own product (value x 1e-3), so exact.
    assert_eq!(
        c.points.get(2, 0),
        Some([2.0 * 1e-3, 2.0 * 1e-3, 3.0 * 1e-3])
    );
    invariants::check_c3d(&c).unwrap();
}

#[test]
fn c3d_duplicated_point_labels() {
    let b = c3d(&["A", "A"], &c3d_frames(), None);
    let labels_at = parse_c3d(&c3d(&["A", "B"], &c3d_frames(), None), "v.c3d")
        .unwrap()
        .parameter("POINT", "LABELS")
        .unwrap()
        .offset;
    let e = c3d_err(&b);
    assert_eq!(
        (e.rule(), e.label()),
        (Some(Rule::DuplicateLabel), Some("A"))
    );
    assert!(
        matches!(e, IoError::Invalid { at: Location::Byte(o), .. } if o == labels_at),
        "{e}"
    );
    assert!(e.to_string().contains("points 1 and 2"), "{e}");
}

#[test]
fn c3d_frame_count_against_data_and_point_frames() {
    // POINT:FRAMES disagreeing with the header's frames.
    let e = c3d_err(&c3d(&["A", "B"], &c3d_frames(), Some(4)));
    assert_eq!(
        (e.rule(), e.label()),
        (Some(Rule::Count), Some("POINT:FRAMES"))
    );
    // A data section with more whole frames than the header counts, beyond the block padding.
    let mut b = c3d(&["A", "B"], &c3d_frames(), Some(3));
    b.extend(vec![0u8; 512]);
    let e = c3d_err(&b);
    assert_eq!(e.rule(), Some(Rule::Count), "{e}");
    assert!(
        matches!(e, IoError::Invalid { at: Location::Byte(o), .. } if o == c3d_word(3, 0, 0)),
        "{e}"
    );
    // Fewer (a cut file) is the binary error it was.
    let b = c3d(&["A", "B"], &c3d_frames(), Some(3));
    let e = c3d_err(&b[..c3d_word(2, 1, 0)]);
    assert!(matches!(e, IoError::Binary { .. }), "{e}");
}

#[test]
fn c3d_valid_points_finite_and_within_bounds() {
    let at = c3d_word(1, 1, 2); // z of B at frame 2 (1-based)
    let put = |v: f32| {
        let mut b = c3d(&["A", "B"], &c3d_frames(), Some(3));
        b[at..at + 4].copy_from_slice(&v.to_le_bytes());
        b
    };
    for (v, rule) in [
        (f32::NAN, Rule::NonFinite),
        (f32::INFINITY, Rule::NonFinite),
        (1e30, Rule::Magnitude),
        (1e7, Rule::Distance), // 10 km
    ] {
        let e = c3d_err(&put(v));
        assert_eq!((e.rule(), e.label()), (Some(rule), Some("B")), "{v}: {e}");
        let o = if rule == Rule::Distance {
            c3d_word(1, 1, 0)
        } else {
            at
        };
        assert!(
            matches!(e, IoError::Invalid { at: Location::Byte(b), .. } if b == o),
            "{v}: {e}"
        );
        assert!(e.to_string().contains("at frame 2"), "{e}");
    }
    // A point the residual word marks invalid may hold anything: it is missing.
    let mut b = put(f32::NAN);
    let r = c3d_word(1, 1, 3);
    b[r..r + 4].copy_from_slice(&(-1.0f32).to_le_bytes());
    let c = parse_c3d(&b, "v.c3d").unwrap();
    assert_eq!(c.points.get(1, 1), None);
    invariants::check_c3d(&c).unwrap();
    // A non-finite residual word marks nothing.
    b[r..r + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    let e = c3d_err(&b);
    assert_eq!(e.rule(), Some(Rule::NonFinite), "{e}");
    assert!(e.to_string().contains("residual word"), "{e}");
}

#[test]
fn c3d_rate_makes_a_sane_time_step() {
    let mut b = c3d(&["A", "B"], &c3d_frames(), Some(3));
    b[20..24].copy_from_slice(&2e6f32.to_le_bytes());
    let e = c3d_err(&b);
    assert_eq!(e.rule(), Some(Rule::TimeStep), "{e}");
    assert!(
        matches!(
            e,
            IoError::Invalid {
                at: Location::Byte(20),
                ..
            }
        ),
        "{e}"
    );
}

/// The shared trial files are clean: every `.trc`, `.sto`, `.mot` and `.c3d` file under the shared data folder reads, and keeps the promises.
#[test]
fn shared_files_are_valid() {
    let Some(root) = common::shared() else { return };
    let mut stack = vec![root.join("data")];
    let mut n = 0;
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            let ext = p.extension().and_then(|s| s.to_str()).unwrap_or("");
            let checked = match ext {
                "trc" => invariants::check_trc(&read_trc(&p).unwrap()),
                "sto" | "mot" => invariants::check_table(&read_sto(&p).unwrap()),
                "c3d" => invariants::check_c3d(&read_c3d(&p).unwrap()),
                _ => continue,
            };
            checked.unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            n += 1;
        }
    }
    assert!(n >= 30, "only {n} shared files found");
}
