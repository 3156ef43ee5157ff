#!/usr/bin/env python3
"""Read a .trc file with OpenSim's TRCFileAdapter and print it as JSON (last stdout line).

Oracle for crates/talus-io/tests/trc.rs. Usage: <opensim-venv>/bin/python tools/opensim_read_trc.py FILE
Output: {"markers": [...], "units": "...", "rate": "...", "time": [..], "xyz": [[x,y,z or null]...]}
with positions in the file's units, frames x markers row-major, NaN as null.
"""
import json
import math
import sys

import opensim as osim

t = osim.TimeSeriesTableVec3(sys.argv[1])
names = list(t.getColumnLabels())
time = list(t.getIndependentColumn())
xyz = []
for r in range(t.getNumRows()):
    row = t.getRowAtIndex(r)
    for c in range(len(names)):
        v = row[c]
        xyz.append([None if math.isnan(v[k]) else v[k] for k in range(3)])
md = t.getTableMetaDataAsString
json.dump({"markers": names, "units": md("Units"), "rate": md("DataRate"),
           "time": time, "xyz": xyz}, sys.stdout)
