//! The IK conditioning of the foot coordinates (`talus_foot::conditioning`, README "IK
//! conditioning") against independent truths: the Chopart axes' angle against the README's
//! axis table, and the correlation of the two Chopart coordinates' IK errors that the Jacobian
//! implies against the one measured by running per-frame IK on noisy synthetic markers.

use talus_foot::{Conditioning, Dof, FootOptions, Side, Sides, conditioning, foot_coordinates};
use talus_model::{MarkerId, Model};
use talus_synth::{Rng, StanceSettings, markers_from_trajectory, model_trajectory};
use talus_tools::ik::{FrameSettings, IkInput, IkSettings, OutlierRule};
use talus_trial::Markers;

fn right_foot(dof: Dof) -> Model {
    talus_foot::build_foot(&FootOptions {
        sides: Sides::Right,
        ..FootOptions::with_dof(dof)
    })
    .expect("foot")
}

fn all_markers(model: &Model) -> Vec<MarkerId> {
    (0..model.markers().len() as u32).map(MarkerId).collect()
}

fn at(model: &Model, q: &[f64]) -> Conditioning {
    conditioning(
        model,
        q,
        &foot_coordinates(model, Side::Right),
        &all_markers(model),
    )
    .expect("conditioning")
}

fn print(label: &str, c: &Conditioning) {
    let s: Vec<String> = c
        .singular_values
        .iter()
        .map(|v| format!("{v:.4}"))
        .collect();
    println!(
        "{label}: singular values (m/rad) [{}], condition {:.1}, column-scaled {:.1}",
        s.join(", "),
        c.condition_number,
        c.scaled_condition_number
    );
}

/// Figures that every result must satisfy: finite, descending, positive singular values,
/// condition numbers >= 1, unit axes, correlations in [-1, 1].
fn check_figures(c: &Conditioning) {
    let n = c.coordinates.len();
    for s in [&c.singular_values, &c.scaled_singular_values] {
        assert_eq!(s.len(), n);
        assert!(s.iter().all(|v| v.is_finite() && *v > 0.0), "{s:?}");
        assert!(s.windows(2).all(|w| w[0] >= w[1]), "{s:?}");
    }
    assert!(c.condition_number.is_finite() && c.condition_number >= 1.0);
    assert!(c.scaled_condition_number.is_finite() && c.scaled_condition_number >= 1.0);
    // Unit axes to round-off (normalised in the function).
    assert!(c.axes.iter().all(|a| (a.norm() - 1.0).abs() < 1e-12));
    for a in 0..n {
        for b in 0..n {
            let r = c.correlation_held(a, b);
            let rs = c
                .correlation(a, b)
                .expect("the shank markers determine the shank");
            assert!(r.is_finite() && r.abs() <= 1.0 + 1e-12, "{r}");
            assert!(rs.is_finite() && rs.abs() <= 1.0 + 1e-12, "{rs}");
        }
    }
}

/// The angle (degrees) between two axes of the README's table, as printed (4 decimals).
fn table_angle(a: [f64; 3], b: [f64; 3]) -> f64 {
    let (a, b) = (talus_model::Vec3::from(a), talus_model::Vec3::from(b));
    (a.dot(&b) / (a.norm() * b.norm())).acos().to_degrees()
}

/// README axis table: `chopart_obl` [0.4468, 0.5719, -0.6880] (Manter's oblique axis, DEV-1),
/// `chopart_antpos` [0.9548, 0.2558, -0.1512] (Manter's longitudinal axis, DEV-9).
const OBL: [f64; 3] = [0.4468, 0.5719, -0.6880];
const ANTPOS: [f64; 3] = [0.9548, 0.2558, -0.1512];
/// Tolerance on the angle from the table's rounding: each component is off by up to 5e-5, so
/// the cosine by up to about 2 x 1.7 x 5e-5 = 1.7e-4, and the angle (d acos / d cos =
/// 1 / sin 47.4 deg = 1.36) by 2.3e-4 rad = 0.013 degrees.
const TABLE_ANGLE_TOL_DEG: f64 = 0.015;

/// Per-frame IK (OpenSim's objective, unit weights, no outlier rule, so that the errors are
/// the least-squares errors the closed form describes) of `markers`; returns per frame the
/// errors (IK - truth) of coordinates `a` and `b` (model indices).
fn ik_errors(
    model: &Model,
    markers: &Markers,
    truth: &[Vec<f64>],
    a: usize,
    b: usize,
) -> Vec<[f64; 2]> {
    let settings = IkSettings {
        frame: FrameSettings {
            outliers: OutlierRule::off(),
            ..FrameSettings::default()
        },
        ..IkSettings::default()
    };
    let out = talus_tools::ik::run(
        model,
        &IkInput {
            markers,
            coordinates: None,
        },
        &settings,
    )
    .expect("ik");
    truth
        .iter()
        .enumerate()
        .map(|(f, t)| [out.trajectory.q(f)[a] - t[a], out.trajectory.q(f)[b] - t[b]])
        .collect()
}

/// The sample correlation of paired errors (zero-mean by construction: the mean is not
/// removed, as the closed form describes second moments about the truth).
fn sample_correlation(e: &[[f64; 2]]) -> f64 {
    let (mut s11, mut s22, mut s12) = (0.0, 0.0, 0.0);
    for [x, y] in e {
        s11 += x * x;
        s22 += y * y;
        s12 += x * y;
    }
    s12 / (s11 * s22).sqrt()
}

/// Four standard errors of a sample correlation r from n pairs, (1 - r^2) / sqrt(n - 1)
/// (bivariate normal, large n): the empirical r must lie within this of the closed form.
fn tolerance(r: f64, n: usize) -> f64 {
    4.0 * (1.0 - r * r) / ((n - 1) as f64).sqrt()
}

#[test]
fn eight_dof_chopart_axes_and_figures_at_neutral_and_along_the_stance() {
    let model = right_foot(Dof::Eight);
    let c = at(&model, &model.default_q());
    print("8 DOF neutral", &c);
    check_figures(&c);
    let (o, p) = (
        c.index("chopart_obl_r").expect("obl"),
        c.index("chopart_antpos_r").expect("antpos"),
    );
    // At neutral no segment is rotated: the axes in ground are the joints.csv ones (unit to
    // 1e-15 there), here checked against the README's rounded table to its 5e-5 rounding.
    for (k, t) in [(o, OBL), (p, ANTPOS)] {
        for i in 0..3 {
            assert!(
                (c.axes[k][i] - t[i]).abs() <= 5e-5 + 1e-12,
                "{:?} vs {t:?}",
                c.axes[k]
            );
        }
    }
    let table = table_angle(OBL, ANTPOS);
    println!(
        "Chopart axes: {:.3} deg apart (table {table:.3}); r held {:.3}, r with shank {:.3}",
        c.axis_angle_deg(o, p),
        c.correlation_held(o, p),
        c.correlation(o, p).unwrap()
    );
    assert!((c.axis_angle_deg(o, p) - table).abs() < TABLE_ANGLE_TOL_DEG);
    // Along the stance: the angle of a joint's two axes does not change with the pose (the
    // second axis turns about the first), so it stays the table's; every figure is finite.
    let stance = talus_synth::synthesise(&model, &StanceSettings::default()).expect("stance");
    for f in [0, 15, 30, 45, 60] {
        let cf = at(&model, stance.truth.q(f));
        check_figures(&cf);
        print(&format!("8 DOF stance frame {f}"), &cf);
        assert!((cf.axis_angle_deg(o, p) - table).abs() < TABLE_ANGLE_TOL_DEG);
    }
}

/// Issue 12's r = -0.84 (the demo's measured correlation of the two Chopart errors) in closed
/// form, and measured again here: per-frame IK on the synthetic stance's markers for 40
/// noise seeds, the pooled correlation of the errors against the closed form pooled the same
/// way (sum of the per-frame covariances, the noise variance being the same in every frame).
#[test]
fn eight_dof_chopart_correlation_closed_form_matches_per_frame_ik() {
    let model = right_foot(Dof::Eight);
    let (a, b) = (
        model.find_coordinate("chopart_obl_r").expect("obl").index(),
        model
            .find_coordinate("chopart_antpos_r")
            .expect("antpos")
            .index(),
    );
    let first = talus_synth::synthesise(&model, &StanceSettings::default()).expect("stance");
    let nf = first.truth.nframes();
    let truth: Vec<Vec<f64>> = (0..nf).map(|f| first.truth.q(f).to_vec()).collect();
    // Closed form, pooled over the frames (IK estimates the shank too: `covariance`).
    let (mut c11, mut c22, mut c12) = (0.0, 0.0, 0.0);
    let (mut held_min, mut held_max) = (f64::INFINITY, f64::NEG_INFINITY);
    for t in &truth {
        let c = at(&model, t);
        let (o, p) = (
            c.index("chopart_obl_r").unwrap(),
            c.index("chopart_antpos_r").unwrap(),
        );
        let cov = c.covariance.as_ref().expect("shank determined");
        c11 += cov[(o, o)];
        c22 += cov[(p, p)];
        c12 += cov[(o, p)];
        held_min = held_min.min(c.correlation_held(o, p));
        held_max = held_max.max(c.correlation_held(o, p));
    }
    let closed = c12 / (c11 * c22).sqrt();
    let mut errors = Vec::new();
    for seed in 1..=40u64 {
        let s = talus_synth::synthesise(
            &model,
            &StanceSettings {
                seed,
                ..StanceSettings::default()
            },
        )
        .expect("stance");
        errors.extend(ik_errors(&model, &s.markers, &truth, a, b));
    }
    let empirical = sample_correlation(&errors);
    let tol = tolerance(closed, errors.len());
    let rms = |k: usize| {
        (errors.iter().map(|e| e[k] * e[k]).sum::<f64>() / errors.len() as f64)
            .sqrt()
            .to_degrees()
    };
    println!(
        "8 DOF stance: closed-form r {closed:.3} (shank held: {held_min:.3} to {held_max:.3}), \
         per-frame IK r {empirical:.3} over {} frames (tolerance {tol:.3}); RMS error \
         chopart_obl {:.3} deg, chopart_antpos {:.3} deg; issue 12's demo: -0.84",
        errors.len(),
        rms(0),
        rms(1)
    );
    assert!((empirical - closed).abs() < tol, "{empirical} vs {closed}");
    // Still negative with Manter's two axes 47 deg apart (-0.525; with the KUL longitudinal
    // axis 19 deg from the oblique one it was -0.756): the pair shares a quarter of its error
    // variance (r^2 > 0.25) where it shared 57 %.
    assert!(closed < -0.5, "{closed}");
}

/// The 15-DOF foot at neutral: a static trial of 300 noisy frames (talus-synth's noise, no
/// stance for this variant), per-frame IK, the three Chopart pairs' correlations against the
/// closed form.
#[test]
fn fifteen_dof_chopart_correlations_closed_form_match_per_frame_ik() {
    let model = right_foot(Dof::Fifteen);
    let q = model.default_q();
    let c = at(&model, &q);
    print("15 DOF neutral", &c);
    check_figures(&c);
    let pose = at(&model, &{
        let mut p = q.clone();
        for k in foot_coordinates(&model, Side::Right) {
            p[k.index()] = 0.15; // 8.6 degrees on every foot rotation
        }
        p
    });
    print("15 DOF all foot rotations 0.15 rad", &pose);
    check_figures(&pose);
    let n = 300;
    let time: Vec<f64> = (0..n).map(|f| f as f64 * 0.01).collect();
    let truth_t = model_trajectory(&model, time, q.repeat(n)).expect("trajectory");
    let mut rng = Rng::new(0x00C0_4D17);
    let markers = markers_from_trajectory(&model, &truth_t, 0.001, &mut rng).expect("markers");
    let truth = vec![q.clone(); n];
    let names = ["chopart_pfdf_r", "chopart_inev_r", "chopart_abad_r"];
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        let (ka, kb) = (
            model.find_coordinate(names[i]).unwrap().index(),
            model.find_coordinate(names[j]).unwrap().index(),
        );
        let (ca, cb) = (c.index(names[i]).unwrap(), c.index(names[j]).unwrap());
        let closed = c.correlation(ca, cb).unwrap();
        let empirical = sample_correlation(&ik_errors(&model, &markers, &truth, ka, kb));
        let tol = tolerance(closed, n);
        println!(
            "15 DOF {} / {}: axes {:.1} deg, closed-form r {closed:.3} (held {:.3}), per-frame IK r \
             {empirical:.3} (tolerance {tol:.3})",
            names[i],
            names[j],
            c.axis_angle_deg(ca, cb),
            c.correlation_held(ca, cb)
        );
        // At neutral the 15-DOF axes are the parent's x, y, z: perpendicular to round-off.
        assert!((c.axis_angle_deg(ca, cb) - 90.0).abs() < 1e-9);
        assert!((empirical - closed).abs() < tol, "{empirical} vs {closed}");
    }
}

#[test]
fn kul_model_conditioning() {
    let Some(path) = talus_testkit::shared_or_skip(
        "conditioning",
        "data/kul_foot/DetailedFootModel_MTparam.osim",
    ) else {
        return;
    };
    let model = talus_osim::load_model(&path).expect("KUL model").model;
    let c = talus_foot::foot_conditioning(&model, Side::Right).expect("conditioning");
    print("KUL right foot, default pose", &c);
    check_figures(&c);
    let (o, p) = (
        c.index("chopart_obl_r").expect("obl"),
        c.index("chopart_antpos_r").expect("antpos"),
    );
    println!(
        "KUL Chopart axes {:.2} deg apart; r held {:.3}, r with the leg estimated {:.3}; {} markers, support {:?}",
        c.axis_angle_deg(o, p),
        c.correlation_held(o, p),
        c.correlation(o, p).unwrap(),
        c.markers.len(),
        c.support
    );
}
