//! Grafting the five-segment foot onto a lower-limb model (gait2354, gait2392, ...).
//!
//! The leg's `talus_<s>`, `calcn_<s>` and `toes_<s>` are removed with their joints; the new
//! foot hangs from the leg's ankle frame F in the shank. An extrinsic muscle's points on the
//! removed bodies are replaced by its KUL foot path (`extrinsic_muscles.csv`), its fibre and
//! tendon slack lengths scaled with its default-pose length; every other path point and marker
//! on a removed body is moved onto a new segment with its position in the default pose
//! unchanged; an 8-DOF graft turns its ankle and subtalar joints about the host's axes (README
//! "Grafting"). The new feet take the removed bodies' mass, so the host's total mass is kept
//! (README "Masses").

use std::collections::{HashMap, HashSet};

use talus_dynamics::{Workspace, path_length};
use talus_model::{
    AxisSpec, BodyId, CoordinateSpec, GeometryPath, JointSpec, Mat3, Model, ModelBuilder,
    PathPoint, PathPointSpec, PathSpec, Transform, Vec3,
};

use crate::data::Definition;
use crate::foot::{FOOT_SEGMENTS, Mount, add_foot, check_options};
use crate::{FootError, FootOptions, GraftMass, Side};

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
    /// `(muscle, host foot points, new foot points, insertion segment)` for every muscle whose
    /// foot points were replaced by its KUL foot path (`extrinsic_muscles.csv`).
    pub replaced: Vec<(String, usize, usize, String)>,
    /// `(side, host ankle-to-MTP distance m, KUL's m, scale factor)` per scaled foot: the
    /// factor is the same on the three axes (README "Scaling to the host").
    pub scales: Vec<(Side, f64, f64, f64)>,
    /// `(muscle, grafted / host default-pose path length)`: the factor applied to its optimal
    /// fibre and tendon slack lengths.
    pub length_ratios: Vec<(String, f64)>,
    /// Muscles with foot points that have no insertion rule (region rule used for all points).
    pub unruled_muscles: Vec<String>,
    /// Mass of the removed bodies, both sides (kg).
    pub old_foot_mass: f64,
    /// Mass of the new foot segments, both sides (kg).
    pub new_foot_mass: f64,
    /// Total mass of the host model (kg).
    pub host_mass: f64,
    /// Total mass of the grafted model (kg): `host_mass` with [`GraftMass::Host`].
    pub grafted_mass: f64,
    /// `(body, mass kg)` of every new foot segment, per side proximal to distal.
    pub segment_masses: Vec<(String, f64)>,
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

/// Replaces the leg model's feet with the five-segment foot on `opts.sides`.
///
/// The leg must have, per side `s`, a body `calcn_<s>` (and optionally `talus_<s>` and
/// `toes_<s>`) whose only descendants are those bodies; the joint into the most proximal of
/// them is the ankle, and its parent body and frame F carry the new ankle.
///
/// Masses (README "Masses"): with [`GraftMass::Host`] (the default) each new foot weighs what
/// the removed bodies of its side weighed, so the total mass is the host's; with
/// [`GraftMass::Fraction`] it weighs `opts.foot_mass_fraction` of `opts.body_mass` (default:
/// the leg model's total mass). Either way the five segments share it in the KUL proportions,
/// their centres of mass are the KUL ones and their inertias the per-kg table times the mass.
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
    let mut report = GraftReport::default();
    let mut feet = find_old_feet(leg, opts)?;
    scale_to_host(leg, &def, opts, &mut feet, &mut report)?;
    let host_feet = weigh_old_feet(leg, &feet)?;
    report.old_foot_mass = host_feet.iter().sum();
    let removed_coords = removed_coordinates(leg, &feet.removed);
    let mut mb = leg_without_feet(leg, opts, &feet.removed);
    let foot_masses: Vec<f64> = match opts.graft_mass {
        GraftMass::Host => host_feet,
        GraftMass::Fraction => vec![opts.foot_mass_fraction * body_mass; feet.mounts.len()],
    };
    add_new_feet(
        &mut mb,
        &def,
        opts,
        leg,
        &feet.mounts,
        &foot_masses,
        &mut report,
    )?;
    report.new_foot_mass = foot_masses.iter().sum();
    let skeleton = mb.build()?;
    report.host_mass = leg.total_mass();
    report.grafted_mass = skeleton.total_mass();
    for (side, _) in &feet.mounts {
        for seg in FOOT_SEGMENTS {
            let name = format!("{seg}_{}", side.suffix());
            let b = skeleton
                .find_body(&name)
                .ok_or_else(|| graft_error(leg, format!("internal: no new body '{name}'")))?;
            report.segment_masses.push((name, skeleton.body(b).mass));
        }
    }
    let mover = Relocator::new(leg, &skeleton, &feet, &removed_coords)?;
    let rules = extrinsic_rules(&def)?;
    let dropped_wraps = copy_wrap_objects(&mut mb, leg, &feet.removed, &mut report);
    add_forces(&mut mb, &mover, &rules, &dropped_wraps, &mut report)?;
    add_leg_markers(&mut mb, &mover, &mut report)?;
    add_couplers(&mut mb, leg, &removed_coords, &mut report);
    let mut model = mb.build()?;
    let sides: Vec<Side> = feet.mounts.iter().map(|(s, _)| *s).collect();
    crate::foot::finish_model(&mut model, &def, &sides)?;
    keep_operating_points(&mut model, leg, &mut report);
    Ok((model, report))
}

/// A [`FootError::Graft`] on `leg`.
fn graft_error(leg: &Model, message: String) -> FootError {
    FootError::Graft {
        model: leg.name.clone(),
        message,
    }
}

/// The leg's feet: the bodies that go (with side and segment) and where each new foot hangs.
struct OldFeet {
    removed: HashMap<BodyId, (Side, &'static str)>,
    mounts: Vec<(Side, Mount)>,
}

/// Per side, `talus_<s>`, `calcn_<s>` and `toes_<s>` and the ankle: the joint into the most
/// proximal of them, which must hang from a shank body (not ground, not a foot body).
fn find_old_feet(leg: &Model, opts: &FootOptions) -> Result<OldFeet, FootError> {
    let gerr = |message: String| graft_error(leg, message);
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
                // The KUL foot is defined in the shank's axes: the new F has the host's ankle
                // centre and the shank body's orientation (a host F may be turned to put its
                // axis on z, as Rajagopal 2016's is).
                ankle_in_tibia: Transform::new(Mat3::identity(), ankle.parent_from_f.p),
                host_joints: match opts.dof {
                    crate::Dof::Eight => host_joints(leg, talus, calcn, j)?,
                    crate::Dof::Fifteen => None,
                },
                scale: 1.0,
            },
        ));
    }
    Ok(OldFeet { removed, mounts })
}

/// Sets each mount's scale to the host's ankle-to-MTP distance over the KUL foot's (README
/// "Scaling to the host"), reported in `scales`; 1 when `opts.scale_to_host` is off or the
/// host has no toes body on that side.
fn scale_to_host(
    leg: &Model,
    def: &Definition,
    opts: &FootOptions,
    feet: &mut OldFeet,
    report: &mut GraftReport,
) -> Result<(), FootError> {
    if !opts.scale_to_host {
        return Ok(());
    }
    let kul = crate::reroute::neutral_origin(def, "toes")? + kul_subtalar(def)?;
    let mut ws = Workspace::new(leg);
    ws.update_positions(leg, &leg.default_q());
    for (side, mount) in &mut feet.mounts {
        let Some(toes) = leg.find_body(&format!("toes_{}", side.suffix())) else {
            continue;
        };
        let Some(mtp) = leg.body(toes).joint.map(|j| &leg.joints()[j.index()]) else {
            continue;
        };
        let tibia = leg
            .find_body(&mount.tibia)
            .ok_or_else(|| graft_error(leg, "internal: no shank body".into()))?;
        let ankle = ws.pose(tibia).apply(&mount.ankle_in_tibia.p);
        let head = ws.pose(mtp.parent).apply(&mtp.parent_from_f.p);
        let host = (head - ankle).norm();
        mount.scale = host / kul.norm();
        report.scales.push((*side, host, kul.norm(), mount.scale));
    }
    Ok(())
}

/// The KUL subtalar centre in the talus frame (the ankle centre is the talus origin).
fn kul_subtalar(def: &Definition) -> Result<Vec3, FootError> {
    def.joints
        .iter()
        .find(|r| r.str("joint").is_ok_and(|j| j == "subtalar"))
        .ok_or_else(|| FootError::Data {
            file: "joints.csv".into(),
            line: 0,
            field: "joint".into(),
            message: "no subtalar row".into(),
        })?
        .vec3("loc")
}

/// The one driven rotation axis (in F) of a joint whose only coordinate turns it by its own
/// value and whose other axes are constant zero; `None` otherwise.
fn single_axis(j: &talus_model::Joint) -> Option<Vec3> {
    if j.coordinates.len() != 1 {
        return None;
    }
    let mut axis = None;
    for (k, a) in j.transform.axes.iter().enumerate() {
        match a.coordinate {
            Some(_) if k < 3 && axis.is_none() => {
                let f = &a.function;
                if f.value(0.0).abs() > 1e-12 || (f.value(1.0) - 1.0).abs() > 1e-12 {
                    return None;
                }
                axis = Some(a.axis.normalize());
            }
            Some(_) => return None,
            None if a.function.value(0.0).abs() > 1e-12 => return None,
            None => {}
        }
    }
    axis
}

/// The host's ankle (into `top`) and subtalar (into `calcn`, from `talus`) axes in the new
/// foot's frames at the host's default pose (README "Grafting"): `None` without a host talus
/// or when either joint is not a single rotation by its coordinate.
fn host_joints(
    leg: &Model,
    talus: Option<BodyId>,
    calcn: BodyId,
    ankle: talus_model::JointId,
) -> Result<Option<crate::foot::HostJoints>, FootError> {
    let Some(talus) = talus else { return Ok(None) };
    let ankle = &leg.joints()[ankle.index()];
    let Some(sub) = leg.body(calcn).joint.map(|j| &leg.joints()[j.index()]) else {
        return Ok(None);
    };
    let (Some(a_axis), Some(s_axis)) = (single_axis(ankle), single_axis(sub)) else {
        return Ok(None);
    };
    if sub.parent != talus {
        return Err(graft_error(
            leg,
            format!(
                "the subtalar joint '{}' does not hang from the talus",
                sub.name
            ),
        ));
    }
    let mut ws = Workspace::new(leg);
    ws.update_positions(leg, &leg.default_q());
    // The new talus frame at the default pose: the new F in ground (the new ankle is at 0),
    // the host's ankle centre in the shank's axes.
    let f = ankle.parent_from_f;
    let g_f = ws
        .pose(ankle.parent)
        .compose(&Transform::new(Mat3::identity(), f.p));
    let g_s = ws.pose(talus).compose(&sub.parent_from_f);
    let to_talus = g_f.inverse();
    Ok(Some(crate::foot::HostJoints {
        ankle_axis: f.r * a_axis,
        subtalar_centre: to_talus.apply(&g_s.p),
        subtalar_axis: to_talus.r * (g_s.r * s_axis),
    }))
}

/// The mass of the removed bodies per mount (in `feet.mounts`' order), checking that no
/// other body hangs from them.
fn weigh_old_feet(leg: &Model, feet: &OldFeet) -> Result<Vec<f64>, FootError> {
    let removed = &feet.removed;
    let mut mass = vec![0.0; feet.mounts.len()];
    for (b, body) in leg.bodies().iter().enumerate().skip(1) {
        let id = BodyId(b as u32);
        if let Some((side, _)) = removed.get(&id) {
            let k = feet
                .mounts
                .iter()
                .position(|(s, _)| s == side)
                .ok_or_else(|| graft_error(leg, "internal: removed body without mount".into()))?;
            mass[k] += body.mass;
        } else if let Some(p) = body.parent
            && removed.contains_key(&p)
        {
            return Err(graft_error(
                leg,
                format!(
                    "body '{}' hangs from the foot body '{}'",
                    body.name,
                    bname(leg, p)
                ),
            ));
        }
    }
    Ok(mass)
}

/// Indices of the coordinates of the joints into removed bodies.
fn removed_coordinates(
    leg: &Model,
    removed: &HashMap<BodyId, (Side, &'static str)>,
) -> HashSet<usize> {
    leg.joints()
        .iter()
        .filter(|j| removed.contains_key(&j.child))
        .flat_map(|j| j.coordinates.iter().map(|c| c.index()))
        .collect()
}

/// A builder holding the leg's gravity, bodies and joints without the removed bodies.
fn leg_without_feet(
    leg: &Model,
    opts: &FootOptions,
    removed: &HashMap<BodyId, (Side, &'static str)>,
) -> ModelBuilder {
    let mut mb = ModelBuilder::new(format!("{}_talusfoot{}", leg.name, opts.dof.count()));
    mb.set_gravity(leg.gravity);
    for (b, body) in leg.bodies().iter().enumerate().skip(1) {
        if !removed.contains_key(&BodyId(b as u32)) {
            mb.add_body(body.name.clone(), body.mass, body.com, body.inertia);
        }
    }
    for j in leg.joints() {
        if !removed.contains_key(&j.child) {
            mb.add_joint(joint_spec(leg, j));
        }
    }
    mb
}

/// A leg joint as a spec: bodies and coordinates by name, axes on the joint's own coordinates.
fn joint_spec(leg: &Model, j: &talus_model::Joint) -> JointSpec {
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
    JointSpec {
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
    }
}

/// The new foot on every mount with its mass (kg, split by [`add_foot`]), without the foot markers whose names the leg already uses
/// (reported as skipped).
fn add_new_feet(
    mb: &mut ModelBuilder,
    def: &Definition,
    opts: &FootOptions,
    leg: &Model,
    mounts: &[(Side, Mount)],
    foot_masses: &[f64],
    report: &mut GraftReport,
) -> Result<(), FootError> {
    let leg_markers: HashSet<String> = leg.markers().iter().map(|m| m.name.clone()).collect();
    for ((side, mount), &foot_mass) in mounts.iter().zip(foot_masses) {
        let skip = |n: &str| leg_markers.contains(n);
        add_foot(mb, def, opts, *side, mount, foot_mass, &skip)?;
        for r in def.markers.iter() {
            let n = format!("{}{}", side.prefix(), r.str("name")?);
            if skip(&n) && !report.skipped_markers.contains(&n) {
                report.skipped_markers.push(n);
            }
        }
    }
    Ok(())
}

/// An extrinsic muscle's graft rule (`extrinsic_muscles.csv`, README "Grafting").
#[derive(Debug, Clone)]
struct ExtrinsicRule {
    /// Segment of the insertion (the last point of `foot_path`).
    segment: String,
    /// The KUL foot part of the path (definition segments, right side), origin side first,
    /// rebuilt at the metatarsal heads for the long toe flexors and extensors.
    foot_path: Vec<(String, Vec3)>,
}

/// The extrinsic muscles' rules by muscle name without side suffix, under every alias too.
fn extrinsic_rules(def: &Definition) -> Result<HashMap<String, ExtrinsicRule>, FootError> {
    let heads = crate::reroute::Heads::new(def)?;
    let reroutes = crate::reroute::rules(def)?;
    let mut out = HashMap::new();
    for r in def.extrinsic.iter() {
        let name = r.str("muscle")?;
        let pts = r.points("foot_path")?;
        let foot_path = crate::foot::rerouted(&heads, &reroutes, name, pts)?.points;
        let rule = ExtrinsicRule {
            segment: r.str("insertion_segment")?.to_string(),
            foot_path,
        };
        if rule.foot_path.last().map(|p| p.0.as_str()) != Some(rule.segment.as_str()) {
            return Err(FootError::Data {
                file: "extrinsic_muscles.csv".into(),
                line: r.line,
                field: "foot_path".into(),
                message: format!("{name}: the path does not end on {}", rule.segment),
            });
        }
        for alias in r.str("aliases")?.split('|').filter(|a| *a != "-") {
            out.insert(alias.to_string(), rule.clone());
        }
        out.insert(name.to_string(), rule);
    }
    Ok(out)
}

/// Moves points on the removed bodies onto the new segments, their positions in both models'
/// default poses (the shanks' poses agree: same joints above the ankle) the same.
struct Relocator<'l> {
    leg: &'l Model,
    removed: &'l HashMap<BodyId, (Side, &'static str)>,
    removed_coords: &'l HashSet<usize>,
    skeleton: &'l Model,
    ws_leg: Workspace,
    ws_new: Workspace,
    /// Region boundaries along the new calcaneus's x axis, by side prefix: Chopart, TMT and
    /// MTP centres.
    bounds: HashMap<char, [f64; 3]>,
    /// Each side's foot scale.
    scales: Vec<(Side, f64)>,
}

impl<'l> Relocator<'l> {
    /// Both models in their default poses and the region boundaries of every new foot.
    fn new(
        leg: &'l Model,
        skeleton: &'l Model,
        feet: &'l OldFeet,
        removed_coords: &'l HashSet<usize>,
    ) -> Result<Self, FootError> {
        let mut ws_new = Workspace::new(skeleton);
        ws_new.update_positions(skeleton, &skeleton.default_q());
        let mut ws_leg = Workspace::new(leg);
        ws_leg.update_positions(leg, &leg.default_q());
        let mut mover = Relocator {
            leg,
            removed: &feet.removed,
            removed_coords,
            skeleton,
            ws_leg,
            ws_new,
            bounds: HashMap::new(),
            scales: feet.mounts.iter().map(|(s, m)| (*s, m.scale)).collect(),
        };
        for (side, _) in &feet.mounts {
            let s = side.suffix();
            let calcn = mover.new_pose(&format!("calcn_{s}"))?;
            let x = |b: &str| -> Result<f64, FootError> {
                Ok(calcn
                    .inverse()
                    .apply(&mover.new_pose(&format!("{b}_{s}"))?.p)
                    .x)
            };
            let b = [x("midfoot")?, x("forefoot")?, x("toes")?];
            mover.bounds.insert(side.prefix(), b);
        }
        Ok(mover)
    }

    fn gerr(&self, message: String) -> FootError {
        graft_error(self.leg, message)
    }

    /// The scale of the new foot on `side`.
    fn scale_of(&self, side: Side) -> f64 {
        self.scales
            .iter()
            .find(|(s, _)| *s == side)
            .map_or(1.0, |(_, k)| *k)
    }

    fn on_foot(&self, body: BodyId) -> bool {
        self.removed.contains_key(&body)
    }

    /// The default pose of the new body `name`.
    fn new_pose(&self, name: &str) -> Result<talus_model::Transform, FootError> {
        let id = self
            .skeleton
            .find_body(name)
            .ok_or_else(|| self.gerr(format!("internal: no new body '{name}'")))?;
        Ok(*self.ws_new.pose(id))
    }

    /// The new segment for a point at `g` (ground) on the removed segment `seg`: talus and
    /// toes stay, a calcaneus point goes by its region along the new calcaneus's x axis.
    fn region(&self, side: Side, seg: &str, g: &Vec3) -> Result<&'static str, FootError> {
        Ok(match seg {
            "talus" => "talus",
            "toes" => "toes",
            _ => {
                let calcn = self.new_pose(&format!("calcn_{}", side.suffix()))?;
                let x = calcn.inverse().apply(g).x;
                let b = self.bounds[&side.prefix()];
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
        })
    }

    /// Moves a point on a removed body to its region's segment: returns (new body, new
    /// location).
    fn relocate(&self, old: BodyId, loc: &Vec3) -> Result<(String, Vec3), FootError> {
        let (side, seg) = self.removed[&old];
        let g = self.ws_leg.point_position(old, loc);
        let name = format!("{}_{}", self.region(side, seg, &g)?, side.suffix());
        let local = self.new_pose(&name)?.inverse().apply(&g);
        Ok((name, local))
    }

    /// A leg path with its points on removed bodies moved by the region rule, each move
    /// reported; the wraps as they were (points map one to one, so their ranges stay valid).
    fn convert_path(
        &self,
        owner: &str,
        path: &GeometryPath,
        report: &mut GraftReport,
    ) -> Result<PathSpec, FootError> {
        let mut points = Vec::with_capacity(path.points.len());
        for p in &path.points {
            let (new_body, new_loc) = self.point_place(owner, p, report)?;
            points.push(self.point_spec(owner, p, new_body, new_loc)?);
        }
        let wraps = path
            .wraps
            .iter()
            .map(|w| talus_model::PathWrapSpec {
                wrap_object: self.leg.wrap_object(w.wrap_object).name.clone(),
                method: w.method,
                range: w.range,
            })
            .collect();
        Ok(PathSpec { points, wraps })
    }

    /// A ruled muscle's path: its points off the foot kept, its foot points (which must end
    /// the path) replaced by the rule's KUL foot path on the new segments (reported in
    /// `replaced`); a wrap must not range over the replaced points.
    fn graft_path(
        &self,
        owner: &str,
        path: &GeometryPath,
        rule: &ExtrinsicRule,
        report: &mut GraftReport,
    ) -> Result<PathSpec, FootError> {
        let first = path
            .points
            .iter()
            .position(|p| self.on_foot(p.body()))
            .ok_or_else(|| self.gerr(format!("internal: {owner} has no foot point")))?;
        if path.points[first..].iter().any(|p| !self.on_foot(p.body())) {
            return Err(self.gerr(format!(
                "{owner}: a point off the foot follows its foot points"
            )));
        }
        let mut points = Vec::with_capacity(first + rule.foot_path.len());
        for p in &path.points[..first] {
            let (b, l) = self.point_place(owner, p, report)?;
            points.push(self.point_spec(owner, p, b, l)?);
        }
        let (side, _) = self.removed[&path.points[first].body()];
        for (k, (seg, loc)) in rule.foot_path.iter().enumerate() {
            points.push(PathPointSpec::Fixed {
                name: format!("{owner}-foot{}", k + 1),
                body: format!("{seg}_{}", side.suffix()),
                location: crate::foot::mirror_point(side, *loc) * self.scale_of(side),
            });
        }
        let mut wraps = Vec::with_capacity(path.wraps.len());
        for w in &path.wraps {
            let name = &self.leg.wrap_object(w.wrap_object).name;
            // Below 1: to the last point, whatever their number (OpenSim's -1).
            if w.range[1] >= 1 && w.range[1] as usize > first {
                return Err(self.gerr(format!(
                    "{owner}: wrap '{name}' ranges over the foot points the graft replaces"
                )));
            }
            wraps.push(talus_model::PathWrapSpec {
                wrap_object: name.clone(),
                method: w.method,
                range: w.range,
            });
        }
        report.replaced.push((
            owner.to_string(),
            path.points.len() - first,
            rule.foot_path.len(),
            rule.segment.clone(),
        ));
        Ok(PathSpec { points, wraps })
    }

    /// The new body and location of a path point: moved by the region rule (and reported) if
    /// on a removed body; moving points on a removed body are an error.
    fn point_place(
        &self,
        owner: &str,
        p: &PathPoint,
        report: &mut GraftReport,
    ) -> Result<(String, Vec3), FootError> {
        let body = p.body();
        let on_foot = self.on_foot(body);
        Ok(match p {
            PathPoint::Fixed { location, .. } | PathPoint::Conditional { location, .. } => {
                if on_foot {
                    let (b, l) = self.relocate(body, location)?;
                    report.moved.push((
                        owner.to_string(),
                        p.name().to_string(),
                        bname(self.leg, body),
                        b.clone(),
                    ));
                    (b, l)
                } else {
                    (bname(self.leg, body), *location)
                }
            }
            PathPoint::Moving { .. } => {
                if on_foot {
                    return Err(self.gerr(format!(
                        "{owner}: moving path point '{}' on a foot body",
                        p.name()
                    )));
                }
                (bname(self.leg, body), Vec3::zeros())
            }
        })
    }

    /// The spec of a path point at its new place, coordinates by name; a point depending on a
    /// removed coordinate is an error.
    fn point_spec(
        &self,
        owner: &str,
        p: &PathPoint,
        new_body: String,
        new_loc: Vec3,
    ) -> Result<PathPointSpec, FootError> {
        let leg = self.leg;
        Ok(match p {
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
                if self.removed_coords.contains(&coordinate.index()) {
                    return Err(self.gerr(format!(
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
                let mut comps: [Option<(String, talus_model::Function)>; 3] = [None, None, None];
                for (i, c) in components.iter().enumerate() {
                    if let Some((cid, f)) = c {
                        if self.removed_coords.contains(&cid.index()) {
                            return Err(self.gerr(format!(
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
        })
    }
}

/// The leg's wrap objects not on removed bodies; returns the names of those dropped (reported).
fn copy_wrap_objects(
    mb: &mut ModelBuilder,
    leg: &Model,
    removed: &HashMap<BodyId, (Side, &'static str)>,
    report: &mut GraftReport,
) -> HashSet<String> {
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
    dropped_wraps
}

/// `p` without its wraps over dropped wrap objects.
fn strip_wraps(mut p: PathSpec, dropped_wraps: &HashSet<String>) -> PathSpec {
    p.wraps.retain(|w| !dropped_wraps.contains(&w.wrap_object));
    p
}

/// The leg's ligaments, path actuators and muscles on converted paths; a muscle takes the
/// insertion rule of its name without side suffix, and one with foot points but no rule is
/// reported.
fn add_forces(
    mb: &mut ModelBuilder,
    mover: &Relocator,
    rules: &HashMap<String, ExtrinsicRule>,
    dropped_wraps: &HashSet<String>,
    report: &mut GraftReport,
) -> Result<(), FootError> {
    let leg = mover.leg;
    for l in leg.ligaments() {
        let p = mover.convert_path(&l.name, &l.path, report)?;
        mb.add_ligament(
            l.name.clone(),
            strip_wraps(p, dropped_wraps),
            l.resting_length,
            l.law.clone(),
        );
    }
    for a in leg.actuators() {
        let p = mover.convert_path(&a.name, &a.path, report)?;
        mb.add_actuator(
            a.name.clone(),
            strip_wraps(p, dropped_wraps),
            a.optimal_force,
            a.control_range,
        );
    }
    for m in leg.muscles() {
        let base = m
            .name
            .strip_suffix("_r")
            .or_else(|| m.name.strip_suffix("_l"))
            .unwrap_or(&m.name);
        let on_foot = m.path.points.iter().any(|p| mover.on_foot(p.body()));
        let p = match rules.get(base) {
            Some(rule) if on_foot => mover.graft_path(&m.name, &m.path, rule, report)?,
            _ => {
                if on_foot {
                    report.unruled_muscles.push(m.name.clone());
                }
                mover.convert_path(&m.name, &m.path, report)?
            }
        };
        mb.add_muscle(m.clone(), strip_wraps(p, dropped_wraps));
    }
    Ok(())
}

/// Scales the optimal fibre and tendon slack lengths of every muscle whose foot path was
/// replaced by its default-pose path length ratio (grafted / host), as OpenSim's ScaleTool
/// does, so that its normalised fibre length in the default pose is the host's; the ratios are
/// reported in `length_ratios`.
fn keep_operating_points(model: &mut Model, leg: &Model, report: &mut GraftReport) {
    let (q_new, q_leg) = (model.default_q(), leg.default_q());
    let mut ws_new = Workspace::new(model);
    ws_new.update_positions(model, &q_new);
    let mut ws_leg = Workspace::new(leg);
    ws_leg.update_positions(leg, &q_leg);
    let mut ratios = Vec::new();
    for (name, ..) in &report.replaced {
        let find = |m: &Model| m.muscles().iter().position(|x| x.name == *name);
        let (Some(a), Some(b)) = (find(leg), find(model)) else {
            continue;
        };
        let l_leg = path_length(leg, &ws_leg, &leg.muscles()[a].path, &q_leg);
        let l_new = path_length(model, &ws_new, &model.muscles()[b].path, &q_new);
        ratios.push((talus_model::MuscleId(b as u32), name.clone(), l_new / l_leg));
    }
    for (b, name, k) in ratios {
        let m = model.muscle_mut(b);
        *m.optimal_fiber_length *= k;
        *m.tendon_slack_length *= k;
        report.length_ratios.push((name, k));
    }
}

/// The leg's markers, those on removed bodies moved by region (and reported).
fn add_leg_markers(
    mb: &mut ModelBuilder,
    mover: &Relocator,
    report: &mut GraftReport,
) -> Result<(), FootError> {
    let leg = mover.leg;
    for mk in leg.markers() {
        if mover.on_foot(mk.body) {
            let (b, l) = mover.relocate(mk.body, &mk.location)?;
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
    Ok(())
}

/// The leg's coordinate couplers, but those using a removed coordinate (reported as dropped).
fn add_couplers(
    mb: &mut ModelBuilder,
    leg: &Model,
    removed_coords: &HashSet<usize>,
    report: &mut GraftReport,
) {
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
}
