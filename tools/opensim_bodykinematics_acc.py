#!/usr/bin/env python3
"""Shows what OpenSim 4.6's BodyKinematics writes as accelerations on subject01 walk1.

Runs the shared subject01_Setup_BodyKinematics.xml (absolute input paths, results into a
temporary folder) with a StatesReporter beside the BodyKinematics, then, at some of the
reported states, realizes the model to Stage::Acceleration (forward dynamics: gravity, the
muscles' default states, no ground contact) and compares the centres of mass' accelerations
with the acc file. They agree to the files' digits: the acc file is forward dynamics, not the
motion's accelerations (README, "BodyKinematics accelerations").
Usage: python tools/opensim_bodykinematics_acc.py [--shared ../shared]
"""
import argparse
import os
import shutil
import tempfile

import numpy as np
import opensim as o

HERE = os.path.dirname(os.path.abspath(__file__))
ap = argparse.ArgumentParser()
ap.add_argument("--shared", default=os.environ.get("TALUS_SHARED", os.path.join(HERE, "..", "..", "shared")))
a = ap.parse_args()
R = os.path.abspath(os.path.join(a.shared, "data", "opensim", "reference", "subject01_gait2354"))
o.Logger.setLevelString("error")
d = tempfile.mkdtemp()
try:
    text = open(f"{R}/subject01_Setup_BodyKinematics.xml").read()
    text = text.replace("<model_file>subject01_simbody.osim", f"<model_file>{R}/subject01_simbody.osim")
    text = text.replace("<coordinates_file>subject01_walk1_ik.mot", f"<coordinates_file>{R}/subject01_walk1_ik.mot")
    text = text.replace("<results_directory>.</results_directory>", f"<results_directory>{d}/res</results_directory>")
    text = text.replace('<BodyKinematics name="BodyKinematics">',
                        '<StatesReporter name="StatesReporter"><on>true</on></StatesReporter><BodyKinematics name="BodyKinematics">')
    setup = os.path.join(d, "setup.xml")
    open(setup, "w").write(text)
    assert o.AnalyzeTool(setup).run()
    m = o.Model(f"{R}/subject01_simbody.osim")
    s = m.initSystem()
    st = o.Storage(f"{d}/res/subject01_walk1_StatesReporter_states.sto")
    cl = st.getColumnLabels()
    labels = [cl.get(i) for i in range(cl.getSize())]
    names = [m.getStateVariableNames().get(n) for n in range(m.getStateVariableNames().getSize())]
    ref = open(f"{d}/res/subject01_walk1_BodyKinematics_acc_global.sto").read().split("endheader\n")[1].splitlines()
    head = ref[0].split("\t")
    rows = [[float(x) for x in line.split()] for line in ref[1:]]
    worst, worst_rel = 0.0, 0.0
    for i in range(0, st.getSize(), 10):
        sv = st.getStateVector(i)
        v = m.getStateVariableValues(s)
        for k in range(1, len(labels)):
            v.set(names.index(labels[k]), sv.getData().get(k - 1))
        s.setTime(sv.getTime())
        m.setStateVariableValues(s, v)
        m.assemble(s)
        m.realizeAcceleration(s)
        for b in range(m.getBodySet().getSize()):
            body = m.getBodySet().get(b)
            acc = body.findStationAccelerationInGround(s, body.get_mass_center())
            ours = np.array([acc.get(0), acc.get(1), acc.get(2)])
            c = head.index(f"{body.getName()}_X")
            theirs = np.array(rows[i][c:c + 3])
            worst = max(worst, np.abs(ours - theirs).max())
            worst_rel = max(worst_rel, np.abs(ours - theirs).max() / max(np.abs(theirs).max(), 1e-9))
    print(f"forward dynamics at the reported states vs the acc file: worst {worst:.3g} m/s^2, "
          f"{worst_rel:.3g} of the value")
finally:
    shutil.rmtree(d)
