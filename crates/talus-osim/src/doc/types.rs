//! Public data types of the typed `.osim` reading (see [`crate::doc`]).
//!
//! All quantities are stored exactly as the file gives them (OpenSim files are SI: metres,
//! kilograms, kg·m², newtons, radians), after the conversions OpenSim 4's XML updater applies to
//! 3.x documents (see [`crate::doc`] for the list).

/// One OpenSim document, normalised to OpenSim 4 semantics.
#[derive(Debug, Clone, PartialEq)]
pub struct OsimDocument {
    /// The path given to [`OsimDocument::from_str`] or [`OsimDocument::read`], used in messages.
    pub display_path: String,
    /// `Version` attribute of `<OpenSimDocument>` (e.g. 20303, 30000, 40000, 40600).
    pub version: u32,
    /// `true` when the document was read with the 3.x layout (joints inside bodies).
    pub legacy_layout: bool,
    /// `name` attribute of `<Model>`.
    pub name: String,
    /// `<credits>` text (trimmed), if present.
    pub credits: Option<String>,
    /// `<publications>` text (trimmed), if present.
    pub publications: Option<String>,
    /// `<length_units>` text (e.g. "meters"), if present.
    pub length_units: Option<String>,
    /// `<force_units>` text (e.g. "N"), if present.
    pub force_units: Option<String>,
    /// Gravity vector in ground, m/s². OpenSim's default (0, -9.80665, 0) when absent.
    pub gravity: [f64; 3],
    /// The ground frame (3.x: the body named `ground`).
    pub ground: Ground,
    /// Bodies in file order (without ground).
    pub bodies: Vec<Body>,
    /// Joints in file order (3.x: in the order of their child bodies).
    pub joints: Vec<Joint>,
    /// Markers in file order.
    pub markers: Vec<Marker>,
    /// Supported constraints in file order (others are in `warnings`).
    pub constraints: Vec<CoordinateCouplerConstraint>,
    /// Every force: the `ForceSet`'s in file order, then those declared under `<components>`
    /// (depth first).
    pub forces: Vec<Force>,
    /// How many of `forces` (the first ones) are the `ForceSet`'s.
    pub force_set_len: usize,
    /// Everything read but not modelled by talus, and suspicious but legal data.
    pub warnings: Vec<Warning>,
}

/// The ground frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Ground {
    /// Name (always `ground` in OpenSim models).
    pub name: String,
    /// Wrap objects fixed to ground.
    pub wrap_objects: Vec<WrapObject>,
}

/// A rigid body (`<Body>`).
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Body name.
    pub name: String,
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in the body frame, m.
    pub mass_center: [f64; 3],
    /// Inertia about the centre of mass in body axes, kg·m², ordered
    /// `[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]` (OpenSim's order). 3.x `inertia_xx`.. fields are
    /// converted like OpenSim does: missing diagonal terms are 1, missing products 0, and each
    /// value is rounded to 6 significant digits (OpenSim writes them through a default
    /// `std::ostream`).
    pub inertia: [f64; 6],
    /// Wrap objects fixed to this body.
    pub wrap_objects: Vec<WrapObject>,
    /// 1-based line of the `<Body>` element.
    pub line: u32,
}

/// Geometry of a wrap object.
#[derive(Debug, Clone, PartialEq)]
pub enum WrapShape {
    /// `WrapCylinder`: radius and length, m (axis along the wrap frame's z).
    Cylinder {
        /// Radius, m.
        radius: f64,
        /// Length, m.
        length: f64,
    },
    /// `WrapEllipsoid`: semi-axis lengths, m.
    Ellipsoid {
        /// Semi-axes along x, y, z of the wrap frame, m.
        dimensions: [f64; 3],
    },
    /// `WrapSphere`: radius, m.
    Sphere {
        /// Radius, m.
        radius: f64,
    },
    /// `WrapTorus`: inner and outer radius, m.
    Torus {
        /// Inner radius, m.
        inner_radius: f64,
        /// Outer radius, m.
        outer_radius: f64,
    },
}

impl WrapShape {
    /// The XML element (OpenSim class) name, e.g. `WrapCylinder`.
    pub fn element_name(&self) -> &'static str {
        match self {
            WrapShape::Cylinder { .. } => "WrapCylinder",
            WrapShape::Ellipsoid { .. } => "WrapEllipsoid",
            WrapShape::Sphere { .. } => "WrapSphere",
            WrapShape::Torus { .. } => "WrapTorus",
        }
    }
}

/// A wrap object (`WrapCylinder`, `WrapEllipsoid`, `WrapSphere`, `WrapTorus`). talus wraps paths
/// over cylinders, spheres and ellipsoids; a `WrapTorus` is kept but not applied (it produces a
/// [`Warning`]).
#[derive(Debug, Clone, PartialEq)]
pub struct WrapObject {
    /// Name (referenced by [`PathWrap::wrap_object`]).
    pub name: String,
    /// Body (or ground) the object is fixed to.
    pub body: String,
    /// Shape and dimensions.
    pub shape: WrapShape,
    /// Origin of the wrap frame in the body frame, m.
    pub translation: [f64; 3],
    /// Orientation of the wrap frame: XYZ body-fixed Euler angles, rad.
    pub xyz_body_rotation: [f64; 3],
    /// Quadrant restriction as written (`Unassigned`, `+x`, `-y`, `all`, ...).
    pub quadrant: String,
    /// `active` flag (default true).
    pub active: bool,
    /// 1-based line of the element.
    pub line: u32,
}

/// The type of a joint, as named by its XML element.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum JointType {
    /// `WeldJoint` (0 coordinates).
    Weld,
    /// `PinJoint` (1 rotation about the joint frame's z).
    Pin,
    /// `SliderJoint` (1 translation along the joint frame's x).
    Slider,
    /// `UniversalJoint` (rotations about x then y).
    Universal,
    /// `BallJoint` (XYZ body-fixed rotations).
    Ball,
    /// `GimbalJoint` (XYZ body-fixed rotations).
    Gimbal,
    /// `PlanarJoint` (rotation about z, translations along x, y).
    Planar,
    /// `FreeJoint` (XYZ body-fixed rotations, then x, y, z translations).
    Free,
    /// `CustomJoint` (see [`SpatialTransform`]).
    Custom,
}

impl JointType {
    /// The XML element name of this joint type.
    pub fn element_name(self) -> &'static str {
        match self {
            JointType::Weld => "WeldJoint",
            JointType::Pin => "PinJoint",
            JointType::Slider => "SliderJoint",
            JointType::Universal => "UniversalJoint",
            JointType::Ball => "BallJoint",
            JointType::Gimbal => "GimbalJoint",
            JointType::Planar => "PlanarJoint",
            JointType::Free => "FreeJoint",
            JointType::Custom => "CustomJoint",
        }
    }

    /// The joint type for an XML element name, if talus knows it.
    pub fn from_element_name(name: &str) -> Option<JointType> {
        Some(match name {
            "WeldJoint" => JointType::Weld,
            "PinJoint" => JointType::Pin,
            "SliderJoint" => JointType::Slider,
            "UniversalJoint" => JointType::Universal,
            "BallJoint" => JointType::Ball,
            "GimbalJoint" => JointType::Gimbal,
            "PlanarJoint" => JointType::Planar,
            "FreeJoint" => JointType::Free,
            "CustomJoint" => JointType::Custom,
            _ => return None,
        })
    }

    /// Motion types of the coordinates a fixed-structure joint has, in order; `None` for
    /// `CustomJoint` (its coordinates come from the spatial transform).
    pub fn fixed_motion_types(self) -> Option<&'static [MotionType]> {
        use MotionType::{Rotational as R, Translational as T};
        Some(match self {
            JointType::Weld => &[],
            JointType::Pin => &[R],
            JointType::Slider => &[T],
            JointType::Universal => &[R, R],
            JointType::Ball | JointType::Gimbal => &[R, R, R],
            JointType::Planar => &[R, T, T],
            JointType::Free => &[R, R, R, T, T, T],
            JointType::Custom => return None,
        })
    }
}

/// One side of a joint: a frame given as an offset from a body (OpenSim 4's `PhysicalOffsetFrame`).
#[derive(Debug, Clone, PartialEq)]
pub struct JointFrame {
    /// Name of the frame the joint's socket names (offset frame name, or the body's own name
    /// when the socket connects to the body directly). 3.x joints get OpenSim's generated names
    /// `<body>_offset`.
    pub frame_name: String,
    /// Body (or ground) the frame is fixed to.
    pub body: String,
    /// Origin of the frame in the body frame, m.
    pub translation: [f64; 3],
    /// Orientation of the frame in the body frame: XYZ body-fixed Euler angles, rad, exactly as
    /// stored (only recomputed when offset frames are chained).
    pub orientation: [f64; 3],
}

/// Kind of motion a coordinate produces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MotionType {
    /// Rotation, rad.
    Rotational,
    /// Translation, m.
    Translational,
    /// Nonlinear or scaled combination (e.g. the knee's translation splines alone).
    Coupled,
    /// Not determinable (coordinate used by no transform axis).
    Undefined,
}

/// A generalized coordinate (`<Coordinate>`).
#[derive(Debug, Clone, PartialEq)]
pub struct Coordinate {
    /// Name.
    pub name: String,
    /// Motion type inferred like OpenSim 4 does (from the joint type, or for a `CustomJoint` from
    /// the transform axes using it: an axis with a `LinearFunction` of slope ±1 makes it
    /// rotational/translational, any other function makes it coupled unless a pure axis exists).
    pub motion_type: MotionType,
    /// The explicit `<motion_type>` of the file (3.x), if present. A disagreement with
    /// `motion_type` also produces a [`Warning`], as OpenSim does.
    pub motion_type_in_file: Option<MotionType>,
    /// Default value, rad or m (default 0).
    pub default_value: f64,
    /// Default speed, rad/s or m/s (default 0).
    pub default_speed_value: f64,
    /// `[min, max]`, rad or m (OpenSim default `[-10, 10]`).
    pub range: [f64; 2],
    /// Whether the value is clamped to `range`.
    pub clamped: bool,
    /// Whether the coordinate is locked at its value.
    pub locked: bool,
    /// Whether `prescribed_function` drives the coordinate.
    pub prescribed: bool,
    /// Function of time prescribing the coordinate, if given.
    pub prescribed_function: Option<Function>,
    /// 1-based line of the element (0 for coordinates OpenSim creates implicitly).
    pub line: u32,
}

/// A 1-D function of OpenSim's `Function` family. Abscissae and ordinates keep the file's units.
#[derive(Debug, Clone, PartialEq)]
pub enum Function {
    /// `Constant`: `f(x) = value`.
    Constant {
        /// The value.
        value: f64,
    },
    /// `LinearFunction` with `coefficients = [slope, intercept]`: `f(x) = slope·x + intercept`.
    Linear {
        /// Slope (first coefficient).
        slope: f64,
        /// Intercept (second coefficient).
        intercept: f64,
    },
    /// `SimmSpline` (OpenSim's natural cubic spline variant), knots `x`, values `y`.
    SimmSpline {
        /// Knots, strictly as stored.
        x: Vec<f64>,
        /// Values at the knots.
        y: Vec<f64>,
    },
    /// `NaturalCubicSpline`, knots `x`, values `y`.
    NaturalCubicSpline {
        /// Knots.
        x: Vec<f64>,
        /// Values.
        y: Vec<f64>,
    },
    /// `GCVSpline`: `half_order` (degree = 2·half_order − 1), knots `x`, values `y`.
    GcvSpline {
        /// Half order as stored (`half_order` element).
        half_order: u32,
        /// Knots.
        x: Vec<f64>,
        /// Values.
        y: Vec<f64>,
    },
    /// `PiecewiseLinearFunction`.
    PiecewiseLinear {
        /// Knots.
        x: Vec<f64>,
        /// Values.
        y: Vec<f64>,
    },
    /// `PiecewiseConstantFunction`.
    PiecewiseConstant {
        /// Knots.
        x: Vec<f64>,
        /// Values.
        y: Vec<f64>,
    },
    /// `PolynomialFunction` (or `Polynomial`): coefficients from the highest power to the constant.
    Polynomial {
        /// Coefficients, highest order first.
        coefficients: Vec<f64>,
    },
    /// `MultiplierFunction`: `f(x) = scale · inner(x)`.
    Multiplier {
        /// Scale factor.
        scale: f64,
        /// The scaled function.
        function: Box<Function>,
    },
}

impl Function {
    /// OpenSim class name of this function (e.g. `"SimmSpline"`).
    pub fn type_name(&self) -> &'static str {
        match self {
            Function::Constant { .. } => "Constant",
            Function::Linear { .. } => "LinearFunction",
            Function::SimmSpline { .. } => "SimmSpline",
            Function::NaturalCubicSpline { .. } => "NaturalCubicSpline",
            Function::GcvSpline { .. } => "GCVSpline",
            Function::PiecewiseLinear { .. } => "PiecewiseLinearFunction",
            Function::PiecewiseConstant { .. } => "PiecewiseConstantFunction",
            Function::Polynomial { .. } => "PolynomialFunction",
            Function::Multiplier { .. } => "MultiplierFunction",
        }
    }
}

/// Name of one of the six axes of a [`SpatialTransform`].
pub const TRANSFORM_AXIS_NAMES: [&str; 6] = [
    "rotation1",
    "rotation2",
    "rotation3",
    "translation1",
    "translation2",
    "translation3",
];

/// One `TransformAxis` of a `CustomJoint`.
#[derive(Debug, Clone, PartialEq)]
pub struct TransformAxis {
    /// `rotation1`..`rotation3`, `translation1`..`translation3`.
    pub name: String,
    /// Coordinates the function takes as arguments (empty for a constant axis).
    pub coordinates: Vec<String>,
    /// Axis direction in the joint's parent frame, as stored (not normalised).
    pub axis: [f64; 3],
    /// Angle (rad) or displacement (m) along the axis as a function of the coordinates
    /// (OpenSim default `Constant(0)` when the file gives none).
    pub function: Function,
    /// 1-based line of the element (0 for an axis absent from the file).
    pub line: u32,
}

/// The six transform axes of a `CustomJoint`: three rotations then three translations.
#[derive(Debug, Clone, PartialEq)]
pub struct SpatialTransform {
    /// `[rotation1, rotation2, rotation3, translation1, translation2, translation3]`.
    pub axes: [TransformAxis; 6],
}

/// A joint, normalised to OpenSim 4 semantics.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Name.
    pub name: String,
    /// Type.
    pub joint_type: JointType,
    /// Frame on the parent body.
    pub parent: JointFrame,
    /// Frame on the child body.
    pub child: JointFrame,
    /// Coordinates in OpenSim's order (for a `CustomJoint`: order of first use in the transform).
    pub coordinates: Vec<Coordinate>,
    /// The spatial transform, for `CustomJoint` only.
    pub spatial_transform: Option<SpatialTransform>,
    /// 1-based line of the joint element.
    pub line: u32,
}

/// A marker (`<Marker>`).
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    /// Name.
    pub name: String,
    /// Body (or ground) the marker is fixed to.
    pub body: String,
    /// Location in the body frame, m (converted from the socket's frame if it is an offset frame).
    pub location: [f64; 3],
    /// `fixed` flag (not moved by marker placement).
    pub fixed: bool,
    /// 1-based line.
    pub line: u32,
}

/// `CoordinateCouplerConstraint`: `dependent = scale_factor · f(independent...)`.
#[derive(Debug, Clone, PartialEq)]
pub struct CoordinateCouplerConstraint {
    /// Name.
    pub name: String,
    /// Whether the constraint is enforced (3.x `isDisabled` negated).
    pub is_enforced: bool,
    /// Independent coordinate names, in order.
    pub independent_coordinate_names: Vec<String>,
    /// Dependent coordinate name.
    pub dependent_coordinate_name: String,
    /// The coupling function.
    pub coupled_coordinates_function: Function,
    /// Scale factor (default 1).
    pub scale_factor: f64,
    /// 1-based line.
    pub line: u32,
}

/// A force of the `ForceSet`.
#[derive(Debug, Clone, PartialEq)]
pub enum Force {
    /// Any muscle (element name containing `Muscle`).
    Muscle(Muscle),
    /// `Ligament`.
    Ligament(Ligament),
    /// `Blankevoort1991Ligament`.
    Blankevoort(BlankevoortLigament),
    /// `PathActuator`.
    PathActuator(PathActuator),
    /// `PathSpring`.
    PathSpring(PathSpring),
    /// `SpringGeneralizedForce` or `CoordinateLimitForce`: a generalized force on one
    /// coordinate.
    Coordinate(CoordinateForce),
    /// `PointToPointSpring`.
    PointSpring(PointToPointSpring),
    /// `PrescribedForce` (boxed: nine functions).
    Prescribed(Box<PrescribedForce>),
    /// Any other force, kept by type and name only.
    Unsupported(UnsupportedForce),
}

impl Force {
    /// Name of the force.
    pub fn name(&self) -> &str {
        match self {
            Force::Muscle(m) => &m.name,
            Force::Ligament(l) => &l.name,
            Force::Blankevoort(l) => &l.name,
            Force::PathActuator(a) => &a.name,
            Force::PathSpring(s) => &s.name,
            Force::Coordinate(c) => &c.name,
            Force::PointSpring(p) => &p.name,
            Force::Prescribed(p) => &p.name,
            Force::Unsupported(u) => &u.name,
        }
    }

    /// XML element name (OpenSim class) of the force.
    pub fn type_name(&self) -> &str {
        match self {
            Force::Muscle(m) => &m.muscle_type,
            Force::Ligament(_) => "Ligament",
            Force::Blankevoort(_) => "Blankevoort1991Ligament",
            Force::PathActuator(_) => "PathActuator",
            Force::PathSpring(_) => "PathSpring",
            Force::Coordinate(c) => c.params.type_name(),
            Force::PointSpring(_) => "PointToPointSpring",
            Force::Prescribed(_) => "PrescribedForce",
            Force::Unsupported(u) => &u.force_type,
        }
    }

    /// The geometry path of a path-based force.
    pub fn path(&self) -> Option<&GeometryPath> {
        match self {
            Force::Muscle(m) => Some(&m.path),
            Force::Ligament(l) => Some(&l.path),
            Force::Blankevoort(l) => Some(&l.path),
            Force::PathActuator(a) => Some(&a.path),
            Force::PathSpring(s) => Some(&s.path),
            Force::Coordinate(_)
            | Force::PointSpring(_)
            | Force::Prescribed(_)
            | Force::Unsupported(_) => None,
        }
    }
}

/// A generalized force on one coordinate (SpringGeneralizedForce, CoordinateLimitForce,
/// ExpressionBasedCoordinateForce), its properties as written (OpenSim's units:
/// `CoordinateLimitForce`'s limits and transition in degrees, stiffness and damping per
/// degree, for a rotational coordinate).
#[derive(Debug, Clone, PartialEq)]
pub struct CoordinateForce {
    /// Name.
    pub name: String,
    /// `appliesForce`.
    pub applies_force: bool,
    /// The coordinate's name.
    pub coordinate: String,
    /// The type's properties.
    pub params: CoordinateForceParams,
    /// 1-based line.
    pub line: u32,
}

/// The properties of a [`CoordinateForce`] (OpenSim's defaults where absent).
#[derive(Debug, Clone, PartialEq)]
pub enum CoordinateForceParams {
    /// `SpringGeneralizedForce` (defaults 0).
    Spring {
        /// `stiffness`.
        stiffness: f64,
        /// `rest_length`.
        rest_length: f64,
        /// `viscosity`.
        viscosity: f64,
    },
    /// `CoordinateLimitForce` (defaults: stiffnesses 1, limits 0, damping 0.001,
    /// transition 0.1).
    Limit {
        /// `upper_stiffness`.
        upper_stiffness: f64,
        /// `upper_limit`.
        upper_limit: f64,
        /// `lower_stiffness`.
        lower_stiffness: f64,
        /// `lower_limit`.
        lower_limit: f64,
        /// `damping`.
        damping: f64,
        /// `transition`.
        transition: f64,
    },
    /// `ExpressionBasedCoordinateForce` (default expression `0.0`; checked by
    /// `talus_model::expression::Expr::parse`).
    Expression {
        /// `expression`.
        expression: String,
    },
}

impl CoordinateForceParams {
    /// The OpenSim class.
    pub fn type_name(&self) -> &'static str {
        match self {
            CoordinateForceParams::Spring { .. } => "SpringGeneralizedForce",
            CoordinateForceParams::Limit { .. } => "CoordinateLimitForce",
            CoordinateForceParams::Expression { .. } => "ExpressionBasedCoordinateForce",
        }
    }
}

/// A `PointToPointSpring`: tension `stiffness (d - rest_length)` between two points (OpenSim's
/// defaults: stiffness 1, rest length 0).
#[derive(Debug, Clone, PartialEq)]
pub struct PointToPointSpring {
    /// Name.
    pub name: String,
    /// `appliesForce`.
    pub applies_force: bool,
    /// First body and the point in it (m, in the body's frame).
    pub body1: String,
    /// `point1` in `body1`.
    pub point1: [f64; 3],
    /// Second body.
    pub body2: String,
    /// `point2` in `body2`.
    pub point2: [f64; 3],
    /// N/m.
    pub stiffness: f64,
    /// m.
    pub rest_length: f64,
    /// 1-based line.
    pub line: u32,
}

/// A `PrescribedForce`: a force (at a point) and a torque on a frame, each component a
/// function of time; a `FunctionSet` that does not hold 3 functions is not applied (as
/// OpenSim).
#[derive(Debug, Clone, PartialEq)]
pub struct PrescribedForce {
    /// Name.
    pub name: String,
    /// `appliesForce`.
    pub applies_force: bool,
    /// The body of the frame (`socket_frame`, 3.x `body`).
    pub body: String,
    /// The frame's origin in the body (m).
    pub frame_translation: [f64; 3],
    /// The frame's orientation in the body (XYZ body-fixed angles, rad).
    pub frame_orientation: [f64; 3],
    /// `pointIsGlobal` (default false): the point is in ground, else in the frame.
    pub point_is_global: bool,
    /// `forceIsGlobal` (default true): force and torque in ground, else in the frame.
    pub force_is_global: bool,
    /// `forceFunctions` (N).
    pub force: Option<[Function; 3]>,
    /// `pointFunctions` (m); the frame's origin without them.
    pub point: Option<[Function; 3]>,
    /// `torqueFunctions` (N m).
    pub torque: Option<[Function; 3]>,
    /// 1-based line.
    pub line: u32,
}

/// A force talus does not model.
#[derive(Debug, Clone, PartialEq)]
pub struct UnsupportedForce {
    /// Element name (OpenSim class).
    pub force_type: String,
    /// Name attribute.
    pub name: String,
    /// 1-based line.
    pub line: u32,
}

/// A muscle (any `*Muscle*` force).
#[derive(Debug, Clone, PartialEq)]
pub struct Muscle {
    /// Element name, e.g. `Thelen2003Muscle`.
    pub muscle_type: String,
    /// Name.
    pub name: String,
    /// `appliesForce` (3.x `isDisabled` negated; default true).
    pub applies_force: bool,
    /// The path.
    pub path: GeometryPath,
    /// Maximum isometric force, N (OpenSim default 1000).
    pub max_isometric_force: f64,
    /// Optimal fiber length, m (default 0.1).
    pub optimal_fiber_length: f64,
    /// Tendon slack length, m (default 0.2).
    pub tendon_slack_length: f64,
    /// Pennation angle at optimal fiber length, rad (default 0; 2.x `pennation_angle`).
    pub pennation_angle_at_optimal: f64,
    /// Maximum contraction velocity, optimal fiber lengths per second (default 10).
    pub max_contraction_velocity: f64,
    /// `min_control`, if the file sets one that OpenSim keeps (documents older than 30513 drop a
    /// value of 0, letting the muscle type choose its default).
    pub min_control: Option<f64>,
    /// `max_control`, likewise (older documents drop a value of 1).
    pub max_control: Option<f64>,
    /// All other simple parameters as `(element name, trimmed text)`, in file order.
    pub other_parameters: Vec<(String, String)>,
    /// 1-based line.
    pub line: u32,
}

/// `Ligament`: tension = pcsa_force · f(length / resting_length).
#[derive(Debug, Clone, PartialEq)]
pub struct Ligament {
    /// Name.
    pub name: String,
    /// `appliesForce`.
    pub applies_force: bool,
    /// The path.
    pub path: GeometryPath,
    /// Resting length, m.
    pub resting_length: f64,
    /// Force scale, N.
    pub pcsa_force: f64,
    /// Normalised force–length curve (OpenSim's default SimmSpline when absent, with a warning).
    pub force_length_curve: Function,
    /// 1-based line.
    pub line: u32,
}

/// `Blankevoort1991Ligament` (OpenSim 4): strain `eps = L / slack_length - 1`; spring force
/// `k eps^2 / (2 eps_t)` below the transition strain, `k (eps - eps_t / 2)` above, plus
/// `damping_coefficient` times the strain rate (not modelled by talus: a warning says so).
#[derive(Debug, Clone, PartialEq)]
pub struct BlankevoortLigament {
    /// Name.
    pub name: String,
    /// `appliesForce`.
    pub applies_force: bool,
    /// The path.
    pub path: GeometryPath,
    /// `linear_stiffness` k, N per unit strain (OpenSim default 1).
    pub linear_stiffness: f64,
    /// `transition_strain` eps_t (OpenSim default 0.06).
    pub transition_strain: f64,
    /// `damping_coefficient`, N s per unit strain (OpenSim default 0.003).
    pub damping_coefficient: f64,
    /// `slack_length`, m (OpenSim default 0).
    pub slack_length: f64,
    /// 1-based line.
    pub line: u32,
}

/// `PathActuator`: tension = optimal_force · control.
#[derive(Debug, Clone, PartialEq)]
pub struct PathActuator {
    /// Name.
    pub name: String,
    /// `appliesForce`.
    pub applies_force: bool,
    /// The path.
    pub path: GeometryPath,
    /// Optimal force, N (default 1).
    pub optimal_force: f64,
    /// Minimum control (default −∞).
    pub min_control: f64,
    /// Maximum control (default +∞).
    pub max_control: f64,
    /// 1-based line.
    pub line: u32,
}

/// `PathSpring`: tension = stiffness · (length − resting_length)⁺ · (1 + dissipation · speed).
#[derive(Debug, Clone, PartialEq)]
pub struct PathSpring {
    /// Name.
    pub name: String,
    /// `appliesForce`.
    pub applies_force: bool,
    /// The path.
    pub path: GeometryPath,
    /// Resting length, m (NaN when absent, as OpenSim).
    pub resting_length: f64,
    /// Stiffness, N/m (NaN when absent).
    pub stiffness: f64,
    /// Dissipation, s/m (NaN when absent).
    pub dissipation: f64,
    /// 1-based line.
    pub line: u32,
}

/// A `GeometryPath`.
#[derive(Debug, Clone, PartialEq)]
pub struct GeometryPath {
    /// Path points in order.
    pub points: Vec<PathPoint>,
    /// Wraps in order.
    pub wraps: Vec<PathWrap>,
    /// 1-based line of the `GeometryPath` element.
    pub line: u32,
}

/// A point of a geometry path.
#[derive(Debug, Clone, PartialEq)]
pub struct PathPoint {
    /// Name.
    pub name: String,
    /// Body (or ground) the point is attached to.
    pub body: String,
    /// Type-specific data.
    pub kind: PathPointKind,
    /// 1-based line.
    pub line: u32,
}

/// Location function of one axis of a `MovingPathPoint`.
#[derive(Debug, Clone, PartialEq)]
pub struct MovingAxis {
    /// Coordinate the function takes (`None` when unconnected; OpenSim then evaluates 0).
    pub coordinate: Option<String>,
    /// Location along the axis in the body frame, m, as a function of the coordinate
    /// (default `Constant(0)`).
    pub location: Function,
}

/// Type-specific data of a path point.
#[derive(Debug, Clone, PartialEq)]
pub enum PathPointKind {
    /// `PathPoint`: fixed location in the body frame, m.
    Fixed {
        /// Location, m.
        location: [f64; 3],
    },
    /// `ConditionalPathPoint`: active only while `coordinate` is within `range`.
    Conditional {
        /// Location in the body frame, m.
        location: [f64; 3],
        /// Coordinate name.
        coordinate: String,
        /// Active range `[min, max]` of the coordinate (rad or m).
        range: [f64; 2],
    },
    /// `MovingPathPoint`: each location component is a function of a coordinate (a 3.x
    /// `location` element is ignored, as in OpenSim 4).
    Moving {
        /// x component.
        x: MovingAxis,
        /// y component.
        y: MovingAxis,
        /// z component.
        z: MovingAxis,
    },
}

/// A `PathWrap` entry of a geometry path.
#[derive(Debug, Clone, PartialEq)]
pub struct PathWrap {
    /// Name of the wrap object (exists in the model).
    pub wrap_object: String,
    /// Wrapping method (`hybrid`, `midpoint`, `axial`).
    pub method: String,
    /// Range of path points (1-based, `-1` = all) the wrap applies to.
    pub range: [i32; 2],
    /// 1-based line.
    pub line: u32,
}

/// Something in the file talus reads but does not model, or suspicious but legal data.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Warning {
    /// Element name (OpenSim class), e.g. `WrapCylinder`.
    pub element_type: String,
    /// `name` attribute (empty if none).
    pub name: String,
    /// 1-based line of the element.
    pub line: u32,
    /// What was noticed.
    pub message: String,
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.name.is_empty() {
            write!(
                f,
                "{} (line {}): {}",
                self.element_type, self.line, self.message
            )
        } else {
            write!(
                f,
                "{} '{}' (line {}): {}",
                self.element_type, self.name, self.line, self.message
            )
        }
    }
}

/// Why a document could not be read: file, 1-based line and column, element and message.
/// `line`/`column` are 0 when the error concerns the whole file (e.g. it cannot be opened).
/// Displayed as `path:line:column: <element>: message`, leaving out what is unknown (the line
/// and column of a whole-file error, an empty element), through [`talus_text::printable`] (what the message quotes
/// from the file never reaches a terminal as raw control characters).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub struct OsimError {
    /// Display path of the file.
    pub path: String,
    /// 1-based line (0 if unknown).
    pub line: u32,
    /// 1-based column (0 if unknown).
    pub column: u32,
    /// Element concerned (empty if none).
    pub element: String,
    /// What was wrong or expected.
    pub message: String,
}

impl std::fmt::Display for OsimError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        use talus_text::printable;
        write!(f, "{}", printable(&self.path))?;
        if self.line > 0 {
            write!(f, ":{}:{}", self.line, self.column)?;
        }
        if !self.element.is_empty() {
            write!(f, ": <{}>", printable(&self.element))?;
        }
        write!(f, ": {}", printable(&self.message))
    }
}
