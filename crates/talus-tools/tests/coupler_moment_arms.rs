//! Moment arms where paths cross bodies moved by coupled coordinates, against OpenSim 4.6's
//! `Muscle.computeMomentArm` (fixtures from `tools/opensim_coupler_reference.py` in
//! `tests/fixtures/couplers/`): at random poses, every muscle about every coordinate,
//! independent and dependent (coupled), on
//! - `coupler_knee.osim`, built by that script: a chain of two couplers with slopes other than
//!   1 (a spline and a polynomial), a knee whose translations follow its angle;
//! - the Rajagopal-family models, read from the folder of `TALUS_RAJAGOPAL` (a Rajagopal
//!   `.osim` or its folder; not in the repository), skipped with a printed reason without it.
//!
//! Each check goes through `talus analyze` (the poses as the rows of a motion) and through the
//! dynamics kernels directly, and prints the largest difference before the couplers are
//! applied (the partial derivatives `-dL/dq` with every other coordinate held still) and after.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use talus_dynamics::{Coupling, Workspace, path_kinematics_into};
use talus_model::Model;
use talus_tools::analyze::{AnalyzeInput, AnalyzeSettings};
use talus_trial::Table;

/// What the script writes per model.
#[derive(Deserialize)]
struct Reference {
    model: String,
    coordinates: Vec<String>,
    dependent: HashMap<String, String>,
    /// OpenSim's moment arms at or below this (m) are not in the file (zero).
    zero: f64,
    poses: Vec<Pose>,
}

#[derive(Deserialize)]
struct Pose {
    /// Per coordinate of `coordinates` (rad or m).
    q: Vec<f64>,
    muscles: HashMap<String, MuscleRef>,
}

#[derive(Deserialize)]
struct MuscleRef {
    length: f64,
    arms: HashMap<String, f64>,
}

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/couplers")
        .join(name)
}

fn reference(name: &str) -> Reference {
    let text = std::fs::read_to_string(fixture(name)).expect("fixture");
    serde_json::from_str(&text).expect("fixture JSON")
}

/// The largest differences to OpenSim, each `[about independent, about dependent
/// coordinates]`: the partial derivatives, along the constraint; and of lengths.
#[derive(Debug, Default)]
struct Worst {
    partial: [f64; 2],
    along: [f64; 2],
    length: f64,
    compared: usize,
}

/// `q` of a pose in the model's q order.
fn pose_q(model: &Model, r: &Reference, pose: &Pose) -> Vec<f64> {
    let mut q = vec![f64::NAN; model.nq()];
    for (name, v) in r.coordinates.iter().zip(&pose.q) {
        let c = model
            .find_coordinate(name)
            .expect("coordinate of the fixture");
        q[c.index()] = *v;
    }
    assert!(q.iter().all(|v| v.is_finite()), "every coordinate posed");
    q
}

/// OpenSim's moment arm of `muscle` about coordinate `k` at a pose (0 where not written).
fn theirs(model: &Model, m: &MuscleRef, k: usize) -> f64 {
    m.arms
        .get(&model.coordinates()[k].name)
        .copied()
        .unwrap_or(0.0)
}

/// The dynamics kernels at every pose: partial moment arms, then along the constraint.
fn kernels(model: &Model, r: &Reference) -> Worst {
    let mut ws = Workspace::new(model);
    let mut coupling = Coupling::new(model);
    assert!(coupling.error().is_none(), "{:?}", coupling.error());
    let zero = vec![0.0; model.nq()];
    let mut arms = vec![0.0; model.nq()];
    let dependent: Vec<bool> = model
        .coordinates()
        .iter()
        .map(|c| r.dependent.contains_key(&c.name))
        .collect();
    let mut w = Worst::default();
    for pose in &r.poses {
        let q = pose_q(model, r, pose);
        ws.update_positions(model, &q);
        coupling.update(model, &q);
        for mu in model.muscles() {
            let m = &pose.muscles[&mu.name];
            let (length, _) = path_kinematics_into(model, &ws, &mu.path, &q, &zero, &mut arms);
            w.length = w.length.max((length - m.length).abs());
            for (k, a) in arms.iter().enumerate() {
                let d = &mut w.partial[usize::from(dependent[k])];
                *d = d.max((a - theirs(model, m, k)).abs());
            }
            coupling.moment_arms_along(&mut arms);
            for (k, a) in arms.iter().enumerate() {
                let d = &mut w.along[usize::from(dependent[k])];
                *d = d.max((a - theirs(model, m, k)).abs());
                w.compared += 1;
            }
        }
    }
    w
}

/// `talus analyze` on the poses as the rows of a motion (1 s apart; the interpolating
/// splines pass through the rows): its moment-arm tables against OpenSim.
fn through_analyze(model: &Model, r: &Reference) -> f64 {
    let labels = r.coordinates.clone();
    let time: Vec<f64> = (0..r.poses.len()).map(|i| i as f64).collect();
    let data: Vec<f64> = r.poses.iter().flat_map(|p| p.q.iter().copied()).collect();
    let mut table = Table::new(labels);
    table.time = time;
    table.data = data;
    table.meta.in_degrees = Some(false);
    let out = talus_tools::analyze::run(
        model,
        &AnalyzeInput {
            coordinates: &table,
        },
        &AnalyzeSettings::default(),
    )
    .expect("analyze");
    let mut worst = 0.0f64;
    for (k, (name, t)) in out.moment_arms.iter().enumerate() {
        assert_eq!(name, &model.coordinates()[k].name);
        for (i, pose) in r.poses.iter().enumerate() {
            for (e, mname) in out.names.iter().enumerate() {
                let ours = t.row(i)[e];
                worst = worst.max((ours - theirs(model, &pose.muscles[mname], k)).abs());
            }
        }
    }
    worst
}

fn check(path: &Path, r: &Reference) {
    let model = talus_osim::load_model(path).expect("model").model;
    assert_eq!(model.muscles().len(), r.poses[0].muscles.len(), "muscles");
    for (dep, ind) in &r.dependent {
        let cp = model
            .couplers()
            .iter()
            .find(|c| model.coordinate(c.dependent).name == *dep)
            .expect("coupler of the fixture");
        assert_eq!(&model.coordinate(cp.independent).name, ind, "{dep}");
    }
    let w = kernels(&model, r);
    let analyzed = through_analyze(&model, r);
    eprintln!(
        "{}: {} moment arms at {} poses; max |talus - OpenSim| about independent / dependent \
         coordinates: partial derivatives {:.3e} / {:.3e}, along the constraint {:.3e} / \
         {:.3e} (through analyze, all: {:.3e}) m or m/m; lengths {:.3e} m",
        r.model,
        w.compared,
        r.poses.len(),
        w.partial[0],
        w.partial[1],
        w.along[0],
        w.along[1],
        analyzed,
        w.length
    );
    let along = w.along[0].max(w.along[1]);
    assert!(w.compared > 0, "nothing compared");
    // Straight segments and OpenSim's own wrapping: lengths agree to rounding (1e-14 m in the
    // opensim-core sweep); 1e-12 m leaves room for long paths.
    assert!(w.length < 1e-12, "lengths differ by {:e} m", w.length);
    // The requirement: 1e-9 m. OpenSim's values below `zero` (1e-13 m) are written as 0,
    // within that. The largest difference, 2.2e-10 m/m on the synthetic model, is about
    // `pat_ty`, the end of a two-coupler chain whose factor c is ~0.005: OpenSim divides by
    // its projected speed (`projectU` to a tolerance of 1e-10), and its arms about `pat_ty`
    // are off from its own arms about `knee_angle` times 1/c by the same ~1e-11 relative,
    // while talus's arms about `knee_angle` equal OpenSim's to 1e-15 m.
    assert!(r.zero < 1e-9);
    assert!(along < 1e-9, "moment arms differ by {along:e} m");
    // Through the splines of analyze: the interpolating quintic passes through the rows to
    // rounding (~1e-15 rad), moment arms move by less than 1e-12 m for that.
    assert!(
        analyzed < 1e-9,
        "analyze's moment arms differ by {analyzed:e} m"
    );
}

#[test]
fn synthetic_coupler_chain_equals_compute_moment_arm() {
    let r = reference("coupler_knee_arms.json");
    check(&fixture("coupler_knee.osim"), &r);
}

/// The folder of the Rajagopal models, or `None` with the reason printed.
fn rajagopal_dir() -> Option<PathBuf> {
    let Some(p) = std::env::var_os("TALUS_RAJAGOPAL").map(PathBuf::from) else {
        eprintln!("SKIP Rajagopal models: set TALUS_RAJAGOPAL to Rajagopal2016.osim or its folder");
        return None;
    };
    Some(if p.is_dir() {
        p
    } else {
        p.parent().map(Path::to_path_buf).unwrap_or_default()
    })
}

#[test]
fn rajagopal_models_equal_compute_moment_arm() {
    let Some(dir) = rajagopal_dir() else { return };
    for name in ["Rajagopal2016_arms.json"] {
        let r = reference(name);
        let path = dir.join(&r.model);
        if !path.is_file() {
            eprintln!("SKIP {}: not in {}", r.model, dir.display());
            continue;
        }
        check(&path, &r);
    }
}
