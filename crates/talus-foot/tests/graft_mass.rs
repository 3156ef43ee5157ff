//! Grafting keeps the host's total mass: the removed foot bodies' mass goes to the five new
//! segments in the KUL proportions (README "Masses").

use talus_dynamics::Workspace;
use talus_foot::{Dof, FootOptions, GraftMass};
use talus_model::{Model, Vec3};

/// The generic gait2354 and the subject01 model OpenSim 4.6 scaled from it.
const HOSTS: [&str; 2] = [
    "data/opensim/subject01_gait2354/gait2354_simbody.osim",
    "data/opensim/reference/subject01_gait2354/subject01_simbody.osim",
];

fn hosts() -> Vec<(String, Model)> {
    HOSTS
        .iter()
        .filter_map(|rel| {
            let p = talus_testkit::shared_or_skip("graft_mass", rel)?;
            Some((rel.to_string(), talus_osim::load_model(&p).unwrap().model))
        })
        .collect()
}

/// Mass and centre of mass (ground) of the bodies `keep` accepts, in the default pose.
fn mass_centre(m: &Model, keep: &dyn Fn(&str) -> bool) -> (f64, Vec3) {
    let mut ws = Workspace::new(m);
    ws.update_positions(m, &m.default_q());
    let (mut mass, mut moment) = (0.0, Vec3::zeros());
    for (b, body) in m.bodies().iter().enumerate().skip(1) {
        if keep(&body.name) {
            mass += body.mass;
            moment += body.mass * ws.pose(talus_model::BodyId(b as u32)).apply(&body.com);
        }
    }
    (mass, moment / mass)
}

const OLD_FOOT: [&str; 3] = ["talus", "calcn", "toes"];
const NEW_FOOT: [&str; 5] = ["talus", "calcn", "midfoot", "forefoot", "toes"];

fn on_foot(segs: &'static [&'static str], s: &'static str) -> impl Fn(&str) -> bool {
    move |n: &str| segs.iter().any(|g| n == format!("{g}_{s}"))
}

/// The KUL share of each new segment (`segments.csv`, README "Masses") and its inertia per kg.
fn kul_shares() -> Vec<(&'static str, f64, Vec3)> {
    let def = talus_foot::data::Definition::load().unwrap();
    let row = |seg: &str| {
        def.segments
            .iter()
            .find(|r| r.str("segment").unwrap() == seg)
            .unwrap()
    };
    let total: f64 = NEW_FOOT
        .iter()
        .map(|s| row(s).num("kul_mass_kg").unwrap())
        .sum();
    NEW_FOOT
        .iter()
        .map(|&s| {
            let r = row(s);
            let ik = Vec3::new(
                r.num("ixx_per_kg").unwrap(),
                r.num("iyy_per_kg").unwrap(),
                r.num("izz_per_kg").unwrap(),
            );
            (s, r.num("kul_mass_kg").unwrap() / total, ik)
        })
        .collect()
}

/// Largest distance (m) between the host foot's and the new foot's centre of mass in the
/// default pose. Both feet hang from the same ankle frame and their mass lies in the hindfoot
/// and midfoot below the ankle; the KUL foot's centre is 1.2-1.4 cm more posterior and 2.3-2.7
/// cm lower than gait2354's (3.0 cm generic, 2.6 cm scaled subject01; Rajagopal 2015, not in
/// the shared data, gives a whole-body shift of 1.24 mm by OpenSim 4.6). 4 cm, a fifth of a
/// foot length, allows for a host foot of other shape but fails for a misplaced foot (its
/// centre mirrored to the wrong side is 17 cm off).
const FOOT_COM_BOUND: f64 = 0.04;

#[test]
fn total_mass_kept_on_gait2354_generic_and_scaled() {
    for (name, leg) in hosts() {
        for dof in [Dof::Eight, Dof::Fifteen] {
            let (g, rep) =
                talus_foot::graft_with_report(&leg, &FootOptions::with_dof(dof)).unwrap();
            let m0 = leg.total_mass();
            // Same masses summed in another order: round-off only (1e-12 relative).
            assert!(
                (g.total_mass() - m0).abs() <= 1e-12 * m0,
                "{name} {dof:?}: {m0} -> {}",
                g.total_mass()
            );
            assert!((rep.grafted_mass - rep.host_mass).abs() <= 1e-12 * m0);
            assert_eq!(rep.host_mass, m0);
            assert_eq!(rep.segment_masses.len(), 10);
            for s in ["r", "l"] {
                let old: f64 = OLD_FOOT
                    .iter()
                    .map(|b| leg.body(leg.find_body(&format!("{b}_{s}")).unwrap()).mass)
                    .sum();
                for (seg, share, ik) in kul_shares() {
                    let body = g.body(g.find_body(&format!("{seg}_{s}")).unwrap());
                    assert!(body.mass > 0.0);
                    // The documented rule: the side's removed mass times the KUL share (round-off).
                    assert!(
                        (body.mass - share * old).abs() <= 1e-12 * old,
                        "{name} {seg}_{s}: {} vs {}",
                        body.mass,
                        share * old
                    );
                    // Inertia scaled with the mass and the square of the foot's scale (README
                    // "Scaling to the host"): the per-kg table times mass times k^2.
                    let k = rep.scales.iter().find(|x| x.0.suffix() == s).unwrap().3;
                    let d = body.inertia.diagonal() / (body.mass * k * k);
                    assert!(
                        (d - ik).norm() <= 1e-12 * ik.norm(),
                        "{name} {seg}_{s}: {d:?} vs {ik:?}"
                    );
                    assert!(
                        rep.segment_masses
                            .contains(&(format!("{seg}_{s}"), body.mass))
                    );
                }
            }
        }
    }
}

#[test]
fn kul_shares_are_the_readme_percentages() {
    // README "Masses": talus 9.3 %, calcn 33.1 %, midfoot 15.9 %, forefoot 26.9 %, toes 14.8 %,
    // rounded to 0.1 % (so within 0.05 %).
    let readme = [0.093, 0.331, 0.159, 0.269, 0.148];
    for ((seg, share, _), want) in kul_shares().into_iter().zip(readme) {
        assert!((share - want).abs() <= 5e-4, "{seg}: {share}");
    }
}

#[test]
fn whole_body_centre_of_mass_moves_by_less_than_the_feet_allow() {
    for (name, leg) in hosts() {
        for dof in [Dof::Eight, Dof::Fifteen] {
            let g = talus_foot::graft(&leg, &FootOptions::with_dof(dof)).unwrap();
            let (m0, c0) = mass_centre(&leg, &|_| true);
            let (_, c1) = mass_centre(&g, &|_| true);
            let mut explained = Vec3::zeros();
            let mut bound = 0.0;
            for s in ["r", "l"] {
                let (fa, ca) = mass_centre(&leg, &on_foot(&OLD_FOOT, s));
                let (_, cb) = mass_centre(&g, &on_foot(&NEW_FOOT, s));
                let moved = (cb - ca).norm();
                println!("{name} {dof:?} {s}: foot {fa:.4} kg, its centre moved {moved:.4} m");
                assert!(moved < FOOT_COM_BOUND, "{name} {dof:?} {s}: {moved} m");
                explained += fa * (cb - ca) / m0;
                bound += fa * FOOT_COM_BOUND / m0;
            }
            let shift = c1 - c0;
            println!(
                "{name} {dof:?}: whole-body centre moved {:.3e} m (bound {bound:.3e})",
                shift.norm()
            );
            // Nothing but the feet moved: the shift is the feet's (round-off, 1e-12 m).
            assert!(
                (shift - explained).norm() <= 1e-12,
                "{name}: {shift:?} vs {explained:?}"
            );
            // Equal masses per side: |shift| <= sum of m_foot/M x FOOT_COM_BOUND (1.7 mm here).
            assert!(shift.norm() < bound, "{name} {dof:?}: {} m", shift.norm());
        }
    }
}

#[test]
fn fraction_rule_still_available() {
    for (name, leg) in hosts() {
        let mut o = FootOptions::with_dof(Dof::Eight);
        o.graft_mass = GraftMass::Fraction;
        let (g, rep) = talus_foot::graft_with_report(&leg, &o).unwrap();
        let m0 = leg.total_mass();
        let want = m0 - rep.old_foot_mass + 2.0 * talus_foot::FOOT_MASS_FRACTION * m0;
        assert!((g.total_mass() - want).abs() <= 1e-12 * want, "{name}");
        assert!((rep.grafted_mass - want).abs() <= 1e-12 * want);
    }
}
