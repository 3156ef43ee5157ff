//! `talus demo`: the main job of talus on built-in, synthetic data.
//!
//! With no input, the demo
//! 1. builds the standalone 8-DOF foot model of the thesis (`talus_foot::build_foot`, right
//!    side, body mass 75 kg);
//! 2. synthesises one walking stance phase: smooth joint curves shaped like published
//!    multi-segment foot kinematics (see [`FOOT_CURVES`]; they are synthetic curves, not
//!    measured data), the shank rotating forward over the foot, the model's marker set by
//!    forward kinematics plus seeded Gaussian noise, and a ground reaction force whose centre
//!    of pressure rolls from heel to toe, split smoothly between the calcaneus, midfoot,
//!    forefoot and toes (the thesis' four-region split);
//! 3. runs inverse kinematics with the Kalman smoother (`talus_tools::ik::run`)
//!    — or per-frame IK with GCV-spline derivatives, [`IkMethod::PerFrame`] — and compares the
//!    angles with the known truth;
//! 4. runs inverse dynamics on the IK states (q, qd, qdd of the smoother), with and without the
//!    36 ligaments;
//! 5. writes the model, markers, GRF and ExternalLoads, IK, ID, ligament forces, joint powers
//!    and SVG/PNG plots, and
//! 6. prints a summary (ranges of motion, peak moments, the largest ligament force, IK error,
//!    timings, files).
//!
//! Everything is reproducible: the noise comes from a fixed-seed xorshift generator.
//! [`run_with`] takes [`DemoOptions`] (frame rate, noise, seed, IK method) for tests.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use talus_dynamics::{BodyLoad, Workspace, inverse_dynamics, ligament_tension, path_length};
use talus_foot::{Dof, FootOptions, Sides};
use talus_io::{Table, Trc};
use talus_model::{BodyId, CubicSpline, Function, Mat3, Model, SplineKind, Transform, Vec3};
use talus_report::{Panel, Series};
use talus_tools::ik::{IkInput, IkOutput, IkSettings, KalmanSettings};
use talus_tools::ligament_forces::LigamentKernel;
use talus_tools::power::{PowerInput, PowerSettings};
use talus_trial::Series as TrialSeries;

/// Body mass of the demo subject (kg).
pub const BODY_MASS: f64 = 75.0;

/// How the demo solves inverse kinematics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IkMethod {
    /// Kalman smoother over the trial (De Groote et al. 2008, thesis 3.4.1): q, qd, qdd
    /// straight from the smoother.
    Kalman,
    /// Per-frame IK (OpenSim's objective), then quintic GCV splines (GCV criterion) for q, qd
    /// and qdd.
    PerFrame,
}

/// Options of [`run_with`].
#[derive(Debug, Clone, PartialEq)]
pub struct DemoOptions {
    /// Sampling rate of markers and forces (Hz, > 0).
    pub rate_hz: f64,
    /// Stance duration (s, > 0).
    pub stance_s: f64,
    /// Standard deviation of the marker noise, per coordinate (m, >= 0).
    pub marker_noise_m: f64,
    /// Seed of the noise generator (any value; 0 is replaced by a fixed non-zero seed).
    pub seed: u64,
    /// IK method.
    pub ik: IkMethod,
    /// Kalman smoother: white-jerk spectral density of the rotations (rad^2/s^5; the
    /// translations get 1/100 of it in m^2/s^5, as `talus ik --jerk-noise`).
    pub jerk_noise: f64,
    /// Write the SVG and PNG plots.
    pub plots: bool,
    /// Staged progress messages on stderr.
    pub progress: bool,
}

impl Default for DemoOptions {
    fn default() -> Self {
        Self {
            rate_hz: 100.0,
            stance_s: 0.6,
            marker_noise_m: 0.001,
            seed: 20_240_601,
            ik: IkMethod::Kalman,
            jerk_noise: 3e3,
            plots: true,
            progress: true,
        }
    }
}

/// One foot degree of freedom's results.
#[derive(Debug, Clone, PartialEq)]
pub struct DofSummary {
    /// Coordinate name.
    pub name: String,
    /// Range of motion of the true curve (deg).
    pub rom_true_deg: f64,
    /// Range of motion of the IK estimate (deg).
    pub rom_ik_deg: f64,
    /// RMS of IK minus truth over all frames (deg).
    pub ik_rms_deg: f64,
    /// Largest-magnitude moment without ligaments (N m/kg, signed; + = the coordinate's +).
    pub peak_without: f64,
    /// Largest-magnitude moment with ligaments (N m/kg, signed).
    pub peak_with: f64,
}

/// What [`run_with`] found and wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoSummary {
    /// Number of frames.
    pub frames: usize,
    /// Sampling rate (Hz).
    pub rate_hz: f64,
    /// Stance duration (s).
    pub stance_s: f64,
    /// Number of markers.
    pub markers: usize,
    /// Marker noise (m).
    pub marker_noise_m: f64,
    /// IK method used.
    pub ik: IkMethod,
    /// Per foot DOF (q order).
    pub dofs: Vec<DofSummary>,
    /// RMS IK angle error over every foot DOF and frame (deg).
    pub ik_rms_deg: f64,
    /// RMS marker residual of the IK solution (m).
    pub marker_rms_m: f64,
    /// Largest ligament force at the IK poses: name, tension (N), time (% stance).
    pub largest_ligament: (String, f64, f64),
    /// Largest ligament force at the true poses (same fields), for comparison: the stiff
    /// ligaments make tensions sensitive to small IK errors.
    pub largest_ligament_true: (String, f64, f64),
    /// Vertical GRF peaks (body weights): first and second hump.
    pub grf_peaks_bw: (f64, f64),
    /// Stage timings (name, s).
    pub timings: Vec<(String, f64)>,
    /// Files written (what, path).
    pub files: Vec<(String, PathBuf)>,
    /// The command re-running inverse dynamics on the written files.
    pub rerun_command: String,
    /// Notes (e.g. a skipped output, IK warnings).
    pub notes: Vec<String>,
}

impl DemoSummary {
    /// The summary as printed by `talus demo`.
    pub fn to_text(&self) -> String {
        use std::fmt::Write as _;
        let mut s = String::new();
        let method = match self.ik {
            IkMethod::Kalman => "Kalman smoother (q, qd, qdd from the smoother)",
            IkMethod::PerFrame => "per-frame IK + quintic GCV splines",
        };
        let _ = writeln!(
            s,
            "talus demo: 8-DOF foot model (right side, {BODY_MASS} kg), synthetic stance {:.2} s at {:.0} Hz ({} frames)",
            self.stance_s, self.rate_hz, self.frames
        );
        let _ = writeln!(
            s,
            "  IK: {method}; {} markers with {:.1} mm noise -> marker RMS {:.2} mm, angle RMS {:.3} deg over the 8 foot DOF",
            self.markers,
            self.marker_noise_m * 1e3,
            self.marker_rms_m * 1e3,
            self.ik_rms_deg
        );
        let _ = writeln!(
            s,
            "  GRF: vertical peaks {:.3} and {:.3} BW; centre of pressure heel -> toe over calcaneus, midfoot, forefoot, toes",
            self.grf_peaks_bw.0, self.grf_peaks_bw.1
        );
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "  {:<28} {:>9} {:>9} {:>9}   {:^26}",
            "", "ROM true", "ROM IK", "IK RMS", "peak moment (N m/kg)"
        );
        let _ = writeln!(
            s,
            "  {:<28} {:>9} {:>9} {:>9}   {:>12} {:>13}",
            "joint (foot DOF)", "deg", "deg", "deg", "no ligaments", "ligaments"
        );
        for d in &self.dofs {
            let _ = writeln!(
                s,
                "  {:<28} {:>9.1} {:>9.1} {:>9.3}   {:>+12.3} {:>+13.3}",
                d.name, d.rom_true_deg, d.rom_ik_deg, d.ik_rms_deg, d.peak_without, d.peak_with
            );
        }
        let _ = writeln!(
            s,
            "  (moments: + is the coordinate's + direction, e.g. ankle + = dorsiflexion; 'ligaments' = the moment left\n   after the 36 ligaments' share, i.e. what muscles must provide)"
        );
        let (ln, lf, lt) = &self.largest_ligament;
        let _ = writeln!(s);
        let (tn, tf, tt) = &self.largest_ligament_true;
        let _ = writeln!(
            s,
            "  largest ligament force: {ln} {lf:.1} N at {lt:.0} % stance (at the true poses: {tn} {tf:.1} N at {tt:.0} %)"
        );
        let total: f64 = self.timings.iter().map(|(_, t)| t).sum();
        let parts: Vec<String> = self
            .timings
            .iter()
            .map(|(n, t)| format!("{n} {t:.3} s"))
            .collect();
        let _ = writeln!(s, "  timings: {} (total {total:.2} s)", parts.join(", "));
        for n in &self.notes {
            let _ = writeln!(s, "  note: {n}");
        }
        let _ = writeln!(s);
        let _ = writeln!(s, "  files:");
        for (what, p) in &self.files {
            let _ = writeln!(s, "    {:<48} {}", what, p.display());
        }
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "  re-run inverse dynamics on these files with OpenSim's pipeline (ligaments applied, as\n  id_with_ligaments.sto; add `--exclude Muscles Ligaments` for the other; qd and qdd then come\n  from GCV splines of ik.mot, so the shank DOF differ slightly from the smoother's):\n    {}",
            self.rerun_command
        );
        s
    }
}

/// A synthetic joint curve: knots (percent stance, degrees) of a natural cubic spline.
pub struct FootCurve {
    /// Coordinate name in the 8-DOF right foot.
    pub coordinate: &'static str,
    /// (stance %, deg) knots.
    pub knots: &'static [(f64, f64)],
    /// Which published curve the shape follows.
    pub source: &'static str,
}

/// The true foot-joint curves of the demo. Each is a natural cubic spline through a handful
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

/// Stance fraction at which the heel starts to rise.
const HEEL_RISE: f64 = 0.55;

/// Quintic Hermite on `u` in [0, 1] from `(p0, v0)` to `(p1, v1)` (value, slope per unit `u`)
/// with zero second derivative at both ends, so pieces join with continuous acceleration.
fn hermite5(u: f64, p0: f64, v0: f64, p1: f64, v1: f64) -> f64 {
    let (u3, u4, u5) = (u.powi(3), u.powi(4), u.powi(5));
    let h00 = 1.0 - 10.0 * u3 + 15.0 * u4 - 6.0 * u5;
    let h10 = u - 6.0 * u3 + 8.0 * u4 - 3.0 * u5;
    let h01 = 10.0 * u3 - 15.0 * u4 + 6.0 * u5;
    let h11 = -4.0 * u3 + 7.0 * u4 - 3.0 * u5;
    h00 * p0 + h10 * v0 + h01 * p1 + h11 * v1
}

/// Foot pitch (calcaneus relative to its flat posture, about the ground z axis, deg; + = toes
/// up): 16 deg at heel strike, lowered to flat by 15 % stance (foot flat), flat to 55 %, then
/// heel rise to -42 deg at toe-off — the shape of the rearfoot-to-floor angle of Leardini et
/// al. 2007, as smooth quintic pieces (synthetic). The heel-strike slope (-1.5 deg/%) is about
/// the shank's forward rotation plus the ankle's plantarflexion, so the shank turns smoothly.
fn foot_pitch_deg(s: f64) -> f64 {
    const HS_END: f64 = 0.15;
    const HR_START: f64 = HEEL_RISE;
    if s < HS_END {
        hermite5(s / HS_END, 16.0, -150.0 * HS_END, 0.0, 0.0)
    } else if s < HR_START {
        0.0
    } else {
        let d = 1.0 - HR_START;
        hermite5((s - HR_START) / d, 0.0, 0.0, -42.0, -200.0 * d)
    }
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
fn region_weights(s: f64) -> [f64; 4] {
    let heel = 1.0 - logistic((s - 0.45) / 0.05);
    let mid = 0.35 * logistic((s - 0.12) / 0.03) * (1.0 - logistic((s - 0.6) / 0.05));
    let fore = logistic((s - 0.33) / 0.06) * (1.0 - 0.45 * logistic((s - 0.88) / 0.03));
    let toes = 0.8 * logistic((s - 0.78) / 0.04);
    let sum = heel + mid + fore + toes;
    [heel / sum, mid / sum, fore / sum, toes / sum]
}

/// Regions of the four-region split: body name and contact point, as an offset (m) from the
/// segment origin in the ground frame of the default pose, on the ground (y = 0).
const REGIONS: [(&str, f64, f64); 4] = [
    ("calcn_r", -0.055, 0.004),    // heel pad under the calcaneal tuberosity
    ("midfoot_r", 0.020, 0.020),   // lateral column, under the cuboid
    ("forefoot_r", 0.055, -0.005), // under the metatarsal heads
    ("toes_r", 0.035, -0.015),     // under the hallux and lesser toes
];

/// A small xorshift64* generator with Box-Muller normals (reproducible noise).
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        Rng(if seed == 0 {
            0x9E37_79B9_7F4A_7C15
        } else {
            seed
        })
    }
    fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// Uniform in (0, 1].
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// Body-fixed z-x-y angles `[a, b, c]` of `R = Rz(a) Rx(b) Ry(c)` (the shank's six-DOF joint).
fn zxy_angles(r: &Mat3) -> [f64; 3] {
    let b = r[(2, 1)].clamp(-1.0, 1.0).asin();
    let a = (-r[(0, 1)]).atan2(r[(1, 1)]);
    let c = (-r[(2, 0)]).atan2(r[(2, 2)]);
    [a, b, c]
}

fn rot_z(a: f64) -> Mat3 {
    let (s, c) = a.sin_cos();
    Mat3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// The synthetic trial.
struct Trial {
    time: Vec<f64>,
    /// True q per frame.
    q: Vec<Vec<f64>>,
    markers: Trc,
    /// Per frame, per region: force (N, ground) and point (m, ground, on the floor).
    loads: Vec<[(Vec3, Vec3); 4]>,
    /// Total GRF per frame (N).
    grf: Vec<Vec3>,
    /// Centre of pressure per frame (m).
    cop: Vec<Vec3>,
    /// Region bodies.
    region_bodies: [BodyId; 4],
}

fn find_body(model: &Model, name: &str) -> Result<BodyId> {
    model
        .find_body(name)
        .with_context(|| format!("the foot model has no body '{name}'"))
}

fn find_coord(model: &Model, name: &str) -> Result<usize> {
    model
        .find_coordinate(name)
        .map(|c| c.index())
        .with_context(|| format!("the foot model has no coordinate '{name}'"))
}

fn synthesise(model: &Model, opts: &DemoOptions) -> Result<Trial> {
    if !(opts.rate_hz > 0.0 && opts.stance_s > 0.0 && opts.marker_noise_m >= 0.0) {
        bail!("demo options: rate, stance duration must be > 0 and noise >= 0");
    }
    let frames = (opts.stance_s * opts.rate_hz).round() as usize + 1;
    if frames < 12 {
        bail!("demo options: {frames} frames is too few (need at least 12)");
    }
    let dt = opts.stance_s / (frames - 1) as f64;
    let mut ws = Workspace::new(model);
    let q0 = model.default_q();
    let calcn = find_body(model, "calcn_r")?;
    let shank: Vec<usize> = ["tilt", "list", "rotation", "tx", "ty", "tz"]
        .iter()
        .map(|n| find_coord(model, &format!("shank_{n}_r")))
        .collect::<Result<_>>()?;
    let mut curves = Vec::new();
    for c in &FOOT_CURVES {
        let k = find_coord(model, c.coordinate)?;
        let (x, y): (Vec<f64>, Vec<f64>) = c
            .knots
            .iter()
            .map(|(p, d)| (p / 100.0, d.to_radians()))
            .unzip();
        curves.push((
            k,
            Function::Spline(CubicSpline::new(SplineKind::Natural, x, y)?),
        ));
    }
    // Default pose: the foot flat on the floor y = 0 (build_foot puts the ankle 0.08 m up).
    ws.update_positions(model, &q0);
    let calcn0 = *ws.pose(calcn);
    let mut region_bodies = [calcn; 4];
    let mut region_local = [Vec3::zeros(); 4];
    for (i, (name, dx, dz)) in REGIONS.iter().enumerate() {
        let b = find_body(model, name)?;
        let pose = *ws.pose(b);
        let g = Vec3::new(pose.p.x + dx, 0.0, pose.p.z + dz);
        region_bodies[i] = b;
        region_local[i] = pose.inverse().apply(&g);
    }
    // Pivots of the calcaneus: the heel point during heel strike (fixed in the calcaneus), the
    // metatarsal-head point of the forefoot during heel rise (it moves relative to the
    // calcaneus with the midfoot joints, so it is re-expressed every frame; its floor position
    // is the one it has when the heel starts to rise).
    let heel_c = region_local[0];
    let foot_q = |s: f64| {
        let mut q = q0.clone();
        for (k, fun) in &curves {
            q[*k] = fun.value(s);
        }
        for &k in &shank {
            q[k] = 0.0;
        }
        q
    };
    let fore_in_calcn = |ws: &Workspace| {
        ws.pose(calcn)
            .inverse()
            .apply(&ws.point_position(region_bodies[2], &region_local[2]))
    };
    ws.update_positions(model, &foot_q(HEEL_RISE));
    let fore_floor = calcn0.apply(&fore_in_calcn(&ws));
    let bw = BODY_MASS * model.gravity.norm();
    let vscale = {
        let peak = (0..=2000)
            .map(|i| vertical_shape(i as f64 / 2000.0))
            .fold(f64::MIN, f64::max);
        1.1 / peak
    };
    let names: Vec<String> = model.markers().iter().map(|m| m.name.clone()).collect();
    let nm = names.len();
    let mut rng = Rng::new(opts.seed);
    let mut trial = Trial {
        time: Vec::with_capacity(frames),
        q: Vec::with_capacity(frames),
        markers: Trc {
            marker_names: names,
            data_rate: opts.rate_hz,
            camera_rate: opts.rate_hz,
            units_original: "mm".into(),
            file_name: "markers.trc".into(),
            ..Trc::default()
        },
        loads: Vec::with_capacity(frames),
        grf: Vec::with_capacity(frames),
        cop: Vec::with_capacity(frames),
        region_bodies,
    };
    for f in 0..frames {
        let t = f as f64 * dt;
        let s = t / opts.stance_s;
        let mut q = foot_q(s);
        // Tibia at the ground origin: the pose of the calcaneus is tibia_from_calcn.
        ws.update_positions(model, &q);
        let tib_from_calc = *ws.pose(calcn);
        let fore_c = fore_in_calcn(&ws);
        // Wanted calcaneus pose: pitched about its pivot, which stays on the floor.
        let phi = foot_pitch_deg(s).to_radians();
        let r = rot_z(phi) * calcn0.r;
        let (pivot_c, pivot_g) = if s < HEEL_RISE {
            (heel_c, calcn0.apply(&heel_c))
        } else {
            (fore_c, fore_floor)
        };
        let ground_from_calc = Transform::new(r, pivot_g - r * pivot_c);
        let ground_from_tib = ground_from_calc.compose(&tib_from_calc.inverse());
        let [a, b, c] = zxy_angles(&ground_from_tib.r);
        let vals = [
            a,
            b,
            c,
            ground_from_tib.p.x,
            ground_from_tib.p.y,
            ground_from_tib.p.z,
        ];
        for (&k, v) in shank.iter().zip(vals) {
            q[k] = v;
        }
        ws.update_positions(model, &q);
        let got = ws.pose(calcn);
        let err = (got.r - ground_from_calc.r).abs().max() + (got.p - ground_from_calc.p).norm();
        if err > 1e-9 {
            bail!("internal: shank pose reconstruction is off by {err:.3e} at frame {f}");
        }
        for m in model.markers() {
            let p = ws.point_position(m.body, &m.location);
            let n = opts.marker_noise_m;
            trial.markers.positions.push([
                p.x + n * rng.normal(),
                p.y + n * rng.normal(),
                p.z + n * rng.normal(),
            ]);
        }
        // Ground reaction: double-hump vertical, braking then propulsion, a small medial
        // component (the right foot's medial is -z).
        let w = std::f64::consts::PI;
        let fy = bw * vscale * vertical_shape(s).max(0.0);
        let fx = -0.18 * bw * (2.0 * w * s).sin();
        let fz = -0.05 * bw * (w * s).sin();
        let total = Vec3::new(fx, fy, fz);
        let wts = region_weights(s);
        let mut regions = [(Vec3::zeros(), Vec3::zeros()); 4];
        let mut cop = Vec3::zeros();
        for i in 0..4 {
            let mut p = ws.point_position(region_bodies[i], &region_local[i]);
            p.y = 0.0;
            regions[i] = (total * wts[i], p);
            cop += p * wts[i];
        }
        trial.time.push(t);
        trial.q.push(q);
        trial.markers.frame_numbers.push(f as i64 + 1);
        trial.markers.time.push(t);
        trial.loads.push(regions);
        trial.grf.push(total);
        trial.cop.push(cop);
    }
    debug_assert_eq!(trial.markers.positions.len(), frames * nm);
    Ok(trial)
}

/// IK result with states.
struct IkStates {
    ik: IkOutput,
    qd: Vec<Vec<f64>>,
    qdd: Vec<Vec<f64>>,
    /// The smoother's states table, when the smoother ran.
    states: Option<Table>,
}

/// The rows of one series of a trajectory (`[frame][coordinate]`).
fn series_rows(t: &talus_trial::Trajectory, s: TrialSeries) -> Vec<Vec<f64>> {
    t.series(s)
        .map(|v| v.chunks(t.ncoords().max(1)).map(<[f64]>::to_vec).collect())
        .unwrap_or_default()
}

fn solve_ik(model: &Model, trc: &Trc, opts: &DemoOptions) -> Result<IkStates> {
    let markers = trc.to_markers("markers.trc")?;
    let input = IkInput {
        markers: &markers,
        coordinates: None,
    };
    match opts.ik {
        IkMethod::Kalman => {
            let settings = IkSettings {
                method: talus_tools::ik::IkMethod::Kalman,
                kalman: KalmanSettings {
                    marker_noise: opts.marker_noise_m.max(1e-4),
                    jerk_noise_rotational: opts.jerk_noise,
                    jerk_noise_translational: opts.jerk_noise / 100.0,
                    ..KalmanSettings::default()
                },
                ..IkSettings::default()
            };
            let out = talus_tools::ik::run(model, &input, &settings)?;
            let states = out.states_table();
            Ok(IkStates {
                qd: series_rows(&out.trajectory, TrialSeries::Qd),
                qdd: series_rows(&out.trajectory, TrialSeries::Qdd),
                ik: out,
                states,
            })
        }
        IkMethod::PerFrame => {
            let mut ik = talus_tools::ik::run(model, &input, &IkSettings::default())?;
            let nq = model.nq();
            let nf = ik.nframes();
            let time = ik.time().to_vec();
            let mut q = series_rows(&ik.trajectory, TrialSeries::Q);
            let mut qd = vec![vec![0.0; nq]; nf];
            let mut qdd = vec![vec![0.0; nq]; nf];
            for k in 0..nq {
                let y: Vec<f64> = q.iter().map(|q| q[k]).collect();
                let sp = talus_signal::GcvSpline::fit(
                    &time,
                    &y,
                    5,
                    talus_signal::SmoothingCriterion::GeneralizedCrossValidation,
                )
                .with_context(|| format!("GCV spline of coordinate {k}"))?;
                for f in 0..nf {
                    let t = time[f];
                    q[f][k] = sp.value(t);
                    qd[f][k] = sp.derivative(1, t);
                    qdd[f][k] = sp.derivative(2, t);
                }
            }
            let tr = &ik.trajectory;
            ik.trajectory = talus_trial::Trajectory::new(
                tr.labels().to_vec(),
                tr.units().to_vec(),
                time,
                q.concat(),
            )?
            .with(TrialSeries::Qd, qd.concat())?;
            Ok(IkStates {
                ik,
                qd,
                qdd,
                states: None,
            })
        }
    }
}

/// Inverse dynamics of the IK states: without ligaments, the ligaments' generalized forces,
/// the ligament tensions.
struct IdResult {
    tau_without: Vec<Vec<f64>>,
    tau_with: Vec<Vec<f64>>,
    tensions: Vec<Vec<f64>>,
}

fn inverse_dynamics_run(model: &Model, trial: &Trial, st: &IkStates) -> IdResult {
    let nq = model.nq();
    let mut ws = Workspace::new(model);
    let mut out = IdResult {
        tau_without: Vec::new(),
        tau_with: Vec::new(),
        tensions: Vec::new(),
    };
    let mut loads = Vec::with_capacity(4);
    let mut kernel = LigamentKernel::new(model, &vec![true; model.ligaments().len()]);
    for (f, &fi) in st.ik.frames.iter().enumerate() {
        loads.clear();
        for (i, (force, point)) in trial.loads[fi].iter().enumerate() {
            loads.push(BodyLoad {
                body: trial.region_bodies[i],
                force: *force,
                point: *point,
                torque: Vec3::zeros(),
            });
        }
        let q = st.ik.q(f);
        let qd = &st.qd[f];
        let tau = inverse_dynamics(model, &mut ws, q, qd, &st.qdd[f], &loads).to_vec();
        let mut lig = vec![0.0; nq];
        let mut tens = vec![0.0; model.ligaments().len()];
        kernel.eval(model, &ws, q, qd, &mut tens, &mut lig, None);
        out.tau_with
            .push(tau.iter().zip(&lig).map(|(a, b)| a - b).collect());
        out.tau_without.push(tau);
        out.tensions.push(tens);
    }
    out
}

fn table(labels: Vec<String>, name: &str, in_degrees: bool) -> Table {
    let mut t = Table::new(labels);
    t.meta.name = name.into();
    t.meta.version = Some(1);
    t.meta.in_degrees = Some(in_degrees);
    t
}

fn moment_labels(model: &Model) -> Vec<String> {
    model
        .coordinates()
        .iter()
        .map(|c| {
            format!(
                "{}{}",
                c.name,
                if c.motion_type == talus_model::MotionType::Rotational {
                    "_moment"
                } else {
                    "_force"
                }
            )
        })
        .collect()
}

fn external_loads_xml(datafile: &str) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<OpenSimDocument Version=\"40000\">\n\t<ExternalLoads name=\"talus_demo_grf\">\n\t\t<objects>\n",
    );
    for (body, _, _) in REGIONS {
        s.push_str(&format!(
            "\t\t\t<ExternalForce name=\"grf_{body}\">\n\t\t\t\t<applied_to_body>{body}</applied_to_body>\n\t\t\t\t<force_expressed_in_body>ground</force_expressed_in_body>\n\t\t\t\t<point_expressed_in_body>ground</point_expressed_in_body>\n\t\t\t\t<force_identifier>{body}_ground_force_v</force_identifier>\n\t\t\t\t<point_identifier>{body}_ground_force_p</point_identifier>\n\t\t\t\t<torque_identifier>{body}_ground_torque_</torque_identifier>\n\t\t\t\t<data_source_name>{datafile}</data_source_name>\n\t\t\t</ExternalForce>\n"
        ));
    }
    s.push_str(&format!(
        "\t\t</objects>\n\t\t<groups />\n\t\t<datafile>{datafile}</datafile>\n\t\t<external_loads_model_kinematics_file />\n\t\t<lowpass_cutoff_frequency_for_load_kinematics>-1</lowpass_cutoff_frequency_for_load_kinematics>\n\t</ExternalLoads>\n</OpenSimDocument>\n"
    ));
    s
}

fn range_of(v: impl Iterator<Item = f64>) -> f64 {
    let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    hi - lo
}

fn signed_peak(v: impl Iterator<Item = f64>) -> f64 {
    v.fold(0.0, |p: f64, x| if x.abs() > p.abs() { x } else { p })
}

/// Stage timer with optional stderr messages.
struct Stages {
    progress: bool,
    start: Instant,
    timings: Vec<(String, f64)>,
    n: usize,
}

impl Stages {
    const TOTAL: usize = 6;
    fn begin(&mut self, what: &str) {
        self.n += 1;
        if self.progress {
            eprintln!("[{}/{}] {what} ...", self.n, Self::TOTAL);
        }
        self.start = Instant::now();
    }
    fn end(&mut self, short: &str) {
        let dt = self.start.elapsed().as_secs_f64();
        if self.progress {
            eprintln!("      done in {dt:.3} s");
        }
        self.timings.push((short.into(), dt));
    }
}

/// Runs the demo with default options, writing into `out` and printing the summary.
///
/// # Errors
/// When the folder cannot be created or a file cannot be written.
pub fn run(out: &Path) -> Result<()> {
    let summary = run_with(out, &DemoOptions::default())?;
    print!("{}", summary.to_text());
    Ok(())
}

/// Runs the demo (module doc) with `opts`, writing into `out` (created if missing); returns
/// the summary without printing it.
///
/// # Errors
/// Invalid options, an IK failure, or a file that cannot be written (the error names it).
pub fn run_with(out: &Path, opts: &DemoOptions) -> Result<DemoSummary> {
    let mut st = Stages {
        progress: opts.progress,
        start: Instant::now(),
        timings: Vec::new(),
        n: 0,
    };
    let mut notes = Vec::new();

    st.begin("building the 8-DOF foot model (right side, 75 kg)");
    let model = talus_foot::build_foot(&FootOptions {
        sides: Sides::Right,
        body_mass: Some(BODY_MASS),
        ..FootOptions::with_dof(Dof::Eight)
    })?;
    st.end("model");

    st.begin("synthesising a stance phase (kinematics, markers, GRF)");
    let trial = synthesise(&model, opts)?;
    st.end("synthesis");

    st.begin(match opts.ik {
        IkMethod::Kalman => "inverse kinematics (Kalman smoother)",
        IkMethod::PerFrame => "inverse kinematics (per frame + GCV splines)",
    });
    let ik = solve_ik(&model, &trial.markers, opts)?;
    st.end("IK");
    let ik_warnings = ik.ik.warning_lines();

    st.begin("inverse dynamics with and without ligaments");
    let id = inverse_dynamics_run(&model, &trial, &ik);
    st.end("ID");

    // Results.
    let foot: Vec<usize> = FOOT_CURVES
        .iter()
        .map(|c| find_coord(&model, c.coordinate))
        .collect::<Result<_>>()?;
    let nfr = ik.ik.nframes();
    let pct: Vec<f64> = ik
        .ik
        .time()
        .iter()
        .map(|t| 100.0 * t / opts.stance_s)
        .collect();
    let truth_at = |f: usize| &trial.q[ik.ik.frames[f]];
    let mut dofs = Vec::new();
    let mut sq_all = 0.0;
    for &k in &foot {
        let err2: f64 = (0..nfr)
            .map(|f| (ik.ik.q(f)[k] - truth_at(f)[k]).to_degrees().powi(2))
            .sum();
        sq_all += err2;
        dofs.push(DofSummary {
            name: model.coordinates()[k].name.clone(),
            rom_true_deg: range_of((0..nfr).map(|f| truth_at(f)[k].to_degrees())),
            rom_ik_deg: range_of((0..nfr).map(|f| ik.ik.q(f)[k].to_degrees())),
            ik_rms_deg: (err2 / nfr as f64).sqrt(),
            peak_without: signed_peak((0..nfr).map(|f| id.tau_without[f][k] / BODY_MASS)),
            peak_with: signed_peak((0..nfr).map(|f| id.tau_with[f][k] / BODY_MASS)),
        });
    }
    let ik_rms_deg = (sq_all / (nfr * foot.len()) as f64).sqrt();
    let marker_rms_m = {
        let (s, n) = ik.ik.per_frame.iter().fold((0.0, 0usize), |(s, n), d| {
            (s + d.total_squared_error, n + d.markers_used)
        });
        (s / n.max(1) as f64).sqrt()
    };
    let largest_of = |rows: &[Vec<f64>], pct: &[f64]| {
        let mut largest = (String::new(), 0.0, 0.0);
        for (f, row) in rows.iter().enumerate() {
            for (l, &t) in row.iter().enumerate() {
                if t > largest.1 {
                    largest = (model.ligaments()[l].name.clone(), t, pct[f]);
                }
            }
        }
        largest
    };
    let largest = largest_of(&id.tensions, &pct);
    let true_tensions: Vec<Vec<f64>> = {
        let mut ws = Workspace::new(&model);
        trial
            .q
            .iter()
            .map(|q| {
                ws.update_positions(&model, q);
                model
                    .ligaments()
                    .iter()
                    .map(|l| ligament_tension(l, path_length(&model, &ws, &l.path, q)))
                    .collect()
            })
            .collect()
    };
    let true_pct: Vec<f64> = trial
        .time
        .iter()
        .map(|t| 100.0 * t / opts.stance_s)
        .collect();
    let largest_true = largest_of(&true_tensions, &true_pct);
    let bw = BODY_MASS * model.gravity.norm();
    let half = trial.grf.len() / 2;
    let peak_y = |r: &[Vec3]| r.iter().map(|g| g.y).fold(0.0, f64::max) / bw;
    let grf_peaks_bw = (peak_y(&trial.grf[..half]), peak_y(&trial.grf[half..]));

    st.begin("writing files");
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut files: Vec<(String, PathBuf)> = Vec::new();
    let osim = out.join("foot_8dof_r.osim");
    let model_file = match talus_osim::export::write_osim(&model, &osim) {
        Ok(()) => {
            files.push(("model (OpenSim 4)".into(), osim.clone()));
            Some(osim)
        }
        Err(e) => {
            notes.push(format!("model not written: {}: {e}", osim.display()));
            None
        }
    };
    let trc_path = out.join("markers.trc");
    talus_io::write_trc(&trc_path, &trial.markers)?;
    files.push(("markers (mm, 1 mm noise)".into(), trc_path));

    // True coordinates.
    let mut truth = table(
        model.coordinates().iter().map(|c| c.name.clone()).collect(),
        "true coordinates (synthetic)",
        true,
    );
    for (t, q) in trial.time.iter().zip(&trial.q) {
        truth.push_row(*t, &to_degrees(&model, q))?;
    }
    let truth_path = out.join("true_coordinates.mot");
    talus_io::write_sto(&truth_path, &truth)?;
    files.push(("true coordinates (deg)".into(), truth_path));

    // GRF: per region force, point, torque, then the total and its COP.
    let mut labels = Vec::new();
    for (body, _, _) in REGIONS {
        for x in ["vx", "vy", "vz", "px", "py", "pz"] {
            labels.push(format!("{body}_ground_force_{x}"));
        }
        for x in ["x", "y", "z"] {
            labels.push(format!("{body}_ground_torque_{x}"));
        }
    }
    for x in ["vx", "vy", "vz", "px", "py", "pz"] {
        labels.push(format!("total_ground_force_{x}"));
    }
    let mut grf = table(labels, "ground reaction force (synthetic)", false);
    grf.meta.comments = vec![
        "Four-region split of one synthetic GRF (calcaneus, midfoot, forefoot, toes); forces N, points m, in ground.".into(),
        "grf.xml applies the regional columns; total_* is their sum and centre of pressure (do not apply both).".into(),
    ];
    for (f, t) in trial.time.iter().enumerate() {
        let mut row = Vec::with_capacity(grf.labels.len());
        for (force, point) in &trial.loads[f] {
            row.extend([
                force.x, force.y, force.z, point.x, point.y, point.z, 0.0, 0.0, 0.0,
            ]);
        }
        let (g, c) = (trial.grf[f], trial.cop[f]);
        row.extend([g.x, g.y, g.z, c.x, c.y, c.z]);
        grf.push_row(*t, &row)?;
    }
    let grf_path = out.join("grf.mot");
    talus_io::write_sto(&grf_path, &grf)?;
    files.push(("GRF (4 regions + total)".into(), grf_path));
    let xml_path = out.join("grf.xml");
    talus_io::write_atomic(&xml_path, external_loads_xml("grf.mot").as_bytes())?;
    files.push(("ExternalLoads for `talus id`".into(), xml_path.clone()));

    let ik_path = out.join("ik.mot");
    talus_io::write_sto(&ik_path, &ik.ik.motion_table())?;
    files.push(("IK coordinates (deg)".into(), ik_path.clone()));
    let diag = out.join("ik_diagnostics.tsv");
    talus_io::write_atomic(&diag, ik.ik.diagnostics_text().as_bytes())?;
    files.push(("IK per-frame diagnostics".into(), diag));
    if !ik_warnings.is_empty() {
        let p = out.join("ik_warnings.txt");
        let mut text = ik_warnings.join("\n");
        text.push('\n');
        talus_io::write_atomic(&p, text.as_bytes())?;
        notes.push(format!(
            "IK reported {} warning(s) (e.g. markers rejected by the innovation gate): {}",
            ik_warnings.len(),
            p.display()
        ));
        files.push(("IK warnings".into(), p));
    }
    if let Some(states) = &ik.states {
        let p = out.join("ik_states.sto");
        talus_io::write_sto(&p, states)?;
        files.push(("Kalman states q, qd, qdd and SDs".into(), p));
    }
    let tau_table = |rows: &[Vec<f64>]| -> Result<Table> {
        let mut t = table(
            moment_labels(&model),
            "Inverse Dynamics Generalized Forces",
            false,
        );
        for (time, r) in ik.ik.time().iter().zip(rows) {
            t.push_row(*time, r)?;
        }
        Ok(t)
    };
    let (tau_without, tau_with) = (tau_table(&id.tau_without)?, tau_table(&id.tau_with)?);
    for (name, what, t) in [
        (
            "id_without_ligaments.sto",
            "ID without ligaments (N m)",
            &tau_without,
        ),
        (
            "id_with_ligaments.sto",
            "ID with ligaments (N m)",
            &tau_with,
        ),
    ] {
        let p = out.join(name);
        talus_io::write_sto(&p, t)?;
        files.push((what.into(), p));
    }
    let mut lig = table(
        model.ligaments().iter().map(|l| l.name.clone()).collect(),
        "ligament tensions",
        false,
    );
    for (time, r) in ik.ik.time().iter().zip(&id.tensions) {
        lig.push_row(*time, r)?;
    }
    let lig_path = out.join("ligament_forces.sto");
    talus_io::write_sto(&lig_path, &lig)?;
    files.push(("ligament tensions (N)".into(), lig_path));
    // Joint powers P = tau qd (W): net (no ligaments) and with the ligaments' share removed.
    let power_of = |moments: &Table| {
        talus_tools::power::run(
            &model,
            &PowerInput {
                moments,
                trajectory: &ik.ik.trajectory,
            },
            &PowerSettings {
                coordinates: Some(
                    foot.iter()
                        .map(|&k| model.coordinates()[k].name.clone())
                        .collect(),
                ),
            },
        )
    };
    let (p_net, p_lig) = (power_of(&tau_without)?.power, power_of(&tau_with)?.power);
    let mut plabels = p_net.labels.clone();
    plabels.extend(p_lig.labels.iter().map(|l| format!("{l}_with_ligaments")));
    let mut pw = table(plabels, "joint powers", false);
    pw.meta.comments = vec![
        "P = tau * qd (W) per foot DOF; <dof>_power uses the net moment (ID without ligaments), <dof>_power_with_ligaments the moment left after the ligaments.".into(),
    ];
    for f in 0..nfr {
        let row = [p_net.row(f), p_lig.row(f)].concat();
        pw.push_row(ik.ik.time()[f], &row)?;
    }
    let pw_path = out.join("joint_powers.sto");
    talus_io::write_sto(&pw_path, &pw)?;
    files.push(("joint powers (W)".into(), pw_path));
    st.end("files");

    st.begin("plotting");
    if opts.plots {
        let ik_label = match opts.ik {
            IkMethod::Kalman => "IK (Kalman)",
            IkMethod::PerFrame => "IK (per frame)",
        };
        let angle_panels: Vec<Panel> = foot
            .iter()
            .map(|&k| Panel {
                title: model.coordinates()[k].name.clone(),
                x_label: "% stance".into(),
                y_label: "deg".into(),
                series: vec![
                    Series {
                        label: "true".into(),
                        x: true_pct.clone(),
                        y: trial.q.iter().map(|q| q[k].to_degrees()).collect(),
                        band: None,
                    },
                    Series {
                        label: ik_label.into(),
                        x: pct.clone(),
                        y: (0..nfr).map(|f| ik.ik.q(f)[k].to_degrees()).collect(),
                        band: None,
                    },
                ],
            })
            .collect();
        let moment_panels: Vec<Panel> = foot
            .iter()
            .map(|&k| Panel {
                title: format!("{} moment", model.coordinates()[k].name),
                x_label: "% stance".into(),
                y_label: "N m/kg".into(),
                series: vec![
                    Series {
                        label: "without ligaments".into(),
                        x: pct.clone(),
                        y: id.tau_without.iter().map(|r| r[k] / BODY_MASS).collect(),
                        band: None,
                    },
                    Series {
                        label: "with ligaments".into(),
                        x: pct.clone(),
                        y: id.tau_with.iter().map(|r| r[k] / BODY_MASS).collect(),
                        band: None,
                    },
                ],
            })
            .collect();
        // GRF and the largest ligaments.
        let mut top: Vec<(usize, f64)> = (0..model.ligaments().len())
            .map(|l| (l, id.tensions.iter().map(|r| r[l]).fold(0.0, f64::max)))
            .collect();
        top.sort_by(|a, b| b.1.total_cmp(&a.1));
        let heel0 = trial.cop[0].x;
        let grf_panels = vec![
            Panel {
                title: "ground reaction force".into(),
                x_label: "% stance".into(),
                y_label: "body weights".into(),
                series: ["anterior (x)", "vertical (y)", "lateral (z)"]
                    .iter()
                    .enumerate()
                    .map(|(i, l)| Series {
                        label: (*l).into(),
                        x: true_pct.clone(),
                        y: trial.grf.iter().map(|g| g[i] / bw).collect(),
                        band: None,
                    })
                    .collect(),
            },
            Panel {
                title: "centre of pressure".into(),
                x_label: "% stance".into(),
                y_label: "m from the heel contact".into(),
                series: vec![Series {
                    label: "anterior".into(),
                    x: true_pct.clone(),
                    y: trial.cop.iter().map(|c| c.x - heel0).collect(),
                    band: None,
                }],
            },
            Panel {
                title: "largest ligament forces".into(),
                x_label: "% stance".into(),
                y_label: "N".into(),
                series: top
                    .iter()
                    .take(4)
                    .map(|&(l, _)| Series {
                        label: model.ligaments()[l].name.clone(),
                        x: pct.clone(),
                        y: id.tensions.iter().map(|r| r[l]).collect(),
                        band: None,
                    })
                    .collect(),
            },
        ];
        for (name, panels, cols, what) in [
            ("joint_angles", &angle_panels, 4, "joint angles, true vs IK"),
            (
                "joint_moments",
                &moment_panels,
                4,
                "moments with/without ligaments",
            ),
            ("grf", &grf_panels, 3, "GRF, COP, ligament forces"),
        ] {
            let svg = out.join(format!("{name}.svg"));
            let png = out.join(format!("{name}.png"));
            talus_report::plot_grid(panels, cols, Some(&svg), Some(&png))?;
            files.push((format!("plot: {what} (SVG)"), svg));
            files.push((format!("plot: {what} (PNG)"), png));
        }
    }
    st.end("plots");

    let q = |p: &Path| {
        let s = p.display().to_string();
        if s.contains([' ', '\'', '"']) {
            format!("'{s}'")
        } else {
            s
        }
    };
    let rerun_command = match &model_file {
        Some(m) => format!(
            "talus id --model {} --coordinates {} --external-loads {} --exclude Muscles --out {}",
            q(m),
            q(&ik_path),
            q(&xml_path),
            q(&out.join("id_rerun.sto"))
        ),
        None => "(no model file was written, so `talus id` cannot be re-run)".into(),
    };
    Ok(DemoSummary {
        frames: nfr,
        rate_hz: opts.rate_hz,
        stance_s: opts.stance_s,
        markers: trial.markers.nmarkers(),
        marker_noise_m: opts.marker_noise_m,
        ik: opts.ik,
        dofs,
        ik_rms_deg,
        marker_rms_m,
        largest_ligament: largest,
        largest_ligament_true: largest_true,
        grf_peaks_bw,
        timings: st.timings,
        files,
        rerun_command,
        notes,
    })
}

fn to_degrees(model: &Model, q: &[f64]) -> Vec<f64> {
    q.iter()
        .zip(model.coordinates())
        .map(|(v, c)| {
            if c.motion_type == talus_model::MotionType::Rotational {
                v.to_degrees()
            } else {
                *v
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zxy_angles_invert_the_product() {
        let (a, b, c) = (0.3, -0.2, 0.7);
        let rx = |t: f64| Mat3::new(1.0, 0.0, 0.0, 0.0, t.cos(), -t.sin(), 0.0, t.sin(), t.cos());
        let ry = |t: f64| Mat3::new(t.cos(), 0.0, t.sin(), 0.0, 1.0, 0.0, -t.sin(), 0.0, t.cos());
        let r = rot_z(a) * rx(b) * ry(c);
        let got = zxy_angles(&r);
        // Round-off only: 1e-12 rad.
        for (g, w) in got.iter().zip([a, b, c]) {
            assert!((g - w).abs() < 1e-12, "{got:?}");
        }
    }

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

    #[test]
    fn noise_is_reproducible_and_standard() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        let xs: Vec<f64> = (0..20000).map(|_| a.normal()).collect();
        let ys: Vec<f64> = (0..20000).map(|_| b.normal()).collect();
        assert_eq!(xs, ys);
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64;
        // 20000 samples: SE of the mean 0.007, of the variance 0.01; 5 SE margins.
        assert!(mean.abs() < 0.035, "{mean}");
        assert!((var - 1.0).abs() < 0.05, "{var}");
    }
}
