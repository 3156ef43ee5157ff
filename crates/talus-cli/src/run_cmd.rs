//! `talus run SETUP.xml`: runs the OpenSim tool a setup file is for, as `opensim-cmd run-tool`
//! does, by handing the setup to the command of that tool (`talus scale`, `ik`, `id` or
//! `analyze` with `--setup SETUP.xml` and no other flag; an AnalyzeTool with a BodyKinematics
//! runs `talus kinematics`, and one with a MuscleAnalysis and a BodyKinematics runs both, their
//! files written all or none).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use talus_osim::setup::{AnalysisKind, AnalyzeSetup, tool_element};

use crate::report::{Global, Summary, print_tool_warnings};
use crate::warnings::{load_model, print_warnings};
use crate::{analyze_cmd, id_cmd, ik_cmd, kinematics_cmd, scale_cmd};

/// A tool `talus run` runs, by the talus command that runs it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tool {
    /// `ScaleTool`: `talus scale`.
    Scale,
    /// `InverseKinematicsTool`: `talus ik`.
    Ik,
    /// `InverseDynamicsTool`: `talus id`.
    Id,
    /// `AnalyzeTool` with a MuscleAnalysis (`talus analyze`) and/or a BodyKinematics (`talus
    /// kinematics`).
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
InverseDynamicsTool (talus id) and AnalyzeTool with a MuscleAnalysis (talus analyze) and/or a \
BodyKinematics (talus kinematics)";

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
        if analyses_run(&setup) == (false, false) {
            let found: Vec<String> = setup
                .analyses
                .iter()
                .filter(|a| a.on)
                .map(|a| format!("{} '{}' (line {})", a.kind.element_name(), a.name, a.line))
                .collect();
            bail!(
                "{}:{}: AnalyzeTool '{}' runs {}, no MuscleAnalysis or BodyKinematics; {CAN_RUN}",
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

/// Whether an AnalyzeTool setup has a MuscleAnalysis and a BodyKinematics that are on.
fn analyses_run(setup: &AnalyzeSetup) -> (bool, bool) {
    let has = |f: fn(&AnalysisKind) -> bool| setup.analyses.iter().any(|a| a.on && f(&a.kind));
    (
        has(|k| matches!(k, AnalysisKind::MuscleAnalysis(_))),
        has(|k| matches!(k, AnalysisKind::BodyKinematics(_))),
    )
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
        Tool::Analyze => {
            let doc = AnalyzeSetup::read(setup)
                .with_context(|| format!("cannot read setup {}", setup.display()))?;
            let kinematics = kinematics_cmd::KinematicsFlags {
                setup: setup_path.clone(),
                ..kinematics_cmd::KinematicsFlags::default()
            };
            let analyze = analyze_cmd::AnalyzeFlags {
                setup: setup_path,
                ..analyze_cmd::AnalyzeFlags::default()
            };
            match analyses_run(&doc) {
                (true, true) => analyze_and_kinematics(&analyze, &kinematics, &doc, g),
                (false, true) => kinematics_cmd::run(&kinematics, g),
                _ => analyze_cmd::run(&analyze, g),
            }
        }
    }
}

/// An AnalyzeTool with a MuscleAnalysis and a BodyKinematics: both on one reading of the
/// model, every file of both written or none.
fn analyze_and_kinematics(
    analyze: &analyze_cmd::AnalyzeFlags,
    kinematics: &kinematics_cmd::KinematicsFlags,
    doc: &AnalyzeSetup,
    g: Global,
) -> Result<Summary> {
    let start = std::time::Instant::now();
    let mut aj = analyze_cmd::job_from(analyze)?;
    let kj = kinematics_cmd::job_from(kinematics)?;
    // talus analyze's note that the BodyKinematics is not run does not hold here.
    let path = aj.setup.clone().unwrap_or_default();
    let bk_notes: Vec<String> = doc
        .analyses
        .iter()
        .filter(|a| matches!(a.kind, AnalysisKind::BodyKinematics(_)))
        .map(|a| format!("{}:{}: BodyKinematics '", path.display(), a.line))
        .collect();
    aj.notes
        .retain(|n| !bk_notes.iter().any(|p| n.starts_with(p)));
    print_warnings(&aj.notes);
    print_warnings(&kj.notes);
    let mut sum = Summary::new("analyze");
    sum.step("read model");
    let lm = load_model(&aj.model)
        .with_context(|| format!("cannot load model {}", aj.model.display()))?;
    let mut plan = analyze_cmd::files(&aj, &lm.model);
    kinematics_cmd::add_outputs(&kj, &lm.model, &mut plan);
    sum.files = plan;
    sum.files.check(g.force)?;
    if g.dry_run {
        return Ok(sum);
    }
    sum.step("read coordinates");
    let table = analyze_cmd::read_coordinates(&aj.coordinates, &mut aj.settings, g)?;
    let analysis = analyze_cmd::prepare(&lm.model, &table, &aj)?;
    print_tool_warnings(analysis.diagnostics(), g);
    sum.tool_warnings(analysis.diagnostics());
    let (bk, traj) = kinematics_cmd::prepare(&kj, &lm, g, &mut sum)?;
    let mut outputs = crate::plan::Outputs::new(&sum.files)?;
    let none = outputs.none_written();
    analyze_cmd::stage(&aj, &lm.model, &analysis, &mut outputs, &mut |_| {})
        .and_then(|()| kinematics_cmd::stage(&kj, &lm.model, &bk, &traj, &mut outputs))
        .map_err(|e| anyhow::anyhow!("{e:#}; {none}"))?;
    sum.written = outputs.commit()?;
    sum.end_step();
    sum.model_warnings(&crate::warnings::take_model_warnings());
    let secs = start.elapsed().as_secs_f64();
    sum.figure("frames", analysis.nframes());
    sum.figure("elements", analysis.names().len());
    sum.figure("kinematics_frames", traj.nframes());
    sum.figure("seconds", secs);
    sum.line(format!(
        "analyze: MuscleAnalysis {} frames x {} elements, BodyKinematics {} frames, {} files in {:.1} ms",
        analysis.nframes(),
        analysis.names().len(),
        traj.nframes(),
        sum.written.len(),
        secs * 1e3
    ));
    Ok(sum)
}
