//! `talus scale` end to end in one process, as OpenSim's ScaleTool is timed in
//! tools/bench_opensim_scale.py (construct from the setup, then run): read the Tutorial 5
//! setup, the generic model, the marker set and the static trial, scale, place the markers
//! (OpenSim's LBFGS static pose) and write all five outputs (synced) into a temporary folder.
//! Needs the shared data (TALUS_SHARED).

use criterion::{Criterion, criterion_group, criterion_main};
use talus_cli::scale_cmd::{ScaleFlags, execute};

fn bench(c: &mut Criterion) {
    let shared = std::env::var("TALUS_SHARED")
        .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared").into());
    let case = std::path::Path::new(&shared).join("data/opensim/subject01_gait2354");
    let out_dir = std::env::temp_dir().join(format!("talus_scale_bench_{}", std::process::id()));
    let mut g = c.benchmark_group("scale_tool");
    g.sample_size(30);
    for (name, setup) in [
        ("tutorial5", case.join("gait2354_Setup_Scale.xml")),
        (
            "std_scale",
            case.join("std_scale/subject01_Setup_Scale.xml"),
        ),
    ] {
        if !setup.exists() {
            eprintln!("SKIP scale_tool bench: {} not found", setup.display());
            return;
        }
        let flags = ScaleFlags {
            setup,
            out_model: None,
            out_dir: Some(out_dir.clone()),
            uniform_foot: false,
            converged: false,
        };
        g.bench_function(name, |b| b.iter(|| execute(&flags, true).expect("scale")));
    }
    g.finish();
    let _ = std::fs::remove_dir_all(&out_dir);
}

criterion_group!(benches, bench);
criterion_main!(benches);
