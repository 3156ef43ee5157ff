//! `talus scale`: OpenSim's ScaleTool from its setup file.
//!
//! Reads the setup as OpenSim does (`GenericModelMaker`, `ModelScaler`, `MarkerPlacer`; every
//! path relative to the setup's folder), runs [`talus_tools::scale::run`] and writes
//! the outputs the setup names: the scaled model (`ModelScaler/output_model_file`), the applied
//! scale set (`output_scale_file`), the placed model (`MarkerPlacer/output_model_file`), the
//! static pose (`output_motion_file`) and, beside it, the marker errors of the static pose.
//! Everything is computed before anything is written, and each file is written atomically.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, anyhow, bail};
use talus_io::{Table, read_trc};
use talus_model::{Marker, Model, Vec3};
use talus_tools::scale::{
    BodyScale, ManualScale, MarkerPair, Measurement, PlacerCoordinateTask, PlacerSettings,
    PoseSolver, ScaleFactors, ScaleInput, ScaleOutput, ScaleSettings, ScalerSettings, ScalingStep,
    kul_foot_measurement,
};
use talus_trial::Markers;

use talus_osim::setup::{
    Located, MarkerPlacerSetup, MarkerSetFile, ModelScalerSetup, ScaleSetup, ScaleStep,
};

use crate::ik_cmd::coordinate_value;
use crate::plan::{FilePlan, Outputs};
use crate::report::{Global, Summary, print_tool_warnings};
use crate::setup::{SetupFile, resolve as resolve_path};
use crate::warnings::load_model;

/// Flags of `talus scale`.
#[derive(Debug, Clone, Default)]
pub struct ScaleFlags {
    /// `--setup`: an OpenSim ScaleTool setup.
    pub setup: PathBuf,
    /// `--out-model`: where the final model goes (then nothing is written beside the inputs).
    pub out_model: Option<PathBuf>,
    /// `--out-dir`: folder for every output (file names as the setup gives them).
    pub out_dir: Option<PathBuf>,
    /// `--uniform-foot`: the thesis' foot option on a KU Leuven multi-segment foot.
    pub uniform_foot: bool,
    /// `--converged`: solve the static pose to the IK minimum instead of stopping where
    /// OpenSim's optimizer stops ([`PoseSolver`]).
    pub converged: bool,
}

/// A ScaleTool setup read into talus settings, with its file paths resolved.
#[derive(Debug, Clone)]
pub struct ScaleJob {
    /// The setup files read (the setup, an IKTaskSet file its MarkerPlacer names).
    pub setup_files: Vec<(String, PathBuf)>,
    /// The tool's name (the scaled model's name).
    pub name: String,
    /// Generic model.
    pub model_file: PathBuf,
    /// Marker set put on the model before scaling.
    pub marker_set_file: Option<PathBuf>,
    /// Static trial for the measurements.
    pub scaler_marker_file: Option<PathBuf>,
    /// Static trial for marker placement.
    pub placer_marker_file: Option<PathBuf>,
    /// The settings.
    pub settings: ScaleSettings,
    /// ModelScaler output model.
    pub out_scaled_model: Option<PathBuf>,
    /// ModelScaler output scale set.
    pub out_scale_set: Option<PathBuf>,
    /// MarkerPlacer output model.
    pub out_placed_model: Option<PathBuf>,
    /// MarkerPlacer output motion.
    pub out_motion: Option<PathBuf>,
    /// Marker errors of the static pose.
    pub out_marker_errors: Option<PathBuf>,
}

/// Reads the setup the flags name and resolves the job ([`resolve`]).
///
/// # Errors
/// An unreadable or malformed setup, or what [`resolve`] reports.
pub fn job_from(flags: &ScaleFlags) -> Result<ScaleJob> {
    let setup = SetupFile::read(&flags.setup, |p| ScaleSetup::read(p))?;
    resolve(flags, &setup)
}

/// The job a setup describes by itself (outputs where it names them, OpenSim's pose solver):
/// [`job_from`] without output flags.
///
/// # Errors
/// As [`job_from`].
pub fn read_setup(path: &Path) -> Result<ScaleJob> {
    job_from(&ScaleFlags {
        setup: path.to_path_buf(),
        ..ScaleFlags::default()
    })
}

/// Resolves every input, output and setting once: the setup's paths relative to its folder,
/// OpenSim's defaults for what it leaves out, then the flags (`--out-model`, `--out-dir`,
/// `--converged`). The `ModelScaler` and `MarkerPlacer` count only when applied.
///
/// Read: `mass`, `GenericModelMaker` (`model_file`, `marker_set_file`), `ModelScaler`
/// (`apply`, `scaling_order`, `MeasurementSet`, `ScaleSet`, `marker_file`, `time_range`,
/// `preserve_mass_distribution`, `output_model_file`, `output_scale_file`), `MarkerPlacer`
/// (`apply`, `IKTaskSet`, `marker_file`, `time_range`, `max_marker_movement`,
/// `move_model_markers`, `output_model_file`, `output_motion_file`). Ignored: `height`, `age`, `notes`,
/// `output_marker_file`. A `MarkerPlacer` `coordinate_file` is an error.
///
/// # Errors
/// An applied MarkerPlacer with a `coordinate_file` (file and line named).
pub fn resolve(flags: &ScaleFlags, setup: &SetupFile<ScaleSetup>) -> Result<ScaleJob> {
    let doc = &setup.doc;
    let gmm = &doc.generic_model_maker;
    let applied = |apply: &Option<Located<bool>>| apply.as_ref().is_none_or(|a| a.value);
    let scaler = doc.model_scaler.as_ref().filter(|ms| applied(&ms.apply));
    let placer = doc.marker_placer.as_ref().filter(|mp| applied(&mp.apply));
    if let Some(cf) = placer.and_then(|mp| mp.coordinate_file.as_ref()) {
        bail!(
            "{}:{}: MarkerPlacer <coordinate_file> {} is not supported by talus scale",
            setup.path.display(),
            cf.line,
            resolve_path(&setup.path, &cf.value).display()
        );
    }
    let out_motion = placer.and_then(|mp| setup.path_of(&mp.output_motion_file));
    let mut setup_files = vec![("setup".to_string(), setup.path.clone())];
    if let Some(f) = placer
        .and_then(|mp| mp.tasks.as_ref())
        .and_then(|t| t.file.clone())
    {
        setup_files.push(("IK task set".to_string(), f));
    }
    let mut job = ScaleJob {
        setup_files,
        name: doc.name.clone(),
        model_file: resolve_path(&setup.path, &gmm.model_file.value),
        marker_set_file: setup.path_of(&gmm.marker_set_file),
        scaler_marker_file: scaler.and_then(|ms| setup.path_of(&ms.marker_file)),
        placer_marker_file: placer.and_then(|mp| setup.path_of(&mp.marker_file)),
        settings: ScaleSettings {
            subject_mass: doc.mass.as_ref().map_or(-1.0, |m| m.value),
            // Named after the setup's tool when the job runs (see `run_tool`).
            model_name: None,
            scaler: scaler.map(scaler_settings),
            placer: placer.map(placer_settings),
        },
        out_scaled_model: scaler.and_then(|ms| setup.path_of(&ms.output_model_file)),
        out_scale_set: scaler.and_then(|ms| setup.path_of(&ms.output_scale_file)),
        out_placed_model: placer.and_then(|mp| setup.path_of(&mp.output_model_file)),
        out_marker_errors: out_motion
            .as_ref()
            .map(|m| sibling(m, "_marker_errors.sto")),
        out_motion,
    };
    redirect(&mut job, flags);
    if flags.converged
        && let Some(p) = job.settings.placer.as_mut()
    {
        p.pose_solver = PoseSolver::Converged;
    }
    Ok(job)
}

/// `time_range` with OpenSim's ScaleTool default `-1 -1` (the whole trial).
fn time_range(v: &Option<Located<(f64, f64)>>) -> (f64, f64) {
    v.as_ref().map_or((-1.0, -1.0), |t| t.value)
}

/// The ModelScaler as talus-tools takes it.
fn scaler_settings(ms: &ModelScalerSetup) -> ScalerSettings {
    ScalerSettings {
        scaling_order: ms
            .scaling_order
            .value
            .iter()
            .map(|s| match s {
                ScaleStep::Measurements => ScalingStep::Measurements,
                ScaleStep::ManualScale => ScalingStep::ManualScale,
            })
            .collect(),
        measurements: ms
            .measurements
            .iter()
            .map(|m| Measurement {
                name: m.name.clone(),
                apply: m.apply,
                pairs: m
                    .marker_pairs
                    .iter()
                    .map(|p| MarkerPair {
                        first: p.markers[0].clone(),
                        second: p.markers[1].clone(),
                    })
                    .collect(),
                bodies: m
                    .body_scales
                    .iter()
                    .map(|b| BodyScale {
                        body: b.body.clone(),
                        axes: b.axes,
                    })
                    .collect(),
                line: m.line,
            })
            .collect(),
        manual_scales: ms
            .scales
            .iter()
            .map(|s| ManualScale {
                segment: s.segment.clone(),
                factors: s.scales,
                apply: s.apply,
            })
            .collect(),
        time_range: time_range(&ms.time_range),
        preserve_mass_distribution: ms
            .preserve_mass_distribution
            .as_ref()
            .is_some_and(|p| p.value),
    }
}

/// The MarkerPlacer as talus-tools takes it (tasks with `apply` true).
fn placer_settings(mp: &MarkerPlacerSetup) -> PlacerSettings {
    let tasks = mp.tasks.clone().unwrap_or_default();
    PlacerSettings {
        marker_tasks: tasks
            .markers
            .iter()
            .filter(|t| t.apply)
            .map(|t| (t.name.clone(), t.weight))
            .collect(),
        coordinate_tasks: tasks
            .coordinates
            .iter()
            .filter(|t| t.apply)
            .map(|t| PlacerCoordinateTask {
                name: t.name.clone(),
                weight: t.weight,
                value: coordinate_value(t.value),
            })
            .collect(),
        time_range: time_range(&mp.time_range),
        max_marker_movement: mp.max_marker_movement.as_ref().map_or(-1.0, |m| m.value),
        move_markers: mp.move_model_markers.as_ref().is_none_or(|m| m.value),
        pose_solver: PoseSolver::OpenSim,
    }
}

/// `dir/stem + suffix` for a file `dir/stem.ext`.
fn sibling(p: &Path, suffix: &str) -> PathBuf {
    let stem = p
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    p.with_file_name(format!("{stem}{suffix}"))
}

/// Reads an OpenSim marker set file (`<MarkerSet>`; 3.x `<body>` or 4.x
/// `<socket_parent_frame>` naming a body).
///
/// # Errors
/// Unreadable file, invalid XML, a marker without a body or with a malformed location.
pub fn read_marker_set(path: &Path) -> Result<Vec<(String, String, Vec3, bool)>> {
    let set = MarkerSetFile::read(path)
        .with_context(|| format!("cannot read marker set {}", path.display()))?;
    Ok(set
        .markers
        .into_iter()
        .map(|m| {
            let [x, y, z] = m.location;
            (m.name, m.body, Vec3::new(x, y, z), m.fixed)
        })
        .collect())
}

/// OpenSim's `Model::updateMarkerSet`: markers of the set replace model markers of the same
/// name (which are removed) and are appended after the remaining ones.
///
/// # Errors
/// A marker naming a body the model does not have.
pub fn update_marker_set(
    model: &Model,
    set: &[(String, String, Vec3, bool)],
    what: &Path,
) -> Result<Model> {
    let mut markers: Vec<Marker> = model
        .markers()
        .iter()
        .filter(|m| !set.iter().any(|(n, ..)| n == &m.name))
        .cloned()
        .collect();
    for (name, body, loc, fixed) in set {
        let b = model.find_body(body).ok_or_else(|| {
            anyhow!(
                "{}: marker '{name}': body '{body}' is not in the model",
                what.display()
            )
        })?;
        markers.push(Marker {
            name: name.clone(),
            body: b,
            location: *loc,
            fixed: *fixed,
        });
    }
    Ok(model.with_markers(markers))
}

/// The applied scale set as OpenSim writes it (`<ScaleSet>` with one `<Scale>` per body).
pub fn scale_set_xml(f: &ScaleFactors) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<OpenSimDocument Version=\"40600\">\n\t<ScaleSet name=\"ScaleSet\">\n\t\t<objects>\n",
    );
    for (n, v) in f.names.iter().zip(&f.factors) {
        s.push_str(&format!(
            "\t\t\t<Scale>\n\t\t\t\t<scales> {} {} {}</scales>\n\t\t\t\t<segment>{}</segment>\n\t\t\t\t<apply>true</apply>\n\t\t\t</Scale>\n",
            v[0], v[1], v[2], n
        ));
    }
    s.push_str("\t\t</objects>\n\t\t<groups />\n\t</ScaleSet>\n</OpenSimDocument>\n");
    s
}

/// The static pose as OpenSim's states storage: `/jointset/<joint>/<coordinate>/value` and
/// `/speed` per coordinate (rad or m, speeds 0), one row at the pose time. Muscle states are
/// not written.
pub fn static_pose_table(model: &Model, q: &[f64], time: f64) -> Table {
    let mut labels = Vec::new();
    let mut row = Vec::new();
    for (c, v) in model.coordinates().iter().zip(q) {
        let j = &model.joints()[c.joint.index()].name;
        labels.push(format!("/jointset/{j}/{}/value", c.name));
        labels.push(format!("/jointset/{j}/{}/speed", c.name));
        row.push(*v);
        row.push(0.0);
    }
    let mut t = Table::new(labels);
    t.meta.name = "static pose".into();
    t.meta.in_degrees = Some(false);
    let _ = t.push_row(time, &row);
    t
}

/// The marker errors of the static pose: one row, one column per IK marker (m), then
/// `total_squared_error`, `rms`, `max` (m^2, m, m).
pub fn marker_error_table(errors: &[(String, f64)], time: f64) -> Table {
    let mut labels: Vec<String> = errors.iter().map(|(n, _)| n.clone()).collect();
    labels.extend(["total_squared_error", "rms", "max"].map(String::from));
    let finite: Vec<f64> = errors
        .iter()
        .map(|e| e.1)
        .filter(|e| e.is_finite())
        .collect();
    let total: f64 = finite.iter().map(|e| e * e).sum();
    let rms = if finite.is_empty() {
        0.0
    } else {
        (total / finite.len() as f64).sqrt()
    };
    let max = finite.iter().copied().fold(0.0, f64::max);
    let mut row: Vec<f64> = errors.iter().map(|e| e.1).collect();
    row.extend([total, rms, max]);
    let mut t = Table::new(labels);
    t.meta.name = "static pose marker errors (m)".into();
    let _ = t.push_row(time, &row);
    t
}

/// The inputs of a job, read from its files.
struct ScaleInputs {
    /// The generic model with the marker set put on it.
    model: Model,
    /// The ModelScaler's static trial.
    scaler_trial: Option<Markers>,
    /// The MarkerPlacer's static trial when it is another file than the ModelScaler's.
    placer_trial: Option<Markers>,
}

impl ScaleInputs {
    /// The MarkerPlacer's trial.
    fn placer_trial(&self, job: &ScaleJob) -> Option<&Markers> {
        if job.placer_marker_file == job.scaler_marker_file {
            self.scaler_trial.as_ref()
        } else {
            self.placer_trial.as_ref()
        }
    }
}

/// Reads the generic model (printing its load warnings) with the marker set put on it, and the
/// static trials.
fn read_inputs(job: &ScaleJob) -> Result<ScaleInputs> {
    let read = |p: &Option<PathBuf>| -> Result<Option<Markers>> {
        p.as_ref()
            .map(|p| {
                read_trc(p)
                    .and_then(|t| t.to_markers(&p.display().to_string()))
                    .with_context(|| format!("marker_file {}", p.display()))
            })
            .transpose()
    };
    // The model, the marker set and the static trial are independent reads: the model on
    // this thread, the other two on a second one.
    let (loaded, others) = std::thread::scope(|scope| {
        let others = scope.spawn(|| {
            let set = job
                .marker_set_file
                .as_deref()
                .map(read_marker_set)
                .transpose();
            (set, read(&job.scaler_marker_file))
        });
        let model = load_model(&job.model_file)
            .with_context(|| format!("GenericModelMaker model_file {}", job.model_file.display()));
        let others = others.join().unwrap_or_else(|_| {
            (
                Err(anyhow!("the reader thread panicked")),
                Err(anyhow!("the reader thread panicked")),
            )
        });
        (model, others)
    });
    let loaded = loaded?;
    let (marker_set, scaler_trial) = others;
    let (marker_set, scaler_trial) = (marker_set?, scaler_trial?);
    let mut model = loaded.model;
    if let (Some(ms), Some(set)) = (&job.marker_set_file, &marker_set) {
        model = update_marker_set(&model, set, ms)?;
    }
    let placer_trial = if job.placer_marker_file == job.scaler_marker_file {
        None
    } else {
        read(&job.placer_marker_file)?
    };
    Ok(ScaleInputs {
        model,
        scaler_trial,
        placer_trial,
    })
}

/// Loads the inputs of a job and runs the scale tool (no file is written). Returns the output
/// and the tool's warnings (the model's load warnings are printed as it loads).
///
/// # Errors
/// Unreadable inputs or any [`talus_tools::scale::ScaleError`], prefixed with the setup path.
pub fn compute(
    job: &ScaleJob,
    setup: &Path,
    uniform_foot: bool,
) -> Result<(ScaleOutput, Vec<String>)> {
    let inputs = read_inputs(job)?;
    let mut settings = job.settings.clone();
    if uniform_foot {
        let sc = settings
            .scaler
            .as_mut()
            .ok_or_else(|| anyhow!("--uniform-foot needs an applied ModelScaler in the setup"))?;
        for side in ['r', 'l'] {
            let m = kul_foot_measurement(side);
            if m.bodies
                .iter()
                .all(|b| inputs.model.find_body(&b.body).is_some())
            {
                sc.measurements.push(m);
            }
        }
        if !sc.scaling_order.contains(&ScalingStep::Measurements) {
            sc.scaling_order.insert(0, ScalingStep::Measurements);
        }
    }
    let out = run_tool(&settings, &inputs, job, setup)?;
    let warnings = out.warning_lines();
    Ok((out, warnings))
}

/// The tool: scaling with the ModelScaler's trial (the scaled model named after the setup's
/// tool), then marker placement with the MarkerPlacer's trial.
fn run_tool(
    settings: &ScaleSettings,
    inputs: &ScaleInputs,
    job: &ScaleJob,
    setup: &Path,
) -> Result<ScaleOutput> {
    let mut settings = settings.clone();
    if !job.name.is_empty() {
        settings.model_name = Some(job.name.clone());
    }
    let input = ScaleInput {
        static_trial: inputs.scaler_trial.as_ref(),
        placer_trial: inputs.placer_trial(job),
    };
    talus_tools::scale::run(&inputs.model, &input, &settings)
        .map_err(|e| anyhow!("{}: {e}", setup.display()))
}

/// Where each output goes after `--out-model` / `--out-dir`.
fn redirect(job: &mut ScaleJob, flags: &ScaleFlags) {
    if flags.out_model.is_none() && flags.out_dir.is_none() {
        return;
    }
    let dir = flags
        .out_dir
        .clone()
        .or_else(|| {
            flags
                .out_model
                .as_ref()
                .and_then(|p| p.parent().map(Path::to_path_buf))
        })
        .unwrap_or_else(|| PathBuf::from("."));
    let into = |p: &mut Option<PathBuf>| {
        if let Some(x) = p.as_ref() {
            let name = x.file_name().map(|n| n.to_os_string()).unwrap_or_default();
            *p = Some(dir.join(name));
        }
    };
    into(&mut job.out_scaled_model);
    into(&mut job.out_scale_set);
    into(&mut job.out_placed_model);
    into(&mut job.out_motion);
    into(&mut job.out_marker_errors);
    if let Some(m) = &flags.out_model {
        if job.out_placed_model.is_some() || job.settings.placer.is_some() {
            job.out_placed_model = Some(m.clone());
        } else {
            job.out_scaled_model = Some(m.clone());
        }
    }
    if job.out_scale_set.is_none() && job.settings.scaler.is_some() {
        job.out_scale_set = Some(dir.join("scaleSet_applied.xml"));
    }
    if job.settings.placer.is_some() {
        if job.out_motion.is_none() {
            job.out_motion = Some(dir.join("static_pose.mot"));
        }
        if job.out_marker_errors.is_none() {
            job.out_marker_errors = job
                .out_motion
                .as_ref()
                .map(|m| sibling(m, "_marker_errors.sto"));
        }
    }
}

/// The files a job reads (setup files, generic model, marker set, static trials) and writes
/// (scaled model, scale set, placed model, static pose and its marker errors, as the job
/// names them).
pub fn files(job: &ScaleJob) -> FilePlan {
    let mut p = FilePlan::new();
    for (role, f) in &job.setup_files {
        p.input(role, f);
    }
    p.input("generic model", &job.model_file);
    if let Some(f) = &job.marker_set_file {
        p.input("marker set", f);
    }
    if let Some(f) = &job.scaler_marker_file {
        p.input("static trial", f);
    }
    if let Some(f) = job
        .placer_marker_file
        .as_ref()
        .filter(|f| Some(*f) != job.scaler_marker_file.as_ref())
    {
        p.input("placer trial", f);
    }
    let placer = job.settings.placer.is_some();
    for (role, f, on) in [
        ("scaled model", &job.out_scaled_model, true),
        ("scale set", &job.out_scale_set, true),
        ("placed model", &job.out_placed_model, placer),
        ("static pose", &job.out_motion, placer),
        ("marker errors", &job.out_marker_errors, placer),
    ] {
        if let (Some(f), true) = (f, on) {
            p.output(role, f);
        }
    }
    p
}

/// Runs `talus scale`: returns the summary for the caller to print.
///
/// # Errors
/// A refused plan (usage error), or any input or computation error; nothing is written then.
pub fn run(flags: &ScaleFlags, g: Global) -> Result<Summary> {
    let mut sum = Summary::new("scale");
    let Some(done) = execute_in(flags, g, &mut sum)? else {
        return Ok(sum);
    };
    sum.model_warnings(&crate::warnings::take_model_warnings());
    print_tool_warnings(&done.output.diagnostics, g);
    sum.tool_warnings(&done.output.diagnostics);
    summarise(&done.output, done.elapsed, &mut sum);
    sum.written = done.written;
    Ok(sum)
}

/// What [`execute`] did.
#[derive(Debug)]
pub struct ScaleRun {
    /// The scaled (and placed) model and the figures.
    pub output: ScaleOutput,
    /// The tool's warnings, in the order they arose (the model's load warnings are printed
    /// on stderr as it loads).
    pub warnings: Vec<String>,
    /// The files written.
    pub written: Vec<PathBuf>,
    /// Time to read the setup and compute (before rendering and writing).
    pub elapsed: std::time::Duration,
}

/// The whole `talus scale` job without the terminal: reads the setup, checks its files
/// ([`files`]; `force` allows replacing files talus did not write), scales, places the
/// markers and writes every output (all or none). [`run`] prints around it.
///
/// # Errors
/// A message naming the setup element or file that failed; nothing written then.
pub fn execute(flags: &ScaleFlags, force: bool) -> Result<ScaleRun> {
    let g = Global {
        force,
        ..Global::default()
    };
    execute_in(flags, g, &mut Summary::new("scale"))?
        .ok_or_else(|| anyhow!("internal error: a run without --dry-run computed nothing"))
}

/// [`execute`] recording into `sum`; `None` for a dry run.
fn execute_in(flags: &ScaleFlags, g: Global, sum: &mut Summary) -> Result<Option<ScaleRun>> {
    let t_start = Instant::now();
    let job = job_from(flags)?;
    sum.files = files(&job);
    sum.files.check(g.force)?;
    if g.dry_run {
        return Ok(None);
    }
    sum.step("compute");
    let (out, warnings) = compute(&job, &flags.setup, flags.uniform_foot)?;
    let elapsed = t_start.elapsed();
    sum.step("write");
    // ---- render the two models side by side, then write all or nothing ----
    let (scaled_text, placed_text) = std::thread::scope(|scope| {
        let placed = scope.spawn(|| {
            out.placement
                .as_ref()
                .filter(|_| job.out_placed_model.is_some())
                .map(|pl| talus_osim::model_to_osim_string(&pl.model))
        });
        let scaled = job
            .out_scaled_model
            .as_ref()
            .map(|_| talus_osim::model_to_osim_string(&out.scaled));
        (scaled, placed.join().ok().flatten())
    });
    let mut w = Outputs::new(&sum.files)?;
    if let (Some(p), Some(text)) = (&job.out_scaled_model, scaled_text) {
        w.bytes(p, text.as_bytes())?;
    }
    if let Some(p) = &job.out_scale_set {
        w.xml(p, &scale_set_xml(&out.factors.factors))?;
    }
    if let Some(pl) = &out.placement {
        if let (Some(p), Some(text)) = (&job.out_placed_model, placed_text) {
            w.bytes(p, text.as_bytes())?;
        }
        if let Some(p) = &job.out_motion {
            w.sto(p, &static_pose_table(&pl.model, &pl.q, pl.time), false)?;
        }
        if let Some(p) = &job.out_marker_errors {
            // A marker absent from the static trial has no error: NaN, as OpenSim writes it.
            w.sto(p, &marker_error_table(&pl.marker_errors, pl.time), true)?;
        }
    }
    let written = w.commit()?;
    sum.end_step();
    Ok(Some(ScaleRun {
        output: out,
        warnings,
        written,
        elapsed,
    }))
}

/// The figures of a run into the summary (text lines and JSON).
fn summarise(out: &ScaleOutput, elapsed: std::time::Duration, sum: &mut Summary) {
    sum.figure("model", out.model().name.clone());
    sum.figure("seconds", elapsed.as_secs_f64());
    sum.line(format!(
        "scaled '{}' in {:.1} ms",
        out.model().name,
        elapsed.as_secs_f64() * 1e3
    ));
    let mut factors = serde_json::Map::new();
    for m in &out.factors.measurements {
        sum.line(format!(
            "  measurement {:<16} factor {:.6}",
            m.name, m.factor
        ));
        factors.insert(m.name.clone(), m.factor.into());
    }
    sum.figure("measurement_factors", factors);
    if let Some(pl) = &out.placement {
        let e: Vec<f64> = pl
            .marker_errors
            .iter()
            .map(|e| e.1)
            .filter(|e| e.is_finite())
            .collect();
        let rms = (e.iter().map(|x| x * x).sum::<f64>() / e.len().max(1) as f64).sqrt();
        let max = e.iter().copied().fold(0.0, f64::max);
        sum.figure("static_pose_time_s", pl.time);
        sum.figure("marker_rms_m", rms);
        sum.figure("marker_error_max_m", max);
        sum.figure("markers_moved", pl.moved.len());
        sum.line(format!(
            "  static pose at t = {} s: marker RMS {:.2} mm, max {:.2} mm, {} markers moved",
            pl.time,
            rms * 1e3,
            max * 1e3,
            pl.moved.len()
        ));
    }
}
