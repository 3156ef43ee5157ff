//! From an [`OsimDocument`] to a [`talus_model::Model`].
//!
//! Every element is either converted, or reported: a [`Warning`] for something talus reads
//! but does not use (wrap types other than cylinder, sphere and ellipsoid, and the paths that
//! name them; muscles' force laws, unsupported forces), an [`OsimError`]
//! (with file, line and element) for something it cannot represent faithfully (a function of
//! several coordinates, a GCVSpline on a joint, a reversed joint).

use std::collections::HashMap;
use std::path::Path;

use talus_model as tm;
use talus_model::{
    AxisSpec, CoordinateSpec, JointSpec, Mat3, ModelBuilder, PathPointSpec, PathSpec, Transform,
    Vec3,
};

use crate::doc::{self, Force, OsimDocument, OsimError, PathPointKind, Warning};

/// A model read from a `.osim` file, with everything talus noticed while reading it.
#[derive(Debug, Clone)]
pub struct LoadedModel {
    /// The model.
    pub model: tm::Model,
    /// Warnings from parsing and conversion, in file order.
    pub warnings: Vec<Warning>,
    /// The parsed document (kept for `inspect` and export).
    pub document: OsimDocument,
}

/// Reads and converts a `.osim` file.
///
/// # Errors
/// [`OsimError`] naming the file, line and element for unreadable or unsupported content.
pub fn load_model(path: impl AsRef<Path>) -> Result<LoadedModel, OsimError> {
    let document = OsimDocument::read(path.as_ref())?;
    let (model, warnings) = to_model(&document)?;
    Ok(LoadedModel {
        model,
        warnings,
        document,
    })
}

fn err(doc: &OsimDocument, line: u32, element: &str, message: impl Into<String>) -> OsimError {
    OsimError {
        path: doc.display_path.clone(),
        line,
        column: 0,
        element: element.to_string(),
        message: message.into(),
    }
}

/// Converts an OpenSim function; `what` names the owner for messages.
fn function(
    d: &OsimDocument,
    f: &doc::Function,
    line: u32,
    what: &str,
) -> Result<tm::Function, OsimError> {
    let bad = |e: tm::ModelError| err(d, line, f.type_name(), format!("{what}: {e}"));
    Ok(match f {
        doc::Function::Constant { value } => tm::Function::Constant(*value),
        doc::Function::Linear { slope, intercept } => tm::Function::Linear {
            slope: *slope,
            intercept: *intercept,
        },
        doc::Function::SimmSpline { x, y } => tm::Function::Spline(
            tm::CubicSpline::new(tm::SplineKind::Simm, x.clone(), y.clone()).map_err(bad)?,
        ),
        // OpenSim 4 reads a `NaturalCubicSpline` element as a SimmSpline (the type is renamed at
        // registration, RegisterTypes_osimCommon.cpp), so its curve is the SimmSpline's.
        doc::Function::NaturalCubicSpline { x, y } => tm::Function::Spline(
            tm::CubicSpline::new(tm::SplineKind::Simm, x.clone(), y.clone()).map_err(bad)?,
        ),
        doc::Function::PiecewiseLinear { x, y } => tm::Function::PiecewiseLinear(
            tm::PiecewiseLinear::new(x.clone(), y.clone()).map_err(bad)?,
        ),
        doc::Function::PiecewiseConstant { x, y } => {
            if x.is_empty() || x.len() != y.len() {
                return Err(err(
                    d,
                    line,
                    f.type_name(),
                    format!("{what}: needs matching, non-empty x and y"),
                ));
            }
            tm::Function::PiecewiseConstant {
                x: x.clone(),
                y: y.clone(),
            }
        }
        doc::Function::Polynomial { coefficients } => {
            tm::Function::Polynomial(coefficients.clone())
        }
        doc::Function::Multiplier {
            scale,
            function: inner,
        } => tm::Function::Multiplier {
            scale: *scale,
            inner: Box::new(function(d, inner, line, what)?),
        },
        doc::Function::GcvSpline { .. } => {
            return Err(err(
                d,
                line,
                "GCVSpline",
                format!(
                    "{what}: GCVSpline is not supported as a model function yet (use SimmSpline or NaturalCubicSpline)"
                ),
            ));
        }
    })
}

fn motion(m: doc::MotionType) -> tm::MotionType {
    match m {
        doc::MotionType::Rotational => tm::MotionType::Rotational,
        doc::MotionType::Translational => tm::MotionType::Translational,
        doc::MotionType::Coupled | doc::MotionType::Undefined => tm::MotionType::Coupled,
    }
}

fn inertia(i: &[f64; 6]) -> Mat3 {
    // [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]
    Mat3::new(i[0], i[3], i[4], i[3], i[1], i[5], i[4], i[5], i[2])
}

/// Converts a parsed document into a model, in named stages: bodies, joints, markers, path
/// forces (with their paths), wrap objects, couplers, then [`ModelBuilder::build`].
///
/// # Errors
/// [`OsimError`] with the element's line for content talus cannot represent.
pub fn to_model(d: &OsimDocument) -> Result<(tm::Model, Vec<Warning>), OsimError> {
    let mut warnings = d.warnings.clone();
    let mut mb = ModelBuilder::new(d.name.clone());
    mb.set_gravity(Vec3::from(d.gravity));
    let names = BodyNames {
        ground: &d.ground.name,
    };
    add_bodies(d, &names, &mut mb)?;
    for j in &d.joints {
        mb.add_joint(joint_spec(d, j, &names, &mut warnings)?);
    }
    for m in &d.markers {
        mb.add_marker(
            m.name.clone(),
            names.of(&m.body),
            Vec3::from(m.location),
            m.fixed,
        );
    }
    let paths = Paths {
        d,
        names: &names,
        // Wrap objects of the document by name (types talus does not read at all are absent).
        wraps: d
            .ground
            .wrap_objects
            .iter()
            .chain(d.bodies.iter().flat_map(|b| b.wrap_objects.iter()))
            .map(|w| (w.name.as_str(), w))
            .collect(),
    };
    add_forces(d, &paths, &mut mb, &mut warnings)?;
    add_wrap_objects(d, &names, &mut mb)?;
    add_couplers(d, &mut mb)?;
    let model = mb.build().map_err(|e| err(d, 0, "Model", e.to_string()))?;
    Ok((model, warnings))
}

/// The document's ground is the model's `ground`; every other body keeps its name.
struct BodyNames<'a> {
    ground: &'a str,
}

impl BodyNames<'_> {
    fn of(&self, n: &str) -> String {
        if n == self.ground {
            "ground".to_string()
        } else {
            n.to_string()
        }
    }
}

/// Stage 1: bodies with their mass properties.
fn add_bodies(d: &OsimDocument, names: &BodyNames, mb: &mut ModelBuilder) -> Result<(), OsimError> {
    for b in &d.bodies {
        if b.name == "ground" && names.ground != "ground" {
            return Err(err(
                d,
                b.line,
                "Body",
                "a body may not be called 'ground' when ground has another name",
            ));
        }
        mb.add_body(
            b.name.clone(),
            b.mass,
            Vec3::from(b.mass_center),
            inertia(&b.inertia),
        );
    }
    Ok(())
}

/// A joint's coordinates as builder specs.
fn coordinate_specs(d: &OsimDocument, j: &doc::Joint) -> Result<Vec<CoordinateSpec>, OsimError> {
    j.coordinates
        .iter()
        .map(|c| {
            Ok(CoordinateSpec {
                name: c.name.clone(),
                motion_type: motion(c.motion_type),
                default_value: c.default_value,
                default_speed: c.default_speed_value,
                range: c.range,
                clamped: c.clamped,
                locked: c.locked,
                prescribed: match (&c.prescribed_function, c.prescribed) {
                    (Some(f), true) => Some(function(
                        d,
                        f,
                        c.line,
                        &format!("coordinate '{}' prescribed_function", c.name),
                    )?),
                    _ => None,
                },
            })
        })
        .collect()
}

/// Stage 2: one joint (a CustomJoint with its six transform axes, every other type with its
/// standard ones).
fn joint_spec(
    d: &OsimDocument,
    j: &doc::Joint,
    names: &BodyNames,
    warnings: &mut Vec<Warning>,
) -> Result<JointSpec, OsimError> {
    let coords = coordinate_specs(d, j)?;
    let parent_from_f = Transform::from_opensim(j.parent.translation, j.parent.orientation);
    let child_from_m = Transform::from_opensim(j.child.translation, j.child.orientation);
    let joint_type = match j.joint_type {
        doc::JointType::Weld => tm::JointType::Weld,
        doc::JointType::Pin => tm::JointType::Pin,
        doc::JointType::Slider => tm::JointType::Slider,
        doc::JointType::Universal => tm::JointType::Universal,
        doc::JointType::Ball => tm::JointType::Ball,
        doc::JointType::Gimbal => tm::JointType::Gimbal,
        doc::JointType::Planar => tm::JointType::Planar,
        doc::JointType::Free => tm::JointType::Free,
        doc::JointType::Custom => tm::JointType::Custom,
    };
    match (joint_type, &j.spatial_transform) {
        (tm::JointType::Custom, Some(st)) => Ok(JointSpec {
            name: j.name.clone(),
            joint_type,
            parent: names.of(&j.parent.body),
            child: names.of(&j.child.body),
            parent_from_f,
            child_from_m,
            coordinates: coords,
            axes: custom_axes(d, j, st, warnings)?,
        }),
        (tm::JointType::Custom, None) => Err(err(
            d,
            j.line,
            "CustomJoint",
            format!("joint '{}' has no SpatialTransform", j.name),
        )),
        _ => JointSpec::standard(
            j.name.clone(),
            joint_type,
            names.of(&j.parent.body),
            parent_from_f,
            names.of(&j.child.body),
            child_from_m,
            coords,
        )
        .map_err(|e| err(d, j.line, j.joint_type.element_name(), e.to_string())),
    }
}

/// A CustomJoint's six transform axes, each a function of at most one of its coordinates.
fn custom_axes(
    d: &OsimDocument,
    j: &doc::Joint,
    st: &doc::SpatialTransform,
    warnings: &mut Vec<Warning>,
) -> Result<[AxisSpec; 6], OsimError> {
    let index: HashMap<&str, usize> = j
        .coordinates
        .iter()
        .enumerate()
        .map(|(i, c)| (c.name.as_str(), i))
        .collect();
    let mut axes = Vec::with_capacity(6);
    for (i, ta) in st.axes.iter().enumerate() {
        let what = format!("joint '{}' {}", j.name, doc::TRANSFORM_AXIS_NAMES[i]);
        let coordinate = match ta.coordinates.as_slice() {
            [] => None,
            [c] => Some(*index.get(c.as_str()).ok_or_else(|| {
                err(
                    d,
                    ta.line,
                    "TransformAxis",
                    format!("{what}: coordinate '{c}' is not one of the joint's coordinates"),
                )
            })?),
            _ => {
                return Err(err(
                    d,
                    ta.line,
                    "TransformAxis",
                    format!("{what}: functions of several coordinates are not supported"),
                ));
            }
        };
        let f = function(d, &ta.function, ta.line, &what)?;
        if i < 3 && coordinate.is_none() && f.value(0.0) != 0.0 {
            warnings.push(Warning {
                element_type: "TransformAxis".into(),
                name: ta.name.clone(),
                line: ta.line,
                message: format!("{what}: constant non-zero rotation; talus reproduces Simbody's velocity map, which treats this angle as 0 (NOTATION.md)"),
            });
        }
        axes.push(AxisSpec {
            axis: Vec3::from(ta.axis),
            coordinate,
            function: f,
        });
    }
    axes.try_into()
        .map_err(|_| err(d, j.line, "SpatialTransform", "needs six transform axes"))
}

/// What converting a geometry path needs: the document, the body names and the document's
/// wrap objects by name.
struct Paths<'a> {
    d: &'a OsimDocument,
    names: &'a BodyNames<'a>,
    wraps: HashMap<&'a str, &'a doc::WrapObject>,
}

impl Paths<'_> {
    /// A geometry path of the force `owner` (for messages): its points and the wraps talus
    /// applies (others dropped with a warning).
    fn spec(
        &self,
        p: &doc::GeometryPath,
        owner: &str,
        warnings: &mut Vec<Warning>,
    ) -> Result<PathSpec, OsimError> {
        let points = p
            .points
            .iter()
            .map(|pt| self.point(pt, owner))
            .collect::<Result<Vec<_>, _>>()?;
        let mut wraps = Vec::with_capacity(p.wraps.len());
        for w in &p.wraps {
            if let Some(spec) = self.wrap(w, p.points.len(), owner, warnings)? {
                wraps.push(spec);
            }
        }
        Ok(PathSpec { points, wraps })
    }

    /// One path point.
    fn point(&self, pt: &doc::PathPoint, owner: &str) -> Result<PathPointSpec, OsimError> {
        let body = self.names.of(&pt.body);
        Ok(match &pt.kind {
            PathPointKind::Fixed { location } => PathPointSpec::Fixed {
                name: pt.name.clone(),
                body,
                location: Vec3::from(*location),
            },
            PathPointKind::Conditional {
                location,
                coordinate,
                range,
            } => PathPointSpec::Conditional {
                name: pt.name.clone(),
                body,
                location: Vec3::from(*location),
                coordinate: coordinate.clone(),
                range: *range,
            },
            PathPointKind::Moving { x, y, z } => {
                let mut components: [Option<(String, tm::Function)>; 3] = [None, None, None];
                let mut default = Vec3::zeros();
                for (i, ax) in [x, y, z].into_iter().enumerate() {
                    let what = format!("{owner} path point '{}'", pt.name);
                    let f = function(self.d, &ax.location, pt.line, &what)?;
                    match &ax.coordinate {
                        Some(c) => components[i] = Some((c.clone(), f)),
                        // OpenSim evaluates an unconnected component's function at 0.
                        None => default[i] = f.value(0.0),
                    }
                }
                PathPointSpec::Moving {
                    name: pt.name.clone(),
                    body,
                    components,
                    default,
                }
            }
        })
    }

    /// One path wrap over a path of `npoints` points: `None` (with a warning) when talus does
    /// not read the object's type.
    fn wrap(
        &self,
        w: &doc::PathWrap,
        npoints: usize,
        owner: &str,
        warnings: &mut Vec<Warning>,
    ) -> Result<Option<tm::PathWrapSpec>, OsimError> {
        let d = self.d;
        let method = tm::WrapMethod::from_opensim(w.method.trim()).ok_or_else(|| {
            err(
                d,
                w.line,
                "PathWrap",
                format!(
                    "{owner}: wrap over '{}': method '{}' is not hybrid, midpoint or axial",
                    w.wrap_object, w.method
                ),
            )
        })?;
        let n = npoints as i32;
        let [a, b] = w.range;
        if a > n || b > n || (a >= 1 && b >= 1 && a > b) {
            return Err(err(
                d,
                w.line,
                "PathWrap",
                format!(
                    "{owner}: wrap over '{}': range {a} {b} must be path point numbers \
                     1..={n} with first <= last (or -1 for the first/last point)",
                    w.wrap_object
                ),
            ));
        }
        match self.wraps.get(w.wrap_object.as_str()) {
            Some(o) => {
                if let doc::WrapShape::Torus { .. } = o.shape {
                    warnings.push(Warning {
                        element_type: "PathWrap".into(),
                        name: w.wrap_object.clone(),
                        line: w.line,
                        message: format!(
                            "{owner}: wraps over WrapTorus '{}', which talus does not \
                             apply: its length and moment arms are computed without it",
                            w.wrap_object
                        ),
                    });
                }
            }
            None => {
                // A type talus does not read (e.g. WrapDoubleCylinderObst): dropped.
                warnings.push(Warning {
                    element_type: "PathWrap".into(),
                    name: w.wrap_object.clone(),
                    line: w.line,
                    message: format!(
                        "{owner}: wraps over '{}', whose type talus does not support: \
                         the wrap is dropped, its length and moment arms are computed \
                         without it",
                        w.wrap_object
                    ),
                });
                return Ok(None);
            }
        }
        Ok(Some(tm::PathWrapSpec {
            wrap_object: w.wrap_object.clone(),
            method,
            range: w.range,
        }))
    }
}

/// Stage 4: ligaments, path actuators and muscles with their paths; other forces are
/// reported.
fn add_forces(
    d: &OsimDocument,
    paths: &Paths,
    mb: &mut ModelBuilder,
    warnings: &mut Vec<Warning>,
) -> Result<(), OsimError> {
    for f in &d.forces {
        match f {
            Force::Ligament(l) => {
                let what = format!("ligament '{}'", l.name);
                let curve = function(d, &l.force_length_curve, l.line, &what)?;
                mb.add_ligament(
                    l.name.clone(),
                    paths.spec(&l.path, &what, warnings)?,
                    l.resting_length,
                    tm::LigamentLaw::Curve {
                        pcsa_force: l.pcsa_force,
                        curve,
                    },
                );
            }
            Force::Blankevoort(l) => {
                let what = format!("ligament '{}'", l.name);
                if l.damping_coefficient != 0.0 {
                    warnings.push(Warning {
                        element_type: "Blankevoort1991Ligament".into(),
                        name: l.name.clone(),
                        line: l.line,
                        message: format!(
                            "damping_coefficient {} is not modelled (talus ligaments have no rate term); the spring part is used",
                            l.damping_coefficient
                        ),
                    });
                }
                mb.add_ligament(
                    l.name.clone(),
                    paths.spec(&l.path, &what, warnings)?,
                    l.slack_length,
                    tm::LigamentLaw::Blankevoort {
                        linear_stiffness: l.linear_stiffness,
                        transition_strain: l.transition_strain,
                    },
                );
            }
            Force::PathActuator(a) => {
                mb.add_actuator(
                    a.name.clone(),
                    paths.spec(&a.path, &format!("path actuator '{}'", a.name), warnings)?,
                    a.optimal_force,
                    [a.min_control, a.max_control],
                );
            }
            Force::Muscle(m) => {
                let muscle = tm::Muscle {
                    name: m.name.clone(),
                    kind: m.muscle_type.clone(),
                    path: tm::GeometryPath::default(),
                    max_isometric_force: m.max_isometric_force,
                    optimal_fiber_length: m.optimal_fiber_length,
                    tendon_slack_length: m.tendon_slack_length,
                    pennation_angle_at_optimal: m.pennation_angle_at_optimal,
                    max_contraction_velocity: m.max_contraction_velocity,
                };
                let p = paths.spec(&m.path, &format!("muscle '{}'", m.name), warnings)?;
                mb.add_muscle(muscle, p);
            }
            Force::PathSpring(s) => warnings.push(Warning {
                element_type: "PathSpring".into(),
                name: s.name.clone(),
                line: s.line,
                message: "PathSpring is not modelled yet; ignored".into(),
            }),
            Force::Coordinate(c) if c.applies_force => {
                mb.add_coordinate_force(
                    c.name.clone(),
                    c.params.type_name(),
                    c.coordinate.clone(),
                    coordinate_force_law(d, c)?,
                );
            }
            Force::Coordinate(_) => {}
            Force::PointSpring(p) if p.applies_force => {
                mb.add_point_spring(
                    p.name.clone(),
                    [
                        (paths.names.of(&p.body1), Vec3::from(p.point1)),
                        (paths.names.of(&p.body2), Vec3::from(p.point2)),
                    ],
                    p.stiffness,
                    p.rest_length,
                );
            }
            Force::PointSpring(_) => {}
            Force::Prescribed(p) if p.applies_force => {
                let fns = |set: &Option<[doc::Function; 3]>, what: &str| {
                    set.as_ref()
                        .map(|fs| -> Result<[tm::Function; 3], OsimError> {
                            let one = |f| function(d, f, p.line, &format!("'{}' {what}", p.name));
                            Ok([one(&fs[0])?, one(&fs[1])?, one(&fs[2])?])
                        })
                        .transpose()
                };
                mb.add_prescribed_force(tm::PrescribedForceSpec {
                    name: p.name.clone(),
                    body: paths.names.of(&p.body),
                    frame: Transform::from_opensim(p.frame_translation, p.frame_orientation),
                    force: fns(&p.force, "forceFunctions")?,
                    point: fns(&p.point, "pointFunctions")?,
                    torque: fns(&p.torque, "torqueFunctions")?,
                    point_is_global: p.point_is_global,
                    force_is_global: p.force_is_global,
                });
            }
            Force::Prescribed(_) => {}
            // Named once, by the reader, where it kept the force by type and name.
            Force::Unsupported(_) => {}
        }
    }
    Ok(())
}

/// A coordinate force's law in SI units: OpenSim's `CoordinateLimitForce` takes its limits and
/// transition in degrees and its stiffness and damping per degree for a rotational coordinate
/// (`extendConnectToModel`: `w` = pi/180, limits times `w`, stiffness and damping over `w`).
fn coordinate_force_law(
    d: &OsimDocument,
    c: &doc::CoordinateForce,
) -> Result<tm::CoordinateForceLaw, OsimError> {
    Ok(match c.params {
        doc::CoordinateForceParams::Expression { ref expression } => {
            let expr = tm::expression::Expr::parse(expression).map_err(|m| {
                err(
                    d,
                    c.line,
                    "ExpressionBasedCoordinateForce",
                    format!("'{}': {m}", c.name),
                )
            })?;
            tm::CoordinateForceLaw::Expression {
                text: expression.clone(),
                expr,
            }
        }
        doc::CoordinateForceParams::Spring {
            stiffness,
            rest_length,
            viscosity,
        } => tm::CoordinateForceLaw::Spring {
            stiffness,
            rest_length,
            viscosity,
        },
        doc::CoordinateForceParams::Limit {
            upper_stiffness,
            upper_limit,
            lower_stiffness,
            lower_limit,
            damping,
            transition,
        } => {
            let rotational = d
                .joints
                .iter()
                .flat_map(|j| &j.coordinates)
                .find(|k| k.name == c.coordinate)
                .is_some_and(|k| k.motion_type == doc::MotionType::Rotational);
            let w = if rotational { 1f64.to_radians() } else { 1.0 };
            tm::CoordinateForceLaw::Limit {
                upper_limit: w * upper_limit,
                upper_stiffness: upper_stiffness / w,
                lower_limit: w * lower_limit,
                lower_stiffness: lower_stiffness / w,
                damping: damping / w,
                transition: w * transition,
            }
        }
    })
}

/// Stage 5: wrap objects (ground's, then each body's) with OpenSim's checks.
fn add_wrap_objects(
    d: &OsimDocument,
    names: &BodyNames,
    mb: &mut ModelBuilder,
) -> Result<(), OsimError> {
    for w in d
        .ground
        .wrap_objects
        .iter()
        .chain(d.bodies.iter().flat_map(|b| b.wrap_objects.iter()))
    {
        let bad = |m: String| err(d, w.line, w.shape.element_name(), m);
        let shape = wrap_shape(&w.shape).map_err(|m| bad(format!("'{}': {m}", w.name)))?;
        let quadrant = tm::WrapQuadrant::from_opensim(w.quadrant.trim()).ok_or_else(|| {
            bad(format!(
                "'{}': quadrant '{}' is not one of all, +x, -x, +y, -y, +z, -z",
                w.name, w.quadrant
            ))
        })?;
        if !w
            .translation
            .iter()
            .chain(w.xyz_body_rotation.iter())
            .all(|v| v.is_finite())
        {
            return Err(bad(format!(
                "'{}': translation and rotation must be finite",
                w.name
            )));
        }
        mb.add_wrap_object(tm::WrapObjectSpec {
            name: w.name.clone(),
            body: names.of(&w.body),
            body_from_wrap: Transform::from_opensim(w.translation, w.xyz_body_rotation),
            shape,
            quadrant,
            active: w.active,
        });
    }
    Ok(())
}

/// Stage 6: CoordinateCouplerConstraints (one independent coordinate; the scale factor folded
/// into the function).
fn add_couplers(d: &OsimDocument, mb: &mut ModelBuilder) -> Result<(), OsimError> {
    for c in &d.constraints {
        let [ind] = c.independent_coordinate_names.as_slice() else {
            return Err(err(
                d,
                c.line,
                "CoordinateCouplerConstraint",
                format!(
                    "constraint '{}': only one independent coordinate is supported",
                    c.name
                ),
            ));
        };
        let f = function(
            d,
            &c.coupled_coordinates_function,
            c.line,
            &format!("constraint '{}'", c.name),
        )?;
        let f = if c.scale_factor != 1.0 {
            tm::Function::Multiplier {
                scale: c.scale_factor,
                inner: Box::new(f),
            }
        } else {
            f
        };
        mb.add_coupler(
            c.name.clone(),
            ind.clone(),
            c.dependent_coordinate_name.clone(),
            f,
            c.is_enforced,
        );
    }
    Ok(())
}

/// The model's shape of a document wrap object, with OpenSim's checks (cylinder and sphere:
/// radius and length >= 0; ellipsoid: every radius > 0).
fn wrap_shape(s: &doc::WrapShape) -> Result<tm::WrapShape, String> {
    let ok = |v: f64| v.is_finite() && v >= 0.0;
    Ok(match s {
        doc::WrapShape::Cylinder { radius, length } => {
            if !ok(*radius) || !ok(*length) {
                return Err(format!(
                    "radius {radius} and length {length} must be finite and >= 0"
                ));
            }
            tm::WrapShape::Cylinder {
                radius: *radius,
                length: *length,
            }
        }
        doc::WrapShape::Sphere { radius } => {
            if !ok(*radius) {
                return Err(format!("radius {radius} must be finite and >= 0"));
            }
            tm::WrapShape::Sphere { radius: *radius }
        }
        doc::WrapShape::Ellipsoid { dimensions } => {
            if !dimensions.iter().all(|v| v.is_finite() && *v > 0.0) {
                return Err(format!("dimensions {dimensions:?} must be finite and > 0"));
            }
            tm::WrapShape::Ellipsoid {
                radii: Vec3::from(*dimensions),
            }
        }
        doc::WrapShape::Torus {
            inner_radius,
            outer_radius,
        } => tm::WrapShape::Unsupported {
            kind: "WrapTorus".into(),
            dimensions: vec![*inner_radius, *outer_radius],
        },
    })
}
