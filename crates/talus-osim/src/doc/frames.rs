//! Component paths (OpenSim 4 sockets) and frame resolution.

use std::collections::{HashMap, HashSet};

use super::tree::Node;

use super::xml::{Ctx, Res};

/// 3×3 rotation matrix, row-major.
pub(crate) type Mat3 = [[f64; 3]; 3];

pub(crate) const IDENTITY: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// Rotation of XYZ body-fixed Euler angles (rad): `R = Rx(a0)·Ry(a1)·Rz(a2)` (Simbody's
/// `BodyRotationSequence` X, Y, Z, as OpenSim uses for `orientation`).
pub(crate) fn rot_xyz(a: [f64; 3]) -> Mat3 {
    let (s1, c1) = a[0].sin_cos();
    let (s2, c2) = a[1].sin_cos();
    let (s3, c3) = a[2].sin_cos();
    let rx = [[1.0, 0.0, 0.0], [0.0, c1, -s1], [0.0, s1, c1]];
    let ry = [[c2, 0.0, s2], [0.0, 1.0, 0.0], [-s2, 0.0, c2]];
    let rz = [[c3, -s3, 0.0], [s3, c3, 0.0], [0.0, 0.0, 1.0]];
    mat_mul(&mat_mul(&rx, &ry), &rz)
}

/// XYZ body-fixed Euler angles (rad) of a rotation matrix (inverse of [`rot_xyz`], middle angle
/// in [-π/2, π/2]).
pub(crate) fn euler_xyz(r: &Mat3) -> [f64; 3] {
    let b = r[0][2].clamp(-1.0, 1.0).asin();
    let a = (-r[1][2]).atan2(r[2][2]);
    let c = (-r[0][1]).atan2(r[0][0]);
    [a, b, c]
}

pub(crate) fn mat_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

pub(crate) fn mat_vec(a: &Mat3, v: [f64; 3]) -> [f64; 3] {
    [
        a[0][0] * v[0] + a[0][1] * v[1] + a[0][2] * v[2],
        a[1][0] * v[0] + a[1][1] * v[1] + a[1][2] * v[2],
        a[2][0] * v[0] + a[2][1] * v[1] + a[2][2] * v[2],
    ]
}

/// Join a socket path to the absolute path of its owner and normalise `.`/`..`.
/// Returns `None` when `..` climbs above the model.
pub(crate) fn absolute(owner: &[String], path: &str) -> Option<String> {
    let mut parts: Vec<&str> = if path.starts_with('/') {
        Vec::new()
    } else {
        owner.iter().map(|s| s.as_str()).collect()
    };
    for seg in path.split('/') {
        match seg {
            "" | "." => {}
            ".." => {
                parts.pop()?;
            }
            s => parts.push(s),
        }
    }
    Some(format!("/{}", parts.join("/")))
}

/// A frame known by absolute component path.
#[derive(Clone)]
pub(crate) enum FrameEntry<'a, 'input> {
    /// A body or ground (its own frame).
    Base(String),
    /// A `PhysicalOffsetFrame`.
    Offset {
        name: String,
        /// Absolute path components of the offset frame itself (sockets are relative to it).
        own_path: Vec<String>,
        parent_socket: String,
        translation: [f64; 3],
        orientation: [f64; 3],
        node: Node<'a, 'input>,
    },
}

/// Result of resolving a frame socket.
#[derive(Debug, Clone)]
pub(crate) struct Resolved {
    /// Name of the frame the socket names.
    pub frame_name: String,
    /// Base body.
    pub body: String,
    /// Frame origin in the body, m.
    pub translation: [f64; 3],
    /// Orientation as XYZ body-fixed angles, rad (as stored unless frames are chained).
    pub orientation: [f64; 3],
    /// Rotation of the frame in the body.
    pub rot: Mat3,
    /// Whether this is the body's own frame.
    pub is_body: bool,
}

/// References available to later parts of the model.
#[derive(Default)]
pub(crate) struct Refs<'a, 'input> {
    pub bodies: HashSet<String>,
    pub frames: HashMap<String, FrameEntry<'a, 'input>>,
    pub coords_by_path: HashMap<String, String>,
    pub coord_names: HashSet<String>,
    pub wrap_names: HashSet<String>,
}

impl<'a, 'input> Refs<'a, 'input> {
    /// Resolve the frame socket `path`, owned by the component at `owner`, for an error at `at`.
    pub fn resolve_frame(
        &self,
        ctx: &Ctx,
        at: Node,
        owner: &[String],
        path: &str,
        depth: usize,
    ) -> Res<Resolved> {
        if depth > 32 {
            return Err(ctx.err(at, "offset frames are chained too deeply (cycle?)"));
        }
        let abs = absolute(owner, path)
            .ok_or_else(|| ctx.err(at, format!("frame path '{path}' climbs above the model")))?;
        match self.frames.get(&abs) {
            Some(FrameEntry::Base(body)) => Ok(Resolved {
                frame_name: body.clone(),
                body: body.clone(),
                translation: [0.0; 3],
                orientation: [0.0; 3],
                rot: IDENTITY,
                is_body: true,
            }),
            Some(FrameEntry::Offset {
                name,
                own_path,
                parent_socket,
                translation,
                orientation,
                node,
            }) => {
                let parent = self.resolve_frame(ctx, *node, own_path, parent_socket, depth + 1)?;
                let r_local = rot_xyz(*orientation);
                if parent.is_body {
                    Ok(Resolved {
                        frame_name: name.clone(),
                        body: parent.body,
                        translation: *translation,
                        orientation: *orientation,
                        rot: r_local,
                        is_body: false,
                    })
                } else {
                    let rot = mat_mul(&parent.rot, &r_local);
                    let d = mat_vec(&parent.rot, *translation);
                    Ok(Resolved {
                        frame_name: name.clone(),
                        body: parent.body,
                        translation: [
                            parent.translation[0] + d[0],
                            parent.translation[1] + d[1],
                            parent.translation[2] + d[2],
                        ],
                        orientation: euler_xyz(&rot),
                        rot,
                        is_body: false,
                    })
                }
            }
            None => Err(ctx.err(
                at,
                format!("frame '{path}' (resolved to '{abs}') does not exist in the model"),
            )),
        }
    }

    /// Resolve a coordinate socket path to the coordinate's name.
    pub fn resolve_coordinate(
        &self,
        ctx: &Ctx,
        at: Node,
        owner: &[String],
        path: &str,
    ) -> Res<String> {
        let abs = absolute(owner, path).ok_or_else(|| {
            ctx.err(
                at,
                format!("coordinate path '{path}' climbs above the model"),
            )
        })?;
        self.coords_by_path.get(&abs).cloned().ok_or_else(|| {
            ctx.err(
                at,
                format!("coordinate '{path}' (resolved to '{abs}') does not exist in the model"),
            )
        })
    }
}

/// A location given in a frame, expressed in the frame's base body.
pub(crate) fn to_body(frame: &Resolved, loc: [f64; 3]) -> [f64; 3] {
    if frame.is_body {
        return loc;
    }
    let d = mat_vec(&frame.rot, loc);
    [
        frame.translation[0] + d[0],
        frame.translation[1] + d[1],
        frame.translation[2] + d[2],
    ]
}
