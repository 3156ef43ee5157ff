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
}
