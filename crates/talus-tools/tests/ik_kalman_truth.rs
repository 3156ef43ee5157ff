//! Ground truth for the Kalman smoother: a synthetic walking trial on the scaled gait2354
//! model with known coordinates (each coordinate the mean of OpenSim's walk1 IK plus a 1 Hz
//! fundamental and a 2 Hz harmonic with the amplitude of its walk1 excursion), markers by
//! forward kinematics plus 1 mm Gaussian noise (talus-synth's marker generator and seeded
//! noise), 10 % of the frames missing one to three markers, and R.Heel missing for 40
//! consecutive frames.
//!
//! Checks: the smoother's RMS angle error is below per-frame IK's; inside the gap its error is
//! at most twice the error outside; its qd and qdd are closer to the truth than central
//! differences of 6 Hz low-pass-filtered per-frame IK.

use std::f64::consts::PI;

use talus_model::{Model, MotionType};
use talus_synth::{Rng, markers_from_trajectory, model_trajectory};
use talus_tools::coordinates_from_table;
use talus_tools::ik::{FrameSettings, IkInput, IkMethod, IkSettings, KalmanSettings};
use talus_trial::{Markers, Series, Trajectory};

struct Truth {
    q: Vec<Vec<f64>>,
    qd: Vec<Vec<f64>>,
    qdd: Vec<Vec<f64>>,
}

fn truth(model: &Model, reference: &[Vec<f64>], time: &[f64]) -> Truth {
    let nq = model.nq();
    let mut mean = vec![0.0; nq];
    let mut amp = vec![0.0; nq];
    for k in 0..nq {
        let v: Vec<f64> = reference.iter().map(|r| r[k]).collect();
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        mean[k] = 0.5 * (lo + hi);
        amp[k] = 0.5 * (hi - lo);
    }
    let w = 2.0 * PI; // 1 Hz
    let mut tr = Truth {
        q: vec![],
        qd: vec![],
        qdd: vec![],
    };
    for &t in time {
        let mut q = vec![0.0; nq];
        let mut qd = vec![0.0; nq];
        let mut qdd = vec![0.0; nq];
        for k in 0..nq {
            let ph = 0.7 * k as f64;
            let (a1, a2) = (0.8 * amp[k], 0.2 * amp[k]);
            // pelvis_tx walks forward: add a steady 1.2 m/s.
            let v = if model.coordinates()[k].name == "pelvis_tx" {
                1.2
            } else {
                0.0
            };
            q[k] =
                mean[k] + v * (t - 1.25) + a1 * (w * t + ph).sin() + a2 * (2.0 * w * t + ph).sin();
            qd[k] = v + a1 * w * (w * t + ph).cos() + a2 * 2.0 * w * (2.0 * w * t + ph).cos();
            qdd[k] = -a1 * w * w * (w * t + ph).sin() - a2 * 4.0 * w * w * (2.0 * w * t + ph).sin();
        }
        tr.q.push(q);
        tr.qd.push(qd);
        tr.qdd.push(qdd);
    }
    tr
}

/// The rows of one series of a trajectory (`[frame][coordinate]`).
fn rows(t: &Trajectory, s: Series) -> Vec<Vec<f64>> {
    let n = t.ncoords();
    t.series(s)
        .expect("series computed")
        .chunks(n)
        .map(<[f64]>::to_vec)
        .collect()
}

fn rms_rot(model: &Model, a: &[Vec<f64>], b: &[Vec<f64>], frames: &[usize]) -> f64 {
    let mut s = 0.0;
    let mut n = 0;
    for &f in frames {
        for (k, c) in model.coordinates().iter().enumerate() {
            if c.motion_type == MotionType::Rotational {
                s += (a[f][k] - b[f][k]).powi(2);
                n += 1;
            }
        }
    }
    (s / n as f64).sqrt()
}

#[test]
fn kalman_smoother_beats_per_frame_ik_on_synthetic_walk() {
    let Some(mp) = talus_testkit::shared_or_skip(
        "ik_kalman_truth",
        "data/opensim/reference/subject01_gait2354/subject01_simbody.osim",
    ) else {
        return;
    };
    let Some(rp) = talus_testkit::shared_or_skip(
        "ik_kalman_truth",
        "data/opensim/reference/subject01_gait2354/subject01_walk1_ik_tight.mot",
    ) else {
        return;
    };
    let model = talus_osim::load_model(&mp).expect("model").model;
    let reference = coordinates_from_table(&model, &talus_io::read_sto(&rp).expect("mot"))
        .expect("the reference matches the model");
    let rate = 60.0;
    let nfr = 150;
    let time: Vec<f64> = (0..nfr).map(|i| i as f64 / rate).collect();
    let tr = truth(&model, &reference.q, &time);

    // Markers by forward kinematics + 1 mm noise.
    let mut rng = Rng::new(0x9E37_79B9_7F4A_7C15);
    let along = model_trajectory(&model, time.clone(), tr.q.concat()).expect("truth");
    let markers = markers_from_trajectory(&model, &along, 1e-3, &mut rng).expect("markers");
    let names = markers.labels().to_vec();
    let nm = names.len();
    let mut positions = markers.positions().to_vec();
    let heel = names.iter().position(|n| n == "R.Heel").expect("R.Heel");
    let gap: Vec<usize> = (60..100).collect();
    for &f in &gap {
        positions[f * nm + heel] = [f64::NAN; 3];
    }
    let mut dropped_frames = 0;
    for f in 0..nfr {
        if gap.contains(&f) || rng.uniform() >= 0.1 {
            continue;
        }
        dropped_frames += 1;
        let k = 1 + (rng.uniform() * 3.0) as usize;
        for _ in 0..k.min(3) {
            let m = (rng.uniform() * nm as f64) as usize % nm;
            positions[f * nm + m] = [f64::NAN; 3];
        }
    }
    assert!(dropped_frames >= 8, "about 10 % of 150 frames lose markers");
    // The same trial with R.Heel present in the gap (the random drops skip the gap frames, so
    // the heel is the only difference).
    let mut with_heel_positions = positions.clone();
    for &f in &gap {
        with_heel_positions[f * nm + heel] = markers.positions()[f * nm + heel];
    }
    let with_heel =
        Markers::new(names.clone(), time.clone(), with_heel_positions).expect("markers");
    let trial = Markers::new(names.clone(), time.clone(), positions).expect("markers");
    let input = IkInput {
        markers: &trial,
        coordinates: None,
    };
    // Every marker, weight 1.
    let settings = IkSettings {
        frame: FrameSettings {
            initial_q: Some(tr.q[0].clone()),
            ..FrameSettings::default()
        },
        ..IkSettings::default()
    };
    let frame = talus_tools::ik::run(&model, &input, &settings).expect("frame ik");
    // The smoother's noise estimated from the trial (the defaults), not told the truth.
    let ks = IkSettings {
        method: IkMethod::Kalman,
        kalman: KalmanSettings::default(),
        ..settings
    };
    let kal = talus_tools::ik::run(&model, &input, &ks).expect("kalman");
    let frame_q = rows(&frame.trajectory, Series::Q);
    let kal_q = rows(&kal.trajectory, Series::Q);
    let kal_qd = rows(&kal.trajectory, Series::Qd);
    let kal_qdd = rows(&kal.trajectory, Series::Qdd);
    let kal_q_std = rows(&kal.trajectory, Series::QStd);

    let all: Vec<usize> = (0..nfr).collect();
    let outside: Vec<usize> = (0..nfr).filter(|f| !gap.contains(f)).collect();
    let e_frame = rms_rot(&model, &frame_q, &tr.q, &all);
    let e_kal = rms_rot(&model, &kal_q, &tr.q, &all);
    let e_gap = rms_rot(&model, &kal_q, &tr.q, &gap);
    let e_out = rms_rot(&model, &kal_q, &tr.q, &outside);

    // qd, qdd: central differences of 6 Hz (4th order zero-lag Butterworth) filtered IK.
    let nq = model.nq();
    let mut filt = vec![vec![0.0; nq]; nfr];
    for k in 0..nq {
        let col: Vec<f64> = frame_q.iter().map(|r| r[k]).collect();
        let f = talus_signal::butterworth_filtfilt(&col, rate, 6.0, 4).expect("filter");
        for i in 0..nfr {
            filt[i][k] = f[i];
        }
    }
    let dt = 1.0 / rate;
    let inner: Vec<usize> = (3..nfr - 3).collect();
    let mut fd_qd = vec![vec![0.0; nq]; nfr];
    let mut fd_qdd = vec![vec![0.0; nq]; nfr];
    for &i in &inner {
        for k in 0..nq {
            fd_qd[i][k] = (filt[i + 1][k] - filt[i - 1][k]) / (2.0 * dt);
            fd_qdd[i][k] = (filt[i + 1][k] - 2.0 * filt[i][k] + filt[i - 1][k]) / (dt * dt);
        }
    }
    let e_qd_fd = rms_rot(&model, &fd_qd, &tr.qd, &inner);
    let e_qd_k = rms_rot(&model, &kal_qd, &tr.qd, &inner);
    let e_qdd_fd = rms_rot(&model, &fd_qdd, &tr.qdd, &inner);
    let e_qdd_k = rms_rot(&model, &kal_qdd, &tr.qdd, &inner);
    eprintln!(
        "synthetic walk: RMS angle error per-frame IK {:.4} deg, Kalman {:.4} deg; Kalman in the 40-frame R.Heel gap {:.4} deg, outside {:.4} deg",
        e_frame.to_degrees(),
        e_kal.to_degrees(),
        e_gap.to_degrees(),
        e_out.to_degrees()
    );
    eprintln!(
        "qd RMS error: filtered FD {:.4} deg/s, Kalman {:.4} deg/s; qdd: filtered FD {:.3} deg/s^2, Kalman {:.3} deg/s^2",
        e_qd_fd.to_degrees(),
        e_qd_k.to_degrees(),
        e_qdd_fd.to_degrees(),
        e_qdd_k.to_degrees()
    );
    // Strict comparisons: the claims of the issue, no margin.
    assert!(
        e_kal < e_frame,
        "Kalman RMS angle error below per-frame IK's"
    );
    assert!(
        e_gap <= 2.0 * e_out,
        "gap error at most twice the error outside it"
    );
    assert!(
        e_qd_k < e_qd_fd,
        "Kalman qd closer to truth than filtered finite differences"
    );
    assert!(
        e_qdd_k < e_qdd_fd,
        "Kalman qdd closer to truth than filtered finite differences"
    );
    // The standard deviations are meaningful: in the gap frames q is less certain without the
    // heel marker than with it (the same frames and poses: across different frames the
    // geometry of the foot changes the uncertainty as much as one marker does).
    let heel_run = talus_tools::ik::run(
        &model,
        &IkInput {
            markers: &with_heel,
            coordinates: None,
        },
        &ks,
    )
    .expect("kalman with the heel");
    let heel_q_std = rows(&heel_run.trajectory, Series::QStd);
    let sd = |std: &[Vec<f64>], frames: &[usize]| -> f64 {
        let k = model
            .find_coordinate("subtalar_angle_r")
            .expect("subtalar")
            .index();
        frames.iter().map(|&f| std[f][k]).sum::<f64>() / frames.len() as f64
    };
    eprintln!(
        "subtalar_angle_r std in the gap frames: without R.Heel {:.4} deg, with it {:.4} deg",
        sd(&kal_q_std, &gap).to_degrees(),
        sd(&heel_q_std, &gap).to_degrees()
    );
    assert!(
        sd(&kal_q_std, &gap) > sd(&heel_q_std, &gap),
        "subtalar_angle_r std larger without the heel marker"
    );
}
