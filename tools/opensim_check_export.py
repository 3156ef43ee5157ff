#!/usr/bin/env python3
"""Loads a talus-exported .osim in OpenSim 4.6 and records what OpenSim computes on it.

Usage:
  /work/.venv-osim/bin/python tools/opensim_check_export.py MODEL.osim [--poses N] [--out OUT.json]

Checks that the model loads and that initSystem() succeeds (a failure raises). Then, at N poses
spread over each coordinate's range (pose k sets coordinate i to
lo + (hi - lo) * frac(0.5 + (k + 1) * 0.6180339887 * (i + 1)), with [lo, hi] its range clipped to
default +- 1 (rad or m), every coordinate unlocked), it records:
  * every Ligament's (and Blankevoort1991Ligament's) length and tension (N),
  * every PathActuator's and every muscle's path length (m),
  * every marker's position in ground (m),
  * the generalized forces of OpenSim's InverseDynamicsSolver (muscles disabled, as the
    InverseDynamicsTool's usual setups exclude them; ligaments apply force) twice: with zero
    speeds and accelerations ("tau_static"), and with speeds u and accelerations udot set to
    the deterministic values written in the pose ("tau_dynamic").
Generalized forces are written per coordinate name (mapped from Simbody's mobility order by
setting each coordinate's speed in turn). Numbers are written with repr() (full precision).
The JSON is printed when --out is not given.

talus compares its own values with this file in crates/talus-osim/tests/export_opensim_parity.rs;
the committed fixtures there were made with:
  cargo run -p talus-osim --example export_osim -- <shared>/data/kul_foot/DetailedFootModel_MTparam.osim /tmp/kul_foot.osim
  python tools/opensim_check_export.py /tmp/kul_foot.osim --poses 2 --out crates/talus-osim/tests/fixtures/export_check_kul_foot.json
  (and, with --poses 3, for data/opensim/reference/subject01_gait2354/subject01_simbody.osim -> export_check_gait2354.json)
"""
import argparse
import json
import math
import os

import opensim as osim

ap = argparse.ArgumentParser()
ap.add_argument("model")
ap.add_argument("--poses", type=int, default=3)
ap.add_argument("--out")
a = ap.parse_args()

model = osim.Model(a.model)
state = model.initSystem()
cs = model.getCoordinateSet()
names = [cs.get(i).getName() for i in range(cs.getSize())]
fs = model.getForceSet()
ligs, blank, pas, muscles = [], [], [], []
for i in range(fs.getSize()):
    f = fs.get(i)
    cls = f.getConcreteClassName()
    if cls == "Ligament":
        ligs.append(osim.Ligament.safeDownCast(f))
    elif cls == "Blankevoort1991Ligament":
        blank.append(osim.Blankevoort1991Ligament.safeDownCast(f))
    elif cls == "PathActuator":
        pas.append(osim.PathActuator.safeDownCast(f))
    elif osim.Muscle.safeDownCast(f) is not None:
        muscles.append(osim.Muscle.safeDownCast(f))
markers = model.getMarkerSet()

# Muscles off for inverse dynamics (they would add their default-state forces).
for m in muscles:
    m.set_appliesForce(False)
state = model.initSystem()
for n in names:
    cs.get(n).setLocked(state, False)

# Mobility (u) index of every coordinate: set its speed alone and see which u moves.
nu = state.getNU()
u_index = {}
for n in names:
    for m in names:
        cs.get(m).setSpeedValue(state, 0.0)
    cs.get(n).setSpeedValue(state, 1.0)
    u = state.getU()
    hits = [k for k in range(nu) if u.get(k) != 0.0]
    assert len(hits) == 1, (n, hits)
    u_index[n] = hits[0]

solver = osim.InverseDynamicsSolver(model)


def frac(x):
    return x - math.floor(x)


poses = []
for k in range(a.poses):
    q, u, udot = {}, {}, {}
    for i, n in enumerate(names):
        c = cs.get(n)
        d = c.getDefaultValue()
        lo, hi = max(c.getRangeMin(), d - 1.0), min(c.getRangeMax(), d + 1.0)
        q[n] = lo + (hi - lo) * frac(0.5 + (k + 1) * 0.6180339887 * (i + 1))
        u[n] = 0.3 * math.sin(1.0 + k + 0.7 * i)
        udot[n] = 2.0 * math.cos(0.5 * k + 1.3 * i)
    rec = {"q": q, "u": u, "udot": udot}

    def set_state(with_speeds):
        for n in names:
            cs.get(n).setValue(state, q[n], False)
        for n in names:
            cs.get(n).setSpeedValue(state, u[n] if with_speeds else 0.0)
        model.realizeVelocity(state)

    set_state(False)
    rec["ligaments"] = {l.getName(): {"length": l.getLength(state), "tension": l.getTension(state)}
                        for l in ligs}
    model.realizeDynamics(state)
    for b in blank:
        rec["ligaments"][b.getName()] = {"length": b.getLength(state), "tension": b.getTotalForce(state)}
    rec["actuators"] = {p.getName(): p.getLength(state) for p in pas}
    rec["muscles"] = {m.getName(): m.getGeometryPath().getLength(state) for m in muscles}
    rec["markers"] = {}
    for i in range(markers.getSize()):
        mk = markers.get(i)
        p = mk.getLocationInGround(state)
        rec["markers"][mk.getName()] = [p.get(0), p.get(1), p.get(2)]

    def tau(with_motion):
        set_state(with_motion)
        acc = osim.Vector(nu, 0.0)
        if with_motion:
            for n in names:
                acc.set(u_index[n], udot[n])
        t = solver.solve(state, acc)
        return {n: t.get(u_index[n]) for n in names}

    rec["tau_static"] = tau(False)
    rec["tau_dynamic"] = tau(True)
    poses.append(rec)

out = {
    "model": os.path.basename(a.model),
    "opensim_version": osim.GetVersion() if hasattr(osim, "GetVersion") else "",
    "coordinates": names,
    "poses": poses,
}
text = json.dumps(out, indent=1)
if a.out:
    with open(a.out + ".tmp", "w") as f:
        f.write(text)
    os.replace(a.out + ".tmp", a.out)
    print("wrote", a.out, "(%d poses, %d ligaments, %d path actuators, %d muscles, %d markers)" % (
        len(poses), len(ligs) + len(blank), len(pas), len(muscles), markers.getSize()))
else:
    print(text)
