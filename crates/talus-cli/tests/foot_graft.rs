//! `talus foot graft` keeps the host's total mass and says so; a mass flag selects the
//! fraction rule instead. Needs the shared gait2354 model (skips with a message without it).

mod common;
use common::{talus, temp_dir};

const HOST: &str = "data/opensim/subject01_gait2354/gait2354_simbody.osim";

/// The total mass of a model file read by talus.
fn total_mass(p: &std::path::Path) -> f64 {
    talus_osim::load_model(p).unwrap().model.total_mass()
}

#[test]
fn graft_summary_prints_host_and_grafted_mass() {
    let Some(host) = talus_testkit::shared_or_skip("foot graft mass", HOST) else {
        return;
    };
    let d = temp_dir("foot_graft", "mass");
    let m0 = total_mass(&host);
    for (extra, same) in [
        (vec![], true),
        (vec!["--foot-mass-fraction", "0.0145"], false),
    ] {
        let out = d.join("g.osim");
        let mut args = vec!["foot", "graft", "--force", "--model"];
        args.extend([host.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        args.extend(extra.iter().copied());
        let (code, stdout, stderr) = talus(&args);
        assert_eq!(code, 0, "{stderr}");
        let m1 = total_mass(&out);
        // The file's masses are written in full precision: round-off only (1e-12 relative).
        assert_eq!(
            (m1 - m0).abs() <= 1e-12 * m0,
            same,
            "{extra:?}: {m0} -> {m1}"
        );
        let line = format!("total mass: host {m0:.6} kg, grafted {m1:.6} kg");
        assert!(
            stdout.contains(&line),
            "{extra:?}: no '{line}' in\n{stdout}"
        );
        if !same {
            // Fraction rule: 2 x 1.45 % of 75.1646 kg (2.1798 kg) replaces the removed 3.1332 kg.
            let want = m0 - 3.1332 + 2.0 * 0.0145 * m0;
            // Sums in another order: round-off only (1e-12 relative).
            assert!((m1 - want).abs() <= 1e-12 * m0, "{m1} vs {want}");
        }
    }
}

/// The foot is scaled to the host unless `--kul-size`: the summary says by how much, and the
/// written feet's ankle-to-MTP distance is the host's (137.6 mm) or the KUL foot's (127.4 mm).
#[test]
fn graft_scales_the_foot_unless_kul_size() {
    let Some(host) = talus_testkit::shared_or_skip("foot graft scale", HOST) else {
        return;
    };
    let d = temp_dir("foot_graft", "scale");
    for (extra, want_mm) in [(vec![], 137.6), (vec!["--kul-size"], 127.4)] {
        let out = d.join("g.osim");
        let mut args = vec!["foot", "graft", "--force", "--model"];
        args.extend([host.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        args.extend(extra.iter().copied());
        let (code, stdout, stderr) = talus(&args);
        assert_eq!(code, 0, "{stderr}");
        assert_eq!(
            stdout.contains("foot Right scaled x 1.0797 on every axis"),
            extra.is_empty(),
            "{extra:?}:\n{stdout}"
        );
        let m = talus_osim::load_model(&out).unwrap().model;
        let mut ws = talus_dynamics::Workspace::new(&m);
        ws.update_positions(&m, &m.default_q());
        let at = |b: &str| ws.pose(m.find_body(b).unwrap()).p;
        let mm = 1e3 * (at("toes_r") - at("talus_r")).norm();
        // The summary's figures are rounded to 0.1 mm.
        assert!((mm - want_mm).abs() < 0.05, "{extra:?}: {mm} mm");
    }
}
