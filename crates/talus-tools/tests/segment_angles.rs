//! Relative foot segment angles (thesis 3.4.1): the 8- and 15-DOF feet moved to the same
//! segment orientations give the same angles; a rotation about one anatomical axis shows up in
//! that plane only, with the same sign on both sides.

use talus_dynamics::Workspace;
use talus_foot::{Dof, FootOptions, build_foot};
use talus_model::Model;
use talus_tools::motion::model_coordinates;
use talus_tools::segment_angles::{foot_pairs, relative_angles, zxy_angles};
use talus_trial::Trajectory;

fn foot(dof: Dof) -> Model {
    build_foot(&FootOptions {
        dof,
        ..FootOptions::default()
    })
    .expect("foot model")
}

fn trajectory(model: &Model, time: Vec<f64>, q: Vec<f64>) -> Trajectory {
    let (labels, units) = model_coordinates(model);
    Trajectory::new(labels, units, time, q).expect("trajectory")
}

/// The 15-DOF joints, with (parent, child) segments.
const JOINTS: [(&str, &str, &str); 5] = [
    ("ankle", "tibia", "talus"),
    ("subtalar", "talus", "calcn"),
    ("chopart", "calcn", "midfoot"),
    ("tarsometatarsal", "midfoot", "forefoot"),
    ("metatarsophalangeal", "forefoot", "toes"),
];

#[test]
fn eight_and_fifteen_dof_feet_at_the_same_segment_orientations_give_the_same_angles() {
    let (m8, m15) = (foot(Dof::Eight), foot(Dof::Fifteen));
    let (n8, n15) = (m8.nq(), m15.nq());
    // A smooth motion of every coordinate of the 8-DOF model (the shank's six included).
    let frames = 200;
    let mut time = Vec::new();
    let (mut q8, mut q15) = (Vec::new(), Vec::new());
    let mut ws8 = Workspace::new(&m8);
    let mut ws15 = Workspace::new(&m15);
    let mut worst_pose = 0.0f64;
    for f in 0..frames {
        let t = f as f64 / 100.0;
        time.push(t);
        let row8: Vec<f64> = (0..n8)
            .map(|k| {
                0.3 * (2.0 * std::f64::consts::PI * (0.5 + 0.2 * k as f64) * t + k as f64).sin()
            })
            .collect();
        ws8.update_positions(&m8, &row8);
        // The 15-DOF coordinates that put every segment where the 8-DOF foot has it: the shank's
        // coordinates copied, each joint's relative rotation decomposed as Rz(pfdf) Rx(inev)
        // Ry(abad) (its body-fixed axis order; the left side's inev and abad axes are mirrored).
        let mut row15 = vec![0.0; n15];
        for (k, c) in m15.coordinates().iter().enumerate() {
            if let Some(j) = m8.coordinates().iter().position(|c8| c8.name == c.name) {
                // (the foot coordinates both have are set by the joint loop below)
                row15[k] = row8[j];
            }
        }
        for side in ["r", "l"] {
            for (joint, parent, child) in JOINTS {
                let b = |n: &str| m8.find_body(&format!("{n}_{side}")).expect("body");
                let r = ws8.pose(b(parent)).r.transpose() * ws8.pose(b(child)).r;
                let [s, fr, tr] = zxy_angles(&r);
                let mirror = if side == "l" { -1.0 } else { 1.0 };
                for (suffix, v) in [("pfdf", s), ("inev", mirror * fr), ("abad", mirror * tr)] {
                    let name = format!("{joint}_{suffix}_{side}");
                    let k = m15
                        .coordinates()
                        .iter()
                        .position(|c| c.name == name)
                        .unwrap_or_else(|| panic!("no {name}"));
                    row15[k] = v;
                }
            }
        }
        ws15.update_positions(&m15, &row15);
        for b in 1..m8.nbodies() {
            let name = &m8.bodies()[b].name;
            let b15 = m15.find_body(name).expect("same bodies");
            let d = ws8.pose(talus_model::BodyId(b as u32)).r - ws15.pose(b15).r;
            worst_pose = worst_pose.max(d.abs().max());
        }
        q8.extend(row8);
        q15.extend(row15);
    }
    // The construction: every segment has the same orientation in both models (round-off).
    assert!(
        worst_pose < 1e-12,
        "segment orientations differ by {worst_pose}"
    );
    let p8 = foot_pairs(&m8);
    let p15 = foot_pairs(&m15);
    assert_eq!(p8.len(), 8, "four pairs per side");
    let names = |p: &[talus_tools::segment_angles::SegmentPair]| -> Vec<String> {
        p.iter().map(|x| x.name.clone()).collect()
    };
    assert_eq!(names(&p8), names(&p15));
    let a8 = relative_angles(&m8, &trajectory(&m8, time.clone(), q8), &p8).unwrap();
    let a15 = relative_angles(&m15, &trajectory(&m15, time, q15), &p15).unwrap();
    assert_eq!(a8.labels, a15.labels);
    let worst = a8
        .data
        .iter()
        .zip(&a15.data)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    let peak = a8.data.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    eprintln!("8 vs 15 DOF: worst {worst:.2e} deg, peak angle {peak:.1} deg");
    assert!(peak > 10.0, "motion too small to test");
    // Same orientations, same formula: round-off only (issue bound 1e-9 degree).
    assert!(worst <= 1e-9, "{worst}");
}

#[test]
fn a_rotation_about_one_anatomical_axis_shows_up_in_that_plane_only() {
    let m15 = foot(Dof::Fifteen);
    let pairs = foot_pairs(&m15);
    let angle = 0.3f64; // rad
    // (coordinate stem, pair, plane index): single-joint pairs, and the ankle for the
    // shank-calcaneus pair (the subtalar joint at 0).
    let cases = [
        ("ankle_pfdf", "shank_calcaneus", 0),
        ("ankle_inev", "shank_calcaneus", 1),
        ("ankle_abad", "shank_calcaneus", 2),
        ("chopart_pfdf", "calcaneus_midfoot", 0),
        ("chopart_inev", "calcaneus_midfoot", 1),
        ("chopart_abad", "calcaneus_midfoot", 2),
        ("tarsometatarsal_inev", "midfoot_forefoot", 1),
        ("metatarsophalangeal_abad", "forefoot_toes", 2),
    ];
    for side in ["r", "l"] {
        for (stem, pair, plane) in cases {
            let name = format!("{stem}_{side}");
            let k = m15
                .coordinates()
                .iter()
                .position(|c| c.name == name)
                .unwrap_or_else(|| panic!("no {name}"));
            let mut q = m15.default_q();
            for (j, c) in m15.coordinates().iter().enumerate() {
                if c.name.contains("pfdf") || c.name.contains("inev") || c.name.contains("abad") {
                    q[j] = 0.0;
                }
            }
            // The shank tilted and turned in ground: the angles are relative, not to ground.
            for (j, c) in m15.coordinates().iter().enumerate() {
                if !(c.name.contains("pfdf") || c.name.contains("inev") || c.name.contains("abad"))
                {
                    q[j] = 0.4 + 0.1 * j as f64;
                }
            }
            q[k] = angle;
            let a = relative_angles(&m15, &trajectory(&m15, vec![0.0], q), &pairs).unwrap();
            for (c, l) in a.labels.iter().enumerate() {
                let v = a.data[c];
                let expect = if *l
                    == format!(
                        "{pair}_{side}_{}",
                        ["sagittal", "frontal", "transverse"][plane]
                    ) {
                    // + on both sides: the left's axes are the mirror image (same motion, same sign)
                    angle.to_degrees()
                } else {
                    0.0
                };
                // Round-off of a few rotation products: 1e-12 degree.
                assert!(
                    (v - expect).abs() < 1e-9,
                    "{name} = {angle} rad: {l} = {v} deg, expected {expect}"
                );
            }
        }
    }
}
