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

use crate::setup::resolve;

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
    /// Inter-marker-distance weights (thesis 3.4.1) on every body with two or more markers.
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
}

/// Everything a run needs, after merging setup and flags.
#[derive(Debug, Clone)]
pub struct IkJob {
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
}

fn child_text<'a>(n: roxmltree::Node<'a, 'a>, tag: &str) -> Option<&'a str> {
    n.children()
        .find(|c| c.has_tag_name(tag))
        .and_then(|c| c.text())
        .map(str::trim)
}

fn line_of(doc: &roxmltree::Document, n: roxmltree::Node) -> u32 {
    doc.text_pos_at(n.range().start).row
}

/// Reads the tasks of an IKTaskSet element (marker and coordinate tasks with `apply` true).
/// Returns the spec and the names of `from_file` coordinate tasks.
fn read_task_set(
    doc: &roxmltree::Document,
    set: roxmltree::Node,
    path: &Path,
) -> Result<(TaskSpec, Vec<String>)> {
    let mut markers = Vec::new();
    let mut coordinates = Vec::new();
    let mut from_file = Vec::new();
    for t in set.descendants().filter(|n| n.is_element()) {
        let kind = t.tag_name().name();
        if kind != "IKMarkerTask" && kind != "IKCoordinateTask" {
            continue;
        }
        let line = line_of(doc, t);
        let name = t
            .attribute("name")
            .ok_or_else(|| anyhow!("{}:{line}: <{kind}> has no name", path.display()))?
            .to_string();
        let apply = child_text(t, "apply").unwrap_or("true");
        if apply.eq_ignore_ascii_case("false") {
            continue;
        }
        let weight = match child_text(t, "weight") {
            None | Some("") => 1.0,
            Some(w) => w.parse::<f64>().map_err(|_| {
                anyhow!(
                    "{}:{line}: <{kind} name=\"{name}\"> <weight>: '{w}' is not a number",
                    path.display()
                )
            })?,
        };
        if kind == "IKMarkerTask" {
            markers.push((name, weight));
        } else {
            let vt = child_text(t, "value_type").unwrap_or("default_value");
            let value = match vt {
                "default_value" | "" => CoordinateValue::DefaultValue,
                "manual_value" => {
                    let v = child_text(t, "value").unwrap_or("0");
                    CoordinateValue::Manual(v.parse::<f64>().map_err(|_| {
                        anyhow!(
                            "{}:{line}: <IKCoordinateTask name=\"{name}\"> <value>: '{v}' is not a number",
                            path.display()
                        )
                    })?)
                }
                "from_file" => {
                    from_file.push(name.clone());
                    CoordinateValue::FromFile
                }
                other => bail!(
                    "{}:{line}: <IKCoordinateTask name=\"{name}\"> <value_type>: '{other}', expected default_value, manual_value or from_file",
                    path.display()
                ),
            };
            coordinates.push(CoordinateTaskSpec {
                name,
                weight,
                value,
            });
        }
    }
    Ok((
        TaskSpec {
            markers: Some(markers),
            coordinates,
        },
        from_file,
    ))
}

/// Reads the tasks of an IK setup, or of a file holding an IKTaskSet.
pub fn read_tasks(path: &Path) -> Result<(TaskSpec, Vec<String>)> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let doc = roxmltree::Document::parse(&text)
        .map_err(|e| anyhow!("{}: not valid XML: {e}", path.display()))?;
    let Some(set) = doc.descendants().find(|n| n.has_tag_name("IKTaskSet")) else {
        bail!("{}: no <IKTaskSet> element", path.display());
    };
    if let Some(f) = set.attribute("file") {
        let inner = resolve(path, f);
        return read_tasks(&inner)
            .with_context(|| format!("IKTaskSet file named by {}", path.display()));
    }
    read_task_set(&doc, set, path)
}

/// Marker weights from a file: an IKTaskSet XML, or text lines `name weight` (`#` comments).
pub fn read_weight_file(path: &Path) -> Result<Vec<(String, f64)>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read weights {}", path.display()))?;
    if text.trim_start().starts_with('<') {
        let (spec, _) = read_tasks(path)?;
        return Ok(spec.markers.unwrap_or_default());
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

/// Merges setup and flags (flags win).
pub fn job_from(flags: &IkFlags) -> Result<IkJob> {
    let mut model = None;
    let mut markers = None;
    let mut coordinates = None;
    let mut tasks = TaskSpec::default();
    let mut from_file = Vec::new();
    let mut time_range = (f64::NEG_INFINITY, f64::INFINITY);
    let mut outs: Option<(PathBuf, PathBuf, PathBuf, PathBuf)> = None;
    if let Some(sp) = &flags.setup {
        let s = crate::setup::Setup::read(sp, "InverseKinematicsTool")?;
        model = s.path_of("model_file");
        markers = s.path_of("marker_file");
        coordinates = s
            .get("coordinate_file")
            .filter(|v| *v != "Unassigned")
            .map(|v| resolve(sp, v));
        if let Some(r) = s.pair("time_range")? {
            time_range = r;
        }
        let (t, ff) = read_tasks(sp)?;
        tasks = t;
        from_file = ff;
        let dir = s
            .get("results_directory")
            .map(|d| resolve(sp, d))
            .unwrap_or_else(|| sp.parent().unwrap_or(Path::new(".")).to_path_buf());
        let name = if s.name.is_empty() { "ik" } else { &s.name };
        let mot = s
            .path_of("output_motion_file")
            .filter(|p| !p.as_os_str().is_empty() && !p.ends_with("Unassigned"))
            .unwrap_or_else(|| dir.join(format!("{name}_ik.mot")));
        outs = Some((
            mot,
            dir.join(format!("{name}_ik_marker_errors.sto")),
            dir.join(format!("{name}_ik_diagnostics.tsv")),
            dir.join(format!("{name}_ik_states.sto")),
        ));
    }
    if let Some(m) = &flags.model {
        model = Some(m.clone());
    }
    if let Some(m) = &flags.markers {
        markers = Some(m.clone());
    }
    if let Some(c) = &flags.coordinates {
        coordinates = Some(c.clone());
    }
    if let Some(r) = flags.time_range {
        time_range = r;
    }
    let model = model.ok_or_else(|| {
        anyhow!("no model: give --setup SETUP.xml (with <model_file>) or --model MODEL.osim")
    })?;
    let markers = markers.ok_or_else(|| {
        anyhow!("no markers: give --setup SETUP.xml (with <marker_file>) or --markers TRIAL.trc")
    })?;
    if !from_file.is_empty() && coordinates.is_none() {
        bail!(
            "coordinate task(s) {} use value_type from_file, but no coordinate_file is given (setup or --coordinates)",
            from_file.join(", ")
        );
    }
    let (out_motion, out_errors, out_diagnostics, out_states) = match &flags.out {
        Some(o) => (
            o.clone(),
            sibling(o, "_marker_errors.sto"),
            sibling(o, "_diagnostics.tsv"),
            sibling(o, "_states.sto"),
        ),
        None => outs.unwrap_or_else(|| {
            let o = sibling(&markers, "_ik.mot");
            (
                o.clone(),
                sibling(&o, "_marker_errors.sto"),
                sibling(&o, "_diagnostics.tsv"),
                sibling(&o, "_states.sto"),
            )
        }),
    };
    Ok(IkJob {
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
        out_motion,
        out_errors,
        out_diagnostics,
        out_states,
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

/// Runs a job (nothing written). `show_progress` draws a progress bar on a terminal.
pub fn compute(job: &IkJob, show_progress: bool) -> Result<IkResult> {
    let lm = talus_osim::load_model(&job.model)
        .with_context(|| format!("cannot load model {}", job.model.display()))?;
    let model = &lm.model;
    let trc = talus_io::read_trc(&job.markers)
        .with_context(|| format!("cannot read markers {}", job.markers.display()))?;
    let markers = trc
        .to_markers(&job.markers.display().to_string())
        .with_context(|| format!("cannot read markers {}", job.markers.display()))?;
    let mut spec = job.tasks.clone();
    if let Weights::File(f) = &job.weights {
        let w = read_weight_file(f)?;
        spec.markers = Some(w);
    }
    let table = if job.from_file.is_empty() {
        None
    } else {
        let cpath = job
            .coordinates
            .as_ref()
            .ok_or_else(|| anyhow!("no coordinate file"))?;
        Some(
            talus_io::read_sto(cpath)
                .with_context(|| format!("cannot read coordinates {}", cpath.display()))?,
        )
    };
    let mut settings = IkSettings {
        method: match job.method {
            Method::Frame => IkMethod::Frame,
            Method::Kalman => IkMethod::Kalman,
        },
        tasks: spec,
        weights: if job.weights == Weights::Auto {
            MarkerWeights::Imd(ImdWeightSettings::default())
        } else {
            MarkerWeights::Tasks
        },
        time_range: job.time_range,
        ..IkSettings::default()
    };
    if let Some(v) = job.marker_noise {
        settings.kalman.marker_noise = v;
    }
    if let Some(v) = job.jerk_noise {
        settings.kalman.jerk_noise_rotational = v;
        settings.kalman.jerk_noise_translational = v * 1e-2;
    }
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
    let input = IkInput {
        markers: &markers,
        coordinates: table.as_ref(),
    };
    let ik = talus_tools::ik::run_with_progress(model, &input, &settings, &mut report)
        .with_context(|| {
            format!(
                "tasks for {} on {}",
                job.markers.display(),
                job.model.display()
            )
        })?;
    if let Some(pb) = bar {
        pb.finish_and_clear();
    }
    let weights = ik
        .marker_names
        .iter()
        .cloned()
        .zip(ik.marker_weights.iter().copied())
        .collect();
    Ok(IkResult { ik, weights })
}

/// Writes the outputs of a run (atomically).
pub fn write(job: &IkJob, res: &IkResult) -> Result<()> {
    for p in [&job.out_motion, &job.out_errors, &job.out_diagnostics] {
        if let Some(d) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(d)
                .with_context(|| format!("cannot create folder {}", d.display()))?;
        }
    }
    talus_io::write_sto(&job.out_motion, &res.ik.motion_table())
        .with_context(|| format!("cannot write {}", job.out_motion.display()))?;
    talus_io::write_sto(&job.out_errors, &res.ik.marker_error_table())
        .with_context(|| format!("cannot write {}", job.out_errors.display()))?;
    talus_io::write_atomic(&job.out_diagnostics, res.ik.diagnostics_text().as_bytes())
        .with_context(|| format!("cannot write {}", job.out_diagnostics.display()))?;
    if let Some(states) = res.ik.states_table() {
        talus_io::write_sto(&job.out_states, &states)
            .with_context(|| format!("cannot write {}", job.out_states.display()))?;
    }
    Ok(())
}

/// The command.
pub fn run(flags: &IkFlags) -> Result<()> {
    let job = job_from(flags)?;
    let start = Instant::now();
    let res = compute(&job, true)?;
    let secs = start.elapsed().as_secs_f64();
    for w in res.ik.warning_lines() {
        eprintln!("warning: {w}");
    }
    write(&job, &res)?;
    let n = res.ik.nframes();
    let worst = res
        .ik
        .per_frame
        .iter()
        .filter(|d| d.worst.is_some())
        .max_by(|a, b| a.max.total_cmp(&b.max));
    let rms_mean = res.ik.per_frame.iter().map(|d| d.rms).sum::<f64>() / n.max(1) as f64;
    eprintln!(
        "inverse kinematics ({}): {n} frames in {:.1} ms; marker error RMS {:.1} mm (mean over frames){}",
        match job.method {
            Method::Frame => "per frame",
            Method::Kalman => "Kalman smoother",
        },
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
    );
    eprintln!(
        "-> {}\n-> {}\n-> {}{}",
        job.out_motion.display(),
        job.out_errors.display(),
        job.out_diagnostics.display(),
        if job.method == Method::Kalman {
            format!("\n-> {}", job.out_states.display())
        } else {
            String::new()
        }
    );
    Ok(())
}
