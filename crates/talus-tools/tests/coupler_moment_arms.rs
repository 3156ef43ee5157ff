//! Moment arms where paths cross bodies moved by coupled coordinates, against OpenSim 4.6's
//! `Muscle.computeMomentArm` (fixtures from `tools/opensim_coupler_reference.py` in
//! `tests/fixtures/couplers/`): at random poses, every muscle about every coordinate,
//! independent and dependent (coupled), on
//! - `coupler_knee.osim`, built by that script: a chain of two couplers with slopes other than
//!   1 (a spline and a polynomial), a knee whose translations follow its angle;
//! - the Rajagopal-family models, read from the folder of `TALUS_RAJAGOPAL` (a Rajagopal
//!   `.osim` or its folder; not in the repository), skipped with a printed reason without it;
//! - eight models of opensim-core with couplers and muscles (gait models with coupled knee
//!   translations and patellae, OpenSim's own moment-arm tests with constraints), read from a
//!   checkout of opensim-core at `TALUS_OPENSIM_CORE` (measured at commit 0435b081), skipped
//!   likewise;
//! - opensim-core's models whose muscles are declared under `<components>` (the Moco 2-D
//!   walking model; fixtures from `tools/opensim_components_reference.py` in
//!   `tests/fixtures/components/`), no couplers: lengths and partial derivatives.
//!
//! Each check goes through `talus analyze` (the poses as the rows of a motion) and through the
//! dynamics kernels directly, and prints the largest difference before the couplers are
//! applied (the partial derivatives `-dL/dq` with every other coordinate held still) and after.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use talus_dynamics::{Coupling, Workspace, path_kinematics_into, path_length};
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
    /// Coordinates about which OpenSim's moment arm is not a number (a dependent whose
    /// coupler's slope is 0 at the pose).
    nan: Vec<String>,
}

fn fixture(name: &str) -> PathBuf {
    fixture_in("couplers", name)
}

fn fixture_in(dir: &str, name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(dir)
        .join(name)
}

fn reference(name: &str) -> Reference {
    reference_at(&fixture(name))
}

fn reference_at(path: &Path) -> Reference {
    let text = std::fs::read_to_string(path).expect("fixture");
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
    /// Moment arms not a number (OpenSim's too: `diff`).
    nan: usize,
    /// Moment arms about a dependent coordinate whose factor is 0, where OpenSim's is a
    /// number made of rounding (not compared).
    undetermined: usize,
    /// The largest difference over its [`tolerance`].
    excess: f64,
    /// talus's moment arms, `[(pose * muscles + muscle) * nq + k]`.
    ours: Vec<f64>,
}

/// The tolerance of a moment arm `r` about a coordinate with coupling factor `c` on a chain
/// whose factors have squared norm `t2` (`sum c_j^2`, the root's 1 included), the path's
/// partial moment arms summing to `g1` (`sum_j |g_j|`, every coordinate): 1e-9 m (the
/// requirement), plus OpenSim's rounding about a dependent coordinate. OpenSim lights up that
/// coordinate's speed, projects it onto the chain's tangent (Simbody's `projectU`, unit
/// weights in these models), which leaves it `u_k = c^2 / t2`, and divides every speed by
/// it: the speeds' rounding (~eps, on every coordinate, the chain's and the others') becomes
/// `t2 eps / c^2` in the coupling vector, `t2 eps / c^2 (|r| + g1)` in the moment arm.
/// Measured: OpenSim's arms about PathOnConstrainedBodyMomentArmTest's `pat_ty_r` (c =
/// 1.6e-7, |r| ~ 3e5 m/m) differ from its arms about the knee divided by c by 2.2e-2 relative
/// (predicted 1.8e-2), about BothLegs22's `tp_r3` (c = 1.5e-5) by 2.4e-7, about the synthetic
/// `pat_ty` (c ~ 0.005) by 1e-11; talus's arms about the independent coordinates equal
/// OpenSim's to 1e-14 m. Ten times the prediction for the accumulation of rounding.
fn tolerance(r: f64, c: f64, t2: f64, g1: f64) -> f64 {
    1e-9 + (r.abs() + g1) * 10.0 * f64::EPSILON * t2 / (c * c)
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
    let name = &model.coordinates()[k].name;
    if m.nan.contains(name) {
        return f64::NAN;
    }
    m.arms.get(name).copied().unwrap_or(0.0)
}

/// `|a - b|`, 0 where both are not a number (infinite where one is).
fn diff(a: f64, b: f64) -> f64 {
    match (a.is_nan(), b.is_nan()) {
        (true, true) => 0.0,
        (false, false) => (a - b).abs(),
        _ => f64::INFINITY,
    }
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
                let b = theirs(model, m, k);
                if !b.is_nan() {
                    *d = d.max((a - b).abs());
                }
            }
            let g1: f64 = arms.iter().map(|g| g.abs()).sum();
            coupling.moment_arms_along(&mut arms);
            let chains = coupling.chains().expect("couplers honoured");
            let mut t2 = vec![0.0; model.nq()];
            for (k, c) in coupling.factors().iter().enumerate() {
                t2[chains[k]] += c * c;
            }
            for (k, a) in arms.iter().enumerate() {
                let b = theirs(model, m, k);
                if a.is_nan() && !b.is_nan() {
                    // c = 0: OpenSim's projected speed is 0 up to rounding, and its quotient
                    // rounding over rounding (NaN only where the rounding is exactly 0).
                    assert_eq!(coupling.factors()[k], 0.0, "{} about {k}", mu.name);
                    w.undetermined += 1;
                    continue;
                }
                let e = diff(*a, b);
                let d = &mut w.along[usize::from(dependent[k])];
                *d = d.max(e);
                let tol = tolerance(*a, coupling.factors()[k], t2[chains[k]], g1);
                // Both NaN: e = 0 (and the tolerance NaN).
                let ratio = if e == 0.0 { 0.0 } else { e / tol };
                assert!(!ratio.is_nan(), "{} about {k}: {a} vs {b}", mu.name);
                w.excess = w.excess.max(ratio);
                w.compared += 1;
                w.nan += usize::from(a.is_nan());
            }
            w.ours.extend_from_slice(&arms);
        }
    }
    w
}

/// `talus analyze` on the poses as the rows of a motion (1 s apart; the interpolating
/// splines pass through the rows): the largest difference of its moment-arm tables to the
/// kernels' (`ours`, as in [`Worst`]), relative to `max(1, |r|)`. About a coordinate whose
/// moment arms are not a number at some pose, analyze writes none (zeros, no file) and warns.
fn through_analyze(model: &Model, r: &Reference, ours: &[f64]) -> f64 {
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
    let (nq, nm) = (model.nq(), model.muscles().len());
    let warnings = out.warning_lines();
    let mut worst = 0.0f64;
    for (k, (name, t)) in out.moment_arms.iter().enumerate() {
        assert_eq!(name, &model.coordinates()[k].name);
        let warned = warnings
            .iter()
            .any(|w| w.contains(&format!("moment arms about '{name}' are not defined")));
        if ours.iter().skip(k).step_by(nq).any(|v| v.is_nan()) {
            assert!(warned, "no warning about {name}: {warnings:?}");
            assert!(t.data.iter().all(|v| *v == 0.0), "{name} written");
            continue;
        }
        assert!(!warned, "{name} warned");
        for i in 0..r.poses.len() {
            for (e, mname) in out.names.iter().enumerate() {
                let mi = model
                    .muscles()
                    .iter()
                    .position(|m| &m.name == mname)
                    .expect("a muscle");
                let b = ours[(i * nm + mi) * nq + k];
                worst = worst.max((t.row(i)[e] - b).abs() / b.abs().max(1.0));
            }
        }
    }
    worst
}

/// An OpenSim-independent truth for the moment arms about coupled coordinates: central
/// differences along each coupler chain (its root moved by `+-h`, the dependents from the
/// couplers, `Coupling::satisfy`), `r_k = -(L(+h) - L(-h)) / (q_k(+h) - q_k(-h))`, against
/// `ours` (as in [`Worst`]). Returns the largest difference over its tolerance, and the
/// number of arms compared. The tolerance is `1e-7 / |c_k|` plus `1e-6 |r|` (differences of
/// lengths ~0.5 m over 2h = 2e-6: rounding 1e-10 m per unit of the root; truncation h^2 ~
/// 1e-12 relative), plus the rounding of the difference of `q_k`, `4 eps (|q_k+| + |q_k-|) /
/// |q_k+ - q_k-|` relative (it is `2 h c_k`, ~1e-13 where a coupler is nearly flat). Paths
/// without wrap objects only: a wrapped path's moment arm is, in OpenSim as in talus, `J^T`
/// of its wrapped points' forces, which differs from the derivative of its length (by up to
/// 1e-2 m on Rajagopal2016's gastrocnemii, where talus equals OpenSim to 1e-14 m).
fn finite_differences(model: &Model, r: &Reference, ours: &[f64]) -> (f64, usize) {
    const H: f64 = 1e-6;
    let mut ws = Workspace::new(model);
    let mut coupling = Coupling::new(model);
    let (nq, nm) = (model.nq(), model.muscles().len());
    let chains = coupling.chains().expect("couplers honoured").to_vec();
    let mut members = vec![0usize; nq];
    for c in &chains {
        members[*c] += 1;
    }
    let (mut excess, mut compared) = (0.0f64, 0usize);
    for (pi, pose) in r.poses.iter().enumerate() {
        let q = pose_q(model, r, pose);
        coupling.update(model, &q);
        let factors = coupling.factors().to_vec();
        for root in 0..nq {
            let dependent = model
                .couplers()
                .iter()
                .any(|c| c.enforced && c.dependent.index() == root);
            if members[chains[root]] < 2 || dependent {
                continue;
            }
            let side = |s: f64, ws: &mut Workspace| {
                let mut qs = q.clone();
                qs[root] += s * H;
                coupling.satisfy(model, &mut qs);
                ws.update_positions(model, &qs);
                let l: Vec<f64> = model
                    .muscles()
                    .iter()
                    .map(|m| path_length(model, ws, &m.path, &qs))
                    .collect();
                (qs, l)
            };
            let ((qp, lp), (qm, lm)) = (side(1.0, &mut ws), side(-1.0, &mut ws));
            for k in (0..nq).filter(|&k| chains[k] == chains[root] && factors[k] != 0.0) {
                for mi in (0..nm).filter(|&mi| model.muscles()[mi].path.wraps.is_empty()) {
                    let fd = -(lp[mi] - lm[mi]) / (qp[k] - qm[k]);
                    let a = ours[(pi * nm + mi) * nq + k];
                    let dq = qp[k] - qm[k];
                    let tol = 1e-7 / factors[k].abs()
                        + 1e-6 * a.abs()
                        + a.abs() * 4.0 * f64::EPSILON * (qp[k].abs() + qm[k].abs()) / dq.abs();
                    excess = excess.max((fd - a).abs() / tol);
                    compared += 1;
                }
            }
        }
    }
    (excess, compared)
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
    let analyzed = through_analyze(&model, r, &w.ours);
    let (fd_excess, fd_compared) = finite_differences(&model, r, &w.ours);
    eprintln!(
        "{}: {fd_compared} moment arms about coupler chains against central differences \
         along the chain: largest difference {fd_excess:.2e} of the tolerance",
        r.model
    );
    // Models without couplers (the components fixtures) have no chain to difference along.
    assert!(fd_compared > 0 || r.dependent.is_empty(), "no chain");
    assert!(
        fd_excess < 1.0,
        "finite differences: {fd_excess:.2} of the tolerance"
    );
    eprintln!(
        "{}: {} moment arms ({} NaN as OpenSim's, {} NaN where OpenSim's is rounding) at {} \
         poses; max |talus - OpenSim| about \
         independent / dependent coordinates: partial derivatives {:.3e} / {:.3e}, along the \
         constraint {:.3e} / {:.3e} m or m/m (analyze vs the kernels: {:.1e} relative); lengths \
         {:.3e} m",
        r.model,
        w.compared,
        w.nan,
        w.undetermined,
        r.poses.len(),
        w.partial[0],
        w.partial[1],
        w.along[0],
        w.along[1],
        analyzed,
        w.length
    );

    assert!(w.compared > 0, "nothing compared");
    // Straight segments and OpenSim's own wrapping: lengths agree to rounding (1e-14 m in the
    // opensim-core sweep); 1e-12 m leaves room for long paths.
    assert!(w.length < 1e-12, "lengths differ by {:e} m", w.length);
    // `tolerance`: 1e-9 m, and OpenSim's projection error about dependent coordinates.
    // OpenSim's values below `zero` (1e-13 m) are written as 0, within that.
    assert!(r.zero < 1e-9);
    assert!(
        w.excess < 1.0,
        "moment arms differ by {:.2} of the tolerance",
        w.excess
    );
    // Through the splines of analyze: the interpolating quintic passes through the rows to
    // rounding (~1e-15 rad); moment arms move by far less than 1e-9 of themselves for that.
    assert!(
        analyzed < 1e-9,
        "analyze's moment arms differ by {analyzed:e} relative"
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

/// The fixtures of opensim-core's models in `tests/fixtures/<dir>` (`opensim-core_*_arms.json`).
fn opensim_core_fixtures(dir: &str) -> Vec<PathBuf> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(fixture_in(dir, ""))
        .expect("fixtures")
        .map(|e| e.expect("entry").path())
        .filter(|p| {
            let n = p.file_name().and_then(|n| n.to_str()).unwrap_or_default();
            n.starts_with("opensim-core_") && n.ends_with("_arms.json")
        })
        .collect();
    paths.sort();
    paths
}

/// Checks every opensim-core fixture of `tests/fixtures/<dir>` against its model, read from a
/// checkout of opensim-core at `TALUS_OPENSIM_CORE` (skipped with the reason printed without).
fn check_opensim_core(dir: &str) {
    let Some(root) = std::env::var_os("TALUS_OPENSIM_CORE").map(PathBuf::from) else {
        eprintln!("SKIP opensim-core models: set TALUS_OPENSIM_CORE to a checkout of opensim-core");
        return;
    };
    let paths = opensim_core_fixtures(dir);
    assert!(!paths.is_empty(), "no opensim-core fixtures in {dir}");
    for p in paths {
        let r = reference_at(&p);
        let path = root.join(&r.model);
        if !path.is_file() {
            eprintln!("SKIP {}: not in {}", r.model, root.display());
            continue;
        }
        check(&path, &r);
    }
}

/// opensim-core's models with couplers and muscles (the list in the script): the Rajagopal
/// family, gait models whose knee translations and patella are coupled, and OpenSim's own
/// moment-arm tests with constraints (moving path points on coupled coordinates; a dependent
/// whose coupler's slope is 0, not a number as OpenSim's).
#[test]
fn opensim_core_models_equal_compute_moment_arm() {
    check_opensim_core("couplers");
}

/// opensim-core's models whose muscles are declared under `<components>`, not in the
/// `ForceSet` (fixtures from `tools/opensim_components_reference.py` in
/// `tests/fixtures/components/`: the Moco 2-D walking model's 18 DeGroote-Fregly muscles).
/// Before talus read forces from `<components>`, the model had no muscle and this failed on
/// the muscle count.
#[test]
fn opensim_core_component_forces_equal_compute_moment_arm() {
    check_opensim_core("components");
}
