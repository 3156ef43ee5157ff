//! Forward dynamics with coordinate couplers.
//!
//! Model: a chain of three pins (tilted axes) hanging from ground with a fourth pin branch,
//! coupled `q2 = f(q1)` (a cubic polynomial) and `q3 = g(q2)` (a SimmSpline), so q1 drives a
//! chain of two couplers; q4 is independent. Vectors written `[q1, q2, q3, q4]` in the test
//! are permuted into the model's q order (by tree depth: q1, q2, q4, q3).
//!
//! Truths used: inverse dynamics (forward(inverse(udot)) = udot for accelerations that satisfy
//! the couplers), and Lagrange's equations of the reduced system written with finite
//! differences: with `q(s)` the coordinates as functions of the independent ones `s`,
//! `m(s) = C^T M C`, `V(s)` the potential energy, `m sdd + (dm/dt) sd - 1/2 d(sd' m sd)/ds +
//! dV/ds = C^T tau`.

use talus_dynamics::{
    ForwardDynamicsError, Workspace, forward_dynamics, inverse_dynamics, mass_matrix,
};
use talus_model::{
    CoordinateSpec, CubicSpline, Function, JointSpec, JointType, Mat3, Model, ModelBuilder,
    MotionType, SplineKind, Transform, Vec3,
};

fn pin(name: &str, parent: &str, child: &str, at: Vec3, tilt: f64) -> JointSpec {
    JointSpec::standard(
        name,
        JointType::Pin,
        parent,
        Transform::from_opensim(at.into(), [tilt, 0.0, 0.0]),
        child,
        Transform::identity(),
        vec![CoordinateSpec::new(
            format!("q_{name}"),
            MotionType::Rotational,
        )],
    )
    .expect("pin")
}

fn f12() -> Function {
    Function::Polynomial(vec![0.1, -0.4, 0.7, 0.2])
}

fn f23() -> Function {
    Function::Spline(
        CubicSpline::new(
            SplineKind::Simm,
            vec![-2.0, -1.0, 0.0, 1.0, 2.0],
            vec![-0.5, -0.6, 0.1, 0.9, 1.0],
        )
        .expect("spline"),
    )
}

/// The coupled model; `enforced` sets both couplers' flag.
fn coupled(enforced: bool) -> Model {
    let mut mb = ModelBuilder::new("coupled");
    let inertia = |a: f64| Mat3::new(a, 0.001, 0.0, 0.001, 0.5 * a, 0.0, 0.0, 0.0, a);
    mb.add_body("l1", 2.0, Vec3::new(0.02, -0.2, 0.01), inertia(0.03));
    mb.add_body("l2", 1.5, Vec3::new(0.0, -0.18, -0.02), inertia(0.02));
    mb.add_body("l3", 0.8, Vec3::new(0.01, -0.1, 0.0), inertia(0.005));
    mb.add_body("l4", 0.6, Vec3::new(0.05, 0.0, 0.0), inertia(0.002));
    mb.add_joint(pin("j1", "ground", "l1", Vec3::zeros(), 0.0));
    mb.add_joint(pin("j2", "l1", "l2", Vec3::new(0.0, -0.4, 0.0), 0.2));
    mb.add_joint(pin("j3", "l2", "l3", Vec3::new(0.0, -0.35, 0.0), -0.1));
    mb.add_joint(pin("j4", "l1", "l4", Vec3::new(0.03, -0.1, 0.0), 0.4));
    // Listed child-first on purpose: the plan orders the chain itself.
    mb.add_coupler("c23", "q_j2", "q_j3", f23(), enforced);
    mb.add_coupler("c12", "q_j1", "q_j2", f12(), enforced);
    mb.build().expect("model")
}

/// Model q index of `q1..q4`.
const ORDER: [usize; 4] = [0, 1, 3, 2];

/// `[q1, q2, q3, q4]` in the model's q order.
fn model_order(v: [f64; 4]) -> Vec<f64> {
    let mut out = vec![0.0; 4];
    for (i, k) in ORDER.into_iter().enumerate() {
        out[k] = v[i];
    }
    out
}

/// Coordinates and speeds of the independent ones `(s1, s4)` and their rates.
fn state(s: [f64; 2], sd: [f64; 2]) -> (Vec<f64>, Vec<f64>) {
    let (q2, d12, _) = f12().eval(s[0]);
    let (q3, d23, _) = f23().eval(q2);
    let q = model_order([s[0], q2, q3, s[1]]);
    let u = model_order([sd[0], d12 * sd[0], d23 * d12 * sd[0], sd[1]]);
    (q, u)
}

/// Coordinate accelerations of independent accelerations `sdd` (the couplers' second
/// derivatives along the motion).
fn accelerations(s: [f64; 2], sd: [f64; 2], sdd: [f64; 2]) -> Vec<f64> {
    let (q2, d12, dd12) = f12().eval(s[0]);
    let (_, d23, dd23) = f23().eval(q2);
    let q2d = d12 * sd[0];
    let q2dd = d12 * sdd[0] + dd12 * sd[0] * sd[0];
    model_order([sdd[0], q2dd, d23 * q2dd + dd23 * q2d * q2d, sdd[1]])
}

/// The coupling matrix `C = dq/ds` (4 x 2, rows in model order).
fn coupling(s: [f64; 2]) -> nalgebra::Matrix4x2<f64> {
    let (q2, d12, _) = f12().eval(s[0]);
    let (_, d23, _) = f23().eval(q2);
    let c1 = model_order([1.0, d12, d23 * d12, 0.0]);
    let c2 = model_order([0.0, 0.0, 0.0, 1.0]);
    nalgebra::Matrix4x2::from_fn(|i, j| if j == 0 { c1[i] } else { c2[i] })
}

fn tau() -> Vec<f64> {
    vec![3.0, -1.5, 0.7, 0.4]
}

#[test]
fn q_order_is_by_tree_depth() {
    let m = coupled(true);
    for (i, name) in ["q_j1", "q_j2", "q_j3", "q_j4"].into_iter().enumerate() {
        assert_eq!(m.find_coordinate(name).map(|c| c.index()), Some(ORDER[i]));
    }
}

#[test]
fn forward_inverts_inverse_on_the_constraint() {
    let m = coupled(true);
    let mut ws = Workspace::new(&m);
    for (s, sd, sdd) in [
        ([0.3, -0.2], [1.1, 0.4], [2.0, -3.0]),
        ([-0.8, 0.9], [-0.5, 1.7], [-1.0, 0.5]),
    ] {
        let (q, u) = state(s, sd);
        let udot = accelerations(s, sd, sdd);
        let t = inverse_dynamics(&m, &mut ws, &q, &u, &udot, &[]).to_vec();
        let back = forward_dynamics(&m, &mut ws, &q, &u, &t, &[]).expect("SPD");
        for k in 0..4 {
            // Cholesky of a well-conditioned 2x2 reduced system: rounding ~1e-14.
            assert!(
                (back[k] - udot[k]).abs() < 1e-10,
                "coordinate {k}: {} vs {}",
                back[k],
                udot[k]
            );
        }
    }
}

/// Potential energy of gravity (J): `-sum m g . c`.
fn potential(m: &Model, ws: &mut Workspace, q: &[f64]) -> f64 {
    ws.update_positions(m, q);
    m.bodies()
        .iter()
        .enumerate()
        .skip(1)
        .map(|(b, body)| {
            let c = ws.point_position(talus_model::BodyId(b as u32), &body.com);
            -body.mass * m.gravity.dot(&c)
        })
        .sum()
}

/// Reduced mass matrix `C^T M C` at the independent coordinates `s`.
fn reduced_mass(m: &Model, ws: &mut Workspace, s: [f64; 2]) -> nalgebra::Matrix2<f64> {
    let (q, _) = state(s, [0.0, 0.0]);
    let mm = mass_matrix(m, ws, &q);
    let mm = nalgebra::Matrix4::from_fn(|i, j| mm[(i, j)]);
    let c = coupling(s);
    c.transpose() * mm * c
}

#[test]
fn forward_dynamics_satisfies_lagranges_equations_of_the_reduced_system() {
    let m = coupled(true);
    let mut ws = Workspace::new(&m);
    let s = [0.4, -0.3];
    let sd = nalgebra::Vector2::new(0.9, -1.2);
    let (q, u) = state(s, [sd[0], sd[1]]);
    let udot = forward_dynamics(&m, &mut ws, &q, &u, &tau(), &[])
        .expect("SPD")
        .to_vec();
    let sdd = nalgebra::Vector2::new(udot[ORDER[0]], udot[ORDER[3]]);
    // Lagrange: m sdd + sum_j (dm/ds_j sd_j) sd - 1/2 [sd' dm/ds_i sd]_i + dV/ds = C^T tau.
    let h = 1e-5;
    let shift = |i: usize, d: f64| {
        let mut t = s;
        t[i] += d;
        t
    };
    let mut coriolis = nalgebra::Vector2::zeros();
    let mut dv = nalgebra::Vector2::zeros();
    for i in 0..2 {
        let dm = (reduced_mass(&m, &mut ws, shift(i, h)) - reduced_mass(&m, &mut ws, shift(i, -h)))
            / (2.0 * h);
        coriolis += dm * sd * sd[i];
        coriolis[i] -= 0.5 * sd.dot(&(dm * sd));
        let vp = potential(&m, &mut ws, &state(shift(i, h), [0.0; 2]).0);
        let vm = potential(&m, &mut ws, &state(shift(i, -h), [0.0; 2]).0);
        dv[i] = (vp - vm) / (2.0 * h);
    }
    let lhs = reduced_mass(&m, &mut ws, s) * sdd + coriolis + dv;
    let rhs = coupling(s).transpose() * nalgebra::Vector4::from_vec(tau());
    eprintln!("Lagrange residual {:e} N m", (lhs - rhs).amax());
    // Central differences at h = 1e-5 of O(1) functions: truncation ~1e-10, rounding
    // ~1e-16 / 1e-5 = 1e-11 (N m).
    assert!(
        (lhs - rhs).amax() < 1e-7,
        "Lagrange residual {:?}",
        lhs - rhs
    );
    // The dependent accelerations follow the constraint.
    let want = accelerations(s, [sd[0], sd[1]], [sdd[0], sdd[1]]);
    for k in 0..4 {
        assert!((udot[k] - want[k]).abs() < 1e-12, "coordinate {k}");
    }
}

#[test]
fn couplers_not_enforced_leave_the_coordinates_free() {
    let free = coupled(false);
    let mut ws = Workspace::new(&free);
    let (q, u) = state([0.3, 0.1], [0.5, -0.2]);
    let udot = forward_dynamics(&free, &mut ws, &q, &u, &tau(), &[])
        .expect("SPD")
        .to_vec();
    let back = inverse_dynamics(&free, &mut ws, &q, &u, &udot, &[]);
    for (k, t) in tau().iter().enumerate() {
        // Unconstrained 4x4 Cholesky: rounding only.
        assert!((back[k] - t).abs() < 1e-10, "coordinate {k}");
    }
}

#[test]
fn couplers_that_cannot_be_honoured_are_errors() {
    let mut mb = ModelBuilder::new("bad");
    mb.add_body("a", 1.0, Vec3::zeros(), Mat3::identity() * 0.01);
    mb.add_body("b", 1.0, Vec3::zeros(), Mat3::identity() * 0.01);
    let r = |n: &str| CoordinateSpec::new(n, MotionType::Rotational);
    mb.add_joint(
        JointSpec::standard(
            "ball",
            JointType::Ball,
            "ground",
            Transform::identity(),
            "a",
            Transform::identity(),
            vec![r("bx"), r("by"), r("bz")],
        )
        .expect("ball"),
    );
    mb.add_joint(pin("p", "a", "b", Vec3::new(0.0, -0.3, 0.0), 0.0));
    let mut on_ball = mb.clone();
    on_ball.add_coupler("c", "bx", "q_p", Function::identity(), true);
    let mut ignored = mb.clone();
    ignored.add_coupler("c1", "bx", "q_p", Function::identity(), false);
    let m = ignored.build().expect("model");
    let mut ws = Workspace::new(&m);
    let z = vec![0.0; m.nq()];
    // Not enforced: ignored.
    assert!(forward_dynamics(&m, &mut ws, &z, &z, &z, &[]).is_ok());
    let m = on_ball.build().expect("model");
    let mut ws = Workspace::new(&m);
    match forward_dynamics(&m, &mut ws, &z, &z, &z, &[]) {
        Err(ForwardDynamicsError::Couplers(msg)) => {
            assert!(msg.contains("'bx'") && msg.contains("Ball"), "{msg}")
        }
        other => panic!("expected a coupler error, got {other:?}"),
    }
    let mut mb2 = ModelBuilder::new("loop");
    mb2.add_body("a", 1.0, Vec3::zeros(), Mat3::identity() * 0.01);
    mb2.add_body("b", 1.0, Vec3::zeros(), Mat3::identity() * 0.01);
    mb2.add_joint(pin("p1", "ground", "a", Vec3::zeros(), 0.0));
    mb2.add_joint(pin("p2", "a", "b", Vec3::new(0.0, -0.3, 0.0), 0.0));
    let mut looped = mb2.clone();
    looped.add_coupler("c1", "q_p1", "q_p2", Function::identity(), true);
    looped.add_coupler("c2", "q_p2", "q_p1", Function::identity(), true);
    let m = looped.build().expect("model");
    let mut ws = Workspace::new(&m);
    let z = vec![0.0; m.nq()];
    let e = forward_dynamics(&m, &mut ws, &z, &z, &z, &[]).unwrap_err();
    assert!(matches!(e, ForwardDynamicsError::Couplers(_)), "{e}");
    mb2.add_coupler("c1", "q_p1", "q_p2", Function::identity(), true);
    mb2.add_coupler("c2", "q_p1", "q_p2", Function::identity(), true);
    let m = mb2.build().expect("model");
    let mut ws = Workspace::new(&m);
    let e = forward_dynamics(&m, &mut ws, &z, &z, &z, &[]).unwrap_err();
    assert!(e.to_string().contains("dependent of couplers"), "{e}");
}
