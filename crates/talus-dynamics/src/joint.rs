//! Joint-level kinematics: the motion `X_FM(q)` of every joint from its [`SpatialTransform`],
//! and the velocity map `H` (with `Hdot u`) of its Simbody mobilizer ([`Mobilizer`]).
//!
//! Ball and Free mobilizers (OpenSim's BallJoint and FreeJoint, Euler-angle mode): the speeds
//! are the angular velocity of M in F (and, for Free, the velocity of M's origin), expressed in
//! F, so `H` is the identity (`[I; 0]` for Ball) and `Hdot = 0`
//! (Simbody's `RigidBodyNodeSpec_Ball.h`, `RigidBodyNodeSpec_Free.h`).
//!
//! FunctionBased mobilizer (every other joint), for joint speeds `u` (= `qd`, one speed per
//! coordinate):
//! * `X_FM(q)`: `R = R(a1, f1) R(a2, f2) R(a3, f3)` (body-fixed sequence), `p = sum f_{3+i} a_{3+i}`
//!   in F.
//! * `H(q)` (6 x n, F frame, at M's origin): `[omega_FM; v_FM] = H u`, with
//!   `omega = W F_rot u`, `W = [a1, R1 a2, R1 R2 a3]`, `v = A F_trans u`.
//! * `Hdot u`: Simbody's `buildHdot` formula, reproduced term by term (including its use of the
//!   first mobilities' velocity in `Wdot`, exact for the usual one-coordinate-per-axis joints),
//!   so that velocity-dependent terms equal OpenSim's.
//!
//! One Simbody detail kept on purpose: in `H`, the angle of a rotation axis that has no
//! coordinate is taken as 0 when forming `W` (Simbody only evaluates functions with
//! arguments there), while `X_FM` uses the constant's value. The two agree whenever such
//! constants are zero, which is the case for every model shipped with OpenSim we know of;
//! talus-osim warns when a model has a non-zero constant rotation.

use nalgebra::Vector6;
use talus_model::spatial::axis_angle;
use talus_model::{Joint, Mat3, Mobilizer, Transform, Vec3};

/// Function values and derivatives of the six axes at the current q.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct AxisEval {
    /// f(q_c), f'(q_c), f''(q_c) per axis; zero derivatives for constant axes.
    pub val: [f64; 6],
    pub d1: [f64; 6],
    pub d2: [f64; 6],
    /// Local mobility index (0..n) driving each axis.
    pub mob: [Option<usize>; 6],
    /// W (columns a1, R1 a2, R1 R2 a3) at the axes' values, set by [`x_fm`].
    pub w: Mat3,
}

pub(crate) fn eval_axes(joint: &Joint, q: &[f64], first: usize) -> AxisEval {
    let mut e = AxisEval::default();
    for (i, ax) in joint.transform.axes.iter().enumerate() {
        match ax.coordinate {
            Some(c) => {
                let (v, d1, d2) = ax.function.eval(q[c.index()]);
                e.val[i] = v;
                e.d1[i] = d1;
                e.d2[i] = d2;
                e.mob[i] = Some(c.index() - first);
            }
            None => {
                e.val[i] = ax.function.value(0.0);
            }
        }
    }
    e
}

/// `X_FM` from evaluated axes; also sets `e.w` from the same partial rotations.
pub(crate) fn x_fm(joint: &Joint, e: &mut AxisEval) -> Transform {
    let a = &joint.transform.axes;
    let (w, r12) = w_and_r12(joint, e.val[0], e.val[1]);
    e.w = w;
    let r = r12 * axis_angle(&a[2].axis, e.val[2]);
    let p = a[3].axis * e.val[3] + a[4].axis * e.val[4] + a[5].axis * e.val[5];
    Transform::new(r, p)
}

/// The matrix W (columns a1, R1 a2, R1 R2 a3) and `R1 R2` for the first two angles.
fn w_and_r12(joint: &Joint, angle1: f64, angle2: f64) -> (Mat3, Mat3) {
    let a = &joint.transform.axes;
    let r1 = axis_angle(&a[0].axis, angle1);
    let r12 = r1 * axis_angle(&a[1].axis, angle2);
    (
        Mat3::from_columns(&[a[0].axis, r1 * a[1].axis, r12 * a[2].axis]),
        r12,
    )
}

/// Columns of H (F frame, at M's origin): `h[k] = [omega; v]` for local mobility k.
pub(crate) fn h_columns(joint: &Joint, e: &AxisEval, out: &mut [Vector6<f64>]) {
    if joint.mobilizer != Mobilizer::FunctionBased {
        // Ball: [I; 0]; Free: I (speeds are w_FM, then v_FM, in F).
        for (k, h) in out.iter_mut().enumerate() {
            *h = Vector6::zeros();
            h[k] = 1.0;
        }
        return;
    }
    let a = &joint.transform.axes;
    // Simbody's buildH: angles of coordinate-free axes count as 0 in W (only the first two
    // enter it); W at the axes' values serves unless such an angle is not 0.
    let ang = |i: usize| if e.mob[i].is_some() { e.val[i] } else { 0.0 };
    let w = if (0..2).all(|i| ang(i) == e.val[i]) {
        e.w
    } else {
        w_and_r12(joint, ang(0), ang(1)).0
    };
    for h in out.iter_mut() {
        *h = Vector6::zeros();
    }
    for i in 0..6 {
        if let Some(k) = e.mob[i] {
            let dir = if i < 3 {
                w.column(i).into_owned()
            } else {
                a[i].axis
            };
            let contrib = dir * e.d1[i];
            if i < 3 {
                out[k].fixed_rows_mut::<3>(0).add_assign(&contrib);
            } else {
                out[k].fixed_rows_mut::<3>(3).add_assign(&contrib);
            }
        }
    }
}

use std::ops::AddAssign;

/// `Hdot u` (F frame) given the local speeds `u` and the columns of H (zero for the constant
/// H of the Ball and Free mobilizers).
pub(crate) fn hdot_u(joint: &Joint, e: &AxisEval, h: &[Vector6<f64>], u: &[f64]) -> Vector6<f64> {
    if joint.mobilizer != Mobilizer::FunctionBased {
        return Vector6::zeros();
    }
    let a = &joint.transform.axes;
    let n = u.len();
    // Fqdot(i, j) = sum_k d2f_i/dq_j dq_k u_k; single-argument functions: f_i'' u_c at j = c.
    let mut fqdot_u = [0.0f64; 6]; // (Fqdot u)_i
    let mut fq_u = [0.0f64; 6]; // (Fq u)_i
    for i in 0..6 {
        if let Some(k) = e.mob[i] {
            fqdot_u[i] = e.d2[i] * u[k] * u[k];
            fq_u[i] = e.d1[i] * u[k];
        }
    }
    // W with the true angles (buildHdot evaluates every function).
    let w = e.w;
    // V1 = h * u with only u(0); V2 = h * u with u(2) zeroed (when n > 2).
    let mut v1 = Vec3::zeros();
    let mut v2 = Vec3::zeros();
    for k in 0..n {
        let om = h[k].fixed_rows::<3>(0).into_owned();
        if k == 0 {
            v1 += om * u[k];
        }
        if !(n > 2 && k == 2) {
            v2 += om * u[k];
        }
    }
    let wdot = Mat3::from_columns(&[
        Vec3::zeros(),
        v1.cross(&w.column(1).into_owned()),
        v2.cross(&w.column(2).into_owned()),
    ]);
    let fq_rot = Vec3::new(fq_u[0], fq_u[1], fq_u[2]);
    let fqdot_rot = Vec3::new(fqdot_u[0], fqdot_u[1], fqdot_u[2]);
    let ang = wdot * fq_rot + w * fqdot_rot;
    let lin = a[3].axis * fqdot_u[3] + a[4].axis * fqdot_u[4] + a[5].axis * fqdot_u[5];
    let mut out = Vector6::zeros();
    out.fixed_rows_mut::<3>(0).copy_from(&ang);
    out.fixed_rows_mut::<3>(3).copy_from(&lin);
    out
}
