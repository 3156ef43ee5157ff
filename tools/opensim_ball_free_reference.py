"""Reference dynamics of a model with a FreeJoint and a BallJoint, from OpenSim 4.6.

OpenSim builds a BallJoint as Simbody's ``MobilizedBody::Ball`` and a FreeJoint as
``MobilizedBody::Free``, both with Euler angles (``Model`` sets ``setUseEulerAngles(true)``): the
coordinates are body-fixed X-Y-Z angles (and, for Free, the translation of M in F), the speeds
are the angular velocity of M in F expressed in F (and the velocity of M's origin in F). These
references pin down that convention for talus.

Writes, into crates/talus-tools/tests/fixtures/ball_free/:

* ``ball_free.osim``: the model built here: a free ``pelvis`` (offset joint frames), a
  ball-joint ``thigh`` (offset, rotated frames), a pin ``shank``; two Thelen2003Muscles and a
  PathActuator (``glut`` pelvis -> via point -> thigh; ``rect`` pelvis -> thigh via point ->
  shank, crossing the ball and the pin; ``tether`` ground -> thigh, crossing the free and the
  ball joint), and markers on every body.
* ``ball_free_motion.mot``: a smooth motion (sums of sines, 101 rows at 100 Hz, rotations in
  degrees), ``ball_free_loads.xml`` + ``ball_free_loads.mot``: two external forces (one on the
  shank expressed in ground, one on the pelvis expressed in the pelvis frame, both with a point
  and a torque).
* ``ball_free_id.sto`` and ``ball_free_id_loads.sto``: ``InverseDynamicsTool`` on the motion
  without and with the external loads (no filter, muscles excluded).
* ``ball_free_reference.txt``:
  - ``coords``: the coordinate names in q order (asserted equal to Simbody's Q and U order);
  - ``id`` lines: at 20 random states, q, u, udot and ``InverseDynamicsSolver.solve`` (every
    force disabled: gravity and inertia only);
  - ``nmap`` lines: at the same q, a random vector v, Simbody's ``multiplyByNInv(v)`` (u of the
    rates v) and ``multiplyByN(v)`` (the rates of the speeds v);
  - ``paths`` and ``arms`` lines: at 20 random poses, every path's length and its
    ``computeMomentArm`` about every coordinate.

Run from any folder (OpenSim writes opensim.log into the current folder, so use a temporary one):
    cd $(mktemp -d) && /work/main/.venv-osim/bin/python /path/to/tools/opensim_ball_free_reference.py
"""

import math
import os
import shutil

import numpy as np
import opensim as osim

HERE = os.path.dirname(os.path.abspath(__file__))
FIXTURES = os.path.join(HERE, "..", "crates", "talus-tools", "tests", "fixtures", "ball_free")

DT = 0.01
NROWS = 101


def v3(x, y, z):
    return osim.Vec3(x, y, z)


def build_model():
    m = osim.Model()
    m.setName("ball_free")
    g = m.getGround()
    pelvis = osim.Body("pelvis", 10.3, v3(-0.05, 0.02, 0.01),
                       osim.Inertia(0.09, 0.08, 0.06, 0.004, -0.003, 0.002))
    thigh = osim.Body("thigh", 7.2, v3(0.01, -0.18, 0.005),
                      osim.Inertia(0.11, 0.025, 0.12, 0.003, 0.001, -0.002))
    shank = osim.Body("shank", 3.1, v3(0.0, -0.19, 0.0),
                      osim.Inertia(0.045, 0.004, 0.046, 0.0005, 0.0, 0.0003))
    for b in (pelvis, thigh, shank):
        m.addBody(b)
    free = osim.FreeJoint("ground_pelvis", g, v3(0.1, 0.9, -0.05), v3(0.05, -0.1, 0.2),
                          pelvis, v3(0.02, -0.03, 0.01), v3(0.1, 0.2, -0.05))
    for i, n in enumerate(["pelvis_rx", "pelvis_ry", "pelvis_rz",
                           "pelvis_tx", "pelvis_ty", "pelvis_tz"]):
        free.upd_coordinates(i).setName(n)
    ball = osim.BallJoint("hip", pelvis, v3(-0.06, -0.07, 0.08), v3(0.2, -0.1, 0.3),
                          thigh, v3(0.0, 0.17, 0.0), v3(-0.1, 0.05, 0.15))
    for i, n in enumerate(["hip_x", "hip_y", "hip_z"]):
        ball.upd_coordinates(i).setName(n)
    pin = osim.PinJoint("knee", thigh, v3(0.0, -0.4, 0.0), v3(0.0, 0.0, 0.1),
                        shank, v3(0.0, 0.0, 0.0), v3(0.0, 0.0, 0.0))
    pin.updCoordinate().setName("knee_angle")
    for j in (free, ball, pin):
        m.addJoint(j)

    glut = osim.Thelen2003Muscle("glut", 1200.0, 0.12, 0.1, 0.1)
    glut.addNewPathPoint("glut_o", pelvis, v3(-0.12, 0.02, 0.06))
    glut.addNewPathPoint("glut_via", pelvis, v3(-0.13, -0.06, 0.07))
    glut.addNewPathPoint("glut_i", thigh, v3(-0.02, -0.05, 0.03))
    rect = osim.Thelen2003Muscle("rect", 800.0, 0.08, 0.3, 0.05)
    rect.addNewPathPoint("rect_o", pelvis, v3(0.03, -0.03, 0.09))
    rect.addNewPathPoint("rect_via", thigh, v3(0.04, -0.3, 0.01))
    rect.addNewPathPoint("rect_i", shank, v3(0.03, -0.05, 0.0))
    tether = osim.PathActuator()
    tether.setName("tether")
    tether.setOptimalForce(100.0)
    tether.addNewPathPoint("tether_o", g, v3(0.3, 0.2, 0.4))
    tether.addNewPathPoint("tether_i", thigh, v3(0.02, -0.1, 0.04))
    for f in (glut, rect, tether):
        m.addForce(f)

    markers = [
        ("P1", pelvis, (0.1, 0.05, 0.1)), ("P2", pelvis, (-0.1, 0.06, 0.08)),
        ("P3", pelvis, (0.0, 0.04, -0.12)), ("P4", pelvis, (-0.05, -0.05, 0.0)),
        ("T1", thigh, (0.05, -0.1, 0.03)), ("T2", thigh, (-0.04, -0.2, 0.05)),
        ("T3", thigh, (0.02, -0.3, -0.06)), ("S1", shank, (0.05, -0.1, 0.02)),
        ("S2", shank, (-0.03, -0.3, 0.04)), ("S3", shank, (0.0, -0.35, -0.05)),
    ]
    for name, body, loc in markers:
        m.addMarker(osim.Marker(name, body, v3(*loc)))
    m.finalizeConnections()
    return m


# Smooth motion: q_k(t) = a_k + b_k sin(2 pi f_k t + phi_k) (rad or m).
MOTION = {
    "pelvis_rx": (0.10, 0.35, 1.1, 0.3), "pelvis_ry": (-0.20, 0.40, 0.9, 1.2),
    "pelvis_rz": (0.15, 0.30, 1.3, -0.7), "pelvis_tx": (0.20, 0.15, 0.8, 0.1),
    "pelvis_ty": (0.05, 0.05, 1.7, 0.9), "pelvis_tz": (-0.10, 0.10, 1.2, -1.1),
    "hip_x": (0.20, 0.45, 1.4, 0.5), "hip_y": (-0.10, 0.50, 1.0, -0.4),
    "hip_z": (0.30, 0.35, 1.6, 2.0), "knee_angle": (-0.60, 0.50, 1.5, 0.8),
}


def write_motion(path, names, rotational):
    with open(path, "w") as f:
        f.write("ball_free_motion\nversion=1\nnRows=%d\nnColumns=%d\ninDegrees=yes\nendheader\n"
                % (NROWS, len(names) + 1))
        f.write("time\t" + "\t".join(names) + "\n")
        for r in range(NROWS):
            t = r * DT
            row = []
            for n in names:
                a, b, fr, ph = MOTION[n]
                v = a + b * math.sin(2 * math.pi * fr * t + ph)
                row.append(math.degrees(v) if rotational[n] else v)
            f.write("%.17g\t" % t + "\t".join("%.17g" % v for v in row) + "\n")


LOAD_COLUMNS = ["shank_vx", "shank_vy", "shank_vz", "shank_px", "shank_py", "shank_pz",
                "shank_tx", "shank_ty", "shank_tz", "pelvis_vx", "pelvis_vy", "pelvis_vz",
                "pelvis_px", "pelvis_py", "pelvis_pz", "pelvis_tx", "pelvis_ty", "pelvis_tz"]


def load_value(k, t):
    # Smooth forces (N), points (m) and torques (N m).
    base = [20, 150, -10, 0.3, 0.0, 0.05, 1.0, -2.0, 0.5,
            -30, 40, 25, 0.05, 0.02, -0.04, 0.8, 0.3, -1.2][k]
    amp = [15, 60, 8, 0.05, 0.02, 0.03, 0.5, 1.0, 0.4,
           10, 20, 15, 0.02, 0.01, 0.02, 0.3, 0.2, 0.5][k]
    return base + amp * math.sin(2 * math.pi * (0.7 + 0.13 * k) * t + 0.4 * k)


def write_loads(mot_path, xml_path):
    with open(mot_path, "w") as f:
        f.write("ball_free_loads\nversion=1\nnRows=%d\nnColumns=%d\ninDegrees=no\nendheader\n"
                % (NROWS, len(LOAD_COLUMNS) + 1))
        f.write("time\t" + "\t".join(LOAD_COLUMNS) + "\n")
        for r in range(NROWS):
            t = r * DT
            f.write("%.17g\t" % t
                    + "\t".join("%.17g" % load_value(k, t) for k in range(len(LOAD_COLUMNS)))
                    + "\n")
    ext = osim.ExternalLoads()
    ext.setName("ball_free_loads")
    for name, body, frame in (("on_shank", "shank", "ground"), ("on_pelvis", "pelvis", "pelvis")):
        ef = osim.ExternalForce()
        ef.setName(name)
        ef.setAppliedToBodyName(body)
        ef.setForceExpressedInBodyName(frame)
        ef.setPointExpressedInBodyName(frame)
        ef.setForceIdentifier(body + "_v")
        ef.setPointIdentifier(body + "_p")
        ef.setTorqueIdentifier(body + "_t")
        ext.cloneAndAppend(ef)
    ext.setDataFileName(os.path.basename(mot_path))
    ext.printToXML(xml_path)


def run_id_tool(model_path, out_name, loads_xml=None):
    model = osim.Model(model_path)  # kept alive while the tool runs
    tool = osim.InverseDynamicsTool()
    tool.setName(out_name)
    tool.setModel(model)
    tool.setCoordinatesFileName("ball_free_motion.mot")
    if loads_xml:
        tool.setExternalLoadsFileName(loads_xml)
    tool.setLowpassCutoffFrequency(-1)
    tool.setStartTime(0.0)
    tool.setEndTime((NROWS - 1) * DT)
    excluded = osim.ArrayStr()
    excluded.append("Muscles")
    tool.setExcludedForces(excluded)
    tool.setResultsDir(".")
    tool.setOutputGenForceFileName(out_name)
    if not tool.run():
        raise RuntimeError("InverseDynamicsTool failed for " + out_name)


def fmt(vals):
    return " ".join(repr(float(v)) for v in vals)


def main():
    os.makedirs(FIXTURES, exist_ok=True)
    work = os.getcwd()
    model_path = os.path.join(work, "ball_free.osim")
    build_model().printToXML(model_path)

    model = osim.Model(model_path)
    state = model.initSystem()
    coords = [model.getCoordinateSet().get(i) for i in range(model.getNumCoordinates())]
    names = [c.getName() for c in coords]
    rotational = {c.getName(): c.getMotionType() == osim.Coordinate.Rotational for c in coords}
    nq = len(names)
    # In Euler-angle mode Simbody keeps a Ball's and a Free's fourth quaternion slot in Q
    # unused (12 Q slots for 10 coordinates); U has one slot per coordinate. Find each
    # coordinate's Q slot, and check that U is in coordinate order (tree order here).
    assert state.getNU() == nq
    probe = np.arange(1.0, nq + 1) * 0.01
    for i, c in enumerate(coords):
        c.setValue(state, probe[i], False)
        c.setSpeedValue(state, 10 * probe[i])
    qvec = state.getQ().to_numpy()
    qslot = [int(np.flatnonzero(qvec == p)[0]) for p in probe]
    assert np.array_equal(state.getU().to_numpy(), 10 * probe), "U order"

    def set_q(state, q):
        for i, c in enumerate(coords):
            c.setValue(state, q[i], False)

    def q_space(v):
        # A vector in coordinate order as a Simbody Q-space vector (unused slots 0).
        out = np.zeros(state.getNQ())
        out[qslot] = v
        return osim.Vector.createFromMat(out)

    rng = np.random.RandomState(20260521)
    lines = ["# " + osim.GetVersionAndDate() + ": FreeJoint + BallJoint references.",
             "# Made by tools/opensim_ball_free_reference.py; numbers from OpenSim, model",
             "# ball_free.osim (made by the same script).",
             "# id <q x nq> u <u x nq> udot <udot x nq> tau <InverseDynamicsSolver x nq>",
             "# nmap <q x nq> v <v x nq> ninv_v <multiplyByNInv(v)> n_v <multiplyByN(v)>",
             "# arms <q x nq>, then per path: arm <path> <length> <computeMomentArm x nq>",
             "coords " + " ".join(names)]

    # (a) InverseDynamicsSolver at random states, every force off (gravity and inertia only).
    forces = model.getForceSet()
    for i in range(forces.getSize()):
        forces.get(i).setAppliesForce(state, False)
    solver = osim.InverseDynamicsSolver(model)
    matter = model.getMatterSubsystem()
    for _ in range(20):
        q = rng.uniform(-1.0, 1.0, nq)
        q[1] = rng.uniform(-1.2, 1.2)  # pelvis_ry, the free joint's middle angle
        q[7] = rng.uniform(-1.2, 1.2)  # hip_y, the ball joint's middle angle
        u = rng.uniform(-2.0, 2.0, nq)
        udot = rng.uniform(-5.0, 5.0, nq)
        set_q(state, q)
        state.setU(osim.Vector.createFromMat(u))
        model.realizeVelocity(state)
        tau = solver.solve(state, osim.Vector.createFromMat(udot)).to_numpy()
        lines.append("id %s u %s udot %s tau %s" % (fmt(q), fmt(u), fmt(udot), fmt(tau)))
        v = rng.uniform(-2.0, 2.0, nq)
        ninv = osim.Vector(nq, 0.0)
        nv = osim.Vector(state.getNQ(), 0.0)
        matter.multiplyByNInv(state, False, q_space(v), ninv)
        matter.multiplyByN(state, False, osim.Vector.createFromMat(v), nv)
        lines.append("nmap %s v %s ninv_v %s n_v %s"
                     % (fmt(q), fmt(v), fmt(ninv.to_numpy()), fmt(nv.to_numpy()[qslot])))

    # (c) computeMomentArm of every path about every coordinate at random poses.
    model = osim.Model(model_path)
    state = model.initSystem()
    coords = [model.getCoordinateSet().get(i) for i in range(nq)]
    paths = [("glut", osim.Muscle.safeDownCast(model.getForceSet().get("glut")).getGeometryPath()),
             ("rect", osim.Muscle.safeDownCast(model.getForceSet().get("rect")).getGeometryPath()),
             ("tether",
              osim.PathActuator.safeDownCast(model.getForceSet().get("tether")).getGeometryPath())]
    lines.append("paths " + " ".join(n for n, _ in paths))
    for _ in range(20):
        q = rng.uniform(-1.0, 1.0, nq)
        q[1] = rng.uniform(-1.2, 1.2)
        q[7] = rng.uniform(-1.2, 1.2)
        set_q(state, q)
        state.setU(osim.Vector(nq, 0.0))
        model.realizePosition(state)
        lines.append("arms " + fmt(q))
        for n, p in paths:
            arms = [p.computeMomentArm(state, c) for c in coords]
            lines.append("arm %s %r %s" % (n, p.getLength(state), fmt(arms)))

    # (b) InverseDynamicsTool on a smooth motion, without and with external loads.
    write_motion("ball_free_motion.mot", names, rotational)
    write_loads("ball_free_loads.mot", "ball_free_loads.xml")
    run_id_tool(model_path, "ball_free_id.sto")
    run_id_tool(model_path, "ball_free_id_loads.sto", "ball_free_loads.xml")

    with open("ball_free_reference.txt", "w") as f:
        f.write("\n".join(lines) + "\n")
    for name in ("ball_free.osim", "ball_free_motion.mot", "ball_free_loads.mot",
                 "ball_free_loads.xml", "ball_free_id.sto", "ball_free_id_loads.sto",
                 "ball_free_reference.txt"):
        shutil.copy(name, os.path.join(FIXTURES, name))
    print("wrote", FIXTURES)


if __name__ == "__main__":
    main()
