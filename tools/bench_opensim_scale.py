#!/usr/bin/env python3
"""Times OpenSim 4.6's ScaleTool and `talus scale` on the same setup in the same run.

Usage: /work/.venv-osim/bin/python tools/bench_opensim_scale.py [--talus PATH] [--repeats N]
           [--setup tutorial5|std_scale]

The Tutorial 5 setup (../shared/data/opensim/subject01_gait2354/gait2354_Setup_Scale.xml), or
the std_scale one (its std_scale/subject01_Setup_Scale.xml), is copied to a temporary folder with its inputs made absolute and its outputs redirected there,
so nothing is written beside the shared data. Both timings are wall time of constructing the
tool from the setup (model parse included) plus running it; talus is timed as a whole process.
CPU time is reported too (OpenSim: this process's CPU time; talus: the child's user+system
time): on a loaded machine wall times mostly measure waiting for a core. OpenSim is checked
to have succeeded (run() = True, every output written) on every repeat.
"""
import argparse, os, re, resource, shutil, statistics, subprocess, sys, tempfile, time

HERE = os.path.dirname(os.path.abspath(__file__))
SHARED = os.environ.get("TALUS_SHARED", os.path.join(HERE, "..", "..", "shared"))
CASE = os.path.join(SHARED, "data", "opensim", "subject01_gait2354")


SETUPS = {"tutorial5": "gait2354_Setup_Scale.xml",
          "std_scale": os.path.join("std_scale", "subject01_Setup_Scale.xml")}


def prepared_setup(tmp, which="tutorial5"):
    src = os.path.join(CASE, SETUPS[which])
    folder = os.path.dirname(src)
    text = open(src).read()
    for tag in ["model_file", "marker_set_file", "marker_file"]:
        text = re.sub(rf"<{tag}>\s*([^<\s]+)\s*</{tag}>",
                      lambda m: f"<{tag}>{os.path.normpath(os.path.join(folder, m.group(1)))}</{tag}>",
                      text)
    for tag in ["output_model_file", "output_scale_file", "output_motion_file"]:
        text = re.sub(rf"<{tag}>\s*([^<\s]+)\s*</{tag}>",
                      lambda m: f"<{tag}>{os.path.join(tmp, os.path.basename(m.group(1)))}</{tag}>", text)
    p = os.path.join(tmp, "setup.xml")
    open(p, "w").write(text)
    return p


# What the setup asks OpenSim to write (outputs redirected into the temporary folder).
OUTPUTS = ["subject01_scaledOnly.osim", "subject01_scaleSet_applied.xml",
           "subject01_static_output.mot", "subject01_simbody.osim"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--talus", default=os.path.join(HERE, "..", "target", "release", "talus"))
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--setup", choices=sorted(SETUPS), default="tutorial5")
    a = ap.parse_args()
    import opensim as osim
    osim.Logger.setLevelString("off")
    tmp = tempfile.mkdtemp(prefix="bench_scale_")
    setup = prepared_setup(tmp, a.setup)
    t_os, t_talus, c_os, c_talus = [], [], [], []
    cwd = os.getcwd()
    os.chdir(tmp)  # OpenSim writes opensim.log into the working directory
    for _ in range(a.repeats):
        for f in OUTPUTS:
            if os.path.exists(os.path.join(tmp, f)):
                os.remove(os.path.join(tmp, f))
        t0, c0 = time.perf_counter(), time.process_time()
        # The setup is given relative to the working directory: with an absolute setup path,
        # OpenSim 4.6 prefixes the setup's folder to the (absolute) marker file paths, fails
        # at Step 2 and returns False after loading the model only.
        tool = osim.ScaleTool("setup.xml")
        ok = tool.run()
        t_os.append(time.perf_counter() - t0)
        c_os.append(time.process_time() - c0)
        missing = [f for f in OUTPUTS if not os.path.exists(os.path.join(tmp, f))]
        if not ok or missing:
            sys.exit(f"OpenSim's ScaleTool failed (run() = {ok}; missing outputs {missing})")
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run([a.talus, "scale", "--setup", setup, "--out-dir", os.path.join(tmp, "talus")],
                       check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        t_talus.append(time.perf_counter() - t0)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        c_talus.append(r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime)
    os.chdir(cwd)
    fmt = lambda v: ", ".join(f"{t*1e3:.1f}" for t in v)
    for label, w, c in [("OpenSim ScaleTool", t_os, c_os), ("talus scale", t_talus, c_talus)]:
        print(f"{label:18s} wall median {statistics.median(w)*1e3:.1f} ms ({fmt(w)}); "
              f"CPU median {statistics.median(c)*1e3:.1f} ms ({fmt(c)})")
    print(f"speed-up: wall {statistics.median(t_os)/statistics.median(t_talus):.1f}x, "
          f"CPU {statistics.median(c_os)/statistics.median(c_talus):.1f}x")
    shutil.rmtree(tmp)


if __name__ == "__main__":
    sys.exit(main())
