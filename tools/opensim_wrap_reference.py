"""Reference path lengths, lengthening speeds and moment arms of wrapped paths, from OpenSim 4.6.

Writes, into crates/talus-dynamics/tests/fixtures/:

* ``wrap_cases.osim``: a small model built here (ground, body ``b1`` on a pin about z, body
  ``b2`` on a pin about b1's x axis) with one PathActuator per wrap case: cylinders (axis along
  the pin, tilted, quadrants, short length), spheres, ellipsoids (hybrid, midpoint, axial,
  quadrant), a wrap restricted by ``range``, two wraps on one path, an inactive object and an
  object on a moving body. Poses are chosen so each path wraps at some and not at others.
* ``wrap_reference.txt``: for ``wrap_cases.osim`` (35 poses) and for
  ``$TALUS_SHARED/data/opensim/arm26/arm26.osim`` (20 poses over r_shoulder_elev and
  r_elbow_flex), per pose and path: length (``GeometryPath.getLength``), lengthening speed
  (``getLengtheningSpeed`` at the speeds given on the ``pose`` line), the number of points of the
  current path (``getCurrentPath``: active points plus two per applied wrap) and the moment arm
  about each coordinate (``computeMomentArm``).

Each pose is computed on a state set from the default state (``setValue`` without constraint
enforcement), so results do not depend on the previous pose; the script checks this by
computing every pose a second time in reverse order.

Run from any folder (OpenSim writes opensim.log into the current folder, so use a temporary one):
    cd $(mktemp -d) && /work/.venv-osim/bin/python /work/main/tools/opensim_wrap_reference.py
"""

import math
import os
import sys

import opensim as osim

HERE = os.path.dirname(os.path.abspath(__file__))
FIXTURES = os.path.join(HERE, "..", "crates", "talus-dynamics", "tests", "fixtures")
SHARED = os.environ.get("TALUS_SHARED", os.path.join(HERE, "..", "..", "shared"))


def v3(x, y, z):
    return osim.Vec3(x, y, z)


def build_cases(path):
    m = osim.Model()
    m.setName("wrap_cases")
    g = m.getGround()
    b1 = osim.Body("b1", 1.0, v3(0.15, 0, 0), osim.Inertia(0.01, 0.01, 0.01))
    b2 = osim.Body("b2", 0.5, v3(0.05, 0, 0), osim.Inertia(0.005, 0.005, 0.005))
    m.addBody(b1)
    m.addBody(b2)
    j1 = osim.PinJoint("j1", g, v3(0, 0, 0), v3(0, 0, 0), b1, v3(0, 0, 0), v3(0, 0, 0))
    j1.updCoordinate().setName("q1")
    # Pin of b2 about b1's x axis: the joint frames are turned by -90 deg about y (z -> x).
    j2 = osim.PinJoint(
        "j2", b1, v3(0.3, 0, 0), v3(0, math.pi / 2, 0), b2, v3(0, 0, 0), v3(0, math.pi / 2, 0)
    )
    j2.updCoordinate().setName("q2")
    m.addJoint(j1)
    m.addJoint(j2)

    def wrap(kind, name, frame, translation, rotation, quadrant="all", active=True, **dims):
        w = getattr(osim, kind)()
        w.setName(name)
        w.set_translation(v3(*translation))
        w.set_xyz_body_rotation(v3(*rotation))
        w.set_quadrant(quadrant)
        w.set_active(active)
        if kind == "WrapCylinder":
            w.set_radius(dims["radius"])
            w.set_length(dims["length"])
        elif kind == "WrapSphere":
            w.set_radius(dims["radius"])
        else:
            w.set_dimensions(v3(*dims["radii"]))
        frame.addWrapObject(w)
        return w

    objs = {
        "cylA": wrap("WrapCylinder", "cylA", g, (0.1, 0, 0), (0, 0, 0), radius=0.03, length=0.2),
        "cylT": wrap("WrapCylinder", "cylT", g, (0.1, 0, 0), (0.4, 0.3, 0), radius=0.025, length=0.5),
        "cylPY": wrap("WrapCylinder", "cylPY", g, (0.1, 0, 0), (0, 0, 0), "+y", radius=0.03, length=0.2),
        "cylNY": wrap("WrapCylinder", "cylNY", g, (0.1, 0, 0), (0, 0, 0), "-y", radius=0.03, length=0.2),
        "cylPX": wrap("WrapCylinder", "cylPX", g, (0.1, 0.0, 0), (0.2, 0, 0), "x", radius=0.03, length=0.2),
        "cylS": wrap("WrapCylinder", "cylS", g, (0.1, 0, 0.0), (0, 0, 0), radius=0.03, length=0.02),
        "sph": wrap("WrapSphere", "sph", g, (0.1, 0, 0.005), (0, 0, 0), radius=0.03),
        "sphPY": wrap("WrapSphere", "sphPY", g, (0.1, 0, 0.005), (0, 0, 0), "+y", radius=0.03),
        "sphNZ": wrap("WrapSphere", "sphNZ", g, (0.1, 0, 0.005), (0, 0, 0), "-z", radius=0.03),
        "ell": wrap("WrapEllipsoid", "ell", g, (0.1, 0, 0), (0.3, -0.2, 0.5), radii=(0.045, 0.03, 0.02)),
        "ellNY": wrap("WrapEllipsoid", "ellNY", g, (0.1, 0, 0), (0.3, -0.2, 0.5), "-y", radii=(0.045, 0.03, 0.02)),
        "ellPZ": wrap("WrapEllipsoid", "ellPZ", g, (0.1, 0.0, 0), (0.0, 0.0, 0.2), "+z", radii=(0.04, 0.03, 0.025)),
        "cylOff": wrap("WrapCylinder", "cylOff", g, (0.1, 0, 0), (0, 0, 0), active=False, radius=0.03, length=0.2),
        "cylB1": wrap("WrapCylinder", "cylB1", b1, (0.2, -0.01, 0), (0, 0.2, 0), radius=0.02, length=0.3),
        "cylR": wrap("WrapCylinder", "cylR", b1, (0.3, 0.0, 0), (0, 0.2, 0), radius=0.016, length=0.3),
        "sph2": wrap("WrapSphere", "sph2", b1, (0.27, 0.005, 0.01), (0, 0, 0), radius=0.015),
        # On no path: only for the scaling check.
        "ellB1": wrap("WrapEllipsoid", "ellB1", b1, (0.1, 0.02, 0), (0.3, -0.2, 0.5), radii=(0.03, 0.02, 0.01)),
    }

    # (name, wrap list [(object, method, range)], points [(body, location)])
    ins = (b2, (0.06, 0.035, 0.01))
    org = (g, (-0.1, 0.04, 0.0))
    cases = [
        ("cyl_all", [("cylA", "hybrid", None)], [org, ins]),
        ("cyl_tilted", [("cylT", "hybrid", None)], [org, ins]),
        ("cyl_plus_y", [("cylPY", "hybrid", None)], [(g, (-0.1, -0.005, 0.0)), ins]),
        ("cyl_minus_y", [("cylNY", "hybrid", None)], [org, ins]),
        ("cyl_plus_x", [("cylPX", "hybrid", None)], [(g, (0.05, 0.08, 0.0)), ins]),
        ("cyl_short", [("cylS", "hybrid", None)], [(g, (-0.1, 0.04, 0.012)), ins]),
        ("sph_all", [("sph", "hybrid", None)], [org, ins]),
        ("sph_plus_y", [("sphPY", "hybrid", None)], [(g, (-0.1, 0.0, 0.0)), ins]),
        ("sph_minus_z", [("sphNZ", "hybrid", None)], [org, ins]),
        ("ell_hybrid", [("ell", "hybrid", None)], [org, ins]),
        ("ell_midpoint", [("ell", "midpoint", None)], [org, ins]),
        ("ell_axial", [("ell", "axial", None)], [org, ins]),
        ("ell_minus_y", [("ellNY", "hybrid", None)], [org, ins]),
        ("ell_plus_z", [("ellPZ", "hybrid", None)], [(g, (-0.1, 0.0, 0.0)), ins]),
        # Three points; only points 2-3 (via point on b1 to insertion) may wrap, although
        # segment 1-2 crosses the cylinder at some poses too.
        ("cyl_range", [("cylR", "hybrid", (2, 3))],
         [(g, (0.45, -0.05, 0.0)), (b1, (0.25, 0.03, 0.0)), (b2, (0.06, 0.0, 0.04))]),
        # Range 1-2: the wrap body carries the via point.
        ("cyl_range12", [("cylB1", "hybrid", (1, 2))],
         [(g, (0.0, -0.12, 0.0)), (b1, (0.3, 0.0, 0.0)), ins]),
        ("two_wraps", [("cylA", "hybrid", None), ("sph2", "hybrid", None)],
         [org, (b2, (0.05, 0.02, 0.0))]),
        ("inactive", [("cylOff", "hybrid", None)], [org, ins]),
        ("on_b1", [("cylB1", "hybrid", None)], [org, ins]),
    ]
    for name, wraps, points in cases:
        pa = osim.PathActuator()
        pa.setName(name)
        pa.set_optimal_force(1.0)
        for k, (body, loc) in enumerate(points):
            pa.addNewPathPoint("%s-P%d" % (name, k + 1), body, v3(*loc))
        gp = pa.updGeometryPath()
        for obj, method, rng in wraps:
            gp.addPathWrap(objs[obj])
            pw = gp.updWrapSet().get(gp.getWrapSet().getSize() - 1)
            pw.set_method(method)
            if rng is not None:
                pw.set_range(0, rng[0])
                pw.set_range(1, rng[1])
        m.addForce(pa)
    m.finalizeConnections()
    m.printToXML(path)
    return [c[0] for c in cases]


def sample(model_path, coords, poses, speeds, paths_kind):
    """Rows of (pose, speeds, {path: (length, speed, n_current, [moment arm per coord])})."""
    model = osim.Model(model_path)
    state = model.initSystem()
    default_q = osim.Vector(state.getQ())
    cs = [model.getCoordinateSet().get(c) for c in coords]
    if paths_kind == "actuators":
        forces = [model.getForceSet().get(i) for i in range(model.getForceSet().getSize())]
        paths = [(osim.PathActuator.safeDownCast(f).getName(),
                  osim.GeometryPath.safeDownCast(osim.PathActuator.safeDownCast(f).getPath()))
                 for f in forces]
    else:
        ms = model.getMuscles()
        paths = [(ms.get(i).getName(), osim.GeometryPath.safeDownCast(ms.get(i).getPath()))
                 for i in range(ms.getSize())]

    def at(q, qd):
        state.setQ(default_q)
        state.setU(osim.Vector(state.getNU(), 0.0))
        for c, v in zip(cs, q):
            c.setValue(state, v, False)
        for c, v in zip(cs, qd):
            c.setSpeedValue(state, v)
        model.realizeVelocity(state)
        out = {}
        for name, gp in paths:
            length = gp.getLength(state)
            speed = gp.getLengtheningSpeed(state)
            n_cur = gp.getCurrentPath(state).getSize()
            mas = [gp.computeMomentArm(state, c) for c in cs]
            out[name] = (length, speed, n_cur, mas)
        return out

    rows = [(q, qd, at(q, qd)) for q, qd in zip(poses, speeds)]
    # State independence: the same poses in reverse order give the same numbers.
    worst = 0.0
    for q, qd, ref in reversed(rows):
        again = at(q, qd)
        for name in ref:
            a, b = ref[name], again[name]
            worst = max(worst, abs(a[0] - b[0]), abs(a[1] - b[1]),
                        *(abs(x - y) for x, y in zip(a[3], b[3])))
            assert a[2] == b[2], (model_path, name, q)
    print("%s: reverse-order recomputation differs by at most %.3g" % (model_path, worst))
    return [p[0] for p in paths], rows


def write(f, label, model_ref, coords, names, rows):
    f.write("model %s %s\n" % (label, model_ref))
    f.write("coords %s\n" % " ".join(coords))
    f.write("paths %s\n" % " ".join(names))
    for q, qd, out in rows:
        f.write("pose %s speeds %s\n" % (" ".join(repr(v) for v in q), " ".join(repr(v) for v in qd)))
        for name in names:
            length, speed, n_cur, mas = out[name]
            f.write("path %s %r %r %d %s\n" % (name, length, speed, n_cur,
                                               " ".join(repr(v) for v in mas)))


def main():
    os.makedirs(FIXTURES, exist_ok=True)
    cases_path = os.path.join(FIXTURES, "wrap_cases.osim")
    build_cases(cases_path)
    q1s = [-0.8 + 1.3 * i / 6 for i in range(7)]
    q2s = [-0.6 + 1.2 * j / 4 for j in range(5)]
    poses = [(a, b) for a in q1s for b in q2s]
    speeds = [(0.7, -0.4)] * len(poses)
    names, rows = sample(cases_path, ["q1", "q2"], poses, speeds, "actuators")
    # Which cases wrap at which poses (each should do both).
    for name in names:
        npts = [out[name][2] for _, _, out in rows]
        print("  %-13s current-path sizes %s" % (name, sorted(set(npts))))

    arm = os.path.join(SHARED, "data", "opensim", "arm26", "arm26.osim")
    if not os.path.exists(arm):
        sys.exit("arm26.osim not found under TALUS_SHARED=%s" % SHARED)
    n = 20
    arm_poses = []
    for i in range(n):
        sh = -1.5 + 4.6 * ((i * 7) % n) / (n - 1)  # r_shoulder_elev over [-1.5, 3.1] rad
        el = 0.02 + 2.22 * i / (n - 1)  # r_elbow_flex over [0.02, 2.24] rad
        arm_poses.append((sh, el))
    arm_speeds = [(0.5, -1.1)] * n
    # arm26 has minimum_activation 0, which 4.6's Thelen2003Muscle rejects; as
    # tools/osim_joint_frames.py does, load it with the deprecated muscle class (the paths,
    # which are all this script reads, are unaffected).
    import tempfile
    with open(arm) as f:
        text = f.read().replace("Thelen2003Muscle", "Thelen2003Muscle_Deprecated")
    arm_tmp = os.path.join(tempfile.mkdtemp(), "arm26.osim")
    with open(arm_tmp, "w") as f:
        f.write(text)
    arm_names, arm_rows = sample(arm_tmp, ["r_shoulder_elev", "r_elbow_flex"], arm_poses,
                                 arm_speeds, "muscles")
    for name in arm_names:
        npts = [out[name][2] for _, _, out in arm_rows]
        print("  %-13s current-path sizes %s" % (name, sorted(set(npts))))

    # Model::scale of the cases model with non-uniform factors on b1 and b2: the wrap objects'
    # translations and dimensions (WrapObject/WrapCylinder/WrapSphere/WrapEllipsoid
    # ::extendScale) and the path lengths afterwards at the default pose.
    factors = {"b1": (1.1, 0.9, 1.3), "b2": (0.8, 1.2, 1.05)}
    sm = osim.Model(cases_path)
    ss = sm.initSystem()
    scale_set = osim.ScaleSet()
    for body, f in factors.items():
        sc = osim.Scale()
        sc.setSegmentName(body)
        sc.setScaleFactors(v3(*f))
        sc.setApply(True)
        scale_set.cloneAndAppend(sc)
    sm.scale(ss, scale_set, False, -1.0)
    scaled = []
    for body in ["b1", "b2"]:
        wos = sm.getBodySet().get(body).getWrapObjectSet()
        for i in range(wos.getSize()):
            w = wos.get(i)
            t = w.get_translation()
            kind = w.getConcreteClassName()
            if kind == "WrapCylinder":
                c = osim.WrapCylinder.safeDownCast(w)
                dims = [c.get_radius(), c.get_length()]
            elif kind == "WrapSphere":
                dims = [osim.WrapSphere.safeDownCast(w).get_radius()]
            else:
                d = osim.WrapEllipsoid.safeDownCast(w).get_dimensions()
                dims = [d.get(0), d.get(1), d.get(2)]
            scaled.append((w.getName(), [t.get(0), t.get(1), t.get(2)], dims))

    out = os.path.join(FIXTURES, "wrap_reference.txt")
    tmp = out + ".tmp"
    with open(tmp, "w") as f:
        f.write("# OpenSim %s: wrapped path lengths, speeds and moment arms.\n"
                % osim.GetVersionAndDate())
        f.write("# Made by tools/opensim_wrap_reference.py; numbers from OpenSim, models:\n")
        f.write("# wrap_cases.osim (made by the same script) and arm26.osim (shared data).\n")
        f.write("# path <name> <length m> <speed m/s> <current path points> <moment arm per coord>\n")
        write(f, "cases", "fixture:wrap_cases.osim", ["q1", "q2"], names, rows)
        write(f, "arm26", "shared:data/opensim/arm26/arm26.osim",
              ["r_shoulder_elev", "r_elbow_flex"], arm_names, arm_rows)
        f.write("# scaled: Model::scale with factors per body; wrap object translation, dimensions\n")
        for body, fs in factors.items():
            f.write("scale_factors %s %s\n" % (body, " ".join(repr(v) for v in fs)))
        for name, t, dims in scaled:
            f.write("scaled_wrap %s %s dims %s\n" % (name, " ".join(repr(v) for v in t),
                                                    " ".join(repr(v) for v in dims)))
    os.replace(tmp, out)
    print("wrote", out)


if __name__ == "__main__":
    main()
