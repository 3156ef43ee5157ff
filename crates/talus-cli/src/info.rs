//! `talus info DATAFILE`: what a .c3d, .trc, .mot or .sto file holds.

use std::path::Path;

use anyhow::{Context, Result};
use talus_io::DataFileInfo;

fn list(labels: &[String]) -> String {
    const MAX: usize = 12;
    if labels.len() <= MAX {
        labels.join(", ")
    } else {
        format!(
            "{}, ... ({} more)",
            labels[..MAX].join(", "),
            labels.len() - MAX
        )
    }
}

/// Text report.
pub fn text(i: &DataFileInfo) -> String {
    let mut out = format!("{} ({:?})\n", i.path, i.kind);
    out.push_str(&format!("  frames: {}", i.frames));
    if let Some(r) = i.rate {
        out.push_str(&format!(" at {r:.4} Hz"));
    }
    if let Some((a, b)) = i.time_range {
        out.push_str(&format!(", time {a:.4} to {b:.4} s"));
    }
    out.push('\n');
    if let Some(u) = &i.units {
        out.push_str(&format!("  units: {u}\n"));
    }
    out.push_str(&format!(
        "  labels ({}): {}\n",
        i.labels.len(),
        list(&i.labels)
    ));
    if !i.analog_labels.is_empty() {
        out.push_str(&format!(
            "  analog channels ({}{}): {}\n",
            i.analog_labels.len(),
            i.analog_rate
                .map(|r| format!(" at {r:.1} Hz"))
                .unwrap_or_default(),
            list(&i.analog_labels)
        ));
    }
    for (k, p) in i.force_plates.iter().enumerate() {
        out.push_str(&format!(
            "  force plate {}: {}\n",
            k + 1,
            serde_json::to_string(p).unwrap_or_default()
        ));
    }
    for w in &i.warnings {
        out.push_str(&format!("  warning: {w}\n"));
    }
    out
}

/// Runs the command.
pub fn run(path: &Path, as_json: bool) -> Result<()> {
    let info = talus_io::data_file_info(path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    if as_json {
        println!("{}", serde_json::to_string_pretty(&info)?);
    } else {
        print!("{}", text(&info));
    }
    Ok(())
}
