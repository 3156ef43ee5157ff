#!/usr/bin/env python3
"""Makes crates/talus-tools/tests/fixtures/bodykinematics_local/walk1_vel_bodyLocal_rad.json:
OpenSim 4.6's BodyKinematics velocities on subject01 walk1 with
express_results_in_body_local_frame = true and in_degrees = false (the shared
subject01_Setup_BodyKinematics.xml otherwise), every 8th row of its `_vel_bodyLocal` file, the
numbers as OpenSim wrote them (8 decimals), and its `_pos_global` header flag.
Usage: python tools/opensim_bodykinematics_local.py [--shared ../shared]
"""
import argparse
import json
import os
import shutil
import tempfile

import opensim as o

HERE = os.path.dirname(os.path.abspath(__file__))
ap = argparse.ArgumentParser()
ap.add_argument("--shared", default=os.environ.get("TALUS_SHARED", os.path.join(HERE, "..", "..", "shared")))
a = ap.parse_args()
R = os.path.abspath(os.path.join(a.shared, "data", "opensim", "reference", "subject01_gait2354"))
out = os.path.join(HERE, "..", "crates", "talus-tools", "tests", "fixtures", "bodykinematics_local",
                   "walk1_vel_bodyLocal_rad.json")
o.Logger.setLevelString("error")
d = tempfile.mkdtemp()
try:
    text = open(f"{R}/subject01_Setup_BodyKinematics.xml").read()
    text = text.replace("<model_file>subject01_simbody.osim", f"<model_file>{R}/subject01_simbody.osim")
    text = text.replace("<coordinates_file>subject01_walk1_ik.mot", f"<coordinates_file>{R}/subject01_walk1_ik.mot")
    text = text.replace("<results_directory>.</results_directory>", f"<results_directory>{d}/res</results_directory>")
    text = text.replace("<express_results_in_body_local_frame>false<", "<express_results_in_body_local_frame>true<")
    text = text.replace("<in_degrees>true</in_degrees>", "<in_degrees>false</in_degrees>")
    setup = os.path.join(d, "setup.xml")
    open(setup, "w").write(text)
    assert o.AnalyzeTool(setup).run()
    files = sorted(os.listdir(f"{d}/res"))
    lines = open(f"{d}/res/subject01_walk1_BodyKinematics_vel_bodyLocal.sto").read().split("endheader\n")
    header, body = lines[0], lines[1].splitlines()
    labels = body[0].split("\t")
    rows = [[float(x) for x in line.split()] for line in body[1:]][::8]
    os.makedirs(os.path.dirname(out), exist_ok=True)
    json.dump({
        "made_by": "tools/opensim_bodykinematics_local.py with OpenSim " + o.GetVersion(),
        "source": "subject01_Setup_BodyKinematics.xml (../shared/data/opensim/reference/subject01_gait2354) "
                  "with express_results_in_body_local_frame true, in_degrees false; every 8th row",
        "files": files,
        "in_degrees_line": [l for l in header.splitlines() if l.startswith("inDegrees")],
        "labels": labels,
        "rows": rows,
    }, open(out, "w"), indent=0)
    print(out, len(rows), "rows", files)
finally:
    shutil.rmtree(d)
