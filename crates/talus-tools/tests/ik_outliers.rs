//! Per-frame IK's robust rule (talus-tools `ik::frame` module doc) against a known truth, on
//! two models and motions it was not tuned on:
//!
//! * gait2354 (OpenSim's scaled subject01 model, every model marker, weight 1) along OpenSim's
//!   own IK solution of walk1 (151 frames, 60 Hz) as the true motion, markers by forward
//!   kinematics plus 2 mm Gaussian noise (talus-synth's marker generator);
//! * talus-foot's 8-DOF right foot along talus-synth's synthetic stance (61 frames, 100 Hz),
//!   1.5 mm noise, another seed.
//!
//! Corruption (seeded): every 6th frame one random marker is moved 0.3, 1 or 5 m (in turn) in
//! a random direction; two markers far apart are swapped for 6 frames (gait: R.Shank.Front
//! with L.Shank.Front, a left-right labelling error; foot: the heel marker RCCD with the
//! hallux marker RHAL) and two neighbours for 6 others (R.Toe.Lat with R.Toe.Med, 7 cm apart;
//! RHMT1 with RHMT5, 10 cm apart). Errors are over the rotational coordinates, against the
//! truth, in degrees.
//!
//! Figures (the test prints them): RMS / largest error (degrees), and the frames with an
//! error above 5 degrees.
//!
//! | trial | corrupted samples | clean | plain IK, corrupted | robust IK, corrupted | rejected |
//! |---|---|---|---|---|---|
//! | gait2354 walk1, 151 frames, 39 markers | 49 | 0.499 / 2.59, 0 | 5383 / 16603, 138 | 0.501 / 2.59, 0 | 49, all corrupted |
//! | 8-DOF foot stance, 61 frames, 25 markers | 34 | 1.61 / 7.93, 7 | 73.6 / 382, 40 | 1.67 / 7.93, 8 | 34, all corrupted |
//!
//! Plain IK diverges: a 5 m sample bends the frame, the next frames start from the bent pose
//! and on gait2354 never come back (138 of 151 frames off by more than 5 degrees). The robust
//! rule rejects every corrupted sample and nothing else (both markers of each swap), and its
//! error is that of the clean trial (1.004 and 1.035 times).
//!
//! Checks: on the clean trials the rule changes nothing (bit for bit, no rejection); on the
//! corrupted ones it rejects only corrupted samples, its RMS error is at least 10 times
//! smaller than plain IK's and within 1.1 times the clean trial's, its largest error at most
//! twice the clean trial's, and every coordinate is finite and within one turn. On a small
//! model, an outlier the pose cannot do without (the only marker of a segment) and one beyond
//! `max_rejections` are kept and reported, and the frames after them are not derailed.

use std::f64::consts::PI;

use talus_foot::{Dof, FootOptions, Sides};
use talus_model::{Model, MotionType};
use talus_synth::{Rng, StanceSettings, markers_from_trajectory, model_trajectory};
use talus_tools::coordinates_from_table;
use talus_tools::ik::{FrameSettings, IkInput, IkOutput, IkSettings, OutlierRule};
use talus_trial::{Markers, WarningCode};

/// A model, the true q per frame, and its clean (noisy) markers.
struct Case {
    name: &'static str,
    model: Model,
    truth: Vec<Vec<f64>>,
    markers: Markers,
    /// Two markers far apart swapped for 6 frames, and two neighbours swapped for 6 others.
    swaps: [(&'static str, &'static str); 2],
}

/// What was done to the markers: (frame, marker) of every corrupted sample.
struct Corruption {
    markers: Markers,
    samples: Vec<(usize, usize)>,
}

fn corrupt(m: &Markers, swaps: [(&str, &str); 2], seed: u64) -> Corruption {
    let mut rng = Rng::new(seed);
    let nm = m.nmarkers();
    let nf = m.nframes();
    let mut pos = m.positions().to_vec();
    let mut samples = Vec::new();
    let magnitudes = [0.3, 1.0, 5.0];
    for (k, f) in (3..nf).step_by(6).enumerate() {
        let i = (rng.uniform() * nm as f64) as usize % nm;
        let d = [rng.normal(), rng.normal(), rng.normal()];
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let mag = magnitudes[k % 3];
        for a in 0..3 {
            pos[f * nm + i][a] += mag * d[a] / n;
        }
        samples.push((f, i));
    }
    for (swap, start) in swaps.iter().zip([nf / 2 + 1, nf / 4 + 1]) {
        let a = m.labels().iter().position(|l| l == swap.0).expect("swap a");
        let b = m.labels().iter().position(|l| l == swap.1).expect("swap b");
        for f in start..start + 6 {
            pos.swap(f * nm + a, f * nm + b);
            samples.push((f, a));
            samples.push((f, b));
        }
    }
    Corruption {
        markers: Markers::new(m.labels().to_vec(), m.time().to_vec(), pos).expect("markers"),
        samples,
    }
}

fn ik(model: &Model, m: &Markers, outliers: OutlierRule) -> IkOutput {
    let settings = IkSettings {
        frame: FrameSettings {
            outliers,
            ..FrameSettings::default()
        },
        ..IkSettings::default()
    };
    talus_tools::ik::run(
        model,
        &IkInput {
            markers: m,
            coordinates: None,
        },
        &settings,
    )
    .expect("ik")
}

/// RMS and largest error of the rotational coordinates (degrees), and the frames with an
/// error above 5 degrees.
struct Figures {
    rms: f64,
    max: f64,
    frames_over_5: usize,
}

fn figures(model: &Model, out: &IkOutput, truth: &[Vec<f64>]) -> Figures {
    let (mut s, mut n, mut max, mut over) = (0.0, 0usize, 0.0f64, 0);
    for (f, t) in truth.iter().enumerate() {
        let mut frame_max = 0.0f64;
        for (k, c) in model.coordinates().iter().enumerate() {
            if c.motion_type == MotionType::Rotational {
                let e = (out.q(f)[k] - t[k]).to_degrees();
                s += e * e;
                n += 1;
                frame_max = frame_max.max(e.abs());
            }
        }
        max = max.max(frame_max);
        over += usize::from(frame_max > 5.0);
    }
    Figures {
        rms: (s / n as f64).sqrt(),
        max,
        frames_over_5: over,
    }
}

/// Every coordinate finite, rotations within one turn (the truths stay within 1 rad).
fn sane(model: &Model, out: &IkOutput) -> bool {
    (0..out.nframes()).all(|f| {
        out.q(f).iter().zip(model.coordinates()).all(|(v, c)| {
            v.is_finite() && (c.motion_type != MotionType::Rotational || v.abs() < 2.0 * PI)
        })
    })
}

fn check(case: &Case, seed: u64) {
    let (model, truth) = (&case.model, &case.truth);
    // Clean: the rule changes nothing.
    let clean_robust = ik(model, &case.markers, OutlierRule::default());
    let clean_plain = ik(model, &case.markers, OutlierRule::off());
    assert_eq!(
        clean_robust.trajectory, clean_plain.trajectory,
        "{}: clean data, same poses bit for bit",
        case.name
    );
    assert!(
        clean_robust
            .per_frame
            .iter()
            .all(|d| d.rejections.is_empty()),
        "{}: nothing rejected on clean data",
        case.name
    );
    let clean = figures(model, &clean_robust, truth);

    let bad = corrupt(&case.markers, case.swaps, seed);
    let robust = ik(model, &bad.markers, OutlierRule::default());
    let plain = ik(model, &bad.markers, OutlierRule::off());
    let r = figures(model, &robust, truth);
    let p = figures(model, &plain, truth);
    let rejected: Vec<(usize, usize)> = robust
        .per_frame
        .iter()
        .enumerate()
        .flat_map(|(f, d)| d.rejections.iter().map(move |x| (f, x.marker)))
        .collect();
    let names = robust.marker_names.clone();
    let injected: Vec<(usize, usize)> = bad
        .samples
        .iter()
        .filter_map(|&(f, i)| {
            let label = &bad.markers.labels()[i];
            names.iter().position(|n| n == label).map(|t| (f, t))
        })
        .collect();
    let hits = rejected.iter().filter(|x| injected.contains(x)).count();
    let kept = robust
        .diagnostics
        .with_code(WarningCode::OutlierKept)
        .map(|w| w.count)
        .sum::<usize>();
    eprintln!(
        "{}: {} frames, {} markers, {} corrupted samples; rejected {} ({} of them corrupted), outliers kept {kept}",
        case.name,
        truth.len(),
        names.len(),
        injected.len(),
        rejected.len(),
        hits
    );
    eprintln!(
        "{}: rotations RMS / max error (deg), frames > 5 deg: clean {:.3} / {:.3}, {}; plain {:.3} / {:.2}, {}; robust {:.3} / {:.3}, {}",
        case.name,
        clean.rms,
        clean.max,
        clean.frames_over_5,
        p.rms,
        p.max,
        p.frames_over_5,
        r.rms,
        r.max,
        r.frames_over_5
    );
    assert!(sane(model, &robust), "{}: robust poses sane", case.name);
    assert_eq!(
        hits,
        rejected.len(),
        "{}: only corrupted samples rejected",
        case.name
    );
    // At least 10 times better than plain IK (measured: 10,744 and 44 times): plain is bent
    // by degrees at every corrupted frame and after it; the robust rule leaves one marker
    // fewer there.
    assert!(
        r.rms * 10.0 < p.rms,
        "{}: robust {:.3} deg vs plain {:.3} deg",
        case.name,
        r.rms,
        p.rms
    );
    // Within 1.1 times the clean trial's error (measured 1.004 and 1.035): one frame in six
    // is solved without one or two of its 25 to 39 markers, a little less precisely.
    assert!(
        r.rms < 1.1 * clean.rms,
        "{}: robust {:.3} deg vs clean {:.3} deg",
        case.name,
        r.rms,
        clean.rms
    );
    // Never diverges: its worst frame at most twice the clean trial's worst (measured: equal;
    // the clean worst is the noise floor of per-frame IK on the model, 2.6 and 7.9 degrees).
    assert!(
        r.max <= 2.0 * clean.max,
        "{}: robust worst {:.3} deg vs clean {:.3} deg",
        case.name,
        r.max,
        clean.max
    );
}

#[test]
fn robust_rule_on_gait2354_walk_with_outliers_and_swaps() {
    let (Some(mp), Some(rp)) = (
        talus_testkit::shared_or_skip(
            "ik_outliers",
            "data/opensim/reference/subject01_gait2354/subject01_simbody.osim",
        ),
        talus_testkit::shared_or_skip(
            "ik_outliers",
            "data/opensim/reference/subject01_gait2354/subject01_walk1_ik_tight.mot",
        ),
    ) else {
        return;
    };
    let model = talus_osim::load_model(&mp).expect("model").model;
    let reference = coordinates_from_table(&model, &talus_io::read_sto(&rp).expect("mot"))
        .expect("the reference matches the model");
    let along =
        model_trajectory(&model, reference.time.clone(), reference.q.concat()).expect("trajectory");
    let mut rng = Rng::new(0x005E_ED0F_6A17);
    let markers = markers_from_trajectory(&model, &along, 0.002, &mut rng).expect("markers");
    let case = Case {
        name: "gait2354 walk1",
        model,
        truth: reference.q,
        markers,
        swaps: [
            ("R.Shank.Front", "L.Shank.Front"),
            ("R.Toe.Lat", "R.Toe.Med"),
        ],
    };
    check(&case, 0x000B_AD5A_4D1E);
}

#[test]
fn robust_rule_on_the_synthetic_foot_stance_with_outliers_and_swaps() {
    let model = talus_foot::build_foot(&FootOptions {
        sides: Sides::Right,
        ..FootOptions::with_dof(Dof::Eight)
    })
    .expect("foot");
    let stance = talus_synth::synthesise(
        &model,
        &StanceSettings {
            marker_noise_m: 0.0015,
            seed: 77_001,
            ..StanceSettings::default()
        },
    )
    .expect("stance");
    let truth = (0..stance.truth.nframes())
        .map(|f| stance.truth.q(f).to_vec())
        .collect();
    let case = Case {
        name: "8-DOF foot stance",
        model,
        truth,
        markers: stance.markers,
        swaps: [("RCCD", "RHAL"), ("RHMT1", "RHMT5")],
    };
    check(&case, 0xF007_0071);
}

/// A cart on a slider along x (markers C1 to C8) carrying an arm on a pin about z (marker P
/// alone): no marker of the cart can observe the arm, only P can.
fn cart_and_arm() -> Model {
    use talus_model::{CoordinateSpec, JointSpec, JointType, Mat3, ModelBuilder, Transform, Vec3};
    let mut mb = ModelBuilder::new("cart_and_arm");
    let inertia = Mat3::from_diagonal(&Vec3::new(0.01, 0.01, 0.01));
    mb.add_body("cart", 2.0, Vec3::zeros(), inertia);
    mb.add_body("arm", 0.5, Vec3::new(0.0, -0.2, 0.0), inertia);
    for (j, ty, p, c, coord, motion) in [
        (
            "slide",
            JointType::Slider,
            "ground",
            "cart",
            "x",
            MotionType::Translational,
        ),
        (
            "hinge",
            JointType::Pin,
            "cart",
            "arm",
            "a",
            MotionType::Rotational,
        ),
    ] {
        mb.add_joint(
            JointSpec::standard(
                j,
                ty,
                p,
                Transform::identity(),
                c,
                Transform::identity(),
                vec![CoordinateSpec::new(coord, motion)],
            )
            .expect("joint"),
        );
    }
    for k in 0..8 {
        let angle = k as f64 * std::f64::consts::FRAC_PI_4;
        mb.add_marker(
            format!("C{}", k + 1),
            "cart",
            Vec3::new(0.1 * angle.cos(), 0.1 * angle.sin(), 0.05),
            false,
        );
    }
    mb.add_marker("P", "arm", Vec3::new(0.0, -0.4, 0.0), false);
    mb.build().expect("model")
}

#[test]
fn outliers_that_cannot_be_dropped_are_kept_and_reported() {
    let model = cart_and_arm();
    let nf = 12;
    let time: Vec<f64> = (0..nf).map(|f| f as f64 * 0.01).collect();
    let q: Vec<f64> = (0..nf)
        .flat_map(|f| [0.3 + 0.01 * f as f64, 0.2 + 0.02 * f as f64])
        .collect();
    let truth = model_trajectory(&model, time, q.clone()).expect("truth");
    let mut rng = Rng::new(5);
    let clean = markers_from_trajectory(&model, &truth, 0.0, &mut rng).expect("markers");
    let nm = clean.nmarkers();
    let mut pos = clean.positions().to_vec();
    // Frame 5: P 0.5 m off (the arm has no other marker). Frame 8: C1 and C2 0.5 m off.
    let p = nm - 1;
    pos[5 * nm + p][1] += 0.5;
    pos[8 * nm][2] += 0.5;
    pos[8 * nm + 1][2] -= 0.5;
    let bad = Markers::new(clean.labels().to_vec(), clean.time().to_vec(), pos).expect("markers");

    let out = ik(&model, &bad, OutlierRule::default());
    // P is kept: without it the arm's angle is unobserved.
    assert!(out.per_frame[5].rejections.is_empty(), "P not dropped");
    let kept: Vec<_> = out
        .diagnostics
        .with_code(WarningCode::OutlierKept)
        .collect();
    assert_eq!(kept.len(), 1, "{kept:?}");
    assert_eq!(
        (kept[0].subject.as_deref(), kept[0].frames.as_slice()),
        (Some("P"), &[5][..])
    );
    assert!(
        kept[0].message.contains("under-determined"),
        "{}",
        kept[0].message
    );
    // Both cart outliers dropped (six cart markers still place the cart); the cart's x is
    // exact (no noise: to the solver's step tolerance, 1e-6).
    let dropped: Vec<usize> = out.per_frame[8]
        .rejections
        .iter()
        .map(|r| r.marker)
        .collect();
    assert_eq!(dropped.len(), 2, "{dropped:?}");
    assert!(dropped.contains(&0) && dropped.contains(&1), "{dropped:?}");
    assert!((out.q(8)[0] - q[8 * 2]).abs() < 1e-6, "x: {}", out.q(8)[0]);
    // The frames after the kept outlier are solved as before it (its residual is not taken as
    // P's usual misfit): the arm's angle at frame 6 is exact (to the step tolerance).
    assert!(
        (out.q(6)[1] - q[6 * 2 + 1]).abs() < 1e-6,
        "frame 6: {}",
        out.q(6)[1]
    );

    // At most one rejection per frame: C1 or C2 is kept, and the warning says why.
    let one = ik(
        &model,
        &bad,
        OutlierRule {
            max_rejections: 1,
            ..OutlierRule::default()
        },
    );
    assert_eq!(one.per_frame[8].rejections.len(), 1);
    let kept: Vec<_> = one
        .diagnostics
        .with_code(WarningCode::OutlierKept)
        .filter(|w| w.frames == [8])
        .collect();
    assert_eq!(kept.len(), 1, "{kept:?}");
    assert!(
        kept[0].message.contains("max_rejections"),
        "{}",
        kept[0].message
    );

    // A rule that cannot be: refused, naming the setting.
    let settings = IkSettings {
        frame: FrameSettings {
            outliers: OutlierRule {
                jump_m: 0.0,
                ..OutlierRule::default()
            },
            ..FrameSettings::default()
        },
        ..IkSettings::default()
    };
    let e = talus_tools::ik::run(
        &model,
        &IkInput {
            markers: &bad,
            coordinates: None,
        },
        &settings,
    )
    .expect_err("jump 0");
    assert_eq!(
        e,
        talus_tools::ToolError::NotPositive {
            setting: "frame.outliers.jump_m",
            value: 0.0
        }
    );
}
