//! `talus id`: inverse dynamics from an OpenSim setup file or flags.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use talus_tools::id::{IdInput, IdOutput, IdSettings};

use crate::setup::{Setup, resolve};

/// Everything `talus id` needs, after merging the setup file and the flags.
#[derive(Debug, Clone, Default)]
pub struct IdJob {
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
}

/// Merges setup and flags (flags win).
pub fn job_from(flags: &IdFlags) -> Result<IdJob> {
    let mut job = IdJob::default();
    let mut have_model = false;
    let mut have_coords = false;
    let mut default_out = PathBuf::from("inverse_dynamics.sto");
    if let Some(sp) = &flags.setup {
        let s = Setup::read(sp, "InverseDynamicsTool")?;
        if let Some(m) = s.path_of("model_file") {
            job.model = m;
            have_model = true;
        }
        if let Some(c) = s.path_of("coordinates_file") {
            job.coordinates = c;
            have_coords = true;
        }
        job.external_loads = s.path_of("external_loads_file");
        if let Some(v) = s.number("lowpass_cutoff_frequency_for_coordinates")? {
            job.settings.lowpass_cutoff_hz = v;
        }
        if let Some(r) = s.pair("time_range")? {
            job.settings.time_range = r;
        }
        job.settings.forces_to_exclude = s.list("forces_to_exclude");
        let dir = s
            .get("results_directory")
            .map(|d| resolve(sp, d))
            .unwrap_or_else(|| sp.parent().unwrap_or(Path::new(".")).to_path_buf());
        default_out = dir.join(
            s.get("output_gen_force_file")
                .unwrap_or("inverse_dynamics.sto"),
        );
    }
    if let Some(m) = &flags.model {
        job.model = m.clone();
        have_model = true;
    }
    if let Some(c) = &flags.coordinates {
        job.coordinates = c.clone();
        have_coords = true;
    }
    if let Some(e) = &flags.external_loads {
        job.external_loads = Some(e.clone());
    }
    if flags.no_external_loads {
        job.external_loads = None;
    }
    if let Some(v) = flags.lowpass {
        job.settings.lowpass_cutoff_hz = v;
    }
    if let Some(r) = flags.time_range {
        job.settings.time_range = r;
    }
    if let Some(x) = &flags.exclude {
        job.settings.forces_to_exclude = x.clone();
    }
    if flags.setup.is_none() && flags.exclude.is_none() {
        job.settings.forces_to_exclude = vec!["Muscles".into()];
    }
    if !have_model {
        bail!("no model: give --setup SETUP.xml (with <model_file>) or --model MODEL.osim");
    }
    if !have_coords {
        bail!(
            "no coordinates: give --setup SETUP.xml (with <coordinates_file>) or --coordinates Q.mot"
        );
    }
    if flags.exact_splines {
        job.settings.spline_fit = talus_signal::SplineFit::OpenSimSearch;
    }
    job.output = flags.out.clone().unwrap_or(default_out);
    Ok(job)
}

/// Runs a job and returns its output (nothing written).
pub fn compute(job: &IdJob) -> Result<IdOutput> {
    let lm = talus_osim::load_model(&job.model)
        .with_context(|| format!("cannot load model {}", job.model.display()))?;
    let model = &lm.model;
    let coords = talus_io::read_sto(&job.coordinates)
        .with_context(|| format!("cannot read coordinates {}", job.coordinates.display()))?;
    let loads = match &job.external_loads {
        None => talus_trial::Loads::none(),
        Some(x) => {
            let loads = talus_io::read_external_loads(x)
                .with_context(|| format!("cannot read external loads {}", x.display()))?;
            let Some(df) = &loads.datafile else {
                bail!(
                    "{}: <datafile> is missing: talus needs the load data file",
                    x.display()
                )
            };
            let data_path = resolve(x, df);
            let data = talus_io::read_sto(&data_path).with_context(|| {
                format!(
                    "cannot read load data {} (named by {})",
                    data_path.display(),
                    x.display()
                )
            })?;
            talus_tools::id::loads_from_external_loads(
                &loads,
                &data,
                &x.display().to_string(),
                &data_path.display().to_string(),
            )
            .with_context(|| format!("in {}", x.display()))?
        }
    };
    // A progress bar only for long trials on a terminal; short runs finish before it would show.
    let bar = (coords.nrows() > 5000 && std::io::IsTerminal::is_terminal(&std::io::stderr())).then(
        || {
            let pb = indicatif::ProgressBar::new(0);
            pb.set_style(
                indicatif::ProgressStyle::with_template(
                    "inverse dynamics {bar:40} {pos}/{len} frames",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            pb
        },
    );
    let mut report = |done: usize, total: usize| {
        if let Some(pb) = &bar {
            pb.set_length(total as u64);
            pb.set_position(done as u64);
        }
    };
    let input = IdInput {
        coordinates: &coords,
        loads: &loads,
    };
    let out = talus_tools::id::run_with_progress(model, &input, &job.settings, &mut report)
        .with_context(|| format!("inverse dynamics of {}", job.coordinates.display()))?;
    if let Some(pb) = bar {
        pb.finish_and_clear();
    }
    Ok(out)
}

/// The command.
pub fn run(flags: &IdFlags) -> Result<()> {
    let job = job_from(flags)?;
    let start = Instant::now();
    let out = compute(&job)?;
    for w in out.warning_lines() {
        eprintln!("warning: {w}");
    }
    talus_io::write_sto(&job.output, &out.to_table())?;
    eprintln!(
        "inverse dynamics: {} frames x {} coordinates in {:.1} ms -> {}",
        out.time().len(),
        out.generalized_forces.ncols(),
        start.elapsed().as_secs_f64() * 1e3,
        job.output.display()
    );
    Ok(())
}
