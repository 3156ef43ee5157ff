//! `analyze::run` against OpenSim 4.6 on the KUL foot model (reference made by
//! /work/shared/tools/opensim_kul_foot_reference.py: 20 poses, zero speed), and its speeds
//! against finite differences of its lengths on a smooth motion.

use talus_io::Table;
use talus_tools::analyze::{AnalyzeInput, AnalyzeSettings, run};

#[test]
fn kul_foot_analysis_equals_opensim_reference() {
    let Some(refdir) = talus_testkit::shared_or_skip("analyze_kul_foot", "data/kul_foot/reference")
    else {
        return;
    };
    let model = talus_osim::load_model(refdir.join("../DetailedFootModel_MTparam.osim"))
        .unwrap()
        .model;
    let poses = talus_io::read_sto(refdir.join("poses.mot")).unwrap();
    let lf = talus_io::read_sto(refdir.join("lengths_forces.sto")).unwrap();
    let ma = talus_io::read_sto(refdir.join("moment_arms_r.sto")).unwrap();
    // --lowpass -1: no filtering; q is the interpolating spline at the poses.
    let input = AnalyzeInput {
        coordinates: &poses,
    };
    let out = run(&model, &input, &AnalyzeSettings::default()).unwrap();
    assert_eq!(out.time().len(), 20);
    let (mut wl, mut wt, mut wm) = (0.0f64, 0.0f64, 0.0f64);
    let mut n = [0usize; 3];
    for (e, name) in out.names.iter().enumerate() {
        if let Some(col) = lf.column(&format!("{name}_length")) {
            for f in 0..20 {
                let d = (out.length.row(f)[e] - col[f]).abs();
                // 1e-9 m: the reference has 12 significant digits (< 1e-12 m here).
                assert!(
                    d <= 1e-9,
                    "{name} pose {f}: length {} vs {}",
                    out.length.row(f)[e],
                    col[f]
                );
                wl = wl.max(d);
            }
            n[0] += 1;
        }
        if let Some(col) = lf.column(&format!("{name}_tension")) {
            for f in 0..20 {
                let d = (out.tension.row(f)[e] - col[f]).abs() / col[f].abs().max(1e-3);
                // relative 1e-6 (12-digit reference)
                assert!(
                    d <= 1e-6,
                    "{name} pose {f}: tension {} vs {}",
                    out.tension.row(f)[e],
                    col[f]
                );
                wt = wt.max(d);
            }
            n[1] += 1;
        }
        for (c, arms) in &out.moment_arms {
            if let Some(col) = ma.column(&format!("{name}_on_{c}")) {
                for f in 0..20 {
                    let d = (arms.row(f)[e] - col[f]).abs();
                    // 1e-7 m
                    assert!(
                        d <= 1e-7,
                        "{name} on {c} pose {f}: {} vs {}",
                        arms.row(f)[e],
                        col[f]
                    );
                    wm = wm.max(d);
                }
                n[2] += 1;
            }
        }
    }
    eprintln!(
        "kul_foot analyze: {} lengths, {} tensions, {} moment-arm series; worst: length {wl:.2e} m, tension {wt:.2e} rel, moment arm {wm:.2e} m",
        n[0], n[1], n[2]
    );
    assert!(
        n[0] >= 134 && n[1] >= 74 && n[2] >= 67 * 8,
        "matched {n:?} reference columns"
    );
    // The tables carry every element and the speeds file exists.
    let tables = out.tables();
    assert!(
        tables
            .iter()
            .any(|(s, _)| s == "PathAnalysis_lengthening_speed")
    );
    assert!(
        tables
            .iter()
            .any(|(s, _)| s == "PathAnalysis_MomentArm_ankle_pfdf_r")
    );
}

#[test]
fn lengthening_speed_is_the_time_derivative_of_length() {
    let Some(p) = talus_testkit::shared_or_skip(
        "analyze_speed",
        "data/kul_foot/DetailedFootModel_MTparam.osim",
    ) else {
        return;
    };
    let model = talus_osim::load_model(p).unwrap().model;
    // A smooth 1 s motion of every right-foot coordinate, 1 kHz.
    let names = [
        "ankle_pfdf_r",
        "subtalar_inev_r",
        "chopart_obl_r",
        "tarsometatarsal_1r_r",
        "metatarsophalangeal_pfdf_r",
    ];
    let mut t = Table::new(names.iter().map(|s| s.to_string()).collect());
    t.meta.in_degrees = Some(false);
    let dt = 1e-3;
    for i in 0..=1000 {
        let time = i as f64 * dt;
        let row: Vec<f64> = (0..names.len())
            .map(|k| 0.2 * (2.0 * std::f64::consts::PI * (1.0 + 0.3 * k as f64) * time).sin())
            .collect();
        t.push_row(time, &row).unwrap();
    }
    let out = run(
        &model,
        &AnalyzeInput { coordinates: &t },
        &AnalyzeSettings::default(),
    )
    .unwrap();
    let nf = out.time().len();
    let mut worst = 0.0f64;
    let mut peak = 0.0f64;
    for e in 0..out.names.len() {
        for f in 10..nf - 10 {
            let l = |g: usize| out.length.row(g)[e];
            // fourth-order central difference (frames within 10 samples of the ends are left
            // out: the quintic spline's end conditions make its high derivatives large there,
            // and the difference's truncation error with them, ~3e-7 m/s)
            let fd = (-l(f + 2) + 8.0 * l(f + 1) - 8.0 * l(f - 1) + l(f - 2)) / (12.0 * dt);
            worst = worst.max((out.lengthening_speed.row(f)[e] - fd).abs());
            peak = peak.max(out.lengthening_speed.row(f)[e].abs());
        }
    }
    eprintln!(
        "speed vs 4th-order central differences: worst {worst:.2e} m/s, peak speed {peak:.3} m/s"
    );
    // Fourth-order differences at 1 ms on a motion of <= 1.6 Hz: truncation
    // ~ L^(5) dt^4 / 30 ~ 1e-10 m/s; round-off of lengths ~ 1e-16 m / 1e-3 s ~ 1e-13 m/s. A
    // wrong speed (e.g. a missing moving-point term) would be off by ~1e-3 m/s or more.
    assert!(peak > 1e-3, "motion too small to test");
    assert!(worst <= 1e-8, "worst {worst}");
}
