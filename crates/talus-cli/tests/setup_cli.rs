//! The `talus` binary with OpenSim setups read by `talus_osim::setup`, and the model-load
//! warnings every command shows:
//!
//! * `analyze --setup` (an AnalyzeTool with a MuscleAnalysis) writes byte for byte what the
//!   same model, coordinates, cut-off and time range given as flags write (the flag path is
//!   the one the golden record checks), the time range being the tool's narrowed by the
//!   analysis' own; it notes the analyses it does not run, and a setup without a
//!   MuscleAnalysis is an error naming the analyses it has with their lines;
//! * `ik --setup` with `<IKTaskSet file="...">` gives the result of the same tasks inline;
//! * a malformed setup is exit 1 naming file, line and element;
//! * model-load warnings go to stderr (never stdout), one line per distinct warning with a
//!   count.
//!
//! Needs the shared data (TALUS_SHARED) except for the last two tests.

mod common;
use common::TempDir;
use common::talus;
use std::path::Path;

const CASE: &str = "data/opensim/subject01_gait2354";
const REF: &str = "data/opensim/reference/subject01_gait2354";

fn tmp(name: &str) -> TempDir {
    common::temp_dir("setup_cli", name)
}

fn s(p: &Path) -> &str {
    p.to_str().expect("UTF-8 path")
}

/// 1-based line of the first occurrence of `needle` (plain text search).
fn line_of(text: &str, needle: &str) -> u32 {
    let off = text
        .find(needle)
        .unwrap_or_else(|| panic!("'{needle}' not in text"));
    1 + text[..off].matches('\n').count() as u32
}

/// File names in a folder, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|r| {
            r.map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// A MuscleAnalysis entry, with its own time range when given.
fn muscle_analysis(range: Option<(f64, f64)>) -> String {
    let times = range
        .map(|(a, b)| format!("<start_time>{a}</start_time>\n<end_time>{b}</end_time>\n"))
        .unwrap_or_default();
    format!(
        "<MuscleAnalysis name=\"MuscleAnalysis\">\n<on>true</on>\n{times}<muscle_list> all</muscle_list>\n</MuscleAnalysis>\n"
    )
}

/// Files of two folders equal byte for byte, the names mapped by `rename`.
fn same_files(a: &Path, b: &Path, rename: impl Fn(&str) -> String) {
    let (na, nb) = (names(a), names(b));
    assert!(nb.len() >= 4, "{nb:?}");
    assert_eq!(na, nb.iter().map(|n| rename(n)).collect::<Vec<_>>());
    for (x, y) in na.iter().zip(&nb) {
        let bx = std::fs::read(a.join(x)).expect("output");
        let by = std::fs::read(b.join(y)).expect("output");
        assert!(
            bx == by,
            "{} differs from {}",
            a.join(x).display(),
            b.join(y).display()
        );
    }
}

#[test]
fn analyze_setup_writes_what_the_flags_write() {
    let Some(bk) = talus_testkit::shared_or_skip(
        "analyze_setup",
        &format!("{REF}/subject01_Setup_BodyKinematics.xml"),
    ) else {
        return;
    };
    let d = tmp("analyze");
    let refdir = bk.parent().expect("folder");
    let model = refdir.join("subject01_simbody.osim");
    let coords = refdir.join("subject01_walk1_ik.mot");
    let original = std::fs::read_to_string(&bk).expect("setup");
    // Tutorial 5's AnalyzeTool (initial_time 0, final_time 2.5) with a MuscleAnalysis before
    // its BodyKinematics, inputs by absolute path, results into `dir`.
    let setup_text = |ma: Option<(f64, f64)>, tool_times: bool, dir: &str| {
        let mut t = original
            .replace(
                "<BodyKinematics name=",
                &format!("{}<BodyKinematics name=", muscle_analysis(ma)),
            )
            .replace(
                "<model_file>subject01_simbody.osim<",
                &format!("<model_file>{}<", s(&model)),
            )
            .replace(
                "<coordinates_file>subject01_walk1_ik.mot<",
                &format!("<coordinates_file>{}<", s(&coords)),
            )
            .replace(
                "<results_directory>.</results_directory>",
                &format!("<results_directory>{dir}</results_directory>"),
            );
        if !tool_times {
            t = t
                .replace("<initial_time>0</initial_time>", "")
                .replace("<final_time>2.5</final_time>", "");
        }
        t
    };
    let flags_run = |out: &Path, range: Option<(&str, &str)>| {
        let mut args = vec![
            "analyze",
            "--model",
            s(&model),
            "--coordinates",
            s(&coords),
            "--lowpass",
            "6",
            "--out",
            s(out),
        ];
        if let Some((a, b)) = range {
            args.extend(["--time-range", a, b]);
        }
        let (code, _, err) = talus(&args);
        assert_eq!(code, 0, "{err}");
    };
    // The setup names the outputs after its tool (`subject01_walk1`), the flags after the
    // coordinates file (`subject01_walk1_ik`).
    let rename = |n: &str| n.replacen("subject01_walk1_ik_", "subject01_walk1_", 1);

    // 1. No time range anywhere: the whole motion, as the flags without --time-range.
    let text = setup_text(None, false, "whole");
    let setup = d.join("whole.xml");
    std::fs::write(&setup, &text).expect("write");
    let (code, out, err) = talus(&["analyze", "--setup", s(&setup)]);
    assert_eq!(code, 0, "{err}");
    assert!(
        !out.lines().any(|l| l.starts_with("warning")),
        "warnings go to stderr, not stdout: {out}"
    );
    let bk_line = line_of(&text, "<BodyKinematics name=");
    assert!(
        err.contains(&format!(
            "{}:{bk_line}: BodyKinematics 'BodyKinematics' is not run",
            s(&setup)
        )),
        "notes the analysis it does not run: {err}"
    );
    flags_run(&d.join("flags_whole"), None);
    same_files(&d.join("whole"), &d.join("flags_whole"), rename);

    // 2. The tool's 0..2.5 s narrowed by the MuscleAnalysis' own 0.5..1.5 s.
    let setup = d.join("narrow.xml");
    std::fs::write(&setup, setup_text(Some((0.5, 1.5)), true, "narrow")).expect("write");
    let (code, _, err) = talus(&["analyze", "--setup", s(&setup)]);
    assert_eq!(code, 0, "{err}");
    flags_run(&d.join("flags_narrow"), Some(("0.5", "1.5")));
    same_files(&d.join("narrow"), &d.join("flags_narrow"), rename);
}

#[test]
fn analyze_setup_without_muscle_analysis_names_what_it_has() {
    let Some(bk) = talus_testkit::shared_or_skip(
        "analyze_setup",
        &format!("{REF}/subject01_Setup_BodyKinematics.xml"),
    ) else {
        return;
    };
    let before = names(bk.parent().expect("folder"));
    let (code, out, err) = talus(&["analyze", "--setup", s(&bk)]);
    assert_eq!(code, 1, "{err}");
    assert!(out.is_empty());
    let text = std::fs::read_to_string(&bk).expect("setup");
    let line = line_of(&text, "<BodyKinematics name=");
    assert!(
        err.contains(s(&bk))
            && err.contains("no MuscleAnalysis")
            && err.contains(&format!("BodyKinematics 'BodyKinematics' (line {line})")),
        "{err}"
    );
    assert_eq!(
        names(bk.parent().expect("folder")),
        before,
        "nothing written"
    );
}

#[test]
fn ik_task_set_by_file_equals_the_inline_set() {
    let Some(setup) =
        talus_testkit::shared_or_skip("ik_task_file", &format!("{CASE}/subject01_Setup_IK.xml"))
    else {
        return;
    };
    let d = tmp("ik_task_file");
    let text = std::fs::read_to_string(&setup).expect("setup");
    let start = text.find("<IKTaskSet").expect("inline set");
    let end = text.find("</IKTaskSet>").expect("end of set") + "</IKTaskSet>".len();
    let tasks = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<OpenSimDocument Version=\"30000\">\n{}\n</OpenSimDocument>\n",
        &text[start..end]
    );
    std::fs::create_dir_all(d.join("tasks")).expect("folder");
    std::fs::write(d.join("tasks/walk_tasks.xml"), tasks).expect("write");
    let folder = setup.parent().expect("folder");
    let by_file = format!(
        "{}<IKTaskSet file=\"tasks/walk_tasks.xml\"/>{}",
        &text[..start],
        &text[end..]
    )
    .replace("<model_file>../", &format!("<model_file>{}/../", s(folder)))
    .replace(
        "<marker_file>subject01_walk1.trc",
        &format!("<marker_file>{}/subject01_walk1.trc", s(folder)),
    );
    let copy = d.join("setup_by_file.xml");
    std::fs::write(&copy, by_file).expect("write");
    let run = |sp: &Path, out: &Path| {
        let (code, _, err) = talus(&[
            "ik",
            "--setup",
            s(sp),
            "--time-range",
            "0",
            "0.5",
            "--out",
            s(out),
        ]);
        assert_eq!(code, 0, "{err}");
    };
    run(&setup, &d.join("inline.mot"));
    run(&copy, &d.join("by_file.mot"));
    for suffix in [".mot", "_marker_errors.sto", "_diagnostics.tsv"] {
        let a = std::fs::read(d.join(format!("inline{suffix}"))).expect("inline output");
        let b = std::fs::read(d.join(format!("by_file{suffix}"))).expect("by-file output");
        assert!(a == b, "{suffix}: the same tasks give the same result");
    }
}

#[test]
fn malformed_setup_names_file_line_and_element() {
    let d = tmp("bad_setup");
    let text = "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<OpenSimDocument Version=\"30000\">\n<InverseDynamicsTool name=\"x\">\n<model_file>m.osim</model_file>\n<coordinates_file>q.mot</coordinates_file>\n<lowpass_cutoff_frequency_for_coordinates>six</lowpass_cutoff_frequency_for_coordinates>\n</InverseDynamicsTool>\n</OpenSimDocument>\n";
    let setup = d.join("setup.xml");
    std::fs::write(&setup, text).expect("write");
    let (code, _, err) = talus(&["id", "--setup", s(&setup)]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains(&format!("{}:6:", s(&setup)))
            && err.contains("<lowpass_cutoff_frequency_for_coordinates>")
            && err.contains("'six'"),
        "{err}"
    );
    // A setup of another tool lists what the file holds.
    let (code, _, err) = talus(&["ik", "--setup", s(&setup)]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("no <InverseKinematicsTool> element (found: InverseDynamicsTool)"),
        "{err}"
    );
    assert_eq!(names(&d), ["setup.xml"], "nothing written");
}

/// Two bodies on FreeJoints to ground (OpenSim 3.x layout), each with a WrapTorus: talus warns
/// once per WrapTorus (it computes paths without them).
fn two_free_bodies() -> String {
    let body = |b: &str| {
        let coords: String = ["rx", "ry", "rz", "tx", "ty", "tz"]
            .iter()
            .enumerate()
            .map(|(k, c)| {
                format!(
                    "<Coordinate name=\"{b}_{c}\"><motion_type>{}</motion_type></Coordinate>\n",
                    if k < 3 { "rotational" } else { "translational" }
                )
            })
            .collect();
        format!(
            "<Body name=\"{b}\"><mass>1</mass><mass_center>0 0 0</mass_center>\n<inertia_xx>0.1</inertia_xx><inertia_yy>0.1</inertia_yy><inertia_zz>0.1</inertia_zz>\n<Joint><FreeJoint name=\"j{b}\"><parent_body>ground</parent_body>\n<CoordinateSet><objects>\n{coords}</objects></CoordinateSet></FreeJoint></Joint>\n<WrapObjectSet><objects><WrapTorus name=\"t{b}\"/></objects></WrapObjectSet></Body>\n"
        )
    };
    format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<OpenSimDocument Version=\"30000\">\n<Model name=\"two\"><gravity>0 -9.81 0</gravity>\n<BodySet><objects>\n<Body name=\"ground\"><mass>0</mass><Joint/></Body>\n{}{}</objects></BodySet>\n</Model>\n</OpenSimDocument>\n",
        body("a"),
        body("b")
    )
}

#[test]
fn model_load_warnings_go_to_stderr_grouped_with_a_count() {
    let d = tmp("load_warnings");
    let model_text = two_free_bodies();
    let model = d.join("two.osim");
    std::fs::write(&model, &model_text).expect("write");
    let labels: Vec<String> = ["a", "b"]
        .iter()
        .flat_map(|b| {
            ["rx", "ry", "rz", "tx", "ty", "tz"]
                .iter()
                .map(move |c| format!("{b}_{c}"))
        })
        .collect();
    let mut q = format!(
        "q\nversion=1\ninDegrees=no\nendheader\ntime\t{}\n",
        labels.join("\t")
    );
    for f in 0..8 {
        let row: Vec<String> = (0..labels.len())
            .map(|k| format!("{}", 0.01 * (f * (k + 1)) as f64))
            .collect();
        q.push_str(&format!("{}\t{}\n", 0.01 * f as f64, row.join("\t")));
    }
    let coords = d.join("q.mot");
    std::fs::write(&coords, q).expect("write");
    let expected = format!(
        "warning: {}:{}: WrapTorus 'ta', 'tb': WrapTorus is not applied by talus",
        s(&model),
        line_of(&model_text, "<WrapTorus name=\"ta\"")
    );
    let out_id = d.join("id.sto");
    for args in [
        vec![
            "id",
            "--model",
            s(&model),
            "--coordinates",
            s(&coords),
            "--out",
            s(&out_id),
        ],
        vec![
            "analyze",
            "--model",
            s(&model),
            "--coordinates",
            s(&coords),
            "--out",
            s(&d),
        ],
    ] {
        let (code, out, err) = talus(&args);
        assert_eq!(code, 0, "{}: {err}", args[0]);
        let lines: Vec<&str> = err.lines().filter(|l| l.contains("WrapTorus")).collect();
        assert_eq!(
            lines.len(),
            1,
            "{}: one line for both joints: {err}",
            args[0]
        );
        assert!(
            lines[0].starts_with(&expected) && lines[0].ends_with(" (x2)"),
            "{}: {}",
            args[0],
            lines[0]
        );
        assert!(
            !out.lines().any(|l| l.starts_with("warning")),
            "{}: stdout is for results: {out}",
            args[0]
        );
    }
}
