//! The scale tool's stages on OpenSim's Tutorial 5 (gait2354, subject01 static trial):
//! model parse, marker-file parse, scale factors + model scaling, marker placement with the
//! OpenSim-compatible static pose and with the converged one.
//!
//! `cargo bench -p talus-tools --bench scale`; skipped (prints a reason) without TALUS_SHARED.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use talus_tools::scale::{
    Measurement, PlacerSettings, PoseSolver, ScalerSettings, ScalingStep, compute_scale_factors,
    place_markers, scale_model,
};

/// A measurement scaling `bodies` on all three axes from `pairs` (the same shape as the
/// thesis' uniform foot factor).
fn measurement(name: &str, pairs: &[(&str, &str)], bodies: &[&str]) -> Measurement {
    Measurement::uniform(name, bodies, pairs)
}

fn bench(c: &mut Criterion) {
    let Some(dir) = talus_testkit::shared_or_skip("scale bench", "data/opensim") else {
        return;
    };
    // The generic model carries no markers (Tutorial 5 adds gait2354_Scale_MarkerSet.xml, a
    // talus-cli step); OpenSim's ModelScaler output has them, so it stands in for the generic
    // model: the work per stage is the same.
    let model_path = dir.join("reference/subject01_gait2354/subject01_scaledOnly.osim");
    let trc_path = dir.join("subject01_gait2354/subject01_static.trc");
    let generic = dir.join("subject01_gait2354/gait2354_simbody.osim");
    c.bench_function("scale/parse gait2354_simbody.osim", |b| {
        b.iter(|| talus_osim::load_model(black_box(&generic)).expect("model"))
    });
    c.bench_function("scale/parse subject01_static.trc", |b| {
        b.iter(|| talus_io::read_trc(black_box(&trc_path)).expect("trc"))
    });
    let model = talus_osim::load_model(&model_path).expect("model").model;
    let trc = talus_io::read_trc(&trc_path)
        .expect("trc")
        .to_markers("subject01_static.trc")
        .expect("markers");
    // Tutorial 5's measurements (gait2354_Setup_Scale.xml), on the model's own markers.
    let scaler = ScalerSettings {
        scaling_order: vec![ScalingStep::Measurements],
        measurements: vec![
            measurement(
                "torso",
                &[("Top.Head", "R.ASIS"), ("Top.Head", "L.ASIS")],
                &["torso"],
            ),
            measurement("pelvis", &[("R.ASIS", "L.ASIS")], &["pelvis"]),
            measurement(
                "thigh",
                &[("R.ASIS", "R.Knee.Lat"), ("L.ASIS", "L.Knee.Lat")],
                &["femur_r", "femur_l"],
            ),
            measurement(
                "shank",
                &[("R.Knee.Lat", "R.Ankle.Lat"), ("L.Knee.Lat", "L.Ankle.Lat")],
                &["tibia_r", "tibia_l"],
            ),
        ],
        manual_scales: Vec::new(),
        time_range: (1.0, 2.0),
        preserve_mass_distribution: true,
    };
    if model.find_marker("Top.Head").is_none() {
        eprintln!("scale bench: subject01_scaledOnly.osim has no Tutorial 5 markers; skipped");
        return;
    }
    c.bench_function("scale/factors + scale_model", |b| {
        b.iter(|| {
            let f = compute_scale_factors(&model, Some(&trc), &scaler).expect("factors");
            scale_model(&model, &f.factors, true, 72.6).expect("scale")
        })
    });
    let rep = compute_scale_factors(&model, Some(&trc), &scaler).expect("factors");
    let (scaled, _) = scale_model(&model, &rep.factors, true, 72.6).expect("scale");
    for (label, solver) in [
        ("opensim", PoseSolver::OpenSim),
        ("converged", PoseSolver::Converged),
    ] {
        let placer = PlacerSettings {
            marker_tasks: Vec::new(),
            coordinate_tasks: Vec::new(),
            time_range: (1.0, 1.01),
            max_marker_movement: -1.0,
            move_markers: true,
            pose_solver: solver,
        };
        c.bench_function(&format!("scale/place_markers ({label})"), |b| {
            b.iter(|| place_markers(black_box(&scaled), &trc, &placer).expect("place"))
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
