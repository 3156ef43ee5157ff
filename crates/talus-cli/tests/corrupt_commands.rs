//! Property test on the binary: random corruptions of the shared trial files (the walking
//! trial's markers, its IK motion, the GRF data and their ExternalLoads file, the scaled
//! model; the edits of `talus_testkit::corrupt`: cut, flipped byte, line duplicated, dropped
//! or swapped, columns swapped, a field replaced by a hostile number). Every command that reads
//! the corrupted file (`ik`, `id`, `analyze`, `kinematics`) either
//!
//! * succeeds (exit 0), has written exactly the files its JSON summary lists, and every number
//!   in them is finite (NaN only where a format means "missing": a marker error at a frame the
//!   marker is missing), or
//! * fails with exit 1 and has written nothing;
//!
//! it never panics, and no input changes.
//!
//! Cases: `PROPTEST_CASES` (16 when unset, a few seconds). The test prints the outcomes per
//! command and exit code. A 10-minute run: `PROPTEST_CASES=2000 cargo test --release -p
//! talus-cli --test corrupt_commands -- --nocapture`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;

use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, TestRunner};
use sha2::{Digest, Sha256};
use talus_testkit::corrupt::{TextEdit, apply_text, text_edit};

const CASE: &str = "data/opensim/subject01_gait2354";
const REFERENCE: &str = "data/opensim/reference/subject01_gait2354";

/// The inputs a case may corrupt, and the commands that read each.
const FILES: [(&str, &[&str]); 5] = [
    ("walk.trc", &["ik"]),
    ("walk_ik.mot", &["id", "analyze", "kinematics"]),
    ("subject01_walk1_grf.mot", &["id"]),
    ("grf.xml", &["id"]),
    ("model.osim", &["ik", "id", "analyze", "kinematics"]),
];

/// The clean inputs (name, bytes).
fn clean_inputs() -> Option<Vec<(String, Vec<u8>)>> {
    let case = talus_testkit::shared_or_skip("corrupt_commands", CASE)?;
    let root = case.parent()?.parent()?.parent()?.to_path_buf();
    let read = |p: PathBuf| std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    Some(vec![
        ("walk.trc".into(), read(case.join("subject01_walk1.trc"))),
        (
            "walk_ik.mot".into(),
            read(root.join(REFERENCE).join("subject01_walk1_ik.mot")),
        ),
        (
            "subject01_walk1_grf.mot".into(),
            read(case.join("subject01_walk1_grf.mot")),
        ),
        ("grf.xml".into(), read(case.join("subject01_walk1_grf.xml"))),
        (
            "model.osim".into(),
            read(root.join(REFERENCE).join("subject01_simbody.osim")),
        ),
    ])
}

fn sha(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The command line of `cmd` on the inputs in `dir`, writing into `out`.
fn command_line(cmd: &str, dir: &Path, out: &Path) -> Vec<String> {
    let p = |n: &str| dir.join(n).display().to_string();
    let o = |n: &str| out.join(n).display().to_string();
    let mut v: Vec<String> = match cmd {
        "ik" => vec![
            "ik".into(),
            "--model".into(),
            p("model.osim"),
            "--markers".into(),
            p("walk.trc"),
            "--time-range".into(),
            "0.4".into(),
            "0.8".into(),
            "--out".into(),
            o("walk.mot"),
        ],
        "id" => vec![
            "id".into(),
            "--model".into(),
            p("model.osim"),
            "--coordinates".into(),
            p("walk_ik.mot"),
            "--external-loads".into(),
            p("grf.xml"),
            "--lowpass".into(),
            "6".into(),
            "--out".into(),
            o("id.sto"),
        ],
        "kinematics" => vec![
            "kinematics".into(),
            "--model".into(),
            p("model.osim"),
            "--coordinates".into(),
            p("walk_ik.mot"),
            "--lowpass".into(),
            "6".into(),
            "--out".into(),
            out.display().to_string(),
        ],
        _ => vec![
            "analyze".into(),
            "--model".into(),
            p("model.osim"),
            "--coordinates".into(),
            p("walk_ik.mot"),
            "--time-range".into(),
            "0.4".into(),
            "0.8".into(),
            "--out".into(),
            out.display().to_string(),
        ],
    };
    v.push("--json".into());
    v
}

/// Files under `dir` (relative names).
fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|r| {
            r.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// Every data value of a written `.sto`/`.mot` (after `endheader` and the labels) is finite,
/// or NaN in a marker-error file; a `.tsv` has no non-finite number either.
fn check_numbers(path: &Path) -> Result<(), String> {
    let text = std::fs::read_to_string(path).map_err(|e| e.to_string())?;
    let nan_ok = path.to_string_lossy().contains("marker_errors");
    let body: Vec<&str> = if path.extension().is_some_and(|e| e == "tsv") {
        text.lines()
            .filter(|l| !l.starts_with('#'))
            .skip(1)
            .collect()
    } else {
        let end = text
            .lines()
            .position(|l| l.trim() == "endheader")
            .ok_or("no endheader")?;
        text.lines().skip(end + 2).collect()
    };
    for (i, line) in body.iter().enumerate() {
        for f in line.split('\t') {
            if let Ok(v) = f.trim().parse::<f64>()
                && !(v.is_finite() || (nan_ok && v.is_nan()))
            {
                return Err(format!("{}: data row {}: {f}", path.display(), i + 1));
            }
        }
    }
    Ok(())
}

#[derive(Debug, Clone)]
struct Corruption {
    file: Index,
    edit: TextEdit,
}

fn corruption() -> impl Strategy<Value = Corruption> {
    (any::<Index>(), text_edit()).prop_map(|(file, edit)| Corruption { file, edit })
}

#[test]
fn corrupted_inputs_give_finite_results_or_exit_1_with_nothing_written() {
    let Some(clean) = clean_inputs() else {
        return;
    };
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(16);
    let root = std::env::temp_dir().join(format!("talus_corrupt_commands_{}", std::process::id()));
    let outcomes: Mutex<BTreeMap<String, usize>> = Mutex::new(BTreeMap::new());
    let start = std::time::Instant::now();
    let mut runner = TestRunner::new(Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    });
    let result = runner.run(&corruption(), |c| {
        let k = c.file.index(FILES.len());
        let (name, commands) = FILES[k];
        let dir = root.join("in");
        let _ = std::fs::remove_dir_all(&root);
        std::fs::create_dir_all(&dir).unwrap();
        let mut hashes = BTreeMap::new();
        for (n, bytes) in &clean {
            let bytes = if n == name {
                let text = String::from_utf8_lossy(bytes);
                apply_text(&text, &c.edit).into_bytes()
            } else {
                bytes.clone()
            };
            std::fs::write(dir.join(n), &bytes).unwrap();
            hashes.insert(n.clone(), sha(&bytes));
        }
        for cmd in commands {
            let out = root.join(format!("out_{cmd}"));
            let args = command_line(cmd, &dir, &out);
            let res = Command::new(env!("CARGO_BIN_EXE_talus"))
                .args(&args)
                .output()
                .expect("talus runs");
            let code = res.status.code().unwrap_or(-1);
            let err = String::from_utf8_lossy(&res.stderr);
            *outcomes
                .lock()
                .unwrap()
                .entry(format!("{cmd} on {name}: exit {code}"))
                .or_default() += 1;
            let written = files_in(&out);
            match code {
                0 => {
                    let v: serde_json::Value = serde_json::from_slice(&res.stdout)
                        .map_err(|e| TestCaseError::fail(format!("{cmd}: JSON: {e}")))?;
                    let mut said: Vec<String> = v["written"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|p| {
                            Path::new(p.as_str().unwrap())
                                .file_name()
                                .unwrap()
                                .to_string_lossy()
                                .into_owned()
                        })
                        .collect();
                    said.sort();
                    prop_assert_eq!(&written, &said, "{}: written vs summary", cmd);
                    for f in &written {
                        check_numbers(&out.join(f)).map_err(TestCaseError::fail)?;
                    }
                }
                1 => prop_assert!(
                    written.is_empty(),
                    "{cmd} on corrupt {name} failed but wrote {written:?}: {err}"
                ),
                _ => prop_assert!(false, "{cmd} on corrupt {name}: exit {code}: {err}"),
            }
            let _ = std::fs::remove_dir_all(&out);
        }
        for (n, h) in &hashes {
            let now = sha(&std::fs::read(dir.join(n)).unwrap());
            prop_assert_eq!(&now, h, "input {} changed", n);
        }
        Ok(())
    });
    let _ = std::fs::remove_dir_all(&root);
    eprintln!(
        "{cases} corrupted cases in {:.0} s:",
        start.elapsed().as_secs_f64()
    );
    for (k, n) in outcomes.lock().unwrap().iter() {
        eprintln!("  {k}: {n}");
    }
    if let Err(e) = result {
        panic!("{e}");
    }
}
