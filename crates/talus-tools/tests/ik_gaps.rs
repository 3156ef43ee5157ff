//! Per-frame IK in a whole-segment gap (`ik::hold`): a coordinate that the markers present do
//! not determine is held at its last determined value, and each run of such frames is one
//! warning naming the coordinate, the frames and their times.
//!
//! * subject01 walk1 on gait2354 (shared data), every calcaneus marker of the right foot
//!   missing for 0.5 s: the ankle and subtalar angles are held exactly at their value before
//!   the gap, so their error against IK of the complete trial is the joints' own motion since
//!   the gap began; the toes (no marker on gait2354's toes) are reported once for the whole
//!   trial; frames with no marker at all add no per-coordinate warning;
//! * the synthetic stance of talus-foot's 8-DOF foot (known truth), the toe markers missing
//!   for 0.5 s of push-off: the two MTP angles are held, the other foot joints keep following
//!   the truth.
//!
//! Before this rule per-frame IK carried an undetermined coordinate on at its last speed (the
//! warm start extrapolates the last two solutions and nothing corrects it); the tests print
//! what that extrapolation gives for comparison. Measured 2025-12-21 (largest error in the
//! gap, held / extrapolated): walk1 ankle 14.48 / 18.21 deg, subtalar 12.25 / 9.20 deg (the
//! extrapolated figures are what the per-frame IK of commit 08c0d2c writes for this gap);
//! synthetic stance MTP flexion 39.99 / 309.74 deg, MTP abduction 1.82 / 160.48 deg. Held, the
//! error is at most the joint's motion during the gap; extrapolated, it has no bound.

use talus_io::Trc;
use talus_model::Model;
use talus_synth::{StanceSettings, synthesise};
use talus_tools::ik::{IkInput, IkOutput, IkSettings, TaskSpec};
use talus_trial::{Markers, WarningCode};

fn ik(model: &Model, markers: &Markers) -> IkOutput {
    let input = IkInput {
        markers,
        coordinates: None,
    };
    let settings = IkSettings {
        tasks: TaskSpec::default(),
        ..IkSettings::default()
    };
    talus_tools::ik::run(model, &input, &settings).expect("ik")
}

fn coord(model: &Model, name: &str) -> usize {
    model.find_coordinate(name).expect(name).index()
}

/// The Unobservable warnings about `name`.
fn unobservable<'a>(out: &'a IkOutput, name: &str) -> Vec<&'a talus_trial::Warning> {
    out.diagnostics
        .with_code(WarningCode::Unobservable)
        .filter(|w| w.subject.as_deref() == Some(name))
        .collect()
}

/// Largest |a - b| in degrees over `frames` of coordinate `k`, and the same for the
/// extrapolation at the speed of frames `first - 2`, `first - 1` (what per-frame IK's warm
/// start did to a coordinate without information).
fn gap_errors(
    held: &IkOutput,
    reference: &dyn Fn(usize) -> f64,
    k: usize,
    frames: std::ops::Range<usize>,
) -> (f64, f64) {
    let f0 = frames.start - 1;
    let speed = held.q(f0)[k] - held.q(f0 - 1)[k];
    let mut hold = 0.0f64;
    let mut extrapolated = 0.0f64;
    for f in frames {
        hold = hold.max((held.q(f)[k] - reference(f)).abs());
        let e = held.q(f0)[k] + (f - f0) as f64 * speed;
        extrapolated = extrapolated.max((e - reference(f)).abs());
    }
    (hold.to_degrees(), extrapolated.to_degrees())
}

#[test]
fn calcaneus_gap_on_walk1_holds_ankle_and_subtalar() {
    let Some(mp) = talus_testkit::shared_or_skip(
        "ik_gaps",
        "data/opensim/reference/subject01_gait2354/subject01_simbody.osim",
    ) else {
        return;
    };
    let Some(tp) = talus_testkit::shared_or_skip(
        "ik_gaps",
        "data/opensim/subject01_gait2354/subject01_walk1.trc",
    ) else {
        return;
    };
    let model = talus_osim::load_model(&mp).expect("model").model;
    let mut trc: Trc = talus_io::read_trc(&tp).expect("trc");
    let nm = trc.nmarkers();
    // Frames 10-13: no marker at all (their own warning, no per-coordinate one).
    for f in 10..14 {
        for m in 0..nm {
            trc.positions[f * nm + m] = [f64::NAN; 3];
        }
    }
    let clean = ik(&model, &trc.to_markers("walk1.trc").expect("markers"));
    // Every marker of calcn_r, frames 60-89: 0.5 s at 60 Hz.
    let gap = 60..90;
    for name in [
        "R.Heel",
        "R.Midfoot.Sup",
        "R.Midfoot.Lat",
        "R.Toe.Lat",
        "R.Toe.Med",
        "R.Toe.Tip",
    ] {
        let m = trc.marker_names.iter().position(|n| n == name).expect(name);
        for f in gap.clone() {
            trc.positions[f * nm + m] = [f64::NAN; 3];
        }
    }
    let out = ik(&model, &trc.to_markers("walk1.trc").expect("markers"));
    assert_eq!(out.nframes(), trc.nframes());
    let t = |f: usize| trc.time[f];
    for name in ["ankle_angle_r", "subtalar_angle_r"] {
        let k = coord(&model, name);
        // Identical data before the gap: identical solutions.
        assert_eq!(out.q(59)[k], clean.q(59)[k], "{name}: same before the gap");
        for f in gap.clone() {
            assert_eq!(out.q(f)[k], out.q(59)[k], "{name}: held at frame {f}");
        }
        let (hold, extrapolated) = gap_errors(&out, &|f| clean.q(f)[k], k, gap.clone());
        let motion = gap
            .clone()
            .map(|f| (clean.q(f)[k] - clean.q(59)[k]).abs())
            .fold(0.0, f64::max)
            .to_degrees();
        eprintln!(
            "{name}: largest error in the gap {hold:.2} deg (held; the joint moves {motion:.2} deg in it); extrapolating at the last speed: {extrapolated:.2} deg"
        );
        // Held at the value before the gap: the error is the joint's motion since (1e-9 deg:
        // the same subtraction in another order).
        assert!((hold - motion).abs() < 1e-9, "{hold} vs {motion}");
        let w = unobservable(&out, name);
        assert_eq!(w.len(), 1, "{name}: one warning: {w:?}");
        let want = format!(
            "coordinate '{name}' is determined by no marker present in frames 60-89 (t = {:.3}-{:.3} s): held at its last value, {:.2} deg",
            t(60),
            t(89),
            out.q(59)[k].to_degrees()
        );
        assert_eq!(w[0].message, want);
        assert_eq!(w[0].count, 1, "raised once");
        // Solved again after the gap: within 0.5 degree of the complete trial's IK by 5 frames
        // (the warm start is the held pose; walking moves the ankle < 3 degree per frame).
        for f in 95..100 {
            let d = (out.q(f)[k] - clean.q(f)[k]).abs().to_degrees();
            assert!(
                d < 0.5,
                "{name} frame {f}: {d:.3} deg from the complete trial"
            );
        }
    }
    // The toes carry no marker on gait2354: one warning for the whole trial, in both runs.
    for run in [&clean, &out] {
        let w = unobservable(run, "mtp_angle_r");
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].message.contains("in any frame"), "{}", w[0].message);
        assert_eq!(w[0].count, 1);
        let k = coord(&model, "mtp_angle_r");
        assert!(
            (0..run.nframes()).all(|f| run.q(f)[k] == model.default_q()[k]),
            "mtp held at its default"
        );
    }
    // The frames without any marker: their own warning only.
    let coordinate_warnings: Vec<_> = clean
        .diagnostics
        .with_code(WarningCode::Unobservable)
        .map(|w| w.message.clone())
        .collect();
    assert_eq!(
        coordinate_warnings.len(),
        2,
        "only the two toes: {coordinate_warnings:?}"
    );
    assert!(
        clean
            .warning_lines()
            .iter()
            .any(|l| l.starts_with("frame 10 ") && l.contains("no marker present")),
        "{:?}",
        clean.warning_lines()
    );
}

#[test]
fn toe_gap_on_the_synthetic_stance_holds_the_mtp() {
    let model = talus_foot::build_foot(&talus_foot::FootOptions {
        sides: talus_foot::Sides::Right,
        ..talus_foot::FootOptions::default()
    })
    .expect("foot");
    // 1.2 s of stance at 100 Hz: the push-off's MTP dorsiflexion spread over 0.5 s.
    let settings = StanceSettings {
        stance_s: 1.2,
        ..StanceSettings::default()
    };
    let stance = synthesise(&model, &settings).expect("stance");
    let toes = model.find_body("toes_r").expect("toes");
    let mut positions = Vec::new();
    let gap = 60..110;
    let labels = stance.markers.labels().to_vec();
    let on_toes: Vec<bool> = labels
        .iter()
        .map(|n| {
            model
                .markers()
                .iter()
                .any(|m| &m.name == n && m.body == toes)
        })
        .collect();
    assert!(on_toes.iter().filter(|&&b| b).count() >= 2, "toe markers");
    for f in 0..stance.markers.nframes() {
        for (m, &toe) in on_toes.iter().enumerate() {
            positions.push(if toe && gap.contains(&f) {
                [f64::NAN; 3]
            } else {
                stance
                    .markers
                    .position(f, m)
                    .expect("synthetic markers are complete")
            });
        }
    }
    let markers = Markers::new(labels, stance.markers.time().to_vec(), positions).expect("markers");
    let out = ik(&model, &markers);
    let truth = |f: usize, k: usize| stance.truth.q(f)[k];
    for name in ["metatarsophalangeal_pfdf_r", "metatarsophalangeal_abad_r"] {
        let k = coord(&model, name);
        for f in gap.clone() {
            assert_eq!(out.q(f)[k], out.q(59)[k], "{name}: held at frame {f}");
        }
        let (hold, extrapolated) = gap_errors(&out, &|f| truth(f, k), k, gap.clone());
        let motion = gap
            .clone()
            .map(|f| (truth(f, k) - truth(59, k)).abs())
            .fold(0.0, f64::max)
            .to_degrees();
        let before = (out.q(59)[k] - truth(59, k)).abs().to_degrees();
        eprintln!(
            "{name}: largest error in the gap {hold:.2} deg (held; truth moves {motion:.2} deg, error before the gap {before:.2} deg); extrapolating at the last speed: {extrapolated:.2} deg"
        );
        assert!(
            hold <= motion + before + 1e-9,
            "bounded by the motion in the gap"
        );
        assert_eq!(unobservable(&out, name).len(), 1, "one warning");
    }
    // The other foot joints are still determined (calcaneus, midfoot and forefoot markers
    // present) and follow the truth about as well as IK of the complete trial does.
    let complete = ik(&model, &stance.markers);
    for name in [
        "ankle_pfdf_r",
        "subtalar_inev_r",
        "chopart_obl_r",
        "chopart_antpos_r",
        "tarsometatarsal_1r_r",
        "tarsometatarsal_5r_r",
    ] {
        let k = coord(&model, name);
        assert!(unobservable(&out, name).is_empty(), "{name} not held");
        let rms = |o: &IkOutput| {
            (gap.clone()
                .map(|f| (o.q(f)[k] - truth(f, k)).powi(2))
                .sum::<f64>()
                / gap.len() as f64)
                .sqrt()
                .to_degrees()
        };
        let (with_gap, without) = (rms(&out), rms(&complete));
        eprintln!(
            "{name}: RMS error in the gap {with_gap:.2} deg (complete trial {without:.2} deg)"
        );
        // The toe markers also carry a little information on the proximal joints (the toes
        // hang on the forefoot); losing them may cost these coordinates some accuracy, not
        // more than 0.2 degree RMS (a tenth of the 1 to 2 degree the 1 mm marker noise
        // leaves).
        assert!(
            with_gap <= without + 0.2,
            "{name}: {with_gap:.2} deg in the gap, {without:.2} deg without it"
        );
    }
}
