//! End to end on the demo's foot: a pressure recording made from the demo's synthetic stance
//! (each region's vertical load spread over a ring of sensors centred on its centre of
//! pressure, so that the recording's centre of pressure is the plate's), `talus grf split` of
//! the demo's total ground reaction, then `talus id` with the four segment loads and with the
//! single load on the calcaneus: the moments above the calcaneus (ankle, subtalar) agree, the
//! split moves load between the foot segments only; the Chopart and tarsometatarsal moments
//! change.

mod common;

use std::path::Path;

use common::{talus, temp_dir};
use talus_io::read_sto;
use talus_osim::setup::{ExternalForce, ExternalLoads};
use talus_pressure::write::{RsScanStyle, write_rsscan};
use talus_pressure::{Format, Recording, Unit};

const PITCH: f64 = 0.01;
/// Plate frame origin in the lab: plate x -> lab X, plate y -> lab -Z (NOTATION.md).
const ORIGIN: [f64; 3] = [-0.15, 0.0, 0.30];

/// Spreads `force` (N) over 8 points on a circle of 20 mm around `c` (plate frame, m), each
/// split bilinearly over the 4 sensor centres around it: the sensors' force-weighted centroid
/// is `c` (to rounding).
fn splat(rec: &mut Recording, f: usize, c: [f64; 2], force: f64) {
    let n = rec.nsensors();
    for k in 0..8 {
        let a = k as f64 * std::f64::consts::FRAC_PI_4;
        let p = [c[0] + 0.02 * a.cos(), c[1] + 0.02 * a.sin()];
        let (u, v) = (p[0] / PITCH - 0.5, p[1] / PITCH - 0.5);
        let (r, cc) = (u.floor(), v.floor());
        let (fu, fv) = (u - r, v - cc);
        for (dr, dc, w) in [
            (0, 0, (1.0 - fu) * (1.0 - fv)),
            (1, 0, fu * (1.0 - fv)),
            (0, 1, (1.0 - fu) * fv),
            (1, 1, fu * fv),
        ] {
            let (rr, ccc) = (r as usize + dr, cc as usize + dc);
            rec.values[f * n + rr * rec.cols + ccc] += force / 8.0 * w;
        }
    }
}

fn column(t: &talus_io::Table, name: &str) -> Vec<f64> {
    t.column(name).unwrap_or_else(|| panic!("no column {name}"))
}

fn id(dir: &Path, xml: &Path, out: &str) -> talus_io::Table {
    let out = dir.join(out);
    let (code, _, err) = talus(&[
        "id",
        "--model",
        dir.join("demo/foot_8dof_r.osim").to_str().unwrap(),
        "--coordinates",
        dir.join("demo/ik.mot").to_str().unwrap(),
        "--external-loads",
        xml.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    read_sto(&out).unwrap()
}

#[test]
fn split_then_id_keeps_the_ankle_moment_and_moves_load_between_foot_segments() {
    let d = temp_dir("pressure_id", "demo");
    let demo = d.join("demo");
    let (code, _, err) = talus(&["demo", "--out", demo.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, 0, "{err}");
    let grf = read_sto(demo.join("grf.mot")).unwrap();
    let bodies = ["calcn_r", "midfoot_r", "forefoot_r", "toes_r"];
    // The pressure recording at the GRF's times: 40 x 30 sensors of 10 mm.
    let (rows, cols) = (40, 30);
    let mut rec = Recording {
        times: grf.time.clone(),
        rows,
        cols,
        pitch: [PITCH, PITCH],
        unit: Unit::Newton,
        values: vec![0.0; grf.nrows() * rows * cols],
        format: Format::RsScan,
    };
    for f in 0..grf.nrows() {
        for b in bodies {
            let fy = column(&grf, &format!("{b}_ground_force_vy"))[f];
            let px = column(&grf, &format!("{b}_ground_force_px"))[f];
            let pz = column(&grf, &format!("{b}_ground_force_pz"))[f];
            if fy > 0.0 {
                splat(&mut rec, f, [px - ORIGIN[0], ORIGIN[2] - pz], fy);
            }
        }
    }
    let mut text = Vec::new();
    write_rsscan(&rec, RsScanStyle::default(), &mut text).unwrap();
    let pressure = d.join("stance.txt");
    std::fs::write(&pressure, text).unwrap();
    // Landmarks: the regions' mean centres of pressure (the heads 15 mm either side).
    let mean = |b: &str, axis: &str| {
        let (v, w) = (
            column(&grf, &format!("{b}_ground_force_p{axis}")),
            column(&grf, &format!("{b}_ground_force_vy")),
        );
        let s: f64 = w.iter().sum();
        v.iter().zip(&w).map(|(x, y)| x * y).sum::<f64>() / s
    };
    let plate = |b: &str| {
        [
            (mean(b, "x") - ORIGIN[0]) * 1e3,
            (ORIGIN[2] - mean(b, "z")) * 1e3,
        ]
    };
    let (cal, fore, toes) = (plate("calcn_r"), plate("forefoot_r"), plate("toes_r"));
    let points = d.join("points.txt");
    std::fs::write(
        &points,
        format!(
            "0 calcaneus {} {}\n0 met5 {} {}\n0 met1 {} {}\n0 toes {} {}\n",
            cal[0],
            cal[1],
            fore[0],
            fore[1] - 15.0,
            fore[0],
            fore[1] + 15.0,
            toes[0],
            toes[1]
        ),
    )
    .unwrap();
    let split = d.join("split");
    let origin = ORIGIN.map(|v| v.to_string());
    let (code, out, err) = talus(&[
        "grf",
        "split",
        "--pressure",
        pressure.to_str().unwrap(),
        "--pitch",
        "10",
        "10",
        "--unit",
        "N",
        "--link",
        "8",
        "--grf",
        demo.join("grf.mot").to_str().unwrap(),
        "--grf-prefix",
        "total_ground_",
        "--method",
        "points",
        "--points",
        points.to_str().unwrap(),
        "--plate-origin",
        &origin[0],
        &origin[1],
        &origin[2],
        "--out-dir",
        split.to_str().unwrap(),
        "--json",
        // The demo's stance is still loaded in its last frame: a partial contact, split only
        // when named.
        "--contact",
        "0",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let residual = v["result"]["max_moment_residual_nm"].as_f64().unwrap();
    // The pressure's centre of pressure is the plate's to rounding: residual ~1e-12 N m.
    assert!(residual < 1e-9, "{v}");
    assert_eq!(v["result"]["unassigned_samples"], 0, "{v}");
    assert_eq!(v["result"]["partial"], true, "{v}");
    // The single plate load on the calcaneus, from the same file.
    let single = demo.join("single.xml");
    let x = ExternalLoads {
        name: "single".into(),
        forces: vec![ExternalForce {
            name: "plate".into(),
            applied_to_body: "calcn_r".into(),
            force_expressed_in_body: "ground".into(),
            point_expressed_in_body: "ground".into(),
            force_identifier: Some("total_ground_force_v".into()),
            point_identifier: Some("total_ground_force_p".into()),
            ..Default::default()
        }],
        datafile: Some("grf.mot".into()),
        ..Default::default()
    };
    std::fs::write(&single, x.to_xml()).unwrap();
    let one = id(&d, &single, "id_single.sto");
    let four = id(&d, &split.join("grf_segments.xml"), "id_split.sto");
    let peak = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    // Above the calcaneus the two loads are the same wrench: equal to 1e-6 of the peak
    // (residual 1e-9 N m; the .mot's digits and ID's arithmetic are far below).
    for q in ["ankle_pfdf_r_moment", "subtalar_inev_r_moment"] {
        let (a, b) = (column(&one, q), column(&four, q));
        let diff = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(diff <= 1e-6 * peak(&a), "{q}: {diff} of peak {}", peak(&a));
        eprintln!(
            "{q}: largest difference {diff:.3e} N m of peak {:.3} N m",
            peak(&a)
        );
    }
    // Below it the single load on the calcaneus leaves the distal joints unloaded; the split
    // loads them: the Chopart and tarsometatarsal moments change by a good part of their peak.
    for q in ["chopart_obl_r_moment", "tarsometatarsal_1r_r_moment"] {
        let (a, b) = (column(&one, q), column(&four, q));
        let diff = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(diff > 0.1 * peak(&b), "{q}: {diff} of peak {}", peak(&b));
        eprintln!(
            "{q}: single-load peak {:.3}, split peak {:.3} N m",
            peak(&a),
            peak(&b)
        );
    }
}
