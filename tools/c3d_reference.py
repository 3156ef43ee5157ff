#!/usr/bin/env python3
"""Reference numbers for talus-io's C3D reader, extracted with the independent reader ezc3d.

Usage (from the repository root, with the OpenSim/ezc3d venv):
    /work/.venv-osim/bin/python tools/c3d_reference.py \
        [path/to/walking5.c3d] [crates/talus-io/tests/fixtures/walking5_ezc3d.json]

Input: shared/data/c3d/walking5.c3d (opensim-core test data, Apache-2.0; not copied here).
Output: a small JSON file of labels, rates, counts, a few samples, per-channel statistics and
ezc3d's force-platform outputs (force, moment, centre_of_pressure, Tz) at a few analog frames.
Units are as ezc3d gives them: points and COP in the file's POINT:UNITS (mm), moments in N*mm,
forces in N. ezc3d's force/moment/Tz are the load applied to the plate, in the lab frame.
"""
import json
import math
import os
import sys

import ezc3d
import numpy as np

here = os.path.dirname(os.path.abspath(__file__))
default_in = os.environ.get("TALUS_SHARED", os.path.join(here, "..", "..", "shared"))
src = sys.argv[1] if len(sys.argv) > 1 else os.path.join(default_in, "data", "c3d", "walking5.c3d")
dst = sys.argv[2] if len(sys.argv) > 2 else os.path.join(
    here, "..", "crates", "talus-io", "tests", "fixtures", "walking5_ezc3d.json")


def num(x):
    x = float(x)
    return None if math.isnan(x) else x


c = ezc3d.c3d(src, extract_forceplat_data=True)
p = c["parameters"]
pts = c["data"]["points"]          # (4, npoints, nframes), file units, NaN = invalid
ana = c["data"]["analogs"][0]      # (nchannels, nsamples), scaled
nframes = pts.shape[2]
marker_samples = []
for frame in [0, 100, 551, nframes - 1]:
    for m in [0, 5, 17, pts.shape[1] - 1]:
        marker_samples.append({"frame": frame, "marker": m,
                               "xyz": [num(v) for v in pts[:3, m, frame]]})
analog_samples = []
for s in [0, 1, 1234, 4000, ana.shape[1] - 1]:
    analog_samples.append({"sample": s, "values": [num(v) for v in ana[:, s]]})
nan_per_marker = [int(np.isnan(pts[0, m, :]).sum()) for m in range(pts.shape[1])]

plates = []
pick = list(range(0, ana.shape[1], 401))
for pf in c["data"]["platform"]:
    fz = pf["force"][2]
    plates.append({
        "unit_force": pf["unit_force"], "unit_moment": pf["unit_moment"],
        "unit_position": pf["unit_position"],
        "corners": pf["corners"].T.tolist(), "origin": pf["origin"].tolist(),
        "samples": [{
            "sample": s,
            "force": pf["force"][:, s].tolist(),
            "moment": pf["moment"][:, s].tolist(),
            "center_of_pressure": [num(v) for v in pf["center_of_pressure"][:, s]],
            "Tz": [num(v) for v in pf["Tz"][:, s]],
        } for s in pick],
        "force_min": pf["force"].min(axis=1).tolist(),
        "force_max": pf["force"].max(axis=1).tolist(),
        "max_abs_fz": float(np.abs(fz).max()),
    })

out = {
    "_source": "walking5.c3d (opensim-core OpenSim/Tests/shared, Apache-2.0), read by ezc3d "
               + ezc3d.__version__ + " via tools/c3d_reference.py",
    "point_labels": p["POINT"]["LABELS"]["value"],
    "point_units": p["POINT"]["UNITS"]["value"][0],
    "point_rate": float(c["header"]["points"]["frame_rate"]),
    "point_frames": int(nframes),
    "analog_labels": p["ANALOG"]["LABELS"]["value"],
    "analog_units": p["ANALOG"]["UNITS"]["value"],
    "analog_rate": float(c["header"]["analogs"]["frame_rate"]),
    "analog_samples": int(ana.shape[1]),
    "marker_nan_frames": nan_per_marker,
    "marker_samples": marker_samples,
    "analog_sample_values": analog_samples,
    "analog_min": ana.min(axis=1).tolist(),
    "analog_max": ana.max(axis=1).tolist(),
    "analog_mean": ana.mean(axis=1).tolist(),
    "platforms": plates,
}
os.makedirs(os.path.dirname(dst), exist_ok=True)
with open(dst, "w") as f:
    json.dump(out, f, indent=1)
print("wrote", dst)
