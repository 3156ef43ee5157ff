//! Measurement faults on a known truth, for testing IK against it: seeded Gaussian noise,
//! outliers (samples displaced by a fixed distance in a random direction), and gaps of single
//! markers and of all the markers of a body, each recorded as a mask so that errors can be
//! split into samples inside and outside the faults ([`FaultyMarkers::coordinates_in_gaps`]).

use serde::{Deserialize, Serialize};
use talus_model::{BodyId, Model};
use talus_trial::{Markers, Trajectory};

use crate::{Rng, SynthError, markers_from_trajectory};

/// What a gap removes.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum GapTarget {
    /// One marker (model marker name).
    Marker(String),
    /// Every marker on a body (model body name): the segment is not seen at all.
    Body(String),
}

/// A gap: the target's samples at times `start_s <= t < start_s + length_s` are missing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Gap {
    /// What is missing.
    pub target: GapTarget,
    /// Start (s).
    pub start_s: f64,
    /// Length (s).
    pub length_s: f64,
}

impl Gap {
    /// A gap of `target` of `length_s` placed uniformly at random inside `window` (s): it
    /// starts at `window.0 + u (window.1 - window.0 - length_s)`, `u` one [`Rng::uniform`].
    pub fn random(target: GapTarget, length_s: f64, window: (f64, f64), rng: &mut Rng) -> Gap {
        let room = (window.1 - window.0 - length_s).max(0.0);
        Gap {
            target,
            start_s: window.0 + rng.uniform() * room,
            length_s,
        }
    }
}

/// The faults of [`faulty_markers`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultSettings {
    /// Gaussian noise SD per axis (m, >= 0).
    pub noise_m: f64,
    /// Probability that a sample (one marker at one frame, outside gaps) is an outlier, in [0, 1].
    pub outlier_fraction: f64,
    /// Distance an outlier is displaced (m, >= 0), in a direction uniform on the sphere.
    pub outlier_m: f64,
    /// Gaps.
    pub gaps: Vec<Gap>,
    /// Seed of the noise and outlier draws ([`Rng::new`]).
    pub seed: u64,
}

/// Markers with faults, and where the faults are.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultyMarkers {
    /// The model's markers along the truth, with noise, outliers and gaps (missing = NaN).
    pub markers: Markers,
    /// Frame-major (`f * nmarkers + m`): the sample is an outlier.
    pub outliers: Vec<bool>,
    /// Frame-major: the sample is missing because of a gap.
    pub gaps: Vec<bool>,
}

/// The model's markers along `truth` (its q) with the faults of `settings`, in this order
/// from one generator seeded with `settings.seed`: the noise of [`markers_from_trajectory`];
/// then for every sample, frame by frame and marker by marker, one [`Rng::uniform`] (an
/// outlier if below `outlier_fraction`) and, for an outlier, three [`Rng::normal`] for its
/// direction (drawn also for samples in gaps, which are then removed, so that the outliers do
/// not depend on the gaps); then the gaps.
///
/// # Errors
/// [`SynthError::Settings`] for a setting out of range or a gap naming a marker or body the
/// model lacks (or a body without markers); [`SynthError::Coordinates`] as
/// [`markers_from_trajectory`].
pub fn faulty_markers(
    model: &Model,
    truth: &Trajectory,
    settings: &FaultSettings,
) -> Result<FaultyMarkers, SynthError> {
    let s = settings;
    let bad = |m: String| Err(SynthError::Settings(format!("faults: {m}")));
    if !(s.noise_m.is_finite() && s.noise_m >= 0.0) {
        return bad(format!("noise_m is {}, must be finite and >= 0", s.noise_m));
    }
    if !(0.0..=1.0).contains(&s.outlier_fraction) {
        return bad(format!(
            "outlier_fraction is {}, must be in [0, 1]",
            s.outlier_fraction
        ));
    }
    if !(s.outlier_m.is_finite() && s.outlier_m >= 0.0) {
        return bad(format!(
            "outlier_m is {}, must be finite and >= 0",
            s.outlier_m
        ));
    }
    let gapped = gap_markers(model, &s.gaps)?;
    let mut rng = Rng::new(s.seed);
    let clean = markers_from_trajectory(model, truth, s.noise_m, &mut rng)?;
    let nm = clean.nmarkers();
    let mut positions = clean.positions().to_vec();
    let mut outliers = vec![false; positions.len()];
    for (p, o) in positions.iter_mut().zip(outliers.iter_mut()) {
        if rng.uniform() < s.outlier_fraction {
            let d = [rng.normal(), rng.normal(), rng.normal()];
            let norm = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            for (x, dx) in p.iter_mut().zip(d) {
                *x += s.outlier_m * dx / norm;
            }
            *o = true;
        }
    }
    let mut gaps = vec![false; positions.len()];
    for (f, &t) in clean.time().iter().enumerate() {
        for (g, ms) in s.gaps.iter().zip(&gapped) {
            if t >= g.start_s && t < g.start_s + g.length_s {
                for &m in ms {
                    positions[f * nm + m] = [f64::NAN; 3];
                    gaps[f * nm + m] = true;
                    outliers[f * nm + m] = false;
                }
            }
        }
    }
    let markers = Markers::new(clean.labels().to_vec(), clean.time().to_vec(), positions)?;
    Ok(FaultyMarkers {
        markers,
        outliers,
        gaps,
    })
}

/// The model marker indices each gap removes.
fn gap_markers(model: &Model, gaps: &[Gap]) -> Result<Vec<Vec<usize>>, SynthError> {
    gaps.iter()
        .map(|g| {
            if !(g.start_s.is_finite() && g.length_s.is_finite() && g.length_s >= 0.0) {
                return Err(SynthError::Settings(format!(
                    "faults: gap of {:?} from {} s for {} s",
                    g.target, g.start_s, g.length_s
                )));
            }
            let ms: Vec<usize> = match &g.target {
                GapTarget::Marker(name) => model
                    .find_marker(name)
                    .map(|m| m.index())
                    .into_iter()
                    .collect(),
                GapTarget::Body(name) => match model.find_body(name) {
                    Some(b) => (0..model.markers().len())
                        .filter(|&m| model.markers()[m].body == b)
                        .collect(),
                    None => Vec::new(),
                },
            };
            if ms.is_empty() {
                return Err(SynthError::Settings(format!(
                    "faults: gap target {:?} names no marker of the model",
                    g.target
                )));
            }
            Ok(ms)
        })
        .collect()
}

impl FaultyMarkers {
    /// Frame-major (`f * nq + k`): coordinate `k` is in a gap at frame `f`, that is, it turns a
    /// body relative to a neighbour at a time the body's marker is missing by a gap. For each
    /// missing marker on body `B`: the coordinates of the joints from `B` up to the nearest
    /// ancestor with a marker present in that frame (the joint of `B` and of every body in
    /// between), and of the joints of `B`'s children. E.g. the calcaneus' markers missing in a
    /// foot whose talus has none: subtalar, ankle and Chopart coordinates.
    ///
    /// `model` must be the model the markers were made with (its markers, in order).
    pub fn coordinates_in_gaps(&self, model: &Model) -> Vec<bool> {
        let nm = self.markers.nmarkers();
        let nq = model.nq();
        let nb = model.bodies().len();
        let mut out = vec![false; self.markers.nframes() * nq];
        let mut seen = vec![false; nb];
        for f in 0..self.markers.nframes() {
            seen.iter_mut().for_each(|s| *s = false);
            for m in 0..nm {
                if !self.markers.is_missing(f, m) {
                    seen[model.markers()[m].body.index()] = true;
                }
            }
            let row = &mut out[f * nq..(f + 1) * nq];
            for m in (0..nm).filter(|&m| self.gaps[f * nm + m]) {
                let b = model.markers()[m].body;
                mark_chain(model, b, &seen, row);
                for (c, child) in model.bodies().iter().enumerate() {
                    if child.parent == Some(b) {
                        mark_joint(model, BodyId(c as u32), row);
                    }
                }
            }
        }
        out
    }
}

/// Marks the coordinates of the joint that moves body `b` (none for ground).
fn mark_joint(model: &Model, b: BodyId, row: &mut [bool]) {
    if let Some(j) = model.body(b).joint {
        for c in &model.joints()[j.index()].coordinates {
            row[c.index()] = true;
        }
    }
}

/// Marks the joints from `b` up to its nearest ancestor seen in the frame.
fn mark_chain(model: &Model, mut b: BodyId, seen: &[bool], row: &mut [bool]) {
    loop {
        mark_joint(model, b, row);
        match model.body(b).parent {
            Some(p) if !seen[p.index()] => b = p,
            _ => break,
        }
    }
}
