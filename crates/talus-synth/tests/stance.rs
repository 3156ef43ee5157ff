//! The synthetic stance against independent truths: finite differences of its own q, forward
//! kinematics of the model, the sum and moment of its loads, the statistics of its noise.

use talus_dynamics::Workspace;
use talus_foot::{Dof, FootOptions, Sides};
use talus_model::{Model, Vec3};
use talus_synth::{
    HEEL_RISE, REGIONS, Rng, StanceSettings, SynthError, markers_from_trajectory, synthesise,
};
use talus_trial::{GROUND, Series};

fn foot(sides: Sides) -> Model {
    talus_foot::build_foot(&FootOptions {
        sides,
        body_mass: Some(75.0),
        ..FootOptions::with_dof(Dof::Eight)
    })
    .expect("foot model")
}

/// Largest |central difference - derivative| over the interior frames of a stance sampled at
/// `rate_hz`, for qd (from q) and qdd (second difference of q), with the step h (s) and the
/// peaks |qd|, |qdd|. Frames whose stencil straddles heel rise are left out: the shank's
/// velocity jumps there (see `HEEL_RISE`).
fn fd_errors(model: &Model, rate_hz: f64) -> [f64; 5] {
    let settings = StanceSettings {
        rate_hz,
        ..StanceSettings::default()
    };
    let tr = synthesise(model, &settings).expect("stance").truth;
    let (n, nq) = (tr.nframes(), tr.ncoords());
    let h = settings.stance_s / (n - 1) as f64;
    let kink = HEEL_RISE * settings.stance_s;
    let q = tr.series(Series::Q).expect("q");
    let qd = tr.series(Series::Qd).expect("qd");
    let qdd = tr.series(Series::Qdd).expect("qdd");
    let at = |v: &[f64], f: usize, k: usize| v[f * nq + k];
    let peak = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let (mut e_qd, mut e_qdd) = (0.0f64, 0.0f64);
    for f in 1..n - 1 {
        if (tr.time()[f] - kink).abs() < 1.5 * h {
            continue;
        }
        for k in 0..nq {
            let d1 = (at(q, f + 1, k) - at(q, f - 1, k)) / (2.0 * h);
            let d2 = (at(q, f + 1, k) - 2.0 * at(q, f, k) + at(q, f - 1, k)) / (h * h);
            e_qd = e_qd.max((d1 - at(qd, f, k)).abs());
            e_qdd = e_qdd.max((d2 - at(qdd, f, k)).abs());
        }
    }
    [e_qd, e_qdd, h, peak(qd), peak(qdd)]
}

#[test]
fn qd_and_qdd_are_the_derivatives_of_q() {
    let model = foot(Sides::Right);
    // 10 and 20 kHz: h = 1e-4 and 5e-5 s, small against the curves' time scales (knots at
    // least 4 % = 24 ms apart, quintic pieces 90 ms and more).
    let [qd_1, qdd_1, h1, ..] = fd_errors(&model, 10_000.0);
    let [qd_2, qdd_2, h2, p_qd, p_qdd] = fd_errors(&model, 20_000.0);
    eprintln!(
        "peaks |qd| {p_qd:.3}, |qdd| {p_qdd:.3}; largest FD differences at h = {h1:.0e} / {h2:.0e} s: qd {qd_1:.3e} / {qd_2:.3e}, qdd {qdd_1:.3e} / {qdd_2:.3e}"
    );
    // The motion is C2 (the quintic pieces have zero second derivative at their ends, the
    // splines are cubic) with q''' jumping at the joins, by at most about
    // C = 60 * 16 deg / (0.15 * 0.6 s)^3 = 2.3e4 rad/s^3 (the foot pitch's heel-strike piece,
    // hermite5''' = -60 at its end, passed on to the shank nearly one to one). So the central
    // difference errs by <= h^2 C / 6 and the second difference by <= h C / 6 (a jump of q'''
    // at the stencil's centre), plus round-off (~1e-15 / h^2 = 4e-7 rad/s^2 at 20 kHz).
    // A wrong derivative (a missing Jdot qd term, a wrong chain-rule factor) errs by a fixed
    // fraction of the peaks, at any h.
    let c = 2.5e4;
    assert!(qd_2 <= h2 * h2 * c / 6.0, "qd: {qd_2}");
    assert!(qdd_2 <= h2 * c / 6.0, "qdd: {qdd_2}");
    // Halving h divides the errors by 4 (second order) and by 2 (first order at the joins);
    // 0.3 and 0.6 leave room for the change of which frames meet the joins.
    assert!(qd_2 < 0.3 * qd_1, "qd does not converge: {qd_1} -> {qd_2}");
    assert!(
        qdd_2 < 0.6 * qdd_1,
        "qdd does not converge: {qdd_1} -> {qdd_2}"
    );
}

#[test]
fn markers_are_forward_kinematics_plus_the_seeded_noise() {
    let model = foot(Sides::Right);
    let noisy = StanceSettings::default();
    let clean = StanceSettings {
        marker_noise_m: 0.0,
        ..noisy.clone()
    };
    let a = synthesise(&model, &clean).expect("clean stance");
    let b = synthesise(&model, &noisy).expect("noisy stance");
    assert_eq!(a.truth, b.truth, "the noise does not touch the truth");
    let m = &a.markers;
    assert_eq!(m.nmarkers(), model.markers().len());
    assert_eq!(m.time(), a.truth.time());
    let mut ws = Workspace::new(&model);
    let mut rng = Rng::new(noisy.seed);
    let sd = noisy.marker_noise_m;
    let mut largest = 0.0f64;
    for f in 0..m.nframes() {
        ws.update_positions(&model, a.truth.q(f));
        for (i, mk) in model.markers().iter().enumerate() {
            assert_eq!(m.labels()[i], mk.name);
            let p = ws.point_position(mk.body, &mk.location);
            let got = m.position(f, i).expect("seen");
            // Without noise: exactly the model's forward kinematics at the truth.
            assert_eq!(got, [p.x, p.y, p.z], "frame {f}, {}", mk.name);
            // With noise: the same plus SD times the generator's normals, x, y, z in order;
            // round-off of adding 1e-3 to positions below 1 m: 1e-15 m.
            let n = b.markers.position(f, i).expect("seen");
            for (k, pk) in [p.x, p.y, p.z].into_iter().enumerate() {
                largest = largest.max((n[k] - pk - sd * rng.normal()).abs());
            }
        }
    }
    assert!(
        largest < 1e-15,
        "noise differs from the seeded stream by {largest} m"
    );
}

#[test]
fn segment_loads_sum_to_the_total() {
    let model = foot(Sides::Right);
    let settings = StanceSettings::default();
    let st = synthesise(&model, &settings).expect("stance");
    let loads = &st.segment_loads;
    let bw = settings.body_mass_kg * model.gravity.norm();
    assert_eq!(loads.time(), st.truth.time());
    let bodies: Vec<&str> = loads.loads().iter().map(|l| l.body.as_str()).collect();
    assert_eq!(bodies, REGIONS.map(|r| r.body));
    for l in loads.loads() {
        assert_eq!(l.force_expressed_in, GROUND);
        assert_eq!(l.point_expressed_in, GROUND);
        assert!(model.find_body(&l.body).is_some(), "{}", l.body);
    }
    let v = |x: [f64; 3]| Vec3::new(x[0], x[1], x[2]);
    for f in 0..loads.time().len() {
        let total = v(st.total.force[f]);
        let cop = v(st.total.cop[f]);
        let sum = v(loads.total_force_in_ground(f));
        let mut moment = Vec3::zeros();
        for l in loads.loads() {
            let (force, point) = (
                v(l.force.as_ref().unwrap()[f]),
                v(l.point.as_ref().unwrap()[f]),
            );
            assert_eq!(l.torque.as_ref().unwrap()[f], [0.0; 3], "no free torque");
            assert_eq!(point.y, 0.0, "contact points on the floor");
            moment += point.cross(&force);
        }
        // Shares summing to one up to round-off: 1e-12 of body weight (N), and of body weight
        // times a metre for the moment about the ground origin (N m): the regional forces are
        // parallel, so their moment is that of the total at the centre of pressure.
        assert!(
            (sum - total).norm() < 1e-12 * bw,
            "frame {f}: {sum} vs {total}"
        );
        let about = cop.cross(&total);
        assert!(
            (moment - about).norm() < 1e-12 * bw,
            "frame {f}: moment {moment} vs {about}"
        );
    }
    // The vertical peak is 1.1 body weights (sampled at 100 Hz, within 0.5 % of the peak of
    // the broad hump).
    let peak = st.total.force.iter().map(|g| g[1]).fold(0.0, f64::max) / bw;
    assert!((peak - 1.1).abs() < 0.0055, "{peak}");
}

#[test]
fn the_generator_gives_standard_normals() {
    let mut a = Rng::new(7);
    let mut b = Rng::new(7);
    let n = 20_000;
    let xs: Vec<f64> = (0..n).map(|_| a.normal()).collect();
    let ys: Vec<f64> = (0..n).map(|_| b.normal()).collect();
    assert_eq!(xs, ys, "same seed, same stream");
    let mean = xs.iter().sum::<f64>() / n as f64;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
    let within = xs.iter().filter(|x| x.abs() < 1.0).count() as f64 / n as f64;
    // 20000 samples: standard errors 0.007 (mean), 0.010 (variance, sqrt(2/n)) and 0.0033
    // (fraction within one SD, sqrt(p(1-p)/n) with p = 0.6827); 5 standard errors each.
    assert!(mean.abs() < 0.035, "{mean}");
    assert!((var - 1.0).abs() < 0.05, "{var}");
    assert!((within - 0.6827).abs() < 0.0165, "{within}");
    let u: Vec<f64> = (0..n).map(|_| a.uniform()).collect();
    assert!(u.iter().all(|&x| x > 0.0 && x <= 1.0), "uniform in (0, 1]");
    assert_eq!(Rng::new(0), Rng::new(Rng::ZERO_SEED_STATE));
}

#[test]
fn marker_noise_has_the_requested_standard_deviation() {
    let model = foot(Sides::Right);
    let sd = 0.002;
    let clean = synthesise(
        &model,
        &StanceSettings {
            marker_noise_m: 0.0,
            ..StanceSettings::default()
        },
    )
    .expect("stance")
    .truth;
    let mut rng = Rng::new(11);
    let a = markers_from_trajectory(&model, &clean, 0.0, &mut Rng::new(11)).expect("clean");
    let b = markers_from_trajectory(&model, &clean, sd, &mut rng).expect("noisy");
    let d: Vec<f64> = a
        .positions()
        .iter()
        .zip(b.positions())
        .flat_map(|(p, q)| (0..3).map(move |k| q[k] - p[k]))
        .collect();
    let n = d.len() as f64;
    let mean = d.iter().sum::<f64>() / n;
    let s = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    // 61 frames x 25 markers x 3 = 4575 deviates: the SE of the SD is sd / sqrt(2 n) = 1.05 %
    // of sd, of the mean sd / sqrt(n) = 1.5 % of sd; 5 standard errors each.
    assert!((s / sd - 1.0).abs() < 0.053, "SD {s} m for {sd} m");
    assert!(mean.abs() < 0.075 * sd, "mean {mean} m");
}

#[test]
fn settings_default_read_and_check() {
    let d = StanceSettings::default();
    assert_eq!(
        (
            d.rate_hz,
            d.stance_s,
            d.marker_noise_m,
            d.seed,
            d.body_mass_kg
        ),
        (100.0, 0.6, 0.001, 20_240_601, 75.0)
    );
    assert_eq!(d.frames(), 61);
    let read: StanceSettings = serde_json::from_str(r#"{"seed": 5}"#).expect("partial settings");
    assert_eq!(
        read,
        StanceSettings {
            seed: 5,
            ..StanceSettings::default()
        }
    );
    assert!(serde_json::from_str::<StanceSettings>(r#"{"sead": 5}"#).is_err());
    let model = foot(Sides::Right);
    for bad in [
        StanceSettings {
            rate_hz: 0.0,
            ..d.clone()
        },
        StanceSettings {
            stance_s: f64::NAN,
            ..d.clone()
        },
        StanceSettings {
            marker_noise_m: -1e-3,
            ..d.clone()
        },
        StanceSettings {
            body_mass_kg: f64::INFINITY,
            ..d.clone()
        },
        StanceSettings {
            rate_hz: 1.0,
            stance_s: 0.4,
            ..d.clone()
        },
    ] {
        let e = synthesise(&model, &bad).expect_err("bad settings");
        assert!(matches!(e, SynthError::Settings(_)), "{bad:?}: {e}");
    }
}

#[test]
fn the_stance_is_reproducible_and_needs_the_right_foot() {
    let model = foot(Sides::Right);
    let s = StanceSettings::default();
    let a = synthesise(&model, &s).expect("a");
    assert_eq!(a, synthesise(&model, &s).expect("b"), "bit for bit");
    let c = synthesise(
        &model,
        &StanceSettings {
            seed: 99,
            ..s.clone()
        },
    )
    .expect("c");
    assert_eq!(a.truth, c.truth);
    assert_ne!(a.markers, c.markers, "another seed, other noise");
    let left = foot(Sides::Left);
    let e = synthesise(&left, &s).expect_err("left foot");
    assert!(
        matches!(e, SynthError::MissingBody(ref b) if b == "calcn_r"),
        "{e}"
    );
    let e = markers_from_trajectory(&left, &a.truth, 0.0, &mut Rng::new(1)).expect_err("labels");
    assert!(matches!(e, SynthError::Coordinates { .. }), "{e}");
}
