//! Per-frame CPU time (thread CPU clock, so other processes on a busy machine do not inflate
//! it) of the two foot benchmarks: all 66 path elements of one foot (lengths, speeds, moment
//! arms, ligament tensions and their generalized forces) and RNEA on gait2354 grafted with the
//! 8-DOF foot. Usage: `cargo run --release -p talus-foot --example cpu_time`.
use talus_dynamics::{Workspace, inverse_dynamics, ligament_tension, path_kinematics_into};
use talus_foot::{Dof, FootOptions, Sides};

fn cpu_seconds() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we own; CLOCK_THREAD_CPUTIME_ID is valid on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn per_frame(n: usize, mut f: impl FnMut()) -> f64 {
    for _ in 0..n / 10 {
        f();
    }
    let t0 = cpu_seconds();
    for _ in 0..n {
        f();
    }
    (cpu_seconds() - t0) / n as f64
}

fn main() {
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
    let t = per_frame(200_000, || {
        ws.update_positions(&m, std::hint::black_box(&q));
        tau.iter_mut().for_each(|t| *t = 0.0);
        for l in m.ligaments() {
            let (len, _) = path_kinematics_into(&m, &ws, &l.path, &q, &qd, &mut arms);
            let f = ligament_tension(l, len);
            for (k, r) in arms.iter().enumerate() {
                tau[k] += r * f;
            }
        }
        for a in m.actuators() {
            std::hint::black_box(path_kinematics_into(&m, &ws, &a.path, &q, &qd, &mut arms));
        }
        std::hint::black_box(tau[0]);
    });
    println!(
        "66 foot elements (paths, moment arms, ligament forces and generalized forces): {:.2} us CPU per frame",
        t * 1e6
    );
    let shared = std::env::var("TALUS_SHARED")
        .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared").into());
    let p =
        std::path::Path::new(&shared).join("data/opensim/subject01_gait2354/gait2354_simbody.osim");
    if let Ok(lm) = talus_osim::load_model(&p) {
        let g = talus_foot::graft(&lm.model, &FootOptions::with_dof(Dof::Eight)).expect("graft");
        let n = g.nq();
        let q: Vec<f64> = (0..n).map(|k| 0.1 * (k as f64).sin()).collect();
        let qd: Vec<f64> = (0..n).map(|k| 0.5 * (k as f64).cos()).collect();
        let qdd: Vec<f64> = (0..n).map(|k| (k as f64 * 0.3).sin()).collect();
        let mut ws = Workspace::new(&g);
        let t = per_frame(200_000, || {
            std::hint::black_box(
                inverse_dynamics(&g, &mut ws, std::hint::black_box(&q), &qd, &qdd, &[])[0],
            );
        });
        println!(
            "RNEA on gait2354 grafted with the 8-DOF foot ({n} coordinates): {:.2} us CPU per frame",
            t * 1e6
        );
    }
    let p = std::path::Path::new(&shared)
        .join("data/opensim/reference/subject01_gait2354/subject01_simbody.osim");
    if let Ok(lm) = talus_osim::load_model(&p) {
        let g = lm.model;
        let n = g.nq();
        let q: Vec<f64> = (0..n).map(|k| 0.1 * (k as f64).sin()).collect();
        let qd: Vec<f64> = (0..n).map(|k| 0.5 * (k as f64).cos()).collect();
        let qdd: Vec<f64> = (0..n).map(|k| 2.0 * (k as f64 * 0.3).sin()).collect();
        let mut ws = Workspace::new(&g);
        let t = per_frame(200_000, || {
            std::hint::black_box(
                inverse_dynamics(&g, &mut ws, std::hint::black_box(&q), &qd, &qdd, &[])[0],
            );
        });
        println!(
            "RNEA on gait2354 ({n} coordinates): {:.2} us CPU per frame",
            t * 1e6
        );
    }
}
