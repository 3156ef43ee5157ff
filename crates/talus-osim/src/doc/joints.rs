//! Joints, coordinates and spatial transforms, for both document layouts.

use super::tree::Node;

use super::frames::Refs;
use super::function::function_property;
use super::types::{
    Coordinate, Function, Joint, JointFrame, JointType, MotionType, SpatialTransform,
    TRANSFORM_AXIS_NAMES, TransformAxis,
};
use super::xml::{Ctx, Res, child, comp_name, elements, name_of, round6, text};

/// Default axis of each `SpatialTransform` slot (OpenSim's `SpatialTransform` constructor).
const SLOT_AXES: [[f64; 3]; 6] = [
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
];

/// Parse one `<Coordinate>`; the motion type is filled in later from the joint.
pub(crate) fn parse_coordinate(ctx: &mut Ctx, node: Node) -> Res<Coordinate> {
    let name = comp_name(node);
    let motion_type_in_file = match child(node, "motion_type") {
        Some(mt) => match text(mt).to_ascii_lowercase().as_str() {
            "rotational" => Some(MotionType::Rotational),
            "translational" => Some(MotionType::Translational),
            "coupled" => Some(MotionType::Coupled),
            other => {
                let msg = format!(
                    "unknown motion_type '{other}' ignored (OpenSim treats it as undefined)"
                );
                ctx.warn(node, msg);
                None
            }
        },
        None => None,
    };
    let range_node = child(node, "range");
    let range = match range_node {
        Some(r) => ctx.arr_of::<2>(r)?,
        None => [-10.0, 10.0],
    };
    if let Some(r) = range_node
        && range[0] > range[1]
    {
        return Err(ctx.err(
            r,
            format!(
                "range minimum {} is above its maximum {}",
                range[0], range[1]
            ),
        ));
    }
    let prescribed_function = function_property(ctx, node, "prescribed_function", 0)?;
    Ok(Coordinate {
        name,
        motion_type: MotionType::Undefined,
        motion_type_in_file,
        default_value: ctx.f64_or(node, "default_value", 0.0)?,
        default_speed_value: ctx.f64_or(node, "default_speed_value", 0.0)?,
        range,
        clamped: ctx.bool_or(node, "clamped", false)?,
        locked: ctx.bool_or(node, "locked", false)?,
        prescribed: ctx.bool_or(node, "prescribed", false)?,
        prescribed_function,
        line: ctx.line(node),
    })
}

fn default_coordinate(name: String) -> Coordinate {
    Coordinate {
        name,
        motion_type: MotionType::Undefined,
        motion_type_in_file: None,
        default_value: 0.0,
        default_speed_value: 0.0,
        range: [-10.0, 10.0],
        clamped: false,
        locked: false,
        prescribed: false,
        prescribed_function: None,
        line: 0,
    }
}

/// Parse a `<SpatialTransform>` (absent axes get OpenSim's defaults).
pub(crate) fn parse_spatial_transform(ctx: &mut Ctx, joint: Node) -> Res<SpatialTransform> {
    let mut slots: [Option<TransformAxis>; 6] = Default::default();
    if let Some(st) = child(joint, "SpatialTransform") {
        for ax in elements(st) {
            if ax.tag_name() != "TransformAxis" {
                ctx.warn(ax, "unexpected element in SpatialTransform ignored");
                continue;
            }
            let nm = name_of(ax);
            let Some(k) = TRANSFORM_AXIS_NAMES.iter().position(|n| *n == nm) else {
                return Err(ctx.err(
                    ax,
                    format!(
                        "TransformAxis name '{nm}' is not one of rotation1..3, translation1..3"
                    ),
                ));
            };
            if slots[k].is_some() {
                return Err(ctx.err(ax, format!("TransformAxis '{nm}' given twice")));
            }
            let coordinates: Vec<String> = match child(ax, "coordinates") {
                Some(c) => text(c).split_whitespace().map(str::to_string).collect(),
                None => Vec::new(),
            };
            let axis = ctx.geometry_or(ax, "axis", SLOT_AXES[k])?;
            if axis.iter().all(|v| *v == 0.0) || axis.iter().any(|v| !v.is_finite()) {
                let at = child(ax, "axis").unwrap_or(ax);
                return Err(ctx.err(
                    at,
                    format!("TransformAxis '{nm}' has an invalid axis {axis:?}"),
                ));
            }
            let function = match function_property(ctx, ax, "function", 0)? {
                Some(f) => f,
                None => {
                    if !coordinates.is_empty() {
                        ctx.warn(
                            ax,
                            "TransformAxis lists coordinates but has no function; OpenSim uses Constant(0)",
                        );
                    }
                    Function::Constant { value: 0.0 }
                }
            };
            slots[k] = Some(TransformAxis {
                name: nm.to_string(),
                coordinates,
                axis,
                function,
                line: ctx.line(ax),
            });
        }
    } else {
        ctx.warn(
            joint,
            "CustomJoint without SpatialTransform: all six axes are constant zero",
        );
    }
    let axes = std::array::from_fn(|k| {
        slots[k].take().unwrap_or_else(|| TransformAxis {
            name: TRANSFORM_AXIS_NAMES[k].to_string(),
            coordinates: Vec::new(),
            axis: SLOT_AXES[k],
            function: Function::Constant { value: 0.0 },
            line: 0,
        })
    });
    Ok(SpatialTransform { axes })
}

/// Apply OpenSim 4's `CustomJoint::constructCoordinates`: create coordinates the transform uses
/// but the file does not define, reorder to the order of first use, infer motion types.
fn finalize_custom(
    ctx: &mut Ctx,
    joint: Node,
    mut coords: Vec<Coordinate>,
    st: &SpatialTransform,
) -> Res<Vec<Coordinate>> {
    let jname = comp_name(joint);
    let mut used: Vec<&str> = Vec::new();
    for ax in &st.axes {
        for c in &ax.coordinates {
            if !used.contains(&c.as_str()) {
                used.push(c);
            }
        }
    }
    let mut in_order = true;
    let mut found_idx = Vec::new();
    for (i, name) in used.iter().enumerate() {
        match coords.iter().position(|c| c.name == *name) {
            Some(ix) => {
                in_order &= ix == i;
                found_idx.push(ix);
            }
            None => {
                if coords.len() != i {
                    return Err(ctx.err(
                        joint,
                        format!(
                            "CustomJoint '{jname}': transform coordinate '{name}' is not defined and cannot be \
                             created at position {i} (OpenSim 4 rejects this joint)"
                        ),
                    ));
                }
                ctx.warn(
                    joint,
                    format!("coordinate '{name}' used by the SpatialTransform is not defined; created with defaults"),
                );
                coords.push(default_coordinate(name.to_string()));
            }
        }
    }
    if !in_order {
        if found_idx.len() != coords.len() {
            return Err(ctx.err(
                joint,
                format!(
                    "CustomJoint '{jname}': coordinates are not in SpatialTransform order and some are \
                     unused by the transform, so OpenSim 4 cannot reorder them"
                ),
            ));
        }
        let old = coords.clone();
        coords = found_idx.iter().map(|&ix| old[ix].clone()).collect();
        ctx.warn(
            joint,
            "coordinates reordered to their order of use in the SpatialTransform (as OpenSim 4 does)",
        );
    }
    for coord in coords.iter_mut() {
        let mut mt = MotionType::Undefined;
        for (j, ax) in st.axes.iter().enumerate() {
            if !ax.coordinates.contains(&coord.name) {
                continue;
            }
            let pure = matches!(ax.function, Function::Linear { slope, .. } if slope == 1.0 || slope == -1.0);
            if pure {
                mt = if j < 3 {
                    MotionType::Rotational
                } else {
                    MotionType::Translational
                };
            } else if mt == MotionType::Undefined {
                mt = MotionType::Coupled;
            }
        }
        coord.motion_type = mt;
    }
    Ok(coords)
}

/// Check coordinate counts of fixed-structure joints and set their motion types.
fn finalize_fixed(
    ctx: &mut Ctx,
    joint: Node,
    jt: JointType,
    mut coords: Vec<Coordinate>,
) -> Res<Vec<Coordinate>> {
    let types = jt.fixed_motion_types().unwrap_or(&[]);
    let jname = comp_name(joint);
    if coords.is_empty() && !types.is_empty() {
        ctx.warn(
            joint,
            format!(
                "{} defines no coordinates; using OpenSim's default names",
                jt.element_name()
            ),
        );
        coords = (0..types.len())
            .map(|i| default_coordinate(format!("{jname}_coord_{i}")))
            .collect();
    }
    if coords.len() != types.len() {
        return Err(ctx.err(
            joint,
            format!(
                "{} '{jname}' needs {} coordinates, found {}",
                jt.element_name(),
                types.len(),
                coords.len()
            ),
        ));
    }
    for (c, t) in coords.iter_mut().zip(types) {
        c.motion_type = *t;
    }
    Ok(coords)
}

fn check_motion_types(ctx: &mut Ctx, joint: Node, coords: &[Coordinate]) {
    for c in coords {
        if let Some(f) = c.motion_type_in_file
            && f != c.motion_type
        {
            let msg = format!(
                "coordinate '{}' was labeled {:?} but is {:?} based on the joint definition (OpenSim 4 uses the latter)",
                c.name, f, c.motion_type
            );
            ctx.warn(joint, msg);
        }
    }
}

fn joint_type(ctx: &Ctx, node: Node) -> Res<JointType> {
    JointType::from_element_name(node.tag_name()).ok_or_else(|| {
        ctx.err(
            node,
            format!(
                "unsupported joint type '{}' (talus reads WeldJoint, PinJoint, SliderJoint, UniversalJoint, \
                 BallJoint, GimbalJoint, PlanarJoint, FreeJoint, CustomJoint)",
                node.tag_name()
            ),
        )
    })
}

fn joint_name(_ctx: &Ctx, node: Node) -> Res<String> {
    Ok(comp_name(node))
}

fn finish_coords(
    ctx: &mut Ctx,
    node: Node,
    jt: JointType,
    coords: Vec<Coordinate>,
) -> Res<(Vec<Coordinate>, Option<SpatialTransform>)> {
    let (coords, st) = if jt == JointType::Custom {
        let st = parse_spatial_transform(ctx, node)?;
        (finalize_custom(ctx, node, coords, &st)?, Some(st))
    } else {
        if child(node, "SpatialTransform").is_some() {
            ctx.warn(node, "SpatialTransform on a non-custom joint ignored");
        }
        (finalize_fixed(ctx, node, jt, coords)?, None)
    };
    check_motion_types(ctx, node, &coords);
    Ok((coords, st))
}

fn coords_of(ctx: &mut Ctx, node: Node) -> Res<Vec<Coordinate>> {
    let list: Vec<Node> = if let Some(c) = child(node, "coordinates") {
        elements(c).collect()
    } else if let Some(objs) = child(node, "CoordinateSet").and_then(|s| child(s, "objects")) {
        elements(objs).collect()
    } else {
        Vec::new()
    };
    let mut out: Vec<Coordinate> = Vec::new();
    for c in list {
        if c.tag_name() != "Coordinate" {
            return Err(ctx.err(c, "expected <Coordinate>"));
        }
        let coord = parse_coordinate(ctx, c)?;
        if out.iter().any(|o| o.name == coord.name) {
            return Err(ctx.err(
                c,
                format!("coordinate '{}' defined twice in this joint", coord.name),
            ));
        }
        out.push(coord);
    }
    Ok(out)
}

/// A 3.x joint (`<Body><Joint><XJoint>`), converted like OpenSim 4's updater
/// (`Model`, `Joint`, `Coordinate` `updateFromXMLNode` for documents older than 30500).
pub(crate) fn parse_joint_v3(
    ctx: &mut Ctx,
    refs: &Refs,
    node: Node,
    child_body: &str,
) -> Res<Joint> {
    let jt = joint_type(ctx, node)?;
    let name = joint_name(ctx, node)?;
    let pb = ctx.req_child(node, "parent_body")?;
    let parent_body = text(pb);
    if !refs.bodies.contains(&parent_body) {
        return Err(ctx.err(
            pb,
            format!("parent body '{parent_body}' of joint '{name}' does not exist"),
        ));
    }
    // OpenSim writes the four offsets through a default std::ostream (6 significant digits).
    let r6 = |v: [f64; 3]| v.map(round6);
    let parent = JointFrame {
        frame_name: format!("{parent_body}_offset"),
        body: parent_body.clone(),
        translation: r6(ctx.geometry_or(node, "location_in_parent", [0.0; 3])?),
        orientation: r6(ctx.geometry_or(node, "orientation_in_parent", [0.0; 3])?),
    };
    let child = JointFrame {
        frame_name: format!("{child_body}_offset"),
        body: child_body.to_string(),
        translation: r6(ctx.geometry_or(node, "location", [0.0; 3])?),
        orientation: r6(ctx.geometry_or(node, "orientation", [0.0; 3])?),
    };
    let reverse = ctx.bool_or(node, "reverse", false)?;
    let (parent, child) = if reverse {
        ctx.warn(
            node,
            "reversed 3.x joint: parent and child frames swapped, as OpenSim 4's updater does",
        );
        (child, parent)
    } else {
        (parent, child)
    };
    if parent.body == child.body {
        return Err(ctx.err(
            node,
            format!("joint '{name}' connects body '{}' to itself", parent.body),
        ));
    }
    let coords = coords_of(ctx, node)?;
    let (coordinates, spatial_transform) = finish_coords(ctx, node, jt, coords)?;
    Ok(Joint {
        name,
        joint_type: jt,
        parent,
        child,
        coordinates,
        spatial_transform,
        line: ctx.line(node),
    })
}

/// A 4.x joint of the `JointSet` (frames resolved through `refs`).
pub(crate) fn parse_joint_v4(
    ctx: &mut Ctx,
    refs: &Refs,
    node: Node,
    owner: &[String],
) -> Res<Joint> {
    let jt = joint_type(ctx, node)?;
    let name = joint_name(ctx, node)?;
    let frame = |ctx: &mut Ctx, socket: &str, what: &str| -> Res<JointFrame> {
        let s = child(node, socket).ok_or_else(|| {
            ctx.err(
                node,
                format!("joint '{name}' has no <{socket}> ({what} frame missing)"),
            )
        })?;
        let path = text(s);
        if path.is_empty() {
            return Err(ctx.err(s, format!("joint '{name}': empty {what} frame")));
        }
        let r = refs.resolve_frame(ctx, s, owner, &path, 0)?;
        Ok(JointFrame {
            frame_name: r.frame_name,
            body: r.body,
            translation: r.translation,
            orientation: r.orientation,
        })
    };
    let parent = frame(ctx, "socket_parent_frame", "parent")?;
    let child = frame(ctx, "socket_child_frame", "child")?;
    if parent.body == child.body {
        return Err(ctx.err(
            node,
            format!("joint '{name}' connects body '{}' to itself", parent.body),
        ));
    }
    let coords = coords_of(ctx, node)?;
    let (coordinates, spatial_transform) = finish_coords(ctx, node, jt, coords)?;
    Ok(Joint {
        name,
        joint_type: jt,
        parent,
        child,
        coordinates,
        spatial_transform,
        line: ctx.line(node),
    })
}
