//! `InverseKinematicsTool` setups.

use std::path::Path;

use crate::doc::OsimError;
use crate::doc::tree::Node;
use crate::doc::xml::{Ctx, Res, name_of};

use super::{IkTaskSet, Located, parse_element, props, read_element, tasks};

/// An `InverseKinematicsTool` setup: every property talus knows, as written.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct IkSetup {
    /// `name` attribute (OpenSim names the outputs after it).
    pub name: String,
    /// 1-based line of the tool element.
    pub line: u32,
    /// `model_file` (path as written).
    pub model_file: Option<Located<String>>,
    /// `marker_file`: the `.trc` (path as written).
    pub marker_file: Option<Located<String>>,
    /// `coordinate_file`: coordinates for `from_file` coordinate tasks (path as written).
    pub coordinate_file: Option<Located<String>>,
    /// `time_range` (s); OpenSim's default is the whole trial.
    pub time_range: Option<Located<(f64, f64)>>,
    /// `results_directory` (path as written; OpenSim's default `./`).
    pub results_directory: Option<Located<String>>,
    /// `output_motion_file` (path as written).
    pub output_motion_file: Option<Located<String>>,
    /// `report_errors` (OpenSim's default true).
    pub report_errors: Option<Located<bool>>,
    /// `report_marker_locations` (OpenSim's default false).
    pub report_marker_locations: Option<Located<bool>>,
    /// `constraint_weight` (OpenSim's default infinity: constraints enforced).
    pub constraint_weight: Option<Located<f64>>,
    /// `accuracy` of the solution (OpenSim's default 1e-5).
    pub accuracy: Option<Located<f64>>,
    /// `IKTaskSet`, inline or read from the file its `file` attribute names.
    pub tasks: Option<IkTaskSet>,
}

impl IkSetup {
    /// Reads an `InverseKinematicsTool` setup file.
    ///
    /// # Errors
    /// An unreadable file, malformed XML, no `<InverseKinematicsTool>` (the message lists the
    /// elements found), a malformed number or boolean, or a bad task (see [`crate::setup`]).
    pub fn read(path: impl AsRef<Path>) -> Result<IkSetup, OsimError> {
        let path = path.as_ref();
        read_element(path, "InverseKinematicsTool", |cx, n| read(cx, n, path))
    }

    /// Parses the text of a setup; `path` names it in messages and locates the task file a
    /// `<IKTaskSet file="...">` names.
    ///
    /// # Errors
    /// As [`IkSetup::read`].
    pub fn from_str(text: &str, path: impl AsRef<Path>) -> Result<IkSetup, OsimError> {
        let path = path.as_ref();
        parse_element(text, path, "InverseKinematicsTool", |cx, n| {
            read(cx, n, path)
        })
    }
}

fn read(cx: &Ctx, tool: Node, path: &Path) -> Res<IkSetup> {
    Ok(IkSetup {
        name: name_of(tool).to_string(),
        line: cx.line(tool),
        model_file: props::text(cx, tool, "model_file"),
        marker_file: props::text(cx, tool, "marker_file"),
        coordinate_file: props::text(cx, tool, "coordinate_file"),
        time_range: props::pair(cx, tool, "time_range")?,
        results_directory: props::text(cx, tool, "results_directory"),
        output_motion_file: props::text(cx, tool, "output_motion_file"),
        report_errors: props::boolean(cx, tool, "report_errors")?,
        report_marker_locations: props::boolean(cx, tool, "report_marker_locations")?,
        constraint_weight: props::number(cx, tool, "constraint_weight")?,
        accuracy: props::number(cx, tool, "accuracy")?,
        tasks: tasks::read_child(cx, tool, path)?,
    })
}
