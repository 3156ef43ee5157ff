//! A small read-only XML tree built from quick-xml events.
//!
//! All nodes live in one `Vec` and refer to each other by index; element names and most
//! attribute values and texts are slices of the source text. Only what the `.osim` reader needs
//! is kept: elements (local name, attributes, start-tag position) and text (character data and
//! CDATA, references expanded, adjacent pieces merged into one node; a comment between two pieces
//! separates two text nodes, as in roxmltree). Comments, processing instructions, the XML
//! declaration and the DOCTYPE are skipped.
//!
//! Whitespace-only character data (space, tab, CR, LF) that comes before any other text of its
//! element is dropped: that is the indentation between child elements, which is most of the text
//! events of a model. The reader only ever uses the trimmed concatenation of all text children
//! of an element (`xml::text`), which a whitespace prefix cannot change (Rust's `trim` removes
//! those four characters); whitespace after other text of the element is kept, so interior
//! whitespace of mixed content stays exact. (roxmltree kept every whitespace node.)
//!
//! Text follows the XML rules roxmltree applied before: line ends (`\r\n`, lone `\r`) become
//! `\n` in text, and tab/CR/LF become spaces in attribute values (character references are kept
//! as written). Entities: the five predefined ones and numeric character references; any other
//! entity is an error (no DTD entities).

use std::borrow::Cow;
use std::ops::Range;

use quick_xml::Reader;
use quick_xml::errors::{Error as QxError, IllFormedError, SyntaxError};
use quick_xml::escape::resolve_predefined_entity;
use quick_xml::events::Event;

/// Deepest element nesting accepted (nothing in the reader recurses per level, but a
/// pathological document should fail early and clearly).
pub(crate) const MAX_DEPTH: usize = 1000;

const NONE: u32 = u32::MAX;

/// Why the text is not a well-formed XML document (as far as this reader checks).
#[derive(Debug)]
pub(crate) struct XmlError {
    /// Byte offset the error points at.
    pub offset: usize,
    /// What is wrong.
    pub message: String,
    /// The text ends before the document is complete (the offset is then the end of the text).
    pub truncated: bool,
}

/// A parsed document.
pub(crate) struct Tree<'input> {
    text: &'input str,
    nodes: Vec<NodeData<'input>>,
    attrs: Vec<Attr<'input>>,
    root_element: u32,
}

struct NodeData<'input> {
    kind: Kind<'input>,
    /// Byte range of the start tag (elements) or of the raw text (text nodes).
    start: u32,
    end: u32,
    parent: u32,
    first_child: u32,
    next_sibling: u32,
}

enum Kind<'input> {
    Document,
    Element {
        /// Local name (without a namespace prefix).
        name: &'input str,
        attrs: (u32, u32),
    },
    Text(Cow<'input, str>),
}

struct Attr<'input> {
    /// Qualified name as written.
    name: &'input str,
    value: Cow<'input, str>,
}

/// A node of a [`Tree`] (cheap to copy).
#[derive(Clone, Copy)]
pub(crate) struct Node<'a, 'input> {
    tree: &'a Tree<'input>,
    id: u32,
}

/// Iterator over the children of a node.
pub(crate) struct Children<'a, 'input> {
    tree: &'a Tree<'input>,
    next: u32,
}

impl<'a, 'input> Iterator for Children<'a, 'input> {
    type Item = Node<'a, 'input>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.next == NONE {
            return None;
        }
        let id = self.next;
        self.next = self.tree.nodes[id as usize].next_sibling;
        Some(Node {
            tree: self.tree,
            id,
        })
    }
}

impl<'a, 'input> Node<'a, 'input> {
    fn data(&self) -> &'a NodeData<'input> {
        &self.tree.nodes[self.id as usize]
    }

    /// Whether this is an element.
    pub fn is_element(&self) -> bool {
        matches!(self.data().kind, Kind::Element { .. })
    }

    /// Whether this is a text node.
    pub fn is_text(&self) -> bool {
        matches!(self.data().kind, Kind::Text(_))
    }

    /// Local name of an element (no namespace prefix); "" for other nodes.
    pub fn tag_name(&self) -> &'a str {
        match self.data().kind {
            Kind::Element { name, .. } => name,
            _ => "",
        }
    }

    /// Value of the attribute `name` (matched as written, so `x:name` is not `name`).
    pub fn attribute(&self, name: &str) -> Option<&'a str> {
        match self.data().kind {
            Kind::Element { attrs: (a, b), .. } => self.tree.attrs[a as usize..b as usize]
                .iter()
                .find(|at| at.name == name)
                .map(|at| at.value.as_ref()),
            _ => None,
        }
    }

    /// The text of a text node, or of an element's first child when that is text (leading
    /// whitespace-only text is not a node; see the module docs).
    pub fn text(&self) -> Option<&'a str> {
        match &self.data().kind {
            Kind::Text(t) => Some(t.as_ref()),
            Kind::Element { .. } => self.children().next().and_then(|c| match &c.data().kind {
                Kind::Text(t) => Some(t.as_ref()),
                _ => None,
            }),
            Kind::Document => None,
        }
    }

    /// The parent node (`None` for the document node).
    #[allow(dead_code)] // part of the node API; the reader itself only walks downwards
    pub fn parent(&self) -> Option<Node<'a, 'input>> {
        let p = self.data().parent;
        (p != NONE).then_some(Node {
            tree: self.tree,
            id: p,
        })
    }

    /// Child nodes in document order.
    pub fn children(&self) -> Children<'a, 'input> {
        Children {
            tree: self.tree,
            next: self.data().first_child,
        }
    }

    /// Byte range of the element's start tag (of the raw text for a text node).
    pub fn range(&self) -> Range<usize> {
        let d = self.data();
        d.start as usize..d.end as usize
    }
}

impl<'input> Tree<'input> {
    /// The source text.
    pub fn input_text(&self) -> &'input str {
        self.text
    }

    /// The root element.
    pub fn root_element(&self) -> Node<'_, 'input> {
        Node {
            tree: self,
            id: self.root_element,
        }
    }

    /// Parse `text`. `pos` turns a byte offset into (line, column) for messages that name a
    /// second place (e.g. where an unclosed element was opened).
    pub fn parse(
        text: &'input str,
        pos: &dyn Fn(usize) -> (u32, u32),
    ) -> Result<Tree<'input>, XmlError> {
        Builder::new(text, pos).run()
    }
}

fn err(offset: usize, message: impl Into<String>) -> XmlError {
    XmlError {
        offset,
        message: message.into(),
        truncated: false,
    }
}

struct Open<'input> {
    id: u32,
    last_child: u32,
    qname: &'input str,
    /// A text node was added to this element (whitespace is kept from then on).
    has_text: bool,
}

struct Builder<'input, 'p> {
    text: &'input str,
    pos: &'p dyn Fn(usize) -> (u32, u32),
    nodes: Vec<NodeData<'input>>,
    attrs: Vec<Attr<'input>>,
    stack: Vec<Open<'input>>,
    /// Declared namespace prefixes (`xmlns:p`) with the depth of the declaring element.
    prefixes: Vec<(&'input str, usize)>,
    root_element: u32,
    /// The previous event was text (so a reference or CDATA section continues that node).
    in_text: bool,
}

impl<'input, 'p> Builder<'input, 'p> {
    fn new(text: &'input str, pos: &'p dyn Fn(usize) -> (u32, u32)) -> Self {
        // About one node per 25 bytes in OpenSim models (indentation text included).
        let mut nodes = Vec::with_capacity(text.len() / 24 + 1);
        nodes.push(NodeData {
            kind: Kind::Document,
            start: 0,
            end: 0,
            parent: NONE,
            first_child: NONE,
            next_sibling: NONE,
        });
        Builder {
            text,
            pos,
            nodes,
            attrs: Vec::new(),
            stack: vec![Open {
                id: 0,
                last_child: NONE,
                qname: "",
                has_text: false,
            }],
            prefixes: Vec::new(),
            root_element: NONE,
            in_text: false,
        }
    }

    fn at(&self, offset: usize) -> String {
        let (l, c) = (self.pos)(offset);
        format!("line {l}, column {c}")
    }

    fn run(mut self) -> Result<Tree<'input>, XmlError> {
        let text = self.text;
        if u32::try_from(text.len()).is_err() {
            return Err(err(0, "file too large (4 GiB at most)"));
        }
        let mut reader = Reader::from_str(text);
        {
            let cfg = reader.config_mut();
            cfg.check_end_names = true;
            cfg.check_comments = true;
            cfg.trim_text(false);
            cfg.expand_empty_elements = false;
            cfg.allow_unmatched_ends = false;
        }
        loop {
            let start = reader.buffer_position() as usize;
            let ev = match reader.read_event() {
                Ok(ev) => ev,
                Err(e) => return Err(self.quick_xml_error(e, reader.error_position() as usize)),
            };
            let end = reader.buffer_position() as usize;
            let was_text = std::mem::take(&mut self.in_text);
            match ev {
                Event::Start(_) => self.start_tag(start, end, false)?,
                Event::Empty(_) => self.start_tag(start, end, true)?,
                Event::End(_) => {
                    // quick-xml checked that the name matches the open element.
                    if self.stack.len() > 1 {
                        self.stack.pop();
                        let depth = self.stack.len();
                        self.prefixes.retain(|&(_, d)| d < depth);
                    }
                }
                Event::Text(_) => {
                    let raw = text.get(start..end).unwrap_or("");
                    // Leading whitespace of an element (or outside the root): dropped (see the
                    // module docs); the next piece then starts a new node.
                    let top = self.stack.len() - 1;
                    if !self.stack[top].has_text && raw.bytes().all(is_space) {
                        continue;
                    }
                    let t = char_data(raw, start, false)?;
                    self.add_text(start, end, t, was_text)?;
                }
                Event::CData(_) => {
                    // `<![CDATA[` ... `]]>`
                    let raw = text.get(start + 9..end.saturating_sub(3)).unwrap_or("");
                    let t = char_data(raw, start + 9, true)?;
                    self.add_text(start, end, t, was_text)?;
                }
                Event::GeneralRef(_) => {
                    // `&name;`
                    let name = text.get(start + 1..end.saturating_sub(1)).unwrap_or("");
                    let t = resolve_ref(name).map_err(|m| err(start, m))?;
                    self.add_text(start, end, t, was_text)?;
                }
                Event::Comment(_) | Event::Decl(_) | Event::PI(_) | Event::DocType(_) => {}
                Event::Eof => break,
            }
        }
        if self.stack.len() > 1 {
            let open = &self.stack[self.stack.len() - 1];
            let at = self.nodes[open.id as usize].start as usize;
            return Err(XmlError {
                offset: text.len(),
                message: format!(
                    "element <{}> opened at {} is not closed",
                    open.qname,
                    self.at(at)
                ),
                truncated: true,
            });
        }
        if self.root_element == NONE {
            return Err(err(0, "malformed XML: the document has no root element"));
        }
        Ok(Tree {
            text,
            nodes: self.nodes,
            attrs: self.attrs,
            root_element: self.root_element,
        })
    }

    fn quick_xml_error(&self, e: QxError, at: usize) -> XmlError {
        let text = self.text;
        match e {
            QxError::Syntax(SyntaxError::InvalidBangMarkup) => {
                let snippet: String = text
                    .get(at..)
                    .unwrap_or("")
                    .chars()
                    .take_while(|c| !c.is_whitespace())
                    .take(12)
                    .collect();
                err(
                    at,
                    format!(
                        "malformed XML: markup '{snippet}' is not a comment, CDATA section or \
                         DOCTYPE (or the file is truncated)"
                    ),
                )
            }
            QxError::Syntax(s) => {
                let what = match s {
                    SyntaxError::InvalidBangMarkup => "markup",
                    SyntaxError::UnclosedPIOrXmlDecl => "processing instruction or XML declaration",
                    SyntaxError::UnclosedComment => "comment",
                    SyntaxError::UnclosedDoctype => "DOCTYPE",
                    SyntaxError::UnclosedCData => "CDATA section",
                    SyntaxError::UnclosedTag => "tag",
                };
                let snippet: String = text
                    .get(at..)
                    .unwrap_or("")
                    .chars()
                    .take_while(|c| !c.is_whitespace())
                    .take(30)
                    .collect();
                XmlError {
                    offset: text.len(),
                    message: format!(
                        "{what} '{snippet}' starting at {} is not closed",
                        self.at(at)
                    ),
                    truncated: true,
                }
            }
            QxError::IllFormed(IllFormedError::MismatchedEndTag { expected, found }) => {
                let open = &self.stack[self.stack.len() - 1];
                let opened = self.nodes[open.id as usize].start as usize;
                err(
                    at,
                    format!(
                        "malformed XML: end tag </{found}> does not match the open element \
                         <{expected}> (opened at {})",
                        self.at(opened)
                    ),
                )
            }
            QxError::IllFormed(IllFormedError::UnmatchedEndTag(name)) => err(
                at,
                format!("malformed XML: end tag </{name}> without a matching start tag"),
            ),
            QxError::IllFormed(IllFormedError::UnclosedReference) => err(
                at,
                "malformed XML: '&' does not start a reference ('&name;'); write '&amp;'",
            ),
            QxError::IllFormed(IllFormedError::DoubleHyphenInComment) => {
                err(at, "malformed XML: a comment contains '--'")
            }
            other => err(at, format!("malformed XML: {other}")),
        }
    }

    /// Append a node as the last child of the innermost open element; returns its id.
    fn append(&mut self, kind: Kind<'input>, start: usize, end: usize) -> u32 {
        let id = self.nodes.len() as u32;
        let top = self.stack.len() - 1;
        let parent = self.stack[top].id;
        let last = self.stack[top].last_child;
        if last == NONE {
            self.nodes[parent as usize].first_child = id;
        } else {
            self.nodes[last as usize].next_sibling = id;
        }
        self.stack[top].last_child = id;
        self.nodes.push(NodeData {
            kind,
            start: start as u32,
            end: end as u32,
            parent,
            first_child: NONE,
            next_sibling: NONE,
        });
        id
    }

    /// Add text; `merge`: it continues the previous text node (adjacent character data,
    /// references and CDATA make one node; a comment in between makes two, as in roxmltree).
    fn add_text(
        &mut self,
        start: usize,
        end: usize,
        t: Cow<'input, str>,
        merge: bool,
    ) -> Result<(), XmlError> {
        self.in_text = true;
        if self.stack.len() == 1 {
            // Outside the root element only whitespace may appear.
            if t.bytes().all(|b| matches!(b, b' ' | b'\t' | b'\n' | b'\r'))
                && self.text.as_bytes().get(start) != Some(&b'&')
                && !self.text[start..end].starts_with("<![CDATA[")
            {
                return Ok(());
            }
            let what = if self.root_element == NONE {
                "before"
            } else {
                "after"
            };
            return Err(err(
                start,
                format!("malformed XML: text {what} the root element"),
            ));
        }
        let top = self.stack.len() - 1;
        self.stack[top].has_text = true;
        let last = self.stack[top].last_child;
        if merge
            && last != NONE
            && let Some(prev) = self.nodes.get_mut(last as usize)
            && let Kind::Text(p) = &mut prev.kind
        {
            p.to_mut().push_str(&t);
            prev.end = end as u32;
            return Ok(());
        }
        self.append(Kind::Text(t), start, end);
        Ok(())
    }

    /// A start tag `<name attrs>` or `<name attrs/>` at `start..end`.
    fn start_tag(&mut self, start: usize, end: usize, empty: bool) -> Result<(), XmlError> {
        let text = self.text;
        if self.stack.len() == 1 && self.root_element != NONE {
            return Err(err(
                start,
                "malformed XML: a second root element (a document has exactly one)",
            ));
        }
        if self.stack.len() > MAX_DEPTH {
            return Err(err(
                start,
                format!("elements are nested deeper than {MAX_DEPTH} levels"),
            ));
        }
        let inner_end = end.saturating_sub(if empty { 2 } else { 1 });
        let content = text.get(start + 1..inner_end).unwrap_or("");
        let name_len = content.bytes().position(is_space).unwrap_or(content.len());
        let qname = &content[..name_len];
        let (name_ok, colon) = check_name(qname);
        if !name_ok {
            return Err(err(
                start + 1,
                format!(
                    "malformed XML: invalid element name '{}'",
                    shorten(content, 30)
                ),
            ));
        }
        let local = match colon {
            Some(k) => &qname[k + 1..],
            None => qname,
        };
        let a0 = self.attrs.len() as u32;
        let attr_colon = self.parse_attributes(start + 1 + name_len, &content[name_len..])?;
        let a1 = self.attrs.len() as u32;
        if colon.is_some() || attr_colon {
            self.check_prefixes(start + 1, qname, a0 as usize)?;
        }
        let id = self.append(
            Kind::Element {
                name: local,
                attrs: (a0, a1),
            },
            start,
            end,
        );
        if self.stack.len() == 1 {
            self.root_element = id;
        }
        if empty {
            let depth = self.stack.len();
            self.prefixes.retain(|&(_, d)| d < depth);
        } else {
            self.stack.push(Open {
                id,
                last_child: NONE,
                qname,
                has_text: false,
            });
        }
        Ok(())
    }

    /// Record the `xmlns:p` declarations of the element being opened (its attributes start at
    /// `first`) and check that its name and attribute names use declared prefixes only.
    fn check_prefixes(&mut self, at: usize, qname: &str, first: usize) -> Result<(), XmlError> {
        let depth = self.stack.len();
        for a in &self.attrs[first..] {
            if let Some(p) = a.name.strip_prefix("xmlns:") {
                self.prefixes.push((p, depth));
            }
        }
        let names = std::iter::once(qname).chain(self.attrs[first..].iter().map(|a| a.name));
        for name in names {
            if let Some((prefix, _)) = name.split_once(':')
                && prefix != "xml"
                && prefix != "xmlns"
                && !self.prefixes.iter().any(|&(p, _)| p == prefix)
            {
                return Err(err(
                    at,
                    format!(
                        "malformed XML: namespace prefix '{prefix}' of '{name}' is not declared"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Attributes in `s`, which starts at byte `base` of the text; returns whether a name
    /// has a `:`.
    fn parse_attributes(&mut self, base: usize, s: &'input str) -> Result<bool, XmlError> {
        let b = s.as_bytes();
        let first = self.attrs.len();
        let mut any_colon = false;
        let mut i = 0;
        loop {
            let ws = i;
            while i < b.len() && is_space(b[i]) {
                i += 1;
            }
            if i == b.len() {
                return Ok(any_colon);
            }
            if i == ws {
                return Err(err(
                    base + i,
                    "malformed XML: expected whitespace before an attribute",
                ));
            }
            let n0 = i;
            while i < b.len() && !is_space(b[i]) && b[i] != b'=' {
                i += 1;
            }
            let name = &s[n0..i];
            let (name_ok, colon) = check_name(name);
            any_colon |= colon.is_some();
            if !name_ok {
                return Err(err(
                    base + n0,
                    format!(
                        "malformed XML: invalid attribute name '{}'",
                        shorten(name, 30)
                    ),
                ));
            }
            while i < b.len() && is_space(b[i]) {
                i += 1;
            }
            if b.get(i) != Some(&b'=') {
                return Err(err(
                    base + i,
                    format!("malformed XML: expected '=' after attribute name '{name}'"),
                ));
            }
            i += 1;
            while i < b.len() && is_space(b[i]) {
                i += 1;
            }
            let quote = match b.get(i) {
                Some(&q) if q == b'"' || q == b'\'' => q,
                _ => {
                    return Err(err(
                        base + i,
                        format!("malformed XML: expected a quote after {name}="),
                    ));
                }
            };
            i += 1;
            let v0 = i;
            let Some(len) = b[v0..].iter().position(|&c| c == quote) else {
                return Err(err(
                    base + v0 - 1,
                    format!("malformed XML: value of attribute '{name}' is not closed"),
                ));
            };
            i = v0 + len + 1;
            let raw = &s[v0..v0 + len];
            if let Some(k) = raw.bytes().position(|c| c == b'<') {
                return Err(err(
                    base + v0 + k,
                    format!("malformed XML: '<' in the value of attribute '{name}'"),
                ));
            }
            if self.attrs[first..].iter().any(|a| a.name == name) {
                return Err(err(
                    base + n0,
                    format!("malformed XML: attribute '{name}' is given twice"),
                ));
            }
            let value = attribute_value(raw).map_err(|(k, m)| err(base + v0 + k, m))?;
            self.attrs.push(Attr { name, value });
        }
    }
}

fn is_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\n' | b'\r')
}

/// XML name check (ASCII rules; any non-ASCII character is accepted): (valid, offset of the
/// first `:`).
fn check_name(s: &str) -> (bool, Option<usize>) {
    let b = s.as_bytes();
    match b.first() {
        Some(&c) if NAME_BYTE[c as usize] & NAME_START != 0 => {}
        _ => return (false, None),
    }
    // One branch-free pass: AND of the classes of all bytes.
    let all = b
        .iter()
        .fold(NAME | NOT_COLON, |acc, &c| acc & NAME_BYTE[c as usize]);
    if all & NAME == 0 {
        return (false, None);
    }
    let colon = if all & NOT_COLON == 0 {
        b.iter().position(|&c| c == b':')
    } else {
        None
    };
    (true, colon)
}

/// Byte classes for names: may appear in a name, may start one, is not `:`.
const NAME: u8 = 1;
const NAME_START: u8 = 2;
const NOT_COLON: u8 = 4;
static NAME_BYTE: [u8; 256] = {
    let mut t = [0u8; 256];
    let mut c = 0;
    while c < 256 {
        let b = c as u8;
        t[c] = if b == b':' {
            NAME | NAME_START
        } else if b.is_ascii_alphabetic() || b == b'_' || b >= 0x80 {
            NAME | NAME_START | NOT_COLON
        } else if b.is_ascii_digit() || b == b'-' || b == b'.' {
            NAME | NOT_COLON
        } else {
            NOT_COLON
        };
        c += 1;
    }
    t
};

fn shorten(s: &str, n: usize) -> String {
    let mut out: String = s.chars().take(n).collect();
    if s.chars().count() > n {
        out.push('…');
    }
    out
}

/// A byte below 0x20 other than tab, LF and CR (not allowed anywhere in XML).
fn is_control(c: u8) -> bool {
    c < 0x20 && !matches!(c, b'\t' | b'\n' | b'\r')
}

fn control_error(offset: usize, c: u8) -> XmlError {
    err(
        offset,
        format!("malformed XML: control character U+{c:04X} is not allowed in XML"),
    )
}

/// Character data `raw` starting at byte `start`: control characters and (outside CDATA)
/// `]]>` are errors; line ends are normalised.
fn char_data(raw: &str, start: usize, cdata: bool) -> Result<Cow<'_, str>, XmlError> {
    // One cheap pass decides whether anything needs a closer look.
    if !raw
        .bytes()
        .any(|b| (b < 0x20 && b != b'\t' && b != b'\n') || (b == b']' && !cdata))
    {
        return Ok(Cow::Borrowed(raw));
    }
    if let Some(k) = raw.bytes().position(is_control) {
        return Err(control_error(start + k, raw.as_bytes()[k]));
    }
    if !cdata && let Some(k) = raw.find("]]>") {
        return Err(err(
            start + k,
            "malformed XML: ']]>' is not allowed in text",
        ));
    }
    Ok(if raw.contains('\r') {
        Cow::Owned(normalize_line_ends(raw))
    } else {
        Cow::Borrowed(raw)
    })
}

/// `\r\n` and lone `\r` become `\n`.
fn normalize_line_ends(raw: &str) -> String {
    let mut out = String::with_capacity(raw.len());
    let mut chars = raw.chars().peekable();
    while let Some(c) = chars.next() {
        if c == '\r' {
            if chars.peek() == Some(&'\n') {
                chars.next();
            }
            out.push('\n');
        } else {
            out.push(c);
        }
    }
    out
}

/// Text of the reference `&name;` (`name` without `&` and `;`).
fn resolve_ref(name: &str) -> Result<Cow<'static, str>, String> {
    if let Some(num) = name.strip_prefix('#') {
        let code = match num.strip_prefix('x') {
            Some(hex) if !hex.is_empty() && hex.bytes().all(|c| c.is_ascii_hexdigit()) => {
                u32::from_str_radix(hex, 16).ok()
            }
            None if !num.is_empty() && num.bytes().all(|c| c.is_ascii_digit()) => {
                num.parse::<u32>().ok()
            }
            _ => None,
        };
        return match code.and_then(char::from_u32) {
            Some(c) if is_xml_char(c) => Ok(Cow::Owned(c.to_string())),
            _ => Err(format!(
                "malformed XML: invalid character reference '&{}'",
                shorten(&format!("{name};"), 30)
            )),
        };
    }
    match resolve_predefined_entity(name) {
        Some(t) => Ok(Cow::Borrowed(t)),
        None => Err(format!(
            "malformed XML: unknown entity reference '&{}' (only &lt; &gt; &amp; &apos; \
             &quot; and character references are supported)",
            shorten(&format!("{name};"), 30)
        )),
    }
}

fn is_xml_char(c: char) -> bool {
    matches!(c, '\t' | '\n' | '\r' | '\u{20}'..='\u{D7FF}' | '\u{E000}'..='\u{FFFD}' | '\u{10000}'..)
}

/// Normalised attribute value (tab/CR/LF → space, `\r\n` → one space, references expanded);
/// `Err((byte offset in raw, message))`.
fn attribute_value(raw: &str) -> Result<Cow<'_, str>, (usize, String)> {
    if !raw.bytes().any(|c| c < 0x20 || c == b'&') {
        return Ok(Cow::Borrowed(raw));
    }
    let mut out = String::with_capacity(raw.len());
    let mut rest = raw;
    let mut off = 0;
    while let Some(k) = rest.bytes().position(|c| c < 0x20 || c == b'&') {
        out.push_str(&rest[..k]);
        let c = rest.as_bytes()[k];
        if is_control(c) {
            return Err((
                off + k,
                format!("malformed XML: control character U+{c:04X} is not allowed in XML"),
            ));
        }
        if c == b'&' {
            let Some(semi) = rest[k..].find(';') else {
                return Err((
                    off + k,
                    "malformed XML: '&' does not start a reference ('&name;'); write '&amp;'"
                        .to_string(),
                ));
            };
            let name = &rest[k + 1..k + semi];
            out.push_str(&resolve_ref(name).map_err(|m| (off + k, m))?);
            off += k + semi + 1;
            rest = &rest[k + semi + 1..];
        } else {
            // `\r\n` counts once.
            if !(c == b'\r' && rest.as_bytes().get(k + 1) == Some(&b'\n')) {
                out.push(' ');
            }
            off += k + 1;
            rest = &rest[k + 1..];
        }
    }
    out.push_str(rest);
    Ok(Cow::Owned(out))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pos_of(text: &str) -> impl Fn(usize) -> (u32, u32) + '_ {
        move |off| {
            let before = &text[..off];
            let line = 1 + before.matches('\n').count() as u32;
            let col = 1 + before.rsplit('\n').next().unwrap_or("").chars().count() as u32;
            (line, col)
        }
    }

    fn parse(text: &str) -> Result<Tree<'_>, XmlError> {
        Tree::parse(text, &pos_of(text))
    }

    #[test]
    fn builds_elements_text_and_attributes() {
        let text = "<?xml version=\"1.0\"?>\n<!-- c -->\n<a:root xmlns:a='u' x=\"1\" y='t&amp;&#65;\n\tz'>\r\n \
                    <b>one &lt; two<!-- skip -->three<![CDATA[<4>]]></b><c/>tail</a:root>\n";
        let t = parse(text).unwrap_or_else(|e| panic!("{e:?}"));
        let root = t.root_element();
        assert!(parse("<a:r xmlns:a='u' a:x='1'><a:b/></a:r>").is_ok());
        assert!(parse("<r xmlns:a='u'/>").is_ok());
        let scoped = parse("<r><q xmlns:a='u'/><a:b/></r>")
            .err()
            .expect("prefix out of scope");
        assert!(scoped.message.contains("'a'"), "{scoped:?}");
        assert_eq!(root.tag_name(), "root");
        assert_eq!(root.attribute("x"), Some("1"));
        assert_eq!(root.attribute("y"), Some("t&A  z"));
        assert_eq!(root.attribute("z"), None);
        let tag_start = text.find("<a:root").unwrap_or(0);
        let tag_end = text.find("z'>").unwrap_or(0) + 3;
        assert_eq!(root.range(), tag_start..tag_end);
        // The leading "\r\n " of the root is indentation: not a node.
        let kids: Vec<_> = root.children().collect();
        assert_eq!(kids.len(), 3);
        assert_eq!(kids[0].tag_name(), "b");
        assert!(kids[0].is_element() && !kids[0].is_text());
        // Text, reference and CDATA pieces merge; a comment separates two text nodes.
        assert_eq!(kids[0].text(), Some("one < two"));
        let b_texts: Vec<_> = kids[0].children().filter_map(|c| c.text()).collect();
        assert_eq!(b_texts, ["one < two", "three<4>"]);
        assert_eq!(kids[1].tag_name(), "c");
        assert_eq!(kids[1].children().count(), 0);
        assert_eq!(kids[1].text(), None);
        assert!(kids[2].is_text());
        assert_eq!(kids[2].text(), Some("tail"));
        assert_eq!(kids[0].parent().map(|p| p.tag_name()), Some("root"));
        assert!(root.parent().is_some_and(|d| d.parent().is_none()));
        assert_eq!(root.text(), None);
    }

    #[test]
    fn whitespace_after_text_is_kept_exactly() {
        // Mixed content: only the leading indentation goes; the rest, CR LF normalised, stays.
        let text = "<m>\n <!--c--> 1<x/> \r\n<!--c-->\t2 <y/>\n</m>";
        let t = parse(text).unwrap_or_else(|e| panic!("{e:?}"));
        let texts: Vec<_> = t
            .root_element()
            .children()
            .filter_map(|c| c.text())
            .collect();
        assert_eq!(texts, [" 1", " \n", "\t2 ", "\n"]);
    }

    #[test]
    fn malformed_documents_are_errors_with_positions() {
        let cases: [(&str, &str, bool); 18] = [
            ("", "no root element", false),
            ("<", "not closed", true),
            ("<a>", "<a> opened at line 1, column 1 is not closed", true),
            (
                "<a>\n<b></c></a>",
                "</c> does not match the open element <b>",
                false,
            ),
            ("<a>\n</a></b>", "without a matching start tag", false),
            ("<a>\n<b x=1/></a>", "expected a quote", false),
            ("<a>\n<b x/></a>", "expected '='", false),
            ("<a>\n<b x='1' x='2'/></a>", "given twice", false),
            ("<a>\n&foo;</a>", "unknown entity reference '&foo;'", false),
            ("<a>\n&#0;</a>", "invalid character reference", false),
            ("<a>\n1 & 2</a>", "'&' does not start a reference", false),
            ("<a/><b/>", "second root element", false),
            ("<a/>x", "text after the root element", false),
            ("<a>\u{1}</a>", "control character U+0001", false),
            ("<a b='\u{2}'/>", "control character U+0002", false),
            (
                "<a><![CDATA[\u{3}]]></a>",
                "control character U+0003",
                false,
            ),
            (
                "<a>\n<p:b/></a>",
                "prefix 'p' of 'p:b' is not declared",
                false,
            ),
            ("<a xmlns:p='u'><b/></a>\n<p:c/>", "second root", false),
        ];
        for (text, msg, truncated) in cases {
            let e = match parse(text) {
                Ok(_) => panic!("{text:?} parsed"),
                Err(e) => e,
            };
            assert!(e.message.contains(msg), "{text:?}: {e:?}");
            assert_eq!(e.truncated, truncated, "{text:?}: {e:?}");
            if truncated {
                assert_eq!(e.offset, text.len(), "{text:?}");
            }
        }
        // Positions: the second line's start tag / reference.
        for text in ["<a>\n<b></c></a>", "<a>\n&foo;</a>"] {
            let e = parse(text).err().unwrap_or_else(|| panic!("{text:?}"));
            assert_eq!(pos_of(text)(e.offset).0, 2, "{text:?}: {e:?}");
        }
    }

    #[test]
    fn deep_nesting_is_an_error_not_a_stack_overflow() {
        let ok = format!("{}{}", "<a>".repeat(MAX_DEPTH), "</a>".repeat(MAX_DEPTH));
        assert!(parse(&ok).is_ok());
        let deep = format!(
            "{}{}",
            "<a>".repeat(MAX_DEPTH + 1),
            "</a>".repeat(MAX_DEPTH + 1)
        );
        let e = parse(&deep).err().expect("too deep");
        assert!(e.message.contains("deeper than"), "{e:?}");
        assert_eq!(e.offset, 3 * MAX_DEPTH);
    }
}
