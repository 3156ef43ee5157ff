#!/usr/bin/env python3
"""OpenSim 4.6's MarkerPlacer static pose at full precision, with the Assembler's counters.

Usage: /work/.venv-osim/bin/python tools/opensim_static_pose.py SETUP OUT.txt

Runs ModelScaler then MarkerPlacer of a ScaleTool setup (inputs made absolute, nothing written
beside the shared data; OpenSim's log goes to a temporary folder) and writes, one per line,
`<coordinate> <value>` with 17 significant digits (the .mot OpenSim writes has 8 decimals),
then `#cost`, `#goal_evals` and `#grad_evals` from the Assembler's debug log. Made
crates/talus-cli/tests/fixtures/{tutorial5,std_scale}_static_pose_opensim.txt.
"""
import os, re, sys, tempfile
import opensim as osim


def prepared_setup(src, tmp):
    case = os.path.dirname(os.path.abspath(src))
    text = open(src).read()
    for tag in ["model_file", "marker_set_file", "marker_file"]:
        text = re.sub(rf"<{tag}>\s*([^<\s]+)\s*</{tag}>",
                      lambda m: f"<{tag}>{os.path.normpath(os.path.join(case, m.group(1)))}</{tag}>", text)
    for tag in ["output_model_file", "output_scale_file", "output_motion_file"]:
        text = re.sub(rf"<{tag}>\s*([^<\s]+)\s*</{tag}>",
                      lambda m: f"<{tag}>{os.path.join(tmp, os.path.basename(m.group(1)))}</{tag}>", text)
    p = os.path.join(tmp, "setup.xml")
    open(p, "w").write(text)
    return p


def main():
    src, out = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
    tmp = tempfile.mkdtemp(prefix="os_static_")
    os.chdir(tmp)
    log = os.path.join(tmp, "debug.log")
    osim.Logger.setLevelString("debug")
    saved = os.dup(1)  # OpenSim logs to stdout: capture it in a file
    fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
    os.dup2(fd, 1)
    tool = osim.ScaleTool(prepared_setup(src, tmp))
    model = tool.createModel()
    model.initSystem()
    tool.getModelScaler().processModel(model, "", tool.getSubjectMass())
    mp = tool.getMarkerPlacer()
    mp.setPrintResultFiles(False)
    mp.processModel(model, "")
    sys.stdout.flush()
    os.dup2(saved, 1)
    os.close(fd)
    st = mp.getOutputStorage()
    labels = st.getColumnLabels()
    sv = st.getStateVector(0).getData()
    text = open(log).read()
    cost = re.findall(r"ASSEMBLED CONFIGURATION \(acc.*cost=([0-9.eE+-]+)\)", text)[-1]
    goal, grad = re.findall(r"evals: goal=(\d+) grad=(\d+)", text)[-1]
    with open(out, "w") as f:
        f.write(f"# OpenSim {osim.GetVersionAndDate()}: MarkerPlacer static pose of {os.path.basename(src)}\n")
        for i in range(sv.getSize()):
            name = labels.get(i + 1)
            if name.endswith("/value"):
                f.write(f"{name.split('/')[-2]} {sv.get(i):.17g}\n")
        f.write(f"#cost {cost}\n#goal_evals {goal}\n#grad_evals {grad}\n")


if __name__ == "__main__":
    sys.exit(main())
