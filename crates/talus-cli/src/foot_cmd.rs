//! `talus foot`: the extended ankle-foot model (talus-foot) — export it standalone or graft it
//! onto a lower-limb OpenSim model.

use std::path::Path;

use anyhow::{Context, Result};
use talus_foot::{Dof, FootOptions, GraftMass, LawChoice, YieldRegion};

use crate::plan::{FilePlan, Outputs};
use crate::report::{Global, Summary};
use crate::warnings::load_model;

/// Options shared by `talus foot graft` and `talus foot export`.
#[derive(Debug, Clone)]
pub struct FootFlags {
    /// `--dof` (8 or 15).
    pub dof: usize,
    /// `--body-mass` (kg).
    pub body_mass: Option<f64>,
    /// `--foot-mass-fraction`.
    pub foot_mass_fraction: Option<f64>,
    /// `--yield linear` instead of the thesis plateau.
    pub linear_yield: bool,
    /// `--blankevoort` instead of the thesis polynomial law.
    pub blankevoort: bool,
}

impl FootFlags {
    /// The library options these flags describe.
    ///
    /// # Errors
    /// A message for a DOF other than 8 or 15.
    pub fn options(&self) -> Result<FootOptions> {
        let mut o = FootOptions::with_dof(Dof::from_count(self.dof)?);
        o.body_mass = self.body_mass;
        if let Some(f) = self.foot_mass_fraction {
            o.foot_mass_fraction = f;
        }
        // A graft keeps the host's foot mass unless a mass flag asks for the fraction rule.
        if self.body_mass.is_some() || self.foot_mass_fraction.is_some() {
            o.graft_mass = GraftMass::Fraction;
        }
        if self.linear_yield {
            o.yield_region = YieldRegion::Linear;
        }
        if self.blankevoort {
            o.law = LawChoice::Blankevoort {
                transition_strain: talus_foot::BLANKEVOORT_TRANSITION_STRAIN,
            };
        }
        Ok(o)
    }
}

fn summary(m: &talus_model::Model) -> String {
    format!(
        "{}: {} bodies, {} coordinates, {} ligaments, {} path actuators, {} muscles, {} markers, {:.3} kg",
        m.name,
        m.nbodies() - 1,
        m.nq(),
        m.ligaments().len(),
        m.actuators().len(),
        m.muscles().len(),
        m.markers().len(),
        m.total_mass()
    )
}

/// `talus foot export --dof 8|15 --out FOOT.osim`: the standalone model (both shanks on
/// six-DOF joints to ground, with their feet).
///
/// # Errors
/// Bad options, a refused output (usage error), or the file cannot be written.
pub fn export(flags: &FootFlags, out: &Path, g: Global) -> Result<Summary> {
    let mut sum = Summary::new("foot export");
    let options = flags.options()?;
    sum.files = FilePlan::new();
    sum.files.output("model", out);
    sum.files.check(g.force)?;
    if g.dry_run {
        return Ok(sum);
    }
    sum.step("build");
    let model = talus_foot::build_foot(&options).context("building the foot model")?;
    sum.step("write");
    let mut w = Outputs::new(&sum.files)?;
    w.bytes(out, talus_osim::model_to_osim_string(&model).as_bytes())?;
    sum.written = w.commit()?;
    sum.line(summary(&model));
    Ok(sum)
}

/// `talus foot graft --model LEG.osim --dof 8|15 --out OUT.osim`: replaces the leg model's
/// talus/calcn/toes with the five-segment foot on both sides, keeping the host's total mass
/// (with `--body-mass` or `--foot-mass-fraction`: the feet weigh that fraction instead), the
/// foot scaled to the host's unless `scale_to_host` is false (`--kul-size`).
///
/// # Errors
/// A refused output (usage error), the leg cannot be read or grafted, or the output cannot
/// be written.
pub fn graft(
    flags: &FootFlags,
    scale_to_host: bool,
    model: &Path,
    out: &Path,
    g: Global,
) -> Result<Summary> {
    let mut sum = Summary::new("foot graft");
    let options = FootOptions {
        scale_to_host,
        ..flags.options()?
    };
    sum.files = FilePlan::new();
    sum.files.input("leg model", model).output("model", out);
    sum.files.check(g.force)?;
    if g.dry_run {
        return Ok(sum);
    }
    sum.step("graft");
    let leg = load_model(model).with_context(|| format!("reading {}", model.display()))?;
    let (gm, report) = talus_foot::graft_with_report(&leg.model, &options)
        .with_context(|| format!("grafting the foot onto {}", model.display()))?;
    sum.model_warnings(&crate::warnings::take_model_warnings());
    sum.step("write");
    let mut w = Outputs::new(&sum.files)?;
    w.bytes(out, talus_osim::model_to_osim_string(&gm).as_bytes())?;
    sum.written = w.commit()?;
    for (owner, point, from, to) in &report.moved {
        sum.line(format!("moved {owner} {point}: {from} -> {to}"));
    }
    for (side, host, kul, k) in &report.scales {
        sum.line(format!(
            "foot {side:?} scaled x {k:.4} on every axis: host ankle-to-MTP {:.1} mm, KUL {:.1} mm",
            1e3 * host,
            1e3 * kul
        ));
    }
    for (m, old, new, seg) in &report.replaced {
        let k = report
            .length_ratios
            .iter()
            .find(|r| r.0 == *m)
            .map_or(1.0, |r| r.1);
        sum.line(format!(
            "replaced {m}: {old} foot point(s) by the KUL foot path's {new}, insertion on {seg}; fibre and tendon slack lengths x {k:.4}"
        ));
    }
    for d in &report.dropped {
        sum.line(format!("dropped {d}"));
    }
    for m in &report.unruled_muscles {
        sum.line(format!(
            "note: {m} has no insertion rule; its foot points follow the region rule"
        ));
    }
    for m in &report.skipped_markers {
        sum.line(format!(
            "note: foot marker {m} not added (the model already has one of that name)"
        ));
    }
    sum.line(format!(
        "foot mass {:.3} kg replaced by {:.3} kg",
        report.old_foot_mass, report.new_foot_mass
    ));
    sum.line(format!(
        "total mass: host {:.6} kg, grafted {:.6} kg",
        report.host_mass, report.grafted_mass
    ));
    sum.line(summary(&gm));
    Ok(sum)
}

/// `v` to 6 significant digits (the JSON figures of `talus foot conditioning`).
fn sig6(v: f64) -> f64 {
    format!("{v:.5e}").parse().unwrap_or(v)
}

/// `talus foot conditioning [--dof 8|15 | --model M] [--side r|l]`: the IK conditioning of one
/// side's foot coordinates from the model's markers at its default pose
/// (`talus_foot::conditioning`): singular values and condition number of the marker Jacobian,
/// and per pair of Chopart coordinates the angle between their axes and the correlation of
/// their per-frame IK errors. Reads at most the model; writes nothing.
///
/// # Errors
/// A DOF other than 8 or 15, an unreadable model, or a model whose markers do not determine
/// the foot coordinates.
pub fn conditioning(
    dof: usize,
    model: Option<&Path>,
    side: talus_foot::Side,
    g: Global,
) -> Result<Summary> {
    let mut sum = Summary::new("foot conditioning");
    sum.files = FilePlan::new();
    if let Some(m) = model {
        sum.files.input("model", m);
    }
    sum.files.check(g.force)?;
    if g.dry_run {
        return Ok(sum);
    }
    sum.step("model");
    let model = foot_model(dof, model, side, &mut sum)?;
    sum.step("conditioning");
    let c = talus_foot::foot_conditioning(&model, side)
        .with_context(|| format!("the foot coordinates of {}", model.name))?;
    conditioning_report(&mut sum, &model, side, &c);
    Ok(sum)
}

/// The model of `talus foot conditioning` and `talus foot atlas`: the file at `model`, or the
/// standalone `dof` foot of `side`.
fn foot_model(
    dof: usize,
    model: Option<&Path>,
    side: talus_foot::Side,
    sum: &mut Summary,
) -> Result<talus_model::Model> {
    Ok(match model {
        Some(p) => {
            let lm = load_model(p).with_context(|| format!("reading {}", p.display()))?;
            sum.model_warnings(&crate::warnings::take_model_warnings());
            lm.model
        }
        None => talus_foot::build_foot(&FootOptions {
            sides: match side {
                talus_foot::Side::Right => talus_foot::Sides::Right,
                talus_foot::Side::Left => talus_foot::Sides::Left,
            },
            ..FootOptions::with_dof(Dof::from_count(dof)?)
        })
        .context("building the foot model")?,
    })
}

/// Samples per coordinate of `talus foot atlas` (plus the neutral pose): 2-degree steps on
/// the MTP's 90 degrees.
const ATLAS_SAMPLES: usize = 46;

/// `talus foot atlas [--dof 8|15 | --model M] [--side r|l] --out DIR`: per foot joint of the
/// side, `DIR/<joint>.svg` with one panel per muscle crossing it (moment arm in mm over each
/// of the joint's coordinates, the others at their defaults), each curve labelled with the
/// action table's expected sign and whether it agrees over the whole range
/// (`talus_foot::check_actions`); and `DIR/windlass.svg`, the plantar-fascia bands' strain
/// over 0-60 degrees of MTP dorsiflexion, when the model has them.
///
/// # Errors
/// A DOF other than 8 or 15, an unreadable model, a refused output, or a plot that cannot be
/// drawn.
pub fn atlas(
    dof: usize,
    model: Option<&Path>,
    side: talus_foot::Side,
    out: &Path,
    g: Global,
) -> Result<Summary> {
    let mut sum = Summary::new("foot atlas");
    sum.files = FilePlan::new();
    if let Some(m) = model {
        sum.files.input("model", m);
    }
    let page = |j: &str, ext: &str| out.join(format!("{j}.{ext}"));
    for j in talus_foot::FOOT_JOINTS {
        for ext in ["svg", "png"] {
            sum.files.output("moment-arm page", &page(j, ext));
        }
    }
    for ext in ["svg", "png"] {
        sum.files
            .optional_output("windlass plot", &page("windlass", ext));
    }
    sum.files.check(g.force)?;
    if g.dry_run {
        return Ok(sum);
    }
    sum.step("model");
    let model = foot_model(dof, model, side, &mut sum)?;
    sum.step("moment arms");
    let report = talus_foot::check_actions(&model, side, ATLAS_SAMPLES)
        .with_context(|| format!("the muscle actions of {}", model.name))?;
    sum.step("plots");
    let mut lines = Vec::new();
    let mut w = Outputs::new(&sum.files)?;
    let mut plot = |name: &str, panels: &[talus_report::Panel], cols: usize| -> Result<()> {
        let (svg, png) =
            talus_report::render_grid(panels, cols, &page(name, "svg").display().to_string())?;
        w.bytes(&page(name, "svg"), svg.as_bytes())?;
        w.bytes(&page(name, "png"), &png)
    };
    for j in talus_foot::FOOT_JOINTS {
        let panels = atlas_panels(&model, &report, j, side);
        lines.push(format!("{j}: {} muscles cross it", panels.len()));
        if panels.is_empty() {
            let none = talus_report::Panel {
                title: format!("{j}: no muscle of {} crosses it", model.name),
                x_label: "angle (deg)".into(),
                y_label: "moment arm (mm)".into(),
                series: vec![talus_report::Series {
                    label: "none".into(),
                    x: vec![-1.0, 1.0],
                    y: vec![0.0, 0.0],
                    band: None,
                }],
            };
            plot(j, &[none], 1)?;
        } else {
            plot(j, &panels, 4)?;
        }
    }
    let curves = talus_foot::fascia_strain_curves(
        &model,
        side,
        &(0..=60)
            .map(|d| f64::from(d).to_radians())
            .collect::<Vec<_>>(),
    );
    if let Ok(curves) = curves
        && !curves.is_empty()
    {
        let series = curves
            .iter()
            .map(|(name, c)| talus_report::Series {
                label: name.clone(),
                x: c.iter().map(|(a, _)| a.to_degrees()).collect(),
                y: c.iter().map(|(_, e)| 100.0 * e).collect(),
                band: None,
            })
            .collect();
        let panel = talus_report::Panel {
            title: format!("windlass: plantar fascia strain ({})", model.name),
            x_label: "MTP dorsiflexion (deg)".into(),
            y_label: "strain L/L0 - 1 (%)".into(),
            series,
        };
        plot("windlass", &[panel], 1)?;
        for (name, c) in curves.iter() {
            lines.push(format!(
                "{name}: strain {:+.2} % at 0 deg, {:+.2} % at 60 deg MTP dorsiflexion",
                100.0 * c[0].1,
                100.0 * c[c.len() - 1].1
            ));
        }
    }
    sum.written = w.commit()?;
    for l in lines {
        sum.line(l);
    }
    let bad = report.disagreements();
    sum.line(format!(
        "{} muscle-coordinate pairs, {} disagree with the action table somewhere in the range{}",
        report.checks.len(),
        bad.len(),
        if report.unlisted.is_empty() {
            String::new()
        } else {
            format!("; not in the table: {}", report.unlisted.join(", "))
        }
    ));
    for c in &bad {
        sum.line(format!(
            "  {} {} (expected {}): moment arm {:+.2} mm at neutral",
            c.muscle,
            c.coordinate,
            c.code,
            1e3 * c.neutral
        ));
    }
    sum.figure("checks", report.checks.len());
    sum.figure("disagreements", bad.len());
    sum.figure("unlisted", report.unlisted.clone());
    Ok(sum)
}

/// One panel per muscle crossing `joint` (a non-zero moment arm on one of its coordinates).
fn atlas_panels(
    model: &talus_model::Model,
    report: &talus_foot::ActionReport,
    joint: &str,
    side: talus_foot::Side,
) -> Vec<talus_report::Panel> {
    let coords: Vec<String> = talus_foot::joint_coordinates(model, joint, side)
        .iter()
        .map(|k| model.coordinate(*k).name.clone())
        .collect();
    let mut panels: Vec<talus_report::Panel> = Vec::new();
    for c in report
        .checks
        .iter()
        .filter(|c| coords.contains(&c.coordinate))
    {
        if c.samples.iter().all(|(_, r)| *r == 0.0) && c.code == "0" {
            continue;
        }
        let expected = match c.expected {
            talus_foot::Expected::Positive => "r > 0",
            talus_foot::Expected::Negative => "r < 0",
            talus_foot::Expected::NotCrossing => "r = 0",
            talus_foot::Expected::Indeterminate => "not checked",
        };
        let verdict = if c.disagrees() { "DISAGREES" } else { "ok" };
        let series = talus_report::Series {
            label: format!("{} ({} {expected}): {verdict}", c.coordinate, c.code),
            x: c.samples.iter().map(|(a, _)| a.to_degrees()).collect(),
            y: c.samples.iter().map(|(_, r)| 1e3 * r).collect(),
            band: None,
        };
        match panels.iter_mut().find(|p| p.title == c.muscle) {
            Some(p) => p.series.push(series),
            None => panels.push(talus_report::Panel {
                title: c.muscle.clone(),
                x_label: "angle (deg)".into(),
                y_label: "moment arm (mm)".into(),
                series: vec![series],
            }),
        }
    }
    panels
}

/// The lines and JSON figures of [`conditioning`].
fn conditioning_report(
    sum: &mut Summary,
    model: &talus_model::Model,
    side: talus_foot::Side,
    c: &talus_foot::Conditioning,
) {
    let list = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:.4}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let rounded = |v: &[f64]| v.iter().map(|x| sig6(*x)).collect::<Vec<_>>();
    sum.line(format!(
        "{}: {} foot coordinates ({}), {} markers, default pose; other coordinates held",
        model.name,
        c.coordinates.len(),
        c.coordinates.join(", "),
        c.markers.len()
    ));
    sum.line(format!(
        "singular values of dx/dq (m/rad): {}",
        list(&c.singular_values)
    ));
    sum.line(format!(
        "condition number {:.2} (columns scaled to unit norm: {:.2})",
        c.condition_number, c.scaled_condition_number
    ));
    sum.figure("model", model.name.clone());
    sum.figure("coordinates", c.coordinates.clone());
    sum.figure("markers", c.markers.len());
    sum.figure("singular_values", rounded(&c.singular_values));
    sum.figure("condition_number", sig6(c.condition_number));
    sum.figure("scaled_singular_values", rounded(&c.scaled_singular_values));
    sum.figure("scaled_condition_number", sig6(c.scaled_condition_number));
    let chopart: Vec<usize> = talus_foot::joint_coordinates(model, "chopart", side)
        .iter()
        .filter_map(|k| c.index(&model.coordinate(*k).name))
        .collect();
    let mut pairs = Vec::new();
    for (i, &a) in chopart.iter().enumerate() {
        for &b in &chopart[i + 1..] {
            let (angle, held, with) = (
                c.axis_angle_deg(a, b),
                c.correlation_held(a, b),
                c.correlation(a, b),
            );
            let with_text = with.map_or_else(|| "not determined".into(), |r| format!("{r:.3}"));
            sum.line(format!(
                "{} / {}: axes {angle:.2} deg apart; IK error correlation {held:.3} \
                 (with {} estimated too: {with_text})",
                c.coordinates[a],
                c.coordinates[b],
                if c.support.is_empty() {
                    "nothing".to_string()
                } else {
                    c.support.join(", ")
                },
            ));
            pairs.push(serde_json::json!({
                "coordinates": [c.coordinates[a], c.coordinates[b]],
                "axis_angle_deg": sig6(angle),
                "correlation_held": sig6(held),
                "correlation": with.map(sig6),
            }));
        }
    }
    sum.figure("support", c.support.clone());
    sum.figure("chopart", pairs);
}
