//! `talus_osim::doc` on the real models in $TALUS_SHARED, checked against numbers OpenSim 4.6
//! wrote itself:
//! * `reference/subject01_gait2354/gait2354_model_inventory.json` (shared data, made by
//!   `shared/tools/opensim_reference.py`), and
//! * `tests/fixtures/osim_joint_frames.json` (made by `tools/osim_joint_frames.py` with
//!   OpenSim 4.6: joint frames as `findTransformInBaseFrame`, coordinates, transform axes).

// Literals below are copied verbatim from the model text (17 significant digits, as OpenSim
// writes them) to check the reader keeps them exactly.
#![allow(clippy::excessive_precision)]

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde_json::Value;
use talus_osim::doc::{
    Force, Function, Joint, JointType, MotionType, OsimDocument, PathPointKind, WrapShape,
};

fn shared() -> Option<PathBuf> {
    let p = std::env::var("TALUS_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|_| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared")));
    if p.join("data").is_dir() {
        Some(p)
    } else {
        eprintln!("skipping: shared data folder {} not found", p.display());
        None
    }
}

fn load(rel: &str) -> Option<OsimDocument> {
    let root = shared()?;
    let path = root.join("data").join(rel);
    if !path.is_file() {
        eprintln!("skipping: {} not found", path.display());
        return None;
    }
    match OsimDocument::read(&path) {
        Ok(d) => Some(d),
        Err(e) => panic!("{rel} failed to load: {e}"),
    }
}

fn json(path: &std::path::Path) -> Value {
    let text = std::fs::read_to_string(path).expect("fixture readable");
    serde_json::from_str(&text).expect("fixture is JSON")
}

fn f(v: &Value) -> f64 {
    v.as_f64().expect("number")
}

fn vec3(v: &Value) -> [f64; 3] {
    [f(&v[0]), f(&v[1]), f(&v[2])]
}

/// Equality up to 4 ulps. Reason: OpenSim's decimal parser is not always correctly rounded
/// (e.g. it reads "-0.42506489000000003" as -0.42506489, one ulp away), while Rust's is; the
/// values written by OpenSim 4.6 into the fixtures are therefore up to an ulp off the file text.
fn ulps(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 4.0 * f64::EPSILON * a.abs().max(b.abs())
}

fn ulps_n<const N: usize>(a: [f64; N], b: [f64; N]) -> bool {
    a.iter().zip(&b).all(|(x, y)| ulps(*x, *y))
}

fn motion_name(m: MotionType) -> &'static str {
    match m {
        MotionType::Rotational => "rotational",
        MotionType::Translational => "translational",
        MotionType::Coupled => "coupled",
        MotionType::Undefined => "undefined",
    }
}

const GAIT2354: &str = "opensim/subject01_gait2354/gait2354_simbody.osim";
const SCALED_ONLY_46: &str = "opensim/reference/subject01_gait2354/subject01_scaledOnly.osim";
const SIMBODY_46: &str = "opensim/reference/subject01_gait2354/subject01_simbody.osim";
const KUL: &str = "kul_foot/DetailedFootModel_MTparam.osim";

#[test]
fn every_model_loads() {
    let Some(_) = shared() else { return };
    for rel in [
        GAIT2354,
        "opensim/subject01_gait2354/std_scale/gait2354_simbody.osim",
        "opensim/subject01_gait2354/std_scale/std_subject01_simbody.osim",
        "opensim/subject01_gait2354/std_ik/subject01_simbody.osim",
        SIMBODY_46,
        SCALED_ONLY_46,
        "opensim/reference/subject01_gait2354/std_scale/subject01_scaledOnly.osim",
        "opensim/reference/subject01_gait2354/std_scale/subject01_simbody.osim",
        "opensim/arm26/arm26.osim",
        "opensim/toy_ligament/toyLigamentModel.osim",
        "opensim/toy_ligament/std_toyLigamentModelScaled.osim",
        "opensim/reference/toy_ligament/toyLigamentModelScaled.osim",
        KUL,
    ] {
        let Some(d) = load(rel) else { continue };
        assert!(!d.joints.is_empty(), "{rel}: no joints");
        // Every joint connects existing bodies and every body hangs from exactly one joint
        // (all these models are trees).
        for j in &d.joints {
            for side in [&j.parent.body, &j.child.body] {
                assert!(
                    *side == d.ground.name || d.body(side).is_some(),
                    "{rel}: joint {} names unknown body {side}",
                    j.name
                );
            }
        }
        for b in &d.bodies {
            let n = d.joints.iter().filter(|j| j.child.body == b.name).count();
            assert_eq!(n, 1, "{rel}: body {} is the child of {n} joints", b.name);
        }
    }
}

/// Counts given by the KUL model's README (shared/data/kul_foot/README.md, checked there with
/// OpenSim 4.6) and the brief: 24 CustomJoints, 47 coordinates, 74 Ligaments, 60 PathActuators,
/// 92 Thelen2003Muscles, 90 markers.
#[test]
fn kul_foot_counts_and_values() {
    let Some(d) = load(KUL) else { return };
    assert_eq!(d.version, 40000);
    assert!(!d.legacy_layout);
    assert_eq!(d.joints.len(), 24);
    assert!(d.joints.iter().all(|j| j.joint_type == JointType::Custom));
    assert_eq!(d.coordinates().count(), 47);
    let mut by_type: BTreeMap<&str, usize> = BTreeMap::new();
    for f in &d.forces {
        *by_type.entry(f.type_name()).or_default() += 1;
    }
    assert_eq!(by_type.get("Ligament"), Some(&74));
    assert_eq!(by_type.get("PathActuator"), Some(&60));
    assert_eq!(by_type.get("Thelen2003Muscle"), Some(&92));
    assert_eq!(d.markers.len(), 90);
    // Values read off the file text (lines 4054-4092, 12332-12362, 14852-14890, 17980-17985).
    let chopart = d.joint("Chopart_r").expect("Chopart_r");
    assert_eq!(chopart.parent.body, "calcn_r");
    assert_eq!(chopart.child.body, "midfoot_r");
    // Exact: the parser must keep the stored decimal value bit for bit.
    assert_eq!(
        chopart.parent.translation,
        [0.022150900000000001, 0.00563052, -0.00093810400000000004]
    );
    let st = chopart.spatial_transform.as_ref().expect("custom");
    assert_eq!(
        st.axes[0].axis,
        [
            -0.70990023657114698,
            0.088494876437741302,
            -0.698720481280245
        ]
    );
    assert_eq!(st.axes[0].coordinates, ["chopart_obl_r"]);
    assert_eq!(st.axes[1].coordinates, ["chopart_antpos_r"]);
    let names: Vec<&str> = chopart
        .coordinates
        .iter()
        .map(|c| c.name.as_str())
        .collect();
    assert_eq!(names, ["chopart_obl_r", "chopart_antpos_r"]);
    assert!(chopart.coordinates[0].clamped);
    let Some(Force::PathActuator(a)) = d.force("Abd_hallucis_r") else {
        panic!("Abd_hallucis_r is a PathActuator")
    };
    assert_eq!(a.optimal_force, 301.75619999999998);
    assert_eq!((a.min_control, a.max_control), (0.0, 1.0));
    let bodies: Vec<&str> = a.path.points.iter().map(|p| p.body.as_str()).collect();
    assert_eq!(bodies, ["calcn_r", "midfoot_r", "forefoot_r", "toes_r"]);
    let Some(Force::Ligament(l)) = d.force("MtTransverProfund_r") else {
        panic!("MtTransverProfund_r is a Ligament")
    };
    assert_eq!(l.path.points.len(), 5);
    assert_eq!(l.resting_length, 0.065456146000000007);
    assert_eq!(l.pcsa_force, 6274.0387499999997);
    match &l.force_length_curve {
        Function::SimmSpline { x, y } => {
            assert_eq!(x.len(), y.len());
            assert_eq!((x[0], y[0], x[4], y[4]), (-5.0, 0.0, 1.015, 0.015));
        }
        other => panic!("force_length_curve is {other:?}"),
    }
    let c7 = d.marker("C7").expect("C7");
    assert_eq!(c7.body, "torso");
    assert_eq!(
        c7.location,
        [-0.074355000000000004, 0.44295299999999999, 0.0]
    );
    assert!(!c7.fixed);
}

/// One document of the inventory against OpenSim's own description of it.
fn check_inventory(d: &OsimDocument, inv: &Value) {
    let tag = &d.display_path;
    assert_eq!(
        d.coordinates().count() as u64,
        inv["nq"].as_u64().expect("nq"),
        "{tag}: nq"
    );
    // Gravity is read from text; OpenSim parses the same decimal: exact.
    assert_eq!(d.gravity, vec3(&inv["gravity"]), "{tag}: gravity");
    // Bodies: mass, centre of mass and inertia as OpenSim holds them. 3.x inertias go through
    // OpenSim's 6-digit rewrite, which we reproduce.
    let bodies = inv["bodies"].as_object().expect("bodies");
    assert_eq!(d.bodies.len(), bodies.len(), "{tag}: body count");
    let mut total = 0.0;
    for (name, b) in bodies {
        let ours = d
            .body(name)
            .unwrap_or_else(|| panic!("{tag}: body {name} missing"));
        assert!(ulps(ours.mass, f(&b["mass"])), "{tag}: {name} mass");
        assert!(
            ulps_n(ours.mass_center, vec3(&b["com"])),
            "{tag}: {name} com {:?}",
            ours.mass_center
        );
        for k in 0..6 {
            let want = f(&b["inertia_xx_yy_zz_xy_xz_yz"][k]);
            assert!(
                ulps(ours.inertia[k], want),
                "{tag}: {name} inertia[{k}] {} vs {want}",
                ours.inertia[k]
            );
        }
        total += ours.mass;
    }
    // Sum of 12 masses in a different order: a few ulps.
    assert!(
        (total - f(&inv["total_mass"])).abs() < 1e-12,
        "{tag}: total mass {total}"
    );
    // Joints.
    let joints = inv["joints"].as_object().expect("joints");
    assert_eq!(d.joints.len(), joints.len(), "{tag}: joint count");
    let mut fclasses: BTreeMap<String, u64> = BTreeMap::new();
    for (name, j) in joints {
        let ours = d
            .joint(name)
            .unwrap_or_else(|| panic!("{tag}: joint {name} missing"));
        assert_eq!(
            ours.joint_type.element_name(),
            j["class"].as_str().expect("class")
        );
        assert_eq!(
            ours.parent.body,
            j["parent"].as_str().expect("parent"),
            "{tag}: {name} parent"
        );
        assert_eq!(
            ours.child.body,
            j["child"].as_str().expect("child"),
            "{tag}: {name} child"
        );
        let coords: Vec<&str> = ours.coordinates.iter().map(|c| c.name.as_str()).collect();
        let want: Vec<&str> = j["coordinates"]
            .as_array()
            .expect("coords")
            .iter()
            .map(|v| v.as_str().expect("str"))
            .collect();
        assert_eq!(coords, want, "{tag}: {name} coordinate order");
        let Some(axes) = j["spatial_transform"].as_array() else {
            continue;
        };
        let st = ours
            .spatial_transform
            .as_ref()
            .expect("custom joint has a transform");
        for (k, ax) in axes.iter().enumerate() {
            let a = &st.axes[k];
            assert_eq!(a.name, ax["axis_name"].as_str().expect("axis name"));
            assert!(
                ulps_n(a.axis, vec3(&ax["axis"])),
                "{tag}: {name}/{} axis",
                a.name
            );
            let wc: Vec<&str> = ax["coordinates"]
                .as_array()
                .expect("c")
                .iter()
                .map(|v| v.as_str().expect("s"))
                .collect();
            assert_eq!(a.coordinates, wc, "{tag}: {name}/{} coordinates", a.name);
            check_function(
                &a.function,
                &ax["function"],
                &format!("{tag}: {name}/{}", a.name),
            );
            let key = match &a.function {
                Function::Multiplier { function, .. } => {
                    format!("MultiplierFunction({})", function.type_name())
                }
                other => other.type_name().to_string(),
            };
            *fclasses.entry(key).or_default() += 1;
        }
    }
    let want_classes: BTreeMap<String, u64> = inv["transform_axis_function_classes"]
        .as_object()
        .expect("classes")
        .iter()
        .map(|(k, v)| (k.clone(), v.as_u64().expect("n")))
        .collect();
    assert_eq!(
        fclasses, want_classes,
        "{tag}: transform-axis function classes"
    );
    // Coordinates.
    for (name, c) in inv["coordinates"].as_object().expect("coordinates") {
        let ours = d
            .coordinate(name)
            .unwrap_or_else(|| panic!("{tag}: coordinate {name}"));
        assert_eq!(
            motion_name(ours.motion_type),
            c["motion_type"].as_str().expect("mt").to_ascii_lowercase(),
            "{tag}: {name} motion type"
        );
        assert!(
            ulps(ours.default_value, f(&c["default"])),
            "{tag}: {name} default"
        );
        assert!(
            ulps_n(ours.range, [f(&c["range"][0]), f(&c["range"][1])]),
            "{tag}: {name} range"
        );
        assert_eq!(ours.clamped, c["clamped"].as_bool().expect("b"));
        assert_eq!(ours.locked, c["locked"].as_bool().expect("b"));
        assert_eq!(ours.prescribed, c["prescribed"].as_bool().expect("b"));
    }
    assert_eq!(
        d.markers.len() as u64,
        inv["markers"].as_u64().expect("markers")
    );
    // Muscles and their path points.
    let muscles = inv["muscles"].as_object().expect("muscles");
    let mut ppc: BTreeMap<&str, u64> = BTreeMap::new();
    assert_eq!(d.forces.len(), muscles.len(), "{tag}: force count");
    for (name, m) in muscles {
        let Some(Force::Muscle(ours)) = d.force(name) else {
            panic!("{tag}: muscle {name} missing")
        };
        assert_eq!(ours.muscle_type, m["class"].as_str().expect("class"));
        assert!(
            ulps(ours.max_isometric_force, f(&m["max_isometric_force"])),
            "{tag}: {name}"
        );
        assert!(
            ulps(ours.optimal_fiber_length, f(&m["optimal_fiber_length"])),
            "{tag}: {name}"
        );
        assert!(
            ulps(ours.tendon_slack_length, f(&m["tendon_slack_length"])),
            "{tag}: {name}"
        );
        assert!(
            ulps(
                ours.pennation_angle_at_optimal,
                f(&m["pennation_angle_at_optimal"])
            ),
            "{tag}: {name}"
        );
        assert_eq!(
            ours.path.wraps.len() as u64,
            m["n_path_wraps"].as_u64().expect("n")
        );
        let pts = m["path_points"].as_array().expect("points");
        assert_eq!(
            ours.path.points.len(),
            pts.len(),
            "{tag}: {name} point count"
        );
        for (p, w) in ours.path.points.iter().zip(pts) {
            let ctx = format!("{tag}: {name}/{}", p.name);
            assert_eq!(p.name, w["name"].as_str().expect("name"));
            assert_eq!(p.body, w["body"].as_str().expect("body"), "{ctx} body");
            let class = w["class"].as_str().expect("class");
            *ppc.entry(match &p.kind {
                PathPointKind::Fixed { .. } => "PathPoint",
                PathPointKind::Conditional { .. } => "ConditionalPathPoint",
                PathPointKind::Moving { .. } => "MovingPathPoint",
            })
            .or_default() += 1;
            match &p.kind {
                PathPointKind::Fixed { .. } => assert_eq!(class, "PathPoint", "{ctx}"),
                PathPointKind::Conditional {
                    coordinate, range, ..
                } => {
                    assert_eq!(class, "ConditionalPathPoint", "{ctx}");
                    assert_eq!(coordinate, w["coordinate"].as_str().expect("c"));
                    assert!(
                        ulps_n(*range, [f(&w["range"][0]), f(&w["range"][1])]),
                        "{ctx} range"
                    );
                }
                PathPointKind::Moving { x, y, z } => {
                    assert_eq!(class, "MovingPathPoint", "{ctx}");
                    for (axis, key) in [(x, "x_location"), (y, "y_location"), (z, "z_location")] {
                        assert_eq!(
                            axis.coordinate.as_deref(),
                            w["coordinate"].as_str(),
                            "{ctx}"
                        );
                        check_function(&axis.location, &w[key], &format!("{ctx} {key}"));
                    }
                }
            }
        }
    }
    for (k, v) in inv["path_point_classes"].as_object().expect("ppc") {
        assert_eq!(
            ppc.get(k.as_str()).copied(),
            v.as_u64(),
            "{tag}: count of {k}"
        );
    }
}

/// A function against the inventory's description `{class, slope, intercept, value, n_points,
/// scale, inner}`.
fn check_function(ours: &Function, want: &Value, ctx: &str) {
    assert_eq!(
        ours.type_name(),
        want["class"].as_str().expect("class"),
        "{ctx}"
    );
    match ours {
        Function::Linear { slope, intercept } => {
            assert!(ulps(*slope, f(&want["slope"])), "{ctx} slope");
            assert!(ulps(*intercept, f(&want["intercept"])), "{ctx} intercept");
        }
        Function::Constant { value } => assert!(ulps(*value, f(&want["value"])), "{ctx} value"),
        Function::SimmSpline { x, .. } => {
            assert_eq!(
                x.len() as u64,
                want["n_points"].as_u64().expect("n"),
                "{ctx} points"
            )
        }
        Function::Multiplier { scale, function } => {
            assert!(ulps(*scale, f(&want["scale"])), "{ctx} scale");
            check_function(function, &want["inner"], ctx);
        }
        _ => {}
    }
}

#[test]
fn gait2354_matches_opensim_inventory() {
    let Some(root) = shared() else { return };
    let inv_path =
        root.join("data/opensim/reference/subject01_gait2354/gait2354_model_inventory.json");
    if !inv_path.is_file() {
        eprintln!("skipping: {} missing", inv_path.display());
        return;
    }
    let inv = json(&inv_path);
    let Some(generic) = load(GAIT2354) else {
        return;
    };
    assert_eq!(generic.version, 20303);
    assert!(generic.legacy_layout);
    check_inventory(
        &generic,
        &inv["gait2354_simbody.osim (generic, Tutorial 5)"],
    );
    let Some(scaled) = load(SIMBODY_46) else {
        return;
    };
    assert_eq!(scaled.version, 40600);
    check_inventory(
        &scaled,
        &inv["subject01_simbody.osim (scaled by ScaleTool, reference/)"],
    );
}

/// Joint frames, coordinates and transform axes against OpenSim 4.6's loaded models
/// (fixture made by tools/osim_joint_frames.py).
#[test]
fn joint_frames_match_opensim() {
    let fixture = json(&PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/osim_joint_frames.json"
    )));
    let files = [
        ("gait2354_simbody", GAIT2354),
        ("subject01_scaledOnly", SCALED_ONLY_46),
        ("arm26", "opensim/arm26/arm26.osim"),
        (
            "toyLigamentModel",
            "opensim/toy_ligament/toyLigamentModel.osim",
        ),
        ("DetailedFootModel_MTparam", KUL),
    ];
    for (key, rel) in files {
        let Some(d) = load(rel) else { continue };
        let joints = fixture["models"][key]["joints"].as_array().expect("joints");
        assert_eq!(d.joints.len(), joints.len(), "{key}: joint count");
        for w in joints {
            let name = w["name"].as_str().expect("name");
            let j = d
                .joint(name)
                .unwrap_or_else(|| panic!("{key}: joint {name}"));
            assert_eq!(
                j.joint_type.element_name(),
                w["type"].as_str().expect("type")
            );
            for (ours, want, side) in [
                (&j.parent, &w["parent"], "parent"),
                (&j.child, &w["child"], "child"),
            ] {
                assert_eq!(
                    ours.body,
                    want["body"].as_str().expect("body"),
                    "{key}/{name} {side}"
                );
                // Translations are copied through OpenSim unchanged (up to its parser's ulp).
                assert!(
                    ulps_n(ours.translation, vec3(&want["translation"])),
                    "{key}/{name} {side} translation {:?}",
                    ours.translation
                );
                // OpenSim's orientation here is re-extracted from its rotation matrix
                // (convertRotationToBodyFixedXYZ), so it differs from the stored angles by
                // rounding only: 1e-12 rad.
                let o = vec3(&want["orientation"]);
                for k in 0..3 {
                    assert!(
                        (ours.orientation[k] - o[k]).abs() < 1e-12,
                        "{key}/{name} {side} orientation {:?} vs {o:?}",
                        ours.orientation
                    );
                }
            }
            let wc = w["coordinates"].as_array().expect("coordinates");
            assert_eq!(
                j.coordinates.len(),
                wc.len(),
                "{key}/{name} coordinate count"
            );
            for (c, wc) in j.coordinates.iter().zip(wc) {
                assert_eq!(
                    c.name,
                    wc["name"].as_str().expect("name"),
                    "{key}/{name} order"
                );
                assert_eq!(
                    motion_name(c.motion_type),
                    wc["motion_type"].as_str().expect("mt"),
                    "{key}/{}",
                    c.name
                );
                assert!(ulps(c.default_value, f(&wc["default_value"])));
                assert!(
                    ulps_n(c.range, [f(&wc["range"][0]), f(&wc["range"][1])]),
                    "{key}/{} range",
                    c.name
                );
                assert_eq!(c.clamped, wc["clamped"].as_bool().expect("b"));
                assert_eq!(c.locked, wc["locked"].as_bool().expect("b"));
            }
            if let Some(axes) = w["spatial_transform"].as_array() {
                let st = j.spatial_transform.as_ref().expect("transform");
                for (a, wa) in st.axes.iter().zip(axes) {
                    assert!(ulps_n(a.axis, vec3(&wa["axis"])), "{key}/{name}/{}", a.name);
                    let wc: Vec<&str> = wa["coordinates"]
                        .as_array()
                        .expect("c")
                        .iter()
                        .map(|v| v.as_str().expect("s"))
                        .collect();
                    assert_eq!(a.coordinates, wc);
                    assert_eq!(a.function.type_name(), wa["function"].as_str().expect("f"));
                }
            } else {
                assert!(j.spatial_transform.is_none());
            }
        }
    }
}

fn inner_type(f: &Function) -> &'static str {
    match f {
        Function::Multiplier { function, .. } => inner_type(function),
        other => other.type_name(),
    }
}

/// The 3.x generic model and the OpenSim-4.6-written scaled model have the same joint structure:
/// the 3.x → 4 conversion keeps parents, children, coordinate order, axes and function types
/// (scaling only wraps translation functions in MultiplierFunctions).
#[test]
fn v3_and_v46_documents_have_the_same_joint_structure() {
    let (Some(v3), Some(v4)) = (load(GAIT2354), load(SCALED_ONLY_46)) else {
        return;
    };
    assert!(v3.legacy_layout && !v4.legacy_layout);
    let names = |d: &OsimDocument| d.joints.iter().map(|j| j.name.clone()).collect::<Vec<_>>();
    assert_eq!(names(&v3), names(&v4));
    for (a, b) in v3.joints.iter().zip(&v4.joints) {
        let ctx = &a.name;
        assert_eq!(a.joint_type, b.joint_type, "{ctx}");
        assert_eq!(a.parent.body, b.parent.body, "{ctx}");
        assert_eq!(a.child.body, b.child.body, "{ctx}");
        assert_eq!(
            a.parent.frame_name, b.parent.frame_name,
            "{ctx}: OpenSim's generated frame names"
        );
        assert_eq!(a.child.frame_name, b.child.frame_name, "{ctx}");
        let cn = |j: &Joint| {
            j.coordinates
                .iter()
                .map(|c| (c.name.clone(), c.motion_type))
                .collect::<Vec<_>>()
        };
        assert_eq!(cn(a), cn(b), "{ctx}: coordinates");
        let (sa, sb) = (
            a.spatial_transform.as_ref().expect("st"),
            b.spatial_transform.as_ref().expect("st"),
        );
        for (x, y) in sa.axes.iter().zip(&sb.axes) {
            assert_eq!(x.axis, y.axis, "{ctx}/{}", x.name);
            assert_eq!(x.coordinates, y.coordinates, "{ctx}/{}", x.name);
            assert_eq!(
                inner_type(&x.function),
                inner_type(&y.function),
                "{ctx}/{}",
                x.name
            );
        }
        // Scaling multiplies offsets by per-body factors between 0.9 and 1.2 (ScaleTool setup),
        // so a zero offset stays zero and a non-zero one keeps its sign.
        for k in 0..3 {
            let (p, q) = (a.parent.translation[k], b.parent.translation[k]);
            assert_eq!(p == 0.0, q == 0.0, "{ctx}: parent translation {k}");
            assert!(p * q >= 0.0, "{ctx}: parent translation {k} sign");
        }
    }
}

#[test]
fn arm26_wrap_objects_are_read_with_their_lines() {
    let Some(root) = shared() else { return };
    let path = root.join("data/opensim/arm26/arm26.osim");
    let Some(d) = load("opensim/arm26/arm26.osim") else {
        return;
    };
    let text = std::fs::read_to_string(&path).expect("readable");
    let wraps: Vec<_> = d.wrap_objects().collect();
    assert_eq!(
        wraps.len(),
        text.matches("<WrapCylinder name=").count() + text.matches("<WrapEllipsoid name=").count()
    );
    for w in &wraps {
        let tag = match w.shape {
            WrapShape::Cylinder { .. } => "WrapCylinder",
            WrapShape::Ellipsoid { .. } => "WrapEllipsoid",
            WrapShape::Sphere { .. } => "WrapSphere",
            WrapShape::Torus { .. } => "WrapTorus",
        };
        // Line found by plain text search, independent of the XML parser.
        let needle = format!("<{tag} name=\"{}\"", w.name);
        let off = text.find(&needle).expect("wrap object in text");
        let line = 1 + text[..off].matches('\n').count() as u32;
        assert_eq!(w.line, line);
        // Cylinders and ellipsoids are applied to paths: no warning about them.
        assert!(
            !d.warnings
                .iter()
                .any(|x| x.element_type == tag && x.name == w.name),
            "{tag} '{}' should not warn",
            w.name
        );
    }
    // Every PathWrap names an existing wrap object.
    for f in &d.forces {
        for pw in &f.path().expect("muscle path").wraps {
            assert!(wraps.iter().any(|w| w.name == pw.wrap_object));
        }
    }
}

/// Truncating a real file anywhere gives an error (never a panic); when the cut falls inside the
/// XML the error points at the end of the truncated text, where the parser ran out.
#[test]
fn truncated_real_file_reports_the_end_line() {
    let Some(root) = shared() else { return };
    let Ok(text) = std::fs::read_to_string(root.join("data").join(GAIT2354)) else {
        return;
    };
    for frac in [0.1, 0.37, 0.5, 0.83, 0.999] {
        let mut cut = (text.len() as f64 * frac) as usize;
        while !text.is_char_boundary(cut) {
            cut -= 1;
        }
        let part = &text[..cut];
        let err = OsimDocument::from_str(part, "cut.osim").expect_err("truncated file must fail");
        let last_line = 1 + part.matches('\n').count() as u32;
        assert_eq!(err.path, "cut.osim");
        assert_eq!(err.line, last_line, "cut at {cut}: {err}");
    }
}

/// A garbled number in a real file is reported at its own line.
#[test]
fn garbled_mass_in_real_file_reports_its_line() {
    let Some(root) = shared() else { return };
    let Ok(text) = std::fs::read_to_string(root.join("data").join(GAIT2354)) else {
        return;
    };
    let needle = "<mass>9.3014</mass>";
    let off = text.find(needle).expect("femur_r mass in text");
    let line = 1 + text[..off].matches('\n').count() as u32;
    let bad = text.replacen(needle, "<mass>9.3O14</mass>", 1);
    let err = OsimDocument::from_str(&bad, "bad.osim").expect_err("bad mass");
    assert_eq!(err.line, line);
    assert_eq!(err.element, "mass");
    assert!(err.message.contains("9.3O14"), "{err}");
}
