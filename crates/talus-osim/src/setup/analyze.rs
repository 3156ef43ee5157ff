//! `AnalyzeTool` setups and their `AnalysisSet`.

use std::path::Path;

use crate::doc::OsimError;
use crate::doc::tree::Node;
use crate::doc::xml::{Ctx, Res, name_of, set_objects};

use super::{Located, parse_element, props, read_element};

/// An `AnalyzeTool` setup: every property talus knows, as written.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AnalyzeSetup {
    /// `name` attribute (OpenSim names the outputs after it).
    pub name: String,
    /// 1-based line of the tool element.
    pub line: u32,
    /// `model_file` (path as written).
    pub model_file: Option<Located<String>>,
    /// `coordinates_file`: a `.mot`/`.sto` of coordinates (path as written).
    pub coordinates_file: Option<Located<String>>,
    /// `speeds_file` (path as written).
    pub speeds_file: Option<Located<String>>,
    /// `states_file` (path as written).
    pub states_file: Option<Located<String>>,
    /// `external_loads_file` (path as written).
    pub external_loads_file: Option<Located<String>>,
    /// `force_set_files`: extra force sets (paths as written).
    pub force_set_files: Option<Located<Vec<String>>>,
    /// `replace_force_set` (OpenSim's default false).
    pub replace_force_set: Option<Located<bool>>,
    /// `initial_time` (s).
    pub initial_time: Option<Located<f64>>,
    /// `final_time` (s).
    pub final_time: Option<Located<f64>>,
    /// `lowpass_cutoff_frequency_for_coordinates` (Hz; negative: no filtering, OpenSim's
    /// default -1).
    pub lowpass_cutoff_frequency_for_coordinates: Option<Located<f64>>,
    /// `results_directory` (path as written; OpenSim's default `./`).
    pub results_directory: Option<Located<String>>,
    /// `output_precision` (significant digits; OpenSim's default 8).
    pub output_precision: Option<Located<i64>>,
    /// The `AnalysisSet` entries in file order.
    pub analyses: Vec<Analysis>,
}

/// One entry of an `AnalysisSet`.
#[derive(Debug, Clone, PartialEq)]
pub struct Analysis {
    /// `name` attribute.
    pub name: String,
    /// `on` (OpenSim's default true).
    pub on: bool,
    /// `start_time` (s; OpenSim's default -infinity).
    pub start_time: f64,
    /// `end_time` (s; OpenSim's default infinity).
    pub end_time: f64,
    /// `step_interval` (OpenSim's default 1).
    pub step_interval: i64,
    /// `in_degrees` (OpenSim's default true).
    pub in_degrees: bool,
    /// The analysis type and its own properties.
    pub kind: AnalysisKind,
    /// 1-based line of the element.
    pub line: u32,
}

/// The type of an analysis, with the properties of the types talus knows.
#[derive(Debug, Clone, PartialEq)]
pub enum AnalysisKind {
    /// `MuscleAnalysis`.
    MuscleAnalysis(MuscleAnalysisSetup),
    /// `BodyKinematics`.
    BodyKinematics(BodyKinematicsSetup),
    /// `InverseDynamics`.
    InverseDynamics(InverseDynamicsAnalysisSetup),
    /// `StaticOptimization`.
    StaticOptimization(StaticOptimizationSetup),
    /// Any other analysis, by its element name (e.g. `PointKinematics`); its properties are
    /// not read.
    Unsupported(String),
}

impl AnalysisKind {
    /// The element (OpenSim class) name.
    pub fn element_name(&self) -> &str {
        match self {
            AnalysisKind::MuscleAnalysis(_) => "MuscleAnalysis",
            AnalysisKind::BodyKinematics(_) => "BodyKinematics",
            AnalysisKind::InverseDynamics(_) => "InverseDynamics",
            AnalysisKind::StaticOptimization(_) => "StaticOptimization",
            AnalysisKind::Unsupported(name) => name,
        }
    }
}

/// `MuscleAnalysis` properties (OpenSim's defaults when absent).
#[derive(Debug, Clone, PartialEq)]
pub struct MuscleAnalysisSetup {
    /// `muscle_list` (default `all`).
    pub muscle_list: Vec<String>,
    /// `moment_arm_coordinate_list` (default `all`).
    pub moment_arm_coordinate_list: Vec<String>,
    /// `compute_moments` (default true).
    pub compute_moments: bool,
}

/// `BodyKinematics` properties (OpenSim's defaults when absent).
#[derive(Debug, Clone, PartialEq)]
pub struct BodyKinematicsSetup {
    /// `bodies` (default `all`; `center_of_mass` is the whole-body centre of mass).
    pub bodies: Vec<String>,
    /// `express_results_in_body_local_frame` (default false).
    pub express_results_in_body_local_frame: bool,
}

/// `InverseDynamics` analysis properties (OpenSim's defaults when absent).
#[derive(Debug, Clone, PartialEq)]
pub struct InverseDynamicsAnalysisSetup {
    /// `use_model_force_set` (default true).
    pub use_model_force_set: bool,
}

/// `StaticOptimization` properties (OpenSim's defaults when absent).
#[derive(Debug, Clone, PartialEq)]
pub struct StaticOptimizationSetup {
    /// `use_model_force_set` (default true).
    pub use_model_force_set: bool,
    /// `activation_exponent` (default 2).
    pub activation_exponent: f64,
    /// `use_muscle_physiology` (default true).
    pub use_muscle_physiology: bool,
    /// `optimizer_convergence_criterion` (default 1e-4).
    pub optimizer_convergence_criterion: f64,
    /// `optimizer_max_iterations` (default 100).
    pub optimizer_max_iterations: i64,
}

impl AnalyzeSetup {
    /// Reads an `AnalyzeTool` setup file.
    ///
    /// # Errors
    /// An unreadable file, malformed XML, no `<AnalyzeTool>` (the message lists the elements
    /// found), or a malformed number or boolean (see [`crate::setup`]).
    pub fn read(path: impl AsRef<Path>) -> Result<AnalyzeSetup, OsimError> {
        read_element(path.as_ref(), "AnalyzeTool", read)
    }

    /// Parses the text of a setup; `path` names it in messages.
    ///
    /// # Errors
    /// As [`AnalyzeSetup::read`].
    pub fn from_str(text: &str, path: impl AsRef<Path>) -> Result<AnalyzeSetup, OsimError> {
        parse_element(text, path.as_ref(), "AnalyzeTool", read)
    }
}

fn read(cx: &Ctx, tool: Node) -> Res<AnalyzeSetup> {
    Ok(AnalyzeSetup {
        name: name_of(tool).to_string(),
        line: cx.line(tool),
        model_file: props::text(cx, tool, "model_file"),
        coordinates_file: props::text(cx, tool, "coordinates_file"),
        speeds_file: props::text(cx, tool, "speeds_file"),
        states_file: props::text(cx, tool, "states_file"),
        external_loads_file: props::text(cx, tool, "external_loads_file"),
        force_set_files: props::list(cx, tool, "force_set_files"),
        replace_force_set: props::boolean(cx, tool, "replace_force_set")?,
        initial_time: props::number(cx, tool, "initial_time")?,
        final_time: props::number(cx, tool, "final_time")?,
        lowpass_cutoff_frequency_for_coordinates: props::number(
            cx,
            tool,
            "lowpass_cutoff_frequency_for_coordinates",
        )?,
        results_directory: props::text(cx, tool, "results_directory"),
        output_precision: props::integer(cx, tool, "output_precision")?,
        analyses: set_objects(tool, "AnalysisSet")
            .into_iter()
            .map(|a| read_analysis(cx, a))
            .collect::<Res<_>>()?,
    })
}

fn read_analysis(cx: &Ctx, a: Node) -> Res<Analysis> {
    let names = |tag: &str| props::list(cx, a, tag).map_or(vec!["all".to_string()], |l| l.value);
    let kind = match a.tag_name() {
        "MuscleAnalysis" => AnalysisKind::MuscleAnalysis(MuscleAnalysisSetup {
            muscle_list: names("muscle_list"),
            moment_arm_coordinate_list: names("moment_arm_coordinate_list"),
            compute_moments: props::flag(cx, a, "compute_moments", true)?,
        }),
        "BodyKinematics" => AnalysisKind::BodyKinematics(BodyKinematicsSetup {
            bodies: names("bodies"),
            express_results_in_body_local_frame: props::flag(
                cx,
                a,
                "express_results_in_body_local_frame",
                false,
            )?,
        }),
        "InverseDynamics" => AnalysisKind::InverseDynamics(InverseDynamicsAnalysisSetup {
            use_model_force_set: props::flag(cx, a, "use_model_force_set", true)?,
        }),
        "StaticOptimization" => AnalysisKind::StaticOptimization(StaticOptimizationSetup {
            use_model_force_set: props::flag(cx, a, "use_model_force_set", true)?,
            activation_exponent: props::number(cx, a, "activation_exponent")?
                .map_or(2.0, |v| v.value),
            use_muscle_physiology: props::flag(cx, a, "use_muscle_physiology", true)?,
            optimizer_convergence_criterion: props::number(
                cx,
                a,
                "optimizer_convergence_criterion",
            )?
            .map_or(1e-4, |v| v.value),
            optimizer_max_iterations: props::integer(cx, a, "optimizer_max_iterations")?
                .map_or(100, |v| v.value),
        }),
        other => AnalysisKind::Unsupported(other.to_string()),
    };
    Ok(Analysis {
        name: name_of(a).to_string(),
        on: props::flag(cx, a, "on", true)?,
        start_time: props::number(cx, a, "start_time")?.map_or(f64::NEG_INFINITY, |v| v.value),
        end_time: props::number(cx, a, "end_time")?.map_or(f64::INFINITY, |v| v.value),
        step_interval: props::integer(cx, a, "step_interval")?.map_or(1, |v| v.value),
        in_degrees: props::flag(cx, a, "in_degrees", true)?,
        kind,
        line: cx.line(a),
    })
}
