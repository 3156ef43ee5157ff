//! Round trip talus -> `.osim` (export) -> talus (`load_model`): the model read back has the
//! same numbers as the model written, for every model of the shared data and for a synthetic
//! model that uses every joint type, function, path point and force law talus has.

use std::path::{Path, PathBuf};

use talus_model::{
    AxisSpec, CoordinateSpec, CubicSpline, Function, JointSpec, JointType, LigamentLaw, Mat3,
    Model, ModelBuilder, MotionType, Muscle, PathPoint, PathPointSpec, PathSpec, PathWrapSpec,
    PiecewiseLinear, SplineKind, Transform, Vec3, WrapMethod, WrapObjectSpec, WrapQuadrant,
    WrapShape, YieldRegion,
};
use talus_osim::{load_model, model_to_osim_string, write_osim};

fn tmp_dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("talus-export-rt-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Rotation matrices go through body-fixed XYZ angles (asin/atan2 and back): entries agree to
/// a few units in the last place of numbers <= 1.
const ROT_TOL: f64 = 1e-15;

fn same_rot(a: &Mat3, b: &Mat3, what: &str) {
    let d = (a - b).abs().max();
    assert!(d <= ROT_TOL, "{what}: rotation differs by {d:e}");
}

fn same_transform(a: &Transform, b: &Transform, what: &str) {
    assert_eq!(a.p, b.p, "{what}: translation");
    same_rot(&a.r, &b.r, what);
}

/// A moving point's component: talus's `None` (constant `default`) is written as a Constant
/// function of the point's coordinate (OpenSim needs one coordinate for all three).
fn moving_component(c: &Option<(talus_model::CoordId, Function)>, default: f64) -> Function {
    match c {
        Some((_, f)) => f.clone(),
        None => Function::Constant(default),
    }
}

/// A path's wraps by wrap-object name (ids can differ: objects are read back in body order).
fn wraps_by_name(m: &Model, p: &talus_model::GeometryPath) -> Vec<(String, WrapMethod, [i32; 2])> {
    p.wraps
        .iter()
        .map(|w| (m.wrap_object(w.wrap_object).name.clone(), w.method, w.range))
        .collect()
}

fn same_path(
    (ma, a): (&Model, &talus_model::GeometryPath),
    (mb, b): (&Model, &talus_model::GeometryPath),
    what: &str,
) {
    assert_eq!(wraps_by_name(ma, a), wraps_by_name(mb, b), "{what}: wraps");
    assert_eq!(a.points.len(), b.points.len(), "{what}: point count");
    for (p, q) in a.points.iter().zip(&b.points) {
        match (p, q) {
            (
                PathPoint::Moving {
                    name: n1,
                    body: b1,
                    components: c1,
                    default: d1,
                },
                PathPoint::Moving {
                    name: n2,
                    body: b2,
                    components: c2,
                    default: d2,
                },
            ) => {
                assert_eq!((n1, b1), (n2, b2), "{what}");
                for i in 0..3 {
                    assert_eq!(
                        moving_component(&c1[i], d1[i]),
                        moving_component(&c2[i], d2[i]),
                        "{what}: moving point {n1} component {i}"
                    );
                    if let (Some((x, _)), Some((y, _))) = (&c1[i], &c2[i]) {
                        assert_eq!(x, y, "{what}: moving point {n1} coordinate");
                    }
                }
            }
            _ => assert_eq!(p, q, "{what}: path point"),
        }
    }
}

/// Asserts that `b` (read back) has the numbers of `a` (written). Ligament laws other than
/// `Curve` come back as `Curve` (Polynomial: compared by tension), Blankevoort as Blankevoort.
fn assert_same_model(a: &Model, b: &Model, file: &str) {
    assert_eq!(a.name, b.name, "{file}");
    assert_eq!(a.gravity, b.gravity, "{file}: gravity");
    assert_eq!(a.nbodies(), b.nbodies(), "{file}: bodies");
    for (x, y) in a.bodies().iter().zip(b.bodies()) {
        assert_eq!(x, y, "{file}: body");
    }
    assert_eq!(a.joints().len(), b.joints().len(), "{file}: joints");
    for (x, y) in a.joints().iter().zip(b.joints()) {
        let what = format!("{file}: joint {}", x.name);
        assert_eq!(x.name, y.name, "{what}");
        assert_eq!(x.joint_type, y.joint_type, "{what}: type");
        assert_eq!(x.mobilizer, y.mobilizer, "{what}: mobilizer");
        assert_eq!((x.parent, x.child), (y.parent, y.child), "{what}: bodies");
        same_transform(&x.parent_from_f, &y.parent_from_f, &what);
        same_transform(&x.child_from_m, &y.child_from_m, &what);
        for (i, (u, v)) in x.transform.axes.iter().zip(&y.transform.axes).enumerate() {
            // Axes are normalised again on reading: a unit vector's norm is 1 only to
            // round-off, so components move by an ulp or two.
            let d = (u.axis - v.axis).abs().max();
            assert!(d <= 1e-15, "{what}: axis {i} differs by {d:e}");
            assert_eq!(u.coordinate, v.coordinate, "{what}: axis {i} coordinate");
            same_function(
                &u.function,
                &v.function,
                &format!("{what}: axis {i} function"),
            );
        }
        assert_eq!(x.coordinates, y.coordinates, "{what}: coordinates");
    }
    assert_eq!(a.coordinates(), b.coordinates(), "{file}: coordinates");
    assert_eq!(a.markers(), b.markers(), "{file}: markers");
    assert_eq!(a.actuators().len(), b.actuators().len(), "{file}");
    for (x, y) in a.actuators().iter().zip(b.actuators()) {
        assert_eq!(
            (&x.name, x.optimal_force, x.control_range),
            (&y.name, y.optimal_force, y.control_range),
            "{file}: path actuator"
        );
        same_path((a, &x.path), (b, &y.path), &format!("{file}: {}", x.name));
    }
    assert_eq!(a.muscles().len(), b.muscles().len(), "{file}: muscles");
    for (x, y) in a.muscles().iter().zip(b.muscles()) {
        let mut xc = x.clone();
        xc.path = y.path.clone();
        assert_eq!(&xc, y, "{file}: muscle");
        same_path((a, &x.path), (b, &y.path), &format!("{file}: {}", x.name));
    }
    assert_eq!(a.wrap_objects().len(), b.wrap_objects().len(), "{file}");
    // Read back in body order (ground's first), so compare by name.
    let mut wa: Vec<_> = a.wrap_objects().iter().collect();
    let mut wb: Vec<_> = b.wrap_objects().iter().collect();
    wa.sort_by(|p, q| p.name.cmp(&q.name));
    wb.sort_by(|p, q| p.name.cmp(&q.name));
    for (x, y) in wa.into_iter().zip(wb) {
        assert_eq!(
            (&x.name, &x.shape, x.body, x.quadrant, x.active),
            (&y.name, &y.shape, y.body, y.quadrant, y.active),
            "{file}: wrap object"
        );
        same_transform(&x.body_from_wrap, &y.body_from_wrap, &x.name);
    }
    assert_eq!(a.couplers(), b.couplers(), "{file}: couplers");
    assert_eq!(
        a.ligaments().len(),
        b.ligaments().len(),
        "{file}: ligaments"
    );
    for (x, y) in a.ligaments().iter().zip(b.ligaments()) {
        assert_eq!(
            (&x.name, x.resting_length),
            (&y.name, y.resting_length),
            "{file}"
        );
        same_path((a, &x.path), (b, &y.path), &format!("{file}: {}", x.name));
        match &x.law {
            LigamentLaw::Curve { .. } => assert_eq!(x.law, y.law, "{file}: {}", x.name),
            LigamentLaw::Polynomial { .. } => {
                // Exported as polynomial_law_curve: its documented bound is 4e-8 F_nom.
                let LigamentLaw::Polynomial {
                    nominal_force,
                    nominal_strain,
                    ..
                } = x.law
                else {
                    unreachable!()
                };
                for i in 1..3000 {
                    let eps = 3.0 * nominal_strain * i as f64 / 3000.0;
                    let d = (x.law.tension(eps) - y.law.tension(eps)).abs();
                    assert!(d <= 5e-8 * nominal_force, "{}: eps {eps}: {d}", x.name);
                }
            }
            // Written as Blankevoort1991Ligament and read back as the same law, exactly.
            LigamentLaw::Blankevoort { .. } => assert_eq!(x.law, y.law, "{file}: {}", x.name),
        }
    }
}

fn round_trip(model: &Model, file: &str, test: &str) -> Model {
    let dir = tmp_dir(test);
    let out = dir.join(format!(
        "{}.osim",
        Path::new(file)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "m".into())
    ));
    write_osim(model, &out).unwrap();
    let text = std::fs::read_to_string(&out).unwrap();
    assert_eq!(
        text,
        model_to_osim_string(model),
        "write_osim writes the string"
    );
    let back = load_model(&out).unwrap_or_else(|e| panic!("{file}: exported file: {e}"));
    // No temporary file is left behind by the atomic writer.
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    let _ = std::fs::remove_file(&out);
    back.model
}

fn osim_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<_> = rd.filter_map(|e| e.ok()).map(|e| e.path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            osim_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "osim") {
            out.push(p);
        }
    }
}

#[test]
fn every_shared_model_round_trips() {
    let Some(shared) = talus_testkit::shared_or_skip("every_shared_model_round_trips", "data")
    else {
        return;
    };
    let mut files = Vec::new();
    osim_files(&shared.join("opensim"), &mut files);
    osim_files(&shared.join("kul_foot"), &mut files);
    assert!(
        files.len() >= 10,
        "expected the shared models, found {files:?}"
    );
    let mut done = 0;
    for f in &files {
        let name = f.display().to_string();
        let lm = match load_model(f) {
            Ok(m) => m,
            Err(e) => {
                eprintln!("not exported (talus cannot read it): {name}: {e}");
                continue;
            }
        };
        let back = round_trip(&lm.model, &name, "shared");
        assert_same_model(&lm.model, &back, &name);
        done += 1;
    }
    eprintln!("{done} of {} shared models round-tripped", files.len());
    assert!(done >= 10, "only {done} models could be round-tripped");
}

fn spline(kind: SplineKind, x: &[f64], y: &[f64]) -> Function {
    Function::Spline(CubicSpline::new(kind, x.to_vec(), y.to_vec()).unwrap())
}

/// A model with every joint type, every function variant, every path point kind, every
/// ligament law, a path actuator, a muscle, wrap objects of each kind and a coupler.
fn synthetic() -> Model {
    let mut mb = ModelBuilder::new("synthetic & <all>");
    mb.set_gravity(Vec3::new(0.1, -9.81, 0.0));
    let inertia = Mat3::new(0.3, 0.01, -0.02, 0.01, 0.2, 0.003, -0.02, 0.003, 0.1);
    let names = ["pelvis", "a", "b", "c", "d", "e", "f", "g", "h"];
    for (i, n) in names.iter().enumerate() {
        mb.add_body(
            *n,
            1.0 + i as f64 * 0.37,
            Vec3::new(0.01 * i as f64, -0.1, 0.003),
            inertia,
        );
    }
    let off = |k: f64| Transform::from_opensim([0.1 * k, -0.2, 0.05], [0.3 * k, -0.7, 1.9 - k]);
    let r = |n: &str| CoordinateSpec {
        range: [-1.2, 0.9],
        default_value: 0.1,
        ..CoordinateSpec::new(n, MotionType::Rotational)
    };
    let t = |n: &str| CoordinateSpec::new(n, MotionType::Translational);
    let std = |name: &str, ty, parent: &str, child: &str, k: f64, c: Vec<CoordinateSpec>| {
        JointSpec::standard(name, ty, parent, off(k), child, off(k + 0.5), c).unwrap()
    };
    mb.add_joint(std(
        "free",
        JointType::Free,
        "ground",
        "pelvis",
        0.0,
        vec![r("rx"), r("ry"), r("rz"), t("tx"), t("ty"), t("tz")],
    ));
    mb.add_joint(std(
        "pin",
        JointType::Pin,
        "pelvis",
        "a",
        1.0,
        vec![r("pin_q")],
    ));
    mb.add_joint(std(
        "slider",
        JointType::Slider,
        "a",
        "b",
        2.0,
        vec![t("sl_q")],
    ));
    mb.add_joint(std(
        "universal",
        JointType::Universal,
        "b",
        "c",
        3.0,
        vec![r("u1"), r("u2")],
    ));
    mb.add_joint(std(
        "ball",
        JointType::Ball,
        "pelvis",
        "d",
        4.0,
        vec![r("b1"), r("b2"), r("b3")],
    ));
    mb.add_joint(std(
        "gimbal",
        JointType::Gimbal,
        "d",
        "e",
        5.0,
        vec![r("g1"), r("g2"), r("g3")],
    ));
    mb.add_joint(std(
        "planar",
        JointType::Planar,
        "e",
        "f",
        6.0,
        vec![r("p1"), t("p2"), t("p3")],
    ));
    mb.add_joint(std("weld", JointType::Weld, "f", "g", 7.0, vec![]));
    // A CustomJoint with every function type on its axes.
    let mut kq = r("knee");
    kq.clamped = true;
    kq.locked = true;
    kq.default_speed = 0.25;
    let mut kq2 = CoordinateSpec::new("knee2", MotionType::Coupled);
    kq2.prescribed = Some(Function::Polynomial(vec![0.5, -1.0, 0.25]));
    let axes = [
        AxisSpec::driven(Vec3::new(0.0, 0.0, 1.0), 0),
        AxisSpec {
            axis: Vec3::new(0.3, 0.9, 0.1).normalize(),
            coordinate: Some(0),
            function: spline(
                SplineKind::Simm,
                &[-2.0, -1.0, 0.0, 1.0, 2.0],
                &[0.1, 0.0, 0.02, 0.05, 0.3],
            ),
        },
        AxisSpec {
            axis: Vec3::x(),
            coordinate: Some(1),
            function: spline(
                SplineKind::Natural,
                &[-1.0, 0.0, 0.5, 1.0],
                &[0.0, 0.1, 0.0, 0.2],
            ),
        },
        AxisSpec {
            axis: Vec3::x(),
            coordinate: Some(0),
            function: Function::PiecewiseLinear(
                PiecewiseLinear::new(vec![-1.0, 0.0, 1.0], vec![0.01, 0.0, 0.03]).unwrap(),
            ),
        },
        AxisSpec {
            axis: Vec3::y(),
            coordinate: Some(1),
            function: Function::Multiplier {
                scale: 1.0 / 3.0,
                inner: Box::new(Function::Linear {
                    slope: 0.2,
                    intercept: 0.01,
                }),
            },
        },
        AxisSpec {
            axis: Vec3::z(),
            coordinate: Some(0),
            function: Function::PiecewiseConstant {
                x: vec![-1.0, 0.0, 1.0],
                y: vec![0.0, 1e-3, 2e-3],
            },
        },
    ];
    mb.add_joint(JointSpec {
        name: "custom".into(),
        joint_type: JointType::Custom,
        parent: "g".into(),
        child: "h".into(),
        parent_from_f: off(8.0),
        child_from_m: Transform::identity(),
        coordinates: vec![kq, kq2],
        axes,
    });
    mb.add_marker("m1", "h", Vec3::new(0.1, 0.2, 0.3), true);
    mb.add_marker("m0", "ground", Vec3::new(1e-20, 0.0, -7.5), false);
    let fixed = |n: &str, b: &str, x: f64| PathPointSpec::Fixed {
        name: n.into(),
        body: b.into(),
        location: Vec3::new(x, 0.01, -0.02),
    };
    let path = PathSpec {
        points: vec![
            fixed("p1", "g", 0.01),
            PathPointSpec::Conditional {
                name: "p2".into(),
                body: "g".into(),
                location: Vec3::new(0.0, -0.05, 0.0),
                coordinate: "knee".into(),
                range: [-0.5, 0.2],
            },
            PathPointSpec::Moving {
                name: "p3".into(),
                body: "h".into(),
                components: [
                    Some((
                        "knee".into(),
                        spline(SplineKind::Simm, &[-1.0, 0.0, 1.0], &[0.01, 0.02, 0.0]),
                    )),
                    None,
                    Some(("knee".into(), Function::Constant(0.004))),
                ],
                default: Vec3::new(0.0, -0.03, 0.0),
            },
            fixed("p4", "h", 0.05),
        ],
        wraps: vec![
            PathWrapSpec::new("cyl"),
            PathWrapSpec {
                wrap_object: "sph".into(),
                method: WrapMethod::Midpoint,
                range: [2, 4],
            },
            PathWrapSpec {
                wrap_object: "ell".into(),
                method: WrapMethod::Axial,
                range: [-1, 3],
            },
        ],
    };
    for (name, law) in [
        (
            "lig_curve",
            LigamentLaw::Curve {
                pcsa_force: 300.0,
                curve: spline(
                    SplineKind::Simm,
                    &[-5.0, 1.0, 1.1, 1.2, 5.0],
                    &[0.0, 0.0, 0.2, 0.6, 0.6],
                ),
            },
        ),
        (
            "lig_poly_plateau",
            LigamentLaw::Polynomial {
                nominal_force: 250.0,
                nominal_strain: 0.08,
                a0: 0.2,
                a1: 1.8,
                beyond: YieldRegion::Plateau,
            },
        ),
        (
            "lig_poly_linear",
            LigamentLaw::Polynomial {
                nominal_force: 120.0,
                nominal_strain: 0.05,
                a0: 0.0,
                a1: 2.5,
                beyond: YieldRegion::Linear,
            },
        ),
        (
            "lig_blankevoort",
            LigamentLaw::Blankevoort {
                linear_stiffness: 5000.0,
                transition_strain: 0.06,
            },
        ),
    ] {
        mb.add_ligament(name, path.clone(), 0.07, law);
    }
    mb.add_actuator("act", path.clone(), 123.4, [-1.0, 1.0]);
    mb.add_muscle(
        Muscle {
            name: "mus".into(),
            kind: "Millard2012EquilibriumMuscle".into(),
            path: Default::default(),
            max_isometric_force: 900.0,
            optimal_fiber_length: 0.09,
            tendon_slack_length: 0.2,
            pennation_angle_at_optimal: 0.1,
            max_contraction_velocity: 10.0,
        },
        path,
    );
    mb.add_wrap_object(WrapObjectSpec {
        quadrant: WrapQuadrant::Half { axis: 1, sign: -1 },
        ..WrapObjectSpec::new(
            "cyl",
            "g",
            off(1.5),
            WrapShape::Cylinder {
                radius: 0.02,
                length: 0.1,
            },
        )
    });
    mb.add_wrap_object(WrapObjectSpec {
        active: false,
        ..WrapObjectSpec::new("sph", "h", off(2.5), WrapShape::Sphere { radius: 0.03 })
    });
    mb.add_wrap_object(WrapObjectSpec {
        quadrant: WrapQuadrant::Half { axis: 0, sign: 1 },
        ..WrapObjectSpec::new(
            "ell",
            "ground",
            off(0.2),
            WrapShape::Ellipsoid {
                radii: Vec3::new(0.01, 0.02, 0.03),
            },
        )
    });
    mb.add_wrap_object(WrapObjectSpec::new(
        "tor",
        "pelvis",
        off(0.7),
        WrapShape::Unsupported {
            kind: "WrapTorus".into(),
            dimensions: vec![0.01, 0.05],
        },
    ));
    mb.add_coupler(
        "couple",
        "pin_q",
        "sl_q",
        Function::Multiplier {
            scale: 0.5,
            inner: Box::new(Function::Linear {
                slope: 1.5,
                intercept: 0.0,
            }),
        },
        true,
    );
    mb.build().unwrap()
}

#[test]
fn synthetic_model_with_every_feature_round_trips() {
    let m = synthetic();
    let back = round_trip(&m, "synthetic.osim", "synthetic");
    assert_same_model(&m, &back, "synthetic");
    let text = model_to_osim_string(&m);
    // Joint classes: exact standard joints (Ball and Free included) keep their class.
    for class in [
        "<PinJoint name=\"pin\">",
        "<SliderJoint name=\"slider\">",
        "<UniversalJoint name=\"universal\">",
        "<GimbalJoint name=\"gimbal\">",
        "<PlanarJoint name=\"planar\">",
        "<WeldJoint name=\"weld\">",
        "<BallJoint name=\"ball\">",
        "<FreeJoint name=\"free\">",
        "<CustomJoint name=\"custom\">",
        "<Blankevoort1991Ligament name=\"lig_blankevoort\">",
        "<slack_length>0.07</slack_length>",
        "<linear_stiffness>5000</linear_stiffness>",
        "<Model name=\"synthetic &amp; &lt;all&gt;\">",
    ] {
        assert!(text.contains(class), "missing {class}");
    }
}

/// Functions equal exactly, except a natural cubic spline, which OpenSim cannot represent and
/// the exporter writes as a dense SimmSpline: equal in value to 1e-6 of its range.
fn same_function(a: &talus_model::Function, b: &talus_model::Function, what: &str) {
    if let talus_model::Function::Spline(s) = a
        && s.kind() == talus_model::SplineKind::Natural
    {
        let (x0, x1) = (s.x()[0], s.x()[s.x().len() - 1]);
        let range = s.y().iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-12);
        for i in 0..=1000 {
            let x = x0 + (x1 - x0) * i as f64 / 1000.0;
            let e = (a.value(x) - b.value(x)).abs() / range;
            // 32 SimmSpline knots per natural-spline interval: ~1e-7 of the range.
            assert!(
                e < 1e-6,
                "{what}: natural spline written as SimmSpline differs by {e:e} at {x}"
            );
        }
        return;
    }
    assert_eq!(a, b, "{what}");
}

#[test]
fn coordinate_forces_round_trip() {
    // The synthetic models of talus-tools' coordinate-force fixtures (OpenSim 4.6 wrote them):
    // limit forces on a rotational coordinate (per-degree properties in the file) and a
    // translational one, springs, expressions; in the ForceSet and under <components>.
    for (file, n) in [("coordinate_forces.osim", 4), ("expression_forces.osim", 2)] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../talus-tools/tests/fixtures/coordinate_forces")
            .join(file);
        let model = load_model(&path).expect("model").model;
        assert_eq!(model.coordinate_forces().len(), n, "{file}");
        let back = round_trip(&model, file, "coordinate_forces");
        assert_eq!(back.coordinate_forces().len(), n);
        for (a, b) in model
            .coordinate_forces()
            .iter()
            .zip(back.coordinate_forces())
        {
            assert_eq!(
                (&a.name, a.kind, a.coordinate),
                (&b.name, b.kind, b.coordinate)
            );
            // The generalized force over a sweep through both limits: per degree and back is
            // a product and a quotient by pi/180 per property, a few ulps.
            for k in 0..=200 {
                let q = -1.5 + 0.015 * k as f64;
                let (x, y) = (
                    a.law.generalized_force(q, 0.3),
                    b.law.generalized_force(q, 0.3),
                );
                assert!(
                    (x - y).abs() <= 1e-12 * (1.0 + x.abs()),
                    "{}: {x} vs {y}",
                    a.name
                );
            }
        }
    }
}

#[test]
fn point_springs_round_trip() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../talus-tools/tests/fixtures/coordinate_forces/point_springs.osim");
    let model = load_model(&file).expect("model").model;
    assert_eq!(model.point_springs().len(), 2);
    let back = round_trip(&model, "point_springs.osim", "point_springs");
    // Numbers are written with round-trip digits: equal.
    assert_eq!(back.point_springs(), model.point_springs());
}

#[test]
fn prescribed_forces_round_trip() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../talus-tools/tests/fixtures/coordinate_forces/prescribed_forces.osim");
    let model = load_model(&file).expect("model").model;
    assert_eq!(model.prescribed_forces().len(), 2);
    let back = round_trip(&model, "prescribed_forces.osim", "prescribed_forces");
    assert_eq!(back.prescribed_forces().len(), 2);
    for (a, b) in model
        .prescribed_forces()
        .iter()
        .zip(back.prescribed_forces())
    {
        assert_eq!(a.body, b.body);
        assert_eq!(
            (&a.spec.name, a.spec.point_is_global, a.spec.force_is_global),
            (&b.spec.name, b.spec.point_is_global, b.spec.force_is_global)
        );
        same_transform(&a.spec.frame, &b.spec.frame, &a.spec.name);
        for (x, y) in [
            (&a.spec.force, &b.spec.force),
            (&a.spec.point, &b.spec.point),
            (&a.spec.torque, &b.spec.torque),
        ] {
            assert_eq!(x.is_some(), y.is_some(), "{}", a.spec.name);
            if let (Some(x), Some(y)) = (x, y) {
                for (f, g) in x.iter().zip(y) {
                    same_function(f, g, &a.spec.name);
                }
            }
        }
    }
}

#[test]
fn prescribed_force_on_an_offset_frame_round_trips() {
    // The shank's prescribed force moved onto an offset frame of the shank (ComponentSet):
    // the export writes the frame there and the force's socket to it.
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../talus-tools/tests/fixtures/coordinate_forces/prescribed_forces.osim");
    let text = std::fs::read_to_string(file).expect("fixture");
    let old = "<socket_frame>/bodyset/shank</socket_frame>";
    assert!(text.contains(old));
    let text = text.replacen(old, "<socket_frame>/componentset/f</socket_frame>", 1).replacen(
        "</Model>",
        "<ComponentSet name=\"componentset\"><objects><PhysicalOffsetFrame name=\"f\">\
         <socket_parent>/bodyset/shank</socket_parent><translation>0.01 -0.2 0.03</translation>\
         <orientation>0.3 -0.2 0.5</orientation></PhysicalOffsetFrame></objects></ComponentSet></Model>",
        1,
    );
    let doc = talus_osim::OsimDocument::from_str(&text, "pf.osim").expect("document");
    let (model, _) = talus_osim::to_model(&doc).expect("model");
    let shank_push = &model.prescribed_forces()[0];
    assert_eq!(shank_push.spec.name, "shank_push");
    assert!((shank_push.spec.frame.p - Vec3::new(0.01, -0.2, 0.03)).norm() < 1e-15);
    let back = round_trip(&model, "pf_offset.osim", "pf_offset");
    let b = &back.prescribed_forces()[0];
    assert_eq!(b.body, shank_push.body);
    same_transform(&shank_push.spec.frame, &b.spec.frame, "shank_push frame");
}
