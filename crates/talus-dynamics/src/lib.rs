//! talus-dynamics: kinematics and dynamics of a [`talus_model::Model`].
//!
//! What it does: positions, velocities and accelerations of every body, marker and point;
//! analytic point and frame Jacobians (in mobility space, and `d/dq` for IK); inverse dynamics
//! by the recursive Newton-Euler algorithm in mobility space; the mass matrix by the
//! composite-rigid-body algorithm; forward dynamics honouring coordinate couplers;
//! geometry-path lengths, lengthening speeds and moment arms (with OpenSim's wrapping over
//! cylinders, spheres and ellipsoids); ligament and path-actuator force laws and their
//! generalized forces.
//!
//! What it does not do: read files, filter signals, or enforce constraints other than the
//! couplers in forward dynamics (OpenSim's inverse dynamics ignores constraints too; see
//! NOTATION.md).
//!
//! Conventions (NOTATION.md has the full list): spatial vectors are Plücker coordinates
//! expressed in ground *at the ground origin*, angular part first: a motion `V = [omega; v_O]`
//! where `v_O` is the velocity of the body point that coincides with the ground origin, a force
//! `F = [n_O; f]` with the moment about the ground origin. Generalized speeds `u` are those of
//! each joint's Simbody mobilizer ([`talus_model::Mobilizer`]): the coordinate rates for
//! FunctionBased joints (OpenSim's CustomJoint and the one-axis-per-coordinate joints), the
//! angular (and linear) velocity in the joint's F frame for Ball and Free joints.
//!
//! Every algorithm has one shape: `f(&Model, &mut Workspace, inputs) -> output`; kernels do not
//! allocate after the workspace is made. A kernel that reads a kinematic stage checks that it
//! was computed (a panic names the missing `Workspace::update_*` call).

mod coupling;
pub mod dynamics;
mod joint;
pub mod kinematics;
pub mod path;
mod wrap;

pub use coupling::Coupling;
pub use dynamics::{
    BodyLoad, ForwardDynamicsError, forward_dynamics, inverse_dynamics, mass_matrix,
};
pub use kinematics::{
    Workspace, frame_jacobian, generalized_forces_to_dq, point_forces_to_generalized,
    point_jacobian, point_jacobian_dq_into, point_jacobian_into,
};
pub use path::{
    PathKinematics, ligament_tension, path_geometry, path_kinematics, path_kinematics_into,
    path_length,
};
