//! Relative foot segment angles in the anatomical planes (thesis 3.4.1, "Body Kinematics"):
//! for each consecutive pair of foot segments, the rotation of the distal segment relative to
//! the proximal one as sagittal, frontal and transverse angles, the same definition for the
//! 8- and 15-DOF foot of talus-foot (so that their results compare).
//!
//! Segments and anatomical frames. The pairs are shank-calcaneus (`tibia` -> `calcn`),
//! calcaneus-midfoot (`calcn` -> `midfoot`), midfoot-forefoot (`midfoot` -> `forefoot`) and
//! forefoot-toes (`forefoot` -> `toes`), per side (`_r`, `_l`; a side is reported when the
//! model has its five bodies). The anatomical frame of a segment is its body frame: talus-foot
//! builds both variants from the same segments (same frames, same joint centres, joints without
//! frame rotations), with OpenSim's axes x anterior, y superior, z to the right, aligned with
//! the tibia's at the neutral pose (every foot coordinate 0). The frames are therefore the same
//! in both variants, and every angle is 0 at the neutral pose.
//!
//! Angles. With `P`, `D` the `ground_from_body` rotations of the proximal and distal segment,
//! the relative rotation `R = P^T D` (the distal frame in the proximal one) is decomposed as
//! `R = Rz(s) Rx(f) Ry(t)` (body-fixed Z-X-Y, the joint coordinate system order of the ISB
//! ankle recommendation, Wu et al. 2002): `s` sagittal (about the medio-lateral axis;
//! positive: dorsiflexion, the distal segment's anterior end up), `f` frontal (about the
//! floating antero-posterior axis; positive: inversion, medial edge up), `t` transverse (about
//! the distal vertical axis; positive: adduction, anterior end toward the midline). The left
//! foot is the mirror image of the right (`z -> -z`), so its frontal and transverse angles are negated: the same
//! sign is the same anatomical motion on both sides (talus-foot's README, "Signs"). A rotation
//! about one anatomical axis of the proximal segment shows up in that plane only. `f` is in
//! [-90, 90] degrees (a gimbal lock at +-90 degrees of inversion, far outside a foot's range).
//!
//! Unlike the thesis, which subtracts the segments' ground-frame Euler angles (a difference
//! that mixes planes as soon as the proximal segment is not aligned with ground), talus
//! decomposes the relative rotation itself.

use talus_dynamics::Workspace;
use talus_model::{BodyId, Mat3, Model};
use talus_trial::{Table, Trajectory};

use crate::ToolError;

/// The consecutive pairs of foot segments: (pair name, proximal body, distal body), body names
/// without the side suffix.
pub const FOOT_PAIRS: [(&str, &str, &str); 4] = [
    ("shank_calcaneus", "tibia", "calcn"),
    ("calcaneus_midfoot", "calcn", "midfoot"),
    ("midfoot_forefoot", "midfoot", "forefoot"),
    ("forefoot_toes", "forefoot", "toes"),
];

/// The planes, in column order.
pub const PLANES: [&str; 3] = ["sagittal", "frontal", "transverse"];

/// One pair of segments of one side.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SegmentPair {
    /// Column prefix: `<pair>_<side>`, e.g. `shank_calcaneus_r`.
    pub name: String,
    /// Proximal segment.
    pub proximal: BodyId,
    /// Distal segment.
    pub distal: BodyId,
    /// Left side: frontal and transverse angles negated (module doc).
    pub mirrored: bool,
}

/// The pairs of [`FOOT_PAIRS`] of each side (`r`, then `l`) whose five bodies (`tibia`,
/// `calcn`, `midfoot`, `forefoot`, `toes` with the side suffix) are all in `model`; empty
/// for a model without talus-foot's segments.
pub fn foot_pairs(model: &Model) -> Vec<SegmentPair> {
    let mut out = Vec::new();
    for side in ["r", "l"] {
        let body = |n: &str| model.find_body(&format!("{n}_{side}"));
        let all = ["tibia", "calcn", "midfoot", "forefoot", "toes"]
            .iter()
            .all(|n| body(n).is_some());
        if !all {
            continue;
        }
        for (pair, p, d) in FOOT_PAIRS {
            if let (Some(proximal), Some(distal)) = (body(p), body(d)) {
                out.push(SegmentPair {
                    name: format!("{pair}_{side}"),
                    proximal,
                    distal,
                    mirrored: side == "l",
                });
            }
        }
    }
    out
}

/// The body-fixed Z-X-Y angles (rad) of `r = Rz(s) Rx(f) Ry(t)`: `[s, f, t]`, `f` in
/// [-pi/2, pi/2].
pub fn zxy_angles(r: &Mat3) -> [f64; 3] {
    // Rz(s) Rx(f) Ry(t): r[2,1] = sin f, r[2,0] = -cos f sin t, r[2,2] = cos f cos t,
    // r[0,1] = -sin s cos f, r[1,1] = cos s cos f.
    let f = r[(2, 1)].clamp(-1.0, 1.0).asin();
    let t = (-r[(2, 0)]).atan2(r[(2, 2)]);
    let s = (-r[(0, 1)]).atan2(r[(1, 1)]);
    [s, f, t]
}

/// The angles of one pair (degrees) at the workspace's positions stage.
fn pair_angles(ws: &Workspace, p: &SegmentPair) -> [f64; 3] {
    let r = ws.pose(p.proximal).r.transpose() * ws.pose(p.distal).r;
    let [s, f, t] = zxy_angles(&r).map(f64::to_degrees);
    if p.mirrored { [s, -f, -t] } else { [s, f, t] }
}

/// The relative angles of `pairs` along `trajectory` (q labelled with the model's coordinates
/// in q order), in degrees: columns `<pair>_sagittal`, `_frontal`, `_transverse` per pair,
/// table name `Relative segment angles`, `inDegrees=yes`.
///
/// # Errors
/// [`ToolError::TrajectoryMissingCoordinate`] when the trajectory's labels are not the
/// model's coordinates in q order.
pub fn relative_angles(
    model: &Model,
    trajectory: &Trajectory,
    pairs: &[SegmentPair],
) -> Result<Table, ToolError> {
    if let Some(c) = model
        .coordinates()
        .iter()
        .enumerate()
        .find(|(k, c)| trajectory.labels().get(*k) != Some(&c.name))
        .map(|(_, c)| c)
    {
        return Err(ToolError::TrajectoryMissingCoordinate {
            coordinate: c.name.clone(),
        });
    }
    let labels: Vec<String> = pairs
        .iter()
        .flat_map(|p| PLANES.iter().map(move |pl| format!("{}_{pl}", p.name)))
        .collect();
    let mut data = Vec::with_capacity(labels.len() * trajectory.nframes());
    let mut ws = Workspace::new(model);
    for f in 0..trajectory.nframes() {
        ws.update_positions(model, trajectory.q(f));
        for p in pairs {
            data.extend_from_slice(&pair_angles(&ws, p));
        }
    }
    let mut t =
        crate::motion::result_table("Relative segment angles", labels, trajectory.time(), data);
    t.meta.in_degrees = Some(true);
    crate::finite::table("relative segment angles", &t)?;
    Ok(t)
}
