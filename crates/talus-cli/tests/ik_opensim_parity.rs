//! Per-frame IK against OpenSim 4.6 on subject01 walk1 (gait2354), through the CLI's setup
//! reading (paths relative to the setup's folder).
//!
//! * Tight setup (accuracy 1e-9): every coordinate equals OpenSim's
//!   `subject01_walk1_ik_tight.mot` to 0.02 degree (rotations) and 0.02 mm (translations) at
//!   every frame, and the marker-error columns equal `subject01_tight_ik_marker_errors.sto`.
//! * Default setup (accuracy 1e-5, where OpenSim stops short of the optimum): the objective
//!   of every frame is no larger than OpenSim's at its own `subject01_walk1_ik.mot`.

use std::path::PathBuf;

use talus_cli::ik_cmd::{IkFlags, compute, job_from};
use talus_dynamics::Workspace;
use talus_model::MotionType;
use talus_tools::coordinates_from_table;
use talus_tools::ik::{IkTasks, objective};

const SETUP_DIR: &str = "data/opensim/subject01_gait2354";
const REF_DIR: &str = "data/opensim/reference/subject01_gait2354";

fn setup(name: &str) -> Option<PathBuf> {
    talus_testkit::shared_or_skip("ik_opensim_parity", &format!("{SETUP_DIR}/{name}"))
}

#[test]
fn tight_setup_matches_opensim_tight_reference() {
    let Some(sp) = setup("subject01_Setup_IK_tight.xml") else {
        return;
    };
    let Some(ref_mot) = talus_testkit::shared_or_skip(
        "ik_opensim_parity",
        &format!("{REF_DIR}/subject01_walk1_ik_tight.mot"),
    ) else {
        return;
    };
    let flags = IkFlags {
        setup: Some(sp),
        out: Some(std::env::temp_dir().join("talus_ik_unused.mot")),
        ..IkFlags::default()
    };
    let job = job_from(&flags).expect("job");
    let res = compute(&job, false).expect("ik");
    assert!(
        res.ik.per_frame.iter().all(|d| d.converged),
        "every frame converges"
    );
    let lm = talus_osim::load_model(&job.model).expect("model");
    let model = &lm.model;
    let reference = talus_io::read_sto(&ref_mot).expect("reference");
    let rq = coordinates_from_table(model, &reference).expect("the reference matches the model");
    assert!(rq.missing.is_empty(), "reference has every coordinate");
    assert_eq!(rq.q.len(), res.ik.nframes(), "same frames");
    let mut worst_rot = (0.0f64, String::new());
    let mut worst_tr = (0.0f64, String::new());
    for (f, b) in rq.q.iter().enumerate() {
        let a = res.ik.q(f);
        assert!(
            (res.ik.time()[f] - rq.time[f]).abs() < 1e-9,
            "frame {f}: same time (to the file's rounding)"
        );
        for (k, c) in model.coordinates().iter().enumerate() {
            let d = (a[k] - b[k]).abs();
            if c.motion_type == MotionType::Rotational {
                let deg = d.to_degrees();
                if deg > worst_rot.0 {
                    worst_rot = (deg, format!("{} at frame {f}", c.name));
                }
            } else if d * 1e3 > worst_tr.0 {
                worst_tr = (d * 1e3, format!("{} at frame {f}", c.name));
            }
        }
    }
    eprintln!(
        "tight parity: max |dq| rotations {:.6} deg ({}), translations {:.6} mm ({})",
        worst_rot.0, worst_rot.1, worst_tr.0, worst_tr.1
    );
    // 0.02 degree / 0.02 mm: the parity criterion; OpenSim's own 1e-9 and 1e-11 runs
    // agree to 0.0005 degree, so this is 40x OpenSim's own convergence noise.
    assert!(
        worst_rot.0 <= 0.02,
        "rotations within 0.02 deg: {worst_rot:?}"
    );
    assert!(
        worst_tr.0 <= 0.02,
        "translations within 0.02 mm: {worst_tr:?}"
    );

    // Marker errors as OpenSim reports them.
    let Some(ref_err) = talus_testkit::shared_or_skip(
        "ik_opensim_parity",
        &format!("{REF_DIR}/subject01_tight_ik_marker_errors.sto"),
    ) else {
        return;
    };
    let re = talus_io::read_sto(&ref_err).expect("errors");
    let ours = res.ik.marker_error_table();
    assert_eq!(ours.labels, re.labels, "same columns as OpenSim");
    assert_eq!(ours.nrows(), re.nrows(), "same rows");
    let mut worst = [0.0f64; 3];
    for r in 0..re.nrows() {
        for c in 0..3 {
            let (a, b) = (ours.row(r)[c], re.row(r)[c]);
            worst[c] = worst[c].max((a - b).abs());
        }
    }
    eprintln!(
        "marker errors: max |diff| total {:.3e} m^2, RMS {:.3e} m, max {:.3e} m",
        worst[0], worst[1], worst[2]
    );
    // The file has 8 decimals; a 0.02 mm pose difference moves a marker error by < 0.05 mm.
    assert!(worst[1] < 5e-5, "RMS marker error within 0.05 mm");
    assert!(worst[2] < 5e-5, "max marker error within 0.05 mm");
    // total = sum e^2 over ~31 markers of ~2 cm: d(total) ~ 2 * 31 * 0.02 * 5e-5 = 6e-5 m^2.
    assert!(worst[0] < 1e-4, "total squared error within 1e-4 m^2");
}

#[test]
fn default_setup_objective_never_worse_than_opensim() {
    let Some(sp) = setup("subject01_Setup_IK.xml") else {
        return;
    };
    let Some(ref_mot) = talus_testkit::shared_or_skip(
        "ik_opensim_parity",
        &format!("{REF_DIR}/subject01_walk1_ik.mot"),
    ) else {
        return;
    };
    let flags = IkFlags {
        setup: Some(sp),
        out: Some(std::env::temp_dir().join("talus_ik_unused.mot")),
        ..IkFlags::default()
    };
    let job = job_from(&flags).expect("job");
    let res = compute(&job, false).expect("ik");
    let lm = talus_osim::load_model(&job.model).expect("model");
    let model = &lm.model;
    let trc = talus_io::read_trc(&job.markers)
        .expect("trc")
        .to_markers("walk1.trc")
        .expect("markers");
    let tasks = IkTasks::new(model, trc.labels(), &job.tasks).expect("tasks");
    let reference = talus_io::read_sto(&ref_mot).expect("reference");
    let rq = coordinates_from_table(model, &reference).expect("the reference matches the model");
    let mut ws = Workspace::new(model);
    let mut worse = 0;
    let mut best_gain = 0.0f64;
    for (f, qo) in rq.q.iter().enumerate() {
        let fi = res.ik.frames[f];
        let obs = tasks.observations(&trc, fi);
        let tg = tasks.coordinate_targets(model, fi);
        let ours = objective(model, &mut ws, &tasks, &obs, &tg, res.ik.q(f));
        let theirs = objective(model, &mut ws, &tasks, &obs, &tg, qo);
        best_gain = best_gain.max((theirs - ours) / theirs);
        // Relative 1e-9: the .mot's 8-decimal rounding of OpenSim's q changes its objective by
        // far less than this near an optimum (first-order term vanishes).
        if ours > theirs * (1.0 + 1e-9) {
            worse += 1;
            eprintln!("frame {f}: ours {ours:.12e} > OpenSim {theirs:.12e}");
        }
    }
    eprintln!("default setup: largest relative objective improvement over OpenSim {best_gain:.3e}");
    assert_eq!(worse, 0, "no frame with a larger objective than OpenSim's");
}
