//! Small helpers over the XML tree: positions, typed element text, errors and warnings.

use std::borrow::Cow;

use super::tree::{Node, Tree};

use super::types::{OsimError, Warning};

/// Parsing context: the document (for positions), the display path and collected warnings.
pub(crate) struct Ctx<'a, 'input> {
    pub doc: &'a Tree<'input>,
    pub path: &'a str,
    pub warnings: Vec<Warning>,
    /// Byte offset of the start of every line (a rescan of the text from the start for every
    /// position would make reading a large model quadratic).
    pub line_starts: Vec<usize>,
}

/// Byte offsets at which the lines of `text` start.
pub(crate) fn line_starts(text: &str) -> Vec<usize> {
    // Sixteen bytes (two words) at a time: `zero_bytes` marks (high bit) each byte of a word
    // that is zero, exactly (no carry between bytes), so each marked byte of
    // `word ^ "\n\n…"` is a newline.
    const LOW7: u64 = 0x7F7F_7F7F_7F7F_7F7F;
    const HIGH: u64 = 0x8080_8080_8080_8080;
    const NEWLINES: u64 = 0x0A0A_0A0A_0A0A_0A0A;
    let zero_bytes = |x: u64| !(((x & LOW7) + LOW7) | x) & HIGH;
    let word = |b: &[u8]| u64::from_le_bytes(<[u8; 8]>::try_from(b).unwrap_or([0; 8]));
    let bytes = text.as_bytes();
    let mut starts = Vec::with_capacity(bytes.len() / 32 + 1);
    starts.push(0);
    let mut blocks = bytes.chunks_exact(16);
    let mut base = 0;
    for block in &mut blocks {
        let (a, b) = block.split_at(8);
        let (ma, mb) = (
            zero_bytes(word(a) ^ NEWLINES),
            zero_bytes(word(b) ^ NEWLINES),
        );
        if (ma | mb) != 0 {
            for (mut marks, at) in [(ma, base), (mb, base + 8)] {
                while marks != 0 {
                    starts.push(at + (marks.trailing_zeros() / 8) as usize + 1);
                    marks &= marks - 1;
                }
            }
        }
        base += 16;
    }
    for (i, &b) in blocks.remainder().iter().enumerate() {
        if b == b'\n' {
            starts.push(base + i + 1);
        }
    }
    starts
}

/// (line, column), 1-based, of byte offset `off` of `text` (columns count characters).
pub(crate) fn pos_at(text: &str, line_starts: &[usize], off: usize) -> (u32, u32) {
    let line = line_starts.partition_point(|&s| s <= off).max(1);
    let start = line_starts[line - 1];
    let col = text.get(start..off).map_or(0, |t| t.chars().count()) + 1;
    (line as u32, col as u32)
}

pub(crate) type Res<T> = Result<T, OsimError>;

/// Parses `text` into a tree and the start of each of its lines; a malformed document is an
/// [`OsimError`] naming `display_path`, line and column.
pub(crate) fn parse_tree<'input>(
    text: &'input str,
    display_path: &str,
) -> Res<(Tree<'input>, Vec<usize>)> {
    let line_starts = line_starts(text);
    let pos = |off: usize| pos_at(text, &line_starts, off);
    let doc = Tree::parse(text, &pos).map_err(|e| {
        let (line, column) = pos(e.offset);
        let message = if e.truncated {
            format!(
                "file ends before the document is complete (truncated?): {}",
                e.message
            )
        } else {
            e.message
        };
        OsimError {
            path: display_path.to_string(),
            line,
            column,
            element: String::new(),
            message,
        }
    })?;
    Ok((doc, line_starts))
}

impl<'a, 'input> Ctx<'a, 'input> {
    /// (line, column), 1-based, of the start of `node`.
    pub fn pos(&self, node: Node) -> (u32, u32) {
        pos_at(self.doc.input_text(), &self.line_starts, node.range().start)
    }

    /// Line of `node`.
    pub fn line(&self, node: Node) -> u32 {
        self.pos(node).0
    }

    /// An error located at `node`.
    pub fn err(&self, node: Node, message: impl Into<String>) -> OsimError {
        let (line, column) = self.pos(node);
        OsimError {
            path: self.path.to_string(),
            line,
            column,
            element: element_label(node),
            message: message.into(),
        }
    }

    /// Record a warning about `node`.
    pub fn warn(&mut self, node: Node, message: impl Into<String>) {
        let line = self.line(node);
        self.warnings.push(Warning {
            element_type: node.tag_name().to_string(),
            name: name_of(node).to_string(),
            line,
            message: message.into(),
        });
    }

    /// Text of a required child element `tag`.
    pub fn req_child<'b>(&self, node: Node<'b, 'input>, tag: &str) -> Res<Node<'b, 'input>> {
        child(node, tag).ok_or_else(|| {
            self.err(
                node,
                format!("missing required element <{tag}> in {}", describe(node)),
            )
        })
    }

    /// Parse the text of `node` as one number.
    pub fn f64_of(&self, node: Node) -> Res<f64> {
        let t = text_ref(node);
        let v = numbers(&t).map_err(|bad| {
            self.err(
                node,
                format!("expected a number, found '{}'", shorten(&bad)),
            )
        })?;
        if v.len() != 1 {
            return Err(self.err(
                node,
                format!("expected exactly one number, found {} values", v.len()),
            ));
        }
        self.not_nan(node, &v)?;
        Ok(v[0])
    }

    /// NaN means nothing in a model or a setup (OpenSim would carry it into every result):
    /// refused, naming the element.
    fn not_nan(&self, node: Node, v: &[f64]) -> Res<()> {
        if v.iter().any(|x| x.is_nan()) {
            return Err(self.err(node, "NaN is not a value here"));
        }
        Ok(())
    }

    /// Optional 3-vector child `tag` of geometry (a location, translation, orientation, axis,
    /// centre of mass, size or gravity), else `default`: finite and within [`GEOMETRY_LIMIT`]
    /// (m, rad or m/s^2).
    pub fn geometry_or(&self, node: Node, tag: &str, default: [f64; 3]) -> Res<[f64; 3]> {
        let v = self.arr_or::<3>(node, tag, default)?;
        if let Some(bad) = v.iter().find(|x| x.is_nan() || x.abs() > GEOMETRY_LIMIT) {
            let c = child(node, tag).unwrap_or(node);
            return Err(self.err(
                c,
                format!(
                    "<{tag}> value {bad:e} is beyond {GEOMETRY_LIMIT:e} (no model's geometry is): a corrupt number?"
                ),
            ));
        }
        Ok(v)
    }

    /// Parse the text of `node` as a list of numbers (possibly empty).
    pub fn f64s_of(&self, node: Node) -> Res<Vec<f64>> {
        numbers(&text_ref(node))
            .map_err(|bad| self.err(node, format!("expected numbers, found '{}'", shorten(&bad))))
    }

    /// Parse the text of `node` as exactly `N` numbers.
    pub fn arr_of<const N: usize>(&self, node: Node) -> Res<[f64; N]> {
        let v = self.f64s_of(node)?;
        self.not_nan(node, &v)?;
        v.as_slice().try_into().map_err(|_| {
            self.err(
                node,
                format!("expected {N} numbers, found {} values", v.len()),
            )
        })
    }

    /// Parse the text of `node` as a boolean (`true`/`false`, case-insensitive, or 1/0).
    pub fn bool_of(&self, node: Node) -> Res<bool> {
        let t = text_ref(node);
        match t.trim().to_ascii_lowercase().as_str() {
            "true" | "1" => Ok(true),
            "false" | "0" => Ok(false),
            other => Err(self.err(
                node,
                format!("expected true or false, found '{}'", shorten(other)),
            )),
        }
    }

    /// Optional number child `tag`, else `default`.
    pub fn f64_or(&self, node: Node, tag: &str, default: f64) -> Res<f64> {
        match child(node, tag) {
            Some(c) => self.f64_of(c),
            None => Ok(default),
        }
    }

    /// Optional `N`-vector child `tag`, else `default`.
    pub fn arr_or<const N: usize>(
        &self,
        node: Node,
        tag: &str,
        default: [f64; N],
    ) -> Res<[f64; N]> {
        match child(node, tag) {
            Some(c) => self.arr_of::<N>(c),
            None => Ok(default),
        }
    }

    /// Optional boolean child `tag`, else `default`.
    pub fn bool_or(&self, node: Node, tag: &str, default: bool) -> Res<bool> {
        match child(node, tag) {
            Some(c) => self.bool_of(c),
            None => Ok(default),
        }
    }
}

/// `name` attribute or "".
pub(crate) fn name_of<'b>(node: Node<'b, '_>) -> &'b str {
    node.attribute("name").unwrap_or("")
}

/// Component name as OpenSim 4 uses it: the trimmed `name` attribute, or for a nameless
/// component its lower-cased class name (`Component::finalizeFromProperties`).
pub(crate) fn comp_name(node: Node) -> String {
    let n = name_of(node).trim();
    if n.is_empty() {
        node.tag_name().to_ascii_lowercase()
    } else {
        n.to_string()
    }
}

/// `Tag 'name'` or `Tag` for messages.
pub(crate) fn describe(node: Node) -> String {
    let n = name_of(node);
    if n.is_empty() {
        format!("<{}>", node.tag_name())
    } else {
        format!("<{} name=\"{}\">", node.tag_name(), n)
    }
}

fn element_label(node: Node) -> String {
    if node.is_element() {
        node.tag_name().to_string()
    } else {
        String::new()
    }
}

/// First element child with tag `tag`.
pub(crate) fn child<'b, 'input>(node: Node<'b, 'input>, tag: &str) -> Option<Node<'b, 'input>> {
    node.children()
        .find(|c| c.is_element() && c.tag_name() == tag)
}

/// Element children.
pub(crate) fn elements<'b, 'input>(
    node: Node<'b, 'input>,
) -> impl Iterator<Item = Node<'b, 'input>> {
    node.children().filter(|c| c.is_element())
}

/// Element children of `<tag><objects>` (the OpenSim `Set` layout), or empty.
pub(crate) fn set_objects<'b, 'input>(node: Node<'b, 'input>, tag: &str) -> Vec<Node<'b, 'input>> {
    match child(node, tag).and_then(|s| child(s, "objects")) {
        Some(objs) => elements(objs).collect(),
        None => Vec::new(),
    }
}

/// All text children concatenated, trimmed.
pub(crate) fn text(node: Node) -> String {
    text_ref(node).into_owned()
}

/// All text children concatenated, trimmed; borrowed when there is one text child.
pub(crate) fn text_ref<'b>(node: Node<'b, '_>) -> Cow<'b, str> {
    let mut texts = node
        .children()
        .filter_map(|c| c.is_text().then(|| c.text()).flatten());
    let Some(first) = texts.next() else {
        return Cow::Borrowed("");
    };
    let Some(second) = texts.next() else {
        return Cow::Borrowed(first.trim());
    };
    let mut s = String::from(first);
    s.push_str(second);
    texts.for_each(|t| s.push_str(t));
    Cow::Owned(s.trim().to_string())
}

/// Whitespace-separated numbers; `Err(token)` for the first token that is not a number.
pub(crate) fn numbers(t: &str) -> Result<Vec<f64>, String> {
    t.split_whitespace()
        .map(|tok| tok.parse::<f64>().map_err(|_| tok.to_string()))
        .collect()
}

fn shorten(s: &str) -> String {
    let mut out: String = s.chars().take(40).collect();
    if s.chars().count() > 40 {
        out.push('…');
    }
    out
}

/// Largest magnitude of a geometry value of a model (m, rad, m/s^2): 10 000 km (beyond the
/// earth's radius; the synthetic documents of the tests use offsets of 1 000 km to check the
/// reader's rounding), far below what a corrupt number (1e308, a misplaced exponent) gives.
pub(crate) const GEOMETRY_LIMIT: f64 = 1e7;

/// Round to 6 significant digits, as a C++ `std::ostream` with default precision prints a
/// double (OpenSim's XML updater writes converted 3.x values that way).
pub(crate) fn round6(v: f64) -> f64 {
    if !v.is_finite() || v == 0.0 {
        return v;
    }
    format!("{v:.5e}").parse::<f64>().unwrap_or(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_starts_match_a_plain_scan() {
        // Newlines at every offset within a word, next to bytes that differ from '\n' in one
        // bit only (0x0B, 0x8A as part of 'Ŋ' = C5 8A, 0x0E) or borrow in a subtraction (0x00).
        let mut texts = vec![String::new(), "\n".to_string(), "abc".to_string()];
        for k in 0..20 {
            texts.push(format!(
                "{}\n{}",
                "x".repeat(k),
                "\u{b}Ŋ\u{e}\u{0}\n\n".repeat(k % 5)
            ));
        }
        texts.push("é\nŊ\n\t\t<a>\r\n</a>\n".repeat(37));
        for t in texts {
            let plain: Vec<usize> = std::iter::once(0)
                .chain(t.match_indices('\n').map(|(i, _)| i + 1))
                .collect();
            assert_eq!(line_starts(&t), plain, "{t:?}");
        }
    }
}
