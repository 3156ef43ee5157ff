//! OpenSim `<ExternalLoads>` XML files (the ground-reaction set-up of inverse dynamics).
//!
//! The reader refuses repeated or missing `ExternalForce` names, an empty body element and an
//! enabled force that applies nothing, naming the line and the element (see
//! [`parse_external_loads`]).

use crate::IoError;
use crate::atomic::{display_name, read_to_string};
use crate::error::{Location, Rule};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One `<ExternalForce>` of an ExternalLoads file. Text values are trimmed; an element that is
/// absent or empty gives `None` (for the identifiers this means "not applied", as in OpenSim).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ExternalForce {
    /// `name` attribute.
    pub name: String,
    /// `<isDisabled>` (false when absent).
    pub is_disabled: bool,
    /// `<applied_to_body>`: body that receives the force.
    pub applied_to_body: String,
    /// `<force_expressed_in_body>` (OpenSim's default `ground` when absent).
    pub force_expressed_in_body: String,
    /// `<point_expressed_in_body>` (default `ground`).
    pub point_expressed_in_body: String,
    /// `<force_identifier>`: column prefix of the force, e.g. `ground_force_v` (columns
    /// `ground_force_vx/vy/vz`).
    pub force_identifier: Option<String>,
    /// `<point_identifier>`: column prefix of the point of application.
    pub point_identifier: Option<String>,
    /// `<torque_identifier>`: column prefix of the torque.
    pub torque_identifier: Option<String>,
    /// `<data_source_name>` (often `Unassigned`).
    pub data_source_name: Option<String>,
}

/// Content of an OpenSim ExternalLoads XML file. Paths are kept as written: resolve them
/// relative to the XML file's folder.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ExternalLoads {
    /// `name` attribute of `<ExternalLoads>` (may be empty).
    pub name: String,
    /// The `<ExternalForce>` entries, in file order.
    pub forces: Vec<ExternalForce>,
    /// `<datafile>`: the `.mot`/`.sto` file holding the force data, as written.
    pub datafile: Option<String>,
    /// `<external_loads_model_kinematics_file>`, as written.
    pub external_loads_model_kinematics_file: Option<String>,
    /// `<lowpass_cutoff_frequency_for_load_kinematics>` in Hz (OpenSim: negative = no filter).
    pub lowpass_cutoff_frequency_for_load_kinematics: Option<f64>,
}

/// Reads an ExternalLoads XML file; see [`parse_external_loads`].
///
/// # Errors
/// [`IoError::Io`] if unreadable; otherwise as [`parse_external_loads`].
pub fn read_external_loads(path: impl AsRef<Path>) -> Result<ExternalLoads, IoError> {
    let path = path.as_ref();
    let text = read_to_string(path)?;
    parse_external_loads(&text, &display_name(path))
}

/// Parses ExternalLoads XML text (with or without an `<OpenSimDocument>` root); `path` is used
/// in messages.
///
/// # Validation
/// * every `<ExternalForce>` has a `name`, and no two share one;
/// * `<applied_to_body>` is given and not empty; `<force_expressed_in_body>` and
///   `<point_expressed_in_body>` are either absent (ground, OpenSim's default) or name a body;
/// * an enabled force applies something: `<force_identifier>` or `<torque_identifier>` is
///   given (an empty identifier means "not applied", as in OpenSim).
///
/// # Errors
/// [`IoError::Parse`] naming `path` and the line: malformed XML, no `<ExternalLoads>` element,
/// a non-numeric cutoff frequency or `isDisabled` that is not true/false.
/// [`IoError::Invalid`] naming the line and the element ([`crate::Rule::DuplicateLabel`],
/// [`crate::Rule::EmptyName`]) for a file that breaks a validation rule.
pub fn parse_external_loads(text: &str, path: &str) -> Result<ExternalLoads, IoError> {
    let doc = roxmltree::Document::parse(text).map_err(|e| {
        let p = e.pos();
        IoError::parse(path, p.row as usize, format!("malformed XML: {e}"))
    })?;
    let line_of = |n: roxmltree::Node| doc.text_pos_at(n.range().start).row as usize;
    let root = doc
        .descendants()
        .find(|n| n.has_tag_name("ExternalLoads"))
        .ok_or_else(|| IoError::parse(path, 1, "no <ExternalLoads> element"))?;
    let mut out = ExternalLoads {
        name: root.attribute("name").unwrap_or("").to_string(),
        ..ExternalLoads::default()
    };
    out.datafile = non_empty(child_text(root, "datafile", &line_of));
    out.external_loads_model_kinematics_file = non_empty(child_text(
        root,
        "external_loads_model_kinematics_file",
        &line_of,
    ));
    if let Some((s, line)) = child_text(
        root,
        "lowpass_cutoff_frequency_for_load_kinematics",
        &line_of,
    ) && !s.is_empty()
    {
        let v = s.parse::<f64>().map_err(|_| {
            IoError::parse(
                path,
                line,
                format!(
                    "<lowpass_cutoff_frequency_for_load_kinematics>: cannot parse '{s}' as a number"
                ),
            )
        })?;
        out.lowpass_cutoff_frequency_for_load_kinematics = Some(v);
    }
    let mut lines: Vec<usize> = Vec::new();
    for f in root
        .descendants()
        .filter(|n| n.has_tag_name("ExternalForce"))
    {
        let line = line_of(f);
        let force = read_force(f, line, path, &line_of)?;
        if let Some(i) = out.forces.iter().position(|g| g.name == force.name) {
            return Err(IoError::invalid(
                path,
                Location::Line(line),
                Rule::DuplicateLabel,
                Some(&force.name),
                format!(
                    "<ExternalForce name='{}'>: the name of the ExternalForce at line {} again",
                    force.name, lines[i]
                ),
            ));
        }
        out.forces.push(force);
        lines.push(line);
    }
    Ok(out)
}

/// The trimmed text and line of the child `tag` of `n`, if there is one.
fn child_text(
    n: roxmltree::Node,
    tag: &str,
    line_of: &impl Fn(roxmltree::Node) -> usize,
) -> Option<(String, usize)> {
    n.children()
        .find(|c| c.has_tag_name(tag))
        .map(|c| (c.text().unwrap_or("").trim().to_string(), line_of(c)))
}

/// The text of a child element, `None` when it is absent or empty.
fn non_empty(v: Option<(String, usize)>) -> Option<String> {
    v.map(|(s, _)| s).filter(|s| !s.is_empty())
}

/// Reads one `<ExternalForce>` (at `line`) and checks its names.
fn read_force(
    f: roxmltree::Node,
    line: usize,
    path: &str,
    line_of: &impl Fn(roxmltree::Node) -> usize,
) -> Result<ExternalForce, IoError> {
    let name = f.attribute("name").unwrap_or("").trim().to_string();
    let empty = |line: usize, element: &str, what: &str| {
        IoError::invalid(
            path,
            Location::Line(line),
            Rule::EmptyName,
            Some(element),
            format!("<ExternalForce name='{name}'>: {what}"),
        )
    };
    if name.is_empty() {
        return Err(empty(
            line,
            "ExternalForce",
            "no name: every ExternalForce needs one",
        ));
    }
    let is_disabled = match child_text(f, "isDisabled", line_of) {
        None => false,
        Some((s, l)) => match s.to_ascii_lowercase().as_str() {
            "" | "false" | "0" => false,
            "true" | "1" => true,
            _ => {
                return Err(IoError::parse(
                    path,
                    l,
                    format!(
                        "<ExternalForce name='{name}'> <isDisabled>: '{s}', expected true or false"
                    ),
                ));
            }
        },
    };
    let applied_to_body =
        non_empty(child_text(f, "applied_to_body", line_of)).ok_or_else(|| {
            empty(
                line,
                "applied_to_body",
                "missing or empty <applied_to_body>",
            )
        })?;
    // A frame is ground when its element is absent, as in OpenSim; an empty one names nothing.
    let frame = |tag: &str| match child_text(f, tag, line_of) {
        None => Ok("ground".to_string()),
        Some((s, l)) if s.is_empty() => Err(empty(
            l,
            tag,
            &format!("<{tag}> is empty: name a body, or leave the element out for ground"),
        )),
        Some((s, _)) => Ok(s),
    };
    let force = ExternalForce {
        is_disabled,
        applied_to_body,
        force_expressed_in_body: frame("force_expressed_in_body")?,
        point_expressed_in_body: frame("point_expressed_in_body")?,
        force_identifier: non_empty(child_text(f, "force_identifier", line_of)),
        point_identifier: non_empty(child_text(f, "point_identifier", line_of)),
        torque_identifier: non_empty(child_text(f, "torque_identifier", line_of)),
        data_source_name: non_empty(child_text(f, "data_source_name", line_of)),
        name: name.clone(),
    };
    if !force.is_disabled && force.force_identifier.is_none() && force.torque_identifier.is_none() {
        return Err(empty(
            line,
            "force_identifier",
            "applies nothing: <force_identifier> and <torque_identifier> are both missing or empty",
        ));
    }
    Ok(force)
}
