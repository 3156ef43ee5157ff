#!/usr/bin/env python3
"""Times the peer reader of BENCHMARKS.md's pressure section: Pawlabeling's `load_rsscan`
(ivoflipse/Pawlabeling, pawlabeling/functions/io.py, BSD-3-Clause; numpy), on the same 16 MB
RSscan sample talus' bench reads (../shared/data/pressure/rsscan_barefoot_1.zip, unzipped to a
temporary file first, then read as text and parsed: what `talus_pressure::read_file` does).

Pawlabeling is not part of talus: give the path of its io.py (from a checkout of the public
repository) with --io. Its module imports `pubsub` for its GUI and, in load_rsscan, Python 2's
`StringIO`; stand-ins are put in sys.modules (io.StringIO for the latter) so that only numpy
is needed. `load_rsscan` is given the decoded text (str), as Python 2 passed its str. Measured
at commit 68ff55ca5075d354c1541d7202b9d6659059fbb0 (np.loadtxt per frame).

    python3 -m venv VENV && VENV/bin/pip install numpy
    VENV/bin/python tools/bench_pawlabeling_rsscan.py --io PATH/TO/pawlabeling/functions/io.py --shared ../shared
"""

import argparse
import importlib.util
import os
import statistics
import sys
import tempfile
import time
import types
import zipfile


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--io", required=True, help="Pawlabeling's pawlabeling/functions/io.py")
    ap.add_argument("--shared", default="../shared")
    ap.add_argument("--repeat", type=int, default=7)
    a = ap.parse_args()
    stub = types.ModuleType("pubsub")
    stub.pub = types.SimpleNamespace(sendMessage=lambda *x, **k: None)
    sys.modules["pubsub"] = stub
    # Python 2's StringIO module, which its load_rsscan imports (commit 68ff55ca).
    import io as stdio
    sys.modules["StringIO"] = types.SimpleNamespace(StringIO=stdio.StringIO)
    spec = importlib.util.spec_from_file_location("pawlabeling_io", a.io)
    io = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(io)
    zpath = os.path.join(a.shared, "data/pressure/rsscan_barefoot_1.zip")
    with zipfile.ZipFile(zpath) as z:
        data = z.read(z.namelist()[0])
    with tempfile.NamedTemporaryFile(delete=False, suffix=".txt") as f:
        f.write(data)
        path = f.name
    times = []
    try:
        for _ in range(a.repeat):
            t0 = time.perf_counter()
            with open(path, "rb") as f:
                text = f.read().decode("latin-1")
            result = io.load_rsscan(text)
            times.append(time.perf_counter() - t0)
    finally:
        os.unlink(path)
    import numpy

    print(f"numpy {numpy.__version__}, python {sys.version.split()[0]}")
    print(f"load_rsscan shape {result.shape} ({len(data)} bytes)")
    print(f"median {statistics.median(times) * 1e3:.1f} ms over {len(times)} runs "
          f"(min {min(times) * 1e3:.1f} ms)")


if __name__ == "__main__":
    main()
