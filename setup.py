"""The compiled parts (issue 15): the simulators' substep loops, one C call a control period
instead of some 30 numpy and engine calls a millisecond, and the simulated firmware's per-SYNC
arithmetic, three C calls instead of some sixty numpy calls on arrays of 18:
- sim/physics/planar/_substeps.c: the planar snake (the motors, the springs, Chipmunk, the
  contacts);
- sim/physics/mujoco/_substeps.c: the 3-D worlds (the motors, the actuators, mj_step);
- sim/module/_firmware.c: supervision, FEEDBACK encoding and servo commands
  (sim/module/firmware_kernel.py), with the protocol's numbers and layouts from the frame
  table's generated header (sea_modules/sea_protocol.h);
- sim/module/_motor.c: the motor model's end of a period and its sensors (sim/module/motor.py),
  and the
  ideal joints' period (sim/physics/backend.py).
The substep loops share the motor model (sim/module/motor.h) and call the engines' own libraries
through function addresses, so no engine headers or libraries are needed to build them.

Everything else is in pyproject.toml. The extensions are optional: where no C compiler is found
the install goes on without them, and the numpy code runs instead (the same results, bit for
bit, slower; tests/test_planar_substeps.py, tests/test_mujoco_substeps.py and
tests/test_firmware_kernel.py check both).
"""

from setuptools import Extension, setup

# numpy rounds a * b + c twice; a fused multiply-add would round once and change the bits
FLAGS = ["-O2", "-ffp-contract=off"]

setup(ext_modules=[
    Extension(f"sim.physics.{engine}._substeps", [f"sim/physics/{engine}/_substeps.c"],
              include_dirs=["sim/module", "sim/physics"],
              depends=["sim/module/motor.h", "sim/physics/worker.h"], extra_compile_args=FLAGS,
              optional=True)
    for engine in ("planar", "mujoco")
] + [
    Extension(f"sim.module.{name}", [f"sim/module/{name}.c"],
              include_dirs=["sim/module", "sea_modules"],
              depends=["sim/module/motor.h", "sea_modules/sea_protocol.h"],
              extra_compile_args=FLAGS, optional=True)
    for name in ("_firmware", "_motor")
])
