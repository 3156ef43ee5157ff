"""OpenSim 4.6's InverseDynamicsTool on a small model with coordinate forces.

Writes, into crates/talus-tools/tests/fixtures/coordinate_forces/:

* ``coordinate_forces.osim``: ground -> ``thigh`` (PinJoint ``hip``, ``hip_flex``) ->
  ``shank`` (PinJoint ``knee``, ``knee_angle``) -> ``foot`` (SliderJoint ``slide``, ``foot_tx``),
  with a CoordinateLimitForce on ``hip_flex`` (limits in degrees, stiffness and damping per
  degree), a SpringGeneralizedForce on ``knee_angle`` (in the ForceSet), and, under the
  model's ``<components>``, a CoordinateLimitForce on the translational ``foot_tx`` (metres)
  and a SpringGeneralizedForce on ``hip_flex``;
* ``coordinate_forces_motion.mot``: a smooth motion (sums of sines, 201 rows at 100 Hz,
  degrees for rotations) that drives each coordinate through both limits of its limit force
  and into their transitions;
* ``coordinate_forces_id.sto``: the tool with its default ``forces_to_exclude`` (``Muscles``),
  no filter: every coordinate force applies;
* ``coordinate_forces_id_off.sto``: the same with every force switched off (``appliesForce``
  false): the difference to the above is each coordinate's sum of coordinate forces;
* ``point_springs.osim``: the same chain with two PointToPointSprings (ground -> shank in the
  ForceSet, thigh -> foot under ``<components>``), and ``point_springs_id.sto``,
  ``point_springs_id_off.sto``: the tool on the same motion, with and without them;
* ``expression_forces.osim``: the chain with two ExpressionBasedCoordinateForces
  (``EXPRESSIONS``, one in the ForceSet, one under ``<components>``), and
  ``expression_forces_id.sto``, ``expression_forces_id_off.sto`` likewise;
* ``prescribed_forces.osim``: the chain with two PrescribedForces (local and global force,
  point and torque; ``build_prescribed_model``), ``prescribed_forces_id.sto``,
  ``prescribed_forces_id_off.sto`` likewise.

With ``OPENSIM_CORE`` set to a checkout of opensim-core, also, per model of
``OPENSIM_CORE_MODELS`` (public opensim-core repository, Apache-2.0; read there, not copied),
``opensim-core_<model>_motion.mot`` (every unlocked coordinate a sine; one with a
CoordinateLimitForce sweeps 2 transitions beyond both its limits, the others +-10 degrees or
+-2 cm about their default), ``opensim-core_<model>_id.sto`` (the tool, default
``forces_to_exclude``, no filter; the types in ``OFF`` switched off first, and named in) and
``opensim-core_<model>.json`` (``model``: the path in that repository; ``off``: those types).

Run from any folder (OpenSim writes opensim.log into the current folder, so use a temporary one):
    cd $(mktemp -d) && OPENSIM_CORE=/path/to/opensim-core /work/main/.venv-osim/bin/python \
        /path/to/tools/opensim_coordinate_forces_reference.py
"""

import json
import math
import os

import opensim as osim

HERE = os.path.dirname(os.path.abspath(__file__))
FIXTURES = os.path.join(HERE, "..", "crates", "talus-tools", "tests", "fixtures",
                        "coordinate_forces")
DT = 0.01
NROWS = 201
# q(t) = a + b sin(2 pi f t + phi) (degrees for rotations, m for foot_tx).
MOTION = {
    "hip_flex": (5.0, 40.0, 0.7, 0.2),
    "knee_angle": (-40.0, 35.0, 1.1, -0.4),
    "foot_tx": (0.0, 0.06, 0.9, 0.5),
}


def v3(x, y, z):
    return osim.Vec3(x, y, z)


def build_bodies(name):
    """The hip-knee-slider chain; returns the model and its bodies."""
    m = osim.Model()
    m.setName(name)
    g = m.getGround()
    thigh = osim.Body("thigh", 8.0, v3(0, -0.2, 0), osim.Inertia(0.12, 0.03, 0.12))
    shank = osim.Body("shank", 3.5, v3(0, -0.19, 0), osim.Inertia(0.05, 0.005, 0.05))
    foot = osim.Body("foot", 1.2, v3(0.05, -0.02, 0), osim.Inertia(0.004, 0.004, 0.003))
    for b in (thigh, shank, foot):
        m.addBody(b)
    hip = osim.PinJoint("hip", g, v3(0, 0.9, 0), v3(0, 0, 0), thigh, v3(0, 0, 0), v3(0, 0, 0))
    hip.updCoordinate().setName("hip_flex")
    knee = osim.PinJoint("knee", thigh, v3(0, -0.4, 0), v3(0, 0, 0), shank, v3(0, 0, 0),
                         v3(0, 0, 0))
    knee.updCoordinate().setName("knee_angle")
    slide = osim.SliderJoint("slide", shank, v3(0, -0.4, 0), v3(0, 0, 0), foot, v3(0, 0, 0),
                             v3(0, 0, 0))
    slide.updCoordinate().setName("foot_tx")
    for j in (hip, knee, slide):
        m.addJoint(j)
    return m, (thigh, shank, foot)


def build_spring_model():
    """The chain with PointToPointSprings: ground -> shank in the ForceSet, thigh -> foot
    under <components> (stretched and compressed by the motion)."""
    m, (thigh, shank, foot) = build_bodies("point_springs")
    s1 = osim.PointToPointSpring(m.getGround(), v3(0.3, 0.5, 0.1), shank, v3(0.02, -0.1, 0),
                                 300.0, 0.6)
    s1.setName("ground_shank")
    m.addForce(s1)
    s2 = osim.PointToPointSpring(thigh, v3(-0.05, -0.1, 0.02), foot, v3(0.04, 0.0, -0.01),
                                 900.0, 0.45)
    s2.setName("thigh_foot")
    m.addComponent(s2)
    m.finalizeConnections()
    return m


# ExpressionBasedCoordinateForces: polynomial, trigonometric, step-switched and max-clipped
# terms, Lepton's precedence (-, ^) exercised.
EXPRESSIONS = {
    "hip_expr": ("hip_flex", "-12*q^3 - 1.5*qdot + 0.8*sin(3*q) + step(q-0.3)*(-200*(q-0.3)^2)"),
    "foot_expr": ("foot_tx", "-3000*q - 25*qdot*abs(q) + max(0, -q-0.03)*5e4 - -q^2"),
}


def build_expression_model():
    """The chain with two ExpressionBasedCoordinateForces: hip_expr in the ForceSet,
    foot_expr under <components>."""
    m, _ = build_bodies("expression_forces")
    for i, (name, (coord, text)) in enumerate(EXPRESSIONS.items()):
        f = osim.ExpressionBasedCoordinateForce(coord, text)
        f.setName(name)
        if i == 0:
            m.addForce(f)
        else:
            m.addComponent(f)
    m.finalizeConnections()
    return m


def build_prescribed_model():
    """The chain with two PrescribedForces: ``shank_push`` in the ForceSet (force and torque
    in the shank's frame, point in the shank: SimmSplines and a polynomial of time),
    ``foot_pull`` under <components> (force in ground, point in ground, no torque)."""
    m, (thigh, shank, foot) = build_bodies("prescribed_forces")
    ts = [0.0, 0.5, 1.0, 1.5, 2.0]
    a = osim.PrescribedForce("shank_push", shank)
    a.set_forceIsGlobal(False)
    a.setForceFunctions(spline(ts, [20, -35, 10, 40, -5]), osim.Constant(-12.0),
                        osim.PolynomialFunction(osim.Vector([3.0, -8.0, 5.0])))
    a.setPointFunctions(osim.Constant(0.03), spline(ts, [-0.1, -0.2, -0.15, -0.3, -0.25]),
                        osim.Constant(0.01))
    a.setTorqueFunctions(osim.Constant(0.0), osim.Constant(1.5), spline(ts, [2, -4, 3, 0, 1]))
    m.addForce(a)
    b = osim.PrescribedForce("foot_pull", foot)
    b.set_pointIsGlobal(True)
    b.setForceFunctions(osim.LinearFunction(30.0, -20.0), spline(ts, [5, 60, -20, 15, 0]),
                        osim.Constant(4.0))
    b.setPointFunctions(osim.Constant(0.05), osim.LinearFunction(-0.05, 0.2), osim.Constant(0.0))
    m.addComponent(b)
    m.finalizeConnections()
    return m


def spline(xs, ys):
    s = osim.SimmSpline()
    for x, y in zip(xs, ys):
        s.addPoint(x, y)
    return s


def build_model():
    m, _ = build_bodies("coordinate_forces")
    # ForceSet: a limit force on the hip (degrees), a spring on the knee.
    m.addForce(osim.CoordinateLimitForce("hip_flex", 30.0, 20.0, -15.0, 12.0, 0.5, 4.0))
    knee_spring = osim.SpringGeneralizedForce("knee_angle")
    knee_spring.setName("knee_spring")
    knee_spring.setStiffness(40.0)
    knee_spring.setRestLength(-0.5)
    knee_spring.setViscosity(2.0)
    m.addForce(knee_spring)
    # <components>: a limit force on the slider (metres), a second spring on the hip.
    foot_limit = osim.CoordinateLimitForce("foot_tx", 0.03, 5000.0, -0.04, 8000.0, 30.0,
                                           0.01)
    foot_limit.setName("foot_limit")
    m.addComponent(foot_limit)
    hip_spring = osim.SpringGeneralizedForce("hip_flex")
    hip_spring.setName("hip_spring")
    hip_spring.setStiffness(15.0)
    hip_spring.setRestLength(0.1)
    hip_spring.setViscosity(0.7)
    m.addComponent(hip_spring)
    m.finalizeConnections()
    return m


def write_motion(path):
    names = list(MOTION)
    with open(path, "w") as f:
        f.write("coordinate_forces_motion\nversion=1\nnRows=%d\nnColumns=%d\ninDegrees=yes\n"
                "endheader\n" % (NROWS, len(names) + 1))
        f.write("time\t" + "\t".join(names) + "\n")
        for r in range(NROWS):
            t = r * DT
            row = [a + b * math.sin(2 * math.pi * fr * t + ph)
                   for a, b, fr, ph in MOTION.values()]
            f.write("%.17g\t" % t + "\t".join("%.17g" % v for v in row) + "\n")


def inverse_dynamics(model, motion, out_name):
    tool = osim.InverseDynamicsTool()
    tool.setName(out_name)
    tool.setModel(model)
    tool.setCoordinatesFileName(motion)
    tool.setLowpassCutoffFrequency(-1)
    tool.setStartTime(0.0)
    tool.setEndTime((NROWS - 1) * DT)
    excluded = osim.ArrayStr()
    excluded.append("Muscles")
    tool.setExcludedForces(excluded)
    tool.setResultsDir(FIXTURES)
    tool.setOutputGenForceFileName(out_name)
    if not tool.run():
        raise RuntimeError("InverseDynamicsTool failed for " + out_name)


# Models of opensim-core with the forces talus computes in ID (and no ScapulothoracicJoint,
# which talus does not read yet): its ankle-spring gait model (18 muscles, excluded; actuators
# at zero control), the Matlab passive walker (its HuntCrossleyForce contacts switched off:
# talus does not compute contacts yet, and names them), a toy model with a spring.
OPENSIM_CORE_MODELS = {
    "Applications/Analyze/tests/resources/subject01_adjusted_spring.osim": [],
    "Bindings/Java/Matlab/WalkerModel.osim": ["HuntCrossleyForce"],
    # A free block with two pinned links: a PointToPointSpring and a CoordinateLimitForce
    # (its HuntCrossleyForce and BushingForce off).
    "OpenSim/Simulation/Test/bouncing_block_30000.osim": ["HuntCrossleyForce", "BushingForce"],
}


def limit_forces(model):
    """Coordinate name -> (lower, upper, transition) of its CoordinateLimitForce, in the
    file's units."""
    out = {}
    fs = model.getForceSet()
    for i in range(fs.getSize()):
        c = osim.CoordinateLimitForce.safeDownCast(fs.get(i))
        if c is not None:
            out[c.get_coordinate()] = (c.getLowerLimit(), c.getUpperLimit(), c.getTransition())
    return out


def write_generic_motion(model, path, seed):
    s = model.initSystem()
    cset = model.getCoordinateSet()
    limits = limit_forces(model)
    cols = {}
    for i in range(cset.getSize()):
        c = cset.get(i)
        if c.getLocked(s):
            continue
        rot = c.getMotionType() == 1
        default = math.degrees(c.getDefaultValue()) if rot else c.getDefaultValue()
        if c.getName() in limits:
            lo, up, tr = limits[c.getName()]
            a, b = (lo + up) / 2, (up - lo) / 2 + 2 * tr
        else:
            a, b = default, (10.0 if rot else 0.02)
        cols[c.getName()] = (a, b, 0.6 + 0.1 * ((i + seed) % 5), 0.7 * i)
    names = list(cols)
    with open(path, "w") as f:
        f.write("motion\nversion=1\nnRows=%d\nnColumns=%d\ninDegrees=yes\nendheader\n"
                % (NROWS, len(names) + 1))
        f.write("time\t" + "\t".join(names) + "\n")
        for r in range(NROWS):
            t = r * DT
            row = [a + b * math.sin(2 * math.pi * fr * t + ph) for a, b, fr, ph in cols.values()]
            f.write("%.17g\t" % t + "\t".join("%.17g" % v for v in row) + "\n")


def opensim_core_reference(root):
    for seed, (rel, off_types) in enumerate(OPENSIM_CORE_MODELS.items()):
        name = "opensim-core_" + os.path.splitext(os.path.basename(rel))[0]
        motion = os.path.join(FIXTURES, name + "_motion.mot")
        write_generic_motion(osim.Model(os.path.join(root, rel)), motion, seed)
        model = osim.Model(os.path.join(root, rel))
        fs = model.updForceSet()
        for i in range(fs.getSize()):
            if fs.get(i).getConcreteClassName() in off_types:
                fs.get(i).set_appliesForce(False)
        inverse_dynamics(model, motion, name + "_id.sto")
        with open(os.path.join(FIXTURES, name + ".json"), "w") as f:
            json.dump({"model": rel, "off": off_types}, f)
            f.write("\n")


def switched_off(path):
    """The model at ``path`` with every force's appliesForce false."""
    off = osim.Model(path)
    off.finalizeFromProperties()
    paths = [c.getAbsolutePathString() for c in off.getComponentsList()
             if osim.Force.safeDownCast(c) is not None]
    for p in paths:
        osim.Force.safeDownCast(off.updComponent(p)).set_appliesForce(False)
    print(f"switched off {len(paths)} forces")
    return off


def main():
    os.makedirs(FIXTURES, exist_ok=True)
    path = os.path.join(FIXTURES, "coordinate_forces.osim")
    build_model().printToXML(path)
    motion = os.path.join(FIXTURES, "coordinate_forces_motion.mot")
    write_motion(motion)
    model = osim.Model(path)
    inverse_dynamics(model, motion, "coordinate_forces_id.sto")
    inverse_dynamics(switched_off(path), motion, "coordinate_forces_id_off.sto")
    springs = os.path.join(FIXTURES, "point_springs.osim")
    build_spring_model().printToXML(springs)
    inverse_dynamics(osim.Model(springs), motion, "point_springs_id.sto")
    inverse_dynamics(switched_off(springs), motion, "point_springs_id_off.sto")
    exprs = os.path.join(FIXTURES, "expression_forces.osim")
    build_expression_model().printToXML(exprs)
    inverse_dynamics(osim.Model(exprs), motion, "expression_forces_id.sto")
    inverse_dynamics(switched_off(exprs), motion, "expression_forces_id_off.sto")
    presc = os.path.join(FIXTURES, "prescribed_forces.osim")
    build_prescribed_model().printToXML(presc)
    inverse_dynamics(osim.Model(presc), motion, "prescribed_forces_id.sto")
    inverse_dynamics(switched_off(presc), motion, "prescribed_forces_id_off.sto")
    root = os.environ.get("OPENSIM_CORE")
    if root:
        opensim_core_reference(root)


if __name__ == "__main__":
    main()
