//! Wrapping truths that need no OpenSim: in a plane normal to a cylinder's axis OpenSim's
//! tangent construction is exact, so the length is the classic straight-arc-straight length,
//! moment arms are `-dL/dq` and speeds `dL/dt`; lengths are continuous as a path starts and
//! stops touching an object.

use talus_dynamics::{Workspace, path_geometry, path_kinematics, path_length};
use talus_model::{
    CoordinateSpec, JointSpec, JointType, Mat3, Model, ModelBuilder, MotionType, PathPointSpec,
    PathSpec, PathWrapSpec, Transform, Vec3, WrapObjectSpec, WrapShape,
};

fn fixed(name: &str, body: &str, x: f64, y: f64) -> PathPointSpec {
    PathPointSpec::Fixed {
        name: name.into(),
        body: body.into(),
        location: Vec3::new(x, y, 0.0),
    }
}

fn at(x: f64, y: f64) -> Transform {
    Transform::new(Mat3::identity(), Vec3::new(x, y, 0.0))
}

/// Ground, `b1` on a pin about z at the origin, `b2` on a pin about z at b1's (0.3, 0, 0): all
/// motion in the plane z = 0. Paths (actuators) from ground to b2:
/// * `ground_cyl`: over a cylinder fixed to ground;
/// * `knee_cyl`: over a cylinder on b1 at the b2 joint (the wrap body moves);
/// * `sphere`: over a sphere on ground.
fn planar_model() -> Model {
    let mut mb = ModelBuilder::new("planar");
    let inertia = Mat3::identity() * 0.01;
    mb.add_body("b1", 1.0, Vec3::new(0.15, 0.0, 0.0), inertia);
    mb.add_body("b2", 1.0, Vec3::new(0.1, 0.0, 0.0), inertia);
    let pin = |name: &str, parent: &str, child: &str, p: Transform, q: &str| {
        JointSpec::standard(
            name,
            JointType::Pin,
            parent,
            p,
            child,
            Transform::identity(),
            vec![CoordinateSpec::new(q, MotionType::Rotational)],
        )
        .expect("pin")
    };
    mb.add_joint(pin("j1", "ground", "b1", Transform::identity(), "q1"));
    mb.add_joint(pin("j2", "b1", "b2", at(0.3, 0.0), "q2"));
    let cyl = |r| WrapShape::Cylinder {
        radius: r,
        length: 0.2,
    };
    mb.add_wrap_object(WrapObjectSpec::new("gc", "ground", at(0.1, 0.0), cyl(0.03)));
    mb.add_wrap_object(WrapObjectSpec::new("kc", "b1", at(0.3, 0.0), cyl(0.02)));
    mb.add_wrap_object(WrapObjectSpec::new(
        "gs",
        "ground",
        at(0.1, 0.0),
        WrapShape::Sphere { radius: 0.03 },
    ));
    let path = |points: Vec<PathPointSpec>, wraps: Vec<PathWrapSpec>| PathSpec { points, wraps };
    let add = |mb: &mut ModelBuilder, name: &str, p: PathSpec| {
        mb.add_actuator(name, p, 1.0, [0.0, 1.0]);
    };
    add(
        &mut mb,
        "ground_cyl",
        path(
            vec![
                fixed("o", "ground", -0.1, 0.04),
                fixed("i", "b2", 0.06, 0.035),
            ],
            vec![PathWrapSpec::new("gc")],
        ),
    );
    add(
        &mut mb,
        "knee_cyl",
        path(
            vec![
                fixed("o", "ground", 0.0, 0.025),
                fixed("i", "b2", 0.1, 0.022),
            ],
            vec![PathWrapSpec::new("kc")],
        ),
    );
    add(
        &mut mb,
        "sphere",
        path(
            vec![
                fixed("o", "ground", -0.1, 0.04),
                fixed("i", "b2", 0.06, 0.035),
            ],
            vec![PathWrapSpec::new("gs")],
        ),
    );
    mb.build().expect("model")
}

fn actuator_path<'a>(m: &'a Model, name: &str) -> &'a talus_model::GeometryPath {
    &m.actuators()
        .iter()
        .find(|a| a.name == name)
        .expect("actuator")
        .path
}

/// Poses over a grid of both coordinates.
fn poses() -> Vec<[f64; 2]> {
    let mut v = Vec::new();
    for i in 0..13 {
        for j in 0..9 {
            v.push([-0.9 + 1.5 * i as f64 / 12.0, -1.2 + 2.0 * j as f64 / 8.0]);
        }
    }
    v
}

/// The classic length of a planar wrap: tangent lengths plus the arc between tangent points.
fn circle_wrap_length(p1: Vec3, p2: Vec3, c: Vec3, r: f64, t1: Vec3, t2: Vec3) -> f64 {
    let l1 = ((p1 - c).norm_squared() - r * r).sqrt();
    let l2 = ((p2 - c).norm_squared() - r * r).sqrt();
    let ang = (t1 - c).angle(&(t2 - c));
    l1 + r * ang + l2
}

#[test]
fn planar_cylinder_wraps_are_exact() {
    let m = planar_model();
    let mut ws = Workspace::new(&m);
    let mut wp = Workspace::new(&m);
    let h = 1e-6;
    for name in ["ground_cyl", "knee_cyl", "sphere"] {
        let path = actuator_path(&m, name);
        let (mut wrapped, mut straight) = (0, 0);
        for pose in poses() {
            let q = pose.to_vec();
            let qd = vec![0.8, -0.5];
            ws.update_positions(&m, &q);
            let g = path_geometry(&m, &ws, path, &q);
            let pk = path_kinematics(&m, &ws, path, &q, &qd);
            if g.len() == 4 {
                wrapped += 1;
                // Closed form: with the wrap object's centre c and radius r.
                let (c, r) = if name == "knee_cyl" {
                    (
                        ws.point_position(
                            m.find_body("b1").expect("b1"),
                            &Vec3::new(0.3, 0.0, 0.0),
                        ),
                        0.02,
                    )
                } else {
                    (Vec3::new(0.1, 0.0, 0.0), 0.03)
                };
                let want = circle_wrap_length(g[0].0, g[3].0, c, r, g[1].0, g[2].0);
                // Tangent points on the circle and the closed form, to rounding: 1e-12 m.
                assert!((g[1].0 - c).norm() - r < 1e-12 && (g[2].0 - c).norm() - r < 1e-12);
                assert!(
                    (pk.length - want).abs() < 1e-12,
                    "{name} {q:?}: {} vs {want}",
                    pk.length
                );
            } else {
                assert_eq!(g.len(), 2, "{name}");
                straight += 1;
            }
            // -dL/dq and dL/dt by central differences (same wrap state on both sides).
            let mut len_at = |dq: [f64; 2]| -> Option<f64> {
                let qp = vec![q[0] + dq[0], q[1] + dq[1]];
                wp.update_positions(&m, &qp);
                (path_geometry(&m, &wp, path, &qp).len() == g.len())
                    .then(|| path_length(&m, &wp, path, &qp))
            };
            for k in 0..2 {
                let mut e = [0.0; 2];
                e[k] = h;
                let lp = len_at(e);
                e[k] = -h;
                let lm = len_at(e);
                if let (Some(lp), Some(lm)) = (lp, lm) {
                    let fd = -(lp - lm) / (2.0 * h);
                    // Truncation ~h^2 L''' ~ 1e-12, rounding ~1e-10: 1e-8 m.
                    assert!((pk.moment_arms[k] - fd).abs() < 1e-8, "{name} {q:?} q{k}");
                }
            }
            let lp = len_at([qd[0] * h, qd[1] * h]);
            let lm = len_at([-qd[0] * h, -qd[1] * h]);
            if let (Some(lp), Some(lm)) = (lp, lm) {
                assert!(
                    (pk.speed - (lp - lm) / (2.0 * h)).abs() < 1e-8,
                    "{name} {q:?}"
                );
            }
        }
        // The grid must exercise both states.
        assert!(
            wrapped > 5 && straight > 5,
            "{name}: {wrapped} wrapped, {straight} straight"
        );
    }
}

/// Lengths are continuous (Lipschitz with the largest possible moment arm) across the poses
/// where a path starts or stops touching its object.
#[test]
fn length_is_continuous_where_the_wrap_starts() {
    let m = planar_model();
    let mut ws = Workspace::new(&m);
    for name in ["ground_cyl", "knee_cyl", "sphere"] {
        let path = actuator_path(&m, name);
        let n = 20000;
        let dq = 2.0 / n as f64;
        let mut prev: Option<(f64, usize)> = None;
        let mut transitions = 0;
        for i in 0..=n {
            // Sweep q2 (the distal joint) at a q1 where both states occur.
            let q = vec![-0.3, -1.0 + dq * i as f64];
            ws.update_positions(&m, &q);
            let len = path_length(&m, &ws, path, &q);
            let k = path_geometry(&m, &ws, path, &q).len();
            if let Some((l0, k0)) = prev {
                // No point of these paths is farther than 0.5 m from a joint axis, so
                // |dL/dq| < 0.5 m: a step of dq moves the length by less than 0.5 dq.
                assert!(
                    (len - l0).abs() < 0.5 * dq,
                    "{name} at {q:?}: jump {}",
                    len - l0
                );
                if k != k0 {
                    transitions += 1;
                }
            }
            prev = Some((len, k));
        }
        assert!(
            transitions >= 1,
            "{name}: the sweep never starts or stops wrapping"
        );
    }
}
