//! The ExternalLoads reader (`talus_osim::setup::ExternalLoads`): the shared files, its
//! validation rules (errors naming file, line and element), truncated files and random
//! corruptions of the shared file (proptest; `PROPTEST_CASES` sets the number of cases: every
//! result keeps the promises of `common/invariants.rs` or is an error naming the file and a
//! line inside it, and nothing panics).

#[path = "common/invariants.rs"]
mod invariants;

use std::cell::Cell;

use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, TestRunner};
use talus_osim::OsimError;
use talus_osim::setup::ExternalLoads;
use talus_testkit::corrupt::{TextEdit, apply_text, text_edit};

const WALK1: &str = "data/opensim/subject01_gait2354/subject01_walk1_grf.xml";

fn shared_text(test: &str) -> Option<(std::path::PathBuf, String)> {
    let p = talus_testkit::shared_or_skip(test, WALK1)?;
    let text = std::fs::read_to_string(&p).unwrap();
    Some((p, text))
}

#[test]
fn walk1_grf_xml() {
    let Some((p, _)) = shared_text("walk1_grf_xml") else {
        return;
    };
    let x = ExternalLoads::read(&p).unwrap();
    assert_eq!(x.name, "Ex2");
    assert_eq!(x.datafile.as_deref(), Some("subject01_walk1_grf.mot"));
    assert_eq!(x.external_loads_model_kinematics_file, None);
    assert_eq!(x.lowpass_cutoff_frequency_for_load_kinematics, None);
    assert_eq!(x.forces.len(), 2);
    let r = &x.forces[0];
    assert_eq!(r.name, "right");
    assert!(!r.is_disabled);
    assert_eq!(r.applied_to_body, "calcn_r");
    assert_eq!(r.force_expressed_in_body, "ground");
    assert_eq!(r.point_expressed_in_body, "ground");
    assert_eq!(r.force_identifier.as_deref(), Some("ground_force_v"));
    assert_eq!(r.point_identifier.as_deref(), Some("ground_force_p"));
    assert_eq!(r.torque_identifier.as_deref(), Some("ground_torque_"));
    assert_eq!(r.data_source_name.as_deref(), Some("Unassigned"));
    let l = &x.forces[1];
    assert_eq!(l.applied_to_body, "calcn_l");
    assert_eq!(l.force_identifier.as_deref(), Some("1_ground_force_v"));
    invariants::check_external_loads(&x).unwrap();
    // The data file named in the XML exists beside it (paths are relative to the XML), and
    // every identifier names three of its columns.
    let data = std::fs::read_to_string(p.parent().unwrap().join(x.datafile.unwrap())).unwrap();
    for f in &x.forces {
        let id = f.force_identifier.as_deref().unwrap();
        assert!(data.contains(&format!("{id}x")), "{id}x in grf.mot");
    }
}

#[test]
fn optional_fields_and_errors() {
    let xml = r#"<OpenSimDocument Version="40000"><ExternalLoads name="e">
<objects><ExternalForce name="f"><applied_to_body>calcn_r</applied_to_body>
<force_identifier>F</force_identifier><point_identifier></point_identifier></ExternalForce></objects>
<datafile>../grf.mot</datafile>
<external_loads_model_kinematics_file>ik.mot</external_loads_model_kinematics_file>
<lowpass_cutoff_frequency_for_load_kinematics>6</lowpass_cutoff_frequency_for_load_kinematics>
</ExternalLoads></OpenSimDocument>"#;
    let x = ExternalLoads::from_str(xml, "e.xml").unwrap();
    assert_eq!(x.datafile.as_deref(), Some("../grf.mot"));
    assert_eq!(
        x.external_loads_model_kinematics_file.as_deref(),
        Some("ik.mot")
    );
    assert_eq!(x.lowpass_cutoff_frequency_for_load_kinematics, Some(6.0));
    assert_eq!(x.forces[0].point_identifier, None);
    assert_eq!(x.forces[0].force_expressed_in_body, "ground");
    assert_eq!((x.line, x.forces[0].line), (1, 2));

    let bad = xml.replace(">6<", ">six<");
    let e = ExternalLoads::from_str(&bad, "e.xml").unwrap_err();
    assert_eq!(e.line, 6, "{e}");
    assert_eq!(e.element, "lowpass_cutoff_frequency_for_load_kinematics");
    assert!(e.to_string().starts_with("e.xml:6:"), "{e}");

    let e = ExternalLoads::from_str("<ExternalLoads>\n<objects>\n</ExternalLoads>", "m.xml")
        .unwrap_err();
    assert_eq!(e.line, 3, "{e}");
    let e = ExternalLoads::from_str(
        &xml.replace("<applied_to_body>calcn_r</applied_to_body>", ""),
        "n.xml",
    )
    .unwrap_err();
    assert!(e.to_string().contains("applied_to_body"), "{e}");
    assert_eq!(e.line, 2);

    let e = ExternalLoads::from_str(
        &xml.replace(
            "<applied_to_body>",
            "<isDisabled>maybe</isDisabled><applied_to_body>",
        ),
        "d.xml",
    )
    .unwrap_err();
    assert_eq!((e.line, e.element.as_str()), (2, "isDisabled"), "{e}");

    let e = ExternalLoads::from_str("<OpenSimDocument><Model/></OpenSimDocument>", "o.xml")
        .unwrap_err();
    assert!(
        e.to_string()
            .contains("no <ExternalLoads> element (found: Model)"),
        "{e}"
    );
}

const XML: &str = "<ExternalLoads name=\"e\">\n<objects>\n\
<ExternalForce name=\"r\">\n<applied_to_body>calcn_r</applied_to_body>\n<force_identifier>F</force_identifier>\n</ExternalForce>\n\
<ExternalForce name=\"l\">\n<applied_to_body>calcn_l</applied_to_body>\n<torque_identifier>T</torque_identifier>\n</ExternalForce>\n\
</objects>\n</ExternalLoads>\n";

fn xml_err(text: &str) -> OsimError {
    let e = ExternalLoads::from_str(text, "e.xml").unwrap_err();
    assert_eq!(e.path, "e.xml");
    e
}

/// (line, element) of an error.
fn site(e: &OsimError) -> (u32, &str) {
    (e.line, e.element.as_str())
}

#[test]
fn external_loads_base_is_valid() {
    let x = ExternalLoads::from_str(XML, "e.xml").unwrap();
    assert_eq!(x.forces.len(), 2);
    invariants::check_external_loads(&x).unwrap();
}

#[test]
fn external_loads_duplicated_names() {
    let e = xml_err(&XML.replace("name=\"l\"", "name=\"r\""));
    assert_eq!(site(&e), (7, "ExternalForce"));
    assert_eq!(
        e.to_string(),
        "e.xml:7:1: <ExternalForce>: ExternalForce 'r': the name of the ExternalForce at line 3 again"
    );
}

#[test]
fn external_loads_names_required() {
    let e = xml_err(&XML.replace(" name=\"l\"", ""));
    assert_eq!(site(&e), (7, "ExternalForce"));
    let e = xml_err(&XML.replace("calcn_l", " "));
    assert_eq!(site(&e), (7, "applied_to_body"));
    // An empty frame element names nothing (absent, it is ground).
    let e = xml_err(&XML.replace(
        "<force_identifier>F",
        "<force_expressed_in_body/>\n<force_identifier>F",
    ));
    assert_eq!(site(&e), (5, "force_expressed_in_body"));
    // An enabled force with no identifier applies nothing; disabled, it is kept.
    let none = XML.replace(
        "<torque_identifier>T</torque_identifier>",
        "<torque_identifier/>",
    );
    let e = xml_err(&none);
    assert_eq!(site(&e), (7, "force_identifier"));
    assert!(e.to_string().contains("applies nothing"), "{e}");
    let off = none.replace("<torque_identifier/>", "<isDisabled>true</isDisabled>");
    let x = ExternalLoads::from_str(&off, "e.xml").unwrap();
    assert!(x.forces[1].is_disabled);
}

/// Every ExternalLoads file of the shared data reads and keeps the promises.
#[test]
fn shared_files_are_valid() {
    let Some(root) = talus_testkit::shared_dir() else {
        return;
    };
    let mut stack = vec![root.join("data")];
    let mut n = 0;
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            let is_loads = p.extension().is_some_and(|e| e == "xml")
                && std::fs::read_to_string(&p)
                    .unwrap()
                    .contains("<ExternalLoads");
            if is_loads {
                let x = ExternalLoads::read(&p).unwrap_or_else(|e| panic!("{e}"));
                invariants::check_external_loads(&x)
                    .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
                n += 1;
            }
        }
    }
    assert!(n >= 1, "no shared ExternalLoads file found");
}

#[test]
fn truncated_file() {
    let Some((_, text)) = shared_text("truncated_file") else {
        return;
    };
    let mut cut = text.len() / 2;
    while !text.is_char_boundary(cut) {
        cut -= 1;
    }
    let half = &text[..cut];
    let e = ExternalLoads::from_str(half, "grf.xml").unwrap_err();
    assert_eq!(e.path, "grf.xml");
    // The error is where the document ended: the last line of the cut text, or the line after.
    let n = half.lines().count() as u32;
    assert!(e.line == n || e.line == n + 1, "{e} (text has {n} lines)");
    assert!(e.to_string().contains("truncated"), "{e}");
}

/// One edit of the file: one of the text corruptions shared with the readers' tests, or a
/// replaced element text.
#[derive(Debug, Clone)]
enum Edit {
    /// Cut, flipped byte, line duplicated, dropped or swapped, columns swapped, a field replaced
    /// (`talus_testkit::corrupt`).
    Text(TextEdit),
    /// Replace the text of one line's element (between its first `>` and the next `<`).
    Element(Index, &'static str),
}

fn edit() -> impl Strategy<Value = Edit> {
    let tokens = prop::sample::select(&["", " ", "NaN", "1e400", "true", "x", "Unassigned"][..]);
    prop_oneof![
        text_edit().prop_map(Edit::Text),
        (any::<Index>(), tokens).prop_map(|(l, t)| Edit::Element(l, t)),
    ]
}

fn apply(text: &str, edit: &Edit) -> String {
    if let Edit::Text(e) = edit {
        return apply_text(text, e);
    }
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let n = lines.len().max(1);
    match edit {
        Edit::Element(i, token) if !lines.is_empty() => {
            let l = &mut lines[i.index(n)];
            if let Some(open) = l.find('>')
                && let Some(close) = l[open..].find('<')
            {
                l.replace_range(open + 1..open + close, token);
            }
        }
        _ => {}
    }
    let mut out = lines.join("\n");
    out.push('\n');
    out
}

#[test]
fn corrupted_files() {
    let Some((_, text)) = shared_text("corrupted_files") else {
        return;
    };
    let config = Config {
        failure_persistence: None,
        ..Config::default()
    };
    let (read, refused) = (Cell::new(0), Cell::new(0));
    let result = TestRunner::new(config).run(&prop::collection::vec(edit(), 1..=4), |edits| {
        let t = edits.iter().fold(text.clone(), |t, e| apply(&t, e));
        let verdict = match ExternalLoads::from_str(&t, "c.xml") {
            Ok(x) => {
                read.set(read.get() + 1);
                invariants::check_external_loads(&x)
            }
            Err(e) => {
                refused.set(refused.get() + 1);
                invariants::check_error(&e, "c.xml", t.lines().count())
            }
        };
        verdict.map_err(TestCaseError::fail)
    });
    eprintln!(
        "ExternalLoads: {} corrupted files read, {} refused",
        read.get(),
        refused.get()
    );
    if let Err(e) = result {
        panic!("{e}");
    }
}

/// `ExternalLoads::to_xml` reads back as what it wrote: the shared walk1 file and one with a
/// disabled force, absent identifiers and names needing escapes (lines aside; an absent
/// cut-off is written as OpenSim's -1).
#[test]
fn to_xml_reads_back() {
    let mut cases = Vec::new();
    if let Some((p, _)) = shared_text("to_xml_reads_back") {
        cases.push(ExternalLoads::read(&p).unwrap());
    }
    let mut odd = ExternalLoads {
        name: "a<b&\"c\"".into(),
        datafile: Some("x & y.mot".into()),
        lowpass_cutoff_frequency_for_load_kinematics: Some(6.0),
        ..Default::default()
    };
    odd.forces.push(talus_osim::setup::ExternalForce {
        name: "f1".into(),
        is_disabled: true,
        applied_to_body: "calcn_r".into(),
        force_expressed_in_body: "ground".into(),
        point_expressed_in_body: "ground".into(),
        force_identifier: Some("calcn_r_force_v".into()),
        point_identifier: None,
        torque_identifier: Some("calcn_r_torque_".into()),
        data_source_name: None,
        line: 0,
    });
    cases.push(odd);
    for x in cases {
        let back = ExternalLoads::from_str(&x.to_xml(), "back.xml").unwrap();
        let clear = |mut e: ExternalLoads| {
            e.line = 0;
            for f in &mut e.forces {
                f.line = 0;
            }
            e.lowpass_cutoff_frequency_for_load_kinematics = Some(
                e.lowpass_cutoff_frequency_for_load_kinematics
                    .unwrap_or(-1.0),
            );
            e
        };
        assert_eq!(clear(back), clear(x));
    }
}
