//! `talus foot`: the extended ankle-foot model (talus-foot) — export it standalone or graft it
//! onto a lower-limb OpenSim model.

use std::path::Path;

use anyhow::{Context, Result};
use talus_foot::{Dof, FootOptions, LawChoice, YieldRegion};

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
/// Bad options, or the file cannot be written.
pub fn export(flags: &FootFlags, out: &Path) -> Result<()> {
    let model = talus_foot::build_foot(&flags.options()?).context("building the foot model")?;
    talus_osim::write_osim(&model, out).with_context(|| format!("writing {}", out.display()))?;
    println!("wrote {} ({})", out.display(), summary(&model));
    Ok(())
}

/// `talus foot graft --model LEG.osim --dof 8|15 --out OUT.osim`: replaces the leg model's
/// talus/calcn/toes with the five-segment foot on both sides.
///
/// # Errors
/// The leg cannot be read or grafted, or the output cannot be written.
pub fn graft(flags: &FootFlags, model: &Path, out: &Path) -> Result<()> {
    let leg = load_model(model).with_context(|| format!("reading {}", model.display()))?;
    let (g, report) = talus_foot::graft_with_report(&leg.model, &flags.options()?)
        .with_context(|| format!("grafting the foot onto {}", model.display()))?;
    talus_osim::write_osim(&g, out).with_context(|| format!("writing {}", out.display()))?;
    for (owner, point, from, to) in &report.moved {
        println!("moved {owner} {point}: {from} -> {to}");
    }
    for d in &report.dropped {
        println!("dropped {d}");
    }
    for m in &report.unruled_muscles {
        println!("note: {m} has no insertion rule; its foot points follow the region rule");
    }
    for m in &report.skipped_markers {
        println!("note: foot marker {m} not added (the model already has one of that name)");
    }
    println!(
        "foot mass {:.3} kg replaced by {:.3} kg",
        report.old_foot_mass, report.new_foot_mass
    );
    println!("wrote {} ({})", out.display(), summary(&g));
    Ok(())
}
