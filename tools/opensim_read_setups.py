#!/usr/bin/env python3
"""What OpenSim 4.6 reads from each shared setup file, for talus-osim/tests/setup_shared.rs.

For every OpenSim setup in the shared data (IK, ID, three ScaleTools, the AnalyzeTool
BodyKinematics and StaticOptimization setups, arm26's AnalyzeTool, the MarkerSet), constructs
OpenSim's own object from the file (no model loaded) and records the value of each property
talus reads, after OpenSim's defaults and its 3.x-to-4 updaters. Paths are relative to the
shared folder. Infinite numbers are written as the strings "inf" / "-inf" (JSON has none).

Usage: python tools/opensim_read_setups.py [--shared ../shared] > crates/talus-osim/tests/fixtures/setup_opensim.json
"""
import argparse
import json
import math
import os

import opensim as osim

HERE = os.path.dirname(os.path.abspath(__file__))
ap = argparse.ArgumentParser()
ap.add_argument("--shared", default=os.environ.get("TALUS_SHARED", os.path.join(HERE, "..", "..", "shared")))
a = ap.parse_args()
osim.Logger.setLevelString("error")
OS = os.path.join(a.shared, "data", "opensim")


def num(x):
    x = float(x)
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return x


def arr(a_):
    return [num(a_.get(i)) for i in range(a_.getSize())]


def strs(a_):
    return [a_.get(i) for i in range(a_.getSize())]


def prop(obj, name):
    """A property's value by name: string, number, bool or list, as OpenSim holds it."""
    p = obj.getPropertyByName(name)
    t = p.getTypeName()
    n = p.size()
    if t == "string":
        vals = [osim.PropertyHelper.getValueString(p, i) for i in range(n)]
    elif t == "double":
        vals = [num(osim.PropertyHelper.getValueDouble(p, i)) for i in range(n)]
    elif t == "bool":
        vals = [osim.PropertyHelper.getValueBool(p, i) for i in range(n)]
    elif t == "int":
        vals = [osim.PropertyHelper.getValueInt(p, i) for i in range(n)]
    else:
        raise SystemExit(f"property {name}: type {t}")
    return vals[0] if p.isOneValueProperty() else vals


def tasks(ts):
    out = []
    for i in range(ts.getSize()):
        t = ts.get(i)
        e = {"type": t.getConcreteClassName(), "name": t.getName(), "apply": t.getApply(), "weight": num(t.getWeight())}
        c = osim.IKCoordinateTask.safeDownCast(t)
        if c is not None:
            e["value_type"] = ["default_value", "manual_value", "from_file"][c.getValueType()]
            e["value"] = num(c.getValue())
        out.append(e)
    return out


def ik(path):
    t = osim.InverseKinematicsTool(path, False)
    d = {p: prop(t, p) for p in ["model_file", "marker_file", "coordinate_file", "time_range", "results_directory",
                                 "output_motion_file", "report_errors", "report_marker_locations",
                                 "constraint_weight", "accuracy"]}
    d["name"] = t.getName()
    d["tasks"] = tasks(t.getIKTaskSet())
    return d


def id_(path):
    t = osim.InverseDynamicsTool(path, False)
    d = {p: prop(t, p) for p in ["model_file", "coordinates_file", "external_loads_file",
                                 "lowpass_cutoff_frequency_for_coordinates", "time_range", "forces_to_exclude",
                                 "results_directory", "output_gen_force_file", "joints_to_report_body_forces",
                                 "output_body_forces_file"]}
    d["name"] = t.getName()
    return d


def scale(path):
    t = osim.ScaleTool(path)
    g = t.getGenericModelMaker()
    ms = t.getModelScaler()
    mp = t.getMarkerPlacer()
    d = {"name": t.getName(), "mass": num(t.getSubjectMass()), "height": num(t.getSubjectHeight()),
         "age": num(t.getSubjectAge()), "notes": prop(t, "notes"),
         "model_file": g.getModelFileName(), "marker_set_file": g.getMarkerSetFileName()}
    meas = []
    for i in range(ms.getMeasurementSet().getSize()):
        m = ms.getMeasurementSet().get(i)
        pairs = [[m.getMarkerPair(j).getMarkerName(0), m.getMarkerPair(j).getMarkerName(1)]
                 for j in range(m.getNumMarkerPairs())]
        bodies = []
        for k in range(m.getBodyScaleSet().getSize()):
            b = m.getBodyScaleSet().get(k)
            axes = strs(b.getAxisNames())
            bodies.append({"name": b.getName(), "axes": axes})
        meas.append({"name": m.getName(), "apply": m.getApply(), "pairs": pairs, "bodies": bodies})
    scales = []
    for i in range(ms.getScaleSet().getSize()):
        s = ms.getScaleSet().get(i)
        f = s.getScaleFactors()
        scales.append({"segment": s.getSegmentName(), "scales": [num(f.get(j)) for j in range(3)], "apply": s.getApply()})
    d["scaler"] = {"apply": ms.getApply(), "scaling_order": strs(ms.getScalingOrder()), "measurements": meas,
                   "scales": scales, "marker_file": ms.getMarkerFileName(), "time_range": arr(ms.getTimeRange()),
                   "preserve_mass_distribution": ms.getPreserveMassDist(),
                   "output_model_file": ms.getOutputModelFileName(), "output_scale_file": ms.getOutputScaleFileName()}
    d["placer"] = {"apply": mp.getApply(), "tasks": tasks(mp.getIKTaskSet()), "marker_file": mp.getMarkerFileName(),
                   "coordinate_file": mp.getCoordinateFileName(), "time_range": arr(mp.getTimeRange()),
                   "output_motion_file": mp.getOutputMotionFileName(), "output_model_file": mp.getOutputModelFileName(),
                   "output_marker_file": mp.getOutputMarkerFileName(), "max_marker_movement": num(mp.getMaxMarkerMovement())}
    return d


ANALYSIS_PROPS = {
    "MuscleAnalysis": ["muscle_list", "moment_arm_coordinate_list", "compute_moments"],
    "BodyKinematics": ["bodies", "express_results_in_body_local_frame"],
    "InverseDynamics": ["use_model_force_set"],
    "StaticOptimization": ["use_model_force_set", "activation_exponent", "use_muscle_physiology",
                           "optimizer_convergence_criterion", "optimizer_max_iterations"],
}


def analyze(path):
    t = osim.AnalyzeTool(path, False)
    d = {p: prop(t, p) for p in ["model_file", "coordinates_file", "speeds_file", "states_file", "external_loads_file",
                                 "force_set_files", "replace_force_set", "initial_time", "final_time",
                                 "lowpass_cutoff_frequency_for_coordinates", "results_directory", "output_precision"]}
    d["name"] = t.getName()
    an = []
    s = t.getAnalysisSet()
    for i in range(s.getSize()):
        x = s.get(i)
        e = {"type": x.getConcreteClassName(), "name": x.getName(), "on": x.getOn(), "start_time": num(x.getStartTime()),
             "end_time": num(x.getEndTime()), "step_interval": x.getStepInterval(), "in_degrees": x.getInDegrees()}
        for p in ANALYSIS_PROPS.get(e["type"], []):
            e[p] = prop(x, p)
        an.append(e)
    d["analyses"] = an
    return d


def marker_set(path):
    s = osim.MarkerSet(path)
    out = []
    for i in range(s.getSize()):
        m = s.get(i)
        loc = m.get_location()
        out.append({"name": m.getName(), "frame": m.getPropertyByName("socket_parent_frame").toString(),
                    "location": [num(loc.get(j)) for j in range(3)], "fixed": m.get_fixed()})
    return {"name": s.getName(), "markers": out}


CASES = [
    ("ik", "subject01_gait2354/subject01_Setup_IK.xml"),
    ("ik", "subject01_gait2354/subject01_Setup_IK_tight.xml"),
    ("id", "subject01_gait2354/subject01_Setup_InverseDynamics.xml"),
    ("id", "arm26/arm26_Setup_InverseDynamics.xml"),
    ("scale", "subject01_gait2354/gait2354_Setup_Scale.xml"),
    ("scale", "subject01_gait2354/std_scale/subject01_Setup_Scale.xml"),
    ("scale", "toy_ligament/toyLigamentModel_Setup_Scale.xml"),
    ("analyze", "arm26/arm26_Setup_StaticOptimization.xml"),
    ("analyze", "reference/subject01_gait2354/subject01_Setup_BodyKinematics.xml"),
    ("analyze", "reference/subject01_gait2354/subject01_Setup_StaticOptimization.xml"),
    ("marker_set", "subject01_gait2354/gait2354_Scale_MarkerSet.xml"),
]
READ = {"ik": ik, "id": id_, "scale": scale, "analyze": analyze, "marker_set": marker_set}
out = {}
for kind, rel in CASES:
    out["data/opensim/" + rel] = {"kind": kind, "opensim": READ[kind](os.path.join(OS, rel))}
print(json.dumps({"source": "OpenSim " + osim.GetVersion() + " (tools/opensim_read_setups.py)", "setups": out},
                 indent=1, sort_keys=True))
