//! The synthetic-truth benchmark of issue 11 on long trials (the short one is the test
//! `tests/kalman_benchmark.rs`, whose module doc describes the truth and every choice):
//! per-frame IK, per-frame IK + 6 Hz low-pass and finite differences, and the Kalman smoother
//! with its default settings, on
//! * the KUL foot model (`../shared`, through `TALUS_SHARED`), and
//! * a Rajagopal-type full-body model when `TALUS_RAJAGOPAL` names its `.osim` (Rajagopal et
//!   al. 2016, e.g. `Models/Rajagopal/Rajagopal2016.osim` of the public opensim-models
//!   repository; not in this repository), skipped with a message otherwise.
//!
//! Each: 10 s at 100 Hz (1000 frames), 5 seeds, 2 mm noise, 1 % outliers at 30 mm, per trial
//! 4 gaps of a single marker (any marker) and 3 of a whole segment (the marked bodies taken
//! in turn), lengths uniform in 0.1-0.5 s, placed independently (so they may overlap: two
//! segments of one leg unseen together is the hardest case). Prints, per model, the truth's
//! source for each coordinate, the markdown table of errors
//! and coverage, where the largest errors are, whether the requirements are met, and
//! the wall time of per-frame IK and of the smoother per 1000-frame trial (one thread; not
//! asserted anywhere).
//!
//! `cargo bench -p talus-tools --bench kalman_truth [-- --seconds S --seeds N]`.

#[path = "../tests/common/kalman_bench.rs"]
mod kalman_bench;

use std::time::Duration;

use kalman_bench::{
    Case, KUL, RAJAGOPAL_ENV, Subject, WALK, kul_subject, markdown, rajagopal_subject,
    requirements, run_case, walk, worst_q,
};

/// `--seconds S`, `--seeds N` and `--variation X` from the command line (defaults 10, 5 and
/// 1: X times the stride-to-stride variation of `StrideVariation::healthy`); other arguments
/// (cargo's `--bench`) are ignored.
fn options() -> (f64, usize, f64) {
    let args: Vec<String> = std::env::args().collect();
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .map(|v| v.parse::<f64>().expect("a number after the flag"))
    };
    (
        value("--seconds").unwrap_or(10.0),
        value("--seeds").map_or(5, |n| n as usize),
        value("--variation").unwrap_or(1.0),
    )
}

fn long_case(subject: &Subject, seconds: f64, seeds: usize, variation: f64) -> Case {
    let model = &subject.model;
    let mut bodies: Vec<String> = Vec::new();
    for m in model.markers() {
        let b = &model.body(m.body).name;
        if !bodies.contains(b) {
            bodies.push(b.clone());
        }
    }
    Case {
        duration_s: seconds,
        rate_hz: 100.0,
        seeds: (1..=seeds as u64).collect(),
        noise_m: 0.002,
        outlier_fraction: 0.01,
        outlier_m: 0.03,
        marker_gaps: (
            4,
            model.markers().iter().map(|m| m.name.clone()).collect(),
            (0.1, 0.5),
        ),
        segment_gaps: (3, bodies, (0.1, 0.5)),
        variation: Some({
            let h = talus_synth::StrideVariation::healthy(0);
            talus_synth::StrideVariation {
                period_sd: variation * h.period_sd,
                gain_sd: variation * h.gain_sd,
                offset_sd: variation * h.offset_sd,
                offset_sd_m: variation * h.offset_sd_m,
                seed: 0,
            }
        }),
    }
}

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

/// The truth's source per coordinate and its fit residual, as a markdown list.
fn truth_list(subject: &Subject) -> String {
    let c = &subject.cycle;
    let mut out = format!("Truth of {} (source; RMS fit residual):\n", subject.name);
    for (k, name) in c.names.iter().enumerate() {
        let unit = match subject.model.coordinates()[k].motion_type {
            talus_model::MotionType::Translational => (1e3, "mm"),
            _ => (180.0 / std::f64::consts::PI, "deg"),
        };
        out.push_str(&format!(
            "* {name}: {}; {:.2} {}\n",
            c.origins[k],
            unit.0 * c.fit_residuals[k],
            unit.1
        ));
    }
    out
}

fn report(subject: &Subject, seconds: f64, seeds: usize, variation: f64) {
    println!("{}", truth_list(subject));
    let case = long_case(subject, seconds, seeds, variation);
    let summary = run_case(subject, &case);
    let title = format!(
        "### {}: {seconds} s at 100 Hz, {seeds} seeds, 2 mm noise, 1 % outliers at 30 mm, per trial 4 single-marker and 3 whole-segment gaps of 0.1-0.5 s",
        subject.name
    );
    println!("{}", markdown(&title, &summary));
    println!("{}", worst_q(subject, &case, &summary));
    println!("Per seed (q, all regions: RMS / max, deg; the seed's segment gaps):");
    for (i, (t, seed)) in summary.trials.iter().zip(&case.seeds).enumerate() {
        let segments: Vec<String> = case
            .gaps(i, *seed)
            .iter()
            .filter(|g| matches!(g.target, talus_synth::GapTarget::Body(_)))
            .map(|g| match &g.target {
                talus_synth::GapTarget::Body(b) | talus_synth::GapTarget::Marker(b) => {
                    format!("{b} {:.2}-{:.2} s", g.start_s, g.start_s + g.length_s)
                }
            })
            .collect();
        let (f, k) = (t.errors[1][0][3], t.errors[2][0][3]);
        println!(
            "* seed {seed}: filtered per-frame IK {:.2} / {:.2}, smoother {:.2} / {:.2}; {}",
            f.rms(),
            f.max,
            k.rms(),
            k.max,
            segments.join(", ")
        );
    }
    let failures = requirements(&summary);
    if failures.is_empty() {
        println!("Requirements of issue 11: all met.");
    } else {
        println!("Requirements of issue 11 not met:");
        for f in &failures {
            println!("* {f}");
        }
    }
    let frames = summary.trials[0].frames;
    let times = |f: fn(&kalman_bench::TrialResult) -> Duration| {
        median(summary.trials.iter().map(f).collect())
    };
    let iterations = summary
        .trials
        .iter()
        .map(|t| t.smoother_iterations)
        .sum::<f64>()
        / summary.trials.len() as f64;
    println!(
        "\nWall time per {frames}-frame trial, median of {seeds}: per-frame IK {:.2} s, smoother {:.2} s ({iterations:.2} IEKF iterations per frame on average).\n",
        times(|t| t.frame_time).as_secs_f64(),
        times(|t| t.smoother_time).as_secs_f64()
    );
}

fn main() {
    let (seconds, seeds, variation) = options();
    let (Some(walk_path), Some(kul_path)) = (
        talus_testkit::shared_or_skip("kalman_truth bench", WALK),
        talus_testkit::shared_or_skip("kalman_truth bench", KUL),
    ) else {
        return;
    };
    let walk = walk(&walk_path);
    let kul = kul_subject(&kul_path, &walk);
    report(&kul, seconds, seeds, variation);
    match std::env::var_os(RAJAGOPAL_ENV) {
        Some(p) => report(
            &rajagopal_subject(p.as_ref(), &walk),
            seconds,
            seeds,
            variation,
        ),
        None => println!(
            "SKIP Rajagopal model: set {RAJAGOPAL_ENV} to a Rajagopal-type .osim (e.g. opensim-models' Models/Rajagopal/Rajagopal2016.osim)"
        ),
    }
}
