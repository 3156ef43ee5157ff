"""Moment arms about coupled coordinates, from OpenSim 4.6's ``Muscle.computeMomentArm``.

OpenSim's ``MomentArmSolver`` lights up the speed of the coordinate of interest, projects the
speeds onto the constraint manifold (``projectU``: a CoordinateCouplerConstraint ties the
dependent's speed to the independent's), divides by the coordinate's projected speed (the
coupling vector C), and returns ``C^T J^T F`` for a unit tension: the derivative of ``-L``
along the constraint, about independent and dependent coordinates alike.

Writes, into crates/talus-tools/tests/fixtures/couplers/:

* ``coupler_knee.osim``: the model built here: a pin ``hip`` (ground -> thigh), a CustomJoint
  ``knee`` (thigh -> shank: a rotation ``knee_angle`` and two translations that follow it by
  SimmSplines, as in Rajagopal 2015), a CustomJoint ``patfem`` (thigh -> patella: a rotation
  ``pat_beta`` and a translation ``pat_ty``), and two couplers, a chain: ``pat_beta =
  spline(knee_angle)`` and ``pat_ty = poly(pat_beta)``. Muscles: ``vas`` (thigh -> patella),
  ``rf`` (ground -> thigh -> patella), ``ptend`` (patella -> shank), ``ham`` (thigh ->
  shank), ``glut`` (ground -> thigh).
* ``coupler_knee_motion.mot``: a smooth motion of ``hip_flex`` and ``knee_angle`` (sums of
  sines, 101 rows at 100 Hz, degrees), the dependents from the couplers;
  ``coupler_knee_motion_independent.mot``: the same without the dependents' columns;
  ``coupler_knee_id.sto``, ``coupler_knee_id_independent.sto``: ``InverseDynamicsTool`` on
  each (no filter, muscles excluded).
* ``coupler_knee_forward.json``: at 10 random states on the constraint manifold (dependents'
  q and u from the couplers), half with a random generalized force ``tau`` on every
  coordinate, Simbody's accelerations with the couplers enforced (muscles not applying force).
* ``coupler_knee_markers.osim``: the same with eight markers (thigh, shank, patella);
  ``coupler_knee_static.trc``: 7 frames of them at a pose (hip 0.35, knee -0.9 rad, the
  dependents from the couplers), each displaced by a fixed few millimetres;
  ``coupler_knee_Setup_Scale.xml``: a ScaleTool setup with marker placement only;
  ``coupler_knee_placed.osim``, ``coupler_knee_static_pose.sto``: OpenSim's ScaleTool on it.
* ``<model>_arms.json``, one per model (the synthetic one and, when the files are given, the
  Rajagopal-family models that have muscles; Rajagopal_2015_opensense_core has none):
  ``coordinates`` (names, OpenSim's order), ``dependent``
  (dependent -> independent of each enforced coupler), ``poses``: at random poses (independent
  coordinates uniform within their ranges, locked ones at their default, dependents from the
  couplers' functions), ``q``
  (rad or m, per coordinate), and per muscle its ``length`` and ``arms``: ``computeMomentArm``
  about every coordinate where it is not zero (|r| > 1e-13 m; the others are zero), and
  ``nan``: the coordinates about which it is not a number (a dependent whose coupler's slope
  is 0 at the pose: OpenSim divides its projected speed, 0, by itself).

With ``OPENSIM_CORE`` set to a checkout of opensim-core, also ``opensim-core_<model>_arms.json``
for the models of ``OPENSIM_CORE_MODELS`` (``model``: the path in that repository).

Run from any folder (OpenSim writes opensim.log into the current folder, so use a temporary one):
    cd $(mktemp -d) && OPENSIM_CORE=/path/to/opensim-core /work/main/.venv-osim/bin/python \
        /path/to/tools/opensim_coupler_reference.py \
        [/work/rajagopal/Rajagopal2016.osim /work/rajagopal/Rajagopal_2015_opensense_core.osim]
"""

import json
import math
import os
import sys

import numpy as np
import opensim as osim

HERE = os.path.dirname(os.path.abspath(__file__))
FIXTURES = os.path.join(HERE, "..", "crates", "talus-tools", "tests", "fixtures", "couplers")
NPOSES = 6
ZERO = 1e-13
KEEP = []


def v3(x, y, z):
    return osim.Vec3(x, y, z)


def spline(xs, ys):
    s = osim.SimmSpline()
    for x, y in zip(xs, ys):
        s.addPoint(x, y)
    return s


def custom_joint(name, parent, ploc, child, cloc, axes):
    """``axes``: (TransformAxis index, axis, coordinate name, function) for the moving axes."""
    st = osim.SpatialTransform()
    for i, axis, coord, fun in axes:
        ta = st.updTransformAxis(i)
        ta.setAxis(v3(*axis))
        ta.setCoordinateNames(osim.ArrayStr(coord, 1))
        ta.setFunction(fun)
        KEEP.append(fun)  # the axis adopts the function: Python must not free it
    # The remaining rotation axes must stay independent of the used ones.
    return osim.CustomJoint(name, parent, v3(*ploc), v3(0, 0, 0), child, v3(*cloc),
                            v3(0, 0, 0), st)


def build_model():
    m = osim.Model()
    m.setName("coupler_knee")
    g = m.getGround()
    thigh = osim.Body("thigh", 8.0, v3(0, -0.2, 0), osim.Inertia(0.12, 0.03, 0.12))
    shank = osim.Body("shank", 3.5, v3(0, -0.19, 0), osim.Inertia(0.05, 0.005, 0.05))
    patella = osim.Body("patella", 0.1, v3(0, 0, 0), osim.Inertia(1e-4, 1e-4, 1e-4))
    for b in (thigh, shank, patella):
        m.addBody(b)
    hip = osim.PinJoint("hip", g, v3(0, 0.9, 0), v3(0, 0, 0), thigh, v3(0, 0.02, 0),
                        v3(0, 0, 0))
    hip.updCoordinate().setName("hip_flex")
    hip.updCoordinate().setRangeMin(-0.5)
    hip.updCoordinate().setRangeMax(1.8)
    kx = [-2.0, -1.5, -1.0, -0.5, 0.0]
    knee = custom_joint("knee", thigh, (0, -0.4, 0), shank, (0, 0, 0), [
        (2, (0, 0, 1), "knee_angle", osim.LinearFunction(1, 0)),
        (3, (1, 0, 0), "knee_angle", spline(kx, [-0.003, 0.0018, 0.0041, 0.0034, -0.0002])),
        (4, (0, 1, 0), "knee_angle", spline(kx, [-0.4226, -0.4082, -0.399, -0.3976, -0.394])),
    ])
    pat = custom_joint("patfem", thigh, (0.03, -0.38, 0), patella, (0, 0, 0), [
        (2, (0, 0, 1), "pat_beta", osim.LinearFunction(1, 0)),
        (4, (0, 1, 0), "pat_ty", osim.LinearFunction(1, 0)),
    ])
    for j in (hip, knee, pat):
        m.addJoint(j)
    m.finalizeFromProperties()
    for name, lo, hi in [("knee_angle", -2.0, 0.0), ("pat_beta", -2.5, 0.5),
                         ("pat_ty", -0.1, 0.1)]:
        c = m.updCoordinateSet().get(name)
        c.setRangeMin(lo)
        c.setRangeMax(hi)

    # A chain of couplers with slopes other than 1 (Rajagopal's are the identity).
    beta = osim.CoordinateCouplerConstraint()
    beta.setName("patella_beta_con")
    beta.setIndependentCoordinateNames(osim.ArrayStr("knee_angle", 1))
    beta.setDependentCoordinateName("pat_beta")
    KEEP.append(spline(kx, [-1.35, -1.08, -0.76, -0.41, -0.05]))
    beta.setFunction(KEEP[-1])
    ty = osim.CoordinateCouplerConstraint()
    ty.setName("patella_ty_con")
    ty.setIndependentCoordinateNames(osim.ArrayStr("pat_beta", 1))
    ty.setDependentCoordinateName("pat_ty")
    KEEP.append(osim.PolynomialFunction(osim.Vector([0.004, 0.018, 0.002])))
    ty.setFunction(KEEP[-1])
    for c in (beta, ty):
        m.addConstraint(c)

    muscles = [
        ("vas", [(thigh, (0.03, -0.2, 0.0)), (patella, (0.01, 0.02, 0.0))]),
        ("rf", [(g, (0.05, 0.95, 0.02)), (thigh, (0.045, -0.3, 0.0)),
                (patella, (0.012, 0.025, 0.0))]),
        ("ptend", [(patella, (0.005, -0.03, 0.0)), (shank, (0.04, -0.08, 0.0))]),
        ("ham", [(thigh, (-0.03, -0.25, 0.01)), (shank, (-0.03, -0.06, 0.0))]),
        ("glut", [(g, (-0.08, 0.95, 0.03)), (thigh, (-0.02, -0.05, 0.03))]),
    ]
    for name, points in muscles:
        mus = osim.Thelen2003Muscle(name, 1000.0, 0.1, 0.2, 0.0)
        for i, (body, loc) in enumerate(points):
            mus.addNewPathPoint(f"{name}-P{i + 1}", body, v3(*loc))
        m.addForce(mus)
    m.finalizeConnections()
    return m


def couplers(model):
    """(dependent, independent, function) of every enforced coupler, independent first."""
    out = []
    cs = model.getConstraintSet()
    for i in range(cs.getSize()):
        cc = osim.CoordinateCouplerConstraint.safeDownCast(cs.get(i))
        if cc is None or not cc.get_isEnforced():
            continue
        ind = cc.getIndependentCoordinateNames()
        assert ind.getSize() == 1, cc.getName()
        out.append((cc.getDependentCoordinateName(), ind.get(0), cc.getFunction()))
    # Chains: a coupler whose independent is another's dependent comes after it.
    deps = {d for d, _, _ in out}
    out.sort(key=lambda c: c[1] in deps)
    return out


def sampled_range(c):
    """The coordinate's range, within [-pi, pi] for rotations and [-1, 1] m otherwise (some
    models give +-99999 as 'no limit')."""
    b = math.pi if c.getMotionType() == 1 else 1.0
    return max(c.getRangeMin(), -b), min(c.getRangeMax(), b)


def reference(model, rng):
    s = model.initSystem()
    cset = model.getCoordinateSet()
    names = [cset.get(i).getName() for i in range(cset.getSize())]
    cps = couplers(model)
    dependent = {d: i for d, i, _ in cps}
    # Every muscle of the component tree (getMuscles() lists the ForceSet's only; Moco-era
    # models declare theirs under <components>), by name.
    muscles = list(model.getMuscleList())
    poses = []
    for _ in range(NPOSES):
        q = {}
        for n in names:
            c = cset.get(n)
            held = n in dependent or c.getLocked(s)
            q[n] = c.getDefaultValue() if held else rng.uniform(*sampled_range(c))
        for d, i, f in cps:
            q[d] = f.calcValue(osim.Vector(1, q[i]))
        for n in names:
            cset.get(n).setValue(s, q[n], False)
        model.realizePosition(s)
        for n in names:
            assert cset.get(n).getValue(s) == q[n], n
        per = {}
        for mus in muscles:
            arms, nan = {}, []
            for n in names:
                r = mus.computeMomentArm(s, cset.get(n))
                if math.isnan(r):
                    nan.append(n)  # a dependent whose coupler's slope is 0: C = 0/0
                elif abs(r) > ZERO:
                    arms[n] = r
            per[mus.getName()] = {"length": mus.getLength(s), "arms": arms, "nan": nan}
        poses.append({"q": [q[n] for n in names], "muscles": per})
    return {"coordinates": names, "dependent": dependent, "zero": ZERO, "poses": poses}


def write(name, source, data):
    data = {"model": source, **data}
    with open(os.path.join(FIXTURES, name + "_arms.json"), "w") as f:
        json.dump(data, f, separators=(",", ":"))
        f.write("\n")


# Models of the public opensim-core repository (Apache-2.0) with couplers and muscles, read
# from a checkout at $OPENSIM_CORE (not copied into talus): the Rajagopal family, gait models
# whose knee translations and patella are coupled, and OpenSim's own moment-arm tests with
# constraints (paths on constrained bodies, a coupler with a constant function).
# Not here: CoupledCoordinatesMPPsMomentArmTest.osim, whose WeldConstraint OpenSim's
# MomentArmSolver projects onto too (its arms about foot_x, foot_y through the weld), and
# talus ignores (issue 13: constraints other than couplers).
OPENSIM_CORE_MODELS = [
    "OpenSim/Simulation/Test/PathOnConstrainedBodyMomentArmTest.osim",
    "OpenSim/Simulation/Test/testMomentArmsConstraintA.osim",
    "OpenSim/Simulation/Test/testMomentArmsConstraintB.osim",
    "OpenSim/Simulation/Test/BothLegs22.osim",
    "Applications/CMC/tests/resources/leg6dof9musc.osim",
    "OpenSim/Sandbox/Moco/sandboxOneLegCouplerKnee/Rajagopal2015_right_leg_9musc.osim",
    "OpenSim/Moco/Test/subject_walk_armless_18musc.osim",
    "OpenSim/Examples/Moco/example3DWalking/subject_walk_scaled.osim",
]

DT = 0.01
NROWS = 101
# The independent coordinates' motion: q(t) = a + b sin(2 pi f t + phi) (rad).
MOTION = {"hip_flex": (0.6, 0.5, 1.1, 0.3), "knee_angle": (-1.0, 0.6, 1.4, -0.5)}


def write_motion(model, path, with_dependents):
    """A smooth motion of the independent coordinates, the dependents from the couplers
    (omitted when ``with_dependents`` is false); rotations in degrees."""
    cset = model.getCoordinateSet()
    cps = couplers(model)
    names = [cset.get(i).getName() for i in range(cset.getSize())]
    cols = names if with_dependents else [n for n in names if n not in {d for d, _, _ in cps}]
    with open(path, "w") as f:
        f.write("coupler_knee_motion\nversion=1\nnRows=%d\nnColumns=%d\ninDegrees=yes\n"
                "endheader\n" % (NROWS, len(cols) + 1))
        f.write("time\t" + "\t".join(cols) + "\n")
        for r in range(NROWS):
            t = r * DT
            q = {n: a + b * math.sin(2 * math.pi * fr * t + ph)
                 for n, (a, b, fr, ph) in MOTION.items()}
            for d, i, fun in cps:
                q[d] = fun.calcValue(osim.Vector(1, q[i]))
            row = [math.degrees(q[n]) if cset.get(n).getMotionType() == 1 else q[n]
                   for n in cols]
            f.write("%.17g\t" % t + "\t".join("%.17g" % v for v in row) + "\n")


def inverse_dynamics(model_path, motion, out_name):
    """OpenSim's InverseDynamicsTool on ``motion`` (no filter, muscles excluded)."""
    tool = osim.InverseDynamicsTool()
    tool.setName(out_name)
    model = osim.Model(model_path)  # the tool keeps a pointer: keep the model alive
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


def forward_reference(model, rng):
    """Simbody's constrained accelerations (the couplers enforced) at random states on the
    constraint manifold, gravity the only force (the muscles do not apply force), and with a
    random generalized force on every speed (a ``MobilityForce`` set through the system's
    discrete variables is not reachable from Python, so each ``tau`` is applied by a
    ``CoordinateActuator`` per coordinate with its control overridden)."""
    forces = model.updForceSet()
    for i in range(forces.getSize()):
        forces.get(i).set_appliesForce(False)
    cset = model.getCoordinateSet()
    names = [cset.get(i).getName() for i in range(cset.getSize())]
    acts = {}
    for n in names:
        a = osim.CoordinateActuator(n)
        a.setName("tau_" + n)
        a.setOptimalForce(1.0)
        a.setMinControl(-1e6)
        a.setMaxControl(1e6)
        model.addForce(a)
        acts[n] = a
    s = model.initSystem()
    for a in acts.values():
        a.overrideActuation(s, True)
    cps = couplers(model)
    dependent = {d for d, _, _ in cps}
    states = []
    for k in range(10):
        q, u = {}, {}
        for n in names:
            c = cset.get(n)
            q[n] = rng.uniform(c.getRangeMin(), c.getRangeMax())
            u[n] = rng.uniform(-3.0, 3.0)
        for d, i, fun in cps:
            x = osim.Vector(1, q[i])
            q[d] = fun.calcValue(x)
            u[d] = fun.calcDerivative(osim.StdVectorInt([0]), x) * u[i]
        tau = {n: (rng.uniform(-20.0, 20.0) if k % 2 else 0.0) for n in names}
        for n in names:
            cset.get(n).setValue(s, q[n], False)
            cset.get(n).setSpeedValue(s, u[n])
            acts[n].setOverrideActuation(s, tau[n])
        model.realizeAcceleration(s)
        states.append({
            "q": [q[n] for n in names],
            "u": [u[n] for n in names],
            "tau": [tau[n] for n in names],
            "udot": [cset.get(n).getAccelerationValue(s) for n in names],
        })
    assert not (dependent - set(names))
    return {"coordinates": names, "states": states}


MARKERS = [("T1", "thigh", (0.06, -0.1, 0.03)), ("T2", "thigh", (-0.05, -0.2, 0.04)),
           ("T3", "thigh", (0.03, -0.32, -0.05)), ("S1", "shank", (0.05, -0.1, 0.02)),
           ("S2", "shank", (-0.04, -0.25, 0.04)), ("S3", "shank", (0.02, -0.35, -0.05)),
           ("P1", "patella", (0.03, 0.01, 0.02)), ("P2", "patella", (0.025, -0.02, -0.02))]
STATIC_POSE = {"hip_flex": 0.35, "knee_angle": -0.9}
NSTATIC = 7


def scale_reference(rng):
    """OpenSim's ScaleTool, marker placement only, on coupler_knee with markers: the static
    pose (IK with the couplers enforced) and the placed markers."""
    m = osim.Model(os.path.join(FIXTURES, "coupler_knee.osim"))
    for name, body, loc in MARKERS:
        m.addMarker(osim.Marker(name, m.getBodySet().get(body), v3(*loc)))
    m.finalizeConnections()
    m.printToXML(os.path.join(FIXTURES, "coupler_knee_markers.osim"))
    m = osim.Model(os.path.join(FIXTURES, "coupler_knee_markers.osim"))
    s = m.initSystem()
    cset = m.getCoordinateSet()
    q = dict(STATIC_POSE)
    for d, i, fun in couplers(m):
        q[d] = fun.calcValue(osim.Vector(1, q[i]))
    for n, v in q.items():
        cset.get(n).setValue(s, v, False)
    m.realizePosition(s)
    # Each marker displaced by a fixed few millimetres (the same in every frame).
    rows = []
    for name, _, _ in MARKERS:
        x = m.getMarkerSet().get(name).getLocationInGround(s)
        off = rng.normal(0.0, 0.004, 3)
        rows.append([1000.0 * (x.get(k) + off[k]) for k in range(3)])
    trc = os.path.join(FIXTURES, "coupler_knee_static.trc")
    with open(trc, "w") as f:
        f.write("PathFileType\t4\t(X/Y/Z)\tcoupler_knee_static.trc\n")
        f.write("DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
                "OrigDataStartFrame\tOrigNumFrames\n")
        f.write(f"60\t60\t{NSTATIC}\t{len(MARKERS)}\tmm\t60\t1\t{NSTATIC}\n")
        f.write("Frame#\tTime\t" + "\t\t\t".join(n for n, _, _ in MARKERS) + "\n")
        f.write("\t\t" + "\t".join(f"X{i + 1}\tY{i + 1}\tZ{i + 1}"
                                      for i in range(len(MARKERS))) + "\n\n")
        for fr in range(NSTATIC):
            vals = "\t".join("%.6f" % v for row in rows for v in row)
            f.write(f"{fr + 1}\t{fr / 60.0:.6f}\t{vals}\n")
    tasks = "".join(f"<IKMarkerTask name=\"{n}\"><apply>true</apply><weight>1</weight>"
                    "</IKMarkerTask>" for n, _, _ in MARKERS)
    setup = os.path.join(FIXTURES, "coupler_knee_Setup_Scale.xml")
    with open(setup, "w") as f:
        f.write(f"""<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000">
<ScaleTool name="coupler_knee_placed">
<mass>-1</mass>
<GenericModelMaker><model_file>coupler_knee_markers.osim</model_file></GenericModelMaker>
<ModelScaler><apply>false</apply></ModelScaler>
<MarkerPlacer>
<apply>true</apply>
<IKTaskSet><objects>{tasks}</objects></IKTaskSet>
<marker_file>coupler_knee_static.trc</marker_file>
<time_range>0 0.1</time_range>
<output_model_file>coupler_knee_placed.osim</output_model_file>
<output_motion_file>coupler_knee_static_pose.sto</output_motion_file>
<max_marker_movement>-1</max_marker_movement>
</MarkerPlacer>
</ScaleTool>
</OpenSimDocument>
""")
    here = os.getcwd()
    os.chdir(FIXTURES)
    try:
        tool = osim.ScaleTool("coupler_knee_Setup_Scale.xml")
        if not tool.run():
            raise RuntimeError("ScaleTool failed")
    finally:
        os.chdir(here)


def main():
    os.makedirs(FIXTURES, exist_ok=True)
    rng = np.random.default_rng(20261221)
    m = build_model()
    m.printToXML(os.path.join(FIXTURES, "coupler_knee.osim"))
    synth = osim.Model(os.path.join(FIXTURES, "coupler_knee.osim"))
    write("coupler_knee", "coupler_knee.osim", reference(synth, rng))
    for full, suffix in [(True, ""), (False, "_independent")]:
        motion = os.path.join(FIXTURES, f"coupler_knee_motion{suffix}.mot")
        write_motion(synth, motion, full)
        inverse_dynamics(os.path.join(FIXTURES, "coupler_knee.osim"), motion,
                         f"coupler_knee_id{suffix}.sto")
    with open(os.path.join(FIXTURES, "coupler_knee_forward.json"), "w") as f:
        json.dump(forward_reference(osim.Model(os.path.join(FIXTURES, "coupler_knee.osim")),
                                    np.random.default_rng(20261222)), f, indent=0)
        f.write("\n")
    models = [(p, os.path.basename(p), os.path.splitext(os.path.basename(p))[0])
              for p in sys.argv[1:]]
    root = os.environ.get("OPENSIM_CORE")
    if root:
        models += [(os.path.join(root, rel), rel,
                    "opensim-core_" + os.path.splitext(os.path.basename(rel))[0])
                   for rel in OPENSIM_CORE_MODELS]
    scale_reference(np.random.default_rng(20261223))
    for path, source, name in models:
        model = osim.Model(path)
        if model.getMuscles().getSize() == 0:
            print(f"{name}: no muscles, no moment arms to write")
            continue
        write(name, source, reference(model, rng))


if __name__ == "__main__":
    main()
    # The functions in KEEP belong to the model's axes and couplers too: skip Python's
    # clean-up, which would free them twice.
    os._exit(0)
