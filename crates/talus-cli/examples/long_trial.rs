//! Writes a long trial for the memory and time figures of `BENCHMARKS.md`: treadmill-like
//! walking on subject01's scaled gait2354 model at 60 Hz, the synthetic walk of
//! `talus-tools/tests/ik_kalman_truth.rs` made periodic (each coordinate the mean of its range
//! in OpenSim's IK of walk1 plus a 1 Hz fundamental and a 2 Hz harmonic with 0.8 and 0.2 of
//! half that range; no forward progression, so that the markers stay near the origin however
//! long the trial), and the model's markers at those poses plus 2 mm of seeded Gaussian noise
//! (`talus_synth::markers_from_trajectory`).
//!
//! ```text
//! cargo run --release -p talus-cli --example long_trial -- 100000 target/long_trial [reversing]
//! ```
//! writes `<out>/long_<frames>.trc` (markers, mm) and `<out>/long_<frames>.mot` (the
//! coordinates, degrees for rotations). With `reversing`, the motion is instead walk1's own IK
//! played forwards and backwards in turn (q continuous, qd reversed at every turn, every 2.5
//! s), files `long_<frames>_reversing.*`: a harder trial for the Kalman smoother's gate. The shared data is read from `TALUS_SHARED` (default
//! `../shared`); nothing is written into the repository unless `<out>` is in it (`target/` is
//! ignored).

use std::path::PathBuf;

use talus_io::{Table, Trc};
use talus_model::MotionType;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let frames: usize = args
        .next()
        .map(|a| a.parse())
        .transpose()?
        .unwrap_or(100_000);
    let out = PathBuf::from(args.next().unwrap_or_else(|| "target/long_trial".into()));
    let reversing = match args.next().as_deref() {
        None => false,
        Some("reversing") => true,
        Some(other) => anyhow::bail!("unknown motion {other:?} (known: reversing)"),
    };
    let shared =
        PathBuf::from(std::env::var("TALUS_SHARED").unwrap_or_else(|_| "../shared".into()));
    let reference = shared.join("data/opensim/reference/subject01_gait2354");
    let model = talus_osim::load_model(reference.join("subject01_simbody.osim"))?.model;
    let walk = talus_io::read_sto(reference.join("subject01_walk1_ik.mot"))?;
    let rate = 60.0;
    let nq = model.nq();
    // Per coordinate (model order, model units): the mean and half the range over walk1.
    let mut mean = Vec::with_capacity(nq);
    let mut amp = Vec::with_capacity(nq);
    let mut to_model = Vec::with_capacity(nq);
    let mut cols = Vec::with_capacity(nq);
    for c in model.coordinates() {
        let ci = walk
            .col_index(&c.name)
            .ok_or_else(|| anyhow::anyhow!("coordinate {} not in the motion", c.name))?;
        cols.push(ci);
        let col: Vec<f64> = (0..walk.nrows()).map(|r| walk.row(r)[ci]).collect();
        let unit = match c.motion_type {
            MotionType::Rotational if walk.meta.in_degrees == Some(true) => 1f64.to_radians(),
            _ => 1.0,
        };
        let lo = col.iter().copied().fold(f64::INFINITY, f64::min) * unit;
        let hi = col.iter().copied().fold(f64::NEG_INFINITY, f64::max) * unit;
        mean.push(0.5 * (lo + hi));
        amp.push(0.5 * (hi - lo));
        to_model.push(unit);
    }
    let w = 2.0 * std::f64::consts::PI;
    let mut time = Vec::with_capacity(frames);
    let mut q = Vec::with_capacity(frames * nq);
    let mut as_written = Vec::with_capacity(frames * nq);
    // Reversing: frames 0, 1, .., n-1, n-2, .., 1, 0, 1, ... of walk1.
    let n = walk.nrows();
    let period = 2 * (n - 1);
    for f in 0..frames {
        let t = f as f64 / rate;
        time.push(t);
        let p = f % period;
        let src = if p < n { p } else { period - p };
        for k in 0..nq {
            let v = if reversing {
                walk.row(src)[cols[k]] * to_model[k]
            } else {
                let ph = 0.7 * k as f64;
                mean[k]
                    + 0.8 * amp[k] * (w * t + ph).sin()
                    + 0.2 * amp[k] * (2.0 * w * t + ph).sin()
            };
            q.push(v);
            as_written.push(v / to_model[k]);
        }
    }
    let truth = talus_synth::model_trajectory(&model, time.clone(), q)?;
    let mut rng = talus_synth::Rng::new(20_261_221);
    let markers = talus_synth::markers_from_trajectory(&model, &truth, 0.002, &mut rng)?;
    std::fs::create_dir_all(&out)?;
    let stem = if reversing {
        format!("long_{frames}_reversing")
    } else {
        format!("long_{frames}")
    };
    let trc_path = out.join(format!("{stem}.trc"));
    let trc = Trc {
        marker_names: markers.labels().to_vec(),
        data_rate: rate,
        camera_rate: rate,
        units_original: "mm".into(),
        file_name: trc_path
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        frame_numbers: (1..=frames as i64).collect(),
        time: time.clone(),
        positions: markers.positions().to_vec(),
        ..Trc::default()
    };
    talus_io::write_trc(&trc_path, &trc)?;
    // The coordinates in the units of walk1's file (degrees for rotations).
    let mut mot = Table::new(model.coordinates().iter().map(|c| c.name.clone()).collect());
    mot.meta.name = "Coordinates".into();
    mot.meta.in_degrees = walk.meta.in_degrees;
    mot.time = time;
    mot.data = as_written;
    let mot_path = out.join(format!("{stem}.mot"));
    talus_io::write_sto(&mot_path, &mot)?;
    eprintln!(
        "{frames} frames ({:.0} s) -> {} and {}",
        frames as f64 / rate,
        trc_path.display(),
        mot_path.display()
    );
    Ok(())
}
