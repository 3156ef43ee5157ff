//! Stage preconditions are checked: a kernel that reads a stage not yet computed panics and
//! names the call that is missing; recomputing a stage invalidates the later ones.

use talus_dynamics::{Workspace, path_kinematics, point_jacobian};
use talus_model::{
    BodyId, CoordinateSpec, JointSpec, JointType, Mat3, Model, ModelBuilder, MotionType,
    PathPointSpec, PathSpec, Transform, Vec3,
};

fn pendulum() -> Model {
    let mut mb = ModelBuilder::new("pendulum");
    mb.add_body(
        "rod",
        1.0,
        Vec3::new(0.0, -0.5, 0.0),
        Mat3::identity() * 0.01,
    );
    mb.add_joint(
        JointSpec::standard(
            "pin",
            JointType::Pin,
            "ground",
            Transform::identity(),
            "rod",
            Transform::identity(),
            vec![CoordinateSpec::new("th", MotionType::Rotational)],
        )
        .expect("pin"),
    );
    let pt = |b: &str, y: f64| PathPointSpec::Fixed {
        name: format!("{b}_pt"),
        body: b.into(),
        location: Vec3::new(0.1, y, 0.0),
    };
    mb.add_actuator(
        "act",
        PathSpec {
            points: vec![pt("ground", 0.0), pt("rod", -0.4)],
            wraps: vec![],
        },
        1.0,
        [0.0, 1.0],
    );
    mb.build().expect("model")
}

const ROD: BodyId = BodyId(1);

#[test]
#[should_panic(expected = "Workspace::point_position needs Workspace::update_positions first")]
fn positions_before_update_positions() {
    let m = pendulum();
    let ws = Workspace::new(&m);
    ws.point_position(ROD, &Vec3::zeros());
}

#[test]
#[should_panic(expected = "Workspace::update_velocities needs Workspace::update_positions")]
fn velocities_before_positions() {
    let m = pendulum();
    let mut ws = Workspace::new(&m);
    ws.update_velocities(&m, &[1.0]);
}

#[test]
#[should_panic(expected = "Workspace::point_velocity needs Workspace::update_velocities first")]
fn velocities_are_invalidated_by_new_positions() {
    let m = pendulum();
    let mut ws = Workspace::new(&m);
    ws.update_positions(&m, &[0.1]);
    ws.update_velocities(&m, &[1.0]);
    assert!(ws.point_velocity(ROD, &Vec3::new(0.0, -0.5, 0.0)).norm() > 0.0);
    ws.update_positions(&m, &[0.2]);
    ws.point_velocity(ROD, &Vec3::zeros());
}

#[test]
#[should_panic(expected = "Workspace::point_acceleration needs Workspace::update_accelerations")]
fn accelerations_before_update_accelerations() {
    let m = pendulum();
    let mut ws = Workspace::new(&m);
    ws.update_positions(&m, &[0.1]);
    ws.update_velocities(&m, &[1.0]);
    ws.point_acceleration(ROD, &Vec3::zeros());
}

#[test]
#[should_panic(expected = "point_jacobian_into needs Workspace::update_positions first")]
fn jacobian_before_positions() {
    let m = pendulum();
    let ws = Workspace::new(&m);
    point_jacobian(&m, &ws, ROD, &Vec3::zeros());
}

#[test]
#[should_panic(expected = "path_kinematics_into needs Workspace::update_positions first")]
fn path_before_positions() {
    let m = pendulum();
    let ws = Workspace::new(&m);
    path_kinematics(&m, &ws, &m.actuators()[0].path, &[0.0], &[0.0]);
}

#[test]
#[should_panic(expected = "workspace was made for another model")]
fn workspace_of_another_model() {
    let m = pendulum();
    let mut other = ModelBuilder::new("empty");
    other.add_body("b", 1.0, Vec3::zeros(), Mat3::identity());
    other.add_joint(
        JointSpec::standard(
            "w",
            JointType::Weld,
            "ground",
            Transform::identity(),
            "b",
            Transform::identity(),
            vec![],
        )
        .expect("weld"),
    );
    let other = other.build().expect("model");
    let mut ws = Workspace::new(&other);
    ws.update_positions(&m, &[0.0]);
}
