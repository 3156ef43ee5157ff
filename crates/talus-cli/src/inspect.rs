//! `talus inspect MODEL`: the model as a tree of bodies and joints, plus its forces.

use std::path::Path;

use anyhow::{Context, Result};
use serde_json::{Value, json};
use talus_model::{BodyId, CoordinateCoupler, Model};
use talus_osim::LoadedModel;

fn children(model: &Model, b: BodyId) -> Vec<BodyId> {
    (1..model.nbodies())
        .map(|i| BodyId(i as u32))
        .filter(|c| model.body(*c).parent == Some(b))
        .collect()
}

fn joint_line(model: &Model, b: BodyId) -> String {
    let body = model.body(b);
    match body.joint {
        None => "ground".to_string(),
        Some(j) => {
            let joint = &model.joints()[j.index()];
            let coords: Vec<&str> = joint
                .coordinates
                .iter()
                .map(|c| model.coordinate(*c).name.as_str())
                .collect();
            format!(
                "{}  [{:?} '{}': {}]  mass {:.4} kg",
                body.name,
                joint.joint_type,
                joint.name,
                if coords.is_empty() {
                    "no coordinates".to_string()
                } else {
                    coords.join(", ")
                },
                body.mass
            )
        }
    }
}

fn tree(model: &Model, b: BodyId, prefix: &str, last: bool, out: &mut String) {
    let branch = if b.0 == 0 {
        ""
    } else if last {
        "└─ "
    } else {
        "├─ "
    };
    out.push_str(&format!("{prefix}{branch}{}\n", joint_line(model, b)));
    let kids = children(model, b);
    let next = if b.0 == 0 {
        prefix.to_string()
    } else {
        format!("{prefix}{}", if last { "   " } else { "│  " })
    };
    for (i, k) in kids.iter().enumerate() {
        tree(model, *k, &next, i + 1 == kids.len(), out);
    }
}

fn law_text(law: &talus_model::LigamentLaw) -> String {
    match law {
        talus_model::LigamentLaw::Curve { pcsa_force, curve } => {
            format!("curve ({}) x {pcsa_force:.1} N", curve.type_name())
        }
        talus_model::LigamentLaw::Polynomial {
            nominal_force,
            nominal_strain,
            a0,
            a1,
            beyond,
        } => {
            format!(
                "polynomial F_nom {nominal_force:.1} N at {:.1} %, a0 {a0}, a1 {a1}, {beyond:?} beyond",
                nominal_strain * 100.0
            )
        }
        talus_model::LigamentLaw::Blankevoort {
            linear_stiffness,
            transition_strain,
        } => format!("Blankevoort k {linear_stiffness:.1} N, eps_t {transition_strain}"),
    }
}

/// The coupler whose dependent is coordinate `k` (the first, if several).
fn coupler_of(model: &Model, k: usize) -> Option<&CoordinateCoupler> {
    model.couplers().iter().find(|c| c.dependent.index() == k)
}

/// `  dependent on X (coupler 'c')` for a coupled coordinate (`not enforced` when the coupler
/// is off), empty otherwise.
fn dependence_text(model: &Model, k: usize) -> String {
    coupler_of(model, k).map_or_else(String::new, |c| {
        format!(
            "  dependent on {} (coupler '{}'{})",
            model.coordinate(c.independent).name,
            c.name,
            if c.enforced { "" } else { ", not enforced" }
        )
    })
}

/// Text report.
pub fn text(path: &Path, lm: &LoadedModel) -> String {
    let m = &lm.model;
    let mut out = String::new();
    out.push_str(&format!(
        "Model '{}' from {} (OpenSim document version {})\n",
        m.name,
        path.display(),
        lm.document.version
    ));
    out.push_str(&format!(
        "  {} bodies, {} joints, {} coordinates, {} markers; {} muscles, {} ligaments, {} path actuators; total mass {:.3} kg\n\n",
        m.nbodies() - 1,
        m.joints().len(),
        m.nq(),
        m.markers().len(),
        m.muscles().len(),
        m.ligaments().len(),
        m.actuators().len(),
        m.total_mass()
    ));
    out.push_str("Bodies and joints:\n");
    tree(m, BodyId(0), "  ", true, &mut out);
    out.push_str("\nCoordinates (q order):\n");
    for (i, c) in m.coordinates().iter().enumerate() {
        let deg = c.motion_type == talus_model::MotionType::Rotational;
        let (f, unit) = if deg {
            (180.0 / std::f64::consts::PI, "deg")
        } else {
            (1.0, "m")
        };
        out.push_str(&format!(
            "  {i:>3} {:<28} {:?}  default {:.4} {unit}  range [{:.4}, {:.4}]{}{}{}\n",
            c.name,
            c.motion_type,
            c.default_value * f,
            c.range[0] * f,
            c.range[1] * f,
            if c.locked { "  locked" } else { "" },
            if c.clamped { "  clamped" } else { "" },
            dependence_text(m, i)
        ));
    }
    let other_forces = !m.coordinate_forces().is_empty()
        || !m.point_springs().is_empty()
        || !m.prescribed_forces().is_empty();
    if !m.ligaments().is_empty()
        || !m.actuators().is_empty()
        || !m.muscles().is_empty()
        || other_forces
    {
        out.push_str("\nForces:\n");
        for l in m.ligaments() {
            out.push_str(&format!(
                "  Ligament      {:<32} L0 {:.5} m  {}  {} points\n",
                l.name,
                l.resting_length,
                law_text(&l.law),
                l.path.points.len()
            ));
        }
        for a in m.actuators() {
            out.push_str(&format!(
                "  PathActuator  {:<32} F {:.2} N  {} points\n",
                a.name,
                a.optimal_force,
                a.path.points.len()
            ));
        }
        for mu in m.muscles() {
            out.push_str(&format!(
                "  {:<13} {:<32} Fmax {:.1} N  {} points\n",
                mu.kind,
                mu.name,
                mu.max_isometric_force,
                mu.path.points.len()
            ));
        }
        for c in m.coordinate_forces() {
            out.push_str(&format!(
                "  {:<13} {:<32} on {}\n",
                c.kind,
                c.name,
                m.coordinate(c.coordinate).name
            ));
        }
        for p in m.point_springs() {
            out.push_str(&format!(
                "  {:<13} {:<32} {} -> {}  k {} N/m  L0 {:.5} m\n",
                "PointToPointSpring",
                p.name,
                m.body(p.body1).name,
                m.body(p.body2).name,
                p.stiffness,
                p.rest_length
            ));
        }
        for p in m.prescribed_forces() {
            out.push_str(&format!(
                "  {:<13} {:<32} on {}\n",
                "PrescribedForce",
                p.spec.name,
                m.body(p.body).name
            ));
        }
    }
    if !m.couplers().is_empty() {
        out.push_str("\nCoordinate couplers:\n");
        for c in m.couplers() {
            out.push_str(&format!(
                "  {}: {} = f({}){}\n",
                c.name,
                m.coordinate(c.dependent).name,
                m.coordinate(c.independent).name,
                if c.enforced { "" } else { "  (not enforced)" }
            ));
        }
    }
    if !lm.warnings.is_empty() {
        out.push_str(&format!("\nWarnings ({}):\n", lm.warnings.len()));
        for w in &lm.warnings {
            out.push_str(&format!("  {}:{w}\n", path.display()));
        }
    }
    out
}

/// JSON report.
pub fn json(path: &Path, lm: &LoadedModel) -> Value {
    let m = &lm.model;
    json!({
        "path": path.display().to_string(),
        "name": m.name,
        "document_version": lm.document.version,
        "gravity": [m.gravity.x, m.gravity.y, m.gravity.z],
        "bodies": m.bodies().iter().map(|b| json!({
            "name": b.name,
            "parent": b.parent.map(|p| m.body(p).name.clone()),
            "joint": b.joint.map(|j| m.joints()[j.index()].name.clone()),
            "mass": b.mass,
            "com": [b.com.x, b.com.y, b.com.z],
        })).collect::<Vec<_>>(),
        "joints": m.joints().iter().map(|j| json!({
            "name": j.name,
            "type": format!("{:?}", j.joint_type),
            "parent": m.body(j.parent).name,
            "child": m.body(j.child).name,
            "coordinates": j.coordinates.iter().map(|c| m.coordinate(*c).name.clone()).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "coordinates": m.coordinates().iter().enumerate().map(|(k, c)| json!({
            "name": c.name,
            "dependent_on": coupler_of(m, k).map(|cp| json!({
                "coordinate": m.coordinate(cp.independent).name,
                "coupler": cp.name,
                "enforced": cp.enforced,
            })),
            "motion_type": format!("{:?}", c.motion_type),
            "default_value": c.default_value,
            "range": c.range,
            "locked": c.locked,
            "clamped": c.clamped,
        })).collect::<Vec<_>>(),
        "markers": m.markers().iter().map(|k| json!({"name": k.name, "body": m.body(k.body).name, "location": [k.location.x, k.location.y, k.location.z], "fixed": k.fixed})).collect::<Vec<_>>(),
        "ligaments": m.ligaments().iter().map(|l| json!({"name": l.name, "resting_length": l.resting_length, "law": law_text(&l.law), "points": l.path.points.len()})).collect::<Vec<_>>(),
        "path_actuators": m.actuators().iter().map(|a| json!({"name": a.name, "optimal_force": a.optimal_force, "points": a.path.points.len()})).collect::<Vec<_>>(),
        "muscles": m.muscles().iter().map(|mu| json!({"name": mu.name, "type": mu.kind, "max_isometric_force": mu.max_isometric_force, "points": mu.path.points.len()})).collect::<Vec<_>>(),
        "warnings": lm.warnings.iter().map(|w| json!({"element": w.element_type, "name": w.name, "line": w.line, "message": w.message})).collect::<Vec<_>>(),
    })
}

/// Runs the command.
pub fn run(path: &Path, as_json: bool) -> Result<()> {
    let lm = talus_osim::load_model(path)
        .with_context(|| format!("cannot load model {}", path.display()))?;
    if as_json {
        println!("{}", serde_json::to_string_pretty(&json(path, &lm))?);
    } else {
        print!("{}", text(path, &lm));
    }
    Ok(())
}
