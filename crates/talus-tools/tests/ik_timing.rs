//! Timing runs for BENCHMARKS.md (ignored by default; run with
//! `cargo test --release -p talus-tools --test ik_timing -- --ignored --nocapture`).
//! Solver only: model and trial loading are outside the timed region.

use std::time::Instant;

use talus_dynamics::Workspace;
use talus_tools::ik::{IkInput, IkMethod, IkSettings};

#[test]
#[ignore]
fn time_frame_ik_walk1() {
    let (Some(mp), Some(tp)) = (
        talus_testkit::shared_or_skip(
            "ik_timing",
            "data/opensim/reference/subject01_gait2354/subject01_simbody.osim",
        ),
        talus_testkit::shared_or_skip(
            "ik_timing",
            "data/opensim/subject01_gait2354/subject01_walk1.trc",
        ),
    ) else {
        return;
    };
    let model = talus_osim::load_model(&mp).expect("model").model;
    let trc = talus_io::read_trc(&tp).expect("trc");
    let markers = trc.to_markers("walk1.trc").expect("markers");
    let input = IkInput {
        markers: &markers,
        coordinates: None,
    };
    let s = IkSettings::default();
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t0 = Instant::now();
        let out = talus_tools::ik::run(&model, &input, &s).expect("ik");
        best = best.min(t0.elapsed().as_secs_f64());
        assert_eq!(out.nframes(), 151, "all frames");
        let it: usize = out.per_frame.iter().map(|d| d.iterations).sum();
        eprintln!("mean iterations {:.2}", it as f64 / 151.0);
    }
    eprintln!(
        "per-frame IK walk1: {:.3} ms/frame (best of 5, 151 frames)",
        best * 1e3 / 151.0
    );
}

#[test]
#[ignore]
fn time_kalman_kul_foot_1000_frames() {
    let Some(mp) =
        talus_testkit::shared_or_skip("ik_timing", "data/kul_foot/DetailedFootModel_MTparam.osim")
    else {
        return;
    };
    let model = talus_osim::load_model(&mp).expect("model").model;
    let nq = model.nq();
    let nfr = 1000;
    let rate = 100.0;
    let q0 = model.default_q();
    let mut ws = Workspace::new(&model);
    let names: Vec<String> = model.markers().iter().map(|m| m.name.clone()).collect();
    let mut positions = Vec::new();
    let time: Vec<f64> = (0..nfr).map(|i| i as f64 / rate).collect();
    for &t in &time {
        let q: Vec<f64> = (0..nq)
            .map(|k| {
                let c = &model.coordinates()[k];
                let mid = if c.range[0].is_finite() && c.range[1].is_finite() {
                    0.5 * (c.range[0] + c.range[1])
                } else {
                    q0[k]
                };
                let amp = if c.range[0].is_finite() && c.range[1].is_finite() {
                    0.1 * (c.range[1] - c.range[0]).min(1.0)
                } else {
                    0.05
                };
                mid * 0.0 + q0[k] + amp * (2.0 * std::f64::consts::PI * t + k as f64).sin()
            })
            .collect();
        ws.update_positions(&model, &q);
        for m in model.markers() {
            let p = ws.point_position(m.body, &m.location);
            positions.push([p.x, p.y, p.z]);
        }
    }
    let markers = talus_trial::Markers::new(names, time, positions).expect("markers");
    let s = IkSettings {
        method: IkMethod::Kalman,
        ..IkSettings::default()
    };
    let input = IkInput {
        markers: &markers,
        coordinates: None,
    };
    let t0 = Instant::now();
    let out = talus_tools::ik::run(&model, &input, &s).expect("kalman");
    let dt = t0.elapsed().as_secs_f64();
    eprintln!(
        "Kalman smoother, KUL foot model ({} coordinates, {} markers), {nfr} frames: {:.3} s",
        nq,
        model.markers().len(),
        dt
    );
    assert_eq!(out.nframes(), nfr, "all frames");
}
