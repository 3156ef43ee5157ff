//! Coupled coordinates at the command line, on the synthetic coupler model of talus-tools'
//! fixtures (`coupler_knee.osim`: `pat_beta = f(knee_angle)`, `pat_ty = g(pat_beta)`, from
//! `tools/opensim_coupler_reference.py`):
//! * `talus inspect` says which coordinates are dependent and on what, in text and JSON;
//! * `talus analyze` writes moment-arm files about the coupled coordinates, as OpenSim's
//!   MuscleAnalysis does, holding OpenSim's `computeMomentArm` (its values in the fixture's
//!   JSON) at the poses given as the rows of the motion;
//! * `talus scale` (marker placement) solves the static pose with the couplers enforced and
//!   places the markers as OpenSim's ScaleTool does.
//!
//! No shared data needed.

mod common;
use common::{talus, temp_dir};
use std::path::PathBuf;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../talus-tools/tests/fixtures/couplers")
        .join(name)
}

fn model_arg() -> String {
    fixture("coupler_knee.osim")
        .to_str()
        .expect("UTF-8")
        .to_string()
}

#[test]
fn inspect_names_the_dependent_coordinates() {
    let (code, out, err) = talus(&["inspect", &model_arg()]);
    assert_eq!(code, 0, "{err}");
    let line = |c: &str| {
        out.lines()
            .find(|l| l.split_whitespace().nth(1) == Some(c))
            .unwrap_or_else(|| panic!("no line for {c} in\n{out}"))
            .to_string()
    };
    assert!(
        line("pat_beta").ends_with("dependent on knee_angle (coupler 'patella_beta_con')"),
        "{}",
        line("pat_beta")
    );
    assert!(
        line("pat_ty").ends_with("dependent on pat_beta (coupler 'patella_ty_con')"),
        "{}",
        line("pat_ty")
    );
    assert!(!line("knee_angle").contains("dependent"));
    let (code, out, err) = talus(&["inspect", &model_arg(), "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    let coords = v["coordinates"].as_array().expect("coordinates");
    let of = |c: &str| {
        coords
            .iter()
            .find(|x| x["name"] == c)
            .expect("coordinate")
            .clone()
    };
    assert_eq!(of("pat_ty")["dependent_on"]["coordinate"], "pat_beta");
    assert_eq!(of("pat_ty")["dependent_on"]["enforced"], true);
    assert!(of("hip_flex")["dependent_on"].is_null());
}

#[test]
fn analyze_writes_moment_arms_about_coupled_coordinates() {
    let text = std::fs::read_to_string(fixture("coupler_knee_arms.json")).expect("fixture");
    let r: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    let names: Vec<String> = r["coordinates"]
        .as_array()
        .expect("coordinates")
        .iter()
        .map(|c| c.as_str().expect("name").to_string())
        .collect();
    let poses = r["poses"].as_array().expect("poses");
    let d = temp_dir("couplers_cli", "analyze");
    let mut motion = talus_io::Table::new(names.clone());
    motion.meta.name = "poses".into();
    motion.meta.in_degrees = Some(false);
    for (i, p) in poses.iter().enumerate() {
        let q: Vec<f64> = p["q"]
            .as_array()
            .expect("q")
            .iter()
            .map(|v| v.as_f64().expect("number"))
            .collect();
        motion.push_row(i as f64, &q).expect("row");
    }
    let motion_path = d.join("poses.mot");
    talus_io::write_sto(&motion_path, &motion).expect("motion written");
    let out_dir = d.join("out");
    let (code, _, err) = talus(&[
        "analyze",
        "--model",
        &model_arg(),
        "--coordinates",
        motion_path.to_str().expect("UTF-8"),
        "--out",
        out_dir.to_str().expect("UTF-8"),
    ]);
    assert_eq!(code, 0, "{err}");
    let mut worst = 0.0f64;
    for c in &names {
        let file = out_dir.join(format!("poses_PathAnalysis_MomentArm_{c}.sto"));
        let t = talus_io::read_sto(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        assert_eq!(t.nrows(), poses.len());
        for (i, p) in poses.iter().enumerate() {
            for (e, m) in t.labels.iter().enumerate() {
                let theirs = p["muscles"][m]["arms"][c].as_f64().unwrap_or(0.0);
                worst = worst.max((t.row(i)[e] - theirs).abs());
            }
        }
    }
    eprintln!("analyze files vs computeMomentArm: {worst:e}");
    // 1e-9 as the moment-arm requirement; the files are written to 17 significant digits
    // and OpenSim's own projection is good to ~1e-11 relative (coupler_moment_arms.rs).
    assert!(worst < 1e-9, "moment arms in the files differ by {worst:e}");
}

/// OpenSim's ScaleTool, marker placement only, on `coupler_knee_markers.osim` (markers on the
/// thigh, the shank and the coupled patella; a static trial at a pose with every marker
/// displaced by a few millimetres): talus's static pose solves IK with the couplers enforced
/// as OpenSim's Assembler does, and places the markers where OpenSim does.
#[test]
fn scale_places_markers_on_a_coupled_model_as_opensim() {
    use talus_cli::scale_cmd::{compute, read_setup};
    let setup = fixture("coupler_knee_Setup_Scale.xml");
    let job = read_setup(&setup).expect("setup");
    let (out, _) = compute(&job, &setup, false).expect("scale");
    let placement = out.placement.as_ref().expect("placement");
    let model = &placement.model;
    let pose = talus_io::read_sto(fixture("coupler_knee_static_pose.sto")).expect("pose");
    let mut worst_q = 0.0f64;
    for (k, c) in model.coordinates().iter().enumerate() {
        let label = format!(
            "/jointset/{}/{}/value",
            model.joints()[c.joint.index()].name,
            c.name
        );
        let col = pose
            .labels
            .iter()
            .position(|l| *l == label)
            .expect("column");
        worst_q = worst_q.max((placement.q[k] - pose.row(0)[col]).abs());
    }
    for cp in model.couplers() {
        let want = cp.function.value(placement.q[cp.independent.index()]);
        // The couplers hold at the pose to rounding.
        assert!(
            (placement.q[cp.dependent.index()] - want).abs() < 1e-12,
            "{}",
            cp.name
        );
    }
    let reference = talus_osim::load_model(fixture("coupler_knee_placed.osim"))
        .expect("OpenSim's placed model")
        .model;
    let mut worst_m = 0.0f64;
    for m in reference.markers() {
        let id = model.find_marker(&m.name).expect("marker");
        worst_m = worst_m.max(
            (model.markers()[id.index()].location - m.location)
                .abs()
                .max(),
        );
    }
    // The IK objective at OpenSim's pose, by talus (the pose given, no solve).
    let trial = talus_io::read_trc(fixture("coupler_knee_static.trc"))
        .and_then(|t| t.to_markers("coupler_knee_static.trc"))
        .expect("static trial");
    let placer = job.settings.placer.as_ref().expect("placer settings");
    let mut q_os = vec![0.0; model.nq()];
    for (k, c) in model.coordinates().iter().enumerate() {
        let label = format!(
            "/jointset/{}/{}/value",
            model.joints()[c.joint.index()].name,
            c.name
        );
        let col = pose
            .labels
            .iter()
            .position(|l| *l == label)
            .expect("column");
        q_os[k] = pose.row(0)[col];
    }
    let at_os = talus_tools::scale::place_markers_at(&out.scaled, &trial, placer, Some(&q_os))
        .expect("objective at OpenSim's pose")
        .objective;
    eprintln!(
        "static pose max |talus - OpenSim| {worst_q:.2e} rad or m, IK objective talus {:.9e} \
         OpenSim {at_os:.9e} m^2; placed markers {worst_m:.2e} m",
        placement.objective
    );
    // OpenSim's Assembler (its interior-point optimizer with the couplers as constraints)
    // stops at its accuracy and writes the pose with 8 decimals: talus's pose is as good or
    // better (its objective not above OpenSim's, up to the 8 decimals' effect, ~1e-12 m^2),
    // within 1e-4 rad of OpenSim's, and the placed markers within 0.1 mm (issue 5's bound).
    assert!(
        placement.objective <= at_os + 1e-12,
        "talus's pose is worse than OpenSim's"
    );
    assert!(worst_q < 1e-4, "static pose differs by {worst_q:e}");
    assert!(worst_m < 1e-4, "placed markers differ by {worst_m:e} m");
}
