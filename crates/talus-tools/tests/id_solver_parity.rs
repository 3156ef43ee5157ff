//! Frame-exact dynamics against OpenSim 4.6's InverseDynamicsSolver.
//!
//! Reference: shared/data/opensim/reference/subject01_gait2354/subject01_walk1_id_solver.sto
//! (tools/opensim_id_solver_reference.py): q, qd, qdd for 23 coordinates x 151 frames and the
//! generalized forces OpenSim computes at exactly those values, without loads and with the
//! trial's GRF. The file prints 10 significant digits, so agreement is limited to ~1e-9
//! relative; the bound is 1e-6 of each coordinate's peak |tau|.

use talus_dynamics::{Workspace, inverse_dynamics};
use talus_testkit::{max_rel_to_peak, shared_or_skip};

#[test]
fn rnea_equals_opensim_without_loads() {
    check("rnea_equals_opensim_without_loads", false);
}

#[test]
fn rnea_equals_opensim_with_grf() {
    check("rnea_equals_opensim_with_grf", true);
}

fn check(test: &str, with_grf: bool) {
    let Some(model_path) = shared_or_skip(
        test,
        "data/opensim/reference/subject01_gait2354/subject01_simbody.osim",
    ) else {
        return;
    };
    let sto = model_path.with_file_name("subject01_walk1_id_solver.sto");
    let loaded = talus_osim::load_model(&model_path).expect("model loads");
    let model = &loaded.model;
    let table = talus_io::read_sto(&sto).expect("reference reads");
    let n = model.nq();
    assert_eq!(n, 23);
    let col = |name: &str| {
        table
            .column(name)
            .unwrap_or_else(|| panic!("column {name}"))
    };
    let names: Vec<String> = model.coordinates().iter().map(|c| c.name.clone()).collect();
    // Our q order must be Simbody's (the file lists coordinates in mobility order).
    let file_order: Vec<String> = table
        .labels
        .iter()
        .filter_map(|l| l.strip_suffix("_q").map(str::to_string))
        .collect();
    assert_eq!(
        names, file_order,
        "coordinate order differs from Simbody's mobility order"
    );
    let q: Vec<Vec<f64>> = names.iter().map(|c| col(&format!("{c}_q"))).collect();
    let qd: Vec<Vec<f64>> = names.iter().map(|c| col(&format!("{c}_qd"))).collect();
    let qdd: Vec<Vec<f64>> = names.iter().map(|c| col(&format!("{c}_qdd"))).collect();
    let suffix = if with_grf { "tau_grf" } else { "tau_noloads" };
    let reference: Vec<Vec<f64>> = names
        .iter()
        .map(|c| col(&format!("{c}_{suffix}")))
        .collect();
    let forces = if with_grf {
        let dir = model_path
            .parent()
            .unwrap()
            .join("../../subject01_gait2354");
        let xml = dir.join("subject01_walk1_grf.xml");
        let loads = talus_osim::setup::ExternalLoads::read(&xml).expect("loads");
        let datafile = loads.datafile.as_deref().unwrap().trim();
        let data = talus_io::read_sto(dir.join(datafile)).expect("grf data");
        loads.to_loads(&data, "grf.xml", datafile).expect("loads")
    } else {
        talus_trial::Loads::none()
    };
    let forces =
        talus_tools::id::LoadFunctions::new(model, &forces, talus_signal::SplineFit::Interpolating)
            .expect("forces");
    let mut loads = Vec::new();
    let mut ws = Workspace::new(model);
    let frames = table.nrows();
    let mut ours = vec![vec![0.0; frames]; n];
    for f in 0..frames {
        let qf: Vec<f64> = (0..n).map(|k| q[k][f]).collect();
        let qdf: Vec<f64> = (0..n).map(|k| qd[k][f]).collect();
        let qddf: Vec<f64> = (0..n).map(|k| qdd[k][f]).collect();
        ws.update_positions(model, &qf);
        forces.body_loads_at(&ws, table.time[f], &mut loads);
        let tau = inverse_dynamics(model, &mut ws, &qf, &qdf, &qddf, &loads);
        for k in 0..n {
            ours[k][f] = tau[k];
        }
    }
    let mut worst = (0.0f64, String::new());
    for k in 0..n {
        let e = max_rel_to_peak(&ours[k], &reference[k], 1e-9);
        if e > worst.0 {
            worst = (e, names[k].clone());
        }
    }
    eprintln!(
        "{suffix}: worst error {:.3e} of peak |tau| ({})",
        worst.0, worst.1
    );
    // Issue bound: 1e-6 of each coordinate's peak |tau|.
    assert!(worst.0 < 1e-6, "worst {:.3e} at {}", worst.0, worst.1);
}
