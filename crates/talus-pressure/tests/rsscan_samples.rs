//! The real RSscan samples (../shared/data/pressure, Pawlabeling, BSD-3-Clause): read with the
//! frame count, times and grid size an independent scan of the text gives, and their contacts.

mod common;

use talus_pressure::{PlateSettings, Unit, read_from};

fn settings() -> PlateSettings {
    PlateSettings {
        pitch_mm: Some([7.62, 5.08]),
        unit: Some(Unit::NPerCm2),
        rate_hz: None,
    }
}

/// Frame headers, their times (ms) and rows per frame, counted by plain string scanning (no
/// code shared with the reader).
fn scan(bytes: &[u8]) -> (Vec<f64>, Vec<usize>, Vec<usize>) {
    let text = std::str::from_utf8(bytes).expect("text");
    let (mut times, mut rows, mut cols) = (Vec::new(), Vec::new(), Vec::new());
    for line in text.split("\r\n") {
        if let Some(rest) = line.strip_prefix("Frame ") {
            let ms = rest.split('(').nth(1).unwrap().trim_end_matches(" ms)");
            times.push(ms.parse::<f64>().unwrap());
            rows.push(0);
        } else if !line.is_empty() {
            *rows.last_mut().unwrap() += 1;
            cols.push(line.split('\t').count());
        }
    }
    (times, rows, cols)
}

#[test]
fn samples_read_with_their_frames_times_and_grid() {
    for n in [1, 2] {
        let Some(zip) = common::sample("samples_read_with_their_frames_times_and_grid", n) else {
            return;
        };
        let bytes = common::zip_bytes(&zip);
        let (times_ms, rows, cols) = scan(&bytes);
        let rec = read_from(&bytes[..], "sample", Some(bytes.len() as u64), &settings()).unwrap();
        // Frame count: the headers the scan finds (249 in both, as the shared README says).
        assert_eq!(rec.nframes(), times_ms.len());
        assert_eq!(rec.nframes(), 249);
        // Grid: every frame 256 rows, every row 63 values (foot-model-sources.md 6.2).
        assert!(rows.iter().all(|r| *r == 256), "rows per frame {rows:?}");
        assert!(cols.iter().all(|c| *c == 63));
        assert_eq!((rec.rows, rec.cols), (256, 63));
        assert_eq!(rec.values.len(), 249 * 256 * 63);
        // Times: the headers' ms in s, exactly as parsed (both parse the same decimal text).
        for (t, ms) in rec.times.iter().zip(&times_ms) {
            assert_eq!(*t, ms / 1000.0);
        }
        // Rate: the headers step 7.94 or 7.93 ms (2-decimal rounding of 1/126 s); the median
        // step's rate is within 0.1 % of 126 Hz.
        let rate = rec.rate_hz().unwrap();
        assert!((rate - 126.0).abs() < 0.126, "rate {rate}");
        // Values: the sum of the numbers of the text (an independent parse) equals the sum
        // of the recording's to 1e-9 relative (sums of the same one-decimal numbers in a
        // different order).
        let text = std::str::from_utf8(&bytes).unwrap();
        let sum_text: f64 = text
            .split("\r\n")
            .filter(|l| !l.starts_with("Frame"))
            .flat_map(|l| l.split('\t'))
            .filter(|f| !f.is_empty())
            .map(|f| f.parse::<f64>().unwrap())
            .sum();
        let sum: f64 = rec.values.iter().sum();
        assert!(
            (sum - sum_text).abs() <= 1e-9 * sum_text,
            "{sum} vs {sum_text}"
        );
    }
}
