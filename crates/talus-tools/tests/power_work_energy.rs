//! Joint power against the work-energy theorem: on a frictionless double pendulum under
//! gravity with no other load, the time integral of the total joint power `sum_k tau_k qd_k`
//! equals the change of kinetic plus potential energy. The moments and speeds are those of the
//! inverse-dynamics tool on a prescribed motion (its output's `generalized_forces` and
//! `trajectory`); the energies are computed independently from the mass matrix (CRBA) and the
//! bodies' mass centres.

use talus_dynamics::{Workspace, mass_matrix};
use talus_model::{
    CoordinateSpec, JointSpec, JointType, Mat3, Model, ModelBuilder, MotionType, Transform, Vec3,
};
use talus_tools::id::{IdInput, IdSettings};
use talus_tools::power::{PowerInput, PowerSettings};
use talus_trial::{Loads, Series, Table};

/// Two 1 m links on pin joints (about z), hanging along -y from the ground origin.
fn double_pendulum() -> Model {
    let mut mb = ModelBuilder::new("double_pendulum");
    mb.add_body(
        "upper",
        2.0,
        Vec3::new(0.0, -0.5, 0.0),
        Mat3::from_diagonal(&Vec3::new(0.17, 0.01, 0.17)),
    );
    mb.add_body(
        "lower",
        1.5,
        Vec3::new(0.0, -0.4, 0.0),
        Mat3::from_diagonal(&Vec3::new(0.12, 0.008, 0.12)),
    );
    for (j, parent, child, at) in [
        ("shoulder", "ground", "upper", Vec3::zeros()),
        ("elbow", "upper", "lower", Vec3::new(0.0, -1.0, 0.0)),
    ] {
        mb.add_joint(
            JointSpec::standard(
                j,
                JointType::Pin,
                parent,
                Transform {
                    p: at,
                    ..Transform::identity()
                },
                child,
                Transform::identity(),
                vec![CoordinateSpec::new(
                    format!("{j}_angle"),
                    MotionType::Rotational,
                )],
            )
            .expect("joint"),
        );
    }
    mb.build().expect("model")
}

/// Kinetic plus potential energy (J) at (q, qd).
fn energy(model: &Model, ws: &mut Workspace, q: &[f64], qd: &[f64]) -> f64 {
    let m = mass_matrix(model, ws, q).clone();
    let v = nalgebra::DVector::from_column_slice(qd);
    let kinetic = 0.5 * v.dot(&(&m * &v));
    ws.update_positions(model, q);
    let potential: f64 = model
        .bodies()
        .iter()
        .enumerate()
        .skip(1)
        .map(|(b, body)| {
            let x = ws.point_position(talus_model::BodyId(b as u32), &body.com);
            -body.mass * model.gravity.dot(&x)
        })
        .sum();
    kinetic + potential
}

#[test]
fn integral_of_joint_power_is_the_change_of_energy() {
    let model = double_pendulum();
    // 1 s at 1 kHz of a smooth swing of both joints (rad).
    let rate = 1000.0;
    let mut coords = Table::new(vec!["shoulder_angle".into(), "elbow_angle".into()]);
    coords.meta.in_degrees = Some(false);
    for i in 0..=1000 {
        let t = i as f64 / rate;
        let w = 2.0 * std::f64::consts::PI;
        coords
            .push_row(
                t,
                &[
                    0.3 + 0.8 * (0.7 * w * t).sin(),
                    0.5 * (1.1 * w * t).cos() - 0.2,
                ],
            )
            .expect("row");
    }
    let loads = Loads::none();
    let id = talus_tools::id::run(
        &model,
        &IdInput {
            coordinates: &coords,
            loads: &loads,
        },
        &IdSettings::default(),
    )
    .expect("inverse dynamics");
    let p = talus_tools::power::run(
        &model,
        &PowerInput {
            moments: &id.generalized_forces,
            trajectory: &id.trajectory,
        },
        &PowerSettings::default(),
    )
    .expect("power");
    assert_eq!(
        p.power.labels,
        ["shoulder_angle_power", "elbow_angle_power"]
    );
    assert!(p.diagnostics.warnings.is_empty(), "every column matched");
    // Each column is tau * qd of its coordinate.
    let qd = id.trajectory.series(Series::Qd).expect("qd");
    for f in [0, 400, 1000] {
        for k in 0..2 {
            // Exact: the same product of the same two numbers.
            assert_eq!(
                p.power.row(f)[k],
                id.generalized_forces.row(f)[k] * qd[2 * f + k]
            );
        }
    }
    // Composite Simpson over frames a..=b (an even number of 1 ms intervals), away from the
    // ends where the quintic spline's end conditions bend its high derivatives.
    let (a, b) = (20, 980);
    let h = 1.0 / rate;
    let total = |f: usize| p.power.row(f).iter().sum::<f64>();
    let mut work = total(a) + total(b);
    for f in a + 1..b {
        work += if (f - a) % 2 == 1 { 4.0 } else { 2.0 } * total(f);
    }
    work *= h / 3.0;
    let mut ws = Workspace::new(&model);
    let e = |f: usize, ws: &mut Workspace| {
        energy(
            &model,
            ws,
            id.trajectory.q(f),
            id.trajectory.at(Series::Qd, f).expect("qd"),
        )
    };
    let de = e(b, &mut ws) - e(a, &mut ws);
    let peak = (a..=b).map(|f| total(f).abs()).fold(0.0, f64::max);
    eprintln!(
        "work {work:.9} J, energy change {de:.9} J, difference {:.2e} J (peak power {peak:.2} W)",
        work - de
    );
    // The check can fail: the motion exchanges several joules and the power is far from 0.
    assert!(de.abs() > 1.0 && peak > 10.0, "a motion that does work");
    // 1e-6 J: Simpson's error at h = 1 ms on a motion of <= 1.1 Hz is ~ T h^4 |P''''| / 180
    // ~ 1e-10 J; the rest is rounding. A wrong sign, a missing coordinate or a moment of the
    // wrong frame would be off by a joule or more.
    assert!(
        (work - de).abs() < 1e-6,
        "work {work} vs energy change {de}"
    );
}

#[test]
fn power_needs_matching_frames_and_speeds() {
    let model = double_pendulum();
    let traj = talus_trial::Trajectory::new(
        vec!["shoulder_angle".into(), "elbow_angle".into()],
        vec![talus_trial::CoordinateUnit::Radian; 2],
        vec![0.0, 0.01],
        vec![0.0; 4],
    )
    .expect("trajectory");
    let mut moments = Table::new(vec!["shoulder_angle_moment".into(), "other".into()]);
    moments.push_row(0.0, &[1.0, 2.0]).expect("row");
    moments.push_row(0.01, &[1.0, 2.0]).expect("row");
    let input = PowerInput {
        moments: &moments,
        trajectory: &traj,
    };
    let e = talus_tools::power::run(&model, &input, &PowerSettings::default()).unwrap_err();
    assert_eq!(
        e,
        talus_tools::ToolError::TrajectoryMissingSeries {
            series: "speeds (qd)"
        }
    );
    let traj = traj
        .with(Series::Qd, vec![2.0, 3.0, 4.0, 5.0])
        .expect("speeds");
    let input = PowerInput {
        moments: &moments,
        trajectory: &traj,
    };
    let out = talus_tools::power::run(&model, &input, &PowerSettings::default()).expect("power");
    assert_eq!(out.power.labels, ["shoulder_angle_power"]);
    // Exact products of small integers.
    assert_eq!(out.power.data, [2.0, 4.0]);
    assert_eq!(
        out.diagnostics.warnings[0].subject.as_deref(),
        Some("other")
    );
    moments.time[1] = 0.02;
    let input = PowerInput {
        moments: &moments,
        trajectory: &traj,
    };
    let e = talus_tools::power::run(&model, &input, &PowerSettings::default()).unwrap_err();
    assert!(
        matches!(e, talus_tools::ToolError::TimeMismatch { frame: 1, .. }),
        "{e}"
    );
}
