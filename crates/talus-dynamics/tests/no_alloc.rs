//! The kernels allocate nothing once the workspace is made: a counting global allocator
//! (counting this thread's allocations only) around every stage, inverse dynamics, the mass
//! matrix, forward dynamics with couplers, Jacobians, point forces and the kinematics of a path
//! without wraps, on a model with Free, Ball, Custom and Pin joints and a coupler chain.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use talus_dynamics::{
    Workspace, forward_dynamics, generalized_forces_to_dq, inverse_dynamics, mass_matrix,
    path_kinematics_into, point_forces_to_generalized, point_jacobian_dq_into, point_jacobian_into,
};
use talus_model::{
    AxisSpec, CoordinateSpec, Function, JointSpec, JointType, Mat3, Model, ModelBuilder,
    MotionType, PathPointSpec, PathSpec, Transform, Vec3,
};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: every call is forwarded to the system allocator unchanged; the counter is a
// const-initialised thread local (no allocation to reach it).
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: as the caller's contract for `alloc`.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System.alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: as the caller's contract for `realloc`.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

fn model() -> Model {
    let mut mb = ModelBuilder::new("mixed");
    let inertia = Mat3::from_diagonal(&Vec3::new(0.05, 0.03, 0.04));
    for (b, m) in [
        ("pelvis", 10.0),
        ("thigh", 7.0),
        ("shank", 3.0),
        ("foot", 1.0),
    ] {
        mb.add_body(b, m, Vec3::new(0.01, -0.1, 0.02), inertia * m);
    }
    let r = |n: &str| CoordinateSpec::new(n, MotionType::Rotational);
    let t = |n: &str| CoordinateSpec::new(n, MotionType::Translational);
    let std = |name: &str, ty, parent: &str, child: &str, c| {
        JointSpec::standard(
            name,
            ty,
            parent,
            Transform::from_opensim([0.0, -0.3, 0.05], [0.1, 0.2, -0.1]),
            child,
            Transform::identity(),
            c,
        )
        .expect("joint")
    };
    mb.add_joint(std(
        "free",
        JointType::Free,
        "ground",
        "pelvis",
        vec![r("rx"), r("ry"), r("rz"), t("tx"), t("ty"), t("tz")],
    ));
    mb.add_joint(std(
        "hip",
        JointType::Ball,
        "pelvis",
        "thigh",
        vec![r("hx"), r("hy"), r("hz")],
    ));
    mb.add_joint(JointSpec {
        name: "knee".into(),
        joint_type: JointType::Custom,
        parent: "thigh".into(),
        child: "shank".into(),
        parent_from_f: Transform::from_opensim([0.0, -0.4, 0.0], [0.0; 3]),
        child_from_m: Transform::identity(),
        coordinates: vec![r("knee"), r("knee_add")],
        axes: [
            AxisSpec::driven(Vec3::z(), 0),
            AxisSpec::driven(Vec3::x(), 1),
            AxisSpec::zero(Vec3::y()),
            AxisSpec {
                axis: Vec3::x(),
                coordinate: Some(0),
                function: Function::Polynomial(vec![0.0, 0.01, -0.003]),
            },
            AxisSpec::zero(Vec3::y()),
            AxisSpec::zero(Vec3::z()),
        ],
    });
    mb.add_joint(std(
        "ankle",
        JointType::Pin,
        "shank",
        "foot",
        vec![r("ankle")],
    ));
    mb.add_coupler(
        "c1",
        "knee",
        "knee_add",
        Function::Polynomial(vec![0.0, 0.2]),
        true,
    );
    mb.add_coupler(
        "c2",
        "knee_add",
        "ankle",
        Function::Polynomial(vec![0.1, -0.5, 0.3]),
        true,
    );
    let pt = |b: &str, y: f64| PathPointSpec::Fixed {
        name: format!("{b}_pt"),
        body: b.into(),
        location: Vec3::new(0.03, y, 0.02),
    };
    let path = PathSpec {
        points: vec![pt("pelvis", 0.05), pt("thigh", -0.2), pt("foot", 0.01)],
        wraps: vec![],
    };
    mb.add_actuator("act", path, 100.0, [0.0, 1.0]);
    mb.add_marker("M", "foot", Vec3::new(0.1, 0.0, 0.03), false);
    mb.build().expect("model")
}

#[test]
fn kernels_allocate_nothing_after_the_workspace() {
    let m = model();
    let n = m.nq();
    let mut ws = Workspace::new(&m);
    let q: Vec<f64> = (0..n).map(|k| 0.3 * (k as f64 * 1.3).sin()).collect();
    let u: Vec<f64> = (0..n).map(|k| 0.7 * (k as f64 * 0.9).cos()).collect();
    let udot: Vec<f64> = (0..n).map(|k| (k as f64 * 0.4).sin()).collect();
    let tau = vec![1.0; n];
    let mut arms = vec![0.0; n];
    let mut g = vec![0.0; n];
    let mut j = nalgebra::Matrix3xX::zeros(n);
    let path = &m.actuators()[0].path;
    let marker = &m.markers()[0];
    let before = allocations();
    for _ in 0..3 {
        ws.update_positions(&m, &q);
        ws.update_velocities(&m, &u);
        ws.update_accelerations(&m, &udot);
        std::hint::black_box(ws.point_acceleration(marker.body, &marker.location));
        std::hint::black_box(inverse_dynamics(&m, &mut ws, &q, &u, &udot, &[])[0]);
        std::hint::black_box(mass_matrix(&m, &mut ws, &q)[(0, 0)]);
        let fd = forward_dynamics(&m, &mut ws, &q, &u, &tau, &[]).expect("SPD");
        std::hint::black_box(fd[0]);
        point_jacobian_into(&m, &ws, marker.body, &marker.location, &mut j);
        point_jacobian_dq_into(&m, &ws, marker.body, &marker.location, &mut j);
        let x = ws.point_position(marker.body, &marker.location);
        point_forces_to_generalized(&m, &mut ws, [(marker.body, x, Vec3::y())], &mut g);
        generalized_forces_to_dq(&m, &ws, &mut g);
        std::hint::black_box(path_kinematics_into(&m, &ws, path, &q, &u, &mut arms));
    }
    assert_eq!(allocations() - before, 0, "allocations in the kernels");
}
