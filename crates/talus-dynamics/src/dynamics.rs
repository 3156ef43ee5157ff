//! Inverse dynamics (RNEA), mass matrix (CRBA) and forward dynamics with coordinate couplers.
//!
//! Everything is in mobility space: speeds `u`, their derivatives `udot`, and generalized
//! forces one per speed (NOTATION.md, "Joints").

use nalgebra::{Cholesky, DMatrix, DVector};
use talus_model::{BodyId, Model, Vec3};

use crate::coupling::Coupling;

use crate::kinematics::{SVec, Stage, Workspace, ang, lin, svec};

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
/// ground coordinates): the generalized forces `tau = M(q) udot + C(q, u) - G(q) - J^T F_ext`
/// (thesis eq. 3.6 with the external loads), one per speed (N m or N), as OpenSim's
/// `InverseDynamicsSolver::solve(state, udot)`.
///
/// `q` (rad or m), `u` (speeds, mobility space: `qd` except for Ball and Free joints'
/// rotations, NOTATION.md) and `udot`, each nq long in q order. Gravity is applied to every
/// body at its centre of mass; `loads` are applied as given. Constraints are ignored, as
/// OpenSim's InverseDynamicsSolver does. Computes every kinematic stage of `ws`.
///
/// # Panics
/// If a slice does not have nq entries or the workspace is another model's.
#[track_caller]
pub fn inverse_dynamics<'w>(
    model: &Model,
    ws: &'w mut Workspace,
    q: &[f64],
    u: &[f64],
    udot: &[f64],
    loads: &[BodyLoad],
) -> &'w [f64] {
    ws.update_positions(model, q);
    ws.update_velocities(model, u);
    ws.update_accelerations(model, udot);
    rnea_backward(model, ws, loads);
    &ws.tau
}

/// The backward pass on the accelerations stage (checked).
#[track_caller]
fn rnea_backward(model: &Model, ws: &mut Workspace, loads: &[BodyLoad]) {
    ws.require(Stage::Accelerations, "the RNEA backward pass");
    let g = model.gravity;
    // Net force each body needs: I A + V x* I V, minus gravity and external loads.
    for (b, body) in model.bodies().iter().enumerate().skip(1) {
        let i6 = &ws.inertia_world[b];
        let v = &ws.body_vel[b];
        let mut f = i6 * ws.body_acc[b] + cross_force(v, &(i6 * v));
        let c = ws.body_pose[b].apply(&body.com);
        let fg = g * body.mass;
        f -= svec(c.cross(&fg), fg);
        ws.force[b] = f;
    }
    for l in loads {
        ws.force[l.body.index()] -= l.wrench();
    }
    // Backward: project onto the motion subspace, accumulate onto the parent.
    for joint in model.joints().iter().rev() {
        let f = ws.force[joint.child.index()];
        for c in &joint.coordinates {
            ws.tau[c.index()] = ws.s_world[c.index()].dot(&f);
        }
        ws.force[joint.parent.index()] += f;
    }
}

/// The mass matrix `M(q)` (nq x nq in mobility space, kg m^2 / kg m / kg; symmetric positive
/// definite for a model whose bodies all have mass) by the composite-rigid-body algorithm
/// (Featherstone 2008, alg. 6.2): `M[k][l]` for `l` in the support of the joint of `k`.
/// Computes the positions stage of `ws`.
///
/// # Panics
/// If `q` does not have nq entries or the workspace is another model's.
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
            for l in model.support(joint.child) {
                let m = ws.s_world[l.index()].dot(&fk);
                ws.mass[(k.index(), l.index())] = m;
                ws.mass[(l.index(), k.index())] = m;
            }
        }
    }
    &ws.mass
}

/// Why [`forward_dynamics`] has no answer.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ForwardDynamicsError {
    /// The mass matrix (reduced to the independent coordinates) is not positive definite: a
    /// chain without mass.
    NotPositiveDefinite,
    /// The model's enforced couplers cannot be honoured (the message says which): a coordinate
    /// dependent in two couplers, couplers in a loop, or a coupled coordinate of a Ball or Free
    /// joint (whose speed is not its rate).
    Couplers(String),
}

impl std::fmt::Display for ForwardDynamicsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ForwardDynamicsError::NotPositiveDefinite => {
                write!(f, "the mass matrix is not positive definite")
            }
            ForwardDynamicsError::Couplers(m) => write!(f, "couplers: {m}"),
        }
    }
}

impl std::error::Error for ForwardDynamicsError {}

/// Forward dynamics' couplings and buffers (sized by [`Workspace::new`]).
#[derive(Debug, Clone)]
pub(crate) struct ForwardBuffers {
    coupling: Coupling,
    /// The velocity-product part of each coordinate's acceleration (0 if independent).
    cacc: Vec<f64>,
    /// Reduced mass matrix `C^T M C` (ni x ni), then its Cholesky factor.
    reduced: DMatrix<f64>,
    /// Reduced right-hand side, then the independent accelerations.
    rhs: DVector<f64>,
    /// Output accelerations (nq).
    out: Vec<f64>,
}

impl ForwardBuffers {
    pub(crate) fn new(model: &Model) -> Self {
        let nq = model.nq();
        let coupling = Coupling::new(model);
        let ni = coupling.plan().as_ref().map_or(0, |p| p.ni);
        Self {
            coupling,
            cacc: vec![0.0; nq],
            reduced: DMatrix::zeros(ni, ni),
            rhs: DVector::zeros(ni),
            out: vec![0.0; nq],
        }
    }
}

/// Forward dynamics honouring the model's enforced coordinate couplers (`q_dep = f(q_indep)`),
/// as OpenSim's constrained dynamics: with `u = C u_i` (`C[dep][root] = df/dq` chained along
/// coupler chains) and `udot = C udot_i + c` (`c_dep = f'' u_indep^2`, chained), solves the
/// projected system `C^T M C udot_i = C^T (tau - bias - M c)` for the independent accelerations
/// by Cholesky and returns `udot` for every coordinate (dependent ones from the constraint).
/// The bias is the inverse dynamics at zero acceleration (Coriolis, centrifugal, gravity and
/// `loads`). Without enforced couplers this is `udot = M^-1 (tau - bias)`.
///
/// `q` (rad or m), `u` (speeds) and `tau` (N m or N, one per speed, dependent coordinates'
/// included: they act through `C^T`), each nq long in q order; `q` and `u` are used as given
/// and should satisfy the couplers. Allocates nothing (the workspace's buffers); computes the
/// positions stage of `ws` last.
///
/// # Errors
/// [`ForwardDynamicsError::NotPositiveDefinite`] when the (reduced) mass matrix is not
/// positive definite; [`ForwardDynamicsError::Couplers`] when the couplers cannot be honoured.
///
/// # Panics
/// If a slice does not have nq entries or the workspace is another model's.
#[track_caller]
pub fn forward_dynamics<'w>(
    model: &Model,
    ws: &'w mut Workspace,
    q: &[f64],
    u: &[f64],
    tau: &[f64],
    loads: &[BodyLoad],
) -> Result<&'w [f64], ForwardDynamicsError> {
    ws.check_model(model);
    assert_eq!(tau.len(), ws.nq, "tau must have one entry per coordinate");
    if let Some(m) = ws.fd.coupling.error() {
        return Err(ForwardDynamicsError::Couplers(m.to_string()));
    }
    let mut zero = std::mem::take(&mut ws.fd.out);
    zero.fill(0.0);
    inverse_dynamics(model, ws, q, u, &zero, loads);
    mass_matrix(model, ws, q);
    let solved = solve_reduced(model, ws, q, u, tau, &mut zero);
    ws.fd.out = zero;
    solved.map(|()| ws.fd.out.as_slice())
}

/// The coupling factors, the reduced system and its solution into `out` (`ws.tau` holds the
/// bias and `ws.mass` the mass matrix).
fn solve_reduced(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    u: &[f64],
    tau: &[f64],
    out: &mut [f64],
) -> Result<(), ForwardDynamicsError> {
    let nq = ws.nq;
    let (bias, mass, fd) = (&ws.tau, &ws.mass, &mut ws.fd);
    fd.coupling
        .update_with(model, q, Some((u, fd.cacc.as_mut_slice())));
    let Ok(plan) = fd.coupling.plan() else {
        unreachable!("forward_dynamics checked the plan")
    };
    let fac = fd.coupling.factors();
    fd.reduced.fill(0.0);
    fd.rhs.fill(0.0);
    for k in 0..nq {
        let a = plan.column[k];
        let mut r = tau[k] - bias[k];
        for l in 0..nq {
            r -= mass[(k, l)] * fd.cacc[l];
            fd.reduced[(a, plan.column[l])] += fac[k] * mass[(k, l)] * fac[l];
        }
        fd.rhs[a] += fac[k] * r;
    }
    let ni = plan.ni;
    let reduced = std::mem::replace(&mut fd.reduced, DMatrix::zeros(0, 0));
    let Some(chol) = Cholesky::new(reduced) else {
        fd.reduced = DMatrix::zeros(ni, ni);
        return Err(ForwardDynamicsError::NotPositiveDefinite);
    };
    chol.solve_mut(&mut fd.rhs);
    fd.reduced = chol.unpack();
    for k in 0..nq {
        out[k] = fac[k] * fd.rhs[plan.column[k]] + fd.cacc[k];
    }
    Ok(())
}
