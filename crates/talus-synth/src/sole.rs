//! The sole's four load-bearing regions and the ground reaction they share.

use serde::{Deserialize, Serialize};
use talus_dynamics::Workspace;
use talus_model::{BodyId, Model, Vec3};
use talus_trial::{BodyLoad, LoadSource, Loads, Trajectory};

use crate::{StanceSettings, SynthError};

/// One of the four regions of the sole that carry the ground reaction (the thesis' four-region
/// split): the body its share is applied to and its contact point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    /// Body name in talus-foot's right foot.
    pub body: &'static str,
    /// Contact point: offset from the body's origin along ground x (anterior, m), in the
    /// model's default pose, on the floor (y = 0). The point is fixed in the body.
    pub dx: f64,
    /// Offset along ground z (to the right, m).
    pub dz: f64,
    /// What lies over the point.
    pub under: &'static str,
}

/// The four regions, heel to toe: the order of [`crate::SyntheticStance::segment_loads`].
pub const REGIONS: [Region; 4] = [
    Region {
        body: "calcn_r",
        dx: -0.055,
        dz: 0.004,
        under: "the calcaneal tuberosity (heel pad)",
    },
    Region {
        body: "midfoot_r",
        dx: 0.020,
        dz: 0.020,
        under: "the cuboid (lateral column)",
    },
    Region {
        body: "forefoot_r",
        dx: 0.055,
        dz: -0.005,
        under: "the metatarsal heads",
    },
    Region {
        body: "toes_r",
        dx: 0.035,
        dz: -0.015,
        under: "the hallux and lesser toes",
    },
];

/// The regions resolved on a model: their bodies and contact points in the body frames (m).
pub(crate) struct Sole {
    pub(crate) bodies: [BodyId; 4],
    pub(crate) local: [Vec3; 4],
}

impl Sole {
    /// Resolves [`REGIONS`] at the model's default pose.
    pub(crate) fn new(model: &Model) -> Result<Sole, SynthError> {
        let mut ws = Workspace::new(model);
        ws.update_positions(model, &model.default_q());
        let mut bodies = [BodyId(0); 4];
        let mut local = [Vec3::zeros(); 4];
        for (i, r) in REGIONS.iter().enumerate() {
            let b = crate::find_body(model, r.body)?;
            let pose = *ws.pose(b);
            let g = Vec3::new(pose.p.x + r.dx, 0.0, pose.p.z + r.dz);
            bodies[i] = b;
            local[i] = pose.inverse().apply(&g);
        }
        Ok(Sole { bodies, local })
    }
}

/// The total ground reaction of a synthetic stance, per frame, in ground.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundReaction {
    /// Force the ground applies to the foot (N).
    pub force: Vec<[f64; 3]>,
    /// Centre of pressure (m, on the floor y = 0): the regions' contact points weighted by
    /// their shares of the force.
    pub cop: Vec<[f64; 3]>,
}

/// Vertical GRF shape (peak 1): `sin(pi s) + 0.35 sin(3 pi s)`, the classic double hump with
/// peaks near 20 % and 80 % stance and a valley of about 0.7 of the peak at 50 %.
fn vertical_shape(s: f64) -> f64 {
    let w = std::f64::consts::PI;
    (w * s).sin() + 0.35 * (3.0 * w * s).sin()
}

fn logistic(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

/// The share of the GRF carried by calcaneus, midfoot, forefoot and toes at stance fraction
/// `s` (sums to 1): heel first, lateral midfoot in midstance, metatarsal heads from
/// midstance, toes in push-off — the smooth analogue of the thesis' four-region split.
pub fn region_weights(s: f64) -> [f64; 4] {
    let heel = 1.0 - logistic((s - 0.45) / 0.05);
    let mid = 0.35 * logistic((s - 0.12) / 0.03) * (1.0 - logistic((s - 0.6) / 0.05));
    let fore = logistic((s - 0.33) / 0.06) * (1.0 - 0.45 * logistic((s - 0.88) / 0.03));
    let toes = 0.8 * logistic((s - 0.78) / 0.04);
    let sum = heel + mid + fore + toes;
    [heel / sum, mid / sum, fore / sum, toes / sum]
}

/// The total ground reaction at stance fraction `s` for body weight `bw` (N): double-hump
/// vertical with a peak of 1.1 `bw`, braking then propulsion, a small medial component (the
/// right foot's medial is -z). `vscale` is 1.1 over the peak of [`vertical_shape`].
fn total_force(s: f64, bw: f64, vscale: f64) -> Vec3 {
    let w = std::f64::consts::PI;
    let fy = bw * vscale * vertical_shape(s).max(0.0);
    let fx = -0.18 * bw * (2.0 * w * s).sin();
    let fz = -0.05 * bw * (w * s).sin();
    Vec3::new(fx, fy, fz)
}

/// The ground reaction of the stance `truth` of `model`: the total of [`total_force`] split by
/// [`region_weights`], each share through its region's contact point projected on the floor
/// at the true pose; no free torque. Returns the four regions' loads and the total.
pub(crate) fn ground_reaction(
    model: &Model,
    sole: &Sole,
    truth: &Trajectory,
    settings: &StanceSettings,
) -> Result<(Loads, GroundReaction), SynthError> {
    let bw = settings.body_mass_kg * model.gravity.norm();
    let vscale = {
        let peak = (0..=2000)
            .map(|i| vertical_shape(i as f64 / 2000.0))
            .fold(f64::MIN, f64::max);
        1.1 / peak
    };
    let n = truth.nframes();
    let mut force: [Vec<[f64; 3]>; 4] = std::array::from_fn(|_| Vec::with_capacity(n));
    let mut point: [Vec<[f64; 3]>; 4] = std::array::from_fn(|_| Vec::with_capacity(n));
    let mut total = GroundReaction {
        force: Vec::with_capacity(n),
        cop: Vec::with_capacity(n),
    };
    let mut ws = Workspace::new(model);
    for (f, &t) in truth.time().iter().enumerate() {
        let s = t / settings.stance_s;
        ws.update_positions(model, truth.q(f));
        let g = total_force(s, bw, vscale);
        let wts = region_weights(s);
        let mut cop = Vec3::zeros();
        for i in 0..4 {
            let mut p = ws.point_position(sole.bodies[i], &sole.local[i]);
            p.y = 0.0;
            force[i].push((g * wts[i]).into());
            point[i].push(p.into());
            cop += p * wts[i];
        }
        total.force.push(g.into());
        total.cop.push(cop.into());
    }
    let loads = REGIONS
        .iter()
        .zip(force.into_iter().zip(point))
        .map(|(r, (force, point))| {
            BodyLoad::in_ground(
                format!("grf_{}", r.body),
                r.body,
                force,
                point,
                vec![[0.0; 3]; n],
                LoadSource::Synthetic,
            )
        })
        .collect();
    Ok((Loads::new(truth.time().to_vec(), loads)?, total))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn region_weights_sum_to_one_and_roll_heel_to_toe() {
        for i in 0..=100 {
            let w = region_weights(i as f64 / 100.0);
            // A partition of unity up to round-off (1e-12).
            assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
        let start = region_weights(0.0);
        let end = region_weights(1.0);
        // The heel carries (almost) everything at heel strike, the forefoot and toes at toe-off.
        assert!(start[0] > 0.95, "{start:?}");
        assert!(end[2] + end[3] > 0.95, "{end:?}");
    }
}
