//! Assembling the foot from the definition tables.

use std::f64::consts::FRAC_PI_2;

use talus_model::{
    AxisSpec, CoordinateSpec, Function, JointSpec, JointType, LigamentLaw, Mat3, Model,
    ModelBuilder, MotionType, PathPointSpec, PathSpec, Transform, Vec3,
};

use crate::data::Definition;
use crate::reroute::{self, Heads, RerouteRule, Rerouted, Rule};
use crate::{DEFAULT_BODY_MASS, Dof, FootError, FootOptions, LawChoice, SHANK_MASS_FRACTION, Side};

/// The five foot segments, proximal to distal (definition-file names).
pub(crate) const FOOT_SEGMENTS: [&str; 5] = ["talus", "calcn", "midfoot", "forefoot", "toes"];

/// Mirror of a point for `side`: `z -> -z` on the left.
pub(crate) fn mirror_point(side: Side, p: Vec3) -> Vec3 {
    match side {
        Side::Right => p,
        Side::Left => Vec3::new(p.x, p.y, -p.z),
    }
}

/// Mirror of a rotation axis (a pseudo-vector) for `side`: `[-ax, -ay, az]` on the left, so the
/// same angle gives the mirror-image motion.
pub(crate) fn mirror_axis(side: Side, a: Vec3) -> Vec3 {
    match side {
        Side::Right => a,
        Side::Left => Vec3::new(-a.x, -a.y, a.z),
    }
}

/// Where a foot is mounted: the shank body and the ankle joint frame F in it.
#[derive(Debug, Clone)]
pub(crate) struct Mount {
    /// The shank body's name.
    pub tibia: String,
    /// Ankle frame F in the shank body (`tibia_from_f`).
    pub ankle_in_tibia: Transform,
    /// A graft's host joints, which replace the KUL ankle and subtalar axes (8 DOF; README
    /// "Grafting"); `None` keeps the KUL ones.
    pub host_joints: Option<HostJoints>,
    /// Factor on every KUL length of the foot (1 standalone; README "Scaling to the host"):
    /// joint centres, segment centres of mass, points and markers on the foot, ligament
    /// points on the tibia about the ankle centre, wrap cylinders, resting lengths; inertias
    /// by its square.
    pub scale: f64,
}

/// The host's talocrural and subtalar axes in the new foot's frames at the default pose.
#[derive(Debug, Clone, Copy)]
pub(crate) struct HostJoints {
    /// The host's ankle axis in F (unit); its centre is F's origin.
    pub ankle_axis: Vec3,
    /// A point of the host's subtalar axis in the new talus frame.
    pub subtalar_centre: Vec3,
    /// The host's subtalar axis (unit) in the new talus frame.
    pub subtalar_axis: Vec3,
}

/// The law for a ligament with thesis parameters `(F_nom N, eps_nom, a0, a1)` under `opts`:
/// [`LigamentLaw::Polynomial`] with the chosen yield region, or [`LigamentLaw::Blankevoort`]
/// with stiffness `a1 F_nom / eps_nom` (N per unit strain).
pub fn ligament_law(
    nominal_force: f64,
    nominal_strain: f64,
    a0: f64,
    a1: f64,
    opts: &FootOptions,
) -> LigamentLaw {
    match opts.law {
        LawChoice::Polynomial => LigamentLaw::Polynomial {
            nominal_force,
            nominal_strain,
            a0,
            a1,
            beyond: opts.yield_region,
        },
        LawChoice::Blankevoort { transition_strain } => LigamentLaw::Blankevoort {
            linear_stiffness: a1 * nominal_force / nominal_strain,
            transition_strain,
        },
    }
}

/// Checks options shared by the standalone model and the graft.
pub(crate) fn check_options(opts: &FootOptions, body_mass: f64) -> Result<(), FootError> {
    if !(body_mass.is_finite() && body_mass > 0.0) {
        return Err(FootError::InvalidOption(format!(
            "body mass must be > 0 kg, got {body_mass}"
        )));
    }
    if !(opts.foot_mass_fraction > 0.0 && opts.foot_mass_fraction < 0.1) {
        return Err(FootError::InvalidOption(format!(
            "foot mass fraction must be in (0, 0.1), got {}",
            opts.foot_mass_fraction
        )));
    }
    if let LawChoice::Blankevoort { transition_strain } = opts.law
        && !(transition_strain.is_finite() && transition_strain > 0.0)
    {
        return Err(FootError::InvalidOption(format!(
            "Blankevoort transition strain must be > 0, got {transition_strain}"
        )));
    }
    Ok(())
}

/// A CustomJoint with the given driven rotation axes (in order) and constant filler axes.
pub(crate) fn rotation_joint(
    name: String,
    parent: String,
    parent_from_f: Transform,
    child: String,
    coords: Vec<(CoordinateSpec, Vec3)>,
) -> JointSpec {
    let mut axes: Vec<AxisSpec> = coords
        .iter()
        .enumerate()
        .map(|(k, (_, a))| AxisSpec::driven(*a, k))
        .collect();
    // Fill the remaining rotation slots with the basis vectors least aligned with the driven axes.
    let mut cands = [Vec3::x(), Vec3::y(), Vec3::z()];
    cands.sort_by(|a, b| {
        let worst = |e: &Vec3| {
            coords
                .iter()
                .map(|(_, c)| e.dot(c).abs() / c.norm())
                .fold(0.0f64, f64::max)
        };
        worst(a).total_cmp(&worst(b))
    });
    for e in cands {
        if axes.len() == 3 {
            break;
        }
        if axes
            .iter()
            .all(|ax| ax.axis.cross(&e).norm() > 1e-3 * ax.axis.norm())
        {
            axes.push(AxisSpec::zero(e));
        }
    }
    axes.extend([
        AxisSpec::zero(Vec3::x()),
        AxisSpec::zero(Vec3::y()),
        AxisSpec::zero(Vec3::z()),
    ]);
    let axes: [AxisSpec; 6] = std::array::from_fn(|i| axes[i].clone());
    JointSpec {
        name,
        joint_type: JointType::Custom,
        parent,
        child,
        parent_from_f,
        child_from_m: Transform::identity(),
        coordinates: coords.into_iter().map(|(c, _)| c).collect(),
        axes,
    }
}

fn rot_coord(name: String, range_deg: [f64; 2]) -> CoordinateSpec {
    let mut c = CoordinateSpec::new(name, MotionType::Rotational);
    c.range = [range_deg[0].to_radians(), range_deg[1].to_radians()];
    c.clamped = true;
    c
}

/// The right-side name of a definition coordinate mapped to `side` (`..._r` -> `..._l`).
pub(crate) fn side_name(name: &str, side: Side) -> String {
    match name.strip_suffix("_r") {
        Some(base) => format!("{base}_{}", side.suffix()),
        None => format!("{name}_{}", side.suffix()),
    }
}

/// Adds one foot (bodies, joints, ligaments, path actuators, markers) to `mb`.
///
/// `foot_mass` (kg) is split over the five segments in proportion to the KUL masses.
/// Returns the names of the markers added.
pub(crate) fn add_foot(
    mb: &mut ModelBuilder,
    def: &Definition,
    opts: &FootOptions,
    side: Side,
    mount: &Mount,
    foot_mass: f64,
    skip_marker: &dyn Fn(&str) -> bool,
) -> Result<Vec<String>, FootError> {
    let bodies = FootBodies { side, mount };
    add_segments(mb, def, &bodies, foot_mass)?;
    let dof = dof_label(opts.dof);
    let kul_ankle = add_joints(mb, def, &bodies, dof)?;
    let placement = Placement { bodies, kul_ankle };
    add_ligaments(mb, def, opts, &placement)?;
    add_intrinsic_muscles(mb, def, &placement)?;
    add_markers(mb, def, dof, &placement, skip_marker)
}

/// The definition files' name of a DOF variant (`dof` column of `joints.csv`, `markers.csv`).
fn dof_label(dof: Dof) -> &'static str {
    match dof {
        Dof::Eight => "8",
        Dof::Fifteen => "15",
    }
}

/// The bodies of one mounted foot: a definition segment's body name on this side.
struct FootBodies<'m> {
    side: Side,
    mount: &'m Mount,
}

impl FootBodies<'_> {
    /// `tibia` is the mount's shank body; every other segment `<seg>_<side>`.
    fn body(&self, seg: &str) -> String {
        if seg == "tibia" {
            self.mount.tibia.clone()
        } else {
            format!("{seg}_{}", self.side.suffix())
        }
    }
}

/// Where the definition's points go on one mounted foot.
struct Placement<'m> {
    bodies: FootBodies<'m>,
    /// KUL ankle centre in the KUL tibia frame: tibia points are expressed relative to it.
    kul_ankle: Vec3,
}

impl Placement<'_> {
    /// A definition point on `seg` in its body: mirrored for the side, and on the tibia moved
    /// from the KUL ankle centre to the mount's ankle frame.
    fn place(&self, seg: &str, p: Vec3) -> Vec3 {
        self.place_scaled(seg, p, self.bodies.mount.scale)
    }

    /// As [`Placement::place`], scaling by `k` (about the ankle centre on the tibia).
    fn place_scaled(&self, seg: &str, p: Vec3, k: f64) -> Vec3 {
        let side = self.bodies.side;
        if seg == "tibia" {
            self.bodies
                .mount
                .ankle_in_tibia
                .apply(&((mirror_point(side, p) - mirror_point(side, self.kul_ankle)) * k))
        } else {
            mirror_point(side, p) * k
        }
    }

    /// A path of fixed points `<name>-P1`, `<name>-P2`, ... through the definition's points.
    fn path(&self, name: &str, pts: Vec<(String, Vec3)>) -> PathSpec {
        PathSpec {
            points: pts
                .into_iter()
                .enumerate()
                .map(|(k, (seg, p))| PathPointSpec::Fixed {
                    name: format!("{name}-P{}", k + 1),
                    body: self.bodies.body(&seg),
                    location: self.place(&seg, p),
                })
                .collect(),
            wraps: vec![],
        }
    }
}

/// The five segments' bodies: `foot_mass` split in proportion to the KUL masses, inertia per
/// kg from the table, centre of mass mirrored for the side.
fn add_segments(
    mb: &mut ModelBuilder,
    def: &Definition,
    bodies: &FootBodies,
    foot_mass: f64,
) -> Result<(), FootError> {
    let mut kul_total = 0.0;
    for r in def.segments.iter() {
        if FOOT_SEGMENTS.contains(&r.str("segment")?) {
            kul_total += r.num("kul_mass_kg")?;
        }
    }
    for seg in FOOT_SEGMENTS {
        let r = def
            .segments
            .iter()
            .find(|r| r.str("segment").is_ok_and(|n| n == seg))
            .ok_or_else(|| FootError::Data {
                file: "segments.csv".into(),
                line: 0,
                field: "segment".into(),
                message: format!("no row for segment '{seg}'"),
            })?;
        let m = foot_mass * r.num("kul_mass_kg")? / kul_total;
        let ik = Vec3::new(
            r.num("ixx_per_kg")?,
            r.num("iyy_per_kg")?,
            r.num("izz_per_kg")?,
        );
        let k = bodies.mount.scale;
        mb.add_body(
            bodies.body(seg),
            m,
            mirror_point(bodies.side, r.vec3("com")?) * k,
            Mat3::from_diagonal(&(ik * (m * k * k))),
        );
    }
    Ok(())
}

/// The five joints of the `dof` variant, proximal to distal, each a [`rotation_joint`] with the
/// rows' mirrored axes; the ankle hangs from the mount's frame F, the others from their KUL
/// locations. Returns the KUL ankle centre.
fn add_joints(
    mb: &mut ModelBuilder,
    def: &Definition,
    bodies: &FootBodies,
    dof: &str,
) -> Result<Vec3, FootError> {
    let side = bodies.side;
    let mut kul_ankle: Option<Vec3> = None;
    for joint in [
        "ankle",
        "subtalar",
        "chopart",
        "tarsometatarsal",
        "metatarsophalangeal",
    ] {
        let rows: Vec<_> = def
            .joints
            .iter()
            .filter(|r| {
                r.str("dof").is_ok_and(|d| d == dof) && r.str("joint").is_ok_and(|j| j == joint)
            })
            .collect();
        let first = rows.first().ok_or_else(|| FootError::Data {
            file: "joints.csv".into(),
            line: 0,
            field: "joint".into(),
            message: format!("no {dof}-DOF row for joint '{joint}'"),
        })?;
        let loc = first.vec3("loc")?;
        let mut parent_from_f = if joint == "ankle" {
            kul_ankle = Some(loc);
            bodies.mount.ankle_in_tibia
        } else {
            Transform::new(
                Mat3::identity(),
                mirror_point(side, loc) * bodies.mount.scale,
            )
        };
        // The host's axis replaces a one-coordinate ankle or subtalar joint's; the subtalar
        // joint turns about the host's centre, the calcaneus frame staying where it was.
        let host = bodies.mount.host_joints.filter(|_| rows.len() == 1);
        let mut child_from_m = Transform::identity();
        let host_axis = match (joint, host) {
            ("ankle", Some(h)) => Some(h.ankle_axis),
            ("subtalar", Some(h)) => {
                child_from_m =
                    Transform::new(Mat3::identity(), h.subtalar_centre - parent_from_f.p);
                parent_from_f = Transform::new(Mat3::identity(), h.subtalar_centre);
                Some(h.subtalar_axis)
            }
            _ => None,
        };
        let mut coords = Vec::new();
        for r in &rows {
            let axis = host_axis.unwrap_or(mirror_axis(side, r.vec3("axis")?));
            coords.push((
                rot_coord(
                    side_name(r.str("coordinate")?, side),
                    [r.num("range_min_deg")?, r.num("range_max_deg")?],
                ),
                axis,
            ));
        }
        let mut spec = rotation_joint(
            format!("{joint}_{}", side.suffix()),
            bodies.body(first.str("parent")?),
            parent_from_f,
            bodies.body(first.str("child")?),
            coords,
        );
        spec.child_from_m = child_from_m;
        mb.add_joint(spec);
    }
    Ok(kul_ankle.unwrap_or_default())
}

/// The ligaments `<name>_<side>` with their law under `opts` and resting length (a windlass
/// band's is set after the build, [`finish_model`]).
fn add_ligaments(
    mb: &mut ModelBuilder,
    def: &Definition,
    opts: &FootOptions,
    placement: &Placement,
) -> Result<(), FootError> {
    let (heads, rules) = (Heads::new(def)?, reroute::rules(def)?);
    let side = placement.bodies.side;
    for r in def.ligaments.iter() {
        let base = r.str("name")?;
        let name = format!("{base}_{}", side.suffix());
        let law = ligament_law(
            r.num("nominal_force_N")?,
            r.num("nominal_strain")?,
            r.num("a0")?,
            r.num("a1")?,
            opts,
        );
        let Rerouted {
            points: pts,
            cylinder_at,
        } = rerouted(&heads, &rules, base, r.path("path")?)?;
        let origin = match cylinder_at {
            Some(_) => {
                reroute::neutral_origin(def, &pts[0].0)? + pts[0].1
                    - reroute::neutral_origin(def, "forefoot")?
            }
            None => Vec3::zeros(),
        };
        let mut p = placement.path(&name, pts);
        if let Some(head) = cylinder_at {
            let (w, pw) = reroute::head_cylinder(
                &heads,
                format!("MetatarsalHead_{name}"),
                placement.bodies.body("forefoot"),
                (head, heads.band_axis(origin, head)),
                side,
            );
            let w = reroute::scaled_wrap(w, placement.bodies.mount.scale);
            mb.add_wrap_object(w);
            p.wraps.push(pw);
        }
        let l0 = r.num("resting_length_m")? * placement.bodies.mount.scale;
        mb.add_ligament(name, p, l0, law);
    }
    Ok(())
}

/// `pts` rebuilt by `name`'s rule in `rules`, if it has one (unchanged otherwise).
pub(crate) fn rerouted(
    heads: &Heads,
    rules: &[RerouteRule],
    name: &str,
    pts: Vec<(String, Vec3)>,
) -> Result<Rerouted, FootError> {
    match rules.iter().find(|r| r.name == name) {
        Some(rule) => reroute::reroute(heads, rule, pts),
        None => Ok(Rerouted {
            points: pts,
            cylinder_at: None,
        }),
    }
}

/// The intrinsic muscles as path actuators `<name>_<side>`, controls in [0, 1].
fn add_intrinsic_muscles(
    mb: &mut ModelBuilder,
    def: &Definition,
    placement: &Placement,
) -> Result<(), FootError> {
    let (heads, rules) = (Heads::new(def)?, reroute::rules(def)?);
    for r in def.muscles.iter() {
        let base = r.str("name")?;
        let name = format!("{base}_{}", placement.bodies.side.suffix());
        let pts = rerouted(&heads, &rules, base, r.path("path")?)?.points;
        let p = placement.path(&name, pts);
        mb.add_actuator(name, p, r.num("optimal_force_N")?, [0.0, 1.0]);
    }
    Ok(())
}

/// After the build: each windlass band's resting length keeps the KUL band's default-pose
/// strain (README "Rerouted paths").
pub(crate) fn finish_model(
    model: &mut Model,
    def: &Definition,
    sides: &[Side],
) -> Result<(), FootError> {
    let rules = reroute::rules(def)?;
    let mut strains = Vec::new();
    for r in def.ligaments.iter() {
        let base = r.str("name")?;
        if rules
            .iter()
            .any(|r| r.name == base && r.rule == Rule::Windlass)
        {
            let eps = reroute::neutral_polyline_length(def, &r.path("path")?)?
                / r.num("resting_length_m")?
                - 1.0;
            for s in sides {
                strains.push((format!("{base}_{}", s.suffix()), eps));
            }
        }
    }
    reroute::windlass_resting_lengths(model, &strains);
    Ok(())
}

/// The markers of the `dof` variant (or of all variants) not skipped, named with the side's
/// prefix; returns their names.
fn add_markers(
    mb: &mut ModelBuilder,
    def: &Definition,
    dof: &str,
    placement: &Placement,
    skip_marker: &dyn Fn(&str) -> bool,
) -> Result<Vec<String>, FootError> {
    let mut added = Vec::new();
    for r in def.markers.iter() {
        let variant = r.str("dof")?;
        if variant != "all" && variant != dof {
            continue;
        }
        let name = format!("{}{}", placement.bodies.side.prefix(), r.str("name")?);
        if skip_marker(&name) {
            continue;
        }
        let seg = r.str("segment")?;
        // Shank markers belong to the host's shank: not scaled.
        let k = if seg == "tibia" {
            1.0
        } else {
            placement.bodies.mount.scale
        };
        mb.add_marker(
            name.clone(),
            placement.bodies.body(seg),
            placement.place_scaled(seg, r.vec3("")?, k),
            false,
        );
        added.push(name);
    }
    Ok(added)
}

/// The standalone model: for each side, the shank (`tibia_r`/`tibia_l`) on a six-DOF
/// CustomJoint to ground (`shank_tilt`, `shank_list`, `shank_rotation` about z, x, y; then
/// `shank_tx/ty/tz`), and the foot.
///
/// Masses: shank [`SHANK_MASS_FRACTION`] and foot `opts.foot_mass_fraction` of the body mass
/// (`opts.body_mass`, default [`DEFAULT_BODY_MASS`]).
///
/// # Errors
/// [`FootError::InvalidOption`] for out-of-range options; [`FootError::Data`] or
/// [`FootError::Model`] if the definition files are inconsistent.
pub fn build_foot(opts: &FootOptions) -> Result<Model, FootError> {
    let body_mass = opts.body_mass.unwrap_or(DEFAULT_BODY_MASS);
    check_options(opts, body_mass)?;
    let def = Definition::load()?;
    let mut mb = ModelBuilder::new(format!("talus_foot_{}dof", opts.dof.count()));
    let tib = def
        .segments
        .iter()
        .find(|r| r.str("segment").is_ok_and(|n| n == "tibia"))
        .ok_or_else(|| FootError::Data {
            file: "segments.csv".into(),
            line: 0,
            field: "segment".into(),
            message: "no row for segment 'tibia'".into(),
        })?;
    let kul_ankle = def
        .joints
        .iter()
        .find(|r| r.str("joint").is_ok_and(|j| j == "ankle"))
        .map(|r| r.vec3("loc"))
        .transpose()?
        .unwrap_or_default();
    for &side in opts.sides.list() {
        let s = side.suffix();
        let tibia = format!("tibia_{s}");
        let m = SHANK_MASS_FRACTION * body_mass;
        let ik = Vec3::new(
            tib.num("ixx_per_kg")?,
            tib.num("iyy_per_kg")?,
            tib.num("izz_per_kg")?,
        );
        mb.add_body(
            tibia.clone(),
            m,
            mirror_point(side, tib.vec3("com")?),
            Mat3::from_diagonal(&(ik * m)),
        );
        // Six-DOF joint as gait2392's ground_pelvis (rotations z, x, y; translations x, y, z),
        // defaults putting the ankle 0.08 m above ground and the shanks 0.2 m apart.
        let names = ["tilt", "list", "rotation", "tx", "ty", "tz"];
        let mut coords: Vec<CoordinateSpec> = names
            .iter()
            .enumerate()
            .map(|(k, n)| {
                let mut c = CoordinateSpec::new(
                    format!("shank_{n}_{s}"),
                    if k < 3 {
                        MotionType::Rotational
                    } else {
                        MotionType::Translational
                    },
                );
                // Ranges of gait2392's pelvis coordinates.
                c.range = [
                    [-FRAC_PI_2, FRAC_PI_2],
                    [-FRAC_PI_2, FRAC_PI_2],
                    [-FRAC_PI_2, FRAC_PI_2],
                    [-5.0, 5.0],
                    [-1.0, 2.0],
                    [-3.0, 3.0],
                ][k];
                c
            })
            .collect();
        coords[4].default_value = -kul_ankle.y + 0.08;
        coords[5].default_value = mirror_point(side, Vec3::new(0.0, 0.0, 0.1)).z;
        let d = AxisSpec::driven;
        mb.add_joint(JointSpec {
            name: format!("shank_{s}"),
            joint_type: JointType::Custom,
            parent: "ground".into(),
            child: tibia.clone(),
            parent_from_f: Transform::identity(),
            child_from_m: Transform::identity(),
            coordinates: coords,
            axes: [
                d(Vec3::z(), 0),
                d(Vec3::x(), 1),
                d(Vec3::y(), 2),
                AxisSpec {
                    axis: Vec3::x(),
                    coordinate: Some(3),
                    function: Function::identity(),
                },
                d(Vec3::y(), 4),
                d(Vec3::z(), 5),
            ],
        });
        let mount = Mount {
            tibia,
            ankle_in_tibia: Transform::new(Mat3::identity(), mirror_point(side, kul_ankle)),
            host_joints: None,
            scale: 1.0,
        };
        add_foot(
            &mut mb,
            &def,
            opts,
            side,
            &mount,
            opts.foot_mass_fraction * body_mass,
            &|_| false,
        )?;
    }
    let mut model = mb.build()?;
    finish_model(&mut model, &def, opts.sides.list())?;
    Ok(model)
}

/// Counts of what one foot adds: (segments, coordinates, path actuators, ligaments, markers)
/// for the given variant, read from the definition files.
///
/// # Errors
/// [`FootError::Data`] if a definition file is malformed.
pub fn foot_elements(dof: Dof) -> Result<(usize, usize, usize, usize, usize), FootError> {
    let def = Definition::load()?;
    let d = dof_label(dof);
    let mut ncoord = 0;
    for r in def.joints.iter() {
        if r.str("dof")? == d {
            ncoord += 1;
        }
    }
    let mut nmark = 0;
    for r in def.markers.iter() {
        let v = r.str("dof")?;
        if v == "all" || v == d {
            nmark += 1;
        }
    }
    Ok((
        FOOT_SEGMENTS.len(),
        ncoord,
        def.muscles.rows.len(),
        def.ligaments.rows.len(),
        nmark,
    ))
}
