//! `talus_osim::setup` on every OpenSim setup of the shared data, against what OpenSim 4.6
//! reads from the same files (`tests/fixtures/setup_opensim.json`, made by
//! `tools/opensim_read_setups.py`: OpenSim's own tool objects constructed from each file, after
//! its defaults and 3.x updaters). An absent talus value is compared with OpenSim's default.
//! Lines are checked against a plain text search of the file.

use std::path::Path;

use serde_json::Value;
use talus_osim::setup::{
    AnalysisKind, AnalyzeSetup, CoordinateTaskValue, IdSetup, IkSetup, IkTaskSet, Located,
    MarkerSetFile, ScaleSetup, ScaleStep,
};

fn fixture() -> Value {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/setup_opensim.json");
    serde_json::from_str(&std::fs::read_to_string(p).expect("fixture")).expect("JSON")
}

/// A JSON number, or the strings `inf` / `-inf`.
fn num(v: &Value) -> f64 {
    match v {
        Value::String(s) if s == "inf" => f64::INFINITY,
        Value::String(s) if s == "-inf" => f64::NEG_INFINITY,
        _ => v.as_f64().unwrap_or_else(|| panic!("not a number: {v}")),
    }
}

/// Both sides parse the same decimal text, so they are equal; 2 ulp allow for serde_json's
/// default float parser, which is not always correctly rounded.
fn same(what: &str, ours: f64, theirs: f64) {
    assert!(
        ours == theirs || (ours - theirs).abs() <= 2.0 * f64::EPSILON * theirs.abs(),
        "{what}: talus {ours}, OpenSim {theirs}"
    );
}

/// OpenSim's string property: empty and `Unassigned` are what talus reads as absent.
fn text(v: &Value) -> Option<String> {
    let s = v.as_str().expect("string");
    (!s.is_empty() && s != "Unassigned").then(|| s.to_string())
}

fn value<T: Clone>(v: &Option<Located<T>>) -> Option<T> {
    v.as_ref().map(|l| l.value.clone())
}

fn strings(v: &Value) -> Vec<String> {
    v.as_array()
        .expect("list")
        .iter()
        .map(|s| s.as_str().expect("string").to_string())
        .collect()
}

/// 1-based line of the first occurrence of `needle` in `file` at or after line `from`.
fn line_of(file: &Path, needle: &str, from: u32) -> u32 {
    let text = std::fs::read_to_string(file).expect("setup");
    let start: usize = text
        .split_inclusive('\n')
        .take(from.saturating_sub(1) as usize)
        .map(str::len)
        .sum();
    let off = start
        + text[start..]
            .find(needle)
            .unwrap_or_else(|| panic!("'{needle}' not in {}", file.display()));
    1 + text[..off].matches('\n').count() as u32
}

fn check_tasks(what: &str, ours: &Option<IkTaskSet>, theirs: &Value) {
    let theirs = theirs.as_array().expect("tasks");
    let set = ours.clone().unwrap_or_default();
    assert_eq!(
        set.markers.len() + set.coordinates.len(),
        theirs.len(),
        "{what}: task count"
    );
    let (mut m, mut c) = (set.markers.iter(), set.coordinates.iter());
    for t in theirs {
        let name = t["name"].as_str().expect("name");
        if t["type"] == "IKMarkerTask" {
            let mine = m.next().expect("a marker task");
            assert_eq!(mine.name, name, "{what}");
            assert_eq!(
                mine.apply,
                t["apply"].as_bool().expect("apply"),
                "{what} {name}"
            );
            same(
                &format!("{what} {name} weight"),
                mine.weight,
                num(&t["weight"]),
            );
        } else {
            let mine = c.next().expect("a coordinate task");
            assert_eq!(mine.name, name, "{what}");
            assert_eq!(
                mine.apply,
                t["apply"].as_bool().expect("apply"),
                "{what} {name}"
            );
            same(
                &format!("{what} {name} weight"),
                mine.weight,
                num(&t["weight"]),
            );
            let v = num(&t["value"]);
            match (mine.value, t["value_type"].as_str().expect("value_type")) {
                (CoordinateTaskValue::DefaultValue, "default_value") => {}
                (CoordinateTaskValue::FromFile, "from_file") => {}
                (CoordinateTaskValue::ManualValue(x), "manual_value") => {
                    same(&format!("{what} {name} value"), x, v)
                }
                (mine, theirs) => panic!("{what} {name}: talus {mine:?}, OpenSim {theirs}"),
            }
        }
    }
}

fn check_ik(path: &Path, o: &Value) {
    let s = IkSetup::read(path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.name, o["name"].as_str().unwrap());
    for (ours, key) in [
        (&s.model_file, "model_file"),
        (&s.marker_file, "marker_file"),
        (&s.coordinate_file, "coordinate_file"),
        (&s.results_directory, "results_directory"),
        (&s.output_motion_file, "output_motion_file"),
    ] {
        assert_eq!(value(ours), text(&o[key]), "{key}");
    }
    let tr = value(&s.time_range).expect("time_range");
    same("time_range[0]", tr.0, num(&o["time_range"][0]));
    same("time_range[1]", tr.1, num(&o["time_range"][1]));
    same(
        "accuracy",
        value(&s.accuracy).unwrap_or(1e-5),
        num(&o["accuracy"]),
    );
    same(
        "constraint_weight",
        value(&s.constraint_weight).unwrap_or(f64::INFINITY),
        num(&o["constraint_weight"]),
    );
    assert_eq!(value(&s.report_errors).unwrap_or(true), o["report_errors"]);
    assert_eq!(
        value(&s.report_marker_locations).unwrap_or(false),
        o["report_marker_locations"]
    );
    check_tasks("IKTaskSet", &s.tasks, &o["tasks"]);
    let tasks = s.tasks.as_ref().expect("tasks");
    assert_eq!(tasks.line, line_of(path, "<IKTaskSet", 1));
    let last = tasks
        .coordinates
        .last()
        .unwrap_or_else(|| panic!("coordinate tasks"));
    assert_eq!(
        last.line,
        line_of(
            path,
            &format!("<IKCoordinateTask name=\"{}\"", last.name),
            1
        )
    );
    let acc = s.accuracy.as_ref().expect("accuracy");
    assert_eq!(acc.line, line_of(path, "<accuracy>", 1));
}

fn check_id(path: &Path, o: &Value) {
    let s = IdSetup::read(path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.name, o["name"].as_str().unwrap());
    for (ours, key) in [
        (&s.model_file, "model_file"),
        (&s.coordinates_file, "coordinates_file"),
        (&s.external_loads_file, "external_loads_file"),
        (&s.results_directory, "results_directory"),
    ] {
        assert_eq!(value(ours), text(&o[key]), "{key}");
    }
    assert_eq!(
        value(&s.output_gen_force_file).unwrap_or("inverse_dynamics.sto".into()),
        o["output_gen_force_file"].as_str().unwrap()
    );
    assert_eq!(
        value(&s.output_body_forces_file).unwrap_or("body_forces_at_joints.sto".into()),
        o["output_body_forces_file"].as_str().unwrap()
    );
    same(
        "lowpass",
        value(&s.lowpass_cutoff_frequency_for_coordinates).unwrap_or(-1.0),
        num(&o["lowpass_cutoff_frequency_for_coordinates"]),
    );
    let tr = value(&s.time_range).unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
    same("time_range[0]", tr.0, num(&o["time_range"][0]));
    same("time_range[1]", tr.1, num(&o["time_range"][1]));
    assert_eq!(
        value(&s.forces_to_exclude).unwrap_or_default(),
        strings(&o["forces_to_exclude"])
    );
    assert_eq!(
        value(&s.joints_to_report_body_forces).unwrap_or_default(),
        strings(&o["joints_to_report_body_forces"])
    );
    let lp = s.lowpass_cutoff_frequency_for_coordinates.as_ref().unwrap();
    assert_eq!(
        lp.line,
        line_of(path, "<lowpass_cutoff_frequency_for_coordinates>", 1)
    );
}

fn check_scale(path: &Path, o: &Value) {
    let s = ScaleSetup::read(path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.name, o["name"].as_str().unwrap());
    same("mass", value(&s.mass).unwrap_or(-1.0), num(&o["mass"]));
    same(
        "height",
        value(&s.height).unwrap_or(-1.0),
        num(&o["height"]),
    );
    same("age", value(&s.age).unwrap_or(-1.0), num(&o["age"]));
    assert_eq!(value(&s.notes), text(&o["notes"]));
    let g = &s.generic_model_maker;
    assert_eq!(Some(g.model_file.value.clone()), text(&o["model_file"]));
    assert_eq!(value(&g.marker_set_file), text(&o["marker_set_file"]));
    let ms = s.model_scaler.as_ref().expect("ModelScaler");
    let oms = &o["scaler"];
    assert_eq!(value(&ms.apply).unwrap_or(true), oms["apply"]);
    let order: Vec<&str> = ms
        .scaling_order
        .value
        .iter()
        .map(|st| match st {
            ScaleStep::Measurements => "measurements",
            ScaleStep::ManualScale => "manualScale",
        })
        .collect();
    assert_eq!(order, strings(&oms["scaling_order"]));
    for (ours, key) in [
        (&ms.marker_file, "marker_file"),
        (&ms.output_model_file, "output_model_file"),
        (&ms.output_scale_file, "output_scale_file"),
    ] {
        assert_eq!(value(ours), text(&oms[key]), "ModelScaler {key}");
    }
    let tr = value(&ms.time_range).unwrap_or((-1.0, -1.0));
    same("scaler time_range[0]", tr.0, num(&oms["time_range"][0]));
    same("scaler time_range[1]", tr.1, num(&oms["time_range"][1]));
    assert_eq!(
        value(&ms.preserve_mass_distribution).unwrap_or(false),
        oms["preserve_mass_distribution"]
    );
    let om = oms["measurements"].as_array().unwrap();
    assert_eq!(ms.measurements.len(), om.len());
    for (m, t) in ms.measurements.iter().zip(om) {
        assert_eq!(m.name, t["name"].as_str().unwrap());
        assert_eq!(m.apply, t["apply"]);
        let pairs: Vec<Vec<String>> = m.marker_pairs.iter().map(|p| p.markers.to_vec()).collect();
        let tp: Vec<Vec<String>> = t["pairs"].as_array().unwrap().iter().map(strings).collect();
        assert_eq!(pairs, tp, "measurement {}", m.name);
        let tb = t["bodies"].as_array().unwrap();
        assert_eq!(m.body_scales.len(), tb.len());
        for (b, tb) in m.body_scales.iter().zip(tb) {
            assert_eq!(b.body, tb["name"].as_str().unwrap());
            let axes: Vec<bool> = ["X", "Y", "Z"]
                .iter()
                .map(|a| {
                    strings(&tb["axes"])
                        .iter()
                        .any(|x| x.eq_ignore_ascii_case(a))
                })
                .collect();
            assert_eq!(b.axes.to_vec(), axes, "{} axes", b.body);
        }
        assert_eq!(
            m.line,
            line_of(path, &format!("<Measurement name=\"{}\"", m.name), 1)
        );
    }
    let os = oms["scales"].as_array().unwrap();
    assert_eq!(ms.scales.len(), os.len());
    for (sc, t) in ms.scales.iter().zip(os) {
        assert_eq!(sc.segment, t["segment"].as_str().unwrap());
        assert_eq!(sc.apply, t["apply"]);
        for k in 0..3 {
            same("scales", sc.scales[k], num(&t["scales"][k]));
        }
    }
    let mp = s.marker_placer.as_ref().expect("MarkerPlacer");
    let omp = &o["placer"];
    assert_eq!(value(&mp.apply).unwrap_or(true), omp["apply"]);
    for (ours, key) in [
        (&mp.marker_file, "marker_file"),
        (&mp.coordinate_file, "coordinate_file"),
        (&mp.output_motion_file, "output_motion_file"),
        (&mp.output_model_file, "output_model_file"),
        (&mp.output_marker_file, "output_marker_file"),
    ] {
        assert_eq!(value(ours), text(&omp[key]), "MarkerPlacer {key}");
    }
    let tr = value(&mp.time_range).unwrap_or((-1.0, -1.0));
    same("placer time_range[0]", tr.0, num(&omp["time_range"][0]));
    same("placer time_range[1]", tr.1, num(&omp["time_range"][1]));
    same(
        "max_marker_movement",
        value(&mp.max_marker_movement).unwrap_or(-1.0),
        num(&omp["max_marker_movement"]),
    );
    check_tasks("MarkerPlacer IKTaskSet", &mp.tasks, &omp["tasks"]);
    assert_eq!(mp.line, line_of(path, "<MarkerPlacer", 1));
    if let Some(tr) = &mp.time_range {
        assert_eq!(tr.line, line_of(path, "<time_range>", mp.line));
    }
}

fn check_analyze(path: &Path, o: &Value) {
    let s = AnalyzeSetup::read(path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.name, o["name"].as_str().unwrap());
    for (ours, key) in [
        (&s.model_file, "model_file"),
        (&s.coordinates_file, "coordinates_file"),
        (&s.speeds_file, "speeds_file"),
        (&s.states_file, "states_file"),
        (&s.external_loads_file, "external_loads_file"),
        (&s.results_directory, "results_directory"),
    ] {
        assert_eq!(value(ours), text(&o[key]), "{key}");
    }
    assert_eq!(
        value(&s.force_set_files).unwrap_or_default(),
        strings(&o["force_set_files"])
    );
    assert_eq!(
        value(&s.replace_force_set).unwrap_or(false),
        o["replace_force_set"]
    );
    same(
        "initial_time",
        value(&s.initial_time).unwrap_or(0.0),
        num(&o["initial_time"]),
    );
    same(
        "final_time",
        value(&s.final_time).unwrap_or(1.0),
        num(&o["final_time"]),
    );
    same(
        "lowpass",
        value(&s.lowpass_cutoff_frequency_for_coordinates).unwrap_or(-1.0),
        num(&o["lowpass_cutoff_frequency_for_coordinates"]),
    );
    assert_eq!(
        value(&s.output_precision).unwrap_or(8),
        o["output_precision"].as_i64().unwrap()
    );
    let oa = o["analyses"].as_array().unwrap();
    assert_eq!(s.analyses.len(), oa.len());
    for (a, t) in s.analyses.iter().zip(oa) {
        assert_eq!(a.kind.element_name(), t["type"].as_str().unwrap());
        assert_eq!(a.name, t["name"].as_str().unwrap());
        assert_eq!(a.on, t["on"]);
        same("start_time", a.start_time, num(&t["start_time"]));
        same("end_time", a.end_time, num(&t["end_time"]));
        assert_eq!(a.step_interval, t["step_interval"].as_i64().unwrap());
        assert_eq!(a.in_degrees, t["in_degrees"]);
        match &a.kind {
            AnalysisKind::BodyKinematics(b) => {
                assert_eq!(b.bodies, strings(&t["bodies"]));
                assert_eq!(
                    b.express_results_in_body_local_frame,
                    t["express_results_in_body_local_frame"]
                );
            }
            AnalysisKind::StaticOptimization(so) => {
                assert_eq!(so.use_model_force_set, t["use_model_force_set"]);
                same(
                    "activation_exponent",
                    so.activation_exponent,
                    num(&t["activation_exponent"]),
                );
                assert_eq!(so.use_muscle_physiology, t["use_muscle_physiology"]);
                same(
                    "optimizer_convergence_criterion",
                    so.optimizer_convergence_criterion,
                    num(&t["optimizer_convergence_criterion"]),
                );
                assert_eq!(
                    so.optimizer_max_iterations,
                    t["optimizer_max_iterations"].as_i64().unwrap()
                );
            }
            other => panic!("the shared setups have no {other:?}"),
        }
        assert_eq!(
            a.line,
            line_of(path, &format!("<{} name=", t["type"].as_str().unwrap()), 1)
        );
    }
}

fn check_marker_set(path: &Path, o: &Value) {
    let s = MarkerSetFile::read(path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.name, o["name"].as_str().unwrap());
    let om = o["markers"].as_array().unwrap();
    assert_eq!(s.markers.len(), om.len());
    for (m, t) in s.markers.iter().zip(om) {
        assert_eq!(m.name, t["name"].as_str().unwrap());
        // OpenSim's 3.x updater turns `<body>torso</body>` into the frame path `/bodyset/torso`.
        assert_eq!(
            format!("/bodyset/{}", m.body),
            t["frame"].as_str().unwrap(),
            "{}",
            m.name
        );
        for k in 0..3 {
            same(&m.name, m.location[k], num(&t["location"][k]));
        }
        assert_eq!(m.fixed, t["fixed"]);
        assert_eq!(
            m.line,
            line_of(path, &format!("<Marker name=\"{}\"", m.name), 1)
        );
    }
}

#[test]
fn every_shared_setup_reads_as_opensim_reads_it() {
    let fx = fixture();
    let setups = fx["setups"].as_object().expect("setups");
    assert_eq!(
        setups.len(),
        11,
        "IK x2, ID x2, Scale x3, Analyze x3, MarkerSet"
    );
    let mut checked = 0;
    for (rel, case) in setups {
        let Some(path) = talus_testkit::shared_or_skip("setup_shared", rel) else {
            return;
        };
        let o = &case["opensim"];
        match case["kind"].as_str().expect("kind") {
            "ik" => check_ik(&path, o),
            "id" => check_id(&path, o),
            "scale" => check_scale(&path, o),
            "analyze" => check_analyze(&path, o),
            "marker_set" => check_marker_set(&path, o),
            k => panic!("kind {k}"),
        }
        eprintln!("{rel}: as OpenSim reads it");
        checked += 1;
    }
    assert_eq!(checked, 11);
}

#[test]
fn reading_a_setup_as_another_tool_lists_what_the_file_holds() {
    let Some(path) = talus_testkit::shared_or_skip(
        "setup_shared",
        "data/opensim/subject01_gait2354/gait2354_Setup_Scale.xml",
    ) else {
        return;
    };
    let e = IkSetup::read(&path).expect_err("a ScaleTool is not an IK setup");
    assert_eq!(e.path, path.display().to_string());
    assert_eq!(e.line, line_of(&path, "<OpenSimDocument", 1));
    assert_eq!(e.element, "OpenSimDocument");
    assert!(
        e.message
            .contains("no <InverseKinematicsTool> element (found: ScaleTool)"),
        "{e}"
    );
}
