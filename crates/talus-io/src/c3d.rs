//! C3D motion-capture files (read only), parsed by hand: markers, analog channels and force
//! platforms of types 1–4 turned into force, centre of pressure and free moment.
//!
//! # Units and frames
//! Positions (markers, plate corners, centre of pressure) are in metres, converted from
//! `POINT:UNITS`; forces in N; moments in N·m. Force-plate moment channels are taken to be in
//! N × (their analog unit's length if it ends in `mm`/`m`, else `POINT:UNITS`). Everything is
//! expressed in the lab (C3D global) frame.
//!
//! # Force-plate sign convention
//! [`ForcePlate::force`], [`ForcePlate::moment`] and [`ForcePlate::free_moment`] are the load
//! the plate channels give, rotated into the lab frame (exactly what ezc3d reports). By the
//! C3D specification that is the load the subject **applies to the plate**, but exporters
//! differ: `walking5.c3d`, for one, stores the reaction (its vertical force is +775 N, lab z
//! up). [`ForcePlate::stores_reaction`] says which one a plate holds, detected from the data:
//! the plate z axis (x × y from the corners) points into the floor by the C3D corner
//! convention, so a load whose plate-z force is negative at its largest magnitude is the
//! reaction on the subject. [`ForcePlate::ground_reaction`] always gives the load **acting on
//! the foot**, which is what OpenSim `ground_force_v*`/`ground_torque_*` columns hold; the centre
//! of pressure is the same either way.
//!
//! # Validation
//! The reader refuses what [`crate::validate`] rules out, as it applies to C3D: repeated point
//! labels, a frame count that `POINT:FRAMES` or the data length contradicts, a point rate above
//! 1 MHz, valid points (residual word not negative) that are not finite, beyond 1e15 in the
//! file's unit or beyond 100 m, analog values not finite or beyond 1e15. Points the residual
//! word marks invalid are missing. The details are in [`parse_c3d`].

use crate::IoError;
use crate::atomic::display_name;
use crate::error::{Location, Rule};
use crate::trc::unit_to_metres;
use crate::validate::{MIN_TIME_STEP, bad_number, beyond_lab, distance_message, first_duplicate};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Byte order / float format of a C3D file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Processor {
    /// Intel: little-endian integers, IEEE floats.
    Intel,
    /// DEC (VAX): little-endian integers, DEC F-floats.
    Dec,
    /// SGI/MIPS: big-endian integers and IEEE floats.
    Mips,
}

/// The values of a C3D parameter, decoded according to its type.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum C3dValue {
    /// Type −1: character data, one string per entry (trailing blanks trimmed). A
    /// one-dimensional char parameter gives one string.
    Chars(Vec<String>),
    /// Type 1: bytes.
    Bytes(Vec<u8>),
    /// Type 2: 16-bit signed integers.
    Ints(Vec<i16>),
    /// Type 4: 32-bit floats, widened.
    Floats(Vec<f64>),
}

/// One parameter of the C3D parameter section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct C3dParameter {
    /// Group name, upper case (e.g. `POINT`).
    pub group: String,
    /// Parameter name, upper case (e.g. `LABELS`).
    pub name: String,
    /// Dimensions as stored (first dimension fastest); empty for a scalar.
    pub dims: Vec<usize>,
    /// Decoded values, in storage order.
    pub value: C3dValue,
    /// Byte offset of the parameter record in the file.
    pub offset: usize,
}

impl C3dParameter {
    /// Numeric values as `f64` (ints, bytes and floats); `None` for character data.
    pub fn as_f64s(&self) -> Option<Vec<f64>> {
        match &self.value {
            C3dValue::Chars(_) => None,
            C3dValue::Bytes(b) => Some(b.iter().map(|v| *v as f64).collect()),
            C3dValue::Ints(v) => Some(v.iter().map(|v| *v as f64).collect()),
            C3dValue::Floats(v) => Some(v.clone()),
        }
    }

    /// Strings of a character parameter; `None` for numeric data.
    pub fn as_strings(&self) -> Option<&[String]> {
        match &self.value {
            C3dValue::Chars(s) => Some(s),
            _ => None,
        }
    }
}

/// Marker (3D point) data of a C3D file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct C3dPoints {
    /// Point labels (`POINT:LABELS`, `LABELS2`, …), one per stored point.
    pub labels: Vec<String>,
    /// Frame rate in Hz.
    pub rate: f64,
    /// `POINT:UNITS` as written (e.g. `mm`); positions were converted from it.
    pub units_original: String,
    /// First frame number of the header (1-based).
    pub first_frame: usize,
    /// Number of frames.
    pub nframes: usize,
    /// Positions, row-major frames × points, metres; NaN where the point is invalid (residual
    /// word negative). A valid point is finite (the reader refuses one that is not).
    pub positions: Vec<[f64; 3]>,
    /// Residual per frame × point, metres; −1 where the point is invalid.
    pub residuals: Vec<f64>,
}

impl C3dPoints {
    /// Index of the point labelled `name` (exact match after trimming).
    pub fn index(&self, name: &str) -> Option<usize> {
        self.labels.iter().position(|l| l == name)
    }

    /// Position (m) of point `idx` at `frame`, `None` if out of range or invalid.
    pub fn get(&self, frame: usize, idx: usize) -> Option<[f64; 3]> {
        let n = self.labels.len();
        if idx >= n || frame >= self.nframes {
            return None;
        }
        let p = *self.positions.get(frame * n + idx)?;
        if p.iter().any(|v| v.is_nan()) {
            None
        } else {
            Some(p)
        }
    }

    /// Time (s) of frame `i`, taking the first stored frame as t = 0: `i / rate`.
    pub fn time(&self, i: usize) -> f64 {
        i as f64 / self.rate
    }
}

/// Analog channel data of a C3D file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct C3dAnalog {
    /// Channel labels (`ANALOG:LABELS`, `LABELS2`, …).
    pub labels: Vec<String>,
    /// Channel units (`ANALOG:UNITS`), as written (empty when absent).
    pub units: Vec<String>,
    /// Analog sampling rate in Hz.
    pub rate: f64,
    /// Analog samples per channel per point frame.
    pub samples_per_frame: usize,
    /// Number of analog samples per channel (`point frames × samples_per_frame`).
    pub nsamples: usize,
    /// Scaled values `(raw − OFFSET) × SCALE × GEN_SCALE`, row-major samples × channels, in the
    /// channel's unit (not converted).
    pub data: Vec<f64>,
}

impl C3dAnalog {
    /// Index of the channel labelled `name`.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.labels.iter().position(|l| l == name)
    }

    /// All samples of channel `c` (empty if out of range).
    pub fn channel(&self, c: usize) -> Vec<f64> {
        let n = self.labels.len();
        if c >= n {
            return Vec::new();
        }
        (0..self.nsamples)
            .filter_map(|s| self.data.get(s * n + c).copied())
            .collect()
    }
}

/// A force platform with its loads computed at every analog sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ForcePlate {
    /// `FORCE_PLATFORM:TYPE` (1–4 computed; others keep geometry only, with empty loads).
    pub plate_type: i32,
    /// `FORCE_PLATFORM:CORNERS` of this plate: the 4 surface corners in the lab frame, metres,
    /// in file order (corner 1 in the plate's +x +y quadrant, then counter-clockwise from above
    /// the plate's x-y plane as seen along −z: 2 = −x +y, 3 = −x −y, 4 = +x −y).
    pub corners: [[f64; 3]; 4],
    /// `FORCE_PLATFORM:ORIGIN` as written (plate frame), metres: by the C3D convention the
    /// vector from the surface centre to the transducer origin (z > 0 for AMTI plates whose z
    /// axis points down). A file with z < 0 is taken to give the opposite vector (as ezc3d).
    pub origin: [f64; 3],
    /// 1-based analog channel numbers used (6 for types 1, 2, 4; 8 for type 3).
    pub channels: Vec<usize>,
    /// Calibration matrix (row-major) for type 4, applied as `[F; M] = C × raw`.
    pub cal_matrix: Option<[[f64; 6]; 6]>,
    /// Centre of the plate surface in the lab frame (mean of the corners), metres.
    pub center: [f64; 3],
    /// Plate axes in the lab frame, row-major: `lab = rotation × plate`, columns are the plate
    /// x (corner 2 → 1), y (corner 4 → 1, made orthogonal) and z = x × y axes.
    pub rotation: [[f64; 3]; 3],
    /// True if the channels hold the load acting on the subject (the reaction), false if they
    /// hold the load applied to the plate (the C3D specification); see the module docs.
    pub stores_reaction: bool,
    /// Force as the channels give it (see `stores_reaction`), lab frame, N, one per analog
    /// sample.
    pub force: Vec<[f64; 3]>,
    /// Moment of the same load about the surface centre `center`, lab frame, N·m.
    pub moment: Vec<[f64; 3]>,
    /// Centre of pressure on the plate surface, lab frame, metres. Computed as
    /// `(−My/Fz, Mx/Fz)` in the plate frame, so it is meaningless (huge, ±inf or NaN) when the
    /// vertical force is near zero: threshold on the force before using it.
    pub cop: Vec<[f64; 3]>,
    /// Free moment of the same load (torque about the COP along the plate normal), lab frame,
    /// N·m: the vector `R·(0, 0, Tz)`.
    pub free_moment: Vec<[f64; 3]>,
}

/// Ground reaction of one plate as OpenSim uses it: the load acting **on the foot**.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct GroundReaction {
    /// Force on the foot, lab frame, N.
    pub force: Vec<[f64; 3]>,
    /// Point of application: the centre of pressure, lab frame, metres.
    pub point: Vec<[f64; 3]>,
    /// Torque on the foot about the COP (free moment), lab frame, N·m.
    pub torque: Vec<[f64; 3]>,
}

impl ForcePlate {
    /// The ground reaction acting on the foot: `force`/`free_moment` as they are if
    /// `stores_reaction`, negated otherwise; the point is the COP.
    pub fn ground_reaction(&self) -> GroundReaction {
        let s = if self.stores_reaction { 1.0 } else { -1.0 };
        let f = |v: &[f64; 3]| [s * v[0], s * v[1], s * v[2]];
        GroundReaction {
            force: self.force.iter().map(f).collect(),
            point: self.cop.clone(),
            torque: self.free_moment.iter().map(f).collect(),
        }
    }
}

/// A parsed C3D file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct C3d {
    /// Byte order of the file.
    pub processor: Processor,
    /// Marker data.
    pub points: C3dPoints,
    /// Analog data.
    pub analog: C3dAnalog,
    /// Force platforms (`FORCE_PLATFORM:USED` of them).
    pub force_plates: Vec<ForcePlate>,
    /// Every parameter, in file order.
    pub parameters: Vec<C3dParameter>,
    /// Non-fatal problems (unsupported plate type, missing labels, …).
    pub warnings: Vec<String>,
}

impl C3d {
    /// The parameter `group:name` (case-insensitive).
    pub fn parameter(&self, group: &str, name: &str) -> Option<&C3dParameter> {
        self.parameters
            .iter()
            .find(|p| p.group.eq_ignore_ascii_case(group) && p.name.eq_ignore_ascii_case(name))
    }
}

/// Reads a C3D file; see [`parse_c3d`].
///
/// # Errors
/// [`IoError::Io`] if unreadable; otherwise as [`parse_c3d`].
pub fn read_c3d(path: impl AsRef<Path>) -> Result<C3d, IoError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| IoError::io(path, e))?;
    parse_c3d(&bytes, &display_name(path))
}

/// Parses the bytes of a C3D file; `path` is used in messages. Never panics.
///
/// # Validation
/// The rules of [`crate::validate`], as they apply to this format:
/// * point labels (`POINT:LABELS`, `LABELS2`, …) unique;
/// * the frame count (header words 4-5, or the `TRIAL:ACTUAL_*_FIELD`s past 65535) agrees
///   with `POINT:FRAMES` when that is given, and with the data section: not shorter than the
///   frames need, and not a whole frame longer beyond the padding of its last 512-byte block;
/// * the point rate at most 1 / [`crate::validate::MIN_TIME_STEP`] (times are `i / rate`);
/// * a point whose residual word is negative is invalid (missing, NaN); any other point
///   (its residual word included) is finite, within [`crate::validate::MAX_MAGNITUDE`] in the
///   file's unit and within [`crate::validate::MAX_MARKER_DISTANCE`] of the lab origin;
/// * every scaled analog value, and the header scale factor, finite and within
///   [`crate::validate::MAX_MAGNITUDE`].
///
/// Analog labels may repeat (force plates often share channel names), and force-plate
/// outputs are not bounded: the centre of pressure is meaningless where the vertical force is
/// near zero (see [`ForcePlate::cop`]).
///
/// # Errors
/// [`IoError::Binary`] naming `path` and the byte offset: file shorter than its header says,
/// unknown processor byte, malformed parameter record, data section too short for the frame
/// count, unknown `POINT:UNITS`, inconsistent analog counts, a force-plate channel number
/// outside the analog channels. [`IoError::Invalid`] naming the byte offset, the point,
/// channel or parameter and the [`crate::Rule`] for a file that breaks a validation rule.
pub fn parse_c3d(bytes: &[u8], path: &str) -> Result<C3d, IoError> {
    Parser { b: bytes, path }.parse()
}

struct Parser<'a> {
    b: &'a [u8],
    path: &'a str,
}

/// Where the data section is and how its words read.
struct Layout {
    /// Byte order / float format.
    d: Dec,
    /// True for float data (negative header scale).
    float: bool,
    /// Bytes per data word (4 for floats, 2 for integers).
    word_size: usize,
    /// |header scale|: metres per integer unit before `len_scale`, and the residual unit.
    pscale: f64,
    /// Metres per `POINT:UNITS` unit.
    len_scale: f64,
    /// Byte offset of the data section.
    dstart: usize,
    /// Number of frames.
    nframes: usize,
    /// Bytes of point data per frame.
    point_bytes: usize,
    /// Bytes per frame (points and analog).
    bpf: usize,
}

/// The parameters of a file, looked up by group and name (case-insensitive).
struct Params(Vec<C3dParameter>);

impl Params {
    fn find(&self, group: &str, name: &str) -> Option<&C3dParameter> {
        self.0
            .iter()
            .find(|p| p.group.eq_ignore_ascii_case(group) && p.name.eq_ignore_ascii_case(name))
    }

    /// The first number of a numeric parameter.
    fn first_f64(&self, group: &str, name: &str) -> Option<f64> {
        self.find(group, name)
            .and_then(|p| p.as_f64s())
            .and_then(|v| v.first().copied())
    }

    /// Up to `count` strings of `group:base`, continued in `base2`, `base3`, … (how C3D stores
    /// more than 255 labels), each with the offset of the parameter it comes from.
    fn strings(&self, group: &str, base: &str, count: usize) -> Vec<(String, usize)> {
        let mut out = Vec::new();
        let mut k = 1;
        while out.len() < count {
            let name = if k == 1 {
                base.to_string()
            } else {
                format!("{base}{k}")
            };
            match self.find(group, &name) {
                Some(p) => match p.as_strings() {
                    Some(s) => out.extend(s.iter().map(|s| (s.clone(), p.offset))),
                    None => break,
                },
                None => break,
            }
            k += 1;
        }
        out.truncate(count);
        out
    }
}

/// Bytes reader honouring the processor type.
#[derive(Clone, Copy)]
struct Dec {
    p: Processor,
}

impl Dec {
    fn i16(self, b: [u8; 2]) -> i16 {
        match self.p {
            Processor::Mips => i16::from_be_bytes(b),
            _ => i16::from_le_bytes(b),
        }
    }
    fn u16(self, b: [u8; 2]) -> u16 {
        self.i16(b) as u16
    }
    fn f32(self, b: [u8; 4]) -> f64 {
        match self.p {
            Processor::Intel => f32::from_le_bytes(b) as f64,
            Processor::Mips => f32::from_be_bytes(b) as f64,
            Processor::Dec => f32::from_le_bytes([b[2], b[3], b[0], b[1]]) as f64 / 4.0,
        }
    }
}

impl<'a> Parser<'a> {
    fn err(&self, offset: usize, msg: impl Into<String>) -> IoError {
        IoError::Binary {
            path: self.path.to_string(),
            offset,
            msg: msg.into(),
        }
    }

    fn slice(&self, at: usize, n: usize, what: &str) -> Result<&'a [u8], IoError> {
        at.checked_add(n)
            .and_then(|end| self.b.get(at..end))
            .ok_or_else(|| {
                self.err(
                    at.min(self.b.len()),
                    format!(
                        "file ends at byte {} while reading {what} ({n} bytes needed at byte {at})",
                        self.b.len()
                    ),
                )
            })
    }

    fn arr2(&self, at: usize, what: &str) -> Result<[u8; 2], IoError> {
        let s = self.slice(at, 2, what)?;
        Ok([s[0], s[1]])
    }

    fn arr4(&self, at: usize, what: &str) -> Result<[u8; 4], IoError> {
        let s = self.slice(at, 4, what)?;
        Ok([s[0], s[1], s[2], s[3]])
    }

    fn byte(&self, at: usize, what: &str) -> Result<u8, IoError> {
        Ok(self.slice(at, 1, what)?[0])
    }

    fn parse(&self) -> Result<C3d, IoError> {
        let mut warnings = Vec::new();
        self.slice(0, 512, "the 512-byte header block")?;
        let pblock = self.byte(0, "header")? as usize;
        if pblock == 0 {
            return Err(self.err(0, "parameter block number is 0, expected >= 1 (usually 2)"));
        }
        if self.b[1] != 0x50 {
            warnings.push(format!(
                "{}: header key byte is 0x{:02x}, expected 0x50",
                self.path, self.b[1]
            ));
        }
        let pstart = (pblock - 1) * 512;
        let ptype = self.byte(pstart + 3, "the processor byte of the parameter block")?;
        let processor = match ptype {
            84 => Processor::Intel,
            85 => Processor::Dec,
            86 => Processor::Mips,
            other => {
                return Err(self.err(
                    pstart + 3,
                    format!(
                        "processor byte is {other}, expected 84 (Intel), 85 (DEC) or 86 (MIPS)"
                    ),
                ));
            }
        };
        let d = Dec { p: processor };
        let w = |i: usize| -> Result<u16, IoError> { Ok(d.u16(self.arr2(2 * (i - 1), "header")?)) };
        let npoints = w(2)? as usize;
        let analog_total = w(3)? as usize;
        let first_frame = w(4)? as usize;
        let last_frame = w(5)? as usize;
        let scale = d.f32(self.arr4(12, "header scale")?);
        let data_block = w(9)? as usize;
        let spf_header = w(10)? as usize;
        let rate_header = d.f32(self.arr4(20, "header frame rate")?);
        if let Some((rule, what)) = bad_number(scale) {
            return Err(self.invalid(12, rule, None, format!("header scale factor: {what}")));
        }

        let params = Params(self.parse_parameters(pstart, d)?);
        let nframes = self.frame_count(&params, first_frame, last_frame)?;
        let rate = self.point_rate(&params, rate_header, npoints)?;
        let (units, unit_off) = match params.find("POINT", "UNITS") {
            Some(p) => (
                p.as_strings()
                    .and_then(|s| s.first().cloned())
                    .unwrap_or_default(),
                p.offset,
            ),
            None => (String::new(), 0),
        };
        let units = if units.trim().is_empty() {
            warnings.push(format!("{}: no POINT:UNITS; assuming mm", self.path));
            "mm".to_string()
        } else {
            units.trim().to_string()
        };
        let len_scale = unit_to_metres(&units).ok_or_else(|| {
            self.err(
                unit_off,
                format!("POINT:UNITS is '{units}', expected mm, cm or m"),
            )
        })?;

        // Analog layout.
        let analog_used = params
            .first_f64("ANALOG", "USED")
            .map(|v| v as i64 as i16 as u16 as usize);
        let (nch, spf) = if analog_total == 0 {
            (0, 0)
        } else {
            match (analog_used, spf_header) {
                (Some(n), s) if n > 0 && s > 0 && n * s == analog_total => (n, s),
                (Some(n), _) if n > 0 && analog_total.is_multiple_of(n) => (n, analog_total / n),
                (_, s) if s > 0 && analog_total.is_multiple_of(s) => (analog_total / s, s),
                _ => {
                    return Err(self.err(
                        4,
                        format!(
                            "analog samples per frame {analog_total} do not fit ANALOG:USED {analog_used:?} and {spf_header} samples per channel"
                        ),
                    ));
                }
            }
        };

        // Data section.
        let float = scale < 0.0;
        let word_size = if float { 4 } else { 2 };
        let data_block = if data_block == 0 {
            params
                .first_f64("POINT", "DATA_START")
                .map(|v| v as i64 as i16 as u16 as usize)
                .unwrap_or(0)
        } else {
            data_block
        };
        if data_block == 0 {
            return Err(self.err(16, "data start block is 0, expected >= 1"));
        }
        let layout = Layout {
            d,
            float,
            word_size,
            pscale: scale.abs(),
            len_scale,
            dstart: (data_block - 1) * 512,
            nframes,
            point_bytes: npoints * 4 * word_size,
            bpf: npoints * 4 * word_size + analog_total * word_size,
        };
        self.check_data_length(&layout)?;
        let points = self.read_points(&params, &layout, npoints, first_frame, &mut warnings)?;
        let points = C3dPoints {
            rate,
            units_original: units,
            ..points
        };
        let analog = self.read_analog(&params, &layout, nch, spf, rate, &mut warnings)?;
        let force_plates = self.force_plates(&params.0, &analog, len_scale, &mut warnings)?;
        Ok(C3d {
            processor,
            points,
            analog,
            force_plates,
            parameters: params.0,
            warnings,
        })
    }

    /// An [`IoError::Invalid`] at byte `offset`.
    fn invalid(&self, offset: usize, rule: Rule, label: Option<&str>, msg: String) -> IoError {
        IoError::invalid(self.path, Location::Byte(offset), rule, label, msg)
    }

    /// The number of frames: the header's first/last frame words, or the TRIAL fields when
    /// they give more (the header's 16-bit words cannot count past 65535). `POINT:FRAMES`, when
    /// present and the count fits its 16 bits, must agree.
    fn frame_count(
        &self,
        params: &Params,
        first_frame: usize,
        last_frame: usize,
    ) -> Result<usize, IoError> {
        let mut nframes = last_frame
            .checked_sub(first_frame.max(1))
            .map_or(0, |d| d + 1);
        if let (Some(s), Some(e)) = (
            params.find("TRIAL", "ACTUAL_START_FIELD"),
            params.find("TRIAL", "ACTUAL_END_FIELD"),
        ) && let (Some(s), Some(e)) = (s.as_f64s(), e.as_f64s())
            && s.len() >= 2
            && e.len() >= 2
        {
            let word = |v: f64| (v as i64 as i16 as u16) as usize;
            let start = word(s[0]) + (word(s[1]) << 16);
            let end = word(e[0]) + (word(e[1]) << 16);
            if end >= start && end - start + 1 > nframes {
                nframes = end - start + 1;
            }
        }
        if let Some(p) = params.find("POINT", "FRAMES")
            && let Some(&v) = p.as_f64s().as_deref().and_then(|v| v.first())
            && nframes <= 0xffff
        {
            // An integer parameter is a 16-bit word, unsigned past 32767.
            let frames = match p.value {
                C3dValue::Floats(_) => v,
                _ => (v as i64 as i16 as u16) as f64,
            };
            if frames != nframes as f64 {
                return Err(self.invalid(
                    p.offset,
                    Rule::Count,
                    Some("POINT:FRAMES"),
                    format!(
                        "POINT:FRAMES is {frames}, but the header's frames {first_frame}..{last_frame} make {nframes}"
                    ),
                ));
            }
        }
        Ok(nframes)
    }

    /// The point rate (Hz): the header's, or `POINT:RATE` when the header's is not positive.
    /// Positive when there are points, and at most the inverse of the smallest time step.
    fn point_rate(
        &self,
        params: &Params,
        rate_header: f64,
        npoints: usize,
    ) -> Result<f64, IoError> {
        let mut rate = rate_header;
        if !(rate.is_finite() && rate > 0.0) {
            rate = params.first_f64("POINT", "RATE").unwrap_or(f64::NAN);
        }
        if npoints > 0 && !(rate.is_finite() && rate > 0.0) {
            return Err(self.err(20, format!("point frame rate {rate} is not positive")));
        }
        if rate * MIN_TIME_STEP > 1.0 {
            return Err(self.invalid(
                20,
                Rule::TimeStep,
                Some("POINT:RATE"),
                format!(
                    "point frame rate {rate} Hz makes a time step below the smallest of {MIN_TIME_STEP:e} s"
                ),
            ));
        }
        Ok(rate)
    }

    /// The data section must hold the frames the header counts: not fewer (a cut file), and
    /// not a whole frame more beyond the padding of its last 512-byte block (a frame count
    /// that lost frames).
    fn check_data_length(&self, l: &Layout) -> Result<(), IoError> {
        let need = l
            .nframes
            .checked_mul(l.bpf)
            .ok_or_else(|| self.err(8, "frame count overflows"))?;
        let avail = self.b.len().saturating_sub(l.dstart);
        if avail < need {
            return Err(self.err(
                l.dstart.min(self.b.len()),
                format!(
                    "data section holds {avail} bytes, but {} frames of {} bytes need {need} (file truncated?)",
                    l.nframes, l.bpf
                ),
            ));
        }
        let padded = need.div_ceil(512) * 512;
        if l.bpf > 0 && avail >= padded + l.bpf {
            return Err(self.invalid(
                l.dstart + need,
                Rule::Count,
                None,
                format!(
                    "data section holds {avail} bytes, {} whole frames of {} bytes, but the header counts {} frames",
                    avail / l.bpf,
                    l.bpf,
                    l.nframes
                ),
            ));
        }
        Ok(())
    }

    /// Reads the 3D points: labels (unique), positions in metres and residuals. A point whose
    /// residual word is negative is invalid (NaN, residual −1); a valid one must be finite,
    /// within [`MAX_MAGNITUDE`] in the file's unit and within [`MAX_MARKER_DISTANCE`].
    fn read_points(
        &self,
        params: &Params,
        l: &Layout,
        npoints: usize,
        first_frame: usize,
        warnings: &mut Vec<String>,
    ) -> Result<C3dPoints, IoError> {
        let mut labels = params.strings("POINT", "LABELS", npoints);
        if labels.len() < npoints {
            warnings.push(format!(
                "{}: {} point labels for {npoints} points; the rest are named P<n>",
                self.path,
                labels.len()
            ));
            for i in labels.len()..npoints {
                labels.push((format!("P{}", i + 1), 0));
            }
        }
        if let Some((first, second)) = first_duplicate(labels.iter().map(|(s, _)| s.as_str())) {
            let (name, offset) = &labels[second];
            return Err(self.invalid(
                *offset,
                Rule::DuplicateLabel,
                Some(name),
                format!(
                    "point label '{name}' is given twice: points {} and {}",
                    first + 1,
                    second + 1
                ),
            ));
        }
        let labels: Vec<String> = labels.into_iter().map(|(s, _)| s).collect();
        let xyz_scale = if l.float {
            l.len_scale
        } else {
            l.pscale * l.len_scale
        };
        let mut positions = Vec::with_capacity(l.nframes * npoints);
        let mut residuals = Vec::with_capacity(l.nframes * npoints);
        for f in 0..l.nframes {
            let base = l.dstart + f * l.bpf;
            for (p, label) in labels.iter().enumerate() {
                let at = base + p * 4 * l.word_size;
                let v = self.words::<4>(l, at, "point data")?;
                // The residual word: a float file stores the 16-bit integer as a float.
                let word = if l.float {
                    v[3] as i64 as i16
                } else {
                    v[3] as i16
                };
                if word < 0 && v[3].is_finite() {
                    positions.push([f64::NAN; 3]);
                    residuals.push(-1.0);
                    continue;
                }
                let frame = first_frame.max(1) + f;
                if let Some((k, (rule, what))) = v
                    .iter()
                    .enumerate()
                    .find_map(|(k, &x)| Some((k, bad_number(x)?)))
                {
                    return Err(self.invalid(
                        at + k * l.word_size,
                        rule,
                        Some(label),
                        format!(
                            "point '{label}' at frame {frame}, {}: {what} in a point the residual word does not mark invalid",
                            ["x", "y", "z", "residual word"][k]
                        ),
                    ));
                }
                let q = [v[0] * xyz_scale, v[1] * xyz_scale, v[2] * xyz_scale];
                if let Some(dist) = beyond_lab(&q) {
                    return Err(self.invalid(
                        at,
                        Rule::Distance,
                        Some(label),
                        distance_message(label, frame, dist),
                    ));
                }
                positions.push(q);
                residuals.push((word & 0xff) as f64 * l.pscale * l.len_scale);
            }
        }
        Ok(C3dPoints {
            labels,
            nframes: l.nframes,
            first_frame,
            positions,
            residuals,
            ..C3dPoints::default()
        })
    }

    /// `N` data words at `at`: floats in a float file, 16-bit integers otherwise.
    fn words<const N: usize>(
        &self,
        l: &Layout,
        at: usize,
        what: &str,
    ) -> Result<[f64; N], IoError> {
        let mut v = [0.0f64; N];
        for (k, vk) in v.iter_mut().enumerate() {
            let o = at + k * l.word_size;
            *vk = if l.float {
                l.d.f32(self.arr4(o, what)?)
            } else {
                l.d.i16(self.arr2(o, what)?) as f64
            };
        }
        Ok(v)
    }

    /// Reads the analog channels, scaled `(raw − OFFSET) × SCALE × GEN_SCALE`; every value
    /// must be finite and within [`MAX_MAGNITUDE`].
    fn read_analog(
        &self,
        params: &Params,
        l: &Layout,
        nch: usize,
        spf: usize,
        rate: f64,
        warnings: &mut Vec<String>,
    ) -> Result<C3dAnalog, IoError> {
        let names = |base: &str| -> Vec<String> {
            params
                .strings("ANALOG", base, nch)
                .into_iter()
                .map(|(s, _)| s)
                .collect()
        };
        let mut labels = names("LABELS");
        for i in labels.len()..nch {
            labels.push(format!("A{}", i + 1));
        }
        let mut units = names("UNITS");
        units.resize(nch, String::new());
        let nums = |n: &str| {
            params
                .find("ANALOG", n)
                .and_then(|p| p.as_f64s())
                .unwrap_or_default()
        };
        let gen_scale = nums("GEN_SCALE").first().copied().unwrap_or(1.0);
        let ascale = nums("SCALE");
        let aoffset = nums("OFFSET");
        if nch > 0 && (ascale.len() < nch || aoffset.len() < nch) {
            warnings.push(format!(
                "{}: ANALOG:SCALE/OFFSET have {}/{} entries for {nch} channels; missing ones are 1/0",
                self.path,
                ascale.len(),
                aoffset.len()
            ));
        }
        let unsigned = params
            .find("ANALOG", "FORMAT")
            .and_then(|p| p.as_strings().and_then(|s| s.first().cloned()))
            .is_some_and(|s| s.trim().eq_ignore_ascii_case("UNSIGNED"));
        let arate = params
            .first_f64("ANALOG", "RATE")
            .filter(|r| r.is_finite() && *r > 0.0)
            .unwrap_or(rate * spf as f64);
        let nsamples = l.nframes * spf;
        let mut data = Vec::with_capacity(nsamples * nch);
        for f in 0..l.nframes {
            let base = l.dstart + f * l.bpf + l.point_bytes;
            for s in 0..spf {
                for (c, label) in labels.iter().enumerate() {
                    let o = base + (s * nch + c) * l.word_size;
                    let off = aoffset.get(c).copied().unwrap_or(0.0);
                    let raw = if l.float {
                        l.d.f32(self.arr4(o, "analog data")?)
                    } else if unsigned {
                        l.d.u16(self.arr2(o, "analog data")?) as f64
                    } else {
                        l.d.i16(self.arr2(o, "analog data")?) as f64
                    };
                    let off = if unsigned && !l.float {
                        off as i64 as i16 as u16 as f64
                    } else {
                        off
                    };
                    let sc = ascale.get(c).copied().unwrap_or(1.0);
                    let v = (raw - off) * sc * gen_scale;
                    if let Some((rule, what)) = bad_number(v) {
                        return Err(self.invalid(
                            o,
                            rule,
                            Some(label),
                            format!(
                                "analog channel '{label}' at sample {}: {what} (raw {raw}, OFFSET {off}, SCALE {sc}, GEN_SCALE {gen_scale})",
                                f * spf + s
                            ),
                        ));
                    }
                    data.push(v);
                }
            }
        }
        Ok(C3dAnalog {
            labels,
            units,
            rate: arate,
            samples_per_frame: spf,
            nsamples,
            data,
        })
    }

    fn parse_parameters(&self, pstart: usize, d: Dec) -> Result<Vec<C3dParameter>, IoError> {
        let mut groups: Vec<(u8, String)> = Vec::new();
        let mut raw: Vec<(i8, C3dParameter)> = Vec::new();
        let mut pos = pstart + 4;
        for _ in 0..100_000 {
            if pos >= self.b.len() {
                break;
            }
            let nlen = self.byte(pos, "parameter name length")? as i8;
            if nlen == 0 {
                break;
            }
            let nlen = nlen.unsigned_abs() as usize;
            let gid = self.byte(pos + 1, "parameter group id")? as i8;
            let name_bytes = self.slice(pos + 2, nlen, "parameter name")?;
            let name = String::from_utf8_lossy(name_bytes)
                .trim()
                .to_ascii_uppercase();
            let off_pos = pos + 2 + nlen;
            let next = d.i16(self.arr2(off_pos, "offset to the next parameter")?);
            if gid < 0 {
                groups.push((gid.unsigned_abs(), name));
            } else if gid > 0 {
                let dtype = self.byte(off_pos + 2, "parameter type")? as i8;
                let ndims = self.byte(off_pos + 3, "parameter dimension count")? as usize;
                let dims: Vec<usize> = self
                    .slice(off_pos + 4, ndims, "parameter dimensions")?
                    .iter()
                    .map(|v| *v as usize)
                    .collect();
                let elem = dtype.unsigned_abs() as usize;
                let count = dims
                    .iter()
                    .try_fold(1usize, |acc, d| acc.checked_mul(*d))
                    .and_then(|c| c.checked_mul(elem).map(|_| c))
                    .ok_or_else(|| {
                        self.err(
                            off_pos + 4,
                            format!("parameter '{name}': dimensions {dims:?} overflow"),
                        )
                    })?;
                if !matches!(dtype, -1 | 1 | 2 | 4) {
                    return Err(self.err(
                        off_pos + 2,
                        format!("parameter '{name}': type {dtype}, expected -1, 1, 2 or 4"),
                    ));
                }
                let data_at = off_pos + 4 + ndims;
                let data = self.slice(
                    data_at,
                    count * elem,
                    &format!("data of parameter '{name}'"),
                )?;
                let value = match dtype {
                    -1 => {
                        let s = |b: &[u8]| {
                            String::from_utf8_lossy(b)
                                .trim_end_matches(['\0', ' '])
                                .trim()
                                .to_string()
                        };
                        if dims.len() <= 1 {
                            C3dValue::Chars(vec![s(data)])
                        } else {
                            let w = dims[0].max(1);
                            C3dValue::Chars(data.chunks(w).map(s).collect())
                        }
                    }
                    1 => C3dValue::Bytes(data.to_vec()),
                    2 => {
                        C3dValue::Ints(data.chunks_exact(2).map(|c| d.i16([c[0], c[1]])).collect())
                    }
                    _ => C3dValue::Floats(
                        data.chunks_exact(4)
                            .map(|c| d.f32([c[0], c[1], c[2], c[3]]))
                            .collect(),
                    ),
                };
                raw.push((
                    gid,
                    C3dParameter {
                        group: String::new(),
                        name,
                        dims,
                        value,
                        offset: pos,
                    },
                ));
            }
            if next == 0 {
                break;
            }
            if next < 0 {
                return Err(self.err(
                    off_pos,
                    format!("negative offset {next} to the next parameter"),
                ));
            }
            pos = off_pos + next as usize;
        }
        Ok(raw
            .into_iter()
            .map(|(gid, mut p)| {
                p.group = groups
                    .iter()
                    .find(|(g, _)| *g == gid.unsigned_abs())
                    .map(|(_, n)| n.clone())
                    .unwrap_or_else(|| format!("GROUP{gid}"));
                p
            })
            .collect())
    }

    fn force_plates(
        &self,
        params: &[C3dParameter],
        analog: &C3dAnalog,
        len_scale: f64,
        warnings: &mut Vec<String>,
    ) -> Result<Vec<ForcePlate>, IoError> {
        let find = |n: &str| {
            params
                .iter()
                .find(|p| p.group == "FORCE_PLATFORM" && p.name == n)
        };
        let nums = |n: &str| find(n).and_then(|p| p.as_f64s()).unwrap_or_default();
        let used = nums("USED").first().copied().unwrap_or(0.0) as i64;
        if used <= 0 {
            return Ok(Vec::new());
        }
        let used = used as usize;
        let types = nums("TYPE");
        let corners = nums("CORNERS");
        let origins = nums("ORIGIN");
        let chan = find("CHANNEL");
        let chan_rows = chan
            .and_then(|p| p.dims.first().copied())
            .unwrap_or(6)
            .max(1);
        let chans = nums("CHANNEL");
        let cal = find("CAL_MATRIX");
        let cal_vals = nums("CAL_MATRIX");
        let off = find("USED").map(|p| p.offset).unwrap_or(0);
        let mut out = Vec::new();
        let nch = analog.labels.len();
        for i in 0..used {
            let plate_type = types.get(i).copied().unwrap_or(0.0) as i32;
            let mut c = [[0.0; 3]; 4];
            for (k, ck) in c.iter_mut().enumerate() {
                for (j, v) in ck.iter_mut().enumerate() {
                    *v = corners.get(i * 12 + k * 3 + j).copied().ok_or_else(|| {
                        self.err(
                            off,
                            format!("FORCE_PLATFORM:CORNERS has no entry for plate {}", i + 1),
                        )
                    })? * len_scale;
                }
            }
            let mut origin = [0.0; 3];
            for (j, v) in origin.iter_mut().enumerate() {
                *v = origins.get(i * 3 + j).copied().unwrap_or(0.0) * len_scale;
            }
            let n_needed = if plate_type == 3 { 8 } else { 6 };
            let channels: Vec<usize> = (0..n_needed)
                .map(|k| chans.get(i * chan_rows + k).copied().unwrap_or(0.0) as i64)
                .map(|v| if v > 0 { v as usize } else { 0 })
                .collect();
            let center = [0, 1, 2].map(|j| (c[0][j] + c[1][j] + c[2][j] + c[3][j]) / 4.0);
            let rotation = plate_rotation(&c);
            let cal_matrix =
                if plate_type == 4 {
                    let skip = cal
                        .map(|p| p.dims.iter().take(2).product::<usize>())
                        .unwrap_or(36);
                    let mut m = [[0.0; 6]; 6];
                    if cal_vals.is_empty() {
                        for (k, row) in m.iter_mut().enumerate() {
                            row[k] = 1.0;
                        }
                    } else {
                        for (r, row) in m.iter_mut().enumerate() {
                            for (col, v) in row.iter_mut().enumerate() {
                                *v = cal_vals.get(skip * i + col * 6 + r).copied().ok_or_else(
                                    || {
                                        self.err(
                                        off,
                                        format!(
                                            "FORCE_PLATFORM:CAL_MATRIX has no entry for plate {}",
                                            i + 1
                                        ),
                                    )
                                    },
                                )?;
                            }
                        }
                    }
                    Some(m)
                } else {
                    None
                };
            let mut plate = ForcePlate {
                plate_type,
                corners: c,
                origin,
                channels: channels.clone(),
                cal_matrix,
                stores_reaction: false,
                center,
                rotation,
                force: Vec::new(),
                moment: Vec::new(),
                cop: Vec::new(),
                free_moment: Vec::new(),
            };
            if !(1..=4).contains(&plate_type) {
                warnings.push(format!(
                    "{}: force plate {} has type {plate_type}; only types 1-4 are computed",
                    self.path,
                    i + 1
                ));
                out.push(plate);
                continue;
            }
            if let Some(bad) = channels.iter().find(|&&ch| ch == 0 || ch > nch) {
                return Err(self.err(
                    chan.map(|p| p.offset).unwrap_or(off),
                    format!(
                        "FORCE_PLATFORM:CHANNEL of plate {} names analog channel {bad}, expected 1..={nch}",
                        i + 1
                    ),
                ));
            }
            let unit_scale = |ch: usize| -> f64 {
                let u = analog
                    .units
                    .get(ch - 1)
                    .map(|s| s.trim().to_ascii_lowercase())
                    .unwrap_or_default();
                if u.ends_with("mm") {
                    1e-3
                } else if u.ends_with('m') {
                    1.0
                } else {
                    len_scale
                }
            };
            // Per-channel unit factors (forces stay in N).
            let mscale: Vec<f64> = channels.iter().map(|&ch| unit_scale(ch)).collect();
            let o = if origin[2] > 0.0 {
                [-origin[0], -origin[1], -origin[2]]
            } else {
                origin
            };
            let mut peak = 0.0f64;
            for s in 0..analog.nsamples {
                let row = &analog.data[s * nch..(s + 1) * nch];
                let ch = |k: usize| row[channels[k] - 1];
                let (f, m_c, cop_p, tz) = match plate_type {
                    1 => {
                        let f = [ch(0), ch(1), ch(2)];
                        let cop = [ch(3) * mscale[3], ch(4) * mscale[4], 0.0];
                        let tz = ch(5) * mscale[5];
                        // Moment about the surface centre: r_cop × F + (0, 0, Tz).
                        let mut m = cross(cop, f);
                        m[2] += tz;
                        (f, m, cop, tz)
                    }
                    _ => {
                        let (f, m) = if plate_type == 3 {
                            let v: Vec<f64> = (0..8).map(ch).collect();
                            let (a, b) = (origin[0].abs(), origin[1].abs());
                            let f = [v[0] + v[1], v[2] + v[3], v[4] + v[5] + v[6] + v[7]];
                            let m = [
                                b * (v[4] + v[5] - v[6] - v[7]),
                                a * (v[5] + v[6] - v[4] - v[7]),
                                b * (v[1] - v[0]) + a * (v[2] - v[3]),
                            ];
                            let m = add(m, cross(f, [0.0, 0.0, o[2]]));
                            (f, m)
                        } else {
                            let mut raw6 = [ch(0), ch(1), ch(2), ch(3), ch(4), ch(5)];
                            if let Some(cm) = &plate.cal_matrix {
                                let r = raw6;
                                for (k, v) in raw6.iter_mut().enumerate() {
                                    *v = (0..6).map(|j| cm[k][j] * r[j]).sum();
                                }
                                // Calibrated moments are in N x POINT:UNITS.
                                for v in raw6.iter_mut().skip(3) {
                                    *v *= len_scale;
                                }
                            } else {
                                for (k, v) in raw6.iter_mut().enumerate().skip(3) {
                                    *v *= mscale[k];
                                }
                            }
                            let f = [raw6[0], raw6[1], raw6[2]];
                            let m = [raw6[3], raw6[4], raw6[5]];
                            (f, add(m, cross(f, o)))
                        };
                        let cop = [-m[1] / f[2], m[0] / f[2], 0.0];
                        let tz = m[2] + f[0] * cop[1] - f[1] * cop[0];
                        (f, m, cop, tz)
                    }
                };
                if f[2].is_finite() && f[2].abs() > peak.abs() {
                    peak = f[2];
                }
                plate.force.push(rot(&rotation, f));
                plate.moment.push(rot(&rotation, m_c));
                plate.cop.push(add(rot(&rotation, cop_p), center));
                plate.free_moment.push(rot(&rotation, [0.0, 0.0, tz]));
            }
            plate.stores_reaction = peak < 0.0;
            out.push(plate);
        }
        Ok(out)
    }
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn normalize(a: [f64; 3]) -> [f64; 3] {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    [a[0] / n, a[1] / n, a[2] / n]
}

fn rot(r: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2])
}

/// Plate axes from the corners: x = c1 − c2, y' = c1 − c4, z = x × y', y = z × x.
fn plate_rotation(c: &[[f64; 3]; 4]) -> [[f64; 3]; 3] {
    let x = sub(c[0], c[1]);
    let y0 = sub(c[0], c[3]);
    let z = cross(x, y0);
    let y = cross(z, x);
    let (x, y, z) = (normalize(x), normalize(y), normalize(z));
    [[x[0], y[0], z[0]], [x[1], y[1], z[1]], [x[2], y[2], z[2]]]
}
