//! Trajectories of a model's coordinates, and markers by forward kinematics plus Gaussian
//! noise along them, for any model.

use talus_dynamics::Workspace;
use talus_model::{Model, MotionType};
use talus_trial::{CoordinateUnit, Markers, Trajectory};

use crate::{Rng, SynthError};

/// A trajectory of every coordinate of `model`, labelled and with units as the model's
/// coordinates (rotational: rad, translational: m, coupled: none), at `time` (s) with `q`
/// frame-major (`q[f * nq + k]`, rad or m). Speeds and accelerations can be added with
/// [`Trajectory::with`].
///
/// # Errors
/// [`SynthError::Trial`] when `time` is not finite and increasing or `q` is not
/// `time.len() * nq` long.
pub fn model_trajectory(
    model: &Model,
    time: Vec<f64>,
    q: Vec<f64>,
) -> Result<Trajectory, SynthError> {
    let coords = model.coordinates();
    let unit = |m: MotionType| match m {
        MotionType::Rotational => CoordinateUnit::Radian,
        MotionType::Translational => CoordinateUnit::Metre,
        MotionType::Coupled => CoordinateUnit::None,
    };
    Ok(Trajectory::new(
        coords.iter().map(|c| c.name.clone()).collect(),
        coords.iter().map(|c| unit(c.motion_type)).collect(),
        time,
        q,
    )?)
}

/// [`model_trajectory`] with its speeds and accelerations (frame-major, like `q`).
pub(crate) fn model_trajectory_with_rates(
    model: &Model,
    time: Vec<f64>,
    [q, qd, qdd]: [Vec<f64>; 3],
) -> Result<Trajectory, SynthError> {
    model_trajectory(model, time, q)?
        .with(talus_trial::Series::Qd, qd)
        .and_then(|t| t.with(talus_trial::Series::Qdd, qdd))
        .map_err(|e| SynthError::Trial(talus_trial::TrialError::from(e)))
}

/// The positions of every marker of `model` at each frame of `truth` (its q), by forward
/// kinematics, plus independent Gaussian noise of standard deviation `noise_m` (m, >= 0) on
/// each coordinate. Labels are the model's marker names, times those of `truth`; positions in
/// metres in ground.
///
/// The noise is drawn from `rng` frame by frame, marker by marker in the model's order, x then
/// y then z, one [`Rng::normal`] each (so `noise_m = 0` gives the exact positions and still
/// advances `rng`); `rng` is left after the last draw for the caller's further use.
///
/// # Errors
/// [`SynthError::Coordinates`] when `truth`'s labels are not the model's coordinate names in
/// the model's order.
pub fn markers_from_trajectory(
    model: &Model,
    truth: &Trajectory,
    noise_m: f64,
    rng: &mut Rng,
) -> Result<Markers, SynthError> {
    check_coordinates(model, truth)?;
    let n = noise_m;
    let mut ws = Workspace::new(model);
    let mut positions = Vec::with_capacity(truth.nframes() * model.markers().len());
    for f in 0..truth.nframes() {
        ws.update_positions(model, truth.q(f));
        for m in model.markers() {
            let p = ws.point_position(m.body, &m.location);
            positions.push([
                p.x + n * rng.normal(),
                p.y + n * rng.normal(),
                p.z + n * rng.normal(),
            ]);
        }
    }
    let labels = model.markers().iter().map(|m| m.name.clone()).collect();
    Ok(Markers::new(labels, truth.time().to_vec(), positions)?)
}

/// `truth` has the model's coordinates, in q order.
fn check_coordinates(model: &Model, truth: &Trajectory) -> Result<(), SynthError> {
    let coords = model.coordinates();
    let labels = truth.labels();
    let differ = coords
        .iter()
        .zip(labels)
        .position(|(c, l)| c.name != *l)
        .or((coords.len() != labels.len()).then(|| coords.len().min(labels.len())));
    match differ {
        Some(index) => Err(SynthError::Coordinates {
            expected: coords.len(),
            found: labels.len(),
            index,
        }),
        None => Ok(()),
    }
}
