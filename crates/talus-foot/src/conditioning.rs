//! How well a marker set determines a set of rotational coordinates: the IK conditioning of
//! the foot coordinates (README "IK conditioning").
//!
//! At a pose q, with the markers `M` (unit weights, the default of IK) and the coordinates
//! `C` (rotations only), `J` is the `3|M| x |C|` Jacobian of the markers' ground positions with
//! respect to `C` (`talus_dynamics::point_jacobian_dq_into`, m per rad), every other coordinate
//! held. Reported:
//! * the singular values of `J` (m per rad) and its condition number `s_max / s_min`: the
//!   spread of how much marker motion a unit rotation in the best and the worst determined
//!   direction gives. All columns are rotations, so the units agree and the unscaled figure
//!   is the one least squares sees (marker noise of sigma m gives an angle error of up to
//!   `sigma / s_min` rad);
//! * the same of `J` with every column scaled to unit norm (`scaled_*`): what is left when
//!   the coordinates' different lever arms (a toe joint 5 cm from its markers, the ankle 20 cm)
//!   are taken out, i.e. how nearly parallel the columns are (within `sqrt(|C|)` of the best
//!   column scaling, van der Sluis 1969);
//! * each coordinate's axis in ground (the angular velocity of its joint's child per unit
//!   rate), so the angle between two axes at that pose;
//! * the covariance of the per-frame IK errors the Jacobian implies for white marker noise of
//!   unit variance, `(J^T J)^-1` (rad^2 per m^2), and its correlations
//!   `r_ab = C_ab / sqrt(C_aa C_bb)`: once with every other coordinate held
//!   ([`Conditioning::correlation_held`]) and once with the coordinates between `C` and ground
//!   (the supports of their joints' child bodies, e.g. the shank's six) estimated with them, as
//!   IK does ([`Conditioning::correlation`]).

use nalgebra::{DMatrix, Matrix3xX};
use talus_dynamics::{Workspace, frame_jacobian, point_jacobian_dq_into};
use talus_model::{CoordId, MarkerId, Model, MotionType, Vec3};

use crate::{FootError, Side};

/// The joints of the foot, proximal to distal: their coordinates are named `<joint>_..._<s>`
/// in talus-foot's models and in the KU Leuven model.
pub const FOOT_JOINTS: [&str; 5] = [
    "ankle",
    "subtalar",
    "chopart",
    "tarsometatarsal",
    "metatarsophalangeal",
];

/// The IK conditioning of a set of coordinates at one pose (module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct Conditioning {
    /// The coordinates (the columns of `J`), in the order given.
    pub coordinates: Vec<String>,
    /// The markers used.
    pub markers: Vec<String>,
    /// Singular values of `J`, descending (m per rad).
    pub singular_values: Vec<f64>,
    /// Largest over smallest singular value of `J`.
    pub condition_number: f64,
    /// Singular values of `J` with unit-norm columns, descending.
    pub scaled_singular_values: Vec<f64>,
    /// Largest over smallest of [`Conditioning::scaled_singular_values`].
    pub scaled_condition_number: f64,
    /// Each coordinate's rotation axis in ground at the pose (unit).
    pub axes: Vec<Vec3>,
    /// `(J^T J)^-1` over the coordinates, the others held (rad^2 per m^2 of marker variance).
    pub covariance_held: DMatrix<f64>,
    /// The same block of the inverse information of the coordinates and those between them and
    /// ground together; `None` if the markers do not determine the latter.
    pub covariance: Option<DMatrix<f64>>,
    /// The names of the coordinates between them and ground, estimated with them for
    /// [`Conditioning::covariance`].
    pub support: Vec<String>,
}

fn correlation_of(c: &DMatrix<f64>, a: usize, b: usize) -> f64 {
    c[(a, b)] / (c[(a, a)] * c[(b, b)]).sqrt()
}

impl Conditioning {
    /// Index of a coordinate by name.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.coordinates.iter().position(|c| c == name)
    }
    /// The correlation of coordinates `a` and `b`'s IK errors, every other coordinate held.
    pub fn correlation_held(&self, a: usize, b: usize) -> f64 {
        correlation_of(&self.covariance_held, a, b)
    }
    /// The correlation of coordinates `a` and `b`'s IK errors with the coordinates between
    /// them and ground estimated too (`None` if those are not determined).
    pub fn correlation(&self, a: usize, b: usize) -> Option<f64> {
        self.covariance.as_ref().map(|c| correlation_of(c, a, b))
    }
    /// The angle between the axes (as lines) of coordinates `a` and `b` (degrees, 0 to 90).
    pub fn axis_angle_deg(&self, a: usize, b: usize) -> f64 {
        self.axes[a]
            .dot(&self.axes[b])
            .abs()
            .min(1.0)
            .acos()
            .to_degrees()
    }
}

/// The model's coordinates of `joint` (e.g. `"chopart"`) on `side`, named
/// `<joint>_..._<s>`, in model order.
pub fn joint_coordinates(model: &Model, joint: &str, side: Side) -> Vec<CoordId> {
    let (head, tail) = (format!("{joint}_"), format!("_{}", side.suffix()));
    model
        .coordinates()
        .iter()
        .enumerate()
        .filter(|(_, c)| c.name.starts_with(&head) && c.name.ends_with(&tail))
        .map(|(k, _)| CoordId(k as u32))
        .collect()
}

/// The foot coordinates of `side`: those of [`FOOT_JOINTS`], proximal to distal.
pub fn foot_coordinates(model: &Model, side: Side) -> Vec<CoordId> {
    FOOT_JOINTS
        .iter()
        .flat_map(|j| joint_coordinates(model, j, side))
        .collect()
}

fn invalid(message: String) -> FootError {
    FootError::InvalidOption(message)
}

/// The marker Jacobian `dx/dq` over `columns` (3 rows per marker), at the positions in `ws`.
fn marker_jacobian(
    model: &Model,
    ws: &Workspace,
    markers: &[MarkerId],
    columns: &[CoordId],
) -> DMatrix<f64> {
    let mut full = Matrix3xX::<f64>::zeros(model.nq());
    let mut j = DMatrix::<f64>::zeros(3 * markers.len(), columns.len());
    for (i, &m) in markers.iter().enumerate() {
        let mk = &model.markers()[m.index()];
        point_jacobian_dq_into(model, ws, mk.body, &mk.location, &mut full);
        for (c, k) in columns.iter().enumerate() {
            for r in 0..3 {
                j[(3 * i + r, c)] = full[(r, k.index())];
            }
        }
    }
    j
}

/// Singular values (descending) and their ratio.
fn spectrum(j: &DMatrix<f64>) -> (Vec<f64>, f64) {
    let mut s: Vec<f64> = j
        .clone()
        .svd(false, false)
        .singular_values
        .iter()
        .copied()
        .collect();
    s.sort_by(|a, b| b.total_cmp(a));
    let ratio = s.first().copied().unwrap_or(0.0) / s.last().copied().unwrap_or(0.0);
    (s, ratio)
}

/// `(J^T J)^-1`, `None` unless positive definite.
fn inverse_information(j: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    (j.transpose() * j).cholesky().map(|c| c.inverse())
}

/// The coordinates between `coords` and ground (the supports of their joints' child bodies,
/// without `coords`, locked and prescribed coordinates), in model order.
fn support_of(model: &Model, coords: &[CoordId]) -> Vec<CoordId> {
    let mut out: Vec<CoordId> = coords
        .iter()
        .flat_map(|c| {
            let joint = &model.joints()[model.coordinate(*c).joint.index()];
            model.support(joint.child).iter().copied()
        })
        .filter(|k| {
            let c = model.coordinate(*k);
            !coords.contains(k) && !c.locked && c.prescribed.is_none()
        })
        .collect();
    out.sort_by_key(|k| k.index());
    out.dedup();
    out
}

/// The IK conditioning of `coordinates` (rotations) from `markers` at the pose `q` (module
/// doc). Markers whose position does not depend on any of the coordinates add zero rows.
///
/// # Errors
/// [`FootError::InvalidOption`] if `q` is not one value per coordinate, no coordinate or a
/// translation is given, a coordinate has no rotation axis, or the markers do not determine
/// the coordinates (`J^T J` singular).
pub fn conditioning(
    model: &Model,
    q: &[f64],
    coordinates: &[CoordId],
    markers: &[MarkerId],
) -> Result<Conditioning, FootError> {
    if q.len() != model.nq() {
        return Err(invalid(format!(
            "conditioning: {} values for {} coordinates",
            q.len(),
            model.nq()
        )));
    }
    if coordinates.is_empty() {
        return Err(invalid("conditioning: no coordinates".into()));
    }
    let names: Vec<String> = coordinates
        .iter()
        .map(|c| model.coordinate(*c).name.clone())
        .collect();
    if let Some(c) = coordinates
        .iter()
        .find(|c| model.coordinate(**c).motion_type != MotionType::Rotational)
    {
        return Err(invalid(format!(
            "conditioning: {} is not a rotation (the Jacobian's columns must share units)",
            model.coordinate(*c).name
        )));
    }
    let mut ws = Workspace::new(model);
    ws.update_positions(model, q);
    let mut axes = Vec::with_capacity(coordinates.len());
    for (c, name) in coordinates.iter().zip(&names) {
        let child = model.joints()[model.coordinate(*c).joint.index()].child;
        let col = frame_jacobian(model, &ws, child, &Vec3::zeros())
            .column(c.index())
            .into_owned();
        let w = Vec3::new(col[0], col[1], col[2]);
        if w.norm() < 1e-9 {
            return Err(invalid(format!("conditioning: {name} rotates nothing")));
        }
        axes.push(w.normalize());
    }
    let j = marker_jacobian(model, &ws, markers, coordinates);
    let covariance_held = inverse_information(&j).ok_or_else(|| {
        invalid(format!(
            "conditioning: the {} markers do not determine {}",
            markers.len(),
            names.join(", ")
        ))
    })?;
    let (singular_values, condition_number) = spectrum(&j);
    let mut scaled = j.clone();
    for mut col in scaled.column_iter_mut() {
        let n = col.norm();
        col /= n;
    }
    let (scaled_singular_values, scaled_condition_number) = spectrum(&scaled);
    let support = support_of(model, coordinates);
    let all: Vec<CoordId> = coordinates.iter().chain(&support).copied().collect();
    let n = coordinates.len();
    let covariance = inverse_information(&marker_jacobian(model, &ws, markers, &all))
        .map(|c| c.view((0, 0), (n, n)).into_owned());
    Ok(Conditioning {
        coordinates: names,
        markers: markers
            .iter()
            .map(|m| model.markers()[m.index()].name.clone())
            .collect(),
        singular_values,
        condition_number,
        scaled_singular_values,
        scaled_condition_number,
        axes,
        covariance_held,
        covariance,
        support: support
            .iter()
            .map(|c| model.coordinate(*c).name.clone())
            .collect(),
    })
}

/// [`conditioning`] of `side`'s [`foot_coordinates`] from all the model's markers (the thesis
/// marker set on talus-foot's models) at the default pose.
///
/// # Errors
/// As [`conditioning`]; also if the model has no foot coordinates on `side`.
pub fn foot_conditioning(model: &Model, side: Side) -> Result<Conditioning, FootError> {
    let markers: Vec<MarkerId> = (0..model.markers().len() as u32).map(MarkerId).collect();
    conditioning(
        model,
        &model.default_q(),
        &foot_coordinates(model, side),
        &markers,
    )
}
