//! Per-frame IK in a gap: a coordinate that the markers present in a frame do not determine is
//! held at its last determined value, and the run of frames is warned about once.
//!
//! When every marker of a segment is missing, the coordinates that only that segment's
//! markers see have no information in the frame ([`super::observe`]: their conditional
//! information is below [`super::observe::UNOBSERVABLE_INFORMATION`]). Least squares leaves
//! such a coordinate where the frame starts, and per-frame IK starts each frame from a linear
//! extrapolation of the last two solutions: without this rule the coordinate carries on at its
//! last speed for the whole gap (a 0.5 s gap of the toe markers in the push-off of the
//! synthetic stance of `tests/ik_gaps.rs` takes the MTP angle 310 degrees from the truth).
//! OpenSim's IK starts each frame from the previous frame's pose, so its undetermined
//! coordinates keep their last value, silently (OpenSim 4.6 on the calcaneus gap of subject01
//! walk1 in `tests/ik_gaps.rs`: ankle and subtalar angles constant to the last digit).
//!
//! The rule, frame by frame:
//! * the free coordinates unobservable with the markers present are found at the frame's
//!   warm start (close to its pose), or, before any frame has been solved, at the pose an
//!   unconstrained solve of the frame reaches (the model's default pose may be far from it).
//!   Which coordinates the markers determine depends on which markers are present, and on the
//!   pose only near special poses, so the finding is reused while the same markers are
//!   present and made again in the first frame where they change (on subject01 walk1 a
//!   finding in every frame adds some 30 % to per-frame IK's time);
//! * each is held at its value in the last frame where it was determined and solved (the
//!   solve converged and kept no outlier), or at the starting pose (`initial_q`, else the
//!   default pose) if it has not been determined yet: that value is its warm start and its
//!   result, and it is left out of the frame's solve ([`super::FrameSolver::set_held`]);
//! * one [`WarningCode::Unobservable`] warning per coordinate and run of consecutive frames
//!   names the coordinate, the trial frames, their times and the value held; a coordinate that
//!   no frame determines (no marker task sees it) gets one warning for the whole trial. A run
//!   in which no frame has any marker is not warned about per coordinate: those frames' own
//!   warning ("no marker present") says it.
//!
//! A coordinate with a coordinate task is determined by the task and never held; the others
//! are judged with those coordinates known (their columns are left out of the markers'
//! information matrix, which conditions on them).

use talus_dynamics::Workspace;
use talus_model::{Model, MotionType};
use talus_trial::{Diagnostics, WarningCode};

use super::IkTasks;
use super::observe::unobservable_coordinates;

/// A frame: trial frame index and time (s).
#[derive(Debug, Clone, Copy)]
struct At {
    frame: usize,
    time: f64,
}

/// A run of consecutive frames in which a coordinate is held.
#[derive(Debug, Clone, Copy)]
struct Run {
    first: At,
    last: At,
    /// Some frame of the run had a marker present.
    had_markers: bool,
    /// The coordinate had not been determined before the run (held at the starting pose).
    from_start: bool,
    /// The value held (rad or m).
    value: f64,
}

/// The state of the rule over a run of per-frame IK (module doc).
#[derive(Debug, Clone)]
pub(crate) struct GapHold {
    /// The tasks with the coordinates of coordinate tasks left out of `free`.
    reduced: IkTasks,
    /// The index in `tasks.free` of each column of `reduced.free`.
    columns: Vec<usize>,
    /// q index, name and motion type per free coordinate.
    coords: Vec<(usize, String, MotionType)>,
    /// Per free coordinate: the last determined value (starting pose before).
    last: Vec<f64>,
    /// Per free coordinate: determined in some frame so far.
    seen: Vec<bool>,
    /// Per free coordinate: held in the current frame.
    held: Vec<bool>,
    /// The markers present at the last finding, and its result (per free coordinate).
    found: Option<(Vec<bool>, Vec<bool>)>,
    /// Per free coordinate: the run it is held in.
    runs: Vec<Option<Run>>,
    /// The first frame of the trial's range.
    start: Option<At>,
}

impl GapHold {
    /// The rule for `tasks` on `model`, with the starting pose `q0` (length nq; values
    /// outside a clamp range are moved inside it, as the solver does).
    pub(crate) fn new(model: &Model, tasks: &IkTasks, q0: &[f64]) -> GapHold {
        let tasked: Vec<usize> = tasks.coordinates.iter().map(|c| c.coord.index()).collect();
        let columns: Vec<usize> = (0..tasks.free.len())
            .filter(|&c| !tasked.contains(&tasks.free[c]))
            .collect();
        let mut reduced = tasks.clone();
        reduced.free = columns.iter().map(|&c| tasks.free[c]).collect();
        reduced.bounds = columns.iter().map(|&c| tasks.bounds[c]).collect();
        let coords = tasks
            .free
            .iter()
            .map(|&k| {
                let c = &model.coordinates()[k];
                (k, c.name.clone(), c.motion_type)
            })
            .collect();
        let last = tasks
            .free
            .iter()
            .zip(&tasks.bounds)
            .map(|(&k, b)| {
                let v = if q0[k].is_finite() { q0[k] } else { 0.0 };
                v.clamp(b[0], b[1])
            })
            .collect();
        let nf = tasks.free.len();
        GapHold {
            reduced,
            columns,
            coords,
            last,
            seen: vec![false; nf],
            held: vec![false; nf],
            found: None,
            runs: vec![None; nf],
            start: None,
        }
    }

    /// Finds the free coordinates the markers flagged in `present` (one per marker task) leave
    /// unobservable at the pose `q` (the last finding when the same markers were present);
    /// they are the ones held until the next call.
    pub(crate) fn find(
        &mut self,
        model: &Model,
        ws: &mut Workspace,
        present: &[bool],
        q: &[f64],
    ) -> &[bool] {
        if let Some((p, flags)) = &self.found
            && p == present
        {
            self.held.copy_from_slice(flags);
            return &self.held;
        }
        self.held.fill(false);
        if !self.columns.is_empty() {
            ws.update_positions(model, q);
            let u = unobservable_coordinates(model, ws, &self.reduced, present, q);
            for (&c, &unseen) in self.columns.iter().zip(&u) {
                self.held[c] = unseen;
            }
        }
        self.found = Some((present.to_vec(), self.held.clone()));
        &self.held
    }

    /// Holds nothing in the current frame.
    pub(crate) fn clear(&mut self) -> &[bool] {
        self.held.fill(false);
        &self.held
    }

    /// Whether any coordinate is held in the current frame.
    pub(crate) fn any_held(&self) -> bool {
        self.held.iter().any(|&h| h)
    }

    /// Sets the held coordinates of the pose `q` (length nq) to their held values.
    pub(crate) fn hold_in(&self, q: &mut [f64]) {
        for (c, &(k, ..)) in self.coords.iter().enumerate() {
            if self.held[c] {
                q[k] = self.last[c];
            }
        }
    }

    /// Records the frame just solved (trial frame `frame` at `time`, pose `q`): extends or
    /// starts the runs of the held coordinates, warns about the runs that end, and takes the
    /// values of the others as their last determined ones when `solved` (converged, no
    /// outlier kept). `any_marker`: some marker was present in the frame.
    pub(crate) fn record(
        &mut self,
        frame: usize,
        time: f64,
        q: &[f64],
        solved: bool,
        any_marker: bool,
        warnings: &mut Diagnostics,
    ) {
        let at = At { frame, time };
        self.start.get_or_insert(at);
        for c in 0..self.coords.len() {
            if self.held[c] {
                let run = self.runs[c].get_or_insert(Run {
                    first: at,
                    last: at,
                    had_markers: false,
                    from_start: !self.seen[c],
                    value: self.last[c],
                });
                run.last = at;
                run.had_markers |= any_marker;
            } else {
                self.end_run(c, false, warnings);
                if solved {
                    self.last[c] = q[self.coords[c].0];
                    self.seen[c] = true;
                }
            }
        }
    }

    /// Warns about the runs still open at the end of the trial.
    pub(crate) fn finish(&mut self, warnings: &mut Diagnostics) {
        for c in 0..self.coords.len() {
            self.end_run(c, true, warnings);
        }
    }

    /// Closes coordinate `c`'s run, if any, with its warning (`at_end`: the trial ends with
    /// it).
    fn end_run(&mut self, c: usize, at_end: bool, warnings: &mut Diagnostics) {
        let Some(run) = self.runs[c].take() else {
            return;
        };
        if !run.had_markers {
            return;
        }
        let (_, name, motion) = &self.coords[c];
        let value = match motion {
            MotionType::Rotational => format!("{:.2} deg", run.value.to_degrees()),
            MotionType::Translational => format!("{:.4} m", run.value),
            MotionType::Coupled => format!("{}", run.value),
        };
        let whole = at_end && self.start.is_some_and(|s| s.frame == run.first.frame);
        let message = if whole {
            format!(
                "coordinate '{name}' is determined by no marker in any frame (frames {}-{}, t = {:.3}-{:.3} s): held at its starting value, {value}",
                run.first.frame, run.last.frame, run.first.time, run.last.time
            )
        } else {
            let frames = if run.first.frame == run.last.frame {
                format!("frame {} (t = {:.3} s)", run.first.frame, run.first.time)
            } else {
                format!(
                    "frames {}-{} (t = {:.3}-{:.3} s)",
                    run.first.frame, run.last.frame, run.first.time, run.last.time
                )
            };
            let held = if run.from_start {
                "its starting value"
            } else {
                "its last value"
            };
            format!(
                "coordinate '{name}' is determined by no marker present in {frames}: held at {held}, {value}"
            )
        };
        warnings.warn(WarningCode::Unobservable, Some(name), None, message);
    }
}
