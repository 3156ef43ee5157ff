//! Typed reading of OpenSim `.osim` model documents.
//!
//! [`OsimDocument::from_str`] / [`OsimDocument::read`] parse an OpenSim 3.x document
//! (`Version` 20000..30499: joints nested in bodies as `<Body><Joint><CustomJoint>`, `parent_body`,
//! `location_in_parent`, ...) or an OpenSim 4.x document (`Version` ≥ 30500, normally
//! 40000..40600: `<JointSet>`, sockets naming `PhysicalOffsetFrame`s, `Ground`) into ONE
//! representation with OpenSim 4 semantics.
//!
//! 3.x documents are converted the way OpenSim 4's XML updater does (opensim-core
//! `Model::updateFromXMLNode`, `Joint::updateFromXMLNode`, `Body::updateFromXMLNode`,
//! `Coordinate`, `Force`, `Constraint`, `Muscle`, `PathPoint` updaters):
//! * the body named `ground` becomes [`Ground`]; each other body's joint goes to the joint list,
//!   with that body as child;
//! * `location_in_parent`/`orientation_in_parent` become the parent offset frame
//!   `<parent>_offset`, `location`/`orientation` the child offset frame `<child>_offset`; OpenSim
//!   writes these through a default `std::ostream`, so each value is rounded to 6 significant
//!   digits, and so is each `inertia_xx`..`inertia_yz` (missing diagonal terms are 1);
//! * `<reverse>true</reverse>` swaps parent and child frames (offsets included);
//! * `motion_type` is kept only as [`Coordinate::motion_type_in_file`]; the motion type used is
//!   inferred from the joint, as OpenSim 4 does;
//! * `isDisabled` becomes `appliesForce`/`isEnforced` negated; a muscle's `min_control` of 0 and
//!   `max_control` of 1 are dropped (documents older than 30513).
//!
//! For a `CustomJoint` (either version) the coordinates are put in the order in which the
//! spatial transform first uses them, coordinates used but not defined are created with
//! OpenSim's defaults, and a `TransformAxis` without a function is `Constant(0)` (OpenSim's
//! property default, also for an axis with an empty coordinate list).
//!
//! Anything talus does not model (wrap types other than cylinder, sphere and ellipsoid,
//! unsupported forces and constraints, controllers, probes, contact geometry, other
//! components) produces a [`Warning`]; display geometry is ignored silently. Malformed required data is an [`OsimError`] naming file, line, column and
//! element. Parsing never panics.

mod forces;
mod frames;
mod function;
mod joints;
pub(crate) mod tree;
mod types;
pub(crate) mod xml;

pub use types::*;

use std::collections::HashSet;
use std::path::Path;

use forces::{
    Links, is_force_tag, parse_coupler, parse_force, parse_marker, parse_wrap_objects, wrap_names,
};
use frames::{FrameEntry, Refs};
use joints::{parse_joint_v3, parse_joint_v4};
use tree::Node;
use xml::{Ctx, Res, child, comp_name, elements, name_of, round6, set_objects, text};

impl OsimDocument {
    /// Parse the text of an `.osim` file. `display_path` names the file in errors and warnings.
    ///
    /// # Errors
    /// [`OsimError`] for malformed XML, an unsupported document version, an unknown joint,
    /// function or path point type, a non-number where a number is required, or a reference to
    /// a body, frame, coordinate or wrap object that does not exist.
    pub fn from_str(text: &str, display_path: &str) -> Result<OsimDocument, OsimError> {
        // OpenSim writes some element names with "::" (e.g.
        // `HuntCrossleyForce::ContactParametersSet`), which XML parsers reject; replace it by
        // "__" (same length, so positions stay right).
        let cleaned;
        let text = if text.contains("::") {
            cleaned = sanitize_tag_names(text);
            cleaned.as_str()
        } else {
            text
        };
        let (doc, line_starts) = xml::parse_tree(text, display_path)?;
        let mut ctx = Ctx {
            doc: &doc,
            path: display_path,
            warnings: Vec::new(),
            line_starts,
        };
        let mut out = parse_document(&mut ctx)?;
        out.warnings = std::mem::take(&mut ctx.warnings);
        Ok(out)
    }

    /// Read and parse an `.osim` file (the path is shown as given in messages).
    ///
    /// # Errors
    /// [`OsimError`] with line 0 when the file cannot be read, otherwise as
    /// [`OsimDocument::from_str`].
    pub fn read(path: impl AsRef<Path>) -> Result<OsimDocument, OsimError> {
        let path = path.as_ref();
        let display = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| OsimError {
            path: display.clone(),
            line: 0,
            column: 0,
            element: String::new(),
            message: format!("cannot read file: {e}"),
        })?;
        match String::from_utf8(bytes) {
            Ok(text) => OsimDocument::from_str(&text, &display),
            Err(e) => {
                // Older OpenSim files are sometimes Latin-1 (accented author names): every byte
                // is then one character.
                let upto = &e.as_bytes()[..e.utf8_error().valid_up_to()];
                let line = 1 + upto.iter().filter(|b| **b == b'\n').count() as u32;
                let text: String = e.as_bytes().iter().map(|&b| b as char).collect();
                let mut doc = OsimDocument::from_str(&text, &display)?;
                doc.warnings.push(Warning {
                    element_type: String::new(),
                    name: String::new(),
                    line,
                    message: "file is not valid UTF-8; read as Latin-1".to_string(),
                });
                Ok(doc)
            }
        }
    }

    /// The body called `name` (ground is not a body; see [`OsimDocument::ground`]).
    pub fn body(&self, name: &str) -> Option<&Body> {
        self.bodies.iter().find(|b| b.name == name)
    }

    /// The joint called `name`.
    pub fn joint(&self, name: &str) -> Option<&Joint> {
        self.joints.iter().find(|j| j.name == name)
    }

    /// All coordinates, joint by joint in joint order.
    pub fn coordinates(&self) -> impl Iterator<Item = &Coordinate> {
        self.joints.iter().flat_map(|j| j.coordinates.iter())
    }

    /// The coordinate called `name`.
    pub fn coordinate(&self, name: &str) -> Option<&Coordinate> {
        self.coordinates().find(|c| c.name == name)
    }

    /// The force called `name`.
    pub fn force(&self, name: &str) -> Option<&Force> {
        self.forces.iter().find(|f| f.name() == name)
    }

    /// The marker called `name`.
    pub fn marker(&self, name: &str) -> Option<&Marker> {
        self.markers.iter().find(|m| m.name == name)
    }

    /// All wrap objects: ground's, then each body's.
    pub fn wrap_objects(&self) -> impl Iterator<Item = &WrapObject> {
        self.ground
            .wrap_objects
            .iter()
            .chain(self.bodies.iter().flat_map(|b| b.wrap_objects.iter()))
    }
}

/// Replace "::" inside element names (after `<` or `</`) by "__".
fn sanitize_tag_names(text: &str) -> String {
    let mut out = Vec::with_capacity(text.len());
    let b = text.as_bytes();
    let mut i = 0;
    while i < b.len() {
        out.push(b[i]);
        if b[i] == b'<' {
            let mut k = i + 1;
            if k < b.len() && b[k] == b'/' {
                out.push(b'/');
                k += 1;
            }
            while k < b.len()
                && (b[k].is_ascii_alphanumeric() || matches!(b[k], b'_' | b'-' | b'.' | b':'))
            {
                if b[k] == b':' && k + 1 < b.len() && b[k + 1] == b':' {
                    out.extend_from_slice(b"__");
                    k += 2;
                } else {
                    out.push(b[k]);
                    k += 1;
                }
            }
            i = k;
            continue;
        }
        i += 1;
    }
    // Only ASCII bytes were replaced by ASCII bytes, so the result is still UTF-8.
    String::from_utf8(out).unwrap_or_else(|_| text.to_string())
}

fn set_name(node: Option<Node>, default: &str) -> String {
    node.map(name_of)
        .filter(|n| !n.is_empty())
        .unwrap_or(default)
        .to_string()
}

fn opt_text(node: Node, tag: &str) -> Option<String> {
    child(node, tag).map(text)
}

fn parse_body(ctx: &mut Ctx, node: Node, legacy: bool) -> Res<Body> {
    let name = comp_name(node);
    let mass_node = ctx.req_child(node, "mass")?;
    let mass = ctx.f64_of(mass_node)?;
    if !mass.is_finite() || mass < 0.0 {
        return Err(ctx.err(
            mass_node,
            format!("mass of body '{name}' must be finite and >= 0, found {mass}"),
        ));
    }
    let inertia = if legacy {
        const TAGS: [&str; 6] = [
            "inertia_xx",
            "inertia_yy",
            "inertia_zz",
            "inertia_xy",
            "inertia_xz",
            "inertia_yz",
        ];
        const DEFAULTS: [f64; 6] = [1.0, 1.0, 1.0, 0.0, 0.0, 0.0];
        let mut v = [0.0; 6];
        for i in 0..6 {
            v[i] = round6(ctx.f64_or(node, TAGS[i], DEFAULTS[i])?);
        }
        v
    } else {
        ctx.arr_or::<6>(node, "inertia", [0.0; 6])?
    };
    if let Some(bad) = inertia.iter().find(|v| !v.is_finite()) {
        return Err(ctx.err(
            node,
            format!("inertia of body '{name}' has a non-finite value {bad}"),
        ));
    }
    let wrap_objects = parse_wrap_objects(ctx, node, &name)?;
    Ok(Body {
        mass,
        mass_center: ctx.geometry_or(node, "mass_center", [0.0; 3])?,
        inertia,
        wrap_objects,
        line: ctx.line(node),
        name,
    })
}

fn parse_document<'a, 'input>(ctx: &mut Ctx<'a, 'input>) -> Res<OsimDocument> {
    let root = ctx.doc.root_element();
    let version = document_version(ctx, root)?;
    let model = ctx.req_child(root, "Model")?;
    let legacy = version < 30500;
    if (30500..40000).contains(&version) {
        ctx.warn(
            root,
            format!("development document version {version}; read with OpenSim 4.0 rules"),
        );
    }
    let gravity = ctx.geometry_or(model, "gravity", [0.0, -9.80665, 0.0])?;

    let mut refs = Refs::default();
    let comps = model_components(model, legacy);
    let mut read = read_body_set(ctx, &mut refs, model, legacy)?;
    if !legacy {
        add_v4_ground_and_bodies(ctx, &mut refs, model, &comps, &mut read)?;
    }
    refs.bodies.insert(read.ground.name.clone());
    refs.bodies
        .extend(read.bodies.iter().map(|b| b.name.clone()));

    let jointset_name = set_name(child(model, "JointSet"), "jointset");
    let (joints, joint_elems) = if legacy {
        read_joints_v3(ctx, &refs, model, &read, &jointset_name)?
    } else {
        add_v4_offset_frames(ctx, &mut refs, model, &comps, &jointset_name)?;
        read_joints_v4(ctx, &refs, model, &comps, &jointset_name)?
    };
    check_joint_tree(ctx, &mut refs, legacy, &joints, &joint_elems, &read)?;

    let links = Links {
        legacy,
        version,
        refs: &refs,
    };
    let markers = read_markers(ctx, &links, model)?;
    let constraints = read_constraints(ctx, &links, model)?;
    let force_set_len = set_objects(model, "ForceSet").len();
    let forces = read_forces(ctx, &links, model, &comps)?;
    warn_unused_sets(ctx, model);

    Ok(OsimDocument {
        display_path: ctx.path.to_string(),
        version,
        legacy_layout: legacy,
        name: name_of(model).to_string(),
        credits: opt_text(model, "credits"),
        publications: opt_text(model, "publications"),
        length_units: opt_text(model, "length_units"),
        force_units: opt_text(model, "force_units"),
        gravity,
        ground: read.ground,
        bodies: read.bodies,
        joints,
        markers,
        constraints,
        forces,
        force_set_len,
        warnings: Vec::new(),
    })
}

/// The `Version` of the `<OpenSimDocument>` root: an integer, 20000 (OpenSim 2.0) or later.
fn document_version(ctx: &Ctx, root: Node) -> Res<u32> {
    if root.tag_name() != "OpenSimDocument" {
        return Err(ctx.err(
            root,
            format!(
                "expected <OpenSimDocument> as root element, found <{}>",
                root.tag_name()
            ),
        ));
    }
    let version: u32 = match root.attribute("Version") {
        Some(v) => v
            .trim()
            .parse()
            .map_err(|_| ctx.err(root, format!("Version attribute '{v}' is not an integer")))?,
        None => {
            return Err(ctx.err(
                root,
                "missing Version attribute (pre-1.6 documents are not supported)",
            ));
        }
    };
    if version < 20000 {
        return Err(ctx.err(
            root,
            format!("document version {version} predates OpenSim 2.0; not supported"),
        ));
    }
    Ok(version)
}

/// The elements of the model's `<components>` list (OpenSim 4 models may hold bodies, joints
/// and frames there); none in a 3.x document.
fn model_components<'a, 'input>(model: Node<'a, 'input>, legacy: bool) -> Vec<Node<'a, 'input>> {
    if legacy {
        Vec::new()
    } else {
        child(model, "components")
            .map(|c| elements(c).collect())
            .unwrap_or_default()
    }
}

/// Ground and the bodies read so far, each body with its element.
struct BodiesRead<'a, 'input> {
    ground: Ground,
    bodies: Vec<Body>,
    nodes: Vec<Node<'a, 'input>>,
}

/// The `BodySet`: its bodies in file order (3.x: the first body named `ground` becomes ground),
/// their wrap object names registered.
fn read_body_set<'a, 'input>(
    ctx: &mut Ctx<'a, 'input>,
    refs: &mut Refs<'a, 'input>,
    model: Node<'a, 'input>,
    legacy: bool,
) -> Res<BodiesRead<'a, 'input>> {
    let mut read = BodiesRead {
        ground: Ground {
            name: "ground".to_string(),
            wrap_objects: Vec::new(),
        },
        bodies: Vec::new(),
        nodes: Vec::new(),
    };
    let mut ground_taken = false;
    for b in set_objects(model, "BodySet") {
        if b.tag_name() != "Body" {
            return Err(ctx.err(b, "expected <Body> in BodySet"));
        }
        if legacy && !ground_taken && name_of(b) == "ground" {
            ground_taken = true;
            read.ground.wrap_objects = parse_wrap_objects(ctx, b, "ground")?;
            refs.wrap_names.extend(wrap_names(b));
            if let Some(j) = child(b, "Joint")
                && elements(j).next().is_some()
            {
                ctx.warn(
                    j,
                    "joint of the ground body ignored (as OpenSim 4's updater does)",
                );
            }
            continue;
        }
        let body = parse_body(ctx, b, legacy)?;
        if body.name == read.ground.name || read.bodies.iter().any(|o| o.name == body.name) {
            return Err(ctx.err(b, format!("body name '{}' used twice", body.name)));
        }
        refs.wrap_names.extend(wrap_names(b));
        read.bodies.push(body);
        read.nodes.push(b);
    }
    Ok(read)
}

/// OpenSim 4: the `<Ground>` element, the base frames of the `BodySet`'s bodies, the bodies of
/// `<components>` with theirs, and ground's own frame (no body may be named like ground).
fn add_v4_ground_and_bodies<'a, 'input>(
    ctx: &mut Ctx<'a, 'input>,
    refs: &mut Refs<'a, 'input>,
    model: Node<'a, 'input>,
    comps: &[Node<'a, 'input>],
    read: &mut BodiesRead<'a, 'input>,
) -> Res<()> {
    let bodyset_name = set_name(child(model, "BodySet"), "bodyset");
    let ground = &mut read.ground;
    if let Some(g) = child(model, "Ground") {
        let n = name_of(g).trim();
        if !n.is_empty() {
            ground.name = n.to_string();
        }
        ground.wrap_objects = parse_wrap_objects(ctx, g, &ground.name)?;
        refs.wrap_names.extend(wrap_names(g));
    }
    for b in &read.bodies {
        refs.frames.insert(
            format!("/{bodyset_name}/{}", b.name),
            FrameEntry::Base(b.name.clone()),
        );
    }
    for c in comps.iter().filter(|c| c.tag_name() == "Body") {
        let body = parse_body(ctx, *c, false)?;
        if read.bodies.iter().any(|o| o.name == body.name) {
            return Err(ctx.err(*c, format!("body name '{}' used twice", body.name)));
        }
        refs.wrap_names.extend(wrap_names(*c));
        refs.frames.insert(
            format!("/{}", body.name),
            FrameEntry::Base(body.name.clone()),
        );
        read.bodies.push(body);
        read.nodes.push(*c);
    }
    let ground = &read.ground;
    if let Some(b) = read
        .bodies
        .iter()
        .zip(&read.nodes)
        .find(|(b, _)| b.name == ground.name)
    {
        return Err(ctx.err(
            *b.1,
            format!("a body is named like ground '{}'", ground.name),
        ));
    }
    refs.frames.insert(
        format!("/{}", ground.name),
        FrameEntry::Base(ground.name.clone()),
    );
    Ok(())
}

/// Joints in file order, each with its element and the component path of its owner.
type JointsRead<'a, 'input> = (Vec<Joint>, Vec<(Node<'a, 'input>, Vec<String>)>);

/// OpenSim 3.x: the first joint inside each body, with that body as child (a `JointSet` is
/// ignored).
fn read_joints_v3<'a, 'input>(
    ctx: &mut Ctx<'a, 'input>,
    refs: &Refs<'a, 'input>,
    model: Node<'a, 'input>,
    read: &BodiesRead<'a, 'input>,
    jointset_name: &str,
) -> Res<JointsRead<'a, 'input>> {
    let mut joints = Vec::new();
    let mut joint_elems = Vec::new();
    if child(model, "JointSet").is_some() {
        ctx.warn(
            model,
            "JointSet in a 3.x document ignored; joints are read from the bodies",
        );
    }
    for (b, body) in read.nodes.iter().zip(&read.bodies) {
        let Some(jn) = child(*b, "Joint") else {
            continue;
        };
        let mut concrete = elements(jn);
        let Some(j) = concrete.next() else {
            continue;
        };
        if let Some(extra) = concrete.next() {
            ctx.warn(
                extra,
                "only the first joint of a body is used (as OpenSim 4's updater does)",
            );
        }
        let joint = parse_joint_v3(ctx, refs, j, &body.name)?;
        joints.push(joint);
        joint_elems.push((j, vec![jointset_name.to_string()]));
    }
    Ok((joints, joint_elems))
}

/// OpenSim 4's joint elements: the `JointSet`'s, then those of `<components>`, each with the
/// component path of its owner.
fn v4_joint_nodes<'a, 'input>(
    model: Node<'a, 'input>,
    comps: &[Node<'a, 'input>],
    jointset_name: &str,
) -> Vec<(Node<'a, 'input>, Vec<String>)> {
    let mut joint_nodes: Vec<(Node, Vec<String>)> = set_objects(model, "JointSet")
        .into_iter()
        .map(|j| (j, vec![jointset_name.to_string()]))
        .collect();
    joint_nodes.extend(
        comps
            .iter()
            .filter(|c| c.tag_name().ends_with("Joint"))
            .map(|c| (*c, Vec::new())),
    );
    joint_nodes
}

/// OpenSim 4: every offset frame, before any joint (a socket may name a frame of another
/// joint): the joints' `<frames>`, then those of `<components>` and of the `ComponentSet`;
/// other components are warned about.
fn add_v4_offset_frames<'a, 'input>(
    ctx: &mut Ctx<'a, 'input>,
    refs: &mut Refs<'a, 'input>,
    model: Node<'a, 'input>,
    comps: &[Node<'a, 'input>],
    jointset_name: &str,
) -> Res<()> {
    for (j, prefix) in &v4_joint_nodes(model, comps, jointset_name) {
        if let Some(frames) = child(*j, "frames") {
            for f in elements(frames) {
                let mut owner = prefix.clone();
                owner.push(comp_name(*j));
                add_offset_frame(ctx, refs, f, owner)?;
            }
        }
    }
    for c in comps {
        let tag = c.tag_name();
        if tag == "PhysicalOffsetFrame" {
            add_offset_frame(ctx, refs, *c, Vec::new())?;
        } else if tag != "Body" && !tag.ends_with("Joint") && !is_force_tag(tag) {
            ctx.warn(*c, "model component not used by talus; ignored");
        }
    }
    let compset_name = set_name(child(model, "ComponentSet"), "componentset");
    for c in set_objects(model, "ComponentSet") {
        if c.tag_name() == "PhysicalOffsetFrame" {
            add_offset_frame(ctx, refs, c, vec![compset_name.clone()])?;
        } else {
            ctx.warn(c, "model component not used by talus; ignored");
        }
    }
    Ok(())
}

/// OpenSim 4: the joints of the `JointSet` and of `<components>`, their sockets resolved
/// against the frames registered; joint names unique.
fn read_joints_v4<'a, 'input>(
    ctx: &mut Ctx<'a, 'input>,
    refs: &Refs<'a, 'input>,
    model: Node<'a, 'input>,
    comps: &[Node<'a, 'input>],
    jointset_name: &str,
) -> Res<JointsRead<'a, 'input>> {
    let mut joints: Vec<Joint> = Vec::new();
    let mut joint_elems = Vec::new();
    for (j, prefix) in v4_joint_nodes(model, comps, jointset_name) {
        let mut owner = prefix.clone();
        owner.push(comp_name(j));
        let joint = parse_joint_v4(ctx, refs, j, &owner)?;
        if joints.iter().any(|o| o.name == joint.name) {
            return Err(ctx.err(j, format!("joint name '{}' used twice", joint.name)));
        }
        joints.push(joint);
        joint_elems.push((j, prefix));
    }
    Ok((joints, joint_elems))
}

/// Registers every coordinate by name and component path (names unique in the model) and
/// checks the tree: joint names unique (3.x), ground never a child; a body that is the child
/// of several joints or of none is warned about.
fn check_joint_tree(
    ctx: &mut Ctx,
    refs: &mut Refs,
    legacy: bool,
    joints: &[Joint],
    joint_elems: &[(Node, Vec<String>)],
    read: &BodiesRead,
) -> Res<()> {
    let mut children: HashSet<&str> = HashSet::new();
    for (j, (at, prefix)) in joints.iter().zip(joint_elems) {
        if legacy && joints.iter().filter(|o| o.name == j.name).count() > 1 {
            return Err(ctx.err(*at, format!("joint name '{}' used twice", j.name)));
        }
        for c in &j.coordinates {
            if !refs.coord_names.insert(c.name.clone()) {
                return Err(ctx.err(
                    *at,
                    format!("coordinate name '{}' used twice in the model", c.name),
                ));
            }
            let mut path = prefix.clone();
            path.push(j.name.clone());
            path.push(c.name.clone());
            refs.coords_by_path
                .insert(format!("/{}", path.join("/")), c.name.clone());
        }
        if j.child.body == read.ground.name {
            return Err(ctx.err(*at, format!("joint '{}' has ground as its child", j.name)));
        }
        if !children.insert(j.child.body.as_str()) {
            ctx.warn(
                *at,
                format!(
                    "body '{}' is the child of more than one joint (closed loop)",
                    j.child.body
                ),
            );
        }
    }
    for (b, node) in read.bodies.iter().zip(&read.nodes) {
        if !children.contains(b.name.as_str()) {
            ctx.warn(*node, "body is not the child of any joint");
        }
    }
    Ok(())
}

/// The `MarkerSet`'s markers (names unique; other marker types warned about).
fn read_markers(ctx: &mut Ctx, links: &Links, model: Node) -> Res<Vec<Marker>> {
    let markerset_name = set_name(child(model, "MarkerSet"), "markerset");
    let mut markers: Vec<Marker> = Vec::new();
    for m in set_objects(model, "MarkerSet") {
        if m.tag_name() != "Marker" {
            ctx.warn(m, "marker type not supported by talus; ignored");
            continue;
        }
        let marker = parse_marker(ctx, links, m, &markerset_name)?;
        if markers.iter().any(|o| o.name == marker.name) {
            return Err(ctx.err(m, format!("marker name '{}' used twice", marker.name)));
        }
        markers.push(marker);
    }
    Ok(markers)
}

/// The `ConstraintSet`'s coordinate couplers (other constraints warned about).
fn read_constraints(
    ctx: &mut Ctx,
    links: &Links,
    model: Node,
) -> Res<Vec<CoordinateCouplerConstraint>> {
    let mut constraints = Vec::new();
    for c in set_objects(model, "ConstraintSet") {
        if c.tag_name() == "CoordinateCouplerConstraint" {
            constraints.push(parse_coupler(ctx, links, c)?);
        } else {
            ctx.warn(c, "constraint type not supported by talus; ignored");
        }
    }
    Ok(constraints)
}

/// The forces of the `ForceSet`, then those declared in the model's `<components>` and in
/// their components, at any depth (Moco-era models hold their muscles there); names unique.
fn read_forces<'a, 'input>(
    ctx: &mut Ctx,
    links: &Links,
    model: Node<'a, 'input>,
    comps: &[Node<'a, 'input>],
) -> Res<Vec<Force>> {
    let forceset_name = set_name(child(model, "ForceSet"), "forceset");
    let mut nodes: Vec<(Node, Vec<String>)> = set_objects(model, "ForceSet")
        .into_iter()
        .map(|f| (f, vec![forceset_name.clone()]))
        .collect();
    component_forces(comps, &[], &mut nodes);
    let mut forces: Vec<Force> = Vec::new();
    for (f, owner) in nodes {
        let force = parse_force(ctx, links, f, &owner)?;
        if forces.iter().any(|o| o.name() == force.name()) {
            return Err(ctx.err(f, format!("force name '{}' used twice", force.name())));
        }
        forces.push(force);
    }
    Ok(forces)
}

/// The forces among `comps` (owned by the component at `owner`) and, depth first, those in
/// each component's own `<components>`, each with its owner's path.
fn component_forces<'a, 'input>(
    comps: &[Node<'a, 'input>],
    owner: &[String],
    out: &mut Vec<(Node<'a, 'input>, Vec<String>)>,
) {
    for c in comps {
        if is_force_tag(c.tag_name()) {
            out.push((*c, owner.to_vec()));
        }
        if let Some(inner) = child(*c, "components") {
            let mut own = owner.to_vec();
            own.push(comp_name(*c));
            component_forces(&elements(inner).collect::<Vec<_>>(), &own, out);
        }
    }
}

/// Warns about every controller, probe and contact geometry (talus models none).
fn warn_unused_sets(ctx: &mut Ctx, model: Node) {
    for set in ["ControllerSet", "ProbeSet", "ContactGeometrySet"] {
        for o in set_objects(model, set) {
            ctx.warn(o, format!("{set} entry not used by talus; ignored"));
        }
    }
}

fn add_offset_frame<'a, 'input>(
    ctx: &mut Ctx,
    refs: &mut Refs<'a, 'input>,
    f: Node<'a, 'input>,
    owner_path: Vec<String>,
) -> Res<()> {
    if f.tag_name() != "PhysicalOffsetFrame" {
        return Err(ctx.err(
            f,
            format!(
                "frame type '{}' not supported (expected PhysicalOffsetFrame)",
                f.tag_name()
            ),
        ));
    }
    let name = comp_name(f);
    let sp = ctx.req_child(f, "socket_parent")?;
    let parent_socket = text(sp);
    if parent_socket.is_empty() {
        return Err(ctx.err(sp, "empty socket_parent"));
    }
    let mut own_path = owner_path;
    own_path.push(name.clone());
    let key = format!("/{}", own_path.join("/"));
    let entry = FrameEntry::Offset {
        name,
        own_path,
        parent_socket,
        translation: ctx.geometry_or(f, "translation", [0.0; 3])?,
        orientation: ctx.geometry_or(f, "orientation", [0.0; 3])?,
        node: f,
    };
    if refs.frames.insert(key.clone(), entry).is_some() {
        return Err(ctx.err(f, format!("frame '{key}' defined twice")));
    }
    Ok(())
}
