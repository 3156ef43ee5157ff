//! Other truths than the one the rule was checked on (tests/common/synth.rs `FootSpec`):
//! left and right feet, turned on the plate, walking either way, other pitches, noise below
//! the threshold in every sensor. Through the RSscan text; the contact, its side, the
//! footprint landmarks (within one sensor of the design) and each segment's force (1e-9 of
//! the total) by both methods.

mod common;

use common::synth::FootSpec;
use talus_pressure::regions::{Regions, footprint_landmarks};
use talus_pressure::split::segment_pressure;
use talus_pressure::write::{RsScanStyle, write_rsscan};
use talus_pressure::{
    ContactSettings, PlateSettings, RegionRule, Side, Unit, find_contacts, read_from,
};

fn specs() -> Vec<FootSpec> {
    vec![
        FootSpec {
            left: false,
            heading: 0.17,
            origin: [0.08, 0.13],
            pitch: [7.62e-3, 5.08e-3],
            rows: 48,
            cols: 50,
            noise: 0.0,
            threshold: 0.0,
        },
        // Walking -x, a left foot, pitch the other way round.
        FootSpec {
            left: true,
            heading: std::f64::consts::PI + 0.1,
            origin: [0.30, 0.12],
            pitch: [5.08e-3, 7.62e-3],
            rows: 70,
            cols: 34,
            noise: 0.0,
            threshold: 0.0,
        },
        // Turned 35 degrees, 5 mm sensors, noise up to 0.05 N with the threshold at 0.1 N.
        FootSpec {
            left: false,
            heading: -0.61,
            origin: [0.06, 0.22],
            pitch: [5e-3, 5e-3],
            rows: 56,
            cols: 56,
            noise: 0.05,
            threshold: 0.1,
        },
        FootSpec {
            left: true,
            heading: 0.6,
            origin: [0.07, 0.06],
            pitch: [5e-3, 5e-3],
            rows: 56,
            cols: 56,
            noise: 0.05,
            threshold: 0.1,
        },
    ]
}

#[test]
fn other_feet_give_their_segments_by_both_methods() {
    for (i, spec) in specs().iter().enumerate() {
        let (rec, truth) = spec.stance();
        let mut text = Vec::new();
        write_rsscan(&rec, RsScanStyle::default(), &mut text).unwrap();
        let s = PlateSettings {
            pitch_mm: Some([spec.pitch[0] * 1e3, spec.pitch[1] * 1e3]),
            unit: Some(Unit::Newton),
            rate_hz: None,
        };
        let rec = read_from(&text[..], "foot", None, &s).unwrap();
        // The 15 mm gaps between patches are up to 3 unloaded sensors at 5 mm: link 4.
        let settings = ContactSettings {
            threshold: spec.threshold,
            link: 4,
            ..ContactSettings::default()
        };
        let cs = find_contacts(&rec, &settings);
        assert_eq!(cs.contacts.len(), 1, "spec {i}");
        let c = &cs.contacts[0];
        assert!(!c.partial, "spec {i}: {:?}", c.bbox);
        assert_eq!(
            c.side,
            if spec.left { Side::Left } else { Side::Right },
            "spec {i}: {:?}",
            c.axis
        );
        let found = footprint_landmarks(&rec, c, spec.threshold).unwrap();
        let design = spec.landmarks();
        // The found landmarks are sensors of largest peak (or the heel centroid): within one
        // sensor diagonal of the bump centres.
        let diag = (spec.pitch[0].powi(2) + spec.pitch[1].powi(2)).sqrt();
        for (a, b, name) in [
            (found.calcaneus, design.calcaneus, "C"),
            (found.met5, design.met5, "M5"),
            (found.met1, design.met1, "M1"),
            (found.toes, design.toes, "T"),
        ] {
            let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
            assert!(d <= diag, "spec {i} {name}: {d} m from the design");
        }
        for (method, lm) in [("points", design), ("footprint", found)] {
            let regions = Regions::new(lm, RegionRule::default()).unwrap();
            // Design precondition: every patch sensor lies in its own region.
            for r in 0..rec.rows {
                for cc in 0..rec.cols {
                    let p = rec.sensor_centre(r, cc);
                    if let Some(k) = spec.patch_of(p) {
                        assert_eq!(
                            regions.segment_of(p).index(),
                            k,
                            "spec {i} {method}: sensor ({r}, {cc})"
                        );
                    }
                }
            }
            let sp = segment_pressure(&rec, c, &regions);
            for (j, f) in (sp.first_frame..sp.first_frame + sp.times.len()).enumerate() {
                let total: f64 = truth[f].iter().sum();
                for k in 0..4 {
                    // The same sensors summed in another order: 1e-9 of the total.
                    let err = (sp.force[j][k] - truth[f][k]).abs();
                    assert!(
                        err <= 1e-9 * total.max(1e-9),
                        "spec {i} {method} frame {f} segment {k}: {err} of {total}"
                    );
                }
            }
        }
    }
}
