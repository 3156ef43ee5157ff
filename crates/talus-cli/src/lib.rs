//! talus-cli: the `talus` command. The only crate that knows about paths, working directories
//! and terminals; everything it computes comes from the library crates.

pub mod analyze_cmd;
pub mod completions;
pub mod data_range;
pub mod demo;
pub mod events_cmd;
pub mod foot_cmd;
pub mod id_cmd;
pub mod ik_cmd;
pub mod info;
pub mod inspect;
pub mod kinematics_cmd;
pub mod plan;
pub mod pressure_cmd;
pub mod report;
pub mod run_cmd;
pub mod scale_cmd;
pub mod setup;
pub mod values;
pub mod warnings;
