//! `talus demo` end to end: runs the demo into a temporary folder and checks what it wrote by
//! reading the files back (talus-io, talus-osim), independently of the summary it returns.

use std::path::{Path, PathBuf};

use talus_cli::demo::{DemoOptions, IkMethod, run_with};
use talus_io::{Table, read_sto, read_trc};
use talus_osim::setup::ExternalLoads;
use talus_synth::StanceSettings;

/// A fresh folder under the system temp dir (removed at the end of each test).
fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("talus_demo_test_{tag}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn quiet() -> DemoOptions {
    DemoOptions {
        progress: false,
        ..DemoOptions::default()
    }
}

fn column(t: &Table, name: &str) -> Vec<f64> {
    t.column(name)
        .unwrap_or_else(|| panic!("column {name} missing"))
}

const FOOT_DOF: [&str; 8] = [
    "ankle_pfdf_r",
    "subtalar_inev_r",
    "chopart_obl_r",
    "chopart_antpos_r",
    "tarsometatarsal_1r_r",
    "tarsometatarsal_5r_r",
    "metatarsophalangeal_pfdf_r",
    "metatarsophalangeal_abad_r",
];

fn read(dir: &Path, name: &str) -> Table {
    read_sto(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn demo_writes_consistent_outputs() {
    let dir = temp_dir("main");
    let summary = run_with(&dir, &quiet()).expect("demo runs");

    // Every listed file exists and is not empty.
    assert!(summary.files.len() >= 15, "{:?}", summary.files);
    for (what, p) in &summary.files {
        let len = std::fs::metadata(p)
            .unwrap_or_else(|e| panic!("{what}: {}: {e}", p.display()))
            .len();
        assert!(len > 0, "{what} is empty");
    }

    // Markers: one frame per sample, the model's 25 markers (8 shank + 17 foot, 8-DOF set).
    let trc = read_trc(dir.join("markers.trc")).expect("markers.trc parses");
    assert_eq!(trc.nframes(), summary.frames);
    assert_eq!(trc.nmarkers(), 25);
    assert!(
        trc.positions
            .iter()
            .all(|p| p.iter().all(|v| v.is_finite()))
    );

    // The model file re-imports with the same coordinates.
    let loaded = talus_osim::load_model(dir.join("foot_8dof_r.osim")).expect("osim re-imports");
    assert_eq!(loaded.model.nq(), 14, "6 shank + 8 foot coordinates");
    assert_eq!(loaded.model.ligaments().len(), 36);

    // IK against the truth, from the files (both in degrees).
    let truth = read(&dir, "true_coordinates.mot");
    let ik = read(&dir, "ik.mot");
    assert_eq!(ik.meta.in_degrees, Some(true));
    assert_eq!(ik.nrows(), truth.nrows());
    let mut sq = 0.0;
    let mut n = 0usize;
    for dof in FOOT_DOF {
        for (a, b) in column(&ik, dof).iter().zip(column(&truth, dof)) {
            sq += (a - b).powi(2);
            n += 1;
        }
    }
    let rms = (sq / n as f64).sqrt();
    // The brief's requirement: < 1 deg RMS with 1 mm marker noise.
    assert!(rms < 1.0, "IK RMS {rms} deg");
    // The summary reports the same number (file round trip: shortest round-trip numbers, 1e-9).
    assert!(
        (rms - summary.ik_rms_deg).abs() < 1e-9,
        "{rms} vs {}",
        summary.ik_rms_deg
    );
    // ... and IK is not trivially the truth: 1 mm noise must leave some error (> 0.01 deg).
    assert!(rms > 0.01, "IK RMS {rms} deg is suspiciously small");

    // ID: with and without ligaments differ on a midfoot/forefoot DOF.
    let with = read(&dir, "id_with_ligaments.sto");
    let without = read(&dir, "id_without_ligaments.sto");
    let mut largest = 0.0f64;
    for dof in [
        "chopart_obl_r",
        "chopart_antpos_r",
        "tarsometatarsal_1r_r",
        "tarsometatarsal_5r_r",
    ] {
        let l = format!("{dof}_moment");
        for (a, b) in column(&with, &l).iter().zip(column(&without, &l)) {
            largest = largest.max((a - b).abs());
        }
    }
    // Tens to hundreds of N in the midfoot ligaments at ~1 cm moment arms: well above 0.5 N m.
    assert!(
        largest > 0.5,
        "ligaments change midfoot/forefoot moments by only {largest} N m"
    );
    // The ankle plantarflexor moment peaks near push-off, of physiological size: 1-2 N m/kg.
    let ankle = column(&without, "ankle_pfdf_r_moment");
    let pf = ankle.iter().cloned().fold(f64::INFINITY, f64::min) / summary.body_mass_kg;
    assert!((-2.0..-1.0).contains(&pf), "ankle peak {pf} N m/kg");

    // GRF: vertical peak 1.1 body weights, regions sum to the total, COP rolls heel to toe.
    let grf = read(&dir, "grf.mot");
    let bw = summary.body_mass_kg * loaded.model.gravity.norm();
    let fy = column(&grf, "total_ground_force_vy");
    let peak = fy.iter().cloned().fold(0.0, f64::max) / bw;
    // Sampled at 100 Hz, the broad hump's sampled maximum is within 0.5 % of its true peak.
    assert!((peak - 1.1).abs() < 0.0055, "GRF peak {peak} BW");
    let regional: Vec<Vec<f64>> = ["calcn_r", "midfoot_r", "forefoot_r", "toes_r"]
        .iter()
        .map(|b| column(&grf, &format!("{b}_ground_force_vy")))
        .collect();
    for (f, total) in fy.iter().enumerate() {
        let sum: f64 = regional.iter().map(|r| r[f]).sum();
        // Round-off of the written numbers only (1e-9 relative to body weight).
        assert!(
            (sum - total).abs() < 1e-9 * bw,
            "frame {f}: {sum} vs {total}"
        );
    }
    let px = column(&grf, "total_ground_force_px");
    let roll = px[px.len() - 1] - px[0];
    // Heel contact to the toes: more than 0.12 m of a ~0.24 m foot.
    assert!(roll > 0.12, "COP moves only {roll} m");
    for w in px.windows(2) {
        // Heel to toe without stepping back (1 mm slack for the segments' own motion).
        assert!(w[1] > w[0] - 1e-3, "COP moves back: {w:?}");
    }

    // The ExternalLoads file drives talus's own ID tool to the demo's numbers with ligaments:
    // the foot DOF depend on the GRF and the pose, and hardly on qdd (small foot inertias),
    // so GCV-spline derivatives instead of the smoother's change them by < 1 % of the peak.
    let loads = ExternalLoads::read(dir.join("grf.xml")).expect("grf.xml parses");
    assert_eq!(loads.forces.len(), 4);
    assert_eq!(loads.datafile.as_deref(), Some("grf.mot"));
    let forces = loads
        .to_loads(&grf, "grf.xml", "grf.mot")
        .expect("loads resolve");
    let rerun = talus_tools::id::run(
        &loaded.model,
        &talus_tools::id::IdInput {
            coordinates: &ik,
            loads: &forces,
        },
        &talus_tools::id::IdSettings::default(),
    )
    .expect("ID runs");
    let rerun_t = rerun.to_table();
    for dof in FOOT_DOF {
        let l = format!("{dof}_moment");
        let a = column(&rerun_t, &l);
        let b = column(&with, &l);
        let peak = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let diff = a
            .iter()
            .zip(&b)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(
            diff < 0.01 * peak,
            "{l}: rerun differs by {diff} (peak {peak})"
        );
    }

    // Plots: PNG files with the PNG signature, SVG with the panel titles.
    for name in ["joint_angles", "joint_moments", "grf"] {
        let png = std::fs::read(dir.join(format!("{name}.png"))).expect("png");
        assert_eq!(&png[1..4], b"PNG", "{name}.png");
        let svg = std::fs::read_to_string(dir.join(format!("{name}.svg"))).expect("svg");
        assert!(svg.contains("% stance"), "{name}.svg has its axis label");
    }
    let svg = std::fs::read_to_string(dir.join("joint_angles.svg")).unwrap_or_default();
    assert!(
        FOOT_DOF.iter().all(|d| svg.contains(d)),
        "one panel per foot DOF"
    );

    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn demo_is_reproducible_and_per_frame_ik_works() {
    let a = temp_dir("rep_a");
    let b = temp_dir("rep_b");
    let opts = DemoOptions {
        plots: false,
        ..quiet()
    };
    run_with(&a, &opts).expect("first run");
    run_with(&b, &opts).expect("second run");
    let ta = std::fs::read(a.join("markers.trc")).expect("trc a");
    let tb = std::fs::read(b.join("markers.trc")).expect("trc b");
    assert_eq!(ta, tb, "same seed, same noisy markers");
    // Another seed gives other noise.
    let c = temp_dir("rep_c");
    run_with(
        &c,
        &DemoOptions {
            stance: StanceSettings {
                seed: 99,
                ..opts.stance.clone()
            },
            ..opts.clone()
        },
    )
    .expect("third run");
    let tc = std::fs::read(c.join("markers.trc")).expect("trc c");
    assert_ne!(ta, tc);
    // The per-frame fallback also meets the 1 deg requirement.
    let d = temp_dir("rep_d");
    let s = run_with(
        &d,
        &DemoOptions {
            ik: IkMethod::PerFrame,
            ..opts
        },
    )
    .expect("per-frame run");
    assert!(s.ik_rms_deg < 1.0, "per-frame IK RMS {} deg", s.ik_rms_deg);
    for p in [a, b, c, d] {
        let _ = std::fs::remove_dir_all(p);
    }
}

#[test]
fn bad_options_are_errors() {
    let dir = temp_dir("bad");
    let stance = |rate_hz: f64, stance_s: f64| DemoOptions {
        stance: StanceSettings {
            rate_hz,
            stance_s,
            ..StanceSettings::default()
        },
        ..quiet()
    };
    // No frames, no duration, and 6 frames (the demo needs 12).
    for opts in [stance(0.0, 0.6), stance(100.0, f64::NAN), stance(10.0, 0.5)] {
        assert!(run_with(&dir, &opts).is_err(), "{opts:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
