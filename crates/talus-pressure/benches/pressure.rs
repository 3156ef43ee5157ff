//! Reading a 16 MB RSscan sample (../shared/data/pressure/rsscan_barefoot_1.zip, unzipped to a
//! temporary file first) and the contacts plus the split of every whole contact of it
//! (footprint landmarks; a plate load at 1000 Hz made from the recording's own total force).
//! Skips with a message when the shared folder is missing.

use std::io::Read;
use std::path::{Path, PathBuf};

use criterion::{Criterion, criterion_group, criterion_main};
use talus_pressure::regions::{Regions, footprint_landmarks};
use talus_pressure::split::segment_pressure;
use talus_pressure::{
    ContactSettings, PlateLoad, PlatePose, PlateSettings, Recording, RegionRule, Unit,
    find_contacts, read_file, split_contact,
};

fn settings() -> PlateSettings {
    PlateSettings {
        pitch_mm: Some([7.62, 5.08]),
        unit: Some(Unit::Newton),
        rate_hz: None,
    }
}

/// The sample unzipped into a temporary file (first entry of the zip: local header, then
/// deflate).
fn unzip_sample() -> Option<PathBuf> {
    let zip =
        talus_testkit::shared_or_skip("pressure bench", "data/pressure/rsscan_barefoot_1.zip")?;
    let mut f = std::fs::File::open(zip).ok()?;
    let mut h = [0u8; 30];
    f.read_exact(&mut h).ok()?;
    let skip =
        u16::from_le_bytes([h[26], h[27]]) as usize + u16::from_le_bytes([h[28], h[29]]) as usize;
    let mut name = vec![0u8; skip];
    f.read_exact(&mut name).ok()?;
    let mut text = Vec::new();
    flate2::read::DeflateDecoder::new(f)
        .read_to_end(&mut text)
        .ok()?;
    let p = std::env::temp_dir().join(format!("talus-pressure-bench-{}.txt", std::process::id()));
    std::fs::write(&p, text).ok()?;
    Some(p)
}

/// A plate load at 1000 Hz: vertical = the recording's total force (linear between frames).
fn plate(rec: &Recording) -> PlateLoad {
    let totals: Vec<f64> = (0..rec.nframes()).map(|f| rec.total_force(f)).collect();
    let end = rec.times[rec.nframes() - 1];
    let n = (end * 1000.0) as usize + 1;
    let times: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3).collect();
    let force = times
        .iter()
        .map(|t| {
            let j = rec
                .times
                .partition_point(|x| x <= t)
                .clamp(1, rec.nframes() - 1);
            let a = (t - rec.times[j - 1]) / (rec.times[j] - rec.times[j - 1]);
            let fz = (1.0 - a) * totals[j - 1] + a * totals[j];
            [0.1 * fz, fz, 0.0]
        })
        .collect();
    PlateLoad {
        point: vec![[0.5, 0.0, -0.1]; n],
        torque: vec![[0.0; 3]; n],
        times,
        force,
    }
}

fn contacts_and_split(rec: &Recording, load: &PlateLoad) -> f64 {
    let cs = find_contacts(rec, &ContactSettings::default());
    let mut acc = 0.0;
    for c in cs.contacts.iter().filter(|c| !c.partial) {
        let lm = footprint_landmarks(rec, c, 0.0).expect("landmarks");
        let regions = Regions::new(lm, RegionRule::default()).expect("regions");
        let sp = segment_pressure(rec, c, &regions);
        let s = split_contact(&sp, load, &PlatePose::default(), 0.0).expect("split");
        acc += s.max_moment_residual();
    }
    acc
}

fn bench(c: &mut Criterion) {
    let Some(path) = unzip_sample() else {
        return;
    };
    let mut g = c.benchmark_group("pressure");
    g.sample_size(20);
    g.bench_function("read_rsscan_16MB_file", |b| {
        b.iter(|| read_file(Path::new(&path), &settings()).expect("reads"))
    });
    let rec = read_file(&path, &settings()).expect("reads");
    let load = plate(&rec);
    g.bench_function("contacts_only", |b| {
        b.iter(|| find_contacts(&rec, &ContactSettings::default()))
    });
    g.bench_function("contacts_and_split_whole_recording", |b| {
        b.iter(|| contacts_and_split(&rec, &load))
    });
    g.finish();
    let _ = std::fs::remove_file(&path);
}

criterion_group!(benches, bench);
criterion_main!(benches);
