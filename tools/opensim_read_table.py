#!/usr/bin/env python3
"""Read a .sto/.mot file with OpenSim and print what OpenSim sees, as JSON on stdout.

Used by talus-io's tests (crates/talus-io/tests/sto.rs) as an independent oracle: the Rust
reader must agree exactly with OpenSim, and files written by talus-io must read back in OpenSim.

Usage: <opensim-venv>/bin/python tools/opensim_read_table.py FILE [timeseries|storage]

Output: {"reader": ..., "labels": [...] (time excluded), "time": [bits...],
         "data": [[bits...] per row]} where each number is the IEEE-754 bit pattern of the double
as a 16-digit hex string (so the comparison is exact).
"""
import json
import struct
import sys

import opensim as osim


def bits(x):
    return struct.pack(">d", float(x)).hex()


path = sys.argv[1]
mode = sys.argv[2] if len(sys.argv) > 2 else "timeseries"
if mode == "timeseries":
    t = osim.TimeSeriesTable(path)
    labels = list(t.getColumnLabels())
    time = [bits(v) for v in t.getIndependentColumn()]
    m = t.getMatrix().to_numpy()
    data = [[bits(v) for v in row] for row in m]
else:
    s = osim.Storage(path)
    lab = s.getColumnLabels()
    labels = [lab.get(i) for i in range(1, lab.getSize())]
    tv = osim.ArrayDouble()
    s.getTimeColumn(tv)
    time = [bits(tv.get(i)) for i in range(tv.getSize())]
    data = []
    for r in range(s.getSize()):
        st = s.getStateVector(r).getData()
        data.append([bits(st.get(c)) for c in range(st.getSize())])
json.dump({"reader": mode, "labels": labels, "time": time, "data": data}, sys.stdout)
