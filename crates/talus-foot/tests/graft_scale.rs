//! The grafted foot scaled to the host's (README "Scaling to the host"): one factor, the
//! host's ankle-to-MTP distance over the KUL foot's, applied about the ankle centre to every
//! foot length; checked against the unscaled graft (`scale_to_host: false`) on gait2354.

use talus_dynamics::{Workspace, path_length};
use talus_foot::{Dof, FootOptions};
use talus_model::{Model, Vec3};

fn leg() -> Option<Model> {
    let p = talus_testkit::shared_or_skip(
        "graft_scale",
        "data/opensim/subject01_gait2354/gait2354_simbody.osim",
    )?;
    Some(talus_osim::load_model(&p).unwrap().model)
}

/// A body's origin in ground at the default pose.
fn origin(m: &Model, ws: &Workspace, body: &str) -> Vec3 {
    ws.pose(m.find_body(body).unwrap()).p
}

/// Where joint `j`'s parent frame origin lies in ground at the default pose.
fn joint_centre(m: &Model, ws: &Workspace, child: &str) -> Vec3 {
    let j = &m.joints()[m.body(m.find_body(child).unwrap()).joint.unwrap().index()];
    ws.pose(j.parent).apply(&j.parent_from_f.p)
}

#[test]
fn grafted_foot_scaled_to_the_host_about_the_ankle() {
    let Some(leg) = leg() else { return };
    let mut wl = Workspace::new(&leg);
    wl.update_positions(&leg, &leg.default_q());
    for dof in [Dof::Eight, Dof::Fifteen] {
        let (g, rep) = talus_foot::graft_with_report(&leg, &FootOptions::with_dof(dof)).unwrap();
        let plain = FootOptions {
            scale_to_host: false,
            ..FootOptions::with_dof(dof)
        };
        let (u, rep_u) = talus_foot::graft_with_report(&leg, &plain).unwrap();
        assert!(rep_u.scales.is_empty());
        let (mut wg, mut wu) = (Workspace::new(&g), Workspace::new(&u));
        let (qg, qu) = (g.default_q(), u.default_q());
        wg.update_positions(&g, &qg);
        wu.update_positions(&u, &qu);
        assert_eq!(rep.scales.len(), 2);
        for &(side, host, kul, k) in &rep.scales {
            let s = side.suffix();
            // gait2354: ankle-to-MTP 137.6 mm (ankle centre to the mtp joint's centre), the
            // KUL foot's 127.4 mm.
            let h = (joint_centre(&leg, &wl, &format!("toes_{s}"))
                - joint_centre(&leg, &wl, &format!("talus_{s}")))
            .norm();
            assert!((host - h).abs() < 1e-12 && (k - host / kul).abs() < 1e-12);
            assert!(
                (host - 0.1376).abs() < 5e-4 && (kul - 0.1274).abs() < 5e-4,
                "{host} {kul}"
            );
            let ankle = origin(&g, &wg, &format!("talus_{s}"));
            assert!((ankle - origin(&u, &wu, &format!("talus_{s}"))).norm() < 1e-15);
            // The scaled foot's ankle-to-MTP distance is the host's (round-off, 1e-12 m).
            let d = (origin(&g, &wg, &format!("toes_{s}")) - ankle).norm();
            assert!((d - host).abs() < 1e-12, "{dof:?} {s}: {d} vs {host}");
            // Every segment: same mass, centre of mass k times as far from the ankle, inertia
            // k^2 times (1e-12 relative).
            for seg in ["talus", "calcn", "midfoot", "forefoot", "toes"] {
                let name = format!("{seg}_{s}");
                let (bg, bu) = (g.find_body(&name).unwrap(), u.find_body(&name).unwrap());
                let (pg, pu) = (wg.pose(bg), wu.pose(bu));
                assert_eq!(g.body(bg).mass, u.body(bu).mass);
                let cg = pg.apply(&g.body(bg).com) - ankle;
                let cu = pu.apply(&u.body(bu).com) - ankle;
                assert!((cg - cu * k).norm() < 1e-12, "{name}");
                let ig = g.body(bg).inertia;
                assert!((ig - u.body(bu).inertia * (k * k)).norm() < 1e-12 * ig.norm());
            }
            // talus-foot's markers on the foot k times as far from the ankle; its shank markers
            // and the host's own markers (their ground positions kept) unchanged.
            let def = talus_foot::data::Definition::load().unwrap();
            let prefix = side.prefix();
            let mut scaled = 0;
            for (mg, mu) in g.markers().iter().zip(u.markers()) {
                assert_eq!(mg.name, mu.name);
                if !g.body(mg.body).name.ends_with(&format!("_{s}")) {
                    continue; // the other side's or the trunk's
                }
                let xg = wg.pose(mg.body).apply(&mg.location) - ankle;
                let xu = wu.pose(mu.body).apply(&mu.location) - ankle;
                let foot_marker = def
                    .markers
                    .iter()
                    .find(|r| format!("{prefix}{}", r.str("name").unwrap()) == mg.name);
                match foot_marker.map(|r| r.str("segment").unwrap()) {
                    Some("tibia") | None => {
                        assert!((xg - xu).norm() < 1e-12, "{}", mg.name);
                    }
                    Some(_) => {
                        assert!((xg - xu * k).norm() < 1e-12, "{}", mg.name);
                        scaled += 1;
                    }
                }
            }
            // The 17 markers on calcaneus, midfoot, forefoot and toes (README "Markers" list), and the
            // 3 talus markers with 15 DOF.
            let want = if dof == Dof::Eight { 17 } else { 20 };
            assert_eq!(scaled, want, "{dof:?} {s}");
        }
        // Ligaments and intrinsic muscles of each side: default-pose length k times (wrapped
        // fascia bands too: their cylinders scale), resting lengths k times, so every strain
        // is the unscaled one (1e-12 relative).
        for (lg, lu) in g.ligaments().iter().zip(u.ligaments()) {
            let k = rep
                .scales
                .iter()
                .find(|x| lg.name.ends_with(x.0.suffix()))
                .unwrap()
                .3;
            let (a, b) = (
                path_length(&g, &wg, &lg.path, &qg),
                path_length(&u, &wu, &lu.path, &qu),
            );
            assert!(
                (a - k * b).abs() < 1e-12 * a,
                "{}: {a} vs {}",
                lg.name,
                k * b
            );
            assert!((lg.resting_length - k * lu.resting_length).abs() < 1e-12 * a);
        }
        for (ag, au) in g.actuators().iter().zip(u.actuators()) {
            let k = rep
                .scales
                .iter()
                .find(|x| ag.name.ends_with(x.0.suffix()))
                .unwrap()
                .3;
            let (a, b) = (
                path_length(&g, &wg, &ag.path, &qg),
                path_length(&u, &wu, &au.path, &qu),
            );
            assert!((a - k * b).abs() < 1e-12 * a, "{}", ag.name);
        }
        assert!((g.total_mass() - leg.total_mass()).abs() <= 1e-12 * leg.total_mass());
    }
}
