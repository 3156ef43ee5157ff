//! Inputs are sacred, outputs all or nothing, exit codes honest: one test per class of the
//! rules in `talus_cli::plan`, on the binary, for every command that writes files.
//!
//! Each refused run is checked the same way ([`refused`]): the exit code, a message naming the
//! path (and for data errors the file, line and column), and the folder's files byte for byte
//! as they were (inputs unchanged, nothing new, no temporary file left).

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use common::{talus, temp_dir};
use sha2::{Digest, Sha256};

const CASE: &str = "data/opensim/subject01_gait2354";
const MODEL: &str = "data/opensim/reference/subject01_gait2354/subject01_simbody.osim";
const MOTION: &str = "data/opensim/reference/subject01_gait2354/subject01_walk1_ik.mot";

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// Every file under `dir` (symlinks as their target's text, or `-> target` when dangling)
/// with its SHA-256.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, String> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("readable folder") {
            let p = e.expect("entry").path();
            let meta = std::fs::symlink_metadata(&p).expect("metadata");
            if meta.is_dir() {
                stack.push(p.clone());
                out.insert(p, "folder".into());
            } else if meta.file_type().is_symlink() {
                out.insert(
                    p.clone(),
                    format!("-> {}", std::fs::read_link(&p).unwrap().display()),
                );
            } else {
                let h = Sha256::digest(std::fs::read(&p).expect("readable"));
                out.insert(p, h.iter().map(|b| format!("{b:02x}")).collect());
            }
        }
    }
    out
}

/// Runs `args` and checks a refusal: exit `code`, stderr containing every `expect`, and the
/// folder `dir` exactly as before (`code` 0: a run that must not write, e.g. `--dry-run`).
fn refused(what: &str, dir: &Path, args: &[&str], code: i32, expect: &[&str]) {
    let before = snapshot(dir);
    let (got, out, err) = talus(args);
    assert_eq!(got, code, "{what}: exit code; stderr: {err}");
    for e in expect {
        assert!(err.contains(e), "{what}: stderr lacks '{e}': {err}");
    }
    assert_eq!(
        err.lines().filter(|l| l.starts_with("error: ")).count(),
        usize::from(code != 0),
        "{what}: one error line for a failure, none otherwise: {err}"
    );
    assert!(
        !out.lines().any(|l| l.starts_with("wrote")),
        "{what}: claims to have written: {out}"
    );
    assert_eq!(
        snapshot(dir),
        before,
        "{what}: the folder changed (an input was touched or an output left)"
    );
}

/// A temp folder with copies of the model, the walking trial and its IK motion.
struct Trial {
    dir: common::TempDir,
    model: PathBuf,
    trc: PathBuf,
    mot: PathBuf,
}

fn trial(name: &str) -> Option<Trial> {
    let shared = talus_testkit::shared_or_skip(name, CASE)?;
    let root = shared.parent()?.parent()?.parent()?.to_path_buf();
    let dir = temp_dir("sacred", name);
    let model = dir.join("model.osim");
    let trc = dir.join("walk.trc");
    let mot = dir.join("walk_ik.mot");
    std::fs::copy(root.join(MODEL), &model).expect("copy model");
    std::fs::copy(shared.join("subject01_walk1.trc"), &trc).expect("copy trc");
    std::fs::copy(root.join(MOTION), &mot).expect("copy mot");
    for p in [&model, &trc, &mot] {
        // the shared files are read-only; the copies must be writable to show they are kept
        let mut perm = std::fs::metadata(p).unwrap().permissions();
        #[allow(clippy::permissions_set_readonly_false)]
        perm.set_readonly(false);
        std::fs::set_permissions(p, perm).unwrap();
    }
    Some(Trial {
        dir,
        model,
        trc,
        mot,
    })
}

/// `talus id --model MODEL --coordinates Q --out OUT` on the trial's model.
fn id_args<'a>(t: &'a Trial, coordinates: &'a Path, out: &'a Path) -> Vec<&'a str> {
    vec![
        "id",
        "--model",
        s(&t.model),
        "--coordinates",
        s(coordinates),
        "--out",
        s(out),
    ]
}

/// `talus ik --model MODEL --markers TRC --out OUT` on the trial's model.
fn ik_args<'a>(t: &'a Trial, markers: &'a Path, out: &'a Path) -> Vec<&'a str> {
    vec![
        "ik",
        "--model",
        s(&t.model),
        "--markers",
        s(markers),
        "--out",
        s(out),
    ]
}

/// The same file reached three other ways: a symlink, a path through `..`, a hard link.
fn aliases(t: &Trial, target: &Path, stem: &str) -> Vec<(String, PathBuf)> {
    let ext = target.extension().unwrap().to_str().unwrap();
    let link = t.dir.join(format!("{stem}_link.{ext}"));
    std::os::unix::fs::symlink(target, &link).expect("symlink");
    let hard = t.dir.join(format!("{stem}_hard.{ext}"));
    std::fs::hard_link(target, &hard).expect("hard link");
    let sub = t.dir.join("sub");
    std::fs::create_dir_all(&sub).unwrap();
    let dotdot = sub.join("..").join(target.file_name().unwrap());
    vec![
        ("same path".into(), target.to_path_buf()),
        ("symlink".into(), link),
        ("../".into(), dotdot),
        ("hard link".into(), hard),
    ]
}

/// `talus id --out`, `ik --out`, `foot graft --out`, `scale --out-model`, `analyze --out`
/// onto one of their inputs, reached four ways: refused (exit 2) before any work, the
/// input unchanged, nothing written.
#[test]
fn no_command_writes_over_its_input() {
    let Some(t) = trial("no_command_writes_over_its_input") else {
        return;
    };
    for (how, out) in aliases(&t, &t.mot, "mot") {
        refused(
            &format!("id onto its coordinates ({how})"),
            &t.dir,
            &id_args(&t, &t.mot, &out),
            2,
            &[
                "refusing to write",
                "an input of this command",
                "coordinates",
            ],
        );
    }
    for (how, out) in aliases(&t, &t.trc, "trc") {
        refused(
            &format!("ik onto its markers ({how})"),
            &t.dir,
            &ik_args(&t, &t.trc, &out),
            2,
            &["refusing to write", "markers"],
        );
    }
    for (how, out) in aliases(&t, &t.model, "osim") {
        refused(
            &format!("foot graft onto its leg model ({how})"),
            &t.dir,
            &["foot", "graft", "--model", s(&t.model), "--out", s(&out)],
            2,
            &["refusing to write", "leg model"],
        );
    }
    // analyze: an output name of the folder is a link to the coordinates
    let out = t.dir.join("an");
    std::fs::create_dir_all(&out).unwrap();
    std::os::unix::fs::symlink(&t.mot, out.join("walk_ik_PathAnalysis_tension.sto")).unwrap();
    refused(
        "analyze onto its coordinates (symlink)",
        &t.dir,
        &[
            "analyze",
            "--model",
            s(&t.model),
            "--coordinates",
            s(&t.mot),
            "--out",
            s(&out),
        ],
        2,
        &["refusing to write", "walk_ik_PathAnalysis_tension.sto"],
    );
    // scale --out-model onto the generic model the setup names (the case: the --help
    // example run in a setup folder)
    let shared = talus_testkit::shared_or_skip("scale onto its model", CASE).unwrap();
    let setup_dir = t.dir.join("scale");
    std::fs::create_dir_all(&setup_dir).unwrap();
    for f in [
        "gait2354_Setup_Scale.xml",
        "gait2354_simbody.osim",
        "gait2354_Scale_MarkerSet.xml",
        "subject01_static.trc",
    ] {
        std::fs::write(setup_dir.join(f), std::fs::read(shared.join(f)).unwrap()).unwrap();
    }
    let setup = setup_dir.join("gait2354_Setup_Scale.xml");
    let generic = setup_dir.join("gait2354_simbody.osim");
    for (how, out) in [
        ("same path", generic.clone()),
        (
            "../",
            setup_dir.join("x").join("..").join("gait2354_simbody.osim"),
        ),
    ] {
        refused(
            &format!("scale --out-model onto the generic model ({how})"),
            &t.dir,
            &["scale", "--setup", s(&setup), "--out-model", s(&out)],
            2,
            &["refusing to write", "generic model"],
        );
    }
}

/// An existing file that talus did not write is not replaced without `--force` (exit 2,
/// unchanged); with `--force` it is, and the new file is signed, so a rerun needs no
/// `--force`.
#[test]
fn a_file_talus_did_not_write_needs_force() {
    let Some(t) = trial("a_file_talus_did_not_write_needs_force") else {
        return;
    };
    let foreign = t.dir.join("forces.sto");
    std::fs::write(&foreign, "my own results\n").unwrap();
    let args = [
        "id",
        "--model",
        s(&t.model),
        "--coordinates",
        s(&t.mot),
        "--out",
        s(&foreign),
    ];
    refused(
        "id over a foreign file",
        &t.dir,
        &args,
        2,
        &["refusing to replace", "forces.sto", "--force"],
    );
    let mut forced = args.to_vec();
    forced.push("--force");
    let (code, _, err) = talus(&forced);
    assert_eq!(code, 0, "{err}");
    assert!(talus_io::written_by_talus(&foreign).unwrap(), "signed");
    let (code, _, err) = talus(&args);
    assert_eq!(code, 0, "a previous talus output is replaced freely: {err}");

    // A side output of ik (the marker errors beside --out) is protected the same way.
    let errors = t.dir.join("walk_marker_errors.sto");
    std::fs::write(&errors, "not talus\n").unwrap();
    refused(
        "ik over a foreign side output",
        &t.dir,
        &[
            "ik",
            "--model",
            s(&t.model),
            "--markers",
            s(&t.trc),
            "--out",
            s(&t.dir.join("walk.mot")),
        ],
        2,
        &[
            "refusing to replace",
            "walk_marker_errors.sto",
            "marker errors",
        ],
    );
    // foot export, and the demo's output folder with one foreign file among its outputs.
    let osim = t.dir.join("foot.osim");
    std::fs::write(&osim, "<x/>").unwrap();
    refused(
        "foot export over a foreign file",
        &t.dir,
        &["foot", "export", "--out", s(&osim)],
        2,
        &["refusing to replace", "foot.osim"],
    );
    let demo = t.dir.join("demo");
    std::fs::create_dir_all(&demo).unwrap();
    std::fs::write(demo.join("grf.mot"), "someone's GRF\n").unwrap();
    refused(
        "demo over a foreign file",
        &t.dir,
        &["demo", "--out", s(&demo)],
        2,
        &["refusing to replace", "grf.mot"],
    );
    // An output path that is a folder, and an output folder under a file.
    refused(
        "id onto a folder",
        &t.dir,
        &id_args(&t, &t.mot, &demo),
        2,
        &["is a folder"],
    );
    refused(
        "id under a file",
        &t.dir,
        &[
            "id",
            "--model",
            s(&t.model),
            "--coordinates",
            s(&t.mot),
            "--out",
            s(&t.mot.join("x.sto")),
        ],
        2,
        &["is a file, not a folder"],
    );
}

/// One output cannot be written (a read-only earlier talus output is in its place): exit 1,
/// the message names it and says that none was written, and the folder is as before, for
/// ik (4 outputs), analyze (a folder of tables) and the demo (20 files).
#[test]
fn a_blocked_output_leaves_nothing() {
    use std::os::unix::fs::PermissionsExt;
    let Some(t) = trial("a_blocked_output_leaves_nothing") else {
        return;
    };
    let lock = |p: &Path| {
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, "# written by talus 0.0.0\nold\n").unwrap();
        std::fs::set_permissions(p, std::fs::Permissions::from_mode(0o444)).unwrap();
    };
    let ik_out = t.dir.join("ik").join("walk.mot");
    lock(&t.dir.join("ik").join("walk_diagnostics.tsv"));
    refused(
        "ik with a blocked diagnostics file",
        &t.dir,
        &[
            "ik",
            "--model",
            s(&t.model),
            "--markers",
            s(&t.trc),
            "--out",
            s(&ik_out),
            "--method",
            "kalman",
        ],
        1,
        &[
            "walk_diagnostics.tsv",
            "read-only",
            "none of the 4 outputs was written",
        ],
    );
    let an = t.dir.join("an");
    lock(&an.join("walk_ik_PathAnalysis_tension.sto"));
    refused(
        "analyze with a blocked table",
        &t.dir,
        &[
            "analyze",
            "--model",
            s(&t.model),
            "--coordinates",
            s(&t.mot),
            "--out",
            s(&an),
        ],
        1,
        &[
            "walk_ik_PathAnalysis_tension.sto",
            "none of the 3 outputs was written",
        ],
    );
    let demo = t.dir.join("demo");
    lock(&demo.join("joint_angles.svg"));
    refused(
        "demo with a blocked plot",
        &t.dir,
        &["demo", "--out", s(&demo)],
        1,
        &["joint_angles.svg", "none of the"],
    );
    for p in snapshot(&t.dir).keys() {
        let _ = std::fs::set_permissions(p, std::fs::Permissions::from_mode(0o755));
    }
}

/// Corrupt data that parses: refused by the readers with file, line and column (exit 1), and
/// nothing written. One file per class: a repeated marker label, a repeated coordinate
/// column, fewer rows than the header says, more rows, a NaN, a value of 1e308, a marker
/// 10 km from the lab origin, a time step of 1e-300 s.
#[test]
fn corrupt_data_is_refused_with_its_place() {
    let Some(t) = trial("corrupt_data_is_refused_with_its_place") else {
        return;
    };
    let trc = std::fs::read_to_string(&t.trc).unwrap();
    let mot = std::fs::read_to_string(&t.mot).unwrap();
    let trc_lines: Vec<&str> = trc.lines().collect();
    let mot_lines: Vec<&str> = mot.lines().collect();
    let mot_header = mot_lines.iter().position(|l| *l == "endheader").unwrap() + 1;
    // first data line of each file (1-based line numbers in the messages)
    let trc_row = 7; // 0-based index of line 7... rows start after the blank 6th line
    let edit_field = |line: &str, k: usize, v: &str| -> String {
        let mut f: Vec<&str> = line.split('\t').collect();
        f[k] = v;
        f.join("\t")
    };
    let with_line = |lines: &[&str], i: usize, new: String| -> String {
        let mut v: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
        v[i] = new;
        v.join("\n") + "\n"
    };
    let trc_cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "repeated marker label",
            trc.replacen("L.ASIS", "R.ASIS", 1),
            vec!["walk_bad.trc:4", "R.ASIS"],
        ),
        (
            "fewer rows than NumFrames",
            trc_lines[..trc_lines.len() - 40].join("\n") + "\n",
            vec!["walk_bad.trc", "151"],
        ),
        (
            "1e308",
            with_line(
                &trc_lines,
                trc_row + 3,
                edit_field(trc_lines[trc_row + 3], 2, "1e308"),
            ),
            vec!["walk_bad.trc:11", "R.ASIS"],
        ),
        (
            "10 km from the origin",
            with_line(
                &trc_lines,
                trc_row + 3,
                edit_field(trc_lines[trc_row + 3], 5, "1e7"),
            ),
            vec!["walk_bad.trc:11", "L.ASIS"],
        ),
    ];
    let bad_trc = t.dir.join("walk_bad.trc");
    for (what, text, expect) in &trc_cases {
        std::fs::write(&bad_trc, text).unwrap();
        refused(
            what,
            &t.dir,
            &[
                "ik",
                "--model",
                s(&t.model),
                "--markers",
                s(&bad_trc),
                "--out",
                s(&t.dir.join("bad.mot")),
            ],
            1,
            expect,
        );
    }
    let row = mot_header + 1; // 0-based index of the first data row
    let nan_at = format!("q_bad.mot:{}", row + 3);
    let mot_cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "repeated coordinate column",
            mot.replacen("\tpelvis_list\t", "\tpelvis_tilt\t", 1),
            vec!["q_bad.mot:", "pelvis_tilt"],
        ),
        (
            "more rows than nRows",
            mot.clone() + &edit_field(mot_lines.last().unwrap(), 0, "2.52") + "\n",
            vec!["q_bad.mot", "nRows"],
        ),
        (
            "NaN",
            with_line(
                &mot_lines,
                row + 2,
                edit_field(mot_lines[row + 2], 3, "nan"),
            ),
            vec![&nan_at, "pelvis_rotation"],
        ),
        (
            "time step 1e-300 s",
            with_line(
                &mot_lines,
                row + 1,
                edit_field(mot_lines[row + 1], 0, "1e-300"),
            ),
            vec!["q_bad.mot", "time"],
        ),
    ];
    let bad_mot = t.dir.join("q_bad.mot");
    for (what, text, expect) in &mot_cases {
        std::fs::write(&bad_mot, text).unwrap();
        for cmd in ["id", "analyze"] {
            let out = if cmd == "id" {
                t.dir.join("bad_id.sto")
            } else {
                t.dir.join("bad_an")
            };
            refused(
                &format!("{cmd}: {what}"),
                &t.dir,
                &[
                    cmd,
                    "--model",
                    s(&t.model),
                    "--coordinates",
                    s(&bad_mot),
                    "--out",
                    s(&out),
                ],
                1,
                expect,
            );
        }
    }
}

/// Exit codes and streams: a usage error is 2 (clap's, and a missing input); a success prints
/// its summary on stdout, nothing on stdout with --quiet (and nothing on stderr), one JSON
/// object with --json; --dry-run writes nothing; negative numbers are option values.
#[test]
fn exit_codes_and_streams() {
    let Some(t) = trial("exit_codes_and_streams") else {
        return;
    };
    let (code, _, err) = talus(&["id", "--no-such-flag"]);
    assert_eq!(code, 2, "{err}");
    let (code, _, err) = talus(&["id", "--coordinates", s(&t.mot)]);
    assert_eq!(code, 2, "no model is a usage error: {err}");
    assert!(err.contains("--model"), "{err}");
    let out = t.dir.join("id.sto");
    let base = [
        "id",
        "--model",
        s(&t.model),
        "--coordinates",
        s(&t.mot),
        "--lowpass",
        "-1",
        "--out",
        s(&out),
    ];
    refused(
        "dry run",
        &t.dir,
        &[&base[..], &["--dry-run"]].concat(),
        0,
        &[],
    );
    let (code, stdout, err) = talus(&[&base[..], &["--dry-run"]].concat());
    assert_eq!(code, 0, "{err}");
    assert!(
        stdout.contains("reads:") && stdout.contains("generalized forces") && !out.exists(),
        "{stdout}"
    );
    let (code, stdout, err) = talus(&[&base[..], &["-q"]].concat());
    assert_eq!(code, 0, "{err}");
    assert!(
        stdout.is_empty() && err.is_empty(),
        "quiet: {stdout} / {err}"
    );
    let (code, stdout, err) = talus(&[&base[..], &["--json"]].concat());
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("one JSON object");
    assert_eq!(v["command"], "id");
    assert_eq!(v["result"]["frames"], 151);
    assert_eq!(v["written"][0].as_str(), Some(s(&out)));
    let inputs: Vec<&str> = v["files"]["inputs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["role"].as_str().unwrap())
        .collect();
    assert_eq!(inputs, ["model", "coordinates"]);
    assert!(v["timings"].as_array().unwrap().len() >= 2, "{v}");
    assert!(v["warnings"].is_array(), "{v}");
    let (code, stdout, err) = talus(&base);
    assert_eq!(code, 0, "{err}");
    assert!(
        stdout.contains("inverse dynamics: 151 frames") && stdout.contains("wrote 1 file"),
        "summary on stdout: {stdout}"
    );
    assert!(!err.contains("inverse dynamics:"), "not on stderr: {err}");
}
