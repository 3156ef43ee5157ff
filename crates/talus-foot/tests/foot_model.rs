//! The foot model's Show items: counts, parameters tied to the thesis tables, the ligament law,
//! geometry against the KUL generic model, moment arms, inertias, masses, axes, mirror signs.

use std::collections::HashMap;

use talus_dynamics::{Workspace, ligament_tension, path_kinematics, path_length};
use talus_foot::{Dof, FootOptions, LawChoice, Sides, YieldRegion};
use talus_model::{LigamentLaw, Model, Vec3};

const FOOT: [&str; 5] = ["talus", "calcn", "midfoot", "forefoot", "toes"];

fn model(dof: Dof) -> Model {
    talus_foot::build_foot(&FootOptions::with_dof(dof)).unwrap()
}

fn foot_coords(m: &Model, s: &str) -> Vec<usize> {
    m.coordinates()
        .iter()
        .enumerate()
        .filter(|(_, c)| c.name.ends_with(&format!("_{s}")) && !c.name.starts_with("shank_"))
        .map(|(i, _)| i)
        .collect()
}

/// Reads a CSV of the shared tables: header -> column, rows.
fn read_csv(p: &std::path::Path) -> Vec<HashMap<String, String>> {
    let text = std::fs::read_to_string(p).unwrap();
    let mut lines = text.lines();
    let head: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            head.iter()
                .cloned()
                .zip(l.split(',').map(str::to_string))
                .collect()
        })
        .collect()
}

#[test]
fn counts_per_side() {
    for (dof, n) in [(Dof::Eight, 8), (Dof::Fifteen, 15)] {
        let m = model(dof);
        for s in ["r", "l"] {
            for seg in FOOT {
                assert!(m.find_body(&format!("{seg}_{s}")).is_some(), "{seg}_{s}");
            }
            assert_eq!(foot_coords(&m, s).len(), n, "{dof:?} {s}");
            let suffix = format!("_{s}");
            assert_eq!(
                m.actuators()
                    .iter()
                    .filter(|a| a.name.ends_with(&suffix))
                    .count(),
                30
            );
            assert_eq!(
                m.ligaments()
                    .iter()
                    .filter(|a| a.name.ends_with(&suffix))
                    .count(),
                36
            );
            // At least three non-collinear markers on shank, calcaneus, midfoot, forefoot, toes
            // (and talus for 15 DOF, thesis 3.4.1).
            let mut segs = vec!["tibia", "calcn", "midfoot", "forefoot", "toes"];
            if dof == Dof::Fifteen {
                segs.push("talus");
            }
            for seg in segs {
                let b = m.find_body(&format!("{seg}_{s}")).unwrap();
                let p: Vec<Vec3> = m
                    .markers()
                    .iter()
                    .filter(|k| k.body == b)
                    .map(|k| k.location)
                    .collect();
                assert!(p.len() >= 3, "{seg}_{s}: {} markers", p.len());
                // Non-collinear: some triple spans an area > 1 cm^2 / 2 (m^2 units: 5e-5).
                let mut best = 0.0f64;
                for i in 0..p.len() {
                    for j in i + 1..p.len() {
                        for k in j + 1..p.len() {
                            best = best.max((p[j] - p[i]).cross(&(p[k] - p[i])).norm() / 2.0);
                        }
                    }
                }
                assert!(
                    best > 5e-5,
                    "{seg}_{s}: markers nearly collinear ({best:e} m^2)"
                );
            }
        }
    }
}

/// The elements whose KUL path is rebuilt at the metatarsal heads (`data/rerouted_paths.csv`).
fn rerouted_names() -> Vec<String> {
    let def = talus_foot::data::Definition::load().unwrap();
    def.rerouted
        .iter()
        .map(|r| r.str("name").unwrap().to_string())
        .collect()
}

#[test]
fn parameters_tied_to_thesis_tables() {
    let Some(lp) = talus_testkit::shared_or_skip(
        "parameters_tied_to_thesis_tables",
        "spec/tables/ligaments.csv",
    ) else {
        return;
    };
    let ligs = read_csv(&lp);
    let muscles = read_csv(&lp.with_file_name("intrinsic_muscles.csv"));
    let def = talus_foot::data::Definition::load().unwrap();
    let rerouted = rerouted_names();
    let m = model(Dof::Eight);
    assert_eq!(def.ligaments.rows.len(), ligs.len());
    for r in def.ligaments.iter() {
        let line: usize = r.str("thesis_csv_line").unwrap().parse().unwrap();
        let t = &ligs[line - 2];
        assert_eq!(t["name"], r.str("name").unwrap());
        let num = |k: &str| t[k].parse::<f64>().unwrap();
        let lig = m
            .ligaments()
            .iter()
            .find(|l| l.name == format!("{}_r", t["name"]))
            .unwrap();
        let LigamentLaw::Polynomial {
            nominal_force,
            nominal_strain,
            a0,
            a1,
            beyond,
        } = lig.law.clone()
        else {
            panic!("{}: default law should be the polynomial", lig.name)
        };
        // Exact: the numbers are copied from the table, not recomputed.
        assert_eq!(nominal_force, num("nominal_force_N"), "{}", lig.name);
        assert_eq!(nominal_strain, num("nominal_strain"), "{}", lig.name);
        assert_eq!(a0, num("relative_initial_stiffness"), "{}", lig.name);
        assert_eq!(a1, num("relative_nominal_stiffness"), "{}", lig.name);
        assert_eq!(beyond, YieldRegion::Plateau);
        // Resting length: the KUL generic value, ~0.87 x the thesis (scaled-subject) value. The
        // thesis prints L0 to 1 mm, so an 8 mm ligament's ratio scatters by +-6 %: band 0.80-0.95
        // (a thesis L0 would give 1.0).
        if rerouted.iter().any(|n| format!("{n}_r") == lig.name) {
            continue; // windlass band: L0 keeps the KUL neutral strain (geometry test)
        }
        let ratio = lig.resting_length / num("resting_length_m");
        assert!(
            (0.80..=0.95).contains(&ratio),
            "{}: L0 ratio {ratio}",
            lig.name
        );
    }
    let by_name: HashMap<&str, &HashMap<String, String>> =
        muscles.iter().map(|r| (r["name"].as_str(), r)).collect();
    for r in def.muscles.iter() {
        let t = by_name[r.str("thesis_name").unwrap()];
        let a = m
            .actuators()
            .iter()
            .find(|a| a.name == format!("{}_r", r.str("name").unwrap()))
            .unwrap();
        // Exact copy of Table A.1's force.
        assert_eq!(
            a.optimal_force,
            t["isometric_force_N"].parse::<f64>().unwrap(),
            "{}",
            a.name
        );
    }
}

#[test]
fn ligament_law_properties() {
    for yr in [YieldRegion::Plateau, YieldRegion::Linear] {
        let mut o = FootOptions::with_dof(Dof::Eight);
        o.yield_region = yr;
        let m = talus_foot::build_foot(&o).unwrap();
        for l in m.ligaments() {
            let LigamentLaw::Polynomial {
                nominal_force: f,
                nominal_strain: e,
                a0,
                a1,
                ..
            } = l.law
            else {
                panic!()
            };
            let l0 = l.resting_length;
            let t = |eps: f64| ligament_tension(l, l0 * (1.0 + eps));
            // F(eps_nom) = F_nom to round-off.
            assert!((t(e) - f).abs() <= 1e-12 * f, "{}", l.name);
            // Zero at and below the resting length.
            assert_eq!(ligament_tension(l, l0), 0.0);
            assert_eq!(ligament_tension(l, 0.9 * l0), 0.0);
            // Slopes by one-sided differences (step 1e-7 eps_nom: truncation ~1e-7 relative).
            let h = 1e-7 * e;
            let s0 = t(h) / h;
            let s1 = (t(e) - t(e - h)) / h;
            assert!(
                (s0 - a0 * f / e).abs() <= 1e-5 * (a0 * f / e).max(f / e),
                "{}: slope at 0 {s0}",
                l.name
            );
            assert!(
                (s1 - a1 * f / e).abs() <= 1e-5 * a1 * f / e,
                "{}: slope at eps_nom {s1}",
                l.name
            );
            let beyond = t(1.5 * e);
            let want = match yr {
                YieldRegion::Plateau => f,
                YieldRegion::Linear => f * (1.0 + 0.5 * a1),
            };
            assert!((beyond - want).abs() <= 1e-12 * want, "{} {yr:?}", l.name);
        }
    }
    // Blankevoort alternative: stiffness a1 F_nom / eps_nom beyond the transition strain.
    let mut o = FootOptions::with_dof(Dof::Eight);
    o.law = LawChoice::Blankevoort {
        transition_strain: 0.06,
    };
    let m = talus_foot::build_foot(&o).unwrap();
    let l = &m.ligaments()[0];
    let LigamentLaw::Blankevoort {
        linear_stiffness: k,
        transition_strain: et,
    } = l.law
    else {
        panic!()
    };
    assert_eq!((k, et), (3.8 * 39.14 / 0.125, 0.06)); // TibioTalarPost: a1 3.8, F 39.14, eps 0.125
}

#[test]
fn kul_spline_samples_reproduced() {
    let Some(p) = talus_testkit::shared_or_skip(
        "kul_spline_samples_reproduced",
        "data/kul_foot/DetailedFootModel_MTparam.osim",
    ) else {
        return;
    };
    let kul = talus_osim::load_model(&p).unwrap().model;
    let m = model(Dof::Eight);
    let mut checked = 0;
    for l in m.ligaments().iter().filter(|l| l.name.ends_with("_r")) {
        let base = l.name.trim_end_matches("_r");
        let k = kul
            .ligaments()
            .iter()
            .find(|k| k.name == format!("{base}_r") || k.name == format!("{base}Mus_r"))
            .unwrap();
        let LigamentLaw::Curve {
            curve: talus_model::Function::Spline(sp),
            ..
        } = &k.law
        else {
            panic!()
        };
        let LigamentLaw::Polynomial {
            nominal_strain: e, ..
        } = l.law
        else {
            panic!()
        };
        let (xs, ys) = (sp.x(), sp.y());
        for i in 1..xs.len() {
            // Samples inside (1, 1 + eps_nom], skipping the flat hold after the last true sample.
            if xs[i] <= 1.0 || xs[i] > 1.0 + e + 1e-12 || ys[i] == ys[i - 1] {
                continue;
            }
            let ours = l.law.tension(xs[i] - 1.0);
            let theirs = ys[i] * k_pcsa(k);
            // 1e-3 relative (the issue's tolerance; the KUL samples are printed to 6 digits).
            assert!(
                (ours - theirs).abs() <= 1e-3 * theirs,
                "{}: at L/L0 {} ours {ours} KUL {theirs}",
                l.name,
                xs[i]
            );
            checked += 1;
        }
    }
    assert!(checked > 100, "only {checked} samples checked");
}

fn k_pcsa(k: &talus_model::Ligament) -> f64 {
    match k.law {
        LigamentLaw::Curve { pcsa_force, .. } => pcsa_force,
        _ => unreachable!(),
    }
}

/// Random-ish pose inside each coordinate's range (deterministic).
fn pose(m: &Model, k: usize) -> Vec<f64> {
    m.coordinates()
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let f = (0.5 + (k + 1) as f64 * 0.618_033_988_7 * (i + 1) as f64).fract();
            let (lo, hi) = (
                c.range[0].max(c.default_value - 1.0),
                c.range[1].min(c.default_value + 1.0),
            );
            lo + (hi - lo) * f
        })
        .collect()
}

#[test]
fn geometry_matches_kul_generic_model() {
    let Some(p) = talus_testkit::shared_or_skip(
        "geometry_matches_kul_generic_model",
        "data/kul_foot/DetailedFootModel_MTparam.osim",
    ) else {
        return;
    };
    let kul = talus_osim::load_model(&p).unwrap().model;
    let m = model(Dof::Eight);
    let rerouted = rerouted_names();
    let mut wk = Workspace::new(&kul);
    let mut wm = Workspace::new(&m);
    for k in 0..10 {
        let mut q = pose(&m, k);
        let mut qk = kul.default_q();
        for (i, c) in m.coordinates().iter().enumerate() {
            if c.name.starts_with("chopart_obl") || c.name.starts_with("chopart_antpos") {
                // DEV-1, DEV-9: both Chopart axes are Manter's, KUL's the first ray's and its own.
                q[i] = 0.0;
            }
            if let Some(j) = kul.find_coordinate(&c.name) {
                // DEV-4: our subtalar axis is KUL's with the sign flipped.
                qk[j.index()] = if c.name.starts_with("subtalar") {
                    -q[i]
                } else {
                    q[i]
                };
            }
        }
        wm.update_positions(&m, &q);
        wk.update_positions(&kul, &qk);
        let rel = |ws: &Workspace, model: &Model, b: &str, ankle_seg: &str, x: Vec3| {
            // Position relative to the tibia frame (the shank is placed differently).
            let t = ws.pose(model.find_body(ankle_seg).unwrap());
            let _ = b;
            t.inverse().apply(&x)
        };
        let mut n = 0;
        for s in ["r", "l"] {
            let tib = format!("tibia_{s}");
            for l in m
                .ligaments()
                .iter()
                .filter(|l| l.name.ends_with(&format!("_{s}")))
            {
                let base = l.name.trim_end_matches(&format!("_{s}"));
                let kl = kul.ligaments().iter().find(|x| {
                    x.name == format!("{base}_{s}")
                        || x.name == format!("{base}Mus_{s}")
                        || x.name == format!("{base}Mus_r{s}")
                });
                let kl = kl.unwrap_or_else(|| panic!("{}", l.name));
                let a = path_length(&m, &wm, &l.path, &q);
                let b = path_length(&kul, &wk, &kl.path, &qk);
                if rerouted.iter().any(|n| n == base) {
                    // A windlass band (README "Rerouted paths"): its default-pose strain is
                    // KUL's (1e-12), its path is not.
                    if k == 0 {
                        let (d, dk) = (m.default_q(), kul.default_q());
                        let (mut w0, mut wk0) = (Workspace::new(&m), Workspace::new(&kul));
                        w0.update_positions(&m, &d);
                        wk0.update_positions(&kul, &dk);
                        let e = path_length(&m, &w0, &l.path, &d) / l.resting_length;
                        let ek = path_length(&kul, &wk0, &kl.path, &dk) / kl.resting_length;
                        assert!((e - ek).abs() <= 1e-12, "{}: {e} vs KUL {ek}", l.name);
                    }
                    n += 1;
                    continue;
                }
                // Same points, same joints: round-off only (1e-12 m).
                assert!(
                    (a - b).abs() <= 1e-12,
                    "pose {k} {}: {a} vs KUL {b}",
                    l.name
                );
                assert_eq!(l.resting_length, kl.resting_length);
                n += 1;
            }
            for a in m
                .actuators()
                .iter()
                .filter(|l| l.name.ends_with(&format!("_{s}")))
            {
                let ka = kul.actuators().iter().find(|x| x.name == a.name).unwrap();
                if rerouted.iter().any(|n| format!("{n}_{s}") == a.name) {
                    // Rebuilt at the metatarsal heads; tests/muscle_actions.rs checks it.
                    n += 1;
                    continue;
                }
                let (la, lb) = (
                    path_length(&m, &wm, &a.path, &q),
                    path_length(&kul, &wk, &ka.path, &qk),
                );
                // 1e-12 m, as above.
                assert!(
                    (la - lb).abs() <= 1e-12,
                    "pose {k} {}: {la} vs KUL {lb}",
                    a.name
                );
                n += 1;
            }
            for mk in m
                .markers()
                .iter()
                .filter(|k| k.name.starts_with(if s == "r" { 'R' } else { 'L' }))
            {
                if let Some(j) = kul.find_marker(&mk.name) {
                    let kk = &kul.markers()[j.index()];
                    let a = rel(&wm, &m, "", &tib, wm.point_position(mk.body, &mk.location));
                    let b = rel(
                        &wk,
                        &kul,
                        "",
                        &tib,
                        wk.point_position(kk.body, &kk.location),
                    );
                    // Marker positions in the tibia frame: 1e-12 m.
                    assert!((a - b).norm() <= 1e-12, "pose {k} marker {}", mk.name);
                }
            }
        }
        assert_eq!(n, 132);
    }
}

/// Bound on |r + dL/dq| (m) for the windlass bands: measured 7.8e-4 m at the test poses (up to
/// 1 rad from neutral on every coordinate at once), where a band leaves the plane normal to its
/// cylinder (0 in the default pose, where the plane is normal by construction).
const WRAPPED_FD: f64 = 1e-3;

#[test]
fn moment_arms_are_minus_dl_dq() {
    let mut worst_wrapped = 0.0f64;
    for dof in [Dof::Eight, Dof::Fifteen] {
        let m = model(dof);
        let mut ws = Workspace::new(&m);
        let zero = vec![0.0; m.nq()];
        for k in 0..3 {
            let q = pose(&m, k);
            ws.update_positions(&m, &q);
            let paths: Vec<_> = m
                .ligaments()
                .iter()
                .map(|l| &l.path)
                .chain(m.actuators().iter().map(|a| &a.path))
                .collect();
            let pks: Vec<_> = paths
                .iter()
                .map(|p| path_kinematics(&m, &ws, p, &q, &zero))
                .collect();
            for c in 0..m.nq() {
                let h = 1e-6;
                let mut qp = q.clone();
                qp[c] += h;
                let mut qm = q.clone();
                qm[c] -= h;
                let mut wp = Workspace::new(&m);
                wp.update_positions(&m, &qp);
                let mut wmn = Workspace::new(&m);
                wmn.update_positions(&m, &qm);
                for (p, pk) in paths.iter().zip(&pks) {
                    let fd =
                        -(path_length(&m, &wp, p, &qp) - path_length(&m, &wmn, p, &qm)) / (2.0 * h);
                    // Central differences, h = 1e-6: truncation ~h^2 L''' and round-off ~1e-16/h.
                    // A path over a windlass cylinder crosses it obliquely: OpenSim's 3D
                    // cylinder tangent points (an axial-slide heuristic, talus-dynamics path.rs)
                    // are not exact tangents, so its moment arms, which talus reproduces, differ
                    // from -dL/dq (bound WRAPPED_FD; the worst is printed).
                    let e = (fd - pk.moment_arms[c]).abs();
                    let tol = if p.wraps.is_empty() {
                        1e-8
                    } else {
                        worst_wrapped = worst_wrapped.max(e);
                        WRAPPED_FD
                    };
                    assert!(
                        e <= tol,
                        "{dof:?} coord {} pose {k}: {fd} vs {} ({} wraps)",
                        m.coordinates()[c].name,
                        pk.moment_arms[c],
                        p.wraps.len()
                    );
                }
            }
        }
    }
    eprintln!("wrapped paths: moment arm vs -dL/dq up to {worst_wrapped:.2e} m");
}

#[test]
fn inertias_and_masses() {
    for bm in [60.0, 75.16, 95.0] {
        let mut o = FootOptions::with_dof(Dof::Eight);
        o.body_mass = Some(bm);
        let m = talus_foot::build_foot(&o).unwrap();
        for s in ["r", "l"] {
            let mut foot = 0.0;
            for seg in FOOT {
                let b = m.body(m.find_body(&format!("{seg}_{s}")).unwrap());
                foot += b.mass;
                let e = b.inertia.symmetric_eigenvalues();
                assert!(e.iter().all(|&v| v > 0.0), "{seg}: not positive definite");
                for i in 0..3 {
                    // Triangle inequality of principal moments (equality only for a flat body).
                    assert!(
                        e[i] < e[(i + 1) % 3] + e[(i + 2) % 3],
                        "{seg}: triangle inequality"
                    );
                }
            }
            // The documented fraction (1.45 %) of body mass, to round-off.
            assert!((foot - talus_foot::FOOT_MASS_FRACTION * bm).abs() <= 1e-12 * bm);
        }
    }
}

/// Inclination (deg above horizontal of the anterior end) and medial deviation (deg) of an axis.
fn incl_dev(a: Vec3) -> (f64, f64) {
    let a = if a.x < 0.0 { -a } else { a };
    (a.y.asin().to_degrees(), (-a.z).atan2(a.x).to_degrees())
}

#[test]
fn axes_within_literature_ranges() {
    let m = model(Dof::Eight);
    let axis = |c: &str| {
        let id = m.find_coordinate(c).unwrap();
        let j = &m.joints()[m.coordinate(id).joint.index()];
        j.transform
            .axes
            .iter()
            .find(|a| a.coordinate == Some(id))
            .unwrap()
            .axis
    };
    // Ankle (Isman & Inman 1969; foot-model-sources.md 2): down-lateral tilt 6-13 deg,
    // horizontal projection 7-30 deg from the mediolateral axis (lateral end posterior).
    let a = axis("ankle_pfdf_r");
    let (tilt, ext) = ((-a.y).asin().to_degrees(), (-a.x).atan2(a.z).to_degrees());
    assert!(
        (6.0..=13.0).contains(&tilt) && (7.0..=30.0).contains(&ext),
        "ankle {tilt} {ext}"
    );
    // Subtalar: inclination 42 +- 16 deg (in vivo, bjsm.2010.080119) — inside.
    let (i, d) = incl_dev(axis("subtalar_inev_r"));
    assert!((26.0..=58.0).contains(&i), "subtalar inclination {i}");
    // Deviation 11 +- 23 deg (same source) or 23 +- 11 (Inman): the KUL axis has 38.5 deg,
    // outside both; kept (README DEV-8). The test holds the documented value.
    assert!(
        d > 34.0 && (d - 38.5).abs() < 0.1,
        "subtalar deviation {d}: update README DEV-8"
    );
    // Chopart oblique = Manter (52 deg / 57 deg projected) by construction (DEV-1).
    let o = axis("chopart_obl_r");
    assert!(((o.y / o.x).atan().to_degrees() - 52.0).abs() < 1e-9);
    assert!(((-o.z / o.x).atan().to_degrees() - 57.0).abs() < 1e-9);
    // Chopart longitudinal = Manter (15 deg / 9 deg projected) by construction (DEV-9; KUL's
    // 19.7 / 43.6 deg lay 19 deg from the oblique axis).
    let l = axis("chopart_antpos_r");
    assert!(((l.y / l.x).atan().to_degrees() - 15.0).abs() < 1e-9);
    assert!(((-l.z / l.x).atan().to_degrees() - 9.0).abs() < 1e-9);
    // First ray (Hicks): nearly horizontal (within 10 deg), 45 +- 10 deg to the sagittal plane.
    let f = axis("tarsometatarsal_1r_r");
    let (i, d) = (
        (f.y.abs()).asin().to_degrees(),
        (f.z.abs()).atan2(f.x.abs()).to_degrees(),
    );
    assert!(i <= 10.0 && (35.0..=55.0).contains(&d), "1st ray {i} {d}");
    // Fifth ray (Root): 20 deg / 35 deg, +- 10 deg.
    let (i, d) = incl_dev(axis("tarsometatarsal_5r_r"));
    assert!(
        (10.0..=30.0).contains(&i) && (25.0..=45.0).contains(&d),
        "5th ray {i} {d}"
    );
    // MTP flexion (Bojsen-Moller: oblique, 20-40 deg from the mediolateral axis): KUL 16.5 deg,
    // just outside; kept (DEV-10; D'Hondt 2024 uses the same axis).
    let p = axis("metatarsophalangeal_pfdf_r");
    let from_z = (-p.x).atan2(p.z).to_degrees();
    assert!(
        (from_z - 16.5).abs() < 0.1,
        "mtp {from_z}: update README DEV-10"
    );
}

#[test]
fn left_is_the_mirror_of_the_right() {
    for dof in [Dof::Eight, Dof::Fifteen] {
        let m = model(dof);
        let mut ws = Workspace::new(&m);
        let q0 = m.default_q();
        ws.update_positions(&m, &q0);
        let marker = |ws: &Workspace, n: &str| {
            let k = &m.markers()[m.find_marker(n).unwrap().index()];
            ws.point_position(k.body, &k.location)
        };
        let base: Vec<(String, Vec3)> = m
            .markers()
            .iter()
            .map(|k| (k.name.clone(), marker(&ws, &k.name)))
            .collect();
        let names: Vec<String> = m.coordinates().iter().map(|c| c.name.clone()).collect();
        for (i, c) in names.iter().enumerate() {
            let Some(rest) = c.strip_suffix("_r") else {
                continue;
            };
            if c.starts_with("shank_") {
                continue;
            }
            let j = m.find_coordinate(&format!("{rest}_l")).unwrap().index();
            let mut q = q0.clone();
            q[i] = 0.2;
            q[j] = 0.2;
            ws.update_positions(&m, &q);
            for (n, p0) in base.iter().filter(|(n, _)| n.starts_with('R')) {
                let l = format!("L{}", &n[1..]);
                let dr = marker(&ws, n) - p0;
                let p0l = base.iter().find(|(x, _)| *x == l).unwrap().1;
                let dl = marker(&ws, &l) - p0l;
                // Mirror image: same x and y displacement, opposite z (round-off, 1e-12 m).
                assert!(
                    (dr.x - dl.x).abs() + (dr.y - dl.y).abs() + (dr.z + dl.z).abs() <= 1e-12,
                    "{c} {n}"
                );
            }
            // Anatomical signs (README "Signs"), same on both sides thanks to the mirror.
            let d = |n: &str| marker(&ws, n) - base.iter().find(|(x, _)| x == n).unwrap().1;
            let medial = |side: char, v: Vec3| if side == 'R' { -v.z } else { v.z };
            for side in ['R', 'L'] {
                let hmt1 = d(&format!("{side}HMT1"));
                let hmt5 = d(&format!("{side}HMT5"));
                let hal = d(&format!("{side}HAL"));
                match rest {
                    "ankle_pfdf" | "metatarsophalangeal_pfdf" => {
                        assert!(hal.y > 0.0, "{c}: dorsiflexion lifts the hallux")
                    }
                    "tarsometatarsal_1r" => {
                        assert!(hmt1.y < 0.0, "{c}: + is first-ray plantarflexion")
                    }
                    "tarsometatarsal_5r" => {
                        assert!(hmt5.y > 0.0, "{c}: + is fifth-ray dorsiflexion")
                    }
                    "metatarsophalangeal_abad" => {
                        assert!(medial(side, hal) > 0.0, "{c}: + is adduction")
                    }
                    // Inversion: the medial forefoot rises relative to the lateral (the oblique subtalar
                    // and Chopart axes also plantarflex the whole forefoot).
                    "ankle_inev" | "subtalar_inev" | "chopart_inev" | "chopart_antpos"
                    | "chopart_obl" => {
                        assert!(hmt1.y > hmt5.y, "{c}: + is inversion")
                    }
                    _ => {}
                }
            }
        }
    }
}

#[test]
fn bad_inputs_are_errors() {
    let o = FootOptions {
        body_mass: Some(-1.0),
        ..FootOptions::default()
    };
    assert!(matches!(
        talus_foot::build_foot(&o),
        Err(talus_foot::FootError::InvalidOption(_))
    ));
    assert!(talus_foot::Dof::from_count(9).is_err());
    let e = talus_foot::data::Table::parse("x.csv", "# c\na,b\n1,2\n3\n").unwrap_err();
    assert_eq!(e.to_string(), "x.csv:4: : 1 fields, the header has 2");
    // A model without a calcaneus cannot be grafted.
    let foot = talus_foot::build_foot(&FootOptions {
        sides: Sides::Right,
        ..FootOptions::default()
    })
    .unwrap();
    let e = talus_foot::graft(&foot, &FootOptions::default()).unwrap_err();
    assert!(
        e.to_string().contains("hangs from the foot body") || e.to_string().contains("calcn_l"),
        "{e}"
    );
}
