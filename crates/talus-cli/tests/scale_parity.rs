//! `talus scale` against OpenSim's ScaleTool on its own files (../shared/data/opensim):
//! the repository's Scale regression test (std_scale), Tutorial 5, and the toy ligament model.

use std::path::Path;

use talus_cli::scale_cmd::{compute, read_setup};
use talus_model::Model;
use talus_testkit::shared_or_skip;

/// Largest differences between two models, matched by name.
#[derive(Debug, Default)]
struct Diff {
    mass_rel: f64,
    com: f64,
    inertia_rel: f64,
    worst_inertia: String,
    joint_offset: f64,
    marker: f64,
    worst_marker: String,
    path_point: f64,
    resting_rel: f64,
    resting_abs: f64,
    fiber_rel: f64,
    markers_compared: usize,
}

fn compare(ours: &Model, reference: &Model) -> Diff {
    let mut d = Diff::default();
    for b in reference.bodies().iter().skip(1) {
        let o = ours.body(
            ours.find_body(&b.name)
                .unwrap_or_else(|| panic!("body {}", b.name)),
        );
        d.mass_rel = d
            .mass_rel
            .max((o.mass - b.mass).abs() / b.mass.abs().max(1e-300));
        d.com = d.com.max((o.com - b.com).abs().max());
        let scale = b.inertia.abs().max().max(1e-300);
        let r = (o.inertia - b.inertia).abs().max() / scale;
        if r > d.inertia_rel {
            d.worst_inertia = b.name.clone();
        }
        d.inertia_rel = d.inertia_rel.max(r);
    }
    for j in reference.joints() {
        let o = ours
            .joints()
            .iter()
            .find(|x| x.name == j.name)
            .unwrap_or_else(|| panic!("joint {}", j.name));
        d.joint_offset = d
            .joint_offset
            .max((o.parent_from_f.p - j.parent_from_f.p).abs().max())
            .max((o.child_from_m.p - j.child_from_m.p).abs().max());
    }
    for m in reference.markers() {
        let Some(id) = ours.find_marker(&m.name) else {
            panic!("marker {} missing", m.name)
        };
        let e = (ours.markers()[id.index()].location - m.location)
            .abs()
            .max();
        d.markers_compared += 1;
        if e > d.marker {
            d.marker = e;
            d.worst_marker = m.name.clone();
        }
    }
    let pts = |p: &talus_model::GeometryPath| -> Vec<talus_model::Vec3> {
        p.points
            .iter()
            .filter_map(|x| match x {
                talus_model::PathPoint::Fixed { location, .. }
                | talus_model::PathPoint::Conditional { location, .. } => Some(*location),
                _ => None,
            })
            .collect()
    };
    for m in reference.muscles() {
        let o = ours
            .muscles()
            .iter()
            .find(|x| x.name == m.name)
            .expect("muscle");
        for (a, b) in pts(&o.path).iter().zip(pts(&m.path)) {
            d.path_point = d.path_point.max((a - b).abs().max());
        }
        d.fiber_rel = d
            .fiber_rel
            .max((o.optimal_fiber_length - m.optimal_fiber_length).abs() / m.optimal_fiber_length)
            .max((o.tendon_slack_length - m.tendon_slack_length).abs() / m.tendon_slack_length);
    }
    for l in reference.ligaments() {
        let o = ours
            .ligaments()
            .iter()
            .find(|x| x.name == l.name)
            .expect("ligament");
        for (a, b) in pts(&o.path).iter().zip(pts(&l.path)) {
            d.path_point = d.path_point.max((a - b).abs().max());
        }
        d.resting_abs = d
            .resting_abs
            .max((o.resting_length - l.resting_length).abs());
        d.resting_rel = d
            .resting_rel
            .max((o.resting_length - l.resting_length).abs() / l.resting_length);
    }
    d
}

/// `(segment, factors)` of an OpenSim ScaleSet file.
fn read_scale_set(p: &Path) -> Vec<(String, [f64; 3])> {
    let text = std::fs::read_to_string(p).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    doc.descendants()
        .filter(|n| n.has_tag_name("Scale"))
        .map(|n| {
            let get = |t: &str| {
                n.children()
                    .find(|c| c.has_tag_name(t))
                    .and_then(|c| c.text())
                    .unwrap_or("")
                    .trim()
                    .to_string()
            };
            let v: Vec<f64> = get("scales")
                .split_whitespace()
                .map(|x| x.parse().unwrap())
                .collect();
            (get("segment"), [v[0], v[1], v[2]])
        })
        .collect()
}

fn run_case(
    test: &str,
    setup_rel: &str,
    std_model_rel: &str,
    std_scale_rel: Option<&str>,
    scaled_only_rel: Option<&str>,
) -> Option<(Diff, f64, f64)> {
    let setup = shared_or_skip(test, setup_rel)?;
    let std_model = shared_or_skip(test, std_model_rel)?;
    let job = read_setup(&setup).expect("setup");
    let (out, _warnings) = compute(&job, &setup, false).expect("scale");
    let reference = talus_osim::load_model(&std_model)
        .expect("reference model")
        .model;
    let d = compare(out.model(), &reference);
    let mut sf = 0.0f64;
    if let Some(rel) = std_scale_rel {
        let p = shared_or_skip(test, rel)?;
        for (seg, f) in read_scale_set(&p) {
            if let Some(ours) = out.factors.factors.get(&seg) {
                for k in 0..3 {
                    if (ours[k] - f[k]).abs() > sf {
                        eprintln!("{test}: segment {seg}: ours {} reference {}", ours[k], f[k]);
                    }
                    sf = sf.max((ours[k] - f[k]).abs());
                }
            } else if !seg.ends_with("_offset") {
                panic!("segment {seg} has no factor");
            }
        }
    }
    // Markers before placement (OpenSim's ModelScaler output), when a reference is given.
    let mut pre = 0.0;
    if let Some(rel) = scaled_only_rel {
        let p = shared_or_skip(test, rel)?;
        let r = talus_osim::load_model(&p)
            .expect("scaled-only reference")
            .model;
        pre = compare(&out.scaled, &r).marker;
    }
    eprintln!("{test}: {d:?}, scale factors max |diff| {sf:e}, scaled-only markers {pre:e} m");
    Some((d, sf, pre))
}

#[test]
fn std_scale_matches_opensim_standard() {
    let Some((d, sf, pre)) = run_case(
        "std_scale_matches_opensim_standard",
        "data/opensim/subject01_gait2354/std_scale/subject01_Setup_Scale.xml",
        "data/opensim/subject01_gait2354/std_scale/std_subject01_simbody.osim",
        Some("data/opensim/subject01_gait2354/std_scale/std_subject01_scaleSet_applied.xml"),
        Some("data/opensim/reference/subject01_gait2354/std_scale/subject01_scaledOnly.osim"),
    ) else {
        return;
    };
    // Tolerances of issue 5; OpenSim reproduces its own standard to 5e-6 in factors and 5e-7 m.
    assert!(sf < 1e-5, "scale factors {sf}");
    assert!(d.joint_offset < 1e-5, "joint offsets {}", d.joint_offset);
    // Scaled markers before placement; placed markers: std_scale_placed_markers_match_opensim
    // and std_scale_placement_at_opensim_pose.
    assert!(pre < 1e-5, "scaled markers {pre}");
    assert!(d.mass_rel < 1e-9, "mass {}", d.mass_rel);
    assert!(d.inertia_rel < 1e-5, "inertia {}", d.inertia_rel);
}

#[test]
fn tutorial5_matches_opensim_4_6() {
    let Some((d, sf, pre)) = run_case(
        "tutorial5_matches_opensim_4_6",
        "data/opensim/subject01_gait2354/gait2354_Setup_Scale.xml",
        "data/opensim/reference/subject01_gait2354/subject01_simbody.osim",
        Some("data/opensim/reference/subject01_gait2354/subject01_scaleSet_applied.xml"),
        Some("data/opensim/reference/subject01_gait2354/subject01_scaledOnly.osim"),
    ) else {
        return;
    };
    assert!(sf < 1e-5, "scale factors {sf}");
    assert!(d.joint_offset < 1e-5, "joint offsets {}", d.joint_offset);
    // 1e-5 m before placement
    assert!(pre < 1e-5, "scaled markers {pre}");
    // Placed markers: 0.1 mm (issue 5). The static pose stops where OpenSim's LBFGS stops
    // (tutorial5_static_pose_stops_where_opensim_stops); measured 6.6e-6 m (Top.Head).
    assert!(
        d.marker < 1e-4,
        "placed markers {} ({})",
        d.marker,
        d.worst_marker
    );
    assert!(d.mass_rel < 1e-9, "mass {}", d.mass_rel);
    assert!(d.inertia_rel < 1e-5, "inertia {}", d.inertia_rel);
}

#[test]
fn toy_ligament_resting_lengths_match_opensim() {
    let Some((d, _, _)) = run_case(
        "toy_ligament_resting_lengths_match_opensim",
        "data/opensim/toy_ligament/toyLigamentModel_Setup_Scale.xml",
        "data/opensim/toy_ligament/std_toyLigamentModelScaled.osim",
        None,
        None,
    ) else {
        return;
    };
    // 1e-9 m (issue 5); the standard is written with ~15 significant digits
    assert!(d.resting_abs < 1e-9, "resting lengths {}", d.resting_abs);
    assert!(d.path_point < 1e-12, "path points {}", d.path_point);
    assert!(d.mass_rel < 1e-9, "mass {}", d.mass_rel);
    assert!(d.inertia_rel < 1e-9, "inertia {}", d.inertia_rel);
    assert!(d.joint_offset < 1e-12, "joint offsets {}", d.joint_offset);
}

/// The converged static pose (`--converged`) is at least as good as OpenSim's (its
/// assembler stops at accuracy 1e-4), measured with OpenSim's IK objective on the same
/// targets.
#[test]
fn tutorial5_static_pose_objective_not_above_opensim() {
    let test = "tutorial5_static_pose_objective_not_above_opensim";
    let Some(setup) = shared_or_skip(
        test,
        "data/opensim/subject01_gait2354/gait2354_Setup_Scale.xml",
    ) else {
        return;
    };
    let Some(mot) = shared_or_skip(
        test,
        "data/opensim/reference/subject01_gait2354/subject01_static_output.mot",
    ) else {
        return;
    };
    let mut job = read_setup(&setup).expect("setup");
    job.settings.placer.as_mut().expect("placer").pose_solver =
        talus_tools::scale::PoseSolver::Converged;
    let (out, _) = compute(&job, &setup, false).expect("scale");
    let placer = job.settings.placer.clone().expect("placer");
    let trc = talus_io::read_trc(job.placer_marker_file.as_ref().unwrap())
        .unwrap()
        .to_markers("static.trc")
        .unwrap();
    let (_, _, target) = talus_tools::scale::static_targets(&trc, placer.time_range).unwrap();
    let sp = talus_tools::scale::static_pose_problem(&out.scaled, &trc, &placer, &target).unwrap();
    let table = talus_io::read_sto(&mot).unwrap();
    let mut q_os = vec![f64::NAN; sp.model.nq()];
    for (c, coord) in sp.model.coordinates().iter().enumerate() {
        let j = &sp.model.joints()[coord.joint.index()].name;
        let col = table
            .column(&format!("/jointset/{j}/{}/value", coord.name))
            .expect("column");
        q_os[c] = col[0];
    }
    let mut ws = talus_dynamics::Workspace::new(&sp.model);
    let f_os =
        talus_tools::ik::objective(&sp.model, &mut ws, &sp.tasks, &sp.obs, &sp.targets, &q_os);
    let pl = out.placement.as_ref().unwrap();
    let f_us =
        talus_tools::ik::objective(&sp.model, &mut ws, &sp.tasks, &sp.obs, &sp.targets, &pl.q);
    let dq =
        pl.q.iter()
            .zip(&q_os)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
    eprintln!("{test}: objective talus {f_us:e}, OpenSim {f_os:e}; max |dq| {dq:e}");
    // relative 1e-12: a minimiser's value may not exceed another point's beyond rounding
    assert!(
        f_us <= f_os * (1.0 + 1e-12),
        "talus {f_us} > OpenSim {f_os}"
    );
}

/// OpenSim's static pose from a states `.mot` (values by `/jointset/<joint>/<coord>/value`).
fn opensim_pose(model: &Model, mot: &Path) -> Vec<f64> {
    let table = talus_io::read_sto(mot).unwrap();
    model
        .coordinates()
        .iter()
        .map(|c| {
            let j = &model.joints()[c.joint.index()].name;
            table
                .column(&format!("/jointset/{j}/{}/value", c.name))
                .expect("column")[0]
        })
        .collect()
}

/// Marker placement itself (frame averaging, marker deletion, moving onto the averaged
/// experimental markers) equals OpenSim's once both use the same static pose: markers at
/// OpenSim's pose against OpenSim's placed model.
fn placement_at_opensim_pose(
    test: &str,
    setup_rel: &str,
    mot_rel: &str,
    std_rel: &str,
) -> Option<f64> {
    let setup = shared_or_skip(test, setup_rel)?;
    let mot = shared_or_skip(test, mot_rel)?;
    let std_model = shared_or_skip(test, std_rel)?;
    let job = read_setup(&setup).expect("setup");
    let (out, _) = compute(&job, &setup, false).expect("scale");
    let placer = job.settings.placer.clone().expect("placer");
    let trc = talus_io::read_trc(job.placer_marker_file.as_ref().unwrap())
        .unwrap()
        .to_markers("static.trc")
        .unwrap();
    let q = opensim_pose(&out.scaled, &mot);
    let pl = talus_tools::scale::place_markers_at(&out.scaled, &trc, &placer, Some(&q)).unwrap();
    let reference = talus_osim::load_model(&std_model).unwrap().model;
    let d = compare(&pl.model, &reference);
    eprintln!(
        "{test}: markers at OpenSim's pose: {} compared, max {:e} m ({})",
        d.markers_compared, d.marker, d.worst_marker
    );
    assert_eq!(
        pl.model.markers().len(),
        reference.markers().len(),
        "same markers kept"
    );
    Some(d.marker)
}

#[test]
fn tutorial5_placement_at_opensim_pose() {
    let Some(e) = placement_at_opensim_pose(
        "tutorial5_placement_at_opensim_pose",
        "data/opensim/subject01_gait2354/gait2354_Setup_Scale.xml",
        "data/opensim/reference/subject01_gait2354/subject01_static_output.mot",
        "data/opensim/reference/subject01_gait2354/subject01_simbody.osim",
    ) else {
        return;
    };
    // 1e-6 m: the .mot stores the pose with 8 decimals (5e-9 rad), times lever arms < 1 m
    assert!(e < 1e-6, "marker locations {e}");
}

#[test]
fn std_scale_placement_at_opensim_pose() {
    let Some(e) = placement_at_opensim_pose(
        "std_scale_placement_at_opensim_pose",
        "data/opensim/subject01_gait2354/std_scale/subject01_Setup_Scale.xml",
        "data/opensim/reference/subject01_gait2354/std_scale/subject01_static_output.mot",
        "data/opensim/subject01_gait2354/std_scale/std_subject01_simbody.osim",
    ) else {
        return;
    };
    // 1e-5 m (issue 5); OpenSim 4.6 itself is within 5e-7 m of this standard
    assert!(e < 1e-5, "marker locations {e}");
}

/// OpenSim's static pose at full precision and its Assembler counters, from a fixture made
/// by tools/opensim_static_pose.py (OpenSim 4.6): `(name, value)` pairs, cost, gradient
/// evaluations.
fn opensim_static_fixture(name: &str) -> (Vec<(String, f64)>, f64, usize) {
    let p = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/").to_string() + name;
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{p}: {e}"));
    let (mut q, mut cost, mut grads) = (Vec::new(), f64::NAN, 0);
    for line in text.lines() {
        let mut it = line.split_whitespace();
        match (it.next(), it.next()) {
            (Some("#cost"), Some(v)) => cost = v.parse().unwrap(),
            (Some("#grad_evals"), Some(v)) => grads = v.parse().unwrap(),
            (Some(k), Some(v)) if !k.starts_with('#') => {
                q.push((k.to_string(), v.parse().unwrap()))
            }
            _ => {}
        }
    }
    (q, cost, grads)
}

/// The default static pose solver stops where OpenSim 4.6's does (Simbody's LBFGS from the
/// default pose, accuracy 1e-4): about the same number of gradient evaluations, the same goal
/// and pose up to rounding amplification.
///
/// Measured (2026-08, OpenSim 4.6): OpenSim 125 gradient evaluations, goal
/// 2.0165725676491364e-4; talus 126 evaluations (112 iterations), goal 2.0165725378e-4, max
/// |dq| 9.4e-6 rad; the fully converged goal is 2.01592e-4 with |dq| up to 0.010 rad. The
/// remaining difference is rounding, amplified by the path: scaling every observation by
/// (1 + 2e-16) changes talus' own run to 125 evaluations and moves its pose by 3.0e-6 rad,
/// so bit-exact agreement would need Simbody's exact floating-point operation order (its
/// gradient by spatial forces, its BLAS dot products, mm -> m after averaging).
#[test]
fn tutorial5_static_pose_stops_where_opensim_stops() {
    let test = "tutorial5_static_pose_stops_where_opensim_stops";
    let Some((res, rep, cost_os, grads_os, dq)) = static_pose_against_opensim(
        test,
        "data/opensim/subject01_gait2354/gait2354_Setup_Scale.xml",
        "tutorial5_static_pose_opensim.txt",
    ) else {
        return;
    };
    let goal = res.objective / 2.0; // Simbody's goal is half the IK objective
    eprintln!(
        "{test}: talus {} iterations, {} evaluations, goal {goal:.17e}; OpenSim {grads_os} gradient evaluations, goal {cost_os:.17e}; max |dq| {dq:e}",
        rep.iterations, rep.evaluations
    );
    // Simbody evaluates the gradient once at the start and once per line-search trial. +-2:
    // a 2e-16 relative change of the inputs shifts the count by 1 (see above); a different
    // algorithm (e.g. the converged solve, or LBFGS with another history or tolerance) is
    // tens of evaluations away.
    assert!(
        rep.evaluations.abs_diff(grads_os) <= 2,
        "gradient evaluations {} vs OpenSim {grads_os}",
        rep.evaluations
    );
    // 1e-7 relative on the goal: the converged goal is 3.2e-4 relative lower, rounding
    // amplification measured at 1.5e-8.
    assert!(
        (goal - cost_os).abs() <= 1e-7 * cost_os,
        "goal {goal} vs {cost_os}"
    );
    // 5e-5 rad: half the 0.1 mm marker target over lever arms up to 1 m; the converged pose
    // is 0.010 rad away, rounding amplification measured at 9.4e-6 rad.
    assert!(dq < 5e-5, "pose {dq}");
}

/// std_scale end to end: placed markers within 1e-5 m of std_subject01_simbody.osim (issue 5).
///
/// Every coordinate of std_scale/gait2354_simbody.osim is `clamped`, so OpenSim's
/// AssemblySolver restricts each q to its range and Simbody's `Optimizer` picks LBFGS-B;
/// talus reproduces it (`talus_optim::lbfgsb`, checked against Simbody's own
/// lbfgsb.cpp in talus-optim/tests/lbfgsb_reference.rs), so the static pose stops where
/// OpenSim's does (std_scale_static_pose_stops_where_opensim_stops) and the markers are placed
/// from it. Placement itself is exact at OpenSim's pose (std_scale_placement_at_opensim_pose).
/// Measured: 39 markers, max 5.0e-7 m (L.Midfoot.Lat), the same as at OpenSim's pose (the
/// standard's own precision); the converged pose was 8.8 mm (Top.Head) away.
#[test]
fn std_scale_placed_markers_match_opensim() {
    let Some((d, _, _)) = run_case(
        "std_scale_placed_markers_match_opensim",
        "data/opensim/subject01_gait2354/std_scale/subject01_Setup_Scale.xml",
        "data/opensim/subject01_gait2354/std_scale/std_subject01_simbody.osim",
        None,
        None,
    ) else {
        return;
    };
    eprintln!(
        "std_scale_placed_markers_match_opensim: {} markers, max {:e} m ({})",
        d.markers_compared, d.marker, d.worst_marker
    );
    // 1e-5 m (issue 5)
    assert!(
        d.marker < 1e-5,
        "placed markers {} ({})",
        d.marker,
        d.worst_marker
    );
}

/// The std_scale static pose stops where OpenSim 4.6's does: Simbody's LBFGS-B (every
/// coordinate is clamped) from the default pose at accuracy 1e-4, with the same number of
/// gradient evaluations, the same goal and the same pose up to rounding amplification
/// (fixture std_scale_static_pose_opensim.txt, made by tools/opensim_static_pose.py).
///
/// Measured (OpenSim 4.6): OpenSim 55 gradient evaluations, goal 2.0127371817e-4; talus 55
/// evaluations (51 iterations, stopped by the scaled projected-gradient test), goal
/// 2.0127371806e-4 (5.6e-10 relative), max |dq| 1.2e-8 rad. The fully converged pose has goal
/// 2.01225e-4 (2.4e-4 relative lower) and is 0.011 rad away. Scaling every observation by
/// (1 +- 2e-16 .. 1e-14) keeps talus at 55 evaluations and moves its goal by up to 9.7e-10
/// relative and its pose by up to 9e-9 rad: the remaining difference is rounding (Simbody's
/// kinematics and OpenBLAS's dot products against ours).
#[test]
fn std_scale_static_pose_stops_where_opensim_stops() {
    let test = "std_scale_static_pose_stops_where_opensim_stops";
    let Some((res, rep, cost_os, grads_os, dq)) = static_pose_against_opensim(
        test,
        "data/opensim/subject01_gait2354/std_scale/subject01_Setup_Scale.xml",
        "std_scale_static_pose_opensim.txt",
    ) else {
        return;
    };
    assert!(
        matches!(
            rep.optimizer,
            talus_tools::scale::AssemblerOptimizer::Lbfgsb(_)
        ),
        "clamped coordinates: LBFGS-B expected, {:?}",
        rep.optimizer
    );
    let goal = res.objective / 2.0; // Simbody's goal is half the IK objective
    eprintln!(
        "{test}: talus {:?}, {} iterations, {} evaluations, goal {goal:.17e}; OpenSim {grads_os} gradient evaluations, goal {cost_os:.17e}; max |dq| {dq:e}",
        rep.optimizer, rep.iterations, rep.evaluations
    );
    // Simbody evaluates the gradient once per FG request of L-BFGS-B (nfgv). +-1: a rounding
    // difference could move one line search by a trial (none seen under the perturbations
    // above); LBFGS or other settings stop elsewhere.
    assert!(
        rep.evaluations.abs_diff(grads_os) <= 1,
        "gradient evaluations {} vs OpenSim {grads_os}",
        rep.evaluations
    );
    // 1e-8 relative on the goal: ten times the rounding amplification measured above; the
    // converged goal is 2.4e-4 relative lower.
    assert!(
        (goal - cost_os).abs() <= 1e-8 * cost_os,
        "goal {goal} vs {cost_os}"
    );
    // 1e-5 rad: a tenth of the 1e-5 m marker target over lever arms up to 1 m (rounding
    // moves the pose by ~1e-8 rad, the converged pose is 0.011 rad away).
    assert!(dq < 1e-5, "pose {dq}");
}

/// The static pose of `setup_rel` (under the shared data) as OpenSim's MarkerPlacer solves it
/// (`opensim_static_pose` on the scaled model and the averaged static trial), OpenSim's goal
/// and gradient-evaluation count from the committed fixture `fixture`, and the largest
/// coordinate difference between the two poses. `None` (skip) without the shared data.
#[allow(clippy::type_complexity)]
fn static_pose_against_opensim(
    test: &str,
    setup_rel: &str,
    fixture: &str,
) -> Option<(
    talus_tools::ik::FrameResult,
    talus_tools::scale::StaticPoseReport,
    f64,
    usize,
    f64,
)> {
    let setup = shared_or_skip(test, setup_rel)?;
    let job = read_setup(&setup).expect("setup");
    let (out, _) = compute(&job, &setup, false).expect("scale");
    let placer = job.settings.placer.clone().expect("placer");
    let trc = talus_io::read_trc(job.placer_marker_file.as_ref().unwrap())
        .unwrap()
        .to_markers("static.trc")
        .unwrap();
    let (_, _, target) = talus_tools::scale::static_targets(&trc, placer.time_range).unwrap();
    let sp = talus_tools::scale::static_pose_problem(&out.scaled, &trc, &placer, &target).unwrap();
    let mut ws = talus_dynamics::Workspace::new(&sp.model);
    let q0 = talus_tools::scale::default_pose(&sp.model);
    let (res, rep) = talus_tools::scale::opensim_static_pose(
        &sp.model,
        &mut ws,
        &sp.tasks,
        &sp.obs,
        &sp.targets,
        &q0,
    )
    .expect("OpenSim's optimizer applies: no locked or coupled coordinate");
    let (q_os, cost_os, grads_os) = opensim_static_fixture(fixture);
    let mut dq = 0.0f64;
    for (name, v) in &q_os {
        let c = sp.model.find_coordinate(name).expect("coordinate");
        dq = dq.max((res.q[c.index()] - v).abs());
    }
    Some((res, rep, cost_os, grads_os, dq))
}
