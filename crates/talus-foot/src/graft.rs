//! Grafting the five-segment foot onto a lower-limb model (gait2354, gait2392, ...).
//!
//! The leg's `talus_<s>`, `calcn_<s>` and `toes_<s>` are removed with their joints; the new
//! foot hangs from the leg's ankle frame F in the shank. Every path point and marker that was
//! on a removed body is moved onto a new segment with its position in the default pose
//! unchanged (README "Grafting" gives the rule per muscle).

use std::collections::{HashMap, HashSet};

use talus_dynamics::Workspace;
use talus_model::{
    AxisSpec, BodyId, CoordinateSpec, GeometryPath, JointSpec, Model, ModelBuilder, PathPoint,
    PathPointSpec, PathSpec, Vec3,
};

use crate::data::Definition;
use crate::foot::{Mount, add_foot, check_options};
use crate::{FootError, FootOptions, Side};

/// What [`graft_with_report`] did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GraftReport {
    /// `(force or marker, point, old body, new body)` for every moved point.
    pub moved: Vec<(String, String, String, String)>,
    /// Elements of the leg model dropped (couplers of removed coordinates, wrap objects on
    /// removed bodies), with the reason.
    pub dropped: Vec<String>,
    /// Foot markers not added because the leg already has a marker of that name.
    pub skipped_markers: Vec<String>,
    /// Muscles with foot points that have no insertion rule (region rule used for all points).
    pub unruled_muscles: Vec<String>,
    /// Mass of the removed bodies (kg).
    pub old_foot_mass: f64,
    /// Mass of the new foot segments (kg).
    pub new_foot_mass: f64,
}

/// [`graft_with_report`] without the report.
///
/// # Errors
/// As [`graft_with_report`].
pub fn graft(leg: &Model, opts: &FootOptions) -> Result<Model, FootError> {
    graft_with_report(leg, opts).map(|(m, _)| m)
}

fn bname(m: &Model, b: BodyId) -> String {
    m.body(b).name.clone()
}

fn coordinate_spec(m: &Model, c: talus_model::CoordId) -> CoordinateSpec {
    let c = m.coordinate(c);
    CoordinateSpec {
        name: c.name.clone(),
        motion_type: c.motion_type,
        default_value: c.default_value,
        default_speed: c.default_speed,
        range: c.range,
        clamped: c.clamped,
        locked: c.locked,
        prescribed: c.prescribed.clone(),
    }
}

/// Segment order along the foot (for "never distal to the insertion").
fn seg_rank(seg: &str) -> usize {
    match seg {
        "talus" => 0,
        "calcn" => 1,
        "midfoot" => 2,
        "forefoot" => 3,
        _ => 4,
    }
}

/// Replaces the leg model's feet with the five-segment foot on `opts.sides`.
///
/// The leg must have, per side `s`, a body `calcn_<s>` (and optionally `talus_<s>` and
/// `toes_<s>`) whose only descendants are those bodies; the joint into the most proximal of
/// them is the ankle, and its parent body and frame F carry the new ankle. The foot's mass is
/// `opts.foot_mass_fraction` of `opts.body_mass` (default: the leg model's total mass).
///
/// # Errors
/// [`FootError::Graft`] when a foot body is missing or carries something talus cannot move
/// (a moving path point, a conditional point or other body depending on a removed joint);
/// [`FootError::InvalidOption`] for bad options; [`FootError::Model`] if the result is invalid.
pub fn graft_with_report(
    leg: &Model,
    opts: &FootOptions,
) -> Result<(Model, GraftReport), FootError> {
    let body_mass = opts.body_mass.unwrap_or_else(|| leg.total_mass());
    check_options(opts, body_mass)?;
    let def = Definition::load()?;
    let gerr = |message: String| FootError::Graft {
        model: leg.name.clone(),
        message,
    };
    let mut report = GraftReport::default();
    // ---- what goes ----
    let mut removed: HashMap<BodyId, (Side, &'static str)> = HashMap::new();
    let mut mounts: Vec<(Side, Mount)> = Vec::new();
    for &side in opts.sides.list() {
        let s = side.suffix();
        let calcn = leg
            .find_body(&format!("calcn_{s}"))
            .ok_or_else(|| gerr(format!("no body 'calcn_{s}'")))?;
        let talus = leg.find_body(&format!("talus_{s}"));
        let toes = leg.find_body(&format!("toes_{s}"));
        for (b, seg) in [(talus, "talus"), (Some(calcn), "calcn"), (toes, "toes")] {
            if let Some(b) = b {
                removed.insert(b, (side, seg));
            }
        }
        let top = talus.unwrap_or(calcn);
        let j = leg
            .body(top)
            .joint
            .ok_or_else(|| gerr(format!("'{}' has no joint", bname(leg, top))))?;
        let ankle = &leg.joints()[j.index()];
        if removed.contains_key(&ankle.parent) || ankle.parent == BodyId(0) {
            return Err(gerr(format!(
                "the ankle joint '{}' must connect a shank body to the foot",
                ankle.name
            )));
        }
        mounts.push((
            side,
            Mount {
                tibia: bname(leg, ankle.parent),
                ankle_in_tibia: ankle.parent_from_f,
            },
        ));
    }
    for (b, body) in leg.bodies().iter().enumerate().skip(1) {
        let id = BodyId(b as u32);
        if removed.contains_key(&id) {
            report.old_foot_mass += body.mass;
        } else if let Some(p) = body.parent
            && removed.contains_key(&p)
        {
            return Err(gerr(format!(
                "body '{}' hangs from the foot body '{}'",
                body.name,
                bname(leg, p)
            )));
        }
    }
    let removed_coords: HashSet<usize> = leg
        .joints()
        .iter()
        .filter(|j| removed.contains_key(&j.child))
        .flat_map(|j| j.coordinates.iter().map(|c| c.index()))
        .collect();
    // ---- the leg without its feet ----
    let mut mb = ModelBuilder::new(format!("{}_talusfoot{}", leg.name, opts.dof.count()));
    mb.set_gravity(leg.gravity);
    for (b, body) in leg.bodies().iter().enumerate().skip(1) {
        if !removed.contains_key(&BodyId(b as u32)) {
            mb.add_body(body.name.clone(), body.mass, body.com, body.inertia);
        }
    }
    for j in leg.joints() {
        if removed.contains_key(&j.child) {
            continue;
        }
        let local: HashMap<usize, usize> = j
            .coordinates
            .iter()
            .enumerate()
            .map(|(k, c)| (c.index(), k))
            .collect();
        let axes: [AxisSpec; 6] = std::array::from_fn(|i| {
            let a = &j.transform.axes[i];
            AxisSpec {
                axis: a.axis,
                coordinate: a.coordinate.and_then(|c| local.get(&c.index()).copied()),
                function: a.function.clone(),
            }
        });
        mb.add_joint(JointSpec {
            name: j.name.clone(),
            joint_type: j.joint_type,
            parent: bname(leg, j.parent),
            child: bname(leg, j.child),
            parent_from_f: j.parent_from_f,
            child_from_m: j.child_from_m,
            coordinates: j
                .coordinates
                .iter()
                .map(|&c| coordinate_spec(leg, c))
                .collect(),
            axes,
        });
    }
    let leg_markers: HashSet<String> = leg.markers().iter().map(|m| m.name.clone()).collect();
    let foot_mass = opts.foot_mass_fraction * body_mass;
    for (side, mount) in &mounts {
        let skip = |n: &str| leg_markers.contains(n);
        add_foot(&mut mb, &def, opts, *side, mount, foot_mass, &skip)?;
        for r in def.markers.iter() {
            let n = format!("{}{}", side.prefix(), r.str("name")?);
            if skip(&n) && !report.skipped_markers.contains(&n) {
                report.skipped_markers.push(n);
            }
        }
    }
    report.new_foot_mass = foot_mass * mounts.len() as f64;
    // Default poses of both models (shank poses agree: same joints above the ankle).
    let skeleton = mb.build()?;
    let mut ws_new = Workspace::new(&skeleton);
    ws_new.update_positions(&skeleton, &skeleton.default_q());
    let mut ws_leg = Workspace::new(leg);
    ws_leg.update_positions(leg, &leg.default_q());
    let new_pose = |name: &str| -> Result<talus_model::Transform, FootError> {
        let id = skeleton
            .find_body(name)
            .ok_or_else(|| gerr(format!("internal: no new body '{name}'")))?;
        Ok(*ws_new.pose(id))
    };
    // Region boundaries along the new calcaneus's x axis: Chopart, TMT and MTP centres.
    let mut bounds: HashMap<char, [f64; 3]> = HashMap::new();
    for (side, _) in &mounts {
        let s = side.suffix();
        let calcn = new_pose(&format!("calcn_{s}"))?;
        let x = |b: &str| -> Result<f64, FootError> {
            Ok(calcn.inverse().apply(&new_pose(&format!("{b}_{s}"))?.p).x)
        };
        bounds.insert(side.prefix(), [x("midfoot")?, x("forefoot")?, x("toes")?]);
    }
    let rules: HashMap<String, String> = def
        .extrinsic
        .iter()
        .map(|r| {
            Ok((
                r.str("muscle")?.to_string(),
                r.str("insertion_segment")?.to_string(),
            ))
        })
        .collect::<Result<_, FootError>>()?;
    // Moves a point on a removed body: returns (new body, new location).
    let relocate =
        |old: BodyId, loc: &Vec3, cap: Option<&str>| -> Result<(String, Vec3), FootError> {
            let (side, seg) = removed[&old];
            let g = ws_leg.point_position(old, loc);
            let s = side.suffix();
            let region = match seg {
                "talus" => "talus",
                "toes" => "toes",
                _ => {
                    let calcn = new_pose(&format!("calcn_{s}"))?;
                    let x = calcn.inverse().apply(&g).x;
                    let b = bounds[&side.prefix()];
                    if x < b[0] {
                        "calcn"
                    } else if x < b[1] {
                        "midfoot"
                    } else if x < b[2] {
                        "forefoot"
                    } else {
                        "toes"
                    }
                }
            };
            let seg = match cap {
                Some(c) if seg_rank(region) > seg_rank(c) => c,
                _ => region,
            };
            let name = format!("{seg}_{s}");
            let local = new_pose(&name)?.inverse().apply(&g);
            Ok((name, local))
        };
    let convert_path = |owner: &str,
                        path: &GeometryPath,
                        rule: Option<&str>,
                        report: &mut GraftReport|
     -> Result<PathSpec, FootError> {
        let last_foot = path
            .points
            .iter()
            .rposition(|p| removed.contains_key(&p.body()));
        let mut points = Vec::with_capacity(path.points.len());
        for (k, p) in path.points.iter().enumerate() {
            let body = p.body();
            let on_foot = removed.contains_key(&body);
            let cap = if Some(k) == last_foot { rule } else { None };
            let (new_body, new_loc) = match p {
                PathPoint::Fixed { location, .. } | PathPoint::Conditional { location, .. } => {
                    if on_foot {
                        let (b, l) = match cap {
                            // The insertion goes to the rule's segment whatever its region.
                            Some(c) => {
                                let (side, _) = removed[&body];
                                let name = format!("{c}_{}", side.suffix());
                                let g = ws_leg.point_position(body, location);
                                (name.clone(), new_pose(&name)?.inverse().apply(&g))
                            }
                            None => relocate(body, location, rule)?,
                        };
                        report.moved.push((
                            owner.to_string(),
                            p.name().to_string(),
                            bname(leg, body),
                            b.clone(),
                        ));
                        (b, l)
                    } else {
                        (bname(leg, body), *location)
                    }
                }
                PathPoint::Moving { .. } => {
                    if on_foot {
                        return Err(gerr(format!(
                            "{owner}: moving path point '{}' on a foot body",
                            p.name()
                        )));
                    }
                    (bname(leg, body), Vec3::zeros())
                }
            };
            points.push(match p {
                PathPoint::Fixed { name, .. } => PathPointSpec::Fixed {
                    name: name.clone(),
                    body: new_body,
                    location: new_loc,
                },
                PathPoint::Conditional {
                    name,
                    coordinate,
                    range,
                    ..
                } => {
                    if removed_coords.contains(&coordinate.index()) {
                        return Err(gerr(format!(
                            "{owner}: conditional point '{name}' depends on removed coordinate '{}'",
                            leg.coordinate(*coordinate).name
                        )));
                    }
                    PathPointSpec::Conditional {
                        name: name.clone(),
                        body: new_body,
                        location: new_loc,
                        coordinate: leg.coordinate(*coordinate).name.clone(),
                        range: *range,
                    }
                }
                PathPoint::Moving {
                    name,
                    components,
                    default,
                    ..
                } => {
                    let mut comps: [Option<(String, talus_model::Function)>; 3] =
                        [None, None, None];
                    for (i, c) in components.iter().enumerate() {
                        if let Some((cid, f)) = c {
                            if removed_coords.contains(&cid.index()) {
                                return Err(gerr(format!(
                                    "{owner}: moving point '{name}' depends on a removed coordinate"
                                )));
                            }
                            comps[i] = Some((leg.coordinate(*cid).name.clone(), f.clone()));
                        }
                    }
                    PathPointSpec::Moving {
                        name: name.clone(),
                        body: new_body,
                        components: comps,
                        default: *default,
                    }
                }
            });
        }
        // Points map one to one, so the wraps' point ranges stay valid.
        let wraps = path
            .wraps
            .iter()
            .map(|w| talus_model::PathWrapSpec {
                wrap_object: leg.wrap_object(w.wrap_object).name.clone(),
                method: w.method,
                range: w.range,
            })
            .collect();
        Ok(PathSpec { points, wraps })
    };
    // ---- wrap objects ----
    let mut dropped_wraps: HashSet<String> = HashSet::new();
    for w in leg.wrap_objects() {
        if removed.contains_key(&w.body) {
            dropped_wraps.insert(w.name.clone());
            report.dropped.push(format!(
                "wrap object '{}' on removed body '{}'",
                w.name,
                bname(leg, w.body)
            ));
        } else {
            mb.add_wrap_object(talus_model::WrapObjectSpec {
                name: w.name.clone(),
                body: bname(leg, w.body),
                body_from_wrap: w.body_from_wrap,
                shape: w.shape.clone(),
                quadrant: w.quadrant,
                active: w.active,
            });
        }
    }
    let strip_wraps = |mut p: PathSpec| {
        p.wraps.retain(|w| !dropped_wraps.contains(&w.wrap_object));
        p
    };
    // ---- forces ----
    for l in leg.ligaments() {
        let p = strip_wraps(convert_path(&l.name, &l.path, None, &mut report)?);
        mb.add_ligament(l.name.clone(), p, l.resting_length, l.law.clone());
    }
    for a in leg.actuators() {
        let p = strip_wraps(convert_path(&a.name, &a.path, None, &mut report)?);
        mb.add_actuator(a.name.clone(), p, a.optimal_force, a.control_range);
    }
    for m in leg.muscles() {
        let base = m
            .name
            .strip_suffix("_r")
            .or_else(|| m.name.strip_suffix("_l"))
            .unwrap_or(&m.name);
        let rule = rules.get(base).map(String::as_str);
        if rule.is_none()
            && m.path
                .points
                .iter()
                .any(|p| removed.contains_key(&p.body()))
        {
            report.unruled_muscles.push(m.name.clone());
        }
        let p = strip_wraps(convert_path(&m.name, &m.path, rule, &mut report)?);
        mb.add_muscle(m.clone(), p);
    }
    // ---- markers of the leg ----
    for mk in leg.markers() {
        if removed.contains_key(&mk.body) {
            let (b, l) = relocate(mk.body, &mk.location, None)?;
            report.moved.push((
                mk.name.clone(),
                mk.name.clone(),
                bname(leg, mk.body),
                b.clone(),
            ));
            mb.add_marker(mk.name.clone(), b, l, mk.fixed);
        } else {
            mb.add_marker(mk.name.clone(), bname(leg, mk.body), mk.location, mk.fixed);
        }
    }
    // ---- couplers ----
    for c in leg.couplers() {
        if removed_coords.contains(&c.independent.index())
            || removed_coords.contains(&c.dependent.index())
        {
            report.dropped.push(format!(
                "coordinate coupler '{}' (uses a removed coordinate)",
                c.name
            ));
            continue;
        }
        mb.add_coupler(
            c.name.clone(),
            leg.coordinate(c.independent).name.clone(),
            leg.coordinate(c.dependent).name.clone(),
            c.function.clone(),
            c.enforced,
        );
    }
    Ok((mb.build()?, report))
}
