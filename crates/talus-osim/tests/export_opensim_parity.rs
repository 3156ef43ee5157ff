//! talus's own kinematics and dynamics on exported models against what OpenSim 4.6 computes
//! on the same exported files.
//!
//! Fixtures (`tests/fixtures/export_check_*.json`) were made by `tools/opensim_check_export.py`
//! on files written by talus's exporter; to regenerate them (from the workspace root):
//! ```text
//! cargo run -p talus-osim --example export_osim -- $SHARED/data/kul_foot/DetailedFootModel_MTparam.osim /tmp/kul_foot.osim
//! /work/.venv-osim/bin/python tools/opensim_check_export.py /tmp/kul_foot.osim --poses 2 \
//!     --out crates/talus-osim/tests/fixtures/export_check_kul_foot.json
//! cargo run -p talus-osim --example export_osim -- \
//!     $SHARED/data/opensim/reference/subject01_gait2354/subject01_simbody.osim /tmp/gait2354.osim
//! /work/.venv-osim/bin/python tools/opensim_check_export.py /tmp/gait2354.osim --poses 3 \
//!     --out crates/talus-osim/tests/fixtures/export_check_gait2354.json
//! ```
//! The test exports the shared model again, reads the export back with talus, and evaluates it
//! at the fixture's poses, so it checks the exporter (OpenSim saw the same numbers) and
//! talus's path, marker and inverse-dynamics code together.

use serde_json::Value;
use talus_dynamics::{Workspace, inverse_dynamics, ligament_tension, path_kinematics, path_length};
use talus_model::Model;

fn fixture(name: &str) -> Value {
    let p = format!("{}/tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap()
}

fn exported(rel: &str, test: &str) -> Option<Model> {
    let src = talus_testkit::shared_or_skip(test, rel)?;
    let lm = talus_osim::load_model(&src).unwrap();
    let dir =
        std::env::temp_dir().join(format!("talus-export-parity-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("exported.osim");
    talus_osim::write_osim(&lm.model, &out).unwrap();
    let back = talus_osim::load_model(&out).unwrap().model;
    let _ = std::fs::remove_dir_all(&dir);
    Some(back)
}

fn vec_by_name(model: &Model, v: &Value) -> Vec<f64> {
    model
        .coordinates()
        .iter()
        .map(|c| {
            v[&c.name]
                .as_f64()
                .unwrap_or_else(|| panic!("fixture lacks coordinate {}", c.name))
        })
        .collect()
}

fn check(model: &Model, fx: &Value, label: &str) {
    let poses = fx["poses"].as_array().unwrap();
    assert!(!poses.is_empty());
    let nq = model.nq();
    let mut ws = Workspace::new(model);
    let (mut worst_len, mut worst_ten, mut worst_mk) = (0.0f64, 0.0f64, 0.0f64);
    let mut worst_tau = [0.0f64; 2];
    let mut counted = [0usize; 4];
    for (k, pose) in poses.iter().enumerate() {
        let q = vec_by_name(model, &pose["q"]);
        let u = vec_by_name(model, &pose["u"]);
        let udot = vec_by_name(model, &pose["udot"]);
        let zero = vec![0.0; nq];
        ws.update_positions(model, &q);
        // ligaments: length and tension; their generalized forces for ID
        let mut tau_lig = vec![0.0; nq];
        for l in model.ligaments() {
            let r = &pose["ligaments"][&l.name];
            let pk = path_kinematics(model, &ws, &l.path, &q, &zero);
            let t = ligament_tension(l, pk.length);
            let (lo, to) = (
                r["length"].as_f64().unwrap(),
                r["tension"].as_f64().unwrap(),
            );
            // Lengths: same geometry, same arithmetic up to round-off (1e-9 m asked).
            assert!(
                (pk.length - lo).abs() <= 1e-9,
                "{label} pose {k} {}: length {} vs OpenSim {lo}",
                l.name,
                pk.length
            );
            // Tensions: relative 1e-6 (floor 1e-9 N where both are ~0).
            assert!(
                (t - to).abs() <= 1e-6 * to.abs().max(1e-3),
                "{label} pose {k} {}: tension {t} vs OpenSim {to}",
                l.name
            );
            worst_len = worst_len.max((pk.length - lo).abs());
            worst_ten = worst_ten.max((t - to).abs() / to.abs().max(1e-3));
            for (tl, r) in tau_lig.iter_mut().zip(&pk.moment_arms) {
                *tl += t * r;
            }
            counted[0] += 1;
        }
        for a in model.actuators() {
            let lo = pose["actuators"][&a.name].as_f64().unwrap();
            let l = path_length(model, &ws, &a.path, &q);
            assert!(
                (l - lo).abs() <= 1e-9,
                "{label} pose {k} {}: length {l} vs OpenSim {lo}",
                a.name
            );
            worst_len = worst_len.max((l - lo).abs());
            counted[1] += 1;
        }
        for m in model.muscles() {
            if m.path
                .wraps
                .iter()
                .any(|w| !model.wrap_object(w.wrap_object).shape.is_supported())
            {
                continue; // a wrap type talus does not apply (e.g. WrapTorus)
            }
            let lo = pose["muscles"][&m.name].as_f64().unwrap();
            let l = path_length(model, &ws, &m.path, &q);
            assert!(
                (l - lo).abs() <= 1e-9,
                "{label} pose {k} muscle {}: length {l} vs OpenSim {lo}",
                m.name
            );
            worst_len = worst_len.max((l - lo).abs());
            counted[2] += 1;
        }
        for mk in model.markers() {
            let p = &pose["markers"][&mk.name];
            let x = ws.point_position(mk.body, &mk.location);
            for i in 0..3 {
                let o = p[i].as_f64().unwrap();
                // Positions: 1e-9 m, as lengths.
                assert!(
                    (x[i] - o).abs() <= 1e-9,
                    "{label} pose {k} marker {}",
                    mk.name
                );
                worst_mk = worst_mk.max((x[i] - o).abs());
            }
            counted[3] += 1;
        }
        for (w, (key, qd, qdd)) in [("tau_static", &zero, &zero), ("tau_dynamic", &u, &udot)]
            .into_iter()
            .enumerate()
        {
            let want = vec_by_name(model, &pose[key]);
            let got: Vec<f64> = inverse_dynamics(model, &mut ws, &q, qd, qdd, &[])
                .iter()
                .zip(&tau_lig)
                .map(|(a, b)| a - b)
                .collect();
            let peak = talus_testkit::peak_abs(&want);
            for (i, c) in model.coordinates().iter().enumerate() {
                let e = (got[i] - want[i]).abs() / peak;
                // ID: 1e-6 of the pose's peak generalized force.
                assert!(
                    e <= 1e-6,
                    "{label} pose {k} {key} {}: {} vs OpenSim {} (peak {peak})",
                    c.name,
                    got[i],
                    want[i]
                );
                worst_tau[w] = worst_tau[w].max(e);
            }
        }
    }
    eprintln!(
        "{label}: {} poses; {} ligament, {} actuator, {} muscle lengths, {} markers; worst: length {worst_len:.2e} m, tension {worst_ten:.2e} rel, marker {worst_mk:.2e} m, ID static {:.2e}, dynamic {:.2e} of peak",
        poses.len(),
        counted[0],
        counted[1],
        counted[2],
        counted[3],
        worst_tau[0],
        worst_tau[1]
    );
}

#[test]
fn kul_foot_export_matches_opensim() {
    let Some(m) = exported(
        "data/kul_foot/DetailedFootModel_MTparam.osim",
        "kul_foot_export",
    ) else {
        return;
    };
    check(&m, &fixture("export_check_kul_foot.json"), "kul_foot");
}

#[test]
fn gait2354_export_matches_opensim() {
    let Some(m) = exported(
        "data/opensim/reference/subject01_gait2354/subject01_simbody.osim",
        "gait2354_export",
    ) else {
        return;
    };
    check(&m, &fixture("export_check_gait2354.json"), "gait2354");
}
