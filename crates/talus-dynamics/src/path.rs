//! Geometry paths: length, lengthening speed, moment arms; ligament tension.

use talus_model::{GeometryPath, Ligament, Model, PathPoint, Vec3};

use crate::kinematics::Workspace;
use crate::kinematics::svec;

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
/// points contribute their own motion on the body. Allocates the moment-arm vector; see
/// [`path_kinematics_into`] for the allocation-free kernel.
pub fn path_kinematics(
    model: &Model,
    ws: &Workspace,
    path: &GeometryPath,
    q: &[f64],
    qd: &[f64],
) -> PathKinematics {
    let mut moment_arms = vec![0.0; model.nq()];
    let (length, speed) = path_kinematics_into(model, ws, path, q, qd, &mut moment_arms);
    PathKinematics {
        length,
        speed,
        moment_arms,
    }
}

/// The kernel of [`path_kinematics`]: writes the moment arms (`-dL/dq`, one per coordinate)
/// into `moment_arms` and returns `(length, speed)`. No allocation.
///
/// Method: with `e_i` the unit vector of segment i, `dL/dq = sum_points f_p . dx_p/dq` where
/// `f_p = e_(p-1) - e_p` (the unit-tension force the path applies at point p, with the sign of
/// a lengthening). Each point's force is applied as the ground-origin wrench `[x_p x f_p; f_p]`
/// and projected on the motion subspace of every coordinate from its body to ground; a moving
/// point adds `f_p . R d(location)/dq_c`.
#[track_caller]
pub fn path_kinematics_into(
    model: &Model,
    ws: &Workspace,
    path: &GeometryPath,
    q: &[f64],
    qd: &[f64],
    moment_arms: &mut [f64],
) -> (f64, f64) {
    assert_eq!(
        moment_arms.len(),
        model.nq(),
        "moment_arms needs one entry per coordinate"
    );
    moment_arms.fill(0.0);
    // Pass 1 (over active points): positions and segment directions, kept in a small stack
    // buffer for typical paths; longer paths fall back to the heap.
    const STACK: usize = 16;
    let mut buf_x = [Vec3::zeros(); STACK];
    let mut buf_i = [0usize; STACK];
    let mut heap_x: Vec<Vec3> = Vec::new();
    let mut heap_i: Vec<usize> = Vec::new();
    let mut n = 0usize;
    for (idx, p) in path.points.iter().enumerate() {
        let (loc, _, active) = local_point(p, q);
        if !active {
            continue;
        }
        let x = ws.point_position(p.body(), &loc);
        if n < STACK && heap_x.is_empty() {
            buf_x[n] = x;
            buf_i[n] = idx;
        } else {
            if heap_x.is_empty() {
                heap_x.extend_from_slice(&buf_x[..n]);
                heap_i.extend_from_slice(&buf_i[..n]);
            }
            heap_x.push(x);
            heap_i.push(idx);
        }
        n += 1;
    }
    let (xs, ids): (&[Vec3], &[usize]) = if heap_x.is_empty() {
        (&buf_x[..n], &buf_i[..n])
    } else {
        (&heap_x, &heap_i)
    };
    let mut length = 0.0;
    let unit = |a: usize| -> Vec3 {
        let seg = xs[a + 1] - xs[a];
        let l = seg.norm();
        if l > 0.0 { seg / l } else { Vec3::zeros() }
    };
    for a in 0..n.saturating_sub(1) {
        length += (xs[a + 1] - xs[a]).norm();
    }
    // The unit-tension forces of a path sum to a zero wrench (they telescope, and each
    // segment's force lies on its own line), so a coordinate that moves every point alike - one
    // that supports the deepest common ancestor of the points' bodies - gets exactly zero:
    // each point only walks its chain up to that ancestor.
    if n < 2 {
        // Fewer than two active points: no length, no moment arms.
        return (0.0, 0.0);
    }
    let mut common = path.points[ids[0]].body();
    for &i in &ids[1..] {
        common = common_ancestor(model, common, path.points[i].body());
    }
    let skip = ws.support[common.index()].len();
    // Pass 2: dL/dq accumulated into moment_arms (negated at the end).
    for a in 0..n {
        let before = if a > 0 { unit(a - 1) } else { Vec3::zeros() };
        let after = if a + 1 < n { unit(a) } else { Vec3::zeros() };
        let f = before - after;
        if f == Vec3::zeros() {
            continue;
        }
        let p = &path.points[ids[a]];
        let body = p.body();
        let w = svec(xs[a].cross(&f), f);
        let chain = &ws.support[body.index()];
        for &k in &chain[..chain.len() - skip] {
            moment_arms[k as usize] += ws.s_world[k as usize].dot(&w);
        }
        if let PathPoint::Moving { components, .. } = p {
            let r = ws.pose(body).r;
            for (i, comp) in components.iter().enumerate() {
                if let Some((c, func)) = comp {
                    let mut d = Vec3::zeros();
                    d[i] = func.d1(q[c.index()]);
                    moment_arms[c.index()] += f.dot(&(r * d));
                }
            }
        }
    }
    let speed = moment_arms.iter().zip(qd).map(|(a, b)| a * b).sum();
    for m in moment_arms.iter_mut() {
        *m = -*m;
    }
    (length, speed)
}

/// The deepest body that is an ancestor of (or equal to) both `a` and `b`.
fn common_ancestor(
    model: &Model,
    a: talus_model::BodyId,
    b: talus_model::BodyId,
) -> talus_model::BodyId {
    // Bodies are ordered so that a parent's index is below its children's: climb the larger.
    let (mut a, mut b) = (a, b);
    while a != b {
        if a.index() > b.index() {
            a = model.body(a).parent.unwrap_or(talus_model::BodyId(0));
        } else {
            b = model.body(b).parent.unwrap_or(talus_model::BodyId(0));
        }
    }
    a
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
