//! `talus pressure info|contacts` and `talus grf split`: plantar-pressure recordings
//! (talus-pressure), their foot contacts, and the force plate's load split over the four foot
//! segments in contact with the floor.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow};
use serde_json::json;
use talus_pressure::contacts::Contacts;
use talus_pressure::picture::{Panel, contacts_png, contacts_svg};
use talus_pressure::regions::{Regions, SEGMENTS, footprint_landmarks, read_points};
use talus_pressure::split::{Registration, SegmentSplit, contact_pressure, segment_pressure};
use talus_pressure::{
    Contact, ContactSettings, Landmarks, PlateLoad, PlatePose, PlateSettings, Recording,
    RegionRule, Side, Unit, find_contacts, split_contact,
};
use talus_trial::Table;

use crate::plan::{FilePlan, Outputs, usage};
use crate::report::{Global, Summary};
use crate::values::{finite, positive};
use clap::Subcommand;

/// The plate flags every pressure command takes.
#[derive(Debug, Clone, Default)]
pub struct PlateFlags {
    /// `--pitch DX DY`, mm.
    pub pitch: Option<Vec<f64>>,
    /// `--unit`.
    pub unit: Option<String>,
    /// `--rate`, Hz.
    pub rate: Option<f64>,
    /// `--threshold`: a sensor is loaded above this value.
    pub threshold: f64,
    /// `--link`: sensors this far apart (rows and columns) stay in one contact.
    pub link: usize,
    /// `--plate`: the plate file the settings came from (an input of the command).
    pub file: Option<PathBuf>,
}

/// A plate file (`--plate PLATE.toml`): the settings a recording does not hold, for a plate
/// used in many trials. Every key optional; a flag given on the command line wins.
///
/// ```toml
/// pitch_mm = [7.62, 5.08]   # sensor pitch along rows (x) and columns (y)
/// unit = "N"                # N (per sensor), N/cm2 or kPa
/// rate_hz = 126.0           # frame rate (Zebris files; checked against the file's times)
/// threshold = 0.0           # a sensor is loaded above this (the file's unit)
/// link = 3                  # loaded sensors this far apart stay in one contact
/// ```
#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct PlateFile {
    pitch_mm: Option<[f64; 2]>,
    unit: Option<String>,
    rate_hz: Option<f64>,
    threshold: Option<f64>,
    link: Option<usize>,
}

impl PlateFile {
    /// Reads and checks `path`: a TOML error names the file, line and column; a pitch or rate
    /// that is not a positive finite number, or a threshold that is not finite, names the key.
    fn read(path: &Path) -> Result<PlateFile> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| anyhow::anyhow!("cannot read plate file {}: {e}", path.display()))?;
        let pf: PlateFile = toml::from_str(&text).map_err(|e| {
            let at = e.span().map_or(String::new(), |sp| {
                let line = text[..sp.start].matches('\n').count() + 1;
                let col = sp.start - text[..sp.start].rfind('\n').map_or(0, |i| i + 1) + 1;
                format!(":{line}:{col}")
            });
            anyhow::anyhow!("{}{at}: {}", path.display(), e.message())
        })?;
        let bad = |key: &str, v: f64| {
            anyhow::anyhow!(
                "{}: {key} = {v}: not a positive finite number",
                path.display()
            )
        };
        for (key, v) in pf
            .pitch_mm
            .iter()
            .flatten()
            .map(|v| ("pitch_mm", *v))
            .chain(pf.rate_hz.map(|v| ("rate_hz", v)))
        {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(key, v));
            }
        }
        if let Some(t) = pf.threshold
            && !t.is_finite()
        {
            return Err(anyhow::anyhow!(
                "{}: threshold = {t}: not finite",
                path.display()
            ));
        }
        Ok(pf)
    }
}

impl PlateFlags {
    /// The reader's settings.
    ///
    /// # Errors
    /// A usage error for an unknown unit.
    pub fn settings(&self) -> Result<PlateSettings> {
        let unit = match &self.unit {
            Some(u) => Some(
                Unit::parse(u).ok_or_else(|| usage(format!("--unit {u}: give N, N/cm2 or kPa")))?,
            ),
            None => None,
        };
        Ok(PlateSettings {
            pitch_mm: self.pitch.as_ref().map(|p| [p[0], p[1]]),
            unit,
            rate_hz: self.rate,
        })
    }

    fn contact_settings(&self) -> ContactSettings {
        ContactSettings {
            threshold: self.threshold,
            link: self.link,
            ..ContactSettings::default()
        }
    }
}

/// Reads the recording; a missing or disagreeing plate setting is a usage error (exit 2).
fn read(file: &Path, plate: &PlateFlags) -> Result<Recording> {
    match talus_pressure::read_file(file, &plate.settings()?) {
        Ok(r) => Ok(r),
        Err(e @ talus_pressure::PressureError::Settings { .. }) => Err(usage(e.to_string())),
        Err(e) => Err(anyhow::Error::new(e).context("reading the pressure recording")),
    }
}

/// What the plate settings were (echoed in every output).
fn settings_line(rec: &Recording) -> String {
    format!(
        "{} grid {} x {} sensors, pitch {} x {} mm, unit {}, {} frames at {:.3} Hz",
        rec.format.name(),
        rec.rows,
        rec.cols,
        rec.pitch[0] * 1e3,
        rec.pitch[1] * 1e3,
        rec.unit,
        rec.nframes(),
        rec.rate_hz().unwrap_or(f64::NAN)
    )
}

/// `talus pressure info FILE`: what a pressure recording holds. Writes nothing.
///
/// # Errors
/// The file cannot be read or is malformed (naming line and frame).
pub fn info(file: &Path, plate: &PlateFlags, as_json: bool) -> Result<()> {
    let mut p = FilePlan::new();
    p.input("pressure recording", file);
    if let Some(pf) = &plate.file {
        p.input("plate file", pf);
    }
    p.check(false)?;
    let rec = read(file, plate)?;
    let totals: Vec<f64> = (0..rec.nframes()).map(|f| rec.total_force(f)).collect();
    let (peak_frame, peak_force) = totals
        .iter()
        .copied()
        .enumerate()
        .fold((0, 0.0), |a, (f, v)| if v > a.1 { (f, v) } else { a });
    let peak_value = rec.values.iter().copied().fold(0.0, f64::max);
    let v = json!({
        "file": file.display().to_string(),
        "format": rec.format.name(),
        "frames": rec.nframes(),
        "rate_hz": rec.rate_hz(),
        "time_range_s": [rec.times[0], rec.times[rec.nframes() - 1]],
        "rows": rec.rows,
        "cols": rec.cols,
        "pitch_mm": [rec.pitch[0] * 1e3, rec.pitch[1] * 1e3],
        "unit": rec.unit.name(),
        "sensor_area_cm2": rec.sensor_area() * 1e4,
        "peak_value": peak_value,
        "peak_total_force_n": peak_force,
        "peak_total_force_frame": peak_frame,
    });
    if as_json {
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("{}", talus_text::printable(&file.display().to_string()));
        println!("  {}", settings_line(&rec));
        println!(
            "  time {:.4} to {:.4} s; sensor area {:.4} cm2",
            rec.times[0],
            rec.times[rec.nframes() - 1],
            rec.sensor_area() * 1e4
        );
        println!(
            "  peak value {peak_value} {}; peak total force {peak_force:.1} N at frame {peak_frame}",
            rec.unit
        );
    }
    Ok(())
}

/// The footprint regions of a contact, if its footprint gives landmarks that make a foot.
fn footprint_regions(rec: &Recording, c: &Contact, threshold: f64) -> Result<Regions> {
    let lm = footprint_landmarks(rec, c, threshold)?;
    Ok(Regions::new(lm, RegionRule::default())?)
}

fn mm(p: [f64; 2]) -> [f64; 2] {
    [(p[0] * 1e4).round() / 10.0, (p[1] * 1e4).round() / 10.0]
}

fn landmarks_json(lm: &Landmarks) -> serde_json::Value {
    json!({
        "calcaneus": mm(lm.calcaneus),
        "met5": mm(lm.met5),
        "met1": mm(lm.met1),
        "toes": mm(lm.toes),
    })
}

fn contact_json(
    rec: &Recording,
    k: usize,
    c: &Contact,
    regions: Option<&Regions>,
) -> serde_json::Value {
    json!({
        "index": k,
        "first_frame": c.first_frame,
        "last_frame": c.last_frame,
        "first_time_s": rec.times[c.first_frame],
        "last_time_s": rec.times[c.last_frame],
        "side": c.side.name(),
        "side_from": c.side_from,
        "partial": c.partial,
        "touches_border": c.touches_border,
        "peak_force_n": c.peak_force(),
        "sensors": c.sensors,
        "footprint_length_mm": c.axis.length * 1e3,
        "heel_mm": mm(c.axis.heel),
        "direction": c.axis.direction,
        "midfoot_lateral_offset_mm": c.axis.lateral_offset * 1e3,
        "footprint_landmarks_mm": regions.map(|r| landmarks_json(&r.landmarks)),
        // Per frame from first_frame to last_frame: total force and centre of pressure
        // (null where the contact has no force in that frame).
        "force_n": c.force.iter().map(|f| (f * 1e3).round() / 1e3).collect::<Vec<_>>(),
        "cop_mm": c
            .cop
            .iter()
            .map(|p| p[0].is_finite().then(|| mm(*p)))
            .collect::<Vec<_>>(),
    })
}

/// Applies `--sides` (one per contact, in order) to the contacts.
fn override_sides(cs: &mut Contacts, sides: &[String]) -> Result<()> {
    if sides.len() != cs.contacts.len() {
        return Err(anyhow!(
            "--sides gives {} sides for {} contacts",
            sides.len(),
            cs.contacts.len()
        ));
    }
    for (c, s) in cs.contacts.iter_mut().zip(sides) {
        c.side =
            Side::parse(s).ok_or_else(|| usage(format!("--sides: '{s}' is not left or right")))?;
        c.side_from = "given";
    }
    Ok(())
}

/// `talus pressure contacts FILE [--out DIR]`: the foot contacts, as a table (or a JSON array
/// with `--json`), and with `--out` `DIR/contacts.svg` and `DIR/contacts.png`: each
/// contact's peak-pressure image with its footprint landmarks and region borders.
///
/// # Errors
/// As [`info`]; a refused output (usage error) or one that cannot be written.
pub fn contacts(
    file: &Path,
    plate: &PlateFlags,
    sides: Option<&[String]>,
    out: Option<&Path>,
    g: Global,
) -> Result<Option<Summary>> {
    let mut sum = Summary::new("pressure contacts");
    sum.files.input("pressure recording", file);
    if let Some(pf) = &plate.file {
        sum.files.input("plate file", pf);
    }
    let pictures = out.map(|d| (d.join("contacts.svg"), d.join("contacts.png")));
    if let Some((svg, png)) = &pictures {
        sum.files.output("peak pictures (SVG)", svg);
        sum.files.output("peak pictures (PNG)", png);
    }
    sum.files.check(g.force)?;
    if g.dry_run {
        return Ok(Some(sum));
    }
    let rec = read(file, plate)?;
    let mut cs = find_contacts(&rec, &plate.contact_settings());
    if let Some(s) = sides {
        override_sides(&mut cs, s)?;
    }
    let regions: Vec<Option<Regions>> = cs
        .contacts
        .iter()
        .map(|c| footprint_regions(&rec, c, plate.threshold).ok())
        .collect();
    if let Some((svg, png)) = &pictures {
        let panels: Vec<Panel> = cs
            .contacts
            .iter()
            .zip(&regions)
            .enumerate()
            .map(|(k, (c, r))| (c, r.as_ref(), format!("contact {k}")))
            .collect();
        let mut w = Outputs::new(&sum.files)?;
        let head = format!("{}; {}", file.display(), settings_line(&rec));
        let text = contacts_svg(&rec, &panels).replacen(
            "<rect",
            &format!("<desc>{}</desc>\n<rect", xml_escape(&head)),
            1,
        );
        w.xml(svg, &text)?;
        w.bytes(
            png,
            &contacts_png(&rec, &panels).context("encoding the PNG")?,
        )?;
        sum.written = w.commit()?;
    }
    let list: Vec<serde_json::Value> = cs
        .contacts
        .iter()
        .zip(&regions)
        .enumerate()
        .map(|(k, (c, r))| contact_json(&rec, k, c, r.as_ref()))
        .collect();
    if g.json {
        println!("{}", serde_json::to_string_pretty(&list)?);
        return Ok(None);
    }
    if !g.quiet {
        println!(
            "{}: {}",
            talus_text::printable(&file.display().to_string()),
            settings_line(&rec)
        );
        println!(
            "{} contacts (threshold {} {}, {} dropped as noise)",
            cs.contacts.len(),
            plate.threshold,
            rec.unit,
            cs.dropped
        );
        println!(
            "  #  frames      time (s)        side (from)          partial  peak N   length mm"
        );
        for (k, c) in cs.contacts.iter().enumerate() {
            println!(
                "  {k:<2} {:>4}-{:<4}  {:>6.3}-{:<6.3}  {:<5} ({:<9})  {:<7}  {:>7.1}  {:>6.1}",
                c.first_frame,
                c.last_frame,
                rec.times[c.first_frame],
                rec.times[c.last_frame],
                c.side.name(),
                c.side_from,
                if c.partial { "yes" } else { "no" },
                c.peak_force(),
                c.axis.length * 1e3
            );
        }
        if !sum.written.is_empty() {
            println!("wrote {} file(s):", sum.written.len());
            for p in &sum.written {
                println!("  {}", talus_text::printable(&p.display().to_string()));
            }
        }
    }
    Ok(None)
}

fn xml_escape(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The options of `talus grf split`.
#[derive(Debug, Clone)]
pub struct SplitFlags {
    /// `--pressure`.
    pub pressure: PathBuf,
    /// Plate flags.
    pub plate: PlateFlags,
    /// `--grf`: the force plate's .mot.
    pub grf: PathBuf,
    /// `--grf-prefix`: the plate's column prefix (e.g. `ground_`); default: the only one.
    pub grf_prefix: Option<String>,
    /// `--method`: `points` or `footprint`.
    pub method: String,
    /// `--points`.
    pub points: Option<PathBuf>,
    /// `--contact`: the contact's index (default: the whole contact the plate's load overlaps
    /// most).
    pub contact: Option<usize>,
    /// `--side`.
    pub side: Option<String>,
    /// `--plate-origin X Y Z` (m, lab).
    pub plate_origin: Option<Vec<f64>>,
    /// `--plate-yaw` (degrees about the lab vertical).
    pub plate_yaw_deg: f64,
    /// `--time-offset` (s): pressure time = plate time + offset.
    pub time_offset: f64,
    /// `--register`: time offset and plate pose estimated.
    pub register: bool,
    /// `--out-dir`.
    pub out_dir: PathBuf,
}

/// The output paths of a split: .mot, ExternalLoads .xml, pictures.
fn split_outputs(f: &SplitFlags) -> [PathBuf; 4] {
    let stem = f
        .grf
        .file_stem()
        .map_or("grf".to_string(), |s| s.to_string_lossy().into_owned());
    ["mot", "xml", "svg", "png"].map(|e| f.out_dir.join(format!("{stem}_segments.{e}")))
}

/// The plate's column prefix: the given one, or the only `<prefix>force_vx` of the table.
fn grf_prefix(t: &Table, given: Option<&str>, path: &Path) -> Result<String> {
    if let Some(p) = given {
        return Ok(p.to_string());
    }
    let found: Vec<&str> = t
        .labels
        .iter()
        .filter_map(|l| l.strip_suffix("force_vx"))
        .collect();
    match found[..] {
        [p] => Ok(p.to_string()),
        [] => Err(anyhow!(
            "{}: no '<prefix>force_vx' column (OpenSim's GRF names, e.g. ground_force_vx)",
            path.display()
        )),
        _ => Err(usage(format!(
            "{} holds several plates ({}); choose one with --grf-prefix",
            path.display(),
            found.join(", ")
        ))),
    }
}

/// The plate's force, point and torque columns (`<prefix>force_vx..`, `<prefix>force_px..`,
/// `<prefix>torque_x..`; a file without any torque column has no free moment).
fn plate_load(t: &Table, prefix: &str, path: &Path) -> Result<PlateLoad> {
    let col = |name: String| {
        t.labels
            .iter()
            .position(|l| *l == name)
            .ok_or_else(|| anyhow!("{}: no column '{name}'", path.display()))
    };
    let triple = |mid: &str, xs: [&str; 3]| -> Result<[usize; 3]> {
        Ok([
            col(format!("{prefix}{mid}{}", xs[0]))?,
            col(format!("{prefix}{mid}{}", xs[1]))?,
            col(format!("{prefix}{mid}{}", xs[2]))?,
        ])
    };
    let fc = triple("force_v", ["x", "y", "z"])?;
    let pc = triple("force_p", ["x", "y", "z"])?;
    // No torque columns at all: a plate without a free moment (zero); some of them: an error.
    let has_torque = ["x", "y", "z"]
        .iter()
        .any(|x| t.labels.contains(&format!("{prefix}torque_{x}")));
    let tc = if has_torque {
        Some(triple("torque_", ["x", "y", "z"])?)
    } else {
        None
    };
    let get = |r: usize, c: [usize; 3]| {
        let row = t.row(r);
        [row[c[0]], row[c[1]], row[c[2]]]
    };
    Ok(PlateLoad {
        times: t.time.clone(),
        force: (0..t.nrows()).map(|r| get(r, fc)).collect(),
        point: (0..t.nrows()).map(|r| get(r, pc)).collect(),
        torque: (0..t.nrows())
            .map(|r| tc.map_or([0.0; 3], |c| get(r, c)))
            .collect(),
    })
}

/// The whole contact the plate's loading overlaps most in time (plate samples whose vertical
/// force exceeds 5 % of its peak, shifted by the time offset).
fn pick_contact(
    rec: &Recording,
    cs: &Contacts,
    load: &PlateLoad,
    pose: &PlatePose,
    offset: f64,
) -> Result<usize> {
    let up = [
        pose.rotation[0][2],
        pose.rotation[1][2],
        pose.rotation[2][2],
    ];
    let fz: Vec<f64> = load
        .force
        .iter()
        .map(|f| f[0] * up[0] + f[1] * up[1] + f[2] * up[2])
        .collect();
    let peak = fz.iter().copied().fold(0.0, f64::max);
    let mut best: Option<(usize, usize)> = None;
    for (k, c) in cs.contacts.iter().enumerate().filter(|(_, c)| !c.partial) {
        let (t0, t1) = (rec.times[c.first_frame], rec.times[c.last_frame]);
        let n = load
            .times
            .iter()
            .zip(&fz)
            .filter(|(t, f)| **f > 0.05 * peak && (t0..=t1).contains(&(**t + offset)))
            .count();
        if n > 0 && best.is_none_or(|b| n > b.1) {
            best = Some((k, n));
        }
    }
    best.map(|b| b.0).ok_or_else(|| {
        anyhow!(
            "no whole contact (of {}; partial ones are used only when named with --contact) overlaps the plate's loading; check --time-offset or give --contact",
            cs.contacts.len()
        )
    })
}

/// The segment loads as an OpenSim GRF table: per segment body `<body>_force_vx/vy/vz`,
/// `<body>_force_px/py/pz`, `<body>_torque_x/y/z`.
fn segments_table(s: &SegmentSplit, side: Side, comments: Vec<String>) -> Result<Table> {
    let mut labels = Vec::new();
    for seg in SEGMENTS {
        let b = seg.body(side);
        for x in [
            "force_vx", "force_vy", "force_vz", "force_px", "force_py", "force_pz",
        ] {
            labels.push(format!("{b}_{x}"));
        }
        for x in ["torque_x", "torque_y", "torque_z"] {
            labels.push(format!("{b}_{x}"));
        }
    }
    let mut t = Table::new(labels);
    t.meta.name = "segment ground reactions (talus grf split)".into();
    t.meta.version = Some(1);
    t.meta.in_degrees = Some(false);
    t.meta.comments = comments;
    for (i, time) in s.times.iter().enumerate() {
        let mut row = Vec::with_capacity(36);
        for k in 0..4 {
            row.extend(s.force[i][k]);
            row.extend(s.point[i][k]);
            row.extend(s.torque[i][k]);
        }
        t.push_row(*time, &row)?;
    }
    Ok(t)
}

fn external_loads(side: Side, datafile: &str) -> talus_osim::setup::ExternalLoads {
    talus_osim::setup::ExternalLoads {
        name: "talus_grf_split".into(),
        forces: SEGMENTS
            .iter()
            .map(|seg| {
                let b = seg.body(side);
                talus_osim::setup::ExternalForce {
                    name: b.clone(),
                    applied_to_body: b.clone(),
                    force_expressed_in_body: "ground".into(),
                    point_expressed_in_body: "ground".into(),
                    force_identifier: Some(format!("{b}_force_v")),
                    point_identifier: Some(format!("{b}_force_p")),
                    torque_identifier: Some(format!("{b}_torque_")),
                    data_source_name: Some(datafile.into()),
                    ..Default::default()
                }
            })
            .collect(),
        datafile: Some(datafile.into()),
        lowpass_cutoff_frequency_for_load_kinematics: Some(-1.0),
        ..Default::default()
    }
}

/// The contact to split and its regions, by the method asked for.
fn choose_regions(f: &SplitFlags, rec: &Recording, c: &Contact, k: usize) -> Result<Regions> {
    match f.method.as_str() {
        "points" => {
            let p = f
                .points
                .as_ref()
                .ok_or_else(|| usage("--method points needs --points FILE"))?;
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            let all = read_points(&text, &p.display().to_string())?;
            let lm = all.get(&k).ok_or_else(|| {
                anyhow!(
                    "{}: no landmarks for contact {k} (it has contacts {:?})",
                    p.display(),
                    all.keys().collect::<Vec<_>>()
                )
            })?;
            Ok(Regions::new(*lm, RegionRule::default())?)
        }
        _ => footprint_regions(rec, c, f.plate.threshold)
            .with_context(|| format!("the footprint landmarks of contact {k}")),
    }
}

/// `talus grf split`: the plate's load over the four segments of one contact (module doc of
/// `talus_pressure::split`); writes the segment GRF .mot, its ExternalLoads XML and the
/// contact's picture.
///
/// # Errors
/// Unreadable or malformed inputs, no usable contact, landmarks that make no foot; refused
/// outputs (usage error).
pub fn split(f: &SplitFlags, g: Global) -> Result<Summary> {
    let mut sum = Summary::new("grf split");
    if f.method != "points" && f.method != "footprint" {
        return Err(usage(format!("--method {}: points or footprint", f.method)));
    }
    if f.method == "points" && f.points.is_none() {
        return Err(usage("--method points needs --points FILE"));
    }
    let [mot, xml, svg, png] = split_outputs(f);
    sum.files
        .input("pressure recording", &f.pressure)
        .input("plate GRF", &f.grf);
    if let Some(pf) = &f.plate.file {
        sum.files.input("plate file", pf);
    }
    if let Some(p) = &f.points {
        sum.files.input("points", p);
    }
    sum.files
        .output("segment GRF", &mot)
        .output("segment external loads", &xml)
        .output("regions picture (SVG)", &svg)
        .output("regions picture (PNG)", &png);
    sum.files.check(g.force)?;
    if g.dry_run {
        return Ok(sum);
    }
    sum.step("read");
    let rec = read(&f.pressure, &f.plate)?;
    let table =
        talus_io::read_sto(&f.grf).with_context(|| format!("reading {}", f.grf.display()))?;
    let prefix = grf_prefix(&table, f.grf_prefix.as_deref(), &f.grf)?;
    let load = plate_load(&table, &prefix, &f.grf)?;
    let origin = f
        .plate_origin
        .as_ref()
        .map_or([0.0; 3], |o| [o[0], o[1], o[2]]);
    let mut pose = PlatePose::with_yaw(f.plate_yaw_deg.to_radians(), origin);
    let mut offset = f.time_offset;
    sum.step("contacts");
    let mut cs = find_contacts(&rec, &f.plate.contact_settings());
    if let Some(k) = f.contact
        && k >= cs.contacts.len()
    {
        return Err(anyhow!(
            "--contact {k}: the recording has {} contacts",
            cs.contacts.len()
        ));
    }
    let mut registration = None;
    let k = if f.register {
        let (k, reg) = register_contact(&rec, &cs, &load, f.contact)?;
        (pose, offset) = (reg.pose, reg.time_offset);
        registration = Some(reg);
        k
    } else {
        match f.contact {
            Some(k) => k,
            None => pick_contact(&rec, &cs, &load, &pose, offset)?,
        }
    };
    if let Some(s) = &f.side {
        cs.contacts[k].side =
            Side::parse(s).ok_or_else(|| usage(format!("--side {s}: left or right")))?;
        cs.contacts[k].side_from = "given";
    }
    let c = &cs.contacts[k];
    let regions = choose_regions(f, &rec, c, k)?;
    sum.step("split");
    let sp = segment_pressure(&rec, c, &regions);
    let s = split_contact(&sp, &load, &pose, offset)?;
    let comments = vec![
        format!("pressure {}: {}", f.pressure.display(), settings_line(&rec)),
        format!(
            "contact {k}: frames {}-{}, {} ({}){}; method {}; plate {} columns '{prefix}*'",
            c.first_frame,
            c.last_frame,
            c.side.name(),
            c.side_from,
            if c.partial { ", partial" } else { "" },
            f.method,
            f.grf.display()
        ),
        format!(
            "plate pose: yaw {} deg, origin {:?} m (lab Y up); time offset {} s (pressure time = plate time + offset){}",
            pose_yaw_deg(&pose),
            pose.origin,
            offset,
            if registration.is_some() {
                ", both registered"
            } else {
                ""
            }
        ),
        "forces N, points m, torques N m, in ground; the four segments sum to the plate's load"
            .into(),
    ];
    let table_out = segments_table(&s, c.side, comments.clone())?;
    let datafile = mot
        .file_name()
        .map_or("segments.mot".into(), |n| n.to_string_lossy().into_owned());
    sum.step("write");
    let panel: Vec<Panel> = vec![(
        c,
        Some(&regions),
        format!("contact {k}, method {}", f.method),
    )];
    let mut w = Outputs::new(&sum.files)?;
    w.sto(&mot, &table_out, false)?;
    w.xml(&xml, &external_loads(c.side, &datafile).to_xml())?;
    let desc = format!("<desc>{}</desc>\n<rect", xml_escape(&comments.join("; ")));
    w.xml(
        &svg,
        &contacts_svg(&rec, &panel).replacen("<rect", &desc, 1),
    )?;
    w.bytes(
        &png,
        &contacts_png(&rec, &panel).context("encoding the PNG")?,
    )?;
    sum.written = w.commit()?;
    split_report(&mut sum, &rec, k, c, &regions, &s, f);
    if let Some(r) = &registration {
        registration_report(&mut sum, r);
    }
    Ok(sum)
}

/// The yaw (deg) of a pose made by `PlatePose::with_yaw`.
fn pose_yaw_deg(p: &PlatePose) -> f64 {
    // Plate x maps to (cos, 0, -sin) of the yaw.
    (-p.rotation[2][0]).atan2(p.rotation[0][0]).to_degrees()
}

/// `--register`: the named contact, or the whole contact whose force correlates best with
/// the plate's, and its registration.
fn register_contact(
    rec: &Recording,
    cs: &Contacts,
    load: &PlateLoad,
    contact: Option<usize>,
) -> Result<(usize, Registration)> {
    let candidates: Vec<usize> = match contact {
        Some(k) => vec![k],
        None => (0..cs.contacts.len())
            .filter(|k| !cs.contacts[*k].partial)
            .collect(),
    };
    let mut best: Option<(usize, Registration)> = None;
    let mut last_err = None;
    for k in candidates {
        match talus_pressure::register(&contact_pressure(rec, &cs.contacts[k]), load) {
            Ok(r) => {
                if best
                    .as_ref()
                    .is_none_or(|b| r.correlation > b.1.correlation)
                {
                    best = Some((k, r));
                }
            }
            Err(e) => last_err = Some(e),
        }
    }
    match (best, last_err) {
        (Some(b), _) => Ok(b),
        (None, Some(e)) => {
            Err(anyhow::Error::new(e).context("registering the plate to the pressure"))
        }
        (None, None) => Err(anyhow!(
            "no whole contact to register the plate to (partial ones only when named with --contact)"
        )),
    }
}

fn registration_report(sum: &mut Summary, r: &Registration) {
    sum.line(format!(
        "registered: time offset {:.6} s (correlation {:.6}, force RMS {:.2} N); plate yaw {:.4} deg, origin [{:.4}, {:.4}, {:.4}] m (COP RMS {:.2} mm over {} samples)",
        r.time_offset,
        r.correlation,
        r.force_rms,
        r.yaw.to_degrees(),
        r.pose.origin[0],
        r.pose.origin[1],
        r.pose.origin[2],
        r.cop_rms * 1e3,
        r.samples
    ));
    sum.figure(
        "registration",
        json!({
            "time_offset_s": r.time_offset,
            "correlation": r.correlation,
            "force_rms_n": r.force_rms,
            "yaw_deg": r.yaw.to_degrees(),
            "origin_m": r.pose.origin,
            "cop_rms_m": r.cop_rms,
            "samples": r.samples,
        }),
    );
}

fn split_report(
    sum: &mut Summary,
    rec: &Recording,
    k: usize,
    c: &Contact,
    regions: &Regions,
    s: &SegmentSplit,
    f: &SplitFlags,
) {
    let unassigned = s.unassigned.iter().filter(|u| **u).count();
    let max_res = s.max_moment_residual();
    sum.line(settings_line(rec));
    sum.line(format!(
        "contact {k}: frames {}-{} ({:.3}-{:.3} s), {} ({}){}; method {}",
        c.first_frame,
        c.last_frame,
        rec.times[c.first_frame],
        rec.times[c.last_frame],
        c.side.name(),
        c.side_from,
        if c.partial { ", partial" } else { "" },
        f.method
    ));
    let peak = |kk: usize| {
        s.force
            .iter()
            .map(|fk| fk[kk].iter().map(|x| x * x).sum::<f64>().sqrt())
            .fold(0.0, f64::max)
    };
    for seg in SEGMENTS {
        sum.line(format!(
            "  {:<10} peak |F| {:8.1} N",
            seg.body(c.side),
            peak(seg.index())
        ));
    }
    sum.line(format!(
        "moment residual about the lab origin: max {max_res:.4} N m; {unassigned} of {} plate samples had load but no pressure (left unassigned)",
        s.times.len()
    ));
    if c.partial {
        sum.line(format!(
            "note: contact {k} is partial ({}): its pressure may miss part of the foot, so its shares and the landmarks found may be off",
            if c.touches_border {
                "it touches the plate's border"
            } else {
                "it runs into the recording's first or last frame"
            }
        ));
    }
    sum.figure("contact", k);
    sum.figure("first_frame", c.first_frame);
    sum.figure("last_frame", c.last_frame);
    sum.figure("side", c.side.name());
    sum.figure("partial", c.partial);
    sum.figure("method", f.method.clone());
    sum.figure("landmarks_mm", landmarks_json(&regions.landmarks));
    sum.figure("max_moment_residual_nm", max_res);
    sum.figure("unassigned_samples", unassigned);
    sum.figure(
        "segment_peak_force_n",
        SEGMENTS
            .iter()
            .map(|seg| json!({"body": seg.body(c.side), "peak": peak(seg.index())}))
            .collect::<Vec<_>>(),
    );
}

/// The plate flags of the pressure commands (the files hold no pitch, unit or rate).
#[derive(clap::Args, Debug)]
pub struct PlateArgs {
    /// Sensor pitch along the rows (x) and the columns (y), mm (RSscan footscan plates:
    /// commonly 7.62 5.08; check your plate). Tekscan and talus grid files carry their own.
    #[arg(long, num_args = 2, value_names = ["DX", "DY"], value_parser = positive)]
    pub pitch: Option<Vec<f64>>,
    /// Unit of the values: N (force per sensor), N/cm2 or kPa.
    #[arg(long)]
    pub unit: Option<String>,
    /// Frame rate, Hz (needed for Zebris files; checked against the file's times otherwise).
    #[arg(long, value_parser = positive)]
    pub rate: Option<f64>,
    /// A sensor is loaded when its value is above this (the file's unit) [default: 0].
    #[arg(long, value_parser = finite)]
    pub threshold: Option<f64>,
    /// Loaded sensors up to this many rows and columns apart, in the same or the next frame,
    /// belong to one contact (3: gaps of two unloaded sensors, e.g. before the toes)
    /// [default: 3].
    #[arg(long)]
    pub link: Option<usize>,
    /// A plate file (TOML: pitch_mm = [DX, DY], unit, rate_hz, threshold, link) for the
    /// settings not given as flags; a flag wins over the file.
    #[arg(long, value_name = "PLATE.toml")]
    pub plate: Option<PathBuf>,
}

impl PlateArgs {
    /// The flags as the commands take them: each flag given, else the plate file's value,
    /// else the default (threshold 0, link 3).
    ///
    /// # Errors
    /// The plate file cannot be read or is not a valid plate file (named with its line).
    pub fn flags(&self) -> Result<PlateFlags> {
        let pf = match &self.plate {
            Some(p) => PlateFile::read(p)?,
            None => PlateFile::default(),
        };
        Ok(PlateFlags {
            pitch: self.pitch.clone().or(pf.pitch_mm.map(|p| p.to_vec())),
            unit: self.unit.clone().or(pf.unit),
            rate: self.rate.or(pf.rate_hz),
            threshold: self.threshold.or(pf.threshold).unwrap_or(0.0),
            link: self.link.or(pf.link).unwrap_or(3),
            file: self.plate.clone(),
        })
    }
}

#[derive(Subcommand, Debug)]
pub enum PressureAction {
    /// What a pressure recording holds: format, grid, frames, rate, peak values. Writes nothing.
    #[command(
        after_help = "Examples:\n  talus pressure info walk.txt --pitch 7.62 5.08 --unit N\n  talus pressure info trial.asf --json\n\nFormats (recognised from the first line): RSscan footscan \"Entire Plate Roll Off\" ASCII\n(`Frame N (t ms)` or `Beeld N (t ms)`), Tekscan ASCII (header keys, `Frame N` blocks), Zebris raw\n(`Frame N {`), talus grid (`talus-pressure-grid 1`). Layouts: talus_pressure::read."
    )]
    Info {
        /// The recording.
        file: PathBuf,
        #[command(flatten)]
        plate: PlateArgs,
    },
    /// The foot contacts: connected regions of loaded sensors in space and time, with first and
    /// last frame (0-based), side, partial flag, foot axis; pictures with --out.
    #[command(
        after_help = "Examples:\n  talus pressure contacts walk.txt --pitch 7.62 5.08 --unit N\n  talus pressure contacts walk.txt --pitch 7.62 5.08 --unit N --out walk_contacts --json\n\nA contact is partial when it touches the plate's border or the recording's first or last frame;\ngrf split uses one only when named. The side comes from the footprint (the midfoot's load lies\nlateral of the foot axis), or from its placement for a print too short to tell; it assumes the\nplate frame's z = x x y is up (NOTATION.md): override with --sides. --out DIR writes\nDIR/contacts.svg and DIR/contacts.png: each contact's peak-pressure image, its footprint\nlandmarks (C, M5, M1, T) and region borders. --json prints a JSON array, one object per contact."
    )]
    Contacts {
        /// The recording.
        file: PathBuf,
        #[command(flatten)]
        plate: PlateArgs,
        /// The side of every contact in order (left/right, comma-separated), instead of the
        /// footprint's.
        #[arg(long, value_delimiter = ',', value_parser = ["left", "right", "l", "r"])]
        sides: Option<Vec<String>>,
        /// Folder for the pictures (created if missing).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

#[derive(Subcommand, Debug)]
pub enum GrfAction {
    /// Split a force plate's load over the four foot segments in contact with the floor
    /// (calcaneus, midfoot, forefoot, toes) by the plantar pressure on the plate (thesis 3.4.2).
    #[command(
        after_help = "Examples:\n  talus grf split --pressure walk.txt --pitch 7.62 5.08 --unit N --grf walk_grf.mot --method footprint --out-dir split\n  talus grf split --pressure walk.txt --pitch 7.62 5.08 --unit N --grf walk_grf.mot --method points --points walk_points.txt --out-dir split\n  talus id --model foot.osim --coordinates ik.mot --external-loads split/walk_grf_segments.xml --out id.sto\n\nEach segment gets the plate's 3-D force and free moment times its share of the vertical\npressure force, applied at its own centre of pressure; the four forces sum to the plate's.\nRegions: from four landmarks (calcaneus, 5th and 1st metatarsal heads, toes), given\n(--method points, a file of `contact landmark x_mm y_mm` lines in the plate frame) or found in the\npeak-pressure image (--method footprint); borders by the rule of talus_pressure::regions.\nThe plate frame maps to the lab (OpenSim, Y up) as x -> X, y -> -Z, z -> Y, turned by\n--plate-yaw about Y and moved to --plate-origin; pressure time = plate time + --time-offset;\n--register estimates the three instead (and picks the whole contact that correlates best).\n\nWrites into --out-dir: <grf>_segments.mot (per body <body>_force_vx.. <body>_force_px..\n<body>_torque_x..), <grf>_segments.xml (ExternalLoads applying each to calcn_<s>, midfoot_<s>,\nforefoot_<s>, toes_<s>) and <grf>_segments.svg/.png (the regions). Reports the moment residual\nabout the lab origin (zero when the pressure's centre of pressure is the plate's)."
    )]
    Split {
        /// The pressure recording.
        #[arg(long)]
        pressure: PathBuf,
        #[command(flatten)]
        plate: PlateArgs,
        /// The force plate's ground reaction (.mot, OpenSim column names).
        #[arg(long)]
        grf: PathBuf,
        /// The plate's column prefix (e.g. ground_ or 1_ground_); default: the only plate.
        #[arg(long)]
        grf_prefix: Option<String>,
        /// points (landmarks from --points) or footprint (found in the peak-pressure image).
        #[arg(long, value_parser = ["points", "footprint"])]
        method: String,
        /// The landmarks file of --method points.
        #[arg(long)]
        points: Option<PathBuf>,
        /// The contact to split (index in `talus pressure contacts`); default: the whole contact
        /// the plate's loading overlaps most.
        #[arg(long)]
        contact: Option<usize>,
        /// The contact's side (left/right), instead of the footprint's.
        #[arg(long, value_parser = ["left", "right", "l", "r"])]
        side: Option<String>,
        /// Lab position of the plate frame's origin (m).
        #[arg(long, num_args = 3, value_names = ["X", "Y", "Z"], allow_negative_numbers = true, value_parser = finite)]
        plate_origin: Option<Vec<f64>>,
        /// The plate's turn about the lab vertical (degrees).
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = finite)]
        plate_yaw: f64,
        /// Pressure time minus plate time (s).
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = finite)]
        time_offset: f64,
        /// Estimate the time offset (correlation of the plate's vertical force with the
        /// contact's pressure force) and the plate's yaw and origin (least squares between the
        /// two centres of pressure); reports both residuals.
        #[arg(long, conflicts_with_all = ["time_offset", "plate_yaw", "plate_origin"])]
        register: bool,
        /// Folder for the outputs (created if missing).
        #[arg(long)]
        out_dir: PathBuf,
    },
}

/// Runs `talus pressure ...`.
///
/// # Errors
/// As [`info`] and [`contacts`].
pub fn run_pressure(action: PressureAction, g: Global) -> Result<Option<Summary>> {
    match action {
        PressureAction::Info { file, plate } => info(&file, &plate.flags()?, g.json).map(|()| None),
        PressureAction::Contacts {
            file,
            plate,
            sides,
            out,
        } => contacts(&file, &plate.flags()?, sides.as_deref(), out.as_deref(), g),
    }
}

/// Runs `talus grf ...`.
///
/// # Errors
/// As [`split`].
pub fn run_grf(action: GrfAction, g: Global) -> Result<Summary> {
    let GrfAction::Split {
        pressure,
        plate,
        grf,
        grf_prefix,
        method,
        points,
        contact,
        side,
        plate_origin,
        plate_yaw,
        time_offset,
        register,
        out_dir,
    } = action;
    split(
        &SplitFlags {
            pressure,
            plate: plate.flags()?,
            grf,
            grf_prefix,
            method,
            points,
            contact,
            side,
            plate_origin,
            plate_yaw_deg: plate_yaw,
            time_offset,
            register,
            out_dir,
        },
        g,
    )
}
