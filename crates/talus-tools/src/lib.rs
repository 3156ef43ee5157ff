//! talus-tools: the tools of talus as pure functions over a trial's in-memory data.
//!
//! Every tool has the same shape: a module with
//! `run(model: &Model, input: &XInput, settings: &XSettings) -> Result<XOutput, ToolError>`
//! (and `run_with_progress(.., progress: &mut dyn FnMut(done, total))` where it is long).
//! Inputs are the trial types of talus-trial ([`talus_trial::Markers`],
//! [`talus_trial::Table`], [`talus_trial::Loads`], [`talus_trial::Trajectory`]); outputs carry
//! a [`talus_trial::Trajectory`] where they have coordinates, labelled
//! [`talus_trial::Table`]s for tabular results and a [`talus_trial::Diagnostics`]; settings are
//! plain data (serde, `Default` = the tool's defaults). The tools:
//! * [`ik`]: inverse kinematics, per frame (OpenSim's objective) or by the Kalman smoother;
//! * [`id`]: inverse dynamics of a trial as OpenSim's InverseDynamicsTool;
//! * [`scale`]: OpenSim's ScaleTool (factors, model scaling, marker placement);
//! * [`analyze`]: path lengths, speeds, tensions and moment arms over a motion;
//! * [`body_kinematics`]: positions, orientations, velocities and accelerations of the bodies'
//!   centres of mass and of the whole model's (OpenSim's BodyKinematics);
//! * [`segment_angles`]: relative foot segment angles in the anatomical planes (thesis 3.4.1);
//! * [`power`]: joint powers `tau * qd`;
//! * [`ligament_forces`]: ligament tensions and their generalized forces over a trajectory.
//!
//! [`motion`] matches coordinate tables to a model (and refuses tables that are not a motion
//! of it, or hold values that are no coordinate). No tool returns a number that is not
//! finite: each checks its results last and returns [`ToolError::NonFinite`] naming the
//! quantity, column and time instead. What this crate does not do: read or write
//! files (talus-cli does), or know about paths and working directories.

pub mod analyze;
pub mod body_kinematics;
mod error;
pub mod events;
mod finite;
pub mod id;
pub mod ik;
pub mod ligament_forces;
pub mod motion;
pub mod power;
pub mod scale;
pub mod segment_angles;
mod serde_f64;

pub use error::{LoadComponent, TaskKind, ToolError};
pub use id::{IdInput, IdOutput, IdSettings};
pub use motion::{CoordinateTrajectory, coordinates_from_table};
