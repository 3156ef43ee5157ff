//! Writers: talus' grid format (read back bit for bit by [`crate::read`]) and the RSscan
//! "Entire Plate Roll Off" layout (for synthetic recordings: tests, the demo).

use std::io::{self, Write};

use crate::Recording;

/// Writes `rec` in talus' grid format (layout in [`crate::read`]); `comment` lines (e.g. the
/// talus signature) go first as `#` lines after the format line.
///
/// # Errors
/// As the writer's.
pub fn write_grid(rec: &Recording, comment: &[String], w: &mut dyn Write) -> io::Result<()> {
    writeln!(w, "talus-pressure-grid 1")?;
    for c in comment {
        writeln!(w, "# {c}")?;
    }
    let mut s = String::new();
    s.push_str(&format!("rows {}\ncols {}\npitch_mm ", rec.rows, rec.cols));
    talus_text::push_fixed(&mut s, rec.pitch[0] * 1e3);
    s.push(' ');
    talus_text::push_fixed(&mut s, rec.pitch[1] * 1e3);
    s.push_str(&format!("\nunit {}\nframes {}\n", rec.unit, rec.nframes()));
    w.write_all(s.as_bytes())?;
    for (f, t) in rec.times.iter().enumerate() {
        s.clear();
        s.push_str(&format!("frame {f} "));
        talus_text::push_fixed(&mut s, *t);
        s.push('\n');
        push_rows(&mut s, rec, f, ' ', '.');
        w.write_all(s.as_bytes())?;
    }
    Ok(())
}

/// Options of [`write_rsscan`].
#[derive(Debug, Clone, Copy, Default)]
pub struct RsScanStyle {
    /// `Beeld N (t ms)` headers (the Dutch interface) instead of `Frame N (t ms)`.
    pub dutch: bool,
    /// Decimal comma instead of point.
    pub decimal_comma: bool,
}

/// Writes `rec` in the RSscan "Entire Plate Roll Off" layout: CRLF lines, tab-separated
/// values (shortest round-trip digits), times in ms with their shortest digits.
///
/// # Errors
/// As the writer's.
pub fn write_rsscan(rec: &Recording, style: RsScanStyle, w: &mut dyn Write) -> io::Result<()> {
    let word = if style.dutch { "Beeld" } else { "Frame" };
    let point = if style.decimal_comma { ',' } else { '.' };
    let mut s = String::new();
    for (f, t) in rec.times.iter().enumerate() {
        s.clear();
        s.push_str(&format!("{word} {f} ("));
        let start = s.len();
        talus_text::push_fixed(&mut s, t * 1e3);
        if style.decimal_comma {
            let ms = s[start..].replace('.', ",");
            s.truncate(start);
            s.push_str(&ms);
        }
        s.push_str(" ms)\r\n");
        push_rows(&mut s, rec, f, '\t', point);
        s.push_str("\r\n");
        w.write_all(s.as_bytes())?;
    }
    Ok(())
}

/// The rows of frame `f`, values separated by `sep`, decimal separator `point`; RSscan rows
/// (tab-separated) end in CRLF, others in LF.
fn push_rows(s: &mut String, rec: &Recording, f: usize, sep: char, point: char) {
    let frame = rec.frame(f);
    let eol = if sep == '\t' { "\r\n" } else { "\n" };
    for r in 0..rec.rows {
        for c in 0..rec.cols {
            if c > 0 {
                s.push(sep);
            }
            let start = s.len();
            talus_text::push_fixed(s, frame[r * rec.cols + c]);
            if point != '.'
                && let Some(k) = s[start..].find('.')
            {
                s.replace_range(start + k..start + k + 1, ",");
            }
        }
        s.push_str(eol);
    }
}
