#!/usr/bin/env python3
"""Times OpenSim 4.6's AnalyzeTool with a BodyKinematics and `talus run` on the same setup, as
whole processes, alternating, in the same run, for BENCHMARKS.md.

  The shared subject01_Setup_BodyKinematics.xml (subject01 walk1, 6 Hz low-pass, 0 .. 2.5 s),
  rewritten with absolute input paths and a temporary results folder per run. OpenSim's
  process: `python -c "import opensim; opensim.AnalyzeTool(setup).run()"` (import, model,
  analysis, files); talus's: `talus run setup`.
Usage: python tools/bench_bodykinematics.py --talus target/release/talus [--shared ../shared] [--runs 7]
Prints JSON with the median wall times and the ratio.
"""
import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ap = argparse.ArgumentParser()
ap.add_argument("--shared", default=os.environ.get("TALUS_SHARED", os.path.join(HERE, "..", "..", "shared")))
ap.add_argument("--talus", required=True)
ap.add_argument("--runs", type=int, default=7)
a = ap.parse_args()
a.talus = os.path.abspath(a.talus)
ref = os.path.abspath(os.path.join(a.shared, "data", "opensim", "reference", "subject01_gait2354"))
text = open(os.path.join(ref, "subject01_Setup_BodyKinematics.xml")).read()
text = text.replace("<model_file>subject01_simbody.osim", f"<model_file>{ref}/subject01_simbody.osim")
text = text.replace("<coordinates_file>subject01_walk1_ik.mot", f"<coordinates_file>{ref}/subject01_walk1_ik.mot")

opensim_code = "import opensim as o, sys; o.Logger.setLevelString('error'); assert o.AnalyzeTool(sys.argv[1]).run()"


def timed(cmd, setup_dir):
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=setup_dir)
    dt = time.perf_counter() - t0
    files = sorted(os.listdir(os.path.join(setup_dir, "results")))
    if len(files) != 3:
        raise SystemExit(f"{cmd[0]} wrote {files}")
    return dt


times = {"talus": [], "opensim": []}
for _ in range(a.runs):
    for who in ("talus", "opensim"):
        d = tempfile.mkdtemp()
        try:
            setup = os.path.join(d, "setup.xml")
            open(setup, "w").write(text.replace("<results_directory>.</results_directory>",
                                                f"<results_directory>{d}/results</results_directory>"))
            os.mkdir(os.path.join(d, "results"))
            cmd = [a.talus, "run", setup] if who == "talus" else [sys.executable, "-c", opensim_code, setup]
            times[who].append(timed(cmd, d))
        finally:
            shutil.rmtree(d)
med = {k: statistics.median(v) for k, v in times.items()}
print(json.dumps({
    "runs": a.runs,
    "talus_s": med["talus"],
    "opensim_s": med["opensim"],
    "ratio": med["opensim"] / med["talus"],
    "load_average": os.getloadavg(),
}, indent=1))
