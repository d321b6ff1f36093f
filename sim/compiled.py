"""Whether the compiled code runs: the substep loops (sim/physics/planar/substeps.py,
sim/physics/mujoco/substeps.py), the firmware's SYNC (sim/module/firmware_kernel.py) and the motor
model's
end of a period and sensors (sim/module/motor.py), the ideal joints' period
(sim/physics/backend.py).

They are built by setup.py where a C compiler is found, and give the numpy loops' results bit
for bit. SEA_SIM_NUMPY=1 in the environment runs the numpy loops instead, to compare the two
or to rule the compiled code out.
"""

from __future__ import annotations

import os


def wanted() -> bool:
    return os.environ.get("SEA_SIM_NUMPY", "") in ("", "0")
