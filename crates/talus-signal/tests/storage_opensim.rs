//! Storage::pad / lowpassIIR / resample against OpenSim 4.6 (fixture from
//! tools/signal_reference.py), and butterworth_filtfilt against SciPy.

mod common;
use common::*;
use talus_signal::{
    butterworth_filtfilt, lowpass_iir_opensim, pad_reflect, storage_lowpass_iir, storage_resample,
};

#[test]
fn pad_matches_storage_pad() {
    let fx = fixture("storage_synthetic.json");
    for case in fx["pad"].as_array().unwrap() {
        let k = case["pad"].as_u64().unwrap() as usize;
        let t = pad_reflect(&f64s(&case["time_in"]), k).unwrap();
        let d = pad_reflect(&f64s(&case["data_in"]), k).unwrap();
        // Exact: one multiplication by 2 and one subtraction per value, as in Signal::Pad.
        assert_eq!(t, f64s(&case["time_out"]), "time, pad {k}");
        assert_eq!(d, f64s(&case["data_out"]), "data, pad {k}");
    }
}

#[test]
fn lowpass_iir_matches_storage_lowpass_iir() {
    let fx = fixture("storage_synthetic.json");
    let mut worst = 0.0_f64;
    for case in fx["lowpass_iir"].as_array().unwrap() {
        let fc = case["cutoff"].as_f64().unwrap();
        let dt = case["dt"].as_f64().unwrap();
        let x = f64s(&case["data_in"]);
        let y = lowpass_iir_opensim(&x, dt, fc).unwrap();
        let e = rel_err(&y, &f64s(&case["data_out"]), 1e-300);
        worst = worst.max(e);
        // Tolerance 0 (bit-exact): same operations as Signal::LowpassIIR, including the x87
        // long-double 2*pi*fc (without it the 13.7 Hz case differs by 1.4e-15), and the same
        // glibc tan(). Against another C library an ulp-level tolerance would be needed.
        assert!(e == 0.0, "cutoff {fc}, n {}: relative error {e:e}", x.len());
        // Storage::lowpassIIR with uniform steps keeps the time column.
        assert_eq!(f64s(&case["time_in"]), f64s(&case["time_out"]));
    }
    eprintln!("lowpass_iir worst relative error {worst:e}");
}

#[test]
fn resample_matches_storage_resample() {
    let fx = fixture("storage_synthetic.json");
    let r = &fx["resample"];
    let table = table(&[], &f64s(&r["time_in"]), &f64s2(&r["data_in"]));
    let (out, dt) = storage_resample(&table, r["dt_in"].as_f64().unwrap(), 5).unwrap();
    assert_eq!(dt, r["dt_out"].as_f64().unwrap());
    // Exact: the grid is the same accumulated sum, the splines are bit-exact (see gcv tests).
    assert_eq!(out.time, f64s(&r["time_out"]));
    assert_eq!(out.columns().unwrap(), f64s2(&r["data_out"]));
}

#[test]
fn lowpass_with_uneven_steps_resamples_like_opensim() {
    let fx = fixture("storage_synthetic.json");
    let r = &fx["lowpass_iir_nonuniform"];
    let table = table(&[], &f64s(&r["time_in"]), &f64s2(&r["data_in"]));
    let (out, _dt, resampled) = storage_lowpass_iir(&table, r["cutoff"].as_f64().unwrap()).unwrap();
    assert!(resampled, "1 ms rounded 60 Hz times are uneven");
    assert_eq!(out.time, f64s(&r["time_out"]), "grid must be identical");
    for (c, expected) in f64s2(&r["data_out"]).iter().enumerate() {
        let e = rel_err(&out.columns().unwrap()[c], expected, 1e-300);
        // Tolerance 0 as for lowpass_iir; resampling itself is exact.
        assert!(e == 0.0, "column {c}: {e:e}");
    }
}

#[test]
fn butterworth_matches_scipy_filtfilt() {
    let fx = fixture("butterworth.json");
    for case in fx["cases"].as_array().unwrap() {
        let order = case["order"].as_u64().unwrap() as usize;
        let fs = case["fs"].as_f64().unwrap();
        let fc = case["cutoff"].as_f64().unwrap();
        let y = butterworth_filtfilt(&f64s(&case["x"]), fs, fc, order).unwrap();
        let e = rel_err(&y, &f64s(&case["y"]), 1e-300);
        // 1e-11 (measured <= 1.1e-13): SciPy designs the filter via zpk and solves lfilter_zi with a dense linear
        // solve; the butterworth crate uses different (equivalent) formulas, so agreement is
        // to the conditioning of the coefficients, not to the last bit.
        assert!(e <= 1e-11, "order {order} fc {fc}: relative error {e:e}");
        eprintln!("butterworth order {order} fc {fc}: relative error {e:e}");
    }
}

#[test]
fn bad_filter_input_is_an_error() {
    assert!(lowpass_iir_opensim(&[1.0, 2.0, 3.0], 0.01, 5.0).is_err());
    assert!(lowpass_iir_opensim(&[1.0; 10], 0.0, 5.0).is_err());
    assert!(lowpass_iir_opensim(&[1.0; 10], 0.01, -5.0).is_err());
    assert!(butterworth_filtfilt(&[1.0; 9], 100.0, 6.0, 2).is_err());
    assert!(butterworth_filtfilt(&[1.0; 100], 100.0, 60.0, 2).is_err());
    assert!(butterworth_filtfilt(&[1.0; 100], 100.0, 6.0, 0).is_err());
    assert!(pad_reflect(&[1.0], 3).is_err());
}

#[test]
fn iir_cutoff_at_nyquist_is_clamped_like_opensim() {
    // fc >= fs/2 is replaced by 0.49 fs: both must give the same output.
    let x: Vec<f64> = (0..50).map(|i| ((i * 7919) % 13) as f64).collect();
    let a = lowpass_iir_opensim(&x, 0.01, 50.0).unwrap();
    let b = lowpass_iir_opensim(&x, 0.01, 49.0).unwrap();
    let c = lowpass_iir_opensim(&x, 0.01, 80.0).unwrap();
    assert_eq!(a, b); // exact: identical coefficients
    assert_eq!(a, c);
}
