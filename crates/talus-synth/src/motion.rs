//! The true motion of the synthetic stance: the foot joints follow [`crate::FOOT_CURVES`], and
//! the shank's six coordinates place the calcaneus at the prescribed pitch to the floor,
//! pivoting about a point that stays on the floor. q, qd and qdd at every frame.

use nalgebra::{Matrix6, Vector6};
use talus_dynamics::{Workspace, frame_jacobian, point_jacobian};
use talus_model::{BodyId, CubicSpline, Function, Mat3, Model, SplineKind, Transform, Vec3};
use talus_trial::Trajectory;

use crate::curves::{FOOT_CURVES, HEEL_RISE, foot_pitch_deg};
use crate::sole::Sole;
use crate::{StanceSettings, SynthError};

/// The shank's six-DOF joint coordinates of talus-foot's right foot, in the order of
/// [`zxy_angles`] and then the translations.
const SHANK: [&str; 6] = [
    "shank_tilt_r",
    "shank_list_r",
    "shank_rotation_r",
    "shank_tx_r",
    "shank_ty_r",
    "shank_tz_r",
];

/// Body-fixed z-x-y angles `[a, b, c]` of `R = Rz(a) Rx(b) Ry(c)` (the shank's six-DOF joint).
fn zxy_angles(r: &Mat3) -> [f64; 3] {
    let b = r[(2, 1)].clamp(-1.0, 1.0).asin();
    let a = (-r[(0, 1)]).atan2(r[(1, 1)]);
    let c = (-r[(2, 0)]).atan2(r[(2, 2)]);
    [a, b, c]
}

fn rot_z(a: f64) -> Mat3 {
    let (s, c) = a.sin_cos();
    Mat3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// q, qd, qdd of one frame (model order; rad or m, per s, per s^2).
struct State {
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
}

/// Everything the frames share: the model's indices, the foot curves, the reference poses.
struct Stance<'m> {
    model: &'m Model,
    stance_s: f64,
    q0: Vec<f64>,
    calcn: BodyId,
    shank: [usize; 6],
    curves: Vec<(usize, Function)>,
    /// `ground_from_calcn` of the default pose (the foot flat on the floor).
    calcn0: Transform,
    /// The heel contact point in the calcaneus (the pivot before heel rise).
    heel: Vec3,
    /// The metatarsal-head contact point: body and point in it (the pivot after heel rise).
    fore: (BodyId, Vec3),
    /// Where that point is on the floor during heel rise: where it is when the heel rises.
    fore_floor: Vec3,
}

fn find_coord(model: &Model, name: &str) -> Result<usize, SynthError> {
    model
        .find_coordinate(name)
        .map(|c| c.index())
        .ok_or_else(|| SynthError::MissingCoordinate(name.to_string()))
}

impl<'m> Stance<'m> {
    fn new(
        model: &'m Model,
        sole: &Sole,
        settings: &StanceSettings,
        ws: &mut Workspace,
    ) -> Result<Self, SynthError> {
        let calcn = crate::find_body(model, "calcn_r")?;
        let mut shank = [0; 6];
        for (k, name) in shank.iter_mut().zip(SHANK) {
            *k = find_coord(model, name)?;
        }
        let mut curves = Vec::with_capacity(FOOT_CURVES.len());
        for c in &FOOT_CURVES {
            let k = find_coord(model, c.coordinate)?;
            let (x, y): (Vec<f64>, Vec<f64>) = c
                .knots
                .iter()
                .map(|(p, d)| (p / 100.0, d.to_radians()))
                .unzip();
            let spline = CubicSpline::new(SplineKind::Natural, x, y)
                .expect("FOOT_CURVES: at least two knots, increasing in stance");
            curves.push((k, Function::Spline(spline)));
        }
        let q0 = model.default_q();
        ws.update_positions(model, &q0);
        let calcn0 = *ws.pose(calcn);
        let mut stance = Stance {
            model,
            stance_s: settings.stance_s,
            q0,
            calcn,
            shank,
            curves,
            calcn0,
            heel: sole.local[0],
            fore: (sole.bodies[2], sole.local[2]),
            fore_floor: Vec3::zeros(),
        };
        ws.update_positions(model, &stance.foot(HEEL_RISE).q);
        stance.fore_floor = calcn0.apply(&stance.fore_in_calcn(ws));
        Ok(stance)
    }

    /// The foot joints at stance fraction `s` with their time derivatives; the shank at zero.
    fn foot(&self, s: f64) -> State {
        let nq = self.q0.len();
        let mut st = State {
            q: self.q0.clone(),
            qd: vec![0.0; nq],
            qdd: vec![0.0; nq],
        };
        let t = self.stance_s;
        for (k, fun) in &self.curves {
            let (v, d, dd) = fun.eval(s);
            st.q[*k] = v;
            st.qd[*k] = d / t;
            st.qdd[*k] = dd / (t * t);
        }
        for &k in &self.shank {
            st.q[k] = 0.0;
        }
        st
    }

    /// The metatarsal-head point in the calcaneus frame at the workspace's pose (it moves
    /// relative to the calcaneus with the midfoot joints).
    fn fore_in_calcn(&self, ws: &Workspace) -> Vec3 {
        ws.pose(self.calcn)
            .inverse()
            .apply(&ws.point_position(self.fore.0, &self.fore.1))
    }

    /// The state at time `t` (frame `frame`, for errors): the foot's curves, and the shank's
    /// coordinates that put the calcaneus at the prescribed pitch about its pivot. Leaves the
    /// workspace at the returned state's positions, velocities and accelerations.
    fn state(&self, ws: &mut Workspace, frame: usize, t: f64) -> Result<State, SynthError> {
        let model = self.model;
        let s = t / self.stance_s;
        let mut st = self.foot(s);
        // Tibia at the ground origin: the pose of the calcaneus is tibia_from_calcn.
        ws.update_positions(model, &st.q);
        let tib_from_calc = *ws.pose(self.calcn);
        let fore_c = self.fore_in_calcn(ws);
        // Wanted calcaneus pose: pitched about its pivot, which stays on the floor.
        let [pitch, pitch_d, pitch_dd] = foot_pitch_deg(s);
        let phi = pitch.to_radians();
        let r = rot_z(phi) * self.calcn0.r;
        let (pivot_c, pivot_g, pivot) = if s < HEEL_RISE {
            (
                self.heel,
                self.calcn0.apply(&self.heel),
                (self.calcn, self.heel),
            )
        } else {
            (fore_c, self.fore_floor, self.fore)
        };
        let ground_from_calc = Transform::new(r, pivot_g - r * pivot_c);
        let ground_from_tib = ground_from_calc.compose(&tib_from_calc.inverse());
        let [a, b, c] = zxy_angles(&ground_from_tib.r);
        let p = ground_from_tib.p;
        for (&k, v) in self.shank.iter().zip([a, b, c, p.x, p.y, p.z]) {
            st.q[k] = v;
        }
        ws.update_positions(model, &st.q);
        let got = ws.pose(self.calcn);
        let err = (got.r - ground_from_calc.r).abs().max() + (got.p - ground_from_calc.p).norm();
        if err > 1e-9 {
            return Err(SynthError::Shank {
                frame,
                what: format!("the calcaneus is placed {err:.3e} off its prescribed pose"),
            });
        }
        let rate = pitch_d.to_radians() / self.stance_s;
        let acc = pitch_dd.to_radians() / (self.stance_s * self.stance_s);
        self.shank_rates(ws, frame, pivot, [rate, acc], &mut st)?;
        Ok(st)
    }

    /// Sets the shank's qd and qdd (zero on entry) so that the calcaneus turns about the ground
    /// z axis at `pitch[0]` (rad/s) with acceleration `pitch[1]` (rad/s^2) while the point
    /// `pivot` (body, point in it) stays still: the time derivatives of the constraints that
    /// [`Stance::state`] solves for q. `J_s qd_s = target - J_f qd_f` and
    /// `J_s qdd_s = target' - (J qdd_f + Jdot qd)`, with `J` the calcaneus' angular velocity
    /// rows over the pivot's velocity rows and `J_s` its shank columns. Positions stage needed.
    fn shank_rates(
        &self,
        ws: &mut Workspace,
        frame: usize,
        pivot: (BodyId, Vec3),
        pitch: [f64; 2],
        st: &mut State,
    ) -> Result<(), SynthError> {
        let model = self.model;
        let jw = frame_jacobian(model, ws, self.calcn, &Vec3::zeros());
        let jp = point_jacobian(model, ws, pivot.0, &pivot.1);
        let mut js = Matrix6::zeros();
        for (c, &k) in self.shank.iter().enumerate() {
            for r in 0..3 {
                js[(r, c)] = jw[(r, k)];
                js[(r + 3, c)] = jp[(r, k)];
            }
        }
        let lu = js.lu();
        let solve = |w: Vec3, v: Vec3| {
            lu.solve(&Vector6::new(w.x, w.y, w.z, v.x, v.y, v.z))
                .ok_or_else(|| SynthError::Shank {
                    frame,
                    what:
                        "the shank's coordinates do not control the calcaneus (singular Jacobian)"
                            .into(),
                })
        };
        let z = Vec3::z();
        ws.update_velocities(model, &st.qd);
        let u = solve(
            z * pitch[0] - ws.angular_velocity(self.calcn),
            -ws.point_velocity(pivot.0, &pivot.1),
        )?;
        for (c, &k) in self.shank.iter().enumerate() {
            st.qd[k] = u[c];
        }
        ws.update_velocities(model, &st.qd);
        ws.update_accelerations(model, &st.qdd);
        let a = solve(
            z * pitch[1] - ws.angular_acceleration(self.calcn),
            -ws.point_acceleration(pivot.0, &pivot.1),
        )?;
        for (c, &k) in self.shank.iter().enumerate() {
            st.qdd[k] = a[c];
        }
        Ok(())
    }
}

/// The true trajectory of the stance: `settings.frames()` frames from heel strike (t = 0) to
/// toe-off (t = `stance_s`), q, qd and qdd of every coordinate of `model`.
pub(crate) fn truth(
    model: &Model,
    sole: &Sole,
    settings: &StanceSettings,
) -> Result<Trajectory, SynthError> {
    let mut ws = Workspace::new(model);
    let stance = Stance::new(model, sole, settings, &mut ws)?;
    let frames = settings.frames();
    let dt = settings.stance_s / (frames - 1) as f64;
    let nq = model.nq();
    let mut time = Vec::with_capacity(frames);
    let (mut q, mut qd, mut qdd) = (
        Vec::with_capacity(frames * nq),
        Vec::with_capacity(frames * nq),
        Vec::with_capacity(frames * nq),
    );
    for f in 0..frames {
        let t = f as f64 * dt;
        let st = stance.state(&mut ws, f, t)?;
        time.push(t);
        q.extend(st.q);
        qd.extend(st.qd);
        qdd.extend(st.qdd);
    }
    crate::markers::model_trajectory_with_rates(model, time, [q, qd, qdd])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zxy_angles_invert_the_product() {
        let (a, b, c) = (0.3, -0.2, 0.7);
        let rx = |t: f64| Mat3::new(1.0, 0.0, 0.0, 0.0, t.cos(), -t.sin(), 0.0, t.sin(), t.cos());
        let ry = |t: f64| Mat3::new(t.cos(), 0.0, t.sin(), 0.0, 1.0, 0.0, -t.sin(), 0.0, t.cos());
        let r = rot_z(a) * rx(b) * ry(c);
        let got = zxy_angles(&r);
        // Round-off only: 1e-12 rad.
        for (g, w) in got.iter().zip([a, b, c]) {
            assert!((g - w).abs() < 1e-12, "{got:?}");
        }
    }
}
