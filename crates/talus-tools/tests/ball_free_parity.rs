//! A model with a FreeJoint and a BallJoint against OpenSim 4.6 (fixtures from
//! `tools/opensim_ball_free_reference.py` in `tests/fixtures/ball_free/`): OpenSim builds these
//! joints as Simbody's Ball and Free mobilizers, whose speeds are the angular (and linear)
//! velocity of M in F expressed in F.
//!
//! Checked: the inverse-dynamics kernel against `InverseDynamicsSolver` at random states;
//! `N(q)` and `N(q)^-1` against Simbody's `multiplyByN` / `multiplyByNInv`; path lengths and
//! moment arms against `computeMomentArm`; the whole ID run against `InverseDynamicsTool`
//! (with and without external loads); the `physical_speeds` option of the ID settings; and,
//! OpenSim-independent, the coordinate-space Jacobian IK uses against finite differences and
//! IK recovering the poses of synthetic markers.

use std::path::PathBuf;

use talus_dynamics::{
    Workspace, generalized_forces_to_dq, inverse_dynamics, path_kinematics,
    point_forces_to_generalized, point_jacobian_dq_into,
};
use talus_model::{GeometryPath, JointType, Mobilizer, Model, Vec3};
use talus_osim::setup::ExternalLoads;
use talus_testkit::max_rel_to_peak;
use talus_tools::IdSettings;
use talus_tools::id::{IdInput, IdOutput};
use talus_trial::{Loads, Series, Table};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/ball_free")
        .join(name)
}

fn model() -> Model {
    talus_osim::load_model(fixture("ball_free.osim"))
        .expect("ball_free.osim")
        .model
}

/// One `id` line: q, u, udot and OpenSim's generalized forces.
struct IdState {
    q: Vec<f64>,
    u: Vec<f64>,
    udot: Vec<f64>,
    tau: Vec<f64>,
}

/// One `nmap` line: q, v, N^-1 v and N v from Simbody.
struct NMap {
    q: Vec<f64>,
    v: Vec<f64>,
    n_inv_v: Vec<f64>,
    n_v: Vec<f64>,
}

/// One pose of the `arms` block: q and per path (length, moment arms).
struct ArmPose {
    q: Vec<f64>,
    paths: Vec<(String, f64, Vec<f64>)>,
}

struct Reference {
    coords: Vec<String>,
    id: Vec<IdState>,
    nmap: Vec<NMap>,
    arms: Vec<ArmPose>,
}

/// Splits `f` (after its keyword) at the given keywords into number groups.
fn groups(f: &[&str], keys: &[&str]) -> Vec<Vec<f64>> {
    let mut out = vec![Vec::new()];
    for s in f {
        if keys.contains(s) {
            out.push(Vec::new());
        } else {
            out.last_mut()
                .expect("group")
                .push(s.parse::<f64>().expect("number"));
        }
    }
    out
}

fn reference() -> Reference {
    let text = std::fs::read_to_string(fixture("ball_free_reference.txt")).expect("reference");
    let mut r = Reference {
        coords: vec![],
        id: vec![],
        nmap: vec![],
        arms: vec![],
    };
    for line in text.lines().filter(|l| !l.starts_with('#')) {
        let f: Vec<&str> = line.split_whitespace().collect();
        match f[0] {
            "coords" => r.coords = f[1..].iter().map(|s| s.to_string()).collect(),
            "id" => {
                let g = groups(&f[1..], &["u", "udot", "tau"]);
                r.id.push(IdState {
                    q: g[0].clone(),
                    u: g[1].clone(),
                    udot: g[2].clone(),
                    tau: g[3].clone(),
                });
            }
            "nmap" => {
                let g = groups(&f[1..], &["v", "ninv_v", "n_v"]);
                r.nmap.push(NMap {
                    q: g[0].clone(),
                    v: g[1].clone(),
                    n_inv_v: g[2].clone(),
                    n_v: g[3].clone(),
                });
            }
            "arms" => r.arms.push(ArmPose {
                q: groups(&f[1..], &[]).remove(0),
                paths: vec![],
            }),
            "arm" => {
                let nums = groups(&f[2..], &[]).remove(0);
                r.arms.last_mut().expect("arms").paths.push((
                    f[1].to_string(),
                    nums[0],
                    nums[1..].to_vec(),
                ));
            }
            "paths" => {}
            other => panic!("unknown record {other}"),
        }
    }
    assert_eq!((r.id.len(), r.nmap.len(), r.arms.len()), (20, 20, 20));
    r
}

fn path<'a>(m: &'a Model, name: &str) -> &'a GeometryPath {
    m.muscles()
        .iter()
        .find(|x| x.name == name)
        .map(|x| &x.path)
        .or_else(|| {
            m.actuators()
                .iter()
                .find(|x| x.name == name)
                .map(|x| &x.path)
        })
        .unwrap_or_else(|| panic!("path {name}"))
}

#[test]
fn joints_are_simbody_ball_and_free_mobilizers_in_opensims_order() {
    let m = model();
    let r = reference();
    let names: Vec<&str> = m.coordinates().iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, r.coords, "q order = Simbody's U order");
    let kinds: Vec<(JointType, Mobilizer)> = m
        .joints()
        .iter()
        .map(|j| (j.joint_type, j.mobilizer))
        .collect();
    assert_eq!(
        kinds,
        [
            (JointType::Free, Mobilizer::Free),
            (JointType::Ball, Mobilizer::Ball),
            (JointType::Pin, Mobilizer::FunctionBased),
        ]
    );
    assert_eq!(m.angular_velocity_joints().len(), 2);
}

#[test]
fn inverse_dynamics_equals_opensims_solver() {
    let m = model();
    let r = reference();
    let mut ws = Workspace::new(&m);
    let (mut ours, mut theirs) = (Vec::new(), Vec::new());
    for s in &r.id {
        ours.extend_from_slice(inverse_dynamics(&m, &mut ws, &s.q, &s.u, &s.udot, &[]));
        theirs.extend_from_slice(&s.tau);
    }
    // Same mechanics in two formulations (ground-frame spatial RNEA vs Simbody's body
    // frames): rounding only, ~1e-14 of the peak; 1e-9 as the task sets it.
    let err = max_rel_to_peak(&ours, &theirs, 1.0);
    eprintln!("InverseDynamicsSolver: {err:e} of peak");
    assert!(err < 1e-9, "generalized forces differ by {err:e} of peak");
}

#[test]
fn n_and_its_inverse_equal_simbodys() {
    let m = model();
    let r = reference();
    let n = m.nq();
    let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
    for s in &r.nmap {
        m.u_from_qdot(&s.q, &s.v, &mut a);
        m.qdot_from_u(&s.q, &s.v, &mut b);
        for k in 0..n {
            // Entries of N are at most 1/cos(1.2) ~ 2.8 and v is O(1): rounding ~1e-15.
            assert!((a[k] - s.n_inv_v[k]).abs() < 1e-13, "N^-1 v [{k}]");
            assert!((b[k] - s.n_v[k]).abs() < 1e-13, "N v [{k}]");
        }
    }
}

#[test]
fn moment_arms_equal_compute_moment_arm() {
    let m = model();
    let r = reference();
    let mut ws = Workspace::new(&m);
    let zero = vec![0.0; m.nq()];
    let mut worst = 0.0f64;
    for pose in &r.arms {
        ws.update_positions(&m, &pose.q);
        for (name, length, arms) in &pose.paths {
            let pk = path_kinematics(&m, &ws, path(&m, name), &pose.q, &zero);
            // Straight segments: the same sums of squares, rounding ~1e-16 m.
            assert!((pk.length - length).abs() < 1e-12, "{name} length");
            for (a, b) in pk.moment_arms.iter().zip(arms) {
                worst = worst.max((a - b).abs());
            }
        }
    }
    // computeMomentArm works in mobility space: the ball and free rotations' arms are
    // moments about F's axes. Rounding only; 1e-9 m as the task sets it.
    eprintln!("computeMomentArm: {worst:e} m");
    assert!(worst < 1e-9, "moment arms differ by {worst:e} m");
}

fn id_settings() -> IdSettings {
    IdSettings {
        lowpass_cutoff_hz: -1.0,
        ..Default::default()
    }
}

/// Each column of `ours` against OpenSim's ID output `file`, relative to the column's peak.
fn compare_with_opensim(ours: &IdOutput, file: &str) -> f64 {
    let theirs = talus_io::read_sto(fixture(file)).expect("OpenSim ID output");
    let tau = &ours.generalized_forces;
    assert_eq!(tau.labels, theirs.labels, "labels");
    assert_eq!(tau.nrows(), theirs.nrows(), "rows");
    let nc = theirs.ncols();
    let mut worst = 0.0f64;
    for c in 0..nc {
        let a: Vec<f64> = (0..tau.nrows()).map(|r| tau.row(r)[c]).collect();
        let b: Vec<f64> = (0..theirs.nrows())
            .map(|r| theirs.data[r * nc + c])
            .collect();
        worst = worst.max(max_rel_to_peak(&a, &b, 1.0));
    }
    worst
}

/// `talus_tools::id::run` on `coords` with `loads`.
fn run_id(m: &Model, coords: &Table, loads: &Loads, settings: &IdSettings) -> IdOutput {
    let input = IdInput {
        coordinates: coords,
        loads,
    };
    talus_tools::id::run(m, &input, settings).expect("id")
}

#[test]
fn id_run_equals_opensims_tool() {
    let m = model();
    let coords = talus_io::read_sto(fixture("ball_free_motion.mot")).expect("motion");
    let out = run_id(&m, &coords, &Loads::none(), &id_settings());
    // The tool writes 8 decimals (~5e-11 of these peaks); the interpolating spline equals
    // OpenSim's GCV search to ~1e-10: 1e-6 of peak as the task sets it.
    let err = compare_with_opensim(&out, "ball_free_id.sto");
    eprintln!("InverseDynamicsTool without loads: {err:e} of peak");
    assert!(err < 1e-6, "without loads: {err:e} of peak");

    let loads = ExternalLoads::read(fixture("ball_free_loads.xml")).expect("loads");
    let data = talus_io::read_sto(fixture("ball_free_loads.mot")).expect("load data");
    let loads = loads
        .to_loads(&data, "ball_free_loads.xml", "ball_free_loads.mot")
        .expect("loads");
    let out = run_id(&m, &coords, &loads, &id_settings());
    let err = compare_with_opensim(&out, "ball_free_id_loads.sto");
    eprintln!("InverseDynamicsTool with loads: {err:e} of peak");
    assert!(err < 1e-6, "with loads: {err:e} of peak");
}

#[test]
fn physical_speeds_feed_the_motions_angular_velocity() {
    let m = model();
    let coords = talus_io::read_sto(fixture("ball_free_motion.mot")).expect("motion");
    let physical = IdSettings {
        physical_speeds: true,
        ..id_settings()
    };
    let out = run_id(&m, &coords, &Loads::none(), &physical);
    let parity = run_id(&m, &coords, &Loads::none(), &id_settings());
    let tr = &out.trajectory;
    let (tau, tau_parity) = (&out.generalized_forces, &parity.generalized_forces);
    let mut ws = Workspace::new(&m);
    let n = m.nq();
    let (mut u, mut udot) = (vec![0.0; n], vec![0.0; n]);
    let mut differs = 0.0f64;
    for f in 0..tr.nframes() {
        let (q, qd, qdd) = (
            tr.q(f),
            tr.at(Series::Qd, f).expect("qd"),
            tr.at(Series::Qdd, f).expect("qdd"),
        );
        m.u_from_qdot(q, qd, &mut u);
        m.udot_from_qddot(q, qd, qdd, &mut udot);
        let want = inverse_dynamics(&m, &mut ws, q, &u, &udot, &[]);
        // The same kernel on the same numbers: equal bit for bit.
        assert_eq!(tau.row(f), want, "frame {f}");
        for k in 0..n {
            differs = differs.max((tau.row(f)[k] - tau_parity.row(f)[k]).abs());
        }
    }
    // The pelvis and hip rotate by ~0.5 rad: u and qd differ at O(1), so do the torques.
    assert!(differs > 1.0, "the option changes the result ({differs})");
}

/// Poses away from the Euler singularities (middle angles within +-1.2 rad).
fn poses(m: &Model) -> Vec<Vec<f64>> {
    (0..6)
        .map(|s| {
            (0..m.nq())
                .map(|k| 0.9 * ((k as f64 + 1.0) * 1.37 + s as f64 * 2.1).sin())
                .collect()
        })
        .collect()
}

#[test]
fn coordinate_space_jacobian_matches_finite_differences() {
    let m = model();
    let mut ws = Workspace::new(&m);
    let n = m.nq();
    let mut j = nalgebra::Matrix3xX::zeros(n);
    for q in poses(&m) {
        for mk in m.markers() {
            ws.update_positions(&m, &q);
            point_jacobian_dq_into(&m, &ws, mk.body, &mk.location, &mut j);
            for k in 0..n {
                let h = 1e-6;
                let mut qp = q.clone();
                qp[k] += h;
                ws.update_positions(&m, &qp);
                let xp = ws.point_position(mk.body, &mk.location);
                qp[k] -= 2.0 * h;
                ws.update_positions(&m, &qp);
                let xm = ws.point_position(mk.body, &mk.location);
                let fd = (xp - xm) / (2.0 * h);
                // Central differences, h = 1e-6 on metre-scale geometry: error ~1e-10.
                assert!(
                    (fd - j.column(k)).norm() < 1e-8,
                    "marker {} coordinate {k}: {fd:?} vs {:?}",
                    mk.name,
                    j.column(k)
                );
            }
        }
    }
}

#[test]
fn coordinate_space_gradient_is_jacobian_transpose() {
    // The static pose's gradient: N^-T J_u^T f = (dx/dq)^T f.
    let m = model();
    let mut ws = Workspace::new(&m);
    let n = m.nq();
    let mut j = nalgebra::Matrix3xX::zeros(n);
    for q in poses(&m) {
        ws.update_positions(&m, &q);
        let mut want = nalgebra::DVector::zeros(n);
        let mut forces = Vec::new();
        for (i, mk) in m.markers().iter().enumerate() {
            let f = Vec3::new((i as f64).sin(), 1.0, (i as f64 * 0.7).cos());
            point_jacobian_dq_into(&m, &ws, mk.body, &mk.location, &mut j);
            want += j.transpose() * f;
            forces.push((mk.body, ws.point_position(mk.body, &mk.location), f));
        }
        let mut tau = vec![0.0; n];
        point_forces_to_generalized(&m, &mut ws, forces, &mut tau);
        generalized_forces_to_dq(&m, &ws, &mut tau);
        for k in 0..n {
            // The same sums in another order: rounding only (values ~1).
            assert!((tau[k] - want[k]).abs() < 1e-12, "coordinate {k}");
        }
    }
}

/// Markers of the model at each pose (exact, by forward kinematics), as a trial at 100 Hz.
fn synthetic_trial(m: &Model, qs: &[Vec<f64>]) -> talus_trial::Markers {
    let mut ws = Workspace::new(m);
    let mut positions = Vec::with_capacity(qs.len() * m.markers().len());
    for q in qs {
        ws.update_positions(m, q);
        for mk in m.markers() {
            let p = ws.point_position(mk.body, &mk.location);
            positions.push([p.x, p.y, p.z]);
        }
    }
    talus_trial::Markers::new(
        m.markers().iter().map(|mk| mk.name.clone()).collect(),
        (0..qs.len()).map(|i| i as f64 / 100.0).collect(),
        positions,
    )
    .expect("markers")
}

/// Largest |a - b| over frames and coordinates.
fn worst(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| x.iter().zip(y).map(|(u, v)| (u - v).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn ik_recovers_the_poses_of_exact_markers() {
    use talus_tools::ik::{FrameSettings, IkInput, IkMethod, IkSettings, KalmanSettings};
    let m = model();
    let motion = talus_io::read_sto(fixture("ball_free_motion.mot")).expect("motion");
    let truth = talus_tools::coordinates_from_table(&m, &motion)
        .expect("the motion matches the model")
        .q;
    let trial = synthetic_trial(&m, &truth);
    let input = IkInput {
        markers: &trial,
        coordinates: None,
    };
    let start = IkSettings {
        frame: FrameSettings {
            initial_q: Some(truth[0].clone()),
            ..FrameSettings::default()
        },
        ..IkSettings::default()
    };
    let rows = |ik: &talus_tools::ik::IkOutput| -> Vec<Vec<f64>> {
        (0..ik.nframes()).map(|f| ik.q(f).to_vec()).collect()
    };
    let frame = talus_tools::ik::run(&m, &input, &start).expect("frame ik");
    let e_frame = worst(&rows(&frame), &truth);
    let kalman = IkSettings {
        method: IkMethod::Kalman,
        kalman: KalmanSettings {
            marker_noise: Some(1e-4),
            ..KalmanSettings::default()
        },
        ..start.clone()
    };
    let kal = talus_tools::ik::run(&m, &input, &kalman).expect("kalman ik");
    let e_kal = worst(&rows(&kal), &truth);
    let it_frame: usize = frame.per_frame.iter().map(|d| d.iterations).sum();
    let it_kal: usize = kal.per_frame.iter().map(|d| d.iterations).sum();
    eprintln!(
        "IK on exact markers: per-frame {e_frame:e} ({it_frame} iterations), Kalman {e_kal:e} \
         ({it_kal} iterations), rad or m"
    );
    // Exact markers, exact d(marker)/dq: Levenberg-Marquardt converges quadratically to
    // rounding (4e-14 here; with the mobility-space Jacobian it stalls at ~3e-7 after 12 times
    // the iterations), so 1e-9 separates the two.
    assert!(e_frame < 1e-9, "per-frame IK error {e_frame:e}");
    // The smoother lags the motion through its prior (~3e-4 here); its iterated EKF is
    // Gauss-Newton on the exact Jacobian: 2 iterations a frame on average (5.5 with the
    // mobility-space Jacobian).
    assert!(e_kal < 1e-3, "Kalman IK error {e_kal:e}");
    assert!(
        it_kal <= 3 * truth.len(),
        "{it_kal} IEKF iterations for {} frames",
        truth.len()
    );
}

#[test]
fn exported_model_keeps_the_mobilizers() {
    // write_osim writes BallJoint and FreeJoint (OpenSim 4.6 on the exported file gives the
    // reference forces to 6e-14 N m); read back, talus's dynamics are OpenSim's again.
    let m = model();
    let dir = std::env::temp_dir().join(format!("talus-ball-free-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let out = dir.join("exported.osim");
    talus_osim::write_osim(&m, &out).expect("export");
    let text = std::fs::read_to_string(&out).expect("exported file");
    let back = talus_osim::load_model(&out).expect("read back").model;
    std::fs::remove_dir_all(&dir).expect("clean up");
    assert!(text.contains("<FreeJoint name=\"ground_pelvis\">"));
    assert!(text.contains("<BallJoint name=\"hip\">"));
    let r = reference();
    let mut ws = Workspace::new(&back);
    let (mut ours, mut theirs) = (Vec::new(), Vec::new());
    for s in &r.id {
        ours.extend_from_slice(inverse_dynamics(&back, &mut ws, &s.q, &s.u, &s.udot, &[]));
        theirs.extend_from_slice(&s.tau);
    }
    // As inverse_dynamics_equals_opensims_solver (offsets read back to an ulp or two).
    let err = max_rel_to_peak(&ours, &theirs, 1.0);
    assert!(err < 1e-9, "exported model: {err:e} of peak");
}

#[test]
fn static_pose_recovers_a_known_pose() {
    // The scaling static pose (Simbody's Assembler: LBFGS on the analytic gradient in q, which
    // for the ball and free rotations is N^-T J_u^T f) on exact markers of a pose 0.3-0.5 rad
    // from the default.
    use talus_tools::ik::{IkTasks, TaskSpec};
    let m = model();
    let truth: Vec<f64> = (0..m.nq())
        .map(|k| 0.4 * ((k as f64 + 1.0) * 2.3).sin())
        .collect();
    let trc = synthetic_trial(&m, std::slice::from_ref(&truth));
    let tasks = IkTasks::new(&m, trc.labels(), &TaskSpec::default()).expect("tasks");
    let obs = tasks.observations(&trc, 0);
    let targets = tasks.coordinate_targets(&m, 0);
    let mut ws = Workspace::new(&m);
    let (pose, report) = talus_tools::scale::opensim_static_pose(
        &m,
        &mut ws,
        &tasks,
        &obs,
        &targets,
        &m.default_q(),
    )
    .expect("static pose");
    let err = pose
        .q
        .iter()
        .zip(&truth)
        .fold(0.0f64, |e, (a, b)| e.max((a - b).abs()));
    eprintln!(
        "static pose: {err:e} rad or m from the truth, {} iterations, {:?}",
        report.iterations, report.optimizer
    );
    assert!(report.converged(), "{:?}", report.optimizer);
    // The Assembler stops at accuracy 1e-4 (3e-4 rad from the truth here); with the
    // mobility-space gradient its line search fails 3e-2 away: 1e-3 separates the two.
    assert!(err < 1e-3, "static pose {err:e} from the truth");
}
