//! Every tool's settings load from JSON: a settings struct survives a round trip unchanged
//! (open time ranges and a disabled gate included), a missing key takes its default, and an
//! unknown key is refused with its name.

use serde::Serialize;
use serde::de::DeserializeOwned;
use talus_tools::analyze::AnalyzeSettings;
use talus_tools::body_kinematics::BodyKinematicsOptions;
use talus_tools::id::IdSettings;
use talus_tools::ik::{
    CoordinateTaskSpec, CoordinateValue, IkMethod, IkSettings, ImdWeightSettings, MarkerWeights,
    OutlierRule, TaskSpec,
};
use talus_tools::ligament_forces::LigamentForcesSettings;
use talus_tools::power::PowerSettings;
use talus_tools::scale::{
    BodyScale, ManualScale, MarkerPair, Measurement, PlacerCoordinateTask, PlacerSettings,
    PoseSolver, ScaleSettings, ScalerSettings, ScalingStep,
};

fn round_trip<T: Serialize + DeserializeOwned + PartialEq + std::fmt::Debug>(v: &T) {
    let text = serde_json::to_string(v).expect("serialises");
    let back: T = serde_json::from_str(&text).expect("deserialises");
    assert_eq!(&back, v, "{text}");
}

fn refuses_unknown<T: DeserializeOwned + std::fmt::Debug>(json: &str, key: &str) {
    let e = serde_json::from_str::<T>(json).expect_err("unknown key refused");
    assert!(e.to_string().contains(key), "names '{key}': {e}");
}

#[test]
fn ik_settings_round_trip_and_refuse_unknown_keys() {
    let s = IkSettings {
        method: IkMethod::Kalman,
        tasks: TaskSpec {
            markers: Some(vec![("R.Heel".into(), 10.0), ("L.Heel".into(), 0.5)]),
            coordinates: vec![
                CoordinateTaskSpec {
                    name: "knee_angle_r".into(),
                    weight: 1.0,
                    value: CoordinateValue::Manual(0.25),
                },
                CoordinateTaskSpec {
                    name: "hip_flexion_r".into(),
                    weight: 2.0,
                    value: CoordinateValue::FromFile,
                },
            ],
        },
        weights: MarkerWeights::Imd(ImdWeightSettings {
            bodies: Some(vec!["calcn_r".into()]),
            ..ImdWeightSettings::default()
        }),
        time_range: (0.5, f64::INFINITY),
        ..IkSettings::default()
    };
    let mut k = s.clone();
    k.kalman.outlier_dof = f64::INFINITY;
    k.kalman.marker_noise = Some(0.002);
    k.frame.initial_q = Some(vec![0.1, -0.2]);
    round_trip(&s);
    round_trip(&k);
    round_trip(&IkSettings::default());
    // A missing key is its default; the JSON of an open range is readable.
    let partial: IkSettings =
        serde_json::from_str(r#"{"method": "kalman", "time_range": ["-inf", 2.5]}"#).unwrap();
    assert_eq!(
        partial,
        IkSettings {
            method: IkMethod::Kalman,
            time_range: (f64::NEG_INFINITY, 2.5),
            ..IkSettings::default()
        }
    );
    refuses_unknown::<IkSettings>(r#"{"methd": "kalman"}"#, "methd");
    refuses_unknown::<IkSettings>(r#"{"kalman": {"marker_nois": 1}}"#, "marker_nois");
    refuses_unknown::<IkSettings>(r#"{"frame": {"tolerance": 1}}"#, "tolerance");
    refuses_unknown::<IkSettings>(r#"{"frame": {"outliers": {"floor": 0.1}}}"#, "floor");
    // The robust rule, off or retuned, from a partial settings file.
    let mut off = IkSettings::default();
    off.frame.outliers = OutlierRule::off();
    round_trip(&off);
    let partial: IkSettings =
        serde_json::from_str(r#"{"frame": {"outliers": {"enabled": false}}}"#).unwrap();
    assert_eq!(partial, off);
    // Today's defaults.
    let d = IkSettings::default();
    assert_eq!(d.method, IkMethod::Frame);
    assert_eq!(d.frame.max_iterations, 200);
    assert_eq!(
        d.frame.outliers,
        OutlierRule {
            enabled: true,
            jump_m: 0.05,
            floor_m: 0.10,
            median_factor: 5.0,
            max_rejections: 3,
        }
    );
    // The smoother estimates its noise unless told; Student-t markers with 4 dof.
    assert_eq!(d.kalman.marker_noise, None);
    assert_eq!(d.kalman.jerk_noise_rotational, None);
    assert_eq!(d.kalman.outlier_dof, 4.0);
    assert_eq!(d.kalman.outlier_report, 50.0);
    assert_eq!(d.time_range, (f64::NEG_INFINITY, f64::INFINITY));
}

#[test]
fn id_analyze_power_ligament_settings_round_trip() {
    let id = IdSettings {
        lowpass_cutoff_hz: 6.0,
        time_range: (0.6, 1.2),
        forces_to_exclude: vec!["Muscles".into(), "ACL_r".into()],
        spline_fit: talus_signal::SplineFit::OpenSimSearch,
        physical_speeds: true,
    };
    round_trip(&id);
    round_trip(&IdSettings::default());
    assert_eq!(IdSettings::default().forces_to_exclude, ["Muscles"]);
    assert_eq!(
        IdSettings::default().spline_fit,
        talus_signal::SplineFit::Interpolating
    );
    refuses_unknown::<IdSettings>(r#"{"lowpass": 6}"#, "lowpass");
    round_trip(&AnalyzeSettings {
        lowpass_cutoff_hz: 6.0,
        ..AnalyzeSettings::default()
    });
    refuses_unknown::<AnalyzeSettings>(r#"{"cutoff": 6}"#, "cutoff");
    round_trip(&BodyKinematicsOptions {
        in_degrees: false,
        local_frame: true,
        bodies: vec!["calcn_r".into(), "center_of_mass".into()],
        body_order: vec!["pelvis".into()],
        physical_speeds: true,
    });
    let d: BodyKinematicsOptions = serde_json::from_str("{}").unwrap();
    assert_eq!(d, BodyKinematicsOptions::default());
    refuses_unknown::<BodyKinematicsOptions>(r#"{"local": true}"#, "local");
    round_trip(&PowerSettings {
        coordinates: Some(vec!["ankle_pfdf_r".into()]),
    });
    refuses_unknown::<PowerSettings>(r#"{"coords": []}"#, "coords");
    round_trip(&LigamentForcesSettings {
        exclude: vec!["ATiF_r".into()],
        per_ligament: true,
    });
    refuses_unknown::<LigamentForcesSettings>(r#"{"per_lig": true}"#, "per_lig");
}

#[test]
fn scale_settings_round_trip() {
    let s = ScaleSettings {
        subject_mass: 72.6,
        model_name: Some("subject01".into()),
        scaler: Some(ScalerSettings {
            scaling_order: vec![ScalingStep::Measurements, ScalingStep::ManualScale],
            measurements: vec![Measurement {
                name: "thigh".into(),
                apply: true,
                pairs: vec![MarkerPair {
                    first: "R.ASIS".into(),
                    second: "R.Knee.Lat".into(),
                }],
                bodies: vec![BodyScale {
                    body: "femur_r".into(),
                    axes: [true, true, false],
                }],
                line: 12,
            }],
            manual_scales: vec![ManualScale {
                segment: "torso".into(),
                factors: [1.1, 1.0, 0.9],
                apply: true,
            }],
            time_range: (1.0, 2.0),
            preserve_mass_distribution: true,
        }),
        placer: Some(PlacerSettings {
            marker_tasks: vec![("R.Heel".into(), 2.0)],
            coordinate_tasks: vec![PlacerCoordinateTask {
                name: "subtalar_angle_r".into(),
                weight: 1000.0,
                value: CoordinateValue::DefaultValue,
            }],
            time_range: (f64::NEG_INFINITY, 1.01),
            max_marker_movement: -1.0,
            move_markers: true,
            pose_solver: PoseSolver::Converged,
        }),
    };
    round_trip(&s);
    round_trip(&ScaleSettings::default());
    refuses_unknown::<ScaleSettings>(r#"{"mass": 70}"#, "mass");
    refuses_unknown::<ScaleSettings>(r#"{"placer": {"move": false}}"#, "move");
}
