//! Geometry paths: length, lengthening speed, moment arms; ligament tension.

use talus_model::{GeometryPath, Ligament, Model, PathPoint, Vec3};

use crate::kinematics::Workspace;
use crate::point_jacobian;

/// Length, speed and moment arms of a path at one state.
#[derive(Debug, Clone, PartialEq)]
pub struct PathKinematics {
    /// Path length (m): the polyline through the active points (no wrapping).
    pub length: f64,
    /// Lengthening speed dL/dt (m/s).
    pub speed: f64,
    /// Moment arm about each coordinate, `r_k = -dL/dq_k` (m, or m/m for translations).
    pub moment_arms: Vec<f64>,
}

/// Location of a path point in its body frame at q, and d(location)/dq_c for moving points.
fn local_point(p: &PathPoint, q: &[f64]) -> (Vec3, [(usize, Vec3); 3], bool) {
    let none = [(usize::MAX, Vec3::zeros()); 3];
    match p {
        PathPoint::Fixed { location, .. } => (*location, none, true),
        PathPoint::Conditional {
            location,
            coordinate,
            range,
            ..
        } => {
            let v = q[coordinate.index()];
            (*location, none, v >= range[0] && v <= range[1])
        }
        PathPoint::Moving {
            components,
            default,
            ..
        } => {
            let mut loc = *default;
            let mut d = none;
            for (i, comp) in components.iter().enumerate() {
                if let Some((c, f)) = comp {
                    let (v, d1, _) = f.eval(q[c.index()]);
                    loc[i] = v;
                    let mut e = Vec3::zeros();
                    e[i] = d1;
                    d[i] = (c.index(), e);
                }
            }
            (loc, d, true)
        }
    }
}

/// Path length at the current positions stage (`q` needed for conditional and moving points).
pub fn path_length(ws: &Workspace, path: &GeometryPath, q: &[f64]) -> f64 {
    let mut prev: Option<Vec3> = None;
    let mut len = 0.0;
    for p in &path.points {
        let (loc, _, active) = local_point(p, q);
        if !active {
            continue;
        }
        let x = ws.point_position(p.body(), &loc);
        if let Some(px) = prev {
            len += (x - px).norm();
        }
        prev = Some(x);
    }
    len
}

/// Length, lengthening speed and moment arms of `path` (positions stage needed; `qd` gives the
/// speed). Conditional points switch in or out as OpenSim's do (inclusive range); moving
/// points contribute their own motion on the body.
pub fn path_kinematics(
    model: &Model,
    ws: &Workspace,
    path: &GeometryPath,
    q: &[f64],
    qd: &[f64],
) -> PathKinematics {
    let nq = model.nq();
    let mut dl_dq = vec![0.0; nq];
    let mut length = 0.0;
    // (position, Jacobian) of the previous active point
    let mut prev: Option<(Vec3, nalgebra::Matrix3xX<f64>)> = None;
    for p in &path.points {
        let (loc, dloc, active) = local_point(p, q);
        if !active {
            continue;
        }
        let body = p.body();
        let x = ws.point_position(body, &loc);
        let mut j = point_jacobian(model, ws, body, &loc);
        let r = ws.pose(body).r;
        for (c, d) in dloc {
            if c != usize::MAX {
                let col = j.column(c) + r * d;
                j.set_column(c, &col);
            }
        }
        if let Some((px, pj)) = &prev {
            let seg = x - px;
            let l = seg.norm();
            length += l;
            if l > 0.0 {
                let e = seg / l;
                let dj = &j - pj;
                for k in 0..nq {
                    dl_dq[k] += e.dot(&dj.column(k).into_owned());
                }
            }
        }
        prev = Some((x, j));
    }
    let speed = dl_dq.iter().zip(qd).map(|(a, b)| a * b).sum();
    PathKinematics {
        length,
        speed,
        moment_arms: dl_dq.iter().map(|v| -v).collect(),
    }
}

/// Ligament tension (N) at path length `length` (m): the ligament's law at the engineering
/// strain `L/L0 - 1`; zero at or below the resting length. For the OpenSim curve law this is
/// `Ligament::getTension` exactly (`pcsa_force * curve(L/L0)`).
pub fn ligament_tension(lig: &Ligament, length: f64) -> f64 {
    if length <= lig.resting_length {
        return 0.0;
    }
    match &lig.law {
        // Evaluate at L/L0 itself (not 1 + eps) so the curve sees OpenSim's exact argument.
        talus_model::LigamentLaw::Curve { pcsa_force, curve } => {
            curve.value(length / lig.resting_length) * pcsa_force
        }
        law => law.tension(length / lig.resting_length - 1.0),
    }
}
