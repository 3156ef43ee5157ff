//! No tool returns a number that is not finite. Each test feeds a tool, through its public
//! API, inputs that pass every check of the trial types and of the tool (finite numbers,
//! rotations within 10 turns) but overflow the computation, and checks that the tool returns
//! `ToolError::NonFinite` naming the quantity, the column and the time, not a result with an
//! infinity or a NaN in it. The same inputs at ordinary sizes give finite results (so each
//! test shows the error comes from the size, not from the setup).
//!
//! The model: a slider along x with a ligament from the ground origin to the slider body
//! whose force-length curve is `(L/L0)^4` (a polynomial, as OpenSim's PolynomialFunction):
//! at a translation of 1e100 m the tension is 1e400 N, beyond f64.

use talus_model::{
    CoordinateSpec, Function, JointSpec, JointType, LigamentLaw, Mat3, Model, ModelBuilder,
    MotionType, PathPointSpec, PathSpec, Transform, Vec3,
};
use talus_tools::ToolError;
use talus_tools::analyze::{AnalyzeInput, AnalyzeSettings};
use talus_tools::id::{IdInput, IdSettings};
use talus_tools::ik::{IkInput, IkSettings};
use talus_tools::ligament_forces::{LigamentForcesInput, LigamentForcesSettings};
use talus_tools::power::{PowerInput, PowerSettings};
use talus_tools::scale::{PlacerSettings, ScaleInput, ScaleSettings};
use talus_trial::{CoordinateUnit, Loads, Markers, Series, Table, Trajectory};

fn slider() -> Model {
    let mut mb = ModelBuilder::new("slider");
    mb.add_body(
        "cart",
        1.0,
        Vec3::zeros(),
        Mat3::from_diagonal(&Vec3::new(0.01, 0.01, 0.01)),
    );
    mb.add_joint(
        JointSpec::standard(
            "slide",
            JointType::Slider,
            "ground",
            Transform::identity(),
            "cart",
            Transform::identity(),
            vec![CoordinateSpec {
                default_value: 0.5,
                ..CoordinateSpec::new("x", MotionType::Translational)
            }],
        )
        .expect("joint"),
    );
    mb.add_ligament(
        "spring",
        PathSpec {
            points: vec![
                PathPointSpec::Fixed {
                    name: "o".into(),
                    body: "ground".into(),
                    location: Vec3::new(0.0, 0.0, 0.0),
                },
                PathPointSpec::Fixed {
                    name: "i".into(),
                    body: "cart".into(),
                    location: Vec3::new(0.0, 0.0, 0.0),
                },
            ],
            wraps: vec![],
        },
        0.4,
        LigamentLaw::Curve {
            pcsa_force: 100.0,
            curve: Function::Polynomial(vec![1.0, 0.0, 0.0, 0.0, 0.0]),
        },
    );
    mb.add_marker("M1", "cart", Vec3::new(0.1, 0.0, 0.0), false);
    mb.add_marker("M2", "cart", Vec3::new(-0.1, 0.0, 0.0), false);
    mb.build().expect("model")
}

const TIMES: [f64; 6] = [0.0, 0.01, 0.02, 0.03, 0.04, 0.05];

/// The slider's coordinate table: `x` at every row, `big` at row 3.
fn motion(x: f64, big: f64) -> Table {
    let mut t = Table::new(vec!["x".into()]);
    for (r, &time) in TIMES.iter().enumerate() {
        t.push_row(time, &[if r == 3 { big } else { x }])
            .expect("row");
    }
    t
}

fn assert_non_finite(e: &ToolError, quantity: &str, column: &str) {
    match e {
        ToolError::NonFinite {
            quantity: q,
            column: c,
            value,
            time,
            ..
        } => {
            assert_eq!((q.as_str(), c.as_str()), (quantity, column), "{e}");
            assert!(!value.is_finite() && time.is_finite(), "{e}");
            let text = e.to_string();
            assert!(
                text.contains(quantity) && text.contains(&format!("'{column}'")),
                "{text}"
            );
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }
}

#[test]
fn analyze_refuses_an_infinite_tension() {
    let model = slider();
    let run = |t: &Table| {
        talus_tools::analyze::run(
            &model,
            &AnalyzeInput { coordinates: t },
            &AnalyzeSettings::default(),
        )
    };
    let ok = run(&motion(0.5, 0.6)).expect("ordinary motion");
    assert!(ok.tension.data.iter().all(|v| v.is_finite()));
    let e = run(&motion(0.5, 1e100)).expect_err("1e100 m stretches the spring to 1e400 N");
    // (The quintic spline through the spike rings at 1e99 m over every row, so the first
    // frame already overflows.)
    assert_non_finite(&e, "path tension", "spring");
    eprintln!("{e}");
}

#[test]
fn inverse_dynamics_refuses_an_infinite_generalized_force() {
    let model = slider();
    let run = |t: &Table| {
        talus_tools::id::run(
            &model,
            &IdInput {
                coordinates: t,
                loads: &Loads::none(),
            },
            &IdSettings::default(),
        )
    };
    run(&motion(0.5, 0.6)).expect("ordinary motion");
    let e = run(&motion(1e100, 1e100)).expect_err("the ligament's share is 1e400 N");
    assert_non_finite(&e, "ID generalized forces", "x_force");
}

#[test]
fn ligament_forces_refuse_an_infinite_tension() {
    let model = slider();
    let run = |x: f64| {
        let traj = Trajectory::new(
            vec!["x".into()],
            vec![CoordinateUnit::Metre],
            TIMES.to_vec(),
            vec![x; TIMES.len()],
        )
        .expect("trajectory");
        talus_tools::ligament_forces::run(
            &model,
            &LigamentForcesInput { trajectory: &traj },
            &LigamentForcesSettings::default(),
        )
    };
    run(0.6).expect("ordinary pose");
    let e = run(1e100).expect_err("1e400 N");
    assert_non_finite(&e, "ligament tension", "spring");
}

#[test]
fn power_refuses_an_infinite_product() {
    let model = slider();
    let run = |tau: f64, qd: f64| {
        let traj = Trajectory::new(
            vec!["x".into()],
            vec![CoordinateUnit::Metre],
            TIMES.to_vec(),
            vec![0.5; TIMES.len()],
        )
        .and_then(|t| {
            t.with(Series::Qd, vec![qd; TIMES.len()])
                .map_err(Into::into)
        })
        .expect("trajectory");
        let mut moments = Table::new(vec!["x_force".into()]);
        for &t in &TIMES {
            moments.push_row(t, &[tau]).expect("row");
        }
        talus_tools::power::run(
            &model,
            &PowerInput {
                moments: &moments,
                trajectory: &traj,
            },
            &PowerSettings::default(),
        )
    };
    run(1e3, 2.0).expect("ordinary power");
    let e = run(1e200, 1e200).expect_err("1e400 W");
    assert_non_finite(&e, "joint power", "x_power");
}

/// Markers M1, M2 at x = a and x = b in every frame.
fn two_markers(a: f64, b: f64) -> Markers {
    let positions = TIMES
        .iter()
        .flat_map(|_| [[a, 0.0, 0.0], [b, 0.0, 0.0]])
        .collect();
    Markers::new(vec!["M1".into(), "M2".into()], TIMES.to_vec(), positions).expect("markers")
}

#[test]
fn inverse_kinematics_refuses_an_infinite_objective() {
    let model = slider();
    let run = |m: &Markers| {
        talus_tools::ik::run(
            &model,
            &IkInput {
                markers: m,
                coordinates: None,
            },
            &IkSettings::default(),
        )
    };
    let ok = run(&two_markers(0.6, 0.4)).expect("ordinary markers");
    assert!(
        (ok.q(0)[0] - 0.5).abs() < 1e-6,
        "the slider is found at 0.5 m"
    );
    // 2e300 m apart: no pose brings both nearer than 1e300 m, the squared error overflows.
    let e = run(&two_markers(1e300, -1e300)).expect_err("infinite objective");
    assert_non_finite(&e, "IK marker errors", "objective");
    eprintln!("{e}");
}

#[test]
fn scale_refuses_a_non_finite_static_pose() {
    let model = slider();
    let settings = ScaleSettings {
        placer: Some(PlacerSettings {
            marker_tasks: vec![("M1".into(), 1.0), ("M2".into(), 1.0)],
            ..PlacerSettings::default()
        }),
        ..ScaleSettings::default()
    };
    let run = |m: &Markers| {
        talus_tools::scale::run(
            &model,
            &ScaleInput {
                static_trial: None,
                placer_trial: Some(m),
            },
            &settings,
        )
    };
    run(&two_markers(0.6, 0.4)).expect("ordinary static trial");
    let e = run(&two_markers(1e300, -1e300)).expect_err("no finite static pose");
    let ToolError::NonFinite { quantity, .. } = &e else {
        panic!("expected NonFinite, got {e:?}");
    };
    assert!(quantity.starts_with("static pose"), "{e}");
    eprintln!("{e}");
}
