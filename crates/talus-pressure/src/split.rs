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

/// Per pressure frame of a contact, each segment's vertical force and first moment; the
/// frames of the contact and, where the recording has them, the unloaded frame before and
/// after it (so that the interpolated pressure ramps to zero over one frame interval, as the
/// recording does).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SegmentPressure {
    /// The recording's frame of index 0.
    pub first_frame: usize,
    /// Times of the frames, s.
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
    pressure_by(rec, contact, |p| regions.segment_of(p).index())
}

/// The contact's whole pressure as segment 0 (what [`register`] needs; no regions).
pub fn contact_pressure(rec: &Recording, contact: &Contact) -> SegmentPressure {
    pressure_by(rec, contact, |_| 0)
}

fn pressure_by(
    rec: &Recording,
    contact: &Contact,
    segment_of: impl Fn([f64; 2]) -> usize,
) -> SegmentPressure {
    let first = contact.first_frame.saturating_sub(1);
    let last = (contact.last_frame + 1).min(rec.nframes() - 1);
    let nf = last - first + 1;
    let [r0, r1, c0, c1] = contact.bbox;
    let w = c1 - c0 + 1;
    let mut seg_of = vec![0usize; (r1 - r0 + 1) * w];
    for r in r0..=r1 {
        for c in c0..=c1 {
            seg_of[(r - r0) * w + c - c0] = segment_of(rec.sensor_centre(r, c));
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
        let i = f as usize - first;
        force[i][s] += v;
        moment[i][s][0] += v * p[0];
        moment[i][s][1] += v * p[1];
    }
    SegmentPressure {
        first_frame: first,
        times: rec.times[first..=last].to_vec(),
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

/// The plate's registration to the pressure (issue 14): the time offset and the plate pose
/// that make the pressure agree with the force plate.
///
/// * **Time**: the offset `τ` maximising the normalised correlation
///   `r(τ) = Σ Fz(t) P(t + τ) / sqrt(Σ Fz(t)² Σ P(t + τ)²)` of the plate's vertical force with
///   the contact's total pressure force (linear between frames, zero outside), over every
///   offset at which they overlap: a grid of an eighth of the pressure's frame interval, then
///   a golden-section search to 1e-7 s around the best. `r = 1` when the two are proportional.
/// * **Pose**: the yaw about the lab vertical and the origin (the default axis mapping of
///   [`PlatePose`] kept) minimising the force-weighted squared distances between the
///   pressure's centre of pressure (at the registered times) and the plate's, over the samples
///   where both forces exceed 5 % of the plate's peak (2-D Kabsch, closed form); the origin's
///   height is the weighted mean height of the plate's centre of pressure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Registration {
    /// Pressure time minus plate time, s.
    pub time_offset: f64,
    /// `r` at the offset.
    pub correlation: f64,
    /// RMS of `Fz - P` at the offset over the plate's samples, N (the units and calibration
    /// of the two differ in practice: a scale shows here, not in `r`).
    pub force_rms: f64,
    /// The fitted pose.
    pub pose: PlatePose,
    /// Its yaw, rad.
    pub yaw: f64,
    /// Force-weighted RMS distance between the two centres of pressure after the fit, m.
    pub cop_rms: f64,
    /// Plate samples the pose fit used.
    pub samples: usize,
}

impl SegmentPressure {
    /// Total force and first moment at `t` (interpolated as [`split_contact`] does).
    fn total_at(&self, t: f64) -> (f64, [f64; 2]) {
        let (f, m) = self.at(t);
        let mut mm = [0.0; 2];
        for k in 0..4 {
            mm[0] += m[k][0];
            mm[1] += m[k][1];
        }
        (f.iter().sum(), mm)
    }
}

fn vertical(pose: &PlatePose) -> [f64; 3] {
    [
        pose.rotation[0][2],
        pose.rotation[1][2],
        pose.rotation[2][2],
    ]
}

fn correlation(sp: &SegmentPressure, plate: &PlateLoad, fz: &[f64], tau: f64) -> f64 {
    let (mut sxy, mut syy) = (0.0, 0.0);
    for (t, f) in plate.times.iter().zip(fz) {
        let p = sp.total_at(t + tau).0;
        sxy += f * p;
        syy += p * p;
    }
    let sxx: f64 = fz.iter().map(|f| f * f).sum();
    if sxx > 0.0 && syy > 0.0 {
        sxy / (sxx * syy).sqrt()
    } else {
        0.0
    }
}

/// Registers `plate` to the contact's pressure `sp` (see [`Registration`]).
///
/// # Errors
/// No overlap possible (empty inputs), no plate or pressure force, or too few loaded samples
/// (fewer than 3) for the pose.
pub fn register(sp: &SegmentPressure, plate: &PlateLoad) -> Result<Registration, PressureError> {
    let base = PlatePose::default();
    let up = vertical(&base);
    let fz: Vec<f64> = plate
        .force
        .iter()
        .map(|f| f[0] * up[0] + f[1] * up[1] + f[2] * up[2])
        .collect();
    let (n, m) = (plate.times.len(), sp.times.len());
    if n == 0 || m < 2 {
        return Err(PressureError::Invalid(
            "registration needs plate samples and at least two pressure frames".into(),
        ));
    }
    let lo = sp.times[0] - plate.times[n - 1];
    let hi = sp.times[m - 1] - plate.times[0];
    let step = (sp.times[m - 1] - sp.times[0]) / (m - 1) as f64 / 8.0;
    let steps = ((hi - lo) / step).ceil() as usize;
    let (mut best, mut best_r) = (lo, f64::NEG_INFINITY);
    for i in 0..=steps {
        let tau = lo + i as f64 * step;
        let r = correlation(sp, plate, &fz, tau);
        if r > best_r {
            (best, best_r) = (tau, r);
        }
    }
    if best_r <= 0.0 {
        return Err(PressureError::Invalid(
            "the plate's vertical force and the pressure never overlap with force".into(),
        ));
    }
    // Golden-section search in [best - step, best + step].
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (best - step, best + step);
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut rc, mut rd) = (
        correlation(sp, plate, &fz, c),
        correlation(sp, plate, &fz, d),
    );
    while b - a > 1e-7 {
        if rc > rd {
            (b, d, rd) = (d, c, rc);
            c = b - g * (b - a);
            rc = correlation(sp, plate, &fz, c);
        } else {
            (a, c, rc) = (c, d, rd);
            d = a + g * (b - a);
            rd = correlation(sp, plate, &fz, d);
        }
    }
    let mid = 0.5 * (a + b);
    let tau = if correlation(sp, plate, &fz, mid) >= best_r {
        mid
    } else {
        best
    };
    let r = correlation(sp, plate, &fz, tau);
    let force_rms = (plate
        .times
        .iter()
        .zip(&fz)
        .map(|(t, f)| (f - sp.total_at(t + tau).0).powi(2))
        .sum::<f64>()
        / n as f64)
        .sqrt();
    let (pose, yaw, cop_rms, samples) = fit_pose(sp, plate, &fz, tau)?;
    Ok(Registration {
        time_offset: tau,
        correlation: r,
        force_rms,
        pose,
        yaw,
        cop_rms,
        samples,
    })
}

/// One sample of the pose fit: pressure COP (plate frame), plate COP (lab `(X, -Z)`), the
/// plate COP's height, the weight.
struct Pair {
    a: [f64; 2],
    b: [f64; 2],
    height: f64,
    w: f64,
}

/// The pose part of [`register`]: pairs (pressure COP in the plate frame, plate COP in the
/// lab's horizontal coordinates `(X, -Z)`), weighted by the plate's vertical force.
fn fit_pose(
    sp: &SegmentPressure,
    plate: &PlateLoad,
    fz: &[f64],
    tau: f64,
) -> Result<(PlatePose, f64, f64, usize), PressureError> {
    let peak = fz.iter().copied().fold(0.0, f64::max);
    let mut pairs = Vec::new();
    for (i, t) in plate.times.iter().enumerate() {
        let (p, m) = sp.total_at(t + tau);
        if fz[i] > 0.05 * peak && p > 0.05 * peak {
            let q = plate.point[i];
            pairs.push(Pair {
                a: [m[0] / p, m[1] / p],
                b: [q[0], -q[2]],
                height: q[1],
                w: fz[i],
            });
        }
    }
    if pairs.len() < 3 {
        return Err(PressureError::Invalid(format!(
            "{} plate samples with both forces above 5 % of the peak: too few to fit the plate's pose",
            pairs.len()
        )));
    }
    let w: f64 = pairs.iter().map(|p| p.w).sum();
    let mean = |f: &dyn Fn(&Pair) -> f64| pairs.iter().map(|p| p.w * f(p)).sum::<f64>() / w;
    let a = [mean(&|p| p.a[0]), mean(&|p| p.a[1])];
    let b = [mean(&|p| p.b[0]), mean(&|p| p.b[1])];
    let height = mean(&|p| p.height);
    let (mut h00, mut h01, mut h10, mut h11) = (0.0, 0.0, 0.0, 0.0);
    for p in &pairs {
        let (x, y) = (p.a[0] - a[0], p.a[1] - a[1]);
        let (u, v) = (p.b[0] - b[0], p.b[1] - b[1]);
        h00 += p.w * x * u;
        h01 += p.w * x * v;
        h10 += p.w * y * u;
        h11 += p.w * y * v;
    }
    let yaw = (h01 - h10).atan2(h00 + h11);
    let (s, c) = yaw.sin_cos();
    let o2 = [b[0] - (c * a[0] - s * a[1]), b[1] - (s * a[0] + c * a[1])];
    let pose = PlatePose::with_yaw(yaw, [o2[0], height, -o2[1]]);
    let sq: f64 = pairs
        .iter()
        .map(|p| {
            let l = pose.to_lab(p.a);
            p.w * ((l[0] - p.b[0]).powi(2) + (-l[2] - p.b[1]).powi(2))
        })
        .sum();
    Ok((pose, yaw, (sq / w).sqrt(), pairs.len()))
}
