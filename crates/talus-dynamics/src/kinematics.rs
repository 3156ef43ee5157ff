//! Position, velocity and acceleration passes, and Jacobians.

use nalgebra::{DMatrix, Matrix3xX, Matrix6, Vector6};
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

/// Per-thread scratch and results for one model, sized by [`Workspace::new`].
///
/// Filled in stages: [`Workspace::update_positions`] (poses, joint motion subspaces),
/// [`Workspace::update_velocities`], [`Workspace::update_accelerations`]. Each field's doc
/// says which stage fills it. Spatial vectors are in ground, at the ground origin.
#[derive(Debug, Clone)]
pub struct Workspace {
    pub(crate) nq: usize,
    pub(crate) nb: usize,
    /// Evaluated transform axes per joint (positions stage).
    pub(crate) axes: Vec<AxisEval>,
    /// `ground_from_body` per body (positions stage). Index = BodyId.
    pub body_pose: Vec<Transform>,
    /// `ground_from_F` per joint (positions stage).
    pub(crate) f_pose: Vec<Transform>,
    /// Origin of M per joint, in ground (positions stage).
    pub(crate) m_origin: Vec<Vec3>,
    /// H columns in F per coordinate (positions stage).
    pub(crate) h_local: Vec<SVec>,
    /// Motion subspace column per coordinate, ground Plücker at origin (positions stage).
    pub(crate) s_world: Vec<SVec>,
    /// Spatial velocity per body (velocities stage).
    pub body_vel: Vec<SVec>,
    /// Velocity-product acceleration `sum sdot_k u_k` per joint (velocities stage).
    pub(crate) sdot_u: Vec<SVec>,
    /// Spatial acceleration per body (accelerations stage).
    pub body_acc: Vec<SVec>,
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
    /// Per body, the coordinates of every joint from it to ground (fixed by the topology).
    pub(crate) support: Vec<Vec<u32>>,
}

impl Workspace {
    /// A workspace for `model` (allocates once).
    pub fn new(model: &Model) -> Self {
        let nb = model.nbodies();
        let nq = model.nq();
        let nj = model.joints().len();
        let mut first_coord = vec![0; nj];
        for (j, joint) in model.joints().iter().enumerate() {
            first_coord[j] = joint.coordinates.first().map_or(0, |c| c.index());
        }
        let mut support = vec![Vec::new(); nb];
        for (b, body) in model.bodies().iter().enumerate() {
            let mut list = Vec::new();
            let mut cur = body.joint;
            while let Some(j) = cur {
                let joint = &model.joints()[j.index()];
                list.extend(joint.coordinates.iter().map(|c| c.0));
                cur = model.body(joint.parent).joint;
            }
            support[b] = list;
        }
        Self {
            nq,
            nb,
            support,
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
        }
    }

    #[track_caller]
    fn check(&self, model: &Model, v: &[f64], what: &str) {
        assert!(
            self.nb == model.nbodies() && self.nq == model.nq(),
            "workspace was made for another model ({} bodies, {} coordinates; model has {} and {})",
            self.nb,
            self.nq,
            model.nbodies(),
            model.nq()
        );
        assert_eq!(
            v.len(),
            self.nq,
            "{what} must have one entry per coordinate ({})",
            self.nq
        );
    }

    /// Positions stage: joint transforms, body poses, motion subspaces, spatial inertias.
    /// `q`: one value per coordinate (rad or m), in the model's q order.
    #[track_caller]
    pub fn update_positions(&mut self, model: &Model, q: &[f64]) {
        self.check(model, q, "q");
        for (j, joint) in model.joints().iter().enumerate() {
            let first = self.first_coord[j];
            let n = joint.coordinates.len();
            let e = eval_axes(joint, q, first);
            self.axes[j] = e;
            let xfm = x_fm(joint, &e);
            h_columns(joint, &e, &mut self.h_local[first..first + n]);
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
    }

    /// Velocities stage (needs positions): body spatial velocities and the velocity-product
    /// terms of the joint accelerations. `qd`: coordinate rates.
    #[track_caller]
    pub fn update_velocities(&mut self, model: &Model, qd: &[f64]) {
        self.check(model, qd, "qd");
        self.body_vel[0] = SVec::zeros();
        for (j, joint) in model.joints().iter().enumerate() {
            let first = self.first_coord[j];
            let n = joint.coordinates.len();
            let vp = self.body_vel[joint.parent.index()];
            let mut rel = SVec::zeros();
            for k in first..first + n {
                rel += self.s_world[k] * qd[k];
            }
            self.body_vel[joint.child.index()] = vp + rel;
            // sum_k sdot_k u_k, with S columns [Om; Vc + pM x Om] (Vc at M's origin):
            //   dOm/dt = w_p x Om + R_F hdot_w,  dVc/dt = w_p x Vc + R_F hdot_v,
            //   d(pM x Om)/dt = pMdot x Om + pM x dOm/dt.
            let u = &qd[first..first + n];
            let hdu = hdot_u(joint, &self.axes[j], &self.h_local[first..first + n], u);
            let rf = self.f_pose[j].r;
            let pm = self.m_origin[j];
            let wp = ang(&vp);
            let mut om_rel = Vec3::zeros();
            let mut vc_rel = Vec3::zeros();
            for k in first..first + n {
                let h = &self.h_local[k];
                om_rel += rf * ang(h) * qd[k];
                vc_rel += rf * lin(h) * qd[k];
            }
            let b_w = rf * ang(&hdu);
            let b_v = rf * lin(&hdu);
            let d_om = wp.cross(&om_rel) + b_w;
            let d_vc = wp.cross(&vc_rel) + b_v;
            let pm_dot = lin(&vp) + wp.cross(&pm) + vc_rel;
            self.sdot_u[j] = svec(d_om, d_vc + pm_dot.cross(&om_rel) + pm.cross(&d_om));
        }
    }

    /// Accelerations stage (needs velocities): body spatial accelerations. `qdd`: coordinate
    /// second derivatives. Ground does not accelerate (gravity is an applied force).
    #[track_caller]
    pub fn update_accelerations(&mut self, model: &Model, qdd: &[f64]) {
        self.check(model, qdd, "qdd");
        self.body_acc[0] = SVec::zeros();
        for (j, joint) in model.joints().iter().enumerate() {
            let first = self.first_coord[j];
            let n = joint.coordinates.len();
            let mut a = self.body_acc[joint.parent.index()] + self.sdot_u[j];
            for k in first..first + n {
                a += self.s_world[k] * qdd[k];
            }
            self.body_acc[joint.child.index()] = a;
        }
    }

    /// Position in ground of a point fixed on `body` (positions stage needed).
    pub fn point_position(&self, body: BodyId, local: &Vec3) -> Vec3 {
        self.body_pose[body.index()].apply(local)
    }
    /// Velocity in ground of a point fixed on `body` (velocities stage needed).
    pub fn point_velocity(&self, body: BodyId, local: &Vec3) -> Vec3 {
        let x = self.point_position(body, local);
        let v = &self.body_vel[body.index()];
        lin(v) + ang(v).cross(&x)
    }
    /// Acceleration in ground of a point fixed on `body` (accelerations stage needed).
    pub fn point_acceleration(&self, body: BodyId, local: &Vec3) -> Vec3 {
        let x = self.point_position(body, local);
        let v = &self.body_vel[body.index()];
        let a = &self.body_acc[body.index()];
        let vx = lin(v) + ang(v).cross(&x);
        lin(a) + ang(a).cross(&x) + ang(v).cross(&vx)
    }
    /// Angular velocity of `body` in ground (velocities stage needed).
    pub fn angular_velocity(&self, body: BodyId) -> Vec3 {
        ang(&self.body_vel[body.index()])
    }
    /// Angular acceleration of `body` in ground (accelerations stage needed).
    pub fn angular_acceleration(&self, body: BodyId) -> Vec3 {
        ang(&self.body_acc[body.index()])
    }
    /// `ground_from_body` (positions stage needed).
    pub fn pose(&self, body: BodyId) -> &Transform {
        &self.body_pose[body.index()]
    }

    /// Calls `f(coordinate index, S column)` for every coordinate that moves `body`, i.e. the
    /// coordinates of the joints from `body` back to ground.
    pub(crate) fn for_each_supporting(
        &self,
        model: &Model,
        body: BodyId,
        mut f: impl FnMut(usize, &SVec),
    ) {
        debug_assert_eq!(self.nb, model.nbodies());
        for &k in &self.support[body.index()] {
            f(k as usize, &self.s_world[k as usize]);
        }
    }
}

/// Point Jacobian (3 x nq): `v_point = J qd` in ground, for a point fixed on `body` at `local`
/// (body frame, m). Positions stage needed.
pub fn point_jacobian(model: &Model, ws: &Workspace, body: BodyId, local: &Vec3) -> Matrix3xX<f64> {
    let x = ws.point_position(body, local);
    let mut j = Matrix3xX::zeros(ws.nq);
    ws.for_each_supporting(model, body, |k, s| {
        let col = lin(s) + ang(s).cross(&x);
        j.set_column(k, &col);
    });
    j
}

/// [`point_jacobian`] into a preallocated 3 x nq matrix (no allocation): every column is
/// overwritten (zero for the coordinates that do not move `body`). Positions stage needed.
///
/// # Panics
/// If `out` does not have nq columns (contract violation).
#[track_caller]
pub fn point_jacobian_into(
    model: &Model,
    ws: &Workspace,
    body: BodyId,
    local: &Vec3,
    out: &mut Matrix3xX<f64>,
) {
    assert_eq!(
        out.ncols(),
        ws.nq,
        "point_jacobian_into: out must have nq columns"
    );
    let x = ws.point_position(body, local);
    out.fill(0.0);
    ws.for_each_supporting(model, body, |k, s| {
        let col = lin(s) + ang(s).cross(&x);
        out.set_column(k, &col);
    });
}

/// Generalized forces of point forces, `tau = sum_i J_i^T f_i` (N or N m per coordinate),
/// without forming any Jacobian: each force becomes the spatial force `[x_i x f_i; f_i]` at the
/// ground origin, these are summed per body and then over each body's subtree (leaves to
/// root), and `tau_k` is the motion subspace column of coordinate `k` dotted with the subtree
/// force of its joint's child body. `forces`: `(body, x_i, f_i)` with `x_i` the point of
/// application and `f_i` the force, both in ground (m, N). `tau` is overwritten (length nq).
/// Positions stage needed; the workspace's inverse-dynamics scratch is overwritten.
///
/// # Panics
/// If `tau` does not have nq entries or a body id is out of range (contract violation).
#[track_caller]
pub fn point_forces_to_generalized(
    model: &Model,
    ws: &mut Workspace,
    forces: impl IntoIterator<Item = (BodyId, Vec3, Vec3)>,
    tau: &mut [f64],
) {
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

/// Frame Jacobian (6 x nq): `[omega; v_point] = J qd` in ground for a frame fixed on `body` with
/// origin at `local`. Positions stage needed.
pub fn frame_jacobian(
    model: &Model,
    ws: &Workspace,
    body: BodyId,
    local: &Vec3,
) -> nalgebra::Matrix6xX<f64> {
    let x = ws.point_position(body, local);
    let mut j = nalgebra::Matrix6xX::zeros(ws.nq);
    ws.for_each_supporting(model, body, |k, s| {
        let col = svec(ang(s), lin(s) + ang(s).cross(&x));
        j.set_column(k, &col);
    });
    j
}
