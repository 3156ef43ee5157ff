//! `talus_osim::doc` on small hand-written documents: the 3.x → 4 conversion rules taken from
//! opensim-core's XML updaters, frame chaining, functions, warnings and error positions.

use talus_osim::doc::{
    CoordinateForceParams, Force, Function, JointType, MotionType, OsimDocument, PathPointKind,
};

/// 1-based line of the first occurrence of `needle` (plain text search, independent of the parser).
fn line_of(text: &str, needle: &str) -> u32 {
    let off = text
        .find(needle)
        .unwrap_or_else(|| panic!("'{needle}' not in text"));
    1 + text[..off].matches('\n').count() as u32
}

fn parse(text: &str) -> OsimDocument {
    OsimDocument::from_str(text, "t.osim").unwrap_or_else(|e| panic!("{e}"))
}

/// A 3.x document: ground, body `a` on a PinJoint to ground, body `b` with the given joint,
/// plus extra model content.
fn v3(joint_b: &str, extra: &str) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="20303">
<Model name="m">
<gravity>0 -9.81 0</gravity>
<BodySet><objects>
<Body name="ground"><mass>0</mass><Joint /></Body>
<Body name="a">
<mass>2</mass>
<mass_center>0 0.1 0</mass_center>
<inertia_xx>0.00123456789</inertia_xx>
<inertia_xy>0.5</inertia_xy>
<Joint><PinJoint name="ja"><parent_body>ground</parent_body>
<CoordinateSet><objects><Coordinate name="qa"><motion_type>rotational</motion_type></Coordinate></objects></CoordinateSet>
</PinJoint></Joint>
</Body>
<Body name="b">
<mass>1</mass>
<Joint>{joint_b}</Joint>
</Body>
</objects></BodySet>
{extra}
</Model>
</OpenSimDocument>
"#
    )
}

const PIN_B: &str = r#"<PinJoint name="jb"><parent_body>a</parent_body>
<location_in_parent>1 2 3</location_in_parent><orientation_in_parent>0.1 0 0</orientation_in_parent>
<location>4 5 6</location><orientation>0 0.2 0</orientation>
<CoordinateSet><objects><Coordinate name="qb"/></objects></CoordinateSet>
<reverse>REV</reverse></PinJoint>"#;

#[test]
fn v3_offsets_inertia_and_defaults() {
    let d = parse(&v3(&PIN_B.replace("REV", "false"), ""));
    assert!(d.legacy_layout);
    assert_eq!(d.ground.name, "ground");
    assert_eq!(d.bodies.len(), 2);
    let a = d.body("a").expect("a");
    // OpenSim rewrites 3.x inertias with 6 significant digits; missing diagonal terms are 1.
    assert_eq!(a.inertia, [0.00123457, 1.0, 1.0, 0.5, 0.0, 0.0]);
    let jb = d.joint("jb").expect("jb");
    assert_eq!(jb.joint_type, JointType::Pin);
    assert_eq!(
        (jb.parent.body.as_str(), jb.child.body.as_str()),
        ("a", "b")
    );
    assert_eq!(jb.parent.frame_name, "a_offset");
    assert_eq!(jb.child.frame_name, "b_offset");
    assert_eq!(jb.parent.translation, [1.0, 2.0, 3.0]);
    assert_eq!(jb.parent.orientation, [0.1, 0.0, 0.0]);
    assert_eq!(jb.child.translation, [4.0, 5.0, 6.0]);
    assert_eq!(jb.child.orientation, [0.0, 0.2, 0.0]);
    let q = &jb.coordinates[0];
    assert_eq!(q.motion_type, MotionType::Rotational);
    assert_eq!(q.motion_type_in_file, None);
    // OpenSim's Coordinate defaults.
    assert_eq!(
        (q.default_value, q.range, q.clamped, q.locked),
        (0.0, [-10.0, 10.0], false, false)
    );
}

#[test]
fn v3_offsets_are_rounded_to_six_digits_like_opensim() {
    let j = PIN_B.replace("REV", "false").replace(
        "<location_in_parent>1 2 3<",
        "<location_in_parent>0.123456789 -1234567.89 1e-9<",
    );
    let d = parse(&v3(&j, ""));
    // std::ostream default precision: 6 significant digits.
    assert_eq!(
        d.joint("jb").expect("jb").parent.translation,
        [0.123457, -1234570.0, 1e-9]
    );
}

#[test]
fn v3_reversed_joint_swaps_frames() {
    let text = v3(&PIN_B.replace("REV", "true"), "");
    let d = parse(&text);
    let jb = d.joint("jb").expect("jb");
    // Joint::updateFromXMLNode (< 30514) swaps the parent and child offset frames.
    assert_eq!(
        (jb.parent.body.as_str(), jb.child.body.as_str()),
        ("b", "a")
    );
    assert_eq!(jb.parent.translation, [4.0, 5.0, 6.0]);
    assert_eq!(jb.parent.orientation, [0.0, 0.2, 0.0]);
    assert_eq!(jb.child.translation, [1.0, 2.0, 3.0]);
    assert_eq!(jb.child.frame_name, "a_offset");
    let w = d
        .warnings
        .iter()
        .find(|w| w.name == "jb")
        .expect("reverse warning");
    assert_eq!(w.line, line_of(&text, "<PinJoint name=\"jb\">"));
}

const CUSTOM_B: &str = r#"<CustomJoint name="jb"><parent_body>a</parent_body>
<CoordinateSet><objects>
<Coordinate name="q2"><motion_type>rotational</motion_type><default_value>0.3</default_value><range>-1 1</range><clamped>true</clamped></Coordinate>
<Coordinate name="q1"><motion_type>rotational</motion_type></Coordinate>
</objects></CoordinateSet>
<SpatialTransform>
<TransformAxis name="rotation1"><coordinates>q1</coordinates><axis>0 0 1</axis>
<function><LinearFunction><coefficients>1 0</coefficients></LinearFunction></function></TransformAxis>
<TransformAxis name="rotation2"><coordinates></coordinates><axis>1 0 0</axis>
<function><Constant><value>0.25</value></Constant></function></TransformAxis>
<TransformAxis name="rotation3"><coordinates>q2</coordinates><axis>0 1 0</axis>
<function><LinearFunction><coefficients>2 0</coefficients></LinearFunction></function></TransformAxis>
<TransformAxis name="translation1"><coordinates>q1</coordinates><axis>1 0 0</axis>
<function><SimmSpline><x>-1 0 1</x><y>0 0.01 0.03</y></SimmSpline></function></TransformAxis>
<TransformAxis name="translation2"><coordinates>q1</coordinates><axis>0 1 0</axis></TransformAxis>
</SpatialTransform>
</CustomJoint>"#;

#[test]
fn v3_custom_joint_coordinates_axes_and_motion_types() {
    let text = v3(CUSTOM_B, "");
    let d = parse(&text);
    let j = d.joint("jb").expect("jb");
    let st = j.spatial_transform.as_ref().expect("custom");
    // Order of first use in the transform (CustomJoint::constructCoordinates, issue #3191).
    let names: Vec<&str> = j.coordinates.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["q1", "q2"]);
    // The reorder moves each coordinate's properties with it.
    assert_eq!(j.coordinates[1].default_value, 0.3);
    assert_eq!(j.coordinates[1].range, [-1.0, 1.0]);
    assert!(j.coordinates[1].clamped);
    // q1: pure rotation on rotation1 (slope 1) → rotational, although it also drives a spline.
    assert_eq!(j.coordinates[0].motion_type, MotionType::Rotational);
    // q2: slope 2 only → coupled (and the file said rotational → warning).
    assert_eq!(j.coordinates[1].motion_type, MotionType::Coupled);
    assert_eq!(
        j.coordinates[1].motion_type_in_file,
        Some(MotionType::Rotational)
    );
    assert!(d.warnings.iter().any(|w| {
        w.message
            .contains("'q2' was labeled Rotational but is Coupled")
    }));
    // An axis with a coordinate but no function: OpenSim's property default Constant(0).
    assert_eq!(st.axes[4].function, Function::Constant { value: 0.0 });
    assert!(d.warnings.iter().any(|w| w.message.contains("no function")));
    // Empty coordinate list with a Constant keeps the constant.
    assert!(st.axes[1].coordinates.is_empty());
    assert_eq!(st.axes[1].function, Function::Constant { value: 0.25 });
    assert_eq!(
        st.axes[2].function,
        Function::Linear {
            slope: 2.0,
            intercept: 0.0
        }
    );
    // Missing translation3: OpenSim's default axis (0 0 1), no coordinates, Constant(0).
    assert_eq!(st.axes[5].axis, [0.0, 0.0, 1.0]);
    assert_eq!(st.axes[5].line, 0);
    assert_eq!(
        st.axes[0].line,
        line_of(&text, "<TransformAxis name=\"rotation1\">")
    );
}

#[test]
fn v3_custom_joint_creates_missing_coordinates_like_opensim() {
    // In order: q1 defined, q3 used by the transform but undefined → created with defaults.
    let j = CUSTOM_B
        .replace("<coordinates>q2</coordinates>", "<coordinates>q3</coordinates>")
        .replace(
            r#"<Coordinate name="q2"><motion_type>rotational</motion_type><default_value>0.3</default_value><range>-1 1</range><clamped>true</clamped></Coordinate>"#,
            "",
        );
    let d = parse(&v3(&j, ""));
    let jb = d.joint("jb").expect("jb");
    let names: Vec<&str> = jb.coordinates.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["q1", "q3"]);
    assert_eq!(jb.coordinates[1].range, [-10.0, 10.0]);
    assert_eq!(jb.coordinates[1].line, 0);
    assert!(
        d.warnings
            .iter()
            .any(|w| w.message.contains("'q3'") && w.message.contains("created"))
    );
    // Out of order AND a coordinate to create: OpenSim 4 cannot load it (its reorder indexes
    // past the list), so neither do we.
    let bad = CUSTOM_B.replace(
        r#"<TransformAxis name="translation2"><coordinates>q1</coordinates>"#,
        r#"<TransformAxis name="translation2"><coordinates>q9</coordinates>"#,
    );
    let text = v3(&bad, "");
    let e = OsimDocument::from_str(&text, "t.osim").expect_err("OpenSim rejects this");
    assert_eq!(e.line, line_of(&text, "<CustomJoint name=\"jb\">"));
}

/// A 4.x document with two bodies, offset frames chained `f2 -> f1 -> a`.
fn v4(extra_frames: &str, child_socket: &str, extra: &str) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000">
<Model name="m4">
<Ground name="ground"/>
<BodySet name="bodyset"><objects>
<Body name="a"><mass>1</mass><inertia>1 1 1 0 0 0</inertia></Body>
<Body name="b"><mass>1</mass><mass_center>0 -0.2 0</mass_center><inertia>0.1 0.2 0.3 0.01 0.02 0.03</inertia></Body>
</objects></BodySet>
<JointSet name="jointset"><objects>
<WeldJoint name="ga"><socket_parent_frame>/ground</socket_parent_frame><socket_child_frame>/bodyset/a</socket_child_frame></WeldJoint>
<PinJoint name="j">
<socket_parent_frame>f2</socket_parent_frame>
{child_socket}
<coordinates><Coordinate name="q"><default_value>0.5</default_value></Coordinate></coordinates>
<frames>
<PhysicalOffsetFrame name="f1"><socket_parent>/bodyset/a</socket_parent><translation>1 0 0</translation><orientation>0 0 1.5707963267948966</orientation></PhysicalOffsetFrame>
<PhysicalOffsetFrame name="f2"><socket_parent>../f1</socket_parent><translation>1 0 0</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame>
{extra_frames}
</frames>
</PinJoint>
</objects></JointSet>
{extra}
</Model>
</OpenSimDocument>
"#
    )
}

const CHILD_B: &str = "<socket_child_frame>/bodyset/b</socket_child_frame>";

#[test]
fn v4_chained_offset_frames_are_composed() {
    let d = parse(&v4("", CHILD_B, ""));
    assert!(!d.legacy_layout);
    let j = d.joint("j").expect("j");
    assert_eq!(j.parent.body, "a");
    assert_eq!(j.parent.frame_name, "f2");
    // f2's origin: f1 origin (1,0,0) + Rz(90°)·(1,0,0) = (1,1,0); orientation that of f1.
    // Tolerance 1e-15: cos(π/2) in floating point is 6e-17, amplified by one product.
    let want = [1.0, 1.0, 0.0];
    for (got, want) in j.parent.translation.iter().zip(want) {
        assert!((got - want).abs() < 1e-15, "{:?}", j.parent.translation);
    }
    let o = j.parent.orientation;
    assert!(o[0].abs() < 1e-15 && o[1].abs() < 1e-15);
    assert!((o[2] - std::f64::consts::FRAC_PI_2).abs() < 1e-15, "{o:?}");
    // A socket naming the body directly: the body's own frame.
    assert_eq!(j.child.body, "b");
    assert_eq!(j.child.frame_name, "b");
    assert_eq!(
        (j.child.translation, j.child.orientation),
        ([0.0; 3], [0.0; 3])
    );
    // 4.x infers the motion type (PinJoint: rotational).
    assert_eq!(j.coordinates[0].motion_type, MotionType::Rotational);
    assert_eq!(
        d.body("b").expect("b").inertia,
        [0.1, 0.2, 0.3, 0.01, 0.02, 0.03]
    );
}

#[test]
fn v4_marker_and_path_point_on_offset_frame_are_expressed_in_the_body() {
    let extra = r#"<MarkerSet name="markerset"><objects>
<Marker name="m1"><socket_parent_frame>/jointset/j/f1</socket_parent_frame><location>1 0 0</location><fixed>true</fixed></Marker>
</objects></MarkerSet>
<ForceSet name="forceset"><objects>
<PathActuator name="pa"><GeometryPath name="geometrypath"><PathPointSet><objects>
<PathPoint name="p1"><socket_parent_frame>/jointset/j/f1</socket_parent_frame><location>0 2 0</location></PathPoint>
<ConditionalPathPoint name="p2"><socket_parent_frame>/bodyset/b</socket_parent_frame><location>0 0 1</location>
<socket_coordinate>/jointset/j/q</socket_coordinate><range>-0.5 0.5</range></ConditionalPathPoint>
</objects></PathPointSet></GeometryPath><optimal_force>50</optimal_force></PathActuator>
<BushingForce name="lim"><stiffness>1</stiffness></BushingForce>
</objects></ForceSet>"#;
    let text = v4("", CHILD_B, extra);
    let d = parse(&text);
    let m = d.marker("m1").expect("m1");
    assert_eq!(m.body, "a");
    assert!(m.fixed);
    // (1,0,0) + Rz(90°)·(1,0,0) = (1,1,0); tolerance as above.
    assert!(
        (m.location[0] - 1.0).abs() < 1e-15
            && (m.location[1] - 1.0).abs() < 1e-15
            && m.location[2] == 0.0
    );
    let Some(Force::PathActuator(pa)) = d.force("pa") else {
        panic!("pa")
    };
    assert_eq!(pa.optimal_force, 50.0);
    assert_eq!(
        (pa.min_control, pa.max_control),
        (f64::NEG_INFINITY, f64::INFINITY)
    );
    let PathPointKind::Fixed { location } = pa.path.points[0].kind else {
        panic!("fixed")
    };
    // (1,0,0) + Rz(90°)·(0,2,0) = (-1,0,0).
    assert!(
        (location[0] + 1.0).abs() < 1e-15 && location[1].abs() < 1e-15,
        "{location:?}"
    );
    match &pa.path.points[1].kind {
        PathPointKind::Conditional {
            coordinate,
            range,
            location,
        } => {
            assert_eq!(coordinate, "q");
            assert_eq!(*range, [-0.5, 0.5]);
            assert_eq!(*location, [0.0, 0.0, 1.0]);
        }
        other => panic!("{other:?}"),
    }
    let Some(Force::Unsupported(u)) = d.force("lim") else {
        panic!("lim")
    };
    assert_eq!(u.force_type, "BushingForce");
    assert_eq!(u.line, line_of(&text, "<BushingForce"));
    assert!(
        d.warnings
            .iter()
            .any(|w| w.element_type == "BushingForce" && w.name == "lim")
    );
}

#[test]
fn v4_missing_child_frame_is_an_error_at_the_joint() {
    let text = v4("", "", "");
    let e = OsimDocument::from_str(&text, "t.osim").expect_err("no child frame");
    assert_eq!(e.line, line_of(&text, "<PinJoint name=\"j\">"));
    assert_eq!(e.element, "PinJoint");
    assert!(e.message.contains("socket_child_frame"), "{e}");
}

#[test]
fn v4_unknown_frame_is_an_error_at_the_socket() {
    let text = v4(
        "",
        "<socket_child_frame>/bodyset/nope</socket_child_frame>",
        "",
    );
    let e = OsimDocument::from_str(&text, "t.osim").expect_err("unknown frame");
    assert_eq!(e.line, line_of(&text, "<socket_child_frame>/bodyset/nope"));
    assert!(e.message.contains("/bodyset/nope"), "{e}");
}

#[test]
fn v4_cyclic_offset_frames_are_an_error() {
    let cyc = r#"<PhysicalOffsetFrame name="c1"><socket_parent>c2</socket_parent></PhysicalOffsetFrame>
<PhysicalOffsetFrame name="c2"><socket_parent>../c1</socket_parent></PhysicalOffsetFrame>"#;
    let text = v4(cyc, "<socket_child_frame>c2</socket_child_frame>", "");
    let e = OsimDocument::from_str(&text, "t.osim").expect_err("cycle");
    assert!(
        e.message.contains("does not exist") || e.message.contains("too deeply"),
        "{e}"
    );
}

#[test]
fn v3_unknown_parent_body_is_an_error_at_its_line() {
    let text = v3(
        &PIN_B
            .replace("REV", "false")
            .replace("<parent_body>a<", "<parent_body>zz<"),
        "",
    );
    let e = OsimDocument::from_str(&text, "t.osim").expect_err("unknown parent");
    assert_eq!(e.line, line_of(&text, "<parent_body>zz"));
    assert_eq!(e.element, "parent_body");
    assert_eq!(e.path, "t.osim");
    assert!(e.to_string().starts_with("t.osim:"), "{e}");
}

#[test]
fn non_number_mass_is_an_error_at_its_line() {
    let text = v3(&PIN_B.replace("REV", "false"), "").replace("<mass>1</mass>", "<mass>one</mass>");
    let e = OsimDocument::from_str(&text, "t.osim").expect_err("bad mass");
    assert_eq!(e.line, line_of(&text, "<mass>one"));
    assert_eq!(e.column, 1);
    assert!(e.message.contains("'one'"), "{e}");
}

/// Numbers that parse but mean nothing: NaN anywhere, and geometry beyond 1e7 (a corrupt
/// 1e308, a misplaced exponent) are refused at their element and line.
#[test]
fn nan_and_absurd_geometry_are_errors_at_their_line() {
    let base = v3(&PIN_B.replace("REV", "false"), "");
    for (from, to, says) in [
        ("<mass>1</mass>", "<mass>NaN</mass>", "NaN"),
        ("<mass_center>0 0.1 0<", "<mass_center>0 NaN 0<", "NaN"),
        (
            "<location_in_parent>1 2 3<",
            "<location_in_parent>1 2 1e308<",
            "1e308",
        ),
        (
            "<location_in_parent>1 2 3<",
            "<location_in_parent>1 2 inf<",
            "inf",
        ),
    ] {
        assert!(base.contains(from), "{from}");
        let text = base.replacen(from, to, 1);
        let e = OsimDocument::from_str(&text, "t.osim").expect_err(to);
        assert_eq!(e.line, line_of(&text, to), "{to}: {e}");
        assert!(e.message.contains(says), "{to}: {e}");
    }
    // The limit is not a round-off trap: 1 000 km still reads (the rounding test above).
    parse(&base.replacen(
        "<location_in_parent>1 2 3<",
        "<location_in_parent>1 2 1e6<",
        1,
    ));
}

fn v3_force(force: &str) -> String {
    v3(
        &PIN_B.replace("REV", "false"),
        &format!("<ForceSet><objects>{force}</objects></ForceSet>"),
    )
}

#[test]
fn path_point_on_unknown_body_is_an_error() {
    let text = v3_force(
        r#"<Thelen2003Muscle name="mu"><GeometryPath><PathPointSet><objects>
<PathPoint name="p1"><location>0 0 0</location><body>a</body></PathPoint>
<PathPoint name="p2"><location>0 0 0</location><body>nobody</body></PathPoint>
</objects></PathPointSet></GeometryPath></Thelen2003Muscle>"#,
    );
    let e = OsimDocument::from_str(&text, "t.osim").expect_err("unknown body");
    assert_eq!(e.line, line_of(&text, "<body>nobody"));
}

#[test]
fn v3_muscle_moving_point_and_legacy_fields() {
    let text = v3_force(
        r#"<Thelen2003Muscle name="mu"><isDisabled>true</isDisabled><min_control>0</min_control><max_control>0.8</max_control>
<GeometryPath><PathPointSet><objects>
<PathPoint name="p1"><location>0.1 0.2 0.3</location><body>a</body></PathPoint>
<MovingPathPoint name="p2"><location>9 9 9</location><body>b</body>
<x_location><SimmSpline><x>-1 1</x><y>0.1 0.2</y></SimmSpline></x_location><x_coordinate>qb</x_coordinate>
<y_location><MultiplierFunction><function><Constant><value>2</value></Constant></function><scale>0.5</scale></MultiplierFunction></y_location><y_coordinate>qb</y_coordinate>
</MovingPathPoint>
</objects></PathPointSet></GeometryPath>
<max_isometric_force>500</max_isometric_force><pennation_angle>0.1</pennation_angle><Af>0.3</Af><FmaxMuscleStrain>0.6</FmaxMuscleStrain>
</Thelen2003Muscle>"#,
    );
    let d = parse(&text);
    let Some(Force::Muscle(m)) = d.force("mu") else {
        panic!("mu")
    };
    assert!(!m.applies_force, "isDisabled true → appliesForce false");
    // Documents older than 30513 drop min_control == 0 (and max_control == 1).
    assert_eq!((m.min_control, m.max_control), (None, Some(0.8)));
    assert_eq!(m.max_isometric_force, 500.0);
    assert_eq!(m.pennation_angle_at_optimal, 0.1);
    // Muscle defaults for what the file omits.
    assert_eq!(
        (
            m.optimal_fiber_length,
            m.tendon_slack_length,
            m.max_contraction_velocity
        ),
        (0.1, 0.2, 10.0)
    );
    assert_eq!(
        m.other_parameters,
        [
            ("Af".to_string(), "0.3".to_string()),
            ("FmaxMuscleStrain".to_string(), "0.6".to_string())
        ]
    );
    match &m.path.points[1].kind {
        PathPointKind::Moving { x, y, z } => {
            assert_eq!(x.coordinate.as_deref(), Some("qb"));
            assert_eq!(
                x.location,
                Function::SimmSpline {
                    x: vec![-1.0, 1.0],
                    y: vec![0.1, 0.2]
                }
            );
            assert_eq!(
                y.location,
                Function::Multiplier {
                    scale: 0.5,
                    function: Box::new(Function::Constant { value: 2.0 })
                }
            );
            assert_eq!(z.coordinate, None);
            assert_eq!(z.location, Function::Constant { value: 0.0 });
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(m.path.points[1].body, "b");
}

#[test]
fn coordinate_coupler_constraints_both_versions() {
    let c3 = r#"<ConstraintSet><objects>
<CoordinateCouplerConstraint name="cc"><isDisabled>true</isDisabled>
<coupled_coordinates_function><NaturalCubicSpline><x>-1 0 1</x><y>-0.5 0 0.5</y></NaturalCubicSpline></coupled_coordinates_function>
<independent_coordinate_names> qa </independent_coordinate_names><dependent_coordinate_name>qb</dependent_coordinate_name><scale_factor>2</scale_factor>
</CoordinateCouplerConstraint>
<PointConstraint name="pc"/>
</objects></ConstraintSet>"#;
    let text = v3(&PIN_B.replace("REV", "false"), c3);
    let d = parse(&text);
    let c = &d.constraints[0];
    assert!(!c.is_enforced);
    assert_eq!(c.independent_coordinate_names, ["qa"]);
    assert_eq!(c.dependent_coordinate_name, "qb");
    assert_eq!(c.scale_factor, 2.0);
    assert_eq!(
        c.coupled_coordinates_function.type_name(),
        "NaturalCubicSpline"
    );
    assert_eq!(c.line, line_of(&text, "<CoordinateCouplerConstraint"));
    let w = d
        .warnings
        .iter()
        .find(|w| w.element_type == "PointConstraint")
        .expect("warned");
    assert_eq!(w.line, line_of(&text, "<PointConstraint"));
    // 4.x form with isEnforced and the named-function layout.
    let c4 = r#"<ConstraintSet name="constraintset"><objects>
<CoordinateCouplerConstraint name="cc"><isEnforced>true</isEnforced>
<LinearFunction name="coupled_coordinates_function"><coefficients>0.5 0.1</coefficients></LinearFunction>
<independent_coordinate_names>q</independent_coordinate_names><dependent_coordinate_name>q</dependent_coordinate_name>
</CoordinateCouplerConstraint></objects></ConstraintSet>"#;
    let d = parse(&v4("", CHILD_B, c4));
    assert!(d.constraints[0].is_enforced);
    assert_eq!(
        d.constraints[0].coupled_coordinates_function,
        Function::Linear {
            slope: 0.5,
            intercept: 0.1
        }
    );
    assert_eq!(d.constraints[0].scale_factor, 1.0);
}

#[test]
fn every_function_type_reads() {
    let funcs = [
        (
            "<Constant><value>3</value></Constant>",
            Function::Constant { value: 3.0 },
        ),
        (
            "<PolynomialFunction><coefficients>1 2 3</coefficients></PolynomialFunction>",
            Function::Polynomial {
                coefficients: vec![1.0, 2.0, 3.0],
            },
        ),
        (
            "<GCVSpline><half_order>3</half_order><x>0 1 2 3 4 5</x><y>0 1 4 9 16 25</y></GCVSpline>",
            Function::GcvSpline {
                half_order: 3,
                x: vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0],
                y: vec![0.0, 1.0, 4.0, 9.0, 16.0, 25.0],
            },
        ),
        (
            "<PiecewiseLinearFunction><x>0 1</x><y>2 3</y></PiecewiseLinearFunction>",
            Function::PiecewiseLinear {
                x: vec![0.0, 1.0],
                y: vec![2.0, 3.0],
            },
        ),
        (
            "<PiecewiseConstantFunction><x>0 1</x><y>2 3</y></PiecewiseConstantFunction>",
            Function::PiecewiseConstant {
                x: vec![0.0, 1.0],
                y: vec![2.0, 3.0],
            },
        ),
        (
            "<MultiplierFunction><SimmSpline name=\"function\"><x>0 1</x><y>0 1</y></SimmSpline><scale>2</scale></MultiplierFunction>",
            Function::Multiplier {
                scale: 2.0,
                function: Box::new(Function::SimmSpline {
                    x: vec![0.0, 1.0],
                    y: vec![0.0, 1.0],
                }),
            },
        ),
    ];
    for (xml, want) in funcs {
        let coord = format!(
            "<Coordinate name=\"qb\"><prescribed_function>{xml}</prescribed_function><prescribed>true</prescribed></Coordinate>"
        );
        let j = PIN_B
            .replace("REV", "false")
            .replace("<Coordinate name=\"qb\"/>", &coord);
        let d = parse(&v3(&j, ""));
        let c = d.coordinate("qb").expect("qb");
        assert!(c.prescribed);
        assert_eq!(c.prescribed_function.as_ref(), Some(&want), "{xml}");
    }
}

#[test]
fn function_errors_name_element_and_line() {
    let cases = [
        (
            "<Sine><amplitude>1</amplitude></Sine>",
            "<Sine>",
            "unknown function type 'Sine'",
        ),
        (
            "<SimmSpline><x>0 1 2</x><y>0 1</y></SimmSpline>",
            "<SimmSpline>",
            "3 values",
        ),
        (
            "<LinearFunction><coefficients>1</coefficients></LinearFunction>",
            "<LinearFunction>",
            "2 numbers",
        ),
        (
            "<SimmSpline><x>0 x</x><y>0 1</y></SimmSpline>",
            "<x>0 x",
            "'x'",
        ),
    ];
    for (xml, at, msg) in cases {
        let coord = format!(
            "<Coordinate name=\"qb\"><prescribed_function>\n{xml}</prescribed_function></Coordinate>"
        );
        let j = PIN_B
            .replace("REV", "false")
            .replace("<Coordinate name=\"qb\"/>", &coord);
        let text = v3(&j, "");
        let e = OsimDocument::from_str(&text, "t.osim").expect_err(xml);
        assert_eq!(e.line, line_of(&text, at), "{xml}: {e}");
        assert!(e.message.contains(msg), "{xml}: {e}");
    }
}

#[test]
fn unsupported_joint_type_is_an_error() {
    let text = v3(
        "<EllipsoidJoint name=\"e\"><parent_body>a</parent_body></EllipsoidJoint>",
        "",
    );
    let e = OsimDocument::from_str(&text, "t.osim").expect_err("ellipsoid");
    assert_eq!(e.line, line_of(&text, "<EllipsoidJoint"));
    assert_eq!(e.element, "EllipsoidJoint");
}

#[test]
fn malformed_xml_reports_its_position() {
    let text = v3(&PIN_B.replace("REV", "false"), "").replace("<mass>2</mass>", "<mass>2</masss>");
    let e = OsimDocument::from_str(&text, "t.osim").expect_err("mismatched tag");
    assert_eq!(e.line, line_of(&text, "</masss>"));
    for bad in [
        "",
        "<",
        "<?xml version=\"1.0\"?>",
        "<OpenSimDocument/>",
        "<OpenSimDocument Version=\"x\"/>",
        "<a/>",
        "\u{0}\u{1}",
    ] {
        assert!(OsimDocument::from_str(bad, "t.osim").is_err(), "{bad:?}");
    }
    let old = "<OpenSimDocument Version=\"10905\"><Model/></OpenSimDocument>";
    let e = OsimDocument::from_str(old, "t.osim").expect_err("too old");
    assert!(e.message.contains("10905"), "{e}");
}

#[test]
fn read_reports_missing_file() {
    let e = OsimDocument::read("/nonexistent/dir/model.osim").expect_err("missing file");
    assert_eq!((e.line, e.column), (0, 0));
    assert_eq!(e.path, "/nonexistent/dir/model.osim");
}

/// `Blankevoort1991Ligament` is read with its parameters (defaults where absent), becomes a
/// ligament with the Blankevoort law and resting length `slack_length`, warns about a non-zero
/// damping coefficient (no rate term in talus), and a zero slack length is an error at its line.
#[test]
fn v4_blankevoort_ligament_is_read() {
    let lig = |body: &str| {
        format!(
            r#"<ForceSet name="forceset"><objects>
<Blankevoort1991Ligament name="acl"><GeometryPath name="path"><PathPointSet><objects>
<PathPoint name="p1"><socket_parent_frame>/bodyset/a</socket_parent_frame><location>0 0 0</location></PathPoint>
<PathPoint name="p2"><socket_parent_frame>/bodyset/b</socket_parent_frame><location>0 -0.3 0</location></PathPoint>
</objects></PathPointSet></GeometryPath>{body}</Blankevoort1991Ligament>
</objects></ForceSet>"#
        )
    };
    let text = v4(
        "",
        CHILD_B,
        &lig("<linear_stiffness>5000</linear_stiffness><slack_length>0.25</slack_length>"),
    );
    let d = parse(&text);
    let Some(Force::Blankevoort(l)) = d.force("acl") else {
        panic!("acl: {:?}", d.force("acl"))
    };
    assert_eq!(
        (
            l.linear_stiffness,
            l.transition_strain,
            l.slack_length,
            l.damping_coefficient
        ),
        (5000.0, 0.06, 0.25, 0.003),
        "given values, OpenSim's defaults for the rest"
    );
    let (model, warnings) = talus_osim::to_model(&d).expect("model");
    let m = &model.ligaments()[0];
    assert_eq!(m.resting_length, 0.25);
    assert_eq!(
        m.law,
        talus_model::LigamentLaw::Blankevoort {
            linear_stiffness: 5000.0,
            transition_strain: 0.06
        }
    );
    assert!(
        warnings
            .iter()
            .any(|w| w.name == "acl" && w.message.contains("damping_coefficient")),
        "{warnings:?}"
    );
    let bad = v4("", CHILD_B, &lig("<slack_length>0</slack_length>"));
    let e = OsimDocument::from_str(&bad, "t.osim").unwrap_err();
    assert_eq!(e.line, line_of(&bad, "<Blankevoort1991Ligament"), "{e}");
    assert!(e.to_string().contains("slack_length"), "{e}");
}

/// A muscle path from `a` to `b`: the first point by an absolute socket, the second by one
/// relative to the point itself (`up` steps of `..` reach the model).
fn path_a_to_b(up: usize) -> String {
    let rel = "../".repeat(up);
    format!(
        r#"<GeometryPath name="geometrypath"><PathPointSet><objects>
<PathPoint name="p1"><location>0.1 0 0</location><socket_parent_frame>/bodyset/a</socket_parent_frame></PathPoint>
<PathPoint name="p2"><location>0 0.1 0</location><socket_parent_frame>{rel}bodyset/b</socket_parent_frame></PathPoint>
</objects></PathPointSet></GeometryPath>"#
    )
}

#[test]
fn v4_forces_in_components_and_nested_components_are_read() {
    // Moco-era models declare their muscles under the model's <components>; a component may
    // own further components (OpenSim applies every Force of the component tree). Relative
    // sockets resolve from each force's own place: /m/geometrypath/p2 climbs 3 levels,
    // /grp/act/geometrypath/p2 climbs 4.
    let extra = format!(
        r#"<components>
<DeGrooteFregly2016Muscle name="m"><max_isometric_force>900</max_isometric_force>{}</DeGrooteFregly2016Muscle>
<CoordinateLimitForce name="lim"><coordinate>q</coordinate><upper_limit>20</upper_limit></CoordinateLimitForce>
<BushingForce name="ebcf"><stiffness>1</stiffness></BushingForce>
<Component name="grp"><components><PathActuator name="act">{}</PathActuator></components></Component>
</components>
<ForceSet name="forceset"><objects><Thelen2003Muscle name="fs">{}</Thelen2003Muscle></objects></ForceSet>"#,
        path_a_to_b(3),
        path_a_to_b(4),
        path_a_to_b(4)
    );
    let text = v4("", CHILD_B, &extra);
    let d = parse(&text);
    let names: Vec<&str> = d.forces.iter().map(|f| f.name()).collect();
    assert_eq!(names, ["fs", "m", "lim", "ebcf", "act"]);
    assert_eq!(d.force_set_len, 1);
    // CoordinateLimitForce: OpenSim's defaults where absent, values as written (degrees).
    let Some(Force::Coordinate(lim)) = d.force("lim") else {
        panic!("lim")
    };
    assert_eq!(
        lim.params,
        CoordinateForceParams::Limit {
            upper_stiffness: 1.0,
            upper_limit: 20.0,
            lower_stiffness: 1.0,
            lower_limit: 0.0,
            damping: 0.001,
            transition: 0.1
        }
    );
    let Some(Force::Muscle(m)) = d.force("m") else {
        panic!("m")
    };
    assert_eq!(m.muscle_type, "DeGrooteFregly2016Muscle");
    assert_eq!(m.max_isometric_force, 900.0);
    let Some(Force::PathActuator(a)) = d.force("act") else {
        panic!("act")
    };
    for path in [&m.path, &a.path] {
        let bodies: Vec<&str> = path.points.iter().map(|p| p.body.as_str()).collect();
        assert_eq!(bodies, ["a", "b"]);
    }
    // Forces are components talus reads: no "component not used" warning for them; the
    // unsupported one is named once, by the reader, and not again when the model is built.
    assert!(
        !d.warnings
            .iter()
            .any(|w| ["m", "act"].contains(&w.name.as_str())),
        "{:?}",
        d.warnings
    );
    let (model, warnings) = talus_osim::to_model(&d).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(model.muscles().len(), 2);
    // to_model's warnings begin with the reader's.
    let ebcf: Vec<_> = warnings.iter().filter(|w| w.name == "ebcf").collect();
    assert_eq!(ebcf.len(), 1, "{ebcf:?}");
    assert_eq!(ebcf[0].line, line_of(&text, "<BushingForce"));
    assert!(!warnings.iter().any(|w| w.name == "lim"), "{warnings:?}");
    assert_eq!(model.coordinate_forces().len(), 1);
    // OpenSim's ID excludes ForceSet forces only: with `All`, every force under <components>
    // that talus does not compute is named (the muscle and the bushing; the path actuator
    // too), the ForceSet's muscle not.
    let left = talus_osim::id_forces::forces_id_leaves_out(&d, &["All".to_string()]);
    let left: Vec<&str> = left.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(left, ["m", "ebcf", "act"]);
    let left = talus_osim::id_forces::forces_id_leaves_out(&d, &["Muscles".to_string()]);
    assert_eq!(left.len(), 3, "{left:?}");
    // `lim` (a CoordinateLimitForce under <components>) talus computes: excluded by `All` in
    // talus, still applied by OpenSim.
    let here = talus_osim::id_forces::excluded_only_by_talus(&d, &["All".to_string()]);
    assert_eq!(here, ["CoordinateLimitForce 'lim'"]);
    assert!(talus_osim::id_forces::excluded_only_by_talus(&d, &["Muscles".to_string()]).is_empty());
    let left = talus_osim::id_forces::forces_id_leaves_out(&d, &[]);
    assert_eq!(left[0].name, "fs");
    assert!(!left[0].in_components);
}
