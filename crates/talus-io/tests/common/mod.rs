//! Helpers shared by the talus-io integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

pub mod invariants;

/// The shared read-only data folder (`TALUS_SHARED` or `<workspace>/../shared`), or `None`
/// (with a message) when it is missing so that the calling test can skip.
pub fn shared() -> Option<PathBuf> {
    let p = std::env::var("TALUS_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|_| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared")));
    if p.is_dir() {
        Some(p)
    } else {
        eprintln!("skipping: shared data folder {} not found", p.display());
        None
    }
}

/// Path of a shared data file, or `None` (skip) if the folder or the file is missing.
pub fn shared_file(rel: &str) -> Option<PathBuf> {
    let p = shared()?.join(rel);
    if p.is_file() {
        Some(p)
    } else {
        eprintln!("skipping: {} not found", p.display());
        None
    }
}

/// Python interpreter with OpenSim (`TALUS_OSIM_PYTHON` or /work/.venv-osim/bin/python).
pub fn osim_python() -> Option<PathBuf> {
    let p = std::env::var("TALUS_OSIM_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|_| PathBuf::from("/work/.venv-osim/bin/python"));
    if p.is_file() {
        Some(p)
    } else {
        eprintln!("skipping OpenSim check: {} not found", p.display());
        None
    }
}

/// A fresh temporary directory for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("talus-io-test-{}-{}", name, std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create temp dir");
    d
}

/// What OpenSim reads from a .sto/.mot file (labels without time, time, rows), via
/// tools/opensim_read_table.py. `None` if Python/OpenSim is unavailable.
pub struct OsimTable {
    pub labels: Vec<String>,
    pub time: Vec<f64>,
    pub data: Vec<Vec<f64>>,
}

pub fn opensim_read(path: &std::path::Path, mode: &str) -> Option<OsimTable> {
    let py = osim_python()?;
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tools/opensim_read_table.py"
    );
    let out = std::process::Command::new(py)
        .arg(script)
        .arg(path)
        .arg(mode)
        .current_dir(std::env::temp_dir()) // OpenSim writes opensim.log into the cwd
        .output()
        .expect("run python");
    assert!(
        out.status.success(),
        "OpenSim could not read {}: {}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let last = stdout.lines().last().expect("python printed nothing");
    let v: serde_json::Value = serde_json::from_str(last).expect("json from python");
    let f = |s: &serde_json::Value| {
        f64::from_bits(u64::from_str_radix(s.as_str().expect("hex"), 16).expect("hex bits"))
    };
    Some(OsimTable {
        labels: v["labels"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s.as_str().unwrap().to_string())
            .collect(),
        time: v["time"].as_array().unwrap().iter().map(f).collect(),
        data: v["data"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r.as_array().unwrap().iter().map(f).collect())
            .collect(),
    })
}

/// Bitwise equality that treats all NaNs as equal.
pub fn same(a: f64, b: f64) -> bool {
    (a.is_nan() && b.is_nan()) || a.to_bits() == b.to_bits()
}
