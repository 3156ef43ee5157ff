//! `IKTaskSet`: the marker and coordinate tasks of inverse kinematics and marker placement,
//! inline in a tool or in a file of its own.

use std::path::{Path, PathBuf};

use crate::doc::OsimError;
use crate::doc::tree::Node;
use crate::doc::xml::{Ctx, Res, child, elements, name_of, text_ref};

use super::{props, read_element};

/// How deep `<IKTaskSet file="...">` may point to another such file (a file naming itself
/// would otherwise never end).
const MAX_FILE_DEPTH: usize = 8;

/// An `IKMarkerTask`: fit the model marker of that name to the experimental one.
#[derive(Debug, Clone, PartialEq)]
pub struct IkMarkerTask {
    /// Marker name.
    pub name: String,
    /// `apply` (OpenSim's default: true).
    pub apply: bool,
    /// `weight`, dimensionless (OpenSim's default: 0).
    pub weight: f64,
    /// 1-based line of the task element.
    pub line: u32,
}

/// Where the target of a coordinate task comes from (`value_type`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CoordinateTaskValue {
    /// `default_value` (OpenSim's default): the coordinate's default value in the model.
    DefaultValue,
    /// `manual_value`: the task's `value` (rad or m; OpenSim's default 0).
    ManualValue(f64),
    /// `from_file`: per frame from the tool's coordinate file.
    FromFile,
}

/// An `IKCoordinateTask`: hold a coordinate near a target.
#[derive(Debug, Clone, PartialEq)]
pub struct IkCoordinateTask {
    /// Coordinate name.
    pub name: String,
    /// `apply` (OpenSim's default: true).
    pub apply: bool,
    /// `weight`, dimensionless (OpenSim's default: 0).
    pub weight: f64,
    /// The target.
    pub value: CoordinateTaskValue,
    /// 1-based line of the task element.
    pub line: u32,
}

/// An `IKTaskSet`, every task in file order (those with `apply` false included).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct IkTaskSet {
    /// `name` attribute.
    pub name: String,
    /// The file that holds the tasks when the set was given as `<IKTaskSet file="...">`
    /// (resolved against the folder of the document naming it), else `None`.
    pub file: Option<PathBuf>,
    /// Marker tasks.
    pub markers: Vec<IkMarkerTask>,
    /// Coordinate tasks.
    pub coordinates: Vec<IkCoordinateTask>,
    /// 1-based line of the `<IKTaskSet>` element (in `file` when there is one).
    pub line: u32,
}

impl IkTaskSet {
    /// Reads a file holding an `<IKTaskSet>` (the root, or a child of `<OpenSimDocument>`).
    ///
    /// # Errors
    /// An unreadable file, malformed XML, no `<IKTaskSet>`, or a bad task (see
    /// [`crate::setup`]).
    pub fn read(path: impl AsRef<Path>) -> Result<IkTaskSet, OsimError> {
        read_file(path.as_ref(), 0)
    }

    /// Parses the text of an IKTaskSet file; `path` names it in messages and locates the
    /// files it refers to.
    ///
    /// # Errors
    /// As [`IkTaskSet::read`].
    pub fn from_str(text: &str, path: impl AsRef<Path>) -> Result<IkTaskSet, OsimError> {
        let path = path.as_ref();
        super::parse_element(text, path, "IKTaskSet", |cx, n| {
            read_set_node(cx, n, path, 0)
        })
    }
}

fn read_file(path: &Path, depth: usize) -> Res<IkTaskSet> {
    read_element(path, "IKTaskSet", |cx, n| read_set_node(cx, n, path, depth))
}

/// The `<IKTaskSet>` child of `owner`, if any (read from its file when it names one).
/// `path` is the document being read.
pub(crate) fn read_child(cx: &Ctx, owner: Node, path: &Path) -> Res<Option<IkTaskSet>> {
    child(owner, "IKTaskSet")
        .map(|n| read_set_node(cx, n, path, 0))
        .transpose()
}

/// An `<IKTaskSet>` element: its tasks, or those of the file its `file` attribute names.
fn read_set_node(cx: &Ctx, set: Node, path: &Path, depth: usize) -> Res<IkTaskSet> {
    if let Some(f) = set
        .attribute("file")
        .map(str::trim)
        .filter(|f| !f.is_empty())
    {
        if depth >= MAX_FILE_DEPTH {
            return Err(cx.err(
                set,
                format!("file '{f}': IKTaskSet files nested more than {MAX_FILE_DEPTH} deep"),
            ));
        }
        let inner = path.parent().unwrap_or(Path::new("")).join(f);
        let mut tasks = read_file(&inner, depth + 1)
            .map_err(|e| cx.err(set, format!("file '{f}' ({}): {e}", inner.display())))?;
        tasks.file = Some(inner);
        return Ok(tasks);
    }
    let mut out = IkTaskSet {
        name: name_of(set).to_string(),
        file: None,
        markers: Vec::new(),
        coordinates: Vec::new(),
        line: cx.line(set),
    };
    for t in child(set, "objects").into_iter().flat_map(elements) {
        let name = name_of(t).trim().to_string();
        if name.is_empty() {
            return Err(cx.err(t, format!("<{}> has no name", t.tag_name())));
        }
        let apply = props::flag(cx, t, "apply", true)?;
        let weight = props::number(cx, t, "weight")?.map_or(0.0, |w| w.value);
        let line = cx.line(t);
        match t.tag_name() {
            "IKMarkerTask" => out.markers.push(IkMarkerTask {
                name,
                apply,
                weight,
                line,
            }),
            "IKCoordinateTask" => {
                let value = coordinate_value(cx, t, &name)?;
                out.coordinates.push(IkCoordinateTask {
                    name,
                    apply,
                    weight,
                    value,
                    line,
                });
            }
            other => {
                return Err(cx.err(
                    t,
                    format!(
                        "unknown IK task type <{other}> (expected IKMarkerTask or IKCoordinateTask)"
                    ),
                ));
            }
        }
    }
    Ok(out)
}

fn coordinate_value(cx: &Ctx, t: Node, name: &str) -> Res<CoordinateTaskValue> {
    let kind = child(t, "value_type").map(|c| (text_ref(c).into_owned(), c));
    Ok(match kind.as_ref().map(|(k, c)| (k.as_str(), *c)) {
        None | Some(("" | "default_value", _)) => CoordinateTaskValue::DefaultValue,
        Some(("manual_value", _)) => CoordinateTaskValue::ManualValue(
            props::number(cx, t, "value")?.map_or(0.0, |v| v.value),
        ),
        Some(("from_file", _)) => CoordinateTaskValue::FromFile,
        Some((other, c)) => {
            return Err(cx.err(
                c,
                format!(
                    "IKCoordinateTask '{name}': value_type '{other}', expected default_value, manual_value or from_file"
                ),
            ));
        }
    })
}
