//! Forces that act on one coordinate as a generalized force: OpenSim's
//! `SpringGeneralizedForce` and `CoordinateLimitForce`; and OpenSim's `PointToPointSpring`,
//! a linear spring between two body points.

use crate::model::{BodyId, CoordId};
use crate::spatial::Vec3;

/// OpenSim's `PrescribedForce`, as given to [`crate::ModelBuilder::add_prescribed_force`]
/// (body by name). Each component is a function of time; `None` applies nothing (a missing
/// point: the frame's origin).
#[derive(Debug, Clone, PartialEq)]
pub struct PrescribedForceSpec {
    /// Name.
    pub name: String,
    /// The body of its frame.
    pub body: String,
    /// The frame in the body (`body_from_frame`).
    pub frame: crate::Transform,
    /// Force (N): in ground when `force_is_global`, else in the frame.
    pub force: Option<[crate::Function; 3]>,
    /// Point (m): in ground when `point_is_global`, else in the frame.
    pub point: Option<[crate::Function; 3]>,
    /// Torque (N m), expressed as the force.
    pub torque: Option<[crate::Function; 3]>,
    /// `pointIsGlobal`.
    pub point_is_global: bool,
    /// `forceIsGlobal`.
    pub force_is_global: bool,
}

/// A [`PrescribedForceSpec`] with its body resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct PrescribedForce {
    /// The spec (its `body` the name).
    pub spec: PrescribedForceSpec,
    /// The body.
    pub body: BodyId,
}

/// OpenSim's `PointToPointSpring`: with `r = p2 - p1` (points in ground) and `d = |r|`, the
/// tension `T = stiffness (d - rest_length)` pulls `p1` toward `p2` (`T r/d` on body 1 at
/// `p1`, the opposite on body 2 at `p2`); a compressed spring pushes.
#[derive(Debug, Clone, PartialEq)]
pub struct PointSpring {
    /// Name.
    pub name: String,
    /// First body and its point (m, body frame).
    pub body1: BodyId,
    /// Point on `body1`.
    pub point1: Vec3,
    /// Second body.
    pub body2: BodyId,
    /// Point on `body2`.
    pub point2: Vec3,
    /// N/m.
    pub stiffness: f64,
    /// m.
    pub rest_length: f64,
}

/// The law of a [`CoordinateForce`], in SI units (rad or m for coordinate values).
#[derive(Debug, Clone, PartialEq)]
pub enum CoordinateForceLaw {
    /// `SpringGeneralizedForce`: `tau = -stiffness (q - rest_length) - viscosity qdot`.
    Spring {
        /// N m/rad or N/m.
        stiffness: f64,
        /// rad or m.
        rest_length: f64,
        /// N m s/rad or N s/m.
        viscosity: f64,
    },
    /// `CoordinateLimitForce` (OpenSim's `calcLimitForce`): beyond each limit a spring whose
    /// stiffness rises from 0 to its value over `transition` by Simbody's quintic step
    /// (`10t^3 - 15t^4 + 6t^5`), and damping scaled by the same steps:
    /// `tau = -K_up(q) (q - q_up) + K_low(q) (q_low - q) - damping (s_up + s_low) qdot`.
    /// OpenSim's properties are per degree for rotational coordinates; here they are
    /// converted (stiffness and damping per rad, limits and transition in rad).
    Limit {
        /// Upper limit (rad or m).
        upper_limit: f64,
        /// Stiffness beyond it (N m/rad or N/m).
        upper_stiffness: f64,
        /// Lower limit (rad or m).
        lower_limit: f64,
        /// Stiffness below it.
        lower_stiffness: f64,
        /// Damping (N m s/rad or N s/m) where a limit is engaged.
        damping: f64,
        /// Width of the stiffness's rise (rad or m).
        transition: f64,
    },
    /// `ExpressionBasedCoordinateForce`: `tau = expression(q, qdot)` (SI units).
    Expression {
        /// The expression as written.
        text: String,
        /// Parsed ([`crate::expression`]).
        expr: crate::expression::Expr,
    },
}

/// A generalized force on one coordinate.
#[derive(Debug, Clone, PartialEq)]
pub struct CoordinateForce {
    /// Name.
    pub name: String,
    /// OpenSim class (`SpringGeneralizedForce`, `CoordinateLimitForce`).
    pub kind: &'static str,
    /// The coordinate it acts on.
    pub coordinate: CoordId,
    /// Its law.
    pub law: CoordinateForceLaw,
}

/// Simbody's `Function::Step` from `y0` at `x0` to `y1` at `x1` (quintic, flat outside).
fn step(y0: f64, y1: f64, x0: f64, x1: f64, x: f64) -> f64 {
    let t = ((x - x0) / (x1 - x0)).clamp(0.0, 1.0);
    y0 + (y1 - y0) * t * t * t * (10.0 + t * (6.0 * t - 15.0))
}

impl CoordinateForceLaw {
    /// The generalized force at coordinate value `q` and speed `qdot`.
    pub fn generalized_force(&self, q: f64, qdot: f64) -> f64 {
        match *self {
            CoordinateForceLaw::Expression { ref expr, .. } => expr.eval(q, qdot),
            CoordinateForceLaw::Spring {
                stiffness,
                rest_length,
                viscosity,
            } => -stiffness * (q - rest_length) - viscosity * qdot,
            CoordinateForceLaw::Limit {
                upper_limit,
                upper_stiffness,
                lower_limit,
                lower_stiffness,
                damping,
                transition,
            } => {
                let s_up = step(0.0, 1.0, upper_limit, upper_limit + transition, q);
                let s_low = step(1.0, 0.0, lower_limit - transition, lower_limit, q);
                -upper_stiffness * s_up * (q - upper_limit)
                    + lower_stiffness * s_low * (lower_limit - q)
                    - damping * (s_up + s_low) * qdot
            }
        }
    }
}
