//! A synthetic right-foot stance with known answers: four separate load patches (heel,
//! lateral midfoot, metatarsal heads, toes) on a 48 x 40 grid (7.62 x 5.08 mm), their loads
//! rising and falling as in stance (heel first, toes last) and each patch's pressure bump
//! moving forward inside it. Patch rows (x): heel 8-14, midfoot 16-18, forefoot 21-27, toes
//! 30-34; the gaps between them hold the borders of the default rule for the landmarks below
//! (0.8 sensor from the nearest patch, at least; checked by the tests).

use talus_pressure::{Format, Landmarks, Recording, Unit};

pub const PITCH: [f64; 2] = [7.62e-3, 5.08e-3];
pub const ROWS: usize = 48;
pub const COLS: usize = 40;
/// Frames; the stance runs from frame 5 to frame 85 (loads zero at both ends).
pub const FRAMES: usize = 91;
pub const DT: f64 = 0.008;

/// Patch `k` (heel to toe): rows, columns (inclusive), the bump's column centres.
pub const PATCHES: [([usize; 2], [usize; 2], &[f64]); 4] = [
    ([8, 14], [16, 24], &[20.0]),
    ([16, 18], [13, 17], &[15.0]),
    ([21, 27], [13, 27], &[15.0, 25.0]),
    ([30, 34], [20, 26], &[23.0]),
];

/// Stance fraction intervals in which each patch is loaded.
pub const PHASES: [[f64; 2]; 4] = [[0.0, 0.6], [0.1, 0.7], [0.25, 1.0], [0.45, 1.0]];

/// Peak value of each patch's bump (N per sensor).
const AMPLITUDE: [f64; 4] = [30.0, 8.0, 25.0, 12.0];

/// Row centre (sensor units) of patch `k`'s bump at stance fraction `tau`: it travels
/// through the middle of the patch, symmetric about the middle of its phase.
pub fn bump_row(k: usize, tau: f64) -> f64 {
    let ([r0, r1], _, _) = PATCHES[k];
    let [a, b] = PHASES[k];
    let mid = (r0 + r1) as f64 / 2.0;
    let half = (r1 - r0) as f64 / 4.0;
    mid + half * (2.0 * (tau - a) / (b - a) - 1.0)
}

pub fn envelope(k: usize, tau: f64) -> f64 {
    let [a, b] = PHASES[k];
    if tau <= a || tau >= b {
        0.0
    } else {
        (std::f64::consts::PI * (tau - a) / (b - a)).sin().powi(2)
    }
}

pub fn tau(f: usize) -> f64 {
    (f as f64 - 5.0) / 80.0
}

pub struct Truth {
    /// Per frame, each patch's force (N).
    pub force: Vec<[f64; 4]>,
    /// Per frame, each patch's analytic centre of pressure (m; NaN unloaded).
    pub cop: Vec<[[f64; 2]; 4]>,
}

/// The recording (N per sensor) and its truth.
pub fn stance() -> (Recording, Truth) {
    let n = ROWS * COLS;
    let mut values = vec![0.0; FRAMES * n];
    let mut force = vec![[0.0; 4]; FRAMES];
    let mut cop = vec![[[f64::NAN; 2]; 4]; FRAMES];
    for f in 0..FRAMES {
        let t = tau(f);
        for (k, (rows, cols, bumps)) in PATCHES.iter().enumerate() {
            let e = envelope(k, t);
            if e == 0.0 {
                continue;
            }
            let br = bump_row(k, t);
            for r in rows[0]..=rows[1] {
                for c in cols[0]..=cols[1] {
                    let mut v = 0.0;
                    for bc in bumps.iter() {
                        let d2 = (r as f64 - br).powi(2) + (c as f64 - bc).powi(2);
                        v += AMPLITUDE[k] * e * (0.01 + (-d2 / 2.0).exp());
                    }
                    values[f * n + r * COLS + c] = v;
                    force[f][k] += v;
                }
            }
            let bc = bumps.iter().sum::<f64>() / bumps.len() as f64;
            cop[f][k] = [(br + 0.5) * PITCH[0], (bc + 0.5) * PITCH[1]];
        }
    }
    let rec = Recording {
        times: (0..FRAMES).map(|f| f as f64 * DT).collect(),
        rows: ROWS,
        cols: COLS,
        pitch: PITCH,
        unit: Unit::Newton,
        values,
        format: Format::RsScan,
    };
    (rec, Truth { force, cop })
}

/// The landmarks the points method is given: the heel and toes patches' centres, the
/// forefoot's two bumps.
pub fn landmarks() -> Landmarks {
    let at = |r: f64, c: f64| [(r + 0.5) * PITCH[0], (c + 0.5) * PITCH[1]];
    Landmarks {
        calcaneus: at(11.0, 20.0),
        met5: at(24.0, 15.0),
        met1: at(24.0, 25.0),
        toes: at(32.0, 23.0),
    }
}

/// A second family of truths, not the one the rule's fractions were checked on: a foot of
/// either side, turned by any heading on the plate, any pitch, noise below the threshold in
/// every sensor. Patches are rectangles in the foot frame (mm; `u` from the heel centre
/// forward, `v` to the walker's left; a left foot mirrors `v`): heel u -30..30 v -25..25,
/// midfoot u 45..70 v -30..-10 (lateral), forefoot u 85..150 v -35..35 (bumps at the heads,
/// u 130, v -25 and 25), toes u 165..200 v 5..30 (medial): gaps of 15 mm (up to 3 unloaded
/// sensors at 5 mm: the tests link contacts over 4). A sensor belongs to the patch its
/// centre lies in.
pub struct FootSpec {
    pub left: bool,
    /// Heading of `u` on the plate, rad from +x.
    pub heading: f64,
    /// Heel centre on the plate, m.
    pub origin: [f64; 2],
    pub pitch: [f64; 2],
    pub rows: usize,
    pub cols: usize,
    /// Noise amplitude (uniform in [0, noise)) in every sensor and frame.
    pub noise: f64,
    /// The contact threshold the test uses (above the noise).
    pub threshold: f64,
}

const FOOT_PATCHES: [[f64; 4]; 4] = [
    [-30.0, 30.0, -25.0, 25.0],
    [45.0, 70.0, -30.0, -10.0],
    [85.0, 150.0, -35.0, 35.0],
    [165.0, 200.0, 5.0, 30.0],
];
const FOOT_BUMPS: [&[[f64; 2]]; 4] = [
    &[[0.0, 0.0]],
    &[[57.5, -20.0]],
    &[[130.0, -25.0], [130.0, 25.0]],
    &[[185.0, 17.5]],
];

impl FootSpec {
    fn side(&self) -> f64 {
        if self.left { -1.0 } else { 1.0 }
    }

    /// Foot frame (mm) to plate (m).
    pub fn to_plate(&self, u: f64, v: f64) -> [f64; 2] {
        let (s, c) = self.heading.sin_cos();
        let v = v * self.side();
        [
            self.origin[0] + (c * u - s * v) * 1e-3,
            self.origin[1] + (s * u + c * v) * 1e-3,
        ]
    }

    /// Plate (m) to foot frame (mm).
    pub fn to_foot(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.heading.sin_cos();
        let (x, y) = ((p[0] - self.origin[0]) * 1e3, (p[1] - self.origin[1]) * 1e3);
        [c * x + s * y, (-s * x + c * y) * self.side()]
    }

    /// The patch holding plate point `p`, if any.
    pub fn patch_of(&self, p: [f64; 2]) -> Option<usize> {
        let [u, v] = self.to_foot(p);
        FOOT_PATCHES
            .iter()
            .position(|r| u >= r[0] && u <= r[1] && v >= r[2] && v <= r[3])
    }

    /// The design landmarks on the plate.
    pub fn landmarks(&self) -> Landmarks {
        Landmarks {
            calcaneus: self.to_plate(0.0, 0.0),
            met5: self.to_plate(130.0, -25.0),
            met1: self.to_plate(130.0, 25.0),
            toes: self.to_plate(185.0, 17.5),
        }
    }

    /// The recording (N per sensor) and per frame each patch's force over its sensors above
    /// the threshold.
    pub fn stance(&self) -> (Recording, Vec<[f64; 4]>) {
        let n = self.rows * self.cols;
        let mut values = vec![0.0; FRAMES * n];
        let mut force = vec![[0.0; 4]; FRAMES];
        let mut seed: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for f in 0..FRAMES {
            let t = tau(f);
            for r in 0..self.rows {
                for c in 0..self.cols {
                    let p = [
                        (r as f64 + 0.5) * self.pitch[0],
                        (c as f64 + 0.5) * self.pitch[1],
                    ];
                    let mut v = self.noise * rnd();
                    if let Some(k) = self.patch_of(p) {
                        let e = envelope(k, t);
                        let [u, w] = self.to_foot(p);
                        for b in FOOT_BUMPS[k] {
                            let d2 = (u - b[0]).powi(2) + (w - b[1]).powi(2);
                            v += AMPLITUDE[k] * e * (0.02 + (-d2 / (2.0 * 64.0)).exp());
                        }
                        if v > self.threshold {
                            force[f][k] += v;
                        }
                    }
                    values[f * n + r * self.cols + c] = v;
                }
            }
        }
        let rec = Recording {
            times: (0..FRAMES).map(|f| f as f64 * DT).collect(),
            rows: self.rows,
            cols: self.cols,
            pitch: self.pitch,
            unit: Unit::Newton,
            values,
            format: Format::RsScan,
        };
        (rec, force)
    }
}
