//! Prints every disagreement between the muscle action table and the moment arms.
//!
//! `cargo run --release -p talus-foot --example muscle_actions -- [8|15] [LEG.osim]`
use talus_foot::{Dof, FootOptions, Side, check_actions};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dof = Dof::from_count(args.get(1).map_or(8, |s| s.parse().unwrap())).unwrap();
    let opts = FootOptions::with_dof(dof);
    let model = match args.get(2) {
        Some(p) => {
            let leg = talus_osim::load_model(std::path::Path::new(p))
                .unwrap()
                .model;
            talus_foot::graft(&leg, &opts).unwrap()
        }
        None => talus_foot::build_foot(&opts).unwrap(),
    };
    for side in [Side::Right, Side::Left] {
        let rep = check_actions(&model, side, 9).unwrap();
        println!(
            "{side:?}: {} checks, unlisted {:?}",
            rep.checks.len(),
            rep.unlisted
        );
        for c in rep.disagreements() {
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
                "  {:28} {:28} {} neutral {:+7.2} mm, range {:+7.2}..{:+7.2} mm, wrong at {} deg",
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
