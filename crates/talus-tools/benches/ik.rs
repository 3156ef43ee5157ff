//! IK benches for BENCHMARKS.md: per-frame IK on subject01 walk1 with the tasks of OpenSim's
//! `subject01_Setup_IK.xml` (151 frames; compare with `tools/bench_opensim_ik.py`), and the
//! Kalman smoother on a synthetic 1000-frame trial of the KUL foot model (47 coordinates,
//! 90 markers, 100 Hz), with its noise estimated (the default) and given. Model and trial loading are outside the timed region. Skips (prints
//! why) when the shared data folder is missing.

use criterion::{Criterion, criterion_group, criterion_main};
use talus_dynamics::Workspace;
use talus_model::Model;
use talus_tools::ik::{
    CoordinateTaskSpec, CoordinateValue, IkInput, IkMethod, IkSettings, TaskSpec,
};
use talus_trial::Markers;

/// Marker and coordinate tasks (apply = true) of an IK setup; default/manual values only
/// (the walk1 setup has no from_file task).
fn setup_tasks(path: &std::path::Path) -> TaskSpec {
    let text = std::fs::read_to_string(path).expect("setup");
    let doc = roxmltree::Document::parse(&text).expect("xml");
    let child = |n: roxmltree::Node, t: &str| {
        n.children()
            .find(|c| c.has_tag_name(t))
            .and_then(|c| c.text())
            .map(|s| s.trim().to_string())
    };
    let mut markers = Vec::new();
    let mut coordinates = Vec::new();
    for n in doc.descendants().filter(|n| n.is_element()) {
        let kind = n.tag_name().name();
        if (kind != "IKMarkerTask" && kind != "IKCoordinateTask")
            || child(n, "apply").is_some_and(|a| a == "false")
        {
            continue;
        }
        let name = n.attribute("name").expect("name").to_string();
        let w: f64 = child(n, "weight").map_or(1.0, |w| w.parse().expect("weight"));
        if kind == "IKMarkerTask" {
            markers.push((name, w));
        } else {
            let value = match child(n, "value_type").as_deref() {
                Some("manual_value") => CoordinateValue::Manual(
                    child(n, "value").map_or(0.0, |v| v.parse().expect("v")),
                ),
                _ => CoordinateValue::DefaultValue,
            };
            coordinates.push(CoordinateTaskSpec {
                name,
                weight: w,
                value,
            });
        }
    }
    TaskSpec {
        markers: Some(markers),
        coordinates,
    }
}

fn kul_trial(model: &Model) -> Markers {
    let nq = model.nq();
    let nfr = 1000;
    let rate = 100.0;
    let q0 = model.default_q();
    let mut ws = Workspace::new(model);
    let time: Vec<f64> = (0..nfr).map(|i| i as f64 / rate).collect();
    let mut positions = Vec::new();
    for &t in &time {
        let q: Vec<f64> = (0..nq)
            .map(|k| {
                let c = &model.coordinates()[k];
                let amp = if c.range[0].is_finite() && c.range[1].is_finite() {
                    0.1 * (c.range[1] - c.range[0]).min(1.0)
                } else {
                    0.05
                };
                q0[k] + amp * (2.0 * std::f64::consts::PI * t + k as f64).sin()
            })
            .collect();
        ws.update_positions(model, &q);
        for m in model.markers() {
            let p = ws.point_position(m.body, &m.location);
            positions.push([p.x, p.y, p.z]);
        }
    }
    Markers::new(
        model.markers().iter().map(|m| m.name.clone()).collect(),
        time,
        positions,
    )
    .expect("markers")
}

fn benches(c: &mut Criterion) {
    let Some(root) = talus_testkit::shared_dir() else {
        eprintln!("SKIP ik bench: shared data folder not found (set TALUS_SHARED)");
        return;
    };
    let model = talus_osim::load_model(
        root.join("data/opensim/reference/subject01_gait2354/subject01_simbody.osim"),
    )
    .expect("model")
    .model;
    let trc = talus_io::read_trc(root.join("data/opensim/subject01_gait2354/subject01_walk1.trc"))
        .expect("trc");
    let markers = trc.to_markers("subject01_walk1.trc").expect("markers");
    let spec = setup_tasks(&root.join("data/opensim/subject01_gait2354/subject01_Setup_IK.xml"));
    let s = IkSettings {
        tasks: spec,
        ..IkSettings::default()
    };
    let input = IkInput {
        markers: &markers,
        coordinates: None,
    };
    let mut g = c.benchmark_group("ik");
    // Task matching (well under 1 % of a run) is inside the timed region.
    g.bench_function("frame_ik_walk1_151_frames", |b| {
        b.iter(|| talus_tools::ik::run(&model, &input, &s).expect("ik"))
    });
    g.sample_size(10);
    let foot = talus_osim::load_model(root.join("data/kul_foot/DetailedFootModel_MTparam.osim"))
        .expect("kul foot")
        .model;
    let ktrial = kul_trial(&foot);
    let kinput = IkInput {
        markers: &ktrial,
        coordinates: None,
    };
    let ks = IkSettings {
        method: IkMethod::Kalman,
        ..IkSettings::default()
    };
    g.bench_function("kalman_kul_foot_1000_frames", |b| {
        b.iter(|| talus_tools::ik::run(&foot, &kinput, &ks).expect("kalman"))
    });
    // The same with every noise parameter given: no maximum-likelihood search (the per-frame
    // pass still runs: it finds the gaps and the starting points after them).
    let given = IkSettings {
        kalman: talus_tools::ik::KalmanSettings {
            marker_noise: Some(0.002),
            jerk_noise_rotational: Some(1e3),
            jerk_noise_translational: Some(10.0),
            ..talus_tools::ik::KalmanSettings::default()
        },
        ..ks.clone()
    };
    g.bench_function("kalman_kul_foot_1000_frames_noise_given", |b| {
        b.iter(|| talus_tools::ik::run(&foot, &kinput, &given).expect("kalman"))
    });
    g.finish();
}

criterion_group!(ik, benches);
criterion_main!(ik);
