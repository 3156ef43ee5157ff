//! End to end: the InverseDynamicsTool coordinate pipeline on subject01_walk1_ik.mot against
//! OpenSim 4.6's classes (fixture walk1_pipeline.json from tools/signal_reference.py), against
//! the time column of OpenSim's own ID output, and the unfiltered path against the frame-exact
//! reference subject01_walk1_id_solver.sto. Needs $TALUS_SHARED (skips without it).

mod common;
use common::*;
use talus_signal::{
    IdCoordinateOptions, LoadFunction, opensim_external_load_functions,
    opensim_id_coordinate_pipeline,
};

fn rotational(fx: &serde_json::Value) -> Vec<bool> {
    fx["rotational"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b.as_bool().unwrap())
        .collect()
}

#[test]
fn filtered_pipeline_matches_opensim() {
    let Some(shared) = shared() else { return };
    let fx = fixture("walk1_pipeline.json");
    let ik = shared.join("data/opensim/reference/subject01_gait2354/subject01_walk1_ik.mot");
    let (labels, time, cols, in_degrees) = read_sto(&ik);
    assert!(in_degrees);
    assert_eq!(time.len(), 151);
    let expected_labels: Vec<String> = fx["labels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap().to_string())
        .collect();
    assert_eq!(labels, expected_labels);
    let f = &fx["filtered"];
    let opts = IdCoordinateOptions {
        lowpass_cutoff_hz: 6.0,
        time_range: (0.0, 2.5),
        in_degrees,
        rotational: rotational(&fx),
        spline_fit: talus_signal::SplineFit::OpenSimSearch,
    };
    let out = opensim_id_coordinate_pipeline(&table(&labels, &time, &cols), &opts).unwrap();

    // Rows: exactly OpenSim's (bit for bit): 157 rows from -0.002 s on the resampled grid.
    assert_eq!(out.time.len(), 157);
    assert_eq!(out.time, f64s(&f["times"]));
    assert_eq!(out.processed.time, f64s(&f["processed_time"]));
    assert!(out.resampled);
    assert!((out.time[0] + 0.002).abs() < 1e-12 && (out.time[156] - 2.494).abs() < 1e-12);

    // Intermediate: padded, resampled, filtered columns. The fixture holds them before the
    // degree->radian step; apply OpenSim's factor to compare with ours.
    for (name, expected) in f["filtered_degrees"].as_object().unwrap() {
        let c = labels.iter().position(|l| l == name).unwrap();
        let factor = if opts.rotational[c] {
            talus_signal::DEGREES_TO_RADIANS
        } else {
            1.0
        };
        let expected: Vec<f64> = f64s(expected).iter().map(|v| v * factor).collect();
        let e = rel_err(&out.processed.columns().unwrap()[c], &expected, 1e-300);
        // Tolerance 0: bit-exact (see storage_opensim.rs: only glibc tan() is not pure
        // IEEE arithmetic on this path).
        assert!(e == 0.0, "{name}: filtered column error {e:e}");
    }

    // q, qd, qdd of every coordinate at the sampled rows.
    let rows: Vec<usize> = f["sample_rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap() as usize)
        .collect();
    let mut worst = [0.0_f64; 3];
    for (k, (kind, ours)) in [("q", &out.q), ("qd", &out.qd), ("qdd", &out.qdd)]
        .into_iter()
        .enumerate()
    {
        for (c, expected) in f64s2(&f[kind]).iter().enumerate() {
            let got: Vec<f64> = rows.iter().map(|&r| ours[c][r]).collect();
            // floor 1e-12: a column that is identically ~0 is compared absolutely.
            let e = rel_err(&got, expected, 1e-12);
            worst[k] = worst[k].max(e);
            // Tolerance 0 (bit-exact): every step reproduces OpenSim's operation order; the only
            // libm call is glibc tan() in the filter coefficients, the same function OpenSim
            // calls. With another C library an ulp-level tolerance would be needed.
            assert!(e == 0.0, "{kind} of {}: {e:e}", labels[c]);
        }
    }
    eprintln!("walk1 filtered worst relative error q/qd/qdd: {worst:?}");

    // Default time range keeps the padded rows.
    let all = opensim_id_coordinate_pipeline(
        &table(&labels, &time, &cols),
        &IdCoordinateOptions {
            time_range: (f64::NEG_INFINITY, f64::INFINITY),
            ..opts.clone()
        },
    )
    .unwrap();
    let d = &fx["filtered_default_range"];
    assert_eq!(all.time.len() as u64, d["n_times"].as_u64().unwrap());
    assert_eq!(all.time[0], d["first"].as_f64().unwrap());
    assert_eq!(*all.time.last().unwrap(), d["last"].as_f64().unwrap());
}

#[test]
fn output_rows_match_opensim_id_output_file() {
    // The time column of OpenSim's own InverseDynamicsTool output (written with 8 decimals).
    let Some(shared) = shared() else { return };
    let fx = fixture("walk1_pipeline.json");
    let base = shared.join("data/opensim/reference/subject01_gait2354");
    let (labels, time, cols, in_degrees) = read_sto(&base.join("subject01_walk1_ik.mot"));
    let (_, id_time, _, _) = read_sto(&base.join("subject01_walk1_id_grf.sto"));
    let opts = IdCoordinateOptions {
        lowpass_cutoff_hz: 6.0,
        time_range: (0.0, 2.5),
        in_degrees,
        rotational: rotational(&fx),
        spline_fit: talus_signal::SplineFit::OpenSimSearch,
    };
    let out = opensim_id_coordinate_pipeline(&table(&labels, &time, &cols), &opts).unwrap();
    assert_eq!(out.time.len(), id_time.len());
    for (a, b) in out.time.iter().zip(&id_time) {
        // 5e-9: the file prints times with 8 decimals.
        assert!((a - b).abs() <= 5e-9, "{a} vs {b}");
    }
}

#[test]
fn unfiltered_pipeline_matches_opensim_and_id_solver_reference() {
    let Some(shared) = shared() else { return };
    let fx = fixture("walk1_pipeline.json");
    let base = shared.join("data/opensim/reference/subject01_gait2354");
    let (labels, time, cols, in_degrees) = read_sto(&base.join("subject01_walk1_ik.mot"));
    let opts = IdCoordinateOptions {
        lowpass_cutoff_hz: -1.0,
        time_range: (0.0, 2.5),
        in_degrees,
        rotational: rotational(&fx),
        spline_fit: talus_signal::SplineFit::OpenSimSearch,
    };
    let out = opensim_id_coordinate_pipeline(&table(&labels, &time, &cols), &opts).unwrap();
    assert_eq!(out.time, time, "no filter: the rows are the file's rows");
    assert!(out.filter_dt.is_none() && !out.resampled);
    let f = &fx["unfiltered"];
    let rows: Vec<usize> = f["sample_rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap() as usize)
        .collect();
    for (kind, ours) in [("q", &out.q), ("qd", &out.qd), ("qdd", &out.qdd)] {
        for (c, expected) in f64s2(&f[kind]).iter().enumerate() {
            let got: Vec<f64> = rows.iter().map(|&r| ours[c][r]).collect();
            // Tolerance 0: no libm on this path (pure GCV arithmetic), bit-exact.
            assert_eq!(&got, expected, "{kind} of {}", labels[c]);
        }
    }
    // Independent file written by the lead's script with InverseDynamicsSolver inputs
    // (10 significant digits).
    let (sl, st, sc, _) = read_sto(&base.join("subject01_walk1_id_solver.sto"));
    assert_eq!(st, time);
    for (c, name) in labels.iter().enumerate() {
        for (suffix, ours) in [("_q", &out.q), ("_qd", &out.qd), ("_qdd", &out.qdd)] {
            let Some(k) = sl.iter().position(|l| *l == format!("{name}{suffix}")) else {
                panic!("{name}{suffix} missing in id_solver reference");
            };
            let e = rel_err(&ours[c], &sc[k], 1e-9);
            // 1e-9: the reference prints 10 significant digits.
            assert!(e <= 1e-9, "{name}{suffix}: {e:e}");
        }
    }
}

#[test]
fn grf_functions_match_opensim_external_force() {
    let Some(shared) = shared() else { return };
    let fx = fixture("walk1_pipeline.json");
    let grf = shared.join("data/opensim/subject01_gait2354/subject01_walk1_grf.mot");
    let (labels, time, cols, _) = read_sto(&grf);
    let funcs = opensim_external_load_functions(&time, &cols).unwrap();
    assert!(funcs.iter().all(|f| matches!(f, LoadFunction::Spline(_))));
    let g = &fx["grf"];
    let t = f64s(&g["t"]);
    for (name, expected) in g["values"].as_object().unwrap() {
        let c = labels.iter().position(|l| l == name).unwrap();
        let got: Vec<f64> = t.iter().map(|&ti| funcs[c].value(ti)).collect();
        // Tolerance 0: cubic GCV spline, pure IEEE arithmetic, bit-exact.
        assert_eq!(&got, &f64s(expected), "{name}");
    }
    // The same numbers as a real ExternalForce connected to a model (getForceAtTime etc.).
    if let Some(ef) = g.get("external_force_right") {
        for (kind, prefix) in [
            ("force", "ground_force_v"),
            ("point", "ground_force_p"),
            ("torque", "ground_torque_"),
        ] {
            let rows = f64s2(&ef[kind]);
            for (axis, suffix) in ["x", "y", "z"].iter().enumerate() {
                let c = labels
                    .iter()
                    .position(|l| *l == format!("{prefix}{suffix}"))
                    .unwrap();
                for (r, &ti) in t.iter().enumerate() {
                    assert_eq!(funcs[c].value(ti), rows[r][axis], "{kind} {suffix} at {ti}");
                }
            }
        }
    }
}
