//! Wrap objects, markers, constraints, forces and geometry paths.

use super::tree::Node;

use super::frames::{Refs, Resolved, to_body};
use super::function::{function_property, parse_function};
use super::types::{
    BlankevoortLigament, CoordinateCouplerConstraint, CoordinateForce, CoordinateForceParams,
    Force, Function, GeometryPath, Ligament, Marker, MovingAxis, Muscle, PathActuator, PathPoint,
    PathPointKind, PathSpring, PathWrap, PointToPointSpring, PrescribedForce, UnsupportedForce,
    WrapObject, WrapShape,
};
use super::xml::{Ctx, Res, child, comp_name, elements, name_of, set_objects, text};

/// Parse the `WrapObjectSet` of a body (or ground) named `body`.
pub(crate) fn parse_wrap_objects(ctx: &mut Ctx, owner: Node, body: &str) -> Res<Vec<WrapObject>> {
    let mut out = Vec::new();
    for w in set_objects(owner, "WrapObjectSet") {
        let tag = w.tag_name();
        let shape = match tag {
            "WrapCylinder" => WrapShape::Cylinder {
                radius: ctx.f64_or(w, "radius", 1.0)?,
                length: ctx.f64_or(w, "length", 1.0)?,
            },
            "WrapEllipsoid" => WrapShape::Ellipsoid {
                dimensions: ctx.geometry_or(w, "dimensions", [0.05; 3])?,
            },
            "WrapSphere" => WrapShape::Sphere {
                radius: ctx.f64_or(w, "radius", 0.05)?,
            },
            "WrapTorus" => WrapShape::Torus {
                inner_radius: ctx.f64_or(w, "inner_radius", 0.01)?,
                outer_radius: ctx.f64_or(w, "outer_radius", 0.05)?,
            },
            _ => {
                ctx.warn(
                    w,
                    "wrap object type not supported by talus; ignored (paths that name it are \
                     computed without it)",
                );
                continue;
            }
        };
        let name = comp_name(w);
        let wo = WrapObject {
            name,
            body: body.to_string(),
            shape,
            translation: ctx.geometry_or(w, "translation", [0.0; 3])?,
            xyz_body_rotation: ctx.geometry_or(w, "xyz_body_rotation", [0.0; 3])?,
            quadrant: child(w, "quadrant")
                .map(text)
                .unwrap_or_else(|| "Unassigned".to_string()),
            active: ctx.bool_or(w, "active", true)?,
            line: ctx.line(w),
        };
        if matches!(wo.shape, WrapShape::Torus { .. }) {
            ctx.warn(
                w,
                "WrapTorus is not applied by talus: paths that name it are computed without it",
            );
        }
        out.push(wo);
    }
    Ok(out)
}

/// Names of all wrap objects of a `WrapObjectSet`, supported or not.
pub(crate) fn wrap_names(owner: Node) -> Vec<String> {
    set_objects(owner, "WrapObjectSet")
        .into_iter()
        .map(comp_name)
        .collect()
}

/// How frames and coordinates are referenced: 3.x names or 4.x socket paths.
pub(crate) struct Links<'r, 'a, 'input> {
    pub legacy: bool,
    pub version: u32,
    pub refs: &'r Refs<'a, 'input>,
}

impl Links<'_, '_, '_> {
    /// The frame an object is attached to: 3.x `<body>` name, 4.x `<socket_parent_frame>`.
    fn frame(&self, ctx: &Ctx, node: Node, owner: &[String]) -> Res<Resolved> {
        self.frame_of(ctx, node, owner, "body", "socket_parent_frame")
    }

    /// A frame reference: 3.x body name in `legacy_tag`, 4.x socket path in `socket_tag`.
    fn frame_of(
        &self,
        ctx: &Ctx,
        node: Node,
        owner: &[String],
        legacy_tag: &str,
        socket_tag: &str,
    ) -> Res<Resolved> {
        if self.legacy {
            // Some files labelled 3.x were written by OpenSim 4 (socket paths, no <body>);
            // OpenSim reads the socket then, and so do we (by the path's last element).
            let (b, body) = match (child(node, legacy_tag), child(node, socket_tag)) {
                (None, Some(s)) => {
                    let t = text(s);
                    let last = t.rsplit('/').next().unwrap_or("").to_string();
                    (s, last)
                }
                _ => {
                    let b = ctx.req_child(node, legacy_tag)?;
                    (b, text(b))
                }
            };
            if !self.refs.bodies.contains(&body) {
                return Err(ctx.err(b, format!("body '{body}' does not exist in the model")));
            }
            Ok(Resolved {
                frame_name: body.clone(),
                body,
                translation: [0.0; 3],
                orientation: [0.0; 3],
                rot: super::frames::IDENTITY,
                is_body: true,
            })
        } else {
            let s = ctx.req_child(node, socket_tag)?;
            let path = text(s);
            self.refs.resolve_frame(ctx, s, owner, &path, 0)
        }
    }

    /// A coordinate reference: 3.x name in `legacy_tag`, 4.x socket path in `socket_tag`.
    /// `Ok(None)` when absent or empty.
    fn coordinate(
        &self,
        ctx: &Ctx,
        node: Node,
        owner: &[String],
        legacy_tags: &[&str],
        socket_tag: &str,
    ) -> Res<Option<String>> {
        if self.legacy {
            for tag in legacy_tags {
                if let Some(c) = child(node, tag) {
                    let name = text(c);
                    if name.is_empty() {
                        return Ok(None);
                    }
                    if !self.refs.coord_names.contains(&name) {
                        return Err(ctx.err(
                            c,
                            format!("coordinate '{name}' does not exist in the model"),
                        ));
                    }
                    return Ok(Some(name));
                }
            }
            Ok(None)
        } else {
            match child(node, socket_tag) {
                Some(c) => {
                    let path = text(c);
                    if path.is_empty() {
                        return Ok(None);
                    }
                    self.refs.resolve_coordinate(ctx, c, owner, &path).map(Some)
                }
                None => Ok(None),
            }
        }
    }
}

/// Parse a `<Marker>`.
pub(crate) fn parse_marker(
    ctx: &mut Ctx,
    links: &Links,
    node: Node,
    set_name: &str,
) -> Res<Marker> {
    let name = comp_name(node);
    let owner = vec![set_name.to_string(), name.clone()];
    let frame = links.frame(ctx, node, &owner)?;
    let loc = ctx.geometry_or(node, "location", [0.0; 3])?;
    Ok(Marker {
        location: to_body(&frame, loc),
        body: frame.body,
        fixed: ctx.bool_or(node, "fixed", false)?,
        line: ctx.line(node),
        name,
    })
}

/// Parse a `<CoordinateCouplerConstraint>`.
pub(crate) fn parse_coupler(
    ctx: &mut Ctx,
    links: &Links,
    node: Node,
) -> Res<CoordinateCouplerConstraint> {
    let name = comp_name(node);
    let is_enforced = match child(node, "isEnforced") {
        Some(e) => ctx.bool_of(e)?,
        None => match child(node, "isDisabled") {
            Some(d) => !ctx.bool_of(d)?,
            None => true,
        },
    };
    let ind = ctx.req_child(node, "independent_coordinate_names")?;
    let independent: Vec<String> = text(ind).split_whitespace().map(str::to_string).collect();
    if independent.is_empty() {
        return Err(ctx.err(ind, "no independent coordinate named"));
    }
    let dep = ctx.req_child(node, "dependent_coordinate_name")?;
    let dependent = text(dep);
    for (n, at) in independent
        .iter()
        .map(|n| (n, ind))
        .chain(std::iter::once((&dependent, dep)))
    {
        if !links.refs.coord_names.contains(n) {
            return Err(ctx.err(at, format!("coordinate '{n}' does not exist in the model")));
        }
    }
    let f = function_property(ctx, node, "coupled_coordinates_function", 0)?
        .ok_or_else(|| ctx.err(node, "missing <coupled_coordinates_function>"))?;
    Ok(CoordinateCouplerConstraint {
        name,
        is_enforced,
        independent_coordinate_names: independent,
        dependent_coordinate_name: dependent,
        coupled_coordinates_function: f,
        scale_factor: ctx.f64_or(node, "scale_factor", 1.0)?,
        line: ctx.line(node),
    })
}

fn applies_force(ctx: &Ctx, node: Node) -> Res<bool> {
    match child(node, "appliesForce") {
        Some(e) => ctx.bool_of(e),
        None => match child(node, "isDisabled") {
            Some(d) => Ok(!ctx.bool_of(d)?),
            None => Ok(true),
        },
    }
}

/// Whether a model component's element names a force (OpenSim's force classes: muscles,
/// ligaments, springs, actuators and every `...Force`), read wherever it is declared.
pub(crate) fn is_force_tag(tag: &str) -> bool {
    tag.contains("Muscle")
        || ["Force", "Actuator", "Ligament", "Spring"]
            .iter()
            .any(|end| tag.ends_with(end))
}

/// Parse one force, owned by the component at `owner` (`["forceset"]` for the `ForceSet`'s,
/// empty for the model's `<components>`, the owners' names for nested ones).
pub(crate) fn parse_force(
    ctx: &mut Ctx,
    links: &Links,
    node: Node,
    owner: &[String],
) -> Res<Force> {
    let tag = node.tag_name();
    let name = comp_name(node);
    if matches!(
        tag,
        "SpringGeneralizedForce" | "CoordinateLimitForce" | "ExpressionBasedCoordinateForce"
    ) {
        return parse_coordinate_force(ctx, links, node);
    }
    if tag == "PointToPointSpring" {
        return parse_point_spring(ctx, links, node, owner);
    }
    if tag == "PrescribedForce" {
        return parse_prescribed(ctx, links, node, owner);
    }
    let is_path_force = tag.contains("Muscle")
        || matches!(
            tag,
            "Ligament" | "Blankevoort1991Ligament" | "PathActuator" | "PathSpring"
        );
    if !is_path_force {
        ctx.warn(node, "force type not modelled by talus; ignored");
        return Ok(Force::Unsupported(UnsupportedForce {
            force_type: tag.to_string(),
            name,
            line: ctx.line(node),
        }));
    }
    if let Some(other) = elements(node).find(|c| {
        c.tag_name().ends_with("Path")
            && c.tag_name() != "GeometryPath"
            && (name_of(*c) == "path" || c.tag_name() == "FunctionBasedPath")
    }) {
        ctx.warn(
            other,
            format!(
                "{} paths are not supported; force '{name}' ignored",
                other.tag_name()
            ),
        );
        return Ok(Force::Unsupported(UnsupportedForce {
            force_type: tag.to_string(),
            name,
            line: ctx.line(node),
        }));
    }
    let mut own = owner.to_vec();
    own.push(name.clone());
    let path = parse_path(ctx, links, node, &own)?;
    let line = ctx.line(node);
    let applies = applies_force(ctx, node)?;
    Ok(match tag {
        "Ligament" => {
            let curve = match function_property(ctx, node, "force_length_curve", 0)? {
                Some(f) => f,
                None => {
                    ctx.warn(
                        node,
                        "no force_length_curve; OpenSim's default Ligament curve used",
                    );
                    default_ligament_curve()
                }
            };
            Force::Ligament(Ligament {
                name,
                applies_force: applies,
                path,
                resting_length: ctx.f64_or(node, "resting_length", 0.0)?,
                pcsa_force: ctx.f64_or(node, "pcsa_force", 0.0)?,
                force_length_curve: curve,
                line,
            })
        }
        "Blankevoort1991Ligament" => {
            let k = ctx.f64_or(node, "linear_stiffness", 1.0)?;
            let eps_t = ctx.f64_or(node, "transition_strain", 0.06)?;
            let slack = ctx.f64_or(node, "slack_length", 0.0)?;
            if !(k >= 0.0 && k.is_finite() && eps_t > 0.0 && eps_t.is_finite()) {
                return Err(ctx.err(
                    node,
                    format!(
                        "Blankevoort1991Ligament '{name}': linear_stiffness must be >= 0 and transition_strain > 0 (got {k} and {eps_t})"
                    ),
                ));
            }
            if !(slack > 0.0 && slack.is_finite()) {
                return Err(ctx.err(
                    node,
                    format!(
                        "Blankevoort1991Ligament '{name}': slack_length must be a positive length in m (got {slack})"
                    ),
                ));
            }
            Force::Blankevoort(BlankevoortLigament {
                name,
                applies_force: applies,
                path,
                linear_stiffness: k,
                transition_strain: eps_t,
                damping_coefficient: ctx.f64_or(node, "damping_coefficient", 0.003)?,
                slack_length: slack,
                line,
            })
        }
        "PathActuator" => Force::PathActuator(PathActuator {
            name,
            applies_force: applies,
            path,
            optimal_force: ctx.f64_or(node, "optimal_force", 1.0)?,
            min_control: ctx.f64_or(node, "min_control", f64::NEG_INFINITY)?,
            max_control: ctx.f64_or(node, "max_control", f64::INFINITY)?,
            line,
        }),
        "PathSpring" => Force::PathSpring(PathSpring {
            name,
            applies_force: applies,
            path,
            resting_length: ctx.f64_or(node, "resting_length", f64::NAN)?,
            stiffness: ctx.f64_or(node, "stiffness", f64::NAN)?,
            dissipation: ctx.f64_or(node, "dissipation", f64::NAN)?,
            line,
        }),
        _ => Force::Muscle(parse_muscle(ctx, node, name, applies, path, links.version)?),
    })
}

/// A `SpringGeneralizedForce`, `CoordinateLimitForce` or `ExpressionBasedCoordinateForce`
/// (its coordinate must exist; an expression talus cannot read is an error at the element).
fn parse_coordinate_force(ctx: &mut Ctx, links: &Links, node: Node) -> Res<Force> {
    let name = comp_name(node);
    let c = ctx.req_child(node, "coordinate")?;
    let coordinate = text(c);
    if !links.refs.coord_names.contains(&coordinate) {
        return Err(ctx.err(
            c,
            format!("coordinate '{coordinate}' does not exist in the model"),
        ));
    }
    let params = if node.tag_name() == "ExpressionBasedCoordinateForce" {
        let expression = child(node, "expression").map_or("0.0".to_string(), text);
        if let Err(e) = talus_model::expression::Expr::parse(&expression) {
            return Err(ctx.err(
                node,
                format!("{name}: expression '{expression}' not read: {e}"),
            ));
        }
        CoordinateForceParams::Expression { expression }
    } else if node.tag_name() == "SpringGeneralizedForce" {
        CoordinateForceParams::Spring {
            stiffness: ctx.f64_or(node, "stiffness", 0.0)?,
            rest_length: ctx.f64_or(node, "rest_length", 0.0)?,
            viscosity: ctx.f64_or(node, "viscosity", 0.0)?,
        }
    } else {
        CoordinateForceParams::Limit {
            upper_stiffness: ctx.f64_or(node, "upper_stiffness", 1.0)?,
            upper_limit: ctx.f64_or(node, "upper_limit", 0.0)?,
            lower_stiffness: ctx.f64_or(node, "lower_stiffness", 1.0)?,
            lower_limit: ctx.f64_or(node, "lower_limit", 0.0)?,
            damping: ctx.f64_or(node, "damping", 0.001)?,
            transition: ctx.f64_or(node, "transition", 0.1)?,
        }
    };
    Ok(Force::Coordinate(CoordinateForce {
        applies_force: applies_force(ctx, node)?,
        coordinate,
        params,
        line: ctx.line(node),
        name,
    }))
}

/// A `PointToPointSpring`: its points expressed in their bodies (3.x `body1`/`body2`, 4.x
/// `socket_body1`/`socket_body2`, which may name offset frames).
fn parse_point_spring(ctx: &mut Ctx, links: &Links, node: Node, owner: &[String]) -> Res<Force> {
    let name = comp_name(node);
    let mut own = owner.to_vec();
    own.push(name.clone());
    let f1 = links.frame_of(ctx, node, &own, "body1", "socket_body1")?;
    let f2 = links.frame_of(ctx, node, &own, "body2", "socket_body2")?;
    let point1 = to_body(&f1, ctx.geometry_or(node, "point1", [0.0; 3])?);
    let point2 = to_body(&f2, ctx.geometry_or(node, "point2", [0.0; 3])?);
    Ok(Force::PointSpring(PointToPointSpring {
        applies_force: applies_force(ctx, node)?,
        body1: f1.body,
        point1,
        body2: f2.body,
        point2,
        stiffness: ctx.f64_or(node, "stiffness", 1.0)?,
        rest_length: ctx.f64_or(node, "rest_length", 0.0)?,
        line: ctx.line(node),
        name,
    }))
}

/// A `PrescribedForce` (its frame `socket_frame`, 3.x `body`).
fn parse_prescribed(ctx: &mut Ctx, links: &Links, node: Node, owner: &[String]) -> Res<Force> {
    let name = comp_name(node);
    let mut own = owner.to_vec();
    own.push(name.clone());
    let frame = links.frame_of(ctx, node, &own, "body", "socket_frame")?;
    let set = |ctx: &mut Ctx, prop: &str| -> Res<Option<[Function; 3]>> {
        let holder = elements(node).find(|c| {
            c.tag_name() == prop || (c.tag_name() == "FunctionSet" && name_of(*c) == prop)
        });
        let Some(objs) = holder.and_then(|h| child(h, "objects")) else {
            return Ok(None);
        };
        let fs: Vec<Function> = elements(objs)
            .map(|f| parse_function(ctx, f, 0))
            .collect::<Res<_>>()?;
        Ok(fs.try_into().ok())
    };
    let force = set(ctx, "forceFunctions")?;
    let point = set(ctx, "pointFunctions")?;
    let torque = set(ctx, "torqueFunctions")?;
    let origin = if frame.is_body {
        [0.0; 3]
    } else {
        frame.translation
    };
    Ok(Force::Prescribed(Box::new(PrescribedForce {
        applies_force: applies_force(ctx, node)?,
        body: frame.body.clone(),
        frame_translation: origin,
        frame_orientation: if frame.is_body {
            [0.0; 3]
        } else {
            super::frames::euler_xyz(&frame.rot)
        },
        point_is_global: ctx.bool_or(node, "pointIsGlobal", false)?,
        force_is_global: ctx.bool_or(node, "forceIsGlobal", true)?,
        force,
        point,
        torque,
        line: ctx.line(node),
        name,
    })))
}

fn parse_muscle(
    ctx: &mut Ctx,
    node: Node,
    name: String,
    applies_force: bool,
    path: GeometryPath,
    version: u32,
) -> Res<Muscle> {
    let pennation = match child(node, "pennation_angle_at_optimal") {
        Some(p) => ctx.f64_of(p)?,
        None => ctx.f64_or(node, "pennation_angle", 0.0)?,
    };
    let mut min_control = child(node, "min_control")
        .map(|n| ctx.f64_of(n))
        .transpose()?;
    let mut max_control = child(node, "max_control")
        .map(|n| ctx.f64_of(n))
        .transpose()?;
    if version < 30513 {
        // OpenSim drops these likely-mistaken values so the muscle type's defaults apply.
        if min_control == Some(0.0) {
            min_control = None;
        }
        if max_control == Some(1.0) {
            max_control = None;
        }
    }
    const KNOWN: [&str; 12] = [
        "GeometryPath",
        "appliesForce",
        "isDisabled",
        "max_isometric_force",
        "optimal_fiber_length",
        "tendon_slack_length",
        "pennation_angle_at_optimal",
        "pennation_angle",
        "max_contraction_velocity",
        "min_control",
        "max_control",
        "MusclePointSet",
    ];
    let mut other = Vec::new();
    for c in elements(node) {
        let t = c.tag_name();
        if KNOWN.contains(&t) || t == "MuscleWrapSet" {
            continue;
        }
        if elements(c).next().is_some() {
            ctx.warn(
                c,
                format!("muscle '{name}': structured parameter <{t}> not read"),
            );
            continue;
        }
        other.push((t.to_string(), text(c)));
    }
    Ok(Muscle {
        muscle_type: node.tag_name().to_string(),
        applies_force,
        path,
        max_isometric_force: ctx.f64_or(node, "max_isometric_force", 1000.0)?,
        optimal_fiber_length: ctx.f64_or(node, "optimal_fiber_length", 0.1)?,
        tendon_slack_length: ctx.f64_or(node, "tendon_slack_length", 0.2)?,
        pennation_angle_at_optimal: pennation,
        max_contraction_velocity: ctx.f64_or(node, "max_contraction_velocity", 10.0)?,
        min_control,
        max_control,
        other_parameters: other,
        line: ctx.line(node),
        name,
    })
}

/// OpenSim's default `Ligament` force–length curve (Ligament.cpp `constructProperties`).
fn default_ligament_curve() -> Function {
    Function::SimmSpline {
        x: vec![
            -5.0, 0.998, 0.999, 1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.601, 1.602, 5.0,
        ],
        y: vec![
            0.0, 0.0, 0.0, 0.0, 0.035, 0.12, 0.26, 0.55, 1.17, 2.0, 2.0, 2.0, 2.0,
        ],
    }
}

/// The `GeometryPath` of a path force (2.x `MusclePointSet`/`MuscleWrapSet` layouts accepted).
fn parse_path(ctx: &mut Ctx, links: &Links, force: Node, owner: &[String]) -> Res<GeometryPath> {
    let fname = comp_name(force);
    let gp = child(force, "GeometryPath");
    let holder = gp.unwrap_or(force);
    let points_set = child(holder, "PathPointSet").or_else(|| child(holder, "MusclePointSet"));
    if gp.is_none() && points_set.is_none() {
        return Err(ctx.err(force, format!("force '{fname}' has no <GeometryPath>")));
    }
    let path_name = gp
        .map(name_of)
        .filter(|n| !n.is_empty())
        // OpenSim names the path `path` from 40500 on, `geometrypath` before.
        .unwrap_or(if links.version >= 40500 {
            "path"
        } else {
            "geometrypath"
        })
        .to_string();
    let mut own = owner.to_vec();
    own.push(path_name);
    let mut points = Vec::new();
    if let Some(objs) = points_set.and_then(|s| child(s, "objects")) {
        for p in elements(objs) {
            points.push(parse_path_point(ctx, links, p, &own)?);
        }
    }
    if points.len() < 2 {
        return Err(ctx.err(
            holder,
            format!(
                "path of '{fname}' has {} path point(s); at least 2 are needed",
                points.len()
            ),
        ));
    }
    let mut wraps = Vec::new();
    let wrap_set = child(holder, "PathWrapSet").or_else(|| child(holder, "MuscleWrapSet"));
    if let Some(objs) = wrap_set.and_then(|s| child(s, "objects")) {
        for w in elements(objs) {
            if w.tag_name() != "PathWrap" {
                return Err(ctx.err(w, "expected <PathWrap>"));
            }
            let wo = ctx.req_child(w, "wrap_object")?;
            let wrap_object = text(wo);
            if !links.refs.wrap_names.contains(&wrap_object) {
                return Err(ctx.err(
                    wo,
                    format!("wrap object '{wrap_object}' does not exist in the model"),
                ));
            }
            let range = match child(w, "range") {
                Some(r) => {
                    let v = ctx.arr_of::<2>(r)?;
                    if v.iter().any(|x| x.fract() != 0.0 || x.abs() > 1e6) {
                        return Err(ctx.err(r, "PathWrap range must be two integers"));
                    }
                    [v[0] as i32, v[1] as i32]
                }
                None => [-1, -1],
            };
            wraps.push(PathWrap {
                wrap_object,
                method: child(w, "method")
                    .map(text)
                    .unwrap_or_else(|| "hybrid".to_string()),
                range,
                line: ctx.line(w),
            });
        }
    }
    Ok(GeometryPath {
        points,
        wraps,
        line: ctx.line(holder),
    })
}

fn parse_path_point(ctx: &mut Ctx, links: &Links, node: Node, owner: &[String]) -> Res<PathPoint> {
    let tag = node.tag_name();
    let name = comp_name(node);
    let mut own = owner.to_vec();
    own.push(name.clone());
    let frame = links.frame(ctx, node, &own)?;
    let kind = match tag {
        "PathPoint" => PathPointKind::Fixed {
            location: to_body(&frame, ctx.geometry_or(node, "location", [0.0; 3])?),
        },
        "ConditionalPathPoint" => {
            let coordinate = links
                .coordinate(
                    ctx,
                    node,
                    &own,
                    &["coordinate", "coordinates"],
                    "socket_coordinate",
                )?
                .ok_or_else(|| ctx.err(node, "ConditionalPathPoint without a coordinate"))?;
            PathPointKind::Conditional {
                location: to_body(&frame, ctx.geometry_or(node, "location", [0.0; 3])?),
                coordinate,
                range: ctx.arr_or::<2>(node, "range", [0.0, 0.0])?,
            }
        }
        "MovingPathPoint" => {
            if !frame.is_body {
                return Err(ctx.err(
                    node,
                    "MovingPathPoint on an offset frame is not supported (its functions are in that frame)",
                ));
            }
            let axis = |a: &str| -> Res<MovingAxis> {
                let coordinate = links.coordinate(
                    ctx,
                    node,
                    &own,
                    &[&format!("{a}_coordinate")],
                    &format!("socket_{a}_coordinate"),
                )?;
                let location = function_property(ctx, node, &format!("{a}_location"), 0)?
                    .unwrap_or(Function::Constant { value: 0.0 });
                Ok(MovingAxis {
                    coordinate,
                    location,
                })
            };
            let x = axis("x")?;
            let y = axis("y")?;
            let z = axis("z")?;
            PathPointKind::Moving { x, y, z }
        }
        other => {
            return Err(ctx.err(
                node,
                format!("unknown path point type '{other}' (expected PathPoint, ConditionalPathPoint or MovingPathPoint)"),
            ));
        }
    };
    Ok(PathPoint {
        name,
        body: frame.body,
        kind,
        line: ctx.line(node),
    })
}
