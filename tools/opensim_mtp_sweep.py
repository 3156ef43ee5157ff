#!/usr/bin/env python3
"""OpenSim 4.6 over an MTP dorsiflexion sweep of a talus-foot model: fascia lengths and moment arms.

Usage:
  /work/main/.venv-osim/bin/python tools/opensim_mtp_sweep.py MODEL.osim --side r --out OUT.json

Loads MODEL.osim (initSystem() raises on failure) and, with every coordinate at its default and
metatarsophalangeal_pfdf_<side> at -30, -15, 0, 10, 20, ..., 60 degrees, records
  * the length of every ligament whose name starts with PlantarFascia (m),
  * the moment arm (GeometryPath.computeMomentArm, OpenSim's MomentArmSolver) of every
    PathActuator, every muscle and every PlantarFascia ligament of that side about
    every coordinate of that side's foot joints (ankle, subtalar, chopart, tarsometatarsal,
    metatarsophalangeal).
talus compares its values with this file in crates/talus-foot/tests/windlass.rs; fixtures:
  cargo run --release -p talus-foot --example foot_osim -- export 8 /tmp/foot8.osim   (and 15)
  python tools/opensim_mtp_sweep.py /tmp/foot8.osim --out crates/talus-foot/tests/fixtures/opensim_mtp_sweep_foot8.json
  cargo run --release -p talus-foot --example foot_osim -- graft 8 <shared>/data/opensim/subject01_gait2354/gait2354_simbody.osim /tmp/gait2354_foot8.osim
  python tools/opensim_mtp_sweep.py /tmp/gait2354_foot8.osim --out crates/talus-foot/tests/fixtures/opensim_mtp_sweep_gait2354_foot8.json
"""
import argparse
import json
import math

import opensim as osim

ap = argparse.ArgumentParser()
ap.add_argument("model")
ap.add_argument("--side", default="r")
ap.add_argument("--out", required=True)
a = ap.parse_args()

model = osim.Model(a.model)
state = model.initSystem()
s = a.side
cs = model.getCoordinateSet()
joints = ["ankle_", "subtalar_", "chopart_", "tarsometatarsal_", "metatarsophalangeal_"]
coords = [cs.get(i) for i in range(cs.getSize())
          if any(cs.get(i).getName().startswith(j) for j in joints) and cs.get(i).getName().endswith("_" + s)]
fs = model.getForceSet()
paths = {}
fascia = {}
for i in range(fs.getSize()):
    f = fs.get(i)
    n = f.getName()
    if not n.endswith("_" + s):
        continue
    if f.getConcreteClassName() == "PathActuator":
        paths[n] = osim.GeometryPath.safeDownCast(osim.PathActuator.safeDownCast(f).getGeometryPath())
    elif osim.Muscle.safeDownCast(f) is not None:
        paths[n] = osim.GeometryPath.safeDownCast(osim.Muscle.safeDownCast(f).getGeometryPath())
    elif f.getConcreteClassName() == "Ligament" and n.startswith("PlantarFascia"):
        lig = osim.Ligament.safeDownCast(f)
        paths[n] = osim.GeometryPath.safeDownCast(lig.getGeometryPath())
        fascia[n] = paths[n]
mtp = cs.get("metatarsophalangeal_pfdf_" + s)
out = {"model": a.model, "coordinate": mtp.getName(), "poses": []}
for deg in [-30, -15, 0, 10, 20, 30, 40, 50, 60]:
    for i in range(cs.getSize()):
        c = cs.get(i)
        c.setLocked(state, False)
        c.setValue(state, c.getDefaultValue(), False)
    mtp.setValue(state, math.radians(deg), False)
    model.realizePosition(state)
    pose = {"angle_deg": deg, "fascia_length": {}, "moment_arms": {}}
    for n, p in fascia.items():
        pose["fascia_length"][n] = p.getLength(state)
    for n, p in paths.items():
        pose["moment_arms"][n] = {c.getName(): p.computeMomentArm(state, c) for c in coords}
    out["poses"].append(pose)
with open(a.out, "w") as fh:
    json.dump(out, fh, indent=1)
print("wrote %s (%d poses, %d paths, %d coordinates)" % (a.out, len(out["poses"]), len(paths), len(coords)))
