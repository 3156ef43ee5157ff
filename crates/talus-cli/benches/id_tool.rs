//! `talus id` end to end on subject01 walk1 (model load, files, filtering, splines, RNEA),
//! without writing the output. Needs the shared data (TALUS_SHARED).

use criterion::{Criterion, criterion_group, criterion_main};
use talus_cli::id_cmd::{IdFlags, compute, job_from};

fn bench(c: &mut Criterion) {
    let shared = std::env::var("TALUS_SHARED")
        .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared").into());
    let setup = std::path::Path::new(&shared)
        .join("data/opensim/subject01_gait2354/subject01_Setup_InverseDynamics.xml");
    if !setup.exists() {
        eprintln!("SKIP id_tool bench: {} not found", setup.display());
        return;
    }
    let flags = IdFlags {
        setup: Some(setup),
        out: Some("unused.sto".into()),
        ..Default::default()
    };
    let job = job_from(&flags).expect("setup");
    let mut g = c.benchmark_group("id_tool");
    g.sample_size(20);
    g.bench_function("walk1_with_grf", |b| b.iter(|| compute(&job).expect("id")));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
