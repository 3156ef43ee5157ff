//! The prescribed motion of the synthetic stance: the foot joints' curves and the foot's pitch
//! to the floor, as functions of the stance fraction `s` in [0, 1] with their derivatives.

/// A synthetic joint curve: knots (percent stance, degrees) of a natural cubic spline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootCurve {
    /// Coordinate name in the 8-DOF right foot.
    pub coordinate: &'static str,
    /// (stance %, deg) knots.
    pub knots: &'static [(f64, f64)],
    /// Which published curve the shape follows.
    pub source: &'static str,
}

/// The true foot-joint curves of the synthetic stance (and of `talus demo`). Each is a natural cubic spline through a handful
/// of knots read off the *shape* of published stance-phase curves; amplitudes are rounded and
/// the curves are smooth synthetic stand-ins, not measured data.
pub const FOOT_CURVES: [FootCurve; 8] = [
    FootCurve {
        coordinate: "ankle_pfdf_r",
        // Tibiotalar: slight plantarflexion in loading response, progressive dorsiflexion to
        // ~10 deg at 75-80 %, fast plantarflexion to push-off.
        knots: &[
            (0.0, 0.0),
            (8.0, -4.0),
            (30.0, 2.0),
            (55.0, 7.0),
            (78.0, 10.0),
            (90.0, 3.0),
            (100.0, -12.0),
        ],
        source: "Lundgren et al. 2008 (bone pins), tibiotalar sagittal plane",
    },
    FootCurve {
        coordinate: "subtalar_inev_r",
        // Talocalcaneal: eversion in loading response, inversion from midstance to push-off.
        knots: &[
            (0.0, 2.0),
            (15.0, -4.0),
            (40.0, -3.0),
            (70.0, 2.0),
            (90.0, 7.0),
            (100.0, 6.0),
        ],
        source: "Lundgren et al. 2008, talocalcaneal frontal plane; Leardini et al. 2007 rearfoot",
    },
    FootCurve {
        coordinate: "chopart_obl_r",
        // Talonavicular/calcaneocuboid: pronation under load, supination in push-off.
        knots: &[
            (0.0, 0.0),
            (20.0, -3.0),
            (50.0, -4.0),
            (80.0, 2.0),
            (100.0, 6.0),
        ],
        source: "Lundgren et al. 2008, talonavicular; thesis fig. 4.1 (midfoot-rearfoot)",
    },
    FootCurve {
        coordinate: "chopart_antpos_r",
        knots: &[
            (0.0, 1.0),
            (20.0, -2.0),
            (60.0, -1.0),
            (85.0, 3.0),
            (100.0, 4.0),
        ],
        source: "Leardini et al. 2007, midfoot-rearfoot frontal plane",
    },
    FootCurve {
        coordinate: "tarsometatarsal_1r_r",
        // First ray dorsiflexes (arch flattening) under load, plantarflexes in push-off.
        knots: &[
            (0.0, 0.0),
            (30.0, -2.0),
            (60.0, -3.0),
            (85.0, 0.5),
            (100.0, 2.0),
        ],
        source: "Lundgren et al. 2008, medial cuneiform-first metatarsal",
    },
    FootCurve {
        coordinate: "tarsometatarsal_5r_r",
        knots: &[
            (0.0, 0.0),
            (30.0, 2.0),
            (60.0, 3.0),
            (85.0, 1.0),
            (100.0, -2.0),
        ],
        source: "Lundgren et al. 2008, cuboid-fifth metatarsal",
    },
    FootCurve {
        coordinate: "metatarsophalangeal_pfdf_r",
        // Toes dorsiflexed at heel strike, neutral in midstance, ~40-45 deg at push-off.
        knots: &[
            (0.0, 15.0),
            (12.0, 3.0),
            (50.0, 5.0),
            (70.0, 15.0),
            (90.0, 42.0),
            (100.0, 40.0),
        ],
        source: "Leardini et al. 2007, first MTP (hallux-first metatarsal) sagittal plane",
    },
    FootCurve {
        coordinate: "metatarsophalangeal_abad_r",
        knots: &[(0.0, 0.0), (50.0, 1.0), (90.0, -2.0), (100.0, -2.0)],
        source: "Leardini et al. 2007, hallux transverse plane (small)",
    },
];

/// Stance fraction at which the heel starts to rise: the calcaneus pivots about the heel
/// before it (heel strike, then foot flat) and about the metatarsal heads after it.
///
/// The shank's velocity is not continuous there: the midfoot joints keep moving, so when the
/// pivot changes from a point fixed in the calcaneus to one fixed in the forefoot the calcaneus
/// starts to slide relative to its flat position: with [`FOOT_CURVES`] the shank's translation
/// speed jumps by about 7 cm/s (mostly `shank_ty_r` and `shank_tz_r`, 5 cm/s each); its angles'
/// speeds are continuous (the calcaneus' pitch and the foot joints are smooth). The truth's `qd` and `qdd` at a frame exactly at this fraction are those of
/// the heel-rise side.
pub const HEEL_RISE: f64 = 0.55;

/// End of the heel-strike phase (stance fraction): the foot is flat from here to [`HEEL_RISE`].
const FOOT_FLAT: f64 = 0.15;

/// Quintic Hermite on `u` in [0, 1] from `(p0, v0)` to `(p1, v1)` (value, slope per unit `u`)
/// with zero second derivative at both ends, so pieces join with continuous acceleration.
/// Returns the value and its first and second derivatives with respect to `u`.
pub(crate) fn hermite5(u: f64, p0: f64, v0: f64, p1: f64, v1: f64) -> [f64; 3] {
    let (u2, u3, u4, u5) = (u * u, u.powi(3), u.powi(4), u.powi(5));
    let h00 = 1.0 - 10.0 * u3 + 15.0 * u4 - 6.0 * u5;
    let h10 = u - 6.0 * u3 + 8.0 * u4 - 3.0 * u5;
    let h01 = 10.0 * u3 - 15.0 * u4 + 6.0 * u5;
    let h11 = -4.0 * u3 + 7.0 * u4 - 3.0 * u5;
    let d00 = -30.0 * u2 + 60.0 * u3 - 30.0 * u4;
    let d10 = 1.0 - 18.0 * u2 + 32.0 * u3 - 15.0 * u4;
    let d11 = -12.0 * u2 + 28.0 * u3 - 15.0 * u4;
    let dd00 = -60.0 * u + 180.0 * u2 - 120.0 * u3;
    let dd10 = -36.0 * u + 96.0 * u2 - 60.0 * u3;
    let dd11 = -24.0 * u + 84.0 * u2 - 60.0 * u3;
    // h01 = 1 - h00, so its derivatives are those of h00 negated.
    [
        h00 * p0 + h10 * v0 + h01 * p1 + h11 * v1,
        d00 * (p0 - p1) + d10 * v0 + d11 * v1,
        dd00 * (p0 - p1) + dd10 * v0 + dd11 * v1,
    ]
}

/// Foot pitch (calcaneus relative to its flat posture, about the ground z axis, deg; + = toes
/// up) and its first and second derivatives with respect to `s` (deg per unit stance): 16 deg
/// at heel strike, lowered to flat by 15 % stance (foot flat), flat to 55 %, then heel rise to
/// -42 deg at toe-off — the shape of the rearfoot-to-floor angle of Leardini et al. 2007, as
/// smooth quintic pieces (synthetic). The heel-strike slope (-1.5 deg/%) is about the shank's
/// forward rotation plus the ankle's plantarflexion, so the shank turns smoothly.
pub(crate) fn foot_pitch_deg(s: f64) -> [f64; 3] {
    if s < FOOT_FLAT {
        let [p, d, dd] = hermite5(s / FOOT_FLAT, 16.0, -150.0 * FOOT_FLAT, 0.0, 0.0);
        [p, d / FOOT_FLAT, dd / (FOOT_FLAT * FOOT_FLAT)]
    } else if s < HEEL_RISE {
        [0.0; 3]
    } else {
        let d = 1.0 - HEEL_RISE;
        let [p, dp, ddp] = hermite5((s - HEEL_RISE) / d, 0.0, 0.0, -42.0, -200.0 * d);
        [p, dp / d, ddp / (d * d)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn foot_pitch_pieces_join_with_continuous_acceleration() {
        // Value, slope and curvature agree on both sides of each join, 1e-13 apart: they differ
        // by the next derivative times 1e-13 (the third derivative is below 1e6 deg per unit
        // s^3: |hermite5'''| <= 60 (16 deg) + 36 (22.5 deg) over 0.15^3) plus round-off
        // (~1e-11 of curvatures below 1e5), so below 1e-6.
        for join in [FOOT_FLAT, HEEL_RISE] {
            let (a, b) = (foot_pitch_deg(join - 1e-13), foot_pitch_deg(join));
            for k in 0..3 {
                assert!((a[k] - b[k]).abs() < 1e-6, "join {join}: {a:?} vs {b:?}");
            }
        }
        assert_eq!(foot_pitch_deg(0.0)[0], 16.0);
        assert!((foot_pitch_deg(1.0)[0] + 42.0).abs() < 1e-12);
    }
}
