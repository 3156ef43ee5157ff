//! Times the stages of `talus id` on subject01 walk1 (profiling aid).
use std::time::Instant;
fn main() {
    let shared = std::env::var("TALUS_SHARED").unwrap_or_else(|_| "../shared".into());
    let case = std::path::Path::new(&shared).join("data/opensim/subject01_gait2354");
    for _ in 0..3 {
        let t0 = Instant::now();
        let lm = talus_osim::load_model(
            case.join("../reference/subject01_gait2354/subject01_simbody.osim"),
        )
        .unwrap();
        let t1 = Instant::now();
        let coords =
            talus_io::read_sto(case.join("../reference/subject01_gait2354/subject01_walk1_ik.mot"))
                .unwrap();
        let loads =
            talus_osim::setup::ExternalLoads::read(case.join("subject01_walk1_grf.xml")).unwrap();
        let data = talus_io::read_sto(case.join("subject01_walk1_grf.mot")).unwrap();
        let t2 = Instant::now();
        let forces = loads
            .to_loads(&data, "subject01_walk1_grf.xml", "subject01_walk1_grf.mot")
            .unwrap();
        std::hint::black_box(
            talus_tools::id::LoadFunctions::new(
                &lm.model,
                &forces,
                talus_signal::SplineFit::Interpolating,
            )
            .unwrap(),
        );
        let t3 = Instant::now();
        let settings = talus_tools::IdSettings {
            lowpass_cutoff_hz: 6.0,
            time_range: (0.0, 2.5),
            forces_to_exclude: vec!["Muscles".into()],
            ..Default::default()
        };
        let input = talus_tools::IdInput {
            coordinates: &coords,
            loads: &forces,
        };
        let out = talus_tools::id::run(&lm.model, &input, &settings).unwrap();
        let t4 = Instant::now();
        let ms = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1e3;
        println!(
            "model {:.1} ms, files {:.1} ms, GRF splines {:.1} ms, the ID tool (GRF splines again, coords, RNEA) {:.1} ms ({} frames)",
            ms(t0, t1),
            ms(t1, t2),
            ms(t2, t3),
            ms(t3, t4),
            out.time().len()
        );
    }
}
