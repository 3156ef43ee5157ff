//! The thesis' claim for its IMD weights (3.4.1): on foot markers with skin-motion artefact,
//! inter-marker-distance weights give better foot joint angles than equal weights. Checked on
//! the KU Leuven foot model (shared data: `data/kul_foot/DetailedFootModel_MTparam.osim`)
//! with all its 90 markers, by per-frame IK and by the Kalman smoother, against a synthetic
//! trial with a known truth.
//!
//! The trial (1 s of stance at 100 Hz): the right foot's eight coordinates follow talus-synth's
//! `FOOT_CURVES` (natural cubic splines through their knots, stance 0 to 100 %), the pelvis
//! moves forward at 1.2 m/s, the right hip extends from 20 to -10 degree and the knee flexes
//! by up to 15 degree; everything else stays at its default. Markers by forward kinematics
//! (talus-synth `markers_from_trajectory`) with 1 mm Gaussian noise per coordinate; then
//! skin-motion artefact on one marker of each right foot segment: a displacement in the
//! segment's frame along a fixed direction, proportional to the segment's proximal joint angle
//! (normalised to [-1, 1] over the trial, so it moves with the joint as skin does), amplitude
//! 12 mm (calcaneus, RCCD), 8 mm (midfoot, RNA), 10 mm (forefoot, RBMT5) and 6 mm (toes,
//! RTOE5). Two noise seeds and two sets of artefact directions: the claim must hold on each.
//!
//! Compared: the RMS error (degree, over frames and the eight right-foot coordinates) with
//! every marker at weight 1, and with `--weights auto` (IMD weights on the foot segments, the
//! other markers at 1).
//!
//! Measured (2026-12-21, with the smoother that estimates its noise; `cargo test --release
//! -p talus-tools --test ik_imd_kul -- --nocapture` prints them):
//!
//! | case | per-frame IK, equal / IMD | Kalman smoother, equal / IMD |
//! |---|---|---|
//! | seed 20251221, artefact | 1.386 / 1.260 deg (-9 %) | 0.312 / 0.380 deg (+22 %) |
//! | seed 7, artefact | 1.684 / 1.131 deg (-33 %) | 0.442 / 0.369 deg (-17 %) |
//! | seed 20251221, noise only | 1.029 / 1.119 deg (+9 %) | 0.235 / 0.255 deg (+9 %) |
//! | seed 7, noise only | 0.987 / 1.101 deg (+12 %) | 0.258 / 0.288 deg (+12 %) |
//!
//! With the smoother of the thesis (fixed noise, before 2026-12-21) the IMD weights also
//! helped it (0.996 -> 0.752 and 1.422 -> 0.574 deg). The smoother now estimates each marker's
//! noise from its own residuals (`ik::noise`), which finds the moving markers by itself: with
//! equal weights it is 4 and 2.6 times better than per-frame IK with IMD weights, and IMD
//! weights on top of it help on one artefact set and cost on the other; that comparison is
//! printed, not asserted.
//!
//! The claim holds where there is skin motion: the IMD weights find the moving markers
//! (weight 0.25) unless the motion is across the lines to the segment's other markers (RTOE5
//! moved along the toes' y axis changes its distances by ~1 mm and is not found). Without
//! artefact they cost accuracy: every marker's IMD is then the noise floor (5 to 6 mm, the
//! 95 % spread of a distance with 1.4 mm noise), and the green line of fig. 3.12 stretches the
//! segment's tenths of a millimetre between average and maximum over the whole range from
//! 1.125 down to 0.25, so each segment's noisiest marker is down-weighted by 4.5 for nothing.
//! The control is printed, not asserted: it is a property of the thesis' weighting, documented
//! in `ik::weights`.

use talus_dynamics::Workspace;
use talus_model::{CubicSpline, Function, Model, SplineKind, Vec3};
use talus_synth::{FOOT_CURVES, Rng, markers_from_trajectory, model_trajectory};
use talus_tools::ik::{IkInput, IkMethod, IkOutput, IkSettings, ImdWeightSettings, MarkerWeights};
use talus_trial::{Markers, Trajectory};

const RATE: f64 = 100.0;
const FRAMES: usize = 101;

/// (marker, proximal joint coordinate, amplitude m).
const ARTEFACTS: [(&str, &str, f64); 4] = [
    ("RCCD", "subtalar_inev_r", 0.012),
    ("RNA", "chopart_obl_r", 0.008),
    ("RBMT5", "tarsometatarsal_1r_r", 0.010),
    ("RTOE5", "metatarsophalangeal_pfdf_r", 0.006),
];

fn coord(model: &Model, name: &str) -> usize {
    model.find_coordinate(name).expect(name).index()
}

/// The truth (module doc).
fn truth(model: &Model) -> Trajectory {
    let nq = model.nq();
    let time: Vec<f64> = (0..FRAMES).map(|f| f as f64 / RATE).collect();
    let mut q = Vec::with_capacity(FRAMES * nq);
    let curves: Vec<(usize, Function)> = FOOT_CURVES
        .iter()
        .map(|c| {
            let (x, y): (Vec<f64>, Vec<f64>) =
                c.knots.iter().map(|(s, d)| (*s, d.to_radians())).unzip();
            (
                coord(model, c.coordinate),
                Function::Spline(CubicSpline::new(SplineKind::Natural, x, y).expect("spline")),
            )
        })
        .collect();
    let (tx, ty) = (coord(model, "pelvis_tx"), coord(model, "pelvis_ty"));
    let (hip, knee) = (coord(model, "hip_flexion_r"), coord(model, "knee_angle_r"));
    for &t in &time {
        let s = t / time[FRAMES - 1];
        let mut qf = model.default_q();
        qf[tx] = 1.2 * t;
        qf[ty] = 0.95;
        qf[hip] = (20.0 - 30.0 * s).to_radians();
        qf[knee] = (-5.0 - 10.0 * (std::f64::consts::PI * s).sin()).to_radians();
        for (k, c) in &curves {
            qf[*k] = c.value(100.0 * s);
        }
        q.extend_from_slice(&qf);
    }
    model_trajectory(model, time, q).expect("trajectory")
}

/// The markers of `truth` with 1 mm noise (seed `seed`) and the artefacts of [`ARTEFACTS`]
/// along the directions `dirs` (segment frame, normalised here; `None`: no artefact).
fn trial(model: &Model, truth: &Trajectory, seed: u64, dirs: Option<[[f64; 3]; 4]>) -> Markers {
    let mut rng = Rng::new(seed);
    let clean = markers_from_trajectory(model, truth, 0.001, &mut rng).expect("markers");
    let nm = clean.nmarkers();
    let mut positions: Vec<[f64; 3]> = (0..FRAMES)
        .flat_map(|f| (0..nm).map(move |m| (f, m)))
        .map(|(f, m)| clean.position(f, m).expect("complete"))
        .collect();
    let mut ws = Workspace::new(model);
    for ((name, joint, amp), dir) in ARTEFACTS.iter().zip(dirs.iter().flatten()) {
        let mi = clean.labels().iter().position(|l| l == name).expect(name);
        let marker = &model.markers()[model.find_marker(name).expect(name).index()];
        let k = coord(model, joint);
        let values: Vec<f64> = (0..FRAMES).map(|f| truth.q(f)[k]).collect();
        let mean = values.iter().sum::<f64>() / FRAMES as f64;
        let span = values.iter().map(|v| (v - mean).abs()).fold(0.0, f64::max);
        let d = Vec3::from(*dir).normalize();
        for f in 0..FRAMES {
            ws.update_positions(model, truth.q(f));
            let a = d * (amp * (values[f] - mean) / span);
            let moved = ws.point_position(marker.body, &(marker.location + a))
                - ws.point_position(marker.body, &marker.location);
            let p = &mut positions[f * nm + mi];
            for c in 0..3 {
                p[c] += moved[c];
            }
        }
    }
    Markers::new(clean.labels().to_vec(), clean.time().to_vec(), positions).expect("markers")
}

/// RMS error (degree) of the right foot's coordinates.
fn foot_rms(model: &Model, out: &IkOutput, truth: &Trajectory) -> f64 {
    let ks: Vec<usize> = FOOT_CURVES
        .iter()
        .map(|c| coord(model, c.coordinate))
        .collect();
    let mut sum = 0.0;
    for f in 0..FRAMES {
        for &k in &ks {
            sum += (out.q(f)[k] - truth.q(f)[k]).powi(2);
        }
    }
    (sum / (FRAMES * ks.len()) as f64).sqrt().to_degrees()
}

fn ik(model: &Model, markers: &Markers, method: IkMethod, imd: bool) -> IkOutput {
    let input = IkInput {
        markers,
        coordinates: None,
    };
    let settings = IkSettings {
        method,
        weights: if imd {
            MarkerWeights::Imd(ImdWeightSettings::default())
        } else {
            MarkerWeights::Tasks
        },
        ..IkSettings::default()
    };
    talus_tools::ik::run(model, &input, &settings).expect("ik")
}

/// Per-frame IK and the smoother on `markers` with equal and with IMD weights: per method the
/// right-foot RMS errors (degree) `(equal, imd)`, printed with the markers IMD weighted low.
fn compare(model: &Model, markers: &Markers, truth: &Trajectory, label: &str) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for method in [IkMethod::Frame, IkMethod::Kalman] {
        let equal = ik(model, markers, method, false);
        let weighted = ik(model, markers, method, true);
        let (e, w) = (
            foot_rms(model, &equal, truth),
            foot_rms(model, &weighted, truth),
        );
        let low: Vec<String> = weighted
            .imd
            .iter()
            .filter(|m| m.weight < 0.7)
            .map(|m| format!("{} {:.2}", m.name, m.weight))
            .collect();
        eprintln!(
            "{label}, {method:?}: right-foot RMS error {e:.3} deg with equal weights, {w:.3} deg with IMD weights ({:+.0} %); weights below 0.7: {}",
            100.0 * (w / e - 1.0),
            low.join(", ")
        );
        // The weights are on the foot segments only (17 markers a side).
        assert_eq!(weighted.imd.len(), 34, "the foot markers");
        assert!(
            weighted
                .imd
                .iter()
                .all(|m| talus_tools::ik::weights::is_foot_segment_name(&m.body_name)),
            "foot segments only"
        );
        out.push((e, w));
    }
    out
}

#[test]
fn imd_weights_improve_the_foot_angles_under_skin_motion() {
    let Some(path) =
        talus_testkit::shared_or_skip("ik_imd_kul", "data/kul_foot/DetailedFootModel_MTparam.osim")
    else {
        return;
    };
    let model = talus_osim::load_model(&path).expect("model").model;
    let truth = truth(&model);
    let cases: [(u64, [[f64; 3]; 4]); 2] = [
        (
            20251221,
            [
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 1.0],
                [1.0, 0.0, 1.0],
                [0.0, 1.0, 0.0],
            ],
        ),
        (
            7,
            [
                [0.0, 1.0, -1.0],
                [1.0, 0.0, 0.0],
                [-1.0, 1.0, 0.0],
                [1.0, 0.0, 1.0],
            ],
        ),
    ];
    for (seed, dirs) in cases {
        // The control (noise only) is printed, not asserted: see the module doc.
        let label = format!("seed {seed}, no artefact");
        compare(&model, &trial(&model, &truth, seed, None), &truth, &label);
        let label = format!("seed {seed}, artefact");
        let results = compare(
            &model,
            &trial(&model, &truth, seed, Some(dirs)),
            &truth,
            &label,
        );
        // The thesis' claim, per-frame IK: at least 5 % less error with IMD weights (measured
        // 9 and 33 %, module doc): well beyond a difference of rounding or of the solver's
        // tolerances (< 0.01 %), and against the noise-only control, where they cost 9 to 12 %.
        let (e, w) = results[0];
        assert!(
            w <= 0.95 * e,
            "{label}, per-frame IK: IMD weights {w:.3} deg vs equal weights {e:.3} deg"
        );
        // The smoother estimates each marker's noise from its own residuals, which finds the
        // moving markers by itself: with equal weights it is at least 5 % better than the
        // thesis' per-frame IK with IMD weights (measured 4.0 and 2.6 times better); IMD weights on
        // top of it are printed, not asserted (module doc).
        let (ke, _) = results[1];
        assert!(
            ke <= 0.95 * w,
            "{label}: smoother with equal weights {ke:.3} deg vs per-frame IK with IMD weights {w:.3} deg"
        );
    }
}
