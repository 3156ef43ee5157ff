//! talus-model: the multibody model of talus.
//!
//! What it does: bodies with mass properties, joints (weld, pin, slider, universal, ball,
//! gimbal, planar, free and OpenSim's CustomJoint, the motion of each expressed as one
//! [`SpatialTransform`], its speeds by its [`Mobilizer`]: Simbody's FunctionBased, Ball or
//! Free), coordinates and the maps between coordinate rates and speeds (`N(q)`), the functions
//! that drive joints and paths ([`Function`], OpenSim parity), markers, path points and the
//! *parameters* of path-based forces (ligaments, path actuators, muscles). A [`ModelBuilder`]
//! resolves names and validates; [`Model`] is immutable, topologically ordered, knows each
//! body's support (the coordinates from it to ground) and is `Send + Sync`.
//!
//! What it does not do: kinematics, dynamics and force laws (talus-dynamics), file formats
//! (talus-io, talus-osim).

pub mod coordinate_force;
pub mod edit;
pub mod expression;
pub mod function;
pub mod model;
pub mod spatial;

pub use coordinate_force::{
    CoordinateForce, CoordinateForceLaw, PointSpring, PrescribedForce, PrescribedForceSpec,
};
pub use function::{CubicSpline, Function, PiecewiseLinear, SplineKind};
pub use model::*;
pub use spatial::{Mat3, Transform, Vec3};

/// Errors raised while building a model or a function.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// Two entities of one kind share a name.
    #[error("duplicate {kind} name '{name}'")]
    Duplicate {
        /// Entity kind.
        kind: &'static str,
        /// The name.
        name: String,
    },
    /// A name refers to nothing.
    #[error("unknown {kind} '{name}' in {context}")]
    Unknown {
        /// Entity kind.
        kind: &'static str,
        /// The name.
        name: String,
        /// Where it was referenced.
        context: String,
    },
    /// A body is invalid.
    #[error("body '{body}': {message}")]
    InvalidBody {
        /// Body.
        body: String,
        /// What is wrong.
        message: String,
    },
    /// A joint is invalid.
    #[error("joint '{joint}': {message}")]
    InvalidJoint {
        /// Joint.
        joint: String,
        /// What is wrong.
        message: String,
    },
    /// A path is invalid.
    #[error("{force}: {message}")]
    InvalidPath {
        /// The force owning the path.
        force: String,
        /// What is wrong.
        message: String,
    },
    /// A wrap object is invalid.
    #[error("wrap object '{wrap}': {message}")]
    InvalidWrap {
        /// The wrap object.
        wrap: String,
        /// What is wrong.
        message: String,
    },
    /// A function's data is invalid.
    #[error("invalid function: {0}")]
    InvalidFunction(String),
}
