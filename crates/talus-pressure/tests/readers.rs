//! The readers on files written to each documented layout (Tekscan and Zebris: no public
//! sample exists, so these files are the layout of foot-model-sources.md section 6.2), the
//! talus grid round trip, and malformed input refused naming file, line and frame.

mod common;

use proptest::prelude::*;
use talus_pressure::write::{RsScanStyle, write_grid, write_rsscan};
use talus_pressure::{Format, PlateSettings, PressureError, Recording, Unit, read_from};

fn flags(pitch: bool, unit: bool, rate: Option<f64>) -> PlateSettings {
    PlateSettings {
        pitch_mm: pitch.then_some([7.62, 5.08]),
        unit: unit.then_some(Unit::NPerCm2),
        rate_hz: rate,
    }
}

fn read(text: &str, s: &PlateSettings) -> Result<Recording, PressureError> {
    read_from(text.as_bytes(), "x.txt", None, s)
}

/// A small recording: 3 frames of 4 x 3, values 10 f + 3 r + c / 10.
fn small() -> Recording {
    let (rows, cols, frames) = (4, 3, 3);
    let mut values = Vec::new();
    for f in 0..frames {
        for r in 0..rows {
            for c in 0..cols {
                values.push(10.0 * f as f64 + 3.0 * r as f64 + c as f64 / 10.0);
            }
        }
    }
    Recording {
        times: vec![0.0, 0.01, 0.02],
        rows,
        cols,
        pitch: [7.62e-3, 5.08e-3],
        unit: Unit::NPerCm2,
        values,
        format: Format::RsScan,
    }
}

fn tekscan_text(rec: &Recording) -> String {
    let mut s = String::from(
        "DATA_TYPE MOVIE\nROWS 4\nCOLS 3\nROW_SPACING 0.762 cm\nCOL_SPACING 0.508 cm\nSECONDS_PER_FRAME 0.01\nUNITS N/cm2\nSTART_FRAME 1\nEND_FRAME 3\n\n",
    );
    for f in 0..rec.nframes() {
        s.push_str(&format!("Frame {}\n", f + 1));
        for r in 0..rec.rows {
            let row: Vec<String> = (0..rec.cols)
                .map(|c| format!("{}", rec.frame(f)[r * rec.cols + c]))
                .collect();
            s.push_str(&row.join(","));
            s.push('\n');
        }
        s.push('\n');
    }
    s
}

#[test]
fn tekscan_layout_reads_grid_pitch_unit_and_times_from_its_header() {
    let rec = small();
    let got = read(&tekscan_text(&rec), &flags(false, false, None)).unwrap();
    assert_eq!(got.format, Format::Tekscan);
    assert_eq!(got.values, rec.values);
    assert_eq!((got.rows, got.cols), (4, 3));
    // 0.762 cm and 0.508 cm in metres: one multiplication each (1e-18 m is rounding).
    assert!((got.pitch[0] - 7.62e-3).abs() < 1e-18 && (got.pitch[1] - 5.08e-3).abs() < 1e-18);
    assert_eq!(got.unit, Unit::NPerCm2);
    assert_eq!(got.times, vec![0.0, 0.01, 0.02]);
    // A flag that disagrees with the header is refused; one that agrees is taken.
    let e = read(
        &tekscan_text(&rec),
        &PlateSettings {
            pitch_mm: Some([5.0, 5.0]),
            ..flags(false, false, None)
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("disagrees"), "{e}");
    read(&tekscan_text(&rec), &flags(true, true, Some(100.0))).unwrap();
}

fn zebris_text(rec: &Recording) -> String {
    let mut s = String::new();
    for f in 0..rec.nframes() {
        s.push_str(&format!("Frame {f} {{\n  time {f}\n"));
        for r in 0..rec.rows {
            let row: Vec<String> = (0..rec.cols)
                .map(|c| format!("{}", rec.frame(f)[r * rec.cols + c]))
                .collect();
            s.push_str(&format!("y{r} {}\n", row.join(" ")));
        }
        s.push_str("}\n");
    }
    s
}

#[test]
fn zebris_layout_reads_its_rows_and_needs_a_rate() {
    let rec = small();
    let text = zebris_text(&rec);
    let e = read(&text, &flags(true, true, None)).unwrap_err();
    assert!(e.to_string().contains("--rate"), "{e}");
    let got = read(&text, &flags(true, true, Some(100.0))).unwrap();
    assert_eq!(got.format, Format::Zebris);
    assert_eq!(got.values, rec.values);
    assert_eq!(got.times, vec![0.0, 0.01, 0.02]);
    // Cut inside the last frame (no closing brace).
    let cut = &text[..text.rfind('}').unwrap()];
    let e = read(cut, &flags(true, true, Some(100.0)))
        .unwrap_err()
        .to_string();
    assert!(e.contains("frame 2") && e.contains("truncated"), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// talus grid: any finite values, times and pitch read back bit for bit.
    #[test]
    fn talus_grid_round_trips(
        rows in 1usize..6, cols in 1usize..6, frames in 1usize..5,
        seed in proptest::collection::vec(-1e6f64..1e6, 150),
        dt in 1e-4f64..0.1, px in 0.1f64..20.0, py in 0.1f64..20.0,
    ) {
        let n = rows * cols * frames;
        let rec = Recording {
            times: (0..frames).map(|f| f as f64 * dt + 0.5).collect(),
            rows, cols,
            pitch: [px * 1e-3, py * 1e-3],
            unit: Unit::KPa,
            values: seed.iter().cycle().take(n).map(|v| v * 1e-3).collect(),
            format: Format::TalusGrid,
        };
        let mut text = Vec::new();
        write_grid(&rec, &["written by a test".into()], &mut text).unwrap();
        let back = read_from(&text[..], "g", None, &PlateSettings::default()).unwrap();
        prop_assert_eq!(&back.values, &rec.values);
        prop_assert_eq!(&back.times, &rec.times);
        // The pitch goes through mm text: one multiplication by 1e-3 each way (1 ulp).
        prop_assert!((back.pitch[0] - rec.pitch[0]).abs() <= 2.0 * f64::EPSILON * rec.pitch[0]);
        prop_assert!((back.pitch[1] - rec.pitch[1]).abs() <= 2.0 * f64::EPSILON * rec.pitch[1]);
        prop_assert_eq!(back.unit, Unit::KPa);
    }
}

/// The RSscan text of `small()` as lines (CRLF).
fn rsscan_lines() -> Vec<String> {
    let mut v = Vec::new();
    write_rsscan(&small(), RsScanStyle::default(), &mut v).unwrap();
    String::from_utf8(v)
        .unwrap()
        .split("\r\n")
        .map(str::to_string)
        .collect()
}

/// Applies `edit` to the lines, reads, and expects an error naming `x.txt`, `line` and
/// `frame` and containing `what`.
fn refused(
    edit: impl Fn(&mut Vec<String>),
    s: &PlateSettings,
    line: usize,
    frame: Option<usize>,
    what: &str,
) {
    let mut lines = rsscan_lines();
    edit(&mut lines);
    let e = read(&lines.join("\r\n"), s).unwrap_err().to_string();
    assert!(e.contains(what), "{e}");
    if line > 0 {
        let at = match frame {
            Some(f) => format!("x.txt, line {line}, frame {f}:"),
            None => format!("x.txt, line {line}:"),
        };
        assert!(e.starts_with(&at), "expected '{at}' in '{e}'");
    } else {
        assert!(e.starts_with("x.txt:"), "{e}");
    }
}

#[test]
fn malformed_rsscan_input_is_refused_naming_file_line_and_frame() {
    let ok = flags(true, true, None);
    // Layout: line 1 "Frame 0 (0 ms)", lines 2-5 rows, 6 blank; frame 1 at 7-12; frame 2 at
    // 13-18.
    let lines = rsscan_lines();
    assert!(lines[6].starts_with("Frame 1") && lines[12].starts_with("Frame 2"));
    // Truncated frame: frame 1 loses its last row; found at its blank line (line 11 after
    // the removal).
    refused(
        |l| {
            l.remove(10);
        },
        &ok,
        11,
        Some(1),
        "truncated frame",
    );
    // Truncated file: cut inside frame 2's third row (a ragged row at line 16).
    refused(
        |l| {
            l.truncate(16);
            l[15].truncate(3);
        },
        &ok,
        16,
        Some(2),
        "ragged row",
    );
    // Ragged row: an extra value in frame 2's second row (line 15).
    refused(|l| l[14].push_str("\t1.0"), &ok, 15, Some(2), "ragged row");
    // Non-numeric cell in frame 1, row 3 (line 10), value 2.
    refused(
        |l| l[9] = l[9].replacen('\t', "\tabc\t", 1),
        &ok,
        10,
        Some(1),
        "'abc' is not a finite number",
    );
    // Non-increasing time at frame 2's header (line 13).
    refused(
        |l| l[12] = "Frame 2 (5 ms)".into(),
        &ok,
        13,
        Some(2),
        "does not increase",
    );
    // A frame number skipped.
    refused(
        |l| l[12] = "Frame 3 (20 ms)".into(),
        &ok,
        13,
        Some(2),
        "follows frame number 1",
    );
    // A bad header.
    refused(
        |l| l[12] = "Frame 2 20 ms".into(),
        &ok,
        13,
        Some(1),
        "Frame N (t ms)",
    );
    // Missing pitch or unit: named with the file, no line.
    refused(|_| {}, &flags(false, true, None), 0, None, "--pitch");
    refused(|_| {}, &flags(true, false, None), 0, None, "--unit");
    // A rate flag that disagrees with the file's times by more than 1 %.
    refused(|_| {}, &flags(true, true, Some(90.0)), 0, None, "disagrees");
    // Not a pressure file at all.
    let e = read("hello world\n", &ok).unwrap_err().to_string();
    assert!(
        e.starts_with("x.txt, line 1:") && e.contains("not a pressure recording"),
        "{e}"
    );
    let e = read("", &ok).unwrap_err().to_string();
    assert!(e.contains("empty"), "{e}");
}

#[test]
fn malformed_tekscan_input_is_refused() {
    let text = tekscan_text(&small());
    let no_rows = text.replace("ROWS 4\n", "");
    let e = read(&no_rows, &flags(false, false, None))
        .unwrap_err()
        .to_string();
    assert!(e.contains("ROWS and COLS"), "{e}");
    // An extra row in frame 2 (the third "Frame" block).
    let extra = text.replacen("Frame 3\n", "Frame 3\n1,2,3\n", 1);
    let e = read(&extra, &flags(false, false, None))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("frame 2") && e.contains("more than 4 rows"),
        "{e}"
    );
    // A trailing comma is taken; an empty value between commas is not.
    let trailing = text.replace("\n3,3.1,3.2\n", "\n3,3.1,3.2,\n");
    assert_ne!(trailing, text);
    assert_eq!(
        read(&trailing, &flags(false, false, None)).unwrap().values,
        small().values
    );
    let empty = text.replace("\n3,3.1,3.2\n", "\n3,,3.2\n");
    let e = read(&empty, &flags(false, false, None))
        .unwrap_err()
        .to_string();
    assert!(e.contains("frame 0") && e.contains("value 2: empty"), "{e}");
    let bad_spacing = text.replace("0.762 cm", "0.762 furlong");
    let e = read(&bad_spacing, &flags(false, false, None))
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("x.txt, line 4:") && e.contains("ROW_SPACING"),
        "{e}"
    );
}

/// i64::MIN after i64::MAX: what `prev + 1` would wrap to in a release build.
#[test]
fn frame_numbers_at_the_integer_limit_are_refused_not_overflowed() {
    let text = format!(
        "Frame {} (0 ms)\r\n1\t2\r\n\r\nFrame {} (1 ms)\r\n1\t2\r\n",
        i64::MAX,
        i64::MIN
    );
    let e = read(&text, &flags(true, true, None))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("x.txt, line 4, frame 1") && e.contains("follows"),
        "{e}"
    );
}

#[test]
fn a_header_without_frames_is_malformed_input() {
    let e = read("ROWS 2\nCOLS 2\n", &flags(true, true, Some(100.0))).unwrap_err();
    assert!(matches!(e, PressureError::Parse { line: 2, .. }), "{e}");
    assert!(e.to_string().contains("no frame"), "{e}");
}
