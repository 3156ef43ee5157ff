//! `talus foot atlas`: writes one SVG and PNG page per foot joint and the windlass plot, and its
//! disagreement count is the library's (`talus_foot::check_actions`, which
//! `talus-foot/tests/muscle_actions.rs` pins to the documented list). No shared data needed.

mod common;
use common::{talus, temp_dir};
use talus_foot::{Dof, FootOptions, Side};

#[test]
fn atlas_pages_and_figures() {
    let dir = temp_dir("foot_atlas", "pages");
    for (dof, n) in [(Dof::Eight, "8"), (Dof::Fifteen, "15")] {
        let out = dir.join(format!("atlas{n}"));
        let o = out.display().to_string();
        let (code, stdout, err) = talus(&["--json", "foot", "atlas", "--dof", n, "--out", &o]);
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(&stdout).expect("JSON summary");
        for page in talus_foot::FOOT_JOINTS.iter().chain(&["windlass"]) {
            for ext in ["svg", "png"] {
                let p = out.join(format!("{page}.{ext}"));
                let len = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
                assert!(len > 0, "{} missing or empty", p.display());
            }
        }
        let model = talus_foot::build_foot(&FootOptions::with_dof(dof)).unwrap();
        let rep = talus_foot::check_actions(&model, Side::Right, 46).unwrap();
        assert_eq!(v["result"]["checks"], rep.checks.len());
        assert_eq!(v["result"]["disagreements"], rep.disagreements().len());
        assert_eq!(v["result"]["unlisted"], serde_json::json!([]));
    }
}
