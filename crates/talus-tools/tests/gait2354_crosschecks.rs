//! Self-consistency of the dynamics on OpenSim's gait2354 model (scaled subject01), where the
//! joints are CustomJoints with spline-driven knee translations and oblique ankle axes.
//! Truths: CRBA = RNEA columns, forward(inverse) = identity, Jacobians and moment arms equal
//! finite differences.

use talus_dynamics::{
    Workspace, forward_dynamics, inverse_dynamics, mass_matrix, path_kinematics, path_length,
    point_jacobian,
};
use talus_model::Model;
use talus_testkit::shared_or_skip;

fn model() -> Option<Model> {
    let p = shared_or_skip(
        "gait2354_crosschecks",
        "data/opensim/reference/subject01_gait2354/subject01_simbody.osim",
    )?;
    Some(talus_osim::load_model(p).expect("model loads").model)
}

/// A walking-like pose inside every coordinate's range, with speeds and accelerations.
fn state(m: &Model, s: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = m.nq();
    let mut q = Vec::with_capacity(n);
    for (k, c) in m.coordinates().iter().enumerate() {
        let (lo, hi) = (c.range[0].max(-1.0), c.range[1].min(1.0));
        let f = 0.5 + 0.4 * ((k as f64 + 1.0) * 1.3 + s).sin();
        q.push(lo + (hi - lo) * f);
    }
    let qd = (0..n).map(|k| 2.0 * ((k as f64) * 0.7 + s).cos()).collect();
    let qdd = (0..n)
        .map(|k| 10.0 * ((k as f64) * 1.1 - s).sin())
        .collect();
    (q, qd, qdd)
}

#[test]
fn crba_equals_rnea_columns_and_forward_inverts_inverse() {
    let Some(m) = model() else { return };
    let n = m.nq();
    let mut ws = Workspace::new(&m);
    for s in [0.0, 1.7, 4.1] {
        let (q, qd, qdd) = state(&m, s);
        let zero = vec![0.0; n];
        let bias = inverse_dynamics(&m, &mut ws, &q, &qd, &zero, &[]).to_vec();
        let mm = mass_matrix(&m, &mut ws, &q).clone();
        for k in 0..n {
            let mut e = zero.clone();
            e[k] = 1.0;
            let col = inverse_dynamics(&m, &mut ws, &q, &qd, &e, &[]).to_vec();
            for i in 0..n {
                // Linear in qdd: equal to round-off relative to the matrix scale.
                assert!(
                    (col[i] - bias[i] - mm[(i, k)]).abs() < 1e-10 * (1.0 + mm.amax()),
                    "M[{i},{k}]"
                );
            }
        }
        let tau = inverse_dynamics(&m, &mut ws, &q, &qd, &qdd, &[]).to_vec();
        let back = forward_dynamics(&m, &mut ws, &q, &qd, &tau, &[]).expect("M is SPD");
        for k in 0..n {
            // Cholesky on a 23x23 M with condition ~1e4: qdd recovered to ~1e-10 of its scale.
            assert!(
                (back[k] - qdd[k]).abs() < 1e-8 * (1.0 + qdd[k].abs()),
                "coordinate {k}: {} vs {}",
                back[k],
                qdd[k]
            );
        }
    }
}

#[test]
fn marker_jacobians_and_muscle_moment_arms_match_finite_differences() {
    let Some(m) = model() else { return };
    let n = m.nq();
    let mut ws = Workspace::new(&m);
    let (q, qd, _) = state(&m, 0.9);
    let h = 1e-6;
    ws.update_positions(&m, &q);
    let jac: Vec<_> = m
        .markers()
        .iter()
        .map(|mk| point_jacobian(&m, &ws, mk.body, &mk.location))
        .collect();
    let kin: Vec<_> = m
        .muscles()
        .iter()
        .map(|mu| path_kinematics(&m, &ws, &mu.path, &q, &qd))
        .collect();
    let mut worst_j = 0.0f64;
    let mut worst_r = 0.0f64;
    for k in 0..n {
        let mut qp = q.clone();
        qp[k] += h;
        ws.update_positions(&m, &qp);
        let xp: Vec<_> = m
            .markers()
            .iter()
            .map(|mk| ws.point_position(mk.body, &mk.location))
            .collect();
        let lp: Vec<_> = m
            .muscles()
            .iter()
            .map(|mu| path_length(&m, &ws, &mu.path, &qp))
            .collect();
        qp[k] -= 2.0 * h;
        ws.update_positions(&m, &qp);
        let xm: Vec<_> = m
            .markers()
            .iter()
            .map(|mk| ws.point_position(mk.body, &mk.location))
            .collect();
        let lm: Vec<_> = m
            .muscles()
            .iter()
            .map(|mu| path_length(&m, &ws, &mu.path, &qp))
            .collect();
        for i in 0..m.markers().len() {
            let fd = (xp[i] - xm[i]) / (2.0 * h);
            worst_j = worst_j.max((fd - jac[i].column(k)).norm());
        }
        for i in 0..m.muscles().len() {
            // Skip a conditional path point switching inside the difference stencil.
            if (lp[i] - lm[i]).abs() > 1e-3 {
                continue;
            }
            let fd = -(lp[i] - lm[i]) / (2.0 * h);
            worst_r = worst_r.max((fd - kin[i].moment_arms[k]).abs());
        }
    }
    eprintln!(
        "gait2354: worst Jacobian error {worst_j:.2e} m/rad, worst moment-arm error {worst_r:.2e} m"
    );
    // Central differences with h = 1e-6 on metre-scale geometry: ~1e-10; splines add ~1e-9.
    assert!(worst_j < 1e-7, "{worst_j:.2e}");
    assert!(worst_r < 1e-7, "{worst_r:.2e}");
}
