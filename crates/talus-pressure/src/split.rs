//! The ground reaction split over the four segments (thesis section 3.4.2).
//!
//! From the pressure: per frame each segment's vertical force `Fz_k` (the sum of its
//! sensors' forces) and centre of pressure `c_k` ([`segment_pressure`]). At each force-plate
//! sample `t` the pressure is taken at `t + time_offset`, linearly interpolated between the
//! two frames around it (forces and first moments `Fz_k c_k`, so a segment's centre of
//! pressure is that of the interpolated image); outside the contact's frames the pressure is
//! zero. Then ([`split_contact`]) with `w_k = Fz_k / Σ Fz_j`:
//! * force `F_k = w_k F` (the plate's 3-D force), the rounding remainder `F - Σ F_k` added
//!   to the segment with the largest share, so that `Σ F_k = F` to the last bit of the sum;
//! * free moment `T_k = w_k T`;
//! * point `p_k` = `c_k` in the lab (the plate pose applied, on the plate's surface `z = 0`).
//!
//! At a sample without pressure (`Σ Fz_j = 0`) the segments get nothing and the sample is
//! counted as unassigned (its plate force is reported). The moment residual is
//! `|Σ (p_k × F_k + T_k) - (p × F + T)|` about the lab origin (the same about any point since
//! the forces sum to `F`); it is zero when the pressure's centre of pressure is the plate's.

use serde::Serialize;

use crate::contacts::Contact;
use crate::regions::Regions;
use crate::{PressureError, Recording};

/// The plate's pose in the lab: `p_lab = origin + rotation · p_plate`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PlatePose {
    /// Rotation, plate to lab (rows are lab axes).
    pub rotation: [[f64; 3]; 3],
    /// Lab position of the plate frame's origin, m.
    pub origin: [f64; 3],
}

impl Default for PlatePose {
    /// OpenSim's lab (Y up): plate x -> lab X, plate y -> lab -Z, plate z -> lab Y; origin 0.
    fn default() -> Self {
        PlatePose {
            rotation: [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]],
            origin: [0.0; 3],
        }
    }
}

impl PlatePose {
    /// The default pose turned by `yaw` (rad) about the lab's vertical (Y) and moved to
    /// `origin`.
    pub fn with_yaw(yaw: f64, origin: [f64; 3]) -> Self {
        let (s, c) = yaw.sin_cos();
        let ry = [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]];
        let d = PlatePose::default().rotation;
        let mut r = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                r[i][j] = (0..3).map(|k| ry[i][k] * d[k][j]).sum();
            }
        }
        PlatePose {
            rotation: r,
            origin,
        }
    }

    /// A plate-frame point on the surface in the lab.
    pub fn to_lab(&self, p: [f64; 2]) -> [f64; 3] {
        let r = &self.rotation;
        [0, 1, 2].map(|i| self.origin[i] + r[i][0] * p[0] + r[i][1] * p[1])
    }
}

/// One force plate's load over time in the lab (from a GRF .mot).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlateLoad {
    /// Times, s.
    pub times: Vec<f64>,
    /// Force, N.
    pub force: Vec<[f64; 3]>,
    /// Centre of pressure, m.
    pub point: Vec<[f64; 3]>,
    /// Free moment, N m.
    pub torque: Vec<[f64; 3]>,
}

/// Per pressure frame of a contact, each segment's vertical force and first moment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SegmentPressure {
    /// Times of the contact's frames, s.
    pub times: Vec<f64>,
    /// `Fz_k` per frame, N.
    pub force: Vec<[f64; 4]>,
    /// `Fz_k c_k` per frame, N m (plate frame).
    pub moment: Vec<[[f64; 2]; 4]>,
}

impl SegmentPressure {
    /// Segment `k`'s centre of pressure in frame `i` (NaN without force).
    pub fn cop(&self, i: usize, k: usize) -> [f64; 2] {
        let f = self.force[i][k];
        if f > 0.0 {
            [self.moment[i][k][0] / f, self.moment[i][k][1] / f]
        } else {
            [f64::NAN; 2]
        }
    }

    /// Forces and first moments at time `t` (linear between frames; zero outside).
    fn at(&self, t: f64) -> ([f64; 4], [[f64; 2]; 4]) {
        let zero = ([0.0; 4], [[0.0; 2]; 4]);
        let n = self.times.len();
        if n == 0 || t < self.times[0] || t > self.times[n - 1] {
            return zero;
        }
        let j = self
            .times
            .partition_point(|x| *x <= t)
            .clamp(1, n.max(2) - 1);
        if n == 1 {
            return (self.force[0], self.moment[0]);
        }
        let (t0, t1) = (self.times[j - 1], self.times[j]);
        let a = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
        let mut f = [0.0; 4];
        let mut m = [[0.0; 2]; 4];
        for k in 0..4 {
            f[k] = (1.0 - a) * self.force[j - 1][k] + a * self.force[j][k];
            for d in 0..2 {
                m[k][d] = (1.0 - a) * self.moment[j - 1][k][d] + a * self.moment[j][k][d];
            }
        }
        (f, m)
    }
}

/// Each segment's vertical pressure force and first moment per frame of `contact`.
pub fn segment_pressure(rec: &Recording, contact: &Contact, regions: &Regions) -> SegmentPressure {
    let nf = contact.last_frame - contact.first_frame + 1;
    let [r0, r1, c0, c1] = contact.bbox;
    let w = c1 - c0 + 1;
    let mut seg_of = vec![0usize; (r1 - r0 + 1) * w];
    for r in r0..=r1 {
        for c in c0..=c1 {
            seg_of[(r - r0) * w + c - c0] = regions.segment_of(rec.sensor_centre(r, c)).index();
        }
    }
    let factor = rec.force_factor();
    let mut force = vec![[0.0; 4]; nf];
    let mut moment = vec![[[0.0; 2]; 4]; nf];
    for &(f, k) in &contact.cells {
        let (r, c) = (k as usize / rec.cols, k as usize % rec.cols);
        let s = seg_of[(r - r0) * w + c - c0];
        let v = rec.frame(f as usize)[k as usize] * factor;
        let p = rec.sensor_centre(r, c);
        let i = f as usize - contact.first_frame;
        force[i][s] += v;
        moment[i][s][0] += v * p[0];
        moment[i][s][1] += v * p[1];
    }
    SegmentPressure {
        times: rec.times[contact.first_frame..=contact.last_frame].to_vec(),
        force,
        moment,
    }
}

/// The segment loads at the plate's samples.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SegmentSplit {
    /// The plate's times, s.
    pub times: Vec<f64>,
    /// Per sample and segment (heel to toe) the force, N (lab).
    pub force: Vec<[[f64; 3]; 4]>,
    /// Point of application, m (lab; the plate's centre of pressure where a segment has no
    /// share).
    pub point: Vec<[[f64; 3]; 4]>,
    /// Free moment, N m (lab).
    pub torque: Vec<[[f64; 3]; 4]>,
    /// Vertical shares `w_k`.
    pub share: Vec<[f64; 4]>,
    /// Moment residual about the lab origin, N m.
    pub moment_residual: Vec<f64>,
    /// Samples with plate force but no pressure (nothing assigned).
    pub unassigned: Vec<bool>,
}

impl SegmentSplit {
    /// Largest moment residual, N m.
    pub fn max_moment_residual(&self) -> f64 {
        self.moment_residual.iter().copied().fold(0.0, f64::max)
    }
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The plate's load divided over the segments (module doc); `time_offset` (s): the pressure
/// time of plate time `t` is `t + time_offset`.
///
/// # Errors
/// A plate load whose columns differ in length.
pub fn split_contact(
    pressure: &SegmentPressure,
    plate: &PlateLoad,
    pose: &PlatePose,
    time_offset: f64,
) -> Result<SegmentSplit, PressureError> {
    let n = plate.times.len();
    if plate.force.len() != n || plate.point.len() != n || plate.torque.len() != n {
        return Err(PressureError::Invalid(
            "the plate's force, point and torque have different lengths".into(),
        ));
    }
    let mut out = SegmentSplit {
        times: plate.times.clone(),
        force: Vec::with_capacity(n),
        point: Vec::with_capacity(n),
        torque: Vec::with_capacity(n),
        share: Vec::with_capacity(n),
        moment_residual: Vec::with_capacity(n),
        unassigned: Vec::with_capacity(n),
    };
    for i in 0..n {
        let (fz, m) = pressure.at(plate.times[i] + time_offset);
        let total: f64 = fz.iter().sum();
        let (f, p, t) = (plate.force[i], plate.point[i], plate.torque[i]);
        let mut share = [0.0; 4];
        if total > 0.0 {
            for k in 0..4 {
                share[k] = fz[k] / total;
            }
        }
        let mut force = [[0.0; 3]; 4];
        let mut point = [p; 4];
        let mut torque = [[0.0; 3]; 4];
        for k in 0..4 {
            for d in 0..3 {
                force[k][d] = share[k] * f[d];
                torque[k][d] = share[k] * t[d];
            }
            if fz[k] > 0.0 {
                point[k] = pose.to_lab([m[k][0] / fz[k], m[k][1] / fz[k]]);
            }
        }
        if total > 0.0 {
            // The rounding remainder to the largest share: the forces sum to F.
            let big = (0..4)
                .max_by(|&a, &b| share[a].total_cmp(&share[b]))
                .unwrap_or(0);
            for d in 0..3 {
                let sum: f64 = (0..4).map(|k| force[k][d]).sum();
                force[big][d] += f[d] - sum;
            }
        }
        let plate_m = cross(p, f);
        let mut res = [0.0; 3];
        for d in 0..3 {
            res[d] = -(plate_m[d] + t[d]);
        }
        for k in 0..4 {
            let mk = cross(point[k], force[k]);
            for d in 0..3 {
                res[d] += mk[d] + torque[k][d];
            }
        }
        out.moment_residual
            .push(res.iter().map(|x| x * x).sum::<f64>().sqrt());
        out.unassigned
            .push(total <= 0.0 && f.iter().any(|x| *x != 0.0));
        out.force.push(force);
        out.point.push(point);
        out.torque.push(torque);
        out.share.push(share);
    }
    Ok(out)
}
