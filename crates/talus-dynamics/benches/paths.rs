//! Path lengths, moment arms and ligament forces for every element of the KUL foot model, per
//! frame (`cargo bench -p talus-dynamics --bench paths`). Needs the shared data (TALUS_SHARED);
//! without it the bench prints a skip and measures nothing.
//!
//! The model is read with talus-osim (a dev-dependency).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use talus_dynamics::{Workspace, ligament_tension, path_kinematics};
use talus_model::Model;

fn kul_model() -> Option<Model> {
    let shared = match std::env::var_os("TALUS_SHARED") {
        Some(v) => std::path::PathBuf::from(v),
        None => std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared"),
    };
    let p = shared.join("data/kul_foot/DetailedFootModel_MTparam.osim");
    if !p.exists() {
        eprintln!("SKIP paths bench: {} not found", p.display());
        return None;
    }
    talus_osim::load_model(&p).ok().map(|lm| lm.model)
}

fn bench(c: &mut Criterion) {
    let Some(model) = kul_model() else { return };
    let mut ws = Workspace::new(&model);
    let nq = model.nq();
    let q: Vec<f64> = (0..nq).map(|k| 0.1 * ((k as f64) * 0.7).sin()).collect();
    let qd: Vec<f64> = (0..nq).map(|k| 0.5 * ((k as f64) * 1.3).cos()).collect();
    let n = model.ligaments().len() + model.actuators().len() + model.muscles().len();
    eprintln!(
        "kul_foot: {} ligaments, {} path actuators, {} muscles ({n} paths), {nq} coordinates",
        model.ligaments().len(),
        model.actuators().len(),
        model.muscles().len()
    );
    c.bench_function("kul_foot_all_paths_per_frame", |b| {
        b.iter(|| {
            ws.update_positions(&model, black_box(&q));
            let mut acc = 0.0;
            for l in model.ligaments() {
                let pk = path_kinematics(&model, &ws, &l.path, &q, &qd);
                acc += ligament_tension(l, pk.length) + pk.moment_arms[0];
            }
            for a in model.actuators() {
                acc += path_kinematics(&model, &ws, &a.path, &q, &qd).length;
            }
            for m in model.muscles() {
                acc += path_kinematics(&model, &ws, &m.path, &q, &qd).length;
            }
            black_box(acc)
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
