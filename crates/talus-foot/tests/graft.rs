//! Grafting onto OpenSim's gait2354: structure, masses, and moved attachments keeping their
//! default-pose positions.

use talus_dynamics::{Workspace, path_length};
use talus_foot::{Dof, FootOptions};

fn leg() -> Option<talus_model::Model> {
    let p = talus_testkit::shared_or_skip(
        "graft",
        "data/opensim/subject01_gait2354/gait2354_simbody.osim",
    )?;
    Some(talus_osim::load_model(&p).unwrap().model)
}

#[test]
fn grafted_gait2354_structure_and_masses() {
    let Some(leg) = leg() else { return };
    for (dof, n) in [(Dof::Eight, 8), (Dof::Fifteen, 15)] {
        let (g, rep) = talus_foot::graft_with_report(&leg, &FootOptions::with_dof(dof)).unwrap();
        for s in ["r", "l"] {
            for seg in ["talus", "calcn", "midfoot", "forefoot", "toes"] {
                assert!(g.find_body(&format!("{seg}_{s}")).is_some());
            }
            let suffix = format!("_{s}");
            assert_eq!(
                g.actuators()
                    .iter()
                    .filter(|a| a.name.ends_with(&suffix))
                    .count(),
                30
            );
            assert_eq!(
                g.ligaments()
                    .iter()
                    .filter(|a| a.name.ends_with(&suffix))
                    .count(),
                36
            );
            let removed = ["ankle_angle", "subtalar_angle", "mtp_angle"];
            for c in removed {
                assert!(g.find_coordinate(&format!("{c}_{s}")).is_none());
            }
            let foot: Vec<_> = g
                .coordinates()
                .iter()
                .filter(|c| c.name.ends_with(&suffix) && leg.find_coordinate(&c.name).is_none())
                .collect();
            assert_eq!(foot.len(), n, "{dof:?}");
        }
        // Every other leg coordinate is kept; nq = 23 - 6 + 2n.
        assert_eq!(g.nq(), leg.nq() - 6 + 2 * n);
        assert_eq!(g.muscles().len(), leg.muscles().len());
        // Mass: the leg's feet (talus 0.1, calcn 1.25, toes 0.2166 kg per side in the file)
        // go to the new segments, so the total is kept (round-off: 1e-12 relative);
        // tests/graft_mass.rs checks the split.
        assert!((rep.old_foot_mass - 2.0 * (0.1 + 1.25 + 0.2166)).abs() < 1e-12);
        assert!((rep.new_foot_mass - rep.old_foot_mass).abs() < 1e-12);
        assert!((g.total_mass() - leg.total_mass()).abs() < 1e-12 * leg.total_mass());
    }
}

#[test]
fn extrinsic_attachments_take_the_kul_foot_path_and_keep_their_operating_point() {
    let Some(leg) = leg() else { return };
    let (g, rep) = talus_foot::graft_with_report(&leg, &FootOptions::with_dof(Dof::Eight)).unwrap();
    let insertion = |name: &str| {
        let m = g.muscles().iter().find(|m| m.name == name).unwrap();
        g.body(m.path.points.last().unwrap().body()).name.clone()
    };
    for s in ["r", "l"] {
        assert_eq!(insertion(&format!("soleus_{s}")), format!("calcn_{s}"));
        assert_eq!(insertion(&format!("med_gas_{s}")), format!("calcn_{s}"));
        assert_eq!(insertion(&format!("tib_post_{s}")), format!("midfoot_{s}"));
        assert_eq!(insertion(&format!("tib_ant_{s}")), format!("midfoot_{s}"));
    }
    // gait2354's four foot muscles per side get their KUL foot path (tib_post: sustentaculum
    // via point on the calcaneus, navicular insertion); nothing follows the region rule.
    assert_eq!(rep.replaced.len(), 8);
    assert!(rep.unruled_muscles.is_empty());
    let tp = g.muscles().iter().find(|m| m.name == "tib_post_r").unwrap();
    let bodies: Vec<_> = tp
        .path
        .points
        .iter()
        .map(|p| g.body(p.body()).name.as_str())
        .collect();
    assert_eq!(&bodies[bodies.len() - 2..], ["calcn_r", "midfoot_r"]);
    // Default-pose lengths: unchanged for muscles off the foot; for the replaced ones the
    // optimal fibre and tendon slack lengths scale with the path, so that their ratios to the
    // path length are the host's (round-off: 1e-12).
    let (mut wl, mut wg) = (Workspace::new(&leg), Workspace::new(&g));
    let (ql, qg) = (leg.default_q(), g.default_q());
    wl.update_positions(&leg, &ql);
    wg.update_positions(&g, &qg);
    for (a, b) in leg.muscles().iter().zip(g.muscles()) {
        assert_eq!(a.name, b.name);
        let (la, lb) = (
            path_length(&leg, &wl, &a.path, &ql),
            path_length(&g, &wg, &b.path, &qg),
        );
        if rep.replaced.iter().any(|r| r.0 == a.name) {
            let k = rep.length_ratios.iter().find(|r| r.0 == a.name).unwrap().1;
            assert!((lb / la - k).abs() < 1e-12, "{}", a.name);
            assert!((b.optimal_fiber_length / lb - a.optimal_fiber_length / la).abs() < 1e-12);
            assert!((b.tendon_slack_length / lb - a.tendon_slack_length / la).abs() < 1e-12);
        } else {
            // Points re-expressed through two rigid transforms: round-off (1e-12 m).
            assert!((la - lb).abs() <= 1e-12, "{}: {la} vs {lb}", a.name);
        }
    }
}
