//! Random corruptions (talus-testkit's text edits: truncations, flipped bytes, lines
//! duplicated, dropped or swapped, fields swapped or replaced) of files of every layout: the
//! reader returns a recording that keeps the promises of `common/invariants.rs` or an error
//! naming the file and a line inside it; it never panics.

mod common;
#[path = "common/invariants.rs"]
mod invariants;

use proptest::prelude::*;
use talus_pressure::write::{RsScanStyle, write_grid, write_rsscan};
use talus_pressure::{PlateSettings, Unit, read_from};
use talus_testkit::corrupt::{apply_text, text_edit};

fn texts() -> Vec<String> {
    let (rec, _) = common::synth::stance();
    // A few frames of the stance keep each case fast.
    let small = talus_pressure::Recording {
        times: rec.times[20..24].to_vec(),
        values: rec.values[20 * rec.nsensors()..24 * rec.nsensors()].to_vec(),
        ..rec
    };
    let mut out = Vec::new();
    for style in [
        RsScanStyle::default(),
        RsScanStyle {
            dutch: true,
            decimal_comma: true,
        },
    ] {
        let mut t = Vec::new();
        write_rsscan(&small, style, &mut t).unwrap();
        out.push(String::from_utf8(t).unwrap());
    }
    let mut g = Vec::new();
    write_grid(&small, &[], &mut g).unwrap();
    out.push(String::from_utf8(g).unwrap());
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    #[test]
    fn corrupted_files_parse_or_name_a_line(which in 0usize..3, edits in proptest::collection::vec(text_edit(), 1..4)) {
        let base = &texts()[which];
        let mut text = base.clone();
        for e in &edits {
            text = apply_text(&text, e);
        }
        let s = PlateSettings { pitch_mm: Some([7.62, 5.08]), unit: Some(Unit::Newton), rate_hz: None };
        let verdict = match read_from(text.as_bytes(), "c.txt", None, &s) {
            Ok(r) => invariants::check_recording(&r),
            Err(e) => invariants::check_error(&e, "c.txt", text.lines().count()),
        };
        prop_assert!(verdict.is_ok(), "{:?}", verdict);
    }
}
