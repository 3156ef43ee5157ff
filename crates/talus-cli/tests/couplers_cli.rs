//! Coupled coordinates at the command line, on the synthetic coupler model of talus-tools'
//! fixtures (`coupler_knee.osim`: `pat_beta = f(knee_angle)`, `pat_ty = g(pat_beta)`, from
//! `tools/opensim_coupler_reference.py`):
//! * `talus inspect` says which coordinates are dependent and on what, in text and JSON;
//! * `talus analyze` writes moment-arm files about the coupled coordinates, as OpenSim's
//!   MuscleAnalysis does, holding OpenSim's `computeMomentArm` (its values in the fixture's
//!   JSON) at the poses given as the rows of the motion.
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
