//! Gait events on OpenSim's example walk (subject01 walk1: two force plates at 600 Hz, 41
//! markers at 60 Hz): from the plates, against an independent scan of the same columns; and
//! from the markers by Zeni's method, against the plates (the published accuracy of the
//! method is the test).

use talus_tools::events::{self, EventKind, Side};

const GRF: &str = "data/opensim/subject01_gait2354/subject01_walk1_grf.mot";
const TRC: &str = "data/opensim/subject01_gait2354/subject01_walk1.trc";

#[test]
fn walk1_events_from_plates_and_markers() {
    let Some(grf) = talus_testkit::shared_or_skip("gait_events", GRF) else {
        return;
    };
    let Some(trc) = talus_testkit::shared_or_skip("gait_events", TRC) else {
        return;
    };
    let t = talus_io::read_sto(&grf).expect("grf");
    // subject01_walk1_grf.xml: the plate of prefix "ground_force_" under calcn_r, "1_ground_force_"
    // under calcn_l.
    let mut plates = Vec::new();
    for (prefix, side) in [
        ("ground_force_", Side::Right),
        ("1_ground_force_", Side::Left),
    ] {
        let fy = t.column(&format!("{prefix}vy")).expect("vy");
        plates.extend(events::plate_events(&t.time, &fy, 20.0, side, prefix));
        // Independent scan: the first sample above 20 N after one at or below, and the
        // reverse; each plate event lies between those two samples, except where the contact
        // (from crossing to crossing, or to the record's end) is shorter than the documented
        // 50 ms (a blip, or a step cut by the record's end).
        let n = fy.len();
        let loaded = |k: usize| fy[k] > 20.0;
        for k in 1..n {
            let up = !loaded(k - 1) && loaded(k);
            let down = loaded(k - 1) && !loaded(k);
            if !(up || down) {
                continue;
            }
            let (start, end) = if up {
                (k, (k..n).find(|&j| !loaded(j)).unwrap_or(n - 1))
            } else {
                ((0..k).rev().find(|&j| !loaded(j)).map_or(0, |j| j + 1), k)
            };
            if t.time[end] - t.time[start] < events::MIN_CONTACT_S {
                continue;
            }
            let kind = if up {
                EventKind::FootStrike
            } else {
                EventKind::FootOff
            };
            let found = plates
                .iter()
                .filter(|e| e.side == side && e.kind == kind)
                .any(|e| e.time >= t.time[k - 1] && e.time <= t.time[k]);
            assert!(
                found,
                "{prefix}: crossing at {} s not found: {plates:?}",
                t.time[k]
            );
        }
    }
    let strikes = |side| {
        plates
            .iter()
            .filter(|e| e.side == side && e.kind == EventKind::FootStrike)
            .map(|e| e.time)
            .collect::<Vec<_>>()
    };
    // The events CycleSpec::subject01_walk1 cites (talus-synth): right heel strikes 0.6183 and
    // 1.8533 s, left 1.2467 s (to the 1/600 s of the plate's sampling).
    let r = strikes(Side::Right);
    let l = strikes(Side::Left);
    eprintln!("plate events: {plates:#?}");
    assert!(r.iter().any(|t| (t - 0.6183).abs() < 2e-3), "{r:?}");
    assert!(r.iter().any(|t| (t - 1.8533).abs() < 2e-3), "{r:?}");
    assert!(l.iter().any(|t| (t - 1.2467).abs() < 2e-3), "{l:?}");
    // Zeni's events from the markers, against the plates'.
    let m = talus_io::read_trc(&trc)
        .expect("trc")
        .to_markers("walk1")
        .expect("markers");
    let id = |n: &str| m.find(n).unwrap_or_else(|| panic!("marker {n}"));
    let mut zeni = events::zeni_events(
        &m,
        id("R.Heel"),
        id("R.Toe.Tip"),
        id("V.Sacral"),
        Side::Right,
    );
    zeni.extend(events::zeni_events(
        &m,
        id("L.Heel"),
        id("L.Toe.Tip"),
        id("V.Sacral"),
        Side::Left,
    ));
    eprintln!("Zeni events: {zeni:#?}");
    let mut compared = 0;
    // Zeni's extrema need ZENI_WINDOW_S of data on each side: plate events nearer the
    // trial's ends are not compared.
    let (t0, t1) = (m.time()[0], m.time()[m.nframes() - 1]);
    let w = events::ZENI_WINDOW_S;
    for p in plates.iter().filter(|p| p.time > t0 + w && p.time < t1 - w) {
        let Some(z) = zeni
            .iter()
            .filter(|z| z.side == p.side && z.kind == p.kind)
            .min_by(|a, b| (a.time - p.time).abs().total_cmp(&(b.time - p.time).abs()))
        else {
            continue;
        };
        let d = z.time - p.time;
        eprintln!(
            "{:?} {:?}: plate {:.4} s, Zeni {:.4} s ({:+.1} ms)",
            p.side,
            p.kind,
            p.time,
            z.time,
            1e3 * d
        );
        // Zeni et al. 2008 report their heel strikes within 16 ms and toe offs within 9 ms
        // of a plate's on average, individual events within about 2-3 frames; at 60 Hz, 3
        // frames are 50 ms.
        assert!(
            d.abs() < 0.05,
            "{:?} {:?}: Zeni {d:+.3} s from the plate",
            p.side,
            p.kind
        );
        compared += 1;
    }
    assert!(
        compared >= 4,
        "only {compared} plate events had a Zeni event beside them"
    );
}
