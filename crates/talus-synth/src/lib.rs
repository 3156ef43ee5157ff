//! talus-synth: synthetic trials with a known truth, for the demo and for tests.
//!
//! What it holds:
//! * [`synthesise`]: one walking stance phase of talus-foot's standalone 8-DOF right foot
//!   (`talus_foot::build_foot`): the foot joints follow smooth curves shaped like published
//!   multi-segment foot kinematics ([`FOOT_CURVES`]; synthetic, not measured), the calcaneus
//!   pitches to the floor about the heel and then about the metatarsal heads while the shank's
//!   six coordinates follow; the model's markers by forward kinematics plus seeded Gaussian
//!   noise; a ground reaction whose centre of pressure rolls from heel to toe, split smoothly
//!   between the calcaneus, midfoot, forefoot and toes ([`REGIONS`], the thesis' four-region
//!   split). Returned as the trial types of talus-trial: the truth as a [`Trajectory`] (q, qd,
//!   qdd from the analytic curves), the markers as [`Markers`], the four regions' loads as
//!   [`Loads`] and their total ([`GroundReaction`]).
//! * [`markers_from_trajectory`]: noisy markers of any model along any trajectory of its
//!   coordinates ([`model_trajectory`] makes one from q).
//! * [`GaitCycle`]: a smooth periodic walking truth for *any* model, every coordinate a
//!   truncated Fourier series over a gait cycle ([`Periodic`], analytic qd and qdd) fitted to a
//!   real walk's IK (a coordinate table), to [`FOOT_CURVES`] made periodic for foot
//!   coordinates the walk lacks, or to another coordinate (arm swing); [`CycleSpec`] says
//!   which, [`CycleSpec::subject01_walk1`] is OpenSim's example walk with its gait events.
//! * [`faulty_markers`]: a truth's markers with seeded noise, outliers and gaps of single
//!   markers or whole segments ([`FaultSettings`], [`Gap`]), the faults kept as masks
//!   ([`FaultyMarkers`], with the coordinates each gap leaves unseen).
//! * [`Rng`]: the one seeded generator of every synthetic trial's noise.
//!
//! What it does not hold: inverse kinematics or dynamics (talus-tools), files (talus-io), the
//! model itself (talus-foot; tests build it), pressure maps (see below).
//!
//! Extension point, synthetic plantar pressure: a pressure-map synthesiser belongs here as a
//! function of the stance, `(&Model, &SyntheticStance, &PressureSettings) -> PressureMaps`, that
//! spreads each region's load of [`SyntheticStance::segment_loads`] over the sensor cells
//! around its contact point ([`REGIONS`], at the pose of [`SyntheticStance::truth`]) so that
//! every map integrates to the loads and its centre is the [`GroundReaction`]'s centre of
//! pressure. It would enter [`StanceSettings`] as an optional field (the settings read with
//! `serde(default)`, so old settings files stay valid) and [`SyntheticStance`] as a field of its
//! own (the struct is `#[non_exhaustive]`, so adding one breaks no caller).
//!
//! Units and frames: SI and radians, ground frame (y up, x forward, z to the right), forces
//! the ground applies to the foot (NOTATION.md). Reproducible: the same settings give the same
//! numbers, bit for bit, on every machine.

#![warn(missing_docs)]

mod curves;
mod error;
mod faults;
mod markers;
mod motion;
mod rng;
mod settings;
mod sole;
mod walk;

use serde::{Deserialize, Serialize};
use talus_model::{BodyId, Model};
use talus_trial::{Loads, Markers, Trajectory};

pub use curves::{FOOT_CURVES, FootCurve, HEEL_RISE};
pub use error::SynthError;
pub use faults::{FaultSettings, FaultyMarkers, Gap, GapTarget, faulty_markers};
pub use markers::{markers_from_trajectory, model_trajectory};
pub use rng::Rng;
pub use settings::StanceSettings;
pub use sole::{GroundReaction, REGIONS, Region, region_weights};
pub use walk::{CurveSource, CycleSpec, GaitCycle, Periodic, SLOW_TERMS, StrideVariation};

/// A synthetic stance phase (see the crate doc): its truth, the markers measured on it and
/// the ground reaction, all at the same `settings.frames()` times from 0 to `stance_s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct SyntheticStance {
    /// The true coordinates of every model coordinate with their analytic speeds and
    /// accelerations (rad or m, per s, per s^2).
    pub truth: Trajectory,
    /// The model's markers at the truth plus noise (m, ground).
    pub markers: Markers,
    /// The ground reaction on each of the four [`REGIONS`], in their order, named
    /// `grf_<body>`: force (N) through the region's contact point on the floor (m), no torque,
    /// all in ground. They sum to [`SyntheticStance::total`].
    pub segment_loads: Loads,
    /// The total ground reaction and its centre of pressure.
    pub total: GroundReaction,
}

/// Synthesises one stance phase of `model` (talus-foot's standalone 8-DOF right foot, built
/// with `talus_foot::build_foot`) with `settings`.
///
/// # Errors
/// [`SynthError::Settings`] for a setting out of range; [`SynthError::MissingBody`] /
/// [`SynthError::MissingCoordinate`] when `model` is not that foot; [`SynthError::Shank`] when
/// the shank cannot place the calcaneus (a model of another shape).
pub fn synthesise(model: &Model, settings: &StanceSettings) -> Result<SyntheticStance, SynthError> {
    settings.validate()?;
    let sole = sole::Sole::new(model)?;
    let truth = motion::truth(model, &sole, settings)?;
    let mut rng = Rng::new(settings.seed);
    let markers = markers_from_trajectory(model, &truth, settings.marker_noise_m, &mut rng)?;
    let (segment_loads, total) = sole::ground_reaction(model, &sole, &truth, settings)?;
    Ok(SyntheticStance {
        truth,
        markers,
        segment_loads,
        total,
    })
}

fn find_body(model: &Model, name: &str) -> Result<BodyId, SynthError> {
    model
        .find_body(name)
        .ok_or_else(|| SynthError::MissingBody(name.to_string()))
}
