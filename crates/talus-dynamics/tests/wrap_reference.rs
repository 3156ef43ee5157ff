//! Wrapped paths against OpenSim 4.6: lengths, lengthening speeds, current-path sizes and
//! moment arms from `tools/opensim_wrap_reference.py` (fixture `tests/fixtures/
//! wrap_reference.txt`), for the synthetic model `tests/fixtures/wrap_cases.osim` (made by the
//! same script: each wrap type, quadrant, method, range, several wraps, inactive objects) and
//! for arm26 (shared data; skipped when absent). Also OpenSim-independent truths: speed is
//! `dL/dt`, moment arms are `-dL/dq` (finite differences), and lengths are continuous as a path
//! starts and stops touching an object.

use std::collections::HashMap;
use std::path::PathBuf;

use talus_dynamics::{Workspace, path_geometry, path_kinematics, path_length};
use talus_model::{GeometryPath, Model};

fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures")
}

/// One path at one pose, as OpenSim gave it.
#[derive(Debug, Clone)]
struct Row {
    path: String,
    length: f64,
    speed: f64,
    n_current: usize,
    moment_arms: Vec<f64>,
}

#[derive(Debug, Clone)]
struct Pose {
    q: Vec<f64>,
    qd: Vec<f64>,
    rows: Vec<Row>,
}

#[derive(Debug, Clone)]
struct Block {
    label: String,
    model: String,
    coords: Vec<String>,
    poses: Vec<Pose>,
}

fn read_reference() -> Vec<Block> {
    let p = fixtures().join("wrap_reference.txt");
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let mut blocks: Vec<Block> = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        if line.starts_with('#') || line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split_whitespace().collect();
        let num = |s: &str| -> f64 {
            s.parse()
                .unwrap_or_else(|e| panic!("{}:{}: {s}: {e}", p.display(), ln + 1))
        };
        match f[0] {
            "model" => blocks.push(Block {
                label: f[1].into(),
                model: f[2].into(),
                coords: vec![],
                poses: vec![],
            }),
            "coords" => {
                blocks.last_mut().expect("model").coords =
                    f[1..].iter().map(|s| s.to_string()).collect()
            }
            // Scaling records are read by talus-tools' wrap scaling test.
            "paths" | "scale_factors" | "scaled_wrap" => {}
            "pose" => {
                let k = f.iter().position(|s| *s == "speeds").expect("speeds");
                blocks.last_mut().expect("model").poses.push(Pose {
                    q: f[1..k].iter().map(|s| num(s)).collect(),
                    qd: f[k + 1..].iter().map(|s| num(s)).collect(),
                    rows: vec![],
                });
            }
            "path" => {
                let pose = blocks
                    .last_mut()
                    .and_then(|b| b.poses.last_mut())
                    .expect("pose");
                pose.rows.push(Row {
                    path: f[1].into(),
                    length: num(f[2]),
                    speed: num(f[3]),
                    n_current: f[4].parse().expect("count"),
                    moment_arms: f[5..].iter().map(|s| num(s)).collect(),
                });
            }
            other => panic!("{}:{}: unknown record {other}", p.display(), ln + 1),
        }
    }
    blocks
}

fn load(block: &Block) -> Option<Model> {
    let path = if let Some(f) = block.model.strip_prefix("fixture:") {
        fixtures().join(f)
    } else if let Some(f) = block.model.strip_prefix("shared:") {
        talus_testkit::shared_or_skip(&block.label, f)?
    } else {
        panic!("model reference {}", block.model)
    };
    let loaded = talus_osim::load_model(&path).unwrap_or_else(|e| panic!("{e}"));
    // No wrap warnings for the supported types (all of these models' objects are).
    for w in &loaded.warnings {
        assert!(
            !w.element_type.starts_with("Wrap") && w.element_type != "PathWrap",
            "unexpected wrap warning: {w}"
        );
    }
    Some(loaded.model)
}

fn paths_of(model: &Model) -> HashMap<String, GeometryPath> {
    let mut m = HashMap::new();
    for a in model.actuators() {
        m.insert(a.name.clone(), a.path.clone());
    }
    for mu in model.muscles() {
        m.insert(mu.name.clone(), mu.path.clone());
    }
    m
}

/// The pose's q: defaults with the reference coordinates set.
fn q_of(model: &Model, coords: &[String], vals: &[f64]) -> Vec<f64> {
    let mut q = model.default_q();
    for (c, v) in coords.iter().zip(vals) {
        let id = model.find_coordinate(c).expect("coordinate");
        q[id.index()] = *v;
    }
    q
}

/// Worst differences of one model against OpenSim: (length, moment arm, speed) and where.
#[derive(Debug, Default)]
struct Worst {
    length: (f64, String),
    moment_arm: (f64, String),
    speed: (f64, String),
    count_mismatch: Vec<String>,
    nan_lengths: usize,
}

fn compare(block: &Block, model: &Model) -> Worst {
    let paths = paths_of(model);
    let mut ws = Workspace::new(model);
    let mut worst = Worst::default();
    for pose in &block.poses {
        let q = q_of(model, &block.coords, &pose.q);
        let qd = {
            let mut v = vec![0.0; model.nq()];
            for (c, x) in block.coords.iter().zip(&pose.qd) {
                v[model.find_coordinate(c).expect("coord").index()] = *x;
            }
            v
        };
        ws.update_positions(model, &q);
        for row in &pose.rows {
            let path = &paths[&row.path];
            let at = format!("{} {} at q {:?}", block.label, row.path, pose.q);
            let geom = path_geometry(model, &ws, path, &q);
            let pk = path_kinematics(model, &ws, path, &q, &qd);
            if geom.len() != row.n_current {
                worst
                    .count_mismatch
                    .push(format!("{at}: {} vs {}", geom.len(), row.n_current));
            }
            assert_eq!(pk.length, path_length(model, &ws, path, &q), "{at}");
            // OpenSim's length is NaN where its ellipsoid sampling misses the surface; talus
            // skips such samples (a finite length). Those rows check everything but length.
            if row.length.is_nan() {
                worst.nan_lengths += 1;
                assert!(pk.length.is_finite(), "{at}");
            } else {
                let dl = (pk.length - row.length).abs();
                if dl.is_nan() || dl > worst.length.0 {
                    worst.length = (dl, at.clone());
                }
            }
            let ds = (pk.speed - row.speed).abs();
            if ds.is_nan() || ds > worst.speed.0 {
                worst.speed = (ds, at.clone());
            }
            for (c, r) in block.coords.iter().zip(&row.moment_arms) {
                let id = model.find_coordinate(c).expect("coord");
                let d = (pk.moment_arms[id.index()] - r).abs();
                if d.is_nan() || d > worst.moment_arm.0 {
                    worst.moment_arm = (d, format!("{at} about {c}"));
                }
            }
        }
    }
    eprintln!("{}: {worst:?}", block.label);
    worst
}

#[test]
fn synthetic_wrap_cases_match_opensim() {
    let blocks = read_reference();
    let b = blocks.iter().find(|b| b.label == "cases").expect("cases");
    let model = load(b).expect("fixture model");
    let w = compare(b, &model);
    assert!(
        w.count_mismatch.is_empty(),
        "current path sizes: {:#?}",
        w.count_mismatch
    );
    // talus runs OpenSim's algorithm step by step, so the two differ by rounding only
    // (measured: 3e-16 m). The ellipsoid's iterations (a damped Newton stopped at a squared
    // residual of 1e-8, a 4x4 inverse computed differently) and the floors that count surface
    // segments could amplify rounding at a threshold, so allow 1e-10 m: still 1e4 times below
    // the 1e-6 m that any real difference in the algorithm gives.
    assert!(w.length.0 < 1e-10, "length: {:?}", w.length);
    // Moment arms (m per rad) and speeds (m/s) combine the same tangent points with unit
    // directions and lever arms below 0.5 m: 1e-9 (measured 2e-15).
    assert!(w.moment_arm.0 < 1e-9, "moment arm: {:?}", w.moment_arm);
    assert!(w.speed.0 < 1e-9, "speed: {:?}", w.speed);
    // Two poses of ell_minus_y, where OpenSim's length is NaN, are checked without length.
    assert_eq!(w.nan_lengths, 2);
}

#[test]
fn arm26_muscles_match_opensim() {
    let blocks = read_reference();
    let b = blocks.iter().find(|b| b.label == "arm26").expect("arm26");
    let Some(model) = load(b) else { return };
    let w = compare(b, &model);
    assert!(
        w.count_mismatch.is_empty(),
        "current path sizes: {:#?}",
        w.count_mismatch
    );
    // As for the synthetic cases (measured: 3e-16 m, 2e-15 m, 1e-15 m/s); TRIlong's three wraps
    // (two cylinders, one ellipsoid) also exercise OpenSim's multi-wrap rounds.
    assert!(w.length.0 < 1e-10, "length: {:?}", w.length);
    assert!(w.moment_arm.0 < 1e-9, "moment arm: {:?}", w.moment_arm);
    assert!(w.speed.0 < 1e-9, "speed: {:?}", w.speed);
    assert_eq!(w.nan_lengths, 0);
}

/// Central differences of the path length over the coordinates and along the speeds, per path:
/// the worst `|r + dL/dq|` and `|speed - dL/dt|` over the fixture's poses, skipping poses
/// where the path starts or stops touching an object within the step.
fn finite_differences(model: &Model, block: &Block) -> Vec<(String, f64, f64)> {
    let paths = paths_of(model);
    let mut ws = Workspace::new(model);
    let mut wp = Workspace::new(model);
    let h = 1e-6;
    let mut out: Vec<(String, f64, f64)> = Vec::new();
    let mut names: Vec<&String> = paths.keys().collect();
    names.sort();
    for name in names {
        let path = &paths[name];
        let (mut w_ma, mut w_sp) = (0.0f64, 0.0f64);
        for pose in &block.poses {
            let q = q_of(model, &block.coords, &pose.q);
            let qd: Vec<f64> = (0..model.nq())
                .map(|i| if i < 2 { [0.7, -0.4][i] } else { 0.0 })
                .collect();
            ws.update_positions(model, &q);
            let pk = path_kinematics(model, &ws, path, &q, &qd);
            let n0 = path_geometry(model, &ws, path, &q).len();
            let mut len_at = |dq: &[f64]| -> Option<f64> {
                let qp: Vec<f64> = q.iter().zip(dq).map(|(a, b)| a + b).collect();
                wp.update_positions(model, &qp);
                (path_geometry(model, &wp, path, &qp).len() == n0)
                    .then(|| path_length(model, &wp, path, &qp))
            };
            for k in 0..model.nq() {
                let mut dq = vec![0.0; model.nq()];
                dq[k] = h;
                let lp = len_at(&dq);
                dq[k] = -h;
                let lm = len_at(&dq);
                if let (Some(lp), Some(lm)) = (lp, lm) {
                    let fd = (lp - lm) / (2.0 * h);
                    w_ma = w_ma.max((pk.moment_arms[k] + fd).abs());
                }
            }
            let dq: Vec<f64> = qd.iter().map(|v| v * h).collect();
            let lp = len_at(&dq);
            let dq: Vec<f64> = qd.iter().map(|v| -v * h).collect();
            let lm = len_at(&dq);
            if let (Some(lp), Some(lm)) = (lp, lm) {
                w_sp = w_sp.max((pk.speed - (lp - lm) / (2.0 * h)).abs());
            }
        }
        out.push((name.clone(), w_ma, w_sp));
    }
    out
}

/// Where OpenSim's tangent points are exact tangents the generalized-force moment arm is
/// exactly `-dL/dq` and the speed `dL/dt`: spheres (closed-form tangents), paths that do not
/// wrap, and inactive objects. (Cylinders in 3D slide their tangent points by a heuristic,
/// ellipsoids iterate them to a residual of 1e-4 and sum chords of a sampled curve: there
/// OpenSim's moment arms, which talus reproduces to 1e-15, differ from `-dL/dq` by up to a few
/// 1e-5 m for cylinders and 1e-2 m for ellipsoids in these cases; see
/// `planar_cylinder_wraps_are_exact` for cylinders where the construction is exact.)
#[test]
fn sphere_moment_arms_and_speeds_are_length_derivatives() {
    let blocks = read_reference();
    let exact = [
        "sph_all",
        "sph_plus_y",
        "sph_minus_z",
        "inactive",
        "BICshort",
    ];
    let mut checked = 0;
    for b in &blocks {
        let Some(model) = load(b) else { continue };
        for (name, ma, sp) in finite_differences(&model, b) {
            eprintln!(
                "{} {name}: |r + dL/dq| {ma:.2e}  |v - dL/dt| {sp:.2e}",
                b.label
            );
            if exact.contains(&name.as_str()) {
                checked += 1;
                // Central differences with h = 1e-6: truncation h^2 L''' ~ 1e-12, rounding
                // 1e-16 / 1e-6 = 1e-10: 1e-8 m is far above both and far below any error.
                assert!(ma < 1e-8, "{name}: moment arm vs -dL/dq {ma:e}");
                assert!(sp < 1e-8, "{name}: speed vs dL/dt {sp:e}");
            }
        }
    }
    assert!(checked >= 4, "checked {checked} paths");
}

/// `cyl_range` wraps only between its 2nd and 3rd points (range 2 3), although its first
/// segment crosses the cylinder at some poses: with the range removed those poses wrap the
/// first segment instead.
#[test]
fn range_limits_the_wrapped_segments() {
    let blocks = read_reference();
    let b = blocks.iter().find(|b| b.label == "cases").expect("cases");
    let model = load(b).expect("fixture model");
    let path = paths_of(&model).remove("cyl_range").expect("cyl_range");
    assert_eq!(path.wraps[0].range, [2, 3]);
    let mut all = path.clone();
    all.wraps[0].range = [-1, -1];
    let mut ws = Workspace::new(&model);
    let (mut in_range, mut differs) = (0, 0);
    for pose in &b.poses {
        let q = q_of(&model, &b.coords, &pose.q);
        ws.update_positions(&model, &q);
        let g = path_geometry(&model, &ws, &path, &q);
        if g.len() == 5 {
            assert!(
                g[1].1.is_none() && g[2].1.is_some() && g[3].1.is_some(),
                "{q:?}"
            );
            in_range += 1;
        }
        let ga = path_geometry(&model, &ws, &all, &q);
        if ga.len() == 5 && ga[1].1.is_some() {
            assert!(g.len() == 3 || g[1].1.is_none(), "{q:?}");
            differs += 1;
        }
    }
    assert!(
        in_range > 0 && differs > 0,
        "{in_range} wrapped in range, {differs} outside"
    );
}

/// In 3D (the fixture's cylinder, sphere and ellipsoid on ground, sweeping q1): the length is
/// continuous where the path starts or stops touching the object.
#[test]
fn length_is_continuous_in_3d() {
    let blocks = read_reference();
    let b = blocks.iter().find(|b| b.label == "cases").expect("cases");
    let model = load(b).expect("fixture model");
    let paths = paths_of(&model);
    let mut ws = Workspace::new(&model);
    for name in [
        "cyl_all",
        "cyl_tilted",
        "sph_all",
        "ell_hybrid",
        "ell_midpoint",
    ] {
        let path = &paths[name];
        let n = 20000;
        let dq = 1.3 / n as f64;
        let mut prev: Option<(f64, usize)> = None;
        let (mut transitions, mut worst) = (0, 0.0f64);
        for i in 0..=n {
            let q = q_of(&model, &b.coords, &[-0.8 + dq * i as f64, 0.3]);
            ws.update_positions(&model, &q);
            let len = path_length(&model, &ws, path, &q);
            let k = path_geometry(&model, &ws, path, &q).len();
            if let Some((l0, k0)) = prev {
                worst = worst.max((len - l0).abs() / dq);
                transitions += (k != k0) as usize;
            }
            prev = Some((len, k));
        }
        eprintln!("{name}: {transitions} transitions, max |dL|/dq {worst:.3}");
        // No point is farther than 0.5 m from a joint axis: |dL/dq| < 0.5 m, so a jump shows
        // as a larger difference quotient.
        assert!(worst < 0.5, "{name}: jump, |dL|/dq = {worst}");
        assert!(
            transitions >= 1,
            "{name}: the sweep never starts or stops wrapping"
        );
    }
}
