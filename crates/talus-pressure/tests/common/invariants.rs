//! What every reader promises (shared by `tests/corrupt.rs` and the fuzz target): a recording
//! whose shape agrees, with finite values and strictly increasing finite times, or an error
//! naming the file and, for a parse error, a line inside the input.

use talus_pressure::{PressureError, Recording};

pub fn check_recording(r: &Recording) -> Result<(), String> {
    if r.rows == 0 || r.cols == 0 || r.times.is_empty() {
        return Err(format!(
            "empty shape {} x {} x {}",
            r.times.len(),
            r.rows,
            r.cols
        ));
    }
    if r.values.len() != r.times.len() * r.rows * r.cols {
        return Err(format!(
            "{} values for {} x {} x {}",
            r.values.len(),
            r.times.len(),
            r.rows,
            r.cols
        ));
    }
    if let Some(v) = r.values.iter().find(|v| !v.is_finite()) {
        return Err(format!("value {v}"));
    }
    if r.times.iter().any(|t| !t.is_finite()) || r.times.windows(2).any(|w| w[1] <= w[0]) {
        return Err("times not finite and increasing".into());
    }
    if !(r.pitch[0] > 0.0 && r.pitch[1] > 0.0) {
        return Err(format!("pitch {:?}", r.pitch));
    }
    Ok(())
}

pub fn check_error(e: &PressureError, file: &str, lines: usize) -> Result<(), String> {
    let text = e.to_string();
    if !text.starts_with(file) {
        return Err(format!("error without the file name: {text}"));
    }
    if let PressureError::Parse { line, .. } = e
        && (*line == 0 || *line > lines.max(1))
    {
        return Err(format!(
            "line {line} outside the input's {lines} lines: {text}"
        ));
    }
    Ok(())
}
