//! Inverse dynamics of a whole trial, as OpenSim 4.6's InverseDynamicsTool computes it.
//!
//! Steps (each reproduces OpenSim; talus-signal documents the signal processing in detail):
//! [`run`] takes the coordinates as read from a `.mot` ([`IdInput::coordinates`]) and the
//! external loads from any source ([`Loads`]; `talus_osim::setup::ExternalLoads::to_loads` makes
//! them from an ExternalLoads file and its data table).
//!
//! 1. Match the coordinate table's columns to the model's coordinates; coordinates the table
//!    lacks are held at their default value (OpenSim's `Constant(default)`).
//! 2. Coordinates: pad, resample and low-pass (`lowpass_cutoff_hz >= 0` only), degrees to
//!    radians, quintic GCV splines; q, qd and qdd are the spline and its derivatives at the
//!    output times (the processed rows inside the time range).
//! 3. External loads: every force, point and torque component a cubic GCV spline over the
//!    loads' times ([`LoadFunctions`]), evaluated at each output time; forces and points expressed in a body are re-expressed in
//!    ground at the current pose.
//! 4. Applied forces: gravity, external loads, ligaments (unless excluded; their share by
//!    [`crate::ligament_forces::LigamentKernel`]) and the model's coordinate forces
//!    (`SpringGeneralizedForce`, `CoordinateLimitForce`, unless excluded by name or `All`;
//!    each at the coordinate's value and speed, OpenSim's `calcLimitForce` /
//!    `computeForceMagnitude`); muscles and
//!    path actuators produce no force here (OpenSim's ID setups exclude muscles; an actuator's
//!    default control is 0).
//! 5. `tau = M qdd + C - G - J^T F_ext - tau_ligaments - tau_coordinate_forces` by RNEA, one
//!    workspace per thread.

use serde::{Deserialize, Serialize};
use talus_dynamics::{BodyLoad, Workspace, inverse_dynamics};
use talus_model::{BodyId, Model, Vec3};
use talus_signal::LoadFunction;
use talus_trial::{Diagnostics, Loads, Series, Table, Trajectory, WarningCode};

use crate::ligament_forces::LigamentKernel;
use crate::motion::{generalized_force_labels, result_table};
use crate::{LoadComponent, ToolError};

/// What inverse dynamics works on.
#[derive(Debug, Clone, Copy)]
pub struct IdInput<'a> {
    /// The coordinates table as read from a `.mot`/`.sto` (degrees allowed, see
    /// `meta.in_degrees`; columns are coordinate names or OpenSim 4 state paths): OpenSim's
    /// pipeline filters and splines it.
    pub coordinates: &'a Table,
    /// External loads ([`Loads::none`] for gravity only).
    pub loads: &'a Loads,
}

/// Settings of an inverse-dynamics run (OpenSim's InverseDynamicsTool properties).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IdSettings {
    /// `lowpass_cutoff_frequency_for_coordinates` (Hz); negative: no filtering.
    pub lowpass_cutoff_hz: f64,
    /// `time_range` (s).
    #[serde(with = "crate::serde_f64::pair")]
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

/// Result of an inverse-dynamics run.
#[derive(Debug, Clone, PartialEq)]
pub struct IdOutput {
    /// The coordinates, speeds and accelerations used (rad or m, per s, per s^2), labelled
    /// with the model's coordinates, at the output times.
    pub trajectory: Trajectory,
    /// Generalized forces (N m or N), columns `<coordinate>_moment` / `<coordinate>_force` in
    /// q order; name `Inverse Dynamics Generalized Forces` (the `.sto` OpenSim writes).
    pub generalized_forces: Table,
    /// Generalized forces of the ligaments (included in `generalized_forces`' balance), same
    /// columns; `None` when no ligament applies force.
    pub ligament_forces: Option<Table>,
    /// Each applied coordinate force's generalized force on its coordinate (N m or N), one
    /// column per force named as the force, at the output times (included in
    /// `generalized_forces`' balance); `None` when none applies.
    pub coordinate_forces: Option<Table>,
    /// Each applied PointToPointSpring's generalized forces `J^T F` on every coordinate
    /// (included in `generalized_forces`' balance), columns `<spring>:<label>` for each label
    /// of `generalized_forces`, springs in model order; `None` when none applies.
    pub point_springs: Option<Table>,
    /// Each applied PrescribedForce's generalized forces, as `point_springs`.
    pub prescribed_forces: Option<Table>,
    /// Warnings: missing coordinates, forces named for exclusion that do not exist.
    pub diagnostics: Diagnostics,
}

impl IdOutput {
    /// The generalized forces as a table (for writing a `.sto` OpenSim reads).
    pub fn to_table(&self) -> Table {
        self.generalized_forces.clone()
    }

    /// Output times (s).
    pub fn time(&self) -> &[f64] {
        self.trajectory.time()
    }

    /// The warnings as text lines, in the order raised.
    pub fn warning_lines(&self) -> Vec<String> {
        self.diagnostics.lines(|f| format!("frame {f}: "))
    }
}

/// Which coordinate forces apply after `forces_to_exclude` (`All`, or by name).
fn applied_coordinate_forces(model: &Model, exclude: &[String]) -> Vec<usize> {
    applied_by_name(
        model.coordinate_forces().iter().map(|c| c.name.as_str()),
        exclude,
    )
}

/// The indices of the forces `names` that `forces_to_exclude` leaves (`All`, or by name).
fn applied_by_name<'a>(names: impl Iterator<Item = &'a str>, exclude: &[String]) -> Vec<usize> {
    names
        .enumerate()
        .filter(|(_, n)| {
            !exclude
                .iter()
                .any(|e| e.eq_ignore_ascii_case("ALL") || e == n)
        })
        .map(|(i, _)| i)
        .collect()
}

/// A PointToPointSpring's two body loads at the current positions of `ws` (OpenSim's
/// `computeForce`: `T = k (d - L0)`, `T r/d` on body 1 at its point, the opposite on body 2).
fn point_spring_loads(s: &talus_model::PointSpring, ws: &Workspace, out: &mut Vec<BodyLoad>) {
    let p1 = ws.pose(s.body1).apply(&s.point1);
    let p2 = ws.pose(s.body2).apply(&s.point2);
    let r = p2 - p1;
    let d = r.norm();
    let f = r * (s.stiffness * (d - s.rest_length) / d);
    for (body, point, force) in [(s.body1, p1, f), (s.body2, p2, -f)] {
        out.push(BodyLoad {
            body,
            force,
            point,
            torque: Vec3::zeros(),
        });
    }
}

/// Each force's generalized forces `J^T F` (`per` consecutive loads of `loads` per force),
/// appended to `out`: RNEA at rest with its loads, subtracted from `base`, RNEA at rest
/// without loads (gravity cancels; `tau = ... - J^T F`).
fn load_shares(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    base: &[f64],
    loads: &[BodyLoad],
    per: usize,
    out: &mut Vec<f64>,
) {
    let zero = vec![0.0; model.nq()];
    for group in loads.chunks(per) {
        let with = inverse_dynamics(model, ws, q, &zero, &zero, group);
        out.extend(base.iter().zip(with).map(|(b, w)| b - w));
    }
}

/// A PrescribedForce's load at time `t` and the current positions of `ws` (OpenSim's
/// `implProduceForces`): force and torque in ground, or in the frame unless
/// `force_is_global`; the point in the frame, or in ground with `point_is_global`, or the
/// frame's origin.
fn prescribed_load(p: &talus_model::PrescribedForce, ws: &Workspace, t: f64) -> BodyLoad {
    let s = &p.spec;
    let ground_from_frame = ws.pose(p.body).compose(&s.frame);
    let at = |fs: &Option<[talus_model::Function; 3]>| {
        fs.as_ref()
            .map(|f| Vec3::new(f[0].value(t), f[1].value(t), f[2].value(t)))
    };
    let in_ground = |v: Vec3| {
        if s.force_is_global {
            v
        } else {
            ground_from_frame.r * v
        }
    };
    let point = match at(&s.point) {
        Some(x) if s.point_is_global => x,
        Some(x) => ground_from_frame.apply(&x),
        None => ground_from_frame.p,
    };
    BodyLoad {
        body: p.body,
        force: at(&s.force).map_or(Vec3::zeros(), in_ground),
        point,
        torque: at(&s.torque).map_or(Vec3::zeros(), in_ground),
    }
}

/// Which ligaments apply force after `forces_to_exclude` (warnings into `warnings`).
fn applied_ligaments(model: &Model, exclude: &[String], warnings: &mut Diagnostics) -> Vec<bool> {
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
                    && !model.coordinate_forces().iter().any(|c| &c.name == e)
                    && !model.point_springs().iter().any(|p| &p.name == e)
                    && !model.prescribed_forces().iter().any(|p| &p.spec.name == e)
                {
                    warnings.warn(
                        WarningCode::NotFound,
                        Some(e),
                        None,
                        format!("forces_to_exclude: no force or group named '{e}' in the model"),
                    );
                }
            }
        }
    }
    if !muscles_excluded {
        warnings.warn(
            WarningCode::Unsupported,
            None,
            None,
            "muscles are not excluded, but talus does not compute muscle forces in inverse dynamics: they contribute nothing (exclude them, as OpenSim's ID setups do)",
        );
    }
    lig_on
}

/// One load resolved against a model, each component a function of time.
#[derive(Debug, Clone)]
struct LoadFunctionsOf {
    body: BodyId,
    force_in: BodyId,
    point_in: BodyId,
    force: Option<[LoadFunction; 3]>,
    point: Option<[LoadFunction; 3]>,
    torque: Option<[LoadFunction; 3]>,
}

/// External loads ready to evaluate at any time: OpenSim's `ExternalForce` functions (a cubic
/// GCV spline of each component over the loads' times; constant or piecewise linear for one to
/// three samples) and the bodies resolved.
#[derive(Debug, Clone)]
pub struct LoadFunctions {
    loads: Vec<LoadFunctionsOf>,
}

impl LoadFunctions {
    /// Resolves `loads` against `model`, with the splines computed as `fit` says.
    ///
    /// # Errors
    /// [`ToolError::UnknownLoadBody`] when a load's body or frame is not in the model (checked
    /// in that order: applied body, force frame, point frame); [`ToolError::LoadData`] when a
    /// component cannot be fitted (non-finite values, ...).
    pub fn new(
        model: &Model,
        loads: &Loads,
        fit: talus_signal::SplineFit,
    ) -> Result<LoadFunctions, ToolError> {
        let time = loads.time();
        let mut out = Vec::with_capacity(loads.loads().len());
        for l in loads.loads() {
            let body = |n: &str| {
                model
                    .find_body(n)
                    .ok_or_else(|| ToolError::UnknownLoadBody {
                        load: l.name.clone(),
                        body: n.to_string(),
                    })
            };
            let fns = |v: &Option<Vec<[f64; 3]>>, component| -> Result<_, ToolError> {
                let Some(v) = v else { return Ok(None) };
                let columns: Vec<Vec<f64>> =
                    (0..3).map(|a| v.iter().map(|p| p[a]).collect()).collect();
                let err = |source| ToolError::LoadData {
                    load: l.name.clone(),
                    component,
                    source,
                };
                let three: [LoadFunction; 3] =
                    talus_signal::opensim_external_load_functions_with(time, &columns, fit)
                        .map_err(err)?
                        .try_into()
                        .expect("one load function per column");
                Ok(Some(three))
            };
            out.push(LoadFunctionsOf {
                body: body(&l.body)?,
                force_in: body(&l.force_expressed_in)?,
                point_in: body(&l.point_expressed_in)?,
                force: fns(&l.force, LoadComponent::Force)?,
                point: fns(&l.point, LoadComponent::Point)?,
                torque: fns(&l.torque, LoadComponent::Torque)?,
            });
        }
        Ok(LoadFunctions { loads: out })
    }

    /// Body loads in ground at time `t` (s) for the current positions stage of `ws`: forces,
    /// torques and points expressed in a body are re-expressed in ground at that pose; a load
    /// without a point acts at its body's origin.
    pub fn body_loads_at(&self, ws: &Workspace, t: f64, out: &mut Vec<BodyLoad>) {
        out.clear();
        for f in &self.loads {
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
}

fn eval3(f: &[LoadFunction; 3], t: f64) -> Vec3 {
    Vec3::new(f[0].value(t), f[1].value(t), f[2].value(t))
}

/// Runs inverse dynamics over a trial (module doc).
///
/// # Errors
/// [`ToolError::CoordinateProcessing`] when the coordinates cannot be splined,
/// [`ToolError::EmptyCoordinateRange`] when the time range is empty, and the errors of
/// [`LoadFunctions::new`].
pub fn run(model: &Model, input: &IdInput, settings: &IdSettings) -> Result<IdOutput, ToolError> {
    run_with_progress(model, input, settings, &mut |_, _| {})
}

/// [`run`], calling `progress(frames_done, frames_total)` as it goes (every 64 frames and at
/// the end).
///
/// # Errors
/// As [`run`].
pub fn run_with_progress(
    model: &Model,
    input: &IdInput,
    settings: &IdSettings,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<IdOutput, ToolError> {
    let forces = LoadFunctions::new(model, input.loads, settings.spline_fit)?;
    let mut warnings = Diagnostics::default();
    let nq = model.nq();
    let sc = crate::motion::splined_coordinates(
        model,
        input.coordinates,
        settings.lowpass_cutoff_hz,
        settings.time_range,
        settings.spline_fit,
    )?;
    for name in &sc.missing {
        let c = model
            .find_coordinate(name)
            .map(|id| model.coordinate(id).default_value)
            .unwrap_or(0.0);
        warnings.warn(
            WarningCode::CoordinateMissing,
            Some(name),
            None,
            format!("coordinate '{name}' is not in the coordinates file; held at its default {c}"),
        );
    }
    let traj = sc.trajectory;
    if traj.nframes() == 0 {
        return Err(ToolError::EmptyCoordinateRange {
            start: settings.time_range.0,
            end: settings.time_range.1,
        });
    }
    let lig_on = applied_ligaments(model, &settings.forces_to_exclude, &mut warnings);
    let mut kernel = lig_on
        .iter()
        .any(|x| *x)
        .then(|| LigamentKernel::new(model, &lig_on));
    let coord_on = applied_coordinate_forces(model, &settings.forces_to_exclude);
    let spring_on = applied_by_name(
        model.point_springs().iter().map(|p| p.name.as_str()),
        &settings.forces_to_exclude,
    );
    let mut tau_spring = Vec::new();
    let prescribed_on = applied_by_name(
        model
            .prescribed_forces()
            .iter()
            .map(|p| p.spec.name.as_str()),
        &settings.forces_to_exclude,
    );
    let mut tau_prescribed = Vec::new();
    let nf = traj.nframes();
    let mut tau_coord = Vec::with_capacity(nf * coord_on.len());
    let mut ws = Workspace::new(model);
    let mut loads = Vec::new();
    let mut tau = Vec::with_capacity(nf * nq);
    let mut tau_lig = Vec::new();
    let mut tension = vec![0.0; kernel.as_ref().map_or(0, |k| k.ligaments().len())];
    let (qd_all, qdd_all) = (
        traj.series(Series::Qd).unwrap_or(&[]),
        traj.series(Series::Qdd).unwrap_or(&[]),
    );
    let (mut u_buf, mut udot_buf) = (vec![0.0; nq], vec![0.0; nq]);
    for f in 0..nf {
        let t = traj.time()[f];
        let (q, qd, qdd) = (
            traj.q(f),
            &qd_all[f * nq..(f + 1) * nq],
            &qdd_all[f * nq..(f + 1) * nq],
        );
        ws.update_positions(model, q);
        forces.body_loads_at(&ws, t, &mut loads);
        let springs_from = loads.len();
        for &i in &spring_on {
            point_spring_loads(&model.point_springs()[i], &ws, &mut loads);
        }
        let prescribed_from = loads.len();
        for &i in &prescribed_on {
            loads.push(prescribed_load(&model.prescribed_forces()[i], &ws, t));
        }
        let (u, udot) = if settings.physical_speeds {
            model.u_from_qdot(q, qd, &mut u_buf);
            model.udot_from_qddot(q, qd, qdd, &mut udot_buf);
            (&u_buf[..], &udot_buf[..])
        } else {
            (qd, qdd)
        };
        if springs_from < loads.len() {
            let zero = vec![0.0; nq];
            let base = inverse_dynamics(model, &mut ws, q, &zero, &zero, &[]).to_vec();
            let (springs, prescribed) =
                loads[springs_from..].split_at(prescribed_from - springs_from);
            load_shares(model, &mut ws, q, &base, springs, 2, &mut tau_spring);
            load_shares(model, &mut ws, q, &base, prescribed, 1, &mut tau_prescribed);
        }
        let mut row = inverse_dynamics(model, &mut ws, q, u, udot, &loads).to_vec();
        if let Some(k) = kernel.as_mut() {
            let mut lt = vec![0.0; nq];
            k.eval(model, &ws, q, qd, &mut tension, &mut lt, None);
            for k in 0..nq {
                row[k] -= lt[k];
            }
            tau_lig.extend(lt);
        }
        for &i in &coord_on {
            let c = &model.coordinate_forces()[i];
            let k = c.coordinate.index();
            let g = c.law.generalized_force(q[k], u[k]);
            row[k] -= g;
            tau_coord.push(g);
        }
        tau.extend(row);
        if f % 64 == 63 || f + 1 == nf {
            progress(f + 1, nf);
        }
    }
    let labels = generalized_force_labels(model);
    let time = traj.time();
    let ligament_forces =
        kernel.map(|_| result_table("ligament generalized forces", labels.clone(), time, tau_lig));
    let coordinate_forces = (!coord_on.is_empty()).then(|| {
        let names = coord_on
            .iter()
            .map(|&i| model.coordinate_forces()[i].name.clone())
            .collect();
        result_table("coordinate forces", names, time, tau_coord)
    });
    let per_force = |names: Vec<&str>, what: &str, data: Vec<f64>| {
        (!names.is_empty()).then(|| {
            let cols = names
                .iter()
                .flat_map(|n| labels.iter().map(move |l| format!("{n}:{l}")))
                .collect();
            result_table(what, cols, time, data)
        })
    };
    let point_springs = per_force(
        spring_on
            .iter()
            .map(|&i| model.point_springs()[i].name.as_str())
            .collect(),
        "point spring generalized forces",
        tau_spring,
    );
    let prescribed_forces = per_force(
        prescribed_on
            .iter()
            .map(|&i| model.prescribed_forces()[i].spec.name.as_str())
            .collect(),
        "prescribed force generalized forces",
        tau_prescribed,
    );
    let generalized_forces = result_table("Inverse Dynamics Generalized Forces", labels, time, tau);
    crate::finite::trajectory("ID coordinates", &traj)?;
    crate::finite::table("ID generalized forces", &generalized_forces)?;
    if let Some(t) = &ligament_forces {
        crate::finite::table("ID ligament generalized forces", t)?;
    }
    if let Some(t) = &coordinate_forces {
        crate::finite::table("ID coordinate forces", t)?;
    }
    if let Some(t) = &point_springs {
        crate::finite::table("ID point spring generalized forces", t)?;
    }
    if let Some(t) = &prescribed_forces {
        crate::finite::table("ID prescribed force generalized forces", t)?;
    }
    Ok(IdOutput {
        generalized_forces,
        ligament_forces,
        coordinate_forces,
        point_springs,
        prescribed_forces,
        trajectory: traj,
        diagnostics: warnings,
    })
}
