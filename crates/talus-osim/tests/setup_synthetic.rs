//! `talus_osim::setup` on small hand-written setups: OpenSim's rules (absent, empty and
//! `Unassigned`; defaults of set entries; booleans; `<IKTaskSet file=...>`) and broken files,
//! each error naming file, line and element (lines found by a plain text search, independent
//! of the parser).

use talus_osim::OsimError;
use talus_osim::setup::{
    AnalysisKind, AnalyzeSetup, CoordinateTaskValue, IdSetup, IkSetup, IkTaskSet, MarkerSetFile,
    ScaleSetup, ScaleStep,
};

const PATH: &str = "/lab/subject/setup.xml";

/// 1-based line of the first occurrence of `needle`.
fn line_of(text: &str, needle: &str) -> u32 {
    let off = text
        .find(needle)
        .unwrap_or_else(|| panic!("'{needle}' not in text"));
    1 + text[..off].matches('\n').count() as u32
}

fn doc(body: &str) -> String {
    format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<OpenSimDocument Version=\"40000\">\n{body}\n</OpenSimDocument>\n"
    )
}

/// The error is at the line of `needle`, on element `element`, and says `says`.
fn at(e: &OsimError, text: &str, needle: &str, element: &str, says: &str) {
    assert_eq!(e.path, PATH, "{e}");
    assert_eq!(e.line, line_of(text, needle), "{e}");
    assert_eq!(e.element, element, "{e}");
    assert!(e.message.contains(says), "{e}");
    let shown = e.to_string();
    assert!(
        shown.starts_with(&format!("{PATH}:{}:", e.line)),
        "file:line first: {shown}"
    );
}

const IK: &str = r#"<InverseKinematicsTool name="walk">
<model_file> model.osim </model_file>
<marker_file>walk.trc</marker_file>
<coordinate_file>Unassigned</coordinate_file>
<results_directory></results_directory>
<output_motion_file/>
<time_range> 0.5 1.5</time_range>
<report_errors>FALSE</report_errors>
<report_marker_locations>1</report_marker_locations>
<accuracy>1e-005</accuracy>
<IKTaskSet name="tasks"><objects>
<IKMarkerTask name="A"><apply>true</apply><weight>10</weight></IKMarkerTask>
<IKMarkerTask name="B"/>
<IKMarkerTask name="C"><apply>0</apply><weight>2</weight></IKMarkerTask>
<IKCoordinateTask name="knee"><weight>5</weight><value_type>manual_value</value_type><value>0.25</value></IKCoordinateTask>
<IKCoordinateTask name="hip"><value_type>from_file</value_type></IKCoordinateTask>
<IKCoordinateTask name="ankle"/>
</objects><groups/></IKTaskSet>
</InverseKinematicsTool>"#;

#[test]
fn ik_setup_follows_opensims_rules() {
    let text = doc(IK);
    let s = IkSetup::from_str(&text, PATH).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.name, "walk");
    assert_eq!(s.line, line_of(&text, "<InverseKinematicsTool"));
    let model = s.model_file.as_ref().unwrap();
    assert_eq!(model.value, "model.osim", "trimmed, as written");
    assert_eq!(model.line, line_of(&text, "<model_file>"));
    assert_eq!(s.marker_file.as_ref().unwrap().value, "walk.trc");
    assert!(s.coordinate_file.is_none(), "Unassigned is absent");
    assert!(s.results_directory.is_none(), "empty is absent");
    assert!(s.output_motion_file.is_none(), "an empty element is absent");
    assert!(s.constraint_weight.is_none(), "absent");
    assert_eq!(s.time_range.as_ref().unwrap().value, (0.5, 1.5));
    assert!(!s.report_errors.as_ref().unwrap().value, "FALSE");
    assert!(s.report_marker_locations.as_ref().unwrap().value, "1");
    assert_eq!(s.accuracy.as_ref().unwrap().value, 1e-5);
    let t = s.tasks.as_ref().unwrap();
    assert_eq!(t.name, "tasks");
    assert!(t.file.is_none());
    let m: Vec<(&str, bool, f64)> = t
        .markers
        .iter()
        .map(|m| (m.name.as_str(), m.apply, m.weight))
        .collect();
    // OpenSim's IKTask defaults: apply true, weight 0 (checked with OpenSim 4.6's Python
    // package: IKMarkerTask().getWeight() == 0).
    assert_eq!(m, [("A", true, 10.0), ("B", true, 0.0), ("C", false, 2.0)]);
    assert_eq!(
        t.markers[1].line,
        line_of(&text, "<IKMarkerTask name=\"B\"")
    );
    let c: Vec<(&str, f64, CoordinateTaskValue)> = t
        .coordinates
        .iter()
        .map(|c| (c.name.as_str(), c.weight, c.value))
        .collect();
    assert_eq!(
        c,
        [
            ("knee", 5.0, CoordinateTaskValue::ManualValue(0.25)),
            ("hip", 0.0, CoordinateTaskValue::FromFile),
            ("ankle", 0.0, CoordinateTaskValue::DefaultValue),
        ]
    );
}

#[test]
fn ik_setup_errors_name_file_line_and_element() {
    let cases: [(&str, &str, &str, &str, &str); 7] = [
        (
            "<accuracy>1e-005</accuracy>",
            "<accuracy>tight</accuracy>",
            "<accuracy>",
            "accuracy",
            "expected a number, found 'tight'",
        ),
        (
            "<time_range> 0.5 1.5</time_range>",
            "<time_range> 0.5 </time_range>",
            "<time_range>",
            "time_range",
            "expected 2 numbers, found 1",
        ),
        (
            "<report_errors>FALSE</report_errors>",
            "<report_errors>yes</report_errors>",
            "<report_errors>",
            "report_errors",
            "expected true or false, found 'yes'",
        ),
        (
            "<IKMarkerTask name=\"B\"/>",
            "<IKMarkerTask name=\"B\"><weight>1,5</weight></IKMarkerTask>",
            "<weight>1,5",
            "weight",
            "'1,5'",
        ),
        (
            "<IKMarkerTask name=\"B\"/>",
            "<IKMarkerTask/>",
            "<IKMarkerTask/>",
            "IKMarkerTask",
            "has no name",
        ),
        (
            "<IKMarkerTask name=\"B\"/>",
            "<IKMarkerTasks name=\"B\"/>",
            "<IKMarkerTasks",
            "IKMarkerTasks",
            "unknown IK task type <IKMarkerTasks>",
        ),
        (
            "<value_type>from_file</value_type>",
            "<value_type>from_trial</value_type>",
            "<value_type>from_trial",
            "value_type",
            "'from_trial', expected default_value, manual_value or from_file",
        ),
    ];
    for (from, to, needle, element, says) in cases {
        let text = doc(&IK.replacen(from, to, 1));
        let e = IkSetup::from_str(&text, PATH).expect_err(to);
        at(&e, &text, needle, element, says);
    }
}

#[test]
fn a_document_without_the_tool_lists_what_it_holds() {
    let text = doc("<InverseDynamicsTool name=\"x\"/>\n<MarkerSet/>");
    let e = AnalyzeSetup::from_str(&text, PATH).expect_err("no AnalyzeTool");
    at(
        &e,
        &text,
        "<OpenSimDocument",
        "OpenSimDocument",
        "no <AnalyzeTool> element (found: InverseDynamicsTool, MarkerSet)",
    );
    // The tool as the root element is accepted.
    let s = IdSetup::from_str("<InverseDynamicsTool name=\"bare\"/>", PATH).unwrap();
    assert_eq!(s.name, "bare");
    // Malformed XML: line and column of the fault.
    let text = doc("<InverseDynamicsTool>\n<model_file>m.osim</model_fil>\n</InverseDynamicsTool>");
    let e = IdSetup::from_str(&text, PATH).expect_err("malformed");
    assert_eq!(e.line, line_of(&text, "</model_fil>"), "{e}");
}

#[test]
fn id_setup_reads_every_property() {
    let text = doc(r#"<InverseDynamicsTool name="walk">
<results_directory>out</results_directory>
<model_file>m.osim</model_file>
<time_range>0 2.5</time_range>
<forces_to_exclude> Muscles  Ligaments </forces_to_exclude>
<external_loads_file> grf.xml </external_loads_file>
<coordinates_file>ik.mot</coordinates_file>
<lowpass_cutoff_frequency_for_coordinates> 6.00000000 </lowpass_cutoff_frequency_for_coordinates>
<output_gen_force_file>id.sto</output_gen_force_file>
<joints_to_report_body_forces/>
</InverseDynamicsTool>"#);
    let s = IdSetup::from_str(&text, PATH).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.results_directory.as_ref().unwrap().value, "out");
    assert_eq!(s.coordinates_file.as_ref().unwrap().value, "ik.mot");
    assert_eq!(s.external_loads_file.as_ref().unwrap().value, "grf.xml");
    let lp = s.lowpass_cutoff_frequency_for_coordinates.as_ref().unwrap();
    assert_eq!(lp.value, 6.0);
    assert_eq!(lp.line, line_of(&text, "<lowpass"));
    assert_eq!(s.time_range.as_ref().unwrap().value, (0.0, 2.5));
    assert_eq!(
        s.forces_to_exclude.as_ref().unwrap().value,
        ["Muscles", "Ligaments"]
    );
    assert_eq!(s.output_gen_force_file.as_ref().unwrap().value, "id.sto");
    assert!(s.joints_to_report_body_forces.is_none());
    assert!(s.output_body_forces_file.is_none());
    let bad = text.replace("> 6.00000000 <", ">6 Hz<");
    let e = IdSetup::from_str(&bad, PATH).expect_err("6 Hz");
    at(
        &e,
        &bad,
        "<lowpass",
        "lowpass_cutoff_frequency_for_coordinates",
        "'Hz'",
    );
}

const SCALE: &str = r#"<ScaleTool name="s01">
<mass>72.6</mass>
<notes>Unassigned</notes>
<GenericModelMaker>
<model_file>generic.osim</model_file>
<marker_set_file>markers.xml</marker_set_file>
</GenericModelMaker>
<ModelScaler>
<scaling_order> measurements manualScale</scaling_order>
<MeasurementSet><objects>
<Measurement name="thigh"><apply>true</apply>
<MarkerPairSet><objects><MarkerPair><markers> ASIS KNEE </markers></MarkerPair></objects></MarkerPairSet>
<BodyScaleSet><objects><BodyScale name="femur_r"><axes> X z </axes></BodyScale></objects></BodyScaleSet>
</Measurement>
</objects></MeasurementSet>
<ScaleSet><objects><Scale><scales> 2 2 2</scales><segment>block</segment><apply>false</apply></Scale><Scale><segment>toes</segment></Scale></objects></ScaleSet>
<marker_file>static.trc</marker_file>
<time_range> 1 2</time_range>
</ModelScaler>
<MarkerPlacer>
<apply>true</apply>
<IKTaskSet><objects><IKMarkerTask name="ASIS"><weight>10</weight></IKMarkerTask></objects></IKTaskSet>
<marker_file>static.trc</marker_file>
<max_marker_movement>-1</max_marker_movement>
</MarkerPlacer>
</ScaleTool>"#;

#[test]
fn scale_setup_reads_its_three_parts() {
    let text = doc(SCALE);
    let s = ScaleSetup::from_str(&text, PATH).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.name, "s01");
    assert_eq!(s.mass.as_ref().unwrap().value, 72.6);
    assert!(s.notes.is_none());
    assert!(s.height.is_none());
    assert_eq!(s.generic_model_maker.model_file.value, "generic.osim");
    let ms = s.model_scaler.as_ref().unwrap();
    assert!(
        ms.apply.is_none(),
        "absent: OpenSim's default (true) applies"
    );
    assert_eq!(
        ms.scaling_order.value,
        [ScaleStep::Measurements, ScaleStep::ManualScale]
    );
    let m = &ms.measurements[0];
    assert_eq!(m.name, "thigh");
    assert_eq!(m.marker_pairs[0].markers, ["ASIS", "KNEE"]);
    assert_eq!(m.marker_pairs[0].line, line_of(&text, "<MarkerPair>"));
    assert_eq!(m.body_scales[0].body, "femur_r");
    assert_eq!(m.body_scales[0].axes, [true, false, true]);
    assert_eq!(m.line, line_of(&text, "<Measurement name"));
    let sc: Vec<(&str, [f64; 3], bool)> = ms
        .scales
        .iter()
        .map(|s| (s.segment.as_str(), s.scales, s.apply))
        .collect();
    assert_eq!(
        sc,
        [("block", [2.0; 3], false), ("toes", [1.0; 3], true)],
        "Scale defaults: 1 1 1, applied"
    );
    assert_eq!(ms.time_range.as_ref().unwrap().value, (1.0, 2.0));
    let mp = s.marker_placer.as_ref().unwrap();
    assert!(mp.apply.as_ref().unwrap().value);
    assert_eq!(mp.tasks.as_ref().unwrap().markers[0].weight, 10.0);
    assert_eq!(mp.max_marker_movement.as_ref().unwrap().value, -1.0);
    assert!(mp.output_model_file.is_none());
}

#[test]
fn scale_setup_errors_name_file_line_and_element() {
    let cases: [(&str, &str, &str, &str, &str); 6] = [
        (
            "<GenericModelMaker>\n<model_file>generic.osim</model_file>\n<marker_set_file>markers.xml</marker_set_file>\n</GenericModelMaker>",
            "",
            "<ScaleTool",
            "ScaleTool",
            "missing required element <GenericModelMaker>",
        ),
        (
            "<model_file>generic.osim</model_file>",
            "<model_file>Unassigned</model_file>",
            "<GenericModelMaker>",
            "GenericModelMaker",
            "missing required element <model_file>",
        ),
        (
            "<scaling_order> measurements manualScale</scaling_order>",
            "<scaling_order> measurements manual</scaling_order>",
            "<scaling_order>",
            "scaling_order",
            "unrecognized 'manual'",
        ),
        (
            "<markers> ASIS KNEE </markers>",
            "<markers> ASIS KNEE ANKLE </markers>",
            "<MarkerPair>",
            "MarkerPair",
            "Measurement 'thigh': <markers> must name two markers, found 3",
        ),
        (
            "<axes> X z </axes>",
            "<axes> X w </axes>",
            "<BodyScale ",
            "BodyScale",
            "axis 'w' is not X, Y or Z",
        ),
        (
            "<scales> 2 2 2</scales>",
            "<scales> 2 2</scales>",
            "<scales>",
            "scales",
            "expected 3 numbers, found 2",
        ),
    ];
    for (from, to, needle, element, says) in cases {
        let text = doc(&SCALE.replacen(from, to, 1));
        let e = ScaleSetup::from_str(&text, PATH).expect_err(to);
        at(&e, &text, needle, element, says);
    }
}

#[test]
fn analyze_setup_keeps_every_analysis() {
    let text = doc(r#"<AnalyzeTool name="walk">
<model_file>m.osim</model_file>
<coordinates_file>ik.mot</coordinates_file>
<initial_time>0.5</initial_time>
<final_time>1.5</final_time>
<lowpass_cutoff_frequency_for_coordinates>6</lowpass_cutoff_frequency_for_coordinates>
<AnalysisSet name="Analyses"><objects>
<MuscleAnalysis name="ma"><muscle_list>soleus_r gaslat_r</muscle_list><compute_moments>false</compute_moments></MuscleAnalysis>
<PointKinematics name="pk"><on>false</on><body_name>calcn_r</body_name></PointKinematics>
<InverseDynamics name="id"><start_time>1</start_time><end_time>2</end_time></InverseDynamics>
</objects></AnalysisSet>
</AnalyzeTool>"#);
    let s = AnalyzeSetup::from_str(&text, PATH).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.initial_time.as_ref().unwrap().value, 0.5);
    assert_eq!(s.final_time.as_ref().unwrap().value, 1.5);
    let kinds: Vec<&str> = s.analyses.iter().map(|a| a.kind.element_name()).collect();
    assert_eq!(
        kinds,
        ["MuscleAnalysis", "PointKinematics", "InverseDynamics"]
    );
    let AnalysisKind::MuscleAnalysis(ma) = &s.analyses[0].kind else {
        panic!("MuscleAnalysis")
    };
    assert_eq!(ma.muscle_list, ["soleus_r", "gaslat_r"]);
    assert_eq!(ma.moment_arm_coordinate_list, ["all"], "OpenSim's default");
    assert!(!ma.compute_moments);
    let ma_entry = &s.analyses[0];
    assert!(ma_entry.on && ma_entry.in_degrees);
    assert_eq!(
        (ma_entry.start_time, ma_entry.end_time),
        (f64::NEG_INFINITY, f64::INFINITY)
    );
    assert_eq!(
        s.analyses[1].kind,
        AnalysisKind::Unsupported("PointKinematics".into())
    );
    assert!(!s.analyses[1].on);
    assert_eq!(s.analyses[1].line, line_of(&text, "<PointKinematics"));
    assert_eq!(
        (s.analyses[2].start_time, s.analyses[2].end_time),
        (1.0, 2.0)
    );
    let bad = text.replace("<on>false</on>", "<on>off</on>");
    let e = AnalyzeSetup::from_str(&bad, PATH).expect_err("on = off");
    at(
        &e,
        &bad,
        "<on>off",
        "on",
        "expected true or false, found 'off'",
    );
    let bad = text.replace("<initial_time>0.5<", "<initial_time>half<");
    let e = AnalyzeSetup::from_str(&bad, PATH).expect_err("half");
    at(&e, &bad, "<initial_time>", "initial_time", "'half'");
}

#[test]
fn marker_set_reads_both_layouts() {
    let text = doc(r#"<MarkerSet name="lab"><objects>
<Marker name="ASIS"><body> pelvis </body><location>0.1 0.2 0.3</location><fixed>true</fixed></Marker>
<Marker name="HEEL"><socket_parent_frame>/bodyset/calcn_r</socket_parent_frame></Marker>
<Marker name="LOST"><location>0 0 0</location></Marker>
</objects></MarkerSet>"#);
    let bad = MarkerSetFile::from_str(&text, PATH).expect_err("LOST has no body");
    at(
        &bad,
        &text,
        "<Marker name=\"LOST\"",
        "Marker",
        "marker 'LOST' names no body",
    );
    let text = text.replace(
        "<Marker name=\"LOST\"><location>0 0 0</location></Marker>\n",
        "",
    );
    let s = MarkerSetFile::from_str(&text, PATH).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.name, "lab");
    let m: Vec<(&str, &str, [f64; 3], bool)> = s
        .markers
        .iter()
        .map(|m| (m.name.as_str(), m.body.as_str(), m.location, m.fixed))
        .collect();
    assert_eq!(
        m,
        [
            ("ASIS", "pelvis", [0.1, 0.2, 0.3], true),
            ("HEEL", "calcn_r", [0.0; 3], false)
        ]
    );
    assert_eq!(s.markers[1].line, line_of(&text, "<Marker name=\"HEEL\""));
}

/// A fresh temp folder for one test.
fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("talus_setup_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp folder");
    d
}

#[test]
fn task_set_by_file_reads_that_file() {
    let d = tmp("task_file");
    std::fs::create_dir_all(d.join("tasks")).unwrap();
    let tasks = doc(r#"<IKTaskSet name="shared_tasks"><objects>
<IKMarkerTask name="A"><weight>3</weight></IKMarkerTask>
<IKCoordinateTask name="knee"><weight>1</weight></IKCoordinateTask>
</objects></IKTaskSet>"#);
    std::fs::write(d.join("tasks/ik_tasks.xml"), &tasks).unwrap();
    let setup = doc(r#"<InverseKinematicsTool name="walk">
<IKTaskSet file="tasks/ik_tasks.xml"/>
</InverseKinematicsTool>"#);
    let sp = d.join("setup.xml");
    std::fs::write(&sp, &setup).unwrap();
    let s = IkSetup::read(&sp).unwrap_or_else(|e| panic!("{e}"));
    let t = s.tasks.as_ref().unwrap();
    assert_eq!(
        t.file.as_deref(),
        Some(d.join("tasks/ik_tasks.xml").as_path())
    );
    assert_eq!(t.name, "shared_tasks");
    assert_eq!(t.markers[0].weight, 3.0);
    assert_eq!(t.coordinates[0].name, "knee");
    assert_eq!(
        t.line,
        line_of(&tasks, "<IKTaskSet"),
        "line in the task file"
    );
    // The standalone file reads the same.
    let alone = IkTaskSet::read(d.join("tasks/ik_tasks.xml")).unwrap();
    assert_eq!(alone.markers, t.markers);
    // A fault in the task file names both files and lines.
    let broken = tasks.replace("<weight>3</weight>", "<weight>three</weight>");
    std::fs::write(d.join("tasks/ik_tasks.xml"), &broken).unwrap();
    let e = IkSetup::read(&sp).expect_err("broken task file");
    assert_eq!(e.line, line_of(&setup, "<IKTaskSet"), "{e}");
    assert_eq!(e.element, "IKTaskSet");
    let inner = format!(
        "{}:{}:",
        d.join("tasks/ik_tasks.xml").display(),
        line_of(&broken, "<weight>three")
    );
    assert!(e.message.contains(&inner), "{e}");
    // A file naming itself stops with a message instead of recursing.
    std::fs::write(
        d.join("tasks/ik_tasks.xml"),
        doc(r#"<IKTaskSet file="ik_tasks.xml"/>"#),
    )
    .unwrap();
    let e = IkSetup::read(&sp).expect_err("a loop");
    assert!(e.to_string().contains("nested more than 8 deep"), "{e}");
    // A missing task file.
    std::fs::remove_file(d.join("tasks/ik_tasks.xml")).unwrap();
    let e = IkSetup::read(&sp).expect_err("missing task file");
    assert!(
        e.message.contains("ik_tasks.xml") && e.message.contains("cannot read file"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&d);
}
