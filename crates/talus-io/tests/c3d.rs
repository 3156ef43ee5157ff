//! C3D reader checked against ezc3d (fixture made by tools/c3d_reference.py from
//! shared/data/c3d/walking5.c3d).
//!
//! Precision: walking5 stores points and analog samples as 32-bit floats (about 7 significant
//! digits). ezc3d and talus-io widen the same f32 values to f64 and then compute in double, so
//! they agree far below the file's precision; the tolerances below (relative 1e-12 for values
//! that are only widened and unit-scaled, 1e-9 for values that come out of arithmetic done in
//! another order) are set from that, not from what passes.

mod common;
use common::*;
use serde_json::Value;
use talus_io::*;

const FIXTURE: &str = include_str!("fixtures/walking5_ezc3d.json");

fn close(a: f64, b: f64, rel: f64, abs: f64) -> bool {
    (a - b).abs() <= abs + rel * a.abs().max(b.abs())
}

fn v3(v: &Value) -> [Option<f64>; 3] {
    [v[0].as_f64(), v[1].as_f64(), v[2].as_f64()]
}

fn strings(v: &Value) -> Vec<String> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap().to_string())
        .collect()
}

#[test]
fn walking5_matches_ezc3d() {
    let Some(p) = shared_file("data/c3d/walking5.c3d") else {
        return;
    };
    let c = read_c3d(&p).unwrap();
    let r: Value = serde_json::from_str(FIXTURE).unwrap();
    assert!(c.warnings.is_empty(), "{:?}", c.warnings);

    // Points: labels, units, rate, frames, gaps.
    assert_eq!(c.points.labels, strings(&r["point_labels"]));
    assert_eq!(c.points.units_original, r["point_units"].as_str().unwrap());
    assert_eq!(c.points.rate, r["point_rate"].as_f64().unwrap());
    assert_eq!(
        c.points.nframes,
        r["point_frames"].as_u64().unwrap() as usize
    );
    let np = c.points.labels.len();
    for (m, n) in r["marker_nan_frames"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
    {
        let ours = (0..c.points.nframes)
            .filter(|&f| c.points.get(f, m).is_none())
            .count();
        assert_eq!(
            ours,
            n.as_u64().unwrap() as usize,
            "invalid frames of marker {m}"
        );
    }
    for s in r["marker_samples"].as_array().unwrap() {
        let (f, m) = (
            s["frame"].as_u64().unwrap() as usize,
            s["marker"].as_u64().unwrap() as usize,
        );
        let ours = c.points.positions[f * np + m];
        for (k, e) in v3(&s["xyz"]).iter().enumerate() {
            match e {
                None => assert!(ours[k].is_nan(), "frame {f} marker {m}: ezc3d NaN"),
                // widened f32 x 0.001 (mm -> m): rel 1e-12.
                Some(mm) => assert!(
                    close(ours[k], mm * 1e-3, 1e-12, 0.0),
                    "{f} {m} {k}: {} vs {mm}",
                    ours[k]
                ),
            }
        }
    }

    // Analog channels.
    let a = &c.analog;
    assert_eq!(a.labels, strings(&r["analog_labels"]));
    assert_eq!(a.units, strings(&r["analog_units"]));
    assert_eq!(a.rate, r["analog_rate"].as_f64().unwrap());
    assert_eq!(a.nsamples, r["analog_samples"].as_u64().unwrap() as usize);
    assert_eq!(a.samples_per_frame, 8);
    let nch = a.labels.len();
    for s in r["analog_sample_values"].as_array().unwrap() {
        let i = s["sample"].as_u64().unwrap() as usize;
        for (ch, e) in s["values"].as_array().unwrap().iter().enumerate() {
            // only widened and scaled by 1.0: rel 1e-12.
            assert!(
                close(a.data[i * nch + ch], e.as_f64().unwrap(), 1e-12, 0.0),
                "sample {i} ch {ch}"
            );
        }
    }
    for ch in 0..nch {
        let col = a.channel(ch);
        let min = col.iter().cloned().fold(f64::INFINITY, f64::min);
        let max = col.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let mean = col.iter().sum::<f64>() / col.len() as f64;
        assert!(
            close(min, r["analog_min"][ch].as_f64().unwrap(), 1e-12, 0.0),
            "min ch {ch}"
        );
        assert!(
            close(max, r["analog_max"][ch].as_f64().unwrap(), 1e-12, 0.0),
            "max ch {ch}"
        );
        // summation order differs from numpy's pairwise sum: rel 1e-9 plus 1e-9 absolute
        // (channel units) for means near zero.
        assert!(
            close(mean, r["analog_mean"][ch].as_f64().unwrap(), 1e-9, 1e-9),
            "mean ch {ch}"
        );
    }

    // Force platforms.
    let plates = r["platforms"].as_array().unwrap();
    assert_eq!(c.force_plates.len(), plates.len());
    for (fp, e) in c.force_plates.iter().zip(plates) {
        assert_eq!(fp.plate_type, 2);
        assert_eq!(e["unit_moment"].as_str(), Some("Nmm"));
        let corners = e["corners"].as_array().unwrap();
        for (k, cr) in corners.iter().enumerate() {
            for j in 0..3 {
                assert!(close(
                    fp.corners[k][j],
                    cr[j].as_f64().unwrap() * 1e-3,
                    1e-12,
                    0.0
                ));
            }
        }
        for s in e["samples"].as_array().unwrap() {
            let i = s["sample"].as_u64().unwrap() as usize;
            let f = v3(&s["force"]);
            let m = v3(&s["moment"]);
            let cop = v3(&s["center_of_pressure"]);
            let tz = v3(&s["Tz"]);
            for k in 0..3 {
                // F, M: a rotation and a cross product in another order: rel 1e-9, abs 1e-9 N
                // (and 1e-9 N*mm for moments).
                assert!(
                    close(fp.force[i][k], f[k].unwrap(), 1e-9, 1e-9),
                    "F s{i} {k}: {} vs {:?}",
                    fp.force[i][k],
                    f[k]
                );
                assert!(
                    close(fp.moment[i][k] * 1e3, m[k].unwrap(), 1e-9, 1e-9),
                    "M s{i} {k}"
                );
                // Free moment: ezc3d's Tz vector has ~1e-13 N*mm rounding noise in x, y where
                // ours is exactly 0; abs 1e-9 N*mm.
                assert!(
                    close(fp.free_moment[i][k] * 1e3, tz[k].unwrap(), 1e-9, 1e-9),
                    "Tz s{i} {k}: {} vs {:?}",
                    fp.free_moment[i][k] * 1e3,
                    tz[k]
                );
            }
            // COP is -My/Fz: only defined under load; compare when |Fz| > 10 N. Relative
            // 1e-9 of the lab coordinate (mm) as above.
            if f[2].unwrap().abs() > 10.0 {
                for (k, ck) in cop.iter().enumerate() {
                    assert!(
                        close(fp.cop[i][k] * 1e3, ck.unwrap(), 1e-9, 1e-9),
                        "COP s{i} {k}"
                    );
                }
            }
        }
    }
    // Sign convention: lab z is up for walking5 (POINT:Y_SCREEN = +Z, corners at z = 0), and
    // its channels hold the reaction (+775 N up in ezc3d's output): the detection must say so
    // and the ground reaction must point up under load, with the COP unchanged.
    for fp in &c.force_plates {
        assert!(fp.stores_reaction);
        let g = fp.ground_reaction();
        let (imax, _) = g.force.iter().enumerate().fold((0, 0.0), |acc, (i, f)| {
            if f[2].abs() > acc.1 {
                (i, f[2].abs())
            } else {
                acc
            }
        });
        assert!(g.force[imax][2] > 0.0);
        assert_eq!(g.point, fp.cop);
        assert_eq!(g.force[imax], fp.force[imax]);
    }
}

#[test]
fn walking5_parameters_and_info() {
    let Some(p) = shared_file("data/c3d/walking5.c3d") else {
        return;
    };
    let c = read_c3d(&p).unwrap();
    assert_eq!(c.processor, Processor::Intel);
    let used = c.parameter("point", "used").unwrap().as_f64s().unwrap();
    assert_eq!(used, [c.points.labels.len() as f64]);
    let info = data_file_info(&p).unwrap();
    assert_eq!(info.kind, DataKind::C3d);
    assert_eq!(info.frames, c.points.nframes);
    assert_eq!(info.force_plates.len(), 2);
    assert_eq!(
        info.time_range,
        Some((0.0, (c.points.nframes - 1) as f64 / c.points.rate))
    );
    let json = serde_json::to_string(&info).unwrap();
    let back: DataFileInfo = serde_json::from_str(&json).unwrap();
    assert_eq!(back, info);
    assert!(info.to_string().contains("force plate 2: type 2"));
}
