//! RNEA, CRBA and forward kinematics on OpenSim's gait2354 (scaled subject01, 23 coordinates).
//! Needs the shared data (TALUS_SHARED); prints a skip notice without it.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use talus_dynamics::{Workspace, inverse_dynamics, mass_matrix};

fn gait2354() -> Option<talus_model::Model> {
    let shared = std::env::var("TALUS_SHARED")
        .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared").into());
    let p = std::path::Path::new(&shared)
        .join("data/opensim/reference/subject01_gait2354/subject01_simbody.osim");
    if !p.exists() {
        eprintln!("SKIP rnea bench: {} not found", p.display());
        return None;
    }
    Some(talus_osim::load_model(p).ok()?.model)
}

fn bench(c: &mut Criterion) {
    let Some(m) = gait2354() else { return };
    let n = m.nq();
    let q: Vec<f64> = (0..n).map(|k| 0.1 * (k as f64).sin()).collect();
    let qd: Vec<f64> = (0..n).map(|k| 0.5 * (k as f64).cos()).collect();
    let qdd: Vec<f64> = (0..n).map(|k| 2.0 * (k as f64 * 0.3).sin()).collect();
    let mut ws = Workspace::new(&m);
    c.bench_function("rnea_gait2354", |b| {
        b.iter(|| black_box(inverse_dynamics(&m, &mut ws, black_box(&q), &qd, &qdd, &[])[0]))
    });
    c.bench_function("crba_gait2354", |b| {
        b.iter(|| black_box(mass_matrix(&m, &mut ws, black_box(&q))[(0, 0)]))
    });
    c.bench_function("positions_gait2354", |b| {
        b.iter(|| ws.update_positions(&m, black_box(&q)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
