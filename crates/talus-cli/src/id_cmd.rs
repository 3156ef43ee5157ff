//! `talus id`: inverse dynamics from an OpenSim setup file or flags.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use talus_osim::id_forces::{
    LeftOutForce, excluded_only_by_talus, forces_id_leaves_out, left_out_message,
};
use talus_osim::setup::{IdSetup, Located};
use talus_tools::id::{IdInput, IdOutput, IdSettings};
use talus_trial::WarningCode;

use crate::plan::{FilePlan, Outputs};
use crate::report::{Global, Summary, print_tool_warnings};
use crate::setup::{SetupFile, path_in, required_model, required_path, resolve as resolve_path};
use crate::warnings::load_model;

/// Everything `talus id` needs, after merging the setup file and the flags.
#[derive(Debug, Clone, Default)]
pub struct IdJob {
    /// The setup file, when one was read.
    pub setup: Option<PathBuf>,
    /// Model file.
    pub model: PathBuf,
    /// Coordinates (.mot/.sto).
    pub coordinates: PathBuf,
    /// ExternalLoads XML (optional).
    pub external_loads: Option<PathBuf>,
    /// Settings.
    pub settings: IdSettings,
    /// Output .sto.
    pub output: PathBuf,
}

/// Flags of `talus id` that override or replace a setup.
#[derive(Debug, Clone, Default)]
pub struct IdFlags {
    /// `--setup`.
    pub setup: Option<PathBuf>,
    /// `--model`.
    pub model: Option<PathBuf>,
    /// `--coordinates`.
    pub coordinates: Option<PathBuf>,
    /// `--external-loads`.
    pub external_loads: Option<PathBuf>,
    /// `--no-external-loads`.
    pub no_external_loads: bool,
    /// `--lowpass`.
    pub lowpass: Option<f64>,
    /// `--time-range`.
    pub time_range: Option<(f64, f64)>,
    /// `--exclude`.
    pub exclude: Option<Vec<String>>,
    /// `--out`.
    pub out: Option<PathBuf>,
    /// `--exact-splines`: OpenSim's GCV search step by step (bit-exact, slower).
    pub exact_splines: bool,
    /// `--physical-speeds`: Ball and Free joints get the motion's angular velocity as speeds
    /// (`u = N(q)^-1 qd`) instead of OpenSim's coordinate rates.
    pub physical_speeds: bool,
}

/// Reads the setup the flags name (if any) and resolves the job ([`resolve`]).
///
/// # Errors
/// An unreadable or malformed setup, or what [`resolve`] reports.
pub fn job_from(flags: &IdFlags) -> Result<IdJob> {
    let setup = flags
        .setup
        .as_deref()
        .map(|p| SetupFile::read(p, |p| IdSetup::read(p)))
        .transpose()?;
    resolve(flags, setup.as_ref())
}

/// Resolves every input, output and setting once: flags over the setup over the defaults
/// (talus-tools' [`IdSettings`], output `inverse_dynamics.sto`), setup paths relative to the
/// setup's folder. With a setup and no `--out`, the output is
/// `results_directory/output_gen_force_file` (the setup's folder when it names no
/// directory). Without a setup and without `--exclude`, muscles are excluded.
///
/// Read: `model_file`, `coordinates_file`, `external_loads_file`,
/// `lowpass_cutoff_frequency_for_coordinates`, `time_range`, `forces_to_exclude`,
/// `results_directory`, `output_gen_force_file`. Ignored: `joints_to_report_body_forces`,
/// `output_body_forces_file` and everything else.
///
/// # Errors
/// No model or no coordinates from either the flags or the setup.
pub fn resolve(flags: &IdFlags, setup: Option<&SetupFile<IdSetup>>) -> Result<IdJob> {
    let model = required_model(&flags.model, setup, |d| &d.model_file)?;
    let coordinates = required_path(
        &flags.coordinates,
        setup,
        |d| &d.coordinates_file,
        "coordinates",
        "coordinates_file",
        "--coordinates Q.mot",
    )?;
    let external_loads = if flags.no_external_loads {
        None
    } else {
        flags
            .external_loads
            .clone()
            .or_else(|| path_in(setup, |d| &d.external_loads_file))
    };
    let doc = setup.map(|s| &s.doc);
    let defaults = IdSettings::default();
    let settings = IdSettings {
        lowpass_cutoff_hz: flags
            .lowpass
            .or_else(|| {
                value(doc.and_then(|d| d.lowpass_cutoff_frequency_for_coordinates.as_ref()))
            })
            .unwrap_or(defaults.lowpass_cutoff_hz),
        time_range: flags
            .time_range
            .or_else(|| value(doc.and_then(|d| d.time_range.as_ref())))
            .unwrap_or(defaults.time_range),
        forces_to_exclude: match (&flags.exclude, doc) {
            (Some(x), _) => x.clone(),
            (None, Some(d)) => value(d.forces_to_exclude.as_ref()).unwrap_or_default(),
            (None, None) => defaults.forces_to_exclude,
        },
        spline_fit: if flags.exact_splines {
            talus_signal::SplineFit::OpenSimSearch
        } else {
            defaults.spline_fit
        },
        physical_speeds: flags.physical_speeds,
    };
    let output = flags.out.clone().unwrap_or_else(|| match setup {
        Some(s) => s.results_dir(&s.doc.results_directory).join(
            s.doc
                .output_gen_force_file
                .as_ref()
                .map_or(DEFAULT_OUTPUT, |f| f.value.as_str()),
        ),
        None => PathBuf::from(DEFAULT_OUTPUT),
    });
    Ok(IdJob {
        setup: setup.map(|s| s.path.clone()),
        model,
        coordinates,
        external_loads,
        settings,
        output,
    })
}

/// OpenSim's default `output_gen_force_file`.
const DEFAULT_OUTPUT: &str = "inverse_dynamics.sto";

/// The value of a setup property.
fn value<T: Clone>(v: Option<&Located<T>>) -> Option<T> {
    v.map(|l| l.value.clone())
}

/// The inputs of a job, read from its files.
struct IdInputs {
    model: talus_model::Model,
    coordinates: talus_io::Table,
    /// The external loads (none when the job has no ExternalLoads file).
    loads: talus_trial::Loads,
    /// The forces OpenSim's tool would apply with the job's `forces_to_exclude` that talus
    /// leaves out.
    left_out: Vec<LeftOutForce>,
    /// Forces under `<components>` the job's exclusion removes in talus, not in OpenSim.
    excluded_here: Vec<String>,
}

/// Reads the model (printing its load warnings), the coordinates and the external loads with
/// their data file.
fn read_inputs(job: &IdJob) -> Result<IdInputs> {
    let lm = load_model(&job.model)
        .with_context(|| format!("cannot load model {}", job.model.display()))?;
    let coordinates = talus_io::read_sto(&job.coordinates)
        .with_context(|| format!("cannot read coordinates {}", job.coordinates.display()))?;
    let loads = match &job.external_loads {
        None => talus_trial::Loads::none(),
        Some(x) => {
            let loads = talus_osim::setup::ExternalLoads::read(x)
                .with_context(|| format!("cannot read external loads {}", x.display()))?;
            let Some(df) = &loads.datafile else {
                bail!(
                    "{}: <datafile> is missing: talus needs the load data file",
                    x.display()
                )
            };
            let data_path = resolve_path(x, df);
            let data = talus_io::read_sto(&data_path).with_context(|| {
                format!(
                    "cannot read load data {} (named by {})",
                    data_path.display(),
                    x.display()
                )
            })?;
            loads.to_loads(
                &data,
                &x.display().to_string(),
                &data_path.display().to_string(),
            )?
        }
    };
    Ok(IdInputs {
        left_out: forces_id_leaves_out(&lm.document, &job.settings.forces_to_exclude),
        excluded_here: excluded_only_by_talus(&lm.document, &job.settings.forces_to_exclude),
        model: lm.model,
        coordinates,
        loads,
    })
}

/// Runs a job and returns its output (nothing written).
///
/// # Errors
/// Unreadable inputs, or the tool's error naming the input.
pub fn compute(job: &IdJob) -> Result<IdOutput> {
    let inputs = read_inputs(job)?;
    // Only rows within the data, never the filter's padding (see `data_range`).
    let mut job = job.clone();
    let (range, note) = crate::data_range::within_data(
        &inputs.coordinates,
        job.settings.time_range,
        job.settings.lowpass_cutoff_hz,
        &job.coordinates.display().to_string(),
    )?;
    job.settings.time_range = range;
    note.into_iter().for_each(|n| eprintln!("{n}"));
    let job = &job;
    // A progress bar only for long trials on a terminal; short runs finish before it would show.
    let bar = (inputs.coordinates.nrows() > 5000
        && std::io::IsTerminal::is_terminal(&std::io::stderr()))
    .then(|| {
        let pb = indicatif::ProgressBar::new(0);
        pb.set_style(
            indicatif::ProgressStyle::with_template("inverse dynamics {bar:40} {pos}/{len} frames")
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
    let mut out = run_tool(job, &inputs, &mut report)?;
    if let Some(pb) = bar {
        pb.finish_and_clear();
    }
    if let Some(m) = left_out_message(&inputs.left_out) {
        out.diagnostics
            .warn(WarningCode::Unsupported, None, None, m);
    }
    if !inputs.excluded_here.is_empty() {
        out.diagnostics.warn(
            WarningCode::Other,
            None,
            None,
            format!(
                "excluded by forces_to_exclude, which OpenSim's InverseDynamicsTool still applies (declared under <components>, where its exclusion does not reach): {}",
                inputs.excluded_here.join(", ")
            ),
        );
    }
    Ok(out)
}

/// The tool: inverse dynamics over the trial with its external loads.
fn run_tool(
    job: &IdJob,
    inputs: &IdInputs,
    report: &mut dyn FnMut(usize, usize),
) -> Result<IdOutput> {
    let input = IdInput {
        coordinates: &inputs.coordinates,
        loads: &inputs.loads,
    };
    talus_tools::id::run_with_progress(&inputs.model, &input, &job.settings, report)
        .with_context(|| format!("inverse dynamics of {}", job.coordinates.display()))
}

/// The files a job reads (setup, model, coordinates, external loads and the data file they
/// name) and writes (the generalized forces).
pub fn files(job: &IdJob) -> FilePlan {
    let mut p = FilePlan::new();
    if let Some(s) = &job.setup {
        p.input("setup", s);
    }
    p.input("model", &job.model)
        .input("coordinates", &job.coordinates);
    if let Some(x) = &job.external_loads {
        p.input("external loads", x);
        // The data file is named inside the loads file: an unreadable loads file, or a data
        // file it names that is not there, is an error of that input (exit 1, with its line)
        // when the job reads it, not of the command line.
        if let Ok(loads) = talus_osim::setup::ExternalLoads::read(x)
            && let Some(df) = &loads.datafile
            && resolve_path(x, df).is_file()
        {
            p.input("load data", &resolve_path(x, df));
        }
    }
    p.output("generalized forces", &job.output);
    p
}

/// The command: resolves the job, checks its files ([`files`]), and unless `--dry-run`
/// computes and writes; returns the summary for the caller to print.
///
/// # Errors
/// A usage error (exit 2) for a refused plan; otherwise the error of reading, computing or
/// writing (nothing written).
pub fn run(flags: &IdFlags, g: Global) -> Result<Summary> {
    let job = job_from(flags)?;
    let mut sum = Summary::new("id");
    sum.files = files(&job);
    sum.files.check(g.force)?;
    if g.dry_run {
        return Ok(sum);
    }
    sum.step("compute");
    let start = Instant::now();
    let out = compute(&job)?;
    let secs = start.elapsed().as_secs_f64();
    sum.model_warnings(&crate::warnings::take_model_warnings());
    print_tool_warnings(&out.diagnostics, g);
    sum.tool_warnings(&out.diagnostics);
    sum.step("write");
    let mut w = Outputs::new(&sum.files)?;
    w.sto(&job.output, &out.to_table(), false)?;
    sum.written = w.commit()?;
    sum.end_step();
    let frames = out.time().len();
    let ncoord = out.generalized_forces.ncols();
    sum.figure("frames", frames);
    sum.figure("coordinates", ncoord);
    sum.figure("seconds", secs);
    sum.line(format!(
        "inverse dynamics: {frames} frames x {ncoord} coordinates in {:.1} ms",
        secs * 1e3
    ));
    Ok(sum)
}
