//! Ligament forces over a motion: each ligament's tension and the generalized forces it
//! applies, per ligament and summed (NOTATION.md: `tau_k = r_k T`, `r_k = -dL/dq_k`).
//!
//! Per frame: positions stage at q, then for each ligament its path length `L` and moment arms
//! ([`talus_dynamics::path_kinematics`], wrapping as OpenSim), its tension `T(L)` by its law
//! ([`talus_dynamics::ligament_tension`]: rate-independent, zero at or below the resting
//! length), and `tau_k = T r_k` for every coordinate k. The generalized force of all ligaments
//! is the sum over ligaments in model order. Inverse dynamics ([`crate::id`]) uses the same
//! kernel ([`LigamentKernel`]) for the ligaments' share of its balance.
//!
//! Units: tension N; generalized forces N m (rotational coordinates) or N (translational).

use serde::{Deserialize, Serialize};
use talus_dynamics::{Workspace, ligament_tension, path_kinematics_into};
use talus_model::Model;
use talus_trial::{Diagnostics, Series, Table, Trajectory};

use crate::ToolError;
use crate::motion::{generalized_force_labels, result_table};

/// What the tool works on: a trajectory of the model's coordinates (q; qd when present is
/// used for nothing here, tensions being rate-independent).
#[derive(Debug, Clone, Copy)]
pub struct LigamentForcesInput<'a> {
    /// q per frame, labelled with coordinate names (every coordinate of the model, any order).
    pub trajectory: &'a Trajectory,
}

/// Settings of the tool.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LigamentForcesSettings {
    /// Ligaments left out (names; their columns are not written and they add nothing).
    pub exclude: Vec<String>,
    /// Also one table of generalized forces per ligament.
    pub per_ligament: bool,
}

/// Result of [`run`].
#[derive(Debug, Clone, PartialEq)]
pub struct LigamentForcesOutput {
    /// Tension of each applied ligament (N), one column per ligament in model order; name
    /// `ligament tensions`.
    pub tension: Table,
    /// Generalized force of all applied ligaments per coordinate (N m or N), columns
    /// `<coordinate>_moment` / `<coordinate>_force` in q order; name
    /// `ligament generalized forces`.
    pub generalized_forces: Table,
    /// When `per_ligament`: one table like `generalized_forces` per applied ligament, in the
    /// order of `tension`'s columns (name `generalized forces of <ligament>`).
    pub per_ligament: Vec<Table>,
    /// Warnings: ligaments wrapping over objects of a type talus does not apply.
    pub diagnostics: Diagnostics,
}

/// The ligaments in use and a moment-arm buffer: the per-frame kernel of [`run`] and of
/// inverse dynamics.
#[derive(Debug, Clone)]
pub struct LigamentKernel {
    on: Vec<usize>,
    arms: Vec<f64>,
}

impl LigamentKernel {
    /// The kernel for the ligaments of `model` with `enabled[l]` true (`enabled` has one entry
    /// per ligament).
    ///
    /// # Panics
    /// If `enabled.len()` is not the number of ligaments (a contract violation).
    #[track_caller]
    pub fn new(model: &Model, enabled: &[bool]) -> LigamentKernel {
        assert_eq!(
            enabled.len(),
            model.ligaments().len(),
            "one flag per ligament"
        );
        LigamentKernel {
            on: (0..enabled.len()).filter(|&l| enabled[l]).collect(),
            arms: vec![0.0; model.nq()],
        }
    }

    /// Indices (in `model.ligaments()`) of the ligaments in use.
    pub fn ligaments(&self) -> &[usize] {
        &self.on
    }

    /// At the pose of `ws` (positions stage at `q`; `qd` only feeds the path speed): writes
    /// each ligament's tension (N) into `tension` (one per ligament in use), adds every
    /// ligament's `T r_k` into `total` (nq), and, when `per` is given, writes each ligament's
    /// generalized forces into it (`per[i * nq + k]`, ligament i in use).
    ///
    /// # Panics
    /// On wrong lengths (a contract violation).
    #[track_caller]
    pub fn eval(
        &mut self,
        model: &Model,
        ws: &Workspace,
        q: &[f64],
        qd: &[f64],
        tension: &mut [f64],
        total: &mut [f64],
        mut per: Option<&mut [f64]>,
    ) {
        let nq = model.nq();
        assert_eq!(
            tension.len(),
            self.on.len(),
            "one tension per ligament in use"
        );
        assert_eq!(total.len(), nq, "one generalized force per coordinate");
        for (i, &l) in self.on.iter().enumerate() {
            let lig = &model.ligaments()[l];
            let (length, _) = path_kinematics_into(model, ws, &lig.path, q, qd, &mut self.arms);
            let t = ligament_tension(lig, length);
            tension[i] = t;
            for k in 0..nq {
                total[k] += t * self.arms[k];
            }
            if let Some(p) = per.as_deref_mut() {
                for k in 0..nq {
                    p[i * nq + k] = t * self.arms[k];
                }
            }
        }
    }
}

/// q (and qd, zeros when absent) of every frame in the model's q order, from a trajectory
/// labelled with coordinate names.
///
/// # Errors
/// [`ToolError::TrajectoryMissingCoordinate`] for a model coordinate the trajectory lacks.
pub(crate) fn model_order(
    model: &Model,
    trajectory: &Trajectory,
) -> Result<(Vec<f64>, Vec<f64>), ToolError> {
    let cols: Vec<usize> = model
        .coordinates()
        .iter()
        .map(|c| {
            trajectory
                .labels()
                .iter()
                .position(|l| *l == c.name)
                .ok_or_else(|| ToolError::TrajectoryMissingCoordinate {
                    coordinate: c.name.clone(),
                })
        })
        .collect::<Result<_, _>>()?;
    let nc = trajectory.ncoords();
    let pick = |v: &[f64]| -> Vec<f64> {
        v.chunks(nc.max(1))
            .take(trajectory.nframes())
            .flat_map(|row| cols.iter().map(move |&c| row[c]))
            .collect()
    };
    let q = pick(trajectory.series(Series::Q).unwrap_or(&[]));
    let qd = trajectory
        .series(Series::Qd)
        .map_or_else(|| vec![0.0; q.len()], pick);
    Ok((q, qd))
}

/// Tensions and generalized forces of the model's ligaments over `input.trajectory` (module
/// doc).
///
/// # Errors
/// [`ToolError::UnknownLigament`] for an excluded name that is no ligament;
/// [`ToolError::TrajectoryMissingCoordinate`] when the trajectory lacks a coordinate.
pub fn run(
    model: &Model,
    input: &LigamentForcesInput,
    settings: &LigamentForcesSettings,
) -> Result<LigamentForcesOutput, ToolError> {
    let mut enabled = vec![true; model.ligaments().len()];
    for e in &settings.exclude {
        let l = model
            .ligaments()
            .iter()
            .position(|l| &l.name == e)
            .ok_or_else(|| ToolError::UnknownLigament {
                ligament: e.clone(),
            })?;
        enabled[l] = false;
    }
    let (q, qd) = model_order(model, input.trajectory)?;
    let nq = model.nq();
    let nf = input.trajectory.nframes();
    let mut kernel = LigamentKernel::new(model, &enabled);
    let nl = kernel.ligaments().len();
    let mut ws = Workspace::new(model);
    let mut tension = vec![0.0; nf * nl];
    let mut total = vec![0.0; nf * nq];
    let mut per = vec![
        0.0;
        if settings.per_ligament {
            nf * nl * nq
        } else {
            0
        }
    ];
    for f in 0..nf {
        let (qf, qdf) = (&q[f * nq..(f + 1) * nq], &qd[f * nq..(f + 1) * nq]);
        ws.update_positions(model, qf);
        let per_f = settings
            .per_ligament
            .then(|| &mut per[f * nl * nq..(f + 1) * nl * nq]);
        kernel.eval(
            model,
            &ws,
            qf,
            qdf,
            &mut tension[f * nl..(f + 1) * nl],
            &mut total[f * nq..(f + 1) * nq],
            per_f,
        );
    }
    let mut diagnostics = Diagnostics::default();
    for &l in kernel.ligaments() {
        let lig = &model.ligaments()[l];
        crate::analyze::warn_unsupported_wraps(model, &lig.name, &lig.path, &mut diagnostics);
    }
    let time = input.trajectory.time();
    let names: Vec<String> = kernel
        .ligaments()
        .iter()
        .map(|&l| model.ligaments()[l].name.clone())
        .collect();
    let labels = generalized_force_labels(model);
    let per_ligament = if settings.per_ligament {
        names
            .iter()
            .enumerate()
            .map(|(i, name)| {
                let data = (0..nf)
                    .flat_map(|f| {
                        per[(f * nl + i) * nq..(f * nl + i + 1) * nq]
                            .iter()
                            .copied()
                    })
                    .collect();
                result_table(
                    &format!("generalized forces of {name}"),
                    labels.clone(),
                    time,
                    data,
                )
            })
            .collect()
    } else {
        Vec::new()
    };
    let out = LigamentForcesOutput {
        tension: result_table("ligament tensions", names, time, tension),
        generalized_forces: result_table("ligament generalized forces", labels, time, total),
        per_ligament,
        diagnostics,
    };
    crate::finite::table("ligament tension", &out.tension)?;
    crate::finite::table("ligament generalized forces", &out.generalized_forces)?;
    for t in &out.per_ligament {
        crate::finite::table(&t.meta.name, t)?;
    }
    Ok(out)
}
