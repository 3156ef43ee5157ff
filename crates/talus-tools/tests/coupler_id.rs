//! Inverse dynamics of a model with coordinate couplers against OpenSim 4.6's
//! InverseDynamicsTool (fixtures from `tools/opensim_coupler_reference.py` in
//! `tests/fixtures/couplers/`): OpenSim's tool computes the residual forces ignoring the
//! constraints (`calcResidualForceIgnoringConstraints`), one per coordinate, the dependent
//! (coupled) ones included, and holds coordinates the motion lacks at their defaults, dependent
//! ones too (the couplers are not applied to the motion). talus's ID does the same; checked on
//! - `coupler_knee_motion.mot`: every coordinate, the dependents from the couplers;
//! - `coupler_knee_motion_independent.mot`: the independent coordinates only.

use std::path::PathBuf;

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
