//! Wrapping of one straight path segment over one wrap object, as OpenSim 4.6 does it
//! (`WrapCylinder::wrapLine`, `WrapSphere::wrapLine`, `WrapEllipsoid::wrapLine` and the helpers
//! of `WrapMath`). Re-implemented from the published algorithm (Peter Loan's SIMM wrapping):
//! the same geometric constructions, thresholds and iteration limits, so that lengths agree
//! with OpenSim's to rounding. Everything here works in the wrap object's own frame (m).
//!
//! Quirks of the original that change results are kept on purpose and marked `OpenSim:`;
//! they are part of what "agrees with OpenSim" means.

use nalgebra::Matrix4;
use talus_model::{Vec3, WrapMethod, WrapQuadrant, WrapShape};

/// OpenSim's `WrapObject::WrapAction`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum WrapCode {
    /// The segment does not wrap.
    NoWrap,
    /// An end point is inside the object.
    InsideRadius,
    /// Wrapped, but another segment may wrap with a smaller length change.
    Wrapped,
    /// Wrapped and must be used (the straight line crosses the object).
    Mandatory,
}

/// A successful wrap of one segment, in the wrap frame.
#[derive(Debug, Clone, Copy)]
pub(crate) struct WrapHit {
    /// Tangent point nearest the segment's first point (m).
    pub r1: Vec3,
    /// Tangent point nearest the segment's second point (m).
    pub r2: Vec3,
    /// Length of the path on the surface from r1 to r2 (m). OpenSim: a sphere's far-side wrap
    /// gives a negative value (kept).
    pub length: f64,
}

/// Wraps the segment `p1 -> p2` (wrap frame, m) over `shape`. `single_wrap`: the path has
/// exactly one wrap (OpenSim then skips the cylinder's tangent-point refinement). Returns the
/// code and, for `Wrapped`/`Mandatory`, the tangent points and surface length.
pub(crate) fn wrap_line(
    shape: &WrapShape,
    quadrant: WrapQuadrant,
    method: WrapMethod,
    p1: Vec3,
    p2: Vec3,
    single_wrap: bool,
) -> (WrapCode, Option<WrapHit>) {
    let (axis, sign) = match quadrant {
        WrapQuadrant::All => (0usize, 0i32),
        WrapQuadrant::Half { axis, sign } => (axis as usize, if sign > 0 { 1 } else { -1 }),
    };
    let out = match shape {
        WrapShape::Cylinder { radius, length } => {
            cylinder(*radius, *length, axis, sign, p1, p2, single_wrap)
        }
        WrapShape::Sphere { radius } => sphere(*radius, axis, sign, p1, p2),
        WrapShape::Ellipsoid { radii } => ellipsoid(*radii, axis, sign, method, p1, p2),
        WrapShape::Unsupported { .. } => (WrapCode::NoWrap, None),
    };
    match out {
        // A wrap with non-finite results is no wrap (OpenSim would carry NaN into the path).
        (WrapCode::Wrapped | WrapCode::Mandatory, Some(h))
            if !(h.length.is_finite()
                && h.r1.iter().all(|v| v.is_finite())
                && h.r2.iter().all(|v| v.is_finite())) =>
        {
            (WrapCode::NoWrap, None)
        }
        o => o,
    }
}

// ---------------------------------------------------------------------------------------------
// WrapMath
// ---------------------------------------------------------------------------------------------

/// OpenSim's `DSIGN`: +1 for `a >= 0`, else -1 (NaN gives -1).
#[inline]
fn dsign(a: f64) -> i32 {
    if a >= 0.0 { 1 } else { -1 }
}

/// `WrapMath::NormalizeOrZero`: the unit vector and the norm; zero below machine epsilon.
#[inline]
fn normalize_or_zero(v: &Vec3) -> (Vec3, f64) {
    let mag = v.norm();
    if mag >= f64::EPSILON {
        (v * (1.0 / mag), mag)
    } else {
        (Vec3::zeros(), mag)
    }
}

/// `WrapMath::GetClosestPointOnLineToPoint`: the point of the line `line_pt + t line` closest
/// to `pt`, and `t` in units of `|line|`.
#[inline]
fn closest_point_on_line(pt: &Vec3, line_pt: &Vec3, line: &Vec3) -> (Vec3, f64) {
    let (v1, mag) = normalize_or_zero(&(pt - line_pt));
    let (v2, mag2) = normalize_or_zero(line);
    let t = v1.dot(&v2) * mag;
    (line_pt + v2 * t, t / mag2)
}

/// `WrapMath::CalcDistanceSquaredPointToLine`.
#[inline]
fn distance_sq_point_to_line(pt: &Vec3, line_pt: &Vec3, line: &Vec3) -> f64 {
    let d = line_pt - pt;
    let n = line.normalize();
    (d - n * d.dot(&n)).norm_squared()
}

/// 3x3 determinant of the rows `a`, `b`, `c`.
#[inline]
fn det3(a: &Vec3, b: &Vec3, c: &Vec3) -> f64 {
    a.dot(&b.cross(c))
}

/// `WrapMath::IntersectLines`: the closest points of the lines `p1 p2` and `p3 p4`, with their
/// parameters as fractions of `p1 p2` and `p3 p4`; `None` for parallel lines.
fn intersect_lines(p1: &Vec3, p2: &Vec3, p3: &Vec3, p4: &Vec3) -> Option<(Vec3, f64, Vec3, f64)> {
    let (vec1, mag1) = normalize_or_zero(&(p2 - p1));
    let (vec2, mag2) = normalize_or_zero(&(p4 - p3));
    let cross = vec1.cross(&vec2);
    let denom = cross.norm_squared();
    if denom.abs() <= ROUNDOFF_ERROR {
        return None;
    }
    let row0 = p3 - p1;
    let t = det3(&row0, &vec1, &cross) / denom;
    let p_int2 = p3 + vec2 * t;
    let s = det3(&row0, &vec2, &cross) / denom;
    let p_int1 = p1 + vec1 * s;
    Some((p_int1, s / mag1, p_int2, t / mag2))
}

/// `WrapMath::IntersectLineSegPlane` for the plane `n . x + d = 0`.
fn intersect_seg_plane(pt1: &Vec3, pt2: &Vec3, n: &Vec3, d: f64) -> Option<Vec3> {
    const LINE_EPSILON: f64 = 0.00001;
    let v = pt2 - pt1;
    let dot = v.dot(n);
    if dot.abs() < LINE_EPSILON {
        return None;
    }
    let t = (-d - n.dot(pt1)) / dot;
    if !(-LINE_EPSILON..=1.0 + LINE_EPSILON).contains(&t) {
        return None;
    }
    Some(pt1 + v * t)
}

/// OpenSim's `ROUNDOFF_ERROR` (`EQUAL_WITHIN_ERROR`).
const ROUNDOFF_ERROR: f64 = 0.0000000000002;

/// Rotation of `v` about z by `angle`.
#[inline]
fn rot_z(angle: f64, v: &Vec3) -> Vec3 {
    let (s, c) = angle.sin_cos();
    Vec3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z)
}

// ---------------------------------------------------------------------------------------------
// WrapCylinder
// ---------------------------------------------------------------------------------------------

/// `WrapCylinder::wrapLine`: the cylinder is infinite for the tangent construction; `length`
/// only rejects wraps whose two tangent points both lie beyond `|z| = length / 2`.
fn cylinder(
    radius: f64,
    length: f64,
    axis: usize,
    sign: i32,
    p1: Vec3,
    p2: Vec3,
    single_wrap: bool,
) -> (WrapCode, Option<WrapHit>) {
    let p0 = Vec3::new(0.0, 0.0, -1.0);
    let dn = Vec3::new(0.0, 0.0, 1.0);
    let r_sq = radius * radius;
    let constrained = sign != 0;
    if distance_sq_point_to_line(&p1, &p0, &dn) < r_sq
        || distance_sq_point_to_line(&p2, &p0, &dn) < r_sq
    {
        return (WrapCode::InsideRadius, None);
    }
    // Closest approach of the segment and the cylinder's axis segment.
    let cyl_start = Vec3::new(0.0, 0.0, -0.5 * length);
    let cyl_end = Vec3::new(0.0, 0.0, 0.5 * length);
    let (near12, t12, near00) = match intersect_lines(&p1, &p2, &cyl_start, &cyl_end) {
        Some((a, s, b, _)) => (a, s, b),
        None => (Vec3::repeat(f64::NAN), f64::NAN, Vec3::repeat(f64::NAN)),
    };
    let crosses = (near12 - near00).norm_squared() < r_sq && t12 > 0.0 && t12 < 1.0;
    let mut code = WrapCode::Wrapped;
    if !constrained {
        if crosses {
            code = WrapCode::Mandatory;
        } else {
            return (WrapCode::NoWrap, None);
        }
    }
    // Axis points closest to p1 and p2, and the two tangent candidates from each (in the
    // cross-section through the point).
    let (p11, _) = closest_point_on_line(&p1, &p0, &dn);
    let (p22, _) = closest_point_on_line(&p2, &p0, &dn);
    let candidates = |p: &Vec3, pa: &Vec3| -> (Vec3, Vec3, f64) {
        let (vv, pdist) = normalize_or_zero(&(p - pa));
        let sin_theta = radius / pdist;
        let d = radius * sin_theta;
        let pp = pa + vv * d;
        let h = (r_sq - d * d).sqrt();
        let uu = dn.cross(&vv);
        (pp + uu * h, pp - uu * h, pdist)
    };
    let (r1a, r1b, p11_dist) = candidates(&p1, &p11);
    let (r2a, r2b, p22_dist) = candidates(&p2, &p22);
    let (mut r1, mut r2);
    let mut far_side_wrap = false;
    let mut long_wrap = false;
    if constrained {
        let on = |v: &Vec3| dsign(v[axis]) == sign;
        if on(&p1) || on(&p2) {
            if crosses {
                code = WrapCode::Mandatory;
            } else if dsign(p1[axis]) != dsign(p2[axis]) && dsign(near12[axis]) != sign {
                code = WrapCode::Wrapped;
            } else {
                return (WrapCode::NoWrap, None);
            }
        }
        let (r1am, r1bm, r2am, r2bm) = (r1a - p11, r1b - p11, r2a - p22, r2b - p22);
        let alpha = (r1am.dot(&r2bm) / (r1am.norm() * r2bm.norm())).acos();
        let beta = (r1bm.dot(&r2am) / (r1bm.norm() * r2am.norm())).acos();
        // Choose the candidates on the active side; r1a/r1b decide first, then r2a/r2b.
        let a_pair = |far_if_alpha_gt: bool| (r1a, r2b, far_if_alpha_gt == (alpha > beta));
        let b_pair = |far_if_alpha_gt: bool| (r1b, r2a, far_if_alpha_gt == (alpha > beta));
        let (c1, c2, far) = match (on(&r1a), on(&r1b)) {
            (true, true) => {
                if on(&r2a) {
                    b_pair(false)
                } else {
                    a_pair(true)
                }
            }
            (true, false) => a_pair(true),
            (false, true) => b_pair(false),
            (false, false) => {
                if on(&r2a) {
                    b_pair(false)
                } else if on(&r2b) {
                    a_pair(true)
                } else if alpha > beta {
                    // None of the four candidates is on the active side.
                    (r1a, r2b, true)
                } else {
                    (r1b, r2a, true)
                }
            }
        };
        r1 = c1;
        r2 = c2;
        far_side_wrap = far;
        // Short wrap (less than half the cylinder) or long wrap.
        let sum_musc = (r1 - p1) + (r2 - p2);
        let sum_r = (r1 - p11) + (r2 - p22);
        if sum_r.dot(&sum_musc) < 0.0 {
            long_wrap = true;
        }
    } else {
        let n = |v: Vec3| normalize_or_zero(&v).0;
        let (r1am, r1bm, r2am, r2bm) = (n(r1a - p11), n(r1b - p11), n(r2a - p22), n(r2b - p22));
        let dot1 = r1am.dot(&r2am);
        let dot2 = r1am.dot(&r2bm);
        let dot3 = r1bm.dot(&r2am);
        let dot4 = r1bm.dot(&r2bm);
        (r1, r2) = if dot1 > dot2 && dot1 > dot3 && dot1 > dot4 {
            (r1a, r2a)
        } else if dot2 > dot3 && dot2 > dot4 {
            (r1a, r2b)
        } else if dot3 > dot4 {
            (r1b, r2a)
        } else {
            (r1b, r2b)
        };
    }
    // The apex: the cylinder edge in the plane through p1, p2 and the axis point under the
    // line point that divides p1 p2 in the ratio of the points' distances from the axis.
    let t = p11_dist / (p11_dist + p22_dist);
    let mpt = p1 + (p2 - p1) * t;
    let (axispt, _) = closest_point_on_line(&mpt, &p0, &dn);
    let (l1, _) = normalize_or_zero(&(p1 - axispt));
    let (l2, _) = normalize_or_zero(&(p2 - axispt));
    let plane_normal = l1.cross(&l2).normalize();
    let (plane_normal, _) = normalize_or_zero(&plane_normal);
    let (vert1, _) = normalize_or_zero(&dn.cross(&plane_normal));
    let (vert2, _) = normalize_or_zero(&plane_normal.cross(&dn));
    let apex1 = axispt + vert1 * radius;
    let apex2 = axispt + vert2 * radius;
    let dist1 = (mpt - apex1).norm_squared();
    let dist2 = (mpt - apex2).norm_squared();
    let apex = if far_side_wrap == (dist1 < dist2) {
        apex2
    } else {
        apex1
    };
    // Slide r1 and r2 along the cylinder (parallel to the axis) into the plane p1, p2, apex.
    let (uu, _) = normalize_or_zero(&(p1 - apex));
    let (vv, _) = normalize_or_zero(&(p2 - apex));
    let plane_normal = uu.cross(&vv).normalize();
    let d = -p1.dot(&plane_normal);
    let r1p = intersect_seg_plane(&(r1 - dn * 10.0), &(r1 + dn * 10.0), &plane_normal, d);
    let r2p = intersect_seg_plane(&(r2 - dn * 10.0), &(r2 + dn * 10.0), &plane_normal, d);
    // OpenSim: the "line" of these two tests has p22 (a position) as its direction.
    if let Some(r1p) = r1p {
        let (c, _) = closest_point_on_line(&r1p, &p11, &p22);
        if (c - p22).norm_squared() < (p11 - p22).norm_squared() {
            r1 = r1p;
        }
    }
    if let Some(r2p) = r2p {
        let (c, _) = closest_point_on_line(&r2p, &p11, &p22);
        if (c - p11).norm_squared() < (p22 - p11).norm_squared() {
            r2 = r2p;
        }
    }
    let half = length / 2.0;
    if (r1.z < -half || r1.z > half) && (r2.z < -half || r2.z > half) {
        return (WrapCode::NoWrap, None);
    }
    let len = spiral_path(radius, &p1, &p2, long_wrap, single_wrap, &mut r1, &mut r2);
    (
        code,
        Some(WrapHit {
            r1,
            r2,
            length: len,
        }),
    )
}

/// `WrapCylinder::_make_spiral_path`: the helix from r1 to r2 and its length. With more than
/// one wrap on the path, OpenSim first slides r1/r2 along the axis until the straight segments
/// meet the helix within 0.1 degree (at most 100 rounds, only for helices of at least two
/// 2 mm segments).
fn spiral_path(
    radius: f64,
    p1: &Vec3,
    p2: &Vec3,
    far_side_wrap: bool,
    single_wrap: bool,
    r1: &mut Vec3,
    r2: &mut Vec3,
) -> f64 {
    const MAX_ITERATIONS: usize = 100;
    let dn = Vec3::new(0.0, 0.0, 1.0);
    let sense = if far_side_wrap { -1.0 } else { 1.0 };
    let mut iterations = 0;
    loop {
        let r1a = Vec3::new(0.0, 0.0, r1.z);
        let r2a = Vec3::new(0.0, 0.0, r2.z);
        let axial_dist = (r2a - r1a).dot(&dn);
        let uu = *r1 - r1a;
        let vv = *r2 - r2a;
        let mut theta = uu.cross(&vv).dot(&dn).atan2(uu.dot(&vv));
        if far_side_wrap {
            theta = 2.0 * std::f64::consts::PI - theta;
        }
        let x = radius * theta;
        let len = (x * x + axial_dist * axial_dist).sqrt();
        if single_wrap {
            return len;
        }
        let n = ((len / 0.002) as i64).max(1);
        if n < 2 || iterations >= MAX_ITERATIONS {
            return len;
        }
        // The helix point at fraction t, rotated and lifted from the current r1.
        let spiral = |t: f64, r: &Vec3| rot_z(sense * t * theta, r) + dn * (t * axial_dist);
        let t = 1.0 / n as f64;
        let w1 = spiral(t, r1);
        let a1 = adjust_tangent_point(p1, &dn, r1, &w1);
        // OpenSim: this second point is taken from the r1 just adjusted.
        let w2 = spiral(1.0 - t, r1);
        let a2 = adjust_tangent_point(p2, &dn, r2, &w2);
        if !(a1 || a2) {
            return len;
        }
        iterations += 1;
    }
}

/// `WrapCylinder::_adjust_tangent_point`: if the angles of `pt1 -> r1` and `r1 -> w1` with
/// the axis differ by more than 0.1 degree, moves r1 1.5 times towards the closest approach of
/// the line `pt1 w1` to the axis-parallel line through r1.
fn adjust_tangent_point(pt1: &Vec3, dn: &Vec3, r1: &mut Vec3, w1: &Vec3) -> bool {
    let threshold = 0.1f64.to_radians();
    let (pr, _) = normalize_or_zero(&(*r1 - pt1));
    let (rw, _) = normalize_or_zero(&(w1 - *r1));
    let alpha = pr.dot(dn).acos();
    let omega = rw.dot(dn).acos();
    if (alpha - omega).abs() > threshold {
        let (p1a, _) = closest_point_on_line(pt1, r1, dn);
        let (w1a, _) = closest_point_on_line(w1, r1, dn);
        if let Some((_, _, p, _)) = intersect_lines(pt1, w1, &p1a, &w1a) {
            *r1 += (p - *r1) * 1.5;
        }
        true
    } else {
        false
    }
}

// ---------------------------------------------------------------------------------------------
// WrapSphere
// ---------------------------------------------------------------------------------------------

/// `WrapSphere::wrapLine` (sphere centred on the frame origin). Wraps only when the straight
/// segment crosses the sphere; the quadrant then chooses the side.
fn sphere(radius: f64, axis: usize, sign: i32, p1: Vec3, p2: Vec3) -> (WrapCode, Option<WrapHit>) {
    let p1m = p1;
    let p2m = p2;
    let ri = p1 - p2;
    let mp = -p2;
    if p1m.norm() < radius || p2m.norm() < radius {
        return (WrapCode::InsideRadius, None);
    }
    let a = ri.dot(&ri);
    let b = -2.0 * mp.dot(&ri);
    let c = mp.dot(&mp) - radius * radius;
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return (WrapCode::NoWrap, None);
    }
    let l1 = (-b + disc.sqrt()) / (2.0 * a);
    let l2 = (-b - disc.sqrt()) / (2.0 * a);
    if !(0.0 < l1 && l1 < 1.0 && 0.0 < l2 && l2 < 1.0) || l1 < l2 {
        return (WrapCode::NoWrap, None);
    }
    let (p1p2, _) = normalize_or_zero(&(p1 - p2));
    let (np2, _) = normalize_or_zero(&p2m);
    let hp2 = p1p2.cross(&np2);
    let n = if hp2.norm() < 0.00001 {
        // The line passes (within 1e-5 rad) through the centre. OpenSim reuses the previous
        // call's tangent points here (state it keeps between calls; NaN on a fresh model).
        // talus computes each pose on its own and wraps in the plane through the line and the
        // centre (or, for an exact hit, a plane containing the line): every such plane gives
        // the same length, so the length stays continuous.
        let h = if hp2.norm() > 1e-14 {
            hp2
        } else {
            let k = (0..3)
                .min_by(|&i, &j| p1p2[i].abs().total_cmp(&p1p2[j].abs()))
                .unwrap_or(0);
            p1p2.cross(&Vec3::ith(k, 1.0))
        };
        normalize_or_zero(&h).0
    } else {
        normalize_or_zero(&hp2).0
    };
    // Tangent candidates from a point: rotate the direction to the centre by +-asin(R/|p|)
    // about n (OpenSim builds this from the frame [n, y, z] and a rotation about its x).
    let tangents = |p: &Vec3| -> (Vec3, Vec3) {
        let (y, _) = normalize_or_zero(&(-p));
        let z = n.cross(&y);
        let pn = p.norm();
        let ang = (radius / pn).asin();
        let h = pn * ang.cos();
        // Column 1 of [n y z] * Rx(a)^T is y cos a - z sin a.
        let dir = |a: f64| y * a.cos() - z * a.sin();
        (p + dir(ang) * h, p + dir(-ang) * h)
    };
    let (r1a, r1b) = tangents(&p1);
    let (r2a, r2b) = tangents(&p2);
    let nz = |v: &Vec3| normalize_or_zero(v).0;
    let (r1am, r1bm, r2am, r2bm) = (nz(&r1a), nz(&r1b), nz(&r2a), nz(&r2b));
    let j1 = r1am.dot(&r2am);
    let j2 = r1am.dot(&r2bm);
    let j3 = r1bm.dot(&r2am);
    let j4 = r1bm.dot(&r2bm);
    let (mut r1, mut r2) = if j1 > j2 && j1 > j3 && j1 > j4 {
        (r1a, r2a)
    } else if j2 > j3 && j2 > j4 {
        (r1a, r2b)
    } else if j3 > j4 {
        (r1b, r2a)
    } else {
        (r1b, r2b)
    };
    let mut code = WrapCode::Wrapped;
    let mut far_side_wrap = false;
    if sign != 0 {
        let on = |v: &Vec3| dsign(v[axis]) == sign;
        if on(&p1) || on(&p2) {
            // OpenSim: `p1p2` points from p2 to p1, hence the sign flip; t is in metres.
            let (mm, tt) = closest_point_on_line(&Vec3::zeros(), &p1, &p1p2);
            let tt = -tt;
            if mm.norm_squared() < radius * radius && tt > 0.0 && tt < 1.0 {
                code = WrapCode::Mandatory;
            } else if dsign(p1[axis]) != dsign(p2[axis]) && dsign(mm[axis]) != sign {
                code = WrapCode::Wrapped;
            } else {
                return (WrapCode::NoWrap, None);
            }
        }
        if !on(&p1) || !on(&p2) {
            let mut wrapaxis = Vec3::zeros();
            wrapaxis[axis] = sign as f64;
            let (sum_musc, _) = normalize_or_zero(&(-p1 - p2));
            let r11;
            let r22;
            (r1, r11) = if r1am.dot(&sum_musc) > r1bm.dot(&sum_musc) {
                (r1a, r1b)
            } else {
                (r1b, r1a)
            };
            (r2, r22) = if r2am.dot(&sum_musc) > r2bm.dot(&sum_musc) {
                (r2a, r2b)
            } else {
                (r2b, r2a)
            };
            let (sum_musc, _) = normalize_or_zero(&((r1 - p1) + (r2 - p2)));
            if sum_musc.dot(&wrapaxis) < 0.0 {
                r1 = r11;
                r2 = r22;
            }
            let sum_musc = (r1 - p1) + (r2 - p2);
            let sum_r = r1 + r2;
            if sum_r.dot(&sum_musc) < 0.0 {
                far_side_wrap = true;
            }
        }
    }
    let (r1n, _) = normalize_or_zero(&r1);
    let (r2n, _) = normalize_or_zero(&r2);
    let mut angle = r1n.dot(&r2n).acos();
    if far_side_wrap {
        // OpenSim: the far-side angle is negated, so such a wrap has a negative length.
        angle = -(2.0 * std::f64::consts::PI - angle);
    }
    (
        code,
        Some(WrapHit {
            r1,
            r2,
            length: radius * angle,
        }),
    )
}

// ---------------------------------------------------------------------------------------------
// WrapEllipsoid
// ---------------------------------------------------------------------------------------------

const MU_BLEND_MIN: f64 = 0.7073;
const MU_BLEND_MAX: f64 = 0.9;
const NUM_FAN_SAMPLES: usize = 300;
const SV_BOUNDARY_BLEND: f64 = 0.3;
const ELLIPSOID_TINY: f64 = 0.00000001;

/// OpenSim's `SQR`.
#[inline]
fn sq(x: f64) -> f64 {
    x * x
}

#[inline]
fn equal_within_error(a: f64, b: f64) -> bool {
    (a - b).abs() <= ROUNDOFF_ERROR
}

/// `WrapEllipsoid::wrapLine` (ellipsoid centred on the frame origin with semi-axes `radii`).
/// All work is done in coordinates scaled by `3 / sum(radii)`, as OpenSim does. Wraps only when
/// the straight segment crosses the ellipsoid (always `Mandatory` then).
fn ellipsoid(
    radii: Vec3,
    axis: usize,
    sign: i32,
    method: WrapMethod,
    p1_in: Vec3,
    p2_in: Vec3,
) -> (WrapCode, Option<WrapHit>) {
    let factor = 3.0 / radii.sum();
    let p1 = p1_in * factor;
    let p2 = p2_in * factor;
    let m = Vec3::zeros();
    let a = radii * factor;
    let mut p1e = -1.0;
    let mut p2e = -1.0;
    for i in 0..3 {
        p1e += sq((p1[i] - m[i]) / a[i]);
        p2e += sq((p2[i] - m[i]) / a[i]);
    }
    if p1e < -0.0001 || p2e < -0.0001 {
        return (WrapCode::InsideRadius, None);
    }
    let p1p2 = p1 - p2;
    let (p1m, _) = normalize_or_zero(&(p1 - m));
    let (p2m, _) = normalize_or_zero(&(p2 - m));
    let ppm = p1m.dot(&p2m) - 1.0;
    if ppm.abs() < 0.0001 {
        return (WrapCode::NoWrap, None);
    }
    // Does the segment cross the ellipsoid?
    let f1 = p1p2.component_div(&a);
    let f2 = (p2 - m).component_div(&a);
    let aa = f1.dot(&f1);
    let bb = 2.0 * f1.dot(&f2);
    let cc = f2.dot(&f2) - 1.0;
    let disc = bb * bb - 4.0 * aa * cc;
    if disc < 0.0 {
        return (WrapCode::NoWrap, None);
    }
    let l1 = (-bb + disc.sqrt()) / (2.0 * aa);
    let l2 = (-bb - disc.sqrt()) / (2.0 * aa);
    if !(0.0 < l1 && l1 < 1.0 && 0.0 < l2 && l2 < 1.0) {
        return (WrapCode::NoWrap, None);
    }
    let mut r1 = p2 + p1p2 * l1;
    let mut r2 = p2 + p1p2 * l2;
    let closest = |u: &Vec3, special: i32| find_closest_point(&a, &radii, u, special);

    // ---- the wrapping plane: through p1, p2 and a surface point c1 ----
    let r1r2 = r2 - r1;
    let (mut mu, _) = normalize_or_zero(&p1p2);
    let mut t = Vec3::zeros();
    let mut t_sv = [Vec3::zeros(); 3];
    let mut t_c1 = [Vec3::zeros(); 3];
    for i in 0..3 {
        mu[i] = mu[i].abs();
        t[i] = (m[i] - r1[i]) / r1r2[i];
        t_sv[i] = r1 + r1r2 * t[i];
        t_c1[i] = closest(&t_sv[i], i as i32).unwrap_or(t_c1[i]);
    }
    let mut best_mu = 0;
    for i in 1..3 {
        if mu[i] > mu[best_mu] {
            best_mu = i;
        }
    }
    let mut c1 = Vec3::zeros();
    let mut sv = Vec3::zeros();
    let mut fan_weight = f64::NEG_INFINITY;
    if matches!(method, WrapMethod::Hybrid | WrapMethod::Axial) {
        if method == WrapMethod::Hybrid && mu[best_mu] > MU_BLEND_MIN {
            // Fade out the axial ("Frans") result when its sv nears the ends of r1 r2.
            let tb = t[best_mu];
            let s = if !(0.0..=1.0).contains(&tb) {
                0.0
            } else if tb < SV_BOUNDARY_BLEND {
                tb / SV_BOUNDARY_BLEND
            } else if tb > 1.0 - SV_BOUNDARY_BLEND {
                (1.0 - tb) / SV_BOUNDARY_BLEND
            } else {
                1.0
            };
            if s < 1.0 {
                mu[best_mu] = MU_BLEND_MIN + s * (mu[best_mu] - MU_BLEND_MIN);
            }
        }
        if method == WrapMethod::Axial || mu[best_mu] > MU_BLEND_MIN {
            c1 = t_c1[best_mu];
            sv = t_sv[best_mu];
        }
        if method == WrapMethod::Hybrid && mu[best_mu] < MU_BLEND_MAX {
            // Fan: average the directions from chord points to their closest surface points.
            let mut v_sum = Vec3::zeros();
            let mid = r1 + r1r2 * 0.5;
            for i in 1..NUM_FAN_SAMPLES - 1 {
                let tt = i as f64 / NUM_FAN_SAMPLES as f64;
                let s0 = r1 + r1r2 * tt;
                if let Some(c) = closest(&s0, -1) {
                    t_c1[0] = c;
                }
                let (v, _) = normalize_or_zero(&(t_c1[0] - s0));
                v_sum += v;
            }
            let (v_sum, _) = normalize_or_zero(&v_sum);
            t_c1[0] = mid + v_sum;
            if mu[best_mu] <= MU_BLEND_MIN {
                if let Some(c) = closest(&t_c1[0], -1) {
                    c1 = c;
                }
                sv = mid;
                fan_weight = 1.0;
            } else {
                let tt = (mu[best_mu] - MU_BLEND_MIN) / (MU_BLEND_MAX - MU_BLEND_MIN);
                let one_minus = 1.0 - tt;
                if let Some(c) = closest(&t_c1[0], -1) {
                    t_c1[1] = c;
                }
                t_c1[2] = c1 * tt + t_c1[1] * one_minus;
                sv = sv * tt + mid * one_minus;
                if let Some(c) = closest(&t_c1[2], -1) {
                    c1 = c;
                }
                fan_weight = one_minus;
            }
        }
    } else {
        sv = r1 + (r2 - r1) * 0.5;
        if let Some(c) = closest(&sv, -1) {
            c1 = c;
        }
    }
    let _ = sv; // OpenSim keeps sv for its next call only.
    // Start the tangent search from c1 (keeps the path on c1's side).
    let use_c1 = method != WrapMethod::Axial || (t[best_mu] > 0.0 && t[best_mu] < 1.0);
    if use_c1 {
        r1 = c1;
        r2 = c1;
    }
    if sign != 0 {
        let dist = c1[axis] - m[axis];
        if dsign(dist) != sign {
            let orig_c1 = c1;
            c1[axis] = -c1[axis];
            r1 = c1;
            r2 = c1;
            // OpenSim: comparing -inf with -inf this way is false, so an axial-only result
            // keeps fanWeight = -inf and skips the bisection below.
            if equal_within_error(fan_weight, f64::NEG_INFINITY) {
                fan_weight = 1.0 - (mu[best_mu] - MU_BLEND_MIN) / (MU_BLEND_MAX - MU_BLEND_MIN);
            }
            if fan_weight > 1.0 {
                fan_weight = 1.0;
            }
            if fan_weight > 0.0 {
                let bisection = (orig_c1[axis] + c1[axis]) / 2.0;
                c1[axis] += fan_weight * (bisection - c1[axis]);
                let tc1 = c1;
                if let Some(c) = closest(&tc1, -1) {
                    c1 = c;
                }
            }
        }
    }
    let p1c1 = p1 - c1;
    let (vs, _) = normalize_or_zero(&p1p2.cross(&p1c1));
    let vs4 = -vs.dot(&c1);
    calc_tangent_point(p1e, &mut r1, &p1, &m, &a, &vs, vs4);
    calc_tangent_point(p2e, &mut r2, &p2, &m, &a, &vs, vs4);
    let mut far_side_wrap = false;
    let mut len;
    loop {
        let (l, w1, w2, npts) =
            distance_on_ellipsoid(&r1, &r2, &m, &a, &vs, vs4, far_side_wrap, factor);
        len = l;
        if sign != 0 && npts > 2 && !far_side_wrap {
            // A wrong-way wrap: the first or last surface segment turns back.
            let (r1p1, _) = normalize_or_zero(&(p1 - r1));
            let (r1w1, _) = normalize_or_zero(&(w1 - r1));
            let (r2p2, _) = normalize_or_zero(&(p2 - r2));
            let (r2w2, _) = normalize_or_zero(&(w2 - r2));
            if r1p1.dot(&r1w1) > 0.0 || r2p2.dot(&r2w2) > 0.0 {
                far_side_wrap = true;
                continue;
            }
        }
        break;
    }
    if !len.is_finite() {
        // OpenSim's surface path would be empty (no wrap) for a non-finite length.
        return (WrapCode::NoWrap, None);
    }
    (
        WrapCode::Mandatory,
        Some(WrapHit {
            r1: r1 / factor,
            r2: r2 / factor,
            length: len / factor,
        }),
    )
}

/// `WrapEllipsoid::calcTangentPoint`: moves r1 (scaled coordinates) so that it stays in the
/// plane `vs . x + vs4 = 0`, on the ellipsoid, and the line p1 r1 is tangent there. A damped
/// Gauss-Newton iteration on four residuals, stopped at a squared residual of 1e-8 or after
/// 50 rounds (OpenSim's tolerance: the tangent point is only as exact as that).
fn calc_tangent_point(p1e: f64, r1: &mut Vec3, p1: &Vec3, m: &Vec3, a: &Vec3, vs: &Vec3, vs4: f64) {
    const MAXIT: usize = 50;
    const MAXIT2: usize = 1000;
    if p1e.abs() < 0.0001 {
        *r1 = *p1;
        return;
    }
    let a2 = a.component_mul(a);
    let nr = |r: &Vec3| (r - m).component_div(&a2) * 2.0;
    let residuals = |r: &Vec3, d1: f64| -> [f64; 4] {
        let nr1 = nr(r);
        let mut e1 = -1.0;
        for i in 0..3 {
            e1 += sq((r[i] - m[i]) / a[i]);
        }
        [vs.dot(r) + vs4, e1, nr1.dot(r) + d1, nr1.dot(p1) + d1]
    };
    let ssq_of = |e: &[f64; 4]| e[0] * e[0] + e[1] * e[1] + e[2] * e[2] + e[3] * e[3];
    let mut d1 = -nr(r1).dot(r1);
    let mut ee = residuals(r1, d1);
    let mut ssqo = ssq_of(&ee);
    let mut ssq = ssqo;
    let mut alpha = 0.01;
    let mut nit = 0;
    while ssq > ELLIPSOID_TINY && nit < MAXIT {
        nit += 1;
        let mut dedth = Matrix4::<f64>::zeros();
        for i in 0..3 {
            dedth[(i, 0)] = vs[i];
            dedth[(i, 1)] = 2.0 * (r1[i] - m[i]) / a2[i];
            dedth[(i, 2)] = 2.0 * (2.0 * r1[i] - m[i]) / a2[i];
            dedth[(i, 3)] = 2.0 * p1[i] / a2[i];
        }
        dedth[(3, 2)] = 1.0;
        dedth[(3, 3)] = 1.0;
        let (p1r1, _) = normalize_or_zero(&(p1 - *r1));
        let (p1m, _) = normalize_or_zero(&(p1 - m));
        let pcos = p1r1.dot(&p1m);
        let dd = if pcos > 0.1 {
            1.0 - pcos.powf(100.0)
        } else {
            1.0
        };
        let mut v = [0.0; 4];
        for (i, vi) in v.iter_mut().enumerate() {
            for (j, e) in ee.iter().enumerate() {
                *vi -= dedth[(i, j)] * e;
            }
        }
        let mut dedth2 = dedth * dedth.transpose();
        let diag = [
            dedth2[(0, 0)],
            dedth2[(1, 1)],
            dedth2[(2, 2)],
            dedth2[(3, 3)],
        ];
        let mut vt = [0.0; 4];
        let mut nit2 = 0;
        while ssq >= ssqo && nit2 < MAXIT2 {
            for (i, dg) in diag.iter().enumerate() {
                dedth2[(i, i)] = dg * (1.0 + alpha);
            }
            let inv = dedth2
                .try_inverse()
                .unwrap_or_else(|| Matrix4::repeat(f64::NAN));
            for (i, vti) in vt.iter_mut().enumerate() {
                *vti = 0.0;
                for (j, vj) in v.iter().enumerate() {
                    *vti += dd * inv[(i, j)] * vj / 16.0;
                }
            }
            for i in 0..3 {
                r1[i] += vt[i];
            }
            d1 += vt[3];
            ee = residuals(r1, d1);
            ssqo = ssq;
            ssq = ssq_of(&ee);
            alpha *= 4.0;
            nit2 += 1;
        }
        alpha /= 8.0;
        let mut fakt = 0.5;
        nit2 = 0;
        while ssq <= ssqo && nit2 < MAXIT2 {
            fakt *= 2.0;
            for i in 0..3 {
                r1[i] += vt[i] * fakt;
            }
            d1 += vt[3] * fakt;
            ee = residuals(r1, d1);
            ssqo = ssq;
            ssq = ssq_of(&ee);
            nit2 += 1;
        }
        for i in 0..3 {
            r1[i] -= vt[i] * fakt;
        }
        d1 -= vt[3] * fakt;
        ee = residuals(r1, d1);
        ssq = ssq_of(&ee);
        ssqo = ssq;
    }
}

/// `WrapEllipsoid::CalcDistanceOnEllipsoid` (scaled coordinates): the curve where the plane
/// `vs . x + vs4 = 0` cuts the ellipsoid, sampled from r1 to r2 by rays from the plane's
/// crossing of its most normal axis, about 1 mm apart (at most 499 segments); the length is the
/// sum of the chords (samples whose ray misses the surface are skipped, where OpenSim's
/// length becomes NaN). Returns the length and the second and second-to-last samples and the
/// number of samples (for the wrong-way test).
#[allow(clippy::too_many_arguments)]
fn distance_on_ellipsoid(
    r1: &Vec3,
    r2: &Vec3,
    m: &Vec3,
    a: &Vec3,
    vs: &Vec3,
    vs4: f64,
    far_side_wrap: bool,
    factor: f64,
) -> (f64, Vec3, Vec3, usize) {
    const DESIRED_SEG_LENGTH: f64 = 0.001;
    let len = (r1 - r2).norm() / factor;
    if len < DESIRED_SEG_LENGTH {
        return (len * factor, *r2, *r1, 2);
    }
    let ns = len / DESIRED_SEG_LENGTH;
    if !ns.is_finite() {
        return (f64::NAN, *r2, *r1, 0);
    }
    let n_segments = (ns as usize).min(499);
    let n_interior = n_segments - 1;
    let mut imax = 0;
    for i in 1..3 {
        if vs[i].abs() > vs[imax].abs() {
            imax = i;
        }
    }
    let mut u = Vec3::zeros();
    u[imax] = 1.0;
    let mu = (-vs.dot(m) - vs4) / vs.dot(&u);
    let a0 = m + u * mu;
    let (ar1, _) = normalize_or_zero(&(r1 - a0));
    let (ar2, _) = normalize_or_zero(&(r2 - a0));
    let phi0 = ar1.dot(&ar2).acos();
    let dphi = if far_side_wrap {
        -(2.0 * std::f64::consts::PI - phi0) / n_segments as f64
    } else {
        phi0 / n_segments as f64
    };
    let (vsz, _) = normalize_or_zero(&ar1.cross(&ar2));
    let vsy = vsz.cross(&ar1);
    let f2 = (a0 - m).component_div(a);
    let cc = f2.dot(&f2) - 1.0;
    let mut prev = *r1;
    let mut total = 0.0;
    let mut second = *r2;
    let mut second_last = *r1;
    for i in 0..n_interior {
        let phi = (i + 1) as f64 * dphi;
        let r = ar1 * phi.cos() + vsy * phi.sin();
        let f1 = r.component_div(a);
        let aa = f1.dot(&f1);
        let bb = 2.0 * f1.dot(&f2);
        let mu3 = (-bb + (bb * bb - 4.0 * aa * cc).sqrt()) / (2.0 * aa);
        let s = a0 + r * mu3;
        if i == 0 {
            second = s;
        }
        second_last = s;
        if !mu3.is_finite() {
            // The ray misses the ellipsoid (a0 outside it): OpenSim's sample, and so its
            // length, is NaN here; talus leaves the sample out (the chord spans the gap).
            continue;
        }
        total += (s - prev).norm();
        prev = s;
    }
    total += (r2 - prev).norm();
    if n_interior == 0 {
        // Samples are [r1, r2]: the second is r2 and the second-to-last is r1.
        second = *r2;
        second_last = *r1;
    }
    (total, second, second_last, n_segments + 1)
}

/// `WrapEllipsoid::findClosestPoint` (Eberly, Graphics Gems IV): the point of the ellipsoid
/// with semi-axes `a` (scaled) closest to `p`. A coordinate within 2e-13 of zero reduces the
/// problem to the ellipse of the other two axes (the narrowest such cross-section, measured on
/// the unscaled `radii`); `special` forces that axis. `None` when Newton's method does not
/// converge in 64 steps (OpenSim then leaves its output unchanged).
fn find_closest_point(a: &Vec3, radii: &Vec3, p: &Vec3, special: i32) -> Option<Vec3> {
    let mut special = special;
    if special < 0 {
        let mut min_sum = f64::INFINITY;
        for i in 0..3 {
            if equal_within_error(0.0, p[i]) {
                let sum: f64 = (0..3).filter(|&j| j != i).map(|j| radii[j]).sum();
                if min_sum > sum {
                    special = i as i32;
                    min_sum = sum;
                }
            }
        }
    }
    let (u, v, w) = (p.x, p.y, p.z);
    let (ea, eb, ec) = (a.x, a.y, a.z);
    match special {
        0 => {
            let (y, z) = closest_point_to_ellipse(eb, ec, v, w);
            return Some(Vec3::new(u, y, z));
        }
        1 => {
            let (z, x) = closest_point_to_ellipse(ec, ea, w, u);
            return Some(Vec3::new(x, v, z));
        }
        2 => {
            let (x, y) = closest_point_to_ellipse(ea, eb, u, v);
            return Some(Vec3::new(x, y, w));
        }
        _ => {}
    }
    let (a2, b2, c2) = (ea * ea, eb * eb, ec * ec);
    let (a2u2, b2v2, c2w2) = (a2 * u * u, b2 * v * v, c2 * w * w);
    let mut t = if sq(u / ea) + sq(v / eb) + sq(w / ec) < 1.0 {
        0.0
    } else {
        ea.max(eb).max(ec) * (u * u + v * v + w * w).sqrt()
    };
    for _ in 0..64 {
        let pp = t + a2;
        let qq = t + b2;
        let rr = t + c2;
        let (p2, q2, r2) = (pp * pp, qq * qq, rr * rr);
        let f = p2 * q2 * r2 - a2u2 * q2 * r2 - b2v2 * p2 * r2 - c2w2 * p2 * q2;
        if f.abs() < 1e-09 {
            return Some(Vec3::new(a2 * u / pp, b2 * v / qq, c2 * w / rr));
        }
        let (pq, pr, qr) = (pp * qq, pp * rr, qq * rr);
        let pqr = pp * qq * rr;
        let fp = 2.0
            * (pqr * (qr + pr + pq)
                - a2u2 * qr * (qq + rr)
                - b2v2 * pr * (pp + rr)
                - c2w2 * pq * (pp + qq));
        t -= f / fp;
    }
    None
}

/// `WrapEllipsoid::closestPointToEllipse` (Eberly): the point of the ellipse
/// `(x/a)^2 + (y/b)^2 = 1` closest to `(u, v)`, with OpenSim's special cases near the axes.
fn closest_point_to_ellipse(a: f64, b: f64, u: f64, v: f64) -> (f64, f64) {
    let (a2, b2) = (a * a, b * b);
    let (a2u2, b2v2) = (a2 * u * u, b2 * v * v);
    let near_x = equal_within_error(0.0, u);
    let near_y = equal_within_error(0.0, v);
    if near_x && near_y {
        return if a < b {
            (if u < 0.0 { -a } else { a }, v)
        } else {
            (u, if v < 0.0 { -b } else { b })
        };
    }
    if near_x {
        return if a >= b || v.abs() >= b - a2 / b {
            (u, if v >= 0.0 { b } else { -b })
        } else {
            let y = b2 * v / (b2 - a2);
            let ydb = y / b;
            (a * (1.0 - ydb * ydb).abs().sqrt(), y)
        };
    }
    if near_y {
        return if b >= a || u.abs() >= a - b2 / a {
            (if u >= 0.0 { a } else { -a }, v)
        } else {
            let x = a2 * u / (a2 - b2);
            let xda = x / a;
            (x, b * (1.0 - xda * xda).abs().sqrt())
        };
    }
    let mut t = if sq(u / a) + sq(v / b) < 1.0 {
        0.0
    } else {
        a.max(b) * (u * u + v * v).sqrt()
    };
    let (mut pp, mut qq) = (t + a2, t + b2);
    for _ in 0..64 {
        pp = t + a2;
        qq = t + b2;
        let f = pp * pp * qq * qq - a2u2 * qq * qq - b2v2 * pp * pp;
        if f.abs() < 1e-09 {
            break;
        }
        let fp = 2.0 * (pp * qq * (pp + qq) - a2u2 * qq - b2v2 * pp);
        t -= f / fp;
    }
    (a2 * u / pp, b2 * v / qq)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The straight line crossing a cylinder's axis wraps; the tangent points are on the
    /// surface and the wrap length is the arc between them.
    #[test]
    fn cylinder_planar_wrap_is_the_circle_arc() {
        let r = 0.05;
        let shape = WrapShape::Cylinder {
            radius: r,
            length: 1.0,
        };
        let p1 = Vec3::new(-0.2, 0.02, 0.0);
        let p2 = Vec3::new(0.2, 0.02, 0.0);
        let (code, hit) = wrap_line(&shape, WrapQuadrant::All, WrapMethod::Hybrid, p1, p2, true);
        assert_eq!(code, WrapCode::Mandatory);
        let h = hit.expect("wrapped");
        // Tangent points on the circle (construction is exact in a plane normal to the axis:
        // 1e-12 m allows rounding).
        assert!((h.r1.norm() - r).abs() < 1e-12);
        assert!((h.r2.norm() - r).abs() < 1e-12);
        assert!((h.r1 - p1).dot(&h.r1).abs() < 1e-12);
        let ang = h.r1.angle(&h.r2);
        assert!((h.length - r * ang).abs() < 1e-12);
    }

    /// A sphere's tangent points are on the sphere and tangent to the lines from the ends.
    #[test]
    fn sphere_tangent_points_are_tangent() {
        let r = 0.04;
        let shape = WrapShape::Sphere { radius: r };
        let p1 = Vec3::new(-0.2, 0.01, 0.005);
        let p2 = Vec3::new(0.15, 0.02, -0.01);
        let (code, hit) = wrap_line(&shape, WrapQuadrant::All, WrapMethod::Hybrid, p1, p2, true);
        assert_eq!(code, WrapCode::Wrapped);
        let h = hit.expect("wrapped");
        // Rounding only (closed-form construction): 1e-12 m.
        for (t, p) in [(h.r1, p1), (h.r2, p2)] {
            assert!((t.norm() - r).abs() < 1e-12);
            assert!((t - p).dot(&t).abs() < 1e-12);
        }
        assert!((h.length - r * h.r1.angle(&h.r2)).abs() < 1e-12);
    }

    /// The closest point on an ellipsoid satisfies the normal condition.
    #[test]
    fn ellipsoid_closest_point_is_normal() {
        let a = Vec3::new(1.4, 0.8, 0.8);
        let p = Vec3::new(1.0, 0.9, 0.4);
        let c = find_closest_point(&a, &a, &p, -1).expect("converges");
        let on = (c.x / a.x).powi(2) + (c.y / a.y).powi(2) + (c.z / a.z).powi(2) - 1.0;
        // Newton stopped at |f| < 1e-9 of a degree-6 polynomial: about 1e-9 on the surface.
        assert!(on.abs() < 1e-8, "{on}");
        let n = c.component_div(&a.component_mul(&a)).normalize();
        let d = (p - c).normalize();
        assert!(n.cross(&d).norm() < 1e-8);
    }
}
