//! talus-tools: the algorithms of talus as pure functions over in-memory data.
//!
//! What it does: coordinate trajectories matched to a model ([`motion`]); inverse dynamics of a
//! trial as OpenSim's InverseDynamicsTool does it ([`id`]). What it does not do: read or write
//! files (talus-cli does), or know about paths and working directories.

pub mod analyze;
pub mod motion;

pub use motion::{CoordinateTrajectory, coordinates_from_table};
pub mod id;

pub use id::{IdOutput, IdSettings, run_inverse_dynamics};
pub mod ik;
pub mod scale;
