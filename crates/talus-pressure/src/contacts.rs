//! Foot contacts: connected regions of loaded sensors in the space-time volume.
//!
//! A sensor is *loaded* in a frame when its value exceeds [`ContactSettings::threshold`] (in
//! the recording's unit; default 0, i.e. any reading: the RSscan samples are zero wherever
//! nothing stands). Two loaded sensors belong to one contact when they are at most
//! [`ContactSettings::link`] sensors apart in rows and in columns (Chebyshev distance;
//! default 3, so that gaps of up to two unloaded sensors, as between the toes and the
//! metatarsal heads, stay inside one foot) in the same frame or in consecutive frames. A
//! region whose peak image (each
//! sensor's largest value over the contact) has fewer than [`ContactSettings::min_sensors`]
//! loaded sensors is noise and dropped (counted in [`Contacts::dropped`]).
//!
//! Per contact: its first and last frame (0-based, inclusive); `partial` when it touches the
//! plate's border (a sensor in the first or last row or column) or the recording's first or
//! last frame: such a contact may be cut off and is never split without being asked for;
//! per frame its total force (N) and centre of pressure (m, plate frame); the foot axis and
//! the side, from the peak image (see [`FootAxis`]).

use serde::Serialize;

use crate::Recording;

/// Settings of [`find_contacts`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ContactSettings {
    /// A sensor is loaded when its value is above this (recording's unit).
    pub threshold: f64,
    /// Fewest loaded sensors in a contact's peak image.
    pub min_sensors: usize,
    /// Largest row and column distance (sensors) between two loaded sensors of one contact.
    pub link: usize,
}

impl Default for ContactSettings {
    fn default() -> Self {
        ContactSettings {
            threshold: 0.0,
            min_sensors: 8,
            link: 3,
        }
    }
}

/// Left or right foot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// Left foot.
    Left,
    /// Right foot.
    Right,
}

impl Side {
    /// `left` / `right`.
    pub fn name(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }

    /// OpenSim's body suffix, `l` / `r`.
    pub fn suffix(self) -> &'static str {
        match self {
            Side::Left => "l",
            Side::Right => "r",
        }
    }

    /// Parses `left`/`l`/`right`/`r`.
    pub fn parse(s: &str) -> Option<Side> {
        match s.to_ascii_lowercase().as_str() {
            "left" | "l" => Some(Side::Left),
            "right" | "r" => Some(Side::Right),
            _ => None,
        }
    }
}

/// The foot axis of a contact, from its peak image `P` (plate frame, m).
///
/// 1. Principal axis `e` of the loaded sensors weighted by `P`, signed along the walking
///    direction (the centre of pressure's travel from the first to the last frame: heel to
///    toe).
/// 2. Along `e`, the footprint spans `[s0, s0 + L]`; the heel centre is the `P`-weighted
///    centroid of the sensors in its rear quarter (`s < s0 + L/4`), the forefoot point that
///    of the sensors beyond `s0 + 0.6 L` (forefoot and toes).
/// 3. The axis `u` is the unit vector from the heel centre to the forefoot point; `v = z × u`
///    points to the walker's left.
/// 4. Side (see also [`WEAK_SIDE_OFFSET`]): the lateral longitudinal arch touches the floor, the medial one does not, so the
///    midfoot's load lies lateral of the axis. `lateral_offset` is the `P`-weighted mean of
///    `(p - heel) · v` over the midfoot band (0.3 L to 0.5 L from the footprint's rear end; the
///    whole footprint if that band is empty): negative (load to the right of the axis) means
///    a right foot, positive a left one. This assumes `z = x × y` is up (NOTATION.md): a
///    plate whose rows or columns run the other way mirrors every footprint, so sides can be
///    overridden.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FootAxis {
    /// Heel centre, m.
    pub heel: [f64; 2],
    /// Forefoot point, m.
    pub forefoot: [f64; 2],
    /// Unit vector heel -> forefoot.
    pub direction: [f64; 2],
    /// Footprint length along the principal axis, m.
    pub length: f64,
    /// Midfoot band's mean offset along `v` (m); its sign gives the side.
    pub lateral_offset: f64,
}

/// One foot contact.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Contact {
    /// First frame (0-based).
    pub first_frame: usize,
    /// Last frame (0-based, inclusive).
    pub last_frame: usize,
    /// Touches the plate border or the recording's first or last frame.
    pub partial: bool,
    /// Touches a border row or column.
    pub touches_border: bool,
    /// Side, from the footprint (or as overridden).
    pub side: Side,
    /// How the side was decided: `footprint`, `placement` or `given`.
    pub side_from: &'static str,
    /// Rows `[r0, r1]` and columns `[c0, c1]` (inclusive) the contact covers.
    pub bbox: [usize; 4],
    /// The foot axis.
    pub axis: FootAxis,
    /// Total force per frame from `first_frame` to `last_frame`, N.
    pub force: Vec<f64>,
    /// Centre of pressure per frame, m (NaN where the force is 0).
    pub cop: Vec<[f64; 2]>,
    /// Peak image over `bbox` (row-major, `bbox` rows x columns; recording's unit).
    pub peak: Vec<f64>,
    /// Loaded sensors in the peak image.
    pub sensors: usize,
    /// The contact's loaded cells: (frame, sensor index `r * cols + c`), by frame.
    #[serde(skip)]
    pub cells: Vec<(u32, u32)>,
}

impl Contact {
    /// Rows and columns of the peak image.
    pub fn peak_shape(&self) -> (usize, usize) {
        (
            self.bbox[1] - self.bbox[0] + 1,
            self.bbox[3] - self.bbox[2] + 1,
        )
    }

    /// Peak value at recording sensor `(r, c)` (0 outside the box).
    pub fn peak_at(&self, r: usize, c: usize) -> f64 {
        let [r0, r1, c0, c1] = self.bbox;
        if r < r0 || r > r1 || c < c0 || c > c1 {
            return 0.0;
        }
        self.peak[(r - r0) * (c1 - c0 + 1) + (c - c0)]
    }

    /// Peak force over the frames, N.
    pub fn peak_force(&self) -> f64 {
        self.force.iter().copied().fold(0.0, f64::max)
    }
}

/// The contacts of a recording.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Contacts {
    /// The contacts, by first frame (then first row).
    pub contacts: Vec<Contact>,
    /// Regions dropped as noise (fewer than `min_sensors`).
    pub dropped: usize,
    /// The settings used.
    pub settings: ContactSettings,
}

struct Dsu(Vec<u32>);

impl Dsu {
    fn find(&mut self, mut a: u32) -> u32 {
        while self.0[a as usize] != a {
            let p = self.0[a as usize];
            self.0[a as usize] = self.0[p as usize];
            a = p;
        }
        a
    }
    /// Joins `b`'s set to the set whose root is `root`; returns the joined set's root (the
    /// smaller of the two).
    fn union_root(&mut self, root: u32, b: u32) -> u32 {
        let rb = self.find(b);
        if rb == root {
            return root;
        }
        let (lo, hi) = if root < rb { (root, rb) } else { (rb, root) };
        self.0[hi as usize] = lo;
        lo
    }
}

const NONE: u32 = u32::MAX;

/// Finds the foot contacts of `rec` (module doc).
pub fn find_contacts(rec: &Recording, s: &ContactSettings) -> Contacts {
    let (rows, cols, n) = (rec.rows, rec.cols, rec.nsensors());
    let mut prev = vec![NONE; n];
    let mut cur = vec![NONE; n];
    let mut cells: Vec<(u32, u32)> = Vec::new();
    let mut dsu = Dsu(Vec::new());
    for f in 0..rec.nframes() {
        let frame = rec.frame(f);
        cur.fill(NONE);
        for r in 0..rows {
            for c in 0..cols {
                let k = r * cols + c;
                if frame[k] <= s.threshold {
                    continue;
                }
                let id = cells.len() as u32;
                cells.push((f as u32, k as u32));
                dsu.0.push(id);
                cur[k] = id;
                let l = s.link;
                let (ra, rb) = (r.saturating_sub(l), (r + l).min(rows - 1));
                let (ca, cb) = (c.saturating_sub(l), (c + l).min(cols - 1));
                // The new cell's set root, kept while joining its neighbours' sets.
                let mut root = id;
                for rr in ra..=rb {
                    let row = rr * cols;
                    for (kk, &p) in prev[row + ca..=row + cb].iter().enumerate() {
                        if p != NONE {
                            root = dsu.union_root(root, p);
                        }
                        // Cells of this frame already visited: the rows above, the left ones.
                        let q = cur[row + ca + kk];
                        if q != NONE && (rr < r || (rr == r && ca + kk < c)) {
                            root = dsu.union_root(root, q);
                        }
                    }
                }
            }
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    // Group the cells by root, keeping frame order (roots are cell ids: a table by id).
    let mut group_of_root = vec![u32::MAX; cells.len()];
    let mut groups: Vec<Vec<(u32, u32)>> = Vec::new();
    for (i, cell) in cells.iter().enumerate() {
        let root = dsu.find(i as u32) as usize;
        if group_of_root[root] == u32::MAX {
            group_of_root[root] = groups.len() as u32;
            groups.push(Vec::new());
        }
        groups[group_of_root[root] as usize].push(*cell);
    }
    let mut contacts = Vec::new();
    let mut dropped = 0;
    for g in groups {
        match build_contact(rec, g, s) {
            Some(c) => contacts.push(c),
            None => dropped += 1,
        }
    }
    contacts.sort_by_key(|c| (c.first_frame, c.bbox[0], c.bbox[2]));
    sides_by_placement(&mut contacts);
    Contacts {
        contacts,
        dropped,
        settings: *s,
    }
}

fn build_contact(rec: &Recording, cells: Vec<(u32, u32)>, s: &ContactSettings) -> Option<Contact> {
    let cols = rec.cols;
    let (mut r0, mut r1, mut c0, mut c1) = (usize::MAX, 0, usize::MAX, 0);
    for &(_, k) in &cells {
        let (r, c) = (k as usize / cols, k as usize % cols);
        (r0, r1, c0, c1) = (r0.min(r), r1.max(r), c0.min(c), c1.max(c));
    }
    let (w, h) = (c1 - c0 + 1, r1 - r0 + 1);
    let mut peak = vec![0.0f64; w * h];
    for &(f, k) in &cells {
        let (r, c) = (k as usize / cols, k as usize % cols);
        let v = rec.frame(f as usize)[k as usize];
        let p = &mut peak[(r - r0) * w + (c - c0)];
        *p = p.max(v);
    }
    let sensors = peak.iter().filter(|v| **v > s.threshold).count();
    if sensors < s.min_sensors {
        return None;
    }
    let first = cells.first()?.0 as usize;
    let last = cells.last()?.0 as usize;
    let factor = rec.force_factor();
    let nf = last - first + 1;
    let mut force = vec![0.0; nf];
    let mut moment = vec![[0.0; 2]; nf];
    for &(f, k) in &cells {
        let (r, c) = (k as usize / cols, k as usize % cols);
        let v = rec.frame(f as usize)[k as usize] * factor;
        let p = rec.sensor_centre(r, c);
        let i = f as usize - first;
        force[i] += v;
        moment[i][0] += v * p[0];
        moment[i][1] += v * p[1];
    }
    let cop: Vec<[f64; 2]> = force
        .iter()
        .zip(&moment)
        .map(|(f, m)| {
            if *f > 0.0 {
                [m[0] / f, m[1] / f]
            } else {
                [f64::NAN; 2]
            }
        })
        .collect();
    let touches_border = r0 == 0 || c0 == 0 || r1 + 1 == rec.rows || c1 + 1 == rec.cols;
    let partial = touches_border || first == 0 || last + 1 == rec.nframes();
    let mut contact = Contact {
        first_frame: first,
        last_frame: last,
        partial,
        touches_border,
        side: Side::Right,
        side_from: "footprint",
        bbox: [r0, r1, c0, c1],
        axis: FootAxis {
            heel: [0.0; 2],
            forefoot: [0.0; 2],
            direction: [1.0, 0.0],
            length: 0.0,
            lateral_offset: 0.0,
        },
        force,
        cop,
        peak,
        sensors,
        cells,
    };
    contact.axis = foot_axis(rec, &contact, s.threshold);
    contact.side = if contact.axis.lateral_offset > 0.0 {
        Side::Left
    } else {
        Side::Right
    };
    Some(contact)
}

/// Below this midfoot offset (m) the footprint does not tell the side.
pub const WEAK_SIDE_OFFSET: f64 = 0.005;

/// A contact whose footprint's lateral offset is below [`WEAK_SIDE_OFFSET`] (a short or
/// partial print) takes its side from its placement: the side whose clear contacts' heel
/// centres lie nearer across the mean walking direction (left feet are on the walker's left).
/// Without clear contacts of both sides the footprint's guess stays.
fn sides_by_placement(contacts: &mut [Contact]) {
    let clear = |c: &Contact| c.axis.lateral_offset.abs() >= WEAK_SIDE_OFFSET;
    let mut d = [0.0; 2];
    for c in contacts.iter().filter(|c| clear(c)) {
        d[0] += c.axis.direction[0];
        d[1] += c.axis.direction[1];
    }
    let v = [-d[1], d[0]];
    let across = |c: &Contact| dot(c.axis.heel, v);
    let mean = |side: Side| {
        let xs: Vec<f64> = contacts
            .iter()
            .filter(|c| clear(c) && c.side == side)
            .map(across)
            .collect();
        (!xs.is_empty()).then(|| xs.iter().sum::<f64>() / xs.len() as f64)
    };
    let (Some(left), Some(right)) = (mean(Side::Left), mean(Side::Right)) else {
        return;
    };
    for c in contacts.iter_mut().filter(|c| !clear(c)) {
        let l = across(c);
        c.side = if (l - left).abs() < (l - right).abs() {
            Side::Left
        } else {
            Side::Right
        };
        c.side_from = "placement";
    }
}

/// The loaded sensors of a contact's peak image: (centre in m, peak value).
pub fn peak_points(rec: &Recording, c: &Contact, threshold: f64) -> Vec<([f64; 2], f64)> {
    let [r0, r1, c0, c1] = c.bbox;
    let mut out = Vec::new();
    for r in r0..=r1 {
        for cc in c0..=c1 {
            let v = c.peak_at(r, cc);
            if v > threshold {
                out.push((rec.sensor_centre(r, cc), v));
            }
        }
    }
    out
}

/// The weighted centroid of the points that `keep` selects (None when their weight is 0).
pub(crate) fn centroid(
    pts: &[([f64; 2], f64)],
    keep: impl Fn(&[f64; 2]) -> bool,
) -> Option<[f64; 2]> {
    let (mut w, mut x, mut y) = (0.0, 0.0, 0.0);
    for (p, v) in pts.iter().filter(|(p, _)| keep(p)) {
        w += v;
        x += v * p[0];
        y += v * p[1];
    }
    (w > 0.0).then(|| [x / w, y / w])
}

pub(crate) fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

pub(crate) fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

fn foot_axis(rec: &Recording, c: &Contact, threshold: f64) -> FootAxis {
    let pts = peak_points(rec, c, threshold);
    let m = centroid(&pts, |_| true).unwrap_or([0.0; 2]);
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for (p, v) in &pts {
        let d = sub(*p, m);
        sxx += v * d[0] * d[0];
        syy += v * d[1] * d[1];
        sxy += v * d[0] * d[1];
    }
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let mut e = [angle.cos(), angle.sin()];
    // Walking direction: where the centre of pressure goes from the first loaded frame to the
    // last.
    let valid: Vec<&[f64; 2]> = c.cop.iter().filter(|p| p[0].is_finite()).collect();
    if let (Some(a), Some(b)) = (valid.first(), valid.last())
        && dot(sub(**b, **a), e) < 0.0
    {
        e = [-e[0], -e[1]];
    }
    let s: Vec<f64> = pts.iter().map(|(p, _)| dot(sub(*p, m), e)).collect();
    let s0 = s.iter().copied().fold(f64::INFINITY, f64::min);
    let s1 = s.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let len = (s1 - s0).max(0.0);
    let along = |p: &[f64; 2]| dot(sub(*p, m), e) - s0;
    let heel = centroid(&pts, |p| along(p) < 0.25 * len).unwrap_or(m);
    let forefoot = centroid(&pts, |p| along(p) > 0.6 * len).unwrap_or(m);
    let d = sub(forefoot, heel);
    let n = dot(d, d).sqrt();
    let u = if n > 0.0 { [d[0] / n, d[1] / n] } else { e };
    let v = [-u[1], u[0]];
    let band = |p: &[f64; 2]| (0.3 * len..0.5 * len).contains(&along(p));
    let offset =
        |keep: &dyn Fn(&[f64; 2]) -> bool| centroid(&pts, keep).map(|q| dot(sub(q, heel), v));
    let lateral_offset = offset(&band).or_else(|| offset(&|_| true)).unwrap_or(0.0);
    FootAxis {
        heel,
        forefoot,
        direction: u,
        length: len,
        lateral_offset,
    }
}
