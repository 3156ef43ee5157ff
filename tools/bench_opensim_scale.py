#!/usr/bin/env python3
"""Times OpenSim 4.6's ScaleTool and `talus scale` on the same setup in the same run.

Usage: /work/.venv-osim/bin/python tools/bench_opensim_scale.py [--talus PATH] [--repeats N]

The Tutorial 5 setup (../shared/data/opensim/subject01_gait2354/gait2354_Setup_Scale.xml) is
copied to a temporary folder with its inputs made absolute and its outputs redirected there,
so nothing is written beside the shared data. Both timings are wall time of constructing the
tool from the setup (model parse included) plus running it; talus is timed as a whole process.
"""
import argparse, os, re, shutil, statistics, subprocess, sys, tempfile, time

HERE = os.path.dirname(os.path.abspath(__file__))
SHARED = os.environ.get("TALUS_SHARED", os.path.join(HERE, "..", "..", "shared"))
CASE = os.path.join(SHARED, "data", "opensim", "subject01_gait2354")


def prepared_setup(tmp):
    text = open(os.path.join(CASE, "gait2354_Setup_Scale.xml")).read()
    for tag in ["model_file", "marker_set_file", "marker_file"]:
        text = re.sub(rf"<{tag}>\s*([^<\s]+)\s*</{tag}>",
                      lambda m: f"<{tag}>{os.path.join(CASE, m.group(1))}</{tag}>", text)
    for tag in ["output_model_file", "output_scale_file", "output_motion_file"]:
        text = re.sub(rf"<{tag}>\s*([^<\s]+)\s*</{tag}>",
                      lambda m: f"<{tag}>{os.path.join(tmp, os.path.basename(m.group(1)))}</{tag}>", text)
    p = os.path.join(tmp, "setup.xml")
    open(p, "w").write(text)
    return p


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--talus", default=os.path.join(HERE, "..", "target", "release", "talus"))
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    import opensim as osim
    osim.Logger.setLevelString("off")
    tmp = tempfile.mkdtemp(prefix="bench_scale_")
    setup = prepared_setup(tmp)
    t_os, t_talus = [], []
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        tool = osim.ScaleTool(setup)
        tool.run()
        t_os.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        subprocess.run([a.talus, "scale", "--setup", setup, "--out-dir", os.path.join(tmp, "talus")],
                       check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        t_talus.append(time.perf_counter() - t0)
    mo, mt = statistics.median(t_os), statistics.median(t_talus)
    print(f"OpenSim ScaleTool: median {mo*1e3:.1f} ms of {a.repeats} ({', '.join(f'{t*1e3:.1f}' for t in t_os)})")
    print(f"talus scale:       median {mt*1e3:.1f} ms of {a.repeats} ({', '.join(f'{t*1e3:.1f}' for t in t_talus)})")
    print(f"speed-up: {mo/mt:.1f}x")
    shutil.rmtree(tmp)


if __name__ == "__main__":
    sys.exit(main())
