//! Per-frame costs of the foot model: paths, moment arms and ligament forces of all 66 elements
//! of one foot (standalone 8-DOF model, right side), and inverse dynamics on gait2354 grafted
//! with the 8-DOF foot (needs the shared data; skipped without it).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use talus_dynamics::{Workspace, inverse_dynamics, ligament_tension, path_kinematics_into};
use talus_foot::{Dof, FootOptions, Sides};

fn bench(c: &mut Criterion) {
    let m = talus_foot::build_foot(&FootOptions {
        dof: Dof::Eight,
        sides: Sides::Right,
        ..FootOptions::default()
    })
    .expect("foot model");
    let n = m.nq();
    let q: Vec<f64> = (0..n).map(|k| 0.1 * (k as f64).sin()).collect();
    let qd: Vec<f64> = (0..n).map(|k| 0.5 * (k as f64).cos()).collect();
    let mut ws = Workspace::new(&m);
    let mut tau = vec![0.0; n];
    let mut arms = vec![0.0; n];
    c.bench_function("foot8_66_elements_paths_moment_arms_forces", |b| {
        b.iter(|| {
            ws.update_positions(&m, black_box(&q));
            tau.iter_mut().for_each(|t| *t = 0.0);
            for l in m.ligaments() {
                let (length, _speed) = path_kinematics_into(&m, &ws, &l.path, &q, &qd, &mut arms);
                let t = ligament_tension(l, length);
                for (k, r) in arms.iter().enumerate() {
                    tau[k] += r * t;
                }
            }
            for a in m.actuators() {
                black_box(path_kinematics_into(&m, &ws, &a.path, &q, &qd, &mut arms));
            }
            black_box(tau[0])
        })
    });
    let shared = std::env::var("TALUS_SHARED")
        .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared").into());
    let p =
        std::path::Path::new(&shared).join("data/opensim/subject01_gait2354/gait2354_simbody.osim");
    if !p.exists() {
        eprintln!("SKIP grafted ID bench: {} not found", p.display());
        return;
    }
    let leg = talus_osim::load_model(&p).expect("gait2354").model;
    let g = talus_foot::graft(&leg, &FootOptions::with_dof(Dof::Eight)).expect("graft");
    let n = g.nq();
    let q: Vec<f64> = (0..n).map(|k| 0.1 * (k as f64).sin()).collect();
    let qd: Vec<f64> = (0..n).map(|k| 0.5 * (k as f64).cos()).collect();
    let qdd: Vec<f64> = (0..n).map(|k| 2.0 * (k as f64 * 0.3).sin()).collect();
    let mut ws = Workspace::new(&g);
    c.bench_function("id_gait2354_grafted_foot8", |b| {
        b.iter(|| black_box(inverse_dynamics(&g, &mut ws, black_box(&q), &qd, &qdd, &[])[0]))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
