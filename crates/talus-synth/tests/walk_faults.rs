//! The periodic gait truth and the marker faults against independent truths: the reference
//! they are fitted to, finite differences of their own q, the FOOT_CURVES splines, the model's
//! forward kinematics and the statistics of the drawn outliers. On talus-foot's 8-DOF right
//! foot (shank on a free joint), with a hand-made reference motion.

use std::f64::consts::PI;

use talus_foot::{Dof, FootOptions, Sides};
use talus_model::{CubicSpline, Function, Model, SplineKind};
use talus_synth::{
    CurveSource, CycleSpec, FOOT_CURVES, FaultSettings, FaultyMarkers, GaitCycle, Gap, GapTarget,
    Rng, SynthError, faulty_markers, markers_from_trajectory,
};
use talus_trial::{Series, Table};

fn foot() -> Model {
    talus_foot::build_foot(&FootOptions {
        sides: Sides::Right,
        ..FootOptions::with_dof(Dof::Eight)
    })
    .expect("foot model")
}

const PERIOD: f64 = 1.2;
const START: f64 = 0.3;

/// The reference's shank_tilt_r (degrees) at reference time `t`: two harmonics of the period.
fn tilt_deg(t: f64) -> f64 {
    let w = 2.0 * PI / PERIOD;
    5.0 + 10.0 * (w * t).sin() + 3.0 * (2.0 * w * t + 0.4).cos()
}

/// A reference motion of one column, in degrees, 61 rows over one period from 0.2 s.
fn reference() -> Table {
    let time: Vec<f64> = (0..61).map(|i| 0.2 + i as f64 * PERIOD / 60.0).collect();
    let mut t = Table::new(vec!["shank_tilt_r".into(), "unused".into()]);
    for &s in &time {
        t.push_row(s, &[tilt_deg(s), 1.0]).expect("row");
    }
    t.meta.in_degrees = Some(true);
    t
}

fn spec() -> CycleSpec {
    CycleSpec {
        period_s: PERIOD,
        reference_start_s: START,
        stance_fraction: 0.6,
        left_heel_strike: 0.5,
        harmonics: 6,
        sources: vec![
            ("shank_ty_r".into(), CurveSource::Constant(0.9)),
            (
                "shank_list_r".into(),
                CurveSource::Follow {
                    coordinate: "shank_tilt_r".into(),
                    scale: -0.5,
                    mean: 0.1,
                },
            ),
        ],
    }
}

#[test]
fn gait_cycle_follows_its_sources_with_exact_derivatives() {
    let model = foot();
    let cycle = GaitCycle::new(&model, &reference(), &spec()).expect("cycle");
    let k = |n: &str| model.find_coordinate(n).expect(n).index();
    for (name, origin) in [
        ("shank_tilt_r", "reference shank_tilt_r"),
        ("ankle_pfdf_r", "FOOT_CURVES ankle_pfdf_r from 0.000"),
        ("shank_ty_r", "constant 0.9000"),
        ("shank_list_r", "follows shank_tilt_r"),
        ("shank_tx_r", "default value"),
    ] {
        assert!(
            cycle.origins[k(name)].starts_with(origin),
            "{name}: {}",
            cycle.origins[k(name)]
        );
    }
    let time: Vec<f64> = (0..2400).map(|i| i as f64 * 1e-3).collect();
    let tr = cycle.trajectory(&model, time.clone()).expect("truth");
    let nq = model.nq();
    let q = tr.series(Series::Q).expect("q");
    let (qd, qdd) = (
        tr.series(Series::Qd).unwrap(),
        tr.series(Series::Qdd).unwrap(),
    );
    for (f, &t) in time.iter().enumerate() {
        // The reference column is two harmonics: 6 fit it exactly (round-off, 1e-10 rad),
        // at the reference time t + START.
        let want = tilt_deg(t + START).to_radians();
        assert!(
            (q[f * nq + k("shank_tilt_r")] - want).abs() < 1e-10,
            "t {t}"
        );
        let list = 0.1 - 0.5 * (want - 5f64.to_radians());
        assert!(
            (q[f * nq + k("shank_list_r")] - list).abs() < 1e-10,
            "t {t}"
        );
        assert_eq!(q[f * nq + k("shank_ty_r")], 0.9);
    }
    // Derivatives against central differences of q (h = 1 ms; truncation h^2/6 q''' with
    // |q'''| < 6^3 w^3 x 0.8 rad < 3e4 rad/s^3: 5e-3 rad/s; h^2/12 q'''' < 2e6 x 1e-7 = 0.2
    // rad/s^2, against peaks of about 10 rad/s and 300 rad/s^2).
    let h = 1e-3;
    let (mut e1, mut e2) = (0.0f64, 0.0f64);
    for f in 1..time.len() - 1 {
        for j in 0..nq {
            let (a, b, c) = (q[(f - 1) * nq + j], q[f * nq + j], q[(f + 1) * nq + j]);
            e1 = e1.max(((c - a) / (2.0 * h) - qd[f * nq + j]).abs());
            e2 = e2.max(((c - 2.0 * b + a) / (h * h) - qdd[f * nq + j]).abs());
        }
    }
    assert!(e1 < 5e-3 && e2 < 0.2, "qd {e1} rad/s, qdd {e2} rad/s^2");
}

#[test]
fn foot_coordinates_follow_foot_curves_through_stance() {
    let model = foot();
    let cycle = GaitCycle::new(&model, &reference(), &spec()).expect("cycle");
    for c in &FOOT_CURVES {
        let k = model
            .find_coordinate(c.coordinate)
            .expect("coordinate")
            .index();
        let (x, y): (Vec<f64>, Vec<f64>) = c.knots.iter().map(|(p, d)| (p / 100.0, *d)).unzip();
        let spline = Function::Spline(CubicSpline::new(SplineKind::Natural, x, y).unwrap());
        let mut worst: f64 = 0.0;
        for i in 0..=100 {
            let s = i as f64 / 100.0;
            let got = cycle.curves[k].eval(s * 0.6 * PERIOD)[0].to_degrees();
            worst = worst.max((got - spline.eval(s).0).abs());
        }
        eprintln!(
            "{}: largest deviation from FOOT_CURVES over stance {worst:.3} deg, fit RMS {:.3} deg",
            c.coordinate,
            cycle.fit_residuals[k].to_degrees()
        );
        // Six harmonics of a 1.2 s cycle cannot follow a knot spline exactly; measured: at
        // most 0.26 degree (the toe's push-off, 27 degrees in 20 % of stance, the sharpest
        // feature), so 0.5 degree, small against the curves' 5-40 degree excursions.
        assert!(worst < 0.5, "{}: {worst} deg", c.coordinate);
    }
}

#[test]
fn gait_cycle_refuses_a_truth_outside_a_clamped_range_and_unknown_names() {
    let model = foot();
    let clamped = model
        .coordinates()
        .iter()
        .find(|c| c.clamped && !c.locked)
        .expect("a clamped coordinate");
    let mut s = spec();
    s.sources.push((
        clamped.name.clone(),
        CurveSource::Constant(clamped.range[1] + 0.01),
    ));
    let e = GaitCycle::new(&model, &reference(), &s).unwrap_err();
    assert!(matches!(e, SynthError::OutOfRange { .. }), "{e}");
    let mut s = spec();
    s.sources
        .push(("no_such".into(), CurveSource::Constant(0.0)));
    assert!(matches!(
        GaitCycle::new(&model, &reference(), &s),
        Err(SynthError::MissingCoordinate(_))
    ));
    let mut s = spec();
    s.sources[0].1 = CurveSource::Reference {
        column: "absent".into(),
        scale: 1.0,
        offset: 0.0,
    };
    assert!(GaitCycle::new(&model, &reference(), &s).is_err());
}

fn settings(seed: u64) -> FaultSettings {
    FaultSettings {
        noise_m: 0.0,
        outlier_fraction: 0.05,
        outlier_m: 0.03,
        gaps: vec![
            Gap {
                target: GapTarget::Body("calcn_r".into()),
                start_s: 0.2,
                length_s: 0.3,
            },
            Gap {
                target: GapTarget::Marker(String::new()),
                start_s: 0.6,
                length_s: 0.1,
            },
        ],
        seed,
    }
}

#[test]
fn faults_are_where_the_masks_say() {
    let model = foot();
    let cycle = GaitCycle::new(&model, &reference(), &spec()).expect("cycle");
    let time: Vec<f64> = (0..100).map(|i| i as f64 * 0.01).collect();
    let tr = cycle.trajectory(&model, time).expect("truth");
    let fore = model
        .markers()
        .iter()
        .find(|m| model.body(m.body).name == "forefoot_r")
        .expect("a forefoot marker");
    let mut s = settings(7);
    s.gaps[1].target = GapTarget::Marker(fore.name.clone());
    let fm = faulty_markers(&model, &tr, &s).expect("faults");
    let exact = markers_from_trajectory(&model, &tr, 0.0, &mut Rng::new(1)).expect("exact");
    let nm = model.markers().len();
    let calcn = model.find_body("calcn_r").unwrap();
    let (mut outliers, mut samples) = (0usize, 0usize);
    for f in 0..tr.nframes() {
        let t = tr.time()[f];
        for m in 0..nm {
            let i = f * nm + m;
            let on_calcn = model.markers()[m].body == calcn;
            let gap = (on_calcn && (0.2..0.5).contains(&t))
                || (model.markers()[m].name == fore.name && (0.6..0.7).contains(&t));
            assert_eq!(fm.gaps[i], gap, "frame {f} marker {m}");
            assert_eq!(fm.markers.is_missing(f, m), gap);
            if gap {
                assert!(!fm.outliers[i]);
                continue;
            }
            samples += 1;
            let (p, q) = (
                fm.markers.position(f, m).unwrap(),
                exact.position(f, m).unwrap(),
            );
            let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
            if fm.outliers[i] {
                outliers += 1;
                // No noise: an outlier is exactly 30 mm off (round-off, 1e-12 m).
                assert!((d - 0.03).abs() < 1e-12, "{d}");
            } else {
                assert!(d < 1e-12);
            }
        }
    }
    // Binomial count: mean 0.05 n, SD sqrt(0.0475 n); 5 SD either side.
    let n = samples as f64;
    let sd = (0.0475 * n).sqrt();
    assert!(
        (outliers as f64 - 0.05 * n).abs() < 5.0 * sd,
        "{outliers} outliers in {samples} samples"
    );
    // The calcaneus unseen: subtalar (its joint), the ankle (the talus carries no marker)
    // and Chopart (its child's joint) are in the gap; while the forefoot marker is missing,
    // the tarsometatarsal joint (the forefoot's) and the toes' joint (its child's).
    let in_gap = fm.coordinates_in_gaps(&model);
    let nq = model.nq();
    let k = |n: &str| model.find_coordinate(n).unwrap().index();
    for (f, &t) in tr.time().iter().enumerate() {
        let calcn_gap = (0.2..0.5).contains(&t);
        for c in [
            "ankle_pfdf_r",
            "subtalar_inev_r",
            "chopart_obl_r",
            "chopart_antpos_r",
        ] {
            assert_eq!(in_gap[f * nq + k(c)], calcn_gap, "{c} at {t}");
        }
        let fore_gap = (0.6..0.7).contains(&t);
        for c in ["tarsometatarsal_1r_r", "metatarsophalangeal_pfdf_r"] {
            assert_eq!(in_gap[f * nq + k(c)], fore_gap, "{c} at {t}");
        }
        assert!(
            !in_gap[f * nq + k("shank_tilt_r")],
            "the shank is always seen"
        );
    }
    // Same seed, same trial; another seed, other outliers.
    let again = faulty_markers(&model, &tr, &s).unwrap();
    let bits = |m: &FaultyMarkers| -> Vec<u64> {
        m.markers
            .positions()
            .iter()
            .flatten()
            .map(|x| x.to_bits())
            .collect()
    };
    assert!(again.outliers == fm.outliers && again.gaps == fm.gaps && bits(&again) == bits(&fm));
    let other = FaultSettings { seed: 8, ..s };
    assert_ne!(
        faulty_markers(&model, &tr, &other).unwrap().outliers,
        fm.outliers
    );
}
