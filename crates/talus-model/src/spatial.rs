//! Rotations and rigid transforms in the conventions OpenSim and Simbody use.
//!
//! A [`Transform`] `a_from_b` maps coordinates of a point in frame `b` to frame `a`:
//! `x_a = rotation * x_b + translation`. Rotations are proper orthogonal 3x3 matrices.

use nalgebra::{Matrix3, Vector3};

/// 3-vector of f64.
pub type Vec3 = Vector3<f64>;
/// 3x3 matrix of f64.
pub type Mat3 = Matrix3<f64>;

/// Rigid transform `a_from_b`: `x_a = r * x_b + p` (p: origin of `b` expressed in `a`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform {
    /// Rotation `a_from_b`.
    pub r: Mat3,
    /// Origin of frame `b` expressed in `a` (m).
    pub p: Vec3,
}

impl Default for Transform {
    fn default() -> Self {
        Self::identity()
    }
}

impl Transform {
    /// The identity transform.
    pub fn identity() -> Self {
        Self {
            r: Mat3::identity(),
            p: Vec3::zeros(),
        }
    }
    /// From a rotation and a translation.
    pub fn new(r: Mat3, p: Vec3) -> Self {
        Self { r, p }
    }
    /// OpenSim's frame offset: translation, and orientation as body-fixed X-Y-Z Euler angles
    /// (rad) — `R = Rx(a) * Ry(b) * Rz(c)`, as `Rotation::setRotationToBodyFixedXYZ`.
    pub fn from_opensim(translation: [f64; 3], orientation_xyz: [f64; 3]) -> Self {
        Self {
            r: body_fixed_xyz(orientation_xyz),
            p: Vec3::from(translation),
        }
    }
    /// `self * other` (`a_from_b * b_from_c = a_from_c`).
    pub fn compose(&self, other: &Transform) -> Transform {
        Transform {
            r: self.r * other.r,
            p: self.p + self.r * other.p,
        }
    }
    /// The inverse transform (`b_from_a`).
    pub fn inverse(&self) -> Transform {
        let rt = self.r.transpose();
        Transform {
            r: rt,
            p: -(rt * self.p),
        }
    }
    /// Maps a point of frame `b` into `a`.
    pub fn apply(&self, x: &Vec3) -> Vec3 {
        self.r * x + self.p
    }
}

/// Rotation by `angle` (rad) about the unit `axis` (right-hand rule), by Rodrigues' formula
/// `R = I + sin(a) [k] + (1 - cos(a)) [k]^2`; exactly the identity for a zero angle.
pub fn axis_angle(axis: &Vec3, angle: f64) -> Mat3 {
    if angle == 0.0 {
        return Mat3::identity();
    }
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    let (x, y, z) = (axis.x, axis.y, axis.z);
    Mat3::new(
        t * x * x + c,
        t * x * y - s * z,
        t * x * z + s * y,
        t * x * y + s * z,
        t * y * y + c,
        t * y * z - s * x,
        t * x * z - s * y,
        t * y * z + s * x,
        t * z * z + c,
    )
}

/// Body-fixed X-Y-Z Euler angles (rad) to a rotation matrix: `Rx(a) Ry(b) Rz(c)`.
pub fn body_fixed_xyz(a: [f64; 3]) -> Mat3 {
    axis_angle(&Vec3::x(), a[0]) * axis_angle(&Vec3::y(), a[1]) * axis_angle(&Vec3::z(), a[2])
}

/// Body-fixed X-Y-Z Euler angles (rad) of a rotation matrix (inverse of [`body_fixed_xyz`]),
/// with the middle angle in [-pi/2, pi/2].
pub fn to_body_fixed_xyz(r: &Mat3) -> [f64; 3] {
    // R = Rx(a) Ry(b) Rz(c): R[0,2] = sin b, R[1,2] = -sin a cos b, R[2,2] = cos a cos b,
    // R[0,1] = -cos b sin c, R[0,0] = cos b cos c.
    let b = r[(0, 2)].clamp(-1.0, 1.0).asin();
    let a = (-r[(1, 2)]).atan2(r[(2, 2)]);
    let c = (-r[(0, 1)]).atan2(r[(0, 0)]);
    [a, b, c]
}

/// `N(q)^-1` of body-fixed X-Y-Z angles `q = [a, b, c]` (rad): the angular velocity of
/// `R = Rx(a) Ry(b) Rz(c)`, expressed in the frame it is measured from (Simbody's F), is
/// `w = N^-1 qdot`, with columns `x`, `Rx(a) y`, `Rx(a) Ry(b) z`:
/// `[[1, 0, sin b], [0, cos a, -sin a cos b], [0, sin a, cos a cos b]]`. Its determinant is
/// `cos b`.
pub fn body_xyz_n_inv(q: [f64; 3]) -> Mat3 {
    let (sa, ca) = q[0].sin_cos();
    let (sb, cb) = q[1].sin_cos();
    Mat3::new(1.0, 0.0, sb, 0.0, ca, -sa * cb, 0.0, sa, ca * cb)
}

/// `N(q)` of body-fixed X-Y-Z angles (the inverse of [`body_xyz_n_inv`]): the angle rates
/// `qdot = N w` of an angular velocity `w` expressed in F, as Simbody's
/// `Rotation::convertAngVelInParentToBodyXYZDot`. Singular (entries `1/cos b`) where the middle
/// angle is +-pi/2.
pub fn body_xyz_n(q: [f64; 3]) -> Mat3 {
    let (sa, ca) = q[0].sin_cos();
    let (sb, cb) = q[1].sin_cos();
    let k = 1.0 / cb;
    Mat3::new(
        1.0,
        sa * sb * k,
        -ca * sb * k,
        0.0,
        ca,
        sa,
        0.0,
        -sa * k,
        ca * k,
    )
}

/// The time derivative of [`body_xyz_n_inv`] along the angle rates `qdot` (rad/s): the
/// angular acceleration is `wdot = N^-1 qddot + (d/dt N^-1) qdot`.
pub fn body_xyz_n_inv_dot(q: [f64; 3], qdot: [f64; 3]) -> Mat3 {
    let (sa, ca) = q[0].sin_cos();
    let (sb, cb) = q[1].sin_cos();
    let (da, db) = (qdot[0], qdot[1]);
    Mat3::new(
        0.0,
        0.0,
        cb * db,
        0.0,
        -sa * da,
        -ca * cb * da + sa * sb * db,
        0.0,
        ca * da,
        -sa * cb * da - ca * sb * db,
    )
}

/// Skew-symmetric cross-product matrix: `skew(a) * b = a x b`.
pub fn skew(a: &Vec3) -> Mat3 {
    Mat3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_round_trip_and_composition() {
        let a = [0.3, -0.7, 1.9];
        let r = body_fixed_xyz(a);
        let back = to_body_fixed_xyz(&r);
        for i in 0..3 {
            assert!((a[i] - back[i]).abs() < 1e-14);
        }
        // Orthonormal to round-off.
        assert!((r * r.transpose() - Mat3::identity()).norm() < 1e-15);
        let t = Transform::from_opensim([0.1, 0.2, -0.3], a);
        let x = Vec3::new(0.4, -0.5, 0.6);
        let y = t.inverse().apply(&t.apply(&x));
        assert!((x - y).norm() < 1e-15);
        assert!((skew(&x) * Vec3::y() - x.cross(&Vec3::y())).norm() == 0.0);
        // Rodrigues agrees with nalgebra's rotation to round-off.
        let k = Vec3::new(0.3, -0.5, 0.8).normalize();
        let na = nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(k), 0.77);
        assert!((axis_angle(&k, 0.77) - na.matrix()).norm() < 1e-15);
    }

    #[test]
    fn body_xyz_n_maps_rates_to_angular_velocity() {
        let q = [0.4, -1.1, 2.3];
        let qd = [0.7, -0.3, 1.9];
        let qdd = [-2.0, 0.5, 1.1];
        let at =
            |t: f64| std::array::from_fn::<f64, 3, _>(|i| q[i] + qd[i] * t + 0.5 * qdd[i] * t * t);
        // w from finite differences of R: [w]x = Rdot R^T (expressed in the parent frame).
        let h = 1e-6;
        let rdot = (body_fixed_xyz(at(h)) - body_fixed_xyz(at(-h))) / (2.0 * h);
        let wx = rdot * body_fixed_xyz(q).transpose();
        let w_fd = Vec3::new(wx[(2, 1)], wx[(0, 2)], wx[(1, 0)]);
        let w = body_xyz_n_inv(q) * Vec3::from(qd);
        // Central differences at h = 1e-6 on unit-scale rotations: ~1e-10.
        assert!((w - w_fd).norm() < 1e-9, "{w:?} vs {w_fd:?}");
        // N is the inverse to round-off.
        assert!((body_xyz_n(q) * body_xyz_n_inv(q) - Mat3::identity()).norm() < 1e-14);
        // d/dt (N^-1(q(t)) qdot(t)) at t = 0 against a central difference of w(t).
        let w_at = |t: f64| {
            let qdt = Vec3::from(std::array::from_fn::<f64, 3, _>(|i| qd[i] + qdd[i] * t));
            body_xyz_n_inv(at(t)) * qdt
        };
        let wdot_fd = (w_at(1e-5) - w_at(-1e-5)) / 2e-5;
        let wdot = body_xyz_n_inv(q) * Vec3::from(qdd) + body_xyz_n_inv_dot(q, qd) * Vec3::from(qd);
        // Central difference at h = 1e-5: truncation ~1e-10 times the third derivative.
        assert!((wdot - wdot_fd).norm() < 1e-8, "{wdot:?} vs {wdot_fd:?}");
    }
}
