//! OpenSim's `Model::scale`: geometry, inertial properties, subject mass, path-length
//! dependent properties.

use talus_dynamics::{Workspace, path_length};
use talus_model::{
    ActuatorId, BodyId, Function, GeometryPath, JointId, JointType, LigamentId, MarkerId, Mat3,
    Model, MuscleId, Vec3, WrapShape,
};

use talus_trial::{Diagnostics, WarningCode};

use super::ScaleFactors;
use crate::ToolError;

/// The default pose: every coordinate at its default value, then each enforced coupler's
/// dependent coordinate set from its independent one, along the coupler chains
/// ([`talus_dynamics::Coupling::satisfy`]; OpenSim assembles the default state, which
/// satisfies the couplers).
pub fn default_pose(model: &Model) -> Vec<f64> {
    let mut q = model.default_q();
    talus_dynamics::Coupling::new(model).satisfy(model, &mut q);
    q
}

fn path_lengths<'a>(
    model: &Model,
    ws: &Workspace,
    q: &[f64],
    paths: impl Iterator<Item = &'a GeometryPath>,
) -> Vec<f64> {
    paths.map(|p| path_length(model, ws, p, q)).collect()
}

/// Simbody's `isNumericallyEqual` with its default tolerance (`SignificantReal`, relative to
/// the larger magnitude, at least 1).
fn numerically_equal(a: f64, b: f64) -> bool {
    let tol = f64::EPSILON.powf(7.0 / 8.0);
    (a - b).abs() <= tol * a.abs().max(b.abs()).max(1.0)
}

/// OpenSim's `Body::scaleInertialProperties(scaleFactors, scaleMass)`: returns the new
/// (mass, inertia). Equal factors: inertia times `s^2` (and the volume factor if the mass is
/// scaled). Unequal: the body is taken as a cylinder about its smallest principal diagonal
/// term, its radius and length recovered from the diagonal, scaled, and the diagonal
/// recomputed; products of inertia are scaled by the two factors of their axes.
pub fn scale_inertia(mass: f64, inertia: &Mat3, s: &Vec3, scale_mass: bool) -> (f64, Mat3) {
    let unscaled = mass;
    let vol = (s[0] * s[1] * s[2]).abs();
    let m = if scale_mass { mass * vol } else { mass };
    let mut i = *inertia;
    if m <= f64::EPSILON {
        return (m, Mat3::zeros());
    }
    if numerically_equal(s[0], s[1]) && numerically_equal(s[1], s[2]) {
        if scale_mass {
            i *= vol;
        }
        i *= s[0] * s[0];
        return (m, i);
    }
    let axis = if i[(0, 0)] <= i[(1, 1)] {
        if i[(0, 0)] <= i[(2, 2)] { 0 } else { 2 }
    } else if i[(1, 1)] <= i[(2, 2)] {
        1
    } else {
        2
    };
    let term = 2.0 * i[(axis, axis)] / unscaled;
    let radius = if term < 0.0 { 0.0 } else { term.sqrt() };
    let oa = if axis == 0 { 1 } else { 0 };
    let term = 12.0 * (i[(oa, oa)] - 0.25 * unscaled * radius * radius) / unscaled;
    let mut length = if term < 0.0 { 0.0 } else { term.sqrt() };
    length *= s[axis];
    let (u, v) = match axis {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    };
    let rad_sqr = radius * s[u] * radius * s[v];
    let side = m * (length * length / 12.0 + 0.25 * rad_sqr);
    for k in 0..3 {
        i[(k, k)] = if k == axis { 0.5 * m * rad_sqr } else { side };
    }
    for r in 0..3 {
        for c in 0..3 {
            if r != c {
                i[(r, c)] *= s[r] * s[c];
                if scale_mass {
                    i[(r, c)] *= vol;
                }
            }
        }
    }
    (m, i)
}

fn scale_function(f: &mut Function, factor: f64) {
    if let Function::Multiplier { scale, .. } = f {
        *scale *= factor;
    } else {
        let inner = std::mem::replace(f, Function::Constant(0.0));
        *f = Function::Multiplier {
            scale: factor,
            inner: Box::new(inner),
        };
    }
}

/// OpenSim's `Model::scale(state, scaleSet, preserveMassDist, finalMass)` on a copy of `model`.
///
/// With `s_B` the factors of body B (ground: 1):
/// * centres of mass `c_B *= s_B`; joint frame F's origin `*= s_parent`, M's `*= s_child`;
/// * CustomJoint translation functions (axes 4-6) that are not the identity `q -> q`: wrapped
///   in (or multiplied into) a `MultiplierFunction` with factor `|axis| . s_parent`;
/// * markers, path points (fixed and conditional: location; moving: the functions of the
///   coordinate-driven components only, as OpenSim), wrap-object origins: `*= s_B` of their
///   body; wrap-object dimensions as OpenSim's `extendScale` of each shape (with `f_i =
///   |R e_i * s_B|` the factor along wrap axis i: cylinder radius `*(f_x + f_y)/2`, length
///   `*f_z`; sphere radius `*mean(s_B)`; ellipsoid radii `*f_i`; torus radii `*(f_x + f_y)/2`);
/// * inertial properties by `scale_inertia` (OpenSim's `Body::scaleInertialProperties`), masses scaled by `|s_x s_y s_z|` unless
///   `preserve_mass_distribution`; then, if `subject_mass > 0`, every mass and inertia times
///   `subject_mass / total`;
/// * ligament resting lengths, muscle optimal fibre and tendon slack lengths times
///   `L_scaled / L_generic`, both path lengths in [`super::default_pose`] (thesis eq. 3.5;
///   OpenSim's `Ligament`, `Muscle`, `Blankevoort1991Ligament::extendPostScale`). Path
///   actuators: only their path points.
///
/// Returns the scaled model and warnings (paths over wrap objects of a type talus does not
/// apply, whose path-length ratios can differ from OpenSim's).
///
/// # Errors
/// [`ToolError::ScaleFactorCount`] if the factors do not match the model,
/// [`ToolError::NonFiniteScaleFactor`], or [`ToolError::ScaledModel`] for an invalid body
/// (negative mass).
pub fn scale_model(
    model: &Model,
    factors: &ScaleFactors,
    preserve_mass_distribution: bool,
    subject_mass: f64,
) -> Result<(Model, Diagnostics), ToolError> {
    let nb = model.nbodies();
    if factors.factors.len() != nb {
        return Err(ToolError::ScaleFactorCount {
            found: factors.factors.len(),
            expected: nb,
        });
    }
    if let Some(i) = factors
        .factors
        .iter()
        .position(|s| s.iter().any(|v| !v.is_finite()))
    {
        let f = factors.factors[i];
        return Err(ToolError::NonFiniteScaleFactor {
            body: model.bodies()[i].name.clone(),
            factors: [f.x, f.y, f.z],
        });
    }
    let s = |b: BodyId| factors.factors[b.index()];
    // ---- pre-scale path lengths in the default pose ----
    let q0 = default_pose(model);
    let mut ws = Workspace::new(model);
    ws.update_positions(model, &q0);
    let lig0 = path_lengths(model, &ws, &q0, model.ligaments().iter().map(|l| &l.path));
    let mus0 = path_lengths(model, &ws, &q0, model.muscles().iter().map(|m| &m.path));
    let warnings = unsupported_wrap_warnings(model);
    let mut m = model.clone();
    scale_geometry(model, &mut m, &s)?;
    scale_wrap_objects(&mut m, &s);
    scale_inertial(&mut m, &s, preserve_mass_distribution, subject_mass)?;
    rescale_path_properties(&mut m, &lig0, &mus0);
    Ok((m, warnings))
}

/// Warnings for ligament and muscle paths over wrap objects of a type talus does not apply.
fn unsupported_wrap_warnings(model: &Model) -> Diagnostics {
    let mut warnings = Diagnostics::default();
    for (what, name, path) in model
        .ligaments()
        .iter()
        .map(|l| ("ligament", &l.name, &l.path))
        .chain(model.muscles().iter().map(|m| ("muscle", &m.name, &m.path)))
    {
        let unsupported: Vec<&str> = path
            .wraps
            .iter()
            .map(|w| model.wrap_object(w.wrap_object))
            .filter(|o| !o.shape.is_supported())
            .map(|o| o.name.as_str())
            .collect();
        if !unsupported.is_empty() {
            warnings.warn(
                WarningCode::Unsupported,
                Some(name),
                None,
                format!(
                    "{what} '{name}': its path wraps over {unsupported:?}, of a type talus does not apply, so its length ratio may differ from OpenSim's"
                ),
            );
        }
    }
    warnings
}

/// Geometry of `m` (a copy of `model`) by the factors `s` of each body: centres of mass,
/// joint frames and translation functions, markers, path points.
fn scale_geometry(
    model: &Model,
    m: &mut Model,
    s: &dyn Fn(BodyId) -> Vec3,
) -> Result<(), ToolError> {
    let nb = model.nbodies();
    for b in 1..nb {
        let id = BodyId(b as u32);
        let body = &model.bodies()[b];
        let sb = s(id);
        m.set_mass_properties(id, body.mass, body.com.component_mul(&sb), body.inertia)?;
    }
    for (j, joint) in model.joints().iter().enumerate() {
        let sp = s(joint.parent);
        let sc = s(joint.child);
        let jm = m.joint_mut(JointId(j as u32));
        jm.parent_from_f.p = jm.parent_from_f.p.component_mul(&sp);
        jm.child_from_m.p = jm.child_from_m.p.component_mul(&sc);
        if joint.joint_type == JointType::Custom {
            let [_, _, _, f4, f5, f6] = jm.functions;
            for (k, f) in [f4, f5, f6].into_iter().enumerate() {
                if *f == Function::identity() {
                    continue; // a degree of freedom: q itself is the translation
                }
                let axis = joint.transform.axes[3 + k].axis;
                scale_function(f, axis.abs().dot(&sp));
            }
        }
    }
    for k in 0..model.markers().len() {
        let mk = m.marker_mut(MarkerId(k as u32));
        let sb = s(mk.body);
        *mk.location = mk.location.component_mul(&sb);
    }
    let scale_points = |points: Vec<talus_model::edit::PathPointMut<'_>>| {
        for p in points {
            let sb = s(p.body);
            if p.functions.iter().any(Option::is_some) {
                // Moving point: only the coordinate-driven components (OpenSim).
                for (a, f) in p.functions.into_iter().enumerate() {
                    if let Some(f) = f {
                        scale_function(f, sb[a]);
                    }
                }
            } else {
                *p.location = p.location.component_mul(&sb);
            }
        }
    };
    for k in 0..model.ligaments().len() {
        scale_points(m.ligament_mut(LigamentId(k as u32)).points);
    }
    for k in 0..model.actuators().len() {
        scale_points(m.actuator_mut(ActuatorId(k as u32)).points);
    }
    for k in 0..model.muscles().len() {
        scale_points(m.muscle_mut(MuscleId(k as u32)).points);
    }
    Ok(())
}

/// Wrap-object origins and dimensions (OpenSim's `extendScale` of each shape).
fn scale_wrap_objects(m: &mut Model, s: &dyn Fn(BodyId) -> Vec3) {
    for k in 0..m.wrap_objects().len() {
        let w = m.wrap_object_mut(k);
        let sb = s(w.body);
        if sb == Vec3::repeat(1.0) {
            continue;
        }
        // OpenSim's WrapObject::extendScale and the shapes' own: the origin by the body's
        // factors; dimensions by the factors seen along the wrap frame's axes, |R e_i * s|
        // (R: the frame's orientation in the body, as the unscaled properties give it).
        w.body_from_wrap.p = w.body_from_wrap.p.component_mul(&sb);
        let r = w.body_from_wrap.r;
        let along = |i: usize| r.column(i).component_mul(&sb).norm();
        match w.shape {
            WrapShape::Cylinder { radius, length } => {
                *radius *= (along(0) + along(1)) * 0.5;
                *length *= along(2);
            }
            WrapShape::Sphere { radius } => *radius *= sb.sum() / 3.0,
            WrapShape::Ellipsoid { radii } => {
                for i in 0..3 {
                    radii[i] *= along(i);
                }
            }
            WrapShape::Unsupported { kind, dimensions } => {
                if kind == "WrapTorus" {
                    // WrapTorus::extendScale: both radii by the x-y average.
                    let f = (along(0) + along(1)) * 0.5;
                    for d in dimensions.iter_mut() {
                        *d *= f;
                    }
                }
            }
        }
    }
}

/// Masses and inertias (`Body::scaleInertialProperties`), then the subject-mass rescaling.
fn scale_inertial(
    m: &mut Model,
    s: &dyn Fn(BodyId) -> Vec3,
    preserve_mass_distribution: bool,
    subject_mass: f64,
) -> Result<(), ToolError> {
    let nb = m.nbodies();
    for b in 1..nb {
        let id = BodyId(b as u32);
        let body = m.bodies()[b].clone();
        let (mass, inertia) = scale_inertia(
            body.mass,
            &body.inertia,
            &s(id),
            !preserve_mass_distribution,
        );
        m.set_mass_properties(id, mass, body.com, inertia)?;
    }
    if subject_mass > 0.0 {
        let total = m.total_mass();
        if total > 0.0 {
            let k = subject_mass / total;
            for b in 1..nb {
                let id = BodyId(b as u32);
                let body = m.bodies()[b].clone();
                m.set_mass_properties(id, body.mass * k, body.com, body.inertia * k)?;
            }
        }
    }
    Ok(())
}

/// Ligament resting lengths and muscle fibre and tendon lengths times the ratio of the path
/// lengths in the scaled and the generic default pose (`lig0`, `mus0`).
fn rescale_path_properties(m: &mut Model, lig0: &[f64], mus0: &[f64]) {
    let q1 = default_pose(m);
    let mut ws1 = Workspace::new(m);
    ws1.update_positions(m, &q1);
    let lig1 = path_lengths(m, &ws1, &q1, m.ligaments().iter().map(|l| &l.path));
    let mus1 = path_lengths(m, &ws1, &q1, m.muscles().iter().map(|x| &x.path));
    for k in 0..lig0.len() {
        if lig0[k] > 0.0 {
            let r = lig1[k] / lig0[k];
            *m.ligament_mut(LigamentId(k as u32)).resting_length *= r;
        }
    }
    for k in 0..mus0.len() {
        if mus0[k] > 0.0 {
            let r = mus1[k] / mus0[k];
            let mm = m.muscle_mut(MuscleId(k as u32));
            *mm.optimal_fiber_length *= r;
            *mm.tendon_slack_length *= r;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inertia_equal_factors_is_s_squared_times_volume() {
        let i = Mat3::new(1.0, 0.1, 0.2, 0.1, 2.0, 0.3, 0.2, 0.3, 3.0);
        let (m, j) = scale_inertia(2.0, &i, &Vec3::new(1.5, 1.5, 1.5), true);
        // exact arithmetic on representable values: 1.5^3 = 3.375 exactly
        assert_eq!(m, 2.0 * 3.375);
        assert!((j - i * 3.375 * 2.25).abs().max() < 1e-15);
        let (m, j) = scale_inertia(2.0, &i, &Vec3::new(1.5, 1.5, 1.5), false);
        assert_eq!(m, 2.0);
        assert!((j - i * 2.25).abs().max() < 1e-15);
    }

    #[test]
    fn inertia_unequal_factors_cylinder_rule() {
        // A solid cylinder along y: radius r, length l, mass m.
        let (mass, r, l) = (3.0f64, 0.05f64, 0.4f64);
        let side = mass * (l * l / 12.0 + 0.25 * r * r);
        let i = Mat3::from_diagonal(&Vec3::new(side, 0.5 * mass * r * r, side));
        let s = Vec3::new(1.0, 2.0, 1.0);
        let (m2, j) = scale_inertia(mass, &i, &s, false);
        assert_eq!(m2, mass);
        // Doubling the length of a cylinder along y: I_yy unchanged, I_xx = m (4 l^2/12 + r^2/4).
        let want = mass * (4.0 * l * l / 12.0 + 0.25 * r * r);
        // 1e-14 relative: a few roundings in the radius/length recovery
        assert!((j[(0, 0)] - want).abs() < 1e-14 * want);
        assert!((j[(1, 1)] - i[(1, 1)]).abs() < 1e-14 * i[(1, 1)]);
    }
}
