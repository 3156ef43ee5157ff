//! `talus analyze`: lengths, lengthening speeds, tensions and moment arms of every ligament,
//! path actuator and muscle over a motion (OpenSim's MuscleAnalysis for talus's elements),
//! from an OpenSim AnalyzeTool setup or flags.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use talus_io::StoWriter;
use talus_osim::setup::{Analysis, AnalysisKind, AnalyzeSetup};
use talus_tools::analyze::{AnalyzeInput, AnalyzeSettings, Quantity};

use crate::plan::{FilePlan, Outputs};
use crate::report::{Global, Summary, print_tool_warnings};
use crate::setup::{SetupFile, required_model, required_path};
use crate::warnings::{load_model, print_warnings};

/// Flags of `talus analyze`.
#[derive(Debug, Clone, Default)]
pub struct AnalyzeFlags {
    /// `--setup`: an OpenSim AnalyzeTool setup with a MuscleAnalysis.
    pub setup: Option<PathBuf>,
    /// `--model`.
    pub model: Option<PathBuf>,
    /// `--coordinates`.
    pub coordinates: Option<PathBuf>,
    /// `--lowpass` (Hz; negative: no filtering).
    pub lowpass: Option<f64>,
    /// `--time-range` (s).
    pub time_range: Option<(f64, f64)>,
    /// `--out`: the output folder.
    pub out: Option<PathBuf>,
}

/// Everything a run needs, after merging the setup and the flags.
#[derive(Debug, Clone)]
pub struct AnalyzeJob {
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
    /// Settings.
    pub settings: AnalyzeSettings,
    /// What of the setup is not done, for the terminal.
    pub notes: Vec<String>,
}

/// The output folder without a setup or `--out`.
const DEFAULT_OUT: &str = "talus-analyze";

/// Reads the setup the flags name (if any) and resolves the job ([`resolve`]).
///
/// # Errors
/// An unreadable or malformed setup, or what [`resolve`] reports.
pub fn job_from(flags: &AnalyzeFlags) -> Result<AnalyzeJob> {
    let setup = flags
        .setup
        .as_deref()
        .map(|p| SetupFile::read(p, |p| AnalyzeSetup::read(p)))
        .transpose()?;
    resolve(flags, setup.as_ref())
}

/// The model and coordinates files and the coordinate processing of an AnalyzeTool job
/// (`talus analyze`, `talus kinematics`): each flag over the setup's `model_file`,
/// `coordinates_file` and `lowpass_cutoff_frequency_for_coordinates`, over the defaults.
///
/// # Errors
/// No model or no coordinates.
pub(crate) fn analyze_inputs(
    model: &Option<PathBuf>,
    coordinates: &Option<PathBuf>,
    lowpass: Option<f64>,
    setup: Option<&SetupFile<AnalyzeSetup>>,
) -> Result<(PathBuf, PathBuf, AnalyzeSettings)> {
    let model = required_model(model, setup, |d| &d.model_file)?;
    let coordinates = required_path(
        coordinates,
        setup,
        |d| &d.coordinates_file,
        "coordinates",
        "coordinates_file",
        "--coordinates Q.mot",
    )?;
    let defaults = AnalyzeSettings::default();
    let settings = AnalyzeSettings {
        lowpass_cutoff_hz: lowpass
            .or_else(|| setup_lowpass(setup))
            .unwrap_or(defaults.lowpass_cutoff_hz),
        ..defaults
    };
    Ok((model, coordinates, settings))
}

/// Resolves every input, output and setting once: flags over the setup over the defaults
/// (no filtering, the whole motion, output folder `talus-analyze`), setup paths relative to
/// the setup's folder.
///
/// Read: `model_file`, `coordinates_file`, `initial_time`, `final_time`,
/// `lowpass_cutoff_frequency_for_coordinates`, `results_directory`, and the first
/// MuscleAnalysis that is on (its `start_time`/`end_time` narrow the time range). Ignored,
/// with a note: the other analyses, a `muscle_list` or `moment_arm_coordinate_list` other than
/// `all` (every element and coordinate is reported). Ignored: `external_loads_file`,
/// `force_set_files`, `states_file`, `speeds_file`, `output_precision`.
///
/// # Errors
/// No model or no coordinates; a setup without a MuscleAnalysis that is on (the analyses it
/// has are named with their lines).
pub fn resolve(
    flags: &AnalyzeFlags,
    setup: Option<&SetupFile<AnalyzeSetup>>,
) -> Result<AnalyzeJob> {
    let (model, coordinates, mut settings) =
        analyze_inputs(&flags.model, &flags.coordinates, flags.lowpass, setup)?;
    let mut notes = Vec::new();
    if let Some(s) = setup {
        let ma = muscle_analysis(s)?;
        settings.time_range = setup_time_range(&s.doc, ma);
        notes = setup_notes(s, ma);
    }
    if let Some(r) = flags.time_range {
        settings.time_range = r;
    }
    let (out_dir, prefix) = out_dir_and_prefix(&flags.out, setup, &coordinates, DEFAULT_OUT);
    Ok(AnalyzeJob {
        setup: setup.map(|s| s.path.clone()),
        model,
        coordinates,
        out_dir,
        prefix,
        settings,
        notes,
    })
}

/// The setup's `lowpass_cutoff_frequency_for_coordinates`, if any.
pub(crate) fn setup_lowpass(setup: Option<&SetupFile<AnalyzeSetup>>) -> Option<f64> {
    setup.and_then(|s| {
        s.doc
            .lowpass_cutoff_frequency_for_coordinates
            .as_ref()
            .map(|v| v.value)
    })
}

/// The output folder (`out`, else the setup's results_directory, else `default`) and the
/// prefix of the output files (the setup's tool name, else the coordinates file's stem).
pub(crate) fn out_dir_and_prefix(
    out: &Option<PathBuf>,
    setup: Option<&SetupFile<AnalyzeSetup>>,
    coordinates: &std::path::Path,
    default: &str,
) -> (PathBuf, String) {
    let out_dir = out.clone().unwrap_or_else(|| match setup {
        Some(s) => s.results_dir(&s.doc.results_directory),
        None => PathBuf::from(default),
    });
    let prefix = match setup {
        Some(s) if !s.doc.name.is_empty() => s.doc.name.clone(),
        _ => coordinates
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "trial".into()),
    };
    (out_dir, prefix)
}

/// The setup's first MuscleAnalysis that is on.
fn muscle_analysis(s: &SetupFile<AnalyzeSetup>) -> Result<&Analysis> {
    if let Some(a) = s
        .doc
        .analyses
        .iter()
        .find(|a| a.on && matches!(a.kind, AnalysisKind::MuscleAnalysis(_)))
    {
        return Ok(a);
    }
    let found: Vec<String> = s
        .doc
        .analyses
        .iter()
        .map(|a| {
            format!(
                "{} '{}' (line {}{})",
                a.kind.element_name(),
                a.name,
                a.line,
                if a.on { "" } else { ", off" }
            )
        })
        .collect();
    bail!(
        "{}: no MuscleAnalysis that is on in the AnalysisSet (talus analyze runs MuscleAnalysis only); found: {}",
        s.path.display(),
        if found.is_empty() {
            "nothing".to_string()
        } else {
            found.join(", ")
        }
    )
}

/// The tool's `initial_time`..`final_time` (the whole motion where absent), narrowed to the
/// analysis' own `start_time`..`end_time`.
pub(crate) fn setup_time_range(doc: &AnalyzeSetup, ma: &Analysis) -> (f64, f64) {
    let start = doc
        .initial_time
        .as_ref()
        .map_or(f64::NEG_INFINITY, |t| t.value);
    let end = doc.final_time.as_ref().map_or(f64::INFINITY, |t| t.value);
    (start.max(ma.start_time), end.min(ma.end_time))
}

/// Notes on what of the setup talus analyze does not do.
fn setup_notes(s: &SetupFile<AnalyzeSetup>, ma: &Analysis) -> Vec<String> {
    let mut notes: Vec<String> = s
        .doc
        .analyses
        .iter()
        .filter(|a| a.on && !std::ptr::eq(*a, ma))
        .map(|a| {
            format!(
                "{}:{}: {} '{}' is not run (talus analyze runs MuscleAnalysis only)",
                s.path.display(),
                a.line,
                a.kind.element_name(),
                a.name
            )
        })
        .collect();
    if let AnalysisKind::MuscleAnalysis(props) = &ma.kind {
        for (what, list) in [
            ("muscle_list", &props.muscle_list),
            (
                "moment_arm_coordinate_list",
                &props.moment_arm_coordinate_list,
            ),
        ] {
            if list.iter().any(|n| !n.eq_ignore_ascii_case("all")) {
                notes.push(format!(
                    "{}:{}: MuscleAnalysis '{}': {what} is ignored (every ligament, path actuator, muscle and coordinate is reported)",
                    s.path.display(),
                    ma.line,
                    ma.name
                ));
            }
        }
    }
    notes
}

/// Reads the coordinates at `path` and narrows `settings.time_range` to the rows within the
/// data, never the filter's padding (see `data_range`), printing its note unless quiet.
///
/// # Errors
/// An unreadable file, or a time range or cut-off [`crate::data_range::within_data`] refuses.
pub(crate) fn read_coordinates(
    path: &std::path::Path,
    settings: &mut AnalyzeSettings,
    g: Global,
) -> Result<talus_io::Table> {
    let table = talus_io::read_sto(path)
        .with_context(|| format!("cannot read coordinates {}", path.display()))?;
    let (range, note) = crate::data_range::within_data(
        &table,
        settings.time_range,
        settings.lowpass_cutoff_hz,
        &path.display().to_string(),
    )?;
    settings.time_range = range;
    if !g.quiet {
        note.into_iter().for_each(|n| eprintln!("{n}"));
    }
    Ok(table)
}

/// Step 1 of the tool: the coordinates splined, the elements listed, the warnings raised.
pub(crate) fn prepare<'m>(
    model: &'m talus_model::Model,
    table: &talus_io::Table,
    job: &AnalyzeJob,
) -> Result<talus_tools::analyze::Analysis<'m>> {
    talus_tools::analyze::Analysis::new(model, &AnalyzeInput { coordinates: table }, &job.settings)
        .with_context(|| format!("analysis of {}", job.coordinates.display()))
}

/// The output file of one quantity.
fn output_path(job: &AnalyzeJob, model: &talus_model::Model, q: Quantity) -> PathBuf {
    job.out_dir
        .join(format!("{}_{}.sto", job.prefix, q.file_suffix(model)))
}

/// The files a job reads (setup, model, coordinates) and writes: the length, lengthening
/// speed and tension tables, and a moment-arm table per coordinate of `model` (written only
/// for coordinates with a non-zero moment arm).
pub fn files(job: &AnalyzeJob, model: &talus_model::Model) -> FilePlan {
    let mut p = FilePlan::new();
    if let Some(s) = &job.setup {
        p.input("setup", s);
    }
    p.input("model", &job.model)
        .input("coordinates", &job.coordinates);
    for q in Quantity::all(model) {
        let path = output_path(job, model, q);
        match q {
            Quantity::Length => p.output("lengths", &path),
            Quantity::LengtheningSpeed => p.output("lengthening speeds", &path),
            Quantity::Tension => p.output("tensions", &path),
            Quantity::MomentArm(k) => p.optional_output(
                &format!("moment arms {}", model.coordinates()[k].name),
                &path,
            ),
        };
    }
    p
}

/// What a run did, for the terminal.
#[derive(Debug, Clone)]
pub struct AnalyzeSummary {
    /// Output frames.
    pub frames: usize,
    /// Elements analysed.
    pub elements: usize,
}

/// Runs a job and writes one `.sto` per quantity into the job's folder (created if missing):
/// `<prefix>_PathAnalysis_length.sto`, `_lengthening_speed`, `_tension`,
/// `_MomentArm_<coordinate>`, all or none, after checking the job's [`files`]; records the
/// steps into `sum`. `None` for a dry run (nothing computed or written). A progress bar on a
/// terminal for long trials (unless `--quiet`).
///
/// # Errors
/// A refused plan (usage error), unreadable inputs, the tool's error, a non-finite result, or
/// an output that cannot be written.
pub fn execute(
    job: &AnalyzeJob,
    g: Global,
    sum: &mut Summary,
) -> Result<Option<(AnalyzeSummary, Vec<PathBuf>)>> {
    sum.step("read model");
    let lm = load_model(&job.model)
        .with_context(|| format!("cannot load model {}", job.model.display()))?;
    sum.files = files(job, &lm.model);
    sum.files.check(g.force)?;
    if g.dry_run {
        return Ok(None);
    }
    sum.step("read coordinates");
    let mut job = job.clone();
    let table = read_coordinates(&job.coordinates, &mut job.settings, g)?;
    let job = &job;
    sum.step("compute and write");
    let analysis = prepare(&lm.model, &table, job)?;
    drop(table);
    print_tool_warnings(analysis.diagnostics(), g);
    sum.tool_warnings(analysis.diagnostics());
    // A progress bar only for long trials on a terminal; short runs finish before it would show.
    let bar = (!g.quiet
        && analysis.nframes() > 5000
        && std::io::IsTerminal::is_terminal(&std::io::stderr()))
    .then(|| {
        let pb = indicatif::ProgressBar::new(analysis.nframes() as u64);
        pb.set_style(
            indicatif::ProgressStyle::with_template("analyze {bar:40} {pos}/{len} frames")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        pb
    });
    let written = write(job, &lm.model, &analysis, &sum.files, &mut |done| {
        if let Some(pb) = &bar {
            pb.set_position(done as u64);
        }
    });
    if let Some(pb) = bar {
        pb.finish_and_clear();
    }
    sum.end_step();
    let summary = AnalyzeSummary {
        frames: analysis.nframes(),
        elements: analysis.names().len(),
    };
    Ok(Some((summary, written?)))
}

/// Computes the frames and writes them into the job's folder as they come, each file into its
/// hidden temporary file, all put in place at the end through the plan's [`Outputs`] (a
/// failure leaves none): a moment-arm file is started at its coordinate's first non-zero
/// moment arm, with the all-zero rows before it, and a coordinate with none has no file. Every
/// value is checked to be finite before it is written. Calls `progress(done)` after each
/// frame.
fn write(
    job: &AnalyzeJob,
    model: &talus_model::Model,
    analysis: &talus_tools::analyze::Analysis,
    plan: &FilePlan,
    progress: &mut dyn FnMut(usize),
) -> Result<Vec<PathBuf>> {
    let mut outputs = Outputs::new(plan)?;
    let none = outputs.none_written();
    stage(job, model, analysis, &mut outputs, progress)
        .map_err(|e| anyhow::anyhow!("{e:#}; {none}"))?;
    outputs.commit()
}

/// The files of [`write`], staged into `outputs` (not committed).
///
/// # Errors
/// A non-finite value (naming file, column and time), a file that cannot be written.
pub(crate) fn stage(
    job: &AnalyzeJob,
    model: &talus_model::Model,
    analysis: &talus_tools::analyze::Analysis,
    outputs: &mut Outputs,
    progress: &mut dyn FnMut(usize),
) -> Result<()> {
    let nframes = analysis.nframes();
    let path = |q: Quantity| output_path(job, model, q);
    // (the writer's errors name the file)
    let start = |q: Quantity| StoWriter::create(&path(q), &analysis.table_header(q), nframes);
    let names = analysis.names();
    let zeros = vec![0.0; names.len()];
    let time = analysis.time();
    let streamed = (|| -> Result<Vec<(Quantity, Option<StoWriter>)>> {
        let mut writers: Vec<(Quantity, Option<StoWriter>)> = Vec::new();
        for q in Quantity::all(model) {
            let w = match q {
                Quantity::MomentArm(_) => None,
                _ => Some(start(q)?),
            };
            writers.push((q, w));
        }
        analysis.for_each_frame(|fr| -> Result<()> {
            for (q, w) in &mut writers {
                let values = fr.values(*q);
                if let Some(c) = values.iter().position(|v| !v.is_finite()) {
                    anyhow::bail!(
                        "{}: refusing to write a non-finite value ({}) in column '{}' at t = {} s; the computation broke down there",
                        path(*q).display(),
                        values[c],
                        names[c],
                        fr.time
                    );
                }
                if w.is_none() && values.iter().any(|v| *v != 0.0) {
                    let mut s = start(*q)?;
                    for &t in &time[..fr.index] {
                        s.push_row(t, &zeros)?;
                    }
                    *w = Some(s);
                }
                if let Some(w) = w {
                    w.push_row(fr.time, values)?;
                }
            }
            progress(fr.index + 1);
            Ok(())
        })?;
        Ok(writers)
    })();
    for (_, w) in streamed? {
        if let Some(w) = w {
            outputs.adopt(w.finish()?)?;
        }
    }
    Ok(())
}

/// The command: returns the summary for the caller to print.
///
/// # Errors
/// As [`job_from`] and [`execute`].
pub fn run(flags: &AnalyzeFlags, g: Global) -> Result<Summary> {
    let start = Instant::now();
    let job = job_from(flags)?;
    print_warnings(&job.notes);
    let mut sum = Summary::new("analyze");
    let Some((out, written)) = execute(&job, g, &mut sum)? else {
        return Ok(sum);
    };
    sum.model_warnings(&crate::warnings::take_model_warnings());
    sum.written = written;
    let secs = start.elapsed().as_secs_f64();
    sum.figure("frames", out.frames);
    sum.figure("elements", out.elements);
    sum.figure("seconds", secs);
    sum.line(format!(
        "analyze: {} frames x {} elements, {} files in {:.1} ms -> {}",
        out.frames,
        out.elements,
        sum.written.len(),
        secs * 1e3,
        job.out_dir.display()
    ));
    Ok(sum)
}
