//! SPM t tests and their inference on the sizes of a study (issue "Studies"): 10 curves of
//! 101 nodes (one-sample, the paired test's work) and 2 x 10 (two-sample).

use criterion::{Criterion, criterion_group, criterion_main};
use talus_stats::spm;

fn curves(seed: u64, j: usize, q: usize) -> Vec<Vec<f64>> {
    let mut rng = talus_synth::Rng::new(seed);
    // A smooth-ish field: a moving average of 9 normals.
    (0..j)
        .map(|_| {
            let noise: Vec<f64> = (0..q + 8).map(|_| rng.normal()).collect();
            (0..q)
                .map(|n| noise[n..n + 9].iter().sum::<f64>() / 3.0)
                .collect()
        })
        .collect()
}

fn benches(c: &mut Criterion) {
    let (a, b) = (curves(1, 10, 101), curves(2, 10, 101));
    let mut g = c.benchmark_group("spm");
    g.bench_function("ttest_10x101_inference", |bench| {
        bench.iter(|| spm::ttest(&a, None).expect("t").inference(0.05, true))
    });
    g.bench_function("ttest2_10+10x101_inference", |bench| {
        bench.iter(|| spm::ttest2(&a, &b).expect("t").inference(0.05, true))
    });
    g.finish();
}

criterion_group!(spm_benches, benches);
criterion_main!(spm_benches);
