//! `talus analyze`: lengths, lengthening speeds, tensions and moment arms of every ligament,
//! path actuator and muscle over a motion (OpenSim's MuscleAnalysis for talus's elements).

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use talus_tools::analyze::{AnalyzeInput, AnalyzeSettings};

/// Runs the analysis of `coordinates` on `model` and writes one `.sto` per quantity into
/// `out_dir` (created if missing): `<trial>_PathAnalysis_length.sto`, `_lengthening_speed`,
/// `_tension`, `_MomentArm_<coordinate>` (`<trial>` = the coordinates file's stem).
/// `lowpass`: cut-off in Hz for the coordinates (negative or `None`: no filtering).
pub fn run(model: &Path, coordinates: &Path, out_dir: &Path, lowpass: Option<f64>) -> Result<()> {
    let start = Instant::now();
    let lm = talus_osim::load_model(model)
        .with_context(|| format!("cannot load model {}", model.display()))?;
    let table = talus_io::read_sto(coordinates)
        .with_context(|| format!("cannot read coordinates {}", coordinates.display()))?;
    let settings = AnalyzeSettings {
        lowpass_cutoff_hz: lowpass.unwrap_or(-1.0),
        ..AnalyzeSettings::default()
    };
    let input = AnalyzeInput {
        coordinates: &table,
    };
    let out = talus_tools::analyze::run(&lm.model, &input, &settings)
        .with_context(|| format!("analysis of {}", coordinates.display()))?;
    for w in out.warning_lines() {
        eprintln!("warning: {w}");
    }
    std::fs::create_dir_all(out_dir)
        .with_context(|| format!("cannot create {}", out_dir.display()))?;
    let trial = coordinates
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "trial".into());
    let tables = out.tables();
    for (suffix, t) in &tables {
        let p = out_dir.join(format!("{trial}_{suffix}.sto"));
        talus_io::write_sto(&p, t).with_context(|| format!("cannot write {}", p.display()))?;
    }
    eprintln!(
        "analyze: {} frames x {} elements, {} files in {:.1} ms -> {}",
        out.time().len(),
        out.names.len(),
        tables.len(),
        start.elapsed().as_secs_f64() * 1e3,
        out_dir.display()
    );
    Ok(())
}
