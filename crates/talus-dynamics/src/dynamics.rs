//! Inverse dynamics (RNEA), mass matrix (CRBA) and forward dynamics.

use nalgebra::{DMatrix, DVector};
use talus_model::{BodyId, Model, Vec3};

use crate::kinematics::{SVec, Workspace, ang, lin, svec};

/// An external load on a body: a force applied at a point and a free torque, all in ground.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyLoad {
    /// The body the load acts on.
    pub body: BodyId,
    /// Force (N), expressed in ground.
    pub force: Vec3,
    /// Application point (m), expressed in ground.
    pub point: Vec3,
    /// Free torque (N m), expressed in ground.
    pub torque: Vec3,
}

impl BodyLoad {
    /// Wrench at the ground origin `[n_O; f]`.
    fn wrench(&self) -> SVec {
        svec(self.point.cross(&self.force) + self.torque, self.force)
    }
}

/// Force cross product `V x* F = [w x n + v x f; w x f]`.
#[inline]
fn cross_force(v: &SVec, f: &SVec) -> SVec {
    let (w, vo) = (ang(v), lin(v));
    let (n, fo) = (ang(f), lin(f));
    svec(w.cross(&n) + vo.cross(&fo), w.cross(&fo))
}

/// Inverse dynamics by the recursive Newton-Euler algorithm (Featherstone 2008, alg. 5.1, in
/// ground coordinates): the generalized forces `tau = M(q) qdd + C(q, qd) - G(q) - J^T F_ext`
/// (thesis eq. 3.6 with the external loads), one per coordinate (N m or N).
///
/// Gravity is applied to every body at its centre of mass; `loads` are applied as given.
/// Constraints are ignored, as OpenSim's InverseDynamicsSolver does.
#[track_caller]
pub fn inverse_dynamics<'w>(
    model: &Model,
    ws: &'w mut Workspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    loads: &[BodyLoad],
) -> &'w [f64] {
    ws.update_positions(model, q);
    ws.update_velocities(model, qd);
    ws.update_accelerations(model, qdd);
    rnea_backward(model, ws, loads, true);
    &ws.tau
}

/// The backward pass on the current kinematic stages.
pub(crate) fn rnea_backward(model: &Model, ws: &mut Workspace, loads: &[BodyLoad], gravity: bool) {
    let g = model.gravity;
    // Net force each body needs: I A + V x* I V, minus gravity and external loads.
    for (b, body) in model.bodies().iter().enumerate().skip(1) {
        let i6 = &ws.inertia_world[b];
        let v = &ws.body_vel[b];
        let mut f = i6 * ws.body_acc[b] + cross_force(v, &(i6 * v));
        if gravity {
            let c = ws.body_pose[b].apply(&body.com);
            let fg = g * body.mass;
            f -= svec(c.cross(&fg), fg);
        }
        ws.force[b] = f;
    }
    for l in loads {
        ws.force[l.body.index()] -= l.wrench();
    }
    // Backward: project onto the motion subspace, accumulate onto the parent.
    for (j, joint) in model.joints().iter().enumerate().rev() {
        let child = joint.child.index();
        let f = ws.force[child];
        for c in &joint.coordinates {
            ws.tau[c.index()] = ws.s_world[c.index()].dot(&f);
        }
        let _ = j;
        ws.force[joint.parent.index()] += f;
    }
}

/// The mass matrix `M(q)` (nq x nq, symmetric positive definite for a model whose bodies all
/// have mass) by the composite-rigid-body algorithm (Featherstone 2008, alg. 6.2).
#[track_caller]
pub fn mass_matrix<'w>(model: &Model, ws: &'w mut Workspace, q: &[f64]) -> &'w DMatrix<f64> {
    ws.update_positions(model, q);
    for b in 0..ws.nb {
        ws.composite[b] = ws.inertia_world[b];
    }
    for joint in model.joints().iter().rev() {
        let c = ws.composite[joint.child.index()];
        ws.composite[joint.parent.index()] += c;
    }
    ws.mass.fill(0.0);
    for joint in model.joints() {
        let ic = ws.composite[joint.child.index()];
        for k in &joint.coordinates {
            let fk = ic * ws.s_world[k.index()];
            // columns of this joint and of every joint towards ground
            let mut b = joint.child;
            while let Some(jj) = model.body(b).joint {
                let jn = &model.joints()[jj.index()];
                for l in &jn.coordinates {
                    let m = ws.s_world[l.index()].dot(&fk);
                    ws.mass[(k.index(), l.index())] = m;
                    ws.mass[(l.index(), k.index())] = m;
                }
                b = jn.parent;
            }
        }
    }
    &ws.mass
}

/// Forward dynamics: `qdd = M^-1 (tau - bias)`, where the bias is the inverse dynamics at zero
/// acceleration (Coriolis, centrifugal, gravity and `loads`). Solved by Cholesky.
///
/// # Errors
/// Returns `None` when the mass matrix is not positive definite (a massless chain).
#[track_caller]
pub fn forward_dynamics(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
    loads: &[BodyLoad],
) -> Option<Vec<f64>> {
    let zero = vec![0.0; model.nq()];
    let bias = inverse_dynamics(model, ws, q, qd, &zero, loads).to_vec();
    let m = mass_matrix(model, ws, q).clone();
    let rhs = DVector::from_iterator(tau.len(), tau.iter().zip(&bias).map(|(t, b)| t - b));
    let chol = m.cholesky()?;
    Some(chol.solve(&rhs).iter().copied().collect())
}
