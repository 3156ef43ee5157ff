//! Every extrinsic muscle's ankle and subtalar moment arm in the host model and after the
//! 8-DOF graft, beside the literature's sign (`data/muscle_actions.csv`), on gait2354
//! (shared data), gait2392 (`TALUS_GAIT2392`) and Rajagopal et al. 2016 (`TALUS_RAJAGOPAL`):
//! the graft keeps every muscle's action about both joints (README "Grafting").

use talus_foot::data::{Definition, Table};
use talus_foot::{Dof, FootOptions};
use talus_foot::{Expected, action_column, expected_of, moment_arm_curve};
use talus_model::Model;

/// Subtalar angles (deg) of the sweep: the hosts' range is +-20 deg.
const SWEEP_DEG: [f64; 9] = [-20.0, -15.0, -10.0, -5.0, 0.0, 5.0, 10.0, 15.0, 20.0];

fn models() -> Vec<(String, Model)> {
    let mut out = Vec::new();
    if let Some(p) = talus_testkit::shared_or_skip(
        "graft_moment_arms",
        "data/opensim/subject01_gait2354/gait2354_simbody.osim",
    ) {
        out.push(("gait2354".into(), talus_osim::load_model(&p).unwrap().model));
    }
    for (var, label) in [
        ("TALUS_GAIT2392", "gait2392"),
        ("TALUS_RAJAGOPAL", "rajagopal2016"),
    ] {
        match std::env::var_os(var) {
            Some(p) => out.push((
                label.into(),
                talus_osim::load_model(std::path::Path::new(&p))
                    .unwrap()
                    .model,
            )),
            None => eprintln!("graft_moment_arms: {label} skipped ({var} is not set)"),
        }
    }
    out
}

/// `(name in the host, name in the action table)` of every extrinsic muscle of the host.
fn extrinsic(host: &Model, def: &Definition) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for r in def.extrinsic.iter() {
        let base = r.str("muscle").unwrap();
        let aliases = r.str("aliases").unwrap();
        for n in std::iter::once(base).chain(aliases.split('|').filter(|a| *a != "-")) {
            let name = format!("{n}_r");
            if host.muscles().iter().any(|m| m.name == name) {
                out.push((name, base.to_string()));
            }
        }
    }
    out
}

/// Moment arms (m) of muscle `name` about coordinate `coord` at the default pose with
/// `coord` at each angle (deg).
fn arms(m: &Model, name: &str, coord: &str, deg: &[f64]) -> Vec<f64> {
    let c = m.find_coordinate(coord).unwrap();
    let path = &m.muscles().iter().find(|x| x.name == name).unwrap().path;
    let angles: Vec<f64> = deg.iter().map(|d| d.to_radians()).collect();
    moment_arm_curve(m, path, c, &m.default_q(), &angles)
        .into_iter()
        .map(|(_, r)| r)
        .collect()
}

fn expected(table: &Table, muscle: &str, coordinate_base: &str) -> Expected {
    let row = table
        .iter()
        .find(|r| r.str("muscle").unwrap() == muscle)
        .unwrap();
    let col = action_column(coordinate_base);
    expected_of(col, row.str(col).unwrap()).unwrap()
}

#[test]
fn grafts_keep_every_extrinsic_muscles_ankle_and_subtalar_action() {
    let def = Definition::load().unwrap();
    let actions = Table::parse("muscle_actions.csv", talus_foot::data::MUSCLE_ACTIONS).unwrap();
    for (label, host) in models() {
        let g = talus_foot::graft(&host, &FootOptions::with_dof(Dof::Eight)).unwrap();
        eprintln!(
            "| {label} | ankle host | ankle grafted | sign | subtalar host | subtalar grafted | sign |"
        );
        for (name, base) in extrinsic(&host, &def) {
            let ha = arms(&host, &name, "ankle_angle_r", &[0.0])[0];
            let ga = arms(&g, &name, "ankle_pfdf_r", &[0.0])[0];
            let hs = arms(&host, &name, "subtalar_angle_r", &SWEEP_DEG);
            let gs = arms(&g, &name, "subtalar_inev_r", &SWEEP_DEG);
            let (ea, es) = (
                expected(&actions, &base, "ankle_pfdf"),
                expected(&actions, &base, "subtalar_inev"),
            );
            eprintln!(
                "| {name} | {:+.1} | {:+.1} | {ea:?} | {:+.1} ({:+.1} .. {:+.1}) | {:+.1} ({:+.1} .. {:+.1}) | {es:?} |",
                1e3 * ha,
                1e3 * ga,
                1e3 * hs[4],
                1e3 * hs[0],
                1e3 * hs[8],
                1e3 * gs[4],
                1e3 * gs[0],
                1e3 * gs[8]
            );
            // At the neutral pose every grafted sign is the literature's (the table's '?' for
            // EHL's subtalar action is not checked).
            assert!(ea.agrees(ga), "{label} {name}: ankle {ga}");
            assert!(es.agrees(gs[4]), "{label} {name}: subtalar {}", gs[4]);
            // Triceps surae: the subtalar moment arm at neutral within the host's own over
            // the +-20 deg sweep (issue 12: before, 5-7 times the host's).
            if ["med_gas", "lat_gas", "soleus"].contains(&base.as_str()) {
                let (lo, hi) = hs
                    .iter()
                    .fold((f64::MAX, f64::MIN), |(a, b), &r| (a.min(r), b.max(r)));
                assert!(
                    (lo..=hi).contains(&gs[4]),
                    "{label} {name}: {} not in [{lo}, {hi}]",
                    gs[4]
                );
            }
        }
    }
}
