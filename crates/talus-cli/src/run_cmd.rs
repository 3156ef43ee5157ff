//! `talus run SETUP.xml`: runs the OpenSim tool a setup file is for, as `opensim-cmd run-tool`
//! does, by handing the setup to the command of that tool (`talus scale`, `ik`, `id` or
//! `analyze` with `--setup SETUP.xml` and no other flag).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use talus_osim::setup::{AnalysisKind, AnalyzeSetup, tool_element};

use crate::report::{Global, Summary};
use crate::{analyze_cmd, id_cmd, ik_cmd, scale_cmd};

/// A tool `talus run` runs, by the talus command that runs it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tool {
    /// `ScaleTool`: `talus scale`.
    Scale,
    /// `InverseKinematicsTool`: `talus ik`.
    Ik,
    /// `InverseDynamicsTool`: `talus id`.
    Id,
    /// `AnalyzeTool` with a MuscleAnalysis: `talus analyze`.
    Analyze,
}

/// The tools `talus run` runs, by setup element.
pub const TOOLS: [(&str, Tool); 4] = [
    ("ScaleTool", Tool::Scale),
    ("InverseKinematicsTool", Tool::Ik),
    ("InverseDynamicsTool", Tool::Id),
    ("AnalyzeTool", Tool::Analyze),
];

/// What `talus run` can run, for messages.
const CAN_RUN: &str = "talus run runs ScaleTool (talus scale), InverseKinematicsTool (talus ik), \
InverseDynamicsTool (talus id) and AnalyzeTool with a MuscleAnalysis (talus analyze)";

/// The tool of the setup element `element`, if talus runs it.
pub fn tool_for(element: &str) -> Option<Tool> {
    TOOLS
        .iter()
        .find(|(name, _)| *name == element)
        .map(|(_, tool)| *tool)
}

/// The tool that runs the setup at `path`.
///
/// # Errors
/// An unreadable or malformed setup; a tool talus does not run (named with its line, with the
/// list of what talus runs); an AnalyzeTool without a MuscleAnalysis that is on (its analyses
/// named).
pub fn tool_of(path: &Path) -> Result<Tool> {
    let tool =
        tool_element(path).with_context(|| format!("cannot read setup {}", path.display()))?;
    let Some(kind) = tool_for(&tool.value) else {
        bail!(
            "{}:{}: {} is not a tool talus runs; {CAN_RUN}",
            path.display(),
            tool.line,
            tool.value
        );
    };
    if kind == Tool::Analyze {
        let setup = AnalyzeSetup::read(path)
            .with_context(|| format!("cannot read setup {}", path.display()))?;
        let on = |a: &&talus_osim::setup::Analysis| a.on;
        if !setup
            .analyses
            .iter()
            .filter(on)
            .any(|a| matches!(a.kind, AnalysisKind::MuscleAnalysis(_)))
        {
            let found: Vec<String> = setup
                .analyses
                .iter()
                .filter(on)
                .map(|a| format!("{} '{}' (line {})", a.kind.element_name(), a.name, a.line))
                .collect();
            bail!(
                "{}:{}: AnalyzeTool '{}' runs {}, no MuscleAnalysis; {CAN_RUN}",
                path.display(),
                setup.line,
                setup.name,
                if found.is_empty() {
                    "no analysis that is on".to_string()
                } else {
                    found.join(", ")
                }
            );
        }
    }
    Ok(kind)
}

/// The command: the tool's command with `--setup` = `setup` and nothing else.
///
/// # Errors
/// As [`tool_of`], then the error of the tool's command.
pub fn run(setup: &Path, g: Global) -> Result<Summary> {
    let setup_path = Some(PathBuf::from(setup));
    match tool_of(setup)? {
        Tool::Scale => scale_cmd::run(
            &scale_cmd::ScaleFlags {
                setup: setup.to_path_buf(),
                ..scale_cmd::ScaleFlags::default()
            },
            g,
        ),
        Tool::Ik => ik_cmd::run(
            &ik_cmd::IkFlags {
                setup: setup_path,
                ..ik_cmd::IkFlags::default()
            },
            g,
        ),
        Tool::Id => id_cmd::run(
            &id_cmd::IdFlags {
                setup: setup_path,
                ..id_cmd::IdFlags::default()
            },
            g,
        ),
        Tool::Analyze => analyze_cmd::run(
            &analyze_cmd::AnalyzeFlags {
                setup: setup_path,
                ..analyze_cmd::AnalyzeFlags::default()
            },
            g,
        ),
    }
}
