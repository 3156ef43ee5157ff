//! Standalone `MarkerSet` files (the marker set a ScaleTool puts on the generic model).

use std::path::Path;

use crate::doc::tree::Node;
use crate::doc::xml::{Ctx, Res, child, comp_name, elements, name_of};
use crate::doc::{Marker, OsimError};

use super::{parse_element, props, read_element};

/// A `MarkerSet` file: its markers in file order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MarkerSetFile {
    /// `name` attribute.
    pub name: String,
    /// The markers. Each names its body by the 3.x `<body>` or by the last component of the 4.x
    /// `<socket_parent_frame>` (a standalone set has no frames to resolve), with its
    /// `location` in that frame (m; default 0 0 0) and `fixed` flag (default false).
    pub markers: Vec<Marker>,
    /// 1-based line of the `<MarkerSet>` element.
    pub line: u32,
}

impl MarkerSetFile {
    /// Reads a marker set file (`<MarkerSet>` as the root or a child of `<OpenSimDocument>`).
    ///
    /// # Errors
    /// An unreadable file, malformed XML, no `<MarkerSet>`, a marker naming no body, or a
    /// malformed `location` or `fixed` (see [`crate::setup`]).
    pub fn read(path: impl AsRef<Path>) -> Result<MarkerSetFile, OsimError> {
        read_element(path.as_ref(), "MarkerSet", read)
    }

    /// Parses the text of a marker set file; `path` names it in messages.
    ///
    /// # Errors
    /// As [`MarkerSetFile::read`].
    pub fn from_str(text: &str, path: impl AsRef<Path>) -> Result<MarkerSetFile, OsimError> {
        parse_element(text, path.as_ref(), "MarkerSet", read)
    }
}

fn read(cx: &Ctx, set: Node) -> Res<MarkerSetFile> {
    let markers = objects(set)
        .into_iter()
        .map(|m| {
            let name = comp_name(m);
            let body = match (
                props::text(cx, m, "body"),
                props::text(cx, m, "socket_parent_frame"),
            ) {
                (Some(b), _) => b.value,
                (None, Some(f)) => f.value.rsplit('/').next().unwrap_or("").to_string(),
                (None, None) => return Err(cx.err(m, format!("marker '{name}' names no body"))),
            };
            Ok(Marker {
                body,
                location: props::numbers::<3>(cx, m, "location")?.map_or([0.0; 3], |v| v.value),
                fixed: props::flag(cx, m, "fixed", false)?,
                line: cx.line(m),
                name,
            })
        })
        .collect::<Res<_>>()?;
    Ok(MarkerSetFile {
        name: name_of(set).to_string(),
        markers,
        line: cx.line(set),
    })
}

/// The `<Marker>` entries of `<objects>`.
fn objects<'b, 'input>(set: Node<'b, 'input>) -> Vec<Node<'b, 'input>> {
    child(set, "objects")
        .into_iter()
        .flat_map(elements)
        .filter(|n| n.tag_name() == "Marker")
        .collect()
}
