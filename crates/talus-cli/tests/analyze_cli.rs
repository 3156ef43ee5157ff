//! `talus analyze` writes its files row by row as the frames are computed; checked here against
//! the library's in-memory tables (`talus_tools::analyze::run`, rendered by
//! `talus_io::sto_to_string`), byte for byte, on a model made for the one case the shared
//! trials do not have: a coordinate whose moment arms are all zero for the first frames and
//! not afterwards (its file is started at its first non-zero moment arm, with the zero rows
//! before it), beside a coordinate that no path crosses (no file).

mod common;

use common::{talus, temp_dir};
use talus_model::{
    CoordinateSpec, CubicSpline, Function, JointSpec, JointType, LigamentLaw, Mat3, Model,
    ModelBuilder, MotionType, PathPointSpec, PathSpec, SplineKind, Transform, Vec3,
};
use talus_tools::analyze::{AnalyzeInput, AnalyzeSettings};

/// Two rods on pins from ground, `th` and `phi`; one ligament from ground to ground through a
/// point on the first rod that is active for `th` in [0.5, 2] only (so its moment arm about
/// `th` is exactly 0 while `th < 0.5`, its points all on ground then), nothing about `phi`.
fn model() -> Model {
    let mut mb = ModelBuilder::new("switching");
    for (body, joint, coord) in [("rod", "pin_th", "th"), ("arm", "pin_phi", "phi")] {
        mb.add_body(body, 1.0, Vec3::new(0.2, 0.0, 0.0), Mat3::identity() * 0.01);
        mb.add_joint(
            JointSpec::standard(
                joint,
                JointType::Pin,
                "ground",
                Transform::identity(),
                body,
                Transform::identity(),
                vec![CoordinateSpec::new(coord, MotionType::Rotational)],
            )
            .expect("pin"),
        );
    }
    let fixed = |n: &str, x: f64, y: f64| PathPointSpec::Fixed {
        name: n.into(),
        body: "ground".into(),
        location: Vec3::new(x, y, 0.0),
    };
    let path = PathSpec {
        points: vec![
            fixed("origin", -0.2, 0.1),
            PathPointSpec::Conditional {
                name: "via".into(),
                body: "rod".into(),
                location: Vec3::new(0.3, 0.0, 0.0),
                coordinate: "th".into(),
                range: [0.5, 2.0],
            },
            fixed("insertion", 0.2, 0.4),
        ],
        wraps: vec![],
    };
    let curve = Function::Spline(
        CubicSpline::new(
            SplineKind::Simm,
            vec![-5.0, 1.0, 1.1, 1.2, 5.0],
            vec![0.0, 0.0, 0.3, 1.0, 40.0],
        )
        .expect("curve"),
    );
    mb.add_ligament(
        "lig",
        path,
        0.5,
        LigamentLaw::Curve {
            pcsa_force: 100.0,
            curve,
        },
    );
    mb.build().expect("model")
}

#[test]
fn streamed_files_equal_the_in_memory_tables_with_a_late_moment_arm() {
    let d = temp_dir("analyze_cli", "late_arm");
    let model_path = d.join("switching.osim");
    talus_osim::write_osim(&model(), &model_path).expect("model written");
    // th from 0 to 1 rad over 1 s (crossing 0.5 half way), phi a slow sine; radians.
    let mut motion = talus_io::Table::new(vec!["th".into(), "phi".into()]);
    motion.meta.name = "motion".into();
    motion.meta.in_degrees = Some(false);
    for i in 0..=100 {
        let t = i as f64 * 0.01;
        motion.push_row(t, &[t, 0.3 * t.sin()]).expect("row");
    }
    let motion_path = d.join("motion.mot");
    talus_io::write_sto(&motion_path, &motion).expect("motion written");
    let out_dir = d.join("out");
    let (code, _, err) = talus(&[
        "analyze",
        "--model",
        model_path.to_str().expect("UTF-8"),
        "--coordinates",
        motion_path.to_str().expect("UTF-8"),
        "--out",
        out_dir.to_str().expect("UTF-8"),
    ]);
    assert_eq!(code, 0, "{err}");
    // The library on the same files.
    let model = talus_osim::load_model(&model_path).expect("model").model;
    let table = talus_io::read_sto(&motion_path).expect("motion");
    let out = talus_tools::analyze::run(
        &model,
        &AnalyzeInput {
            coordinates: &table,
        },
        &AnalyzeSettings::default(),
    )
    .expect("analysis");
    // The case: th's moment arm 0 at the first frame, not at the last; phi's always 0.
    let arms = |c: &str| {
        &out.moment_arms
            .iter()
            .find(|(n, _)| n == c)
            .expect("coordinate")
            .1
    };
    let th = arms("th");
    assert_eq!(th.row(0)[0], 0.0);
    assert_ne!(th.row(th.nrows() - 1)[0], 0.0);
    assert!(arms("phi").data.iter().all(|v| *v == 0.0));
    let mut want: Vec<String> = out
        .tables()
        .iter()
        .map(|(suffix, _)| format!("motion_{suffix}.sto"))
        .collect();
    want.sort();
    let mut got: Vec<String> = std::fs::read_dir(&out_dir)
        .expect("output folder")
        .map(|e| e.expect("entry").file_name().into_string().expect("UTF-8"))
        .collect();
    got.sort();
    assert_eq!(got, want, "no temporary file left, no file for phi");
    assert!(got.contains(&"motion_PathAnalysis_MomentArm_th.sto".to_string()));
    for (suffix, t) in out.tables() {
        let p = out_dir.join(format!("motion_{suffix}.sto"));
        let bytes = std::fs::read_to_string(&p).expect("output");
        assert!(
            bytes == talus_io::sto_to_string(t),
            "{} differs from the in-memory table",
            p.display()
        );
    }
}
