//! Inverse dynamics of a whole trial, as OpenSim 4.6's InverseDynamicsTool computes it.
//!
//! Steps (each reproduces OpenSim; talus-signal documents the signal processing in detail):
//! 1. Match the coordinate table's columns to the model's coordinates; coordinates the table
//!    lacks are held at their default value (OpenSim's `Constant(default)`).
//! 2. Coordinates: pad, resample and low-pass (`lowpass_cutoff_hz >= 0` only), degrees to
//!    radians, quintic GCV splines; q, qd and qdd are the spline and its derivatives at the
//!    output times (the processed rows inside the time range).
//! 3. External loads: every force, point and torque column a cubic GCV spline of the load file,
//!    evaluated at each output time; forces and points expressed in a body are re-expressed in
//!    ground at the current pose.
//! 4. Applied forces: gravity, external loads and ligaments (unless excluded); muscles and
//!    path actuators produce no force here (OpenSim's ID setups exclude muscles; an actuator's
//!    default control is 0).
//! 5. `tau = M qdd + C - G - J^T F_ext - tau_ligaments` by RNEA, one workspace per thread.

use talus_dynamics::{BodyLoad, Workspace, inverse_dynamics, ligament_tension, path_kinematics};
use talus_io::{ExternalLoads, Table};
use talus_model::{BodyId, Model, MotionType, Vec3};
use talus_signal::LoadFunction;

/// Settings of an inverse-dynamics run (OpenSim's InverseDynamicsTool properties).
#[derive(Debug, Clone, PartialEq)]
pub struct IdSettings {
    /// `lowpass_cutoff_frequency_for_coordinates` (Hz); negative: no filtering.
    pub lowpass_cutoff_hz: f64,
    /// `time_range` (s).
    pub time_range: (f64, f64),
    /// `forces_to_exclude`: force names, or the keywords `All`, `Actuators`, `Muscles`,
    /// `Ligaments` (keywords case-insensitive, names case-sensitive, as OpenSim).
    pub forces_to_exclude: Vec<String>,
    /// How the coordinate and load splines are computed: the interpolating spline OpenSim's
    /// GCV search converges to (default, fast), or the search itself (bit-exact with OpenSim).
    pub spline_fit: talus_signal::SplineFit,
    /// The speeds fed to the dynamics. `false` (default), as OpenSim's InverseDynamicsTool:
    /// the coordinate splines' first and second derivatives are used as the speeds `u` and
    /// their derivatives `udot` (what parity with OpenSim needs). `true`: the speeds of the
    /// motion the coordinates describe, `u = N(q)^-1 qd` and `udot = d/dt (N(q)^-1 qd)`
    /// ([`Model::u_from_qdot`], [`Model::udot_from_qddot`]). The two differ only for Ball and
    /// Free joints, whose rotational speeds are angular velocities (NOTATION.md).
    pub physical_speeds: bool,
}

impl Default for IdSettings {
    fn default() -> Self {
        Self {
            lowpass_cutoff_hz: -1.0,
            time_range: (f64::NEG_INFINITY, f64::INFINITY),
            forces_to_exclude: vec!["Muscles".into()],
            spline_fit: talus_signal::SplineFit::Interpolating,
            physical_speeds: false,
        }
    }
}

/// One external force ready to evaluate.
#[derive(Debug, Clone)]
pub struct ExternalForceData {
    /// Name (from the ExternalLoads file).
    pub name: String,
    /// Body the force acts on.
    pub body: BodyId,
    /// Body the force vector is expressed in (ground = BodyId(0)).
    pub force_in: BodyId,
    /// Body the point is expressed in.
    pub point_in: BodyId,
    /// Force x, y, z as functions of time (None: no force).
    pub force: Option<[LoadFunction; 3]>,
    /// Point x, y, z (None: the body origin).
    pub point: Option<[LoadFunction; 3]>,
    /// Torque x, y, z (None: no torque).
    pub torque: Option<[LoadFunction; 3]>,
}

/// Why an inverse-dynamics run could not be done.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdError {
    /// The coordinate data cannot be processed.
    #[error("coordinates: {0}")]
    Coordinates(String),
    /// An external force refers to something missing.
    #[error("external force '{force}': {message}")]
    ExternalForce {
        /// The ExternalForce's name.
        force: String,
        /// What is wrong.
        message: String,
    },
    /// The time range selects no frames.
    #[error("time range {0} to {1} s selects no frames of the coordinates")]
    EmptyRange(f64, f64),
}

/// Result of an inverse-dynamics run.
#[derive(Debug, Clone, PartialEq)]
pub struct IdOutput {
    /// Output times (s).
    pub time: Vec<f64>,
    /// Column labels, OpenSim style: `<coordinate>_moment` or `<coordinate>_force`, q order.
    pub labels: Vec<String>,
    /// Generalized forces, `[frame][coordinate]` (N m or N).
    pub tau: Vec<Vec<f64>>,
    /// Coordinates used, `[frame][coordinate]` (rad or m).
    pub q: Vec<Vec<f64>>,
    /// Speeds used.
    pub qd: Vec<Vec<f64>>,
    /// Accelerations used.
    pub qdd: Vec<Vec<f64>>,
    /// Generalized forces of the ligaments, `[frame][coordinate]` (included in `tau`'s balance;
    /// empty when no ligament applies force).
    pub tau_ligaments: Vec<Vec<f64>>,
    /// Non-fatal notes: missing coordinates, forces named for exclusion that do not exist.
    pub warnings: Vec<String>,
}

impl IdOutput {
    /// The generalized forces as a table (for writing a `.sto` OpenSim reads).
    pub fn to_table(&self) -> Table {
        let mut t = Table::new(self.labels.clone());
        t.meta.name = "Inverse Dynamics Generalized Forces".into();
        t.meta.version = Some(1);
        t.meta.in_degrees = Some(false);
        for (time, row) in self.time.iter().zip(&self.tau) {
            // Labels and rows are built together, so the shapes always agree.
            let _ = t.push_row(*time, row);
        }
        t
    }
}

/// Which forces apply after `forces_to_exclude`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Applied {
    ligaments: bool,
}

fn applied_forces(
    model: &Model,
    exclude: &[String],
    warnings: &mut Vec<String>,
) -> (Applied, Vec<bool>) {
    let mut lig_on = vec![true; model.ligaments().len()];
    let mut muscles_excluded = model.muscles().is_empty();
    for e in exclude {
        match e.to_uppercase().as_str() {
            "ALL" => {
                lig_on.iter_mut().for_each(|x| *x = false);
                muscles_excluded = true;
            }
            "MUSCLES" | "ACTUATORS" => muscles_excluded = true,
            "LIGAMENTS" => lig_on.iter_mut().for_each(|x| *x = false),
            _ => {
                if let Some(k) = model.ligaments().iter().position(|l| &l.name == e) {
                    lig_on[k] = false;
                } else if !model.muscles().iter().any(|m| &m.name == e)
                    && !model.actuators().iter().any(|a| &a.name == e)
                {
                    warnings.push(format!(
                        "forces_to_exclude: no force or group named '{e}' in the model"
                    ));
                }
            }
        }
    }
    if !muscles_excluded {
        warnings.push("muscles are not excluded, but talus does not compute muscle forces in inverse dynamics: they contribute nothing (exclude them, as OpenSim's ID setups do)".into());
    }
    (
        Applied {
            ligaments: lig_on.iter().any(|x| *x),
        },
        lig_on,
    )
}

/// Resolves an ExternalLoads description against its data table and the model.
///
/// # Errors
/// [`IdError::ExternalForce`] when a body is not in the model or an identifier does not match
/// exactly three columns of the data.
pub fn external_forces(
    model: &Model,
    loads: &ExternalLoads,
    data: &Table,
) -> Result<Vec<ExternalForceData>, IdError> {
    external_forces_with(model, loads, data, talus_signal::SplineFit::Interpolating)
}

/// [`external_forces`] with the load splines computed as `fit` says.
///
/// # Errors
/// As [`external_forces`].
pub fn external_forces_with(
    model: &Model,
    loads: &ExternalLoads,
    data: &Table,
    fit: talus_signal::SplineFit,
) -> Result<Vec<ExternalForceData>, IdError> {
    let mut out = Vec::new();
    for f in loads.forces.iter().filter(|f| !f.is_disabled) {
        let err = |m: String| IdError::ExternalForce {
            force: f.name.clone(),
            message: m,
        };
        let body = |n: &str| {
            model
                .find_body(n)
                .ok_or_else(|| err(format!("body '{n}' is not in the model")))
        };
        let cols = |id: &Option<String>,
                    what: &str|
         -> Result<Option<[LoadFunction; 3]>, IdError> {
            let Some(id) = id.as_deref().map(str::trim).filter(|s| !s.is_empty()) else {
                return Ok(None);
            };
            // OpenSim's Storage::getColumnIndicesForIdentifier: the columns whose label starts
            // with the identifier, in file order.
            let idx: Vec<usize> = data
                .labels
                .iter()
                .enumerate()
                .filter(|(_, l)| l.starts_with(id))
                .map(|(i, _)| i)
                .collect();
            if idx.len() != 3 {
                return Err(err(format!(
                    "{what} identifier '{id}' matches {} columns of the load data, expected 3",
                    idx.len()
                )));
            }
            let columns: Vec<Vec<f64>> = idx
                .iter()
                .map(|&c| (0..data.nrows()).map(|r| data.row(r)[c]).collect())
                .collect();
            let fns = talus_signal::opensim_external_load_functions_with(&data.time, &columns, fit)
                .map_err(|e| err(format!("{what} data: {e}")))?;
            let arr: [LoadFunction; 3] = fns
                .try_into()
                .map_err(|_| err("expected three load functions".into()))?;
            Ok(Some(arr))
        };
        out.push(ExternalForceData {
            name: f.name.clone(),
            body: body(&f.applied_to_body)?,
            force_in: body(&f.force_expressed_in_body)?,
            point_in: body(&f.point_expressed_in_body)?,
            force: cols(&f.force_identifier, "force")?,
            point: cols(&f.point_identifier, "point")?,
            torque: cols(&f.torque_identifier, "torque")?,
        });
    }
    Ok(out)
}

fn eval3(f: &[LoadFunction; 3], t: f64) -> Vec3 {
    Vec3::new(f[0].value(t), f[1].value(t), f[2].value(t))
}

/// Body loads in ground at time `t` for the current positions stage of `ws`.
pub fn body_loads_at(
    ws: &Workspace,
    forces: &[ExternalForceData],
    t: f64,
    out: &mut Vec<BodyLoad>,
) {
    out.clear();
    for f in forces {
        let rot_of = |b: BodyId| ws.pose(b).r;
        let force = f
            .force
            .as_ref()
            .map_or(Vec3::zeros(), |fx| rot_of(f.force_in) * eval3(fx, t));
        let torque = f
            .torque
            .as_ref()
            .map_or(Vec3::zeros(), |tx| rot_of(f.force_in) * eval3(tx, t));
        let point = match &f.point {
            Some(px) => ws.pose(f.point_in).apply(&eval3(px, t)),
            None => ws.pose(f.body).p,
        };
        out.push(BodyLoad {
            body: f.body,
            force,
            point,
            torque,
        });
    }
}

/// Runs inverse dynamics over a trial.
///
/// `coordinates`: the coordinates table as read (degrees allowed, see `meta.in_degrees`);
/// `forces`: resolved external forces (see [`external_forces`]).
///
/// # Errors
/// [`IdError`] when the coordinates cannot be splined or the time range is empty.
pub fn run_inverse_dynamics(
    model: &Model,
    coordinates: &Table,
    forces: &[ExternalForceData],
    settings: &IdSettings,
) -> Result<IdOutput, IdError> {
    run_inverse_dynamics_with_progress(model, coordinates, forces, settings, &mut |_, _| {})
}

/// [`run_inverse_dynamics`], calling `progress(frames_done, frames_total)` as it goes (every 64
/// frames and at the end).
///
/// # Errors
/// As [`run_inverse_dynamics`].
pub fn run_inverse_dynamics_with_progress(
    model: &Model,
    coordinates: &Table,
    forces: &[ExternalForceData],
    settings: &IdSettings,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<IdOutput, IdError> {
    let mut warnings = Vec::new();
    let nq = model.nq();
    let sc = crate::motion::splined_coordinates(
        model,
        coordinates,
        settings.lowpass_cutoff_hz,
        settings.time_range,
        settings.spline_fit,
    )
    .map_err(|e| IdError::Coordinates(e.to_string()))?;
    for name in &sc.missing {
        let c = model
            .find_coordinate(name)
            .map(|id| model.coordinate(id).default_value)
            .unwrap_or(0.0);
        warnings.push(format!(
            "coordinate '{name}' is not in the coordinates file; held at its default {c}"
        ));
    }
    if sc.time.is_empty() {
        return Err(IdError::EmptyRange(
            settings.time_range.0,
            settings.time_range.1,
        ));
    }
    let (applied, lig_on) = applied_forces(model, &settings.forces_to_exclude, &mut warnings);
    let nf = sc.time.len();
    let crate::motion::SplinedCoordinates {
        time: out_time,
        q,
        qd,
        qdd,
        ..
    } = sc;
    let mut ws = Workspace::new(model);
    let (mut u_buf, mut udot_buf) = (vec![0.0; nq], vec![0.0; nq]);
    let mut loads = Vec::new();
    let mut tau = Vec::with_capacity(nf);
    let mut tau_lig = Vec::new();
    for f in 0..nf {
        let t = out_time[f];
        ws.update_positions(model, &q[f]);
        body_loads_at(&ws, forces, t, &mut loads);
        let (u, udot) = if settings.physical_speeds {
            model.u_from_qdot(&q[f], &qd[f], &mut u_buf);
            model.udot_from_qddot(&q[f], &qd[f], &qdd[f], &mut udot_buf);
            (&u_buf[..], &udot_buf[..])
        } else {
            (&qd[f][..], &qdd[f][..])
        };
        let mut row = inverse_dynamics(model, &mut ws, &q[f], u, udot, &loads).to_vec();
        if applied.ligaments {
            let mut lt = vec![0.0; nq];
            for (l, on) in model.ligaments().iter().zip(&lig_on) {
                if !on {
                    continue;
                }
                let pk = path_kinematics(model, &ws, &l.path, &q[f], &qd[f]);
                let tension = ligament_tension(l, pk.length);
                for k in 0..nq {
                    lt[k] += tension * pk.moment_arms[k];
                }
            }
            for k in 0..nq {
                row[k] -= lt[k];
            }
            tau_lig.push(lt);
        }
        tau.push(row);
        if f % 64 == 63 || f + 1 == nf {
            progress(f + 1, nf);
        }
    }
    let labels = model
        .coordinates()
        .iter()
        .map(|c| {
            format!(
                "{}{}",
                c.name,
                if c.motion_type == MotionType::Rotational {
                    "_moment"
                } else {
                    "_force"
                }
            )
        })
        .collect();
    Ok(IdOutput {
        time: out_time,
        labels,
        tau,
        q,
        qd,
        qdd,
        tau_ligaments: tau_lig,
        warnings,
    })
}
