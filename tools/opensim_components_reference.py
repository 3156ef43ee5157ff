"""Path lengths and moment arms of models whose forces are declared under ``<components>``.

Moco-era models declare their muscles in the model's ``<components>`` list, not in its
``ForceSet`` (opensim-core's 2-D walking model: 18 DeGroote-Fregly 2016 muscles, four
smooth sphere contacts and a coordinate actuator). OpenSim 4.6 applies every ``Force`` of the
component tree; ``Model.getMuscles()`` lists them all.

Writes, into crates/talus-tools/tests/fixtures/components/, ``opensim-core_<model>_arms.json``
per model of ``MODELS`` (paths in the public opensim-core repository, Apache-2.0, read from a
checkout at ``$OPENSIM_CORE``, not copied into talus), in the format of
``opensim_coupler_reference.py`` (its ``reference``: random poses, ``Muscle.getLength`` and
``Muscle.computeMomentArm`` about every coordinate).

Run from any folder (OpenSim writes opensim.log into the current folder, so use a temporary one):
    cd $(mktemp -d) && OPENSIM_CORE=/path/to/opensim-core /work/main/.venv-osim/bin/python \
        /path/to/tools/opensim_components_reference.py
"""

import json
import os
import sys

import numpy as np
import opensim as osim

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import opensim_coupler_reference as couplers  # noqa: E402  (its reference() and format)

FIXTURES = os.path.join(HERE, "..", "crates", "talus-tools", "tests", "fixtures", "components")
MODELS = ["OpenSim/Examples/Moco/example2DWalking/2D_gait.osim"]


def main():
    root = os.environ["OPENSIM_CORE"]
    os.makedirs(FIXTURES, exist_ok=True)
    rng = np.random.default_rng(20261224)
    for rel in MODELS:
        model = osim.Model(os.path.join(root, rel))
        model.initSystem()
        print(f"{rel}: {sum(1 for _ in model.getMuscleList())} muscles, "
              f"{model.getMuscles().getSize()} of them in the ForceSet")
        data = {"model": rel, **couplers.reference(model, rng)}
        name = "opensim-core_" + os.path.splitext(os.path.basename(rel))[0]
        with open(os.path.join(FIXTURES, name + "_arms.json"), "w") as f:
            json.dump(data, f, separators=(",", ":"))
            f.write("\n")


if __name__ == "__main__":
    main()
