//! The windlass (README "Windlass"): the plantar-fascia bands wrap a cylinder under their
//! metatarsal head, so each band lengthens with MTP dorsiflexion.

use talus_foot::{Dof, FootOptions, Side, fascia_strain_curves};

fn degrees(n: usize, hi: f64) -> Vec<f64> {
    (0..=n)
        .map(|k| (hi * k as f64 / n as f64).to_radians())
        .collect()
}

#[test]
fn fascia_tightens_with_mtp_dorsiflexion() {
    for dof in [Dof::Eight, Dof::Fifteen] {
        let m = talus_foot::build_foot(&FootOptions::with_dof(dof)).unwrap();
        for side in [Side::Right, Side::Left] {
            let curves = fascia_strain_curves(&m, side, &degrees(60, 60.0)).unwrap();
            assert_eq!(curves.len(), 5);
            for (name, c) in &curves {
                let s: Vec<f64> = c.iter().map(|(_, e)| *e).collect();
                eprintln!(
                    "{dof:?} {side:?} {name}: strain at 0/20/40/60 deg {:.4} {:.4} {:.4} {:.4}",
                    s[0], s[20], s[40], s[60]
                );
                // Taut at 60 degrees (the KUL bands 1-2 stay slack, kul_fascia_has_no_windlass).
                assert!(s[60] > 0.0, "{dof:?} {side:?} {name}: slack at 60 deg");
                // Strictly increasing at every 1-degree step from 0 to 60 degrees.
                for w in s.windows(2) {
                    assert!(w[1] > w[0], "{dof:?} {side:?} {name}: {} -> {}", w[0], w[1]);
                }
            }
        }
    }
}

fn fixture(name: &str) -> serde_json::Value {
    let p = format!("{}/tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap()
}

/// `m` against an OpenSim sweep fixture: the bands' lengths and every path's moment arm about
/// every foot coordinate of the side; returns the number of moment arms compared.
fn compare_sweep(m: &talus_model::Model, fx: &serde_json::Value, label: &str) -> usize {
    use talus_dynamics::{Workspace, path_kinematics};
    let c = m
        .find_coordinate(fx["coordinate"].as_str().unwrap())
        .unwrap();
    let zero = vec![0.0; m.nq()];
    let (mut worst_len, mut worst_arm) = (0.0f64, 0.0f64);
    let mut n = 0;
    for pose in fx["poses"].as_array().unwrap() {
        let mut q = m.default_q();
        q[c.index()] = pose["angle_deg"].as_f64().unwrap().to_radians();
        let mut ws = Workspace::new(m);
        ws.update_positions(m, &q);
        let paths = m
            .ligaments()
            .iter()
            .map(|l| (&l.name, &l.path))
            .chain(m.actuators().iter().map(|a| (&a.name, &a.path)))
            .chain(m.muscles().iter().map(|a| (&a.name, &a.path)));
        for (name, path) in paths {
            let Some(arms) = pose["moment_arms"].get(name.as_str()) else {
                continue;
            };
            let pk = path_kinematics(m, &ws, path, &q, &zero);
            if let Some(l) = pose["fascia_length"].get(name.as_str()) {
                // Same geometry and wrap algorithm: round-off (1e-9 m, as opensim_parity.rs).
                let e = (pk.length - l.as_f64().unwrap()).abs();
                assert!(e <= 1e-9, "{label} {name} at {}: {e}", pose["angle_deg"]);
                worst_len = worst_len.max(e);
            }
            for (cn, want) in arms.as_object().unwrap() {
                let k = m.find_coordinate(cn).unwrap().index();
                let e = (pk.moment_arms[k] - want.as_f64().unwrap()).abs();
                // OpenSim's MomentArmSolver on the same tangent points: 1e-9 m.
                assert!(
                    e <= 1e-9,
                    "{label} {name} {cn} at {}: {e}",
                    pose["angle_deg"]
                );
                worst_arm = worst_arm.max(e);
                n += 1;
            }
        }
    }
    eprintln!(
        "{label}: {n} moment arms, worst length {worst_len:.1e} m, worst moment arm {worst_arm:.1e} m"
    );
    n
}

/// OpenSim 4.6 on the exported feet (fixtures from `tools/opensim_mtp_sweep.py`, see there):
/// the bands' lengths and every path actuator's and band's moment arm about every right-foot
/// coordinate, at MTP angles -30 ... 60 degrees.
#[test]
fn windlass_and_moment_arms_match_opensim() {
    for (dof, file, nc) in [
        (Dof::Eight, "opensim_mtp_sweep_foot8.json", 8),
        (Dof::Fifteen, "opensim_mtp_sweep_foot15.json", 15),
    ] {
        let m = talus_foot::build_foot(&FootOptions::with_dof(dof)).unwrap();
        // 9 poses x (30 path actuators + 5 bands) x the side's foot coordinates.
        assert_eq!(compare_sweep(&m, &fixture(file), file), 9 * 35 * nc);
    }
}

/// The same on gait2354 grafted with the 8-DOF foot: also the host's muscles (med_gas, soleus,
/// tib_post, tib_ant and those that do not reach the foot, zero).
#[test]
fn grafted_moment_arms_match_opensim() {
    let Some(p) = talus_testkit::shared_or_skip(
        "grafted_moment_arms_match_opensim",
        "data/opensim/subject01_gait2354/gait2354_simbody.osim",
    ) else {
        return;
    };
    let leg = talus_osim::load_model(&p).unwrap().model;
    let m = talus_foot::graft(&leg, &FootOptions::with_dof(Dof::Eight)).unwrap();
    let file = "opensim_mtp_sweep_gait2354_foot8.json";
    // 9 poses x (30 + 5 + gait2354's 27 right-side muscles) x 8 coordinates.
    assert_eq!(compare_sweep(&m, &fixture(file), file), 9 * 62 * 8);
}

/// The KUL generic model (no wrap) has no windlass: issue 12's finding that the medial bands do
/// not tighten from 0 to 60 degrees, reproduced: they stay slack (strain < 0, no force).
#[test]
fn kul_fascia_has_no_windlass() {
    let Some(p) = talus_testkit::shared_or_skip(
        "kul_fascia_has_no_windlass",
        "data/kul_foot/DetailedFootModel_MTparam.osim",
    ) else {
        return;
    };
    let kul = talus_osim::load_model(&p).unwrap().model;
    let curves = fascia_strain_curves(&kul, Side::Right, &degrees(60, 60.0)).unwrap();
    assert_eq!(curves.len(), 5);
    for (name, c) in &curves {
        eprintln!(
            "KUL {name}: strain at 0/20/40/60 deg {:.4} {:.4} {:.4} {:.4}",
            c[0].1, c[20].1, c[40].1, c[60].1
        );
    }
    for (name, c) in &curves[..2] {
        assert!(c.iter().all(|(_, e)| *e < 0.0), "KUL {name} tightens");
    }
}
