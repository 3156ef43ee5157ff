//! Paths rerouted at the metatarsal heads (`data/rerouted_paths.csv`; README "Rerouted paths").
//!
//! The KUL paths of several toe muscles cross the MTP joint on the wrong side of its axis, and
//! the plantar-fascia bands do not wrap the metatarsal heads (issue 12). Each listed path is
//! rebuilt by a rule relative to the MTP joint: the **head point** `p_head` of a path is the
//! point of the MTP flexion axis (8-DOF `metatarsophalangeal_pfdf`, the KUL axis through the
//! joint centre, which runs along the metatarsal heads) at the mediolateral position `z` of the
//! path's toe insertion. With `up` the superior direction and `fwd` the anterior direction
//! perpendicular to that axis, and `R_head` = [`HEAD_RADIUS`] (`R` below):
//! * `plantar` (flexors): forefoot points anterior of `p_head` are dropped, a forefoot via point
//!   is placed at `p_head - R up` (under the head and sesamoids) and the toe insertion at
//!   `p_head - R up + 2R fwd` (plantar base of the proximal phalanx, [`FLEXOR_DISTAL`]);
//! * `dorsal` (extensors): the same with `+R up` and `3R fwd` ([`EXTENSOR_DISTAL`]); a path ending on the forefoot (EDB) gets its
//!   insertion on the toes;
//! * `transverse` (adductor hallucis, transverse head): the forefoot via points between origin
//!   and insertion are dropped (the head runs across the forefoot), then `plantar`;
//! * `windlass` (plantar fascia bands): the forefoot via point is replaced by a wrap over a
//!   cylinder of radius `R` at `p_head` on the forefoot (quadrant `-y`: the plantar side), its
//!   axis normal to the plane of the band and the superior direction (2.5 to 25 degrees from the
//!   MTP axis, band 5 to band 1; [`Heads::band_axis`]), the insertion as `plantar`; the resting length keeps the
//!   KUL neutral-pose strain (set by [`windlass_resting_lengths`] once the model is built);
//! * `origin_y` (a column, any rule): the origin is moved to that height, `x` and `z` kept.

use talus_dynamics::{Workspace, path_length};
use talus_model::{
    LigamentId, Mat3, Model, PathWrapSpec, Transform, Vec3, WrapObjectSpec, WrapQuadrant, WrapShape,
};

use crate::data::{Definition, Table};
use crate::{FootError, Side};

/// Radius (m) of the metatarsal head: the offset of the rerouted points from the MTP axis and
/// the windlass cylinders' radius. D'Hondt et al. 2024's `MetatarsalHead_r` wrap cylinder
/// (r = 0.0095 m; foot-model-sources.md 1.2).
pub const HEAD_RADIUS: f64 = 0.0095;
/// Distance of a rerouted flexor's (and fascia band's) toe insertion distal of its via point,
/// in head radii: 2 R = 19 mm, the base of the proximal phalanx (so the path stays plantar to
/// the axis down to 63 degrees of plantarflexion).
pub const FLEXOR_DISTAL: f64 = 2.0;
/// The same for an extensor: 3 R = 28.5 mm, over the proximal phalanx where the short extensors
/// join the extensor expansion (dorsal to the axis up to 71 degrees of dorsiflexion).
pub const EXTENSOR_DISTAL: f64 = 3.0;
/// Length (m) of each windlass cylinder along the MTP axis (D'Hondt's 0.05 m is for one
/// cylinder under all five heads; each band's cylinder spans about one head).
pub const HEAD_CYLINDER_LENGTH: f64 = 0.02;

/// How a listed path is rebuilt.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Rule {
    Plantar,
    Dorsal,
    Transverse,
    Windlass,
}

/// The MTP geometry the rules use, in the forefoot frame (right side).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Heads {
    centre: Vec3,
    axis: Vec3,
    up: Vec3,
    fwd: Vec3,
}

impl Heads {
    /// From the 8-DOF `metatarsophalangeal_pfdf` row of `joints.csv`.
    pub(crate) fn new(def: &Definition) -> Result<Heads, FootError> {
        let row = def
            .joints
            .iter()
            .find(|r| {
                r.str("dof").is_ok_and(|d| d == "8")
                    && r.str("coordinate")
                        .is_ok_and(|c| c == "metatarsophalangeal_pfdf_r")
            })
            .ok_or_else(|| FootError::Data {
                file: "joints.csv".into(),
                line: 0,
                field: "coordinate".into(),
                message: "no 8-DOF metatarsophalangeal_pfdf_r row".into(),
            })?;
        let centre = row.vec3("loc")?;
        let axis = row.vec3("axis")?.normalize();
        let up = (Vec3::y() - axis * axis.y).normalize();
        let fwd = up.cross(&axis).normalize();
        Ok(Heads {
            centre,
            axis,
            up,
            fwd,
        })
    }

    /// The head point at mediolateral position `z` (forefoot frame).
    fn head(&self, z: f64) -> Vec3 {
        self.centre + self.axis * ((z - self.centre.z) / self.axis.z)
    }

    /// The wrap cylinder's pose on the forefoot of `side`: origin at the head point, z along
    /// `axis` (unit, right side), y the superior direction normal to it (quadrant -y: plantar).
    fn cylinder_pose(&self, head: Vec3, axis: Vec3, side: Side) -> Transform {
        let m = |v: Vec3| crate::foot::mirror_point(side, v);
        let y = (Vec3::y() - axis * axis.y).normalize();
        let x = y.cross(&axis);
        let (x, y) = (m(x), m(y));
        Transform::new(Mat3::from_columns(&[x, y, x.cross(&y)]), m(head))
    }

    /// A windlass cylinder's axis: normal to the plane of the band (its origin `o` and head
    /// point `head`, forefoot frame) and the superior direction, so that the band lies in a
    /// plane normal to the axis in the default pose (OpenSim's cylinder tangents are exact
    /// there); it is 2.5 (band 5) to 25 (band 1) degrees from the MTP axis.
    pub(crate) fn band_axis(&self, o: Vec3, head: Vec3) -> Vec3 {
        let a = (head - o).cross(&Vec3::y()).normalize();
        if a.dot(&self.axis) < 0.0 { -a } else { a }
    }
}

/// One row of `data/rerouted_paths.csv`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RerouteRule {
    /// Element name (right side, no suffix).
    pub name: String,
    /// How the path crosses the MTP joint.
    pub rule: Rule,
    /// If given: the origin (first point) is moved to this height `y` (m, its segment frame),
    /// keeping `x` and `z` (README "Rerouted paths").
    pub origin_y: Option<f64>,
}

/// The rerouting rules (`data/rerouted_paths.csv`).
pub(crate) fn rules(def: &Definition) -> Result<Vec<RerouteRule>, FootError> {
    reroute_rules(&def.rerouted)
}

fn reroute_rules(t: &Table) -> Result<Vec<RerouteRule>, FootError> {
    let mut out = Vec::new();
    for r in t.iter() {
        let rule = match r.str("rule")? {
            "plantar" => Rule::Plantar,
            "dorsal" => Rule::Dorsal,
            "transverse" => Rule::Transverse,
            "windlass" => Rule::Windlass,
            other => {
                return Err(FootError::Data {
                    file: t.file.into(),
                    line: r.line,
                    field: "rule".into(),
                    message: format!("unknown rule '{other}'"),
                });
            }
        };
        let origin_y = match r.str("origin_y")? {
            "-" => None,
            _ => Some(r.num("origin_y")?),
        };
        out.push(RerouteRule {
            name: r.str("name")?.to_string(),
            rule,
            origin_y,
        });
    }
    Ok(out)
}

/// A rerouted path: its points (definition segments, right side) and, for `windlass`, the
/// wrap cylinder's head point.
pub(crate) struct Rerouted {
    pub points: Vec<(String, Vec3)>,
    pub cylinder_at: Option<Vec3>,
}

/// Applies `rule` to the KUL path `pts` of element `name`.
pub(crate) fn reroute(
    heads: &Heads,
    rr: &RerouteRule,
    mut pts: Vec<(String, Vec3)>,
) -> Result<Rerouted, FootError> {
    let (name, rule) = (rr.name.as_str(), rr.rule);
    if let (Some(y), Some(first)) = (rr.origin_y, pts.first_mut()) {
        first.1.y = y;
    }
    let bad = |m: &str| FootError::Data {
        file: "rerouted_paths.csv".into(),
        line: 0,
        field: "name".into(),
        message: format!("{name}: {m}"),
    };
    let first_toe = pts.iter().position(|(s, _)| s == "toes");
    // The mediolateral position of the insertion, in the forefoot frame.
    let z = match first_toe {
        Some(t) => heads.centre.z + pts[t].1.z,
        None if rule == Rule::Dorsal => pts.last().map(|p| p.1.z).ok_or_else(|| bad("empty"))?,
        None => return Err(bad("the path has no point on the toes")),
    };
    let head = heads.head(z);
    let side_sign = if rule == Rule::Dorsal { 1.0 } else { -1.0 };
    let via = head + heads.up * (side_sign * HEAD_RADIUS);
    let distal = if rule == Rule::Dorsal {
        EXTENSOR_DISTAL
    } else {
        FLEXOR_DISTAL
    };
    let insertion = via + heads.fwd * (distal * HEAD_RADIUS) - heads.centre;
    let t = first_toe.unwrap_or(pts.len());
    let (before, after) = pts.split_at(t);
    let mut out: Vec<(String, Vec3)> = before
        .iter()
        .enumerate()
        .filter(|(k, (seg, p))| {
            seg != "forefoot"
                || *k == 0
                || match rule {
                    Rule::Plantar | Rule::Dorsal => p.x <= head.x,
                    Rule::Transverse | Rule::Windlass => false,
                }
        })
        .map(|(_, p)| p.clone())
        .collect();
    if out.is_empty() {
        return Err(bad("no origin left"));
    }
    if rule != Rule::Windlass {
        out.push(("forefoot".into(), via));
    }
    out.push(("toes".into(), insertion));
    out.extend(after.iter().skip(1).cloned());
    Ok(Rerouted {
        points: out,
        cylinder_at: (rule == Rule::Windlass).then_some(head),
    })
}

/// The wrap cylinder `name` on `forefoot` at head point `head` (right-side coordinates) and
/// the path's wrap over it.
pub(crate) fn head_cylinder(
    heads: &Heads,
    name: String,
    forefoot: String,
    (head, axis): (Vec3, Vec3),
    side: Side,
) -> (WrapObjectSpec, PathWrapSpec) {
    let mut w = WrapObjectSpec::new(
        name.clone(),
        forefoot,
        heads.cylinder_pose(head, axis, side),
        WrapShape::Cylinder {
            radius: HEAD_RADIUS,
            length: HEAD_CYLINDER_LENGTH,
        },
    );
    w.quadrant = WrapQuadrant::Half { axis: 1, sign: -1 };
    (w, PathWrapSpec::new(name))
}

/// Wrap object `w` (on a foot segment) with its position and size scaled by `k` (README
/// "Scaling to the host").
pub(crate) fn scaled_wrap(mut w: WrapObjectSpec, k: f64) -> WrapObjectSpec {
    w.body_from_wrap.p *= k;
    if let WrapShape::Cylinder { radius, length } = &mut w.shape {
        *radius *= k;
        *length *= k;
    }
    w
}

/// Sets each windlass ligament's resting length so that its strain in the default pose is
/// the KUL path's (`kul_strain` per ligament name). The default pose has every foot angle 0.
pub(crate) fn windlass_resting_lengths(model: &mut Model, kul_strain: &[(String, f64)]) {
    let q = model.default_q();
    let mut ws = Workspace::new(model);
    ws.update_positions(model, &q);
    let updates: Vec<(usize, f64)> = model
        .ligaments()
        .iter()
        .enumerate()
        .filter_map(|(k, l)| {
            let (_, eps) = kul_strain.iter().find(|(n, _)| *n == l.name)?;
            Some((k, path_length(model, &ws, &l.path, &q) / (1.0 + eps)))
        })
        .collect();
    for (k, l0) in updates {
        *model.ligament_mut(LigamentId(k as u32)).resting_length = l0;
    }
}

/// Where segment `seg`'s origin lies in the calcaneus frame in the default pose (every foot
/// angle 0, no frame rotations): the sum of the joint centres from the calcaneus down.
pub(crate) fn neutral_origin(def: &Definition, seg: &str) -> Result<Vec3, FootError> {
    let mut o = Vec3::zeros();
    if seg == "calcn" {
        return Ok(o);
    }
    for (joint, child) in [
        ("chopart", "midfoot"),
        ("tarsometatarsal", "forefoot"),
        ("metatarsophalangeal", "toes"),
    ] {
        let row = def
            .joints
            .iter()
            .find(|r| r.str("joint").is_ok_and(|j| j == joint))
            .ok_or_else(|| FootError::Data {
                file: "joints.csv".into(),
                line: 0,
                field: "joint".into(),
                message: format!("no row for {joint}"),
            })?;
        o += row.vec3("loc")?;
        if child == seg {
            return Ok(o);
        }
    }
    Err(FootError::Data {
        file: "rerouted_paths.csv".into(),
        line: 0,
        field: "name".into(),
        message: format!("a windlass path point on '{seg}' (calcn, midfoot, forefoot, toes only)"),
    })
}

/// The default-pose length of a path of fixed points on the calcaneus and distal segments.
pub(crate) fn neutral_polyline_length(
    def: &Definition,
    pts: &[(String, Vec3)],
) -> Result<f64, FootError> {
    let mut g = Vec::new();
    for (s, p) in pts {
        g.push(neutral_origin(def, s)? + p);
    }
    Ok(g.windows(2).map(|w| (w[1] - w[0]).norm()).sum())
}
