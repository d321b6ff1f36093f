"""What every 3-D robot model gives each module's joint j0..j{N-1}: a `motor` actuator a{i}
(gear 1, unlimited) through which the backend applies the spring's torque k (theta_m - theta),
and two sensors, the joint's angle q{i} and the actuator's force f{i}."""

from __future__ import annotations

import mujoco


def add_drives(spec: mujoco.MjSpec, n_joints: int) -> None:
    """Add the actuator and the two sensors of joints j0..j{n_joints - 1} to `spec`."""
    for i in range(n_joints):
        actuator = spec.add_actuator(name=f"a{i}", target=f"j{i}",
                                     trntype=mujoco.mjtTrn.mjTRN_JOINT,
                                     ctrllimited=mujoco.mjtLimited.mjLIMITED_FALSE)
        actuator.set_to_motor()
    for i in range(n_joints):
        spec.add_sensor(name=f"q{i}", type=mujoco.mjtSensor.mjSENS_JOINTPOS,
                        objtype=mujoco.mjtObj.mjOBJ_JOINT, objname=f"j{i}")
        spec.add_sensor(name=f"f{i}", type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
                        objtype=mujoco.mjtObj.mjOBJ_ACTUATOR, objname=f"a{i}")
