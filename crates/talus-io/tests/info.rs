//! DataFileInfo for .trc/.mot/.sto (the .c3d case is in c3d.rs).

mod common;
use common::*;
use talus_io::*;

#[test]
fn info_trc_and_mot() {
    let Some(trc) = shared_file("data/opensim/subject01_gait2354/subject01_walk1.trc") else {
        return;
    };
    let i = data_file_info(&trc).unwrap();
    let t = read_trc(&trc).unwrap();
    assert_eq!(i.kind, DataKind::Trc);
    assert_eq!(i.labels, t.marker_names);
    assert_eq!(i.frames, t.nframes());
    assert_eq!(i.rate, Some(t.data_rate));
    assert_eq!(i.time_range, Some((t.time[0], *t.time.last().unwrap())));
    assert_eq!(i.units.as_deref(), Some("mm"));

    let Some(mot) = shared_file("data/opensim/subject01_gait2354/subject01_walk1_grf.mot") else {
        return;
    };
    let i = data_file_info(&mot).unwrap();
    let t = read_sto(&mot).unwrap();
    assert_eq!(i.kind, DataKind::Mot);
    assert_eq!(i.labels, t.labels);
    assert_eq!(i.units.as_deref(), Some("degrees"));
    let (a, b) = i.time_range.unwrap();
    // Mean rate from the time column: exact formula, compared to 1e-12 relative (one division).
    let expect = (t.nrows() - 1) as f64 / (b - a);
    assert!((i.rate.unwrap() - expect).abs() <= 1e-12 * expect);
    let json = serde_json::to_value(&i).unwrap();
    assert_eq!(json["kind"], "mot");
    assert!(i.to_string().contains(&format!("frames:  {}", t.nrows())));
}

#[test]
fn info_unknown_extension_and_missing_file() {
    let e = data_file_info("foo.xyz").unwrap_err();
    assert!(matches!(e, IoError::Format { .. }));
    assert!(e.to_string().starts_with("foo.xyz:"));
    let e = data_file_info("/nonexistent/x.trc").unwrap_err();
    assert!(matches!(e, IoError::Io { .. }));
    assert!(e.to_string().contains("/nonexistent/x.trc"));
}
