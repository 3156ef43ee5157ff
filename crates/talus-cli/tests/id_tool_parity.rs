//! Tool-level parity: `talus id --setup` against OpenSim 4.6's InverseDynamicsTool output.
//!
//! The bound is 1e-3 of each coordinate's peak |tau| at every frame. The references
//! print 8 decimals, so their own rounding is < 1e-8 N m.

use std::path::Path;

use talus_cli::id_cmd::{IdFlags, compute, job_from};
use talus_testkit::shared_or_skip;

fn compare(ours: &talus_tools::IdOutput, reference: &Path) -> (f64, String) {
    let r = talus_io::read_sto(reference).expect("reference");
    let tau = &ours.generalized_forces;
    assert_eq!(
        r.nrows(),
        tau.nrows(),
        "row count differs from {}",
        reference.display()
    );
    for (f, t) in tau.time.iter().enumerate() {
        // Times print with 8 decimals.
        assert!((t - r.time[f]).abs() < 1e-7, "time {t} vs {}", r.time[f]);
    }
    let mut worst = (0.0, String::new());
    for (k, label) in tau.labels.iter().enumerate() {
        let c = r
            .col_index(label)
            .unwrap_or_else(|| panic!("column {label}"));
        let theirs: Vec<f64> = (0..r.nrows()).map(|f| r.row(f)[c]).collect();
        let mine: Vec<f64> = (0..tau.nrows()).map(|f| tau.row(f)[k]).collect();
        let e = talus_testkit::max_rel_to_peak(&mine, &theirs, 1e-6);
        if e > worst.0 {
            worst = (e, label.clone());
        }
    }
    worst
}

#[test]
fn subject01_walk1_with_grf_matches_opensim() {
    let Some(setup) = shared_or_skip(
        "subject01_walk1_with_grf",
        "data/opensim/subject01_gait2354/subject01_Setup_InverseDynamics.xml",
    ) else {
        return;
    };
    let reference = setup
        .parent()
        .unwrap()
        .join("../reference/subject01_gait2354/subject01_walk1_id_grf.sto");
    let mut results = Vec::new();
    for exact in [false, true] {
        let flags = IdFlags {
            setup: Some(setup.clone()),
            out: Some("unused.sto".into()),
            exact_splines: exact,
            ..Default::default()
        };
        let out = compute(&job_from(&flags).unwrap()).unwrap();
        let (e, at) = compare(&out, &reference);
        eprintln!("walk1 with GRF (exact splines: {exact}): worst {e:.3e} of peak ({at})");
        assert!(e < 1e-3, "{e:.3e} at {at}");
        results.push(out);
    }
    // The interpolating splines equal OpenSim's GCV search to round-off: the two modes agree
    // far below the references' own 8-decimal rounding.
    let mut worst = 0.0f64;
    let (a, b) = (
        &results[0].generalized_forces.data,
        &results[1].generalized_forces.data,
    );
    for (x, y) in a.iter().zip(b) {
        worst = worst.max((x - y).abs() / (1.0 + y.abs()));
    }
    eprintln!("walk1: interpolating vs exact splines, worst {worst:.2e} (relative, floor 1 N m)");
    assert!(worst < 1e-9, "{worst:.2e}");
}

#[test]
fn subject01_walk1_without_loads_matches_opensim() {
    let Some(setup) = shared_or_skip(
        "subject01_walk1_without_loads",
        "data/opensim/subject01_gait2354/subject01_Setup_InverseDynamics.xml",
    ) else {
        return;
    };
    let flags = IdFlags {
        setup: Some(setup.clone()),
        no_external_loads: true,
        out: Some("unused.sto".into()),
        ..Default::default()
    };
    let out = compute(&job_from(&flags).unwrap()).unwrap();
    let reference = setup
        .parent()
        .unwrap()
        .join("../reference/subject01_gait2354/subject01_walk1_id_noloads.sto");
    let (e, at) = compare(&out, &reference);
    eprintln!("walk1 without loads: worst {e:.3e} of peak ({at})");
    assert!(e < 1e-3, "{e:.3e} at {at}");
}

#[test]
fn arm26_matches_opensim_standard() {
    let Some(setup) = shared_or_skip(
        "arm26",
        "data/opensim/arm26/arm26_Setup_InverseDynamics.xml",
    ) else {
        return;
    };
    let flags = IdFlags {
        setup: Some(setup.clone()),
        out: Some("unused.sto".into()),
        ..Default::default()
    };
    let out = compute(&job_from(&flags).unwrap()).unwrap();
    let (e, at) = compare(&out, &setup.with_file_name("std_arm26_InverseDynamics.sto"));
    eprintln!("arm26 vs the repository standard: worst {e:.3e} of peak ({at})");
    assert!(e < 1e-3, "{e:.3e} at {at}");
    // The standard was made by an older OpenSim; OpenSim 4.6 on the same setup:
    let (e46, at46) = compare(
        &out,
        &setup
            .parent()
            .unwrap()
            .join("../reference/arm26/arm26_InverseDynamics.sto"),
    );
    eprintln!("arm26 vs OpenSim 4.6: worst {e46:.3e} of peak ({at46})");
    assert!(e46 < 1e-3, "{e46:.3e} at {at46}");
}
