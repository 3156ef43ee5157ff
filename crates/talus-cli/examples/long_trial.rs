//! Writes a long trial for the memory and time figures of `BENCHMARKS.md`: subject01's walk1
//! motion (OpenSim's IK of `subject01_walk1.trc`, 151 frames at 60 Hz) played forwards and
//! backwards in turn (so q is continuous at the turns) to the number of frames asked for, and
//! the markers of `subject01_simbody.osim` at those poses plus 2 mm of seeded Gaussian noise
//! (`talus_synth::markers_from_trajectory`).
//!
//! ```text
//! cargo run --release -p talus-cli --example long_trial -- 100000 target/long_trial
//! ```
//! writes `<out>/long_<frames>.trc` (markers, mm) and `<out>/long_<frames>.mot` (the
//! coordinates, degrees). The shared data is read from `TALUS_SHARED` (default `../shared`);
//! nothing is written into the repository unless `<out>` is in it (`target/` is ignored).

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
    let shared =
        PathBuf::from(std::env::var("TALUS_SHARED").unwrap_or_else(|_| "../shared".into()));
    let reference = shared.join("data/opensim/reference/subject01_gait2354");
    let model = talus_osim::load_model(reference.join("subject01_simbody.osim"))?.model;
    let walk = talus_io::read_sto(reference.join("subject01_walk1_ik.mot"))?;
    // The walk's frame rate (60 Hz; its times are rounded to the millisecond).
    let rate = ((walk.nrows() - 1) as f64 / (walk.time[walk.nrows() - 1] - walk.time[0])).round();
    let nq = model.nq();
    // The walk's q in the model's order and units (degrees to radians for rotations).
    let cols: Vec<usize> = model
        .coordinates()
        .iter()
        .map(|c| {
            walk.col_index(&c.name)
                .ok_or_else(|| anyhow::anyhow!("coordinate {} not in the motion", c.name))
        })
        .collect::<anyhow::Result<_>>()?;
    let scale: Vec<f64> = model
        .coordinates()
        .iter()
        .map(|c| match c.motion_type {
            MotionType::Rotational if walk.meta.in_degrees == Some(true) => 1f64.to_radians(),
            _ => 1.0,
        })
        .collect();
    // Forwards then backwards: frame sequence 0, 1, .., n-1, n-2, .., 1, 0, 1, ...
    let n = walk.nrows();
    let period = 2 * (n - 1);
    let mut time = Vec::with_capacity(frames);
    let mut q = Vec::with_capacity(frames * nq);
    let mut as_read = Vec::with_capacity(frames * nq);
    for f in 0..frames {
        let p = f % period;
        let src = if p < n { p } else { period - p };
        time.push(f as f64 / rate);
        for k in 0..nq {
            let v = walk.data[src * walk.ncols() + cols[k]];
            as_read.push(v);
            q.push(v * scale[k]);
        }
    }
    let truth = talus_synth::model_trajectory(&model, time.clone(), q)?;
    let mut rng = talus_synth::Rng::new(20_261_221);
    let markers = talus_synth::markers_from_trajectory(&model, &truth, 0.002, &mut rng)?;
    std::fs::create_dir_all(&out)?;
    let trc_path = out.join(format!("long_{frames}.trc"));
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
    // The coordinates as read (degrees) as a .mot.
    let mut mot = Table::new(model.coordinates().iter().map(|c| c.name.clone()).collect());
    mot.meta.name = "Coordinates".into();
    mot.meta.in_degrees = walk.meta.in_degrees;
    mot.time = time;
    mot.data = as_read;
    let mot_path = out.join(format!("long_{frames}.mot"));
    talus_io::write_sto(&mot_path, &mot)?;
    eprintln!(
        "{frames} frames ({:.0} s) -> {} and {}",
        frames as f64 / rate,
        trc_path.display(),
        mot_path.display()
    );
    Ok(())
}
