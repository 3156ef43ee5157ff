//! Property: for any recording and any plate load, the segment forces sum to the plate's
//! force (1e-9 N; the remainder of the rounding goes to the largest share) and the free
//! moments to its free moment, at every plate sample the pressure covers; samples without
//! pressure get nothing and are flagged.

use proptest::prelude::*;
use talus_pressure::regions::Regions;
use talus_pressure::split::segment_pressure;
use talus_pressure::{
    ContactSettings, Format, Landmarks, PlateLoad, PlatePose, Recording, RegionRule, Unit,
    find_contacts, split_contact,
};

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    #[test]
    fn segment_forces_sum_to_the_plate_force(
        cells in proptest::collection::vec(prop_oneof![Just(0.0), 0.0f64..60.0], 12 * 8 * 6),
        plate in proptest::collection::vec((-2000.0f64..2000.0, -2000.0f64..2000.0, -2000.0f64..2000.0, 0.0f64..1.0), 1..40),
        offset in -0.02f64..0.02,
        yaw in -3.2f64..3.2,
    ) {
        let rec = Recording {
            times: (0..6).map(|f| f as f64 * 0.01).collect(),
            rows: 12, cols: 8,
            pitch: [7.62e-3, 5.08e-3],
            unit: Unit::NPerCm2,
            values: cells,
            format: Format::RsScan,
        };
        let at = |r: f64, c: f64| [r * 7.62e-3, c * 5.08e-3];
        let regions = Regions::new(
            Landmarks { calcaneus: at(2.0, 4.0), met5: at(8.0, 2.0), met1: at(8.5, 6.0), toes: at(11.0, 5.0) },
            RegionRule::default(),
        ).unwrap();
        let pose = PlatePose::with_yaw(yaw, [0.3, 0.0, -0.1]);
        let mut times: Vec<f64> = plate.iter().map(|p| p.3 * 0.07 - 0.01).collect();
        times.sort_by(f64::total_cmp);
        times.dedup();
        let n = times.len();
        let load = PlateLoad {
            times,
            force: plate.iter().take(n).map(|p| [p.0, p.1.abs(), p.2]).collect(),
            point: plate.iter().take(n).map(|p| [p.2 * 1e-3, 0.0, p.0 * 1e-3]).collect(),
            torque: plate.iter().take(n).map(|p| [0.0, p.0 * 1e-3, 0.0]).collect(),
        };
        for c in &find_contacts(&rec, &ContactSettings::default()).contacts {
            let sp = segment_pressure(&rec, c, &regions);
            let s = split_contact(&sp, &load, &pose, offset).unwrap();
            for i in 0..n {
                let share: f64 = s.share[i].iter().sum();
                if s.unassigned[i] || share == 0.0 {
                    prop_assert!(s.force[i].iter().flatten().all(|x| *x == 0.0));
                    continue;
                }
                // Shares of a positive total sum to 1 (rounding of 4 divisions: 1e-15).
                prop_assert!((share - 1.0).abs() < 1e-15);
                for d in 0..3 {
                    let f: f64 = s.force[i].iter().map(|k| k[d]).sum();
                    prop_assert!((f - load.force[i][d]).abs() <= 1e-9, "axis {} {} vs {}", d, f, load.force[i][d]);
                    // Free moments: share-weighted, not corrected: 4 roundings of |T| <= 2 N m.
                    let t: f64 = s.torque[i].iter().map(|k| k[d]).sum();
                    prop_assert!((t - load.torque[i][d]).abs() <= 1e-12);
                }
            }
        }
    }
}
