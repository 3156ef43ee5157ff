//! Scaling rules on a hand-built model: ligament strain in the default pose is invariant
//! under any scale factors (thesis eq. 3.5), and bad inputs are clear errors.

use talus_dynamics::{Workspace, path_length};
use talus_model::{
    CoordinateSpec, JointSpec, JointType, LigamentLaw, Mat3, Model, ModelBuilder, MotionType,
    PathPointSpec, PathSpec, Transform, Vec3,
};
use talus_tools::scale::{
    BodyScale, MarkerPair, Measurement, ScaleFactors, ScalerSettings, ScalingStep,
    compute_scale_factors, default_pose, scale_model,
};
use talus_trial::Markers;

fn fixed(n: &str, b: &str, l: [f64; 3]) -> PathPointSpec {
    PathPointSpec::Fixed {
        name: n.into(),
        body: b.into(),
        location: Vec3::from(l),
    }
}

/// Three bodies in a chain, ligaments crossing each joint, markers on each body.
fn model() -> Model {
    let mut mb = ModelBuilder::new("chain");
    for (b, m) in [("a", 2.0), ("b", 1.5), ("c", 0.7)] {
        mb.add_body(
            b,
            m,
            Vec3::new(0.01, -0.1, 0.02),
            Mat3::from_diagonal(&Vec3::new(0.02, 0.005, 0.018)),
        );
    }
    let c = |n: &str| CoordinateSpec {
        default_value: 0.3,
        ..CoordinateSpec::new(n, MotionType::Rotational)
    };
    let t = |y: f64| Transform::new(Mat3::identity(), Vec3::new(0.01, y, -0.02));
    for (j, p, ch) in [("ja", "ground", "a"), ("jb", "a", "b"), ("jc", "b", "c")] {
        mb.add_joint(
            JointSpec::standard(
                j,
                JointType::Gimbal,
                p,
                t(-0.3),
                ch,
                t(0.05),
                vec![
                    c(&format!("{j}x")),
                    c(&format!("{j}y")),
                    c(&format!("{j}z")),
                ],
            )
            .unwrap(),
        );
    }
    let law = LigamentLaw::Blankevoort {
        linear_stiffness: 1000.0,
        transition_strain: 0.06,
    };
    for (k, (p, ch)) in [("ground", "a"), ("a", "b"), ("b", "c")].iter().enumerate() {
        mb.add_ligament(
            format!("lig{k}"),
            PathSpec {
                points: vec![
                    fixed("o", p, [0.03, -0.25, 0.04]),
                    fixed("m", ch, [0.05, 0.0, 0.01]),
                    fixed("i", ch, [-0.02, -0.08, 0.03]),
                ],
                wraps: vec![],
            },
            0.3,
            law.clone(),
        );
    }
    mb.add_marker("A1", "a", Vec3::new(0.0, 0.0, 0.05), false);
    mb.add_marker("A2", "a", Vec3::new(0.0, -0.3, 0.05), false);
    mb.add_marker("B1", "b", Vec3::new(0.0, -0.2, 0.0), false);
    mb.add_marker("B2", "b", Vec3::new(0.0, -0.2, 0.0), false); // coincides with B1
    mb.build().unwrap()
}

fn strains(m: &Model) -> Vec<f64> {
    let q = default_pose(m);
    let mut ws = Workspace::new(m);
    ws.update_positions(m, &q);
    m.ligaments()
        .iter()
        .map(|l| path_length(m, &ws, &l.path, &q) / l.resting_length - 1.0)
        .collect()
}

#[test]
fn ligament_strain_in_default_pose_is_invariant_under_scaling() {
    let m = model();
    let before = strains(&m);
    // Arbitrary, unequal factors per body and axis (deterministic pseudo-random).
    let mut f = ScaleFactors::unity(&m);
    let mut x = 0.37f64;
    for v in f.factors.iter_mut().skip(1) {
        for k in 0..3 {
            x = (x * 97.13 + 0.29).fract();
            v[k] = 0.6 + 1.2 * x;
        }
    }
    let (scaled, _) = scale_model(&m, &f, false, 80.0).unwrap();
    let after = strains(&scaled);
    for (a, b) in before.iter().zip(&after) {
        // 1e-12 (issue 5): L0 is scaled by exactly L_scaled / L_generic
        assert!((a - b).abs() < 1e-12, "strain {a} -> {b}");
    }
    // and the geometry really changed
    assert!((scaled.ligaments()[1].resting_length - m.ligaments()[1].resting_length).abs() > 1e-3);
    // total mass is the subject's (relative 1e-12: one division and a sum)
    assert!((scaled.total_mass() - 80.0).abs() < 1e-12 * 80.0);
}

fn trc(names: &[&str], frames: &[Vec<[f64; 3]>]) -> Markers {
    Markers::new(
        names.iter().map(|s| s.to_string()).collect(),
        (0..frames.len()).map(|i| i as f64 * 0.01).collect(),
        frames.iter().flatten().copied().collect(),
    )
    .expect("markers")
}

fn settings(pair: (&str, &str), range: (f64, f64)) -> ScalerSettings {
    ScalerSettings {
        scaling_order: vec![ScalingStep::Measurements],
        measurements: vec![Measurement {
            name: "thigh".into(),
            apply: true,
            pairs: vec![MarkerPair {
                first: pair.0.into(),
                second: pair.1.into(),
            }],
            bodies: vec![BodyScale {
                body: "a".into(),
                axes: [true, false, true],
            }],
            line: 12,
        }],
        manual_scales: vec![],
        time_range: range,
        preserve_mass_distribution: true,
    }
}

#[test]
fn measurement_factor_is_mean_experimental_over_model_distance() {
    let m = model();
    // model distance A1-A2 is 0.3 m (same body); experimental 0.33 and 0.36 m
    let t = trc(
        &["A1", "A2"],
        &[
            vec![[0.0, 0.0, 0.0], [0.0, 0.33, 0.0]],
            vec![[0.0, 0.0, 0.0], [0.0, 0.36, 0.0]],
        ],
    );
    let r = compute_scale_factors(&m, Some(&t), &settings(("A1", "A2"), (0.0, 0.01))).unwrap();
    let a = r.factors.get("a").unwrap();
    // 1e-12: a mean of two ratios
    assert!(
        (a.x - 1.15).abs() < 1e-12 && (a.z - 1.15).abs() < 1e-12,
        "{a:?}"
    );
    assert_eq!(a.y, 1.0, "Y is not among the measurement's axes");
    assert_eq!(r.frames, Some((0, 1)));
}

#[test]
fn bad_inputs_are_errors_naming_the_element() {
    let m = model();
    let t = trc(
        &["A1", "A2", "B1", "B2"],
        &[vec![
            [0.0; 3],
            [0.0, 0.3, 0.0],
            [0.1, 0.0, 0.0],
            [0.1, 0.1, 0.0],
        ]],
    );
    let msg = |e: talus_tools::ToolError| e.to_string();
    let e = compute_scale_factors(&m, Some(&t), &settings(("A1", "Nope"), (0.0, 0.0))).unwrap_err();
    assert!(
        msg(e.clone()).contains("Measurement 'thigh' (line 12), marker pair 1")
            && msg(e).contains("'Nope' is not in the model")
    );
    let e = compute_scale_factors(&m, Some(&t), &settings(("A1", "A2"), (0.5, 0.2))).unwrap_err();
    assert!(msg(e).contains("time_range 0.5 .. 0.2"));
    let e = compute_scale_factors(&m, Some(&t), &settings(("A1", "A2"), (3.0, 4.0))).unwrap_err();
    assert!(msg(e).contains("selects no frame"));
    let e = compute_scale_factors(&m, Some(&t), &settings(("B1", "B2"), (0.0, 0.0))).unwrap_err();
    assert!(
        msg(e.clone()).contains("marker pair 1 (B1 B2)") && msg(e).contains("zero model distance")
    );
    let e = compute_scale_factors(&m, None, &settings(("A1", "A2"), (0.0, 0.0))).unwrap_err();
    assert!(msg(e).contains("no marker_file"));
}

/// The thesis' uniform foot option on the KU Leuven multi-segment foot
/// (DetailedFootModel_MTparam.osim): static markers made by forward kinematics of a copy whose
/// foot segments are scaled by a known factor (and the rest of the body by others) give that
/// factor back, on every foot segment and axis, and on nothing else.
#[test]
fn uniform_foot_factor_recovered_on_kul_foot() {
    let test = "uniform_foot_factor_recovered_on_kul_foot";
    let Some(path) =
        talus_testkit::shared_or_skip(test, "data/kul_foot/DetailedFootModel_MTparam.osim")
    else {
        return;
    };
    let generic = talus_osim::load_model(&path).expect("KUL foot model").model;
    let (k_r, k_l) = (1.083, 0.947);
    let mut truth = ScaleFactors::unity(&generic);
    for (i, name) in truth.names.clone().iter().enumerate() {
        let f = if ["calcn", "midfoot", "forefoot", "toes"]
            .iter()
            .any(|b| name == &format!("{b}_r"))
        {
            Vec3::repeat(k_r)
        } else if ["calcn", "midfoot", "forefoot", "toes"]
            .iter()
            .any(|b| name == &format!("{b}_l"))
        {
            Vec3::repeat(k_l)
        } else if name == "ground" {
            Vec3::repeat(1.0)
        } else {
            // other segments scaled too (non-uniformly): they must not leak into the foot factor
            Vec3::new(1.12, 0.91, 1.05)
        };
        truth.factors[i] = f;
    }
    let (subject, _) = scale_model(&generic, &truth, true, -1.0).expect("scaled copy");
    // Synthetic static trial: the subject's markers in its default pose, three frames.
    let q = default_pose(&subject);
    let mut ws = Workspace::new(&subject);
    ws.update_positions(&subject, &q);
    let names: Vec<&str> = subject.markers().iter().map(|m| m.name.as_str()).collect();
    let frame: Vec<[f64; 3]> = subject
        .markers()
        .iter()
        .map(|m| ws.point_position(m.body, &m.location).into())
        .collect();
    let static_trial = trc(&names, &[frame.clone(), frame.clone(), frame]);
    let settings = ScalerSettings {
        scaling_order: vec![ScalingStep::Measurements],
        measurements: vec![
            talus_tools::scale::kul_foot_measurement('r'),
            talus_tools::scale::kul_foot_measurement('l'),
        ],
        manual_scales: Vec::new(),
        time_range: (0.0, 0.02),
        preserve_mass_distribution: false,
    };
    let rep = compute_scale_factors(&generic, Some(&static_trial), &settings).expect("factors");
    assert_eq!(rep.measurements.len(), 2, "both feet measured");
    for (m, k) in rep.measurements.iter().zip([k_r, k_l]) {
        assert_eq!(
            m.pairs.len(),
            6,
            "four calcaneus-toes and two metatarsal pairs"
        );
        // 1e-12 relative: every pair distance is k times the generic one exactly in the
        // default pose (the whole calcn..toes chain and its joint frames scale by k);
        // rounding of the kinematics only
        assert!(
            (m.factor - k).abs() <= 1e-12 * k,
            "{}: {} vs {k}",
            m.name,
            m.factor
        );
    }
    for (name, f) in rep.factors.names.iter().zip(&rep.factors.factors) {
        let side = name.rsplit('_').next().unwrap_or("");
        let foot = ["calcn_", "midfoot_", "forefoot_", "toes_"]
            .iter()
            .any(|b| name.starts_with(b));
        let want = match (foot, side) {
            (true, "r") => k_r,
            (true, "l") => k_l,
            _ => 1.0,
        };
        for a in 0..3 {
            // 1e-12 relative (as above); non-foot bodies untouched (exactly 1)
            assert!(
                (f[a] - want).abs() <= 1e-12 * want,
                "{name} axis {a}: {} vs {want}",
                f[a]
            );
        }
    }
}
