"""The compiled parts: the simulators' substep loops (issue 15), one C call a control period
instead of some 30 numpy and engine calls a millisecond:
- sim/planar/_substeps.c: the planar snake (the motors, the springs, Chipmunk, the contacts);
- sim/mujoco/_substeps.c: the 3-D worlds (the motors, the actuators, mj_step).
Both share the motor model (sim/substeps.h) and call the engines' own libraries through
function addresses, so no engine headers or libraries are needed to build them.

Everything else is in pyproject.toml. The extensions are optional: where no C compiler is found
the install goes on without them, and the numpy loops run instead (the same results, bit for
bit, slower; tests/test_planar_substeps.py and tests/test_mujoco_substeps.py check both).
"""

from setuptools import Extension, setup

# numpy rounds a * b + c twice; a fused multiply-add would round once and change the bits
FLAGS = ["-O2", "-ffp-contract=off"]

setup(ext_modules=[
    Extension(f"sim.{engine}._substeps", [f"sim/{engine}/_substeps.c"], include_dirs=["sim"],
              depends=["sim/substeps.h", "sim/worker.h"], extra_compile_args=FLAGS, optional=True)
    for engine in ("planar", "mujoco")
])
