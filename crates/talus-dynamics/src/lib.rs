//! talus-dynamics: kinematics and dynamics of a [`talus_model::Model`].
//!
//! What it does: positions, velocities and accelerations of every body, marker and point;
//! analytic point and frame Jacobians; inverse dynamics by the recursive Newton-Euler
//! algorithm in coordinate space; the mass matrix by the composite-rigid-body algorithm;
//! forward dynamics; geometry-path lengths, lengthening speeds and moment arms (with OpenSim's
//! wrapping over cylinders, spheres and ellipsoids); ligament and
//! path-actuator force laws and their generalized forces.
//!
//! What it does not do: read files, filter signals, or enforce constraints (OpenSim's inverse
//! dynamics ignores constraints too; see NOTATION.md).
//!
//! Conventions (NOTATION.md has the full list): spatial vectors are Plücker coordinates
//! expressed in ground *at the ground origin*, angular part first: a motion `V = [omega; v_O]`
//! where `v_O` is the velocity of the body point that coincides with the ground origin, a force
//! `F = [n_O; f]` with the moment about the ground origin. Generalized speeds are the
//! coordinate rates (`u = qd`), as Simbody's FunctionBased mobilizer used by OpenSim's
//! CustomJoint.
//!
//! Every algorithm has one shape: `f(&Model, &mut Workspace, inputs) -> output`; kernels do not
//! allocate after the workspace is made.

pub mod dynamics;
mod joint;
pub mod kinematics;
pub mod path;
mod wrap;

pub use dynamics::{BodyLoad, forward_dynamics, inverse_dynamics, mass_matrix};
pub use kinematics::{
    Workspace, frame_jacobian, point_forces_to_generalized, point_jacobian, point_jacobian_into,
};
pub use path::{
    PathKinematics, ligament_tension, path_geometry, path_kinematics, path_kinematics_into,
    path_length,
};
