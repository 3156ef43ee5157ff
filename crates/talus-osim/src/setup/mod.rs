//! Typed reading of the OpenSim setup documents gait labs pass around: the tool setups
//! ([`IkSetup`] for `InverseKinematicsTool`, [`IdSetup`] for `InverseDynamicsTool`,
//! [`ScaleSetup`] for `ScaleTool`, [`AnalyzeSetup`] for `AnalyzeTool`) and the standalone
//! [`MarkerSetFile`] (`<MarkerSet>`) and [`IkTaskSet`] (`<IKTaskSet>`) files, and the
//! [`ExternalLoads`] files of inverse dynamics with the [`talus_trial::Loads`] they make from
//! their data table ([`ExternalLoads::to_loads`]).
//!
//! OpenSim's rules, as its `Object` reader applies them:
//! * a tool element is the root or a child of `<OpenSimDocument>`;
//! * a property that is absent, empty or `Unassigned` is absent (`None`); a tool's properties
//!   are kept as written, each with its line ([`Located`]), and OpenSim's defaults are applied
//!   by whoever runs the tool;
//! * file paths are kept as written (OpenSim resolves them against the setup's folder when it
//!   is run from there; resolving is the caller's job). The one exception is a set given by a
//!   `file` attribute (`<IKTaskSet file="tasks.xml"/>`), which is read here, relative to the
//!   folder of the document that names it, as OpenSim does;
//! * `time_range` is two numbers; booleans are `true`/`false` (any case) or `1`/`0`;
//! * entries of a set (IK tasks, measurements, scales, markers, analyses) are kept in file
//!   order with OpenSim's defaults for what they leave out, and their own line.
//!
//! [`tool_element`] says which tool a setup is for (its root element, or the first element of
//! `<OpenSimDocument>`), for a caller that dispatches on it.
//!
//! Errors are [`OsimError`]s naming the file, line and element: a missing required element, a
//! number or boolean that does not parse, an unknown entry type, or a document without the
//! tool element asked for (the message lists the elements found instead).

mod analyze;
mod id;
mod ik;
mod loads;
mod markers;
mod props;
mod scale;
mod tasks;

pub use analyze::{
    Analysis, AnalysisKind, AnalyzeSetup, BodyKinematicsSetup, InverseDynamicsAnalysisSetup,
    MuscleAnalysisSetup, StaticOptimizationSetup,
};
pub use id::IdSetup;
pub use ik::IkSetup;
pub use loads::{ExternalForce, ExternalLoads};
pub use markers::MarkerSetFile;
pub use scale::{
    BodyScaleSetup, GenericModelMakerSetup, ManualScaleSetup, MarkerPairSetup, MarkerPlacerSetup,
    MeasurementSetup, ModelScalerSetup, ScaleSetup, ScaleStep,
};
pub use tasks::{CoordinateTaskValue, IkCoordinateTask, IkMarkerTask, IkTaskSet};

use std::path::Path;

use crate::doc::OsimError;
use crate::doc::tree::Node;
use crate::doc::xml::{self, Ctx, Res, child, elements};

/// A value read from a setup, with the 1-based line of the element that holds it.
#[derive(Debug, Clone, PartialEq)]
pub struct Located<T> {
    /// The value.
    pub value: T,
    /// 1-based line of its element.
    pub line: u32,
}

/// Reads `path` and hands the context and the element `tag` (the root, or a child of
/// `<OpenSimDocument>`) to `read`.
pub(crate) fn read_element<T>(
    path: &Path,
    tag: &str,
    read: impl FnOnce(&Ctx, Node) -> Res<T>,
) -> Res<T> {
    let text = read_text(path)?;
    parse_element(&text, path, tag, read)
}

/// As [`read_element`] on the text of `path` already in memory.
pub(crate) fn parse_element<T>(
    text: &str,
    path: &Path,
    tag: &str,
    read: impl FnOnce(&Ctx, Node) -> Res<T>,
) -> Res<T> {
    let display = path.display().to_string();
    let (doc, line_starts) = xml::parse_tree(text, &display)?;
    let ctx = Ctx {
        doc: &doc,
        path: &display,
        warnings: Vec::new(),
        line_starts,
    };
    let root = doc.root_element();
    let node = find_element(&ctx, root, tag)?;
    read(&ctx, node)
}

/// The element `tag`: `root` itself or one of its children.
fn find_element<'b, 'input>(
    ctx: &Ctx<'_, 'input>,
    root: Node<'b, 'input>,
    tag: &str,
) -> Res<Node<'b, 'input>> {
    if root.tag_name() == tag {
        return Ok(root);
    }
    if let Some(n) = child(root, tag) {
        return Ok(n);
    }
    let found: Vec<&str> = if root.tag_name() == "OpenSimDocument" {
        elements(root).map(|n| n.tag_name()).collect()
    } else {
        vec![root.tag_name()]
    };
    Err(ctx.err(
        root,
        format!(
            "no <{tag}> element (found: {})",
            if found.is_empty() {
                "nothing".to_string()
            } else {
                found.join(", ")
            }
        ),
    ))
}

/// The tool element of a setup document, with its line: the root element, or the first
/// element child of `<OpenSimDocument>` (the object OpenSim's `run-tool` makes from the file),
/// e.g. `InverseKinematicsTool`. Which tools a caller can run is the caller's business.
///
/// # Errors
/// An unreadable or non-UTF-8 file, malformed XML, or an `<OpenSimDocument>` holding no element.
pub fn tool_element(path: impl AsRef<Path>) -> Result<Located<String>, OsimError> {
    let path = path.as_ref();
    let text = read_text(path)?;
    let display = path.display().to_string();
    let (doc, line_starts) = xml::parse_tree(&text, &display)?;
    let ctx = Ctx {
        doc: &doc,
        path: &display,
        warnings: Vec::new(),
        line_starts,
    };
    let root = doc.root_element();
    let tool = if root.tag_name() == "OpenSimDocument" {
        elements(root)
            .next()
            .ok_or_else(|| ctx.err(root, "no tool element in <OpenSimDocument>"))?
    } else {
        root
    };
    Ok(Located {
        value: tool.tag_name().to_string(),
        line: ctx.line(tool),
    })
}

/// The text of a setup file; an unreadable or non-UTF-8 file is an error with line 0.
fn read_text(path: &Path) -> Res<String> {
    let whole_file = |message: String| OsimError {
        path: path.display().to_string(),
        line: 0,
        column: 0,
        element: String::new(),
        message,
    };
    let bytes = std::fs::read(path).map_err(|e| whole_file(format!("cannot read file: {e}")))?;
    String::from_utf8(bytes).map_err(|e| whole_file(format!("not valid UTF-8: {e}")))
}
