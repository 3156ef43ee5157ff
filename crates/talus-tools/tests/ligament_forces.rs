//! Ligament generalized forces against the strain energy: a ligament of tension `T(L)` stores
//! `E(q) = integral from L0 to L(q) of T(l) dl`, and the generalized force it applies is
//! `tau_k = -dE/dq_k`. Here `-dE/dq_k` is a central difference of E over `q_k +- h`, E's
//! difference being the integral of T between the two path lengths (Gauss-Legendre), with the
//! lengths from `path_length`: independent of the analytic moment arms the tool uses. On the
//! thesis' 8-DOF foot (36 ligaments, polynomial law) at poses that stretch many ligaments.
//! Also: the sum over ligaments is the total, and inverse dynamics subtracts exactly the
//! tool's total.

use talus_dynamics::{Workspace, ligament_tension, path_length};
use talus_foot::{Dof, FootOptions, Sides};
use talus_model::Model;
use talus_tools::id::{IdInput, IdSettings};
use talus_tools::ligament_forces::{LigamentForcesInput, LigamentForcesSettings};
use talus_trial::{Loads, Table, Trajectory};

fn foot() -> Model {
    talus_foot::build_foot(&FootOptions {
        sides: Sides::Right,
        ..FootOptions::with_dof(Dof::Eight)
    })
    .expect("foot model")
}

/// Poses (rad or m, q order): the default pose and four that bend every foot joint.
fn poses(model: &Model) -> Vec<Vec<f64>> {
    let q0 = model.default_q();
    let foot: Vec<usize> = model
        .coordinates()
        .iter()
        .enumerate()
        .filter(|(_, c)| c.name.ends_with("_r") && !c.name.starts_with("shank"))
        .map(|(k, _)| k)
        .collect();
    assert_eq!(foot.len(), 8, "the eight foot DOF");
    (0..5)
        .map(|p| {
            let mut q = q0.clone();
            for (i, &k) in foot.iter().enumerate() {
                let sign = if (i + p) % 2 == 0 { 1.0 } else { -1.0 };
                q[k] += sign * 0.08 * p as f64;
            }
            q
        })
        .collect()
}

/// `integral from a to b of T(l) dl` by 5-point Gauss-Legendre (T is a polynomial of low
/// degree in l between the two nearby lengths, where it is smooth).
/// Bound (m) on a windlass band's moment arm against -dL/dq: talus-foot's `WRAPPED_FD`
/// (measured 7.8e-4 m at poses up to 1 rad from neutral on every foot coordinate).
const WRAPPED_FD: f64 = 1e-3;

fn tension_integral(lig: &talus_model::Ligament, a: f64, b: f64) -> f64 {
    const X: [f64; 5] = [
        0.0,
        -0.538_469_310_105_683,
        0.538_469_310_105_683,
        -0.906_179_845_938_664,
        0.906_179_845_938_664,
    ];
    const W: [f64; 5] = [
        0.568_888_888_888_889,
        0.478_628_670_499_366,
        0.478_628_670_499_366,
        0.236_926_885_056_189,
        0.236_926_885_056_189,
    ];
    let (m, r) = (0.5 * (a + b), 0.5 * (b - a));
    r * X
        .iter()
        .zip(W)
        .map(|(x, w)| w * ligament_tension(lig, m + r * x))
        .sum::<f64>()
}

fn trajectory(model: &Model, qs: &[Vec<f64>]) -> Trajectory {
    let (labels, units) = talus_tools::motion::model_coordinates(model);
    let time = (0..qs.len()).map(|i| i as f64 * 0.01).collect();
    Trajectory::new(labels, units, time, qs.concat()).expect("trajectory")
}

#[test]
fn generalized_forces_are_minus_the_strain_energy_gradient() {
    let model = foot();
    let qs = poses(&model);
    let traj = trajectory(&model, &qs);
    let out = talus_tools::ligament_forces::run(
        &model,
        &LigamentForcesInput { trajectory: &traj },
        &LigamentForcesSettings {
            per_ligament: true,
            ..LigamentForcesSettings::default()
        },
    )
    .expect("ligament forces");
    let nl = model.ligaments().len();
    let nq = model.nq();
    assert_eq!(out.tension.ncols(), nl);
    assert_eq!(out.per_ligament.len(), nl);
    let taut = out.tension.data.iter().filter(|t| **t > 1.0).count();
    assert!(
        taut >= 20,
        "{taut} ligament-poses above 1 N: the test exercises the law"
    );
    // Only the foot's own coordinates (pins and custom joints): the shank's free joint is
    // parametrised elsewhere.
    let foot_k: Vec<usize> = (0..nq)
        .filter(|&k| !model.coordinates()[k].name.starts_with("shank"))
        .collect();
    let h = 1e-6;
    let mut ws = Workspace::new(&model);
    let mut worst = 0.0f64;
    let mut worst_wrapped = 0.0f64;
    let mut peak = 0.0f64;
    for (f, q) in qs.iter().enumerate() {
        for (l, lig) in model.ligaments().iter().enumerate() {
            let per = out.per_ligament[l].row(f);
            for &k in &foot_k {
                let mut qp = q.clone();
                let mut qm = q.clone();
                qp[k] += h;
                qm[k] -= h;
                ws.update_positions(&model, &qp);
                let lp = path_length(&model, &ws, &lig.path, &qp);
                ws.update_positions(&model, &qm);
                let lm = path_length(&model, &ws, &lig.path, &qm);
                let fd = -tension_integral(lig, lm, lp) / (2.0 * h);
                if lig.path.wraps.is_empty() {
                    worst = worst.max((per[k] - fd).abs());
                } else {
                    // A windlass band over its cylinder: OpenSim's 3D cylinder tangent points
                    // (an axial-slide heuristic, which talus reproduces) are not exact tangents
                    // away from the plane normal to the cylinder, so the moment arm departs from
                    // -dL/dq by up to WRAPPED_FD (talus-foot tests/foot_model.rs).
                    let t = out.tension.row(f)[l];
                    worst_wrapped = worst_wrapped.max((per[k] - fd).abs());
                    assert!(
                        (per[k] - fd).abs() <= t * WRAPPED_FD + 1e-8,
                        "frame {f} {}: {} vs {fd} (T {t} N)",
                        lig.name,
                        per[k]
                    );
                }
                peak = peak.max(fd.abs());
            }
        }
        // The total is the sum over ligaments, in model order (exact: the same additions).
        for k in 0..nq {
            let sum = (0..nl).fold(0.0, |s, l| s + out.per_ligament[l].row(f)[k]);
            assert_eq!(out.generalized_forces.row(f)[k], sum, "frame {f}, q {k}");
        }
    }
    eprintln!(
        "ligament tau vs -dE/dq: worst {worst:.3e} N m (wrapped bands {worst_wrapped:.3e} N m), peak {peak:.3} N m"
    );
    assert!(peak > 1.0, "the ligaments apply real moments");
    // Central differences with h = 1e-6 rad: truncation ~ h^2 |d3E/dq3| ~ 1e-10 N m; rounding
    // of the lengths ~ T * 1e-16 m / 1e-6 ~ 1e-8 N m for T ~ 100 N. A moment arm of the wrong
    // sign or frame would be off by the moment itself (> 1 N m).
    assert!(worst < 1e-5 * peak.max(1.0), "worst {worst} N m");
}

#[test]
fn inverse_dynamics_subtracts_the_tools_ligament_forces() {
    let model = foot();
    let qs = poses(&model);
    // A coordinates table holding the poses (10 ms apart, radians), as ID reads a .mot.
    let (labels, _) = talus_tools::motion::model_coordinates(&model);
    let mut coords = Table::new(labels);
    coords.meta.in_degrees = Some(false);
    for (i, q) in qs.iter().cycle().take(12).enumerate() {
        coords.push_row(i as f64 * 0.01, q).expect("row");
    }
    let loads = Loads::none();
    let input = IdInput {
        coordinates: &coords,
        loads: &loads,
    };
    let with = talus_tools::id::run(&model, &input, &IdSettings::default()).expect("id");
    let without = talus_tools::id::run(
        &model,
        &input,
        &IdSettings {
            forces_to_exclude: vec!["Muscles".into(), "Ligaments".into()],
            ..IdSettings::default()
        },
    )
    .expect("id without ligaments");
    assert!(without.ligament_forces.is_none());
    let lig = with.ligament_forces.as_ref().expect("ligaments applied");
    let tool = talus_tools::ligament_forces::run(
        &model,
        &LigamentForcesInput {
            trajectory: &with.trajectory,
        },
        &LigamentForcesSettings::default(),
    )
    .expect("ligament forces");
    // Exact: ID uses the tool's kernel on the same poses.
    assert_eq!(lig.data, tool.generalized_forces.data);
    for (a, (b, l)) in with
        .generalized_forces
        .data
        .iter()
        .zip(without.generalized_forces.data.iter().zip(&lig.data))
    {
        // Exact: tau_with = tau_without - tau_ligaments, one subtraction of the same numbers.
        assert_eq!(*a, b - l);
    }
}
