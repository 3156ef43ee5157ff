//! talus-foot: the extended ankle-foot model of the thesis (chapter 3.1, appendices A and B).
//!
//! What it does: builds talus's own definition of the five-segment foot (talus; calcaneus;
//! midfoot = navicular, cuboid, three cuneiforms; forefoot = five metatarsals; toes) with the
//! tibia, in the 8-DOF (Hicks axes) or 15-DOF (three rotations per joint) variant, with 30
//! intrinsic muscles as path actuators, 36 ligaments (thesis law, eq. 3.3-3.4, or Blankevoort's)
//! and a multi-segment foot marker set — either standalone ([`build_foot`]: the shank on a
//! six-DOF joint to ground) or grafted onto a gait2354/gait2392 or Rajagopal 2016 leg model
//! ([`graft`]: the host's mass kept, the foot scaled to the host's, each extrinsic muscle on its
//! KUL foot path, the 8-DOF ankle and subtalar joints about the host's axes).
//! The definition lives in `data/*.csv` in this crate, every number with a citation; the
//! crate README lists every deviation from the KU Leuven generic model. Toe muscles and the
//! plantar-fascia bands are rebuilt at the metatarsal heads (the bands wrap one cylinder per
//! head: the windlass), and [`check_actions`] compares every muscle's moment-arm sign with the
//! cited action table `data/muscle_actions.csv`.
//!
//! What it does not do: file I/O (the CLI reads and writes `.osim`), kinematics or dynamics
//! (talus-dynamics), scaling to a subject (beyond the graft's one foot factor).
//!
//! Conventions: OpenSim axes (x anterior, y superior, z to the right); SI units; the left foot
//! is the mirror image of the right (points `z -> -z`, axes `[-ax, -ay, az]`), so a coordinate
//! of the same sign means the same anatomical motion on both sides (README "Signs").

mod actions;
mod conditioning;
pub mod data;
mod foot;
mod graft;
mod reroute;

pub use actions::{
    ActionCheck, ActionDeviation, ActionReport, Curve, Expected, action_column, check_actions,
    documented_deviations, expected_of, fascia_strain_curves, moment_arm_curve, side_muscles,
    sweep_angles,
};
pub use conditioning::{
    Conditioning, FOOT_JOINTS, conditioning, foot_conditioning, foot_coordinates, joint_coordinates,
};
pub use foot::{build_foot, foot_elements, ligament_law};
pub use graft::{GraftReport, graft, graft_with_report};
pub use reroute::{EXTENSOR_DISTAL, FLEXOR_DISTAL, HEAD_CYLINDER_LENGTH, HEAD_RADIUS};
pub use talus_model::YieldRegion;

/// Default foot mass as a fraction of body mass: 1.45 % (Dempster via Winter 2009,
/// *Biomechanics and Motor Control of Human Movement*, table 4.1, "foot").
pub const FOOT_MASS_FRACTION: f64 = 0.0145;
/// Shank (tibia and fibula) mass as a fraction of body mass for the standalone model: 4.65 %
/// (Dempster via Winter 2009, table 4.1, "leg").
pub const SHANK_MASS_FRACTION: f64 = 0.0465;
/// Default body mass of the standalone model (kg): the generic gait2392 model's 75.16 kg.
pub const DEFAULT_BODY_MASS: f64 = 75.16;
/// Default transition strain of the Blankevoort alternative: OpenSim's
/// `Blankevoort1991Ligament` default (0.06).
pub const BLANKEVOORT_TRANSITION_STRAIN: f64 = 0.06;

/// Which variant of the joint model (thesis 3.1.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dof {
    /// 8 DOF: ankle PF/DF; subtalar oblique; Chopart oblique + longitudinal; tarsometatarsal
    /// first- and fifth-ray axes; metatarsophalangeal PF/DF and AB/AD.
    Eight,
    /// 15 DOF: PF/DF, IN/EV and AB/AD at each of the five joints.
    Fifteen,
}

impl Dof {
    /// 8 or 15.
    pub fn count(self) -> usize {
        match self {
            Dof::Eight => 8,
            Dof::Fifteen => 15,
        }
    }
    /// From 8 or 15.
    ///
    /// # Errors
    /// [`FootError::InvalidOption`] for any other number.
    pub fn from_count(n: usize) -> Result<Dof, FootError> {
        match n {
            8 => Ok(Dof::Eight),
            15 => Ok(Dof::Fifteen),
            _ => Err(FootError::InvalidOption(format!(
                "--dof must be 8 or 15, got {n}"
            ))),
        }
    }
}

/// One side of the body.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Right (the side the definition files describe).
    Right,
    /// Left (mirrored).
    Left,
}

impl Side {
    /// `"r"` or `"l"`.
    pub fn suffix(self) -> &'static str {
        match self {
            Side::Right => "r",
            Side::Left => "l",
        }
    }
    /// `'R'` or `'L'` (marker prefix).
    pub fn prefix(self) -> char {
        match self {
            Side::Right => 'R',
            Side::Left => 'L',
        }
    }
}

/// Which sides get a foot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sides {
    /// Right only.
    Right,
    /// Left only.
    Left,
    /// Both.
    Both,
}

impl Sides {
    /// The sides, right first.
    pub fn list(self) -> &'static [Side] {
        match self {
            Sides::Right => &[Side::Right],
            Sides::Left => &[Side::Left],
            Sides::Both => &[Side::Right, Side::Left],
        }
    }
}

/// Ligament force-length law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LawChoice {
    /// Thesis eq. 3.3-3.4 (polynomial to the nominal strain, then [`FootOptions::yield_region`]).
    Polynomial,
    /// Blankevoort et al. 1991: stiffness `a1 F_nom / eps_nom` (the polynomial's slope at the
    /// nominal strain) and the given transition strain.
    Blankevoort {
        /// Transition strain eps_t (-), e.g. [`BLANKEVOORT_TRANSITION_STRAIN`].
        transition_strain: f64,
    },
}

/// The mass of each grafted foot (README "Masses").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GraftMass {
    /// The mass of the host's removed foot bodies on that side (talus, calcn, toes), split
    /// over the five segments in the KUL proportions: the host's total mass is unchanged.
    Host,
    /// [`FootOptions::foot_mass_fraction`] of the body mass per side, split the same way:
    /// the total mass changes by the difference with the removed bodies.
    Fraction,
}

/// Options of [`build_foot`] and [`graft`].
#[derive(Debug, Clone, PartialEq)]
pub struct FootOptions {
    /// 8 or 15 DOF.
    pub dof: Dof,
    /// Sides that get a foot.
    pub sides: Sides,
    /// Body mass (kg). `None`: [`DEFAULT_BODY_MASS`] standalone, the leg model's total mass
    /// when grafting (used by the graft with [`GraftMass::Fraction`] only).
    pub body_mass: Option<f64>,
    /// Foot mass (five segments) as a fraction of body mass: the standalone model, and the
    /// graft with [`GraftMass::Fraction`].
    pub foot_mass_fraction: f64,
    /// Where the grafted foot's mass comes from (ignored standalone).
    pub graft_mass: GraftMass,
    /// Ligament law.
    pub law: LawChoice,
    /// Polynomial law beyond the nominal strain: the thesis' plateau or a linear continuation.
    pub yield_region: YieldRegion,
    /// Grafting: scale each foot to the host's (ankle-to-MTP distance; README "Scaling to
    /// the host"). `false` keeps the KUL size. Ignored standalone.
    pub scale_to_host: bool,
}

impl Default for FootOptions {
    fn default() -> Self {
        Self {
            dof: Dof::Eight,
            sides: Sides::Both,
            body_mass: None,
            foot_mass_fraction: FOOT_MASS_FRACTION,
            graft_mass: GraftMass::Host,
            law: LawChoice::Polynomial,
            yield_region: YieldRegion::Plateau,
            scale_to_host: true,
        }
    }
}

impl FootOptions {
    /// Default options with the given DOF variant.
    pub fn with_dof(dof: Dof) -> Self {
        Self {
            dof,
            ..Self::default()
        }
    }
}

/// Errors of this crate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FootError {
    /// A definition file is malformed.
    #[error("{file}:{line}: {field}: {message}")]
    Data {
        /// File name in `data/`.
        file: String,
        /// 1-based line (0: whole file).
        line: usize,
        /// Column name (empty if none).
        field: String,
        /// What was expected.
        message: String,
    },
    /// An option is out of range.
    #[error("invalid option: {0}")]
    InvalidOption(String),
    /// The leg model cannot be grafted.
    #[error("cannot graft onto model '{model}': {message}")]
    Graft {
        /// Leg model name.
        model: String,
        /// What is missing or unsupported.
        message: String,
    },
    /// The assembled model is invalid.
    #[error("model: {0}")]
    Model(#[from] talus_model::ModelError),
}
