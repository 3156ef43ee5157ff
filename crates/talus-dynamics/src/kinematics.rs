//! Position, velocity and acceleration passes, and Jacobians.
//!
//! Speeds `u` and Jacobians are in mobility space (NOTATION.md, "Joints"): `u = qd` for every
//! joint but Ball and Free ones, whose rotational speeds are the angular velocity of the joint's
//! M frame in F, expressed in F. [`point_jacobian_dq_into`] and [`generalized_forces_to_dq`]
//! give the coordinate-space forms (`d/dq`) that IK and the static pose need.

use nalgebra::{DMatrix, Matrix3xX, Matrix6, Vector6};
use talus_model::spatial::body_xyz_n_inv;
use talus_model::{BodyId, Mat3, Model, Transform, Vec3};

use crate::joint::{AxisEval, eval_axes, h_columns, hdot_u, x_fm};

/// Spatial vector `[angular; linear]`.
pub type SVec = Vector6<f64>;

#[inline]
pub(crate) fn ang(v: &SVec) -> Vec3 {
    Vec3::new(v[0], v[1], v[2])
}
#[inline]
pub(crate) fn lin(v: &SVec) -> Vec3 {
    Vec3::new(v[3], v[4], v[5])
}
#[inline]
pub(crate) fn svec(a: Vec3, l: Vec3) -> SVec {
    SVec::new(a.x, a.y, a.z, l.x, l.y, l.z)
}

/// How far a workspace's kinematic stages are computed; each stage needs the previous one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Stage {
    /// Nothing computed yet (a new workspace).
    Empty,
    /// [`Workspace::update_positions`] ran.
    Positions,
    /// [`Workspace::update_velocities`] ran after it.
    Velocities,
    /// [`Workspace::update_accelerations`] ran after that.
    Accelerations,
}

impl Stage {
    fn call(self) -> &'static str {
        match self {
            Stage::Empty => "nothing",
            Stage::Positions => "Workspace::update_positions",
            Stage::Velocities => "Workspace::update_velocities",
            Stage::Accelerations => "Workspace::update_accelerations",
        }
    }
}

/// Per-thread scratch and results for one model, sized by [`Workspace::new`].
///
/// Filled in stages: [`Workspace::update_positions`] (poses, joint motion subspaces),
/// [`Workspace::update_velocities`], [`Workspace::update_accelerations`]. Each stage needs the
/// previous one, and each reader needs its stage: both are checked (a panic names the missing
/// call); recomputing a stage invalidates the later ones. Spatial vectors are in ground, at the
/// ground origin.
#[derive(Debug, Clone)]
pub struct Workspace {
    pub(crate) nq: usize,
    pub(crate) nb: usize,
    /// The last stage computed.
    pub(crate) stage: Stage,
    /// q of the positions stage (debug builds: checked by the kernels that take q).
    #[cfg(debug_assertions)]
    pub(crate) q: Vec<f64>,
    /// Evaluated transform axes per joint (positions stage).
    pub(crate) axes: Vec<AxisEval>,
    /// `ground_from_body` per body (positions stage). Index = BodyId.
    pub(crate) body_pose: Vec<Transform>,
    /// `ground_from_F` per joint (positions stage).
    pub(crate) f_pose: Vec<Transform>,
    /// Origin of M per joint, in ground (positions stage).
    pub(crate) m_origin: Vec<Vec3>,
    /// H columns in F per coordinate (positions stage).
    pub(crate) h_local: Vec<SVec>,
    /// Motion subspace column per coordinate, ground Plücker at origin (positions stage).
    pub(crate) s_world: Vec<SVec>,
    /// Spatial velocity per body (velocities stage).
    pub(crate) body_vel: Vec<SVec>,
    /// Velocity-product acceleration `sum sdot_k u_k` per joint (velocities stage).
    pub(crate) sdot_u: Vec<SVec>,
    /// Spatial acceleration per body (accelerations stage).
    pub(crate) body_acc: Vec<SVec>,
    /// Spatial inertia per body at the ground origin (positions stage).
    pub(crate) inertia_world: Vec<Matrix6<f64>>,
    /// RNEA scratch: net force per body.
    pub(crate) force: Vec<SVec>,
    /// Generalized forces (inverse_dynamics output).
    pub(crate) tau: Vec<f64>,
    /// Composite inertias (mass_matrix scratch).
    pub(crate) composite: Vec<Matrix6<f64>>,
    /// Mass matrix (mass_matrix output).
    pub(crate) mass: DMatrix<f64>,
    /// First coordinate index per joint.
    pub(crate) first_coord: Vec<usize>,
    /// Forward dynamics: the couplers' plan and buffers.
    pub(crate) fd: crate::dynamics::ForwardBuffers,
}

impl Workspace {
    /// A workspace for `model` (allocates once; no kernel allocates afterwards).
    pub fn new(model: &Model) -> Self {
        let nb = model.nbodies();
        let nq = model.nq();
        let nj = model.joints().len();
        let first_coord = model
            .joints()
            .iter()
            .map(|joint| joint.coordinates.first().map_or(0, |c| c.index()))
            .collect();
        Self {
            nq,
            nb,
            stage: Stage::Empty,
            #[cfg(debug_assertions)]
            q: vec![0.0; nq],
            axes: vec![AxisEval::default(); nj],
            body_pose: vec![Transform::identity(); nb],
            f_pose: vec![Transform::identity(); nj],
            m_origin: vec![Vec3::zeros(); nj],
            h_local: vec![SVec::zeros(); nq],
            s_world: vec![SVec::zeros(); nq],
            body_vel: vec![SVec::zeros(); nb],
            sdot_u: vec![SVec::zeros(); nj],
            body_acc: vec![SVec::zeros(); nb],
            inertia_world: vec![Matrix6::zeros(); nb],
            force: vec![SVec::zeros(); nb],
            tau: vec![0.0; nq],
            composite: vec![Matrix6::zeros(); nb],
            mass: DMatrix::zeros(nq, nq),
            first_coord,
            fd: crate::dynamics::ForwardBuffers::new(model),
        }
    }

    #[track_caller]
    fn check(&self, model: &Model, v: &[f64], what: &str) {
        self.check_model(model);
        assert_eq!(
            v.len(),
            self.nq,
            "{what} must have one entry per coordinate ({})",
            self.nq
        );
    }

    /// Panics unless the workspace was made for a model of `model`'s size.
    #[track_caller]
    pub(crate) fn check_model(&self, model: &Model) {
        assert!(
            self.nb == model.nbodies() && self.nq == model.nq(),
            "workspace was made for another model ({} bodies, {} coordinates; model has {} and {})",
            self.nb,
            self.nq,
            model.nbodies(),
            model.nq()
        );
    }

    /// Panics, naming the missing call, unless `stage` has been computed; `what` names the
    /// caller.
    #[track_caller]
    #[inline]
    pub(crate) fn require(&self, stage: Stage, what: &str) {
        if self.stage < stage {
            panic!(
                "{what} needs {} first (the workspace has {})",
                stage.call(),
                self.stage.call()
            );
        }
    }

    /// [`Workspace::require`] for a kernel that also takes the positions' `q`: in debug builds,
    /// checks that `q` is the positions stage's.
    #[track_caller]
    #[inline]
    pub(crate) fn require_positions_at(&self, model: &Model, q: &[f64], what: &str) {
        self.check_model(model);
        self.require(Stage::Positions, what);
        #[cfg(debug_assertions)]
        assert!(
            q == self.q.as_slice(),
            "{what}: q differs from the q of Workspace::update_positions"
        );
        #[cfg(not(debug_assertions))]
        let _ = q;
    }

    /// Positions stage: joint transforms, body poses, motion subspaces, spatial inertias.
    /// `q`: one value per coordinate (rad or m), in the model's q order.
    ///
    /// # Panics
    /// If `q` does not have nq entries or the workspace is another model's.
    #[track_caller]
    pub fn update_positions(&mut self, model: &Model, q: &[f64]) {
        self.check(model, q, "q");
        #[cfg(debug_assertions)]
        self.q.copy_from_slice(q);
        for (j, joint) in model.joints().iter().enumerate() {
            let first = self.first_coord[j];
            let n = joint.coordinates.len();
            let mut e = eval_axes(joint, q, first);
            let xfm = x_fm(joint, &mut e);
            h_columns(joint, &e, &mut self.h_local[first..first + n]);
            self.axes[j] = e;
            let parent = &self.body_pose[joint.parent.index()];
            let g_f = parent.compose(&joint.parent_from_f);
            let g_m = g_f.compose(&xfm);
            let g_child = g_m.compose(&joint.child_from_m.inverse());
            let pm = g_m.p;
            for k in first..first + n {
                let h = &self.h_local[k];
                let om = g_f.r * ang(h);
                let v = g_f.r * lin(h);
                self.s_world[k] = svec(om, v + pm.cross(&om));
            }
            self.f_pose[j] = g_f;
            self.m_origin[j] = pm;
            self.body_pose[joint.child.index()] = g_child;
        }
        // Spatial inertia at the ground origin: [[Ic - m [c]^2, m [c]], [-m [c], m 1]].
        for (b, body) in model.bodies().iter().enumerate() {
            let pose = &self.body_pose[b];
            let c = pose.apply(&body.com);
            let ic = pose.r * body.inertia * pose.r.transpose();
            let cx = talus_model::spatial::skew(&c);
            let m = body.mass;
            let mut i6 = Matrix6::zeros();
            i6.fixed_view_mut::<3, 3>(0, 0)
                .copy_from(&(ic - cx * cx * m));
            i6.fixed_view_mut::<3, 3>(0, 3).copy_from(&(cx * m));
            i6.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-cx * m));
            i6.fixed_view_mut::<3, 3>(3, 3)
                .copy_from(&(Mat3::identity() * m));
            self.inertia_world[b] = i6;
        }
        self.stage = Stage::Positions;
    }

    /// Velocities stage: body spatial velocities and the velocity-product terms of the joint
    /// accelerations. `u`: the generalized speeds (mobility space, q order: `qd` for every
    /// joint but Ball and Free, see NOTATION.md).
    ///
    /// # Panics
    /// If the positions stage has not been computed, `u` does not have nq entries or the
    /// workspace is another model's.
    #[track_caller]
    pub fn update_velocities(&mut self, model: &Model, u: &[f64]) {
        self.check(model, u, "u");
        self.require(Stage::Positions, "Workspace::update_velocities");
        self.body_vel[0] = SVec::zeros();
        for (j, joint) in model.joints().iter().enumerate() {
            let first = self.first_coord[j];
            let n = joint.coordinates.len();
            let vp = self.body_vel[joint.parent.index()];
            let mut rel = SVec::zeros();
            for k in first..first + n {
                rel += self.s_world[k] * u[k];
            }
            self.body_vel[joint.child.index()] = vp + rel;
            // sum_k sdot_k u_k, with S columns [Om; Vc + pM x Om] (Vc at M's origin):
            //   dOm/dt = w_p x Om + R_F hdot_w,  dVc/dt = w_p x Vc + R_F hdot_v,
            //   d(pM x Om)/dt = pMdot x Om + pM x dOm/dt.
            let uj = &u[first..first + n];
            let hdu = hdot_u(joint, &self.axes[j], &self.h_local[first..first + n], uj);
            let rf = self.f_pose[j].r;
            let pm = self.m_origin[j];
            let wp = ang(&vp);
            let mut om_rel = Vec3::zeros();
            let mut vc_rel = Vec3::zeros();
            for k in first..first + n {
                let h = &self.h_local[k];
                om_rel += rf * ang(h) * u[k];
                vc_rel += rf * lin(h) * u[k];
            }
            let b_w = rf * ang(&hdu);
            let b_v = rf * lin(&hdu);
            let d_om = wp.cross(&om_rel) + b_w;
            let d_vc = wp.cross(&vc_rel) + b_v;
            let pm_dot = lin(&vp) + wp.cross(&pm) + vc_rel;
            self.sdot_u[j] = svec(d_om, d_vc + pm_dot.cross(&om_rel) + pm.cross(&d_om));
        }
        self.stage = Stage::Velocities;
    }

    /// Accelerations stage: body spatial accelerations. `udot`: the speeds' time derivatives
    /// (q order). Ground does not accelerate (gravity is an applied force).
    ///
    /// # Panics
    /// If the velocities stage has not been computed, `udot` does not have nq entries or the
    /// workspace is another model's.
    #[track_caller]
    pub fn update_accelerations(&mut self, model: &Model, udot: &[f64]) {
        self.check(model, udot, "udot");
        self.require(Stage::Velocities, "Workspace::update_accelerations");
        self.body_acc[0] = SVec::zeros();
        for (j, joint) in model.joints().iter().enumerate() {
            let first = self.first_coord[j];
            let n = joint.coordinates.len();
            let mut a = self.body_acc[joint.parent.index()] + self.sdot_u[j];
            for k in first..first + n {
                a += self.s_world[k] * udot[k];
            }
            self.body_acc[joint.child.index()] = a;
        }
        self.stage = Stage::Accelerations;
    }

    /// Position in ground of a point on `body` without the stage check (for kernels that
    /// checked once).
    #[inline]
    pub(crate) fn point_in_ground(&self, body: BodyId, local: &Vec3) -> Vec3 {
        self.body_pose[body.index()].apply(local)
    }

    /// Position in ground (m) of a point fixed on `body` at `local` (body frame, m).
    ///
    /// # Panics
    /// If the positions stage has not been computed.
    #[track_caller]
    pub fn point_position(&self, body: BodyId, local: &Vec3) -> Vec3 {
        self.require(Stage::Positions, "Workspace::point_position");
        self.point_in_ground(body, local)
    }
    /// Velocity in ground (m/s) of a point fixed on `body`.
    ///
    /// # Panics
    /// If the velocities stage has not been computed.
    #[track_caller]
    pub fn point_velocity(&self, body: BodyId, local: &Vec3) -> Vec3 {
        self.require(Stage::Velocities, "Workspace::point_velocity");
        let x = self.point_in_ground(body, local);
        let v = &self.body_vel[body.index()];
        lin(v) + ang(v).cross(&x)
    }
    /// Acceleration in ground (m/s^2) of a point fixed on `body`.
    ///
    /// # Panics
    /// If the accelerations stage has not been computed.
    #[track_caller]
    pub fn point_acceleration(&self, body: BodyId, local: &Vec3) -> Vec3 {
        self.require(Stage::Accelerations, "Workspace::point_acceleration");
        let x = self.point_in_ground(body, local);
        let v = &self.body_vel[body.index()];
        let a = &self.body_acc[body.index()];
        let vx = lin(v) + ang(v).cross(&x);
        lin(a) + ang(a).cross(&x) + ang(v).cross(&vx)
    }
    /// Angular velocity of `body` in ground (rad/s, ground axes).
    ///
    /// # Panics
    /// If the velocities stage has not been computed.
    #[track_caller]
    pub fn angular_velocity(&self, body: BodyId) -> Vec3 {
        self.require(Stage::Velocities, "Workspace::angular_velocity");
        ang(&self.body_vel[body.index()])
    }
    /// Angular acceleration of `body` in ground (rad/s^2, ground axes).
    ///
    /// # Panics
    /// If the accelerations stage has not been computed.
    #[track_caller]
    pub fn angular_acceleration(&self, body: BodyId) -> Vec3 {
        self.require(Stage::Accelerations, "Workspace::angular_acceleration");
        ang(&self.body_acc[body.index()])
    }
    /// `ground_from_body`.
    ///
    /// # Panics
    /// If the positions stage has not been computed.
    #[track_caller]
    pub fn pose(&self, body: BodyId) -> &Transform {
        self.require(Stage::Positions, "Workspace::pose");
        &self.body_pose[body.index()]
    }

    /// Calls `f(coordinate index, S column)` for every coordinate of `body`'s support (the
    /// coordinates that move it, [`Model::support`]).
    #[inline]
    pub(crate) fn for_each_supporting(
        &self,
        model: &Model,
        body: BodyId,
        mut f: impl FnMut(usize, &SVec),
    ) {
        for c in model.support(body) {
            f(c.index(), &self.s_world[c.index()]);
        }
    }
}

/// Point Jacobian (3 x nq, mobility space): `v_point = J u` in ground, for a point fixed on
/// `body` at `local` (body frame, m).
///
/// # Panics
/// If the positions stage has not been computed or the workspace is another model's.
#[track_caller]
pub fn point_jacobian(model: &Model, ws: &Workspace, body: BodyId, local: &Vec3) -> Matrix3xX<f64> {
    let mut j = Matrix3xX::zeros(ws.nq);
    point_jacobian_into(model, ws, body, local, &mut j);
    j
}

/// [`point_jacobian`] into a preallocated 3 x nq matrix (no allocation): every column is
/// overwritten (zero for the coordinates that do not move `body`).
///
/// # Panics
/// If `out` does not have nq columns, the positions stage has not been computed or the
/// workspace is another model's (contract violations).
#[track_caller]
pub fn point_jacobian_into(
    model: &Model,
    ws: &Workspace,
    body: BodyId,
    local: &Vec3,
    out: &mut Matrix3xX<f64>,
) {
    ws.check_model(model);
    ws.require(Stage::Positions, "point_jacobian_into");
    assert_eq!(
        out.ncols(),
        ws.nq,
        "point_jacobian_into: out must have nq columns"
    );
    let x = ws.point_in_ground(body, local);
    out.fill(0.0);
    ws.for_each_supporting(model, body, |k, s| {
        let col = lin(s) + ang(s).cross(&x);
        out.set_column(k, &col);
    });
}

/// The derivative of a point's ground position with respect to the coordinates, `dx/dq`
/// (3 x nq, m/rad or m/m), into a preallocated matrix: [`point_jacobian_into`] (`dx/du`)
/// times `N(q)^-1`, which changes only the columns of Ball and Free joints' rotations
/// (`J_u N^-1`, [`talus_model::spatial::body_xyz_n_inv`]). This is the Jacobian IK needs.
///
/// # Panics
/// As [`point_jacobian_into`].
#[track_caller]
pub fn point_jacobian_dq_into(
    model: &Model,
    ws: &Workspace,
    body: BodyId,
    local: &Vec3,
    out: &mut Matrix3xX<f64>,
) {
    point_jacobian_into(model, ws, body, local, out);
    for_each_rotation_block(model, ws, |k, n_inv| {
        for r in 0..3 {
            let row = nalgebra::RowVector3::new(out[(r, k)], out[(r, k + 1)], out[(r, k + 2)]);
            let dq = row * n_inv;
            for i in 0..3 {
                out[(r, k + i)] = dq[i];
            }
        }
    });
}

/// Converts generalized forces in mobility space (as [`point_forces_to_generalized`] returns
/// them) to their coordinate-space form in place: `tau_q = N(q)^-T tau_u`, the gradient with
/// respect to q of the forces' work, which differs from `tau_u` on Ball and Free joints'
/// rotations only (Simbody's `multiplyByNInv` with the matrix on the right, as its Assembler's
/// marker goal uses it).
///
/// # Panics
/// If `tau` does not have nq entries, the positions stage has not been computed or the
/// workspace is another model's.
#[track_caller]
pub fn generalized_forces_to_dq(model: &Model, ws: &Workspace, tau: &mut [f64]) {
    ws.check_model(model);
    ws.require(Stage::Positions, "generalized_forces_to_dq");
    assert_eq!(tau.len(), ws.nq, "tau must have one entry per coordinate");
    for_each_rotation_block(model, ws, |k, n_inv| {
        let t = nalgebra::RowVector3::new(tau[k], tau[k + 1], tau[k + 2]) * n_inv;
        tau[k..k + 3].copy_from_slice(t.as_slice());
    });
}

/// Calls `f(first coordinate, N(q)^-1)` for the rotation of every Ball and Free joint, at the
/// positions stage's q (the angles are the values of the joint's identity rotation axes).
fn for_each_rotation_block(model: &Model, ws: &Workspace, mut f: impl FnMut(usize, &Mat3)) {
    for j in model.angular_velocity_joints() {
        let e = &ws.axes[j.index()];
        let n_inv = body_xyz_n_inv([e.val[0], e.val[1], e.val[2]]);
        f(ws.first_coord[j.index()], &n_inv);
    }
}

/// Generalized forces of point forces, `tau = sum_i J_i^T f_i` (N or N m per speed, mobility
/// space), without forming any Jacobian: each force becomes the spatial force `[x_i x f_i; f_i]`
/// at the ground origin, these are summed per body and then over each body's subtree (leaves to
/// root), and `tau_k` is the motion subspace column of coordinate `k` dotted with the subtree
/// force of its joint's child body. `forces`: `(body, x_i, f_i)` with `x_i` the point of
/// application and `f_i` the force, both in ground (m, N). `tau` is overwritten (length nq).
/// The workspace's inverse-dynamics scratch is overwritten. For the gradient with respect to q,
/// follow with [`generalized_forces_to_dq`].
///
/// # Panics
/// If `tau` does not have nq entries, a body id is out of range, the positions stage has not
/// been computed or the workspace is another model's (contract violations).
#[track_caller]
pub fn point_forces_to_generalized(
    model: &Model,
    ws: &mut Workspace,
    forces: impl IntoIterator<Item = (BodyId, Vec3, Vec3)>,
    tau: &mut [f64],
) {
    ws.check_model(model);
    ws.require(Stage::Positions, "point_forces_to_generalized");
    assert_eq!(tau.len(), ws.nq, "tau must have one entry per coordinate");
    let w = &mut ws.force;
    w.fill(SVec::zeros());
    for (b, x, f) in forces {
        w[b.index()] += svec(x.cross(&f), f);
    }
    tau.fill(0.0);
    // Parents have lower indices than their children: one reverse sweep sums every subtree.
    for b in (1..ws.nb).rev() {
        let body = model.body(BodyId(b as u32));
        let (Some(j), Some(parent)) = (body.joint, body.parent) else {
            continue;
        };
        let wb = w[b];
        for c in &model.joints()[j.index()].coordinates {
            tau[c.index()] = ws.s_world[c.index()].dot(&wb);
        }
        w[parent.index()] += wb;
    }
}

/// Frame Jacobian (6 x nq, mobility space): `[omega; v_point] = J u` in ground for a frame fixed
/// on `body` with origin at `local`.
///
/// # Panics
/// If the positions stage has not been computed or the workspace is another model's.
#[track_caller]
pub fn frame_jacobian(
    model: &Model,
    ws: &Workspace,
    body: BodyId,
    local: &Vec3,
) -> nalgebra::Matrix6xX<f64> {
    ws.check_model(model);
    ws.require(Stage::Positions, "frame_jacobian");
    let x = ws.point_in_ground(body, local);
    let mut j = nalgebra::Matrix6xX::zeros(ws.nq);
    ws.for_each_supporting(model, body, |k, s| {
        let col = svec(ang(s), lin(s) + ang(s).cross(&x));
        j.set_column(k, &col);
    });
    j
}
