#[path = "common/kalman_bench.rs"]
mod kalman_bench;
use kalman_bench::*;
use talus_synth::{FaultSettings, faulty_markers};
use talus_tools::ik::{IkInput, IkMethod, IkSettings};
use talus_trial::Series;

#[test]
fn debug_seed() {
    let walk_path = talus_testkit::shared_or_skip("dbg", WALK).unwrap();
    let kul_path = talus_testkit::shared_or_skip("dbg", KUL).unwrap();
    let subject = kul_subject(&kul_path, &walk(&walk_path));
    let model = &subject.model;
    let seed: u64 = std::env::var("SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(4);
    let coord = std::env::var("COORD").unwrap_or("metatarsophalangeal_pfdf_r".into());
    let body = std::env::var("BODY").unwrap_or("toes_r".into());
    let foot_markers: Vec<String> = model.markers().iter().filter(|m| ["calcn_r","midfoot_r","forefoot_r","toes_r"].contains(&model.body(m.body).name.as_str())).map(|m| m.name.clone()).collect();
    let case = Case { duration_s: 1.2, rate_hz: 100.0, seeds: vec![seed], noise_m: 0.002, outlier_fraction: 0.01, outlier_m: 0.03,
        marker_gaps: (1, foot_markers, (0.3, 0.3)), segment_gaps: (1, vec![body], (0.4, 0.4)) };
    let time = case.time();
    let truth = subject.cycle.trajectory(model, time.clone()).unwrap();
    let fs = FaultSettings { noise_m: case.noise_m, outlier_fraction: case.outlier_fraction, outlier_m: case.outlier_m, gaps: case.gaps(0, seed), seed };
    eprintln!("gaps {:?}", fs.gaps);
    let fm = faulty_markers(model, &truth, &fs).unwrap();
    let input = IkInput { markers: &fm.markers, coordinates: None };
    let kal = talus_tools::ik::run(model, &input, &IkSettings { method: IkMethod::Kalman, ..IkSettings::default() }).unwrap();
    let fr = talus_tools::ik::run(model, &input, &IkSettings::default()).unwrap();
    let k = model.find_coordinate(&coord).unwrap().index();
    let nq = model.nq();
    let tq = truth.series(Series::Q).unwrap();
    let kq = kal.trajectory.series(Series::Q).unwrap();
    let ks = kal.trajectory.series(Series::QStd).unwrap();
    let fq = fr.trajectory.series(Series::Q).unwrap();
    if let Some(n) = &kal.noise { eprintln!("sigma {:.3} mm", n.marker_noise*1e3); for c in &n.coordinates { if c.name == coord { eprintln!("{:?}", c); } } }
    for w in kal.warning_lines() { if w.contains(&coord) || w.contains("unobserv") { eprintln!("W {w}"); } }
    for f in (0..time.len()).step_by(2) {
        let d = |v: &[f64]| v[f*nq+k].to_degrees();
        eprintln!("{:.2} truth {:8.2} kal {:8.2} sd {:6.2} frame {:8.2}", time[f], d(tq), d(kq), d(ks), d(fq));
    }
}
