//! Micro benchmarks on walk1-sized data: the InverseDynamicsTool coordinate pipeline (151 rows
//! at 60 Hz with times rounded to 1 ms, 23 columns, 6 Hz cutoff), one quintic GCV fit of 313
//! points, and the GRF path (18 cubic GCV splines of 1501 points at 600 Hz, times rounded to
//! 0.1 ms as in subject01_walk1_grf.mot).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;
use talus_signal::{
    GcvSpline, IdCoordinateOptions, opensim_external_load_functions, opensim_id_coordinate_pipeline,
};

fn walk1_like() -> (Vec<f64>, Vec<Vec<f64>>) {
    let time: Vec<f64> = (0..151)
        .map(|i| (i as f64 / 60.0 * 1000.0).round() / 1000.0)
        .collect();
    let cols = (0..23)
        .map(|c| {
            time.iter()
                .map(|&t| 20.0 * (2.0 * std::f64::consts::PI * (0.8 + 0.1 * c as f64) * t).sin())
                .collect()
        })
        .collect();
    (time, cols)
}

fn grf_like() -> (Vec<f64>, Vec<Vec<f64>>) {
    let time: Vec<f64> = (0..1501)
        .map(|i| (i as f64 / 600.0 * 10000.0).round() / 10000.0)
        .collect();
    let cols = (0..18)
        .map(|c| {
            time.iter()
                .map(|&t| {
                    let w = 2.0 * std::f64::consts::PI * (0.9 + 0.13 * c as f64);
                    700.0 * (w * t).sin().max(0.0) + 3.0 * (7.0 * w * t).cos()
                })
                .collect()
        })
        .collect();
    (time, cols)
}

fn bench(c: &mut Criterion) {
    let (time, cols) = walk1_like();
    let labels: Vec<String> = (0..cols.len()).map(|c| format!("c{c}")).collect();
    let table = talus_trial::Table::from_columns(labels, time.clone(), &cols).expect("table");
    let opts = IdCoordinateOptions {
        lowpass_cutoff_hz: 6.0,
        time_range: (0.0, 2.5),
        in_degrees: true,
        rotational: vec![true; 23],
        spline_fit: talus_signal::SplineFit::OpenSimSearch,
    };
    c.bench_function("id_coordinate_pipeline_walk1_size", |b| {
        b.iter(|| opensim_id_coordinate_pipeline(black_box(&table), &opts))
    });
    let unfiltered = IdCoordinateOptions {
        lowpass_cutoff_hz: -1.0,
        ..opts.clone()
    };
    c.bench_function("id_coordinate_pipeline_walk1_size_unfiltered", |b| {
        b.iter(|| opensim_id_coordinate_pipeline(black_box(&table), &unfiltered))
    });
    let x: Vec<f64> = (0..313).map(|i| -1.25 + 0.016 * i as f64).collect();
    let y: Vec<f64> = x.iter().map(|t| t.sin()).collect();
    c.bench_function("gcv_quintic_fit_313", |b| {
        b.iter(|| GcvSpline::opensim(black_box(&x), black_box(&y), 5))
    });
    let s = GcvSpline::opensim(&x, &y, 5).expect("fit");
    c.bench_function("gcv_quintic_eval_q_qd_qdd", |b| {
        b.iter(|| {
            let t = black_box(0.4321);
            (s.value(t), s.derivative(1, t), s.derivative(2, t))
        })
    });
    let (gt, gc) = grf_like();
    c.bench_function("grf_18_cubic_fits_1501", |b| {
        b.iter(|| opensim_external_load_functions(black_box(&gt), black_box(&gc)))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
