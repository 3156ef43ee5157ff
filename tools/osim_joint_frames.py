#!/usr/bin/env python3
"""Dump joint frames, coordinates and transform axes of .osim models as OpenSim 4.6 sees them.

Output: crates/talus-osim/tests/fixtures/osim_joint_frames.json, used by the talus-osim
`doc` tests as an independent oracle for the 3.x -> 4.x joint conversion (offset frames,
coordinate order, inferred motion types).  Only numbers and names derived from the models in
$TALUS_SHARED (default ../shared) are written; no model file is copied.

Usage: /work/.venv-osim/bin/python tools/osim_joint_frames.py
"""
import json
import os
import sys

import opensim as osim

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SHARED = os.environ.get("TALUS_SHARED", os.path.join(ROOT, "..", "shared"))
MODELS = {
    "gait2354_simbody": "data/opensim/subject01_gait2354/gait2354_simbody.osim",
    "subject01_scaledOnly": "data/opensim/reference/subject01_gait2354/subject01_scaledOnly.osim",
    "arm26": "data/opensim/arm26/arm26.osim",
    "toyLigamentModel": "data/opensim/toy_ligament/toyLigamentModel.osim",
    "DetailedFootModel_MTparam": "data/kul_foot/DetailedFootModel_MTparam.osim",
}
MT = {1: "rotational", 2: "translational", 3: "coupled"}


def vec(v):
    return [v.get(i) for i in range(3)]


def frame_info(frame):
    """Base body name, translation and XYZ body-fixed orientation of a frame."""
    base = frame.findBaseFrame()
    xf = frame.findTransformInBaseFrame()
    rot = xf.R().convertRotationToBodyFixedXYZ()
    return {"body": base.getName(), "translation": vec(xf.p()), "orientation": vec(rot)}


def dump(path):
    if os.path.basename(path) == "arm26.osim":
        # arm26 has minimum_activation 0, which 4.6's Thelen2003Muscle rejects; like the repo's
        # testStaticOptimization (and tools/opensim_reference.py in shared/), load it with the
        # deprecated muscle class.  Joints are unaffected.
        import tempfile
        with open(path) as f:
            text = f.read().replace("Thelen2003Muscle", "Thelen2003Muscle_Deprecated")
        tmp = os.path.join(tempfile.mkdtemp(), "arm26.osim")
        with open(tmp, "w") as f:
            f.write(text)
        path = tmp
    model = osim.Model(path)
    model.finalizeFromProperties()
    joints = []
    for j in model.getJointSet():
        entry = {
            "name": j.getName(),
            "type": j.getConcreteClassName(),
            "parent": frame_info(j.getParentFrame()),
            "child": frame_info(j.getChildFrame()),
            "coordinates": [],
        }
        for i in range(j.numCoordinates()):
            c = j.get_coordinates(i)
            entry["coordinates"].append({
                "name": c.getName(),
                "motion_type": MT.get(int(c.getMotionType()), "undefined"),
                "default_value": c.getDefaultValue(),
                "range": [c.getRangeMin(), c.getRangeMax()],
                "clamped": c.getDefaultClamped(),
                "locked": c.getDefaultLocked(),
            })
        if j.getConcreteClassName() == "CustomJoint":
            st = osim.CustomJoint.safeDownCast(j).getSpatialTransform()
            axes = []
            for k in range(6):
                ta = st.getTransformAxis(k)
                names = [ta.getCoordinateNamesInArray().get(n) for n in range(ta.getCoordinateNamesInArray().getSize())]
                axes.append({"axis": vec(ta.getAxis()), "coordinates": names,
                             "function": ta.getFunction().getConcreteClassName()})
            entry["spatial_transform"] = axes
        joints.append(entry)
    return {"joints": joints}


def main():
    out = {"_source": "tools/osim_joint_frames.py with OpenSim " + osim.__version__ +
           "; models from $TALUS_SHARED (see its READMEs)", "models": {}}
    for key, rel in MODELS.items():
        p = os.path.join(SHARED, rel)
        if not os.path.exists(p):
            print("missing", p, file=sys.stderr)
            continue
        out["models"][key] = dump(p)
    dest = os.path.join(ROOT, "crates", "talus-osim", "tests", "fixtures", "osim_joint_frames.json")
    with open(dest + ".tmp", "w") as f:
        json.dump(out, f, indent=1)
    os.replace(dest + ".tmp", dest)
    print("wrote", dest)


if __name__ == "__main__":
    main()
