//! The smoother honours what the setup and the model constrain: coordinate tasks (as
//! measurements `q_c = target` of variance `sigma^2 / w_c`) and clamped ranges (a measurement
//! at a crossed bound, then the projection of the smoothed q). On subject01 walk1 (gait2354,
//! every model marker at weight 1) with the coordinate tasks of `subject01_Setup_IK.xml`
//! (subtalar and MTP angles held at their default 0 with weight 1000).

use talus_io::Trc;
use talus_model::Model;
use talus_tools::ik::{
    CoordinateTaskSpec, CoordinateValue, IkInput, IkMethod, IkOutput, IkSettings, KalmanSettings,
    TaskSpec,
};
use talus_trial::Series;

fn load(model_text: Option<&dyn Fn(&str) -> String>) -> Option<(Model, Trc)> {
    let mp = talus_testkit::shared_or_skip(
        "kalman_constraints",
        "data/opensim/reference/subject01_gait2354/subject01_simbody.osim",
    )?;
    let tp = talus_testkit::shared_or_skip(
        "kalman_constraints",
        "data/opensim/subject01_gait2354/subject01_walk1.trc",
    )?;
    let text = std::fs::read_to_string(&mp).expect("model");
    let text = model_text.map_or(text.clone(), |f| f(&text));
    let doc = talus_osim::OsimDocument::from_str(&text, "subject01_simbody.osim").expect("doc");
    let model = talus_osim::to_model(&doc).expect("model").0;
    Some((model, talus_io::read_trc(&tp).expect("trc")))
}

/// How far from the clamped frames the clamp may no longer be told apart (s).
const AWAY_S: f64 = 0.3;

fn run(model: &Model, trc: &Trc, method: IkMethod, tasks: TaskSpec) -> IkOutput {
    let kalman = KalmanSettings::default();
    let markers = trc.to_markers("walk1.trc").expect("markers");
    let input = IkInput {
        markers: &markers,
        coordinates: None,
    };
    let settings = IkSettings {
        method,
        tasks,
        kalman,
        ..IkSettings::default()
    };
    talus_tools::ik::run(model, &input, &settings).expect("ik")
}

/// The setup's coordinate tasks.
fn setup_coordinate_tasks() -> TaskSpec {
    TaskSpec {
        markers: None,
        coordinates: [
            "subtalar_angle_r",
            "mtp_angle_r",
            "subtalar_angle_l",
            "mtp_angle_l",
        ]
        .iter()
        .map(|n| CoordinateTaskSpec {
            name: n.to_string(),
            weight: 1000.0,
            value: CoordinateValue::DefaultValue,
        })
        .collect(),
    }
}

/// The largest |q| of a coordinate over the trial (degrees).
fn max_abs_deg(model: &Model, out: &IkOutput, name: &str) -> f64 {
    let k = model.find_coordinate(name).expect(name).index();
    let q = out.trajectory.series(Series::Q).expect("q");
    (0..out.nframes())
        .map(|f| q[f * model.nq() + k].abs().to_degrees())
        .fold(0.0, f64::max)
}

#[test]
fn coordinate_tasks_are_honoured_by_the_smoother() {
    let Some((model, trc)) = load(None) else {
        return;
    };
    let frame = run(&model, &trc, IkMethod::Frame, setup_coordinate_tasks());
    let kal = run(&model, &trc, IkMethod::Kalman, setup_coordinate_tasks());
    let free = run(&model, &trc, IkMethod::Kalman, TaskSpec::default());
    assert!(
        !kal.diagnostics
            .warnings
            .iter()
            .any(|w| w.message.contains("coordinate task(s) ignored")),
        "no task is ignored"
    );
    for name in ["subtalar_angle_r", "subtalar_angle_l"] {
        let (f, k, n) = (
            max_abs_deg(&model, &frame, name),
            max_abs_deg(&model, &kal, name),
            max_abs_deg(&model, &free, name),
        );
        eprintln!(
            "{name}: largest |q| per-frame IK with the tasks {f:.3} deg, smoother with them {k:.3} deg, smoother without {n:.3} deg"
        );
        // 1 degree: the task's weight 1000 against marker noise of a few mm holds the
        // coordinate within a fraction of a degree in both methods (OpenSim's objective and
        // the smoother's measurement of variance sigma^2 / 1000).
        assert!(
            k < f + 1.0,
            "{name}: the smoother follows the task as IK does"
        );
        // Without the task the markers move it by degrees: the check can fail.
        assert!(n > k + 2.0, "{name}: without the task it moves ({n} deg)");
    }
}

#[test]
fn a_clamped_range_holds_in_the_smoother() {
    // knee_angle_r clamped to [-50, 10] degrees: walk1's knee flexes beyond -50 in swing.
    let clamp = |text: &str| {
        let start = text
            .find("<Coordinate name=\"knee_angle_r\"")
            .expect("knee");
        let end = start + text[start..].find("</Coordinate>").expect("end");
        let block = text[start..end]
            .replace("<clamped>false</clamped>", "<clamped>true</clamped>")
            .replace(
                "<range>-2.0943950999999998 0.17453293</range>",
                "<range>-0.87266463 0.17453293</range>",
            );
        assert!(block.contains("<clamped>true"), "clamped");
        assert!(block.contains("-0.87266463"), "range narrowed");
        format!("{}{}{}", &text[..start], block, &text[end..])
    };
    let Some((model, trc)) = load(Some(&clamp)) else {
        return;
    };
    let Some((free_model, _)) = load(None) else {
        return;
    };
    let kal = run(&model, &trc, IkMethod::Kalman, TaskSpec::default());
    let unclamped = run(&free_model, &trc, IkMethod::Kalman, TaskSpec::default());
    let k = model.find_coordinate("knee_angle_r").expect("knee").index();
    let q = kal.trajectory.series(Series::Q).expect("q");
    let qu = unclamped.trajectory.series(Series::Q).expect("q");
    let lo = -0.872_664_63;
    let min = (0..kal.nframes())
        .map(|f| q[f * model.nq() + k])
        .fold(f64::INFINITY, f64::min);
    let min_free = (0..kal.nframes())
        .map(|f| qu[f * model.nq() + k])
        .fold(f64::INFINITY, f64::min);
    // Frames AWAY_S (0.3 s) or more from any frame where the unclamped knee is beyond the
    // bound: the clamp changes them little. The smoother carries the pin at the bound, 17
    // degrees from where the markers put the knee, to its neighbours: measured 2.6 SD (1.9
    // degrees) at 0.15 s, 1.7 SD (0.9 degree) at 0.3 s.
    let time = kal.time();
    let beyond: Vec<f64> = (0..kal.nframes())
        .filter(|&f| qu[f * model.nq() + k] < lo)
        .map(|f| time[f])
        .collect();
    let inside: Vec<usize> = (0..kal.nframes())
        .filter(|&f| beyond.iter().all(|t| (time[f] - t).abs() >= AWAY_S))
        .collect();
    let sd = kal.trajectory.series(Series::QStd).expect("sd");
    let sdu = unclamped.trajectory.series(Series::QStd).expect("sd");
    // The largest difference as a multiple of the larger of the two reported SDs.
    let (dev, ratio) = inside
        .iter()
        .map(|&f| {
            let i = f * model.nq() + k;
            let d = (q[i] - qu[i]).abs();
            (d.to_degrees(), d / sd[i].max(sdu[i]))
        })
        .fold((0.0_f64, 0.0_f64), |(a, b), (d, r)| (a.max(d), b.max(r)));
    eprintln!(
        "knee_angle_r: smoother min {:.2} deg with the clamp at -50, {:.2} deg without; largest change in the {} frames {AWAY_S} s or more from the clamped ones {dev:.3} deg ({ratio:.2} SD)",
        min.to_degrees(),
        min_free.to_degrees(),
        inside.len()
    );
    assert!(min_free < lo - 0.1, "walk1's knee goes beyond -50 degrees");
    assert!(
        min >= lo,
        "the smoothed knee stays in its clamped range: {min}"
    );
    // Away from the clamped frames the two runs agree within 2 of their reported standard
    // deviations: the clamp's effect there is not told apart from the estimate's own
    // uncertainty (the runs' noise estimates differ too: the clamped knee leaves the shank and
    // foot markers larger residuals in swing, and a marker's noise holds for the whole trial).
    assert!(!inside.is_empty(), "frames away from the clamp");
    assert!(
        ratio < 2.0,
        "away from the clamp the estimate is unchanged: {dev} deg, {ratio} SD"
    );
}
