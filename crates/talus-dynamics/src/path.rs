//! Geometry paths: length, lengthening speed, moment arms; ligament tension.
//!
//! A path is the polyline through its active points. When it names wrap objects, OpenSim's
//! `GeometryPath::applyWrapObjects` is applied (the surfaces are in the private module `wrap`):
//! for each wrap in order, the segments between the first and last active point of its range
//! are tried, and the one that must wrap (crosses the object) or otherwise wraps with the
//! smallest length increase is replaced by `point -> tangent point 1 -> surface -> tangent
//! point 2 -> point`; with several wraps this is repeated (the wraps see each other's tangent
//! points) until the length changes by less than 0.5 mm, at most 8 rounds. Tangent points are
//! fixed on the wrap object's body for the force directions, as OpenSim's `MomentArmSolver`
//! and lengthening speed treat them. Every pose is computed on its own: OpenSim's "previous
//! wrap" memory only matters for a sphere whose path runs through its centre (see `wrap`).
//!
//! Differences from `-dL/dq`: OpenSim's moment arms are exactly `-dL/dq` where its tangent
//! points are exact tangents (spheres; cylinders when the path is in a plane normal to the
//! axis). Its 3D cylinder tangent points come from a heuristic axial slide, and ellipsoid ones
//! from an iteration stopped at a squared residual of 1e-8 plus a sampled surface curve, so
//! there its moment arms (and talus's, which equal them to 1e-15) differ from `-dL/dq` by up
//! to about 1e-5 m (cylinders) and 1e-2 m (ellipsoids) in the test cases.

use talus_model::{BodyId, GeometryPath, Ligament, Model, PathPoint, Vec3, WrapId};

use crate::kinematics::Workspace;
use crate::kinematics::svec;
use crate::wrap::{WrapCode, WrapHit, wrap_line};

/// Length, speed and moment arms of a path at one state.
#[derive(Debug, Clone, PartialEq)]
pub struct PathKinematics {
    /// Path length (m): the polyline through the active points, wrapped over the path's wrap
    /// objects.
    pub length: f64,
    /// Lengthening speed dL/dt (m/s).
    pub speed: f64,
    /// Moment arm about each coordinate, `r_k = -dL/dq_k` (m, or m/m for translations).
    pub moment_arms: Vec<f64>,
}

/// Location of a path point in its body frame at q, and d(location)/dq_c for moving points.
fn local_point(p: &PathPoint, q: &[f64]) -> (Vec3, [(usize, Vec3); 3], bool) {
    let none = [(usize::MAX, Vec3::zeros()); 3];
    match p {
        PathPoint::Fixed { location, .. } => (*location, none, true),
        PathPoint::Conditional {
            location,
            coordinate,
            range,
            ..
        } => {
            let v = q[coordinate.index()];
            (*location, none, v >= range[0] && v <= range[1])
        }
        PathPoint::Moving {
            components,
            default,
            ..
        } => {
            let mut loc = *default;
            let mut d = none;
            for (i, comp) in components.iter().enumerate() {
                if let Some((c, f)) = comp {
                    let (v, d1, _) = f.eval(q[c.index()]);
                    loc[i] = v;
                    let mut e = Vec3::zeros();
                    e[i] = d1;
                    d[i] = (c.index(), e);
                }
            }
            (loc, d, true)
        }
    }
}

/// Path length (m) at the current positions stage of `ws` (`q` needed for conditional and
/// moving points), wrapped over the path's wrap objects as OpenSim does.
///
/// # Panics
/// If the positions stage has not been computed (in debug builds also: at another `q`) or the
/// workspace is another model's.
#[track_caller]
pub fn path_length(model: &Model, ws: &Workspace, path: &GeometryPath, q: &[f64]) -> f64 {
    ws.require_positions_at(model, q, "path_length");
    if !path.wraps.is_empty() {
        return wrapped_path(model, ws, path, q).length;
    }
    let mut prev: Option<Vec3> = None;
    let mut len = 0.0;
    for p in &path.points {
        let (loc, _, active) = local_point(p, q);
        if !active {
            continue;
        }
        let x = ws.point_in_ground(p.body(), &loc);
        if let Some(px) = prev {
            len += (x - px).norm();
        }
        prev = Some(x);
    }
    len
}

/// One element of the current (wrapped) path: an active path point or a tangent point.
#[derive(Debug, Clone, Copy)]
struct Elem {
    /// Body the element moves with (a tangent point: the wrap object's body).
    body: BodyId,
    /// Position in ground (m) of the element's current location on its body.
    x: Vec3,
    /// Path point index; `usize::MAX` for a tangent point.
    point: usize,
    /// Wrap object of a tangent point ([`NO_WRAP`] for a path point).
    wrap: u32,
    /// Index of the path's wrap that made this tangent point, and which of its two.
    k: usize,
    second: bool,
    /// Surface length from the previous tangent point (m): set on the second tangent point.
    arc: f64,
}

/// No wrap object (marks path points in [`Elem::wrap`]).
const NO_WRAP: u32 = u32::MAX;

impl Elem {
    /// Whether `self -> next` is a surface arc (two tangent points of one wrap object, as
    /// OpenSim tests it) rather than a straight segment.
    #[inline]
    fn arc_to(&self, next: &Elem) -> bool {
        self.wrap != NO_WRAP && self.wrap == next.wrap
    }
}

/// The current path of a wrapped path (OpenSim's `computePath`).
///
/// OpenSim caches a point's ground position the first time it is asked for in a state
/// (`Point::getLocationInGround`), and a wrap's tangent points are the same two point objects
/// in every round of `applyWrapObjects`: a tangent point moved in a later round keeps the
/// ground position it had when first asked for. Straight-segment lengths, length changes and
/// force directions use those positions; the surface arcs, the wrap computations and the points
/// where forces act use the current ones. Only paths with several wraps can see a difference
/// (one wrap is computed in one round). talus reproduces this: `ground` holds, per element,
/// the position OpenSim uses.
struct Current {
    elems: Vec<Elem>,
    /// Ground position OpenSim reports for each element.
    ground: Vec<Vec3>,
    /// Path length (m).
    length: f64,
}

/// Cached ground positions of each wrap's two tangent points (see [`Current`]).
struct GroundCache(Vec<[Option<Vec3>; 2]>);

impl GroundCache {
    /// OpenSim's `getLocationInGround` of an element.
    #[inline]
    fn get(&mut self, e: &Elem) -> Vec3 {
        if e.point != usize::MAX {
            return e.x;
        }
        *self.0[e.k][e.second as usize].get_or_insert(e.x)
    }
    /// OpenSim's `calcLengthAfterPathComputation` (asks for every element's position).
    fn length(&mut self, elems: &[Elem]) -> f64 {
        let mut len = 0.0;
        let mut prev = match elems.first() {
            Some(e) => self.get(e),
            None => return 0.0,
        };
        for w in elems.windows(2) {
            let x = self.get(&w[1]);
            len += if w[0].arc_to(&w[1]) {
                w[1].arc
            } else {
                (x - prev).norm()
            };
            prev = x;
        }
        len
    }
}

/// A candidate wrap of one segment: tangent points in ground and the surface length.
#[derive(Debug, Clone, Copy)]
struct BestWrap {
    /// Index in the current path of the segment's second element.
    end: usize,
    x1: Vec3,
    x2: Vec3,
    length: f64,
}

/// Builds the current path of `path`: active points, then OpenSim's `applyWrapObjects`.
#[inline(never)]
fn wrapped_path(model: &Model, ws: &Workspace, path: &GeometryPath, q: &[f64]) -> Current {
    let nw = path.wraps.len();
    let npts = path.points.len();
    let mut elems: Vec<Elem> = Vec::with_capacity(npts + 2 * nw);
    let mut active = Vec::with_capacity(npts);
    for (idx, p) in path.points.iter().enumerate() {
        let (loc, _, on) = local_point(p, q);
        active.push(on);
        if on {
            elems.push(Elem {
                body: p.body(),
                x: ws.point_in_ground(p.body(), &loc),
                point: idx,
                wrap: NO_WRAP,
                k: usize::MAX,
                second: false,
                arc: 0.0,
            });
        }
    }
    if npts == 0 {
        return Current {
            elems,
            ground: Vec::new(),
            length: 0.0,
        };
    }
    let mut cache = GroundCache(vec![[None, None]; nw]);
    let single = nw == 1;
    let mut order: Vec<usize> = (0..nw).collect();
    let mut result = vec![WrapCode::NoWrap; nw];
    let max_iterations = if nw < 2 { 1 } else { 8 };
    let mut last_length = f64::INFINITY;
    let remove = |elems: &mut Vec<Elem>, k: usize| {
        if let Some(j) = elems.iter().position(|e| e.point == usize::MAX && e.k == k) {
            elems.drain(j..j + 2);
        }
    };
    'rounds: for kk in 0..max_iterations {
        for i in 0..nw {
            result[i] = WrapCode::NoWrap;
            let k = order[i];
            let pw = &path.wraps[k];
            remove(&mut elems, k);
            // (A path not built for this model may name no object here: skipped.)
            let Some(wo) = model.wrap_objects().get(pw.wrap_object.index()) else {
                continue;
            };
            if !wo.active || !wo.shape.is_supported() {
                continue;
            }
            // The first and last active points of the wrap's range (1-based, < 1: the ends).
            let lo = if pw.range[0] < 1 {
                0
            } else {
                pw.range[0] as usize - 1
            };
            let hi = if pw.range[1] < 1 {
                npts - 1
            } else {
                (pw.range[1] as usize - 1).min(npts - 1)
            };
            let (Some(jfwd), Some(jrev)) = (
                (lo..=hi).find(|&j| active[j]),
                (lo..=hi).rev().find(|&j| active[j]),
            ) else {
                // OpenSim stops applying wraps altogether here.
                break 'rounds;
            };
            let start = elems.iter().position(|e| e.point == jfwd);
            let end = elems.iter().position(|e| e.point == jrev);
            let (Some(start), Some(end)) = (start, end) else {
                break 'rounds;
            };
            let body_pose = &ws.body_pose[wo.body.index()];
            let wrap_from_body = wo.body_from_wrap.inverse();
            let body_from_ground = body_pose.inverse();
            let to_wrap = |x: &Vec3| wrap_from_body.apply(&body_from_ground.apply(x));
            let mut best: Option<BestWrap> = None;
            let mut min_change = f64::INFINITY;
            for pt1 in start..end {
                let (e1, e2) = (elems[pt1], elems[pt1 + 1]);
                if e1.arc_to(&e2) {
                    continue;
                }
                let (code, hit) = wrap_line(
                    &wo.shape,
                    wo.quadrant,
                    pw.method,
                    to_wrap(&e1.x),
                    to_wrap(&e2.x),
                    single,
                );
                result[i] = code;
                let Some(WrapHit { r1, r2, length }) = hit else {
                    continue;
                };
                let cand = BestWrap {
                    end: pt1 + 1,
                    x1: body_pose.apply(&wo.body_from_wrap.apply(&r1)),
                    x2: body_pose.apply(&wo.body_from_wrap.apply(&r2)),
                    length,
                };
                match code {
                    WrapCode::Mandatory => {
                        best = Some(cand);
                        break;
                    }
                    WrapCode::Wrapped => {
                        // OpenSim's calcPathLengthChange.
                        let (g1, g2) = (cache.get(&e1), cache.get(&e2));
                        let straight = (g1 - g2).norm();
                        let wrapped = (g1 - cand.x1).norm() + length + (g2 - cand.x2).norm();
                        let change = wrapped - straight;
                        if change < min_change {
                            best = Some(cand);
                            min_change = change;
                        }
                    }
                    _ => {}
                }
            }
            if let Some(b) = best {
                let t1 = Elem {
                    body: wo.body,
                    x: b.x1,
                    point: usize::MAX,
                    wrap: pw.wrap_object.0,
                    k,
                    second: false,
                    arc: 0.0,
                };
                let t2 = Elem {
                    x: b.x2,
                    second: true,
                    arc: b.length,
                    ..t1
                };
                elems.insert(b.end, t1);
                elems.insert(b.end + 1, t2);
            }
        }
        let length = cache.length(&elems);
        if (length - last_length).abs() < 0.0005 {
            break;
        }
        last_length = length;
        if kk == 0 && nw > 1 && result[0] == WrapCode::NoWrap && result[1] == WrapCode::InsideRadius
        {
            // The first wrap missed and the second had a point inside: swap them and retry.
            order[0] = 1;
            order[1] = 0;
            remove(&mut elems, 0);
        }
    }
    let length = cache.length(&elems);
    let ground = elems.iter().map(|e| cache.get(e)).collect();
    Current {
        elems,
        ground,
        length,
    }
}

/// The current path of `path` at the current positions stage: the ground positions of its
/// active points and tangent points in path order, with the wrap object of each tangent point
/// (`None` for a path point). The positions are those OpenSim reports (see [`path_length`]
/// on multi-wrap paths). For drawing and checks.
///
/// # Panics
/// As [`path_length`].
#[track_caller]
pub fn path_geometry(
    model: &Model,
    ws: &Workspace,
    path: &GeometryPath,
    q: &[f64],
) -> Vec<(Vec3, Option<WrapId>)> {
    ws.require_positions_at(model, q, "path_geometry");
    let c = wrapped_path(model, ws, path, q);
    c.elems
        .iter()
        .zip(&c.ground)
        .map(|(e, g)| (*g, (e.wrap != NO_WRAP).then_some(WrapId(e.wrap))))
        .collect()
}

/// Length, lengthening speed and moment arms of `path` at the positions stage's `q`; `u` (the
/// speeds, mobility space) gives the speed. Conditional points switch in or out as OpenSim's
/// do (inclusive range); moving points contribute their own motion on the body; wraps are
/// applied as in [`path_length`], their tangent points moving with the wrap object's body
/// (OpenSim's `MomentArmSolver` convention: exactly `-dL/dq` where the tangent points are exact
/// tangents). Allocates the moment-arm vector; see [`path_kinematics_into`] for the
/// allocation-free kernel.
///
/// # Panics
/// As [`path_kinematics_into`].
#[track_caller]
pub fn path_kinematics(
    model: &Model,
    ws: &Workspace,
    path: &GeometryPath,
    q: &[f64],
    u: &[f64],
) -> PathKinematics {
    let mut moment_arms = vec![0.0; model.nq()];
    let (length, speed) = path_kinematics_into(model, ws, path, q, u, &mut moment_arms);
    PathKinematics {
        length,
        speed,
        moment_arms,
    }
}

/// The kernel of [`path_kinematics`]: writes the moment arms (one per speed) into
/// `moment_arms` and returns `(length, speed)`, `speed = -sum_k r_k u_k` (m/s). No allocation
/// for paths without wraps (a path with wraps builds its current path in a small vector).
///
/// The moment arm about speed k is the generalized force of a unit tension in mobility space,
/// as OpenSim's `computeMomentArm` (`MomentArmSolver`: `J^T` of the path's point forces):
/// `r_k = -dL/dq_k` for coordinates whose speed is their rate; for a Ball or Free joint's
/// rotation it is the moment about the F axis k through M's origin (`r = -N(q)^T dL/dq`).
/// A moving point's term `f . dP/dq_c` is added to its coordinate's entry as OpenSim adds it.
///
/// Method: with `e_i` the unit vector of segment i, `dL/dq = sum_points f_p . dx_p/dq` where
/// `f_p = e_(p-1) - e_p` (the unit-tension force the path applies at point p, with the sign of
/// a lengthening). Each point's force is applied as the ground-origin wrench `[x_p x f_p; f_p]`
/// and projected on the motion subspace of every coordinate of its body's support
/// ([`Model::support`]); a moving point adds `f_p . R d(location)/dq_c`.
///
/// # Panics
/// If `moment_arms` or `u` does not have nq entries, the positions stage has not been computed
/// (in debug builds also: at another `q`) or the workspace is another model's.
#[track_caller]
pub fn path_kinematics_into(
    model: &Model,
    ws: &Workspace,
    path: &GeometryPath,
    q: &[f64],
    u: &[f64],
    moment_arms: &mut [f64],
) -> (f64, f64) {
    ws.require_positions_at(model, q, "path_kinematics_into");
    assert_eq!(u.len(), model.nq(), "u needs one entry per coordinate");
    assert_eq!(
        moment_arms.len(),
        model.nq(),
        "moment_arms needs one entry per coordinate"
    );
    moment_arms.fill(0.0);
    if !path.wraps.is_empty() {
        return wrapped_kinematics(model, ws, path, q, u, moment_arms);
    }
    // Pass 1 (over active points): positions and segment directions, kept in a small stack
    // buffer for typical paths; longer paths fall back to the heap.
    const STACK: usize = 16;
    let mut buf_x = [Vec3::zeros(); STACK];
    let mut buf_i = [0usize; STACK];
    let mut heap_x: Vec<Vec3> = Vec::new();
    let mut heap_i: Vec<usize> = Vec::new();
    let mut n = 0usize;
    for (idx, p) in path.points.iter().enumerate() {
        let (loc, _, active) = local_point(p, q);
        if !active {
            continue;
        }
        let x = ws.point_in_ground(p.body(), &loc);
        if n < STACK && heap_x.is_empty() {
            buf_x[n] = x;
            buf_i[n] = idx;
        } else {
            if heap_x.is_empty() {
                heap_x.extend_from_slice(&buf_x[..n]);
                heap_i.extend_from_slice(&buf_i[..n]);
            }
            heap_x.push(x);
            heap_i.push(idx);
        }
        n += 1;
    }
    let (xs, ids): (&[Vec3], &[usize]) = if heap_x.is_empty() {
        (&buf_x[..n], &buf_i[..n])
    } else {
        (&heap_x, &heap_i)
    };
    let mut length = 0.0;
    let unit = |a: usize| -> Vec3 {
        let seg = xs[a + 1] - xs[a];
        let l = seg.norm();
        if l > 0.0 { seg / l } else { Vec3::zeros() }
    };
    for a in 0..n.saturating_sub(1) {
        length += (xs[a + 1] - xs[a]).norm();
    }
    // The unit-tension forces of a path sum to a zero wrench (they telescope, and each
    // segment's force lies on its own line), so a coordinate that moves every point alike - one
    // that supports the deepest common ancestor of the points' bodies - gets exactly zero:
    // each point only walks its chain up to that ancestor.
    if n < 2 {
        // Fewer than two active points: no length, no moment arms.
        return (0.0, 0.0);
    }
    let mut common = path.points[ids[0]].body();
    for &i in &ids[1..] {
        common = common_ancestor(model, common, path.points[i].body());
    }
    let skip = model.support(common).len();
    // Pass 2: dL/dq accumulated into moment_arms (negated at the end).
    for a in 0..n {
        let before = if a > 0 { unit(a - 1) } else { Vec3::zeros() };
        let after = if a + 1 < n { unit(a) } else { Vec3::zeros() };
        let f = before - after;
        if f == Vec3::zeros() {
            continue;
        }
        let p = &path.points[ids[a]];
        let body = p.body();
        let w = svec(xs[a].cross(&f), f);
        let chain = model.support(body);
        for k in &chain[..chain.len() - skip] {
            moment_arms[k.index()] += ws.s_world[k.index()].dot(&w);
        }
        moving_point_terms(ws, p, body, q, &f, moment_arms);
    }
    let speed = moment_arms.iter().zip(u).map(|(a, b)| a * b).sum();
    for m in moment_arms.iter_mut() {
        *m = -*m;
    }
    (length, speed)
}

/// [`path_kinematics_into`] for a path with wraps, as OpenSim computes it on the current path
/// (tangent points fixed on the wrap object's body, `PathWrapPoint`):
/// * moment arms by `GeometryPath::produceForces` (the `MomentArmSolver`'s forces): a unit
///   tension along each segment between elements on different bodies (a surface arc is on one
///   body, so carries none), acting at the elements' current locations, plus a moving point's
///   `f . dP/dq`;
/// * speed by `computeLengtheningSpeed`: the relative velocity of every consecutive pair along
///   its direction (with moving points' own motion).
///
/// Directions use the positions OpenSim uses ([`Current`]); where these are the current ones
/// (always, but for some paths with several wraps) speed is `-sum(r_k u_k)` exactly.
#[inline(never)]
fn wrapped_kinematics(
    model: &Model,
    ws: &Workspace,
    path: &GeometryPath,
    q: &[f64],
    u: &[f64],
    moment_arms: &mut [f64],
) -> (f64, f64) {
    let c = wrapped_path(model, ws, path, q);
    let (elems, g) = (&c.elems, &c.ground);
    let n = elems.len();
    if n < 2 {
        return (0.0, 0.0);
    }
    // Unit direction of a -> a + 1 from OpenSim's positions (zero if coincident).
    let unit = |a: usize| -> Vec3 {
        let seg = g[a + 1] - g[a];
        let l = seg.norm();
        if l > 0.0 { seg / l } else { Vec3::zeros() }
    };
    let mut speed_raw = vec![0.0; moment_arms.len()];
    // The forces of a path sum to a zero wrench when directions and points agree: then the
    // coordinates that move every element alike get zero (see path_kinematics_into).
    let exact = elems.iter().zip(g).all(|(e, x)| e.x == *x);
    let skip = if exact {
        let mut common = elems[0].body;
        for e in &elems[1..] {
            common = common_ancestor(model, common, e.body);
        }
        model.support(common).len()
    } else {
        0
    };
    for a in 0..n {
        let e = &elems[a];
        let before = if a > 0 { unit(a - 1) } else { Vec3::zeros() };
        let after = if a + 1 < n { unit(a) } else { Vec3::zeros() };
        let split = |a: usize, b: usize| elems[a].body != elems[b].body;
        let f_ma = (if a > 0 && split(a - 1, a) {
            before
        } else {
            Vec3::zeros()
        }) - (if a + 1 < n && split(a, a + 1) {
            after
        } else {
            Vec3::zeros()
        });
        let f_sp = before - after;
        let chain = model.support(e.body);
        for (f, out) in [(f_ma, &mut *moment_arms), (f_sp, &mut speed_raw[..])] {
            if f == Vec3::zeros() {
                continue;
            }
            let w = svec(e.x.cross(&f), f);
            for k in &chain[..chain.len() - skip] {
                out[k.index()] += ws.s_world[k.index()].dot(&w);
            }
            if e.point == usize::MAX {
                continue;
            }
            moving_point_terms(ws, &path.points[e.point], e.body, q, &f, out);
        }
    }
    let speed = speed_raw.iter().zip(u).map(|(a, b)| a * b).sum();
    for m in moment_arms.iter_mut() {
        *m = -*m;
    }
    (c.length, speed)
}

/// For a moving path point (location a function of a coordinate), adds `f . dx/dq_c` for its
/// coordinates `c` to `out` (`f` in ground, on `body`); nothing for other points.
fn moving_point_terms(
    ws: &Workspace,
    p: &PathPoint,
    body: talus_model::BodyId,
    q: &[f64],
    f: &Vec3,
    out: &mut [f64],
) {
    if let PathPoint::Moving { components, .. } = p {
        let r = ws.body_pose[body.index()].r;
        for (i, comp) in components.iter().enumerate() {
            if let Some((c, func)) = comp {
                let mut d = Vec3::zeros();
                d[i] = func.d1(q[c.index()]);
                out[c.index()] += f.dot(&(r * d));
            }
        }
    }
}

/// The deepest body that is an ancestor of (or equal to) both `a` and `b`.
fn common_ancestor(model: &Model, a: BodyId, b: BodyId) -> BodyId {
    // Bodies are ordered so that a parent's index is below its children's: climb the larger.
    let (mut a, mut b) = (a, b);
    while a != b {
        if a.index() > b.index() {
            a = model.body(a).parent.unwrap_or(BodyId(0));
        } else {
            b = model.body(b).parent.unwrap_or(BodyId(0));
        }
    }
    a
}

/// Ligament tension (N) at path length `length` (m): the ligament's law at the engineering
/// strain `L/L0 - 1`; zero at or below the resting length. For the OpenSim curve law this is
/// `Ligament::getTension` exactly (`pcsa_force * curve(L/L0)`).
pub fn ligament_tension(lig: &Ligament, length: f64) -> f64 {
    if length <= lig.resting_length {
        return 0.0;
    }
    match &lig.law {
        // Evaluate at L/L0 itself (not 1 + eps) so the curve sees OpenSim's exact argument.
        talus_model::LigamentLaw::Curve { pcsa_force, curve } => {
            curve.value(length / lig.resting_length) * pcsa_force
        }
        law => law.tension(length / lig.resting_length - 1.0),
    }
}
