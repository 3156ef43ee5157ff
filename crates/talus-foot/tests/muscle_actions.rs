//! Every muscle's moment-arm sign at every foot coordinate (neutral and over the range) against
//! the action table `data/muscle_actions.csv`, on the standalone 8- and 15-DOF feet and on
//! gait2354 grafted with each: the disagreements must be exactly the documented list
//! `data/muscle_action_deviations.csv` (a listed deviation that no longer occurs fails too).

use std::collections::BTreeSet;

use talus_foot::{Dof, FootOptions, Side, check_actions, documented_deviations};
use talus_model::Model;

/// Samples over each coordinate's range (plus the neutral pose): 9 gives steps of 11.25 deg
/// on the MTP's 90 deg range and 5 deg on the +-20 deg joints.
const SAMPLES: usize = 9;

fn base(name: &str) -> String {
    name.rsplit_once('_').map_or(name, |(b, _)| b).to_string()
}

/// Checks both sides of `model` against the list for `label`; returns the number of checks.
fn check(model: &Model, label: &str, intrinsic_only: bool) -> usize {
    let listed: BTreeSet<(String, String)> = documented_deviations(label)
        .unwrap()
        .into_iter()
        .map(|d| (d.muscle, d.coordinate))
        .collect();
    let mut n = 0;
    for side in [Side::Right, Side::Left] {
        let rep = check_actions(model, side, SAMPLES).unwrap();
        assert!(
            rep.unlisted.is_empty(),
            "{label} {side:?}: muscles acting on the foot but not in the table: {:?}",
            rep.unlisted
        );
        let found: BTreeSet<(String, String)> = rep
            .disagreements()
            .iter()
            .map(|c| (base(&c.muscle), base(&c.coordinate)))
            .collect();
        for c in rep.disagreements() {
            eprintln!(
                "{label} {side:?} deviation: {} {} ({}) neutral {:+.2} mm, wrong at {:?} deg",
                c.muscle,
                c.coordinate,
                c.code,
                1e3 * c.neutral,
                c.disagreeing_angles()
                    .iter()
                    .map(|a| a.to_degrees().round())
                    .collect::<Vec<_>>()
            );
        }
        let undocumented: Vec<_> = found.difference(&listed).collect();
        let stale: Vec<_> = listed.difference(&found).collect();
        assert!(
            undocumented.is_empty(),
            "{label} {side:?}: undocumented disagreements {undocumented:?}"
        );
        assert!(
            stale.is_empty(),
            "{label} {side:?}: documented deviations that no longer occur {stale:?}"
        );
        // Every check is either signed or documented indeterminate; the standalone feet have
        // the 30 intrinsic muscles only.
        let muscles: BTreeSet<&str> = rep.checks.iter().map(|c| c.muscle.as_str()).collect();
        if intrinsic_only {
            assert_eq!(muscles.len(), 30, "{label} {side:?}");
        }
        n += rep.checks.len();
    }
    n
}

#[test]
fn standalone_feet_agree_with_the_action_table() {
    for (dof, label, ncoord) in [(Dof::Eight, "foot8", 8), (Dof::Fifteen, "foot15", 15)] {
        let m = talus_foot::build_foot(&FootOptions::with_dof(dof)).unwrap();
        // 30 muscles x the foot coordinates x 2 sides.
        assert_eq!(check(&m, label, true), 2 * 30 * ncoord);
    }
}

#[test]
fn grafted_gait2354_agrees_with_the_action_table() {
    let Some(p) = talus_testkit::shared_or_skip(
        "grafted_gait2354_agrees_with_the_action_table",
        "data/opensim/subject01_gait2354/gait2354_simbody.osim",
    ) else {
        return;
    };
    let leg = talus_osim::load_model(&p).unwrap().model;
    for (dof, label, ncoord) in [
        (Dof::Eight, "gait2354_foot8", 8),
        (Dof::Fifteen, "gait2354_foot15", 15),
    ] {
        let m = talus_foot::graft(&leg, &FootOptions::with_dof(dof)).unwrap();
        // 30 intrinsic + gait2354's 4 foot muscles (med_gas, soleus, tib_post, tib_ant).
        assert_eq!(check(&m, label, false), 2 * 34 * ncoord);
    }
}

/// The checker finds the defects issue 12 reports in the KUL generic model (the unrerouted
/// paths): flexor hallucis brevis and abductor hallucis extend the MTP, EDB does not cross it.
#[test]
fn kul_model_shows_the_reported_defects() {
    let Some(p) = talus_testkit::shared_or_skip(
        "kul_model_shows_the_reported_defects",
        "data/kul_foot/DetailedFootModel_MTparam.osim",
    ) else {
        return;
    };
    let kul = talus_osim::load_model(&p).unwrap().model;
    let rep = check_actions(&kul, Side::Right, SAMPLES).unwrap();
    let neutral = |m: &str, c: &str| {
        rep.checks
            .iter()
            .find(|k| k.muscle == m && k.coordinate == c)
            .unwrap_or_else(|| panic!("{m} {c}"))
    };
    let c = "metatarsophalangeal_pfdf_r";
    for (m, want_mm) in [
        ("Flex_hall_Brevis_Medialis_r", 2.5),
        ("Flex_hall_Brevis_Lateralis_r", 1.3),
        ("Abd_hallucis_r", 2.5),
    ] {
        let k = neutral(m, c);
        assert!(k.disagrees(), "{m}");
        // Issue 12's OpenSim figures are given to 0.1 mm.
        assert!(
            (1e3 * k.neutral - want_mm).abs() < 0.05,
            "{m}: {}",
            1e3 * k.neutral
        );
    }
    for m in [
        "Ext_Digit_Brev2_r",
        "Ext_Digit_Brev3_r",
        "Ext_Digit_Brev4_r",
    ] {
        let k = neutral(m, c);
        assert!(
            k.samples.iter().all(|(_, r)| *r == 0.0) && k.disagrees(),
            "{m}"
        );
    }
}

/// A model whose foot coordinates are not talus-foot's (gait2354's `ankle_angle_r`) is refused
/// with a message naming the coordinate, not checked against the wrong columns.
#[test]
fn foreign_foot_coordinates_are_refused() {
    let Some(p) = talus_testkit::shared_or_skip(
        "foreign_foot_coordinates_are_refused",
        "data/opensim/subject01_gait2354/gait2354_simbody.osim",
    ) else {
        return;
    };
    let leg = talus_osim::load_model(&p).unwrap().model;
    let e = check_actions(&leg, Side::Right, SAMPLES).unwrap_err();
    assert!(e.to_string().contains("ankle_angle_r"), "{e}");
}

/// gait2392 (`TALUS_GAIT2392`: opensim-models gait2392_thelen2003muscle.osim, 12 foot muscles
/// per side) and Rajagopal 2016 (`TALUS_RAJAGOPAL`: Rajagopal2016.osim, 11, named by the
/// aliases of `extrinsic_muscles.csv`) grafted with 8 DOF; skipped when unset.
#[test]
fn grafted_gait2392_and_rajagopal_agree_with_the_action_table() {
    for (var, label, foot_muscles) in [
        ("TALUS_GAIT2392", "gait2392_foot8", 12),
        ("TALUS_RAJAGOPAL", "rajagopal2016_foot8", 11),
    ] {
        let Some(p) = std::env::var_os(var) else {
            eprintln!("{label}: skipped ({var} is not set to the model file)");
            continue;
        };
        let leg = talus_osim::load_model(std::path::Path::new(&p))
            .unwrap()
            .model;
        let m = talus_foot::graft(&leg, &FootOptions::with_dof(Dof::Eight)).unwrap();
        // 30 intrinsic + the host's foot muscles, 8 foot coordinates, 2 sides.
        assert_eq!(
            check(&m, label, false),
            2 * (30 + foot_muscles) * 8,
            "{label}"
        );
    }
}
