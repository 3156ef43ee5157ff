//! The four foot segments in contact with the floor as regions of the plate, from four
//! landmarks (thesis section 3.4.2, fig. 3.14): the calcaneus `C`, the heads of the 5th and
//! 1st metatarsals `M5`, `M1`, and the toes `T`.
//!
//! # The rule ([`RegionRule`], plate frame)
//! `M = (M1 + M5) / 2`, the axis `u = (M - C) / |M - C|`, `D = |M - C|`, and for a point
//! `p`, `s = (p - C) · u`.
//! * **toes**: `p` beyond the metatarsophalangeal line: the line through `M1` and `M5`
//!   moved distally along `u` by `mtp · ((T - M) · u)` (default half-way from the heads to the
//!   toes point); "beyond" is the side its normal `n` (`n · u > 0`) points to;
//! * else **forefoot** when `s >= tmt · D` (tarsometatarsal border, default 0.60);
//! * else **midfoot** when `s >= chopart · D` (Chopart border, default 0.30);
//! * else **calcaneus**.
//!
//! Figure: `crates/talus-pressure/doc/regions.svg` (written by `examples/regions_figure.rs`),
//! the rule on the synthetic stance of the tests with the landmarks given and found.
//!
//! The default fractions put the borders where the joints lie on an average adult foot
//! seen from below, with the calcaneus point at the heel's pressure centre: the Chopart
//! joint ~5 cm and the tarsometatarsal joints ~10 cm ahead of it, of ~16.5 cm from it to the
//! metatarsal heads. They are settings, not measurements.
//!
//! # `footprint`: the landmarks from the peak-pressure image ([`footprint_landmarks`])
//! With the contact's foot axis (heel centre `H`, direction `u`, `v = z × u`, footprint
//! length `L` from its rear end `s0`): `C` = `H` (the heel centroid); in the metatarsal band
//! (`0.55 L` to `0.82 L` from `s0`), whose loaded sensors span `[l0, l1]` across the axis
//! (`l = ±(p - H) · v`, medial positive: `+v` for a right foot), `M1` = the sensor of largest
//! peak pressure in its medial third (`l >= l1 - (l1 - l0) / 3`) and `M5` that in its lateral
//! third (`l <= l0 + (l1 - l0) / 3`); `T` =
//! the sensor of largest peak pressure beyond `M` by more than 40 % of the distance from `M`
//! to the footprint's front end (the hallux in a normal footprint).

use serde::Serialize;

use crate::contacts::{Contact, Side, dot, peak_points, sub};
use crate::{PressureError, Recording};

/// The foot segments in contact with the floor, heel to toe.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Segment {
    /// Calcaneus (body `calcn_<side>`).
    Calcaneus,
    /// Midfoot (`midfoot_<side>`).
    Midfoot,
    /// Forefoot (`forefoot_<side>`).
    Forefoot,
    /// Toes (`toes_<side>`).
    Toes,
}

/// The segments in their order (the index of [`Segment::index`]).
pub const SEGMENTS: [Segment; 4] = [
    Segment::Calcaneus,
    Segment::Midfoot,
    Segment::Forefoot,
    Segment::Toes,
];

impl Segment {
    /// 0 to 3, heel to toe.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The body name stem of talus-foot's model (`calcn`, `midfoot`, `forefoot`, `toes`).
    pub fn body_stem(self) -> &'static str {
        match self {
            Segment::Calcaneus => "calcn",
            Segment::Midfoot => "midfoot",
            Segment::Forefoot => "forefoot",
            Segment::Toes => "toes",
        }
    }

    /// The body of this segment on `side`, e.g. `calcn_r`.
    pub fn body(self, side: Side) -> String {
        format!("{}_{}", self.body_stem(), side.suffix())
    }
}

/// The four landmarks of a contact, plate frame, m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Landmarks {
    /// Calcaneus.
    pub calcaneus: [f64; 2],
    /// Head of the 5th metatarsal.
    pub met5: [f64; 2],
    /// Head of the 1st metatarsal.
    pub met1: [f64; 2],
    /// Toes (hallux).
    pub toes: [f64; 2],
}

/// The border fractions of the rule (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RegionRule {
    /// Chopart border, fraction of `|M - C|` from `C`.
    pub chopart: f64,
    /// Tarsometatarsal border, fraction of `|M - C|` from `C`.
    pub tmt: f64,
    /// Metatarsophalangeal line, fraction of the way from the heads to the toes point.
    pub mtp: f64,
}

impl Default for RegionRule {
    fn default() -> Self {
        RegionRule {
            chopart: 0.30,
            tmt: 0.60,
            mtp: 0.5,
        }
    }
}

/// The four regions of one contact.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Regions {
    /// The landmarks.
    pub landmarks: Landmarks,
    /// The rule.
    pub rule: RegionRule,
    /// Unit axis `u`.
    pub axis: [f64; 2],
    /// `|M - C|`, m.
    pub length: f64,
    /// A point of the metatarsophalangeal line, m.
    pub mtp_point: [f64; 2],
    /// Unit normal of the metatarsophalangeal line (`n · u > 0`).
    pub mtp_normal: [f64; 2],
}

impl Regions {
    /// The regions the landmarks and the rule give.
    ///
    /// # Errors
    /// Landmarks that do not make a foot: `C` on `M`, the toes not ahead of the heads, the
    /// line of the heads along the axis, or fractions out of order.
    pub fn new(lm: Landmarks, rule: RegionRule) -> Result<Regions, PressureError> {
        let bad = |m: &str| PressureError::Invalid(format!("landmarks {lm:?}: {m}"));
        if !(0.0 < rule.chopart && rule.chopart < rule.tmt && rule.mtp >= 0.0) {
            return Err(bad("the rule needs 0 < chopart < tmt and mtp >= 0"));
        }
        let m = [
            (lm.met1[0] + lm.met5[0]) / 2.0,
            (lm.met1[1] + lm.met5[1]) / 2.0,
        ];
        let d = sub(m, lm.calcaneus);
        let len = dot(d, d).sqrt();
        if len.is_nan() || len <= 1e-6 {
            return Err(bad("the calcaneus point is on the metatarsal heads"));
        }
        let u = [d[0] / len, d[1] / len];
        let toe_ahead = dot(sub(lm.toes, m), u);
        if toe_ahead.is_nan() || toe_ahead <= 0.0 {
            return Err(bad("the toes point is not ahead of the metatarsal heads"));
        }
        let w = sub(lm.met1, lm.met5);
        let wn = dot(w, w).sqrt();
        if wn.is_nan() || wn <= 1e-6 {
            return Err(bad("the two metatarsal heads coincide"));
        }
        let mut n = [-w[1] / wn, w[0] / wn];
        if dot(n, u) < 0.0 {
            n = [-n[0], -n[1]];
        }
        if dot(n, u) < 0.2 {
            return Err(bad(
                "the line of the metatarsal heads runs along the foot axis",
            ));
        }
        let shift = rule.mtp * toe_ahead;
        Ok(Regions {
            landmarks: lm,
            rule,
            axis: u,
            length: len,
            mtp_point: [m[0] + shift * u[0], m[1] + shift * u[1]],
            mtp_normal: n,
        })
    }

    /// The segment whose region holds `p` (plate frame, m).
    pub fn segment_of(&self, p: [f64; 2]) -> Segment {
        if dot(sub(p, self.mtp_point), self.mtp_normal) > 0.0 {
            return Segment::Toes;
        }
        let s = dot(sub(p, self.landmarks.calcaneus), self.axis);
        if s >= self.rule.tmt * self.length {
            Segment::Forefoot
        } else if s >= self.rule.chopart * self.length {
            Segment::Midfoot
        } else {
            Segment::Calcaneus
        }
    }

    /// The three borders as lines (a point and a unit direction), heel to toe: Chopart,
    /// tarsometatarsal, metatarsophalangeal.
    pub fn borders(&self) -> [([f64; 2], [f64; 2]); 3] {
        let u = self.axis;
        let c = self.landmarks.calcaneus;
        let at = |f: f64| [c[0] + f * self.length * u[0], c[1] + f * self.length * u[1]];
        let across = [-u[1], u[0]];
        let n = self.mtp_normal;
        [
            (at(self.rule.chopart), across),
            (at(self.rule.tmt), across),
            (self.mtp_point, [-n[1], n[0]]),
        ]
    }
}

/// The landmarks of `contact` found in its peak-pressure image (module doc).
///
/// # Errors
/// A footprint without loaded sensors in the metatarsal band on both sides of the axis, or
/// without any beyond the heads.
pub fn footprint_landmarks(
    rec: &Recording,
    contact: &Contact,
    threshold: f64,
) -> Result<Landmarks, PressureError> {
    let pts = peak_points(rec, contact, threshold);
    let a = &contact.axis;
    let (h, u) = (a.heel, a.direction);
    let v = [-u[1], u[0]];
    let s: Vec<f64> = pts.iter().map(|(p, _)| dot(sub(*p, h), u)).collect();
    let s0 = s.iter().copied().fold(f64::INFINITY, f64::min);
    let s1 = s.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let len = s1 - s0;
    let medial_sign = if contact.side == Side::Right {
        1.0
    } else {
        -1.0
    };
    let argmax = |keep: &dyn Fn(usize) -> bool| {
        (0..pts.len())
            .filter(|&i| keep(i))
            .max_by(|&i, &j| pts[i].1.total_cmp(&pts[j].1))
            .map(|i| pts[i].0)
    };
    let in_band = |i: usize| (0.55 * len..=0.82 * len).contains(&(s[i] - s0));
    let lateral = |i: usize| dot(sub(pts[i].0, h), v) * medial_sign;
    let missing = |what: &str| {
        PressureError::Invalid(format!(
            "contact frames {}-{}: no loaded sensor {what} in its peak image",
            contact.first_frame, contact.last_frame
        ))
    };
    let band: Vec<f64> = (0..pts.len())
        .filter(|&i| in_band(i))
        .map(lateral)
        .collect();
    if band.is_empty() {
        return Err(missing("in the metatarsal band"));
    }
    let l0 = band.iter().copied().fold(f64::INFINITY, f64::min);
    let l1 = band.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let third = (l1 - l0) / 3.0;
    let met1 = argmax(&|i| in_band(i) && lateral(i) >= l1 - third)
        .ok_or_else(|| missing("in the medial third of the metatarsal band"))?;
    let met5 = argmax(&|i| in_band(i) && lateral(i) <= l0 + third)
        .ok_or_else(|| missing("in the lateral third of the metatarsal band"))?;
    let m = [(met1[0] + met5[0]) / 2.0, (met1[1] + met5[1]) / 2.0];
    let sm = dot(sub(m, h), u);
    let toes =
        argmax(&|i| s[i] > sm + 0.4 * (s1 - sm)).ok_or_else(|| missing("beyond the heads"))?;
    Ok(Landmarks {
        calcaneus: h,
        met5,
        met1,
        toes,
    })
}

/// Reads a points file: the four landmarks of one or more contacts, plate frame, mm.
///
/// ```text
/// # contact landmark x_mm y_mm   (contact: its index in `talus pressure contacts`)
/// 1 calcaneus 685.2 195.4
/// 1 met5      834.0 231.1
/// 1 met1      842.0 201.2
/// 1 toes      880.0 191.0
/// ```
/// Landmarks: `calcaneus`, `met5`, `met1`, `toes`; `#` starts a comment; fields are separated
/// by whitespace or commas.
///
/// # Errors
/// [`PressureError::Parse`] naming the file and line: a line that is not four fields, an
/// unknown landmark, a number that is not finite, a landmark given twice; or a contact
/// without all four.
pub fn read_points(
    text: &str,
    file: &str,
) -> Result<std::collections::BTreeMap<usize, Landmarks>, PressureError> {
    let mut got: std::collections::BTreeMap<usize, [Option<[f64; 2]>; 4]> = Default::default();
    const NAMES: [&str; 4] = ["calcaneus", "met5", "met1", "toes"];
    let mut last_line = 0;
    for (i, line) in text.lines().enumerate() {
        last_line = i + 1;
        let err = |msg: String| PressureError::Parse {
            file: file.to_string(),
            line: i + 1,
            frame: None,
            msg,
        };
        let content = line.split('#').next().unwrap_or("").trim();
        if content.is_empty() {
            continue;
        }
        let f: Vec<&str> = content
            .split(|c: char| c.is_ascii_whitespace() || c == ',')
            .filter(|s| !s.is_empty())
            .collect();
        let [contact, name, x, y] = f[..] else {
            return Err(err(format!(
                "expected 'contact landmark x_mm y_mm', got '{content}'"
            )));
        };
        let contact: usize = contact
            .parse()
            .map_err(|_| err(format!("contact '{contact}' is not an index")))?;
        let k = NAMES
            .iter()
            .position(|n| n.eq_ignore_ascii_case(name))
            .ok_or_else(|| err(format!("landmark '{name}' (calcaneus, met5, met1, toes)")))?;
        let num = |s: &str| {
            talus_text::parse_f64(s)
                .filter(|v| v.is_finite())
                .ok_or_else(|| err(format!("'{s}' is not a finite number")))
        };
        let p = [num(x)? * 1e-3, num(y)? * 1e-3];
        let slot = &mut got.entry(contact).or_default()[k];
        if slot.is_some() {
            return Err(err(format!("contact {contact}: {name} given twice")));
        }
        *slot = Some(p);
    }
    let mut out = std::collections::BTreeMap::new();
    for (c, v) in got {
        match v {
            [Some(calcaneus), Some(met5), Some(met1), Some(toes)] => {
                out.insert(
                    c,
                    Landmarks {
                        calcaneus,
                        met5,
                        met1,
                        toes,
                    },
                );
            }
            _ => {
                let missing: Vec<&str> = (0..4)
                    .filter(|k| v[*k].is_none())
                    .map(|k| NAMES[k])
                    .collect();
                return Err(PressureError::Parse {
                    file: file.to_string(),
                    line: last_line.max(1),
                    frame: None,
                    msg: format!("contact {c}: no {}", missing.join(", ")),
                });
            }
        }
    }
    Ok(out)
}
