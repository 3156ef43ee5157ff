//! The forces of a model that OpenSim 4.6's `InverseDynamicsTool` applies and talus's
//! inverse dynamics does not compute, for `talus id` to name.
//!
//! OpenSim's tool (`DynamicsTool::disableModelForces`) turns off, for each entry of
//! `forces_to_exclude`: with `All`, every force of the `ForceSet`; with `Actuators`, the
//! `ForceSet`'s actuators (muscles included); with `Muscles`, the `ForceSet`'s muscles
//! (keywords case-insensitive); otherwise a `ForceSet` group or force of that name
//! (case-sensitive). It never reaches a force declared under `<components>`: those always
//! apply, muscles included (at the state's default activation and fibre length).
//! talus computes gravity, external loads, ligaments (`Ligament`,
//! `Blankevoort1991Ligament`), `SpringGeneralizedForce`, `CoordinateLimitForce`, `ExpressionBasedCoordinateForce`, `PointToPointSpring` and
//! `PrescribedForce` in ID;
//! every other force is left out.
//! `ForceSet` groups are not read by talus: a group name in `forces_to_exclude` matches no
//! force here (talus's ID warns that it names none).

use crate::doc::{Force, OsimDocument};

/// A force OpenSim's `InverseDynamicsTool` would apply that talus's ID leaves out.
#[derive(Debug, Clone, PartialEq)]
pub struct LeftOutForce {
    /// OpenSim class (element name).
    pub force_type: String,
    /// Name.
    pub name: String,
    /// Declared under `<components>` (no `forces_to_exclude` entry reaches it in OpenSim).
    pub in_components: bool,
}

/// Names shown per group in [`left_out_message`].
const NAMES_SHOWN: usize = 3;

/// One warning naming every force of `left`, grouped by type and by where it is declared
/// (the first three names of a group, then the count), or `None` when none is left out.
pub fn left_out_message(left: &[LeftOutForce]) -> Option<String> {
    let mut groups: Vec<(&str, bool, Vec<&str>)> = Vec::new();
    for f in left {
        match groups
            .iter_mut()
            .find(|(t, c, _)| *t == f.force_type && *c == f.in_components)
        {
            Some((_, _, names)) => names.push(&f.name),
            None => groups.push((&f.force_type, f.in_components, vec![&f.name])),
        }
    }
    if groups.is_empty() {
        return None;
    }
    let parts: Vec<String> = groups
        .iter()
        .map(|(t, in_components, names)| {
            let mut shown = names
                .iter()
                .take(NAMES_SHOWN)
                .map(|n| format!("'{n}'"))
                .collect::<Vec<_>>()
                .join(", ");
            if names.len() > NAMES_SHOWN {
                shown.push_str(&format!(" and {} more", names.len() - NAMES_SHOWN));
            }
            let at = if *in_components {
                "under <components>, which forces_to_exclude does not reach"
            } else {
                "in the ForceSet, not excluded"
            };
            format!("{t} {shown} ({at})")
        })
        .collect();
    Some(format!(
        "{} force(s) left out, which talus does not compute and OpenSim's InverseDynamicsTool applies (their generalized forces are in OpenSim's result, not in talus's): {}",
        left.len(),
        parts.join("; ")
    ))
}

/// Whether talus's inverse dynamics computes this force type.
fn computed_by_talus(f: &Force) -> bool {
    matches!(
        f,
        Force::Ligament(_)
            | Force::Blankevoort(_)
            | Force::Coordinate(_)
            | Force::PointSpring(_)
            | Force::Prescribed(_)
    )
}

/// Whether the force applies at all (`appliesForce`; read for the path forces).
fn applies(f: &Force) -> bool {
    match f {
        Force::Muscle(m) => m.applies_force,
        Force::PathActuator(a) => a.applies_force,
        Force::PathSpring(s) => s.applies_force,
        Force::Ligament(l) => l.applies_force,
        Force::Blankevoort(l) => l.applies_force,
        Force::Coordinate(c) => c.applies_force,
        Force::PointSpring(p) => p.applies_force,
        Force::Prescribed(p) => p.applies_force,
        Force::Unsupported(_) => true,
    }
}

/// Whether OpenSim's `forces_to_exclude` turns off a `ForceSet` force of this type and name.
fn excluded_in_force_set(force_type: &str, name: &str, exclude: &[String]) -> bool {
    let muscle = force_type.contains("Muscle");
    let actuator = muscle || force_type.ends_with("Actuator");
    exclude.iter().any(|e| match e.to_uppercase().as_str() {
        "ALL" => true,
        "ACTUATORS" => actuator,
        "MUSCLES" => muscle,
        _ => e == name,
    })
}

/// The forces of `doc` that OpenSim's `InverseDynamicsTool` with `forces_to_exclude` applies
/// and talus's ID does not compute, in the document's order.
pub fn forces_id_leaves_out(doc: &OsimDocument, forces_to_exclude: &[String]) -> Vec<LeftOutForce> {
    doc.forces
        .iter()
        .enumerate()
        .filter(|(_, f)| applies(f) && !computed_by_talus(f))
        .filter_map(|(i, f)| {
            let in_components = i >= doc.force_set_len;
            let off =
                !in_components && excluded_in_force_set(f.type_name(), f.name(), forces_to_exclude);
            (!off).then(|| LeftOutForce {
                force_type: f.type_name().to_string(),
                name: f.name().to_string(),
                in_components,
            })
        })
        .collect()
}

/// The forces of `doc` declared under `<components>` that talus's ID computes and that
/// `forces_to_exclude` removes there (by `All`, `Ligaments` or by name; talus's rule), where
/// OpenSim's tool, whose exclusion reaches the `ForceSet` only, still applies them.
pub fn excluded_only_by_talus(doc: &OsimDocument, forces_to_exclude: &[String]) -> Vec<String> {
    doc.forces
        .iter()
        .skip(doc.force_set_len)
        .filter(|f| applies(f) && computed_by_talus(f))
        .filter(|f| {
            let ligament = matches!(f, Force::Ligament(_) | Force::Blankevoort(_));
            forces_to_exclude.iter().any(|e| {
                let k = e.to_uppercase();
                k == "ALL" || (ligament && k == "LIGAMENTS") || e == f.name()
            })
        })
        .map(|f| format!("{} '{}'", f.type_name(), f.name()))
        .collect()
}
