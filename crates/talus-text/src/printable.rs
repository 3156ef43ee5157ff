//! Text from a file made fit for a terminal, for the error messages that quote it.

use std::borrow::Cow;
use std::fmt::Write;

/// How many characters of a message [`printable`] keeps before it shortens the middle.
pub const MAX_MESSAGE_CHARS: usize = 600;

/// Characters kept at the end of a shortened message (the rest of the budget is its start).
const TAIL_CHARS: usize = 120;

/// `text` safe to print on a terminal: every control character other than tab and newline
/// (C0, DEL, C1: a carriage return, backspace or escape sequence from a binary file would
/// rewrite the terminal), every bidirectional-override and line-separator character (which
/// reorder or break what is shown) written as an escape (`\x1b`, `\u{202e}`), and, past
/// [`MAX_MESSAGE_CHARS`] characters, the middle replaced by `[... N characters ...]` so that
/// the start (file and line) and the end of the message stay. Invalid UTF-8 cannot reach here
/// (readers decode it lossily to U+FFFD, which prints). Text that needs nothing is borrowed.
pub fn printable(text: &str) -> Cow<'_, str> {
    let clean = text.chars().all(|c| !needs_escape(c));
    let escaped: Cow<str> = if clean {
        Cow::Borrowed(text)
    } else {
        let mut out = String::with_capacity(text.len() + 16);
        for c in text.chars() {
            if needs_escape(c) {
                // Writing into a String cannot fail.
                let _ = if (c as u32) < 0x80 {
                    write!(out, "\\x{:02x}", c as u32)
                } else {
                    write!(out, "\\u{{{:x}}}", c as u32)
                };
            } else {
                out.push(c);
            }
        }
        Cow::Owned(out)
    };
    let n = escaped.chars().count();
    if n <= MAX_MESSAGE_CHARS {
        return escaped;
    }
    let head = MAX_MESSAGE_CHARS - TAIL_CHARS;
    let start: String = escaped.chars().take(head).collect();
    let end: String = escaped.chars().skip(n - TAIL_CHARS).collect();
    Cow::Owned(format!(
        "{start}[... {} characters ...]{end}",
        n - head - TAIL_CHARS
    ))
}

/// Whether [`printable`] escapes `c`.
fn needs_escape(c: char) -> bool {
    (c.is_control() && c != '\n' && c != '\t')
        || matches!(c, '\u{2028}' | '\u{2029}' | '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_text_is_borrowed_unchanged() {
        let t = "walk.trc:4: expected 'Frame#' 'Time', found 'x\ty' (µm, é)";
        assert!(matches!(printable(t), Cow::Borrowed(s) if s == t));
    }

    #[test]
    fn control_and_override_characters_are_escaped() {
        assert_eq!(
            printable("a\u{1b}[31mb\rc\0d\u{7f}e\u{9b}f\u{202e}g\nh"),
            "a\\x1b[31mb\\x0dc\\x00d\\x7fe\\u{9b}f\\u{202e}g\nh"
        );
        assert!(printable("\u{fffd}").chars().all(|c| c == '\u{fffd}'));
    }

    #[test]
    fn long_text_keeps_its_start_and_end() {
        // 12 + 5000 + 5 = 5017 characters: 480 kept at the start, 120 at the end.
        let t = format!("file.mot:2: {}: end", "x".repeat(5000));
        let p = printable(&t);
        assert_eq!(
            p.chars().count(),
            MAX_MESSAGE_CHARS + "[... 4417 characters ...]".len()
        );
        assert!(
            p.starts_with("file.mot:2: xxx") && p.ends_with("xxx: end"),
            "{p}"
        );
        assert!(p.contains("[... 4417 characters ...]"), "{p}");
        // Escapes count towards the length: 3000 escape characters become 12000 characters.
        let ones = "\u{1}".repeat(3000);
        let p = printable(&ones);
        assert!(p.starts_with("\\x01\\x01") && p.ends_with("\\x01"), "{p}");
        assert!(p.chars().count() < MAX_MESSAGE_CHARS + 40, "{}", p.len());
    }
}
