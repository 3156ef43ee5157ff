//! From a [`talus_model::Model`] to an OpenSim 4 `.osim` document (`Version="40600"`).
//!
//! The layout mirrors what OpenSim 4.6 itself prints (`Model::print`): `Ground`, `BodySet`,
//! `JointSet` (each joint with its two `PhysicalOffsetFrame`s in `<frames>`), `ControllerSet`,
//! `ConstraintSet`, `ForceSet`, `MarkerSet`, `ContactGeometrySet`, `ProbeSet`, `ComponentSet`.
//! Comments and display geometry are left out; every number is written with the shortest
//! decimal representation that reads back to the same `f64` (Rust's `Display`/`LowerExp`),
//! so `load_model(write_osim(m))` reproduces `m` bit for bit except where noted below.
//!
//! What is written, and how:
//! * **Joints.** talus represents every joint's motion as a [`talus_model::SpatialTransform`].
//!   A joint whose type is Weld, Pin, Slider, Universal, Gimbal, Planar, Ball or Free *and*
//!   whose transform is exactly that type's standard one is written as that OpenSim class (its
//!   Simbody mobilizer has the same kinematics and the same generalized speeds: `u = qd`, and
//!   for Ball and Free joints the angular velocity, as talus's [`talus_model::Mobilizer`]).
//!   Every other joint is written as a `CustomJoint` with its six `TransformAxis`es. Offsets:
//!   translation and body-fixed XYZ angles from
//!   [`talus_model::spatial::to_body_fixed_xyz`] (the rotation matrix reads back to within
//!   a few units in the last place, not bit for bit).
//! * **Coordinates.** Default value and speed, range, clamped, locked, prescribed function.
//!   The motion type is not written: OpenSim infers it from the transform axes (and so does
//!   talus on reading), so a model whose stored motion type disagrees with its axes reads
//!   back with the inferred one.
//! * **Forces.** `Ligament` (law `Curve`: `resting_length`, `pcsa_force`,
//!   `force_length_curve`); law `Polynomial` as a `Ligament` whose curve is
//!   [`polynomial_law_curve`] (a SimmSpline, error measured there); law `Blankevoort` as
//!   `Blankevoort1991Ligament` (`linear_stiffness`, `transition_strain`, `slack_length` = L0,
//!   `damping_coefficient` 0). `PathActuator` (`optimal_force`, `min_control`, `max_control`).
//!   Muscles as their class ([`talus_model::Muscle::kind`]) with the five parameters talus
//!   keeps; every other muscle property takes the class default.
//! * **Paths.** `PathPoint`, `ConditionalPathPoint`, `MovingPathPoint` (OpenSim requires the
//!   three location functions of a moving point to depend on one coordinate, so a component
//!   talus holds constant is written as `Constant` on that coordinate), and a `PathWrap`
//!   (wrap object, method, range as read) for each wrap of the path.
//! * **Wrap objects** (`WrapCylinder`, `WrapEllipsoid`, `WrapSphere`, `WrapTorus`) on their
//!   bodies with pose, `active`, `quadrant` (OpenSim's canonical spelling: `all`, `+x`, `-y`,
//!   ...) and dimensions.
//! * **Constraints.** `CoordinateCouplerConstraint` with scale factor 1 (talus folds the scale
//!   into the function).
//!
//! Not written (talus does not keep them): display geometry, credits, muscle parameters other
//! than the five above, controllers, probes, contact geometry.

use std::io::Write as _;
use std::path::Path;

use talus_model::spatial::to_body_fixed_xyz;
use talus_model::{
    BodyId, CoordinateForceLaw, CubicSpline, Function, GeometryPath, Joint, JointType, LigamentLaw,
    Model, PathPoint, SplineKind, Transform, Vec3, WrapShape, YieldRegion,
};

/// The `.osim` text (OpenSim 4.6 format) of `model`. See the module documentation for what is
/// written and how.
pub fn model_to_osim_string(model: &Model) -> String {
    let mut w = Xml::default();
    w.line("<?xml version=\"1.0\" encoding=\"UTF-8\" ?>");
    w.line(&talus_text::signature::xml_signature());
    w.open("OpenSimDocument Version=\"40600\"");
    w.open(&format!("Model name=\"{}\"", esc(&model.name)));
    ground_and_units(&mut w, model);
    body_set(&mut w, model);
    joint_set(&mut w, model);
    empty_set(&mut w, "ControllerSet name=\"controllerset\"");
    constraint_set(&mut w, model);
    force_set(&mut w, model);
    marker_set(&mut w, model);
    for set in [
        "ContactGeometrySet name=\"contactgeometryset\"",
        "ProbeSet name=\"probeset\"",
    ] {
        empty_set(&mut w, set);
    }
    component_set(&mut w, model);
    w.close("Model");
    w.close("OpenSimDocument");
    w.out
}

/// `Ground` with its wrap objects, then the model's gravity and units.
fn ground_and_units(w: &mut Xml, model: &Model) {
    w.open("Ground name=\"ground\"");
    wrap_object_set(w, model, BodyId(0));
    w.close("Ground");
    w.leaf("gravity", &vec3(&model.gravity));
    w.leaf("length_units", "meters");
    w.leaf("force_units", "N");
}

/// `BodySet`: every body but ground with its wrap objects, mass, centre of mass and inertia.
fn body_set(w: &mut Xml, model: &Model) {
    w.open("BodySet name=\"bodyset\"");
    w.open("objects");
    for (i, b) in model.bodies().iter().enumerate().skip(1) {
        w.open(&format!("Body name=\"{}\"", esc(&b.name)));
        wrap_object_set(w, model, BodyId(i as u32));
        w.leaf("mass", &num(b.mass));
        w.leaf("mass_center", &vec3(&b.com));
        let j = &b.inertia;
        w.leaf(
            "inertia",
            &nums(&[
                j[(0, 0)],
                j[(1, 1)],
                j[(2, 2)],
                j[(0, 1)],
                j[(0, 2)],
                j[(1, 2)],
            ]),
        );
        w.close("Body");
    }
    w.close("objects");
    w.empty("groups");
    w.close("BodySet");
}

/// `JointSet`: every joint in model order.
fn joint_set(w: &mut Xml, model: &Model) {
    w.open("JointSet name=\"jointset\"");
    w.open("objects");
    for j in model.joints() {
        joint(w, model, j);
    }
    w.close("objects");
    w.empty("groups");
    w.close("JointSet");
}

/// A set with no objects; `head` is the opening tag's text (`"ProbeSet name=\"probeset\""`).
fn empty_set(w: &mut Xml, head: &str) {
    w.open(head);
    w.empty("objects");
    w.empty("groups");
    let tag = head.split(' ').next().unwrap_or(head);
    w.close(tag);
}

/// `ConstraintSet`: every coupler as a `CoordinateCouplerConstraint` with scale factor 1.
fn constraint_set(w: &mut Xml, model: &Model) {
    w.open("ConstraintSet name=\"constraintset\"");
    if model.couplers().is_empty() {
        w.empty("objects");
    } else {
        w.open("objects");
        for c in model.couplers() {
            w.open(&format!(
                "CoordinateCouplerConstraint name=\"{}\"",
                esc(&c.name)
            ));
            w.leaf("isEnforced", if c.enforced { "true" } else { "false" });
            w.open("coupled_coordinates_function");
            function(w, &c.function, None);
            w.close("coupled_coordinates_function");
            w.leaf(
                "independent_coordinate_names",
                &esc(&model.coordinate(c.independent).name),
            );
            w.leaf(
                "dependent_coordinate_name",
                &esc(&model.coordinate(c.dependent).name),
            );
            w.leaf("scale_factor", "1");
            w.close("CoordinateCouplerConstraint");
        }
        w.close("objects");
    }
    w.empty("groups");
    w.close("ConstraintSet");
}

/// `ForceSet`: the muscles, then the path actuators, the ligaments, the coordinate forces, the
/// point springs.
fn force_set(w: &mut Xml, model: &Model) {
    w.open("ForceSet name=\"forceset\"");
    if model.ligaments().is_empty()
        && model.actuators().is_empty()
        && model.muscles().is_empty()
        && model.coordinate_forces().is_empty()
        && model.point_springs().is_empty()
        && model.prescribed_forces().is_empty()
    {
        w.empty("objects");
    } else {
        w.open("objects");
        for m in model.muscles() {
            muscle(w, model, m);
        }
        for a in model.actuators() {
            path_actuator(w, model, a);
        }
        for l in model.ligaments() {
            ligament_of_law(w, model, l);
        }
        for c in model.coordinate_forces() {
            coordinate_force(w, model, c);
        }
        for p in model.point_springs() {
            point_spring(w, model, p);
        }
        for p in model.prescribed_forces() {
            prescribed_force(w, model, p);
        }
        w.close("objects");
    }
    w.empty("groups");
    w.close("ForceSet");
}

/// A muscle as its class (`Thelen2003Muscle` when none is kept) with the five parameters.
fn muscle(w: &mut Xml, model: &Model, m: &talus_model::Muscle) {
    let kind = if m.kind.is_empty() {
        "Thelen2003Muscle"
    } else {
        m.kind.as_str()
    };
    w.open(&format!("{} name=\"{}\"", esc(kind), esc(&m.name)));
    w.leaf("appliesForce", "true");
    geometry_path(w, model, &m.path);
    w.leaf("max_isometric_force", &num(m.max_isometric_force));
    w.leaf("optimal_fiber_length", &num(m.optimal_fiber_length));
    w.leaf("tendon_slack_length", &num(m.tendon_slack_length));
    w.leaf(
        "pennation_angle_at_optimal",
        &num(m.pennation_angle_at_optimal),
    );
    w.leaf("max_contraction_velocity", &num(m.max_contraction_velocity));
    w.close(esc(kind).as_str());
}

/// A `PathActuator` with its control range, path and optimal force.
fn path_actuator(w: &mut Xml, model: &Model, a: &talus_model::PathActuator) {
    w.open(&format!("PathActuator name=\"{}\"", esc(&a.name)));
    w.leaf("appliesForce", "true");
    w.leaf("min_control", &num(a.control_range[0]));
    w.leaf("max_control", &num(a.control_range[1]));
    geometry_path(w, model, &a.path);
    w.leaf("optimal_force", &num(a.optimal_force));
    w.close("PathActuator");
}

/// A `SpringGeneralizedForce` or `CoordinateLimitForce`, the latter's properties per degree
/// for a rotational coordinate (OpenSim's units; talus keeps SI).
fn coordinate_force(w: &mut Xml, model: &Model, c: &talus_model::CoordinateForce) {
    let coord = model.coordinate(c.coordinate);
    w.open(&format!("{} name=\"{}\"", c.kind, esc(&c.name)));
    w.leaf("appliesForce", "true");
    w.leaf("coordinate", &esc(&coord.name));
    match c.law {
        CoordinateForceLaw::Expression { ref text, .. } => w.leaf("expression", &esc(text)),
        CoordinateForceLaw::Spring {
            stiffness,
            rest_length,
            viscosity,
        } => {
            w.leaf("stiffness", &num(stiffness));
            w.leaf("rest_length", &num(rest_length));
            w.leaf("viscosity", &num(viscosity));
        }
        CoordinateForceLaw::Limit {
            upper_limit,
            upper_stiffness,
            lower_limit,
            lower_stiffness,
            damping,
            transition,
        } => {
            let w_deg = if coord.motion_type == talus_model::MotionType::Rotational {
                1f64.to_radians()
            } else {
                1.0
            };
            w.leaf("upper_stiffness", &num(upper_stiffness * w_deg));
            w.leaf("upper_limit", &num(upper_limit / w_deg));
            w.leaf("lower_stiffness", &num(lower_stiffness * w_deg));
            w.leaf("lower_limit", &num(lower_limit / w_deg));
            w.leaf("damping", &num(damping * w_deg));
            w.leaf("transition", &num(transition / w_deg));
        }
    }
    w.close(c.kind);
}

/// A `PointToPointSpring`.
fn point_spring(w: &mut Xml, model: &Model, p: &talus_model::PointSpring) {
    w.open(&format!("PointToPointSpring name=\"{}\"", esc(&p.name)));
    w.leaf("appliesForce", "true");
    w.leaf("socket_body1", &frame_path(model, p.body1));
    w.leaf("socket_body2", &frame_path(model, p.body2));
    w.leaf("point1", &nums(p.point1.as_slice()));
    w.leaf("point2", &nums(p.point2.as_slice()));
    w.leaf("stiffness", &num(p.stiffness));
    w.leaf("rest_length", &num(p.rest_length));
    w.close("PointToPointSpring");
}

/// Whether a prescribed force acts on its body's own frame (else on an offset frame, written
/// to the `ComponentSet` as `<force>_frame`).
fn on_body_frame(p: &talus_model::PrescribedForce) -> bool {
    p.spec.frame.r == talus_model::Mat3::identity() && p.spec.frame.p == Vec3::zeros()
}

/// `ComponentSet`: the offset frames of prescribed forces not on their body's own frame.
fn component_set(w: &mut Xml, model: &Model) {
    let frames: Vec<_> = model
        .prescribed_forces()
        .iter()
        .filter(|p| !on_body_frame(p))
        .collect();
    if frames.is_empty() {
        empty_set(w, "ComponentSet name=\"componentset\"");
        return;
    }
    w.open("ComponentSet name=\"componentset\"");
    w.open("objects");
    for p in frames {
        w.open(&format!(
            "PhysicalOffsetFrame name=\"{}_frame\"",
            esc(&p.spec.name)
        ));
        w.leaf("socket_parent", &frame_path(model, p.body));
        w.leaf("translation", &nums(p.spec.frame.p.as_slice()));
        w.leaf("orientation", &nums(&to_body_fixed_xyz(&p.spec.frame.r)));
        w.close("PhysicalOffsetFrame");
    }
    w.close("objects");
    w.empty("groups");
    w.close("ComponentSet");
}

/// A `PrescribedForce`: its frame (the body's, or its offset frame in the `ComponentSet`), its
/// three `FunctionSet`s.
fn prescribed_force(w: &mut Xml, model: &Model, p: &talus_model::PrescribedForce) {
    let s = &p.spec;
    w.open(&format!("PrescribedForce name=\"{}\"", esc(&s.name)));
    w.leaf("appliesForce", "true");
    if on_body_frame(p) {
        w.leaf("socket_frame", &frame_path(model, p.body));
    } else {
        w.leaf(
            "socket_frame",
            &format!("/componentset/{}_frame", esc(&s.name)),
        );
    }
    w.leaf(
        "pointIsGlobal",
        if s.point_is_global { "true" } else { "false" },
    );
    w.leaf(
        "forceIsGlobal",
        if s.force_is_global { "true" } else { "false" },
    );
    for (name, fs) in [
        ("forceFunctions", &s.force),
        ("pointFunctions", &s.point),
        ("torqueFunctions", &s.torque),
    ] {
        w.open(&format!("FunctionSet name=\"{name}\""));
        match fs {
            Some(fs) => {
                w.open("objects");
                for f in fs {
                    function(w, f, None);
                }
                w.close("objects");
            }
            None => w.empty("objects"),
        }
        w.empty("groups");
        w.close("FunctionSet");
    }
    w.close("PrescribedForce");
}

/// A ligament by its law: `Blankevoort1991Ligament`, or a `Ligament` with its own curve or
/// with the polynomial law's [`polynomial_law_curve`].
fn ligament_of_law(w: &mut Xml, model: &Model, l: &talus_model::Ligament) {
    match &l.law {
        LigamentLaw::Blankevoort {
            linear_stiffness,
            transition_strain,
        } => {
            w.open(&format!(
                "Blankevoort1991Ligament name=\"{}\"",
                esc(&l.name)
            ));
            w.leaf("appliesForce", "true");
            geometry_path(w, model, &l.path);
            w.leaf("linear_stiffness", &num(*linear_stiffness));
            w.leaf("transition_strain", &num(*transition_strain));
            w.leaf("damping_coefficient", "0");
            w.leaf("slack_length", &num(l.resting_length));
            w.close("Blankevoort1991Ligament");
        }
        LigamentLaw::Curve { pcsa_force, curve } => {
            ligament(w, model, l, *pcsa_force, curve);
        }
        LigamentLaw::Polynomial {
            nominal_force,
            nominal_strain,
            a0,
            a1,
            beyond,
        } => {
            let curve = polynomial_law_curve(*nominal_strain, *a0, *a1, *beyond);
            ligament(w, model, l, *nominal_force, &curve);
        }
    }
}

/// `MarkerSet`: every marker on its body frame, with location and `fixed`.
fn marker_set(w: &mut Xml, model: &Model) {
    w.open("MarkerSet name=\"markerset\"");
    if model.markers().is_empty() {
        w.empty("objects");
    } else {
        w.open("objects");
        for m in model.markers() {
            w.open(&format!("Marker name=\"{}\"", esc(&m.name)));
            w.leaf("socket_parent_frame", &frame_path(model, m.body));
            w.leaf("location", &vec3(&m.location));
            w.leaf("fixed", if m.fixed { "true" } else { "false" });
            w.close("Marker");
        }
        w.close("objects");
    }
    w.empty("groups");
    w.close("MarkerSet");
}

/// Writes `model` as an `.osim` file ([`model_to_osim_string`]) atomically: the text goes to a
/// temporary file in the same folder, which is then renamed over `path`, so a failure leaves
/// any previous file untouched.
///
/// # Errors
/// The I/O error of creating, writing, syncing or renaming the temporary file.
pub fn write_osim(model: &Model, path: &Path) -> std::io::Result<()> {
    let text = model_to_osim_string(model);
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "model.osim".into());
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(format!(".{file_name}.{}-{n}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(text.as_bytes())?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Number of spline intervals [`polynomial_law_curve`] puts on `0 <= x <= 1` before grading
/// towards the nominal strain.
const POLY_UNIFORM_INTERVALS: usize = 64;
/// Smallest knot spacing in `s = L/L0` next to the nominal strain: a few times OpenSim's
/// `TINY_NUMBER` (1e-7), below which SimmSpline stops interpolating its knots.
const POLY_MIN_SPACING_S: f64 = 4e-7;
/// Growth of the knot spacing away from the nominal strain.
const POLY_GRADING: f64 = 1.25;

/// The OpenSim `force_length_curve` (a function of `s = L/L0`, to be scaled by
/// `pcsa_force = F_nom`) that reproduces the polynomial ligament law
/// ([`LigamentLaw::Polynomial`]) with nominal strain `nominal_strain`, stiffness ratios `a0`,
/// `a1` and yield region `beyond`.
///
/// It is a `SimmSpline` through the law's exact values: 64 uniform intervals in
/// `x = (s - 1)/eps_nom` on `[0, 1]`, refined geometrically (ratio 1.25, down to a spacing of
/// 4e-7 in s, a few times OpenSim's SimmSpline minimum spacing) on both sides of `x = 1`, where the law's slope (plateau) or curvature (linear
/// region) jumps, then knots on the plateau or the line up to `x = 2` — a SimmSpline
/// extrapolates linearly with its end slope, which is exact for both yield regions.
/// Measured error (test `polynomial_law_curve_error` in this module, thesis-like parameters
/// `a0` in [0, 0.5], `a1` in [1, 3], eps_nom 0.03-0.15): at most 4e-8 F_nom, for either yield
/// region, anywhere in `0 <= x <= 3` (the largest errors sit within a few knots of `x = 1`).
/// The alternative, a degree-4 `PolynomialFunction` in s, is exact to round-off (measured
/// 9e-10 F_nom: its expanded coefficients cancel) but only
/// while `L <= L0 (1 + eps_nom)`; beyond it keeps rising as a quartic, so it is not used.
pub fn polynomial_law_curve(
    nominal_strain: f64,
    a0: f64,
    a1: f64,
    beyond: YieldRegion,
) -> Function {
    let law = LigamentLaw::Polynomial {
        nominal_force: 1.0,
        nominal_strain,
        a0,
        a1,
        beyond,
    };
    let xs = polynomial_knots(POLY_MIN_SPACING_S / nominal_strain.abs().max(1e-300));
    let s: Vec<f64> = xs.iter().map(|x| 1.0 + x * nominal_strain).collect();
    let y: Vec<f64> = xs.iter().map(|x| law.tension(x * nominal_strain)).collect();
    match CubicSpline::new(SplineKind::Simm, s.clone(), y.clone()) {
        Ok(sp) => Function::Spline(sp),
        // Only for non-finite or non-positive parameters: fall back to the knots as a
        // piecewise-linear function of the same data (never panics).
        Err(_) => match talus_model::PiecewiseLinear::new(s, y) {
            Ok(p) => Function::PiecewiseLinear(p),
            Err(_) => Function::Constant(0.0),
        },
    }
}

/// Knots in `x = eps/eps_nom` used by [`polynomial_law_curve`].
fn polynomial_knots(min_spacing: f64) -> Vec<f64> {
    let h = 1.0 / POLY_UNIFORM_INTERVALS as f64;
    // distances from x = 1, graded from min_spacing up to h
    let mut d = vec![0.0];
    let mut step = min_spacing.min(0.1 / POLY_UNIFORM_INTERVALS as f64);
    let mut acc = 0.0;
    while step < h {
        acc += step;
        d.push(acc);
        step *= POLY_GRADING;
    }
    let graded_end = acc;
    let mut left: Vec<f64> = Vec::new();
    // uniform part from 0 up to 1 - graded_end (exclusive of points too close to it)
    let mut k = 0usize;
    loop {
        let x = k as f64 * h;
        if x > 1.0 - graded_end - 0.5 * h {
            break;
        }
        left.push(x);
        k += 1;
    }
    for di in d.iter().rev() {
        left.push(1.0 - di);
    }
    let mut right: Vec<f64> = d.iter().skip(1).map(|di| 1.0 + di).collect();
    let mut x = 1.0 + graded_end + h;
    while x < 2.0 {
        right.push(x);
        x += h;
    }
    right.push(2.0);
    left.extend(right);
    left
}

fn ligament(w: &mut Xml, model: &Model, l: &talus_model::Ligament, pcsa: f64, curve: &Function) {
    w.open(&format!("Ligament name=\"{}\"", esc(&l.name)));
    w.leaf("appliesForce", "true");
    geometry_path(w, model, &l.path);
    w.leaf("resting_length", &num(l.resting_length));
    w.leaf("pcsa_force", &num(pcsa));
    function(w, curve, Some("force_length_curve"));
    w.close("Ligament");
}

/// Socket path of a body frame.
fn frame_path(model: &Model, b: BodyId) -> String {
    if b.index() == 0 {
        "/ground".into()
    } else {
        format!("/bodyset/{}", esc(&model.body(b).name))
    }
}

fn coord_path(model: &Model, c: talus_model::CoordId) -> String {
    let co = model.coordinate(c);
    let j = &model.joints()[co.joint.index()];
    format!("/jointset/{}/{}", esc(&j.name), esc(&co.name))
}

fn wrap_object_set(w: &mut Xml, model: &Model, body: BodyId) {
    let objs: Vec<_> = model
        .wrap_objects()
        .iter()
        .filter(|o| o.body == body)
        .collect();
    w.open("WrapObjectSet name=\"wrapobjectset\"");
    if objs.is_empty() {
        w.empty("objects");
    } else {
        w.open("objects");
        for o in objs {
            let kind = o.kind();
            w.open(&format!("{} name=\"{}\"", esc(kind), esc(&o.name)));
            w.leaf(
                "xyz_body_rotation",
                &nums(&to_body_fixed_xyz(&o.body_from_wrap.r)),
            );
            w.leaf("translation", &vec3(&o.body_from_wrap.p));
            w.leaf("active", if o.active { "true" } else { "false" });
            w.leaf("quadrant", o.quadrant.opensim_name());
            match &o.shape {
                WrapShape::Cylinder { radius, length } => {
                    w.leaf("radius", &num(*radius));
                    w.leaf("length", &num(*length));
                }
                WrapShape::Sphere { radius } => w.leaf("radius", &num(*radius)),
                WrapShape::Ellipsoid { radii } => w.leaf("dimensions", &vec3(radii)),
                WrapShape::Unsupported { kind, dimensions } => {
                    let g = |i: usize| dimensions.get(i).copied().unwrap_or(0.0);
                    if kind == "WrapTorus" {
                        w.leaf("inner_radius", &num(g(0)));
                        w.leaf("outer_radius", &num(g(1)));
                    }
                }
            }
            w.close(esc(kind).as_str());
        }
        w.close("objects");
    }
    w.empty("groups");
    w.close("WrapObjectSet");
}

/// The OpenSim class that represents `j` exactly, if it is a standard joint with its
/// standard transform (else `None`: write a CustomJoint).
fn specific_class(j: &Joint) -> Option<&'static str> {
    let class = match j.joint_type {
        JointType::Weld => "WeldJoint",
        JointType::Pin => "PinJoint",
        JointType::Slider => "SliderJoint",
        JointType::Universal => "UniversalJoint",
        JointType::Gimbal => "GimbalJoint",
        JointType::Planar => "PlanarJoint",
        JointType::Ball => "BallJoint",
        JointType::Free => "FreeJoint",
        JointType::Custom => return None,
    };
    let (x, y, z) = (Vec3::x(), Vec3::y(), Vec3::z());
    // (axis, index into j.coordinates or None)
    let std: [(Vec3, Option<usize>); 6] = match j.joint_type {
        JointType::Weld => [
            (x, None),
            (y, None),
            (z, None),
            (x, None),
            (y, None),
            (z, None),
        ],
        JointType::Pin => [
            (z, Some(0)),
            (x, None),
            (y, None),
            (x, None),
            (y, None),
            (z, None),
        ],
        JointType::Slider => [
            (x, None),
            (y, None),
            (z, None),
            (x, Some(0)),
            (y, None),
            (z, None),
        ],
        JointType::Universal => [
            (x, Some(0)),
            (y, Some(1)),
            (z, None),
            (x, None),
            (y, None),
            (z, None),
        ],
        JointType::Gimbal => [
            (x, Some(0)),
            (y, Some(1)),
            (z, Some(2)),
            (x, None),
            (y, None),
            (z, None),
        ],
        JointType::Planar => [
            (z, Some(0)),
            (x, None),
            (y, None),
            (x, Some(1)),
            (y, Some(2)),
            (z, None),
        ],
        JointType::Ball => [
            (x, Some(0)),
            (y, Some(1)),
            (z, Some(2)),
            (x, None),
            (y, None),
            (z, None),
        ],
        JointType::Free => [
            (x, Some(0)),
            (y, Some(1)),
            (z, Some(2)),
            (x, Some(3)),
            (y, Some(4)),
            (z, Some(5)),
        ],
        JointType::Custom => return None,
    };
    let n = std.iter().filter(|(_, c)| c.is_some()).count();
    if j.coordinates.len() != n {
        return None;
    }
    for (ax, (a, c)) in j.transform.axes.iter().zip(std) {
        if ax.axis != a {
            return None;
        }
        match c {
            Some(k) => {
                if ax.coordinate != Some(j.coordinates[k]) || !ax.function.is_identity() {
                    return None;
                }
            }
            None => {
                if ax.coordinate.is_some() || ax.function != Function::Constant(0.0) {
                    return None;
                }
            }
        }
    }
    Some(class)
}

fn offset_frame(w: &mut Xml, name: &str, parent: &str, x: &Transform) {
    w.open(&format!("PhysicalOffsetFrame name=\"{}\"", esc(name)));
    w.leaf("socket_parent", parent);
    w.leaf("translation", &vec3(&x.p));
    w.leaf("orientation", &nums(&to_body_fixed_xyz(&x.r)));
    w.close("PhysicalOffsetFrame");
}

fn joint(w: &mut Xml, model: &Model, j: &Joint) {
    let class = specific_class(j).unwrap_or("CustomJoint");
    let parent_name = &model.body(j.parent).name;
    let child_name = &model.body(j.child).name;
    let pf = format!("{parent_name}_offset");
    let mut cf = format!("{child_name}_offset");
    if cf == pf {
        cf.push_str("_child");
    }
    w.open(&format!("{class} name=\"{}\"", esc(&j.name)));
    w.leaf("socket_parent_frame", &esc(&pf));
    w.leaf("socket_child_frame", &esc(&cf));
    if j.coordinates.is_empty() {
        w.empty("coordinates");
    } else {
        w.open("coordinates");
        for &c in &j.coordinates {
            let co = model.coordinate(c);
            w.open(&format!("Coordinate name=\"{}\"", esc(&co.name)));
            w.leaf("default_value", &num(co.default_value));
            w.leaf("default_speed_value", &num(co.default_speed));
            w.leaf("range", &nums(&co.range));
            w.leaf("clamped", if co.clamped { "true" } else { "false" });
            w.leaf("locked", if co.locked { "true" } else { "false" });
            match &co.prescribed {
                Some(f) => {
                    w.open("prescribed_function");
                    function(w, f, None);
                    w.close("prescribed_function");
                    w.leaf("prescribed", "true");
                }
                None => {
                    w.empty("prescribed_function");
                    w.leaf("prescribed", "false");
                }
            }
            w.close("Coordinate");
        }
        w.close("coordinates");
    }
    w.open("frames");
    offset_frame(w, &pf, &frame_path(model, j.parent), &j.parent_from_f);
    offset_frame(w, &cf, &frame_path(model, j.child), &j.child_from_m);
    w.close("frames");
    if class == "CustomJoint" {
        w.open("SpatialTransform");
        for (i, ax) in j.transform.axes.iter().enumerate() {
            w.open(&format!(
                "TransformAxis name=\"{}\"",
                crate::doc::TRANSFORM_AXIS_NAMES[i]
            ));
            match ax.coordinate {
                Some(c) => w.leaf("coordinates", &esc(&model.coordinate(c).name)),
                None => w.leaf("coordinates", ""),
            }
            w.leaf("axis", &vec3(&ax.axis));
            function(w, &ax.function, Some("function"));
            w.close("TransformAxis");
        }
        w.close("SpatialTransform");
    }
    w.close(class);
}

fn geometry_path(w: &mut Xml, model: &Model, p: &GeometryPath) {
    w.open("GeometryPath name=\"path\"");
    w.open("PathPointSet");
    w.open("objects");
    for pt in &p.points {
        match pt {
            PathPoint::Fixed {
                name,
                body,
                location,
            } => {
                w.open(&format!("PathPoint name=\"{}\"", esc(name)));
                w.leaf("socket_parent_frame", &frame_path(model, *body));
                w.leaf("location", &vec3(location));
                w.close("PathPoint");
            }
            PathPoint::Conditional {
                name,
                body,
                location,
                coordinate,
                range,
            } => {
                w.open(&format!("ConditionalPathPoint name=\"{}\"", esc(name)));
                w.leaf("socket_parent_frame", &frame_path(model, *body));
                w.leaf("location", &vec3(location));
                w.leaf("socket_coordinate", &coord_path(model, *coordinate));
                w.leaf("range", &nums(range));
                w.close("ConditionalPathPoint");
            }
            PathPoint::Moving {
                name,
                body,
                components,
                default,
            } => {
                w.open(&format!("MovingPathPoint name=\"{}\"", esc(name)));
                w.leaf("socket_parent_frame", &frame_path(model, *body));
                // OpenSim: all three functions must depend on the same coordinate.
                let coord = components.iter().flatten().map(|(c, _)| *c).next();
                if let Some(c) = coord {
                    let cp = coord_path(model, c);
                    for s in [
                        "socket_x_coordinate",
                        "socket_y_coordinate",
                        "socket_z_coordinate",
                    ] {
                        w.leaf(s, &cp);
                    }
                }
                for (i, tag) in ["x_location", "y_location", "z_location"]
                    .iter()
                    .enumerate()
                {
                    w.open(tag);
                    match &components[i] {
                        Some((_, f)) => function(w, f, None),
                        None => function(w, &Function::Constant(default[i]), None),
                    }
                    w.close(tag);
                }
                w.close("MovingPathPoint");
            }
        }
    }
    w.close("objects");
    w.empty("groups");
    w.close("PathPointSet");
    w.open("PathWrapSet");
    if p.wraps.is_empty() {
        w.empty("objects");
    } else {
        w.open("objects");
        for (k, pw) in p.wraps.iter().enumerate() {
            w.open(&format!("PathWrap name=\"pathwrap{}\"", k + 1));
            w.leaf("wrap_object", &esc(&model.wrap_object(pw.wrap_object).name));
            w.leaf("method", pw.method.opensim_name());
            w.leaf("range", &format!("{} {}", pw.range[0], pw.range[1]));
            w.close("PathWrap");
        }
        w.close("objects");
    }
    w.empty("groups");
    w.close("PathWrapSet");
    w.close("GeometryPath");
}

/// Writes a function element; `prop` is the property name for the named form
/// (`<SimmSpline name="function">`), `None` for the wrapped form.
/// Knots per interval used to write a natural cubic spline, which OpenSim 4 cannot represent
/// (it reads `NaturalCubicSpline` as a SimmSpline): the exporter writes a SimmSpline through
/// the natural spline sampled this densely; the curve then differs by ~1e-7 of its range
/// (tested in export_round_trip.rs).
const NATURAL_SPLINE_SUBDIVISION: usize = 32;

fn function(w: &mut Xml, f: &Function, prop: Option<&str>) {
    if let Function::Spline(sp) = f
        && sp.kind() == SplineKind::Natural
        && sp.x().len() >= 2
    {
        let x = sp.x();
        let mut xs = Vec::with_capacity((x.len() - 1) * NATURAL_SPLINE_SUBDIVISION + 1);
        for k in 0..x.len() - 1 {
            for j in 0..NATURAL_SPLINE_SUBDIVISION {
                xs.push(x[k] + (x[k + 1] - x[k]) * j as f64 / NATURAL_SPLINE_SUBDIVISION as f64);
            }
        }
        xs.push(x[x.len() - 1]);
        let ys: Vec<f64> = xs.iter().map(|&v| f.value(v)).collect();
        let head = match prop {
            Some(p) => format!("SimmSpline name=\"{p}\""),
            None => "SimmSpline".to_string(),
        };
        w.open(&head);
        w.leaf("x", &nums(&xs));
        w.leaf("y", &nums(&ys));
        w.close("SimmSpline");
        return;
    }
    let tag = f.type_name();
    let head = match prop {
        Some(p) => format!("{tag} name=\"{p}\""),
        None => tag.to_string(),
    };
    w.open(&head);
    match f {
        Function::Constant(v) => w.leaf("value", &num(*v)),
        Function::Linear { slope, intercept } => {
            w.leaf("coefficients", &nums(&[*slope, *intercept]))
        }
        Function::Spline(s) => {
            w.leaf("x", &nums(s.x()));
            w.leaf("y", &nums(s.y()));
        }
        Function::PiecewiseLinear(p) => {
            w.leaf("x", &nums(p.x()));
            w.leaf("y", &nums(p.y()));
        }
        Function::PiecewiseConstant { x, y } => {
            w.leaf("x", &nums(x));
            w.leaf("y", &nums(y));
        }
        Function::Polynomial(c) => w.leaf("coefficients", &nums(c)),
        Function::Multiplier { scale, inner } => {
            w.open("function");
            function(w, inner, None);
            w.close("function");
            w.leaf("scale", &num(*scale));
        }
    }
    w.close(tag);
}

/// Shortest round-trip decimal text of `v` (`inf`, `-inf`, `NaN` for non-finite values).
/// Appends `v` in shortest round-trip form: fixed notation for magnitudes in [1e-5, 1e16)
/// (and zero), exponent form otherwise, `NaN`/`inf`/`-inf` (OpenSim reads all of these).
fn push_num(s: &mut String, v: f64) {
    let a = v.abs();
    if !v.is_finite() || a == 0.0 || (1e-5..1e16).contains(&a) {
        talus_text::push_fixed(s, v);
    } else {
        talus_text::push_exp(s, v);
    }
}

fn num(v: f64) -> String {
    let mut s = String::with_capacity(24);
    push_num(&mut s, v);
    s
}

fn nums(v: &[f64]) -> String {
    let mut s = String::with_capacity(24 * v.len());
    for (i, x) in v.iter().enumerate() {
        if i > 0 {
            s.push(' ');
        }
        push_num(&mut s, *x);
    }
    s
}

fn vec3(v: &Vec3) -> String {
    nums(&[v.x, v.y, v.z])
}

fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            _ => o.push(c),
        }
    }
    o
}

/// A minimal indenting XML writer (tabs, like OpenSim).
#[derive(Default)]
struct Xml {
    out: String,
    depth: usize,
}

impl Xml {
    fn indent(&mut self) {
        for _ in 0..self.depth {
            self.out.push('\t');
        }
    }
    fn line(&mut self, s: &str) {
        self.indent();
        self.out.push_str(s);
        self.out.push('\n');
    }
    fn open(&mut self, head: &str) {
        self.indent();
        self.push3("<", head, ">\n");
        self.depth += 1;
    }
    fn close(&mut self, tag: &str) {
        self.depth = self.depth.saturating_sub(1);
        self.indent();
        self.push3("</", tag, ">\n");
    }
    fn empty(&mut self, tag: &str) {
        self.indent();
        self.push3("<", tag, " />\n");
    }
    fn leaf(&mut self, tag: &str, text: &str) {
        self.indent();
        self.push3("<", tag, ">");
        self.out.push_str(text);
        self.push3("</", tag, ">\n");
    }
    fn push3(&mut self, a: &str, b: &str, c: &str) {
        self.out.push_str(a);
        self.out.push_str(b);
        self.out.push_str(c);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_round_trip_exactly() {
        for v in [
            0.0,
            -0.0,
            1.0,
            0.1,
            -9.80665,
            1e-20,
            1.2345678901234567e-7,
            std::f64::consts::PI,
            6.02e23,
            f64::MIN_POSITIVE,
            f64::MAX,
        ] {
            let t = num(v);
            let back: f64 = t.parse().unwrap();
            assert_eq!(back.to_bits(), v.to_bits(), "{v} -> {t}");
        }
        assert_eq!(num(f64::INFINITY).parse::<f64>().unwrap(), f64::INFINITY);
        assert_eq!(
            num(f64::NEG_INFINITY).parse::<f64>().unwrap(),
            f64::NEG_INFINITY
        );
    }

    /// Measures the error of the exported polynomial law (see [`polynomial_law_curve`]).
    #[test]
    fn polynomial_law_curve_error() {
        let mut worst = [0.0f64; 2];
        let mut worst_poly = 0.0f64;
        for beyond in [YieldRegion::Plateau, YieldRegion::Linear] {
            for eps_nom in [0.03, 0.06, 0.1, 0.15] {
                for a0 in [0.0, 0.1, 0.25, 0.5] {
                    for a1 in [1.0, 1.5, 2.0, 3.0] {
                        let law = LigamentLaw::Polynomial {
                            nominal_force: 1.0,
                            nominal_strain: eps_nom,
                            a0,
                            a1,
                            beyond,
                        };
                        let f = polynomial_law_curve(eps_nom, a0, a1, beyond);
                        // the quartic written as a PolynomialFunction in s = L/L0
                        let c4 = (a1 + a0 - 2.0) / 2.0;
                        let c2 = 1.0 - a0 - c4;
                        let e = eps_nom;
                        // T = a0 (s-1)/e + c2 (s-1)^2/e^2 + c4 (s-1)^4/e^4, expanded in s
                        let p4 = c4 / e.powi(4);
                        let poly = Function::Polynomial(vec![
                            p4,
                            -4.0 * p4,
                            6.0 * p4 + c2 / (e * e),
                            -4.0 * p4 - 2.0 * c2 / (e * e) + a0 / e,
                            p4 + c2 / (e * e) - a0 / e,
                        ]);
                        let n = 30_000;
                        for i in 1..=n {
                            let x = 3.0 * i as f64 / n as f64;
                            let s = 1.0 + x * eps_nom;
                            let want = law.tension(x * eps_nom);
                            let k = if beyond == YieldRegion::Plateau { 0 } else { 1 };
                            worst[k] = worst[k].max((f.value(s) - want).abs());
                            if x <= 1.0 {
                                worst_poly = worst_poly.max((poly.value(s) - want).abs());
                            }
                        }
                    }
                }
            }
        }
        eprintln!(
            "polynomial law as SimmSpline: max error {:.3e} F_nom (plateau), {:.3e} F_nom (linear); as PolynomialFunction for x <= 1: {:.3e} F_nom",
            worst[0], worst[1], worst_poly
        );
        // Bounds quoted in polynomial_law_curve's documentation.
        assert!(worst[0] < 5e-8, "plateau {}", worst[0]);
        assert!(worst[1] < 5e-8, "linear {}", worst[1]);
        assert!(worst_poly < 2e-9, "polynomial {worst_poly}");
    }
}
