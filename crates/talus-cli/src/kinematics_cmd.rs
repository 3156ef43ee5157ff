//! `talus kinematics`: positions, orientations, velocities and accelerations of every body's
//! centre of mass and of the whole model's (OpenSim's BodyKinematics analysis), from flags or
//! an OpenSim AnalyzeTool setup with a BodyKinematics analysis.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use talus_io::StoWriter;
use talus_osim::setup::{Analysis, AnalysisKind, AnalyzeSetup};
use talus_tools::analyze::{AnalyzeInput, AnalyzeSettings};
use talus_tools::body_kinematics::{BodyKinematics, BodyKinematicsOptions, Table3};
use talus_tools::segment_angles::{foot_pairs, relative_angles};

use crate::analyze_cmd::{out_dir_and_prefix, read_coordinates, setup_time_range};
use crate::plan::{FilePlan, Outputs};
use crate::report::{Global, Summary, print_tool_warnings};
use crate::setup::SetupFile;
use crate::warnings::{load_model, print_warnings};

/// Flags of `talus kinematics`.
#[derive(Debug, Clone, Default)]
pub struct KinematicsFlags {
    /// `--setup`: an OpenSim AnalyzeTool setup with a BodyKinematics analysis.
    pub setup: Option<PathBuf>,
    /// `--model`.
    pub model: Option<PathBuf>,
    /// `--coordinates`.
    pub coordinates: Option<PathBuf>,
    /// `--lowpass` (Hz; negative: no filtering).
    pub lowpass: Option<f64>,
    /// `--time-range` (s).
    pub time_range: Option<(f64, f64)>,
    /// `--local`: velocities and accelerations in the bodies' frames.
    pub local: bool,
    /// `--bodies`: body names, `all` or `center_of_mass`.
    pub bodies: Option<Vec<String>>,
    /// `--out`: the output folder.
    pub out: Option<PathBuf>,
}

/// Everything a run needs, after merging the setup and the flags.
#[derive(Debug, Clone)]
pub struct KinematicsJob {
    /// The setup file, when one was read.
    pub setup: Option<PathBuf>,
    /// Model file.
    pub model: PathBuf,
    /// Coordinates (.mot/.sto).
    pub coordinates: PathBuf,
    /// Output folder (created if missing).
    pub out_dir: PathBuf,
    /// Prefix of the output files: the setup's tool name, else the coordinates file's stem.
    pub prefix: String,
    /// The analysis' name (OpenSim names the files `<prefix>_<name>_pos_global.sto`, ...).
    pub name: String,
    /// Coordinate processing.
    pub settings: AnalyzeSettings,
    /// What is reported (the body order is filled from the model file when it is read).
    pub options: BodyKinematicsOptions,
    /// What of the setup is not done, for the terminal.
    pub notes: Vec<String>,
}

/// The output folder without a setup or `--out`.
const DEFAULT_OUT: &str = "talus-kinematics";

/// Reads the setup the flags name (if any) and resolves the job ([`resolve`]).
///
/// # Errors
/// An unreadable or malformed setup, or what [`resolve`] reports.
pub fn job_from(flags: &KinematicsFlags) -> Result<KinematicsJob> {
    let setup = flags
        .setup
        .as_deref()
        .map(|p| SetupFile::read(p, |p| AnalyzeSetup::read(p)))
        .transpose()?;
    resolve(flags, setup.as_ref())
}

/// Resolves every input, output and setting once: flags over the setup over the defaults
/// (no filtering, the whole motion, every body, degrees, ground frame, output folder
/// `talus-kinematics`), setup paths relative to the setup's folder.
///
/// Read: `model_file`, `coordinates_file`, `initial_time`, `final_time`,
/// `lowpass_cutoff_frequency_for_coordinates`, `results_directory`, and the first
/// BodyKinematics that is on (`name`, `start_time`/`end_time` narrowing the time range,
/// `in_degrees`, `bodies`, `express_results_in_body_local_frame`). Ignored, with a note: a
/// `step_interval` other than 1 (every row is written), the analyses that are not
/// BodyKinematics or MuscleAnalysis (`talus run` runs a MuscleAnalysis with `talus analyze`).
///
/// # Errors
/// No model or no coordinates; a setup without a BodyKinematics that is on.
pub fn resolve(
    flags: &KinematicsFlags,
    setup: Option<&SetupFile<AnalyzeSetup>>,
) -> Result<KinematicsJob> {
    let (model, coordinates, mut settings) =
        crate::analyze_cmd::analyze_inputs(&flags.model, &flags.coordinates, flags.lowpass, setup)?;
    let mut options = BodyKinematicsOptions::default();
    let mut name = "BodyKinematics".to_string();
    let mut notes = Vec::new();
    if let Some(s) = setup {
        let bk = body_kinematics_analysis(s)?;
        settings.time_range = setup_time_range(&s.doc, bk);
        if let AnalysisKind::BodyKinematics(p) = &bk.kind {
            options.bodies = p.bodies.clone();
            options.local_frame = p.express_results_in_body_local_frame;
        }
        options.in_degrees = bk.in_degrees;
        name = bk.name.clone();
        notes = setup_notes(s, bk);
    }
    if let Some(r) = flags.time_range {
        settings.time_range = r;
    }
    if flags.local {
        options.local_frame = true;
    }
    if let Some(b) = &flags.bodies {
        options.bodies = b.clone();
    }
    let (out_dir, prefix) = out_dir_and_prefix(&flags.out, setup, &coordinates, DEFAULT_OUT);
    Ok(KinematicsJob {
        setup: setup.map(|s| s.path.clone()),
        model,
        coordinates,
        out_dir,
        prefix,
        name,
        settings,
        options,
        notes,
    })
}

/// The setup's first BodyKinematics that is on.
fn body_kinematics_analysis(s: &SetupFile<AnalyzeSetup>) -> Result<&Analysis> {
    match s
        .doc
        .analyses
        .iter()
        .find(|a| a.on && matches!(a.kind, AnalysisKind::BodyKinematics(_)))
    {
        Some(a) => Ok(a),
        None => bail!(
            "{}: no BodyKinematics that is on in the AnalysisSet (talus kinematics runs BodyKinematics)",
            s.path.display()
        ),
    }
}

/// Notes on what of the setup talus kinematics does not do.
fn setup_notes(s: &SetupFile<AnalyzeSetup>, bk: &Analysis) -> Vec<String> {
    let mut notes: Vec<String> = s
        .doc
        .analyses
        .iter()
        .filter(|a| {
            a.on && !std::ptr::eq(*a, bk)
                && !matches!(
                    a.kind,
                    AnalysisKind::MuscleAnalysis(_) | AnalysisKind::BodyKinematics(_)
                )
        })
        .map(|a| {
            format!(
                "{}:{}: {} '{}' is not run (talus runs BodyKinematics and MuscleAnalysis)",
                s.path.display(),
                a.line,
                a.kind.element_name(),
                a.name
            )
        })
        .collect();
    if bk.step_interval != 1 {
        notes.push(format!(
            "{}:{}: BodyKinematics '{}': step_interval {} is ignored (every row is written)",
            s.path.display(),
            bk.line,
            bk.name,
            bk.step_interval
        ));
    }
    notes
}

/// The output file of one table.
fn output_path(job: &KinematicsJob, which: Table3) -> PathBuf {
    job.out_dir.join(format!(
        "{}_{}.sto",
        job.prefix,
        which.file_suffix(&job.name, job.options.local_frame)
    ))
}

/// The file of the relative foot segment angles.
fn angles_path(job: &KinematicsJob) -> PathBuf {
    job.out_dir.join(format!(
        "{}_{}_foot_segment_angles.sto",
        job.prefix, job.name
    ))
}

/// Adds the job's outputs to `p`: the positions, velocities and accelerations tables, and,
/// for a model with talus-foot's segments, the relative foot segment angles
/// (`<prefix>_<name>_foot_segment_angles.sto`, [`talus_tools::segment_angles`]).
pub fn add_outputs(job: &KinematicsJob, model: &talus_model::Model, p: &mut FilePlan) {
    for (role, w) in [
        ("body positions", Table3::Positions),
        ("body velocities", Table3::Velocities),
        ("body accelerations", Table3::Accelerations),
    ] {
        p.output(role, &output_path(job, w));
    }
    if !foot_pairs(model).is_empty() {
        p.output("foot segment angles", &angles_path(job));
    }
}

/// The files a job reads (setup, model, coordinates) and writes.
pub fn files(job: &KinematicsJob, model: &talus_model::Model) -> FilePlan {
    let mut p = FilePlan::new();
    if let Some(s) = &job.setup {
        p.input("setup", s);
    }
    p.input("model", &job.model)
        .input("coordinates", &job.coordinates);
    add_outputs(job, model, &mut p);
    p
}

/// The coordinates splined and the analysis prepared: reads the coordinates (narrowing the
/// time range to the data), resolves the bodies in the model file's BodySet order.
///
/// # Errors
/// Unreadable coordinates, the tool's errors.
pub(crate) fn prepare<'m>(
    job: &KinematicsJob,
    lm: &'m talus_osim::LoadedModel,
    g: Global,
    sum: &mut Summary,
) -> Result<(BodyKinematics<'m>, talus_trial::Trajectory)> {
    sum.step("read coordinates");
    let mut settings = job.settings.clone();
    let table = read_coordinates(&job.coordinates, &mut settings, g)?;
    sum.step("compute and write");
    let (traj, diag) = talus_tools::analyze::coordinates(
        &lm.model,
        &AnalyzeInput {
            coordinates: &table,
        },
        &settings,
    )
    .with_context(|| format!("body kinematics of {}", job.coordinates.display()))?;
    print_tool_warnings(&diag, g);
    sum.tool_warnings(&diag);
    let options = BodyKinematicsOptions {
        body_order: lm.document.bodies.iter().map(|b| b.name.clone()).collect(),
        ..job.options.clone()
    };
    let bk = BodyKinematics::new(&lm.model, &options)
        .with_context(|| format!("model {}", job.model.display()))?;
    Ok((bk, traj))
}

/// Streams the three tables of `bk` along `traj` into `outputs` (staged, not committed), and
/// the relative foot segment angles of a model with talus-foot's segments; every value is
/// checked to be finite before it is written.
///
/// # Errors
/// A non-finite value (naming file, column and time), a file that cannot be written.
pub(crate) fn stage(
    job: &KinematicsJob,
    model: &talus_model::Model,
    bk: &BodyKinematics,
    traj: &talus_trial::Trajectory,
    outputs: &mut Outputs,
) -> Result<()> {
    let nf = traj.nframes();
    let mut writers = Vec::new();
    for w in Table3::ALL {
        writers.push(StoWriter::create(
            &output_path(job, w),
            &bk.table_header(w),
            nf,
        )?);
    }
    let labels = bk.labels();
    bk.for_each_frame(traj, |_, t, pos, vel, acc| -> Result<()> {
        for ((w, values), which) in writers.iter_mut().zip([pos, vel, acc]).zip(Table3::ALL) {
            if let Some(c) = values.iter().position(|v| !v.is_finite()) {
                bail!(
                    "{}: refusing to write a non-finite value ({}) in column '{}' at t = {t} s; the computation broke down there",
                    output_path(job, which).display(),
                    values[c],
                    labels[c]
                );
            }
            w.push_row(t, values)?;
        }
        Ok(())
    })
    .map_err(|e| match e {
        Ok(tool) => anyhow::Error::from(tool),
        Err(e) => e,
    })?;
    for w in writers {
        outputs.adopt(w.finish()?)?;
    }
    let pairs = foot_pairs(model);
    if !pairs.is_empty() {
        let angles = relative_angles(model, traj, &pairs)?;
        outputs.sto(&angles_path(job), &angles, false)?;
    }
    Ok(())
}

/// What a run did, for the terminal.
#[derive(Debug, Clone, Copy)]
pub struct KinematicsSummary {
    /// Output frames.
    pub frames: usize,
    /// Columns per table.
    pub columns: usize,
}

/// Runs a job and writes its `.sto` files (three, and the foot segment angles, see
/// [`add_outputs`]) into the job's folder (created if missing),
/// all or none, after checking the job's [`files`]; records the steps into `sum`. `None` for
/// a dry run.
///
/// # Errors
/// A refused plan (usage error), unreadable inputs, the tool's error, a non-finite result, or
/// an output that cannot be written.
pub fn execute(
    job: &KinematicsJob,
    g: Global,
    sum: &mut Summary,
) -> Result<Option<(KinematicsSummary, Vec<PathBuf>)>> {
    sum.step("read model");
    let lm = load_model(&job.model)
        .with_context(|| format!("cannot load model {}", job.model.display()))?;
    sum.files = files(job, &lm.model);
    sum.files.check(g.force)?;
    if g.dry_run {
        return Ok(None);
    }
    let (bk, traj) = prepare(job, &lm, g, sum)?;
    let mut outputs = Outputs::new(&sum.files)?;
    let none = outputs.none_written();
    stage(job, &lm.model, &bk, &traj, &mut outputs)
        .map_err(|e| anyhow::anyhow!("{e:#}; {none}"))?;
    let written = outputs.commit()?;
    sum.end_step();
    let summary = KinematicsSummary {
        frames: traj.nframes(),
        columns: bk.labels().len(),
    };
    Ok(Some((summary, written)))
}

/// The command: returns the summary for the caller to print.
///
/// # Errors
/// As [`job_from`] and [`execute`].
pub fn run(flags: &KinematicsFlags, g: Global) -> Result<Summary> {
    let start = Instant::now();
    let job = job_from(flags)?;
    print_warnings(&job.notes);
    let mut sum = Summary::new("kinematics");
    let Some((KinematicsSummary { frames, columns }, written)) = execute(&job, g, &mut sum)? else {
        return Ok(sum);
    };
    sum.model_warnings(&crate::warnings::take_model_warnings());
    sum.written = written;
    let secs = start.elapsed().as_secs_f64();
    sum.figure("frames", frames);
    sum.figure("columns", columns);
    sum.figure("seconds", secs);
    sum.line(format!(
        "kinematics: {frames} frames x {columns} columns, {} files in {:.1} ms -> {}",
        sum.written.len(),
        secs * 1e3,
        job.out_dir.display()
    ));
    Ok(sum)
}
