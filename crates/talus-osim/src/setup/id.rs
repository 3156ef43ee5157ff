//! `InverseDynamicsTool` setups.

use std::path::Path;

use crate::doc::OsimError;
use crate::doc::tree::Node;
use crate::doc::xml::{Ctx, Res, name_of};

use super::{Located, parse_element, props, read_element};

/// An `InverseDynamicsTool` setup: every property talus knows, as written.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct IdSetup {
    /// `name` attribute.
    pub name: String,
    /// 1-based line of the tool element.
    pub line: u32,
    /// `model_file` (path as written).
    pub model_file: Option<Located<String>>,
    /// `coordinates_file`: a `.mot`/`.sto` of coordinates (path as written).
    pub coordinates_file: Option<Located<String>>,
    /// `external_loads_file`: an ExternalLoads XML (path as written).
    pub external_loads_file: Option<Located<String>>,
    /// `lowpass_cutoff_frequency_for_coordinates` (Hz; negative: no filtering, OpenSim's
    /// default -1).
    pub lowpass_cutoff_frequency_for_coordinates: Option<Located<f64>>,
    /// `time_range` (s); OpenSim's default is the whole motion.
    pub time_range: Option<Located<(f64, f64)>>,
    /// `forces_to_exclude`: force names or groups (`All`, `Actuators`, `Muscles`, ...).
    pub forces_to_exclude: Option<Located<Vec<String>>>,
    /// `results_directory` (path as written; OpenSim's default `./`).
    pub results_directory: Option<Located<String>>,
    /// `output_gen_force_file` (file name in `results_directory`; OpenSim's default
    /// `inverse_dynamics.sto`).
    pub output_gen_force_file: Option<Located<String>>,
    /// `joints_to_report_body_forces`: joint names.
    pub joints_to_report_body_forces: Option<Located<Vec<String>>>,
    /// `output_body_forces_file` (file name in `results_directory`).
    pub output_body_forces_file: Option<Located<String>>,
}

impl IdSetup {
    /// Reads an `InverseDynamicsTool` setup file.
    ///
    /// # Errors
    /// An unreadable file, malformed XML, no `<InverseDynamicsTool>` (the message lists the
    /// elements found), or a malformed number (see [`crate::setup`]).
    pub fn read(path: impl AsRef<Path>) -> Result<IdSetup, OsimError> {
        read_element(path.as_ref(), "InverseDynamicsTool", read)
    }

    /// Parses the text of a setup; `path` names it in messages.
    ///
    /// # Errors
    /// As [`IdSetup::read`].
    pub fn from_str(text: &str, path: impl AsRef<Path>) -> Result<IdSetup, OsimError> {
        parse_element(text, path.as_ref(), "InverseDynamicsTool", read)
    }
}

fn read(cx: &Ctx, tool: Node) -> Res<IdSetup> {
    Ok(IdSetup {
        name: name_of(tool).to_string(),
        line: cx.line(tool),
        model_file: props::text(cx, tool, "model_file"),
        coordinates_file: props::text(cx, tool, "coordinates_file"),
        external_loads_file: props::text(cx, tool, "external_loads_file"),
        lowpass_cutoff_frequency_for_coordinates: props::number(
            cx,
            tool,
            "lowpass_cutoff_frequency_for_coordinates",
        )?,
        time_range: props::pair(cx, tool, "time_range")?,
        forces_to_exclude: props::list(cx, tool, "forces_to_exclude"),
        results_directory: props::text(cx, tool, "results_directory"),
        output_gen_force_file: props::text(cx, tool, "output_gen_force_file"),
        joints_to_report_body_forces: props::list(cx, tool, "joints_to_report_body_forces"),
        output_body_forces_file: props::text(cx, tool, "output_body_forces_file"),
    })
}
