//! Dynamics of a model with coordinate couplers (`coupler_knee.osim`) against OpenSim 4.6
//! (fixtures from `tools/opensim_coupler_reference.py` in `tests/fixtures/couplers/`).
//!
//! Forward dynamics: `talus_dynamics::forward_dynamics` against Simbody's accelerations with
//! the couplers enforced, at random states on the constraint manifold, with and without
//! generalized forces on every coordinate (`coupler_knee_forward.json`).
//!
//! Inverse dynamics, against the InverseDynamicsTool: OpenSim's tool computes the residual forces ignoring the
//! constraints (`calcResidualForceIgnoringConstraints`), one per coordinate, the dependent
//! (coupled) ones included, and holds coordinates the motion lacks at their defaults, dependent
//! ones too (the couplers are not applied to the motion). talus's ID does the same; checked on
//! - `coupler_knee_motion.mot`: every coordinate, the dependents from the couplers;
//! - `coupler_knee_motion_independent.mot`: the independent coordinates only.

use std::path::PathBuf;

use serde::Deserialize;
use talus_dynamics::{Workspace, forward_dynamics};
use talus_model::Model;
use talus_tools::IdSettings;
use talus_tools::id::IdInput;
use talus_trial::{Loads, Table};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/couplers")
        .join(name)
}

fn model() -> Model {
    talus_osim::load_model(fixture("coupler_knee.osim"))
        .expect("coupler_knee.osim")
        .model
}

/// talus's ID on `motion` against OpenSim's `sto`: per column, the largest difference (N m or
/// N) and that column's peak.
fn compare(motion: &str, sto: &str) -> Vec<(String, f64, f64)> {
    let m = model();
    let coords: Table = talus_io::read_sto(fixture(motion)).expect("motion");
    let loads = Loads::none();
    let settings = IdSettings {
        lowpass_cutoff_hz: -1.0,
        ..Default::default()
    };
    let out = talus_tools::id::run(
        &m,
        &IdInput {
            coordinates: &coords,
            loads: &loads,
        },
        &settings,
    )
    .expect("id");
    let theirs = talus_io::read_sto(fixture(sto)).expect("OpenSim ID");
    let ours = &out.generalized_forces;
    assert_eq!(ours.labels, theirs.labels, "labels");
    assert_eq!(ours.nrows(), theirs.nrows(), "rows");
    let nc = theirs.ncols();
    (0..nc)
        .map(|c| {
            let (mut worst, mut peak) = (0.0f64, 0.0f64);
            for r in 0..theirs.nrows() {
                let b = theirs.data[r * nc + c];
                worst = worst.max((ours.row(r)[c] - b).abs());
                peak = peak.max(b.abs());
            }
            (theirs.labels[c].clone(), worst, peak)
        })
        .collect()
}

fn check(motion: &str, sto: &str) {
    for (label, worst, peak) in compare(motion, sto) {
        eprintln!("{motion}: {label}: max |talus - OpenSim| {worst:.2e} (peak {peak:.3e})");
        // OpenSim writes 8 decimals: 5e-9 of rounding, plus 1e-6 of the column's peak for the
        // splines' and the dynamics' rounding (the gait2354 and ball-free ID parity bound).
        let tol = 5e-9 + 1e-6 * peak;
        assert!(worst < tol, "{label}: {worst:e} > {tol:e}");
    }
}

#[test]
fn id_with_dependents_in_the_motion_equals_opensim() {
    check("coupler_knee_motion.mot", "coupler_knee_id.sto");
}

#[test]
fn id_without_the_dependents_equals_opensim() {
    check(
        "coupler_knee_motion_independent.mot",
        "coupler_knee_id_independent.sto",
    );
}

#[derive(Deserialize)]
struct ForwardReference {
    coordinates: Vec<String>,
    states: Vec<ForwardState>,
}

/// One state, every vector in the order of `coordinates`.
#[derive(Deserialize)]
struct ForwardState {
    q: Vec<f64>,
    u: Vec<f64>,
    tau: Vec<f64>,
    udot: Vec<f64>,
}

#[test]
fn forward_dynamics_equals_simbody_with_the_couplers_enforced() {
    let m = model();
    let text = std::fs::read_to_string(fixture("coupler_knee_forward.json")).expect("fixture");
    let r: ForwardReference = serde_json::from_str(&text).expect("JSON");
    let order: Vec<usize> = r
        .coordinates
        .iter()
        .map(|n| m.find_coordinate(n).expect("coordinate").index())
        .collect();
    let in_q_order = |v: &[f64]| {
        let mut out = vec![0.0; m.nq()];
        for (k, x) in order.iter().zip(v) {
            out[*k] = *x;
        }
        out
    };
    let mut ws = Workspace::new(&m);
    let (mut worst, mut peak) = (0.0f64, 0.0f64);
    for s in &r.states {
        let (q, u, tau) = (in_q_order(&s.q), in_q_order(&s.u), in_q_order(&s.tau));
        let udot = forward_dynamics(&m, &mut ws, &q, &u, &tau, &[]).expect("forward dynamics");
        for (k, want) in order.iter().zip(&s.udot) {
            worst = worst.max((udot[*k] - want).abs());
            peak = peak.max(want.abs());
        }
    }
    eprintln!(
        "forward dynamics vs Simbody: max |talus - OpenSim| {worst:.2e} rad/s^2 or m/s^2 \
         (peak {peak:.3e})"
    );
    // Both solve the same constrained equations (Simbody with constraint multipliers, talus
    // on the reduced C^T M C) to rounding: 2e-13 of the peak measured; 1e-9 of the peak
    // leaves room for the conditioning (a 0.1 kg patella beside an 8 kg thigh).
    assert!(worst < 1e-9 * peak, "accelerations differ by {worst:e}");
}

/// The default pose satisfies a chain of couplers declared dependent-first (OpenSim's
/// assembled default state does): `coupler_knee.osim` with its two couplers swapped.
#[test]
fn default_pose_follows_coupler_chains_in_any_order() {
    let text = std::fs::read_to_string(fixture("coupler_knee.osim")).expect("model");
    let block = |name: &str| {
        let start = text
            .find(&format!("<CoordinateCouplerConstraint name=\"{name}\">"))
            .expect("coupler");
        let end = start
            + text[start..]
                .find("</CoordinateCouplerConstraint>")
                .expect("end");
        &text[start..end + "</CoordinateCouplerConstraint>".len()]
    };
    let (beta, ty) = (block("patella_beta_con"), block("patella_ty_con"));
    let swapped = text
        .replace(beta, "@BETA@")
        .replace(ty, beta)
        .replace("@BETA@", ty);
    assert_ne!(swapped, text);
    let dir = std::env::temp_dir().join(format!("talus_coupler_order_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("coupler_knee_swapped.osim");
    std::fs::write(&path, swapped).expect("write");
    let m = talus_osim::load_model(&path).expect("swapped model").model;
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(
        m.coordinate(m.couplers()[0].dependent).name,
        "pat_ty",
        "declared dependent-first"
    );
    let q = talus_tools::scale::default_pose(&m);
    for cp in m.couplers() {
        let want = cp.function.value(q[cp.independent.index()]);
        // The coupler's own function at the pose: exact.
        assert_eq!(q[cp.dependent.index()], want, "{}", cp.name);
    }
}
