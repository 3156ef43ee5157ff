//! The immutable multibody model and its builder.

use std::collections::HashMap;

use crate::ModelError;
use crate::function::Function;
use crate::spatial::{Mat3, Transform, Vec3};

macro_rules! id_type {
    ($(#[$m:meta])* $name:ident) => {
        $(#[$m])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub struct $name(pub u32);
        impl $name {
            /// The index into the model's array of this entity.
            #[inline]
            pub fn index(self) -> usize {
                self.0 as usize
            }
        }
    };
}
id_type!(
    /// A body; `BodyId(0)` is always ground.
    BodyId
);
id_type!(
    /// A joint; joint `j` moves body `j + 1` (bodies are in topological order).
    JointId
);
id_type!(
    /// A generalized coordinate; its index is its position in q (Simbody's mobility order).
    CoordId
);
id_type!(
    /// A marker.
    MarkerId
);
id_type!(
    /// A ligament (passive path force).
    LigamentId
);
id_type!(
    /// A path actuator (an intrinsic muscle modelled as OpenSim's `PathActuator`).
    ActuatorId
);
id_type!(
    /// A muscle (Hill-type parameters with a path).
    MuscleId
);
id_type!(
    /// A wrap object (index into [`Model::wrap_objects`]).
    WrapId
);

/// A rigid body. Mass properties are in the body frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Name as in the model file.
    pub name: String,
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the body frame (m).
    pub com: Vec3,
    /// Inertia about the centre of mass, in body-frame axes (kg m^2).
    pub inertia: Mat3,
    /// Parent body (None for ground).
    pub parent: Option<BodyId>,
    /// The joint that moves this body (None for ground).
    pub joint: Option<JointId>,
}

/// Whether a coordinate is an angle or a length.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MotionType {
    /// Radians.
    Rotational,
    /// Metres.
    Translational,
    /// OpenSim's "coupled": the coordinate drives a function (unit-less in general).
    Coupled,
}

/// A generalized coordinate.
#[derive(Debug, Clone, PartialEq)]
pub struct Coordinate {
    /// Name.
    pub name: String,
    /// The joint it belongs to.
    pub joint: JointId,
    /// Rotational (rad) or translational (m).
    pub motion_type: MotionType,
    /// Default value (rad or m).
    pub default_value: f64,
    /// Default speed.
    pub default_speed: f64,
    /// Range [min, max].
    pub range: [f64; 2],
    /// Clamped to the range during IK.
    pub clamped: bool,
    /// Locked at its default value.
    pub locked: bool,
    /// Prescribed by a function of time (not solved for).
    pub prescribed: Option<Function>,
}

/// One of the six axes of a [`SpatialTransform`]: `f(q_c)` along or about `axis`.
#[derive(Debug, Clone, PartialEq)]
pub struct TransformAxis {
    /// Unit axis in the joint's parent (F) frame.
    pub axis: Vec3,
    /// The coordinate driving the function (None: the function is constant).
    pub coordinate: Option<CoordId>,
    /// Function of the coordinate: rotation angle (rad) or translation (m).
    pub function: Function,
}

/// OpenSim's CustomJoint motion: three rotations applied in sequence (body-fixed: each axis
/// in the frame already rotated by the previous ones) and three translations along fixed
/// axes of the parent frame F. `X_FM = (R1 R2 R3, sum t_i a_i)` — Simbody's FunctionBased
/// mobilizer.
#[derive(Debug, Clone, PartialEq)]
pub struct SpatialTransform {
    /// rotation1, rotation2, rotation3, translation1, translation2, translation3.
    pub axes: [TransformAxis; 6],
}

/// The OpenSim joint type a joint was made from (every joint's motion is a
/// [`SpatialTransform`]; its speeds are given by its [`Mobilizer`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointType {
    /// No relative motion.
    Weld,
    /// One rotation about F's z axis.
    Pin,
    /// One translation along F's x axis.
    Slider,
    /// Rotation about x then about the rotated y.
    Universal,
    /// Three body-fixed X-Y-Z rotations; speeds are the angular velocity ([`Mobilizer::Ball`]).
    Ball,
    /// Body-fixed X-Y-Z Euler angles.
    Gimbal,
    /// Rotation about z, translations along x and y.
    Planar,
    /// Three body-fixed X-Y-Z rotations and three translations; speeds are the angular and
    /// linear velocity ([`Mobilizer::Free`]).
    Free,
    /// OpenSim's CustomJoint.
    Custom,
}

/// How a joint's generalized speeds `u` relate to its coordinates `q`: the Simbody mobilizer
/// OpenSim 4.6 builds for the joint. For every kind `nu = nq` and the motion `X_FM(q)` is the
/// joint's [`SpatialTransform`]; the speeds differ (NOTATION.md, "Joints").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mobilizer {
    /// Simbody's FunctionBased mobilizer (OpenSim's CustomJoint, and the joints whose
    /// coordinates each drive one axis): `u = qdot`; the velocity map `H(q)` follows the
    /// transform's functions and axes.
    FunctionBased,
    /// Simbody's `MobilizedBody::Ball` in Euler-angle mode (OpenSim's BallJoint): `q` are the
    /// body-fixed X-Y-Z angles of `R_FM` (rad), `u` the angular velocity of M in F expressed in
    /// F (rad/s), `qdot = N(q) u` ([`crate::spatial::body_xyz_n`]); `H = [I; 0]`, constant.
    Ball,
    /// Simbody's `MobilizedBody::Free` in Euler-angle mode (OpenSim's FreeJoint): `q` are the
    /// X-Y-Z angles as for [`Mobilizer::Ball`], then the position of M's origin in F (m, F
    /// axes); `u` the angular velocity of M in F, then the velocity of M's origin in F, both
    /// expressed in F; `qdot = [N(q) u_rot; u_trans]`; `H = I`, constant.
    Free,
}

/// A joint between a parent frame and a child frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Name.
    pub name: String,
    /// The OpenSim type it came from.
    pub joint_type: JointType,
    /// Its speeds: Ball and Free joints have Simbody's Ball and Free mobilizers, every other
    /// joint the FunctionBased one.
    pub mobilizer: Mobilizer,
    /// Parent body.
    pub parent: BodyId,
    /// Child body (the body this joint moves).
    pub child: BodyId,
    /// Joint frame F in the parent body: `parent_from_f`.
    pub parent_from_f: Transform,
    /// Joint frame M in the child body: `child_from_m`.
    pub child_from_m: Transform,
    /// The motion `f_from_m(q)`.
    pub transform: SpatialTransform,
    /// Coordinates in mobility order (contiguous indices in q).
    pub coordinates: Vec<CoordId>,
}

/// A point fixed on a body.
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    /// Name.
    pub name: String,
    /// Body.
    pub body: BodyId,
    /// Location in the body frame (m).
    pub location: Vec3,
    /// Not moved by marker placement.
    pub fixed: bool,
}

/// A point of a geometry path.
#[derive(Debug, Clone, PartialEq)]
#[allow(clippy::large_enum_variant)] // built once per model; not moved in hot loops
pub enum PathPoint {
    /// A point fixed on a body.
    Fixed {
        /// Name.
        name: String,
        /// Body.
        body: BodyId,
        /// Location in the body frame (m).
        location: Vec3,
    },
    /// Active only while `coordinate` is within `range` (inclusive), as OpenSim's
    /// ConditionalPathPoint.
    Conditional {
        /// Name.
        name: String,
        /// Body.
        body: BodyId,
        /// Location in the body frame (m).
        location: Vec3,
        /// The coordinate tested.
        coordinate: CoordId,
        /// Active range [min, max].
        range: [f64; 2],
    },
    /// Location components as functions of coordinates (OpenSim's MovingPathPoint); a missing
    /// function means a constant component `default`.
    Moving {
        /// Name.
        name: String,
        /// Body.
        body: BodyId,
        /// Per component: coordinate and function (None: constant).
        components: [Option<(CoordId, Function)>; 3],
        /// Constant value of components with no function (m).
        default: Vec3,
    },
}

impl PathPoint {
    /// The body the point is attached to.
    pub fn body(&self) -> BodyId {
        match self {
            PathPoint::Fixed { body, .. }
            | PathPoint::Conditional { body, .. }
            | PathPoint::Moving { body, .. } => *body,
        }
    }
    /// The point's name.
    pub fn name(&self) -> &str {
        match self {
            PathPoint::Fixed { name, .. }
            | PathPoint::Conditional { name, .. }
            | PathPoint::Moving { name, .. } => name,
        }
    }
}

/// The surface of a wrap object, in the wrap object's own frame (OpenSim's conventions).
#[derive(Debug, Clone, PartialEq)]
pub enum WrapShape {
    /// OpenSim's `WrapCylinder`: a cylinder of `radius` (m) about the frame's z axis. Paths
    /// wrap it as an infinite cylinder; `length` (m, centred on z = 0) only rejects wraps whose
    /// two tangent points both lie beyond it.
    Cylinder {
        /// Radius (m), >= 0.
        radius: f64,
        /// Length along z (m), >= 0.
        length: f64,
    },
    /// OpenSim's `WrapSphere`, centred on the frame origin.
    Sphere {
        /// Radius (m), >= 0.
        radius: f64,
    },
    /// OpenSim's `WrapEllipsoid`, centred on the frame origin with semi-axes along x, y, z.
    Ellipsoid {
        /// Semi-axes (m), each > 0.
        radii: Vec3,
    },
    /// A type talus keeps (for export) but does not wrap over (e.g. `WrapTorus`): paths
    /// ignore it.
    Unsupported {
        /// OpenSim type name, e.g. `WrapTorus`.
        kind: String,
        /// Its dimensions as the type defines them (WrapTorus: inner and outer radius, m).
        dimensions: Vec<f64>,
    },
}

impl WrapShape {
    /// The OpenSim class name (`WrapCylinder`, `WrapSphere`, `WrapEllipsoid` or the kept name).
    pub fn kind(&self) -> &str {
        match self {
            WrapShape::Cylinder { .. } => "WrapCylinder",
            WrapShape::Sphere { .. } => "WrapSphere",
            WrapShape::Ellipsoid { .. } => "WrapEllipsoid",
            WrapShape::Unsupported { kind, .. } => kind,
        }
    }
    /// Whether talus applies this shape to paths.
    pub fn is_supported(&self) -> bool {
        !matches!(self, WrapShape::Unsupported { .. })
    }
}

/// OpenSim's `quadrant` of a wrap object: wrapping may be constrained to the half space where
/// one coordinate of the wrap frame has a given sign.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WrapQuadrant {
    /// Unconstrained (`all`, also OpenSim's default `Unassigned`).
    #[default]
    All,
    /// Constrained to the side where coordinate `axis` (0 = x, 1 = y, 2 = z) has sign `sign`.
    Half {
        /// 0, 1 or 2.
        axis: u8,
        /// +1 or -1.
        sign: i8,
    },
}

impl WrapQuadrant {
    /// Parses OpenSim's spelling: `all`/`ALL`/`All`/`Unassigned`, `x`/`+x`/`X`/`+X`,
    /// `-x`/`-X` and likewise for y and z. `None` for anything else.
    pub fn from_opensim(s: &str) -> Option<Self> {
        match s {
            "all" | "ALL" | "All" | "Unassigned" => return Some(WrapQuadrant::All),
            _ => {}
        }
        let (sign, rest) = match s.strip_prefix('-') {
            Some(r) => (-1, r),
            None => (1, s.strip_prefix('+').unwrap_or(s)),
        };
        let axis = match rest {
            "x" | "X" => 0,
            "y" | "Y" => 1,
            "z" | "Z" => 2,
            _ => return None,
        };
        Some(WrapQuadrant::Half { axis, sign })
    }
    /// OpenSim's canonical spelling (`all`, `+x`, `-y`, ...).
    pub fn opensim_name(&self) -> &'static str {
        match self {
            WrapQuadrant::All => "all",
            WrapQuadrant::Half { axis, sign } => match (axis, *sign > 0) {
                (0, true) => "+x",
                (0, false) => "-x",
                (1, true) => "+y",
                (1, false) => "-y",
                (_, true) => "+z",
                (_, false) => "-z",
            },
        }
    }
}

/// A wrap object: a surface fixed to a body that paths naming it wrap over.
#[derive(Debug, Clone, PartialEq)]
pub struct WrapObject {
    /// Name.
    pub name: String,
    /// Body.
    pub body: BodyId,
    /// Pose of the wrap frame in the body frame.
    pub body_from_wrap: Transform,
    /// Shape and dimensions.
    pub shape: WrapShape,
    /// Side constraint.
    pub quadrant: WrapQuadrant,
    /// OpenSim's `active`: an inactive object is skipped by every path.
    pub active: bool,
}

impl WrapObject {
    /// The OpenSim class name of the shape.
    pub fn kind(&self) -> &str {
        self.shape.kind()
    }
}

/// OpenSim's `PathWrap` method (used by ellipsoids only; OpenSim's default `hybrid`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WrapMethod {
    /// Blend of the axial and fan methods.
    #[default]
    Hybrid,
    /// Wrapping plane through the midpoint of the chord.
    Midpoint,
    /// Wrapping plane from the most parallel axis.
    Axial,
}

impl WrapMethod {
    /// Parses OpenSim's spelling (`hybrid`/`Hybrid`/`HYBRID`, likewise `midpoint`, `axial`;
    /// `Unassigned` is hybrid). `None` for anything else.
    pub fn from_opensim(s: &str) -> Option<Self> {
        match s {
            "hybrid" | "Hybrid" | "HYBRID" | "Unassigned" => Some(WrapMethod::Hybrid),
            "midpoint" | "Midpoint" | "MIDPOINT" => Some(WrapMethod::Midpoint),
            "axial" | "Axial" | "AXIAL" => Some(WrapMethod::Axial),
            _ => None,
        }
    }
    /// OpenSim's spelling (`hybrid`, `midpoint`, `axial`).
    pub fn opensim_name(&self) -> &'static str {
        match self {
            WrapMethod::Hybrid => "hybrid",
            WrapMethod::Midpoint => "midpoint",
            WrapMethod::Axial => "axial",
        }
    }
}

/// One wrap of a path over a wrap object (OpenSim's `PathWrap`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PathWrap {
    /// The wrap object.
    pub wrap_object: WrapId,
    /// Method (ellipsoids).
    pub method: WrapMethod,
    /// 1-based first and last path point considered; a value below 1 means the first (resp.
    /// last) point. Validated against the number of points by the builder.
    pub range: [i32; 2],
}

/// An ordered list of path points and the wraps applied to it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GeometryPath {
    /// Points from origin to insertion.
    pub points: Vec<PathPoint>,
    /// Wraps in the order OpenSim applies them.
    pub wraps: Vec<PathWrap>,
}

/// A ligament: a passive path force whose tension depends on the path length (rate effects
/// are not modelled). See [`LigamentLaw`] for the force-length laws.
#[derive(Debug, Clone, PartialEq)]
pub struct Ligament {
    /// Name.
    pub name: String,
    /// Path.
    pub path: GeometryPath,
    /// Resting (slack) length L0 (m): no force at or below it.
    pub resting_length: f64,
    /// Tension as a function of strain.
    pub law: LigamentLaw,
}

/// What the polynomial ligament law does beyond its nominal strain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum YieldRegion {
    /// Constant force `F_nom` (the thesis: "yield region modelled constant").
    Plateau,
    /// Linear continuation with the nominal slope `a1 F_nom / eps_nom` (AnyBody's
    /// `AnyLigamentModelPol` with `LinRegionOnOff`).
    Linear,
}

/// Ligament force-length laws. Strain is engineering strain `eps = L/L0 - 1` (NOTATION.md).
#[derive(Debug, Clone, PartialEq)]
pub enum LigamentLaw {
    /// OpenSim's `Ligament`: `T = pcsa_force * curve(L/L0)` for `L > L0`, else 0.
    Curve {
        /// Force scale (N).
        pcsa_force: f64,
        /// Normalised force as a function of `L/L0`.
        curve: Function,
    },
    /// Thesis eq. 3.3-3.4 in closed form (spec/tables/README.md), `x = eps/eps_nom`:
    /// `T/F_nom = a0 x + c2 x^2 + c4 x^4` for `0 <= x <= 1` with `c4 = (a1 + a0 - 2)/2`,
    /// `c2 = 1 - a0 - c4`; zero for `eps <= 0`; beyond `x = 1` per [`YieldRegion`].
    Polynomial {
        /// Force at the nominal strain, F_nom (N).
        nominal_force: f64,
        /// Nominal strain eps_nom (-).
        nominal_strain: f64,
        /// Relative stiffness at zero strain, a0 (slope a0 F_nom/eps_nom).
        a0: f64,
        /// Relative stiffness at the nominal strain, a1 (slope a1 F_nom/eps_nom).
        a1: f64,
        /// Behaviour beyond eps_nom.
        beyond: YieldRegion,
    },
    /// Blankevoort et al. (1991), as OpenSim's `Blankevoort1991Ligament` without damping:
    /// `T = k eps^2 / (2 eps_t)` for `0 < eps < eps_t`, `T = k (eps - eps_t/2)` beyond.
    Blankevoort {
        /// Linear stiffness k (N per unit strain).
        linear_stiffness: f64,
        /// Transition strain eps_t (-).
        transition_strain: f64,
    },
}

impl LigamentLaw {
    /// Tension (N) at engineering strain `eps` (0 for `eps <= 0`).
    pub fn tension(&self, eps: f64) -> f64 {
        if eps <= 0.0 {
            return 0.0;
        }
        match self {
            LigamentLaw::Curve { pcsa_force, curve } => pcsa_force * curve.value(1.0 + eps),
            LigamentLaw::Polynomial {
                nominal_force,
                nominal_strain,
                a0,
                a1,
                beyond,
            } => {
                let x = eps / nominal_strain;
                let c4 = (a1 + a0 - 2.0) / 2.0;
                let c2 = 1.0 - a0 - c4;
                if x <= 1.0 {
                    nominal_force * (a0 * x + c2 * x * x + c4 * x.powi(4))
                } else {
                    match beyond {
                        YieldRegion::Plateau => *nominal_force,
                        YieldRegion::Linear => nominal_force * (1.0 + a1 * (x - 1.0)),
                    }
                }
            }
            LigamentLaw::Blankevoort {
                linear_stiffness,
                transition_strain,
            } => {
                if eps < *transition_strain {
                    linear_stiffness * eps * eps / (2.0 * transition_strain)
                } else {
                    linear_stiffness * (eps - transition_strain / 2.0)
                }
            }
        }
    }
}

/// OpenSim's `PathActuator`: tension = `optimal_force * control`.
#[derive(Debug, Clone, PartialEq)]
pub struct PathActuator {
    /// Name.
    pub name: String,
    /// Path.
    pub path: GeometryPath,
    /// Optimal force (N).
    pub optimal_force: f64,
    /// Control bounds.
    pub control_range: [f64; 2],
}

/// A Hill-type muscle's parameters (force law not evaluated by the model crate).
#[derive(Debug, Clone, PartialEq)]
pub struct Muscle {
    /// Name.
    pub name: String,
    /// OpenSim class (Thelen2003Muscle, Millard2012EquilibriumMuscle, ...).
    pub kind: String,
    /// Path.
    pub path: GeometryPath,
    /// Maximum isometric force (N).
    pub max_isometric_force: f64,
    /// Optimal fibre length (m).
    pub optimal_fiber_length: f64,
    /// Tendon slack length (m).
    pub tendon_slack_length: f64,
    /// Pennation angle at optimal fibre length (rad).
    pub pennation_angle_at_optimal: f64,
    /// Maximum contraction velocity (optimal fibre lengths per second).
    pub max_contraction_velocity: f64,
}

/// OpenSim's CoordinateCouplerConstraint: `q_dep = f(q_indep)`.
#[derive(Debug, Clone, PartialEq)]
pub struct CoordinateCoupler {
    /// Name.
    pub name: String,
    /// Independent coordinate.
    pub independent: CoordId,
    /// Dependent coordinate.
    pub dependent: CoordId,
    /// Coupling function.
    pub function: Function,
    /// Enforced.
    pub enforced: bool,
}

/// An immutable, topologically ordered multibody model (`parent < child` for every body).
/// Send + Sync; shared as `&Model`.
#[derive(Debug, Clone)]
pub struct Model {
    /// Model name.
    pub name: String,
    /// Gravity in ground (m/s^2).
    pub gravity: Vec3,
    pub(crate) bodies: Vec<Body>,
    pub(crate) joints: Vec<Joint>,
    pub(crate) coordinates: Vec<Coordinate>,
    pub(crate) markers: Vec<Marker>,
    pub(crate) ligaments: Vec<Ligament>,
    pub(crate) actuators: Vec<PathActuator>,
    pub(crate) muscles: Vec<Muscle>,
    pub(crate) wrap_objects: Vec<WrapObject>,
    pub(crate) couplers: Vec<CoordinateCoupler>,
    pub(crate) coordinate_forces: Vec<crate::CoordinateForce>,
    pub(crate) point_springs: Vec<crate::PointSpring>,
    pub(crate) prescribed_forces: Vec<crate::PrescribedForce>,
    pub(crate) body_names: HashMap<String, BodyId>,
    pub(crate) coord_names: HashMap<String, CoordId>,
    pub(crate) marker_names: HashMap<String, MarkerId>,
    /// Each body's support (see [`Model::support`]).
    pub(crate) support: Vec<Vec<CoordId>>,
    /// The joints whose speeds are not the coordinate rates (Ball and Free), in joint order.
    pub(crate) angular_velocity_joints: Vec<JointId>,
}

impl Model {
    /// Bodies, ground first, in topological order.
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }
    /// Joints; joint `j` moves body `j + 1`.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }
    /// Coordinates in q order.
    pub fn coordinates(&self) -> &[Coordinate] {
        &self.coordinates
    }
    /// Markers.
    pub fn markers(&self) -> &[Marker] {
        &self.markers
    }
    /// Generalized forces on single coordinates (springs, limit forces), in the order added.
    pub fn coordinate_forces(&self) -> &[crate::CoordinateForce] {
        &self.coordinate_forces
    }
    /// Linear springs between two body points, in the order added.
    pub fn point_springs(&self) -> &[crate::PointSpring] {
        &self.point_springs
    }
    /// Prescribed forces (functions of time on a body frame), in the order added.
    pub fn prescribed_forces(&self) -> &[crate::PrescribedForce] {
        &self.prescribed_forces
    }
    /// Ligaments.
    pub fn ligaments(&self) -> &[Ligament] {
        &self.ligaments
    }
    /// Path actuators.
    pub fn actuators(&self) -> &[PathActuator] {
        &self.actuators
    }
    /// Muscles.
    pub fn muscles(&self) -> &[Muscle] {
        &self.muscles
    }
    /// Wrap objects (every path that names one wraps over it; unsupported shapes are kept
    /// but ignored).
    pub fn wrap_objects(&self) -> &[WrapObject] {
        &self.wrap_objects
    }
    /// One wrap object.
    ///
    /// # Panics
    /// If `id` is not of this model.
    #[track_caller]
    pub fn wrap_object(&self, id: WrapId) -> &WrapObject {
        &self.wrap_objects[id.index()]
    }
    /// Coordinate couplers.
    pub fn couplers(&self) -> &[CoordinateCoupler] {
        &self.couplers
    }
    /// Number of generalized coordinates (= number of generalized speeds).
    pub fn nq(&self) -> usize {
        self.coordinates.len()
    }
    /// The support of `body` (Pinocchio's `supports`): the coordinates of every joint from the
    /// body to ground, its own joint's first (in mobility order), then its parent's, and so on;
    /// empty for ground. These are the coordinates whose speeds move the body; the support of
    /// an ancestor is a suffix of the body's.
    ///
    /// # Panics
    /// If `body` is not of this model.
    #[track_caller]
    pub fn support(&self, body: BodyId) -> &[CoordId] {
        &self.support[body.index()]
    }
    /// The joints whose speeds are angular (and linear) velocities rather than coordinate
    /// rates: every joint with a [`Mobilizer::Ball`] or [`Mobilizer::Free`], in joint order.
    /// Their first three coordinates are the X-Y-Z angles of the rotation.
    pub fn angular_velocity_joints(&self) -> &[JointId] {
        &self.angular_velocity_joints
    }
    /// The first coordinate index of each Ball or Free joint's rotation (three coordinates).
    fn rotation_blocks(&self) -> impl Iterator<Item = usize> + '_ {
        self.angular_velocity_joints
            .iter()
            .map(|j| self.joints[j.index()].coordinates[0].index())
    }
    #[track_caller]
    fn check_lengths(&self, what: &str, slices: &[usize]) {
        let nq = self.nq();
        assert!(
            slices.iter().all(|&n| n == nq),
            "{what}: every vector needs one entry per coordinate ({nq}), got {slices:?}"
        );
    }
    /// The speeds `u = N(q)^-1 qdot` of the coordinate rates `qdot` (q order, nq entries each;
    /// rad/s or m/s): `u = qdot` for FunctionBased joints; for a Ball or Free joint's rotation
    /// the angular velocity in F ([`crate::spatial::body_xyz_n_inv`]). `u` is overwritten.
    ///
    /// # Panics
    /// If a slice does not have nq entries.
    #[track_caller]
    pub fn u_from_qdot(&self, q: &[f64], qdot: &[f64], u: &mut [f64]) {
        self.check_lengths("u_from_qdot", &[q.len(), qdot.len(), u.len()]);
        u.copy_from_slice(qdot);
        for k in self.rotation_blocks() {
            let w = crate::spatial::body_xyz_n_inv(block(q, k)) * Vec3::from(block(qdot, k));
            u[k..k + 3].copy_from_slice(w.as_slice());
        }
    }
    /// The coordinate rates `qdot = N(q) u` of the speeds `u` (inverse of
    /// [`Model::u_from_qdot`]; singular where a Ball or Free joint's middle angle is +-pi/2).
    /// `qdot` is overwritten.
    ///
    /// # Panics
    /// If a slice does not have nq entries.
    #[track_caller]
    pub fn qdot_from_u(&self, q: &[f64], u: &[f64], qdot: &mut [f64]) {
        self.check_lengths("qdot_from_u", &[q.len(), u.len(), qdot.len()]);
        qdot.copy_from_slice(u);
        for k in self.rotation_blocks() {
            let r = crate::spatial::body_xyz_n(block(q, k)) * Vec3::from(block(u, k));
            qdot[k..k + 3].copy_from_slice(r.as_slice());
        }
    }
    /// The speed derivatives `udot = d/dt (N(q)^-1 qdot) = N^-1 qddot + (d/dt N^-1) qdot` of a
    /// motion with rates `qdot` and second derivatives `qddot` (q order, nq entries each).
    /// `udot` is overwritten.
    ///
    /// # Panics
    /// If a slice does not have nq entries.
    #[track_caller]
    pub fn udot_from_qddot(&self, q: &[f64], qdot: &[f64], qddot: &[f64], udot: &mut [f64]) {
        self.check_lengths(
            "udot_from_qddot",
            &[q.len(), qdot.len(), qddot.len(), udot.len()],
        );
        udot.copy_from_slice(qddot);
        for k in self.rotation_blocks() {
            let (a, r) = (block(q, k), block(qdot, k));
            let wd = crate::spatial::body_xyz_n_inv(a) * Vec3::from(block(qddot, k))
                + crate::spatial::body_xyz_n_inv_dot(a, r) * Vec3::from(r);
            udot[k..k + 3].copy_from_slice(wd.as_slice());
        }
    }
    /// Number of bodies including ground.
    pub fn nbodies(&self) -> usize {
        self.bodies.len()
    }
    /// The body with this name.
    pub fn find_body(&self, name: &str) -> Option<BodyId> {
        self.body_names.get(name).copied()
    }
    /// The coordinate with this name.
    pub fn find_coordinate(&self, name: &str) -> Option<CoordId> {
        self.coord_names.get(name).copied()
    }
    /// The marker with this name.
    pub fn find_marker(&self, name: &str) -> Option<MarkerId> {
        self.marker_names.get(name).copied()
    }
    /// A body.
    pub fn body(&self, id: BodyId) -> &Body {
        &self.bodies[id.index()]
    }
    /// A coordinate.
    pub fn coordinate(&self, id: CoordId) -> &Coordinate {
        &self.coordinates[id.index()]
    }
    /// Default q (each coordinate's default value).
    pub fn default_q(&self) -> Vec<f64> {
        self.coordinates.iter().map(|c| c.default_value).collect()
    }
    /// Total mass (kg).
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass).sum()
    }
    /// Returns a copy with the markers replaced (for marker placement and marker-set files).
    pub fn with_markers(&self, markers: Vec<Marker>) -> Model {
        let mut m = self.clone();
        m.marker_names = markers
            .iter()
            .enumerate()
            .map(|(i, mk)| (mk.name.clone(), MarkerId(i as u32)))
            .collect();
        m.markers = markers;
        m
    }
    /// Returns a copy without ligaments (inverse dynamics "without ligaments").
    pub fn without_ligaments(&self) -> Model {
        let mut m = self.clone();
        m.ligaments.clear();
        m
    }
}

/// The three entries of `v` from `k`.
#[inline]
fn block(v: &[f64], k: usize) -> [f64; 3] {
    [v[k], v[k + 1], v[k + 2]]
}

/// A coordinate as given to the builder, before it has an index.
#[derive(Debug, Clone, PartialEq)]
pub struct CoordinateSpec {
    /// Name (unique in the model).
    pub name: String,
    /// Rotational / translational / coupled.
    pub motion_type: MotionType,
    /// Default value.
    pub default_value: f64,
    /// Default speed.
    pub default_speed: f64,
    /// Range.
    pub range: [f64; 2],
    /// Clamped.
    pub clamped: bool,
    /// Locked.
    pub locked: bool,
    /// Prescribed function of time.
    pub prescribed: Option<Function>,
}

impl CoordinateSpec {
    /// A free coordinate with default 0 and an unbounded range.
    pub fn new(name: impl Into<String>, motion_type: MotionType) -> Self {
        Self {
            name: name.into(),
            motion_type,
            default_value: 0.0,
            default_speed: 0.0,
            range: [f64::NEG_INFINITY, f64::INFINITY],
            clamped: false,
            locked: false,
            prescribed: None,
        }
    }
}

/// One transform axis as given to the builder: the coordinate is an index into the joint's
/// `coordinates` list (None: constant function).
#[derive(Debug, Clone, PartialEq)]
pub struct AxisSpec {
    /// Axis in F (need not be unit; normalised at build).
    pub axis: Vec3,
    /// Index into the joint's coordinate list.
    pub coordinate: Option<usize>,
    /// Function of that coordinate.
    pub function: Function,
}

impl AxisSpec {
    /// `f(q) = q` about/along `axis`, driven by joint coordinate `c`.
    pub fn driven(axis: Vec3, c: usize) -> Self {
        Self {
            axis,
            coordinate: Some(c),
            function: Function::identity(),
        }
    }
    /// A constant-zero axis.
    pub fn zero(axis: Vec3) -> Self {
        Self {
            axis,
            coordinate: None,
            function: Function::Constant(0.0),
        }
    }
}

/// A joint as given to the builder.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSpec {
    /// Name.
    pub name: String,
    /// OpenSim type.
    pub joint_type: JointType,
    /// Parent body name.
    pub parent: String,
    /// Child body name.
    pub child: String,
    /// `parent_from_f`.
    pub parent_from_f: Transform,
    /// `child_from_m`.
    pub child_from_m: Transform,
    /// The coordinates this joint owns.
    pub coordinates: Vec<CoordinateSpec>,
    /// The six axes (rotation1..3, translation1..3).
    pub axes: [AxisSpec; 6],
}

impl JointSpec {
    /// A joint of a standard OpenSim type with its standard axes and the given coordinates
    /// (names in the type's order: e.g. Free = rx, ry, rz, tx, ty, tz).
    ///
    /// # Errors
    /// [`ModelError::InvalidJoint`] if the number of coordinates does not fit the type or the
    /// type is `Custom` (use the struct literal with explicit axes).
    pub fn standard(
        name: impl Into<String>,
        joint_type: JointType,
        parent: impl Into<String>,
        parent_from_f: Transform,
        child: impl Into<String>,
        child_from_m: Transform,
        coordinates: Vec<CoordinateSpec>,
    ) -> Result<Self, ModelError> {
        let name = name.into();
        let (x, y, z) = (Vec3::x(), Vec3::y(), Vec3::z());
        let d = AxisSpec::driven;
        let o = AxisSpec::zero;
        let (axes, n) = match joint_type {
            JointType::Weld => ([o(x), o(y), o(z), o(x), o(y), o(z)], 0),
            JointType::Pin => ([d(z, 0), o(x), o(y), o(x), o(y), o(z)], 1),
            JointType::Slider => ([o(x), o(y), o(z), d(x, 0), o(y), o(z)], 1),
            JointType::Universal => ([d(x, 0), d(y, 1), o(z), o(x), o(y), o(z)], 2),
            JointType::Ball | JointType::Gimbal => {
                ([d(x, 0), d(y, 1), d(z, 2), o(x), o(y), o(z)], 3)
            }
            JointType::Planar => ([d(z, 0), o(x), o(y), d(x, 1), d(y, 2), o(z)], 3),
            JointType::Free => ([d(x, 0), d(y, 1), d(z, 2), d(x, 3), d(y, 4), d(z, 5)], 6),
            JointType::Custom => {
                return Err(ModelError::InvalidJoint {
                    joint: name,
                    message: "a CustomJoint needs explicit axes".into(),
                });
            }
        };
        if coordinates.len() != n {
            return Err(ModelError::InvalidJoint {
                joint: name,
                message: format!(
                    "{joint_type:?} joint needs {n} coordinates, got {}",
                    coordinates.len()
                ),
            });
        }
        Ok(Self {
            name,
            joint_type,
            parent: parent.into(),
            child: child.into(),
            parent_from_f,
            child_from_m,
            coordinates,
            axes,
        })
    }
}

/// A path point as given to the builder (body and coordinates by name).
#[derive(Debug, Clone, PartialEq)]
#[allow(clippy::large_enum_variant)] // builder input
pub enum PathPointSpec {
    /// Fixed point.
    Fixed {
        /// Name.
        name: String,
        /// Body name.
        body: String,
        /// Location (m).
        location: Vec3,
    },
    /// Conditional point.
    Conditional {
        /// Name.
        name: String,
        /// Body name.
        body: String,
        /// Location (m).
        location: Vec3,
        /// Coordinate name.
        coordinate: String,
        /// Active range.
        range: [f64; 2],
    },
    /// Moving point.
    Moving {
        /// Name.
        name: String,
        /// Body name.
        body: String,
        /// Per component: coordinate name and function.
        components: [Option<(String, Function)>; 3],
        /// Constant components.
        default: Vec3,
    },
}

/// A path wrap as given to the builder.
#[derive(Debug, Clone, PartialEq)]
pub struct PathWrapSpec {
    /// Name of the wrap object.
    pub wrap_object: String,
    /// Method (ellipsoids).
    pub method: WrapMethod,
    /// 1-based first and last path point considered; below 1 means the first (last) point.
    pub range: [i32; 2],
}

impl PathWrapSpec {
    /// A wrap over `wrap_object` with OpenSim's defaults (method hybrid, range all points).
    pub fn new(wrap_object: impl Into<String>) -> Self {
        Self {
            wrap_object: wrap_object.into(),
            method: WrapMethod::Hybrid,
            range: [-1, -1],
        }
    }
}

/// A path as given to the builder.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PathSpec {
    /// Points.
    pub points: Vec<PathPointSpec>,
    /// Wraps, in application order.
    pub wraps: Vec<PathWrapSpec>,
}

/// A wrap object as given to the builder.
#[derive(Debug, Clone, PartialEq)]
pub struct WrapObjectSpec {
    /// Name (unique among wrap objects).
    pub name: String,
    /// Body name.
    pub body: String,
    /// Pose of the wrap frame in the body frame.
    pub body_from_wrap: Transform,
    /// Shape.
    pub shape: WrapShape,
    /// Side constraint.
    pub quadrant: WrapQuadrant,
    /// Applied to paths.
    pub active: bool,
}

impl WrapObjectSpec {
    /// An active, unconstrained wrap object.
    pub fn new(
        name: impl Into<String>,
        body: impl Into<String>,
        body_from_wrap: Transform,
        shape: WrapShape,
    ) -> Self {
        Self {
            name: name.into(),
            body: body.into(),
            body_from_wrap,
            shape,
            quadrant: WrapQuadrant::All,
            active: true,
        }
    }
}

/// A point spring before names are resolved: name, (body, point) twice, stiffness, rest length.
type PointSpringSpec = (String, [(String, Vec3); 2], f64, f64);

/// Builds a [`Model`]; all names are resolved and the model validated in [`ModelBuilder::build`].
#[derive(Debug, Clone, Default)]
pub struct ModelBuilder {
    name: String,
    gravity: Vec3,
    bodies: Vec<(String, f64, Vec3, Mat3)>,
    joints: Vec<JointSpec>,
    markers: Vec<(String, String, Vec3, bool)>,
    ligaments: Vec<(String, PathSpec, f64, LigamentLaw)>,
    actuators: Vec<(String, PathSpec, f64, [f64; 2])>,
    muscles: Vec<(Muscle, PathSpec)>,
    wraps: Vec<WrapObjectSpec>,
    couplers: Vec<(String, String, String, Function, bool)>,
    coordinate_forces: Vec<(String, &'static str, String, crate::CoordinateForceLaw)>,
    point_springs: Vec<PointSpringSpec>,
    prescribed_forces: Vec<crate::PrescribedForceSpec>,
}

impl ModelBuilder {
    /// A new model with ground (named "ground") and gravity (0, -9.80665, 0).
    pub fn new(name: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            gravity: Vec3::new(0.0, -9.80665, 0.0),
            ..Default::default()
        }
    }
    /// Sets gravity (m/s^2, in ground).
    pub fn set_gravity(&mut self, g: Vec3) -> &mut Self {
        self.gravity = g;
        self
    }
    /// Adds a body (mass kg, centre of mass m, inertia about the COM kg m^2, body axes).
    pub fn add_body(
        &mut self,
        name: impl Into<String>,
        mass: f64,
        com: Vec3,
        inertia: Mat3,
    ) -> &mut Self {
        self.bodies.push((name.into(), mass, com, inertia));
        self
    }
    /// Adds a joint.
    pub fn add_joint(&mut self, joint: JointSpec) -> &mut Self {
        self.joints.push(joint);
        self
    }
    /// Adds a marker on a body (location in the body frame, m).
    pub fn add_marker(
        &mut self,
        name: impl Into<String>,
        body: impl Into<String>,
        location: Vec3,
        fixed: bool,
    ) -> &mut Self {
        self.markers
            .push((name.into(), body.into(), location, fixed));
        self
    }
    /// Adds a ligament (resting length L0 in m).
    pub fn add_ligament(
        &mut self,
        name: impl Into<String>,
        path: PathSpec,
        resting_length: f64,
        law: LigamentLaw,
    ) -> &mut Self {
        self.ligaments
            .push((name.into(), path, resting_length, law));
        self
    }
    /// Adds a generalized force of OpenSim class `kind` on the coordinate named `coordinate`.
    pub fn add_coordinate_force(
        &mut self,
        name: impl Into<String>,
        kind: &'static str,
        coordinate: impl Into<String>,
        law: crate::CoordinateForceLaw,
    ) -> &mut Self {
        self.coordinate_forces
            .push((name.into(), kind, coordinate.into(), law));
        self
    }
    /// Adds a linear spring between `ends[0]` and `ends[1]` (body name, point in the body).
    pub fn add_point_spring(
        &mut self,
        name: impl Into<String>,
        ends: [(String, Vec3); 2],
        stiffness: f64,
        rest_length: f64,
    ) -> &mut Self {
        self.point_springs
            .push((name.into(), ends, stiffness, rest_length));
        self
    }
    /// Adds a prescribed force.
    pub fn add_prescribed_force(&mut self, spec: crate::PrescribedForceSpec) -> &mut Self {
        self.prescribed_forces.push(spec);
        self
    }
    /// Adds a path actuator.
    pub fn add_actuator(
        &mut self,
        name: impl Into<String>,
        path: PathSpec,
        optimal_force: f64,
        control_range: [f64; 2],
    ) -> &mut Self {
        self.actuators
            .push((name.into(), path, optimal_force, control_range));
        self
    }
    /// Adds a muscle (its `path` field is ignored; the spec's path is used).
    pub fn add_muscle(&mut self, muscle: Muscle, path: PathSpec) -> &mut Self {
        self.muscles.push((muscle, path));
        self
    }
    /// Adds a wrap object (validated in [`ModelBuilder::build`]: finite pose, radius and
    /// length >= 0, ellipsoid radii > 0).
    pub fn add_wrap_object(&mut self, wrap: WrapObjectSpec) -> &mut Self {
        self.wraps.push(wrap);
        self
    }
    /// Adds a coordinate coupler `dependent = f(independent)`.
    pub fn add_coupler(
        &mut self,
        name: impl Into<String>,
        independent: impl Into<String>,
        dependent: impl Into<String>,
        function: Function,
        enforced: bool,
    ) -> &mut Self {
        self.couplers.push((
            name.into(),
            independent.into(),
            dependent.into(),
            function,
            enforced,
        ));
        self
    }

    /// Validates and builds the model: resolves names, orders bodies by tree depth (as Simbody
    /// does; within a depth, depth-first in joint order), so each parent precedes its
    /// children, numbers the coordinates in Simbody's mobility order (joint by joint in body
    /// order; inside a joint, the order in which the transform axes first name them, as
    /// OpenSim's SpatialTransform), gives every joint its [`Mobilizer`] and every body its
    /// support (the coordinates from it to ground, [`Model::support`]).
    ///
    /// Stages, in the order their errors are reported: bodies, the tree (joints), the
    /// mobility order, joints and coordinates, markers, wrap objects, path forces, couplers.
    ///
    /// # Errors
    /// A [`ModelError`] naming the offending element: duplicate names, unknown bodies or
    /// coordinates, a body with no joint or two, a loop, non-finite or negative mass, a
    /// non-symmetric inertia, collinear axes, a Ball or Free joint whose transform is not the
    /// type's standard one.
    pub fn build(&self) -> Result<Model, ModelError> {
        let input_idx = self.check_bodies()?;
        let tree = self.tree(&input_idx)?;
        let order = self.mobility_order(&tree)?;
        let (bodies, body_names) = self.ordered_bodies(&tree, &order);
        let (joints, coordinates, coord_names) = self.ordered_joints(&tree, &order, &bodies)?;
        let names = Names {
            bodies: body_names,
            coords: coord_names,
        };
        let (markers, marker_names) = self.resolve_markers(&names)?;
        let (wrap_objects, wrap_names) = self.resolve_wraps(&names)?;
        let (ligaments, actuators, muscles) = self.resolve_forces(&names, &wrap_names)?;
        let couplers = self.resolve_couplers(&names)?;
        let mut coordinate_forces = Vec::with_capacity(self.coordinate_forces.len());
        for (name, kind, coord, law) in &self.coordinate_forces {
            coordinate_forces.push(crate::CoordinateForce {
                name: name.clone(),
                kind,
                coordinate: names.coord(coord, &format!("{kind} '{name}'"))?,
                law: law.clone(),
            });
        }
        let mut point_springs = Vec::with_capacity(self.point_springs.len());
        for (name, [(b1, p1), (b2, p2)], k, l0) in &self.point_springs {
            let ctx = format!("PointToPointSpring '{name}'");
            point_springs.push(crate::PointSpring {
                name: name.clone(),
                body1: names.body(b1, &ctx)?,
                point1: *p1,
                body2: names.body(b2, &ctx)?,
                point2: *p2,
                stiffness: *k,
                rest_length: *l0,
            });
        }
        let mut prescribed_forces = Vec::with_capacity(self.prescribed_forces.len());
        for spec in &self.prescribed_forces {
            let ctx = format!("PrescribedForce '{}'", spec.name);
            prescribed_forces.push(crate::PrescribedForce {
                body: names.body(&spec.body, &ctx)?,
                spec: spec.clone(),
            });
        }
        let support = supports(&bodies, &joints);
        let angular_velocity_joints = joints
            .iter()
            .enumerate()
            .filter(|(_, j)| j.mobilizer != Mobilizer::FunctionBased)
            .map(|(k, _)| JointId(k as u32))
            .collect();
        Ok(Model {
            name: self.name.clone(),
            gravity: self.gravity,
            bodies,
            joints,
            coordinates,
            markers,
            ligaments,
            actuators,
            muscles,
            wrap_objects,
            couplers,
            coordinate_forces,
            point_springs,
            prescribed_forces,
            body_names: names.bodies,
            coord_names: names.coords,
            marker_names,
            support,
            angular_velocity_joints,
        })
    }

    /// Stage 1: body names (ground is implicit) and mass properties. Returns each body's input
    /// index by name.
    fn check_bodies(&self) -> Result<HashMap<&str, usize>, ModelError> {
        let mut input_idx: HashMap<&str, usize> = HashMap::new();
        for (i, (name, mass, com, inertia)) in self.bodies.iter().enumerate() {
            if name == "ground" || input_idx.insert(name.as_str(), i).is_some() {
                return Err(ModelError::Duplicate {
                    kind: "body",
                    name: name.clone(),
                });
            }
            if !mass.is_finite() || *mass < 0.0 {
                return Err(ModelError::InvalidBody {
                    body: name.clone(),
                    message: format!("mass {mass} must be finite and >= 0"),
                });
            }
            if com.iter().chain(inertia.iter()).any(|v| !v.is_finite()) {
                return Err(ModelError::InvalidBody {
                    body: name.clone(),
                    message: "non-finite centre of mass or inertia".into(),
                });
            }
            if (inertia - inertia.transpose()).abs().max() > 1e-12 * inertia.abs().max().max(1.0) {
                return Err(ModelError::InvalidBody {
                    body: name.clone(),
                    message: "inertia is not symmetric".into(),
                });
            }
        }
        Ok(input_idx)
    }

    /// Stage 2: which joint moves each body and which body is its parent (input indices).
    fn tree(&self, input_idx: &HashMap<&str, usize>) -> Result<Tree, ModelError> {
        let mut joint_of: Vec<Option<usize>> = vec![None; self.bodies.len()];
        let mut joint_names: HashMap<&str, ()> = HashMap::new();
        let body_ref = |name: &str, joint: &str| -> Result<Option<usize>, ModelError> {
            if name == "ground" {
                Ok(None)
            } else {
                input_idx
                    .get(name)
                    .copied()
                    .map(Some)
                    .ok_or_else(|| ModelError::Unknown {
                        kind: "body",
                        name: name.to_string(),
                        context: format!("joint '{joint}'"),
                    })
            }
        };
        let mut parent_of: Vec<Option<usize>> = vec![None; self.bodies.len()];
        for (j, js) in self.joints.iter().enumerate() {
            if joint_names.insert(js.name.as_str(), ()).is_some() {
                return Err(ModelError::Duplicate {
                    kind: "joint",
                    name: js.name.clone(),
                });
            }
            let child = body_ref(&js.child, &js.name)?.ok_or_else(|| ModelError::InvalidJoint {
                joint: js.name.clone(),
                message: "ground cannot be a joint's child (reversed joints are not supported)"
                    .into(),
            })?;
            let parent = body_ref(&js.parent, &js.name)?;
            if let Some(prev) = joint_of[child] {
                return Err(ModelError::InvalidJoint {
                    joint: js.name.clone(),
                    message: format!(
                        "body '{}' already has joint '{}' (closed loops are not supported)",
                        js.child, self.joints[prev].name
                    ),
                });
            }
            joint_of[child] = Some(j);
            parent_of[child] = parent;
        }
        if let Some(b) = joint_of.iter().position(|j| j.is_none()) {
            return Err(ModelError::InvalidBody {
                body: self.bodies[b].0.clone(),
                message: "no joint connects this body to the model".into(),
            });
        }
        Ok(Tree {
            joint_of: joint_of
                .into_iter()
                .map(Option::unwrap_or_default)
                .collect(),
            parent_of,
        })
    }

    /// Stage 3: the input bodies in Simbody's mobility order: by tree depth (all bodies at
    /// depth 1, then depth 2, ...), depth-first in joint order within a depth.
    fn mobility_order(&self, tree: &Tree) -> Result<Vec<usize>, ModelError> {
        let nb = self.bodies.len();
        let mut order: Vec<usize> = Vec::with_capacity(nb);
        let mut placed = vec![false; nb];
        let mut frontier: Vec<Option<usize>> = vec![None];
        while let Some(cur) = frontier.pop() {
            // children of `cur` in joint order, pushed reversed so the first is visited first
            let mut kids: Vec<usize> = (0..nb)
                .filter(|&b| tree.parent_of[b] == cur && !placed[b])
                .collect();
            kids.sort_by_key(|&b| tree.joint_of[b]);
            for &k in kids.iter().rev() {
                frontier.push(Some(k));
            }
            if let Some(c) = cur {
                placed[c] = true;
                order.push(c);
            }
        }
        let depth_of = |mut b: usize| {
            let mut d = 0usize;
            while let Some(p) = tree.parent_of[b] {
                d += 1;
                b = p;
                if d > nb {
                    break;
                }
            }
            d
        };
        order.sort_by_key(|&b| depth_of(b));
        if let Some(b) = placed.iter().position(|p| !p) {
            return Err(ModelError::InvalidBody {
                body: self.bodies[b].0.clone(),
                message: "body is in a kinematic loop not connected to ground".into(),
            });
        }
        Ok(order)
    }

    /// Stage 4a: the bodies in mobility order (ground first) and their ids by name.
    fn ordered_bodies(&self, tree: &Tree, order: &[usize]) -> (Vec<Body>, HashMap<String, BodyId>) {
        // new index of input body b = position in order + 1
        let mut new_idx = vec![0usize; self.bodies.len()];
        for (k, &b) in order.iter().enumerate() {
            new_idx[b] = k + 1;
        }
        let mut bodies = vec![Body {
            name: "ground".into(),
            mass: 0.0,
            com: Vec3::zeros(),
            inertia: Mat3::zeros(),
            parent: None,
            joint: None,
        }];
        let mut body_names = HashMap::new();
        body_names.insert("ground".to_string(), BodyId(0));
        for (k, &b) in order.iter().enumerate() {
            let (name, mass, com, inertia) = &self.bodies[b];
            let parent = tree.parent_of[b].map_or(BodyId(0), |p| BodyId(new_idx[p] as u32));
            bodies.push(Body {
                name: name.clone(),
                mass: *mass,
                com: *com,
                inertia: *inertia,
                parent: Some(parent),
                joint: Some(JointId(k as u32)),
            });
            body_names.insert(name.clone(), BodyId(k as u32 + 1));
        }
        (bodies, body_names)
    }

    /// Stage 4b: the joints in body order (joint `k` moves body `k + 1`) with their coordinates
    /// numbered in mobility order.
    #[allow(clippy::type_complexity)]
    fn ordered_joints(
        &self,
        tree: &Tree,
        order: &[usize],
        bodies: &[Body],
    ) -> Result<(Vec<Joint>, Vec<Coordinate>, HashMap<String, CoordId>), ModelError> {
        let mut joints = Vec::with_capacity(order.len());
        let mut coordinates: Vec<Coordinate> = Vec::new();
        let mut coord_names: HashMap<String, CoordId> = HashMap::new();
        for (k, &b) in order.iter().enumerate() {
            let js = &self.joints[tree.joint_of[b]];
            let jid = JointId(k as u32);
            let mob = joint_mobilities(js)?;
            let mut local_to_global = vec![CoordId(0); js.coordinates.len()];
            let mut ids = Vec::with_capacity(mob.len());
            for &c in &mob {
                let cs = &js.coordinates[c];
                let id = CoordId(coordinates.len() as u32);
                if coord_names.insert(cs.name.clone(), id).is_some() {
                    return Err(ModelError::Duplicate {
                        kind: "coordinate",
                        name: cs.name.clone(),
                    });
                }
                local_to_global[c] = id;
                ids.push(id);
                coordinates.push(Coordinate {
                    name: cs.name.clone(),
                    joint: jid,
                    motion_type: cs.motion_type,
                    default_value: cs.default_value,
                    default_speed: cs.default_speed,
                    range: cs.range,
                    clamped: cs.clamped,
                    locked: cs.locked,
                    prescribed: cs.prescribed.clone(),
                });
            }
            let axes = joint_axes(js, &local_to_global)?;
            let mobilizer = joint_mobilizer(js, &axes, &ids)?;
            joints.push(Joint {
                name: js.name.clone(),
                joint_type: js.joint_type,
                mobilizer,
                parent: bodies[k + 1].parent.unwrap_or(BodyId(0)),
                child: BodyId(k as u32 + 1),
                parent_from_f: js.parent_from_f,
                child_from_m: js.child_from_m,
                transform: SpatialTransform { axes },
                coordinates: ids,
            });
        }
        Ok((joints, coordinates, coord_names))
    }

    /// Stage 5: markers on their bodies.
    fn resolve_markers(
        &self,
        names: &Names,
    ) -> Result<(Vec<Marker>, HashMap<String, MarkerId>), ModelError> {
        let mut markers = Vec::new();
        let mut marker_names = HashMap::new();
        for (name, body, loc, fixed) in &self.markers {
            let ctx = format!("marker '{name}'");
            if marker_names
                .insert(name.clone(), MarkerId(markers.len() as u32))
                .is_some()
            {
                return Err(ModelError::Duplicate {
                    kind: "marker",
                    name: name.clone(),
                });
            }
            markers.push(Marker {
                name: name.clone(),
                body: names.body(body, &ctx)?,
                location: *loc,
                fixed: *fixed,
            });
        }
        Ok((markers, marker_names))
    }

    /// Stage 6: wrap objects, validated, on their bodies.
    fn resolve_wraps(
        &self,
        names: &Names,
    ) -> Result<(Vec<WrapObject>, HashMap<String, WrapId>), ModelError> {
        let mut wrap_objects = Vec::new();
        let mut wrap_names: HashMap<String, WrapId> = HashMap::new();
        for w in &self.wraps {
            check_wrap(w)?;
            let id = WrapId(wrap_objects.len() as u32);
            if wrap_names.insert(w.name.clone(), id).is_some() {
                return Err(ModelError::Duplicate {
                    kind: "wrap object",
                    name: w.name.clone(),
                });
            }
            wrap_objects.push(WrapObject {
                name: w.name.clone(),
                body: names.body(&w.body, &format!("wrap object '{}'", w.name))?,
                body_from_wrap: w.body_from_wrap,
                shape: w.shape.clone(),
                quadrant: w.quadrant,
                active: w.active,
            });
        }
        Ok((wrap_objects, wrap_names))
    }

    /// Stage 7: ligaments, path actuators and muscles with their paths (force names unique
    /// across the three).
    #[allow(clippy::type_complexity)]
    fn resolve_forces(
        &self,
        names: &Names,
        wrap_names: &HashMap<String, WrapId>,
    ) -> Result<(Vec<Ligament>, Vec<PathActuator>, Vec<Muscle>), ModelError> {
        let mut force_names: HashMap<String, ()> = HashMap::new();
        let mut check_force_name = |n: &str| -> Result<(), ModelError> {
            if force_names.insert(n.to_string(), ()).is_some() {
                Err(ModelError::Duplicate {
                    kind: "force",
                    name: n.into(),
                })
            } else {
                Ok(())
            }
        };
        let build_path = |spec: &PathSpec, ctx: &str| names.path(spec, ctx, wrap_names);
        let mut ligaments = Vec::new();
        for (name, path, l0, law) in &self.ligaments {
            check_force_name(name)?;
            if !(l0.is_finite() && *l0 > 0.0) {
                return Err(ModelError::InvalidPath {
                    force: format!("ligament '{name}'"),
                    message: format!("resting length {l0} must be > 0"),
                });
            }
            ligaments.push(Ligament {
                name: name.clone(),
                path: build_path(path, &format!("ligament '{name}'"))?,
                resting_length: *l0,
                law: law.clone(),
            });
        }
        let mut actuators = Vec::new();
        for (name, path, f, cr) in &self.actuators {
            check_force_name(name)?;
            actuators.push(PathActuator {
                name: name.clone(),
                path: build_path(path, &format!("path actuator '{name}'"))?,
                optimal_force: *f,
                control_range: *cr,
            });
        }
        let mut muscles = Vec::new();
        for (m, path) in &self.muscles {
            check_force_name(&m.name)?;
            let mut m = m.clone();
            m.path = build_path(path, &format!("muscle '{}'", m.name))?;
            muscles.push(m);
        }
        Ok((ligaments, actuators, muscles))
    }

    /// Stage 8: coordinate couplers.
    fn resolve_couplers(&self, names: &Names) -> Result<Vec<CoordinateCoupler>, ModelError> {
        let mut couplers = Vec::with_capacity(self.couplers.len());
        for (name, ind, dep, f, en) in &self.couplers {
            let ctx = format!("constraint '{name}'");
            couplers.push(CoordinateCoupler {
                name: name.clone(),
                independent: names.coord(ind, &ctx)?,
                dependent: names.coord(dep, &ctx)?,
                function: f.clone(),
                enforced: *en,
            });
        }
        Ok(couplers)
    }
}

/// Which joint moves each input body, and its parent (input indices; `None`: ground).
struct Tree {
    joint_of: Vec<usize>,
    parent_of: Vec<Option<usize>>,
}

/// Body and coordinate ids by name, for the stages after the tree is numbered.
struct Names {
    bodies: HashMap<String, BodyId>,
    coords: HashMap<String, CoordId>,
}

impl Names {
    fn body(&self, name: &str, ctx: &str) -> Result<BodyId, ModelError> {
        self.bodies
            .get(name)
            .copied()
            .ok_or_else(|| ModelError::Unknown {
                kind: "body",
                name: name.into(),
                context: ctx.into(),
            })
    }

    fn coord(&self, name: &str, ctx: &str) -> Result<CoordId, ModelError> {
        self.coords
            .get(name)
            .copied()
            .ok_or_else(|| ModelError::Unknown {
                kind: "coordinate",
                name: name.into(),
                context: ctx.into(),
            })
    }

    /// A path point with its body and coordinates resolved.
    fn path_point(&self, p: &PathPointSpec, ctx: &str) -> Result<PathPoint, ModelError> {
        Ok(match p {
            PathPointSpec::Fixed {
                name,
                body,
                location,
            } => PathPoint::Fixed {
                name: name.clone(),
                body: self.body(body, ctx)?,
                location: *location,
            },
            PathPointSpec::Conditional {
                name,
                body,
                location,
                coordinate,
                range,
            } => PathPoint::Conditional {
                name: name.clone(),
                body: self.body(body, ctx)?,
                location: *location,
                coordinate: self.coord(coordinate, ctx)?,
                range: *range,
            },
            PathPointSpec::Moving {
                name,
                body,
                components,
                default,
            } => {
                let mut comps: [Option<(CoordId, Function)>; 3] = [None, None, None];
                for (i, c) in components.iter().enumerate() {
                    if let Some((cn, f)) = c {
                        comps[i] = Some((self.coord(cn, ctx)?, f.clone()));
                    }
                }
                PathPoint::Moving {
                    name: name.clone(),
                    body: self.body(body, ctx)?,
                    components: comps,
                    default: *default,
                }
            }
        })
    }

    /// A path: its points (at least two) and its wraps (known objects, point ranges that fit).
    fn path(
        &self,
        spec: &PathSpec,
        ctx: &str,
        wrap_names: &HashMap<String, WrapId>,
    ) -> Result<GeometryPath, ModelError> {
        let points = spec
            .points
            .iter()
            .map(|p| self.path_point(p, ctx))
            .collect::<Result<Vec<_>, _>>()?;
        if points.len() < 2 {
            return Err(ModelError::InvalidPath {
                force: ctx.into(),
                message: format!("a path needs at least 2 points, has {}", points.len()),
            });
        }
        let mut wraps = Vec::with_capacity(spec.wraps.len());
        for w in &spec.wraps {
            let id = *wrap_names
                .get(&w.wrap_object)
                .ok_or_else(|| ModelError::Unknown {
                    kind: "wrap object",
                    name: w.wrap_object.clone(),
                    context: ctx.into(),
                })?;
            let n = points.len() as i32;
            let in_range = |v: i32| v < 1 || v <= n;
            let (a, b) = (w.range[0], w.range[1]);
            if !in_range(a) || !in_range(b) || (a >= 1 && b >= 1 && a > b) {
                return Err(ModelError::InvalidPath {
                    force: ctx.into(),
                    message: format!(
                        "wrap over '{}': range [{a}, {b}] must be point numbers 1..={n} \
                         (first <= last) or values below 1 for the ends",
                        w.wrap_object
                    ),
                });
            }
            wraps.push(PathWrap {
                wrap_object: id,
                method: w.method,
                range: w.range,
            });
        }
        Ok(GeometryPath { points, wraps })
    }
}

/// A joint's coordinates (indices into its spec's list) in mobility order: first appearance in
/// the transform axes; every coordinate must drive an axis.
fn joint_mobilities(js: &JointSpec) -> Result<Vec<usize>, ModelError> {
    let mut mob: Vec<usize> = Vec::with_capacity(js.coordinates.len());
    for ax in &js.axes {
        if let Some(c) = ax.coordinate {
            if c >= js.coordinates.len() {
                return Err(ModelError::InvalidJoint {
                    joint: js.name.clone(),
                    message: format!(
                        "transform axis names coordinate #{c}, joint has {}",
                        js.coordinates.len()
                    ),
                });
            }
            if !mob.contains(&c) {
                mob.push(c);
            }
        }
    }
    for c in 0..js.coordinates.len() {
        if !mob.contains(&c) {
            return Err(ModelError::InvalidJoint {
                joint: js.name.clone(),
                message: format!(
                    "coordinate '{}' drives no transform axis",
                    js.coordinates[c].name
                ),
            });
        }
    }
    Ok(mob)
}

/// The six transform axes with unit directions and model coordinate ids; rotation axes and
/// translation axes must each be pairwise non-collinear (as OpenSim checks, tolerance 1e-5).
fn joint_axes(
    js: &JointSpec,
    local_to_global: &[CoordId],
) -> Result<[TransformAxis; 6], ModelError> {
    let mut axes: Vec<TransformAxis> = Vec::with_capacity(6);
    for (i, ax) in js.axes.iter().enumerate() {
        let n = ax.axis.norm();
        if !n.is_finite() || n < 1e-12 {
            return Err(ModelError::InvalidJoint {
                joint: js.name.clone(),
                message: format!("transform axis {} has zero or non-finite direction", i + 1),
            });
        }
        axes.push(TransformAxis {
            axis: ax.axis / n,
            coordinate: ax.coordinate.map(|c| local_to_global[c]),
            function: ax.function.clone(),
        });
    }
    for s in [0usize, 3] {
        for (a, bb) in [(0usize, 1usize), (0, 2), (1, 2)] {
            if axes[s + a].axis.cross(&axes[s + bb].axis).norm() < 1e-5 {
                return Err(ModelError::InvalidJoint {
                    joint: js.name.clone(),
                    message: "collinear transform axes".into(),
                });
            }
        }
    }
    axes.try_into().map_err(|_| ModelError::InvalidJoint {
        joint: js.name.clone(),
        message: "needs six transform axes".into(),
    })
}

/// The mobilizer of a joint: Ball and Free joints get Simbody's Ball and Free mobilizers,
/// which need the type's standard transform (axes x, y, z each driven by the identity of the
/// next coordinate; a ball's translations constant zero); every other joint is FunctionBased.
fn joint_mobilizer(
    js: &JointSpec,
    axes: &[TransformAxis; 6],
    ids: &[CoordId],
) -> Result<Mobilizer, ModelError> {
    let (mobilizer, driven) = match js.joint_type {
        JointType::Ball => (Mobilizer::Ball, 3),
        JointType::Free => (Mobilizer::Free, 6),
        _ => return Ok(Mobilizer::FunctionBased),
    };
    let unit = [Vec3::x(), Vec3::y(), Vec3::z()];
    let standard = axes.iter().enumerate().all(|(i, ax)| {
        let along = ax.axis == unit[i % 3];
        if i < driven {
            along && ax.coordinate == Some(ids[i]) && ax.function.is_identity()
        } else {
            along && ax.coordinate.is_none() && ax.function == Function::Constant(0.0)
        }
    });
    if ids.len() != driven || !standard {
        return Err(ModelError::InvalidJoint {
            joint: js.name.clone(),
            message: format!(
                "a {:?} joint needs its standard transform (rotations about x, y, z{}, each the \
                 identity of its coordinate): Simbody's {:?} mobilizer",
                js.joint_type,
                if driven == 6 {
                    ", then translations along x, y, z"
                } else {
                    ", no translation"
                },
                mobilizer
            ),
        });
    }
    Ok(mobilizer)
}

/// A wrap object's pose and dimensions: finite pose; radius and length >= 0; ellipsoid radii
/// > 0.
fn check_wrap(w: &WrapObjectSpec) -> Result<(), ModelError> {
    let bad = |message: String| ModelError::InvalidWrap {
        wrap: w.name.clone(),
        message,
    };
    let x = &w.body_from_wrap;
    if !(x.p.iter().all(|v| v.is_finite()) && x.r.iter().all(|v| v.is_finite())) {
        return Err(bad("pose is not finite".into()));
    }
    let ok = |v: f64| v.is_finite() && v >= 0.0;
    match &w.shape {
        WrapShape::Cylinder { radius, length } => {
            if !ok(*radius) || !ok(*length) {
                return Err(bad(format!(
                    "cylinder radius {radius} and length {length} must be finite and >= 0"
                )));
            }
        }
        WrapShape::Sphere { radius } => {
            if !ok(*radius) {
                return Err(bad(format!(
                    "sphere radius {radius} must be finite and >= 0"
                )));
            }
        }
        WrapShape::Ellipsoid { radii } => {
            if !radii.iter().all(|v| v.is_finite() && *v > 0.0) {
                return Err(bad(format!(
                    "ellipsoid radii {:?} must be finite and > 0",
                    radii.as_slice()
                )));
            }
        }
        WrapShape::Unsupported { .. } => {}
    }
    Ok(())
}

/// Per body, the coordinates of every joint from it to ground (its own joint's first, then its
/// parent's, ...), as Pinocchio's `supports`.
fn supports(bodies: &[Body], joints: &[Joint]) -> Vec<Vec<CoordId>> {
    bodies
        .iter()
        .map(|body| {
            let mut list = Vec::new();
            let mut cur = body.joint;
            while let Some(j) = cur {
                let joint = &joints[j.index()];
                list.extend_from_slice(&joint.coordinates);
                cur = bodies[joint.parent.index()].joint;
            }
            list
        })
        .collect()
}
