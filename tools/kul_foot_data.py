#!/usr/bin/env python3
"""Writes crates/talus-foot/data/*.csv: talus's own definition of the extended ankle-foot model.

Numbers are read from the KU Leuven generic model (../shared/data/kul_foot/DetailedFootModel_MTparam.osim,
commit 6044934b of dgupta7/3dpredictsim) and from the thesis tables (../shared/spec/tables/*.csv); every row
carries a citation (element name and line of the .osim, or thesis table and row, or literature reference).
The documented fixes of foot-model-sources.md section 8 are applied here and flagged `DEV-n` (see the
crate README). Run from the workspace root:

    python3 tools/kul_foot_data.py [SHARED_DIR]

Only the right side is written; talus-foot mirrors it for the left side.
"""
import csv
import math
import os
import re
import sys
import xml.etree.ElementTree as ET

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "..", "shared")
OSIM = os.path.join(SHARED, "data", "kul_foot", "DetailedFootModel_MTparam.osim")
TABLES = os.path.join(SHARED, "spec", "tables")
OUT = os.path.join(ROOT, "crates", "talus-foot", "data")
KUL = "KUL DetailedFootModel_MTparam.osim"

text = open(OSIM, encoding="utf-8").read().splitlines()
root = ET.parse(OSIM).getroot()


def line_of(tag, name, start=0):
    pat = f'<{tag} name="{name}">'
    for i in range(start, len(text)):
        if pat in text[i]:
            return i + 1
    raise KeyError(pat)


def vec(s):
    return [float(v) for v in s.split()]


def fmt(v):
    return repr(float(v))


def body_of(pp):
    return pp.find("socket_parent_frame").text.split("/")[-1]


SEG = {"tibia_r": "tibia", "talus_r": "talus", "calcn_r": "calcn", "midfoot_r": "midfoot",
       "forefoot_r": "forefoot", "toes_r": "toes"}


def path_of(elem, owner_line):
    pts = []
    for pp in elem.iter("PathPoint"):
        name = pp.get("name")
        ln = line_of("PathPoint", name, owner_line - 1)
        x, y, z = vec(pp.find("location").text)
        pts.append((SEG[body_of(pp)], x, y, z, ln))
    return pts


def path_field(pts):
    return "|".join(f"{b}:{fmt(x)}:{fmt(y)}:{fmt(z)}" for b, x, y, z, _ in pts)


def path_cite(name, pts):
    return f"{KUL} {name} path points lines " + " ".join(str(p[4]) for p in pts)


def read_table(name):
    with open(os.path.join(TABLES, name), newline="") as f:
        return list(csv.DictReader(f))


def write(name, header, rows, comment):
    path = os.path.join(OUT, name)
    tmp = path + ".tmp"
    with open(tmp, "w", newline="") as f:
        for c in comment:
            f.write(f"# {c}\n")
        w = csv.writer(f, lineterminator="\n")
        w.writerow(header)
        for r in rows:
            # Our own format has no quoting: text fields use ';' instead of ','.
            w.writerow([str(v).replace(",", ";") for v in r])
    os.replace(tmp, path)


# ---------------------------------------------------------------------------------------------
# Segments: KUL masses give the split of the foot mass; inertia per kg (see DEV-3).
bodies = {b.get("name"): b for b in root.iter("Body")}
foot = ["talus_r", "calcn_r", "midfoot_r", "forefoot_r", "toes_r"]
# Extents (m) of each segment for the box inertia: the bounding box of every KUL point on the segment
# (path points of ligaments, actuators and muscles, markers).
pts_on = {b: [] for b in foot}
for pp in root.iter("PathPoint"):
    b = body_of(pp)
    if b in pts_on:
        pts_on[b].append(vec(pp.find("location").text))
for m in root.iter("Marker"):
    b = m.find("socket_parent_frame").text.split("/")[-1]
    if b in pts_on:
        pts_on[b].append(vec(m.find("location").text))
PER_KG = {  # foot-model-sources.md 1.3 (Source C, solveFootmodelParameters.m), kg m^2 per kg
    "calcn_r": ([0.08842e-3, 0.1807e-3, 0.2077e-3], "Source C mesh-based inertia per kg (calcaneus); foot-model-sources.md 1.3"),
    "forefoot_r": ([0.1893e-3, 0.6381e-3, 0.5466e-3], "Source C mesh-based inertia per kg (forefoot); foot-model-sources.md 1.3"),
}
seg_rows = []
tib = bodies["tibia_r"]
tm = float(tib.find("mass").text)
ti = vec(tib.find("inertia").text)
seg_rows.append(["tibia", tm, *vec(tib.find("mass_center").text), ti[0] / tm, ti[1] / tm, ti[2] / tm,
                 f"{KUL} Body tibia_r line {line_of('Body', 'tibia_r')} (mass; mass_center; = gait2392 tibia)",
                 f"{KUL} Body tibia_r inertia / mass (gait2392 tibia)"])
for b in foot:
    e = bodies[b]
    ln = line_of("Body", b)
    mass = float(e.find("mass").text)
    com = vec(e.find("mass_center").text)
    if b in PER_KG:
        ik, cite_i = PER_KG[b]
    else:
        p = pts_on[b]
        d = [max(q[i] for q in p) - min(q[i] for q in p) for i in range(3)]
        ik = [(d[1] ** 2 + d[2] ** 2) / 12, (d[0] ** 2 + d[2] ** 2) / 12, (d[0] ** 2 + d[1] ** 2) / 12]
        cite_i = ("DEV-3: uniform box spanning the %d KUL points on the segment (%.1f x %.1f x %.1f mm)"
                  % (len(p), d[0] * 1e3, d[1] * 1e3, d[2] * 1e3))
    seg_rows.append([SEG[b], mass, *com, *ik, f"{KUL} Body {b} line {ln} (mass; mass_center)", cite_i])
write("segments.csv",
      ["segment", "kul_mass_kg", "com_x", "com_y", "com_z", "ixx_per_kg", "iyy_per_kg", "izz_per_kg",
       "citation_mass_com", "citation_inertia"],
      [[r[0]] + [fmt(v) for v in r[1:8]] + r[8:] for r in seg_rows],
      ["talus-foot segment definition (right side, OpenSim axes: x anterior, y superior, z lateral).",
       "Foot mass = mass_fraction x body mass, split in proportion to kul_mass_kg (DEV-2; README 'Masses').",
       "Inertia about the COM = mass x (ixx, iyy, izz)_per_kg in body axes (DEV-3). Generated by tools/kul_foot_data.py."])

# ---------------------------------------------------------------------------------------------
# Joints. Rows per coordinate in rotation order.
joints = {j.get("name"): j for j in root.iter("CustomJoint")}


def joint_info(name):
    j = joints[name]
    ln = line_of("CustomJoint", name)
    fr = {f.get("name"): f for f in j.find("frames")}
    par = fr[j.find("socket_parent_frame").text]
    loc = vec(par.find("translation").text)
    axes = []
    for ta in j.find("SpatialTransform"):
        c = (ta.find("coordinates").text or "").strip()
        if c:
            axes.append((c, vec(ta.find("axis").text), line_of("TransformAxis", ta.get("name"), ln - 1)))
    return ln, loc, axes


def unit(v):
    n = math.sqrt(sum(x * x for x in v))
    return [x / n for x in v]


GAIT_RANGE = "gait2392/gait2354 coordinate range"
RANGES = {  # degrees, with citation
    "ankle_pfdf_r": (-40, 30, "gait2354 ankle_angle_r range [-40 30] deg (gait2354_simbody.osim)"),
    "subtalar_inev_r": (-20, 20, "gait2354 subtalar_angle_r range [-20 20] deg (gait2354_simbody.osim)"),
    "chopart_obl_r": (-20, 20, "DEV-6: plausibility band 2-15 deg (foot-model-sources.md 4.1) widened to 20"),
    "chopart_antpos_r": (-20, 20, "DEV-6: plausibility band 2-15 deg (foot-model-sources.md 4.1) widened to 20"),
    "tarsometatarsal_1r_r": (-15, 15, "DEV-6: plausibility band 2-15 deg (foot-model-sources.md 4.1)"),
    "tarsometatarsal_5r_r": (-15, 15, "DEV-6: plausibility band 2-15 deg (foot-model-sources.md 4.1)"),
    "metatarsophalangeal_pfdf_r": (-30, 60, "DEV-6: gait2354 mtp_angle_r lower bound -30 deg; upper 60 deg covers toe-off dorsiflexion 30-50 deg (foot-model-sources.md 4.3)"),
    "metatarsophalangeal_abad_r": (-20, 20, "DEV-6: +-20 deg; no published range in the sources"),
}
POSITIVE = {
    "ankle_pfdf_r": "dorsiflexion (toes up)",
    "subtalar_inev_r": "inversion (with adduction and plantarflexion: supination)",
    "chopart_obl_r": "supination about the oblique axis (adduction and plantarflexion of the midfoot)",
    "chopart_antpos_r": "inversion of the midfoot (with adduction)",
    "tarsometatarsal_1r_r": "plantarflexion of the first ray (metatarsal 1 head down)",
    "tarsometatarsal_5r_r": "dorsiflexion with eversion of the fifth ray (metatarsal 5 head up and lateral)",
    "metatarsophalangeal_pfdf_r": "dorsiflexion of the toes (toes up)",
    "metatarsophalangeal_abad_r": "adduction of the toes (toward the midline)",
}
JOINTS = [("ankle", "Ankle_r", "tibia", "talus"), ("subtalar", "Subtalar_r", "talus", "calcn"),
          ("chopart", "Chopart_r", "calcn", "midfoot"), ("tarsometatarsal", "Tarsometatarsal_r", "midfoot", "forefoot"),
          ("metatarsophalangeal", "Metatarsophalangeal_r", "forefoot", "toes")]
MANTER_OBL = unit([1.0, math.tan(math.radians(52)), -math.tan(math.radians(57))])
MANTER_LONG = unit([1.0, math.tan(math.radians(15)), -math.tan(math.radians(9))])
jrows = []
for short, kname, parent, child in JOINTS:
    ln, loc, axes = joint_info(kname)
    cite_loc = f"{KUL} CustomJoint {kname} line {ln} (parent offset translation)"
    for coord, ax, aln in axes:
        cite_ax = f"{KUL} CustomJoint {kname} TransformAxis line {aln}"
        if coord == "subtalar_inev_r":
            ax = [-v for v in ax]
            cite_ax += "; DEV-4: sign flipped to the anterior-superior-medial end (foot-model-sources.md 8(b)) so + = inversion"
        if coord == "chopart_obl_r":
            ax = MANTER_OBL
            cite_ax = ("DEV-1: Manter 1941 midtarsal oblique axis 52 deg from transverse / 57 deg from sagittal, projected-angle "
                       "unit vector (foot-model-sources.md 2 and 8(a)); KUL line %d holds a copy of the first-ray axis" % aln)
        if coord == "chopart_antpos_r":
            ax = MANTER_LONG
            cite_ax = ("DEV-9: Manter 1941 midtarsal longitudinal axis 15 deg from transverse / 9 deg from sagittal, projected-angle "
                       "unit vector (foot-model-sources.md 2; thesis: Manter's longitudinal axis); KUL line %d is 19.7/43.6 deg, "
                       "19 deg from the oblique axis" % aln)
        lo, hi, cr = RANGES[coord]
        jrows.append(["8", short, parent, child, *map(fmt, loc), coord, *map(fmt, ax), lo, hi, POSITIVE[coord],
                      cite_loc, cite_ax, cr])
    # 15 DOF: three rotations about the parent segment's axes z, x, y (body-fixed sequence).
    for suffix, ax, lo, hi, pos in [("pfdf", [0, 0, 1], None, None, "dorsiflexion (distal segment's anterior end up)"),
                                    ("inev", [1, 0, 0], -20, 20, "inversion (medial edge up)"),
                                    ("abad", [0, 1, 0], -20, 20, "adduction (anterior end toward the midline)")]:
        coord = f"{short}_{suffix}_r"
        if lo is None:
            k = {"ankle": "ankle_pfdf_r", "subtalar": None, "chopart": None, "tarsometatarsal": None,
                 "metatarsophalangeal": "metatarsophalangeal_pfdf_r"}[short]
            if k:
                lo, hi, cr = RANGES[k]
            else:
                lo, hi, cr = -20, 20, "DEV-6: +-20 deg band (foot-model-sources.md 4.1 widened)"
        else:
            cr = "DEV-6: +-20 deg band (foot-model-sources.md 4.1 widened)"
            if short == "subtalar" and suffix == "inev":
                cr = "gait2354 subtalar_angle_r range [-20 20] deg"
        jrows.append(["15", short, parent, child, *map(fmt, loc), coord, *map(fmt, ax), lo, hi, pos, cite_loc,
                      "thesis 3.1.2 (three rotations per joint) with axes of the parent segment frame (foot-model-sources.md 8.2)",
                      cr])
write("joints.csv",
      ["dof", "joint", "parent", "child", "loc_x", "loc_y", "loc_z", "coordinate", "axis_x", "axis_y", "axis_z",
       "range_min_deg", "range_max_deg", "positive_motion", "citation_location", "citation_axis", "citation_range"],
      jrows,
      ["talus-foot joints (right side). One row per coordinate, in rotation order (body-fixed sequence, OpenSim CustomJoint).",
       "loc = joint centre in the parent segment frame (m); child frame origin at the joint centre; no frame rotations.",
       "Axes in the parent frame (unit). Left side: axes [-ax, -ay, az], locations z -> -z. Generated by tools/kul_foot_data.py."])

# ---------------------------------------------------------------------------------------------
# Ligaments: thesis Table B.1 parameters; KUL geometry and resting length.
lig_tab = read_table("ligaments.csv")
ligs = {l.get("name"): l for l in root.iter("Ligament")}
lrows = []
for i, row in enumerate(lig_tab):
    n = row["name"]
    kname = n + "_r" if n + "_r" in ligs else n + "Mus_r"
    e = ligs[kname]
    ln = line_of("Ligament", kname)
    pts = path_of(e, ln)
    l0 = float(e.find("resting_length").text)
    l0_line = ln + next(k for k, t in enumerate(text[ln - 1:]) if "<resting_length>" in t)
    lrows.append([n, i + 2, fmt(l0), row["nominal_strain"], row["nominal_force_N"], row["relative_initial_stiffness"],
                  row["relative_nominal_stiffness"], path_field(pts),
                  f"thesis Table B.1 = spec/tables/ligaments.csv line {i + 2}",
                  f"{KUL} Ligament {kname} resting_length line {l0_line} (generic geometry; thesis L0 {row['resting_length_m']} m is the scaled subject)",
                  path_cite(kname, pts)])
write("ligaments.csv",
      ["name", "thesis_csv_line", "resting_length_m", "nominal_strain", "nominal_force_N", "a0", "a1", "path",
       "citation_parameters", "citation_resting_length", "citation_path"],
      lrows,
      ["talus-foot ligaments (right side): thesis Table B.1 law parameters, KUL generic geometry and resting length.",
       "path: segment:x:y:z points (m, segment frame) from origin to insertion, separated by '|'.",
       "Strain eps = L/L0 - 1 (NOTATION.md). Generated by tools/kul_foot_data.py."])

# ---------------------------------------------------------------------------------------------
# Intrinsic muscles (PathActuators): thesis Table A.1 optimal force, KUL geometry.
mus_tab = read_table("intrinsic_muscles.csv")
by_name = {r["name"]: (i + 2, r) for i, r in enumerate(mus_tab)}
KUL_TO_THESIS = {
    "Abd_hallucis": "AbductorHallucis", "Ext_Hall_Brev": "ExtensorHallucisBrevis",
    "Abd_Digi_Min1": "AbductorDigitiMinimi1", "Abd_Digi_Min2": "AbductorDigitiMinimi2", "Abd_Digi_Min3": "AbductorDigitiMinimi3",
    "Lumbrical2": "Lumbrical2", "Lumbrical3": "Lumbrical3", "Lumbrical4": "Lumbrical4", "Lumbrical5": "Lumbrical5",
    "QPM1": "QuadratusPlantarMedialis1", "QPM2": "QuadratusPlantarMedialis2", "QPM3": "QuadratusPlantarMedialis3",
    "QPL1": "QuadratusPlantarLateralis1", "QPL2": "QuadratusPlantarLateralis2", "QPL3": "QuadratusPlantarLateralis3",
    "Fle_Digit_Brev2": "FlexorDigitorumBrevis2", "Fle_Digit_Brev3": "FlexorDigitorumBrevis3",
    "Fle_Digit_Brev4": "FlexorDigitorumBrevis4", "Fle_Digit_Brev5": "FlexorDigitorumBrevis5",
    "Ext_Digit_Brev2": "ExtensorDigitorumBrevis2", "Ext_Digit_Brev3": "ExtensorDigitorumBrevis3",
    "Ext_Digit_Brev4": "ExtensorDigitorumBrevis4",
    "Add_hallucis_ob1": "AdductorHallucisOblique1", "Add_hallucis_ob2": "AdductorHallucisOblique2",
    # DEV-5: the KUL model has a third oblique and only two transverse bundles; ob3 takes the ADHO row value.
    "Add_hallucis_ob3": "AdductorHallucisOblique2",
    "Add_hallucis_Trv1": "AdductorHallucisTransverse1", "Add_hallucis_Trv2": "AdductorHallucisTransverse2",
    "Flex_DigitiMinimi_Brevis": "FlexorDigitiMinimiBrevis", "Flex_hall_Brevis_Medialis": "FlexorHallucisBrevisMedialis",
    "Flex_hall_Brevis_Lateralis": "FlexorHallucisBrevisLateralis",
}
mrows = []
for e in root.iter("PathActuator"):
    kname = e.get("name")
    if not kname.endswith("_r"):
        continue
    base = kname[:-2]
    tname = KUL_TO_THESIS[base]
    csv_line, row = by_name[tname]
    ln = line_of("PathActuator", kname)
    pts = path_of(e, ln)
    note = f"thesis Table A.1 {tname} = spec/tables/intrinsic_muscles.csv line {csv_line}"
    if base == "Add_hallucis_ob3":
        note += " (DEV-5: third oblique bundle of the KUL model; same per-bundle force as ADHO)"
    mrows.append([base, tname, csv_line, row["isometric_force_N"], path_field(pts), note, path_cite(kname, pts)])
write("muscles.csv",
      ["name", "thesis_name", "thesis_csv_line", "optimal_force_N", "path", "citation_force", "citation_path"],
      mrows,
      ["talus-foot intrinsic muscles as PathActuators (right side): thesis Table A.1 force (Kura et al. 1997), KUL geometry.",
       "path: segment:x:y:z points (m, segment frame) from origin to insertion. Generated by tools/kul_foot_data.py."])

# ---------------------------------------------------------------------------------------------
# Markers: the thesis' 18-marker foot set (Burg, thesis 3.2 fig. 3.10) plus 8 shank markers, KUL positions,
# plus the three talus markers of thesis 3.4.1 (15 DOF only; our placement, DEV-7).
mk_rows = []
DESC = {"RFH": "fibular head", "RTT": "tibial tuberosity", "RLM": "lateral malleolus", "RMM": "medial malleolus",
        "RCrVOB": "shank cluster cranial ventral", "RCrDOB": "shank cluster cranial dorsal",
        "RCaVOB": "shank cluster caudal ventral", "RCaDOB": "shank cluster caudal dorsal",
        "RLCV": "lateral calcaneus", "RMCV": "medial calcaneus (sustentaculum)", "RCCD": "calcaneus posterior upper",
        "RCaCD": "calcaneus posterior lower", "RCUB": "cuboid", "RNA": "navicular tuberosity",
        "RCUM": "medial cuneiform", "RCUI": "intermediate cuneiform", "RBMT1": "base metatarsal 1",
        "RBMT3": "base metatarsal 3", "RBMT5": "base metatarsal 5", "RHMT1": "head metatarsal 1",
        "RHMT3": "head metatarsal 3", "RHMT5": "head metatarsal 5", "RHAL": "hallux", "RTOE3": "toe 3", "RTOE5": "toe 5"}
for m in root.iter("Marker"):
    n = m.get("name")
    b = m.find("socket_parent_frame").text.split("/")[-1]
    if b not in SEG:
        continue
    x, y, z = vec(m.find("location").text)
    mk_rows.append([n[1:], SEG[b], fmt(x), fmt(y), fmt(z), "all", DESC.get(n, ""),
                    f"{KUL} Marker {n} line {line_of('Marker', n)}; thesis 3.2 fig. 3.10 (Burg foot marker set)"])
# Talus markers (thesis 3.4.1: anterior aspect, lateral aspect, top of the talus coinciding with the ankle joint).
tnd = ligs["TaloNavicularDorsal1Mus_r"]
tnd_p = vec(list(tnd.iter("PathPoint"))[0].find("location").text)
tfa = vec(list(ligs["TaloFibularAnt_r"].iter("PathPoint"))[1].find("location").text)
tfp = vec(list(ligs["TaloFibularPost_r"].iter("PathPoint"))[1].find("location").text)
lat = [(tfa[0] + tfp[0]) / 2, (tfa[1] + tfp[1]) / 2, max(tfa[2], tfp[2]) + 0.010]
mk_rows.append(["TALA", "talus", *map(fmt, tnd_p), "15", "anterior aspect of the talus (dorsal talar neck)",
                "DEV-7: thesis 3.4.1; placed at the KUL TaloNavicularDorsal1 talus attachment"])
mk_rows.append(["TALL", "talus", *map(fmt, lat), "15", "lateral aspect of the talus",
                "DEV-7: thesis 3.4.1; midpoint of the KUL TaloFibularAnt/Post talus attachments, 10 mm lateral of the more lateral one"])
mk_rows.append(["TALT", "talus", "0.0", "0.0", "0.0", "15", "top of the talus, at the ankle joint centre",
                "DEV-7: thesis 3.4.1 ('coinciding with the ankle joint'); talus origin = ankle centre (KUL Ankle_r child frame)"])
write("markers.csv", ["name", "segment", "x", "y", "z", "dof", "landmark", "citation"], mk_rows,
      ["talus-foot marker set (right side; names get an R/L prefix). Positions in the segment frame (m).",
       "Protocol: the thesis' skin-marker set (Burg; thesis 3.2 fig. 3.10) as placed in the KUL model, plus the three",
       "virtual talus markers of thesis 3.4.1 for the 15-DOF model. Generated by tools/kul_foot_data.py."])
# ---------------------------------------------------------------------------------------------
# Extrinsic muscles: the segment each tendon inserts on when grafted (graft.rs) and the KUL foot part of
# its path (the points on the foot segments, origin side first), which replaces the host's foot points.
# aliases: the same muscle's name in other hosts (Rajagopal et al. 2016), '|'-separated.
EXTR = [("med_gas", "gasmed", "calcn", "triceps surae: Achilles tendon on the calcaneal tuberosity"),
        ("lat_gas", "gaslat", "calcn", "triceps surae: Achilles tendon on the calcaneal tuberosity"),
        ("soleus", "-", "calcn", "triceps surae: Achilles tendon on the calcaneal tuberosity"),
        ("tib_post", "tibpost", "midfoot", "tibialis posterior: navicular tuberosity (and cuneiforms)"),
        ("tib_ant", "tibant", "midfoot", "tibialis anterior: medial cuneiform (and base of metatarsal 1)"),
        ("per_brev", "perbrev", "forefoot", "peroneus brevis: tuberosity of the base of metatarsal 5"),
        ("per_long", "perlong", "forefoot", "peroneus longus: base of metatarsal 1 (via the cuboid groove)"),
        ("per_tert", "-", "forefoot", "peroneus tertius: dorsal base of metatarsal 5"),
        ("flex_dig", "fdl", "toes", "flexor digitorum longus: distal phalanges 2-5"),
        ("flex_hal", "fhl", "toes", "flexor hallucis longus: distal phalanx of the hallux"),
        ("ext_dig", "edl", "toes", "extensor digitorum longus: middle and distal phalanges 2-5"),
        ("ext_hal", "ehl", "toes", "extensor hallucis longus: distal phalanx of the hallux")]
musc = {m.get("name"): m for m in root.iter("Thelen2003Muscle")}
erows = []
for n, alias, seg, anat in EXTR:
    e = musc[n + "_r"]
    ln = line_of("Thelen2003Muscle", n + "_r")
    last = list(e.iter("PathPoint"))[-1]
    assert SEG[body_of(last)] == seg, (n, body_of(last))
    feet = [pp for pp in e.iter("PathPoint") if body_of(pp) in SEG and SEG[body_of(pp)] != "tibia"]
    fpts = [(SEG[body_of(pp)], *vec(pp.find("location").text), line_of("PathPoint", pp.get("name"), ln - 1))
            for pp in feet]
    assert list(e.iter("PathPoint"))[-len(feet):] == feet, n  # the foot points end the path
    erows.append([n, alias, seg, anat, path_field(fpts),
                  f"{KUL} Thelen2003Muscle {n}_r insertion {last.get('name')} on {body_of(last)} line {line_of('PathPoint', last.get('name'), ln - 1)}",
                  path_cite(f"Thelen2003Muscle {n}_r foot", fpts)])
write("extrinsic_muscles.csv", ["muscle", "aliases", "insertion_segment", "anatomy", "foot_path", "citation", "citation_path"], erows,
      ["Extrinsic muscles of gait2392/gait2354 (aliases: Rajagopal 2016 names) when talus-foot grafts the foot (name without _r/_l).",
       "foot_path: the KUL model's points of the muscle on the foot segments (segment:x:y:z, m, right side), origin side first;",
       "the graft replaces the host's foot points with them (README 'Grafting'). Generated by tools/kul_foot_data.py."])
print("wrote", OUT)
