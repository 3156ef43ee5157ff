//! talus-foot models against OpenSim 4.6 on the exported files, at 20 poses spread over each
//! coordinate's range.
//!
//! Fixtures (`tests/fixtures/opensim_*.json`) were made from the workspace root with:
//! ```text
//! cargo run -p talus-foot --example foot_osim -- export 8 /tmp/foot8.osim
//! cargo run -p talus-foot --example foot_osim -- export 15 /tmp/foot15.osim
//! cargo run -p talus-foot --example foot_osim -- graft 8 $SHARED/data/opensim/subject01_gait2354/gait2354_simbody.osim /tmp/gait2354_foot8.osim
//! /work/.venv-osim/bin/python tools/opensim_check_export.py /tmp/foot8.osim --poses 20 --out crates/talus-foot/tests/fixtures/opensim_foot8.json
//! (same for foot15 and gait2354_foot8)
//! cargo run -p talus-foot --example foot_osim -- graft 8 $TALUS_GAIT2392 /tmp/gait2392_foot8.osim
//! cargo run -p talus-foot --example foot_osim -- graft 8 $TALUS_RAJAGOPAL /tmp/rajagopal2016_foot8.osim
//! (then the script as above -> opensim_gait2392_foot8.json, opensim_rajagopal2016_foot8.json)
//! ```
//! (`TALUS_GAIT2392`: opensim-models Models/Gait2392_Simbody/gait2392_thelen2003muscle.osim;
//! `TALUS_RAJAGOPAL`: Models/Rajagopal/Rajagopal2016.osim.)
//! The script loads each file with `initSystem()` (a failure raises), so the fixtures also
//! record that OpenSim accepts the models. The test compares the in-memory talus model (the
//! analytic ligament law) and the model read back from its own export (the exporter's spline
//! of that law, which is what OpenSim evaluated).

use serde_json::Value;
use talus_dynamics::{Workspace, inverse_dynamics, ligament_tension, path_kinematics, path_length};
use talus_foot::{Dof, FootOptions};
use talus_model::Model;

fn fixture(name: &str) -> Value {
    let p = format!("{}/tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap()
}

fn round_trip(m: &Model, tag: &str) -> Model {
    let dir = std::env::temp_dir().join(format!("talus-foot-parity-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("m.osim");
    talus_osim::write_osim(m, &out).unwrap();
    let back = talus_osim::load_model(&out).unwrap().model;
    let _ = std::fs::remove_dir_all(&dir);
    back
}

fn by_name(model: &Model, v: &Value) -> Vec<f64> {
    model
        .coordinates()
        .iter()
        .map(|c| {
            v[&c.name]
                .as_f64()
                .unwrap_or_else(|| panic!("fixture lacks {}", c.name))
        })
        .collect()
}

/// Returns (worst length error m, worst analytic-law tension error relative to F_nom).
fn check(model: &Model, fx: &Value, label: &str) -> (f64, f64) {
    let back = round_trip(model, label);
    let poses = fx["poses"].as_array().unwrap();
    assert_eq!(poses.len(), 20, "{label}: the fixture should hold 20 poses");
    let nq = model.nq();
    let zero = vec![0.0; nq];
    let mut ws = Workspace::new(model);
    let mut wb = Workspace::new(&back);
    let (mut worst_len, mut worst_ten, mut worst_analytic, mut worst_tau) =
        (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (k, pose) in poses.iter().enumerate() {
        let q = by_name(model, &pose["q"]);
        ws.update_positions(model, &q);
        wb.update_positions(&back, &by_name(&back, &pose["q"]));
        let mut tau_lig = vec![0.0; nq];
        for (l, lb) in model.ligaments().iter().zip(back.ligaments()) {
            assert_eq!(l.name, lb.name);
            let r = &pose["ligaments"][&l.name];
            let (lo, to) = (
                r["length"].as_f64().unwrap(),
                r["tension"].as_f64().unwrap(),
            );
            let pk = path_kinematics(model, &ws, &l.path, &q, &zero);
            // Lengths: same geometry, round-off only (1e-9 m asked by the issue).
            assert!(
                (pk.length - lo).abs() <= 1e-9,
                "{label} pose {k} {}: {} vs {lo}",
                l.name,
                pk.length
            );
            worst_len = worst_len.max((pk.length - lo).abs());
            // The exported law (spline) evaluated by talus: OpenSim's own arithmetic, 1e-6 relative.
            let tb = ligament_tension(lb, path_length(&back, &wb, &lb.path, &q));
            assert!(
                (tb - to).abs() <= 1e-6 * to.abs().max(1e-3),
                "{label} pose {k} {}: {tb} vs {to}",
                l.name
            );
            worst_ten = worst_ten.max((tb - to).abs() / to.abs().max(1e-3));
            // The analytic law against OpenSim: bounded by the exporter's spline error.
            let t = ligament_tension(l, pk.length);
            let fnom = match l.law {
                talus_model::LigamentLaw::Polynomial { nominal_force, .. } => nominal_force,
                _ => unreachable!(),
            };
            worst_analytic = worst_analytic.max((t - to).abs() / fnom);
            for i in 0..nq {
                tau_lig[i] += tb * pk.moment_arms[i];
            }
        }
        for a in model.actuators() {
            let lo = pose["actuators"][&a.name].as_f64().unwrap();
            let l = path_length(model, &ws, &a.path, &q);
            // 1e-9 m, as the ligaments.
            assert!(
                (l - lo).abs() <= 1e-9,
                "{label} pose {k} {}: {l} vs {lo}",
                a.name
            );
            worst_len = worst_len.max((l - lo).abs());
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
            // 1e-9 m.
            assert!(
                (l - lo).abs() <= 1e-9,
                "{label} pose {k} muscle {}: {l} vs {lo}",
                m.name
            );
        }
        for (key, qd, qdd) in [
            ("tau_static", zero.clone(), zero.clone()),
            (
                "tau_dynamic",
                by_name(model, &pose["u"]),
                by_name(model, &pose["udot"]),
            ),
        ] {
            let want = by_name(model, &pose[key]);
            let got = inverse_dynamics(model, &mut ws, &q, &qd, &qdd, &[]).to_vec();
            let peak = talus_testkit::peak_abs(&want);
            for (i, c) in model.coordinates().iter().enumerate() {
                let e = (got[i] - tau_lig[i] - want[i]).abs() / peak;
                // ID: 1e-6 of the pose's peak generalized force (the issue's tolerance).
                assert!(
                    e <= 1e-6,
                    "{label} pose {k} {key} {}: {} vs {} (peak {peak})",
                    c.name,
                    got[i] - tau_lig[i],
                    want[i]
                );
                worst_tau = worst_tau.max(e);
            }
        }
    }
    eprintln!(
        "{label}: worst length {worst_len:.1e} m, tension (exported law) {worst_ten:.1e} rel, analytic law vs OpenSim {worst_analytic:.1e} of F_nom, ID {worst_tau:.1e} of peak"
    );
    (worst_len, worst_analytic)
}

#[test]
fn standalone_8dof_matches_opensim() {
    let m = talus_foot::build_foot(&FootOptions::with_dof(Dof::Eight)).unwrap();
    let (_, analytic) = check(&m, &fixture("opensim_foot8.json"), "foot8");
    // The exporter samples the analytic law as a spline (measured error ~5e-8 F_nom); 1e-6 F_nom.
    assert!(
        analytic < 1e-6,
        "analytic law vs OpenSim: {analytic:e} of F_nom"
    );
}

#[test]
fn standalone_15dof_matches_opensim() {
    let m = talus_foot::build_foot(&FootOptions::with_dof(Dof::Fifteen)).unwrap();
    let (_, analytic) = check(&m, &fixture("opensim_foot15.json"), "foot15");
    // As above.
    assert!(
        analytic < 1e-6,
        "analytic law vs OpenSim: {analytic:e} of F_nom"
    );
}

#[test]
fn grafted_gait2354_matches_opensim() {
    let Some(p) = talus_testkit::shared_or_skip(
        "grafted_gait2354_matches_opensim",
        "data/opensim/subject01_gait2354/gait2354_simbody.osim",
    ) else {
        return;
    };
    let leg = talus_osim::load_model(&p).unwrap().model;
    let m = talus_foot::graft(&leg, &FootOptions::with_dof(Dof::Eight)).unwrap();
    let (_, analytic) = check(
        &m,
        &fixture("opensim_gait2354_foot8.json"),
        "gait2354_foot8",
    );
    // As above.
    assert!(
        analytic < 1e-6,
        "analytic law vs OpenSim: {analytic:e} of F_nom"
    );
}

/// The model file named by environment variable `var` (a model of the public
/// opensim-models repository, not in this one), or `None` with the reason printed.
fn model_from_env(var: &str, test: &str) -> Option<Model> {
    match std::env::var_os(var) {
        Some(p) => Some(
            talus_osim::load_model(std::path::Path::new(&p))
                .unwrap()
                .model,
        ),
        None => {
            eprintln!("{test}: skipped ({var} is not set to the model file)");
            None
        }
    }
}

/// gait2392 (opensim-models Models/Gait2392_Simbody/gait2392_thelen2003muscle.osim, in
/// `TALUS_GAIT2392`) and Rajagopal et al. 2016 (opensim-models Models/Rajagopal/
/// Rajagopal2016.osim, in `TALUS_RAJAGOPAL`) grafted with 8 DOF; fixtures made as above from
/// `foot_osim -- graft 8 MODEL OUT`.
#[test]
fn grafted_gait2392_and_rajagopal_match_opensim() {
    for (var, fx, label, couplers) in [
        (
            "TALUS_GAIT2392",
            "opensim_gait2392_foot8.json",
            "gait2392_foot8",
            0,
        ),
        (
            "TALUS_RAJAGOPAL",
            "opensim_rajagopal2016_foot8.json",
            "rajagopal2016_foot8",
            0,
        ),
    ] {
        let Some(leg) = model_from_env(var, "grafted_gait2392_and_rajagopal_match_opensim") else {
            continue;
        };
        let (m, rep) =
            talus_foot::graft_with_report(&leg, &FootOptions::with_dof(Dof::Eight)).unwrap();
        // Total mass kept: round-off, 1e-12 relative.
        assert!((m.total_mass() - leg.total_mass()).abs() <= 1e-12 * leg.total_mass());
        // Every host body but the feet survives (Rajagopal's patellae), and every coupler
        // that does not use a foot coordinate.
        for b in leg.bodies().iter().skip(1) {
            let foot = ["talus_", "calcn_", "toes_"]
                .iter()
                .any(|p| b.name.starts_with(p));
            assert!(
                foot || m.find_body(&b.name).is_some(),
                "{label}: {}",
                b.name
            );
        }
        assert_eq!(
            m.couplers().len(),
            leg.couplers().len() - couplers,
            "{label}"
        );
        assert!(
            rep.unruled_muscles.is_empty(),
            "{label}: {:?}",
            rep.unruled_muscles
        );
        let (_, analytic) = check(&m, &fixture(fx), label);
        // As above.
        assert!(
            analytic < 1e-6,
            "{label}: analytic law vs OpenSim: {analytic:e} of F_nom"
        );
    }
}
