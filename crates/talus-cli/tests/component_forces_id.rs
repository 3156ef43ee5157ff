//! `talus id` on opensim-core's Moco 2-D walking model (`2D_gait.osim`), whose forces are all
//! declared under `<components>` (18 DeGroote-Fregly muscles, four SmoothSphereHalfSpaceForce
//! contacts, a CoordinateActuator), against OpenSim 4.6's InverseDynamicsTool on a smooth
//! motion (fixtures of `tools/opensim_component_forces_id.py` in `tests/fixtures/components/`):
//! * with every force of the model switched off, OpenSim's result is what talus computes
//!   (gravity and inertia): equal to 1e-6 of peak;
//! * with OpenSim's default setup (`Muscles` excluded), OpenSim's tool still applies all 23
//!   forces (its `forces_to_exclude` reaches the `ForceSet` only) and its result differs from
//!   talus's by kilonewtons: `talus id` warns once, naming them.
//!
//! The model is read from a checkout of opensim-core at `TALUS_OPENSIM_CORE` (skipped with the
//! reason printed without it).

mod common;
use common::{talus, temp_dir};
use std::path::PathBuf;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/components")
        .join(name)
}

fn model() -> Option<PathBuf> {
    let Some(root) = std::env::var_os("TALUS_OPENSIM_CORE").map(PathBuf::from) else {
        eprintln!("SKIP 2D_gait: set TALUS_OPENSIM_CORE to a checkout of opensim-core");
        return None;
    };
    let p = root.join("OpenSim/Examples/Moco/example2DWalking/2D_gait.osim");
    if !p.is_file() {
        eprintln!("SKIP 2D_gait: {} not found", p.display());
        return None;
    }
    Some(p)
}

/// Largest |a - b| over the columns of `b` (matched by label) and the peak |b|.
fn max_diff(a: &talus_io::Table, b: &talus_io::Table) -> (f64, f64) {
    assert_eq!(a.nrows(), b.nrows(), "rows");
    let (mut diff, mut peak) = (0.0f64, 0.0f64);
    for label in b.labels.iter().filter(|l| *l != "time") {
        let x = a
            .column(label)
            .unwrap_or_else(|| panic!("no column {label}"));
        let y = b.column(label).expect("column");
        for (p, q) in x.iter().zip(&y) {
            diff = diff.max((p - q).abs());
            peak = peak.max(q.abs());
        }
    }
    (diff, peak)
}

#[test]
fn id_names_the_component_forces_opensim_applies() {
    let Some(model) = model() else { return };
    let d = temp_dir("component_forces_id", "id");
    let out = d.join("id.sto");
    let motion = fixture("2D_gait_motion.mot");
    let (code, _, err) = talus(&[
        "id",
        "--model",
        model.to_str().expect("UTF-8"),
        "--coordinates",
        motion.to_str().expect("UTF-8"),
        "--out",
        out.to_str().expect("UTF-8"),
    ]);
    assert_eq!(code, 0, "{err}");
    let ours = talus_io::read_sto(&out).expect("talus output");

    let bare = talus_io::read_sto(fixture("2D_gait_id_no_component_forces.sto")).expect("fixture");
    let (diff, peak) = max_diff(&ours, &bare);
    eprintln!("2D_gait, forces off in OpenSim: max |talus - OpenSim| {diff:.3e} (peak {peak:.1})");
    // OpenSim prints 8 decimals (5e-9 absolute); 1e-6 of peak is the bar.
    assert!(diff < 1e-6 * peak, "{diff:e} of peak {peak}");

    let default = talus_io::read_sto(fixture("2D_gait_id_default.sto")).expect("fixture");
    let (added, _) = max_diff(&default, &bare);
    eprintln!("2D_gait, OpenSim's default setup adds up to {added:.1} N or N m");
    // The contacts and muscles OpenSim keeps: far beyond print precision.
    assert!(added > 100.0, "{added}");

    let warned: Vec<&str> = err.lines().filter(|l| l.contains("left out")).collect();
    assert_eq!(warned.len(), 1, "{err}");
    let w = warned[0];
    assert!(w.contains("23 force(s) left out"), "{w}");
    for named in [
        "SmoothSphereHalfSpaceForce 'contactHeel_r'",
        "CoordinateActuator 'lumbarAct'",
        "DeGrooteFregly2016Muscle 'hamstrings_r'",
        "under <components>",
    ] {
        assert!(w.contains(named), "{named} not in {w}");
    }
    // Named once by the loader too, not twice.
    let contact = err
        .lines()
        .filter(|l| l.contains("contactHeel_r") && l.contains("not modelled"))
        .count();
    assert_eq!(contact, 1, "{err}");
}

#[test]
fn id_warns_of_component_forces_it_excludes_and_opensim_keeps() {
    // talus-tools' coordinate-force model: two of its four forces are under <components>.
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../talus-tools/tests/fixtures/coordinate_forces");
    let d = temp_dir("component_forces_id", "exclude_all");
    let out = d.join("id.sto");
    let (code, _, err) = talus(&[
        "id",
        "--model",
        dir.join("coordinate_forces.osim").to_str().expect("UTF-8"),
        "--coordinates",
        dir.join("coordinate_forces_motion.mot")
            .to_str()
            .expect("UTF-8"),
        "--exclude",
        "All",
        "--out",
        out.to_str().expect("UTF-8"),
    ]);
    assert_eq!(code, 0, "{err}");
    let w: Vec<&str> = err
        .lines()
        .filter(|l| l.contains("still applies"))
        .collect();
    assert_eq!(w.len(), 1, "{err}");
    assert!(
        w[0].contains("CoordinateLimitForce 'foot_limit'")
            && w[0].contains("SpringGeneralizedForce 'hip_spring'")
            && !w[0].contains("knee_spring"),
        "{}",
        w[0]
    );
}

#[test]
fn inspect_lists_the_forces_id_computes() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../talus-tools/tests/fixtures/coordinate_forces");
    for (file, want) in [
        ("coordinate_forces.osim", "CoordinateLimitForce foot_limit"),
        ("point_springs.osim", "PointToPointSpring thigh_foot"),
        ("prescribed_forces.osim", "PrescribedForce foot_pull"),
        (
            "expression_forces.osim",
            "ExpressionBasedCoordinateForce foot_expr",
        ),
    ] {
        let (code, out, err) = talus(&["inspect", dir.join(file).to_str().expect("UTF-8")]);
        assert_eq!(code, 0, "{err}");
        let line = out
            .lines()
            .map(|l| l.split_whitespace().collect::<Vec<_>>().join(" "))
            .find(|l| l.starts_with(want));
        assert!(line.is_some(), "{want} not in\n{out}");
    }
}
