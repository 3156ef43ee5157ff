//! `talus ik`: inverse kinematics from an OpenSim InverseKinematicsTool setup or flags,
//! per-frame (OpenSim's objective) or by the Kalman smoother, with setup, automatic (IMD) or
//! file marker weights.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, anyhow, bail};
use talus_tools::ik::{
    CoordinateTaskSpec, CoordinateValue, IkInput, IkMethod, IkOutput, IkSettings,
    ImdWeightSettings, MarkerWeights, TaskSpec,
};

use talus_osim::setup::{CoordinateTaskValue, IkSetup, IkTaskSet};

use crate::plan::{FilePlan, Outputs};
use crate::report::{Global, Summary, print_tool_warnings};
use crate::setup::{SetupFile, path_in, required_model, required_path};
use crate::warnings::load_model;

/// IK method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// Per-frame weighted least squares (OpenSim's IK).
    #[default]
    Frame,
    /// Kalman smoother over the whole trial.
    Kalman,
}

/// Where marker weights come from.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Weights {
    /// The setup's IKMarkerTask weights (1 for every marker without a setup).
    #[default]
    Setup,
    /// Inter-marker-distance weights (thesis 3.4.1) on the foot segments (or the bodies
    /// `--weight-bodies` names; see `talus_tools::ik::weights`); other markers keep the
    /// setup's weights.
    Auto,
    /// A file: an IKTaskSet XML, or lines `marker weight`.
    File(PathBuf),
}

impl std::str::FromStr for Weights {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        Ok(match s {
            "setup" => Weights::Setup,
            "auto" => Weights::Auto,
            f => Weights::File(PathBuf::from(f)),
        })
    }
}

/// Flags of `talus ik`.
#[derive(Debug, Clone, Default)]
pub struct IkFlags {
    /// `--setup`: an InverseKinematicsTool setup.
    pub setup: Option<PathBuf>,
    /// `--model`.
    pub model: Option<PathBuf>,
    /// `--markers`: the .trc.
    pub markers: Option<PathBuf>,
    /// `--coordinates`: coordinate data for from_file tasks.
    pub coordinates: Option<PathBuf>,
    /// `--time-range`.
    pub time_range: Option<(f64, f64)>,
    /// `--method`.
    pub method: Method,
    /// `--weights`.
    pub weights: Weights,
    /// `--marker-noise` (m), Kalman.
    pub marker_noise: Option<f64>,
    /// `--jerk-noise` (rad^2/s^5), Kalman.
    pub jerk_noise: Option<f64>,
    /// `--out`: the output .mot; the other outputs go beside it.
    pub out: Option<PathBuf>,
    /// `--keep-outliers`: per-frame IK uses every present marker (OpenSim's IK), without the
    /// robust rejection of a marker far beyond its usual residual.
    pub keep_outliers: bool,
    /// `--weight-bodies`: the bodies `--weights auto` weights (default: the foot segments).
    pub weight_bodies: Option<Vec<String>>,
}

/// Everything a run needs, after merging setup and flags.
#[derive(Debug, Clone)]
pub struct IkJob {
    /// The setup files read (the setup, an IKTaskSet file it names), with their roles.
    pub setup_files: Vec<(String, PathBuf)>,
    /// Model file.
    pub model: PathBuf,
    /// Marker file.
    pub markers: PathBuf,
    /// Coordinate file (from_file tasks).
    pub coordinates: Option<PathBuf>,
    /// Tasks by name; `from_file` tasks are resolved when the trial is known.
    pub tasks: TaskSpec,
    /// Names of from_file coordinate tasks.
    pub from_file: Vec<String>,
    /// Time range (s).
    pub time_range: (f64, f64),
    /// Method.
    pub method: Method,
    /// Weights.
    pub weights: Weights,
    /// Kalman settings overrides.
    pub marker_noise: Option<f64>,
    /// See `marker_noise`.
    pub jerk_noise: Option<f64>,
    /// Output .mot.
    pub out_motion: PathBuf,
    /// Output marker errors .sto.
    pub out_errors: PathBuf,
    /// Output per-frame diagnostics (tab-separated text).
    pub out_diagnostics: PathBuf,
    /// Output of the Kalman states (q, qd, qdd, std) .sto.
    pub out_states: PathBuf,
    /// Output of the IMD weights table (`--weights auto`).
    pub out_weights: PathBuf,
    /// Per-frame IK without outlier rejection.
    pub keep_outliers: bool,
    /// The bodies IMD weights are computed on (`None`: the foot segments).
    pub weight_bodies: Option<Vec<String>>,
}

/// The tasks of an IKTaskSet with `apply` true, as talus-tools takes them, and the names of
/// the `from_file` coordinate tasks (their targets are read when the trial is known).
pub fn task_spec(set: &IkTaskSet) -> (TaskSpec, Vec<String>) {
    let markers = set
        .markers
        .iter()
        .filter(|m| m.apply)
        .map(|m| (m.name.clone(), m.weight))
        .collect();
    let coordinates = set
        .coordinates
        .iter()
        .filter(|c| c.apply)
        .map(|c| CoordinateTaskSpec {
            name: c.name.clone(),
            weight: c.weight,
            value: coordinate_value(c.value),
        })
        .collect();
    let from_file = set
        .coordinates
        .iter()
        .filter(|c| c.apply && c.value == CoordinateTaskValue::FromFile)
        .map(|c| c.name.clone())
        .collect();
    (
        TaskSpec {
            markers: Some(markers),
            coordinates,
        },
        from_file,
    )
}

/// The target of a coordinate task as talus-tools takes it (`from_file` targets are read from
/// the coordinate table given to the tool).
pub fn coordinate_value(v: CoordinateTaskValue) -> CoordinateValue {
    match v {
        CoordinateTaskValue::DefaultValue => CoordinateValue::DefaultValue,
        CoordinateTaskValue::ManualValue(x) => CoordinateValue::Manual(x),
        CoordinateTaskValue::FromFile => CoordinateValue::FromFile,
    }
}

/// Marker weights from a file: an IKTaskSet XML (or an InverseKinematicsTool setup holding
/// one), or text lines `name weight` (`#` comments).
///
/// # Errors
/// An unreadable file, a malformed XML task set, or a line that is not `marker weight` with a
/// finite weight >= 0 (file and line named).
pub fn read_weight_file(path: &Path) -> Result<Vec<(String, f64)>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read weights {}", path.display()))?;
    if text.trim_start().starts_with('<') {
        let set = match IkTaskSet::from_str(&text, path) {
            Ok(set) => set,
            Err(not_a_set) => IkSetup::from_str(&text, path)
                .ok()
                .and_then(|s| s.tasks)
                .ok_or(not_a_set)?,
        };
        return Ok(task_spec(&set).0.markers.unwrap_or_default());
    }
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let l = line.split('#').next().unwrap_or("").trim();
        if l.is_empty() {
            continue;
        }
        let mut it = l.split_whitespace();
        let (Some(name), Some(w), None) = (it.next(), it.next(), it.next()) else {
            bail!(
                "{}:{}: expected 'marker weight', found '{l}'",
                path.display(),
                i + 1
            );
        };
        let w: f64 = w.parse().map_err(|_| {
            anyhow!(
                "{}:{}: weight of '{name}': '{w}' is not a number",
                path.display(),
                i + 1
            )
        })?;
        if !(w.is_finite() && w >= 0.0) {
            bail!(
                "{}:{}: weight of '{name}' must be a finite number >= 0",
                path.display(),
                i + 1
            );
        }
        out.push((name.to_string(), w));
    }
    Ok(out)
}

fn sibling(path: &Path, suffix: &str) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "ik".into());
    path.with_file_name(format!("{stem}{suffix}"))
}

/// Reads the setup the flags name (if any) and resolves the job ([`resolve`]).
///
/// # Errors
/// An unreadable or malformed setup, or what [`resolve`] reports.
pub fn job_from(flags: &IkFlags) -> Result<IkJob> {
    let setup = flags
        .setup
        .as_deref()
        .map(|p| SetupFile::read(p, |p| IkSetup::read(p)))
        .transpose()?;
    resolve(flags, setup.as_ref())
}

/// The outputs of a run: motion, marker errors, diagnostics, Kalman states, IMD weights.
struct OutputPaths {
    motion: PathBuf,
    errors: PathBuf,
    diagnostics: PathBuf,
    states: PathBuf,
    weights: PathBuf,
}

/// The outputs beside `motion`: `<stem>_marker_errors.sto`, `_diagnostics.tsv`, `_states.sto`,
/// `_marker_weights.tsv`.
fn beside(motion: PathBuf) -> OutputPaths {
    OutputPaths {
        errors: sibling(&motion, "_marker_errors.sto"),
        diagnostics: sibling(&motion, "_diagnostics.tsv"),
        states: sibling(&motion, "_states.sto"),
        weights: sibling(&motion, "_marker_weights.tsv"),
        motion,
    }
}

/// The outputs a setup names: `output_motion_file` (or `<results_directory>/<name>_ik.mot`)
/// and `<results_directory>/<name>_ik_marker_errors.sto`, `_ik_diagnostics.tsv`,
/// `_ik_states.sto`, `_ik_marker_weights.tsv` (`<name>` is the tool's name, `ik` without one).
fn setup_outputs(s: &SetupFile<IkSetup>) -> OutputPaths {
    let dir = s.results_dir(&s.doc.results_directory);
    let name = if s.doc.name.is_empty() {
        "ik"
    } else {
        &s.doc.name
    };
    let motion = s
        .path_of(&s.doc.output_motion_file)
        .unwrap_or_else(|| dir.join(format!("{name}_ik.mot")));
    OutputPaths {
        motion,
        errors: dir.join(format!("{name}_ik_marker_errors.sto")),
        diagnostics: dir.join(format!("{name}_ik_diagnostics.tsv")),
        states: dir.join(format!("{name}_ik_states.sto")),
        weights: dir.join(format!("{name}_ik_marker_weights.tsv")),
    }
}

/// Resolves every input, output and setting once: flags over the setup over the defaults
/// (every model marker found in the trial at weight 1, the whole trial), setup paths relative
/// to the setup's folder. Outputs: with `--out`, beside it; else where the setup names them
/// (`output_motion_file` or `<results_directory>/<name>_ik.mot`, then
/// `<results_directory>/<name>_ik_marker_errors.sto`, `_ik_diagnostics.tsv`, `_ik_states.sto`,
/// `_ik_marker_weights.tsv`); else beside the marker file (`<trial>_ik.mot`, ...).
///
/// Read: `model_file`, `marker_file`, `coordinate_file`, `time_range`, `results_directory`,
/// `output_motion_file`, the `IKTaskSet` (inline or by file). Ignored: `accuracy`,
/// `constraint_weight` (talus converges each frame itself), `report_errors` (marker errors are
/// always written), `report_marker_locations`.
///
/// # Errors
/// No model or no marker file, a setup without an `IKTaskSet`, `from_file` coordinate
/// tasks without a coordinate file, or `--weight-bodies` without `--weights auto` (a usage
/// error).
pub fn resolve(flags: &IkFlags, setup: Option<&SetupFile<IkSetup>>) -> Result<IkJob> {
    if flags.weight_bodies.is_some() && flags.weights != Weights::Auto {
        return Err(crate::plan::usage(
            "--weight-bodies chooses the bodies of --weights auto; give --weights auto with it",
        ));
    }
    let model = required_model(&flags.model, setup, |d| &d.model_file)?;
    let markers = required_path(
        &flags.markers,
        setup,
        |d| &d.marker_file,
        "markers",
        "marker_file",
        "--markers TRIAL.trc",
    )?;
    let coordinates = flags
        .coordinates
        .clone()
        .or_else(|| path_in(setup, |d| &d.coordinate_file));
    let mut setup_files = Vec::new();
    let (tasks, from_file) = match setup {
        None => (TaskSpec::default(), Vec::new()),
        Some(s) => {
            setup_files.push(("setup".to_string(), s.path.clone()));
            let Some(set) = &s.doc.tasks else {
                bail!("{}: no <IKTaskSet> element", s.path.display());
            };
            if let Some(f) = &set.file {
                setup_files.push(("IK task set".to_string(), f.clone()));
            }
            task_spec(set)
        }
    };
    if !from_file.is_empty() && coordinates.is_none() {
        bail!(
            "coordinate task(s) {} use value_type from_file, but no coordinate_file is given (setup or --coordinates)",
            from_file.join(", ")
        );
    }
    let time_range = flags
        .time_range
        .or_else(|| setup.and_then(|s| s.doc.time_range.as_ref().map(|t| t.value)))
        .unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
    let outputs = match (&flags.out, setup) {
        (Some(o), _) => beside(o.clone()),
        (None, Some(s)) => setup_outputs(s),
        (None, None) => beside(sibling(&markers, "_ik.mot")),
    };
    Ok(IkJob {
        setup_files,
        model,
        markers,
        coordinates,
        tasks,
        from_file,
        time_range,
        method: flags.method,
        weights: flags.weights.clone(),
        marker_noise: flags.marker_noise,
        jerk_noise: flags.jerk_noise,
        out_motion: outputs.motion,
        out_errors: outputs.errors,
        out_diagnostics: outputs.diagnostics,
        out_states: outputs.states,
        out_weights: outputs.weights,
        keep_outliers: flags.keep_outliers,
        weight_bodies: flags.weight_bodies.clone(),
    })
}

/// What a run computed.
#[derive(Debug, Clone)]
pub struct IkResult {
    /// Coordinates (with qd, qdd and SDs for method kalman) and diagnostics.
    pub ik: IkOutput,
    /// Marker weights used `(name, weight)`.
    pub weights: Vec<(String, f64)>,
}

/// The inputs of a job, read from its files.
struct IkInputs {
    model: talus_model::Model,
    markers: talus_trial::Markers,
    /// The job's tasks, with the marker weights of a `--weights FILE`.
    spec: TaskSpec,
    /// The coordinate table for `from_file` tasks (when there are any).
    coordinates: Option<talus_io::Table>,
}

/// Reads the model (printing its load warnings), the trial, the weights file and the
/// coordinates of `from_file` tasks.
fn read_inputs(job: &IkJob) -> Result<IkInputs> {
    let lm = load_model(&job.model)
        .with_context(|| format!("cannot load model {}", job.model.display()))?;
    let trc = talus_io::read_trc(&job.markers)
        .with_context(|| format!("cannot read markers {}", job.markers.display()))?;
    let markers = trc
        .to_markers(&job.markers.display().to_string())
        .with_context(|| format!("cannot read markers {}", job.markers.display()))?;
    let mut spec = job.tasks.clone();
    if let Weights::File(f) = &job.weights {
        spec.markers = Some(read_weight_file(f)?);
    }
    let coordinates = match (&job.coordinates, job.from_file.is_empty()) {
        (Some(cpath), false) => Some(
            talus_io::read_sto(cpath)
                .with_context(|| format!("cannot read coordinates {}", cpath.display()))?,
        ),
        (None, false) => bail!(
            "coordinate task(s) {} use value_type from_file, but the job names no coordinate file",
            job.from_file.join(", ")
        ),
        (_, true) => None,
    };
    Ok(IkInputs {
        model: lm.model,
        markers,
        spec,
        coordinates,
    })
}

/// Runs a job (nothing written). `show_progress` draws a progress bar on a terminal.
///
/// # Errors
/// Unreadable inputs, or the tool's error naming the input.
pub fn compute(job: &IkJob, show_progress: bool) -> Result<IkResult> {
    let inputs = read_inputs(job)?;
    let bar = (show_progress && std::io::IsTerminal::is_terminal(&std::io::stderr())).then(|| {
        let pb = indicatif::ProgressBar::new(0);
        pb.set_style(
            indicatif::ProgressStyle::with_template("inverse kinematics {bar:40} {pos}/{len}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        pb
    });
    let mut report = |done: usize, total: usize| {
        if let Some(pb) = &bar {
            pb.set_length(total as u64);
            pb.set_position(done as u64);
        }
    };
    let res = run_tool(job, inputs, &mut report)?;
    if let Some(pb) = bar {
        pb.finish_and_clear();
    }
    Ok(res)
}

/// The job's tool settings: method, tasks, weights, time range and the smoother's noise.
fn settings(job: &IkJob, spec: TaskSpec) -> IkSettings {
    let mut settings = IkSettings {
        method: match job.method {
            Method::Frame => IkMethod::Frame,
            Method::Kalman => IkMethod::Kalman,
        },
        tasks: spec,
        weights: if job.weights == Weights::Auto {
            MarkerWeights::Imd(ImdWeightSettings {
                bodies: job.weight_bodies.clone(),
                ..ImdWeightSettings::default()
            })
        } else {
            MarkerWeights::Tasks
        },
        time_range: job.time_range,
        ..IkSettings::default()
    };
    if job.keep_outliers {
        settings.frame.outliers = talus_tools::ik::OutlierRule::off();
    }
    if let Some(v) = job.marker_noise {
        settings.kalman.marker_noise = Some(v);
    }
    if let Some(v) = job.jerk_noise {
        settings.kalman.jerk_noise_rotational = Some(v);
        settings.kalman.jerk_noise_translational = Some(v * 1e-2);
    }
    settings
}

/// The tool: per-frame IK or the Kalman smoother, with the job's weights.
fn run_tool(
    job: &IkJob,
    inputs: IkInputs,
    report: &mut dyn FnMut(usize, usize),
) -> Result<IkResult> {
    let settings = settings(job, inputs.spec);
    let input = IkInput {
        markers: &inputs.markers,
        coordinates: inputs.coordinates.as_ref(),
    };
    let ik = talus_tools::ik::run_with_progress(&inputs.model, &input, &settings, report)
        .with_context(|| {
            format!(
                "tasks for {}{} on {}",
                job.markers.display(),
                job.coordinates.as_ref().map_or(String::new(), |c| format!(
                    " with the coordinates {}",
                    c.display()
                )),
                job.model.display()
            )
        })?;
    let weights = ik
        .marker_names
        .iter()
        .cloned()
        .zip(ik.marker_weights.iter().copied())
        .collect();
    Ok(IkResult { ik, weights })
}

/// The files a job reads and writes: the setup files, model, markers, the coordinates of
/// `from_file` tasks and a weights file; the motion, marker errors, diagnostics, (Kalman)
/// the states and (`--weights auto`) the IMD weights.
pub fn files(job: &IkJob) -> FilePlan {
    let mut p = FilePlan::new();
    for (role, f) in &job.setup_files {
        p.input(role, f);
    }
    p.input("model", &job.model).input("markers", &job.markers);
    if let (Some(c), false) = (&job.coordinates, job.from_file.is_empty()) {
        p.input("coordinates", c);
    }
    if let Weights::File(f) = &job.weights {
        p.input("weights", f);
    }
    p.output("motion", &job.out_motion)
        .output("marker errors", &job.out_errors)
        .output("diagnostics", &job.out_diagnostics);
    if job.method == Method::Kalman {
        p.output("states", &job.out_states);
    }
    if job.weights == Weights::Auto {
        p.output("marker weights", &job.out_weights);
    }
    p
}

/// Writes the outputs of a run, all or none, and returns their paths. `plan` is the job's
/// checked [`files`].
///
/// # Errors
/// A non-finite value in a result, or a file that cannot be written (then none is).
pub fn write(job: &IkJob, res: &IkResult, plan: &FilePlan) -> Result<Vec<PathBuf>> {
    let mut out = Outputs::new(plan)?;
    out.sto(&job.out_motion, &res.ik.motion_table(), false)?;
    // A marker missing at a frame has no error there: NaN, as OpenSim writes it.
    out.sto(&job.out_errors, &res.ik.marker_error_table(), true)?;
    out.commented_text(&job.out_diagnostics, &res.ik.diagnostics_text())?;
    if job.method == Method::Kalman {
        let states = res
            .ik
            .states_table()
            .ok_or_else(|| anyhow!("internal error: the Kalman smoother gave no states"))?;
        out.sto(&job.out_states, &states, false)?;
    }
    if job.weights == Weights::Auto {
        let text = format!(
            "# IMD marker weights (thesis 3.4.1, fig. 3.12): pair IMD = {}; markers of other bodies keep their weights\n{}",
            imd_measure(),
            talus_tools::ik::weights_text(&res.ik.imd)
        );
        out.commented_text(&job.out_weights, &text)?;
    }
    out.commit()
}

/// How `--weights auto` measures a pair's IMD, for the table and the summary.
fn imd_measure() -> String {
    let p = ImdWeightSettings::default().spread_percentile;
    format!("{}th minus {}th percentile of the distance", 100.0 - p, p)
}

/// The summary lines of IMD weights: per body its markers and the range of their weights
/// and IMDs; also as the figure `imd_weights`.
fn summarise_weights(sum: &mut Summary, job: &IkJob, imd: &[talus_tools::ik::MarkerImd]) {
    let mut bodies: Vec<&str> = Vec::new();
    for m in imd {
        if !bodies.contains(&m.body_name.as_str()) {
            bodies.push(&m.body_name);
        }
    }
    sum.line(format!(
        "IMD marker weights on {} bod{} ({}; {}):",
        bodies.len(),
        if bodies.len() == 1 { "y" } else { "ies" },
        imd_measure(),
        job.out_weights.display()
    ));
    let mut figures = Vec::new();
    for b in bodies {
        let ms: Vec<_> = imd.iter().filter(|m| m.body_name == b).collect();
        let range = |f: &dyn Fn(&talus_tools::ik::MarkerImd) -> f64| {
            ms.iter()
                .map(|m| f(m))
                .filter(|v| v.is_finite())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(v), hi.max(v))
                })
        };
        let (wlo, whi) = range(&|m| m.weight);
        let (ilo, ihi) = range(&|m| m.imd);
        let kept = ms.iter().filter(|m| m.case.is_none()).count();
        sum.line(format!(
            "  {b}: {} markers, weights {wlo:.3} to {whi:.3}, IMD {:.1} to {:.1} mm{}",
            ms.len(),
            ilo * 1e3,
            ihi * 1e3,
            if kept > 0 {
                format!(" ({kept} without a partner, weight kept)")
            } else {
                String::new()
            }
        ));
        figures.push(serde_json::json!({
            "body": b,
            "markers": ms.len(),
            "weight_min": wlo,
            "weight_max": whi,
            "imd_min_m": ilo,
            "imd_max_m": ihi,
        }));
    }
    sum.figure("imd_weights", figures);
}

/// The command: resolves the job, checks its files ([`files`]), and unless `--dry-run`
/// computes and writes; returns the summary for the caller to print.
///
/// # Errors
/// A usage error (exit 2) for a refused plan; otherwise the error of reading, computing or
/// writing (nothing written).
pub fn run(flags: &IkFlags, g: Global) -> Result<Summary> {
    let job = job_from(flags)?;
    let mut sum = Summary::new("ik");
    sum.files = files(&job);
    sum.files.check(g.force)?;
    if g.dry_run {
        return Ok(sum);
    }
    sum.step("compute");
    let start = Instant::now();
    let res = compute(&job, !g.quiet)?;
    let secs = start.elapsed().as_secs_f64();
    sum.model_warnings(&crate::warnings::take_model_warnings());
    print_tool_warnings(&res.ik.diagnostics, g);
    sum.tool_warnings(&res.ik.diagnostics);
    sum.step("write");
    sum.written = write(&job, &res, &sum.files)?;
    sum.end_step();
    let n = res.ik.nframes();
    let worst = res
        .ik
        .per_frame
        .iter()
        .filter(|d| d.worst.is_some())
        .max_by(|a, b| a.max.total_cmp(&b.max));
    let rms_mean = res.ik.per_frame.iter().map(|d| d.rms).sum::<f64>() / n.max(1) as f64;
    let method = match job.method {
        Method::Frame => "per frame",
        Method::Kalman => "Kalman smoother",
    };
    sum.figure("method", method);
    sum.figure("frames", n);
    sum.figure("seconds", secs);
    sum.figure("marker_rms_mean_m", rms_mean);
    if let Some((d, w)) = worst.and_then(|d| d.worst.map(|w| (d, w))) {
        sum.figure("marker_error_max_m", d.max);
        sum.figure("marker_error_max_marker", res.ik.marker_names[w].clone());
        sum.figure("marker_error_max_time_s", d.time);
    }
    sum.line(format!(
        "inverse kinematics ({method}): {n} frames in {:.1} ms; marker error RMS {:.1} mm (mean over frames){}",
        secs * 1e3,
        rms_mean * 1e3,
        worst
            .and_then(|d| d.worst.map(|w| (d, w)))
            .map(|(d, w)| format!(
                ", max {:.1} mm ({} at t = {} s)",
                d.max * 1e3,
                res.ik.marker_names[w],
                d.time
            ))
            .unwrap_or_default()
    ));
    if job.weights == Weights::Auto {
        summarise_weights(&mut sum, &job, &res.ik.imd);
    }
    if let Some(noise) = &res.ik.noise {
        summarise_noise(&mut sum, noise);
    }
    Ok(sum)
}

/// The smoother's noise in the summary: the marker noise, the noisiest markers and the range
/// of the jerk densities (every value is in the diagnostics file).
fn summarise_noise(sum: &mut Summary, n: &talus_tools::ik::NoiseReport) {
    let how = if n.marker_noise_estimated {
        "estimated from the trial"
    } else {
        "given"
    };
    sum.figure("marker_noise_m", n.marker_noise);
    let noisy: Vec<String> = n
        .markers
        .iter()
        .filter(|(_, v)| *v > 1.5 * n.marker_noise)
        .map(|(m, v)| format!("{m} {:.1} mm", v * 1e3))
        .collect();
    sum.line(format!(
        "smoother noise: markers {:.2} mm ({how}){}",
        n.marker_noise * 1e3,
        if noisy.is_empty() {
            String::new()
        } else {
            format!("; noisier markers: {}", noisy.join(", "))
        }
    ));
    for unit in ["rad^2/s^5", "m^2/s^5"] {
        let v: Vec<f64> = n
            .coordinates
            .iter()
            .filter(|c| c.unit == unit)
            .map(|c| c.jerk_density)
            .collect();
        if v.is_empty() {
            continue;
        }
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let estimated = n
            .coordinates
            .iter()
            .filter(|c| c.unit == unit && c.source == talus_tools::ik::NoiseSource::Estimated)
            .count();
        sum.line(format!(
            "smoother jerk density of {} coordinates: {lo:.3e} to {hi:.3e} {unit} ({estimated} estimated; each in the diagnostics file)",
            v.len()
        ));
    }
}
