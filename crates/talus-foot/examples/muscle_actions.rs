//! Prints every disagreement between the muscle action table and the moment arms, and with
//! `--show`, the moment arms of every muscle at every coordinate of one joint.
//!
//! ```text
//! cargo run --release -p talus-foot --example muscle_actions -- 8|15 [LEG.osim | --file M.osim] [--show JOINT]
//! ```
//! `LEG.osim`: the foot grafted onto that leg; `--file`: a model used as it is (e.g. the KUL
//! generic model, to see the moment arms before talus' rerouting).
use talus_foot::{Dof, FootOptions, Side, check_actions};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dof = Dof::from_count(args.get(1).map_or(8, |s| s.parse().unwrap())).unwrap();
    let opts = FootOptions::with_dof(dof);
    let arg = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .map(|i| args[i + 1].clone())
    };
    let model = if let Some(p) = arg("--file") {
        talus_osim::load_model(std::path::Path::new(&p))
            .unwrap()
            .model
    } else {
        match args.get(2).filter(|a| !a.starts_with("--")) {
            Some(p) => {
                let leg = talus_osim::load_model(std::path::Path::new(p))
                    .unwrap()
                    .model;
                talus_foot::graft(&leg, &opts).unwrap()
            }
            None => talus_foot::build_foot(&opts).unwrap(),
        }
    };
    let show = arg("--show");
    for side in [Side::Right, Side::Left] {
        let rep = check_actions(&model, side, 9).unwrap();
        println!(
            "{side:?}: {} checks, unlisted {:?}",
            rep.checks.len(),
            rep.unlisted
        );
        for c in &rep.checks {
            let shown = show
                .as_ref()
                .is_some_and(|j| c.coordinate.starts_with(j.as_str()));
            if !(shown || c.disagrees()) {
                continue;
            }
            let bad: Vec<String> = c
                .disagreeing_angles()
                .iter()
                .map(|a| format!("{:.0}", a.to_degrees()))
                .collect();
            let (lo, hi) = c
                .samples
                .iter()
                .fold((f64::MAX, f64::MIN), |(l, h), (_, r)| {
                    (l.min(*r), h.max(*r))
                });
            println!(
                "  {:28} {:28} {} neutral {:+7.2} mm, range {:+7.2}..{:+7.2} mm, wrong at [{}] deg",
                c.muscle,
                c.coordinate,
                c.code,
                1e3 * c.neutral,
                1e3 * lo,
                1e3 * hi,
                bad.join(" ")
            );
        }
    }
}
