//! The mark talus puts in every file it writes, so that a later run can tell its own previous
//! outputs (which it may replace) from anything else (which it refuses to replace without
//! `--force`).
//!
//! Each format carries it where its readers ignore it:
//!
//! | format | where | text |
//! |---|---|---|
//! | `.sto`, `.mot` | a header pair before `endheader` | `written_by=talus 0.1.0` |
//! | `.osim`, `.xml`, `.svg` | a comment after the XML declaration | `<!-- written by talus 0.1.0 -->` |
//! | `.tsv`, `.csv`, `.txt` | a first comment line (`pandas.read_csv(..., comment="#")`) | `# written by talus 0.1.0` |
//! | `.trc` | the third field of the first line (free text in the format) | `PathFileType 4 (X/Y/Z) written by talus 0.1.0` |
//! | `.png` | a `tEXt` chunk with keyword `Software` | `written by talus 0.1.0` |
//!
//! [`is_signed`] looks for `written by talus` or `written_by=talus` in the first
//! [`SIGNATURE_WINDOW`] bytes.

/// How far into a file [`is_signed`] looks (bytes).
pub const SIGNATURE_WINDOW: usize = 4096;

/// `written by talus <version>`.
pub fn signature() -> String {
    format!("written by talus {}", env!("CARGO_PKG_VERSION"))
}

/// The `.sto`/`.mot` header key of the signature (`written_by=talus <version>`).
pub const STO_SIGNATURE_KEY: &str = "written_by";

/// The `.sto`/`.mot` header value of the signature: `talus <version>`.
pub fn sto_signature_value() -> String {
    format!("talus {}", env!("CARGO_PKG_VERSION"))
}

/// `<!-- written by talus <version> -->`, for XML and SVG files.
pub fn xml_signature() -> String {
    format!("<!-- {} -->", signature())
}

/// Inserts [`xml_signature`] on its own line after the XML declaration of `xml` (or at its
/// start when it has none).
pub fn sign_xml(xml: &str) -> String {
    let sig = xml_signature();
    let trimmed = xml.trim_start();
    if trimmed.starts_with("<?xml")
        && let Some(end) = xml.find("?>")
    {
        let (head, tail) = xml.split_at(end + 2);
        let tail = tail.strip_prefix('\n').unwrap_or(tail);
        return format!("{head}\n{sig}\n{tail}");
    }
    format!("{sig}\n{xml}")
}

/// Whether `head` (the start of a file) carries the signature of talus (any version).
pub fn is_signed(head: &[u8]) -> bool {
    let head = &head[..head.len().min(SIGNATURE_WINDOW)];
    contains(head, b"written by talus") || contains(head, b"written_by=talus")
}

fn contains(hay: &[u8], needle: &[u8]) -> bool {
    hay.windows(needle.len()).any(|w| w == needle)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xml_signature_goes_after_the_declaration() {
        let s = sign_xml("<?xml version=\"1.0\" ?>\n<a/>\n");
        assert_eq!(
            s,
            format!("<?xml version=\"1.0\" ?>\n{}\n<a/>\n", xml_signature())
        );
        assert!(is_signed(s.as_bytes()));
        assert!(sign_xml("<a/>").starts_with("<!-- written by talus"));
    }

    #[test]
    fn unsigned_text_is_not_recognised() {
        assert!(!is_signed(b"Coordinates\nversion=1\nendheader\n"));
        assert!(!is_signed(
            b"<?xml version=\"1.0\"?><!-- written by OpenSim -->"
        ));
        assert!(is_signed(b"x\nwritten_by=talus 9.9\nendheader"));
        // Beyond the window the mark does not count: a data row is not a header.
        let mut late = vec![b' '; SIGNATURE_WINDOW];
        late.extend_from_slice(b"written by talus");
        assert!(!is_signed(&late));
    }
}
