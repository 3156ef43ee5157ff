"""OpenSim 4.6's InverseDynamicsTool on a model whose forces are declared under <components>.

opensim-core's Moco 2-D walking model (``2D_gait.osim``, Apache-2.0, read from a checkout at
``$OPENSIM_CORE``, not copied into talus) declares all its forces under ``<components>``: 18
DeGroote-Fregly 2016 muscles, four SmoothSphereHalfSpaceForce contacts and a
CoordinateActuator. OpenSim's tool excludes the forces named by ``forces_to_exclude`` from
the ``ForceSet`` only (``DynamicsTool::disableModelForces``), so with its default setup
(``Muscles`` excluded) every one of these still applies.

Writes, into crates/talus-cli/tests/fixtures/components/, the tool's generalized forces on
a smooth motion written here, ``2D_gait_motion.mot`` (sums of sines about a walking pose,
101 rows at 100 Hz, radians and metres; the feet reach the floor's contact spheres' depth), no
filter:

* ``2D_gait_id_default.sto``: the model as it is, ``forces_to_exclude`` = ``Muscles``;
* ``2D_gait_id_no_component_forces.sto``: every force of the model switched off
  (``appliesForce`` false): gravity and inertia only, what talus computes.

Run from any folder (OpenSim writes opensim.log into the current folder, so use a temporary one):
    cd $(mktemp -d) && OPENSIM_CORE=/path/to/opensim-core /work/main/.venv-osim/bin/python \
        /path/to/tools/opensim_component_forces_id.py
"""

import math
import os

import opensim as osim

HERE = os.path.dirname(os.path.abspath(__file__))
FIXTURES = os.path.join(HERE, "..", "crates", "talus-cli", "tests", "fixtures", "components")
EXAMPLE = "OpenSim/Examples/Moco/example2DWalking"


DT = 0.01
NROWS = 101
# q(t) = a + b sin(2 pi f t + phi), per coordinate (rad or m).
MOTION = {
    "pelvis_tilt": (-0.05, 0.05, 1.0, 0.0),
    "pelvis_tx": (0.0, 0.3, 0.5, 0.0),
    "pelvis_ty": (0.9, 0.03, 2.0, 0.4),
    "hip_flexion_l": (0.1, 0.4, 1.0, 3.2),
    "hip_flexion_r": (0.1, 0.4, 1.0, 0.0),
    "knee_angle_l": (-0.5, 0.45, 1.0, 1.0),
    "knee_angle_r": (-0.5, 0.45, 1.0, 4.1),
    "ankle_angle_l": (0.0, 0.25, 1.0, 2.0),
    "ankle_angle_r": (0.0, 0.25, 1.0, 5.1),
    "lumbar": (-0.1, 0.08, 1.0, 0.7),
}


def write_motion(path):
    names = list(MOTION)
    with open(path, "w") as f:
        f.write("2D_gait_motion\nversion=1\nnRows=%d\nnColumns=%d\ninDegrees=no\nendheader\n"
                % (NROWS, len(names) + 1))
        f.write("time\t" + "\t".join(names) + "\n")
        for r in range(NROWS):
            t = r * DT
            row = [a + b * math.sin(2 * math.pi * fr * t + ph)
                   for a, b, fr, ph in MOTION.values()]
            f.write("%.17g\t" % t + "\t".join("%.17g" % v for v in row) + "\n")


def inverse_dynamics(model, motion, out_name):
    tool = osim.InverseDynamicsTool()
    tool.setName(out_name)
    tool.setModel(model)
    tool.setCoordinatesFileName(motion)
    tool.setLowpassCutoffFrequency(-1)
    table = osim.Storage(motion)
    tool.setStartTime(table.getFirstTime())
    tool.setEndTime(table.getLastTime())
    excluded = osim.ArrayStr()
    excluded.append("Muscles")
    tool.setExcludedForces(excluded)
    tool.setResultsDir(FIXTURES)
    tool.setOutputGenForceFileName(out_name)
    if not tool.run():
        raise RuntimeError("InverseDynamicsTool failed for " + out_name)


def main():
    root = os.path.join(os.environ["OPENSIM_CORE"], EXAMPLE)
    os.makedirs(FIXTURES, exist_ok=True)
    motion = os.path.join(FIXTURES, "2D_gait_motion.mot")
    write_motion(motion)
    model = osim.Model(os.path.join(root, "2D_gait.osim"))
    inverse_dynamics(model, motion, "2D_gait_id_default.sto")
    bare = osim.Model(os.path.join(root, "2D_gait.osim"))
    bare.finalizeFromProperties()
    paths = [c.getAbsolutePathString() for c in bare.getComponentsList()
             if osim.Force.safeDownCast(c) is not None]
    for p in paths:
        osim.Force.safeDownCast(bare.updComponent(p)).set_appliesForce(False)
    print(f"switched off {len(paths)} forces")
    inverse_dynamics(bare, motion, "2D_gait_id_no_component_forces.sto")


if __name__ == "__main__":
    main()
