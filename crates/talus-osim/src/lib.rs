//! talus-osim: OpenSim's XML documents.
//!
//! * [`doc`]: a typed reading of `.osim` model files (OpenSim 3.x and 4.x, normalised to 4.x
//!   semantics) with line numbers and warnings;
//! * [`convert`]: `OsimDocument -> Model` ([`load_model`]);
//! * [`export`]: any `Model` to an OpenSim 4 `.osim` ([`write_osim`]);
//! * [`id_forces`]: the forces OpenSim's `InverseDynamicsTool` applies that talus's ID
//!   leaves out;
//! * [`setup`]: typed readings of the tool setups (inverse kinematics, inverse dynamics,
//!   scaling, analyses), of standalone marker and IK task sets and of ExternalLoads files
//!   (with the [`talus_trial::Loads`] they make from their data), every value with its line.
//!
//! Nothing here resolves paths against a working directory or runs a tool: paths are kept as
//! written, and the tools live in talus-tools.

pub mod doc;

pub use doc::{OsimDocument, OsimError, Warning};
pub mod convert;

pub use convert::{LoadedModel, load_model, to_model};
pub mod export;
pub mod id_forces;
pub mod setup;

pub use export::{model_to_osim_string, polynomial_law_curve, write_osim};
