//! Golden outputs: every command of the `talus` binary on the shared cases, compared byte for
//! byte (SHA-256 of each written file and of the normalised standard output) with the record in
//! `tests/fixtures/golden.txt`.
//!
//! The record was made before the library layer was restructured (issue "One shape for a
//! trial's data and for every tool"), so a refactor that changes any number, label, header or
//! file name fails here. A deliberate change of output is re-recorded with
//! `TALUS_BLESS=1 cargo test --release -p talus-cli --test golden` and explained in the commit.
//!
//! Standard output is normalised before hashing: the temporary output folder becomes `{OUT}`,
//! the shared folder `{SHARED}`, and timing figures (`12.3 ms`, `0.41 s`) become `{T}`, since
//! timings are never part of a result.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use sha2::{Digest, Sha256};

/// One command line; `{S}` is the shared folder, `{O}` the case's empty output folder.
struct Case {
    name: &'static str,
    args: &'static [&'static str],
}

const CASES: &[Case] = &[
    Case {
        name: "inspect_gait2354",
        args: &[
            "inspect",
            "{S}/data/opensim/subject01_gait2354/gait2354_simbody.osim",
        ],
    },
    Case {
        name: "inspect_gait2354_json",
        args: &[
            "inspect",
            "{S}/data/opensim/reference/subject01_gait2354/subject01_simbody.osim",
            "--json",
        ],
    },
    Case {
        name: "inspect_kul_foot",
        args: &[
            "inspect",
            "{S}/data/kul_foot/DetailedFootModel_MTparam.osim",
        ],
    },
    Case {
        name: "inspect_arm26",
        args: &["inspect", "{S}/data/opensim/arm26/arm26.osim"],
    },
    Case {
        name: "info_c3d",
        args: &["info", "{S}/data/c3d/walking5.c3d"],
    },
    Case {
        name: "info_c3d_json",
        args: &["info", "{S}/data/c3d/walking5.c3d", "--json"],
    },
    Case {
        name: "info_trc_json",
        args: &[
            "info",
            "{S}/data/opensim/subject01_gait2354/subject01_walk1.trc",
            "--json",
        ],
    },
    Case {
        name: "info_grf",
        args: &[
            "info",
            "{S}/data/opensim/subject01_gait2354/subject01_walk1_grf.mot",
        ],
    },
    Case {
        name: "id_walk1_setup",
        args: &[
            "id",
            "--setup",
            "{S}/data/opensim/subject01_gait2354/subject01_Setup_InverseDynamics.xml",
            "--out",
            "{O}/walk1_id.sto",
        ],
    },
    Case {
        name: "id_walk1_exact_noloads",
        args: &[
            "id",
            "--setup",
            "{S}/data/opensim/subject01_gait2354/subject01_Setup_InverseDynamics.xml",
            "--no-external-loads",
            "--exact-splines",
            "--time-range",
            "0.6",
            "1.2",
            "--out",
            "{O}/walk1_id_noloads.sto",
        ],
    },
    Case {
        name: "id_arm26",
        args: &[
            "id",
            "--setup",
            "{S}/data/opensim/arm26/arm26_Setup_InverseDynamics.xml",
            "--out",
            "{O}/arm26_id.sto",
        ],
    },
    Case {
        name: "ik_walk1_frame",
        args: &[
            "ik",
            "--setup",
            "{S}/data/opensim/subject01_gait2354/subject01_Setup_IK.xml",
            "--out",
            "{O}/walk1_ik.mot",
        ],
    },
    Case {
        name: "ik_walk1_kalman_auto",
        args: &[
            "ik",
            "--setup",
            "{S}/data/opensim/subject01_gait2354/subject01_Setup_IK.xml",
            "--method",
            "kalman",
            "--weights",
            "auto",
            "--out",
            "{O}/walk1_kalman.mot",
        ],
    },
    Case {
        name: "scale_tutorial5",
        args: &[
            "scale",
            "--setup",
            "{S}/data/opensim/subject01_gait2354/gait2354_Setup_Scale.xml",
            "--out-dir",
            "{O}",
            "--out-model",
            "{O}/subject01.osim",
        ],
    },
    Case {
        name: "scale_std",
        args: &[
            "scale",
            "--setup",
            "{S}/data/opensim/subject01_gait2354/std_scale/subject01_Setup_Scale.xml",
            "--out-dir",
            "{O}",
        ],
    },
    Case {
        name: "scale_toy_ligament",
        args: &[
            "scale",
            "--setup",
            "{S}/data/opensim/toy_ligament/toyLigamentModel_Setup_Scale.xml",
            "--out-dir",
            "{O}",
        ],
    },
    Case {
        name: "analyze_walk1",
        args: &[
            "analyze",
            "--model",
            "{S}/data/opensim/reference/subject01_gait2354/subject01_simbody.osim",
            "--coordinates",
            "{S}/data/opensim/reference/subject01_gait2354/subject01_walk1_ik.mot",
            "--lowpass",
            "6",
            "--out",
            "{O}",
        ],
    },
    Case {
        name: "foot_export_8",
        args: &["foot", "export", "--dof", "8", "--out", "{O}/foot8.osim"],
    },
    Case {
        name: "foot_export_15_blankevoort",
        args: &[
            "foot",
            "export",
            "--dof",
            "15",
            "--blankevoort",
            "--out",
            "{O}/foot15.osim",
        ],
    },
    Case {
        name: "foot_graft_gait2354_8",
        args: &[
            "foot",
            "graft",
            "--model",
            "{S}/data/opensim/subject01_gait2354/gait2354_simbody.osim",
            "--dof",
            "8",
            "--out",
            "{O}/gait2354_foot8.osim",
        ],
    },
    Case {
        name: "demo",
        args: &["demo", "--out", "{O}/demo"],
    },
];

/// What one case produced: exit code, normalised stdout, and each written file's digest.
fn run_case(case: &Case, shared: &Path, root: &Path) -> BTreeMap<String, String> {
    let out = root.join(case.name);
    let _ = std::fs::remove_dir_all(&out);
    std::fs::create_dir_all(&out).expect("output folder");
    let s = shared.to_str().expect("UTF-8 shared path");
    let o = out.to_str().expect("UTF-8 temp path");
    let args: Vec<String> = case
        .args
        .iter()
        .map(|a| a.replace("{S}", s).replace("{O}", o))
        .collect();
    let res = Command::new(env!("CARGO_BIN_EXE_talus"))
        .args(&args)
        .output()
        .expect("talus runs");
    let stdout = normalise(&String::from_utf8_lossy(&res.stdout), s, o);
    let mut rec = BTreeMap::new();
    rec.insert(
        "exit".to_string(),
        res.status.code().unwrap_or(-1).to_string(),
    );
    rec.insert("stdout".to_string(), digest(stdout.as_bytes()));
    for f in files_under(&out) {
        let rel = f
            .strip_prefix(&out)
            .expect("under out")
            .to_string_lossy()
            .replace('\\', "/");
        let bytes = std::fs::read(&f).expect("readable output");
        rec.insert(format!("file {rel}"), digest(&unsigned(&bytes)));
    }
    if res.status.code() != Some(0) {
        eprintln!(
            "case {} exited {:?}; stderr:\n{}",
            case.name,
            res.status.code(),
            String::from_utf8_lossy(&res.stderr)
        );
    }
    rec
}

fn digest(bytes: &[u8]) -> String {
    let h = Sha256::digest(bytes);
    let hex: String = h.iter().map(|b| format!("{b:02x}")).collect();
    format!("{hex} {}", bytes.len())
}

/// A text output without talus' signature (`talus_text::signature`: a `written_by=talus X`
/// header line, an XML or `#` comment line, a `.trc` first-line field), so that the record is
/// of the numbers and layout, and a new version number does not change it. Binary files (PNG)
/// are kept as they are.
fn unsigned(bytes: &[u8]) -> Vec<u8> {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return bytes.to_vec();
    };
    let sig = talus_text::signature::signature();
    text.replace(
        &format!("written_by=talus {}\n", env!("CARGO_PKG_VERSION")),
        "",
    )
    .replace(&format!("<!-- {sig} -->\n"), "")
    .replace(&format!("# {sig}\n"), "")
    .replace(&format!("\t{sig}"), "")
    .into_bytes()
}

/// Replaces the run-dependent parts of standard output: folders and timing figures.
fn normalise(text: &str, shared: &str, out: &str) -> String {
    let text = text.replace(out, "{OUT}").replace(shared, "{SHARED}");
    let mut res = String::with_capacity(text.len());
    let mut rest = text.as_str();
    // A number directly followed by " ms", " s" or " us" (with optional unit spacing) is a timing.
    while let Some(pos) = rest.find(|c: char| c.is_ascii_digit()) {
        let (head, tail) = rest.split_at(pos);
        res.push_str(head);
        let len = tail
            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .unwrap_or(tail.len());
        let (num, after) = tail.split_at(len);
        let is_timing = [" ms", " s)", " s ", " s,", " us", " s\n"]
            .iter()
            .any(|u| after.starts_with(u))
            || after == " s";
        if is_timing {
            res.push_str("{T}");
        } else {
            res.push_str(num);
        }
        rest = after;
    }
    res.push_str(rest);
    res
}

fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("readable folder") {
            let p = e.expect("entry").path();
            if p.is_dir() {
                stack.push(p);
            } else {
                v.push(p);
            }
        }
    }
    v.sort();
    v
}

fn fixture_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/golden.txt")
}

/// The record: `case<TAB>key<TAB>value` lines.
fn read_record() -> BTreeMap<(String, String), String> {
    let text = std::fs::read_to_string(fixture_path()).unwrap_or_default();
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .filter_map(|l| {
            let mut it = l.splitn(3, '\t');
            Some((
                (it.next()?.to_string(), it.next()?.to_string()),
                it.next()?.to_string(),
            ))
        })
        .collect()
}

#[test]
fn every_command_writes_what_it_wrote_before() {
    let Some(shared) = talus_testkit::shared_dir() else {
        eprintln!(
            "SKIP every_command_writes_what_it_wrote_before: shared data folder not found (set TALUS_SHARED)"
        );
        return;
    };
    let shared = shared.canonicalize().expect("shared folder");
    let root = std::env::temp_dir().join(format!("talus_golden_{}", std::process::id()));
    let mut got = BTreeMap::new();
    for case in CASES {
        for (k, v) in run_case(case, &shared, &root) {
            got.insert((case.name.to_string(), k), v);
        }
    }
    let _ = std::fs::remove_dir_all(&root);

    if std::env::var_os("TALUS_BLESS").is_some() {
        let mut text = String::from(
            "# Golden outputs of the talus binary (tests/golden.rs): case, item, SHA-256 and size in bytes.\n\
             # Re-record with TALUS_BLESS=1 only for a deliberate, explained change of output.\n",
        );
        for ((case, key), v) in &got {
            text.push_str(&format!("{case}\t{key}\t{v}\n"));
        }
        std::fs::write(fixture_path(), text).expect("fixture written");
        eprintln!("golden record written: {} items", got.len());
        return;
    }

    let want = read_record();
    assert!(
        !want.is_empty(),
        "no golden record at {}; make it with TALUS_BLESS=1",
        fixture_path().display()
    );
    let mut diffs = Vec::new();
    for (k, v) in &want {
        match got.get(k) {
            None => diffs.push(format!("{} {}: no longer produced", k.0, k.1)),
            Some(g) if g != v => diffs.push(format!("{} {}: {g} (was {v})", k.0, k.1)),
            _ => {}
        }
    }
    for k in got.keys() {
        if !want.contains_key(k) {
            diffs.push(format!("{} {}: new output", k.0, k.1));
        }
    }
    // Exact equality: the record is of bytes, and a refactor must not change one.
    assert!(
        diffs.is_empty(),
        "{} golden differences:\n{}",
        diffs.len(),
        diffs.join("\n")
    );
}
