//! Body kinematics over a motion: position, orientation, velocity, angular velocity,
//! acceleration and angular acceleration of every body's centre of mass, and the whole-model
//! centre of mass (OpenSim 4.6's BodyKinematics analysis, `OpenSim/Analyses/BodyKinematics.cpp`).
//!
//! Per frame, with `R` = `ground_from_body` rotation of a body and `c` its centre of mass:
//! * positions table: `<body>_X/_Y/_Z` = `c` in ground (m, always in ground);
//!   `<body>_Ox/_Oy/_Oz` = the body-fixed X-Y-Z Euler angles of `R`
//!   ([`talus_model::spatial::to_body_fixed_xyz`], Simbody's
//!   `Rotation::convertRotationToBodyFixedXYZ`: `R = Rx(Ox) Ry(Oy) Rz(Oz)`, `Oy` in
//!   [-90, 90] degrees);
//! * velocities table: the velocity of `c` and the body's angular velocity, in ground, or in
//!   the body's frame (`R^T v`, `R^T w`) with `local_frame`;
//! * accelerations table: the same for the acceleration of `c` and the angular acceleration;
//! * `center_of_mass_X/_Y/_Z` (where [`BodyKinematicsOptions::bodies`] asks for it): the
//!   mass-weighted mean of the bodies' centres of mass (and of their velocities and
//!   accelerations), over every body of the model, always in ground.
//!
//! Angles are in degrees with `in_degrees` (OpenSim's default), else radians. Body columns
//! come in the model's body order (OpenSim's BodySet, ground left out).
//!
//! Speeds and accelerations are those of the trajectory's splines: `u = qd`, `udot = qdd`
//! (as OpenSim's AnalyzeTool sets the speeds of its states), or, with `physical_speeds`,
//! `u = N(q)^-1 qd` and `udot = d/dt (N(q)^-1 qd)` (they differ only for Ball and Free
//! joints; see [`crate::id::IdSettings::physical_speeds`]).
//!
//! Accelerations differ from OpenSim's file on purpose: OpenSim's AnalyzeTool sets only q and
//! u, and BodyKinematics realizes the state to `Stage::Acceleration`, so its accelerations
//! are the forward dynamics of the model under gravity and its muscles' default states, with
//! no ground contact (its whole-model centre of mass falls at exactly -g; OpenSim's forward
//! dynamics at the states it reports equal its file to 2.9e-8 of each value,
//! `tools/opensim_bodykinematics_acc.py`). talus reports the
//! accelerations of the motion (the coordinates' spline second derivatives), which are what
//! the columns describe.
//!
//! [`run`] takes the coordinates as read from a `.mot` (processed as [`crate::analyze`] does:
//! OpenSim's filter and quintic GCV splines); [`body_kinematics`] is the pure function over a
//! model and a [`Trajectory`] with q, qd and qdd; [`BodyKinematics::for_each_frame`] gives the
//! rows one frame at a time for a writer that streams them.

use serde::{Deserialize, Serialize};
use talus_dynamics::Workspace;
use talus_model::spatial::to_body_fixed_xyz;
use talus_model::{BodyId, Model, Vec3};
use talus_trial::{Diagnostics, Series, Table, Trajectory};

use crate::ToolError;
use crate::analyze::{AnalyzeInput, AnalyzeSettings};
use crate::motion::result_table;

/// OpenSim's name of the whole-model centre of mass in `bodies` and in column labels.
pub const CENTER_OF_MASS: &str = "center_of_mass";

/// What the analysis reports (BodyKinematics properties).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BodyKinematicsOptions {
    /// Angles, angular velocities and angular accelerations in degrees (OpenSim's `in_degrees`,
    /// default true), else radians.
    pub in_degrees: bool,
    /// Velocities and accelerations in each body's frame (OpenSim's
    /// `express_results_in_body_local_frame`, default false); positions, angles and the
    /// centre of mass stay in ground.
    pub local_frame: bool,
    /// Bodies to report, in the order given: body names, `all` (every body, in model order,
    /// and the centre of mass; what follows `all` is not read, as in OpenSim), or
    /// `center_of_mass` (the whole-model centre of mass columns, last).
    pub bodies: Vec<String>,
    /// The order of `all`: body names as in the model file's BodySet (what OpenSim's columns
    /// follow; talus's [`Model`] holds its bodies by depth in the tree); empty: the model's
    /// order. Every body of the model must be named once.
    pub body_order: Vec<String>,
    /// Speeds `u = N(q)^-1 qd` instead of OpenSim's `u = qd` (module doc).
    pub physical_speeds: bool,
}

impl Default for BodyKinematicsOptions {
    fn default() -> Self {
        Self {
            in_degrees: true,
            local_frame: false,
            bodies: vec!["all".into()],
            body_order: Vec::new(),
            physical_speeds: false,
        }
    }
}

/// Result of [`body_kinematics`]: three tables with the same labels, one row per frame.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyKinematicsOutput {
    /// Positions and orientations; table name `Positions`.
    pub positions: Table,
    /// Velocities and angular velocities; table name `Velocities`.
    pub velocities: Table,
    /// Accelerations and angular accelerations; table name `Accelerations`.
    pub accelerations: Table,
    /// Warnings of the coordinate processing ([`run`]); empty from [`body_kinematics`].
    pub diagnostics: Diagnostics,
}

impl BodyKinematicsOutput {
    /// The tables with OpenSim's file suffixes: `BodyKinematics_pos_global`, then
    /// `BodyKinematics_vel_<frame>` and `BodyKinematics_acc_<frame>` with `<frame>` =
    /// `global`, or `bodyLocal` when `local_frame`. A trial's files are
    /// `<trial>_<suffix>.sto`.
    pub fn tables(&self, options: &BodyKinematicsOptions) -> Vec<(String, &Table)> {
        Table3::ALL
            .iter()
            .map(|w| {
                let t = match w {
                    Table3::Positions => &self.positions,
                    Table3::Velocities => &self.velocities,
                    Table3::Accelerations => &self.accelerations,
                };
                (w.file_suffix("BodyKinematics", options.local_frame), t)
            })
            .collect()
    }
}

/// One of the three tables of the analysis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Table3 {
    /// Positions and orientations.
    Positions,
    /// Velocities and angular velocities.
    Velocities,
    /// Accelerations and angular accelerations.
    Accelerations,
}

impl Table3 {
    /// The three, in file order.
    pub const ALL: [Table3; 3] = [Table3::Positions, Table3::Velocities, Table3::Accelerations];

    /// OpenSim's table name: `Positions`, `Velocities`, `Accelerations`.
    pub fn table_name(self) -> &'static str {
        match self {
            Table3::Positions => "Positions",
            Table3::Velocities => "Velocities",
            Table3::Accelerations => "Accelerations",
        }
    }

    /// The file suffix OpenSim's `BodyKinematics::printResults` uses for an analysis named
    /// `analysis`: `<analysis>_pos_global`, `<analysis>_vel_global|bodyLocal`,
    /// `<analysis>_acc_global|bodyLocal`.
    pub fn file_suffix(self, analysis: &str, local_frame: bool) -> String {
        let frame = if local_frame { "bodyLocal" } else { "global" };
        match self {
            Table3::Positions => format!("{analysis}_pos_global"),
            Table3::Velocities => format!("{analysis}_vel_{frame}"),
            Table3::Accelerations => format!("{analysis}_acc_{frame}"),
        }
    }
}

/// The description OpenSim writes in the header of the three files (its
/// `BodyKinematics::constructDescription`), one entry per line.
fn description(model_name: &str, local_frame: bool) -> Vec<String> {
    let frame = if local_frame { "body-local" } else { "ground" };
    [
        "",
        "This file contains the kinematics (positions and orientations,",
        "velocities and angular velocities, or accelerations and angular accelerations)",
        &format!("of the centers of mass of the body segments in model {model_name}."),
        "",
        "Body segment orientations are described using body-fixed X-Y-Z Euler angles.",
        "",
        &format!("Angular velocities and accelerations are expressed in the {frame} frame."),
        "",
        "Units are S.I. units (seconds, meters, Newtons, ...)",
        "If the header above contains a line with 'inDegrees', this indicates whether rotational values are in degrees (yes) or radians (no).",
        "",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

/// Every body of `model` (ground left out) in `order` (names), or in the model's order when
/// `order` is empty.
fn all_bodies(
    model: &Model,
    order: &[String],
    find: &dyn Fn(&'static str, &str) -> Result<BodyId, ToolError>,
) -> Result<Vec<BodyId>, ToolError> {
    if order.is_empty() {
        return Ok((1..model.nbodies()).map(|b| BodyId(b as u32)).collect());
    }
    let ids: Vec<BodyId> = order
        .iter()
        .map(|n| find("body_order", n))
        .collect::<Result<_, _>>()?;
    let mut seen = vec![false; model.nbodies()];
    ids.iter().for_each(|b| seen[b.index()] = true);
    if let Some(b) = (1..model.nbodies()).find(|&b| !seen[b]) {
        return Err(ToolError::UnknownBody {
            setting: "body_order (a body of the model not in it)",
            body: model.bodies()[b].name.clone(),
        });
    }
    Ok(ids)
}

/// The analysis for one model and options: the bodies resolved, the labels built.
#[derive(Debug, Clone)]
pub struct BodyKinematics<'m> {
    model: &'m Model,
    options: BodyKinematicsOptions,
    bodies: Vec<BodyId>,
    center_of_mass: bool,
    labels: Vec<String>,
}

impl<'m> BodyKinematics<'m> {
    /// Resolves `options.bodies` against `model` (as OpenSim's `updateBodiesToRecord`).
    ///
    /// # Errors
    /// [`ToolError::UnknownBody`] for a name that is no body of the model (ground is not one:
    /// OpenSim's BodySet does not hold it).
    pub fn new(model: &'m Model, options: &BodyKinematicsOptions) -> Result<Self, ToolError> {
        let find = |setting: &'static str, name: &str| match model.find_body(name) {
            Some(b) if b.index() != 0 => Ok(b),
            _ => Err(ToolError::UnknownBody {
                setting,
                body: name.to_string(),
            }),
        };
        let mut bodies = Vec::new();
        let mut center_of_mass = false;
        for name in &options.bodies {
            let name = name.trim();
            if name == "all" {
                bodies = all_bodies(model, &options.body_order, &find)?;
                center_of_mass = true;
                break;
            }
            if name == CENTER_OF_MASS {
                center_of_mass = true;
                continue;
            }
            bodies.push(find("bodies", name)?);
        }
        let mut labels = Vec::with_capacity(6 * bodies.len() + 3);
        for b in &bodies {
            let n = &model.body(*b).name;
            for s in ["X", "Y", "Z", "Ox", "Oy", "Oz"] {
                labels.push(format!("{n}_{s}"));
            }
        }
        if center_of_mass {
            for s in ["X", "Y", "Z"] {
                labels.push(format!("{CENTER_OF_MASS}_{s}"));
            }
        }
        Ok(Self {
            model,
            options: options.clone(),
            bodies,
            center_of_mass,
            labels,
        })
    }

    /// Column labels (the same in the three tables).
    pub fn labels(&self) -> &[String] {
        &self.labels
    }

    /// The table `which` without rows: name, labels, `inDegrees` and OpenSim's description.
    pub fn table_header(&self, which: Table3) -> Table {
        let mut t = result_table(which.table_name(), self.labels.clone(), &[], Vec::new());
        t.meta.in_degrees = Some(self.options.in_degrees);
        t.meta.comments = description(&self.model.name, self.options.local_frame);
        t
    }

    /// The three rows of one frame into `pos`, `vel`, `acc` (each [`Self::labels`] long),
    /// from the workspace's three kinematic stages (computed by the caller).
    fn frame(&self, ws: &Workspace, pos: &mut [f64], vel: &mut [f64], acc: &mut [f64]) {
        let model = self.model;
        let k = if self.options.in_degrees {
            180.0 / std::f64::consts::PI
        } else {
            1.0
        };
        let put = |row: &mut [f64], i: usize, lin: Vec3, ang: Vec3| {
            row[6 * i..6 * i + 3].copy_from_slice(lin.as_slice());
            row[6 * i + 3..6 * i + 6].copy_from_slice((ang * k).as_slice());
        };
        for (i, &b) in self.bodies.iter().enumerate() {
            let com = &model.body(b).com;
            let r = ws.pose(b).r;
            let e = to_body_fixed_xyz(&r);
            put(
                pos,
                i,
                ws.point_position(b, com),
                Vec3::new(e[0], e[1], e[2]),
            );
            let (mut v, mut w) = (ws.point_velocity(b, com), ws.angular_velocity(b));
            let (mut a, mut wd) = (ws.point_acceleration(b, com), ws.angular_acceleration(b));
            if self.options.local_frame {
                let rt = r.transpose();
                (v, w, a, wd) = (rt * v, rt * w, rt * a, rt * wd);
            }
            put(vel, i, v, w);
            put(acc, i, a, wd);
        }
        if self.center_of_mass {
            let (mut m, mut x, mut v, mut a) = (0.0, Vec3::zeros(), Vec3::zeros(), Vec3::zeros());
            for (bi, body) in model.bodies().iter().enumerate().skip(1) {
                let b = BodyId(bi as u32);
                m += body.mass;
                x += ws.point_position(b, &body.com) * body.mass;
                v += ws.point_velocity(b, &body.com) * body.mass;
                a += ws.point_acceleration(b, &body.com) * body.mass;
            }
            let i = 6 * self.bodies.len();
            pos[i..i + 3].copy_from_slice((x / m).as_slice());
            vel[i..i + 3].copy_from_slice((v / m).as_slice());
            acc[i..i + 3].copy_from_slice((a / m).as_slice());
        }
    }

    /// Every frame of `trajectory` (labelled with the model's coordinates in q order, with qd
    /// and qdd) in time order: `f(frame, time, pos, vel, acc)`; the first error of `f` stops
    /// the loop and is returned.
    ///
    /// # Errors
    /// [`ToolError::TrajectoryMissingCoordinate`] when the trajectory's labels are not the
    /// model's coordinates in q order, [`ToolError::TrajectoryMissingSeries`] without qd or
    /// qdd (both as `Err(Ok(..))`); the first error of `f` as `Err(Err(..))`.
    pub fn for_each_frame<E>(
        &self,
        trajectory: &Trajectory,
        mut f: impl FnMut(usize, f64, &[f64], &[f64], &[f64]) -> Result<(), E>,
    ) -> Result<(), Result<ToolError, E>> {
        let model = self.model;
        let nq = model.nq();
        if let Some(c) = model
            .coordinates()
            .iter()
            .enumerate()
            .find(|(k, c)| trajectory.labels().get(*k) != Some(&c.name))
            .map(|(_, c)| c)
        {
            return Err(Ok(ToolError::TrajectoryMissingCoordinate {
                coordinate: c.name.clone(),
            }));
        }
        let series = |s: Series, name: &'static str| {
            trajectory
                .series(s)
                .ok_or(Ok(ToolError::TrajectoryMissingSeries { series: name }))
        };
        let qd_all = series(Series::Qd, "speeds (qd)")?;
        let qdd_all = series(Series::Qdd, "accelerations (qdd)")?;
        let mut ws = Workspace::new(model);
        let n = self.labels.len();
        let (mut pos, mut vel, mut acc) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let (mut u, mut udot) = (vec![0.0; nq], vec![0.0; nq]);
        for fi in 0..trajectory.nframes() {
            let q = trajectory.q(fi);
            let (qd, qdd) = (
                &qd_all[fi * nq..(fi + 1) * nq],
                &qdd_all[fi * nq..(fi + 1) * nq],
            );
            if self.options.physical_speeds {
                model.u_from_qdot(q, qd, &mut u);
                model.udot_from_qddot(q, qd, qdd, &mut udot);
            } else {
                u.copy_from_slice(qd);
                udot.copy_from_slice(qdd);
            }
            ws.update_positions(model, q);
            ws.update_velocities(model, &u);
            ws.update_accelerations(model, &udot);
            self.frame(&ws, &mut pos, &mut vel, &mut acc);
            f(fi, trajectory.time()[fi], &pos, &vel, &acc).map_err(Err)?;
        }
        Ok(())
    }
}

/// The body kinematics of `model` along `trajectory` (q, qd and qdd labelled with the model's
/// coordinates in q order), module doc.
///
/// # Errors
/// [`ToolError::UnknownBody`] (see [`BodyKinematics::new`]), the trajectory errors of
/// [`BodyKinematics::for_each_frame`], [`ToolError::NonFinite`] for a result that is not
/// finite.
pub fn body_kinematics(
    model: &Model,
    trajectory: &Trajectory,
    options: &BodyKinematicsOptions,
) -> Result<BodyKinematicsOutput, ToolError> {
    let bk = BodyKinematics::new(model, options)?;
    let n = bk.labels().len() * trajectory.nframes();
    let (mut p, mut v, mut a) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    bk.for_each_frame(trajectory, |_, _, pos, vel, acc| {
        p.extend_from_slice(pos);
        v.extend_from_slice(vel);
        a.extend_from_slice(acc);
        Ok::<(), std::convert::Infallible>(())
    })
    .map_err(|e| match e {
        Ok(e) => e,
        Err(never) => match never {},
    })?;
    let table = |w: Table3, data: Vec<f64>| {
        let mut t = bk.table_header(w);
        t.time = trajectory.time().to_vec();
        t.data = data;
        t
    };
    let out = BodyKinematicsOutput {
        positions: table(Table3::Positions, p),
        velocities: table(Table3::Velocities, v),
        accelerations: table(Table3::Accelerations, a),
        diagnostics: Diagnostics::default(),
    };
    crate::finite::table("body positions", &out.positions)?;
    crate::finite::table("body velocities", &out.velocities)?;
    crate::finite::table("body accelerations", &out.accelerations)?;
    Ok(out)
}

/// The coordinates of `input` processed as [`crate::analyze`] does
/// ([`crate::analyze::coordinates`]: OpenSim's filter, degrees to radians, quintic GCV
/// splines, rows in `settings.time_range`), then [`body_kinematics`].
///
/// # Errors
/// As [`crate::analyze::coordinates`] and [`body_kinematics`].
pub fn run(
    model: &Model,
    input: &AnalyzeInput,
    settings: &AnalyzeSettings,
    options: &BodyKinematicsOptions,
) -> Result<BodyKinematicsOutput, ToolError> {
    let (trajectory, diagnostics) = crate::analyze::coordinates(model, input, settings)?;
    let mut out = body_kinematics(model, &trajectory, options)?;
    out.diagnostics = diagnostics;
    Ok(out)
}
