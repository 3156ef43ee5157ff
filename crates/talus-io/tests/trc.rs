//! .trc reader/writer, checked against OpenSim's TRCFileAdapter where available.

mod common;
use common::*;
use talus_io::*;

const WALK: &str = "data/opensim/subject01_gait2354/subject01_walk1.trc";
const STATIC: &str = "data/opensim/subject01_gait2354/subject01_static.trc";

/// Compare with OpenSim's reading of the same file (mm); ours is in metres.
fn check_against_opensim(t: &Trc, path: &std::path::Path) {
    let Some(py) = osim_python() else { return };
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tools/opensim_read_trc.py"
    );
    let out = std::process::Command::new(py)
        .arg(script)
        .arg(path)
        .current_dir(std::env::temp_dir()) // OpenSim writes opensim.log into the cwd
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = String::from_utf8_lossy(&out.stdout);
    let v: serde_json::Value = serde_json::from_str(s.lines().last().unwrap()).unwrap();
    let names: Vec<String> = v["markers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap().into())
        .collect();
    assert_eq!(t.marker_names, names);
    assert_eq!(t.units_original, v["units"].as_str().unwrap());
    let time = v["time"].as_array().unwrap();
    assert_eq!(time.len(), t.nframes());
    for (a, b) in t.time.iter().zip(time) {
        assert_eq!(
            *a,
            b.as_f64().unwrap(),
            "time parsed from the same text must be identical"
        );
    }
    let xyz = v["xyz"].as_array().unwrap();
    assert_eq!(xyz.len(), t.positions.len());
    for (i, (p, q)) in t.positions.iter().zip(xyz).enumerate() {
        for k in 0..3 {
            match q[k].as_f64() {
                None => assert!(p[k].is_nan(), "entry {i}: OpenSim has NaN"),
                Some(mm) => {
                    // Ours = parsed value x 0.001: one rounding of a product, so a relative
                    // error of at most ~1.1e-16; 1e-15 leaves room for serde_json's parsing.
                    let expect = mm * 1e-3;
                    assert!(
                        (p[k] - expect).abs() <= 1e-15 * expect.abs().max(1e-3),
                        "entry {i} coord {k}: {} vs {}",
                        p[k],
                        expect
                    );
                }
            }
        }
    }
}

#[test]
fn walk1_trc() {
    let Some(p) = shared_file(WALK) else { return };
    let t = read_trc(&p).unwrap();
    assert_eq!(t.nmarkers(), 41);
    assert_eq!(t.nframes(), 151);
    assert_eq!(t.data_rate, 60.0);
    assert_eq!(t.camera_rate, 60.0);
    assert_eq!(t.units_original, "mm");
    assert_eq!(t.orig_num_frames, Some(151.0));
    assert_eq!(t.frame_numbers.first(), Some(&1));
    assert_eq!(t.frame_numbers.last(), Some(&151));
    assert!(t.warnings.is_empty(), "{:?}", t.warnings);
    let i = t.marker_index("R.ASIS").unwrap();
    assert_eq!(i, 0);
    assert!(t.marker(0, i).is_some());
    assert_eq!(t.marker(151, i), None);
    assert_eq!(t.trajectory(i).len(), 151);
    check_against_opensim(&t, &p);
}

#[test]
fn static_trc() {
    let Some(p) = shared_file(STATIC) else { return };
    let t = read_trc(&p).unwrap();
    assert_eq!(t.nmarkers(), 49);
    assert_eq!(t.nframes(), 300);
    check_against_opensim(&t, &p);
}

#[test]
fn missing_markers_become_nan() {
    let text = "PathFileType\t4\t(X/Y/Z)\tx.trc\n\
DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n\
100\t100\t3\t2\tm\n\
Frame#\tTime\tA\t\t\tB\t\t\n\
\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\
\n\
1\t0\t1\t2\t3\t4\t5\t6\n\
2\t0.01\t\t\t\t4\t5\t6\n\
3\t0.02\t1\t2\t3\n";
    let t = parse_trc(text, "x.trc").unwrap();
    assert_eq!(t.nframes(), 3);
    assert_eq!(t.marker(0, 1), Some([4.0, 5.0, 6.0]));
    assert_eq!(t.marker(1, 0), None);
    assert!(t.positions[2].iter().all(|v| v.is_nan()));
    assert_eq!(t.marker(1, 1), Some([4.0, 5.0, 6.0]));
    assert_eq!(t.marker(2, 1), None);
    assert!(t.positions[5].iter().all(|v| v.is_nan()));
}

#[test]
fn written_trc_reads_back_in_talus_and_opensim() {
    let Some(p) = shared_file(WALK) else { return };
    let mut t = read_trc(&p).unwrap();
    t.positions[3] = [f64::NAN; 3]; // a gap must survive the round trip
    let dir = temp_dir("trc-write");
    let out = dir.join("walk_copy.trc");
    write_trc(&out, &t).unwrap();
    let back = read_trc(&out).unwrap();
    assert_eq!(back.marker_names, t.marker_names);
    assert_eq!(back.time, t.time);
    assert_eq!(back.frame_numbers, t.frame_numbers);
    for (a, b) in t.positions.iter().zip(&back.positions) {
        for k in 0..3 {
            // m -> mm -> m: value/0.001 printed exactly, then x0.001: two roundings,
            // relative error <= ~2.3e-16; allow 1e-15.
            assert!(
                (a[k].is_nan() && b[k].is_nan())
                    || (a[k] - b[k]).abs() <= 1e-15 * a[k].abs().max(1e-3),
                "{a:?} vs {b:?}"
            );
        }
    }
    check_against_opensim(&back, &out);
}

#[test]
fn trc_errors_name_file_and_line() {
    let text = "PathFileType\t4\t(X/Y/Z)\tx.trc\nDataRate\tUnits\n100\tmm\nFrame#\tTime\tA\t\t\n\t\tX1\tY1\tZ1\n1\t0\t1\t2\t3\n2\t0.01\t1\tzz\t3\n";
    let e = parse_trc(text, "x.trc").unwrap_err();
    assert_eq!(
        e.to_string(),
        "x.trc:7: column 4 ('A' Y1): cannot parse 'zz' as a number"
    );
    let bad_unit = text.replace("100\tmm", "100\tfurlong");
    let e = parse_trc(&bad_unit, "x.trc").unwrap_err();
    assert_eq!(e.line(), Some(3));
    assert!(e.to_string().contains("furlong"));
    let too_many = text.replace("2\t0.01\t1\tzz\t3", "2\t0.01\t1\t2\t3\t4");
    let e = parse_trc(&too_many, "x.trc").unwrap_err();
    assert_eq!(e.line(), Some(7));
}

/// The one-pass reader of plain tab-separated rows and the general reader (fields split and
/// trimmed, then parsed) give bit-identical trials: the walking trial with some coordinates
/// blanked (missing), and the same text with a space after every number, which sends each
/// row down the general path.
#[test]
fn fast_and_general_row_paths_agree() {
    let Some(p) = shared_file(WALK) else { return };
    let text = std::fs::read_to_string(&p).unwrap();
    let (mut plain, mut padded) = (String::new(), String::new());
    for (i, line) in text.lines().enumerate() {
        if i < 5 {
            plain.push_str(line);
            padded.push_str(line);
        } else {
            let fields: Vec<&str> = line
                .split('\t')
                .enumerate()
                .map(|(k, f)| if k >= 2 && (k + i) % 37 == 0 { "" } else { f })
                .collect();
            plain.push_str(&fields.join("\t"));
            let pad: Vec<String> = fields
                .iter()
                .map(|f| {
                    if f.is_empty() {
                        String::new()
                    } else {
                        format!("{f} ")
                    }
                })
                .collect();
            padded.push_str(&pad.join("\t"));
        }
        plain.push('\n');
        padded.push('\n');
    }
    let fast = parse_trc(&plain, "walk.trc").unwrap();
    let general = parse_trc(&padded, "walk_padded.trc").unwrap();
    assert!(fast.nframes() > 100 && fast.nmarkers() > 10);
    assert_eq!(fast.frame_numbers, general.frame_numbers);
    let bits = |t: &Trc| -> Vec<u64> {
        t.time
            .iter()
            .chain(t.positions.iter().flatten())
            .map(|v| v.to_bits())
            .collect()
    };
    // Exact: both paths call the same correctly rounded parser on the same digits.
    assert_eq!(bits(&fast), bits(&general));
    let missing = fast
        .positions
        .iter()
        .flatten()
        .filter(|v| v.is_nan())
        .count();
    assert!(
        missing > 100,
        "{missing} blanked coordinates read as missing"
    );
}
