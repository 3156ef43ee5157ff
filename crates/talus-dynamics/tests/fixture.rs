//! Cross-checks of the kinematics and dynamics on a hand-built fixture: a free-floating
//! "pelvis", a CustomJoint "knee" whose translations are splines of the angle (as OpenSim's
//! knee), a pin, a universal joint and a path with conditional and moving points.
//!
//! Truths used: finite differences (Jacobians, velocities, accelerations, moment arms), the
//! identity M udot = ID(q, u, udot) - ID(q, u, 0), forward(inverse) = identity, and the work-
//! energy theorem d(KE)/dt = u . (tau_inertial). The pelvis's free joint has angular-velocity
//! speeds: the motions are given as q(t) and converted with `Model::u_from_qdot` and
//! `Model::udot_from_qddot`, so every finite difference in q or t checks the mobility-space
//! kernels and the conversions together.

use talus_dynamics::{
    BodyLoad, Workspace, forward_dynamics, generalized_forces_to_dq, inverse_dynamics, mass_matrix,
    path_kinematics, path_length, point_forces_to_generalized, point_jacobian,
    point_jacobian_dq_into,
};
use talus_model::{
    AxisSpec, CoordinateSpec, CubicSpline, Function, JointSpec, JointType, Mat3, Model,
    ModelBuilder, MotionType, PathPointSpec, PathSpec, SplineKind, Transform, Vec3,
};

fn inertia(a: f64, b: f64, c: f64, ab: f64) -> Mat3 {
    Mat3::new(a, ab, 0.0, ab, b, 0.0, 0.0, 0.0, c)
}

pub fn fixture() -> Model {
    let mut mb = ModelBuilder::new("fixture");
    mb.add_body(
        "pelvis",
        11.0,
        Vec3::new(-0.07, 0.0, 0.0),
        inertia(0.1, 0.09, 0.06, 0.004),
    );
    mb.add_body(
        "thigh",
        8.0,
        Vec3::new(0.0, -0.17, 0.01),
        inertia(0.12, 0.03, 0.13, -0.002),
    );
    mb.add_body(
        "shank",
        3.5,
        Vec3::new(0.0, -0.18, 0.0),
        inertia(0.05, 0.005, 0.05, 0.001),
    );
    mb.add_body(
        "foot",
        1.2,
        Vec3::new(0.1, -0.03, 0.0),
        inertia(0.001, 0.004, 0.004, 0.0005),
    );
    mb.add_body(
        "toes",
        0.2,
        Vec3::new(0.03, 0.0, 0.01),
        inertia(1e-4, 2e-4, 1e-4, 0.0),
    );
    let c = |n: &str, t| CoordinateSpec::new(n, t);
    let r = MotionType::Rotational;
    let tr = MotionType::Translational;
    mb.add_joint(
        JointSpec::standard(
            "ground_pelvis",
            JointType::Free,
            "ground",
            Transform::identity(),
            "pelvis",
            Transform::identity(),
            vec![
                c("rx", r),
                c("ry", r),
                c("rz", r),
                c("tx", tr),
                c("ty", tr),
                c("tz", tr),
            ],
        )
        .unwrap(),
    );
    // hip: CustomJoint with oblique axes
    mb.add_joint(JointSpec {
        name: "hip".into(),
        joint_type: JointType::Custom,
        parent: "pelvis".into(),
        child: "thigh".into(),
        parent_from_f: Transform::from_opensim([-0.07, -0.066, 0.083], [0.1, -0.2, 0.05]),
        child_from_m: Transform::from_opensim([0.0, 0.01, 0.0], [0.0, 0.3, 0.0]),
        coordinates: vec![c("hip_flex", r), c("hip_add", r), c("hip_rot", r)],
        axes: [
            AxisSpec::driven(Vec3::new(0.0, 0.0, 1.0), 0),
            AxisSpec::driven(Vec3::new(1.0, 0.1, 0.0), 1),
            AxisSpec::driven(Vec3::new(0.0, 1.0, 0.2), 2),
            AxisSpec::zero(Vec3::x()),
            AxisSpec::zero(Vec3::y()),
            AxisSpec::zero(Vec3::z()),
        ],
    });
    let kx = vec![-2.0, -1.2, -0.5, 0.0, 0.3];
    let spline = |ys: Vec<f64>| {
        Function::Spline(CubicSpline::new(SplineKind::Simm, kx.clone(), ys).unwrap())
    };
    mb.add_joint(JointSpec {
        name: "knee".into(),
        joint_type: JointType::Custom,
        parent: "thigh".into(),
        child: "shank".into(),
        parent_from_f: Transform::from_opensim([0.0, -0.4, 0.0], [0.0, 0.0, 0.0]),
        child_from_m: Transform::identity(),
        coordinates: vec![c("knee", r)],
        axes: [
            AxisSpec::zero(Vec3::x()),
            AxisSpec::zero(Vec3::y()),
            AxisSpec::driven(Vec3::z(), 0),
            AxisSpec {
                axis: Vec3::x(),
                coordinate: Some(0),
                function: spline(vec![-0.003, 0.002, 0.004, 0.0, -0.001]),
            },
            AxisSpec {
                axis: Vec3::y(),
                coordinate: Some(0),
                function: spline(vec![-0.42, -0.41, -0.40, -0.396, -0.398]),
            },
            AxisSpec::zero(Vec3::z()),
        ],
    });
    mb.add_joint(
        JointSpec::standard(
            "ankle",
            JointType::Universal,
            "shank",
            Transform::from_opensim([0.0, -0.43, 0.0], [0.2, 0.0, 0.1]),
            "foot",
            Transform::from_opensim([0.0, 0.02, 0.0], [0.0, 0.0, 0.0]),
            vec![c("ank_a", r), c("ank_b", r)],
        )
        .unwrap(),
    );
    mb.add_joint(
        JointSpec::standard(
            "mtp",
            JointType::Pin,
            "foot",
            Transform::from_opensim([0.18, -0.002, 0.001], [-1.7, 0.4, 0.0]),
            "toes",
            Transform::identity(),
            vec![c("mtp", r)],
        )
        .unwrap(),
    );
    mb.add_marker("TOE", "toes", Vec3::new(0.05, 0.01, 0.0), false);
    let pt = |n: &str, b: &str, x: f64, y: f64, z: f64| PathPointSpec::Fixed {
        name: n.into(),
        body: b.into(),
        location: Vec3::new(x, y, z),
    };
    let path = PathSpec {
        points: vec![
            pt("o", "pelvis", -0.1, 0.05, 0.05),
            PathPointSpec::Conditional {
                name: "c".into(),
                body: "thigh".into(),
                location: Vec3::new(0.02, -0.2, 0.03),
                coordinate: "hip_flex".into(),
                range: [-1.0, 0.2],
            },
            PathPointSpec::Moving {
                name: "m".into(),
                body: "shank".into(),
                components: [
                    Some(("knee".into(), spline(vec![0.03, 0.035, 0.04, 0.042, 0.041]))),
                    None,
                    Some((
                        "knee".into(),
                        Function::Linear {
                            slope: 0.01,
                            intercept: 0.002,
                        },
                    )),
                ],
                default: Vec3::new(0.0, -0.02, 0.0),
            },
            pt("i", "foot", -0.05, 0.02, 0.0),
        ],
        wraps: vec![],
    };
    let curve = Function::Spline(
        CubicSpline::new(
            SplineKind::Simm,
            vec![-5.0, 0.998, 0.999, 1.0, 1.1, 1.2, 1.3, 5.0],
            vec![0.0, 0.0, 0.0, 0.0, 0.3, 1.0, 2.0, 40.0],
        )
        .unwrap(),
    );
    mb.add_ligament(
        "lig",
        path.clone(),
        0.5,
        talus_model::LigamentLaw::Curve {
            pcsa_force: 100.0,
            curve,
        },
    );
    mb.add_actuator("act", path, 200.0, [0.0, 1.0]);
    mb.build().unwrap()
}

/// The speeds `u = N(q)^-1 qd` of coordinate rates `qd`.
fn speeds(m: &Model, q: &[f64], qd: &[f64]) -> Vec<f64> {
    let mut u = vec![0.0; m.nq()];
    m.u_from_qdot(q, qd, &mut u);
    u
}

/// The speed derivatives of the motion `q + qd t + qdd t^2 / 2` at t = 0.
fn speed_derivatives(m: &Model, q: &[f64], qd: &[f64], qdd: &[f64]) -> Vec<f64> {
    let mut udot = vec![0.0; m.nq()];
    m.udot_from_qddot(q, qd, qdd, &mut udot);
    udot
}

fn state(seed: f64, n: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let f = |k: usize, s: f64| ((k as f64 + 1.0) * 1.7 + s).sin();
    let q = (0..n).map(|k| 0.6 * f(k, seed)).collect();
    let qd = (0..n).map(|k| 1.3 * f(k, seed + 2.1)).collect();
    let qdd = (0..n).map(|k| 4.0 * f(k, seed + 4.2)).collect();
    (q, qd, qdd)
}

#[test]
fn coordinate_order_is_by_tree_depth() {
    let m = fixture();
    let names: Vec<_> = m.coordinates().iter().map(|c| c.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "rx", "ry", "rz", "tx", "ty", "tz", "hip_flex", "hip_add", "hip_rot", "knee", "ank_a",
            "ank_b", "mtp"
        ]
    );
}

#[test]
fn point_jacobian_and_velocity_match_finite_differences() {
    let m = fixture();
    let mut ws = Workspace::new(&m);
    let n = m.nq();
    for seed in [0.0, 1.0, 2.5] {
        let (q, qd, _) = state(seed, n);
        let toes = m.find_body("toes").unwrap();
        let loc = Vec3::new(0.05, 0.01, -0.02);
        ws.update_positions(&m, &q);
        let mut j = nalgebra::Matrix3xX::zeros(n);
        point_jacobian_dq_into(&m, &ws, toes, &loc, &mut j);
        let ju = point_jacobian(&m, &ws, toes, &loc);
        let u = speeds(&m, &q, &qd);
        ws.update_velocities(&m, &u);
        let v = ws.point_velocity(toes, &loc);
        // The mobility-space Jacobian maps the speeds to the same velocity (rounding only).
        assert!((&ju * nalgebra::DVector::from_vec(u.clone()) - v).norm() < 1e-12);
        let h = 1e-6;
        let mut v_fd = Vec3::zeros();
        for k in 0..n {
            let mut qp = q.clone();
            qp[k] += h;
            ws.update_positions(&m, &qp);
            let xp = ws.point_position(toes, &loc);
            qp[k] -= 2.0 * h;
            ws.update_positions(&m, &qp);
            let xm = ws.point_position(toes, &loc);
            let col = (xp - xm) / (2.0 * h);
            // Central differences at h = 1e-6 on metre-scale geometry: error ~1e-10.
            assert!(
                (col - j.column(k)).norm() < 1e-8,
                "column {k}: fd {col:?} vs {:?}",
                j.column(k)
            );
            v_fd += col * qd[k];
        }
        assert!((v - v_fd).norm() < 1e-8);
    }
}

#[test]
fn point_forces_to_generalized_equals_jacobian_transpose() {
    let m = fixture();
    let mut ws = Workspace::new(&m);
    let n = m.nq();
    for seed in [0.0, 1.0, 2.5] {
        let (q, _, _) = state(seed, n);
        ws.update_positions(&m, &q);
        // One force on every body (ground included: it must contribute nothing), two on one.
        let mut forces = Vec::new();
        for (b, _) in m.bodies().iter().enumerate() {
            let body = talus_model::BodyId(b as _);
            let loc = Vec3::new(0.03 * b as f64, -0.02, 0.01 + 0.005 * seed);
            let f = Vec3::new((b as f64 + seed).sin(), 2.0, -(b as f64).cos());
            forces.push((body, loc, f));
            if b == 2 {
                forces.push((body, -loc, f * -0.5));
            }
        }
        let mut want = nalgebra::DVector::zeros(n);
        for (b, loc, f) in &forces {
            want += point_jacobian(&m, &ws, *b, loc).transpose() * f;
        }
        let at: Vec<_> = forces
            .iter()
            .map(|(b, loc, f)| (*b, ws.point_position(*b, loc), *f))
            .collect();
        let mut tau = vec![f64::NAN; n];
        point_forces_to_generalized(&m, &mut ws, at, &mut tau);
        for k in 0..n {
            // The same sums in another order: rounding only (values ~1).
            assert!(
                (tau[k] - want[k]).abs() < 1e-12,
                "coordinate {k}: {} vs J^T f {}",
                tau[k],
                want[k]
            );
        }
    }
}

#[test]
fn accelerations_match_finite_differences_of_velocities() {
    // Tests the velocity-product terms (Hdot u, the Coriolis part of body accelerations).
    let m = fixture();
    let mut ws = Workspace::new(&m);
    let n = m.nq();
    let (q, qd, qdd) = state(0.7, n);
    let toes = m.find_body("toes").unwrap();
    let loc = Vec3::new(0.05, 0.01, -0.02);
    let vel_at = |ws: &mut Workspace, t: f64| {
        let qt: Vec<f64> = (0..n)
            .map(|k| q[k] + qd[k] * t + 0.5 * qdd[k] * t * t)
            .collect();
        let qdt: Vec<f64> = (0..n).map(|k| qd[k] + qdd[k] * t).collect();
        ws.update_positions(&m, &qt);
        ws.update_velocities(&m, &speeds(&m, &qt, &qdt));
        (ws.point_velocity(toes, &loc), ws.angular_velocity(toes))
    };
    let h = 1e-5;
    let (vp, wp) = vel_at(&mut ws, h);
    let (vm, wm) = vel_at(&mut ws, -h);
    ws.update_positions(&m, &q);
    ws.update_velocities(&m, &speeds(&m, &q, &qd));
    ws.update_accelerations(&m, &speed_derivatives(&m, &q, &qd, &qdd));
    let a = ws.point_acceleration(toes, &loc);
    let al = ws.angular_acceleration(toes);
    // Central difference in time, h = 1e-5 s: truncation ~h^2 * dddx ~ 1e-8.
    assert!((a - (vp - vm) / (2.0 * h)).norm() < 1e-6, "{a:?}");
    assert!((al - (wp - wm) / (2.0 * h)).norm() < 1e-6, "{al:?}");
}

#[test]
fn mass_matrix_equals_rnea_columns_and_is_spd() {
    let m = fixture();
    let mut ws = Workspace::new(&m);
    let n = m.nq();
    let (q, qd, qdd) = state(1.3, n);
    let base = inverse_dynamics(&m, &mut ws, &q, &qd, &vec![0.0; n], &[]).to_vec();
    let full = inverse_dynamics(&m, &mut ws, &q, &qd, &qdd, &[]).to_vec();
    let mm = mass_matrix(&m, &mut ws, &q).clone();
    let mq = &mm * nalgebra::DVector::from_vec(qdd.clone());
    for k in 0..n {
        // Linear in qdd: equal to round-off (1e-12 relative to the largest entry).
        assert!(
            (full[k] - base[k] - mq[k]).abs() < 1e-10 * (1.0 + mq.amax()),
            "row {k}"
        );
    }
    assert!((&mm - mm.transpose()).amax() < 1e-12);
    assert!(mm.clone().cholesky().is_some());
}

#[test]
fn forward_then_inverse_is_identity() {
    let m = fixture();
    let mut ws = Workspace::new(&m);
    let n = m.nq();
    let (q, qd, _) = state(2.2, n);
    let tau: Vec<f64> = (0..n).map(|k| (k as f64 * 0.37).cos() * 5.0).collect();
    let load = BodyLoad {
        body: m.find_body("foot").unwrap(),
        force: Vec3::new(10.0, 300.0, -5.0),
        point: Vec3::new(0.1, -0.9, 0.05),
        torque: Vec3::new(0.0, 1.5, 0.0),
    };
    let qdd = forward_dynamics(&m, &mut ws, &q, &qd, &tau, &[load])
        .unwrap()
        .to_vec();
    let back = inverse_dynamics(&m, &mut ws, &q, &qd, &qdd, &[load]);
    for k in 0..n {
        // Cholesky solve of a well-conditioned 13x13 system: round-off ~1e-12 N m.
        assert!(
            (back[k] - tau[k]).abs() < 1e-9,
            "coordinate {k}: {} vs {}",
            back[k],
            tau[k]
        );
    }
}

#[test]
fn power_of_inertial_forces_is_rate_of_kinetic_energy() {
    // Work-energy: d/dt (1/2 u' M u) = u . tau_inertial (no gravity, no loads), along the
    // motion q(t) = q + qd t + qdd t^2 / 2 with u(t) = N(q(t))^-1 qd(t).
    let mut m = fixture();
    m.gravity = Vec3::zeros();
    let mut ws = Workspace::new(&m);
    let n = m.nq();
    let (q, qd, qdd) = state(0.4, n);
    let u = speeds(&m, &q, &qd);
    let udot = speed_derivatives(&m, &q, &qd, &qdd);
    let tau = inverse_dynamics(&m, &mut ws, &q, &u, &udot, &[]).to_vec();
    let power: f64 = tau.iter().zip(&u).map(|(a, b)| a * b).sum();
    let ke = |ws: &mut Workspace, t: f64| {
        let qt: Vec<f64> = (0..n)
            .map(|k| q[k] + qd[k] * t + 0.5 * qdd[k] * t * t)
            .collect();
        let qdt: Vec<f64> = (0..n).map(|k| qd[k] + qdd[k] * t).collect();
        let ut = nalgebra::DVector::from_vec(speeds(&m, &qt, &qdt));
        let mm = mass_matrix(&m, ws, &qt).clone();
        0.5 * ut.dot(&(&mm * &ut))
    };
    let h = 1e-5;
    let dke = (ke(&mut ws, h) - ke(&mut ws, -h)) / (2.0 * h);
    // Central difference, h = 1e-5: ~1e-8 relative.
    assert!(
        (dke - power).abs() < 1e-6 * (1.0 + power.abs()),
        "{dke} vs {power}"
    );
}

#[test]
fn static_gravity_torque_is_weight_times_lever_arm() {
    // A single pendulum: tau = -m g x_com for a pin about z at the origin (known answer).
    let mut mb = ModelBuilder::new("pendulum");
    mb.add_body(
        "rod",
        2.0,
        Vec3::new(0.0, -0.5, 0.0),
        Mat3::identity() * 0.01,
    );
    mb.add_joint(
        JointSpec::standard(
            "pin",
            JointType::Pin,
            "ground",
            Transform::identity(),
            "rod",
            Transform::identity(),
            vec![CoordinateSpec::new("th", MotionType::Rotational)],
        )
        .unwrap(),
    );
    let m = mb.build().unwrap();
    let mut ws = Workspace::new(&m);
    let th = 0.3f64;
    let tau = inverse_dynamics(&m, &mut ws, &[th], &[0.0], &[0.0], &[])[0];
    // COM at (0.5 sin th, -0.5 cos th); gravity torque about z = x * (-m g); holding torque = +m g x.
    let expect = 2.0 * 9.80665 * 0.5 * th.sin();
    assert!((tau - expect).abs() < 1e-12, "{tau} vs {expect}");
}

#[test]
fn moment_arms_are_minus_dl_dq() {
    // In mobility space r = -N^T dL/dq; generalized_forces_to_dq turns it back into -dL/dq.
    let m = fixture();
    let mut ws = Workspace::new(&m);
    let n = m.nq();
    let lig = &m.ligaments()[0];
    for seed in [0.0, 0.9, 3.0] {
        let (mut q, qd, _) = state(seed, n);
        q[6] = -0.3; // keep the conditional point's switching coordinate away from its bounds
        ws.update_positions(&m, &q);
        let mut pk = path_kinematics(&m, &ws, &lig.path, &q, &speeds(&m, &q, &qd));
        assert!((pk.length - path_length(&m, &ws, &lig.path, &q)).abs() < 1e-15);
        generalized_forces_to_dq(&m, &ws, &mut pk.moment_arms);
        let h = 1e-6;
        let mut speed_fd = 0.0;
        for k in 0..n {
            let mut qp = q.clone();
            qp[k] += h;
            ws.update_positions(&m, &qp);
            let lp = path_length(&m, &ws, &lig.path, &qp);
            qp[k] -= 2.0 * h;
            ws.update_positions(&m, &qp);
            let lm = path_length(&m, &ws, &lig.path, &qp);
            let d = (lp - lm) / (2.0 * h);
            // Central differences: ~1e-10 m/rad.
            assert!(
                (pk.moment_arms[k] + d).abs() < 1e-8,
                "coordinate {k}: {} vs {}",
                pk.moment_arms[k],
                -d
            );
            speed_fd += d * qd[k];
        }
        assert!((pk.speed - speed_fd).abs() < 1e-8);
    }
}

#[test]
fn kinetic_energy_from_speeds_is_the_sum_over_bodies() {
    // 1/2 u' M u (CRBA) against sum_b 1/2 m |v_com|^2 + 1/2 w' I_ground w with each body's
    // velocity from the velocities stage (the free pelvis's u is its angular velocity in F).
    let m = fixture();
    let mut ws = Workspace::new(&m);
    let n = m.nq();
    for seed in [0.3, 1.9] {
        let (q, qd, _) = state(seed, n);
        let u = speeds(&m, &q, &qd);
        let mm = mass_matrix(&m, &mut ws, &q).clone();
        let uv = nalgebra::DVector::from_vec(u.clone());
        let ke_m = 0.5 * uv.dot(&(&mm * &uv));
        ws.update_positions(&m, &q);
        ws.update_velocities(&m, &u);
        let mut ke = 0.0;
        for (b, body) in m.bodies().iter().enumerate().skip(1) {
            let id = talus_model::BodyId(b as u32);
            let v = ws.point_velocity(id, &body.com);
            let w = ws.angular_velocity(id);
            let r = ws.pose(id).r;
            let i_ground = r * body.inertia * r.transpose();
            ke += 0.5 * body.mass * v.norm_squared() + 0.5 * w.dot(&(i_ground * w));
        }
        // Two summations of the same energy (~10 J): rounding ~1e-14 J.
        assert!((ke - ke_m).abs() < 1e-11 * ke.max(1.0), "{ke} vs {ke_m}");
    }
}
