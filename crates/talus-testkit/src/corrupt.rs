//! Random corruptions of text data files for property tests: an edit ([`TextEdit`]) of a
//! `.trc`, `.sto`/`.mot` or XML file (cut, flipped byte, line duplicated, dropped or swapped,
//! columns swapped, a field replaced by a hostile token), its proptest strategy
//! ([`text_edit`]) and [`apply_text`]. Shared by the readers' property test (talus-io) and the
//! commands' (talus-cli).

use proptest::prelude::*;
use proptest::sample::Index;

/// Fields a corruption may put in a text file: missing, non-finite, out of bounds, garbage.
pub const TOKENS: &[&str] = &[
    "",
    "NaN",
    "nan",
    "-nan(ind)",
    "inf",
    "-inf",
    "1.#INF",
    "1e308",
    "-1e308",
    "1e-300",
    "1e16",
    "9e15",
    "1e7",
    "0",
    "-0",
    "abc",
    "1e",
    "\t",
    " ",
    "151",
    "name",
];

/// One edit of a text file.
#[derive(Debug, Clone)]
pub enum TextEdit {
    /// Keep the bytes before the index.
    Truncate(Index),
    /// XOR one byte with a non-zero mask.
    Flip(Index, u8),
    /// Insert a copy of a line after it.
    DuplicateLine(Index),
    /// Remove a line.
    DropLine(Index),
    /// Swap two lines.
    SwapLines(Index, Index),
    /// Swap two fields in every line that has both.
    SwapColumns(Index, Index),
    /// Replace one field of one line with a token.
    Replace(Index, Index, &'static str),
}

/// Any [`TextEdit`], uniformly over the kinds.
pub fn text_edit() -> impl Strategy<Value = TextEdit> {
    let idx = any::<Index>;
    prop_oneof![
        idx().prop_map(TextEdit::Truncate),
        (idx(), 1u8..=255).prop_map(|(i, m)| TextEdit::Flip(i, m)),
        idx().prop_map(TextEdit::DuplicateLine),
        idx().prop_map(TextEdit::DropLine),
        (idx(), idx()).prop_map(|(a, b)| TextEdit::SwapLines(a, b)),
        (idx(), idx()).prop_map(|(a, b)| TextEdit::SwapColumns(a, b)),
        (idx(), idx(), prop::sample::select(TOKENS))
            .prop_map(|(l, f, t)| TextEdit::Replace(l, f, t)),
    ]
}

/// Splits a line into fields (on tabs if it has one, else on spaces) and back.
pub fn fields(line: &str) -> (Vec<&str>, &'static str) {
    if line.contains('\t') {
        (line.split('\t').collect(), "\t")
    } else {
        (line.split(' ').collect(), " ")
    }
}

/// `text` after `edit` (lines end with a newline; a cut may end anywhere).
pub fn apply_text(text: &str, edit: &TextEdit) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let n = lines.len().max(1);
    match edit {
        TextEdit::Truncate(i) => {
            let mut at = i.index(text.len() + 1);
            while !text.is_char_boundary(at) {
                at -= 1;
            }
            return text[..at].to_string();
        }
        TextEdit::Flip(i, m) => {
            let mut b = text.as_bytes().to_vec();
            if !b.is_empty() {
                let at = i.index(b.len());
                b[at] ^= m;
            }
            return String::from_utf8_lossy(&b).into_owned();
        }
        TextEdit::DuplicateLine(i) if !lines.is_empty() => {
            let at = i.index(n);
            lines.insert(at, lines[at].clone());
        }
        TextEdit::DropLine(i) if !lines.is_empty() => {
            lines.remove(i.index(n));
        }
        TextEdit::SwapLines(a, b) if !lines.is_empty() => lines.swap(a.index(n), b.index(n)),
        TextEdit::SwapColumns(a, b) => {
            let width = lines.iter().map(|l| fields(l).0.len()).max().unwrap_or(1);
            let (a, b) = (a.index(width), b.index(width));
            for l in &mut lines {
                let (mut f, sep) = fields(l);
                if a < f.len() && b < f.len() {
                    f.swap(a, b);
                    *l = f.join(sep);
                }
            }
        }
        TextEdit::Replace(li, fi, token) if !lines.is_empty() => {
            let l = li.index(n);
            let (mut f, sep) = fields(&lines[l]);
            let at = fi.index(f.len());
            f[at] = token;
            lines[l] = f.join(sep);
        }
        _ => {}
    }
    let mut out = lines.join("\n");
    out.push('\n');
    out
}
