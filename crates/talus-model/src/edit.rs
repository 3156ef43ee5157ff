//! In-place edits of a built [`Model`]'s parameters that keep its topology.
//!
//! A [`Model`] is immutable once shared; a tool that derives a new model from an old one
//! (scaling, marker placement) clones it and edits the clone here. Nothing reachable from
//! these methods can change which body a joint, marker, path point or wrap object is attached
//! to, which coordinate drives what, or the order of anything, so every id and every
//! workspace built for the original model stays valid for the edited one.

use crate::ModelError;
use crate::function::Function;
use crate::model::{
    ActuatorId, BodyId, JointId, LigamentId, LigamentLaw, MarkerId, Model, MuscleId, PathPoint,
};
use crate::spatial::{Mat3, Transform, Vec3};

/// The editable parameters of one path point: its location in its body and, for a moving
/// point, the functions of its coordinate-driven components.
#[derive(Debug)]
pub struct PathPointMut<'a> {
    /// The body the point is fixed to (read only).
    pub body: BodyId,
    /// Location in the body frame (m); for a moving point the constant components.
    pub location: &'a mut Vec3,
    /// For a moving point, the function of each coordinate-driven component (m as a function
    /// of the coordinate); `None` for constant components and for fixed/conditional points.
    pub functions: [Option<&'a mut Function>; 3],
}

fn points_mut(points: &mut [PathPoint]) -> Vec<PathPointMut<'_>> {
    points
        .iter_mut()
        .map(|p| match p {
            PathPoint::Fixed { body, location, .. }
            | PathPoint::Conditional { body, location, .. } => PathPointMut {
                body: *body,
                location,
                functions: [None, None, None],
            },
            PathPoint::Moving {
                body,
                components,
                default,
                ..
            } => {
                let [a, b, c] = components;
                PathPointMut {
                    body: *body,
                    location: default,
                    functions: [
                        a.as_mut().map(|(_, f)| f),
                        b.as_mut().map(|(_, f)| f),
                        c.as_mut().map(|(_, f)| f),
                    ],
                }
            }
        })
        .collect()
}

/// The editable parameters of a joint.
#[derive(Debug)]
pub struct JointMut<'a> {
    /// Joint frame F in the parent body.
    pub parent_from_f: &'a mut Transform,
    /// Joint frame M in the child body.
    pub child_from_m: &'a mut Transform,
    /// The functions of the six transform axes (rotation1..3, translation1..3); rad or m.
    /// A Ball or Free joint's driven axes must keep the identity: its speeds
    /// ([`crate::Mobilizer`]) are defined for the standard transform.
    pub functions: [&'a mut Function; 6],
}

/// The editable parameters of a marker.
#[derive(Debug)]
pub struct MarkerMut<'a> {
    /// The body it is fixed to (read only).
    pub body: BodyId,
    /// Location in the body frame (m).
    pub location: &'a mut Vec3,
    /// Not moved by marker placement.
    pub fixed: &'a mut bool,
}

/// The editable parameters of a ligament.
#[derive(Debug)]
pub struct LigamentMut<'a> {
    /// Resting length L0 (m); keep it > 0.
    pub resting_length: &'a mut f64,
    /// Force-length law.
    pub law: &'a mut LigamentLaw,
    /// Path points, origin to insertion.
    pub points: Vec<PathPointMut<'a>>,
}

/// The editable parameters of a path actuator.
#[derive(Debug)]
pub struct ActuatorMut<'a> {
    /// Optimal force (N).
    pub optimal_force: &'a mut f64,
    /// Control bounds.
    pub control_range: &'a mut [f64; 2],
    /// Path points.
    pub points: Vec<PathPointMut<'a>>,
}

/// The editable parameters of a muscle.
#[derive(Debug)]
pub struct MuscleMut<'a> {
    /// Maximum isometric force (N).
    pub max_isometric_force: &'a mut f64,
    /// Optimal fibre length (m).
    pub optimal_fiber_length: &'a mut f64,
    /// Tendon slack length (m).
    pub tendon_slack_length: &'a mut f64,
    /// Pennation angle at optimal fibre length (rad).
    pub pennation_angle_at_optimal: &'a mut f64,
    /// Maximum contraction velocity (optimal fibre lengths per second).
    pub max_contraction_velocity: &'a mut f64,
    /// Path points.
    pub points: Vec<PathPointMut<'a>>,
}

/// The editable parameters of a wrap object.
#[derive(Debug)]
pub struct WrapObjectMut<'a> {
    /// The body it is fixed to (read only).
    pub body: BodyId,
    /// Pose in the body frame.
    pub body_from_wrap: &'a mut Transform,
    /// Shape and dimensions (the kind should not be changed: paths were validated for it).
    pub shape: &'a mut crate::WrapShape,
}

impl Model {
    /// Sets a body's mass (kg), centre of mass (m, body frame) and inertia about the centre of
    /// mass (kg m^2, body axes). Ground's mass properties cannot be set.
    ///
    /// # Errors
    /// [`ModelError::InvalidBody`] for ground, a non-finite or negative mass, non-finite
    /// values or a non-symmetric inertia; the model is unchanged then.
    ///
    /// # Panics
    /// If `id` is not a body of this model (a contract violation).
    #[track_caller]
    pub fn set_mass_properties(
        &mut self,
        id: BodyId,
        mass: f64,
        com: Vec3,
        inertia: Mat3,
    ) -> Result<(), ModelError> {
        let b = &self.bodies[id.index()];
        let bad = |message: String| ModelError::InvalidBody {
            body: b.name.clone(),
            message,
        };
        if id.index() == 0 {
            return Err(bad("ground has no mass properties".into()));
        }
        if !mass.is_finite() || mass < 0.0 {
            return Err(bad(format!("mass {mass} must be finite and >= 0")));
        }
        if com.iter().chain(inertia.iter()).any(|v| !v.is_finite()) {
            return Err(bad("non-finite centre of mass or inertia".into()));
        }
        if (inertia - inertia.transpose()).abs().max() > 1e-12 * inertia.abs().max().max(1.0) {
            return Err(bad("inertia is not symmetric".into()));
        }
        let b = &mut self.bodies[id.index()];
        b.mass = mass;
        b.com = com;
        b.inertia = inertia;
        Ok(())
    }

    /// The editable parameters of joint `id` (frames and transform-axis functions).
    ///
    /// # Panics
    /// If `id` is not a joint of this model.
    #[track_caller]
    pub fn joint_mut(&mut self, id: JointId) -> JointMut<'_> {
        let j = &mut self.joints[id.index()];
        let [a, b, c, d, e, f] = &mut j.transform.axes;
        JointMut {
            parent_from_f: &mut j.parent_from_f,
            child_from_m: &mut j.child_from_m,
            functions: [
                &mut a.function,
                &mut b.function,
                &mut c.function,
                &mut d.function,
                &mut e.function,
                &mut f.function,
            ],
        }
    }

    /// The editable parameters of marker `id`.
    ///
    /// # Panics
    /// If `id` is not a marker of this model.
    #[track_caller]
    pub fn marker_mut(&mut self, id: MarkerId) -> MarkerMut<'_> {
        let m = &mut self.markers[id.index()];
        MarkerMut {
            body: m.body,
            location: &mut m.location,
            fixed: &mut m.fixed,
        }
    }

    /// Keeps only the markers for which `keep(marker)` is true (in their order) and renumbers
    /// them; returns how many were removed. `MarkerId`s taken before this call are stale.
    pub fn retain_markers(&mut self, mut keep: impl FnMut(&crate::Marker) -> bool) -> usize {
        let before = self.markers.len();
        self.markers.retain(|m| keep(m));
        self.marker_names = self
            .markers
            .iter()
            .enumerate()
            .map(|(i, m)| (m.name.clone(), MarkerId(i as u32)))
            .collect();
        before - self.markers.len()
    }

    /// The editable parameters of ligament `id`.
    ///
    /// # Panics
    /// If `id` is not a ligament of this model.
    #[track_caller]
    pub fn ligament_mut(&mut self, id: LigamentId) -> LigamentMut<'_> {
        let l = &mut self.ligaments[id.index()];
        LigamentMut {
            resting_length: &mut l.resting_length,
            law: &mut l.law,
            points: points_mut(&mut l.path.points),
        }
    }

    /// The editable parameters of path actuator `id`.
    ///
    /// # Panics
    /// If `id` is not a path actuator of this model.
    #[track_caller]
    pub fn actuator_mut(&mut self, id: ActuatorId) -> ActuatorMut<'_> {
        let a = &mut self.actuators[id.index()];
        ActuatorMut {
            optimal_force: &mut a.optimal_force,
            control_range: &mut a.control_range,
            points: points_mut(&mut a.path.points),
        }
    }

    /// The editable parameters of muscle `id`.
    ///
    /// # Panics
    /// If `id` is not a muscle of this model.
    #[track_caller]
    pub fn muscle_mut(&mut self, id: MuscleId) -> MuscleMut<'_> {
        let m = &mut self.muscles[id.index()];
        MuscleMut {
            max_isometric_force: &mut m.max_isometric_force,
            optimal_fiber_length: &mut m.optimal_fiber_length,
            tendon_slack_length: &mut m.tendon_slack_length,
            pennation_angle_at_optimal: &mut m.pennation_angle_at_optimal,
            max_contraction_velocity: &mut m.max_contraction_velocity,
            points: points_mut(&mut m.path.points),
        }
    }

    /// The editable parameters of wrap object number `index` (order of
    /// [`Model::wrap_objects`]).
    ///
    /// # Panics
    /// If `index` is out of range.
    #[track_caller]
    pub fn wrap_object_mut(&mut self, index: usize) -> WrapObjectMut<'_> {
        let w = &mut self.wrap_objects[index];
        WrapObjectMut {
            body: w.body,
            body_from_wrap: &mut w.body_from_wrap,
            shape: &mut w.shape,
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::{CoordinateSpec, JointSpec, JointType, ModelBuilder, MotionType, PathPointSpec};
    use crate::{LigamentLaw, PathSpec, Transform, Vec3};

    fn model() -> crate::Model {
        let mut mb = ModelBuilder::new("m");
        mb.add_body("a", 1.0, Vec3::zeros(), crate::Mat3::identity());
        mb.add_joint(
            JointSpec::standard(
                "j",
                JointType::Pin,
                "ground",
                Transform::identity(),
                "a",
                Transform::identity(),
                vec![CoordinateSpec::new("q", MotionType::Rotational)],
            )
            .unwrap(),
        );
        mb.add_marker("m1", "a", Vec3::x(), false);
        mb.add_marker("m2", "a", Vec3::y(), true);
        let fixed = |n: &str, b: &str, l: Vec3| PathPointSpec::Fixed {
            name: n.into(),
            body: b.into(),
            location: l,
        };
        mb.add_ligament(
            "l",
            PathSpec {
                points: vec![
                    fixed("p1", "ground", Vec3::x()),
                    fixed("p2", "a", Vec3::y()),
                ],
                wraps: vec![],
            },
            0.5,
            LigamentLaw::Blankevoort {
                linear_stiffness: 1.0,
                transition_strain: 0.06,
            },
        );
        mb.build().unwrap()
    }

    #[test]
    fn edits_change_parameters_only() {
        let mut m = model();
        let a = m.find_body("a").unwrap();
        m.set_mass_properties(a, 2.0, Vec3::x(), crate::Mat3::identity() * 3.0)
            .unwrap();
        assert_eq!(m.body(a).mass, 2.0);
        assert!(
            m.set_mass_properties(a, -1.0, Vec3::x(), crate::Mat3::identity())
                .is_err()
        );
        assert!(
            m.set_mass_properties(crate::BodyId(0), 1.0, Vec3::x(), crate::Mat3::identity())
                .is_err()
        );
        // a rejected edit leaves the body as it was
        assert_eq!(m.body(a).mass, 2.0);
        *m.ligament_mut(crate::LigamentId(0)).resting_length = 0.7;
        *m.ligament_mut(crate::LigamentId(0)).points[1].location = Vec3::z();
        assert_eq!(m.ligaments()[0].resting_length, 0.7);
        assert_eq!(
            m.ligaments()[0].path.points[1],
            crate::PathPoint::Fixed {
                name: "p2".into(),
                body: a,
                location: Vec3::z()
            }
        );
        m.joint_mut(crate::JointId(0)).parent_from_f.p = Vec3::new(0.0, 1.0, 0.0);
        assert_eq!(m.joints()[0].parent_from_f.p.y, 1.0);
        let removed = m.retain_markers(|mk| !mk.fixed);
        assert_eq!(removed, 1);
        assert_eq!(m.find_marker("m2"), None);
        assert_eq!(m.find_marker("m1"), Some(crate::MarkerId(0)));
    }
}
