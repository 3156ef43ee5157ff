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
use roxmltree::Node;
use talus_io::{Table, read_trc, sto_to_string, write_all_atomic};
use talus_model::{Marker, Model, Vec3};
use talus_tools::ik::CoordinateValue;
use talus_tools::scale::{
    BodyScale, ManualScale, MarkerPair, Measurement, PlacerCoordinateTask, PlacerSettings,
    PoseSolver, ScaleFactors, ScaleInput, ScaleOutput, ScaleSettings, ScalerSettings, ScalingStep,
    kul_foot_measurement,
};
use talus_trial::Markers;

use crate::setup::resolve;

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

fn line_of(doc: &roxmltree::Document, n: Node) -> u32 {
    doc.text_pos_at(n.range().start).row
}

fn child<'a, 'i>(n: Node<'a, 'i>, tag: &str) -> Option<Node<'a, 'i>> {
    n.children().find(|c| c.has_tag_name(tag))
}

fn text<'a>(n: Node<'a, '_>, tag: &str) -> Option<&'a str> {
    child(n, tag)
        .and_then(|c| c.text())
        .map(str::trim)
        .filter(|t| !t.is_empty())
}

/// `objects` children of a set element named `set` under `n`.
fn objects<'a, 'i>(n: Node<'a, 'i>, set: &str) -> Vec<Node<'a, 'i>> {
    child(n, set)
        .and_then(|s| child(s, "objects"))
        .map(|o| o.children().filter(|c| c.is_element()).collect())
        .unwrap_or_default()
}

struct Ctx<'a> {
    path: &'a Path,
    doc: &'a roxmltree::Document<'a>,
}

impl Ctx<'_> {
    fn bad(&self, n: Node, what: &str) -> anyhow::Error {
        anyhow!(
            "{}:{}: <{}>: {what}",
            self.path.display(),
            line_of(self.doc, n),
            n.tag_name().name()
        )
    }
    fn num(&self, n: Node, tag: &str) -> Result<Option<f64>> {
        match child(n, tag) {
            None => Ok(None),
            Some(c) => {
                let t = c.text().unwrap_or("").trim();
                if t.is_empty() {
                    return Ok(None);
                }
                t.parse::<f64>()
                    .map(Some)
                    .map_err(|_| self.bad(c, &format!("'{t}' is not a number")))
            }
        }
    }
    fn nums(&self, n: Node, tag: &str, count: usize) -> Result<Option<Vec<f64>>> {
        match child(n, tag) {
            None => Ok(None),
            Some(c) => {
                let t = c.text().unwrap_or("").trim();
                if t.is_empty() {
                    return Ok(None);
                }
                let v: Vec<f64> = t
                    .split_whitespace()
                    .map(str::parse)
                    .collect::<Result<_, _>>()
                    .map_err(|_| self.bad(c, &format!("'{t}' is not a list of numbers")))?;
                if v.len() != count {
                    return Err(
                        self.bad(c, &format!("expected {count} numbers, found {}", v.len()))
                    );
                }
                Ok(Some(v))
            }
        }
    }
    fn boolean(&self, n: Node, tag: &str, default: bool) -> Result<bool> {
        match text(n, tag) {
            None => Ok(default),
            Some(t) => match t.to_ascii_lowercase().as_str() {
                "true" => Ok(true),
                "false" => Ok(false),
                _ => Err(self.bad(
                    child(n, tag).unwrap_or(n),
                    &format!("'{t}' is not true or false"),
                )),
            },
        }
    }
    /// A file property: `None` for empty or `Unassigned`.
    fn file(&self, n: Node, tag: &str) -> Option<PathBuf> {
        text(n, tag)
            .filter(|t| *t != "Unassigned")
            .map(|t| resolve(self.path, t))
    }
}

/// Reads a ScaleTool setup.
///
/// # Errors
/// Unreadable file, invalid XML, a missing `<ScaleTool>` or `model_file`, malformed numbers or
/// booleans (each message names the file, line and element).
pub fn read_setup(path: &Path) -> Result<ScaleJob> {
    let text_s = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read setup {}", path.display()))?;
    let doc = roxmltree::Document::parse(&text_s)
        .map_err(|e| anyhow!("{}: not valid XML: {e}", path.display()))?;
    let cx = Ctx { path, doc: &doc };
    let root = doc.root_element();
    let tool = if root.has_tag_name("ScaleTool") {
        root
    } else {
        child(root, "ScaleTool")
            .ok_or_else(|| anyhow!("{}: no <ScaleTool> element", path.display()))?
    };
    let name = tool.attribute("name").unwrap_or("").to_string();
    let mass = cx.num(tool, "mass")?.unwrap_or(-1.0);
    let gmm =
        child(tool, "GenericModelMaker").ok_or_else(|| cx.bad(tool, "no <GenericModelMaker>"))?;
    let model_file = cx
        .file(gmm, "model_file")
        .ok_or_else(|| cx.bad(gmm, "no <model_file>"))?;
    let marker_set_file = cx.file(gmm, "marker_set_file");
    // ---- ModelScaler ----
    let mut scaler = None;
    let (mut scaler_marker_file, mut out_scaled_model, mut out_scale_set) = (None, None, None);
    if let Some(ms) = child(tool, "ModelScaler")
        && cx.boolean(ms, "apply", true)?
    {
        let mut order = Vec::new();
        for w in text(ms, "scaling_order").unwrap_or("").split_whitespace() {
            order.push(match w {
                "measurements" => ScalingStep::Measurements,
                "manualScale" => ScalingStep::ManualScale,
                _ => {
                    return Err(cx.bad(
                        child(ms, "scaling_order").unwrap_or(ms),
                        &format!("unrecognized '{w}' (expecting 'measurements' or 'manualScale')"),
                    ));
                }
            });
        }
        let mut measurements = Vec::new();
        for m in objects(ms, "MeasurementSet") {
            let mname = m.attribute("name").unwrap_or("").to_string();
            let mut pairs = Vec::new();
            for p in objects(m, "MarkerPairSet") {
                let names: Vec<&str> = text(p, "markers")
                    .unwrap_or("")
                    .split_whitespace()
                    .collect();
                match names.as_slice() {
                    [a, b] => pairs.push(MarkerPair {
                        first: (*a).into(),
                        second: (*b).into(),
                    }),
                    _ => {
                        return Err(cx.bad(
                            p,
                            &format!(
                                "Measurement '{mname}': <markers> must name two markers, found {}",
                                names.len()
                            ),
                        ));
                    }
                }
            }
            let mut bodies = Vec::new();
            for b in objects(m, "BodyScaleSet") {
                let mut axes = [false; 3];
                for a in text(b, "axes").unwrap_or("").split_whitespace() {
                    match a {
                        "x" | "X" => axes[0] = true,
                        "y" | "Y" => axes[1] = true,
                        "z" | "Z" => axes[2] = true,
                        _ => return Err(cx.bad(b, &format!("axis '{a}' is not X, Y or Z"))),
                    }
                }
                bodies.push(BodyScale {
                    body: b.attribute("name").unwrap_or("").into(),
                    axes,
                });
            }
            measurements.push(Measurement {
                name: mname,
                apply: cx.boolean(m, "apply", true)?,
                pairs,
                bodies,
                line: line_of(&doc, m),
            });
        }
        let mut manual_scales = Vec::new();
        for s in objects(ms, "ScaleSet") {
            let f = cx.nums(s, "scales", 3)?.unwrap_or(vec![1.0; 3]);
            manual_scales.push(ManualScale {
                segment: text(s, "segment").unwrap_or("").into(),
                factors: [f[0], f[1], f[2]],
                apply: cx.boolean(s, "apply", true)?,
            });
        }
        let tr = cx.nums(ms, "time_range", 2)?.unwrap_or(vec![-1.0, -1.0]);
        scaler_marker_file = cx.file(ms, "marker_file");
        out_scaled_model = cx.file(ms, "output_model_file");
        out_scale_set = cx.file(ms, "output_scale_file");
        scaler = Some(ScalerSettings {
            scaling_order: order,
            measurements,
            manual_scales,
            time_range: (tr[0], tr[1]),
            preserve_mass_distribution: cx.boolean(ms, "preserve_mass_distribution", false)?,
        });
    }
    // ---- MarkerPlacer ----
    let mut placer = None;
    let (mut placer_marker_file, mut out_placed_model, mut out_motion) = (None, None, None);
    if let Some(mp) = child(tool, "MarkerPlacer")
        && cx.boolean(mp, "apply", true)?
    {
        let mut marker_tasks = Vec::new();
        let mut coordinate_tasks = Vec::new();
        for t in objects(mp, "IKTaskSet") {
            if !cx.boolean(t, "apply", true)? {
                continue;
            }
            let tname = t.attribute("name").unwrap_or("").to_string();
            let weight = cx.num(t, "weight")?.unwrap_or(0.0);
            match t.tag_name().name() {
                "IKMarkerTask" => marker_tasks.push((tname, weight)),
                "IKCoordinateTask" => {
                    let value = match text(t, "value_type").unwrap_or("default_value") {
                        "default_value" => CoordinateValue::DefaultValue,
                        "manual_value" => {
                            CoordinateValue::Manual(cx.num(t, "value")?.unwrap_or(0.0))
                        }
                        "from_file" => CoordinateValue::FromFile,
                        other => {
                            return Err(cx.bad(t, &format!("unknown value_type '{other}'")));
                        }
                    };
                    coordinate_tasks.push(PlacerCoordinateTask {
                        name: tname,
                        weight,
                        value,
                    });
                }
                other => return Err(cx.bad(t, &format!("unknown IK task type '{other}'"))),
            }
        }
        if let Some(cf) = cx.file(mp, "coordinate_file") {
            bail!(
                "{}: MarkerPlacer <coordinate_file> {} is not supported by talus scale",
                path.display(),
                cf.display()
            );
        }
        let tr = cx.nums(mp, "time_range", 2)?.unwrap_or(vec![-1.0, -1.0]);
        placer_marker_file = cx.file(mp, "marker_file");
        out_placed_model = cx.file(mp, "output_model_file");
        out_motion = cx.file(mp, "output_motion_file");
        placer = Some(PlacerSettings {
            marker_tasks,
            coordinate_tasks,
            time_range: (tr[0], tr[1]),
            max_marker_movement: cx.num(mp, "max_marker_movement")?.unwrap_or(-1.0),
            move_markers: cx.boolean(mp, "move_model_markers", true)?,
            pose_solver: PoseSolver::OpenSim,
        });
    }
    let out_marker_errors = out_motion
        .as_ref()
        .map(|m| sibling(m, "_marker_errors.sto"));
    Ok(ScaleJob {
        name,
        model_file,
        marker_set_file,
        scaler_marker_file,
        placer_marker_file,
        settings: ScaleSettings {
            subject_mass: mass,
            model_name: None,
            scaler,
            placer,
        },
        out_scaled_model,
        out_scale_set,
        out_placed_model,
        out_motion,
        out_marker_errors,
    })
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
    let text_s = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read marker set {}", path.display()))?;
    let doc = roxmltree::Document::parse(&text_s)
        .map_err(|e| anyhow!("{}: not valid XML: {e}", path.display()))?;
    let cx = Ctx { path, doc: &doc };
    let root = doc.root_element();
    let set = if root.has_tag_name("MarkerSet") {
        Some(root)
    } else {
        child(root, "MarkerSet")
    }
    .ok_or_else(|| anyhow!("{}: no <MarkerSet> element", path.display()))?;
    let mut out = Vec::new();
    for m in child(set, "objects")
        .into_iter()
        .flat_map(|o| o.children().filter(|c| c.has_tag_name("Marker")))
    {
        let name = m.attribute("name").unwrap_or("").to_string();
        let body = match (text(m, "body"), text(m, "socket_parent_frame")) {
            (Some(b), _) => b.to_string(),
            (None, Some(f)) => f.rsplit('/').next().unwrap_or(f).to_string(),
            (None, None) => return Err(cx.bad(m, &format!("marker '{name}' names no body"))),
        };
        let loc = cx.nums(m, "location", 3)?.unwrap_or(vec![0.0; 3]);
        out.push((
            name,
            body,
            Vec3::new(loc[0], loc[1], loc[2]),
            cx.boolean(m, "fixed", false)?,
        ));
    }
    Ok(out)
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

/// Loads the inputs of a job and runs the scale tool (no file is written).
///
/// # Errors
/// Unreadable inputs or any [`talus_tools::ToolError`], prefixed with the setup path.
pub fn compute(
    job: &ScaleJob,
    setup: &Path,
    uniform_foot: bool,
) -> Result<(ScaleOutput, Vec<String>)> {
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
        let model = talus_osim::load_model(&job.model_file)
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
    let (marker_set, trc_s) = others;
    let (marker_set, trc_s) = (marker_set?, trc_s?);
    let mut model = loaded.model;
    if let (Some(ms), Some(set)) = (&job.marker_set_file, &marker_set) {
        model = update_marker_set(&model, set, ms)?;
    }
    let mut settings = job.settings.clone();
    if uniform_foot {
        let sc = settings
            .scaler
            .as_mut()
            .ok_or_else(|| anyhow!("--uniform-foot needs an applied ModelScaler in the setup"))?;
        for side in ['r', 'l'] {
            let m = kul_foot_measurement(side);
            if m.bodies.iter().all(|b| model.find_body(&b.body).is_some()) {
                sc.measurements.push(m);
            }
        }
        if !sc.scaling_order.contains(&ScalingStep::Measurements) {
            sc.scaling_order.insert(0, ScalingStep::Measurements);
        }
    }
    let trc_p_own = if job.placer_marker_file == job.scaler_marker_file {
        None
    } else {
        read(&job.placer_marker_file)?
    };
    let trc_p = if job.placer_marker_file == job.scaler_marker_file {
        trc_s.as_ref()
    } else {
        trc_p_own.as_ref()
    };
    if !job.name.is_empty() {
        settings.model_name = Some(job.name.clone());
    }
    let input = ScaleInput {
        static_trial: trc_s.as_ref(),
        placer_trial: trc_p,
    };
    let out = talus_tools::scale::run(&model, &input, &settings)
        .map_err(|e| anyhow!("{}: {e}", setup.display()))?;
    let mut warnings: Vec<String> = loaded.warnings.iter().map(|w| w.to_string()).collect();
    warnings.extend(out.warning_lines());
    Ok((out, warnings))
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

/// Runs `talus scale`.
///
/// # Errors
/// Any input or computation error; nothing is written then.
pub fn run(flags: &ScaleFlags) -> Result<()> {
    let done = execute(flags)?;
    let (out, files, elapsed) = (&done.output, &done.written, done.elapsed);
    for w in &done.warnings {
        eprintln!("warning: {w}");
    }
    print_summary(out, files, elapsed);
    Ok(())
}

/// What [`execute`] did.
#[derive(Debug)]
pub struct ScaleRun {
    /// The scaled (and placed) model and the figures.
    pub output: ScaleOutput,
    /// Warnings, in the order they arose.
    pub warnings: Vec<String>,
    /// The files written.
    pub written: Vec<PathBuf>,
    /// Time to read the setup and compute (before rendering and writing).
    pub elapsed: std::time::Duration,
}

/// The whole `talus scale` job without the terminal: reads the setup, scales, places the
/// markers and writes every output (all or none). [`run`] prints around it.
///
/// # Errors
/// A message naming the setup element or file that failed; nothing written then.
pub fn execute(flags: &ScaleFlags) -> Result<ScaleRun> {
    let t_start = Instant::now();
    let mut job = read_setup(&flags.setup)?;
    redirect(&mut job, flags);
    if flags.converged
        && let Some(p) = job.settings.placer.as_mut()
    {
        p.pose_solver = PoseSolver::Converged;
    }
    let (out, warnings) = compute(&job, &flags.setup, flags.uniform_foot)?;
    let elapsed = t_start.elapsed();
    // ---- render everything (the two models side by side), then write all or nothing ----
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
    let mut files: Vec<(PathBuf, String)> = Vec::new();
    if let (Some(p), Some(text)) = (&job.out_scaled_model, scaled_text) {
        files.push((p.clone(), text));
    }
    if let Some(p) = &job.out_scale_set {
        files.push((p.clone(), scale_set_xml(&out.factors.factors)));
    }
    if let Some(pl) = &out.placement {
        if let (Some(p), Some(text)) = (&job.out_placed_model, placed_text) {
            files.push((p.clone(), text));
        }
        if let Some(p) = &job.out_motion {
            files.push((
                p.clone(),
                sto_to_string(&static_pose_table(&pl.model, &pl.q, pl.time)),
            ));
        }
        if let Some(p) = &job.out_marker_errors {
            files.push((
                p.clone(),
                sto_to_string(&marker_error_table(&pl.marker_errors, pl.time)),
            ));
        }
    }
    for (p, _) in &files {
        if let Some(d) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(d).with_context(|| format!("cannot create {}", d.display()))?;
        }
    }
    let refs: Vec<(&Path, &[u8])> = files
        .iter()
        .map(|(p, t)| (p.as_path(), t.as_bytes()))
        .collect();
    write_all_atomic(&refs).context("cannot write the outputs (none was written)")?;
    Ok(ScaleRun {
        output: out,
        warnings,
        written: files.into_iter().map(|(p, _)| p).collect(),
        elapsed,
    })
}

fn print_summary(out: &ScaleOutput, files: &[PathBuf], elapsed: std::time::Duration) {
    println!(
        "scaled '{}' in {:.1} ms",
        out.model().name,
        elapsed.as_secs_f64() * 1e3
    );
    for m in &out.factors.measurements {
        println!("  measurement {:<16} factor {:.6}", m.name, m.factor);
    }
    if let Some(pl) = &out.placement {
        let e: Vec<f64> = pl
            .marker_errors
            .iter()
            .map(|e| e.1)
            .filter(|e| e.is_finite())
            .collect();
        let rms = (e.iter().map(|x| x * x).sum::<f64>() / e.len().max(1) as f64).sqrt();
        let max = e.iter().copied().fold(0.0, f64::max);
        println!(
            "  static pose at t = {} s: marker RMS {:.2} mm, max {:.2} mm, {} markers moved",
            pl.time,
            rms * 1e3,
            max * 1e3,
            pl.moved.len()
        );
    }
    for p in files {
        println!("  wrote {}", p.display());
    }
}
