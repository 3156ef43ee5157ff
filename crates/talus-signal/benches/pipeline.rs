//! Micro benchmark: the InverseDynamicsTool coordinate pipeline on walk1-sized data
//! (151 rows at 60 Hz with times rounded to 1 ms, 23 columns, 6 Hz cutoff), and its parts.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use talus_signal::{GcvSpline, IdCoordinateOptions, opensim_id_coordinate_pipeline};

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

fn bench(c: &mut Criterion) {
    let (time, cols) = walk1_like();
    let opts = IdCoordinateOptions {
        lowpass_cutoff_hz: 6.0,
        time_range: (0.0, 2.5),
        in_degrees: true,
        rotational: vec![true; 23],
    };
    c.bench_function("id_coordinate_pipeline_walk1_size", |b| {
        b.iter(|| opensim_id_coordinate_pipeline(black_box(&time), black_box(&cols), &opts))
    });
    let unfiltered = IdCoordinateOptions {
        lowpass_cutoff_hz: -1.0,
        ..opts.clone()
    };
    c.bench_function("id_coordinate_pipeline_walk1_size_unfiltered", |b| {
        b.iter(|| opensim_id_coordinate_pipeline(black_box(&time), black_box(&cols), &unfiltered))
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
}

criterion_group!(benches, bench);
criterion_main!(benches);
