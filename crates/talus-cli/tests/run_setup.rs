//! `talus run SETUP.xml` on OpenSim tool setups, like `opensim-cmd run-tool`:
//!
//! * for each tool talus runs (ScaleTool, InverseKinematicsTool, InverseDynamicsTool, AnalyzeTool
//!   with a MuscleAnalysis), `talus run X.xml` writes the same files, byte for byte, and the
//!   same standard output as `talus <tool> --setup X.xml` (the shared Tutorial 5 setups, copied
//!   with their inputs made absolute and their outputs put beside the copy; the OpenSim 3 and 4
//!   layouts and a tool element as the root);
//! * another tool, an AnalyzeTool without a MuscleAnalysis that is on, or a file that is not a
//!   setup is exit 1 naming the file, the line and the tool, listing what talus runs, with
//!   nothing written.

mod common;
use common::talus;
use std::path::{Path, PathBuf};

const CASE: &str = "data/opensim/subject01_gait2354";

fn s(p: &Path) -> &str {
    p.to_str().expect("UTF-8 path")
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

/// Path properties read by the tools (made absolute) and written by them (put in the copy's
/// folder).
const INPUTS: [&str; 6] = [
    "model_file",
    "marker_file",
    "coordinates_file",
    "coordinate_file",
    "external_loads_file",
    "marker_set_file",
];
const OUTPUTS: [&str; 4] = [
    "output_motion_file",
    "output_model_file",
    "output_scale_file",
    "output_gen_force_file",
];

/// `text` of a setup from `folder` with every input path absolute, every output a bare file
/// name and `results_directory` the setup's own folder, so that a copy anywhere reads the
/// same inputs and writes beside itself.
fn relocate(text: &str, folder: &Path) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(open) = rest.find('<') {
        out.push_str(&rest[..open]);
        rest = &rest[open..];
        let tag_end = rest.find('>').expect("closed tag");
        let tag = &rest[1..tag_end];
        let close = format!("</{tag}>");
        let is_input = INPUTS.contains(&tag);
        let is_output = OUTPUTS.contains(&tag) || tag == "results_directory";
        match rest.find(&close) {
            Some(end) if is_input || is_output => {
                let value = rest[tag_end + 1..end].trim();
                let new = if value.is_empty() || value == "Unassigned" {
                    value.to_string()
                } else if tag == "results_directory" {
                    ".".to_string()
                } else if is_output {
                    Path::new(value)
                        .file_name()
                        .expect("a file name")
                        .to_string_lossy()
                        .into_owned()
                } else {
                    s(&folder.join(value)).to_string()
                };
                out.push_str(&format!("<{tag}>{new}{close}"));
                rest = &rest[end + close.len()..];
            }
            _ => {
                out.push_str(&rest[..=tag_end]);
                rest = &rest[tag_end + 1..];
            }
        }
    }
    out.push_str(rest);
    out
}

/// Runs `talus run` on a copy of `text` in `<d>/run` and `talus <tool> --setup` on a copy in
/// `<d>/tool`, and checks that both write the same files with the same bytes and print the
/// same standard output.
fn same_as_tool(d: &Path, tool: &str, text: &str, at_least: usize) {
    let copy = |sub: &str| -> PathBuf {
        let dir = d.join(sub);
        std::fs::create_dir_all(&dir).expect("folder");
        let p = dir.join("setup.xml");
        std::fs::write(&p, text).expect("write setup");
        p
    };
    let (by_run, by_tool) = (copy("run"), copy("tool"));
    let (code, out_run, err) = talus(&["run", s(&by_run)]);
    assert_eq!(code, 0, "{tool}: talus run: {err}");
    let (code, out_tool, err) = talus(&[tool, "--setup", s(&by_tool)]);
    assert_eq!(code, 0, "{tool}: talus {tool} --setup: {err}");
    let (a, b) = (d.join("run"), d.join("tool"));
    assert_eq!(
        normalise(&out_run, &a),
        normalise(&out_tool, &b),
        "{tool}: the same standard output"
    );
    let files = names(&a);
    assert!(
        files.len() > at_least,
        "{tool}: the setup and at least {at_least} outputs: {files:?}"
    );
    assert_eq!(files, names(&b), "{tool}: the same files");
    for f in &files {
        let x = std::fs::read(a.join(f)).expect("output");
        let y = std::fs::read(b.join(f)).expect("output");
        assert!(
            x == y,
            "{tool}: {f} differs between talus run and talus {tool}"
        );
    }
}

/// Standard output with the run's folder as `{DIR}` and timings (`8.8 ms`) as `{T} ms`.
fn normalise(text: &str, dir: &Path) -> String {
    let text = text.replace(s(dir), "{DIR}");
    let words: Vec<&str> = text.split(' ').collect();
    let mut out = Vec::with_capacity(words.len());
    for (k, w) in words.iter().enumerate() {
        let timing =
            w.parse::<f64>().is_ok() && words.get(k + 1).is_some_and(|u| u.starts_with("ms"));
        out.push(if timing { "{T}" } else { w });
    }
    out.join(" ")
}

#[test]
fn run_writes_what_the_tool_command_writes() {
    let Some(case) = talus_testkit::shared_or_skip("run_setup", CASE) else {
        return;
    };
    let read = |f: &str| std::fs::read_to_string(case.join(f)).expect("shared setup");
    let d = common::temp_dir("run_setup", "same");

    // InverseKinematicsTool, OpenSim 3 layout (Version 30000).
    let ik = relocate(&read("subject01_Setup_IK.xml"), &case);
    assert!(
        ik.contains("<output_motion_file>subject01_walk1_ik.mot<"),
        "{ik}"
    );
    same_as_tool(&d.join("ik"), "ik", &ik, 3);

    // InverseDynamicsTool, OpenSim 2 layout (Version 20302), then as the root element.
    let id = relocate(&read("subject01_Setup_InverseDynamics.xml"), &case);
    same_as_tool(&d.join("id"), "id", &id, 1);
    let start = id.find("<InverseDynamicsTool").expect("tool");
    let end = id.find("</OpenSimDocument>").expect("document end");
    let bare = format!("<?xml version=\"1.0\"?>\n{}", &id[start..end]);
    same_as_tool(&d.join("id_root"), "id", &bare, 1);

    // ScaleTool: scaled model, scale set, static pose, its marker errors, placed model.
    let scale = relocate(&read("gait2354_Setup_Scale.xml"), &case);
    same_as_tool(&d.join("scale"), "scale", &scale, 5);

    // AnalyzeTool with a MuscleAnalysis, OpenSim 4 layout, on the reference IK motion.
    let reference = case.join("../reference/subject01_gait2354");
    let analyze = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<OpenSimDocument Version=\"40600\">\n\
         <AnalyzeTool name=\"walk1\">\n<model_file>{}</model_file>\n\
         <results_directory>.</results_directory>\n<initial_time>0.5</initial_time>\n\
         <final_time>1.5</final_time>\n<AnalysisSet name=\"Analyses\"><objects>\n\
         <MuscleAnalysis name=\"MuscleAnalysis\"><on>true</on></MuscleAnalysis>\n\
         </objects><groups /></AnalysisSet>\n<coordinates_file>{}</coordinates_file>\n\
         <lowpass_cutoff_frequency_for_coordinates>6</lowpass_cutoff_frequency_for_coordinates>\n\
         </AnalyzeTool>\n</OpenSimDocument>\n",
        s(&reference.join("subject01_simbody.osim")),
        s(&reference.join("subject01_walk1_ik.mot"))
    );
    same_as_tool(&d.join("analyze"), "analyze", &analyze, 4);
}

/// A setup of `tool` holding `body`, OpenSim 4 layout.
fn setup_of(tool: &str, body: &str) -> String {
    format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<OpenSimDocument Version=\"40000\">\n\t<{tool} name=\"subject01\">\n{body}\t</{tool}>\n</OpenSimDocument>\n"
    )
}

#[test]
fn run_refuses_what_talus_does_not_run_and_lists_what_it_does() {
    let d = common::temp_dir("run_setup", "refuse");
    let analyses = |a: &str| {
        format!(
            "\t\t<model_file>m.osim</model_file>\n\t\t<AnalysisSet name=\"Analyses\">\n\t\t\t<objects>\n{a}\t\t\t</objects>\n\t\t</AnalysisSet>\n"
        )
    };
    let cases: Vec<(&str, String, &str, u32)> = vec![
        (
            "cmc",
            setup_of("CMCTool", "\t\t<model_file>m.osim</model_file>\n"),
            "CMCTool is not a tool talus runs",
            3,
        ),
        (
            "forward",
            setup_of("ForwardTool", ""),
            "ForwardTool is not a tool talus runs",
            3,
        ),
        (
            "static_optimization",
            setup_of(
                "AnalyzeTool",
                &analyses("\t\t\t\t<StaticOptimization name=\"SO\">\n\t\t\t\t</StaticOptimization>\n"),
            ),
            "AnalyzeTool 'subject01' runs StaticOptimization 'SO' (line 7), no MuscleAnalysis",
            3,
        ),
        (
            "muscle_analysis_off",
            setup_of(
                "AnalyzeTool",
                &analyses("\t\t\t\t<MuscleAnalysis name=\"MA\"><on>false</on></MuscleAnalysis>\n"),
            ),
            "AnalyzeTool 'subject01' runs no analysis that is on, no MuscleAnalysis",
            3,
        ),
        (
            "model",
            "<?xml version=\"1.0\"?>\n<OpenSimDocument Version=\"40000\">\n<Model name=\"m\"/>\n</OpenSimDocument>\n".into(),
            "Model is not a tool talus runs",
            3,
        ),
    ];
    for (name, text, expect, line) in &cases {
        let p = d.join(format!("{name}.xml"));
        std::fs::write(&p, text).expect("write");
        let (code, out, err) = talus(&["run", s(&p)]);
        assert_eq!(code, 1, "{name}: {err}");
        assert!(out.is_empty(), "{name}: {out}");
        assert!(
            err.contains(&format!("{}:{line}: ", s(&p))) && err.contains(expect),
            "{name}: names file, line and tool: {err}"
        );
        for tool in [
            "ScaleTool (talus scale)",
            "InverseKinematicsTool (talus ik)",
            "InverseDynamicsTool (talus id)",
            "AnalyzeTool with a MuscleAnalysis (talus analyze)",
        ] {
            assert!(err.contains(tool), "{name}: lists {tool}: {err}");
        }
    }
    // Not a setup: an empty document, text that is not XML, a missing file.
    std::fs::write(d.join("empty.xml"), "<OpenSimDocument Version=\"40000\"/>").expect("write");
    std::fs::write(d.join("text.xml"), "time\tq\n0\t1\n").expect("write");
    for (name, expect) in [
        ("empty.xml", "no tool element in <OpenSimDocument>"),
        ("text.xml", "text.xml:1:1"),
        ("missing.xml", "missing.xml: cannot read file"),
    ] {
        let (code, _, err) = talus(&["run", s(&d.join(name))]);
        assert_eq!(code, 1, "{name}: {err}");
        assert!(err.contains(expect), "{name}: {err}");
    }
    let mut written = names(&d);
    written.retain(|n| !n.ends_with(".xml"));
    assert!(written.is_empty(), "nothing written: {written:?}");
    // A usage error (no setup) is exit 2.
    let (code, _, err) = talus(&["run"]);
    assert_eq!(code, 2, "{err}");
}
