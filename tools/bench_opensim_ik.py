"""Times OpenSim 4.6's InverseKinematicsTool on subject01 walk1 (the default IK setup), for
BENCHMARKS.md beside `talus ik`. Run with /work/.venv-osim/bin/python from anywhere:
    python tools/bench_opensim_ik.py [SHARED_DIR]
Prints wall-clock seconds per run (model loading excluded: the tool is built from the setup,
then only run() is timed) and ms per frame. Output files go to a temporary folder."""
import os, sys, tempfile, time, shutil
import opensim as osim

shared = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "..", "shared")
setup_dir = os.path.abspath(os.path.join(shared, "data/opensim/subject01_gait2354"))
osim.Logger.setLevelString("error")
tmp = tempfile.mkdtemp()
os.chdir(setup_dir)
times = []
for run in range(3):
    tool = osim.InverseKinematicsTool("subject01_Setup_IK.xml")
    tool.setResultsDir(tmp)
    tool.setOutputMotionFileName(os.path.join(tmp, "walk1_ik.mot"))
    t0 = time.perf_counter()
    ok = tool.run()
    times.append(time.perf_counter() - t0)
    if not ok or not os.path.exists(os.path.join(tmp, "walk1_ik.mot")):
        sys.exit(f"OpenSim's InverseKinematicsTool failed (run() = {ok})")
frames = 151
for t in times:
    print(f"OpenSim IK run: {t:.3f} s, {1e3 * t / frames:.2f} ms/frame")
print(f"best: {1e3 * min(times) / frames:.2f} ms/frame")
shutil.rmtree(tmp, ignore_errors=True)
