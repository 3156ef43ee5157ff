//! Inverse dynamics (RNEA), mass matrix (CRBA) and forward dynamics with coordinate couplers.
//!
//! Everything is in mobility space: speeds `u`, their derivatives `udot`, and generalized
//! forces one per speed (NOTATION.md, "Joints").

use nalgebra::{Cholesky, DMatrix, DVector};
use talus_model::{BodyId, Mobilizer, Model, Vec3};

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

/// The enforced couplers of a model arranged for the reduced system.
#[derive(Debug, Clone)]
struct CouplerPlan {
    /// Indices into `model.couplers()` of the enforced couplers, each after the one (if any)
    /// whose dependent is its independent coordinate.
    order: Vec<usize>,
    /// Per coordinate, its column in the reduced system: its own if it is independent, its
    /// chain's independent root's if it is dependent.
    column: Vec<usize>,
    /// Number of independent coordinates.
    ni: usize,
}

/// Forward dynamics' coupler plan and buffers (sized by [`Workspace::new`]).
#[derive(Debug, Clone)]
pub(crate) struct ForwardBuffers {
    plan: Result<CouplerPlan, String>,
    /// `du_k / du_root(k)` per coordinate.
    fac: Vec<f64>,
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
        let plan = coupler_plan(model);
        let ni = plan.as_ref().map_or(0, |p| p.ni);
        Self {
            plan,
            fac: vec![1.0; nq],
            cacc: vec![0.0; nq],
            reduced: DMatrix::zeros(ni, ni),
            rhs: DVector::zeros(ni),
            out: vec![0.0; nq],
        }
    }
}

/// Orders the enforced couplers along their chains (independent before dependent) and numbers
/// the independent coordinates.
fn coupler_plan(model: &Model) -> Result<CouplerPlan, String> {
    let nq = model.nq();
    let couplers = model.couplers();
    let enforced: Vec<usize> = (0..couplers.len())
        .filter(|&i| couplers[i].enforced)
        .collect();
    let name = |c: talus_model::CoordId| &model.coordinate(c).name;
    let mut dep_of: Vec<Option<usize>> = vec![None; nq];
    for &ci in &enforced {
        let cp = &couplers[ci];
        for c in [cp.independent, cp.dependent] {
            let joint = &model.joints()[model.coordinate(c).joint.index()];
            if joint.mobilizer != Mobilizer::FunctionBased {
                return Err(format!(
                    "coupler '{}': coordinate '{}' belongs to {:?} joint '{}', whose speeds are \
                     not coordinate rates",
                    cp.name,
                    name(c),
                    joint.joint_type,
                    joint.name
                ));
            }
        }
        if cp.dependent == cp.independent {
            return Err(format!(
                "coupler '{}' couples '{}' to itself",
                cp.name,
                name(cp.dependent)
            ));
        }
        if let Some(prev) = dep_of[cp.dependent.index()].replace(ci) {
            return Err(format!(
                "coordinate '{}' is the dependent of couplers '{}' and '{}'",
                name(cp.dependent),
                couplers[prev].name,
                cp.name
            ));
        }
    }
    let mut by_depth = Vec::with_capacity(enforced.len());
    for &ci in &enforced {
        let mut depth = 0usize;
        let mut c = couplers[ci].independent;
        while let Some(up) = dep_of[c.index()] {
            depth += 1;
            if depth > enforced.len() {
                return Err(format!(
                    "couplers form a loop through '{}'",
                    couplers[ci].name
                ));
            }
            c = couplers[up].independent;
        }
        by_depth.push((depth, ci));
    }
    by_depth.sort_unstable();
    let order: Vec<usize> = by_depth.into_iter().map(|(_, ci)| ci).collect();
    let mut column = vec![usize::MAX; nq];
    let mut ni = 0;
    for (k, d) in dep_of.iter().enumerate() {
        if d.is_none() {
            column[k] = ni;
            ni += 1;
        }
    }
    for &ci in &order {
        let cp = &couplers[ci];
        column[cp.dependent.index()] = column[cp.independent.index()];
    }
    Ok(CouplerPlan { order, column, ni })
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
    if let Err(m) = &ws.fd.plan {
        return Err(ForwardDynamicsError::Couplers(m.clone()));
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
    let Ok(plan) = &fd.plan else {
        unreachable!("forward_dynamics checked the plan")
    };
    fd.fac.fill(1.0);
    fd.cacc.fill(0.0);
    for &ci in &plan.order {
        let cp = &model.couplers()[ci];
        let (i, d) = (cp.independent.index(), cp.dependent.index());
        let (_, d1, d2) = cp.function.eval(q[i]);
        fd.fac[d] = d1 * fd.fac[i];
        fd.cacc[d] = d1 * fd.cacc[i] + d2 * u[i] * u[i];
    }
    fd.reduced.fill(0.0);
    fd.rhs.fill(0.0);
    for k in 0..nq {
        let a = plan.column[k];
        let mut r = tau[k] - bias[k];
        for l in 0..nq {
            r -= mass[(k, l)] * fd.cacc[l];
            fd.reduced[(a, plan.column[l])] += fd.fac[k] * mass[(k, l)] * fd.fac[l];
        }
        fd.rhs[a] += fd.fac[k] * r;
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
        out[k] = fd.fac[k] * fd.rhs[plan.column[k]] + fd.cacc[k];
    }
    Ok(())
}
