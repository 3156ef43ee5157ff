//! talus as a library: one dependency for programs that use talus' model, trial data and tools
//! without its command line.
//!
//! Each module is one of the workspace's crates, re-exported as it is:
//!
//! | module | crate | what it holds |
//! |---|---|---|
//! | [`model`] | talus-model | `Model` (immutable, `Send + Sync`), `ModelBuilder`, joints, functions, paths |
//! | [`dynamics`] | talus-dynamics | `Workspace`, kinematics, RNEA, CRBA, forward dynamics, paths |
//! | [`trial`] | talus-trial | `Markers`, `Loads`, `Trajectory`, `Diagnostics`, `Table` |
//! | [`io`] | talus-io | `.trc`, `.sto`/`.mot`, C3D, CSV readers and writers |
//! | [`osim`] | talus-osim | `.osim` models in and out, OpenSim setup files |
//! | [`tools`] | talus-tools | IK, ID, scaling, analyze, joint power, ligament forces |
//! | [`signal`] | talus-signal | OpenSim-parity filters and GCV splines |
//! | [`optim`] | talus-optim | Simbody's LBFGS and L-BFGS-B |
//! | [`foot`] | talus-foot | the five-segment foot (8 or 15 DOF), standalone or grafted |
//! | [`synth`] | talus-synth | synthetic trials with a known truth |
//!
//! Every tool has one shape, `tools::X::run(&Model, &XInput, &XSettings) -> Result<XOutput,
//! ToolError>`, with inputs and outputs in the trial types. `examples/ik_id_power.rs` goes from
//! a model and a trial on disk to joint powers in about thirty lines.

pub use talus_dynamics as dynamics;
pub use talus_foot as foot;
pub use talus_io as io;
pub use talus_model as model;
pub use talus_optim as optim;
pub use talus_osim as osim;
pub use talus_signal as signal;
pub use talus_synth as synth;
pub use talus_tools as tools;
pub use talus_trial as trial;
