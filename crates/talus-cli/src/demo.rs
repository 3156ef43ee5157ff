//! `talus demo`: the main job of talus on built-in, synthetic data.
//!
//! With no input, the demo
//! 1. builds the standalone 8-DOF foot model of the thesis (`talus_foot::build_foot`, right
//!    side, body mass 75 kg);
//! 2. synthesises one walking stance phase with `talus_synth::synthesise`: known joint curves,
//!    the model's markers with seeded Gaussian noise, and a ground reaction rolling from heel
//!    to toe, split between the calcaneus, midfoot, forefoot and toes;
//! 3. runs inverse kinematics with the Kalman smoother (`talus_tools::ik::run_kalman_ik`)
//!    — or per-frame IK with GCV-spline derivatives, [`IkMethod::PerFrame`] — and compares the
//!    angles with the known truth;
//! 4. runs inverse dynamics on the IK states (q, qd, qdd of the smoother), with and without the
//!    36 ligaments, and the joint powers;
//! 5. writes the model, markers, GRF and ExternalLoads, IK, ID, ligament forces, joint powers
//!    and SVG/PNG plots, and
//! 6. prints a summary (ranges of motion, peak moments, the largest ligament force, IK error,
//!    timings, files).
//!
//! Each step is one function below; [`run_with`] composes them. Everything is reproducible:
//! the noise comes from talus-synth's fixed-seed generator. [`run_with`] takes [`DemoOptions`]
//! (the stance's settings, IK method) for tests.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::plan::{FilePlan, Outputs};
use crate::report::{Global, Summary};
use anyhow::{Context, Result, bail};
use talus_dynamics::{BodyLoad, Workspace, inverse_dynamics, ligament_tension, path_length};
use talus_foot::{Dof, FootOptions, Sides};
use talus_io::{Table, Trc};
use talus_model::{Model, Vec3};
use talus_report::{Panel, Series};
use talus_synth::{FOOT_CURVES, StanceSettings, SyntheticStance};
use talus_tools::ik::{IkInput, IkOutput, IkSettings, KalmanSettings};
use talus_tools::ligament_forces::LigamentKernel;
use talus_tools::power::{PowerInput, PowerSettings};
use talus_trial::{Markers, Series as TrialSeries, Trajectory};

/// Fewest frames the demo runs on (its IK and splines need a dozen).
const MIN_FRAMES: usize = 12;

/// How the demo solves inverse kinematics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IkMethod {
    /// Kalman smoother over the trial (De Groote et al. 2008, thesis 3.4.1): q, qd, qdd
    /// straight from the smoother.
    Kalman,
    /// Per-frame IK (OpenSim's objective), then quintic GCV splines (GCV criterion) for q, qd
    /// and qdd.
    PerFrame,
}

/// Options of [`run_with`].
#[derive(Debug, Clone, PartialEq)]
pub struct DemoOptions {
    /// The synthetic stance: frame rate, duration, marker noise, seed, body mass (also the
    /// foot model's).
    pub stance: StanceSettings,
    /// IK method.
    pub ik: IkMethod,
    /// Kalman smoother: white-jerk spectral density of the rotations (rad^2/s^5; the
    /// translations get 1/100 of it in m^2/s^5, as `talus ik --jerk-noise`); `None`: the
    /// smoother estimates every noise parameter from the markers, as `talus ik` does.
    pub jerk_noise: Option<f64>,
    /// Write the SVG and PNG plots.
    pub plots: bool,
    /// Staged progress messages on stderr.
    pub progress: bool,
}

impl Default for DemoOptions {
    fn default() -> Self {
        Self {
            stance: StanceSettings::default(),
            ik: IkMethod::Kalman,
            jerk_noise: None,
            plots: true,
            progress: true,
        }
    }
}

/// One foot degree of freedom's results.
#[derive(Debug, Clone, PartialEq)]
pub struct DofSummary {
    /// Coordinate name.
    pub name: String,
    /// Range of motion of the true curve (deg).
    pub rom_true_deg: f64,
    /// Range of motion of the IK estimate (deg).
    pub rom_ik_deg: f64,
    /// RMS of IK minus truth over all frames (deg).
    pub ik_rms_deg: f64,
    /// Largest-magnitude moment without ligaments (N m/kg, signed; + = the coordinate's +).
    pub peak_without: f64,
    /// Largest-magnitude moment with ligaments (N m/kg, signed).
    pub peak_with: f64,
}

/// What [`run_with`] found and wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoSummary {
    /// Body mass of the subject (kg).
    pub body_mass_kg: f64,
    /// Number of frames.
    pub frames: usize,
    /// Sampling rate (Hz).
    pub rate_hz: f64,
    /// Stance duration (s).
    pub stance_s: f64,
    /// Number of markers.
    pub markers: usize,
    /// Marker noise (m).
    pub marker_noise_m: f64,
    /// IK method used.
    pub ik: IkMethod,
    /// Per foot DOF (q order).
    pub dofs: Vec<DofSummary>,
    /// RMS IK angle error over every foot DOF and frame (deg).
    pub ik_rms_deg: f64,
    /// RMS marker residual of the IK solution (m).
    pub marker_rms_m: f64,
    /// Largest ligament force at the IK poses: name, tension (N), time (% stance).
    pub largest_ligament: (String, f64, f64),
    /// Largest ligament force at the true poses (same fields), for comparison: the stiff
    /// ligaments make tensions sensitive to small IK errors.
    pub largest_ligament_true: (String, f64, f64),
    /// The plantar fascia (sum of its bands) over the IK stance.
    pub fascia: FasciaSummary,
    /// Vertical GRF peaks (body weights): first and second hump.
    pub grf_peaks_bw: (f64, f64),
    /// Stage timings (name, s).
    pub timings: Vec<(String, f64)>,
    /// Files written (what, path).
    pub files: Vec<(String, PathBuf)>,
    /// The command re-running inverse dynamics on the written files.
    pub rerun_command: String,
    /// Notes (e.g. a skipped output, IK warnings).
    pub notes: Vec<String>,
}

impl DemoSummary {
    /// The summary as printed by `talus demo`.
    pub fn to_text(&self) -> String {
        use std::fmt::Write as _;
        let mut s = String::new();
        let method = match self.ik {
            IkMethod::Kalman => "Kalman smoother (q, qd, qdd from the smoother)",
            IkMethod::PerFrame => "per-frame IK + quintic GCV splines",
        };
        let _ = writeln!(
            s,
            "talus demo: 8-DOF foot model (right side, {} kg), synthetic stance {:.2} s at {:.0} Hz ({} frames)",
            self.body_mass_kg, self.stance_s, self.rate_hz, self.frames
        );
        let _ = writeln!(
            s,
            "  IK: {method}; {} markers with {:.1} mm noise -> marker RMS {:.2} mm, angle RMS {:.3} deg over the 8 foot DOF",
            self.markers,
            self.marker_noise_m * 1e3,
            self.marker_rms_m * 1e3,
            self.ik_rms_deg
        );
        let _ = writeln!(
            s,
            "  GRF: vertical peaks {:.3} and {:.3} BW; centre of pressure heel -> toe over calcaneus, midfoot, forefoot, toes",
            self.grf_peaks_bw.0, self.grf_peaks_bw.1
        );
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "  {:<28} {:>9} {:>9} {:>9}   {:^26}",
            "", "ROM true", "ROM IK", "IK RMS", "peak moment (N m/kg)"
        );
        let _ = writeln!(
            s,
            "  {:<28} {:>9} {:>9} {:>9}   {:>12} {:>13}",
            "joint (foot DOF)", "deg", "deg", "deg", "no ligaments", "ligaments"
        );
        for d in &self.dofs {
            let _ = writeln!(
                s,
                "  {:<28} {:>9.1} {:>9.1} {:>9.3}   {:>+12.3} {:>+13.3}",
                d.name, d.rom_true_deg, d.rom_ik_deg, d.ik_rms_deg, d.peak_without, d.peak_with
            );
        }
        let _ = writeln!(
            s,
            "  (moments: + is the coordinate's + direction, e.g. ankle + = dorsiflexion; 'ligaments' = the moment left\n   after the 36 ligaments' share, i.e. what muscles must provide)"
        );
        let (ln, lf, lt) = &self.largest_ligament;
        let _ = writeln!(s);
        let (tn, tf, tt) = &self.largest_ligament_true;
        let _ = writeln!(
            s,
            "  largest ligament force: {ln} {lf:.1} N at {lt:.0} % stance (at the true poses: {tn} {tf:.1} N at {tt:.0} %)"
        );
        let fa = &self.fascia;
        let _ = writeln!(
            s,
            "  plantar fascia (sum of its bands): peak {:.1} N ({:.2} BW) at {:.0} % stance; late stance ({:.0}-{:.0} %) peak {:.1} N ({:.2} BW) at {:.0} %\n   (literature: about 1 BW in late stance, Erdemir et al. 2004; the thesis band law saturates at F_nom, 251 N in all)",
            fa.peak.0,
            fa.peak.0 / fa.body_weight_n,
            fa.peak.1,
            LATE_STANCE[0],
            LATE_STANCE[1],
            fa.late_peak.0,
            fa.late_peak.0 / fa.body_weight_n,
            fa.late_peak.1
        );
        let total: f64 = self.timings.iter().map(|(_, t)| t).sum();
        let parts: Vec<String> = self
            .timings
            .iter()
            .map(|(n, t)| format!("{n} {t:.3} s"))
            .collect();
        let _ = writeln!(s, "  timings: {} (total {total:.2} s)", parts.join(", "));
        for n in &self.notes {
            let _ = writeln!(s, "  note: {n}");
        }
        let _ = writeln!(s);
        let _ = writeln!(s, "  files:");
        for (what, p) in &self.files {
            let _ = writeln!(s, "    {:<48} {}", what, p.display());
        }
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "  re-run inverse dynamics on these files with OpenSim's pipeline (ligaments applied, as\n  id_with_ligaments.sto; add `--exclude Muscles Ligaments` for the other; qd and qdd then come\n  from GCV splines of ik.mot, so the shank DOF differ slightly from the smoother's):\n    {}",
            self.rerun_command
        );
        s
    }
}

/// Stage 1: the standalone 8-DOF right foot for a subject of `body_mass_kg`.
fn build_model(body_mass_kg: f64) -> Result<Model> {
    Ok(talus_foot::build_foot(&FootOptions {
        sides: Sides::Right,
        body_mass: Some(body_mass_kg),
        ..FootOptions::with_dof(Dof::Eight)
    })?)
}

/// Stage 2: the synthetic stance, with the demo's own minimum of frames.
fn synthesise(model: &Model, settings: &StanceSettings) -> Result<SyntheticStance> {
    let stance =
        talus_synth::synthesise(model, settings).context("cannot synthesise the stance")?;
    let frames = stance.truth.nframes();
    if frames < MIN_FRAMES {
        bail!("demo options: {frames} frames is too few (need at least {MIN_FRAMES})");
    }
    Ok(stance)
}

/// The markers as the `.trc` file the demo writes (mm in the file) and IK reads.
fn trc_of(markers: &Markers, rate_hz: f64) -> Trc {
    Trc {
        marker_names: markers.labels().to_vec(),
        data_rate: rate_hz,
        camera_rate: rate_hz,
        units_original: "mm".into(),
        file_name: "markers.trc".into(),
        frame_numbers: (1..=markers.nframes() as i64).collect(),
        time: markers.time().to_vec(),
        positions: markers.positions().to_vec(),
        ..Trc::default()
    }
}

/// IK result with states.
struct IkStates {
    ik: IkOutput,
    qd: Vec<Vec<f64>>,
    qdd: Vec<Vec<f64>>,
    /// The smoother's states table, when the smoother ran.
    states: Option<Table>,
}

/// Stage 3: inverse kinematics of the markers by `opts.ik`.
fn solve_ik(model: &Model, markers: &Markers, opts: &DemoOptions) -> Result<IkStates> {
    let input = IkInput {
        markers,
        coordinates: None,
    };
    match opts.ik {
        IkMethod::Kalman => {
            let settings = IkSettings {
                method: talus_tools::ik::IkMethod::Kalman,
                kalman: KalmanSettings {
                    jerk_noise_rotational: opts.jerk_noise,
                    jerk_noise_translational: opts.jerk_noise.map(|v| v / 100.0),
                    ..KalmanSettings::default()
                },
                ..IkSettings::default()
            };
            let ik = talus_tools::ik::run(model, &input, &settings)?;
            let states = ik.states_table();
            let qd = series_rows(&ik.trajectory, TrialSeries::Qd);
            let qdd = series_rows(&ik.trajectory, TrialSeries::Qdd);
            Ok(IkStates {
                ik,
                qd,
                qdd,
                states,
            })
        }
        IkMethod::PerFrame => {
            let ik = talus_tools::ik::run(model, &input, &IkSettings::default())?;
            gcv_states(model, ik)
        }
    }
}

/// The rows of one series of a trajectory (`[frame][coordinate]`).
fn series_rows(t: &Trajectory, s: TrialSeries) -> Vec<Vec<f64>> {
    t.series(s)
        .map(|v| v.chunks(t.ncoords().max(1)).map(<[f64]>::to_vec).collect())
        .unwrap_or_default()
}

/// Per-frame IK's q replaced by quintic GCV splines of it, with their qd and qdd.
fn gcv_states(model: &Model, mut ik: IkOutput) -> Result<IkStates> {
    let nq = model.nq();
    let nf = ik.nframes();
    let time = ik.time().to_vec();
    let mut q = series_rows(&ik.trajectory, TrialSeries::Q);
    let mut qd = vec![vec![0.0; nq]; nf];
    let mut qdd = vec![vec![0.0; nq]; nf];
    for k in 0..nq {
        let y: Vec<f64> = q.iter().map(|q| q[k]).collect();
        let sp = talus_signal::GcvSpline::fit(
            &time,
            &y,
            5,
            talus_signal::SmoothingCriterion::GeneralizedCrossValidation,
        )
        .with_context(|| format!("GCV spline of coordinate {k}"))?;
        for f in 0..nf {
            let t = time[f];
            q[f][k] = sp.value(t);
            qd[f][k] = sp.derivative(1, t);
            qdd[f][k] = sp.derivative(2, t);
        }
    }
    let tr = &ik.trajectory;
    ik.trajectory = Trajectory::new(tr.labels().to_vec(), tr.units().to_vec(), time, q.concat())?
        .with(TrialSeries::Qd, qd.concat())?;
    Ok(IkStates {
        ik,
        qd,
        qdd,
        states: None,
    })
}

/// Inverse dynamics of the IK states: without ligaments, with the ligaments' share removed,
/// the ligament tensions, and the joint powers of both moments.
struct IdResult {
    tau_without: Vec<Vec<f64>>,
    tau_with: Vec<Vec<f64>>,
    tensions: Vec<Vec<f64>>,
    /// Per frame: `tau_without * qd` of each foot DOF, then `tau_with * qd` (W).
    powers: Vec<Vec<f64>>,
}

/// Stage 4: inverse dynamics with and without ligaments, and the joint powers of the foot
/// DOF `foot` (model indices).
fn inverse_dynamics_stage(
    model: &Model,
    stance: &SyntheticStance,
    ik: &IkStates,
    foot: &[usize],
) -> Result<IdResult> {
    let tau_without = inverse_dynamics_run(model, stance, ik)?;
    let (tensions, ligament_tau) = ligament_forces(model, ik);
    let tau_with: Vec<Vec<f64>> = tau_without
        .iter()
        .zip(&ligament_tau)
        .map(|(tau, lig)| tau.iter().zip(lig).map(|(a, b)| a - b).collect())
        .collect();
    let powers = joint_powers(model, &tau_without, &tau_with, ik, foot)?;
    Ok(IdResult {
        tau_without,
        tau_with,
        tensions,
        powers,
    })
}

/// Generalized forces (N m, N) of the IK states under gravity and the stance's region loads
/// (talus-synth's loads are all in ground, as talus-dynamics takes them), per IK frame, without
/// ligaments.
fn inverse_dynamics_run(
    model: &Model,
    stance: &SyntheticStance,
    st: &IkStates,
) -> Result<Vec<Vec<f64>>> {
    let regions = stance.segment_loads.loads();
    let bodies: Vec<_> = regions
        .iter()
        .map(|l| {
            model
                .find_body(&l.body)
                .with_context(|| format!("the foot model has no body '{}'", l.body))
        })
        .collect::<Result<_>>()?;
    let v = |x: &Option<Vec<[f64; 3]>>, f: usize| x.as_ref().map_or(Vec3::zeros(), |x| x[f].into());
    let mut ws = Workspace::new(model);
    let mut loads = Vec::with_capacity(regions.len());
    let mut out = Vec::with_capacity(st.ik.frames.len());
    for (f, &fi) in st.ik.frames.iter().enumerate() {
        loads.clear();
        for (l, &body) in regions.iter().zip(&bodies) {
            loads.push(BodyLoad {
                body,
                force: v(&l.force, fi),
                point: v(&l.point, fi),
                torque: v(&l.torque, fi),
            });
        }
        let q = st.ik.q(f);
        out.push(inverse_dynamics(model, &mut ws, q, &st.qd[f], &st.qdd[f], &loads).to_vec());
    }
    Ok(out)
}

/// The ligaments at the IK poses: tensions (N, one per ligament) and their generalized forces
/// `sum_l r_l T_l` (one per coordinate), per IK frame.
fn ligament_forces(model: &Model, st: &IkStates) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let (nq, nl) = (model.nq(), model.ligaments().len());
    let mut ws = Workspace::new(model);
    let mut kernel = LigamentKernel::new(model, &vec![true; nl]);
    let nf = st.ik.nframes();
    let mut tensions = Vec::with_capacity(nf);
    let mut generalized = Vec::with_capacity(nf);
    for (f, qd) in st.qd.iter().enumerate() {
        let q = st.ik.q(f);
        ws.update_positions(model, q);
        let mut lig = vec![0.0; nq];
        let mut tens = vec![0.0; nl];
        kernel.eval(model, &ws, q, qd, &mut tens, &mut lig, None);
        tensions.push(tens);
        generalized.push(lig);
    }
    (tensions, generalized)
}

/// Joint powers `P = tau qd` (W) of the foot DOF per frame (talus-tools' power tool): the net
/// moment's (no ligaments), then the moment left after the ligaments'.
fn joint_powers(
    model: &Model,
    tau_without: &[Vec<f64>],
    tau_with: &[Vec<f64>],
    ik: &IkStates,
    foot: &[usize],
) -> Result<Vec<Vec<f64>>> {
    let time = ik.ik.time();
    let trajectory = Trajectory::new(
        ik.ik.trajectory.labels().to_vec(),
        ik.ik.trajectory.units().to_vec(),
        time.to_vec(),
        (0..ik.ik.nframes())
            .flat_map(|f| ik.ik.q(f).to_vec())
            .collect(),
    )?
    .with(TrialSeries::Qd, ik.qd.concat())?;
    let settings = PowerSettings {
        coordinates: Some(
            foot.iter()
                .map(|&k| model.coordinates()[k].name.clone())
                .collect(),
        ),
    };
    let power = |rows: &[Vec<f64>]| -> Result<Table> {
        let mut moments = table(moment_labels(model), "moments", false);
        for (t, r) in time.iter().zip(rows) {
            moments.push_row(*t, r)?;
        }
        let input = PowerInput {
            moments: &moments,
            trajectory: &trajectory,
        };
        Ok(talus_tools::power::run(model, &input, &settings)?.power)
    };
    let (net, lig) = (power(tau_without)?, power(tau_with)?);
    Ok((0..net.nrows())
        .map(|f| [net.row(f), lig.row(f)].concat())
        .collect())
}

/// The model indices of the foot DOF, in [`FOOT_CURVES`] order.
fn foot_dofs(model: &Model) -> Result<Vec<usize>> {
    FOOT_CURVES
        .iter()
        .map(|c| {
            model
                .find_coordinate(c.coordinate)
                .map(|c| c.index())
                .with_context(|| format!("the foot model has no coordinate '{}'", c.coordinate))
        })
        .collect()
}

fn range_of(v: impl Iterator<Item = f64>) -> f64 {
    let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    hi - lo
}

fn signed_peak(v: impl Iterator<Item = f64>) -> f64 {
    v.fold(0.0, |p: f64, x| if x.abs() > p.abs() { x } else { p })
}

/// Percent stance of each time (s).
fn percent(time: &[f64], stance_s: f64) -> Vec<f64> {
    time.iter().map(|t| 100.0 * t / stance_s).collect()
}

/// The plantar fascia's force (the sum of its `PlantarFascia*` bands) over the stance.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FasciaSummary {
    /// Peak force (N) and its % stance.
    pub peak: (f64, f64),
    /// Peak force (N) in late stance ([`LATE_STANCE`] % of stance) and its % stance.
    pub late_peak: (f64, f64),
    /// Body weight (N).
    pub body_weight_n: f64,
}

/// The late-stance window (% of stance) of [`FasciaSummary::late_peak`]: from heel-off to just
/// before toe-off, where the windlass loads the fascia.
pub const LATE_STANCE: [f64; 2] = [75.0, 95.0];

/// The plantar fascia's summary from per-frame tensions `rows` at `pct` % stance.
fn fascia_summary(model: &Model, rows: &[Vec<f64>], pct: &[f64], bw: f64) -> FasciaSummary {
    let bands: Vec<usize> = model
        .ligaments()
        .iter()
        .enumerate()
        .filter(|(_, l)| l.name.starts_with("PlantarFascia"))
        .map(|(k, _)| k)
        .collect();
    let mut out = FasciaSummary {
        body_weight_n: bw,
        ..FasciaSummary::default()
    };
    for (row, &p) in rows.iter().zip(pct) {
        let f: f64 = bands.iter().map(|&k| row[k]).sum();
        if f > out.peak.0 {
            out.peak = (f, p);
        }
        if (LATE_STANCE[0]..=LATE_STANCE[1]).contains(&p) && f > out.late_peak.0 {
            out.late_peak = (f, p);
        }
    }
    out
}

/// What the summary reports about the results.
struct Findings {
    dofs: Vec<DofSummary>,
    ik_rms_deg: f64,
    marker_rms_m: f64,
    largest_ligament: (String, f64, f64),
    largest_ligament_true: (String, f64, f64),
    fascia: FasciaSummary,
    grf_peaks_bw: (f64, f64),
}

/// IK against the truth and the peak moments, per foot DOF, and their RMS over all of them.
fn dof_summaries(
    model: &Model,
    stance: &SyntheticStance,
    ik: &IkStates,
    id: &IdResult,
    foot: &[usize],
    body_mass_kg: f64,
) -> (Vec<DofSummary>, f64) {
    let nfr = ik.ik.nframes();
    let truth_at = |f: usize| stance.truth.q(ik.ik.frames[f]);
    let mut dofs = Vec::new();
    let mut sq_all = 0.0;
    for &k in foot {
        let err2: f64 = (0..nfr)
            .map(|f| (ik.ik.q(f)[k] - truth_at(f)[k]).to_degrees().powi(2))
            .sum();
        sq_all += err2;
        dofs.push(DofSummary {
            name: model.coordinates()[k].name.clone(),
            rom_true_deg: range_of((0..nfr).map(|f| truth_at(f)[k].to_degrees())),
            rom_ik_deg: range_of((0..nfr).map(|f| ik.ik.q(f)[k].to_degrees())),
            ik_rms_deg: (err2 / nfr as f64).sqrt(),
            peak_without: signed_peak((0..nfr).map(|f| id.tau_without[f][k] / body_mass_kg)),
            peak_with: signed_peak((0..nfr).map(|f| id.tau_with[f][k] / body_mass_kg)),
        });
    }
    (dofs, (sq_all / (nfr * foot.len()) as f64).sqrt())
}

/// The largest tension of `rows` (per frame, per ligament): name, tension (N), % stance.
fn largest_ligament(model: &Model, rows: &[Vec<f64>], pct: &[f64]) -> (String, f64, f64) {
    let mut largest = (String::new(), 0.0, 0.0);
    for (f, row) in rows.iter().enumerate() {
        for (l, &t) in row.iter().enumerate() {
            if t > largest.1 {
                largest = (model.ligaments()[l].name.clone(), t, pct[f]);
            }
        }
    }
    largest
}

/// The ligament tensions (N) at the true poses, per frame.
fn true_tensions(model: &Model, stance: &SyntheticStance) -> Vec<Vec<f64>> {
    let mut ws = Workspace::new(model);
    (0..stance.truth.nframes())
        .map(|f| {
            let q = stance.truth.q(f);
            ws.update_positions(model, q);
            model
                .ligaments()
                .iter()
                .map(|l| ligament_tension(l, path_length(model, &ws, &l.path, q)))
                .collect()
        })
        .collect()
}

/// The summary's figures of the results.
fn findings(
    model: &Model,
    stance: &SyntheticStance,
    ik: &IkStates,
    id: &IdResult,
    foot: &[usize],
    settings: &StanceSettings,
) -> Findings {
    let (dofs, ik_rms_deg) = dof_summaries(model, stance, ik, id, foot, settings.body_mass_kg);
    let marker_rms_m = {
        let (s, n) = ik.ik.per_frame.iter().fold((0.0, 0usize), |(s, n), d| {
            (s + d.total_squared_error, n + d.markers_used)
        });
        (s / n.max(1) as f64).sqrt()
    };
    let pct = percent(ik.ik.time(), settings.stance_s);
    let true_pct = percent(stance.truth.time(), settings.stance_s);
    let bw = settings.body_mass_kg * model.gravity.norm();
    let grf = &stance.total.force;
    let half = grf.len() / 2;
    let peak_y = |r: &[[f64; 3]]| r.iter().map(|g| g[1]).fold(0.0, f64::max) / bw;
    Findings {
        dofs,
        ik_rms_deg,
        marker_rms_m,
        largest_ligament: largest_ligament(model, &id.tensions, &pct),
        largest_ligament_true: largest_ligament(model, &true_tensions(model, stance), &true_pct),
        fascia: fascia_summary(model, &id.tensions, &pct, bw),
        grf_peaks_bw: (peak_y(&grf[..half]), peak_y(&grf[half..])),
    }
}

fn table(labels: Vec<String>, name: &str, in_degrees: bool) -> Table {
    let mut t = Table::new(labels);
    t.meta.name = name.into();
    t.meta.version = Some(1);
    t.meta.in_degrees = Some(in_degrees);
    t
}

fn moment_labels(model: &Model) -> Vec<String> {
    model
        .coordinates()
        .iter()
        .map(|c| {
            format!(
                "{}{}",
                c.name,
                if c.motion_type == talus_model::MotionType::Rotational {
                    "_moment"
                } else {
                    "_force"
                }
            )
        })
        .collect()
}

/// The ExternalLoads file applying each region's columns of `datafile` to its body.
fn external_loads_xml(datafile: &str, bodies: &[&str]) -> String {
    talus_osim::setup::ExternalLoads {
        name: "talus_demo_grf".into(),
        forces: bodies
            .iter()
            .map(|body| talus_osim::setup::ExternalForce {
                name: format!("grf_{body}"),
                applied_to_body: body.to_string(),
                force_expressed_in_body: "ground".into(),
                point_expressed_in_body: "ground".into(),
                force_identifier: Some(format!("{body}_ground_force_v")),
                point_identifier: Some(format!("{body}_ground_force_p")),
                torque_identifier: Some(format!("{body}_ground_torque_")),
                data_source_name: Some(datafile.into()),
                ..Default::default()
            })
            .collect(),
        datafile: Some(datafile.into()),
        lowpass_cutoff_frequency_for_load_kinematics: Some(-1.0),
        ..Default::default()
    }
    .to_xml()
}

/// The GRF table: per region force, point and torque, then the total and its centre of
/// pressure (N, m, ground).
fn grf_table(stance: &SyntheticStance) -> Result<Table> {
    let regions = stance.segment_loads.loads();
    let mut labels = Vec::new();
    for l in regions {
        for x in ["vx", "vy", "vz", "px", "py", "pz"] {
            labels.push(format!("{}_ground_force_{x}", l.body));
        }
        for x in ["x", "y", "z"] {
            labels.push(format!("{}_ground_torque_{x}", l.body));
        }
    }
    for x in ["vx", "vy", "vz", "px", "py", "pz"] {
        labels.push(format!("total_ground_force_{x}"));
    }
    let mut grf = table(labels, "ground reaction force (synthetic)", false);
    grf.meta.comments = vec![
        "Four-region split of one synthetic GRF (calcaneus, midfoot, forefoot, toes); forces N, points m, in ground.".into(),
        "grf.xml applies the regional columns; total_* is their sum and centre of pressure (do not apply both).".into(),
    ];
    let zero = |x: &Option<Vec<[f64; 3]>>, f: usize| x.as_ref().map_or([0.0; 3], |x| x[f]);
    for (f, t) in stance.segment_loads.time().iter().enumerate() {
        let mut row = Vec::with_capacity(grf.labels.len());
        for l in regions {
            for c in [&l.force, &l.point, &l.torque] {
                row.extend(zero(c, f));
            }
        }
        row.extend(stance.total.force[f]);
        row.extend(stance.total.cop[f]);
        grf.push_row(*t, &row)?;
    }
    Ok(grf)
}

/// Files staged so far and the notes about them.
struct Written {
    files: Vec<(String, PathBuf)>,
    notes: Vec<String>,
    /// The model file.
    model: PathBuf,
    external_loads: PathBuf,
}

/// The demo's output file names in `out` (what, file, written only when needed): model,
/// markers, truth, GRF, ExternalLoads, IK (coordinates, diagnostics, warnings, Kalman states),
/// ID with and without ligaments, ligament tensions, joint powers, and the plots.
fn demo_outputs(opts: &DemoOptions) -> Vec<(&'static str, String, bool)> {
    let mut v: Vec<(&'static str, String, bool)> = [
        ("model", "foot_8dof_r.osim"),
        ("markers", "markers.trc"),
        ("true coordinates", "true_coordinates.mot"),
        ("GRF", "grf.mot"),
        ("external loads", "grf.xml"),
        ("IK coordinates", "ik.mot"),
        ("IK diagnostics", "ik_diagnostics.tsv"),
    ]
    .into_iter()
    .map(|(r, f)| (r, f.to_string(), false))
    .collect();
    v.push(("IK warnings", "ik_warnings.txt".into(), true));
    if opts.ik == IkMethod::Kalman {
        v.push(("Kalman states", "ik_states.sto".into(), false));
    }
    for (r, f) in [
        ("ID without ligaments", "id_without_ligaments.sto"),
        ("ID with ligaments", "id_with_ligaments.sto"),
        ("ligament tensions", "ligament_forces.sto"),
        ("joint powers", "joint_powers.sto"),
    ] {
        v.push((r, f.into(), false));
    }
    if opts.plots {
        for name in PLOTS {
            v.push(("plot", format!("{name}.svg"), false));
            v.push(("plot", format!("{name}.png"), false));
        }
    }
    v
}

/// The plot grids' file stems.
const PLOTS: [&str; 3] = ["joint_angles", "joint_moments", "grf"];

/// The files the demo writes into `out` (it reads none).
pub fn files(out: &Path, opts: &DemoOptions) -> FilePlan {
    let mut p = FilePlan::new();
    for (role, f, optional) in demo_outputs(opts) {
        if optional {
            p.optional_output(role, &out.join(f));
        } else {
            p.output(role, &out.join(f));
        }
    }
    p
}

/// Stage 5a: the inputs of the trial: model, markers, true coordinates, GRF, ExternalLoads.
fn write_trial(
    out: &Path,
    model: &Model,
    stance: &SyntheticStance,
    trc: &Trc,
    w: &mut Outputs,
) -> Result<Written> {
    let mut files: Vec<(String, PathBuf)> = Vec::new();
    let osim = out.join("foot_8dof_r.osim");
    w.bytes(&osim, talus_osim::model_to_osim_string(model).as_bytes())?;
    files.push(("model (OpenSim 4)".into(), osim.clone()));
    let trc_path = out.join("markers.trc");
    w.bytes(&trc_path, talus_io::trc_to_string(trc).as_bytes())?;
    files.push(("markers (mm, 1 mm noise)".into(), trc_path));
    let truth = stance
        .truth
        .table(talus_trial::Series::Q, "true coordinates (synthetic)", true)
        .context("the truth has coordinates")?;
    let truth_path = out.join("true_coordinates.mot");
    w.sto(&truth_path, &truth, false)?;
    files.push(("true coordinates (deg)".into(), truth_path));
    let grf_path = out.join("grf.mot");
    w.sto(&grf_path, &grf_table(stance)?, false)?;
    files.push(("GRF (4 regions + total)".into(), grf_path));
    let xml_path = out.join("grf.xml");
    let bodies: Vec<&str> = stance
        .segment_loads
        .loads()
        .iter()
        .map(|l| l.body.as_str())
        .collect();
    w.xml(&xml_path, &external_loads_xml("grf.mot", &bodies))?;
    files.push(("ExternalLoads for `talus id`".into(), xml_path.clone()));
    Ok(Written {
        files,
        notes: Vec::new(),
        model: osim,
        external_loads: xml_path,
    })
}

/// Stage 5b: IK coordinates, diagnostics, warnings and the smoother's states; returns the
/// coordinates' file.
fn write_ik(out: &Path, ik: &IkStates, w: &mut Written, o: &mut Outputs) -> Result<PathBuf> {
    let ik_path = out.join("ik.mot");
    o.sto(&ik_path, &ik.ik.motion_table(), false)?;
    w.files
        .push(("IK coordinates (deg)".into(), ik_path.clone()));
    let diag = out.join("ik_diagnostics.tsv");
    o.commented_text(&diag, &ik.ik.diagnostics_text())?;
    w.files.push(("IK per-frame diagnostics".into(), diag));
    let warnings = ik.ik.warning_lines();
    if !warnings.is_empty() {
        let p = out.join("ik_warnings.txt");
        let mut text = warnings.join("\n");
        text.push('\n');
        o.commented_text(&p, &text)?;
        w.notes.push(format!(
            "IK reported {} warning(s) (e.g. markers down-weighted as outliers, coordinates no marker determines): {}",
            warnings.len(),
            p.display()
        ));
        w.files.push(("IK warnings".into(), p));
    }
    if let Some(states) = &ik.states {
        let p = out.join("ik_states.sto");
        o.sto(&p, states, false)?;
        w.files.push(("Kalman states q, qd, qdd and SDs".into(), p));
    }
    Ok(ik_path)
}

/// Stages `rows` (one per `time`) as the table `name` with `labels`, returning its path.
fn write_rows(
    out: &Path,
    name: &str,
    mut t: Table,
    time: &[f64],
    rows: &[Vec<f64>],
    o: &mut Outputs,
) -> Result<PathBuf> {
    for (time, r) in time.iter().zip(rows) {
        t.push_row(*time, r)?;
    }
    let p = out.join(name);
    o.sto(&p, &t, false)?;
    Ok(p)
}

/// Stage 5c: ID with and without ligaments, ligament tensions, joint powers.
fn write_id(
    out: &Path,
    model: &Model,
    ik: &IkStates,
    id: &IdResult,
    foot: &[usize],
    w: &mut Written,
    o: &mut Outputs,
) -> Result<()> {
    let time = ik.ik.time();
    let title = "Inverse Dynamics Generalized Forces";
    for (what, name, rows) in [
        (
            "ID without ligaments (N m)",
            "id_without_ligaments.sto",
            &id.tau_without,
        ),
        (
            "ID with ligaments (N m)",
            "id_with_ligaments.sto",
            &id.tau_with,
        ),
    ] {
        let t = table(moment_labels(model), title, false);
        w.files
            .push((what.into(), write_rows(out, name, t, time, rows, o)?));
    }
    let names = model.ligaments().iter().map(|l| l.name.clone()).collect();
    let lig = table(names, "ligament tensions", false);
    let p = write_rows(out, "ligament_forces.sto", lig, time, &id.tensions, o)?;
    w.files.push(("ligament tensions (N)".into(), p));
    let coord = |k: usize| &model.coordinates()[k].name;
    let mut labels: Vec<String> = foot
        .iter()
        .map(|&k| format!("{}_power", coord(k)))
        .collect();
    labels.extend(
        foot.iter()
            .map(|&k| format!("{}_power_with_ligaments", coord(k))),
    );
    let mut pw = table(labels, "joint powers", false);
    pw.meta.comments = vec![
        "P = tau * qd (W) per foot DOF; <dof>_power uses the net moment (ID without ligaments), <dof>_power_with_ligaments the moment left after the ligaments.".into(),
    ];
    let p = write_rows(out, "joint_powers.sto", pw, time, &id.powers, o)?;
    w.files.push(("joint powers (W)".into(), p));
    Ok(())
}

/// One line of a plot.
fn line(label: &str, x: &[f64], y: Vec<f64>) -> Series {
    Series {
        label: label.into(),
        x: x.to_vec(),
        y,
        band: None,
    }
}

/// The true and IK angle of each foot DOF (deg).
fn angle_panels(
    model: &Model,
    stance: &SyntheticStance,
    ik: &IkStates,
    foot: &[usize],
    ik_label: &str,
    pct: [&[f64]; 2],
) -> Vec<Panel> {
    let truth = &stance.truth;
    foot.iter()
        .map(|&k| Panel {
            title: model.coordinates()[k].name.clone(),
            x_label: "% stance".into(),
            y_label: "deg".into(),
            series: vec![
                line(
                    "true",
                    pct[0],
                    (0..truth.nframes())
                        .map(|f| truth.q(f)[k].to_degrees())
                        .collect(),
                ),
                line(
                    ik_label,
                    pct[1],
                    (0..ik.ik.nframes())
                        .map(|f| ik.ik.q(f)[k].to_degrees())
                        .collect(),
                ),
            ],
        })
        .collect()
}

/// The moment of each foot DOF with and without ligaments (N m/kg).
fn moment_panels(
    model: &Model,
    id: &IdResult,
    foot: &[usize],
    pct: &[f64],
    body_mass_kg: f64,
) -> Vec<Panel> {
    let per_kg = |rows: &[Vec<f64>], k: usize| rows.iter().map(|r| r[k] / body_mass_kg).collect();
    foot.iter()
        .map(|&k| Panel {
            title: format!("{} moment", model.coordinates()[k].name),
            x_label: "% stance".into(),
            y_label: "N m/kg".into(),
            series: vec![
                line("without ligaments", pct, per_kg(&id.tau_without, k)),
                line("with ligaments", pct, per_kg(&id.tau_with, k)),
            ],
        })
        .collect()
}

/// The GRF (body weights), the centre of pressure from the heel contact, and the four largest
/// ligament forces.
fn grf_panels(
    model: &Model,
    stance: &SyntheticStance,
    id: &IdResult,
    pct: [&[f64]; 2],
    bw: f64,
) -> Vec<Panel> {
    let mut top: Vec<(usize, f64)> = (0..model.ligaments().len())
        .map(|l| (l, id.tensions.iter().map(|r| r[l]).fold(0.0, f64::max)))
        .collect();
    top.sort_by(|a, b| b.1.total_cmp(&a.1));
    let total = &stance.total;
    let heel0 = total.cop[0][0];
    vec![
        Panel {
            title: "ground reaction force".into(),
            x_label: "% stance".into(),
            y_label: "body weights".into(),
            series: ["anterior (x)", "vertical (y)", "lateral (z)"]
                .iter()
                .enumerate()
                .map(|(i, l)| line(l, pct[0], total.force.iter().map(|g| g[i] / bw).collect()))
                .collect(),
        },
        Panel {
            title: "centre of pressure".into(),
            x_label: "% stance".into(),
            y_label: "m from the heel contact".into(),
            series: vec![line(
                "anterior",
                pct[0],
                total.cop.iter().map(|c| c[0] - heel0).collect(),
            )],
        },
        Panel {
            title: "largest ligament forces".into(),
            x_label: "% stance".into(),
            y_label: "N".into(),
            series: top
                .iter()
                .take(4)
                .map(|&(l, _)| {
                    line(
                        &model.ligaments()[l].name,
                        pct[1],
                        id.tensions.iter().map(|r| r[l]).collect(),
                    )
                })
                .collect(),
        },
    ]
}

/// Stage 6: the three plot grids, SVG and PNG.
fn plot(
    out: &Path,
    model: &Model,
    stance: &SyntheticStance,
    ik: &IkStates,
    id: &IdResult,
    foot: &[usize],
    opts: &DemoOptions,
    files: &mut Vec<(String, PathBuf)>,
    o: &mut Outputs,
) -> Result<()> {
    let settings = &opts.stance;
    let ik_label = match opts.ik {
        IkMethod::Kalman => "IK (Kalman)",
        IkMethod::PerFrame => "IK (per frame)",
    };
    let true_pct = percent(stance.truth.time(), settings.stance_s);
    let pct = percent(ik.ik.time(), settings.stance_s);
    let bw = settings.body_mass_kg * model.gravity.norm();
    let pcts = [true_pct.as_slice(), pct.as_slice()];
    let grids = [
        (
            "joint_angles",
            angle_panels(model, stance, ik, foot, ik_label, pcts),
            "joint angles, true vs IK",
        ),
        (
            "joint_moments",
            moment_panels(model, id, foot, &pct, settings.body_mass_kg),
            "moments with/without ligaments",
        ),
        (
            "grf",
            grf_panels(model, stance, id, pcts, bw),
            "GRF, COP, ligament forces",
        ),
    ];
    for (name, panels, what) in grids {
        let cols = if name == "grf" { 3 } else { 4 };
        let svg = out.join(format!("{name}.svg"));
        let png = out.join(format!("{name}.png"));
        let (svg_text, png_bytes) =
            talus_report::render_grid(&panels, cols, &svg.display().to_string())?;
        o.bytes(&svg, svg_text.as_bytes())?;
        o.bytes(&png, &png_bytes)?;
        files.push((format!("plot: {what} (SVG)"), svg));
        files.push((format!("plot: {what} (PNG)"), png));
    }
    Ok(())
}

/// The `talus id` command re-running inverse dynamics on the written files (`ik`: the IK
/// coordinates).
fn rerun_command(out: &Path, w: &Written, ik: &Path) -> String {
    let q = |p: &Path| {
        let s = p.display().to_string();
        if s.contains([' ', '\'', '"']) {
            format!("'{s}'")
        } else {
            s
        }
    };
    format!(
        "talus id --model {} --coordinates {} --external-loads {} --exclude Muscles --out {}",
        q(&w.model),
        q(ik),
        q(&w.external_loads),
        q(&out.join("id_rerun.sto"))
    )
}

/// Stage timer with optional stderr messages.
struct Stages {
    progress: bool,
    start: Instant,
    timings: Vec<(String, f64)>,
    n: usize,
}

impl Stages {
    const TOTAL: usize = 6;
    fn begin(&mut self, what: &str) {
        self.n += 1;
        if self.progress {
            eprintln!("[{}/{}] {what} ...", self.n, Self::TOTAL);
        }
        self.start = Instant::now();
    }
    fn end(&mut self, short: &str) {
        let dt = self.start.elapsed().as_secs_f64();
        if self.progress {
            eprintln!("      done in {dt:.3} s");
        }
        self.timings.push((short.into(), dt));
    }
}

/// Runs the demo with default options, writing into `out`; returns the summary for the
/// caller to print (`--dry-run`: the plan only).
///
/// # Errors
/// A refused output (usage error), or what [`run_with`] reports.
pub fn run(out: &Path, g: Global) -> Result<Summary> {
    let opts = DemoOptions {
        progress: !g.quiet,
        ..DemoOptions::default()
    };
    let mut sum = Summary::new("demo");
    sum.files = files(out, &opts);
    sum.files.check(g.force)?;
    if g.dry_run {
        return Ok(sum);
    }
    let demo = run_planned(out, &opts, &sum.files)?;
    for l in demo.to_text().lines() {
        sum.line(l);
    }
    for (step, seconds) in &demo.timings {
        sum.timings.push(crate::report::Step {
            step: step.clone(),
            seconds: *seconds,
        });
    }
    Ok(sum)
}

/// Runs the demo (module doc) with `opts`, writing into `out` (created if missing; files
/// there that talus did not write are refused); returns the summary without printing it.
///
/// # Errors
/// A refused output, invalid options (fewer than 12 frames included), an IK failure, or a
/// file that cannot be written (then none is; the error names it).
pub fn run_with(out: &Path, opts: &DemoOptions) -> Result<DemoSummary> {
    let mut plan = files(out, opts);
    plan.check(false)?;
    run_planned(out, opts, &plan)
}

/// [`run_with`] on a checked plan ([`files`]).
fn run_planned(out: &Path, opts: &DemoOptions, plan: &FilePlan) -> Result<DemoSummary> {
    let mut st = Stages {
        progress: opts.progress,
        start: Instant::now(),
        timings: Vec::new(),
        n: 0,
    };
    let settings = &opts.stance;

    st.begin(&format!(
        "building the 8-DOF foot model (right side, {} kg)",
        settings.body_mass_kg
    ));
    let model = build_model(settings.body_mass_kg)?;
    st.end("model");

    st.begin("synthesising a stance phase (kinematics, markers, GRF)");
    let stance = synthesise(&model, settings)?;
    let trc = trc_of(&stance.markers, settings.rate_hz);
    st.end("synthesis");

    st.begin(match opts.ik {
        IkMethod::Kalman => "inverse kinematics (Kalman smoother)",
        IkMethod::PerFrame => "inverse kinematics (per frame + GCV splines)",
    });
    let ik = solve_ik(&model, &stance.markers, opts)?;
    st.end("IK");

    st.begin("inverse dynamics with and without ligaments");
    let foot = foot_dofs(&model)?;
    let id = inverse_dynamics_stage(&model, &stance, &ik, &foot)?;
    st.end("ID");

    let found = findings(&model, &stance, &ik, &id, &foot, settings);

    st.begin("writing files");
    let mut o = Outputs::new(plan)?;
    let mut written = write_trial(out, &model, &stance, &trc, &mut o)?;
    let ik_path = write_ik(out, &ik, &mut written, &mut o)?;
    write_id(out, &model, &ik, &id, &foot, &mut written, &mut o)?;
    st.end("files");

    st.begin("plotting");
    if opts.plots {
        plot(
            out,
            &model,
            &stance,
            &ik,
            &id,
            &foot,
            opts,
            &mut written.files,
            &mut o,
        )?;
    }
    o.commit()?;
    st.end("plots");

    Ok(DemoSummary {
        body_mass_kg: settings.body_mass_kg,
        frames: ik.ik.nframes(),
        rate_hz: settings.rate_hz,
        stance_s: settings.stance_s,
        markers: stance.markers.nmarkers(),
        marker_noise_m: settings.marker_noise_m,
        ik: opts.ik,
        dofs: found.dofs,
        ik_rms_deg: found.ik_rms_deg,
        marker_rms_m: found.marker_rms_m,
        largest_ligament: found.largest_ligament,
        largest_ligament_true: found.largest_ligament_true,
        fascia: found.fascia,
        grf_peaks_bw: found.grf_peaks_bw,
        timings: st.timings,
        rerun_command: rerun_command(out, &written, &ik_path),
        files: written.files,
        notes: written.notes,
    })
}
