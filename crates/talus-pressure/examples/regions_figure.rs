//! Writes `doc/regions.svg`: the region rule on the synthetic stance of the tests (four load
//! patches), with the landmarks given (`points`) and found (`footprint`).
//!
//! `cargo run --release -p talus-pressure --example regions_figure -- crates/talus-pressure/doc/regions.svg [OUT.png]`

#[allow(dead_code)]
#[path = "../tests/common/synth.rs"]
mod synth;

use talus_pressure::picture::{contacts_png, contacts_svg};
use talus_pressure::regions::{Regions, footprint_landmarks};
use talus_pressure::{ContactSettings, RegionRule, find_contacts};

fn main() {
    let out = std::env::args().nth(1).expect("give the output path");
    let (rec, _) = synth::stance();
    let cs = find_contacts(&rec, &ContactSettings::default());
    let c = &cs.contacts[0];
    let given = Regions::new(synth::landmarks(), RegionRule::default()).expect("regions");
    let found = Regions::new(
        footprint_landmarks(&rec, c, 0.0).expect("landmarks"),
        RegionRule::default(),
    )
    .expect("regions");
    let panels = [
        (c, Some(&given), "points: landmarks given".to_string()),
        (c, Some(&found), "footprint: landmarks found".to_string()),
    ];
    if let Some(png) = std::env::args().nth(2) {
        std::fs::write(png, contacts_png(&rec, &panels).expect("png")).expect("write");
    }
    let svg = contacts_svg(&rec, &panels);
    let svg = svg.replacen(
        "<rect",
        "<desc>talus-pressure region rule on the synthetic stance of tests/common/synth.rs: borders at 0.30 and 0.60 of |M - C| from C across the axis, and the metatarsophalangeal line half-way from the heads to the toes point; C calcaneus, M5 and M1 metatarsal heads, T toes</desc>\n<rect",
        1,
    );
    std::fs::write(&out, svg).expect("write");
}
