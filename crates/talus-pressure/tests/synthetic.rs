//! A synthetic stance with known answers (tests/common/synth.rs), written in the RSscan
//! layout and read back: the contact, both region methods and the split recover each
//! segment's force and centre of pressure.

mod common;

use common::synth::{self, PATCHES, PITCH};
use talus_pressure::contacts::Contacts;
use talus_pressure::regions::{Regions, footprint_landmarks};
use talus_pressure::split::{SegmentPressure, segment_pressure};
use talus_pressure::write::{RsScanStyle, write_rsscan};
use talus_pressure::{
    ContactSettings, PlateLoad, PlatePose, PlateSettings, RegionRule, Side, Unit, find_contacts,
    read_from, split_contact,
};

fn settings() -> PlateSettings {
    PlateSettings {
        pitch_mm: Some([7.62, 5.08]),
        unit: Some(Unit::Newton),
        rate_hz: None,
    }
}

/// The synthetic stance through the RSscan text (English or Dutch, point or comma).
fn via_rsscan(style: RsScanStyle) -> talus_pressure::Recording {
    let (rec, _) = synth::stance();
    let mut text = Vec::new();
    write_rsscan(&rec, style, &mut text).unwrap();
    read_from(&text[..], "synthetic", Some(text.len() as u64), &settings()).unwrap()
}

#[test]
fn rsscan_layout_round_trips_bit_for_bit() {
    let (rec, _) = synth::stance();
    for (dutch, decimal_comma) in [(false, false), (true, true), (true, false), (false, true)] {
        let back = via_rsscan(RsScanStyle {
            dutch,
            decimal_comma,
        });
        // Shortest round-trip digits: every value and time reads back exactly (times through
        // ms: t * 1e3 / 1e3 may differ from t by one ulp, so they are compared to 1e-15 s).
        assert_eq!(
            back.values, rec.values,
            "dutch {dutch} comma {decimal_comma}"
        );
        for (a, b) in back.times.iter().zip(&rec.times) {
            assert!((a - b).abs() < 1e-15, "{a} vs {b}");
        }
        assert_eq!((back.rows, back.cols), (rec.rows, rec.cols));
    }
}

fn contact() -> (talus_pressure::Recording, Contacts) {
    let rec = via_rsscan(RsScanStyle::default());
    let cs = find_contacts(&rec, &ContactSettings::default());
    (rec, cs)
}

#[test]
fn one_right_contact_not_partial() {
    let (_, cs) = contact();
    assert_eq!(
        cs.contacts.len(),
        1,
        "the four patches are one foot (gaps <= 2 sensors)"
    );
    let c = &cs.contacts[0];
    // Loads are zero at stance fractions 0 and 1 (frames 5 and 85): loaded frames 6 to 84.
    assert_eq!((c.first_frame, c.last_frame), (6, 84));
    assert!(!c.partial);
    assert_eq!(c.side, Side::Right, "the midfoot patch lies lateral (-y)");
    // Walking +x: the axis points along +x (the patches are symmetric about column 20
    // except the lateral midfoot and medial toes, which tilt it by a few degrees at most).
    assert!(c.axis.direction[0] > 0.99, "{:?}", c.axis);
}

/// The borders of `regions` fall in the gaps between patches, at least `margin` (m) from
/// the nearest sensor centre of each patch along x (the borders run across the foot; the
/// tilted metatarsophalangeal line is checked at every sensor of the neighbouring patches).
fn borders_between_patches(regions: &Regions, rec: &talus_pressure::Recording) {
    for (k, (rows, cols, _)) in PATCHES.iter().enumerate() {
        for r in rows[0]..=rows[1] {
            for c in cols[0]..=cols[1] {
                let p = rec.sensor_centre(r, c);
                assert_eq!(
                    regions.segment_of(p).index(),
                    k,
                    "sensor ({r}, {c}) of patch {k} falls in another region: {regions:?}"
                );
            }
        }
    }
}

fn check_segments(sp: &SegmentPressure, truth: &synth::Truth) {
    let first = sp.first_frame;
    for (i, f) in (first..first + sp.times.len()).enumerate() {
        let total: f64 = truth.force[f].iter().sum();
        for k in 0..4 {
            // Forces: the same sensors summed in another order: 1e-9 of the total.
            let err = (sp.force[i][k] - truth.force[f][k]).abs();
            assert!(
                err <= 1e-9 * total,
                "frame {f} segment {k}: {err} N of {total} N"
            );
            // Centres of pressure: the analytic bump centre; the sensors sample it at the
            // pitch, so within one pitch on each axis.
            if truth.force[f][k] > 1e-6 * total {
                let c = sp.cop(i, k);
                let t = truth.cop[f][k];
                assert!(
                    (c[0] - t[0]).abs() < PITCH[0] && (c[1] - t[1]).abs() < PITCH[1],
                    "frame {f} segment {k}: cop {c:?} vs {t:?}"
                );
            }
        }
    }
}

#[test]
fn points_method_recovers_each_segment() {
    let (rec, cs) = contact();
    let (_, truth) = synth::stance();
    let c = &cs.contacts[0];
    let regions = Regions::new(synth::landmarks(), RegionRule::default()).unwrap();
    borders_between_patches(&regions, &rec);
    let sp = segment_pressure(&rec, c, &regions);
    check_segments(&sp, &truth);
}

#[test]
fn footprint_method_finds_the_landmarks_and_recovers_each_segment() {
    let (rec, cs) = contact();
    let (_, truth) = synth::stance();
    let c = &cs.contacts[0];
    let lm = footprint_landmarks(&rec, c, 0.0).unwrap();
    let given = synth::landmarks();
    // The heel centroid of a symmetric peak image is the patch centre (to rounding); the
    // heads and the toes are the sensors of largest peak: the bump centres.
    let near = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9;
    assert!(
        near(lm.met1, given.met1) && near(lm.met5, given.met5),
        "{lm:?}"
    );
    assert!(near(lm.toes, given.toes), "{lm:?}");
    assert!(
        (lm.calcaneus[0] - given.calcaneus[0]).abs() < 1e-9,
        "{lm:?}"
    );
    assert!(
        (lm.calcaneus[1] - given.calcaneus[1]).abs() < 1e-9,
        "{lm:?}"
    );
    let regions = Regions::new(lm, RegionRule::default()).unwrap();
    borders_between_patches(&regions, &rec);
    let sp = segment_pressure(&rec, c, &regions);
    check_segments(&sp, &truth);
}

#[test]
fn split_gives_each_segment_its_share_of_the_plate_load() {
    let (rec, cs) = contact();
    let (_, truth) = synth::stance();
    let c = &cs.contacts[0];
    let regions = Regions::new(synth::landmarks(), RegionRule::default()).unwrap();
    let sp = segment_pressure(&rec, c, &regions);
    let pose = PlatePose::with_yaw(0.3, [0.5, 0.01, -0.2]);
    // The plate: vertical force = the pressure's total, a shear, a free moment about the
    // vertical; its centre of pressure that of the pressure, at the plate's frames.
    let mut plate = PlateLoad {
        times: Vec::new(),
        force: Vec::new(),
        point: Vec::new(),
        torque: Vec::new(),
    };
    for f in 0..rec.nframes() {
        let total: f64 = truth.force[f].iter().sum();
        let (mut mx, mut my) = (0.0, 0.0);
        if (sp.first_frame..sp.first_frame + sp.times.len()).contains(&f) {
            for m in &sp.moment[f - sp.first_frame] {
                mx += m[0];
                my += m[1];
            }
        }
        let cop = if total > 0.0 {
            [mx / total, my / total]
        } else {
            [0.0; 2]
        };
        plate.times.push(rec.times[f]);
        plate.force.push([0.2 * total, total, -0.05 * total]);
        plate.point.push(pose.to_lab(cop));
        plate.torque.push([0.0, 0.01 * total, 0.0]);
    }
    let s = split_contact(&sp, &plate, &pose, 0.0).unwrap();
    for f in 0..rec.nframes() {
        let total: f64 = truth.force[f].iter().sum();
        for k in 0..4 {
            let share = if total > 0.0 {
                truth.force[f][k] / total
            } else {
                0.0
            };
            for d in 0..3 {
                // Share times force, the shares from sums in another order: 1e-9 of |F|.
                let want = share * plate.force[f][d];
                let err = (s.force[f][k][d] - want).abs();
                assert!(
                    err <= 1e-9 * total.max(1.0),
                    "frame {f} segment {k} axis {d}: {err}"
                );
            }
        }
        // Plate COP = pressure COP: the moment residual is rounding only (forces ~100 N,
        // lever arms ~1 m: 1e-9 N m).
        assert!(
            s.moment_residual[f] < 1e-9,
            "frame {f}: {}",
            s.moment_residual[f]
        );
        assert!(!s.unassigned[f] || total == 0.0);
    }
}

#[test]
fn registration_recovers_a_known_time_offset_and_plate_pose() {
    let (rec, cs) = contact();
    let (_, truth) = synth::stance();
    let c = &cs.contacts[0];
    let regions = Regions::new(synth::landmarks(), RegionRule::default()).unwrap();
    let sp = segment_pressure(&rec, c, &regions);
    let (tau0, yaw0, origin0) = (0.0437, 0.35, [1.2, 0.004, -0.3]);
    let pose0 = PlatePose::with_yaw(yaw0, origin0);
    // The plate samples the stance at the pressure's frames shifted by tau0 (so its truth is
    // the frames' own totals and centres of pressure, computed here sensor by sensor).
    let mut plate = PlateLoad {
        times: Vec::new(),
        force: Vec::new(),
        point: Vec::new(),
        torque: Vec::new(),
    };
    for f in 0..rec.nframes() {
        let (mut w, mut x, mut y) = (0.0, 0.0, 0.0);
        for r in 0..rec.rows {
            for cc in 0..rec.cols {
                let v = rec.frame(f)[r * rec.cols + cc];
                let p = rec.sensor_centre(r, cc);
                (w, x, y) = (w + v, x + v * p[0], y + v * p[1]);
            }
        }
        assert!((w - truth.force[f].iter().sum::<f64>()).abs() <= 1e-9 * w.max(1.0));
        plate.times.push(rec.times[f] - tau0);
        plate.force.push([0.1 * w, w, 0.0]);
        plate.point.push(if w > 0.0 {
            pose0.to_lab([x / w, y / w])
        } else {
            [0.0; 3]
        });
        plate.torque.push([0.0; 3]);
    }
    let reg = talus_pressure::register(&sp, &plate).unwrap();
    // r(tau) is 1 exactly at tau0 (the plate's samples fall on the frames) and the search
    // stops at 1e-7 s: 2e-7 s.
    assert!((reg.time_offset - tau0).abs() < 2e-7, "{reg:?}");
    assert!(reg.correlation > 1.0 - 1e-9, "{reg:?}");
    // The centres of pressure then differ by their speed (< 2 m/s) x 2e-7 s: yaw within 1e-5
    // rad over a ~0.1 m spread of points, origin within 1e-5 m, residual below 1e-6 m.
    assert!((reg.yaw - yaw0).abs() < 1e-5, "{reg:?}");
    for d in 0..3 {
        assert!((reg.pose.origin[d] - origin0[d]).abs() < 1e-5, "{reg:?}");
    }
    assert!(reg.cop_rms < 1e-6, "{reg:?}");
}
