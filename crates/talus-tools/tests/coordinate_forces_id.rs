//! Coordinate forces in inverse dynamics against OpenSim 4.6's InverseDynamicsTool (fixtures
//! from `tools/opensim_coordinate_forces_reference.py` in `tests/fixtures/coordinate_forces/`):
//! a hip-knee-slider model with CoordinateLimitForces on a rotational coordinate (OpenSim's
//! per-degree properties) and on a translational one, and SpringGeneralizedForces, two in the
//! ForceSet and two under `<components>`; a smooth motion drives every limit force through
//! both limits and their transitions.
//! * the generalized forces with OpenSim's default setup (`Muscles` excluded: every
//!   coordinate force applies) equal OpenSim's to 1e-6 of each column's peak;
//! * each force's own generalized force (`IdOutput::coordinate_forces`), summed per
//!   coordinate, equals the difference of OpenSim's results with and without the forces;
//! * excluding one by name, or `All`, leaves it out;
//! * opensim-core's models with CoordinateLimitForces (the ankle-spring gait model, the
//!   Matlab passive walker with its contacts off in OpenSim; a toy model with a
//!   PointToPointSpring, its contact and bushing off), read from a checkout at
//!   `TALUS_OPENSIM_CORE` (skipped with the reason printed without it): equal to 1e-6 of peak
//!   on a motion sweeping each limited coordinate beyond both limits.
//!
//! No shared data needed.

use std::path::PathBuf;

use talus_model::Model;
use talus_tools::IdSettings;
use talus_tools::id::{IdInput, IdOutput};
use talus_trial::{Loads, Table};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/coordinate_forces")
        .join(name)
}

fn model() -> Model {
    talus_osim::load_model(fixture("coordinate_forces.osim"))
        .expect("coordinate_forces.osim")
        .model
}

fn id(m: &Model, exclude: &[&str]) -> IdOutput {
    id_on(m, "coordinate_forces_motion.mot", exclude)
}

fn id_on(m: &Model, motion: &str, exclude: &[&str]) -> IdOutput {
    let coords: Table = talus_io::read_sto(fixture(motion)).expect("motion");
    let settings = IdSettings {
        lowpass_cutoff_hz: -1.0,
        forces_to_exclude: exclude.iter().map(|s| s.to_string()).collect(),
        ..Default::default()
    };
    talus_tools::id::run(
        m,
        &IdInput {
            coordinates: &coords,
            loads: &Loads::none(),
        },
        &settings,
    )
    .expect("id")
}

/// Per column of `theirs`: label, largest |ours - theirs|, peak |theirs|.
fn compare(ours: &Table, theirs: &Table) -> Vec<(String, f64, f64)> {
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

/// talus's ID of `m` on the motion against OpenSim's `<stem>_id.sto` (1e-6 of peak), and the
/// coordinate forces' shares, summed per coordinate, against OpenSim's `<stem>_id_off.sto`
/// minus `<stem>_id.sto`; every coordinate a force acts on is engaged (> 1 N m or N).
fn check_coordinate_forces(m: &Model, stem: &str) {
    let out = id(m, &["Muscles"]);
    let theirs = talus_io::read_sto(fixture(&format!("{stem}_id.sto"))).expect("OpenSim ID");
    for (label, worst, peak) in compare(&out.generalized_forces, &theirs) {
        eprintln!("{stem}: {label}: max |talus - OpenSim| {worst:.2e} (peak {peak:.3e})");
        // OpenSim prints 8 decimals; 1e-6 of the peak is the bar (issue 13).
        assert!(worst <= 1e-6 * peak, "{label}: {worst:e} of peak {peak:e}");
    }

    // Each force's share: OpenSim without the forces minus with them is, per coordinate, the
    // sum of the coordinate forces on it (tau = ... - tau_forces).
    let off = talus_io::read_sto(fixture(&format!("{stem}_id_off.sto"))).expect("OpenSim off");
    let shares = out.coordinate_forces.as_ref().expect("coordinate forces");
    let mut sums = Table::new(theirs.labels.clone());
    sums.time = theirs.time.clone();
    sums.data = vec![0.0; theirs.data.len()];
    let nc = theirs.ncols();
    let mut acted_on = vec![false; nc];
    for (j, name) in shares.labels.iter().enumerate() {
        let f = m
            .coordinate_forces()
            .iter()
            .find(|f| &f.name == name)
            .expect("force");
        let c = f.coordinate.index();
        acted_on[c] = true;
        for r in 0..shares.nrows() {
            sums.data[r * nc + c] += shares.row(r)[j];
        }
    }
    let mut want = off.clone();
    for (w, t) in want.data.iter_mut().zip(&theirs.data) {
        *w -= t;
    }
    for (c, (label, worst, peak)) in compare(&sums, &want).into_iter().enumerate() {
        eprintln!(
            "{stem}: {label}: coordinate forces vs OpenSim's difference {worst:.2e} (peak {peak:.3e})"
        );
        // Two printed results subtracted: 1e-8 rounding each.
        assert!(
            worst <= 2e-8 + 1e-6 * peak,
            "{label}: {worst:e} of peak {peak:e}"
        );
        assert!(
            !acted_on[c] || peak > 1.0,
            "{label}: the motion does not engage its forces"
        );
    }
}

#[test]
fn coordinate_forces_equal_inverse_dynamics_tool() {
    let m = model();
    assert_eq!(
        m.coordinate_forces().len(),
        4,
        "two in the ForceSet, two in <components>"
    );
    check_coordinate_forces(&m, "coordinate_forces");
}

#[test]
fn expression_based_coordinate_forces_equal_inverse_dynamics_tool() {
    // Two ExpressionBasedCoordinateForces (Lepton's grammar: powers, sin, step, max, abs,
    // a unary minus before a power), one in the ForceSet, one under <components>.
    let m = talus_osim::load_model(fixture("expression_forces.osim"))
        .expect("expression_forces.osim")
        .model;
    assert_eq!(m.coordinate_forces().len(), 2);
    check_coordinate_forces(&m, "expression_forces");
}

#[test]
fn excluded_coordinate_forces_are_left_out() {
    let m = model();
    let all = id(&m, &["Muscles"]);
    let named = id(&m, &["knee_spring"]);
    let shares = named.coordinate_forces.as_ref().expect("three left");
    assert_eq!(
        shares.labels,
        ["hip_flex_LimitForce", "foot_limit", "hip_spring"]
    );
    let knee = m.find_coordinate("knee_angle").expect("knee").index();
    let full = all.coordinate_forces.as_ref().expect("four");
    let j = full
        .labels
        .iter()
        .position(|l| l == "knee_spring")
        .expect("knee_spring");
    for r in 0..full.nrows() {
        let d = named.generalized_forces.row(r)[knee] - all.generalized_forces.row(r)[knee];
        // Without the spring, ID's torque no longer subtracts it: tau rises by its share.
        assert!(
            (d - full.row(r)[j]).abs() <= 1e-9 * (1.0 + d.abs()),
            "row {r}"
        );
    }
    assert!(id(&m, &["All"]).coordinate_forces.is_none());
}

#[test]
fn opensim_core_models_equal_inverse_dynamics_tool() {
    let Some(root) = std::env::var_os("TALUS_OPENSIM_CORE").map(PathBuf::from) else {
        eprintln!("SKIP opensim-core models: set TALUS_OPENSIM_CORE to a checkout of opensim-core");
        return;
    };
    for name in [
        "opensim-core_subject01_adjusted_spring",
        "opensim-core_WalkerModel",
        "opensim-core_bouncing_block_30000",
    ] {
        let meta: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(fixture(&format!("{name}.json"))).expect("fixture"),
        )
        .expect("JSON");
        let path = root.join(meta["model"].as_str().expect("model"));
        if !path.is_file() {
            eprintln!("SKIP {}: not found", path.display());
            continue;
        }
        let m = talus_osim::load_model(&path).expect("model").model;
        assert!(
            !m.coordinate_forces().is_empty() || !m.point_springs().is_empty(),
            "{name}"
        );
        let motion = format!("{name}_motion.mot");
        let out = id_on(&m, &motion, &["Muscles"]);
        let theirs = talus_io::read_sto(fixture(&format!("{name}_id.sto"))).expect("OpenSim ID");
        // Without the coordinate forces, talus's result moves by more than print precision:
        // the motion engages them.
        let bare = id_on(&m, &motion, &["All"]);
        let engaged = compare(&bare.generalized_forces, &theirs)
            .iter()
            .map(|c| c.1)
            .fold(0.0, f64::max);
        assert!(engaged > 1e-3, "{name}: forces not engaged ({engaged:e})");
        for (label, worst, peak) in compare(&out.generalized_forces, &theirs) {
            eprintln!("{name}: {label}: max |talus - OpenSim| {worst:.2e} (peak {peak:.3e})");
            // OpenSim prints 8 decimals; 1e-6 of the peak is the bar (issue 13).
            assert!(
                worst <= 1e-6 * peak,
                "{name} {label}: {worst:e} of peak {peak:e}"
            );
        }
        eprintln!("{name}: without its coordinate forces and springs up to {engaged:.3e} off");
    }
}

/// talus's ID of `m` (its body-load forces: `n` of them, their shares by `shares`) against
/// OpenSim's `<stem>_id.sto` to 1e-6 of peak, and the shares, summed over the forces, against
/// OpenSim's `<stem>_id_off.sto` minus `<stem>_id.sto`, every coordinate engaged.
fn check_load_forces(m: &Model, stem: &str, n: usize, shares: fn(&IdOutput) -> Option<&Table>) {
    let out = id_on(m, "coordinate_forces_motion.mot", &["Muscles"]);
    let theirs = talus_io::read_sto(fixture(&format!("{stem}_id.sto"))).expect("OpenSim ID");
    for (label, worst, peak) in compare(&out.generalized_forces, &theirs) {
        eprintln!("{stem}: {label}: max |talus - OpenSim| {worst:.2e} (peak {peak:.3e})");
        // OpenSim prints 8 decimals; 1e-6 of the peak is the bar (issue 13).
        assert!(worst <= 1e-6 * peak, "{label}: {worst:e} of peak {peak:e}");
    }
    // The forces' shares (J^T F), summed, are OpenSim's without-minus-with.
    let off = talus_io::read_sto(fixture(&format!("{stem}_id_off.sto"))).expect("OpenSim off");
    let shares = shares(&out).expect("shares");
    let nc = theirs.ncols();
    assert_eq!(shares.ncols(), n * nc);
    let mut sums = off.clone();
    let mut want = off.clone();
    for r in 0..sums.nrows() {
        for c in 0..nc {
            sums.data[r * nc + c] = (0..n).map(|k| shares.row(r)[k * nc + c]).sum();
            want.data[r * nc + c] -= theirs.data[r * nc + c];
        }
    }
    for (label, worst, peak) in compare(&sums, &want) {
        eprintln!("{stem}: {label}: shares vs OpenSim's difference {worst:.2e} (peak {peak:.3e})");
        // Two printed results subtracted: 1e-8 rounding each.
        assert!(
            worst <= 2e-8 + 1e-6 * peak,
            "{label}: {worst:e} of peak {peak:e}"
        );
        assert!(peak > 1.0, "{label}: the forces do not act on it");
    }
}

#[test]
fn point_to_point_springs_equal_inverse_dynamics_tool() {
    // Two PointToPointSprings on the same chain (ground -> shank in the ForceSet, thigh ->
    // foot under <components>), same motion.
    let m = talus_osim::load_model(fixture("point_springs.osim"))
        .expect("point_springs.osim")
        .model;
    assert_eq!(m.point_springs().len(), 2);
    check_load_forces(&m, "point_springs", 2, |o| o.point_springs.as_ref());
    let ground_shank = id_on(&m, "coordinate_forces_motion.mot", &["thigh_foot"]);
    let only = ground_shank.point_springs.as_ref().expect("one left");
    assert!(only.labels.iter().all(|l| l.starts_with("ground_shank:")));
}

#[test]
fn prescribed_forces_equal_inverse_dynamics_tool() {
    // Two PrescribedForces: force and torque in the shank's frame at a point in the shank
    // (ForceSet); force in ground at a point in ground on the foot (<components>).
    let m = talus_osim::load_model(fixture("prescribed_forces.osim"))
        .expect("prescribed_forces.osim")
        .model;
    assert_eq!(m.prescribed_forces().len(), 2);
    check_load_forces(&m, "prescribed_forces", 2, |o| o.prescribed_forces.as_ref());
}
