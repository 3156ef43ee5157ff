//! OpenSim `<ExternalLoads>` files (the ground-reaction set-up of inverse dynamics) and the
//! [`Loads`] they make from their data table.
//!
//! The reader refuses repeated or missing `ExternalForce` names, an empty body element and an
//! enabled force that applies nothing, naming the file, line and element (see
//! [`ExternalLoads::read`]).

use std::path::Path;

use serde::{Deserialize, Serialize};
use talus_trial::{BodyLoad, LoadSource, Loads, Table};

use crate::doc::OsimError;
use crate::doc::tree::Node;
use crate::doc::xml::{Ctx, Res, child, elements, name_of, text_ref};

use super::{parse_element, props, read_element};

/// One `<ExternalForce>` of an ExternalLoads file. Text values are trimmed; an element that is
/// absent or empty gives `None` (for the identifiers this means "not applied", as in OpenSim).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ExternalForce {
    /// `name` attribute.
    pub name: String,
    /// 1-based line of the `<ExternalForce>` element (0 for a force not read from a file).
    #[serde(default)]
    pub line: u32,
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
    /// 1-based line of the `<ExternalLoads>` element (0 for loads not read from a file).
    #[serde(default)]
    pub line: u32,
    /// The `<ExternalForce>` entries of `<objects>`, in file order.
    pub forces: Vec<ExternalForce>,
    /// `<datafile>`: the `.mot`/`.sto` file holding the force data, as written.
    pub datafile: Option<String>,
    /// `<external_loads_model_kinematics_file>`, as written.
    pub external_loads_model_kinematics_file: Option<String>,
    /// `<lowpass_cutoff_frequency_for_load_kinematics>` in Hz (OpenSim: negative = no filter).
    pub lowpass_cutoff_frequency_for_load_kinematics: Option<f64>,
}

impl ExternalLoads {
    /// Reads an ExternalLoads file (`<ExternalLoads>` as the root or a child of
    /// `<OpenSimDocument>`).
    ///
    /// # Validation
    /// * every `<ExternalForce>` has a `name`, and no two share one;
    /// * `<applied_to_body>` is given and not empty; `<force_expressed_in_body>` and
    ///   `<point_expressed_in_body>` are either absent (ground, OpenSim's default) or name a
    ///   body;
    /// * an enabled force applies something: `<force_identifier>` or `<torque_identifier>` is
    ///   given (an empty identifier means "not applied", as in OpenSim).
    ///
    /// # Errors
    /// An [`OsimError`] naming the file, line and element: an unreadable file, malformed XML,
    /// no `<ExternalLoads>` (the message lists the elements found), a cutoff frequency that is
    /// not a number, an `isDisabled` that is not a boolean, or a file that breaks a validation
    /// rule.
    pub fn read(path: impl AsRef<Path>) -> Result<ExternalLoads, OsimError> {
        read_element(path.as_ref(), "ExternalLoads", read)
    }

    /// Parses the text of an ExternalLoads file; `path` names it in messages.
    ///
    /// # Errors
    /// As [`ExternalLoads::read`].
    pub fn from_str(text: &str, path: impl AsRef<Path>) -> Result<ExternalLoads, OsimError> {
        parse_element(text, path.as_ref(), "ExternalLoads", read)
    }

    /// The loads these forces apply: each enabled `<ExternalForce>` becomes a
    /// [`talus_trial::BodyLoad`] whose force, point and torque are the three `data` columns its
    /// identifiers name (OpenSim's `Storage::getColumnIndicesForIdentifier`: the columns whose
    /// label starts with the identifier, in file order), with the frames it names; `file` (this
    /// ExternalLoads file, also the path of the errors) and `datafile` (as given, for
    /// [`LoadSource::ExternalLoads`]) say where they came from. Bodies are checked against a
    /// model by the tool that applies the loads.
    ///
    /// # Errors
    /// An [`OsimError`] in `file` at the force's line, naming the ExternalForce and the
    /// identifier, when an identifier does not match exactly three columns; one at the
    /// `<ExternalLoads>` line when the data's times are not strictly increasing or two forces
    /// share a name.
    pub fn to_loads(&self, data: &Table, file: &str, datafile: &str) -> Result<Loads, OsimError> {
        let mut out = Vec::new();
        for f in self.forces.iter().filter(|f| !f.is_disabled) {
            let columns =
                |what: &str, id: &Option<String>| identifier_columns(data, file, f, what, id);
            out.push(BodyLoad {
                name: f.name.clone(),
                body: f.applied_to_body.clone(),
                force_expressed_in: f.force_expressed_in_body.clone(),
                point_expressed_in: f.point_expressed_in_body.clone(),
                force: columns("force", &f.force_identifier)?,
                point: columns("point", &f.point_identifier)?,
                torque: columns("torque", &f.torque_identifier)?,
                source: LoadSource::ExternalLoads {
                    file: file.to_string(),
                    datafile: datafile.to_string(),
                },
            });
        }
        Loads::new(data.time.clone(), out).map_err(|e| OsimError {
            path: file.to_string(),
            line: self.line,
            column: 0,
            element: "ExternalLoads".into(),
            message: format!("load data {datafile}: {e}"),
        })
    }
}

impl ExternalLoads {
    /// The OpenSim 4 XML text of these loads (`<OpenSimDocument Version="40000">`, tabs), as
    /// [`ExternalLoads::read`] reads it back: `isDisabled` written only when true, an absent
    /// identifier or kinematics file as an empty element, an absent cut-off as `-1` (OpenSim's
    /// "no filter"). Names and texts are XML-escaped. Unsigned (the caller signs it).
    pub fn to_xml(&self) -> String {
        let esc = |t: &str| {
            t.replace('&', "&amp;")
                .replace('<', "&lt;")
                .replace('>', "&gt;")
                .replace('"', "&quot;")
        };
        let leaf = |s: &mut String, tabs: usize, tag: &str, v: Option<&str>| {
            s.push_str(&"\t".repeat(tabs));
            match v {
                Some(v) => s.push_str(&format!("<{tag}>{}</{tag}>\n", esc(v))),
                None => s.push_str(&format!("<{tag} />\n")),
            }
        };
        let mut s = format!(
            "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<OpenSimDocument Version=\"40000\">\n\t<ExternalLoads name=\"{}\">\n\t\t<objects>\n",
            esc(&self.name)
        );
        for f in &self.forces {
            s.push_str(&format!(
                "\t\t\t<ExternalForce name=\"{}\">\n",
                esc(&f.name)
            ));
            if f.is_disabled {
                leaf(&mut s, 4, "isDisabled", Some("true"));
            }
            leaf(&mut s, 4, "applied_to_body", Some(&f.applied_to_body));
            leaf(
                &mut s,
                4,
                "force_expressed_in_body",
                Some(&f.force_expressed_in_body),
            );
            leaf(
                &mut s,
                4,
                "point_expressed_in_body",
                Some(&f.point_expressed_in_body),
            );
            leaf(&mut s, 4, "force_identifier", f.force_identifier.as_deref());
            leaf(&mut s, 4, "point_identifier", f.point_identifier.as_deref());
            leaf(
                &mut s,
                4,
                "torque_identifier",
                f.torque_identifier.as_deref(),
            );
            if let Some(d) = &f.data_source_name {
                leaf(&mut s, 4, "data_source_name", Some(d));
            }
            s.push_str("\t\t\t</ExternalForce>\n");
        }
        s.push_str("\t\t</objects>\n\t\t<groups />\n");
        leaf(&mut s, 2, "datafile", self.datafile.as_deref());
        leaf(
            &mut s,
            2,
            "external_loads_model_kinematics_file",
            self.external_loads_model_kinematics_file.as_deref(),
        );
        let cutoff = self
            .lowpass_cutoff_frequency_for_load_kinematics
            .unwrap_or(-1.0);
        leaf(
            &mut s,
            2,
            "lowpass_cutoff_frequency_for_load_kinematics",
            Some(&format!("{cutoff}")),
        );
        s.push_str("\t</ExternalLoads>\n</OpenSimDocument>\n");
        s
    }
}

/// The values per row of the three columns of `data` whose label starts with the
/// `what` identifier of force `f` (`None` when it has none).
fn identifier_columns(
    data: &Table,
    file: &str,
    f: &ExternalForce,
    what: &str,
    identifier: &Option<String>,
) -> Result<Option<Vec<[f64; 3]>>, OsimError> {
    let Some(id) = identifier
        .as_deref()
        .map(str::trim)
        .filter(|s| !s.is_empty())
    else {
        return Ok(None);
    };
    let idx: Vec<usize> = data
        .labels
        .iter()
        .enumerate()
        .filter(|(_, l)| l.starts_with(id))
        .map(|(i, _)| i)
        .collect();
    let [a, b, c] = idx[..] else {
        return Err(OsimError {
            path: file.to_string(),
            line: f.line,
            column: 0,
            element: "ExternalForce".into(),
            message: format!(
                "ExternalForce '{}': {what} identifier '{id}' matches {} columns of the load data, expected 3",
                f.name,
                idx.len()
            ),
        });
    };
    Ok(Some(
        (0..data.nrows())
            .map(|r| {
                let row = data.row(r);
                [row[a], row[b], row[c]]
            })
            .collect(),
    ))
}

fn read(cx: &Ctx, root: Node) -> Res<ExternalLoads> {
    let mut out = ExternalLoads {
        name: name_of(root).to_string(),
        line: cx.line(root),
        datafile: filled(root, "datafile"),
        external_loads_model_kinematics_file: filled(root, "external_loads_model_kinematics_file"),
        lowpass_cutoff_frequency_for_load_kinematics: props::number(
            cx,
            root,
            "lowpass_cutoff_frequency_for_load_kinematics",
        )?
        .map(|v| v.value),
        ..ExternalLoads::default()
    };
    let forces = child(root, "objects")
        .into_iter()
        .flat_map(elements)
        .filter(|n| n.tag_name() == "ExternalForce");
    for f in forces {
        let force = read_force(cx, f)?;
        if let Some(first) = out.forces.iter().find(|g| g.name == force.name) {
            return Err(cx.err(
                f,
                format!(
                    "ExternalForce '{}': the name of the ExternalForce at line {} again",
                    force.name, first.line
                ),
            ));
        }
        out.forces.push(force);
    }
    Ok(out)
}

/// The trimmed text of child `tag`, `None` when it is absent or empty (kept as written
/// otherwise, `Unassigned` included).
fn filled(node: Node, tag: &str) -> Option<String> {
    child(node, tag)
        .map(|c| text_ref(c).into_owned())
        .filter(|s| !s.is_empty())
}

/// Reads one `<ExternalForce>` and checks its names.
fn read_force(cx: &Ctx, f: Node) -> Res<ExternalForce> {
    let name = name_of(f).trim().to_string();
    // An error located at `node` about `element`.
    let empty = |node: Node, element: &str, what: &str| OsimError {
        element: element.to_string(),
        ..cx.err(node, format!("ExternalForce '{name}': {what}"))
    };
    if name.is_empty() {
        return Err(empty(
            f,
            "ExternalForce",
            "no name: every ExternalForce needs one",
        ));
    }
    let applied_to_body = filled(f, "applied_to_body")
        .ok_or_else(|| empty(f, "applied_to_body", "missing or empty <applied_to_body>"))?;
    // A frame is ground when its element is absent, as in OpenSim; an empty one names nothing.
    let frame = |tag: &str| match child(f, tag) {
        None => Ok("ground".to_string()),
        Some(c) if text_ref(c).is_empty() => Err(empty(
            c,
            tag,
            &format!("<{tag}> is empty: name a body, or leave the element out for ground"),
        )),
        Some(c) => Ok(text_ref(c).into_owned()),
    };
    let force = ExternalForce {
        line: cx.line(f),
        is_disabled: props::flag(cx, f, "isDisabled", false)?,
        applied_to_body,
        force_expressed_in_body: frame("force_expressed_in_body")?,
        point_expressed_in_body: frame("point_expressed_in_body")?,
        force_identifier: filled(f, "force_identifier"),
        point_identifier: filled(f, "point_identifier"),
        torque_identifier: filled(f, "torque_identifier"),
        data_source_name: filled(f, "data_source_name"),
        name: name.clone(),
    };
    if !force.is_disabled && force.force_identifier.is_none() && force.torque_identifier.is_none() {
        return Err(empty(
            f,
            "force_identifier",
            "applies nothing: <force_identifier> and <torque_identifier> are both missing or empty",
        ));
    }
    Ok(force)
}
