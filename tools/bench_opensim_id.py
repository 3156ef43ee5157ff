#!/usr/bin/env python3
"""Times OpenSim 4.6 on the work `talus id` does, for BENCHMARKS.md (same machine, same run).

  InverseDynamicsTool on subject01 walk1 (the shared setup, output to a temporary folder),
  and InverseDynamicsSolver.solve per frame on the same model (the RNEA kernel's equivalent).
Usage: python tools/bench_opensim_id.py [--shared ../shared] [--runs 5]
Prints JSON with the median times.
"""
import argparse
import json
import os
import shutil
import statistics
import tempfile
import time

import opensim as osim

HERE = os.path.dirname(os.path.abspath(__file__))
ap = argparse.ArgumentParser()
ap.add_argument("--shared", default=os.environ.get("TALUS_SHARED", os.path.join(HERE, "..", "..", "shared")))
ap.add_argument("--runs", type=int, default=5)
a = ap.parse_args()
case = os.path.join(a.shared, "data", "opensim", "subject01_gait2354")
setup = os.path.join(case, "subject01_Setup_InverseDynamics.xml")
osim.Logger.setLevelString("error")

tool_times = []
for _ in range(a.runs):
    out = tempfile.mkdtemp()
    cwd = os.getcwd()
    os.chdir(case)
    try:
        t0 = time.perf_counter()
        tool = osim.InverseDynamicsTool(setup)
        tool.setResultsDir(out)
        ok = tool.run()
        tool_times.append(time.perf_counter() - t0)
        if not ok or not os.listdir(out):
            raise SystemExit(f"OpenSim's InverseDynamicsTool failed (run() = {ok}, wrote {os.listdir(out)})")
    finally:
        os.chdir(cwd)
        shutil.rmtree(out)

model = osim.Model(os.path.join(a.shared, "data", "opensim", "reference", "subject01_gait2354", "subject01_simbody.osim"))
state = model.initSystem()
solver = osim.InverseDynamicsSolver(model)
n = model.getNumCoordinates()
udot = osim.Vector(n, 0.1)
reps = 2000
t0 = time.perf_counter()
for _ in range(reps):
    state.updQ()[0] += 1e-9  # invalidate the cached stages as a new frame would
    model.realizeVelocity(state)
    solver.solve(state, udot)
per_frame = (time.perf_counter() - t0) / reps
print(json.dumps({
    "opensim_version": osim.GetVersionAndDate(),
    "InverseDynamicsTool_walk1_s_median": statistics.median(tool_times),
    "InverseDynamicsTool_walk1_s_all": tool_times,
    "InverseDynamicsSolver_per_frame_us": per_frame * 1e6,
}, indent=1))
