//! Tables as CSV, for pandas, R and spreadsheets: a header row (`time` and the labels), then one
//! row per frame, numbers in shortest round-trip form, `NaN` for missing values (pandas reads
//! it as missing).

use std::path::Path;

use crate::atomic::{display_name, write_atomic};
use crate::{IoError, Table, push_number};

/// One CSV field: quoted (with doubled quotes) when it holds a comma, a quote or a line break.
fn push_field(out: &mut String, f: &str) {
    if f.contains([',', '"', '\n', '\r']) {
        out.push('"');
        out.push_str(&f.replace('"', "\"\""));
        out.push('"');
    } else {
        out.push_str(f);
    }
}

/// Renders a table as CSV text (see the module doc).
pub fn csv_to_string(table: &Table) -> String {
    let mut s = String::new();
    let tl = if table.meta.time_label.is_empty() {
        "time"
    } else {
        table.meta.time_label.as_str()
    };
    push_field(&mut s, tl);
    for l in &table.labels {
        s.push(',');
        push_field(&mut s, l);
    }
    s.push('\n');
    let nc = table.ncols();
    for (r, t) in table.time.iter().enumerate() {
        push_number(&mut s, *t);
        for c in 0..nc {
            s.push(',');
            push_number(
                &mut s,
                table.data.get(r * nc + c).copied().unwrap_or(f64::NAN),
            );
        }
        s.push('\n');
    }
    s
}

/// Writes a table atomically as CSV (see [`csv_to_string`]).
///
/// # Errors
/// [`IoError::Format`] if `data.len() != nrows() * ncols()`; [`IoError::Io`] if the file cannot
/// be written.
pub fn write_csv(path: impl AsRef<Path>, table: &Table) -> Result<(), IoError> {
    let path = path.as_ref();
    if table.data.len() != table.nrows() * table.ncols() {
        return Err(IoError::format(
            &display_name(path),
            format!(
                "table data has {} values, expected {} rows x {} columns",
                table.data.len(),
                table.nrows(),
                table.ncols()
            ),
        ));
    }
    write_atomic(path, csv_to_string(table).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_quotes_and_rows() {
        let mut t = Table::new(vec!["a".into(), "b,c".into()]);
        t.push_row(0.0, &[1.5, f64::NAN]).unwrap();
        t.push_row(0.01, &[-2.0, 1e-20]).unwrap();
        assert_eq!(
            csv_to_string(&t),
            "time,a,\"b,c\"\n0,1.5,NaN\n0.01,-2,1e-20\n"
        );
    }
}
