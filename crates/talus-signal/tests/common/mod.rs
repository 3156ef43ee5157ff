//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// Parsed JSON fixture from `tests/fixtures/`.
pub fn fixture(name: &str) -> serde_json::Value {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name);
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read fixture {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("bad JSON in {}: {e}", path.display()))
}

pub fn f64s(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

pub fn f64s2(v: &serde_json::Value) -> Vec<Vec<f64>> {
    v.as_array().expect("array").iter().map(f64s).collect()
}

/// The shared data folder, or None (the caller skips) when it is missing.
pub fn shared() -> Option<PathBuf> {
    let p = std::env::var("TALUS_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|_| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared")));
    if p.join("data/opensim").is_dir() {
        Some(p)
    } else {
        eprintln!("skipping: shared data not found at {}", p.display());
        None
    }
}

/// Minimal reader of an OpenSim .mot/.sto (header up to `endheader`, then a label line and
/// whitespace separated numbers). Returns (labels without "time", time, columns, in_degrees).
pub fn read_sto(path: &std::path::Path) -> (Vec<String>, Vec<f64>, Vec<Vec<f64>>, bool) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let mut in_degrees = false;
    for line in lines.by_ref() {
        let l = line.trim();
        if l.eq_ignore_ascii_case("endheader") {
            break;
        }
        if let Some(v) = l.strip_prefix("inDegrees=") {
            in_degrees = v.trim().eq_ignore_ascii_case("yes");
        }
    }
    let labels: Vec<String> = lines
        .next()
        .expect("label line")
        .split_whitespace()
        .map(str::to_string)
        .collect();
    let nc = labels.len() - 1;
    let mut time = Vec::new();
    let mut cols = vec![Vec::new(); nc];
    for line in lines {
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|s| s.parse::<f64>().expect("number"))
            .collect();
        if v.is_empty() {
            continue;
        }
        time.push(v[0]);
        for c in 0..nc {
            cols[c].push(v[c + 1]);
        }
    }
    (labels[1..].to_vec(), time, cols, in_degrees)
}

/// max |a - b| / max(max |b|, floor): error relative to the size of the reference series.
pub fn rel_err(a: &[f64], b: &[f64], floor: f64) -> f64 {
    assert_eq!(a.len(), b.len(), "series lengths differ");
    let scale = b.iter().fold(floor, |m, v| m.max(v.abs()));
    a.iter()
        .zip(b)
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs() / scale))
}

/// A table of `cols` (`cols[c][row]`) at `time`, labelled `labels` (or `c0`, `c1`, ... when
/// `labels` is empty).
pub fn table(labels: &[String], time: &[f64], cols: &[Vec<f64>]) -> talus_trial::Table {
    let labels = if labels.is_empty() {
        (0..cols.len()).map(|c| format!("c{c}")).collect()
    } else {
        labels.to_vec()
    };
    talus_trial::Table::from_columns(labels, time.to_vec(), cols).expect("table")
}
